"""Sedov-Taylor: literature alpha, strong-shock jump, energy integral, self-similarity."""
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import integrate

from analytic import sedov

# Kamm & Timmes (2007), LA-UR-07-2849: energy constants as published (4 figures).
# Their planar entry, 0.5385, sits 4.5e-4 below ours (0.53874); ours is corroborated by
# the energy integral of the profile (test_energy_integral_recovers_E, 1e-6), so the
# planar row is compared at 5e-4 and the others at half a unit of the 4th figure.
ALPHA = [(1.4, 1, 0.5385, 5e-4), (1.4, 2, 0.9840, 1e-4), (1.4, 3, 0.8510, 1e-4), (5.0 / 3.0, 3, 0.4936, 1.1e-4)]


@pytest.mark.parametrize("gamma,nu,alpha,rtol", ALPHA)
def test_alpha_literature(gamma, nu, alpha, rtol):
    assert_allclose(sedov.solve(gamma=gamma, nu=nu).alpha, alpha, rtol=rtol)


@pytest.mark.parametrize("gamma", [1.2, 1.4, 5.0 / 3.0, 2.0, 3.0])
@pytest.mark.parametrize("nu", [1, 2, 3])
def test_strong_shock_jump(gamma, nu):
    s = sedov.solve(gamma=gamma, nu=nu, energy=2.0, rho0=1.5)
    t = 0.7
    R = s.shock_radius(t)
    D = s.shock_speed(t)
    rho, u, p = s.profile(np.array([R * (1 - 1e-12), R * (1 + 1e-12)]), t)
    assert_allclose(rho[0] / rho[1], (gamma + 1) / (gamma - 1), rtol=1e-8)
    assert_allclose(u[0], 2 * D / (gamma + 1), rtol=1e-8)
    assert_allclose(p[0], 2 * 1.5 * D**2 / (gamma + 1), rtol=1e-8)
    assert u[1] == 0 and p[1] == 0


@pytest.mark.parametrize("gamma", [1.4, 5.0 / 3.0, 2.0])
@pytest.mark.parametrize("nu", [1, 2, 3])
def test_energy_integral_recovers_E(gamma, nu):
    E = 3.0
    s = sedov.solve(gamma=gamma, nu=nu, energy=E, rho0=0.7)
    t = 0.4
    R = s.shock_radius(t)
    sigma = {1: 1.0, 2: 2 * np.pi, 3: 4 * np.pi}[nu]

    def e(r):
        rho, u, p = s.profile(np.atleast_1d(r), t)
        return sigma * (0.5 * rho * u * u + p / (gamma - 1)) * np.atleast_1d(r) ** (nu - 1)

    # adaptive quadrature of the profile (not of the closed form used to get alpha)
    total, _ = integrate.quad(lambda r: e(r)[0], 0.0, R, epsabs=0, epsrel=1e-10, limit=500, points=[0.5 * R, 0.9 * R])
    assert_allclose(total, E, rtol=1e-6)


def test_self_similarity():
    s = sedov.solve(gamma=1.4, nu=3)
    lam = np.linspace(0.05, 0.99, 50)
    t1, t2 = 0.3, 1.7
    R1, R2 = s.shock_radius(t1), s.shock_radius(t2)
    r1, u1, p1 = s.profile(lam * R1, t1)
    r2, u2, p2 = s.profile(lam * R2, t2)
    D1, D2 = s.shock_speed(t1), s.shock_speed(t2)
    assert_allclose(r1, r2, rtol=1e-11)
    assert_allclose(u1 / D1, u2 / D2, rtol=1e-11)
    assert_allclose(p1 / D1**2, p2 / D2**2, rtol=1e-11)
    assert_allclose(R2 / R1, (t2 / t1) ** 0.4, rtol=1e-14)


@pytest.mark.parametrize("nu", [1, 2, 3])
def test_gamma_two_is_smooth(nu):
    # alpha and the profile at gamma = 2 (a singular case of the closed form) agree with
    # cubic interpolation from regular neighbours (interpolation error ~ h^4 ~ 1e-8)
    gs = np.array([1.98, 1.99, 2.01, 2.02])
    a = [sedov.solve(gamma=g, nu=nu).alpha for g in gs]
    a_interp = np.polyval(np.polyfit(gs - 2.0, a, 3), 0.0)
    assert_allclose(sedov.solve(gamma=2.0, nu=nu).alpha, a_interp, rtol=1e-6)
    r = np.array([0.3, 0.6, 0.9])
    p = [sedov.solve(gamma=g, nu=nu).profile(r, 1.0)[2] for g in gs]
    p_interp = [np.polyval(np.polyfit(gs - 2.0, [q[k] for q in p], 3), 0.0) for k in range(3)]
    assert_allclose(sedov.solve(gamma=2.0, nu=nu).profile(r, 1.0)[2], p_interp, rtol=1e-5)


@pytest.mark.parametrize("kw", [dict(gamma=1.0), dict(nu=4), dict(energy=-1), dict(rho0=0), dict(omega=3.0, nu=3),
                                dict(omega=-0.5), dict(omega=float("nan")), dict(omega=1.0, nu=1)])
def test_bad_input(kw):
    with pytest.raises(ValueError):
        sedov.solve(**kw)


@pytest.mark.parametrize("nu", [1, 2, 3])
@pytest.mark.parametrize("gamma", [1.4, 5.0 / 3.0])
def test_profile_solves_the_euler_equations(nu, gamma):
    """Mass, momentum and entropy equations in nu-geometry hold for the profile (finite
    differences in r and t): with the jump conditions and the energy integral this pins
    alpha independently of any table (it confirms the planar 0.53874)."""
    s = sedov.solve(gamma=gamma, nu=nu)
    t, e = 1.0, 1e-5
    R = s.shock_radius(t)
    r = np.linspace(0.3, 0.95, 14) * R
    P = lambda rr, tt: s.profile(rr, tt)
    rho, u, p = P(r, t)
    d_t = lambda k: (P(r, t + e)[k] - P(r, t - e)[k]) / (2 * e)
    d_r = lambda f: (f(r + e * R) - f(r - e * R)) / (2 * e * R)
    mass = d_t(0) + d_r(lambda rr: P(rr, t)[0] * P(rr, t)[1]) + (nu - 1) * rho * u / r
    mom = rho * (d_t(1) + u * d_r(lambda rr: P(rr, t)[1])) + d_r(lambda rr: P(rr, t)[2])
    S = lambda rr, tt: P(rr, tt)[2] / P(rr, tt)[0] ** gamma
    ent = (S(r, t + e) - S(r, t - e)) / (2 * e) + u * d_r(lambda rr: S(rr, t))
    assert np.abs(mass).max() < 1e-7 * np.abs(d_t(0)).max()
    assert np.abs(mom).max() < 1e-7 * np.abs(d_r(lambda rr: P(rr, t)[2])).max()
    assert np.abs(ent).max() < 1e-6 * np.abs(S(r, t)).max()



# -- singular (gamma = 7 spherical, or omega = omega_2) and vacuum families, and a
# non-uniform ambient density rho0 r^-omega (Kamm & Timmes 2007) --
# Kamm & Timmes (2007), Tables 6-9 (gamma = 1.4, 6 figures): alpha, the vacuum boundary
# lambda_v = r_v / R, and the post-shock u2, p2 at t = 1 for their blast energies (chosen
# so that R = 0.75 in cylindrical and R = 1 in spherical geometry). The singular alphas
# have closed forms, 8 sigma / (nu xg2^2 (gamma^2 - 1)): 75 pi / 49 and 25 pi / 16, which
# the tables give rounded in the last figure (4.90875 for 4.908739).
KT = [  # (nu, omega, family, E, R, alpha, exact alpha, lambda_v, u2, p2)
    (2, 5.0 / 3.0, "singular", 2.45749, 0.75, 4.80856, 75 * np.pi / 49, 0.0, 5.35714e-01, 5.56261e-01),
    (3, 7.0 / 3.0, "singular", 4.90875, 1.0, 4.90875, 25 * np.pi / 16, 0.0, 6.25000e-01, 4.68750e-01),
    (2, 1.7, "vacuum", 2.67315, 0.75, 5.18062, None, 0.154090, 5.43478e-01, 5.78018e-01),
    (3, 2.4, "vacuum", 5.45670, 1.0, 5.45670, None, 0.272644, 6.41026e-01, 4.93097e-01),
]


@pytest.mark.parametrize("nu,omega,family,E,R,alpha,exact,lam_v,u2,p2", KT)
def test_kamm_timmes_singular_and_vacuum_tables(nu, omega, family, E, R, alpha, exact, lam_v, u2, p2):
    s = sedov.solve(gamma=1.4, nu=nu, omega=omega, energy=E)
    assert s.family == family
    if exact is not None:
        assert abs(s.alpha - exact) < 1e-12 * exact
    assert abs(s.alpha - alpha) <= 1.2e-5  # the table's sixth figure
    assert abs(s.lambda_vacuum - lam_v) <= 1e-6
    assert abs(float(s.shock_radius(1.0)) - R) < 1e-5
    rho, u, p = s.profile(np.array([float(s.shock_radius(1.0)) * (1 - 1e-12)]), 1.0)
    assert abs(u[0] - u2) <= 2e-6 and abs(p[0] - p2) <= 2e-6


FAMILIES = [(7.0, 3, 0.0, "singular"), (9.0, 3, 0.0, "vacuum"), (12.0, 3, 0.0, "vacuum"), (7.5, 3, 0.0, "vacuum"),
            (1.4, 3, 1.0, "standard"), (1.4, 2, 1.0, "standard"), (1.4, 1, 0.5, "standard"),
            (3.0, 3, 1.5, "vacuum"), (1.4, 3, 2.5, "vacuum"), (5.0 / 3.0, 3, 2.0, "singular")]


def _euler_residuals(s, t=1.0, e=1e-5):
    R = float(s.shock_radius(t))
    r = np.linspace(max(0.3, s.lambda_vacuum + 0.05), 0.95, 14) * R
    P = lambda rr, tt: s.profile(rr, tt)
    rho, u, p = P(r, t)
    d_t = lambda k: (P(r, t + e)[k] - P(r, t - e)[k]) / (2 * e)
    d_r = lambda f: (f(r + e * R) - f(r - e * R)) / (2 * e * R)
    mass = d_t(0) + d_r(lambda rr: P(rr, t)[0] * P(rr, t)[1]) + (s.nu - 1) * rho * u / r
    mom = rho * (d_t(1) + u * d_r(lambda rr: P(rr, t)[1])) + d_r(lambda rr: P(rr, t)[2])
    S = lambda rr, tt: P(rr, tt)[2] / P(rr, tt)[0] ** s.gamma
    ent = (S(r, t + e) - S(r, t - e)) / (2 * e) + u * d_r(lambda rr: S(rr, t))
    return (np.abs(mass).max() / np.abs(d_t(0)).max(), np.abs(mom).max() / np.abs(d_r(lambda rr: P(rr, t)[2])).max(),
            np.abs(ent).max() / np.abs(S(r, t)).max())


@pytest.mark.parametrize("gamma,nu,omega,family", FAMILIES)
def test_every_family_solves_the_euler_equations_and_holds_E_and_M(gamma, nu, omega, family):
    """As the standard case: Euler residuals, the energy integral back to E, the swept mass
    (int rho dV = int rho0 r^-omega dV to R), the strong-shock jump, and for the vacuum
    family zero density inside the vacuum radius and gas just outside it."""
    E, rho0, t = 2.0, 1.3, 0.8
    s = sedov.solve(gamma=gamma, nu=nu, energy=E, rho0=rho0, omega=omega)
    assert s.family == family
    assert max(_euler_residuals(s)) < 1e-6
    R, rv = float(s.shock_radius(t)), float(s.vacuum_radius(t))
    sigma = {1: 1.0, 2: 2 * np.pi, 3: 4 * np.pi}[nu]
    prof = lambda r: s.profile(np.atleast_1d(r), t)
    energy = lambda r: sigma * (0.5 * prof(r)[0] * prof(r)[1] ** 2 + prof(r)[2] / (gamma - 1))[0] * r ** (nu - 1)
    total, _ = integrate.quad(energy, rv, R, epsabs=0, epsrel=1e-10, limit=500)
    assert_allclose(total, E, rtol=1e-6)
    mass, _ = integrate.quad(lambda r: sigma * prof(r)[0][0] * r ** (nu - 1), rv, R, epsabs=0, epsrel=1e-10, limit=500)
    assert_allclose(mass, sigma * rho0 * R ** (nu - omega) / (nu - omega), rtol=1e-6)
    rho, u, p = s.profile(np.array([R * (1 - 1e-12), R * (1 + 1e-12)]), t)
    assert_allclose(rho[0] / rho[1], (gamma + 1) / (gamma - 1), rtol=1e-8)
    assert_allclose(u[0], 2 * s.shock_speed(t) / (gamma + 1), rtol=1e-8)
    assert_allclose(rho[1], rho0 * (R * (1 + 1e-12)) ** -omega, rtol=1e-12)
    if family == "vacuum":
        assert 0 < rv < R
        inside = s.profile(np.linspace(0, rv * (1 - 1e-9), 20), t)
        assert all(np.all(q == 0) for q in inside)
        assert s.profile(np.array([rv * (1 + 1e-3)]), t)[0][0] > 0


def test_alpha_is_continuous_through_the_singular_gamma():
    """Standard below gamma = 7, singular at 7, vacuum above: alpha joins smoothly."""
    gs = [6.99, 6.999, 7.0, 7.001, 7.01]
    a = np.array([sedov.solve(gamma=g, nu=3).alpha for g in gs])
    assert [sedov.solve(gamma=g, nu=3).family for g in gs] == ["standard"] * 2 + ["singular"] + ["vacuum"] * 2
    slope = np.diff(a) / np.diff(gs)
    assert np.all(np.abs(slope - slope.mean()) < 0.05 * abs(slope.mean()))
    assert sedov.solve(gamma=7.001, nu=3).lambda_vacuum < sedov.solve(gamma=7.01, nu=3).lambda_vacuum < 0.05


def test_cli_sedov_singular_and_vacuum(capsys):
    import json

    from verification.cli import main

    for gamma, family in (("7", "singular"), ("9", "vacuum")):
        assert main(["exact", "sedov", "--gamma", gamma, "--nu", "3", "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["family"] == family
        assert (out["vacuum_radius"] > 0) == (family == "vacuum")
    assert main(["exact", "sedov", "--omega", "3"]) == 2


def test_a_boxless_blast_is_judged_against_the_set_ups_density_not_the_codes():
    """Without a box the ambient density is the mass over the box the particles fill: a
    code whose densities are all 1% high is charged that 1%, not excused by it."""
    from reference import runner, scenes

    from verification.problems.sedov import filled_box_volume
    from verification.readers import snapshot_of_state
    from verification.studies.check import check_snapshot

    x = (np.stack(np.meshgrid(*[np.arange(7) + 0.5] * 2, indexing="ij"), -1).reshape(-1, 2)) / 7
    assert filled_box_volume(x) == pytest.approx(1.0, rel=1e-12)  # a cubic lattice: exact
    sc = scenes.get_scene("sedov", dim=2, n=32)
    res = runner.run_scene(sc, runner.make_config(sc))
    snap = snapshot_of_state(res.state, res.simulation.domain, gamma=sc.gamma)
    snap.box, snap.periodic = None, False
    honest = check_snapshot(snap, "sedov2d").summary
    assert honest["parameters"]["rho0"]["value"] == pytest.approx(1.0, rel=1e-3)
    snap.rho = snap.rho * 1.01
    snap.P = snap.P * 1.01
    high = check_snapshot(snap, "sedov2d").summary
    assert high["parameters"]["rho0"]["value"] == honest["parameters"]["rho0"]["value"]
    assert high["l1_rho"] > honest["l1_rho"] + 0.005  # the 1% is charged (the ambient gas alone gives 0.01 x its share)
