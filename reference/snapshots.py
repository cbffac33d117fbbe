"""HDF5 snapshots in the SWIFT/GADGET layout, and the per-step conservation record.

Layout (what SWIFT writes, so SWIFT tools and :mod:`verification.snapshots` read it):
``Header`` attributes ``BoxSize`` (3-vector), ``Time``, ``Dimension``,
``NumPart_ThisFile``/``NumPart_Total`` (6 types), ``MassTable``, ``Code``; ``PartType0``
datasets ``Coordinates`` and ``Velocities`` (always N x 3, zeros in unused dimensions),
``Masses``, ``Densities``, ``InternalEnergies``, ``Entropies``, ``Pressures``,
``SmoothingLengths``, ``ParticleIDs``; ``HydroScheme`` attributes ``Adiabatic index``,
``Kernel function``, ``Kernel gamma`` (support radius over the stored ``h``: 1 here, as
our ``h`` is the support radius), ``h convention``; ``Parameters`` holds the scene and
solver configuration. ``Header`` also has ``BoxLower`` (our extension: the domain's lower
corner, as some scenes are not in [0, L)) and ``Boundary``. Files are written to a
temporary name and renamed, so a reader never sees a partial file.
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

from .simulation import State

__all__ = ["SnapshotWriter", "write_snapshot", "write_conserved"]


def _pad3(a):
    a = np.asarray(a, dtype=float)
    out = np.zeros((a.shape[0], 3))
    out[:, : a.shape[1]] = a
    return out


def write_snapshot(path, state: State, domain, *, gamma, kernel, params: dict | None = None,
                   run_id: str | None = None, restart: dict | None = None):
    """One snapshot. ``run_id`` marks every file of one run (so a series mixing runs is
    refused); ``restart`` (:meth:`Simulation.restart_arrays` and the conservation
    record) is kept in the group ``RestartState`` for a bit-for-bit ``--resume``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    n = state.n
    box = np.ones(3)
    box[: state.dim] = domain.length
    lower = np.zeros(3)
    lower[: state.dim] = domain.lower
    with h5py.File(tmp, "w") as f:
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
        if run_id is not None:
            hd.attrs["RunID"] = run_id.encode()
        g = f.create_group("PartType0")
        g.create_dataset("Coordinates", data=_pad3(state.x))
        g.create_dataset("Velocities", data=_pad3(state.v))
        for name, arr in (("Masses", state.m), ("Densities", state.rho), ("InternalEnergies", state.u),
                          ("Entropies", state.A), ("Pressures", state.P), ("SmoothingLengths", state.h),
                          ("ViscosityParameters", state.alpha)):
            g.create_dataset(name, data=np.asarray(arr, dtype=float))
        g.create_dataset("ParticleIDs", data=np.asarray(state.ids, dtype=np.uint64))
        hs = f.create_group("HydroScheme")
        hs.attrs["Adiabatic index"] = np.array([gamma])
        hs.attrs["Kernel function"] = kernel.name.encode()
        hs.attrs["Kernel gamma"] = np.array([1.0])
        hs.attrs["h convention"] = b"support radius"
        hs.attrs["Dimension"] = np.array([state.dim], dtype=np.int32)
        hs.attrs["Scheme"] = b"sphverify reference: grad-h SPH (Springel & Hernquist 2002)"
        pg = f.create_group("Parameters")
        for k, v in (params or {}).items():
            pg.attrs[k] = json.dumps(v, default=str)
        un = f.create_group("Units")
        for k in ("Unit length in cgs (U_L)", "Unit mass in cgs (U_M)", "Unit time in cgs (U_t)",
                  "Unit current in cgs (U_I)", "Unit temperature in cgs (U_T)"):
            un.attrs[k] = np.array([1.0])
        if restart:
            rg = f.create_group("RestartState")
            for k, v in restart.items():
                rg.create_dataset(k, data=v)
    os.replace(tmp, path)
    return path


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
               "h": g["SmoothingLengths"][...], "A": g["Entropies"][...], "u": g["InternalEnergies"][...],
               "alpha": g["ViscosityParameters"][...], "ids": g["ParticleIDs"][...],
               "time": float(f["Header"].attrs["Time"][0]),
               "run_id": _text(f["Header"].attrs.get("RunID")),
               "params": {k: json.loads(v) for k, v in f["Parameters"].attrs.items()}}
        restart, record = {}, {}
        if "RestartState" in f:
            def visit(name, obj):
                if isinstance(obj, h5py.Dataset):
                    (record if name.startswith("record/") else restart)[name] = obj[()]
            f["RestartState"].visititems(visit)
        out["restart"] = restart or None
        out["record"] = {k.split("/", 1)[1]: list(v) for k, v in record.items()} or None
    return out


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
    tmp = path.with_name(f".{path.name}.tmp")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp.write_text(buf.getvalue())
    os.replace(tmp, path)
    return path
