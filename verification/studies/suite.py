"""``sphverify suite``: every standard problem on a ladder of resolutions, against the
exact solutions; fitted convergence orders, conservation, run time against error.

A study is a list of :class:`~verification.problems.base.RunSpec` (problem, scene
parameters, solver configuration), each problem's own (:mod:`verification.problems`).
Each run is executed by :func:`execute` (a plain top-level function, so local processes
and Dask workers can run it), cached under ``OUT/cache/<key>.json`` keyed by a hash of
its specification, and written atomically, so an interrupted suite resumes without
redoing finished runs. :mod:`verification.studies.report` turns the results into
``index.md``, ``results.json`` and plots. Nothing here names a problem: what a run
measures during and after it, its cost and its runs come from its problem.
"""
from __future__ import annotations

import contextlib
import functools
import json
import os
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from verification import problems
from verification.output.jsonio import atomic_write_text, dumps, ensure_folder
from verification.problems.base import RunSpec, spec
from verification.checks.measures import LimiterWatch
from verification.problems.shared import ADAPTER_LABELS
from verification.readers import snapshot_of_state
from verification.studies.check import recorded_setup

__all__ = ["RunSpec", "spec", "study", "adapter_study", "code_study", "runs_for_code", "code_cannot", "run_codes",
           "run_beside",
           "execute", "run_suite", "ExternalCode"]


@dataclass(frozen=True)
class ExternalCode:
    """An external code the suite runs: its description, the folder its work directories
    go in, and the tag that keys its runs in the cache (description text and executables)."""

    description: object
    work_root: str
    tag: str
    run_key: str = ""

    def at(self, run) -> "ExternalCode":
        return ExternalCode(self.description.for_variant(run.variant), self.work_root, self.tag, run.key(self.tag))


def study(tier="quick", problem_names=None) -> list[RunSpec]:
    """The runs of a tier (every problem's, in the report's order); a problem marked
    ``full_only`` runs in the full tier or when asked for by name."""
    want = set(problem_names or problems.names())
    return [s for p in problems.REGISTRY.values() if p.name in want and (tier == "full" or problem_names or
                                                                      not p.full_only)
            for s in p.runs(tier)]


def adapter_study(tier="quick", problem_names=None) -> list[RunSpec]:
    """The runs an adapter can do: the default configuration of every problem whose
    domain is periodic or open (not PySPH's walled tube)."""
    return [s for s in study(tier, problem_names) if s.label in ADAPTER_LABELS
            and dict(s.params).get("layout", "periodic") != "walls"]


def _run_reference(problem, scene, cfg):
    from reference import runner

    # the problem's own measures, and with individual steps the limiter watched
    monitors = [m for m in (problem.monitor(scene), LimiterWatch() if cfg.timesteps == "individual" else None) if m]

    def observe(sim):
        for m in monitors:
            m.observe(sim.state, sim)

    if cfg.backend == "numba":  # the workers start together: one compiles, the others load (compile_loops)
        runner.compile_loops((cfg.threads or 1,))
    res = runner.run_scene(scene, cfg, monitor=observe if monitors else None)
    extra = {"neighbour_builds": res.neighbour_builds, "h_iterations": res.h_iterations}
    for m in monitors:
        extra.update(m.result())
    lattice = None if problem.has_profile else problem.lattice_errors(scene, res.state, simulation=res.simulation)
    if problem.has_profile:
        extra["final"] = snapshot_of_state(res.state, res.simulation.domain, gamma=res.simulation.gamma,
                                           setup=recorded_setup(scene))
    return res.state, res.record, res.steps, res.wall_s, extra, lattice, float(res.simulation.kernel.eta)


def _run_adapter(problem, scene, cfg, adapter):
    from reference.physics.kernels import get_kernel
    from reference.scenes import end_time

    from verification.adapters.driver import domain_box, run_adapter
    from verification.adapters.protocol import load_adapter

    code = load_adapter(adapter)
    ic = scene.initial_conditions()
    # the driver keeps the scene's order, so the particles' ids are 1..N
    mon = problem.monitor(scene, ids=np.arange(1, ic.x.shape[0] + 1))
    res = run_adapter(code, ic, end_time(scene), viscous=cfg.viscosity is not None, cfl=cfg.cfl,
                      monitor=None if mon is None else (lambda st: mon.observe(st)))
    lattice = None if problem.has_profile else problem.lattice_errors(scene, res.state, code=code,
                                                                      box=domain_box(ic.domain))
    # the support radius per spacing: the code's eta is in its own h convention
    eta = (code.eta * float(code.h_to_support) if getattr(code, "eta", None)
           else get_kernel(getattr(code, "kernel", None) or "cubic", scene.dim).eta)
    extra = {"adapter": adapter, "code": code.name, **({} if mon is None else mon.result())}
    if problem.has_profile:
        extra["final"] = snapshot_of_state(res.state, ic.domain, gamma=scene.gamma, code=code.name)
    return res.state, res.record, res.steps, res.wall_s, extra, lattice, float(eta)


def code_study(tier="quick", problem_names=None) -> list[RunSpec]:
    """The runs an external code can do: an adapter's (the default configuration and the
    rows its Galilean check compares), less the problems measured without a profile (a
    lattice's E0 needs the code's accelerations)."""
    return [s for s in adapter_study(tier, problem_names) if problems.get(s.problem).has_profile]


def runs_for_code(description, tier="quick", problem_names=None, cannot=None) -> list[RunSpec]:
    """The runs a described code can do: :func:`code_study`, less the problems it cannot
    run (``cannot``, :func:`code_cannot`'s answer where the caller has it: a time-step
    ladder when its templates do not take the CFL factor, a domain its builds lack), with
    its variants' runs. A code with its own set-up runs the default row of each problem
    its description lists, at the resolutions it lists."""
    if description.setup == "own":
        out = []
        for name, ladder in description.resolutions.items():
            if problem_names and name not in problem_names:
                continue
            base = next(s for s in problems.get(name).runs(tier) if s.label == "default")
            params = dict(base.params)
            out += [RunSpec(name, base.scene, tuple(sorted({**params, "n": n}.items())), base.config, base.label,
                            float(n)) for n in ladder]
        return out
    cannot = code_cannot(description, tier, problem_names) if cannot is None else cannot
    out = [s for s in code_study(tier, problem_names) if s.problem not in cannot]
    # the code file's variants: its default runs of the problems each names, with its placeholders
    for name, var in description.variants.items():
        out += [replace(s, label=name, variant=name) for s in out
                if s.label == "default" and (var["problems"] == ["all"] or s.problem in var["problems"])
                and not s.variant]
    return out


def run_codes(codes, out, *, tier="quick", problem_names=None, jobs=1, executor="local", scheduler=None, progress=True,
              log=None):
    """Run every described external code's runs (:func:`runs_for_code`) beside the
    reference's, each code in its own work folder under ``OUT/work/``: returns ``(runs,
    {code: {problem: why it cannot run it}})``. A missing executable and each failed run
    are said in one line on ``log``; the other runs go on."""
    from verification.codes.external import code_tag

    runs_all, unsupported = [], {}
    say = (lambda text: print(text, file=log)) if log is not None else (lambda text: None)
    for c in codes:
        unsupported[c.name] = code_cannot(c, tier, problem_names)
        specs = runs_for_code(c, tier, problem_names, unsupported[c.name])
        missing = c.missing(sorted({problems.get(r.problem).dim for r in specs}))
        if missing:
            what = "; ".join(f"{d}-D: {exe or 'none given'}" for d, exe in missing)
            say(f"sphverify suite: {c.name}: no executable for {what} ({c.path}); those runs fail")
        ext = ExternalCode(c, str(Path(out).resolve() / "work" / c.name.replace(" ", "_")), code_tag(c))
        runs = run_suite(specs, out, jobs=jobs, executor=executor, scheduler=scheduler, progress=progress, code=ext,
                         tier=tier)
        for r in runs:
            if "failed" in r:
                say(f"sphverify suite: {r['problem']}/{r['label']} n={r['resolution']:g} failed: {r['failed']}")
        runs_all += runs
    return runs_all, unsupported


def run_beside(adapter, out, *, tier="quick", problem_names=None, jobs=1, executor="local", scheduler=None,
               progress=True, timeout=None, log=None) -> list:
    """An adapter's runs (:func:`adapter_study`) beside the reference's: its rows are
    labelled ``LABEL@NAME`` (NAME the adapter's code), as a code file's are, so that one
    report judges them side by side. Each failed run is said in one line on ``log``."""
    runs = run_suite(adapter_study(tier, problem_names), out, jobs=jobs, executor=executor, scheduler=scheduler,
                     progress=progress, adapter=adapter, timeout=timeout)
    for r in runs:
        name = r.get("code") or adapter.partition(":")[2] or adapter
        r["label"] = f"{r['label']}@{name}"
        r.setdefault("code", name)
        if "failed" in r and log is not None:
            print(f"sphverify suite: {r['problem']}/{r['label']} n={r['resolution']:g} failed: {r['failed']}", file=log)
    return runs


def code_cannot(description, tier="quick", problem_names=None) -> dict:
    """``{problem: why}`` of the problems a described code cannot run: a domain its builds
    do not have (``boundaries`` in its code file; GADGET-4 fixes PERIODIC at build time), or
    a time-step ladder where its templates do not take ``$cfl``."""
    from reference import scenes

    from verification.codes.external import takes_cfl

    if description.setup == "own":
        return {}
    out, seen = {}, set()
    for s in code_study(tier, problem_names):
        if s.problem in seen:
            continue
        seen.add(s.problem)
        if problems.get(s.problem).ladder_is_cfl and not takes_cfl(description):
            out[s.problem] = "a time-step ladder: the code file's templates do not take $cfl"
            continue
        if set(description.boundaries) >= {"periodic", "open", "walls"}:
            continue  # every domain runs: no set-up to build to find out
        kinds = set(scenes.get_scene(s.scene, **dict(s.params)).initial_conditions().domain.boundary)
        missing = sorted(kinds - set(description.boundaries))
        if missing:
            out[s.problem] = (f"its domain is {'/'.join(missing)}, which the code's builds cannot run "
                              f"(boundaries = {list(description.boundaries)} in its code file)")
    return out


def _snapshot_state(snap, gamma):
    """A snapshot as the particle state the measures read (the driver's state)."""
    from verification.adapters.driver import DriverState

    snap.with_gamma(gamma)
    state = DriverState(float(snap.time), snap.x, snap.v, snap.m, snap.P / snap.rho**gamma,
                        np.zeros(snap.n) if snap.h is None else snap.h, snap.rho, gamma)
    state.ids = snap.ids
    return state


def force_scale(state) -> float:
    """The momentum scale of the forces, ``sum m(|v| + c)``, that drifts are measured
    against: round-off in the pressure forces gives impulses ~ eps m c whatever the flow
    speed (a 1e-6 sound wave has sum m|v| ~ 1e-6 sum m c, against which a code's
    round-off looked like a drift)."""
    return max(float(np.sum(state.m * (np.abs(state.v).sum(1) + state.c))), 1e-300)


def momentum_drift(rec, state) -> float:
    """The largest drift of a momentum component over a run, over :func:`force_scale` at the end."""
    return float(max(np.abs(rec[k] - rec[k][0]).max() for k in ("px", "py", "pz")) / force_scale(state))


def _code_totals(snaps, gamma, domain):
    from reference.simulation import conserved

    states = [_snapshot_state(sn, gamma) for sn in snaps]
    totals = [conserved(st, domain) for st in states]
    rec = {key: np.array([t[key] for t in totals]) for key in totals[0]}
    rec["t"] = np.array([st.t for st in states])
    return states, rec


DT_LADDER = (0.5, 0.25)  # the CFL factors (of the run's) of a momentum drift's time-step ladder


def _momentum_ladder(problem, scene, cfg, code, tier, drift, bound, domain) -> dict:
    """A code's momentum drift at CFL factors 1, 1/2 and 1/4 of the run's (each a run of
    its own, in a folder beside the run's): made only where the drift exceeds round-off
    under individual time steps, so that its convergence in dt can be judged."""
    from verification.codes.external import run_code

    cfls, drifts = [cfg.cfl], [drift]
    for f in DT_LADDER:
        work = Path(code.work_root) / f"{code.run_key}-cfl{f:g}"
        snaps, _, _, meta = run_code(code.description, scene, work, outputs=problem.external_outputs,
                                     cfl=cfg.cfl * f, tier=tier, ic=scene.initial_conditions(), problem=problem.name,
                                     resolution=scene.n)
        states, rec = _code_totals(snaps, meta["gamma"], domain)
        cfls.append(cfg.cfl * f)
        drifts.append(momentum_drift(rec, states[-1]))
    return {"cfl": cfls, "drift": drifts, "bound": bound}


def _run_external(problem, scene, cfg, code, tier):
    from reference.physics.kernels import get_kernel

    from verification.checks.precision import round_off_bound, run_precision, steps_estimate
    from verification.codes.external import run_code, takes_cfl

    own = code.description.setup == "own"
    ic = None if own else scene.initial_conditions()
    snaps, wall, cpu, meta = run_code(code.description, scene, Path(code.work_root) / code.run_key,
                                      outputs=problem.external_outputs, cfl=cfg.cfl, tier=tier, ic=ic,
                                      problem=problem.name, resolution=scene.n)
    gamma = meta["gamma"]
    if own:  # judged as `check` judges a file: the problem's parameters read from it
        from types import SimpleNamespace

        from verification.codes.external import ExternalRunError
        from verification.studies.check import check_snapshot

        try:
            judged = check_snapshot(snaps[-1], problem)
        except ValueError as exc:
            raise ExternalRunError(f"{code.description.name}: {exc}") from None
        x = snaps[0].x
        domain = SimpleNamespace(lower=x.min(axis=0), upper=x.max(axis=0))
    else:
        judged, domain = None, ic.domain
    states, rec = _code_totals(snaps, gamma, domain)
    mon = problem.monitor(scene)
    for st in states if mon is not None else ():
        mon.observe(st)
    declared = code.description.for_problem(problem.name).precision
    stated = {k: v for k, v in code.description.causes.items() if k.partition("/")[0] == problem.name}
    extra = {"code": code.description.name, "code_file": code.description.path, "cpu_s": cpu,
             "file_precision": max(sn.precision for sn in snaps),
             "steps_estimate": steps_estimate(states, states[-1].t),
             "workdir": str(Path(code.work_root) / code.run_key), "snapshots": len(snaps),
             **({"stated_causes": stated} if stated else {}),
             **({} if mon is None else mon.result())}
    if declared is not None:
        extra["precision"] = {"value": declared, "source": "declared in the code file"}
    else:
        extra["precision"] = {"value": run_precision(extra)[0], "source": "inferred from the snapshots' dtypes"}
    if problem.momentum and not own and takes_cfl(code.description):
        drift = momentum_drift(rec, states[-1])
        bound = round_off_bound(extra["precision"]["value"], extra["steps_estimate"])
        if drift > bound:
            extra["momentum_dt"] = _momentum_ladder(problem, scene, cfg, code, tier, drift, bound, domain)
    extra["final"] = snaps[-1]
    if judged is not None:
        extra["judged"] = judged
    return states[-1], rec, None, wall, extra, None, float(get_kernel("cubic", scene.dim).eta)


# seconds an adapter's run may take before it fails (``suite --timeout`` sets another)
ADAPTER_TIMEOUT = {"quick": 600.0, "full": 3600.0}


class RunTimeout(Exception):
    """A run that outlived its deadline."""


@contextlib.contextmanager
def deadline(seconds):
    """Raise :class:`RunTimeout` in the block after ``seconds`` (``SIGALRM``). A signal
    reaches Python code only in a process's main thread, as in the serial suite and its
    local worker processes; a Dask worker runs its tasks in threads and gets no deadline,
    and code stuck inside one compiled call is interrupted only when it returns."""
    import signal
    import threading

    if not seconds or threading.current_thread() is not threading.main_thread() or not hasattr(signal, "setitimer"):
        yield
        return

    def expire(signum, frame):
        raise RunTimeout(f"timed out after {seconds:g} s (suite --timeout sets the limit)")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, float(seconds))
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def run_config(scene, run: RunSpec):
    """The solver configuration the suite runs ``run`` of ``scene`` with. One thread per
    run: the suite runs its runs side by side (``--jobs``), so threads within a run would
    only compete for the same cores; and one backend for all runs (``auto``'s NumPy choice
    for short runs pays off only in a process of its own, and a ladder's timings would mix
    backends)."""
    from reference import runner

    cfg = runner.make_config(scene, **{"threads": 1, **dict(run.config)})
    if cfg.backend == "auto":
        from reference import fast

        cfg = replace(cfg, backend=fast.resolve("auto"))
    return cfg


def execute(run: RunSpec, adapter: str | None = None, code=None, tier: str = "quick", timeout=None) -> dict:
    """Run one spec with the reference solver, with the adapter ``module:object`` under
    the harness's driver (or its own ``step``), or with an external ``code``
    (:class:`ExternalCode`) from files, and measure it (the reference and adapters write
    no files; an external code runs in its work directory). An adapter's run that takes
    longer than ``timeout`` seconds (default :data:`ADAPTER_TIMEOUT` of the tier) fails;
    an external code's timeout is its description's."""
    from reference import runner, scenes
    from reference.simulation import SimulationError

    from verification.adapters.driver import AdapterRunError
    from verification.adapters.protocol import AdapterError
    from verification.codes.external import ExternalRunError

    problem = problems.get(run.problem)
    params = dict(run.params)
    fixed_gamma = None if code is None else code.description.for_problem(run.problem).gamma
    if fixed_gamma is not None:  # the build (or the code's set-up) fixes it: the problem is run at the code's
        params["gamma"] = fixed_gamma
    if code is not None:  # a set-up the code's arithmetic can resolve
        params = problem.for_code(params, code.description.for_problem(run.problem).precision)
    scene = scenes.get_scene(run.scene, **params)
    cfg = run_config(scene, run)
    tag = code.tag if code is not None else adapter
    out = {"spec": asdict(run), "key": run.key(tag), "problem": run.problem,
           "label": run.label if code is None else f"{run.label}@{code.description.name}",
           "resolution": run.resolution}
    if adapter:
        out["adapter"] = adapter
    changed = {k: v for k, v in params.items() if dict(run.params).get(k, v) != v}
    if changed:  # what the code was run at instead of the spec's (its gamma, a resolvable amplitude)
        out["run_params"] = changed
    t0 = time.perf_counter()
    try:
        if code is not None:
            s, rec, steps, wall_s, extra, lattice, eta = _run_external(problem, scene, cfg, code.at(run), tier)
        elif adapter:
            with deadline(ADAPTER_TIMEOUT.get(tier, ADAPTER_TIMEOUT["quick"]) if timeout is None else timeout):
                s, rec, steps, wall_s, extra, lattice, eta = _run_adapter(problem, scene, cfg, adapter)
        else:
            s, rec, steps, wall_s, extra, lattice, eta = _run_reference(problem, scene, cfg)
    except (SimulationError, AdapterRunError, AdapterError, ExternalRunError, RunTimeout, ValueError) as exc:
        out.update(failed=str(exc), wall_s=time.perf_counter() - t0)
        return out
    judged, final = extra.pop("judged", None), extra.pop("final", None)
    out.update(n=s.n, steps=steps, wall_s=wall_s, t_end=s.t, **extra)
    out["support_radius"] = eta / float(params.get("n", 1))  # the lattice's kernel support radius
    scale_p = force_scale(s)
    out["conservation"] = {
        "mass": float(abs(rec["mass"][-1] - rec["mass"][0]) / rec["mass"][0]),
        "momentum": momentum_drift(rec, s),
        "angular_momentum": float(max(np.abs(rec[k] - rec[k][0]).max() for k in ("Lx", "Ly", "Lz")) / scale_p),
        "energy": float(np.abs(rec["E_tot"] - rec["E_tot"][0]).max() / abs(rec["E_tot"][0])),
    }
    stride = max(1, len(rec["t"]) // 200)
    out["energy_history"] = {"t": rec["t"][::stride].tolist(),
                             "dE": ((rec["E_tot"][::stride] - rec["E_tot"][0]) / abs(rec["E_tot"][0])).tolist()}
    if lattice is not None:  # a problem measured without an exact profile
        out.update(lattice)
        return out
    if judged is None:  # every run is judged as `check` judges its last snapshot, with the scene's set-up
        from verification.studies.check import judge_snapshot

        try:
            judged = judge_snapshot(problem, scene, final, gamma=out.get("run_params", {}).get("gamma"))
        except ValueError as exc:
            out.update(failed=f"not judged: {exc}")
            return out
    else:  # a code's own set-up, judged from what its file shows: its momentum is not judged (it may have walls)
        out["conservation"]["momentum"] = None
        out["conservation"]["angular_momentum"] = None
    return _judged_run(out, problem, judged, final, problem.run_measures(scene, out))


def _plotted(s, region, most=3000):
    """The particles a run's profile plot shows: at most ``most`` of the region, evenly
    spaced in it, in order of the profile coordinate ``s``."""
    idx = np.flatnonzero(region)
    if idx.size > most:
        idx = idx[np.linspace(0, idx.size - 1, most).astype(int)]
    return idx[np.argsort(s[idx])]


def _judged_run(out, problem, judged, snap, run_measures) -> dict:
    """A run measured from ``check``'s comparison ``judged`` of its last snapshot ``snap``:
    its errors (particle and binned L1s), the problem's measures of the snapshot and
    ``run_measures`` (those taken while it ran), and the profiles the report plots."""
    summ, region, curve = judged.summary, judged.region, judged.curve
    errs = {k: v for k, v in summ.items() if _number(v) and k.startswith(("l1_", "l2_", "linf_", "binned_l1_"))}
    errs["n_compared"] = int(summ["n"])
    errs.update(problem.measures_from_check(summ))
    errs.update(run_measures)
    out["errors"] = errs
    out["parameters"] = summ.get("parameters", {})
    idx = _plotted(judged.s, region)
    out["profile"] = {"s": judged.s[idx].tolist(), **{k: np.asarray(judged.values[k])[idx].tolist()
                                                     for k in ("rho", "u", "p")},
                      "coordinate": summ.get("coordinate", "x"), "velocity": summ.get("velocity", "v_x")}
    out["exact_profile"] = {k: np.asarray(curve[k], float).tolist() for k in ("s", "rho", "u", "p")}
    return out


# sources that present results and compute none: editing them keeps the cache
# (the properties, the variational and symbolic checks, the consistency study and the broken
# variants compute nothing of a suite's runs either: the consistency study is computed anew
# with each report)
PRESENTATION_ONLY = frozenset({"verification/studies/report.py", "verification/problems/figures.py",
                               "verification/output/plotting.py", "verification/output/junit.py",
                               "verification/output/progress.py", "verification/cli.py",
                               "verification/checks/properties.py",
                               "verification/checks/variational.py", "verification/checks/symbolic.py",
                               "verification/checks/consistency.py", "verification/adapters/broken.py",
                               "verification/broken.py", "verification/adapter_tests.py",
                               "verification/pytest_plugin.py"} |
                              {f"verification/commands/{name}.py" for name in
                               ("__init__", "args", "check", "conserve", "converge", "exact", "ic", "properties", "run",
                                "stress", "suite")})


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """The version of the code that computes a run: the cache format's number and a hash of
    the source files of ``analytic``, ``reference`` and ``verification`` (less those in
    :data:`PRESENTATION_ONLY`). A cache entry
    written by any other version of the code is recomputed, never mixed into a report."""
    import hashlib

    import analytic
    import reference
    import verification

    digest = hashlib.sha256()
    for package in (analytic, reference, verification):
        root = Path(package.__file__).parent
        for f in sorted(root.rglob("*.py")):
            if f.relative_to(root.parent).as_posix() in PRESENTATION_ONLY:
                continue
            digest.update(f.relative_to(root.parent).as_posix().encode())
            digest.update(f.read_bytes())
    return f"{problems.base.VERSION}-{digest.hexdigest()[:16]}"


def _number(v, allow_none=False) -> bool:
    return (v is None and allow_none) or (isinstance(v, (int, float)) and not isinstance(v, bool))


def _lists_of_numbers(table, keys) -> bool:
    """Whether ``table`` is a dict whose ``keys`` each hold a list of numbers (or nulls)."""
    return isinstance(table, dict) and all(
        isinstance(table.get(k), list) and all(_number(v, True) for v in table[k]) for k in keys)


def _entry_problem(hit: dict, spec: RunSpec, key: str) -> str | None:
    """Why a parsed cache entry cannot be trusted for ``spec`` (None when it can): every
    field the report reads must have the type and value the current code writes."""
    want_spec = json.loads(dumps(asdict(spec), indent=None))
    if not isinstance(hit, dict):
        return "not a JSON object"
    if hit.get("code_version") != code_version():
        return f"written by another code version ({hit.get('code_version') or 'unversioned'})"
    for field, ok in (("spec", hit.get("spec") == want_spec), ("key", hit.get("key") == key),
                      ("problem", hit.get("problem") == spec.problem), ("label", isinstance(hit.get("label"), str)),
                      ("resolution", _number(hit.get("resolution")) and hit.get("resolution") == spec.resolution)):
        if not ok:
            return f"its {field} is missing or not this run's"
    if "failed" in hit:
        return None if isinstance(hit["failed"], str) else "its failure reason is not text"
    checks = {
        "n": isinstance(hit.get("n"), int) and not isinstance(hit.get("n"), bool) and hit.get("n") > 0,
        "wall_s": _number(hit.get("wall_s")), "t_end": _number(hit.get("t_end")),
        "steps": _number(hit.get("steps"), allow_none=True),
        "errors": isinstance(hit.get("errors"), dict) and all(isinstance(k, str) and _number(v, allow_none=True)
                                                              for k, v in hit["errors"].items()),
        "conservation": isinstance(hit.get("conservation"), dict) and all(
            _number(hit["conservation"].get(k), allow_none=True) and k in hit["conservation"]
            for k in ("mass", "momentum", "angular_momentum", "energy")),
        "energy_history": _lists_of_numbers(hit.get("energy_history"), ("t", "dE")),
    }
    for name in ("profile", "exact_profile"):
        if name in hit:
            checks[name] = _lists_of_numbers(hit[name], ("s", "rho", "u", "p"))
    bad = [k for k, ok in checks.items() if not ok]
    return f"its {', '.join(bad)} {'is' if len(bad) == 1 else 'are'} missing or of the wrong type" if bad else None


def _cached(cache_dir: Path, spec: RunSpec, adapter=None, notify=None):
    """A finished run from the cache, or None. An entry that cannot be trusted (unreadable,
    damaged, of the wrong types, another run's, or written by another code version) is
    removed, ``notify(reason)`` is told, and the run is redone."""
    key = spec.key(adapter)
    f = cache_dir / f"{key}.json"
    if not f.exists():
        return None
    try:
        hit = json.loads(f.read_text())
        why = _entry_problem(hit, spec, key)
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        why = f"unreadable ({type(exc).__name__})"
    if why is None:
        return hit
    if notify is not None:
        notify(why)
    try:
        f.unlink()
    except OSError:
        pass
    return None


def stop_pool(pool) -> None:
    """Stop a process pool now: its workers terminated, its queued work cancelled."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


def _die_with_parent():
    """Worker initialiser: exit when the suite's main process dies (Linux), and leave
    Ctrl-C to the parent, which stops the workers itself."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


class SuiteLockedError(ValueError):
    """Another suite is running on the same output folder."""


class _FolderLock:
    """An exclusive lock on ``OUT/cache/.lock``: two suites on one folder would both do
    every run, so the second is refused at once with a message."""

    def __init__(self, folder: Path):
        self.path = folder / ".lock"
        self.fh = None

    def __enter__(self):
        import fcntl

        self.fh = open(self.path, "a+")
        try:
            fcntl.flock(self.fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self.fh.close()
            raise SuiteLockedError(f"{self.path.parent.parent}: another sphverify suite is running on this folder; "
                                   "wait for it or use another --out") from None
        return self

    def __exit__(self, *exc):
        self.fh.close()


def run_suite(specs, out_dir, *, jobs=None, executor="local", scheduler=None, progress=True, log=None,
              adapter=None, code=None, tier="quick", timeout=None):
    """Execute ``specs`` (skipping cached ones) and return their results in order.
    Each run is cached as it finishes, so an interrupted suite loses nothing."""
    out_dir = Path(out_dir)
    cache_dir = ensure_folder(out_dir / "cache")
    with _FolderLock(cache_dir):
        return _run_locked(specs, cache_dir, jobs, executor, scheduler, progress, adapter, code, tier, timeout)


def _run_locked(specs, cache_dir, jobs, executor, scheduler, progress, adapter, code, tier, timeout):
    results: dict[str, dict] = {}
    tag = code.tag if code is not None else adapter  # what keys the runs in the cache
    how = (adapter, code, tier, timeout)
    todo, redone = [], {}
    for spec in specs:
        hit = _cached(cache_dir, spec, tag, notify=lambda why, s=spec: redone.__setitem__(s.key(tag), why))
        if hit is not None:
            hit["from_cache"] = True  # not stored: marks runs this invocation reused
            results[spec.key(tag)] = hit
        else:
            todo.append(spec)
    if redone:
        reasons = sorted(set(redone.values()))
        print(f"sphverify suite: {len(redone)} cache entr{'y' if len(redone) == 1 else 'ies'} in {cache_dir} "
              f"not trusted and recomputed ({'; '.join(reasons[:3])}{'; ...' if len(reasons) > 3 else ''})",
              file=sys.stderr)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(specs), initial=len(specs) - len(todo), desc="suite", file=sys.stderr,
                   unit="run", dynamic_ncols=True)

    def finish(spec, res):
        res["code_version"] = code_version()
        res["key"] = res.get("key") or spec.key(tag)
        # not cached: an external code's failed run (a crash or a timeout may not recur) and a
        # run whose worker died
        if (code is None or "failed" not in res) and not res.get("worker_lost"):
            atomic_write_text(cache_dir / f"{spec.key(tag)}.json", dumps(res, indent=None))
        if spec.key(tag) in redone:
            res["recomputed"] = redone[spec.key(tag)]  # not stored: why this invocation redid it
        results[spec.key(tag)] = res
        if bar is not None:
            bar.set_postfix_str(spec.describe(), refresh=False)
            bar.update(1)

    # longest first: better packing of parallel work
    todo.sort(key=lambda s: -s.resolution ** _cost_exponent(s.problem))
    try:
        if not todo:
            pass
        elif executor == "dask":
            _run_dask(todo, finish, jobs, scheduler, how)
        elif (jobs or 1) > 1 and len(todo) > 1:
            _run_processes(todo, finish, jobs, how)
        else:
            for spec in todo:
                finish(spec, execute(spec, *how))
    finally:
        if bar is not None:
            bar.close()
    return [results[s.key(tag)] for s in specs]


def _cost_exponent(name):
    return problems.REGISTRY[name].cost_exponent if name in problems.REGISTRY else 1.0


WORKER_ATTEMPTS = 3  # a run whose worker process dies this often fails; the others go on


def _lost_worker(spec, attempts) -> dict:
    """The failed row of a run whose worker process died ``attempts`` times."""
    return {"spec": asdict(spec), "key": "", "problem": spec.problem, "label": spec.label,
            "resolution": spec.resolution, "wall_s": 0.0, "worker_lost": True,
            "failed": f"its worker process died {attempts} times while running it (killed, or out of memory)"}


def _run_processes(todo, finish, jobs, how):
    """Run ``todo`` on a pool of local processes. A worker that dies (killed, out of
    memory) breaks the pool and takes the runs in it down: those are redone one at a time,
    each in a process of its own, so the run that kills its worker is told apart from the
    ones it took down; it fails after :data:`WORKER_ATTEMPTS` deaths, and the suite
    always finishes."""
    lost = _pool_round(todo, finish, jobs, how)
    if lost:
        print(f"sphverify suite: a worker process died; redoing the {len(lost)} run(s) it took down, one at a time",
              file=sys.stderr)
    for spec in lost:
        for _ in range(WORKER_ATTEMPTS - 1):  # the death in the shared pool was the first
            if not _pool_round([spec], finish, 1, how):
                break
        else:
            finish(spec, _lost_worker(spec, WORKER_ATTEMPTS))


def _pool_round(todo, finish, jobs, how) -> list:
    """Run ``todo`` on a new pool of ``jobs`` processes; the specs lost with a dead worker."""
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    pool = ProcessPoolExecutor(max_workers=jobs, initializer=_die_with_parent)
    lost = []
    try:
        futures = {pool.submit(execute, spec, *how): spec for spec in todo}
        for fut in as_completed(futures):
            try:
                res = fut.result()
            except BrokenProcessPool:
                lost.append(futures[fut])
                continue
            finish(futures[fut], res)
    except BaseException:
        # Ctrl-C, SIGTERM or a failure: what finished is cached; stop the workers now
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)
    return sorted(lost, key=todo.index)


def _run_dask(todo, finish, jobs, scheduler, how):
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise ValueError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    else:
        cluster = LocalCluster(n_workers=jobs or os.cpu_count() or 1, threads_per_worker=1,
                               processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        futures = {client.submit(execute, spec, *how, pure=False, key=f"sphverify-{spec.key(how[1].tag if how[1] is not None else how[0])}"): spec
                   for spec in todo}
        for fut in as_completed(futures):
            try:
                res = fut.result()
            except Exception as exc:  # KilledWorker: the run took down its workers (Dask retried it)
                res = _lost_worker(futures[fut], "several")
                res["failed"] += f" ({type(exc).__name__}: {str(exc).splitlines()[0][:200] if str(exc) else ''})"
            finish(futures[fut], res)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
