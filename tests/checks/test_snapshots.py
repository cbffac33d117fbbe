"""Readers, `sphverify check` and `sphverify conserve` on files in each layout."""
import json
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from analytic import riemann
from verification.studies.check import check_snapshot
from verification.cli import main
from verification.readers import SnapshotError, read_snapshot

DATA = Path(__file__).resolve().parents[1] / "data"  # small copies of real files (../shared/data)
SWIFT_FILE = DATA / "swift" / "sodshock_1d_450.hdf5"
PYSPH_FILE = DATA / "pysph" / "sod_shocktube_adke_720.npz"


def exact_sod_particles(n_dense=200, t=0.2, gamma=1.4, x0=0.0, a=-0.5, b=0.5):
    """Particles placed on the exact Sod solution (equal masses), a perfect 'code'."""
    sol = riemann.solve((1, 0, 1), (0.125, 0, 0.1), gamma=gamma)
    x = np.concatenate([np.linspace(a, x0, n_dense, endpoint=False), np.linspace(x0, b, n_dense // 8, endpoint=False)])
    x += 0.5 * np.diff(np.append(x, b))
    rho, u, p, e = sol.sample(x, t, x0=x0)
    m = np.full(x.size, (x0 - a) / n_dense)
    return x, u, rho, p, e, m


def write_gadget(path, x, v, m, rho, u, h, t, box, singular=True, swift=False, gamma=None, with_masses=True):
    with h5py.File(path, "w") as f:
        hd = f.create_group("Header")
        hd.attrs["Time"] = t if not swift else np.array([t])
        hd.attrs["BoxSize"] = box if not swift else np.array([box, box, box])
        hd.attrs["NumPart_ThisFile"] = np.array([len(m), 0, 0, 0, 0, 0])
        hd.attrs["MassTable"] = np.zeros(6) if with_masses else np.array([m[0], 0, 0, 0, 0, 0])
        if swift:
            hd.attrs["Dimension"] = np.array([1])
            hd.attrs["Code"] = b"SWIFT"
            hs = f.create_group("HydroScheme")
            hs.attrs["Adiabatic index"] = np.array([gamma], dtype=np.float32)
            hs.attrs["Kernel gamma"] = np.array([1.732051], dtype=np.float32)
        g = f.create_group("PartType0")
        X = np.zeros((len(x), 3))
        X[:, 0] = x
        V = np.zeros((len(x), 3))
        V[:, 0] = v
        g["Coordinates"] = X
        g["Velocities"] = V
        if with_masses:
            g["Masses"] = m
        g["Density" if singular else "Densities"] = rho
        g["InternalEnergy" if singular else "InternalEnergies"] = u
        g["SmoothingLength" if singular else "SmoothingLengths"] = h
        g["ParticleIDs"] = np.arange(len(x), dtype=np.uint64)


def write_pysph_npz(path, arrays, t, with_m=True):
    """A PySPH version-2 .npz: pickled dicts in 0-d object arrays."""
    props = dict(arrays)
    if not with_m:
        props.pop("m", None)
    particles = {"fluid": {"arrays": props, "properties": {}, "constants": {}, "output_property_arrays": []}}
    p = np.empty((), dtype=object)
    p[()] = particles
    s = np.empty((), dtype=object)
    s[()] = {"t": t, "dt": 1e-4, "count": 10}
    np.savez(path, version=2, particles=p, solver_data=s)


def test_pysph_ids_are_its_global_ids_only_where_a_parallel_run_set_them(tmp_path):
    """PySPH's ``pid`` is the processor's rank and ``gid`` stays UINT_MAX in a serial run:
    neither is then a particle ID, so the snapshot has none (reading ``pid`` made every
    particle of the real serial file share ID 0). Where ``gid`` is set it is the ID. The
    real file of tests/data reads without IDs, and ``check`` notes no shared ones."""
    x, u, rho, p, e, m = exact_sod_particles()
    n = len(x)
    base = dict(x=x, u=u, rho=rho, p=p, e=e, m=m, h=np.full(n, 0.01), pid=np.zeros(n, np.int32),
                tag=np.zeros(n, np.int32))
    write_pysph_npz(tmp_path / "serial.npz", {**base, "gid": np.full(n, 2**32 - 1, np.uint32)}, 0.2)
    assert read_snapshot(tmp_path / "serial.npz").ids is None
    gid = np.arange(n, dtype=np.uint32)[::-1].copy()
    write_pysph_npz(tmp_path / "parallel.npz", {**base, "gid": gid}, 0.2)
    assert np.array_equal(read_snapshot(tmp_path / "parallel.npz").ids, gid)
    assert read_snapshot(PYSPH_FILE).ids is None
    notes = check_snapshot(read_snapshot(PYSPH_FILE), "sod").summary["notes"]
    assert not [note for note in notes if "share their ID" in note]


def test_gadget_layout_perfect_solution_has_zero_error(tmp_path):
    x, u, rho, p, e, m = exact_sod_particles()
    f = tmp_path / "gadget.hdf5"
    write_gadget(f, x, u, m, rho, e, 0.01 * np.ones_like(x), 0.2, 1.0)
    snap = read_snapshot(f)
    assert snap.code == "GADGET" and snap.dim == 1 and snap.time == 0.2
    res = check_snapshot(snap, "sod", gamma=1.4)
    assert res.summary["l1_rho"] < 1e-14 and res.summary["l1_p"] < 1e-14 and res.summary["l1_u"] < 1e-14


def test_gadget_mass_table_and_missing_masses(tmp_path):
    x, u, rho, p, e, m = exact_sod_particles()
    f = tmp_path / "g.hdf5"
    write_gadget(f, x, u, m, rho, e, 0.01 * np.ones_like(x), 0.2, 1.0, with_masses=False)
    assert np.allclose(read_snapshot(f).m, m[0])


def test_swift_layout_gamma_and_h_conversion(tmp_path):
    x, u, rho, p, e, m = exact_sod_particles(gamma=5 / 3)
    f = tmp_path / "swift.hdf5"
    write_gadget(f, x, u, m, rho, e, 0.01 * np.ones_like(x), 0.2, 1.0, singular=False, swift=True, gamma=5 / 3)
    snap = read_snapshot(f)
    assert snap.gamma == 5 / 3  # float32 1.6666666 recognised as 5/3
    assert np.allclose(snap.h, 0.01 * 1.732051, rtol=1e-6)


def test_error_detects_a_wrong_solution(tmp_path):
    x, u, rho, p, e, m = exact_sod_particles()
    f = tmp_path / "bad.hdf5"
    write_gadget(f, x, u, m, rho * 1.01, e, 0.01 * np.ones_like(x), 0.2, 1.0)
    res = check_snapshot(read_snapshot(f), "sod", gamma=1.4)
    V = m / (rho * 1.01)
    reg = res.region
    want = np.sum(V[reg] * 0.01 * rho[reg]) / V[reg].sum()
    assert np.isclose(res.summary["l1_rho"], want, rtol=1e-12)


def test_pysph_npz_and_hdf5_real_particles_only(tmp_path):
    x, u, rho, p, e, m = exact_sod_particles(t=0.15)
    tag = np.zeros(x.size, dtype=np.int32)
    xg = np.concatenate([x, [-0.51, -0.52]])  # two ghosts at a wall, tag != 0
    arrays = {"x": xg, "y": np.zeros_like(xg), "z": np.zeros_like(xg), "u": np.append(u, [0, 0]),
              "v": np.zeros_like(xg), "w": np.zeros_like(xg), "rho": np.append(rho, [1, 1]),
              "p": np.append(p, [1, 1]), "e": np.append(e, [2.5, 2.5]), "m": np.append(m, [m[0], m[0]]),
              "h": np.full(xg.size, 0.005), "tag": np.append(tag, [2, 2])}
    f = tmp_path / "sod_100.npz"
    write_pysph_npz(f, arrays, 0.15)
    snap = read_snapshot(f)
    assert snap.code == "PySPH" and snap.n == x.size and snap.time == 0.15
    assert np.allclose(snap.h, 0.01)  # PySPH h times 2
    assert check_snapshot(snap, "sod").summary["l1_rho"] < 1e-14
    f2 = tmp_path / "sod_100.hdf5"
    with h5py.File(f2, "w") as h:
        h.create_group("solver_data").attrs["t"] = 0.15
        grp = h.create_group("particles").create_group("fluid").create_group("arrays")
        for k, val in arrays.items():
            ds = grp.create_dataset(k, data=val)
            ds.attrs["stored"] = True
    assert read_snapshot(f2).n == x.size
    f3 = tmp_path / "nomass.npz"
    write_pysph_npz(f3, arrays, 0.15, with_m=False)
    with pytest.raises(SnapshotError, match="--mass"):
        read_snapshot(f3)
    assert read_snapshot(f3, mass=m[0]).n == x.size


class _Boom:
    def __reduce__(self):
        return (print, ("executed!",))


def test_pysph_npz_with_malicious_pickle_is_refused(tmp_path, capsys):
    p = np.empty((), dtype=object)
    p[()] = {"fluid": {"arrays": {"x": _Boom()}}}
    np.savez(tmp_path / "evil.npz", version=2, particles=p, solver_data=p)
    with pytest.raises(SnapshotError, match="refusing"):
        read_snapshot(tmp_path / "evil.npz")
    assert "executed!" not in capsys.readouterr().out


def test_plain_npz_and_csv(tmp_path):
    x, u, rho, p, e, m = exact_sod_particles()
    np.savez(tmp_path / "plain.npz", x=x, vx=u, m=m, rho=rho, p=p, time=0.2, gamma=1.4)
    s = read_snapshot(tmp_path / "plain.npz")
    assert s.code == "npz" and check_snapshot(s, "sod").summary["l1_p"] < 1e-14
    rows = "\n".join(",".join(repr(float(v)) for v in row) for row in zip(x, u, m, rho, e))
    (tmp_path / "plain.csv").write_text("x,vx,m,rho,u\n" + rows + "\n")
    s = read_snapshot(tmp_path / "plain.csv")
    assert check_snapshot(s, "sod", gamma=1.4, time=0.2).summary["l1_rho"] < 1e-14


def test_reference_snapshots_round_trip(tmp_path):
    from reference import runner, scenes
    sc = scenes.get_scene("sod", n=100)
    r = runner.run_scene(sc, runner.make_config(sc), out_dir=tmp_path, snapshots=2)
    snap = read_snapshot(tmp_path / "snapshot_0002.hdf5")
    assert snap.code == "sphverify" and snap.periodic and snap.time == pytest.approx(0.2)
    assert np.allclose(snap.rho, r.state.rho) and np.allclose(snap.h, r.state.h)
    res = check_snapshot(snap, "sod")
    from verification.studies.check import judge_result
    assert res.summary["l1_rho"] == judge_result(sc, r).summary["l1_rho"]
    code = main(["conserve", *map(str, sorted(tmp_path.glob("snapshot_*.hdf5"))), "--tol-energy", "1e-4",
                 "--junit", str(tmp_path / "j.xml")])
    assert code == 0 and "<testsuite" in (tmp_path / "j.xml").read_text()


def test_conserve_fails_when_energy_drifts(tmp_path, capsys):
    x, u, rho, p, e, m = exact_sod_particles()
    for k, scale in enumerate((1.0, 1.01)):
        write_gadget(tmp_path / f"s{k}.hdf5", x, u, m, rho, e * scale, 0.01 * np.ones_like(x), 0.1 * k + 0.1, 1.0)
    code = main(["conserve", str(tmp_path / "s0.hdf5"), str(tmp_path / "s1.hdf5"), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 1 and out["passed"]["energy"] is False and out["passed"]["mass"] is True


def test_check_cli_exit_codes(tmp_path, capsys):
    x, u, rho, p, e, m = exact_sod_particles()
    f = tmp_path / "s.hdf5"
    write_gadget(f, x, u, m, rho * 1.02, e, 0.01 * np.ones_like(x), 0.2, 1.0)
    assert main(["check", str(f), "--problem", "sod", "--gamma", "1.4", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d) >= {"l1_rho", "l1_u", "l1_p", "n", "time"}
    assert main(["check", str(f), "--problem", "sod", "--gamma", "1.4", "--max-l1", "1e-3"]) == 1
    assert main(["check", str(f), "--problem", "sod", "--gamma", "1.4", "--max-l1", "rho=0.1,u=0.1,p=0.1"]) == 0
    assert main(["check", str(f), "--problem", "sod", "--gamma", "1.4", "--plot", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").stat().st_size > 1000


def _bad(tmp_path, name, content: bytes):
    f = tmp_path / name
    f.write_bytes(content)
    return f


@pytest.mark.parametrize("case", ["missing", "truncated", "notpart", "mismatch", "nan", "negmass", "negrho",
                                  "empty", "dir", "garbage", "wrongproblem", "notime"])
def test_bad_input_one_line_exit_2(tmp_path, capsys, case):
    x, u, rho, p, e, m = exact_sod_particles()
    good = tmp_path / "good.hdf5"
    write_gadget(good, x, u, m, rho, e, 0.01 * np.ones_like(x), 0.2, 1.0)
    args = ["--problem", "sod"]
    if case == "missing":
        f = tmp_path / "nope.hdf5"
    elif case == "truncated":
        f = _bad(tmp_path, "t.hdf5", good.read_bytes()[:3000])
    elif case == "notpart":
        f = tmp_path / "np.hdf5"
        with h5py.File(f, "w") as h:
            h.create_group("Header")
    elif case in ("mismatch", "nan", "negmass", "negrho", "empty"):
        f = tmp_path / f"{case}.hdf5"
        xx, mm, rr = x.copy(), m.copy(), rho.copy()
        if case == "nan":
            rr[3] = np.nan
        if case == "negmass":
            mm[2] = -1
        if case == "negrho":
            rr[2] = 0
        if case == "empty":
            xx, mm, rr, uu, ee = x[:0], m[:0], rho[:0], u[:0], e[:0]
        else:
            uu, ee = u, e
        write_gadget(f, xx, uu, mm, rr, ee, 0.01 * np.ones_like(xx), 0.2, 1.0)
        if case == "mismatch":
            with h5py.File(f, "a") as h:
                del h["PartType0/Density"]
                h["PartType0/Density"] = rho[:-3]
    elif case == "dir":
        f = tmp_path
    elif case == "garbage":
        f = _bad(tmp_path, "g.npz", b"PK\x03\x04 this is not a zip")
    elif case == "wrongproblem":
        f, args = good, ["--problem", "gresho"]
    elif case == "notime":
        f = tmp_path / "nt.npz"
        np.savez(f, x=x, vx=u, m=m, rho=rho, p=p)
    code = main(["check", str(f), *args])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1 and str(f.name) in err


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(min_size=0, max_size=4000), cut=st.integers(0, 20000), suffix=st.sampled_from([".hdf5", ".npz", ".csv"]))
def test_fuzz_readers_never_crash(tmp_path, data, cut, suffix):
    """Random bytes, and prefixes of real files with bytes flipped: only SnapshotError."""
    x, u, rho, p, e, m = exact_sod_particles(n_dense=40)
    base = tmp_path / f"base{suffix}"
    if suffix == ".hdf5":
        write_gadget(base, x, u, m, rho, e, 0.01 * np.ones_like(x), 0.2, 1.0)
    elif suffix == ".npz":
        write_pysph_npz(base, {"x": x, "rho": rho, "m": m, "e": e, "p": p, "u": u}, 0.2)
    else:
        base.write_text("x,vx,m,rho,u\n" + "\n".join(f"{a},{b},{c},{d},{q}" for a, b, c, d, q in zip(x, u, m, rho, e)))
    raw = bytearray(base.read_bytes())
    for k, byte in enumerate(data[:64]):
        raw[(cut + 97 * k) % len(raw)] ^= byte
    for content in (bytes(raw[: max(cut % (len(raw) + 1), 0)]), bytes(raw), data):
        f = tmp_path / f"fuzz{suffix}"
        f.write_bytes(content)
        try:
            read_snapshot(f)
        except SnapshotError:
            pass


def test_real_swift_sodshock():
    snap = read_snapshot(SWIFT_FILE)
    assert snap.code == "SWIFT" and snap.n == 450 and snap.gamma == 5 / 3 and snap.periodic
    res = check_snapshot(snap, "sod")
    assert res.summary["region"] == [0.5, 1.5] and res.summary["x0"] == 1.0
    assert 1e-3 < res.summary["l1_rho"] < 2e-2  # a real code: small but not zero


def test_real_pysph_sodshock():
    snap = read_snapshot(PYSPH_FILE)
    assert snap.code == "PySPH" and snap.n == 720 and snap.time == pytest.approx(0.15)
    res = check_snapshot(snap, "sod", gamma=1.4)
    assert res.summary["region"] == [-0.4, 0.4] and res.summary["x0"] == 0.0
    assert 1e-3 < res.summary["l1_rho"] < 2e-2


def test_real_pysph_run_if_installed(tmp_path):
    pytest.importorskip("pysph")
    import subprocess, sys
    out = tmp_path / "pysph_out"
    subprocess.run([sys.executable, "-m", "pysph.examples.gas_dynamics.sod_shocktube", "--scheme", "adke",
                    "--tf", "0.15", "-d", str(out), "--disable-output"], check=False, timeout=600)
    files = sorted(out.glob("*.npz")) + sorted(out.glob("*.hdf5"))
    if not files:
        pytest.skip("the PySPH example wrote no output here")
    assert check_snapshot(read_snapshot(files[-1]), "sod", gamma=1.4).summary["l1_rho"] < 0.05


def test_swift_units_are_kept():
    snap = read_snapshot(SWIFT_FILE)
    assert snap.units["Unit length in cgs (U_L)"] == 1.0
    assert snap.units["to_cgs"]["Densities"] == 1.0


def test_phantom_dump_via_sarracen(tmp_path):
    sarracen = pytest.importorskip("sarracen")
    import pandas as pd
    rng = np.random.default_rng(0)
    N = 200
    paths = []
    for k, t in enumerate((0.1, 0.2)):
        df = pd.DataFrame({"x": rng.uniform(0, 1, N), "y": rng.uniform(0, 1, N), "z": rng.uniform(0, 1, N),
                           "h": np.full(N, 0.15), "vx": np.zeros(N), "vy": np.zeros(N), "vz": np.zeros(N),
                           "u": np.full(N, 1.5)})
        sdf = sarracen.SarracenDataFrame(df, params={"massoftype": 0.005, "hfact": 1.2, "time": t, "gamma": 5 / 3,
                                                     "udist": 1.0, "umass": 1.0, "utime": 1.0, "umagfd": 1.0})
        p = tmp_path / f"dump_{k:05d}"
        sarracen.write_phantom(str(p), sdf)
        paths.append(str(p))
    snap = read_snapshot(paths[0])
    assert snap.code == "Phantom" and snap.n == N and snap.dim == 3 and snap.time == pytest.approx(0.1)
    assert snap.gamma == pytest.approx(5 / 3)
    assert np.allclose(snap.h, 0.3)  # Phantom's h times 2 (M4 support)
    assert np.allclose(snap.rho, 0.005 * (1.2 / 0.15) ** 3)  # Phantom's rho = m (hfact / h)^3
    assert main(["conserve", *paths, "--json"]) == 0


def test_gadget_periodic_box_assumed_and_open_override(tmp_path, capsys):
    from reference import runner, scenes
    sc = scenes.get_scene("sod", n=100)
    runner.run_scene(sc, runner.make_config(sc), out_dir=tmp_path, snapshots=1)
    f = tmp_path / "snapshot_0001.hdf5"
    with h5py.File(f, "a") as h:  # strip what GADGET would not write
        for k in ("BoxLower", "Boundary", "Code", "Dimension"):
            del h["Header"].attrs[k]
        del h["Parameters"], h["HydroScheme"]
        h["Header"].attrs["BoxSize"] = 2.0
    snap = read_snapshot(f)
    assert snap.code == "GADGET" and snap.periodic and snap.dim == 1
    res = check_snapshot(snap, "sod", gamma=1.4)
    assert res.summary["x0"] == 1.0 and res.summary["region"] == [0.5, 1.5]
    assert main(["check", str(f), "--problem", "sod", "--gamma", "1.4", "--open", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["layout"].startswith("walls") and abs(d["x0"] - 1.0) < 1e-2


def test_a_real_phantom_dump_is_read_gas_only_between_its_walls():
    """Phantom 2026.0.1's shock tube (SETUP=shock, built here: nx = 16, gamma 1.4, t = 0.15): its
    boundary particles (itype 3) are the walls, not gas; the tube's ends come from them, so the
    interface is the tube's middle and the region its inner 80%, as for PySPH's walls."""
    pytest.importorskip("sarracen")
    from verification.studies.check import check_snapshot

    snap = read_snapshot(DATA / "phantom" / "shock_00001")
    assert snap.code == "Phantom" and snap.n == 6048 and np.all(np.isfinite(snap.m)) and snap.gamma == 1.4
    sm = check_snapshot(snap, "sod").summary
    assert sm["x0"] == 0.0 and sm["region"] == [-0.4, 0.4] and sm["time"] == pytest.approx(0.15)
    assert sm["l1_rho"] == pytest.approx(2.745e-2, rel=1e-3)  # measured: Phantom at nx = 16


# -- thermodynamic consistency judged by default where a code writes it to its precision --
def _swift_copy(tmp_path, scale=None, gamma_written=None):
    import shutil

    import h5py

    src = Path(__file__).resolve().parents[1] / "data" / "swift" / "sodshock_1d_450.hdf5"
    tmp_path.mkdir(parents=True, exist_ok=True)
    dst = tmp_path / src.name
    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        g = f["PartType0"]
        if gamma_written is not None:  # the pressure of another adiabatic index
            g["Pressures"][...] = ((gamma_written - 1.0) * g["Densities"][...] * g["InternalEnergies"][...]).astype(
                g["Pressures"].dtype)
        if scale is not None:
            g["Pressures"][...] = (g["Pressures"][...] * scale).astype(g["Pressures"].dtype)
    return dst


def test_swift_pressures_are_judged_by_default_and_a_wrong_eos_fails(tmp_path, capsys):
    from verification.checks.check import default_tolerances
    from verification.cli import main
    from verification.readers import read_snapshot

    good = _swift_copy(tmp_path)
    snap = read_snapshot(good)
    assert snap.scheme.startswith("SPHENIX") and "P=(gamma-1)rho u" in default_tolerances(snap)
    assert main(["check", str(good), "--problem", "sod_vs_swift", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    item = doc["consistency"]["P=(gamma-1)rho u"]
    assert item["passed"] is True and item["max_relative_deviation"] <= 2 * snap.precision
    assert doc["consistency"]["P=A rho^gamma"]["passed"] is None  # SWIFT's entropies: reported only
    for bad in (_swift_copy(tmp_path / "g", gamma_written=1.4), _swift_copy(tmp_path / "s", scale=1 + 1e-5)):
        assert main(["check", str(bad), "--problem", "sod_vs_swift", "--json"]) == 1
        assert json.loads(capsys.readouterr().out)["consistency"]["P=(gamma-1)rho u"]["passed"] is False


def test_pysph_pressures_are_reported_not_judged_by_default(capsys):
    from verification.cli import main

    path = Path(__file__).resolve().parents[1] / "data" / "pysph" / "sod_shocktube_adke_720.npz"
    assert main(["check", str(path), "--problem", "sod_vs_pysph", "--json"]) == 0
    item = json.loads(capsys.readouterr().out)["consistency"]["P=(gamma-1)rho u"]
    assert item["passed"] is None and item["max_relative_deviation"] > 1e-3  # p of the previous evaluation


@pytest.mark.parametrize("stored, expected", [(np.float64(1.4), 1.4), (np.float32(5 / 3), 5 / 3), (np.float64(2.0), 2.0)])
def test_gadget4_config_gamma_is_the_files_adiabatic_index(tmp_path, stored, expected):
    """GADGET-4 and AREPO write their compile-time options (GAMMA among them, when set) as
    attributes of a Config group; the index is read from there, not taken from the problem."""
    x, u, rho, p, e, m = exact_sod_particles()
    f = tmp_path / "gadget4.hdf5"
    write_gadget(f, x, u, m, rho, e, 0.01 * np.ones_like(x), 0.2, 1.0)
    with h5py.File(f, "a") as h:
        h.create_group("Config").attrs["GAMMA"] = stored
    assert read_snapshot(f).gamma == expected
    with h5py.File(f, "a") as h:
        h["Config"].attrs["GAMMA"] = 1.0
    with pytest.raises(SnapshotError, match="Config 'GAMMA'"):
        read_snapshot(f)
    with h5py.File(f, "a") as h:
        del h["Config"].attrs["GAMMA"]
    assert read_snapshot(f).gamma is None  # no GAMMA: the problem's default, said as such


def test_positions_outside_a_periodic_box_are_wrapped_into_it_with_a_note():
    """A code that writes positions unwrapped holds the same particles: SWIFT's real Sod
    tube with a seventh of its particles moved one box length up and a few one down is
    judged as the file itself (to round-off), with a note saying how many lay outside;
    the file as written gets no such note."""
    plain = check_snapshot(read_snapshot(SWIFT_FILE), "sod").summary
    assert not [n for n in plain["notes"] if "outside the periodic box" in n]
    snap = read_snapshot(SWIFT_FILE)
    snap.x = snap.x.copy()
    snap.x[::7, 0] += 2.0
    snap.x[3::11, 0] -= 2.0
    moved = int(np.count_nonzero((snap.x[:, 0] < 0) | (snap.x[:, 0] >= 2.0)))
    unwrapped = check_snapshot(snap, "sod").summary
    for key in ("l1_rho", "l1_u", "l1_p", "binned_l1_rho"):
        assert unwrapped[key] == pytest.approx(plain[key], rel=1e-12), key
    assert [n for n in unwrapped["notes"] if n.startswith(f"{moved} of the 450 particles lie outside")]
