"""The artificial viscosity of one approaching pair against the literature's formulas
written out by hand (Monaghan 1997 as in Price 2012, eqs. 101-103; Monaghan & Gingold
1983): the factors that the conservation and invariance properties cannot see (a viscosity
twice too strong conserves energy and momentum as well as the right one)."""
import numpy as np
import pytest

from reference.density import NeighbourCache
from reference.pairs.domain import Domain
from reference.forces import compute_derivatives
from reference.physics.kernels import get_kernel
from reference.physics.viscosity import Viscosity

# two particles 0.3 apart in 1-D, approaching at 2: x_ij = -0.3, v_ij = +2, w_ij = v_ij . e_ij = -2
X = np.array([[0.0], [0.3]])
V = np.array([[1.0], [-1.0]])
H = np.array([1.0, 1.0])  # support radius: q = 0.3 for both


def _dW_dr_cubic_1d(r, h):
    """M4 in the support-radius convention, 1-D: sigma = 8/3, w = (1-q)^3 - 4 (1/2-q)^3 below q = 1/2."""
    q = r / h
    dw = -3 * (1 - q) ** 2 + (12 * (0.5 - q) ** 2 if q < 0.5 else 0.0)
    return 8.0 / 3.0 / h**2 * dw


def _pair(viscosity, backend):
    domain = Domain(lower=(-5.0,), upper=(5.0,), boundary=("open",))
    cache = NeighbourCache.build(domain, X, V, H, 0.1, backend=backend)
    one = np.ones(2)
    alpha = one if viscosity is None else viscosity.initial_alpha(2)
    return compute_derivatives(get_kernel("cubic", 1), cache, one, one, H, one, one, one, 5.0 / 3.0, viscosity,
                               alpha=alpha, backend=backend)


def _by_hand(form):
    w, r, rho_bar, c_i, c_j, alpha, beta = -2.0, 0.3, 1.0, 1.0, 1.0, 1.0, 2.0
    if form == "monaghan97":
        v_sig = c_i + c_j - beta * w                      # Price (2012) eq. 103
        Pi = -0.5 * alpha * v_sig * w / rho_bar           # eq. 101-102 as Pi_ij = q_ij / rho^2
    else:
        h_bar = 0.5 * (H[0] / 2 + H[1] / 2)               # the smoothing scales, half our support radii
        mu = h_bar * w * r / (r**2 + 0.01 * h_bar**2)     # Monaghan & Gingold (1983)
        Pi = (-alpha * 0.5 * (c_i + c_j) * mu + beta * mu**2) / rho_bar
        v_sig = c_i + c_j - beta * w
    dW = _dW_dr_cubic_1d(r, 1.0)                          # both ends' h equal: the mean gradient is dW
    e_ij = -1.0                                           # (x_0 - x_1) / r
    a_0 = -1.0 * Pi * dW * e_ij                           # dv_i/dt = -sum_j m_j Pi_ij grad_i W_ij
    du_0 = 0.5 * 1.0 * Pi * w * dW                        # du_i/dt = 1/2 sum_j m_j Pi_ij v_ij . grad_i W_ij
    return Pi, v_sig, a_0, du_0


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("form", ["monaghan97", "alphabeta"])
def test_an_approaching_pair_feels_the_published_viscosity(form, backend):
    Pi, v_sig, a_0, du_0 = _by_hand(form)
    assert Pi > 0 and a_0 < 0 and du_0 > 0  # the pair is braked and heated
    with_visc = _pair(Viscosity(form=form), backend)
    without = _pair(None, backend)
    a_visc = with_visc.a[:, 0] - without.a[:, 0]
    assert a_visc[0] == pytest.approx(a_0, rel=1e-12)
    assert a_visc[1] == pytest.approx(-a_0, rel=1e-12)      # equal masses: equal and opposite
    assert with_visc.du_dt_visc == pytest.approx([du_0, du_0], rel=1e-12)
    assert with_visc.v_sig == pytest.approx([v_sig, v_sig], rel=1e-12)
    # the Monaghan form's Pi_ij itself
    got, vs = Viscosity(form=form).pi_ij(np.array([-2.0]), np.array([0.3]), 1.0, 1.0, 1.0, 1.0, H[0], H[1], 1.0)
    assert got[0] == pytest.approx(Pi, rel=1e-12) and vs[0] == pytest.approx(v_sig, rel=1e-12)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_a_receding_pair_feels_no_viscosity(backend):
    global V
    keep = V
    try:
        V = -keep  # moving apart
        with_visc, without = _pair(Viscosity(), backend), _pair(None, backend)
    finally:
        V = keep
    assert np.array_equal(with_visc.a, without.a)
    assert np.all(with_visc.du_dt_visc == 0.0)


def test_the_hand_formulas_see_a_viscosity_twice_too_strong():
    """The negative control: alpha = 2 is what a dropped factor 1/2 would give."""
    Pi, _, a_0, _ = _by_hand("monaghan97")
    doubled = _pair(Viscosity(alpha=2.0), "numpy").a[0, 0] - _pair(None, "numpy").a[0, 0]
    assert doubled == pytest.approx(2 * a_0, rel=1e-12) and doubled != pytest.approx(a_0, rel=1e-3)


def test_balsaras_factor_weighs_the_curl_against_the_divergence():
    """Balsara (1995): ``B = |div v| / (|div v| + |curl v| + 1e-4 c / h)``; the compression
    tests see no curl, so a factor that forgot it passed them."""
    div, curl = np.array([-1.0, 2.0, 0.0, -0.3]), np.array([1.0, 0.0, 3.0, 0.1])
    c, h = np.array([0.0, 0.0, 0.0, 2.0]), np.array([1.0, 1.0, 1.0, 0.5])
    expected = [0.5, 1.0, 0.0, 0.3 / (0.3 + 0.1 + 1e-4 * 2.0 / 0.5)]
    assert Viscosity(switch="balsara").balsara(div, curl, c, h) == pytest.approx(expected, rel=1e-14, abs=0)


@pytest.mark.parametrize("cd_speed, v_cd", [("cd2010", 1.0), ("signal", 2.0), ("sound", 2.0)])
def test_cullen_dehnen_alpha_decays_on_its_time_scale(cd_speed, v_cd):
    """Away from shocks (an expanding particle: alpha_loc = 0) Cullen & Dehnen's alpha
    decays as ``alpha_loc + (alpha - alpha_loc) exp(-dt / tau)``, ``tau = h / (2 ell v_sig)``,
    ell = 0.05 (the paper's signal speed, half the viscosity's; the sound-speed variant keeps
    the viscosity signal speed's tau). The compression tests only see alpha jump up."""
    visc = Viscosity(switch="cullen_dehnen", cd_speed=cd_speed)
    alpha, dt, h, v_sig, c = np.array([0.8]), 0.01, np.array([0.1]), np.array([2.0]), np.array([0.7])
    div = np.array([0.5])  # expanding
    new = visc.evolve_alpha(alpha, dt, div, np.zeros(1), c, h, v_sig, div, np.array([dt]))
    tau = h / (2 * 0.05 * v_cd)
    assert new == pytest.approx(np.maximum(alpha * np.exp(-dt / tau), visc.alpha_min), rel=1e-14)
    assert new < alpha
