"""Every `sphverify` command in the bash blocks of the README and of the documentation
site's pages (docs/**/*.md: the tutorials' commands, so none rots) runs as written, from a folder
laid out like a fresh clone (tests/data and reports beside it), with the exit status the
README gives it (0, or the `# exit N` it states). The set-up commands (installs) and the
adapter template (which the user must fill in first) are left to CI and to the
properties tests; the PySPH commands run in PySPH's own environment
(tests/codes/test_pysph_adapter.py, CI's .ci/pysph)."""
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SKIP = ("mycode_adapter", "pip install", "adapters.pysph")  # PySPH's commands: tests/codes/test_pysph_adapter.py


PAGES = [ROOT / "README.md"] + sorted((ROOT / "docs").rglob("*.md"))


def readme_commands():
    text = "\n".join(p.read_text() for p in PAGES)
    out = []
    for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            line = line.strip()
            if not line.startswith("sphverify ") or any(s in line for s in SKIP):
                continue
            expect = 0
            m = re.search(r"#\s*exit (\d)", line)
            if m:
                expect = int(m.group(1))
            out.append((line.split("#")[0].strip(), expect))
    return out


COMMANDS = readme_commands()


def test_the_readme_has_commands():
    assert len(COMMANDS) >= 10


def _out(command):
    """The ``--out`` a command writes to, or None."""
    argv = shlex.split(command)
    return argv[argv.index("--out") + 1] if "--out" in argv[:-1] else None


def _prerequisites(k):
    """The earlier commands whose output command ``k`` reads (``conserve runs/sedov2d/...``
    after ``run ... --out runs/sedov2d``), in the pages' order: each test runs them first in
    its own clone, so a command does not depend on which worker ran the one before it."""
    reads = [a for a in shlex.split(COMMANDS[k][0])[1:] if a.startswith("runs/")]
    out = []
    for j in range(k):
        d = _out(COMMANDS[j][0])
        if d and any(a == d or a.startswith(d.rstrip("/") + "/") for a in reads if a != _out(COMMANDS[k][0])):
            out += [i for i in _prerequisites(j) if i not in out] + [j]
    return out


@pytest.fixture(scope="module")
def clone(tmp_path_factory):
    where = tmp_path_factory.mktemp("clone")
    shutil.copytree(ROOT / "tests" / "data", where / "tests" / "data")
    shutil.copytree(ROOT / "reports" / "quick", where / "reports" / "quick", ignore=shutil.ignore_patterns("cache"))
    return where


_DONE: dict = {}  # per clone (one per module and worker): the commands already run in it


def _run(clone, command):
    argv = shlex.split(command)
    # expand globs as the shell would
    expanded = []
    for a in argv:
        if any(ch in a for ch in "*?["):
            hits = sorted(str(p.relative_to(clone)) for p in clone.glob(a))
            expanded += hits or [a]
        else:
            expanded.append(a)
    return subprocess.run([sys.executable, "-m", "verification.cli", *expanded[1:]], cwd=clone,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.parametrize("k", range(len(COMMANDS)), ids=[c[:60] for c, _ in COMMANDS])
def test_readme_command_runs_verbatim(clone, k):
    command, expect = COMMANDS[k]
    if "suite --out runs/suite-quick" in command:
        pytest.skip("the whole quick suite: run by the slow test and by CI's main-job check")
    done = _DONE.setdefault(clone, set())
    for j in _prerequisites(k):
        if j not in done:
            first = _run(clone, COMMANDS[j][0])
            assert first.returncode == COMMANDS[j][1], (COMMANDS[j][0], first.stderr[-1500:])
            done.add(j)
    proc = _run(clone, command)
    done.add(k)
    assert proc.returncode == expect, (command, proc.stdout[-1500:], proc.stderr[-1500:])
    assert "Traceback" not in proc.stderr


def test_a_command_that_reads_another_s_output_runs_it_first():
    """The README's conserve reads the 2-D Sedov run's snapshots and the IC run reads the IC
    written before it: both are found as prerequisites (under pytest-xdist the two may land
    on different workers, and the reader failed with 'no such file')."""
    index = {c: k for k, (c, _) in enumerate(COMMANDS)}
    conserve = next(k for c, k in index.items() if c.startswith("sphverify conserve runs/sedov2d"))
    assert [COMMANDS[j][0] for j in _prerequisites(conserve)] == [
        next(c for c in index if c.startswith("sphverify run sedov --dim 2") and "runs/sedov2d" in c)]
    assert all(_prerequisites(k) == [] for k, (c, _) in enumerate(COMMANDS) if "runs/" not in c)
