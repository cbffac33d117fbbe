"""A new problem is one module: a throwaway one, written to a temporary folder and named in
SPHVERIFY_PROBLEMS, with a new scene, a new option and a new measure, appears in every
command (suite, check, converge, ic, run, their help) and in the docs' problem table, with
no file of sphverify edited."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

MODULE = '''
"""A throwaway problem: a periodic 1-D lattice drifting at a constant speed."""
from dataclasses import dataclass

import numpy as np

from reference import scenes
from reference.pairs.domain import Domain
from verification.checks.check import SnapshotComparison
from verification.problems.base import Option, Problem, parameter, register


@scenes.register("drift")
@dataclass(frozen=True)
class Drift(scenes.Scene):
    dim: int = 1
    n: int = 32
    gamma: float = 1.4
    speed: float = 0.5
    t_end: float = 0.05
    shocks = False

    def initial_conditions(self):
        x = (np.arange(self.n)[:, None] + 0.5) / self.n
        m = np.full(self.n, 1.0 / self.n)
        rho = np.ones(self.n)
        return scenes.InitialConditions(Domain((0.0,), (1.0,), ("periodic",)), x, np.full_like(x, self.speed), m,
                                        2.4 * m, np.ones(self.n), self.gamma, rho=rho)


@register
class Drift1D(Problem):
    name = "drift1d"
    family = "drift"
    scene = "drift"
    title = "a lattice drifting at constant speed (a throwaway problem)"
    literature = "Galilean invariance: the drift is exact"
    unjudged = "a throwaway problem, judged by its conservation only"
    default_gamma = 1.4
    options = {"speed": Option("number", "the drift speed (default: the file's mean velocity)")}

    def runs(self, tier):
        return [self.spec(n=n) for n in (16, 32)]

    def setup_options(self, scene):
        return {"speed": scene.speed}

    def snapshot_parameters(self, snap, given, t, gamma, notes):
        mean = float(np.sum(snap.m * snap.v[:, 0]) / np.sum(snap.m))
        return {"speed": parameter("speed", given.get("speed"), mean, 0.5, 1e-12, notes, "the drift speed")}

    def compare_snapshot(self, snap, t, gamma, params, region):
        s = np.mod(snap.x[:, 0], 1.0)
        one = np.ones(snap.n)
        speed = float(params["speed"])
        fine = np.linspace(0.0, 1.0, 11)
        return SnapshotComparison(s, snap.v[:, 0], one, speed * one, one, one.astype(bool),
                                  {"s": fine, "rho": 1 + 0 * fine, "u": speed + 0 * fine, "p": 1 + 0 * fine},
                                  {"region": [0.0, 1.0], "coordinate": "x", "velocity": "v_x"},
                                  lambda q: (np.ones(np.shape(q)), np.full(np.shape(q), speed), np.ones(np.shape(q))))

    def snapshot_measures(self, snap, result, params):
        return {"drift_speed_error": float(abs(np.mean(snap.v[:, 0]) - float(params["speed"])))}
'''


@pytest.fixture
def plugin(tmp_path):
    folder = tmp_path / "plugin"
    folder.mkdir()
    (folder / "throwaway_drift.py").write_text(textwrap.dedent(MODULE))
    env = dict(os.environ, SPHVERIFY_PROBLEMS="throwaway_drift",
               PYTHONPATH=os.pathsep.join([str(folder), *filter(None, [os.environ.get("PYTHONPATH")])]))
    return env


def sphverify(env, *args, cwd):
    return subprocess.run([sys.executable, "-m", "verification.cli", *args], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=600)


def test_a_throwaway_problem_in_one_module_appears_everywhere(plugin, tmp_path):
    env, cwd = plugin, tmp_path
    help_ = sphverify(env, "check", "--help", cwd=cwd)
    assert help_.returncode == 0 and "drift1d" in help_.stdout and "--speed" in help_.stdout
    assert "the drift speed" in help_.stdout
    assert "drift" in sphverify(env, "run", "--help", cwd=cwd).stdout
    # the suite runs it, judges it and reports its measure
    suite = sphverify(env, "suite", "--problems", "drift1d", "--out", "out", "--jobs", "1", "--no-progress", cwd=cwd)
    assert suite.returncode == 0, suite.stderr
    doc = json.loads((tmp_path / "out" / "results.json").read_text())
    runs = [r for r in doc["runs"] if r["problem"] == "drift1d"]
    assert len(runs) == 2 and all(r["errors"]["drift_speed_error"] < 1e-12 for r in runs)
    assert "drift1d/default" in suite.stdout and "a lattice drifting" in (tmp_path / "out" / "index.md").read_text()
    # run and check: the run's snapshot is judged with its set-up, the new option given
    for n in (16, 32):
        r = sphverify(env, "run", "drift", "--n", str(n), "--out", f"run{n}", "--snapshots", "1", cwd=cwd)
        assert r.returncode == 0, r.stderr
    last = lambda n: str(sorted((tmp_path / f"run{n}").glob("snapshot_*.hdf5"))[-1])
    chk = sphverify(env, "check", last(32), "--problem", "drift1d", "--json", cwd=cwd)
    assert chk.returncode == 0, chk.stderr
    sm = json.loads(chk.stdout)
    assert sm["parameters"]["speed"] == {"value": 0.5, "source": "the set-up recorded in the file"}
    assert sm["measured"] == ["drift_speed_error"] and sm["l1_u"] < 1e-12
    flag = sphverify(env, "check", last(32), "--problem", "drift1d", "--speed", "0.25", "--json", cwd=cwd)
    assert json.loads(flag.stdout)["l1_u"] == pytest.approx(0.25, rel=1e-9)  # the flag wins, and is judged
    text = sphverify(env, "check", last(32), "--problem", "drift1d", cwd=cwd).stdout
    assert "drift_speed_error" in text
    conv = sphverify(env, "converge", last(16), last(32), "--problem", "drift1d", "--expect-order", "0:10", "--json",
                     cwd=cwd)
    assert conv.returncode in (0, 1) and json.loads(conv.stdout)["problem"] == "drift1d", conv.stderr
    ic = sphverify(env, "ic", "drift1d", "--n", "8", "--out", "ic.hdf5", cwd=cwd)
    assert ic.returncode == 0 and (tmp_path / "ic.hdf5").is_file(), ic.stderr
    # the docs' problem table is the registry's
    table = subprocess.run([sys.executable, "-c", "from verification.studies.report import problem_table; "
                            "print(problem_table())"], env=env, cwd=cwd, capture_output=True, text=True)
    assert "`drift1d`" in table.stdout and "a throwaway problem" in table.stdout


def test_a_problem_module_that_does_not_import_is_one_line(plugin, tmp_path):
    env = dict(plugin, SPHVERIFY_PROBLEMS="no_such_module_here")
    r = sphverify(env, "check", "--help", cwd=tmp_path)
    assert r.returncode == 2 and "SPHVERIFY_PROBLEMS" in r.stderr and "Traceback" not in r.stderr
