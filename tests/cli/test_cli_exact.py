"""`sphverify exact`: JSON keys, full precision, exit status 2 on bad input."""
import json

import pytest

from analytic import riemann, sedov
from verification.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_riemann_json_full_precision(capsys):
    code, out, _ = run(capsys, "exact", "riemann", "--left", "1,0,1", "--right", "0.125,0,0.1",
                       "--t", "0.2", "--x", "-0.1,0.0,0.35", "--json")
    assert code == 0
    d = json.loads(out)
    s = riemann.solve((1, 0, 1), (0.125, 0, 0.1))
    assert d["p_star"] == float(s.p_star)  # repr round-trip: bit-identical
    assert set(d) >= {"p_star", "u_star", "rho_star_left", "rho_star_right", "vacuum", "samples"}
    assert [x["x"] for x in d["samples"]] == [-0.1, 0.0, 0.35]
    rho, u, p, _ = s.sample([-0.1, 0.0, 0.35], 0.2)
    assert [x["rho"] for x in d["samples"]] == [float(v) for v in rho]
    assert d["vacuum"] is False


def test_riemann_vacuum_json_has_no_nan(capsys):
    code, out, _ = run(capsys, "exact", "riemann", "--left", "1,-5,0.4", "--right", "1,5,0.4", "--t", "0.1", "--json")
    assert code == 0
    d = json.loads(out)  # strict JSON: NaN would not parse as a number here
    assert d["vacuum"] is True and d["p_star"] == 0.0


def test_sedov_and_noh_json(capsys):
    code, out, _ = run(capsys, "exact", "sedov", "--gamma", "1.4", "--nu", "3", "--t", "1", "--r", "0.5,2", "--json")
    d = json.loads(out)
    assert code == 0 and d["alpha"] == sedov.solve(1.4, 3).alpha
    assert d["samples"][1] == {"r": 2.0, "rho": 1.0, "u": 0.0, "p": 0.0}
    code, out, _ = run(capsys, "exact", "noh", "--nu", "3", "--t", "0.6", "--r", "0.1,0.5", "--json")
    d = json.loads(out)
    assert code == 0 and d["samples"][0]["rho"] == 64.0 and abs(d["shock_radius"] - 0.2) < 1e-15


def test_table_output(capsys):
    code, out, _ = run(capsys, "exact", "riemann", "--t", "0.2")
    assert code == 0 and "p_star" in out and "0.3031302" in out


@pytest.mark.parametrize("argv", [
    ["exact", "riemann", "--gamma", "1"],
    ["exact", "riemann", "--left", "1,0"],
    ["exact", "riemann", "--left", "1,zero,1"],
    ["exact", "riemann", "--right", "-1,0,1"],
    ["exact", "riemann", "--right", "1,0,-1"],
    ["exact", "riemann", "--t", "-1"],
    ["exact", "sedov", "--t", "0"],
    ["exact", "sedov", "--nu", "4"],
    ["exact", "sedov", "--gamma", "0.5"],
    ["exact", "noh", "--t", "abc"],
    ["exact", "noh", "--r", "-1"],
    ["exact", "bogus"],
])
def test_bad_input_exit_2_one_line(capsys, argv):
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(argv))
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.strip().count("\n") == 0 and "error" in err
