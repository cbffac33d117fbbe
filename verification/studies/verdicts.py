"""The suite's verdicts: every row of every registered problem judged by its problem
(:meth:`verification.problems.base.Problem.judge`: fitted orders in the problem's band,
conservation, its own checks), and every run compared with a stored baseline.

A problem that ran but is not registered is not skipped: its runs get a failing row
saying so, since a verification tool must not pass what it did not judge.
"""
from __future__ import annotations

import math
from collections import defaultdict

from verification import problems
from verification.checks.verdict import Check, RowVerdict
from verification.problems.base import REST_TOL

__all__ = ["group", "judge_all", "compare_baseline", "DRIFT_FLOOR", "junit_cases"]


def group(results) -> dict:
    """``{problem: {label: runs sorted by resolution}}``."""
    by = defaultdict(lambda: defaultdict(list))
    for r in results:
        by[r["problem"]][r["label"]].append(r)
    for prob in by.values():
        for runs in prob.values():
            runs.sort(key=lambda r: r["resolution"])
    return by


def judge_all(results) -> list:
    """A :class:`~verification.checks.verdict.RowVerdict` per problem and row, in the
    registry's order; runs of an unregistered problem fail with the reason."""
    by = group(results)
    rows = []
    for prob in problems.REGISTRY.values():
        if prob.name in by:
            rows += [prob.judge(label, runs, by[prob.name]) for label, runs in prob.rows(by[prob.name])]
    for row in rows:
        row.stated_cause = _stated_cause(row, by)
    for name in sorted(set(by) - set(problems.REGISTRY)):
        for label in sorted(by[name]):
            rows.append(RowVerdict(name, label, "fail", [Check("registered", "fail",
                                                               f"problem {name!r} ran but is not registered: "
                                                               "nothing knows how to judge it")]))
    return rows


def _stated_cause(row, by) -> str | None:
    """The cause a code's file states for a row of that code (its ``[causes]``, keyed
    ``problem/label`` or ``problem``, carried by each run as ``stated_causes``), where the
    row is not a pass; None otherwise."""
    base, at, _ = row.label.partition("@")
    if not at or row.verdict == "pass":
        return None
    for r in by.get(row.problem, {}).get(row.label, []):
        causes = r.get("stated_causes") or {}
        text = causes.get(f"{row.problem}/{base}") or causes.get(row.problem)
        if text:
            return text
    return None


DRIFT_FLOOR = 1e-12     # drifts below this are round-off, never a regression
L1_KEYS = ("l1_rho", "l1_u", "l1_p")


def _run_id(r):
    return f"{r.get('problem')}/{r.get('label')}/n={r.get('resolution', 0):g}"


def _judges_momentum(name):
    return name not in problems.REGISTRY or problems.REGISTRY[name].momentum


def compare_baseline(results, baseline: dict, tolerance: float, source: str = "") -> list[dict]:
    """Every run against the same run in a stored ``results.json`` (matched by problem,
    configuration and resolution): a fail when an L1 grew by more than ``tolerance``
    (relative) or a conservation drift grew more than 10x (drifts below
    :data:`DRIFT_FLOOR` count as that floor). Runs the baseline lacks are reported as
    such and do not fail."""
    stored = {}
    for r in baseline.get("runs", []) if isinstance(baseline, dict) else []:
        if isinstance(r, dict):
            stored[_run_id(r)] = r
    out = []
    for r in results:
        rid = _run_id(r)
        b = stored.get(rid)
        case = {"name": f"baseline {rid}", "baseline": source, "status": "pass", "message": ""}
        if b is None:
            case.update(status="skip", message="not in the baseline")
        elif "errors" not in r:
            case.update(status="fail", message=f"run failed: {r.get('failed', '?')}")
        elif "errors" in b:
            msgs = []
            for k in L1_KEYS + ("e0_max",):
                new, old = r["errors"].get(k), b["errors"].get(k)
                if new is None or old is None:
                    continue
                floor = REST_TOL if k == "e0_max" else 1e-15  # round-off is never a regression
                if not math.isfinite(new) or (new > old * (1.0 + tolerance) and new - old > floor):
                    msgs.append(f"{k} {old:.4e} -> {new:.4e} (+{(new / old - 1) * 100 if old else float('inf'):.2g}%)")
            for k, new in r.get("conservation", {}).items():
                old = b.get("conservation", {}).get(k)
                if old is None or new is None or (k == "momentum" and not _judges_momentum(r["problem"])):
                    continue
                if max(new, DRIFT_FLOOR) > 10.0 * max(old, DRIFT_FLOOR):
                    msgs.append(f"{k} drift {old:.2e} -> {new:.2e} (more than 10x)")
            if msgs:
                case.update(status="fail", message="; ".join(msgs))
            else:
                case["message"] = f"within {tolerance:.0%} of the baseline"
        out.append(case)
    return out


def junit_cases(doc, comparisons=None, strict=False) -> list:
    """JUnit test cases of a suite's report ``doc``: one per row (failed where the row
    fails, with ``strict`` also above band or inconclusive; skipped where it waits: not
    asymptotic, inconclusive), each with its checks and cause, and one per baseline
    comparison."""
    from verification.checks.verdict import STRICT_FAILS
    from verification.output.junit import Case

    cases = []
    bad = ("fail",) + (STRICT_FAILS if strict else ())
    for v in doc["verdicts"]:
        fails = [c["message"] for c in v["checks"] if c["status"] in bad]
        waits = [c["message"] for c in v["checks"] if c["status"] in ("not asymptotic", "inconclusive")]
        body = "\n".join(f"{c['name']}: {c['status']}: {c['message']}" for c in v["checks"])
        body += f"\ncause: {v['cause']}" if v.get("cause") else ""
        status = "fail" if fails else ("skip" if waits else "pass")
        cases.append(Case(f"{v['problem']}/{v['label']}", status, "; ".join(fails or waits[:1]), body))
    for c in comparisons or []:
        cases.append(Case(c["name"], c["status"], c["message"], c["message"]))
    return cases
