"""Bad inputs that used to end in a traceback, hang, or pass silently (issue 22's first
list): each now gives one line and exit status 2."""
import os

import pytest

from verification.cli import main

SOD = "tests/data/swift/sodshock_1d_450.hdf5"


@pytest.mark.parametrize("argv, text", [
    (["exact", "sedov", "--gamma", "1e308"], "double precision"),
    (["exact", "sedov", "--gamma", "1.4", "--t", "1", "--r", ""], "--r"),
    (["exact", "riemann", "--left", "1,0,1", "--right", "0.125,0,0.1", "--t", "0.2", "--x", ""], "--x"),
    (["check", SOD, "--problem", "sod", "--plot", "{tmp}/out.xyz"], "ending in .png"),
    (["check", SOD, "--problem", "sedov", "--centre", "1,1"], "--centre"),  # 2 values, a 1-D file
])
def test_one_line_and_exit_2(argv, text, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert main([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    assert not (tmp_path / "out.xyz").exists()
    err = capsys.readouterr().err
    assert "Traceback" not in err and text in err and len(err.strip().splitlines()) == 1


def test_a_fifo_is_refused_at_once(tmp_path, capsys):
    fifo = tmp_path / "pipe.hdf5"
    os.mkfifo(fifo)
    assert main(["check", str(fifo), "--problem", "sod"]) == 2  # would block forever reading it
    assert main(["conserve", str(fifo)]) == 2
    assert "not a regular file" in capsys.readouterr().err


def test_negative_smoothing_lengths_are_bad_input(tmp_path, capsys):
    import h5py

    bad = tmp_path / "bad.hdf5"
    with h5py.File(SOD, "r") as src, h5py.File(bad, "w") as dst:
        for name in src:
            src.copy(name, dst)
        h = dst["PartType0/SmoothingLengths"]
        h[0] = -h[0]
    assert main(["check", str(bad), "--problem", "sod"]) == 2
    assert "negative smoothing lengths" in capsys.readouterr().err
