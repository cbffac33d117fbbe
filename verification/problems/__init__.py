"""The standard problems, one module per family, and their registry.

A new problem is one module here: a :class:`~verification.problems.base.Problem`
subclass decorated with :func:`~verification.problems.base.register`, imported below.
The suite, the verdicts, the report, ``check`` and ``converge`` read it from
:data:`REGISTRY` and are not modified (see docs/explanation/problems.md, "Add a problem").
"""
from __future__ import annotations

from verification.problems.base import REGISTRY, Problem, RunSpec, register, spec, unregister

# the families, in the report's order (registration order)
from verification.problems import sod, sedov, noh, gresho, soundwave, uniform, square, kh  # noqa: E402,F401

__all__ = ["REGISTRY", "Problem", "RunSpec", "register", "spec", "unregister", "get", "names", "families",
           "resolve"]


def names() -> list:
    """The registered problems' names, in the report's order."""
    return list(REGISTRY)


def families() -> list:
    """The families (``sod``, ``sedov``, ...), each also a name ``check`` and ``converge`` take."""
    return list(dict.fromkeys(p.family for p in REGISTRY.values()))


def get(name: str) -> Problem:
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown problem {name!r}; choose one of {', '.join(names())}") from None


def resolve(name: str, dim: int | None = None) -> Problem:
    """A problem by its name, or by its family's name: the family's problem set up in
    ``dim`` dimensions, else its first (every member of a family compares a snapshot of
    any dimension its physics allows)."""
    if name in REGISTRY:
        return REGISTRY[name]
    members = [p for p in REGISTRY.values() if p.family == name]
    if not members:
        raise ValueError(f"unknown problem {name!r}; choose one of {', '.join(families() + names())}")
    same = [p for p in members if p.dim == dim]
    return (same or members)[0]
