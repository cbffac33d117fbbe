"""Symbolic, variational and property-based checks, each seen to fail on a broken variant."""
import importlib.metadata
import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reference.physics.kernels import KERNELS
from reference.physics.viscosity import Viscosity
from verification.checks import symbolic
from verification.adapters.protocol import ReferenceCode, load_adapter
from verification.adapters.broken import asymmetric_force, no_grad_h
from verification.cli import main
from verification.checks.properties import INTEGRATION_PROPERTIES, PROPERTIES, check_property
from verification.checks.variational import check_variational


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_symbolic_kernels(name, dim):
    res = symbolic.check_kernel(name, dim)
    assert res.passed, res.detail


def test_symbolic_grad_h_eos_and_equation_of_motion():
    for res in (symbolic.check_grad_h(), symbolic.check_eos(), symbolic.check_equation_of_motion()):
        assert res.passed, (res.name, res.detail)


def test_symbolic_equation_of_motion_catches_missing_grad_h():
    res = symbolic.check_equation_of_motion(code=no_grad_h())
    assert not res.passed


def test_symbolic_kernel_check_catches_a_bad_kernel(monkeypatch):
    from reference.physics import kernels
    bad = kernels.Kernel("cubic", 1, ((1.0, 3, [1.0]), (0.5, 3, [-3.9])), 2, 2.4)  # broken break-point coefficient
    monkeypatch.setattr(symbolic, "get_kernel", lambda name, dim: bad)
    assert not symbolic.check_kernel("cubic", 1).passed


@pytest.mark.parametrize("dim", [1, 2, pytest.param(3, marks=pytest.mark.slow)])
def test_variational_reference_passes(dim):
    res = check_variational(ReferenceCode(), dim)
    assert res.passed, res.rel_error


@pytest.mark.parametrize("dim", [1, 2])
def test_variational_negative_control(dim):
    res = check_variational(no_grad_h(), dim)
    assert not res.passed and res.rel_error > 1e-4


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("name", list(PROPERTIES) + list(INTEGRATION_PROPERTIES))
def test_reference_properties(name, dim):
    res = check_property(ReferenceCode(), name, dim, profile="ci")
    assert res.passed, (res.message, res.failing_example)


@pytest.mark.parametrize("name", list(PROPERTIES) + list(INTEGRATION_PROPERTIES))
def test_reference_properties_energy_formulation(name):
    """What `sphverify properties` runs by default for the reference: both formulations
    (the energy one's reversibility once failed through a harness bug)."""
    res = check_property(ReferenceCode(), name, 2, profile="ci", formulation="energy")
    assert res.passed, (res.message, res.failing_example)


@pytest.mark.parametrize("name", ["momentum", "energy", "energy_convergence"])
def test_asymmetric_force_is_caught(name):
    res = check_property(asymmetric_force(), name, 1, profile="ci")
    assert not res.passed and res.failing_example


def test_missing_grad_h_is_caught_by_integration():
    assert not check_property(no_grad_h(), "energy_convergence", 1, profile="ci").passed


@settings(max_examples=50, deadline=None, derandomize=True)
@given(w=st.floats(-5, 5), r=st.floats(1e-3, 1), rho=st.tuples(st.floats(0.1, 10), st.floats(0.1, 10)),
       c=st.tuples(st.floats(0, 5), st.floats(0, 5)), h=st.tuples(st.floats(0.01, 1), st.floats(0.01, 1)),
       form=st.sampled_from(["monaghan97", "alphabeta"]))
def test_pi_ij_symmetric(w, r, rho, c, h, form):
    v = Viscosity(form=form)
    a = v.pi_ij(np.array([w]), np.array([r]), rho[0], rho[1], c[0], c[1], h[0], h[1], 1.0)[0]
    b = v.pi_ij(np.array([w]), np.array([r]), rho[1], rho[0], c[1], c[0], h[1], h[0], 1.0)[0]
    assert a[0] == pytest.approx(b[0], rel=1e-14, abs=0)
    assert a[0] >= 0 and (w < 0 or a[0] == 0)  # only approaching pairs are damped


def test_properties_cli(capsys):
    assert main(["properties", "--adapter", "verification.broken:asymmetric_force", "--dim", "1",
                 "--properties", "momentum", "--no-variational"]) == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and "smallest failing example" in out
    assert main(["properties", "--dim", "2", "--properties", "momentum,energy", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["passed"] and {r["name"] for r in d["results"]} == {"momentum", "energy", "momentum[energy]",
                                                                 "energy[energy]", "variational", "consistency"}
    assert main(["properties", "--dim", "1", "--properties", "entropy", "--formulation", "energy", "--inviscid",
                 "--no-variational", "--no-consistency", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in d["results"]] == ["entropy[energy]"]
    for bad in (["--examples", "1e20"], ["--formulation", "lagrangian"], ["--dim", ""]):
        assert main(["properties", *bad]) == 2
    assert main(["properties", "--adapter", "no.such.module:X"]) == 2
    assert main(["properties", "--dim", "4"]) == 2


def test_load_adapter_errors():
    with pytest.raises(ValueError):
        load_adapter("verification.adapter")
    with pytest.raises(ValueError):
        load_adapter("verification.adapter:Nothing")


def _plugin_args():
    names = {ep.name for ep in importlib.metadata.entry_points(group="pytest11")}
    return [] if "sphverify" in names else ["-p", "verification.pytest_plugin"]


@pytest.mark.parametrize("adapter,expected", [("verification.broken:asymmetric_force", 1),
                                               ("verification.adapter:ReferenceCode", 0)])
def test_pytest_plugin(tmp_path, adapter, expected):
    import os
    from pathlib import Path
    import verification
    env = dict(os.environ)
    root = str(Path(verification.__file__).resolve().parents[1])
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.run([sys.executable, "-m", "pytest", *_plugin_args(), f"--sph-adapter={adapter}",
                           "--sph-dims=1", "-q", "-p", "no:cacheprovider", str(tmp_path)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=600, env=env)
    assert proc.returncode == expected, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "passed" in proc.stdout


@pytest.mark.parametrize("broken, prop, dim", [
    ("mass_slip", "momentum", 1), ("mass_slip", "energy", 2), ("mass_slip", "angular_momentum", 2),
    ("receding_viscosity", "entropy", 1), ("receding_viscosity", "no_viscosity_without_approach", 2),
    ("entropy_from_total", "entropy", 1), ("entropy_from_total", "entropy", 3),
    ("switch_inverted", "switch", 2), ("switch_inverted", "switch", 3),
    ("viscosity_ignored", "viscosity_acts", 1), ("viscosity_ignored", "viscosity_acts", 3),
    ("signal_gamma", "signal_speed", 1), ("signal_gamma", "signal_speed", 3),
])
def test_new_properties_catch_their_bug_class(broken, prop, dim):
    from verification.adapters import broken as variants

    res = check_property(getattr(variants, broken)(), prop, dim, profile="ci")
    assert not res.passed and res.failing_example


@pytest.mark.parametrize("prop", ["entropy", "no_viscosity_without_approach", "viscosity_acts", "switch", "momentum",
                                  "energy"])
@pytest.mark.parametrize("dim", [2, 3])
def test_new_properties_hold_for_the_reference_with_balsara(prop, dim):
    res = check_property(ReferenceCode(switch="balsara"), prop, dim, profile="ci")
    assert res.passed, (res.message, res.failing_example)


def test_properties_in_the_energy_formulation():
    for prop in ("energy", "entropy", "energy_convergence"):
        res = check_property(ReferenceCode(), prop, 2, profile="ci", formulation="energy")
        assert res.passed and res.name.endswith("[energy]"), res.message


def test_failing_adapter_is_one_line_per_property(tmp_path, capsys, monkeypatch):
    (tmp_path / "flaky_adapter.py").write_text(
        "class Boom:\n"
        "    name = 'boom'\n"
        "    def derivatives(self, x, v, m, A, h, box, *, gamma, viscous):\n"
        "        raise RuntimeError('the code crashed\\nline two')\n")
    monkeypatch.chdir(tmp_path)  # found in the current folder, without PYTHONPATH
    assert main(["properties", "--adapter", "flaky_adapter:Boom", "--dim", "1", "--properties",
                 "momentum,energy", "--json"]) == 1
    d = json.loads(capsys.readouterr().out)
    assert [(r["name"], r["passed"]) for r in d["results"]] == [("momentum", False), ("energy", False),
                                                                 ("consistency", False)]
    assert all("RuntimeError: the code crashed" in r["message"] and "line two" not in r["message"]
               for r in d["results"])


def test_reversibility_in_the_energy_formulation_is_a_rate_and_can_fail():
    """Energy formulation: du/dt depends on the velocities, so kick-drift-kick returns to
    the start to O(dt^3), not exactly; the property is that rate (the reversed run starts
    from the forward run's u, which the harness once forgot). A heating term even in v
    (irreversible) fails it."""
    ok = check_property(ReferenceCode(), "reversibility", 2, profile="ci", formulation="energy")
    assert ok.passed and ok.worst >= 2.5

    class Heated(ReferenceCode):
        def derivatives(self, x, v, m, A, h, box, **kw):
            d = super().derivatives(x, v, m, A, h, box, **kw)
            d.du_dt = d.du_dt + 1e-2 * np.sum(np.asarray(v) ** 2, axis=1) / max(float(np.mean(h)), 1e-300)
            return d

    bad = check_property(Heated(), "reversibility", 2, profile="ci", formulation="energy")
    assert not bad.passed


def test_only_the_signal_speed_property_sees_a_sound_speed_of_the_wrong_gamma():
    """The seeded bug conserves everything: no other property fails on it, and the correct
    reference passes ``signal_speed`` with both backends and in both formulations (one
    evaluation: the time-step mode does not enter)."""
    from verification.adapters import broken as variants
    from verification.adapters.protocol import ReferenceCode

    bad = variants.signal_gamma()
    assert [n for n in PROPERTIES if not check_property(bad, n, 2, profile="ci").passed] == ["signal_speed"]
    for backend in ("numpy", "numba"):
        for formulation in ("entropy", "energy"):
            res = check_property(ReferenceCode(backend=backend), "signal_speed", 2, profile="ci",
                                 formulation=formulation)
            assert res.passed, (backend, formulation, res.message)
