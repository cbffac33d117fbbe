"""GADGET's HDF5 layout, which GADGET-4, GIZMO and AREPO write and SWIFT adopted: the
``Header`` attributes (``Time``, ``BoxSize``, ``NumPart_ThisFile``/``NumPart_Total`` with
its high word, ``MassTable``, ``NumFilesPerSnapshot``), the gas in ``PartType0``
(GADGET's singular ``Density``, ``InternalEnergy``, ``SmoothingLength``; SWIFT's plural
names), a snapshot written in pieces (``NAME.K.hdf5``) read whole from any of its
pieces, which must lie side by side, and a cosmological run refused. :func:`read_gas`
reads that layout for every HDF5 reader in it (:mod:`verification.readers.swift` too).

This module's own format is GADGET-4's, GIZMO's and AREPO's: smoothing lengths are
support radii already; the adiabatic index is ``Config/GAMMA`` where it was set at
compile time (GADGET-4's and AREPO's), else unknown; the box's periodicity is not
recorded (a compile-time option): particles filling ``[0, BoxSize)`` are taken as
periodic (``sphverify check --open`` says otherwise).
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass, field

import numpy as np

from verification.readers.base import (HDF5_MAGIC, Format, Snapshot, adiabatic_index, box_size, coordinates,
                                       dimension, fail, filled_box_periodic, infer_dim, real, refuse_cosmological,
                                       register_format, scalar, sibling_pieces, text)

__all__ = ["Gas", "read_gas", "periodicity", "read"]


def _pieces(p, hd):
    """The files of a snapshot written in ``NumFilesPerSnapshot`` pieces (GADGET's and
    SWIFT's ``NAME.K.hdf5``, K = 0 .. n-1, beside each other), or ``[p]`` for one file
    (also SWIFT's ``Virtual`` file, whose datasets already span the pieces). A piece
    alone is refused: its particles are a part of the gas, whose errors and totals are
    not the snapshot's."""
    nfiles = int(scalar(hd["NumFilesPerSnapshot"], p, "Header NumFilesPerSnapshot")) \
        if "NumFilesPerSnapshot" in hd else 1
    virtual = "Virtual" in hd and int(scalar(hd["Virtual"], p, "Header Virtual")) == 1
    if nfiles < 1:
        fail(p, f"Header NumFilesPerSnapshot is {nfiles}: it must be at least 1")
    if nfiles == 1 or virtual:
        return [p]
    return sibling_pieces(p, nfiles, "Header NumFilesPerSnapshot", (".hdf5", ".h5"))


def _total(p, hd):
    """``NumPart_Total[0]`` with its high word (GADGET's counts above 2^32), or None."""
    if "NumPart_Total" not in hd:
        return None
    total = int(np.ravel(hd["NumPart_Total"])[0])
    if "NumPart_Total_HighWord" in hd:
        total += int(np.ravel(hd["NumPart_Total_HighWord"])[0]) << 32
    return total


def _not_cosmological(p, f):
    """Refuse a cosmological run's snapshot (:func:`~verification.readers.base.refuse_cosmological`):
    SWIFT's ``Cosmology/Cosmological run``, GADGET-4's and GIZMO's ``ComovingIntegrationOn``."""
    flags = []
    if "Cosmology" in f and "Cosmological run" in f["Cosmology"].attrs:
        flags.append(("Cosmology 'Cosmological run'", f["Cosmology"].attrs["Cosmological run"]))
    for grp in ("Parameters", "Config", "Header"):
        if grp in f and "ComovingIntegrationOn" in f[grp].attrs:
            flags.append((f"{grp} 'ComovingIntegrationOn'", f[grp].attrs["ComovingIntegrationOn"]))
    for what, value in flags:
        value = scalar(value, p, what)
        try:
            on = float(value) != 0
        except (TypeError, ValueError):  # a flag written as text
            on = str(text(value)).strip().lower() in ("1", "yes", "true")
        if on:
            refuse_cosmological(p, f"{what} is set")


@dataclass
class Gas:
    """What GADGET's layout holds of the gas, before a format's own metadata: the first
    file ``f`` (kept open while a format reads its groups), its ``Header`` attributes
    ``hd``, the particles (``h`` in the file's own convention), the stored fields'
    ``precision``, ``time``, the box, ``units`` and the ``extra`` fields."""

    f: object
    hd: object
    code: str
    x: np.ndarray
    v: np.ndarray
    m: np.ndarray
    rho: np.ndarray
    u: np.ndarray | None
    P: np.ndarray | None
    h: np.ndarray | None
    ids: np.ndarray | None
    precision: float
    time: float | None
    units: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

    def snapshot(self, p, *, code, gamma, dim, h_factor, kernel=None, periodic=None, **kw) -> Snapshot:
        """The :class:`Snapshot` of this gas with a format's metadata (``h_factor``: the
        support radius over the file's ``h``)."""
        hd = self.hd
        box = hd.get("BoxSize")
        box = None if box is None else box_size(p, box, dim)
        lower = np.asarray(hd["BoxLower"], float)[:dim] if "BoxLower" in hd else (None if box is None else np.zeros(dim))
        if periodic is None:
            periodic = periodicity(self.f, hd, box, self.x, dim)
        return Snapshot(path=str(p), code=code, x=self.x[:, :dim], v=self.v[:, :dim], m=self.m.astype(float),
                        rho=self.rho, u=None if self.u is None else self.u.astype(float),
                        P=None if self.P is None else self.P.astype(float),
                        h=None if self.h is None else self.h.astype(float) * h_factor, ids=self.ids,
                        time=self.time, gamma=gamma, dim=dim, box=box, box_lower=lower, periodic=periodic,
                        kernel=kernel, units=self.units, extra=self.extra, precision=self.precision, **kw)


def read_gas(p, stack, mass) -> Gas:
    """Open ``p`` (and its sibling pieces, kept open in ``stack``) and read its gas."""
    import h5py

    f = stack.enter_context(h5py.File(p, "r"))
    hd = f["Header"].attrs if "Header" in f else {}
    pieces = _pieces(p, hd)
    files = [f if q.name == p.name else stack.enter_context(h5py.File(q, "r")) for q in pieces]  # in order
    if len(files) > 1:
        times = {float(scalar(h["Header"].attrs["Time"], q, "Header Time")) for h, q in zip(files, pieces)
                 if "Header" in h and "Time" in h["Header"].attrs}
        if len(times) > 1:
            fail(p, f"the {len(files)} files of this snapshot hold different times {sorted(times)}")
        # a piece without gas may have no PartType0 group at all
        files = [h for h in files if "PartType0" in h] or files[:1]
    if "PartType0" not in files[0]:
        fail(p, "has no PartType0 group (not a GADGET/SWIFT/GIZMO snapshot, nor a PySPH output)")
    g = files[0]["PartType0"]
    _not_cosmological(p, f)
    code_attr = hd.get("Code", b"") if hasattr(hd, "get") else b""
    code = code_attr.decode() if isinstance(code_attr, bytes) else str(code_attr)

    def read_one(h, name):
        if not isinstance(h["PartType0"][name], h5py.Dataset):
            fail(p, f"PartType0/{name} is not a dataset")
        return real(p, f"PartType0/{name}", np.asarray(h["PartType0"][name][...]))

    def get(*names, required=True):
        """A PartType0 dataset, the pieces' rows in file order."""
        for name in names:
            if name in g:
                if any(name not in h["PartType0"] for h in files[1:]):
                    fail(p, f"PartType0/{name} is missing from some of the snapshot's files")
                parts = [read_one(h, name) for h in files]
                return parts[0] if len(parts) == 1 else np.concatenate(parts)
        if required:
            fail(p, f"PartType0 has no {' or '.join(names)} dataset")
        return None

    x = coordinates(p, "Coordinates", get("Coordinates"))
    n = x.shape[0]
    if len(pieces) > 1:
        total = _total(p, hd)
        if total is not None and total != n:
            fail(p, f"Header NumPart_Total[0] = {total} but the {len(pieces)} files hold {n} gas particles")
    npart = hd.get("NumPart_ThisFile") if hasattr(hd, "get") else None
    if len(pieces) == 1 and npart is not None and np.size(npart) and int(np.ravel(npart)[0]) != n:
        fail(p, f"Header NumPart_ThisFile[0] = {int(np.ravel(npart)[0])} but PartType0/Coordinates "
                f"has {n} rows")
    # required: without them the velocity error and the momentum would be those of gas at rest
    v = coordinates(p, "Velocities", get("Velocities"), n)
    m = get("Masses", required=False)
    if m is None:
        mt = np.asarray(hd.get("MassTable", [0.0]))
        if mt.size and mt[0] > 0:
            m = np.full(n, float(mt[0]))
        elif mass is not None:
            m = np.full(n, float(mass))
        else:
            fail(p, "holds no masses (no Masses dataset, MassTable[0] = 0): give --mass")
    rho = get("Densities", "Density")
    precision = float(np.finfo(rho.dtype).eps) if np.issubdtype(rho.dtype, np.floating) else None
    rho = rho.astype(float)
    u = get("InternalEnergies", "InternalEnergy", required=False)
    P = get("Pressures", "Pressure", required=False)
    h = get("SmoothingLengths", "SmoothingLength", required=False)
    ids = get("ParticleIDs", required=False)
    units = {}
    if "Units" in f:
        units = {k: float(scalar(val, p, f"Units '{k}'")) for k, val in f["Units"].attrs.items()}
    conv = "Conversion factor to CGS (not including cosmological corrections)"
    factors = {name: float(scalar(g[name].attrs[conv], p, f"PartType0/{name}'s conversion factor"))
               for name in g if conv in g[name].attrs}
    if factors:  # SWIFT's per-dataset factors: values are kept in internal units
        units["to_cgs"] = factors
    t = hd.get("Time")
    extra = {}
    for key, names in (("A", ("Entropies", "Entropy")), ("c", ("SoundSpeeds", "SoundSpeed"))):
        val = get(*names, required=False)
        if val is not None and val.shape == (n,):
            extra[key] = val.astype(float)
    return Gas(f=f, hd=hd, code=code, x=x, v=v, m=m, rho=rho, u=u, P=P, h=h, ids=ids,
               precision=precision or float(np.finfo(float).eps),
               time=None if t is None else float(scalar(t, p, "Header Time")), units=units, extra=extra)


def gas_dimension(p, gas) -> int:
    """The dimension: ``Header/Dimension`` (SWIFT's, ours) where the file has it, else the
    coordinates' columns that vary."""
    return dimension(p, gas.hd["Dimension"], gas.x) if "Dimension" in gas.hd else infer_dim(gas.x)


def periodicity(f, hd, box, x, dim):
    """Whether the box is periodic: ours per dimension (``Header/Boundary``), SWIFT's
    ``Parameters/InitialConditions:periodic``; else (GADGET's and GIZMO's files do not record
    it) True where the particles fill ``[0, BoxSize)``, None (unknown) otherwise."""
    if "Boundary" in hd:  # ours, per dimension
        return all(b == b"periodic" for b in np.ravel(hd["Boundary"]))
    if "Parameters" in f and "InitialConditions:periodic" in f["Parameters"].attrs:
        return bool(int(scalar(f["Parameters"].attrs["InitialConditions:periodic"], f.filename,
                               "Parameters 'InitialConditions:periodic'")))
    return filled_box_periodic(box, x, dim)


def read(p, mass=None, h_factor=None) -> Snapshot:
    """A GADGET-4, GIZMO or AREPO snapshot (or any file in GADGET's layout that no other
    format claims)."""
    with contextlib.ExitStack() as stack:
        gas = read_gas(p, stack, mass)
        f, hd = gas.f, gas.hd
        code = gas.code or ("GIZMO" if "GIZMO_version" in hd else "GADGET")
        gamma = None
        if "Config" in f and "GAMMA" in f["Config"].attrs:  # GADGET-4's and AREPO's compile-time options
            gamma = adiabatic_index(f["Config"].attrs["GAMMA"], p, "Config 'GAMMA'")
        dim = gas_dimension(p, gas)
        return gas.snapshot(p, code=code, gamma=gamma, dim=dim, h_factor=1.0 if h_factor is None else float(h_factor))


def _claims(p, head) -> bool:
    return head.startswith(HDF5_MAGIC)  # the last HDF5 format asked: any file in GADGET's layout


FORMAT = register_format(Format("GADGET-4 / GIZMO / AREPO HDF5", _claims, read, order=90))
