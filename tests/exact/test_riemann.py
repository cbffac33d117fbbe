"""Exact Riemann solver: published star states, jump conditions, invariants, symmetries."""
import mpmath
import numpy as np
import pytest
from numpy.testing import assert_allclose

from analytic import riemann

# Toro (2009), "Riemann Solvers and Numerical Methods for Fluid Dynamics", Table 4.2/4.3.
TORO = [  # left, right, p*, u*, rho*L, rho*R (5 significant figures as published)
    ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 0.30313, 0.92745, 0.42632, 0.26557),
    ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), 0.00189, 0.0, 0.02185, 0.02185),
    ((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), 460.894, 19.5975, 0.57506, 5.99924),
    ((1.0, 0.0, 0.01), (1.0, 0.0, 100.0), 46.0950, -6.19633, 5.99242, 0.57511),
    ((5.99924, 19.5975, 460.894), (5.99242, -6.19633, 46.0950), 1691.64, 8.68975, 14.2823, 31.0426),
]


@pytest.mark.parametrize("left,right,p,u,rl,rr", TORO)
def test_toro_star_states(left, right, p, u, rl, rr):
    s = riemann.solve(left, right, gamma=1.4)
    # published to 5-6 significant figures: compare at half a unit of the last digit
    assert_allclose([s.p_star, s.rho_star_left, s.rho_star_right], [p, rl, rr], rtol=6e-5, atol=6e-6)
    assert_allclose(s.u_star, u, rtol=6e-5, atol=1e-5)


def _shock_check(rho_a, u_a, p_a, rho_b, u_b, p_b, S, g):
    """Rankine-Hugoniot: mass, momentum, energy fluxes continuous in the shock frame."""
    def flux(r, u, p):
        v = u - S
        E = p / (g - 1) + 0.5 * r * v * v
        return np.array([r * v, r * v * v + p, v * (E + p)])
    Fa, Fb = flux(rho_a, u_a, p_a), flux(rho_b, u_b, p_b)
    assert_allclose(Fa, Fb, rtol=1e-12, atol=1e-12 * np.abs(Fa).max())


@pytest.mark.parametrize("case", range(5))
@pytest.mark.parametrize("gamma", [1.4, 5.0 / 3.0, 1.1, 3.0])
def test_jump_conditions_and_invariants(case, gamma):
    left, right = TORO[case][:2]
    s = riemann.solve(left, right, gamma=gamma)
    g = gamma
    if s.vacuum_generated:  # e.g. Toro's test 2 at gamma = 3: covered by test_generated_vacuum
        assert s.p_star == 0 and (right[1] - left[1]) >= 2 * (np.sqrt(g * left[2] / left[0]) + np.sqrt(g * right[2] / right[0])) / (g - 1)
        return
    # contact: p and u continuous (one star pair by construction), both star states positive
    assert s.p_star > 0 and s.rho_star_left > 0 and s.rho_star_right > 0
    for side, state, rho_star, sign in (("left", left, s.rho_star_left, -1), ("right", right, s.rho_star_right, 1)):
        rho, u, p = state
        wave = s.left_wave if side == "left" else s.right_wave
        if wave == "shock":
            S = s.speeds.left_head if side == "left" else s.speeds.right_head
            _shock_check(rho, u, p, rho_star, s.u_star, s.p_star, S, g)
        else:
            # isentropy and the Riemann invariant u -/+ 2c/(g-1) across the fan
            assert_allclose(s.p_star / rho_star**g, p / rho**g, rtol=1e-12)
            c, c_star = np.sqrt(g * p / rho), np.sqrt(g * s.p_star / rho_star)
            assert_allclose(u - sign * 2 * c / (g - 1), s.u_star - sign * 2 * c_star / (g - 1),
                            rtol=1e-12, atol=1e-12 * (abs(u) + c))
            # inside the fan the sampled solution keeps the same invariant and entropy
            head, tail = ((s.speeds.left_head, s.speeds.left_tail) if side == "left"
                          else (s.speeds.right_tail, s.speeds.right_head))
            x = 0.1 * np.linspace(min(head, tail) - 1, max(head, tail) + 1, 4001)
            rr, uu, pp, _ = s.sample(x, 0.1)
            fan = (x / 0.1 > min(head, tail)) & (x / 0.1 < max(head, tail))
            assert fan.sum() > 5
            cc = np.sqrt(g * pp[fan] / rr[fan])
            assert_allclose(uu[fan] - sign * 2 * cc / (g - 1), u - sign * 2 * c / (g - 1), rtol=1e-11, atol=1e-11)
            assert_allclose(pp[fan] / rr[fan] ** g, p / rho**g, rtol=1e-10)


def test_sample_is_continuous_in_p_u_across_contact():
    s = riemann.solve(*TORO[0][:2])
    xc = s.speeds.contact * 0.2
    rho, u, p, _ = s.sample(np.array([xc - 1e-9, xc + 1e-9]), 0.2)
    assert_allclose(p, s.p_star, rtol=1e-14)
    assert_allclose(u, s.u_star, rtol=1e-14)
    assert_allclose(rho, [s.rho_star_left, s.rho_star_right], rtol=1e-14)


@pytest.mark.parametrize("case", range(5))
def test_mirror_symmetry(case):
    (rl, ul, pl), (rr, ur, pr) = TORO[case][:2]
    a = riemann.solve((rl, ul, pl), (rr, ur, pr))
    b = riemann.solve((rr, -ur, pr), (rl, -ul, pl))
    assert_allclose([b.p_star, b.u_star, b.rho_star_left, b.rho_star_right],
                    [a.p_star, -a.u_star, a.rho_star_right, a.rho_star_left], rtol=1e-12, atol=1e-13)
    x = np.linspace(-0.5, 0.5, 1001)
    ra, ua, pa, _ = a.sample(x, 0.03)
    rb, ub, pb, _ = b.sample(-x, 0.03)
    inner = slice(1, -1)  # exactly on a discontinuity the sides differ by convention
    ok = np.isclose(ra, rb, rtol=1e-10) & np.isclose(ua, -ub, rtol=1e-10, atol=1e-12) & np.isclose(pa, pb, rtol=1e-10)
    assert ok[inner].mean() > 0.998


@pytest.mark.parametrize("case", range(5))
def test_galilean_invariance(case):
    (rl, ul, pl), (rr, ur, pr) = TORO[case][:2]
    w = 3.7
    a = riemann.solve((rl, ul, pl), (rr, ur, pr))
    b = riemann.solve((rl, ul + w, pl), (rr, ur + w, pr))
    assert_allclose([b.p_star, b.rho_star_left, b.rho_star_right], [a.p_star, a.rho_star_left, a.rho_star_right], rtol=1e-12)
    assert_allclose(b.u_star, a.u_star + w, rtol=1e-12)
    x = np.linspace(-0.4, 0.4, 801)
    t = 0.02
    ra, ua, pa, _ = a.sample(x, t)
    rb, ub, pb, _ = b.sample(x + w * t, t)
    ok = np.isclose(ra, rb, rtol=1e-9) & np.isclose(ua + w, ub, rtol=1e-9) & np.isclose(pa, pb, rtol=1e-9)
    assert ok.mean() > 0.995


@pytest.mark.parametrize("case", range(5))
def test_float_matches_mpmath(case):
    left, right = TORO[case][:2]
    f = riemann.solve(left, right, gamma=1.4)
    m = riemann.solve(left, right, gamma=1.4, precision=40)
    for name in ("p_star", "u_star", "rho_star_left", "rho_star_right"):
        assert_allclose(float(getattr(f, name)), float(getattr(m, name)), rtol=1e-12, atol=1e-14)
    x = np.linspace(-0.45, 0.45, 37)
    fs = f.sample(x, 0.035)
    ms = m.sample(x, 0.035)
    for a, b in zip(fs, ms):
        assert_allclose(a, np.array(b, dtype=float), rtol=1e-12, atol=1e-14)


def test_vacuum_right_state():
    g = 1.4
    s = riemann.solve((1.0, 0.0, 1.0), (0.0, 0.0, 0.0), gamma=g)
    c = np.sqrt(g)
    assert s.vacuum and not s.vacuum_generated
    assert_allclose(s.speeds.left_tail, 2 * c / (g - 1), rtol=1e-14)  # vacuum front speed
    x = np.array([-0.5, 0.0, 0.5, 1.5])
    rho, u, p, _ = s.sample(x, 0.1)
    assert rho[-1] == 0 and p[-1] == 0
    assert rho[0] == 1.0


def test_vacuum_left_state_mirrors_right():
    a = riemann.solve((1.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    b = riemann.solve((0.0, 0.0, 0.0), (1.0, 0.0, 1.0))
    x = np.linspace(-1, 1, 201)
    ra, ua, pa, _ = a.sample(x, 0.1)
    rb, ub, pb, _ = b.sample(-x, 0.1)
    assert_allclose(ra, rb, atol=1e-14)
    assert_allclose(ua, -ub, atol=1e-14)


def test_generated_vacuum():
    g = 1.4
    # pressure positivity fails: u_R - u_L >= 2 (c_L + c_R)/(g-1)
    s = riemann.solve((1.0, -5.0, 0.4), (1.0, 5.0, 0.4), gamma=g)
    assert s.vacuum_generated and s.vacuum and s.p_star == 0
    rho, u, p, _ = s.sample(np.array([-1.0, 0.0, 1.0]), 0.05)
    assert rho[1] == 0 and p[1] == 0
    assert rho[0] == 1.0 and rho[2] == 1.0


@pytest.mark.parametrize("left,right,gamma", [
    ((1, 0, 1), (0.125, 0, 0.1), 1.0), ((-1, 0, 1), (1, 0, 1), 1.4), ((1, 0, -1), (1, 0, 1), 1.4),
    ((1, 0), (1, 0, 1), 1.4), ((0, 0, 1), (1, 0, 1), 1.4), ((float("nan"), 0, 1), (1, 0, 1), 1.4),
    ((0, 0, 0), (0, 0, 0), 1.4),
])
def test_bad_input_raises_value_error(left, right, gamma):
    with pytest.raises(ValueError):
        riemann.solve(left, right, gamma=gamma)


# -- near-vacuum states (issue 12): float64 converges, agrees with mpmath and with the
# exact vacuum solution in the limit; what float64 cannot represent is a clear error --
NEAR_VACUUM = [((1e-300, 0.0, 1e-300), (0.125, 0.0, 0.1)), ((1.0, 0.0, 1.0), (1e-300, 0.0, 1e-300)),
               ((1e-300, 0.0, 1e-300), (1e-300, 0.0, 1e-300)), ((1.0, 0.0, 1e-300), (1e-300, 0.0, 1e-300))]


@pytest.mark.parametrize("left,right", NEAR_VACUUM)
def test_near_vacuum_float_agrees_with_mpmath(left, right):
    import warnings

    x = np.linspace(-0.9, 0.9, 37)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning either
        sol = riemann.solve(left, right, gamma=1.4)
        got = sol.sample(x, 0.1)
    ref = riemann.solve(left, right, gamma=1.4, precision=30).sample(x, 0.1)
    for a, b in zip(got, ref):
        b = np.array(b, dtype=float)
        assert np.allclose(a, b, rtol=1e-9, atol=0), (a, b)


@pytest.mark.parametrize("side", ["left", "right"])
def test_near_vacuum_tends_to_the_vacuum_solution(side):
    gas, thin, empty = (1.0, 0.0, 1.0), (1e-300, 0.0, 1e-300), (0.0, 0.0, 0.0)
    args = (gas, thin) if side == "right" else (thin, gas)
    exact = (gas, empty) if side == "right" else (empty, gas)
    x = np.linspace(-0.9, 0.9, 91)
    near = riemann.solve(*args).sample(x, 0.1)
    vac = riemann.solve(*exact).sample(x, 0.1)
    front = riemann.solve(*exact).speeds.left_tail if side == "right" else riemann.solve(*exact).speeds.right_tail
    away = np.abs(x / 0.1 - front) > 0.05 * abs(front)  # the front itself moves by O(rho_thin^(...))
    assert np.allclose(near[0][away], vac[0][away], atol=1e-12)
    assert np.allclose(near[2][away], vac[2][away], atol=1e-12)


@pytest.mark.parametrize("left,right", [((1e300, 0, 1e300), (1e-300, 0, 1e-300)),
                                        ((5e-324, 0, 5e-324), (5e-324, 0, 5e-324)),
                                        ((1e-300, 0, 1e-300), (1e-300, 0, 1e300))])
def test_beyond_float64_is_a_clear_error_and_mpmath_solves_it(left, right):
    with pytest.raises(ValueError, match="precision=30"):
        riemann.solve(left, right).sample(np.array([0.1]), 0.1)
    rho, u, p, e = riemann.solve(left, right, precision=30).sample(np.array([-0.1, 0.1]), 0.1)
    assert all(mpmath.isfinite(v) and v >= 0 for v in np.concatenate([rho, p]))


def test_cli_beyond_float64_exit_2_then_precision(capsys):
    from verification.cli import main

    args = ["exact", "riemann", "--left", "1e300,0,1e300", "--right", "1e-300,0,1e-300", "--t", "0.1", "--x", "0.1"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "--precision 30" in err and len(err.strip().splitlines()) == 1
    assert main(args + ["--precision", "30", "--json"]) == 0
    assert main(args + ["--precision", "3"]) == 2
