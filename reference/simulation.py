"""The solver: configuration, particle state, one evaluation of the derivatives, and
the kick-drift-kick leapfrog with a signal-velocity CFL step (physics.md sec. 3-4).

Only the stages a run needs are assembled: no viscosity pass when ``viscosity`` is
None (isentropic scenes), no velocity gradients unless a switch uses them, no h
iteration with ``fixed_h``, no periodic wrapping without a periodic box, and the
neighbour list is reused while no particle has moved more than the skin allows.
"""
from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from .physics import eos
from .density import DensityError, NeighbourCache, compute_density, signed_density_ratio, velocity_gradients
from .pairs.domain import Domain
from .forces import FAULTS, Derivatives, compute_derivatives
from .physics.kernels import get_kernel
from .timebins import TIMELINE_FAULTS, Timeline, TimestepCollapse
from .physics.viscosity import Viscosity

__all__ = ["Config", "State", "Simulation", "SimulationError", "RunResult"]

FORMULATIONS = ("entropy", "energy")
TIMESTEPS = ("global", "individual")
KERNEL_FAULTS = ("kernel_norm",)  # negative control: the kernel's normalisation 5% high
COPY_INTO_MIN = 16384  # particles from which State.copy_into refills arrays (below: new ones, from the heap)


class SimulationError(RuntimeError):
    """A run that cannot continue (NaN, collapsing time step); the message says why."""


@dataclass(frozen=True)
class Config:
    """Numerical choices of a run (the physics is the scene's)."""

    kernel: str = "cubic"
    eta: float | None = None
    formulation: str = "entropy"
    viscosity: Viscosity | None = field(default_factory=Viscosity)
    cfl: float = 0.25
    h_tolerance: float = 1e-10
    h_max_iter: int = 100
    skin: float | None = None  # None: 0.3 in 1-D, 0.2 in 2-D, 0.15 in 3-D
    fixed_h: bool = False
    grad_h: bool = True          # negative control when False (f_i = 1)
    antisymmetric: bool = True   # negative control when False
    fault: str | None = None     # negative controls only: forces.FAULTS, timebins.TIMELINE_FAULTS, KERNEL_FAULTS
    backend: str = "auto"        # pair sums: "numpy" (the reference), "numba" (compiled), "auto"
    predict_h: bool = True       # start each step's h iteration from the continuity equation's h
    timesteps: str = "global"    # "global": one step for all; "individual": power-of-two bins (reference.timebins)
    timestep_limiter: bool = True  # individual steps: Saitoh & Makino's limiter (off only to show why)
    conduction: float = 0.0      # artificial conduction alpha_u (Price 2008); 0: none
    threads: int | None = None   # the compiled loops' threads (None: every available core); NumPy runs serially

    def __post_init__(self):
        if self.formulation not in FORMULATIONS:
            raise ValueError(f"formulation must be 'entropy' or 'energy', got {self.formulation!r}")
        if not 0 < self.cfl <= 2:
            raise ValueError(f"cfl must be in (0, 2], got {self.cfl}")
        if self.skin is not None and self.skin < 0:
            raise ValueError(f"skin must not be negative, got {self.skin}")
        if self.eta is not None and not self.eta > 0:
            raise ValueError(f"eta must be positive, got {self.eta}")
        if self.backend not in ("auto", "numpy", "numba"):
            raise ValueError(f"backend must be auto, numpy or numba, got {self.backend!r}")
        if not (self.conduction >= 0 and math.isfinite(self.conduction)):
            raise ValueError(f"conduction (alpha_u) must be a finite number >= 0, got {self.conduction}")
        if self.fault not in FAULTS + TIMELINE_FAULTS + KERNEL_FAULTS:
            raise ValueError(f"unknown fault {self.fault!r}")
        if self.threads is not None and not (isinstance(self.threads, int) and self.threads >= 1):
            raise ValueError(f"threads must be a whole number of at least 1 (or None: every core), got {self.threads!r}")
        if self.timesteps not in TIMESTEPS:
            raise ValueError(f"timesteps must be 'global' or 'individual', got {self.timesteps!r}")


@dataclass
class State:
    """Particle state. x, v : (N, dim); m, h, A, u, rho, P, c, f, alpha : (N,)."""

    t: float
    x: np.ndarray
    v: np.ndarray
    m: np.ndarray
    h: np.ndarray
    A: np.ndarray
    u: np.ndarray
    rho: np.ndarray
    P: np.ndarray
    c: np.ndarray
    f: np.ndarray
    alpha: np.ndarray
    ids: np.ndarray

    @property
    def n(self) -> int:
        return self.x.shape[0]

    @property
    def dim(self) -> int:
        return self.x.shape[1]

    def copy(self) -> "State":
        return State(**{k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()})

    def copy_into(self, other: "State | None") -> "State":
        """This state written into ``other``'s arrays, where they have the same shapes and
        types (a run's snapshot of its last good state, every step: memory already in use
        is cheaper to fill than new memory); a plain copy otherwise, and for a small state,
        whose arrays the allocator hands out from memory in use anyway."""
        if other is None or other is self or self.n < COPY_INTO_MIN:
            return self.copy()
        for k, v in self.__dict__.items():
            if isinstance(v, np.ndarray):
                mine = getattr(other, k)
                if isinstance(mine, np.ndarray) and mine.shape == v.shape and mine.dtype == v.dtype \
                        and not np.may_share_memory(mine, v):
                    np.copyto(mine, v)
                    continue
                v = v.copy()
            setattr(other, k, v)
        return other


@dataclass
class RunResult:
    state: State
    record: dict
    steps: int
    wall_s: float
    snapshots: list
    neighbour_builds: int
    h_iterations: int
    stopped: str | None = None
    unconverged_ids: np.ndarray | None = None  # particles whose h iteration failed at some step
    simulation: "Simulation | None" = field(default=None, repr=False)  # the run's (its domain, gamma, kernel)


def conserved(state: State, domain: Domain, work: np.ndarray | None = None) -> dict:
    """Totals of a state: mass, momentum, angular momentum (about the box centre;
    z-component in 2-D, vector in 3-D, zero in 1-D), kinetic, thermal and total energy.
    ``work``: a ``(2 dim + 2, N)`` scratch array to compute in (a run records its totals
    at every step; new memory for each product was 40% of the time), else one is made."""
    m, n, dim = state.m, state.n, state.dim
    if work is None or work.shape != (2 * dim + 2, n):
        work = np.empty((2 * dim + 2, n))
    # component by component, each a pairwise sum over one contiguous row (np.cross and
    # column sums of (N, dim) products were 6% of a 3-D run)
    vT, rT, t, t2 = work[:dim], work[dim:2 * dim], work[2 * dim], work[2 * dim + 1]
    np.copyto(vT, state.v.T)
    mom = np.array([np.multiply(m, vT[d], out=t).sum() for d in range(dim)])
    centre = 0.5 * (np.asarray(domain.lower, float) + np.asarray(domain.upper, float))
    np.subtract(state.x.T, centre[:, None], out=rT)

    def moment(a, b):  # sum m (r_a v_b - r_b v_a)
        np.multiply(rT[a], vT[b], out=t)
        np.subtract(t, np.multiply(rT[b], vT[a], out=t2), out=t)
        return np.multiply(m, t, out=t).sum()

    if dim == 2:
        L = np.array([0.0, 0.0, moment(0, 1)])
    elif dim == 3:
        L = np.array([moment(1, 2), moment(2, 0), moment(0, 1)])
    else:
        L = np.zeros(3)
    ekin = 0.5 * np.multiply(m, np.einsum("dn,dn->n", vT, vT, out=t), out=t).sum()
    eth = np.multiply(m, state.u, out=t).sum()
    p3 = np.zeros(3)
    p3[:dim] = mom
    return {"mass": float(m.sum()), "px": p3[0], "py": p3[1], "pz": p3[2],
            "Lx": L[0], "Ly": L[1], "Lz": L[2], "E_kin": ekin, "E_th": eth, "E_tot": ekin + eth}


class Simulation:
    """A run of one scene's initial conditions with one :class:`Config`.

    Parameters
    ----------
    domain : Domain
    x, v : ndarray, shape (N, dim)
    m, h : ndarray, shape (N,); ``h`` is the first guess (the support radius)
    gamma : float
    A or u : ndarray, shape (N,); entropic function or specific internal energy
    """

    def __init__(self, domain: Domain, x, v, m, h, gamma, config: Config = Config(), *, A=None, u=None,
                 ids=None, t=0.0):
        n, dim = np.shape(x)
        if dim != domain.dim:
            raise ValueError(f"positions have {dim} dimensions, the domain {domain.dim}")
        self.domain = domain
        self.config = config
        self.gamma = float(gamma)
        self.kernel = get_kernel(config.kernel, dim)
        if config.fault == "kernel_norm":  # negative control: every density 5% high, forces derived from them
            self.kernel = copy.copy(self.kernel)
            object.__setattr__(self.kernel, "sigma", 1.05 * self.kernel.sigma)
        if config.backend == "numpy":
            self.backend = "numpy"
        else:  # imports numba: only when it may be used
            from . import fast

            self.backend = fast.resolve(config.backend)
        # the compiled loops' thread count (results equal to the serial loops' to round-off,
        # the same bit for bit at the same count); the NumPy reference is serial
        self.threads = 1
        if self.backend == "numba":
            self.threads = fast.set_threads(config.threads)
        self.viscosity = config.viscosity
        if (A is None) == (u is None):
            raise ValueError("give exactly one of A (entropy) or u (thermal energy)")
        x = domain.wrap(np.array(x, dtype=float)) if domain.any_periodic else np.array(x, dtype=float)
        m = np.asarray(m, dtype=float)
        if np.any(~(m > 0)):
            raise ValueError("masses must be positive")
        self._cache: NeighbourCache | None = None
        self._div_prev = None
        self._dt_prev = None
        self.h_iterations = 0
        self.neighbour_builds = 0
        self.particle_updates = 0  # particle steps completed (N per global step)
        self.pair_sums = {"density": 0, "forces": 0}  # pairs the sums visited (the benchmarks' throughput)
        self.timeline = None  # individual steps: the current output interval's reference.timebins.Timeline
        self._h_rate_prev = None  # (d ln h/dt, dt) of the last step, for the second-order h guess
        self.div_v = self.curl_v = self.shear2_v = self.R_cd = None  # the switches' gradients
        self._pairs = None  # the pairs the last density pass summed
        self._built_at, self._list_life = None, 0.0  # when the neighbour list was built, how long the last one lived
        zeros = np.zeros(n)
        self.state = State(t=float(t), x=x, v=np.array(v, dtype=float), m=m, h=np.asarray(h, float).copy(),
                           A=zeros.copy(), u=zeros.copy(), rho=zeros.copy(), P=zeros.copy(), c=zeros.copy(),
                           f=np.ones(n), alpha=(config.viscosity.initial_alpha(n) if config.viscosity else zeros.copy()),
                           ids=np.arange(1, n + 1, dtype=np.uint64) if ids is None else np.asarray(ids, np.uint64))
        self._density(self.state)
        s = self.state
        if A is not None:
            s.A = np.broadcast_to(np.asarray(A, float), (n,)).copy()
            s.u = eos.energy_from_entropy(s.A, s.rho, self.gamma)
        else:
            s.u = np.broadcast_to(np.asarray(u, float), (n,)).copy()
            s.A = eos.entropy_from_energy(s.u, s.rho, self.gamma)
        self._eos(s)
        self.derivs = self._derivatives(s)

    # -- one evaluation --------------------------------------------------------------
    @property
    def skin(self) -> float:
        return {1: 0.3, 2: 0.2, 3: 0.15}[self.domain.dim] if self.config.skin is None else self.config.skin

    def neighbour_cache(self) -> NeighbourCache:
        """The current neighbour list (built at the current state if there is none)."""
        if self._cache is None:
            s = self.state
            self._use_threads()
            self._cache = NeighbourCache.build(self.domain, s.x, s.v, s.h, self.skin, backend=self.backend)
            self.neighbour_builds += 1
        return self._cache

    def _density(self, s: State, active=None, rows=None):
        """Density, ``h`` and ``f`` of every particle, or only of ``active`` ones (bool (N,);
        the others keep theirs and the pairs summed are kept for the forces; ``rows``, its
        indices, when the caller has them)."""
        cfg = self.config
        self._use_threads()
        res = compute_density(self.kernel, self.domain, s.x, s.v, s.m, s.h, eta=cfg.eta, fixed_h=cfg.fixed_h,
                              tol=cfg.h_tolerance, max_iter=cfg.h_max_iter, skin=self.skin, cache=self._cache,
                              backend=self.backend, active=active, lookahead=self._list_life)
        if res.cache is not self._cache:
            self.neighbour_builds += 1
            if self._built_at is not None:
                self._list_life = s.t - self._built_at
            self._built_at = s.t
        self._cache = res.cache
        self.h_iterations += res.iterations
        self.pair_sums["density"] += res.pair_sums
        self.unconverged_ids = s.ids[res.unconverged]
        if self.unconverged_ids.size:
            self.unconverged_seen = np.union1d(getattr(self, "unconverged_seen", np.empty(0, np.uint64)),
                                               self.unconverged_ids)
        self._pairs = res.pairs
        if active is None:
            s.rho, s.h, s.f = res.rho, res.h, res.f
            self.drho_dh = res.drho_dh
        else:
            rows = np.flatnonzero(active) if rows is None else rows  # indices gather faster than a mask
            for name, value in (("rho", res.rho), ("h", res.h), ("f", res.f)):
                getattr(s, name)[rows] = value[rows]
            self.drho_dh[rows] = res.drho_dh[rows]

    def _eos(self, s: State, rows=None, rho_powers=None):
        """``u`` (or ``A``), ``P`` and ``c`` from ``rho`` and ``A`` (or ``u``): of every
        particle, or in place of ``rows`` only (indices or a mask: individual steps, whose
        kicks change the active particles' ``A`` alone). Returns the powers of ``rho`` it
        used (:func:`.eos.powers`): ``rho_powers``, when given, are those of these ``rho``."""
        at = slice(None) if rows is None else rows
        rho = s.rho[at]
        pw = eos.powers(rho, self.gamma) if rho_powers is None else rho_powers
        if self.config.formulation == "entropy":
            A = s.A[at]
            derived = {"u": eos.energy_from_entropy(A, rho, self.gamma, pw)}
        else:
            A = eos.entropy_from_energy(s.u[at], rho, self.gamma, pw)
            derived = {"A": A}
        P = eos.pressure_from_entropy(A, rho, self.gamma, pw)
        derived.update(P=P, c=eos.sound_speed(P, rho, self.gamma))
        for name, value in derived.items():
            if rows is None:
                setattr(s, name, value)
            else:
                getattr(s, name)[rows] = value
        return pw

    def _derivatives(self, s: State, active=None, rows=None, rho_powers=None):
        """The derivatives of every particle, or (``active``, bool (N,), and its indices
        ``rows`` when the caller has them) those of the active ones over the pairs the last
        density pass summed, merged into :attr:`derivs`; ``rho_powers``: those the EOS
        computed of these ``rho`` (:meth:`_eos`)."""
        visc = self.viscosity
        self._use_threads()
        cache = self._cache if active is None else replace(self._cache, pairs=self._pairs)
        if active is not None and rows is None:
            rows = np.flatnonzero(active)  # indices gather faster than a mask
        balsara = None
        if visc is not None and visc.needs_gradients:
            grads = velocity_gradients(self.kernel, cache.pairs, cache.ext, s.m, s.rho, s.h, backend=self.backend)
            self.div_v, self.curl_v, self.shear2_v = (self._merge(old, new, rows) for old, new in
                                                      zip((self.div_v, self.curl_v, self.shear2_v), grads))
            R = (signed_density_ratio(self.kernel, cache.pairs, cache.ext, s.m, s.rho, s.h, np.sign(self.div_v),
                                      backend=self.backend)
                 if visc.switch == "cullen_dehnen" else None)
            self.R_cd = self._merge(self.R_cd, R, rows)
            if visc.switch == "balsara":
                balsara = visc.balsara(self.div_v, self.curl_v, s.c, s.h)
        else:
            self.div_v = self.curl_v = self.shear2_v = self.R_cd = None
        self.pair_sums["forces"] += cache.pairs.visited
        new = compute_derivatives(self.kernel, cache, s.m, s.rho, s.h, s.f, s.P, s.c, self.gamma, visc,
                                  alpha=s.alpha, balsara=balsara, grad_h=self.config.grad_h,
                                  antisymmetric=self.config.antisymmetric,
                                  fault=self.config.fault if self.config.fault in FAULTS else None,
                                  backend=self.backend, conduction=self.config.conduction, u=s.u,
                                  rho_g1=None if rho_powers is None else rho_powers[0], rows=rows)
        if active is None:
            return new
        merged = {}
        for k in Derivatives.__dataclass_fields__:  # (new holds the rows' values only)
            merged[k] = getattr(self.derivs, k).copy()
            merged[k][rows] = getattr(new, k)
        return Derivatives(**merged)

    def _use_threads(self):
        """This run's thread count for the compiled loops (another simulation in the same
        process may have set another)."""
        if self.backend == "numba":
            from . import fast

            fast.use_threads(self.threads)

    @staticmethod
    def _merge(old, new, active):
        """``new`` at ``active`` (indices or a mask; all of it when None), ``old`` elsewhere."""
        if active is None or new is None or old is None:
            return new
        out = old.copy()
        out[active] = new[active]
        return out

    def evaluate(self, s: State | None = None):
        """Density, EOS and derivatives of ``s`` (the current state by default)."""
        return self._evaluate(self.state if s is None else s)[0]

    def _evaluate(self, s: State):
        """:meth:`evaluate`, and the powers of the new ``rho`` its EOS computed (a step's EOS
        after the kick reuses them)."""
        self._density(s)
        rho_powers = self._eos(s)
        return self._derivatives(s, rho_powers=rho_powers), rho_powers

    # -- restart: everything the next step reads, so a resumed run is bit-for-bit ----
    _AUX = ("div_v", "curl_v", "shear2_v", "R_cd", "_div_prev", "drho_dh")

    def restart_arrays(self) -> dict:
        """The integrator's full state between steps: the particle state, the derivatives
        the next half-kick uses, the switches' history and the last step length."""
        out = {f"state/{k}": np.asarray(v) for k, v in self.state.__dict__.items()}
        out.update({f"derivs/{k}": np.asarray(v) for k, v in self.derivs.__dict__.items()})
        out.update({f"aux/{k}": np.asarray(getattr(self, k)) for k in self._AUX if getattr(self, k, None) is not None})
        if self._dt_prev is not None:
            out["aux/_dt_prev"] = np.asarray(self._dt_prev)
        prev = self._h_rate_prev
        if prev is not None:
            out["aux/_h_rate"], out["aux/_h_rate_dt"] = np.asarray(prev[0]), np.asarray(prev[1])
        if self._built_at is not None:  # the next neighbour list's widening (NeighbourCache.build)
            out["aux/_built_at"], out["aux/_list_life"] = np.asarray(self._built_at), np.asarray(self._list_life)
        return out

    def restore(self, arrays: dict):
        """Continue from :meth:`restart_arrays` (the neighbour list is rebuilt at the next
        step, as it is after every output of the uninterrupted run)."""
        st = {k.split("/", 1)[1]: v for k, v in arrays.items() if k.startswith("state/")}
        st["t"] = float(st["t"])
        self.state = State(**{k: (st[k] if k == "t" else np.array(st[k])) for k in State.__dataclass_fields__})
        self.derivs = Derivatives(**{k: np.array(arrays[f"derivs/{k}"]) for k in Derivatives.__dataclass_fields__})
        for k in self._AUX:
            setattr(self, k, np.array(arrays[f"aux/{k}"]) if f"aux/{k}" in arrays else None)
        dt_prev = np.array(arrays["aux/_dt_prev"]) if "aux/_dt_prev" in arrays else None
        # a number with global steps, one per particle with individual ones
        self._dt_prev = float(dt_prev) if dt_prev is not None and dt_prev.ndim == 0 else dt_prev
        self._h_rate_prev = ((np.array(arrays["aux/_h_rate"]), float(arrays["aux/_h_rate_dt"]))
                             if "aux/_h_rate" in arrays else None)
        if "aux/_built_at" in arrays:
            self._built_at, self._list_life = float(arrays["aux/_built_at"]), float(arrays["aux/_list_life"])
        self._cache = None

    # -- time integration ------------------------------------------------------------
    def timestep(self) -> float:
        """The global step: the smallest of :meth:`particle_timesteps`."""
        return float(self.particle_timesteps().min())

    def particle_timesteps(self, rows=None) -> np.ndarray:
        """Each particle's ``dt_i = cfl h_i / v_sig_i``, and ``0.5 sqrt(h_i / |a_i|)`` for
        large accelerations (and ``0.5 u_i / |du_i/dt|`` for cooling in the energy form);
        those of ``rows`` (indices or a mask) only, when given."""
        s, d = self.state, self.derivs
        at = slice(None) if rows is None else rows
        h, v_sig, a = s.h[at], d.v_sig[at], d.a[at]
        dt = self.config.cfl * (h / np.maximum(v_sig, 1e-300))
        amax = np.sqrt(np.einsum("nd,nd->n", a, a))
        with np.errstate(divide="ignore"):
            dt = np.minimum(dt, 0.5 * np.sqrt(h / amax))  # (a = 0: no limit, h/0 = inf)
            if self.config.formulation == "energy":
                du_dt = d.du_dt[at]
                cooling = du_dt < 0
                dt = np.where(cooling, np.minimum(dt, 0.5 * s.u[at] / np.where(cooling, -du_dt, 1.0)), dt)
        return dt

    def step(self, dt: float):
        """One kick-drift-kick step of length ``dt``."""
        s, d = self.state, self.derivs
        energy_form = self.config.formulation == "energy"
        half = 0.5 * dt
        v_half = s.v + half * d.a
        Q_half = (s.u + half * d.du_dt) if energy_form else (s.A + half * d.dA_dt)
        s.x = s.x + dt * v_half
        if self.config.predict_h and not self.config.fixed_h:
            s.h = self._predicted_h(s, d, dt)
        if self.domain.any_periodic:
            self.domain.wrap(s.x)
        if self.domain.any_wall:
            self.domain.reflect(s.x, v_half)
        # predicted velocity and entropy/energy at the end of the step, for the forces
        s.v = v_half + half * d.a
        if energy_form:
            s.u = Q_half + half * d.du_dt
        else:
            s.A = Q_half + half * d.dA_dt
        new, rho_powers = self._evaluate(s)
        s.v = v_half + half * new.a
        if energy_form:
            s.u = Q_half + half * new.du_dt
        else:
            s.A = Q_half + half * new.dA_dt
        self._eos(s, rho_powers=rho_powers)
        visc = self.viscosity
        if visc is not None and visc.time_dependent:
            s.alpha = visc.evolve_alpha(s.alpha, dt, self.div_v, self.curl_v, s.c, s.h, new.v_sig,
                                        self._div_prev, self._dt_prev, shear2=self.shear2_v, R=self.R_cd)
            self._div_prev, self._dt_prev = self.div_v, dt
        s.t += dt
        self.derivs = new
        self.particle_updates += s.n

    def _predicted_h(self, s: State, d, dt: float):
        """The first guess of the next ``h``: ``dh/dt = -(h / (nu rho)) d rho/dt`` (from
        ``rho h^nu = const``), with ``d rho/dt = rho^2 (du/dt)_adiabatic / P`` (the SPH
        continuity equation, which the adiabatic heating already sums). The iteration
        still converges to the same tolerance; most steps then need one or two passes."""
        with np.errstate(divide="ignore", invalid="ignore"):
            drho_dt = np.where(s.P > 0, s.rho**2 * (d.du_dt - d.du_dt_visc) / s.P, 0.0)
        rate = -drho_dt / (s.dim * s.rho)  # d ln h / dt
        step = dt * rate
        prev = self._h_rate_prev
        if prev is not None and prev[0].shape == rate.shape and prev[1] > 0:
            step += 0.5 * dt * dt * (rate - prev[0]) / prev[1]  # second order, from the last step's rate
        self._h_rate_prev = (rate, dt)
        return s.h * np.exp(np.minimum(np.maximum(step, -0.5), 0.5))  # a guess: never more than a factor e^0.5

    def run(self, t_end: float, *, output_times=(), on_output=None, progress=None,
            max_steps: int = 10_000_000) -> RunResult:
        """Advance to ``t_end``; steps are shortened to land on each of ``output_times``,
        where ``on_output(state)`` is called. ``progress(t)`` is called after each step.
        Stops with :class:`SimulationError` on NaN or a collapsing step, after calling
        ``on_output`` with the last good state."""
        t_end = float(t_end)
        if not t_end > self.state.t:
            raise ValueError(f"t_end must exceed the start time {self.state.t}, got {t_end}")
        # output times within round-off of t_end are t_end (0.2 * 3 / 3 is 0.20000000000000004)
        targets = sorted(min(float(t), t_end) for t in output_times if self.state.t < t <= t_end * (1 + 1e-12))
        self._totals_work = np.empty((2 * self.state.dim + 2, self.state.n))  # conserved()'s scratch
        record = {k: [] for k in ["step", "t", "dt"] + list(conserved(self.state, self.domain))}
        self.record = record  # visible while running, so outputs can save it as they go
        self._record(record, 0, 0.0)
        wall0 = time.perf_counter()
        steps = 0
        snapshots = []
        good = self.state.copy()
        stopped = None
        line = None  # individual steps: the timeline of the current output interval
        while self.state.t < t_end * (1 - 1e-14):
            nxt = targets[0] if targets else t_end
            try:
                if self.config.timesteps == "individual":
                    if line is None or line.done:
                        line = self.timeline = Timeline(self, self.state.t, nxt)  # visible to monitors
                    dt = line.advance()
                else:
                    dt = self.timestep()
                    if self.state.t + dt >= nxt * (1 - 1e-12):
                        dt = nxt - self.state.t
                    elif self.state.t + 2 * dt > nxt:
                        dt = 0.5 * (nxt - self.state.t)
                    if not (dt > 1e-12 * t_end) or not math.isfinite(dt):
                        stopped = f"time step collapsed to {dt:.3g} at t = {self.state.t:.6g}"
                        break
                    self.step(dt)
            except (DensityError, TimestepCollapse) as exc:
                stopped = f"{exc} at t = {self.state.t:.6g} (step {steps + 1})"
                self.state = good.copy()  # the failed step left a half-updated state
                break
            steps += 1
            s = self.state
            if not (np.isfinite(s.x).all() and np.isfinite(s.v).all() and np.isfinite(s.u).all()
                    and (s.rho > 0).all()):
                stopped = f"non-finite or non-positive state at t = {s.t:.6g} (step {steps})"
                break
            self._record(record, steps, dt)
            good = s.copy_into(good)
            if targets and (line.done if line is not None else abs(s.t - targets[0]) <= 1e-12 * t_end):
                targets.pop(0)
                if on_output is not None:
                    snapshots.append(on_output(s))
                    # the next step builds its neighbour list afresh, as a run resumed
                    # from this output does: the two continue bit for bit
                    self._cache = None
            if progress is not None:
                progress(s.t)
            if steps >= max_steps:
                stopped = f"reached max_steps = {max_steps} at t = {s.t:.6g}"
                break
        wall = time.perf_counter() - wall0
        if self.backend == "numba":  # the search's spare buffers (the next run keeps its own)
            from . import fast

            fast.release_buffers()
        rec = {k: np.asarray(v) for k, v in record.items()}
        result = RunResult(state=good, record=rec, steps=steps, wall_s=wall, snapshots=snapshots,
                           neighbour_builds=self.neighbour_builds,
                           h_iterations=self.h_iterations, stopped=stopped,
                           unconverged_ids=getattr(self, "unconverged_seen", np.empty(0, np.uint64)),
                           simulation=self)
        if stopped is not None:
            if on_output is not None:
                snapshots.append(on_output(good))
            err = SimulationError(f"run stopped: {stopped}; the last good state (t = {good.t:.6g}) was kept")
            err.result = result
            raise err
        return result

    def _record(self, record, step, dt):
        c = conserved(self.state, self.domain, self._totals_work)
        record["step"].append(step)
        record["t"].append(self.state.t)
        record["dt"].append(dt)
        for k, v in c.items():
            record[k].append(v)
