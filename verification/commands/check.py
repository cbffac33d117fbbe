"""``sphverify check SNAPSHOT --problem P``: errors of another code's output against the
exact solution, with an exit status for CI (0 pass, 1 over threshold, 2 bad input)."""
from __future__ import annotations

from verification.cli import UsageError, parse_floats, parse_integer, parse_number


def add_parser(sub):
    p = sub.add_parser("check", help="compare a snapshot (SWIFT, GADGET, GIZMO, PySPH, Phantom, ...) with an exact solution")
    p.add_argument("snapshot")
    add_problem_options(p)
    p.add_argument("--max-l1", default=None, help="threshold E for all of l1_rho, l1_u, l1_p, or rho=E1,u=E2,p=E3")
    p.add_argument("--plot", default=None, help="write a PNG of the particles over the exact profile")
    p.add_argument("--thermo-tol", default=None,
                   help="fail (exit 1) when a stored field departs from P = (gamma-1) rho u, P = A rho^gamma or "
                        "c = sqrt(gamma P / rho) by more than this relative amount (default: report only)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=run)


def add_problem_options(p):
    """The problem and reader options shared by ``check`` and ``converge``."""
    p.add_argument("--problem", required=True, help="sod, sedov, noh, gresho or soundwave")
    p.add_argument("--gamma", default=None, help="adiabatic index (default: from the file, else the problem's)")
    p.add_argument("--left", default=None, help="sod left state RHO,U,P (default 1,0,1)")
    p.add_argument("--right", default=None, help="sod right state RHO,U,P (default 0.125,0,0.1)")
    p.add_argument("--x0", default=None, help="sod interface position")
    p.add_argument("--time", default=None, help="time (default: from the file)")
    p.add_argument("--region", default=None, help="comparison region A,B (x for sod, r for radial problems)")
    p.add_argument("--centre", default=None, help="centre X,Y[,Z] of radial problems (default: box centre)")
    p.add_argument("--energy", default="1", help="sedov blast energy (Kamm & Timmes convention)")
    p.add_argument("--rho0", default="1", help="ambient / background density")
    p.add_argument("--mass", default=None, help="particle mass, for files that store none")
    p.add_argument("--dim", default=None, help="dimension, when the file does not say")
    p.add_argument("--h-factor", default=None, help="support radius over the file's h (overrides the code's)")
    box = p.add_mutually_exclusive_group()
    box.add_argument("--periodic", dest="periodic", action="store_const", const=True, default=None,
                     help="treat the box as periodic (the default when the file has a BoxSize)")
    box.add_argument("--open", dest="periodic", action="store_const", const=False,
                     help="treat the domain as open or walled, not periodic")


def reader_kwargs(args) -> dict:
    return {"mass": parse_number(args.mass, "--mass", positive=True), "dim": parse_integer(args.dim, "--dim", 1, 3),
            "h_factor": parse_number(args.h_factor, "--h-factor", positive=True)}


def problem_kwargs(args) -> dict:
    """Keyword arguments of :func:`verification.checks.check.check_snapshot` from the options."""
    from verification.checks.check import PROBLEMS

    if args.problem not in PROBLEMS:
        raise UsageError(f"unknown problem {args.problem!r}; choose one of {', '.join(PROBLEMS)}")
    centre = None
    if args.centre is not None:
        centre = parse_floats(args.centre, "--centre")
        if len(centre) not in (1, 2, 3):
            raise UsageError(f"--centre: expected 1 to 3 finite coordinates, got {args.centre!r}")
    region = None if args.region is None else parse_floats(args.region, "--region", 2)
    if region is not None and not (0 <= region[1] - region[0] and region[0] < region[1]):
        raise UsageError(f"--region: expected A,B with A < B, got {args.region!r}")
    gamma = parse_number(args.gamma, "--gamma")
    if gamma is not None and not gamma > 1:
        raise UsageError(f"--gamma must be greater than 1, got {args.gamma!r}")
    states = {k: None if getattr(args, k) is None else parse_floats(getattr(args, k), f"--{k}", 3)
              for k in ("left", "right")}
    return dict(gamma=gamma, **states, x0=parse_number(args.x0, "--x0"),
                time=parse_number(args.time, "--time", positive=True), region=region, centre=centre,
                energy=parse_number(args.energy, "--energy", positive=True),
                rho0=parse_number(args.rho0, "--rho0", positive=True), periodic=args.periodic)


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
    from verification.checks.check import check_snapshot, plot_check
    from verification.output.jsonio import check_output_path, dumps
    from verification.readers.snapshots import read_snapshot

    kw = problem_kwargs(args)
    thresholds = parse_thresholds(args.max_l1)
    if args.plot:
        check_output_path(args.plot)
    snap = read_snapshot(args.snapshot, **reader_kwargs(args))
    thermo_tol = parse_number(args.thermo_tol, "--thermo-tol", non_negative=True)
    res = check_snapshot(snap, args.problem, thermo_tol=thermo_tol, **kw)
    sm = res.summary
    failed = {k: sm[f"l1_{k}"] for k, v in thresholds.items() if not sm[f"l1_{k}"] <= v}
    sm["thresholds"] = {f"l1_{k}": v for k, v in thresholds.items()}
    sm["passed"] = not failed
    if args.plot:
        plot_check(res, args.plot)
        sm["plot"] = args.plot
    if args.json:
        print(dumps(sm))
    else:
        print(f"{sm['file']} ({sm['code']}): {sm['problem']} at t = {sm['time']:.6g}, gamma = {sm['gamma']:.6g} "
              f"({sm['gamma_source']}), {sm['n']} of {sm['n_total']} particles in region {sm['region']}")
        for k in ("rho", "u", "p"):
            flag = "  FAIL" if k in failed else ""
            print(f"  l1_{k} = {sm['l1_' + k]:.4e}{flag}")
        print("  (volume-weighted: sum V_i |q_i - q_exact| / sum V_i, V_i = m_i / rho_i)")
        for key, item in sm.get("consistency", {}).items():
            flag = {None: "", True: "  pass", False: "  FAIL"}[item["passed"]]
            print(f"  thermodynamics: {item['message']}{flag}")
        for note in sm["notes"]:
            print(f"  note: {note}")
    return 1 if failed or not sm.get("consistent", True) else 0
