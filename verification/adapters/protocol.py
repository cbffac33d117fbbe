"""The adapter protocol: how any SPH code is plugged into the verification checks.

An adapter is an object with

* ``name`` (str), ``kernel`` (one of :data:`reference.physics.kernels.KERNELS`, for the
  variational check, or None), ``h_to_support`` (the code's support radius over its
  ``h``; 1 if it returns support radii) and ``eta`` (its ``h = eta (m/rho)^(1/nu)`` in
  the code's own ``h``, or None);
* ``derivatives(x, v, m, A, h, box, *, gamma, viscous) -> Derivatives`` where

  - ``x``, ``v``: positions and velocities, shape (N, dim);
  - ``m``, ``A``, ``h``: masses, entropic functions ``A = P / rho^gamma``, and first
    guesses of the smoothing lengths (code convention), shape (N,);
  - ``box``: None for an open domain, else the periodic box lengths, shape (dim,),
    with positions in ``[0, box)``;
  - ``viscous``: whether artificial viscosity is included;

  returning densities ``rho``, smoothing lengths ``h`` (code convention),
  accelerations ``a`` (N, dim) and the time derivatives ``du_dt`` of the specific
  internal energy (adiabatic plus viscous part) and ``dA_dt`` of the entropic function;
  optionally ``v_sig`` (N,), each particle's largest signal speed, which the harness's
  time-step uses when given.

Optional parts:

* ``formulations``: a tuple naming the formulations the code offers (``"entropy"``,
  ``"energy"``); with ``"energy"``, ``derivatives(..., formulation="energy")`` receives
  the specific internal energies ``u`` in place of ``A`` (the code computes pressures
  from ``u``). Codes without it are called without the keyword (entropy).
* ``step(x, v, m, A, h, box, *, gamma, viscous, t, dt_max) -> StepResult``: one time
  step of the code's own integrator and time-step choice, of length ``dt <= dt_max``,
  from the state given; returns the new ``x, v, A, h, rho`` and the ``dt`` taken. With
  it, ``sphverify suite --adapter`` runs the problems under the code's own time
  integration; without it, under the harness's kick-drift-kick driver
  (:mod:`.driver`). ``cfl`` (float) declares the code's Courant factor for the time-step
  property.

:class:`ReferenceCode` is the reference solver behind this protocol. Whatever an
adapter returns is checked by :func:`call_derivatives` (shapes, finiteness); a code
that raises or returns garbage fails with :class:`AdapterError` and a one-line message.
"""
from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["SPHCode", "Derivatives", "StepResult", "ReferenceCode", "ReferenceNumba", "ReferenceStepper",
           "ReferenceIndividual", "load_adapter", "call_derivatives", "call_step", "AdapterError"]


class AdapterError(RuntimeError):
    """An adapter that raised, or returned something that is not a valid result."""


@dataclass
class Derivatives:
    rho: np.ndarray
    h: np.ndarray
    a: np.ndarray
    du_dt: np.ndarray
    dA_dt: np.ndarray
    v_sig: np.ndarray | None = None


@dataclass
class StepResult:
    x: np.ndarray
    v: np.ndarray
    A: np.ndarray
    h: np.ndarray
    rho: np.ndarray
    dt: float


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def call_derivatives(code, x, v, m, Q, h, box, *, gamma, viscous, formulation="entropy") -> Derivatives:
    """``code.derivatives`` with its result checked: every field present, of the right
    shape, finite. Raises :class:`AdapterError` (one line naming the code) otherwise."""
    name = getattr(code, "name", type(code).__name__)
    kw = {"gamma": gamma, "viscous": viscous}
    if formulation != "entropy":
        kw["formulation"] = formulation
    try:
        d = code.derivatives(x, v, m, Q, h, box, **kw)
    except Exception as exc:  # the adapter's own failure, reported as that code failing
        raise AdapterError(f"{name}: derivatives() raised {_one_line(exc)}") from None
    if d is None:
        raise AdapterError(f"{name}: derivatives() returned None")
    n, dim = np.shape(x)
    shapes = {"rho": (n,), "h": (n,), "a": (n, dim), "du_dt": (n,), "dA_dt": (n,)}
    out = {}
    for key, shape in shapes.items():
        val = getattr(d, key, None)
        if val is None:
            raise AdapterError(f"{name}: derivatives() returned no {key}")
        try:
            arr = np.asarray(val, dtype=float)
        except (TypeError, ValueError):
            raise AdapterError(f"{name}: derivatives() returned a non-numeric {key}") from None
        if arr.shape != shape:
            raise AdapterError(f"{name}: derivatives() returned {key} of shape {arr.shape}, expected {shape}")
        if not np.all(np.isfinite(arr)):
            raise AdapterError(f"{name}: derivatives() returned non-finite values in {key}")
        out[key] = arr
    v_sig = getattr(d, "v_sig", None)
    if v_sig is not None:
        v_sig = np.asarray(v_sig, dtype=float)
        if v_sig.shape != (n,) or not np.all(np.isfinite(v_sig)):
            v_sig = None
    return Derivatives(v_sig=v_sig, **out)


def call_step(code, x, v, m, Q, h, box, *, gamma, viscous, t, dt_max, formulation="entropy") -> StepResult:
    """``code.step`` with its result checked: ``x``, ``v``, ``A``, ``h``, ``rho`` of the
    right shapes and finite, ``rho > 0``, and ``0 < dt <= dt_max``. Raises
    :class:`AdapterError` (one line naming the code) otherwise."""
    name = getattr(code, "name", type(code).__name__)
    kw = {"gamma": gamma, "viscous": viscous, "t": t, "dt_max": dt_max}
    if formulation != "entropy":
        kw["formulation"] = formulation
    try:
        out = code.step(x, v, m, Q, h, box, **kw)
    except Exception as exc:
        raise AdapterError(f"{name}: step() raised {_one_line(exc)}") from None
    n, dim = np.shape(x)
    shapes = {"x": (n, dim), "v": (n, dim), "A": (n,), "h": (n,), "rho": (n,)}
    got = {}
    for key, shape in shapes.items():
        try:
            arr = np.asarray(getattr(out, key, None), dtype=float)
        except (TypeError, ValueError):
            raise AdapterError(f"{name}: step() returned a non-numeric {key}") from None
        if arr.shape != shape or not np.all(np.isfinite(arr)):
            raise AdapterError(f"{name}: step() returned {key} of shape {arr.shape} (expected {shape}) or not finite")
        got[key] = arr
    dt = getattr(out, "dt", None)
    if not (isinstance(dt, (int, float, np.floating)) and 0 < float(dt) <= float(dt_max) * (1 + 1e-12)):
        raise AdapterError(f"{name}: step() returned dt = {dt!r} (must be in (0, {dt_max:.6g}])")
    if not np.all(got["rho"] > 0):
        raise AdapterError(f"{name}: step() returned non-positive densities")
    return StepResult(dt=float(dt), **got)


@runtime_checkable
class SPHCode(Protocol):
    name: str
    kernel: str | None
    h_to_support: float
    eta: float | None

    def derivatives(self, x, v, m, A, h, box, *, gamma, viscous) -> Derivatives:
        ...


class ReferenceCode:
    """The reference solver as an :class:`SPHCode` (``h`` is the support radius); its
    NumPy pair sums by default, ``backend="numba"`` for the compiled ones (which the
    harness then checks as it checks any code: ``ReferenceNumba`` below)."""

    h_to_support = 1.0

    formulations = ("entropy", "energy")

    def __init__(self, kernel="cubic", eta=None, viscosity="monaghan97", switch="none", h_tolerance=1e-12,
                 grad_h=True, antisymmetric=True, fault=None, backend="numpy"):
        from reference.physics.kernels import get_kernel

        self.kernel = kernel  # what the adapter declares (a broken variant may declare none)
        self._kernel = kernel
        self.eta = eta
        self.viscosity = viscosity
        self.switch = switch
        self.h_tolerance = h_tolerance
        self.grad_h = grad_h
        self.antisymmetric = antisymmetric
        self.fault = fault
        self.backend = backend
        self.name = f"reference[{kernel}]" if backend == "numpy" else f"reference[{kernel}, {backend}]"
        get_kernel(kernel, 1)  # validates the name

    def effective_eta(self, dim):
        from reference.physics.kernels import get_kernel

        return get_kernel(self._kernel, dim).eta if self.eta is None else self.eta

    def _simulation(self, x, v, m, A, h, box, gamma, viscous, formulation, **config):
        from reference.pairs.domain import Domain
        from reference.simulation import Config, Simulation
        from reference.physics.viscosity import Viscosity

        x = np.asarray(x, float)
        dim = x.shape[1]
        if box is None:
            lo = x.min(axis=0) - 1.0
            hi = x.max(axis=0) + 1.0
            dom = Domain(tuple(lo), tuple(hi), ("open",) * dim)
        else:
            dom = Domain((0.0,) * dim, tuple(float(b) for b in box), ("periodic",) * dim)
        cfg = Config(kernel=self._kernel, eta=self.eta, h_tolerance=self.h_tolerance, formulation=formulation,
                     viscosity=Viscosity(form=self.viscosity, switch=self.switch) if viscous else None,
                     grad_h=self.grad_h, antisymmetric=self.antisymmetric, fault=self.fault, backend=self.backend,
                     **config)
        state = {"A": A} if formulation == "entropy" else {"u": A}  # the energy formulation is given u
        return Simulation(dom, x, v, m, h, gamma, cfg, **state)

    def derivatives(self, x, v, m, A, h, box, *, gamma, viscous, formulation="entropy"):
        sim = self._simulation(x, v, m, A, h, box, gamma, viscous, formulation)
        s, d = sim.state, sim.derivs
        return Derivatives(rho=s.rho, h=s.h, a=d.a, du_dt=d.du_dt, dA_dt=d.dA_dt, v_sig=d.v_sig)


STEP_FAULTS = (None, "sound_speed_step", "first_order")


class ReferenceStepper(ReferenceCode):
    """The reference with its own time integration behind ``step`` (global steps: one
    kick-drift-kick of ``min(cfl H / v_sig, dt_max)``; individual steps: the whole
    interval ``dt_max`` on the power-of-two timeline with the limiter), so the integration
    properties judge the reference's integrator as any code's. ``cfl`` is declared in the
    protocol's convention, ``dt <= cfl H_i / v_sig,i`` with ``H`` the support radius.
    ``step_fault`` seeds a negative control: ``sound_speed_step`` (the step from the sound
    speed alone, ``cfl H / c``: about twice the declared Courant step) or ``first_order``
    (kick then drift with the old acceleration, symplectic Euler)."""

    def __init__(self, timesteps="global", cfl=0.25, step_fault=None, **kw):
        super().__init__(**kw)
        if timesteps not in ("global", "individual"):
            raise ValueError(f"timesteps must be 'global' or 'individual', got {timesteps!r}")
        if step_fault not in STEP_FAULTS:
            raise ValueError(f"unknown step fault {step_fault!r}")
        self.timesteps, self.cfl, self.step_fault = timesteps, float(cfl), step_fault
        self.name += f" with its {timesteps} steps" + (f" (broken: {step_fault})" if step_fault else "")

    def step(self, x, v, m, A, h, box, *, gamma, viscous, t, dt_max, formulation="entropy"):
        sim = self._simulation(x, v, m, A, h, box, gamma, viscous, formulation, cfl=self.cfl,
                               timesteps=self.timesteps)
        sim.state.t = float(t)
        if self.timesteps == "individual":
            if not math.isfinite(dt_max):
                raise ValueError("individual steps advance a whole interval: dt_max must be finite")
            sim.run(float(t) + float(dt_max))
            dt = float(dt_max)
        elif self.step_fault == "first_order":
            s, d = sim.state, sim.derivs
            dt = min(sim.timestep(), float(dt_max))
            s.v = s.v + dt * d.a
            s.x = s.x + dt * s.v
            if formulation == "energy":
                s.u = s.u + dt * d.du_dt
            if sim.domain.any_periodic:
                sim.domain.wrap(s.x)
            sim.evaluate(s)
        else:
            own = (self.cfl * float(np.min(sim.state.h / sim.state.c)) if self.step_fault == "sound_speed_step"
                   else sim.timestep())
            dt = min(own, float(dt_max))
            sim.step(dt)
        s = sim.state
        Q = s.u if formulation == "energy" else s.A
        return StepResult(x=s.x, v=s.v, A=Q, h=s.h, rho=s.rho, dt=dt)


def ReferenceIndividual(**kw):
    """The reference with individual time steps behind ``step`` (a whole interval a call)."""
    code = ReferenceStepper(timesteps="individual", **kw)
    code.individual_steps = True
    return code


def ReferenceNumba(**kw):
    """The reference's compiled backend as an adapter:
    ``sphverify properties --adapter verification.adapters.protocol:ReferenceNumba``."""
    return ReferenceCode(backend="numba", **kw)


def load_adapter(spec: str):
    """``module:object`` -> the adapter (an instance, or a class/factory called with no
    arguments). The current folder is searched first, as pytest finds conftest files,
    so ``mycode_adapter:MyCode`` works from the folder holding ``mycode_adapter.py``.
    Raises ValueError with one clear line when it cannot be loaded."""
    import os
    import sys
    from typing import Protocol

    if not isinstance(spec, str) or spec.count(":") != 1 or not all(spec.partition(":")[::2]):
        raise ValueError(f"adapter must be given as module:object, got {spec!r}")
    mod_name, _, attr = spec.partition(":")
    cwd = os.getcwd()
    if cwd not in sys.path and "" not in sys.path:
        sys.path.insert(0, cwd)
    try:
        mod = importlib.import_module(mod_name)
    except ImportError as exc:
        raise ValueError(f"cannot import adapter module {mod_name!r}: {exc}") from None
    except BaseException as exc:  # a syntax error or an exception raised by the module itself
        if isinstance(exc, KeyboardInterrupt):
            raise
        raise ValueError(f"adapter module {mod_name!r} failed at import: {_one_line(exc)}") from None
    try:
        obj = getattr(mod, attr)
    except AttributeError:
        raise ValueError(f"module {mod_name!r} has no {attr!r}") from None
    if isinstance(obj, type) and (obj is SPHCode or (issubclass(obj, Protocol) and getattr(obj, "_is_protocol", False))):
        raise ValueError(f"{spec} is a Protocol class (an interface), not an adapter: give a class that implements it")
    if isinstance(obj, type) or (callable(obj) and not hasattr(obj, "derivatives")):
        try:
            obj = obj()
        except Exception as exc:
            raise ValueError(f"{spec}: creating the adapter failed: {_one_line(exc)}") from None
    if obj is None or not callable(getattr(obj, "derivatives", None)):
        raise ValueError(f"{spec} has no derivatives() method: it does not follow verification.adapter.SPHCode")
    for attr_name, default in (("name", spec), ("kernel", None), ("h_to_support", 1.0), ("eta", None)):
        if not hasattr(obj, attr_name):
            try:
                setattr(obj, attr_name, default)
            except (AttributeError, TypeError):
                pass
    if not isinstance(getattr(obj, "name", None), str):
        try:
            obj.name = spec
        except (AttributeError, TypeError):
            pass
    k = getattr(obj, "h_to_support", 1.0)
    if not (isinstance(k, (int, float)) and math.isfinite(k) and k > 0):
        raise ValueError(f"{spec}: h_to_support must be a positive number, got {k!r}")
    return obj
