"""Properties SPH claims (physics.md sec. 5), checked by hypothesis on any adapter.

Strategies (:func:`systems`) draw particle systems: jittered lattices (so a minimum
spacing holds) in periodic or open boxes, 1-3 dimensions, with masses, velocities and
entropic functions. Each property is a plain function ``prop(code, system) ->
Outcome`` so pytest, the CLI and reports call the same code:

one evaluation of the derivatives (inviscid and viscous)
    * ``momentum``: ``|sum m_i a_i| <= tol sum |m_i a_i|`` (round-off, tol 1e-12)
    * ``angular_momentum`` (open boxes, 2-D/3-D): ``sum m_i r_i x a_i`` likewise
    * ``energy``: ``sum m_i v_i . a_i + sum m_i du_i/dt = 0`` likewise
    * ``galilean``, ``rotation``, ``translation``, ``permutation``: accelerations
      transform as they must (relative 1e-8 of max |a|)
    * ``positive_density``: all densities finite and positive
the time integration (a kick-drift-kick driver around ``derivatives``)
    * ``energy_convergence``: the energy error falls at second order in the step
    * ``reversibility``: run, flip velocities, run back: positions return to 1e-10

:func:`check_all` runs them with hypothesis; a failure reports the smallest failing
system hypothesis finds (``hypothesis.find`` shrinks it).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from hypothesis import HealthCheck, Phase, find, settings
from hypothesis import strategies as st
from hypothesis.errors import NoSuchExample

__all__ = ["System", "systems", "PROPERTIES", "INTEGRATION_PROPERTIES", "check_property", "check_all", "PROFILES"]

EPS = np.finfo(float).eps
ROUNDOFF = 1e-12
INVARIANCE = 1e-8

# bounded for CI (fixed seed, no deadline) and thorough for long runs
PROFILES = {
    "ci": dict(max_examples=6, derandomize=True, deadline=None, database=None,
               suppress_health_check=list(HealthCheck), phases=[Phase.generate, Phase.shrink]),
    "thorough": dict(max_examples=200, derandomize=False, deadline=None, database=None,
                     suppress_health_check=list(HealthCheck), phases=[Phase.generate, Phase.shrink]),
}

# lattice sides per dimension: periodic boxes need the kernel support below half the box
_SIDES = {(1, True): (8, 24), (1, False): (6, 16), (2, True): (8, 10), (2, False): (4, 7),
          (3, True): (8, 8), (3, False): (3, 4)}


@dataclass
class System:
    """x, v : (N, dim); m, A, h : (N,); box : (dim,) or None (open); gamma."""

    x: np.ndarray
    v: np.ndarray
    m: np.ndarray
    A: np.ndarray
    h: np.ndarray
    box: np.ndarray | None
    gamma: float
    viscous: bool = False
    note: str = ""

    @property
    def dim(self):
        return self.x.shape[1]

    def describe(self) -> str:
        kind = "open" if self.box is None else f"periodic box {self.box.tolist()}"
        return (f"{self.x.shape[0]} particles in {self.dim}-D, {kind}, gamma={self.gamma:.4g}, "
                f"viscous={self.viscous}, |v|max={np.abs(self.v).max():.3g}, {self.note}")


@st.composite
def systems(draw, dim=1, periodic=None, viscous=None):
    """A random particle system in ``dim`` dimensions (see module docstring)."""
    periodic = draw(st.booleans()) if periodic is None else periodic
    viscous = draw(st.booleans()) if viscous is None else viscous
    lo, hi = _SIDES[dim, bool(periodic)]
    n_side = draw(st.integers(lo, hi))
    jitter = draw(st.floats(0.0, 0.3))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    g = (np.arange(n_side) + 0.5) / n_side
    x = np.stack(np.meshgrid(*[g] * dim, indexing="ij"), -1).reshape(-1, dim)
    x = x + jitter / n_side * rng.uniform(-1.0, 1.0, x.shape)
    N = x.shape[0]
    box = np.ones(dim) if periodic else None
    if periodic:
        x = np.mod(x, 1.0)
    m_spread = draw(st.floats(0.0, 0.5))
    m = (1.0 + m_spread * rng.uniform(-1, 1, N)) / N
    v_scale = draw(st.floats(0.0, 2.0))
    v = v_scale * rng.normal(size=x.shape)
    A = draw(st.floats(0.2, 2.0)) * (1.0 + 0.5 * rng.uniform(-1, 1, N))
    gamma = draw(st.sampled_from([5.0 / 3.0, 1.4, 2.0]))
    h = 2.0 * (1.0 / N) ** (1.0 / dim) * np.ones(N)
    return System(x, v, m, A, h, box, gamma, viscous,
                  note=f"lattice {n_side}^{dim}, jitter {jitter:.3f} spacings, seed {seed}")


@dataclass
class Outcome:
    ok: bool
    value: float
    tolerance: float
    message: str = ""


def _derivs(code, s: System, x=None, v=None, perm=None):
    x = s.x if x is None else x
    v = s.v if v is None else v
    m, A, h = s.m, s.A, s.h
    if perm is not None:
        m, A, h = m[perm], A[perm], h[perm]
    return code.derivatives(x, v, m, A, h, s.box, gamma=s.gamma, viscous=s.viscous)


def prop_momentum(code, s):
    d = _derivs(code, s)
    ma = s.m[:, None] * d.a
    value = float(np.abs(ma.sum(0)).max() / max(np.abs(ma).sum(0).max(), 1e-300))
    return Outcome(value <= ROUNDOFF, value, ROUNDOFF, "|sum m a| / sum |m a|")


def prop_angular_momentum(code, s):
    if s.box is not None or s.dim == 1:
        return Outcome(True, 0.0, ROUNDOFF, "not applicable (periodic or 1-D)")
    d = _derivs(code, s)
    r = s.x - s.x.mean(0)
    ma = s.m[:, None] * d.a
    if s.dim == 2:
        torque = np.array([np.sum(r[:, 0] * ma[:, 1] - r[:, 1] * ma[:, 0])])
        scale = np.sum(np.abs(r[:, 0] * ma[:, 1]) + np.abs(r[:, 1] * ma[:, 0]))
    else:
        torque = np.cross(r, ma).sum(0)
        scale = np.abs(np.cross(np.abs(r), np.abs(ma))).sum()
    value = float(np.abs(torque).max() / max(scale, 1e-300))
    return Outcome(value <= ROUNDOFF, value, ROUNDOFF, "|sum m r x a| / sum |m r x a|")


def prop_energy(code, s):
    d = _derivs(code, s)
    work = s.m[:, None] * s.v * d.a
    heat = s.m * d.du_dt
    value = float(abs(work.sum() + heat.sum()) / max(np.abs(work).sum() + np.abs(heat).sum(), 1e-300))
    return Outcome(value <= ROUNDOFF, value, ROUNDOFF, "|sum m v.a + sum m du/dt| / sum of magnitudes")


def _compare(a, b, what):
    scale = max(np.abs(a).max(), 1e-300)
    value = float(np.abs(a - b).max() / scale)
    return Outcome(value <= INVARIANCE, value, INVARIANCE, f"max |a - a_{what}| / max |a|")


def prop_galilean(code, s):
    w = np.linspace(0.7, 1.3, s.dim) * 3.0
    return _compare(_derivs(code, s).a, _derivs(code, s, v=s.v + w).a, "boosted")


def _rotation(dim, periodic, angle):
    if dim == 1:
        return -np.eye(1)  # the reflection x -> -x
    if periodic:  # a quarter turn maps the box onto itself
        angle = math.pi / 2
    c, s_ = math.cos(angle), math.sin(angle)
    R = np.eye(dim)
    R[:2, :2] = [[c, -s_], [s_, c]]
    if dim == 3:
        R = R @ np.array([[1, 0, 0], [0, c, -s_], [0, s_, c]])
    return R


def prop_rotation(code, s):
    R = _rotation(s.dim, s.box is not None, 0.7)
    x = s.x @ R.T
    if s.box is not None:
        x = np.mod(x, s.box)
    a0 = _derivs(code, s).a @ R.T
    return _compare(a0, _derivs(code, s, x=x, v=s.v @ R.T).a, "rotated")


def prop_translation(code, s):
    shift = np.linspace(0.31, 0.17, s.dim)
    x = s.x + shift
    if s.box is not None:
        x = np.mod(x, s.box)
    return _compare(_derivs(code, s).a, _derivs(code, s, x=x).a, "translated")


def prop_permutation(code, s):
    perm = np.random.default_rng(1).permutation(s.x.shape[0])
    a0 = _derivs(code, s).a[perm]
    return _compare(a0, _derivs(code, s, x=s.x[perm], v=s.v[perm], perm=perm).a, "permuted")


def prop_positive_density(code, s):
    d = _derivs(code, s)
    ok = bool(np.all(np.isfinite(d.rho)) and np.all(d.rho > 0))
    return Outcome(ok, float(np.min(d.rho)), 0.0, "min density (must be > 0)")


PROPERTIES = {
    "momentum": prop_momentum,
    "angular_momentum": prop_angular_momentum,
    "energy": prop_energy,
    "galilean": prop_galilean,
    "rotation": prop_rotation,
    "translation": prop_translation,
    "permutation": prop_permutation,
    "positive_density": prop_positive_density,
}


# -- time integration -------------------------------------------------------------------
def _energy(code, s, x, v, A):
    d = code.derivatives(x, v, s.m, A, s.h, s.box, gamma=s.gamma, viscous=False)
    u = A * d.rho ** (s.gamma - 1.0) / (s.gamma - 1.0)
    return 0.5 * np.sum(s.m[:, None] * v * v) + np.sum(s.m * u), d


def kdk(code, s, dt, steps, x=None, v=None, energies=None):
    """Kick-drift-kick with fixed ``dt`` around ``code.derivatives`` (inviscid: A fixed).
    With a list ``energies``, the total energy after each step is appended to it."""
    x = s.x.copy() if x is None else x.copy()
    v = s.v.copy() if v is None else v.copy()
    d = code.derivatives(x, v, s.m, s.A, s.h, s.box, gamma=s.gamma, viscous=False)
    for _ in range(steps):
        v += 0.5 * dt * d.a
        x += dt * v
        if s.box is not None:
            x = np.mod(x, s.box)
        d = code.derivatives(x, v, s.m, s.A, s.h, s.box, gamma=s.gamma, viscous=False)
        v += 0.5 * dt * d.a
        if energies is not None:
            u = s.A * d.rho ** (s.gamma - 1.0) / (s.gamma - 1.0)
            energies.append(0.5 * np.sum(s.m[:, None] * v * v) + np.sum(s.m * u))
    return x, v


def _sound_time(s):
    rho = s.m.sum() / (np.prod(s.box) if s.box is not None else 1.0)
    c = math.sqrt(s.gamma * float(np.mean(s.A)) * rho ** (s.gamma - 1.0))
    dx = (1.0 / s.x.shape[0]) ** (1.0 / s.dim)
    return dx / (c + float(np.abs(s.v).max()))


def _subsonic(s, mach=0.3):
    """The same system with velocities scaled to at most Mach ``mach``: an inviscid run is
    only meaningful without shocks (supersonic collisions of particles would need one)."""
    rho = s.m.sum() / (np.prod(s.box) if s.box is not None else 1.0)
    c = math.sqrt(s.gamma * float(np.min(s.A)) * rho ** (s.gamma - 1.0))
    vmax = float(np.abs(s.v).max())
    scale = min(1.0, mach * c / vmax) if vmax > 0 else 1.0
    return System(s.x, s.v * scale, s.m, s.A, s.h, s.box, s.gamma, False, s.note + f", v scaled by {scale:.3g}")


def prop_energy_convergence(code, s):
    """The largest energy error over a run of two sound-crossing times of a spacing
    (subsonic), with 16, 32 and 64 steps: the fitted order must be >= 1.7 (leapfrog: 2)."""
    s = _subsonic(s)
    T = 2.0 * _sound_time(s)
    E0, _ = _energy(code, s, s.x, s.v, s.A)
    steps_list = (16, 32, 64)
    errs = []
    for steps in steps_list:
        E = []
        kdk(code, s, T / steps, steps, energies=E)
        errs.append(float(np.max(np.abs(np.array(E) - E0))) / abs(E0))
    if errs[-1] < 1e-13:  # at round-off already
        return Outcome(True, 2.0, 1.7, f"errors {errs} at round-off")
    order = -np.polyfit(np.log(steps_list), np.log(np.maximum(errs, 1e-300)), 1)[0]
    return Outcome(order >= 1.7, float(order), 1.7,
                   "energy-error order in dt (max |dE|/E with 16, 32, 64 steps: "
                   + ", ".join(f"{e:.2e}" for e in errs) + ")")


def prop_reversibility(code, s):
    s = _subsonic(s)
    dt = 0.2 * _sound_time(s)
    steps = 10
    x1, v1 = kdk(code, s, dt, steps)
    x2, v2 = kdk(code, s, dt, steps, x=x1, v=-v1)
    d = x2 - s.x
    if s.box is not None:
        d -= s.box * np.rint(d / s.box)
    dx = (1.0 / s.x.shape[0]) ** (1.0 / s.dim)
    value = float(np.abs(d).max() / dx)
    return Outcome(value <= 1e-10, value, 1e-10, "max |x_back - x_start| / spacing")


INTEGRATION_PROPERTIES = {"energy_convergence": prop_energy_convergence, "reversibility": prop_reversibility}


@dataclass
class PropertyResult:
    name: str
    dim: int
    passed: bool
    examples: int
    worst: float | None = None
    tolerance: float | None = None
    failing_example: str | None = None
    message: str = ""

    def as_dict(self):
        return dict(self.__dict__)


def check_property(code, name, dim, *, profile="ci", max_examples=None, periodic=None, viscous=None):
    """Run property ``name`` on ``code`` in ``dim`` dimensions under ``profile``.

    Returns a :class:`PropertyResult`; on failure it holds the smallest failing system
    hypothesis found and the measured value against the tolerance."""
    fn = PROPERTIES.get(name) or INTEGRATION_PROPERTIES.get(name)
    if fn is None:
        raise ValueError(f"unknown property {name!r}")
    opts = dict(PROFILES[profile])
    if max_examples is not None:
        opts["max_examples"] = int(max_examples)
    if name in INTEGRATION_PROPERTIES:
        opts["max_examples"] = max(1, opts["max_examples"] // 3)
        viscous = False
    strategy = systems(dim=dim, periodic=periodic, viscous=viscous)
    seen = {"n": 0, "worst": 0.0, "tol": None, "msg": ""}

    def fails(s):
        seen["n"] += 1
        out = fn(code, s)
        seen["tol"], seen["msg"] = out.tolerance, out.message
        if name != "positive_density" and name != "energy_convergence":
            seen["worst"] = max(seen["worst"], out.value)
        return not out.ok

    try:
        bad = find(strategy, fails, settings=settings(**opts))
    except NoSuchExample:
        return PropertyResult(name, dim, True, seen["n"], seen["worst"], seen["tol"], None, seen["msg"])
    out = fn(code, bad)
    return PropertyResult(name, dim, False, seen["n"], out.value, out.tolerance, bad.describe(),
                          f"{out.message} = {out.value:.3e} (tolerance {out.tolerance:.1e})")


def check_all(code, dims=(1, 2, 3), *, profile="ci", max_examples=None, names=None, progress=None):
    names = list(names or (list(PROPERTIES) + list(INTEGRATION_PROPERTIES)))
    results = []
    for dim in dims:
        for name in names:
            results.append(check_property(code, name, dim, profile=profile, max_examples=max_examples))
            if progress is not None:
                progress(results[-1])
    return results
