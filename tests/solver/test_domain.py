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
