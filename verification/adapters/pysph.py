"""PySPH behind the adapter protocol: its gas-dynamics scheme evaluated once on given arrays.

PySPH (Ramachandran et al. 2021) compiles its SPH equations and can evaluate them on any
particle arrays with ``pysph.tools.sph_evaluator.SPHEvaluator``: exactly what an adapter
needs. This adapter runs PySPH's ``GasDScheme`` with ``adaptive_h_scheme="mpm"`` (the
grad-h scheme of Price & Monaghan with Morris-Monaghan viscosity and Price's artificial
conductivity, ``pysph.sph.gas_dynamics.basic``), as its ``sod_shocktube`` example does.

Conventions (PySPH's, converted by the protocol's attributes):

* kernel: PySPH's ``CubicSpline`` (M4), support radius ``2 h``: ``h_to_support = 2``;
* smoothing length: ``h = k (m / rho)^(1/dim)`` with PySPH's ``kernel_factor`` ``k`` (1.2
  in its examples) iterated to ``htol`` (1e-10 here; PySPH's default 1e-3 would limit
  every round-off property to 1e-3): ``eta = k`` in PySPH's ``h``;
* thermodynamics: PySPH evolves the specific internal energy ``e``. Given the entropic
  function ``A`` the adapter first computes the density, then ``e = A rho^(gamma-1) /
  (gamma-1)``; ``du_dt`` is PySPH's ``ae``; ``dA_dt = (gamma-1) rho^(1-gamma) (ae -
  ae_ideal)``, where ``ae_ideal`` is PySPH's ``ae`` with viscosity and conduction off (the
  adiabatic part), so ``dA_dt`` is exactly zero without viscosity;
* viscosity on: PySPH's defaults ``alpha1 = 1``, ``alpha2 = 0.1`` (conduction), ``beta =
  2``, set in the particles' ``alpha1``/``alpha2`` arrays, which MPM's accelerations read
  (a first version set only the scheme's ``alpha1_min``: no viscosity at all, which the
  suite's Sod convergence and the ``viscosity_acts`` property exposed); off: zero;
* periodic boxes through PySPH's ``DomainManager`` (``periodic_in_x/y/z``), with the
  scheme's ghost-property update (``has_ghosts``); open domains have no ghosts.

PySPH is optional (``pip install "sphverify[pysph]"``; see docs/tutorials/adapter.md for the recipe that
builds it on Python 3.11). Use it as any adapter::

    sphverify properties --adapter verification.adapters.pysph:PySPHGasD
    sphverify suite --adapter verification.adapters.pysph:PySPHGasD --problems sod
"""
from __future__ import annotations

import numpy as np

from .protocol import Derivatives

__all__ = ["PySPHGasD"]


class PySPHGasD:
    """PySPH's ``GasDScheme`` (MPM) as an :class:`~verification.adapters.protocol.SPHCode`."""

    kernel = "cubic"
    h_to_support = 2.0
    formulations = ("entropy", "energy")

    def __init__(self, kernel_factor=1.2, htol=1e-10, alpha1=1.0, alpha2=0.1, beta=2.0, max_iterations=500):
        try:
            import pysph  # noqa: F401
        except ImportError:
            raise ImportError("PySPH is not installed: see docs/tutorials/adapter.md for the recipe "
                              "(pip install --no-build-isolation pysph after cyarray)") from None
        self.eta = float(kernel_factor)
        self.htol = float(htol)
        self.alpha = (float(alpha1), float(alpha2), float(beta))
        self.max_iterations = int(max_iterations)
        self.name = f"pysph[gasd-mpm, k={self.eta:g}]"
        self._evaluators = {}
        self._groups = {}

    # -- PySPH objects ------------------------------------------------------------
    def _scheme(self, dim, periodic, viscous):
        from pysph.sph.scheme import GasDScheme

        a1, a2, beta = self.alpha if viscous else (0.0, 0.0, 0.0)
        return GasDScheme(["fluid"], [], dim=dim, gamma=1.4, kernel_factor=self.eta, alpha1=a1, alpha2=a2,
                          beta=beta, adaptive_h_scheme="mpm", density_iteration_tolerance=self.htol,
                          max_density_iterations=self.max_iterations, has_ghosts=periodic)

    def _equations(self, stage, dim, periodic, viscous):
        """PySPH's equation groups for a stage, built once: PySPH names each group from a
        global counter and compiles per name, so new groups would mean a new compile."""
        key = (stage, dim, periodic, viscous)
        if key not in self._groups:
            groups = self._scheme(dim, periodic, viscous).get_equations()
            # [density iteration, IdealGasEOS, walls (empty), ghost properties (periodic), MPM
            # accelerations]; the EOS is applied here instead (it is p = (gamma-1) rho e,
            # cs = sqrt(gamma p / rho)), so gamma is not compiled into the forces
            self._groups[key] = groups[:1] if stage == "density" else groups[3:]
        return self._groups[key]

    def _evaluator(self, stage, pa, dim, box, viscous):
        """A compiled evaluator for a stage, reused with new arrays."""
        from pysph.base.kernels import CubicSpline
        from pysph.base.nnps import DomainManager
        from pysph.tools.sph_evaluator import SPHEvaluator

        key = (stage, dim, None if box is None else tuple(float(b) for b in box), viscous)
        ev = self._evaluators.get(key)
        if ev is None:
            dm = None
            if box is not None:
                lim = {}
                for k, axis in enumerate("xyz"[:dim]):
                    lim[f"{axis}min"], lim[f"{axis}max"] = 0.0, float(box[k])
                    lim[f"periodic_in_{axis}"] = True
                dm = DomainManager(**lim)
            eqs = self._equations(stage, dim, box is not None, viscous)
            ev = SPHEvaluator([pa], eqs, dim=dim, kernel=CubicSpline(dim=dim), domain_manager=dm)
            self._evaluators[key] = ev
        else:
            ev.update_particle_arrays([pa])
        return ev

    def _array(self, x, v, m, h, dim):
        from pysph.base.utils import get_particle_array

        cols = {axis: np.ascontiguousarray(x[:, k]) for k, axis in enumerate("xyz"[:dim])}
        cols.update({axis: np.ascontiguousarray(v[:, k]) for k, axis in enumerate("uvw"[:dim])})
        pa = get_particle_array(name="fluid", m=np.array(m, float), h=np.array(h, float),
                                rho=np.ones(len(m)), e=np.ones(len(m)), **cols)
        self._scheme(dim, False, False).setup_properties([pa])
        pa.h0[:] = np.array(h, float)
        return pa

    # -- the protocol -------------------------------------------------------------
    def derivatives(self, x, v, m, A, h, box, *, gamma, viscous, formulation="entropy"):
        x, v = np.asarray(x, float), np.asarray(v, float)
        n, dim = x.shape
        gamma = float(gamma)
        pa = self._array(x, v, m, h, dim)
        real = slice(0, n)
        # 1. density and smoothing length (PySPH's iteration)
        self._evaluator("density", pa, dim, box, False).evaluate(0.0, 0.0)
        idx = np.array(pa.orig_idx[real])  # array position -> index in the arrays given
        rho = np.empty(n)
        rho[idx] = pa.rho[real]
        hh = np.empty(n)
        hh[idx] = pa.h[real]
        Q = np.asarray(A, float)
        e = Q * rho ** (gamma - 1.0) / (gamma - 1.0) if formulation == "entropy" else Q
        # 2. equation of state, then the accelerations with the viscous terms and without
        results = {}
        a1, a2, _ = self.alpha
        for visc in ((True, False) if viscous else (False,)):
            # MPM reads its viscosity and conduction coefficients from the particles'
            # alpha1 and alpha2 (its alpha*_min only bound their time evolution)
            pa.alpha1[:] = a1 if visc else 0.0
            pa.alpha2[:] = a2 if visc else 0.0
            pa.e[real] = e[idx]
            pa.p[real] = (gamma - 1.0) * pa.rho[real] * pa.e[real]
            pa.cs[real] = np.sqrt(gamma * pa.p[real] / pa.rho[real])
            ev = self._evaluator("forces", pa, dim, box, visc)
            ev.update()
            ev.evaluate(0.0, 0.0)
            acc = np.empty((n, dim))
            for k, axis in enumerate(("au", "av", "aw")[:dim]):
                acc[idx, k] = pa.get(axis)[real]
            ae = np.empty(n)
            ae[idx] = pa.ae[real]
            results[visc] = (acc, ae)
        acc, ae = results[viscous]
        if viscous:
            dA = (gamma - 1.0) * rho ** (1.0 - gamma) * (ae - results[False][1])
        else:
            dA = np.zeros(n)
        return Derivatives(rho=rho, h=hh, a=acc, du_dt=ae, dA_dt=dA)


def PySPHGasDNoConduction(**kw):
    """The same scheme without its artificial conductivity (``alpha2 = 0``): separates
    what the conduction term does (it moves heat between particles whatever their
    approach, so entropy may fall locally) from what the viscosity does."""
    code = PySPHGasD(alpha2=0.0, **kw)
    code.name = f"pysph[gasd-mpm, k={code.eta:g}, no conduction]"
    return code


def PySPHGasDLatticeExact(**kw):
    """``kernel_factor = 1.0`` (support 2 spacings), where M4's SPH density of a uniform 1-D
    lattice is exact. PySPH's example value 1.2 (support 2.4) biases it by 1.8e-3, a floor
    no resolution removes: it caps the sound-wave convergence (amplitude 1e-6)."""
    code = PySPHGasD(kernel_factor=1.0, **kw)
    code.name = "pysph[gasd-mpm, k=1]"
    return code
