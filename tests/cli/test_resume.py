"""Interrupted runs lose nothing and resume bit for bit; a run that cannot continue stops
with the last good state; series mixing runs are refused (issue 12)."""
import shutil

import h5py
import numpy as np
import pytest

from reference import density, runner, scenes
from reference.pairs.domain import Domain
from reference.physics.kernels import get_kernel
from reference.simulation import SimulationError
from verification.cli import main

FIELDS = ("Coordinates", "Velocities", "Densities", "SmoothingLengths", "Entropies", "InternalEnergies",
          "ViscosityParameters")


def _fields(path):
    with h5py.File(path, "r") as f:
        return {k: f["PartType0"][k][...] for k in FIELDS}, f["Header"].attrs["RunID"]


def _interrupted_twin(tmp_path, scene, cfg, keep=2, snapshots=4):
    """An uninterrupted run, and a copy of it cut after snapshot ``keep`` (as SIGKILL would
    leave it) then resumed."""
    a, b = tmp_path / "a", tmp_path / "b"
    runner.run_scene(scene, cfg, out_dir=a, snapshots=snapshots)
    b.mkdir()
    for k in range(keep + 1):
        shutil.copy(a / f"snapshot_{k:04d}.hdf5", b)
    return a, b


@pytest.mark.parametrize("scene_name,options", [
    ("sod", {"viscosity": "cullen_dehnen"}),
    ("sod", {"viscosity": "balsara", "formulation": "energy"}),
    ("sedov", {"n": 12}),
])
def test_resume_is_bit_for_bit(tmp_path, scene_name, options):
    opts = dict(options)
    scene = scenes.get_scene(scene_name, n=opts.pop("n", 100))
    cfg = runner.make_config(scene, **opts)
    a, b = _interrupted_twin(tmp_path, scene, cfg)
    (b / "conserved.csv").write_text("garbage,\x00\nnot a record")  # resume must not need it
    runner.run_scene(scene, cfg, out_dir=b, snapshots=4, resume=True, notify=lambda m: None)
    fa, ida = _fields(a / "snapshot_0004.hdf5")
    fb, idb = _fields(b / "snapshot_0004.hdf5")
    for k in FIELDS:
        assert np.array_equal(fa[k], fb[k]), k
    assert ida == idb
    assert (a / "conserved.csv").read_text() == (b / "conserved.csv").read_text()


def test_truncated_last_snapshot_falls_back_with_a_message(tmp_path):
    scene = scenes.get_scene("sod", n=100)
    cfg = runner.make_config(scene)
    a, b = _interrupted_twin(tmp_path, scene, cfg, keep=3)
    raw = (b / "snapshot_0003.hdf5").read_bytes()
    (b / "snapshot_0003.hdf5").write_bytes(raw[: len(raw) // 3])
    said = []
    runner.run_scene(scene, cfg, out_dir=b, snapshots=4, resume=True, notify=said.append)
    assert len(said) == 1 and "snapshot_0003.hdf5" in said[0] and "snapshot before it" in said[0]
    assert (b / "snapshot_0003.hdf5.unreadable").exists()
    for k in FIELDS:
        assert np.array_equal(_fields(a / "snapshot_0004.hdf5")[0][k], _fields(b / "snapshot_0004.hdf5")[0][k])


def test_resume_cli_reports_the_fallback_in_one_line(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["run", "sod", "--n", "60", "--snapshots", "3", "--out", str(out)]
    assert main(args) == 0
    (out / "snapshot_0003.hdf5").unlink()
    (out / "snapshot_0002.hdf5").write_bytes(b"\x89HDF\r\n\x1a\n truncated")
    capsys.readouterr()
    assert main(args + ["--resume"]) == 0
    err = capsys.readouterr().err
    assert "snapshot_0002.hdf5 cannot be read" in err and "Traceback" not in err
    assert (out / "snapshot_0003.hdf5").exists()


def test_conserve_refuses_a_series_mixing_two_runs(tmp_path, capsys):
    one, two = tmp_path / "one", tmp_path / "two"
    for out in (one, two):
        assert main(["run", "sod", "--n", "60", "--snapshots", "2", "--out", str(out)]) == 0
    capsys.readouterr()
    same = [str(one / f"snapshot_{k:04d}.hdf5") for k in range(3)]
    assert main(["conserve", *same, "--tol-energy", "1"]) == 0
    mixed = [str(one / "snapshot_0000.hdf5"), str(two / "snapshot_0001.hdf5"), str(one / "snapshot_0002.hdf5")]
    assert main(["conserve", *mixed, "--tol-energy", "1"]) == 2
    err = capsys.readouterr().err
    assert "different runs" in err and len(err.strip().splitlines()) == 1


def test_lost_neighbours_raise_a_density_error_not_an_attribute_error():
    """A particle far from all others: its h cannot reach them within the regrow attempts."""
    dom = Domain((0.0,), (1.0,), ("open",))
    x = np.concatenate([np.linspace(0, 1, 50), [1e9]])[:, None]
    m = np.full(51, 0.02)
    with pytest.raises(density.DensityError) as exc:
        density.compute_density(get_kernel("cubic", 1), dom, x, np.zeros_like(x), m, np.full(51, 0.04))
    assert list(exc.value.particles) == [50]


def test_a_run_that_cannot_continue_keeps_the_last_good_state(tmp_path, monkeypatch):
    """The density iteration fails at the 6th step: the run stops with SimulationError and
    the snapshot written is the state after step 5 (not the initial one)."""
    scene = scenes.get_scene("sod", n=60)
    cfg = runner.make_config(scene)
    real = density.compute_density
    calls = {"n": 0}

    def failing(*args, **kw):
        calls["n"] += 1
        if calls["n"] == 7:  # 1 for the initial state, then one per step
            raise density.DensityError("neighbours lost (injected)", np.array([3]))
        return real(*args, **kw)

    monkeypatch.setattr("reference.simulation.compute_density", failing)
    with pytest.raises(SimulationError) as exc:
        runner.run_scene(scene, cfg, out_dir=tmp_path, snapshots=1)
    res = exc.value.result
    assert res.steps == 5 and "neighbours lost" in str(exc.value)
    assert res.state.t == pytest.approx(res.record["t"][-1]) and res.state.t > 0
    last = sorted(tmp_path.glob("snapshot_*.hdf5"))[-1]
    with h5py.File(last, "r") as f:
        assert float(f["Header"].attrs["Time"][0]) == res.state.t
        assert np.array_equal(f["PartType0/Coordinates"][:, 0], res.state.x[:, 0])


@pytest.mark.parametrize("timesteps", ["global", "individual"])
def test_the_last_good_state_is_the_state_after_the_last_step(monkeypatch, timesteps):
    """The state a failed run keeps (written into the same arrays at every step) is, field
    for field and bit for bit, the state of the same run stopped after that step, though
    the failing step had already written into the state's arrays in place."""
    monkeypatch.setattr("reference.simulation.COPY_INTO_MIN", 0)  # refilled from 256 particles on
    scene = scenes.get_scene("sedov", dim=2, n=16, p0=1e-6, t_end=0.02)
    cfg = runner.make_config(scene, timesteps=timesteps)
    reference = runner.make_simulation(scene, cfg)
    with pytest.raises(SimulationError, match="max_steps"):
        reference.run(0.02, max_steps=5)
    real = density.compute_density
    calls = {"n": 0}

    def failing(*args, **kw):
        calls["n"] += 1
        res = real(*args, **kw)
        if calls["n"] == 7:  # 1 for the initial state, then one per step
            args[3][:] = np.nan  # the failing step's density pass wrote into v in place
            raise density.DensityError("neighbours lost (injected)", np.array([3]))
        return res

    monkeypatch.setattr("reference.simulation.compute_density", failing)
    with pytest.raises(SimulationError, match="injected") as failed:
        runner.make_simulation(scene, cfg).run(0.02)
    want, got = reference.state, failed.value.result.state  # the state itself after step 5
    assert failed.value.result.steps == 5
    for name, value in want.__dict__.items():
        assert np.array_equal(getattr(got, name), value), name


def test_a_damaged_restart_state_falls_back_to_the_particles(tmp_path):
    """A RestartState whose arrays do not fit the particles is ignored with a notice (the
    run resumes from the particles, no longer bit for bit) instead of failing later."""
    scene = scenes.get_scene("sod", n=60)
    cfg = runner.make_config(scene)
    a, b = _interrupted_twin(tmp_path, scene, cfg, keep=1, snapshots=2)
    with h5py.File(b / "snapshot_0001.hdf5", "a") as f:
        del f["RestartState/derivs/a"]
        f["RestartState/derivs/a"] = np.zeros((3, 1))
    said = []
    runner.run_scene(scene, cfg, out_dir=b, snapshots=2, resume=True, notify=said.append)
    assert any("no restart state" in s for s in said)
    fa, fb = _fields(a / "snapshot_0002.hdf5")[0], _fields(b / "snapshot_0002.hdf5")[0]
    assert np.allclose(fa["Densities"], fb["Densities"], rtol=1e-4)  # resumed from the particles: close, not equal
