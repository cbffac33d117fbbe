"""The suite: order fitting, caching and resume after interruption, the Dask path, the report."""
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from verification.studies import suite
from verification.cli import main
from verification.studies.report import write_report
from verification import problems
from verification.checks.verdict import fit_order
from verification.problems import spec as _spec
from verification.studies.suite import run_suite


def tiny_study():
    return [_spec("sod", "sod", "default", {}, n=n) for n in (64, 128)] + \
           [_spec("soundwave1d", "soundwave", "default", {}, dim=1, n=n, amplitude=1e-4) for n in (16, 32)]


def test_fit_order_recovers_slope_and_uncertainty():
    n = np.array([100, 200, 400, 800])
    order, se = fit_order(n, 3.0 * n**-1.5)
    assert order == pytest.approx(1.5, abs=1e-12) and se == pytest.approx(0.0, abs=1e-10)
    noisy = 3.0 * n**-1.0 * np.array([1.1, 0.9, 1.1, 0.9])
    order, se = fit_order(n, noisy)
    assert 0.8 < order < 1.2 and se > 0.01
    assert fit_order([100, 200], [1e-2, 5e-3]) == (pytest.approx(1.0), None)


def test_fit_order_leaves_out_errors_that_have_no_logarithm():
    """An error of exactly zero (a rung that is exact), NaN or inf is left out of the fit,
    not turned into log(0) = -inf; with fewer than two rungs left there is no order. The
    standard error by hand: sqrt(sum r^2 / (k - 2) / sum (X - mean X)^2)."""
    n = np.array([100, 200, 400, 800, 1600])
    err = 3.0 * n**-2.0 * np.array([1.0, 1.0, 1.2, 1.0, 1.0])
    for bad in (0.0, np.nan, np.inf):
        with_bad = err.copy()
        with_bad[1] = bad
        assert fit_order(n, with_bad) == pytest.approx(fit_order(np.delete(n, 1), np.delete(err, 1)), rel=1e-14)
    assert fit_order([100, 200], [1e-2, 0.0]) == (None, None)
    X, Y = np.log(n), np.log(err)
    slope, icpt = np.polyfit(X, Y, 1)
    r = Y - (slope * X + icpt)
    order, se = fit_order(n, err)
    assert order == pytest.approx(-slope, rel=1e-12)
    assert se == pytest.approx(np.sqrt(r @ r / (n.size - 2) / np.sum((X - X.mean()) ** 2)), rel=1e-10)


def test_cache_and_resume_after_interruption(tmp_path, monkeypatch):
    specs = tiny_study()
    calls = []
    real = suite.execute

    def flaky(spec, *how):
        if len(calls) == 2:
            raise KeyboardInterrupt  # the user presses ^C during the third run
        calls.append(spec.key())
        return real(spec)

    monkeypatch.setattr(suite, "execute", flaky)
    with pytest.raises(KeyboardInterrupt):
        run_suite(specs, tmp_path, jobs=1, progress=False)
    assert len(list((tmp_path / "cache").glob("*.json"))) == 2
    assert not list((tmp_path / "cache").glob(".*.tmp"))  # atomic writes left nothing half-written
    calls.clear()
    monkeypatch.setattr(suite, "execute", lambda spec, *how: (calls.append(spec.key()), real(spec))[1])
    results = run_suite(specs, tmp_path, jobs=1, progress=False)
    assert len(calls) == 2  # only the unfinished runs
    assert [r["key"] for r in results] == [s.key() for s in specs]
    calls.clear()
    run_suite(specs, tmp_path, jobs=1, progress=False)
    assert calls == []  # everything cached


def test_damaged_cache_entry_is_recomputed(tmp_path):
    specs = tiny_study()[:1]
    run_suite(specs, tmp_path, jobs=1, progress=False)
    f = tmp_path / "cache" / f"{specs[0].key()}.json"
    f.write_text("{not json")
    r = run_suite(specs, tmp_path, jobs=1, progress=False)
    assert r[0]["errors"]["l1_rho"] > 0 and json.loads(f.read_text())["key"] == specs[0].key()


def test_dask_local_cluster_matches_local(tmp_path):
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    specs = tiny_study()[:3]
    local = run_suite(specs, tmp_path / "local", jobs=1, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        dask = run_suite(specs, tmp_path / "dask", executor="dask", scheduler=cluster.scheduler_address,
                         progress=False)
    for a, b in zip(local, dask):
        assert a["key"] == b["key"]
        assert a["errors"]["l1_rho"] == b["errors"]["l1_rho"]  # same code, same numbers


def test_report_files(tmp_path):
    specs = tiny_study()
    results = run_suite(specs, tmp_path, jobs=2, progress=False)
    doc = write_report(results, tmp_path, tier="quick", wall_s=1.0, jobs=2, executor="local")
    md = (tmp_path / "index.md").read_text()
    assert "## Summary" in md and "sod" in md and "plots/profiles_sod.png" in md
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["orders"]["sod/default"]["order_rho"] == doc["orders"]["sod/default"]["order_rho"]
    for name in ("profiles_sod.png", "convergence_sod.png", "conservation.png"):
        assert (tmp_path / "plots" / name).stat().st_size > 5000
    # the problems' sections drawn in two processes (as the suite's jobs) are those of one, to the byte
    serial = tmp_path / "serial"
    write_report(results, serial, tier="quick", wall_s=1.0, jobs=1, executor="local")
    def body(text):  # all but the header's clock time and job count
        return [line for line in text.splitlines() if not line.startswith("Generated ")]
    assert body((serial / "index.md").read_text().replace(str(serial), str(tmp_path))) == body(md)
    drawn = sorted(p.name for p in (tmp_path / "plots").iterdir())
    assert drawn == sorted(p.name for p in (serial / "plots").iterdir()) and len(drawn) >= 4
    for name in drawn:
        assert (serial / "plots" / name).read_bytes() == (tmp_path / "plots" / name).read_bytes(), name


def test_study_tiers():
    quick = suite.study("quick")
    full = suite.study("full")
    assert len(full) > len(quick)
    full_only = {p.name for p in problems.REGISTRY.values() if p.full_only}
    assert {s.problem for s in quick} == set(problems.names()) - full_only
    assert {s.problem for s in full} == set(problems.names())
    assert {s.problem for s in suite.study("quick", ["soundwave3d"])} == {"soundwave3d"}  # asked for: run
    assert len({s.key() for s in quick}) == len(quick)


@pytest.mark.parametrize("argv", [["suite", "--problems", "bogus"], ["suite", "--jobs", "0"],
                                  ["suite", "--scheduler", "tcp://x:1"]])
def test_suite_bad_input(argv, capsys):
    assert main(argv) == 2
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.slow
def test_quick_suite_end_to_end(tmp_path):
    assert main(["suite", "--out", str(tmp_path), "--no-progress"]) == 0
    assert (tmp_path / "index.md").exists()


def test_gresho_records_e0_over_time():
    """Issue 14: E0 in a shear flow. The Gresho vortex starts on a lattice (E0 at round-off)
    and its shear disorders it: E0 grows to ~1e-2 within the run; a flow without shear
    (the lattice at rest) keeps its E0 at round-off."""
    from verification.problems.base import RunSpec
    from verification.problems.gresho import E0_TIMES
    from verification.studies.suite import execute

    out = execute(RunSpec("gresho", "gresho", (("n", 16),), (), "default", 16.0))
    hist = out["e0_history"]
    assert len(hist) == E0_TIMES + 1 and hist[0]["t"] == 0.0
    assert hist[0]["e0_mean"] < 1e-12
    assert hist[-1]["e0_mean"] > 1e-3 and hist[-1]["e0_mean"] > hist[1]["e0_mean"]
    rest = execute(RunSpec("uniform", "uniform", (("dim", 2), ("n", 12)), (), "perturb=0", 12.0))
    assert rest["errors"]["e0_mean"] < 1e-12


def test_wave_phase_and_damping_recovers_a_known_shift_and_decay():
    from verification.problems.soundwave import wave_phase_and_damping

    s = np.linspace(0, 1, 400, endpoint=False)
    exact = 1e-3 * np.sin(2 * np.pi * s)
    got = 0.9e-3 * np.sin(2 * np.pi * s - 0.05)
    out = wave_phase_and_damping(s, got, exact, 1.0)
    assert out["amplitude_ratio"] == pytest.approx(0.9, rel=1e-12)
    assert abs(out["phase_error"]) == pytest.approx(0.05, rel=1e-10)


def test_diagonal_sound_wave_starts_on_the_exact_solution():
    from reference import runner, scenes

    sc = scenes.get_scene("soundwave", dim=2, n=16, amplitude=1e-4, direction="diagonal")
    sim = runner.make_simulation(sc, runner.make_config(sc))
    from verification.studies.check import judge_state

    c = judge_state(sc, sim.state, sim.domain)
    assert np.max(np.abs(c.values["u"] - c.exact["u"])) < 1e-15
    assert np.max(np.abs(sim.state.rho / c.exact["rho"] - 1)) < 2e-5  # the SPH density of the displaced lattice
    with pytest.raises(ValueError, match="diagonal"):
        scenes.get_scene("soundwave", dim=1, direction="diagonal")


@pytest.mark.parametrize("jobs", [1, 2])
def test_the_consistency_study_runs_beside_the_runs_only_with_more_than_one_job(tmp_path, monkeypatch, jobs):
    """With several jobs the report's consistency study starts in a process of its own
    beside the runs; with --jobs 1 it does not (a second process would be a second job),
    and the report computes it after the runs, as before."""
    from verification.studies import report

    started = []
    monkeypatch.setattr(report, "start_reference_consistency", lambda *a: started.append(a))
    assert main(["suite", "--problems", "uniform", "--jobs", str(jobs), "--out", str(tmp_path), "--no-progress"]) == 0
    assert len(started) == (1 if jobs > 1 else 0)
    assert "consistency" in (tmp_path / "index.md").read_text()


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True) | st.integers(-5, 5), max_size=40),
       st.booleans())
@settings(max_examples=200, deadline=None)
def test_results_json_keeps_every_number_and_writes_non_finite_ones_as_null(values, as_array):
    """The results' writer (jsonio.dumps) takes lists of floats and float arrays whole when
    they are finite: every value still comes back exactly, an int stays an int, and NaN or
    infinity anywhere becomes null."""
    from verification.output.jsonio import dumps

    floats = [float(v) for v in values]
    doc = {"mixed": values, "floats": floats, "pair": (np.float32(0.1), np.int64(3)),
           "array": np.array(floats) if as_array else floats, "square": np.array(floats[:4] * 2).reshape(2, -1)
           if len(floats) >= 4 else [], "ints": np.arange(3, dtype=np.int32), "flags": np.array([True, False])}
    back = json.loads(dumps(doc, indent=None))
    finite = lambda v: v if math.isfinite(v) else None  # noqa: E731
    assert back["mixed"] == [finite(v) if isinstance(v, float) else v for v in values]
    assert all(type(a) is type(b) for a, b in zip(back["mixed"], values) if a is not None)
    assert back["floats"] == back["array"] == [finite(v) for v in floats]
    assert back["pair"] == [float(np.float32(0.1)), 3]
    if len(floats) >= 4:
        assert back["square"] == [[finite(v) for v in row] for row in np.array(floats[:4] * 2).reshape(2, -1).tolist()]
    assert back["ints"] == [0, 1, 2] and back["flags"] == [True, False]
