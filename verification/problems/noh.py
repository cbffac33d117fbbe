"""The Noh (1987) implosion: the suite's rows ``noh1d`` and ``noh2d``, and the comparison
of another code's implosion.

Exact solution: :mod:`analytic.noh` (ambient pressure zero, shock speed ``(gamma-1)/2
u0``). The reference's set-up: a lattice filling ``|x| < 1`` (a ball in 2-D/3-D), open
boundary, inflow speed 1, compared inside ``r <= 0.3`` at t = 0.6 (shock at 0.2; the free
outer edge, at r = 0.4, stays outside the region).

Foreign snapshots: radial profiles about the centre. What the file determines, and is
read from it: the inflow speed ``u0`` (the median inflow speed of the cold particles, those
whose pressure is below a hundredth of the largest: the unshocked gas), the ambient
density (the cold gas's ``rho / (1 + u0 t / r)^(nu - 1)``, its density before the
geometric compression) and, in 2-D/3-D, the centre (the point the cold particles'
velocities converge on, by least squares). The region is ``r <= 0.75`` times the cold
gas's outer edge (its 99th-percentile radius: 0.3 in the reference's set-up), inside
``0.45 L`` in a box of side L.
"""
from __future__ import annotations

import numpy as np

from verification.checks.check import box_centre, radial, radial_comparison
from verification.problems.base import Option, Problem, given_vector, parameter, register
from verification.problems.shared import CONFIGS, SHOCK

COLD = 1e-2  # pressure below this fraction of the largest: the unshocked inflow
# the cold gas of a Noh run flows in at the inflow speed, the fastest in the file; cold gas
# moving at under this fraction of the fastest is gas at rest (a blast's ambient), not an inflow
STILL_INFLOW = 0.1


class NohFamily(Problem):
    family = "noh"
    scene = "noh"
    band = SHOCK
    options = {"rho0": Option("positive", "ambient density (default: from the file's unshocked gas)"),
               "u0": Option("positive", "noh inflow speed (default: from the file's unshocked gas)"),
               "centre": Option("vector", "centre X,Y[,Z] (default: where the inflow converges, else the box centre)")}
    coordinate_help = "r"

    def setup_options(self, scene):
        # the inflow's speed and density are 1; compared inside r = 0.3, where the free
        # outer edge (at r = 1 - t) does not reach by t = 0.6
        return {"u0": 1.0, "rho0": 1.0, "centre": (0.0,) * scene.dim, "region": (0.0, 0.3)}

    def snapshot_parameters(self, snap, given, t, gamma, notes):
        c0 = box_centre(snap)
        r, ur, _ = radial(snap, c0)
        cold = _cold(snap, ur)
        centre = _convergence_point(snap, c0, cold) if snap.dim > 1 and np.count_nonzero(cold) > snap.dim else None
        if centre is not None:
            r, ur, _ = radial(snap, centre)
        u0 = rho0 = None
        if np.count_nonzero(cold) >= 5:
            u0 = float(np.median(-ur[cold]))
            with np.errstate(divide="ignore", invalid="ignore"):
                pre = snap.rho[cold] / (1.0 + u0 * t / r[cold]) ** (snap.dim - 1)
            rho0 = float(np.median(pre[np.isfinite(pre)]))
        else:
            notes.append("no cold inflowing gas in the file: inflow speed and ambient density take their defaults")
        prec = 8.0 * snap.precision
        spread = float(np.std(-ur[cold])) if u0 is not None else 0.0
        return {"u0": parameter("u0", given.get("u0"), u0, 1.0, prec * (u0 or 1.0) + spread, notes,
                                "the inflow speed"),
                "rho0": parameter("rho0", given.get("rho0"), rho0, 1.0, prec * (rho0 or 1.0) + spread, notes,
                                  "the ambient density"),
                "centre": parameter("centre", given_vector(given, "centre", snap.dim),
                                    None if centre is None else tuple(centre), tuple(c0), 1e-3, notes,
                                    "the centre of the inflow")}

    def setup_mismatch(self, snap, t, gamma, params):
        r, ur, _ = radial(snap, params["centre"])
        cold = _cold(snap, ur)
        if np.count_nonzero(cold) < 5:
            return ("no cold gas flows in: the Noh solution's pre-shock inflow is absent (has the shock swept the "
                    "whole domain, or is this another problem?)")
        inflow = float(np.median(-ur[cold]))
        if not inflow > 0:
            return "the cold gas flows outward, not in: the Noh problem is a converging inflow"
        fastest = float(np.sqrt(np.max(np.einsum("nd,nd->n", snap.v, snap.v))))
        if inflow < STILL_INFLOW * fastest:
            return (f"the cold gas hardly moves (median inflow {inflow:.3g}, against {fastest:.3g} for the fastest gas): "
                    "the Noh problem's cold gas flows in at the inflow speed (a blast into gas at rest?)")
        return None

    def compare_snapshot(self, snap, t, gamma, params, region):
        from analytic import noh

        sol = noh.solve(gamma=gamma, nu=snap.dim, rho0=float(params["rho0"]), u0=float(params["u0"]))
        r, ur, _ = radial(snap, params["centre"])
        cold = _cold(snap, ur)
        edge = float(np.quantile(r[cold], 0.99)) if np.count_nonzero(cold) >= 5 else float(np.max(r))
        rmax = 0.75 * edge
        if snap.box is not None and bool(snap.periodic):
            rmax = min(rmax, 0.45 * float(np.min(snap.box)))
        return radial_comparison(snap, params["centre"], lambda s: sol.profile(s, t), rmax, region, "v_r",
                                 {"shock_radius": float(sol.shock_radius(t))})


def _cold(snap, ur):
    """The unshocked inflow: pressure below :data:`COLD` of the largest, moving inwards."""
    return (snap.P < COLD * float(np.max(snap.P))) & (ur < 0)


def _convergence_point(snap, c0, cold):
    """The point closest, in least squares, to the lines along the cold particles'
    velocities (where an implosion converges)."""
    d = snap.x[cold] - c0
    if snap.periodic and snap.box is not None:
        d -= snap.box * np.rint(d / snap.box)
    v = snap.v[cold]
    speed = np.sqrt(np.einsum("nd,nd->n", v, v))
    keep = speed > 0
    e = v[keep] / speed[keep, None]
    proj = np.eye(snap.dim)[None] - e[:, :, None] * e[:, None, :]  # (N, dim, dim)
    M = proj.sum(0)
    if np.linalg.cond(M) > 1e8:
        return None
    return c0 + np.linalg.solve(M, np.einsum("nij,nj->i", proj, d[keep]))


@register
class Noh1D(NohFamily):
    name = "noh1d"
    stress = {"tensile": {"Noh 1-D (cold inflow)": dict(dim=1, n=100)}}
    dim = 1
    title = "Noh implosion, 1-D (gamma 5/3, t 0.6)"
    literature = "~1 with wall heating at the centre (Noh 1987; Rosswog 2015)"

    def runs(self, tier):
        return [self.spec(label, CONFIGS[label], dim=1, n=n) for label in ("default", "energy")
                for n in ((50, 100, 200, 400) if tier == "full" else (50, 100, 200))]


@register
class Noh2D(NohFamily):
    # the measured reason printed under each failing row (a row keeps failing until the
    # method, not the band, changes)
    findings = {"cullen_dehnen": "the Cullen-Dehnen switch in a cold strong shock: v_sig^2 dominates h^2 A in "
               "alpha_loc, so alpha at the shock stays ~0.2 (alpha_max 1; 0.36 with alpha_max 2, "
               "measured at n = 32) and the inflow penetrates the shock (L1 rho ~3, not falling); "
               "with the sound speed in alpha_loc instead, as Phantom has it, alpha reaches 1 at "
               "the shock and the row converges (the cullen_dehnen_sound row)"}
    name = "noh2d"
    dim = 2
    title = "Noh implosion, 2-D (gamma 5/3, t 0.6)"
    literature = "<= 1 (wall heating, strong shock)"
    angular_momentum = True
    ranked = "l1_rho"
    cost_exponent = 2

    def runs(self, tier):
        # the Cullen-Dehnen switch in the full tier: its row fails (L1 rho ~3 at n = 16-32,
        # order 0.1): in a cold strong shock v_sig^2 dominates h^2 A, so alpha_loc stays ~0.2
        # at the shock (alpha_max 1; 0.36 with alpha_max 2, measured) and the gas penetrates it;
        # with the sound speed in alpha_loc instead (Phantom's form) alpha reaches 1 there
        full = tier == "full"
        labels = ("default", "wendland6_ngb100", "cullen_dehnen_sound") + (("cullen_dehnen",) if full else ())
        return [self.spec(label, CONFIGS[label], dim=2, n=n) for label in labels
                for n in ((20, 30, 40, 60) if full else (16, 24, 32))]
