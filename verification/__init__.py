"""Checks usable on any SPH code, grouped by role (imports run downwards): ``output``
(files, plots), ``readers`` (snapshots), ``adapters`` (the protocol, broken variants,
the driver), ``checks`` (exact-solution errors, conservation, symbolic, variational,
properties), ``studies`` (suite, converge, stress, report), ``commands`` and ``cli``."""
