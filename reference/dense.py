"""The O(N^2) all-pairs oracle: the same equations as the fast path written with full
matrices, small and obviously right, for tests only (N up to a few hundred).

The smoothing length is found by plain bisection on ``rho(h) h^nu = m eta^nu`` (a
different algorithm from the fast path's Newton), so agreement checks both.
"""
from __future__ import annotations

import numpy as np

from .physics.kernels import Kernel

__all__ = ["dense_separations", "dense_density", "dense_solve_h", "dense_derivatives"]


def dense_separations(x, periodic):
    """All-pairs ``x_ij`` (N, N, dim) with minimum image, and ``r_ij`` (N, N)."""
    x_ij = x[:, None, :] - x[None, :, :]
    for d, L in enumerate(periodic):
        if L > 0:
            x_ij[..., d] -= L * np.rint(x_ij[..., d] / L)
    return x_ij, np.sqrt((x_ij**2).sum(-1))


def dense_density(kernel: Kernel, x, m, h, periodic):
    """Gather density ``rho_i = sum_j m_j W(r_ij, h_i)`` and ``d rho_i / d h_i``."""
    _, r = dense_separations(x, periodic)
    rho = (m[None, :] * kernel.W(r, h[:, None])).sum(1)
    drho = (m[None, :] * kernel.dW_dh(r, h[:, None])).sum(1)
    return rho, drho


def dense_solve_h(kernel: Kernel, x, m, eta, periodic, iters=200):
    """``h`` with ``rho(h) h^nu = m eta^nu`` by bisection, vectorised over particles."""
    nu = kernel.dim
    _, r = dense_separations(x, periodic)
    target = m * eta**nu
    lo = np.full(len(m), 1e-12)
    hi = np.full(len(m), r.max() * 2 + 1.0)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        F = (m[None, :] * kernel.W(r, mid[:, None])).sum(1) * mid**nu - target
        lo = np.where(F < 0, mid, lo)
        hi = np.where(F < 0, hi, mid)
    return 0.5 * (lo + hi)


def dense_derivatives(kernel: Kernel, x, v, m, h, A, gamma, periodic, *, alpha=None, beta=2.0):
    """Accelerations and ``du/dt`` (entropy formulation, physics.md sec. 3-4, the
    Monaghan 1997 viscosity with constant ``alpha`` if given), all pairs at once."""
    nu = kernel.dim
    x_ij, r = dense_separations(x, periodic)
    rho, drho = dense_density(kernel, x, m, h, periodic)
    f = 1.0 / (1.0 + h / (nu * rho) * drho)
    P = A * rho**gamma
    c = np.sqrt(gamma * P / rho)
    with np.errstate(invalid="ignore", divide="ignore"):
        e = np.where(r[..., None] > 0, x_ij / r[..., None], 0.0)
    gradW_i = kernel.dW_dr(r, h[:, None])[..., None] * e   # grad_i W_ij(h_i)
    gradW_j = kernel.dW_dr(r, h[None, :])[..., None] * e   # grad_i W_ij(h_j)
    fP = f * P / rho**2
    a = -(m[None, :, None] * (fP[:, None, None] * gradW_i + fP[None, :, None] * gradW_j)).sum(1)
    v_ij = v[:, None, :] - v[None, :, :]
    du = fP * (m[None, :] * (v_ij * gradW_i).sum(-1)).sum(1)
    if alpha is not None:
        w = (v_ij * e).sum(-1)
        mu = np.minimum(w, 0.0)
        vsig = c[:, None] + c[None, :] - beta * mu
        Pi = -0.5 * alpha * vsig * mu / (0.5 * (rho[:, None] + rho[None, :]))
        gradWbar = 0.5 * (gradW_i + gradW_j)
        a -= (m[None, :, None] * Pi[..., None] * gradWbar).sum(1)
        du += 0.5 * (m[None, :] * Pi * (v_ij * gradWbar).sum(-1)).sum(1)
    return rho, f, a, du
