"""The square test (Saitoh & Makino 2013; Hopkins 2015): the suite's row family
``square``: a square of density 4 at rest (or moving) in gas of density 1 at the same
pressure. The exact solution is the initial state carried with the flow: the contact's
pressure blip (``max |P/p0 - 1|``) and the square's deformation (the fraction of its
particles outside it, plus the outer particles inside, over its count) are the method's
errors, measured over time, not judged against a band. With the viscosity on, the square
at rest (``viscous``) and moving at speed 1 along the diagonal (``moving``) must agree to
round-off over the run's first half: SPH is Galilean invariant (pairwise forces of
relative positions and velocities, a time step from relative signal speeds).

Foreign runs are judged from a series of snapshots (``check`` or ``converge`` with the
run's files): the first snapshot names the square's particles (by ``ParticleIDs``, those
inside the square at that time), and every snapshot gives the blip and the deformation.
The file determines the pressure ``p0`` (the median pressure), the inner density (the
median density inside over the median outside) and the velocity (the mass-weighted mean).
"""
from __future__ import annotations

import numpy as np

from verification.checks.check import SnapshotComparison
from verification.checks.verdict import Check
from verification.problems.base import Monitor, Option, Problem, finest_with, parameter, register
from verification.checks.measures import at_times
from verification.problems.shared import CONFIGS

SAMPLES = 5               # blip and deformation at t = 0 and this many equal intervals
# Galilean invariance is judged against round-off (see galilean_checks): the larger of
# K_GALILEAN eps sqrt(N) and SPREAD_MARGIN times the code's own spread between two runs that
# differ by an exact symmetry (the square at rest, and translated)
K_GALILEAN = 16.0
SPREAD_MARGIN = 10.0
VIOLATION = 0.1           # what a scheme that is not Galilean invariant shows (advection error, absolute-velocity viscosity)


def shift_of(n) -> float:
    """The translation of the ``shifted`` square at resolution ``n``: a third of a lattice
    spacing, so that no particle lands on the square's edge."""
    return 1.0 / (3.0 * n)


def square_measures(inside, P, p0, mine) -> dict:
    """The blip ``max |P/p0 - 1|`` and the deformation of a state: ``inside`` whether each
    particle is inside the carried square, ``mine`` whether it is one of the square's."""
    misplaced = np.count_nonzero(mine & ~inside) + np.count_nonzero(~mine & inside)
    return {"pressure_blip": float(np.max(np.abs(P / p0 - 1.0))), "deformation": misplaced / np.count_nonzero(mine)}


class SquareHistory(Monitor):
    """Blip and deformation at :data:`SAMPLES` times (ids ``1..n_inner`` are the square's,
    as the scene numbers them; ``ids``: the particles' ids where the state has none)."""

    def __init__(self, scene, ids=None):
        from reference.scenes import end_time

        self.scene, self.ids, self.history = scene, ids, []
        self.tick = at_times(end_time(scene), SAMPLES, self._record)

    def _record(self, s):
        ids = s.ids if self.ids is None else self.ids
        m = square_measures(self.scene.inside(s.x, s.t), s.P, self.scene.p0, np.asarray(ids) <= self.scene.n_inner)
        self.history.append({"t": float(s.t), **m})

    def observe(self, state, sim=None):
        self.tick(state.t, state)

    def result(self):
        return {"square_history": self.history}


def _history_difference(a, b, t_half) -> tuple:
    """The largest differences of blip and deformation between two histories up to ``t_half``."""
    pairs = [(h, g) for h, g in zip(a["square_history"], b["square_history"]) if h["t"] <= t_half * (1 + 1e-9)]
    return (max(abs(h["pressure_blip"] - g["pressure_blip"]) for h, g in pairs),
            max(abs(h["deformation"] - g["deformation"]) for h, g in pairs))


def galilean_checks(moving, rest, shifted=()) -> list:
    """The moving square against the square at rest (both with the viscosity on), at each
    resolution both ran: blip and deformation in the comoving frame must agree to
    round-off over the run's first half. A scheme with an advection error or a viscosity
    of absolute velocities differs at O(0.1) (:data:`VIOLATION`).

    **The round-off bound.** The two runs do different arithmetic (the moving one rounds
    ``x + V t`` and ``V + dv``), so they differ from the first step by a few units of the
    code's ``eps``, which grow as a random walk over ``N`` steps (``eps sqrt(N)``) and then
    as the flow amplifies them: the square's corners shed small vortices, so the
    amplification rises with time and resolution (the reference, in double: 5.8e-15 at
    n = 32 and t = 0.5, 2.0 ``eps sqrt(N)``; 7.3e-12 at n = 64 and t = 1, ~900 of it). No
    formula gives that amplification for every code, so it is measured on the code
    itself: the square at rest translated by a third of a spacing (``shifted``, an exact
    symmetry of the equations in a periodic box) differs from the untranslated one by the
    same kind of round-off, amplified by the same flow. The bound is the larger of
    ``K_GALILEAN eps sqrt(N)`` (16: eight times the reference's measured ratio) and
    ``SPREAD_MARGIN`` (10) times that spread. Where the bound reaches a tenth of
    :data:`VIOLATION` the check cannot tell round-off from a violation: inconclusive."""
    from verification.checks.precision import describe, round_off_bound, run_precision

    at_rest = {r["resolution"]: r for r in rest if "square_history" in r}
    translated = {r["resolution"]: r for r in shifted if "square_history" in r}
    checks = []
    for r in moving:
        b = at_rest.get(r["resolution"])
        if b is None:
            continue
        if "square_history" not in r:
            checks.append(Check(f"Galilean invariance n={r['resolution']:g}", "fail",
                                f"the moving square's run failed where the square at rest ran: {r.get('failed', '?')}"))
            continue
        t_half = 0.5 * max(h["t"] for h in r["square_history"])
        d_blip, d_def = _history_difference(r, b, t_half)
        worst = max(d_blip, d_def)
        prec, _ = run_precision(r)
        steps = r.get("steps") or r.get("steps_estimate") or 1
        floor = round_off_bound(prec, steps, K_GALILEAN)
        spread, spread_text = 0.0, "no translated run"
        t = translated.get(r["resolution"])
        if t is not None:
            spread = max(_history_difference(t, b, t_half))
            spread_text = f"translated at rest {spread:.1e}"
        tol = max(floor, SPREAD_MARGIN * spread)
        why = (f"round-off: <= {tol:.1e}, the larger of {K_GALILEAN:g} eps sqrt(N) = {floor:.1e} ({describe(r)}, "
               f"N = {steps:.0f}) and {SPREAD_MARGIN:g} x the code's spread ({spread_text})")
        status = "pass" if worst <= tol else "fail"
        cause = None
        if tol >= 0.1 * VIOLATION:
            status = "inconclusive"
            cause = (f"the code's round-off, amplified by the flow, reaches {tol:.1e}: a Galilean violation "
                     f"(~{VIOLATION:g}) cannot be told from it at this resolution")
        checks.append(Check(f"Galilean invariance n={r['resolution']:g}", status,
                            f"moving square against the square at rest up to t = {t_half:.3g}: blip differs by "
                            f"{d_blip:.1e}, deformation by {d_def:.1e} ({why})", worst, cause=cause))
    if not checks:
        checks.append(Check("Galilean invariance", "fail", "no resolution with both a moving and a resting square"))
    return checks


@register
class Square(Problem):
    name = "square"
    family = "square"
    scene = "square"
    dim = 2
    title = "Square test, 2-D (density 4 in 1, pressure 2.5, at rest; Saitoh & Makino 2013)"
    literature = ("the contact's pressure blip and the square's rounding are standard SPH's spurious surface "
                  "tension (Saitoh & Makino 2013; Hopkins 2015); artificial conduction (Price 2008) reduces the "
                  "blip. SPH is Galilean invariant, so the moving square must match the square at rest")
    band = None
    unjudged = ("measured, not judged: the pressure blip and the deformation are the method's known errors "
                "(Saitoh & Makino 2013), reported over time")
    series = True
    external_outputs = SAMPLES
    time_positive = False
    options = {"p0": Option("non_negative", "the square test's pressure (default: the file's median)"),
               "rho_in": Option("positive", "the square's density (default: from the file)"),
               "velocity": Option("number",
                                  "the square's speed along the diagonal (default: the file's mean velocity)"),
               "offset": Option("number",
                                "the set-up's translation along the diagonal at t = 0 (default: 0, the square centred)")}
    coordinate_help = "x (comoving)"

    def runs(self, tier):  # Saitoh & Makino (2013): the contact's pressure blip and the square's rounding
        full = tier == "full"
        ladder, t_end = ((16, 32, 64), 2.0) if full else ((16, 32), 1.0)
        specs = [self.spec(label, CONFIGS[label], n=n, t_end=t_end) for label in ("default", "conduction")
                 for n in ladder]
        # with the viscosity on, at rest and moving along the diagonal at speed 1 (Mach ~0.8
        # in the outer gas): SPH is Galilean invariant, so blip and deformation must match
        # (a grid's would not; nor would a viscosity of absolute velocities)
        # and translated at rest, an exact symmetry: its difference from the square at rest
        # is the code's own round-off, amplified by the flow (the yardstick of the moving one)
        return specs + [self.spec(label, CONFIGS["viscous"], n=n, t_end=t_end, **kw)
                        for n in ladder for label, kw in (("viscous", {}), ("moving", {"velocity": 1.0}),
                                                          ("shifted", {"offset": shift_of(n)}))]

    def monitor(self, scene, ids=None):
        return SquareHistory(scene, ids)

    def extra_checks(self, label, runs, by_label):
        base, at, code = label.partition("@")  # an external code's rows: "moving@CODE" against "viscous@CODE"
        if base != "moving":
            return []
        return galilean_checks(runs, by_label.get("viscous" + at + code, []), by_label.get("shifted" + at + code, []))

    def report_section(self, by_label, plots):
        squares = finest_with(by_label, "square_history")
        if not squares:
            return []
        plot_square_history(squares, plots / "square.png")
        first = next(iter(squares.values()))["square_history"]
        lines = ["### The contact's pressure blip and the square's deformation", "",
                 "A square of density 4 at rest in gas of density 1 at the same pressure (equal masses): the exact "
                 "solution is the initial state. Standard SPH's pressure is not continuous across the contact "
                 "(the blip, max |P/p0 - 1|) and the square rounds (deformation: the fraction of its particles "
                 "now outside it, plus the outer particles now inside, over its count). Artificial conduction "
                 "(Price 2008, alpha_u = 1) diffuses u across the contact.", "",
                 "| configuration | n | " + " | ".join(f"blip / deformation at t = {h['t']:.2g}" for h in first) + " |",
                 "|---|---|" + "---|" * len(first)]
        for label, r in sorted(squares.items()):
            lines.append(f"| {label} | {r['resolution']:g} | " + " | ".join(
                f"{h['pressure_blip']:.3f} / {h['deformation']:.3f}" for h in r["square_history"]) + " |")
        return lines + ["", "![square test](plots/square.png)", ""]

    # -- foreign snapshots ----------------------------------------------------------------
    def setup_options(self, scene):
        return {"p0": scene.p0, "rho_in": scene.rho_in, "velocity": scene.velocity, "offset": scene.offset}

    def snapshot_parameters(self, snap, given, t, gamma, notes):
        if snap.dim != 2:
            raise ValueError(f"{snap.path}: the square test is 2-D, the file is {snap.dim}-D")
        M = float(np.sum(snap.m))
        vel = float(np.sum(snap.m * snap.v[:, 0]) / M)
        p0 = float(np.median(snap.P))
        offset = float(given.get("offset") or 0.0)
        inside = _inside(snap, vel, t, offset)
        rho_in = float(np.median(snap.rho[inside]) / np.median(snap.rho[~inside])) if inside.any() and (~inside).any() \
            else None
        prec = 8 * snap.precision
        return {"p0": parameter("p0", given.get("p0"), p0, 2.5, prec * p0 + 0.5 * p0, notes, "the pressure"),
                "rho_in": parameter("rho_in", given.get("rho_in"), None if rho_in is None else round(rho_in, 1), 4.0,
                                    0.25, notes, "the square's density"),
                "velocity": parameter("velocity", given.get("velocity"), vel, 0.0,
                                      prec + float(np.std(snap.v[:, 0])), notes, "the square's velocity"),
                "offset": (offset, "flag" if given.get("offset") is not None else "default")}

    def setup_mismatch(self, snap, t, gamma, params):
        if not float(params["rho_in"]) > 1.0:
            return (f"the square is not denser than the gas around it (density ratio {float(params['rho_in']):.3g}): "
                    "the square test has a dense square in pressure equilibrium")
        return None

    def compare_snapshot(self, snap, t, gamma, params, region):
        vel, p0, rho_in = float(params["velocity"]), float(params["p0"]), float(params["rho_in"])
        offset = float(params.get("offset", 0.0))
        inside = _inside(snap, vel, t, offset)
        lo = snap.box_lower[0] if snap.box_lower is not None else 0.0
        s = np.mod(snap.x[:, 0] - lo - vel * t - offset, 1.0)
        rho = np.where(inside, rho_in, 1.0)
        mask = np.ones(snap.n, bool) if region is None else (s >= region[0]) & (s <= region[1])

        def column(q):
            """The exact mean density of a column at comoving x = q (the square fills half
            of the columns through it), zero velocity, uniform pressure."""
            q = np.asarray(q, float)
            band = (q >= 0.25) & (q < 0.75)
            return np.where(band, 0.5 * (rho_in + 1.0), 1.0), np.zeros(q.shape), np.full(q.shape, p0)

        fine = np.linspace(0.0, 1.0, 401)
        return SnapshotComparison(s, snap.v[:, 0] - vel, rho, np.zeros(snap.n), np.full(snap.n, p0), mask,
                                  {"s": fine, "rho": np.where((fine >= 0.25) & (fine < 0.75), rho_in, 1.0),
                                   "u": 0 * fine, "p": np.full(fine.shape, p0)},
                                  {"region": [0.0, 1.0], "coordinate": "x (comoving)", "velocity": "v_x - v_square"},
                                  column)

    def series_measures(self, snaps, results, params):
        first = snaps[0]
        if first.ids is None:
            raise ValueError(f"{first.path}: the square test needs ParticleIDs to follow the square's particles")
        vel = float(params["velocity"])
        offset = float(params.get("offset", 0.0))
        square_ids = set(np.asarray(first.ids)[_inside(first, vel, first.time or 0.0, offset)].tolist())
        history = []
        for snap in snaps:
            mine = np.isin(np.asarray(snap.ids), list(square_ids))
            m = square_measures(_inside(snap, vel, snap.time or 0.0, offset), snap.P, float(params["p0"]), mine)
            history.append({"t": float(snap.time or 0.0), **m})
        return {"square_history": history, "pressure_blip": history[-1]["pressure_blip"],
                "deformation": history[-1]["deformation"]}

    def converge_quantities(self):
        return ("pressure_blip", "deformation")


def _inside(snap, velocity, t, offset=0.0):
    """Whether each particle is inside the square of side 1/2 centred in the unit box
    (translated by ``offset`` along the diagonal), carried with ``velocity`` along the
    diagonal to time ``t``."""
    lo = snap.box_lower if snap.box_lower is not None else np.zeros(2)
    L = snap.box if snap.box is not None else np.ones(2)
    shift = np.mod((snap.x - lo) / L - (velocity * t + offset) / L, 1.0)
    return np.all((shift >= 0.25) & (shift < 0.75), axis=1)


def plot_square_history(runs, path):
    from verification.output.plotting import pyplot, save_png

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for k, (label, r) in enumerate(sorted(runs.items())):
        t = [h["t"] for h in r["square_history"]]
        axes[0].plot(t, [h["pressure_blip"] for h in r["square_history"]], "o-", color=f"C{k}",
                     label=f"{label} (n = {r['resolution']:g})")
        axes[1].plot(t, [h["deformation"] for h in r["square_history"]], "o-", color=f"C{k}",
                     label=f"{label} (n = {r['resolution']:g})")
    axes[0].set_ylabel("pressure blip max |P/p0 - 1|")
    axes[1].set_ylabel("deformation (misplaced particles / square's)")
    for ax in axes:
        ax.set_xlabel("t")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("square test (density 4 in 1, at rest): exact solution = the initial state", fontsize=10)
    save_png(fig, path)
