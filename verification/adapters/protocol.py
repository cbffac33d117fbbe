"""The adapter protocol: how any SPH code is plugged into the verification checks.

An adapter is an object with

* ``name`` (str), ``kernel`` (one of :data:`reference.kernels.KERNELS`, for the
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
  internal energy (adiabatic plus viscous part) and ``dA_dt`` of the entropic function.

:class:`ReferenceCode` is the reference solver behind this protocol. A code that
integrates in time itself may also offer ``step``; the integration properties use a
standard kick-drift-kick driver around ``derivatives`` instead, so they test the
derivatives every code has.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["SPHCode", "Derivatives", "ReferenceCode", "load_adapter"]


@dataclass
class Derivatives:
    rho: np.ndarray
    h: np.ndarray
    a: np.ndarray
    du_dt: np.ndarray
    dA_dt: np.ndarray


@runtime_checkable
class SPHCode(Protocol):
    name: str
    kernel: str | None
    h_to_support: float
    eta: float | None

    def derivatives(self, x, v, m, A, h, box, *, gamma, viscous) -> Derivatives:
        ...


class ReferenceCode:
    """The reference solver as an :class:`SPHCode` (``h`` is the support radius)."""

    h_to_support = 1.0

    def __init__(self, kernel="cubic", eta=None, viscosity="monaghan97", switch="none", h_tolerance=1e-12,
                 grad_h=True, antisymmetric=True):
        from reference.kernels import get_kernel

        self.kernel = kernel
        self.eta = eta
        self.viscosity = viscosity
        self.switch = switch
        self.h_tolerance = h_tolerance
        self.grad_h = grad_h
        self.antisymmetric = antisymmetric
        self.name = f"reference[{kernel}]"
        get_kernel(kernel, 1)  # validates the name

    def effective_eta(self, dim):
        from reference.kernels import get_kernel

        return get_kernel(self.kernel, dim).eta if self.eta is None else self.eta

    def derivatives(self, x, v, m, A, h, box, *, gamma, viscous):
        from reference.domain import Domain
        from reference.simulation import Config, Simulation
        from reference.viscosity import Viscosity

        x = np.asarray(x, float)
        dim = x.shape[1]
        if box is None:
            lo = x.min(axis=0) - 1.0
            hi = x.max(axis=0) + 1.0
            dom = Domain(tuple(lo), tuple(hi), ("open",) * dim)
        else:
            dom = Domain((0.0,) * dim, tuple(float(b) for b in box), ("periodic",) * dim)
        cfg = Config(kernel=self.kernel, eta=self.eta, h_tolerance=self.h_tolerance,
                     viscosity=Viscosity(form=self.viscosity, switch=self.switch) if viscous else None,
                     grad_h=self.grad_h, antisymmetric=self.antisymmetric)
        sim = Simulation(dom, x, v, m, h, gamma, cfg, A=A)
        s, d = sim.state, sim.derivs
        return Derivatives(rho=s.rho, h=s.h, a=d.a, du_dt=d.du_dt, dA_dt=d.dA_dt)


def load_adapter(spec: str):
    """``module:object`` -> the adapter (an instance, or a class/factory called with no
    arguments). Raises ValueError with a clear message when it cannot be loaded."""
    if ":" not in spec:
        raise ValueError(f"adapter must be given as module:object, got {spec!r}")
    mod_name, _, attr = spec.partition(":")
    try:
        mod = importlib.import_module(mod_name)
    except ImportError as exc:
        raise ValueError(f"cannot import adapter module {mod_name!r}: {exc}") from None
    try:
        obj = getattr(mod, attr)
    except AttributeError:
        raise ValueError(f"module {mod_name!r} has no {attr!r}") from None
    if isinstance(obj, type) or (callable(obj) and not hasattr(obj, "derivatives")):
        obj = obj()
    if not hasattr(obj, "derivatives"):
        raise ValueError(f"{spec} has no derivatives() method: it does not follow verification.adapter.SPHCode")
    for attr_name, default in (("name", spec), ("kernel", None), ("h_to_support", 1.0), ("eta", None)):
        if not hasattr(obj, attr_name):
            setattr(obj, attr_name, default)
    return obj
