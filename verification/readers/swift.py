"""SWIFT's HDF5 snapshots and initial conditions, and sphverify's own (written in SWIFT's
layout, :mod:`reference.snapshots`): GADGET's layout (:mod:`verification.readers.gadget`)
with SWIFT's metadata. ``HydroScheme`` gives the adiabatic index, the kernel and its
``Kernel gamma``: SWIFT's ``h`` is twice the kernel's standard deviation (Dehnen & Aly
2012), so the support radius is ``Kernel gamma`` times it. SWIFT's initial conditions
(its makeIC scripts', and ``sphverify ic --format swift``'s) carry no ``HydroScheme``:
their ``h`` is the cubic spline's (SWIFT's default kernel). Units: the ``Units`` group
and each dataset's ``Conversion factor to CGS`` are kept in ``units`` (values stay in
the file's internal units). Periodicity: ``Parameters/InitialConditions:periodic``, or
ours per dimension (``Header/Boundary``). A sphverify file also records its run
(``Header/RunID``) and its scene (``Parameters``: :attr:`Snapshot.setup`).
"""
from __future__ import annotations

import contextlib
import json

import numpy as np

from verification.readers.base import HDF5_MAGIC, Format, adiabatic_index, fail, register_format, scalar, text
from verification.readers.gadget import gas_dimension, read_gas

__all__ = ["read", "initial_conditions_layout"]


def read(p, mass=None, h_factor=None):
    with contextlib.ExitStack() as stack:
        gas = read_gas(p, stack, mass)
        f, hd = gas.f, gas.hd
        hs = f["HydroScheme"].attrs if "HydroScheme" in f else None
        code = gas.code or ("SWIFT" if hs is not None else "GADGET")
        kernel, factor, gamma, scheme = None, 1.0, None, None
        if hs is not None:
            if "Adiabatic index" in hs:
                gamma = adiabatic_index(hs["Adiabatic index"], p, "HydroScheme 'Adiabatic index'")
            if "Kernel gamma" in hs:
                factor = float(scalar(hs["Kernel gamma"], p, "HydroScheme 'Kernel gamma'"))
                if not (np.isfinite(factor) and factor > 0):
                    fail(p, f"HydroScheme 'Kernel gamma' is {factor}: it must be a positive number")
            kf = hs.get("Kernel function")
            kernel = kf.decode() if isinstance(kf, bytes) else (str(kf) if kf is not None else None)
            scheme = None if "Scheme" not in hs else text(scalar(hs["Scheme"], p, "HydroScheme Scheme"))
        dim = gas_dimension(p, gas)
        if hs is None and initial_conditions_layout(f, hd):
            # their h is SWIFT's, the cubic spline's support over its Kernel gamma (Dehnen & Aly 2012)
            from reference.physics.kernels import get_kernel

            code, factor = "SWIFT (initial conditions)", float(get_kernel("cubic", dim).swift_gamma)
        if h_factor is not None:
            factor = float(h_factor)
        return gas.snapshot(p, code=code, gamma=gamma, dim=dim, h_factor=factor, kernel=kernel, scheme=scheme,
                            run_id=text(hd.get("RunID")) if hasattr(hd, "get") else None,
                            setup=_recorded_setup(f) if code == "sphverify" else None)


def _recorded_setup(f) -> dict | None:
    """The scene a sphverify run's file records (``Parameters`` ``scene`` and ``scene.*``,
    JSON), or None where it records none or a record that does not parse (it is then
    judged as any other file: from its particles)."""
    attrs = f["Parameters"].attrs if "Parameters" in f else {}
    try:
        name = json.loads(text(attrs["scene"])) if "scene" in attrs else None
        params = {k[len("scene."):]: json.loads(text(v)) for k, v in attrs.items() if k.startswith("scene.")}
    except (TypeError, ValueError):
        return None
    if not isinstance(name, str):
        return None
    return {"scene": name, "params": {k: tuple(v) if isinstance(v, list) else v for k, v in params.items()}}


def initial_conditions_layout(f, hd) -> bool:
    """Whether a file without SWIFT's HydroScheme is SWIFT's initial-conditions layout:
    its ``Header`` has the ``Dimension`` attribute SWIFT's IC scripts write, and none of
    GADGET's (a ``Redshift``, a ``Config`` or ``Parameters`` group, ``Flag_DoublePrecision``),
    nor a ``Code`` naming another code."""
    if not hasattr(hd, "get") or "Dimension" not in hd:
        return False
    if any(k in hd for k in ("Redshift", "Flag_DoublePrecision", "Code")) or "Config" in f or "Parameters" in f:
        return False
    return True


def _claims(p, head) -> bool:
    """A file with SWIFT's ``HydroScheme`` (SWIFT's snapshots, ours) or in the layout of
    SWIFT's initial conditions."""
    if not head.startswith(HDF5_MAGIC):
        return False
    import h5py

    with h5py.File(p, "r") as f:
        if "particles" in f and "solver_data" in f:  # PySPH's
            return False
        return "HydroScheme" in f or initial_conditions_layout(f, f["Header"].attrs if "Header" in f else {})


FORMAT = register_format(Format("SWIFT / sphverify HDF5", _claims, read, order=20))
