"""Linear sound waves: the suite's rows ``soundwave1d``, ``soundwave2d`` and
``soundwave3d`` (along a lattice axis and along its diagonal), their phase and damping,
and the comparison of another code's wave.

Exact solution: :mod:`analytic.soundwave`, a travelling wave. In 1-D on a lattice the
error falls at second order (the kernel's truncation error, no E0 error) until the
wave's O(A^2) nonlinear floor. In 2-D/3-D at fixed neighbour number SPH does not
converge formally; the band asks that the error falls. Along a lattice axis the
compressed lattice's density bias shifts the sound speed by a fixed amount with every
kernel tried (order ~0 from n = 16): the band is kept and those rows fail, because a code
that converges there is better, not differently judged.

Relative amplitude per dimension (:data:`WAVE_AMPLITUDE`), chosen so that two floors lie
far below the finest run's error: the nonlinear distortion after one period (an absolute
error ~2.6 A^2 c in v, which at A = 1e-4 floored the 1-D velocity error at n = 128) and
the kernel's density bias on a lattice, which does not scale with A (~1.5e-7 for the
2-D cubic spline at eta 2.3718; it would dominate a 2-D wave of amplitude 1e-6).

**What is judged is the wave** (:func:`wave_errors`). Density, velocity and pressure are
each fitted, by least squares over the particles, with a constant, the wave's mode and
its first two harmonics; the constant is the code's own mean state, which the wave
rides on and which is removed. The judged error of ``q`` is the complex distance of
the fitted mode from the exact one's (fitted the same way at the same points), over the
exact mode's amplitude: ``|z_q - z_q,exact| / |z_q,exact|``, which holds the wave's
amplitude error (its damping) and its phase error (its sound speed), and nothing else.
Not in it: the lattice bias of the code's density estimate (the fitted constant against
the box's mean density, a choice of kernel and eta that does not scale with the wave,
reported as ``lattice_bias_rho``), the O(A^2) harmonics of the wave's steepening, and the
particles' noise. In 1-D on a lattice the mode error falls at second order (the kernel's
dispersion error); it is what the particle L1 of ``rho`` measured too wherever the mean
state was unbiased.

**Precision.** The residual of that fit, the particles' scatter about the fitted wave, is
the noise the mode is measured through (a single-precision code's round-off in ``rho`` and
``u``, a glass's disorder); it gives the mode's standard error from the fit's own
covariance, and ``wave_*_floor`` is three of those over the exact amplitude. A run whose
wave error is within :data:`FLOOR_MARGIN` (3) times its floor is left out of the fitted
order (the noise could move its error by a third, its order by 0.4): the order is
judged on the resolved runs, and a row with fewer than two is *inconclusive: precision*,
with the numbers. A code that computes in single precision is run at a resolvable
amplitude (:data:`AMPLITUDE_FOR`, 1e-3: the mode's nonlinear change after one period,
``1 - 2 J1(b)/b ~ b^2/8`` with ``b = pi (gamma+1) A``, is 1e-5 of it, far below the
finest run's error), where the reference, in double, keeps 1e-6.

Foreign snapshots (a periodic box of side L): the file determines the mean density (the
box's mass over its volume), the mean pressure, the direction and the wavelength (of the
candidates along x with 1 to 4 wavelengths per box and along the box's diagonal, the one
whose fitted velocity amplitude is largest). The amplitude at a later time is the initial
one times the scheme's damping, which is what the comparison measures: it is read as the
measured amplitude rounded to one significant figure (amplitudes are set as round
numbers), with a note; ``--amplitude`` sets it.
"""
from __future__ import annotations

import math

import numpy as np

from verification.checks.check import SnapshotComparison
from verification.checks.precision import FLOOR_MARGIN, above_floor
from verification.problems.base import Option, Problem, parameter, register, run_parameter
from verification.problems.shared import CONFIGS, SMOOTH_1D, SMOOTH_MULTID

WAVE_AMPLITUDE = {1: 1e-6, 2: 1e-4, 3: 1e-4}

# the largest relative amplitude judged against the linear solution: it drops terms of the
# amplitude's order relative to the wave, and a wave this large steepens into a shock
# within about a period (its shock forms at t_s = wavelength / (pi (gamma + 1) A c0))
LINEAR_AMPLITUDE = 0.1


# the amplitude a code computing in single precision is run at, per dimension (its error
# must stand clear of float32 round-off; see the module docstring)
AMPLITUDE_FOR = {"single": {1: 1e-3, 2: 1e-3, 3: 1e-3}}


def mode_fit(s, q, wavelength) -> dict:
    """Least-squares fit of ``q(s)`` with a constant, the mode ``a sin(ks) + b cos(ks)``
    and two harmonics: ``mean``, ``z = b + i a``, the standard error ``se`` of ``z``
    (from the residuals and the fit's covariance) and ``resid`` (rms)."""
    k = 2 * np.pi / wavelength
    s, q = np.asarray(s, float), np.asarray(q, float)
    cols = [np.ones_like(s)]
    for j in (1, 2, 3):
        cols += [np.sin(j * k * s), np.cos(j * k * s)]
    A = np.stack(cols, axis=1)
    coef, *_ = np.linalg.lstsq(A, q, rcond=None)
    resid = q - A @ coef
    dof = max(q.size - A.shape[1], 1)
    sigma2 = float(resid @ resid) / dof
    cov = sigma2 * np.linalg.pinv(A.T @ A)
    return {"mean": float(coef[0]), "z": complex(coef[2], coef[1]), "se": float(np.sqrt(cov[1, 1] + cov[2, 2])),
            "resid": float(np.sqrt(sigma2))}


def wave_errors(s, values, exact, wavelength) -> dict:
    """The wave's errors of a state (``values`` and ``exact``: ``rho``, ``u``, ``p`` at
    the particles' coordinate ``s`` along the wave): per quantity the mode error
    ``wave_q``, its noise floor ``wave_q_floor``, and the code's mean state against the
    exact one (``lattice_bias_rho``: the density estimate's bias on the lattice; also
    for ``p``); with the velocity's amplitude ratio (damping) and phase error (sound
    speed: a lag ``dphi`` after time ``t`` means ``c_measured / c = 1 - dphi / (k c t)``)."""
    out = {}
    for q in ("rho", "u", "p"):
        got, want = mode_fit(s, values[q], wavelength), mode_fit(s, exact[q], wavelength)
        scale = abs(want["z"])
        out[f"wave_{q}"] = float(abs(got["z"] - want["z"]) / scale)
        out[f"wave_{q}_floor"] = float(3.0 * got["se"] / scale)
        out[f"wave_{q}_scatter"] = float(got["resid"] / scale)  # the particles' rms scatter about the fit
        if q != "u":
            out[f"lattice_bias_{q}"] = float(got["mean"] / want["mean"] - 1.0)
        else:
            out["amplitude_ratio"] = float(abs(got["z"]) / scale)
            out["phase_error"] = float(np.angle(got["z"] / want["z"]))
    return out


def wave_phase_and_damping(s, u, u_exact, wavelength) -> dict:
    """The velocity's amplitude ratio and phase error alone (see :func:`wave_errors`)."""
    got, want = mode_fit(s, u, wavelength)["z"], mode_fit(s, u_exact, wavelength)["z"]
    return {"amplitude_ratio": float(abs(got) / abs(want)), "phase_error": float(np.angle(got / want))}


def _fit(s, q, wavelength) -> complex:
    """``b + i a`` of the fitted mode of ``q`` (:func:`mode_fit`)."""
    return mode_fit(s, q, wavelength)["z"]


class SoundWaveFamily(Problem):
    family = "soundwave"
    scene = "soundwave"
    band = SMOOTH_MULTID
    ranked = "l1_u"
    options = {"amplitude": Option("positive",
                                   "sound wave relative amplitude (default: the file's, rounded to one figure)"),
               "wavelength": Option("positive", "sound wave wavelength (default: from the file)"),
               "rho0": Option("positive", "mean density (default: the box's mass over its volume)"),
               "p0": Option("non_negative", "mean pressure (default: the file's)"),
               "direction": Option(("x", "diagonal"), "sound wave direction, x or diagonal (default: from the file)")}
    coordinate_help = "x (or the distance along the diagonal)"
    error_text = "the wave's mode error"
    time_positive = False  # the linear solution holds from t = 0: a file of the initial conditions is judged too

    def wave(self, n, label="default", config=None, **kw):
        return self.spec(label, config or {}, dim=self.dim, n=n, amplitude=WAVE_AMPLITUDE[self.dim], **kw)

    def value(self, run, q):
        """The judged error: the wave's mode error (:func:`wave_errors`), not the particle L1."""
        return run.get("errors", {}).get(f"wave_{q}")

    def precision_floor(self, run, q):
        e = run.get("errors", {})
        err, floor = e.get(f"wave_{q}"), e.get(f"wave_{q}_floor")
        if err is None or above_floor(err, floor):
            return None
        from verification.checks.precision import describe

        from verification.checks.precision import EPS, run_precision

        amp = float(run_parameter(run, "amplitude", 0.0) or 0.0)
        scatter = e.get(f"wave_{q}_scatter")
        text = (f"wave error {err:.2e} within {FLOOR_MARGIN:g}x its noise floor {floor:.2e} ({describe(run)}, "
                f"amplitude {amp:g}")
        if scatter is not None and amp > 0:
            # the scatter in units of the arithmetic's round-off of the field (|rho| ~ rho0, |u| ~ A c)
            unit = EPS[run_precision(run)[0]] / (amp if q != "u" else 1.0)
            text += (f"; the particles scatter about the wave by {scatter:.1e} of its amplitude, "
                     f"{scatter / unit:.1e} round-off units: "
                     + ("round-off itself" if scatter <= 100 * unit else "disorder grown from round-off or noise"))
        return text + ")"

    def plot_convergence(self, by_label, path):
        """The judged errors: the wave's mode error of density, velocity and pressure."""
        from verification.problems.figures import plot_l1_convergence

        plot_l1_convergence(self.title + " (mode error, mean state removed)", by_label, path,
                            keys=("wave_rho", "wave_u", "wave_p"), what="mode error")
        return True

    def for_code(self, params, precision):
        """A code computing in ``precision`` runs the wave at a resolvable amplitude."""
        amp = AMPLITUDE_FOR.get(precision or "double", {}).get(self.dim)
        return params if amp is None else {**params, "amplitude": max(float(params.get("amplitude", 0)), amp)}

    def report_section(self, by_label, plots):
        waves = [(label, r) for label, runs in sorted(by_label.items()) for r in runs
                 if "amplitude_ratio" in r.get("errors", {})]
        if not waves:
            return []
        lines = ["### The wave: mode error, phase, damping and the lattice's bias", "",
                 "Density, velocity and pressure are each fitted with a constant, the wave's mode and two harmonics "
                 "after one period; the judged error is the fitted mode's distance from the exact one's over its "
                 "amplitude (`wave_rho`, `wave_u`: damping and phase together), with the code's own mean state "
                 "removed. The velocity's amplitude ratio measures the damping, its phase difference the "
                 "sound-speed error (a phase error dphi after one period is a relative sound-speed error of about "
                 "dphi / 2 pi). The lattice bias is the fitted mean density against the box's: the density "
                 "estimate's zeroth-order error on the lattice, set by the kernel and eta, reported and not charged "
                 "to the wave. The floor is three standard errors of the mode from the particles' scatter about "
                 "the fit (round-off, disorder): a run within 3x its floor is left out of the order. In 2-D along "
                 "a lattice axis the compressed lattice's density bias shifts the sound speed by ~2% whatever the "
                 "resolution; along the diagonal the shift is smaller and falls with resolution.", "",
                 "| configuration | n | amplitude | wave rho (floor) | wave u (floor) | amplitude ratio | "
                 "phase error (rad) | lattice bias rho |",
                 "|---|---|---|---|---|---|---|---|"]
        for label, r in waves:
            e = r["errors"]
            amp = run_parameter(r, "amplitude", float("nan"))
            lines.append(f"| {label} | {r['resolution']:g} | {amp:g} | {e.get('wave_rho', float('nan')):.2e} "
                         f"({e.get('wave_rho_floor', float('nan')):.0e}) | {e.get('wave_u', float('nan')):.2e} "
                         f"({e.get('wave_u_floor', float('nan')):.0e}) | {e['amplitude_ratio']:.6f} | "
                         f"{e['phase_error']:+.2e} | {e.get('lattice_bias_rho', float('nan')):+.2e} |")
        return lines + [""]

    # -- foreign snapshots ----------------------------------------------------------------
    def setup_options(self, scene):
        return {"amplitude": scene.amplitude, "wavelength": scene.wavelength, "rho0": scene.rho0, "p0": scene.p0,
                "direction": scene.direction}

    def snapshot_parameters(self, snap, given, t, gamma, notes):
        if snap.box is None or not snap.periodic:
            raise ValueError(f"{snap.path}: a sound wave needs a periodic box (the file has none; --periodic says "
                             "the box is periodic)")
        lo = snap.box_lower if snap.box_lower is not None else np.zeros(snap.dim)
        L = float(snap.box[0])
        rho0 = float(np.sum(snap.m) / np.prod(snap.box))
        V = snap.m / snap.rho
        p0 = float(np.sum(V * snap.P) / np.sum(V))
        candidates = [("x", L / m) for m in (1, 2, 3, 4)] + ([("diagonal", L / math.sqrt(snap.dim))]
                                                              if snap.dim > 1 else [])
        want = given.get("direction")
        if want is not None and want not in ("x", "diagonal"):
            raise ValueError(f"--direction must be x or diagonal, got {want!r}")
        fits = []
        for direction, lam in candidates:
            e = _unit(direction, snap.dim)
            fits.append((abs(_fit((snap.x - lo) @ e, snap.v @ e, lam)), direction, lam))
        amp_v, direction, lam = max(fits)
        c0 = math.sqrt(gamma * p0 / rho0)
        measured = amp_v / c0
        rounded = float(f"{measured:.0e}") if measured > 0 else None
        if rounded is not None and given.get("amplitude") is None:
            notes.append(f"the wave's amplitude at t = {t:.4g} is {measured:.4e} (the initial one times the "
                         f"damping): taken as {rounded:g}; --amplitude sets it")
        prec = 8 * snap.precision
        return {"rho0": parameter("rho0", given.get("rho0"), rho0, 1.0, prec * rho0, notes, "the mean density"),
                "p0": parameter("p0", given.get("p0"), p0, 0.6, prec * p0 + rho0 * c0**2 * measured, notes,
                                "the mean pressure"),
                "direction": (want, "flag") if want is not None else (direction, "file"),
                "wavelength": parameter("wavelength", given.get("wavelength"), lam, 1.0, prec * L, notes,
                                        "the wavelength"),
                "amplitude": parameter("amplitude", given.get("amplitude"), rounded, 1e-4, 0.5 * (rounded or 0.0),
                                       notes, "the amplitude")}

    def setup_mismatch(self, snap, t, gamma, params):
        lo = snap.box_lower if snap.box_lower is not None else np.zeros(snap.dim)
        e = _unit(params["direction"], snap.dim)
        amp_v = abs(_fit((snap.x - lo) @ e, snap.v @ e, float(params["wavelength"])))
        c0 = math.sqrt(gamma * float(params["p0"]) / float(params["rho0"]))
        if not amp_v > 100.0 * snap.precision * c0:
            return (f"the velocity has no wave along {params['direction']} (fitted amplitude {amp_v:.2e}, against a "
                    f"sound speed of {c0:.3g}): a travelling sound wave moves the gas")
        amp = amp_v / c0
        if amp > LINEAR_AMPLITUDE:
            return (f"the velocity's wave is {amp:.2g} of the sound speed: the linear solution drops terms of that "
                    f"order relative to the wave, so it describes waves of relative amplitude up to "
                    f"{LINEAR_AMPLITUDE:g} only (a shock tube or a nonlinear wave?)")
        t_shock = float(params["wavelength"]) / (math.pi * (gamma + 1.0) * amp * c0)
        if t > t_shock:
            return (f"a wave of relative amplitude {amp:.2g} steepens into a shock at t = {t_shock:.3g}, before this "
                    f"snapshot's t = {t:.4g}: the linear solution has no shocks")
        return None

    def compare_snapshot(self, snap, t, gamma, params, region):
        from analytic import soundwave

        lam = float(params["wavelength"])
        sol = soundwave.solve(gamma=gamma, rho0=float(params["rho0"]), p0=float(params["p0"]),
                              amplitude=float(params["amplitude"]), wavelength=lam)
        lo = snap.box_lower if snap.box_lower is not None else np.zeros(snap.dim)
        e = _unit(params["direction"], snap.dim)
        s = np.mod((snap.x - lo) @ e, lam)
        u = snap.v @ e
        rho_e, u_e, p_e = sol.profile(s, t)
        mask = np.ones(snap.n, bool) if region is None else (s >= region[0]) & (s <= region[1])
        fine = np.linspace(0.0, lam, 2001)
        cr, cu, cp = sol.profile(fine, t)
        name = ("x", "v_x") if params["direction"] == "x" else ("distance along the diagonal", "v along the diagonal")
        return SnapshotComparison(s, u, rho_e, u_e, p_e, mask, {"s": fine, "rho": cr, "u": cu, "p": cp},
                                  {"region": [0.0, lam] if region is None else list(region), "coordinate": name[0],
                                   "velocity": name[1]}, lambda q: sol.profile(q, t))

    def snapshot_measures(self, snap, result, params):
        reg = result.region
        return wave_errors(result.s[reg], {k: np.asarray(v)[reg] for k, v in result.values.items()},
                           {k: np.asarray(v)[reg] for k, v in result.exact.items()}, float(params["wavelength"]))

    def converge_quantities(self):
        """``converge`` fits the wave's mode errors, as the suite judges them."""
        return ("wave_rho", "wave_u", "wave_p")


def _unit(direction, dim):
    e = np.zeros(dim)
    if direction == "x":
        e[0] = 1.0
    else:
        e[:] = 1.0 / math.sqrt(dim)
    return e


_AXIS_FLOOR = ("along a lattice axis the compressed lattice's density bias shifts the sound speed by a fixed "
               "amount (see the phase table), so the error floors: SPH at fixed neighbour number on a lattice "
               "does not converge here; along the diagonal it does (the diagonal row)")


@register
class SoundWave1D(SoundWaveFamily):
    name = "soundwave1d"
    stress = {"long_time": {"wave": dict(n=64, amplitude=1e-5)}}
    dim = 1
    band = SMOOTH_1D
    ranked = None
    title = "Linear sound wave, 1-D (amplitude 1e-6, one period)"
    literature = ("up to 2 for a smooth inviscid flow (lattice, no E0 error in 1-D), until the O(A^2) nonlinear "
                  "floor (at amplitude 1e-4 it floored the velocity error at n = 128; the suite uses 1e-6)")

    def runs(self, tier):
        return [self.wave(n, label, CONFIGS[label]) for label in ("default", "energy")
                for n in ((16, 32, 64, 128, 256) if tier == "full" else (16, 32, 64, 128))]


@register
class SoundWave2D(SoundWaveFamily):
    # the measured reason printed under each failing row (a row keeps failing until the
    # method, not the band, changes)
    findings = {label: _AXIS_FLOOR for label in ("quintic", "wendland6", "wendland6_ngb100")}
    name = "soundwave2d"
    dim = 2
    cost_exponent = 2
    title = "Linear sound wave, 2-D (amplitude 1e-4, one period)"
    literature = ("up to 2 in principle, but measured here ~0.4: compressing a square lattice along x changes its "
                  "aspect ratio and with it the SPH density's lattice bias, which raises the sound speed by ~2% "
                  "whatever the resolution (phase error 0.20 rad at n = 16, 0.15 at n = 32, against 0.014 and "
                  "0.003 in 1-D); it is SPH's zeroth-order error in another guise, which more neighbours reduce "
                  "(Dehnen & Aly 2012 find the Wendland/quintic kernels at large N converge best). Along the lattice "
                  "diagonal the bias shifts the sound speed less and falls with resolution (phase error 0.15, "
                  "0.094, 0.069 rad at n = 16, 24, 32): the order of the diagonal row is ~1.2")

    def runs(self, tier):
        full = tier == "full"
        ladder = (16, 24, 32, 48) if full else (16, 24, 32)
        # full tier: the higher-order kernels floor along the lattice axis (their error at
        # n = 16-32 stays at the lattice's sound-speed bias: order 0.00-0.03 measured), so
        # their rows fail "must fall", reported as the finding
        specs = [self.wave(n, label, CONFIGS[label])
                 for label in ("default",) + (("quintic", "wendland6", "wendland6_ngb100") if full else ())
                 for n in ladder]
        # along the lattice diagonal (issue 14): the lattice is compressed differently
        return specs + [self.wave(n, "diagonal", {}, direction="diagonal") for n in ladder]


@register
class SoundWave3D(SoundWaveFamily):
    # the measured reason printed under each failing row (a row keeps failing until the
    # method, not the band, changes)
    findings = {"default": _AXIS_FLOOR,
               "wendland6_ngb200": "the Wendland C6 kernel at ~200 neighbours over-estimates the lattice's "
                                   "density by a fixed 5e-4 (Dehnen & Aly 2012 discuss this bias of Wendland "
                                   "kernels), five times the wave's amplitude: reported as its lattice bias, and "
                                   "its density and pressure modes converge with it removed; its velocity's mode "
                                   "error does not fall (order -0.30 over n = 12-32), the axis wave's "
                                   "sound-speed floor"}
    name = "soundwave3d"
    dim = 3
    cost_exponent = 3
    full_only = True
    title = "Linear sound wave, 3-D (amplitude 1e-4, one period; along x and along the cube's diagonal)"
    literature = ("as in 2-D: along a lattice axis the compressed cubic lattice's density bias sets a sound-speed "
                  "floor (phase error ~0.11 rad, ~1.7%, by n = 16, approached from below at coarser n where the "
                  "kernel's dispersion error partly cancels it), so the axis row need not converge; along the "
                  "cube's diagonal the error falls (phase error 0.46, 0.19, 0.14 rad at n = 8, 12, 16)")

    def runs(self, tier):
        # along a lattice axis and along the cube's diagonal (issue 14); full tier (or asked
        # for): at n <= 16 the axis wave is pre-asymptotic, its dispersion error (negative)
        # still cancelling part of the lattice's sound-speed bias (positive), so its error
        # grows towards that floor (phase error 0.05, 0.10, 0.11 rad at n = 8, 12, 16)
        return [self.wave(n, label, cfg, **kw) for label, cfg, kw in
                (("default", {}, {}), ("diagonal", {}, {"direction": "diagonal"}),
                 ("wendland6_ngb200", CONFIGS["wendland6_ngb200"], {})) for n in (12, 16, 24, 32)]
