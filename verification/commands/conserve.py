"""``sphverify conserve SNAPSHOT...``: conservation across a time series, for CI."""
from __future__ import annotations

import os

from verification.commands.args import UsageError, parse_floats, parse_number


def add_parser(sub):
    p = sub.add_parser("conserve", help="drift of mass, momentum, angular momentum and energy over snapshots")
    p.add_argument("snapshots", nargs="+")
    p.add_argument("--tol-mass", default="1e-12", help="relative mass drift allowed (default 1e-12)")
    p.add_argument("--tol-momentum", default="1e-10", help="momentum drift over sum m|v| allowed (default 1e-10)")
    p.add_argument("--tol-angular", default=None, help="angular-momentum drift allowed (default: report only)")
    p.add_argument("--tol-energy", default="1e-3", help="relative energy drift allowed (default 1e-3)")
    p.add_argument("--gamma", default=None, help="adiabatic index, for files with pressures but no energies")
    p.add_argument("--mass", default=None, help="particle mass, for files that store none")
    p.add_argument("--json", action="store_true")
    p.add_argument("--junit", default=None, help="write JUnit XML here")
    p.set_defaults(handler=run)


def _tol(text, name):
    if text is None or str(text).lower() == "none":
        return None
    return parse_number(text, name, non_negative=True)


def run(args):
    from verification.checks.conservation import conservation_report, junit_xml
    from verification.output.jsonio import atomic_write_text, dumps
    from verification.readers import read_snapshot

    mass = None if args.mass is None else parse_floats(args.mass, "--mass", 1)[0]
    seen = {}
    for path in args.snapshots:
        real = os.path.realpath(path)
        if real in seen:
            raise UsageError(f"{path} is given twice (as {seen[real]} too): a series holds each output once")
        seen[real] = path
    snaps = [read_snapshot(p, mass=mass) for p in args.snapshots]
    at = {}
    for s in snaps:  # one run writes one output a time; two of a time with other particles are two runs
        other = at.setdefault(s.time, s) if s.time is not None else s
        if other is not s and other.n != s.n:
            raise UsageError(f"{other.path} and {s.path} are both at t = {s.time:g} but hold {other.n} and {s.n} "
                             "particles: outputs of two runs, not one series")
    runs = {s.run_id for s in snaps if s.run_id is not None}
    if len(runs) > 1:
        first = {}
        for s in snaps:
            first.setdefault(s.run_id, s.path)
        raise UsageError(f"the snapshots come from {len(runs)} different runs (Header RunID differs: "
                         f"{', '.join(first.values())} ...): a drift over a mixed series means nothing")
    if args.gamma is not None:
        g = parse_floats(args.gamma, "--gamma", 1)[0]
        if not g > 1:
            raise UsageError("--gamma must be greater than 1")
        for s in snaps:
            s.with_gamma(g)
    else:
        for s in snaps:
            if s.u is None and s.gamma is not None:
                s.with_gamma(s.gamma)
    tolerances = dict(tol_mass=_tol(args.tol_mass, "--tol-mass"), tol_momentum=_tol(args.tol_momentum, "--tol-momentum"),
                      tol_angular=_tol(args.tol_angular, "--tol-angular"), tol_energy=_tol(args.tol_energy, "--tol-energy"))
    if len(snaps) < 2:  # every drift of one output is zero: a pass that could not have failed
        raise UsageError(f"{snaps[0].path}: one snapshot holds no drift to measure; give two or more outputs "
                         "of one run (the first is the reference)")
    rep = conservation_report(snaps, **tolerances)
    if args.junit:
        atomic_write_text(args.junit, junit_xml(rep))
    if args.json:
        print(dumps(rep))
    else:
        print(f"{len(snaps)} snapshots, t = {rep['series'][0]['time']} .. {rep['series'][-1]['time']}")
        for q, d in rep["drift"].items():
            ok = rep["passed"][q]
            verdict = "pass" if ok else ("FAIL" if ok is False else "(report only)")
            tol = rep["tolerance"][q]
            print(f"  {q:17s} drift {d:10.3e}  tolerance {('-' if tol is None else f'{tol:.1e}'):>8s}  {verdict}")
    return 0 if rep["all_passed"] else 1
