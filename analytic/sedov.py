"""Sedov-Taylor point blast (planar, cylindrical, spherical) in a cold medium of density
``rho0 r^-omega``: the standard, singular and vacuum families of Kamm & Timmes (2007).

The solution follows Kamm (2000), LA-UR-00-6055, and Kamm & Timmes (2007),
LA-UR-07-2849, "On efficient generation of numerically robust Sedov solutions".

Self-similarity
---------------
Energy ``E`` is released at ``r = 0``, ``t = 0`` into gas of density ``rho0 r^-omega``
(``0 <= omega < nu``) and zero pressure. With ``xg2 = nu + 2 - omega`` the shock radius is
``R(t) = (E t^2 / (alpha rho0))^(1/xg2)`` and its speed ``D = 2 R / (xg2 t)``. Behind the
strong shock (Rankine-Hugoniot, ``rho_1 = rho0 R^-omega`` ahead of it)

    rho_2 = rho_1 (gamma+1)/(gamma-1),  u_2 = 2 D/(gamma+1),  p_2 = 2 rho_1 D^2/(gamma+1).

Inside, with ``lambda = r/R``, the flow is ``rho = rho_2 g``, ``u = u_2 f``,
``p = p_2 h``; Kamm's closed form gives ``lambda, f, g, h`` as functions of the
similarity velocity ``V`` (``u = V r / t``) through

    x1 = a V,  x2 = b (c V - 1),  x3 = d (1 - e V),  x4 = b (1 - c V / gamma),
    lambda = x1^-a0 x2^-a2 x3^-a1,   f = x1 lambda,
    g = x1^(a0 omega) x2^(a3 + a2 omega) x3^(a4 + a1 omega) x4^a5,
    h = x1^(a0 nu) x3^(a4 + a1 (omega - 2)) x4^(1 + a5)

(Kamm 2000, eqs. 38-41). At the shock ``V = 4 / (xg2 (gamma+1))`` and every ``x_k = 1``.

Families (Kamm & Timmes 2007, sec. 2), from where the shock's ``V`` lies beside
``V* = 2 / (nu (gamma-1) + 2)``, the zero of ``x3``:

* **standard** (shock ``V < V*``): ``V`` runs down to ``2 / (xg2 gamma)`` at the centre
  (``x2 = 0``, ``lambda = 0``);
* **singular** (``V = V*``, i.e. ``omega = omega_2 = (3 nu - 2 + gamma (2 - nu)) /
  (gamma + 1)``; ``gamma = 7`` for a uniform spherical medium): ``f = lambda``,
  ``g = lambda^(nu-2)``, ``h = lambda^nu`` and ``alpha = 8 sigma / (nu xg2^2 (gamma^2-1))``;
* **vacuum** (shock ``V > V*``; ``gamma > 7`` when uniform and spherical): ``V`` runs up to
  ``2 / xg2`` at the vacuum boundary ``lambda_v`` (``x4 = 0``), inside which
  ``rho = u = p = 0``: the shocked gas is a shell.

The energy constant
-------------------
Total energy behind the shock, ``E = sigma int (rho u^2 / 2 + p/(gamma-1)) r^(nu-1) dr``,
gives

    alpha = 8 sigma / (xg2^2 (gamma^2 - 1)) * int (g f^2 + h) lambda^(nu-1) dlambda,

evaluated by quadrature in ``V`` (Kamm & Timmes 2007, sec. 3), from the centre or the
vacuum boundary to the shock. Checked against their Tables 4-9 (standard, singular and
vacuum cases) in the tests, and independently by the Euler-equation residuals of the
profiles, the energy integral and the swept mass.

Conventions
-----------
* Ambient pressure is zero; outside the shock the state is (rho0 r^-omega, 0, 0).
* ``nu = 1``: ``E`` is the energy per unit area of one half-space ``x >= 0``
  (``sigma = 1``, the Kamm & Timmes convention): a symmetric slab holding
  ``E_total`` has ``E = E_total / 2``. ``nu = 2``: ``E`` is per unit length
  (``sigma = 2 pi``). ``nu = 3``: ``sigma = 4 pi``.

Special points of the closed form
---------------------------------
Kamm's exponents are singular where ``nu (2 - gamma) = omega`` (``omega_3``; ``gamma = 2``
for ``omega = 0``) or ``2 (gamma - 1) + nu = gamma omega``, although the solution is
smooth in gamma there. Within ``|gamma - gamma_s| < 5e-5`` the profile and alpha are the
mean of the closed forms at ``gamma_s -+ 1e-4``, accurate to about 1e-8 relative (the
error is second order in the offset).
"""
from __future__ import annotations

from dataclasses import dataclass

import mpmath
import numpy as np

from ._validate import check_gamma, check_nu, check_positive

__all__ = ["SedovSolution", "solve"]

_SIGMA = {1: 1.0, 2: 2.0 * np.pi, 3: 4.0 * np.pi}
_GAMMA2_OFFSET = 1e-4
# Range of ln w covered: w from w_max e^-690 (about 1e-300 w_max) to w_max. Near the
# centre lambda ~ w^|a2|, so this reaches lambda < 1e-16 for every gamma > 1.05.
_LN_W_SPAN = 690.0


@dataclass(frozen=True)
class _Closed:
    """Kamm's closed form for one (gamma, nu, omega) of the standard or vacuum family.

    ``V`` is written from the inner end of its range so that the factor vanishing there
    is computed from ``w >= 0`` exactly: standard, ``V = V_in + w`` (``x2 = b c w`` at the
    centre); vacuum, ``V = V_in - w`` with ``V_in = 2 / (nu + 2 - omega)`` (``x4 = b c w /
    gamma`` at the vacuum boundary).
    """

    gamma: float
    nu: int
    omega: float = 0.0
    vacuum: bool = False

    def __post_init__(self):
        g, j, w = self.gamma, self.nu, self.omega
        xg2 = j + 2.0 - w
        denom2 = 2.0 * (g - 1.0) + j - g * w
        denom3 = j * (2.0 - g) - w
        a0 = 2.0 / xg2
        a2 = (1.0 - g) / denom2
        a1 = xg2 * g / (2.0 + j * (g - 1.0)) * (2.0 * denom3 / (g * xg2**2) - a2)
        a3 = (j - w) / denom2
        a4 = xg2 * (j - w) * a1 / denom3
        a5 = (w * (g + 1.0) - 2.0 * j) / denom3
        set_ = object.__setattr__
        for k, v in dict(a0=a0, a1=a1, a2=a2, a3=a3, a4=a4, a5=a5,
                         a=0.25 * xg2 * (g + 1.0), b=(g + 1.0) / (g - 1.0),
                         c=0.5 * xg2 * g,
                         d=xg2 * (g + 1.0) / (xg2 * (g + 1.0) - 2.0 * (2.0 + j * (g - 1.0))),
                         e=0.5 * (2.0 + j * (g - 1.0))).items():
            set_(self, k, v)
        v_shock = 4.0 / (xg2 * (g + 1.0))
        v_in = 2.0 / xg2 if self.vacuum else 2.0 / (xg2 * g)  # vacuum boundary: x4 = 0; centre: x2 = 0
        set_(self, "V_in", v_in)
        set_(self, "sign", -1.0 if self.vacuum else 1.0)  # dV/dw
        set_(self, "w_max", abs(v_shock - v_in))

    def logs(self, w):
        """ln x1..x4 at V = V_in + sign w, the vanishing factor computed from w exactly."""
        V = self.V_in + self.sign * w
        ln_x1 = np.log(self.a * V)
        ln_x3 = np.log(self.d * (1.0 - self.e * V))
        if self.vacuum:
            ln_x2 = np.log(self.b * (self.c * V - 1.0))
            ln_x4 = np.log(self.b * self.c * w / self.gamma)  # c V_in / gamma = 1
        else:
            ln_x2 = np.log(self.b * self.c * w)  # c V_in = 1
            ln_x4 = np.log(self.b * (1.0 - self.c * V / self.gamma))
        return ln_x1, ln_x2, ln_x3, ln_x4

    def ln_lambda(self, w):
        l1, l2, l3, _ = self.logs(w)
        return -self.a0 * l1 - self.a2 * l2 - self.a1 * l3

    def dln_lambda_dw(self, w):
        V = self.V_in + self.sign * w
        dx2 = 1.0 / w if not self.vacuum else self.c / (self.c * V - 1.0)  # d ln x2 / dV
        dlam_dV = -self.a0 / V - self.a2 * dx2 + self.a1 * self.e / (1.0 - self.e * V)
        return self.sign * dlam_dV

    def fgh(self, w):
        """lambda, f, g, h at V = V_in + sign w (Kamm 2000, eqs. 38-41 with omega)."""
        l1, l2, l3, l4 = self.logs(w)
        om, j = self.omega, self.nu
        lam = np.exp(-self.a0 * l1 - self.a2 * l2 - self.a1 * l3)
        f = np.exp(l1) * lam
        g = np.exp(self.a0 * om * l1 + (self.a3 + self.a2 * om) * l2 + (self.a4 + self.a1 * om) * l3 + self.a5 * l4)
        h = np.exp(self.a0 * j * l1 + (self.a4 + self.a1 * (om - 2.0)) * l3 + (1.0 + self.a5) * l4)
        return lam, f, g, h

    @property
    def lambda_inner(self) -> float:
        """The similarity radius where the flow begins: 0 (standard), the vacuum boundary."""
        return float(np.exp(self.ln_lambda(np.array([1e-300 * self.w_max]))[0])) if self.vacuum else 0.0

    def energy_integral(self):
        """int (g f^2 + h) lambda^(nu-1) dlambda over the flow. Integrated in w: the inner half
        in ln w (the centre or vacuum boundary, where a factor vanishes), the outer half in
        ln(w_max - w): near the singular family (gamma -> 7 in spherical geometry) the
        profile changes within 1e-4 of the shock's V, a layer ln w alone does not resolve."""
        def F(w):
            lam, f, g, h = self.fgh(w)
            return (g * f * f + h) * lam ** (self.nu - 1) * lam * self.dln_lambda_dw(w)
        top = np.log(0.5 * self.w_max)
        # Double-exponential (tanh-sinh) quadrature in double precision (mpmath's fp
        # context), on pieces that shrink towards the middle, where the integrand lives.
        # Not scipy.integrate: its import costs about 0.5 s of CPU per process here, paid
        # by every run and check of a blast.
        pieces = [top - _LN_W_SPAN, top - 60.0, top - 20.0, top - 5.0, top]
        inner = mpmath.fp.quad(lambda s: float(F(np.exp(s)) * np.exp(s)), pieces)
        outer = mpmath.fp.quad(lambda u: float(F(self.w_max - np.exp(u)) * np.exp(u)), pieces)
        return float(inner + outer)

    def w_of_lambda(self, lam_target):
        """Invert lambda(V) for an array of lambda_inner < lambda <= 1 (bracketed Newton in ln w)."""
        y = np.log(lam_target)
        s_hi_all = np.log(self.w_max)
        lo = np.full_like(y, s_hi_all - _LN_W_SPAN)
        hi = np.full_like(y, s_hi_all)
        s = np.full_like(y, s_hi_all - 1.0)
        for _ in range(200):
            w = np.exp(s)
            F = self.ln_lambda(w) - y
            dF = self.dln_lambda_dw(w) * w
            above = F > 0  # lambda increases with w from the inner end to the shock
            hi = np.where(above, s, hi)
            lo = np.where(above, lo, s)
            s_new = s - F / dF
            bad = ~((s_new > lo) & (s_new < hi))
            s_new = np.where(bad, 0.5 * (lo + hi), s_new)
            done = np.abs(s_new - s) <= 1e-15 * np.maximum(1.0, np.abs(s))
            s = s_new
            if np.all(done):
                break
        return np.exp(s)


@dataclass(frozen=True)
class SedovSolution:
    """The Sedov-Taylor solution for given parameters; build with :func:`solve`.

    ``family`` is ``"standard"``, ``"singular"`` or ``"vacuum"`` (Kamm & Timmes 2007);
    the ambient density is ``rho0 r^-omega``.
    """

    gamma: float
    nu: int
    energy: float
    rho0: float
    alpha: float
    omega: float = 0.0
    family: str = "standard"
    lambda_vacuum: float = 0.0  # the vacuum boundary over the shock radius (vacuum family)

    def shock_radius(self, t):
        """``R(t) = (E t^2 / (alpha rho0))^(1/(nu+2-omega))``."""
        t = np.asarray(t, dtype=float)
        if np.any(t <= 0):
            raise ValueError(f"time must be positive, got t={t}")
        return (self.energy * t**2 / (self.alpha * self.rho0)) ** (1.0 / (self.nu + 2 - self.omega))

    def shock_speed(self, t):
        return 2.0 * self.shock_radius(t) / ((self.nu + 2 - self.omega) * np.asarray(t, dtype=float))

    def vacuum_radius(self, t):
        """Radius inside which the density is zero (0 unless the vacuum family)."""
        return self.lambda_vacuum * self.shock_radius(t)

    def profile(self, r, t):
        """Density, radial velocity and pressure at radii ``r >= 0`` (any shape), time ``t``.

        Returns ``rho, u, p`` arrays of the shape of ``r``.
        """
        if not np.isscalar(t) and np.ndim(t) != 0:
            raise ValueError("profile takes a single time t")
        t = float(t)
        if not t > 0:
            raise ValueError(f"time must be positive, got t={t}")
        r = np.asarray(r, dtype=float)
        if np.any(r < 0) or not np.all(np.isfinite(r)):
            raise ValueError("radii must be finite and non-negative")
        R = float(self.shock_radius(t))
        D = float(self.shock_speed(t))
        g_ = self.gamma
        rho1 = self.rho0 * R ** (-self.omega)  # ambient density just ahead of the shock
        rho2 = rho1 * (g_ + 1.0) / (g_ - 1.0)
        u2 = 2.0 * D / (g_ + 1.0)
        p2 = 2.0 * rho1 * D * D / (g_ + 1.0)

        with np.errstate(divide="ignore"):
            rho = self.rho0 * r ** (-self.omega) if self.omega else np.full(r.shape, self.rho0)
        rho = np.array(rho, dtype=float)
        u = np.zeros(r.shape)
        p = np.zeros(r.shape)
        lam = r / R
        inside = lam <= 1.0
        if np.any(inside):
            f, g, h = _shape(self, lam[inside])
            rho[inside], u[inside], p[inside] = rho2 * g, u2 * f, p2 * h
        return rho, u, p


def _family(gamma, nu, omega):
    """Standard, singular or vacuum: where the shock's V lies beside V* = 1/e, the zero of
    x3 (Kamm & Timmes 2007, sec. 2; omega_2 = (3 nu - 2 + gamma (2 - nu)) / (gamma + 1))."""
    v_shock = 4.0 / ((nu + 2.0 - omega) * (gamma + 1.0))
    v_star = 2.0 / (nu * (gamma - 1.0) + 2.0)
    if abs(v_shock - v_star) <= 1e-9 * v_star:
        return "singular"
    return "standard" if v_shock < v_star else "vacuum"


def _special_offsets(gamma, nu, omega):
    """Points where Kamm's exponents are singular although the solution is smooth in gamma:
    ``nu (2 - gamma) = omega`` (omega_3; gamma = 2 for omega = 0) and
    ``2 (gamma - 1) + nu = gamma omega``. Returns the gammas to average, or None."""
    for denom in (nu * (2.0 - gamma) - omega, 2.0 * (gamma - 1.0) + nu - gamma * omega):
        if abs(denom) < 0.5 * _GAMMA2_OFFSET * nu:
            return (gamma - _GAMMA2_OFFSET, gamma + _GAMMA2_OFFSET)
    return None


def _shape(sol: SedovSolution, lam):
    """Kamm's f, g, h at similarity radii ``0 <= lam <= 1`` (zero in a vacuum)."""
    if sol.family == "singular":  # Kamm & Timmes: f = lambda, g = lambda^(nu-2), h = lambda^nu
        return lam.copy(), lam ** (sol.nu - 2.0) if sol.nu != 2 else np.ones_like(lam), lam**sol.nu
    near = _special_offsets(sol.gamma, sol.nu, sol.omega)
    if near is not None:  # mean of the neighbours' shapes
        shapes = [_closed_shape(_Closed(g, sol.nu, sol.omega, sol.family == "vacuum"), lam) for g in near]
        return tuple(0.5 * (a + b) for a, b in zip(*shapes))
    return _closed_shape(_Closed(sol.gamma, sol.nu, sol.omega, sol.family == "vacuum"), lam)


def _closed_shape(cf: _Closed, lam):
    f, g, h = np.zeros(lam.shape), np.zeros(lam.shape), np.zeros(lam.shape)
    pos = lam > cf.lambda_inner
    if np.any(pos):
        w = cf.w_of_lambda(lam[pos])
        _, f[pos], g[pos], h[pos] = cf.fgh(w)
    if not cf.vacuum and not np.all(pos):  # the centre: rho -> 0, u -> 0, p -> p_2 h(0)
        _, _, _, h0 = cf.fgh(np.array([1e-300 * cf.w_max]))
        h[~pos] = h0[0]
    return f, g, h


def _alpha(gamma: float, nu: int, omega: float, family: str) -> float:
    xg2 = nu + 2.0 - omega
    if family == "singular":  # int_0^1 (lambda^nu + lambda^nu) lambda^(nu-1) dlambda = 1/nu
        integral = 1.0 / nu
    else:
        integral = _Closed(gamma, nu, omega, family == "vacuum").energy_integral()
    return 8.0 * _SIGMA[nu] * integral / (xg2**2 * (gamma**2 - 1.0))


def solve(gamma=1.4, nu=3, energy=1.0, rho0=1.0, omega=0.0) -> SedovSolution:
    """Sedov-Taylor solution for adiabatic index ``gamma``, geometry ``nu``
    (1 planar, 2 cylindrical, 3 spherical), blast energy ``energy`` (conventions in
    the module docstring) and ambient density ``rho0 r^-omega`` (``0 <= omega < nu``).
    """
    gamma = check_gamma(gamma)
    nu = check_nu(nu)
    energy = check_positive(energy, "energy")
    rho0 = check_positive(rho0, "rho0")
    omega = float(omega)
    if not (np.isfinite(omega) and 0.0 <= omega < nu):
        raise ValueError(f"omega must be in [0, nu) = [0, {nu}) (finite swept mass), got {omega}")
    try:
        return _solve(gamma, nu, energy, rho0, omega)
    except (OverflowError, ZeroDivisionError) as exc:
        raise ValueError(f"gamma = {gamma}, nu = {nu}, omega = {omega}: the closed form cannot be evaluated in "
                         f"double precision ({exc}); use a gamma nearer the physical range") from None


def _solve(gamma, nu, energy, rho0, omega) -> SedovSolution:
    family = _family(gamma, nu, omega)
    near = _special_offsets(gamma, nu, omega) if family != "singular" else None
    if near is not None:
        if any(_family(g, nu, omega) != family for g in near):
            raise ValueError(f"gamma = {gamma}, omega = {omega} is both a singular point of the closed "
                             "form and a family boundary: move either by 1e-3")
        alpha = 0.5 * sum(_alpha(g, nu, omega, family) for g in near)
    else:
        alpha = _alpha(gamma, nu, omega, family)
    lam_v = _Closed(gamma, nu, omega, True).lambda_inner if family == "vacuum" else 0.0
    return SedovSolution(gamma=gamma, nu=nu, energy=energy, rho0=rho0, alpha=alpha, omega=omega,
                         family=family, lambda_vacuum=lam_v)
