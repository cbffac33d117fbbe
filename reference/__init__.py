"""A clear, vectorised NumPy reference implementation of grad-h SPH.

It implements ``physics.md`` equation by equation: kernels (:mod:`.kernels`), neighbour
pairs (:mod:`.neighbours`), density and smoothing length (:mod:`.density`), equations
of motion and artificial viscosity (:mod:`.forces`, :mod:`.viscosity`), time
integration (:mod:`.integrate`), boundaries (:mod:`.boundaries`), scenes
(:mod:`.scenes`) and SWIFT-layout snapshots (:mod:`.snapshots`). :mod:`.dense` is the
O(N^2) all-pairs oracle the fast path is tested against.
"""

__version__ = "0.1.0"  # the distribution's version (pyproject.toml reads it here)
