"""Throughput and memory of the reference solver (run by hand).

    python benchmarks/bench_reference.py            # 1e4, 1e5 in 3-D; 1-D, 2-D; Sod table
    python benchmarks/bench_reference.py --big      # N = 1e6 in 3-D (numba) alone, and its peak memory
    python benchmarks/bench_reference.py --big --threads 1   # the same on the serial loops

Prints, per case: neighbour search, density (h iteration) and force times, pair
interactions per second per pass, and the Sod table (400, 800, 1600 per unit length).
Stage-skipping savings are printed as ratios.
"""
from __future__ import annotations

import argparse
import os
import resource
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the sphverify command sets it (verification/cli.py)

import numpy as np  # noqa: E402

from reference import runner, scenes
from reference.density import NeighbourCache, compute_density
from reference.pairs.domain import Domain
from reference.forces import compute_derivatives
from reference.physics.kernels import get_kernel
from reference.physics.viscosity import Viscosity
from verification.studies.check import judge_result


def lattice(N, dim, seed=0):
    n = round(N ** (1 / dim))
    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(*[g] * dim, indexing="ij"), -1).reshape(-1, dim)
    x += np.random.default_rng(seed).uniform(-0.1, 0.1, x.shape) / n
    return np.mod(x, 1.0)


def one_pass(N, dim, kernel="cubic", backend="numpy"):
    x = lattice(N, dim)
    N = len(x)
    k = get_kernel(kernel, dim)
    dom = Domain((0.0,) * dim, (1.0,) * dim, ("periodic",) * dim)
    m = np.full(N, 1.0 / N)
    v = np.random.default_rng(1).normal(0, 0.1, x.shape)
    h = k.eta * (1.0 / N) ** (1 / dim) * np.ones(N)
    t0 = time.perf_counter()
    cache = NeighbourCache.build(dom, x, v, h, 0.1, backend=backend)
    t1 = time.perf_counter()
    res = compute_density(k, dom, x, v, m, h, cache=cache, backend=backend)
    t2 = time.perf_counter()
    P = res.rho**(5 / 3)
    c = np.sqrt(5 / 3 * P / res.rho)
    compute_derivatives(k, res.cache, m, res.rho, res.h, res.f, P, c, 5 / 3, Viscosity(),
                        alpha=np.ones(N), backend=backend)
    t3 = time.perf_counter()
    pairs = len(res.cache.pairs)
    interacting = np.count_nonzero(res.cache.pairs.r_ij < res.h[res.cache.pairs.i])
    nngb = 2 * interacting / N + 1
    dens_per_pass = (t2 - t1) / res.iterations
    print(f"{backend:5s} {dim}-D N={N:>8d}  ngb~{nngb:5.1f}  search {t1 - t0:6.3f} s  density {t2 - t1:6.3f} s "
          f"({res.iterations} passes)  force {t3 - t2:6.3f} s  density+force (1 pass each) "
          f"{dens_per_pass + t3 - t2:6.3f} s  {pairs / dens_per_pass:9.3e} pairs/s density, "
          f"{pairs / (t3 - t2):9.3e} pairs/s force")


def sod_table():
    print("\n1-D Sod to t = 0.2 (gamma = 1.4, periodic layout, cubic, constant alpha)")
    print(f"{'n/length':>9s} {'N':>6s} {'steps':>6s} {'wall s':>7s} {'L1 rho':>10s}")
    for n in (400, 800, 1600):
        sc = scenes.get_scene("sod", n=n)
        r = runner.run_scene(sc, runner.make_config(sc))
        e = judge_result(sc, r).summary
        print(f"{n:9d} {r.state.n:6d} {r.steps:6d} {r.wall_s:7.2f} {e['l1_rho']:10.3e}")


def stage_skipping():
    print("\nStage skipping (wall-time ratios, same result where the stage would not change it)")
    sc = scenes.get_scene("soundwave", dim=2, n=48)
    t = {}
    for label, cfg in (("no viscosity stage", runner.make_config(sc)),
                       ("viscosity with alpha=0", runner.make_config(sc, viscosity="none").__class__(
                           viscosity=Viscosity(alpha=0.0, beta=0.0)))):
        r = runner.run_scene(sc, cfg)
        t[label] = r.wall_s
    print(f"  soundwave 2-D: viscosity pass skipped / run: {t['no viscosity stage'] / t['viscosity with alpha=0']:.2f}")
    sc = scenes.get_scene("sod", n=800)
    a = runner.run_scene(sc, runner.make_config(sc))
    b = runner.run_scene(sc, runner.make_config(sc, skin=0.0))
    print(f"  sod 1-D: neighbour reuse {a.neighbour_builds} builds vs {b.neighbour_builds}; "
          f"wall ratio reuse/rebuild {a.wall_s / b.wall_s:.2f}")
    sc = scenes.get_scene("sedov", dim=2, n=48)
    a = runner.run_scene(sc, runner.make_config(sc, viscosity="none"))
    b = runner.run_scene(sc, runner.make_config(sc, viscosity="balsara"))
    print(f"  sedov 2-D: no velocity-gradient pass (alpha const) / Balsara: {a.wall_s / b.wall_s:.2f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--big", action="store_true", help="only N = 1e6 in 3-D (compiled backend) and its peak memory")
    ap.add_argument("--threads", type=int, default=None, help="threads of the compiled loops (default: every core)")
    args = ap.parse_args()
    from reference import fast

    fast.warm_up()
    print(f"compiled loops on {fast.set_threads(args.threads)} thread(s)")
    if args.big:  # alone, so that the peak memory is this case's
        one_pass(1_000_000, 3, backend="numba")
        print(f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.2f} GiB")
        return
    for backend in ("numpy", "numba"):
        for N, dim in ((10_000, 3), (100_000, 3), (100_000, 1), (100_000, 2)):
            one_pass(N, dim, backend=backend)
    sod_table()
    stage_skipping()


if __name__ == "__main__":
    main()
