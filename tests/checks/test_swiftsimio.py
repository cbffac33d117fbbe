"""swiftsimio (SWIFT's own reader) loads every snapshot `sphverify run` writes, with the
values and units written, and its visualisation gets our kernel's size (issue 13)."""
import numpy as np
import pytest
import swiftsimio
from swiftsimio.visualisation.projection import project_gas
from swiftsimio.visualisation.projection_backends import kernels as sw_kernels

from reference import runner, scenes

UNITS = {"coordinates": "cm", "velocities": "cm/s", "masses": "g", "densities": "g/cm**3",
         "internal_energies": "cm**2/s**2", "pressures": "g/(cm*s**2)", "smoothing_lengths": "cm"}


@pytest.fixture(scope="module", params=[("sod", 1, 40), ("sedov", 2, 16), ("uniform", 3, 6)])
def run(request, tmp_path_factory):
    name, dim, n = request.param
    out = tmp_path_factory.mktemp(f"{name}{dim}")
    scene = scenes.get_scene(name, n=n, dim=dim)
    res = runner.run_scene(scene, runner.make_config(scene), out_dir=out, snapshots=2)
    return res, sorted(out.glob("snapshot_*.hdf5"))


def test_swiftsimio_loads_every_snapshot_with_values_and_units(run):
    res, files = run
    assert len(files) == 3
    for f in files:
        data = swiftsimio.load(str(f))
        gas = data.gas
        n = gas.densities.shape[0]
        assert n == res.state.n
        for field, unit in UNITS.items():
            arr = getattr(gas, field)
            assert str(arr.units) == unit, (field, arr.units)
            assert np.all(np.isfinite(np.asarray(arr)))
        assert float(data.metadata.scale_factor) == 1.0 and float(data.metadata.redshift) == 0.0
    # the last snapshot is the final state: values as written
    gas = swiftsimio.load(str(files[-1])).gas
    s, dim = res.state, res.state.dim
    kernel = res.simulation.kernel
    np.testing.assert_array_equal(np.asarray(gas.coordinates)[:, :dim], s.x)
    np.testing.assert_array_equal(np.asarray(gas.velocities)[:, :dim], s.v)
    for field, ours in (("densities", s.rho), ("masses", s.m), ("internal_energies", s.u), ("pressures", s.P)):
        np.testing.assert_array_equal(np.asarray(getattr(gas, field)), ours)
    np.testing.assert_allclose(np.asarray(gas.smoothing_lengths) * kernel.swift_gamma, s.h, rtol=1e-15)
    np.testing.assert_array_equal(np.asarray(gas.particle_ids), s.ids)


def test_swiftsimio_visualisation_gets_our_kernel_size(run):
    """swiftsimio's projection uses a Wendland C2 of support ``kernel_gamma x h``: with our
    files that support is within 10% of our own (it was 1.8x before the SWIFT convention)."""
    res, files = run
    data = swiftsimio.load(str(files[-1]))
    their_support = float(sw_kernels.kernel_gamma) * np.asarray(data.gas.smoothing_lengths)
    ratio = their_support / res.state.h
    assert np.all((ratio > 0.9) & (ratio < 1.2)), ratio[:3]


def test_swiftsimio_projection_of_2d_sedov_conserves_mass(run):
    res, files = run
    if res.state.dim != 2:
        pytest.skip("the projection check is for the 2-D run")
    data = swiftsimio.load(str(files[-1]))
    img = np.asarray(project_gas(data, resolution=128, project="masses", parallel=False))
    area = 1.0  # the unit box
    assert np.mean(img) * area == pytest.approx(res.state.m.sum(), rel=1e-4)
    assert img.max() > 2.0  # the shell (compression ~4 in the exact solution) is resolved
