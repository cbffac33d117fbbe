"""GADGET's binary snapshots (``SnapFormat`` 1 and 2, GADGET-2's default output), read
as the GADGET-2 user's guide (Springel 2005, section 6) lays them out.

The file is a run of Fortran-style records (each framed by its length in bytes, a
4-byte integer, before and after; either byte order). The first is the 256-byte header:
``npart[6]`` (int32, this file's particles per type; type 0 is the gas), ``mass[6]``
(float64: a type's particle mass, or 0 where its masses are in the ``MASS`` block),
``time``, ``redshift``, ``flag_sfr``, ``flag_feedback``, ``npartTotal[6]`` (uint32),
``flag_cooling``, ``num_files``, ``BoxSize``, ``Omega0``, ``OmegaLambda``, ``HubbleParam``,
``flag_stellarage``, ``flag_metals``, ``npartTotalHighWord[6]`` and
``flag_entropy_instead_u``. The blocks follow, every type's particles in type order:

    POS (3 N), VEL (3 N), ID (N), MASS (the types with mass[k] = 0), then for the gas
    U (internal energy per unit mass), RHO, HSML, and more that are not read here.

Format 2 puts an 8-byte record before each block: its four-letter name (``"POS "``)
and the next record's length; its blocks are found by name, and blocks other codes
add (GADGET-3's ``NE``, ``NH`` ...) are skipped. Format 1 has no names: its blocks are
taken in the order above, and ``HSML`` is not read where the header's ``flag_cooling``
is set (GADGET-3 writes electron and neutral fractions before it then).

Floats are 4 bytes, or 8 in a ``DOUBLEPRECISION`` build; IDs 4 or 8 (``LONGIDS``): both
are read off the block lengths. ``HSML`` is the kernel's support radius (GADGET-2's
``h``: ``W(r, h) = 0`` for ``r >= h``), ours. The adiabatic index is a compile-time
constant the file does not record (``--gamma``). ``U`` is the entropic function ``A``
instead of ``u`` where ``flag_entropy_instead_u`` is set (initial conditions). A
cosmological run (``redshift = 1/time - 1 > 0``) is refused, as in GADGET's HDF5 layout,
and a snapshot in ``num_files`` pieces (``NAME.0``, ``NAME.1`` ...) is read whole
from any of them. GADGET-4's own binary header (192 bytes, another layout)
is named and refused.
"""
from __future__ import annotations

import struct

import numpy as np

from verification.readers.base import (Format, Snapshot, box_size, coordinates, fail, filled_box_periodic, infer_dim,
                                       refuse_cosmological, register_format, sibling_pieces)

__all__ = ["read", "HEADER_FIELDS"]

# GADGET-2's io_header: (name, struct code, count), 196 bytes then padding to 256
HEADER_FIELDS = (("npart", "i", 6), ("mass", "d", 6), ("time", "d", 1), ("redshift", "d", 1),
                 ("flag_sfr", "i", 1), ("flag_feedback", "i", 1), ("npartTotal", "I", 6),
                 ("flag_cooling", "i", 1), ("num_files", "i", 1), ("BoxSize", "d", 1), ("Omega0", "d", 1),
                 ("OmegaLambda", "d", 1), ("HubbleParam", "d", 1), ("flag_stellarage", "i", 1),
                 ("flag_metals", "i", 1), ("npartTotalHighWord", "I", 6), ("flag_entropy_instead_u", "i", 1))
HEADER_BYTES = 256
GADGET4_HEADER_BYTES = 192


def _order(head: bytes) -> str | None:
    """The byte order ('<' or '>') of a GADGET binary file from its first 8 bytes: its
    first record's length is a 256-byte header (GADGET-2's), a 192-byte one (GADGET-4's) or
    8, the label record ``HEAD`` of format 2; None for any other file."""
    if len(head) < 8:
        return None
    for order in ("<", ">"):
        size = struct.unpack(order + "i", head[:4])[0]
        if size in (HEADER_BYTES, GADGET4_HEADER_BYTES) or (size == 8 and head[4:8] == b"HEAD"):
            return order
    return None


def _records(p, data: memoryview, order: str) -> list[memoryview]:
    """The file's Fortran records (views of ``data``), each checked against its closing length."""
    out, at, end = [], 0, len(data)
    while at < end:
        if at + 4 > end:
            fail(p, f"ends inside a record's length at byte {at} (truncated?)")
        size = struct.unpack_from(order + "i", data, at)[0]
        stop = at + 4 + size
        if size < 0 or stop + 4 > end:
            fail(p, f"has a record of {size} bytes at byte {at} running past the file's end (truncated?)")
        if struct.unpack_from(order + "i", data, stop)[0] != size:
            fail(p, f"the record at byte {at} does not end with its length {size}: not a GADGET binary file, "
                     "or a corrupt one")
        out.append(data[at + 4:stop])
        at = stop + 4
    return out


def _blocks(p, records: list[memoryview], order: str) -> tuple[memoryview, dict | list, bool]:
    """(header, blocks, labelled): format 2's blocks by their labels ({name: block}), or
    format 1's records after the header (a list: which are present follows from the header)."""
    labelled = len(records[0]) == 8 and records[0][:4] == b"HEAD"
    if not labelled:
        return records[0], records[1:], False
    if len(records) % 2:
        fail(p, "is a labelled GADGET binary file (SnapFormat 2) with a label and no block after it (truncated?)")
    blocks = {}
    for label, body in zip(records[0::2], records[1::2]):
        if len(label) != 8:
            fail(p, f"has a block label record of {len(label)} bytes, expected 8 (SnapFormat 2)")
        name = bytes(label[:4]).decode("ascii", "replace")
        if struct.unpack(order + "i", label[4:])[0] != len(body) + 8:
            fail(p, f"block {name.strip()!r}'s label gives a length that is not its record's")
        blocks[name] = body
    if "HEAD" not in blocks:
        fail(p, "has no HEAD block")
    return blocks.pop("HEAD"), blocks, True


def _header(p, raw: bytes, order: str) -> dict:
    if len(raw) == GADGET4_HEADER_BYTES:
        fail(p, "is a GADGET-4 binary snapshot (its 192-byte header), which is not read here: write HDF5 "
                "(SnapFormat 3), or convert the file (pynbody and yt read it)")
    if len(raw) != HEADER_BYTES:
        fail(p, f"has a header of {len(raw)} bytes, not GADGET-2's {HEADER_BYTES}")
    hd, at = {}, 0
    for name, code, count in HEADER_FIELDS:
        values = struct.unpack_from(f"{order}{count}{code}", raw, at)
        at += struct.calcsize(f"{order}{count}{code}")
        hd[name] = np.array(values) if count > 1 else values[0]
    if np.any(hd["npart"] < 0):
        fail(p, f"header npart is {hd['npart'].tolist()}: counts cannot be negative")
    if not np.all(np.isfinite(hd["mass"])) or np.any(hd["mass"] < 0):
        fail(p, f"header mass is {hd['mass'].tolist()}: each must be 0 (masses in the MASS block) or positive")
    return hd


def _value_bytes(p, blocks, name, count, width):
    """The size in bytes (4 or 8) of the values of block ``name``, ``count`` rows of ``width``
    each, read off its length (None where the file has no such block)."""
    if name not in blocks:
        return None
    body = blocks[name]
    if count == 0:
        fail(p, f"block {name.strip()} is present but the header counts no particles for it")
    item, rest = divmod(len(body), count * width)
    if rest or item not in (4, 8):
        fail(p, f"block {name.strip()} has {len(body)} bytes, not {count} x {width} values of 4 or 8 bytes "
                "(the header's counts and the blocks disagree)")
    return item


def _piece(p):
    """One file: (header, gas fields, precision)."""
    data = memoryview(p.read_bytes())  # the records are views of it, not copies
    order = _order(bytes(data[:8]))
    if order is None:
        fail(p, "is not a GADGET binary file (its first record is neither a 256-byte header nor a label)")
    header, blocks, labelled = _blocks(p, _records(p, data, order), order)
    hd = _header(p, header, order)
    npart, massarr = hd["npart"], hd["mass"]
    N, gas = int(npart.sum()), int(npart[0])
    if gas == 0:
        return hd, None, None
    variable = (npart > 0) & (massarr == 0)  # the types whose masses the MASS block holds
    if not labelled:  # format 1: the blocks GADGET-2 writes, in its order
        names = ["POS ", "VEL ", "ID  "] + (["MASS"] if variable.any() else []) + ["U   ", "RHO ", "HSML"]
        if hd["flag_cooling"]:  # GADGET-3 puts NE, NH before HSML then
            names.remove("HSML")
        blocks = dict(zip(names, blocks))
    fields, precision = {}, None
    for name in ("POS ", "VEL "):
        item = _value_bytes(p, blocks, name, N, 3)
        if item is None:
            fail(p, f"has no {name.strip()} block")
        a = np.frombuffer(blocks[name], f"{order}f{item}").reshape(N, 3)[:gas]
        fields[name] = coordinates(p, name.strip(), a.astype(float), gas if name == "VEL " else None)
        precision = float(np.finfo(f"f{item}").eps)
    item = _value_bytes(p, blocks, "ID  ", N, 1)
    if item is not None:
        fields["ID  "] = np.frombuffer(blocks["ID  "], f"{order}u{item}")[:gas].astype(np.int64)
    if variable[0]:
        item = _value_bytes(p, blocks, "MASS", int(npart[variable].sum()), 1)
        if item is None:
            fail(p, "header mass[0] is 0 but the file has no MASS block")
        fields["MASS"] = np.frombuffer(blocks["MASS"], f"{order}f{item}")[:gas].astype(float)
    else:
        fields["MASS"] = np.full(gas, float(massarr[0]))
    for name in ("U   ", "RHO ", "HSML"):
        item = _value_bytes(p, blocks, name, gas, 1)
        if item is not None:
            fields[name] = np.frombuffer(blocks[name], f"{order}f{item}").astype(float)
    return hd, fields, precision


def _pieces(p, hd):
    """The files of a snapshot in ``num_files`` pieces (``NAME.K``, K = 0 .. n-1, side by side)."""
    n = int(hd["num_files"])
    if n <= 1:
        return [p]
    return sibling_pieces(p, n, "header num_files")


def read(p, mass=None, h_factor=None) -> Snapshot:
    hd, fields, precision = _piece(p)
    pieces = _pieces(p, hd)
    if len(pieces) > 1:
        parts = [(hd, fields, precision) if q.name == p.name else _piece(q) for q in pieces]
        times = {float(h["time"]) for h, _, _ in parts}
        if len(times) > 1:
            fail(p, f"the {len(parts)} files of this snapshot hold different times {sorted(times)}")
        held = [f for _, f, _ in parts if f is not None]
        if held:
            keys = set(held[0])
            if any(set(f) != keys for f in held):
                fail(p, "the snapshot's files do not all hold the same blocks")
            fields = {k: np.concatenate([f[k] for f in held]) for k in keys}
            precision = max(pr for _, f, pr in parts if f is not None)
        else:
            fields = None
        n = 0 if fields is None else fields["POS "].shape[0]
        for h, q in zip((h for h, _, _ in parts), pieces):
            total = int(h["npartTotal"][0]) + (int(h["npartTotalHighWord"][0]) << 32)
            if total != n:
                fail(p, f"{q.name}'s header npartTotal[0] = {total} but the {len(pieces)} files hold {n} gas particles")
    if fields is None:
        fail(p, "holds zero gas particles (header npart[0] = 0)")
    time, z = float(hd["time"]), float(hd["redshift"])
    if z > 0 and time > 0 and abs(1.0 / time - 1.0 - z) <= 1e-6 * (1.0 + z):
        refuse_cosmological(p, f"redshift {z:g} = 1/Time - 1")
    if "RHO " not in fields:
        fail(p, "holds no densities (no RHO block: GADGET's initial conditions carry none; give a snapshot "
                "the code wrote)")
    x = fields["POS "]
    dim = infer_dim(x)
    box = float(hd["BoxSize"])
    if not (np.isfinite(box) and box >= 0):
        fail(p, f"header BoxSize is {box}: it must be 0 (no box) or a positive length")
    box = box_size(p, box, dim) if box > 0 else None
    U = fields.get("U   ")
    entropy = bool(hd["flag_entropy_instead_u"])
    extra = {"A": U} if entropy and U is not None else {}
    h = fields.get("HSML")
    return Snapshot(path=str(p), code="GADGET-2", x=x[:, :dim], v=fields["VEL "][:, :dim], m=fields["MASS"],
                    rho=fields["RHO "], u=None if entropy else U,
                    h=None if h is None else h * (1.0 if h_factor is None else float(h_factor)),
                    ids=fields.get("ID  "), time=time, gamma=None, dim=dim, box=box,
                    box_lower=None if box is None else np.zeros(dim), periodic=filled_box_periodic(box, x, dim),
                    extra=extra,
                    precision=precision)


def _claims(p, head) -> bool:
    return _order(head) is not None


# before Phantom's dumps (order 100), which would claim any binary file
FORMAT = register_format(Format("GADGET-2 binary (SnapFormat 1, 2)", _claims, read, order=95))
