"""The PySPH adapter against a real PySPH install (issue 13). Skipped where PySPH is not
installed (it needs its own environment: numpy < 2; `.ci/pysph` builds one and runs this
file). Kept to 1-D and 2-D: each new PySPH equation set costs a ~10 s compile."""
import numpy as np
import pytest

pytest.importorskip("pysph", reason="PySPH is not installed (see docs/tutorials/adapter.md for the recipe; CI: .ci/pysph)")

from verification.adapters.protocol import ReferenceCode, call_derivatives  # noqa: E402
from verification.adapters.pysph import PySPHGasD  # noqa: E402
from verification.checks.properties import check_property  # noqa: E402


@pytest.fixture(scope="module")
def code():
    return PySPHGasD()


def _system(n=48, dim=1, seed=0):
    rng = np.random.default_rng(seed)
    side = round(n ** (1 / dim))
    g = (np.arange(side) + 0.5) / side
    x = np.stack(np.meshgrid(*[g] * dim, indexing="ij"), -1).reshape(-1, dim)
    x = np.mod(x + 0.1 / side * rng.standard_normal(x.shape), 1.0)
    N = len(x)
    v = 0.05 * rng.standard_normal((N, dim))
    m = np.full(N, 1.0 / N) * (1 + 0.3 * rng.random(N))
    A = 1.0 + 0.2 * rng.random(N)
    return x, v, m, A, np.full(N, 1.2 / side)


@pytest.mark.parametrize("box", [np.array([1.0]), None], ids=["periodic", "open"])
def test_one_evaluation_conserves_and_solves_pysph_h(code, box):
    x, v, m, A, h = _system()
    d = call_derivatives(code, x, v, m, A, h, box, gamma=1.4, viscous=True)
    ma = m[:, None] * d.a
    assert np.abs(ma.sum(0)).max() <= 1e-12 * np.abs(ma).sum()
    power = np.sum(m * np.einsum("nd,nd->n", v, d.a)) + np.sum(m * d.du_dt)
    assert abs(power) <= 1e-12 * (np.abs(m * np.einsum("nd,nd->n", v, d.a)).sum() + np.abs(m * d.du_dt).sum())
    # PySPH's h: h = k (m / rho)^(1/dim), iterated to 1e-10 here
    assert np.max(np.abs(d.h / (code.eta * (m / d.rho)) - 1)) < 1e-8
    # viscosity alone only heats (PySPH's conduction, on by default, moves heat both ways)
    from verification.adapters.pysph import PySPHGasDNoConduction

    dn = call_derivatives(PySPHGasDNoConduction(), x, v, m, A, h, box, gamma=1.4, viscous=True)
    assert np.all(dn.dA_dt >= -1e-14 * np.abs(dn.dA_dt).max()) and dn.dA_dt.max() > 0


def test_inviscid_entropy_is_constant_and_viscosity_needs_approach(code):
    x, v, m, A, h = _system(seed=3)
    d = call_derivatives(code, x, v, m, A, h, np.array([1.0]), gamma=5 / 3, viscous=False)
    assert np.all(d.dA_dt == 0)
    expanding = 0.3 * (x - 0.5)  # every pair recedes: viscosity must do nothing
    dv = call_derivatives(code, x, expanding, m, A, h, None, gamma=5 / 3, viscous=True)
    di = call_derivatives(code, x, expanding, m, A, h, None, gamma=5 / 3, viscous=False)
    assert np.max(np.abs(dv.a - di.a)) <= 1e-12 * np.max(np.abs(di.a))


@pytest.mark.parametrize("name", ["momentum", "energy", "galilean", "viscosity_acts", "reversibility", "variational"])
def test_properties_hold_for_pysph_mpm(code, name):
    if name == "variational":
        from verification.checks.variational import check_variational

        res = check_variational(code, 1)
        assert res.passed, res.message
        return
    res = check_property(code, name, 1, profile="ci", max_examples=6)
    assert res.passed, (res.message, res.failing_example)


def test_pysph_differs_from_the_reference_as_its_h_convention_says(code):
    """Same particles: PySPH (k = 1.2, support 2h = 2.4 spacings) and the reference at the
    same support (eta = 2.4) give the same SPH density to the h iteration's tolerance:
    both are gather sums of M4 with rho h^nu fixed."""
    x, v, m, A, h = _system(seed=5)
    d = call_derivatives(code, x, v, m, A, h, np.array([1.0]), gamma=1.4, viscous=False)
    ref = call_derivatives(ReferenceCode(eta=2.4), x, v, m, A, 2 * h, np.array([1.0]), gamma=1.4, viscous=False)
    assert np.max(np.abs(d.rho / ref.rho - 1)) < 1e-8
    assert np.max(np.abs(2 * d.h / ref.h - 1)) < 1e-8


def test_the_readme_pysph_commands_run_verbatim():
    import re
    import shlex
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    text = "\n".join(p.read_text() for p in [root / "README.md", *sorted((root / "docs").rglob("*.md"))])
    lines = [ln.strip() for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S) for ln in block.splitlines()
             if ln.strip().startswith("sphverify ") and "adapters.pysph" in ln]
    assert lines
    for line in lines:
        m = re.search(r"#\s*exit (\d)", line)
        expect = int(m.group(1)) if m else 0
        argv = shlex.split(line.split("#")[0])
        proc = subprocess.run([sys.executable, "-m", "verification.cli", *argv[1:]], cwd=root, capture_output=True,
                              text=True, timeout=1200)
        assert proc.returncode == expect, (line, proc.stdout[-1500:], proc.stderr[-1500:])
        assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("name", ["entropy", "no_viscosity_without_approach"])
def test_artificial_conduction_is_what_fails_entropy_and_approach(name):
    """The finding the report states: PySPH's MPM with its artificial conductivity
    (alpha2 = 0.1) lowers some particles' entropy and acts without approaching pairs (heat
    flows down thermal-energy gradients, Price 2008); the same scheme without it passes."""
    from verification.adapters.pysph import PySPHGasDNoConduction

    assert not check_property(PySPHGasD(), name, 1, profile="ci", max_examples=6).passed
    res = check_property(PySPHGasDNoConduction(), name, 1, profile="ci", max_examples=6)
    assert res.passed, (res.message, res.failing_example)


def test_a_short_suite_through_pysph(tmp_path, capsys):
    """`sphverify suite --adapter` with PySPH: the 1-D sound wave converges at second order
    at kernel_factor 1.0, where the lattice density is exact; at PySPH's example 1.2 M4's
    lattice density bias (1.76e-3, 1800 times the wave) is reported as the lattice bias and
    not charged to the wave (its particle L1 floored at order 0 and failed the row), but the
    sound speed it shifts bends the wave's local orders down (1.76 -> 1.32 by n = 128): the
    report's finding."""
    import json

    from verification.cli import main

    for adapter in ("PySPHGasDLatticeExact", "PySPHGasD"):
        out = tmp_path / adapter
        code = main(["suite", "--adapter", f"verification.adapters.pysph:{adapter}", "--problems", "soundwave1d",
                     "--out", str(out), "--no-progress", "--jobs", "1"])
        assert code == 0, capsys.readouterr().out[-2000:]
        doc = json.loads((out / "results.json").read_text())
        rho = doc["verdicts"][0]["orders"]["rho"]
        bias = [r["errors"]["lattice_bias_rho"] for r in doc["runs"]]
        if adapter == "PySPHGasDLatticeExact":
            assert 1.9 <= rho["order"] <= 2.1 and all(abs(b) < 1e-12 for b in bias)
        else:
            assert all(b == pytest.approx(1.76e-3, rel=0.02) for b in bias)
            assert rho["local"][-1] < rho["local"][0] - 0.3  # the bias's sound-speed floor bends the order
