"""HDF5 snapshots in SWIFT's layout, and the per-step conservation record.

Layout (what SWIFT writes, so that ``swiftsimio.load`` and :mod:`verification.readers`
read it): ``Header`` attributes ``BoxSize`` (3-vector), ``Time``, ``Dimension``,
``NumPart_ThisFile``/``NumPart_Total``, ``MassTable``, ``Scale-factor`` (1), ``Redshift``
(0), ``Code``; ``PartType0`` (alias ``GasParticles``) datasets ``Coordinates`` and
``Velocities`` (N x 3, zeros in unused dimensions), ``Masses``, ``Densities``,
``InternalEnergies``, ``Entropies``, ``Pressures``, ``SmoothingLengths``,
``ViscosityParameters``, ``ParticleIDs``, each with SWIFT's unit metadata (``U_M
exponent`` ... ``a-scale exponent``, ``Conversion factor to CGS``, ``Expression for
physical CGS units``, ``Description``); groups ``Units``/``InternalCodeUnits`` (all 1:
the values are in the scene's code units), ``Cosmology`` (``Cosmological run`` 0),
``Policy``, ``Code``; ``HydroScheme`` with ``Adiabatic index``, ``Kernel function``,
``Kernel gamma`` and ``h convention``.

Smoothing lengths are stored in SWIFT's convention (twice the kernel's standard
deviation, Dehnen & Aly 2012): the support radius, sphverify's ``h``, is ``Kernel gamma``
times ``SmoothingLengths``, so swiftsimio's projections use the right kernel size.
``Parameters`` holds the scene and solver configuration (JSON) and SWIFT's
``InitialConditions:periodic``. Our extensions: ``Header`` ``BoxLower`` (the domain's lower
corner), ``Boundary`` (per dimension), ``RunID`` (one per run), and the group
``RestartState`` (the integrator's full state, for a bit-for-bit ``--resume``). Files are
written to a temporary name and renamed, so a reader never sees a partial file.
"""
from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import asdict
from pathlib import Path

import h5py
import numpy as np

from . import __version__
from .simulation import State

__all__ = ["SnapshotWriter", "write_snapshot", "write_conserved", "publish"]


def _pad3(a):
    a = np.asarray(a, dtype=float)
    out = np.zeros((a.shape[0], 3))
    out[:, : a.shape[1]] = a
    return out


# Per-dataset unit metadata as SWIFT writes it (and swiftsimio reads it): exponents of
# U_M, U_L, U_t, U_I, U_T, the scale-factor exponent, and a description. Entropies and
# pressures depend on gamma.
_UNIT_NAMES = ("U_M", "U_L", "U_t", "U_I", "U_T")
_CGS = {"U_M": "g", "U_L": "cm", "U_t": "s", "U_I": "A", "U_T": "K"}


def _field_units(gamma):
    return {
        "Coordinates": ((0, 1, 0, 0, 0), 1, "Co-moving positions of the particles"),
        "Velocities": ((0, 1, -1, 0, 0), 0, "Peculiar velocities of the particles"),
        "Masses": ((1, 0, 0, 0, 0), 0, "Masses of the particles"),
        "Densities": ((1, -3, 0, 0, 0), -3, "Co-moving mass densities of the particles"),
        "InternalEnergies": ((0, 2, -2, 0, 0), -2, "Co-moving thermal energies per unit mass of the particles"),
        "Entropies": ((1 - gamma, 3 * gamma - 1, -2, 0, 0), 0,
                      "Co-moving entropies per unit mass of the particles (A = P / rho^gamma)"),
        "Pressures": ((1, -1, -2, 0, 0), -3 * gamma, "Co-moving pressures of the particles"),
        "SmoothingLengths": ((0, 1, 0, 0, 0), 1, "Co-moving smoothing lengths of the particles in SWIFT's "
                             "convention: the kernel's support radius is 'Kernel gamma' times this"),
        "ParticleIDs": ((0, 0, 0, 0, 0), 0, "Unique IDs of the particles"),
        "ViscosityParameters": ((0, 0, 0, 0, 0), 0, "Artificial viscosity coefficient (alpha) of the particles"),
    }


def _unit_attributes(dataset, exponents, a_exponent, description):
    def fmt(e):
        return f"{e:.4g}"
    parts = [f"a^{fmt(a_exponent)}" if a_exponent not in (0, 1) else ("a" if a_exponent == 1 else "")]
    cgs = []
    for name, e in zip(_UNIT_NAMES, exponents):
        if e:
            parts.append(name if e == 1 else f"{name}^{fmt(e)}")
            cgs.append(_CGS[name] if e == 1 else f"{_CGS[name]}^{fmt(e)}")
    expression = " ".join(p for p in parts if p)
    expression = f"{expression}  [ {' '.join(cgs)} ]" if cgs else "[ - ] "
    at = dataset.attrs
    for name, e in zip(_UNIT_NAMES, exponents):
        at[f"{name} exponent"] = np.array([e], dtype=np.float32)
    at["a-scale exponent"] = np.array([a_exponent], dtype=np.float32)
    at["h-scale exponent"] = np.array([0.0], dtype=np.float32)
    at["Conversion factor to CGS (not including cosmological corrections)"] = np.array([1.0])
    at["Conversion factor to physical CGS (including cosmological corrections)"] = np.array([1.0])
    at["Expression for physical CGS units"] = expression.encode()
    at["Description"] = description.encode()
    at["Lossy compression filter"] = b"None"
    at["Value stored as physical"] = np.array([0], dtype=np.uint8)  # as SWIFT writes it (a = 1: the same)
    at["Property can be converted to comoving"] = np.array([1], dtype=np.uint8)


def write_snapshot(path, state: State, domain, *, gamma, kernel, params: dict | None = None,
                   run_id: str | None = None, restart: dict | None = None):
    """One snapshot. ``run_id`` marks every file of one run (so a series mixing runs is
    refused); ``restart`` (:meth:`Simulation.restart_arrays` and the conservation
    record) is kept in the group ``RestartState`` for a bit-for-bit ``--resume``."""
    path = Path(path)
    n = state.n
    box = np.ones(3)
    box[: state.dim] = domain.length
    lower = np.zeros(3)
    lower[: state.dim] = domain.lower
    # built in memory and written with one plain write: a full disk or a file-size limit
    # is then an OSError naming the file, never an HDF5 error midway through a file
    with h5py.File(f"{path.name}.{id(state)}", "w", driver="core", backing_store=False) as f:
        hd = f.create_group("Header")
        hd.attrs["BoxSize"] = box
        hd.attrs["BoxLower"] = lower
        hd.attrs["Boundary"] = np.array([b.encode() for b in domain.boundary])
        hd.attrs["Time"] = np.array([state.t])
        hd.attrs["Dimension"] = np.array([state.dim], dtype=np.int32)
        counts = np.zeros(6, dtype=np.uint64)
        counts[0] = n
        hd.attrs["NumPart_ThisFile"] = counts
        hd.attrs["NumPart_Total"] = counts
        hd.attrs["NumPart_Total_HighWord"] = np.zeros(6, dtype=np.uint64)
        hd.attrs["MassTable"] = np.zeros(6)
        hd.attrs["NumFilesPerSnapshot"] = np.array([1], dtype=np.int32)
        hd.attrs["Code"] = b"sphverify"
        hd.attrs["RunName"] = b"sphverify reference run"
        hd.attrs["Scale-factor"] = np.array([1.0])
        hd.attrs["Redshift"] = np.array([0.0])
        hd.attrs["NumPartTypes"] = np.array([6], dtype=np.int32)
        hd.attrs["OutputType"] = b"FullVolume"
        hd.attrs["ThisFile"] = np.array([0], dtype=np.int32)
        hd.attrs["Shift"] = np.zeros(3)
        if run_id is not None:
            hd.attrs["RunID"] = run_id.encode()
        g = f.create_group("PartType0")
        units = _field_units(gamma)
        h_swift = np.asarray(state.h, dtype=float) / kernel.swift_gamma
        for name, arr in (("Coordinates", _pad3(state.x)), ("Velocities", _pad3(state.v)),
                          ("Masses", state.m), ("Densities", state.rho), ("InternalEnergies", state.u),
                          ("Entropies", state.A), ("Pressures", state.P), ("SmoothingLengths", h_swift),
                          ("ViscosityParameters", state.alpha),
                          ("ParticleIDs", np.asarray(state.ids, dtype=np.uint64))):
            ds = g.create_dataset(name, data=arr if name == "ParticleIDs" else np.asarray(arr, dtype=float))
            _unit_attributes(ds, *units[name])
        f["GasParticles"] = h5py.SoftLink("/PartType0")  # SWIFT's named alias of the gas group
        hs = f.create_group("HydroScheme")
        hs.attrs["Adiabatic index"] = np.array([gamma])
        hs.attrs["Kernel function"] = kernel.name.encode()
        hs.attrs["Kernel gamma"] = np.array([kernel.swift_gamma])
        hs.attrs["h convention"] = (b"SWIFT (Dehnen & Aly 2012): SmoothingLengths are twice the kernel's standard "
                                    b"deviation; support radius = Kernel gamma x SmoothingLengths")
        hs.attrs["Dimension"] = np.array([state.dim], dtype=np.int32)
        hs.attrs["Scheme"] = b"sphverify reference: grad-h SPH (Springel & Hernquist 2002)"
        pg = f.create_group("Parameters")
        for k, v in (params or {}).items():
            pg.attrs[k] = json.dumps(v, default=str)
        pg.attrs["InitialConditions:periodic"] = b"1" if all(b == "periodic" for b in domain.boundary) else b"0"
        for group in ("Units", "InternalCodeUnits"):
            un = f.create_group(group)
            for k in ("Unit length in cgs (U_L)", "Unit mass in cgs (U_M)", "Unit time in cgs (U_t)",
                      "Unit current in cgs (U_I)", "Unit temperature in cgs (U_T)"):
                un.attrs[k] = np.array([1.0])
        cosmo = f.create_group("Cosmology")
        cosmo.attrs["Cosmological run"] = np.array([0], dtype=np.int32)
        cosmo.attrs["Scale-factor"] = np.array([1.0])
        cosmo.attrs["Redshift"] = np.array([0.0])
        policy = f.create_group("Policy")
        for k in ("hydro",):
            policy.attrs[k] = np.array([1], dtype=np.int32)
        for k in ("cosmological integration", "self gravity", "external gravity", "cooling", "star formation"):
            policy.attrs[k] = np.array([0], dtype=np.int32)
        code = f.create_group("Code")
        code.attrs["Code"] = b"sphverify"
        code.attrs["Code Version"] = __version__.encode()
        if restart:
            rg = f.create_group("RestartState")
            for k, v in restart.items():
                rg.create_dataset(k, data=v)
        f.flush()
        image = f.id.get_file_image()
    publish(path, image)
    return path


def publish(path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary sibling and a rename, so a reader
    never sees a partial file. A write that fails (a full disk, a file-size limit, a
    read-only folder) leaves no temporary file behind and raises an :class:`OSError`
    whose ``filename`` is ``path``."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except OSError as exc:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise OSError(exc.errno, f"cannot write ({exc.strerror or exc})", str(path)) from None


def run_params(scene, config) -> dict:
    """The parameters stored with every snapshot (and checked when a run is resumed)."""
    return {"scene": scene.name, **{f"scene.{k}": v for k, v in scene.params().items()},
            **{f"config.{k}": v for k, v in asdict(config).items()}}


class SnapshotWriter:
    """Callable that writes ``snapshot_NNNN.hdf5`` files into ``out_dir`` in order, and
    with each one the conservation record so far (``conserved.csv``), so a run that is
    killed keeps both up to its last snapshot. ``prefix`` holds the record of the run
    being resumed."""

    def __init__(self, out_dir, scene, config, sim, count=0, prefix=None, run_id=None):
        import uuid

        self.out_dir = Path(out_dir)
        self.count = count
        self.sim = sim
        self.prefix = prefix
        self.params = run_params(scene, config)
        self.run_id = run_id or uuid.uuid4().hex

    def __call__(self, state):
        path = self.out_dir / f"snapshot_{self.count:04d}.hdf5"
        record = getattr(self.sim, "record", None)
        merged = None if record is None else self.merged(record)
        restart = None
        if state is self.sim.state:  # (a stopped run's last good state is a copy: no restart data)
            restart = self.sim.restart_arrays()
            if merged is not None:
                restart.update({f"record/{k}": np.asarray(v) for k, v in merged.items()})
        write_snapshot(path, state, self.sim.domain, gamma=self.sim.gamma, kernel=self.sim.kernel,
                       params=self.params, run_id=self.run_id, restart=restart)
        self.count += 1
        if merged is not None:
            write_conserved(self.out_dir / "conserved.csv", merged)
        return path

    def merged(self, record):
        """The resumed run's earlier rows followed by this run's (its first row, the
        restart state, is the last earlier row again and is dropped)."""
        if not self.prefix:
            return record
        out = {}
        for k in record:
            new = list(record[k])[1:]
            if k == "step":
                new = [int(v) + int(self.prefix["step"][-1]) for v in new]
            out[k] = list(self.prefix[k]) + new
        return out


def read_conserved(path) -> dict:
    with open(path) as fh:
        rows = list(csv.reader(fh))
    keys = rows[0]
    return {k: [float(r[i]) for r in rows[1:]] for i, k in enumerate(keys)}


def load_state(path, n_dim):
    """x, v, m, h, A, u, alpha, ids, time, run id and (when saved) the restart arrays and
    conservation record of one of our own snapshots."""
    with h5py.File(path, "r") as f:
        g = f["PartType0"]
        out = {"x": g["Coordinates"][:, :n_dim], "v": g["Velocities"][:, :n_dim], "m": g["Masses"][...],
               "h": g["SmoothingLengths"][...] * float(f["HydroScheme"].attrs.get("Kernel gamma", [1.0])[0]),
               "A": g["Entropies"][...], "u": g["InternalEnergies"][...],
               "alpha": g["ViscosityParameters"][...], "ids": g["ParticleIDs"][...],
               "time": float(f["Header"].attrs["Time"][0]),
               "run_id": _text(f["Header"].attrs.get("RunID")),
               "params": {k: json.loads(v) for k, v in f["Parameters"].attrs.items() if ":" not in k}}
        restart, record = {}, {}
        if "RestartState" in f:
            def visit(name, obj):
                if isinstance(obj, h5py.Dataset):
                    (record if name.startswith("record/") else restart)[name] = obj[()]
            f["RestartState"].visititems(visit)
        out["restart"] = restart if restart and _restart_consistent(restart, out["x"].shape) else None
        out["record"] = {k.split("/", 1)[1]: list(v) for k, v in record.items()} or None
        if out["record"] is not None and len({len(v) for v in out["record"].values()}) != 1:
            out["record"] = None  # a damaged record: the resumed run keeps its own from here
    return out


def _restart_consistent(restart, shape) -> bool:
    """The restart arrays belong to these particles (a damaged or foreign group is ignored:
    the run then resumes from the particles, not bit for bit)."""
    n, dim = shape
    try:
        if restart["state/x"].shape[0] != n or restart["state/x"].shape[1] != dim:
            return False
        for k, v in restart.items():
            if k.startswith(("state/", "derivs/")) and np.ndim(v) >= 1 and np.shape(v)[0] != n:
                return False
            if np.issubdtype(np.asarray(v).dtype, np.floating) and not np.all(np.isfinite(v)):
                return False
        return all(f"derivs/{k}" in restart for k in ("a", "du_dt", "dA_dt", "du_dt_visc", "v_sig"))
    except (KeyError, IndexError, TypeError):
        return False


def _text(value):
    if value is None:
        return None
    return value.decode() if isinstance(value, bytes) else str(value)


def write_conserved(path, record: dict):
    """The per-step record as CSV (atomic): step, t, dt, mass, momentum, angular
    momentum, kinetic, thermal and total energy."""
    path = Path(path)
    keys = list(record)
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(keys)
    cols = [np.asarray(record[k]) for k in keys]
    for row in zip(*cols):
        w.writerow([repr(int(v)) if k == "step" else repr(float(v)) for k, v in zip(keys, row)])
    publish(path, buf.getvalue().encode())
    return path
