"""Stress tests: the detections work (a failing case is seen), and the CLI writes a report."""
import json

import pytest

from verification.studies import stress
from verification.cli import main


def test_hsolve_detects_non_convergence(tmp_path):
    (tmp_path / "plots").mkdir()
    r = stress.hsolve(str(tmp_path))
    assert r.failing_case_seen  # a 3-pass limit leaves particles unconverged, and it is reported
    assert all(row[4] == 0 for row in r.rows if row[2] == 100)


@pytest.mark.slow
def test_timestep_finds_an_unstable_cfl(tmp_path):
    (tmp_path / "plots").mkdir()
    r = stress.timestep(str(tmp_path))
    assert r.failing_case_seen and "largest stable CFL" in r.verdict
    stable = [row for row in r.rows if row[-1] == "stable"]
    assert all(row[1] <= 1.0 for row in stable)  # the measured limits are below CFL 1 in our h units


def test_the_judged_stress_tests_run_and_see_their_failing_case(tmp_path):
    """The stress tests that judge their runs against the exact solution (timestep, extreme,
    limiter) took the solver's results without the simulation they came from, which the
    judging reads: every one of them ended in a traceback, and only slow tests ran them.
    The limiter's is the quickest: individual steps without the limiter break the blast."""
    (tmp_path / "plots").mkdir()
    r = stress.limiter(str(tmp_path))
    assert r.failing_case_seen and "no limiter: broken" in r.verdict, r.verdict
    assert "limiter: right" in r.verdict


def test_stress_cli(tmp_path, capsys):
    assert main(["stress", "--tests", "tensile,hsolve", "--out", str(tmp_path), "--json", "--no-progress"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert [t["name"] for t in d["tests"]] == ["tensile", "hsolve"]
    assert (tmp_path / "index.md").exists() and (tmp_path / "plots" / "hsolve.png").exists()
    assert main(["stress", "--tests", "nope"]) == 2


@pytest.mark.slow
def test_pairing_detects_m4_pairing(tmp_path):
    (tmp_path / "plots").mkdir()
    r = stress.pairing(str(tmp_path))
    assert "cubic pairs" in r.verdict and "wendland2 stable" in r.verdict
