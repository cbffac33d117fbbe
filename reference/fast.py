"""The compiled backend: the same pair sums as :mod:`.density` and :mod:`.forces`, as numba
loops over the pair list.

The NumPy code is the reference and the documentation of every sum; this module repeats
them pair by pair (each unordered pair visited once, both ends updated: a serial
symmetric loop, so no scatter races and no per-chunk temporaries) and is verified
against it to round-off (``tests/test_fast.py``: density, ``h``, ``f``, accelerations,
``du/dt`` in 1-3-D, periodic/open/walls, viscous/inviscid, every switch). The negative
controls (``fault``, ``antisymmetric=False``) exist only in the NumPy code, which runs
them whatever the backend.

``available()`` tells whether numba can be imported; :func:`resolve` turns ``"auto"``
into ``"numba"`` when it can, else ``"numpy"`` with a one-line notice on stderr. The
first call compiles (cached on disk by numba's ``cache=True``); :func:`warm_up` does it
ahead and returns the seconds it took, which benchmarks report apart from run time.
"""
from __future__ import annotations

import sys
import time

import numpy as np

__all__ = ["available", "resolve", "warm_up", "density_sums", "force_sums", "gradient_sums"]

BACKENDS = ("auto", "numpy", "numba")
_NOTICE = {"shown": False}

try:  # numba is a core dependency; a platform without wheels falls back to NumPy
    import numba as _nb
except ImportError:  # pragma: no cover - exercised only where numba cannot be installed
    _nb = None


def available() -> bool:
    return _nb is not None


def resolve(backend: str) -> str:
    """``"auto"`` -> ``"numba"`` if importable, else ``"numpy"`` (with a notice, once)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "numpy":
        return "numpy"
    if _nb is None:
        if backend == "numba":
            raise ValueError("backend 'numba' asked for, but numba cannot be imported here: "
                             "pip install numba, or --backend numpy")
        if not _NOTICE["shown"]:
            print("sphverify: numba is not available; using the NumPy backend (slower)", file=sys.stderr)
            _NOTICE["shown"] = True
        return "numpy"
    return "numba"


def kernel_table(kernel):
    """A kernel's truncated-power pieces as arrays for the compiled loops:
    ``b`` (k,), ``n`` (k,), ``coef`` (k, d) low-to-high polynomial coefficients (zero-padded)."""
    pieces = kernel.pieces
    deg = max(len(p[2]) for p in pieces)
    b = np.array([p[0] for p in pieces], float)
    n = np.array([p[1] for p in pieces], np.int64)
    coef = np.zeros((len(pieces), deg))
    for k, p in enumerate(pieces):
        coef[k, : len(p[2])] = p[2]
    return b, n, coef


if _nb is not None:
    _jit = _nb.njit(cache=True, fastmath=False, nogil=True)

    @_jit
    def _w_dw(q, b, n, coef):
        """``w(q)`` and ``dw/dq``: per piece ``s = (b - q)_+``, ``w += s^n P(q)``,
        ``dw += s^(n-1) (s P'(q) - n P(q))`` (as ``Kernel.w_and_dw``)."""
        w = 0.0
        dw = 0.0
        for k in range(b.shape[0]):
            s = b[k] - q
            if s <= 0.0:
                continue
            nk = n[k]
            sn1 = 1.0
            for _ in range(nk - 1):
                sn1 *= s
            d = coef.shape[1]
            P = 0.0  # P(q) and P'(q) by Horner, coefficients low to high
            for c in range(d - 1, -1, -1):
                P = P * q + coef[k, c]
            dP = 0.0
            for c in range(d - 1, 0, -1):
                dP = dP * q + c * coef[k, c]
            w += sn1 * s * P
            dw += sn1 * (s * dP - nk * P)
        return w, dw

    @_jit
    def _density(i_arr, j_arr, r_arr, m, h, sigma, nu, gather, b, n, coef):
        n_ext = m.shape[0]
        rho = np.zeros(n_ext)
        drho = np.zeros(n_ext)
        inv_h = 1.0 / h
        norm = sigma * inv_h**nu
        for k in range(i_arr.shape[0]):
            i = i_arr[k]
            j = j_arr[k]
            r = r_arr[k]
            qi = r * inv_h[i]
            qj = r * inv_h[j]
            wi, dwi = _w_dw(qi, b, n, coef)
            wj, dwj = _w_dw(qj, b, n, coef)
            if gather:
                rho[i] += m[j] * norm[i] * wi
                rho[j] += m[i] * norm[j] * wj
                drho[i] += m[j] * norm[i] * inv_h[i] * (nu * wi + qi * dwi)
                drho[j] += m[i] * norm[j] * inv_h[j] * (nu * wj + qj * dwj)
            else:
                rho[i] += m[j] * norm[j] * wj
                rho[j] += m[i] * norm[i] * wi
        return rho, drho

    @_jit
    def _forces(i_arr, j_arr, r_arr, x_ij, v_ext, parent, inv_h, dnorm, fP, m, c, rho, h, alpha, alpha_const,
                balsara, visc_form, beta, eps, viscous, b, n, coef):
        n_ext, dim = v_ext.shape
        a = np.zeros((n_ext, dim))
        du = np.zeros(n_ext)
        duv = np.zeros(n_ext)
        vsig = np.zeros(n_ext)
        use_alpha = alpha.shape[0] > 0
        use_bals = balsara.shape[0] > 0
        for k in range(i_arr.shape[0]):
            i = i_arr[k]
            j = j_arr[k]
            pi = parent[i]
            pj = parent[j]
            r = r_arr[k]
            inv_r = 1.0 / r if r > 0.0 else 1.0
            w = 0.0
            for d in range(dim):
                w += (v_ext[i, d] - v_ext[j, d]) * x_ij[d, k]
            w *= inv_r
            qi = r * inv_h[pi]
            qj = r * inv_h[pj]
            _, dwi = _w_dw(qi, b, n, coef)
            _, dwj = _w_dw(qj, b, n, coef)
            dWi = dwi * dnorm[pi]
            dWj = dwj * dnorm[pj]
            Ti = fP[pi] * dWi
            Tj = fP[pj] * dWj
            T = Ti + Tj
            if viscous:
                a_ij = 0.5 * (alpha[pi] + alpha[pj]) if use_alpha else alpha_const
                mu = w if w < 0.0 else 0.0
                rho_bar = 0.5 * (rho[pi] + rho[pj])
                vs = c[pi] + c[pj] - beta * mu
                if visc_form == 0:  # Monaghan (1997)
                    Pi_ij = -0.5 * a_ij * vs * mu / rho_bar
                else:  # Monaghan & Gingold (1983)
                    hbar = 0.25 * (h[pi] + h[pj])
                    mu_ab = hbar * mu * r / (r * r + eps * hbar * hbar)
                    Pi_ij = (-a_ij * 0.5 * (c[pi] + c[pj]) * mu_ab + beta * mu_ab * mu_ab) / rho_bar
                if use_bals:
                    Pi_ij *= 0.5 * (balsara[pi] + balsara[pj])
                V = 0.5 * Pi_ij * (dWi + dWj)
                T += V
                heat = 0.5 * V * w
                duv[i] += m[pj] * heat
                duv[j] += m[pi] * heat
            else:
                vs = c[pi] + c[pj]
            si = m[pj] * T * inv_r
            sj = m[pi] * T * inv_r
            for d in range(dim):
                a[i, d] -= si * x_ij[d, k]
                a[j, d] += sj * x_ij[d, k]
            du[i] += m[pj] * w * Ti
            du[j] += m[pi] * w * Tj
            if qi < 1.0 or qj < 1.0:
                if vs > vsig[i]:
                    vsig[i] = vs
                if vs > vsig[j]:
                    vsig[j] = vs
        return a, du, duv, vsig

    @_jit
    def _gradients(i_arr, j_arr, r_arr, x_ij, v_ext, parent, m, h, sigma, nu, b, n, coef):
        n_ext, dim = v_ext.shape
        grad = np.zeros((n_ext, dim * dim))
        for k in range(i_arr.shape[0]):
            i = i_arr[k]
            j = j_arr[k]
            pi = parent[i]
            pj = parent[j]
            r = r_arr[k]
            inv_r = 1.0 / r if r > 0.0 else 1.0
            _, dwi = _w_dw(r / h[pi], b, n, coef)
            _, dwj = _w_dw(r / h[pj], b, n, coef)
            wi = m[pj] * sigma / h[pi] ** (nu + 1) * dwi
            wj = m[pi] * sigma / h[pj] ** (nu + 1) * dwj
            for a_ in range(dim):
                va = v_ext[i, a_] - v_ext[j, a_]
                for b_ in range(dim):
                    o = va * x_ij[b_, k] * inv_r
                    grad[i, a_ * dim + b_] += o * wi
                    grad[j, a_ * dim + b_] += o * wj
        return grad


def density_sums(kernel, pairs, m_ext, h_ext, gather=True):
    """Pair parts of ``rho`` and ``-d rho/d h`` (self terms added by the caller), as
    :func:`reference.density.density_sums`."""
    b, n, coef = kernel_table(kernel)
    return _density(pairs.i, pairs.j, pairs.r_ij, np.ascontiguousarray(m_ext, float),
                    np.ascontiguousarray(h_ext, float), float(kernel.sigma), int(kernel.dim), bool(gather),
                    b, n, coef)


def force_sums(kernel, pairs, v_ext, parent, inv_h, dnorm, fP, m, c, rho, h, alpha, alpha_const, balsara,
               viscosity):
    """Pair sums of :func:`reference.forces.compute_derivatives` (per extended particle)."""
    b, n, coef = kernel_table(kernel)
    empty = np.empty(0)
    viscous = viscosity is not None
    form = 0 if (not viscous or viscosity.form == "monaghan97") else 1
    return _forces(pairs.i, pairs.j, pairs.r_ij, pairs.x_ij, np.ascontiguousarray(v_ext, float), parent,
                   inv_h, dnorm, fP, m, c, rho, h,
                   empty if alpha is None else np.ascontiguousarray(alpha, float),
                   0.0 if alpha_const is None else float(alpha_const),
                   empty if balsara is None else np.ascontiguousarray(balsara, float), form,
                   viscosity.beta if viscous else 0.0, viscosity.epsilon if viscous else 0.0, viscous, b, n, coef)


def gradient_sums(kernel, pairs, v_ext, parent, m, h):
    b, n, coef = kernel_table(kernel)
    return _gradients(pairs.i, pairs.j, pairs.r_ij, pairs.x_ij, np.ascontiguousarray(v_ext, float), parent,
                      m, h, float(kernel.sigma), int(kernel.dim), b, n, coef)


def warm_up() -> float:
    """Compile (or load from numba's cache) every loop; the seconds it took."""
    if _nb is None:
        return 0.0
    from .kernels import get_kernel
    from .neighbours import find_pairs
    from .viscosity import Viscosity

    t0 = time.perf_counter()
    x = np.linspace(0.0, 1.0, 8)[:, None]
    pairs = find_pairs(x, np.full(8, 0.3), np.zeros(1))
    k = get_kernel("cubic", 1)
    ones = np.ones(8)
    parent = np.arange(8, dtype=np.int64)
    density_sums(k, pairs, ones, ones * 0.3)
    for visc in (None, Viscosity()):
        force_sums(k, pairs, np.zeros((8, 1)), parent, ones, ones, ones, ones, ones, ones, ones, None, 1.0, None, visc)
    gradient_sums(k, pairs, np.zeros((8, 1)), parent, ones, ones * 0.3)
    return time.perf_counter() - t0
