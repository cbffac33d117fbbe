"""``sphverify stress``: stability limits of the reference scheme (see :mod:`verification.stress`)."""
from __future__ import annotations

from verification.commands.args import UsageError


def add_parser(sub):
    p = sub.add_parser("stress", help="stress-test numerical stability (pairing, CFL, long runs, noise, contrasts, h)")
    p.add_argument("--tests", default=None, help="comma-separated subset of: pairing, tensile, timestep, longtime, "
                                                 "noise, extreme, hsolve, limiter")
    p.add_argument("--out", default="runs/stress",
                   help="report folder (default runs/stress; the committed reports/stress is regenerated "
                        "only on purpose, with --out reports/stress)")
    p.add_argument("--full", action="store_true", help="more cases")
    p.add_argument("--json", action="store_true")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(handler=run)


def run(args):
    from verification.output.jsonio import dumps
    from verification.studies.stress import TESTS, run_stress, write_stress_report

    from verification.output.jsonio import ensure_folder

    tests = None
    if args.tests is not None:
        tests = [t.strip() for t in args.tests.split(",") if t.strip()]
        if not tests:
            raise UsageError(f"--tests is empty; choose from {', '.join(TESTS)}, or leave it out for all")
        bad = [t for t in tests if t not in TESTS]
        if bad:
            raise UsageError(f"unknown stress tests {', '.join(bad)}; choose from {', '.join(TESTS)}")
    ensure_folder(args.out)
    results = run_stress(args.out, tests, full=args.full, progress=not args.no_progress)
    doc = write_stress_report(results, args.out)
    if args.json:
        print(dumps(doc))
    else:
        for r in results:
            print(f"{r.name:10s} {r.verdict}")
        print(f"report in {args.out}/index.md")
    return 0
