"""Checks usable on any SPH code, each a plain function returning a result object:
errors against exact solutions (``errors``; a problem's comparison of a snapshot,
``check``), conservation over a series of snapshots (``conservation``), the precision a
code computes in and its round-off bounds (``precision``), the parts and statuses of a
verdict (``verdict``), time-step checks (``timesteps``), thermodynamic and kernel
consistency (``consistency``), symbolic (sympy) and variational (mpmath) checks, and
hypothesis properties of an adapter's derivatives (``properties``), and the measures
several problems take of a run (``measures``: the zeroth-order error E0, monitors that
sample a quantity at fixed times without changing the steps).

It imports ``output``, ``readers``, ``adapters`` and the reference solver; ``problems``,
``codes``, ``studies`` and ``commands`` may import it. It names no problem.
"""
