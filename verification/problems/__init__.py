"""The standard problems, one module per family, and their registry.

A new problem is one module: a :class:`~verification.problems.base.Problem` subclass
decorated with :func:`~verification.problems.base.register` (and, where it needs one, its
scene: a :class:`reference.scenes.Scene` registered with :func:`reference.scenes.register`).
A module in this folder is found and imported by itself; a module elsewhere is named in
the environment variable ``SPHVERIFY_PROBLEMS`` (comma-separated module names on the
path), so that a user's problem needs no edit of sphverify. The suite, the verdicts, the
report, ``check``, ``converge``, ``ic``, ``run``, the stress studies and the docs' table
read it from :data:`REGISTRY` and are not modified (docs/explanation/problems.md, "Add a
problem"; ``tests/problems/test_throwaway_problem.py`` registers a throwaway one).

What lives here: the problems (``sod``, ``sedov``, ...), their base (``base``: the
:class:`Problem` contract and the checks made at registration), what several share
(``shared``: configurations and bands; ``figures``: the plots of its rows that the report
draws; the monitors several take of a run are ``checks.measures``). What may import it: ``codes``, ``studies`` and
``commands``; it imports ``checks``, ``readers``, ``adapters``, ``output`` (for its
plots), the reference solver and the exact solutions, never an engine.
"""
from __future__ import annotations

import importlib
import os
import pkgutil

from verification.problems.base import REGISTRY, Problem, RunSpec, register, spec, unregister

# the families, in the report's order (registration order), then any other module here,
# then the user's (SPHVERIFY_PROBLEMS)
from verification.problems import sod, sedov, noh, gresho, soundwave, uniform, square, kh  # noqa: E402,F401

_NOT_PROBLEMS = {"base", "shared", "figures"}


def _import_the_others():
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name not in _NOT_PROBLEMS and not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}")
    for name in filter(None, (m.strip() for m in os.environ.get("SPHVERIFY_PROBLEMS", "").split(","))):
        try:
            importlib.import_module(name)
        except Exception as exc:  # the user's module: its error is theirs to fix, in one line
            raise ProblemModuleError(f"SPHVERIFY_PROBLEMS names {name!r}, which cannot be imported: "
                                     f"{type(exc).__name__}: {exc}") from None


class ProblemModuleError(ImportError):
    """A problem module named in ``SPHVERIFY_PROBLEMS`` that does not import or register."""


_import_the_others()

__all__ = ["REGISTRY", "Problem", "RunSpec", "register", "spec", "unregister", "get", "names", "families",
           "resolve", "stress_cases"]


def stress_cases(study: str, full: bool = False) -> list:
    """``[(label, scene name, scene parameters)]`` of a stress study's cases, as the
    problems that provide them declare them (``Problem.stress``), in registry order."""
    out = []
    for p in REGISTRY.values():
        cases = dict(p.stress.get(study, {}))
        if full:
            cases.update(p.stress_full.get(study, {}))
        out += [(label, p.scene, dict(params)) for label, params in cases.items()]
    return out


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
