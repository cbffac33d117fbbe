"""Verdicts: expected bands, `sphverify converge` on real ladders, suite exit status,
baselines, and the suite through an adapter (reproducing the reference, catching the
broken variants)."""
import json
from pathlib import Path

import numpy as np
import pytest

from verification.cli import main
from verification.readers import read_snapshot
from verification.studies import suite
from verification.studies.converge import converge
from verification import problems
from verification.checks.verdict import local_orders
from verification.problems.shared import SHOCK
from verification.studies.verdicts import compare_baseline


def judge_row(problem, label, runs):
    return problems.get(problem).judge(label, runs)

DATA = Path(__file__).resolve().parents[1] / "data"
SWIFT = [DATA / "swift" / f"sodshock_1d_{n}.hdf5" for n in (450, 900, 1800)]
PYSPH = DATA / "pysph" / "sod_shocktube_adke_720.npz"


def fake_runs(problem, orders, ns=(100, 200, 400), c=1.0, momentum=1e-16, **extra):
    """Runs whose L1 errors (and a sound wave's mode errors, which it is judged on) fall
    exactly at the given orders (rho, u, p)."""
    runs = []
    for n in ns:
        err = {f"{kind}_{q}": c * n ** -o for q, o in zip(("rho", "u", "p"), orders) for kind in ("l1", "wave")}
        err.update(extra.get("errors", {}))
        runs.append({"problem": problem, "label": "default", "resolution": float(n), "n": n,
                     "errors": err, "conservation": {"momentum": momentum, "energy": 1e-5, "angular_momentum": 0.0},
                     "support_radius": extra.get("support", 0.01)})
    return runs


def test_band_verdicts_pass_and_fail():
    assert judge_row("sod", "default", fake_runs("sod", (1.0, 0.9, 0.95))).verdict == "pass"
    low = judge_row("sod", "default", fake_runs("sod", (0.3, 0.9, 0.95)))
    assert low.verdict == "fail" and low.failures()[0].name == "order_rho"
    high = judge_row("soundwave1d", "default", fake_runs("soundwave1d", (1.0, 2.0, 2.0)))
    assert high.verdict == "fail"  # first order where second is expected
    assert judge_row("soundwave1d", "default", fake_runs("soundwave1d", (2.0, 1.9, 2.0))).verdict == "pass"


def test_momentum_and_failed_runs_fail_a_row():
    assert judge_row("sod", "default", fake_runs("sod", (1, 1, 1), momentum=1e-6)).verdict == "fail"
    runs = fake_runs("sod", (1, 1, 1))
    runs.append({"problem": "sod", "label": "default", "resolution": 800.0, "failed": "run stopped: NaN"})
    v = judge_row("sod", "default", runs)
    assert v.verdict == "fail" and "NaN" in v.failures()[0].message
    # walls push the gas: not judged on momentum
    assert judge_row("sod_vs_pysph", "default", fake_runs("sod_vs_pysph", (1, 1, 1), ns=(1280, 5120),
                                                          momentum=1.0)).verdict == "pass"


def test_not_asymptotic_blast_and_its_reason():
    coarse = fake_runs("sedov2d", (0.1, 0.1, 0.1), ns=(24, 32, 48),
                       errors={"shock_radius_exact": 0.3, "shock_radius": 0.31}, support=0.1)
    v = judge_row("sedov2d", "default", coarse)
    assert v.verdict == "not asymptotic" and "kernel support radii" in v.checks[0].message
    fine = fake_runs("sedov2d", (0.1, 0.9, 0.9), ns=(24, 32, 48), errors={"shock_radius_exact": 0.3, "shock_radius": 0.305}, support=0.01)
    assert judge_row("sedov2d", "default", fine).verdict == "fail"  # asymptotic, and order 0.1 is too low


def test_slack_is_two_standard_errors_at_most_0_2():
    n = np.array([100, 200, 400, 800])
    noisy = n**-0.3 * np.array([1.0, 1.3, 0.8, 1.1])
    runs = [{"problem": "sod", "label": "x", "resolution": float(k), "n": int(k), "conservation": {},
             "errors": {"l1_rho": e, "l1_u": k**-1.0, "l1_p": k**-1.0}} for k, e in zip(n, noisy)]
    v = judge_row("sod", "x", runs)
    o = v.orders["rho"]
    assert o["se"] > 0.1 and v.verdict == "fail"  # 0.3 + min(2 se, 0.2) is still below 0.6
    ok = [dict(r, errors=dict(r["errors"], l1_rho=r["errors"]["l1_rho"] * r["resolution"] ** -0.3)) for r in runs]
    assert judge_row("sod", "x", ok).verdict == "pass"  # 0.6 with the same noise: inside


def test_local_orders():
    assert local_orders([1, 2, 4], [1.0, 0.5, 0.125]) == pytest.approx([1.0, 2.0])


def test_converge_swift_ladder_orders():
    study = converge([read_snapshot(f) for f in SWIFT], "sod")
    assert [f["n_total"] for f in study.files] == [450, 900, 1800]
    assert [f["resolution"] for f in study.files] == pytest.approx([225, 450, 900])
    assert study.orders["rho"]["order"] == pytest.approx(0.86, abs=0.02)  # SWIFT's SPHENIX ~0.85
    assert study.passed and study.band is SHOCK
    # the same numbers as check, file by file
    from verification.studies.check import check_snapshot

    assert study.files[0]["l1_rho"] == check_snapshot(read_snapshot(SWIFT[0]), "sod").summary["l1_rho"]


def test_converge_cli_json_keys_and_exit(tmp_path, capsys):
    files = [str(f) for f in SWIFT]
    assert main(["converge", *files, "--problem", "sod", "--json", "--junit", str(tmp_path / "c.xml")]) == 0
    doc = json.loads(capsys.readouterr().out)
    for key in ("problem", "files", "order_rho", "order_rho_se", "order_u", "order_u_se", "order_p", "order_p_se",
                "expect_order", "verdict"):
        assert key in doc
    assert doc["verdict"] == "pass" and doc["expect_order"] == [0.6, 1.2]
    assert set(doc["files"][0]) >= {"file", "n", "resolution", "l1_rho", "l1_u", "l1_p", "time"}
    assert (tmp_path / "c.xml").read_text().count("<testcase") == 3
    # a band the code does not meet fails, with exit 1
    assert main(["converge", *files, "--problem", "sod", "--expect-order", "1.5:2.5"]) == 1
    assert main(["converge", *files, "--problem", "sod", "--max-l1", "rho=2e-3"]) == 1


def test_converge_report_with_reference_ladder(tmp_path):
    out = tmp_path / "rep"
    assert main(["converge", *map(str, SWIFT[:2]), "--problem", "sod", "--out", str(out)]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert [r["n"] for r in doc["reference"]] == [450, 900]  # the reference at SWIFT's particle numbers
    assert doc["reference"][0]["l1_rho"] < doc["files"][0]["l1_rho"]
    for name in ("convergence.png", "profiles.png"):
        assert (out / "plots" / name).stat().st_size > 10000


@pytest.mark.parametrize("argv, text", [
    (["converge", str(SWIFT[0]), "--problem", "sod"], "at least two"),
    (["converge", str(SWIFT[0]), str(SWIFT[0]), "--problem", "sod"], "twice"),
    (["converge", str(SWIFT[0]), str(PYSPH), "--problem", "sod"], "differs"),
    (["converge", *map(str, SWIFT), "--problem", "sod", "--expect-order", "1.2:0.6"], "LO <= HI"),
    (["converge", *map(str, SWIFT), "--problem", "sod", "--expect-order", "nan:1"], "LO:HI"),
    (["converge", *map(str, SWIFT), "--problem", "sod", "--quantity", "rho,q"], "--quantity"),
    (["converge", *map(str, SWIFT), "--problem", "sod", "--max-l1", "rho=nan"], "finite"),
])
def test_converge_bad_input(argv, text, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert text in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_converge_pysph_layout_ladder(tmp_path):
    """PySPH-format files (npz, walls at +-0.5, gamma 1.4, t 0.15) at three resolutions,
    written from reference runs: the reader, the region and the order."""
    from reference import runner, scenes

    files = []
    for total in (360, 720, 1440):
        sc = scenes.get_scene("sod", n=total * 16 // 9, layout="walls", t_end=0.15)
        s = runner.run_scene(sc, runner.make_config(sc)).state
        arrays = {"x": s.x[:, 0], "u": s.v[:, 0], "rho": s.rho, "p": s.P, "e": s.u, "m": s.m, "h": s.h / 2,
                  "tag": np.zeros(s.n, int)}
        particles = np.empty((), dtype=object)
        particles[()] = {"fluid": {"arrays": arrays, "properties": {}, "constants": {}}}
        solver = np.empty((), dtype=object)
        solver[()] = {"t": 0.15, "dt": 1e-4, "count": 1}
        f = tmp_path / f"sod_{total}.npz"
        np.savez(f, version=2, particles=particles, solver_data=solver)
        files.append(read_snapshot(f))
    study = converge(files, "sod", gamma=1.4)
    assert [f["code"] for f in study.files] == ["PySPH"] * 3
    assert study.results[0].summary["region"] == [-0.4, 0.4]
    assert 0.8 < study.orders["rho"]["order"] < 1.2 and study.passed


# -- the suite's exit status, baselines, adapters ----------------------------------------
def test_suite_exit_status_and_junit(tmp_path, capsys):
    out = tmp_path / "s"
    code = main(["suite", "--problems", "soundwave1d,sod_masses", "--out", str(out), "--no-progress",
                 "--junit", str(tmp_path / "s.xml")])
    assert code == 0
    doc = json.loads((out / "results.json").read_text())
    assert doc["passed"] and {v["verdict"] for v in doc["verdicts"]} == {"pass"}
    xml = (tmp_path / "s.xml").read_text()
    assert xml.count("<testcase") == len(doc["verdicts"]) and 'failures="0"' in xml
    # the same results as baseline pass; a baseline with smaller errors is a regression
    assert main(["suite", "--problems", "soundwave1d,sod_masses", "--out", str(out), "--no-progress",
                 "--baseline", str(out / "results.json")]) == 0
    better = json.loads((out / "results.json").read_text())
    for r in better["runs"]:
        if r["problem"] == "sod_masses":
            r["errors"]["l1_rho"] *= 0.9
    (tmp_path / "better.json").write_text(json.dumps(better))
    assert main(["suite", "--problems", "soundwave1d,sod_masses", "--out", str(out), "--no-progress",
                 "--baseline", str(tmp_path / "better.json"), "--junit", str(tmp_path / "b.xml")]) == 1
    assert "REGRESSION" in capsys.readouterr().out
    assert "<failure" in (tmp_path / "b.xml").read_text()


def test_baseline_drift_growth():
    run = fake_runs("sod", (1, 1, 1), ns=(100,))[0]
    base = {"runs": [json.loads(json.dumps(run))]}
    assert compare_baseline([run], base, 0.02)[0]["status"] == "pass"
    run["conservation"]["energy"] = 1e-3  # was 1e-5: 100x
    assert compare_baseline([run], base, 0.02)[0]["status"] == "fail"
    run["conservation"]["energy"] = 1e-5
    run["conservation"]["momentum"] = 5e-14  # round-off both ways: not a regression
    assert compare_baseline([run], base, 0.02)[0]["status"] == "pass"


def test_committed_quick_report_is_a_passing_baseline():
    doc = json.loads((Path(__file__).resolve().parents[2] / "reports" / "quick" / "results.json").read_text())
    assert doc["passed"]
    runs = [r for r in doc["runs"] if r["problem"] == "sod" and r["label"] == "default"]
    assert all(c["status"] == "pass" for c in compare_baseline(runs, doc, 0.02))


@pytest.mark.parametrize("bad", ["[]", "{}", "\x00\x01 random bytes", '{"key": "x"}'])
def test_damaged_cache_entries_are_recomputed(tmp_path, bad):
    spec = suite.spec("soundwave1d", "soundwave", "default", {}, dim=1, n=16, amplitude=1e-6)
    (tmp_path / "cache").mkdir()
    (tmp_path / "cache" / f"{spec.key()}.json").write_text(bad)
    r = suite.run_suite([spec], tmp_path, jobs=1, progress=False)[0]
    assert r["errors"]["l1_rho"] > 0 and "from_cache" not in r


def test_reference_through_the_adapter_reproduces_the_suite():
    specs = [suite.spec("sod", "sod", "default", {}, n=100),
             suite.spec("noh1d", "noh", "default", {}, dim=1, n=50),
             suite.spec("gresho", "gresho", "default", {}, n=16, t_end=0.5),
             suite.spec("uniform", "uniform", "perturb=0.1", {}, dim=2, n=32, perturb=0.1, t_end=0.05)]
    for spec in specs:
        a = suite.execute(spec)
        b = suite.execute(spec, "verification.adapter:ReferenceCode")
        assert a["steps"] == b["steps"]
        for key, val in a["errors"].items():
            assert b["errors"][key] == pytest.approx(val, rel=1e-7, abs=1e-14), (spec.problem, key)
        assert b["conservation"]["energy"] == pytest.approx(a["conservation"]["energy"], rel=1e-5, abs=1e-12)


@pytest.mark.parametrize("broken, problems", [("asymmetric_force", "sod"),
                                              pytest.param("no_grad_h", "sedov2d_dt", marks=pytest.mark.slow),
                                              pytest.param("mass_slip", "sod_masses", marks=pytest.mark.slow)])
def test_suite_through_broken_adapters_fails(tmp_path, broken, problems, capsys):
    code = main(["suite", "--adapter", f"verification.broken:{broken}", "--problems", problems,
                 "--out", str(tmp_path), "--no-progress", "--jobs", "2"])
    assert code == 1, capsys.readouterr().out
    doc = json.loads((tmp_path / "results.json").read_text())
    assert not doc["passed"] and doc["adapter"] == f"verification.broken:{broken}"


def test_suite_adapter_bad_input(capsys):
    assert main(["suite", "--adapter", "no_such_module:X", "--no-progress"]) == 2
    assert main(["suite", "--adapter", "verification.broken:no_grad_h", "--problems", "sod_vs_pysph"]) == 2
    assert "Traceback" not in capsys.readouterr().err
