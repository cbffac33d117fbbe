"""Artificial conduction (Price 2008) and the square test (Saitoh & Makino 2013)."""
import numpy as np
import pytest

from reference import fast, runner, scenes
from verification.problems.square import square_measures as _measures


def _sim(scene, conduction, backend="numpy", **kw):
    cfg = runner.make_config(scene, conduction=conduction, backend=backend, **kw)
    return runner.make_simulation(scene, cfg)


@pytest.mark.skipif(not fast.available(), reason="numba is not importable here")
@pytest.mark.parametrize("scene,kw", [
    (scenes.get_scene("sod", n=80, layout="walls"), {}),
    (scenes.get_scene("sod", n=60), {"formulation": "energy", "viscosity": "balsara"}),
    (scenes.get_scene("square", n=16), {"viscosity": "off"}),
])
def test_compiled_conduction_matches_numpy(scene, kw):
    ref, fst = _sim(scene, 1.0, "numpy", **kw), _sim(scene, 1.0, "numba", **kw)
    for name in ("du_dt", "du_dt_visc", "dA_dt"):
        a, b = getattr(ref.derivs, name), getattr(fst.derivs, name)
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(a)), name


def test_conduction_conserves_energy_and_heats_the_cold_side():
    """On the square's initial state (the contact's pressure blip gives v_u > 0): the
    conduction term sums to zero in sum m du/dt to round-off, heats the square (low u)
    and cools the gas around it (high u)."""
    sc = scenes.get_scene("square", n=16)
    on, off = _sim(sc, 1.0, viscosity="off"), _sim(sc, 0.0, viscosity="off")
    m = on.state.m
    d = on.derivs.du_dt - off.derivs.du_dt
    assert np.max(np.abs(d)) > 0
    assert abs(np.sum(m * d)) <= 1e-13 * np.sum(m * np.abs(d))
    inner = sc.inside(on.state.x, 0.0)
    assert np.sum((m * d)[inner]) > 0 > np.sum((m * d)[~inner])
    assert np.all(on.state.u[inner] < on.state.u[~inner].min())  # the square is the cold side


def test_conduction_removes_the_contact_blip():
    """Sod (n = 200): the pressure blip at the contact falls from 0.19 to 0.04 with
    conduction (measured); the check asks for half."""
    from verification.studies.check import judge_result

    sc = scenes.get_scene("sod", n=200)
    blips = [judge_result(sc, runner.run_scene(sc, runner.make_config(sc, conduction=a))).summary["contact_blip"]
             for a in (0.0, 1.0)]
    assert blips[0] > 0.1 and blips[1] < 0.5 * blips[0], blips


def square_measures(scene, x, P, ids, t):
    return _measures(scene.inside(x, t), P, scene.p0, np.asarray(ids) <= scene.n_inner)


def test_square_measures():
    """The initial square: no misplaced particle; a shifted copy is found deformed; the
    test's pressure blip at t = 0 is the smoothed density against the sharp entropy."""
    sc = scenes.get_scene("square", n=16)
    ic = sc.initial_conditions()
    assert sc.n_inner == int(np.sum(sc.inside(ic.x, 0.0))) == int(np.sum(sc.inside(ic.x[: sc.n_inner], 0.0)))
    ids = np.arange(1, len(ic.x) + 1)
    P0 = np.full(len(ic.x), sc.p0)
    assert square_measures(sc, ic.x, P0, ids, 0.0) == {"pressure_blip": 0.0, "deformation": 0.0}
    moved = np.mod(ic.x + [0.1, 0.0], 1.0)  # a fifth of the square leaves, 0.05 n^2 outer particles enter
    assert square_measures(sc, moved, P0, ids, 0.0)["deformation"] == pytest.approx(0.25, abs=0.02)
    sim = _sim(sc, 0.0, viscosity="off")
    assert square_measures(sc, sim.state.x, sim.state.P, sim.state.ids, 0.0)["pressure_blip"] > 0.5
    # carried with the flow: a moving square is where it should be
    fast_sq = scenes.get_scene("square", n=16, velocity=1.0)
    assert square_measures(fast_sq, np.mod(ic.x + 0.3, 1.0), P0, ids, 0.3)["deformation"] == 0.0


def test_square_rejects_bad_parameters():
    for kw in ({"rho_in": 3.0}, {"n": 10}, {"dim": 3}):
        with pytest.raises(ValueError):
            scenes.get_scene("square", **kw)
