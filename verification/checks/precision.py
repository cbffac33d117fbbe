"""The arithmetic precision a code computes in, and the round-off bounds that follow from
it.

A conservation law that a scheme obeys exactly (momentum of pairwise forces with one
global step, the angular momentum of an open domain, Galilean invariance) holds only to
the round-off of the arithmetic the code does. That round-off is a property of the
code, not of the file it writes: SWIFT computes densities, internal energies and
accelerations in single precision (``float`` in its ``hydro_part.h``) and stores them so,
while a double-precision code may still store single-precision snapshots. A code file
declares its precision (``precision = "single"`` or ``"double"``); where it does not, it
is inferred from the snapshot's floating-point dtypes, and the report says so. The
reference computes in double.

**The bound** (:func:`round_off_bound`). Each step adds to a conserved total the
rounding errors of its updates: for a pairwise scheme every pair's force is computed
once and applied with opposite signs, so the two halves of a pair cancel exactly and what
remains is the rounding of the sums, a relative error of at most a few units of ``eps``
of the total's scale (the suite's momentum scale ``sum m(|v| + c)``). Errors of
independent steps add as a random walk, so after ``N`` steps the drift is about
``eps sqrt(N)`` times a constant of order one. The bound is ``K eps sqrt(N)``:

* ``K`` (:data:`K_CONSERVED`, 2) covers the few operations per update and a couple of
  standard deviations of the walk. Measured: the reference's largest momentum drift in
  the quick tier is 1.4e-16 of the scale after 2506 steps (Noh 1-D), 0.013 of
  ``eps sqrt(N)``; SWIFT SPHENIX's (single) 4.0e-7 after ~310 steps of Noh 2-D is 0.19 of
  it. A factor 2 keeps both ten times or more inside the bound (the spread of SWIFT's
  round-off drifts between its runs here, 1e-9 to 4e-7, is well inside it), and an
  asymmetric force (a pair's two halves different) drifts at the size of the force
  error, 1e-3 and more, ten orders of magnitude above it in double precision.
* ``N`` is the code's step count where it reports one (the reference does), else an
  estimate from the snapshots (:func:`steps_estimate`): the end time over the smallest
  step a CFL condition allows at ``CFL_LOW`` (0.1 in the reference's convention
  ``dt = cfl h / (2c + |v|)``, ``h`` the support radius; SWIFT's examples run at 0.1 of
  its own convention, which is about 0.1 of ours too), which overestimates the steps of
  any code running at a larger CFL factor and so errs on the lenient side by at most
  ``sqrt(2.5)`` for the reference's 0.25.

Galilean invariance (a moving set-up against its twin at rest) is judged against
``K_GALILEAN eps sqrt(N)``, derived in the problem that judges it.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["EPS", "FLOOR_MARGIN", "above_floor", "K_CONSERVED", "CFL_LOW", "precision_name", "run_precision", "round_off_bound",
           "steps_estimate", "describe"]

# an error within this many times its measured noise floor is not resolved: the noise
# (three standard errors) could move it by a third, and a local order by up to 0.4
FLOOR_MARGIN = 3.0
def above_floor(err, floor) -> bool:
    """Whether an error is resolved above its measured noise floor (no floor: resolved)."""
    return floor is None or err > FLOOR_MARGIN * floor


EPS = {"single": float(np.finfo(np.float32).eps), "double": float(np.finfo(np.float64).eps)}
K_CONSERVED = 2.0
CFL_LOW = 0.1


def precision_name(eps: float) -> str:
    """``single`` or ``double`` for a unit's machine epsilon (anything coarser than 1e-10 is single)."""
    return "single" if eps > 1e-10 else "double"


def run_precision(run: dict) -> tuple[str, str]:
    """``(precision, source)`` of a suite run: the code file's declaration, else the
    snapshots' dtypes (``file_precision``), else the reference's double."""
    p = run.get("precision")
    if isinstance(p, dict) and p.get("value") in EPS:
        return p["value"], p.get("source", "declared")
    if run.get("file_precision"):
        return precision_name(float(run["file_precision"])), "inferred from the snapshots' dtypes"
    return "double", "the reference computes in double"


def round_off_bound(precision: str, steps: float, k: float = K_CONSERVED) -> float:
    """``k eps sqrt(steps)``: the most round-off moves a quantity a scheme conserves
    exactly, relative to its scale, over ``steps`` steps (see the module docstring)."""
    return float(k * EPS[precision] * math.sqrt(max(float(steps or 1), 1.0)))


def steps_estimate(states, t_end: float, cfl: float = CFL_LOW) -> float:
    """Steps of the smallest time bin a CFL condition at ``cfl`` allows from ``states``
    (objects with ``h`` support radii, ``c`` and ``v``): ``t_end`` over the least
    ``cfl h / (2c + |v|)`` seen in any of them."""
    dt = math.inf
    for s in states:
        h = np.asarray(s.h, float)
        if h.size == 0 or not np.all(h > 0):
            continue
        vsig = 2.0 * np.asarray(s.c, float) + np.sqrt(np.einsum("nd,nd->n", s.v, s.v))
        dt = min(dt, float(np.min(cfl * h / np.maximum(vsig, 1e-300))))
    if not math.isfinite(dt) or dt <= 0:
        return 1.0
    return max(1.0, float(t_end) / dt)


def describe(run: dict) -> str:
    """``single precision (code file)``: for a check's message."""
    p, src = run_precision(run)
    return f"{p} precision ({src})"
