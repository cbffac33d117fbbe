"""Test problems as frozen dataclasses in a registry (defaults are the canonical case).

Each scene builds equal-mass initial conditions (density contrasts from spacing; ``kh``'s
smooth profile from masses) on a cubic lattice or, with ``lattice="glass"`` (sedov, noh,
gresho, uniform, kh), a relaxed glass,
declares what the solver needs (``shocks``: whether viscosity is needed at all;
``fixed_h``), and knows its end time and its exact solution from :mod:`analytic`. A scene
is initial conditions for the solver and nothing more: a run is judged by its problem
(:mod:`verification.problems`) from its last state as from any code's snapshot, with the
scene's set-up (``Problem.setup_options``), so that the suite and ``sphverify check``
judge alike; the regions named below are those comparisons'.

``n`` is the number of particles per unit length along one dimension (for ``sod`` in
the dense state, as SWIFT's SodShock_1D counts them).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields

import numpy as np

# each scene imports its exact solution when it is asked for (a run starts 4 ms sooner)

from .pairs.domain import Domain

__all__ = ["SCENES", "register", "get_scene", "Scene", "InitialConditions"]

SCENES: dict[str, type] = {}


def register(name):
    """Class decorator: register a scene (a frozen dataclass of its parameters, with
    ``dim``, ``n`` and ``gamma``) under ``name``, checking that it declares what the runner
    needs: its initial conditions and the time-step mode ``--timesteps auto`` picks
    (``auto_timesteps``); its particle estimate (the memory check before a run) defaults to
    ``n^dim``, which a scene of another shape overrides."""
    def deco(cls):
        if name in SCENES:
            raise TypeError(f"scene {name!r} is registered twice")
        names = {f.name for f in fields(cls)}
        missing = [k for k in ("dim", "n", "gamma") if k not in names]
        if cls.initial_conditions is Scene.initial_conditions:
            missing.append("initial_conditions")
        if cls.auto_timesteps not in ("global", "individual"):
            missing.append(f"auto_timesteps 'global' or 'individual' (not {cls.auto_timesteps!r})")
        if missing:
            raise TypeError(f"scene {name!r} ({cls.__name__}) lacks {', '.join(missing)}")
        cls.name = name
        cls.initial_conditions = _representable(cls.initial_conditions)
        SCENES[name] = cls
        return cls
    return deco


def _representable(make):
    """A scene's ``initial_conditions``, refused (ValueError) when its numbers leave double
    precision: ``P / rho^gamma`` at ``gamma = 1e10`` is ``0/0`` or ``inf``, which a run
    would only report later as a collapsed time step, after a screen of warnings."""
    @functools.wraps(make)
    def initial_conditions(self):
        with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):
            ic = make(self)
            c2 = ic.gamma * ic.A * ic.rho ** (ic.gamma - 1.0) if ic.rho is not None else np.zeros(1)
        for what, a in (("positions", ic.x), ("velocities", ic.v), ("masses", ic.m), ("smoothing lengths", ic.h),
                        ("entropies A = P / rho^gamma", ic.A), ("sound speeds", c2)):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{self.name}: the initial {what} are not finite in double precision "
                                 f"(gamma = {self.gamma:g}): use parameters nearer the physical range")
        return ic
    return initial_conditions


def get_scene(name: str, **params) -> "Scene":
    if name not in SCENES:
        raise ValueError(f"unknown scene {name!r}; choose one of {', '.join(sorted(SCENES))}")
    cls = SCENES[name]
    known = {f.name for f in fields(cls)}
    bad = sorted(k for k, v in params.items() if k not in known and v is not None)
    if bad:
        raise ValueError(f"scene {name!r} has no parameter {', '.join(bad)}")
    return cls(**{k: v for k, v in params.items() if v is not None})


@dataclass
class InitialConditions:
    domain: Domain
    x: np.ndarray
    v: np.ndarray
    m: np.ndarray
    h: np.ndarray
    A: np.ndarray
    gamma: float
    rho: np.ndarray | None = None  # the density the set-up intends (the entropy A is of it)


def _lattice(n_per_dim, lower, upper):
    """Cell-centred cubic lattice, shape (prod n, dim)."""
    axes = [lo + (np.arange(k) + 0.5) * (hi - lo) / k for k, lo, hi in zip(n_per_dim, lower, upper)]
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=-1)


_GLASS_CACHE: dict = {}


def glass(n_per_dim, dim, seed=0, steps=None):
    """A relaxed "glass": ``n_per_dim^dim`` random points in the periodic unit box,
    relaxed by damped SPH at uniform entropy (velocities times 0.9 after each step: the
    fastest of the dampings tried) until the density scatter stops falling (less than 2%
    over 25 steps; at most ``steps``, default 400). The scatter settles at ~0.3% (2-D, M4).
    Cached per ``(n_per_dim, dim, seed)``. Relaxed on one thread, so that the glass (an
    initial condition) is the same on every machine: threaded sums differ at round-off,
    which the relaxation would grow. Returns shape (N, dim)."""
    key = (int(n_per_dim), int(dim), int(seed))
    if key in _GLASS_CACHE:
        return _GLASS_CACHE[key].copy()
    from .simulation import Config, Simulation

    rng = np.random.default_rng(seed)
    N = int(n_per_dim) ** dim
    x = rng.uniform(0.0, 1.0, (N, dim))
    dom = Domain((0.0,) * dim, (1.0,) * dim, ("periodic",) * dim)
    m = np.full(N, 1.0 / N)
    sim = Simulation(dom, x, np.zeros_like(x), m, _h_guess(m, np.ones(N), dim), 5.0 / 3.0,
                     Config(viscosity=None, threads=1), A=np.ones(N))
    last = np.inf
    for k in range(400 if steps is None else steps):
        sim.step(sim.timestep())
        sim.state.v *= 0.9
        if k % 25 == 24:
            scatter = float(np.std(sim.state.rho) / np.mean(sim.state.rho))
            if scatter > 0.98 * last:
                break
            last = scatter
    out = np.mod(sim.state.x, 1.0)
    _GLASS_CACHE[key] = out
    return out.copy()


def _positions(lattice, n_per_dim, dim, lower, upper, seed=0):
    """Particles filling the box [lower, upper]: a cubic lattice or a glass tile."""
    if lattice == "cubic":
        return _lattice([n_per_dim] * dim, lower, upper)
    if lattice == "glass":
        lo, hi = np.asarray(lower, float), np.asarray(upper, float)
        return lo + glass(n_per_dim, dim, seed) * (hi - lo)
    raise ValueError(f"lattice must be 'cubic' or 'glass', got {lattice!r}")


def _check_common(scene):
    if scene.dim not in (1, 2, 3):
        raise ValueError(f"{scene.name}: dim must be 1, 2 or 3, got {scene.dim}")
    if not (isinstance(scene.n, (int, np.integer)) and scene.n >= 4):
        raise ValueError(f"{scene.name}: n must be an integer >= 4, got {scene.n!r}")
    if not scene.gamma > 1:
        raise ValueError(f"{scene.name}: gamma must be greater than 1, got {scene.gamma}")


def _h_guess(m, rho, dim, eta=2.4):
    return eta * (m / rho) ** (1.0 / dim)


@dataclass(frozen=True)
class Scene:
    """Base: subclasses define the fields and :meth:`initial_conditions`."""

    name = "scene"
    shocks = True
    fixed_h = False
    dims = (1, 2, 3)
    # the time-step mode ``--timesteps auto`` picks (:func:`reference.runner.default_timesteps`)
    auto_timesteps = "global"

    def __post_init__(self):
        _check_common(self)
        if self.dim not in self.dims:
            raise ValueError(f"{self.name}: dim must be one of {self.dims}, got {self.dim}")

    def initial_conditions(self) -> InitialConditions:
        """The particles, their domain and their entropy: what the solver starts from."""
        raise NotImplementedError

    def particle_estimate(self) -> int:
        """The particle count the set-up makes, estimated without making it (``n`` per unit
        length on the unit box), for the memory check before a run."""
        return int(self.n**self.dim)

    def params(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

# ---------------------------------------------------------------------------------------
@register("sod")
@dataclass(frozen=True)
class Sod(Scene):
    """Sod (1978) shock tube. ``layout="periodic"``: SWIFT's SodShock_1D, box [0, 2]
    periodic, dense state on [0, 1), interfaces at x = 1 and x = 0 (= 2), compared on
    [0.5, 1.5] where only the first interface's waves arrive. ``layout="walls"``: PySPH's
    tube [-0.5, 0.5] with reflecting walls, diaphragm at 0, compared on |x| <= 0.4;
    ``length`` lengthens that tube (walls at +-length/2, same region) so that waves
    reflected by the walls stay out of the region in fast problems (Toro's test 5).
    In 2-D/3-D the tube is periodic across (width ``width``).

    ``masses="equal"`` (default): equal masses, the density contrast made by the spacing
    (SWIFT's SodShock_1D and PySPH's sod_shocktube, whose files hold 400 + 50 and
    640 + 80 equal-mass particles). ``masses="spacing"``: equal spacing ``1/n`` on both
    sides and masses in the ratio of the densities (8 for Sod), the other common
    set-up; it makes every ``m_i``/``m_j`` and ``rho_i``/``rho_j`` slip visible."""

    dim: int = 1
    n: int = 400
    gamma: float = 1.4

    def particle_estimate(self) -> int:
        # n per unit length in the dense state over a tube of ~2.3 such lengths, times the cross-section
        return int(self.n**self.dim * 2.3 * (self.width ** (self.dim - 1) if self.dim > 1 else 1.0)) + 1
    left: tuple = (1.0, 0.0, 1.0)
    right: tuple = (0.125, 0.0, 0.1)
    t_end: float = 0.2
    layout: str = "periodic"
    width: float = 0.1
    length: float = 1.0
    masses: str = "equal"

    def __post_init__(self):
        super().__post_init__()
        if self.masses not in ("equal", "spacing"):
            raise ValueError(f"sod: masses must be 'equal' or 'spacing', got {self.masses!r}")
        if self.layout not in ("periodic", "walls"):
            raise ValueError(f"sod: layout must be 'periodic' or 'walls', got {self.layout!r}")
        for s in (self.left, self.right):
            if len(s) != 3 or not (s[0] > 0 and s[2] > 0):
                raise ValueError(f"sod: states must be (rho > 0, u, p > 0), got {s}")
        if not self.length >= 0.8:
            raise ValueError(f"sod: length must be at least 0.8 (the comparison region is |x| <= 0.4), got {self.length}")
        if self.left[0] < self.right[0]:
            raise ValueError("sod: the left state must be the denser one (particles per unit length count it)")

    @property
    def x0(self):
        return 1.0 if self.layout == "periodic" else 0.0

    def exact(self):
        from analytic import riemann as _riemann

        return _riemann.solve(self.left, self.right, gamma=self.gamma)

    def _domain(self):
        if self.layout == "periodic":
            lo, hi, kind = (0.0,), (2.0,), ("periodic",)
        else:
            lo, hi, kind = (-0.5 * self.length,), (0.5 * self.length,), ("wall",)
        return Domain(lo + (0.0,) * (self.dim - 1), hi + (self.width,) * (self.dim - 1),
                      kind + ("periodic",) * (self.dim - 1))

    def initial_conditions(self) -> InitialConditions:
        dom = self._domain()
        a, b = dom.lower[0], dom.upper[0]
        x0 = self.x0
        m = self.left[0] / self.n**self.dim  # dense spacing 1/n in every dimension
        blocks, masses = [], []
        for (lo, hi), rho in (((a, x0), self.left[0]), ((x0, b), self.right[0])):
            if self.masses == "spacing":  # the dense state's lattice on both sides
                nt = max(1, round(self.width * self.n))
                kx = max(1, round((hi - lo) * self.n))
                block = _lattice([kx] + [nt] * (self.dim - 1), [lo] + [0.0] * (self.dim - 1),
                                 [hi] + [self.width] * (self.dim - 1))
                blocks.append(block)
                masses.append(np.full(block.shape[0], rho * (hi - lo) * self.width ** (self.dim - 1) / block.shape[0]))
                continue
            if self.dim == 1:
                k = max(1, round(rho / m * (hi - lo)))
                blocks.append(_lattice([k], [lo], [hi]))
            else:
                # transverse count per side, then the count along x that gives rho with mass m
                spacing = (m / rho) ** (1.0 / self.dim)
                nt = max(1, round(self.width / spacing))
                kx = max(1, round(rho * (hi - lo) * self.width ** (self.dim - 1) / (m * nt ** (self.dim - 1))))
                blocks.append(_lattice([kx] + [nt] * (self.dim - 1), [lo] + [0.0] * (self.dim - 1),
                                       [hi] + [self.width] * (self.dim - 1)))
        x = np.concatenate(blocks)
        mm = np.concatenate(masses) if masses else np.full(x.shape[0], m)
        left = x[:, 0] < x0
        rho = np.where(left, self.left[0], self.right[0])
        v = np.zeros_like(x)
        v[:, 0] = np.where(left, self.left[1], self.right[1])
        P = np.where(left, self.left[2], self.right[2])
        return InitialConditions(dom, x, v, mm, _h_guess(mm, rho, self.dim), P / rho**self.gamma, self.gamma, rho=rho)

@dataclass(frozen=True)
class _Radial(Scene):
    """Common parts of the blast and implosion problems (centre of the box)."""

@register("sedov")
@dataclass(frozen=True)
class Sedov(_Radial):
    """Sedov-Taylor blast in a periodic unit box, centre (0.5, ...). ``energy`` is the
    Kamm & Timmes ``E`` (planar: per half-space, so the slab holds 2E). It is put in as
    thermal energy of the particles near the centre, weighted by a cubic spline of
    support ``deposit`` lattice spacings. Ambient pressure ``p0`` (the exact solution's
    is zero). ``t_end`` defaults to the time when the shock reaches r = 0.3."""

    auto_timesteps = "individual"  # the hot centre's steps are orders of magnitude shorter (see runner)
    dim: int = 3
    n: int = 32
    gamma: float = 5.0 / 3.0
    energy: float = 1.0
    rho0: float = 1.0
    p0: float = 1e-6
    deposit: float = 2.0
    t_end: float | None = None
    lattice: str = "cubic"

    def exact(self):
        from analytic import sedov  # (and mpmath, 0.05 s): only for the scenes that need it

        return sedov.solve(gamma=self.gamma, nu=self.dim, energy=self.energy, rho0=self.rho0)

    @property
    def end_time(self):
        if self.t_end is not None:
            return self.t_end
        sol = self.exact()
        return math.sqrt(0.3 ** (self.dim + 2) * sol.alpha * self.rho0 / self.energy)

    def initial_conditions(self):
        dom = Domain((0.0,) * self.dim, (1.0,) * self.dim, ("periodic",) * self.dim)
        x = _positions(self.lattice, self.n, self.dim, dom.lower, dom.upper)
        N = x.shape[0]
        m = np.full(N, self.rho0 / N)
        d = x - 0.5
        r = np.sqrt(np.einsum("nd,nd->n", d, d))
        hd = self.deposit / self.n
        q = r / hd
        w = np.where(q < 0.5, 1 - 6 * q**2 + 6 * q**3, np.where(q < 1, 2 * (1 - q) ** 3, 0.0))
        E_total = self.energy * (2.0 if self.dim == 1 else 1.0)
        u = E_total * w / np.sum(m * w)
        u += self.p0 / ((self.gamma - 1) * self.rho0)
        rho = np.full(N, self.rho0)
        A = (self.gamma - 1) * u / rho ** (self.gamma - 1)
        return InitialConditions(dom, x, np.zeros_like(x), m, _h_guess(m, rho, self.dim), A, self.gamma, rho=rho)

@register("noh")
@dataclass(frozen=True)
class Noh(_Radial):
    """Noh implosion: a lattice filling |x| < 1 (a ball in 2-D/3-D), open boundary,
    radial velocity -1, nearly zero pressure; compared inside r <= 0.3 at t = 0.6
    (shock at 0.2; the free outer edge, at r = 0.4, stays outside the region)."""

    dim: int = 2
    n: int = 50
    gamma: float = 5.0 / 3.0
    u_thermal: float = 1e-6
    t_end: float = 0.6
    lattice: str = "cubic"

    def particle_estimate(self) -> int:
        return int((2 * self.n) ** self.dim)  # the lattice fills [-1, 1]^dim before the ball is cut

    def exact(self):
        from analytic import noh as _noh

        return _noh.solve(gamma=self.gamma, nu=self.dim)

    def initial_conditions(self):
        dom = Domain((-1.2,) * self.dim, (1.2,) * self.dim, ("open",) * self.dim)
        x = _positions(self.lattice, 2 * self.n, self.dim, [-1.0] * self.dim, [1.0] * self.dim)
        r = np.sqrt(np.einsum("nd,nd->n", x, x))
        if self.dim > 1:
            x, r = x[r < 1.0], r[r < 1.0]
        N = x.shape[0]
        m = np.full(N, 1.0 / self.n**self.dim)
        v = -x / r[:, None]
        rho = np.ones(N)
        A = (self.gamma - 1) * self.u_thermal * np.ones(N)
        return InitialConditions(dom, x, v, m, _h_guess(m, rho, self.dim), A, self.gamma, rho=rho)

@register("gresho")
@dataclass(frozen=True)
class Gresho(Scene):
    """Gresho-Chan vortex in the periodic unit square, centre (0.5, 0.5); a steady
    state, compared (azimuthal velocity) for r <= 0.5 after ``t_end``."""

    dim: int = 2
    n: int = 64
    gamma: float = 5.0 / 3.0
    p0: float = 5.0
    t_end: float = 1.0
    lattice: str = "cubic"
    shocks = False
    dims = (2,)

    def exact(self):
        from analytic import gresho as _gresho

        return _gresho.solve(p0=self.p0)

    def initial_conditions(self):
        dom = Domain((0.0, 0.0), (1.0, 1.0), ("periodic", "periodic"))
        x = _positions(self.lattice, self.n, 2, dom.lower, dom.upper)
        N = x.shape[0]
        m = np.full(N, 1.0 / N)
        d = x - 0.5
        r = np.hypot(d[:, 0], d[:, 1])
        sol = self.exact()
        vphi = sol.v_phi(r)
        with np.errstate(invalid="ignore", divide="ignore"):
            ex = np.where(r > 0, -d[:, 1] / np.where(r > 0, r, 1), 0.0)
            ey = np.where(r > 0, d[:, 0] / np.where(r > 0, r, 1), 0.0)
        v = np.stack([vphi * ex, vphi * ey], axis=-1)
        rho = np.ones(N)
        A = sol.pressure(r) / rho**self.gamma
        return InitialConditions(dom, x, v, m, _h_guess(m, rho, 2), A, self.gamma, rho=rho)

@register("soundwave")
@dataclass(frozen=True)
class SoundWave(Scene):
    """Travelling linear sound wave in a periodic unit box, relative amplitude
    ``amplitude``, compared everywhere after ``t_end`` (one period by default). Set up by
    displacing a lattice so the density follows the wave. ``direction="x"``: along a
    lattice axis, one wavelength per box; ``"diagonal"`` (2-D/3-D): along (1, 1[, 1]), wave
    vector 2 pi (1, 1[, 1]) so that the box is periodic, wavelength ``1/sqrt(dim)``; the
    profile coordinate is then the distance along the diagonal."""

    dim: int = 1
    n: int = 64
    gamma: float = 5.0 / 3.0
    rho0: float = 1.0
    p0: float = 0.6
    amplitude: float = 1e-4
    t_end: float | None = None
    direction: str = "x"
    shocks = False

    def __post_init__(self):
        super().__post_init__()
        if self.direction not in ("x", "diagonal"):
            raise ValueError(f"soundwave: direction must be x or diagonal, got {self.direction!r}")
        if self.direction == "diagonal" and self.dim == 1:
            raise ValueError("soundwave: a diagonal wave needs dim 2 or 3")

    @property
    def unit(self):
        """The wave's direction (unit vector)."""
        e = np.zeros(self.dim)
        if self.direction == "x":
            e[0] = 1.0
        else:
            e[:] = 1.0 / math.sqrt(self.dim)
        return e

    @property
    def wavelength(self):
        return 1.0 if self.direction == "x" else 1.0 / math.sqrt(self.dim)

    def exact(self):
        from analytic import soundwave as _soundwave

        return _soundwave.solve(gamma=self.gamma, rho0=self.rho0, p0=self.p0, amplitude=self.amplitude,
                                wavelength=self.wavelength, kind="travelling")

    @property
    def end_time(self):
        return self.exact().period if self.t_end is None else self.t_end

    def initial_conditions(self):
        dom = Domain((0.0,) * self.dim, (1.0,) * self.dim, ("periodic",) * self.dim)
        x = _lattice([self.n] * self.dim, dom.lower, dom.upper)
        e = self.unit
        k = 2 * np.pi / self.wavelength
        A_ = self.amplitude
        # mass coordinate q = s - (A/k)(cos ks - 1) for rho = rho0 (1 + A sin ks) along the
        # wave's coordinate s = e.x: invert by fixed-point iteration (a contraction for A < 1)
        q = x @ e
        s = q.copy()
        for _ in range(60):
            s = q + (A_ / k) * (np.cos(k * s) - 1.0)
        x = np.mod(x + np.outer(s - q, e), 1.0)
        N = x.shape[0]
        m = np.full(N, self.rho0 / N)
        sol = self.exact()
        rho, u, p = sol.profile(np.mod(x @ e, self.wavelength), 0.0)
        v = np.outer(u, e)
        A = self.p0 / self.rho0**self.gamma * np.ones(N)  # isentropic
        return InitialConditions(dom, x, v, m, _h_guess(m, rho, self.dim), A, self.gamma, rho=rho)

@register("uniform")
@dataclass(frozen=True)
class Uniform(Scene):
    """A lattice at rest in a periodic unit box (rho = 1, p = 1), optionally perturbed
    by ``perturb`` lattice spacings (uniform random, seeded): the unperturbed lattice
    must stay at rest to round-off; the perturbed one measures the E0 error."""

    dim: int = 3
    n: int = 16
    gamma: float = 5.0 / 3.0
    perturb: float = 0.0
    seed: int = 0
    t_end: float = 0.1
    lattice: str = "cubic"
    shocks = False

    def initial_conditions(self):
        dom = Domain((0.0,) * self.dim, (1.0,) * self.dim, ("periodic",) * self.dim)
        x = _positions(self.lattice, self.n, self.dim, dom.lower, dom.upper, self.seed)
        if self.perturb:
            rng = np.random.default_rng(self.seed)
            x = np.mod(x + self.perturb / self.n * rng.uniform(-1, 1, x.shape), 1.0)
        N = x.shape[0]
        m = np.full(N, 1.0 / N)
        rho = np.ones(N)
        return InitialConditions(dom, x, np.zeros_like(x), m, _h_guess(m, rho, self.dim), np.ones(N), self.gamma, rho=rho)

@register("square")
@dataclass(frozen=True)
class Square(Scene):
    """The square test (Saitoh & Makino 2013; Hopkins 2015): a dense square (``rho_in``,
    side 1/2) in pressure equilibrium (``p0`` everywhere) with gas of density 1 in the
    periodic unit box, at rest or moving with ``velocity`` (diagonal: (v, v)). Equal
    masses: the square's lattice is ``sqrt(rho_in)`` times finer (``rho_in`` 4: twice),
    ``n`` counting the outer gas per unit length. The exact solution is the initial state
    carried with the flow: any pressure blip at the contact and any rounding of the
    square are the method's errors (standard SPH's spurious surface tension).
    ``offset`` translates the whole set-up by ``(offset, offset)`` in the periodic box: a
    symmetry, so a translated run differs from the untranslated one by round-off alone."""

    n: int = 32
    rho_in: float = 4.0
    p0: float = 2.5
    gamma: float = 5.0 / 3.0
    velocity: float = 0.0
    offset: float = 0.0
    t_end: float = 2.0
    dim: int = 2
    shocks = False

    def __post_init__(self):
        k = math.sqrt(self.rho_in)
        if not (self.rho_in >= 1 and abs(k - round(k)) < 1e-12):
            raise ValueError(f"rho_in must be a square number >= 1 (equal masses on lattices), got {self.rho_in}")
        if self.n < 8 or self.n % 4:
            raise ValueError(f"n must be a multiple of 4 and at least 8, got {self.n}")
        if self.dim != 2:
            raise ValueError("the square test is 2-D")

    @property
    def n_inner(self) -> int:
        """The square's particle count (numbered first: ids ``1..n_inner``)."""
        return (round(math.sqrt(self.rho_in)) * self.n // 2) ** 2

    def inside(self, x, t):
        """Whether points are inside the square carried to time ``t`` (periodic)."""
        shift = np.mod(np.asarray(x, float) - self.velocity * t - self.offset, 1.0)
        return np.all((shift >= 0.25) & (shift < 0.75), axis=1)

    def initial_conditions(self):
        dom = Domain((0.0, 0.0), (1.0, 1.0), ("periodic", "periodic"))
        outer = _lattice([self.n] * 2, dom.lower, dom.upper)
        outer = outer[~np.all((outer >= 0.25) & (outer < 0.75), axis=1)]
        side = math.isqrt(self.n_inner)
        inner = _lattice([side] * 2, (0.25, 0.25), (0.75, 0.75))
        x = np.concatenate([inner, outer])
        if self.offset:
            x = np.mod(x + self.offset, 1.0)
        N = x.shape[0]
        m = np.full(N, 1.0 / self.n**2)
        rho = np.where(self.inside(x, 0.0), self.rho_in, 1.0)
        v = np.full_like(x, self.velocity)
        return InitialConditions(dom, x, v, m, _h_guess(m, rho, 2), self.p0 / rho**self.gamma, self.gamma, rho=rho)

@register("kh")
@dataclass(frozen=True)
class KelvinHelmholtz(Scene):
    """The smooth Kelvin-Helmholtz set-up of McNally, Lyra & Passy (2012) (see
    :mod:`analytic.kelvin_helmholtz`): the periodic unit square, density 1 and 2 in
    shear layers smoothed over ``L``, uniform pressure, ``v_y = amplitude sin(4 pi x)``.
    The smooth profile is sampled on an equally spaced lattice (or glass) with masses
    ``rho(y_i) / n^2`` (equal masses would need a lattice stretched by 2 in y across each
    layer). Judged in the linear phase: the seeded mode's amplitude ``M(t)`` (McNally et
    al.'s measure) against the linear theory's, and its growth rate. The comparison gives
    ``v_x`` against the initial shear profile along y (the flow's departure from it)."""

    n: int = 64
    t_end: float = 1.5
    amplitude: float = 0.01
    L: float = 0.025
    gamma: float = 5.0 / 3.0
    lattice: str = "cubic"
    dim: int = 2
    shocks = True

    def __post_init__(self):
        _check_common(self)
        if self.dim != 2:
            raise ValueError("the Kelvin-Helmholtz test is 2-D")
        if self.n % 4:
            raise ValueError(f"n must be a multiple of 4 (the layers at y = 1/4, 3/4 between lattice rows), got {self.n}")
        if not 0 < self.amplitude < 0.1:
            raise ValueError(f"amplitude must be in (0, 0.1) (a linear seed), got {self.amplitude}")
        self.exact()  # checks L

    def exact(self):
        from analytic import kelvin_helmholtz as _kh

        return _kh.KelvinHelmholtz(L=self.L, gamma=self.gamma, amplitude=self.amplitude)

    def initial_conditions(self):
        dom = Domain((0.0, 0.0), (1.0, 1.0), ("periodic", "periodic"))
        x = _positions(self.lattice, self.n, 2, dom.lower, dom.upper)
        sol = self.exact()
        rho = sol.density(x[:, 1])
        m = rho / x.shape[0]
        v = np.stack([sol.velocity(x[:, 1]), self.amplitude * np.sin(sol.k * x[:, 0])], axis=-1)
        return InitialConditions(dom, x, v, m, _h_guess(m, rho, 2), sol.p0 / rho**self.gamma, self.gamma, rho=rho)

def end_time(scene) -> float:
    return float(getattr(scene, "end_time", None) or scene.t_end)


@register("ic")
@dataclass(frozen=True)
class FromFile(Scene):
    """Initial conditions read from an HDF5 file in SWIFT's (or GADGET's) layout, as
    ``sphverify ic`` writes them and ``sphverify run --ic`` runs them: ``PartType0``
    ``Coordinates``, ``Velocities``, ``Masses``, ``InternalEnergy``, ``SmoothingLength``
    (SWIFT's h: the support radius is ``h_factor`` times it, by default the cubic spline's
    ``Kernel gamma``) and, when present, ``Density`` (the set-up's density, which the
    entropy is taken of); the box from
    ``Header/BoxSize``, periodic or open (``periodic``). No exact solution: the problem
    that wrote the file judges the run."""

    path: str = ""
    dim: int = 1
    n: int = 4  # unused: the particles come from the file
    gamma: float = 5.0 / 3.0
    t_end: float = 1.0
    periodic: bool = True
    h_factor: float | None = None
    viscous: bool = True  # whether the problem has shocks (the solver's viscosity is on)

    @property
    def shocks(self):
        return self.viscous

    def initial_conditions(self):
        import h5py

        from .physics.kernels import get_kernel

        try:
            with h5py.File(self.path, "r") as f:
                g = f["PartType0"]
                x = np.asarray(g["Coordinates"][...], float)[:, : self.dim]
                v = np.asarray(g["Velocities"][...], float)[:, : self.dim]
                m = np.asarray(g["Masses"][...], float)
                u = np.asarray(g["InternalEnergy"][...], float)
                h = np.asarray(g["SmoothingLength"][...], float)
                rho = np.asarray(g["Density"][...], float) if "Density" in g else None
                box = np.broadcast_to(np.asarray(f["Header"].attrs["BoxSize"], float).ravel(), (3,))[: self.dim]
        except (OSError, KeyError) as exc:
            raise ValueError(f"{self.path}: not an initial-conditions file in SWIFT's layout ({exc})") from None
        factor = self.h_factor if self.h_factor is not None else float(get_kernel("cubic", self.dim).swift_gamma)
        kind = ("periodic" if self.periodic else "open",) * self.dim
        dom = Domain((0.0,) * self.dim, tuple(float(b) for b in box), kind)
        if rho is None:
            raise ValueError(f"{self.path}: has no PartType0/Density (the set-up's density, which sphverify ic "
                             "writes): the entropy of the internal energies cannot be formed")
        A = (self.gamma - 1.0) * u / rho ** (self.gamma - 1.0)
        return InitialConditions(dom, x, v, m, h * factor, A, self.gamma, rho=rho)
