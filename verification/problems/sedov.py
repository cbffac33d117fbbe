"""The Sedov-Taylor blast: the suite's rows ``sedov2d``, ``sedov2d_dt`` (the energy error
against the time step) and ``sedov3d``, and the comparison of another code's blast.

Exact solution: Kamm & Timmes (2007) (:mod:`analytic.sedov`), ambient pressure zero. In
planar geometry ``E`` is the energy per unit area of one half-space, so a slab holding
``E_total`` has ``E = E_total / 2``; in 2-D it is per unit length.

**Not asymptotic.** A blast converges at its asymptotic order only once the shock radius
spans many smoothing lengths: SPH spreads a shock over about two kernel support radii,
which must be a small part of ``R``. Runs with ``R < 8`` support radii are left out of
the fits; a row left with fewer than two runs is "not asymptotic" (its band is not
applied and the summary says so, with the numbers). Blasts are also judged where they
are not asymptotic: the density peak of every run must lie within one kernel support
radius of the exact shock radius (a wrong energy or equation of state moves it further).

Foreign snapshots: radial profiles about the blast centre, region ``r <= 0.45 L`` in a
box of side L (``1.2 R`` without a box). What the file determines, and is read from it:
the ambient density (the box's mass over its volume; without a box, the mass over the
volume of the box the particles fill, never the code's own densities, which are what is
judged: the median density of the ambient gas only where the particles fill no box,
with a note), the ambient pressure (the median pressure of the ambient gas, the tenth of
the particles at the lowest pressure, wherever the blast is centred), the blast energy (the run's total energy, which the code
conserves, less the ambient thermal energy; halved in 1-D for the half-space
convention) and the centre (the excess-energy-weighted mean position, a circular mean
in a periodic box). SWIFT's SedovBlast examples put E = 1 in the whole box: read from the
file, a 1-D run is compared with E = 0.5, as Kamm & Timmes count it. The solution has
no counter-pressure: where the file's ambient pressure exceeds 1% of the exact shock's
post-shock pressure ``2 rho0 Rdot^2 / (gamma + 1)``, a note says that it does not describe
the flow (a shock tube judged as a blast, say).
"""
from __future__ import annotations

import numpy as np

from verification.checks.check import box_centre, radial, radial_comparison
from verification.checks.verdict import Band, Check, fit_order
from verification.problems.base import Option, Problem, given_vector, parameter, register
from verification.problems.shared import CONFIGS, SHOCK

# the ambient pressure, as a fraction of the exact post-shock pressure, above which a
# comparison with the pressureless solution says it does not apply (a note), and above
# which it is refused: at 10% the shock's speed is off by several per cent (the strong-shock
# jump conditions hold to O(p0 / p_shock)), more than the quick tier's errors
COUNTER_PRESSURE = 0.01
REFUSED_COUNTER_PRESSURE = 0.1
# the blast expands into gas at rest: ambient gas moving at over this fraction of the exact
# post-shock speed (an inflow, a shock tube's flow) is another problem
REFUSED_AMBIENT_SPEED = 0.1
LEAPFROG = Band(1.7, 2.5, ("energy",), "kick-drift-kick leapfrog: energy error O(dt^2)")


class SedovFamily(Problem):
    family = "sedov"
    scene = "sedov"
    band = SHOCK
    min_supports = 8.0
    resolved = "the shock radius"
    # a blast into cold gas with individual steps: the limiter's test (Saitoh & Makino 2009).
    # Measured with it 1.4-2.7 times the global-step run's energy error (2-D n = 24-48,
    # 3-D 16-24); without it 76-760 times
    individual_energy_factor = 5.0
    options = {"energy": Option("positive",
                                "sedov blast energy, Kamm & Timmes convention (default: the file's total energy less the ambient thermal energy)"),
               "rho0": Option("positive", "ambient density (default: from the file)"),
               "p0": Option("non_negative", "ambient pressure (default: from the file)"),
               "centre": Option("vector", "centre X,Y[,Z] (default: from the file's energy, else the box centre)")}
    coordinate_help = "r"

    def resolved_length(self, run):
        return run.get("errors", {}).get("shock_radius_exact")

    def run_checks(self, r):
        e = r["errors"]
        R, R_sph, hs = e.get("shock_radius_exact"), e.get("shock_radius"), r.get("support_radius")
        if not (R and R_sph is not None and hs):
            return [Check(f"shock position n={r['resolution']:g}", "fail", "the run records no shock position")]
        off = abs(R_sph - R)
        return [Check(f"shock position n={r['resolution']:g}", "pass" if off <= hs else "fail",
                      f"density peak at r = {R_sph:.4f} against the exact shock at {R:.4f}: "
                      f"{off:.4f} off, within one kernel support radius ({hs:.4f}) required", off)]

    # -- foreign snapshots ----------------------------------------------------------------
    def setup_options(self, scene):
        return {"energy": scene.energy, "rho0": scene.rho0, "p0": scene.p0, "centre": (0.5,) * scene.dim}

    def snapshot_parameters(self, snap, given, t, gamma, notes):
        u = snap.u if snap.u is not None else snap.P / ((gamma - 1.0) * snap.rho)
        periodic = bool(snap.periodic) and snap.box is not None
        centre0 = box_centre(snap)
        outer, p0 = _ambient(snap)
        if periodic:
            rho0 = float(np.sum(snap.m) / np.prod(snap.box))
        else:  # the set-up's mass per volume, not the code's densities (which are judged)
            rho0 = _filled_box_density(snap, float(np.median(snap.rho[outer])), notes)
        volume = float(np.prod(snap.box)) if periodic else float(np.sum(snap.m / snap.rho))
        e = u + 0.5 * np.einsum("nd,nd->n", snap.v, snap.v)
        E_total = float(np.sum(snap.m * e))
        E_blast = (E_total - p0 * volume / (gamma - 1.0)) * (0.5 if snap.dim == 1 else 1.0)
        excess = np.maximum(e - p0 / ((gamma - 1.0) * rho0), 0.0) * snap.m
        centre = None
        if excess.sum() > 0:
            if periodic:
                lo = snap.box_lower if snap.box_lower is not None else np.zeros(snap.dim)
                ang = 2 * np.pi * (snap.x - lo) / snap.box
                mean = np.arctan2(excess @ np.sin(ang), excess @ np.cos(ang))
                centre = lo + np.mod(mean, 2 * np.pi) / (2 * np.pi) * snap.box
            else:
                centre = excess @ snap.x / excess.sum()
        prec = 8.0 * snap.precision
        out = {"energy": parameter("energy", given.get("energy"), E_blast if E_blast > 0 else None, 1.0,
                                   prec * E_total, notes, "the blast energy"),
               "rho0": parameter("rho0", given.get("rho0"), rho0, 1.0, prec * rho0, notes, "the ambient density"),
               "p0": parameter("p0", given.get("p0"), p0, 0.0, prec * max(p0, 1e-300) + float(np.ptp(snap.P[outer])),
                               notes, "the ambient pressure"),
               "centre": parameter("centre", given_vector(given, "centre", snap.dim), None if centre is None else tuple(centre),
                                   tuple(centre0), 1e-3 * float(np.min(snap.box)) if snap.box is not None else 1e-3,
                                   notes, "the blast centre")}
        if E_blast <= 0 and given.get("energy") is None:
            notes.append("the file's total energy does not exceed the ambient thermal energy: the blast energy "
                         "defaults to 1")
        return out

    def _shock_radius(self, snap, t, gamma, params):
        """The exact shock's radius ``R``; it moves at ``Rdot = 2 R / ((nu + 2) t)``, the gas
        behind it at ``2 Rdot / (gamma + 1)`` under a pressure ``2 rho0 Rdot^2 / (gamma + 1)``."""
        from analytic import sedov

        sol = sedov.solve(gamma=gamma, nu=snap.dim, energy=float(params["energy"]), rho0=float(params["rho0"]))
        return float(sol.shock_radius(t))

    def setup_mismatch(self, snap, t, gamma, params):
        # the file's own ambient pressure as well as the parameter: a spread ambient gas
        # (a shock tube's low-pressure tenth spans its rarefaction) rounds p0 to the set-up's 0
        p0 = max(float(params["p0"]), _ambient(snap)[1] if snap.P is not None else 0.0)
        R = self._shock_radius(snap, t, gamma, params)
        v_shock = 4.0 * R / ((snap.dim + 2) * t * (gamma + 1.0))  # the post-shock speed, 2 Rdot / (gamma + 1)
        p_shock = 0.5 * (gamma + 1.0) * float(params["rho0"]) * v_shock**2  # 2 rho0 Rdot^2 / (gamma + 1)
        if p_shock > 0 and p0 > REFUSED_COUNTER_PRESSURE * p_shock:
            return (f"the ambient pressure ({p0:.4g}) is {p0 / p_shock:.0%} of the exact shock's post-shock pressure "
                    f"({p_shock:.4g}); the Sedov-Taylor solution assumes none (above {REFUSED_COUNTER_PRESSURE:.0%} "
                    "it does not describe the flow: a shock tube or a weak blast?)")
        outer, _ = _ambient(snap)
        v_outer = float(np.sqrt(np.mean(np.einsum("nd,nd->n", snap.v[outer], snap.v[outer]))))
        if v_shock > 0 and v_outer > REFUSED_AMBIENT_SPEED * v_shock:
            return (f"the ambient gas moves (rms speed {v_outer:.3g}, {v_outer / v_shock:.0%} of the exact post-shock "
                    f"speed {v_shock:.3g}): the Sedov-Taylor blast expands into gas at rest (an inflow, a shock "
                    "tube's flow?)")
        return None

    def compare_snapshot(self, snap, t, gamma, params, region):
        from analytic import sedov  # (and mpmath, 0.05 s): imported only for blasts

        sol = sedov.solve(gamma=gamma, nu=snap.dim, energy=float(params["energy"]), rho0=float(params["rho0"]))
        R = float(sol.shock_radius(t))
        rmax = 0.45 * float(np.min(snap.box)) if snap.box is not None else 1.2 * R
        info = {"shock_radius": R}
        # the exact solution has no counter-pressure: it describes a blast only while the
        # ambient pressure is a small part of the strong shock's, 2 rho0 Rdot^2 / (gamma + 1)
        # with Rdot = 2 R / ((nu + 2) t)
        p0 = float(params["p0"])
        p_shock = 2.0 * float(params["rho0"]) * (2.0 * R / ((snap.dim + 2) * t)) ** 2 / (gamma + 1.0)
        if p_shock > 0 and p0 > COUNTER_PRESSURE * p_shock:
            info["notes"] = [f"the ambient pressure ({p0:.4g}) is {p0 / p_shock:.1%} of the exact "
                             f"shock's post-shock pressure ({p_shock:.4g}): the Sedov-Taylor solution assumes "
                             "none and does not describe this flow (is this a blast?)"]
        return radial_comparison(snap, params["centre"], lambda r: sol.profile(r, t), rmax, region, "v_r", info)

    def snapshot_measures(self, snap, result, params):
        from verification.checks.errors import shock_position

        return {"shock_radius": result.summary["shock_radius"],  # the exact one, beside the particles'
                "shock_radius_sph": shock_position(result.s, snap.rho, snap.m / snap.rho, result.region)}

    def measures_from_check(self, summary):
        return {"shock_radius_exact": summary["shock_radius"], "shock_radius": summary["shock_radius_sph"]}




_SEDOV2D = ("the blast's L1 rho converges at ~0.5 over n = 64-192 (where the shock spans 8-24 supports), "
            "below the band's 0.6: the local orders (default 0.58, 0.77, 0.14) fall as the error at the shock "
            "shrinks and the centre's, where the exact density vanishes and SPH's cannot (binned L1 0.063 at "
            "n = 128, 0.067 at 192), takes over; the energy error also grows with n (0.37% at 64, 0.56% at 192; "
            "the energy is deposited over a fixed number of spacings, so the initial hot spot shrinks as n grows)")

# the filled box's density is taken as the set-up's where it agrees with the code's own
# outer densities to this: exact for a cubic lattice (a code 1% off is charged its 1%), but
# a close-packed lattice's box is over-estimated by about a spacing (Phantom's Sedov set-up:
# 0.93 at npartx = 16, 0.977 at 48, against its median 0.998), and particles that fill a
# ball fill no box; beyond it the code's outer density is used, with a note
FILLED_BOX = 0.02


def filled_box_volume(x) -> float:
    """The volume of the box that particles on a lattice (or a glass) fill, from their
    extent alone: each side is its extent plus one spacing ``a``, with ``a^dim`` the volume
    per particle, solved as a fixed point (exact for a cubic lattice: ``n`` planes span
    ``(n - 1) a``)."""
    x = np.asarray(x, float)
    n, dim = x.shape
    extent = np.ptp(x, axis=0)
    a = float(np.prod(extent) / n) ** (1.0 / dim) if np.all(extent > 0) else 0.0
    for _ in range(50):
        a = float(np.prod(extent + a) / n) ** (1.0 / dim)
    return float(np.prod(extent + a))


def _ambient(snap):
    """The ambient gas, the tenth of the particles at the lowest pressure (the blast's
    pressure exceeds the ambient everywhere inside its shock, wherever it is centred), and
    its median pressure."""
    outer = snap.P <= np.quantile(snap.P, 0.1)
    return outer, float(np.median(snap.P[outer]))


def _filled_box_density(snap, outer_rho, notes) -> float:
    """A boxless blast's ambient density: the mass over the volume its particles fill
    (:func:`filled_box_volume`), so that a code whose densities are off is not judged
    against its own; the code's outer density where the particles do not fill a box."""
    rho = float(np.sum(snap.m)) / filled_box_volume(snap.x)
    if abs(rho / outer_rho - 1.0) > FILLED_BOX:
        notes.append(f"the particles' mass over the box they span, {rho:.4g}, is {abs(rho / outer_rho - 1.0):.1%} "
                     f"from the ambient gas's density {outer_rho:.4g} (not a cubic lattice filling a box): the "
                     "ambient density is the code's own")
        return outer_rho
    return rho


@register
class Sedov2D(SedovFamily):
    # the measured reason printed under each failing row (a row keeps failing until the
    # method, not the band, changes)
    findings = {label: _SEDOV2D for label in ("default", "energy", "individual", "balsara")}
    name = "sedov2d"
    stress = {"limiter": {"blast": dict(dim=2, n=48, p0=1e-6, t_end=0.05)}}
    stress_full = {"limiter": {"blast": dict(dim=2, n=64, p0=1e-6, t_end=0.05)}}
    dim = 2
    title = "Sedov-Taylor blast, 2-D (gamma 5/3, shock at r = 0.3)"
    literature = "~1 or below in density L1 (shock-dominated; e.g. Rosswog 2015)"
    ranked = "l1_rho"
    cost_exponent = 2

    def runs(self, tier):
        # full tier: the default to n = 192, where the shock radius spans 8-24 kernel supports
        # (the fit's runs; 64 is the first with 8.1), the others to 96
        full, specs = tier == "full", []
        for label in ("default", "balsara", "energy", "individual", "wendland6_ngb100"):
            ladder = ((24, 32, 48, 64, 96) + ((128, 192) if label == "default" else ())) if full else (24, 32, 48)
            specs += [self.spec(label, CONFIGS[label], dim=2, n=n) for n in ladder]
        return specs


@register
class SedovDt(SedovFamily):
    """The energy error against the time step (CFL factor) at fixed n: the ladder
    coordinate is 1/CFL, so the order is the order in the time step."""

    name = "sedov2d_dt"
    dim = 2
    title = "Sedov-Taylor blast, 2-D, n = 24: energy error against the time step (CFL 0.1, 0.05, 0.025)"
    literature = ("the leapfrog's energy error falls as dt^2 (the order shown is the order in dt); entropy and "
                  "thermal-energy formulations both, and individual time steps too, where the inactive "
                  "neighbours' density, h and grad-h factor are predicted to second order (an error there is "
                  "first order: the grad-h factor held fixed gave order 1.4, a density predicted with the wrong "
                  "sign 1.0). CFL 0.3 is pre-asymptotic for the thermal-energy formulation "
                  "(measured local orders 0.9, 1.6, 1.8, 1.9 from CFL 0.3 to 0.019), hence the ladder 0.1-0.025")
    band = LEAPFROG
    min_supports = None
    ladder_is_cfl = True

    def runs(self, tier):
        from verification.problems.base import RunSpec

        return [RunSpec(self.name, self.scene, (("dim", 2), ("n", 24)),
                        tuple(sorted({**CONFIGS[label], "cfl": cfl}.items())), label, 1.0 / cfl)
                for label in ("default", "energy", "individual") for cfl in (0.1, 0.05, 0.025)]

    def value(self, run, q):
        return run.get("conservation", {}).get("energy") if q == "energy" else super().value(run, q)

    def resolution_text(self, resolution):
        return f"CFL {1.0 / resolution:g}"

    def judged_text(self):
        return "energy in dt"

    def plot_convergence(self, by_label, path):
        """The energy error against the CFL factor, with the fitted order and slope 2."""
        from verification.output.plotting import pyplot, save_png

        plt = pyplot()
        fig, ax = plt.subplots(figsize=(6.5, 4.2), constrained_layout=True)
        for k, (label, runs) in enumerate(sorted(by_label.items())):
            ok = [r for r in runs if "conservation" in r]
            x = np.array([r["resolution"] for r in ok])
            e = np.array([r["conservation"]["energy"] for r in ok])
            order, _ = fit_order(x, e)
            ax.loglog(1.0 / x, e, "o-", color=f"C{k}", label=f"{label}: order {order:.2f} in dt" if order else label)
            if label == "default" and ok:  # the expected slope 2 through the finest default run
                ax.loglog(1.0 / x, e[-1] * (x / x[-1]) ** -2.0, ":", color="0.5", label="slope 2")
        ax.set_xlabel("CFL factor (time step)")
        ax.set_ylabel("max |E - E0| / |E0|")
        ax.set_title(self.title, fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        save_png(fig, path)
        return True

    def converge_band(self, dim):
        return SHOCK  # a foreign ladder of blasts is judged in space: the time-step ladder is the suite's


@register
class Sedov3D(SedovFamily):
    name = "sedov3d"
    dim = 3
    title = "Sedov-Taylor blast, 3-D (gamma 5/3, shock at r = 0.3)"
    literature = ("~1 or below (shock-dominated); the quick tier's 12-24 particles per unit length put only 3-7 "
                  "kernel supports inside the shock radius, which is pre-asymptotic (the fitted order there is not "
                  "meaningful; `--full` goes to 48)")
    ranked = "l1_rho"
    cost_exponent = 3

    def runs(self, tier):
        full = tier == "full"
        specs = [self.spec("default", {}, dim=3, n=n) for n in ((16, 24, 32) if full else (12, 16, 24))]
        # individual steps: a fraction of the particle updates (the cold gas sleeps), so the
        # full tier reaches 96^3 (~885 000 particles, 25 min here), where the shock radius spans
        # 11.8 kernel supports; 72^3 spans 8.9 (64^3 only 7.9: the fit needs 8)
        return specs + [self.spec("individual", CONFIGS["individual"], dim=3, n=n)
                        for n in ((16, 24, 32, 48, 72, 96) if full else (12, 16, 24))]

