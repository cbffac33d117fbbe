"""The simulation box and its boundaries: periodic, open, or reflecting walls.

Reflecting walls are made of mirrored ghost particles (Monaghan 1994; Libersky et al.
1993): every particle within its support radius of a wall is reflected through it,
with the normal velocity component reversed and the same mass, entropy and smoothing
length. Ghosts are sources only; their own sums are never used. Corners of two or
three walls are covered by reflecting the ghosts of one wall through the next.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["Domain", "Extended"]

_KINDS = ("periodic", "open", "wall")


@dataclass(frozen=True)
class Domain:
    """A box ``[lower, upper]`` with a boundary kind per dimension.

    lower, upper : tuple of float, length dim
    boundary : tuple of str, length dim, each ``periodic``, ``open`` or ``wall``
    """

    lower: tuple
    upper: tuple
    boundary: tuple

    def __post_init__(self):
        if not (len(self.lower) == len(self.upper) == len(self.boundary)) or not 1 <= len(self.lower) <= 3:
            raise ValueError("domain: lower, upper and boundary need one entry per dimension (1 to 3)")
        for k in self.boundary:
            if k not in _KINDS:
                raise ValueError(f"domain: boundary must be one of {_KINDS}, got {k!r}")
        for lo, hi in zip(self.lower, self.upper):
            if not hi > lo:
                raise ValueError(f"domain: upper must exceed lower, got [{lo}, {hi}]")

    @property
    def dim(self) -> int:
        return len(self.lower)

    @cached_property
    def length(self) -> np.ndarray:
        """Box length per dimension (read-only: computed once, read at every step)."""
        return _frozen(np.asarray(self.upper, float) - np.asarray(self.lower, float))

    @cached_property
    def periodic_lengths(self) -> np.ndarray:
        """Box length in periodic dimensions, 0 elsewhere (for the tree and minimum image)."""
        return _frozen(np.where(np.array(self.boundary) == "periodic", self.length, 0.0))

    @property
    def any_periodic(self) -> bool:
        return "periodic" in self.boundary

    @property
    def any_wall(self) -> bool:
        return "wall" in self.boundary

    @property
    def volume(self) -> float:
        return float(np.prod(self.length))

    def wrap(self, x):
        """Wrap positions into ``[lower, upper)`` along periodic dimensions, in place (only
        those outside are touched: a position inside stays exactly as it is)."""
        lo = np.asarray(self.lower, float)
        L = self.length
        for d, kind in enumerate(self.boundary):
            if kind == "periodic":
                col = x[:, d]
                out = np.flatnonzero((col < lo[d]) | (col >= lo[d] + L[d]))
                if out.size:
                    x[out, d] = lo[d] + np.mod(col[out] - lo[d], L[d])
        return x

    def reflect(self, x, v, *more):
        """Particles that crossed a wall are put back by reflection (in place); the wall's
        component of ``v`` (and of each vector field in ``more``) changes sign."""
        for d, kind in enumerate(self.boundary):
            if kind != "wall":
                continue
            lo, hi = self.lower[d], self.upper[d]
            below, above = x[:, d] < lo, x[:, d] > hi
            x[below, d] = 2 * lo - x[below, d]
            x[above, d] = 2 * hi - x[above, d]
            for w in (v, *more):
                w[below | above, d] *= -1.0
        return x, v

    def extend(self, x, v, reach) -> "Extended":
        """Real particles followed by mirrored ghosts within ``reach`` (shape (N,)) of a wall."""
        n = x.shape[0]
        parent = np.arange(n)
        flip = np.ones((n, self.dim))
        xs, vs = x, v
        for d, kind in enumerate(self.boundary):
            if kind != "wall":
                continue
            new_x, new_p, new_f = [], [], []
            for wall in (self.lower[d], self.upper[d]):
                near = np.abs(xs[:, d] - wall) < reach[parent]
                gx = xs[near].copy()
                gx[:, d] = 2 * wall - gx[:, d]
                gf = flip[near].copy()
                gf[:, d] *= -1.0
                new_x.append(gx)
                new_p.append(parent[near])
                new_f.append(gf)
            xs = np.concatenate([xs] + new_x)
            parent = np.concatenate([parent] + new_p)
            flip = np.concatenate([flip] + new_f)
        vs = v[parent] * flip
        return Extended(n_real=n, x=xs, v=vs, parent=parent, flip=flip)


def _frozen(a):
    a.setflags(write=False)
    return a


@dataclass
class Extended:
    """Real particles (the first ``n_real``) and ghosts; ``parent`` maps each to its real one."""

    n_real: int
    x: np.ndarray
    v: np.ndarray
    parent: np.ndarray
    flip: np.ndarray

    @property
    def n_ghost(self) -> int:
        return self.x.shape[0] - self.n_real

    def of_parents(self, values):
        """Per-real-particle ``values`` (last axis) for every extended particle, a ghost taking
        its parent's: ``values[..., parent]``, or ``values`` itself when there are no ghosts."""
        return values[..., self.parent] if self.n_ghost else values
