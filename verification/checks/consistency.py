"""Consistency of the SPH estimates, by manufactured fields, on any adapter.

Code verification with manufactured solutions (Roache 2002; for SPH Quinlan, Basa &
Lastiwka 2006, Read, Hayfield & Agertz 2010, Dehnen & Aly 2012): give the code smooth
fields whose derivatives are known, evaluate its estimates once, and measure their error
as the resolution grows at a fixed neighbour number and as the neighbour number grows.

The fields, in the periodic unit box of 1-3 dimensions (``s = sum_d sin(2 pi x_d)``,
``c = sum_d cos(2 pi x_d)``):

    rho(x) = 1 + 0.2 s / dim,     P(x) = 1 + 0.2 c / dim,     a_exact = -grad P / rho

realised by particles of volume ``1/N`` (a cubic lattice, or a relaxed glass) with masses
``m_i = rho(x_i) / N`` and entropic functions ``A_i = P(x_i) / rho(x_i)^gamma``; the code
computes its own densities (so its pressures ``A_i rho_i^gamma``) and accelerations,
inviscid. Measured:

* the **density bias** ``delta_0``: the mean density of the same arrangement with equal
  masses (uniform density 1) less 1, the discretisation error of the density sum at this
  neighbour number. It does not fall with resolution at a fixed neighbour number: the
  lattice sum of the kernel differs from its integral by a constant (tiny for the
  B-splines, whose Fourier transforms nearly vanish at the lattice's frequencies; 0.02-0.7%
  for the Wendland kernels at their default neighbour numbers, whose density is biased
  high: Dehnen & Aly 2012 sec. 2.5; 6% for Wendland C6 at 15 neighbours in 2-D);
* the **density error** ``rms(rho_i / (rho(x_i) (1 + delta_0)) - 1)``: what is left once
  the bias is taken out, the smoothing error;
* the **acceleration error** ``rms|a_i - a_exact(x_i)| / rms|a_exact|``.

What the literature fixes, and is judged:

* **on a lattice**, at a fixed neighbour number, the smoothing error of the kernel's
  second moment is ``O(h^2)``: the density and acceleration errors fall at second order
  in the resolution (order >= 1.7; Monaghan 2005 sec. 2.2; Quinlan et al. 2006, the
  lattice case), for every kernel;
* the lattice's **density bias** stays below 1% (measured at most 0.68%, Wendland C2 in
  2-D, for the reference's kernels at their default neighbour numbers, 1-3-D): a code whose kernel is
  mis-normalised (a constant factor on every density; its forces still derived from it, so
  conserving and variational) fails it, and only it when the code declares no kernel.

What is reported, not judged (it depends on the arrangement, not on the code alone):

* **on a glass**: the zeroth-order error E0 of an irregular arrangement does not vanish
  as the resolution grows at a fixed neighbour number (Read et al. 2010; Dehnen & Aly
  2012), so the acceleration error settles at a floor; more neighbours lower the floor.
* **more neighbours on a lattice**: the smoothing error grows as ``h^2``.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from verification.adapters.protocol import call_derivatives

__all__ = ["Point", "ConsistencyResult", "manufactured", "measure", "study", "neighbour_study",
           "check_consistency", "ORDER_MIN", "LADDERS"]

ORDER_MIN = 1.7  # second order expected (lattice); the band of the suite's smooth rows
BIAS_MAX = 0.01  # the lattice's density bias at the code's neighbour number
AMPLITUDE = 0.2
LADDERS = {1: (32, 64, 128), 2: (16, 32, 64), 3: (12, 16, 24)}  # particles per unit length
GLASS_LADDERS = {1: (), 2: (16, 32), 3: ()}  # relaxed glasses cost a run each: 2-D only


@dataclass
class Point:
    layout: str
    dim: int
    n: int
    eta: float | None          # the code's h (rho/m)^(1/nu), support-radius convention
    neighbours: float | None   # mean number of particles inside the support radius
    bias: float                # delta_0: the arrangement's mean density at uniform density 1, less 1
    rho_error: float           # with the bias taken out
    acc_error: float


@dataclass
class ConsistencyResult:
    name: str
    dim: int
    passed: bool
    orders: dict               # {"rho": order, "a": order} on the lattice
    points: list = field(default_factory=list)
    message: str = ""

    def as_dict(self):
        out = asdict(self)
        return out


def manufactured(dim, n, layout="lattice", gamma=5.0 / 3.0, seed=0):
    """Positions, masses, entropic functions and the exact density and acceleration at the
    particles of the manufactured fields (module docstring)."""
    if layout == "lattice":
        g = (np.arange(n) + 0.5) / n
        x = np.stack(np.meshgrid(*[g] * dim, indexing="ij"), -1).reshape(-1, dim)
    elif layout == "glass":
        from reference.scenes import glass

        x = glass(n, dim, seed=seed)
    else:
        raise ValueError(f"layout must be lattice or glass, got {layout!r}")
    N = x.shape[0]
    k = 2.0 * math.pi
    s, c = np.sin(k * x).sum(1), np.cos(k * x).sum(1)
    rho = 1.0 + AMPLITUDE * s / dim
    P = 1.0 + AMPLITUDE * c / dim
    grad_P = -AMPLITUDE * k * np.sin(k * x) / dim
    a = -grad_P / rho[:, None]
    m = rho / N
    A = P / rho**gamma
    return x, m, A, rho, a


def measure(code, dim, n, layout="lattice", gamma=5.0 / 3.0) -> Point:
    """The code's density and acceleration errors on the manufactured fields."""
    x, m, A, rho, a = manufactured(dim, n, layout, gamma)
    N = x.shape[0]
    k = float(getattr(code, "h_to_support", 1.0) or 1.0)
    eta0 = getattr(code, "effective_eta", None)
    h0 = np.full(N, (eta0(dim) if callable(eta0) else 2.0) / n / k)  # a first guess of h in the code's units
    box = np.ones(dim)
    uniform = call_derivatives(code, x, np.zeros_like(x), np.full(N, 1.0 / N), np.ones(N), h0, box, gamma=gamma,
                               viscous=False)
    bias = float(np.mean(uniform.rho)) - 1.0
    d = call_derivatives(code, x, np.zeros_like(x), m, A, h0, box, gamma=gamma, viscous=False)
    H = np.asarray(d.h, float) * k
    eta = float(np.mean(H * (d.rho / m) ** (1.0 / dim)))
    ball = {1: 2.0, 2: math.pi, 3: 4.0 * math.pi / 3.0}[dim]
    rho_err = float(np.sqrt(np.mean((d.rho / (rho * (1.0 + bias)) - 1.0) ** 2)))
    acc_err = float(np.sqrt(np.mean(np.sum((d.a - a) ** 2, 1))) / np.sqrt(np.mean(np.sum(a**2, 1))))
    return Point(layout, dim, int(n), eta, ball * eta**dim, bias, rho_err, acc_err)


def _order(points, key):
    ns = np.array([p.n for p in points], float)
    err = np.array([getattr(p, key) for p in points], float)
    if len(ns) < 2 or not np.all(err > 0):
        return None
    return float(-np.polyfit(np.log(ns), np.log(err), 1)[0])


def study(code, dim, ns=None, layout="lattice", progress=None) -> list[Point]:
    """The errors along a resolution ladder at the code's own neighbour number."""
    out = []
    for n in (LADDERS[dim] if ns is None else ns):
        out.append(measure(code, dim, n, layout))
        if progress is not None:
            progress(out[-1])
    return out


def neighbour_study(make_code, dim, etas, n=None, layout="lattice") -> list[Point]:
    """The errors at one resolution as the neighbour number grows: ``make_code(eta)`` is
    the code with support radius ``eta`` mean spacings (the reference's kernels take it)."""
    n = LADDERS[dim][-1] if n is None else n
    return [measure(make_code(eta), dim, n, layout) for eta in etas]


def check_consistency(code, dim, *, glass=True, progress=None) -> ConsistencyResult:
    """Judge the lattice ladder (orders of the density and acceleration errors >= 1.7) and
    report the glass ladder (2-D) beside it."""
    lattice = study(code, dim, progress=progress)
    orders = {"rho": _order(lattice, "rho_error"), "a": _order(lattice, "acc_error")}
    points = list(lattice)
    if glass:
        for n in GLASS_LADDERS[dim]:
            points.append(measure(code, dim, n, "glass"))
            if progress is not None:
                progress(points[-1])
    bad = [f"{q} {o:.2f}" if o is not None else f"{q} not measurable" for q, o in orders.items()
           if o is None or o < ORDER_MIN]
    bias = max(abs(p.bias) for p in lattice)
    text = ", ".join(f"{q} {o:.2f}" for q, o in orders.items() if o is not None)
    if bad or bias > BIAS_MAX:
        parts = [f"lattice orders {', '.join(bad)} below {ORDER_MIN} (second order expected)"] if bad else []
        if bias > BIAS_MAX:
            parts.append(f"the lattice's density bias is {bias:.2%} (at most {BIAS_MAX:.0%}: a kernel normalised "
                         "wrongly?)")
        message = "; ".join(parts)
    else:
        message = (f"lattice orders {text} (>= {ORDER_MIN}: second-order smoothing error), density bias "
                   f"{bias:.2%} (<= {BIAS_MAX:.0%})")
    return ConsistencyResult(getattr(code, "name", type(code).__name__), dim, not bad and bias <= BIAS_MAX, orders,
                             points, message)
