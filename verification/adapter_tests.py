"""Tests collected by the pytest plugin for ``--sph-adapter`` (not part of our suite)."""
import pytest

from verification.checks.properties import INTEGRATION_PROPERTIES, PROPERTIES, check_property
from verification.checks.variational import check_variational

NAMES = list(PROPERTIES) + list(INTEGRATION_PROPERTIES)


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("name", NAMES)
def test_sph_property(sph_code, sph_profile, sph_dims, name, dim):
    if dim not in sph_dims:
        pytest.skip(f"{dim}-D not requested")
    res = check_property(sph_code, name, dim, profile=sph_profile)
    assert res.passed, f"{res.message}; smallest failing example: {res.failing_example}"


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_sph_variational(sph_code, sph_dims, dim):
    if dim not in sph_dims:
        pytest.skip(f"{dim}-D not requested")
    if getattr(sph_code, "kernel", None) is None:
        pytest.skip("the adapter declares no kernel")
    res = check_variational(sph_code, dim)
    assert res.passed, f"max |a + grad E / m| / max |a| = {res.rel_error:.3e} > {res.tolerance:.0e}"
