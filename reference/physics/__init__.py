"""The local laws, each a function of one particle or one pair and nothing of the list:
the smoothing kernels (:mod:`.kernels`), the ideal-gas equation of state (:mod:`.eos`) and
the artificial viscosity with its switches (:mod:`.viscosity`). They import nothing of the
rest of :mod:`reference`."""
