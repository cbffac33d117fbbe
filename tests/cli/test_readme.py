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


@pytest.fixture(scope="module")
def clone(tmp_path_factory):
    where = tmp_path_factory.mktemp("clone")
    shutil.copytree(ROOT / "tests" / "data", where / "tests" / "data")
    shutil.copytree(ROOT / "reports" / "quick", where / "reports" / "quick", ignore=shutil.ignore_patterns("cache"))
    return where


@pytest.mark.parametrize("command, expect", COMMANDS, ids=[c[:60] for c, _ in COMMANDS])
def test_readme_command_runs_verbatim(clone, command, expect):
    if "suite --out runs/suite-quick" in command:
        pytest.skip("the whole quick suite: run by the slow test and by CI's main-job check")
    argv = shlex.split(command)
    # expand globs as the shell would
    expanded = []
    for a in argv:
        if any(ch in a for ch in "*?["):
            hits = sorted(str(p.relative_to(clone)) for p in clone.glob(a))
            expanded += hits or [a]
        else:
            expanded.append(a)
    proc = subprocess.run([sys.executable, "-m", "verification.cli", *expanded[1:]], cwd=clone,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == expect, (command, proc.stdout[-1500:], proc.stderr[-1500:])
    assert "Traceback" not in proc.stderr
