"""What a standard problem is, declared in one place: the :class:`Problem` base class
every problem module extends, the run specification the suite caches
(:class:`RunSpec`), and the registry the engines read.

A problem (one row family of the suite's report) declares its scene and parameters, its
title and literature, the band it is judged against with the band's source, its runs in
each tier, what it measures during and after a run, which quantities are judged and
ranked, how its resolved length is measured for "not asymptotic", its findings, its
report section and plots, how a foreign snapshot (or a series of snapshots) is compared
with its exact solution and which of its parameters a file determines, and its cost
exponent for scheduling. The engines (:mod:`verification.studies.suite`, ``verdicts``,
``report``, ``check`` and ``converge``) iterate over the registry and never name a
problem (Athena++'s regression runner and Parthenon's test suites are built this way: a
new test is one module, the runner is not modified).

:func:`register` checks each problem at registration: a problem missing a title, a
literature note, a band's source, runs in either tier or a foreign-snapshot comparison
is an error there, not a silent hole in the report.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

import numpy as np

from verification.checks.timesteps import LIMITER_BOUND
from verification.checks.verdict import Band, Check, RowVerdict, combine, fit_order, local_orders

__all__ = ["VERSION", "RunSpec", "spec", "Monitor", "Option", "OPTION_KINDS", "Problem", "REGISTRY", "register",
           "unregister", "parameter", "option_kinds",
           "given_vector", "finest_with", "run_parameter",
           "INTEGRATOR_BAND", "REST_TOL"]

VERSION = 13  # bump to invalidate caches when results change (7: numba by default; 8: momentum scale; 10: Gresho E0; 11: wave phase and 3-D waves; 12: individual time steps, cell list; 13: the grad-h factor predicted, the limiter watched)

# individual time steps: a pair's kicks act on its two particles at different times, so
# momentum is conserved only to the time integration's error, which must vanish with dt.
# Kick-drift-kick with time bins is second order where the bins stay fixed (Hairer, Lubich
# & Wanner 2006), but a step cut short when a neighbour wakes a particle (Saitoh & Makino
# 2009's limiter) and the first-order prediction of inactive particles' velocities make
# the pairs' impulse mismatch first order in dt wherever steps change (SWIFT SPHENIX
# measured here: 1.0-1.5 over CFL x 1, 1/2, 1/4). The check is that the drift falls at
# first order or better; a drift that does not fall with dt (an asymmetric force: order ~0)
# fails, and an order above the band is no defect
INTEGRATOR_BAND = Band(0.8, 2.4, ("momentum",), "first order or better in dt: kick-drift-kick with time bins is "
                       "second order with fixed bins (Hairer, Lubich & Wanner 2006) and first order where a limiter "
                       "cuts steps (Saitoh & Makino 2009)")
REST_TOL = 1e-12

# what a problem's option takes on the command line (a tuple: one of those words)
OPTION_KINDS = ("number", "positive", "non_negative", "state", "vector")


@dataclass(frozen=True)
class Option:
    """A problem's parameter as ``check``, ``converge`` and the suite's set-ups give it:
    its ``kind`` (one of :data:`OPTION_KINDS`: a number, a positive or non-negative one,
    a state ``RHO,U,P``, a vector of 1-3 coordinates; or a tuple of the words it takes)
    and the ``help`` its flag prints (saying where the default comes from)."""

    kind: str | tuple
    help: str

    def __post_init__(self):
        if not (isinstance(self.kind, tuple) and self.kind or self.kind in OPTION_KINDS):
            raise TypeError(f"an option's kind is one of {', '.join(OPTION_KINDS)} or a tuple of words, "
                            f"got {self.kind!r}")


@dataclass(frozen=True)
class RunSpec:
    problem: str          # suite problem name (a row of the report)
    scene: str            # reference scene
    params: tuple         # scene parameters as sorted (key, value) pairs
    config: tuple = ()    # make_config keyword pairs
    label: str = "default"
    resolution: float = 0.0  # the ladder coordinate (n per unit length)
    variant: str = ""     # an external code's variant (a code file's [variants.NAME]), or none

    def key(self, adapter: str | None = None) -> str:
        """Cache key: the spec (and the adapter's ``module:object``, when one runs it)."""
        parts = ([VERSION, self.scene, self.params, self.config] + ([adapter] if adapter else [])
                 + ([self.variant] if self.variant else []))
        blob = json.dumps(parts, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def describe(self) -> str:
        return f"{self.problem}[{self.label}] n={self.resolution:g}"


def _config(run) -> dict:
    """A result's configuration as a dict."""
    return dict(map(tuple, run.get("spec", {}).get("config", ())))


def _global_twin(run, by_label):
    """The run of another row at the same resolution whose configuration is ``run``'s
    without the time-step choices (its global-step twin), or None. A negative control's
    ``fault`` is one of them: a seeded bug is judged against the correct global run."""
    ignored = ("timesteps", "timestep_limiter", "fault")
    want = {k: v for k, v in _config(run).items() if k not in ignored}
    for runs in by_label.values():
        for g in runs:
            if ("errors" in g and g.get("resolution") == run.get("resolution") and _config(g) == want
                    and dict(g.get("spec", {}).get("params", ())) == dict(run.get("spec", {}).get("params", ()))):
                return g
    return None


def spec(problem, scene, label="default", config=None, **params) -> RunSpec:
    """A :class:`RunSpec` whose ladder coordinate is the scene's ``n``."""
    return RunSpec(problem, scene, tuple(sorted(params.items())), tuple(sorted((config or {}).items())),
                   label, float(params.get("n", 0)))


class Monitor:
    """What a problem measures during a run, without changing its steps: ``observe`` is
    called at t = 0 and after every step with the particle state (anything with ``t``,
    ``x``, ``v``, ``m``, ``rho``, ``P``) and, for the reference solver, its
    :class:`reference.simulation.Simulation`; ``result`` is merged into the run's record."""

    def observe(self, state, sim=None):
        raise NotImplementedError

    def result(self) -> dict:
        return {}


class Problem:
    """One row family of the suite (see the module docstring). Class attributes declare
    the data; methods the behaviour, each with a default that most problems keep."""

    name = ""                 # the row family: results' "problem", the report's section
    family = ""               # the module's family: check/converge also accept it
    scene = ""                # the reference scene its runs use
    dim = 1                   # the set-up's dimension
    title = ""
    literature = ""
    band: Band | None = None  # the expected order; None only with ``unjudged`` saying why
    unjudged = ""
    momentum = True           # momentum conserved (to round-off, or the integrator's error)
    momentum_note = ""        # why momentum is not judged, when it is not
    angular_momentum = False  # angular momentum conserved to round-off (open multi-D domains)
    min_supports: float | None = None  # least resolved length in support radii for a fitted run
    resolved = "the shock radius"      # what that length is, for the reason
    other_codes: tuple = ()   # (code, particles, L1 rho) measured in the same set-up
    ranked: str | None = None  # the error key configurations are ranked by (multi-D tables)
    ranked_text: str | None = None  # how the work-precision plot names it, when not an L1
    error_text = "L1"         # what its judged error of rho, u, p is (value()), as the report names it
    region_per_file = False   # converge: each file's comparison region is its own (a tube's waves reach)
    individual_energy_factor: float | None = None  # individual steps: energy error at most this x global's
    cost_exponent = 1.0       # run time ~ resolution ** this, for scheduling the longest first
    full_only = False         # in the full tier, or when asked for
    has_profile = True        # runs carry a profile and L1s against the exact one
    series = False            # a foreign code is judged from a series of snapshots
    time_positive = True      # a foreign snapshot must be at t > 0 (an evolving exact solution)
    external_outputs = 1      # snapshots an external code writes after t = 0 (its monitors read them)
    ladder_is_cfl = False     # the ladder coordinate is 1/CFL, not the resolution
    default_gamma = 5.0 / 3.0
    options: dict = {}        # the parameters check, converge and the set-ups take: name -> Option(kind, help)
    # the stress studies' cases this problem's scene provides: study -> {label: scene
    # parameters} (``stress_full``: added or replaced with ``stress --full``)
    stress: dict = {}
    stress_full: dict = {}
    coordinate_help = ""      # what ``--region`` means for it

    # -- the runs ------------------------------------------------------------------
    def runs(self, tier: str) -> list[RunSpec]:
        raise NotImplementedError

    def spec(self, label="default", config=None, **params) -> RunSpec:
        return spec(self.name, self.scene, label, config, **params)

    def monitor(self, scene, ids=None) -> Monitor | None:
        """The measures taken during a run (``ids``: the particles' ids when the state
        carries none, as an adapter's driver keeps the scene's order)."""
        return None

    def for_code(self, params: dict, precision: str | None) -> dict:
        """The scene parameters an external code computing in ``precision`` (``single``,
        ``double`` or None: undeclared) runs: ``params``, or a set-up it can resolve (a
        sound wave's amplitude above single-precision round-off)."""
        return params

    def lattice_errors(self, scene, state, simulation=None, code=None, box=None) -> dict:
        """What a problem without a profile (``has_profile = False``) measures of a run's
        last ``state`` instead of L1s (with the reference's ``simulation``, or through an
        adapter's ``code`` in ``box``): ``{"errors": {...}, ...}`` merged into the run."""
        raise NotImplementedError

    def run_measures(self, scene, record: dict) -> dict:
        """Measures of a run of ``scene`` taken while it ran (``record``: the run's measures
        so far, its :meth:`monitor`'s among them), beside those of its last snapshot
        (:meth:`snapshot_measures`)."""
        return {}

    # -- the verdict -----------------------------------------------------------------
    # label -> the measured reason printed under that failing row (each problem's own)
    findings: dict = {}

    def value(self, run, q):
        """The judged quantity ``q`` of a run (a band quantity)."""
        return run.get("errors", {}).get(f"l1_{q}")

    def resolved_length(self, run) -> float | None:
        """The length a run must resolve for its order to count (a blast's shock radius),
        or None."""
        return None

    def supports(self, run) -> float | None:
        """The resolved length over the run's kernel support radius."""
        R, hs = self.resolved_length(run), run.get("support_radius")
        return None if not R or not hs else float(R) / float(hs)

    def rows(self, by_label: dict) -> list:
        """``(label, runs)`` of each report row (one per configuration)."""
        return sorted(by_label.items())

    def run_checks(self, run) -> list:
        """Checks of one run beyond conservation (a blast's shock position, a lattice at rest)."""
        return []

    def extra_checks(self, label, runs, by_label) -> list:
        """Checks of a row as a whole (Galilean invariance against another row)."""
        return []

    def judge(self, label, runs, by_label=None) -> RowVerdict:
        """Verdict of one row: fitted orders in the band, then per run its conservation,
        its own checks and the other codes' accuracy in the same set-up, then the row's
        own checks; no run may fail."""
        checks: list[Check] = []
        orders: dict = {}
        for r in runs:
            if "errors" not in r:
                checks.append(Check(f"run n={r.get('resolution', 0):g}", "fail",
                                    f"run failed: {r.get('failed', 'no result')}"))
        ok = [r for r in runs if "errors" in r]
        if self.band is not None:
            orders = self._order_checks(ok, checks)
        for r in ok:
            checks += self._conservation_checks(r) + self.run_checks(r)
            for code, npart, l1 in self.other_codes:
                if r.get("n") == npart:
                    mine = r["errors"]["l1_rho"]
                    checks.append(Check(f"accuracy vs {code} N={npart}", "pass" if mine <= 2.0 * l1 else "fail",
                                        f"L1 rho {mine:.2e} against {code}'s {l1:.1e} in the same setup (<= 2x)",
                                        mine))
        checks += self.extra_checks(label, runs, by_label or {label: runs})
        checks += self._individual_step_checks(label, ok, by_label or {label: runs})
        return RowVerdict(self.name, label, combine(checks), checks, orders)

    def _individual_step_checks(self, label, ok, by_label) -> list:
        """A row run with the reference's individual time steps, judged beyond momentum:

        * **the limiter**: when a particle starts a step of length ``L`` every neighbour has
          less than ``2^(k+1) L`` of its own still to go (Saitoh & Makino 2009's rule with
          ``k = 2``, see :mod:`verification.checks.timesteps`), watched after every sub-step;
        * **agreement with the global-step run** at the same resolution (the row whose
          configuration is this one's without ``timesteps``): both integrate the same
          semi-discrete equations, so they may differ only by the time integration's error.
          Bound: ``|L1 - L1_global| <= ((n_k+1 / n_k)^0.2 - 1) L1_global``, ``n_k+1 / n_k``
          the row's smallest ladder ratio: a smaller difference moves no local order by
          more than 0.2, the verdict's own tolerance of an order (5.9% for a ladder
          24-32-48, 14.9% for one doubling n);
        * **energy** (problems with :attr:`individual_energy_factor`: blasts into cold gas,
          where the limiter matters): the energy error at most that factor times the
          global-step run's."""
        if not ok or _config(ok[0]).get("timesteps") != "individual":
            return []
        out = []
        for r in ok:
            ratio, n = r.get("limiter_ratio"), self.resolution_text(r["resolution"])
            if ratio is not None:
                out.append(Check(f"limiter {n}", "pass" if ratio < LIMITER_BOUND else "fail",
                                 f"a neighbour still had {ratio:.3g} times the step of a particle starting one "
                                 f"(Saitoh & Makino 2009: below {LIMITER_BOUND:g})", ratio))
        res = sorted(r["resolution"] for r in ok)
        step = min((b / a for a, b in zip(res, res[1:]) if b > a), default=2.0)
        bound = step**0.2 - 1.0
        for r in ok:
            twin = _global_twin(r, by_label)
            if twin is None:
                continue
            n = self.resolution_text(r["resolution"])
            mine, theirs = r["errors"].get("l1_rho"), twin["errors"].get("l1_rho")
            if mine is not None and theirs:
                diff = abs(mine - theirs) / theirs
                out.append(Check(f"individual vs global {n}", "pass" if diff <= bound else "fail",
                                 f"L1 rho {mine:.4e} against the global-step run's {theirs:.4e}: {diff:.1%} apart "
                                 f"(<= {bound:.1%}, which moves no order by more than 0.2)", diff))
            factor = self.individual_energy_factor
            e, e_g = r.get("conservation", {}).get("energy"), twin.get("conservation", {}).get("energy")
            if factor is not None and e is not None and e_g:
                out.append(Check(f"energy vs global {n}", "pass" if e <= factor * e_g else "fail",
                                 f"energy error {e:.2e}, {e / e_g:.2f} times the global-step run's {e_g:.2e} "
                                 f"(<= {factor:g}; without the limiter ~100x)", e / e_g))
        return out

    def _order_checks(self, ok, checks) -> dict:
        band, orders = self.band, {}
        fit_runs, reason = ok, None
        if self.min_supports is not None:
            fit_runs = [r for r in ok if (self.supports(r) or 0.0) >= self.min_supports]
            if len(fit_runs) < 2:
                spans = ", ".join(f"n={r['resolution']:g}: {self.supports(r):.1f}" for r in ok if self.supports(r))
                reason = (f"{self.resolved} spans fewer than {self.min_supports:g} kernel support radii "
                          f"in all but {len(fit_runs)} run(s) ({spans})")
        for q in band.quantities:
            floors = {id(r): self.precision_floor(r, q) for r in fit_runs}
            resolved = [r for r in fit_runs if floors[id(r)] is None]
            pts = [(r["resolution"], self.value(r, q)) for r in resolved if self.value(r, q) is not None]
            n, err = [p[0] for p in pts], [p[1] for p in pts]
            order, se = fit_order(n, err) if len(pts) >= 2 else (None, None)
            orders[q] = {"order": order, "se": se, "local": local_orders(n, err), "resolutions": n,
                         "band": [band.lo, band.hi]}
            at_floor = [f"n={r['resolution']:g}: {floors[id(r)]}" for r in fit_runs if floors[id(r)] is not None]
            dropped = f"; left out at the precision floor: {'; '.join(at_floor)}" if at_floor else ""
            if reason is not None:
                checks.append(Check(f"order_{q}", "not asymptotic", reason))
            elif order is None and at_floor:
                checks.append(Check(f"order_{q}", "inconclusive",
                                    f"fewer than two runs above the precision floor ({'; '.join(at_floor)})",
                                    cause="inconclusive: precision: the error is not resolved above the noise "
                                          "the particles carry (the order checks give the numbers)"))
            elif order is None:
                checks.append(Check(f"order_{q}", "fail", "fewer than two runs with a finite, positive error"))
            else:
                sd = "" if se is None else f" ± {se:.2f}"
                status = band.status(order, se)
                cause = None
                if status == "above band":
                    finer = self.resolution_text(2 * max(n))
                    cause = (f"above band: faster than the method's order over this ladder (pre-asymptotic, or "
                             f"errors of opposite sign cancelling); a finer rung (n = {finer}) would settle it")
                checks.append(Check(f"order_{q}", status,
                                    f"order {order:.2f}{sd}, expected [{band.lo:g}, {band.hi:g}] ({band.source})"
                                    + dropped, order, cause=cause))
        return orders

    def precision_floor(self, run, q) -> str | None:
        """Why run ``run``'s error in ``q`` sits at the code's precision floor (and is left
        out of the fit), or None where it is resolved. Problems whose signal can approach
        round-off (a small-amplitude wave) say so from their measures."""
        return None

    def _conservation_checks(self, r) -> list:
        """Momentum (and, in an open domain, angular momentum) within the round-off of the
        code's arithmetic over its steps (:func:`verification.checks.precision.round_off_bound`).
        With individual time steps a pair's two kicks act at different times, so no exact
        law holds; a drift above round-off must then converge with the time step at the
        integrator's order (:meth:`_momentum_in_dt`)."""
        from verification.checks.precision import describe, round_off_bound, run_precision

        c, n, out = r.get("conservation", {}), f"n={r['resolution']:g}", []
        prec, _ = run_precision(r)
        steps, counted = (r["steps"], "steps") if r.get("steps") else (r.get("steps_estimate") or 1, "steps, estimated")
        bound = max(round_off_bound(prec, steps), FILE_ROUND_OFF * float(r.get("file_precision") or 0.0))
        why = f"round-off of {describe(r)} over {steps:.0f} {counted}: <= {bound:.1e}"
        if self.momentum and c.get("momentum") is not None:
            v = c["momentum"]
            individual = _config(r).get("timesteps") == "individual" or "code_file" in r
            if v <= bound or not individual:
                out.append(Check(f"momentum {n}", "pass" if v <= bound else "fail",
                                 f"momentum drift {v:.2e} of sum m(|v| + c) ({why})", v))
            else:
                out.append(self._momentum_in_dt(r, n, v, bound))
        if self.angular_momentum and c.get("angular_momentum") is not None:
            v = c["angular_momentum"]
            out.append(Check(f"angular momentum {n}", "pass" if v <= bound else "fail",
                             f"angular momentum drift {v:.2e} (open domain; {why})", v))
        return out

    def _momentum_in_dt(self, r, n, v, round_off) -> Check:
        """A momentum drift above round-off under individual time steps, judged by its
        convergence in the time step: the same run at CFL factors 1, 1/2 and 1/4
        (``momentum_dt``, made by the suite where the code takes ``$cfl``) must show the
        drift falling at first order or better (:data:`INTEGRATOR_BAND`), or reaching
        round-off at the smallest step."""
        ladder = r.get("momentum_dt")
        if not ladder or len(ladder.get("cfl", [])) < 2:
            return Check(f"momentum {n}", "inconclusive",
                         f"momentum drift {v:.2e} above <= {round_off:.1e} with individual time steps, and no "
                         "time-step ladder to judge its convergence (the code file's templates do not take $cfl)", v,
                         cause="no exact law holds for momentum under individual time steps; a CFL ladder is needed")
        cfl, drift = np.asarray(ladder["cfl"], float), np.asarray(ladder["drift"], float)
        text = ", ".join(f"{d:.1e}" for d in drift)
        if np.all(np.abs(drift - drift[0]) <= 1e-12 * abs(drift[0])):
            return Check(f"momentum {n}", "inconclusive",
                         f"momentum drift {v:.2e} with individual time steps, the same to 12 digits at CFL x 1, 1/2, "
                         f"1/4 ({text}): the three runs are one", v,
                         cause="the code did not take the CFL factor from its parameter file (is the parameter "
                               "read by this build?), so the drift's convergence in dt cannot be judged")
        bound = float(ladder.get("bound", 0.0))
        if drift[-1] <= bound:
            return Check(f"momentum {n}", "pass",
                         f"momentum drift {v:.2e} with individual time steps falls to round-off ({drift[-1]:.1e} <= "
                         f"{bound:.1e}) as the CFL factor halves twice (drifts {text})", v)
        order, se = fit_order(1.0 / cfl, drift)
        status = "fail" if order is None else INTEGRATOR_BAND.status(order, se)
        status = "pass" if status == "above band" else status
        shown = "none" if order is None else f"{order:.2f}" + ("" if se is None else f" ± {se:.2f}")
        return Check(f"momentum {n}", status,
                     f"momentum drift {v:.2e} with individual time steps converges in dt at order {shown} "
                     f"(drifts {text} at CFL x 1, 1/2, 1/4; expected >= {INTEGRATOR_BAND.lo:g}: "
                     f"{INTEGRATOR_BAND.source})", order)

    # -- the report ------------------------------------------------------------------
    def resolution_text(self, resolution) -> str:
        return f"{resolution:g}"

    def judged_text(self) -> str:
        """How the summary names an order that is not an L1's (empty for the L1s)."""
        return ""

    def summary_quantity(self) -> str | None:
        """The band quantity shown in the summary's order column, when not the L1s."""
        if self.band is None or set(self.band.quantities) <= {"rho", "u", "p"}:
            return None
        return self.band.quantities[0]

    def report_section(self, by_label, plots) -> list:
        """Markdown lines of the problem's own measurements (after its table), plots
        written into ``plots``."""
        return []

    def plot_convergence(self, by_label, path) -> bool:
        """The convergence plot of every configuration; False when the problem has none."""
        from verification.problems.figures import plot_l1_convergence

        plot_l1_convergence(self.title, by_label, path)
        return True

    def wants_work_precision(self, by_label) -> bool:
        return len(by_label) > 1

    # -- foreign snapshots --------------------------------------------------------------
    def snapshot_parameters(self, snap, given: dict, t: float, gamma: float, notes: list) -> dict:
        """The problem's parameters for ``snap``: each taken from the file where it
        determines it, else ``given`` (the command line), else the default; returns
        ``{name: (value, source)}``. A given value that disagrees with the file beyond
        the file's precision is used, with a warning appended to ``notes``."""
        raise NotImplementedError

    def setup_options(self, scene) -> dict:
        """The ``check`` options that describe ``scene``'s set-up, and ``region`` where it
        is compared on another region than the problem's default: how every run of the
        scene is judged, by the suite (which passes them) and by ``check`` of a snapshot
        that records its scene (sphverify's own), so that the two judge alike."""
        raise NotImplementedError(f"{self.name} declares no set-up options")

    def setup_mismatch(self, snap, t, gamma, params: dict) -> str | None:
        """Why ``snap`` is not this problem's set-up, so that its exact solution cannot apply
        (what the file shows against what the theory assumes: a blast's counter-pressure,
        a shock tube without a jump, a vortex that does not turn), or None. ``check``,
        ``converge`` and the suite refuse such a file with that one line instead of judging
        it against the wrong theory."""
        return None

    def compare_snapshot(self, snap, t, gamma, params: dict, region):
        """``(s, u, exact_rho, exact_u, exact_p, mask, curve, info)`` of ``snap`` against
        the exact solution (``params`` as :meth:`snapshot_parameters` gives them, values
        only; ``region`` the user's, or None for the problem's default)."""
        raise NotImplementedError

    def snapshot_measures(self, snap, result, params) -> dict:
        """The problem's measures of one foreign snapshot beyond the L1s (the suite's)."""
        return {}

    def measures_from_check(self, summary) -> dict:
        """The suite's measures of a run, from ``check``'s summary of its last snapshot
        (:meth:`snapshot_measures`'s, under the suite's names)."""
        return {k: summary[k] for k in summary.get("measured", ())}

    def series_measures(self, snaps, results, params) -> dict:
        """A series problem's measures of a foreign run from its snapshots in time."""
        return {}

    def converge_quantities(self) -> tuple:
        """The quantities ``converge`` fits an order to (``rho``, ``u``, ``p``: the L1s)."""
        return ("rho", "u", "p")

    def converge_band(self, dim) -> Band:
        """The band ``converge`` applies to a foreign ladder in ``dim`` dimensions."""
        if self.band is None:
            raise ValueError(f"no expected order is known for {self.name}: {self.unjudged}; "
                             "give --expect-order LO:HI")
        return self.band

    def reference_setup(self, study, snaps):
        """``[(scene parameters, the comparison region's volume)]`` for the reference's own
        ladder beside a foreign one (the same set-up at the same particle numbers; the
        volume gives each run's resolution as the files', ``(N_region / V_region)^(1/dim)``),
        or None where the reference has no such set-up."""
        return None

    def describe(self) -> str:
        return f"{self.name}: {self.title}"


REGISTRY: dict[str, Problem] = {}

_REQUIRED_TEXT = ("name", "family", "scene", "title", "literature")


def register(cls):
    """Class decorator: instantiate the problem, check that it declares every piece, and
    add it to :data:`REGISTRY` (in registration order: the report's order)."""
    p = cls()
    missing = [k for k in _REQUIRED_TEXT if not getattr(p, k)]
    if p.band is None and not p.unjudged:
        missing.append("band (or 'unjudged': why it has none)")
    if p.band is not None and not p.band.source:
        missing.append("the band's source")
    for tier in ("quick", "full"):
        try:
            if not p.runs(tier):
                missing.append(f"runs in the {tier} tier")
        except NotImplementedError:
            missing.append("runs(tier)")
            break
    for method in ("snapshot_parameters", "compare_snapshot"):
        if getattr(type(p), method) is getattr(Problem, method):
            missing.append(f"{method} (a foreign snapshot's comparison)")
    if type(p).setup_options is Problem.setup_options:
        missing.append("setup_options (its scene's set-up as check options)")
    if not p.has_profile and type(p).lattice_errors is Problem.lattice_errors:
        missing.append("lattice_errors (what a problem without a profile measures)")
    if p.series and (type(p).series_measures is Problem.series_measures or type(p).monitor is Problem.monitor):
        missing.append("series_measures and a monitor (a problem measured over time)")
    from reference.scenes import SCENES

    if p.scene and p.scene not in SCENES:
        missing.append(f"a registered scene (no scene {p.scene!r} in reference.scenes.SCENES)")
    bad = [k for k, o in p.options.items() if not isinstance(o, Option)]
    if bad:
        missing.append(f"a kind and help for its options {', '.join(bad)} (Option)")
    if missing:
        raise TypeError(f"problem {cls.__name__} ({p.name or '?'}) is incomplete: it lacks {', '.join(missing)}")
    kinds = option_kinds()
    clash = [k for k, o in p.options.items() if k in kinds and kinds[k] != o.kind]
    if clash:
        raise TypeError(f"problem {p.name!r}: the option(s) {', '.join(clash)} take another kind in another "
                        "problem (one flag, one kind)")
    if p.name in REGISTRY:
        raise TypeError(f"problem {p.name!r} is registered twice")
    REGISTRY[p.name] = p
    return cls


def option_kinds() -> dict:
    """``{option: kind}`` over the registered problems (one flag for each, one kind)."""
    return {k: o.kind for p in REGISTRY.values() for k, o in p.options.items()}


def unregister(name: str) -> None:
    """Remove a problem (tests register throwaway problems)."""
    REGISTRY.pop(name, None)


# -- helpers the problem modules share -------------------------------------------------
def parameter(name, given, inferred, default, precision, notes, what=None):
    """``(value, source)`` of one parameter: the command line's when given (with a warning
    in ``notes`` when it disagrees with the file's ``inferred`` value beyond the file's
    ``precision``), else the file's (the default itself where the two agree to that
    precision: set-ups use round values), else the default."""
    what = what or name
    if given is not None:
        if inferred is not None and np.any(np.abs(np.asarray(given, float) - np.asarray(inferred, float))
                                           > precision):
            notes.append(f"--{name.replace('_', '-')} {_show(given)} disagrees with the file, which gives "
                         f"{what} = {_show(inferred)} (precision {precision:.1e}); using the given value")
        return given, "flag"
    if inferred is not None:
        # a value the file agrees with to its precision is the set-up's own round value
        same = np.all(np.abs(np.asarray(inferred, float) - np.asarray(default, float)) <= precision)
        return (default if same else inferred), "file"
    return default, "default"


def _show(v):
    if isinstance(v, (tuple, list, np.ndarray)):
        return "(" + ", ".join(f"{float(x):.6g}" for x in v) + ")"
    return f"{float(v):.6g}"


def run_parameter(run, key, default=None):
    """A scene parameter a run was made with: the one it was run at (``run_params``, where
    a code's build or precision changed it), else its spec's."""
    return (run.get("run_params") or {}).get(key, dict(run.get("spec", {}).get("params", ())).get(key, default))


def given_vector(given, name, dim):
    """A vector option (``--centre``) as a tuple of ``dim`` values, or None when not given;
    a vector of another length is bad input."""
    v = given.get(name)
    if v is None:
        return None
    if len(v) != dim:
        raise ValueError(f"--{name}: {len(v)} value(s) given for a {dim}-D snapshot (give {dim})")
    return tuple(float(x) for x in v)


def finest_with(by_label, key) -> dict:
    """``{label: the finest run holding key}`` over the configurations that have one."""
    out = {}
    for label, runs in by_label.items():
        held = [r for r in runs if key in r]
        if held:
            out[label] = max(held, key=lambda r: r["resolution"])
    return out


FILE_ROUND_OFF = 2  # a total summed from stored values is off by at most their precision times its scale, in each of two snapshots
