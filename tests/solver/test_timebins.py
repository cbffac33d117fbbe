"""Individual time steps (reference.timebins): the active-only sums against full ones,
the timeline's bookkeeping, the Saitoh-Makino limiter, conservation to integrator error
and resumability."""
import numpy as np
import pytest

from verification.checks.timesteps import limiter_ratio

from reference import runner, scenes
from reference.simulation import Config, Simulation
from reference.timebins import LIMIT_BINS, TICKS, Timeline, aligned_bin
from reference.physics.viscosity import Viscosity

BACKENDS = ["numpy", "numba"]


def _sim(dim, backend, switch="cullen_dehnen", formulation="entropy"):
    """A perturbed periodic lattice with a velocity field (every switch has work to do)."""
    sc = scenes.get_scene("uniform", dim=dim, n={1: 64, 2: 16, 3: 8}[dim], perturb=0.1)
    ic = sc.initial_conditions()
    rng = np.random.default_rng(dim)
    v = 0.1 * rng.standard_normal(ic.x.shape)
    cfg = Config(backend=backend, viscosity=Viscosity(switch=switch), formulation=formulation)
    return Simulation(ic.domain, ic.x, v, ic.m, ic.h, ic.gamma, cfg, A=ic.A * (1 + 0.2 * rng.random(len(ic.m))))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_active_sums_equal_full_sums(dim, backend):
    """Density, h, f and every derivative of the active particles, summed over only the
    pairs touching them, equal the full evaluation's to round-off; the inactive
    particles' entries are left as they were."""
    full = _sim(dim, backend)
    part = _sim(dim, backend)
    # move both the same way, then evaluate all (full) or a third of them (part)
    for sim in (full, part):
        sim.state.x = sim.state.x + 0.05 * sim.state.v * sim.state.h[:, None]
        sim.domain.wrap(sim.state.x)
    active = np.zeros(full.state.n, bool)
    active[::3] = True
    before = part.derivs.a.copy()
    new_full = full.evaluate()
    s = part.state
    # the inactive particles as the integrator would predict them: here, exactly
    for name in ("h", "rho", "f", "A"):
        getattr(s, name)[~active] = getattr(full.state, name)[~active]
    for name in ("div_v", "curl_v", "shear2_v"):
        setattr(part, name, np.where(active, np.nan, getattr(full, name)))
    part._density(s, active)
    part._eos(s)
    new_part = part._derivatives(s, active)
    for name in ("rho", "h", "f", "P"):
        a, b = getattr(full.state, name)[active], getattr(s, name)[active]
        assert np.max(np.abs(a - b) / np.abs(a)) < 1e-12, name
    for name in ("a", "du_dt", "dA_dt", "v_sig"):
        a, b = getattr(new_full, name)[active], getattr(new_part, name)[active]
        scale = np.max(np.abs(a)) + 1e-300
        assert np.max(np.abs(a - b)) / scale < 1e-12, name
    assert np.array_equal(new_part.a[~active], before[~active])
    for name in ("div_v", "curl_v", "R_cd"):
        a, b = getattr(full, name)[active], getattr(part, name)[active]
        assert np.max(np.abs(a - b)) <= 1e-12 * (np.max(np.abs(a)) + 1e-300), name


def test_aligned_bin():
    assert aligned_bin(np.array([0, 1, 2, 12, 2**39]))[0] == 40
    assert list(aligned_bin(np.array([1, 2, 12, 2**39]))) == [0, 1, 2, 39]


class _Watch:
    """Checks the timeline after every sub-step: steps are powers of two starting on
    multiples of themselves (or cut short by the limiter), the bins kept are theirs, and every particle that just
    started a step has no neighbour with longer than 2^(LIMIT_BINS+1) of its step left."""

    def __init__(self, sim):
        self.sim = sim
        self.worst = 0.0
        self.cut = 0
        self.substeps = 0

    def __call__(self, line: Timeline):
        self.substeps += 1
        L = line.t1 - line.t0
        power = (L & (L - 1)) == 0
        assert np.all(L > 0) and np.all(line.t1 <= TICKS)
        assert np.all((line.t0 % L == 0)[power])
        assert np.array_equal(line.bins(), np.floor(np.log2(L)).astype(np.int64))  # the bins kept as steps change
        self.cut += int((~power).sum())
        started = line.t0 == line.T
        if line.done or not np.any(started):
            return
        parent = self.sim._cache.ext.parent
        p = self.sim._cache.pairs
        self.worst = max(self.worst, limiter_ratio(line.T, line.t0, line.t1, parent[p.i], parent[p.j]))


def _sedov(n=24, limiter=True, backend="numba"):
    sc = scenes.get_scene("sedov", dim=2, n=n, p0=1e-6, t_end=0.02)
    cfg = runner.make_config(sc, timesteps="individual", timestep_limiter=limiter, backend=backend)
    return sc, runner.make_simulation(sc, cfg)


def _watched_run(sim, t_end, watch):
    """``sim.run`` with the timeline checked after every sub-step."""
    advance = Timeline.advance

    def checked(line):
        dt = advance(line)
        watch(line)
        return dt

    Timeline.advance = checked
    try:
        return sim.run(t_end, output_times=[0.5 * t_end, t_end])
    finally:
        Timeline.advance = advance


def test_limiter_bounds_neighbour_steps():
    """With the limiter, no particle starting a step of length L has a neighbour with
    more than 2^(LIMIT_BINS + 1) L still to go (4 L by the rule, below 8 L for a step
    already cut short); without it, a Sedov blast into cold gas has neighbours with
    more than that left (measured 15 L; the same check is seen to fail)."""
    _, sim = _sedov()
    watch = _Watch(sim)
    _watched_run(sim, 0.02, watch)
    assert watch.substeps > 10 and watch.cut > 0  # sleeping particles were woken
    assert watch.worst < 2 ** (LIMIT_BINS + 1)
    _, off = _sedov(limiter=False)
    watch_off = _Watch(off)
    _watched_run(off, 0.02, watch_off)
    assert watch_off.cut == 0 and watch_off.worst > 2 ** (LIMIT_BINS + 1)


def test_a_woken_particle_continues_as_if_its_step_had_been_the_short_one():
    """When the limiter wakes a sleeping particle (Saitoh & Makino 2009), its step is cut to
    end at ``t1' < t1``; the first half-kick and the drift it made with the long step are
    corrected to the short one: ``v_half' = v_start + (L'/2) a`` (with ``v_start = v_half -
    (L/2) a``, the state it started from), ``Q_half`` alike, and its position moved by what
    the corrected velocity would have drifted it since ``t0``. A correction of the wrong sign
    or size doubles the error it is there to remove, and the energy checks are too loose to
    see it (a Sedov blast's energy error stayed within their bounds)."""
    _, sim = _sedov()
    wake = Timeline._wake
    seen = {"woken": 0}

    def checked(line, act, new, waker=None):
        before = (line.v_half.copy(), line.Q_half.copy(), line.t0.copy(), line.t1.copy(), sim.state.x.copy())
        wake(line, act, new, waker)
        v0, Q0, t0, t1, x0 = before
        cut = np.flatnonzero(line.t1 != t1)
        if cut.size == 0:
            return
        seen["woken"] += cut.size
        d = sim.derivs
        L_old, L_new = (t1[cut] - t0[cut]) * line.unit, (line.t1[cut] - t0[cut]) * line.unit
        assert np.all(L_new < L_old) and np.array_equal(line.t0[cut], t0[cut])
        v_start = v0[cut] - 0.5 * L_old[:, None] * d.a[cut]
        np.testing.assert_allclose(line.v_half[cut], v_start + 0.5 * L_new[:, None] * d.a[cut], rtol=1e-12,
                                   atol=1e-12 * np.abs(v0).max())
        dQ = line._dQ(d)[cut]
        np.testing.assert_allclose(line.Q_half[cut], Q0[cut] - 0.5 * L_old * dQ + 0.5 * L_new * dQ, rtol=1e-12,
                                   atol=1e-12 * np.abs(Q0).max())
        since = (line.T - t0[cut]) * line.unit
        np.testing.assert_allclose(sim.state.x[cut] - x0[cut], since[:, None] * (line.v_half[cut] - v0[cut]),
                                   rtol=1e-9, atol=1e-15)
        untouched = np.setdiff1d(np.arange(line.t1.size), cut)
        assert np.array_equal(line.v_half[untouched], v0[untouched])

    Timeline._wake = checked
    try:
        sim.run(0.02)
    finally:
        Timeline._wake = wake
    assert seen["woken"] > 0  # the blast woke sleeping particles


def test_limiter_keeps_the_blast_right():
    """Sedov 2-D into cold gas: with the limiter the individual-step run conserves energy
    about as well as the global one and matches its density; without it the energy is
    wrong by far more (Saitoh & Makino 2009's failure), so the comparison can fail."""
    results = {}
    for name, kw in (("global", dict(timesteps="global")), ("on", dict(timesteps="individual")),
                     ("off", dict(timesteps="individual", timestep_limiter=False))):
        sc = scenes.get_scene("sedov", dim=2, n=24, p0=1e-6, t_end=0.02)
        res = runner.run_scene(sc, runner.make_config(sc, backend="numba", **kw))
        E = res.record["E_tot"]
        results[name] = (abs(E[-1] - E[0]) / E[0], res.state)
    dE_g, s_g = results["global"]
    dE_on, s_on = results["on"]
    dE_off, _ = results["off"]
    assert dE_on < 5 * max(dE_g, 1e-4)
    assert dE_off > 10 * dE_on
    order = np.argsort(s_g.ids), np.argsort(s_on.ids)
    rho_g, rho_on = s_g.rho[order[0]], s_on.rho[order[1]]
    assert np.mean(np.abs(rho_on - rho_g)) / np.mean(rho_g) < 0.05


@pytest.mark.parametrize("backend", [pytest.param(b, marks=pytest.mark.slow) if b == "numpy" else b for b in BACKENDS])
def test_individual_steps_converge_with_cfl(backend):
    """Sod: with individual steps momentum and energy are conserved to the integrator's
    error, not round-off; the energy error falls with the CFL factor at second order
    (measured ratio over a halving ~4; the check asks > 2.5), and the density agrees with
    the global-step run's."""
    errs = []
    for cfl in (0.2, 0.1):
        sc = scenes.get_scene("sod", n=200, gamma=5 / 3)
        res = runner.run_scene(sc, runner.make_config(sc, cfl=cfl, timesteps="individual", backend=backend))
        E = res.record["E_tot"]
        errs.append(abs(E[-1] - E[0]) / E[0])
        glob = runner.run_scene(sc, runner.make_config(sc, cfl=cfl, backend=backend))
        assert np.mean(np.abs(res.state.rho - glob.state.rho)) < 0.01 * np.mean(glob.state.rho)
    assert errs[0] > 1e-9  # not conserved to round-off: the pair kicks are not simultaneous
    assert errs[0] / errs[1] > 2.5, errs


def test_resume_is_bit_for_bit_with_individual_steps(tmp_path):
    """A run resumed from its middle snapshot continues exactly as the uninterrupted one
    (every output is a synchronisation point of the timeline)."""
    sc = scenes.get_scene("sedov", dim=2, n=16, p0=1e-6, t_end=0.02)
    cfg = runner.make_config(sc, timesteps="individual", viscosity="cullen_dehnen", backend="numba")
    whole = runner.run_scene(sc, cfg, out_dir=tmp_path / "a", snapshots=2)
    runner.run_scene(sc, cfg, out_dir=tmp_path / "b", snapshots=2, t_end=0.02)
    (tmp_path / "b" / "snapshot_0002.hdf5").unlink()
    resumed = runner.run_scene(sc, cfg, out_dir=tmp_path / "b", snapshots=2, resume=True)
    for name in ("x", "v", "A", "h", "rho", "alpha"):
        assert np.array_equal(getattr(whole.state, name), getattr(resumed.state, name)), name


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("variant", ["entropy", "energy", "fixed_h", "prediction_sign"])
def test_compiled_prediction_is_the_numpy_one(variant, threads, monkeypatch):
    """Every particle's predicted v, A (or u), rho, h and f from the compiled pass equal the
    NumPy form's: v and Q bit for bit, rho, h and f (``x0 exp(g)``) to the last bit of
    ``exp`` (the compiled loop's libm and NumPy's round it apart, ~5% of values by one
    unit, which the product's own rounding can make two), the active ones' rho and f kept
    as they are; a NaN rate stays NaN."""
    from dataclasses import replace

    from reference import fast
    if not fast.available():
        pytest.skip("numba is not installed")
    monkeypatch.setattr(fast, "THREADED_MIN_PARTICLES", 0)
    sc = scenes.get_scene("sedov", dim=2, n=24, p0=1e-6, t_end=0.01)
    opts = {"formulation": "energy"} if variant == "energy" else {}
    cfg = replace(runner.make_config(sc, timesteps="individual", backend="numba", threads=threads, **opts),
                  fixed_h=variant == "fixed_h", fault=variant if variant == "prediction_sign" else None)
    sim = runner.make_simulation(sc, cfg)
    sim.run(0.003)
    line = Timeline(sim, sim.state.t, sim.state.t + 0.004)
    for _ in range(3):
        line.advance()
    line.lnrho_rate[7] = np.nan
    rng = np.random.default_rng(1)
    act = rng.random(sim.state.n) < 0.3
    t = line.time(line.T + (TICKS >> 6))
    compiled = line.predicted(t, act)
    monkeypatch.setattr(sim, "backend", "numpy")
    numpy_form = line.predicted(t, act)
    for name, a, b in zip(("v", "Q", "rho", "h", "f"), compiled, numpy_form):
        assert a.shape == b.shape, name
        if name in ("v", "Q"):
            assert np.array_equal(a, b), name
        else:
            finite = np.isfinite(b)
            assert np.array_equal(finite, np.isfinite(a)), name
            np.testing.assert_array_max_ulp(a[finite], b[finite], maxulp=2)
    assert np.isnan(compiled[2][7]) == (not act[7])
    assert np.array_equal(compiled[2][act], sim.state.rho[act]) and np.array_equal(compiled[4][act], sim.state.f[act])
    assert np.array_equal(compiled[3], sim.state.h) == (variant == "fixed_h")


@pytest.mark.parametrize("formulation", ["entropy", "energy"])
def test_a_particle_s_step_is_the_least_of_its_courant_acceleration_and_cooling_limits(formulation):
    """``dt_i = min(cfl h_i / v_sig_i, 0.5 sqrt(h_i / |a_i|))``, and ``0.5 u_i / |du_i/dt|``
    where the energy form cools a particle: each limit binds for the particle given the
    derivative that makes it the least, and the global step is the least of all."""
    sc = scenes.get_scene("sod", n=40)
    sim = runner.make_simulation(sc, runner.make_config(sc, backend="numpy", formulation=formulation))
    s, d = sim.state, sim.derivs
    courant = sim.config.cfl * s.h / d.v_sig
    np.testing.assert_allclose(sim.particle_timesteps(), np.minimum(courant, 0.5 * np.sqrt(
        s.h / np.maximum(np.linalg.norm(d.a, axis=1), 1e-300))), rtol=1e-14)
    pushed, cooled = 7, 11  # an acceleration, and a cooling, that set these two particles' steps
    d.a[pushed] = 0.0
    d.a[pushed, 0] = 100.0 * s.h[pushed] / courant[pushed] ** 2  # limit: courant / 20
    d.du_dt[cooled] = -s.u[cooled] / (0.1 * courant[cooled])  # limit: courant / 20
    dt = sim.particle_timesteps()
    np.testing.assert_allclose(dt[pushed], 0.05 * courant[pushed], rtol=1e-12)
    np.testing.assert_allclose(dt[cooled], 0.05 * courant[cooled] if formulation == "energy" else
                               min(courant[cooled], 0.5 * np.sqrt(s.h[cooled] / np.linalg.norm(d.a[cooled]))),
                               rtol=1e-12)
    others = np.setdiff1d(np.arange(s.n), [pushed, cooled])
    assert np.all(dt[others] <= courant[others] * (1 + 1e-15))
    assert sim.timestep() == dt.min()
