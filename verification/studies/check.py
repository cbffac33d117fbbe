"""Judge another code's snapshot (or a series of snapshots) against a problem's exact
solution: the engine behind ``sphverify check`` and ``converge``.

Every registered problem (and every family's name, for a snapshot of any dimension its
physics allows) can be judged: the problem says which of its parameters the file
determines and reads them from it, saying where each came from (``file``, ``flag``,
``default``, or how it was found); its comparison gives the profile coordinate, the
velocity component, the exact solution and the region; the L1 errors are those of the
suite. Problems measured over time (``Problem.series``: a mode's growth, a
deformation) are judged from a series of snapshots of one run.
"""
from __future__ import annotations

import numpy as np

from verification import problems
from verification.checks.check import CheckResult, thermodynamic_consistency
from verification.checks.errors import binned_l1, particle_errors
from verification.readers import Snapshot

__all__ = ["check_snapshot", "check_series", "problem_for", "recorded_setup", "judge_snapshot", "judge_state",
           "judge_result"]


def problem_for(name, dim=None):
    """The problem ``name`` (a registered problem or a family) for a snapshot of ``dim``."""
    return problems.resolve(name, dim)


def _given(problem, options):
    """The problem's options that were given; an option the problem does not take is bad input."""
    given = {k: v for k, v in options.items() if v is not None}
    bad = sorted(set(given) - set(problem.options))
    if bad:
        takes = ", ".join(f"--{k.replace('_', '-')}" for k in problem.options) or "none"
        raise ValueError(f"{', '.join('--' + k.replace('_', '-') for k in bad)} does not apply to {problem.name} "
                         f"(its options: {takes})")
    return given


def _recorded(prob, snap) -> dict:
    """The set-up options (:meth:`Problem.setup_options`) of the scene that ``snap``
    records, where it is one of ``prob``'s scene in the file's dimension; else none."""
    rec = snap.setup
    if not rec or rec.get("scene") != prob.scene:
        return {}
    from reference.scenes import get_scene

    try:
        scene = get_scene(rec["scene"], **rec["params"])
    except (TypeError, ValueError):  # a record of another version's scene: judged from the particles
        return {}
    return prob.setup_options(scene) if scene.dim == snap.dim else {}


SET_UP = "the set-up recorded in the file"


def recorded_setup(scene) -> dict:
    """The set-up record of ``scene`` as a snapshot of its run holds it
    (:attr:`Snapshot.setup`: what the reader makes of ``Parameters``)."""
    return {"scene": scene.name, "params": {k: tuple(v) if isinstance(v, (list, tuple)) else v
                                            for k, v in scene.params().items()}}


def _id_notes(snap: Snapshot) -> list:
    """A note when particles share an ID: a file that holds some particles twice (two
    ranks writing one particle, a restart appended to its output) or whose code never set
    the IDs (all zero, as some set-up tools leave them). Each particle is still judged as
    it is; nothing else here reads the IDs."""
    if snap.ids is None or np.size(snap.ids) != snap.n:
        return []
    _, counts = np.unique(np.asarray(snap.ids), return_counts=True)
    shared = int(counts[counts > 1].sum())
    if not shared:
        return []
    return [f"{shared} of the {snap.n} particles share their ID with another ({int(np.count_nonzero(counts > 1))} "
            "IDs used more than once): the file may hold some particles twice, or its code never set the IDs; "
            "each particle is judged as it is"]


def _wrap_into_box(snap: Snapshot) -> list:
    """Positions outside a periodic box wrapped into it, with a note saying how many: a code
    that writes its positions unwrapped (or a particle a hair past the upper face) holds
    the same particles, which the exact solution must see where they are in the box. The
    snapshot's positions become a new array (the reader's are not written to)."""
    if not snap.periodic or snap.box is None or np.size(snap.box) != snap.dim or not np.all(snap.box > 0):
        return []
    box = np.asarray(snap.box, float)
    lower = np.zeros(snap.dim) if snap.box_lower is None else np.asarray(snap.box_lower, float)
    rel = snap.x - lower
    count = int(np.count_nonzero(np.any((rel < 0) | (rel >= box), axis=1)))
    if not count:
        return []
    snap.x = lower + np.mod(rel, box)
    return [f"{count} of the {snap.n} particles lie outside the periodic box (positions written unwrapped?): "
            "each is compared at its position wrapped into the box"]


def check_snapshot(snap: Snapshot, problem, *, gamma=None, time=None, region=None, periodic=None, thermo_tol=None,
                   setup=None, **options) -> CheckResult:
    """Compare ``snap`` with the exact solution of ``problem`` (a name or a
    :class:`~verification.problems.base.Problem`). ``periodic`` overrides what the file
    says (or what is assumed) about its box; ``options`` are the problem's parameters
    (its ``options``), each read from the file when not given. The set-up's own values
    come before what the particles show: ``setup`` (the suite's, from the scene it ran:
    :meth:`Problem.setup_options`), else the scene the file records (a run of ours);
    ``options`` given override both."""
    if periodic is not None:
        snap.periodic = bool(periodic)
    prob = problem if isinstance(problem, problems.Problem) else problem_for(problem, snap.dim)
    user = _given(prob, options)
    recorded = dict(_recorded(prob, snap) if setup is None else setup)
    set_region = recorded.pop("region", None)
    region = set_region if region is None else region
    given = {**recorded, **user}
    t = snap.time if time is None else float(time)
    if t is None:
        raise ValueError(f"{snap.path}: the file holds no time: give --time")
    if prob.time_positive and not t > 0:
        raise ValueError(f"{snap.path}: time must be positive to compare with the exact solution, got {t}")
    stored = {"u": snap.u is not None, "P": snap.P is not None}
    g = float(gamma) if gamma is not None else (snap.gamma if snap.gamma is not None else prob.default_gamma)
    gamma_source = "flag" if gamma is not None else ("file" if snap.gamma is not None else "default")
    if not g > 1:
        raise ValueError(f"gamma must be greater than 1, got {g}")
    snap.with_gamma(g)
    if snap.P is None:
        raise ValueError(f"{snap.path}: holds neither pressures nor internal energies")
    notes = _id_notes(snap) + _wrap_into_box(snap)
    found = prob.snapshot_parameters(snap, given, t, g, notes)
    from_setup = [k for k in recorded if k not in user and k in found]
    for k in from_setup:
        found[k] = (found[k][0], SET_UP)
        flag = f"--{k.replace('_', '-')} "
        notes[:] = [f"{SET_UP} gives {k} " + n[len(flag):].replace("using the given value", "using the set-up's")
                    if n.startswith(flag) else n for n in notes]
    params = {k: v for k, (v, _) in found.items()}
    mismatch = prob.setup_mismatch(snap, t, g, params)
    if mismatch:
        raise ValueError(f"{snap.path}: not a {prob.family} set-up, so not judged: {mismatch}")
    cmp = prob.compare_snapshot(snap, t, g, params, region)
    info = dict(cmp.info)
    notes += info.pop("notes", [])
    if not np.any(cmp.region):
        raise ValueError(f"{snap.path}: no particles in the comparison region {info.get('region')}: "
                         f"does the problem fit the data?")
    V = snap.m / snap.rho
    summary = {"file": snap.path, "code": snap.code, "problem": prob.name, "family": prob.family, "time": t,
               "gamma": g, "gamma_source": gamma_source, "dim": snap.dim, "n": int(np.count_nonzero(cmp.region)),
               "n_total": snap.n}
    for key, q, qe in (("rho", snap.rho, cmp.rho_exact), ("u", cmp.u, cmp.u_exact), ("p", snap.P, cmp.p_exact)):
        e = particle_errors(q, qe, V, cmp.region)
        summary[f"l1_{key}"] = e["l1"]
        summary[f"l2_{key}"] = e["l2"]
        summary[f"linf_{key}"] = e["linf"]
        summary[f"l1_{key}_count"] = e["l1_count"]
    if cmp.profile is not None:  # the binned profile against the exact one at the bins' centres
        for i, (key, q) in enumerate((("rho", snap.rho), ("u", cmp.u), ("p", snap.P))):
            summary[f"binned_l1_{key}"] = binned_l1(cmp.s, q, V, lambda c, i=i: cmp.profile(c)[i], cmp.region)
    summary.update(info)
    summary["parameters"] = {k: {"value": _plain(v), "source": src} for k, (v, src) in found.items()}
    summary["l1_definition"] = ("volume-weighted mean over the particles in the region: "
                                "sum_i V_i |q_i - q_exact(x_i)| / sum_i V_i, V_i = m_i / rho_i; "
                                "l1_*_count is the plain particle mean")
    summary["notes"] = notes
    summary["consistency"] = thermodynamic_consistency(snap, g, stored, thermo_tol)
    summary["consistent"] = all(item["passed"] is not False for item in summary["consistency"].values())
    result = CheckResult(summary=summary, s=cmp.s, values={"rho": snap.rho, "u": cmp.u, "p": snap.P},
                         exact={"rho": cmp.rho_exact, "u": cmp.u_exact, "p": cmp.p_exact}, region=cmp.region,
                         curve=cmp.curve, profile=cmp.profile)
    measured = prob.snapshot_measures(snap, result, params)
    summary.update(measured)
    summary["measured"] = sorted(measured)
    return result


def check_series(snaps, problem, **kw) -> tuple:
    """A series problem judged from one run's snapshots (sorted by time): each snapshot's
    :func:`check_snapshot` (parameters read from the first, then held fixed) and the
    problem's measures over time. Returns ``(results, measures)``."""
    if len(snaps) < 2:
        raise ValueError("a problem measured over time needs a series of snapshots of one run (at least two)")
    snaps = sorted(snaps, key=lambda s: s.time if s.time is not None else -1.0)
    prob = problem if isinstance(problem, problems.Problem) else problem_for(problem, snaps[0].dim)
    if not prob.series:
        raise ValueError(f"{prob.name} is judged from one snapshot, not a series")
    if len({s.n for s in snaps}) > 1:
        raise ValueError("the snapshots of a series must be one run: they hold different particle numbers")
    first = check_snapshot(snaps[0], prob, **kw)
    fixed = {k: v["value"] for k, v in first.summary["parameters"].items()}
    options = {k: (tuple(v) if isinstance(v, list) else v) for k, v in fixed.items()}
    rest = {k: v for k, v in kw.items() if k not in options}
    results = [first] + [check_snapshot(s, prob, **rest, **options) for s in snaps[1:]]
    return results, prob.series_measures(snaps, results, options)


def _plain(v):
    if isinstance(v, (tuple, list, np.ndarray)):
        return [float(x) for x in v]
    return v if isinstance(v, str) else float(v)


def judge_snapshot(problem, scene, snap, *, gamma=None) -> CheckResult:
    """``check``'s judgement of the last snapshot ``snap`` of a run of ``scene`` (the
    reference's, an adapter's or a code's), with the scene's set-up and its gamma (or the
    one the run was made at)."""
    g = float(scene.gamma if gamma is None else gamma)
    return check_snapshot(snap, problem, gamma=g, time=snap.time, setup=problem.setup_options(scene))


def judge_state(scene, state, domain, *, gamma=None, problem=None) -> CheckResult:
    """``check``'s judgement of a reference run's ``state`` of ``scene`` (in ``domain``),
    with the scene's set-up: the one comparison every run gets (the suite's, ``run``'s,
    the stress studies', the benchmarks'). ``problem`` defaults to the scene's family's in
    its dimension."""
    from verification.readers import snapshot_of_state

    prob = problem or problem_for(scene.name, scene.dim)
    g = float(scene.gamma if gamma is None else gamma)
    return judge_snapshot(prob, scene, snapshot_of_state(state, domain, gamma=g, setup=recorded_setup(scene)), gamma=g)


def judge_result(scene, res, problem=None) -> CheckResult:
    """:func:`judge_state` of a :func:`reference.runner.run_scene` result's last state."""
    return judge_state(scene, res.state, res.simulation.domain, gamma=res.simulation.gamma, problem=problem)
