"""A clear, vectorised NumPy reference implementation of grad-h SPH.

It implements ``physics.md`` equation by equation, in three layers, each importing only
those below it:

- :mod:`.physics`: the local laws (kernels, equation of state, artificial viscosity);
- :mod:`.pairs`: domains and boundaries, neighbour pairs, the pair sums' reductions;
- here: density and smoothing length (:mod:`.density`), equations of motion
  (:mod:`.forces`), time integration (:mod:`.simulation`; individual steps in
  :mod:`.timebins`), scenes (:mod:`.scenes`), runs (:mod:`.runner`) and SWIFT-layout
  snapshots (:mod:`.snapshots`). :mod:`.dense` is the O(N^2) all-pairs oracle the fast
  path is tested against, and :mod:`.fast` the same pair sums compiled with numba.

It imports :mod:`analytic` (the scenes' exact solutions) and nothing of
:mod:`verification`, which may import it.
"""

__version__ = "0.1.0"  # the distribution's version (pyproject.toml reads it here)
