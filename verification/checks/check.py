"""Judge a snapshot against an exact solution: the verdict behind ``sphverify check``.

Errors are the volume-weighted particle L1 of :mod:`verification.errors`
(``sum V_i |q_i - q_exact(x_i)| / sum V_i``, ``V_i = m_i / rho_i``) over the comparison
region, for density, velocity (the component the exact solution describes) and
pressure.

Default comparison regions:

* ``sod`` in a periodic box of length L (SWIFT's SodShock_1D: [0, 2], interfaces at 1
  and at 0 = 2): the interface is the box centre ``x0``, and the region is
  ``|x - x0| <= L/4``, which only the first interface's waves reach (for SWIFT's setup,
  [0.5, 1.5] at t = 0.2); a warning is given when the exact waves have left it.
* ``sod`` between walls (PySPH), or when the file gives no periodic box: interface at
  the tube's middle unless ``--x0`` is given, region the inner 80% of the tube, whose
  ends are taken half a particle spacing beyond the outermost particles (``x0 = 0`` and
  ``|x| <= 0.4`` for PySPH's [-0.5, 0.5]). GADGET/GIZMO files do not record whether the
  box was periodic; a file with a ``BoxSize`` is taken as periodic (``--open`` says
  otherwise).
* ``sedov``, ``noh``, ``gresho``: radial profiles about ``centre`` (box centre by
  default; the origin for noh without a box), region ``r <= 0.45 L`` (sedov, gresho)
  or ``r <= 0.3`` (noh, the free outer edge of its ball stays outside).
* ``soundwave``: everything, along x.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analytic import gresho, noh, riemann, soundwave

from verification.checks.errors import particle_errors
from verification.readers.snapshots import Snapshot

__all__ = ["PROBLEMS", "check_snapshot", "CheckResult"]

PROBLEMS = ("sod", "sedov", "noh", "gresho", "soundwave")
DEFAULT_GAMMA = {"sod": 1.4, "sedov": 5.0 / 3.0, "noh": 5.0 / 3.0, "gresho": 5.0 / 3.0, "soundwave": 5.0 / 3.0}


@dataclass
class CheckResult:
    summary: dict
    s: np.ndarray
    values: dict       # particle rho, u, p
    exact: dict        # exact rho, u, p at the particles
    region: np.ndarray
    curve: dict        # a fine exact profile for plotting: s, rho, u, p


def _radial(snap: Snapshot, centre):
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


def thermodynamic_consistency(snap: Snapshot, gamma: float, stored: dict, tol=None) -> dict:
    """How far the stored thermodynamic fields are from the ideal-gas relations
    ``P = (gamma-1) rho u``, ``P = A rho^gamma``, ``c = sqrt(gamma P / rho)``, each only
    where the file holds both sides: the largest relative deviation over the particles.
    Judged (``passed``) only against a given ``tol``; codes write fields from different
    stages of a step (SWIFT's SPHENIX Entropies deviate by ~1%, PySPH's adke p from
    (gamma-1) rho e by ~2e-3 in the files here), so there is no universal default."""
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
        out[name] = {"max_relative_deviation": worst, "tolerance": tol,
                     "passed": None if tol is None else bool(worst <= tol),
                     "message": f"{name}: max relative deviation {worst:.3e}" +
                                ("" if tol is None else f" (tolerance {tol:.1e})")}
    return out


def check_snapshot(snap: Snapshot, problem: str, *, gamma=None, left=None, right=None, x0=None, time=None,
                   region=None, centre=None, energy=1.0, rho0=1.0, amplitude=1e-4, p0=None,
                   wavelength=1.0, periodic=None, thermo_tol=None) -> CheckResult:
    """Compare ``snap`` with the exact solution of ``problem``; see the module docstring.
    ``periodic`` overrides what the file says (or what is assumed) about its box."""
    if periodic is not None:
        snap.periodic = bool(periodic)
    if problem not in PROBLEMS:
        raise ValueError(f"unknown problem {problem!r}; choose one of {', '.join(PROBLEMS)}")
    t = snap.time if time is None else float(time)
    if t is None:
        raise ValueError(f"{snap.path}: the file holds no time: give --time")
    if not t > 0 and problem not in ("gresho",):
        raise ValueError(f"{snap.path}: time must be positive to compare with the exact solution, got {t}")
    stored = {"u": snap.u is not None, "P": snap.P is not None}
    g = float(gamma) if gamma is not None else (snap.gamma if snap.gamma is not None else DEFAULT_GAMMA[problem])
    gamma_source = "flag" if gamma is not None else ("file" if snap.gamma is not None else "default")
    if not g > 1:
        raise ValueError(f"gamma must be greater than 1, got {g}")
    snap.with_gamma(g)
    if snap.P is None:
        raise ValueError(f"{snap.path}: holds neither pressures nor internal energies")
    notes = []
    info = {}
    if problem == "sod":
        L_state = tuple(left) if left is not None else (1.0, 0.0, 1.0)
        R_state = tuple(right) if right is not None else (0.125, 0.0, 0.1)
        sol = riemann.solve(L_state, R_state, gamma=g)
        s = snap.x[:, 0]
        u = snap.v[:, 0]
        periodic = bool(snap.periodic) and snap.box is not None
        if periodic:
            lo = float(snap.box_lower[0]) if snap.box_lower is not None else 0.0
            Lx = float(snap.box[0])
            xc = lo + 0.5 * Lx if x0 is None else float(x0)
            reg = (xc - 0.25 * Lx, xc + 0.25 * Lx)
            layout = "periodic, two interfaces"
        else:
            # the tube's ends: half a particle spacing beyond the outermost particles;
            # the diaphragm defaults to the tube's middle (0 for PySPH's [-0.5, 0.5])
            xs = np.sort(s)
            da = float(xs[1] - xs[0]) if xs.size > 1 else 0.0
            db = float(xs[-1] - xs[-2]) if xs.size > 1 else 0.0
            a, b = float(xs[0]) - 0.5 * da, float(xs[-1]) + 0.5 * db
            # walls sit at round numbers (PySPH: +-0.5); snap the estimate when one is near
            ra, rb = round(a, 2), round(b, 2)
            a = ra if abs(a - ra) < 0.5 * da else a
            b = rb if abs(b - rb) < 0.5 * db else b
            xc = 0.5 * (a + b) if x0 is None else float(x0)
            reg = (a + 0.1 * (b - a), b - 0.1 * (b - a))
            layout = "walls/open, one interface"
        if region is not None:
            reg = tuple(region)
        sp = sol.speeds
        reach = (xc + min(sp.left_head, sp.left_tail) * t, xc + max(sp.right_head, sp.right_tail) * t)
        if periodic and region is None and (reach[0] < reg[0] or reach[1] > reg[1]):
            notes.append(f"the exact waves reach [{reach[0]:.3g}, {reach[1]:.3g}], beyond the region "
                         f"[{reg[0]:.3g}, {reg[1]:.3g}]: the second interface's waves may interfere")
        rho_e, u_e, p_e, _ = sol.sample(s, t, x0=xc)
        mask = (s >= reg[0]) & (s <= reg[1])
        fine = np.linspace(reg[0], reg[1], 2001)
        cr, cu, cp, _ = sol.sample(fine, t, x0=xc)
        info.update(x0=xc, region=list(reg), layout=layout, left=list(L_state), right=list(R_state),
                    coordinate="x", velocity="v_x")
    elif problem in ("sedov", "noh", "gresho"):
        if centre is not None:
            c = np.asarray(centre, float)
        elif snap.box is not None:
            c = (snap.box_lower if snap.box_lower is not None else 0.0) + 0.5 * snap.box
        else:
            c = np.zeros(snap.dim)
        if problem == "sedov":
            from analytic import sedov  # scipy.integrate: imported only for blasts

            sol = sedov.solve(gamma=g, nu=snap.dim, energy=energy, rho0=rho0)
            prof = lambda r: sol.profile(r, t)
            rmax = 0.45 * float(np.min(snap.box)) if snap.box is not None else 1.2 * float(sol.shock_radius(t))
            info["shock_radius"] = float(sol.shock_radius(t))
        elif problem == "noh":
            sol = noh.solve(gamma=g, nu=snap.dim, rho0=rho0)
            prof = lambda r: sol.profile(r, t)
            rmax = 0.3
            info["shock_radius"] = sol.shock_radius(t)
        else:
            if snap.dim != 2:
                raise ValueError(f"{snap.path}: the Gresho vortex is 2-D, the file is {snap.dim}-D")
            sol = gresho.solve(rho0=rho0, p0=5.0 if p0 is None else p0)
            prof = lambda r: sol.profile(r)
            rmax = 0.5
        r, ur, vphi = _radial(snap, c)
        s, u = r, (vphi if problem == "gresho" else ur)
        rho_e, u_e, p_e = prof(s)
        lo_r, hi_r = (0.0, rmax) if region is None else tuple(region)
        mask = (s >= lo_r) & (s <= hi_r)
        fine = np.linspace(lo_r, hi_r, 2001)
        cr, cu, cp = prof(fine)
        info.update(centre=list(map(float, c)), region=[lo_r, hi_r], coordinate="r",
                    velocity="v_phi" if problem == "gresho" else "v_r")
    else:
        base_p0 = 0.6 if p0 is None else p0
        sol = soundwave.solve(gamma=g, rho0=rho0, p0=base_p0, amplitude=amplitude, wavelength=wavelength)
        s, u = snap.x[:, 0], snap.v[:, 0]
        rho_e, u_e, p_e = sol.profile(s, t)
        mask = np.ones(snap.n, bool) if region is None else (s >= region[0]) & (s <= region[1])
        fine = np.linspace(s.min(), s.max(), 2001)
        cr, cu, cp = sol.profile(fine, t)
        info.update(region=[float(s.min()), float(s.max())], coordinate="x", velocity="v_x")
    if not np.any(mask):
        raise ValueError(f"{snap.path}: no particles in the comparison region {info.get('region')}: "
                         f"does the problem fit the data?")
    V = snap.m / snap.rho
    summary = {"file": snap.path, "code": snap.code, "problem": problem, "time": t, "gamma": g,
               "gamma_source": gamma_source, "dim": snap.dim, "n": int(np.count_nonzero(mask)),
               "n_total": snap.n}
    for key, q, qe in (("rho", snap.rho, rho_e), ("u", u, u_e), ("p", snap.P, p_e)):
        e = particle_errors(q, qe, V, mask)
        summary[f"l1_{key}"] = e["l1"]
        summary[f"l2_{key}"] = e["l2"]
        summary[f"linf_{key}"] = e["linf"]
        summary[f"l1_{key}_count"] = e["l1_count"]
    summary.update(info)
    summary["l1_definition"] = ("volume-weighted mean over the particles in the region: "
                                "sum_i V_i |q_i - q_exact(x_i)| / sum_i V_i, V_i = m_i / rho_i; "
                                "l1_*_count is the plain particle mean")
    summary["notes"] = notes
    summary["consistency"] = thermodynamic_consistency(snap, g, stored, thermo_tol)
    summary["consistent"] = all(item["passed"] is not False for item in summary["consistency"].values())
    return CheckResult(summary=summary, s=s, values={"rho": snap.rho, "u": u, "p": snap.P},
                       exact={"rho": rho_e, "u": u_e, "p": p_e}, region=mask,
                       curve={"s": fine, "rho": cr, "u": cu, "p": cp})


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
