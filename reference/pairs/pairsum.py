"""Chunked reductions over a pair list: every SPH sum is ``bincount`` over ``i`` and ``j``.

Pairs are processed in chunks of :data:`CHUNK` (2^16, the fastest on this machine:
temporaries stay in cache) whatever the number of pairs. Pair lists are sorted by
``i`` and particles are numbered in space-filling order by the scenes, so a chunk's
indices span a short range: each ``bincount`` covers only that range (``lo`` to
``hi``), never the whole particle array.
"""
from __future__ import annotations

import numpy as np

CHUNK = 2**16


def chunks(n_pairs: int, size: int = CHUNK):
    """Slices covering ``range(n_pairs)`` in pieces of ``size``."""
    for start in range(0, n_pairs, size):
        yield slice(start, min(start + size, n_pairs))


class Index:
    """One chunk's particle indices, shifted to start at their minimum ``lo``."""

    __slots__ = ("local", "lo", "size")

    def __init__(self, index):
        if index.size == 0:
            self.local, self.lo, self.size = index, 0, 0
            return
        self.lo = int(index.min())
        self.size = int(index.max()) - self.lo + 1
        self.local = index - self.lo


def scatter_add(out, index, weights):
    """``out[index] += weights`` (repeated indices accumulate); ``index`` is an array
    or an :class:`Index` (then only its range of ``out`` is touched)."""
    if not isinstance(index, Index):
        out += np.bincount(index, weights, out.shape[0])
        return
    if index.size:
        out[index.lo:index.lo + index.size] += np.bincount(index.local, weights, index.size)


def scatter_add_vec(out, index, vectors, scale=None):
    """``out[index] += scale * vectors`` per component, for ``out`` (N, k), ``vectors``
    (k, P) (one contiguous row per component) and ``scale`` (P,) or None."""
    for d in range(out.shape[1]):
        row = vectors[d] if scale is None else vectors[d] * scale
        scatter_add(out[:, d], index, row)
