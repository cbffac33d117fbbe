"""Work against precision, beside SWIFT and PySPH (run by hand; issue 11).

    python benchmarks/bench_work_precision.py              # Sod 450-3600, Sedov 3-D 16^3-32^3
    python benchmarks/bench_work_precision.py --sedov 16,24,32,40 --backends numba
    python benchmarks/bench_work_precision.py --quick      # Sod 450/900, Sedov 16^3

For each problem in the other code's own setup, per backend (numpy, numba): CPU seconds
(user + sys of this process for the run, start-up and compilation excluded and printed
apart), steps, density passes per step, and L1 of the density; then the other code's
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
import math
import os
import sys
import time

import numpy as np

# issue 11, measured beside each other on this machine: (N, CPU s, L1 rho)
SWIFT_SOD = [(450, 0.39, 6.12e-3), (900, 0.99, 3.26e-3), (1800, 4.86, 1.85e-3), (3600, 17.8, 1.06e-3)]
SWIFT_SEDOV = [(16**3, 0.78, 0.319), (24**3, 2.6, 0.259), (32**3, 6.7, 0.200), (40**3, 12.9, 0.179)]
PYSPH_SOD = "PySPH mpm/tsph (its tube, gamma 1.4, t 0.15, 360-2880): CPU 3.8-12.1 s"


def cpu():
    t = os.times()
    return t.user + t.system


def run_sod(n, backend):
    from reference import runner, scenes
    from verification.checks.errors import scene_errors

    scene = scenes.get_scene("sod", n=n, gamma=5.0 / 3.0)
    cfg = runner.make_config(scene, backend=backend)
    c0 = cpu()
    res = runner.run_scene(scene, cfg)
    used = cpu() - c0
    err = scene_errors(scene, res.state)["l1_rho"]
    return res.state.n, used, res.steps, res.h_iterations / max(res.steps, 1), err


def run_sedov(n, backend):
    from reference import runner, scenes
    from verification.checks.errors import binned_l1

    scene = scenes.get_scene("sedov", n=n, dim=3, gamma=5.0 / 3.0, energy=1.0, p0=1e-6, t_end=0.05)
    cfg = runner.make_config(scene, backend=backend)
    c0 = cpu()
    res = runner.run_scene(scene, cfg)
    used = cpu() - c0
    s = res.state
    c = scene.compare(s.x, s.v, s.t)
    err = binned_l1(c.s, s.rho, s.m / s.rho, lambda r: scene.exact_at(r, s.t)[0], c.region)
    return s.n, used, res.steps, res.h_iterations / max(res.steps, 1), err


def cpu_at_error(rows, target):
    """Our CPU time where our L1 equals ``target`` (log-log interpolation; None outside)."""
    pts = sorted((r[4], r[1]) for r in rows)  # (L1, cpu), L1 ascending
    for (e1, c1), (e2, c2) in zip(pts, pts[1:]):
        if e1 <= target <= e2:
            f = (math.log(target) - math.log(e1)) / (math.log(e2) - math.log(e1))
            return math.exp(math.log(c1) + f * (math.log(c2) - math.log(c1)))
    return None


def table(title, rows_by_backend, other, other_name):
    print(f"\n{title}")
    print(f"{'backend':8s} {'N':>8s} {'CPU s':>8s} {'steps':>6s} {'h passes':>8s} {'L1 rho':>10s}")
    for backend, rows in rows_by_backend.items():
        for N, used, steps, passes, err in rows:
            print(f"{backend:8s} {N:8d} {used:8.2f} {steps:6d} {passes:8.2f} {err:10.3e}")
    print(f"{other_name} (measured beside us, issue 11):")
    for N, used, err in other:
        line = f"  N {N:6d}: CPU {used:6.2f} s, L1 {err:.3e}"
        for backend, rows in rows_by_backend.items():
            ours = cpu_at_error(rows, err)
            line += f";  {backend} at equal L1: " + (f"{ours:.2f} s = {ours / used:.2f}x" if ours else "outside our range")
        print(line)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sod", default="400,800,1600,3200", help="Sod dense-state n (N = 9n/8)")
    ap.add_argument("--sedov", default="16,24,32", help="Sedov 3-D lattice sides")
    ap.add_argument("--backends", default="numpy,numba")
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
    backends = [b for b in args.backends.split(",") if b]
    sod = {b: [run_sod(int(n), b) for n in args.sod.split(",")] for b in backends}
    table("Sod 1-D, SWIFT's SodShock_1D setup (gamma 5/3, t 0.2)", sod, SWIFT_SOD, "SWIFT SPHENIX")
    print(f"  ({PYSPH_SOD})")
    sedov = {b: [run_sedov(int(n), b) for n in args.sedov.split(",")] for b in backends}
    table("Sedov 3-D, SWIFT's SedovBlast_3D setup (gamma 5/3, t 0.05; binned L1)", sedov, SWIFT_SEDOV,
          "SWIFT (individual time steps)")


if __name__ == "__main__":
    main()
