"""The Gresho-Chan vortex (2-D): the suite's row ``gresho``, its E0 over time, and the
comparison of another code's vortex.

Exact solution: :mod:`analytic.gresho`, steady, so any motion away from it is error. The
band asks only that the error falls (``[0.1, 1.5]`` in ``v_phi``): SPH converges slowly
here, limited by its zeroth-order (E0) error (Springel 2010, MNRAS 401, 791; Dehnen &
Aly 2012, MNRAS 425, 1068; Zhu et al. 2015). Measured against the band (issue 14, full
tier, n = 16-128): the cubic spline on a lattice 0.24-0.25, Wendland C6 at ~100
neighbours 0.46 on the lattice and 0.69 on glass.

The suite also measures E0 = |a| rho h / P of the particles' arrangement at uniform
pressure as the shear disorders the lattice (Read, Hayfield & Agertz 2010), at t = 0 and
:data:`E0_TIMES` equal intervals.

Foreign snapshots: ``v_phi`` about the centre (the box centre), region ``r <= 0.5``.
The file determines the density (the box's mass over its volume) and the background
pressure ``p0`` (outside r = 0.4 the exact pressure is ``p0 - 2 + 4 ln 2`` times
``rho0 v_max^2``: the median pressure of the particles beyond r = 0.42).
"""
from __future__ import annotations

import math

import numpy as np

from verification.checks.check import box_centre, radial, radial_comparison
from verification.checks.verdict import Band
from verification.problems.base import Monitor, Option, Problem, finest_with, given_vector, parameter, register
from verification.checks.measures import at_times, e0_of_simulation
from verification.problems.shared import CONFIGS, GLASS

# a vortex whose gas turns at under this fraction of the exact vortex's speed (a box at
# rest, a flow that is not a vortex) is not judged as one; a dissipative code's decayed
# vortex keeps most of its speed over the suite's times
HARDLY_TURNING = 0.1
GRESHO = Band(0.1, 1.5, ("u",),
              "must fall: slow in SPH (Springel 2010; Dehnen & Aly 2012; Zhu et al. 2015); the exact density is "
              "uniform, so only v_phi is judged")
E0_TIMES = 5  # E0 of the Gresho vortex is measured at t = 0 and at this many equal intervals


class E0History(Monitor):
    """E0 of the reference's state at :data:`E0_TIMES` times (an adapter's runs record none:
    E0 needs the code's accelerations at uniform pressure, one more evaluation per sample)."""

    def __init__(self, t_end):
        self.history, self.reference = [], False
        self.tick = at_times(t_end, E0_TIMES, self._record)

    def _record(self, sim):
        mean, mx = e0_of_simulation(sim)
        self.history.append({"t": float(sim.state.t), "e0_mean": mean, "e0_max": mx})

    def observe(self, state, sim=None):
        if sim is not None:
            self.reference = True
            self.tick(state.t, sim)

    def result(self):
        return {"e0_history": self.history} if self.reference else {}


@register
class Gresho(Problem):
    name = "gresho"
    stress = {"long_time": {"vortex": dict(n=24, t_end=3.0)}}
    family = "gresho"
    scene = "gresho"
    dim = 2
    title = "Gresho-Chan vortex, 2-D (gamma 5/3)"
    literature = ("slow in SPH: ~0.5-1 in v_phi L1 (the `u` column), limited by the E0 error (Springel 2010, MNRAS "
                  "401, 791; Dehnen & Aly 2012, MNRAS 425, 1068); the exact density is uniform, so L1 rho measures "
                  "particle noise. The default run is inviscid (the scene has no shocks)")
    band = GRESHO
    ranked = "l1_u"
    cost_exponent = 2
    time_positive = False
    options = {"rho0": Option("positive", "density (default: the box's mass over its volume)"),
               "p0": Option("non_negative", "background pressure (default: from the file's pressure outside r = 0.4)"),
               "centre": Option("vector", "centre X,Y (default: the box centre)")}
    coordinate_help = "r"

    def runs(self, tier):
        full = tier == "full"
        t_end = 1.0 if full else 0.5
        ladder = (16, 32, 64, 128) if full else (16, 24, 32)
        specs = []
        # the quintic spline's error grows from n = 16 to 32 in the quick tier (order -0.26
        # measured, a failed "must fall"): full tier, reported as the finding
        for label in ("default", "cullen_dehnen", "wendland4", "energy", "wendland6", "wendland6_ngb100") + \
                (("quintic", "wendland2", "wendland6_ngb200_2d") if full else ()):
            # ~200 neighbours: at n = 16 the support (0.51) exceeds half the box, which the solver refuses
            rungs = ladder[1:] if label == "wendland6_ngb200_2d" else ladder
            specs += [self.spec(label, CONFIGS[label], n=n, t_end=t_end) for n in rungs]
        for label, (_, cfg) in GLASS.items():
            specs += [self.spec(label, cfg, n=n, t_end=t_end, lattice="glass") for n in ladder[:3]]
        return specs

    def monitor(self, scene, ids=None):
        from reference.scenes import end_time

        return E0History(end_time(scene))

    def report_section(self, by_label, plots):
        finest = finest_with(by_label, "e0_history")
        if not finest:
            return []
        plot_e0_history(finest, plots / "gresho_e0.png")
        first = next(iter(finest.values()))["e0_history"]
        lines = ["### E0 over time in a shear flow", "",
                 "The zeroth-order error E0 = |a| rho h / P of the particles' arrangement at uniform pressure, "
                 "measured as the vortex shears the initial lattice (finest run of each configuration). The "
                 "lattice starts with none; the shear disorders it, and the E0 it brings is the error SPH carries "
                 "in multi-D flow (Read, Hayfield & Agertz 2010; Dehnen & Aly 2012).", "",
                 "| configuration | n | " + " | ".join(f"E0 mean at t = {h['t']:.2g}" for h in first) + " |",
                 "|---|---|" + "---|" * len(first)]
        for label, r in sorted(finest.items()):
            lines.append(f"| {label} | {r['resolution']:g} | " +
                         " | ".join(f"{h['e0_mean']:.2e}" for h in r["e0_history"]) + " |")
        return lines + ["", "![E0 over time](plots/gresho_e0.png)", ""]

    # -- foreign snapshots ----------------------------------------------------------------
    def setup_options(self, scene):
        return {"rho0": 1.0, "p0": scene.p0, "centre": (0.5, 0.5)}

    def snapshot_parameters(self, snap, given, t, gamma, notes):
        if snap.dim != 2:
            raise ValueError(f"{snap.path}: the Gresho vortex is 2-D, the file is {snap.dim}-D")
        given_centre = given_vector(given, "centre", 2)
        centre = (given_centre, "flag") if given_centre is not None else (tuple(box_centre(snap)), "the box centre")
        r = radial(snap, centre[0])[0]
        periodic = bool(snap.periodic) and snap.box is not None
        rho0 = float(np.sum(snap.m) / np.prod(snap.box)) if periodic else None
        out = {"rho0": parameter("rho0", given.get("rho0"), rho0, 1.0, 8 * snap.precision * (rho0 or 1.0), notes,
                                 "the density"),
               "centre": centre}
        outside = r > 0.42
        p0 = None
        if np.count_nonzero(outside) >= 5:
            p0 = float(np.median(snap.P[outside])) - out["rho0"][0] * (-2.0 + 4.0 * math.log(2.0))
        spread = float(np.ptp(snap.P[outside])) if p0 is not None else 0.0
        out["p0"] = parameter("p0", given.get("p0"), p0, 5.0, 8 * snap.precision * (p0 or 1.0) + spread, notes,
                              "the background pressure")
        return out

    def setup_mismatch(self, snap, t, gamma, params):
        r, ur, vphi = radial(snap, params["centre"])
        core = r < 0.4
        if np.count_nonzero(core) < 5:
            return "no particles within r < 0.4 of the centre: the vortex is not there"
        from analytic import gresho

        turning = float(np.mean(gresho.solve().profile(r[core])[1]))  # the exact vortex's mean v_phi there
        if not float(np.mean(vphi[core])) > HARDLY_TURNING * turning or float(np.sqrt(np.mean(ur[core] ** 2))) > float(
                np.sqrt(np.mean(vphi[core] ** 2))):
            return (f"the gas within r < 0.4 does not turn anticlockwise about the centre (mean v_phi "
                    f"{float(np.mean(vphi[core])):.3g} against the vortex's {turning:.3g}, rms v_r "
                    f"{float(np.sqrt(np.mean(ur[core] ** 2))):.3g}): the Gresho vortex is a steady anticlockwise rotation")
        return None

    def compare_snapshot(self, snap, t, gamma, params, region):
        from analytic import gresho

        sol = gresho.solve(rho0=float(params["rho0"]), p0=float(params["p0"]))
        return radial_comparison(snap, params["centre"], lambda r: sol.profile(r), 0.5, region, "v_phi", {})


def plot_e0_history(runs, path):
    from verification.output.plotting import pyplot, save_png

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4), constrained_layout=True)
    start = max(h["e0_mean"] for r in runs.values() for h in r["e0_history"] if h["t"] == 0.0) if runs else 0.0
    for k, (label, r) in enumerate(sorted(runs.items())):
        later = [h for h in r["e0_history"] if h["t"] > 0]  # t = 0 is the lattice: round-off, said in the title
        t = [h["t"] for h in later]
        ax.semilogy(t, [max(h["e0_mean"], 1e-17) for h in later], "o-", color=f"C{k}",
                    label=f"{label} (n = {r['resolution']:g}): mean")
        ax.semilogy(t, [max(h["e0_max"], 1e-17) for h in later], ":", color=f"C{k}", label="max")
    ax.set_xlabel("t")
    ax.set_ylabel("E0 = |a| rho h / P at uniform pressure")
    ax.set_title(f"Gresho vortex: E0 as the shear disorders the lattice (t = 0: {start:.0e})", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    save_png(fig, path)
