"""Faults a long verification campaign meets (issue 22): a full disk, a memory limit, a
killed worker, a hung adapter, a huge run, and cache entries that cannot be trusted. Each
test injects the fault and checks what the user sees (one line, the exit status) and
that nothing finished is lost."""
from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

from verification.studies import suite

ROOT = Path(__file__).resolve().parents[2]


def _cli(args, cwd, limits=(), timeout=300):
    """``sphverify ARGS`` in a fresh process under the resource ``limits`` ((which, bytes), ...)."""
    def preexec():
        for which, value in limits:
            resource.setrlimit(which, (value, value))

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "verification.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout, preexec_fn=preexec)


def _one_line(proc):
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert "Traceback" not in proc.stderr, proc.stderr
    assert len(lines) == 1, proc.stderr
    return lines[0]


# -- a full disk ------------------------------------------------------------------------

def test_a_full_disk_stops_a_run_keeps_its_good_snapshots_and_resume_continues(tmp_path):
    args = ["run", "sod", "--n", "100", "--snapshots", "3"]
    whole = _cli(args + ["--out", "whole"], tmp_path)
    assert whole.returncode == 0, whole.stderr
    sizes = [(tmp_path / "whole" / f"snapshot_{k:04d}.hdf5").stat().st_size for k in range(4)]
    assert sizes[1] < sizes[2]  # the record in each snapshot grows with the steps
    limit = (sizes[1] + sizes[2]) // 2  # snapshots 0 and 1 fit, 2 does not: the disk "fills"
    full = _cli(args + ["--out", "cut"], tmp_path, limits=[(resource.RLIMIT_FSIZE, limit)])
    assert full.returncode == 1
    line = _one_line(full)
    cut = tmp_path / "cut"
    assert "cut/snapshot_0002.hdf5: cannot write (File too large)" in line
    assert "snapshot_0001.hdf5" in line and "--resume" in line
    assert sorted(p.name for p in cut.iterdir()) == ["conserved.csv", "snapshot_0000.hdf5", "snapshot_0001.hdf5"]
    with h5py.File(cut / "snapshot_0001.hdf5") as f:  # the last good snapshot is whole
        assert f["PartType0/Densities"].shape == (112,)
    # space freed: the run continues and ends where the uninterrupted one did, bit for bit
    again = _cli(args + ["--out", "cut", "--resume"], tmp_path)
    assert again.returncode == 0, again.stderr
    with h5py.File(tmp_path / "whole" / "snapshot_0003.hdf5") as a, h5py.File(cut / "snapshot_0003.hdf5") as b:
        for key in ("Coordinates", "Velocities", "Densities", "InternalEnergies"):
            assert np.array_equal(a["PartType0"][key][...], b["PartType0"][key][...])


@pytest.mark.slow
def test_a_full_disk_stops_a_suite_keeps_its_cache_and_a_rerun_finishes(tmp_path):
    args = ["suite", "--problems", "soundwave1d,noh1d", "--no-progress", "--jobs", "2"]
    whole = _cli(args + ["--out", "whole"], tmp_path)
    assert whole.returncode == 0, whole.stderr
    entries = sorted((tmp_path / "whole" / "cache").glob("*.json"))
    biggest = max(p.stat().st_size for p in entries)
    assert biggest < (tmp_path / "whole" / "results.json").stat().st_size
    full = _cli(args + ["--out", "cut"], tmp_path, limits=[(resource.RLIMIT_FSIZE, biggest + 1)])
    assert full.returncode == 2
    line = _one_line(full)
    assert "File too large" in line and "cut/" in line
    cut = tmp_path / "cut"
    assert sorted(p.name for p in (cut / "cache").glob("*.json")) == [p.name for p in entries]
    assert not list(cut.rglob("*.tmp")) and not (cut / "results.json").exists()
    for p in (cut / "cache").glob("*.json"):
        json.loads(p.read_text())  # every finished entry is whole
    again = _cli(args + ["--out", "cut"], tmp_path)
    assert again.returncode == 0, again.stderr
    a = json.loads((tmp_path / "whole" / "results.json").read_text())
    b = json.loads((cut / "results.json").read_text())
    assert b["cached_runs"] == len(entries)
    assert [r["errors"] for r in a["runs"]] == [r["errors"] for r in b["runs"]]
    assert a["verdicts"] == b["verdicts"]


# -- a memory limit ---------------------------------------------------------------------

def test_the_memory_preflight_checks_the_address_space_limit(tmp_path):
    limit = 1536 * 2**20  # 1.5 GiB: 3-D at 64^3 maps about 1.6 GiB more than the start-up's
    proc = _cli(["run", "sedov", "--dim", "3", "--n", "64", "--out", "m"], tmp_path,
                limits=[(resource.RLIMIT_AS, limit)])
    assert proc.returncode == 2
    line = _one_line(proc)
    assert "address-space limit" in line and "GiB" in line
    assert not (tmp_path / "m").exists() or not list((tmp_path / "m").iterdir())


def test_running_out_of_memory_is_one_line_and_keeps_the_first_snapshot(tmp_path):
    limit = 1024 * 2**20  # passes the start-up and the first snapshot; not the run
    proc = _cli(["run", "sedov", "--dim", "3", "--n", "48", "--out", "m", "--force"], tmp_path,
                limits=[(resource.RLIMIT_AS, limit)])
    assert proc.returncode == 1
    line = _one_line(proc)
    assert "out of memory" in line and "snapshot_0000.hdf5" in line
    with h5py.File(tmp_path / "m" / "snapshot_0000.hdf5") as f:
        assert f["PartType0/Coordinates"].shape == (48**3, 3)


# -- a run that would take hours -----------------------------------------------------------

def test_a_huge_run_says_how_long_it_would_take_instead_of_starting(tmp_path):
    proc = _cli(["run", "sod", "--n", "1000000", "--out", "big"], tmp_path, timeout=60)
    assert proc.returncode == 2
    line = _one_line(proc)
    assert "would take about" in line and " h " in line and "--force" in line
    assert not (tmp_path / "big").exists()


def test_the_time_estimate_is_within_a_factor_of_a_few_of_a_real_run():
    from reference import runner, scenes
    from verification.commands.run import estimated_seconds

    scene = scenes.get_scene("sod", n=400)
    config = runner.make_config(scene)
    _, updates = estimated_seconds(scene, config)
    res = runner.run_scene(scene, config)
    assert 0.5 < res.simulation.particle_updates / updates < 3.0


# -- a killed worker -----------------------------------------------------------------------

def _killing_execute(run, *args, **kw):
    """``execute``, except that the first attempt at n = 32 kills its own worker process."""
    marker = Path(os.environ["SPHVERIFY_TEST_MARKER"])
    if run.resolution == 32 and not marker.exists():
        marker.write_text("killed once")
        os.kill(os.getpid(), signal.SIGKILL)
    return _EXECUTE(run, *args, **kw)


_EXECUTE = suite.execute


def _soundwave_specs():
    return [s for s in suite.study("quick", ["soundwave1d"]) if s.label == "default"]


def test_a_killed_local_worker_is_redone_and_the_report_is_unchanged(tmp_path, monkeypatch, capsys):
    specs = _soundwave_specs()
    assert 32 in {s.resolution for s in specs}
    whole = suite.run_suite(specs, tmp_path / "whole", jobs=1, progress=False)
    monkeypatch.setenv("SPHVERIFY_TEST_MARKER", str(tmp_path / "marker"))
    monkeypatch.setattr(suite, "execute", _killing_execute)  # forked workers inherit it
    cut = suite.run_suite(specs, tmp_path / "cut", jobs=2, progress=False)
    assert (tmp_path / "marker").exists()  # a worker was killed
    assert "worker process died" in capsys.readouterr().err
    assert [r.get("failed") for r in cut] == [None] * len(specs)
    assert [r["errors"] for r in cut] == [r["errors"] for r in whole]
    assert len(list((tmp_path / "cut" / "cache").glob("*.json"))) == len(specs)


def _always_killing_execute(run, *args, **kw):
    if run.resolution == 32:
        os.kill(os.getpid(), signal.SIGKILL)
    return _EXECUTE(run, *args, **kw)


def test_a_run_that_always_kills_its_worker_fails_alone(tmp_path, monkeypatch):
    specs = _soundwave_specs()[:3]
    monkeypatch.setattr(suite, "execute", _always_killing_execute)
    res = suite.run_suite(specs, tmp_path, jobs=2, progress=False)
    failed = {r["resolution"]: r.get("failed") for r in res}
    assert "worker process died 3 times" in failed[32.0]
    assert all(v is None for k, v in failed.items() if k != 32.0)
    assert not any(json.loads(p.read_text()).get("failed") for p in (tmp_path / "cache").glob("*.json"))


@pytest.mark.slow
def test_a_killed_dask_worker_is_redone_and_the_report_is_unchanged(tmp_path):
    distributed = pytest.importorskip("distributed")
    import threading
    import time

    specs = [s for s in suite.study("quick", ["sod"]) if s.label == "default"]
    whole = suite.run_suite(specs, tmp_path / "whole", jobs=1, progress=False)
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    client = distributed.Client(cluster)
    try:
        out = {}
        runner = threading.Thread(target=lambda: out.setdefault("res", suite.run_suite(
            specs, tmp_path / "cut", executor="dask", scheduler=cluster.scheduler_address, progress=False)))
        runner.start()
        deadline = time.time() + 120
        while time.time() < deadline and not any(client.processing().values()):
            time.sleep(0.1)
        time.sleep(1.0)
        nanny = next(iter(cluster.workers.values()))
        os.kill(nanny.process.process.pid, signal.SIGKILL)  # one worker dies mid-run
        runner.join(600)
    finally:
        client.close()
        cluster.close()
    assert [r.get("failed") for r in out["res"]] == [None] * len(specs)
    assert [r["errors"] for r in out["res"]] == [r["errors"] for r in whole]


# -- a hung adapter ----------------------------------------------------------------------

HUNG = textwrap.dedent('''
    import time
    from verification.adapter import ReferenceCode

    class Hung(ReferenceCode):
        name = "hangs on its first evaluation"

        def derivatives(self, *args, **kw):
            time.sleep(3600)

    class Slow(ReferenceCode):
        name = "hangs at one resolution only"

        def derivatives(self, x, *args, **kw):
            if len(x) == 32:
                time.sleep(3600)
            return super().derivatives(x, *args, **kw)
''')


def test_a_hung_adapter_fails_its_run_after_the_timeout_and_the_others_finish(tmp_path, monkeypatch):
    (tmp_path / "hung_adapter.py").write_text(HUNG)
    monkeypatch.syspath_prepend(str(tmp_path))
    specs = [s for s in suite.adapter_study("quick", ["soundwave1d"]) if s.label == "default"][:3]
    res = suite.run_suite(specs, tmp_path / "out", jobs=1, progress=False, adapter="hung_adapter:Slow", timeout=3)
    failed = {r["resolution"]: r.get("failed") for r in res}
    assert "timed out after 3 s" in failed[32.0]
    assert all(v is None for k, v in failed.items() if k != 32.0)


def test_suite_timeout_flag_reaches_the_runs(tmp_path, monkeypatch, capsys):
    from verification.cli import main

    (tmp_path / "hung_adapter.py").write_text(HUNG)
    monkeypatch.syspath_prepend(str(tmp_path))
    code = main(["suite", "--adapter", "hung_adapter:Hung", "--problems", "soundwave1d", "--timeout", "1",
                 "--jobs", "1", "--no-progress", "--out", str(tmp_path / "out")])
    assert code == 1
    doc = json.loads((tmp_path / "out" / "results.json").read_text())
    assert doc["runs"] and all("timed out after 1 s" in r["failed"] for r in doc["runs"])
    assert main(["suite", "--timeout", "-1"]) == 2 and main(["suite", "--timeout", "nan"]) == 2


# -- cache entries that cannot be trusted ---------------------------------------------------

def _one_spec():
    return suite.spec("soundwave1d", "soundwave", "default", {}, dim=1, n=16, amplitude=1e-6)


@pytest.mark.parametrize("damage", [
    lambda d: d.update(resolution="16"),               # a number written as text
    lambda d: d.pop("conservation"),                   # a missing key
    lambda d: d["errors"].update(l1_rho="small"),      # an error that is not a number
    lambda d: d.update(n=16.5),                        # a particle number that is not an integer
    lambda d: d["energy_history"].update(t="0 1"),     # a list that is a string
    lambda d: d.update(spec={"problem": "sod"}),       # another run's spec
])
def test_a_cache_entry_of_the_wrong_types_is_recomputed_with_a_notice(tmp_path, damage, capsys):
    spec = _one_spec()
    first = suite.run_suite([spec], tmp_path, jobs=1, progress=False)[0]
    entry = tmp_path / "cache" / f"{spec.key()}.json"
    doc = json.loads(entry.read_text())
    damage(doc)
    entry.write_text(json.dumps(doc))
    capsys.readouterr()
    again = suite.run_suite([spec], tmp_path, jobs=1, progress=False)[0]
    assert "from_cache" not in again and again["errors"] == first["errors"] and again["recomputed"]
    assert "not trusted and recomputed" in capsys.readouterr().err
    assert suite.run_suite([spec], tmp_path, jobs=1, progress=False)[0]["from_cache"]  # and cached again


def test_cache_entries_of_another_code_version_are_not_mixed_into_a_report(tmp_path, capsys):
    from verification.studies.report import write_report

    spec = _one_spec()
    suite.run_suite([spec], tmp_path, jobs=1, progress=False)
    entry = tmp_path / "cache" / f"{spec.key()}.json"
    doc = json.loads(entry.read_text())
    assert doc["code_version"] == suite.code_version()
    doc["code_version"] = "11-0123456789abcdef"
    doc["errors"]["l1_rho"] = 123.0  # what another version computed must not reach the report
    entry.write_text(json.dumps(doc))
    res = suite.run_suite([spec], tmp_path, jobs=1, progress=False)
    assert res[0]["errors"]["l1_rho"] != 123.0 and "another code version" in res[0]["recomputed"]
    report = write_report(res, tmp_path, tier="quick", wall_s=0.0, jobs=1, executor="local")
    assert "another code version" in report["recomputed_runs"][0]["why"]
    assert "recomputed because their cache entries could not be trusted" in (tmp_path / "index.md").read_text()
