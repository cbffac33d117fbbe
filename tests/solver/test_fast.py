"""The compiled backend (reference.fast) against the NumPy reference to round-off, in 1-3-D,
periodic/open/walls, with and without viscosity and every switch (issue 11)."""
from pathlib import Path

import numpy as np
import pytest

from reference import fast, runner, scenes
from reference.simulation import Config

pytestmark = pytest.mark.skipif(not fast.available(), reason="numba is not importable here")
ROOT = Path(__file__).resolve().parents[2]

CASES = [  # (scene, scene options, viscosity switch or None, viscosity form)
    ("sod", dict(n=120), None, "monaghan97"),
    ("sod", dict(n=80, layout="walls"), "morris_monaghan", "monaghan97"),
    ("sod", dict(n=100, dim=2, layout="walls", width=0.2), "none", "alphabeta"),
    ("sedov", dict(n=12, dim=2), "balsara", "monaghan97"),
    ("sedov", dict(n=8, dim=3), "cullen_dehnen", "monaghan97"),
    ("gresho", dict(n=20), "cullen_dehnen", "alphabeta"),
    ("noh", dict(n=10, dim=3), "none", "monaghan97"),
    ("soundwave", dict(n=32, dim=2), None, "monaghan97"),
    ("uniform", dict(n=6, dim=3), None, "monaghan97"),
]


def _pair(scene_name, opts, switch, form, kernel="cubic", t_end=None):
    scene = scenes.get_scene(scene_name, **opts)
    out = {}
    for backend in ("numpy", "numba"):
        cfg = runner.make_config(scene, viscosity=switch, form=form, kernel=kernel, backend=backend)
        sim = runner.make_simulation(scene, cfg)
        if t_end is not None:
            sim.run(t_end)
        assert sim.backend == backend
        out[backend] = sim
    return out["numpy"], out["numba"]


def _scale_a(sim):
    """The size of one pair's pressure acceleration, P / (rho h): accelerations that cancel
    (a lattice at rest) are compared against it, not against their own round-off."""
    s = sim.state
    return max(np.max(np.abs(sim.derivs.a)), np.max(s.P / (s.rho * s.h)))


def _scale_du(sim):
    s = sim.state
    vmax = max(np.max(np.abs(s.v)), np.max(s.c))
    return max(np.max(np.abs(sim.derivs.du_dt)), np.max(s.P / (s.rho * s.h)) * vmax)


def assert_same(ref, fst, tol=1e-12):
    for name in ("rho", "h", "f", "P"):
        a, b = getattr(ref.state, name), getattr(fst.state, name)
        assert np.max(np.abs(a - b) / np.abs(a)) < tol, name
    assert np.max(np.abs(ref.derivs.a - fst.derivs.a)) < tol * _scale_a(ref), "a"
    assert np.max(np.abs(ref.derivs.du_dt - fst.derivs.du_dt)) < tol * _scale_du(ref), "du_dt"
    assert np.max(np.abs(ref.derivs.dA_dt - fst.derivs.dA_dt)) <= tol * max(np.max(np.abs(ref.derivs.dA_dt)), 1e-300)
    assert np.allclose(ref.derivs.v_sig, fst.derivs.v_sig, rtol=tol, atol=0)
    if ref.div_v is not None:
        sc = np.max(np.abs(ref.div_v)) + np.max(ref.state.c / ref.state.h)
        assert np.max(np.abs(ref.div_v - fst.div_v)) < tol * sc
        assert np.max(np.abs(ref.curl_v - fst.curl_v)) < tol * sc
    # Cullen & Dehnen's signed density ratio, in [-1, 1]: where both backends' div v have the
    # same signs (a flow at rest, or a vortex, has div v at round-off, of either sign)
    if getattr(ref, "R_cd", None) is not None and np.array_equal(np.sign(ref.div_v), np.sign(fst.div_v)):
        assert np.max(np.abs(ref.R_cd - fst.R_cd)) < tol, "R_cd"


@pytest.mark.parametrize("case", CASES, ids=[f"{c[0]}-{c[1].get('dim', 1)}d-{c[2]}-{c[3]}" for c in CASES])
def test_numba_matches_numpy_per_evaluation(case):
    ref, fst = _pair(*case)
    assert_same(ref, fst)


@pytest.mark.parametrize("kernel", ["quintic", "wendland2", "wendland4", "wendland6"])
def test_numba_matches_numpy_for_every_kernel(kernel):
    ref, fst = _pair("sedov", dict(n=10, dim=2), "balsara", "monaghan97", kernel=kernel)
    assert_same(ref, fst)


def test_numba_matches_numpy_over_a_run():
    """A short Sod run: the two backends stay within round-off growth of each other."""
    ref, fst = _pair("sod", dict(n=100), None, "monaghan97", t_end=0.05)
    assert ref.state.t == fst.state.t
    for name in ("x", "v", "A", "rho"):
        a, b = getattr(ref.state, name), getattr(fst.state, name)
        assert np.max(np.abs(a - b)) < 1e-10 * np.max(np.abs(a)), name


@pytest.mark.parametrize("dim, n, width", [(2, 100, 0.2), (3, 60, 0.3)])
def test_a_run_between_walls_in_2d_and_3d_matches_numpy(dim, n, width):
    """Walls mirror ghosts, and the list then drops the ghost-ghost pairs; the compiled
    separations must still write into what is left: a 2-D or 3-D tube between walls
    stopped at its second step with the compiled backend before (its separations held
    columns of stride dim). A few steps, within round-off growth of NumPy's."""
    ref, fst = _pair("sod", dict(n=n, dim=dim, layout="walls", width=width), None, "monaghan97", t_end=0.01)
    assert ref.state.t == fst.state.t
    for name in ("x", "v", "A", "rho"):
        a, b = getattr(ref.state, name), getattr(fst.state, name)
        assert np.max(np.abs(a - b)) < 1e-12 * np.max(np.abs(a)), name


@pytest.mark.parametrize("switch, form", [("balsara", "monaghan97"), ("cullen_dehnen", "alphabeta"),
                                          ("morris_monaghan", "monaghan97")])
def test_numba_matches_numpy_on_a_moving_state(switch, form):
    """The viscosity switches in play: at t = 0 the blast is at rest (no approaching pair, a
    Balsara factor of 0), so the NumPy run is taken on a few steps and both backends then
    evaluate that same moving state (per-particle alpha and Balsara factors, heating)."""
    scene = scenes.get_scene("sedov", n=12, dim=2)
    sims = {}
    for backend in ("numpy", "numba"):
        sims[backend] = runner.make_simulation(scene, runner.make_config(scene, viscosity=switch, form=form,
                                                                         backend=backend))
    ref, fst = sims["numpy"], sims["numba"]
    ref.run(0.02)
    fst.restore(ref.restart_arrays())
    ref.restore(ref.restart_arrays())
    ref.derivs, fst.derivs = ref.evaluate(), fst.evaluate()  # (evaluate returns them, keeps the state's)
    assert np.any(ref.derivs.du_dt > 0) and np.max(np.abs(ref.state.v)) > 0  # moving and heated
    if switch == "balsara":  # factors between 0 and 1, not all equal: the pairs' mean matters
        f = ref.viscosity.balsara(ref.div_v, ref.curl_v, ref.state.c, ref.state.h)
        assert 0 < np.max(f) and np.min(f) < 0.9 * np.max(f)
    else:
        assert np.ptp(ref.state.alpha) > 0
    assert_same(ref, fst)


@pytest.mark.parametrize("switch, dim", [("balsara", 2), ("cullen_dehnen", 2), ("cullen_dehnen", 3)])
def test_numba_matches_numpy_with_unequal_masses(switch, dim):
    """Every pair sum weights each side by the other particle's mass: on a lattice of equal
    masses, a loop that took a particle's own mass on one side of a pair (the compiled
    velocity gradient once did, as a seeded bug, and all 1017 tests passed) gives the same
    numbers. Here the masses differ by up to a factor 3, on a moving, heated state, and
    density, forces, gradients and Cullen & Dehnen's signed ratio must still agree."""
    scene = scenes.get_scene("sedov", n=12 if dim == 2 else 8, dim=dim)
    sims = {b: runner.make_simulation(scene, runner.make_config(scene, viscosity=switch, backend=b))
            for b in ("numpy", "numba")}
    ref, fst = sims["numpy"], sims["numba"]
    ref.run(0.01)
    state = ref.restart_arrays()
    state["state/m"] = state["state/m"] * np.random.default_rng(7).uniform(0.5, 1.5, ref.state.n)
    for sim in (ref, fst):
        sim.restore(state)
        sim.derivs = sim.evaluate()
    assert np.ptp(ref.state.m) > 0.5 * np.mean(ref.state.m) and np.max(np.abs(ref.state.v)) > 0
    assert_same(ref, fst)


def test_the_comparison_fails_on_a_perturbed_compiled_kernel(monkeypatch):
    """The loops' table of a kernel's pieces (for a kernel not written out) equals NumPy's;
    negative control: a 1e-9 error in one of its coefficients is caught."""
    real = fast.kernel_table
    monkeypatch.setattr(fast, "_kind", lambda kernel: 0)
    monkeypatch.setattr(fast, "_TABLES", {})  # the loops' arguments per kernel, made anew
    assert_same(*_pair("sedov", dict(n=10, dim=2), "balsara", "monaghan97", kernel="wendland2"))

    def perturbed(kernel):
        b, n, coef = real(kernel)
        coef = coef.copy()
        coef[0, 0] *= 1 + 1e-9
        return b, n, coef

    monkeypatch.setattr(fast, "kernel_table", perturbed)
    monkeypatch.setattr(fast, "_TABLES", {})
    ref, fst = _pair("sedov", dict(n=10, dim=2), "balsara", "monaghan97", kernel="wendland2")
    with pytest.raises(AssertionError):
        assert_same(ref, fst)


def test_backend_choice_and_fallback(monkeypatch, capsys):
    with pytest.raises(ValueError, match="backend"):
        Config(backend="fortran")
    assert fast.resolve("auto") == "numba" and fast.resolve("numpy") == "numpy"
    monkeypatch.setattr(fast, "_nb", None)
    monkeypatch.setitem(fast._NOTICE, "shown", False)
    assert fast.resolve("auto") == "numpy"
    assert fast.resolve("auto") == "numpy"
    err = capsys.readouterr().err
    assert err.count("numba is not available") == 1
    with pytest.raises(ValueError, match="numba cannot be imported"):
        fast.resolve("numba")


def test_warm_up_reports_compile_time():
    assert fast.warm_up() >= 0.0


def _loop_calls():
    """The cached loops of reference/fast.py and, for each, the loops it calls by name."""
    import ast

    tree = ast.parse(open(fast.__file__).read())
    loops = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef) and any(ast.unparse(d) in ("_jit", "_pjit", "_hjit")
                                                     for d in node.decorator_list):
            loops[node.name] = {c.func.id for c in ast.walk(node)
                                if isinstance(c, ast.Call) and isinstance(c.func, ast.Name)}
    return {name: calls & set(loops) for name, calls in loops.items()}


def _shared_loops(groups, calls):
    """The loops two groups' warm-ups would both compile (outside the "kernel" group,
    which every process warms first, one after another)."""
    def reach(entries):
        seen, todo = set(), list(entries)
        while todo:
            f = todo.pop()
            if f not in seen:
                seen.add(f)
                todo += calls.get(f, ())
        return seen

    closures = {g: reach(entries) for g, entries in groups.items()}
    shared = set()
    names = [g for g in groups if g != "kernel"]
    for a in names:
        for b in names[names.index(a) + 1:]:
            shared |= (closures[a] & closures[b]) - closures["kernel"]
    return shared, set().union(*closures.values())


def test_no_loop_is_compiled_by_two_warm_up_groups():
    """Processes compile the groups of fast.WARM_GROUPS at once (runner.compile_loops), and
    numba does not guard a loop's cache against two writers: no loop may be reached from
    two groups, and every loop is in one (else it compiles later, one process at a time).
    Negative control: a group that also calls a loop of another group is caught."""
    calls = _loop_calls()
    assert len(calls) > 40  # the parse found the loops
    shared, covered = _shared_loops(fast.WARM_GROUPS, calls)
    assert shared == set()
    assert set(calls) - covered == set()
    bad = dict(fast.WARM_GROUPS, forces=fast.WARM_GROUPS["forces"] + ("_density_range",))
    assert _shared_loops(bad, calls)[0] == {"_density_range"}


def test_separations_write_through_a_view_of_the_buffers():
    """The loops take the whole (dim, capacity) buffer behind a view of its first columns
    (fast._whole: one array type for every call): the separations written through it land
    in the caller's view, equal to the NumPy ones; an output that could only be copied is
    refused rather than written into a copy."""
    from reference.pairs.neighbours import separations as numpy_separations

    rng = np.random.default_rng(3)
    x = rng.random((40, 3))
    i, j = np.array([0, 1, 5, 7], np.int32), np.array([3, 9, 30, 39], np.int32)
    buf = np.full(3 * 10, np.nan)
    out_x, out_r = buf.reshape(3, 10)[:, :4], np.zeros(4)
    assert not out_x.flags.c_contiguous
    fast.separations(x, i, j, np.full(3, 1.0), out_x, out_r)
    want_x, want_r = numpy_separations(x, i, j, np.full(3, 1.0))
    assert np.allclose(out_x, want_x, rtol=0, atol=1e-15) and np.allclose(out_r, want_r, rtol=0, atol=1e-15)
    assert np.isnan(buf.reshape(3, 10)[:, 4:]).all()  # the rest of the buffer untouched
    frozen = np.zeros((3, 4))
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match="writable"):
        fast.separations(x, i, j, np.full(3, 1.0), frozen, out_r)


WARM_THEN_RUN = r"""
import sys
import numpy as np
from reference import fast, runner, scenes

def signatures():
    return {name: len(f.signatures) for name, f in vars(fast).items() if hasattr(f, "signatures")}

for T in (1, 2):
    fast.warm_up(threads=T)
warmed = signatures()
fast.THREADED_MIN_PARTICLES = 0
for T in (1, 2):
    for scene, opts in [(scenes.get_scene("sedov", n=8, dim=2), dict(viscosity="cullen_dehnen", timesteps="individual")),
                        (scenes.get_scene("sod", n=60, layout="walls"), dict(viscosity="balsara", conduction=1.0)),
                        (scenes.get_scene("sod", n=60), {}),
                        (scenes.get_scene("sedov", n=6, dim=3), dict(timesteps="individual")),
                        (scenes.get_scene("uniform", n=5, dim=3), dict(viscosity="none", formulation="energy"))]:
        sim = runner.make_simulation(scene, runner.make_config(scene, backend="numba", threads=T, **opts))
        sim.run(sim.state.t + 3.0 * sim.timestep())
if sys.argv[1] == "read-only":  # the negative control: a read-only box, as a domain holds it
    periodic = np.zeros(1)
    periodic.flags.writeable = False
    fast._separations(np.zeros((2, 1)), np.zeros(1, np.int32), np.ones(1, np.int32), fast._ALL, -1, periodic,
                      np.zeros((1, 1)), np.zeros(1))
ran = signatures()
print(sorted(name for name in ran if ran[name] != warmed.get(name, 0)))
"""


@pytest.mark.parametrize("control", [False, True])
def test_runs_call_the_loops_with_the_types_warm_up_compiled(control):
    """A run that calls a loop with other argument types than fast.warm_up (another array
    layout, a read-only array) compiles it again, outside the groups that processes
    compile at once. In a new process, whose loops hold only what it loads: warm up at one
    and two threads, run 1-3-D scenes on both, and no loop may have gained a signature.
    Negative control: a call with a read-only box adds one."""
    import ast
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", WARM_THEN_RUN, "read-only" if control else "-"],
                         capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    gained = set(ast.literal_eval(out.stdout.strip().splitlines()[-1]))  # (its callee too, when compiled)
    assert "_separations" in gained if control else gained == set()


@pytest.mark.parametrize("dim,n,periodic,spread", [(1, 500, True, 1.0), (1, 400, False, 10.0), (2, 900, True, 4.0),
                                                   (2, 700, False, 3.0), (3, 1000, True, 3.0), (3, 800, False, 6.0),
                                                   (2, 30, True, 1.0), (3, 27, True, 1.0)])
def test_cell_list_finds_the_same_pairs_as_the_tree(dim, n, periodic, spread):
    """The compiled cell-list search against cKDTree: the same unordered pairs with
    r < max(radius_i, radius_j) (i < j, in cell order), with the same separations; boxes of
    fewer than three cells per side (each cell visited once) included."""
    from reference.pairs.neighbours import find_pairs

    rng = np.random.default_rng(dim * 1000 + n)
    x = rng.random((n, dim))
    base = 2.2 * (1.0 / n) ** (1.0 / dim)
    rad = np.minimum(base * np.exp(np.log(spread) * rng.random(n)), 0.45)
    L = np.ones(dim) if periodic else np.zeros(dim)
    a, b = find_pairs(x, rad, L), fast.find_pairs(x, rad, L)
    assert len(b) > 0 and np.all(b.i < b.j) and len(set(zip(b.i.tolist(), b.j.tolist()))) == len(b)
    ka = dict(zip(zip(a.i.tolist(), a.j.tolist()), a.r_ij))
    kb = dict(zip(zip(b.i.tolist(), b.j.tolist()), b.r_ij))
    assert ka.keys() == kb.keys()
    assert max(abs(ka[k] - kb[k]) for k in ka) < 1e-15



def _lists(n=3000, seed=0):
    rng = np.random.default_rng(seed)
    x1, x2 = rng.random((n, 3)), rng.random((n, 3))
    return x1, x2, np.full(n, 2.2 * n ** (-1 / 3)), np.ones(3)


def _search(x, rad, L, threads):
    fast.set_threads(threads)
    try:
        return fast.find_pairs(x, rad, L)
    finally:
        fast.set_threads(1)


def _fresh_search():
    """The search's state between calls let go: its kept buffers and the sizes it learnt
    (pairs per particle, per slice), which set the next buffer's size, and with it which
    held buffer a search may reuse: else the tests below depend on the tests run before."""
    fast._RECYCLED.clear()
    fast._PAIRS_PER_PARTICLE.clear()
    fast._SLICE_PAIRS.clear()


def _kept_list_survives(threads):
    """Keep a list while three more searches run (each replacing the last, so the recycled
    buffers go round): is the kept list unchanged?"""
    _fresh_search()
    x1, x2, rad, L = _lists()
    kept = _search(x1, rad, L, threads)
    copy = [a.copy() for a in (kept.i, kept.j, kept.x_ij, kept.r_ij)]
    other = None
    for k in range(3):
        other = _search(x2 if k % 2 else x1[::-1], rad, L, threads)
    return all(np.array_equal(a, b) for a, b in zip(copy, (kept.i, kept.j, kept.x_ij, kept.r_ij)))


@pytest.mark.parametrize("threads", [1, 2])
def test_search_buffers_are_reused_only_when_no_list_holds_them(threads):
    """The search's recycled buffers: a list that is alive is never written over, and a list
    that is gone gives its memory to the next search (no fresh pages)."""
    import weakref

    assert _kept_list_survives(threads)
    _fresh_search()
    x1, x2, rad, L = _lists()
    first = _search(x1, rad, L, threads)
    second = _search(x2, rad, L, threads)  # the first is alive: fresh buffers
    assert not np.shares_memory(first.r_ij, second.r_ij)
    gone = weakref.ref(first.r_ij.base)
    del first
    assert gone() is not None  # held for reuse
    third = _search(x1, rad, L, threads)
    assert third.r_ij.base is gone() and third.i.base is not None
    assert not np.shares_memory(third.r_ij, second.r_ij)


def test_reuse_that_ignores_live_lists_is_caught(monkeypatch):
    """Negative control: a recycler that takes every held buffer for free writes over the
    kept list, and the check above sees it."""
    monkeypatch.setattr(fast._Recycled, "_references", staticmethod(lambda held, k: fast._RECYCLED._free))
    assert not _kept_list_survives(1)
    _fresh_search()


def _activity(x, mode, rng):
    if mode == "ball":
        return np.linalg.norm(x - 0.3, axis=1) < 0.12
    if mode == "shell":
        r = np.linalg.norm(x - 0.5, axis=1)
        return (r > 0.3) & (r < 0.33)
    if mode == "sparse":
        return rng.random(x.shape[0]) < 0.002
    if mode == "edge":  # across a periodic boundary
        return x[:, 0] > 0.97
    return np.full(x.shape[0], mode == "all")


def _touching_matches_a_full_scan(threads):
    """The cell-skipping scan against np.flatnonzero over the whole list; the share of the
    list it read for a local activity in 3-D."""
    rng = np.random.default_rng(11)
    shares = []
    for dim, periodic in ((3, True), (3, False), (2, True), (1, False)):
        n = 30000 if dim == 3 else 6000
        x = rng.random((n, dim))
        rad = 2.2 * n ** (-1.0 / dim) * np.exp(0.7 * rng.random(n))
        fast.set_threads(threads)
        try:
            pairs = fast.find_pairs(x, rad, np.ones(dim) if periodic else np.zeros(dim))
            for mode in ("ball", "shell", "sparse", "edge", "none", "all"):
                on = _activity(x, mode, rng)
                want = np.flatnonzero(on[pairs.i] | on[pairs.j])
                if not np.array_equal(fast.touching(pairs, on), want):
                    return False, shares
                if dim == 3 and mode == "ball":
                    c = pairs.cells
                    scan = fast._cells_to_scan(on, c.cell, c.first, c.rcell, c.size, c.ncell, c.periodic)
                    shares.append(np.diff(c.first)[scan].sum() / len(pairs))
        finally:
            fast.set_threads(1)
    return True, shares


@pytest.mark.parametrize("threads", [1, 2])
def test_active_pairs_from_the_cells_near_active_particles_are_all_of_them(threads):
    """Scanning only the ranges of the cells an active particle may have pairs in gives
    the full scan's indices exactly (1-3-D, periodic and open; a ball, a shell, scattered
    particles, a slab across the periodic edge, none, all), and does skip: a ball of
    active particles reads well under the whole list."""
    same, shares = _touching_matches_a_full_scan(threads)
    assert same
    assert len(shares) == 2 and max(shares) < 0.6


def test_a_scan_of_the_active_cells_alone_is_caught(monkeypatch):
    """Negative control: scanning only the cells holding an active particle (not those
    whose search window holds one) misses the pairs their neighbours found."""
    def own_cells_only(on, cell, first, rcell, size, ncell, periodic):
        scan = np.zeros(rcell.shape[0], bool)
        scan[cell[on]] = True
        return scan

    monkeypatch.setattr(fast, "_cells_to_scan", own_cells_only)
    assert not _touching_matches_a_full_scan(1)[0]


SELECTION_CASES = CASES[1:7]  # walls (ghosts), periodic, open


def _selection_matches_the_whole_list(case, threads, conduction=0.0, lone=False):
    """The derivatives of an active ball from the selection of its pairs (as an individual
    step sums them: only the rows the selection reaches read, cleared and returned) against
    those of the whole list at the same rows, every row of the kept buffers set to NaN in
    between (a row read but not written shows); the largest relative difference."""
    from dataclasses import replace

    from reference.forces import compute_derivatives

    name, opts, switch, form = case
    scene = scenes.get_scene(name, **opts)
    sim = runner.make_simulation(scene, runner.make_config(scene, backend="numba", viscosity=switch, form=form))
    sim.evaluate()
    s, cache = sim.state, sim.neighbour_cache()
    centre = s.x.mean(axis=0)
    r = np.linalg.norm(s.x - centre, axis=1)
    active = r <= np.quantile(r, 0.2)
    rows = np.flatnonzero(active)
    sel = cache.touching(active)
    if lone:  # also a particle the selection's pairs do not reach (as one without neighbours)
        reached = np.zeros(s.n, bool)
        reached[cache.ext.parent[sel.i[sel.sel]]] = reached[cache.ext.parent[sel.j[sel.sel]]] = True
        rows = np.append(rows, np.flatnonzero(~reached)[-1])
    balsara = (sim.viscosity.balsara(sim.div_v, sim.curl_v, s.c, s.h)
               if sim.viscosity is not None and sim.viscosity.switch == "balsara" else None)
    args = (sim.kernel, cache, s.m, s.rho, s.h, s.f, s.P, s.c, sim.gamma, sim.viscosity)
    kw = dict(alpha=s.alpha, balsara=balsara, backend="numba", conduction=conduction, u=s.u)
    fast.set_threads(threads)
    try:
        whole = compute_derivatives(*args, **kw)
        for (kind, _), held in fast._RECYCLED._held.items():  # the kept rows: NaN, unless written
            if kind.startswith(("forces-", "slabs-forces")):
                for buf in held:
                    buf[:] = np.nan
        part = compute_derivatives(sim.kernel, replace(cache, pairs=sel), *args[2:], rows=rows, **kw)
    finally:
        fast.set_threads(1)
    if lone:  # its sums are those of no pair: zero, and its signal speed its sound speed
        q = rows[-1]
        whole = type(whole)(**{k: v.copy() for k, v in whole.__dict__.items()})
        whole.a[q], whole.du_dt[q], whole.dA_dt[q], whole.du_dt_visc[q], whole.v_sig[q] = 0.0, 0.0, 0.0, 0.0, s.c[q]
    worst = 0.0
    for k in ("a", "du_dt", "dA_dt", "du_dt_visc", "v_sig"):
        want, got = getattr(whole, k)[rows], getattr(part, k)
        assert got.shape == want.shape, k
        scale = max(np.max(np.abs(getattr(whole, k))), 1e-300)
        diff = float(np.max(np.abs(got - want))) / scale
        if np.isnan(diff):  # a row read that nobody wrote
            return np.inf
        worst = max(worst, diff)
    return worst


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("case", SELECTION_CASES, ids=[f"{c[0]}-{c[1].get('dim', 1)}d-{c[2]}" for c in SELECTION_CASES])
def test_force_sums_of_a_selection_are_the_whole_list_s_at_its_rows(case, threads, monkeypatch):
    """An individual step's force sums read, clear and return only the rows its pairs reach
    (fast._reached); the active particles' derivatives are the whole list's: bit for bit
    serially (each row sums the same pairs in the same order), to round-off threaded (the
    slices group them otherwise). Conduction too, in one case."""
    monkeypatch.setattr(fast, "THREADED_MIN_PARTICLES", 0)
    worst = _selection_matches_the_whole_list(case, threads, conduction=1.0 if case is CASES[3] else 0.0)
    assert worst == 0.0 if threads == 1 else worst < 1e-13


def _recompiled(name, reached):
    """The force driver ``name`` compiled again (uncached) with :func:`fast._reached`
    replaced by ``reached`` (a broken variant, for a negative control)."""
    import types

    real = getattr(fast, name).py_func
    body = types.FunctionType(real.__code__, dict(real.__globals__, _reached=fast._nb.njit(reached)), name + "_broken")
    return fast._nb.njit(parallel=name.endswith("threads"))(body)


def half_the_rows(i_arr, j_arr, sel, n_sel, parent, n_real, want, out_rows):
    """:func:`fast._reached` leaving out every other row."""
    ends, need, some = fast._reached(i_arr, j_arr, sel, n_sel, parent, n_real, want, out_rows)
    return ends[::2].copy(), need, some


def pairs_only(i_arr, j_arr, sel, n_sel, parent, n_real, want, out_rows):
    """:func:`fast._reached` without the wanted rows that no pair reaches."""
    return fast._reached(i_arr, j_arr, sel, n_sel, parent, n_real, want, out_rows[:0])


@pytest.mark.parametrize("threads", [1, 2])
def test_a_wanted_particle_that_no_pair_reaches_gets_the_sums_of_none(threads, monkeypatch):
    """A particle asked for whose row no pair of the selection reaches (one without
    neighbours) is cleared too: zero sums, not what the kept rows held (NaN here).
    Negative control: the rows the pairs reach alone."""
    monkeypatch.setattr(fast, "THREADED_MIN_PARTICLES", 0)
    worst = _selection_matches_the_whole_list(CASES[3], threads, lone=True)
    assert worst == 0.0 if threads == 1 else worst < 1e-13
    name = "_forces" if threads == 1 else "_forces_threads"
    monkeypatch.setattr(fast, name, _recompiled(name, pairs_only))
    assert _selection_matches_the_whole_list(CASES[3], threads, lone=True) > 1e-6


@pytest.mark.parametrize("threads", [1, 2])
def test_a_row_the_selection_does_not_clear_is_caught(threads, monkeypatch):
    """Negative control: a driver that clears (and, threaded, adds up) only every other row
    the pairs reach reads the NaN left in the others."""
    monkeypatch.setattr(fast, "THREADED_MIN_PARTICLES", 0)
    name = "_forces" if threads == 1 else "_forces_threads"
    monkeypatch.setattr(fast, name, _recompiled(name, half_the_rows))
    assert _selection_matches_the_whole_list(CASES[3], threads) > 1e-6


@pytest.mark.parametrize("threads", [1, 3])
@pytest.mark.parametrize("dim,boundary", [(2, "periodic"), (3, "periodic"), (3, "open")])
def test_compiled_safe_radius_is_the_numpy_one_bit_for_bit(dim, boundary, threads, monkeypatch, request):
    """The list's safe radius in one compiled pass (serial, or in slices whose largest
    displacements are then compared) equals the NumPy one exactly, particles that crossed
    the periodic edge since the build included (minimum image)."""
    from reference.density import NeighbourCache
    from reference.pairs.domain import Domain

    monkeypatch.setattr(fast, "THREADED_MIN_PARTICLES", 0)
    request.addfinalizer(lambda: fast.set_threads(1))  # serial again for later tests, pass or fail
    fast.set_threads(threads)

    rng = np.random.default_rng(dim)
    dom = Domain((0.0,) * dim, (1.0,) * dim, (boundary,) * dim)
    x = rng.random((4000, dim))
    cache = NeighbourCache.build(dom, x, np.zeros_like(x), np.full(4000, 0.04), 0.15, backend="numba")
    moved = x + 0.02 * rng.normal(size=x.shape)
    if boundary == "periodic":
        moved = dom.wrap(moved)
        assert np.any(np.abs(moved - x) > 0.5)  # some crossed the edge
    compiled = cache.safe_radius(dom, moved)
    cache.backend = "numpy"
    assert np.array_equal(compiled, cache.safe_radius(dom, moved))
    unwrapped = cache.reach - np.linalg.norm(moved - x, axis=1)
    assert boundary == "open" or np.min(unwrapped) < np.min(compiled) - 0.1  # the image matters here


def test_a_run_lets_go_of_the_search_buffers_it_kept():
    """The search's spare buffers last a run, not the process: after a run only the lists
    still alive hold memory (a 10^6-particle run keeps ~2 GB of them)."""
    scene = scenes.get_scene("sedov", n=14, dim=3, t_end=0.004)
    sim = runner.make_simulation(scene, runner.make_config(scene, backend="numba", timesteps="individual"))
    fast._RECYCLED.clear()
    sim.run(scene.t_end)
    assert sim.neighbour_builds >= 2 and not any(fast._RECYCLED._held.values())


def _density_both(dom, x, m, h0, **kw):
    from reference.density import compute_density
    from reference.physics.kernels import get_kernel

    k = get_kernel(kw.pop("kernel", "cubic"), x.shape[1])
    return [compute_density(k, dom, x, np.zeros_like(x), m, h0.copy(), backend=b, **kw) for b in ("numpy", "numba")]


@pytest.mark.parametrize("dim, kernel", [(1, "cubic"), (2, "wendland4"), (3, "cubic")])
def test_the_compiled_h_iteration_is_the_numpy_one(dim, kernel):
    """The compiled h iteration (one call for every pass) against NumPy's loop, from a first
    guess a third of the answer: the roots lie past the first search radius, so both search
    again; the passes, h, rho and f agree, and so do the pairs each visited."""
    from reference.pairs.domain import Domain

    rng = np.random.default_rng(dim)
    n = {1: 200, 2: 400, 3: 500}[dim]
    x = rng.uniform(0, 1, (n, dim))
    dom = Domain((0.0,) * dim, (1.0,) * dim, ("periodic",) * dim)
    m = rng.uniform(0.5, 1.5, n) / n
    h0 = np.full(n, 0.3 * (1.0 / n) ** (1.0 / dim))
    ref, fst = _density_both(dom, x, m, h0, kernel=kernel, skin=0.1)
    assert ref.iterations == fst.iterations and ref.iterations > 3
    assert ref.pair_sums == fst.pair_sums
    for name in ("h", "rho", "f"):
        a, b = getattr(ref, name), getattr(fst, name)
        assert np.max(np.abs(a - b) / np.abs(a)) < 1e-12, name


@pytest.mark.parametrize("dim, kernel", [(1, "cubic"), (2, "quintic"), (3, "wendland2")])
def test_the_compiled_sums_at_fixed_h_are_numpy_s_self_terms_and_all(dim, kernel):
    """At fixed h (no iteration) rho, d rho/dh and f come from the pair sums plus each
    particle's own term, ``m W(0, h)`` and its derivative ``-nu m W(0, h) / h``: the
    compiled sums add those apart from the loops (a wrong sign there passed every run,
    which iterates h with its own self terms). Masses and smoothing lengths vary."""
    from reference.pairs.domain import Domain

    rng = np.random.default_rng(10 + dim)
    n = {1: 200, 2: 400, 3: 500}[dim]
    x = rng.uniform(0, 1, (n, dim))
    dom = Domain((0.0,) * dim, (1.0,) * dim, ("periodic",) * dim)
    m = rng.uniform(0.5, 1.5, n) / n
    h0 = 2.0 * (1.0 / n) ** (1.0 / dim) * rng.uniform(0.8, 1.25, n)
    ref, fst = _density_both(dom, x, m, h0, kernel=kernel, fixed_h=True)
    assert np.array_equal(ref.h, h0) and np.array_equal(fst.h, h0)
    for name in ("rho", "drho_dh", "f"):  # (f = 1 / (1 + h/(nu rho) drho/dh) may be infinite at a random h)
        np.testing.assert_allclose(getattr(fst, name), getattr(ref, name), rtol=1e-12, atol=0, err_msg=name)


def test_the_compiled_h_iteration_of_a_subset_and_its_failures_are_numpy_s():
    """Individual steps (only ``active`` solved, the rest's h read), a pass limit that leaves
    particles unconverged (the same ids), and a particle that loses its neighbours (the same
    DensityError)."""
    from reference.density import DensityError
    from reference.pairs.domain import Domain

    rng = np.random.default_rng(7)
    x = rng.uniform(0, 1, (300, 2))
    dom = Domain((0.0, 0.0), (1.0, 1.0), ("periodic",) * 2)
    m = np.full(300, 1 / 300)
    first = _density_both(dom, x, m, np.full(300, 0.1))
    active = rng.uniform(size=300) < 0.2
    ref, fst = _density_both(dom, x, m, first[0].h * rng.uniform(0.9, 1.1, 300), active=active,
                             cache=None, skin=0.2)
    assert ref.iterations == fst.iterations
    assert np.array_equal(ref.h[~active], fst.h[~active])
    assert np.max(np.abs(ref.h[active] - fst.h[active]) / ref.h[active]) < 1e-12
    assert np.max(np.abs(ref.rho[active] - fst.rho[active]) / ref.rho[active]) < 1e-12
    ref, fst = _density_both(dom, x, m, np.full(300, 0.05), max_iter=2)
    assert ref.unconverged.size > 0 and np.array_equal(ref.unconverged, fst.unconverged)
    assert np.max(np.abs(ref.rho - fst.rho) / ref.rho) < 1e-12
    lone = Domain((0.0,), (1.0,), ("open",))
    xl = np.concatenate([np.linspace(0, 1, 50), [1e9]])[:, None]
    errors = []
    for backend in ("numpy", "numba"):
        from reference.density import compute_density
        from reference.physics.kernels import get_kernel

        with pytest.raises(DensityError) as exc:
            compute_density(get_kernel("cubic", 1), lone, xl, np.zeros_like(xl), np.full(51, 0.02),
                            np.full(51, 0.04), backend=backend)
        errors.append(list(exc.value.particles))
    assert errors == [[50], [50]]


@pytest.mark.parametrize("dim, kernel", [(1, "cubic"), (2, "quintic"), (3, "wendland2")])
def test_the_compiled_signed_density_ratio_is_the_numpy_one(dim, kernel):
    """Cullen & Dehnen's R from the same signs (random, both kinds and zeros), every boundary
    kind's ghosts included: the compiled sums against NumPy's, and a sign ignored is caught."""
    from reference.density import signed_density_ratio

    scene = scenes.get_scene("sod", n=60, dim=dim, layout="walls", width=0.5) if dim > 1 else \
        scenes.get_scene("sod", n=80, layout="walls")
    sim = runner.make_simulation(scene, runner.make_config(scene, backend="numpy", kernel=kernel))
    c, s = sim.neighbour_cache(), sim.state
    assert c.ext.n_ghost > 0
    sign = np.random.default_rng(dim).choice([-1.0, 0.0, 1.0], s.n)
    args = (sim.kernel, c.pairs, c.ext, s.m, s.rho, s.h)
    ref = signed_density_ratio(*args, sign)
    fst = signed_density_ratio(*args, sign, backend="numba")
    assert np.ptp(ref) > 0.5 and np.max(np.abs(ref - fst)) < 1e-12
    assert np.max(np.abs(ref - signed_density_ratio(*args, np.abs(sign), backend="numba"))) > 0.1


def test_every_kernel_written_out_in_the_loops_is_the_kernel_s_table():
    """The compiled loops' written-out shapes (M4, M6, Wendland C2/C4/C6 in their 1-D and
    2-/3-D forms) against ``Kernel.w_and_dw`` across the support and past it; each kernel
    and dimension has its own form, and a form taken for another kernel's is caught."""
    import numba

    from reference.physics.kernels import KERNELS, get_kernel

    @numba.njit
    def shapes(q, kind):
        w, dw = np.empty(q.size), np.empty(q.size)
        for k in range(q.size):
            w[k], dw[k] = fast._shape(q[k], kind)
        return w, dw

    q = np.linspace(0.0, 1.25, 20001)
    kinds = set()
    for name in KERNELS:
        for dim in (1, 2, 3):
            k = get_kernel(name, dim)
            kind = fast._kind(k)
            assert kind > 0, (name, dim)
            kinds.add(kind)
            w, dw = k.w_and_dw(q)
            cw, cdw = shapes(q, kind)
            assert np.max(np.abs(cw - w)) < 1e-14 and np.max(np.abs(cdw - dw)) < 1e-13, (name, dim)
            assert np.all(cw[q >= 1.0] == 0.0) and np.all(cdw[q >= 1.0] == 0.0)
    assert kinds == set(range(1, 9))
    w, _ = get_kernel("wendland6", 3).w_and_dw(q)
    assert np.max(np.abs(shapes(q, fast._kind(get_kernel("wendland6", 1)))[0] - w)) > 1e-3


RUN_WITHOUT_SCIPY = r"""
import sys
if sys.argv[1] == "probe":  # the negative control: numba's registries loaded before the bypass
    from numba.np import arraymath  # noqa: F401
from reference import runner, scenes

scene = scenes.get_scene("sedov", n=6, dim=3)
sim = runner.make_simulation(scene, runner.make_config(scene, backend="numba", threads=1))
sim.run(sim.state.t + 2.0 * sim.timestep())
print("scipy.linalg" in sys.modules)
"""


@pytest.mark.parametrize("control", [False, True])
def test_a_compiled_run_does_not_import_scipy_for_numba_s_blas_probe(control):
    """Numba's first load imports ``scipy.linalg`` (0.2 s of every process's start-up) to ask
    whether BLAS is there, though no loop calls it; :func:`reference.fast._registries_without_scipy`
    answers that one question. In a new process a 3-D compiled run leaves ``scipy.linalg``
    unimported; the negative control, with numba's registries loaded before the bypass,
    imports it. Compiled code that does call BLAS still gets it (``np.dot`` below)."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", RUN_WITHOUT_SCIPY, "probe" if control else "-"],
                         capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == str(control)


def test_compiled_code_that_calls_blas_still_gets_it():
    import numba

    dot = numba.njit(lambda a, b: np.dot(a, b))
    a = np.arange(1.0, 4.0)
    assert dot(a, a) == 14.0
    from numba.np import arraymath

    assert arraymath.ensure_blas is numba.np.linalg.ensure_blas  # the real probe given back
