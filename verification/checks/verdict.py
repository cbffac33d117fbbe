"""The parts every verdict is made of: the observed order of accuracy and the band it is
judged against, a named check, and a row's verdict from its checks.

The central verdict of code verification is the observed order of accuracy against an
exact solution (Roache 1998; Oberkampf & Roy 2010): the least-squares order of an error
against resolution must lie in the band the physics and the literature expect. An order
is accepted within ``min(2 se, 0.2)`` of its band (``se`` its standard error from the
residuals; none with two resolutions), so a noisy three-point fit is judged at two
standard errors but never more loosely than 0.2. Which band a problem expects, and why,
is declared by that problem's module in :mod:`verification.problems`.

An order below its band fails: the code converges more slowly than the physics allows.
An order above it is its own verdict, ``above band``: a ladder still short of its
asymptotic range, or errors of opposite sign cancelling, converges faster than the
method's order for a while (Roache 1998, section 5.9), which is no defect of the code; a
finer rung settles it, and only ``--strict`` fails it. A check that cannot decide
(the signal sits at the code's arithmetic precision) is ``inconclusive``, with the
numbers.

The statuses of a check, from the worst: ``fail``, ``inconclusive``, ``not asymptotic``,
``above band``, ``pass``; a row takes its worst check's. ``strict`` statuses
(:data:`STRICT_FAILS`) fail a suite run with ``--strict``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["ORDER_SLACK", "STATUSES", "STRICT_FAILS", "fit_order", "local_orders", "Band", "Check", "RowVerdict",
           "combine", "row_fails"]

ORDER_SLACK = 0.2        # the most an order may lie outside its band (2 se when smaller)
STATUSES = ("fail", "inconclusive", "not asymptotic", "above band", "pass")  # worst first
STRICT_FAILS = ("inconclusive", "above band")  # what fails a run with --strict besides "fail"


def fit_order(n, err):
    """Least-squares slope of ``log err`` against ``log n`` (order = -slope) and its
    standard error (from the residuals; None with two points)."""
    n, err = np.asarray(n, float), np.asarray(err, float)
    ok = (n > 0) & (err > 0) & np.isfinite(err)
    n, err = n[ok], err[ok]
    if n.size < 2 or np.unique(n).size < 2:
        return None, None
    X, Y = np.log(n), np.log(err)
    A = np.vstack([X, np.ones_like(X)]).T
    coef, *_ = np.linalg.lstsq(A, Y, rcond=None)
    slope = coef[0]
    if n.size > 2:
        resid = Y - A @ coef
        s2 = float(resid @ resid) / (n.size - 2)
        se = math.sqrt(s2 / float(((X - X.mean()) ** 2).sum()))
    else:
        se = None
    return float(-slope), se


def local_orders(n, err):
    """The observed order between successive resolutions, ``-log(e2/e1) / log(n2/n1)``
    (Richardson-style; a pre-asymptotic ladder shows as orders that drift)."""
    out = []
    for (n1, e1), (n2, e2) in zip(zip(n, err), list(zip(n, err))[1:]):
        ok = n1 > 0 and n2 > 0 and n1 != n2 and e1 and e2 and e1 > 0 and e2 > 0
        out.append(float(-math.log(e2 / e1) / math.log(n2 / n1)) if ok else None)
    return out


@dataclass(frozen=True)
class Band:
    """Expected range ``[lo, hi]`` of the orders of ``quantities`` (L1 keys ``rho``,
    ``u``, ``p``, or a problem's own judged quantity such as ``energy`` for time-step
    ladders), with the source."""

    lo: float
    hi: float
    quantities: tuple = ("rho", "u", "p")
    source: str = ""

    def accepts(self, order, se) -> bool:
        return self.status(order, se) == "pass"

    def status(self, order, se) -> str:
        """``pass`` inside the band (within ``min(2 se, 0.2)``), ``above band`` above it,
        ``fail`` below it."""
        slack = 0.0 if se is None else min(2.0 * se, ORDER_SLACK)
        if order < self.lo - slack:
            return "fail"
        return "above band" if order > self.hi + slack else "pass"


@dataclass
class Check:
    name: str
    status: str           # one of STATUSES
    message: str
    value: float | None = None
    cause: str | None = None  # why it is not a pass, where known: a code's property (cited) or a measured reason


def combine(checks) -> str:
    """A row's verdict from its checks: the worst of their statuses (:data:`STATUSES`)."""
    statuses = {c.status for c in checks}
    return next((s for s in STATUSES if s in statuses), "pass")


def row_fails(verdict: str, strict: bool = False) -> bool:
    """Whether a row's verdict fails a run (``strict``: also inconclusive and above band)."""
    return verdict == "fail" or (strict and verdict in STRICT_FAILS)


@dataclass
class RowVerdict:
    problem: str
    label: str
    verdict: str          # one of STATUSES
    checks: list = field(default_factory=list)
    orders: dict = field(default_factory=dict)
    stated_cause: str | None = None  # a code's own property that explains the row (its code file's [causes])

    def failures(self):
        return [c for c in self.checks if c.status == "fail"]

    @property
    def cause(self) -> str | None:
        """Why the row is not a pass: the causes of its worst checks (joined), or None."""
        if self.verdict == "pass":
            return None
        worst = [c for c in self.checks if c.status == self.verdict]
        causes = list(dict.fromkeys([self.stated_cause] + [c.cause for c in worst]))
        causes = [c for c in causes if c]
        return "; ".join(causes) if causes else None

    def as_dict(self):
        return {"problem": self.problem, "label": self.label, "verdict": self.verdict, "cause": self.cause,
                "orders": self.orders, "checks": [c.__dict__ for c in self.checks]}
