"""``sphverify converge``: a convergence study of another code's snapshots.

Given snapshots of one problem at increasing resolution, each is judged as ``check``
judges it (same errors, same comparison region); the resolution of a file is its
particles per unit length in the comparison region, ``(N_region / V_region)^(1/dim)``
(``V_region`` the region's geometric volume: the tube segment times the box's cross
section for Sod, the ball or annulus for radial problems, the particles' own volume
``sum m/rho`` where neither is known). The least-squares order of each L1 against
resolution, its standard error and the local orders between successive files are
compared with the band the physics expects (:mod:`.verdicts`), or the one given.

Where the files are a standard Sod set-up that the reference can run (SWIFT's periodic
box [0, 2] or PySPH's tube [-0.5, 0.5]), the report puts the reference's own ladder in
the same set-up, at the same particle numbers, beside the code's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from verification.checks.check import check_snapshot
from verification.studies.verdicts import Band, check_band, fit_order, local_orders

__all__ = ["ConvergenceStudy", "converge", "QUANTITIES"]

QUANTITIES = ("rho", "u", "p")


@dataclass
class ConvergenceStudy:
    problem: str
    files: list        # per file: file, code, n, n_total, resolution, l1_*, time, gamma, dim
    orders: dict       # per quantity: order, se, local
    band: Band
    band_source: str
    quantities: tuple
    max_l1: dict
    failures: list     # per failure: quantity, kind ("order" or "max_l1"), message
    results: list      # the CheckResult of each file (for plots)
    notes: list

    @property
    def passed(self) -> bool:
        return not self.failures

    def messages(self, quantity=None, kind=None) -> list:
        return [f["message"] for f in self.failures
                if (quantity is None or f["quantity"] == quantity) and (kind is None or f["kind"] == kind)]

    def as_dict(self) -> dict:
        d = {"problem": self.problem, "files": self.files}
        for q in QUANTITIES:
            o = self.orders.get(q, {})
            d[f"order_{q}"] = o.get("order")
            d[f"order_{q}_se"] = o.get("se")
            d[f"local_orders_{q}"] = o.get("local")
        d.update(expect_order=[self.band.lo, self.band.hi], band_source=self.band_source,
                 quantities=list(self.quantities), max_l1=self.max_l1 or None,
                 verdict="pass" if self.passed else "fail", failures=self.messages(), notes=self.notes,
                 resolution_definition="particles per unit length in the comparison region, "
                                       "(N_region / V_region)^(1/dim)")
        return d


def _region_volume(res, snap) -> float | None:
    sm = res.summary
    lo, hi = sm["region"]
    dim = snap.dim
    if sm["problem"] in ("sod", "soundwave"):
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


def _consistent(snaps, results):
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
        if r0.get("region") != sm.get("region") and r0["problem"] != "sod":
            raise ValueError(f"{snap.path}: comparison region {sm.get('region')} differs from {first.path}'s "
                             f"{r0.get('region')}")


def converge(snaps, problem, *, band: Band | None = None, quantities=QUANTITIES, max_l1=None, **check_kw):
    """Judge the snapshots ``snaps`` (one problem, increasing resolution). ``band``
    defaults to the expected band of the problem in the files' dimension."""
    if len(snaps) < 2:
        raise ValueError("a convergence study needs at least two snapshots (three for an order with an uncertainty)")
    results = [check_snapshot(s, problem, **check_kw) for s in snaps]
    _consistent(snaps, results)
    files = []
    for snap, res in zip(snaps, results):
        sm = res.summary
        files.append({"file": str(snap.path), "code": snap.code, "n": int(sm["n"]), "n_total": int(sm["n_total"]),
                      "resolution": _resolution(res, snap), "time": sm["time"], "gamma": sm["gamma"],
                      "dim": snap.dim, **{f"l1_{q}": sm[f"l1_{q}"] for q in QUANTITIES}})
    order = np.argsort([f["resolution"] for f in files], kind="stable")
    files = [files[k] for k in order]
    results = [results[k] for k in order]
    resolutions = [f["resolution"] for f in files]
    notes = sorted({n for r in results for n in r.summary.get("notes", [])})
    if len(set(np.round(resolutions, 9))) < len(resolutions):
        raise ValueError("two snapshots have the same resolution: a convergence study needs distinct resolutions")
    source = "given with --expect-order"
    if band is None:
        band = check_band(problem, snaps[0].dim)
        source = f"the suite's band for {problem} in {snaps[0].dim}-D: {band.source}"
    orders, failures = {}, []
    for q in QUANTITIES:
        errs = [f[f"l1_{q}"] for f in files]
        o, se = fit_order(resolutions, errs)
        orders[q] = {"order": o, "se": se, "local": local_orders(resolutions, errs)}
    for q in quantities:
        o, se = orders[q]["order"], orders[q]["se"]
        if o is None:
            failures.append({"quantity": q, "kind": "order",
                             "message": f"order_{q}: no order (an error is zero or not finite)"})
        elif not band.accepts(o, se):
            sd = "" if se is None else f" ± {se:.2f}"
            failures.append({"quantity": q, "kind": "order",
                             "message": f"order_{q} = {o:.2f}{sd} outside the expected [{band.lo:g}, {band.hi:g}]"})
    for q, limit in (max_l1 or {}).items():
        for f in files:
            if not f[f"l1_{q}"] <= limit:
                failures.append({"quantity": q, "kind": "max_l1", "message": f"{Path(f['file']).name}: "
                                 f"l1_{q} = {f[f'l1_{q}']:.3e} above --max-l1 {limit:g}"})
    if len(files) == 2:
        notes.append("two files give an order without an uncertainty; three or more give its standard error")
    return ConvergenceStudy(problem, files, orders, band, source, tuple(quantities), dict(max_l1 or {}), failures,
                            results, notes)


# -- the reference's ladder in the same set-up --------------------------------------------
def reference_setup(study: ConvergenceStudy, snaps):
    """Scene parameters of the reference in the files' Sod set-up, or None when the
    files are not a set-up the reference's scenes have (1-D Sod in SWIFT's periodic box
    [0, 2] or between walls at +-0.5)."""
    if study.problem != "sod" or snaps[0].dim != 1:
        return None
    sm = study.results[0].summary
    left, right = tuple(sm["left"]), tuple(sm["right"])
    gamma, t = float(sm["gamma"]), float(sm["time"])
    s0 = snaps[0]
    if s0.periodic and s0.box is not None and _same(s0.box[0], 2.0) and _same(sm["x0"], 1.0):
        layout, lengths = "periodic", (1.0, 1.0)
    elif not s0.periodic and abs(sm["x0"]) < 1e-9 and _same(sm["region"], [-0.4, 0.4]):
        layout, lengths = "walls", (0.5, 0.5)
    else:
        return None
    out = []
    for f in study.files:
        n = f["n_total"] / (lengths[0] + lengths[1] * right[0] / left[0])
        out.append(dict(n=int(round(n)), gamma=gamma, t_end=t, layout=layout, left=left, right=right))
    return out


def reference_ladder(study, snaps, cache_dir, progress=False):
    """Run the reference at the files' particle numbers in their set-up (cached), and
    measure it the same way: returns a list of {resolution, l1_*} or None."""
    setups = reference_setup(study, snaps)
    if setups is None:
        return None
    from verification.studies.suite import _spec, run_suite

    specs = [_spec("converge_reference", "sod", "default", {}, **p) for p in setups]
    runs = run_suite(specs, cache_dir.parent, jobs=1, progress=progress)
    out = []
    for r in runs:
        if "errors" not in r:
            continue
        e = r["errors"]
        n_region = e["n_compared"]
        reg = 1.0 if dict(r["spec"]["params"]).get("layout", "periodic") == "periodic" else 0.8
        out.append({"n": r["n"], "resolution": n_region / reg, **{f"l1_{q}": e[f"l1_{q}"] for q in QUANTITIES}})
    return out


def plot_convergence(study, path, reference=None):
    from verification.output.plotting import pyplot, save_png

    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    code = study.files[0]["code"]
    res = np.array([f["resolution"] for f in study.files])
    for ax, q in zip(axes, QUANTITIES):
        e = np.array([f[f"l1_{q}"] for f in study.files])
        o = study.orders[q]
        label = f"{code}: order {o['order']:.2f}" if o["order"] is not None else code
        ax.loglog(res, e, "o-", color="C0", label=label)
        if o["order"] is not None:
            ax.loglog(res, e[-1] * (res / res[-1]) ** (-o["order"]), ":", color="C0", lw=1)
        if reference:
            rr = np.array([r["resolution"] for r in reference])
            re_ = np.array([r[f"l1_{q}"] for r in reference])
            ro, _ = fit_order(rr, re_)
            ax.loglog(rr, re_, "s--", color="C1", label="sphverify reference" + (f": order {ro:.2f}" if ro else ""))
        # the band's slopes through the coarsest point
        for slope, ls in ((study.band.lo, "-"), (study.band.hi, "-")):
            ax.loglog(res, e[0] * (res / res[0]) ** (-slope), ls, color="0.8", lw=0.8)
        ax.set_xlabel("resolution (particles per unit length in the region)")
        ax.set_ylabel(f"L1 {q}")
        ax.set_title(f"{q}" + (" (judged)" if q in study.quantities else ""), fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    verdict = "PASS" if study.passed else "FAIL"
    fig.suptitle(f"{study.problem}: L1 against resolution, {verdict} (grey: expected slopes "
                 f"{study.band.lo:g} and {study.band.hi:g}; dotted: fit)", fontsize=10)
    return save_png(fig, path, dpi=110)


def plot_profiles(study, path):
    from verification.output.plotting import pyplot, save_png

    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    labels = {"rho": "density", "u": study.results[0].summary.get("velocity", "velocity"), "p": "pressure"}
    for k, (f, res) in enumerate(zip(study.files, study.results)):
        reg = res.region
        for ax, q in zip(axes, QUANTITIES):
            ax.plot(res.s[reg], res.values[q][reg], ".", ms=1.5, color=f"C{k}", label=f"N = {f['n_total']}")
    for ax, q in zip(axes, QUANTITIES):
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
             f"Verdict: **{'pass' if study.passed else 'FAIL'}**. Expected order [{study.band.lo:g}, "
             f"{study.band.hi:g}] for {', '.join(study.quantities)} ({study.band_source}); an order is accepted "
             "within min(2 se, 0.2) of the band.", "",
             "Resolution: particles per unit length in the comparison region, (N_region / V_region)^(1/dim). "
             "Errors: the volume-weighted L1 of `sphverify check` over the same region.", "",
             "| file | code | N | N in region | resolution | L1 rho | L1 u | L1 p |", "|---|---|---|---|---|---|---|---|"]
    for f in study.files:
        lines.append(f"| {Path(f['file']).name} | {f['code']} | {f['n_total']} | {f['n']} | {f['resolution']:.4g} | "
                     f"{f['l1_rho']:.4e} | {f['l1_u']:.4e} | {f['l1_p']:.4e} |")
    lines += ["", "| quantity | order | standard error | local orders | judged |", "|---|---|---|---|---|"]
    for q in QUANTITIES:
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
