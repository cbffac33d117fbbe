"""The integration properties through an adapter's own ``step`` (issue 24): the energy
error's order in dt, reversibility and the declared Courant step, passed by the reference
behind ``step`` in both backends and both time-step modes, and failed by seeded bugs that
only they catch (the derivatives of each broken variant are the reference's own)."""
import pytest

from verification.adapters import broken
from verification.adapters.protocol import AdapterError, ReferenceIndividual, ReferenceStepper, call_step
from verification.checks.properties import INTEGRATION_PROPERTIES, check_property

STEP = ("step_energy_convergence", "step_reversibility", "step_timestep")


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("name", STEP)
def test_reference_stepper_passes(name, dim, backend):
    res = check_property(ReferenceStepper(backend=backend), name, dim)
    assert res.passed, res.message
    assert "not applicable" not in res.message, res.message  # the ladder binds: measured, not skipped


def test_reference_stepper_passes_in_3d():
    for name in STEP:
        res = check_property(ReferenceStepper(backend="numba"), name, 3)
        assert res.passed and "not applicable" not in res.message, (name, res.message)


def test_individual_steps_pass_the_energy_order():
    """Individual steps through ``step`` (a whole interval a call): the energy error falls
    at second order; reversibility and the per-step Courant bound do not apply (stated)."""
    code = ReferenceIndividual(backend="numba")
    res = check_property(code, "step_energy_convergence", 2)
    assert res.passed and "order" in res.message, res.message
    for name in ("step_reversibility", "step_timestep"):
        res = check_property(code, name, 2)
        assert res.passed and "not applicable" in res.message, res.message


def test_a_step_from_the_sound_speed_alone_is_caught_by_the_courant_check_only():
    code = broken.step_sound_speed()
    res = check_property(code, "step_timestep", 1)
    assert not res.passed and res.worst > 0.5, res.message  # about twice the declared step
    assert check_property(code, "step_energy_convergence", 1).passed


def test_a_first_order_integrator_is_caught():
    code = broken.step_first_order()
    res = check_property(code, "step_energy_convergence", 1)
    assert not res.passed and res.worst < 1.2, res.message  # measured order ~0.96
    res = check_property(code, "step_reversibility", 1)
    assert not res.passed, res.message


def test_a_signal_speed_of_the_wrong_index_is_caught_in_the_time_step():
    """The sound speed of gamma = 5/3 whatever the gas's: at gamma = 2 the step is 1.095x
    the declared Courant step (sqrt(6/5))."""
    res = check_property(ReferenceStepper(fault="signal_gamma"), "step_timestep", 1)
    assert not res.passed and abs(res.worst - (1.2**0.5 - 1)) < 0.01, res.message


def test_codes_without_step_are_not_judged_on_it():
    from verification.adapters.protocol import ReferenceCode

    for name in STEP:
        res = check_property(ReferenceCode(), name, 1)
        assert res.passed and "not applicable" in res.message
    assert set(STEP) <= set(INTEGRATION_PROPERTIES)


def test_a_step_returning_garbage_is_an_adapter_error():
    import numpy as np

    class Bad(ReferenceStepper):
        def step(self, *a, **kw):
            out = super().step(*a, **kw)
            out.dt = 2 * kw["dt_max"]
            return out

    x = np.linspace(0, 1, 16, endpoint=False)[:, None]
    with pytest.raises(AdapterError, match="dt"):
        call_step(Bad(), x, np.zeros_like(x), np.full(16, 1 / 16), np.ones(16), np.full(16, 0.15), np.ones(1),
                  gamma=1.4, viscous=False, t=0.0, dt_max=1e-3)
    assert check_property(Bad(), "step_energy_convergence", 1).passed is False
