"""The fast pair-list path against the O(N^2) oracle, and conservation per evaluation."""
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from reference.dense import dense_density, dense_derivatives, dense_solve_h
from reference.pairs.domain import Domain
from reference.simulation import Config, Simulation
from reference.physics.viscosity import Viscosity


def system(dim, n_side, periodic, seed, jitter=0.3):
    rng = np.random.default_rng(seed)
    g = (np.arange(n_side) + 0.5) / n_side
    x = np.stack(np.meshgrid(*[g] * dim, indexing="ij"), -1).reshape(-1, dim)
    x = x + jitter / n_side * rng.uniform(-1, 1, x.shape)
    N = len(x)
    m = rng.uniform(0.8, 1.2, N) / N
    v = rng.normal(0, 0.3, x.shape)
    A = rng.uniform(0.5, 1.5, N)
    kind = "periodic" if periodic else "open"
    dom = Domain((0.0,) * dim, (1.0,) * dim, (kind,) * dim)
    if not periodic:
        x = x  # open: the same points, no images
    return dom, x, v, m, A


CASES = [(1, 40, True), (1, 40, False), (2, 16, True), (2, 12, False), (3, 8, True), (3, 6, False)]


@pytest.mark.parametrize("dim,n_side,periodic", CASES)
@pytest.mark.parametrize("kernel", ["cubic", "wendland2"])
@pytest.mark.parametrize("viscous", [False, True])
def test_fast_matches_dense(dim, n_side, periodic, kernel, viscous):
    dom, x, v, m, A = system(dim, n_side, periodic, seed=dim * 10 + n_side)
    cfg = Config(kernel=kernel, viscosity=Viscosity() if viscous else None, h_tolerance=1e-13)
    h0 = 2.0 * (m.mean()) ** (1 / dim) * np.ones(len(m))  # a poor guess on purpose
    sim = Simulation(dom, x, v, m, h0, 5 / 3, cfg, A=A)
    s = sim.state
    L = dom.periodic_lengths
    h_dense = dense_solve_h(sim.kernel, s.x, m, sim.kernel.eta, L)
    assert_allclose(s.h, h_dense, rtol=1e-11)
    rho, f, a, du = dense_derivatives(sim.kernel, s.x, v, m, s.h, A, 5 / 3, L, alpha=1.0 if viscous else None)
    assert_allclose(s.rho, rho, rtol=1e-12)
    assert_allclose(s.f, f, rtol=1e-12)
    scale = np.abs(a).max()
    assert_allclose(sim.derivs.a, a, rtol=1e-10, atol=1e-12 * scale)
    assert_allclose(sim.derivs.du_dt, du, rtol=1e-10, atol=1e-12 * np.abs(du).max())


@pytest.mark.parametrize("dim,n_side,periodic", CASES)
@pytest.mark.parametrize("switch", ["none", "balsara"])
def test_momentum_and_energy_conserved_to_roundoff(dim, n_side, periodic, switch):
    dom, x, v, m, A = system(dim, n_side, periodic, seed=7 + dim)
    sim = Simulation(dom, x, v, m, 2.0 * m.mean() ** (1 / dim) * np.ones(len(m)), 1.4,
                     Config(viscosity=Viscosity(switch=switch)), A=A)
    d, s = sim.derivs, sim.state
    ma = m[:, None] * d.a
    eps = np.finfo(float).eps
    assert np.all(np.abs(ma.sum(0)) <= 50 * eps * np.abs(ma).sum(0))
    work = np.sum(m[:, None] * v * d.a)
    heat = np.sum(m * d.du_dt)
    assert abs(work + heat) <= 50 * eps * (np.sum(np.abs(m[:, None] * v * d.a)) + np.sum(np.abs(m * d.du_dt)))
    if not periodic and dim > 1:
        r = s.x - 0.5
        torque = (r[:, 0] * ma[:, 1] - r[:, 1] * ma[:, 0]).sum() if dim == 2 else np.cross(r, ma).sum(0)
        assert np.all(np.abs(torque) <= 100 * eps * np.abs(ma).sum() * 1.0)


def test_asymmetric_force_negative_control_breaks_momentum():
    dom, x, v, m, A = system(2, 12, True, seed=3)
    sim = Simulation(dom, x, v, m, 0.2 * np.ones(len(m)), 1.4, Config(antisymmetric=False), A=A)
    ma = m[:, None] * sim.derivs.a
    assert np.abs(ma.sum(0)).max() > 1e-6 * np.abs(ma).sum()


def _missing_pairs(cache, dom, x, h):
    """The pairs a fresh search at ``x`` finds with ``r < max(h_i, h_j)`` that the kept list,
    its geometry refreshed at ``x``, lacks (by parent indices)."""
    from reference.pairs.neighbours import find_pairs

    cache.update(dom, x, np.zeros_like(x))
    p = cache.ext.parent
    kept = {(min(p[a], p[b]), max(p[a], p[b])) for a, b, r in zip(cache.pairs.i, cache.pairs.j, cache.pairs.r_ij)
            if r < max(h[p[a]], h[p[b]])}
    fresh = find_pairs(x, h, dom.periodic_lengths)
    return set(zip(fresh.i.tolist(), fresh.j.tolist())) - kept


@pytest.mark.parametrize("seed", range(6))
def test_a_reused_neighbour_list_holds_every_interacting_pair(seed):
    """While NeighbourCache.covers() says so, the kept list (geometry refreshed) contains
    every pair with r < max(h_i, h_j) that a fresh search finds: checked with particles
    moved by very different amounts (the per-particle criterion h_i + d_i + max d <= reach_i)."""
    from reference.density import NeighbourCache
    from reference.pairs.domain import Domain

    rng = np.random.default_rng(seed)
    dim = 1 + seed % 3
    n = {1: 200, 2: 400, 3: 500}[dim]
    dom = Domain((0.0,) * dim, (1.0,) * dim, ("periodic",) * dim)
    x0 = rng.random((n, dim))
    h = 2.2 * (1.0 / n) ** (1.0 / dim) * np.exp(0.3 * rng.random(n))
    cache = NeighbourCache.build(dom, x0, np.zeros_like(x0), h, 0.2)
    checked = 0
    for scale in (0.02, 0.05, 0.1, 0.2):
        step = np.zeros_like(x0)
        movers = rng.random(n) < 0.1  # a few particles move far, the rest barely
        step[movers] = scale * h[movers, None] * rng.standard_normal((movers.sum(), dim))
        x1 = np.mod(x0 + step, 1.0)
        if not cache.covers(dom, x1, h):
            continue
        checked += 1
        missing = _missing_pairs(cache, dom, x1, h)
        assert not missing, len(missing)
    assert checked >= 1


@pytest.mark.parametrize("seed", range(4))
def test_a_list_widened_for_its_movers_holds_every_interacting_pair(seed):
    """A list built with the movers' velocities and the last list's lifetime (the widening
    ``min(2 |v| lookahead, skin h)``) keeps every pair a fresh search finds while covers()
    says so, as the movers go their way; and the widening is what lets it cover them: the
    bound charges a mover's way twice (its own and the largest), so twice the way lets it
    last the lookahead and then what its plain skin gives it, to t = 2 lifetimes here (once
    the way: 1.5)."""
    from reference.density import NeighbourCache
    from reference.pairs.domain import Domain

    rng = np.random.default_rng(seed)
    dim = 2 + seed % 2
    n = {2: 400, 3: 500}[dim]
    dom = Domain((0.0,) * dim, (1.0,) * dim, ("periodic",) * dim)
    x0 = rng.random((n, dim))
    h = np.full(n, 2.2 * (1.0 / n) ** (1.0 / dim))  # one h: the movers, not the largest h, bound the others
    v = np.zeros_like(x0)
    movers = rng.random(n) < 0.1
    way = rng.standard_normal((movers.sum(), dim))
    v[movers] = h[movers, None] * way / np.linalg.norm(way, axis=1, keepdims=True)  # h per unit time
    life = 0.05
    widened = NeighbourCache.build(dom, x0, v, h, 0.1, lookahead=life)
    plain = NeighbourCache.build(dom, x0, v, h, 0.1)
    checked = beyond_plain = 0
    for t in (0.25, 0.5, 0.75, 1.25, 1.5, 1.75):
        x1 = np.mod(x0 + t * life * v, 1.0)
        if not widened.covers(dom, x1, h):
            continue
        checked += 1
        beyond_plain += not plain.covers(dom, x1, h)
        missing = _missing_pairs(widened, dom, x1, h)
        assert not missing, len(missing)
    assert widened.covers(dom, np.mod(x0 + 1.75 * life * v, 1.0), h)
    assert checked >= 1 and beyond_plain >= 1, (checked, beyond_plain)


def _brute_pairs(x, radius, periodic):
    """Every unordered pair with r_ij < max(radius_i, radius_j), by all N^2 separations."""
    d = x[:, None, :] - x[None, :, :]
    for k, L in enumerate(periodic):
        if L > 0:
            d[..., k] -= L * np.rint(d[..., k] / L)
    r = np.sqrt((d**2).sum(-1))
    i, j = np.nonzero((r < np.maximum(radius[:, None], radius[None, :])) & np.triu(np.ones(r.shape, bool), 1))
    return set(zip(i.tolist(), j.tolist()))


@pytest.mark.parametrize("dim,periodic", [(1, True), (1, False), (2, True), (3, False)])
@pytest.mark.parametrize("seed", range(4))
def test_pair_search_finds_exactly_the_pairs_of_all_separations(dim, periodic, seed):
    """The NumPy search (sorting in 1-D, cKDTree above) and the compiled cell list both
    return exactly the brute-force set, with correct geometry: random points (some
    coincident, some on the box's faces), radii varying 8-fold."""
    from reference import fast
    from reference.pairs.neighbours import find_pairs

    rng = np.random.default_rng(seed)
    n = {1: 120, 2: 150, 3: 150}[dim]
    x = rng.random((n, dim))
    x[:5] = x[5:10]            # coincident points
    x[10:12] = 0.0             # on the lower faces
    radius = {1: 0.03, 2: 0.09, 3: 0.18}[dim] * 8 ** (rng.random(n) - 0.5)
    L = np.full(dim, 1.0 if periodic else 0.0)
    want = _brute_pairs(x, radius, L)
    finders = [find_pairs] + ([fast.find_pairs] if fast.available() else [])
    for find in finders:
        p = find(x, radius, L)
        got = list(zip(p.i.tolist(), p.j.tolist()))
        assert len(got) == len(set(got)) and set(got) == want, find.__module__
        assert np.all(p.i < p.j)
        d = x[p.i] - x[p.j]
        if periodic:
            d -= np.rint(d)
        assert_allclose(p.x_ij.T, d, atol=1e-15)
        assert_allclose(p.r_ij, np.sqrt((d**2).sum(1)), atol=1e-15)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("regrow", [False, True])
def test_h_iteration_over_the_pairs_still_iterating_matches_the_oracle(backend, dim, regrow, monkeypatch):
    """Once most particles have converged, the h iteration sums only the pairs of the rest
    (NeighbourCache.narrow): every particle's rho, h and f are still those of the whole
    list - the O(N^2) oracle's to round-off, and bit for bit those of an iteration that
    never narrows. Guesses mixed on purpose: most nearly right, a few far off; with
    ``regrow`` those few far too small, so their roots lie past the search radius and the
    list is rebuilt after the others have converged (who keep their sums)."""
    from reference import fast
    from reference.density import NeighbourCache, compute_density
    from reference.physics.kernels import get_kernel

    if backend == "numba" and not fast.available():
        pytest.skip("numba not installed")
    dom, x, v, m, A = system(dim, {1: 60, 2: 14, 3: 7}[dim], True, seed=7 + dim)
    kernel = get_kernel("cubic", dim)
    L = dom.periodic_lengths
    h_true = dense_solve_h(kernel, x, m, kernel.eta, L)
    rng = np.random.default_rng(dim)
    few = rng.random(len(m)) < 0.2
    guess = h_true * (np.where(few, 0.4, 1.0) if regrow else np.where(few, rng.uniform(0.7, 1.4, len(m)), 1 + 1e-7))

    def solve():
        return compute_density(kernel, dom, x, v, m, guess, tol=1e-13, backend=backend)

    res = solve()
    assert res.pair_sums < res.iterations * len(res.cache.pairs)  # later passes did narrow
    rho, drho = dense_density(kernel, x, m, res.h, L)
    assert_allclose(res.h, h_true, rtol=1e-11)
    assert_allclose(res.rho, rho, rtol=1e-12)
    assert_allclose(res.f, 1.0 / (1.0 + res.h / (dim * rho) * drho), rtol=1e-11)
    with monkeypatch.context() as mp:
        mp.setattr(NeighbourCache, "narrow", lambda self, pairs, active: pairs)
        real = fast.h_iterate  # the compiled iteration narrows inside its one call
        mp.setattr(fast, "h_iterate", lambda *args: real(*args, narrow=False))
        whole = solve()
    for name in ("rho", "h", "f", "drho_dh"):
        assert np.array_equal(getattr(res, name), getattr(whole, name)), name
    if regrow:
        return
    # negative control: narrowed to the pairs with both ends still iterating (a particle
    # loses its pairs with converged neighbours) - the oracle comparison fails
    with monkeypatch.context() as mp:
        def both_ends(self, pairs, active):
            on = active[self.ext.parent]
            keep = on[pairs.i] & on[pairs.j]
            if pairs.sel is not None:
                return replace(pairs, sel=pairs.sel[keep[pairs.sel]])
            return replace(pairs, sel=np.flatnonzero(keep)) if backend == "numba" else pairs.subset(keep)
        mp.setattr(NeighbourCache, "narrow", both_ends)
        real = fast.h_iterate

        def narrowed_to_both_ends(kernel, pairs, parent, n, m, h, target, lo, hi, safe, going, *rest):
            # the compiled iteration with that narrowing: pass by pass (its state is in the
            # arrays) until half have converged, then over the pairs with both ends iterating
            args, max_iter = (parent, n, m, h, target, lo, hi, safe, going, *rest[:-1]), rest[-1]
            passes = seen = 0
            width = np.count_nonzero(going)
            while passes < max_iter:
                done, visited, left = real(kernel, pairs, *args, 1, narrow=False)
                passes, seen = passes + done, seen + visited
                if left <= 0 or 2 * left <= width:
                    break
            if left <= 0 or passes == max_iter:
                return passes, seen, left
            more = real(kernel, both_ends(res.cache, pairs, going), *args, max_iter - passes, narrow=False)
            return passes + more[0], seen + more[1], more[2]
        mp.setattr(fast, "h_iterate", narrowed_to_both_ends)
        broken = solve()
    assert not np.allclose(broken.rho, dense_density(kernel, x, m, broken.h, L)[0], rtol=1e-6)


def test_pair_ends_see_each_pair_from_both_ends_and_keep_only_small_lists():
    """Pairs.ends: every pair twice, as (i, j) and (j, i), chunk by chunk; kept for a list
    of one chunk (the h iteration's repeated passes), never for a longer one (memory)."""
    from reference.pairs.neighbours import Pairs

    rng = np.random.default_rng(5)
    for n_pairs, size, kept in ((500, 1024, True), (2500, 1024, False)):
        i = np.sort(rng.integers(0, 300, n_pairs)).astype(np.int32)
        j = (i + 1 + rng.integers(0, 50, n_pairs)).astype(np.int32)
        p = Pairs(i, j, np.zeros((1, n_pairs)), np.zeros(n_pairs))
        ends = list(p.ends(size))
        a = np.concatenate([e[1] for e in ends])
        b = np.concatenate([e[2] for e in ends])
        seen = sorted(zip(a.tolist(), b.tolist()))
        assert seen == sorted(list(zip(i.tolist(), j.tolist())) + list(zip(j.tolist(), i.tolist())))
        for s, aa, bb, idx in ends:  # each chunk's index is its own a, shifted
            assert np.array_equal(idx.local + idx.lo, aa)
            assert np.array_equal(np.sort(np.concatenate([p.i[s], p.j[s]])), np.sort(aa))
        assert (p._ends is not None) == kept
        if kept:
            assert p.ends(size) is p.ends(size)
