"""The parts every verdict is made of: the observed order of accuracy and the band it is
judged against, a named check, and a row's verdict from its checks.

The central verdict of code verification is the observed order of accuracy against an
exact solution (Roache 1998; Oberkampf & Roy 2010): the least-squares order of an error
against resolution must lie in the band the physics and the literature expect. An order
is accepted within ``min(2 se, 0.2)`` of its band (``se`` its standard error from the
residuals; none with two resolutions), so a noisy three-point fit is judged at two
standard errors but never more loosely than 0.2. Which band a problem expects, and why,
is declared by that problem's module in :mod:`verification.problems`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["ORDER_SLACK", "fit_order", "local_orders", "Band", "Check", "RowVerdict", "combine"]

ORDER_SLACK = 0.2        # the most an order may lie outside its band (2 se when smaller)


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
        slack = 0.0 if se is None else min(2.0 * se, ORDER_SLACK)
        return self.lo - slack <= order <= self.hi + slack


@dataclass
class Check:
    name: str
    status: str           # "pass", "fail" or "not asymptotic"
    message: str
    value: float | None = None


def combine(checks) -> str:
    """A row's verdict from its checks: any failure fails it, else any "not asymptotic"."""
    statuses = {c.status for c in checks}
    return "fail" if "fail" in statuses else ("not asymptotic" if "not asymptotic" in statuses else "pass")


@dataclass
class RowVerdict:
    problem: str
    label: str
    verdict: str          # "pass", "fail" or "not asymptotic"
    checks: list = field(default_factory=list)
    orders: dict = field(default_factory=dict)

    def failures(self):
        return [c for c in self.checks if c.status == "fail"]

    def as_dict(self):
        return {"problem": self.problem, "label": self.label, "verdict": self.verdict, "orders": self.orders,
                "checks": [c.__dict__ for c in self.checks]}
