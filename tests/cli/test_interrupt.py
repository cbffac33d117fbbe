"""Interrupting a suite loses nothing and leaves no process behind (issue 12)."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="uses Linux process semantics")


def _children(pid):
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as fh:  # a zombie is dead
        return fh.read().split()[2] != "Z"


def _start(out):
    cmd = [sys.executable, "-m", "verification.cli", "suite", "--problems", "sod,noh1d,soundwave1d",
           "--out", str(out), "--no-progress", "--jobs", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    cache = out / "cache"
    deadline = time.time() + 120
    while time.time() < deadline:  # wait for the first finished run and for workers
        if cache.exists() and any(p.suffix == ".json" for p in cache.iterdir()) and _children(proc.pid):
            return proc, _children(proc.pid)
        time.sleep(0.2)
    proc.kill()
    pytest.fail("the suite finished no run within 120 s")


@pytest.mark.parametrize("how", ["SIGINT", pytest.param("SIGKILL", marks=pytest.mark.slow)])
def test_interrupted_suite_stops_its_workers_and_keeps_what_finished(tmp_path, how):
    out = tmp_path / "suite"
    proc, workers = _start(out)
    t0 = time.time()
    proc.send_signal(getattr(signal, how))
    proc.communicate(timeout=30)
    if how == "SIGINT":
        assert proc.returncode == 130 and time.time() - t0 < 10
    deadline = time.time() + 10
    while any(_alive(w) for w in workers) and time.time() < deadline:
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers), "workers outlived the suite"
    finished = [p for p in (out / "cache").iterdir() if p.suffix == ".json"]
    assert finished
    rerun = subprocess.run([sys.executable, "-m", "verification.cli", "suite", "--problems", "sod",
                            "--out", str(out), "--no-progress", "--json"], capture_output=True, text=True, timeout=600)
    assert rerun.returncode in (0, 1), rerun.stderr
    sod_cached = [p for p in finished if json.loads(p.read_text())["problem"] == "sod"]
    assert json.loads(rerun.stdout)["cached_runs"] == len(sod_cached)
