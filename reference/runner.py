"""Run a scene: initial conditions -> :class:`~reference.simulation.Simulation` -> result.

This is the documented Python API behind ``sphverify run``::

    from reference import runner, scenes
    scene = scenes.get_scene(name, n=400, gamma=5/3)   # name: a registered scene (scenes.SCENES)
    result = runner.run_scene(scene, runner.make_config(scene, kernel="cubic"))
    result.state.rho, result.record["E_tot"]
"""
from __future__ import annotations

import csv
import os
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from .scenes import end_time
from .simulation import Config, Simulation, SimulationError
from .physics.viscosity import Viscosity

__all__ = ["make_config", "make_simulation", "run_scene", "default_timesteps", "compile_loops"]

_COMPILED: set = set()  # the thread counts this process has compiled the loops for (compile_loops)


def default_timesteps(scene) -> str:
    """``individual`` for a blast into cold gas (Sedov), ``global`` elsewhere (``sphverify run
    --timesteps auto``), as measured (benchmarks/bench_work_precision.py): in a blast the
    hot centre's steps are orders of magnitude shorter than the cold gas's, so individual
    steps do a fraction of the particle updates (Sedov 3-D 32^3: 17.5 per particle against
    115, CPU 15 s against 22 s at the same L1). Where the steps differ by less than a factor
    two (Sod: 430 updates per particle against 428 steps) every particle shares one bin and
    the bookkeeping and the rounding of steps down to powers of two only cost (Sod 450: CPU
    0.60 s against 0.30 s; Gresho 32^2: 256 steps against 171; Noh 2-D 32^2: 2.5 s against
    2.2 s at this size although 95 updates per particle against 313)."""
    return getattr(scene, "auto_timesteps", "global")


DEFAULT_CFL = 0.25  # dt = cfl h / v_sig, h the kernel's support radius


def make_config(scene, *, kernel="cubic", viscosity: str | None = None, form="monaghan97",
                formulation="entropy", cfl=DEFAULT_CFL, eta=None, timesteps="global", cd_speed="cd2010", **kw) -> Config:
    """A :class:`Config` for ``scene``. ``viscosity`` is a switch name (``none``,
    ``balsara``, ``morris_monaghan``, ``cullen_dehnen``), ``off`` for no viscosity
    stage, or None for the scene's default (a constant-alpha viscosity where the scene
    has shocks, no viscosity stage where it has none). ``timesteps``: ``global``,
    ``individual`` or ``auto`` (:func:`default_timesteps`). ``cd_speed``: the speed in the
    Cullen-Dehnen switch's ``alpha_loc`` (:class:`~reference.physics.viscosity.Viscosity`)."""
    if timesteps == "auto":
        timesteps = default_timesteps(scene)
    if viscosity is None:
        visc = Viscosity(form=form) if scene.shocks else None
    elif viscosity == "off":
        visc = None
    else:
        visc = Viscosity(form=form, switch=viscosity, cd_speed=cd_speed)
    return Config(kernel=kernel, eta=eta, formulation=formulation, viscosity=visc, cfl=cfl,
                  fixed_h=scene.fixed_h, timesteps=timesteps, **kw)


# particle updates per second of one core, measured with `sphverify run` (Sod 1-D at
# 2e3-1e4 particles, Sedov 2-D/3-D): the numba backend and the NumPy reference
UPDATES_PER_SECOND = {"numba": {1: 1.5e6, 2: 6e5, 3: 3e5}, "numpy": {1: 3e5, 2: 1.5e5, 3: 8e4}}
# CPU seconds before numba's first loop runs in a process: its import (0.2 s) and the
# set-up of its compiler target when the first cached loop loads (0.4 s), measured here
NUMBA_LOAD_SECONDS = 0.65
# ... and only this few particles: the estimate from the initial state misses what a blast
# or a collapse does to the steps later, which a small system cannot make expensive
NUMPY_MAX_PARTICLES = 1000


def estimated_updates(scene, config: Config, ic=None) -> float:
    """A run's particle updates before it starts, from each particle's initial step
    ``cfl h / v_sig`` (``v_sig ~ 2 c + |v|``, the density from the masses and smoothing
    lengths): global steps update every particle at the smallest step, individual steps
    each particle at its own. Shocks shorten the steps later: a lower estimate. ``ic``:
    the scene's initial conditions, when the caller has them already."""
    from .physics.kernels import get_kernel

    ic = scene.initial_conditions() if ic is None else ic
    dim = ic.x.shape[1]
    eta = config.eta or get_kernel(config.kernel, dim).eta
    rho = ic.rho if ic.rho is not None else ic.m * (eta / ic.h) ** dim
    c = np.sqrt(ic.gamma * ic.A * rho ** (ic.gamma - 1.0))
    dt = config.cfl * ic.h / np.maximum(2.0 * c + np.sqrt(np.einsum("nd,nd->n", ic.v, ic.v)), 1e-300)
    t_end = end_time(scene)
    updates = t_end * np.sum(1.0 / dt) if config.timesteps == "individual" else t_end / dt.min() * dt.size
    return float(updates)


def resolve_backend(scene, config: Config, ic=None) -> Config:
    """``config`` with ``backend="auto"`` made concrete for ``scene``: the NumPy pair sums
    for a small system (:data:`NUMPY_MAX_PARTICLES`) whose run is too short for the
    compiled ones to pay for loading numba (:data:`NUMBA_LOAD_SECONDS`, against the time
    they save per update at the measured throughputs), else numba where it can be imported. The choice depends on the scene
    and the configuration only, so a run and its resumption choose alike."""
    if config.backend != "auto":
        return config
    dim = scene.dim
    saved = 1.0 / UPDATES_PER_SECOND["numpy"][dim] - 1.0 / UPDATES_PER_SECOND["numba"][dim]
    ic = scene.initial_conditions() if ic is None else ic
    small = ic.x.shape[0] <= NUMPY_MAX_PARTICLES
    if small and estimated_updates(scene, config, ic) * saved < NUMBA_LOAD_SECONDS:
        return replace(config, backend="numpy")  # and numba is not even imported
    from . import fast

    return replace(config, backend=fast.resolve("auto"))


def make_simulation(scene, config: Config) -> Simulation:
    ic = scene.initial_conditions()
    return Simulation(ic.domain, ic.x, ic.v, ic.m, ic.h, ic.gamma, resolve_backend(scene, config, ic), A=ic.A)


def run_scene(scene, config: Config, *, t_end=None, out_dir=None, snapshots=1, progress=None, resume=False,
              notify=None, monitor=None):
    """Run ``scene`` to ``t_end`` (its own end time by default).

    With ``out_dir``, writes ``snapshot_0000.hdf5`` (t = 0) and ``snapshots`` more at
    equal intervals (the last at ``t_end``), and ``conserved.csv`` with each snapshot;
    the files are kept when the run stops early (the last good state). With
    ``resume=True`` a run whose folder already holds snapshots continues from the last
    one (same scene and configuration required) instead of starting again, bit for bit
    as the uninterrupted run would (the snapshots carry the integrator's full state). An
    unreadable last snapshot (a run killed while the disk was full, say) is set aside and
    the run resumes from the last readable one; ``notify(message)`` is told (stderr by
    default). ``monitor(simulation)`` is called at t = 0 and after every step (with the
    neighbour list of that state); it observes, and changes no step.
    """
    import json

    from . import snapshots as snap

    if notify is None:
        notify = lambda msg: print(msg, file=sys.stderr)
    config = resolve_backend(scene, config)

    t_end = end_time(scene) if t_end is None else float(t_end)
    if not t_end > 0:
        raise ValueError(f"t_end must be positive, got {t_end}")
    times = [t_end * (k + 1) / snapshots for k in range(snapshots - 1)] + [t_end] if snapshots else []
    writer = None
    sim = None
    if out_dir is not None:
        out_dir = Path(out_dir)
        done = sorted(out_dir.glob("snapshot_[0-9][0-9][0-9][0-9].hdf5"))
        if resume and done:
            last, done = _last_readable(done, scene.dim, notify)
            want = json.loads(json.dumps(snap.run_params(scene, config), default=str))
            if last["params"] != want:
                raise ValueError(f"{out_dir} holds snapshots of a different run (scene or configuration "
                                 "differ): use another --out or drop --resume")
            ic = scene.initial_conditions()
            kw = {"A": last["A"]} if config.formulation == "entropy" else {"u": last["u"]}
            sim = Simulation(ic.domain, last["x"], last["v"], last["m"], last["h"], ic.gamma, config,
                             ids=last["ids"], t=last["time"], **kw)
            sim.state.alpha = last["alpha"]
            if last["restart"] is not None:
                sim.restore(last["restart"])
            else:
                notify(f"{done[-1].name} holds no restart state (written by an older version): the resumed "
                       "run continues from its particles and may differ from an uninterrupted one at round-off")
            prefix = last["record"]
            if prefix is None and (out_dir / "conserved.csv").exists():
                try:
                    prefix = snap.read_conserved(out_dir / "conserved.csv")
                except (OSError, ValueError, IndexError, csv.Error) as exc:
                    notify(f"conserved.csv cannot be read ({exc}): the record restarts at t = {last['time']:.6g}")
                    prefix = None
                if prefix is not None:
                    keep = [k for k, t in enumerate(prefix.get("t", [])) if t <= last["time"] * (1 + 1e-14)]
                    prefix = {k: [v[i] for i in keep] for k, v in prefix.items()}
            writer = snap.SnapshotWriter(out_dir, scene, config, sim, count=len(done), prefix=prefix,
                                         run_id=last["run_id"])
            if not sim.state.t < t_end * (1 - 1e-12):
                raise ValueError(f"{out_dir}: the run already reached t = {sim.state.t:.6g}; nothing to resume")
        else:
            sim = make_simulation(scene, config)
            writer = snap.SnapshotWriter(out_dir, scene, config, sim)
            writer(sim.state)
    if sim is None:
        sim = make_simulation(scene, config)
    if monitor is not None:  # watches the run without changing its steps
        monitor(sim)

        def progress(t, _show=progress):
            monitor(sim)
            if _show is not None:
                _show(t)
    try:
        result = sim.run(t_end, output_times=times, on_output=writer, progress=progress)
    except SimulationError as err:
        if writer is not None:
            snap.write_conserved(out_dir / "conserved.csv", writer.merged(err.result.record))
        raise
    if writer is not None:
        result.record = {k: np.asarray(v) for k, v in writer.merged(result.record).items()}
        snap.write_conserved(out_dir / "conserved.csv", result.record)
    return result


def _last_readable(done, dim, notify):
    """The last snapshot that can be read, and the list up to it (unreadable later ones are
    renamed out of the series, so it stays one run's and they are not overwritten unseen)."""
    from . import snapshots as snap

    for k in range(len(done) - 1, -1, -1):
        try:
            return snap.load_state(done[k], dim), done[: k + 1]
        except (OSError, KeyError, ValueError, IndexError) as exc:
            notify(f"{done[k].name} cannot be read ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__}): "
                   f"renamed {done[k].name}.unreadable; resuming from the snapshot before it")
            done[k].rename(done[k].with_name(done[k].name + ".unreadable"))
    raise ValueError(f"{done[0].parent}: no snapshot can be read: start the run again with --overwrite")


def compile_loops(threads=(1,)) -> float:
    """Compile (or load from numba's on-disk cache) every compiled loop a run can use, at
    each of ``threads`` (the threaded drivers are loops of their own), once per process;
    the seconds it took.

    Processes started together (the suite's workers, pytest's) would otherwise compile the
    same loops at once into the same cache, which numba does not guard against (numba
    issues 4807 and 10128: a cache written by two processes at once can be read back
    inconsistent). So each group of loops (:data:`reference.fast.WARM_GROUPS`, which share
    no loop) compiles under a lock file of its own: a process takes the groups no other
    process holds, then waits for the others' and loads what they wrote. Two processes
    compile a cold cache in about half the time one takes (numba compiles on one core).
    The shared "kernel" group comes first, and the small runs last, one process at a
    time, to compile what the groups' calls miss: individual steps with Cullen & Dehnen's
    switch in 2-D (masked lists, the limiter's minima, the prediction, gradients), a
    walled tube with Balsara's switch and conduction in 1-D, a periodic box in 3-D."""
    import time

    from . import fast, scenes

    todo = [t for t in threads if t not in _COMPILED]
    if not todo or not fast.available():
        return 0.0
    t0 = time.perf_counter()

    def warm(group):  # a group at every thread count (its loops' signatures differ with it)
        for T in todo:
            fast.warm_up((group,), T)

    with _compile_lock("kernel"):
        warm("kernel")
    waiting = []
    for g in (g for g in fast.WARM_GROUPS if g != "kernel"):  # those nobody compiles now, then the others' (loaded)
        with _compile_lock(g, wait=False) as held:
            if held:
                warm(g)
            else:
                waiting.append(g)
    for g in waiting:
        with _compile_lock(g):
            warm(g)
    runs = [(scenes.get_scene("sedov", n=8, dim=2), dict(viscosity="cullen_dehnen", timesteps="individual")),
            (scenes.get_scene("sod", n=40, layout="walls"), dict(viscosity="balsara", conduction=1.0)),
            (scenes.get_scene("uniform", n=5, dim=3), dict(viscosity="none", formulation="energy"))]
    with _compile_lock("runs"):
        saved = fast.THREADED_MIN_PARTICLES
        fast.THREADED_MIN_PARTICLES = 0  # so that these small systems take the threaded loops
        try:
            for T in todo:
                for scene, opts in runs:
                    sim = make_simulation(scene, make_config(scene, backend="numba", threads=T, **opts))
                    sim.run(sim.state.t + 3.0 * sim.timestep())
                _COMPILED.add(T)
        finally:
            fast.THREADED_MIN_PARTICLES = saved
            fast.set_threads(1)
    return time.perf_counter() - t0


def _compile_lock(name: str = "runs", wait: bool = True):
    """An exclusive lock on a file in the temporary folder named for this user, this
    installation's :mod:`.fast` and ``name`` (where fcntl exists and the file can be
    opened; otherwise no lock: the loops then compile as they did before). The context
    gives True when the lock is held (or there is none to take), False when ``wait`` is
    False and another process holds it."""
    import contextlib
    import hashlib
    import tempfile

    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return contextlib.nullcontext(True)
    from . import fast

    key = hashlib.sha1(Path(fast.__file__).resolve().as_posix().encode()).hexdigest()[:12]
    user = os.getuid() if hasattr(os, "getuid") else 0
    path = Path(tempfile.gettempdir()) / f"sphverify-compile-{user}-{key}-{name}.lock"

    @contextlib.contextmanager
    def held():
        try:
            fh = open(path, "a")
        except OSError:  # a read-only temporary folder: compile unguarded
            yield True
            return
        with fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
            except BlockingIOError:
                yield False
                return
            try:
                yield True
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)
    return held()
