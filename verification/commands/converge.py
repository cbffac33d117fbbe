"""``sphverify converge FILE FILE ... --problem P``: the order of accuracy of another
code's runs at several resolutions, judged against the expected band (exit 0 pass,
1 fail, 2 bad input)."""
from __future__ import annotations

import math

from verification.commands.args import UsageError
from verification.commands.check import add_problem_options, parse_thresholds, problem_kwargs, reader_kwargs


HELP = "convergence study of another code's snapshots at several resolutions"


def add_parser(sub):
    p = sub.add_parser("converge", help=HELP)
    p.add_argument("snapshots", nargs="*", help="snapshots of one problem at increasing resolution (at least 2)")
    p.add_argument("--code", default=None, metavar="FILE.toml",
                   help="instead of snapshots: run the problem's default ladder with this compiled code "
                        "(verification/codes/*.toml) and judge its snapshots")
    add_problem_options(p)
    p.add_argument("--expect-order", default=None,
                   help="LO:HI, the band every judged order must lie in (default: the suite's band for the problem)")
    p.add_argument("--quantity", default=None,
                   help="quantities whose orders are judged (default: the problem's, rho,u,p for the L1s)")
    p.add_argument("--max-l1", default=None, help="also require every file's L1 below E, or rho=E1,u=E2,p=E3")
    p.add_argument("--out", default=None, help="write a report (index.md, results.json, plots) into this folder")
    p.add_argument("--no-reference", action="store_true",
                   help="with --out: skip running the reference solver's ladder in the same set-up")
    p.add_argument("--junit", default=None, help="write JUnit XML: one test case per judged quantity")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=run)


def parse_band(text):
    from verification.checks.verdict import Band

    lo, sep, hi = str(text).partition(":")
    try:
        lo_v, hi_v = float(lo), float(hi)
    except ValueError:
        raise UsageError(f"--expect-order: expected LO:HI such as 0.6:1.2, got {text!r}") from None
    if not sep or not (math.isfinite(lo_v) and math.isfinite(hi_v)) or lo_v > hi_v:
        raise UsageError(f"--expect-order: expected LO:HI with finite LO <= HI, got {text!r}")
    return Band(lo_v, hi_v, ("rho", "u", "p"), "given with --expect-order")


def run(args):
    from verification.output.jsonio import atomic_write_text, check_output_path, dumps
    from verification.output.junit import Case, junit_xml
    from verification.readers import read_snapshot
    from verification.studies.converge import converge, quantity_key, reference_ladder, write_converge_report

    kw = problem_kwargs(args)
    band = parse_band(args.expect_order) if args.expect_order is not None else None
    quantities = None
    if args.quantity is not None:
        quantities = [q.strip() for q in args.quantity.split(",") if q.strip()]
        if not quantities:
            raise UsageError(f"--quantity: name at least one quantity, got {args.quantity!r}")
    thresholds = parse_thresholds(args.max_l1)
    if args.code:
        if args.snapshots:
            raise UsageError("give snapshots or --code, not both")
        args.snapshots = _code_ladder(args)
    if len(args.snapshots) < 2:
        raise UsageError("give at least two snapshots (three for an order with an uncertainty)")
    if len(set(args.snapshots)) < len(args.snapshots):
        raise UsageError("the same snapshot is given twice")
    if args.junit:
        check_output_path(args.junit)
    rk = reader_kwargs(args)
    snaps = [read_snapshot(p, **rk) for p in args.snapshots]
    study = converge(snaps, args.problem, band=band, quantities=quantities, max_l1=thresholds, **kw)
    quantities = study.quantities
    doc = study.as_dict()
    if args.out:
        from pathlib import Path

        ref = None if args.no_reference else reference_ladder(study, snaps, Path(args.out) / "cache")
        doc = write_converge_report(study, args.out, ref)
    if args.junit:
        cases = []
        for q in quantities:
            o = study.orders[q]
            msg = study.messages(q)
            text = f"order {o['order']!r} se {o['se']!r} local {o['local']!r}"
            cases.append(Case(f"{args.problem}/order_{q}", "fail" if msg else "pass", "; ".join(msg), text))
        atomic_write_text(args.junit, junit_xml(cases, "sphverify.converge"))
    if args.json:
        print(dumps(doc))
    else:
        print(f"{args.problem}: {len(study.files)} files, expected order [{study.band.lo:g}, {study.band.hi:g}] "
              f"({study.band_source})")
        for f in study.files:
            print(f"  {f['file']}: N = {f['n_total']}, resolution {f['resolution']:.4g}, "
                  + ", ".join(f"{quantity_key(q)} {f[quantity_key(q)]:.4e}" for q in study.measured))
        for q in study.measured:
            o = study.orders[q]
            if o["order"] is None:
                continue
            sd = "" if o["se"] is None else f" ± {o['se']:.2f}"
            loc = ", ".join("-" if v is None else f"{v:.2f}" for v in o["local"])
            mark = "" if q not in quantities else ("  FAIL" if study.messages(q, "order")
                                                  else "  " + (study.status or {}).get(q, "pass"))
            print(f"  order_{q} = {o['order']:.3f}{sd} (local {loc}){mark}")
        for m in study.messages():
            print(f"  FAIL: {m}")
        for n in study.notes:
            print(f"  note: {n}")
        if args.out:
            print(f"  report in {args.out}/index.md")
        print(f"verdict: {study.verdict if study.passed else 'FAIL'}")
    return 0 if study.passed else 1


def _code_ladder(args) -> list:
    """Run the problem's default ladder with the code of ``--code`` (cached like the
    suite's runs) and return its snapshots: the last of each run, or all of them for a
    problem measured over time."""
    from pathlib import Path

    from verification import problems
    from verification.codes.external import code_tag, load_code
    from verification.studies.suite import ExternalCode, run_suite, runs_for_code

    if args.problem not in problems.REGISTRY:
        raise UsageError(f"--code needs a suite problem, not a family: one of {', '.join(problems.names())}")
    try:
        code = load_code(args.code)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    prob = problems.get(args.problem)
    specs = [r for r in runs_for_code(code, "quick", [prob.name]) if r.label == "default"]
    if not specs:
        raise UsageError(f"{prob.name} has no run an external code can do")
    out = Path(args.out or f"runs/converge-{prob.name}")
    ext = ExternalCode(code, str(out.resolve() / "work" / code.name.replace(" ", "_")), code_tag(code))
    runs = run_suite(specs, out, jobs=1, progress=False, code=ext)
    failed = [r for r in runs if "failed" in r]
    if failed:
        raise UsageError(f"{code.name}: {len(failed)} run(s) failed; the first: {failed[0]['failed']}")
    files = []
    for r in runs:
        found = sorted(Path(r["workdir"]).glob(code.snapshots))
        files += [str(f) for f in (found if prob.series else found[-1:])]
    return files
