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
    # an eta with no smoothing length (a 3-D cubic spline needs eta > 1.37): it used to run,
    # shrink every h to ~1e-61 and stop at its first step with the step collapsed
    (["run", "sedov", "--dim", "3", "--n", "8", "--eta", "1.3", "--out", "{tmp}/run"], "no smoothing length"),
])
def test_one_line_and_exit_2(argv, text, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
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


@pytest.mark.parametrize("argv", [["run", "sod", "--gamma", "1e10"], ["run", "sedov", "--gamma", "1e308", "--n", "8"],
                                  ["run", "soundwave", "--gamma", "1e10"]])
def test_a_gamma_beyond_double_precision_is_refused_before_the_run(argv, capsys, tmp_path):
    """P / rho^gamma overflowed to inf (or 0/0) and the run reported a collapsed time step
    after a screen of RuntimeWarnings."""
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "not finite in double precision" in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_an_adiabatic_index_may_be_written_as_a_ratio():
    """``--gamma 5/3`` (as the literature writes it) is the double nearest 5/3; a ratio
    that is not one is still refused."""
    from verification.cli import UsageError, parse_floats, parse_number

    assert parse_number("5/3", "--gamma") == 5 / 3
    assert parse_floats("1,0,1/2", "--left") == [1.0, 0.0, 0.5]
    for bad in ("5/0", "5/", "/3", "5//3", "5/3/2", "a/3", "inf/1"):
        with pytest.raises(UsageError):
            parse_number(bad, "--gamma")


def test_run_takes_gamma_as_a_ratio(tmp_path, capsys):
    assert main(["run", "sod", "--n", "64", "--gamma", "5/3", "--t-end", "0.01", "--out", str(tmp_path / "o"),
                 "--json"]) == 0
    assert main(["run", "sod", "--n", "16", "--gamma", "5/0", "--out", str(tmp_path / "p")]) == 2
    assert "--gamma: expected a number, got '5/0'" in capsys.readouterr().err


def test_too_few_particles_for_the_periodic_box_says_the_numbers_it_compares(tmp_path, capsys):
    """It printed the whole box as "half the periodic box": 'a smoothing length (1.2)
    exceeds half the periodic box (2)'."""
    import re

    assert main(["run", "sod", "--n", "16", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    h, half = map(float, re.search(r"smoothing length \(([\d.]+)\) exceeds half the periodic box \(([\d.]+)\)",
                                   err).groups())
    assert h > half, err
