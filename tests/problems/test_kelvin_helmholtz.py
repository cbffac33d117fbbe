"""Kelvin-Helmholtz (issue 14): the linear theory against published values and its own
invariances, McNally et al.'s mode amplitude, the scene, and the suite's measures and
verdict (which must fail when the growth does not converge)."""
import numpy as np
import pytest

from analytic.kelvin_helmholtz import KelvinHelmholtz, growth_rate, linear_operator, mode_amplitude
from reference import runner, scenes
from verification import problems
from verification.problems import kh as kh_problem
from verification.problems.shared import CONFIGS
from verification.studies import suite as suite_mod


def judge_row(problem, label, runs):
    return problems.get(problem).judge(label, runs)


def _tanh_layers(delta, ny):
    """Two tanh shear layers (U from -1 to 1 over ``delta``) at y = 1/4 and 3/4."""
    y = (np.arange(ny) + 0.5) / ny
    U = np.tanh((y - 0.25) / delta) - np.tanh((y - 0.75) / delta) - 1.0
    dU = (np.cosh((y - 0.25) / delta) ** -2 - np.cosh((y - 0.75) / delta) ** -2) / delta
    return U, dU


def test_michalke_tanh_layer_growth_rate():
    """Michalke (1964): the tanh layer's fastest temporal mode, alpha = 0.4446, grows at
    alpha c_i = 0.1897 (incompressible: here at Mach ~ 0.003)."""
    delta, ny = 0.02, 256
    U, dU = _tanh_layers(delta, ny)
    sigma = growth_rate(linear_operator(0.4446 / delta, np.ones(ny), U, dU, 1e5, 5.0 / 3.0))
    assert sigma * delta == pytest.approx(0.1897, abs=3e-4)


def test_compressibility_slows_the_layer():
    """At a shear Mach number ~1 the growth falls below the incompressible value (the
    linear theory is compressible, not Rayleigh's equation)."""
    delta, ny = 0.02, 128
    U, dU = _tanh_layers(delta, ny)
    fast = growth_rate(linear_operator(0.4446 / delta, np.ones(ny), U, dU, 1e5, 5.0 / 3.0))
    slow = growth_rate(linear_operator(0.4446 / delta, np.ones(ny), U, dU, 0.6, 5.0 / 3.0))
    assert slow < 0.9 * fast


def test_galilean_invariance_of_the_growth_rate():
    kh = KelvinHelmholtz(ny=128)
    y = (np.arange(kh.ny) + 0.5) / kh.ny
    rho, U, dU = kh.density(y), kh.velocity(y), kh.shear(y)
    ev = np.linalg.eigvals(linear_operator(kh.k, rho, U, dU, kh.p0, kh.gamma))
    ev_moving = np.linalg.eigvals(linear_operator(kh.k, rho, U + 0.3, dU, kh.p0, kh.gamma))
    top, top_moving = ev[np.argmax(ev.imag)], ev_moving[np.argmax(ev_moving.imag)]
    assert top_moving.imag == pytest.approx(top.imag, rel=1e-9)
    assert top_moving.real - top.real == pytest.approx(kh.k * 0.3, rel=1e-9)


def test_profile_is_mcnally_et_al():
    kh = KelvinHelmholtz()
    y = np.array([0.0, 0.25, 0.5, 0.75, 0.999999])
    assert kh.density(y) == pytest.approx([1.0 + 0.5 * np.exp(-10), 1.5, 2.0 - 0.5 * np.exp(-10), 1.5,
                                           1.0 + 0.5 * np.exp(-10)], rel=1e-5)
    assert kh.velocity(y) == pytest.approx([0.5 - 0.5 * np.exp(-10), 0.0, -0.5 + 0.5 * np.exp(-10), 0.0,
                                            0.5 - 0.5 * np.exp(-10)], rel=1e-5, abs=1e-12)
    # the shear is the derivative of the velocity (central differences away from the kinks)
    yy = np.linspace(0.01, 0.99, 97)
    yy = yy[np.min(np.abs(yy[:, None] - np.array([0.25, 0.5, 0.75])), axis=1) > 0.01]
    d = 1e-6
    assert kh.shear(yy) == pytest.approx((kh.velocity(yy + d) - kh.velocity(yy - d)) / (2 * d), rel=1e-6, abs=1e-6)


def test_growth_rate_converges_at_second_order_in_the_grid():
    rates = [KelvinHelmholtz(ny=ny).growth_rate for ny in (64, 128, 256)]
    order = np.log2((rates[1] - rates[0]) / (rates[2] - rates[1]))
    assert 1.6 < order < 2.6
    best, err = KelvinHelmholtz(ny=256).converged_growth_rate()
    assert err < 0.02 and abs(best - rates[2]) == pytest.approx(err)
    # the vortex sheet's incompressible rate k dU sqrt(rho1 rho2)/(rho1 + rho2) bounds it
    assert 0.3 * 4 * np.pi * np.sqrt(2) / 3 < best < 4 * np.pi * np.sqrt(2) / 3


def test_linear_amplitude_history_starts_at_the_seed_and_grows_at_the_eigenvalue():
    kh = KelvinHelmholtz(ny=128)
    t = np.linspace(0.0, 2.0, 21)
    M = kh.amplitude_history(t)
    assert M[0] == pytest.approx(kh.amplitude, rel=1e-12)
    late = t >= 1.2
    slope = np.polyfit(t[late], np.log(M[late]), 1)[0]
    assert slope == pytest.approx(kh.growth_rate, rel=0.03)
    with pytest.raises(ValueError):
        kh.amplitude_history([[0.0, 1.0]])


def test_mode_amplitude_on_a_lattice():
    n = 64
    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    V = np.full(n * n, 1.0 / n**2)
    for phase in (0.0, 0.7, np.pi / 2):
        v = np.stack([np.zeros(n * n), 0.01 * np.sin(4 * np.pi * x[:, 0] + phase)], -1)
        assert mode_amplitude(x, v, V) == pytest.approx(0.01, rel=1e-12)
    other = np.stack([np.zeros(n * n), 0.01 * np.sin(2 * np.pi * x[:, 0])], -1)  # another mode
    assert mode_amplitude(x, other, V) < 1e-14


@pytest.mark.parametrize("bad", [dict(n=30), dict(amplitude=0.5), dict(L=0.1), dict(dim=3)])
def test_scene_rejects_bad_input(bad):
    with pytest.raises(ValueError):
        scenes.get_scene("kh", **bad)


def test_initial_conditions_are_in_pressure_equilibrium_with_the_profile():
    sc = scenes.get_scene("kh", n=32)
    ic = sc.initial_conditions()
    sol = sc.exact()
    rho = sol.density(ic.x[:, 1])
    assert np.allclose(ic.A * rho**ic.gamma, sol.p0, rtol=1e-13)
    assert np.allclose(ic.m * ic.x.shape[0], rho, rtol=1e-13)  # equal spacing, masses from the profile
    assert mode_amplitude(ic.x, ic.v, ic.m / rho) == pytest.approx(sc.amplitude, rel=1e-12)


def test_measures_against_linear_theory_detect_slow_growth():
    """The measures of the theory's own history are zero; a mode growing 0.5 slower is
    caught in both the rate and the amplitude."""
    sc = scenes.get_scene("kh", n=32)
    t = np.linspace(0.0, 1.5, kh_problem.KH_SAMPLES + 1)
    M_lin = sc.exact().amplitude_history(t)
    exact = kh_problem.kh_measures(sc.exact(), t, M_lin)
    assert exact["growth_error"] < 1e-12 and exact["growth_rate_error"] < 1e-12
    slow = kh_problem.kh_measures(sc.exact(), t, M_lin * np.exp(-0.5 * t))
    assert slow["growth_rate_linear"] - slow["growth_rate"] == pytest.approx(0.5, rel=1e-9)
    assert slow["growth_error"] == pytest.approx(np.mean(0.5 * t[t >= 0.75]), rel=1e-9)
    assert 2.5 < exact["growth_rate_eigen"] < 3.2


@pytest.fixture(scope="module")
def coarse_runs():
    """The quick tier's coarsest Kelvin-Helmholtz runs (n = 32), default and switch."""
    return {label: suite_mod.execute(suite_mod.spec("kh", "kh", label, CONFIGS[label], n=32))
            for label in ("default", "cullen_dehnen")}


def test_viscosity_for_shocks_damps_the_mode(coarse_runs):
    """A negative control of physics: the constant-alpha viscosity (the default for a
    scene with shocks) damps the shear, so its mode grows less than with the
    Cullen-Dehnen switch, which turns the viscosity off away from shocks."""
    out = {}
    for label, res in coarse_runs.items():
        assert "failed" not in res
        out[label] = res["kh"]
        assert res["conservation"]["momentum"] < 1e-12
    assert out["cullen_dehnen"]["amplitude_ratio"] > 2.0 * out["default"]["amplitude_ratio"]
    assert out["default"]["growth_error"] > out["cullen_dehnen"]["growth_error"]
    assert out["cullen_dehnen"]["amplitude"][0] == pytest.approx(0.01, rel=1e-9)


def test_report_shows_the_growth_against_linear_theory(coarse_runs, tmp_path):
    from verification.studies.report import write_report

    doc = write_report(list(coarse_runs.values()), tmp_path, tier="quick", wall_s=1.0, jobs=1, executor="local")
    text = (tmp_path / "index.md").read_text()
    assert "### The seeded mode against linear theory" in text
    k = coarse_runs["default"]["kh"]
    assert f"| default | 32 | {k['growth_rate']:.3f} | {k['growth_rate_linear']:.3f} |" in text
    assert (tmp_path / "plots" / "kh_growth.png").stat().st_size > 10_000
    # n = 32 leaves the layer unresolved (support radius 0.074 > L = 0.025)
    assert {v["label"]: v["verdict"] for v in doc["verdicts"] if v["problem"] == "kh"} == {
        "default": "not asymptotic", "cullen_dehnen": "not asymptotic"}


def _row(errors, eta=2.3718):
    return [{"resolution": n, "support_radius": eta / n, "errors": {"growth_error": e, "layer_thickness": 0.025},
             "conservation": {}} for n, e in errors]


def test_verdict_needs_the_growth_to_converge():
    assert judge_row("kh", "x", _row([(64, 2.0), (128, 1.0), (256, 0.5)])).verdict == "pass"
    stuck = judge_row("kh", "x", _row([(64, 2.0), (128, 2.0), (256, 2.05)]))
    assert stuck.verdict == "fail" and any(c.name == "order_growth" for c in stuck.failures())
    # the n = 64 run's support radius (0.037) exceeds the layer (0.025): it is not fitted
    assert stuck.orders["growth"]["resolutions"] == [128, 256]


def test_unresolved_layers_are_not_asymptotic():
    row = judge_row("kh", "x", _row([(32, 2.7), (64, 2.6)]))
    assert row.verdict == "not asymptotic"
    assert "shear layer's thickness spans fewer than 1 kernel support" in row.checks[0].message


def test_adapter_runs_are_measured_too():
    res = suite_mod.execute(suite_mod.spec("kh", "kh", "default", {}, n=16, t_end=0.3),
                            adapter="verification.adapters.protocol:ReferenceCode")
    assert "failed" not in res, res.get("failed")
    assert len(res["kh"]["amplitude"]) == kh_problem.KH_SAMPLES + 1
    assert res["kh"]["amplitude"][0] == pytest.approx(0.01, rel=1e-9)


# ------------------------------------------------ the square in motion (Galilean invariance)
def _square_pair(adapter=None, n=16):
    from verification.studies.verdicts import judge_all

    cfg = CONFIGS["viscous"]
    runs = [suite_mod.execute(suite_mod.spec("square", "square", label, cfg, n=n, t_end=1.0, **kw), adapter)
            for label, kw in (("viscous", {}), ("moving", {"velocity": 1.0}))]
    return {v.label: v for v in judge_all(runs)}


def test_moving_square_is_galilean_invariant():
    rows = _square_pair()
    check = next(c for c in rows["moving"].checks if c.name.startswith("Galilean"))
    assert check.status == "pass" and check.value < 1e-12


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # the broken run's NaNs
def test_absolute_velocity_viscosity_breaks_galilean_invariance():
    """Negative control: the viscosity of absolute velocities conserves momentum and
    energy but is caught by the moving square."""
    rows = _square_pair("verification.broken:absolute_velocity")
    assert rows["viscous"].verdict == "pass"  # at rest v_i ~ v_ij: the bug is invisible
    check = next(c for c in rows["moving"].checks if c.name.startswith("Galilean"))
    # moving, the broken viscosity drives the run to a negative pressure (measured at n = 16)
    assert check.status == "fail" and "run failed" in check.message
    assert rows["moving"].verdict == "fail"


def test_galilean_check_needs_a_square_at_rest():
    from verification.problems.square import galilean_checks

    moving = [{"resolution": 16, "square_history": [{"t": 0.0, "pressure_blip": 1.0, "deformation": 0.0}]}]
    assert galilean_checks(moving, [])[0].status == "fail"
