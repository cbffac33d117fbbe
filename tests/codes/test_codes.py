"""Compiled codes in the suite (issue 21): initial conditions in SWIFT's and GADGET-4's
layouts read back by the readers, the reference driven from files reproducing its own
numbers, and fake codes that crash, hang, write garbage or nothing, each failing its run
with one line while the others finish."""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from reference import scenes
from reference.physics.kernels import get_kernel
from verification import problems
from verification.cli import main
from verification.codes.external import code_tag, load_code
from verification.codes.ic import write_ic
from verification.readers import read_snapshot
from verification.studies.suite import ExternalCode, execute

REFERENCE_CODE = Path(__file__).resolve().parents[2] / "verification" / "codes" / "sphverify.toml"


@pytest.mark.parametrize("fmt", ["swift", "gadget"])
@pytest.mark.parametrize("name,params", [("sod", dict(n=50)), ("sedov", dict(dim=2, n=12)),
                                         ("noh", dict(dim=2, n=10))])
def test_ic_round_trip_through_the_reader(tmp_path, fmt, name, params):
    sc = scenes.get_scene(name, **params)
    ic = sc.initial_conditions()
    meta = write_ic(tmp_path / "ics.hdf5", sc, fmt=fmt)
    snap = read_snapshot(tmp_path / "ics.hdf5")
    box, shift = np.asarray(meta["box"]), np.asarray(meta["shift"])
    assert snap.n == ic.x.shape[0] and snap.dim == sc.dim and snap.time == 0.0
    np.testing.assert_allclose(snap.x - shift, ic.x, rtol=0, atol=1e-12 * box.max())
    assert np.all(snap.x >= 0) and np.all(snap.x < box)
    np.testing.assert_array_equal(snap.m, ic.m)
    np.testing.assert_array_equal(snap.ids, np.arange(1, snap.n + 1))
    # the reader knows SWIFT's initial conditions (no HydroScheme) and converts their h to the support radius
    np.testing.assert_allclose(snap.h, ic.h, rtol=1e-14)
    assert snap.code == ("SWIFT (initial conditions)" if fmt == "swift" else "GADGET")
    # the entropy of the set-up's density and the internal energy written are the same state
    np.testing.assert_allclose((ic.gamma - 1) * snap.u / snap.rho ** (ic.gamma - 1), ic.A, rtol=1e-13)
    side = json.loads((tmp_path / "ics.hdf5.json").read_text())
    assert side["gamma"] == ic.gamma and side["periodic"] == (name != "noh") and side["particles"] == snap.n


def test_ic_command_and_bad_input(tmp_path, capsys):
    out = tmp_path / "sod.hdf5"
    assert main(["ic", "sod_vs_swift", "--n", "100", "--out", str(out)]) == 0
    assert json.loads(Path(str(out) + ".json").read_text())["gamma"] == pytest.approx(5 / 3)
    assert main(["ic", "nonsense", "--out", str(out)]) == 2
    assert main(["ic", "sod", "--label", "nope", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "choose one of default, " in err, err
    # every problem's set-up can be written without naming a configuration: the uniform
    # state has none called 'default' (its are its lattices), and its first is taken
    for name in problems.names():
        assert main(["ic", name, "--n", "8", "--out", str(tmp_path / f"{name}.hdf5")]) == 0, capsys.readouterr().err
    assert json.loads((tmp_path / "uniform.hdf5.json").read_text())["particles"] == 64


def _code(tmp_path, **over):
    """A code description of the reference itself (or with some keys replaced)."""
    text = REFERENCE_CODE.read_text()
    for key, val in over.items():
        lines = [ln for ln in text.splitlines() if not ln.startswith(f"{key} =")]
        text = "\n".join(lines + [f"{key} = {json.dumps(val)}"])
    f = tmp_path / "code.toml"
    f.write_text(text)
    c = load_code(f)
    return ExternalCode(c, str(tmp_path / "work"), code_tag(c))


@pytest.mark.parametrize("name,params", [("sod", dict(n=100)), ("soundwave1d", dict(dim=1, n=16, amplitude=1e-6))])
def test_the_reference_as_an_external_code_reproduces_its_own_numbers(tmp_path, name, params):
    spec = problems.get(name).spec("default", {}, **params)
    ref = execute(spec)
    ext = execute(spec, None, _code(tmp_path))
    assert "errors" in ext, ext.get("failed")
    assert ext["label"] == "default@sphverify-files" and ext["cpu_s"] > 0
    for k in ("l1_rho", "l1_u", "l1_p"):
        assert ext["errors"][k] == pytest.approx(ref["errors"][k], rel=1e-9)


FAKES = {
    "crash": ("import sys; sys.stderr.write('segfault in the tree walk\\n'); sys.exit(3)", "exited with status 3"),
    "hang": ("import time; time.sleep(60)", "timed out"),
    "garbage": ("open('out/snapshot_0001.hdf5', 'w').write('not hdf5')", "not"),
    "nothing": ("print('done')", "wrote no snapshot"),
}


@pytest.mark.parametrize("fault", sorted(FAKES))
def test_a_faulty_code_fails_its_run_with_one_line(tmp_path, fault):
    script, expect = FAKES[fault]
    code = _code(tmp_path, command=f"$python -c \"import os; os.makedirs('out', exist_ok=True); {script}\"",
                 timeout=3)
    out = execute(problems.get("sod").spec("default", {}, n=50), None, code)
    assert "errors" not in out and expect in out["failed"] and "work directory" in out["failed"]
    if fault == "crash":
        assert "segfault in the tree walk" in out["failed"]


def test_bad_code_files_are_bad_input(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    for text in ("name = 'x'", "name = 'x'\ncommand = 'run $nonsense'\nexecutable = 'x'", "not toml [",
                 "name = 'x'\ncommand = 'y'\nexecutable = 'x'\ncolour = 'blue'"):
        bad.write_text(text)
        assert main(["suite", "--problems", "sod", "--code", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert main(["suite", "--problems", "sod", "--code", str(tmp_path / "missing.toml")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "missing 'command'" in err and "unknown key" in err


def test_suite_with_a_code_reports_both_side_by_side(tmp_path):
    code = main(["suite", "--problems", "sod_masses", "--code", str(REFERENCE_CODE), "--out", str(tmp_path),
                 "--no-progress", "--jobs", "2"])
    doc = json.loads((tmp_path / "results.json").read_text())
    rows = {(v["problem"], v["label"]): v for v in doc["verdicts"]}
    ours, theirs = rows["sod_masses", "default"], rows["sod_masses", "default@sphverify-files"]
    assert code == 0 and ours["verdict"] == theirs["verdict"] == "pass"
    assert ours["orders"]["rho"]["order"] == pytest.approx(theirs["orders"]["rho"]["order"], abs=1e-9)
    md = (tmp_path / "index.md").read_text()
    assert "## Codes against problems" in md and "sphverify-files" in md
    assert list((tmp_path / "work").glob("*/*/run.stdout"))  # each run kept its work directory


def test_converge_runs_a_ladder_with_a_code(tmp_path, capsys):
    assert main(["converge", "--problem", "sod_masses", "--code", str(REFERENCE_CODE), "--out", str(tmp_path),
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["files"]) == 3 and 0.6 <= doc["order_rho"] <= 1.2 and doc["verdict"] == "pass"
    assert main(["converge", "x.hdf5", "--problem", "sod", "--code", str(REFERENCE_CODE)]) == 2


# -- a code that builds its own set-up (Phantom's way) -------------------------------------
OWN_SETUP = '''
name = "own-setup"
setup = "own"
command = "$python -m verification.cli run sod --n $n --gamma $gamma --t-end $t_end --snapshots 1 --out out --timesteps global"
snapshots = "out/snapshot_*.hdf5"
gamma = 1.4
timeout = 120

[resolutions]
sod = [40, 80]

[executable]
all = "unused"

[env]
PYTHONPATH = "%s"
'''


def _own(tmp_path, text=None):
    f = tmp_path / "own.toml"
    f.write_text(text or OWN_SETUP % Path(__file__).resolve().parents[2])
    c = load_code(f)
    return c, ExternalCode(c, str(tmp_path / "work"), code_tag(c))


def test_a_code_with_its_own_setup_is_judged_as_check_judges_its_file(tmp_path):
    from verification.studies.check import check_snapshot
    from verification.studies.suite import runs_for_code

    desc, code = _own(tmp_path)
    runs = runs_for_code(desc)
    assert [(r.problem, r.resolution) for r in runs] == [("sod", 40.0), ("sod", 80.0)]
    res = [execute(r, None, code.at(r)) for r in runs]
    assert all("errors" in r for r in res), [r.get("failed") for r in res]
    for r in res:
        last = sorted(Path(r["workdir"]).glob("out/snapshot_*.hdf5"))[-1]
        judged = check_snapshot(read_snapshot(last), "sod").summary
        for k in ("l1_rho", "l1_u", "l1_p"):
            assert r["errors"][k] == judged[k]
        assert r["conservation"]["momentum"] is None and r["parameters"]["x0"]["value"] == 1.0  # SWIFT's box [0, 2]
    assert res[1]["errors"]["l1_rho"] < res[0]["errors"]["l1_rho"]  # it converges


def test_own_setup_descriptions_are_checked(tmp_path):
    base = OWN_SETUP % "x"
    for bad, text in ((r"needs \[resolutions\]", base.replace("[resolutions]\nsod = [40, 80]\n", "")),
                      ("unknown problem", base.replace("sod = [40, 80]", "bogus = [4]")),
                      ("positive integers", base.replace("sod = [40, 80]", "sod = [40.5]")),
                      ("setup must be", base.replace('setup = "own"', 'setup = "theirs"')),
                      ("cannot set", base + '\n[problem.sod]\nname = "x"\n'),
                      ("unknown or malformed", base + '\n[problem.sod]\ncommand = "$nope"\n'),
                      ("must be positive", base + '\n[problem.sod]\nthreads = 0\n'),
                      ("above 1", base.replace("gamma = 1.4", "gamma = 0.5")),
                      ("must be a table", base + '\n[problem]\nsod = 5\n')):
        with pytest.raises(ValueError, match=bad):
            _own(tmp_path, text)


def test_a_problem_table_overrides_what_its_runs_use(tmp_path):
    text = OWN_SETUP % "x" + '\n[problem.sod]\ngamma = 1.6666666666666667\nsnapshots = "o/*.h5"\n'
    desc, _ = _own(tmp_path, text)
    assert desc.gamma == 1.4 and desc.for_problem("sod").gamma == pytest.approx(5 / 3)
    assert desc.for_problem("sod").snapshots == "o/*.h5" and desc.for_problem("sedov3d") is desc


def test_a_codes_snapshot_in_the_scenes_frame_keeps_its_fields_and_box_together():
    """Particles reordered by their IDs carry their other fields (entropies, sound speeds)
    with them, and the box's lower corner moves back with the coordinates' shift."""
    from verification.codes.external import _in_scene_frame
    from verification.readers import Snapshot

    ids = np.array([3, 1, 2])
    snap = Snapshot(path="x", code="X", x=np.array([[0.75], [0.25], [0.5]]), v=np.zeros((3, 1)), m=np.ones(3),
                    rho=np.array([3.0, 1.0, 2.0]), ids=ids, dim=1, box=np.array([1.0]), box_lower=np.zeros(1),
                    extra={"A": np.array([30.0, 10.0, 20.0]), "c": np.array([0.3, 0.1, 0.2])})
    out = _in_scene_frame(snap, {"particles": 3, "shift": [0.5]})
    np.testing.assert_array_equal(out.ids, [1, 2, 3])
    np.testing.assert_array_equal(out.rho, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(out.extra["A"], [10.0, 20.0, 30.0])
    np.testing.assert_array_equal(out.extra["c"], [0.1, 0.2, 0.3])
    np.testing.assert_allclose(out.x[:, 0], [-0.25, 0.0, 0.25])
    np.testing.assert_allclose(out.box_lower, [-0.5])


def test_a_codes_cache_tag_changes_with_its_runs_not_with_its_stated_causes(tmp_path):
    """A code's runs are cached under a tag of what changes them (its description, its
    executables): a cause stated for a row is what the report says, not a new run."""
    base = REFERENCE_CODE.read_text()
    tags = []
    for i, text in enumerate((base, base + '\n[causes]\n"sod/default" = "a stated cause"\n', "cfl = 0.2\n" + base)):
        f = tmp_path / f"code{i}.toml"
        f.write_text(text)
        tags.append(code_tag(load_code(f)))
    assert tags[0] == tags[1]
    assert tags[2] != tags[0]
