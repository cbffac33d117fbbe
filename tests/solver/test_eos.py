"""The ideal gas by hand (physics.md sec. 3): ``P = (gamma - 1) rho u = A rho^gamma``,
``c^2 = gamma P / rho``. A thermal energy from the entropy off by a constant factor leaves
the entropy form's dynamics alone (they read A and P) and so passed the property checks."""
import numpy as np
import pytest

from reference import runner, scenes
from reference.physics import eos
from reference.simulation import Config

RHO = np.array([0.125, 1.0, 3.7])
P = np.array([0.1, 1.0, 12.5])


@pytest.mark.parametrize("gamma", [1.4, 5.0 / 3.0, 2.0])
def test_every_conversion_against_the_ideal_gas(gamma):
    u = P / ((gamma - 1.0) * RHO)
    A = P / RHO**gamma
    assert eos.pressure_from_entropy(A, RHO, gamma) == pytest.approx(P, rel=1e-14)
    assert eos.pressure_from_energy(u, RHO, gamma) == pytest.approx(P, rel=1e-14)
    assert eos.energy_from_entropy(A, RHO, gamma) == pytest.approx(u, rel=1e-14)
    assert eos.entropy_from_energy(u, RHO, gamma) == pytest.approx(A, rel=1e-14)
    assert eos.sound_speed(P, RHO, gamma) == pytest.approx(np.sqrt(gamma * P / RHO), rel=1e-14)
    pw = eos.powers(RHO, gamma)  # passed back by a second evaluation at the same density: the same bits
    for convert, q in ((eos.pressure_from_entropy, A), (eos.energy_from_entropy, A), (eos.entropy_from_energy, u)):
        assert np.array_equal(convert(q, RHO, gamma, pw), convert(q, RHO, gamma))


@pytest.mark.parametrize("formulation", ["entropy", "energy"])
def test_a_running_state_is_an_ideal_gas(formulation):
    """After a few steps of Sod, each particle's u, A, P and c obey the ideal gas, and the
    thermal energy the run records is sum m u of that u."""
    sc = scenes.get_scene("sod", n=64, t_end=0.02)
    sim = runner.make_simulation(sc, Config(formulation=formulation, backend="numpy"))
    res = sim.run(0.02)
    s, g = sim.state, sc.gamma
    assert s.P == pytest.approx((g - 1.0) * s.rho * s.u, rel=1e-12)
    assert s.P == pytest.approx(s.A * s.rho**g, rel=1e-12)
    assert s.c == pytest.approx(np.sqrt(g * s.P / s.rho), rel=1e-12)
    assert res.record["E_th"][-1] == pytest.approx(float(np.sum(s.m * s.u)), rel=1e-12)


def test_the_continuity_equations_h_guess_saves_density_passes():
    """Each step's h iteration starts from ``dh/dt = -(h / (nu rho)) d rho/dt``: the same
    converged h either way (to the tolerance), so only the count of density passes shows a
    guess of the wrong sign (measured: Sod 100 3.06 passes a step against 4.08 without the
    guess; Sedov 2-D 16^2 3.29 against 4.62)."""
    for name, kw in (("sod", dict(n=100)), ("sedov", dict(n=16, dim=2))):
        sc = scenes.get_scene(name, **kw)
        passes = {}
        for guess in (True, False):
            sim = runner.make_simulation(sc, Config(predict_h=guess, backend="numpy", timesteps="global"))
            res = sim.run(runner.end_time(sc))
            passes[guess] = sim.h_iterations / res.steps
        assert passes[True] < 0.8 * passes[False], (name, passes)
