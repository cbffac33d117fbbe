"""The threaded compiled loops (issues 23, 41) against the serial ones: the same pair list
pair for pair, sums equal to round-off (not bit for bit: the slices' partial sums are added
in another grouping), and bit for bit from run to run at one thread count, whichever thread
took which slice. The loops go threaded only above a size; the tests lower it so small
systems take the threaded path."""
import numpy as np
import pytest

from reference import fast, runner, scenes
from reference.simulation import Config, Simulation

from test_fast import CASES, assert_same

pytestmark = [
    pytest.mark.skipif(not fast.available(), reason="numba is not importable here"),
    pytest.mark.skipif(fast.available() and fast._nb.config.NUMBA_NUM_THREADS < 2,
                       reason="numba's thread pool has one thread here (NUMBA_NUM_THREADS, or one core)"),
]


@pytest.fixture(autouse=True)
def threaded_at_any_size(monkeypatch):
    monkeypatch.setattr(fast, "THREADED_MIN_PARTICLES", 0)
    yield
    fast.set_threads(1)


def _sim(scene, threads, **kw):
    cfg = runner.make_config(scene, backend="numba", threads=threads, **kw)
    return runner.make_simulation(scene, cfg)


@pytest.mark.parametrize("case", CASES, ids=[f"{c[0]}-{c[1].get('dim', 1)}d-{c[2]}-{c[3]}" for c in CASES])
def test_threaded_evaluation_equals_serial_to_round_off(case):
    name, opts, switch, form = case
    scene = scenes.get_scene(name, **opts)
    serial = _sim(scene, 1, viscosity=switch, form=form)
    threaded = _sim(scene, 2, viscosity=switch, form=form)
    assert serial.threads == 1 and threaded.threads == 2
    assert_same(serial, threaded)
    # the threaded search returns the serial one's list pair for pair (its inputs here are
    # the serial run's own; the runs' lists may be built from h differing at round-off)
    c = serial.neighbour_cache()
    L = scene.initial_conditions().domain.periodic_lengths
    lists = []
    for threads in (1, 2):
        fast.set_threads(threads)
        lists.append(fast.find_pairs(c.ext.x, c.reach[c.ext.parent], L))
    p1, p2 = lists
    assert np.array_equal(p1.i, p2.i) and np.array_equal(p1.j, p2.j)  # the same list, in the same order
    np.testing.assert_allclose(p2.x_ij, p1.x_ij, rtol=0, atol=1e-15)
    np.testing.assert_allclose(p2.r_ij, p1.r_ij, rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("kernel", ["quintic", "wendland4"])
def test_threaded_table_kernels_equal_serial(kernel):
    scene = scenes.get_scene("sedov", n=10, dim=2)
    assert_same(_sim(scene, 1, kernel=kernel, viscosity="balsara"), _sim(scene, 2, kernel=kernel, viscosity="balsara"))


def test_threaded_individual_steps_equal_serial_and_repeat_bit_for_bit():
    """A blast with individual time steps (masked pair lists, the limiter's pair minima,
    the selection of active pairs, all threaded): threaded runs agree with the serial run
    to round-off growth and with each other bit for bit."""
    scene = scenes.get_scene("sedov", n=16, dim=2, t_end=0.02)
    runs = {}
    for label, threads in (("serial", 1), ("a", 2), ("b", 2)):
        cfg = runner.make_config(scene, backend="numba", threads=threads, timesteps="individual")
        runs[label] = runner.run_scene(scene, cfg)
    s, a, b = (runs[k].state for k in ("serial", "a", "b"))
    assert runs["serial"].steps == runs["a"].steps
    for name in ("x", "v", "rho", "h", "A"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
        ref = getattr(s, name)
        assert np.max(np.abs(getattr(a, name) - ref)) < 1e-10 * np.max(np.abs(ref)), name


def test_threaded_numbers_do_not_depend_on_which_thread_ran_a_slice(monkeypatch):
    """The slices of a threaded loop go to whichever thread is free, so which thread sums
    what changes with the load; each slice's sums have their own rows, added in slice
    order, so the numbers must not: a run on two threads equals, bit for bit, the same
    slices all taken by one thread, and a run with the other core kept busy by another
    process (individual steps: every threaded loop, the search, h, forces, limiter)."""
    import subprocess
    import sys

    scene = scenes.get_scene("sedov", n=16, dim=2, t_end=0.02)
    cfg = runner.make_config(scene, backend="numba", threads=2, timesteps="individual")
    free = runner.run_scene(scene, cfg).state
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        loaded = runner.run_scene(scene, cfg).state
    finally:
        busy.kill()
        busy.wait()
    real = fast._nb.set_num_threads
    monkeypatch.setattr(fast._nb, "set_num_threads", lambda n: real(1))  # numba's pool: one worker
    fast.set_threads(2)
    assert fast._slices(10**9) == 2 * fast.SLICES_PER_THREAD and fast._nb.get_num_threads() == 1
    alone = runner.run_scene(scene, cfg).state
    real(2)
    for name in ("x", "v", "rho", "h", "A"):
        assert np.array_equal(getattr(free, name), getattr(alone, name)), name
        assert np.array_equal(getattr(free, name), getattr(loaded, name)), name
    # negative control: the comparison sees a grouping that differs (3 slices per thread:
    # as a per-thread sum would differ with the load)
    monkeypatch.setattr(fast, "SLICES_PER_THREAD", 3)
    other = runner.run_scene(scene, cfg).state
    assert not all(np.array_equal(getattr(free, name), getattr(other, name)) for name in ("v", "rho", "A"))


def test_workers_follow_the_load():
    """The governor of numba's workers: one fewer when this process's threads wait for a
    CPU, one more when the CPUs it may use sit idle, never beyond the threads asked for
    nor below one, at most one reading per interval; and every thread where /proc
    cannot tell."""
    w = fast.Workers()
    w.on = True
    clock = {"t": 0.0}
    readings = iter([(0.0, 0.0, 0.0),     # reset: the first reading
                     (0.3, 0.2, 0.0),     # waited 0.67 s a second: one worker fewer
                     (0.6, 0.4, 0.0),     # waits more, but one worker is the least
                     (0.9, 0.4, 0.1),     # idle 0.33 s a second: not enough to add one
                     (1.2, 0.4, 0.4),     # idle 1.0 s a second: one more
                     (1.5, 0.4, 0.7)])    # idle again, but two is what was asked for
    w.clock = lambda: clock["t"]
    w.read = lambda: next(readings)
    w.reset(2)
    seen = []
    for t in (0.1, 0.3, 0.35, 0.6, 0.9, 1.2, 1.5):
        clock["t"] = t
        seen.append(w.follow())
    assert seen == [2, 1, 1, 1, 1, 2, 2] and w.changes == 2
    w.read = lambda: None  # /proc cannot tell
    clock["t"] = 2.0
    w.workers = 1
    assert w.follow() == 2 and not w.on and w.follow() == 2


def test_proc_readings_where_linux_has_them():
    """The governor's two readings, as this machine gives them: this process's threads'
    run-queue wait and its CPUs' idle time, both seconds since their start, growing."""
    import sys

    if not sys.platform.startswith("linux"):
        pytest.skip("reads /proc")
    waited, idle = fast._run_queue_wait(), fast._cpu_idle(fast.available_cpus())
    if waited is None or idle is None:
        pytest.skip("this kernel has no schedstat or /proc/stat")
    assert 0.0 <= waited and 0.0 < idle
    assert fast._cpu_idle({-1}) is None  # none of the CPUs listed: cannot tell
    assert fast._run_queue_wait() >= waited


def test_an_unreadable_proc_stat_turns_the_governor_off(monkeypatch, tmp_path):
    """A /proc/stat the governor cannot parse (another kernel's, a sandbox's) must not stop
    a run: it cannot tell, so every thread works."""
    import builtins

    odd = tmp_path / "stat"
    odd.write_text("cpu  1 2 3\ncpu\ncpuX 1 2 3 4\ncpu0 1 2\nintr 5\n")
    real_open = builtins.open
    monkeypatch.setattr(builtins, "open", lambda f, *a, **k: real_open(odd if f == "/proc/stat" else f, *a, **k))
    assert fast._cpu_idle({0}) is None
    w = fast.Workers()
    w.on = True
    w.reset(2)
    assert w.follow() == 2 and not w.on


def test_workers_changing_at_every_evaluation_change_no_bit(monkeypatch):
    """The slices are set by the threads asked for, the workers that take them by the
    load: a run whose workers change at every evaluation (1, 2, 1, ...) equals a run with
    both threads throughout, bit for bit."""
    scene = scenes.get_scene("sedov", n=16, dim=2, t_end=0.02)
    cfg = runner.make_config(scene, backend="numba", threads=2, timesteps="individual")
    monkeypatch.setattr(fast.WORKERS, "on", False)
    steady = runner.run_scene(scene, cfg).state
    counts = []

    def alternate():
        counts.append(1 + len(counts) % 2)
        return counts[-1]

    monkeypatch.setattr(fast.WORKERS, "follow", alternate)
    varied = runner.run_scene(scene, cfg).state
    assert counts.count(1) > 10 and counts.count(2) > 10
    for name in ("x", "v", "rho", "h", "A"):
        assert np.array_equal(getattr(steady, name), getattr(varied, name)), name
    # negative control: slices that follow the workers (as numba's own thread count would)
    # change the grouping of the sums with the load, and the comparison sees it
    monkeypatch.setattr(fast, "_slices", lambda pairs: fast._THREADS["workers"] * fast.SLICES_PER_THREAD
                        if fast._THREADS["workers"] > 1 and pairs >= 8 * fast.THREADED_MIN_PARTICLES else 1)
    counts.clear()
    loaded = runner.run_scene(scene, cfg).state
    assert not all(np.array_equal(getattr(steady, name), getattr(loaded, name)) for name in ("v", "rho", "A"))


def test_a_lost_slice_is_caught(monkeypatch):
    """Negative control: a threaded density that drops the last thread's slice of pairs
    (a reduction bug) fails the comparison with the serial sums."""
    def lossy(real):
        def loop(i_arr, j_arr, r_arr, sel, n_sel, *rest):  # the last thread's slice short by 1% of the pairs
            keep = i_arr.shape[0] - i_arr.shape[0] // 100
            return real(i_arr[:keep], j_arr[:keep], r_arr[:keep], sel, n_sel, *rest)
        return loop

    monkeypatch.setattr(fast, "_density_threads", lossy(fast._density_threads))  # the sums at a given h
    iterate = fast._h_iterate  # and the h iteration's, where it runs threaded (its last argument: the slabs, None serially)
    monkeypatch.setattr(fast, "_h_iterate",
                        lambda *args: (iterate if args[-1] is None else lossy(iterate))(*args))
    scene = scenes.get_scene("sedov", n=10, dim=2)
    with pytest.raises(AssertionError):
        assert_same(_sim(scene, 1), _sim(scene, 2))


def test_thread_count_is_checked_and_the_numpy_reference_stays_serial():
    with pytest.raises(ValueError, match="threads"):
        Config(threads=0)
    with pytest.raises(ValueError, match="threads"):
        Config(threads=1.5)
    scene = scenes.get_scene("sod", n=50)
    ic = scene.initial_conditions()
    sim = Simulation(ic.domain, ic.x, ic.v, ic.m, ic.h, ic.gamma, Config(backend="numpy", threads=2), A=ic.A)
    assert sim.threads == 1
    assert fast.set_threads(None) == min(fast.available_cores(), fast._nb.config.NUMBA_NUM_THREADS)


@pytest.mark.parametrize("threads", [2, 3, 7])
def test_threaded_selection_of_touching_pairs_is_the_serial_one(threads):
    """The active pairs' indices, scanned in slices and moved together, are those of one
    serial scan: ascending, none lost or doubled, of the whole list or of a selection; no
    hits, every pair a hit, fewer pairs than threads."""
    from reference.pairs.neighbours import Pairs

    rng = np.random.default_rng(threads)
    n, P = 500, 20000
    i, j = np.sort(rng.integers(0, n, P)), rng.integers(0, n, P)
    for frac in (0.0, 0.02, 0.5, 1.0):
        on = rng.random(n) < frac
        hits = np.flatnonzero(on[i] | on[j])
        sel = np.sort(rng.choice(P, P // 3, replace=False))
        for s, want in ((fast._ALL, hits), (sel, sel[(on[i] | on[j])[sel]])):
            n_sel = -1 if s is fast._ALL else s.shape[0]
            got = fast._touching_threads(i, j, s, n_sel, on, threads)
            assert np.array_equal(got, want) and np.array_equal(fast._touching(i, j, s, n_sel, on), want)
    few = fast._touching_threads(i[:2], j[:2], fast._ALL, -1, np.ones(n, bool), threads)
    assert np.array_equal(few, [0, 1])
    pairs = Pairs(i, j, np.zeros((1, P)), np.ones(P))
    fast.set_threads(2)
    on = rng.random(n) < 0.1
    assert np.array_equal(fast.touching(pairs, on), np.flatnonzero(on[i] | on[j]))


@pytest.mark.parametrize("room", [0.5, 1.06, 1.3, 4.0])
def test_threaded_search_is_the_serial_one_bit_for_bit(room):
    """The threaded cell search's parts, moved down to follow each other, give the serial
    search's list pair for pair and bit for bit (geometry included), whatever room the parts
    had: too little (a second pass), a few per cent more (a serial move), a quarter more (moved in
    parallel rounds of the gap), much more (one round)."""
    rng = np.random.default_rng(5)
    for dim, periodic in ((3, True), (3, False), (2, True), (1, False)):
        n = 4000
        x = rng.random((n, dim))
        rad = 2.5 * n ** (-1.0 / dim) * np.exp(0.5 * rng.random(n))
        L = np.ones(dim) if periodic else np.zeros(dim)
        fast.set_threads(1)
        serial = fast.find_pairs(x, rad, L)
        fast.set_threads(2)
        fast._PAIRS_PER_PARTICLE[dim] = room * len(serial) / n / 1.25
        threaded = fast.find_pairs(x, rad, L)
        for name in ("i", "j", "x_ij", "r_ij"):
            assert np.array_equal(getattr(serial, name), getattr(threaded, name)), (dim, periodic, name)


def test_a_part_moved_over_itself_is_caught(monkeypatch):
    """Negative control: moving the parts in one parallel sweep, ignoring that a part's
    target overlaps its own source, loses pairs (the check above fails)."""
    def sweep(offsets, found, out_a, out_b, out_x, out_r):  # backwards: each pair read after being overwritten
        dst = found[0]
        for t in range(1, offsets.shape[0]):
            for q in range(found[t] - 1, -1, -1):
                out_a[dst + q], out_b[dst + q], out_r[dst + q] = (out_a[offsets[t] + q], out_b[offsets[t] + q],
                                                                  out_r[offsets[t] + q])
                out_x[:, dst + q] = out_x[:, offsets[t] + q]
            dst += found[t]

    monkeypatch.setattr(fast, "_close_parts", sweep)
    with pytest.raises(AssertionError):
        test_threaded_search_is_the_serial_one_bit_for_bit(1.3)


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_limiter_and_waking_minima_in_one_pass(threads):
    """The pass that gives the limiter its neighbours' least bin and, in the same sweep,
    the least bin among the neighbours starting a step (the wakers) equals two NumPy
    minima over the interacting pairs (``r_ij < max(h_i, h_j)``), serial and threaded,
    over a whole list and over a selection."""
    from dataclasses import replace

    from reference.pairs.neighbours import Pairs

    rng = np.random.default_rng(threads)
    n, P = 400, 12000
    i, j = rng.integers(0, n, P), rng.integers(0, n, P)
    r, h = rng.random(P), 0.3 + 0.4 * rng.random(n)
    values, wakers = rng.integers(0, 40, n), rng.random(n) < 0.2
    parent = np.arange(n)
    fast.set_threads(threads)
    for sel in (None, np.sort(rng.choice(P, P // 4, replace=False))):
        pairs = replace(Pairs(i, j, np.zeros((1, P)), r), sel=sel)
        near = np.zeros(P, bool)
        near[np.arange(P) if sel is None else sel] = True
        near &= r < np.maximum(h[i], h[j])
        want_all, want_w = np.full(n, 42), np.full(n, 40)
        for a, b in ((i[near], j[near]), (j[near], i[near])):
            np.minimum.at(want_all, a, values[b])
            np.minimum.at(want_w, a[wakers[b]], values[b][wakers[b]])
        out, out_all = np.full(n, 40), np.full(n, 42)
        fast.pair_min(pairs, parent, values, wakers, out, h, out_all=out_all)
        assert np.array_equal(out_all, want_all) and np.array_equal(out, want_w)
        alone = fast.pair_min(pairs, parent, values, wakers, np.full(n, 40), h)
        assert np.array_equal(alone, want_w)


def test_processes_compile_the_loops_one_at_a_time():
    """The compilation locks (runner.compile_loops) are files shared by every process of
    this installation, one per group of loops: while another process holds one, this one
    waits for it, or (not waiting) is told it is taken and may take another group."""
    import subprocess
    import sys
    import time

    hold = ("from reference import runner; import time; lock = runner._compile_lock(); lock.__enter__(); "
            "print('held', flush=True); time.sleep(2.5)")
    other = subprocess.Popen([sys.executable, "-c", hold], stdout=subprocess.PIPE, text=True)
    try:
        assert other.stdout.readline().strip() == "held"
        with runner._compile_lock(wait=False) as held:
            assert held is False
        with runner._compile_lock("forces", wait=False) as held:
            assert held is True
        t0 = time.perf_counter()
        with runner._compile_lock():
            waited = time.perf_counter() - t0
    finally:
        other.wait(timeout=30)
    assert waited > 1.0
    assert runner.compile_loops((1, 2)) == 0.0  # compiled at the session's start, once per process
