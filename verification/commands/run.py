"""``sphverify run SCENE``: run a scene of the reference solver and write snapshots."""
from __future__ import annotations

import sys
from dataclasses import fields

from verification.cli import UsageError


def add_parser(sub):
    p = sub.add_parser("run", help="run a scene with the reference solver")
    p.add_argument("scene", help="sod, sedov, noh, gresho, soundwave or uniform")
    p.add_argument("--n", type=int, default=None,
                   help="particles per unit length along one dimension (sod: in the dense state)")
    p.add_argument("--dim", type=int, default=None)
    p.add_argument("--gamma", type=float, default=None)
    p.add_argument("--kernel", default="cubic", help="cubic, quintic, wendland2, wendland4, wendland6")
    p.add_argument("--viscosity", default=None,
                   help="none (constant alpha), balsara, morris_monaghan, cullen_dehnen, or off")
    p.add_argument("--viscosity-form", default="monaghan97", help="monaghan97 or alphabeta")
    p.add_argument("--formulation", default="entropy", help="entropy or energy")
    p.add_argument("--cfl", type=float, default=0.25)
    p.add_argument("--layout", default=None, help="sod only: periodic (SWIFT) or walls (PySPH)")
    p.add_argument("--lattice", default=None, help="cubic or glass (sedov, noh, gresho, uniform)")
    p.add_argument("--eta", type=float, default=None, help="h = eta (m/rho)^(1/dim), h the support radius")
    p.add_argument("--t-end", type=float, default=None)
    p.add_argument("--out", default=None, help="output folder (default runs/SCENE)")
    p.add_argument("--snapshots", type=int, default=1, help="snapshots after t = 0, the last at t-end")
    p.add_argument("--resume", action="store_true",
                   help="continue from the last snapshot in --out (same scene and options) instead of starting again")
    p.add_argument("--json", action="store_true")
    p.add_argument("--progress", action="store_true", help="force the progress bar on")
    p.set_defaults(handler=run)


def run(args):
    from reference import runner, scenes
    from reference.simulation import SimulationError

    from verification.checks.errors import scene_errors
    from verification.output.jsonio import dumps
    from verification.output.progress import TimeBar

    if args.scene not in scenes.SCENES:
        raise UsageError(f"unknown scene {args.scene!r}; choose one of {', '.join(sorted(scenes.SCENES))}")
    if args.snapshots < 0:
        raise UsageError("--snapshots must not be negative")
    params = {"n": args.n, "dim": args.dim, "gamma": args.gamma, "t_end": args.t_end, "layout": args.layout,
              "lattice": args.lattice}
    known = {f.name for f in fields(scenes.SCENES[args.scene])}
    for k in ("layout", "lattice"):
        if params[k] is not None and k not in known:
            raise UsageError(f"--{k} does not apply to scene {args.scene}")
    scene = scenes.get_scene(args.scene, **{k: v for k, v in params.items() if k in known})
    config = runner.make_config(scene, kernel=args.kernel, viscosity=args.viscosity, form=args.viscosity_form,
                                formulation=args.formulation, cfl=args.cfl, eta=args.eta)
    out = args.out or f"runs/{args.scene}"
    t_end = scenes.end_time(scene)
    bar = TimeBar(t_end, desc=f"{args.scene}", enabled=True if args.progress else None)
    try:
        result = runner.run_scene(scene, config, out_dir=out, snapshots=args.snapshots, progress=bar,
                                  resume=args.resume)
    except SimulationError as exc:
        bar.close()
        print(f"sphverify run: {exc}; snapshots and conserved.csv are in {out}", file=sys.stderr)
        return 1
    bar.close()
    summary = {"scene": scene.name, "params": scene.params(), "kernel": config.kernel,
               "viscosity": None if config.viscosity is None else config.viscosity.switch,
               "formulation": config.formulation, "n": result.state.n, "steps": result.steps,
               "wall_s": result.wall_s, "t_end": result.state.t, "out": str(out),
               "neighbour_builds": result.neighbour_builds,
               "h_unconverged_ids": [int(i) for i in result.unconverged_ids[:100]],
               "error_definition": "volume-weighted L1: sum V_i |q_i - q_exact| / sum V_i, V_i = m_i/rho_i"}
    if hasattr(scene, "exact"):
        errs = scene_errors(scene, result.state)
        summary.update({k: errs[k] for k in ("l1_rho", "l1_u", "l1_p", "n_compared")})
    rec = result.record
    summary["energy_drift"] = float((rec["E_tot"][-1] - rec["E_tot"][0]) / abs(rec["E_tot"][0]))
    if args.json:
        print(dumps(summary))
    else:
        print(f"{scene.name}: {summary['n']} particles, {summary['steps']} steps, {summary['wall_s']:.2f} s, "
              f"t = {summary['t_end']:.4g}; output in {out}")
        for k in ("l1_rho", "l1_u", "l1_p"):
            if k in summary:
                print(f"  {k} = {summary[k]:.4e}")
        print(f"  relative energy drift = {summary['energy_drift']:.3e}")
    if result.unconverged_ids.size:
        print(f"sphverify run: warning: the h iteration did not converge for {result.unconverged_ids.size} "
              f"particles (ids {', '.join(map(str, result.unconverged_ids[:10]))}"
              f"{', ...' if result.unconverged_ids.size > 10 else ''})", file=sys.stderr)
    return 0
