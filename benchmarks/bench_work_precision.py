"""Work against precision, beside SWIFT and PySPH (run by hand; issue 11).

    python benchmarks/bench_work_precision.py              # Sod 450-3600, Sedov 3-D 16^3-32^3
    python benchmarks/bench_work_precision.py --sedov 16,24,32,40 --backends numba
    python benchmarks/bench_work_precision.py --quick      # Sod 450/900, Sedov 16^3

For each problem in the other code's own setup, per backend (numpy, numba) and time-step
mode (global, individual): CPU seconds (user + sys of this process for the run, start-up
and compilation excluded and printed apart), steps, particle updates per particle,
density passes per step, L1 of the density, the energy and momentum drifts and the
throughput (particle updates per CPU second); the whole-process CPU time of a
`sphverify run` of Sod at 450 particles, start-up included; then the other code's
figures as measured on this machine (from issue 11, interleaved runs, CPU = user + sys of
the whole process) and the ratio of CPU time at equal error, interpolating our L1(CPU)
log-log between our resolutions (L1 falls with resolution at the measured order).

Setups: Sod as SWIFT's SodShock_1D (periodic box [0, 2], gamma 5/3, t = 0.2; `--n` counts
the dense state, so N = n + n/8 particles... 450 = 400 + 50); Sedov 3-D as SWIFT's
SedovBlast_3D (unit periodic cubic lattice, gamma 5/3, E = 1 near the centre, P0 1e-6,
t = 0.05; binned L1 of rho over r < 0.45, 64 bins). Our Sedov deposits E with a cubic
spline over two spacings where SWIFT puts it in the 8 central particles.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from dataclasses import dataclass

import numpy as np

# issue 11, measured beside each other on this machine: (N, CPU s, L1 rho)
SWIFT_SOD = [(450, 0.39, 6.12e-3), (900, 0.99, 3.26e-3), (1800, 4.86, 1.85e-3), (3600, 17.8, 1.06e-3)]
SWIFT_SEDOV = [(16**3, 0.78, 0.319), (24**3, 2.6, 0.259), (32**3, 6.7, 0.200), (40**3, 12.9, 0.179)]
PYSPH_SOD = "PySPH mpm/tsph (its tube, gamma 1.4, t 0.15, 360-2880): CPU 3.8-12.1 s"


def cpu():
    t = os.times()
    return t.user + t.system


def _drifts(res):
    """Relative energy drift and momentum drift (over sum m (|v| + c)) at the end."""
    rec, s = res.record, res.state
    scale_p = float(np.sum(s.m * (np.abs(s.v).sum(1) + s.c)))
    dp = max(abs(rec[k][-1] - rec[k][0]) for k in ("px", "py", "pz")) / scale_p
    return abs(rec["E_tot"][-1] - rec["E_tot"][0]) / abs(rec["E_tot"][0]), dp


def run_sod(n, backend, timesteps):
    from reference import runner, scenes
    from verification.checks.errors import scene_errors

    scene = scenes.get_scene("sod", n=n, gamma=5.0 / 3.0)
    cfg = runner.make_config(scene, backend=backend, timesteps=timesteps)
    c0 = cpu()
    res = runner.run_scene(scene, cfg)
    used = cpu() - c0
    err = scene_errors(scene, res.state)["l1_rho"]
    return Row(res.state.n, used, res.steps, res.simulation.particle_updates / res.state.n,
               res.h_iterations / max(res.steps, 1), err, *_drifts(res))


def run_sedov(n, backend, timesteps):
    from reference import runner, scenes
    from verification.checks.errors import binned_l1

    scene = scenes.get_scene("sedov", n=n, dim=3, gamma=5.0 / 3.0, energy=1.0, p0=1e-6, t_end=0.05)
    cfg = runner.make_config(scene, backend=backend, timesteps=timesteps)
    c0 = cpu()
    res = runner.run_scene(scene, cfg)
    used = cpu() - c0
    s = res.state
    c = scene.compare(s.x, s.v, s.t)
    err = binned_l1(c.s, s.rho, s.m / s.rho, lambda r: scene.exact_at(r, s.t)[0], c.region)
    return Row(s.n, used, res.steps, res.simulation.particle_updates / s.n, res.h_iterations / max(res.steps, 1),
               err, *_drifts(res))


@dataclass
class Row:
    N: int
    cpu: float
    steps: int
    updates: float   # particle updates per particle (= steps with global steps)
    passes: float    # density passes per step
    l1: float
    dE: float
    dp: float


def whole_process(args):
    """CPU seconds (user + sys) of a whole ``sphverify`` process, start-up included."""
    import subprocess

    before = os.times()
    subprocess.run([sys.executable, "-m", "verification.cli", *args], check=True, stdout=subprocess.DEVNULL)
    after = os.times()
    return (after.children_user - before.children_user) + (after.children_system - before.children_system)


def cpu_at_error(rows, target):
    """Our CPU time where our L1 equals ``target`` (log-log interpolation; None outside)."""
    from verification.studies.report import loglog_at

    return loglog_at([(r.l1, r.cpu) for r in rows], target)


def table(title, rows_by_mode, other, other_name):
    print(f"\n{title}")
    print(f"{'backend/steps':20s} {'N':>7s} {'CPU s':>7s} {'steps':>6s} {'upd/N':>6s} {'passes':>6s} "
          f"{'L1 rho':>9s} {'dE/E':>8s} {'dp':>8s} {'N/CPU s':>8s}")
    for mode, rows in rows_by_mode.items():
        for r in rows:
            print(f"{mode:20s} {r.N:7d} {r.cpu:7.2f} {r.steps:6d} {r.updates:6.1f} {r.passes:6.2f} "
                  f"{r.l1:9.3e} {r.dE:8.1e} {r.dp:8.1e} {r.N * r.updates / r.cpu:8.3g}")
    print(f"{other_name} (measured beside us, issue 11):")
    for N, used, err in other:
        line = f"  N {N:6d}: CPU {used:6.2f} s, L1 {err:.3e}"
        for mode, rows in rows_by_mode.items():
            ours = cpu_at_error(rows, err)
            line += f";  {mode} at equal L1: " + (f"{ours:.2f} s = {ours / used:.2f}x" if ours else "outside our range")
        print(line)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sod", default="400,800,1600,3200", help="Sod dense-state n (N = 9n/8)")
    ap.add_argument("--sedov", default="16,24,32", help="Sedov 3-D lattice sides")
    ap.add_argument("--backends", default="numpy,numba")
    ap.add_argument("--timesteps", default="global,individual")
    ap.add_argument("--numpy-sedov-max", type=int, default=24, help="largest Sedov side run on the NumPy backend")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    if args.quick:
        args.sod, args.sedov = "400,800", "16"
    t0 = time.perf_counter()
    import reference.runner  # noqa: F401  (start-up: imports of the solver and the harness)
    import verification.checks.errors  # noqa: F401
    from reference import fast
    startup = time.perf_counter() - t0
    compile_s = fast.warm_up()
    print(f"start-up (imports) {startup:.2f} s; numba compile/cache load {compile_s:.2f} s (excluded below); "
          f"python {sys.version.split()[0]}, numba {'yes' if fast.available() else 'no'}")
    with tempfile.TemporaryDirectory() as tmp:
        for mode in args.timesteps.split(","):
            whole = whole_process(["run", "sod", "--n", "400", "--gamma", str(5 / 3), "--timesteps", mode,
                                   "--out", os.path.join(tmp, mode), "--snapshots", "0"])
            print(f"`sphverify run sod --n 400 --gamma 5/3 --timesteps {mode}` (450 particles), whole process, "
                  f"start-up included: CPU {whole:.2f} s (SWIFT's whole process: {SWIFT_SOD[0][1]:.2f} s)")
    modes = [(b, t) for b in args.backends.split(",") if b for t in args.timesteps.split(",") if t]
    sod = {f"{b}/{t}": [run_sod(int(n), b, t) for n in args.sod.split(",")] for b, t in modes}
    table("Sod 1-D, SWIFT's SodShock_1D setup (gamma 5/3, t 0.2)", sod, SWIFT_SOD, "SWIFT SPHENIX")
    print(f"  ({PYSPH_SOD})")
    sedov = {f"{b}/{t}": [run_sedov(int(n), b, t) for n in args.sedov.split(",")
                          if b != "numpy" or int(n) <= args.numpy_sedov_max] for b, t in modes}
    table("Sedov 3-D, SWIFT's SedovBlast_3D setup (gamma 5/3, t 0.05; binned L1)", sedov, SWIFT_SEDOV,
          "SWIFT (individual time steps)")


if __name__ == "__main__":
    main()
