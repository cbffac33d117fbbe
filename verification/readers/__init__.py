"""Readers: other SPH codes' outputs into one :class:`Snapshot`, in our conventions; one
module per format, each registering a :class:`~verification.readers.base.Format` that
says which files it claims and reads them:

* :mod:`~verification.readers.swift`: SWIFT's snapshots and initial conditions, and
  sphverify's own files (SWIFT's layout, with the run's scene recorded);
* :mod:`~verification.readers.gadget`: GADGET's HDF5 layout (GADGET-4, GIZMO, AREPO), and
  the gas in that layout for every HDF5 reader (SWIFT's too): pieces, counts, cosmology;
* :mod:`~verification.readers.gadget_binary`: GADGET-2's binary snapshots (``SnapFormat`` 1 and 2);
* :mod:`~verification.readers.pysph`: PySPH's ``.npz`` (a restricted unpickler) and ``.hdf5``;
* :mod:`~verification.readers.plain`: ``.npz`` and ``.csv`` tables;
* :mod:`~verification.readers.phantom`: Phantom's dumps (through ``sarracen``).

:func:`read_snapshot` asks the formats in order (the most specific first) and returns the
first claimant's snapshot, validated (:func:`~verification.readers.base.validate`). Every
problem with a file raises :class:`SnapshotError` naming the file, never a traceback:
any failure to parse a user's file is a bad file. Adding a code's format is one module
here, imported below (yt's frontends and swiftsimio's readers are built so).

What may import this package: every layer above it (``checks``, ``problems``,
``studies``, ``commands``, ``codes``); it imports only :mod:`reference.physics.kernels` (SWIFT's
kernel constants).
"""
from __future__ import annotations

from pathlib import Path

from verification.readers.base import FORMATS, HDF5_MAGIC, Snapshot, SnapshotError, fail, snapshot_of_state, validate

# the formats (each registers itself, with the order it is asked in)
from verification.readers import gadget, gadget_binary, phantom, plain, pysph, swift  # noqa: E402,F401  (registration)

__all__ = ["Snapshot", "SnapshotError", "read_snapshot", "snapshot_of_state", "FORMATS"]


def read_snapshot(path, *, mass=None, dim=None, h_factor=None) -> Snapshot:
    """Read ``path`` (format from its content and suffix: :data:`FORMATS`). ``mass`` fills
    in masses a file lacks (PySPH schemes that write none); ``dim`` overrides the
    dimension; ``h_factor`` the support radius over the file's h."""
    p = Path(path)
    if not p.exists():
        fail(path, "no such file")
    if p.is_dir():
        fail(path, "is a folder, not a snapshot file")
    if not p.is_file():  # a FIFO, device or socket: reading it could block forever
        fail(path, "is not a regular file (a FIFO, device or socket); give a snapshot file")
    try:
        with open(p, "rb") as fh:
            head = fh.read(8)
    except OSError as exc:
        fail(path, f"cannot be read ({exc.strerror})")
    try:
        fmt = next((f for f in FORMATS if f.claims(p, head)), None)
        if fmt is None:
            fail(path, "is not a valid HDF5 or npz file (truncated or corrupt?)")
        snap = fmt.read(p, mass=mass, h_factor=h_factor)
    except SnapshotError:
        raise
    except Exception as exc:  # any failure to parse a user's file is a bad file, never a traceback
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        fail(path, f"cannot be read (truncated or corrupt?): {detail}")
    if dim is not None:
        snap.dim = int(dim)
        snap.x = snap.x[:, : snap.dim] if snap.x.shape[1] >= snap.dim else fail(path, f"has fewer than {dim} coordinates")
        snap.v = snap.v[:, : snap.dim]
        if snap.box is not None and len(snap.box) >= snap.dim:
            snap.box = snap.box[: snap.dim]
            snap.box_lower = snap.box_lower[: snap.dim]
    validate(snap)
    return snap
