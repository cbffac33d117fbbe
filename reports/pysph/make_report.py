"""Write reports/pysph/index.md from the committed JSON of the PySPH runs (by hand, in the
PySPH environment of the README's "PySPH" section):

    sphverify properties --adapter verification.adapters.pysph:PySPHGasD --dim 1,2,3 \\
        --formulation entropy --json > reports/pysph/properties_entropy.json
    sphverify properties --adapter verification.adapters.pysph:PySPHGasD --dim 1,2,3 \\
        --formulation energy --json > reports/pysph/properties_energy.json
    sphverify suite --adapter verification.adapters.pysph:PySPHGasD \\
        --problems sod,noh1d,soundwave1d --out reports/pysph/suite
    sphverify suite --adapter verification.adapters.pysph:PySPHGasDLatticeExact \\
        --problems soundwave1d --out reports/pysph/suite_k1
    sphverify properties --adapter verification.adapters.pysph:PySPHGasDNoConduction --dim 1,2,3 \\
        --formulation entropy --properties entropy,no_viscosity_without_approach,viscosity_acts \\
        --no-variational --json > reports/pysph/properties_no_conduction.json
    python reports/pysph/make_report.py
"""
import json
from pathlib import Path

HERE = Path(__file__).resolve().parent

NOTES = {
    "entropy and no_viscosity_without_approach": "fail with PySPH's defaults, by design: MPM's artificial "
        "conductivity (alpha2 = 0.1, Price 2008) moves heat down thermal-energy gradients whatever the pairs' "
        "approach, so some particles' entropy falls and a pure expansion or rotation is heated and cooled. With "
        "alpha2 = 0 (`verification.adapters.pysph:PySPHGasDNoConduction`) both pass to round-off "
        "(properties_no_conduction.json; tests/codes/test_pysph_adapter.py asserts both halves of this finding)",
    "entropy (inviscid)": "PySPH evolves e; the adapter derives dA/dt from PySPH's ae with and without its "
        "dissipative terms, so the inviscid half of the entropy property holds by construction and says "
        "nothing about PySPH",
    "viscosity_acts": "holds: a first version of the adapter set only the scheme's alpha1_min, which MPM does not "
        "read (it reads the particles' alpha1), and ran PySPH without viscosity; the suite's Sod rows did not "
        "converge (L1 rho 1.9e-2 to 1.3e-2 over n = 100..800) and this property was added to catch that",
    "switch": "not applicable: the MPM scheme as run here declares no instantaneous switch",
    "angular_momentum": "1-D: not applicable",
}


def _cell(text):
    return text.replace("|", "\\|")  # a literal bar inside a markdown table cell


def _fmt(v):
    return "-" if v is None else f"{v:.2e}"


def properties_table(path):
    d = json.loads(path.read_text())
    rows = ["| dim | property | verdict | worst | tolerance | measure |", "|---|---|---|---|---|---|"]
    for r in d["results"]:
        verdict = "pass" if r["passed"] else "**FAIL**"
        rows.append(f"| {r['dim']} | {r['name']} | {verdict} | {_fmt(r.get('worst'))} | {_fmt(r.get('tolerance'))} | "
                    f"{_cell(r.get('message') or '')} |")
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
        lines.append(f"| {v['problem']} | {v['label']} | {v['verdict']} | {order} | {_cell(bad)} |")
    return "\n".join(lines) + "\n\nThe full report: [suite/index.md](suite/index.md)."


def main():
    parts = ["# PySPH through the sphverify adapter", "",
             "PySPH 1.0b2, `GasDScheme` (MPM: grad-h SPH, Morris-Monaghan viscosity, Price's artificial "
             "conductivity), cubic spline, `kernel_factor` 1.2, `h` iterated to 1e-10, through "
             "`verification.adapters.pysph:PySPHGasD` (conventions in that module and the README). "
             "Regenerate with the commands in `make_report.py`.", ""]
    for form in ("entropy", "energy", "no_conduction"):
        path = HERE / f"properties_{form}.json"
        if not path.exists():
            continue
        name, passed, total, table = properties_table(path)
        title = "without artificial conductivity" if form == "no_conduction" else f"{form} formulation"
        parts += [f"## Properties, {title} ({name}): {passed} of {total} pass", "", table, ""]
    parts += ["## Notes on the properties", ""] + [f"* **{k}**: {v}." for k, v in NOTES.items()] + [""]
    parts += ["## The suite through the adapter (harness kick-drift-kick, PySPH's derivatives)", "",
              suite_summary(HERE / "suite"), "",
              "The sound wave (amplitude 1e-6) is judged on its mode with the code's mean state removed. At "
              "PySPH's example `kernel_factor` 1.2 M4's SPH density of a uniform 1-D lattice is biased by 1.76e-3 "
              "(a support of 2.4 spacings), 1800 times the wave: that bias is reported as `lattice_bias_rho`, not "
              "charged to the wave (the particle L1 it floored, order 0.00, failed the row before). It still shows "
              "in the wave: a density 1.76e-3 high makes the sound speed about 6e-4 fast, a phase error of ~4e-3 "
              "rad per period that no resolution removes, so the local orders fall from 1.76 to 1.32 by n = 128 "
              "(fitted 1.62, inside the band at its edge). At `kernel_factor` 1.0 (support 2 spacings, where the "
              "lattice density is exact; `verification.adapters.pysph:PySPHGasDLatticeExact`) the row converges at "
              "second order throughout:", "",
              suite_summary(HERE / "suite_k1").replace("suite/index.md", "suite_k1/index.md"), ""]
    (HERE / "index.md").write_text("\n".join(parts))
    print(f"wrote {HERE / 'index.md'}")


if __name__ == "__main__":
    main()
