"""Read other SPH codes' outputs into one :class:`Snapshot`, in our conventions.

Formats (read from their public documentation and real files, see ``formats.md``):

* **GADGET / SWIFT / GIZMO HDF5**: ``Header`` attributes (``Time``, ``BoxSize``,
  ``NumPart_ThisFile``, ``MassTable``, SWIFT's ``Dimension``), ``PartType0`` datasets
  (plural names in SWIFT snapshots, GADGET's singular ``Density``, ``InternalEnergy``,
  ``SmoothingLength`` in GADGET/GIZMO files and SWIFT initial conditions). Smoothing
  lengths are converted to our support radius: SWIFT's ``h`` times ``HydroScheme/Kernel
  gamma``; GADGET's and GIZMO's are support radii already. SWIFT's unit metadata
  (``Units`` group, per-dataset ``Conversion factor to CGS``) are kept in ``units``;
  values stay in the file's internal units. The adiabatic index is SWIFT's
  ``HydroScheme/Adiabatic index``, or GADGET-4's and AREPO's ``Config/GAMMA`` (their
  compile-time options, written only when set). Our own snapshots use this layout too. A
  snapshot written in pieces (``NumFilesPerSnapshot`` > 1: GADGET-4's and SWIFT's
  ``NAME.K.hdf5``) is read whole from any of its pieces, which must lie side by side;
  SWIFT's ``Virtual`` file, whose datasets span the pieces, is read as one file.
* **PySPH** ``.npz`` (version 2: ``particles`` and ``solver_data`` as pickled dicts of
  numpy arrays) and ``.hdf5`` (``particles/<array>/arrays/<prop>``, ``solver_data``
  attributes). The pickles are read by a restricted unpickler that admits only numpy
  arrays, dtypes and plain containers: nothing in a file is executed. Only particles
  with ``tag == 0`` (real) of the fluid array are kept. PySPH's ``h`` is converted by
  ``--h-factor`` (default 2, its cubic spline's support over h).
* **Phantom** dumps through the optional ``sarracen`` package.
* **Plain** ``.npz`` (``allow_pickle=False``) or ``.csv`` with columns
  ``x[, y, z], vx[, vy, vz], m, rho, u or p[, h]`` and optional scalars ``time``,
  ``gamma``, ``dim`` (npz keys).

Every problem with a file raises :class:`SnapshotError` naming the file.
"""
from __future__ import annotations

import io
import json
import os
import pickle
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Snapshot", "SnapshotError", "read_snapshot", "snapshot_of_state"]


class SnapshotError(ValueError):
    """A file that cannot be read or does not hold a valid particle set."""


@dataclass
class Snapshot:
    """Gas particles of one output, in the file's units and our ``h`` convention.

    x, v : (N, dim); m, rho : (N,); u, P, h : (N,) or None; time, gamma : float or None;
    box : (dim,) or None; periodic : bool or None.
    """

    path: str
    code: str
    x: np.ndarray
    v: np.ndarray
    m: np.ndarray
    rho: np.ndarray
    u: np.ndarray | None = None
    P: np.ndarray | None = None
    h: np.ndarray | None = None
    ids: np.ndarray | None = None
    time: float | None = None
    gamma: float | None = None
    dim: int = 1
    box: np.ndarray | None = None
    box_lower: np.ndarray | None = None
    periodic: bool | None = None  # None: unknown (then treated as open)
    kernel: str | None = None
    units: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)  # other stored fields: "A" (entropic function), "c" (sound speed)
    run_id: str | None = None  # sphverify's Header RunID: one per run, so mixed series can be refused
    precision: float = float(np.finfo(float).eps)  # unit roundoff of the stored fields (float32 files: 6e-8)
    scheme: str | None = None  # the hydro scheme the file names (SWIFT's HydroScheme/Scheme), if any
    # the set-up the file records (sphverify's Parameters: {"scene": name, "params": {...}}), if any
    setup: dict | None = None

    @property
    def n(self) -> int:
        return int(self.m.shape[0])

    def with_gamma(self, gamma: float) -> "Snapshot":
        """Fill in ``u`` or ``P`` from the other with ``gamma``; checks they agree."""
        self.gamma = float(gamma)
        if self.P is None and self.u is not None:
            self.P = (gamma - 1.0) * self.rho * self.u
        elif self.u is None and self.P is not None:
            self.u = self.P / ((gamma - 1.0) * self.rho)
        return self


def _fail(path, msg):
    raise SnapshotError(f"{path}: {msg}")


def _text(value):
    if value is None:
        return None
    return value.decode() if isinstance(value, bytes) else str(value)


def _real(path, what, a, kinds="iuf"):
    """``a`` itself when it holds real numbers (integers or floats; ``kinds`` as numpy's
    dtype kinds), else refused: booleans, complex numbers, strings and records are never
    cast to float."""
    if a.dtype.kind not in kinds:
        _fail(path, f"{what} holds {a.dtype} values, not real numbers")
    return a


def _scalar(v, path, what):
    """The single value of an attribute (SWIFT writes scalars as arrays of one): an
    attribute of several values, or of none, is refused, never read as its first."""
    a = np.ravel(np.asarray(v))
    if a.size != 1:
        _fail(path, f"{what} holds {a.size} values, expected one")
    return a[0].item()


# -- restricted unpickling for PySPH's .npz ----------------------------------------------
_ALLOWED = {
    ("numpy", "ndarray"), ("numpy", "dtype"),
    ("numpy.core.multiarray", "_reconstruct"), ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"), ("numpy._core.multiarray", "scalar"),
    ("builtins", "dict"), ("builtins", "list"), ("builtins", "tuple"), ("builtins", "set"),
    ("collections", "OrderedDict"),
}


# Bounds on what a pickle may build. A real PySPH file is a few dicts of numeric arrays:
# tens of opcodes per array, a few hundred container entries, depth 4. A "bomb" made only
# of allowed containers (shared references that expand when walked, or a flood of APPEND
# opcodes in a compressed member) is refused long before it costs memory.
MAX_PICKLE_OPCODES = 200_000
MAX_PICKLE_ENTRIES = 100_000  # container entries, counted each time a shared one is reached
MAX_PICKLE_DEPTH = 12


class _Refused(pickle.UnpicklingError):
    """A pickle the restricted unpickler will not build (reported as it is, not as corruption)."""


class _RestrictedUnpickler(pickle._Unpickler):  # the Python unpickler, so each opcode can be counted
    dispatch = {}

    def __init__(self, f):
        super().__init__(f)
        self.opcodes = 0

    def find_class(self, module, name):
        if (module, name) not in _ALLOWED:
            raise _Refused(f"refusing to load {module}.{name}: only numpy arrays and "
                                         "plain containers are allowed")
        import importlib
        return getattr(importlib.import_module(module), name)


def _counted(op):
    def counted(self):
        self.opcodes += 1
        if self.opcodes > MAX_PICKLE_OPCODES:
            raise _Refused(f"refusing a pickle of more than {MAX_PICKLE_OPCODES} operations "
                                         "(a PySPH file needs a few hundred)")
        return op(self)
    return counted


_RestrictedUnpickler.dispatch = {key: _counted(op) for key, op in pickle._Unpickler.dispatch.items()}


def _check_bounded(obj):
    """Walk what was unpickled as a reader would, shared references expanded, within bounds."""
    stack, entries = [(obj, 0)], 0
    while stack:
        o, depth = stack.pop()
        if isinstance(o, dict):
            items = [*o.keys(), *o.values()]
        elif isinstance(o, (list, tuple, set, frozenset)):
            items = list(o)
        elif isinstance(o, np.ndarray) and o.dtype == object:
            items = o.ravel().tolist()
        else:
            continue
        if depth >= MAX_PICKLE_DEPTH:
            raise _Refused(f"refusing containers nested deeper than {MAX_PICKLE_DEPTH}")
        entries += len(items)
        if entries > MAX_PICKLE_ENTRIES:
            raise _Refused(f"refusing containers of more than {MAX_PICKLE_ENTRIES} entries "
                                         "(shared references included): not a PySPH particle file")
        stack.extend((item, depth + 1) for item in items)


def _read_member(z, name):
    """One zip member's bytes, refused when it expands beyond the memory available."""
    limit = _available_memory() // 2
    with z.open(name) as fh:
        raw = fh.read(limit + 1)
    if len(raw) > limit:
        raise SnapshotError(f"{z.filename}: member {name} expands beyond {limit / 2**30:.1f} GiB "
                            "(half the memory available)")
    return raw


def _available_memory():
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 8 * 2**30


def _load_object_member(raw: bytes):
    """An ``.npy`` member holding a 0-d object array, unpickled under restriction."""
    f = io.BytesIO(raw)
    version = np.lib.format.read_magic(f)
    if version == (1, 0):
        shape, _, dtype = np.lib.format.read_array_header_1_0(f)
    else:
        shape, _, dtype = np.lib.format.read_array_header_2_0(f)
    if dtype != np.dtype(object):
        f.seek(0)
        return np.lib.format.read_array(f, allow_pickle=False)
    obj = _RestrictedUnpickler(f).load()
    _check_bounded(obj)
    if isinstance(obj, np.ndarray) and obj.dtype == object and obj.size == 1:
        return obj.reshape(()).item()
    return obj


def _decode_keys(d):
    if isinstance(d, dict):
        return {(k.decode() if isinstance(k, bytes) else k): _decode_keys(v) for k, v in d.items()}
    return d


# -- readers ------------------------------------------------------------------------------
def read_snapshot(path, *, mass=None, dim=None, h_factor=None) -> Snapshot:
    """Read ``path`` (format from its content and suffix). ``mass`` fills in masses a
    file lacks (PySPH schemes that write none); ``dim`` overrides the dimension."""
    p = Path(path)
    if not p.exists():
        _fail(path, "no such file")
    if p.is_dir():
        _fail(path, "is a folder, not a snapshot file")
    if not p.is_file():  # a FIFO, device or socket: reading it could block forever
        _fail(path, "is not a regular file (a FIFO, device or socket); give a snapshot file")
    try:
        with open(p, "rb") as fh:
            head = fh.read(8)
    except OSError as exc:
        _fail(path, f"cannot be read ({exc.strerror})")
    try:
        if head.startswith(b"\x89HDF\r\n\x1a\n"):
            snap = _read_hdf5(p, mass, h_factor)
        elif head.startswith(b"PK"):
            snap = _read_npz(p, mass, h_factor)
        elif p.suffix.lower() == ".csv":
            snap = _read_csv(p, mass)
        elif p.suffix.lower() in (".hdf5", ".h5", ".npz"):
            _fail(path, "is not a valid HDF5 or npz file (truncated or corrupt?)")
        else:
            snap = _read_phantom(p, mass)
    except SnapshotError:
        raise
    except _Refused as exc:
        _fail(path, str(exc))
    except Exception as exc:  # any failure to parse a user's file is a bad file, never a traceback
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        _fail(path, f"cannot be read (truncated or corrupt?): {detail}")
    if dim is not None:
        snap.dim = int(dim)
        snap.x = snap.x[:, : snap.dim] if snap.x.shape[1] >= snap.dim else _fail(path, f"has fewer than {dim} coordinates")
        snap.v = snap.v[:, : snap.dim]
        if snap.box is not None and len(snap.box) >= snap.dim:
            snap.box = snap.box[: snap.dim]
            snap.box_lower = snap.box_lower[: snap.dim]
    _validate(snap)
    return snap


def _exact_fraction(value, path, what) -> float:
    """A float32 attribute that is a rounded simple fraction (5/3 stored as 1.6666666)
    becomes that fraction in double precision; other values are kept as they are."""
    a = np.ravel(np.asarray(value))
    v = float(_scalar(a, path, what))
    if a.dtype == np.float32:
        from fractions import Fraction
        f = Fraction(v).limit_denominator(12)
        if np.float32(float(f)) == a[0]:
            return float(f)
    return v


def _adiabatic_index(value, path, what) -> float:
    """A file's adiabatic index (:func:`_exact_fraction`), refused unless a number above 1."""
    gamma = _exact_fraction(value, path, what)
    if not (np.isfinite(gamma) and gamma > 1.0):
        _fail(path, f"{what} is {gamma}: it must be a number above 1")
    return gamma


def _coordinates(p, name, a, n=None):
    """A per-particle vector dataset as an (N, k) float array: a 0-d (scalar) dataset, or one
    whose row count differs from the coordinates', is a bad file, not something to reshape."""
    a = np.asarray(a)
    if a.ndim == 0:
        _fail(p, f"{name} is a single number, not an array of particles")
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or (n is not None and a.shape[0] != n) or a.shape[1] == 0:
        want = f"({n}, dim)" if n is not None else "(N, dim)"
        _fail(p, f"{name} has shape {a.shape}, expected {want}")
    a = _real(p, name, a).astype(float)
    if not np.all(np.isfinite(a)):  # every column: a dimension the file does not use is no excuse
        _fail(p, f"{name} contain NaN or infinite values")
    return a


def _dimension(p, value, x):
    a = np.ravel(np.asarray(value))
    if a.size != 1 or not np.issubdtype(a.dtype, np.number) or a[0] not in (1, 2, 3):
        _fail(p, f"Header Dimension is {a.tolist()}: it must be 1, 2 or 3")
    dim = int(a[0])
    if x.shape[1] < dim:
        _fail(p, f"Header Dimension is {dim} but the coordinates have {x.shape[1]} columns")
    return dim


def _box_size(p, value, dim):
    a = np.asarray(value, float).ravel()
    if a.size not in (1, 3, dim):
        _fail(p, f"Header BoxSize has {a.size} entries, expected 1 or 3")
    box = np.broadcast_to(a, (3,))[:dim].copy() if a.size in (1, 3) else a.copy()
    if not (np.all(np.isfinite(box)) and np.all(box > 0)):
        _fail(p, f"Header BoxSize is {a.tolist()}: every side must be a positive finite length")
    return box


def _infer_dim(x):
    """Dimension from the coordinates: columns after the first that vary."""
    if x.shape[1] == 1:
        return 1
    spread = np.ptp(x, axis=0) if x.shape[0] else np.zeros(x.shape[1])
    d = 1
    for k in range(1, x.shape[1]):
        if spread[k] > 0:
            d = k + 1
    return d


def _pieces(p, hd):
    """The files of a snapshot written in ``NumFilesPerSnapshot`` pieces (GADGET's and
    SWIFT's ``NAME.K.hdf5``, K = 0 .. n-1, beside each other), or ``[p]`` for one file
    (also SWIFT's ``Virtual`` file, whose datasets already span the pieces). A piece
    alone is refused: its particles are a part of the gas, whose errors and totals are
    not the snapshot's."""
    nfiles = int(_scalar(hd["NumFilesPerSnapshot"], p, "Header NumFilesPerSnapshot")) \
        if "NumFilesPerSnapshot" in hd else 1
    virtual = "Virtual" in hd and int(_scalar(hd["Virtual"], p, "Header Virtual")) == 1
    if nfiles < 1:
        _fail(p, f"Header NumFilesPerSnapshot is {nfiles}: it must be at least 1")
    if nfiles == 1 or virtual:
        return [p]
    match = re.fullmatch(r"(.*)\.(\d+)(\.hdf5|\.h5)", p.name)
    if match is None:
        _fail(p, f"is one of the {nfiles} files of a snapshot (Header NumFilesPerSnapshot) but is not named "
                 "NAME.K.hdf5: the others cannot be found")
    pieces = [p.with_name(f"{match.group(1)}.{k}{match.group(3)}") for k in range(nfiles)]
    missing = [q.name for q in pieces if not q.is_file()]
    if missing:
        _fail(p, f"is one of the {nfiles} files of a snapshot, and {', '.join(missing[:3])}"
                 f"{' ...' if len(missing) > 3 else ''} {'is' if len(missing) == 1 else 'are'} not beside it: "
                 "a piece holds only part of the gas")
    return pieces


def _total(p, hd):
    """``NumPart_Total[0]`` with its high word (GADGET's counts above 2^32), or None."""
    if "NumPart_Total" not in hd:
        return None
    total = int(np.ravel(hd["NumPart_Total"])[0])
    if "NumPart_Total_HighWord" in hd:
        total += int(np.ravel(hd["NumPart_Total_HighWord"])[0]) << 32
    return total


def _not_cosmological(p, f):
    """Refuse a cosmological run's snapshot (SWIFT's ``Cosmology/Cosmological run``,
    GADGET-4's and GIZMO's ``ComovingIntegrationOn``): its ``Time`` is the scale factor
    and its coordinates and velocities are comoving, so an exact solution at ``t = Time``
    and the totals of a conservation check would be judged on the wrong quantities."""
    flags = []
    if "Cosmology" in f and "Cosmological run" in f["Cosmology"].attrs:
        flags.append(("Cosmology 'Cosmological run'", f["Cosmology"].attrs["Cosmological run"]))
    for grp in ("Parameters", "Config", "Header"):
        if grp in f and "ComovingIntegrationOn" in f[grp].attrs:
            flags.append((f"{grp} 'ComovingIntegrationOn'", f[grp].attrs["ComovingIntegrationOn"]))
    for what, value in flags:
        value = _scalar(value, p, what)
        try:
            on = float(value) != 0
        except (TypeError, ValueError):  # a flag written as text
            on = str(_text(value)).strip().lower() in ("1", "yes", "true")
        if on:
            _fail(p, f"is from a cosmological run ({what} is set): its Time is a scale factor and its "
                     "coordinates are comoving; the exact solutions and conservation checks are for "
                     "non-cosmological runs")


def _read_hdf5(p, mass, h_factor):
    import contextlib

    import h5py

    with contextlib.ExitStack() as stack:
        f = stack.enter_context(h5py.File(p, "r"))
        if "particles" in f and "solver_data" in f:
            return _read_pysph_hdf5(p, f, mass, h_factor)
        hd = f["Header"].attrs if "Header" in f else {}
        pieces = _pieces(p, hd)
        files = [f if q.name == p.name else stack.enter_context(h5py.File(q, "r")) for q in pieces]  # in order
        if len(files) > 1:
            times = {float(_scalar(h["Header"].attrs["Time"], q, "Header Time")) for h, q in zip(files, pieces)
                     if "Header" in h and "Time" in h["Header"].attrs}
            if len(times) > 1:
                _fail(p, f"the {len(files)} files of this snapshot hold different times {sorted(times)}")
            # a piece without gas may have no PartType0 group at all
            files = [h for h in files if "PartType0" in h] or files[:1]
        if "PartType0" not in files[0]:
            _fail(p, "has no PartType0 group (not a GADGET/SWIFT/GIZMO snapshot, nor a PySPH output)")
        g = files[0]["PartType0"]
        _not_cosmological(p, f)
        code_attr = hd.get("Code", b"") if hasattr(hd, "get") else b""
        code = code_attr.decode() if isinstance(code_attr, bytes) else str(code_attr)
        hs = f["HydroScheme"].attrs if "HydroScheme" in f else None
        if not code:
            code = "SWIFT" if hs is not None else ("GIZMO" if "GIZMO_version" in hd else "GADGET")

        def read(h, name):
            if not isinstance(h["PartType0"][name], h5py.Dataset):
                _fail(p, f"PartType0/{name} is not a dataset")
            return _real(p, f"PartType0/{name}", np.asarray(h["PartType0"][name][...]))

        def get(*names, required=True):
            """A PartType0 dataset, the pieces' rows in file order."""
            for name in names:
                if name in g:
                    if any(name not in h["PartType0"] for h in files[1:]):
                        _fail(p, f"PartType0/{name} is missing from some of the snapshot's files")
                    parts = [read(h, name) for h in files]
                    return parts[0] if len(parts) == 1 else np.concatenate(parts)
            if required:
                _fail(p, f"PartType0 has no {' or '.join(names)} dataset")
            return None

        x = _coordinates(p, "Coordinates", get("Coordinates"))
        n = x.shape[0]
        if len(pieces) > 1:
            total = _total(p, hd)
            if total is not None and total != n:
                _fail(p, f"Header NumPart_Total[0] = {total} but the {len(pieces)} files hold {n} gas particles")
        npart = hd.get("NumPart_ThisFile") if hasattr(hd, "get") else None
        if len(pieces) == 1 and npart is not None and np.size(npart) and int(np.ravel(npart)[0]) != n:
            _fail(p, f"Header NumPart_ThisFile[0] = {int(np.ravel(npart)[0])} but PartType0/Coordinates "
                     f"has {n} rows")
        # required: without them the velocity error and the momentum would be those of gas at rest
        v = _coordinates(p, "Velocities", get("Velocities"), n)
        m = get("Masses", required=False)
        if m is None:
            mt = np.asarray(hd.get("MassTable", [0.0]))
            if mt.size and mt[0] > 0:
                m = np.full(n, float(mt[0]))
            elif mass is not None:
                m = np.full(n, float(mass))
            else:
                _fail(p, "holds no masses (no Masses dataset, MassTable[0] = 0): give --mass")
        rho = get("Densities", "Density")
        precision = float(np.finfo(rho.dtype).eps) if np.issubdtype(rho.dtype, np.floating) else None
        rho = rho.astype(float)
        u = get("InternalEnergies", "InternalEnergy", required=False)
        P = get("Pressures", "Pressure", required=False)
        h = get("SmoothingLengths", "SmoothingLength", required=False)
        ids = get("ParticleIDs", required=False)
        kernel, factor = None, 1.0
        gamma = None
        if hs is not None:
            if "Adiabatic index" in hs:
                gamma = _adiabatic_index(hs["Adiabatic index"], p, "HydroScheme 'Adiabatic index'")
            if "Kernel gamma" in hs:
                factor = float(_scalar(hs["Kernel gamma"], p, "HydroScheme 'Kernel gamma'"))
                if not (np.isfinite(factor) and factor > 0):
                    _fail(p, f"HydroScheme 'Kernel gamma' is {factor}: it must be a positive number")
            kf = hs.get("Kernel function")
            kernel = kf.decode() if isinstance(kf, bytes) else (str(kf) if kf is not None else None)
        elif "Config" in f and "GAMMA" in f["Config"].attrs:  # GADGET-4's and AREPO's compile-time options
            gamma = _adiabatic_index(f["Config"].attrs["GAMMA"], p, "Config 'GAMMA'")
        dim = _dimension(p, hd["Dimension"], x) if "Dimension" in hd else _infer_dim(x)
        if hs is None and _swift_initial_conditions(f, hd):
            # SWIFT's initial conditions (its makeIC scripts', and `sphverify ic --format swift`'s)
            # carry no HydroScheme: their h is SWIFT's, the cubic spline's (SWIFT's default
            # kernel) support over its Kernel gamma (Dehnen & Aly 2012)
            from reference.kernels import get_kernel

            code, factor = "SWIFT (initial conditions)", float(get_kernel("cubic", dim).swift_gamma)
        if h_factor is not None:
            factor = float(h_factor)
        box = hd.get("BoxSize")
        box = None if box is None else _box_size(p, box, dim)
        lower = np.asarray(hd["BoxLower"], float)[:dim] if "BoxLower" in hd else (None if box is None else np.zeros(dim))
        periodic = None
        if "Boundary" in hd:  # ours, per dimension
            periodic = all(b == b"periodic" for b in np.ravel(hd["Boundary"]))
        elif "Parameters" in f and "InitialConditions:periodic" in f["Parameters"].attrs:
            periodic = bool(int(_scalar(f["Parameters"].attrs["InitialConditions:periodic"], p,
                                         "Parameters 'InitialConditions:periodic'")))
        elif box is not None and np.all(box > 0) and np.all(x[:, :dim] >= 0) and np.all(x[:, :dim] <= box):
            # GADGET/GIZMO files do not record periodicity (a compile-time option); their
            # hydro tests run in periodic boxes, so particles filling [0, BoxSize) mean
            # periodic (override with sphverify check --open)
            periodic = True
        units = {}
        if "Units" in f:
            units = {k: float(_scalar(val, p, f"Units '{k}'")) for k, val in f["Units"].attrs.items()}
        conv = "Conversion factor to CGS (not including cosmological corrections)"
        factors = {name: float(_scalar(g[name].attrs[conv], p, f"PartType0/{name}'s conversion factor"))
                   for name in g if conv in g[name].attrs}
        if factors:  # SWIFT's per-dataset factors: values are kept in internal units
            units["to_cgs"] = factors
        t = hd.get("Time")
        extra = {}
        for key, names in (("A", ("Entropies", "Entropy")), ("c", ("SoundSpeeds", "SoundSpeed"))):
            val = get(*names, required=False)
            if val is not None and val.shape == (n,):
                extra[key] = val.astype(float)
        return Snapshot(path=str(p), code=code, x=x[:, :dim], v=v[:, :dim], m=m.astype(float),
                        rho=rho, u=None if u is None else u.astype(float), P=None if P is None else P.astype(float),
                        h=None if h is None else h.astype(float) * factor, ids=ids,
                        time=None if t is None else float(_scalar(t, p, "Header Time")), gamma=gamma, dim=dim, box=box,
                        box_lower=lower, periodic=periodic, kernel=kernel, units=units, extra=extra,
                        run_id=_text(hd.get("RunID")) if hasattr(hd, "get") else None,
                        precision=precision or float(np.finfo(float).eps),
                        scheme=None if hs is None or "Scheme" not in hs else _text(_scalar(hs["Scheme"], p, "HydroScheme Scheme")),
                        setup=_recorded_setup(f) if code == "sphverify" else None)


def _recorded_setup(f) -> dict | None:
    """The scene a sphverify run's file records (``Parameters`` ``scene`` and ``scene.*``,
    JSON), or None where it records none or a record that does not parse (it is then
    judged as any other file: from its particles)."""
    attrs = f["Parameters"].attrs if "Parameters" in f else {}
    try:
        name = json.loads(_text(attrs["scene"])) if "scene" in attrs else None
        params = {k[len("scene."):]: json.loads(_text(v)) for k, v in attrs.items() if k.startswith("scene.")}
    except (TypeError, ValueError):
        return None
    if not isinstance(name, str):
        return None
    return {"scene": name, "params": {k: tuple(v) if isinstance(v, list) else v for k, v in params.items()}}


def _swift_initial_conditions(f, hd) -> bool:
    """Whether a file without SWIFT's HydroScheme is SWIFT's initial-conditions layout:
    its ``Header`` has the ``Dimension`` attribute SWIFT's IC scripts write, and none of
    GADGET's (a ``Redshift``, a ``Config`` or ``Parameters`` group, ``Flag_DoublePrecision``),
    nor a ``Code`` naming another code."""
    if not hasattr(hd, "get") or "Dimension" not in hd:
        return False
    if any(k in hd for k in ("Redshift", "Flag_DoublePrecision", "Code")) or "Config" in f or "Parameters" in f:
        return False
    return True


def _pysph_arrays(p, arrays, mass, h_factor, t, code):
    """Real fluid particles of a PySPH particle-array dict."""
    if not arrays:
        _fail(p, "holds no particle arrays")
    name = "fluid" if "fluid" in arrays else sorted(arrays)[0]
    a = arrays[name]
    for key in ("x", "rho", "u"):  # u: the x velocity (without it the gas would be read as at rest)
        if key not in a:
            _fail(p, f"PySPH array {name!r} has no {key!r} property")
    x0 = np.asarray(a["x"])
    if x0.ndim != 1:
        _fail(p, f"PySPH array {name!r}: property 'x' has shape {x0.shape}, expected one value per particle")
    n = x0.shape[0]

    def column(k):
        """Property ``k`` checked to be one number per particle (None if absent)."""
        if k not in a:
            return None
        arr = np.asarray(a[k])
        if arr.ndim != 1 or arr.shape[0] != n:
            _fail(p, f"PySPH array {name!r}: property {k!r} has shape {arr.shape} but 'x' has {n} entries")
        return _real(p, f"PySPH array {name!r}: property {k!r}", arr, "iuf" if k != "tag" else "iufb")

    tag = column("tag")
    keep = np.ones(n, bool) if tag is None else tag == 0

    def get(k):
        arr = column(k)
        return None if arr is None else arr.astype(float)[keep]

    zeros = np.zeros(int(keep.sum()))
    x = np.stack([zeros if c not in a else get(c) for c in ("x", "y", "z")], axis=1)
    vel = np.stack([zeros if c not in a else get(c) for c in ("u", "v", "w")], axis=1)
    for what, arr in (("positions", x), ("velocities", vel)):  # before the unused dimensions are dropped
        _coordinates(p, f"PySPH array {name!r}: {what}", arr)
    dim = _infer_dim(x)
    if "m" in a and np.asarray(a["m"]).size:
        m = get("m")
    elif mass is not None:
        m = np.full(int(keep.sum()), float(mass))
    else:
        _fail(p, "the PySPH scheme that wrote this file stored no masses ('m'): give --mass")
    h = get("h")
    factor = 2.0 if h_factor is None else float(h_factor)
    cs = get("cs")
    return Snapshot(path=str(p), code=code, x=x[:, :dim], v=vel[:, :dim], m=m, rho=get("rho"), u=get("e"),
                    P=get("p"), h=None if h is None else h * factor, ids=get("pid"),
                    time=t, dim=dim, periodic=None, kernel=None, extra={} if cs is None else {"c": cs})


def _read_pysph_hdf5(p, f, mass, h_factor):
    arrays = {}
    for name, grp in f["particles"].items():
        props = {}
        for prop, ds in grp["arrays"].items():
            if ds.attrs.get("stored", True):
                props[prop] = np.asarray(ds[...])
        arrays[name] = props
    t = f["solver_data"].attrs.get("t")
    return _pysph_arrays(p, arrays, mass, h_factor, None if t is None else float(t), "PySPH")


def _read_npz(p, mass, h_factor):
    with zipfile.ZipFile(p) as z:
        names = [n[:-4] if n.endswith(".npy") else n for n in z.namelist()]
        if "particles" in names and "version" in names:
            particles = _decode_keys(_load_object_member(_read_member(z, "particles.npy")))
            solver = _decode_keys(_load_object_member(_read_member(z, "solver_data.npy"))) if "solver_data" in names else {}
            if not isinstance(particles, dict):
                _fail(p, "PySPH 'particles' entry is not a dict")
            arrays = {k: v.get("arrays", {}) for k, v in particles.items() if isinstance(v, dict)}
            t = solver.get("t") if isinstance(solver, dict) else None
            return _pysph_arrays(p, arrays, mass, h_factor, None if t is None else float(t), "PySPH")
    with np.load(p, allow_pickle=False) as d:
        data = {k: d[k] for k in d.files}
    return _plain(p, data, mass, "npz")


def _read_csv(p, mass):
    text = p.read_text(encoding="utf-8-sig")  # a byte-order mark (spreadsheet exports) is not part of the header
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    if len(lines) < 2:
        _fail(p, "has no data rows")
    header = [c.strip() for c in lines[0].split(",")]
    try:
        rows = np.array([[float(c) for c in ln.split(",")] for ln in lines[1:]], dtype=float)
    except ValueError:
        _fail(p, "has a value that is not a number")
    if rows.ndim != 2 or rows.shape[1] != len(header):
        _fail(p, "rows do not all have one value per column")
    return _plain(p, {h: rows[:, k] for k, h in enumerate(header)}, mass, "csv")


def _plain(p, data, mass, code):
    if "x" not in data or "rho" not in data:
        _fail(p, "needs at least columns 'x' and 'rho' (and 'm', 'vx', 'u' or 'p')")
    x = _coordinates(p, "x", data["x"])
    n = x.shape[0]

    def column(k):
        arr = np.asarray(data[k])
        if arr.shape != (n,):
            _fail(p, f"column {k!r} has shape {arr.shape} but 'x' has {n} entries")
        return _real(p, f"column {k!r}", arr).astype(float)

    if x.shape[1] == 1:
        x = np.stack([x[:, 0]] + [column(c) for c in ("y", "z") if c in data], axis=1)
    dim = _dimension(p, data["dim"], x) if "dim" in data else x.shape[1]
    if "v" in data:
        v = _coordinates(p, "v", data["v"], n)
    elif "vx" not in data:  # a file of gas at rest says so: a missing column is not read as zeros
        _fail(p, "has no velocities (a column 'vx', or 'v' of shape (N, dim))")
    else:
        v = np.stack([column(c) if c in data else np.zeros(n) for c in ("vx", "vy", "vz")[: x.shape[1]]], axis=1)
    if "m" in data:
        m = column("m")
    elif mass is not None:
        m = np.full(n, float(mass))
    else:
        _fail(p, "has no masses ('m'): give --mass")
    get = lambda k: column(k) if k in data else None
    t = data.get("time")
    g = data.get("gamma")
    return Snapshot(path=str(p), code=code, x=x[:, :dim], v=v[:, :dim], m=m, rho=get("rho"), u=get("u"), P=get("p"),
                    h=get("h"), time=None if t is None else float(_scalar(t, p, "'time'")),
                    gamma=None if g is None else float(_scalar(g, p, "'gamma'")), dim=dim)


def _read_phantom(p, mass):
    try:
        import sarracen
    except ImportError:
        _fail(p, "is not HDF5, npz or csv; Phantom dumps need the optional 'sarracen' package "
                 "(pip install 'sphverify[phantom]')")
    sdf = sarracen.read_phantom(str(p))
    if isinstance(sdf, (list, tuple)):
        sdf = sdf[0]
    params = getattr(sdf, "params", {})
    extra = {}
    if "itype" in sdf.columns:  # gas only: Phantom's boundary particles (itype 3) are the walls
        gas = sdf["itype"].to_numpy() == 1
        if "x" in sdf.columns and not gas.all():  # the tube's ends: the walls' outermost particles
            x_all = sdf["x"].to_numpy(float)
            x_wall = x_all[~gas]
            span = float(np.ptp(x_all)) or 1.0  # the walls are lattice planes (close-packed: staggered by ~1e-7)
            xs = np.unique(np.round((x_wall - x_all.min()) / span, 6)) * span + x_all.min()
            da, db = (float(xs[1] - xs[0]), float(xs[-1] - xs[-2])) if xs.size > 1 else (0.0, 0.0)
            extra["tube_ends"] = (float(xs[0]) - 0.5 * da, float(xs[-1]) + 0.5 * db, da, db)
        sdf = sdf[gas]
        if len(sdf) == 0:
            _fail(p, "holds no gas particles (itype 1)")
    cols = [c for c in ("x", "y", "z") if c in sdf.columns]
    x = sdf[cols].to_numpy(float)
    v = sdf[[c for c in ("vx", "vy", "vz") if c in sdf.columns]].to_numpy(float)
    column = next((c for c in ("m", "mass") if c in sdf.columns), None)
    if column is not None:  # sarracen gives the per-type mass as a column
        m = sdf[column].to_numpy(float)
    else:
        m = np.full(len(sdf), float(params.get("massoftype", params.get("mass", mass or np.nan))))
    h = sdf["h"].to_numpy(float) * 2.0 if "h" in sdf.columns else None
    if "rho" in sdf.columns:
        rho = sdf["rho"].to_numpy(float)
    else:
        hfact = float(params.get("hfact", 1.2))
        rho = m * (hfact / (h / 2.0)) ** len(cols)
    u = sdf["u"].to_numpy(float) if "u" in sdf.columns else None
    return Snapshot(path=str(p), code="Phantom", x=x, v=v, m=m, rho=rho, u=u, h=h, extra=extra,
                    time=float(params["time"]) if "time" in params else None,
                    gamma=float(params["gamma"]) if "gamma" in params else None, dim=len(cols))


def _validate(s: Snapshot):
    n = s.x.shape[0]
    if n == 0:
        _fail(s.path, "holds zero gas particles")
    arrays = {"velocities": s.v, "masses": s.m, "densities": s.rho, "internal energies": s.u,
              "pressures": s.P, "smoothing lengths": s.h}
    if s.rho is None:
        _fail(s.path, "holds no densities")
    if s.x.ndim != 2 or s.v.shape != s.x.shape:
        _fail(s.path, f"velocities have shape {s.v.shape} but coordinates {s.x.shape}")
    for name, a in arrays.items():
        if a is None:
            continue
        if a.ndim != (2 if name == "velocities" else 1):
            _fail(s.path, f"{name} have shape {a.shape}, expected one value per particle")
        if a.shape[0] != n:
            _fail(s.path, f"{name} have {a.shape[0]} entries but there are {n} particles")
        if not np.all(np.isfinite(a)):
            _fail(s.path, f"{name} contain NaN or infinite values")
    if not np.all(np.isfinite(s.x)):
        _fail(s.path, "coordinates contain NaN or infinite values")
    if np.any(s.m <= 0):
        _fail(s.path, "has zero or negative masses")
    if np.any(s.rho <= 0):
        _fail(s.path, "has zero or negative densities")
    if s.h is not None and np.any(s.h <= 0):
        _fail(s.path, "has zero or negative smoothing lengths")
    if s.u is not None and np.any(s.u < 0):
        _fail(s.path, "has negative internal energies")
    if s.P is not None and np.any(s.P < 0):
        _fail(s.path, "has negative pressures")
    if s.time is not None and not np.isfinite(s.time):
        _fail(s.path, "has a non-finite time")


def snapshot_of_state(state, domain, *, gamma, code="sphverify", setup=None, path="final state") -> Snapshot:
    """A run's particle state (the reference's :class:`~reference.simulation.State` or an
    adapter's) as the :class:`Snapshot` that reading its snapshot file gives (the box and
    boundaries of ``domain``; ``setup``, the scene it records): the suite judges a run
    through it as ``check`` judges the file (``tests/test_problems.py`` holds the two
    equal)."""
    x = np.asarray(state.x, float)
    n, dim = x.shape
    ids = getattr(state, "ids", None)
    extra = {"A": np.asarray(state.A, float)} if getattr(state, "A", None) is not None else {}
    return Snapshot(path=path, code=code, x=x, v=np.asarray(state.v, float), m=np.asarray(state.m, float),
                    rho=np.asarray(state.rho, float), u=np.asarray(state.u, float), P=np.asarray(state.P, float),
                    h=np.asarray(state.h, float), ids=np.arange(1, n + 1) if ids is None else np.asarray(ids),
                    time=float(state.t), gamma=float(gamma), dim=dim, box=np.asarray(domain.length, float)[:dim],
                    box_lower=np.asarray(domain.lower, float)[:dim],
                    periodic=all(b == "periodic" for b in domain.boundary), extra=extra, setup=setup)
