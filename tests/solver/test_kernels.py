"""Kernels: normalisation constants (Dehnen & Aly 2012, Table 1), moments, derivatives."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import integrate

from reference.physics.kernels import KERNELS, SURFACE, get_kernel

# sigma for W = sigma/h^nu w(r/h), h the support radius (Dehnen & Aly 2012, Table 1)
SIGMA = {
    "cubic": (8 / 3, 80 / (7 * math.pi), 16 / math.pi),
    "quintic": (3**5 / 40, 3**7 * 7 / (478 * math.pi), 3**7 / (40 * math.pi)),
    "wendland2": (5 / 4, 7 / math.pi, 21 / (2 * math.pi)),
    "wendland4": (3 / 2, 9 / math.pi, 495 / (32 * math.pi)),
    "wendland6": (55 / 32, 78 / (7 * math.pi), 1365 / (64 * math.pi)),
}


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_normalisation_matches_published(name, dim):
    k = get_kernel(name, dim)
    assert_allclose(k.sigma, SIGMA[name][dim - 1], rtol=1e-13)
    h = 0.37
    val, _ = integrate.quad(lambda r: k.W(r, h) * SURFACE[dim] * r ** (dim - 1), 0, h, epsabs=0, epsrel=1e-12,
                            points=[h / 3, h / 2, 2 * h / 3])
    assert_allclose(val, 1.0, rtol=1e-10)


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_derivatives_and_support(name, dim):
    k = get_kernel(name, dim)
    r = np.linspace(0.0, 1.3, 1301)
    h = 1.1
    eps = 1e-6
    assert_allclose(k.dW_dr(r[1:-1], h), (k.W(r[1:-1] + eps, h) - k.W(r[1:-1] - eps, h)) / (2 * eps), atol=1e-6)
    assert_allclose(k.dW_dh(r, h), (k.W(r, h + eps) - k.W(r, h - eps)) / (2 * eps), atol=1e-6)
    assert np.all(k.W(r[r >= h], h) == 0) and np.all(k.dW_dr(r[r >= h], h) == 0)
    assert np.all(k.W(r, h) >= 0)
    assert np.all(np.diff(k.W(r, h)) <= 1e-15)  # monotone non-increasing
    W, dWr, dWh = k.W_and_derivatives(r, h)
    assert_allclose(W, k.W(r, h), rtol=1e-15)
    assert_allclose(h * dWh, -(dim * W + r * dWr), rtol=1e-13, atol=1e-13)


def test_unknown_kernel():
    with pytest.raises(ValueError):
        get_kernel("gaussian", 3)
    with pytest.raises(ValueError):
        get_kernel("cubic", 4)


def test_swift_kernel_gamma_matches_dehnen_aly_table_1():
    """Support radius over SWIFT's h (twice the per-axis standard deviation): the values
    SWIFT writes as 'Kernel gamma' (Dehnen & Aly 2012, Table 1; SWIFT's kernel_hydro.h)."""
    from reference.physics.kernels import get_kernel

    table = {"cubic": (1.732051, 1.778002, 1.825742), "quintic": (2.121321, 2.158131, 2.195775),
             "wendland2": (1.620185, 1.897367, 1.936492), "wendland4": (1.936492, 2.171239, 2.207940),
             "wendland6": (2.207940, 2.415230, 2.449490)}
    for name, values in table.items():
        for dim, value in zip((1, 2, 3), values):
            assert abs(get_kernel(name, dim).swift_gamma - value) < 3e-6, (name, dim)


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("name", ["cubic", "quintic", "wendland2", "wendland4", "wendland6"])
def test_least_eta_is_where_a_particle_s_own_kernel_fills_rho_h_nu(name, dim):
    """``least_eta``: with no neighbour inside the support, the density sum is the particle's
    own kernel, ``rho h^nu = m sigma w(0)`` (summed here over a lattice at an ``h`` below
    its spacing); the density equation needs ``eta^nu`` above that. The h iteration is
    refused below it and solves it just above."""
    from reference.density import compute_density
    from reference.pairs.domain import Domain

    k = get_kernel(name, dim)
    n = 6
    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(*[g] * dim, indexing="ij"), -1).reshape(-1, dim)
    m = np.full(x.shape[0], 1.0 / x.shape[0])
    domain = Domain((0.0,) * dim, (1.0,) * dim, ("periodic",) * dim)
    tiny = np.full(x.shape[0], 0.5 / n)  # support below the spacing: only the self term
    alone = compute_density(k, domain, x, np.zeros_like(x), m, tiny, fixed_h=True)
    np.testing.assert_allclose(alone.rho * tiny**dim / m, k.least_eta**dim, rtol=1e-13)
    with pytest.raises(ValueError, match="no smoothing length"):
        compute_density(k, domain, x, np.zeros_like(x), m, tiny, eta=k.least_eta * (1 - 1e-9))
    ok = compute_density(k, domain, x, np.zeros_like(x), m, tiny, eta=1.05 * k.least_eta)
    assert ok.unconverged.size == 0 and np.all(ok.h > 0.5 / n)
    np.testing.assert_allclose(ok.rho * ok.h**dim, m * (1.05 * k.least_eta) ** dim, rtol=1e-9)
