"""A uniform lattice at rest (2-D): the suite's row ``uniform``. The unperturbed lattice
must stay at rest to round-off (E0 and |v| below ``1e-12``); perturbed by up to 0.2
spacings it measures the zeroth-order (E0) error that limits SPH in multi-D flows (Read,
Hayfield & Agertz 2010; Dehnen & Aly 2012).

Foreign snapshots: the uniform state (the box's mass over its volume, the mean pressure,
at rest), compared along x.
"""
from __future__ import annotations

import numpy as np

from verification.checks.check import SnapshotComparison
from verification.checks.verdict import Check
from verification.problems.base import Option, Problem, REST_TOL, parameter, register
from verification.checks.measures import e0_of_simulation, e0_through_adapter

PERTURBATIONS = (0.0, 0.05, 0.1, 0.2)

# a uniform state holds its mass evenly: slabs of at least 8 particle layers along each
# axis differ by a few per cent at the suite's 0.2-spacing perturbation, by the density
# contrast in a shock tube or a blast's shell
UNEVEN_MASS = 1.5


@register
class Uniform(Problem):
    name = "uniform"
    stress = {"pairing": {"lattice, 5% perturbed": dict(dim=2, n=24, perturb=0.05, t_end=2.0)},
              "noise": {"lattice": dict(dim=2, n=32, t_end=0.5)}}
    family = "uniform"
    scene = "uniform"
    dim = 2
    title = "Uniform lattice, 2-D: E0 error at rest and perturbed"
    literature = ("a perfect lattice has no E0 error (round-off); disorder brings the zeroth-order error that "
                  "limits SPH in multi-D flows (Read, Hayfield & Agertz 2010; Dehnen & Aly 2012)")
    band = None
    unjudged = "a lattice at rest has no ladder: it is judged on staying at rest to round-off"
    momentum = False
    has_profile = False
    cost_exponent = 2
    time_positive = False
    options = {"rho0": Option("positive", "density (default: the box's mass over its volume)"),
               "p0": Option("non_negative", "pressure (default: the file's mean)")}
    coordinate_help = "x"

    def runs(self, tier):
        return [self.spec(f"perturb={p:g}", {}, dim=2, n=32, perturb=p, t_end=0.05) for p in PERTURBATIONS]

    def lattice_errors(self, scene, state, simulation=None, code=None, box=None) -> dict:
        """E0 of the final state (the reference's kernel, or the adapter's code) and the
        largest speed: what this problem measures instead of L1s."""
        mean, mx = e0_of_simulation(simulation) if simulation is not None else e0_through_adapter(code, state, box)
        return {"perturbation": float(scene.perturb),
                "errors": {"e0_mean": mean, "e0_max": mx, "vmax": float(np.abs(state.v).max())}}

    def rows(self, by_label):
        runs = sorted((r for rr in by_label.values() for r in rr), key=lambda r: r.get("perturbation", 0.0))
        return [("lattice", runs)]

    def run_checks(self, r):
        if r.get("perturbation") != 0.0:
            return []
        e = r["errors"]
        worst = max(e.get("e0_max", np.inf), e.get("vmax", np.inf))
        return [Check(f"rest {r['label']}", "pass" if worst <= REST_TOL else "fail",
                      f"unperturbed lattice: max E0 {e.get('e0_max'):.2e}, max |v| {e.get('vmax'):.2e} "
                      f"(round-off: <= {REST_TOL:.0e})", worst)]

    def report_section(self, by_label, plots):
        runs = sorted((r for rr in by_label.values() for r in rr if "errors" in r),
                      key=lambda r: r["perturbation"])
        if not runs:
            return []
        plot_uniform(runs, plots / "uniform_e0.png")
        lines = ["| perturbation (spacings) | mean E0 | max E0 | max v after run |", "|---|---|---|---|"]
        for r in runs:
            e = r["errors"]
            lines.append(f"| {r['perturbation']:g} | {e['e0_mean']:.2e} | {e['e0_max']:.2e} | {e['vmax']:.2e} |")
        return lines + ["", "![E0 error](plots/uniform_e0.png)", ""]

    def plot_convergence(self, by_label, path):
        return False

    def wants_work_precision(self, by_label):
        return False

    # -- foreign snapshots ----------------------------------------------------------------
    def setup_options(self, scene):
        return {"rho0": 1.0, "p0": 1.0}

    def snapshot_parameters(self, snap, given, t, gamma, notes):
        periodic = bool(snap.periodic) and snap.box is not None
        rho0 = float(np.sum(snap.m) / np.prod(snap.box)) if periodic else None
        V = snap.m / snap.rho
        p0 = float(np.sum(V * snap.P) / np.sum(V))
        prec = 8 * snap.precision
        return {"rho0": parameter("rho0", given.get("rho0"), rho0, 1.0, prec * (rho0 or 1.0), notes, "the density"),
                "p0": parameter("p0", given.get("p0"), p0, 1.0, prec * p0 + float(np.ptp(snap.P)), notes,
                                "the pressure")}

    def setup_mismatch(self, snap, t, gamma, params):
        layers = snap.n ** (1.0 / snap.dim)  # particle layers along an axis
        slabs = int(min(8, layers // 8))
        if slabs < 2:
            return None
        for d in range(snap.dim):
            x = snap.x[:, d]  # (check has wrapped a periodic box's positions into it)
            if snap.box is not None:
                lo = float(snap.box_lower[d]) if snap.box_lower is not None else 0.0
                edges = lo + np.linspace(0.0, float(snap.box[d]), slabs + 1)
            else:
                edges = np.linspace(float(x.min()), float(x.max()), slabs + 1)
            mass, _ = np.histogram(x, bins=edges, weights=snap.m)
            if mass.min() <= 0 or mass.max() > UNEVEN_MASS * mass.min():
                axis = "xyz"[d]
                return (f"its mass along {axis} is uneven: {slabs} slabs hold from {mass.min():.3g} to "
                        f"{mass.max():.3g}, and a uniform state at most {UNEVEN_MASS:g} times the least "
                        "(a shock tube, a blast, a clump?)")
        return None

    def compare_snapshot(self, snap, t, gamma, params, region):
        s = snap.x[:, 0]
        one = np.ones(snap.n)
        rho, p = float(params["rho0"]), float(params["p0"])
        mask = one.astype(bool) if region is None else (s >= region[0]) & (s <= region[1])
        fine = np.linspace(float(s.min()), float(s.max()), 201)
        return SnapshotComparison(s, snap.v[:, 0], rho * one, 0 * one, p * one, mask,
                                  {"s": fine, "rho": np.full(fine.shape, rho), "u": 0 * fine, "p": np.full(fine.shape, p)},
                                  {"region": [float(s.min()), float(s.max())], "coordinate": "x", "velocity": "v_x"},
                                  lambda q: (np.full(np.shape(q), rho), np.zeros(np.shape(q)), np.full(np.shape(q), p)))

    def snapshot_measures(self, snap, result, params):
        return {"vmax": float(np.abs(snap.v).max())}


def plot_uniform(runs, path):
    from verification.output.plotting import pyplot, save_png

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    pert = [r["perturbation"] for r in runs]
    ax.semilogy(pert, [max(r["errors"]["e0_mean"], 1e-17) for r in runs], "o-", label="mean E0")
    ax.semilogy(pert, [max(r["errors"]["e0_max"], 1e-17) for r in runs], "s--", label="max E0")
    ax.set_xlabel("lattice perturbation (spacings)")
    ax.set_ylabel("E0 = |a| rho h / P at uniform pressure")
    ax.set_title("zeroth-order (E0) error, 2-D cubic spline", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend()
    save_png(fig, path)
