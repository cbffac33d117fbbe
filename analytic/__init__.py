"""Exact solutions that SPH runs are measured against.

One module per solution: :mod:`analytic.riemann` (shock tubes), :mod:`analytic.sedov`
(point blast), :mod:`analytic.noh` (implosion), :mod:`analytic.gresho` (vortex),
:mod:`analytic.soundwave` (linear acoustics) and :mod:`analytic.kelvin_helmholtz` (the
linear theory of the shear layers' growth). It imports nothing of sphverify; the reference
solver's scenes and every layer of :mod:`verification` may import it.
"""
