"""Properties SPH claims (physics.md sec. 5), checked by hypothesis on any adapter.

Strategies (:func:`systems`) draw particle systems: jittered lattices (so a minimum
spacing holds) in periodic or open boxes, 1-3 dimensions, with masses differing up to
10x, noisy velocities carrying rotation, shear and (open boxes) expansion, and entropic
functions (or internal energies in the energy formulation). Each property is a plain function ``prop(code, system) ->
Outcome`` so pytest, the CLI and reports call the same code:

one evaluation of the derivatives (inviscid and viscous)
    * ``momentum``: ``|sum m_i a_i| <= tol sum |m_i a_i|`` (round-off, tol 1e-12)
    * ``angular_momentum`` (open boxes, 2-D/3-D): ``sum m_i r_i x a_i`` likewise
    * ``energy``: ``sum m_i v_i . a_i + sum m_i du_i/dt = 0`` likewise
    * ``galilean``, ``rotation``, ``translation``, ``permutation``: accelerations
      transform as they must (relative 1e-8 of max ``|a|``)
    * ``positive_density``: all densities finite and positive
    * ``entropy``: ``dA/dt = 0`` without viscosity, ``>= 0`` with it and equal to the
      EOS's ``(gamma-1) rho^(1-gamma)`` times the viscous heating (tol 1e-10)
    * ``no_viscosity_without_approach``: no viscous force or heating in a pure expansion
      or a rigid rotation (round-off)
    * ``viscosity_acts``: viscosity asked for heats a uniform compression (and its force
      does negative work)
    * ``switch``: a declared Balsara switch is off in shear and on in compression
    * ``signal_speed``: a returned ``v_sig`` is Monaghan's ``max_j (c_i + c_j)`` with
      ``c = sqrt(gamma P / rho)`` from the EOS where no pair approaches (tol 1e-9)
the time integration (a kick-drift-kick driver around ``derivatives``)
    * ``energy_convergence``: the energy error falls at second order in the step
    * ``reversibility``: run, flip velocities, run back: positions return to 1e-10
      (entropy formulation); the return error falls as dt^3 (energy formulation)
the code's own time integration (adapters with ``step``; not applicable otherwise)
    * ``step_energy_convergence``, ``step_reversibility``: the two above through ``step``
    * ``step_timestep``: every step within the declared ``cfl H / v_sig`` with ``v_sig``
      recomputed from the EOS (at gamma 1.4, 5/3 and 2), and stable there

:func:`check_all` runs them with hypothesis; a failure reports the smallest failing
system hypothesis finds (``hypothesis.find`` shrinks it).
"""
from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np
from hypothesis import HealthCheck, Phase, find, settings
from hypothesis import strategies as st
from hypothesis.errors import NoSuchExample

from verification.adapters.protocol import AdapterError, call_derivatives, call_step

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
    formulation: str = "entropy"   # with "energy", A holds specific internal energies u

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
    # largest mass over smallest: up to 10, but 4 in the small periodic 3-D boxes, where a
    # heavy particle's smoothing length would otherwise pass half the box (8 per side)
    ratio = draw(st.floats(1.0, 4.0 if (periodic and dim == 3) else 10.0))
    m = np.exp(rng.uniform(0.0, math.log(ratio), N)) / N
    v_scale = draw(st.floats(0.0, 2.0))
    v = v_scale * rng.normal(size=x.shape)
    # organised flow on top of the noise: in an open domain rotation, shear and expansion
    # about the centre; in a periodic box a periodic (sinusoidal) shear and rotation
    omega, shear, expansion = (draw(st.floats(-2.0, 2.0)) for _ in range(3))
    d = x - 0.5
    if periodic:
        expansion = 0.0
        if dim >= 2:
            v[:, 0] += shear * np.sin(2 * np.pi * x[:, 1]) - omega * np.sin(2 * np.pi * d[:, 1]) / (2 * np.pi)
            v[:, 1] += omega * np.sin(2 * np.pi * d[:, 0]) / (2 * np.pi)
    else:
        if dim >= 2:
            v[:, 0] += -omega * d[:, 1] + shear * d[:, 1]
            v[:, 1] += omega * d[:, 0]
        v += expansion * d
    A = draw(st.floats(0.2, 2.0)) * (1.0 + 0.5 * rng.uniform(-1, 1, N))
    gamma = draw(st.sampled_from([5.0 / 3.0, 1.4, 2.0]))
    h = 2.0 * (1.0 / N) ** (1.0 / dim) * np.ones(N)
    return System(x, v, m, A, h, box, gamma, viscous,
                  note=f"lattice {n_side}^{dim}, jitter {jitter:.3f} spacings, seed {seed}, mass ratio <= {ratio:.3g}, "
                       f"rotation {omega:.3g}, shear {shear:.3g}, expansion {expansion:.3g}")


@dataclass
class Outcome:
    ok: bool
    value: float
    tolerance: float
    message: str = ""


def _derivs(code, s: System, x=None, v=None, perm=None, viscous=None, Q=None):
    x = s.x if x is None else x
    v = s.v if v is None else v
    m, A, h = s.m, (s.A if Q is None else Q), s.h
    if perm is not None:
        m, A, h = m[perm], A[perm], h[perm]
    return call_derivatives(code, x, v, m, A, h, s.box, gamma=s.gamma,
                            viscous=s.viscous if viscous is None else viscous, formulation=s.formulation)


def _with_and_without_viscosity(code, s: System, v=None):
    """The viscous and the inviscid evaluation of the same state (their differences are
    the viscous force and heating)."""
    return _derivs(code, s, v=v, viscous=True), _derivs(code, s, v=v, viscous=False)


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


def prop_entropy(code, s):
    """Entropy: ``dA/dt = 0`` for every particle without viscosity (A is constant on an
    inviscid flow); with viscosity ``dA/dt >= 0`` (viscosity only raises entropy) and
    ``dA/dt = (gamma-1)/rho^(gamma-1) du_visc/dt`` (the EOS), ``du_visc`` the difference
    of the two evaluations' ``du/dt``."""
    vis, inv = _with_and_without_viscosity(code, s)
    g = s.gamma
    conv = (g - 1.0) / inv.rho ** (g - 1.0)
    scale = float(np.max(np.abs(conv * inv.du_dt))) + float(np.max(np.abs(conv * vis.du_dt))) + 1e-300
    leak = float(np.max(np.abs(inv.dA_dt))) / scale
    negative = float(np.max(np.maximum(-vis.dA_dt, 0.0))) / scale
    mismatch = float(np.max(np.abs(vis.dA_dt - conv * (vis.du_dt - inv.du_dt)))) / scale
    value = max(leak, negative, mismatch)
    worst = ["inviscid dA/dt != 0", "viscous dA/dt < 0", "dA/dt != (gamma-1) rho^(1-gamma) du_visc/dt"][
        int(np.argmax([leak, negative, mismatch]))]
    return Outcome(value <= 1e-10, value, 1e-10, f"entropy ({worst}): max violation / max |(gamma-1) rho^(1-gamma) du/dt|")


def _flow_lattice(s, n2=12, n3=7):
    """A jittered open lattice big enough for an interior (the switch and expansion
    checks), drawn from the system's seed and jitter, with its masses' spread."""
    dim = s.dim
    k = {1: 24, 2: n2, 3: n3}[dim]
    rng = np.random.default_rng(zlib.crc32(s.note.encode()))
    g = (np.arange(k) + 0.5) / k
    x = np.stack(np.meshgrid(*[g] * dim, indexing="ij"), -1).reshape(-1, dim)
    x = x + 0.15 / k * rng.uniform(-1, 1, x.shape)
    N = x.shape[0]
    ratio = s.m.max() / s.m.min()
    m = np.exp(rng.uniform(0.0, math.log(ratio), N)) / N
    A = np.full(N, float(np.mean(s.A)))
    h = 2.0 * (1.0 / N) ** (1.0 / dim) * np.ones(N)
    inner = np.all(np.abs(x - 0.5) <= 0.5 - 2.5 / k, axis=1)
    return System(x, np.zeros_like(x), m, A, h, None, s.gamma, True, s.note + f", flow lattice {k}^{dim}",
                  s.formulation), inner


def _subsonic_rate(s):
    rho = float(np.sum(s.m))
    c = math.sqrt(s.gamma * float(np.mean(s.A)) * rho ** (s.gamma - 1.0))
    return 0.3 * c  # velocity differences across the unit box at Mach 0.3


def prop_no_viscosity_without_approach(code, s):
    """No viscous force or heating where no pair approaches: a pure expansion
    ``v = H (x - c)`` and (2-D/3-D) a rigid rotation ``v = Omega x (x - c)``, where every
    pair recedes or keeps its distance: viscous and inviscid evaluations agree."""
    f, _ = _flow_lattice(s)
    d = f.x - 0.5
    H = _subsonic_rate(f)
    flows = [("expansion", H * d)]
    if f.dim >= 2:
        rot = np.zeros_like(d)
        rot[:, 0], rot[:, 1] = -H * d[:, 1], H * d[:, 0]
        flows.append(("rotation", rot))
    value, what = 0.0, ""
    for name, v in flows:
        vis, inv = _with_and_without_viscosity(code, f, v)
        da = float(np.max(np.abs(vis.a - inv.a))) / max(float(np.max(np.abs(inv.a))), 1e-300)
        du = float(np.max(np.abs(vis.du_dt - inv.du_dt))) / max(float(np.max(np.abs(inv.du_dt))), 1e-300)
        dA = float(np.max(np.abs(vis.dA_dt)))
        conv = (f.gamma - 1.0) / inv.rho ** (f.gamma - 1.0)
        dA /= max(float(np.max(np.abs(conv * inv.du_dt))), 1e-300)
        worst = max(da, du, dA)
        if worst >= value:
            value, what = worst, name
    return Outcome(value <= 1e-12, value, 1e-12, f"viscous minus inviscid a, du/dt, dA/dt in a {what} "
                                                 "(relative to the inviscid magnitudes)")


def prop_viscosity_acts(code, s):
    """Viscosity asked for does something: in a uniform compression ``v = -H (x - c)``
    (every pair approaches) the viscous evaluation heats the gas, ``sum m (du/dt_visc -
    du/dt_inviscid) > 0``, by more than round-off of the inviscid heating, and the viscous
    force does negative work. A code (or adapter) whose viscosity is switched off while
    it reports it on passes every other property; this one fails it."""
    f, _ = _flow_lattice(s)
    H = _subsonic_rate(f)
    v = -H * (f.x - 0.5)
    vis, inv = _with_and_without_viscosity(code, f, v)
    heat = float(np.sum(f.m * (vis.du_dt - inv.du_dt)))
    work = float(np.sum(f.m * np.einsum("nd,nd->n", v, vis.a - inv.a)))
    scale = max(float(np.sum(f.m * np.abs(inv.du_dt))), 1e-300)
    value = min(heat, -work) / scale
    return Outcome(value > 1e-6, value, 1e-6, "viscous heating (and minus the viscous work) in a compression, "
                                              "relative to the inviscid heating (must exceed)")


def prop_switch(code, s):
    """A declared instantaneous viscosity switch (``code.switch == "balsara"``) is off in
    pure shear and on in pure compression: the viscous heating of the lattice's interior
    in a shear ``v_x = S (y - c_y)`` is at most 0.1 of that in a compression
    ``v = -S (x - c)`` of the same velocity gradient. Not applicable in 1-D or to codes
    declaring no such switch (a time-dependent switch, Cullen & Dehnen's or Morris &
    Monaghan's, has no state in one evaluation; the suite's runs test those)."""
    if getattr(code, "switch", None) not in ("balsara",) or s.dim == 1:
        return Outcome(True, 0.0, 0.1, "not applicable (no instantaneous switch declared, or 1-D)")
    f, inner = _flow_lattice(s)
    d = f.x - 0.5
    S = _subsonic_rate(f)
    shear = np.zeros_like(d)
    shear[:, 0] = S * d[:, 1]
    heat = {}
    for name, v in (("shear", shear), ("compression", -S * d)):
        vis, inv = _with_and_without_viscosity(code, f, v)
        heat[name] = float(np.sum((f.m * (vis.du_dt - inv.du_dt))[inner]))
    if not heat["compression"] > 0:
        return Outcome(False, math.inf, 0.1, f"no viscous heating in pure compression ({heat['compression']:.3e}): "
                                             "the switch is off where it must be on")
    value = abs(heat["shear"]) / heat["compression"]
    return Outcome(value <= 0.1, value, 0.1, "viscous heating in shear / in compression (switch off in shear)")


SIGNAL_TOL = 1e-9


def _sound_speeds(s: System, d):
    """``c = sqrt(gamma P / rho)`` from the code's density and the equation of state."""
    rho = np.asarray(d.rho, float)
    P = (s.gamma - 1.0) * rho * s.A if s.formulation == "energy" else s.A * rho**s.gamma
    return np.sqrt(s.gamma * P / rho)


def _signal_bracket(code, s: System, d, c):
    """The least and the largest ``max_j (c_i + c_j)`` a code may mean by its signal speed
    at rest: over the gather neighbours (``r_ij < H_i``) and over the symmetric ones
    (``r_ij < max(H_i, H_j)``, the particle itself allowed), ``H`` the support radius."""
    from scipy.spatial import cKDTree

    H = np.asarray(d.h, float) * float(getattr(code, "h_to_support", 1.0) or 1.0)
    box = None if s.box is None else np.asarray(s.box, float)
    x = s.x if box is None else np.mod(s.x, box)
    pairs = cKDTree(x, boxsize=box).query_pairs(float(H.max()) * (1 + 1e-12), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    dx = x[i] - x[j]
    if box is not None:
        dx -= box * np.round(dx / box)
    r = np.sqrt(np.einsum("pd,pd->p", dx, dx))
    vs = c[i] + c[j]
    lower, upper = c.copy(), 2.0 * c
    for a, b in ((i, j), (j, i)):
        gather = r < H[a]
        np.maximum.at(lower, a[gather], vs[gather])
        sym = r < np.maximum(H[a], H[b])
        np.maximum.at(upper, a[sym], vs[sym])
    return lower, upper


def prop_signal_speed(code, s):
    """The signal speed a code returns (``v_sig``, when it returns one) is the equation of
    state's, to round-off, where no pair approaches or recedes (the gas moving as one
    body): Monaghan's ``v_sig,i = max_j (c_i + c_j)`` over the neighbours, ``c = sqrt(gamma
    P / rho)`` from the code's own density. Checked on the system itself (the neighbour set
    bracketed between gather and symmetric, see :func:`_signal_bracket`) and on a uniform
    periodic lattice of one entropy, where every ``v_sig`` must be ``2 c`` exactly. A sound
    speed taken with another adiabatic index (in the time step and the viscosity) is off
    by ``sqrt(gamma'/gamma)``: caught. Not applicable to a code that returns no ``v_sig``."""
    worst, where = 0.0, ""
    k = {1: 16, 2: 10, 3: 8}[s.dim]
    g = (np.arange(k) + 0.5) / k
    lattice_x = np.stack(np.meshgrid(*[g] * s.dim, indexing="ij"), -1).reshape(-1, s.dim)
    N = lattice_x.shape[0]
    lattice = System(lattice_x, np.zeros_like(lattice_x), np.full(N, 1.0 / N), np.full(N, float(np.mean(s.A))),
                     np.full(N, 2.0 / k), np.ones(s.dim), s.gamma, s.viscous, s.note + f", uniform lattice {k}^{s.dim}",
                     s.formulation)
    for name, sys_ in (("the system", s), ("a uniform lattice", lattice)):
        v = np.broadcast_to(sys_.v.mean(axis=0), sys_.v.shape).copy()  # a rigid translation
        d = _derivs(code, sys_, v=v)
        if d.v_sig is None:
            return Outcome(True, 0.0, SIGNAL_TOL, "not applicable (the code returns no v_sig)")
        c = _sound_speeds(sys_, d)
        lower, upper = _signal_bracket(code, sys_, d, c)
        vsig = np.asarray(d.v_sig, float)
        dev = float(np.max(np.maximum(lower - vsig, vsig - upper) / upper))
        if dev >= worst:
            worst, where = dev, name
    return Outcome(worst <= SIGNAL_TOL, max(worst, 0.0), SIGNAL_TOL,
                   f"v_sig outside max_j (c_i + c_j) from the EOS, relative, in {where} moving as one body")


PROPERTIES = {
    "momentum": prop_momentum,
    "angular_momentum": prop_angular_momentum,
    "energy": prop_energy,
    "galilean": prop_galilean,
    "rotation": prop_rotation,
    "translation": prop_translation,
    "permutation": prop_permutation,
    "positive_density": prop_positive_density,
    "entropy": prop_entropy,
    "no_viscosity_without_approach": prop_no_viscosity_without_approach,
    "viscosity_acts": prop_viscosity_acts,
    "switch": prop_switch,
    "signal_speed": prop_signal_speed,
}


# -- time integration -------------------------------------------------------------------
def _internal(s, d, Q):
    """Specific internal energy from the integrated variable (A, or u itself)."""
    return Q if s.formulation == "energy" else Q * d.rho ** (s.gamma - 1.0) / (s.gamma - 1.0)


def _energy(code, s, x, v, A):
    d = _derivs(code, s, x=x, v=v, viscous=False)
    return 0.5 * np.sum(s.m[:, None] * v * v) + np.sum(s.m * _internal(s, d, A)), d


def kdk(code, s, dt, steps, x=None, v=None, energies=None, Q=None, return_Q=False):
    """Kick-drift-kick with fixed ``dt`` around ``code.derivatives`` (inviscid: A fixed).
    With a list ``energies``, the total energy after each step is appended to it. ``Q``
    starts the thermal variable elsewhere than ``s.A`` (a reversed run starts from the
    forward run's end); ``return_Q`` returns it too."""
    x = s.x.copy() if x is None else x.copy()
    v = s.v.copy() if v is None else v.copy()
    Q = s.A.copy() if Q is None else Q.copy()  # A (entropy formulation, constant without viscosity) or u (energy)
    energy_form = s.formulation == "energy"
    d = _derivs(code, s, x=x, v=v, viscous=False, Q=Q)
    for _ in range(steps):
        v += 0.5 * dt * d.a
        Q_half = Q + 0.5 * dt * d.du_dt if energy_form else Q
        x += dt * v
        if s.box is not None:
            x = np.mod(x, s.box)
        Q_pred = Q_half + 0.5 * dt * d.du_dt if energy_form else Q
        d = call_derivatives(code, x, v + 0.5 * dt * d.a, s.m, Q_pred, s.h, s.box, gamma=s.gamma, viscous=False,
                             formulation=s.formulation)
        v += 0.5 * dt * d.a
        if energy_form:
            Q = Q_half + 0.5 * dt * d.du_dt
        if energies is not None:
            energies.append(0.5 * np.sum(s.m[:, None] * v * v) + np.sum(s.m * _internal(s, d, Q)))
    return (x, v, Q) if return_Q else (x, v)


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
    return System(s.x, s.v * scale, s.m, s.A, s.h, s.box, s.gamma, False, s.note + f", v scaled by {scale:.3g}",
                  s.formulation)


def _stepped(code, s, dt, steps, x=None, v=None, energies=None, Q=None, return_Q=False):
    """:func:`kdk`'s counterpart through the code's own ``step``: ``steps`` calls with
    ``dt_max = dt`` (inviscid), the total energy after each appended to ``energies``.
    Raises :class:`_OwnStepShorter` when the code takes a shorter step than ``dt``."""
    x = s.x.copy() if x is None else x.copy()
    v = s.v.copy() if v is None else v.copy()
    Q = s.A.copy() if Q is None else Q.copy()
    h, t = s.h.copy(), 0.0
    for _ in range(steps):
        out = call_step(code, x, v, s.m, Q, h, s.box, gamma=s.gamma, viscous=False, t=t, dt_max=dt,
                        formulation=s.formulation)
        if out.dt < dt * (1 - 1e-9):
            raise _OwnStepShorter(out.dt)
        x, v, Q, h, t = out.x, out.v, out.A, out.h, t + out.dt
        if energies is not None:
            energies.append(0.5 * np.sum(s.m[:, None] * v * v) + np.sum(s.m * _internal(s, out, Q)))
    return (x, v, Q) if return_Q else (x, v)


class _OwnStepShorter(Exception):
    """The code's own step was shorter than the ``dt_max`` a property needs to bind."""


def _has_step(code) -> bool:
    return callable(getattr(code, "step", None))


def _own_step(code, s, integrate) -> float:
    """Half the code's own first step from ``s``, in sound-crossing times of a spacing (so a
    ladder of steps below it binds as the state evolves), or infinity under the harness's
    driver and for a code whose ``step`` advances whole intervals of individual steps."""
    if integrate is not _stepped or getattr(code, "individual_steps", False):
        return math.inf
    out = call_step(code, s.x, s.v, s.m, s.A, s.h, s.box, gamma=s.gamma, viscous=False, t=0.0, dt_max=math.inf,
                    formulation=s.formulation)
    return 0.5 * out.dt / _sound_time(s)


def _energy_order(code, s, integrate):
    """The largest energy error over a run of two sound-crossing times of a spacing
    (subsonic), with 16, 32 and 64 steps: the fitted order must be >= 1.7 (leapfrog: 2,
    e.g. Springel 2005 sec. 3; the band of the suite's ``*_dt`` rows)."""
    s = _subsonic(s)
    T = min(2.0, 16 * _own_step(code, s, integrate)) * _sound_time(s)
    E0, _ = _energy(code, s, s.x, s.v, s.A)
    steps_list = (16, 32, 64)
    errs = []
    for steps in steps_list:
        E = []
        try:
            integrate(code, s, T / steps, steps, energies=E)
        except _OwnStepShorter as exc:
            return Outcome(True, 2.0, 1.7, f"not applicable: the code's own step ({exc.args[0]:.3g}) is below "
                                            f"the {T / steps:.3g} the ladder needs")
        errs.append(float(np.max(np.abs(np.array(E) - E0))) / abs(E0))
    if errs[-1] < 1e-13:  # at round-off already
        return Outcome(True, 2.0, 1.7, f"errors {errs} at round-off")
    order = -np.polyfit(np.log(steps_list), np.log(np.maximum(errs, 1e-300)), 1)[0]
    return Outcome(order >= 1.7, float(order), 1.7,
                   "energy-error order in dt (max |dE|/E with 16, 32, 64 steps: "
                   + ", ".join(f"{e:.2e}" for e in errs) + ")")


def prop_energy_convergence(code, s):
    """:func:`_energy_order` with the harness's kick-drift-kick around ``derivatives``."""
    return _energy_order(code, s, kdk)


def prop_step_energy_convergence(code, s):
    """:func:`_energy_order` with the code's own ``step`` (``dt_max`` set to the ladder's
    step, which must bind): a code whose integrator is first order (a kick and a drift with
    the old acceleration, say) fails. Not applicable to a code without ``step``."""
    if not _has_step(code):
        return Outcome(True, 2.0, 1.7, "not applicable (the code has no step())")
    return _energy_order(code, s, _stepped)


def _return_error(code, s, integrate):
    """Integrate forward, flip the velocities, integrate back: the start is recovered.
    Entropy formulation without viscosity: the forces depend on positions (and A, fixed)
    alone and kick-drift-kick is exactly reversible, so to round-off. Energy formulation:
    ``du/dt`` depends on the velocities, which the drift's derivative evaluation only
    predicts, so the scheme is reversible to O(dt^3) per unit time, not exactly: the
    property is then that the return error falls at that order (measured 3.0) when dt
    is halved; a code irreversible at lower order (say an energy update out of step with
    the kicks) fails it."""
    s = _subsonic(s)
    dx = (1.0 / s.x.shape[0]) ** (1.0 / s.dim)

    def back_error(dt, steps):
        x1, v1, Q1 = integrate(code, s, dt, steps, return_Q=True)
        x2, _ = integrate(code, s, dt, steps, x=x1, v=-v1, Q=Q1)  # back from where the forward run ended
        d = x2 - s.x
        if s.box is not None:
            d -= s.box * np.rint(d / s.box)
        return float(np.abs(d).max() / dx)

    dt = min(0.2, _own_step(code, s, integrate)) * _sound_time(s)
    try:
        e1 = back_error(dt, 10)
        if s.formulation != "energy":
            return Outcome(e1 <= 1e-10, e1, 1e-10, "max |x_back - x_start| / spacing")
        e2 = back_error(0.5 * dt, 20)
    except _OwnStepShorter as exc:
        return Outcome(True, 0.0, 1e-10, f"not applicable: the code's own step ({exc.args[0]:.3g}) is below {dt:.3g}")
    if e1 <= 1e-10:
        return Outcome(True, e1, 1e-10, "max |x_back - x_start| / spacing")
    order = math.log2(e1 / max(e2, 1e-300))
    return Outcome(order >= 2.5, order, 2.5, "order of the return error in dt (energy formulation; 3 expected)")


def prop_reversibility(code, s):
    """:func:`_return_error` with the harness's kick-drift-kick."""
    return _return_error(code, s, kdk)


def prop_step_reversibility(code, s):
    """:func:`_return_error` with the code's own ``step``. Not applicable without one, or
    to individual time steps (``individual_steps = True``), which are not time-symmetric:
    each step's bin is chosen from the state at its start, so the run back takes other
    steps than the run forth (the reference's return error: ~1e-3 of a spacing)."""
    if not _has_step(code) or getattr(code, "individual_steps", False):
        return Outcome(True, 0.0, 1e-10, "not applicable (no step(), or individual steps: not time-symmetric)")
    return _return_error(code, s, _stepped)


STABLE_ENERGY = 1e-2
STABLE_STEPS = 20
STABLE_MACH = 0.1  # slow enough that no inviscid particles cross in 20 steps


def prop_step_timestep(code, s):
    """The code's own time step is the Courant step it declares, and stable there: from a
    subsonic state, at each adiabatic index of 1.4, 5/3 and 2 (a sound speed of the wrong
    index shows at one of them), every step taken satisfies ``dt <= cfl H_i / v_sig,i``
    with ``H`` the support radius, ``cfl`` the code's declared ``cfl`` and ``v_sig,i =
    max_j (c_i + c_j)`` over the gather neighbours, recomputed by the harness from the
    code's densities and the EOS (``c = sqrt(gamma P / rho)``; an approaching pair only
    raises a code's ``v_sig``, so this is a lower bound and the bound on ``dt`` an upper
    one); and over 20 steps with ``dt_max`` unbounded (Mach 0.1, a periodic box) the state stays finite and the
    energy error below 1e-2. Not applicable without ``step``, or to a code whose ``step``
    advances a whole interval of individual steps (``individual_steps = True``: the
    suite's limiter check judges those)."""
    if not _has_step(code) or getattr(code, "individual_steps", False):
        return Outcome(True, 0.0, 1.0, "not applicable (no step(), or one advancing a whole interval)")
    cfl = getattr(code, "cfl", None)
    k = float(getattr(code, "h_to_support", 1.0) or 1.0)
    worst, what = 0.0, ""
    for gamma in sorted({float(s.gamma), 1.4, 2.0}):
        sys_ = _subsonic(System(s.x, s.v, s.m, s.A, s.h, s.box, gamma, False, s.note, s.formulation), STABLE_MACH)
        x, v, Q, h, t = sys_.x.copy(), sys_.v.copy(), sys_.A.copy(), sys_.h.copy(), 0.0
        E0, _ = _energy(code, sys_, x, v, Q)
        for step in range(STABLE_STEPS):
            d = _derivs(code, sys_, x=x, v=v, Q=Q)
            if cfl is not None:
                at = System(x, v, sys_.m, Q, h, sys_.box, gamma, False, sys_.note, sys_.formulation)
                lower, _ = _signal_bracket(code, at, d, _sound_speeds(at, d))
                allowed = float(cfl) * float(np.min(np.asarray(d.h, float) * k / lower))
            out = call_step(code, x, v, sys_.m, Q, h, sys_.box, gamma=gamma, viscous=False, t=t, dt_max=math.inf,
                            formulation=sys_.formulation)
            if cfl is not None and out.dt / allowed - 1.0 > worst:
                worst, what = out.dt / allowed - 1.0, (f"step {step + 1} at gamma {gamma:.4g}: dt {out.dt:.4g} against "
                                                        f"cfl H / v_sig = {allowed:.4g}")
            x, v, Q, h, t = out.x, out.v, out.A, out.h, t + out.dt
        E = 0.5 * np.sum(sys_.m[:, None] * v * v) + np.sum(sys_.m * _internal(sys_, out, Q))
        drift = abs(E - E0) / abs(E0)
        if not drift <= STABLE_ENERGY:
            return Outcome(False, float(drift), STABLE_ENERGY,
                           f"unstable at its own step: energy error {drift:.3e} after {STABLE_STEPS} steps at gamma "
                           f"{gamma:.4g} (must stay below {STABLE_ENERGY:g})")
    if cfl is None:
        return Outcome(True, 0.0, 1e-9, f"stable over {STABLE_STEPS} steps (no cfl declared: the step not bounded)")
    return Outcome(worst <= 1e-9, worst, 1e-9, "dt / (cfl min H / v_sig) - 1 (the step beyond the declared Courant "
                                                 f"step; worst {what or 'none'})")


INTEGRATION_PROPERTIES = {"energy_convergence": prop_energy_convergence, "reversibility": prop_reversibility,
                          "step_energy_convergence": prop_step_energy_convergence,
                          "step_reversibility": prop_step_reversibility, "step_timestep": prop_step_timestep}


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


def formulations_of(code) -> tuple:
    """The formulations an adapter offers (entropy only unless it declares more)."""
    offered = getattr(code, "formulations", None) or ("entropy",)
    return tuple(f for f in ("entropy", "energy") if f in offered) or ("entropy",)


def check_property(code, name, dim, *, profile="ci", max_examples=None, periodic=None, viscous=None,
                   formulation="entropy"):
    """Run property ``name`` on ``code`` in ``dim`` dimensions under ``profile``.

    Returns a :class:`PropertyResult`; on failure it holds the smallest failing system
    hypothesis found and the measured value against the tolerance. A code that raises or
    returns an invalid result fails the property with its one-line error."""
    fn = PROPERTIES.get(name) or INTEGRATION_PROPERTIES.get(name)
    if fn is None:
        raise ValueError(f"unknown property {name!r}")
    opts = dict(PROFILES[profile])
    if max_examples is not None:
        opts["max_examples"] = int(max_examples)
    if name in INTEGRATION_PROPERTIES:
        opts["max_examples"] = max(1, opts["max_examples"] // 3)
        viscous = False
    if name == "angular_momentum":
        periodic = False  # conserved only in an open domain
    if name == "step_timestep":
        periodic = True  # an open system's edge expands at the sound speed: its h grows without bound
    base = systems(dim=dim, periodic=periodic, viscous=viscous)
    strategy = base.map(lambda sys_: _with_formulation(sys_, formulation))
    seen = {"n": 0, "worst": 0.0, "tol": None, "msg": "", "error": None}
    label = name if formulation == "entropy" else f"{name}[{formulation}]"

    def fails(s):
        seen["n"] += 1
        try:
            out = fn(code, s)
        except AdapterError as exc:
            seen["error"] = str(exc)
            return True
        seen["tol"], seen["msg"] = out.tolerance, out.message
        if out.message.startswith("order"):  # a rate: the worst is the lowest
            seen["worst"] = min(seen["worst"], out.value) if seen.get("rate") else out.value
            seen["rate"] = True
        elif name not in ("positive_density", "energy_convergence", "step_energy_convergence"):
            seen["worst"] = max(seen["worst"], out.value)
        return not out.ok

    try:
        bad = find(strategy, fails, settings=settings(**opts))
    except NoSuchExample:
        return PropertyResult(label, dim, True, seen["n"], seen["worst"], seen["tol"], None, seen["msg"])
    try:
        out = fn(code, bad)
    except AdapterError as exc:
        return PropertyResult(label, dim, False, seen["n"], None, None, bad.describe(), str(exc))
    return PropertyResult(label, dim, False, seen["n"], out.value, out.tolerance, bad.describe(),
                          f"{out.message} = {out.value:.3e} (tolerance {out.tolerance:.1e})")


def _with_formulation(s: System, formulation: str) -> System:
    s.formulation = formulation
    return s


def check_all(code, dims=(1, 2, 3), *, profile="ci", max_examples=None, names=None, progress=None, viscous=None,
              formulations=None):
    """Every property (or ``names``) in every dimension and formulation the code offers.
    ``viscous`` True/False fixes the viscosity of the per-evaluation properties (None:
    hypothesis draws both)."""
    names = list(names or (list(PROPERTIES) + list(INTEGRATION_PROPERTIES)))
    forms = formulations or formulations_of(code)
    results = []
    for dim in dims:
        for form in forms:
            for name in names:
                results.append(check_property(code, name, dim, profile=profile, max_examples=max_examples,
                                              viscous=viscous, formulation=form))
                if progress is not None:
                    progress(results[-1])
    return results
