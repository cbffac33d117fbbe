"""The 1-D neighbour list kept by its fences (reference.density.Fences): whenever the list
says it still serves the smoothing lengths, it holds every pair a fresh search needs, in
periodic, open and walled tubes, with the gas translated, compressed, expanded and stirred
until particles swap places; a list that ignored swaps is caught; and a run that keeps its
list by the fences is bit for bit the run that rebuilds it by the displacement bound."""
import numpy as np
import pytest

from reference import density, runner, scenes
from reference.density import Fences, NeighbourCache
from reference.pairs.domain import Domain


def _needed(dom, x, h):
    """Every pair (real-real and real-ghost) with r < max(h_i, h_j), by all separations, as
    keys (parent, ghost offset) so that lists built at different times compare."""
    ext = dom.extend(x, np.zeros_like(x), np.full(len(x), 2 * h.max()))
    off = np.round(ext.x[:, 0] - x[ext.parent, 0] * ext.flip[:, 0], 12)
    d = ext.x[:, None, 0] - ext.x[None, :, 0]
    L = dom.periodic_lengths[0]
    if L > 0:
        d -= L * np.rint(d / L)
    hp = h[ext.parent]
    a, b = np.nonzero((np.abs(d) < np.maximum(hp[:, None], hp[None, :])) & np.triu(np.ones(d.shape, bool), 1))
    real = a < ext.n_real
    return {frozenset({(ext.parent[i], off[i]), (ext.parent[j], off[j])}) for i, j in zip(a[real], b[real])}


def _kept(cache, dom, x, h):
    cache.update(dom, x, np.zeros_like(x))
    ext, p = cache.ext, cache.ext.parent
    off = np.round(ext.x[:, 0] - x[p, 0] * ext.flip[:, 0], 12)
    i, j, r = cache.pairs.i, cache.pairs.j, cache.pairs.r_ij
    use = r < np.maximum(h[p[i]], h[p[j]])
    return {frozenset({(p[a], off[a]), (p[b], off[b])}) for a, b in zip(i[use], j[use])}


def _motions(rng, x0, h0, lo, hi):
    """Displacements far past any skin: translation, compression, expansion, stirring (so
    that particles swap), each with smoothing lengths growing or shrinking."""
    n, width = len(x0), hi - lo
    mid = 0.5 * (lo + hi)
    for k in range(24):
        kind = k % 4
        if kind == 0:
            x = x0 + (0.5 + k / 10) * h0.mean()
        elif kind == 1:
            x = mid + (x0 - mid) * (0.8 + 0.01 * k)
        elif kind == 2:
            x = mid + (x0 - mid) * (1.02 + 0.01 * k)
        else:
            x = x0 + (0.05 + 0.02 * k) * h0.mean() * rng.standard_normal(x0.shape)
        h = h0 * np.exp(0.15 * rng.uniform(-1, 1, n))
        yield x, h, width


def _violations(boundary, seed, monkeypatch=None):
    rng = np.random.default_rng(seed)
    n = 120
    dom = Domain((0.0,), (1.0,), (boundary,))
    x0 = np.sort(rng.uniform(0.02, 0.98, (n, 1)), axis=0)
    h0 = 2.5 / n * np.exp(0.4 * rng.random(n))
    cache = NeighbourCache.build(dom, x0, np.zeros_like(x0), h0, 0.3)
    assert cache.fences is not None
    covered = missing = 0
    for x, h, width in _motions(rng, x0, h0, 0.0, 1.0):
        if boundary == "periodic":
            x = np.mod(x, 1.0)
        elif boundary == "wall":
            x = np.clip(x, 1e-9, 1.0 - 1e-9)
        else:
            x = x.copy()
        if not cache.covers(dom, x, h):
            continue
        covered += 1
        missing += len(_needed(dom, x, h) - _kept(cache, dom, x, h))
    return covered, missing


@pytest.mark.parametrize("boundary", ["periodic", "open", "wall"])
@pytest.mark.parametrize("seed", range(3))
def test_a_fenced_list_holds_every_needed_pair(boundary, seed):
    covered, missing = _violations(boundary, seed)
    assert missing == 0
    assert covered >= 3  # the list was kept through motions far past its skin


def _overtaking():
    """A line where particle k (small h) overtakes i's fence f and comes within h_i of i
    while every particle stays short of its own fences: only the order shows it."""
    dom = Domain((-1.0,), (25.0,), ("open",))
    #             i    a    f    k    far
    x0 = np.array([0.0, 2.4, 3.0, 3.5, 10.0, 20.0])[:, None]
    h = np.array([2.0, 0.3, 0.5, 1.0, 0.3, 0.3])
    cache = NeighbourCache.build(dom, x0, np.zeros_like(x0), h, 0.3)
    x1 = x0.copy()
    x1[3] = 1.5  # k, past a and f, 1.5 < h_i from i: the pair (i, k) is needed, not listed
    return dom, cache, x1, h


def test_a_particle_overtaking_a_fence_makes_the_list_stale():
    dom, cache, x1, h = _overtaking()
    assert frozenset({(0, 0.0), (3, 0.0)}) in _needed(dom, x1, h) - _kept(cache, dom, x1, h)
    assert not cache.covers(dom, x1, h)


def test_fences_that_ignore_swapped_particles_are_caught(monkeypatch):
    """Negative control: without the order check the overtaking particle is hidden behind
    the fence and the list claims to serve."""
    def no_order_check(self, xe, n_real, L):
        x = xe[:n_real]
        gap_up = np.where(self.up >= 0, xe[self.up] + self.up_shift * L - x, self.beyond_end)
        gap_down = np.where(self.down >= 0, x - xe[self.down] - self.down_shift * L, self.beyond_end)
        return np.minimum(gap_up, gap_down)

    monkeypatch.setattr(Fences, "safe_radius", no_order_check)
    dom, cache, x1, h = _overtaking()
    assert cache.covers(dom, x1, h)  # the broken fences are fooled


def test_fences_of_a_periodic_line_wrap():
    """The nearest particle beyond the radius may be an image one box away."""
    xe = np.array([0.05, 0.5, 0.95])
    f = Fences.build(xe, np.full(3, 0.2), 3, 1.0)
    # particle 0's neighbour below is particle 2 one box down (at -0.05), within 0.2: the
    # fence below is particle 1 one box down (at -0.5)
    assert f.down[0] == 1 and f.down_shift[0] == -1.0
    assert f.up[0] == 1 and f.up_shift[0] == 0.0
    assert np.isclose(f.safe_radius(xe, 3, 1.0)[0], 0.45)


@pytest.mark.parametrize("layout", ["periodic", "walls"])
def test_a_run_kept_by_fences_is_the_run_rebuilt_by_displacements(layout, monkeypatch):
    """The NumPy 1-D sums over a kept list add exact zeros for its far pairs in the same
    order: a Sod run that keeps its list (2 builds) equals bit for bit one that rebuilds
    whenever the displacement bound says so."""
    scene = scenes.get_scene("sod", n=100, gamma=5 / 3, layout=layout, t_end=0.1)
    cfg = runner.make_config(scene, timesteps="global", backend="numpy")
    kept = runner.run_scene(scene, cfg)
    real_build = NeighbourCache.build.__func__

    def unfenced(cls, *a, **k):
        cache = real_build(cls, *a, **k)
        cache.fences = None
        return cache

    monkeypatch.setattr(NeighbourCache, "build", classmethod(unfenced))
    rebuilt = runner.run_scene(scene, cfg)
    assert rebuilt.neighbour_builds > 4 * kept.neighbour_builds
    for name in ("x", "v", "rho", "h", "A"):
        assert np.array_equal(getattr(kept.state, name), getattr(rebuilt.state, name)), name
    assert density.NeighbourCache is NeighbourCache
