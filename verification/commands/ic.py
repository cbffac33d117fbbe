"""``sphverify ic PROBLEM --n N --format swift|gadget|plain --out FILE``: the initial
conditions the reference starts a problem from, in another code's format, with a JSON of
the problem's parameters beside them (see :mod:`verification.codes.ic`)."""
from __future__ import annotations

from verification.commands.args import UsageError, parse_integer


def add_parser(sub):
    p = sub.add_parser("ic", help="write a problem's initial conditions in another code's format (SWIFT, GADGET-4)")
    p.add_argument("problem", help="a suite problem (sphverify check --help lists them)")
    p.add_argument("--n", default=None, help="particles per unit length (default: the problem's finest quick run)")
    p.add_argument("--label", default=None,
                   help="the configuration whose set-up to write (default: 'default', or the problem's first "
                        "where it has none of that name)")
    p.add_argument("--format", default="swift", choices=("swift", "gadget", "plain"))
    p.add_argument("--out", required=True, help="the file to write (FILE.json is written beside it)")
    p.add_argument("--json", action="store_true", help="print the parameters written beside the file")
    p.set_defaults(handler=run)


def run(args):
    from reference import scenes

    from verification import problems
    from verification.codes.ic import write_ic
    from verification.output.jsonio import check_output_path, dumps

    if args.problem not in problems.REGISTRY:
        raise UsageError(f"unknown problem {args.problem!r}; choose one of {', '.join(problems.names())}")
    prob = problems.get(args.problem)
    every = prob.runs("quick") + prob.runs("full")
    labels = list(dict.fromkeys(r.label for r in every))
    label = args.label
    if label is None:  # (the uniform state's configurations are its lattices: none is called 'default')
        label = "default" if "default" in labels or not labels else labels[0]
    runs = [r for r in every if r.label == label]
    if not runs:
        raise UsageError(f"{prob.name} has no configuration {label!r}; choose one of {', '.join(labels)}")
    n = parse_integer(args.n, "--n", 4, 10**7)
    params = dict(runs[0].params)
    if n is not None:
        params["n"] = n
    else:
        params = dict(max(runs, key=lambda r: r.resolution).params)
    check_output_path(args.out)
    scene = scenes.get_scene(prob.scene, **params)
    outputs = prob.external_outputs
    t_end = scenes.end_time(scene)
    meta = write_ic(args.out, scene, fmt=args.format, output_times=[t_end * k / outputs for k in range(outputs + 1)])
    if args.json:
        print(dumps(meta))
    else:
        print(f"{args.out}: {meta['particles']} particles of {prob.name} ({args.format} layout), gamma "
              f"{meta['gamma']:.6g}, t_end {meta['t_end']:.6g}, box {meta['box']}, "
              f"{'periodic' if meta['periodic'] else 'open'}; parameters in {args.out}.json")
    return 0
