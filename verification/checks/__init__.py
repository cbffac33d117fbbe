"""Checks usable on any SPH code: errors against exact solutions (``check``),
conservation over a series of snapshots, thermodynamic consistency of a snapshot,
symbolic (sympy) and variational (mpmath) checks, and hypothesis properties of an
adapter's derivatives. Each is a plain function returning a result object."""
