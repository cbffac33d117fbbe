"""Equations of motion of grad-h SPH with artificial viscosity (physics.md sec. 3-4;
Springel & Hernquist 2002, eq. 7 and 10; Monaghan 1997).

For each unordered pair (i, j), ``e_ij = x_ij / r_ij``, ``dW_i = dW/dr(r_ij, h_i)``:

    pressure term  T_ij = f_i P_i/rho_i^2 dW_i + f_j P_j/rho_j^2 dW_j
    viscous term   V_ij = Pi_ij (dW_i + dW_j)/2                  (symmetrised kernel)
    dv_i/dt += -m_j (T_ij + V_ij) e_ij,   dv_j/dt += +m_i (T_ij + V_ij) e_ij

so each pair's forces are equal and opposite and along the line of centres: linear
and angular momentum are conserved to round-off. With ``w_ij = v_ij . e_ij``:

    du_i/dt += m_j w_ij (f_i P_i/rho_i^2 dW_i + V_ij/2)   (and j with f_j P_j/rho_j^2 dW_j)
    dA_i/dt  = (gamma - 1)/rho_i^(gamma-1) * (viscous part of du_i/dt)

The adiabatic part of ``du/dt`` is ``P_i/rho_i^2 d rho_i/dt``; it is returned in both
formulations so that the energy budget ``sum m v.a + sum m du/dt = 0`` can be checked.

Artificial conduction (Price 2008, JCP 227, 10040, eq. 28; optional, ``conduction =
alpha_u > 0``) diffuses thermal energy across contact discontinuities, where the pressure
is continuous but ``u`` jumps::

    du_i/dt += m_j alpha_u v_u (u_i - u_j) / rho_ij (dW_i + dW_j)/2,   v_u = sqrt(|P_i - P_j| / rho_ij)

(``dW < 0``: heat flows from the hotter particle; the pair's two terms cancel in
``sum m du/dt``, so energy stays conserved to round-off). It is non-adiabatic, so it is
part of ``du_dt_visc`` (the dissipative heating) and enters ``dA/dt``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .density import NeighbourCache
from .physics.kernels import Kernel
from .pairs.pairsum import Index, chunks, scatter_add, scatter_add_vec
from .physics.viscosity import Viscosity

__all__ = ["Derivatives", "compute_derivatives"]


@dataclass
class Derivatives:
    """a : (N, dim); du_dt, dA_dt, du_dt_visc, v_sig : (N,)."""

    a: np.ndarray
    du_dt: np.ndarray
    dA_dt: np.ndarray
    du_dt_visc: np.ndarray
    v_sig: np.ndarray


FAULTS = (None, "mass_slip", "receding_viscosity", "entropy_from_total", "switch_inverted", "absolute_velocity",
          "signal_gamma")


def compute_derivatives(kernel: Kernel, cache: NeighbourCache, m, rho, h, f, P, c, gamma,
                        viscosity: Viscosity | None, alpha=None, balsara=None,
                        grad_h: bool = True, antisymmetric: bool = True, fault: str | None = None,
                        backend: str = "numpy", conduction: float = 0.0, u=None, rho_g1=None,
                        rows=None) -> Derivatives:
    """Accelerations and heating of the real particles, or of the particles ``rows`` only
    (indices; in that order).

    ``viscosity=None`` skips the viscous terms entirely (isentropic scenes).
    ``grad_h=False`` sets ``f_i = 1`` and ``antisymmetric=False`` lets each particle of a
    pair feel only its own pressure (``2 f_i P_i/rho_i^2 dW_i``), so pair forces differ; both exist only as negative controls for the verification checks.
    ``fault`` seeds one realistic bug, also only as a negative control: ``mass_slip``
    (``m_i`` in place of ``m_j`` in each particle's acceleration), ``receding_viscosity``
    (receding pairs feel viscosity as if approaching), ``entropy_from_total`` (``dA/dt``
    from the whole ``du/dt``, adiabatic part included), ``switch_inverted`` (Balsara's
    factor used as ``1 - B``), ``absolute_velocity`` (the viscosity's ``v_ij . e_ij`` taken
    as ``v_i . e_ij``: not Galilean invariant), ``signal_gamma`` (the signal speed, so the time
    step and the viscosity, from the sound speed of gamma = 5/3 whatever the gas's). ``backend="numba"`` evaluates the same pair sums compiled
    (:mod:`.fast`); the negative controls always run here. ``conduction`` is Price's
    ``alpha_u`` (0: no conduction term), ``u`` the specific thermal energies it needs.
    ``rho_g1``: ``rho^(gamma-1)`` when the caller has it (:func:`.eos.powers`). With ``rows``
    and a selection of the list (individual time steps: the pairs touching them), the
    compiled sums read, clear and return only the rows the selection reaches.
    """
    if fault not in FAULTS:
        raise ValueError(f"unknown fault {fault!r}")
    switched = viscosity is not None and viscosity.switch != "none"  # alpha per particle
    alpha_const = None if switched or viscosity is None else float(alpha[0]) if len(alpha) else 0.0
    if backend == "numba" and fault is None and antisymmetric:
        return _compiled(kernel, cache, m, rho, h, f, P, c, gamma, viscosity, alpha if switched else None, alpha_const,
                         balsara if viscosity is not None else None, grad_h, conduction, u, rho_g1, rows)
    ext, pairs = cache.ext, cache.pairs
    n, p = ext.n_real, ext.parent
    n_ext, dim = ext.x.shape
    nu = kernel.dim
    fP = (f if grad_h else np.ones_like(f)) * P / rho**2
    inv_h = 1.0 / h
    # per-particle rows gathered once per pair end (through the parent map for ghosts);
    # a (k, N) layout keeps each gathered row contiguous
    # the sound speed of a wrong adiabatic index (5/3 whatever the gas's) in the signal speed
    c_sig = c * np.sqrt((5.0 / 3.0) / gamma) if fault == "signal_gamma" else c
    columns = {"inv_h": inv_h, "dnorm": kernel.sigma * inv_h ** (nu + 1), "fP": fP, "m": m, "c": c_sig}
    if viscosity is not None or conduction:
        columns.update(rho=rho, h=h)
    if conduction:
        columns.update(u=u, P=P)
    if switched:
        columns["alpha"] = alpha
    if viscosity is not None and balsara is not None:
        columns["balsara"] = balsara
    pairs = pairs.compact()
    K = {name: k for k, name in enumerate(columns)}
    props = ext.of_parents(np.vstack(list(columns.values())))
    a = np.zeros((n_ext, dim))
    du = np.zeros(n_ext)
    duv = np.zeros(n_ext)
    v_sig_ext = np.zeros(n_ext)
    vT = np.ascontiguousarray(ext.v.T)  # (dim, N_ext)
    for s in chunks(len(pairs)):
        i, j = pairs.i[s], pairs.j[s]
        Ii, Ij = Index(i), Index(j)
        Pi, Pj = props[:, i], props[:, j]
        r = pairs.r_ij[s]
        x_ij = pairs.x_ij[:, s]
        inv_r = 1.0 / np.where(r > 0, r, 1.0)
        v_ij = vT[:, i]
        v_ij -= vT[:, j]
        w = np.einsum("dp,dp->p", v_ij, x_ij)
        w *= inv_r                                      # v_ij . e_ij
        q_i = r * Pi[K["inv_h"]]
        q_j = r * Pj[K["inv_h"]]
        dW_i = kernel.dw_dq(q_i)
        dW_i *= Pi[K["dnorm"]]
        dW_j = kernel.dw_dq(q_j)
        dW_j *= Pj[K["dnorm"]]
        T_i = Pi[K["fP"]] * dW_i
        T_j = Pj[K["fP"]] * dW_j
        T = T_i + T_j
        m_i, m_j = Pi[K["m"]], Pj[K["m"]]
        if viscosity is not None:
            a_ij = alpha_const if alpha_const is not None else 0.5 * (Pi[K["alpha"]] + Pj[K["alpha"]])
            w_visc = -np.abs(w) if fault == "receding_viscosity" else w
            if fault == "absolute_velocity":  # v_i . e_ij: the "- v_j" forgotten
                w_visc = np.einsum("dp,dp->p", vT[:, i], x_ij) * inv_r
            Pi_ij, vs = viscosity.pi_ij(w_visc, r, Pi[K["rho"]], Pj[K["rho"]], Pi[K["c"]], Pj[K["c"]],
                                        Pi[K["h"]], Pj[K["h"]], a_ij)
            if balsara is not None:
                B_ij = 0.5 * (Pi[K["balsara"]] + Pj[K["balsara"]])
                Pi_ij = Pi_ij * ((1.0 - B_ij) if fault == "switch_inverted" else B_ij)
            V = 0.5 * Pi_ij * (dW_i + dW_j)
            T = T + V
            heat = 0.5 * V * w
            scatter_add(duv, Ii, m_j * heat)
            scatter_add(duv, Ij, m_i * heat)
        else:
            vs = Pi[K["c"]] + Pj[K["c"]]
        if conduction:  # Price (2008): heat flows down the u gradient at v_u = sqrt(|dP| / rho_ij)
            rho_bar = 0.5 * (Pi[K["rho"]] + Pj[K["rho"]])
            v_u = np.sqrt(np.abs(Pi[K["P"]] - Pj[K["P"]]) / rho_bar)
            flow = conduction * v_u * (Pi[K["u"]] - Pj[K["u"]]) / rho_bar * 0.5 * (dW_i + dW_j)
            scatter_add(duv, Ii, m_j * flow)
            scatter_add(duv, Ij, -m_i * flow)
        if antisymmetric:
            T_on_i = T_on_j = T
        else:  # broken on purpose: each side feels only its own pressure
            T_on_i, T_on_j = T - T_j + T_i, T - T_i + T_j
        m_on_i, m_on_j = (m_i, m_j) if fault == "mass_slip" else (m_j, m_i)
        scatter_add_vec(a, Ii, x_ij, -(m_on_i * T_on_i) * inv_r)   # e_ij = x_ij / r_ij
        scatter_add_vec(a, Ij, x_ij, (m_on_j * T_on_j) * inv_r)
        scatter_add(du, Ii, m_j * w * T_i)
        scatter_add(du, Ij, m_i * w * T_j)
        vs = np.where((q_i < 1.0) | (q_j < 1.0), vs, 0.0)  # skin pairs do not interact
        np.maximum.at(v_sig_ext, i, vs)
        np.maximum.at(v_sig_ext, j, vs)
    d = _finish(a, du, duv, v_sig_ext, n, c, rho, gamma, fault, rho_g1)
    return d if rows is None else Derivatives(**{k: v[rows] for k, v in d.__dict__.items()})


def _compiled(kernel, cache, m, rho, h, f, P, c, gamma, viscosity, alpha, alpha_const, balsara, grad_h, conduction,
              u, rho_g1, rows):
    """:func:`compute_derivatives` by the compiled sums (:func:`.fast.force_sums`), in the
    same arithmetic. With ``rows`` and a selection of the list (an individual step's few
    active particles), the sums read only the particles its pairs reach, and the
    derivatives are those of ``rows``."""
    from . import fast

    ext = cache.ext
    a, du, duv, v_sig = fast.force_sums(kernel, cache.pairs, ext.v, ext.parent, h, f, P, rho, c, m, alpha, alpha_const,
                                        balsara, viscosity, grad_h=grad_h, conduction=conduction, u=u, rows=rows)
    if rows is None:
        return _finish(a, du, duv, v_sig, ext.n_real, c, rho, gamma, None, rho_g1)
    return _finish(a, du, duv, v_sig, len(rows), c[rows], rho[rows], gamma, None,
                   None if rho_g1 is None else rho_g1[rows])


def _finish(a, du, duv, v_sig_ext, n, c, rho, gamma, fault, rho_g1=None):
    """The real particles' derivatives from the pair sums (the first ``n`` rows)."""
    v_sig = np.maximum(c, v_sig_ext[:n])
    du_visc = duv[:n]
    du_dt = du[:n] + du_visc
    rho_g1 = rho ** (gamma - 1.0) if rho_g1 is None else rho_g1
    dA_dt = (gamma - 1.0) / rho_g1 * (du_dt if fault == "entropy_from_total" else du_visc)
    return Derivatives(a=a[:n], du_dt=du_dt, dA_dt=dA_dt, du_dt_visc=du_visc, v_sig=v_sig)
