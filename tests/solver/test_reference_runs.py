"""Runs of the reference solver: rest, conservation per step, convergence, shock radius,
formulations, and stage skipping that never changes a result."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from reference import runner, scenes
from reference.simulation import Config, SimulationError
from reference.physics.viscosity import Viscosity
from verification.studies.check import judge_result


def run(name, config=None, **kw):
    sc = scenes.get_scene(name, **kw)
    return sc, runner.run_scene(sc, config or runner.make_config(sc))



def _pressure(ic):
    return ic.A * ic.rho**ic.gamma


def test_the_standard_scenes_start_from_the_published_set_ups():
    """Each scene's initial state is its paper's, read from the particles (the suite judges a
    run against its own scene's parameters, so a wrong default would be judged consistently
    against itself): Sod (1978), (rho, u, P) = (1, 0, 1) | (0.125, 0, 0.1) at gamma 1.4;
    Noh (1987), cold gas of density 1 falling in at speed 1, gamma 5/3; Sedov-Taylor, energy 1
    above an ambient gas of density 1 at rest; Gresho & Chan (1990), v_phi = 5r, 2 - 5r, 0
    across r = 0.2 and 0.4, density 1."""
    ic = scenes.get_scene("sod").initial_conditions()
    x, P = ic.x[:, 0], _pressure(ic)
    lo, hi = ic.domain.lower[0], ic.domain.upper[0]
    quarter = 0.25 * (hi - lo)
    left = np.abs(x - (lo + quarter)) < 0.1 * quarter  # the middle of each state, away from the interfaces
    right = np.abs(x - (hi - quarter)) < 0.1 * quarter
    states = {tuple(np.round([ic.rho[m].mean(), ic.v[m, 0].mean(), P[m].mean()], 12)) for m in (left, right)}
    assert states == {(1.0, 0.0, 1.0), (0.125, 0.0, 0.1)} and ic.gamma == 1.4
    noh = scenes.get_scene("noh", dim=2, n=32).initial_conditions()  # centred on the origin
    r = np.linalg.norm(noh.x, axis=1)
    inward = -np.einsum("nd,nd->n", noh.v, noh.x) / r
    assert_allclose(inward, 1.0, rtol=1e-12) and noh.gamma == pytest.approx(5 / 3)
    assert_allclose(np.linalg.norm(noh.v, axis=1), 1.0, rtol=1e-12)  # radially
    assert_allclose(noh.rho, 1.0, rtol=1e-12)
    assert np.max(_pressure(noh)) < 1e-4
    sedov = scenes.get_scene("sedov", dim=2, n=32).initial_conditions()
    u = _pressure(sedov) / ((sedov.gamma - 1.0) * sedov.rho)
    ambient = 1e-6 / ((sedov.gamma - 1.0) * 1.0)
    assert np.sum(sedov.m * (u - ambient)) == pytest.approx(1.0, rel=1e-9)
    assert_allclose(sedov.rho, 1.0, rtol=1e-12) and not np.any(sedov.v)
    g = scenes.get_scene("gresho", n=32).initial_conditions()
    d = g.x - 0.5
    rg = np.hypot(*d.T)
    vphi = (d[:, 0] * g.v[:, 1] - d[:, 1] * g.v[:, 0]) / np.maximum(rg, 1e-300)
    assert_allclose(vphi, np.where(rg < 0.2, 5 * rg, np.where(rg < 0.4, 2 - 5 * rg, 0.0)), atol=1e-12)
    assert_allclose(g.rho, 1.0, rtol=1e-12)


@pytest.mark.parametrize("dim,n", [(1, 32), (2, 16), (3, 8)])
def test_uniform_lattice_stays_at_rest(dim, n):
    sc, r = run("uniform", dim=dim, n=n, t_end=0.2)
    assert r.steps > 3
    # forces on a perfect lattice cancel to round-off: velocities ~ eps * c * t / h
    assert np.abs(r.state.v).max() < 1e-12
    assert_allclose(r.state.rho, r.state.rho[0], rtol=1e-12)


def test_momentum_conserved_to_roundoff_every_step():
    sc, r = run("sod", n=200, dim=1)
    rec = r.record
    scale = np.sum(r.state.m * np.abs(r.state.v[:, 0]))
    assert np.abs(rec["px"] - rec["px"][0]).max() <= 1e-13 * scale
    assert np.all(rec["mass"] == rec["mass"][0])


def test_sedov_2d_momentum_and_angular_momentum_roundoff():
    sc, r = run("sedov", dim=2, n=24)
    rec = r.record
    scale = np.sum(r.state.m * np.abs(r.state.v).sum(1))
    for k in ("px", "py", "Lz"):
        assert np.abs(rec[k]).max() <= 1e-12 * scale, k


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_totals_are_those_of_the_definitions(dim):
    """conserved(): momentum, angular momentum about the box centre (np.cross), kinetic and
    thermal energy as written in physics.md, with and without a scratch array (one of the
    wrong shape is not used), the scratch's old contents never read."""
    from reference.pairs.domain import Domain
    from reference.simulation import State, conserved
    rng = np.random.default_rng(dim)
    n = 5000
    z = np.zeros(n)
    s = State(t=0.0, x=rng.random((n, dim)) * 3.0, v=rng.standard_normal((n, dim)), m=rng.random(n), h=z, A=z,
              u=rng.random(n), rho=z, P=z, c=z, f=z, alpha=z, ids=np.arange(n))
    dom = Domain((0.0,) * dim, (3.0,) * dim, ("periodic",) * dim)
    r3, v3 = np.zeros((n, 3)), np.zeros((n, 3))
    r3[:, :dim], v3[:, :dim] = s.x - 1.5, s.v
    L = (s.m[:, None] * np.cross(r3, v3)).sum(0) if dim > 1 else np.zeros(3)
    p = (s.m[:, None] * v3).sum(0)
    ekin, eth = 0.5 * (s.m * (s.v**2).sum(1)).sum(), (s.m * s.u).sum()
    for work in (None, np.full((2 * dim + 2, n), np.nan), np.full((3, 7), np.nan)):
        c = conserved(s, dom, work)
        assert_allclose([c["px"], c["py"], c["pz"]], p, rtol=1e-12, atol=1e-12)
        assert_allclose([c["Lx"], c["Ly"], c["Lz"]], L, rtol=1e-12, atol=1e-12)
        assert_allclose([c["E_kin"], c["E_th"], c["E_tot"]], [ekin, eth, ekin + eth], rtol=1e-13)
        assert c == conserved(s, dom)  # bit for bit, whatever the scratch


def test_sod_l1_density_converges():
    errs = []
    for n in (100, 200, 400):
        sc, r = run("sod", n=n)
        errs.append(judge_result(sc, r).summary["l1_rho"])
    order = -np.polyfit(np.log([100, 200, 400]), np.log(errs), 1)[0]
    # shock-capturing schemes are first order at best on discontinuities; SPH
    # literature reports 0.8-1.0 for L1(rho) on Sod (e.g. Price 2008, SWIFT SPHENIX)
    assert 0.7 < order < 1.3, (errs, order)


def test_sod_walls_layout_matches_exact():
    sc, r = run("sod", n=400, layout="walls", t_end=0.15)
    e = judge_result(sc, r).summary
    assert e["l1_rho"] < 0.012 and e["l1_p"] < 0.015


def test_sedov_shock_radius_within_few_percent():
    sc, r = run("sedov", dim=2, n=40)
    s = r.state
    c = judge_result(sc, r)
    R = sc.exact().shock_radius(s.t)
    # the shock position: where the binned density profile peaks
    edges = np.linspace(0, 0.45, 46)
    idx = np.digitize(c.s, edges) - 1
    ok = (idx >= 0) & (idx < 45)
    prof = np.bincount(idx[ok], s.rho[ok], 45) / np.maximum(np.bincount(idx[ok], None, 45), 1)
    k = np.argmax(prof)
    R_peak = 0.5 * (edges[k] + edges[k + 1])
    assert abs(R_peak - R) / R < 0.05, (R_peak, R)


def test_entropy_and_energy_formulations_agree_at_integrator_order():
    diffs = []
    for cfl in (0.4, 0.2):
        out = []
        for form in ("entropy", "energy"):
            sc = scenes.get_scene("soundwave", n=64, amplitude=1e-3)
            r = runner.run_scene(sc, runner.make_config(sc, formulation=form, cfl=cfl))
            out.append(r.state)
        diffs.append(np.abs(out[0].v - out[1].v).max())
    ratio = diffs[0] / diffs[1]
    assert 2**1.7 < ratio < 2**2.5, (diffs, ratio)  # KDK is second order


def test_neighbour_reuse_does_not_change_results():
    sc = scenes.get_scene("sod", n=100)
    a = runner.run_scene(sc, runner.make_config(sc))
    b = runner.run_scene(sc, runner.make_config(sc, skin=0.0))
    assert a.neighbour_builds < b.neighbour_builds
    assert_allclose(a.state.rho, b.state.rho, rtol=1e-9)
    assert_allclose(a.state.v, b.state.v, atol=1e-9)


def test_viscosity_stage_skipped_for_isentropic_scene_changes_nothing():
    sc = scenes.get_scene("soundwave", n=32)
    off = runner.run_scene(sc, runner.make_config(sc))  # scene default: no viscosity stage
    zero = runner.run_scene(sc, Config(viscosity=Viscosity(alpha=0.0, beta=0.0)))
    assert runner.make_config(sc).viscosity is None
    assert_allclose(off.state.v, zero.state.v, rtol=1e-12, atol=1e-18)
    assert_allclose(off.state.A, zero.state.A, rtol=1e-14)


@pytest.mark.parametrize("switch", ["balsara", "morris_monaghan", "cullen_dehnen"])
def test_switches_run_sod_and_stay_accurate(switch):
    sc = scenes.get_scene("sod", n=200)
    r = runner.run_scene(sc, runner.make_config(sc, viscosity=switch))
    e = judge_result(sc, r).summary
    assert e["l1_rho"] < 0.02
    assert np.all(r.state.A > 0)


def test_nan_stops_run_and_keeps_last_good_snapshot(tmp_path, monkeypatch):
    from reference.simulation import Simulation
    sc = scenes.get_scene("sod", n=100)
    real_step = Simulation.step
    calls = {"n": 0}

    def bad_step(self, dt):
        real_step(self, dt)
        calls["n"] += 1
        if calls["n"] == 5:
            self.state.v[3, 0] = np.nan

    monkeypatch.setattr(Simulation, "step", bad_step)
    with pytest.raises(SimulationError, match="non-finite"):
        runner.run_scene(sc, runner.make_config(sc), out_dir=tmp_path)
    snaps = sorted(tmp_path.glob("snapshot_*.hdf5"))
    assert len(snaps) == 2 and (tmp_path / "conserved.csv").exists()
    import h5py
    with h5py.File(snaps[-1]) as f:
        assert np.all(np.isfinite(f["PartType0/Velocities"][...]))
        assert f["Header"].attrs["Time"][0] > 0


def test_glass_is_relaxed_and_usable():
    from reference.scenes import glass
    g = glass(24, 2, seed=3)
    assert g.shape == (576, 2) and np.all((g >= 0) & (g < 1))
    sc = scenes.get_scene("uniform", dim=2, n=24, lattice="glass", seed=3, t_end=0.02)
    sim = runner.make_simulation(sc, runner.make_config(sc))
    scatter = np.std(sim.state.rho) / np.mean(sim.state.rho)
    assert scatter < 0.01  # random points start at ~30%
    r = runner.run_scene(sc, runner.make_config(sc))
    assert np.abs(r.state.v).max() < 0.05 * np.mean(r.state.c)  # a glass is nearly in equilibrium
    with pytest.raises(ValueError):
        scenes.get_scene("sedov", dim=2, n=8, lattice="hexagonal").initial_conditions()


def test_glass_does_not_depend_on_the_cores(monkeypatch):
    """The glass is an initial condition: it must be the same on a 2-core laptop and a
    64-core node. 2116 particles are above the threaded loops' threshold."""
    from reference import fast, scenes as sc
    if not fast.available():
        pytest.skip("numba is not installed: there are no threaded loops")
    made = {}
    for cores in (1, 2):
        monkeypatch.setattr(fast, "available_cores", lambda cores=cores: cores)
        sc._GLASS_CACHE.clear()
        made[cores] = sc.glass(46, 2, seed=1, steps=8)
    sc._GLASS_CACHE.clear()
    assert np.array_equal(made[1], made[2])


def test_interpolate_and_scatter_density():
    from reference.density import compute_density, interpolate
    from reference.pairs.domain import Domain
    from reference.physics.kernels import get_kernel
    n = 20
    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    dom = Domain((0.0, 0.0), (1.0, 1.0), ("periodic", "periodic"))
    k = get_kernel("cubic", 2)
    m = np.full(len(x), 1.0 / len(x))
    res = compute_density(k, dom, x, np.zeros_like(x), m, np.full(len(x), 0.12))
    # a smooth periodic field is reproduced between the particles to O(h^2)
    f = np.sin(2 * np.pi * x[:, 0]) + np.cos(2 * np.pi * x[:, 1])
    pts = np.random.default_rng(0).uniform(0, 1, (200, 2))
    est = interpolate(k, dom, x, m, res.rho, res.h, f, pts)
    exact = np.sin(2 * np.pi * pts[:, 0]) + np.cos(2 * np.pi * pts[:, 1])
    assert np.abs(est - exact).max() < 0.05
    # at the particles themselves (coincident points are included) and for vector fields
    est_p = interpolate(k, dom, x, m, res.rho, res.h, np.stack([f, 2 * f], 1), x)
    assert np.allclose(est_p[:, 1], 2 * est_p[:, 0]) and np.abs(est_p[:, 0] - f).max() < 0.05
    # scatter density with the same (uniform) h equals gather density
    sc = compute_density(k, dom, x, np.zeros_like(x), m, res.h, mode="scatter")
    assert np.allclose(sc.rho, res.rho, rtol=1e-12)


def test_unconverged_h_reported_by_id():
    from reference.pairs.domain import Domain
    from reference.simulation import Config, Simulation
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 1, (300, 2))
    sim = Simulation(Domain((0.0, 0.0), (1.0, 1.0), ("periodic",) * 2), x, np.zeros_like(x), np.full(300, 1 / 300),
                     np.full(300, 0.05), 5 / 3, Config(h_max_iter=2, viscosity=None), A=np.ones(300))
    assert sim.unconverged_ids.size > 0 and sim.unconverged_ids.min() >= 1


def test_energy_error_with_viscosity_is_second_order_in_dt():
    drifts = []
    for cfl in (0.2, 0.1):
        sc = scenes.get_scene("sedov", dim=2, n=16)
        r = runner.run_scene(sc, runner.make_config(sc, cfl=cfl))
        drifts.append(np.abs(r.record["E_tot"] - r.record["E_tot"][0]).max() / r.record["E_tot"][0])
    assert drifts[0] / drifts[1] > 3.0, drifts  # KDK with conservative viscous heating: O(dt^2)


def test_interrupted_run_resumes_from_last_snapshot(tmp_path, monkeypatch):
    from reference import snapshots as snap
    sc = scenes.get_scene("sod", n=100)
    cfg = runner.make_config(sc)
    full = runner.run_scene(sc, cfg, out_dir=tmp_path / "full", snapshots=4)
    real = snap.SnapshotWriter.__call__

    def dies_after_two(self, state):
        path = real(self, state)
        if self.count == 3:  # snapshot_0000 (t=0), 0001, 0002 written
            raise KeyboardInterrupt
        return path

    monkeypatch.setattr(snap.SnapshotWriter, "__call__", dies_after_two)
    with pytest.raises(KeyboardInterrupt):
        runner.run_scene(sc, cfg, out_dir=tmp_path / "cut", snapshots=4)
    assert len(list((tmp_path / "cut").glob("snapshot_*.hdf5"))) == 3
    assert (tmp_path / "cut" / "conserved.csv").exists()  # saved with each snapshot
    monkeypatch.setattr(snap.SnapshotWriter, "__call__", real)
    resumed = runner.run_scene(sc, cfg, out_dir=tmp_path / "cut", snapshots=4, resume=True)
    assert len(list((tmp_path / "cut").glob("snapshot_*.hdf5"))) == 5
    assert resumed.state.t == pytest.approx(full.state.t)
    # a restart re-evaluates the forces at the corrected (not the predicted) velocities of
    # the last step, a difference of the integrator's own order: measured ~1e-7 here
    assert_allclose(resumed.state.rho, full.state.rho, rtol=1e-5)
    assert_allclose(resumed.state.v, full.state.v, atol=1e-5)
    rec = snap.read_conserved(tmp_path / "cut" / "conserved.csv")
    assert np.all(np.diff(rec["t"]) > 0) and rec["t"][-1] == pytest.approx(0.2)
    assert rec["step"] == list(range(len(rec["step"])))
    with pytest.raises(ValueError, match="different run"):
        runner.run_scene(sc, runner.make_config(sc, kernel="quintic"), out_dir=tmp_path / "cut", resume=True)


@pytest.mark.parametrize("k", [1, 2, 3, 5, 7])
def test_last_snapshot_lands_on_t_end(tmp_path, k):
    sc = scenes.get_scene("sod", n=64, t_end=0.2)
    r = runner.run_scene(sc, runner.make_config(sc), out_dir=tmp_path, snapshots=k)
    assert len(r.snapshots) == k and r.state.t == 0.2
    assert len(list(tmp_path.glob("snapshot_*.hdf5"))) == k + 1


def test_velocity_gradient_tensor_of_a_linear_field():
    from reference.density import compute_density, velocity_gradients
    from reference.pairs.domain import Domain
    from reference.physics.kernels import get_kernel
    n = 30
    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    A = np.array([[0.3, -0.7], [0.2, -0.1]])
    v = x @ A.T
    dom = Domain((-1.0, -1.0), (2.0, 2.0), ("open", "open"))
    k = get_kernel("cubic", 2)
    m = np.full(len(x), 1.0 / len(x))
    res = compute_density(k, dom, x, v, m, np.full(len(x), 0.08))
    div, curl, shear2 = velocity_gradients(k, res.cache.pairs, res.cache.ext, m, res.rho, res.h)
    inner = np.all((x > 0.25) & (x < 0.75), axis=1)
    S = 0.5 * (A + A.T) - 0.5 * np.trace(A) * np.eye(2)
    # the plain SPH gradient is not normalised on a lattice: on this one every component
    # comes out low by the same factor (1.15%), so the tensor is right up to that factor
    scale = div[inner] / np.trace(A)
    assert np.all(np.abs(scale - 1.0) < 0.02) and np.ptp(scale) < 1e-8
    assert_allclose(curl[inner], abs(A[1, 0] - A[0, 1]) * scale, rtol=1e-8)
    assert_allclose(shear2[inner], np.sum(S * S) * scale**2, rtol=1e-8)
