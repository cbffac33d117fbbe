"""Symbolic checks with sympy: kernels, the grad-h term, the equation of state.

* Kernels (Dehnen & Aly 2012, Table 1, our support-radius ``h``): for each kernel and
  dimension the normalisation integral is exactly 1, ``W = 0`` beyond the support, the
  kernel is symmetric and smooth at the origin (``dW/dr(0) = 0``), ``W`` and its
  derivatives up to the declared smoothness (at least 2) are continuous at every break
  point, and
  ``h dW/dh = -(nu W + r dW/dr)`` holds identically.
* ``f_i``: for a small 1-D system with symbolic positions and ``h_i`` defined implicitly
  by ``rho_i h_i = m eta``, the total derivative ``d rho_i / d x_j`` (implicit-function
  theorem) equals ``f_i d rho_i / d x_j|_h`` with ``f_i = [1 + h_i/(nu rho_i) d rho_i/d h_i]^-1``
  (physics.md sec. 3). The lambdified equation of motion ``m_i a_i = -dE/dx_i``,
  ``E = sum m_j u_j(rho_j)``, is compared with the reference's accelerations.
* EOS: ``P = A rho^gamma = (gamma-1) rho u``, ``c^2 = dP/drho|_A = gamma P/rho``, and
  ``dA/dt = (gamma-1)/rho^(gamma-1) du/dt`` at fixed density (the viscous heating).

Each check returns a :class:`SymbolicResult` and is called by the tests and reports.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from reference.physics.kernels import KERNELS, SURFACE, get_kernel

__all__ = ["SymbolicResult", "kernel_expression", "check_kernel", "check_grad_h", "check_eos",
           "check_equation_of_motion"]

q, r, h = sp.symbols("q r h", positive=True)


@dataclass
class SymbolicResult:
    name: str
    passed: bool
    detail: str


def kernel_expression(name, dim):
    """The exact shape ``w(q)`` on [0, 1) as a sympy Piecewise, and the break points."""
    k = get_kernel(name, dim)
    pieces = []
    for b, n, poly in k.pieces:
        bb = sp.nsimplify(b)
        P = sum(sp.nsimplify(c) * q**i for i, c in enumerate(poly))
        pieces.append((bb, n, P))
    breaks = sorted({bb for bb, _, _ in pieces})
    expr = sum(sp.Piecewise(((bb - q) ** n * P, q < bb), (0, True)) for bb, n, P in pieces)
    return expr, breaks


def check_kernel(name, dim) -> SymbolicResult:
    w, breaks = kernel_expression(name, dim)
    S = sp.nsimplify(SURFACE[dim] / np.pi) * sp.pi if dim > 1 else sp.Integer(2)
    norm_int = sp.integrate(w * q ** (dim - 1), (q, 0, 1))
    sigma = sp.nsimplify(1 / (S * norm_int))
    problems = []
    k = get_kernel(name, dim)
    # exact normalisation: the float sigma of the reference against the exact one
    if abs(float(sigma) - get_kernel(name, dim).sigma) > 1e-13 * float(sigma):
        problems.append(f"sigma: reference {get_kernel(name, dim).sigma!r} vs exact {sigma}")
    total = sp.simplify(S * sigma * norm_int)
    if total != 1:
        problems.append(f"normalisation integral is {total}")
    if sp.simplify(w.subs(q, sp.Rational(3, 2))) != 0:
        problems.append("not zero beyond the support")
    dw = sp.diff(w, q)
    if sp.simplify(dw.subs(q, 0)) != 0:
        problems.append("dW/dr(0) != 0: not smooth and symmetric at the origin")
    for b in breaks:
        for order in range(max(3, k.smoothness + 1)):
            d = sp.diff(w, q, order)
            left = sp.limit(d, q, b, dir="-")
            right = sp.limit(d, q, b, dir="+")
            if sp.simplify(left - right) != 0:
                problems.append(f"derivative {order} jumps at q = {b}")
    # h dW/dh = -(nu W + r dW/dr) with W(r, h) = sigma/h^nu w(r/h)
    W = sigma / h**dim * w.subs(q, r / h)
    ident = sp.simplify(h * sp.diff(W, h) + dim * W + r * sp.diff(W, r))
    if ident != 0:
        problems.append(f"h dW/dh + nu W + r dW/dr = {ident}")
    detail = f"sigma = {sigma}; C^{max(2, k.smoothness)} at q = {breaks} (declared C^{k.smoothness})"
    return SymbolicResult(f"kernel {name} {dim}-D", not problems, "; ".join(problems) or detail)


def _system_1d(npart=3):
    xs = sp.symbols(f"x0:{npart}", real=True)
    hs = sp.symbols(f"h0:{npart}", positive=True)
    ms = sp.symbols(f"m0:{npart}", positive=True)
    Wf = sp.Function("W")
    rho = [sum(ms[j] * Wf((xs[i] - xs[j]) ** 2, hs[i]) for j in range(npart)) for i in range(npart)]
    return xs, hs, ms, Wf, rho


def check_grad_h(npart=3) -> SymbolicResult:
    """d rho_i/d x_j with h_i(x) implicit in rho_i h_i = m eta equals f_i d rho_i/d x_j|_h.

    W is an arbitrary function of (r^2, h), so the identity is shown for every kernel."""
    xs, hs, ms, Wf, rho = _system_1d(npart)
    eta, nu = sp.symbols("eta"), 1
    problems = []
    for i in range(npart):
        G = rho[i] * hs[i] ** nu - ms[i] * eta**nu  # the constraint, = 0
        drho_dh = sp.diff(rho[i], hs[i])
        f_i = 1 / (1 + hs[i] / (nu * rho[i]) * drho_dh)
        for j in range(npart):
            dh_dx = -sp.diff(G, xs[j]) / sp.diff(G, hs[i])  # implicit-function theorem
            total = sp.diff(rho[i], xs[j]) + drho_dh * dh_dx
            if sp.simplify(total - f_i * sp.diff(rho[i], xs[j])) != 0:
                problems.append(f"d rho_{i}/d x_{j}")
    return SymbolicResult("grad-h term f_i", not problems,
                          "; ".join(problems) or f"shown for all i, j of a {npart}-particle system, any kernel")


def check_eos() -> SymbolicResult:
    A, rho, g, u, du = sp.symbols("A rho gamma u du", positive=True)
    P = A * rho**g
    u_of = A * rho ** (g - 1) / (g - 1)
    problems = []
    if sp.simplify(P - (g - 1) * rho * u_of) != 0:
        problems.append("P != (gamma-1) rho u")
    if sp.simplify(sp.diff(P, rho) - g * P / rho) != 0:
        problems.append("c^2 != gamma P / rho")
    # at fixed rho, A = (gamma-1) u / rho^(gamma-1): dA = (gamma-1)/rho^(gamma-1) du
    A_of_u = (g - 1) * u / rho ** (g - 1)
    if sp.simplify(sp.diff(A_of_u, u) - (g - 1) / rho ** (g - 1)) != 0:
        problems.append("dA/dt != (gamma-1)/rho^(gamma-1) du/dt")
    return SymbolicResult("equation of state", not problems, "; ".join(problems) or "all identities hold")


def equation_of_motion_1d(kernel="cubic", npart=4):
    """Lambdified ``a_i = -(1/m_i) dE/dx_i`` for ``npart`` particles in 1-D (open), with
    ``rho_i`` the gather sum, ``h_i`` implicit (``d rho_j/d x_i = f_j d rho_j/d x_i|_h``),
    and ``E = sum m_j A_j rho_j^(gamma-1)/(gamma-1)``. Arguments (x, h, m, A, gamma)."""
    w, _ = kernel_expression(kernel, 1)
    sigma = sp.nsimplify(get_kernel(kernel, 1).sigma)
    xs = sp.symbols(f"x0:{npart}", real=True)
    hs = sp.symbols(f"h0:{npart}", positive=True)
    ms = sp.symbols(f"m0:{npart}", positive=True)
    As = sp.symbols(f"A0:{npart}", positive=True)
    g = sp.Symbol("gamma", positive=True)

    def W(dx, hh):
        return sigma / hh * w.subs(q, sp.sqrt(dx**2) / hh)

    rho = [sum(ms[j] * W(xs[i] - xs[j], hs[i]) for j in range(npart)) for i in range(npart)]
    f = [1 / (1 + hs[j] * sp.diff(rho[j], hs[j]) / rho[j]) for j in range(npart)]
    acc = []
    for i in range(npart):
        # dE_j/d rho_j = m_j P_j / rho_j^2 = m_j A_j rho_j^(gamma-2); d rho_j/d x_i = f_j (partial)
        dE = sum(ms[j] * As[j] * rho[j] ** (g - 2) * f[j] * sp.diff(rho[j], xs[i]) for j in range(npart))
        acc.append(-dE / ms[i])
    return sp.lambdify([xs, hs, ms, As, g], acc, modules="numpy")


def check_equation_of_motion(kernel="cubic", npart=4, trials=5, seed=0, code=None) -> SymbolicResult:
    """The symbolic equation of motion against a code's accelerations (the reference's
    by default), on random 1-D configurations: relative difference <= 1e-10."""
    from verification.adapters.protocol import ReferenceCode

    fn = equation_of_motion_1d(kernel, npart)
    rng = np.random.default_rng(seed)
    code = ReferenceCode(kernel=kernel, h_tolerance=1e-14) if code is None else code
    worst = 0.0
    for _ in range(trials):
        x = np.sort(rng.uniform(0, 1, npart))[:, None] * 0.6
        while np.min(np.diff(x[:, 0])) < 0.05:
            x = np.sort(rng.uniform(0, 1, npart))[:, None] * 0.6
        m = rng.uniform(0.5, 1.5, npart)
        A = rng.uniform(0.5, 1.5, npart)
        gamma = 5.0 / 3.0
        d = code.derivatives(x, np.zeros_like(x), m, A, np.full(npart, 0.5), None, gamma=gamma, viscous=False)
        a_sym = np.array(fn(list(x[:, 0]), list(d.h), list(m), list(A), gamma), dtype=float)
        worst = max(worst, float(np.abs(a_sym - d.a[:, 0]).max() / np.abs(d.a).max()))
    return SymbolicResult(f"equation of motion ({kernel}, {npart} particles)", worst <= 1e-10,
                          f"max relative difference {worst:.2e} (tolerance 1e-10)")


def run_all(kernels=KERNELS, dims=(1, 2, 3)):
    out = [check_kernel(k, d) for k in kernels for d in dims]
    out += [check_grad_h(), check_eos(), check_equation_of_motion()]
    return out
