"""``sphverify suite``: the main job (see :mod:`verification.suite`)."""
from __future__ import annotations

import os
import sys
import time

from verification.cli import UsageError


def add_parser(sub):
    p = sub.add_parser("suite", help="convergence study of every standard problem, with a report")
    tier = p.add_mutually_exclusive_group()
    tier.add_argument("--quick", action="store_true", help="the quick tier (default, under 3 minutes on 2 cores)")
    tier.add_argument("--full", action="store_true", help="longer ladders")
    p.add_argument("--problems", default=None, help="comma-separated subset")
    p.add_argument("--out", default=None, help="output folder (default reports/quick or reports/full)")
    p.add_argument("--jobs", type=int, default=None, help="parallel runs (default: the number of cores)")
    p.add_argument("--executor", default="local", choices=["local", "dask"])
    p.add_argument("--scheduler", default=None, help="Dask scheduler address (with --executor dask)")
    p.add_argument("--json", action="store_true", help="print results.json to stdout")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(handler=run)


def run(args):
    from verification.output.jsonio import dumps
    from verification.studies.report import write_report
    from verification.studies.suite import PROBLEMS, run_suite, study

    tier = "full" if args.full else "quick"
    problems = None
    if args.problems:
        problems = [p.strip() for p in args.problems.split(",") if p.strip()]
        bad = [p for p in problems if p not in PROBLEMS]
        if bad:
            raise UsageError(f"unknown problems {', '.join(bad)}; choose from {', '.join(PROBLEMS)}")
    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    if jobs < 1:
        raise UsageError("--jobs must be at least 1")
    if args.scheduler and args.executor != "dask":
        raise UsageError("--scheduler needs --executor dask")
    if args.executor == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise UsageError("--executor dask needs dask.distributed: pip install 'sphverify[dask]'") from None
    out = args.out or os.path.join("reports", tier)
    specs = study(tier, problems)
    t0 = time.perf_counter()
    results = run_suite(specs, out, jobs=jobs, executor=args.executor, scheduler=args.scheduler,
                        progress=not args.no_progress)
    doc = write_report(results, out, tier=tier, wall_s=time.perf_counter() - t0, jobs=jobs, executor=args.executor)
    if args.json:
        print(dumps(doc))
    else:
        print(f"sphverify suite ({tier}): {len(results)} runs in {doc['wall_s']:.0f} s; report in {out}/index.md",
              file=sys.stdout)
        for k, v in doc["orders"].items():
            if v.get("order_rho") is not None:
                print(f"  {k:32s} L1(rho) order {v['order_rho']:.2f}")
    failed = [r for r in results if "failed" in r]
    return 1 if failed else 0
