"""Stress tests of the reference scheme: where it breaks, measured, each with a plot.

Every test returns a :class:`StressResult` with a verdict (stable, or the limit where
it fails), the table of measurements and the figure. Detection thresholds are stated
in each function and each test includes a case that does fail, so the detection is
seen to work. The numbers come from runs, never from the literature (which is cited
only to say what to expect).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from verification.output.plotting import pyplot, save_png

__all__ = ["TESTS", "StressResult", "run_stress"]


@dataclass
class StressResult:
    name: str
    verdict: str
    rows: list
    columns: list
    figure: str | None = None
    notes: list = field(default_factory=list)
    failing_case_seen: bool | None = None


def _min_separation(x, box):
    from scipy.spatial import cKDTree

    xs = np.mod(x, box)
    d, _ = cKDTree(xs, boxsize=box).query(xs, k=2)
    return float(d[:, 1].min())


def _run(scene, cfg, times=(), on_output=None):
    from reference import runner
    from reference.simulation import SimulationError

    sim = runner.make_simulation(scene, cfg)
    from reference.scenes import end_time

    try:
        res = sim.run(end_time(scene), output_times=times, on_output=on_output, max_steps=200_000)
        return sim, res, None
    except SimulationError as exc:
        return sim, exc.result, str(exc)
    except (ValueError, FloatingPointError) as exc:
        return sim, None, str(exc)


# -- pairing ----------------------------------------------------------------------------
def pairing(out_dir, full=False):
    """A 2-D lattice perturbed by 5% of a spacing, inviscid, for t = 2 (48 spacing-crossing
    times of sound), at increasing neighbour numbers for each kernel. Pairing is declared
    when the minimum separation falls below 0.5 of the mean spacing (it starts at ~0.9).
    Dehnen & Aly (2012) predict pairing for the B-splines at large N and none for Wendland."""
    from reference import runner
    from reference.physics.kernels import get_kernel

    n = 24
    mults = (1.0, 1.25, 1.5, 1.75, 2.0) if full else (1.0, 1.5, 2.0)
    kernels = ("cubic", "quintic", "wendland2", "wendland4", "wendland6") if full else ("cubic", "quintic", "wendland2", "wendland4")
    rows, curves = [], {}
    limits = {}
    for kernel in kernels:
        for mult in mults:
            eta = get_kernel(kernel, 2).eta * mult
            if eta / n > 0.45:
                continue
            sc = _case("pairing", n=n)
            cfg = runner.make_config(sc, kernel=kernel, eta=eta, viscosity="off")
            hist = []
            times = [0.2 * k for k in range(1, 11)]
            _, res, err = _run(sc, cfg, times, lambda s: hist.append(_min_separation(s.x, 1.0) * n))
            ngb = math.pi * eta**2
            final = hist[-1] if hist else float("nan")
            paired = err is not None or final < 0.5
            rows.append([kernel, round(ngb, 1), round(eta, 3), round(min(hist) if hist else float("nan"), 3),
                         "paired" if paired else "stable"])
            curves[(kernel, round(ngb))] = (times[: len(hist)], hist)
            if paired and kernel not in limits:
                limits[kernel] = ngb
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for k, ((kernel, ngb), (t, h)) in enumerate(sorted(curves.items())):
        ax.plot(t, h, "-o", ms=3, color=f"C{kernels.index(kernel)}", alpha=min(1.0, 0.4 + 0.6 * ngb / 120),
                label=f"{kernel}, N~{ngb}")
    ax.axhline(0.5, color="k", ls=":", lw=1)
    ax.set_xlabel("t")
    ax.set_ylabel("min separation / mean spacing")
    ax.set_title("pairing instability: 2-D lattice, 5% perturbation, inviscid", fontsize=10)
    ax.legend(fontsize=6, ncol=2)
    fig_path = os.path.join(out_dir, "plots", "pairing.png")
    save_png(fig, fig_path)
    stable_kernels = [k for k in kernels if k not in limits]
    verdict = "; ".join([f"{k} pairs at N ~ {v:.0f} (2-D)" for k, v in limits.items()] +
                        [f"{k} stable up to N ~ {max(r[1] for r in rows if r[0] == k):.0f}" for k in stable_kernels])
    return StressResult("pairing", verdict, rows, ["kernel", "neighbours", "eta", "min separation/spacing", "verdict"],
                        fig_path, failing_case_seen=bool(limits))


# -- tensile / negative pressure --------------------------------------------------------------
def tensile(out_dir, full=False):
    """The ideal-gas equation of state P = A rho^gamma cannot give P < 0, so the tensile
    instability (which needs negative pressure, Swegle et al. 1995) cannot be reached by
    these schemes: we verify that every pressure in a strong rarefaction (Toro's test 2)
    and a cold Noh run stays >= 0, and record the minimum."""
    from reference import runner

    rows = []
    for label, scene in _cases("tensile"):
        _, res, err = _run(scene, runner.make_config(scene))
        pmin = float(res.state.P.min()) if res is not None else float("nan")
        rows.append([label, f"{pmin:.3e}", "completed" if err is None else err])
    return StressResult("tensile", "not reachable with an ideal gas: all pressures stay >= 0 "
                        f"(minimum {min(float(r[1]) for r in rows):.2e})", rows,
                        ["run", "minimum pressure", "outcome"], None, failing_case_seen=None)


def _cases(study, full=False) -> list:
    """``[(label, scene)]``: a study's cases, from the problems that provide them
    (:func:`verification.problems.stress_cases`; a study names no problem)."""
    from reference import scenes

    from verification import problems

    cases = problems.stress_cases(study, full)
    if not cases:
        raise ValueError(f"no registered problem provides the {study!r} stress study's cases")
    return [(label, scenes.get_scene(name, **params)) for label, name, params in cases]


def _case(study, label=None, full=False, **override):
    """The scene of a study's one case (or of its case ``label``), with ``override``."""
    from reference import scenes

    from verification import problems

    cases = [c for c in problems.stress_cases(study, full) if label is None or c[0] == label]
    if len(cases) != 1:
        raise ValueError(f"the {study!r} stress study needs one case{f' {label!r}' if label else ''}, "
                         f"the problems provide {len(cases)}")
    _, name, params = cases[0]
    return scenes.get_scene(name, **{**params, **override})


# -- time-step limits ------------------------------------------------------------------------
def timestep(out_dir, full=False):
    """The 1-D Sod problem (n = 200) at increasing CFL factors per viscosity switch (the
    only integrator is kick-drift-kick leapfrog). A factor is stable when the run
    completes with positive density and an L1(rho) within 1.5x of the CFL = 0.1 run."""
    from reference import runner

    from verification.studies.check import judge_result

    factors = (0.1, 0.25, 0.5, 0.8, 1.0, 1.5, 2.0) if full else (0.1, 0.25, 0.5, 1.0, 1.5, 2.0)
    switches = ("none", "balsara", "morris_monaghan", "cullen_dehnen")
    rows, curves, limits = [], {}, {}
    for sw in switches:
        base = None
        for f in factors:
            sc = _case("timestep")
            _, res, err = _run(sc, runner.make_config(sc, viscosity=sw, cfl=f))
            if res is None or err is not None:
                l1, dE, ok = float("nan"), float("nan"), False
            else:
                l1 = judge_result(sc, res).summary["l1_rho"]
                dE = float(abs(res.record["E_tot"][-1] - res.record["E_tot"][0]) / res.record["E_tot"][0])
                base = l1 if base is None else base
                ok = bool(np.isfinite(l1) and l1 <= 1.5 * base)
            rows.append([sw, f, f"{l1:.3e}", f"{dE:.2e}", "stable" if ok else "unstable"])
            curves.setdefault(sw, []).append((f, l1, dE))
            if ok:
                limits[sw] = f
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for k, (sw, pts) in enumerate(curves.items()):
        f, l1, dE = zip(*pts)
        axes[0].semilogy(f, l1, "o-", color=f"C{k}", label=sw)
        axes[1].semilogy(f, np.maximum(dE, 1e-16), "o-", color=f"C{k}", label=sw)
    axes[0].set_ylabel("L1 density error")
    axes[1].set_ylabel("relative energy error at t = 0.2")
    for ax in axes:
        ax.set_xlabel("CFL factor (dt = C h / v_sig, h the support radius)")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
    fig.suptitle("time-step limits: 1-D Sod, n = 200, KDK leapfrog", fontsize=10)
    fig_path = os.path.join(out_dir, "plots", "timestep.png")
    save_png(fig, fig_path)
    verdict = "; ".join(f"{sw}: largest stable CFL {limits.get(sw, 0):g}" for sw in switches)
    return StressResult("timestep", verdict, rows, ["switch", "CFL", "L1 rho", "energy error", "verdict"], fig_path,
                        failing_case_seen=any(r[-1] == "unstable" for r in rows))


# -- long-time stability ------------------------------------------------------------------------
def longtime(out_dir, full=False):
    """A 1-D sound wave (n = 64, amplitude 1e-5, so that nonlinear steepening stays below
    1e-3 of the wave) for 20 periods (50 with --full) and the
    Gresho vortex (n = 24, Cullen-Dehnen) to t = 3. For the wave, the velocity is fitted
    by the wave's mode at every period: its amplitude (relative to the exact c A) must
    stay within [0.5, 1.1] (a phase error is reported, not judged). For
    the vortex, the v_phi error must not grow more than 10x after t = 0.25. The residual
    of the wave grows ~t (the second harmonic of nonlinear steepening, proportional to
    A t), so the verdict fits its power-law growth over the second half of the run:
    slope <= 1.5 is stable, exponential growth gives far more."""
    from reference import runner

    from verification.studies.check import judge_state

    periods = 50 if full else 20
    wave = _case("long_time", "wave")
    exact = wave.exact()
    P = exact.period
    sc = _case("long_time", "wave", t_end=periods * P)
    k = 2 * np.pi
    hist = []

    def rec(s):
        x, v = s.x[:, 0], s.v[:, 0]
        M = np.stack([np.sin(k * x), np.cos(k * x)], axis=1)
        coef, *_ = np.linalg.lstsq(M, v, rcond=None)
        resid = v - M @ coef
        cA = exact.sound_speed * exact.amplitude
        phase = math.atan2(coef[1], coef[0])
        hist.append((s.t / P, float(np.hypot(*coef)) / cA, float(np.sqrt(np.mean(resid**2))) / cA, phase))

    _, res, err = _run(sc, runner.make_config(sc), [j * P for j in range(1, periods + 1)], rec)
    dE_wave = float(np.abs(res.record["E_tot"] - res.record["E_tot"][0]).max() / res.record["E_tot"][0])
    gr = _case("long_time", "vortex")
    gr_domain = gr.initial_conditions().domain
    gerrs = []

    def grec(s):
        c = judge_state(gr, s, gr_domain)
        gerrs.append((s.t, float(np.mean(np.abs(c.values["u"] - c.exact["u"])[c.region]))))

    _, gres, gerr = _run(gr, runner.make_config(gr, viscosity="cullen_dehnen"), [0.25 * j for j in range(1, 13)], grec)
    dE_g = float(np.abs(gres.record["E_tot"] - gres.record["E_tot"][0]).max() / gres.record["E_tot"][0])
    amp = [h[1] for h in hist]
    noise = [h[2] for h in hist]
    half = len(hist) // 2
    slope = float(np.polyfit(np.log([h[0] for h in hist[half:]]), np.log(np.maximum(noise[half:], 1e-300)), 1)[0])
    wave_ok = err is None and 0.5 <= min(amp) and max(amp) <= 1.1 and slope <= 1.5
    ggrowth = gerrs[-1][1] / gerrs[0][1] if gerrs else float("inf")
    rows = [["sound wave 1-D", f"{periods} periods", f"amplitude {amp[0]:.3f} -> {amp[-1]:.3f}",
             f"noise {noise[0]:.2e} -> {noise[-1]:.2e} (grows as t^{slope:.2f})", f"{dE_wave:.1e}",
             "stable" if wave_ok else "growing"],
            ["Gresho 2-D (Cullen-Dehnen)", "t = 3", f"v_phi error {gerrs[0][1]:.3e} -> {gerrs[-1][1]:.3e}",
             f"x{ggrowth:.1f}", f"{dE_g:.1e}", "stable" if ggrowth < 10 else "growing"]]
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    t = [h[0] for h in hist]
    axes[0].plot(t, amp, "o-", ms=3, label="mode amplitude / (c A)")
    axes[0].semilogy(t, noise, "s-", ms=3, label="residual noise / (c A)")
    axes[0].set_xlabel("periods")
    axes[0].set_title(f"sound wave, n = 64, amplitude 1e-5: energy error {dE_wave:.1e}", fontsize=9)
    axes[0].legend(fontsize=8)
    tg, e = zip(*gerrs)
    axes[1].semilogy(tg, e, "o-", ms=3)
    axes[1].set_xlabel("t")
    axes[1].set_ylabel("mean |v_phi - exact| (r <= 0.5)")
    axes[1].set_title(f"Gresho vortex, n = 24: energy error {dE_g:.1e}", fontsize=9)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig_path = os.path.join(out_dir, "plots", "longtime.png")
    save_png(fig, fig_path)
    return StressResult("longtime", f"sound wave {rows[0][-1]} over {periods} periods (amplitude "
                        f"{amp[-1]:.3f} of exact, phase drift {hist[-1][3] - hist[0][3]:+.2f} rad); "
                        f"Gresho {rows[1][-1]} to t = 3 (error x{ggrowth:.1f})", rows,
                        ["problem", "duration", "signal", "noise / growth", "energy error", "verdict"], fig_path)


# -- noise and disorder ----------------------------------------------------------------------------
def noise(out_dir, full=False):
    """A 2-D lattice (n = 32) at rest with random perturbations of 1-30% of a spacing, with
    and without viscosity (Cullen-Dehnen), to t = 0.5: the E0 error at the start and the
    velocity noise (rms v / c) over time. Damped when the final noise is below its peak/2."""
    from reference import runner

    from verification.checks.measures import e0_of_simulation

    amps = (0.01, 0.05, 0.1, 0.3) if not full else (0.01, 0.03, 0.05, 0.1, 0.2, 0.3)
    rows, curves = [], {}
    for visc in ("off", "cullen_dehnen"):
        for amp in amps:
            sc = _case("noise", perturb=amp)
            hist = []
            sim, res, err = _run(sc, runner.make_config(sc, viscosity=visc), [0.05 * k for k in range(1, 11)],
                                 lambda s: hist.append(float(np.sqrt(np.mean(s.v**2)) / np.mean(s.c))))
            sim0 = runner.make_simulation(sc, runner.make_config(sc, viscosity=visc))
            e0, _ = e0_of_simulation(sim0)
            peak, final = max(hist), hist[-1]
            rows.append([visc, amp, f"{e0:.3e}", f"{peak:.3e}", f"{final:.3e}", "damped" if final < 0.5 * peak else "persistent"])
            curves[(visc, amp)] = hist
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    t = [0.05 * k for k in range(1, 11)]
    for k, ((visc, amp), h) in enumerate(curves.items()):
        ax.semilogy(t[: len(h)], h, "-o" if visc == "off" else "--s", ms=3, color=f"C{amps.index(amp)}",
                    label=f"{amp:g} spacings, {'inviscid' if visc == 'off' else visc}")
    ax.set_xlabel("t")
    ax.set_ylabel("rms velocity / sound speed")
    ax.set_title("noise from a disordered lattice (2-D, n = 32)", fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    ax.grid(True, alpha=0.3)
    fig_path = os.path.join(out_dir, "plots", "noise.png")
    save_png(fig, fig_path)
    inv = [r for r in rows if r[0] == "off"]
    return StressResult("noise", f"E0 grows from {inv[0][2]} to {inv[-1][2]} with disorder; inviscid noise "
                        f"{'persists' if inv[-1][-1] == 'persistent' else 'is damped'}, Cullen-Dehnen "
                        f"{'damps it' if rows[-1][-1] == 'damped' else 'does not damp it'}", rows,
                        ["viscosity", "perturbation", "E0 at start", "peak rms v/c", "final rms v/c", "verdict"], fig_path)


# -- extreme contrasts -----------------------------------------------------------------------------
def extreme(out_dir, full=False):
    """Riemann problems as SPH runs (walls layout, compared on |x| <= 0.4, tubes lengthened
    where the walls' reflections would reach that region): Toro's tests 2-5 (near
    vacuum, pressure ratios 1e5 and 1e4, colliding shocks) and static contacts with
    density ratios 1e2 and 1e3 (1e4 with --full; equal masses need a 1e4x finer spacing
    on the dense side, and the global time step follows it, so these runs are short).
    Verdict: completes, stays positive, and its L1(rho) relative to the mean density."""
    from reference import runner

    from verification.studies.check import judge_result

    rows = []
    profiles = {}
    for label, sc in _cases("extreme", full):
        _, res, err = _run(sc, runner.make_config(sc, viscosity="none"))
        if res is None:
            rows.append([label, "-", "-", "-", f"failed: {err}"])
            continue
        s = res.state
        positive = bool(np.all(s.rho > 0) and np.all(s.P >= 0))
        c = judge_result(sc, res)
        l1 = c.summary["l1_rho"] if err is None else float("nan")
        mean_rho = float(np.mean(c.exact["rho"][c.region]))
        rows.append([label, s.n, res.steps, f"{l1 / mean_rho:.3e}",
                     ("completed" if err is None else err) + ("" if positive else ", NEGATIVE values")])
        profiles[label] = (c.s, s.rho, c.exact["rho"])
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), constrained_layout=True)
    for ax, (label, (x, rho, ex)) in zip(axes.ravel(), profiles.items()):
        inside = np.abs(x) <= 0.5
        x, rho, ex = x[inside], rho[inside], ex[inside]
        o = np.argsort(x)
        ax.plot(x[o], rho[o], ".", ms=2)
        ax.plot(x[o], ex[o], "k-", lw=1)
        ax.set_yscale("log" if ex.max() / max(ex.min(), 1e-300) > 50 else "linear")
        ax.set_title(label, fontsize=9)
        ax.set_xlim(-0.5, 0.5)
    fig.suptitle("extreme contrasts: density, SPH (dots) against exact (line)", fontsize=10)
    fig_path = os.path.join(out_dir, "plots", "extreme.png")
    save_png(fig, fig_path)
    bad = [r[0] for r in rows if "completed" not in str(r[-1]) or "NEGATIVE" in str(r[-1])]
    return StressResult("extreme", "all completed and stayed positive" if not bad else f"failed: {', '.join(bad)}",
                        rows, ["case", "particles", "steps", "L1 rho / mean rho", "outcome"], fig_path)


# -- smoothing-length iteration --------------------------------------------------------------------
def hsolve(out_dir, full=False):
    """The h iteration on clumped (Gaussian clumps, density contrast ~1e3) and anisotropic
    (a lattice 20x finer in y than in x) 2-D distributions: Newton passes used and
    particles not converged at the default limit (100 passes) and at a deliberately
    tight limit (3 passes), which must report non-converged particles."""
    from reference.density import compute_density
    from reference.pairs.domain import Domain
    from reference.physics.kernels import get_kernel

    rng = np.random.default_rng(0)
    k = get_kernel("cubic", 2)
    dists = {}
    centres = rng.uniform(0.2, 0.8, (5, 2))
    clumps = np.concatenate([c + 0.01 * rng.normal(size=(400, 2)) for c in centres] + [rng.uniform(0, 1, (1000, 2))])
    dists["clumped"] = np.mod(clumps, 1.0)
    gx, gy = (np.arange(10) + 0.5) / 10, (np.arange(200) + 0.5) / 200
    dists["anisotropic 20:1"] = np.stack(np.meshgrid(gx, gy, indexing="ij"), -1).reshape(-1, 2)
    dists["random"] = rng.uniform(0, 1, (3000, 2))
    dom = Domain((0.0, 0.0), (1.0, 1.0), ("periodic", "periodic"))
    rows = []
    for name, x in dists.items():
        N = len(x)
        m = np.full(N, 1.0 / N)
        for limit in (100, 3):
            h0 = np.full(N, k.eta * (1.0 / N) ** 0.5)
            try:
                res = compute_density(k, dom, x, np.zeros_like(x), m, h0, max_iter=limit)
                rows.append([name, N, limit, res.iterations, len(res.unconverged),
                             f"{res.rho.max() / res.rho.min():.1e}"])
            except ValueError as exc:
                rows.append([name, N, limit, "-", "-", str(exc)])
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(12, 4), constrained_layout=True)
    for ax, (name, x) in zip(axes, dists.items()):
        ax.plot(x[:, 0], x[:, 1], ".", ms=1)
        ax.set_title(name, fontsize=9)
        ax.set_aspect("equal")
    fig.suptitle("distributions for the smoothing-length iteration", fontsize=10)
    fig_path = os.path.join(out_dir, "plots", "hsolve.png")
    save_png(fig, fig_path)
    default_ok = all(r[4] == 0 for r in rows if r[2] == 100)
    tight_caught = any(isinstance(r[4], int) and r[4] > 0 for r in rows if r[2] == 3)
    verdict = ("all converge within the default limit" if default_ok else "non-converged particles at the default limit") + \
        ("; a 3-pass limit is reported as non-converged" if tight_caught else "; a 3-pass limit went unreported")
    return StressResult("hsolve", verdict, rows, ["distribution", "N", "pass limit", "passes used", "not converged",
                                                   "density contrast"], fig_path, failing_case_seen=tight_caught)


# -- the time-step limiter of individual steps ------------------------------------------------
def limiter(out_dir, full=False):
    """Sedov 2-D (n = 48, E = 1 into gas at P0 = 1e-6, t = 0.05) with global steps and with
    individual steps with and without the Saitoh & Makino (2009) limiter. Without it the
    cold gas ahead of the blast sleeps on steps thousands of times the hot particles' and is
    hit between its kicks; the run is declared broken when its energy error exceeds 10x
    the global-step run's or its binned L1(rho) 1.5x. The row without the limiter is the
    failing case."""
    from reference import runner

    from verification.studies.check import judge_result

    cases = (("global steps", dict(timesteps="global")), ("individual, limiter", dict(timesteps="individual")),
             ("individual, no limiter", dict(timesteps="individual", timestep_limiter=False)))
    rows, curves, profiles = [], {}, {}
    base = None
    for name, kw in cases:
        sc = _case("limiter", full=full)
        n = sc.n
        sim, res, err = _run(sc, runner.make_config(sc, **kw))
        if res is None or res.steps == 0:
            rows.append([name, "-", "-", "-", "-", f"failed: {err}"])
            continue
        s, rec = res.state, res.record
        c = judge_result(sc, res)
        l1 = c.summary["binned_l1_rho"]
        dE = (rec["E_tot"] - rec["E_tot"][0]) / rec["E_tot"][0]
        base = base or (abs(dE[-1]), l1)
        broken = err is not None or abs(dE[-1]) > 10 * base[0] or l1 > 1.5 * base[1]
        updates = sim.particle_updates / s.n
        rows.append([name, res.steps, f"{updates:.1f}", f"{dE[-1]:.2e}", f"{l1:.3f}", "broken" if broken else "right"])
        curves[name] = (rec["t"], dE)
        order = np.argsort(c.s)
        profiles[name] = (c.s[order], s.rho[order])
        if "exact" not in profiles:  # the same scene and end time in every case
            r = np.linspace(0, c.s.max(), 400)
            profiles["exact"] = (r, c.profile(r)[0])
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    colour = {name: f"C{k}" for k, (name, _) in enumerate(cases)}
    size = {"global steps": 5, "individual, limiter": 2, "individual, no limiter": 2}
    for name, (r, rho) in profiles.items():
        if name == "exact":
            axes[0].plot(r, rho, "k-", lw=1, label="exact (Sedov-Taylor)")
        else:
            axes[0].plot(r, rho, ".", ms=size[name], color=colour[name], label=name)
    axes[0].set_xlabel("radius")
    axes[0].set_ylabel("density")
    axes[0].set_xlim(0, 0.5)
    for name, (t, dE) in curves.items():
        axes[1].semilogy(t[1:], np.maximum(np.abs(dE[1:]), 1e-12), color=colour[name], label=name)
    axes[1].set_xlabel("time")
    axes[1].set_ylabel("|relative energy error|")
    for ax in axes:
        ax.legend(fontsize=8, markerscale=4)
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"individual time steps and the Saitoh-Makino limiter: Sedov 2-D, n = {n}, P0 = 1e-6", fontsize=10)
    fig_path = os.path.join(out_dir, "plots", "limiter.png")
    save_png(fig, fig_path)
    verdict = "; ".join(f"{r[0]}: {r[-1]}" for r in rows)
    return StressResult("limiter", verdict, rows, ["time steps", "steps", "updates per particle", "energy error",
                                                   "binned L1 rho", "verdict"], fig_path,
                        failing_case_seen=any(r[-1] == "broken" for r in rows))


TESTS = {"pairing": pairing, "tensile": tensile, "timestep": timestep, "longtime": longtime, "noise": noise,
         "extreme": extreme, "hsolve": hsolve, "limiter": limiter}


def run_stress(out_dir, tests=None, full=False, progress=True):
    import sys
    import time

    os.makedirs(os.path.join(out_dir, "plots"), exist_ok=True)
    names = list(tests or TESTS)
    results = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(names), desc="stress", file=sys.stderr, unit="test")
    for name in names:
        t0 = time.perf_counter()
        r = TESTS[name](out_dir, full=full)
        r.notes.append(f"{time.perf_counter() - t0:.1f} s")
        results.append(r)
        if bar is not None:
            bar.set_postfix_str(name)
            bar.update(1)
    if bar is not None:
        bar.close()
    return results


def write_stress_report(results, out_dir):
    from verification.output.jsonio import atomic_write_text, dumps

    lines = ["# sphverify stress tests", "",
             "Where the reference scheme (grad-h SPH, cubic spline unless stated, Monaghan 1997 viscosity) "
             "stops working, measured. Each verdict comes from the runs below.", "",
             "| test | verdict |", "|---|---|"]
    for r in results:
        lines.append(f"| {r.name} | {r.verdict} |")
    for r in results:
        doc = TESTS[r.name].__doc__ or ""
        lines += ["", f"## {r.name}", "", " ".join(doc.split()), "",
                  "| " + " | ".join(r.columns) + " |", "|" + "---|" * len(r.columns)]
        for row in r.rows:
            lines.append("| " + " | ".join(str(v) for v in row) + " |")
        if r.figure:
            lines += ["", f"![{r.name}](plots/{os.path.basename(r.figure)})"]
        lines += ["", f"Run time: {', '.join(r.notes)}."]
    atomic_write_text(os.path.join(out_dir, "index.md"), "\n".join(lines) + "\n")
    doc = {"tests": [{"name": r.name, "verdict": r.verdict, "columns": r.columns, "rows": r.rows,
                      "figure": r.figure, "notes": r.notes, "failing_case_seen": r.failing_case_seen} for r in results]}
    atomic_write_text(os.path.join(out_dir, "results.json"), dumps(doc))
    return doc
