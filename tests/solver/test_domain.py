"""Walls and periodic boxes by hand: what a particle that crossed a wall becomes, and
the ghosts a wall lends its neighbours (the runs' wall tests see few crossings)."""
import numpy as np
import pytest

from reference.pairs.domain import Domain


def test_a_particle_that_crossed_a_wall_is_reflected_with_its_velocity():
    dom = Domain((0.0, 0.0), (1.0, 1.0), ("wall", "periodic"))
    x = np.array([[-0.1, 0.5], [1.2, 0.3], [0.5, 0.5]])
    v = np.array([[-1.0, 0.2], [2.0, -0.1], [0.3, 0.4]])
    a = np.array([[-5.0, 1.0], [3.0, 2.0], [1.0, 1.0]])
    dom.reflect(x, v, a)
    assert np.array_equal(x, [[0.1, 0.5], [0.8, 0.3], [0.5, 0.5]])
    assert np.array_equal(v, [[1.0, 0.2], [-2.0, -0.1], [0.3, 0.4]])   # the normal component reversed
    assert np.array_equal(a, [[5.0, 1.0], [-3.0, 2.0], [1.0, 1.0]])


def test_a_walls_ghosts_mirror_position_and_normal_velocity():
    dom = Domain((0.0,), (1.0,), ("wall",))
    x = np.array([[0.05], [0.5], [0.97]])
    v = np.array([[-0.4], [1.0], [0.25]])
    ext = dom.extend(x, v, np.full(3, 0.1))
    assert ext.n_real == 3 and ext.n_ghost == 2
    assert np.allclose(ext.x[3:, 0], [-0.05, 1.03]) and np.array_equal(ext.parent[3:], [0, 2])
    assert np.array_equal(ext.v[3:, 0], [0.4, -0.25])      # approaching the wall as the parent does
    assert np.array_equal(ext.x[:3], x) and np.array_equal(ext.v[:3], v)


def test_periodic_wrap_moves_only_the_particles_outside():
    dom = Domain((0.0,), (2.0,), ("periodic",))
    x = np.array([[-0.5], [0.3], [2.0], [4.7]])
    dom.wrap(x)
    assert x[:, 0] == pytest.approx([1.5, 0.3, 0.0, 0.7], abs=1e-15)


def test_a_periodic_box_away_from_the_origin_wraps_into_itself():
    """Boxes from ``run --ic`` files may start anywhere (SWIFT's BoxLower); every scene's
    starts at 0, where a wrap that forgot the lower corner is right by accident."""
    dom = Domain((-0.5, 1.0), (0.5, 3.0), ("periodic", "periodic"))
    x = np.array([[-0.7, 0.5], [0.2, 1.5], [0.5, 3.0], [1.6, -2.5]])
    dom.wrap(x)
    assert x == pytest.approx(np.array([[0.3, 2.5], [0.2, 1.5], [-0.5, 1.0], [-0.4, 1.5]]), abs=1e-15)
    assert np.all(x >= dom.lower) and np.all(x < dom.upper)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_a_run_in_a_translated_periodic_box_is_the_same_run(backend):
    """The same gas in ``[-0.5, 0.5)^2`` as in ``[0, 1)^2``, particles leaving through the
    sides: positions (less the shift, minimum image), velocities and densities agree to
    round-off after the steps (the wrap, the minimum image and the search each see the
    box's lower corner)."""
    from reference import scenes
    from reference.simulation import Config, Simulation

    ic = scenes.get_scene("uniform", dim=2, n=16, perturb=0.1).initial_conditions()
    rng = np.random.default_rng(3)
    v = 0.5 + 0.3 * rng.standard_normal(ic.x.shape)  # a drift: particles cross the box's sides
    runs = []
    for shift in (0.0, -0.5):
        dom = Domain((shift, shift), (1.0 + shift, 1.0 + shift), ("periodic", "periodic"))
        x = ic.x + shift
        sim = Simulation(dom, x, v.copy(), ic.m, ic.h, ic.gamma, Config(backend=backend), A=ic.A)
        for _ in range(30):
            sim.step(sim.timestep())
        runs.append(sim.state)
    a, b = runs
    assert np.any(np.abs(a.x - ic.x) > 0.05)  # it moved
    d = (b.x + 0.5) - a.x
    d -= np.rint(d)
    assert np.abs(d).max() < 1e-12
    assert np.allclose(b.v, a.v, rtol=1e-11, atol=1e-12) and np.allclose(b.rho, a.rho, rtol=1e-11)
