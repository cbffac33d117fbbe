"""Density by gather (or scatter), the smoothing length from ``rho h^nu = m eta^nu``,
and the grad-h term ``f_i`` (physics.md sec. 2-3; Springel & Hernquist 2002; Price 2012).

For each particle, with ``h_i`` the support radius (:mod:`.physics.kernels`),

    rho_i = sum_j m_j W(r_ij, h_i)                        (gather, self term included)
    h_i   = eta (m_i / rho_i)^(1/nu)                      (solved with rho_i)
    f_i   = [1 + h_i/(nu rho_i) d rho_i/d h_i]^(-1)

The pair ``h`` equation ``F(h) = rho(h) h^nu - m eta^nu = 0`` is solved by Newton-Raphson
(``F' = rho_h h^nu + nu rho h^(nu-1)``) inside a bracket kept per particle; a step that
leaves the bracket is replaced by bisection. ``F`` increases with ``h`` (the kernel
shape decreases with q), so the bracket is always valid. Converged when the relative
change of ``h`` is below ``tol`` (default 1e-10); particles that fail within
``max_iter`` are reported by id.

Neighbours are searched once at ``h (1 + skin)``, and the same pair list serves every
iteration and the following time steps while no particle has moved far enough to
bring in a new neighbour (see :class:`NeighbourCache`).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .pairs.domain import Domain, Extended
from .physics.kernels import Kernel
from .pairs.neighbours import Pairs, find_pairs
from .pairs.pairsum import CHUNK, Index, chunks, scatter_add, scatter_add_vec

__all__ = ["NeighbourCache", "DensityResult", "DensityError", "compute_density", "density_sums", "interpolate"]

_ROUND_OFF = 4 * np.finfo(float).eps  # |F| this small relative to m eta^nu: converged at any step size
_PAST_REACH = 1.0 - 1e-12  # a bracket's lower end this close to the search radius: the root lies past it
_REGROW = 1.25  # ... and those particles' h is set to this times the radius, searched again


@dataclass
class Fences:
    """In 1-D, each real particle's nearest particles beyond its search radius at the build,
    above and below (``up``, ``down``: indices on the extended line, ``-1`` where there is
    none; ``*_shift``: the periodic image, in box lengths), and the line's order then
    (``order``). While no two particles have swapped places, every particle beyond a fence is
    at least as far as the fence: the distance to the nearer fence is then the largest
    ``h_i`` the list serves, exactly, however far the particles have gone."""

    order: np.ndarray
    up: np.ndarray
    up_shift: np.ndarray
    down: np.ndarray
    down_shift: np.ndarray
    beyond_end: float  # the distance where a particle has no fence: inf past an open end;
    #                    -inf (no bound) past a wall, whose ghosts are made at each build

    @classmethod
    def build(cls, xe, reach, n_real, L, walls=False) -> "Fences":
        """``xe``: the extended line's positions; ``reach``: the real particles' radii; ``L``:
        the box length if periodic (no ghosts then), else 0; ``walls``: whether the line ends
        at reflecting walls."""
        order = np.argsort(xe, kind="stable")
        idx, shift, line = order, np.zeros(order.size), xe[order]
        if L > 0:  # the line one box down and one up (every radius is below half the box)
            idx = np.concatenate([order, order, order])
            shift = np.repeat([-1.0, 0.0, 1.0], order.size)
            line = xe[idx] + shift * L
        # a hair inside the radius, so that every particle short of a fence is in the list
        # whatever the rounding of r_ij = |x_i - x_j| against x_i + reach
        r = reach * (1.0 - 1e-12)
        x = xe[:n_real]
        up = np.searchsorted(line, x + r, "left")
        down = np.searchsorted(line, x - r, "right") - 1
        has_up, has_down = up < line.size, down >= 0
        up, down = np.minimum(up, line.size - 1), np.maximum(down, 0)
        return cls(order, np.where(has_up, idx[up], -1), shift[up], np.where(has_down, idx[down], -1),
                   shift[down], -np.inf if walls else np.inf)

    def safe_radius(self, xe, n_real, L) -> np.ndarray | None:
        """The distance to the nearer fence at the line's current positions ``xe`` (periodic:
        unwrapped since the build), or None if two particles have swapped places."""
        line = xe[self.order]
        if np.any(line[1:] < line[:-1]) or (L > 0 and line[-1] > line[0] + L):
            return None
        x = xe[:n_real]
        gap_up = np.where(self.up >= 0, xe[self.up] + self.up_shift * L - x, self.beyond_end)
        gap_down = np.where(self.down >= 0, x - xe[self.down] - self.down_shift * L, self.beyond_end)
        return np.minimum(gap_up, gap_down)


@dataclass
class NeighbourCache:
    """Pairs of real and ghost particles found at search radius ``reach`` (per real
    particle). Valid while ``h_i + |dx_i| + max|dx| <= reach_i`` for all i, and in 1-D while
    ``h_i`` is below the distance to the nearest particle not in the list (:class:`Fences`),
    which is exact (:meth:`safe_radius`)."""

    ext: Extended
    pairs: Pairs
    reach: np.ndarray
    x_built: np.ndarray
    offset: np.ndarray  # ghost position = parent position * flip + offset

    backend: str = "numpy"
    fences: Fences | None = None

    @classmethod
    def build(cls, domain: Domain, x, v, h, skin: float, backend: str = "numpy", lookahead: float = 0.0
              ) -> "NeighbourCache":
        """The list at ``x``, with search radius ``h (1 + skin)``, widened for the moving
        particles by the way they will go in ``lookahead`` (the last list's lifetime):
        ``+ min(2 |v| lookahead, skin h)``. A list is rebuilt when its fastest particles have
        used up their skin (:meth:`covers`); the widening lets them last as long as the
        others for a few more pairs (Sedov 3-D: 40% fewer rebuilds). Twice the way: the
        bound charges the fastest particle's displacement twice, as its own and as the
        largest (``reach_i - d_i - max d``; Sedov 3-D at 32^3: 30 rebuilds against 34 with
        once the way, at the same largest reach)."""
        reach = h * (1.0 + skin)
        if lookahead > 0:
            reach = reach + np.minimum(2.0 * np.sqrt(np.einsum("nd,nd->n", v, v)) * lookahead, skin * h)
        L = domain.periodic_lengths
        if np.any(L > 0):  # the minimum image needs the support below half the box
            cap = 0.4999 * L[L > 0].min()
            if np.any(h > cap):
                raise ValueError(f"a smoothing length ({h.max():.4g}) exceeds half the periodic box "
                                 f"({0.5 * L[L > 0].min():.4g}): too few particles for this kernel")
            reach = np.minimum(reach, cap)
        ext = domain.extend(x, v, np.full(x.shape[0], reach.max()))
        if backend == "numba":  # a cell list, compiled; the same pairs (reference.fast)
            from . import fast

            pairs = fast.find_pairs(ext.x, reach[ext.parent], domain.periodic_lengths)
        else:
            pairs = find_pairs(ext.x, reach[ext.parent], domain.periodic_lengths)
        real = pairs.i < ext.n_real  # i < j, so i >= n_real means ghost-ghost
        if not np.all(real):
            # (row by row: a mask along the last axis gives columns of stride dim, which the
            # compiled separations cannot write through, and a 2-/3-D run with walls stopped
            # at its second step)
            pairs = Pairs(pairs.i[real], pairs.j[real], np.ascontiguousarray(pairs.x_ij[:, real]), pairs.r_ij[real])
        offset = ext.x - x[ext.parent] * ext.flip
        fences = None
        if domain.dim == 1:
            fences = Fences.build(ext.x[:, 0], reach, ext.n_real, float(L[0]), walls=domain.any_wall)
        return cls(ext, pairs, reach, x.copy(), offset, backend=backend, fences=fences)

    def displacements(self, domain: Domain, x) -> np.ndarray:
        """Each real particle's displacement since the build (minimum image), (N, dim)."""
        dx = x - self.x_built
        L = domain.periodic_lengths
        for d in range(dx.shape[1]):
            if L[d] > 0:
                dx[:, d] -= L[d] * np.rint(dx[:, d] / L[d])
        return dx

    def safe_radius(self, domain: Domain, x) -> np.ndarray:
        """The largest ``h_i`` the list still serves: a pair missing from it was at least
        ``reach_i`` apart and has closed by at most ``d_i + d_j <= d_i + max d``; in 1-D,
        also the distance to the nearest particle not in the list (:class:`Fences`; a tube
        whose gas moves as a whole keeps its list)."""
        L = domain.periodic_lengths
        if self.backend == "numba" and self.fences is None:  # the same numbers, in one compiled pass
            from . import fast

            return fast.safe_radius(x, self.x_built, L, self.reach)
        dx = self.displacements(domain, x)
        d = np.sqrt((dx * dx).sum(axis=1))  # summed in order, as the compiled pass does
        safe = self.reach - d - (float(d.max()) if d.size else 0.0)
        if self.fences is not None:
            ext = self.ext
            if L[0] > 0:  # no ghosts: the positions unwrapped since the build
                xe = self.x_built[:, 0] + dx[:, 0]
            else:
                xe = x[ext.parent, 0] * ext.flip[:, 0] + self.offset[:, 0]
            exact = self.fences.safe_radius(xe, ext.n_real, float(L[0]))
            if exact is not None:  # at most twice the search radius: an h that must grow more
                #                    searches again, and one that keeps growing is lost (DensityError)
                safe = np.maximum(safe, np.minimum(exact, 2.0 * self.reach))
        return safe

    def covers(self, domain: Domain, x, h) -> bool:
        return bool(np.all(h <= self.safe_radius(domain, x)))

    def touching(self, active) -> Pairs:
        """The pairs with at least one end in ``active`` (bool per real particle): all
        that the sums of the active particles read (individual time steps). The compiled
        loops take the whole list with the mask and skip the other pairs in place."""
        return self.narrow(self.pairs, active)

    def narrow(self, pairs: Pairs, active) -> Pairs:
        """The pairs of ``pairs`` (this list, or one of its selections) with an end in
        ``active`` (bool per real particle), in the list's order."""
        on = active[self.ext.parent]
        if self.backend == "numba":
            from . import fast

            return replace(self.pairs, sel=fast.touching(pairs, on))
        return pairs.subset(on[pairs.i] | on[pairs.j])

    def update(self, domain: Domain, x, v, pairs: Pairs | None = None):
        """Move ghosts with their parents and recompute pair geometry at ``x`` (the compiled
        backend: only that of ``pairs``, a selection from :meth:`touching`, when given)."""
        ext = self.ext
        if ext.n_ghost:
            ext.x = x[ext.parent] * ext.flip + self.offset
            ext.v = v[ext.parent] * ext.flip
        else:  # the real particles themselves (their offset is zero); nothing writes to ext.x, ext.v
            ext.x, ext.v = x, v
        if self.backend == "numba":
            from . import fast

            fast.separations(ext.x, self.pairs.i, self.pairs.j, domain.periodic_lengths,
                             self.pairs.x_ij, self.pairs.r_ij, sel=None if pairs is None else pairs.sel)
        else:
            self.pairs.refresh(ext.x, domain.periodic_lengths)


def density_sums(kernel: Kernel, pairs: Pairs, m_ext, h_ext, n_out, mode="gather", backend="numpy", rows=None):
    """``rho`` and ``d rho / d h`` over the pair list, self terms included.

    m_ext, h_ext : ndarray, shape (N_ext,); results have shape (n_out,) (the real ones),
    or those of ``rows`` only (indices of real particles: each needs only its own pairs).
    ``mode="gather"`` uses ``W(r_ij, h_i)`` for particle i; ``"scatter"`` ``W(r_ij, h_j)``
    (then ``d rho/d h`` is not defined and returned as zeros).

    Each pair is seen from both of its ends, ``a`` (``i`` then ``j``) with ``b`` the other:
    its kernel at ``h_a``, ``W = sigma/h_a^nu w(r/h_a)``, is one shape evaluation over the
    doubled list; the sums are of ``m_b w``, and ``sigma/h_a^nu`` multiplies each particle's
    total once.
    """
    n_ext = m_ext.shape[0]
    nu = kernel.dim
    gather = mode == "gather"
    if backend == "numba":  # the same sums, compiled (reference.fast)
        from . import fast

        rho, drho_dh = fast.density_sums(kernel, pairs, m_ext, h_ext, gather)
        return _with_self_terms(kernel, rho, drho_dh, m_ext, h_ext, n_out, gather, rows)
    pairs = pairs.compact()
    inv_h = 1.0 / h_ext
    sums = np.zeros(n_ext)     # gather: sum_b m_b w(q_ab), q_ab = r/h_a; scatter: rho itself
    dsums = np.zeros(n_ext)    # gather: sum_b m_b (nu w + q dw)
    for s, a, b, Ia in pairs.ends(CHUNK):
        r = pairs.r_ij[s]
        q = np.concatenate([r, r]) * inv_h[a]
        if gather:
            w, dw = kernel.w_and_dw(q)
            m_b = m_ext[b]
            scatter_add(sums, Ia, m_b * w)
            scatter_add(dsums, Ia, m_b * (nu * w + q * dw))
        else:  # m_a W(r, h_a) to b
            scatter_add(sums, Index(b), m_ext[a] * (kernel.sigma * inv_h[a] ** nu) * kernel.w(q))
    if not gather:
        return _with_self_terms(kernel, sums, dsums, m_ext, h_ext, n_out, gather, rows)
    # W = sigma/h^nu w and dW/dh = -sigma/h^(nu+1) (nu w + q dw): with the self term
    # m_a w(0) (q = 0), the factors of h_a once per particle, of the rows asked for only
    rows = slice(0, n_out) if rows is None else rows
    h, m_w0 = h_ext[rows], m_ext[rows] * kernel.w0
    norm = kernel.sigma / h**nu
    return norm * (sums[rows] + m_w0), -(norm / h) * (dsums[rows] + nu * m_w0)


def _with_self_terms(kernel, rho, drho_dh, m_ext, h_ext, n_out, gather, rows=None):
    """The real particles' sums (those of ``rows``) with their self terms ``m_i W(0, h_i)``
    (the compiled sums, and the scatter form)."""
    nu = kernel.dim
    rows = slice(0, n_out) if rows is None else rows
    h, m = h_ext[rows], m_ext[rows]
    rho = rho[rows] + m * kernel.W0 / h**nu
    if gather:
        drho_dh = -drho_dh[rows] - m * nu * kernel.W0 / h ** (nu + 1)
    else:
        drho_dh = np.zeros(rho.shape[0])
    return rho, drho_dh


def velocity_gradients(kernel: Kernel, pairs: Pairs, ext: Extended, m, rho, h, backend="numpy"):
    """``div v``, ``|curl v|`` and the shear ``tr(S S^T)`` of the real particles, from the
    velocity-gradient tensor (gather, h_i; Monaghan 1992, Cullen & Dehnen 2010 eq. 10):
    ``dv^a/dx^b|_i = -(1/rho_i) sum_j m_j v_ij^a d_b W_ij(h_i)``; ``S`` is its symmetric
    traceless part."""
    n = ext.n_real
    p = ext.parent
    dim = ext.x.shape[1]
    if backend == "numba":
        from . import fast

        grad = fast.gradient_sums(kernel, pairs, ext.v, p, m, h)
    else:
        grad = _gradient_sums(kernel, pairs, ext, m, h)
    G = -(grad[:n] / rho[:, None]).reshape(n, dim, dim)
    div = np.trace(G, axis1=1, axis2=2)
    if dim == 1:
        curl = np.zeros(n)
    elif dim == 2:
        curl = np.abs(G[:, 1, 0] - G[:, 0, 1])
    else:
        curl = np.sqrt((G[:, 2, 1] - G[:, 1, 2]) ** 2 + (G[:, 0, 2] - G[:, 2, 0]) ** 2 + (G[:, 1, 0] - G[:, 0, 1]) ** 2)
    S = 0.5 * (G + np.transpose(G, (0, 2, 1))) - (div / dim)[:, None, None] * np.eye(dim)
    shear2 = np.einsum("nab,nab->n", S, S)
    return div, curl, shear2


def _gradient_sums(kernel, pairs, ext, m, h):
    """``sum_j m_j v_ij^a e^b dW/dr(h_i)`` to both ends of each pair (extended particles)."""
    p = ext.parent
    dim = ext.x.shape[1]
    pairs = pairs.compact()
    grad = np.zeros((ext.x.shape[0], dim * dim))   # row-major (a, b)
    vT = np.ascontiguousarray(ext.v.T)
    for s in chunks(len(pairs)):
        i, j, r, x_ij = pairs.i[s], pairs.j[s], pairs.r_ij[s], pairs.x_ij[:, s]
        Ii, Ij = Index(i), Index(j)
        e = x_ij / np.where(r > 0, r, 1.0)                 # (dim, P)
        v_ij = vT[:, i] - vT[:, j]                          # (dim, P)
        w_i = m[p[j]] * kernel.dW_dr(r, h[p[i]])
        w_j = m[p[i]] * kernel.dW_dr(r, h[p[j]])
        outer = (v_ij[:, None, :] * e[None, :, :]).reshape(dim * dim, -1)  # v^a e^b
        scatter_add_vec(grad, Ii, outer, w_i)
        scatter_add_vec(grad, Ij, outer, w_j)
    return grad


def signed_density_ratio(kernel: Kernel, pairs: Pairs, ext: Extended, m, rho, h, sign, backend="numpy"):
    """Cullen & Dehnen (2010) eq. 17: ``R_i = (1/rho_i) sum_j sign(div v_j) m_j W_ij(h_i)``,
    self term included; ``sign`` is per real particle."""
    n = ext.n_real
    p = ext.parent
    if backend == "numba":  # the same sums, compiled (reference.fast); sigma/h^nu once per particle
        from . import fast

        sign_m = sign * m
        shape = fast.signed_sums(kernel, pairs, p, ext.x.shape[0], sign_m, h)
        return kernel.sigma / h**kernel.dim * (shape[:n] + sign_m * kernel.w0) / rho
    pairs = pairs.compact()
    out = np.zeros(ext.x.shape[0])
    for s in chunks(len(pairs)):
        i, j, r = pairs.i[s], pairs.j[s], pairs.r_ij[s]
        scatter_add(out, Index(i), sign[p[j]] * m[p[j]] * kernel.W(r, h[p[i]]))
        scatter_add(out, Index(j), sign[p[i]] * m[p[i]] * kernel.W(r, h[p[j]]))
    return (out[:n] + sign * m * kernel.W0 / h**kernel.dim) / rho


@dataclass
class DensityResult:
    rho: np.ndarray
    h: np.ndarray
    drho_dh: np.ndarray
    f: np.ndarray
    iterations: int
    unconverged: np.ndarray = field(default_factory=lambda: np.empty(0, int))
    cache: NeighbourCache | None = None
    pairs: Pairs | None = None  # the pairs summed (all of the cache's, or those touching ``active``)
    pair_sums: int = 0  # pairs visited by the density sums, all passes (the benchmarks' throughput)


class DensityError(ArithmeticError):
    """The ``h`` iteration has no solution within reach (isolated particles)."""

    def __init__(self, message, particles):
        super().__init__(message)
        self.particles = particles


def compute_density(kernel: Kernel, domain: Domain, x, v, m, h_guess, *, eta=None, fixed_h=False,
                    tol=1e-10, max_iter=100, skin=0.1, cache: NeighbourCache | None = None,
                    mode="gather", backend="numpy", active=None, lookahead=0.0) -> DensityResult:
    """Density, smoothing length and ``f_i`` of the real particles.

    x, v : ndarray, shape (N, dim); m, h_guess : ndarray, shape (N,).
    With ``fixed_h`` the given ``h`` is used as is and ``f_i`` is still the grad-h
    term of that ``h``; otherwise ``h`` solves ``rho h^nu = m eta^nu``.
    ``active`` (bool, shape (N,)): only these particles' ``h`` is solved for and only
    the pairs touching them are summed; the other entries of the result are
    meaningless (their ``h`` is the given one, used by their active neighbours).
    """
    nu = kernel.dim
    eta = kernel.eta if eta is None else float(eta)
    if not fixed_h and mode == "gather":
        kernel.check_eta(eta)
    n = x.shape[0]
    h = np.array(h_guess, dtype=float)
    target = m * eta**nu
    lo = np.zeros(n)
    hi = np.full(n, np.inf)
    iterations = 0
    visited = 0
    unconverged = np.empty(0, int)
    subset = active is not None
    active = np.ones(n, bool) if active is None else np.array(active, bool)  # still iterating
    solve = active.copy()
    converged = False
    rho, drho = np.zeros(n), np.zeros(n)  # each particle's sums at its h, kept as it converges
    for attempt in range(20):
        safe = None if cache is None else cache.safe_radius(domain, x)
        if cache is None or not (h <= safe).all():  # (cache.covers, with safe kept for below)
            cache = NeighbourCache.build(domain, x, v, h, skin, backend=backend, lookahead=lookahead)
            safe = None
            pairs = cache.touching(solve) if subset else cache.pairs
        elif subset and cache.backend == "numba":  # the selection first, then its geometry only
            pairs = cache.touching(solve)
            cache.update(domain, x, v, pairs)
        else:
            cache.update(domain, x, v)
            pairs = cache.touching(solve) if subset else cache.pairs
        if fixed_h or mode == "scatter":
            break
        # the pair list holds every pair closer than max(h_i, h_j) while h_i <= safe_i
        if safe is None:
            safe = cache.safe_radius(domain, x)
        regrow = False
        # Newton on F(h) = rho h^nu - m eta^nu, safeguarded by the bracket [lo, hi], for
        # the particles still iterating only (``it``: their indices; with individual steps
        # a few per cent of them). A particle's sums read only its own pairs and its own h:
        # once most have converged, the passes sum only the pairs of the rest (``summed``),
        # in the list's order, so each particle's sums are those of the whole list
        if cache.backend == "numba":  # the same passes and steps, one compiled call (reference.fast)
            from . import fast

            passes, seen, left = fast.h_iterate(kernel, pairs, cache.ext.parent, n, m, h, target, lo, hi, safe,
                                                active, rho, drho, tol, _ROUND_OFF, _PAST_REACH, _REGROW,
                                                max_iter)
            iterations += passes
            visited += seen
            if left < 0:  # a root past the search radius: search again at the grown h
                beyond = active & (lo >= safe * _PAST_REACH)
                cache = None
                continue
            converged = left == 0
            if not converged:
                unconverged = np.flatnonzero(active)
            break
        it = np.flatnonzero(active)
        summed, width = pairs, it.size
        m_ext = cache.ext.of_parents(m)
        for _ in range(max_iter):
            iterations += 1
            rk, drk = density_sums(kernel, summed, m_ext, cache.ext.of_parents(h), n, backend=backend, rows=it)
            visited += summed.visited
            rho[it], drho[it] = rk, drk
            hk, hk_nu, target_k = h[it], h[it] ** nu, target[it]
            F = rk * hk_nu - target_k
            lo_k = np.where(F < 0, np.maximum(lo[it], hk), lo[it])
            hi_k = np.where(F > 0, np.minimum(hi[it], hk), hi[it])
            lo[it], hi[it] = lo_k, hi_k
            safe_k = safe[it]
            out = lo_k >= safe_k * _PAST_REACH  # root past the search radius
            if out.any():
                beyond = np.zeros(n, bool)
                beyond[it[out]] = True
                h[it[out]] = _REGROW * safe_k[out]
                regrow = True
                break
            dF = drk * hk_nu + nu * rk * hk ** (nu - 1)
            with np.errstate(divide="ignore", invalid="ignore"):
                h_new = hk - F / dF
            outside = ~((h_new >= lo_k) & (h_new <= hi_k) & np.isfinite(h_new))
            bisect = np.where(np.isfinite(hi_k), 0.5 * (lo_k + hi_k), 1.5 * hk)
            h_new = np.minimum(np.where(outside, bisect, h_new), safe_k)  # F is exact only inside the searched radius
            done = (np.abs(h_new - hk) <= tol * hk) | (np.abs(F) <= _ROUND_OFF * target_k)
            # a converged h is kept as it is, so this evaluation's rho belongs to it exactly
            h[it[~done]] = h_new[~done]
            active[it[done]] = False
            it = it[~done]
            if it.size == 0:
                converged = True
                break
            if 2 * it.size <= width:
                summed, width = cache.narrow(summed, active), it.size
        else:
            unconverged = np.flatnonzero(active)
        if not regrow:
            break
        cache = None
    else:
        grown = np.flatnonzero(beyond)
        raise DensityError(f"the smoothing lengths of {grown.size} particles kept growing past the "
                           f"neighbour search radius (20 searches, h up to {h.max():.3g}): these "
                           "particles have lost their neighbours", grown)
    if not converged:  # fixed h, scatter, or particles left unconverged: the sums at the final h
        rho, drho = density_sums(kernel, pairs, cache.ext.of_parents(m), cache.ext.of_parents(h), n, mode=mode,
                                 backend=backend)
        visited += pairs.visited
    with np.errstate(divide="ignore", invalid="ignore"):  # a subset's inactive particles: not summed
        f = 1.0 / (1.0 + h / (nu * rho) * drho) if mode == "gather" else np.ones(n)
    return DensityResult(rho=rho, h=h, drho_dh=drho, f=f, iterations=iterations,
                         unconverged=unconverged, cache=cache, pairs=pairs, pair_sums=visited)


def interpolate(kernel: Kernel, domain: Domain, x, m, rho, h, field_values, points):
    """SPH estimate of a field at arbitrary ``points`` (physics.md sec. 1, scatter form):
    ``F(p) = sum_j m_j / rho_j F_j W(|p - x_j|, h_j)``.

    x : (N, dim); m, rho, h : (N,); field_values : (N,) or (N, k); points : (M, dim).
    Returns shape (M,) or (M, k).
    """
    from scipy.spatial import cKDTree

    points = np.atleast_2d(np.asarray(points, dtype=float))
    F = np.asarray(field_values, dtype=float)
    vec = F.ndim == 2
    F2 = F if vec else F[:, None]
    L = domain.periodic_lengths
    boxsize = L if np.any(L > 0) else None
    lo = np.asarray(domain.lower, float)
    xs, ps = x - lo, points - lo
    if boxsize is not None:
        xs, ps = xs.copy(), ps.copy()
        for d in range(xs.shape[1]):
            if L[d] > 0:
                xs[:, d] = np.mod(xs[:, d], L[d]) % L[d]
                ps[:, d] = np.mod(ps[:, d], L[d]) % L[d]
    tp, tx = cKDTree(ps, boxsize=boxsize), cKDTree(xs, boxsize=boxsize)
    res = tp.sparse_distance_matrix(tx, float(h.max()), output_type="ndarray")
    a, b, r = res["i"], res["j"], res["v"]
    keep = r < h[b]
    a, b, r = a[keep], b[keep], r[keep]
    wgt = m[b] / rho[b] * kernel.W(r, h[b])
    out = np.zeros((points.shape[0], F2.shape[1]))
    scatter_add_vec(out, a, F2[b].T, wgt)  # zero distances (coincident points) are included
    return out if vec else out[:, 0]
