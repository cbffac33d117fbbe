"""Plain tables: ``.npz`` (read with ``allow_pickle=False``) or ``.csv`` with columns
``x[, y, z], vx[, vy, vz], m, rho, u or p[, h]`` and optional scalars ``time``,
``gamma``, ``dim`` (npz keys); lines starting with ``#`` are comments. A column missing
is never read as zeros: a file of gas at rest says so.
"""
from __future__ import annotations

import numpy as np

from verification.readers.base import Format, Snapshot, coordinates, dimension, fail, real, register_format, scalar

__all__ = ["read_npz", "read_csv"]


def read_npz(p, mass=None, h_factor=None) -> Snapshot:
    with np.load(p, allow_pickle=False) as d:
        data = {k: d[k] for k in d.files}
    return _plain(p, data, mass, "npz")


def read_csv(p, mass=None, h_factor=None) -> Snapshot:
    text = p.read_text(encoding="utf-8-sig")  # a byte-order mark (spreadsheet exports) is not part of the header
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    if len(lines) < 2:
        fail(p, "has no data rows")
    header = [c.strip() for c in lines[0].split(",")]
    try:
        rows = np.array([[float(c) for c in ln.split(",")] for ln in lines[1:]], dtype=float)
    except ValueError:
        fail(p, "has a value that is not a number")
    if rows.ndim != 2 or rows.shape[1] != len(header):
        fail(p, "rows do not all have one value per column")
    return _plain(p, {h: rows[:, k] for k, h in enumerate(header)}, mass, "csv")


def _plain(p, data, mass, code):
    if "x" not in data or "rho" not in data:
        fail(p, "needs at least columns 'x' and 'rho' (and 'm', 'vx', 'u' or 'p')")
    x = coordinates(p, "x", data["x"])
    n = x.shape[0]

    def column(k):
        arr = np.asarray(data[k])
        if arr.shape != (n,):
            fail(p, f"column {k!r} has shape {arr.shape} but 'x' has {n} entries")
        return real(p, f"column {k!r}", arr).astype(float)

    if x.shape[1] == 1:
        x = np.stack([x[:, 0]] + [column(c) for c in ("y", "z") if c in data], axis=1)
    dim = dimension(p, data["dim"], x) if "dim" in data else x.shape[1]
    if "v" in data:
        v = coordinates(p, "v", data["v"], n)
    elif "vx" not in data:  # a file of gas at rest says so: a missing column is not read as zeros
        fail(p, "has no velocities (a column 'vx', or 'v' of shape (N, dim))")
    else:
        v = np.stack([column(c) if c in data else np.zeros(n) for c in ("vx", "vy", "vz")[: x.shape[1]]], axis=1)
    if "m" in data:
        m = column("m")
    elif mass is not None:
        m = np.full(n, float(mass))
    else:
        fail(p, "has no masses ('m'): give --mass")
    get = lambda k: column(k) if k in data else None
    t = data.get("time")
    g = data.get("gamma")
    return Snapshot(path=str(p), code=code, x=x[:, :dim], v=v[:, :dim], m=m, rho=get("rho"), u=get("u"), P=get("p"),
                    h=get("h"), time=None if t is None else float(scalar(t, p, "'time'")),
                    gamma=None if g is None else float(scalar(g, p, "'gamma'")), dim=dim)


NPZ = register_format(Format("plain npz", lambda p, head: head.startswith(b"PK"), read_npz, order=40))
CSV = register_format(Format("plain csv", lambda p, head: p.suffix.lower() == ".csv", read_csv, order=50))
