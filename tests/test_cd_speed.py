"""The Cullen-Dehnen switch's alpha_loc with the signal speed (the paper's) or the sound
speed (Phantom's): in a cold strong compression only the latter reaches alpha_max, which is
why the signal-speed form leaves Noh 2-D under-viscous (a failing full-tier row)."""
import numpy as np
import pytest

from reference import runner, scenes
from reference.viscosity import Viscosity


def _alpha(cd_speed):
    visc = Viscosity(switch="cullen_dehnen", cd_speed=cd_speed)
    one = np.ones(1)
    # cold gas (c ~ 0) compressing ever faster: div v -1 -> -10 over 0.01, approach speed 1
    return visc.evolve_alpha(0.1 * one, 0.01, -10.0 * one, 0.0 * one, 1e-3 * one, 0.05 * one, 2.0 * one,
                             -1.0 * one, 0.01 * one)[0]


def test_signal_speed_keeps_alpha_low_in_a_cold_shock():
    h2A = 0.05**2 * 900.0
    assert _alpha("signal") == pytest.approx(h2A / (4.0 + h2A), rel=1e-12)   # 0.36
    assert _alpha("sound") == pytest.approx(1.0, abs=1e-6)


def test_bad_speed_is_refused():
    with pytest.raises(ValueError, match="cd_speed"):
        Viscosity(switch="cullen_dehnen", cd_speed="light")


@pytest.mark.slow
def test_sound_speed_form_converges_on_noh2d():
    from verification.checks.errors import scene_errors

    l1 = {}
    for form in ("signal", "sound"):
        sc = scenes.get_scene("noh", dim=2, n=24)
        s = runner.run_scene(sc, runner.make_config(sc, viscosity="cullen_dehnen", cd_speed=form)).state
        l1[form] = scene_errors(sc, s, comparison=sc.compare(s.x, s.v, s.t))["l1_u"]
    assert l1["sound"] < 0.6 * l1["signal"]   # measured 0.156 against 0.361
