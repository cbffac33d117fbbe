"""Initial conditions in other codes' formats: exactly the particles the reference starts
from, in the code's own layout, with smoothing lengths in that code's convention.

* ``swift``: SWIFT's HDF5 initial conditions (its ``examples/*/makeIC.py`` write this
  layout, and ``src/common_io.c`` / ``src/hydro/*/hydro_io.h`` read it): ``Header``
  attributes ``BoxSize`` (3 values), ``NumPart_Total``, ``NumPart_Total_HighWord``,
  ``NumPart_ThisFile`` (7 types), ``MassTable``, ``Time``, ``NumFilesPerSnapshot`` = 1,
  ``Flag_Entropy_ICs`` = 0, ``Dimension``; a ``Units`` group (cgs factors 1);
  ``PartType0`` datasets ``Coordinates`` (N x 3 always), ``Velocities`` (N x 3),
  ``Masses``, ``SmoothingLength`` (SWIFT's ``h``: the support radius over the kernel's
  ``Kernel gamma``, Dehnen & Aly 2012), ``InternalEnergy``, ``ParticleIDs`` (1..N) and
  ``Density`` (the set-up's, which SWIFT ignores and ``sphverify run --ic`` uses to
  recover the entropy exactly). Coordinates lie in [0, L): an open domain is shifted
  into a box that holds it.
* ``gadget``: GADGET-4's HDF5 initial conditions (``ICFormat 3``; its
  ``src/io/snap_io.cc``): the same ``Header`` (``BoxSize`` one value, six types, plus
  ``Redshift``, a cosmology of zeros with ``HubbleParam`` 1 and the ``Flag_*`` attributes,
  ``Flag_DoublePrecision`` 1, as GADGET-family IC writers set them), ``PartType0`` ``Coordinates``, ``Velocities``, ``ParticleIDs``,
  ``Masses``, ``InternalEnergy`` and ``SmoothingLength`` (GADGET's ``h`` is the support
  radius).
* ``plain``: a NumPy ``.npz`` with ``x``, ``v``, ``m``, ``u``, ``h`` (support radius),
  ``rho``, ``ids`` and scalars ``time``, ``gamma``, ``dim``, ``box``.

Units are code units with every cgs factor 1 (the problems are dimensionless). Beside
each file, ``FILE.json`` states the problem's parameters for a user's scripts: end time,
gamma, box, periodicity, output times, the shift applied to the coordinates.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["FORMATS", "layout", "write_ic"]

FORMATS = ("swift", "gadget", "plain")


def layout(scene, ic):
    """The box a code runs the scene in: ``(box lengths (dim,), shift (dim,), periodic)``;
    coordinates in the code's frame are ``x + shift``, inside ``[0, box)``."""
    lower, upper = np.asarray(ic.domain.lower, float), np.asarray(ic.domain.upper, float)
    periodic = all(b == "periodic" for b in ic.domain.boundary)
    return upper - lower, -lower, periodic


def _h_code(fmt, scene, ic):
    from reference.physics.kernels import get_kernel

    support = np.asarray(ic.h, float)
    if fmt == "swift":
        return support / float(get_kernel("cubic", scene.dim).swift_gamma)
    return support


def write_ic(path, scene, *, fmt="swift", output_times=(), t_end=None, ic=None) -> dict:
    """Write ``scene``'s initial conditions (``ic`` when the caller has built them) to
    ``path`` in ``fmt`` and its parameters to ``path.json``; returns those parameters."""
    from reference.scenes import end_time

    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}")
    path = Path(path)
    ic = scene.initial_conditions() if ic is None else ic
    box, shift, periodic = layout(scene, ic)
    N, dim = ic.x.shape
    x = np.mod(ic.x + shift, box) if periodic else ic.x + shift
    x3, v3 = np.zeros((N, 3)), np.zeros((N, 3))
    x3[:, :dim], v3[:, :dim] = x, ic.v
    rho = _set_up_density(ic)
    u = ic.A * rho ** (ic.gamma - 1.0) / (ic.gamma - 1.0)
    h = _h_code(fmt, scene, ic)
    ids = np.arange(1, N + 1, dtype=np.uint64)
    box3 = np.ones(3) * float(box.max())
    box3[:dim] = box
    t_end = end_time(scene) if t_end is None else float(t_end)
    meta = {"problem_scene": scene.name, "scene": {k: (list(v) if isinstance(v, tuple) else v)
                                                  for k, v in scene.params().items()},
            "format": fmt, "particles": int(N), "dimension": int(dim), "gamma": float(ic.gamma),
            "t_end": t_end, "box": box.tolist(), "periodic": bool(periodic), "shocks": bool(scene.shocks), "shift": shift.tolist(),
            "output_times": [float(t) for t in output_times],
            "smoothing_length": {"swift": "SWIFT's h: the cubic spline's support radius / Kernel gamma",
                                 "gadget": "the kernel's support radius", "plain": "the kernel's support radius"}[fmt],
            "units": "code units, every cgs factor 1"}
    from verification.output.jsonio import atomic_path

    tmp = atomic_path(path)
    try:
        if fmt == "plain":
            with open(tmp, "wb") as fh:
                np.savez(fh, x=x, v=ic.v, m=ic.m, u=u, h=h, rho=rho, ids=ids, time=0.0, gamma=ic.gamma, dim=dim,
                         box=box)
        else:
            _write_hdf5(tmp, fmt, x3, v3, ic.m, u, h, rho, ids, box3, dim)
        tmp.replace(path)
    finally:
        if tmp.exists():
            tmp.unlink()
    from verification.output.jsonio import atomic_write_text, dumps

    atomic_write_text(Path(str(path) + ".json"), dumps(meta))
    return meta


def _set_up_density(ic):
    """The density the set-up intends at each particle (the reference starts from the
    entropy ``A`` of that density): its own SPH density would differ at the lattice's
    round-off, so the code's internal energy is taken from the set-up's density."""
    if ic.rho is None:
        raise ValueError("the scene's initial conditions do not state their density")
    return np.asarray(ic.rho, float)


def _write_hdf5(path, fmt, x3, v3, m, u, h, rho, ids, box3, dim):
    import h5py

    N = x3.shape[0]
    types = 7 if fmt == "swift" else 6
    counts = np.zeros(types, dtype=np.uint32)
    counts[0] = N
    with h5py.File(path, "w") as f:
        hd = f.create_group("Header")
        hd.attrs["BoxSize"] = box3 if fmt == "swift" else float(box3.max())
        hd.attrs["NumPart_Total"] = counts
        hd.attrs["NumPart_Total_HighWord"] = np.zeros(types, dtype=np.uint32)
        hd.attrs["NumPart_ThisFile"] = counts
        hd.attrs["MassTable"] = np.zeros(types)
        hd.attrs["Time"] = 0.0
        hd.attrs["NumFilesPerSnapshot"] = 1
        hd.attrs["Flag_Entropy_ICs"] = 0
        hd.attrs["Dimension"] = int(dim)
        if fmt == "gadget":  # the cosmology and flags GADGET-family IC writers set (AREPO's examples too)
            for key, val in (("Redshift", 0.0), ("Omega0", 0.0), ("OmegaLambda", 0.0), ("HubbleParam", 1.0)):
                hd.attrs[key] = val
            for flag in ("Flag_Sfr", "Flag_Cooling", "Flag_StellarAge", "Flag_Metals", "Flag_Feedback"):
                hd.attrs[flag] = 0
            hd.attrs["Flag_DoublePrecision"] = 1
        units = f.create_group("Units")
        for name in ("Unit length in cgs (U_L)", "Unit mass in cgs (U_M)", "Unit time in cgs (U_t)",
                     "Unit current in cgs (U_I)", "Unit temperature in cgs (U_T)"):
            units.attrs[name] = 1.0
        g = f.create_group("PartType0")
        g.create_dataset("Coordinates", data=x3)
        g.create_dataset("Velocities", data=v3)
        g.create_dataset("Masses", data=np.asarray(m, float))
        g.create_dataset("SmoothingLength", data=np.asarray(h, float))
        g.create_dataset("InternalEnergy", data=np.asarray(u, float))
        g.create_dataset("ParticleIDs", data=ids)
        g.create_dataset("Density", data=np.asarray(rho, float))
