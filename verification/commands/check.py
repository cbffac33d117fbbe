"""``sphverify check SNAPSHOT --problem P``: errors of another code's output against the
exact solution, with an exit status for CI (0 pass, 1 over threshold, 2 bad input)."""
from __future__ import annotations

from verification.commands.args import UsageError, parse_floats, parse_integer, parse_number


HELP = "compare a snapshot (SWIFT, GADGET, GIZMO, PySPH, Phantom, ...) with an exact solution"


def add_parser(sub):
    p = sub.add_parser("check", help=HELP)
    p.add_argument("snapshot", nargs="+", help="a snapshot; for a problem measured over time, the snapshots of "
                                               "one run")
    add_problem_options(p)
    p.add_argument("--max-l1", default=None, help="threshold E for all of l1_rho, l1_u, l1_p, or rho=E1,u=E2,p=E3")
    p.add_argument("--plot", default=None, help="write a PNG of the particles over the exact profile")
    p.add_argument("--thermo-tol", default=None,
                   help="fail (exit 1) when a stored field departs from P = (gamma-1) rho u, P = A rho^gamma or "
                        "c = sqrt(gamma P / rho) by more than this relative amount (default: 8 x the file's round-off for "
                        "the relations its code writes to its precision, SWIFT SPHENIX's and ours; the others reported only)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=run)


def add_problem_options(p):
    """The problem and reader options shared by ``check`` and ``converge``: the generic
    ones, then every registered problem's parameters (each read from the file unless
    given; a problem refuses the ones it does not take)."""
    from verification import problems

    p.add_argument("--problem", required=True,
                   help="a problem: " + ", ".join(problems.names()) + "; or a family, for a snapshot of any "
                        "dimension: " + ", ".join(problems.families()))
    p.add_argument("--gamma", default=None, help="adiabatic index (default: from the file, else the problem's)")
    p.add_argument("--time", default=None, help="time (default: from the file)")
    coordinates = sorted({f"{p.coordinate_help} ({p.family})" for p in problems.REGISTRY.values() if p.coordinate_help})
    p.add_argument("--region", default=None, help="comparison region A,B along the problem's profile coordinate: "
                                                  + ", ".join(coordinates))
    p.add_argument("--mass", default=None, help="particle mass, for files that store none")
    p.add_argument("--dim", default=None, help="dimension, when the file does not say")
    p.add_argument("--h-factor", default=None, help="support radius over the file's h (overrides the code's)")
    box = p.add_mutually_exclusive_group()
    box.add_argument("--periodic", dest="periodic", action="store_const", const=True, default=None,
                     help="treat the box as periodic (the default when the file has a BoxSize)")
    box.add_argument("--open", dest="periodic", action="store_const", const=False,
                     help="treat the domain as open or walled, not periodic")
    helps = {}
    for prob in problems.REGISTRY.values():  # each problem's declared options (one flag per name)
        for name, option in prob.options.items():
            helps.setdefault(name, option.help)
    for name, text in helps.items():
        p.add_argument(f"--{name.replace('_', '-')}", dest=f"opt_{name}", default=None, help=text)


def reader_kwargs(args) -> dict:
    return {"mass": parse_number(args.mass, "--mass", positive=True), "dim": parse_integer(args.dim, "--dim", 1, 3),
            "h_factor": parse_number(args.h_factor, "--h-factor", positive=True)}


def _option(name, text):
    from verification.problems.base import option_kinds

    kind, flag = option_kinds()[name], f"--{name.replace('_', '-')}"
    if isinstance(kind, tuple):
        if text not in kind:
            raise UsageError(f"{flag}: choose one of {', '.join(kind)}, got {text!r}")
        return text
    if kind == "state":
        values = parse_floats(text, flag, 3)
        if not (values[0] > 0 and values[2] > 0):
            raise UsageError(f"{flag}: expected RHO,U,P with RHO > 0 and P > 0, got {text!r}")
        return values
    if kind == "vector":
        values = parse_floats(text, flag)
        if len(values) not in (1, 2, 3):
            raise UsageError(f"{flag}: expected 1 to 3 finite coordinates, got {text!r}")
        return values
    return parse_number(text, flag, positive=kind == "positive", non_negative=kind == "non_negative")


def problem_kwargs(args) -> dict:
    """Keyword arguments of :func:`verification.studies.check.check_snapshot` from the options."""
    from verification import problems

    known = problems.names() + problems.families()
    if args.problem not in known:
        raise UsageError(f"unknown problem {args.problem!r}; choose one of {', '.join(known)}")
    region = None if args.region is None else parse_floats(args.region, "--region", 2)
    if region is not None and not region[0] < region[1]:
        raise UsageError(f"--region: expected A,B with A < B, got {args.region!r}")
    gamma = parse_number(args.gamma, "--gamma")
    if gamma is not None and not gamma > 1:
        raise UsageError(f"--gamma must be greater than 1, got {args.gamma!r}")
    options = {k[4:]: _option(k[4:], v) for k, v in vars(args).items() if k.startswith("opt_") and v is not None}
    return dict(gamma=gamma, time=parse_number(args.time, "--time", non_negative=True), region=region,
                periodic=args.periodic, **options)


def parse_thresholds(text):
    """``E`` (all of rho, u, p) or ``rho=E1,u=E2,p=E3``; every threshold finite and >= 0."""
    if text is None:
        return {}
    if "=" not in text:
        v = parse_number(text, "--max-l1", non_negative=True)
        return {"rho": v, "u": v, "p": v}
    out = {}
    for part in text.split(","):
        k, _, val = part.partition("=")
        k = k.strip()
        if k not in ("rho", "u", "p"):
            raise UsageError(f"--max-l1: unknown quantity {k!r} (use rho, u, p)")
        if k in out:
            raise UsageError(f"--max-l1: {k} given twice")
        out[k] = parse_number(val, f"--max-l1 {k}", non_negative=True)
    return out


def run(args):
    from verification.checks.check import plot_check
    from verification.output.jsonio import check_output_path, dumps
    from verification.readers import read_snapshot
    from verification.studies.check import check_series, check_snapshot, problem_for

    kw = problem_kwargs(args)
    thresholds = parse_thresholds(args.max_l1)
    if args.plot:
        check_output_path(args.plot)
        if not str(args.plot).lower().endswith(".png"):
            raise UsageError(f"--plot writes a PNG: give a file name ending in .png, got {args.plot!r}")
    if len(set(args.snapshot)) < len(args.snapshot):
        raise UsageError("the same snapshot is given twice")
    snaps = [read_snapshot(p, **reader_kwargs(args)) for p in args.snapshot]
    thermo_tol = parse_number(args.thermo_tol, "--thermo-tol", non_negative=True)
    prob = problem_for(args.problem, snaps[0].dim)
    series = None
    if prob.series:
        results, series = check_series(snaps, prob, thermo_tol=thermo_tol, **kw)
        res = results[-1]
    elif len(snaps) > 1:
        raise UsageError(f"{prob.name} is judged from one snapshot; give one (converge takes several resolutions)")
    else:
        res = check_snapshot(snaps[0], prob, thermo_tol=thermo_tol, **kw)
    sm = res.summary
    if series is not None:
        sm["series"] = {"files": [s.path for s in sorted(snaps, key=lambda s: s.time)], **series}
    failed = {k: sm[f"l1_{k}"] for k, v in thresholds.items() if not sm[f"l1_{k}"] <= v}
    sm["thresholds"] = {f"l1_{k}": v for k, v in thresholds.items()}
    sm["passed"] = not failed
    if args.plot:
        plot_check(res, args.plot)
        sm["plot"] = args.plot
    if args.json:
        print(dumps(sm))
    else:
        # the family and the file's dimension (a 1-D blast is no row "sedov2d")
        print(f"{sm['file']} ({sm['code']}): {sm['family']} {sm['dim']}-D at t = {sm['time']:.6g}, "
              f"gamma = {sm['gamma']:.6g} "
              f"({sm['gamma_source']}), {sm['n']} of {sm['n_total']} particles in region {sm['region']}")
        print("  parameters: " + ", ".join(f"{k} = {_shown(v['value'])} ({v['source']})"
                                           for k, v in sm["parameters"].items()))
        for k in ("rho", "u", "p"):
            flag = "  FAIL" if k in failed else ""
            print(f"  l1_{k} = {sm['l1_' + k]:.4e}{flag}")
        print("  (volume-weighted: sum V_i |q_i - q_exact| / sum V_i, V_i = m_i / rho_i)")
        for key, item in sm.get("consistency", {}).items():
            flag = {None: "", True: "  pass", False: "  FAIL"}[item["passed"]]
            print(f"  thermodynamics: {item['message']}{flag}")
        for key in sm.get("measured", ()):  # the problem's own measures of the snapshot
            if isinstance(sm.get(key), float):
                print(f"  {key} = {sm[key]:.4g}")
        for key, val in (series or {}).items():
            if isinstance(val, float):
                print(f"  over the series: {key} = {val:.4g}")
        for note in sm["notes"]:
            print(f"  note: {note}")
    return 1 if failed or not sm.get("consistent", True) else 0


def _shown(v):
    if isinstance(v, list):
        return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"
    return v if isinstance(v, str) else f"{v:.6g}"
