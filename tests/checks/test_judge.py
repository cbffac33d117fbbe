"""The judge tested like the solver: every number it computes is checked against an
independent computation (written out here with plain loops, ``math.fsum`` or scipy), in
a case where each of its terms matters (unequal volumes, a non-constant exact profile,
gamma not 1.4, an ambient pressure that is not zero, a blast across the periodic
boundary), and each check is shown to catch a deliberately wrong judge (a wrong weight, a
wrong exponent, a wrong sign): the judge's negative controls."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from verification.checks import errors
from verification.checks.verdict import fit_order, local_orders
from verification.readers import Snapshot, read_snapshot
from verification.studies.check import check_snapshot

RNG = np.random.default_rng(20261223)


# -- error norms ---------------------------------------------------------------------------
def _norms_by_hand(q, qe, V):
    e = [abs(a - b) for a, b in zip(q, qe)]
    W = math.fsum(V)
    return {"l1": math.fsum(v * x for v, x in zip(V, e)) / W,
            "l2": math.sqrt(math.fsum(v * x * x for v, x in zip(V, e)) / W),
            "linf": max(e), "l1_count": math.fsum(e) / len(e)}


def _check_norms(particle_errors):
    q, qe = RNG.normal(size=200), RNG.normal(size=200)
    V = RNG.uniform(0.1, 3.0, 200)  # unequal volumes: the weight matters
    region = RNG.uniform(size=200) < 0.7
    got = particle_errors(q, qe, V, region)
    want = _norms_by_hand(q[region], qe[region], V[region])
    for k in want:
        assert got[k] == pytest.approx(want[k], rel=1e-13), k


def test_particle_norms_equal_their_definition():
    _check_norms(errors.particle_errors)


@pytest.mark.parametrize("broken", [
    lambda q, qe, V, region=None: errors.particle_errors(q, qe, np.ones_like(V), region),  # the count, not the volume
    lambda q, qe, V, region=None: {**errors.particle_errors(q, qe, V, region),             # L2 without its root
                                   "l2": errors.particle_errors(q, qe, V, region)["l2"] ** 2},
    lambda q, qe, V, region=None: errors.particle_errors(q, qe, V, None),                  # the region ignored
])
def test_a_wrong_norm_fails_the_norm_check(broken):
    with pytest.raises(AssertionError):
        _check_norms(broken)


# -- binned profiles -----------------------------------------------------------------------
def _binned_by_hand(s, q, V, exact, bins):
    edges = np.linspace(s.min(), s.max(), bins + 1)
    diffs = []
    for k in range(bins):
        inside = (s >= edges[k]) & ((s < edges[k + 1]) if k < bins - 1 else (s <= edges[k + 1]))
        if inside.any():
            mean = math.fsum(V[inside] * q[inside]) / math.fsum(V[inside])
            diffs.append(abs(mean - exact(0.5 * (edges[k] + edges[k + 1]))))
    return math.fsum(diffs) / len(diffs)


def _check_binned(binned_l1):
    s = np.sort(RNG.uniform(0.0, 2.0, 3000))
    V = RNG.uniform(0.2, 2.0, s.size)
    q = np.sin(3 * s) + RNG.normal(scale=0.05, size=s.size)
    exact = lambda c: np.cos(c)  # not the profile: the error is large and depends on where it is evaluated
    region = np.ones(s.size, bool)
    assert binned_l1(s, q, V, exact, region, bins=16) == pytest.approx(_binned_by_hand(s, q, V, exact, 16), rel=1e-12)


def test_binned_profile_l1_equals_its_definition():
    _check_binned(errors.binned_l1)


@pytest.mark.parametrize("broken", [
    lambda s, q, V, fn, region, bins=64: errors.binned_l1(s, q, np.ones_like(V), fn, region, bins),  # unweighted bins
    lambda s, q, V, fn, region, bins=64: errors.binned_l1(s, q, V, lambda c: fn(c - (s.max() - s.min()) / bins / 2),
                                                          region, bins),                          # the bins' left edges
])
def test_a_wrong_binning_fails_the_binned_check(broken):
    with pytest.raises(AssertionError):
        _check_binned(broken)


def test_shock_position_is_the_binned_density_peak():
    r = RNG.uniform(0.0, 0.5, 20000)
    R = 0.3137
    rho = 1.0 + 3.0 * np.exp(-((r - R) / 0.01) ** 2)
    V = RNG.uniform(0.5, 1.5, r.size)
    found = errors.shock_position(r, rho, V, np.ones(r.size, bool), bins=64)
    width = r.max() / 64
    assert abs(found - R) <= 0.5 * width  # the centre of the bin holding the peak
    assert found == pytest.approx((np.floor(R / width) + 0.5) * width, rel=1e-12)


# -- fitted orders -------------------------------------------------------------------------
def _check_fit(fit):
    n = np.array([16.0, 32, 64, 128, 256])
    err = 2.5 * n ** -1.37 * np.exp(RNG.normal(scale=0.05, size=n.size))  # an order that is not an integer
    res = stats.linregress(np.log(n), np.log(err))  # an independent least-squares fit
    order, se = fit(n, err)
    assert order == pytest.approx(-res.slope, rel=1e-12)
    assert se == pytest.approx(res.stderr, rel=1e-10)


def test_fitted_order_and_its_standard_error_equal_an_independent_fit():
    _check_fit(fit_order)
    assert local_orders([10, 20, 40], [1.0, 0.3, 0.1]) == pytest.approx([math.log2(1 / 0.3), math.log2(3.0)])


@pytest.mark.parametrize("broken", [
    lambda n, e: (lambda o, s: (-o, s))(*fit_order(n, e)),                                    # the slope's sign
    lambda n, e: (lambda o, s: (o, s * math.sqrt(len(n) - 2) / math.sqrt(len(n))))(*fit_order(n, e)),  # n, not n - 2
    lambda n, e: fit_order(np.asarray(n) ** 2, e),                                             # resolution squared
])
def test_a_wrong_fit_fails_the_fit_check(broken):
    with pytest.raises(AssertionError):
        _check_fit(broken)


# -- parameters read from files ------------------------------------------------------------
def _tube(left, right, gamma, n_left=400):
    """A periodic [0, 2] Sod set-up with equal masses, its states uniform (not yet reached)."""
    m = left[0] / n_left
    xl = (np.arange(n_left) + 0.5) / n_left
    n_right = int(round(right[0] / m))
    xr = 1.0 + (np.arange(n_right) + 0.5) / n_right
    x = np.concatenate([xl, xr])[:, None]
    rho = np.where(x[:, 0] < 1.0, left[0], right[0])
    v = np.where(x[:, 0] < 1.0, left[1], right[1])[:, None]
    P = np.where(x[:, 0] < 1.0, left[2], right[2])
    return Snapshot(path="tube", code="test", x=x, v=v, m=np.full(x.shape[0], m), rho=rho, P=P,
                    u=P / ((gamma - 1.0) * rho), time=0.05, gamma=gamma, dim=1, box=np.array([2.0]),
                    box_lower=np.array([0.0]), periodic=True)


def test_a_shock_tubes_states_and_gamma_are_read_from_the_file():
    left, right, gamma = (2.0, 0.3, 3.0), (0.5, 0.0, 0.2), 5.0 / 3.0
    sm = check_snapshot(_tube(left, right, gamma), "sod").summary
    assert sm["gamma"] == gamma and sm["gamma_source"] == "file"
    assert sm["parameters"]["left"]["value"] == pytest.approx(list(left), rel=1e-12)
    assert sm["parameters"]["right"]["value"] == pytest.approx(list(right), rel=1e-12)
    assert sm["left"] == pytest.approx(list(left), rel=1e-12)


def _blast(dim, E, p0, gamma, centre, n=24):
    """A lattice in the periodic unit box with thermal energy E (K&T's, halved-space in
    1-D) deposited on the particles nearest ``centre`` (across the boundary) over p0."""
    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(*[g] * dim, indexing="ij"), -1).reshape(-1, dim)
    N = x.shape[0]
    m = np.full(N, 1.0 / N)
    d = x - centre
    d -= np.rint(d)
    hot = np.argsort(np.einsum("nd,nd->n", d, d), kind="stable")[: 2 ** dim]
    u = np.full(N, p0 / (gamma - 1.0))
    u[hot] += E * (2.0 if dim == 1 else 1.0) / (hot.size * m[0])
    rho = np.ones(N)
    return Snapshot(path="blast", code="test", x=x, v=np.zeros_like(x), m=m, rho=rho, u=u,
                    P=(gamma - 1.0) * rho * u, time=0.01, gamma=gamma, dim=dim, box=np.ones(dim),
                    box_lower=np.zeros(dim), periodic=True)


@pytest.mark.parametrize("dim", [1, 2])
def test_a_blasts_energy_and_centre_are_read_with_each_term(dim):
    """E = (total energy - p0 V / (gamma - 1)), halved in 1-D; the centre a circular mean
    (the blast straddles the box's edge), the ambient density the box's mass over its volume."""
    E, p0, gamma = 0.7, 2e-3, 1.4
    centre = np.array([0.98, 0.5])[:dim]
    sm = check_snapshot(_blast(dim, E, p0, gamma, centre), "sedov").summary
    par = {k: v["value"] for k, v in sm["parameters"].items()}
    assert par["energy"] == pytest.approx(E, rel=1e-9)
    assert par["rho0"] == pytest.approx(1.0, rel=1e-12)
    assert par["p0"] == pytest.approx(p0, rel=1e-9)
    near = np.asarray(par["centre"]) - centre
    near -= np.rint(near)
    assert np.all(np.abs(near) < 0.5 / 24)  # within the hot particles' half spacing, across the edge


def test_a_sound_waves_direction_wavelength_and_amplitude_are_read_from_the_file():
    from analytic import soundwave

    n, gamma, A = 32, 1.4, 3e-3
    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    lam = 1.0 / math.sqrt(2.0)
    sol = soundwave.solve(gamma=gamma, rho0=1.0, p0=0.6, amplitude=A, wavelength=lam)
    s = np.mod(x @ (np.ones(2) / math.sqrt(2.0)), lam)
    rho, u, p = sol.profile(s, 0.0)
    snap = Snapshot(path="wave", code="test", x=x, v=np.outer(u, np.ones(2) / math.sqrt(2.0)), m=rho / n**2, rho=rho,
                    P=p, time=0.0, gamma=gamma, dim=2, box=np.ones(2), box_lower=np.zeros(2), periodic=True)
    sm = check_snapshot(snap, "soundwave").summary
    par = {k: v["value"] for k, v in sm["parameters"].items()}
    assert par["direction"] == "diagonal"
    assert par["wavelength"] == pytest.approx(lam, rel=1e-12)
    assert par["amplitude"] == pytest.approx(A, rel=1e-12)
    assert sm["l1_u"] < 1e-12  # the file is the exact solution


# -- coordinate and unit transforms, initial-condition writers ------------------------------
def test_swifts_smoothing_lengths_are_scaled_by_its_kernel_gamma(tmp_path):
    """A SWIFT snapshot's support radius is ``Kernel gamma`` times ``SmoothingLengths``;
    a GADGET snapshot's is its ``SmoothingLength``."""
    import h5py

    h = np.full(8, 0.1)
    for name, attrs, want in (("swift", {"Kernel gamma": np.array([1.936492])}, 0.1936492), ("gadget", None, 0.1)):
        path = tmp_path / f"{name}.hdf5"
        with h5py.File(path, "w") as f:
            hd = f.create_group("Header")
            hd.attrs["BoxSize"] = np.ones(3)
            hd.attrs["Time"] = 0.1
            hd.attrs["NumPart_ThisFile"] = np.array([8, 0, 0, 0, 0, 0])
            g = f.create_group("PartType0")
            g["Coordinates"] = np.c_[(np.arange(8) + 0.5) / 8, np.zeros((8, 2))]
            g["Velocities"] = np.zeros((8, 3))
            g["Masses"] = np.full(8, 0.125)
            g["Density" if attrs is None else "Densities"] = np.ones(8)
            g["InternalEnergy" if attrs is None else "InternalEnergies"] = np.ones(8)
            g["SmoothingLength" if attrs is None else "SmoothingLengths"] = h
            if attrs is not None:
                hs = f.create_group("HydroScheme")
                for k, v in attrs.items():
                    hs.attrs[k] = v
        snap = read_snapshot(path)
        assert snap.h == pytest.approx(np.full(8, want), rel=1e-12), name


@pytest.mark.parametrize("fmt", ["swift", "gadget"])
def test_initial_conditions_written_for_a_code_read_back_as_the_set_up(fmt, tmp_path):
    """``sphverify ic``'s files give back the set-up's particles: positions in the code's
    box (shifted where its box starts at 0), masses, velocities, the internal energy of
    the set-up's density and entropy, and h as the code's convention has it."""
    from reference import scenes

    from verification.codes.ic import write_ic

    sc = scenes.get_scene("sod", n=50, layout="walls")  # a box from -0.5: the writer shifts it
    ic = sc.initial_conditions()
    meta = write_ic(tmp_path / f"ic.{fmt}.hdf5", sc, fmt=fmt)
    snap = read_snapshot(tmp_path / f"ic.{fmt}.hdf5")
    shift = np.asarray(meta["shift"])
    assert shift[0] == pytest.approx(0.5)  # walls at -0.5 and 0.5: the code's box is [0, 1]
    assert snap.x[:, 0] - shift[0] == pytest.approx(ic.x[:, 0], abs=1e-15)
    assert snap.m == pytest.approx(ic.m, rel=1e-15)
    assert snap.v[:, 0] == pytest.approx(ic.v[:, 0], abs=1e-15)
    rho = np.where(ic.x[:, 0] < sc.x0, sc.left[0], sc.right[0])
    assert snap.u == pytest.approx(ic.A * rho ** (sc.gamma - 1.0) / (sc.gamma - 1.0), rel=1e-14)
    assert snap.h == pytest.approx(ic.h, rel=1e-12)  # our support radius, whichever convention the file uses


def test_conservation_drifts_are_the_largest_over_the_series_written_out():
    """``conserve``'s drifts against sums written out: mass, momentum, angular momentum and
    energy of each snapshot by hand, the drift the largest departure from the first over the
    whole series, not the last one's alone (a series whose energy jumps and comes back is
    not conserving it), each normalised as its definition says."""
    from verification.checks.conservation import conservation_report

    rng = np.random.default_rng(7)
    n, L = 64, 2.0
    x = rng.uniform(0, L, (n, 2))
    m = rng.uniform(0.5, 1.5, n) / n
    snaps, by_hand = [], []
    for k, (kick, heat) in enumerate(((0.0, 0.0), (0.3, 0.2), (0.0, 0.0))):  # the middle one departs
        v = np.sin(x + k) + kick
        u = 1.0 + heat + 0.1 * np.cos(x[:, 0])
        rho = np.ones(n)
        snaps.append(Snapshot(path=f"s{k}", code="test", x=x.copy(), v=v, m=m, rho=rho, P=(2 / 3) * rho * u, u=u,
                              time=0.1 * k, gamma=5 / 3, dim=2, box=np.array([L, L]), box_lower=np.zeros(2),
                              periodic=True))
        d = x - 0.5 * L
        by_hand.append({"M": math.fsum(m), "P": [math.fsum(m * v[:, 0]), math.fsum(m * v[:, 1])],
                        "Lz": math.fsum(m * (d[:, 0] * v[:, 1] - d[:, 1] * v[:, 0])),
                        "E": math.fsum(0.5 * m * (v**2).sum(1)) + math.fsum(m * u),
                        "pscale": math.fsum(m * np.hypot(v[:, 0], v[:, 1])),
                        "lscale": math.fsum(m * np.hypot(d[:, 0], d[:, 1]) * np.hypot(v[:, 0], v[:, 1]))})
    rep = conservation_report(snaps, tol_energy=1e-3)
    first = by_hand[0]
    energy = max(abs(b["E"] - first["E"]) for b in by_hand) / abs(first["E"])
    momentum = max(math.hypot(b["P"][0] - first["P"][0], b["P"][1] - first["P"][1]) for b in by_hand) / max(
        b["pscale"] for b in by_hand)
    angular = max(abs(b["Lz"] - first["Lz"]) for b in by_hand) / max(b["lscale"] for b in by_hand)
    assert rep["drift"]["energy"] == pytest.approx(energy, rel=1e-12) and energy > 0.1
    assert rep["drift"]["momentum"] == pytest.approx(momentum, rel=1e-12) and momentum > 0.1
    assert rep["drift"]["angular_momentum"] == pytest.approx(angular, rel=1e-9)
    assert rep["drift"]["mass"] == 0.0
    assert rep["passed"]["energy"] is False and rep["passed"]["momentum"] is False
