"""Work against precision, beside SWIFT and PySPH (run by hand; issue 11).

    python benchmarks/bench_work_precision.py              # Sod 450-3600, Sedov 3-D 16^3-32^3
    python benchmarks/bench_work_precision.py --sedov 16,24,32,40 --backends numba
    python benchmarks/bench_work_precision.py --quick      # Sod 450/900, Sedov 16^3

For each problem in the other code's own setup, per backend (numpy, numba) and time-step
mode (global, individual): CPU seconds (user + sys of this process for the run, start-up
and compilation excluded and printed apart), steps, particle updates per particle,
density passes per step, L1 of the density, the energy and momentum drifts and the
throughput: particle updates and pair interactions (pairs the density and force sums
visited) per CPU second, beside the arithmetic's own time (``floor``: those pairs at the
cost per pair of the same loops run once over a whole list, measured at start-up; CPU
over floor is the distance to the machine); the whole-process CPU time of a `sphverify
run` of Sod at 450 particles, start-up included; then the other code's figures as
measured on this machine and the ratio of CPU time at equal error, interpolating our
L1(CPU) log-log between our resolutions (L1 falls with resolution at the measured order).

SWIFT's Sedov figures are read from ``benchmarks/measured_swift.json``, which
``benchmarks/swift_side_by_side.py`` writes where a SWIFT build is found (both codes as
whole processes, interleaved, at 1 and 2 threads); the table says when they were
measured, on which machine, and that they are stale when the machine differs or they are
over 30 days old. Without the file, the figures of issue 11 are shown, marked as such.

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

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the sphverify command sets it (verification/cli.py)

import numpy as np  # noqa: E402

# issue 11, measured beside each other on this machine: (N, CPU s, L1 rho); Sedov's are
# replaced by benchmarks/measured_swift.json where swift_side_by_side.py has written it
SWIFT_SOD = [(450, 0.39, 6.12e-3), (900, 0.99, 3.26e-3), (1800, 4.86, 1.85e-3), (3600, 17.8, 1.06e-3)]
SWIFT_SEDOV = [(16**3, 0.78, 0.319), (24**3, 2.6, 0.259), (32**3, 6.7, 0.200), (40**3, 12.9, 0.179)]
STALE_DAYS = 30
THREADS = {"n": 1}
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
    from verification.studies.check import judge_result

    scene = scenes.get_scene("sod", n=n, gamma=5.0 / 3.0)
    cfg = runner.make_config(scene, backend=backend, timesteps=timesteps, threads=THREADS["n"])
    c0 = cpu()
    res = runner.run_scene(scene, cfg)
    used = cpu() - c0
    err = judge_result(scene, res).summary["l1_rho"]
    return _row(res, used, err, backend)


def run_sedov(n, backend, timesteps):
    from reference import runner, scenes
    from verification.studies.check import judge_result

    scene = scenes.get_scene("sedov", n=n, dim=3, gamma=5.0 / 3.0, energy=1.0, p0=1e-6, t_end=0.05)
    cfg = runner.make_config(scene, backend=backend, timesteps=timesteps, threads=THREADS["n"])
    c0 = cpu()
    res = runner.run_scene(scene, cfg)
    used = cpu() - c0
    err = judge_result(scene, res).summary["binned_l1_rho"]
    return _row(res, used, err, backend)


def _row(res, used, err, backend):
    sim, n = res.simulation, res.state.n
    visits = sim.pair_sums
    floor = sum(visits[k] * PAIR_COST[(backend, sim.domain.dim)][k] for k in visits)
    return Row(n, used, res.steps, sim.particle_updates / n, res.h_iterations / max(res.steps, 1), err,
               *_drifts(res), pairs=sum(visits.values()), floor=floor,
               rebuilds=res.neighbour_builds / max(res.steps, 1))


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
    pairs: int = 0     # pair interactions the density and force sums visited
    floor: float = 0   # CPU seconds those visits take in the loops run alone (the arithmetic)
    rebuilds: float = 0  # neighbour-list rebuilds per step (the Verlet skin's)


PAIR_COST = {}  # (backend, dim) -> {"density": s, "forces": s} per pair, measured by measure_pair_cost


def measure_pair_cost(backend, dim):
    """Seconds per pair of the density and force sums over one whole list (a lattice of
    ~30000 particles with its own neighbours, the loops alone: no search, no iteration),
    the least of five runs: what the arithmetic of one pair interaction costs here."""
    from reference import scenes
    from reference.density import compute_density
    from reference.forces import compute_derivatives
    from reference.physics.kernels import get_kernel
    from reference.physics.viscosity import Viscosity

    scene = scenes.get_scene("uniform", n={1: 30000, 2: 170, 3: 31}[dim], dim=dim)
    ic = scene.initial_conditions()
    k = get_kernel("cubic", dim)
    d = compute_density(k, ic.domain, ic.x, ic.v, ic.m, ic.h, skin=0.15, backend=backend)
    cache, n = d.cache, ic.x.shape[0]
    P = np.full(n, 1.0)
    c = np.ones(n)

    def best(fn):
        times = []
        for _ in range(5):
            t0 = time.process_time()
            fn()
            times.append(time.process_time() - t0)
        return min(times) / len(cache.pairs)

    from reference.density import density_sums

    p = cache.ext.parent
    PAIR_COST[(backend, dim)] = {
        "density": best(lambda: density_sums(k, cache.pairs, ic.m[p], d.h[p], n, backend=backend)),
        "forces": best(lambda: compute_derivatives(k, cache, ic.m, d.rho, d.h, d.f, P, c, 5 / 3, Viscosity(),
                                                   alpha=np.ones(n), backend=backend)),
    }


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


def table(title, rows_by_mode, other, other_name, source="issue 11"):
    print(f"\n{title}")
    print(f"{'backend/steps':20s} {'N':>7s} {'CPU s':>7s} {'steps':>6s} {'upd/N':>6s} {'passes':>6s} "
          f"{'L1 rho':>9s} {'dE/E':>8s} {'dp':>8s} {'upd/s':>8s} {'pairs/s':>8s} {'floor s':>7s} {'CPU/floor':>9s} "
          f"{'builds/step':>11s}")
    for mode, rows in rows_by_mode.items():
        for r in rows:
            print(f"{mode:20s} {r.N:7d} {r.cpu:7.2f} {r.steps:6d} {r.updates:6.1f} {r.passes:6.2f} "
                  f"{r.l1:9.3e} {r.dE:8.1e} {r.dp:8.1e} {r.N * r.updates / r.cpu:8.3g} {r.pairs / r.cpu:8.3g} "
                  f"{r.floor:7.2f} {r.cpu / max(r.floor, 1e-9):9.1f} {r.rebuilds:11.2f}")
    print(f"{other_name} (measured beside us, {source}):")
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
    ap.add_argument("--threads", type=int, default=1, help="threads of the in-process runs (CPU is compared at 1)")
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
    fast.set_threads(args.threads)
    THREADS["n"] = args.threads
    for b in args.backends.split(","):
        for dim in (1, 3):
            measure_pair_cost(b, dim)
            cost = PAIR_COST[(b, dim)]
            print(f"the loops alone, {b} {dim}-D: density {cost['density'] * 1e9:.1f} ns, forces "
                  f"{cost['forces'] * 1e9:.1f} ns per pair")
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
    measured = read_side_by_side()
    other, source = SWIFT_SEDOV, "issue 11"
    if measured is not None:
        other = [(r["N"], r["cpu_s"], r["l1"]) for r in measured["runs"] if r["code"] == "SWIFT" and r["threads"] == 1]
        source = f"{measured['measured']}, {measured['status']}"
    table("Sedov 3-D, SWIFT's SedovBlast_3D setup (gamma 5/3, t 0.05; binned L1)", sedov, other,
          "SWIFT (individual time steps)", source)
    if measured is not None:
        side_by_side_table(measured)


def read_side_by_side(path=None):
    """The figures ``swift_side_by_side.py`` wrote, with ``status``: current, or stale and why."""
    import json

    from swift_side_by_side import FIGURES, machine

    path = FIGURES if path is None else path
    if not os.path.exists(path):
        print(f"\n(no {os.path.basename(path)}: SWIFT's Sedov figures are issue 11's; run "
              "benchmarks/swift_side_by_side.py where a SWIFT build is found to measure them here)")
        return None
    with open(path) as fh:
        doc = json.load(fh)
    why = []
    here = machine()
    if doc["machine"]["cpu"] != here["cpu"] or doc["machine"]["cores"] != here["cores"]:
        why.append(f"measured on another machine ({doc['machine']['cpu']}, {doc['machine']['cores']} cores)")
    age = (time.time() - time.mktime(time.strptime(doc["measured"], "%Y-%m-%d %H:%M"))) / 86400
    if age > STALE_DAYS:
        why.append(f"{age:.0f} days old")
    doc["status"] = "stale: " + "; ".join(why) if why else "current (this machine)"
    return doc


def side_by_side_table(doc):
    """Both codes as whole processes, interleaved: CPU at one thread, wall at two, and our
    cost where our L1 equals SWIFT's (log-log between our resolutions)."""
    from verification.studies.report import loglog_at

    print(f"\nSedov 3-D side by side, whole processes ({doc['measured']}, SWIFT {doc['swift']}; {doc['status']})")
    runs = doc["runs"]
    configs = list(dict.fromkeys(r.get("options", "") for r in runs if r["code"] == "sphverify"))
    for options in configs:  # each configuration of ours measured beside SWIFT (the defaults first)
        if len(configs) > 1:
            print(f" ours: `sphverify run sedov` {'with ' + options if options else 'with its defaults'}")
        for threads in sorted({r["threads"] for r in runs}):
            key = "cpu_s" if threads == 1 else "wall_s"
            ours = [r for r in runs if r["code"] == "sphverify" and r["threads"] == threads
                    and r.get("options", "") == options]
            for r in (r for r in runs if r["code"] == "SWIFT" and r["threads"] == threads):
                mine = next((o for o in ours if o["n"] == r["n"]), None)
                at = loglog_at([(o["l1"], o[key]) for o in ours], r["l1"])
                line = (f"  {threads} thread{'s' if threads > 1 else ''}, {r['n']}^3: SWIFT CPU {r['cpu_s']:6.2f} s "
                        f"wall {r['wall_s']:6.2f} s L1 {r['l1']:.4f}")
                if mine:
                    line += f" | ours CPU {mine['cpu_s']:6.2f} s wall {mine['wall_s']:6.2f} s L1 {mine['l1']:.4f}"
                line += (f" | ours at SWIFT's L1: {key.split('_')[0]} {at:.2f} s = {at / r[key]:.2f}x SWIFT's"
                         if at else " | SWIFT's L1 outside our range")
                print(line)


if __name__ == "__main__":
    main()
