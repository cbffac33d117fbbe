"""SPH kernels: cubic (M4) and quintic (M6) B-splines, Wendland C2, C4, C6.

Convention
----------
Throughout sphverify ``h`` is the kernel's **compact support radius** (Dehnen & Aly
2012 call it ``H``): ``W(r, h) = sigma_nu / h^nu * w(q)``, ``q = r / h``, ``w(q) = 0``
for ``q >= 1``. The conversions from other codes' smoothing lengths are

* SWIFT: ``h_ours = kernel_gamma * h_swift`` (``Kernel gamma`` in the snapshot's
  ``HydroScheme`` group; 1.732051 for M4 in 1-D, 1.825742 in 3-D; Dehnen & Aly 2012);
* Phantom: ``h_ours = R_kern * h_phantom`` (2 for M4 and the Wendland kernels, 3 for M6);
* GADGET-2/GIZMO: ``SmoothingLength`` is already the support radius (factor 1).

:data:`CONVERSIONS` holds these factors. The normalisation ``sigma_nu`` is computed
at import by Gauss-Legendre quadrature of the polynomial pieces (exact for them), and is checked against Dehnen
& Aly (2012), Table 1 in the tests and symbolically in :mod:`verification.symbolic`.

Kernel forms (Dehnen & Aly 2012, Table 1, written in ``q = r/h``):

* M4: ``(1-q)_+^3 - 4 (1/2-q)_+^3``
* M6: ``(1-q)_+^5 - 6 (2/3-q)_+^5 + 15 (1/3-q)_+^5``
* Wendland C2: 1-D ``(1-q)_+^3 (1+3q)``; 2-D/3-D ``(1-q)_+^4 (1+4q)``
* Wendland C4: 1-D ``(1-q)_+^5 (1+5q+8q^2)``; 2-D/3-D ``(1-q)_+^6 (1+6q+35/3 q^2)``
* Wendland C6: 1-D ``(1-q)_+^7 (1+7q+19q^2+21q^3)``; 2-D/3-D ``(1-q)_+^8 (1+8q+25q^2+32q^3)``
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import polynomial as P

__all__ = ["Kernel", "get_kernel", "KERNELS", "CONVERSIONS", "SURFACE"]

SURFACE = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}  # area of the unit sphere in nu dims
# support radius over each code's smoothing length (see module docstring)
CONVERSIONS = {
    "phantom": {"cubic": 2.0, "quintic": 3.0, "wendland2": 2.0, "wendland4": 2.0, "wendland6": 2.0},
    "gadget": {k: 1.0 for k in ("cubic", "quintic", "wendland2", "wendland4", "wendland6")},
}


@dataclass(frozen=True)
class Kernel:
    """A kernel in one dimension ``dim``.

    The shape ``w(q)`` is a sum of truncated-power pieces ``coef * (b - q)_+^n * poly(q)``:
    ``pieces`` is a tuple of ``(b, n, poly_coefficients_low_to_high)``.

    Attributes
    ----------
    name : str
    dim : int
    pieces : tuple
    smoothness : int
        Number of continuous derivatives at the break points (C^k), declared.
    eta : float
        Default ``h = eta (m/rho)^(1/nu)`` in our (support radius) convention.
    sigma : float
        Normalisation, ``int W dV = 1``.
    w0 : float
        The shape at ``q = 0``.
    """

    name: str
    dim: int
    pieces: tuple
    smoothness: int
    eta: float
    sigma: float = field(init=False)
    w0: float = field(init=False)

    def __post_init__(self):
        if self.dim not in (1, 2, 3):
            raise ValueError(f"dimension must be 1, 2 or 3, got {self.dim}")
        total = 0.0
        nodes, weights = np.polynomial.legendre.leggauss(16)  # exact to degree 31
        for b, n, poly in self.pieces:
            # int_0^b (b-q)^n poly(q) q^(nu-1) dq, a polynomial: Gauss-Legendre is exact
            q = 0.5 * b * (nodes + 1.0)
            total += 0.5 * b * np.sum(weights * (b - q) ** n * P.polyval(q, poly) * q ** (self.dim - 1))
        object.__setattr__(self, "sigma", 1.0 / (SURFACE[self.dim] * total))
        object.__setattr__(self, "w0", float(self.w(np.array([0.0]))[0]))  # read at every density sum

    # -- the shape and its derivative in q ---------------------------------------
    def w(self, q):
        """Dimensionless shape ``w(q)``; zero for ``q >= 1``."""
        return self.w_and_dw(q)[0]

    def dw_dq(self, q):
        """``dw/dq`` alone (what the force loop needs): ``sum s^(n-1) (s P' - n P)``."""
        q = np.asarray(q, dtype=float)
        dw = np.zeros(q.shape)
        for b, n, poly in self.pieces:
            s = np.maximum(b - q, 0.0)
            sn1 = _int_power(s, n - 1)
            if len(poly) == 1:
                sn1 *= -poly[0] * n
                dw += sn1
            else:
                Pq = _horner(q, poly)
                dP = _horner(q, [k * a for k, a in enumerate(poly)][1:])
                dP *= s
                Pq *= n
                dP -= Pq
                dP *= sn1
                dw += dP
        return dw

    def w_and_dw(self, q):
        """``w(q)`` and ``dw/dq`` together: per piece ``s = (b - q)_+``, ``s^(n-1)`` once,
        ``w += s^(n-1) s P(q)``, ``dw += s^(n-1) (s P'(q) - n P(q))`` (Horner for P)."""
        q = np.asarray(q, dtype=float)
        w = np.zeros(q.shape)
        dw = np.zeros(q.shape)
        for b, n, poly in self.pieces:
            s = np.maximum(b - q, 0.0)
            sn1 = _int_power(s, n - 1)
            if len(poly) == 1:  # c s^n and -n c s^(n-1), in place (the density passes' hottest line)
                c = poly[0]
                term = c * sn1
                term *= s
                w += term
                sn1 *= c * n
                dw -= sn1
            else:
                Pq = _horner(q, poly)
                dP = _horner(q, [k * a for k, a in enumerate(poly)][1:])
                tmp = sn1 * s
                w += tmp * Pq
                dw += sn1 * (s * dP - n * Pq)
        return w, dw

    # -- W and its derivatives ----------------------------------------------------
    def W(self, r, h):
        """``W(r, h) = sigma / h^nu w(r/h)``. ``r``, ``h`` broadcast."""
        h = np.asarray(h, dtype=float)
        return self.sigma / h**self.dim * self.w(np.asarray(r) / h)

    def dW_dr(self, r, h):
        h = np.asarray(h, dtype=float)
        return self.sigma / h ** (self.dim + 1) * self.dw_dq(np.asarray(r) / h)

    def dW_dh(self, r, h):
        """``dW/dh = -(nu W + r dW/dr) / h``."""
        h = np.asarray(h, dtype=float)
        q = np.asarray(r) / h
        w, dw = self.w_and_dw(q)
        return -self.sigma / h ** (self.dim + 1) * (self.dim * w + q * dw)

    def W_and_derivatives(self, r, h):
        """``W``, ``dW/dr`` and ``dW/dh`` in one pass (the shape evaluated once)."""
        h = np.asarray(h, dtype=float)
        q = np.asarray(r) / h
        w, dw = self.w_and_dw(q)
        inv = self.sigma / h**self.dim
        return inv * w, inv / h * dw, -inv / h * (self.dim * w + q * dw)

    @property
    def W0(self) -> float:
        """``W(0, h) h^nu``: the self contribution's coefficient."""
        return self.sigma * self.w0

    @property
    def swift_gamma(self) -> float:
        """SWIFT's ``Kernel gamma``: the support radius over SWIFT's ``h``, which is twice
        the kernel's standard deviation per axis (Dehnen & Aly 2012, eq. 3 and Table 1):
        ``h = 2 sqrt(int r^2 W dV / nu)``."""
        nodes, weights = np.polynomial.legendre.leggauss(16)
        second = 0.0
        for b, n, poly in self.pieces:
            q = 0.5 * b * (nodes + 1.0)
            second += 0.5 * b * np.sum(weights * (b - q) ** n * P.polyval(q, poly) * q ** (self.dim + 1))
        variance = SURFACE[self.dim] * self.sigma * second / self.dim
        return 1.0 / (2.0 * math.sqrt(variance))

    def neighbours(self, eta: float | None = None) -> float:
        """Mean neighbour number (particles inside the support) for ``eta``."""
        eta = self.eta if eta is None else eta
        return {1: 2.0, 2: math.pi, 3: 4.0 * math.pi / 3.0}[self.dim] * eta**self.dim

    @property
    def least_eta(self) -> float:
        """The ``eta`` below which ``rho h^nu = m eta^nu`` has no solution: a particle's own
        kernel alone gives ``rho h^nu >= m sigma w(0)`` at every ``h``, so with a smaller
        ``eta`` the iteration only shrinks ``h`` towards zero (a 3-D cubic spline: 1.37,
        about 11 neighbours, against the default 2.43 and its 60)."""
        return float((self.sigma * self.w0) ** (1.0 / self.dim))

    def check_eta(self, eta: float) -> None:
        """ValueError, saying why, for an ``eta`` at or below :attr:`least_eta`."""
        if not eta > self.least_eta:
            raise ValueError(f"eta = {eta:g} leaves the {self.name} kernel in {self.dim}-D no smoothing length: "
                             f"a particle's own kernel alone makes rho h^{self.dim} exceed m eta^{self.dim} "
                             f"below eta = {self.least_eta:.4g}; eta is the support radius over the particle "
                             f"spacing (default {self.eta:.4g}, about {self.neighbours():.0f} neighbours)")


def _int_power(s, k):
    """``s**k`` for a small integer ``k >= 0`` by repeated multiplication."""
    if k == 0:
        return np.ones_like(s)
    out = s * s if k >= 2 else s.copy()
    for _ in range(k - 2):
        out *= s
    return out


def _horner(q, coefficients):
    """Polynomial with coefficients low to high at ``q``."""
    out = np.full(q.shape, float(coefficients[-1]))
    for c in coefficients[-2::-1]:
        out *= q
        out += c
    return out


def _spline_m4():
    return ((1.0, 3, [1.0]), (0.5, 3, [-4.0]))


def _spline_m6():
    return ((1.0, 5, [1.0]), (2.0 / 3.0, 5, [-6.0]), (1.0 / 3.0, 5, [15.0]))


_WENDLAND = {  # name: {1: (n, poly), 2/3: (n, poly)}
    "wendland2": {1: (3, [1.0, 3.0]), 3: (4, [1.0, 4.0])},
    "wendland4": {1: (5, [1.0, 5.0, 8.0]), 3: (6, [1.0, 6.0, 35.0 / 3.0])},
    "wendland6": {1: (7, [1.0, 7.0, 19.0, 21.0]), 3: (8, [1.0, 8.0, 25.0, 32.0])},
}
_SMOOTH = {"cubic": 2, "quintic": 4, "wendland2": 2, "wendland4": 4, "wendland6": 6}
# default eta (support radius over the mean spacing), per kernel and dimension: about
# 1.2 (M4) / 1.0 (M6) spacings in Phantom's h, more for the Wendland kernels as Dehnen &
# Aly (2012) recommend (3-D neighbour numbers ~60, ~113, ~113, ~180, ~268). For M4 the
# value is placed where a uniform cubic lattice's SPH density is exact (1-D: 2.0, bias 0;
# 2-D: 2.3718, 3-D: 2.4341, bias < 1e-6; at 2.4 the biases are 1.8e-3, -2.4e-4, 8e-4):
# that bias does not shrink with resolution and would floor every convergence study (the
# 1-D Sod L1 order drops from ~0.9 to ~0.55 beyond 1000 particles with eta = 2.4). The
# Wendland kernels' lattice density is biased high (~1e-3) at every eta (Dehnen & Aly
# 2012, sec. 2.4); the quintic's is below 1e-4 at 3.0.
_ETA = {
    "cubic": {1: 2.0, 2: 2.3718, 3: 2.4341},
    "quintic": {1: 3.0, 2: 3.0, 3: 3.0},
    "wendland2": {1: 2.4, 2: 2.8, 3: 3.0},
    "wendland4": {1: 2.8, 2: 3.2, 3: 3.5},
    "wendland6": {1: 3.2, 2: 3.6, 3: 4.0},
}
KERNELS = tuple(_SMOOTH)
_ALIASES = {"m4": "cubic", "cubic_spline": "cubic", "m6": "quintic", "quintic_spline": "quintic",
            "c2": "wendland2", "c4": "wendland4", "c6": "wendland6",
            "wendland_c2": "wendland2", "wendland_c4": "wendland4", "wendland_c6": "wendland6"}


def get_kernel(name: str, dim: int) -> Kernel:
    """The kernel ``name`` (``cubic``/``m4``, ``quintic``/``m6``, ``wendland2``/``c2``,
    ``wendland4``/``c4``, ``wendland6``/``c6``) normalised in ``dim`` dimensions."""
    key = _ALIASES.get(str(name).lower(), str(name).lower())
    if key not in _SMOOTH:
        raise ValueError(f"unknown kernel {name!r}; choose one of {', '.join(KERNELS)}")
    if dim not in (1, 2, 3):
        raise ValueError(f"dimension must be 1, 2 or 3, got {dim}")
    return _build(key, int(dim))


_CACHE: dict = {}


def _build(key, dim):
    if (key, dim) not in _CACHE:
        if key == "cubic":
            pieces = _spline_m4()
        elif key == "quintic":
            pieces = _spline_m6()
        else:
            n, poly = _WENDLAND[key][1 if dim == 1 else 3]
            pieces = ((1.0, n, poly),)
        _CACHE[key, dim] = Kernel(key, dim, pieces, _SMOOTH[key], _ETA[key][dim])
    return _CACHE[key, dim]
