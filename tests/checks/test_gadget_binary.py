"""GADGET-2's binary snapshots (SnapFormat 1 and 2): the real SWIFT Sod output of
tests/data, written in each of the layouts the GADGET-2 user's guide allows, reads back
as the same gas and is judged alike; every way the file can be cut or contradict itself
is refused with one line (exit 2)."""
import json
import struct
from pathlib import Path

import numpy as np
import pytest

from verification.cli import main
from verification.readers import read_snapshot

SOD_450 = Path(__file__).resolve().parents[1] / "data" / "swift" / "sodshock_1d_450.hdf5"


def write_gadget2(path, x, v, m, u, rho, h, ids, time, box, *, order="<", fmt=1, double=False, long_ids=False,
                  mass_table=False, entropy=False, others=0, redshift=0.0, num_files=1, total=None, cooling=0,
                  blocks=("U   ", "RHO ", "HSML")):
    """A GADGET-2 snapshot of the gas ``x`` .. ``ids`` (3 columns each vector), written
    from the layout of the user's guide (Springel 2005, section 6.4), independently of
    the reader: ``fmt`` 1 or 2 (labelled blocks), byte ``order``, 4- or 8-byte floats
    and IDs, the gas mass in the header's table or the MASS block, ``others`` particles
    of type 1 (mass 7) after the gas (their masses in the table with the gas's, or after
    the gas's in the MASS block), GADGET-3's NE/NH blocks before HSML with ``cooling``, and
    only the gas ``blocks`` given (initial conditions stop after U)."""
    n = x.shape[0]
    npart = [n, others, 0, 0, 0, 0]
    mass = [float(m[0]) if mass_table else 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    if mass_table and others:
        mass[1] = 7.0  # else type 1's masses follow the gas's in the MASS block
    tot = [n if total is None else total, others, 0, 0, 0, 0]
    header = struct.pack(order + "6i6d2d2i6I2i4d2i6Ii", *npart, *mass, time, redshift, 0, 0, *tot, cooling, num_files,
                         box, 0.3, 0.7, 0.7, 0, 0, 0, 0, 0, 0, 0, 0, int(entropy))
    assert len(header) == 196
    f = order + ("f8" if double else "f4")
    pos = np.concatenate([x, np.full((others, 3), 0.5 * box)])
    vel = np.concatenate([v, np.zeros((others, 3))])
    pid = np.concatenate([ids, 10**6 + np.arange(others)])
    out = [("HEAD", header.ljust(256, b"\0")), ("POS ", pos.astype(f).tobytes()), ("VEL ", vel.astype(f).tobytes()),
           ("ID  ", pid.astype(order + ("u8" if long_ids else "u4")).tobytes())]
    if not mass_table:
        out.append(("MASS", np.concatenate([m, np.full(others, 7.0)]).astype(f).tobytes()))
    gas = {"U   ": u, "RHO ": rho, "HSML": h}
    for name in blocks:
        if name == "HSML" and cooling:
            out += [("NE  ", np.ones(n).astype(f).tobytes()), ("NH  ", np.zeros(n).astype(f).tobytes())]
        out.append((name, np.asarray(gas[name]).astype(f).tobytes()))
    with open(path, "wb") as fh:
        for name, body in out:
            if fmt == 2:
                fh.write(struct.pack(order + "i4sii", 8, name.encode(), len(body) + 8, 8))
            fh.write(struct.pack(order + "i", len(body)) + body + struct.pack(order + "i", len(body)))
    return path


def _gas(snap):
    x = np.zeros((snap.n, 3))
    x[:, :snap.dim] = snap.x
    v = np.zeros((snap.n, 3))
    v[:, :snap.dim] = snap.v
    return x, v


def _from_sod(path, **kw):
    s = read_snapshot(SOD_450)
    x, v = _gas(s)
    return write_gadget2(path, x, v, s.m, s.u, s.rho, s.h, s.ids, s.time, float(s.box[0]), **kw), s


LAYOUTS = {
    "format1": {}, "big_endian": dict(order=">"), "format2": dict(fmt=2), "format2_big": dict(fmt=2, order=">"),
    "double_long_ids": dict(double=True, long_ids=True), "mass_table": dict(mass_table=True),
    "dark_matter_after": dict(others=7), "dark_matter_in_the_table": dict(others=7, mass_table=True),
    "cooling_format1": dict(cooling=1), "cooling_format2": dict(cooling=1, fmt=2),
}


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_each_layout_reads_back_the_gas_it_was_written_from(tmp_path, layout):
    f, s = _from_sod(tmp_path / "snapshot_000", **LAYOUTS[layout])
    g = read_snapshot(f)
    rtol = 0 if LAYOUTS[layout].get("double") else 2 * np.finfo(np.float32).eps
    assert g.code == "GADGET-2" and g.n == s.n and g.dim == s.dim == 1 and g.time == s.time
    assert g.box.tolist() == s.box.tolist() and g.periodic is True and g.gamma is None
    np.testing.assert_allclose(g.x, s.x, rtol=rtol)
    np.testing.assert_allclose(g.v, s.v, rtol=rtol, atol=rtol * np.abs(s.v).max())
    for a, b in ((g.m, s.m), (g.rho, s.rho), (g.u, s.u)):
        np.testing.assert_allclose(a, b, rtol=rtol)
    assert np.array_equal(g.ids, s.ids)
    assert g.precision == (np.finfo(float).eps if LAYOUTS[layout].get("double") else np.finfo(np.float32).eps)
    if layout == "cooling_format1":  # HSML's place is unknown behind GADGET-3's NE and NH blocks: not read
        assert g.h is None
    else:
        np.testing.assert_allclose(g.h, s.h, rtol=rtol)


def test_a_binary_copy_is_judged_as_the_hdf5_original(tmp_path, capsys):
    """``check`` of the GADGET-2 copy gives the HDF5 file's errors (the copy is float32 as
    the original; the file records no gamma, given here as SWIFT's)."""
    f, _ = _from_sod(tmp_path / "snapshot_000", fmt=2)
    results = []
    for path in (SOD_450, f):
        assert main(["check", str(path), "--problem", "sod", "--gamma", "5/3", "--json"]) == 0
        results.append(json.loads(capsys.readouterr().out))
    for key in ("l1_rho", "l1_u", "l1_p", "binned_l1_rho", "n"):
        assert results[1][key] == pytest.approx(results[0][key], rel=1e-5), key


def test_pieces_are_read_whole_and_a_missing_or_miscounted_piece_is_refused(tmp_path, capsys):
    s = read_snapshot(SOD_450)
    x, v = _gas(s)
    half = s.n // 2
    for k, part in enumerate((slice(0, half), slice(half, None))):
        write_gadget2(tmp_path / f"snap_005.{k}", x[part], v[part], s.m[part], s.u[part], s.rho[part], s.h[part],
                      s.ids[part], s.time, float(s.box[0]), num_files=2, total=s.n)
    g = read_snapshot(tmp_path / "snap_005.1")
    assert g.n == s.n and np.array_equal(g.ids, s.ids)
    np.testing.assert_allclose(g.rho, s.rho, rtol=1e-7)
    write_gadget2(tmp_path / "snap_006.0", x[:half], v[:half], s.m[:half], s.u[:half], s.rho[:half], s.h[:half],
                  s.ids[:half], s.time, float(s.box[0]), num_files=2, total=s.n)
    assert main(["check", str(tmp_path / "snap_006.0"), "--problem", "sod", "--gamma", "5/3"]) == 2
    assert "snap_006.1 is not beside it" in capsys.readouterr().err
    write_gadget2(tmp_path / "snap_006.1", x[half:], v[half:], s.m[half:], s.u[half:], s.rho[half:], s.h[half:],
                  s.ids[half:], s.time, float(s.box[0]), num_files=2, total=s.n + 3)
    assert main(["check", str(tmp_path / "snap_006.0"), "--problem", "sod", "--gamma", "5/3"]) == 2
    assert f"npartTotal[0] = {s.n + 3}" in capsys.readouterr().err


def test_initial_conditions_with_entropy_give_A_and_no_densities_are_refused(tmp_path, capsys):
    s = read_snapshot(SOD_450)
    x, v = _gas(s)
    A = s.P / s.rho ** (5 / 3)
    f = write_gadget2(tmp_path / "entropy", x, v, s.m, A, s.rho, s.h, s.ids, s.time, float(s.box[0]), entropy=True)
    g = read_snapshot(f)
    assert g.u is None
    np.testing.assert_allclose(g.extra["A"], A, rtol=1e-7)
    ic = write_gadget2(tmp_path / "ics", x, v, s.m, s.u, s.rho, s.h, s.ids, 0.0, float(s.box[0]), blocks=("U   ",))
    assert main(["check", str(ic), "--problem", "sod", "--gamma", "5/3"]) == 2
    assert "no RHO block" in capsys.readouterr().err


def _cut(f, n):
    data = f.read_bytes()
    f.write_bytes(data[:-n])
    return f


BOX_AT = 4 + 4 * 6 + 8 * 6 + 8 + 8 + 4 * 2 + 4 * 6 + 4 * 2  # the header's BoxSize, after the record's length
BAD = {  # a case: (how the file is written or spoilt, what the one line says)
    "truncated": (lambda p: _cut(_from_sod(p)[0], 10), "truncated"),
    "truncated_marker": (lambda p: _cut(_from_sod(p)[0], 2), "truncated"),
    "cosmological": (lambda p: _from_sod(p, redshift=1 / 0.2 - 1)[0], "cosmological run"),
    "counts_disagree": (lambda p: _spoil(_from_sod(p)[0], 4, struct.pack("<i", 455)), "disagree"),
    "label_lies": (lambda p: _spoil(_from_sod(p, fmt=2)[0], 4 + 4, struct.pack("<i", 12)), "label"),
    "closing_length": (lambda p: _spoil(_from_sod(p)[0], 4 + 256, struct.pack("<i", 255)), "does not end with"),
    "negative_count": (lambda p: _spoil(_from_sod(p)[0], 4, struct.pack("<i", -1)), "negative"),
    "negative_mass": (lambda p: _spoil(_from_sod(p, mass_table=True)[0], 4 + 24, struct.pack("<d", -1.0)), "mass"),
    "gadget4_header": (lambda p: _gadget4(p), "GADGET-4 binary snapshot"),
    "box_nan": (lambda p: _spoil(_from_sod(p)[0], BOX_AT, struct.pack("<d", float("nan"))), "BoxSize"),
    "box_negative": (lambda p: _spoil(_from_sod(p)[0], BOX_AT, struct.pack("<d", -2.0)), "BoxSize"),
}


def _spoil(f, at, raw):
    data = bytearray(f.read_bytes())
    data[at:at + len(raw)] = raw
    f.write_bytes(bytes(data))
    return f


def _gadget4(p):
    header = struct.pack("<6q6q6d", 10, 0, 0, 0, 0, 0, 10, 0, 0, 0, 0, 0, 0.1, 0, 0, 0, 0, 0).ljust(192, b"\0")
    with open(p, "wb") as fh:
        for body in (header, np.zeros(30, "<f4").tobytes()):
            fh.write(struct.pack("<i", len(body)) + body + struct.pack("<i", len(body)))
    return p


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_cut_or_contradictory_binary_is_refused_in_one_line(tmp_path, capsys, case):
    make, needle = BAD[case]
    f = make(tmp_path / "snapshot_000")
    code = main(["check", str(f), "--problem", "sod", "--gamma", "5/3"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1 and f.name in err, err
    assert "Phantom" not in err, err  # named as GADGET's, never passed on to the Phantom reader
    if needle:
        assert needle in err, err


def test_the_dark_matter_after_the_gas_is_not_read_as_gas(tmp_path):
    """Type 1's particles follow the gas in POS, VEL and ID; only the gas is the snapshot."""
    f, s = _from_sod(tmp_path / "snapshot_000", others=7)
    g = read_snapshot(f)
    assert g.n == s.n and g.ids.max() < 10**6
