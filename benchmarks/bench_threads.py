"""Threads, measured as whole processes (run by hand; never a timed test).

    python benchmarks/bench_threads.py                 # 3-D Sedov 24^3 to t = 0.05, 3 interleaved rounds
    python benchmarks/bench_threads.py --n 32 --rounds 5

Prints, for one and two threads, with the other core idle and with it kept busy by another
process: the whole process's CPU and wall time (minimum over interleaved rounds), the CPU
of two threads as a multiple of one thread's (the target: at most 1.15x, idle or busy),
and the wall-time speed-up. Then this machine's two-thread limit: two independent halves
of a compiled pair loop run at once in two processes against each alone (memory
bandwidth and shared caches set it below 2), and the solver's two-thread speed-up as a
fraction of that limit (the target: 90%). ``OMP_WAIT_POLICY`` is left to reference.fast
(passive) unless set; ``--spin`` measures the spinning default beside it. The workers follow
the load (reference.fast.Workers); ``--fixed`` measures two threads that all work beside it.
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def child(cmd, env=None):
    """(CPU user + sys, wall) of the child process ``cmd``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), wall


def sedov(n, threads, out, policy=None, fixed=False):
    env = dict(os.environ)
    if policy:
        env["OMP_WAIT_POLICY"] = policy
    if fixed:  # every thread works, whatever the load (reference.fast.Workers off)
        env["SPHVERIFY_FOLLOW_LOAD"] = "0"
    return child([sys.executable, "-m", "verification.cli", "run", "sedov", "--dim", "3", "--n", str(n), "--t-end",
                  "0.05", "--threads", str(threads), "--out", out, "--overwrite"], env)


PAIR_LOOP = r"""
import sys, time
import numpy as np
from reference import fast, scenes, runner
sc = scenes.get_scene("sedov", dim=3, n=int(sys.argv[1]))
sim = runner.make_simulation(sc, runner.make_config(sc, backend="numba", threads=1))
for _ in range(int(sys.argv[2])):
    sim.evaluate()
"""


FORCE_LOOP = r"""
import sys, time
import numpy as np
from reference import fast, scenes, runner
serial, threaded = fast._forces, fast._forces_threads
seen = {}
def spy(*a):
    seen["args"] = a
    return serial(*a)
fast._forces = spy
sc = scenes.get_scene("sedov", dim=3, n=int(sys.argv[1]))
sim = runner.make_simulation(sc, runner.make_config(sc, backend="numba", threads=1))
fast.set_threads(1)
sim.evaluate()
fast._forces = serial
a = seen["args"]
fast.set_threads(2)
S = 2 * getattr(fast, "SLICES_PER_THREAD", 1)  # the slices of two threads (1 per thread: the code before slices)
if hasattr(fast, "_slabs"):  # each slice's rows
    S = fast._slabs("forces", S, a[6].shape[0], a[6].shape[1] + 3)
threaded(*a, S)
one, two = [], []
for _ in range(int(sys.argv[2])):  # interleaved calls: the machine's drift falls on both
    t = time.perf_counter(); serial(*a); one.append(time.perf_counter() - t)
    t = time.perf_counter(); threaded(*a, S); two.append(time.perf_counter() - t)
r = np.array(one) / np.array(two)
print(np.median(one), np.median(two), np.percentile(r, 10), np.median(r), np.percentile(r, 90))
"""


def force_loop_speedup(n, reps):
    """The compiled force loop alone, serial against two threads (the loop's slices taken
    by whichever thread is free), call by call: seconds of each (medians) and the ratio's
    10th, 50th and 90th percentiles."""
    out = subprocess.run([sys.executable, "-c", FORCE_LOOP, str(n), str(reps)], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout.split()
    return [float(v) for v in out]


def pair_loop(n, reps):
    """One process evaluating the forces ``reps`` times on one thread (a pair loop)."""
    return [sys.executable, "-c", PAIR_LOOP, str(n), str(reps)]


def two_thread_limit(n, reps):
    """Wall time of two independent pair-loop processes run at once over one run alone:
    2 / that ratio is the machine's two-way speed-up for this loop."""
    _, alone = child(pair_loop(n, reps))
    t0 = time.perf_counter()
    procs = [subprocess.Popen(pair_loop(n, reps), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for _ in range(2)]
    for p in procs:
        p.wait()
    both = time.perf_counter() - t0
    return 2.0 * alone / both, alone, both


class Busy:
    """Another process keeping one core busy (a pure-Python loop)."""

    def __enter__(self):
        self.p = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        time.sleep(0.3)
        return self

    def __exit__(self, *exc):
        self.p.kill()
        self.p.wait()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=24)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--spin", action="store_true", help="also measure OpenMP's spinning default (ACTIVE waits)")
    ap.add_argument("--fixed", action="store_true",
                    help="also measure two threads that all work whatever the load (SPHVERIFY_FOLLOW_LOAD=0)")
    args = ap.parse_args()
    out = "/tmp/sphverify-bench-threads"
    variants = [(None, False)] + ([("ACTIVE", False)] if args.spin else []) + ([(None, True)] if args.fixed else [])
    cases = [(load, t, *v) for load in ("idle", "busy") for t in (1, 2) for v in (variants if t == 2 else [(None, False)])]
    best = {c: (float("inf"), float("inf")) for c in cases}
    sedov(args.n, 1, out)  # the compiled cache, loaded once before timing
    for _ in range(args.rounds):  # interleaved: each round runs every case once
        for c in cases:
            load, threads, pol, fixed = c
            if load == "busy":
                with Busy():
                    cpu, wall = sedov(args.n, threads, out, pol, fixed)
            else:
                cpu, wall = sedov(args.n, threads, out, pol, fixed)
            best[c] = (min(best[c][0], cpu), min(best[c][1], wall))
    print(f"3-D Sedov {args.n}^3 to t = 0.05, whole process, minimum over {args.rounds} interleaved rounds")
    print(f"{'other core':>10s} {'threads':>8s} {'wait':>8s} {'workers':>8s} {'CPU s':>7s} {'wall s':>7s} "
          f"{'CPU / 1 thread':>15s} {'speed-up':>9s}")
    for c in cases:
        load, threads, pol, fixed = c
        cpu1, wall1 = best[(load, 1, None, False)]
        cpu, wall = best[c]
        print(f"{load:>10s} {threads:8d} {(pol or 'passive').lower():>8s} {'fixed' if fixed else 'follow':>8s} "
              f"{cpu:7.2f} {wall:7.2f} {cpu / cpu1:15.2f} {wall1 / wall:9.2f}")
    limit, alone, both = two_thread_limit(args.n, 20)
    speedup = best[("idle", 1, None, False)][1] / best[("idle", 2, None, False)][1]
    print(f"\nthe machine's two-way limit on the force loop: {limit:.2f} (one process alone {alone:.2f} s, two at "
          f"once {both:.2f} s); the solver's two-thread speed-up {speedup:.2f} is {(speedup - 1) / (limit - 1):.0%} "
          "of the way from 1 to that limit (target 90%)")
    calls = 40
    one, two, r10, r50, r90 = force_loop_speedup(args.n, calls)
    print(f"the force loop alone, {calls} interleaved calls: {one * 1e3:.1f} ms on one thread, {two * 1e3:.1f} ms on "
          f"two (medians); speed-up {r50:.2f} (10th-90th percentile {r10:.2f}-{r90:.2f}), "
          f"{(r50 - 1) / (limit - 1):.0%} of the way to the limit")


if __name__ == "__main__":
    main()
