"""The suite's generic figures, drawn from its runs (dicts as :func:`verification.studies.
suite.execute` returns them): a run's profiles over the exact solution, the L1 errors of
each configuration against resolution, error against wall time, and energy over time.
A problem's own figures are drawn by its module."""
from __future__ import annotations

import numpy as np

from verification.checks.precision import FLOOR_MARGIN, above_floor

from verification.checks.verdict import fit_order
from verification.output.plotting import pyplot, save_png

__all__ = ["plot_profiles", "plot_l1_convergence", "ladder_axis", "plot_work_precision", "plot_conservation",
           "orders_of", "plot_consistency"]

QUANTITY_NAMES = {"l1_rho": "L1 density error", "l1_u": "L1 velocity error"}


def orders_of(runs, key):
    """The fitted order of the error ``key`` over the runs that have it."""
    ok = [r for r in runs if "errors" in r and key in r["errors"]]
    return fit_order([r["resolution"] for r in ok], [r["errors"][key] for r in ok])


def plot_profiles(title, runs, path):
    """Density, velocity and pressure of each run's particles over the exact profile: a
    row per run (a dict, or a list of them: the reference's finest run and each other
    code's, each in its own frame)."""
    runs = [runs] if isinstance(runs, dict) else list(runs)
    plt = pyplot()
    fig, grid = plt.subplots(len(runs), 3, figsize=(13, 3.6 * len(runs)), constrained_layout=True, squeeze=False)
    for axes, run in zip(grid, runs):
        pr, ex = run["profile"], run["exact_profile"]
        who = (run["adapter"].split(":")[-1] if run.get("adapter") else run.get("code") or "reference")
        for ax, key, lab in zip(axes, ("rho", "u", "p"), ("density", pr["velocity"], "pressure")):
            ax.plot(pr["s"], pr[key], ".", ms=2, color="C0", label=f"{who}, N = {run['n']}, n = {run['resolution']:g}")
            ax.plot(ex["s"], ex[key], "-", color="k", lw=1, label="exact")
            ax.set_xlabel(pr["coordinate"])
            ax.set_ylabel(lab)
        axes[0].legend(fontsize=8)
    fig.suptitle(f"{title}: finest run{'s' if len(runs) > 1 else ''}, t = {runs[0]['t_end']:.3g}", fontsize=10)
    save_png(fig, path)


def ladder_axis(ax, labels):
    """x axis ticked at every resolution the configurations ran."""
    ladder = sorted({r["resolution"] for runs in labels.values() for r in runs})
    ax.xaxis.set_minor_formatter(pyplot().NullFormatter())
    ax.set_xticks(ladder)
    ax.set_xticklabels([f"{v:g}" for v in ladder])
    ax.set_xlabel("n (particles per unit length)")


def plot_l1_convergence(title, labels, path, keys=("l1_rho", "l1_u", "l1_p"), what="volume-weighted"):
    """L1 of density, velocity and pressure (or the errors ``keys``) against resolution, a
    line per configuration with its fitted slope (dotted)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), constrained_layout=True)
    for ax, key in zip(axes, keys):
        for k, (label, runs) in enumerate(sorted(labels.items())):
            ok = [r for r in runs if "errors" in r and r["errors"].get(key) is not None]
            if not ok:
                continue
            n = np.array([r["resolution"] for r in ok])
            e = np.array([r["errors"][key] for r in ok])
            # a run whose error sits within FLOOR_MARGIN of its noise floor (where one is
            # measured) is drawn hollow and left out of the fitted slope, as the verdict does
            resolved = np.array([above_floor(r["errors"][key], r["errors"].get(f"{key}_floor")) for r in ok])
            order, se = orders_of([r for r, keep in zip(ok, resolved) if keep], key)
            txt = f"{label}: order {order:.2f}" if order is not None else label
            ax.loglog(n, e, "-", color=f"C{k}")
            ax.loglog(n[resolved], e[resolved], "o", color=f"C{k}", label=txt)
            if not resolved.all():
                ax.loglog(n[~resolved], e[~resolved], "o", mfc="none", color=f"C{k}")
            if order is not None:
                last = np.flatnonzero(resolved)[-1]
                ref = e[last] * (n / n[last]) ** (-order)
                ax.loglog(n, ref, ":", color=f"C{k}", lw=1)
        ys = [r["errors"][key] for runs in labels.values() for r in runs if "errors" in r and r["errors"].get(key)]
        if ys and max(ys) < 3 * min(ys):  # a flat error: show it flat over a decade, not as a zoom on round-off
            ax.set_ylim(min(ys) / 3, max(ys) * 3)
            ax.yaxis.set_minor_formatter(pyplot().NullFormatter())
        ladder_axis(ax, labels)
        ax.set_ylabel(key.replace("_", " ") + f" ({what})")
        if ax.get_legend_handles_labels()[0]:  # (every run failed: nothing to label)
            ax.legend(fontsize=7)
        ax.grid(True, which="both", alpha=0.3)
    hollow = any(r["errors"].get(f"{key}_floor") is not None for runs in labels.values() for r in runs
                 if "errors" in r for key in keys)
    fig.suptitle(f"{title}: error against resolution (dotted: fitted slope"
                 + (f"; hollow: within {FLOOR_MARGIN:g}x the noise floor, left out of the fit" if hollow else "") + ")", fontsize=10)
    save_png(fig, path)


def _two_and_five(x, _pos=None):
    """A log axis's minor tick label: ``x`` in plain numbers where its leading digit is 2 or 5."""
    if x <= 0:
        return ""
    lead = x / 10.0 ** np.floor(np.log10(x) + 1e-9)
    return f"{x:g}" if round(lead) in (2, 5) and abs(lead - round(lead)) < 1e-6 else ""


def plot_work_precision(name, labels, path, key="l1_rho", ylabel=None, point_text=None):
    """Error ``key`` against wall time, a line per configuration; the points of the line
    with the most runs are labelled with their particle numbers, or ``point_text(run)``
    (a time-step ladder's step) (a ladder whose coarsest run has the least error, before
    the asymptotic range, reads as such only with them; the configurations share their
    ladders, so one line's labels serve)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.2), constrained_layout=True)
    lines = [(label, [r for r in runs if key in r.get("errors", {})]) for label, runs in sorted(labels.items())]
    named = max(range(len(lines)), key=lambda k: len(lines[k][1]), default=None)
    for k, (label, ok) in enumerate(lines):
        if ok:
            ax.loglog([r["wall_s"] for r in ok], [r["errors"][key] for r in ok], marker="o", color=f"C{k % 10}",
                      ls="-" if k < 10 else "--", label=label)
        if k == named:
            for r in ok:
                text = point_text(r) if point_text is not None else (None if r.get("n") is None else f"N = {r['n']}")
                if text:
                    ax.annotate(text, (r["wall_s"], r["errors"][key]), textcoords="offset points",
                                xytext=(5, 5), fontsize=7, color=f"C{k % 10}")
    ax.set_xlabel("wall time (s)")
    # minor ticks labelled at 2 and 5 only, in plain numbers (all eight, in powers of ten,
    # run into each other where the times span about a decade)
    ax.xaxis.set_minor_formatter(pyplot().FuncFormatter(_two_and_five))
    ax.tick_params(axis="x", which="minor", labelsize=7)
    ax.set_ylabel(ylabel or QUANTITY_NAMES.get(key, key))
    ax.set_title(f"work-precision: {name}", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    save_png(fig, path)


def plot_conservation(by, path):
    """Energy error over time of the finest default run of each problem."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.5), constrained_layout=True)
    for k, (prob, labels) in enumerate(sorted(by.items())):
        runs = labels.get("default") or next(iter(labels.values()))
        run = runs[-1]
        if "energy_history" not in run:
            continue
        t = np.array(run["energy_history"]["t"])
        dE = np.abs(np.array(run["energy_history"]["dE"]))
        if t.size and t[-1] > 0:
            ax.semilogy(t / t[-1], np.maximum(dE, 1e-17), color=f"C{k % 10}", label=prob,
                        ls="-" if k < 10 else "--")
    ax.set_xlabel("t / t_end")
    ax.set_ylabel("|E(t) - E(0)| / |E(0)|")
    ax.set_title("energy conservation of the finest default run of each problem", fontsize=10)
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, ncol=2)
    save_png(fig, path)


def plot_consistency(studies, path, title="consistency of the SPH estimates (manufactured fields)"):
    """The density error (bias removed), the acceleration error and the density bias of
    each study (``{label: [consistency.Point]}``) against resolution: lattice solid, glass
    dashed, with slope 2 through each lattice's finest point."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2), constrained_layout=True)
    for k, (label, points) in enumerate(sorted(studies.items())):
        for layout, style in (("lattice", "o-"), ("glass", "s--")):
            pts = [p for p in points if p.layout == layout]
            if not pts:
                continue
            n = np.array([p.n for p in pts], float)
            for ax, key in zip(axes, ("rho_error", "acc_error", "bias")):
                y = np.abs([getattr(p, key) for p in pts])
                ax.loglog(n, np.maximum(y, 1e-17), style, color=f"C{k}", ms=4,
                          label=f"{label} ({layout})" if key == "rho_error" else None)
                if layout == "lattice" and key != "bias":
                    ax.loglog(n, y[-1] * (n / n[-1]) ** -2.0, ":", color="0.6", lw=0.8)
    for ax, name in zip(axes, ("density error, bias removed: rms(rho / (rho_exact (1 + bias)) - 1)",
                               "acceleration error: rms|a - a_exact| / rms|a_exact|",
                               "density bias |<rho> - 1| at uniform density")):
        ax.set_xlabel("particles per unit length n")
        ax.set_title(name, fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{title}; dotted: slope 2", fontsize=10)
    save_png(fig, path)
