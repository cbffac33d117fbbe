"""Snapshot contents that are bad input: each is refused with one line naming the file
(exit 2), never read as a result and never a traceback (issue 12)."""
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

# the snapshot writers live with the snapshot tests; their folder is on the path only when
# pytest has collected it first, so this file alone (pytest tests/cli) could not import them
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "checks"))
from test_snapshots import exact_sod_particles, write_gadget, write_pysph_npz  # noqa: E402
from verification.cli import main
from verification.readers import pysph as pysph_reader

SOD_450 = Path(__file__).resolve().parents[1] / "data" / "swift" / "sodshock_1d_450.hdf5"


def _swift(tmp_path, name):
    x, u, rho, p, e, m = exact_sod_particles()
    f = tmp_path / f"{name}.hdf5"
    write_gadget(f, x, u, m, rho, e, 0.01 * np.ones_like(x), 0.2, 1.0, swift=True, gamma=1.4, singular=False)
    return f


def _edit(f, fn):
    with h5py.File(f, "a") as h:
        fn(h)
    return f


def _replace(h, name, value):
    del h[name]
    h[name] = value


HDF5_CASES = {
    "dimension_0": (lambda h: h["Header"].attrs.__setitem__("Dimension", np.array([0])), "Dimension"),
    "dimension_4": (lambda h: h["Header"].attrs.__setitem__("Dimension", np.array([4])), "Dimension"),
    "box_zero": (lambda h: h["Header"].attrs.__setitem__("BoxSize", np.zeros(3)), "BoxSize"),
    "box_negative": (lambda h: h["Header"].attrs.__setitem__("BoxSize", np.array([-1.0, 1, 1])), "BoxSize"),
    "box_nan": (lambda h: h["Header"].attrs.__setitem__("BoxSize", np.array([np.nan, 1, 1])), "BoxSize"),
    "gamma_below_1": (lambda h: h["HydroScheme"].attrs.__setitem__("Adiabatic index", np.array([0.5])), "Adiabatic"),
    "kernel_gamma_negative": (lambda h: h["HydroScheme"].attrs.__setitem__("Kernel gamma", np.array([-1.0])), "Kernel gamma"),
    "numpart_mismatch": (lambda h: h["Header"].attrs.__setitem__("NumPart_ThisFile", np.array([5, 0, 0, 0, 0, 0])), "NumPart"),
    "scalar_density": (lambda h: _replace(h, "PartType0/Densities", 1.0), "densities"),
    "scalar_coordinates": (lambda h: _replace(h, "PartType0/Coordinates", 1.0), "Coordinates"),
    "empty_velocities": (lambda h: _replace(h, "PartType0/Velocities", np.zeros((0, 3))), "Velocities"),
    "string_densities": (lambda h: _replace(h, "PartType0/Densities", np.array([b"a"] * 225)), "densities"),
    # read as their first value, as zeros or cast to float before (each a result, exit 0)
    "time_of_two_values": (lambda h: h["Header"].attrs.__setitem__("Time", np.array([0.1, 0.2])), "Time holds 2"),
    "gamma_of_two_values": (lambda h: h["HydroScheme"].attrs.__setitem__("Adiabatic index", np.array([1.4, 5 / 3])),
                            "Adiabatic index' holds 2"),
    "no_velocities": (lambda h: h.__delitem__("PartType0/Velocities"), "Velocities"),
    "complex_coordinates": (lambda h: _replace(h, "PartType0/Coordinates", h["PartType0/Coordinates"][...] + 0j),
                            "complex"),
    "boolean_densities": (lambda h: _replace(h, "PartType0/Densities", np.ones(225, bool)), "bool"),
    # a NaN in a dimension the file does not use (y of a 1-D SWIFT file) was dropped unseen
    "nan_in_an_unused_dimension": (lambda h: h["PartType0/Coordinates"].__setitem__((3, 1), np.nan),
                                   "Coordinates contain NaN"),
    "group_for_densities": (lambda h: (h.__delitem__("PartType0/Densities"), h.create_group("PartType0/Densities")),
                            "not a dataset"),
}


def _refused(capsys, f, *extra, needle=None):
    code = main(["check", str(f), "--problem", "sod", "--gamma", "1.4", *extra])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert "Traceback" not in err and len(lines) == 1 and f.name in err, err
    if needle:
        assert needle in err, err
    return err


@pytest.mark.parametrize("case", sorted(HDF5_CASES))
def test_absurd_or_malformed_hdf5_is_refused(tmp_path, capsys, case):
    edit, needle = HDF5_CASES[case]
    f = _edit(_swift(tmp_path, case), edit)
    _refused(capsys, f, needle=needle)


def test_the_unedited_file_is_accepted(tmp_path, capsys):
    assert main(["check", str(_swift(tmp_path, "good")), "--problem", "sod", "--gamma", "1.4"]) == 0


@pytest.mark.parametrize("short", ["rho", "m", "p", "y"])
def test_pysph_arrays_of_mismatched_lengths(tmp_path, capsys, short):
    x, u, rho, p, e, m = exact_sod_particles()
    arrays = {"x": x, "rho": rho, "m": m, "e": e, "p": p, "u": u, "y": np.zeros_like(x)}
    arrays[short] = arrays[short][:-3]
    f = tmp_path / f"short_{short}.npz"
    write_pysph_npz(f, arrays, 0.2)
    _refused(capsys, f, needle=repr(short))


def test_csv_with_a_byte_order_mark_is_read(tmp_path, capsys):
    x, u, rho, p, e, m = exact_sod_particles()
    f = tmp_path / "bom.csv"
    body = "x,vx,m,rho,u\n" + "\n".join(f"{a},{b},{c},{d},{q}" for a, b, c, d, q in zip(x, u, m, rho, e))
    f.write_text(body, encoding="utf-8-sig")
    assert main(["check", str(f), "--problem", "sod", "--gamma", "1.4", "--time", "0.2"]) == 0, capsys.readouterr().err


def test_plain_npz_with_scalar_or_mismatched_columns(tmp_path, capsys):
    x, u, rho, p, e, m = exact_sod_particles()
    f = tmp_path / "scalar.npz"
    np.savez(f, x=np.float64(0.5), rho=rho, m=m, u=e, time=0.2)
    _refused(capsys, f, needle="single number")
    f = tmp_path / "short.npz"
    np.savez(f, x=x, vx=u, rho=rho[:-1], m=m, u=e, time=0.2)
    _refused(capsys, f, needle="'rho'")
    f = tmp_path / "dim.npz"
    np.savez(f, x=x, vx=u, rho=rho, m=m, u=e, time=0.2, dim=7)
    _refused(capsys, f, needle="Dimension")


def _pysph_with(tmp_path, name, x_value, savez=np.savez):
    p = np.empty((), dtype=object)
    p[()] = {"fluid": {"arrays": {"x": x_value, "rho": x_value}}}
    f = tmp_path / f"{name}.npz"
    savez(f, version=2, particles=p)
    return f


def test_pickle_bombs_of_allowed_containers_are_refused_quickly(tmp_path, capsys):
    """Shared references that expand to 10^12 entries, a compressed flood of opcodes, and
    deep nesting: all refused within the bounds, none allowed to grow."""
    wide = [0.5] * 100
    for _ in range(5):
        wide = [wide] * 100
    deep = [1.0]
    for _ in range(50):
        deep = [deep]
    _refused(capsys, _pysph_with(tmp_path, "wide", wide), "--time", "0.2", needle="entries")
    _refused(capsys, _pysph_with(tmp_path, "deep", deep), "--time", "0.2", needle="deeper")
    flood = list(range(2 * pysph_reader.MAX_PICKLE_OPCODES))
    _refused(capsys, _pysph_with(tmp_path, "flood", flood, np.savez_compressed), "--time", "0.2", needle="operations")


def test_files_without_velocities_are_refused_not_read_as_gas_at_rest(tmp_path, capsys):
    x, u, rho, p, e, m = exact_sod_particles()
    f = tmp_path / "novx.csv"
    f.write_text("x,m,rho,u\n" + "\n".join(f"{a},{c},{d},{q}" for a, c, d, q in zip(x, m, rho, e)))
    _refused(capsys, f, "--time", "0.2", needle="no velocities")
    f = tmp_path / "nou.npz"
    write_pysph_npz(f, {"x": x, "rho": rho, "m": m, "e": e, "p": p}, 0.2)
    _refused(capsys, f, needle="'u'")


def test_a_series_with_and_without_times_is_refused(tmp_path, capsys):
    """Times and positions in the list used to be sorted together (an untimed file's
    index 1 against a time of 0.2)."""
    timed = _swift(tmp_path, "timed")
    untimed = _edit(_swift(tmp_path, "untimed"), lambda h: h["Header"].attrs.__delitem__("Time"))
    assert main(["conserve", str(timed), str(untimed)]) == 2
    err = capsys.readouterr().err
    assert "untimed.hdf5 holds no time" in err and len(err.strip().splitlines()) == 1, err
    again = _edit(_swift(tmp_path, "untimed2"), lambda h: h["Header"].attrs.__delitem__("Time"))
    assert main(["conserve", str(untimed), str(again)]) == 0  # none timed: the order given


def test_a_series_of_two_runs_or_one_file_twice_is_refused(tmp_path, capsys):
    """Two outputs of one time with other particle counts come from two runs (SWIFT's Sod
    tube at 450 and 900 particles, both at t = 0.2), and a file given twice (by another
    path) is one output: a drift over either means nothing."""
    import shutil

    data = Path(__file__).parents[1] / "data" / "swift"
    a, b = data / "sodshock_1d_450.hdf5", data / "sodshock_1d_900.hdf5"
    assert main(["conserve", str(a), str(b)]) == 2
    err = capsys.readouterr().err
    assert "two runs" in err and "Traceback" not in err, err
    assert main(["conserve", str(a), str(data / ".." / "swift" / a.name)]) == 2
    assert "given twice" in capsys.readouterr().err
    copy = tmp_path / a.name
    shutil.copy(a, copy)  # the same output at another path: one time, one particle count, allowed
    assert main(["conserve", str(a), str(copy)]) == 0
    capsys.readouterr()
    # one output alone: every drift is zero, a pass that could not have failed
    assert main(["conserve", str(a)]) == 2
    err = capsys.readouterr().err
    assert "one snapshot holds no drift" in err and len(err.strip().splitlines()) == 1, err


def _split(src, folder, name, parts, virtual=False):
    """``src`` written as ``len(parts)`` files NAME.K.hdf5 (GADGET's and SWIFT's pieces),
    piece K holding the gas rows ``parts[K]``; the paths."""
    paths = []
    with h5py.File(src, "r") as s:
        n = s["PartType0/Coordinates"].shape[0]
        for k, rows in enumerate(parts):
            q = folder / f"{name}.{k}.hdf5"
            with h5py.File(q, "w") as d:
                for grp in s:
                    if grp not in ("PartType0", "GasParticles"):
                        s.copy(grp, d)
                if len(rows):
                    g = d.create_group("PartType0")
                    for key, ds in s["PartType0"].items():
                        g.create_dataset(key, data=ds[...][rows])
                        for a, v in ds.attrs.items():
                            g[key].attrs[a] = v
                hd = d["Header"].attrs
                hd["NumFilesPerSnapshot"] = np.array([len(parts)], np.int32)
                hd["ThisFile"] = np.array([k], np.int32)
                hd["Virtual"] = np.array([int(virtual)], np.int32)
                this = np.array(hd["NumPart_ThisFile"])
                this[0] = len(rows)
                hd["NumPart_ThisFile"] = this
                assert int(np.ravel(hd["NumPart_Total"])[0]) == n
            paths.append(q)
    return paths


def test_a_snapshot_in_pieces_is_read_whole(tmp_path, capsys):
    """GADGET-4 and SWIFT (distributed output) write one snapshot as NAME.0.hdf5 ...
    NAME.K.hdf5; each was read alone, as part of the gas (here the first piece found no
    particle in Sod's comparison region, the last judged 300 of 450 particles, and a
    series of pieces would drift in mass). Any piece now reads the whole; a piece alone is
    refused."""
    from verification.readers import read_snapshot

    whole = read_snapshot(SOD_450)
    pieces = _split(SOD_450, tmp_path, "snap_0002", [np.arange(0, 150), np.arange(150, 150), np.arange(150, 450)])
    for q in pieces:
        s = read_snapshot(q)
        assert s.n == whole.n and np.array_equal(s.x, whole.x) and np.array_equal(s.rho, whole.rho)
        assert np.array_equal(s.h, whole.h) and s.time == whole.time
    assert main(["check", str(pieces[0]), "--problem", "sod"]) == 0
    assert "l1_rho = 6.1192e-03" in capsys.readouterr().out
    pieces[2].unlink()
    _refused(capsys, pieces[0], needle="snap_0002.2.hdf5 is not beside it")
    lone = tmp_path / "lone.hdf5"
    lone.write_bytes(pieces[0].read_bytes())
    _refused(capsys, lone, needle="not named NAME.K.hdf5")


def test_pieces_that_disagree_are_refused(tmp_path, capsys):
    pieces = _split(SOD_450, tmp_path, "a", [np.arange(0, 200), np.arange(200, 450)])
    _edit(pieces[1], lambda h: h["Header"].attrs.__setitem__("Time", np.array([0.3])))
    _refused(capsys, pieces[0], needle="different times")
    pieces = _split(SOD_450, tmp_path, "b", [np.arange(0, 200), np.arange(200, 440)])
    _refused(capsys, pieces[0], needle="NumPart_Total[0] = 450")
    pieces = _split(SOD_450, tmp_path, "c", [np.arange(0, 200), np.arange(200, 450)], virtual=True)
    assert read_snapshot_n(pieces[0]) == 200  # a SWIFT virtual file's datasets are whole already


def read_snapshot_n(path):
    from verification.readers import read_snapshot

    return read_snapshot(path).n


@pytest.mark.parametrize("group, key", [("Cosmology", "Cosmological run"), ("Parameters", "ComovingIntegrationOn"),
                                        ("Config", "ComovingIntegrationOn")])
def test_a_cosmological_run_is_refused_not_judged_at_its_scale_factor(tmp_path, capsys, group, key):
    """Time is the scale factor there, and positions are comoving: an exact solution at
    t = Time was compared with them."""
    def flag(value):
        def edit(h):
            grp = h[group] if group in h else h.create_group(group)
            grp.attrs[key] = np.array([value], np.int32)
        return edit

    f = _edit(_swift(tmp_path, f"cosmo_{group}"), flag(1))
    _refused(capsys, f, needle="cosmological run")
    assert main(["conserve", str(f)]) == 2
    assert "cosmological run" in capsys.readouterr().err
    off = _edit(_swift(tmp_path, f"flat_{group}"), flag(0))
    assert main(["check", str(off), "--problem", "sod", "--gamma", "1.4"]) == 0, capsys.readouterr().err


def test_a_nan_in_an_unused_pysph_coordinate_is_refused(tmp_path, capsys):
    x, u, rho, p, e, m = exact_sod_particles()
    f = tmp_path / "ynan.npz"
    write_pysph_npz(f, {"x": x, "y": np.full_like(x, np.nan), "u": u, "rho": rho, "p": p, "e": e, "m": m}, 0.2)
    _refused(capsys, f, needle="positions contain NaN")


@pytest.mark.parametrize("layout", ["gadget2-le", "gadget2-be", "gadget4-le", "format2"])
def test_a_gadget_binary_snapshot_is_named_not_misread(tmp_path, capsys, layout):
    """A GADGET binary file (SnapFormat 1 and 2) used to be taken for a Phantom dump, whose
    reader failed with "Is this a Phantom data file?". GADGET-2's are read now
    (tests/checks/test_gadget_binary.py): this one, a header and positions only, is refused
    as GADGET's for its missing block; GADGET-4's own header is named and refused. A Phantom
    dump is still read."""
    import struct

    order = ">" if layout.endswith("-be") else "<"
    size = 192 if layout.startswith("gadget4") else 256
    header = struct.pack(order + "6i6dd", 10, 0, 0, 0, 0, 0, *([0.1] + [0.0] * 5), 0.2).ljust(size, b"\0")
    blocks = [header, struct.pack(order + "30f", *([0.5] * 30))]
    f = tmp_path / "snapshot_000"
    with open(f, "wb") as fh:
        if layout == "format2":
            fh.write(struct.pack("<i4si", 8, b"HEAD", size + 8) + struct.pack("<i", 8))
        for k, b in enumerate(blocks):
            if layout == "format2" and k:
                fh.write(struct.pack("<i4si", 8, b"POS ", len(b) + 8) + struct.pack("<i", 8))
            fh.write(struct.pack(order + "i", len(b)) + b + struct.pack(order + "i", len(b)))
    assert main(["check", str(f), "--problem", "sod"]) == 2
    err = capsys.readouterr().err
    want = "GADGET-4 binary snapshot" if layout.startswith("gadget4") else "has no VEL block"
    assert want in err and "Phantom" not in err and len(err.strip().splitlines()) == 1, err
    assert main(["check", str(Path(__file__).parents[1] / "data" / "phantom" / "shock_00001"), "--problem", "sod"]) == 0