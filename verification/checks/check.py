"""The parts of judging a snapshot against an exact solution that every problem shares:
the comparison a problem makes of a file (:class:`SnapshotComparison`), the result
``sphverify check`` reports (:class:`CheckResult`), the thermodynamic consistency of the
stored fields, radial coordinates about a centre, and the plot.

Errors are the volume-weighted particle L1 of :mod:`verification.checks.errors`
(``sum V_i |q_i - q_exact(x_i)| / sum V_i``, ``V_i = m_i / rho_i``) over the comparison
region, for density, velocity (the component the exact solution describes) and
pressure. Each problem's comparison (its region, coordinate, default gamma, and which of
its parameters the file determines) is declared in its module in
:mod:`verification.problems`; :mod:`verification.studies.check` runs it.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from verification.readers import Snapshot

__all__ = ["SnapshotComparison", "CheckResult", "radial", "radial_comparison", "box_centre", "thermodynamic_consistency",
           "default_tolerances", "plot_check"]


@dataclass
class SnapshotComparison:
    """A problem's comparison of a snapshot: the particles' profile coordinate ``s`` and
    velocity component ``u``, the exact ``rho, u, p`` at ``s``, the ``region`` compared,
    a fine exact ``curve`` (``s``, ``rho``, ``u``, ``p``) for plots, ``info`` for the
    summary (region, coordinate and velocity names, the set-up's geometry), and ``profile``,
    the exact ``(rho, u, p)`` as a function of ``s`` (the binned-profile L1s evaluate it at
    the bin centres; None where the particles' binned mean has no exact profile in ``s``)."""

    s: np.ndarray
    u: np.ndarray
    rho_exact: np.ndarray
    u_exact: np.ndarray
    p_exact: np.ndarray
    region: np.ndarray
    curve: dict
    info: dict = field(default_factory=dict)
    profile: Callable | None = None


@dataclass
class CheckResult:
    summary: dict
    s: np.ndarray
    values: dict       # particle rho, u, p
    exact: dict        # exact rho, u, p at the particles
    region: np.ndarray
    curve: dict        # a fine exact profile for plotting: s, rho, u, p
    profile: Callable | None = None  # the exact rho, u, p as a function of s


def radial(snap: Snapshot, centre):
    """Distance ``r`` from ``centre`` (periodic images where the box is periodic), the
    radial velocity and, in 2-D, the azimuthal velocity."""
    d = snap.x - np.asarray(centre)[: snap.dim]
    if snap.periodic and snap.box is not None:
        d -= snap.box * np.rint(d / snap.box)
    r = np.sqrt(np.einsum("nd,nd->n", d, d))
    with np.errstate(invalid="ignore", divide="ignore"):
        ur = np.where(r > 0, np.einsum("nd,nd->n", snap.v, d) / np.where(r > 0, r, 1.0), 0.0)
        if snap.dim == 2:
            vphi = np.where(r > 0, (d[:, 0] * snap.v[:, 1] - d[:, 1] * snap.v[:, 0]) / np.where(r > 0, r, 1.0), 0.0)
        else:
            vphi = np.zeros_like(r)
    return r, ur, vphi


def box_centre(snap: Snapshot):
    """The centre of the file's box (the origin when it has none)."""
    if snap.box is not None:
        return (snap.box_lower if snap.box_lower is not None else 0.0) + 0.5 * snap.box
    return np.zeros(snap.dim)


def radial_comparison(snap, centre, profile, rmax, region, velocity, info):
    """A radial comparison about ``centre`` over ``[0, rmax]`` (or the given region)."""
    r, ur, vphi = radial(snap, centre)
    u = vphi if velocity == "v_phi" else ur
    rho_e, u_e, p_e = profile(r)
    lo, hi = (0.0, rmax) if region is None else tuple(region)
    fine = np.linspace(lo, hi, 2001)
    cr, cu, cp = profile(fine)
    return SnapshotComparison(r, u, rho_e, u_e, p_e, (r >= lo) & (r <= hi), {"s": fine, "rho": cr, "u": cu, "p": cp},
                              {"centre": [float(c) for c in np.asarray(centre, float)], "region": [lo, hi],
                               "coordinate": "r", "velocity": velocity, **info}, profile)


# Relations a code's files satisfy to their own precision, measured, so that they are judged
# by default (tolerance DEFAULT_EPS times the file's unit round-off, ``Snapshot.precision``):
# * SWIFT with SPHENIX: Pressures = (gamma-1) rho u to 1.0 float32 round-off (1.19e-7 in the
#   SodShock_1D files of tests/data/swift, 450-1800 particles);
# * sphverify: P = (gamma-1) rho u to 1 double round-off (2.2e-16), P = A rho^gamma exactly.
# No default where a code writes the two sides at different stages of a step, or another
# quantity under the name: SWIFT's Entropies (~1% from P / rho^gamma), PySPH's p and cs
# (~2e-3 from (gamma-1) rho e: the previous evaluation's), a smoothed pressure (pressure-
# energy SPH), and any code or scheme not listed (Phantom and GADGET-4 store no pressures).
DEFAULT_EPS = 8.0
CONSISTENT = {("SWIFT", "SPHENIX"): ("P=(gamma-1)rho u",),
              ("sphverify", None): ("P=(gamma-1)rho u", "P=A rho^gamma")}


def default_tolerances(snap: Snapshot) -> dict:
    """The relations judged by default in ``snap`` and their tolerances (see :data:`CONSISTENT`)."""
    for (code, scheme), relations in CONSISTENT.items():
        if snap.code == code and (scheme is None or (snap.scheme or "").startswith(scheme)):
            return {name: DEFAULT_EPS * snap.precision for name in relations}
    return {}


def thermodynamic_consistency(snap: Snapshot, gamma: float, stored: dict, tol=None) -> dict:
    """How far the stored thermodynamic fields are from the ideal-gas relations
    ``P = (gamma-1) rho u``, ``P = A rho^gamma``, ``c = sqrt(gamma P / rho)``, each only
    where the file holds both sides: the largest relative deviation over the particles.
    Judged (``passed``) against ``tol`` when given, else against the default of the
    relations the file's code and scheme satisfy to their precision
    (:func:`default_tolerances`); the others are reported only."""
    defaults = {} if tol is not None else default_tolerances(snap)
    out = {}
    pairs = []
    if stored["u"] and stored["P"]:
        pairs.append(("P=(gamma-1)rho u", snap.P, (gamma - 1.0) * snap.rho * snap.u))
    if "A" in snap.extra and snap.P is not None:
        pairs.append(("P=A rho^gamma", snap.P, snap.extra["A"] * snap.rho**gamma))
    if "c" in snap.extra and snap.P is not None:
        with np.errstate(invalid="ignore"):
            pairs.append(("c=sqrt(gamma P/rho)", snap.extra["c"], np.sqrt(gamma * snap.P / snap.rho)))
    for name, a, b in pairs:
        with np.errstate(invalid="ignore", divide="ignore"):
            dev = np.abs(a - b) / np.maximum(np.abs(a), np.abs(b))
        dev = np.where(np.isfinite(dev), dev, np.where(a == b, 0.0, np.inf))
        worst = float(np.max(dev)) if dev.size else 0.0
        limit = tol if tol is not None else defaults.get(name)
        source = "" if limit is None else (" given" if tol is not None else
                                           f" = {DEFAULT_EPS:g} x the file's round-off, by default for {snap.code}")
        out[name] = {"max_relative_deviation": worst, "tolerance": limit,
                     "passed": None if limit is None else bool(worst <= limit),
                     "message": f"{name}: max relative deviation {worst:.3e}" +
                                ("" if limit is None else f" (tolerance {limit:.1e}{source})")}
    return out


def plot_check(result: CheckResult, path):
    """Particles over the exact profile: density, velocity, pressure side by side."""
    from verification.output.plotting import pyplot, save_png

    plt = pyplot()
    sm = result.summary
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    labels = {"rho": "density", "u": sm.get("velocity", "velocity"), "p": "pressure"}
    reg = result.region
    lo, hi = sm["region"]
    pad = 0.05 * (hi - lo)
    near = ~reg & (result.s >= lo - pad) & (result.s <= hi + pad)
    for ax, key in zip(axes, ("rho", "u", "p")):
        ax.plot(result.s[near], result.values[key][near], ".", ms=2, color="0.7", label="outside region")
        ax.plot(result.s[reg], result.values[key][reg], ".", ms=2.5, color="C0", label=f"{sm['code']} particles")
        ax.plot(result.curve["s"], result.curve[key], "-", color="k", lw=1.2, label="exact")
        ax.set_xlabel(sm.get("coordinate", "x"))
        ax.set_ylabel(labels[key])
        ax.set_title(f"L1 = {sm['l1_' + key]:.3e}")
        ax.set_xlim(lo - pad, hi + pad)
    axes[0].legend(fontsize=8, loc="best")
    fig.suptitle(f"{sm['problem']}: {sm['file']}  (t = {sm['time']:.4g}, gamma = {sm['gamma']:.4g}, "
                 f"{sm['n']} particles compared)", fontsize=10)
    return save_png(fig, path, dpi=110)
