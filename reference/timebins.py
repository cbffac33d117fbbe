"""Individual time steps: power-of-two bins on an integer timeline, as in GADGET and SWIFT,
with the time-step limiter of Saitoh & Makino (2009, ApJ 697, L99).

Each interval between outputs is a timeline of ``TICKS = 2^40`` ticks. A particle's step
is ``2^b`` ticks, ``b`` the largest with ``2^b`` ticks within its own CFL step
(:meth:`Simulation.particle_timesteps`) and its start a multiple of ``2^b``, so every
step ends on the interval's end and particles of one bin are active together. A step is
the kick-drift-kick of the global integrator, per particle:

    start (tick t0, length L):   v_half = v + L/2 a,   Q_half = Q + L/2 dQ/dt     (Q: A or u)
    every sub-step (all):         x += dt v_half       (the drift to the next active time)
    end (t0 + L, active ones):   density, forces at t0 + L; v = v_half + L/2 a_new, ...

Only the active particles' densities, ``h``, gradients and forces are summed (over the
pairs touching them); their inactive neighbours enter with the state predicted at the
current time from their last kick: ``v = v_half + a (t - t_mid)``, ``Q`` alike, and
``rho``, ``h`` from the continuity equation (``d ln rho/dt = rho (du/dt)_ad / P``,
``h ∝ rho^(-1/nu)``).

The limiter (Saitoh & Makino 2009): no particle's step more than ``2^LIMIT_BINS = 4``
times a neighbour's (a particle it interacts with, ``r_ij < max(h_i, h_j)``). They found a factor 4 indistinguishable
from shared steps in a Sedov blast into cold gas, and larger factors wrong: a sleeping
particle ahead of the shock keeps its long step, is hit between its kicks and its late,
huge kick breaks energy conservation. At a step's start the bin obeys the limit against
the neighbours' current steps; a sleeping neighbour with a step more than 4 times the new
one is woken: its step is cut to end when the particle that woke it is next active (its
first half-kick and drift corrected to the shorter step).

What is conserved changes: an active particle's pair forces act on it now and on its
inactive neighbours only at their own next kicks, computed then from other positions, so
momentum and energy are conserved to the integrator's error, not to round-off. The global
mode (``Config.timesteps = "global"``) keeps exact momentum conservation and
time-reversibility for the checks that need them.
"""
from __future__ import annotations

import numpy as np

__all__ = ["Timeline", "TICKS", "LIMIT_BINS", "TimestepCollapse", "TIMELINE_FAULTS"]

MAX_BIN = 40
TICKS = 2**MAX_BIN
LIMIT_BINS = 2  # a step at most 2^2 = 4 times a neighbour's (Saitoh & Makino 2009)
# negative controls only (``Config.fault``): the limiter never wakes a sleeping neighbour
# (it only caps the bins of particles starting a step); the inactive neighbours' density
# predicted with the wrong sign of the continuity equation
TIMELINE_FAULTS = ("limiter_asleep", "prediction_sign")


class TimestepCollapse(ArithmeticError):
    """A particle's step fell below one tick of the timeline."""


def aligned_bin(T):
    """The largest ``b <= MAX_BIN`` with ``T`` a multiple of ``2^b`` (ticks, int64 array)."""
    T = np.asarray(T, np.int64)
    low = T & -T  # lowest set bit (0 for T = 0)
    return np.where(T == 0, MAX_BIN, np.log2(np.maximum(low, 1)).astype(np.int64))


class Timeline:
    """One output interval ``[t_a, t_b]`` of a :class:`~reference.simulation.Simulation`
    run with individual steps; :meth:`advance` moves to the next time some particle is
    active. The simulation's state is, after each call, every particle at the current time
    (the inactive ones predicted), and all particles are synchronised at ``t_b``."""

    def __init__(self, sim, t_a: float, t_b: float):
        self.sim = sim
        self.t_a, self.t_b = float(t_a), float(t_b)
        self.unit = (self.t_b - self.t_a) / TICKS
        s = sim.state
        n = s.n
        self.T = 0
        self.t0 = np.zeros(n, np.int64)   # tick of each particle's last kick
        self.t1 = np.zeros(n, np.int64)   # tick its step ends
        self.v_half = s.v.copy()
        self.Q_half = self._Q(s).copy()
        self.h0, self.rho0 = s.h.copy(), s.rho.copy()
        self.lnrho_rate = np.zeros(n)
        self.f0, self.lnf_rate = s.f.copy(), np.zeros(n)
        self._bins = np.zeros(n, np.int64)  # floor(log2(t1 - t0)), kept by _start and _wake
        if not isinstance(sim._dt_prev, np.ndarray):  # the switches' history per particle
            sim._dt_prev = np.full(n, sim._dt_prev if sim._dt_prev is not None else 0.0)
        self._start(np.ones(n, bool), spread=True)

    # -- bookkeeping ------------------------------------------------------------------
    def time(self, T) -> float:
        return self.t_b if T == TICKS else self.t_a + T * self.unit

    def _Q(self, s):
        return s.u if self.sim.config.formulation == "energy" else s.A

    def _dQ(self, d):
        return d.du_dt if self.sim.config.formulation == "energy" else d.dA_dt

    def _t_mid(self):
        return self.t_a + 0.5 * (self.t0 + self.t1) * self.unit

    def bins(self) -> np.ndarray:
        """Each particle's current step as ``floor(log2(ticks))`` (a copy of the bins kept
        as the steps start and are cut)."""
        return self._bins.copy()

    def _neighbour_min(self, pairs, values, src=None, empty=MAX_BIN + LIMIT_BINS, wakers=None):
        """``min`` of ``values`` over each particle's neighbours in ``pairs`` (those in
        ``src`` only, when given; ``empty`` where there are none). Neighbours are the pairs
        that interact, ``r_ij < max(h_i, h_j)``, not every pair of the list: its skin depends
        on when and how the list was built, which must not change the steps. With ``wakers``
        (bool (N,)) also, from the same pass, the minimum over the neighbours in ``wakers``
        (``MAX_BIN`` where none): the pair ``(all, wakers)`` (``src`` is then not used)."""
        parent = self.sim._cache.ext.parent
        h = self.sim.state.h
        n = values.shape[0]
        if wakers is not None:  # the limiter's minimum and the waking one in one pass
            out = np.full(n, MAX_BIN, np.int64)
            out_all = np.full(n, empty, np.int64)
            if self.sim.backend == "numba":
                from . import fast

                fast.pair_min(pairs, parent, values, wakers, out, h, out_all=out_all)
                return out_all, out
            return (self._neighbour_min(pairs, values, None, empty),
                    self._neighbour_min(pairs, values, wakers, MAX_BIN))
        out = np.full(n, empty, np.int64)
        src = np.ones(n, bool) if src is None else src
        if self.sim.backend == "numba":
            from . import fast

            return fast.pair_min(pairs, parent, values, src, out, h)
        pairs = pairs.compact().interacting(h[parent])
        pi, pj = parent[pairs.i], parent[pairs.j]
        np.minimum.at(out, pi[src[pj]], values[pj][src[pj]])
        np.minimum.at(out, pj[src[pi]], values[pi][src[pi]])
        return out

    # -- a step's start and end ----------------------------------------------------------
    def _start(self, act, spread=False, rows=None):
        """Bins, first half-kicks and predictors of the particles ``act`` starting a step at ``T``
        (a mask; its indices, ``rows`` when the caller has them, do the gathering: a mask is
        read whole every time)."""
        sim, s, d = self.sim, self.sim.state, self.sim.derivs
        T = self.T
        rows = np.flatnonzero(act) if rows is None else rows
        ticks = sim.particle_timesteps(rows) / self.unit
        if not np.all(ticks >= 1.0):  # also NaN
            raise TimestepCollapse(f"time step collapsed to {np.nanmin(ticks) * self.unit:.3g}")
        b = np.minimum(np.floor(np.log2(ticks)).astype(np.int64), aligned_bin(T))
        new = self.bins() if rows.size < s.n else np.zeros(s.n, np.int64)
        new[rows] = b
        pairs = sim.neighbour_cache().pairs if spread else sim._pairs
        limited = sim.config.timestep_limiter
        wake = not spread and limited and sim.config.fault != "limiter_asleep"
        waker = None  # the least bin among each particle's starting neighbours, for _wake
        # until no bin changes: particles starting together cap each other in chains (one
        # pass capped a particle against a neighbour's bin before that one's own cap, leaving
        # neighbours 8 times apart, which the suite's limiter check found)
        for it in range(MAX_BIN if limited else 0):
            if it == 0 and wake:  # the first pass finds the wakers too: most often the only pass
                lim, waker = self._neighbour_min(pairs, new, wakers=act)
            else:
                lim = self._neighbour_min(pairs, new)
            lim += LIMIT_BINS
            capped = act & (new > lim)
            if not np.any(capped):
                break
            new[capped] = lim[capped]
            waker = None  # found with bins since capped
        b = new[rows]
        L = np.left_shift(np.int64(1), b)
        elapsed = (T - self.t0[rows]) * self.unit  # the step just ended (0 at the interval's start)
        self.t0[rows], self.t1[rows], self._bins[rows] = T, T + L, b
        half = 0.5 * L * self.unit
        self.v_half[rows] = s.v[rows] + half[:, None] * d.a[rows]
        self.Q_half[rows] = self._Q(s)[rows] + half * self._dQ(d)[rows]
        self.h0[rows], self.rho0[rows] = s.h[rows], s.rho[rows]
        if not spread:  # d ln f / dt over the step just ended (none known at the interval's start)
            self.lnf_rate[rows] = np.log(s.f[rows] / self.f0[rows]) / elapsed
        self.f0[rows] = s.f[rows]
        with np.errstate(divide="ignore", invalid="ignore"):
            adiabatic = d.du_dt[rows] - d.du_dt_visc[rows]
            self.lnrho_rate[rows] = np.where(s.P[rows] > 0, s.rho[rows] * adiabatic / s.P[rows], 0.0)
        if wake:
            self._wake(act, new, waker)

    def _wake(self, act, new, waker=None):
        """Sleeping neighbours of the particles that just started, with steps more than
        ``2^LIMIT_BINS`` times theirs, end their step when the one that woke them is next
        active (Saitoh & Makino 2009). ``waker``: the least of ``new`` over each particle's
        neighbours in ``act``, when the limiter found it already."""
        if waker is None:
            waker = self._neighbour_min(self.sim._pairs, new, src=act, empty=MAX_BIN)
        end = self.T + np.left_shift(np.int64(1), waker)
        woken = ~act & (self._bins > waker + LIMIT_BINS) & (end < self.t1)
        if not np.any(woken):
            return
        woken = np.flatnonzero(woken)
        d = self.sim.derivs
        cut = 0.5 * (end[woken] - self.t1[woken]) * self.unit  # < 0: the half-kick it should have had
        since = (self.T - self.t0[woken]) * self.unit
        dv = cut[:, None] * d.a[woken]
        self.v_half[woken] += dv
        self.sim.state.x[woken] += since[:, None] * dv  # the drift so far, with the corrected v_half
        self.Q_half[woken] += cut * self._dQ(d)[woken]
        self.t1[woken] = end[woken]
        self._bins[woken] = np.log2(self.t1[woken] - self.t0[woken]).astype(np.int64)  # a cut step: floor
        self.woken = getattr(self, "woken", 0) + woken.size

    # -- one sub-step ------------------------------------------------------------------
    def advance(self) -> float:
        """Drift everybody to the next time a particle is active, and end (and restart) the
        steps of the active ones. Returns the time advanced."""
        sim = self.sim
        s, cfg = sim.state, sim.config
        T_next = int(self.t1.min())
        t_now, t_next = self.time(self.T), self.time(T_next)
        dt = t_next - t_now
        s.x = s.x + dt * self.v_half
        if sim.domain.any_periodic:
            sim.domain.wrap(s.x)
        if sim.domain.any_wall:
            sim.domain.reflect(s.x, self.v_half, sim.derivs.a)
        self.T = T_next
        act = self.t1 == T_next
        rows = np.flatnonzero(act)  # their indices, for gathering (a mask is read whole every time)
        # everybody predicted to t_next; the active ones' prediction is the global scheme's
        s.v, Q, s.rho, s.h, s.f = self.predicted(t_next, act)
        self._set_Q(s, Q)
        # the active particles: density (which reads no thermodynamics), forces, the step's
        # last half-kick; the EOS of everybody once their density is known
        sim._density(s, act, rows)
        rho_powers = sim._eos(s)
        new = sim._derivatives(s, act, rows, rho_powers=rho_powers)
        L = (self.t1[rows] - self.t0[rows]) * self.unit
        s.v[rows] = self.v_half[rows] + 0.5 * L[:, None] * new.a[rows]
        Q = self._Q(s).copy()
        Q[rows] = self.Q_half[rows] + 0.5 * L * self._dQ(new)[rows]
        self._set_Q(s, Q)
        sim._eos(s, rows, rho_powers=tuple(p[rows] for p in rho_powers))  # only their A (or u) changed
        visc = sim.viscosity
        if visc is not None and visc.time_dependent:
            def now(a):
                return None if a is None else a[rows]

            s.alpha[rows] = visc.evolve_alpha(s.alpha[rows], L, now(sim.div_v), now(sim.curl_v), s.c[rows],
                                              s.h[rows], new.v_sig[rows], now(sim._div_prev), sim._dt_prev[rows],
                                              shear2=now(sim.shear2_v), R=now(sim.R_cd))
            sim._div_prev = sim.div_v.copy() if sim._div_prev is None else sim._merge(sim._div_prev, sim.div_v, rows)
            sim._dt_prev[rows] = L
        sim.derivs = new
        s.t = t_next
        sim.particle_updates += rows.size
        if T_next < TICKS:
            self._start(act, rows=rows)
        return dt

    def predicted(self, t, act):
        """Every particle's ``v``, ``Q`` (``A`` or ``u``), ``rho``, ``h`` and ``f`` at ``t``,
        predicted from its last kick (the ``act`` ones keep ``rho`` and ``f``: theirs are
        summed next): ``(v, Q, rho, h, f)``, new arrays. The compiled backend computes the
        same in one pass (:func:`reference.fast.predict`)."""
        sim, s, d, cfg = self.sim, self.sim.state, self.sim.derivs, self.sim.config
        sign = -1.0 if cfg.fault == "prediction_sign" else 1.0
        if sim.backend == "numba":
            from . import fast

            return fast.predict(self, t, act, d.a, self._dQ(d), s.rho, s.h, s.f, sign, not cfg.fixed_h)
        since_mid = t - self._t_mid()
        v = self.v_half + since_mid[:, None] * d.a
        Q = self.Q_half + since_mid * self._dQ(d)
        since = t - (self.t_a + self.t0 * self.unit)
        growth = sign * np.clip(since * self.lnrho_rate, -0.5, 0.5)
        rho = np.where(act, s.rho, self.rho0 * np.exp(growth))
        h = s.h if cfg.fixed_h else self.h0 * np.exp(-growth / s.dim)
        # the grad-h factor f too: held at its last value it puts a first-order error into
        # the active neighbours' forces (energy error order 1.4 in dt; 2.1 with f predicted)
        f = np.where(act, s.f, self.f0 * np.exp(np.clip(since * self.lnf_rate, -0.5, 0.5)))
        return v, Q, rho, h, f

    def _set_Q(self, s, Q):
        if self.sim.config.formulation == "energy":
            s.u = Q
        else:
            s.A = Q

    @property
    def done(self) -> bool:
        return self.T == TICKS
