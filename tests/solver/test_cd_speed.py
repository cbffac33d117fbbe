"""The Cullen-Dehnen switch's alpha_loc with the paper's signal speed (the default), the
viscosity's (twice it) or the sound speed (Phantom's, SWIFT's): in a cold strong compression
only the last reaches alpha_max, which is why the signal-speed forms leave Noh 2-D
under-viscous."""
import numpy as np
import pytest

from reference import runner, scenes
from reference.physics.viscosity import Viscosity


def _alpha(cd_speed):
    visc = Viscosity(switch="cullen_dehnen", cd_speed=cd_speed)
    one = np.ones(1)
    # cold gas (c ~ 0) compressing ever faster: div v -1 -> -10 over 0.01, approach speed 1
    return visc.evolve_alpha(0.1 * one, 0.01, -10.0 * one, 0.0 * one, 1e-3 * one, 0.05 * one, 2.0 * one,
                             -1.0 * one, 0.01 * one)[0]


def test_signal_speed_keeps_alpha_low_in_a_cold_shock():
    h2A = 0.05**2 * 900.0
    assert _alpha("signal") == pytest.approx(h2A / (4.0 + h2A), rel=1e-12)   # 0.36
    # the paper's signal speed c_bar - min(0, w): half the viscosity's (v_sig = 2 here), so 1
    assert _alpha("cd2010") == pytest.approx(h2A / (1.0 + h2A), rel=1e-12)   # 0.69
    assert _alpha("sound") == pytest.approx(1.0, abs=1e-6)
    assert Viscosity(switch="cullen_dehnen").cd_speed == "cd2010"  # the default follows the paper


def test_bad_speed_is_refused():
    with pytest.raises(ValueError, match="cd_speed"):
        Viscosity(switch="cullen_dehnen", cd_speed="light")


@pytest.mark.slow
def test_sound_speed_form_converges_on_noh2d():
    from verification.studies.check import judge_result

    l1 = {}
    for form in ("signal", "sound"):
        sc = scenes.get_scene("noh", dim=2, n=24)
        res = runner.run_scene(sc, runner.make_config(sc, viscosity="cullen_dehnen", cd_speed=form))
        l1[form] = judge_result(sc, res).summary["l1_u"]
    assert l1["sound"] < 0.6 * l1["signal"]   # measured 0.156 against 0.361


def _compressing_lattice(switch, H, n=16):
    """An open 2-D lattice in homologous compression ``v = -H (x - c)``, evaluated once."""
    from reference.pairs.domain import Domain
    from reference.simulation import Config, Simulation

    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    N = len(x)
    sim = Simulation(Domain((-1.0, -1.0), (2.0, 2.0), ("open", "open")), x, -H * (x - 0.5), np.full(N, 1.0 / N),
                     np.full(N, 2.4 / n), 5.0 / 3.0, Config(viscosity=Viscosity(switch=switch)), A=np.full(N, 0.01))
    inner = np.all(np.abs(x - 0.5) < 0.5 - 3.0 / n, axis=1)
    return sim, inner, x, n


@pytest.mark.parametrize("switch", ["balsara", "morris_monaghan", "cullen_dehnen"])
def test_each_switch_alpha_in_a_homologous_compression(switch):
    """Each switch's alpha pinned where the answer is known in closed form: in the interior
    of a lattice compressing as ``v = -H (x - c)`` the velocity divergence is ``-2H`` (the
    SPH estimate within 2% on a lattice), the curl and shear vanish (so Balsara's factor
    is ``|div| / (|div| + 1e-4 c / h)``, and Cullen & Dehnen's limiter xi = 1 with R = -1),
    and every neighbour approaches at ``H r_ij``, so the viscosity's signal speed is
    ``2 c + 2 H r_max`` with ``r_max`` the farthest lattice neighbour inside the support.
    Cullen & Dehnen's alpha_loc then follows from their formula with the paper's signal
    speed ``c + H r_max`` after the compression speeds up from H to 1.1 H over dt."""
    H, dt = 0.3, 0.01
    sim, inner, x, n = _compressing_lattice(switch, H)
    s, visc = sim.state, sim.viscosity
    div, c, h = sim.div_v[inner], s.c[inner], s.h[inner]
    assert np.allclose(div, -2 * H, rtol=0.02)
    assert np.max(np.abs(sim.curl_v[inner])) < 1e-12 * H
    d = np.sqrt(((x[:, None, :] - x[None, :, :]) ** 2).sum(-1))[inner]  # lattice distances
    r_max = np.array([row[row < hi].max() for row, hi in zip(d, h)])
    assert np.allclose(sim.derivs.v_sig[inner], 2 * c + 2 * H * r_max, rtol=1e-12)
    if switch == "balsara":
        B = visc.balsara(sim.div_v, sim.curl_v, s.c, s.h)[inner]
        assert np.allclose(B, 2 * H / (2 * H + 1e-4 * c / h), rtol=0.02)
        return
    alpha0 = np.full(inner.sum(), visc.alpha_min)
    if switch == "morris_monaghan":
        tau = h / (0.2 * c)
        new = visc.evolve_alpha(alpha0, dt, div, 0 * div, c, h, sim.derivs.v_sig[inner], None, None)
        closed = (alpha0 + dt * (-div * (visc.alpha_max - alpha0) + visc.alpha_min / tau)) / (1 + dt / tau)
        assert np.allclose(new, closed, rtol=1e-12) and np.all(new > alpha0)
        return
    faster, _, _, _ = _compressing_lattice(switch, 1.1 * H)
    div1 = faster.div_v[inner]
    assert np.allclose(faster.R_cd[inner], -1.0, atol=1e-12)
    v_sig1 = faster.derivs.v_sig[inner]
    new = visc.evolve_alpha(alpha0, dt, div1, faster.curl_v[inner], faster.state.c[inner], faster.state.h[inner],
                            v_sig1, div, np.full_like(div, dt), shear2=faster.shear2_v[inner], R=faster.R_cd[inner])
    A = -(div1 - div) / dt  # xi = 1: no shear
    hh = faster.state.h[inner]
    v_cd = faster.state.c[inner] + 1.1 * H * r_max  # the paper's c_bar - min(0, w), w = -1.1 H r_max
    closed = visc.alpha_max * hh**2 * A / (v_cd**2 + hh**2 * A)
    assert np.allclose(new, closed, rtol=1e-9), (new[:3], closed[:3])
