"""Noh, Gresho and sound-wave solutions satisfy their equations."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from analytic import gresho, noh, soundwave


@pytest.mark.parametrize("nu", [1, 2, 3])
@pytest.mark.parametrize("gamma", [5.0 / 3.0, 1.4])
def test_noh_shock_jump_conditions(nu, gamma):
    s = noh.solve(gamma=gamma, nu=nu)
    t = 0.6
    R = s.shock_radius(t)
    rho, u, p = s.profile(np.array([R * (1 - 1e-12), R * (1 + 1e-12)]), t)
    D = s.shock_speed
    # fluxes through the moving shock (frame speed D): mass, momentum, energy
    def flux(r, v, pp):
        w = v - D
        return np.array([r * w, r * w * w + pp, w * (pp / (gamma - 1) + 0.5 * r * w * w + pp)])
    assert_allclose(flux(rho[0], u[0], p[0]), flux(rho[1], u[1], p[1]), rtol=1e-9)


def test_noh_3d_standard_values():
    s = noh.solve()
    assert_allclose([s.rho_shocked, s.shock_speed, s.p_shocked], [64.0, 1.0 / 3.0, 64.0 / 3.0], rtol=1e-14)


def test_noh_upstream_is_mass_conserving_free_fall():
    # d(rho r^(nu-1))/dt + d(rho u r^(nu-1))/dr = 0 with u = -1
    s = noh.solve(nu=3)
    r, t, e = 0.8, 0.3, 1e-6
    f = lambda rr, tt: s.profile(np.array([rr]), tt)[0][0] * rr**2
    dt = (f(r, t + e) - f(r, t - e)) / (2 * e)
    dr = (-(f(r + e, t)) + f(r - e, t)) / (2 * e)
    assert_allclose(dt + dr, 0.0, atol=1e-6)


def test_gresho_is_in_radial_equilibrium():
    g = gresho.solve()
    r = np.linspace(0.01, 0.6, 400)
    r = r[(np.abs(r - 0.2) > 1e-3) & (np.abs(r - 0.4) > 1e-3)]
    e = 1e-6
    dp = (g.pressure(r + e) - g.pressure(r - e)) / (2 * e)
    assert_allclose(dp, g.rho0 * g.v_phi(r) ** 2 / r, rtol=1e-6, atol=1e-8)
    # continuity of pressure at the breaks
    assert_allclose(g.pressure(np.array([0.2 - 1e-12, 0.4 - 1e-12])), g.pressure(np.array([0.2, 0.4])), atol=1e-9)


@pytest.mark.parametrize("kind", ["travelling", "standing"])
def test_soundwave_satisfies_linear_equations(kind):
    w = soundwave.solve(kind=kind, amplitude=1e-3, wavelength=0.7, gamma=1.4, p0=1.3, rho0=0.9)
    x, t, e = np.linspace(0, 1, 17), 0.37, 1e-6
    prof = lambda xx, tt: w.profile(xx, tt)
    drho_dt = (prof(x, t + e)[0] - prof(x, t - e)[0]) / (2 * e)
    du_dx = (prof(x + e, t)[1] - prof(x - e, t)[1]) / (2 * e)
    du_dt = (prof(x, t + e)[1] - prof(x, t - e)[1]) / (2 * e)
    dp_dx = (prof(x + e, t)[2] - prof(x - e, t)[2]) / (2 * e)
    scale = w.rho0 * w.amplitude * 2 * np.pi / w.period
    assert_allclose(drho_dt, -w.rho0 * du_dx, atol=1e-6 * scale)
    assert_allclose(w.rho0 * du_dt, -dp_dx, atol=1e-6 * scale * w.sound_speed)
    # periodic in time with the stated period
    assert_allclose(prof(x, t + w.period)[0], prof(x, t)[0], rtol=1e-12)
