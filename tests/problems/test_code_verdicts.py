"""Verdicts a code's authors would sign: orders above the band, precision declared and
measured, round-off bounds from the arithmetic and the steps, momentum under individual
steps judged by its convergence in dt, the moving square against the code's own spread,
a sound wave judged on its mode with the mean state removed, and code-file variants and
causes. Each check here is shown to fail on the case it exists to catch."""
import math

import numpy as np
import pytest

from verification import problems
from verification.checks.precision import (EPS, FLOOR_MARGIN, K_CONSERVED, precision_name, round_off_bound,
                                           run_precision, steps_estimate)
from verification.checks.verdict import Band, Check, RowVerdict, combine, row_fails
from verification.problems.soundwave import AMPLITUDE_FOR, mode_fit, wave_errors


# -- statuses ---------------------------------------------------------------------------
def test_band_status_above_is_its_own_verdict_and_below_fails():
    band = Band(0.6, 1.2, source="test")
    assert band.status(0.9, 0.01) == "pass"
    assert band.status(1.26, 0.01) == "above band"   # SWIFT's Noh 2-D velocity order
    assert band.status(0.3, 0.01) == "fail"
    assert band.status(1.35, 0.1) == "pass"          # within 2 se of the band
    assert band.status(1.45, 0.5) == "above band"    # never more loosely than 0.2
    assert band.status(0.45, 0.1) == "pass"          # below the band by less than 2 se
    assert band.status(0.65, 0.1) == "pass"          # inside it, whatever the se
    assert band.status(0.35, 0.5) == "fail"          # the slack below is capped at 0.2 too
    assert not band.accepts(1.26, 0.01) and band.accepts(1.0, None)


def test_combine_takes_the_worst_status_and_strict_fails_above_band():
    checks = [Check("a", "pass", ""), Check("b", "above band", "")]
    assert combine(checks) == "above band"
    assert combine(checks + [Check("c", "not asymptotic", "")]) == "not asymptotic"
    assert combine(checks + [Check("c", "inconclusive", "")]) == "inconclusive"
    assert combine(checks + [Check("c", "fail", "")]) == "fail"
    assert not row_fails("above band") and row_fails("above band", strict=True)
    assert not row_fails("inconclusive") and row_fails("inconclusive", strict=True)
    assert row_fails("fail") and not row_fails("pass", strict=True)


def test_a_row_above_band_carries_its_cause_and_a_finer_rung():
    runs = [{"problem": "noh2d", "label": "default", "resolution": float(n), "n": n, "support_radius": 0.01,
             "errors": {"l1_rho": n ** -1.0, "l1_u": n ** -1.5, "l1_p": n ** -1.0},
             "conservation": {"momentum": 1e-17, "angular_momentum": 1e-18, "energy": 1e-3}, "steps": 300}
            for n in (16, 24, 32)]
    v = problems.get("noh2d").judge("default", runs)
    assert v.verdict == "above band"
    assert "n = 64" in v.cause and v.as_dict()["cause"] == v.cause
    for r in runs:  # slower than the band: fails
        r["errors"]["l1_u"] = r["n"] ** -0.3
    assert problems.get("noh2d").judge("default", runs).verdict == "fail"


# -- precision and round-off ---------------------------------------------------------------
def test_round_off_bound_is_k_eps_sqrt_steps():
    assert round_off_bound("double", 2500) == pytest.approx(K_CONSERVED * 2.0**-52 * 50)
    assert round_off_bound("single", 100) == pytest.approx(K_CONSERVED * 2.0**-23 * 10)
    assert round_off_bound("single", 0) == pytest.approx(K_CONSERVED * 2.0**-23)
    assert precision_name(1.19e-7) == "single" and precision_name(2.2e-16) == "double"


def test_precision_is_declared_else_inferred_else_double():
    assert run_precision({"precision": {"value": "single", "source": "declared in the code file"}}) == \
        ("single", "declared in the code file")
    assert run_precision({"file_precision": float(np.finfo(np.float32).eps)})[0] == "single"
    assert "inferred" in run_precision({"file_precision": float(np.finfo(np.float32).eps)})[1]
    assert run_precision({}) == ("double", "the reference computes in double")


def test_steps_estimate_follows_the_cfl_condition():
    from types import SimpleNamespace

    st = SimpleNamespace(h=np.full(10, 0.02), c=np.full(10, 1.0), v=np.zeros((10, 2)))
    # dt = 0.1 * 0.02 / 2 = 1e-3, so 1000 steps to t = 1
    assert steps_estimate([st], 1.0) == pytest.approx(1000.0)
    fast = SimpleNamespace(h=np.full(10, 0.02), c=np.full(10, 1.0), v=np.full((10, 2), 0.0))
    fast.v[3] = (2.0, 0.0)
    assert steps_estimate([st, fast], 1.0) == pytest.approx(2000.0)


def _run(momentum, steps=1000, **kw):
    return {"resolution": 32.0, "n": 1024, "errors": {}, "steps": steps,
            "conservation": {"momentum": momentum, "angular_momentum": 0.0, "energy": 0.0}, **kw}


def test_momentum_of_a_global_step_scheme_is_judged_against_its_own_round_off():
    prob = problems.get("gresho")
    bound = round_off_bound("double", 1000)
    ok = prob._conservation_checks(_run(0.5 * bound))[0]
    bad = prob._conservation_checks(_run(2.0 * bound))[0]   # a factor 2 above round-off fails
    assert ok.status == "pass" and bad.status == "fail"
    # the same drift in single precision is round-off: the bound scales with eps
    single = _run(2.0 * bound, precision={"value": "single", "source": "declared in the code file"})
    assert prob._conservation_checks(single)[0].status == "pass"


def test_momentum_under_individual_steps_must_converge_in_dt():
    prob = problems.get("gresho")
    code = {"code_file": "x.toml", "precision": {"value": "single", "source": "declared in the code file"},
            "steps_estimate": 500.0}
    bound = round_off_bound("single", 500)
    drift = 10 * bound
    second = _run(drift, steps=None, **code, momentum_dt={"cfl": [0.25, 0.125, 0.0625],
                                                          "drift": [drift, drift / 4, drift / 16], "bound": 1e-30})
    assert prob._conservation_checks(second)[0].status == "pass"
    first = _run(drift, steps=None, **code, momentum_dt={"cfl": [0.25, 0.125, 0.0625],
                                                         "drift": [drift, drift / 2.2, drift / 4.4], "bound": 1e-30})
    assert prob._conservation_checks(first)[0].status == "pass"   # first order, as SWIFT's (1.0-1.5)
    flat = _run(drift, steps=None, **code, momentum_dt={"cfl": [0.25, 0.125, 0.0625],
                                                        "drift": [drift, drift / 1.4, drift / 2], "bound": 1e-30})
    c = prob._conservation_checks(flat)[0]
    assert c.status == "fail" and "order 0.50" in c.message   # a drift that barely falls is no integrator error
    still = _run(drift, steps=None, **code, momentum_dt={"cfl": [0.25, 0.125, 0.0625],
                                                         "drift": [drift, drift * 1.01, drift], "bound": 1e-30})
    assert prob._conservation_checks(still)[0].status == "fail"   # an asymmetric force: no fall at all
    reached = _run(drift, steps=None, **code, momentum_dt={"cfl": [0.25, 0.125, 0.0625],
                                                           "drift": [drift, drift / 2, bound / 2], "bound": bound})
    assert prob._conservation_checks(reached)[0].status == "pass"
    none = _run(drift, steps=None, **code)
    c = prob._conservation_checks(none)[0]
    assert c.status == "inconclusive" and c.cause


# -- the moving square against the code's own spread ---------------------------------------------
def _square(label, blips, steps=300, **kw):
    return {"resolution": 32.0, "label": label, "steps": steps, "square_history": [
        {"t": t, "pressure_blip": b, "deformation": 0.0} for t, b in zip((0.0, 0.25, 0.5, 0.75, 1.0), blips)], **kw}


def test_galilean_bound_is_the_larger_of_round_off_and_the_codes_spread():
    from verification.problems.square import K_GALILEAN, SPREAD_MARGIN, galilean_checks

    rest = [_square("viscous", [0.1, 0.2, 0.3, 0.4, 0.5])]
    floor = K_GALILEAN * EPS["double"] * math.sqrt(300)
    within = [_square("moving", [0.1, 0.2, 0.3 + 0.5 * floor, 0.9, 0.9])]  # after t = 0.5 it is not judged
    assert galilean_checks(within, rest)[0].status == "pass"
    beyond = [_square("moving", [0.1, 0.2, 0.3 + 2 * floor, 0.4, 0.5])]
    assert galilean_checks(beyond, rest)[0].status == "fail"
    # a code whose translated run at rest already differs by 1e-6 is allowed 10x that
    shifted = [_square("shifted", [0.1, 0.2, 0.3 + 1e-6, 0.4, 0.5])]
    assert galilean_checks(beyond, rest, shifted)[0].status == "pass"
    far = [_square("moving", [0.1, 0.2, 0.3 + 2 * SPREAD_MARGIN * 1e-6, 0.4, 0.5])]
    assert galilean_checks(far, rest, shifted)[0].status == "fail"
    # a spread so large that a violation (~0.1) hides in it: inconclusive, with the cause
    noisy = [_square("shifted", [0.1, 0.2, 0.302, 0.4, 0.5])]
    c = galilean_checks(beyond, rest, noisy)[0]
    assert c.status == "inconclusive" and "cannot be told" in c.cause


def test_translated_square_is_the_same_set_up():
    from reference.scenes import get_scene
    from verification.problems.square import shift_of

    a, b = get_scene("square", n=16, t_end=1.0), get_scene("square", n=16, t_end=1.0, offset=shift_of(16))
    ia, ib = a.initial_conditions(), b.initial_conditions()
    d = np.mod(ib.x - ia.x, 1.0)
    assert np.allclose(d, shift_of(16)) and np.array_equal(ia.rho, ib.rho)
    assert np.array_equal(a.inside(ia.x, 0.0), b.inside(ib.x, 0.0))
    assert np.count_nonzero(b.inside(ib.x, 0.0)) == b.n_inner


# -- the sound wave: its mode, with the mean state removed ---------------------------------------
def _wave(n=128, amp=1e-3, bias=0.0, phase=0.0, noise=0.0, seed=0):
    s = (np.arange(n) + 0.5) / n
    k = 2 * np.pi
    exact = {"rho": 1 + amp * np.sin(k * s), "u": amp * np.sin(k * s), "p": 0.6 * (1 + 5 / 3 * amp * np.sin(k * s))}
    rng = np.random.default_rng(seed)
    got = {"rho": (1 + bias) + amp * np.sin(k * s + phase) + noise * rng.standard_normal(n),
           "u": amp * np.sin(k * s + phase) + noise * rng.standard_normal(n),
           "p": 0.6 * (1 + bias) * (1 + 5 / 3 * amp * np.sin(k * s + phase)) + noise * rng.standard_normal(n)}
    return s, got, exact


def test_wave_error_is_the_waves_and_the_lattice_bias_is_reported_apart():
    s, got, exact = _wave(bias=1.5e-4)       # SWIFT's 1-D lattice bias, 0.15 of the amplitude
    e = wave_errors(s, got, exact, 1.0)
    assert e["wave_rho"] < 1e-9 and e["wave_u"] < 1e-9
    assert e["lattice_bias_rho"] == pytest.approx(1.5e-4, rel=1e-6)
    # the particle L1 charges the bias to the wave: 0.15 of the amplitude at every resolution
    assert np.mean(np.abs(got["rho"] - exact["rho"])) == pytest.approx(1.5e-4, rel=1e-3)
    s, got, exact = _wave(phase=0.01)
    e = wave_errors(s, got, exact, 1.0)
    assert e["wave_u"] == pytest.approx(abs(np.exp(0.01j) - 1), rel=1e-6)
    assert e["phase_error"] == pytest.approx(-0.01, rel=1e-6) and e["amplitude_ratio"] == pytest.approx(1.0)


def test_harmonics_of_steepening_do_not_enter_the_mode():
    s, got, exact = _wave()
    k = 2 * np.pi
    got["u"] = got["u"] + 3e-4 * np.sin(2 * k * s) + 1e-4 * np.cos(3 * k * s)
    e = wave_errors(s, got, exact, 1.0)
    assert e["wave_u"] < 1e-9 and e["wave_u_floor"] < 1e-9


def test_noise_floor_is_three_standard_errors_of_the_mode():
    n, amp, sigma = 512, 1e-3, 1e-5
    floors, errs = [], []
    for seed in range(40):
        s, got, exact = _wave(n=n, amp=amp, noise=sigma, seed=seed)
        e = wave_errors(s, got, exact, 1.0)
        floors.append(e["wave_u_floor"])
        errs.append(e["wave_u"])
    # the standard error of a sine and a cosine coefficient: sigma sqrt(2/n) each
    assert np.median(floors) == pytest.approx(3 * sigma * math.sqrt(4 / n) / amp, rel=0.1)
    assert np.mean(np.array(errs) < np.array(floors)) > 0.9  # pure noise sits under its floor


def test_a_wave_at_its_noise_floor_is_left_out_and_two_such_runs_are_inconclusive():
    prob = problems.get("soundwave1d")

    def run(n, err, floor):
        return {"problem": "soundwave1d", "label": "default", "resolution": float(n), "n": n,
                "support_radius": 0.01, "steps": 100,
                "errors": {f"wave_{q}": err for q in ("rho", "u", "p")} | {f"wave_{q}_floor": floor
                                                                          for q in ("rho", "u", "p")},
                "conservation": {"momentum": 0.0, "angular_momentum": 0.0, "energy": 0.0}}

    resolved = [run(n, 1e-2 * (16 / n) ** 2, 1e-6) for n in (16, 32, 64)]
    assert prob.judge("default", resolved).verdict == "pass"
    # the finest at its floor would have flattened the order; it is left out, with the reason
    last = resolved[:2] + [run(64, 4e-4, 2e-4)]
    v = prob.judge("default", last)
    assert v.verdict == "pass" and "left out at the precision floor" in v.checks[0].message
    floored = [run(16, 1e-2, 1e-2), run(32, 9e-3, 1e-2), run(64, 9e-3, 1e-2)]
    v = prob.judge("default", floored)
    assert v.verdict == "inconclusive" and v.cause.startswith("inconclusive: precision")
    # a run well above its floor that does not converge still fails
    flat = [run(n, 1e-2, 1e-6) for n in (16, 32, 64)]
    assert prob.judge("default", flat).verdict == "fail"


def test_a_single_precision_code_runs_the_wave_at_a_resolvable_amplitude():
    prob = problems.get("soundwave1d")
    params = {"n": 64, "amplitude": 1e-6, "dim": 1}
    assert prob.for_code(params, "single")["amplitude"] == AMPLITUDE_FOR["single"][1]
    assert prob.for_code(params, "double") == params and prob.for_code(params, None) == params
    assert problems.get("sod").for_code({"n": 100}, "single") == {"n": 100}
    # at that amplitude float32 storage leaves the mode resolved far below the finest error
    s, got, exact = _wave(n=128, amp=1e-3)
    got = {k: v.astype(np.float32).astype(float) for k, v in got.items()}
    e = wave_errors(s, got, exact, 1.0)
    assert FLOOR_MARGIN * e["wave_rho_floor"] < 1e-4 and e["wave_rho"] < 1e-4


def test_mode_fit_recovers_mean_mode_and_harmonic():
    s = np.linspace(0, 2, 400, endpoint=False)
    q = 3.0 + 0.2 * np.sin(np.pi * s) - 0.1 * np.cos(np.pi * s) + 0.05 * np.sin(2 * np.pi * s)
    f = mode_fit(s, q, 2.0)
    assert f["mean"] == pytest.approx(3.0) and f["z"] == pytest.approx(complex(-0.1, 0.2))
    assert f["resid"] < 1e-12


# -- code files: precision, cfl, placeholders, variants, causes ---------------------------------------
BASE = """name = "X"
command = "$executable p.yml"
params_file = "p.yml"
params_template = "eta: $eta cfl: $cfl"
[executable]
1 = "/bin/true"
"""


def _load(tmp_path, text):
    from verification.codes.external import load_code

    p = tmp_path / "c.toml"
    p.write_text(text)
    return load_code(p)


def test_code_file_declares_precision_cfl_placeholders_variants_and_causes(tmp_path):
    text = ('precision = "single"\ncfl = 0.1\n' + BASE +
            '[placeholders]\neta = 1.2348\n[variants.eta15]\nproblems = ["soundwave2d"]\n'
            'placeholders = { eta = "1.5" }\n[causes]\n"soundwave2d/default" = "the lattice is unstable"\n')
    c = _load(tmp_path, text)
    assert c.precision == "single" and c.cfl == 0.1 and c.placeholders == {"eta": "1.2348"}
    assert c.for_variant("eta15").placeholders == {"eta": "1.5"} and c.for_variant("").placeholders["eta"] == "1.2348"
    from verification.studies.suite import runs_for_code

    specs = runs_for_code(c, "quick", ["soundwave2d"])
    var = [s for s in specs if s.variant == "eta15"]
    assert var and all(s.label == "eta15" for s in var)
    assert {s.key("t") for s in var}.isdisjoint({s.key("t") for s in specs if not s.variant})


@pytest.mark.parametrize("extra, match", [
    ('precision = "half"\n', "precision must be"),
    ('cfl = 0\n', "'cfl' must be"),
    ('[placeholders]\ncfl = "1"\neta = "1"\n', "built-in placeholder"),
    ('[placeholders]\neta = "1"\n[variants.v]\nproblems = ["nosuch"]\n', "registered problems"),
    ('[placeholders]\neta = "1"\n[variants.v]\nproblems = ["sod"]\nplaceholders = { zeta = "2" }\n',
     "does not declare"),
    ('[placeholders]\neta = "1"\n[variants.v]\nproblems = ["sod"]\ncommand = "x"\n', "cannot set"),
    ('[placeholders]\neta = "1"\n[causes]\n"nosuch/default" = "x"\n', "registered problem"),
])
def test_bad_code_files_are_refused_in_one_line(tmp_path, extra, match):
    head, _, tail = BASE.partition("[executable]")
    text = extra + head + "[executable]" + tail if not extra.startswith("[") else BASE + extra
    if "eta" not in extra:
        text += '[placeholders]\neta = "1"\n'
    with pytest.raises(ValueError, match=match):
        _load(tmp_path, text)


def test_a_code_file_placeholder_reaches_the_template_and_cfl_is_scaled(tmp_path):
    from reference.scenes import get_scene
    from verification.codes.external import run_code

    text = ('cfl = 0.1\nname = "X"\ncommand = "$python -c pass"\nparams_file = "p.yml"\n'
            'params_template = "eta: $eta cfl: $cfl"\nsnapshots = "none_*"\n[executable]\n1 = "/bin/true"\n'
            '[placeholders]\neta = "1.2348"\n[variants.v]\nproblems = ["sod"]\nplaceholders = { eta = "1.5" }\n')
    c = _load(tmp_path, text)
    scene = get_scene("sod", n=50)
    from verification.codes.external import ExternalRunError

    for desc, cfl, want in ((c, 0.25, "eta: 1.2348 cfl: 0.1"), (c.for_variant("v"), 0.125, "eta: 1.5 cfl: 0.05")):
        with pytest.raises(ExternalRunError, match="wrote no snapshot"):
            run_code(desc, scene, tmp_path / "w", cfl=cfl, ic=scene.initial_conditions())
        assert (tmp_path / "w" / "p.yml").read_text() == want


def test_a_stated_cause_is_attached_to_the_codes_row_that_is_not_a_pass():
    from verification.studies.verdicts import judge_all

    def run(n, err, label="default@X"):
        return {"problem": "soundwave1d", "label": label, "resolution": float(n), "n": n, "support_radius": 0.01,
                "code_file": "x.toml", "steps_estimate": 100.0,
                "stated_causes": {"soundwave1d/default": "X's kernel is biased (x.c:10)"},
                "errors": {f"wave_{q}": err for q in ("rho", "u", "p")},
                "conservation": {"momentum": 0.0, "angular_momentum": 0.0, "energy": 0.0}}

    rows = {v.label: v for v in judge_all([run(n, 1e-2) for n in (16, 32, 64)])}
    assert rows["default@X"].verdict == "fail" and rows["default@X"].cause == "X's kernel is biased (x.c:10)"
    rows = {v.label: v for v in judge_all([run(n, 1e-2 * (16 / n) ** 2) for n in (16, 32, 64)])}
    assert rows["default@X"].verdict == "pass" and rows["default@X"].cause is None


# -- power kept: broken variants against the new bounds -----------------------------------------
def test_an_asymmetric_force_fails_the_round_off_bound_in_either_precision():
    """On a glass (no lattice symmetry to cancel the pairs' imbalance) the broken force
    drifts by ~6e-4 of sum m(|v| + c) in 88 steps: eleven orders of magnitude above the
    double-precision bound and hundreds of times above the single-precision one."""
    from verification.studies import suite as suite_mod

    prob = problems.get("gresho")
    spec = prob.spec("glass", {}, n=16, lattice="glass", t_end=0.5)
    good = suite_mod.execute(spec)
    bad = suite_mod.execute(spec, "verification.broken:asymmetric_force")
    assert prob._conservation_checks(good)[0].status == "pass"
    assert prob._conservation_checks(bad)[0].status == "fail"
    single = dict(bad, precision={"value": "single", "source": "declared in the code file"})
    assert single["conservation"]["momentum"] > 100 * round_off_bound("single", bad["steps"])
    assert prob._conservation_checks(single)[0].status == "fail"


def test_removing_the_mean_state_keeps_a_misnormalised_kernel_caught():
    """A kernel normalised 5% high biases every density by 5%: reported as the lattice
    bias, not charged to the wave, yet the wave still fails, through its sound speed
    (c ~ rho^((gamma-1)/2): 1.6% fast, a phase error that does not fall with n)."""
    from verification.studies import suite as suite_mod
    from verification.studies.verdicts import judge_all

    prob = problems.get("soundwave1d")
    specs = [s for s in prob.runs("quick") if s.label == "default"][:3]
    runs = [suite_mod.execute(s, "verification.broken:kernel_misnormalised") for s in specs]
    assert all(r["errors"]["lattice_bias_rho"] == pytest.approx(0.05, rel=0.02) for r in runs)
    row = next(v for v in judge_all(runs) if v.label == "default")
    assert row.verdict == "fail" and any(c.name == "order_u" and c.status == "fail" for c in row.checks)


def test_a_ladder_of_identical_runs_says_the_code_ignored_its_cfl():
    """GIZMO reads CourantFac only when built with DEVELOPER_MODE: its three ladder runs
    were one, and the check must say so rather than fail the code at order 0."""
    prob = problems.get("sod")
    r = _run(2e-4, steps=None, code_file="x.toml", steps_estimate=200.0,
             precision={"value": "double", "source": "declared in the code file"},
             momentum_dt={"cfl": [0.25, 0.125, 0.0625], "drift": [2e-4, 2e-4, 2e-4], "bound": 1e-14})
    c = next(c for c in prob._conservation_checks(r) if c.name.startswith("momentum"))
    assert c.status == "inconclusive" and "CFL factor" in c.cause


def test_placeholders_by_dimension_variants_of_every_problem_and_boundaries(tmp_path):
    from verification.studies.suite import code_cannot, runs_for_code

    text = ('name = "Y"\ncommand = "$executable p"\nparams_file = "p"\nparams_template = "ngb $ngb"\n'
            'boundaries = ["periodic"]\n[placeholders]\nmode = "a"\n[placeholders.ngb]\n1 = "4"\n2 = "18"\n'
            '[variants.b]\nproblems = ["all"]\nplaceholders = { mode = "b" }\n'
            '[executable]\n1 = "/opt/y-${mode}-1d/run"\n2 = "/opt/y-${mode}-2d/run"\n')
    c = _load(tmp_path, text)
    assert c.placeholders["ngb"] == {"1": "4", "2": "18"}
    assert c.executable(1) == "/opt/y-a-1d/run" and c.for_variant("b").executable(2) == "/opt/y-b-2d/run"
    cannot = code_cannot(c, "quick", ["sod", "noh1d"])
    assert set(cannot) == {"noh1d"} and "open" in cannot["noh1d"]
    specs = runs_for_code(c, "quick", ["sod", "noh1d"])
    assert {s.problem for s in specs} == {"sod"} and {s.label for s in specs} == {"default", "b"}
    with pytest.raises(ValueError, match="boundaries must list"):
        _load(tmp_path, text.replace('["periodic"]', '["nowhere"]'))
    with pytest.raises(ValueError, match="keyed by dimension"):
        _load(tmp_path, text.replace('2 = "18"', '4 = "18"'))


def test_a_placeholder_without_a_value_for_the_dimension_is_one_line(tmp_path):
    from reference.scenes import get_scene
    from verification.codes.external import ExternalRunError, run_code

    text = ('name = "Z"\ncommand = "$python -c pass"\nparams_file = "p"\nparams_template = "ngb $ngb"\n'
            '[placeholders.ngb]\n2 = "18"\n[executable]\n1 = "/bin/true"\n')
    c = _load(tmp_path, text)
    scene = get_scene("sod", n=50)
    with pytest.raises(ExternalRunError, match=r"\$ngb has no value for 1-D"):
        run_code(c, scene, tmp_path / "w", ic=scene.initial_conditions())


def test_the_reference_ladder_beside_a_codes_has_the_files_resolution(monkeypatch, tmp_path):
    """converge's reference ladder and its files share one resolution, (N / V)^(1/dim):
    a 2-D set-up of 400 particles compared over a region of volume 0.25 is at 40 per unit
    length, not N / length."""
    from types import SimpleNamespace

    from verification.studies import converge as conv
    from verification.studies import suite as suite_mod

    prob = SimpleNamespace(reference_setup=lambda study, snaps: [({"dim": 2, "n": 20}, 0.25)],
                           spec=lambda label, cfg, **params: params)
    monkeypatch.setattr(conv, "problem_for", lambda name, dim: prob)
    monkeypatch.setattr(suite_mod, "run_suite", lambda specs, *a, **k: [
        {"n": 400, "errors": {"n_compared": 400, "l1_rho": 1.0, "l1_u": 1.0, "l1_p": 1.0}}])
    study = SimpleNamespace(problem="x")
    out = conv.reference_ladder(study, [SimpleNamespace(dim=2)], tmp_path / "cache")
    assert out[0]["resolution"] == pytest.approx(40.0)
