"""The consistency of the SPH estimates by manufactured fields (issue 24): every kernel of
the reference passes on a lattice in 1-3-D and both backends; a mis-normalised kernel,
which every other property passes when the code declares no kernel, fails."""
import numpy as np
import pytest

from reference.physics.kernels import KERNELS
from verification.adapters import broken
from verification.adapters.protocol import ReferenceCode
from verification.checks.consistency import BIAS_MAX, ORDER_MIN, check_consistency, manufactured, measure


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("kernel", KERNELS)
def test_every_kernel_is_second_order_on_a_lattice(kernel, dim):
    res = check_consistency(ReferenceCode(kernel=kernel, backend="numba"), dim, glass=False)
    assert res.passed, res.message
    assert all(o >= ORDER_MIN for o in res.orders.values())
    assert all(abs(p.bias) <= BIAS_MAX for p in res.points)


@pytest.mark.parametrize("dim", [1, 2])
def test_the_numpy_reference_agrees(dim):
    a = check_consistency(ReferenceCode(kernel="cubic"), dim, glass=False)
    b = check_consistency(ReferenceCode(kernel="cubic", backend="numba"), dim, glass=False)
    assert a.passed and b.passed
    for p, q in zip(a.points, b.points):
        assert abs(p.rho_error - q.rho_error) <= 1e-9 * p.rho_error
        assert abs(p.acc_error - q.acc_error) <= 1e-9 * p.acc_error


def test_the_manufactured_acceleration_is_minus_grad_p_over_rho():
    """The exact field against a finite difference of the pressure field."""
    x, m, A, rho, a = manufactured(2, 8)
    eps = 1e-6
    for d in range(2):
        xp, xm = x.copy(), x.copy()
        xp[:, d] += eps
        xm[:, d] -= eps
        P = lambda y: 1.0 + 0.2 * np.cos(2 * np.pi * y).sum(1) / 2
        assert np.allclose(a[:, d], -(P(xp) - P(xm)) / (2 * eps) / rho, rtol=1e-6, atol=1e-8)


def test_a_misnormalised_kernel_fails_and_only_here():
    from verification.checks.properties import check_all

    code = broken.kernel_misnormalised()
    res = check_consistency(code, 2, glass=False)
    assert not res.passed
    assert abs(res.points[0].bias - 0.05) < 1e-3, res.points[0].bias  # every density 5% high
    assert "bias" in res.message
    assert all(r.passed for r in check_all(code, (2,), names=["momentum", "energy", "galilean", "entropy"]))


def test_a_glass_is_reported_not_judged():
    """On a glass the acceleration error does not fall at a fixed neighbour number (E0):
    reported beside the lattice's verdict, which it does not change."""
    code = ReferenceCode(kernel="cubic", backend="numba")
    res = check_consistency(code, 2, glass=True)
    glass = [p for p in res.points if p.layout == "glass"]
    assert res.passed and len(glass) == 2
    assert glass[1].acc_error > 0.5 * glass[0].acc_error  # no second-order fall (measured: it grows)
    assert measure(code, 2, 16, "glass").acc_error > 10 * measure(code, 2, 64).acc_error


def test_properties_report_writes_the_tables_and_the_figure(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "rep"
    cmd = [sys.executable, "-m", "verification.cli", "properties", "--dim", "2", "--properties", "momentum",
           "--no-variational", "--report", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    text = (out / "index.md").read_text()
    assert "| 2-D | consistency | pass |" in text and "| glass | 32 |" in text
    assert (out / "plots" / "consistency.png").stat().st_size > 10_000
    blocked = tmp_path / "a_file"
    blocked.write_text("")
    proc = subprocess.run(cmd[:-1] + [str(blocked)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 2 and "cannot create the folder" in proc.stderr and "momentum" not in proc.stdout
