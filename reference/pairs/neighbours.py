"""Neighbour pairs from ``scipy.spatial.cKDTree``, as unordered index arrays ``i < j``.

A pair ``(i, j)`` is kept when ``r_ij < max(rad_i, rad_j)``: it is then in the gather
sphere of one of them, which is what density (both sides' kernels evaluated on the
pair) and the symmetric force need. Periodic dimensions use the tree's ``boxsize``
(0 for a non-periodic dimension) and minimum-image separations.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .pairsum import Index, chunks

__all__ = ["Pairs", "find_pairs", "separations"]


@dataclass
class Pairs:
    """Unordered pairs and their geometry.

    Attributes
    ----------
    i, j : ndarray
        Shape (P,), int32 or int64, ``i < j``.
    x_ij : ndarray
        Shape (dim, P), ``x_i - x_j`` (minimum image); one contiguous row per dimension,
        as the pair loops read it.
    r_ij : ndarray
        Shape (P,).
    sel : ndarray of int, or None
        The indices of the pairs that count (individual time steps: those touching an
        active particle; the compiled loops visit only these, the NumPy code takes them
        out as a list of their own with :meth:`compact`).
    """

    i: np.ndarray
    j: np.ndarray
    x_ij: np.ndarray
    r_ij: np.ndarray
    sel: np.ndarray | None = None
    _ends: tuple | None = field(default=None, repr=False, compare=False)
    # the compiled search's index of the list by cell (reference.fast.CellIndex), or None:
    # lets the scan for active pairs skip the cells far from every active particle
    cells: object | None = field(default=None, repr=False, compare=False)

    def __len__(self):
        return int(self.i.size)

    def subset(self, keep) -> "Pairs":
        """The pairs where ``keep`` (bool, shape (P,)) is set, geometry included."""
        return Pairs(self.i[keep], self.j[keep], self.x_ij[:, keep], self.r_ij[keep])

    def compact(self) -> "Pairs":
        """The pairs that count (see ``sel``) as a list of their own."""
        return self if self.sel is None else self.subset(self.sel)

    def ends(self, size: int):
        """Each pair seen from both ends, per chunk of ``size`` pairs: ``(s, a, b, Index(a))``
        with ``s`` the chunk's slice, ``a`` its ``i`` then its ``j`` and ``b`` the other end.
        A list of one chunk keeps them (indices only: the geometry may be refreshed), as the
        h iteration sums it several times; a longer list makes them chunk by chunk, so that
        no list-sized arrays are added (at 1e6 particles in 3-D they would be ~1 GB)."""
        def chunk(s):
            a = np.concatenate([self.i[s], self.j[s]])
            return s, a, np.concatenate([self.j[s], self.i[s]]), Index(a)

        if len(self) > size:
            return (chunk(s) for s in chunks(len(self), size))
        if self._ends is None or self._ends[0] != size:
            self._ends = (size, [chunk(slice(0, len(self)))])
        return self._ends[1]

    @property
    def visited(self) -> int:
        """How many pairs a sum over this list visits (its selection's, when it has one)."""
        return len(self) if self.sel is None else int(self.sel.shape[0])

    def interacting(self, h) -> "Pairs":
        """The pairs that interact, ``r_ij < max(h_i, h_j)`` (``h`` indexed as the pairs'
        ends), not the list's skin pairs: the neighbours of the time-step limiter."""
        return self.subset(self.r_ij < np.maximum(h[self.i], h[self.j]))

    def refresh(self, x, periodic):
        """Recompute the geometry of the same pairs at new positions ``x`` (in place)."""
        separations(x, self.i, self.j, periodic, out_x=self.x_ij, out_r=self.r_ij)


def _index_dtype(n):
    return np.int32 if n < 2**31 - 1 else np.int64


def separations(x, i, j, periodic, out_x=None, out_r=None, chunk=2**18):
    """``x_ij = x_i - x_j`` with the minimum image where ``periodic`` (array of box
    lengths, 0 for open dimensions) is set, and ``r_ij = |x_ij|``.

    Computed in chunks into ``out_x`` (dim, P) and ``out_r`` (P,) (allocated when not
    given), so no full-size temporaries are made: at 1e6 particles in 3-D the pair
    geometry alone is ~1.3 GB."""
    xT = np.ascontiguousarray(np.asarray(x, dtype=float).T)
    dim, P = xT.shape[0], i.shape[0]
    x_ij = np.empty((dim, P)) if out_x is None else out_x
    r_ij = np.empty(P) if out_r is None else out_r
    for start in range(0, P, chunk):
        s = slice(start, min(start + chunk, P))
        ii, jj = i[s], j[s]
        acc = np.zeros(ii.shape[0])
        for d in range(dim):
            row = xT[d, ii] - xT[d, jj]
            L = periodic[d]
            if L > 0:
                row -= L * np.rint(row / L)
            x_ij[d, s] = row
            acc += row * row
        np.sqrt(acc, out=r_ij[s])
    return x_ij, r_ij


def find_pairs(x, radius, periodic) -> Pairs:
    """All unordered pairs with ``r_ij < max(radius_i, radius_j)``.

    Parameters
    ----------
    x : ndarray, shape (N, dim)
    radius : ndarray, shape (N,)
    periodic : sequence of float, shape (dim,); box length of periodic dims, 0 otherwise
    """
    x = np.ascontiguousarray(x, dtype=float)
    n, dim = x.shape
    radius = np.asarray(radius, dtype=float)
    periodic = np.asarray(periodic, dtype=float)
    if dim == 1:
        return _sorted_pairs_1d(x, radius, periodic)
    from scipy.spatial import cKDTree  # here, not at import: 1-D and the compiled backend never need it (0.2 s)

    boxsize = None
    xt = x
    if np.any(periodic > 0):
        boxsize = periodic.copy()
        xt = x.copy()
        for d in range(dim):
            if periodic[d] > 0:
                xt[:, d] = np.mod(xt[:, d], periodic[d])
                xt[xt[:, d] >= periodic[d], d] = 0.0
        if np.any(2 * radius.max() > periodic[periodic > 0]):
            raise ValueError("a smoothing length exceeds half the periodic box: too few particles "
                             "for this kernel, or a box that is too small")
    tree = cKDTree(xt, boxsize=boxsize)
    rmax, rmin = float(radius.max()), float(radius.min())
    itype = _index_dtype(n)
    if n == 0:
        empty = np.empty(0, itype)
        return Pairs(empty, empty, np.empty((dim, 0)), np.empty(0))
    if rmax <= 2.0 * rmin:
        ij = tree.query_pairs(rmax, output_type="ndarray")
        i, j = ij[:, 0].astype(itype), ij[:, 1].astype(itype)
        del ij
    else:
        # strongly varying h: query by levels of radius (factor 2), ordered pairs within
        # each particle's own radius, then the union as unordered pairs
        level = np.floor(np.log2(rmax / radius)).astype(int)
        keys = []
        for lev in np.unique(level):
            members = np.flatnonzero(level == lev)
            sub = cKDTree(xt[members], boxsize=boxsize)
            res = sub.sparse_distance_matrix(tree, float(radius[members].max()), output_type="ndarray")
            a = members[res["i"]]
            b = res["j"]
            keep = (a != b) & (res["v"] < radius[a])
            a, b = a[keep], b[keep]
            lo, hi = np.minimum(a, b).astype(np.int64), np.maximum(a, b).astype(np.int64)
            keys.append(lo * n + hi)
        key = np.unique(np.concatenate(keys)) if keys else np.empty(0, np.int64)
        i, j = (key // n).astype(itype), (key % n).astype(itype)
    return _within(x, i, j, radius, periodic)


def _within(x, i, j, radius, periodic) -> Pairs:
    """The candidate pairs ``i < j`` sorted by ``i``, their geometry, and only those with
    ``r_ij < max(radius_i, radius_j)`` kept."""
    order = np.argsort(i, kind="stable")  # by i (radix sort): gathers and bincounts walk memory in order
    i = i[order]
    j = j[order]
    del order
    x_ij, r_ij = separations(x, i, j, periodic)
    keep = r_ij < np.maximum(radius[i], radius[j])
    if not np.all(keep):  # compact in place (views of the same buffers, no full copies)
        k = int(np.count_nonzero(keep))
        for arr in (i, j, r_ij):
            arr[:k] = arr[keep]
        for d in range(x_ij.shape[0]):
            x_ij[d, :k] = x_ij[d, keep]
        i, j, r_ij, x_ij = i[:k], j[:k], r_ij[:k], x_ij[:, :k]
    return Pairs(i, j, x_ij, r_ij)


def _sorted_pairs_1d(x, radius, periodic) -> Pairs:
    """:func:`find_pairs` in 1-D by sorting: every particle's candidates are the next ones
    up to ``x + radius`` (``searchsorted``), and those down to ``x - radius`` (the same
    search on the mirrored line), so a pair is found by whichever end has the larger radius
    (a search up to the largest radius made seven candidates a pair in a Sod tube, whose
    smoothing lengths differ eightfold). In a periodic box the search also runs across the
    boundary (with the support below half the box no pair is found both ways round)."""
    n = x.shape[0]
    itype = _index_dtype(n)
    L = float(periodic[0])
    xt = x[:, 0]
    if L > 0:
        xt = np.mod(xt, L)
        xt[xt >= L] = 0.0
        if n and 2 * radius.max() > L:
            raise ValueError("a smoothing length exceeds half the periodic box: too few particles "
                             "for this kernel, or a box that is too small")
    if n == 0:
        empty = np.empty(0, itype)
        return Pairs(empty, empty, np.empty((1, 0)), np.empty(0))
    up = _upward_1d(xt, radius, L)
    down = _upward_1d((L if L > 0 else 0.0) - xt, radius, L)
    lo = np.concatenate([np.minimum(*up), np.minimum(*down)]).astype(np.int64)
    hi = np.concatenate([np.maximum(*up), np.maximum(*down)]).astype(np.int64)
    key = np.sort(lo * n + hi)
    if key.size:  # (none: no particle within another's radius)
        key = key[np.concatenate([[True], key[1:] != key[:-1]])]  # a pair within both radii is found both ways
    return _within(x, (key // n).astype(itype), (key % n).astype(itype), radius, periodic)


def _upward_1d(xt, radius, L):
    """The candidate pairs ``(a, b)`` with ``b`` at most ``radius_a`` above ``a`` (and across
    the boundary one box up when ``L > 0``), a particle never paired with itself."""
    n = xt.shape[0]
    order = np.argsort(xt, kind="stable")
    xs, rs = xt[order], radius[order]
    if L > 0:  # the images one box up of the particles within the largest radius of the lower boundary
        wrap = int(np.searchsorted(xs, float(radius.max()), "left"))
        xs = np.concatenate([xs, xs[:wrap] + L])
        order = np.concatenate([order, order[:wrap]])
    a = np.arange(n)
    top = np.searchsorted(xs, xs[:n] + rs * (1.0 + 1e-12), "left")  # a hair wider: round-off cannot lose a pair
    count = np.maximum(top - a - 1, 0)
    first = np.repeat(a, count)
    second = first + 1 + (np.arange(first.size) - np.repeat(np.cumsum(count) - count, count))
    oa, ob = order[first], order[second]
    keep = oa != ob  # a particle and its own image (a box no wider than the radius: refused above)
    return oa[keep], ob[keep]
