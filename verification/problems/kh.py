"""The Kelvin-Helmholtz instability in McNally, Lyra & Passy's (2012) smooth set-up: the
suite's row family ``kh``, judged in its linear phase against the linear theory.

Exact solution: :mod:`analytic.kelvin_helmholtz` (the compressible linearised equations
about the layers, pseudo-spectral in y), which also evolves the seed itself (not an
eigenmode) to give ``M(t)`` from t = 0. The judged error is the mean
``|ln(M / M_linear)|`` of McNally et al.'s mode amplitude over the run's second half,
where the theory's mode grows exponentially; it must fall with resolution (``[0.2,
3.0]``): the instability of a smooth, resolved layer is well posed, so a consistent
scheme converges to the linear growth; SPH does so slowly (McNally et al. find SPH the
poorest of the codes they test and trace it to its E0 error; Tricco 2019 shows
convergence with reduced viscosity and a high-order kernel).

**Not asymptotic.** A shear layer's growth converges only once the layer is resolved:
runs whose kernel support radius exceeds the layer's thickness ``L`` are left out of the
fit (at ``L = 0.025`` the cubic spline needs ``n >= 96``; Wendland C6 at ~100 neighbours
``n >= 226``).

Foreign runs are judged from a series of snapshots: each snapshot's mode amplitude, at
its time, against the linear theory's. The file determines the pressure (the median),
and, from the series' first snapshot when it is at t = 0, the seed's amplitude (the
least-squares amplitude of ``v_y`` in ``sin 4 pi x``) and the layers' thickness ``L``
(the least-squares fit of McNally et al.'s density profile to the set-up's density: the
masses over equal volumes where the masses carry the profile, else the code's density).
"""
from __future__ import annotations

import numpy as np

from verification.checks.check import SnapshotComparison
from verification.checks.verdict import Band
from verification.problems.base import Monitor, Option, Problem, parameter, register
from verification.checks.measures import Sampler
from verification.problems.shared import CONFIGS

KH_GROWTH = Band(0.2, 3.0, ("growth",),
                 "must fall: the growth of a resolved, smooth mode converges to linear theory as the "
                 "dissipation and the E0 error fall with resolution, slowly in SPH (McNally, Lyra & Passy 2012, "
                 "ApJS 201, 18; Tricco 2019, MNRAS 488, 5195, arXiv:1907.03935)")
KH_SAMPLES = 30  # the mode amplitude is sampled at t = 0 and this many equal intervals
_CACHE: dict = {}


def _linear_history(theory, times):
    key = ("history", theory, times)
    if key not in _CACHE:
        _CACHE[key] = theory.amplitude_history(np.asarray(times))
    return _CACHE[key]


def _eigen(theory):
    key = ("eigen", theory)
    if key not in _CACHE:
        _CACHE[key] = theory.converged_growth_rate()
    return _CACHE[key]


def kh_measures(theory, times, amplitudes) -> dict:
    """A run's measures against the linear ``theory``: the mode amplitude ``M(t)`` of the
    run and of the theory at ``times``; over the run's second half, where the theory's
    mode grows exponentially, the growth rates (least-squares slopes of ``log M``) of both
    and the growth-rate error ``|g / g_linear - 1|``, and the judged ``growth_error``: the
    mean ``|ln(M / M_linear)|`` there (zero only when the run's mode has the theory's
    amplitude and rate; robust where a coarse run's mode barely grows and its fitted rate
    is noise); the amplitude ratio at the end; the theory's eigenvalue growth rate
    (extrapolated in ``ny``)."""
    M = np.asarray(amplitudes, float)
    times = np.asarray(times, float)[: M.size]  # a run that stopped early has fewer samples
    M_lin = _linear_history(theory, tuple(np.round(times, 12)))
    late = times >= 0.5 * times[-1]
    ok = late & (M > 0)

    def slope(m):
        return float(np.polyfit(times[ok], np.log(m[ok]), 1)[0]) if np.count_nonzero(ok) >= 2 else float("nan")

    g, g_lin = slope(M), slope(M_lin)
    sigma, sigma_err = _eigen(theory)
    log_err = float(np.mean(np.abs(np.log(M[ok] / M_lin[ok])))) if np.any(ok) else float("nan")
    return {"times": times.tolist(), "amplitude": M.tolist(), "amplitude_linear": M_lin.tolist(),
            "growth_rate": g, "growth_rate_linear": g_lin, "growth_rate_error": abs(g / g_lin - 1.0),
            "growth_error": log_err, "amplitude_ratio": float(M[-1] / M_lin[-1]), "growth_rate_eigen": sigma,
            "growth_rate_eigen_error": sigma_err, "fit_window": [float(times[late][0]), float(times[-1])],
            "linear_ny": theory.ny}


JUDGED = ("growth_error", "growth_rate_error", "growth_rate", "growth_rate_linear", "amplitude_ratio")


class ModeAmplitude(Monitor):
    """McNally et al.'s mode amplitude at :data:`KH_SAMPLES` times, then :func:`kh_measures`."""

    def __init__(self, scene):
        from analytic.kelvin_helmholtz import mode_amplitude
        from reference.scenes import end_time

        self.scene = scene
        self.sampler = Sampler(end_time(scene), KH_SAMPLES, lambda s: mode_amplitude(s.x, s.v, s.m / s.rho))

    def observe(self, state, sim=None):
        self.sampler(state)

    def result(self):
        return {"kh": kh_measures(self.scene.exact(), self.sampler.times, self.sampler.values)}


@register
class KelvinHelmholtz(Problem):
    # the measured reason printed under each failing row (a row keeps failing until the
    # method, not the band, changes)
    findings = {"cullen_dehnen": "the switch keeps alpha at alpha_min = 0.1 in the layer (measured: mean 0.100 over "
               "t = 0-0.8, n = 128), so what is left is not the viscosity for shocks: the mode's "
               "shortfall (M about a fifth of linear theory's at t = 1.5 at both n = 128 and 256) "
               "does not fall with resolution at ~41 neighbours, the zeroth-order (E0) error "
               "McNally et al. (2012) trace SPH's poor growth to; Wendland C6 at ~100 neighbours, "
               "with a smaller E0 error, converges (growth error 0.98, 0.55, 0.33 at n = 64, 128, "
               "256; M 53% of linear theory's at 256: the cullen_dehnen_wendland6_ngb100 row)"}
    name = "kh"
    family = "kh"
    scene = "kh"
    dim = 2
    title = "Kelvin-Helmholtz instability, 2-D (McNally, Lyra & Passy 2012: smooth layers, density 1 and 2, t 1.5)"
    literature = ("McNally, Lyra & Passy (2012) find SPH (NDSPMHD) the poorest of five codes at growing this mode "
                  "and trace it to SPH's E0 error; Tricco (2019) shows SPH converging on a similar smooth test with "
                  "reduced artificial viscosity and a high-order kernel. The L1 columns here measure the departure "
                  "from the initial shear profile (v_x against U(y), rho against rho(y)), which the growing mode "
                  "itself makes: they are not errors; the row is judged on the growth rate (section below)")
    band = KH_GROWTH
    min_supports = 1.0
    resolved = "the shear layer's thickness"
    ranked = "growth_error"
    ranked_text = "growth error, mean |ln M / M_linear|"
    cost_exponent = 2.3
    series = True
    external_outputs = KH_SAMPLES
    time_positive = False
    options = {"amplitude": Option("positive",
                                   "Kelvin-Helmholtz seed amplitude (default: from the series' t = 0 snapshot)"),
               "layer": Option("positive",
                               "Kelvin-Helmholtz layer thickness L (default: fitted to the t = 0 snapshot's density)"),
               "p0": Option("non_negative", "the pressure (default: the file's median)")}
    coordinate_help = "y"

    def runs(self, tier):  # McNally et al. (2012): the seeded mode's growth against linear theory
        # full tier: n = 256 (65 536 particles) for the default, the switch and the best
        # configuration measured (Wendland C6 at ~100 neighbours with the switch); the
        # inviscid run and conduction (which smooths the layer's entropy: slower growth,
        # measured) to 128
        full = tier == "full"
        specs = [self.spec(label, CONFIGS[label], n=n)
                 for label in ("default", "cullen_dehnen") + (("cullen_dehnen_wendland6_ngb100",) if full else ())
                 for n in ((64, 128, 256) if full else (32, 64))]
        if full:
            specs += [self.spec(label, CONFIGS[label], n=n) for label in ("inviscid", "cullen_dehnen_conduction")
                      for n in (64, 128)]
        return specs

    def monitor(self, scene, ids=None):
        return ModeAmplitude(scene)

    def run_measures(self, scene, record):
        if "kh" not in record:
            return {}
        return {"layer_thickness": float(scene.L), **{k: record["kh"][k] for k in JUDGED}}

    def value(self, run, q):
        return run.get("errors", {}).get("growth_error") if q == "growth" else super().value(run, q)

    def resolved_length(self, run):
        return run.get("errors", {}).get("layer_thickness")

    def judged_text(self):
        return "growth error"

    def report_section(self, by_label, plots):
        kh = {label: [r for r in runs if "kh" in r] for label, runs in sorted(by_label.items())}
        kh = {k: v for k, v in kh.items() if v}
        if not kh:
            return []
        plot_kh(kh, plots / "kh_growth.png")
        first = next(iter(kh.values()))[0]["kh"]
        lines = ["### The seeded mode against linear theory", "",
                 "McNally, Lyra & Passy's (2012) mode amplitude M (v_y weighted by exp(-4 pi |y - y_layer|) and "
                 "projected on sin and cos 4 pi x) of every run, against the linear theory's M(t) from the same seed "
                 f"(`analytic/kelvin_helmholtz.py`: the compressible linearised equations, pseudo-spectral in y "
                 f"with {first['linear_ny']} points). Growth rates are least-squares slopes of log M over "
                 f"t = {first['fit_window'][0]:g}-{first['fit_window'][1]:g}, where the theory's mode grows "
                 f"exponentially; the theory's fastest eigenvalue has growth rate {first['growth_rate_eigen']:.4f} "
                 f"(± {first['growth_rate_eigen_error']:.0e}, extrapolated in the grid). The judged growth error is "
                 "the mean |ln(M / M_linear)| over that window (the amplitude's shortfall in e-foldings; a coarse "
                 "run's mode that barely grows has a fitted rate that is noise, its amplitude shortfall is not).", "",
                 "| configuration | n | growth rate | linear theory (same fit) | growth-rate error | growth error "
                 "(mean abs ln M/M_lin) | M(t_end) / linear | wall s |",
                 "|---|---|---|---|---|---|---|---|"]
        for label, runs in kh.items():
            for r in runs:
                k = r["kh"]
                lines.append(f"| {label} | {r['resolution']:g} | {k['growth_rate']:.3f} | "
                             f"{k['growth_rate_linear']:.3f} | {k['growth_rate_error']:.3f} | {k['growth_error']:.3f} | "
                             f"{k['amplitude_ratio']:.3f} | {r['wall_s']:.1f} |")
        return lines + ["", "![Kelvin-Helmholtz growth](plots/kh_growth.png)", ""]

    def plot_convergence(self, by_label, path):
        """The judged growth error and the growth-rate error against n."""
        from verification.problems.figures import ladder_axis, orders_of
        from verification.output.plotting import pyplot, save_png

        plt = pyplot()
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
        for ax, key, name in zip(axes, ("growth_error", "growth_rate_error"),
                                 ("growth error, mean |ln M / M_linear| (judged)",
                                  "growth-rate error |g / g_linear - 1|")):
            for k, (label, runs) in enumerate(sorted(by_label.items())):
                ok = [r for r in runs if key in r.get("errors", {})]
                if ok:
                    order, _ = orders_of(ok, key)
                    ax.loglog([r["resolution"] for r in ok], [r["errors"][key] for r in ok], "o-", color=f"C{k}",
                              label=f"{label}: order {order:.2f}" if order is not None else label)
            ladder_axis(ax, by_label)
            ax.set_ylabel(name, fontsize=8)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
        fig.suptitle(f"{self.title}: growth against linear theory", fontsize=10)
        save_png(fig, path)
        return True

    # -- foreign snapshots ----------------------------------------------------------------
    def setup_options(self, scene):
        return {"amplitude": scene.amplitude, "layer": scene.L, "p0": float(scene.exact().p0)}

    def snapshot_parameters(self, snap, given, t, gamma, notes):
        if snap.dim != 2:
            raise ValueError(f"{snap.path}: the Kelvin-Helmholtz test is 2-D, the file is {snap.dim}-D")
        p0 = float(np.median(snap.P))
        amplitude = layer = None
        if t <= 1e-12:  # the seed, as set up
            k = 4 * np.pi
            basis = np.stack([np.sin(k * snap.x[:, 0]), np.cos(k * snap.x[:, 0])], axis=1)
            a, b = np.linalg.lstsq(basis, snap.v[:, 1], rcond=None)[0]
            amplitude = float(np.hypot(a, b))
            # the set-up's density: from the masses where they carry the profile on equal
            # volumes (the reference's lattice), else the code's density at t = 0
            varied = np.ptp(snap.m) > 1e-6 * float(np.mean(snap.m)) and snap.box is not None
            rho = snap.m * snap.n / float(np.prod(snap.box)) if varied else snap.rho
            layer = _fit_layer(snap.x[:, 1], rho)
        elif given.get("amplitude") is None:
            notes.append("the seed's amplitude and the layers' thickness are read from a snapshot at t = 0; "
                         "this one is at t = {:.4g}: their defaults are used".format(t))
        prec = 8 * snap.precision
        return {"p0": parameter("p0", given.get("p0"), p0, 2.5, prec * p0 + float(np.ptp(snap.P)), notes,
                                "the pressure"),
                "amplitude": parameter("amplitude", given.get("amplitude"), amplitude, 0.01,
                                       1e-3 * (amplitude or 0.01), notes, "the seed's amplitude"),
                "layer": parameter("layer", given.get("layer"), layer, 0.025, 2e-3, notes, "the layers' thickness")}

    def theory(self, gamma, params):
        from analytic.kelvin_helmholtz import KelvinHelmholtz as Theory

        return Theory(L=float(params["layer"]), gamma=gamma, amplitude=float(params["amplitude"]),
                      p0=float(params["p0"]))

    def compare_snapshot(self, snap, t, gamma, params, region):
        sol = self.theory(gamma, params)
        y = np.mod(snap.x[:, 1] - (snap.box_lower[1] if snap.box_lower is not None else 0.0), 1.0)
        mask = np.ones(snap.n, bool) if region is None else (y >= region[0]) & (y <= region[1])
        fine = np.linspace(0.0, 1.0, 2001)
        return SnapshotComparison(y, snap.v[:, 0], sol.density(y), sol.velocity(y), np.full(snap.n, sol.p0), mask,
                                  {"s": fine, "rho": sol.density(fine), "u": sol.velocity(fine),
                                   "p": np.full(fine.shape, sol.p0)},
                                  {"region": [0.0, 1.0], "coordinate": "y", "velocity": "v_x"},
                                  lambda q: (sol.density(q), sol.velocity(q), np.full(np.shape(q), sol.p0)))

    def series_measures(self, snaps, results, params):
        from analytic.kelvin_helmholtz import mode_amplitude

        times = [float(s.time) for s in snaps]
        M = [mode_amplitude(s.x, s.v, s.m / s.rho) for s in snaps]
        gamma = results[0].summary["gamma"]
        out = kh_measures(self.theory(gamma, params), times, M)
        return {"kh": out, **{k: out[k] for k in JUDGED}}

    def converge_quantities(self):
        return ("growth_error",)

    def converge_band(self, dim):
        return Band(KH_GROWTH.lo, KH_GROWTH.hi, ("growth_error",), KH_GROWTH.source)


def _fit_layer(y, rho):
    """The layers' thickness L whose McNally et al. density profile fits ``rho(y)`` best."""
    from scipy.optimize import minimize_scalar

    from analytic.kelvin_helmholtz import KelvinHelmholtz as Theory

    y = np.mod(y, 1.0)
    lo, hi = float(np.quantile(rho, 0.02)), float(np.quantile(rho, 0.98))
    if not hi > lo:
        return None
    cost = lambda L: float(np.mean((Theory(rho1=lo, rho2=hi, L=L).density(y) - rho) ** 2))
    res = minimize_scalar(cost, bounds=(1e-4, 0.0499), method="bounded", options={"xatol": 1e-6})
    return float(res.x) if res.success else None


def plot_kh(kh, path):
    """M(t) of every run (a panel per configuration) against linear theory."""
    from verification.output.plotting import pyplot, save_png

    plt = pyplot()
    fig, axes = plt.subplots(1, len(kh), figsize=(4.2 * len(kh) + 0.5, 3.8), constrained_layout=True, squeeze=False)
    for ax, (label, runs) in zip(axes[0], kh.items()):
        lin = runs[-1]["kh"]
        ax.semilogy(lin["times"], lin["amplitude_linear"], "-", color="k", lw=1.5, label="linear theory")
        for k, r in enumerate(runs):
            ax.semilogy(r["kh"]["times"], np.maximum(r["kh"]["amplitude"], 1e-6), "o-", ms=2.5, color=f"C{k}",
                        label=f"n = {r['resolution']:g}: growth {r['kh']['growth_rate']:.2f}")
        ax.axvspan(*lin["fit_window"], color="0.92", zorder=0)
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("t")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("mode amplitude M (McNally et al. 2012)")
    fig.suptitle(f"Kelvin-Helmholtz: seeded mode against linear theory (growth rate {lin['growth_rate_linear']:.2f} "
                 "over the shaded window)", fontsize=10)
    save_png(fig, path)
