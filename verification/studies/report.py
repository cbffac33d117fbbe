"""The suite's report: ``index.md`` (tables and plots), ``results.json`` (every number)
and PNG plots, all written atomically.

The report is generic: its summary, verdicts, baseline and cross-problem tables read
every problem from the registry, and each problem's section (title, literature, table,
its own measurements and plots) is the problem's (:mod:`verification.problems`).
"""
from __future__ import annotations

import datetime
import os
import platform
from functools import partial
from pathlib import Path

import numpy as np

from verification import problems
from verification.checks.verdict import fit_order, local_orders, row_fails
from verification.problems.figures import (orders_of, plot_conservation, plot_consistency, plot_l1_convergence,
                                         plot_profiles, plot_work_precision)
from verification.output.jsonio import atomic_write_text, dumps, ensure_folder
from verification.studies.verdicts import group, judge_all

__all__ = ["write_report", "judge_all", "asymptotic_ranges", "best_configurations", "loglog_at", "SETTLED"]

SETTLED = 0.2  # two successive local orders closer than this: the ladder's order has settled


def _ranked():
    """``(problem name, ranked error key)`` of the problems that rank configurations."""
    return [(p.name, p.ranked) for p in problems.REGISTRY.values() if p.ranked]


def asymptotic_ranges(by) -> list[dict]:
    """Per multi-D row (the problems that declare a ranked quantity): its local orders in
    that quantity and whether the last two have settled (within :data:`SETTLED`)."""
    out = []
    for prob, key in _ranked():
        for label, runs in sorted(by.get(prob, {}).items()):
            ok = [r for r in runs if key in r.get("errors", {})]
            if len(ok) < 2:
                continue
            n = [r["resolution"] for r in ok]
            loc = local_orders(n, [r["errors"][key] for r in ok])
            last = [v for v in loc[-2:] if v is not None]
            if len(loc) < 2 or len(last) < 2:
                verdict = "one local order: cannot tell"
            elif abs(last[1] - last[0]) <= SETTLED:
                verdict = f"settled at ~{0.5 * (last[0] + last[1]):.2f}"
            else:
                verdict = "drifting"
            out.append({"problem": prob, "label": label, "quantity": key, "n": n, "local": loc, "range": verdict})
    return out


def loglog_at(points, x):
    """``y(x)`` by log-log interpolation between ``points`` ((x, y) pairs); None outside."""
    pts = sorted(p for p in points if p[0] > 0 and p[1] > 0)
    for (x1, y1), (x2, y2) in zip(pts, pts[1:]):
        if x1 <= x <= x2 and x2 > x1:
            f = (np.log(x) - np.log(x1)) / (np.log(x2) - np.log(x1))
            return float(np.exp(np.log(y1) + f * (np.log(y2) - np.log(y1))))
    return None


def best_configurations(by) -> list[dict]:
    """Per multi-D problem: the common configuration (``default``) against the best one at
    equal resolution (lowest error at the finest resolution every configuration ran) and
    at equal cost (lowest error at the default's finest run's wall time, interpolated
    log-log along each configuration's ladder), each with its fitted order."""
    out = []
    for prob, key in _ranked():
        labels = {label: [r for r in runs if key in r.get("errors", {})] for label, runs in by.get(prob, {}).items()}
        labels = {k: v for k, v in labels.items() if len(v) >= 2}
        if "default" not in labels or len(labels) < 2:
            continue
        n_common = min(max(r["resolution"] for r in runs) for runs in labels.values())
        at_n = {label: next((r["errors"][key] for r in runs if r["resolution"] == n_common), None)
                for label, runs in labels.items()}
        cost = max(r["wall_s"] for r in labels["default"])
        at_cost = {label: loglog_at([(r["wall_s"], r["errors"][key]) for r in runs], cost)
                   for label, runs in labels.items()}
        at_cost["default"] = next(r["errors"][key] for r in labels["default"] if r["wall_s"] == cost)
        orders = {label: orders_of(runs, key)[0] for label, runs in labels.items()}
        best_n = min((v, k) for k, v in at_n.items() if v is not None)[1]
        best_c = min((v, k) for k, v in at_cost.items() if v is not None)[1]
        out.append({"problem": prob, "quantity": key, "n": n_common, "cost_s": cost, "at_n": at_n,
                    "at_cost": at_cost, "orders": orders, "best_at_n": best_n, "best_at_cost": best_c})
    return out


def _order_text(o):
    if not o or o.get("order") is None:
        return "-"
    return f"{o['order']:.2f}" + (f" ± {o['se']:.2f}" if o.get("se") is not None else "")


def _local_text(o):
    loc = [v for v in (o or {}).get("local", []) if v is not None]
    return ", ".join(f"{v:.2f}" for v in loc) if loc else "-"


def _problem(name):
    return problems.REGISTRY.get(name)


def _shown_path(path) -> str:
    """A code file's path as a command line would give it (relative where that is shorter)."""
    rel = os.path.relpath(path)
    return path if rel.startswith("..") else rel


def _code_files(paths) -> dict:
    """``{path: the code file's description}`` of each code file the runs name, read once
    each; None where it is gone or no longer reads (a run's own record then stands)."""
    from verification.codes.external import load_code

    out = {}
    for path in dict.fromkeys(p for p in paths if p):
        try:
            out[path] = load_code(path)
        except (ValueError, OSError):
            out[path] = None
    return out


def _methods(rows) -> set:
    """``{(code, method)}``: a code's method built separately (GIZMO's dsph, mfm), its rows
    ``METHOD@CODE`` on three problems or more, so that it stands beside the codes as one
    (``rows``: the ``(problem, label)`` of every row)."""
    problems_of = {}
    for problem, label in rows:
        base, at, code = label.partition("@")
        if at and base != "default":
            problems_of.setdefault((code, base), set()).add(problem)
    return {key for key, names in problems_of.items() if len(names) >= 3}


def _build_variables(paths) -> str:
    """``NAME=... `` for each environment variable the code files' executables name (the
    builds' folders, which the command needs to find them), or nothing."""
    import re

    names = []
    for path, code in sorted(_code_files(paths).items()):
        if code is None:
            continue
        own = set(code.placeholders)  # the code file's own $names (a method, a dimension's table) are not the user's
        for exe in code.executables.values():
            names += [n for n in re.findall(r"\$\{?([A-Za-z_][A-Za-z0-9_]*)\}?", str(exe)) if n not in own]
    return "".join(f"{n}=<path> " for n in dict.fromkeys(names))


def _header(results, tier, wall_s, jobs, executor, adapter, command):
    who = f"the adapter `{adapter}`" if adapter else "the reference solver"
    codes = sorted({r["code"] for r in results if r.get("code_file")})
    if codes:
        who += " and, from files, " + ", ".join(codes)
    beside = sorted({r["code"] for r in results if r.get("adapter") and "@" in r.get("label", "")})
    if beside:
        who += " and, through adapters, " + ", ".join(beside)
    n_cached = sum(bool(r.get("from_cache")) for r in results)
    redone = [r for r in results if r.get("recomputed")]
    why = sorted({r["recomputed"] for r in redone})
    return [f"# sphverify suite: {tier} tier" + (f" on {adapter}" if adapter else ""), "",
            f"Generated {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC} on "
            f"{platform.machine()} ({os.cpu_count()} cores) by `{command}` with {who}: "
            f"{len(results)} runs taking {sum(r.get('wall_s', 0.0) for r in results):.0f} s of solver time in all; "
            f"this invocation took {wall_s:.0f} s with {jobs} job(s) ({executor} executor)"
            + (f" and reused {n_cached} cached runs" if n_cached else "") + "."
            + (f" {len(redone)} runs were recomputed because their cache entries could not be trusted "
               f"({'; '.join(why)})." if redone else ""), ""] + _code_header_lines(results)


def _code_header_lines(results):
    """Per external code: its runs' wall and CPU time and the precision it is judged at."""
    from verification.checks.precision import run_precision

    lines = []
    named = lambda r: r.get("code") or _code_of(r.get("label", ""))
    for name in sorted({named(r) for r in results if r.get("code_file") or "@" in r.get("label", "")}):
        runs = [r for r in results if named(r) == name and (r.get("code_file") or "@" in r.get("label", ""))]
        prec = sorted({"%s (%s)" % run_precision(r) for r in runs if "errors" in r or "conservation" in r})
        whole = all(r.get("cpu_s") for r in runs if "failed" not in r)
        how = ("whole processes; a time-step ladder's extra runs are not counted" if whole else
               "in the suite's process, one thread: CPU as its wall time")
        lines.append(f"* **{name}**: {len(runs)} runs, {sum(r.get('wall_s', 0.0) for r in runs):.0f} s of wall and "
                     f"{sum(_cpu(r)[0] or 0.0 for r in runs):.0f} s of CPU time ({how}), "
                     f"{sum('failed' in r for r in runs)} failed; judged in "
                     f"{', '.join(prec) or 'an unknown precision'} arithmetic")
    return lines + ([""] if lines else [])


DEFINITIONS = [
    "## Definitions", "",
    "* **L1** (headline): volume-weighted particle mean over the comparison region, "
    "`sum_i V_i |q_i - q_exact(x_i)| / sum_i V_i` with `V_i = m_i / rho_i` "
    "(the definition of `sphverify run` and `sphverify check`). L2 and L-infinity likewise in `results.json`.",
    "* **binned L1**: the particles' volume-weighted mean in 64 equal bins of the profile coordinate, "
    "against the exact value at the bin centre, averaged over the bins.",
    "* **order**: minus the least-squares slope of log(L1) against log(n), with its standard error "
    "from the residuals (n = particles per unit length along one dimension, as the scene counts them: a shock "
    "tube's in its dense state; "
    "for the `*_dt` rows, 1/CFL, so the order is the order in the time step). **local orders**: the "
    "observed order between successive resolutions; orders that drift along the ladder are pre-asymptotic.",
    "* **drifts**: energy `max |E - E0| / |E0|`; momentum and angular momentum `max |P - P0|` over `sum m|v|` "
    "at the end. The solver conserves momentum to round-off and energy to the integrator's error.",
    "* velocity `u`: the component the exact solution describes, which each problem's section names (`v_x` "
    "along a tube or a wave, radial `v_r` in a blast or an implosion, azimuthal `v_phi` in a vortex).",
    "* **verdict**: every fitted order inside the band expected from the physics and the literature "
    "(within min(2 se, 0.2)), conservation to round-off where the method conserves exactly, and no run "
    "failing; `not asymptotic` where the ladder is too coarse for the band to apply (the reason is given "
    "below). Each problem's band and its source are declared in its module in `verification/problems/`.", ""]


def _summary(verdicts, by):
    """The summary table, and the orders of every row (for ``results.json``)."""
    lines = ["## Summary", "",
             "| problem | configuration | finest n | N | L1 rho | order rho | order u | order p | local orders (rho) "
             "| energy drift | wall s | verdict |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    summary = {}
    for v in verdicts:
        mark = MARK.get(v.verdict, v.verdict)
        if v.problem not in by:  # a study without runs: the consistency of the estimates
            o = {k: val.get("order") for k, val in v.orders.items()}
            summary[f"{v.problem}/{v.label}"] = {f"order_{k}": val for k, val in o.items()} | {"verdict": v.verdict}
            text = {k: "-" if val is None else f"{val:.2f}" for k, val in o.items()}
            lines.append(f"| {v.problem} | {v.label} | - | - | - | {text.get('rho', '-')} (lattice) | "
                         f"{text.get('a', '-')} (acceleration) | - | - | - | - | {mark} |")
            continue
        prob = _problem(v.problem)
        profiled = prob is None or prob.has_profile
        runs = ([r for rr in by[v.problem].values() for r in rr] if not profiled
                else by[v.problem].get(v.label, []))
        ok = [r for r in runs if "errors" in r]
        o = {k: orders_of(ok, f"l1_{k}") for k in ("rho", "u", "p")} if profiled else {}
        if prob is not None and type(prob).value is not problems.Problem.value:  # judged on its own errors
            o = {k: (v.orders.get(k, {}).get("order"), v.orders.get(k, {}).get("se")) for k in o}
        summary[f"{v.problem}/{v.label}"] = {f"order_{k}": val[0] for k, val in o.items()} | \
            {f"order_{k}_se": val[1] for k, val in o.items()} | {"verdict": v.verdict}
        wall = sum(r.get("wall_s", 0) for r in runs)
        if not ok or not profiled:
            fin = ok[-1] if ok else None
            lines.append(f"| {v.problem} | {v.label} | {'-' if fin is None else format(fin['resolution'], 'g')} | "
                         f"{'-' if fin is None else fin['n']} | - | - | - | - | - | - | {wall:.1f} | {mark} |")
            continue
        fin = ok[-1]
        ords = {k: _order_text({"order": val[0], "se": val[1]}) for k, val in o.items()}
        judged = prob.summary_quantity() if prob else None
        if judged:  # judged on its own quantity (energy in dt, growth error), not on the L1s
            ords = {"rho": f"{_order_text(v.orders.get(judged))} ({prob.judged_text()})", "u": "-", "p": "-"}
        local = _local_text(v.orders.get(judged) if judged else v.orders.get("rho") or
                            {"local": local_orders([r["resolution"] for r in ok], [r["errors"]["l1_rho"] for r in ok])})
        finest = prob.resolution_text(fin["resolution"]) if prob else f"{fin['resolution']:g}"
        lines.append(f"| {v.problem} | {v.label} | {finest} | {fin['n']} | {fin['errors']['l1_rho']:.3e} | "
                     f"{ords['rho']} | {ords['u']} | {ords['p']} | {local} | {fin['conservation']['energy']:.1e} | "
                     f"{wall:.1f} | {mark} |")
    return lines, summary


MARK = {"pass": "pass", "fail": "**FAIL**", "not asymptotic": "not asymptotic", "above band": "above band",
        "inconclusive": "inconclusive"}


def _verdict_lines(verdicts):
    failing = [v for v in verdicts if v.verdict == "fail"]
    waiting = [v for v in verdicts if v.verdict == "not asymptotic"]
    other = [v for v in verdicts if v.verdict in ("above band", "inconclusive")]
    lines = ["", "## Verdicts", "",
             f"{sum(v.verdict == 'pass' for v in verdicts)} rows pass, {len(failing)} fail, "
             f"{len(waiting)} not asymptotic, {sum(v.verdict == 'above band' for v in verdicts)} above band, "
             f"{sum(v.verdict == 'inconclusive' for v in verdicts)} inconclusive."
             + ("" if failing else " No row fails."), ""]
    for v in failing:
        for c in v.failures():
            lines.append(f"* **FAIL** {v.problem} / {v.label}: {c.name}: {c.message}")
        if v.cause:
            lines.append(f"  * cause: {v.cause}")
    for v in other:
        for c in v.checks:
            if c.status == v.verdict:
                lines.append(f"* {v.verdict}: {v.problem} / {v.label}: {c.name}: {c.message}")
        if v.cause:
            lines.append(f"  * cause: {v.cause}")
    for v in waiting:
        reasons = sorted({c.message for c in v.checks if c.status == "not asymptotic"})
        lines.append(f"* not asymptotic: {v.problem} / {v.label}: {'; '.join(reasons)}")
    known = [(v, _problem(v.problem).findings[v.label]) for v in failing
             if _problem(v.problem) and v.label in _problem(v.problem).findings]
    if known:
        lines += ["", "What these rows measure (the reasons were measured on this solver; the rows keep failing "
                  "until the method, not the band, changes):", ""]
        lines += [f"* {v.problem} / {v.label}: {why}" for v, why in known]
    return lines


def _baseline_lines(baseline):
    if baseline is None:
        return []
    bad = [c for c in baseline if c["status"] == "fail"]
    source = baseline[0].get("baseline", "?") if baseline else "?"
    return ["", "## Against the baseline", "",
            f"{len(baseline)} comparisons with `{source}`, {len(bad)} regressions "
            f"(L1 grown by more than the tolerance, or a drift grown more than 10x).", ""] + \
        [f"* **REGRESSION** {c['name']}: {c['message']}" for c in bad]


def other_codes():
    """``{problem: [(code, particles, L1 rho)]}`` of the problems measured with other codes."""
    return {p.name: list(p.other_codes) for p in problems.REGISTRY.values() if p.other_codes}


def _other_code_lines(by):
    lines = ["", "## Against other codes, in their setups", "",
             "| setup | code | particles | L1 rho |", "|---|---|---|---|"]
    for prob, rows in other_codes().items():
        for code, npart, val in rows:
            lines.append(f"| {prob} | {code} | {npart} | {val:.1e} |")
        for r in [r for r in by.get(prob, {}).get("default", []) if "errors" in r]:
            lines.append(f"| {prob} | sphverify reference (cubic, Monaghan 97 alpha=1) | {r['n']} | "
                         f"{r['errors']['l1_rho']:.2e} |")
    return lines + ["", "The other codes' numbers were measured on this machine and given to us (issue 5); ours are "
                    "run here in the same setups and measured with the same L1."]


def _codes_lines(verdicts, unsupported=None):
    """Codes against problems: the verdict of each problem's default row per code (the
    reference and every external code, whose rows are labelled ``default@CODE``), and why
    a code did not run a problem it cannot (``unsupported``: code -> problem -> why)."""
    # a copy: the caller's record (results.json's "unsupported") is of the codes, not of their columns
    unsupported = {k: v for k, v in (unsupported or {}).items() if "@" not in k}
    codes = sorted({v.label.partition("@")[2] for v in verdicts if "@" in v.label} | set(unsupported))
    if not codes:
        return []
    # a code's method built separately gets a column of its own
    for code, base in sorted(_methods((v.problem, v.label) for v in verdicts)):
        codes.append(f"{base}@{code}")
        unsupported.setdefault(f"{base}@{code}", unsupported.get(code, {}))
    cell = {(v.problem, v.label): v.verdict for v in verdicts}
    mark = {**MARK, None: "-"}
    lines = ["", "## Codes against problems", "",
             "The verdict of each problem's default row, for the reference and for every code run from files "
             "(`--code`; their rows, `default@CODE`, are judged by the same bands and checks).", "",
             "| problem | reference | " + " | ".join(codes) + " |", "|---|---|" + "---|" * len(codes)]
    unrun = False
    for name in dict.fromkeys(v.problem for v in verdicts):
        row = [mark[cell.get((name, "default"))]]
        for c in codes:
            got = cell.get((name, _column(c)))
            if got is None and name in unsupported.get(c, {}):
                row.append("cannot run")
            elif got is None and cell.get((name, "default")) is not None:
                row.append("not run ¹")
                unrun = True
            else:
                row.append(mark[got])
        lines.append(f"| {name} | " + " | ".join(row) + " |")
    notes = [f"* {c} cannot run {name}: {why}" for c in codes if "@" not in c
             for name, why in sorted(unsupported.get(c, {}).items())]
    if unrun:
        notes.append("* ¹ not run: the row is not among the code's runs. A code run on its own set-ups (Phantom) runs the "
                     "problems its code file names; the walled tube (`sod_vs_pysph`) and the lattice's E0 (`uniform`) "
                     "are the reference's alone (they need its walls and its accelerations).")
    return lines + (["", *notes] if notes else [])


def _code_of(label) -> str:
    """The code a row is of: ``reference`` for the reference's rows, else its ``@CODE``
    (with its method where it is not the default: ``GIZMO (mfm)``)."""
    base, at, code = label.partition("@")
    if not at:
        return "reference"
    return code if base == "default" else f"{code} ({base})"


def _cpu(r) -> tuple:
    """A run's CPU time and what it is: a compiled code's whole process (``cpu_s``), else the
    run's own wall time on one thread (the reference and adapters run in the suite's
    process, one thread each: their CPU and wall times are the same to a few per cent)."""
    return (r["cpu_s"], "CPU") if r.get("cpu_s") else (r.get("wall_s"), "wall, one thread")


def _cross_code_lines(verdicts, by, plots) -> list:
    """Where several codes ran a problem's default set-up: the judged error of each at
    every resolution (equal particle numbers: every code ran the same initial conditions),
    each code's fitted orders and verdict with its cause, and one work-precision plot of
    the judged error against CPU time with every code's ladder."""
    cause = {(v.problem, v.label): v.cause for v in verdicts}
    status = {(v.problem, v.label): v.verdict for v in verdicts}
    own = _own_setups(r for runs in by.values() for rr in runs.values() for r in rr)
    methods = _methods((name, label) for name, labels in by.items() for label in labels)

    def shown(label):  # each code's default row, and each method built separately
        base, _, code = label.partition("@")
        return base == "default" or (code, base) in methods

    lines = []
    for name in [p for p in problems.names() if p in by]:
        prob = _problem(name)
        rows = {label: runs for label, runs in by[name].items() if shown(label) and _code_of(label) not in own}
        if len(rows) < 2 or prob is None or not prob.has_profile:
            continue
        q = (prob.band.quantities[0] if prob.band is not None and prob.band.quantities else "rho")
        value = lambda r: prob.value(r, q) if "errors" in r else None
        what = prob.judged_text() or prob.error_text
        ns = sorted({r["resolution"] for runs in rows.values() for r in runs})
        codes = sorted(rows, key=lambda lab: (lab != "default", lab))
        lines += [f"### {prob.title}", "",
                  f"The judged error ({what}, {q}) at each resolution (every code ran the same initial conditions, so a "
                  "column compares equal particle numbers), the fitted order of each code's ladder, its verdict "
                  "and its cause; CPU is whole-process for a compiled code.", "",
                  "| code | " + " | ".join(f"n = {n:g}" for n in ns) + " | order | CPU (s) | verdict |",
                  "|---|" + "---|" * (len(ns) + 3)]
        for label in codes:
            runs = {r["resolution"]: r for r in rows[label]}
            vals = [value(runs[n]) if n in runs else None for n in ns]
            ok = [r for r in rows[label] if value(r)]
            order, se = fit_order([r["resolution"] for r in ok], [value(r) for r in ok])
            cpu = sum(_cpu(r)[0] or 0.0 for r in rows[label])
            verdict = status.get((name, label), "-")
            why = cause.get((name, label))
            why = why.partition(f"{verdict}: ")[2] or why if why else why
            lines.append(f"| {_code_of(label)} | " + " | ".join("-" if v is None else f"{v:.3e}" for v in vals)
                         + f" | {'-' if order is None else f'{order:.2f}' + (f' ± {se:.2f}' if se else '')} | "
                         + f"{cpu:.1f} | {verdict}{(': ' + why) if why else ''} |")
        path = plots / f"codes_{name}.png"
        _plot_codes_work_precision(prob.title, rows, value, f"{what} ({q})", path)
        lines += ["", f"![{name}: every code's error against CPU time](plots/{path.name})", ""]
    if not lines:
        return []
    aside = (f" {', '.join(sorted(own))} ran {'its' if len(own) == 1 else 'their'} own set-ups (other initial "
             "conditions, other particle numbers): judged by the same comparison and bands, their rows are in the "
             "matrix above and their problems' sections, not in these tables.") if own else ""
    return ["", "## Codes side by side", "",
            "Each problem that more than one code ran in its default set-up: the same initial conditions, the same "
            "comparison (`sphverify check`'s, of each run's last snapshot) and the same bands for every code." + aside,
            ""] + lines


def _own_setups(results) -> set:
    """The codes whose code files run their own set-ups (``setup = "own"``), not ours."""
    results = list(results)
    files = _code_files(r.get("code_file") for r in results)
    return {r.get("code") or _code_of(r.get("label", "")) for r in results
            if files.get(r.get("code_file")) is not None and files[r["code_file"]].setup == "own"}


def _plot_codes_work_precision(title, rows, value, ylabel, path):
    from verification.output.plotting import pyplot, save_png

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
    for k, label in enumerate(sorted(rows, key=lambda lab: (lab != "default", lab))):
        ok = sorted((r for r in rows[label] if value(r) and _cpu(r)[0]), key=lambda r: r["resolution"])  # the ladder
        if ok:
            ax.loglog([_cpu(r)[0] for r in ok], [value(r) for r in ok], "o-", color=f"C{k}",
                      label=f"{_code_of(label)} ({_cpu(ok[0])[1]})")
            for r in ok:
                ax.annotate(f"{r['resolution']:g}", (_cpu(r)[0], value(r)), fontsize=6,
                            textcoords="offset points", xytext=(3, 3))
    ax.set_xlabel("time per run (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(f"{title}:\nerror against cost, every code", fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    save_png(fig, path)


def _column(code) -> str:
    """The row label of a codes-against-problems column: ``default@CODE``, or a variant's own."""
    return code if "@" in code else f"default@{code}"


def _asymptotic_lines(by):
    ranges = asymptotic_ranges(by)
    if not ranges:
        return []
    lines = ["", "## Multi-D: are the orders asymptotic?", "",
             "The observed order between successive resolutions of each multi-D row, in the quantity it is "
             "ranked by (Roache 1998: a ladder is in its asymptotic range when these orders have settled). "
             f"'settled' when the last two agree within {SETTLED:g}; 'drifting' otherwise; a row with one "
             "local order cannot tell.", "",
             "| problem | configuration | quantity | n | local orders | range |", "|---|---|---|---|---|---|"]
    for a in ranges:
        loc = ", ".join("-" if v is None else f"{v:.2f}" for v in a["local"])
        lines.append(f"| {a['problem']} | {a['label']} | {a['quantity']} | "
                     f"{', '.join(f'{n:g}' for n in a['n'])} | {loc} | {a['range']} |")
    return lines


def _best_lines(by):
    best = best_configurations(by)
    if not best:
        return []
    lines = ["", "## Multi-D: the common configuration against the best one", "",
             "Per problem, the default (cubic spline at its lattice-exact neighbour number, on a lattice) "
             "against every other configuration run: the error at the finest resolution all of them ran "
             "(equal resolution) and at the default's finest run's wall time, interpolated along each "
             "ladder (equal cost; '-' outside a ladder), with the fitted orders.", "",
             "| problem | quantity | default: error at n, order | best at equal n | best at equal cost "
             "| every configuration: error at n / at equal cost / order |", "|---|---|---|---|---|---|"]

    def f(v, spec=".2e"):
        return "-" if v is None or not np.isfinite(v) else format(v, spec)
    for b in best:
        every = "; ".join(f"{k}: {f(b['at_n'][k])} / {f(b['at_cost'][k])} / {f(b['orders'][k], '.2f')}"
                          for k in sorted(b["at_n"]))
        lines.append(f"| {b['problem']} | {b['quantity']} (n = {b['n']:g}, {b['cost_s']:.2g} s) | "
                     f"{f(b['at_n']['default'])}, {f(b['orders']['default'], '.2f')} | "
                     f"{b['best_at_n']}: {f(b['at_n'][b['best_at_n']])}, {f(b['orders'][b['best_at_n']], '.2f')} | "
                     f"{b['best_at_cost']}: {f(b['at_cost'][b['best_at_cost']])}, "
                     f"{f(b['orders'][b['best_at_cost']], '.2f')} | {every} |")
    return lines


def _run_table(prob, labels):
    lines = ["| configuration | n | N | steps | wall s | L1 rho | L1 u | L1 p | binned L1 rho | energy drift | "
             "momentum drift |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, runs in sorted(labels.items()):
        for r in runs:
            if "errors" not in r:
                lines.append(f"| {label} | {r['resolution']:g} | - | - | {r['wall_s']:.2f} | "
                             f"failed: {r.get('failed', '?')} |||||| ")
                continue
            e, c = r["errors"], r["conservation"]
            mom = ("(walls)" if prob is not None and not prob.momentum else
                   "(not judged: the code's set-up)" if c.get("momentum") is None else f"{c['momentum']:.1e}")
            lines.append(f"| {label} | {r['resolution']:g} | {r['n']} | {r['steps']} | {r['wall_s']:.2f} | "
                         f"{e['l1_rho']:.3e} | {e['l1_u']:.3e} | {e['l1_p']:.3e} | {e['binned_l1_rho']:.3e} | "
                         f"{c['energy']:.1e} | {mom} |")
    return lines


_SECTIONS: dict = {}  # what the forked section writers read (_problem_sections)


def _problem_sections(order, by, plots, jobs, figures=()) -> list:
    """Each problem's section in ``order`` (:func:`_problem_lines`, which draws its plots),
    drawn in ``jobs`` forked processes where there are several (the suite's own count):
    the figures are most of a report's time (48 in the quick tier, ~0.3 s each). The same
    lines and files as one process writes. ``figures``: the report's other figures, each a
    call that draws one, drawn in the same processes, first (they are the largest: 1.5-2 s
    each; drawn before the sections, one process drew them while the other waited)."""
    import multiprocessing

    tasks = [("figure", k) for k in range(len(figures))] + [("section", name) for name in order]
    jobs = min(int(jobs or 1), len(tasks))
    _SECTIONS.update(by=by, plots=plots, figures=list(figures))
    try:
        if jobs <= 1 or "fork" not in multiprocessing.get_all_start_methods():
            done = [_section_task(task) for task in tasks]
        else:
            from concurrent.futures import ProcessPoolExecutor

            with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("fork")) as pool:
                done = list(pool.map(_section_task, tasks))
    finally:
        _SECTIONS.clear()
    return [lines for (kind, _), lines in zip(tasks, done) if kind == "section"]


def _section_task(task):
    kind, what = task
    if kind == "figure":
        _SECTIONS["figures"][what]()
        return None
    return _problem_lines(what, _SECTIONS["by"][what], _SECTIONS["plots"])


def _problem_lines(name, labels, plots):
    """A problem's section: title, literature, its runs, its own measurements, its plots."""
    prob = _problem(name)
    title = prob.title if prob else name
    lines = [f"## {title}", ""]
    if prob is None:
        return lines + [f"Not a registered problem: its {sum(map(len, labels.values()))} runs are not judged.", ""]
    lines += [f"Literature: {prob.literature}.", ""]
    if prob.momentum_note:
        lines += [prob.momentum_note, ""]
    if prob.has_profile:
        lines += _run_table(prob, labels) + [""]
    lines += prob.report_section(labels, plots)
    default = labels.get("default") or next(iter(labels.values()))
    # the reference's finest run, and each other code's finest default run beneath it
    finest = [runs[-1] for runs in ([r for r in default if "profile" in r],
                                    *([r for r in labels[k] if "profile" in r] for k in sorted(labels)
                                      if k.startswith("default@")))
              if runs]
    if finest:
        plot_profiles(title, finest, plots / f"profiles_{name}.png")
        lines += [f"![profiles](plots/profiles_{name}.png)", ""]
    if prob.plot_convergence(labels, plots / f"convergence_{name}.png"):
        lines += [f"![convergence](plots/convergence_{name}.png)", ""]
    if prob.wants_work_precision(labels):
        key = prob.ranked or "l1_rho"
        steps = (lambda r: prob.resolution_text(r["resolution"])) if prob.ladder_is_cfl else None
        plot_work_precision(name, labels, plots / f"work_precision_{name}.png", key, prob.ranked_text, steps)
        lines += [f"![work-precision](plots/work_precision_{name}.png)", ""]
    return lines


CONSISTENCY_KERNELS = ("cubic", "quintic", "wendland2", "wendland4", "wendland6")
CONSISTENCY_ETAS = (2.2, 2.8, 3.6, 4.5, 5.64)  # Wendland C6 in 2-D: ~15 to ~100 neighbours


_CONSISTENCY: dict = {}  # dim -> the study's answer, or the _Beside computing it


class _Beside:
    """A computation in a forked process of its own, beside the suite's runs."""

    def __init__(self, fn, *args):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        from verification.studies.suite import _die_with_parent

        self.pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork"),
                                        initializer=_die_with_parent)  # (and stops when the suite is stopped)
        self.future = self.pool.submit(fn, *args)

    def result(self):
        """Its answer, or None if its process died or raised (the caller computes it then,
        where an error shows)."""
        try:
            return self.future.result()
        except Exception:
            return None
        finally:
            self.pool.shutdown()

    def stop(self):
        from verification.studies.suite import stop_pool

        stop_pool(self.pool)


def start_reference_consistency(dim=2) -> None:
    """Start :func:`reference_consistency` in a forked process of its own, to run beside the
    suite's runs (its few seconds then overlap theirs, where the report used to wait for
    it); the report's call takes its answer. Nothing where fork is missing or the answer is
    known already."""
    import multiprocessing

    if dim not in _CONSISTENCY and "fork" in multiprocessing.get_all_start_methods():
        _CONSISTENCY[dim] = _Beside(_consistency_alone, dim)


def stop_reference_consistency() -> None:
    """Stop a study started beside the runs whose report will not be written."""
    for dim, held in list(_CONSISTENCY.items()):
        if isinstance(held, _Beside):
            held.stop()
            del _CONSISTENCY[dim]


def _consistency_alone(dim):
    from reference import runner

    runner.compile_loops((1,))  # with the suite's workers, under their locks
    return _consistency_study(dim)


def reference_consistency(dim=2):
    """The consistency study (:mod:`verification.checks.consistency`) of each of the
    reference's kernels in ``dim`` dimensions (a few seconds), and the neighbour-number
    study of Wendland C6 on a glass and a lattice of 32 per unit length; computed once per
    process (or taken from :func:`start_reference_consistency`)."""
    held = _CONSISTENCY.get(dim)
    if isinstance(held, _Beside):
        held = held.result()
    if held is None:
        held = _consistency_study(dim)
    _CONSISTENCY[dim] = held
    return held


def _consistency_study(dim):
    from verification.adapters.protocol import ReferenceCode
    from verification.checks.consistency import check_consistency, neighbour_study

    judged = [check_consistency(ReferenceCode(kernel=k), dim) for k in CONSISTENCY_KERNELS]
    more = {layout: neighbour_study(lambda eta: ReferenceCode(kernel="wendland6", eta=eta), dim, CONSISTENCY_ETAS,
                                    n=32, layout=layout) for layout in ("glass", "lattice")} if dim == 2 else {}
    return judged, more


def consistency_verdicts(judged) -> list:
    """The consistency studies as report rows (problem ``consistency``, a row per code)."""
    from verification.checks.verdict import Check, RowVerdict

    return [RowVerdict("consistency", f"{r.name} {r.dim}-D", "pass" if r.passed else "fail",
                       [Check("lattice orders and bias", "pass" if r.passed else "fail", r.message)],
                       {q: {"order": o} for q, o in r.orders.items()}) for r in judged]


def consistency_lines(judged, more, plots, name="consistency.png", draw=True) -> list:
    """Markdown of the consistency studies: the errors along each ladder, the verdicts, the
    neighbour-number study, and their figure (written into ``plots``; by the caller, with
    :func:`consistency_figure`, when not ``draw``)."""

    lines = ["## Consistency of the SPH estimates (manufactured fields)", "",
             "Smooth density and pressure fields with known gradients, realised by the particles' masses and "
             "entropies in a periodic box (`verification.checks.consistency`), evaluated once: the density bias "
             "of the arrangement at uniform density, the density error with that bias taken out and the error of "
             "the acceleration against `-grad P / rho`. Judged: on a lattice both errors fall at second order "
             "(>= 1.7; the kernel's smoothing error, Monaghan 2005, Quinlan et al. 2006) and the bias stays below "
             "1%. Reported: a glass, where the zeroth-order error E0 sets a floor that does not fall with "
             "resolution at a fixed neighbour number (Read et al. 2010; Dehnen & Aly 2012).", "",
             "| code | layout | n | neighbours | density bias | density error | acceleration error |",
             "|---|---|---|---|---|---|---|"]
    for r in judged:
        for p in r.points:
            lines.append(f"| {r.name} {r.dim}-D | {p.layout} | {p.n} | {p.neighbours:.1f} | {p.bias:.2e} | "
                         f"{p.rho_error:.2e} | {p.acc_error:.2e} |")
    lines += [""] + [f"* **{'pass' if r.passed else 'FAIL'}** {r.name} {r.dim}-D: {r.message}" for r in judged] + [""]
    if more:
        lines += ["More neighbours at n = 32 (Wendland C6): on a glass the acceleration error's floor falls "
                  "(E0 shrinks), on a lattice the smoothing error grows as h^2, and the density bias of the "
                  "Wendland kernels falls (Dehnen & Aly 2012 sec. 2.5).", "",
                  "| layout | neighbours | density bias | density error | acceleration error |", "|---|---|---|---|---|"]
        for layout, points in more.items():
            lines += [f"| {layout} | {p.neighbours:.0f} | {p.bias:.2e} | {p.rho_error:.2e} | {p.acc_error:.2e} |"
                      for p in points]
        lines.append("")
    if draw:
        consistency_figure(judged, plots, name)()
    lines += [f"![consistency](plots/{name})", ""]
    return lines


def consistency_figure(judged, plots, name="consistency.png"):
    """The call that draws the consistency studies' figure into ``plots``."""
    return partial(plot_consistency, {f"{r.name} {r.dim}-D": r.points for r in judged}, plots / name)


def _stated_causes_now(results):
    """Each code's rows with the causes its code file states now: a cause is what the report
    says of a row, not part of the run (a cached run keeps its numbers; the code file's
    ``[causes]`` may have been written since)."""
    files = _code_files(r.get("code_file") for r in results)
    for r in results:
        code = files.get(r.get("code_file"))
        if code is None:  # not a code file's run, or its file no longer reads: the run's own record stands
            continue
        stated = {k: v for k, v in code.causes.items() if k.partition("/")[0] == r["problem"]}
        if stated:
            r["stated_causes"] = stated
        else:
            r.pop("stated_causes", None)


def write_report(results, out_dir, *, tier, wall_s, jobs, executor, adapter=None, baseline=None, strict=False,
                 problems_asked=None, unsupported=None):
    """``index.md``, ``results.json`` and plots of a suite; returns the results document
    (with ``verdicts``, ``baseline`` comparisons and ``passed``)."""
    out_dir = Path(out_dir)
    plots = ensure_folder(out_dir / "plots")
    _stated_causes_now(results)
    by = group(results)
    verdicts = judge_all(results)
    consistency = reference_consistency() if adapter is None else None  # the reference's kernels
    if consistency is not None:
        verdicts += consistency_verdicts(consistency[0])
    codes = sorted({(r["code"], _shown_path(r["code_file"])) for r in results if r.get("code_file")})
    command = (_build_variables([r["code_file"] for r in results if r.get("code_file")])
               + f"sphverify suite{' --full' if tier == 'full' else ''}{f' --adapter {adapter}' if adapter else ''}"
               + (f" --problems {','.join(problems_asked)}" if problems_asked else "")
               + "".join(f" --code {path}" for _, path in codes)
               + "".join(f" --beside {a}" for a in sorted({r["adapter"] for r in results
                                                             if r.get("adapter") and "@" in r.get("label", "")}))
               + (" --strict" if strict else ""))
    summary_lines, summary = _summary(verdicts, by)
    lines = _header(results, tier, wall_s, jobs, executor, adapter, command) + DEFINITIONS + summary_lines
    lines += (_verdict_lines(verdicts) + _codes_lines(verdicts, unsupported or {}) + _baseline_lines(baseline)
              + _other_code_lines(by))
    lines += _cross_code_lines(verdicts, by, plots)
    lines += _asymptotic_lines(by) + _best_lines(by)
    profiled = {p: v for p, v in by.items() if _problem(p) is None or _problem(p).has_profile}
    figures = [partial(plot_conservation, profiled, plots / "conservation.png")]
    if consistency is not None:
        figures.append(consistency_figure(consistency[0], plots))
    lines += ["", "## Conservation over time", "", "![energy conservation](plots/conservation.png)", ""]
    order = [p for p in problems.names() if p in by] + sorted(set(by) - set(problems.REGISTRY))
    for section in _problem_sections(order, by, plots, jobs, figures):
        lines += section
    if consistency is not None:
        lines += consistency_lines(*consistency, plots, draw=False)
    lines += ["## Reproduce", "", f"`{command} --out {out_dir}` "
              "(finished runs are cached in `cache/` and reused; delete it to recompute)."]
    atomic_write_text(out_dir / "index.md", "\n".join(lines) + "\n")
    failing = [v for v in verdicts if row_fails(v.verdict, strict)]
    slim = [{k: v for k, v in r.items() if k not in ("profile", "exact_profile", "from_cache", "recomputed")} for r in results]
    doc = {"tier": tier, "wall_s": wall_s, "solver_s": sum(r.get("wall_s", 0.0) for r in results),
           "cached_runs": sum(bool(r.get("from_cache")) for r in results),
           "recomputed_runs": [{"run": f"{r['problem']}/{r['label']} n={r['resolution']:g}", "why": r["recomputed"]}
                               for r in results if r.get("recomputed")], "jobs": jobs, "executor": executor,
           "adapter": adapter, "strict": strict, "unsupported": unsupported or {}, "orders": summary, "runs": slim,
           "verdicts": [v.as_dict() for v in verdicts], "baseline": baseline,
           "passed": not failing and not any(c["status"] == "fail" for c in (baseline or [])),
           "other_codes": {k: [dict(code=c, particles=n, l1_rho=v) for c, n, v in rows]
                           for k, rows in other_codes().items()},
           "definitions": {"l1": "sum_i V_i |q_i - q_exact(x_i)| / sum_i V_i, V_i = m_i/rho_i, over the region",
                           "order": "-slope of least squares log(L1) vs log(n)"}}
    atomic_write_text(out_dir / "results.json", dumps(doc))
    return doc


def problem_table() -> str:
    """Markdown: every registered problem with its band (or why it has none), the band's
    source and what the literature expects, then each problem's findings (the docs'
    problem list, generated from the registry at every build)."""
    cell = lambda s: str(s).replace("|", "\\|")
    lines = ["| problem | what it tests | band of the order | quantities | source | what the literature expects |",
             "|---|---|---|---|---|---|"]
    findings = []
    for name in problems.names():
        p = problems.get(name)
        if p.band is None:
            band, qs, src = "none", "-", p.unjudged
        else:
            band, qs, src = f"[{p.band.lo:g}, {p.band.hi:g}]", ", ".join(p.band.quantities), p.band.source
        lines.append(f"| `{name}` | {cell(p.title)} | {band} | {qs} | {cell(src)} | {cell(p.literature)} |")
        findings += [f"* `{name}` / `{label}`: {text}" for label, text in sorted(p.findings.items())]
    lines += ["", "## Findings", "", "The measured reason printed under each row that fails by design (the method, "
              "not the band, would have to change), as each problem declares it (its ``findings``):", ""] + findings
    return "\n".join(lines) + "\n"
