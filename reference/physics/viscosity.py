"""Artificial viscosity ``Pi_ij`` and its switches (physics.md sec. 4).

Forms (``w_ij = v_ij . x_ij / r_ij``, only approaching pairs, ``w_ij < 0``, feel it;
``rho_ij = (rho_i + rho_j)/2``):

* ``monaghan97`` -- the signal-velocity form of Monaghan (1997), as written by Price
  (2012, eq. 101-103): ``Pi_ij = -alpha_ij v_sig w_ij / (2 rho_ij)`` with
  ``v_sig = c_i + c_j - beta w_ij`` (defaults alpha = 1, beta = 2).
* ``alphabeta`` -- Monaghan & Gingold (1983): ``Pi_ij = (-alpha c_ij mu_ij + beta mu_ij^2) / rho_ij``,
  ``mu_ij = hbar w_ij r_ij / (r_ij^2 + eps hbar^2)``, ``hbar`` the mean of the two
  particles' smoothing *scales* ``h/2`` (our ``h`` is the support radius), defaults
  alpha = 1, beta = 2, eps = 0.01.

Switches (a per-particle ``alpha_i``, paired as ``alpha_ij = (alpha_i + alpha_j)/2``, or
a multiplier):

* ``none``: ``alpha_i = alpha``.
* ``balsara``: Balsara (1995), ``Pi_ij`` times ``(B_i + B_j)/2``,
  ``B_i = |div v| / (|div v| + |curl v| + 1e-4 c_i / h_i)``.
* ``morris_monaghan``: Morris & Monaghan (1997),
  ``d alpha_i/dt = -(alpha_i - alpha_min)/tau_i + max(-div v_i, 0)(alpha_max - alpha_i)``,
  ``tau_i = h_i / (ell c_i)``, ell = 0.2 (0.1 in the classic smoothing scale h/2).
* ``cullen_dehnen``: Cullen & Dehnen (2010): shock indicator ``A_i = xi_i max(-d(div v)/dt, 0)``
  with the time derivative by finite difference between steps (as in SPHENIX, Borrow
  et al. 2022), ``alpha_loc = alpha_max h^2 A / (v_sig^2 + h^2 A)``; ``alpha_i`` jumps up to
  ``alpha_loc`` and decays to it on ``tau_i = h_i / (2 ell v_sig_i)``, ell = 0.05. The
  limiter is the paper's eq. 18, ``xi = |2 (1 - R)^4 div v|^2 / (|2 (1 - R)^4 div v|^2 +
  tr(S S^T))`` with ``R_i`` of eq. 17 and ``S`` the traceless shear; only the time
  derivative of ``div v`` is a finite difference between steps instead of eq. 11.
  The signal speed in ``alpha_loc`` and ``tau_i`` (``cd_speed``), named by source:

  - ``"cd2010"`` (default): the paper's ``v_sig,i = max_j (c_bar_ij - min(0, w_ij))``,
    ``c_bar_ij = (c_i + c_j)/2``, ``w_ij = v_ij . x_ij / r_ij``: half the viscosity's
    Monaghan signal speed ``max_j (c_i + c_j - 2 min(0, w_ij))`` (``beta = 2``, the
    default; with another ``beta`` it is half of that one's);
  - ``"signal"``: the viscosity's signal speed itself (sphverify's form before issue 24):
    twice the paper's, so ``alpha_loc`` is smaller where ``h^2 A`` is below ``v_sig^2``;
  - ``"sound"``: the sound speed ``c_i`` (Phantom, Price et al. 2018; SWIFT's SPHENIX,
    Borrow et al. 2022, read in their sources), ``tau_i`` staying the signal speed's: in
    a cold inflow the signal speeds are the approach speed and keep ``alpha_loc`` low at a
    strong shock (Noh 2-D: ~0.2 with ``"signal"``, measured), the sound speed does not.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Viscosity", "FORMS", "SWITCHES", "CD_SPEEDS"]

CD_SPEEDS = ("cd2010", "signal", "sound")

FORMS = ("monaghan97", "alphabeta")
SWITCHES = ("none", "balsara", "morris_monaghan", "cullen_dehnen")


@dataclass(frozen=True)
class Viscosity:
    form: str = "monaghan97"
    switch: str = "none"
    alpha: float = 1.0
    beta: float = 2.0
    alpha_min: float = 0.1
    alpha_max: float = 1.0
    epsilon: float = 0.01
    cd_speed: str = "cd2010"  # Cullen-Dehnen alpha_loc and tau: "cd2010" (the paper's), "signal", "sound"

    def __post_init__(self):
        if self.form not in FORMS:
            raise ValueError(f"unknown viscosity form {self.form!r}; choose one of {', '.join(FORMS)}")
        if self.switch not in SWITCHES:
            raise ValueError(f"unknown viscosity switch {self.switch!r}; choose one of {', '.join(SWITCHES)}")
        if self.cd_speed not in CD_SPEEDS:
            raise ValueError(f"cd_speed must be one of {', '.join(CD_SPEEDS)}, got {self.cd_speed!r}")
        if not (self.alpha >= 0 and self.beta >= 0 and 0 <= self.alpha_min <= self.alpha_max):
            raise ValueError("viscosity parameters must satisfy alpha, beta >= 0 and 0 <= alpha_min <= alpha_max")

    @property
    def needs_gradients(self) -> bool:
        return self.switch != "none"

    @property
    def time_dependent(self) -> bool:
        return self.switch in ("morris_monaghan", "cullen_dehnen")

    def initial_alpha(self, n):
        a0 = self.alpha if self.switch in ("none", "balsara") else self.alpha_min
        return np.full(n, a0)

    def pi_ij(self, w_ij, r_ij, rho_i, rho_j, c_i, c_j, h_i, h_j, alpha_ij):
        """``Pi_ij`` of each pair (zero for receding pairs), and the pair signal speed."""
        mu = np.minimum(w_ij, 0.0)
        rho_bar = 0.5 * (rho_i + rho_j)
        if self.form == "monaghan97":
            v_sig = c_i + c_j - self.beta * mu
            return -0.5 * alpha_ij * v_sig * mu / rho_bar, v_sig
        hbar = 0.25 * (h_i + h_j)
        mu_ab = hbar * mu * r_ij / (r_ij**2 + self.epsilon * hbar**2)
        c_bar = 0.5 * (c_i + c_j)
        v_sig = c_i + c_j - self.beta * mu
        return (-alpha_ij * c_bar * mu_ab + self.beta * mu_ab**2) / rho_bar, v_sig

    def balsara(self, div, curl, c, h):
        ad = np.abs(div)
        return ad / (ad + curl + 1e-4 * c / h)

    def evolve_alpha(self, alpha, dt, div, curl, c, h, v_sig, div_prev, dt_prev, shear2=None, R=None):
        """Advance the per-particle ``alpha_i`` over ``dt`` (time-dependent switches)."""
        if self.switch == "morris_monaghan":
            tau = h / (0.2 * c)
            source = np.maximum(-div, 0.0) * (self.alpha_max - alpha)
            # implicit in the decay term, so stable for any dt
            new = (alpha + dt * (source + self.alpha_min / tau)) / (1.0 + dt / tau)
            return np.clip(new, self.alpha_min, self.alpha_max)
        if self.switch == "cullen_dehnen":
            if div_prev is None or dt_prev is None:
                ddiv = np.zeros_like(div)
            else:  # dt_prev per particle with individual time steps (0: no previous step)
                ddiv = np.where(dt_prev > 0, (div - div_prev) / np.where(dt_prev > 0, dt_prev, 1.0), 0.0)
            if shear2 is not None and R is not None:  # Cullen & Dehnen (2010) eq. 18
                lim = (2.0 * (1.0 - np.clip(R, -1.0, 1.0)) ** 4 * div) ** 2
                xi = lim / (lim + shear2 + 1e-300)
            else:
                xi = div**2 / (div**2 + curl**2 + 1e-30)
            A = xi * np.maximum(-ddiv, 0.0)
            v_cd = 0.5 * v_sig if self.cd_speed == "cd2010" else v_sig  # the paper's signal speed, or ours
            speed = c if self.cd_speed == "sound" else v_cd
            alpha_loc = self.alpha_max * h**2 * A / (speed**2 + h**2 * A + 1e-300)
            alpha_loc = np.where(div < 0, alpha_loc, 0.0)
            tau = h / (2.0 * 0.05 * v_cd)
            decayed = alpha_loc + (alpha - alpha_loc) * np.exp(-dt / tau)
            new = np.where(alpha < alpha_loc, alpha_loc, decayed)
            return np.clip(new, self.alpha_min, self.alpha_max)
        return alpha
