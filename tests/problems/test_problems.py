"""One module per problem (issue 20): the registry's contract, a throwaway problem run,
judged and reported end to end from one module, incomplete problems refused, and every
problem's foreign-snapshot comparison reading its parameters from the file."""
import json

import numpy as np
import pytest

from verification import problems
from verification.cli import main
from verification.problems.base import Option, Problem, register, unregister
from verification.problems.sod import SodFamily
from verification.readers import Snapshot, read_snapshot
from verification.studies.check import check_series, check_snapshot
from verification.studies.verdicts import judge_all


@pytest.mark.parametrize("name", problems.names())
def test_every_problem_declares_every_piece(name):
    p = problems.get(name)
    assert p.title and p.literature and p.family and p.scene
    assert (p.band is not None and p.band.source) or p.unjudged
    for tier in ("quick", "full"):
        runs = p.runs(tier)
        assert runs and all(r.problem == name for r in runs)
        assert len({r.key() for r in runs}) == len(runs)
    assert type(p).compare_snapshot is not Problem.compare_snapshot
    assert all(isinstance(o, Option) and o.help for o in p.options.values())


def test_an_incomplete_problem_is_refused_at_registration():
    class NoTitle(SodFamily):
        name = "sod_untitled"
        literature = "x"

        def runs(self, tier):
            return [self.spec("default", {}, n=64)]

    with pytest.raises(TypeError, match="title"):
        register(NoTitle)

    class NoSnapshot(Problem):
        name, family, scene, title, literature, unjudged = "bare", "bare", "sod", "t", "l", "why"

        def runs(self, tier):
            return [self.spec("default", {}, n=64)]

    with pytest.raises(TypeError, match="foreign snapshot"):
        register(NoSnapshot)
    assert "sod_untitled" not in problems.REGISTRY and "bare" not in problems.REGISTRY


class SodToro1(SodFamily):
    """A throwaway problem, complete in one class: Toro's test 1 states in SWIFT's box."""

    name = "sod_toro1_test"
    title = "Toro's test 1 (a throwaway problem of the tests)"
    literature = "first order at the discontinuities (Toro 2009, table 4.1)"

    def runs(self, tier):
        return [self.spec("default", {}, n=n, left=(1.0, 0.75, 1.0), right=(0.125, 0.0, 0.1), t_end=0.1)
                for n in (64, 128, 256)]


@pytest.fixture
def toro1():
    register(SodToro1)
    yield problems.get("sod_toro1_test")
    unregister("sod_toro1_test")


def test_a_new_problem_is_run_judged_and_reported_end_to_end(toro1, tmp_path):
    code = main(["suite", "--problems", "sod_toro1_test", "--out", str(tmp_path), "--no-progress", "--jobs", "1"])
    doc = json.loads((tmp_path / "results.json").read_text())
    row = [v for v in doc["verdicts"] if v["problem"] == "sod_toro1_test"]
    assert len(row) == 1 and row[0]["orders"]["rho"]["order"] > 0.5
    assert code == (0 if row[0]["verdict"] == "pass" else 1)
    md = (tmp_path / "index.md").read_text()
    assert "## Toro's test 1 (a throwaway problem of the tests)" in md
    assert (tmp_path / "plots" / "convergence_sod_toro1_test.png").stat().st_size > 5000


def test_runs_of_an_unregistered_problem_fail_their_row():
    runs = [{"problem": "ghost", "label": "default", "resolution": 10.0, "errors": {"l1_rho": 1.0}}]
    (v,) = judge_all(runs)
    assert v.verdict == "fail" and "not registered" in v.checks[0].message


def test_the_shock_position_check_belongs_to_the_blasts_not_to_a_key():
    from verification.problems import get

    run = {"problem": "sedov2d", "label": "default", "resolution": 24.0, "n": 576, "support_radius": 0.1,
           "conservation": {}, "errors": {"l1_rho": 1.0, "l1_u": 1.0, "l1_p": 1.0}}
    names = [c.name for c in get("sedov2d").judge("default", [run]).checks]
    assert "shock position n=24" in names  # a blast run without its shock radius fails, not skips
    sod = dict(run, problem="sod", errors=dict(run["errors"], shock_radius=0.2, shock_radius_exact=0.3))
    assert not any(c.name.startswith("shock") for c in get("sod").judge("default", [sod]).checks)


# -- foreign snapshots: parameters from the file ---------------------------------------------
def _snapshot(x, v, m, rho, P, *, dim, box, t, gamma=5.0 / 3.0, ids=None, path="synthetic"):
    return Snapshot(path=path, code="synthetic", x=np.asarray(x, float).reshape(len(m), dim),
                    v=np.asarray(v, float).reshape(len(m), dim), m=np.asarray(m, float), rho=np.asarray(rho, float),
                    P=np.asarray(P, float), ids=ids, time=t, gamma=gamma, dim=dim,
                    box=None if box is None else np.asarray(box, float), box_lower=None if box is None else
                    np.zeros(dim), periodic=box is not None)


def _lattice(n, dim, L=1.0):
    axes = [(np.arange(n) + 0.5) * L / n] * dim
    return np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=-1)


def _noh_on_a_lattice(n, rho0=1.0, u0=1.0, t=0.15, ids=None):
    """A 2-D Noh implosion's exact state at ``t`` on an n x n lattice of [-1, 1]^2, inside r < 0.95."""
    from analytic import noh

    sol = noh.solve(gamma=5 / 3, nu=2, rho0=rho0, u0=u0)
    x = _lattice(n, 2, 2.0) - 1.0
    r = np.hypot(*x.T)
    x, r = x[r < 0.95], r[r < 0.95]
    rho, ur, p = sol.profile(r, t)
    v = ur[:, None] * x / r[:, None]
    return _snapshot(x, v, rho * (2.0 / n) ** 2, rho, np.maximum(p, 1e-9), dim=2, box=None, t=t, ids=ids)


def test_noh_inflow_speed_and_density_are_read_from_the_file():
    snap = _noh_on_a_lattice(80, rho0=0.5, u0=2.0)
    res = check_snapshot(snap, "noh")
    par = res.summary["parameters"]
    assert par["u0"]["source"] == "file" and par["u0"]["value"] == pytest.approx(2.0, rel=1e-12)
    assert par["rho0"]["value"] == pytest.approx(0.5, rel=1e-9)
    assert np.allclose(par["centre"]["value"], 0.0, atol=1e-9)
    assert res.summary["l1_u"] < 1e-9 and res.summary["shock_radius"] == pytest.approx(0.1)
    # the defaults (u0 = 1, rho0 = 1) would be badly wrong on this file: a flag is used, with a warning
    forced = check_snapshot(snap, "noh", u0=1.0, rho0=1.0)
    assert forced.summary["l1_u"] > 0.5 and any("disagrees with the file" in n for n in forced.summary["notes"])


def test_particles_sharing_an_id_are_noted():
    """A file holding some particles twice (or IDs never set) gets a note naming how many
    share an ID; unique IDs, or none stored, get none."""
    n = _noh_on_a_lattice(40).n

    def notes(ids):
        snap = _noh_on_a_lattice(40, ids=ids)
        return [note for note in check_snapshot(snap, "noh").summary["notes"] if "share their ID" in note]

    assert notes(np.arange(1, n + 1)) == [] and notes(None) == []
    twice = np.arange(1, n + 1)
    twice[-5:] = twice[:5]  # five IDs written twice
    assert len(notes(twice)) == 1 and notes(twice)[0].startswith(f"10 of the {n} particles")
    assert notes(np.zeros(n, int))[0].startswith(f"{n} of the {n} particles")


def test_sound_wave_amplitude_wavelength_and_direction_are_read_from_the_file():
    from analytic import soundwave

    lam, A, t = 0.5, 3e-3, 0.1
    sol = soundwave.solve(gamma=1.4, rho0=2.0, p0=0.9, amplitude=A, wavelength=lam)
    x = _lattice(64, 2)
    s = x[:, 0]
    rho, u, p = sol.profile(s, t)
    snap = _snapshot(x, np.outer(u, [1.0, 0.0]), rho / rho.sum() * 2.0, rho, p, dim=2, box=[1.0, 1.0], t=t,
                     gamma=1.4)
    res = check_snapshot(snap, "soundwave")
    par = {k: v["value"] for k, v in res.summary["parameters"].items()}
    assert par["wavelength"] == pytest.approx(lam) and par["direction"] == "x"
    assert par["amplitude"] == pytest.approx(A) and par["rho0"] == pytest.approx(2.0, rel=1e-12)
    assert res.summary["l1_u"] < 1e-8 * sol.sound_speed and abs(res.summary["phase_error"]) < 1e-6
    assert res.summary["problem"] == "soundwave2d"


def test_sod_states_are_read_where_the_waves_have_not_arrived():
    from analytic import riemann

    left, right, t = (2.0, 0.0, 3.0), (0.5, 0.0, 0.2), 0.1
    sol = riemann.solve(left, right, gamma=1.4)
    x = (np.arange(2000) + 0.5) / 1000.0  # SWIFT's box [0, 2], interfaces at 1 and at 0
    rho, u, p, _ = sol.sample(x, t, x0=1.0)
    far = np.abs(x - 1.0) > 0.5
    rho, u, p = np.where(far, np.where(x < 1, left[0], right[0]), rho), np.where(far, 0.0, u), \
        np.where(far, np.where(x < 1, left[2], right[2]), p)
    snap = _snapshot(x, u, rho / 1000.0, rho, p, dim=1, box=[2.0], t=t, gamma=1.4)
    res = check_snapshot(snap, "sod")
    assert res.summary["left"] == pytest.approx(list(left)) and res.summary["right"] == pytest.approx(list(right))
    assert res.summary["parameters"]["left"]["source"] == "file" and res.summary["l1_rho"] < 1e-12


def test_sedov_energy_from_the_file_in_swifts_1d_convention(tmp_path):
    """SWIFT's SedovBlast_1D puts E = 1 in the whole slab: compared as Kamm & Timmes's E =
    0.5 per half-space, read from the file (a slab with E = 1 per half-space read as such
    would put the shock 26% further out and multiply the L1)."""
    from reference import runner, scenes

    sc = scenes.get_scene("sedov", dim=1, n=200, energy=0.5, rho0=0.7, p0=1e-5, t_end=0.05)
    res = runner.run_scene(sc, runner.make_config(sc), out_dir=tmp_path, snapshots=1)
    from verification.readers import read_snapshot

    snap = read_snapshot(sorted(tmp_path.glob("snapshot_*.hdf5"))[-1])
    out = check_snapshot(snap, "sedov")
    par = {k: v["value"] for k, v in out.summary["parameters"].items()}
    assert par["energy"] == pytest.approx(0.5, rel=2e-2)   # the run's energy error is ~1e-3
    assert par["rho0"] == pytest.approx(0.7, rel=1e-12) and par["p0"] == pytest.approx(1e-5, rel=1e-3)
    assert par["centre"] == pytest.approx([0.5], abs=1e-9)
    assumed = check_snapshot(snap, "sedov", energy=1.0, rho0=1.0)
    assert assumed.summary["l1_rho"] > 3 * out.summary["l1_rho"]
    assert len([n for n in assumed.summary["notes"] if "disagrees" in n]) == 2
    assert res.state.n == snap.n


def test_centre_of_the_wrong_length_is_bad_input(capsys):
    path = "tests/data/swift/sodshock_1d_450.hdf5"
    assert main(["check", path, "--problem", "sedov", "--centre", "1,1"]) == 2
    assert main(["check", path, "--problem", "sod", "--energy", "2"]) == 2  # not an option of sod
    err = capsys.readouterr().err
    assert "Traceback" not in err and "--centre" in err and "does not apply to sod" in err


def test_kh_and_square_are_judged_from_a_series_with_the_suites_measures(tmp_path):
    from reference import runner, scenes
    from verification.problems.shared import CONFIGS
    from verification.readers import read_snapshot
    from verification.studies.suite import execute

    for name, kw, cfg in (("kh", dict(n=16, t_end=0.3), {}), ("square", dict(n=16, t_end=0.4), CONFIGS["viscous"])):
        sc = scenes.get_scene(name, **kw)
        out = tmp_path / name
        runner.run_scene(sc, runner.make_config(sc, **cfg), out_dir=out, snapshots=4)
        snaps = [read_snapshot(f) for f in sorted(out.glob("snapshot_*.hdf5"))]
        results, series = check_series(snaps, name)
        suite_run = execute(problems.get(name).spec("x", cfg, **kw))
        if name == "kh":
            assert results[0].summary["parameters"]["amplitude"]["value"] == pytest.approx(0.01, rel=1e-6)
            assert results[0].summary["parameters"]["layer"]["value"] == pytest.approx(0.025, rel=2e-2)
            # at the snapshot times the series and the suite see the same amplitude, to the difference
            # between the two runs (output times shorten the snapshot run's steps; the suite's sampler
            # interpolates log M between its steps): measured 1e-3
            t_suite = np.asarray(suite_run["kh"]["times"])
            for t, M in zip(series["kh"]["times"], series["kh"]["amplitude"]):
                k = int(np.argmin(np.abs(t_suite - t)))
                if abs(t_suite[k] - t) < 1e-9:
                    assert M == pytest.approx(suite_run["kh"]["amplitude"][k], rel=5e-3)
        else:
            hist = {round(h["t"], 9): h for h in suite_run["square_history"]}
            same = [h for h in series["square_history"] if round(h["t"], 9) in hist]
            assert same and len(series["square_history"]) == len(snaps)
            for h in same:
                    assert h["deformation"] == pytest.approx(hist[round(h["t"], 9)]["deformation"], abs=0.02)
                    assert h["pressure_blip"] == pytest.approx(hist[round(h["t"], 9)]["pressure_blip"], rel=0.05)
        with pytest.raises(ValueError, match="series"):
            check_series(snaps[:1], name)


def test_check_lists_the_registry_in_its_help(capsys):
    with pytest.raises(SystemExit):
        main(["check", "--help"])
    out = capsys.readouterr().out
    assert all(name in out for name in problems.names())


@pytest.mark.parametrize("tier", ["quick", "full"])
def test_committed_reports_are_judged_identically_by_the_registry(tier):
    """The numbers did not change when the problems moved into their modules: every row
    of the committed reports, re-judged from its stored runs, has the committed verdict,
    checks and orders."""
    from pathlib import Path

    from verification.output.jsonio import plain
    from verification.studies.report import _summary
    from verification.studies.verdicts import group

    doc = json.loads((Path(__file__).resolve().parents[2] / "reports" / tier / "results.json").read_text())
    verdicts = judge_all(doc["runs"])
    # the consistency rows are computed with the report, not from runs; the fitted orders
    # come from LAPACK's least squares, whose last bits differ between NumPy builds
    assert_same([plain(v.as_dict()) for v in verdicts], [v for v in doc["verdicts"] if v["problem"] != "consistency"])
    assert_same(plain(_summary(verdicts, group(doc["runs"]))[1]), {k: v for k, v in doc["orders"].items()
                                                                   if not k.startswith("consistency/")})


def assert_same(a, b, where="", rel=1e-12):
    """``a == b`` with floats equal to ``rel`` (a few ulps of a fit's round-off; absolutely
    for the values near zero, the orders of a quantity at round-off, whose fits are
    ill-conditioned), every other value (verdicts, labels, keys, booleans) exactly."""
    assert type(a) is type(b) or {type(a), type(b)} <= {int, float}, f"{where}: {a!r} vs {b!r}"
    if isinstance(a, dict):
        assert a.keys() == b.keys(), f"{where}: keys {sorted(a)} vs {sorted(b)}"
        for k in a:
            assert_same(a[k], b[k], f"{where}/{k}", rel)
    elif isinstance(a, list):
        assert len(a) == len(b), f"{where}: {len(a)} entries vs {len(b)}"
        for k, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{k}]", rel)
    elif isinstance(a, float) and not isinstance(a, bool):
        assert a == pytest.approx(b, rel=rel, abs=rel, nan_ok=True), f"{where}: {a!r} vs {b!r}"
    else:
        assert a == b, f"{where}: {a!r} vs {b!r}"


def test_assert_same_catches_what_the_committed_reports_must_not_change():
    row = {"verdict": "pass", "orders": {"rho": {"order": 0.95, "local": [0.93, 0.97]}}, "n": 3}
    assert_same(row, {"verdict": "pass", "orders": {"rho": {"order": 0.95 * (1 + 1e-15), "local": [0.93, 0.97]}},
                      "n": 3})
    for other in ({**row, "verdict": "fail"}, {**row, "n": 4},
                  {**row, "orders": {"rho": {"order": 0.95 * (1 + 1e-9), "local": [0.93, 0.97]}}},
                  {**row, "orders": {"rho": {"order": 0.95, "local": [0.93]}}}):
        with pytest.raises(AssertionError):
            assert_same(row, other)


def test_a_file_that_is_no_blast_is_refused_when_judged_as_one(tmp_path):
    """SWIFT's Sod tube judged as a Sedov blast: its ambient pressure is a third of the
    exact shock's, which the pressureless solution assumes is none, so it is refused, not
    judged; a real blast's is not even noted."""
    from reference import runner, scenes
    from verification.readers import read_snapshot

    with pytest.raises(ValueError, match=r"not a sedov set-up.*28% of the exact shock's post-shock pressure"):
        check_snapshot(read_snapshot("tests/data/swift/sodshock_1d_450.hdf5"), "sedov")
    # PySPH's tube: its lowest-pressure tenth spans the rarefaction (0.10-0.30), a spread
    # that rounded the parameter p0 to the set-up's 0 and let the tube be judged as a blast
    with pytest.raises(ValueError, match=r"not a sedov set-up.*ambient pressure \(0.1094\)"):
        check_snapshot(read_snapshot("tests/data/pysph/sod_shocktube_adke_720.npz"), "sedov")
    sc = scenes.get_scene("sedov", dim=1, n=200, energy=0.5, rho0=0.7, p0=1e-5, t_end=0.05)
    runner.run_scene(sc, runner.make_config(sc), out_dir=tmp_path, snapshots=1)
    blast = check_snapshot(read_snapshot(sorted(tmp_path.glob("snapshot_*.hdf5"))[-1]), "sedov")
    assert not [n for n in blast.summary["notes"] if "post-shock pressure" in n], blast.summary["notes"]


# -- a file that is not the problem's set-up is refused, not judged ----------------------------
def _uniform(n, dim, v=None, rho=1.0, p=0.6, t=0.5):
    x = _lattice(n, dim)
    N = x.shape[0]
    vel = np.zeros((N, dim)) if v is None else v(x)
    return _snapshot(x, vel, np.full(N, rho / N), np.full(N, rho), np.full(N, p), dim=dim, box=[1.0] * dim, t=t)


def test_a_still_box_is_no_sound_wave_and_a_wave_is_one():
    with pytest.raises(ValueError, match="not a soundwave set-up.*no wave"):
        check_snapshot(_uniform(64, 1), "soundwave")
    c = np.sqrt(5 / 3 * 0.6)
    wave = _uniform(64, 1, v=lambda x: 1e-4 * c * np.sin(2 * np.pi * x[:, :1]))
    assert check_snapshot(wave, "soundwave").summary["l1_u"] >= 0


def test_a_shock_tube_or_a_steepened_wave_is_no_linear_sound_wave():
    """The linear solution holds for small amplitudes, before the wave steepens: SWIFT's Sod
    tube (its velocity 0.5 of the sound speed) was judged as a wave and given errors; a wave
    of 0.05 past its shock-formation time ``lambda / (pi (gamma + 1) A c0)`` too."""
    with pytest.raises(ValueError, match=r"not a soundwave set-up.*0.54 of the sound speed"):
        check_snapshot(read_snapshot("tests/data/swift/sodshock_1d_450.hdf5"), "soundwave")
    c = np.sqrt(5 / 3 * 0.6)
    t_shock = 1.0 / (np.pi * (5 / 3 + 1) * 0.05 * c)
    for t, refused in ((0.9 * t_shock, False), (1.1 * t_shock, True)):
        wave = _uniform(256, 1, v=lambda x: 0.05 * c * np.sin(2 * np.pi * x[:, :1]), t=t)
        if refused:
            with pytest.raises(ValueError, match="not a soundwave set-up.*steepens into a shock"):
                check_snapshot(wave, "soundwave")
        else:
            assert check_snapshot(wave, "soundwave").summary["l1_u"] >= 0


def test_a_shock_tube_or_a_clump_is_no_uniform_state():
    """A uniform state holds its mass evenly; SWIFT's and PySPH's Sod tubes (8:1 in density)
    were judged as one. A lattice perturbed by 0.2 spacings (the suite's largest) is one."""
    for path in ("tests/data/swift/sodshock_1d_450.hdf5", "tests/data/pysph/sod_shocktube_adke_720.npz"):
        with pytest.raises(ValueError, match="not a uniform set-up.*mass along x is uneven"):
            check_snapshot(read_snapshot(path), "uniform")
    rng = np.random.default_rng(3)
    snap = _uniform(32, 2)
    snap.x[:] = np.mod(snap.x + rng.uniform(-0.2, 0.2, snap.x.shape) / 32, 1.0)
    assert check_snapshot(snap, "uniform").summary["l1_rho"] >= 0
    clump = _uniform(32, 2)
    clump.x[:, 1] = np.where(clump.x[:, 1] > 0.5, 0.5 + 0.5 * (clump.x[:, 1] - 0.5), clump.x[:, 1])  # y > 3/4 emptied
    with pytest.raises(ValueError, match="not a uniform set-up.*mass along y is uneven"):
        check_snapshot(clump, "uniform")


def _sedov_on_a_lattice(n, t=0.05):
    """A 2-D Sedov blast's exact state at ``t`` on an n x n lattice of the unit box (p0 1e-6),
    its ambient gas stirred at 1e-8."""
    from analytic import sedov

    sol = sedov.solve(gamma=5 / 3, nu=2, energy=1.0, rho0=1.0)
    x = _lattice(n, 2)
    d = x - 0.5
    r = np.hypot(*d.T)
    rho, u, p = sol.profile(r, t)
    v = u[:, None] * d / np.maximum(r, 1e-12)[:, None]
    v += 1e-8 * np.random.default_rng(1).standard_normal(v.shape)  # a code's ambient gas is never exactly still
    return _snapshot(x, v, np.full(len(r), 1.0 / n**2), rho, np.maximum(p, 1e-6), dim=2, box=[1.0, 1.0], t=t)


def test_a_blast_an_inflow_a_vortex_and_a_tube_are_told_apart():
    """Each problem refuses the others' flows by what its theory assumes: a shock tube's flow
    is planar, a blast expands into gas at rest, Noh's cold gas flows in, Gresho's turns.
    Before, a blast was judged as a 2-D Sod tube and as a Noh inflow, an inflow as a blast,
    and a box at rest as a Gresho vortex (its round-off turning "anticlockwise")."""
    blast, inflow = _sedov_on_a_lattice(64), _noh_on_a_lattice(40)
    assert check_snapshot(blast, "sedov2d").summary["l1_rho"] >= 0
    assert check_snapshot(inflow, "noh2d").summary["l1_rho"] >= 0
    with pytest.raises(ValueError, match="not a sod set-up.*across the tube as much as along it"):
        check_snapshot(blast, "sod")
    with pytest.raises(ValueError, match="not a noh set-up.*cold gas hardly moves"):
        check_snapshot(blast, "noh2d")
    with pytest.raises(ValueError, match="not a sedov set-up.*ambient gas moves"):
        check_snapshot(inflow, "sedov2d")
    rest = _uniform(32, 2, p=5.0)
    d = rest.x - 0.5
    rest.v[:] = 1e-15 * np.stack([-d[:, 1], d[:, 0]], axis=1)  # at rest to round-off, "turning" anticlockwise
    with pytest.raises(ValueError, match="not a gresho set-up.*against the vortex's"):
        check_snapshot(rest, "gresho")
    with pytest.raises(ValueError, match="not a sod set-up.*the left and right states are the same"):
        check_snapshot(rest, "sod")
    still = _uniform(32, 2, t=0.2)  # a tube's initial jump, yet t = 0.2 and nothing moves
    dense = still.x[:, 0] < 0.5
    still.rho[:], still.P[:] = np.where(dense, 1.0, 0.125), np.where(dense, 1.0, 0.1)
    with pytest.raises(ValueError, match="not a sod set-up.*the gas is at rest"):
        check_snapshot(still, "sod")
    # a planar 2-D tube (the exact Sod state along x, noise across it) is a tube
    from analytic import riemann

    x = _lattice(64, 2) * [2.0, 0.25]
    rho, u, p, _ = riemann.solve((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), gamma=1.4).sample(x[:, 0], 0.1, x0=1.0)
    v = np.stack([u, 1e-4 * np.random.default_rng(0).standard_normal(len(u))], axis=1)
    tube = _snapshot(x, v, rho * 0.5 / 64**2, rho, p, dim=2, box=[2.0, 0.25], t=0.1, gamma=1.4)
    tube.periodic = False
    assert check_snapshot(tube, "sod").summary["l1_rho"] >= 0


def test_a_tube_without_a_jump_is_no_shock_tube():
    x = (np.arange(400) + 0.5) / 200.0
    snap = _snapshot(x, np.zeros(400), np.full(400, 1 / 200), np.ones(400), np.ones(400), dim=1, box=[2.0], t=0.2,
                     gamma=1.4)
    with pytest.raises(ValueError, match="not a sod set-up.*same"):
        check_snapshot(snap, "sod")


def test_a_vortex_turning_the_wrong_way_or_flowing_out_is_no_gresho_vortex():
    from analytic import gresho

    def vortex(sign):
        def v(x):
            d = x - 0.5
            r = np.hypot(*d.T)
            vphi = gresho.solve().profile(r)[1]
            return sign * vphi[:, None] * np.stack([-d[:, 1], d[:, 0]], axis=1) / np.maximum(r, 1e-12)[:, None]
        return v

    assert check_snapshot(_uniform(32, 2, v=vortex(+1.0), p=5.0), "gresho").summary["l1_u"] >= 0
    with pytest.raises(ValueError, match="not a gresho set-up.*anticlockwise"):
        check_snapshot(_uniform(32, 2, v=vortex(-1.0), p=5.0), "gresho")


def test_gas_flowing_out_is_no_noh_inflow():
    x = _lattice(40, 2, 2.0) - 1.0
    r = np.hypot(*x.T)
    x, r = x[(r < 0.95) & (r > 0)], r[(r < 0.95) & (r > 0)]
    v = x / r[:, None]  # outward at speed 1, cold
    snap = _snapshot(x, v, np.full(len(r), (2 / 40) ** 2), np.ones(len(r)), np.full(len(r), 1e-6), dim=2, box=None,
                     t=0.1)
    with pytest.raises(ValueError, match="not a noh set-up"):
        check_snapshot(snap, "noh")


def test_a_box_without_a_dense_square_is_no_square_test():
    with pytest.raises(ValueError, match="not a square set-up.*not denser"):
        check_snapshot(_uniform(32, 2, p=2.5, t=0.0), "square")


def _suite_run(name):
    """A problem's cheapest quick-tier run of the reference (its default configuration)."""
    runs = problems.get(name).runs("quick")
    return min(runs, key=lambda r: (r.label != "default", r.resolution))


@pytest.mark.parametrize("name", [n for n in problems.names() if problems.get(n).has_profile])
def test_the_suite_judges_a_reference_run_as_check_judges_its_snapshot(name, tmp_path, capsys):
    """One comparison per problem: the suite's numbers for a reference run are those of
    ``sphverify check`` on the run's last snapshot (the set-up read from the file's record),
    to the bit."""
    from reference import runner, scenes

    from verification.studies import suite

    run = _suite_run(name)
    out = suite.execute(run)
    assert "failed" not in out, out.get("failed")
    scene = scenes.get_scene(run.scene, **dict(run.params))
    runner.run_scene(scene, suite.run_config(scene, run), out_dir=tmp_path, snapshots=1)
    files = sorted(str(p) for p in tmp_path.glob("snapshot_*.hdf5"))
    capsys.readouterr()
    code = main(["check", *(files if problems.get(name).series else files[-1:]), "--problem", name, "--json"])
    sm = json.loads(capsys.readouterr().out)
    assert code == 0
    errors = out["errors"]
    judged = [k for k in errors if k.startswith(("l1_", "l2_", "linf_", "binned_l1_"))]
    assert len(judged) >= 12 or name == "square"  # particle L1, L2, L-inf, count L1 of rho, u, p; binned
    for k in judged:
        assert sm[k] == errors[k], k
    measured = problems.get(name).measures_from_check(sm)  # under the suite's names
    assert measured or problems.get(name).family in ("gresho", "square", "kh", "noh")
    for k, v in measured.items():
        assert v == errors[k] or (v != v and errors[k] != errors[k]), k
    assert errors["n_compared"] == sm["n"]
    assert all(v["source"] != "default" for k, v in sm["parameters"].items() if k in problems.get(name).options
               and k in problems.get(name).setup_options(scene))


def test_the_work_precision_plot_names_the_particle_numbers_of_one_line(tmp_path, monkeypatch):
    """A ladder whose coarsest run has the least error (pre-asymptotic) reads as such only
    with the points' particle numbers: the line with the most runs is labelled, the others
    not (they share the ladder; seven labelled lines were unreadable)."""
    from verification.problems import figures

    drawn = {}

    def keep(fig, path, dpi=100):
        drawn["texts"] = [t.get_text() for ax in fig.axes for t in ax.texts]

    monkeypatch.setattr(figures, "save_png", keep)

    def runs(ns):
        return [{"n": n, "wall_s": 0.01 * n, "errors": {"l1_rho": 1.0 / n}} for n in ns]

    figures.plot_work_precision("sod", {"default": runs([112, 225, 450, 900]), "energy": runs([112, 225, 450])},
                                tmp_path / "wp.png")
    assert drawn["texts"] == ["N = 112", "N = 225", "N = 450", "N = 900"]
    figures.plot_work_precision("sedov2d_dt", {"default": runs([10, 20])}, tmp_path / "wp.png",
                                point_text=lambda r: f"CFL {1.0 / r['n']:g}")  # a time-step ladder's own labels
    assert drawn["texts"] == ["CFL 0.1", "CFL 0.05"]
