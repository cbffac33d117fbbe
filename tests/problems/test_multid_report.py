"""The report's multi-D tables (issue 14): whether a ladder's orders have settled, and the
measured reasons printed under rows that fail."""
from verification import problems
from verification.studies.report import SETTLED, asymptotic_ranges, write_report


def _runs(problem, label, errors, key="l1_u"):
    return [{"problem": problem, "label": label, "resolution": n, "errors": {key: e}} for n, e in errors]


def test_settled_drifting_and_too_short():
    by = {"gresho": {"a": _runs("gresho", "a", [(16, 1.0), (32, 0.5), (64, 0.25)]),        # orders 1, 1
                     "b": _runs("gresho", "b", [(16, 1.0), (32, 0.9), (64, 0.3)]),         # 0.15, 1.58
                     "c": _runs("gresho", "c", [(16, 1.0), (32, 0.5)])}}
    got = {a["label"]: a for a in asymptotic_ranges(by)}
    assert got["a"]["range"] == "settled at ~1.00"
    assert got["b"]["range"] == "drifting"
    assert got["c"]["range"].startswith("one local order")
    assert abs(got["b"]["local"][1] - got["b"]["local"][0]) > SETTLED


def test_failing_rows_print_their_measured_reason(tmp_path):
    from verification.problems import spec as _spec
    from verification.studies.suite import execute

    # the 3-D wave along the lattice axis floors: with two coarse runs its error does not fall
    runs = [execute(_spec("soundwave3d", "soundwave", "default", {}, dim=3, n=n, amplitude=1e-4)) for n in (12, 16)]
    doc = write_report(runs, tmp_path, tier="full", wall_s=1.0, jobs=1, executor="local")
    text = (tmp_path / "index.md").read_text()
    assert not doc["passed"]
    assert f"* soundwave3d / default: {problems.get('soundwave3d').findings['default']}" in text
