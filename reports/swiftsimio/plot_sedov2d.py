"""A 2-D Sedov blast run by the reference, read back and projected by swiftsimio.

Shows that SWIFT's own tools read `sphverify run` snapshots with the right kernel size:
the map is swiftsimio's `project_gas` of the masses (in 2-D, the density), the profile
compares its pixels, our particles' SPH densities and the exact solution. Run by hand
(needs the test extra, `pip install -e ".[test]"`):

    python reports/swiftsimio/plot_sedov2d.py   # writes reports/swiftsimio/sedov2d.png
"""
from pathlib import Path
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import swiftsimio
from swiftsimio.visualisation.projection import project_gas

from reference import runner, scenes

HERE = Path(__file__).resolve().parent


def main(n=96, resolution=512):
    scene = scenes.get_scene("sedov", n=n, dim=2)
    with tempfile.TemporaryDirectory() as tmp:
        runner.run_scene(scene, runner.make_config(scene), out_dir=tmp, snapshots=1)
        data = swiftsimio.load(str(Path(tmp) / "snapshot_0001.hdf5"))
        img = np.asarray(project_gas(data, resolution=resolution, project="masses", parallel=False))
        x = np.asarray(data.gas.coordinates)[:, :2]
        rho = np.asarray(data.gas.densities)
        t = float(data.metadata.time)
    exact = scene.exact()
    r_part = np.hypot(x[:, 0] - 0.5, x[:, 1] - 0.5)
    pix = (np.arange(resolution) + 0.5) / resolution
    X, Y = np.meshgrid(pix, pix, indexing="ij")
    r_pix = np.hypot(X - 0.5, Y - 0.5).ravel()
    r = np.linspace(0, 0.45, 400)
    rho_exact = exact.profile(r, t)[0]

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.6))
    im = a.imshow(img.T, origin="lower", extent=(0, 1, 0, 1), cmap="viridis")
    fig.colorbar(im, ax=a, label="density (swiftsimio project_gas of masses)")
    a.set_title(f"2-D Sedov, {n}$^2$ particles, t = {t:.3f}: swiftsimio map")
    a.set_xlabel("x")
    a.set_ylabel("y")
    keep = np.random.default_rng(0).random(r_pix.size) < 0.05
    b.plot(r_pix[keep], img.ravel()[keep], ".", ms=1.5, color="C1", alpha=0.5, label="swiftsimio map pixels")
    b.plot(r_part, rho, ".", ms=1.5, color="C0", label="particles (sphverify SPH density)")
    b.plot(r, rho_exact, "k-", lw=1.2, label="exact (Kamm & Timmes)")
    b.set_xlabel("r")
    b.set_ylabel("density")
    b.set_xlim(0, 0.45)
    b.legend(loc="upper left", fontsize=8)
    b.set_title("radial profile")
    fig.tight_layout()
    out = HERE / "sedov2d.png"
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
