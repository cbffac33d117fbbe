"""``sphverify properties --adapter module:object``: every property on any SPH code."""
from __future__ import annotations

from pathlib import Path

from verification.commands.args import UsageError, parse_integer


def add_parser(sub):
    p = sub.add_parser("properties", help="run the conservation/invariance/variational properties on an adapter")
    p.add_argument("--adapter", default="verification.adapter:ReferenceCode",
                   help="module:object following verification.adapter.SPHCode (default: the reference)")
    p.add_argument("--dim", default="1,2,3", help="dimensions, e.g. 1 or 1,2,3")
    p.add_argument("--examples", default=None, help="hypothesis examples per property (1 to 10000)")
    p.add_argument("--profile", default="ci", choices=["ci", "thorough"])
    p.add_argument("--properties", default=None, help="comma-separated subset of the properties")
    p.add_argument("--no-variational", action="store_true", help="skip the mpmath variational check")
    p.add_argument("--no-consistency", action="store_true",
                   help="skip the consistency study of the density and acceleration (manufactured fields)")
    p.add_argument("--report", default=None, metavar="DIR",
                   help="also write DIR/index.md (every result, the consistency tables) and DIR/plots/consistency.png")
    visc = p.add_mutually_exclusive_group()
    visc.add_argument("--viscous", dest="viscous", action="store_const", const=True, default=None,
                      help="evaluate with artificial viscosity only (default: hypothesis draws both)")
    visc.add_argument("--inviscid", dest="viscous", action="store_const", const=False,
                      help="evaluate without artificial viscosity only")
    p.add_argument("--formulation", default=None,
                   help="entropy, energy or entropy,energy (default: every formulation the adapter declares)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=run)


def run(args):
    from verification.adapters.protocol import AdapterError, load_adapter
    from verification.output.jsonio import dumps
    from verification.checks.properties import INTEGRATION_PROPERTIES, PROPERTIES, check_all
    from verification.checks.variational import check_variational

    try:
        dims = [int(d) for d in args.dim.split(",")]
    except ValueError:
        raise UsageError(f"--dim: expected dimensions like 1,2,3, got {args.dim!r}") from None
    if not dims or any(d not in (1, 2, 3) for d in dims):
        raise UsageError("--dim: dimensions must be 1, 2 or 3")
    examples = parse_integer(args.examples, "--examples", 1, 10000)
    if args.report is not None:  # a folder that cannot be written is refused before the checks run
        from verification.output.jsonio import ensure_folder

        ensure_folder(Path(args.report) / "plots")
    code = load_adapter(args.adapter)
    from verification.checks.properties import formulations_of

    offered = formulations_of(code)
    forms = offered
    if args.formulation is not None:
        forms = tuple(f.strip() for f in args.formulation.split(",") if f.strip())
        bad = [f for f in forms if f not in ("entropy", "energy")]
        if not forms or bad:
            raise UsageError(f"--formulation: choose entropy, energy or both, got {args.formulation!r}")
        missing = [f for f in forms if f not in offered]
        if missing:
            raise UsageError(f"{code.name} does not offer the {', '.join(missing)} formulation "
                             f"(it declares {', '.join(offered)})")
    known = list(PROPERTIES) + list(INTEGRATION_PROPERTIES)
    names = known if args.properties is None else [s.strip() for s in args.properties.split(",")]
    bad = [n for n in names if n not in known]
    if bad:
        raise UsageError(f"unknown properties {', '.join(bad)}; choose from {', '.join(known)}")

    def show(res):
        if not args.json:
            mark = "pass" if res.passed else "FAIL"
            line = f"  {res.dim}-D {res.name:20s} {mark}  ({res.examples} examples"
            line += f", worst {res.worst:.2e})" if res.passed and res.worst is not None else ")"
            print(line, flush=True)
            if not res.passed:
                print(f"      {res.message}\n      smallest failing example: {res.failing_example}", flush=True)

    if not args.json:
        print(f"properties of {code.name} (profile {args.profile})", flush=True)
    results = [r.as_dict() for r in check_all(code, dims, profile=args.profile, max_examples=examples,
                                               names=names, progress=show, viscous=args.viscous, formulations=forms)]
    def per_dimension(name, check, row, line):
        """``check(d)`` in each dimension: its row and line, or an adapter's error as a failure."""
        for d in dims:
            try:
                out = check(d)
            except AdapterError as exc:
                results.append({"name": name, "dim": d, "passed": False, "examples": 1, "worst": None,
                                "tolerance": None, "failing_example": None, "message": str(exc)})
                if not args.json:
                    print(f"  {d}-D {name:20s} FAIL  ({exc})", flush=True)
                continue
            results.append({"name": name, "dim": d, "failing_example": None, **row(out, d)})
            if not args.json:
                print(f"  {d}-D {name:20s} {'pass' if out.passed else 'FAIL'}  ({line(out)})", flush=True)

    if not args.no_variational and getattr(code, "kernel", None):
        per_dimension("variational", lambda d: check_variational(code, d),
                      lambda v, d: {"passed": v.passed, "examples": 1, "worst": v.rel_error, "tolerance": v.tolerance,
                                    "message": f"max |a + grad E/m| / max |a| = {v.rel_error:.3e}",
                                    **({} if v.passed else {"failing_example": f"{v.n} particles in {d}-D "
                                                            "(verification.variational.random_system seed 0)"})},
                      lambda v: f"relative error {v.rel_error:.2e}, tolerance {v.tolerance:.0e}")
    studies = []
    if not args.no_consistency:
        from verification.checks.consistency import check_consistency

        def consistency(d):
            studies.append(check_consistency(code, d, glass=args.report is not None))
            return studies[-1]

        per_dimension("consistency", consistency,
                      lambda c, d: {"passed": c.passed, "examples": len(c.points), "worst": None, "tolerance": None,
                                    "message": c.message, "points": [p.__dict__ for p in c.points]},
                      lambda c: c.message)
    failed = [r for r in results if not r["passed"]]
    if args.report is not None:
        _write_report(args.report, code, args, results, studies)
    if args.json:
        print(dumps({"adapter": args.adapter, "name": code.name, "profile": args.profile, "results": results,
                     "passed": not failed}))
    else:
        print(f"{len(results) - len(failed)} of {len(results)} passed", flush=True)
    return 1 if failed else 0


def _write_report(folder, code, args, results, studies):
    """``index.md`` with every property's result and the consistency study, its figure."""
    from verification.output.jsonio import atomic_write_text, ensure_folder
    from verification.studies.report import consistency_lines

    out = Path(folder)
    plots = ensure_folder(out / "plots")
    failed = [r for r in results if not r["passed"]]
    lines = [f"# Properties of {code.name}", "",
             f"`sphverify properties --adapter {args.adapter} --dim {args.dim} --profile {args.profile} "
             f"--report {folder}`: {len(results) - len(failed)} of {len(results)} passed.", "",
             "| dimension | property | verdict | examples | worst | tolerance | message |", "|---|---|---|---|---|---|---|"]
    for r in results:
        worst = "-" if r.get("worst") is None else f"{r['worst']:.2e}"
        tol = "-" if r.get("tolerance") is None else f"{r['tolerance']:.1e}"
        msg = r.get("message", "") + (f"; smallest failing example: {r['failing_example']}"
                                      if r.get("failing_example") else "")
        lines.append(f"| {r['dim']}-D | {r['name']} | {'pass' if r['passed'] else '**FAIL**'} | {r['examples']} | "
                     f"{worst} | {tol} | {msg.replace('|', chr(92) + '|')} |")
    lines.append("")
    if studies:
        lines += consistency_lines(studies, {}, plots)
    atomic_write_text(out / "index.md", "\n".join(lines) + "\n")
