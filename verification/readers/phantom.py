"""Phantom's dumps, read through the optional ``sarracen`` package (``pip install
"sphverify[phantom]"``): the gas (``itype`` 1) only, Phantom's boundary particles (``itype``
3, the walls of its shock tube) giving the tube's ends; Phantom's ``h`` is converted to
our support radius (2 h, its cubic spline's); where a dump stores no density it is
``m (hfact / h)^dim``.
"""
from __future__ import annotations

import numpy as np

from verification.readers.base import HDF5_MAGIC, Format, Snapshot, fail, register_format

__all__ = ["read"]


def read(p, mass=None, h_factor=None) -> Snapshot:
    try:
        import sarracen
    except ImportError:
        fail(p, "is not HDF5, npz or csv; Phantom dumps need the optional 'sarracen' package "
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
            fail(p, "holds no gas particles (itype 1)")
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


def _claims(p, head) -> bool:
    """Phantom's dumps are Fortran binaries, without a suffix of their own: any file that is
    not HDF5, zip or a named table (the last format asked)."""
    return not (head.startswith(HDF5_MAGIC) or head.startswith(b"PK")
                or p.suffix.lower() in (".hdf5", ".h5", ".npz", ".csv"))


FORMAT = register_format(Format("Phantom dump", _claims, read, order=100))
