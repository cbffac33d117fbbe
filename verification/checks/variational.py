"""Variational consistency: the equation of motion is minus the gradient of the
thermal energy, with h solved implicitly (physics.md sec. 3; Springel & Hernquist 2002).

For a small open system, ``E(x) = sum_j m_j u_j(rho_j(x))``, ``u_j = A_j rho_j^(gamma-1) /
(gamma - 1)``, where ``rho_j`` and ``h_j`` solve ``rho_j h_j^nu = m_j eta^nu`` exactly. We
evaluate ``E`` with mpmath (40 digits, h by Newton to 1e-35) and take its gradient by
central finite differences (step 1e-12 of the spacing: truncation ~1e-24). The code's
inviscid accelerations must satisfy ``m_i a_i = -dE/dx_i`` to 1e-8 relative. A code
without the grad-h term ``f_i`` fails by orders of magnitude (the negative control).

The kernel comes from the adapter's ``kernel`` attribute (our names); ``eta`` is read
off the code's own output (``eta = h (rho/m)^(1/nu)``, in our support-radius ``h``).
"""
from __future__ import annotations

from dataclasses import dataclass

import mpmath as mp
import numpy as np

from reference.physics.kernels import get_kernel

__all__ = ["VariationalResult", "energy_mp", "check_variational", "random_system"]

DIGITS = 40


@dataclass
class VariationalResult:
    dim: int
    n: int
    rel_error: float
    tolerance: float
    passed: bool


def _w_mp(kernel, qq):
    total = mp.mpf(0)
    for b, n, poly in kernel.pieces:
        s = mp.mpf(b) - qq
        if s > 0:
            total += s**n * sum(mp.mpf(c) * qq**k for k, c in enumerate(poly))
    return total


def _dw_mp(kernel, qq):
    total = mp.mpf(0)
    for b, n, poly in kernel.pieces:
        s = mp.mpf(b) - qq
        if s > 0:
            P = sum(mp.mpf(c) * qq**k for k, c in enumerate(poly))
            dP = sum(k * mp.mpf(c) * qq ** (k - 1) for k, c in enumerate(poly) if k > 0)
            total += -n * s ** (n - 1) * P + s**n * dP
    return total


def _solve_h(kernel, x, m, i, eta, h0):
    """Newton (with bisection safeguard) for ``rho_i(h) h^nu = m_i eta^nu`` in mpmath."""
    nu = kernel.dim
    sigma = mp.mpf(kernel.sigma)
    dists = [mp.sqrt(sum((x[i][d] - x[j][d]) ** 2 for d in range(nu))) for j in range(len(x))]
    target = m[i] * eta**nu
    lo, hi = mp.mpf(0), mp.inf
    hh = mp.mpf(h0)
    for _ in range(200):
        F = sum(m[j] * sigma * _w_mp(kernel, dists[j] / hh) for j in range(len(x))) - target
        dF = sum(m[j] * sigma * _dw_mp(kernel, dists[j] / hh) * (-dists[j] / hh**2) for j in range(len(x)))
        if F < 0:
            lo = max(lo, hh)
        else:
            hi = min(hi, hh)
        new = hh - F / dF if dF != 0 else (hh * 2)
        if not (lo < new < hi):
            new = (lo + hi) / 2 if hi != mp.inf else 2 * hh
        if abs(new - hh) < mp.mpf(10) ** (-35) * hh:
            hh = new
            break
        hh = new
    # rho h^nu = sum m_j sigma w(r/h)  ->  rho = that / h^nu
    rho = sum(m[j] * sigma * _w_mp(kernel, dists[j] / hh) for j in range(len(x))) / hh**nu
    return hh, rho


def energy_mp(kernel, x, m, A, gamma, eta, h0):
    """Total thermal energy at positions ``x`` (lists of mpf), h solved implicitly."""
    E = mp.mpf(0)
    for i in range(len(x)):
        _, rho = _solve_h(kernel, x, m, i, eta, h0[i])
        E += m[i] * A[i] * rho ** (gamma - 1) / (gamma - 1)
    return E


def random_system(dim, n, seed):
    rng = np.random.default_rng(seed)
    side = max(2, round(n ** (1 / dim)))
    g = np.arange(side) / side
    x = np.stack(np.meshgrid(*[g] * dim, indexing="ij"), -1).reshape(-1, dim)[:n]
    x = x + 0.25 / side * rng.uniform(-1, 1, x.shape)
    m = rng.uniform(0.7, 1.3, x.shape[0])
    A = rng.uniform(0.5, 1.5, x.shape[0])
    return x, m, A, side


def check_variational(code, dim, n=None, seed=0, gamma=5.0 / 3.0, tolerance=1e-8) -> VariationalResult:
    """Compare ``code``'s inviscid accelerations with ``-grad E / m`` (mpmath FD)."""
    if getattr(code, "kernel", None) is None:
        raise ValueError("the adapter declares no kernel: the variational check needs it")
    kernel = get_kernel(code.kernel, dim)
    n = n or {1: 6, 2: 9, 3: 8}[dim]
    x, m, A, side = random_system(dim, n, seed)
    h_guess = np.full(len(m), 1.5 / side)
    from verification.adapters.protocol import call_derivatives

    d = call_derivatives(code, x, np.zeros_like(x), m, A, h_guess / getattr(code, "h_to_support", 1.0), None,
                         gamma=gamma, viscous=False)
    h_sup = np.asarray(d.h) * getattr(code, "h_to_support", 1.0)
    eta_all = h_sup * (np.asarray(d.rho) / m) ** (1.0 / dim)
    eta = float(np.median(eta_all))
    with mp.workdps(DIGITS):
        X = [[mp.mpf(float(v)) for v in row] for row in x]
        M = [mp.mpf(float(v)) for v in m]
        AA = [mp.mpf(float(v)) for v in A]
        G = mp.mpf(gamma)
        ETA = mp.mpf(eta)
        H0 = [mp.mpf(float(v)) for v in h_sup]
        step = mp.mpf(10) ** -12 / side
        grad = np.zeros_like(x)
        for i in range(len(m)):
            for k in range(dim):
                Xp = [row[:] for row in X]
                Xm = [row[:] for row in X]
                Xp[i][k] += step
                Xm[i][k] -= step
                dE = (energy_mp(kernel, Xp, M, AA, G, ETA, H0) - energy_mp(kernel, Xm, M, AA, G, ETA, H0)) / (2 * step)
                grad[i, k] = float(dE)
    a_var = -grad / m[:, None]
    rel = float(np.abs(a_var - d.a).max() / np.abs(a_var).max())
    return VariationalResult(dim, len(m), rel, tolerance, rel <= tolerance)
