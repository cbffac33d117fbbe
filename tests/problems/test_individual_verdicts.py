"""Individual time steps judged in the suite (issue 24): the limiter, the agreement with
the global-step run and the energy error's order in dt, each seen to fail on a seeded bug
of the reference's timeline (``Config.fault``: ``limiter_asleep``, ``prediction_sign``)."""
import pytest

from verification import problems
from verification.adapters import broken
from verification.problems.base import RunSpec
from verification.studies import suite


def _runs(problem, label, config, ns=(24, 32)):
    return [suite.execute(RunSpec(problem, "sedov", (("dim", 2), ("n", n)), tuple(sorted(config.items())), label,
                                  float(n))) for n in ns]


@pytest.fixture(scope="module")
def sedov_rows():
    return {"default": _runs("sedov2d", "default", {}),
            "individual": _runs("sedov2d", "individual", {"timesteps": "individual"}),
            "asleep": _runs("sedov2d", "asleep", broken.TIMELINE_FAULTS["limiter_asleep"])}


def _checks(verdict, prefix):
    return [c for c in verdict.checks if c.name.startswith(prefix)]


def test_individual_row_is_judged_beyond_momentum(sedov_rows):
    """The correct individual-step row passes the limiter (a neighbour at most 4 steps
    left), agrees with the global-step row within the bound and conserves energy within
    5x the global run's, at every resolution."""
    prob = problems.get("sedov2d")
    v = prob.judge("individual", sedov_rows["individual"], sedov_rows)
    for prefix in ("limiter", "individual vs global", "energy vs global"):
        found = _checks(v, prefix)
        assert len(found) == 2, (prefix, [c.name for c in v.checks])
        assert all(c.status == "pass" for c in found), [c.message for c in found]
    assert max(c.value for c in _checks(v, "limiter")) <= 4


def test_a_limiter_that_never_wakes_fails(sedov_rows):
    """A limiter capping new steps but never waking sleeping neighbours: caught by the
    limiter check at every resolution (and by the energy, measured ~100x the global's)."""
    prob = problems.get("sedov2d")
    v = prob.judge("asleep", sedov_rows["asleep"], sedov_rows)
    assert v.verdict == "fail"
    assert all(c.status == "fail" for c in _checks(v, "limiter")), [c.message for c in _checks(v, "limiter")]
    assert any(c.status == "fail" for c in _checks(v, "energy vs global"))


def _dt_row(config):
    return [suite.execute(RunSpec("sedov2d_dt", "sedov", (("dim", 2), ("n", 24)),
                                  tuple(sorted({**config, "cfl": cfl}.items())), "individual", 1.0 / cfl))
            for cfl in (0.1, 0.05, 0.025)]


def test_energy_order_in_dt_with_individual_steps():
    """The suite's sedov2d_dt row with individual steps: the energy error falls as dt^2
    (measured order 2.1); the inactive neighbours' density predicted with the wrong sign
    makes it first order (measured 1.0) and the row fails."""
    prob = problems.get("sedov2d_dt")
    good = prob.judge("individual", _dt_row({"timesteps": "individual"}))
    order = next(c for c in good.checks if c.name == "order_energy")
    assert order.status == "pass" and 1.9 < order.value < 2.4, order.message
    bad = prob.judge("individual", _dt_row(broken.TIMELINE_FAULTS["prediction_sign"]))
    order = next(c for c in bad.checks if c.name == "order_energy")
    assert order.status == "fail" and order.value < 1.3, order.message
