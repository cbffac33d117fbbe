"""Conservation across a time series of snapshots: the check behind ``sphverify conserve``.

Totals per snapshot: mass ``sum m``, momentum ``sum m v``, angular momentum
``sum m r x v`` (about the box centre when the file has a box, else the origin),
kinetic ``sum m v^2/2``, thermal ``sum m u`` and total energy. Drifts are measured
against the first snapshot: mass and energy relative to their first value; momentum
and angular momentum relative to the scale ``sum m |v|`` (``sum m |r||v|``), the largest
over the series, since their totals are often zero.
"""
from __future__ import annotations

import numpy as np

from verification.readers import Snapshot

__all__ = ["totals", "conservation_report"]


def totals(s: Snapshot) -> dict:
    if s.u is None:
        raise ValueError(f"{s.path}: holds no internal energies (nor pressures with a gamma): give --gamma")
    centre = np.zeros(s.dim)
    if s.box is not None:
        centre = (s.box_lower if s.box_lower is not None else 0.0) + 0.5 * s.box
    r = s.x - centre
    v3 = np.zeros((s.n, 3))
    v3[:, : s.dim] = s.v
    r3 = np.zeros((s.n, 3))
    r3[:, : s.dim] = r
    p = (s.m[:, None] * v3).sum(0)
    L = (s.m[:, None] * np.cross(r3, v3)).sum(0)
    speed = np.sqrt((v3**2).sum(1))
    ekin = 0.5 * float(np.sum(s.m * speed**2))
    eth = float(np.sum(s.m * s.u))
    return {"time": s.time, "mass": float(s.m.sum()), "momentum": p.tolist(), "angular_momentum": L.tolist(),
            "E_kin": ekin, "E_th": eth, "E_tot": ekin + eth,
            "momentum_scale": float(np.sum(s.m * speed)),
            "angular_scale": float(np.sum(s.m * speed * np.sqrt((r3**2).sum(1))))}


def conservation_report(snaps, *, tol_mass=1e-12, tol_momentum=1e-10, tol_angular=None, tol_energy=1e-3) -> dict:
    """Drifts over ``snaps`` (in time order) and a verdict per quantity. A tolerance of
    None reports without judging."""
    if not snaps:
        raise ValueError("no snapshots given")
    untimed = [s.path for s in snaps if s.time is None]
    if untimed and len(untimed) < len(snaps):  # no order to put them in: a time and an index do not compare
        raise ValueError(f"{untimed[0]} holds no time but other snapshots do: a series is ordered by the "
                         "snapshots' times, or, when none has one, as given")
    rows = [totals(s) for s in snaps]
    order = np.argsort([r["time"] if r["time"] is not None else k for k, r in enumerate(rows)], kind="stable")
    rows = [rows[k] for k in order]
    files = [snaps[k].path for k in order]
    first = rows[0]
    pscale = max(r["momentum_scale"] for r in rows) or 1.0
    lscale = max(r["angular_scale"] for r in rows) or 1.0
    def drift_vec(key, scale):
        return max(float(np.linalg.norm(np.subtract(r[key], first[key]))) for r in rows) / scale
    drifts = {
        "mass": max(abs(r["mass"] - first["mass"]) for r in rows) / abs(first["mass"]),
        "momentum": drift_vec("momentum", pscale),
        "angular_momentum": drift_vec("angular_momentum", lscale),
        "energy": max(abs(r["E_tot"] - first["E_tot"]) for r in rows) / abs(first["E_tot"]) if first["E_tot"] else 0.0,
    }
    tols = {"mass": tol_mass, "momentum": tol_momentum, "angular_momentum": tol_angular, "energy": tol_energy}
    verdict = {k: (None if tols[k] is None else bool(drifts[k] <= tols[k])) for k in drifts}
    return {"files": files, "series": rows, "drift": drifts, "tolerance": tols, "passed": verdict,
            "all_passed": all(v is not False for v in verdict.values()),
            "definitions": {"mass": "max |M - M0| / M0", "momentum": "max |P - P0| / max sum m|v|",
                            "angular_momentum": "max |L - L0| / max sum m|r||v| (about the box centre)",
                            "energy": "max |E - E0| / |E0|, E = sum m v^2/2 + sum m u"}}


def junit_xml(report: dict, name="sphverify.conserve") -> str:
    """JUnit XML with one test case per conserved quantity."""
    from verification.output.junit import Case, junit_xml as write

    cases = []
    for q, ok in report["passed"].items():
        d, tol = report["drift"][q], report["tolerance"][q]
        if ok is False:
            cases.append(Case(q, "fail", f"{q} drift {d:.3e} exceeds {tol:.3e}", f"drift = {d!r}"))
        elif ok is None:
            cases.append(Case(q, "skip", f"{q} drift {d:.3e} (no tolerance)", f"drift = {d!r}"))
        else:
            cases.append(Case(q, "pass", "", f"drift = {d!r}"))
    return write(cases, name)
