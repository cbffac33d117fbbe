"""Exact solution of the Riemann problem for the 1-D Euler equations, ideal gas.

The method is that of Toro, *Riemann Solvers and Numerical Methods for Fluid
Dynamics*, 3rd ed. (2009), chapter 4:

* the star pressure ``p*`` is the root of the pressure function
  ``f(p) = f_L(p) + f_R(p) + (u_R - u_L)`` (Toro eq. 4.5), with the shock branch
  (eq. 4.6, ``p > p_K``) and the rarefaction branch (eq. 4.7, ``p <= p_K``);
* the root is found by Newton-Raphson (Toro sec. 4.3.2) from the adaptive
  PVRS / two-rarefaction / two-shock guess (Toro sec. 9.5), safeguarded by a
  bracket: ``f`` is monotone increasing and concave, so a step that leaves the
  bracket is replaced by bisection;
* ``u* = (u_L + u_R + f_R(p*) - f_L(p*)) / 2`` (eq. 4.9);
* sampling follows Toro sec. 4.5, and the vacuum cases follow sec. 4.6: a vacuum
  state on the right (eq. 4.76), on the left (eq. 4.79), or generated in the
  middle when the pressure-positivity condition (eq. 4.40)
  ``2 (c_L + c_R) / (gamma - 1) <= u_R - u_L`` holds.

The same code runs in float64 and, with ``precision=`` (decimal digits), in
mpmath arithmetic: every formula is written once against a small arithmetic
backend (:class:`_FloatMath` or :class:`_MPMath`).

In a vacuum region ``rho = p = e = 0`` and the velocity is reported as 0 (it is
undefined there).  For a generated vacuum the star state does not exist:
``p_star = rho_star_left = rho_star_right = 0`` and ``u_star`` is NaN.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._validate import check_gamma, parse_state

__all__ = ["RiemannSolution", "WaveSpeeds", "solve"]


_GUARD_DIGITS = 10  # extra working digits of the mpmath path beyond those asked for


class _FloatMath:
    """float64 arithmetic: scalars with :mod:`math`, arrays with numpy."""

    precision = None

    @staticmethod
    def num(x):
        return float(x)

    @staticmethod
    def sqrt(x):
        return math.sqrt(x)

    @staticmethod
    def array(x):
        return np.asarray(x, dtype=float)

    @staticmethod
    def asqrt(a):
        return np.sqrt(a)

    eps = np.finfo(float).eps
    nan = math.nan


class _MPMath:
    """mpmath arithmetic at the working precision; arrays are numpy object arrays.
    mpmath is imported only here, when a precision is asked for: float64 solutions (the
    error of every solver run) never load it."""

    def __init__(self, digits: int):
        import mpmath

        self.precision = int(digits)
        self.eps = mpmath.mpf(10) ** (-self.precision)
        self.nan = mpmath.mpf("nan")

    @staticmethod
    def num(x):
        import mpmath

        return mpmath.mpf(x)

    @staticmethod
    def sqrt(x):
        import mpmath

        return mpmath.sqrt(x)

    @classmethod
    def array(cls, x):
        flat = [cls.num(v) for v in np.ravel(np.asarray(x, dtype=object))]
        return np.array(flat, dtype=object).reshape(np.shape(x))

    def asqrt(self, a):
        return np.frompyfunc(self.sqrt, 1, 1)(a)


class FloatRangeError(ValueError):
    """States whose solution float64 cannot represent or resolve (the mpmath path can)."""


@dataclass(frozen=True)
class WaveSpeeds:
    """Speeds of the wave fronts, left to right.

    For a shock, head and tail are both the shock speed. For a wave running into
    vacuum, the tail is the speed of the vacuum front. ``contact`` is NaN when a
    vacuum is generated.
    """

    left_head: Any
    left_tail: Any
    contact: Any
    right_tail: Any
    right_head: Any


@dataclass(frozen=True)
class RiemannSolution:
    """The exact solution; build it with :func:`solve`.

    Attributes ``p_star``, ``u_star``, ``rho_star_left``, ``rho_star_right`` are
    the star state; ``left_wave`` and ``right_wave`` are ``"shock"``,
    ``"rarefaction"`` or ``"none"`` (no wave into a vacuum side); ``vacuum`` is
    True when any vacuum is present (initial or generated).
    """

    left: tuple
    right: tuple
    gamma: Any
    p_star: Any
    u_star: Any
    rho_star_left: Any
    rho_star_right: Any
    left_wave: str
    right_wave: str
    vacuum: bool
    vacuum_generated: bool
    speeds: WaveSpeeds
    iterations: int
    precision: int | None = None
    _math: Any = field(default=None, repr=False, compare=False)

    def sample(self, x, t, x0=0.0):
        """Sample the solution at positions ``x`` (array, any shape) and time ``t > 0``.

        Returns ``rho, u, p, e`` arrays of the shape of ``x`` (``e`` the specific
        internal energy ``p / ((gamma - 1) rho)``, 0 in vacuum). float64 arrays, or
        object arrays of ``mpmath.mpf`` when the solution was built with
        ``precision=``.
        """
        if not t > 0:
            raise ValueError(f"time must be positive, got t={t}")
        m = self._math
        if self.precision is None:
            try:
                with np.errstate(over="raise", divide="raise", invalid="raise"):
                    return _sample(self, m, m.array(x), m.num(t), m.num(x0))
            except ArithmeticError:
                raise FloatRangeError("the sampled state overflows float64 (for example p / rho beyond "
                                      "1e308): solve with precision=30") from None
        import mpmath

        with mpmath.workdps(self.precision + _GUARD_DIGITS):
            return _sample(self, m, m.array(x), m.num(t), m.num(x0))


# ----------------------------------------------------------------------------
# Pressure function, Toro eqs. 4.6-4.8 and 4.37.

def _f_K(m, p, rho_K, p_K, c_K, g):
    """f_K(p) and its derivative for one side K (Toro eqs. 4.6, 4.7, 4.37)."""
    if p > p_K:  # shock
        B_K = (g - 1) / (g + 1) * p_K
        root = _shock_root(m, rho_K, p + B_K, g)
        return (p - p_K) * root, root * (1 - (p - p_K) / (2 * (B_K + p)))
    ratio = p / p_K  # rarefaction
    f = 2 * c_K / (g - 1) * (ratio ** ((g - 1) / (2 * g)) - 1)
    df = 1 / (rho_K * c_K) * ratio ** (-(g + 1) / (2 * g))
    return f, df


def _shock_root(m, rho_K, q, g):
    """``sqrt(A_K / q)`` with ``A_K = 2 / ((g + 1) rho_K)``, as a quotient of square roots:
    near-vacuum states (rho, p ~ 1e-300) would overflow ``A_K / q`` in float64."""
    return m.sqrt(2 / (g + 1)) / (m.sqrt(rho_K) * m.sqrt(q))


def _guess(m, L, R, cL, cR, g):
    """Adaptive initial guess of Toro sec. 9.5 (PVRS, TRRS or TSRS)."""
    (rL, uL, pL), (rR, uR, pR) = L, R
    p_pv = (pL + pR) / 2 - (uR - uL) * (rL + rR) * (cL + cR) / 8
    p_pv = max(p_pv, m.eps * (pL + pR))
    p_min, p_max = min(pL, pR), max(pL, pR)
    if p_max / p_min <= 2 and p_min <= p_pv <= p_max:
        return p_pv
    if p_pv < p_min:  # two rarefactions, exact when both waves are rarefactions
        z = (g - 1) / (2 * g)
        num = cL + cR - (g - 1) / 2 * (uR - uL)
        den = cL / pL**z + cR / pR**z
        return (num / den) ** (1 / z)
    gL = _shock_root(m, rL, p_pv + (g - 1) / (g + 1) * pL, g)
    gR = _shock_root(m, rR, p_pv + (g - 1) / (g + 1) * pR, g)
    p_ts = (gL * pL + gR * pR - (uR - uL)) / (gL + gR)
    return max(p_ts, m.eps * (pL + pR))


def _star_pressure(m, L, R, cL, cR, g):
    """Root of f(p) by bracketed Newton-Raphson. Returns (p_star, iterations)."""
    (rL, uL, pL), (rR, uR, pR) = L, R
    du = uR - uL

    def f(p):
        fL, dL = _f_K(m, p, rL, pL, cL, g)
        fR, dR = _f_K(m, p, rR, pR, cR, g)
        return fL + fR + du, dL + dR

    # Bracket: f(0) < 0 without a generated vacuum; grow the upper end until f > 0.
    lo, hi = m.num(0), max(pL, pR)
    while f(hi)[0] <= 0:
        lo, hi = hi, 2 * hi
    p = _guess(m, L, R, cL, cR, g)
    if not lo < p < hi:
        p = (lo + hi) / 2
    tol = 8 * m.eps
    for it in range(1, 400):
        fp, dfp = f(p)
        if fp == 0:
            return p, it
        if fp < 0:
            lo = p
        else:
            hi = p
        step = fp / dfp
        if abs(step) <= tol * p:  # Newton has converged
            return p - step, it
        p_new = p - step
        if not lo < p_new < hi:  # the step leaves the bracket: bisect instead, in log p
            # when the bracket spans decades (a near-vacuum side puts p* at 1e-300 while
            # the bracket starts at max(pL, pR)); arithmetic halving would need ~1000 steps
            if lo > 0 and hi > 4 * lo:
                p_new = m.sqrt(lo * hi)
            elif lo == 0:
                p_new = hi / 1024
                if not p_new > 0:  # p* below the smallest positive float: hi is as close as it gets
                    return hi, it
            else:
                p_new = (lo + hi) / 2
        if hi - lo <= tol * hi:
            return p_new, it
        p = p_new
    raise ArithmeticError("the star pressure iteration did not converge")


def solve(left, right, gamma=1.4, precision: int | None = None) -> RiemannSolution:
    """Solve the Riemann problem with initial states ``left`` and ``right``.

    Parameters
    ----------
    left, right : (rho, u, p)
        Primitive states either side of the interface. A vacuum side has
        ``rho = 0`` and ``p = 0``.
    gamma : float
        Adiabatic index, > 1.
    precision : int, optional
        Decimal digits for an mpmath evaluation; None for float64.

    Raises
    ------
    ValueError
        For gamma <= 1, negative or non-finite values, or a side with zero
        density but nonzero pressure (or the reverse), or two vacuum sides.
    """
    check_gamma(gamma)
    Lf = parse_state(left, "left")
    Rf = parse_state(right, "right")
    if Lf[0] == 0 and Rf[0] == 0:
        raise ValueError("both states are vacuum: there is nothing to solve")
    if precision is None:
        try:
            with np.errstate(over="raise", divide="raise", invalid="raise"):
                sol = _solve(_FloatMath(), Lf, Rf, gamma)
        except ArithmeticError as exc:  # overflow, division by zero, or no convergence
            raise FloatRangeError(f"these states span more than float64 resolves ({exc}): solve with "
                                  "precision=30 (sphverify exact riemann --precision 30)") from None
        if not all(math.isfinite(v) for v in (sol.p_star, sol.rho_star_left, sol.rho_star_right)):
            raise FloatRangeError("the star state overflows float64: solve with precision=30 "
                                  "(sphverify exact riemann --precision 30)")
        return sol
    if int(precision) < 15:
        raise ValueError(f"precision must be at least 15 digits, got {precision}")
    import mpmath

    with mpmath.workdps(int(precision) + _GUARD_DIGITS):
        m = _MPMath(precision)
        return _solve(m, tuple(map(_to_mpf, left)), tuple(map(_to_mpf, right)), _to_mpf(gamma))


def _to_mpf(v):
    """A float is read as the decimal it prints as (0.1 means one tenth)."""
    import mpmath

    return mpmath.mpf(repr(v)) if isinstance(v, float) else mpmath.mpf(v)


def _solve(m, L, R, g) -> RiemannSolution:
    (rL, uL, pL), (rR, uR, pR) = L, R
    cL = m.sqrt(g * pL / rL) if rL > 0 else m.num(0)
    cR = m.sqrt(g * pR / rR) if rR > 0 else m.num(0)
    common = dict(left=tuple(L), right=tuple(R), gamma=g, precision=m.precision, _math=m)
    nan = m.nan

    if rR == 0:  # vacuum on the right, Toro eq. 4.76
        front = uL + 2 * cL / (g - 1)
        return RiemannSolution(p_star=m.num(0), u_star=front, rho_star_left=m.num(0),
                               rho_star_right=m.num(0), left_wave="rarefaction",
                               right_wave="none", vacuum=True, vacuum_generated=False,
                               speeds=WaveSpeeds(uL - cL, front, front, front, front),
                               iterations=0, **common)
    if rL == 0:  # vacuum on the left, Toro eq. 4.79
        front = uR - 2 * cR / (g - 1)
        return RiemannSolution(p_star=m.num(0), u_star=front, rho_star_left=m.num(0),
                               rho_star_right=m.num(0), left_wave="none",
                               right_wave="rarefaction", vacuum=True, vacuum_generated=False,
                               speeds=WaveSpeeds(front, front, front, front, uR + cR),
                               iterations=0, **common)
    if 2 * (cL + cR) / (g - 1) <= uR - uL:  # generated vacuum, Toro eq. 4.40
        sL = uL + 2 * cL / (g - 1)
        sR = uR - 2 * cR / (g - 1)
        return RiemannSolution(p_star=m.num(0), u_star=nan, rho_star_left=m.num(0),
                               rho_star_right=m.num(0), left_wave="rarefaction",
                               right_wave="rarefaction", vacuum=True, vacuum_generated=True,
                               speeds=WaveSpeeds(uL - cL, sL, nan, sR, uR + cR),
                               iterations=0, **common)

    p_star, iterations = _star_pressure(m, L, R, cL, cR, g)
    fL, _ = _f_K(m, p_star, rL, pL, cL, g)
    fR, _ = _f_K(m, p_star, rR, pR, cR, g)
    u_star = (uL + uR + fR - fL) / 2
    mu = (g - 1) / (g + 1)

    def side(rho_K, p_K, c_K, u_K, sign):
        """Star density and wave speeds on one side (sign -1 left, +1 right)."""
        ratio = p_star / p_K
        if p_star > p_K:  # shock, Toro eqs. 4.50, 4.52 (left) and 4.57, 4.59 (right)
            rho_s = rho_K * (ratio + mu) / (mu * ratio + 1)
            S = u_K + sign * c_K * m.sqrt((g + 1) / (2 * g) * ratio + (g - 1) / (2 * g))
            return "shock", rho_s, S, S
        rho_s = rho_K * ratio ** (1 / g)  # rarefaction, Toro eqs. 4.53-4.55
        c_s = c_K * ratio ** ((g - 1) / (2 * g))
        return "rarefaction", rho_s, u_K + sign * c_K, u_star + sign * c_s

    wL, rho_sL, headL, tailL = side(rL, pL, cL, uL, -1)
    wR, rho_sR, headR, tailR = side(rR, pR, cR, uR, +1)
    return RiemannSolution(p_star=p_star, u_star=u_star, rho_star_left=rho_sL,
                           rho_star_right=rho_sR, left_wave=wL, right_wave=wR,
                           vacuum=False, vacuum_generated=False,
                           speeds=WaveSpeeds(headL, tailL, u_star, tailR, headR),
                           iterations=iterations, **common)


def _fan(m, S, rho_K, u_K, p_K, c_K, g, sign):
    """State inside a rarefaction fan at x/t = S (Toro eqs. 4.56 and 4.63)."""
    bracket = 2 / (g + 1) - sign * (g - 1) / ((g + 1) * c_K) * (u_K - S)
    # inside the fan 0 <= bracket <= 1; clipped, so points outside it (discarded by the
    # caller) cannot overflow when c_K is tiny (a near-vacuum side)
    bracket = np.where(bracket > 0, bracket, 0 * bracket)
    bracket = np.where(bracket < 1, bracket, 0 * bracket + 1)
    rho = rho_K * bracket ** (2 / (g - 1))
    u = 2 / (g + 1) * (-sign * c_K + (g - 1) / 2 * u_K + S)
    p = p_K * bracket ** (2 * g / (g - 1))
    return rho, u, p


def _sample(sol: RiemannSolution, m, x, t, x0):
    """Vectorised sampling of Toro sec. 4.5 (and 4.6 for vacuum)."""
    g = sol.gamma
    (rL, uL, pL), (rR, uR, pR) = sol.left, sol.right
    cL = m.sqrt(g * pL / rL) if rL > 0 else m.num(0)
    cR = m.sqrt(g * pR / rR) if rR > 0 else m.num(0)
    S = (x - x0) / t
    sp = sol.speeds
    zero = 0 * S
    rho, u, p = zero + rL, zero + uL, zero + pL  # start from the left state

    def put(mask, rr, uu, pp):
        nonlocal rho, u, p
        rho = np.where(mask, rr, rho)
        u = np.where(mask, uu, u)
        p = np.where(mask, pp, p)

    if sol.vacuum:
        if rL > 0:  # left rarefaction fan, then vacuum from its tail
            in_fan = (S > sp.left_head) & (S < sp.left_tail)
            fr, fu, fp = _fan(m, S, rL, uL, pL, cL, g, -1)
            put(in_fan, fr, fu, fp)
            put(S >= sp.left_tail, zero, zero, zero)
        else:
            put(S >= sp.left_tail, zero, zero, zero)
        if rR > 0:
            fr, fu, fp = _fan(m, S, rR, uR, pR, cR, g, +1)
            put((S > sp.right_tail) & (S < sp.right_head), fr, fu, fp)
            put(S >= sp.right_head, zero + rR, zero + uR, zero + pR)
    else:
        ps, us = sol.p_star, sol.u_star
        # Left of the contact.
        put(S > sp.left_head, zero + sol.rho_star_left, zero + us, zero + ps)
        if sol.left_wave == "rarefaction":
            fr, fu, fp = _fan(m, S, rL, uL, pL, cL, g, -1)
            put((S > sp.left_head) & (S < sp.left_tail), fr, fu, fp)
        # Right of the contact.
        put(S > us, zero + sol.rho_star_right, zero + us, zero + ps)
        if sol.right_wave == "rarefaction":
            fr, fu, fp = _fan(m, S, rR, uR, pR, cR, g, +1)
            put((S > sp.right_tail) & (S < sp.right_head), fr, fu, fp)
        put(S >= sp.right_head, zero + rR, zero + uR, zero + pR)
    positive = rho > 0
    u = np.where(positive, u, zero)  # velocity is undefined in vacuum: report 0
    safe_rho = np.where(positive, rho, zero + 1)
    e = np.where(positive, p / ((g - 1) * safe_rho), zero)
    return rho, u, p, e
