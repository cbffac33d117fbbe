"""``sphverify suite``: the main job (see :mod:`verification.studies.suite`), with
verdicts: exit 0 when every row passes, 1 when one fails, 2 for bad input."""
from __future__ import annotations

import json
import os
import sys
import time

from verification.commands.args import UsageError, parse_integer, parse_number

DEFAULT_OUT = os.path.join("runs", "suite-{tier}")


def add_parser(sub):
    p = sub.add_parser("suite", help="convergence study of every standard problem, with verdicts and a report")
    tier = p.add_mutually_exclusive_group()
    tier.add_argument("--quick", action="store_true",
                      help="the quick tier (default; under a minute on 2 idle cores, longer on a loaded machine)")
    tier.add_argument("--full", action="store_true", help="longer ladders (tens of minutes)")
    p.add_argument("--problems", default=None, help="comma-separated subset of the problems (see "
                                                     "verification/problems/: one module per family)")
    p.add_argument("--out", default=None,
                   help="output folder (default runs/suite-quick or runs/suite-full; the committed report in "
                        "reports/quick is regenerated only with --out reports/quick)")
    p.add_argument("--adapter", default=None,
                   help="module:object of another code's adapter: run the problems with its derivatives "
                        "(or its own step) instead of the reference solver")
    p.add_argument("--code", action="append", default=None, metavar="FILE.toml",
                   help="also run a compiled code described by this file (verification/codes/*.toml; repeatable): "
                        "its rows stand beside the reference's in one report")
    p.add_argument("--beside", action="append", default=None, metavar="MODULE:OBJECT",
                   help="also run another code's adapter (repeatable) beside the reference: its rows, "
                        "default@NAME, stand beside the reference's and the code files' in one report")
    p.add_argument("--baseline", default=None, help="a results.json to compare every run with (regressions fail)")
    p.add_argument("--regression-tolerance", default="0.02",
                   help="relative growth of an L1 over the baseline that fails (default 0.02: the reference is "
                        "deterministic; 2%% allows for floating-point differences between platforms and library "
                        "versions, amplified at shocks)")
    p.add_argument("--junit", default=None, help="write JUnit XML: a test case per problem row and per baseline comparison")
    p.add_argument("--jobs", default=None, help="parallel runs (default: the number of cores)")
    p.add_argument("--executor", default="local", choices=["local", "dask"])
    p.add_argument("--scheduler", default=None, help="Dask scheduler address (with --executor dask)")
    p.add_argument("--timeout", default=None,
                   help="seconds an adapter's run may take before it fails and the others go on (default 600 in "
                        "the quick tier, 3600 in the full; a code file gives its own code's timeout)")
    p.add_argument("--strict", action="store_true",
                   help="also fail on rows that are 'above band' (faster than the method's order: pre-asymptotic) or "
                        "'inconclusive' (a signal at the code's precision); by default only 'fail' fails")
    p.add_argument("--json", action="store_true", help="print results.json to stdout")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(handler=run)


def _baseline(path):
    try:
        with open(path) as fh:
            doc = json.load(fh)
    except FileNotFoundError:
        raise UsageError(f"--baseline {path}: no such file") from None
    except IsADirectoryError:
        raise UsageError(f"--baseline {path}: is a folder; give its results.json") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UsageError(f"--baseline {path}: not a readable results.json ({type(exc).__name__})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("runs"), list):
        raise UsageError(f"--baseline {path}: not a suite results.json (no list of runs)")
    return doc


def run(args):
    from verification.output.jsonio import atomic_write_text, check_output_path, dumps
    from verification.output.junit import junit_xml
    from verification.studies.report import start_reference_consistency, stop_reference_consistency, write_report
    from verification import problems as registry
    from verification.studies.suite import adapter_study, run_beside, run_suite, study
    from verification.studies.verdicts import compare_baseline, junit_cases

    PROBLEMS = registry.names()
    tier = "full" if args.full else "quick"
    problems = None
    if args.problems is not None:
        problems = [p.strip() for p in args.problems.split(",") if p.strip()]
        if not problems:
            raise UsageError(f"--problems: no problem named; choose from {', '.join(PROBLEMS)}")
        bad = [p for p in problems if p not in PROBLEMS]
        if bad:
            raise UsageError(f"unknown problems {', '.join(bad)}; choose from {', '.join(PROBLEMS)}")
    jobs = parse_integer(args.jobs, "--jobs", 1, 256) or os.cpu_count() or 1
    if args.scheduler and args.executor != "dask":
        raise UsageError("--scheduler needs --executor dask")
    if args.executor == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise UsageError("--executor dask needs dask.distributed: pip install 'sphverify[dask]'") from None
    timeout = parse_number(args.timeout, "--timeout")
    if timeout is not None and not 0 < timeout <= 7 * 86400:
        raise UsageError(f"--timeout must be a number of seconds in (0, 604800], got {args.timeout!r}")
    tol = parse_number(args.regression_tolerance, "--regression-tolerance")
    if not 0 <= tol < 10:
        raise UsageError(f"--regression-tolerance must be a fraction in [0, 10), got {args.regression_tolerance!r}")
    baseline = _baseline(args.baseline) if args.baseline else None
    if args.junit:
        check_output_path(args.junit)
    if args.adapter or args.beside:
        from verification.adapters.protocol import load_adapter

        for spec in [args.adapter] * bool(args.adapter) + (args.beside or []):
            load_adapter(spec)  # fails now, with one line, if it cannot be loaded
        if args.beside and len(set(args.beside)) < len(args.beside):
            raise UsageError("--beside: the same adapter is given twice")
    codes = []
    if args.code:
        from verification.codes.external import load_code

        if len(set(args.code)) < len(args.code):
            raise UsageError("--code: the same code file is given twice")
        try:
            codes = [load_code(path) for path in args.code]
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        if len({c.name for c in codes}) < len(codes):
            raise UsageError("--code: two code files have the same name")
    out = args.out or DEFAULT_OUT.format(tier=tier)
    specs = adapter_study(tier, problems) if args.adapter else study(tier, problems)
    if not specs:
        raise UsageError("no run of the problems asked for can be done through an adapter (walled tubes need the reference)")
    t0 = time.perf_counter()
    if not args.adapter and jobs > 1:  # the report's consistency study of the reference's kernels, beside the
        start_reference_consistency()  # runs (with one job, after them: a process of its own would be a second)
    try:
        results = run_suite(specs, out, jobs=jobs, executor=args.executor, scheduler=args.scheduler,
                            progress=not args.no_progress, adapter=args.adapter, timeout=timeout)
        from verification.studies.suite import run_codes

        code_runs, unsupported = run_codes(codes, out, tier=tier, problem_names=problems, jobs=jobs,
                                           executor=args.executor, scheduler=args.scheduler,
                                           progress=not args.no_progress, log=sys.stderr)
        results += code_runs
        for spec in args.beside or []:
            results += run_beside(spec, out, tier=tier, problem_names=problems, jobs=jobs, executor=args.executor,
                                  scheduler=args.scheduler, progress=not args.no_progress, timeout=timeout,
                                  log=sys.stderr)
    except BaseException:  # stopped, or a failure: no report, so no study beside it
        stop_reference_consistency()
        raise
    comparisons = compare_baseline(results, baseline, tol, args.baseline) if baseline is not None else None
    doc = write_report(results, out, tier=tier, wall_s=time.perf_counter() - t0, jobs=jobs, executor=args.executor,
                       adapter=args.adapter, baseline=comparisons, strict=args.strict, problems_asked=problems,
                       unsupported=unsupported)
    if args.junit:
        atomic_write_text(args.junit, junit_xml(junit_cases(doc, comparisons, args.strict), "sphverify.suite"))
    if args.json:
        print(dumps(doc))
    else:
        print(f"sphverify suite ({tier}{', ' + args.adapter if args.adapter else ''}): {len(results)} runs in "
              f"{doc['wall_s']:.0f} s; report in {out}/index.md")
        for v in doc["verdicts"]:
            order = v["orders"].get("energy") or v["orders"].get("rho") or v["orders"].get("u") or {}
            txt = f"order {order['order']:.2f}" if order.get("order") is not None else ""
            print(f"  {v['problem'] + '/' + v['label']:32s} {txt:12s} {v['verdict'].upper() if v['verdict'] == 'fail' else v['verdict']}")
            for c in v["checks"]:
                if c["status"] in ("fail", "inconclusive", "above band"):
                    print(f"      {c['name']}: {c['message']}")
            if v.get("cause"):
                print(f"      cause: {v['cause']}")
        for c in comparisons or []:
            if c["status"] == "fail":
                print(f"  REGRESSION {c['name']}: {c['message']}")
        print(f"verdict: {'pass' if doc['passed'] else 'FAIL'}")
    return 0 if doc["passed"] else 1
