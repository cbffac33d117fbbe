"""``sphverify converge``: a convergence study of another code's snapshots.

Given snapshots of one problem at increasing resolution, each is judged as ``check``
judges it (same errors, same comparison region, parameters read from each file); the
resolution of a file is its particles per unit length in the comparison region,
``(N_region / V_region)^(1/dim)`` (``V_region`` the region's geometric volume: the slab
along the profile coordinate times the box's cross section, the ball or annulus for
radial problems, the particles' own volume ``sum m/rho`` where neither is known). A
problem measured over time (``Problem.series``) takes one series of snapshots per
resolution, told apart by particle number, and its own quantities (a growth error, a
deformation). The least-squares order of each quantity against
resolution, its standard error and the local orders between successive files are
compared with the band the problem expects (declared in its module in
:mod:`verification.problems`), or the one given.

Where the files are a set-up the reference can run (for Sod: SWIFT's periodic box
[0, 2] or PySPH's tube [-0.5, 0.5]; the problem says), the report puts the reference's
own ladder in the same set-up, at the same particle numbers, beside the code's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from verification.checks.precision import FLOOR_MARGIN, above_floor
from verification.checks.verdict import Band, fit_order, local_orders
from verification.studies.check import check_series, check_snapshot, problem_for

__all__ = ["ConvergenceStudy", "converge", "quantity_key"]

L1S = ("rho", "u", "p")


def quantity_key(q) -> str:
    """The key of a judged quantity in a file's entry: ``l1_rho`` for ``rho``, else itself."""
    return f"l1_{q}" if q in L1S else q


@dataclass
class ConvergenceStudy:
    problem: str
    files: list        # per file (or series): file, code, n, n_total, resolution, the quantities, time, gamma, dim
    orders: dict       # per quantity: order, se, local
    band: Band
    band_source: str
    quantities: tuple  # the judged ones
    max_l1: dict
    failures: list     # per failure: quantity, kind ("order" or "max_l1"), message
    results: list      # the CheckResult of each file (the last of each series), for plots
    notes: list
    measured: tuple = L1S  # every quantity with an order
    status: dict = None    # per judged quantity: pass, above band, inconclusive or fail

    @property
    def passed(self) -> bool:
        return not self.failures

    @property
    def verdict(self) -> str:
        """The worst status of the judged quantities (:data:`verification.checks.verdict.STATUSES`)."""
        from verification.checks.verdict import STATUSES

        if self.failures:
            return "fail"
        held = set((self.status or {}).values())
        return next((s for s in STATUSES if s in held), "pass")

    def messages(self, quantity=None, kind=None) -> list:
        return [f["message"] for f in self.failures
                if (quantity is None or f["quantity"] == quantity) and (kind is None or f["kind"] == kind)]

    def as_dict(self) -> dict:
        d = {"problem": self.problem, "files": self.files}
        for q in self.measured:
            o = self.orders.get(q, {})
            d[f"order_{q}"] = o.get("order")
            d[f"order_{q}_se"] = o.get("se")
            d[f"local_orders_{q}"] = o.get("local")
        d.update(expect_order=[self.band.lo, self.band.hi], band_source=self.band_source,
                 quantities=list(self.quantities), max_l1=self.max_l1 or None,
                 verdict=self.verdict, status=self.status, failures=self.messages(), notes=self.notes,
                 resolution_definition="particles per unit length in the comparison region, "
                                       "(N_region / V_region)^(1/dim)")
        return d


def _region_volume(res, snap) -> float | None:
    sm = res.summary
    lo, hi = sm["region"]
    dim = snap.dim
    if sm.get("coordinate") != "r":  # a slab along the profile coordinate
        if dim == 1:
            return float(hi - lo)
        if snap.box is not None:
            return float(hi - lo) * float(np.prod(snap.box[1:dim]))
        return None
    # radial problems: the ball (annulus) of the region, when it fits inside the box
    unit = {1: 2.0, 2: math.pi, 3: 4.0 * math.pi / 3.0}[dim]
    if snap.box is not None and 2 * hi > float(np.min(snap.box)) * (1 + 1e-9):
        return None
    return unit * (hi**dim - lo**dim)


def _resolution(res, snap) -> float:
    n_region = int(np.count_nonzero(res.region))
    vol = _region_volume(res, snap)
    if vol is None or not vol > 0:
        vol = float(np.sum((snap.m / snap.rho)[res.region]))
    return (n_region / vol) ** (1.0 / snap.dim)


def _same(a, b, rel=1e-6):
    if a is None or b is None:
        return a is None and b is None
    a, b = np.atleast_1d(np.asarray(a, float)), np.atleast_1d(np.asarray(b, float))
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= rel * np.maximum(np.abs(a), np.abs(b)) + 1e-300))


def _consistent(snaps, results, slab):
    """Bad input when the files are not one problem at several resolutions."""
    first, r0 = snaps[0], results[0].summary
    for snap, res in zip(snaps[1:], results[1:]):
        sm = res.summary
        for field, a, b in (("time", r0["time"], sm["time"]), ("gamma", r0["gamma"], sm["gamma"]),
                            ("dimension", first.dim, snap.dim)):
            if not _same(a, b):
                raise ValueError(f"{snap.path}: {field} {b:g} differs from {first.path}'s {a:g}: "
                                 "a convergence study needs one problem at several resolutions")
        if not _same(first.box, snap.box):
            raise ValueError(f"{snap.path}: box {None if snap.box is None else snap.box.tolist()} differs from "
                             f"{first.path}'s {None if first.box is None else first.box.tolist()}")
        if bool(first.periodic) != bool(snap.periodic):
            raise ValueError(f"{snap.path}: periodic={bool(snap.periodic)} differs from {first.path}'s")
        if not slab and not _same(r0.get("region"), sm.get("region")):
            raise ValueError(f"{snap.path}: comparison region {sm.get('region')} differs from {first.path}'s "
                             f"{r0.get('region')}")


def _entries(snaps, prob, check_kw):
    """Per resolution: the file's (or series') entry, its last snapshot and its CheckResult."""
    if not prob.series:
        results = [check_snapshot(s, prob, **check_kw) for s in snaps]
        return [({}, s, r) for s, r in zip(snaps, results)]
    by_n = {}
    for s in snaps:
        by_n.setdefault(s.n, []).append(s)
    out = []
    for n, series in sorted(by_n.items()):
        results, measures = check_series(series, prob, **check_kw)
        last = sorted(series, key=lambda s: s.time)[-1]
        out.append(({k: v for k, v in measures.items() if not isinstance(v, (dict, list))}, last, results[-1]))
    return out


def converge(snaps, problem, *, band: Band | None = None, quantities=None, max_l1=None, **check_kw):
    """Judge the snapshots ``snaps`` (one problem, increasing resolution; for a problem
    measured over time, one series of snapshots per resolution, grouped by particle
    number). ``band`` defaults to the problem's expected band in the files' dimension;
    ``quantities`` to the problem's (the L1s of rho, u, p)."""
    if len(snaps) < 2:
        raise ValueError("a convergence study needs at least two snapshots (three for an order with an uncertainty)")
    prob = problem_for(problem, snaps[0].dim)
    measured = prob.converge_quantities()
    quantities = tuple(quantities or measured)
    bad = [q for q in quantities if q not in measured]
    if bad:
        raise ValueError(f"--quantity: {prob.name} measures {', '.join(measured)}, not {', '.join(bad)}")
    entries = _entries(snaps, prob, check_kw)
    if len(entries) < 2:
        raise ValueError(f"{prob.name} is measured over time: give the snapshots of runs at two resolutions or "
                         "more (a series per resolution, told apart by their particle numbers)")
    lasts, results = [e[1] for e in entries], [e[2] for e in entries]
    slab = results[0].summary.get("coordinate") != "r"
    _consistent(lasts, results, slab or prob.region_per_file)
    files = []
    for extra, snap, res in entries:
        sm = res.summary
        values = {quantity_key(q): (sm[quantity_key(q)] if q in L1S else extra.get(q, sm.get(q))) for q in measured}
        values.update({f"{q}_floor": sm[f"{q}_floor"] for q in measured if sm.get(f"{q}_floor") is not None})
        files.append({"file": str(snap.path), "code": snap.code, "n": int(sm["n"]), "n_total": int(sm["n_total"]),
                      "resolution": _resolution(res, snap), "time": sm["time"], "gamma": sm["gamma"],
                      "dim": snap.dim, **values})
    order = np.argsort([f["resolution"] for f in files], kind="stable")
    files = [files[k] for k in order]
    results = [results[k] for k in order]
    resolutions = [f["resolution"] for f in files]
    notes = sorted({n for r in results for n in r.summary.get("notes", [])})
    if len(set(np.round(resolutions, 9))) < len(resolutions):
        raise ValueError("two snapshots have the same resolution: a convergence study needs distinct resolutions")
    source = "given with --expect-order"
    if band is None:
        band = prob.converge_band(snaps[0].dim)
        source = f"the suite's band for {prob.name} in {snaps[0].dim}-D: {band.source}"
    orders, failures, status = {}, [], {}
    for q in measured:
        # a file whose error sits within FLOOR_MARGIN of its noise floor (where the problem
        # measures one: a wave's mode) is left out of the fit, as in the suite
        resolved = [k for k, f in enumerate(files) if above_floor(f[quantity_key(q)], f.get(f"{q}_floor"))]
        res_q = [resolutions[k] for k in resolved]
        errs = [files[k][quantity_key(q)] for k in resolved]
        o, se = fit_order(res_q, errs) if len(resolved) >= 2 else (None, None)
        orders[q] = {"order": o, "se": se, "local": local_orders(res_q, errs), "resolved_files": len(resolved)}
        if len(resolved) < len(files):
            notes.append(f"{q}: {len(files) - len(resolved)} file(s) left out of the fit, their error within "
                         f"{FLOOR_MARGIN:g}x its noise floor (the code's precision)")
    for q in quantities:
        o, se = orders[q]["order"], orders[q]["se"]
        if o is None and orders[q]["resolved_files"] < 2 and len(files) >= 2:
            status[q] = "inconclusive"
            notes.append(f"order_{q}: inconclusive: precision: fewer than two files resolve the error above the "
                         "noise floor")
        elif o is None:
            failures.append({"quantity": q, "kind": "order",
                             "message": f"order_{q}: no order (an error is zero or not finite)"})
        else:
            status[q] = band.status(o, se)
            sd = "" if se is None else f" ± {se:.2f}"
            if status[q] == "fail":
                failures.append({"quantity": q, "kind": "order", "message":
                                 f"order_{q} = {o:.2f}{sd} below the expected [{band.lo:g}, {band.hi:g}]"})
            elif status[q] == "above band":
                notes.append(f"order_{q} = {o:.2f}{sd} is above the expected [{band.lo:g}, {band.hi:g}]: "
                             "pre-asymptotic or errors cancelling; a finer file would settle it (not a failure)")
    for q, limit in (max_l1 or {}).items():
        for f in files:
            if not f[quantity_key(q)] <= limit:
                failures.append({"quantity": q, "kind": "max_l1", "message": f"{Path(f['file']).name}: "
                                 f"{quantity_key(q)} = {f[quantity_key(q)]:.3e} above --max-l1 {limit:g}"})
    if len(files) == 2:
        notes.append("two files give an order without an uncertainty; three or more give its standard error")
    return ConvergenceStudy(prob.name, files, orders, band, source, quantities, dict(max_l1 or {}), failures,
                            results, notes, measured, status)


# -- the reference's ladder in the same set-up --------------------------------------------
def reference_ladder(study, snaps, cache_dir, progress=False):
    """Run the reference at the files' particle numbers in their set-up (cached), where
    the problem has such a set-up, and measure it the same way: a list of
    {n, resolution, l1_*} or None."""
    prob = problem_for(study.problem, snaps[0].dim)
    setups = prob.reference_setup(study, snaps)
    if setups is None:
        return None
    from verification.studies.suite import run_suite

    specs = [prob.spec("converge_reference", {}, **params) for params, _ in setups]
    runs = run_suite(specs, cache_dir.parent, jobs=1, progress=progress)
    out = []
    for r, (params, region_volume) in zip(runs, setups):
        if "errors" not in r:
            continue
        e = r["errors"]
        # as the files' resolution: particles per unit length in the region, (N / V)^(1/dim)
        dim = int(params.get("dim", 1))
        out.append({"n": r["n"], "resolution": (e["n_compared"] / region_volume) ** (1.0 / dim),
                    **{f"l1_{q}": e[f"l1_{q}"] for q in L1S}})
    return out


def plot_convergence(study, path, reference=None):
    from verification.output.plotting import pyplot, save_png

    plt = pyplot()
    fig, axes = plt.subplots(1, len(study.measured), figsize=(4.4 * len(study.measured), 3.8),
                             constrained_layout=True, squeeze=False)
    axes = axes[0]
    code = study.files[0]["code"]
    res = np.array([f["resolution"] for f in study.files])
    for ax, q in zip(axes, study.measured):
        e = np.array([f[quantity_key(q)] for f in study.files])
        o = study.orders[q]
        label = f"{code}: order {o['order']:.2f}" if o["order"] is not None else code
        ax.loglog(res, e, "o-", color="C0", label=label)
        if o["order"] is not None:
            ax.loglog(res, e[-1] * (res / res[-1]) ** (-o["order"]), ":", color="C0", lw=1)
        if reference and q in L1S:
            rr = np.array([r["resolution"] for r in reference])
            re_ = np.array([r[f"l1_{q}"] for r in reference])
            ro, _ = fit_order(rr, re_)
            ax.loglog(rr, re_, "s--", color="C1", label="sphverify reference" + (f": order {ro:.2f}" if ro else ""))
        # the band's slopes through the coarsest point
        for slope, ls in ((study.band.lo, "-"), (study.band.hi, "-")):
            ax.loglog(res, e[0] * (res / res[0]) ** (-slope), ls, color="0.8", lw=0.8)
        ax.set_xlabel("resolution (particles per unit length in the region)")
        ax.set_ylabel(f"L1 {q}" if q in L1S else q.replace("_", " "))
        ax.set_title(f"{q}" + (" (judged)" if q in study.quantities else ""), fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    verdict = study.verdict.upper() if study.passed else "FAIL"
    fig.suptitle(f"{study.problem}: error against resolution, {verdict} (grey: expected slopes "
                 f"{study.band.lo:g} and {study.band.hi:g}; dotted: fit)", fontsize=10)
    return save_png(fig, path, dpi=110)


def plot_profiles(study, path):
    from verification.output.plotting import pyplot, save_png

    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    labels = {"rho": "density", "u": study.results[0].summary.get("velocity", "velocity"), "p": "pressure"}
    for k, (f, res) in enumerate(zip(study.files, study.results)):
        reg = res.region
        for ax, q in zip(axes, L1S):
            ax.plot(res.s[reg], res.values[q][reg], ".", ms=1.5, color=f"C{k}", label=f"N = {f['n_total']}")
    for ax, q in zip(axes, L1S):
        curve = study.results[-1].curve
        ax.plot(curve["s"], curve[q], "-", color="k", lw=1.0, label="exact")
        ax.set_xlabel(study.results[0].summary.get("coordinate", "x"))
        ax.set_ylabel(labels[q])
    axes[0].legend(fontsize=7, markerscale=4)
    fig.suptitle(f"{study.problem}: every resolution over the exact solution (t = {study.files[0]['time']:.4g})",
                 fontsize=10)
    return save_png(fig, path, dpi=110)


def write_converge_report(study, out_dir, reference=None):
    from verification.output.jsonio import atomic_write_text, dumps, ensure_folder

    out_dir = ensure_folder(out_dir)
    plots = ensure_folder(out_dir / "plots")
    plot_convergence(study, plots / "convergence.png", reference)
    plot_profiles(study, plots / "profiles.png")
    d = study.as_dict()
    lines = [f"# sphverify converge: {study.problem}", "",
             f"Verdict: **{study.verdict if study.passed else 'FAIL'}**. Expected order [{study.band.lo:g}, "
             f"{study.band.hi:g}] for {', '.join(study.quantities)} ({study.band_source}); an order is accepted "
             "within min(2 se, 0.2) of the band.", "",
             "Resolution: particles per unit length in the comparison region, (N_region / V_region)^(1/dim). "
             "Errors: the volume-weighted L1 of `sphverify check` over the same region.", "",
             "| file | code | N | N in region | resolution | " + " | ".join(quantity_key(q) for q in study.measured)
             + " |", "|---|---|---|---|---|" + "---|" * len(study.measured)]
    for f in study.files:
        lines.append(f"| {Path(f['file']).name} | {f['code']} | {f['n_total']} | {f['n']} | {f['resolution']:.4g} | "
                     + " | ".join(f"{f[quantity_key(q)]:.4e}" for q in study.measured) + " |")
    lines += ["", "| quantity | order | standard error | local orders | judged |", "|---|---|---|---|---|"]
    for q in study.measured:
        o = study.orders[q]
        loc = ", ".join("-" if v is None else f"{v:.2f}" for v in o["local"])
        lines.append(f"| {q} | {'-' if o['order'] is None else format(o['order'], '.3f')} | "
                     f"{'-' if o['se'] is None else format(o['se'], '.3f')} | {loc} | {'yes' if q in study.quantities else 'no'} |")
    if study.failures:
        lines += ["", "Failures:", ""] + [f"* {m}" for m in study.messages()]
    if reference:
        lines += ["", "The reference solver in the same set-up, at the same particle numbers:", "",
                  "| N | resolution | L1 rho | L1 u | L1 p |", "|---|---|---|---|---|"]
        for r in reference:
            lines.append(f"| {r['n']} | {r['resolution']:.4g} | {r['l1_rho']:.4e} | {r['l1_u']:.4e} | {r['l1_p']:.4e} |")
        d["reference"] = reference
    for n in study.notes:
        lines.append(f"\nNote: {n}")
    lines += ["", "![convergence](plots/convergence.png)", "", "![profiles](plots/profiles.png)", ""]
    atomic_write_text(out_dir / "index.md", "\n".join(lines))
    atomic_write_text(out_dir / "results.json", dumps(d))
    return d
