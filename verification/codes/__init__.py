"""Compiled SPH codes as first-class citizens of the suite: their initial conditions in
SWIFT's and GADGET's layouts (:mod:`.ic`), their descriptions and runs (:mod:`.external`:
a code's precision, CFL convention, domains, placeholders, variants and stated causes),
and the shipped descriptions (``sphverify.toml``: the reference itself, for CI;
``swift.toml``, ``phantom.toml``, ``gadget4.toml``, ``gizmo.toml``).

It imports ``readers``, ``output``, the reference solver and, for a problem's own
outputs, ``problems``; ``studies`` and ``commands`` may import it.
"""
