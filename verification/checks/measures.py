"""Measures several problems take of a run: the zeroth-order error E0 of an arrangement
(Read, Hayfield & Agertz 2010), and the monitors that sample a quantity at fixed times
without changing a run's steps."""
from __future__ import annotations

import numpy as np

__all__ = ["e0_of_simulation", "e0_through_adapter", "e0_stats", "at_times", "Sampler", "LimiterWatch"]


def e0_stats(a, rho, h_support, P):
    """Mean and largest ``E0_i = |a_i| rho_i h_i / P_i``."""
    e0 = np.sqrt((a**2).sum(1)) * rho * h_support / P
    return float(np.mean(e0)), float(np.max(e0))


def e0_of_simulation(sim):
    """Zeroth-order error of the reference's state at uniform pressure: ``|a_i| rho_i h_i / P``
    (Read et al. 2010's E0), with the state's own kernel and neighbours."""
    from reference.forces import compute_derivatives

    s = sim.state
    P = np.full(s.n, float(np.mean(s.P)))
    d = compute_derivatives(sim.kernel, sim._cache, s.m, s.rho, s.h, s.f, P, s.c, sim.gamma, None)
    return e0_stats(d.a, s.rho, s.h, P)


def e0_through_adapter(code, s, box):
    """E0 through an adapter: the accelerations of the state at its mean pressure."""
    from verification.adapters.protocol import call_derivatives

    k = float(getattr(code, "h_to_support", 1.0) or 1.0)
    P = float(np.mean(s.P))
    A = P / s.rho**s.gamma
    d = call_derivatives(code, s.x, np.zeros_like(s.v), s.m, A, s.h / k, box, gamma=s.gamma, viscous=False)
    return e0_stats(d.a, d.rho, d.h * k, P)


def at_times(t_end, count, record):
    """``observe(t, obj)`` calling ``record(obj)`` at t = 0 and then at the first call at or
    past each of ``count`` equal intervals of ``t_end`` (a run's monitor, steps unchanged)."""
    due = [t_end * k / count for k in range(count + 1)]

    def observe(t, obj):
        if due and t >= due[0] * (1 - 1e-12):
            while due and t >= due[0] * (1 - 1e-12):
                due.pop(0)
            record(obj)
    return observe


class Sampler:
    """A quantity ``f(state)`` of a run's particle state (anything with ``t``, ``x``, ``v``,
    ``m``, ``rho``) at equally spaced times, interpolated (in ``log f``) between the steps on
    either side of each time, so a run's samples line up with the linear theory's without
    changing its steps."""

    def __init__(self, t_end, count, f):
        self.times = [t_end * k / count for k in range(count + 1)]
        self.values, self.f, self.last = [], f, None

    def __call__(self, state):
        t, val = float(state.t), self.f(state)
        while len(self.values) < len(self.times) and t >= self.times[len(self.values)] * (1 - 1e-12):
            due = self.times[len(self.values)]
            if self.last is None or t <= due or self.last[0] >= t:
                self.values.append(val)
            else:
                t0, v0 = self.last
                w = (due - t0) / (t - t0)
                self.values.append(float(np.exp((1 - w) * np.log(v0) + w * np.log(val))) if v0 > 0 and val > 0
                                   else (1 - w) * v0 + w * val)
        self.last = (t, val)


class LimiterWatch:
    """The time-step limiter watched through a reference run with individual steps: after
    every sub-step, :func:`verification.checks.timesteps.limiter_ratio` of the particles
    that just started a step, over the interacting pairs (``r < max(h_i, h_j)``) the
    sub-step summed (those touching the active particles, so the watch costs what the
    sub-step's own work does)."""

    def __init__(self):
        self.worst, self.substeps = 0.0, 0

    def observe(self, state, sim=None):
        from verification.checks.timesteps import limiter_ratio

        line = getattr(sim, "timeline", None)
        if line is None or sim._pairs is None or line.done:
            return
        self.substeps += 1
        parent = sim._cache.ext.parent
        pairs = sim._pairs.compact().interacting(sim.state.h[parent])  # the limiter's neighbours
        self.worst = max(self.worst, limiter_ratio(line.T, line.t0, line.t1, parent[pairs.i], parent[pairs.j]))

    def result(self) -> dict:
        return {"limiter_ratio": self.worst} if self.substeps else {}
