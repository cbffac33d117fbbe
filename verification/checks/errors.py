"""Error measures against an exact solution, which ``check`` computes for every run it
judges (:mod:`verification.studies.check`: the suite's, ``run``'s, another code's file).

* Particle-wise, volume-weighted L1 (the headline figure):
  ``L1(q) = sum_i V_i |q_i - q_exact(x_i)| / sum_i V_i`` with ``V_i = m_i / rho_i``,
  over the particles in the comparison region. L2 and L-infinity likewise
  (``sqrt(sum V e^2 / sum V)``, ``max |e|``), and the plain particle-count mean L1
  beside it (``*_count`` keys).
* Binned-profile L1: the particles' values averaged in ``bins`` equal bins of the
  profile coordinate (volume-weighted), compared with the exact solution at the bin
  centres, averaged over the bins that hold particles.
"""
from __future__ import annotations

import numpy as np

__all__ = ["particle_errors", "binned_l1", "shock_position"]


def particle_errors(q, q_exact, V, region=None) -> dict:
    """``l1``, ``l2``, ``linf`` (volume-weighted) and ``l1_count`` of ``q - q_exact``."""
    q, q_exact, V = (np.asarray(a, dtype=float) for a in (q, q_exact, V))
    if region is not None:
        q, q_exact, V = q[region], q_exact[region], V[region]
    if q.size == 0:
        raise ValueError("no particles in the comparison region")
    e = np.abs(q - q_exact)
    W = V.sum()
    return {"l1": float(np.sum(V * e) / W), "l2": float(np.sqrt(np.sum(V * e * e) / W)),
            "linf": float(e.max()), "l1_count": float(e.mean())}


def _binned_mean(s, q, V, region, bins, lo=None):
    """Bin centres and the volume-weighted mean of ``q`` in ``bins`` equal bins of ``s``
    over the region (from ``lo``, default the smallest ``s``, to the largest); NaN in
    empty bins."""
    s, q, V = s[region], q[region], V[region]
    if s.size == 0:
        raise ValueError("no particles in the comparison region")
    edges = np.linspace(s.min() if lo is None else lo, s.max(), bins + 1)
    idx = np.clip(np.searchsorted(edges, s, side="right") - 1, 0, bins - 1)
    wsum = np.bincount(idx, V, bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.bincount(idx, V * q, bins) / wsum
    return 0.5 * (edges[:-1] + edges[1:]), np.where(wsum > 0, mean, np.nan)


def binned_l1(s, q, V, exact_fn, region, bins=64) -> float:
    """L1 of the volume-weighted binned profile of ``q(s)`` against ``exact_fn(s)``,
    averaged over the bins that hold particles."""
    centres, mean = _binned_mean(s, q, V, region, bins)
    full = np.isfinite(mean)
    return float(np.mean(np.abs(mean[full] - exact_fn(centres[full]))))


def shock_position(r, rho, V, region, bins=64) -> float:
    """Radius of a blast's shock as the particles show it: the centre of the bin (over
    ``[0, max r]``) where the volume-weighted binned density profile peaks."""
    centres, mean = _binned_mean(r, rho, V, region, bins, lo=0.0)
    return float(centres[int(np.nanargmax(mean))])

