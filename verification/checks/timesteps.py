"""Checks of individual time steps, on any code that exposes its time bins.

Codes with individual steps (GADGET, SWIFT, Phantom, the reference's
:mod:`reference.timebins`) put each particle on a power-of-two step of an integer
timeline. Two things can go wrong that conservation alone hardly sees:

* **The limiter** (Saitoh & Makino 2009, ApJ 697, L99): a particle starting a short step
  must not have neighbours still asleep on steps many times longer, or a shock reaching a
  sleeping particle between its kicks breaks energy conservation. Their rule: no step more
  than ``2^k = 4`` times a neighbour's. A particle whose step was cut short by the limiter
  ends it when the one that woke it is next active, so when a particle starts a step of
  length ``L`` every neighbour ends its own in less than ``2^(k+1) L`` (a neighbour's step
  is at most ``2^k L``, or, cut short, below twice its bin's ``2^k L``), and within
  ``2^k L`` when the bins of the particles starting together are capped against each other
  until none changes (the reference's measured worst: exactly 4). :func:`limiter_ratio` measures the largest such remaining step over
  ``L``; a limiter that caps new steps but never wakes the sleeping neighbours leaves
  ratios of 16 and more in a blast into cold gas.
* **The prediction of inactive neighbours** (their density, smoothing length and grad-h
  factor drifted to the time of an active particle's force): an error there is first
  order in the step, which the energy error's order in ``dt`` exposes (the suite's blast
  run on a ladder of CFL factors with individual steps; the band is the leapfrog's ``dt^2``).
"""
from __future__ import annotations

import numpy as np

__all__ = ["limiter_ratio", "LIMITER_BOUND"]

LIMITER_BOUND = 2 ** 3  # 2^(k+1) for Saitoh & Makino's k = 2 (a step at most 4 times a neighbour's)


def limiter_ratio(T, t0, t1, i, j) -> float:
    """The largest ``(t1_j - T) / (t1_i - t0_i)`` over the neighbour pairs ``(i, j)`` (both
    orders) of which ``i`` starts a step at tick ``T`` (``t0_i == T``): how long a neighbour
    still sleeps, in units of the step just started. ``t0``, ``t1``: each particle's step on
    the integer timeline (start and end ticks); ``i``, ``j``: pair indices. 0 when no pair
    has a particle starting at ``T``."""
    t0, t1 = np.asarray(t0, np.int64), np.asarray(t1, np.int64)
    i, j = np.asarray(i, np.int64), np.asarray(j, np.int64)
    started = t0 == T
    left = t1 - T
    worst = 0.0
    for a, b in ((i, j), (j, i)):
        on = started[a]
        if np.any(on):
            worst = max(worst, float(np.max(left[b[on]] / (t1[a[on]] - t0[a[on]]))))
    return worst
