"""The Sod (1978) shock tube: the suite's rows ``sod``, ``sod_masses``, ``sod_vs_pysph``
and ``sod_vs_swift``, and the comparison of another code's Sod snapshot.

Exact solution: the Riemann problem (:mod:`analytic.riemann`, Toro's exact solver).

Foreign snapshots. In a periodic box of length L (SWIFT's SodShock_1D: [0, 2],
interfaces at 1 and at 0 = 2) the interface is the box centre ``x0`` and the region is
``|x - x0| <= L/4``, which only the first interface's waves reach ([0.5, 1.5] at t = 0.2
for SWIFT's set-up; a warning is given when the exact waves have left it). Between walls
(PySPH), or where the file gives no periodic box, the interface is the tube's middle
unless ``--x0`` is given and the region is the inner 80% of the tube, whose ends are
taken half a particle spacing beyond the outermost particles (``x0 = 0`` and ``|x| <=
0.4`` for PySPH's [-0.5, 0.5]).

The two states are read from the file where the waves have not arrived, the particles
within L/20 of the middle of each state's segment (periodic box) or 5-15% of the tube
from each wall (walls): the density as the set-up's mass per volume (not the code's
density estimate, which is what is judged: a code whose densities are 1% off everywhere
must not have its states read 1% off), the median velocity, and the pressure from the
stored internal energy and that density. Where those particles are not uniform to 1e-3
the waves have reached them and the default states (1, 0, 1) | (0.125, 0, 0.1) are
used, with a note.
"""
from __future__ import annotations

import numpy as np

from verification.checks.check import SnapshotComparison
from verification.problems.base import Option, Problem, parameter, register
from verification.problems.shared import CONFIGS, SHOCK

LEFT, RIGHT = (1.0, 0.0, 1.0), (0.125, 0.0, 0.1)
UNIFORM = 1e-3  # the largest relative spread of a state's particles for it to count as undisturbed
# a multi-D tube moves its gas along x: rms speeds across x over this fraction of those along
# it (a blast, a vortex) are not a shock tube's planar flow; a planar run's are noise
ACROSS_THE_TUBE = 0.5


def contact_blip(x, P, p_exact, x_contact, p_star) -> float:
    """Sod's pressure blip at the contact: ``max |P / p* - 1|`` over the particles within
    0.05 of the exact contact ``x_contact`` where the exact pressure is the star pressure
    ``p_star`` (standard SPH's contact error, which artificial conduction removes: Price 2008)."""
    near = (np.abs(x - x_contact) < 0.05) & (np.abs(p_exact / p_star - 1.0) < 1e-9)
    return float(np.max(np.abs(P[near] / p_star - 1.0))) if np.any(near) else float("nan")


def _tube(snap):
    """The tube's geometry along x: ``(periodic, lower end, upper end)``. Without a
    periodic box the ends are half a particle spacing beyond the outermost particles,
    snapped to round numbers where one is that near (walls sit at round numbers)."""
    if bool(snap.periodic) and snap.box is not None:
        lo = float(snap.box_lower[0]) if snap.box_lower is not None else 0.0
        return True, lo, lo + float(snap.box[0])
    if "tube_ends" in snap.extra:  # a reader that saw the walls' particles (Phantom's boundary particles)
        a, b, da, db = snap.extra["tube_ends"]
        return False, (round(a, 2) if abs(a - round(a, 2)) < da else a), (round(b, 2) if abs(b - round(b, 2)) < db else b)
    xs = np.sort(snap.x[:, 0])
    da = float(xs[1] - xs[0]) if xs.size > 1 else 0.0
    db = float(xs[-1] - xs[-2]) if xs.size > 1 else 0.0
    a, b = float(xs[0]) - 0.5 * da, float(xs[-1]) + 0.5 * db
    ra, rb = round(a, 2), round(b, 2)
    return False, (ra if abs(a - ra) < 0.5 * da else a), (rb if abs(b - rb) < 0.5 * db else b)


def _state(snap, lo, hi, gamma):
    """The undisturbed state (rho, v_x, P) of the particles in ``[lo, hi]``, or None when
    they are not uniform to :data:`UNIFORM` (the waves have arrived) or too few. The
    density is the set-up's, mass per volume (mass over spacing along x in 1-D; the
    window's mass over its volume between its outer lattice planes in 2-D/3-D), never
    the code's own density estimate, which is what is being judged; the pressure is
    ``(gamma - 1) rho u`` with the stored internal energy (the code's pressure where the
    file has none)."""
    x = snap.x[:, 0]
    sel = (x >= lo) & (x <= hi)
    if np.count_nonzero(sel) < 5:
        return None
    rho_sph, vx, P = snap.rho[sel], snap.v[sel, 0], snap.P[sel]
    c = np.sqrt(np.median(P) / np.median(rho_sph))  # a velocity scale for the velocity's spread
    spread = max(np.ptp(rho_sph) / np.median(rho_sph), np.ptp(P) / np.median(P), np.ptp(vx) / c)
    if not spread <= UNIFORM:
        return None
    xs = np.sort(x[sel])
    if snap.dim == 1:
        rho = float(np.median(snap.m[sel]) / np.median(np.diff(xs)))
    else:
        planes = np.unique(np.round(xs / (hi - lo), 9))
        if snap.box is None or planes.size < 2:
            return None
        depth = (xs[-1] - xs[0]) * planes.size / (planes.size - 1)
        rho = float(np.sum(snap.m[sel]) / (depth * np.prod(snap.box[1:snap.dim])))
    p = (gamma - 1.0) * rho * float(np.median(snap.u[sel])) if snap.u is not None else float(np.median(P))
    return rho, float(np.median(vx)), p


class SodFamily(Problem):
    """What every Sod row shares: its band, scene, measures, report section and the
    comparison of a foreign snapshot."""

    family = "sod"
    scene = "sod"
    dim = 1
    region_per_file = True  # each file's region is where its own waves have reached (converge does not compare them)
    band = SHOCK
    default_gamma = 1.4
    options = {"left": Option("state",
                              "sod left state RHO,U,P (default: from the file where the waves have not arrived, else 1,0,1)"),
               "right": Option("state", "sod right state RHO,U,P (default: from the file, else 0.125,0,0.1)"),
               "x0": Option("number", "sod interface position (default: the box centre, or the tube's middle)")}
    coordinate_help = "x"

    def report_section(self, by_label, plots):
        blips = [(label, r) for label in ("default", "conduction") for r in by_label.get(label, [])
                 if r.get("errors", {}).get("contact_blip") is not None]
        if not blips or "conduction" not in by_label:
            return []
        lines = ["### The contact's pressure blip with and without conduction", "",
                 "max |P/p* - 1| within 0.05 of the exact contact, where the exact pressure is the star pressure.", "",
                 "| configuration | n | contact blip | L1 rho | L1 p |", "|---|---|---|---|---|"]
        for label, r in blips:
            e = r["errors"]
            lines.append(f"| {label} | {r['resolution']:g} | {e['contact_blip']:.3f} | {e['l1_rho']:.3e} | "
                         f"{e['l1_p']:.3e} |")
        return lines + [""]

    def wants_work_precision(self, by_label):
        return True

    # -- foreign snapshots ----------------------------------------------------------------
    def setup_options(self, scene):
        half = 0.5 if scene.layout == "periodic" else 0.4  # only the first interface's waves; inside the walls
        return {"left": tuple(scene.left), "right": tuple(scene.right), "x0": scene.x0,
                "region": (scene.x0 - half, scene.x0 + half)}

    def snapshot_parameters(self, snap, given, t, gamma, notes):
        periodic, a, b = _tube(snap)
        L = b - a
        if periodic:
            xc = a + 0.5 * L
            windows = ((xc - 0.3 * L, xc - 0.2 * L), (xc + 0.2 * L, xc + 0.3 * L))
        else:
            xc = 0.5 * (a + b)
            windows = ((a + 0.05 * L, a + 0.15 * L), (b - 0.15 * L, b - 0.05 * L))
        out = {}
        prec = 8.0 * snap.precision
        for side, window, default in (("left", windows[0], LEFT), ("right", windows[1], RIGHT)):
            inferred = _state(snap, *window, gamma)
            if inferred is None and given.get(side) is None:
                notes.append(f"the {side} state could not be read from the file (the particles in "
                             f"[{window[0]:.3g}, {window[1]:.3g}] are not uniform: the waves have arrived); "
                             f"using {default}")
            scale = None if inferred is None else max(abs(inferred[0]), abs(inferred[2]))
            out[side] = parameter(side, None if given.get(side) is None else tuple(given[side]), inferred, default,
                                  prec * (scale or 1.0) + _spread_floor(snap, window), notes,
                                  f"the undisturbed {side} state (rho, u, P)")
        out["x0"] = ((given["x0"], "flag") if given.get("x0") is not None else
                     (xc, "the box centre" if periodic else "the tube's middle"))
        return out

    def setup_mismatch(self, snap, t, gamma, params):
        left, right = np.asarray(params["left"], float), np.asarray(params["right"], float)
        scale = np.maximum(np.abs(left), np.abs(right)) + 1e-300
        if np.all(np.abs(left - right) <= 8.0 * snap.precision * scale + 1e-12 * np.max(scale)):
            return (f"the left and right states are the same ({', '.join(f'{v:.4g}' for v in left)}): a shock tube "
                    "needs a jump between them")
        along = float(np.sqrt(np.mean(snap.v[:, 0] ** 2)))
        c = float(np.sqrt(gamma * np.median(snap.P / snap.rho)))
        if t > 0 and along <= 100.0 * snap.precision * c:
            return (f"the gas is at rest (rms speed {along:.2g} along x, against a sound speed of {c:.3g}): after "
                    "t = 0 a shock tube's gas moves")
        if snap.dim > 1:  # a tube's flow is planar: along x, nothing across it
            across = float(np.sqrt(np.mean(np.sum(snap.v[:, 1:] ** 2, axis=1))))
            if across > ACROSS_THE_TUBE * along:
                return (f"the gas moves across the tube as much as along it (rms speed {across:.3g} across x, "
                        f"{along:.3g} along it): a shock tube's flow is planar, along x (a blast, a vortex?)")
        return None

    def compare_snapshot(self, snap, t, gamma, params, region):
        from analytic import riemann

        left, right, xc = tuple(params["left"]), tuple(params["right"]), float(params["x0"])
        sol = riemann.solve(left, right, gamma=gamma)
        periodic, a, b = _tube(snap)
        if periodic:
            L = b - a
            reg, layout = (xc - 0.25 * L, xc + 0.25 * L), "periodic, two interfaces"
        else:
            reg, layout = (a + 0.1 * (b - a), b - 0.1 * (b - a)), "walls/open, one interface"
        notes = []
        if region is not None:
            reg = tuple(region)
        sp = sol.speeds
        reach = (xc + min(sp.left_head, sp.left_tail) * t, xc + max(sp.right_head, sp.right_tail) * t)
        if periodic and region is None and (reach[0] < reg[0] or reach[1] > reg[1]):
            notes.append(f"the exact waves reach [{reach[0]:.3g}, {reach[1]:.3g}], beyond the region "
                         f"[{reg[0]:.3g}, {reg[1]:.3g}]: the second interface's waves may interfere")
        s, u = snap.x[:, 0], snap.v[:, 0]
        rho_e, u_e, p_e, _ = sol.sample(s, t, x0=xc)
        fine = np.linspace(reg[0], reg[1], 2001)
        cr, cu, cp, _ = sol.sample(fine, t, x0=xc)
        return SnapshotComparison(s, u, rho_e, u_e, p_e, (s >= reg[0]) & (s <= reg[1]),
                                  {"s": fine, "rho": cr, "u": cu, "p": cp},
                                  {"x0": xc, "region": list(reg), "layout": layout, "left": list(left),
                                   "right": list(right), "coordinate": "x", "velocity": "v_x", "notes": notes},
                                  lambda q: sol.sample(q, t, x0=xc)[:3])

    def snapshot_measures(self, snap, result, params):
        from analytic import riemann

        sm = result.summary
        sol = riemann.solve(tuple(params["left"]), tuple(params["right"]), gamma=float(sm["gamma"]))
        x_c = float(params["x0"]) + float(sol.speeds.contact) * float(sm["time"])
        return {"contact_blip": contact_blip(result.s, snap.P, result.exact["p"], x_c, float(sol.p_star))}

    def reference_setup(self, study, snaps):
        """The reference's Sod at the files' particle numbers, where the files are one of
        the set-ups its scene has (1-D, SWIFT's periodic box [0, 2] or walls at +-0.5)."""
        if snaps[0].dim != 1:
            return None
        sm = study.results[0].summary
        left, right = tuple(sm["left"]), tuple(sm["right"])
        gamma, t = float(sm["gamma"]), float(sm["time"])
        s0 = snaps[0]
        near = lambda a, b: abs(a - b) <= 1e-6 * max(abs(a), abs(b), 1.0)
        if s0.periodic and s0.box is not None and near(float(s0.box[0]), 2.0) and near(sm["x0"], 1.0):
            layout, lengths, region = "periodic", (1.0, 1.0), 1.0
        elif not s0.periodic and abs(sm["x0"]) < 1e-9 and all(near(a, b) for a, b in zip(sm["region"], (-0.4, 0.4))):
            layout, lengths, region = "walls", (0.5, 0.5), 0.8
        else:
            return None
        out = []
        for f in study.files:
            n = f["n_total"] / (lengths[0] + lengths[1] * right[0] / left[0])
            out.append((dict(n=int(round(n)), gamma=gamma, t_end=t, layout=layout, left=left, right=right), region))
        return out


def _spread_floor(snap, window):
    """The spread of a state's particles in the file (its own precision as a measurement)."""
    x = snap.x[:, 0]
    sel = (x >= window[0]) & (x <= window[1])
    return float(np.ptp(snap.rho[sel])) if np.count_nonzero(sel) > 1 else 0.0


SOD_LADDER = {"quick": (100, 200, 400, 800), "full": (100, 200, 400, 800, 1600, 3200)}


@register
class Sod(SodFamily):
    name = "sod"
    # the stress studies' cases of a shock tube (verification.studies.stress)
    stress = {"timestep": {"Sod, n = 200": dict(n=200)},
              "tensile": {"Toro test 2 (near vacuum)": dict(n=400, left=(1.0, -2.0, 0.4), right=(1.0, 2.0, 0.4),
                                                             t_end=0.15)},
              # walls, tubes long enough that the walls' reflected waves stay out of |x| <= 0.4
              "extreme": {
                  "Toro 2: near vacuum": dict(layout="walls", left=(1.0, -2.0, 0.4), right=(1.0, 2.0, 0.4), t_end=0.15,
                                              n=400, length=2.0),
                  "Toro 3: p ratio 1e5": dict(layout="walls", left=(1.0, 0.0, 1000.0), right=(1.0, 0.0, 0.01),
                                              t_end=0.012, n=400),
                  "Toro 4: p ratio 1e4": dict(layout="walls", left=(1.0, 0.0, 0.01), right=(1.0, 0.0, 100.0),
                                              t_end=0.035, n=400),
                  "Toro 5: colliding shocks": dict(layout="walls", left=(5.99924, 19.5975, 460.894),
                                                   right=(5.99242, -6.19633, 46.095), t_end=0.035, n=400, length=4.0),
                  # static contacts, 10 particles on the light side; the global time step is set by
                  # the dense particles next to the contact (h_dense / c_light), so the runs are short
                  "contact rho ratio 1e2": dict(layout="walls", left=(1.0, 0.0, 1.0), right=(1e-2, 0.0, 1.0),
                                                t_end=0.02, n=2000),
                  "contact rho ratio 1e3": dict(layout="walls", left=(1.0, 0.0, 1.0), right=(1e-3, 0.0, 1.0),
                                                t_end=5e-4, n=20000)}}
    stress_full = {"extreme": {"contact rho ratio 1e4": dict(layout="walls", left=(1.0, 0.0, 1.0),
                                                             right=(1e-4, 0.0, 1.0), t_end=2e-5, n=200000)}}
    title = "Sod shock tube, 1-D (periodic [0, 2], gamma 1.4, t 0.2)"
    literature = ("L1(rho) order ~0.8-1 for shock-capturing SPH (Price 2012, JCP 231, 759; Borrow et al. 2022 "
                  "for SPHENIX ~0.85); first order is the limit at discontinuities")

    def runs(self, tier):
        full, ladder = tier == "full", SOD_LADDER[tier]
        specs = []
        for label in ("default", "balsara", "cullen_dehnen", "wendland4", "individual", "conduction"):
            rungs = ladder if label == "default" or full else ladder[:3]
            specs += [self.spec(label, CONFIGS[label], n=n) for n in rungs]
        return specs + [self.spec("energy", CONFIGS["energy"], n=n) for n in ladder[:3]]


@register
class SodMasses(SodFamily):
    """Equal spacing, unequal masses: an m_i/m_j slip shows here."""

    name = "sod_masses"
    title = "Sod shock tube, 1-D, equal spacing and unequal masses (ratio 8; periodic [0, 2], gamma 1.4, t 0.2)"
    literature = ("as Sod: first order; equal spacing with masses in the density ratio is the set-up in which an "
                  "m_i/m_j or rho_i/rho_j index slip changes the answer")

    def runs(self, tier):
        return [self.spec("default", {}, n=n, masses="spacing") for n in SOD_LADDER[tier][:3]]


PYSPH_SOD = (("PySPH (best schemes)", 720, 2.9e-3), ("PySPH (best schemes)", 2880, 8.0e-4))
SWIFT_SOD = (("SWIFT SPHENIX", 900, 3.3e-3), ("SWIFT SPHENIX", 3600, 1.1e-3))


@register
class SodVsPySPH(SodFamily):
    """PySPH's set-up: walls at +-0.5, gamma 1.4, t 0.15, |x| <= 0.4."""

    name = "sod_vs_pysph"
    title = "Sod in PySPH's setup (walls at +-0.5, gamma 1.4, t 0.15, |x| <= 0.4)"
    literature = "PySPH's schemes: 0.9-1.0 (measured, issue 5)"
    momentum = False
    momentum_note = ("Momentum is not conserved here: the walls push the gas (the mirrored ghosts exert the "
                     "walls' force), so the momentum drift is the momentum exchanged with the walls and is "
                     "not judged.")
    other_codes = PYSPH_SOD

    def runs(self, tier):
        return [self.spec("default", {}, n=total * 16 // 9, layout="walls", t_end=0.15) for total in (720, 2880)]


@register
class SodVsSwift(SodFamily):
    """SWIFT's SodShock_1D: periodic [0, 2], gamma 5/3, t 0.2."""

    name = "sod_vs_swift"
    title = "Sod in SWIFT's SodShock_1D setup (periodic [0, 2], gamma 5/3, t 0.2)"
    literature = "SWIFT SPHENIX: ~0.85 (measured, issue 5)"
    other_codes = SWIFT_SOD
    default_gamma = 5.0 / 3.0

    def runs(self, tier):
        return [self.spec("default", {}, n=total * 8 // 9, gamma=5.0 / 3.0) for total in (900, 3600)]
