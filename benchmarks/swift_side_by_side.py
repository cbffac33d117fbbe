"""SWIFT measured beside the reference on this machine (issue 23), for
``bench_work_precision.py``: run by hand where a SWIFT build is found.

    SWIFT_BUILD=/path/to/builds python benchmarks/swift_side_by_side.py --sedov 24,32,48 --threads 1,2
    SWIFT_BUILD=... python benchmarks/swift_side_by_side.py --ours '' --ours '--conduction 0.25'
    (SWIFT_REVISION=<commit> records the source's commit when the build cannot tell it)

SWIFT (SPHENIX, ``$SWIFT_BUILD/swift-3d/swift``) runs its SedovBlast_3D example's
parameters (``resolution_eta`` 1.2348, CFL 0.1, ``--hydro --limiter``) from a lattice
(unit periodic box, ``n^3`` particles of mass ``1/n^3``, gamma 5/3, P0 = 1e-6, E = 1 in
the 8 particles next to the centre) to t = 0.05, interleaved with the reference's run of
the same problem (our Sedov scene: the same lattice, E deposited over two spacings;
``--ours`` adds configurations of ours, each run in turn with the others: artificial
conduction, which SPHENIX has and our scene leaves off by default, say); each is timed
as a whole process (user + sys CPU of the child, and wall), and each code's density at
t = 0.05 is judged by the same binned L1 (64 bins, r < 0.45). The figures go to
``benchmarks/measured_swift.json`` with the date, this machine's CPU model and the SWIFT
commit; ``bench_work_precision.py`` reads them from there.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
FIGURES = HERE / "measured_swift.json"

PARAMS = """
InternalUnitSystem:
  UnitMass_in_cgs:     1
  UnitLength_in_cgs:   1
  UnitVelocity_in_cgs: 1
  UnitCurrent_in_cgs:  1
  UnitTemp_in_cgs:     1
TimeIntegration:
  time_begin: 0.
  time_end:   0.05
  dt_min:     1e-9
  dt_max:     1e-2
Snapshots:
  basename:   sedov
  time_first: 0.
  delta_time: 0.05
Statistics:
  delta_time: 1e-2
SPH:
  resolution_eta: 1.2348
  CFL_condition:  0.1
InitialConditions:
  file_name: ./sedov.hdf5
  periodic:  1
"""


def cpu_model() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine() -> dict:
    return {"cpu": cpu_model(), "cores": len(os.sched_getaffinity(0)), "host": platform.node()}


def write_lattice_ic(path, n, gamma=5.0 / 3.0, p0=1e-6, energy=1.0):
    """SWIFT's SedovBlast_3D set-up on an ``n^3`` lattice (its makeIC.py reads a glass),
    written by the harness's own SWIFT IC writer (:mod:`verification.codes.ic`)."""
    from verification.codes.ic import _write_hdf5

    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    N = x.shape[0]
    m = np.full(N, 1.0 / N)
    u = np.full(N, p0 / (gamma - 1.0))  # rho0 = 1
    r = np.linalg.norm(x - 0.5, axis=1)
    hot = np.argsort(r, kind="stable")[:8]
    u[hot] = energy / (8 * m[0])
    h = np.full(N, 1.2348 * 1.825742 / n)  # SWIFT solves h; a start near it
    _write_hdf5(path, "swift", x, np.zeros_like(x), m, u, h, np.ones(N), np.arange(1, N + 1, dtype=np.uint64),
                np.ones(3), 3)


def sedov_l1(n, path):
    """The binned L1 of the density of the snapshot ``path``, as ``check`` judges it with
    the set-up both codes ran (and as bench_work_precision judges ours)."""
    from reference import scenes
    from verification import problems
    from verification.readers import read_snapshot
    from verification.studies.check import check_snapshot

    scene = scenes.get_scene("sedov", n=n, dim=3, gamma=5.0 / 3.0, energy=1.0, p0=1e-6, t_end=0.05)
    problem = problems.get("sedov3d")
    snap = read_snapshot(path)
    return check_snapshot(snap, problem, gamma=scene.gamma, setup=problem.setup_options(scene)).summary["binned_l1_rho"]


def child_run(cmd, cwd=None, env=None):
    """Run ``cmd``; (CPU user + sys of the child, wall seconds)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=cwd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), wall


def run_swift(swift, n, threads):
    with tempfile.TemporaryDirectory() as tmp:
        write_lattice_ic(os.path.join(tmp, "sedov.hdf5"), n)
        Path(tmp, "params.yml").write_text(PARAMS)
        env = dict(os.environ, OMP_NUM_THREADS=str(threads))
        cpu, wall = child_run([swift, "--hydro", "--limiter", f"--threads={threads}", "params.yml"], cwd=tmp, env=env)
        l1 = sedov_l1(n, os.path.join(tmp, "sedov_0001.hdf5"))
    return {"n": n, "N": n**3, "threads": threads, "cpu_s": cpu, "wall_s": wall, "l1": l1}


def run_ours(n, threads, options=""):
    """The reference as a whole process (``sphverify run``, the default backend and steps;
    ``options``: more of ``run``'s options, e.g. ``--conduction 0.25``)."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "verification.cli", "run", "sedov", "--dim", "3", "--n", str(n), "--gamma",
               str(5.0 / 3.0), "--t-end", "0.05", "--threads", str(threads), "--out", tmp, "--snapshots", "1",
               *shlex.split(options)]
        cpu, wall = child_run(cmd)
        l1 = sedov_l1(n, os.path.join(tmp, "snapshot_0001.hdf5"))
    return {"n": n, "N": n**3, "threads": threads, "cpu_s": cpu, "wall_s": wall, "l1": l1, "options": options}


def swift_commit(swift) -> str:
    """SWIFT's version and configuration as its banner prints them (``--help`` shows it)."""
    try:
        out = subprocess.run([swift, "--help"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    keep = [line.strip() for line in out.splitlines() if line.strip().startswith(("Version", "Revision", "Config."))]
    return "; ".join(keep) or "unknown"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sedov", default="24,32,48", help="lattice sides")
    ap.add_argument("--threads", default="1,2", help="thread counts (each code run at each)")
    ap.add_argument("--repeat", type=int, default=1, help="interleaved repetitions (the least CPU is kept)")
    ap.add_argument("--ours", action="append", default=None, metavar="OPTIONS",
                    help="the reference's run options, one configuration each time given (default: one, the "
                         "defaults; e.g. --ours '' --ours '--conduction 0.25' measures both beside SWIFT)")
    ap.add_argument("--out", default=str(FIGURES))
    args = ap.parse_args(argv)
    build = os.environ.get("SWIFT_BUILD")
    swift = os.path.join(build, "swift-3d", "swift") if build else None
    if not swift or not os.access(swift, os.X_OK):
        print("no SWIFT build: set SWIFT_BUILD to the folder holding swift-3d/swift (see the module's docstring)")
        return 2
    configs = args.ours if args.ours else [""]
    rows = []
    for n in (int(v) for v in args.sedov.split(",")):
        for threads in (int(v) for v in args.threads.split(",")):
            best = {}
            for _ in range(args.repeat):  # interleaved: SWIFT, ours (each configuration), SWIFT, ours ...
                runs = [(("SWIFT", ""), lambda: run_swift(swift, n, threads))]
                runs += [(("sphverify", o), lambda o=o: run_ours(n, threads, o)) for o in configs]
                for key, fn in runs:
                    r = fn()
                    if key not in best or r["cpu_s"] < best[key]["cpu_s"]:
                        best[key] = r
            for (code, options), r in best.items():
                rows.append({"code": code, **r})
                print(f"{code:10s} n {n:3d}^3 threads {threads}: CPU {r['cpu_s']:7.2f} s  wall {r['wall_s']:7.2f} s  "
                      f"L1 rho {r['l1']:.4f}" + (f"  ({options})" if options else ""), flush=True)
    source = os.environ.get("SWIFT_REVISION")  # a build from `git archive` knows no revision: say it here
    doc = {"measured": time.strftime("%Y-%m-%d %H:%M"), "machine": machine(),
           "swift": swift_commit(swift) + (f"; source {source}" if source else ""),
           "problem": "Sedov 3-D, SWIFT's SedovBlast_3D parameters on a lattice, t = 0.05, binned L1 of rho",
           "runs": rows}
    tmp = args.out + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(doc, fh, indent=1)
    os.replace(tmp, args.out)
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
