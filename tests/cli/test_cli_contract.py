"""The CLI's contract for bad input (issue 12): exit status 2 and one line naming what was
wrong, no traceback, no Python warning, and never a special file replaced."""
import os
import shutil
import stat
import warnings
from pathlib import Path

import pytest

from verification.cli import main

DATA = Path(__file__).resolve().parents[1] / "data"
SWIFT = str(DATA / "swift" / "sodshock_1d_450.hdf5")
SWIFT2 = str(DATA / "swift" / "sodshock_1d_900.hdf5")

BAD = [
    (["run", "sod", "--n", "1e20"], "--n"),
    (["run", "sod", "--n", "nan"], "--n"),
    (["run", "sod", "--t-end", "inf"], "--t-end"),
    (["run", "sod", "--eta", "inf"], "--eta"),
    (["run", "sod", "--cfl", "3"], "(0, 2]"),
    (["run", "sod", "--snapshots", "1e20"], "--snapshots"),
    (["run", "sod", "--n", "50", "--out", "/proc/sphverify-no/x"], "/proc"),
    (["run", "sod", "--n", "50", "--out", "{tmp}/" + "a" * 300], "too long"),
    (["run", "sod", "--n", "50", "--out", "{tmp}/file"], "not a folder"),
    (["check", SWIFT, "--problem", "sod", "--x0", "nan"], "--x0"),
    (["check", SWIFT, "--problem", "sod", "--time", "inf"], "--time"),
    (["check", SWIFT, "--problem", "sod", "--h-factor", "0"], "--h-factor"),
    (["check", SWIFT, "--problem", "sod", "--max-l1", "rho=nan"], "--max-l1"),
    (["check", SWIFT, "--problem", "sedov", "--centre", "1,2,3,4"], "--centre"),
    (["check", SWIFT, "--problem", "sod", "--plot", "{tmp}/fifo"], "refusing"),
    (["check", SWIFT, "--problem", "sod", "--plot", "{tmp}/link.png"], "symbolic link"),
    (["check", SWIFT, "--problem", "sod", "--plot", "{tmp}"], "folder"),
    (["check", SWIFT, "--problem", "sod", "--plot", "/proc/sphverify-no/p.png"], "/proc"),
    (["conserve", SWIFT, "--tol-energy", "nan"], "--tol-energy"),
    (["conserve", SWIFT, "{tmp}/again.hdf5", "--junit", "{tmp}/fifo"], "refusing"),
    (["conserve", SWIFT], "one snapshot holds no drift"),
    (["converge", SWIFT, SWIFT2, "--problem", "sod", "--junit", "{tmp}/link.png"], "symbolic link"),
    (["exact", "riemann", "--left", "1,0"], "--left"),
    (["properties", "--examples", "1e20"], "--examples"),
    (["suite", "--problems", ""], "--problems"),
    (["suite", "--problems", "sod", "--junit", "{tmp}/fifo"], "refusing"),
    (["suite", "--problems", "sod", "--out", "/proc/sphverify-no"], "/proc"),
    (["suite", "--regression-tolerance", "nan"], "--regression-tolerance"),
    (["stress", "--tests", ""], "--tests"),
    (["stress", "--tests", "pairing", "--out", "/proc/sphverify-no"], "/proc"),
]


@pytest.fixture
def specials(tmp_path):
    (tmp_path / "file").write_text("a file, not a folder")
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "target").write_text("keep me")
    (tmp_path / "link.png").symlink_to(tmp_path / "target")
    shutil.copy(SWIFT, tmp_path / "again.hdf5")  # a second output of the series (one is refused)
    return tmp_path


@pytest.mark.parametrize("args,needle", BAD, ids=[" ".join(a[:1] + a[-2:])[:60] for a, _ in BAD])
def test_bad_input_exit_2_one_line(specials, capsys, args, needle):
    args = [a.replace("{tmp}", str(specials)) for a in args]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code = main(args)
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert needle in err, err
    assert stat.S_ISFIFO(os.lstat(specials / "fifo").st_mode)
    assert (specials / "link.png").is_symlink() and (specials / "target").read_text() == "keep me"


def test_written_files_get_the_umask_mode(tmp_path, capsys):
    old = os.umask(0o022)
    try:
        assert main(["check", SWIFT, "--problem", "sod", "--plot", str(tmp_path / "p.png")]) == 0
        shutil.copy(SWIFT, tmp_path / "again.hdf5")  # (one output is refused: nothing to compare)
        assert main(["conserve", SWIFT, str(tmp_path / "again.hdf5"), "--junit", str(tmp_path / "c.xml")]) == 0
    finally:
        os.umask(old)
    for name in ("p.png", "c.xml"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644, name


@pytest.mark.parametrize("given", [None, "1"])
def test_the_command_line_process_asks_numpy_for_small_pages_unless_told(given):
    """`sphverify` sets NUMPY_MADVISE_HUGEPAGE=0 (and OPENBLAS_NUM_THREADS=1) before NumPy's
    import, and NumPy then makes no huge-page request; a user's own setting is kept."""
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("NUMPY_MADVISE_HUGEPAGE", "OPENBLAS_NUM_THREADS")}
    if given is not None:
        env["NUMPY_MADVISE_HUGEPAGE"] = given
    probe = ("import os, verification.cli, numpy\n"
             "m = getattr(numpy, '_core', None) or numpy.core\n"
             "print(os.environ['NUMPY_MADVISE_HUGEPAGE'], os.environ['OPENBLAS_NUM_THREADS'], "
             "m.multiarray._get_madvise_hugepage())")
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == (["0", "1", "False"] if given is None else ["1", "1", "True"])


def test_the_top_level_help_loads_no_numerics():
    """``sphverify --help`` lists the commands from their help lines alone: it imports
    neither NumPy nor the registries (start-up is what a user waits for first)."""
    import subprocess
    import sys

    code = ("import sys, contextlib, io\n"
            "from verification.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    try:\n        main(['--help'])\n    except SystemExit:\n        pass\n"
            "print(sorted(m for m in ('numpy', 'scipy', 'h5py', 'reference.scenes', 'verification.problems') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out
