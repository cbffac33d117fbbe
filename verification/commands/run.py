"""``sphverify run SCENE``: run a scene of the reference solver and write snapshots."""
from __future__ import annotations

import os
import sys
from dataclasses import fields

from verification.commands.args import UsageError, parse_integer, parse_number

HELP = "run a scene with the reference solver"


def add_parser(sub):
    from reference.scenes import SCENES

    from verification import problems  # noqa: F401  (a problem's module may register its own scene)

    p = sub.add_parser("run", help=HELP)
    p.add_argument("scene", nargs="?", default=None,
                   help="a scene: " + ", ".join(name for name in SCENES if name != "ic"))
    p.add_argument("--ic", default=None, help="run the initial conditions of this file (SWIFT's HDF5 layout, as "
                                              "sphverify ic writes it; gamma, end time and periodicity from its "
                                              ".json beside it unless given) instead of a scene")
    p.add_argument("--n", default=None,
                   help="particles per unit length along one dimension, as the scene counts them (a shock tube: "
                        "in its dense state; SWIFT's current SodShock_1D makeIC.py makes 800 + 100 particles: --n 800)")
    p.add_argument("--dim", default=None, help="dimension 1, 2 or 3 (default: the scene's)")
    p.add_argument("--gamma", default=None, help="adiabatic index > 1 (default: the scene's)")
    p.add_argument("--kernel", default="cubic", help="cubic, quintic, wendland2, wendland4, wendland6")
    p.add_argument("--viscosity", default=None,
                   help="none (constant alpha), balsara, morris_monaghan, cullen_dehnen, or off")
    p.add_argument("--viscosity-form", default="monaghan97", help="monaghan97 or alphabeta")
    p.add_argument("--formulation", default="entropy", help="entropy or energy")
    p.add_argument("--backend", default="auto", choices=("auto", "numpy", "numba"),
                   help="pair sums: numba (compiled), numpy (the reference code itself), or auto (default): "
                        "numba, except for a run too short to pay for loading it (under a second)")
    p.add_argument("--threads", default=None,
                   help="threads of the compiled pair loops and neighbour search (default: every core this "
                        "process may use; 1: the serial loops). Results equal the serial run's to round-off")
    p.add_argument("--timesteps", default="auto", choices=("auto", "global", "individual"),
                   help="one step for all particles (global), power-of-two bins per particle with the "
                        "Saitoh-Makino limiter (individual), or auto (default): the scene's own choice (individual for "
                        "a blast into cold gas, global elsewhere: measured faster there)")
    p.add_argument("--cfl", default="0.25", help="Courant factor in (0, 2] (default 0.25)")
    p.add_argument("--conduction", default="0", help="artificial conduction alpha_u (Price 2008), 0 to 10; "
                                                     "default 0 (none)")
    p.add_argument("--layout", default=None, help="a shock tube's layout, where the scene has one: periodic (SWIFT's) "
                                                  "or walls (PySPH's)")
    p.add_argument("--lattice", default=None, help="cubic or glass, where the scene takes it")
    p.add_argument("--eta", default=None, help="h = eta (m/rho)^(1/dim), h the support radius (default: the kernel's)")
    p.add_argument("--t-end", default=None, help="end time (default: the scene's)")
    p.add_argument("--out", default=None, help="output folder (default runs/SCENE)")
    p.add_argument("--snapshots", default="1", help="snapshots after t = 0, the last at t-end (0 to 10000)")
    p.add_argument("--resume", action="store_true",
                   help="continue from the last snapshot in --out (same scene and options) instead of starting again")
    p.add_argument("--overwrite", action="store_true",
                   help="start a new run in an --out folder that holds another run's snapshots (they are removed)")
    p.add_argument("--force", action="store_true", help="run even when the memory estimate exceeds the available "
                                                        "memory or the time estimate exceeds an hour")
    p.add_argument("--json", action="store_true", help="print a JSON summary (errors, steps, time)")
    p.add_argument("--progress", action="store_true", help="force the progress bar on")
    p.set_defaults(handler=run)


def _judged(scene, result):
    """``check``'s judgement of the run's last state, where the scene is a problem's (a
    file's initial conditions are judged by the problem that wrote them: ``sphverify check``)."""
    from verification import problems
    from verification.studies.check import judge_result

    try:
        problem = problems.resolve(scene.name, scene.dim)
    except ValueError:
        return None
    return judge_result(scene, result, problem)


def run(args):
    from reference import runner, scenes
    from reference.simulation import SimulationError

    from verification.output.jsonio import dumps
    from verification.output.progress import TimeBar

    if args.ic is not None:
        if args.scene is not None:
            raise UsageError("give a scene or --ic FILE, not both")
        args.scene = "ic"
    elif args.scene is None or args.scene == "ic":
        raise UsageError(f"give a scene ({', '.join(n for n in scenes.SCENES if n != 'ic')}) or --ic FILE")
    if args.scene not in scenes.SCENES:
        raise UsageError(f"unknown scene {args.scene!r}; choose one of {', '.join(sorted(scenes.SCENES))}")
    n = parse_integer(args.n, "--n", 4, 10**7)
    dim = parse_integer(args.dim, "--dim", 1, 3)
    snapshots = parse_integer(args.snapshots, "--snapshots", 0, 10000)
    gamma = parse_number(args.gamma, "--gamma")
    if gamma is not None and not gamma > 1:
        raise UsageError(f"--gamma must be greater than 1, got {args.gamma!r}")
    t_end = parse_number(args.t_end, "--t-end")
    if t_end is not None and not t_end > 0:
        raise UsageError(f"--t-end must be positive, got {args.t_end!r}")
    cfl = parse_number(args.cfl, "--cfl")
    if not 0 < cfl <= 2:
        raise UsageError(f"--cfl must be in (0, 2], got {args.cfl!r}")
    conduction = parse_number(args.conduction, "--conduction")
    if not 0 <= conduction <= 10:
        raise UsageError(f"--conduction must be between 0 and 10, got {args.conduction!r}")
    threads = parse_integer(args.threads, "--threads", 1, 1024)
    eta = parse_number(args.eta, "--eta")
    if eta is not None and not 0.5 <= eta <= 20:
        raise UsageError(f"--eta must be between 0.5 and 20 (support radius over spacing), got {args.eta!r}")
    params = {"n": n, "dim": dim, "gamma": gamma, "t_end": t_end, "layout": args.layout, "lattice": args.lattice}
    if args.ic is not None:
        params.update(_ic_params(args.ic, gamma, t_end, n))
    known = {f.name for f in fields(scenes.SCENES[args.scene])}
    for k in ("layout", "lattice"):
        if params[k] is not None and k not in known:
            raise UsageError(f"--{k} does not apply to scene {args.scene}")
    scene = scenes.get_scene(args.scene, **{k: v for k, v in params.items() if k in known})
    config = runner.make_config(scene, kernel=args.kernel, viscosity=args.viscosity, form=args.viscosity_form,
                                formulation=args.formulation, cfl=cfl, eta=eta, backend=args.backend,
                                timesteps=args.timesteps, conduction=conduction, threads=threads)
    out = args.out or f"runs/{args.scene}"
    _check_memory(scene, force=args.force)
    _check_time(scene, config, force=args.force)
    _check_out(out, resume=args.resume, overwrite=args.overwrite)
    t_end = scenes.end_time(scene)
    bar = TimeBar(t_end, desc=f"{args.scene}", enabled=True if args.progress else None)
    try:
        result = runner.run_scene(scene, config, out_dir=out, snapshots=snapshots, progress=bar,
                                  resume=args.resume)
    except SimulationError as exc:
        bar.close()
        print(f"sphverify run: {exc}; snapshots and conserved.csv are in {out}", file=sys.stderr)
        return 1
    except OSError as exc:  # a full disk or a file-size limit while writing: what was written stays good
        bar.close()
        print(f"sphverify run: {exc.filename or out}: {exc.strerror or exc}; {_last_good(out)}", file=sys.stderr)
        return 1
    except MemoryError:
        bar.close()
        print(f"sphverify run: out of memory{_limit_note()}; {_last_good(out)}", file=sys.stderr)
        return 1
    bar.close()
    summary = {"scene": scene.name, "params": scene.params(), "kernel": config.kernel,
               "viscosity": None if config.viscosity is None else config.viscosity.switch,
               "formulation": config.formulation, "timesteps": config.timesteps, "n": result.state.n,
               "steps": result.steps, "particle_updates": result.simulation.particle_updates,
               "wall_s": result.wall_s, "t_end": result.state.t, "out": str(out),
               "neighbour_builds": result.neighbour_builds,
               "h_unconverged_ids": [int(i) for i in result.unconverged_ids[:100]],
               "error_definition": "volume-weighted L1: sum V_i |q_i - q_exact| / sum V_i, V_i = m_i/rho_i"}
    judged = _judged(scene, result)
    if judged is not None:
        summary.update({k: judged.summary[k] for k in ("l1_rho", "l1_u", "l1_p")}, n_compared=judged.summary["n"])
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


def _ic_params(path, gamma, t_end, n):
    """The ``ic`` scene's parameters: dimension from the file, gamma, end time and
    periodicity from the JSON beside it (``sphverify ic`` writes one), the flags first."""
    import json
    from pathlib import Path

    import h5py
    import numpy as np

    if n is not None:
        raise UsageError("--n does not apply to --ic (the particles come from the file)")
    p = Path(path)
    if not p.is_file():
        raise UsageError(f"--ic {path}: no such file")
    try:
        with h5py.File(p, "r") as f:
            dim = int(np.ravel(f["Header"].attrs["Dimension"])[0]) if "Dimension" in f["Header"].attrs else 3
    except (OSError, KeyError) as exc:
        raise UsageError(f"--ic {path}: not an HDF5 initial-conditions file ({exc})") from None
    meta = {}
    side = Path(str(p) + ".json")
    if side.is_file():
        try:
            meta = json.loads(side.read_text())
        except (OSError, ValueError) as exc:
            raise UsageError(f"--ic: {side} cannot be read ({exc})") from None
    gamma = gamma if gamma is not None else meta.get("gamma")
    t_end = t_end if t_end is not None else meta.get("t_end")
    if gamma is None or t_end is None:
        raise UsageError(f"--ic {path}: give --gamma and --t-end (no {side.name} beside it says them)")
    return {"path": str(p), "dim": dim, "gamma": float(gamma), "t_end": float(t_end),
            "periodic": bool(meta.get("periodic", True)), "viscous": bool(meta.get("shocks", True))}


# bytes per particle of a run, measured (peak RSS over N) at 1e5-1e6 particles in 3-D
# with ~60 neighbours: the pair list (indices, separations) dominates
BYTES_PER_PARTICLE = {1: 2.0e3, 2: 2.5e3, 3: 3.0e3}
# address space a run maps beyond what the process holds when it starts (VmPeak less
# VmSize before the run, Sedov at 16^3-64^3, 200^2 and Sod at 2e4, numba backend):
# 0.15 GiB fixed plus 5.0, 2.0 and 1.2 kB per particle in 3-D, 2-D and 1-D; with margin
ADDRESS_SPACE_FIXED = 0.2 * 2**30
ADDRESS_SPACE_PER_PARTICLE = {1: 2.5e3, 2: 3.5e3, 3: 6.0e3}


def _particles(scene) -> int:
    """The particles a scene makes (its own estimate: :meth:`reference.scenes.Scene.particle_estimate`)."""
    return scene.particle_estimate()


def _check_memory(scene, force=False):
    """Refuse a run whose memory estimate exceeds the memory available, with the estimate."""
    N = _particles(scene)
    need = N * BYTES_PER_PARTICLE[scene.dim]
    try:
        avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        avail = None
    left = _address_space_left()
    mapped = ADDRESS_SPACE_FIXED + N * ADDRESS_SPACE_PER_PARTICLE[scene.dim]
    if left is not None and mapped > left and not force:
        raise UsageError(f"about {N:.3g} particles need about {mapped / 2**30:.2f} GiB of address space, more than the "
                         f"{left / 2**30:.2f} GiB the address-space limit in force (ulimit -v) leaves this "
                         "process: lower --n, raise the limit, or --force to try anyway")
    if avail is not None and need > avail and not force:
        raise UsageError(f"about {N:.3g} particles need about {need / 2**30:.1f} GiB, more than the "
                         f"{avail / 2**30:.1f} GiB available: lower --n, or --force to try anyway")


TIME_LIMIT_S = 3600.0  # a run estimated to take longer needs --force


def estimated_seconds(scene, config):
    """A run's time before it starts, and its particle updates
    (:func:`reference.runner.estimated_updates`), at the measured throughput of one core."""
    from reference import runner

    ic = scene.initial_conditions()
    updates = runner.estimated_updates(scene, config, ic)
    backend = runner.resolve_backend(scene, config, ic).backend
    return updates / runner.UPDATES_PER_SECOND[backend][scene.dim], updates


def _check_time(scene, config, force=False):
    """Refuse a run estimated to take over :data:`TIME_LIMIT_S`, saying how long."""
    if force:
        return
    seconds, updates = estimated_seconds(scene, config)
    if seconds > TIME_LIMIT_S:
        raise UsageError(f"this run would take about {seconds / 3600:.3g} h ({updates:.2g} particle updates at "
                         "the measured throughput of one core): lower --n, or --force to run it anyway")


def _last_good(out) -> str:
    """Where a stopped run's written output stands, and how to continue it."""
    from pathlib import Path

    done = sorted(Path(out).glob("snapshot_[0-9][0-9][0-9][0-9].hdf5"))
    if not done:
        return f"no snapshot was written to {out}"
    return f"the last good snapshot is {done[-1]}: free space (or memory) and continue with --resume"


def _limit_note() -> str:
    limit = _address_space_left()
    return "" if limit is None else " (the address-space limit in force, ulimit -v, allows this process " \
                                    f"{limit / 2**30:.2f} GiB more)"


def _address_space_left():
    """Bytes this process may still map under its address-space limit (``RLIMIT_AS``,
    ``ulimit -v``), or None when there is no limit."""
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft == resource.RLIM_INFINITY:
            return None
        with open("/proc/self/statm") as fh:
            used = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
        return max(soft - used, 0)
    except (ImportError, OSError, ValueError, IndexError):
        return None


def _check_out(out, resume, overwrite):
    """A new run must not mix its snapshots with another run's: refuse (or, with
    --overwrite, remove the old snapshots) unless resuming."""
    from pathlib import Path

    from verification.output.jsonio import ensure_folder

    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"--out {out}: exists and is not a folder")
    ensure_folder(folder)
    old = sorted(folder.glob("snapshot_[0-9][0-9][0-9][0-9].hdf5"))
    if old and not resume:
        if not overwrite:
            raise UsageError(f"--out {out} already holds {len(old)} snapshots of an earlier run: "
                             "--resume to continue it, --overwrite to replace it, or another --out")
        for f in old + [folder / "conserved.csv"]:
            if f.exists():
                f.unlink()
