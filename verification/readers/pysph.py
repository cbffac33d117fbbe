"""PySPH's outputs: ``.npz`` (version 2: ``particles`` and ``solver_data`` as pickled
dicts of numpy arrays) and ``.hdf5`` (``particles/<array>/arrays/<prop>``, ``solver_data``
attributes). The pickles are read by a restricted unpickler that admits only numpy
arrays, dtypes and plain containers, within bounds on its work: nothing in a file is
executed, and a pickle "bomb" is refused before it costs memory. Only the real particles
(``tag == 0``) of the fluid array are kept. PySPH's ``h`` is converted by ``--h-factor``
(default 2, its cubic spline's support over h).
"""
from __future__ import annotations

import io
import os
import pickle
import zipfile

import numpy as np

from verification.readers.base import (HDF5_MAGIC, Format, Snapshot, SnapshotError, coordinates, fail, infer_dim,
                                       real, register_format)

__all__ = ["read_npz", "read_hdf5", "MAX_PICKLE_OPCODES", "MAX_PICKLE_ENTRIES", "MAX_PICKLE_DEPTH"]

# -- restricted unpickling ----------------------------------------------------------------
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


def _pysph_arrays(p, arrays, mass, h_factor, t, code):
    """Real fluid particles of a PySPH particle-array dict."""
    if not arrays:
        fail(p, "holds no particle arrays")
    name = "fluid" if "fluid" in arrays else sorted(arrays)[0]
    a = arrays[name]
    for key in ("x", "rho", "u"):  # u: the x velocity (without it the gas would be read as at rest)
        if key not in a:
            fail(p, f"PySPH array {name!r} has no {key!r} property")
    x0 = np.asarray(a["x"])
    if x0.ndim != 1:
        fail(p, f"PySPH array {name!r}: property 'x' has shape {x0.shape}, expected one value per particle")
    n = x0.shape[0]

    def column(k):
        """Property ``k`` checked to be one number per particle (None if absent)."""
        if k not in a:
            return None
        arr = np.asarray(a[k])
        if arr.ndim != 1 or arr.shape[0] != n:
            fail(p, f"PySPH array {name!r}: property {k!r} has shape {arr.shape} but 'x' has {n} entries")
        return real(p, f"PySPH array {name!r}: property {k!r}", arr, "iuf" if k != "tag" else "iufb")

    tag = column("tag")
    keep = np.ones(n, bool) if tag is None else tag == 0

    def get(k):
        arr = column(k)
        return None if arr is None else arr.astype(float)[keep]

    zeros = np.zeros(int(keep.sum()))
    x = np.stack([zeros if c not in a else get(c) for c in ("x", "y", "z")], axis=1)
    vel = np.stack([zeros if c not in a else get(c) for c in ("u", "v", "w")], axis=1)
    for what, arr in (("positions", x), ("velocities", vel)):  # before the unused dimensions are dropped
        coordinates(p, f"PySPH array {name!r}: {what}", arr)
    dim = infer_dim(x)
    if "m" in a and np.asarray(a["m"]).size:
        m = get("m")
    elif mass is not None:
        m = np.full(int(keep.sum()), float(mass))
    else:
        fail(p, "the PySPH scheme that wrote this file stored no masses ('m'): give --mass")
    h = get("h")
    factor = 2.0 if h_factor is None else float(h_factor)
    cs = get("cs")
    return Snapshot(path=str(p), code=code, x=x[:, :dim], v=vel[:, :dim], m=m, rho=get("rho"), u=get("e"),
                    P=get("p"), h=None if h is None else h * factor, ids=_particle_ids(column("gid"), keep),
                    time=t, dim=dim, periodic=None, kernel=None, extra={} if cs is None else {"c": cs})


_UNSET_GID = 2**32 - 1  # PySPH's default global id (UINT_MAX): set only by a parallel run


def _particle_ids(gid, keep):
    """The kept particles' IDs: PySPH's global ids ``gid`` where a parallel run set them,
    else none (a serial run leaves every ``gid`` at UINT_MAX; ``pid`` is the processor's
    rank and ``tag`` local/remote/ghost, neither an ID)."""
    if gid is None:
        return None
    gid = np.asarray(gid)[keep]
    return gid if np.any(gid != _UNSET_GID) else None


def read_hdf5(p, mass=None, h_factor=None) -> Snapshot:
    import h5py

    with h5py.File(p, "r") as f:
        arrays = {}
        for name, grp in f["particles"].items():
            props = {}
            for prop, ds in grp["arrays"].items():
                if ds.attrs.get("stored", True):
                    props[prop] = np.asarray(ds[...])
            arrays[name] = props
        t = f["solver_data"].attrs.get("t")
        return _pysph_arrays(p, arrays, mass, h_factor, None if t is None else float(t), "PySPH")


def read_npz(p, mass=None, h_factor=None) -> Snapshot:
    try:
        with zipfile.ZipFile(p) as z:
            particles = _decode_keys(_load_object_member(_read_member(z, "particles.npy")))
            solver = _decode_keys(_load_object_member(_read_member(z, "solver_data.npy"))) \
                if "solver_data.npy" in z.namelist() or "solver_data" in z.namelist() else {}
    except _Refused as exc:
        fail(p, str(exc))
    if not isinstance(particles, dict):
        fail(p, "PySPH 'particles' entry is not a dict")
    arrays = {k: v.get("arrays", {}) for k, v in particles.items() if isinstance(v, dict)}
    t = solver.get("t") if isinstance(solver, dict) else None
    return _pysph_arrays(p, arrays, mass, h_factor, None if t is None else float(t), "PySPH")


def _claims_hdf5(p, head) -> bool:
    if not head.startswith(HDF5_MAGIC):
        return False
    import h5py

    with h5py.File(p, "r") as f:
        return "particles" in f and "solver_data" in f


def _claims_npz(p, head) -> bool:
    if not head.startswith(b"PK"):
        return False
    with zipfile.ZipFile(p) as z:
        names = [n[:-4] if n.endswith(".npy") else n for n in z.namelist()]
    return "particles" in names and "version" in names


HDF5 = register_format(Format("PySPH HDF5", _claims_hdf5, read_hdf5, order=10))
NPZ = register_format(Format("PySPH npz", _claims_npz, read_npz, order=30))
