"""Write reports/pysph/index.md from the committed JSON of the PySPH runs (by hand, in the
PySPH environment of the README's "PySPH" section):

    sphverify properties --adapter verification.adapters.pysph:PySPHGasD --dim 1,2,3 \\
        --formulation entropy --json > reports/pysph/properties_entropy.json
    sphverify properties --adapter verification.adapters.pysph:PySPHGasD --dim 1,2,3 \\
        --formulation energy --json > reports/pysph/properties_energy.json
    sphverify suite --adapter verification.adapters.pysph:PySPHGasD \\
        --problems sod,noh1d,soundwave1d,sedov2d --out reports/pysph/suite
    python reports/pysph/make_report.py
"""
import json
from pathlib import Path

HERE = Path(__file__).resolve().parent

NOTES = {
    "entropy": "not informative for PySPH: it evolves e, and the adapter derives dA/dt from PySPH's ae with and "
               "without its dissipative terms, which is zero without viscosity by construction",
    "switch": "not applicable: the MPM scheme as run here declares no instantaneous switch",
    "angular_momentum": "1-D: not applicable",
}


def _fmt(v):
    return "-" if v is None else f"{v:.2e}"


def properties_table(path):
    d = json.loads(path.read_text())
    rows = ["| dim | property | verdict | worst | tolerance | measure |", "|---|---|---|---|---|---|"]
    for r in d["results"]:
        verdict = "pass" if r["passed"] else "**FAIL**"
        rows.append(f"| {r['dim']} | {r['name']} | {verdict} | {_fmt(r.get('worst'))} | {_fmt(r.get('tolerance'))} | "
                    f"{(r.get('message') or '').replace('|', '/')} |")
    passed = sum(r["passed"] for r in d["results"])
    return d["name"], passed, len(d["results"]), "\n".join(rows)


def suite_summary(folder):
    res = folder / "results.json"
    if not res.exists():
        return "(the suite through the adapter has not been run: see the commands above)"
    d = json.loads(res.read_text())
    lines = ["| problem | configuration | verdict | order rho (band) | failing checks |", "|---|---|---|---|---|"]
    for v in d["verdicts"]:
        o = v.get("orders", {}).get("rho") or {}
        order = f"{o['order']:.2f} ± {o['se']:.2f} {o.get('band')}" if "order" in o else "-"
        bad = "; ".join(c["message"] for c in v.get("checks", []) if c["status"] not in ("pass",))
        lines.append(f"| {v['problem']} | {v['label']} | {v['verdict']} | {order} | {bad.replace('|', '/')} |")
    return "\n".join(lines) + "\n\nThe full report: [suite/index.md](suite/index.md)."


def main():
    parts = ["# PySPH through the sphverify adapter", "",
             "PySPH 1.0b2, `GasDScheme` (MPM: grad-h SPH, Morris-Monaghan viscosity, Price's artificial "
             "conductivity), cubic spline, `kernel_factor` 1.2, `h` iterated to 1e-10, through "
             "`verification.adapters.pysph:PySPHGasD` (conventions in that module and the README). "
             "Regenerate with the commands in `make_report.py`.", ""]
    for form in ("entropy", "energy"):
        path = HERE / f"properties_{form}.json"
        if not path.exists():
            continue
        name, passed, total, table = properties_table(path)
        parts += [f"## Properties, {form} formulation ({name}): {passed} of {total} pass", "", table, ""]
    parts += ["## Notes on the properties", ""] + [f"* **{k}**: {v}." for k, v in NOTES.items()] + [""]
    parts += ["## The suite through the adapter (harness kick-drift-kick, PySPH's derivatives)", "",
              suite_summary(HERE / "suite"), ""]
    (HERE / "index.md").write_text("\n".join(parts))
    print(f"wrote {HERE / 'index.md'}")


if __name__ == "__main__":
    main()
