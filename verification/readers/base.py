"""What every reader makes: the :class:`Snapshot` (gas particles of one output, in the
file's units and our ``h`` convention), the :class:`SnapshotError` every bad file raises
(naming the file), the checks every reader applies to what it reads (real numbers,
one value per particle, finite, positive where physics says so), the registry of formats
(:class:`Format`, :data:`FORMATS`), and :func:`snapshot_of_state`, a run's particle state
as the snapshot its file would give.

The format modules (``swift``, ``gadget``, ``gadget_binary``, ``pysph``, ``phantom``, ``plain``) import this
module and nothing else of the package; :mod:`verification.readers` imports them all and
dispatches a file to the first format that claims it.
"""
from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Snapshot", "SnapshotError", "Format", "FORMATS", "register_format", "snapshot_of_state",
           "fail", "text", "real", "scalar", "exact_fraction", "adiabatic_index", "coordinates", "dimension",
           "box_size", "infer_dim", "validate", "HDF5_MAGIC", "sibling_pieces", "refuse_cosmological",
           "filled_box_periodic"]

HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"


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


def fail(path, msg):
    raise SnapshotError(f"{path}: {msg}")


def text(value):
    if value is None:
        return None
    return value.decode() if isinstance(value, bytes) else str(value)


def real(path, what, a, kinds="iuf"):
    """``a`` itself when it holds real numbers (integers or floats; ``kinds`` as numpy's
    dtype kinds), else refused: booleans, complex numbers, strings and records are never
    cast to float."""
    if a.dtype.kind not in kinds:
        fail(path, f"{what} holds {a.dtype} values, not real numbers")
    return a


def scalar(v, path, what):
    """The single value of an attribute (SWIFT writes scalars as arrays of one): an
    attribute of several values, or of none, is refused, never read as its first."""
    a = np.ravel(np.asarray(v))
    if a.size != 1:
        fail(path, f"{what} holds {a.size} values, expected one")
    return a[0].item()


@dataclass(frozen=True)
class Format:
    """A file format a reader reads: its ``name`` (the one the docs give), whether it
    ``claims`` a file (from its path and first bytes), ``read(path, mass=None,
    h_factor=None)``, and its ``order``: formats are asked from the lowest, so that the
    most specific claims a file first (PySPH's HDF5 before SWIFT's, SWIFT's before any
    file in GADGET's layout, Phantom's binary dumps last)."""

    name: str
    claims: Callable[[Path, bytes], bool]
    read: Callable[..., "Snapshot"]
    order: int


FORMATS: list[Format] = []


def register_format(fmt: Format) -> Format:
    """Add a format (a reader module calls it once, at import)."""
    if any(f.name == fmt.name for f in FORMATS):
        raise TypeError(f"the format {fmt.name!r} is registered twice")
    FORMATS.append(fmt)
    FORMATS.sort(key=lambda f: f.order)
    return fmt


def exact_fraction(value, path, what) -> float:
    """A float32 attribute that is a rounded simple fraction (5/3 stored as 1.6666666)
    becomes that fraction in double precision; other values are kept as they are."""
    a = np.ravel(np.asarray(value))
    v = float(scalar(a, path, what))
    if a.dtype == np.float32:
        from fractions import Fraction
        f = Fraction(v).limit_denominator(12)
        if np.float32(float(f)) == a[0]:
            return float(f)
    return v


def adiabatic_index(value, path, what) -> float:
    """A file's adiabatic index (:func:`exact_fraction`), refused unless a number above 1."""
    gamma = exact_fraction(value, path, what)
    if not (np.isfinite(gamma) and gamma > 1.0):
        fail(path, f"{what} is {gamma}: it must be a number above 1")
    return gamma


def coordinates(p, name, a, n=None):
    """A per-particle vector dataset as an (N, k) float array: a 0-d (scalar) dataset, or one
    whose row count differs from the coordinates', is a bad file, not something to reshape."""
    a = np.asarray(a)
    if a.ndim == 0:
        fail(p, f"{name} is a single number, not an array of particles")
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or (n is not None and a.shape[0] != n) or a.shape[1] == 0:
        want = f"({n}, dim)" if n is not None else "(N, dim)"
        fail(p, f"{name} has shape {a.shape}, expected {want}")
    a = real(p, name, a).astype(float)
    if not np.all(np.isfinite(a)):  # every column: a dimension the file does not use is no excuse
        fail(p, f"{name} contain NaN or infinite values")
    return a


def dimension(p, value, x):
    a = np.ravel(np.asarray(value))
    if a.size != 1 or not np.issubdtype(a.dtype, np.number) or a[0] not in (1, 2, 3):
        fail(p, f"Header Dimension is {a.tolist()}: it must be 1, 2 or 3")
    dim = int(a[0])
    if x.shape[1] < dim:
        fail(p, f"Header Dimension is {dim} but the coordinates have {x.shape[1]} columns")
    return dim


def box_size(p, value, dim):
    a = np.asarray(value, float).ravel()
    if a.size not in (1, 3, dim):
        fail(p, f"Header BoxSize has {a.size} entries, expected 1 or 3")
    box = np.broadcast_to(a, (3,))[:dim].copy() if a.size in (1, 3) else a.copy()
    if not (np.all(np.isfinite(box)) and np.all(box > 0)):
        fail(p, f"Header BoxSize is {a.tolist()}: every side must be a positive finite length")
    return box


def sibling_pieces(p, n: int, what: str, suffixes=("",)) -> list:
    """The ``n`` files of a snapshot written in pieces, ``NAME.0`` .. ``NAME.{n-1}`` (each
    ending in one of ``suffixes``, ``p``'s own), beside ``p``, in order: ``p`` not so named,
    or a piece missing, is refused (a piece alone holds only part of the gas). ``what``
    names the header field that gave ``n``."""
    ends = "|".join(re.escape(s) for s in suffixes)
    match = re.fullmatch(rf"(.*)\.(\d+)({ends})", Path(p).name)
    if match is None:
        fail(p, f"is one of the {n} files of a snapshot ({what}) but is not named NAME.K{suffixes[0]}: "
                "the others cannot be found")
    pieces = [Path(p).with_name(f"{match.group(1)}.{k}{match.group(3)}") for k in range(n)]
    missing = [q.name for q in pieces if not q.is_file()]
    if missing:
        fail(p, f"is one of the {n} files of a snapshot, and {', '.join(missing[:3])}"
                f"{' ...' if len(missing) > 3 else ''} {'is' if len(missing) == 1 else 'are'} not beside it: "
                "a piece holds only part of the gas")
    return pieces


def refuse_cosmological(p, why: str):
    """Refuse a cosmological run's snapshot (``why``: what in the file says it is one): its
    ``Time`` is the scale factor and its coordinates and velocities are comoving, so an
    exact solution at ``t = Time`` and the totals of a conservation check would be judged
    on the wrong quantities."""
    fail(p, f"is from a cosmological run ({why}): its Time is a scale factor and its coordinates are comoving; "
            "the exact solutions and conservation checks are for non-cosmological runs")


def filled_box_periodic(box, x, dim):
    """True where the particles fill ``[0, BoxSize]`` (GADGET's and GIZMO's files, HDF5 or
    binary, do not record periodicity, a compile-time option; their hydro tests run in
    periodic boxes: ``sphverify check --open`` says otherwise), None (unknown) otherwise."""
    if box is not None and np.all(box > 0) and np.all(x[:, :dim] >= 0) and np.all(x[:, :dim] <= box):
        return True
    return None


def infer_dim(x):
    """Dimension from the coordinates: columns after the first that vary."""
    if x.shape[1] == 1:
        return 1
    spread = np.ptp(x, axis=0) if x.shape[0] else np.zeros(x.shape[1])
    d = 1
    for k in range(1, x.shape[1]):
        if spread[k] > 0:
            d = k + 1
    return d


def validate(s: Snapshot):
    n = s.x.shape[0]
    if n == 0:
        fail(s.path, "holds zero gas particles")
    arrays = {"velocities": s.v, "masses": s.m, "densities": s.rho, "internal energies": s.u,
              "pressures": s.P, "smoothing lengths": s.h}
    if s.rho is None:
        fail(s.path, "holds no densities")
    if s.x.ndim != 2 or s.v.shape != s.x.shape:
        fail(s.path, f"velocities have shape {s.v.shape} but coordinates {s.x.shape}")
    for name, a in arrays.items():
        if a is None:
            continue
        if a.ndim != (2 if name == "velocities" else 1):
            fail(s.path, f"{name} have shape {a.shape}, expected one value per particle")
        if a.shape[0] != n:
            fail(s.path, f"{name} have {a.shape[0]} entries but there are {n} particles")
        if not np.all(np.isfinite(a)):
            fail(s.path, f"{name} contain NaN or infinite values")
    if not np.all(np.isfinite(s.x)):
        fail(s.path, "coordinates contain NaN or infinite values")
    if np.any(s.m <= 0):
        fail(s.path, "has zero or negative masses")
    if np.any(s.rho <= 0):
        fail(s.path, "has zero or negative densities")
    if s.h is not None and np.any(s.h <= 0):
        fail(s.path, "has zero or negative smoothing lengths")
    if s.u is not None and np.any(s.u < 0):
        fail(s.path, "has negative internal energies")
    if s.P is not None and np.any(s.P < 0):
        fail(s.path, "has negative pressures")
    if s.time is not None and not np.isfinite(s.time):
        fail(s.path, "has a non-finite time")


def snapshot_of_state(state, domain, *, gamma, code="sphverify", setup=None, path="final state") -> Snapshot:
    """A run's particle state (the reference's :class:`~reference.simulation.State` or an
    adapter's) as the :class:`Snapshot` that reading its snapshot file gives (the box and
    boundaries of ``domain``; ``setup``, the scene it records): the suite judges a run
    through it as ``check`` judges the file (``tests/problems/test_problems.py`` holds the two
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
