"""pytest plugin: ``pytest --sph-adapter=module:object`` runs sphverify's properties
and the variational check against that adapter, inside another project's CI.

Registered through the ``pytest11`` entry point, so installing sphverify is enough.
Without ``--sph-adapter`` it adds nothing. ``--sph-profile thorough`` runs more
hypothesis examples; ``--sph-dims 1,2`` limits the dimensions.
"""
from __future__ import annotations

from pathlib import Path

import pytest


def pytest_addoption(parser):
    group = parser.getgroup("sphverify")
    group.addoption("--sph-adapter", default=None, help="module:object of an SPH code adapter (verification.adapter.SPHCode)")
    group.addoption("--sph-profile", default="ci", choices=["ci", "thorough"], help="hypothesis profile")
    group.addoption("--sph-dims", default="1,2,3", help="dimensions to test")


def pytest_collection_modifyitems(session, config, items):
    if not config.getoption("--sph-adapter"):
        return
    from . import adapter_tests

    module = pytest.Module.from_parent(session, path=Path(adapter_tests.__file__))
    items.extend(module.collect())


@pytest.fixture(scope="session")
def sph_code(request):
    from verification.adapters.protocol import load_adapter

    spec = request.config.getoption("--sph-adapter")
    if not spec:
        pytest.skip("no --sph-adapter given")
    return load_adapter(spec)


@pytest.fixture(scope="session")
def sph_profile(request):
    return request.config.getoption("--sph-profile")


@pytest.fixture(scope="session")
def sph_dims(request):
    return [int(d) for d in request.config.getoption("--sph-dims").split(",")]
