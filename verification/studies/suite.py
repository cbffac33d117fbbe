"""``sphverify suite``: every standard problem on a ladder of resolutions, against the
exact solutions; fitted convergence orders, conservation, run time against error.

A study is a list of :class:`RunSpec` (problem, scene parameters, solver
configuration). Each run is executed by :func:`execute` (a plain top-level function, so
local processes and Dask workers can run it), cached under ``OUT/cache/<key>.json``
keyed by a hash of its specification, and written atomically, so an interrupted suite
resumes without redoing finished runs. :mod:`verification.report` turns the results
into ``index.md``, ``results.json`` and plots.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from verification.output.jsonio import atomic_write_text, dumps

__all__ = ["RunSpec", "study", "execute", "run_suite", "fit_order", "PROBLEMS"]

VERSION = 5  # bump to invalidate caches when the solver changes results

PROBLEMS = ("sod", "sedov2d", "sedov3d", "noh1d", "noh2d", "gresho", "soundwave1d", "soundwave2d", "uniform",
            "sod_vs_pysph", "sod_vs_swift")


@dataclass(frozen=True)
class RunSpec:
    problem: str          # suite problem name (a row of the report)
    scene: str            # reference scene
    params: tuple         # scene parameters as sorted (key, value) pairs
    config: tuple = ()    # make_config keyword pairs
    label: str = "default"
    resolution: float = 0.0  # the ladder coordinate (n per unit length)

    def key(self) -> str:
        blob = json.dumps([VERSION, self.scene, self.params, self.config], sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def describe(self) -> str:
        return f"{self.problem}[{self.label}] n={self.resolution:g}"


def _spec(problem, scene, label="default", config=None, **params):
    return RunSpec(problem, scene, tuple(sorted(params.items())), tuple(sorted((config or {}).items())),
                   label, float(params.get("n", 0)))


CONFIGS = {  # the small set of configurations compared on each problem
    "default": {},
    "balsara": {"viscosity": "balsara"},
    "cullen_dehnen": {"viscosity": "cullen_dehnen"},
    "wendland4": {"kernel": "wendland4"},
}


def study(tier="quick", problems=None) -> list[RunSpec]:
    """The runs of a tier. ``quick`` (default) fits in about 3 minutes on 2 cores."""
    full = tier == "full"
    specs: list[RunSpec] = []
    want = set(problems or PROBLEMS)
    sod_ladder = (100, 200, 400, 800, 1600, 3200) if full else (100, 200, 400, 800)
    if "sod" in want:
        for label in ("default", "balsara", "cullen_dehnen", "wendland4"):
            ladder = sod_ladder if label == "default" or full else sod_ladder[:3]
            specs += [_spec("sod", "sod", label, CONFIGS[label], n=n) for n in ladder]
        specs += [_spec("sod", "sod", "energy", {"formulation": "energy"}, n=n) for n in sod_ladder[:3]]
    if "sod_vs_pysph" in want:  # PySPH's setup: walls at +-0.5, gamma 1.4, t 0.15, |x| <= 0.4
        for total in ((720, 2880) if full else (720, 2880)):
            specs.append(_spec("sod_vs_pysph", "sod", "default", {}, n=total * 16 // 9, layout="walls", t_end=0.15))
    if "sod_vs_swift" in want:  # SWIFT's SodShock_1D: periodic [0, 2], gamma 5/3, t 0.2
        for total in (900, 3600):
            specs.append(_spec("sod_vs_swift", "sod", "default", {}, n=total * 8 // 9, gamma=5.0 / 3.0))
    if "sedov2d" in want:
        for label in ("default", "balsara"):
            specs += [_spec("sedov2d", "sedov", label, CONFIGS[label], dim=2, n=n)
                      for n in ((24, 32, 48, 64, 96) if full else (24, 32, 48))]
    if "sedov3d" in want:
        specs += [_spec("sedov3d", "sedov", "default", {}, dim=3, n=n) for n in ((16, 24, 32, 48) if full else (12, 16, 24))]
    if "noh1d" in want:
        specs += [_spec("noh1d", "noh", "default", {}, dim=1, n=n) for n in ((50, 100, 200, 400) if full else (50, 100, 200))]
    if "noh2d" in want:
        specs += [_spec("noh2d", "noh", "default", {}, dim=2, n=n) for n in ((20, 30, 40, 60) if full else (16, 24))]
    if "gresho" in want:
        t_end = 1.0 if full else 0.5
        for label in ("default", "cullen_dehnen", "wendland4"):
            specs += [_spec("gresho", "gresho", label, CONFIGS[label], n=n, t_end=t_end)
                      for n in ((16, 32, 64, 128) if full else (16, 24, 32))]
    if "soundwave1d" in want:
        specs += [_spec("soundwave1d", "soundwave", "default", {}, dim=1, n=n, amplitude=1e-4)
                  for n in ((16, 32, 64, 128, 256) if full else (16, 32, 64, 128))]
    if "soundwave2d" in want:
        specs += [_spec("soundwave2d", "soundwave", "default", {}, dim=2, n=n, amplitude=1e-4)
                  for n in ((16, 24, 32, 48) if full else (16, 24, 32))]
    if "uniform" in want:
        for perturb in (0.0, 0.05, 0.1, 0.2):
            specs.append(_spec("uniform", "uniform", f"perturb={perturb:g}", {}, dim=2, n=32, perturb=perturb,
                               t_end=0.05))
    return specs


def fit_order(n, err):
    """Least-squares slope of ``log err`` against ``log n`` (order = -slope) and its
    standard error (from the residuals; None with two points)."""
    n, err = np.asarray(n, float), np.asarray(err, float)
    ok = (n > 0) & (err > 0) & np.isfinite(err)
    n, err = n[ok], err[ok]
    if n.size < 2:
        return None, None
    X, Y = np.log(n), np.log(err)
    A = np.vstack([X, np.ones_like(X)]).T
    coef, *_ = np.linalg.lstsq(A, Y, rcond=None)
    slope = coef[0]
    if n.size > 2:
        resid = Y - A @ coef
        s2 = float(resid @ resid) / (n.size - 2)
        se = math.sqrt(s2 / float(((X - X.mean()) ** 2).sum()))
    else:
        se = None
    return float(-slope), se


def _e0_error(sim):
    """Zeroth-order error of a uniform-pressure state: |a_i| rho_i h_i / P (Read et al. 2010's E0)."""
    s = sim.state
    P = np.full(s.n, float(np.mean(s.P)))
    from reference.forces import compute_derivatives

    d = compute_derivatives(sim.kernel, sim._cache, s.m, s.rho, s.h, s.f, P, s.c, sim.gamma, None)
    e0 = np.sqrt((d.a**2).sum(1)) * s.rho * s.h / P
    return float(np.mean(e0)), float(np.max(e0))


def execute(spec: RunSpec) -> dict:
    """Run one spec with the reference solver and measure it (no files written)."""
    from reference import runner, scenes
    from reference.simulation import SimulationError

    from verification.checks.errors import binned_l1, scene_errors

    params = dict(spec.params)
    scene = scenes.get_scene(spec.scene, **params)
    cfg = runner.make_config(scene, **dict(spec.config))
    out = {"spec": asdict(spec), "key": spec.key(), "problem": spec.problem, "label": spec.label,
           "resolution": spec.resolution}
    t0 = time.perf_counter()
    try:
        res = runner.run_scene(scene, cfg)
    except SimulationError as exc:
        out.update(failed=str(exc), wall_s=time.perf_counter() - t0)
        return out
    s = res.state
    out.update(n=s.n, steps=res.steps, wall_s=res.wall_s, t_end=s.t, neighbour_builds=res.neighbour_builds)
    rec = res.record
    scale_p = max(float(np.sum(s.m * np.abs(s.v).sum(1))), 1e-300)
    out["conservation"] = {
        "mass": float(abs(rec["mass"][-1] - rec["mass"][0]) / rec["mass"][0]),
        "momentum": float(max(np.abs(rec[k] - rec[k][0]).max() for k in ("px", "py", "pz")) / scale_p),
        "angular_momentum": float(max(np.abs(rec[k] - rec[k][0]).max() for k in ("Lx", "Ly", "Lz")) / scale_p),
        "energy": float(np.abs(rec["E_tot"] - rec["E_tot"][0]).max() / abs(rec["E_tot"][0])),
    }
    stride = max(1, len(rec["t"]) // 200)
    out["energy_history"] = {"t": rec["t"][::stride].tolist(),
                             "dE": ((rec["E_tot"][::stride] - rec["E_tot"][0]) / abs(rec["E_tot"][0])).tolist()}
    if spec.scene == "uniform":
        sim = res.simulation
        mean, mx = _e0_error(sim)
        out["errors"] = {"e0_mean": mean, "e0_max": mx, "vmax": float(np.abs(s.v).max())}
        return out
    errs = scene_errors(scene, s)
    c = scene.compare(s.x, s.v, s.t)
    V = s.m / s.rho
    column = {"rho": 0, "u": 1, "p": 2}
    fn = lambda key: (lambda coord: scene.exact_at(coord, s.t)[column[key]])
    for key, q in (("rho", s.rho), ("u", c.u), ("p", s.P)):
        errs[f"binned_l1_{key}"] = binned_l1(c.s, q, V, fn(key), c.region)
    out["errors"] = errs
    # a profile for the plots: at most 3000 particles in the region
    idx = np.flatnonzero(c.region)
    if idx.size > 3000:
        idx = idx[np.linspace(0, idx.size - 1, 3000).astype(int)]
    order = np.argsort(c.s[idx])
    idx = idx[order]
    out["profile"] = {"s": c.s[idx].tolist(), "rho": s.rho[idx].tolist(), "u": c.u[idx].tolist(),
                      "p": s.P[idx].tolist(), "coordinate": c.coordinate, "velocity": c.velocity}
    lo, hi = float(c.s[c.region].min()), float(c.s[c.region].max())
    fine = np.linspace(lo, hi, 1500)
    out["exact_profile"] = {"s": fine.tolist(), **{k: np.asarray(fn(k)(fine), float).tolist() for k in ("rho", "u", "p")}}
    return out


def _cached(cache_dir: Path, spec: RunSpec):
    f = cache_dir / f"{spec.key()}.json"
    if f.exists():
        try:
            return json.loads(f.read_text())
        except (OSError, json.JSONDecodeError):
            return None  # a damaged cache entry is simply redone
    return None


def run_suite(specs, out_dir, *, jobs=None, executor="local", scheduler=None, progress=True, log=None):
    """Execute ``specs`` (skipping cached ones) and return their results in order."""
    out_dir = Path(out_dir)
    cache_dir = out_dir / "cache"
    cache_dir.mkdir(parents=True, exist_ok=True)
    results: dict[str, dict] = {}
    todo = []
    for spec in specs:
        hit = _cached(cache_dir, spec)
        if hit is not None:
            hit["from_cache"] = True  # not stored: marks runs this invocation reused
            results[spec.key()] = hit
        else:
            todo.append(spec)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(specs), initial=len(specs) - len(todo), desc="suite", file=sys.stderr,
                   unit="run", dynamic_ncols=True)

    def finish(spec, res):
        atomic_write_text(cache_dir / f"{spec.key()}.json", dumps(res, indent=None))
        results[spec.key()] = res
        if bar is not None:
            bar.set_postfix_str(spec.describe(), refresh=False)
            bar.update(1)

    # longest first: better packing of parallel work
    todo.sort(key=lambda s: -s.resolution ** ({"sedov3d": 3, "sedov2d": 2, "noh2d": 2, "gresho": 2,
                                                "soundwave2d": 2, "uniform": 2}.get(s.problem, 1)))
    try:
        if not todo:
            pass
        elif executor == "dask":
            from distributed import Client, LocalCluster, as_completed

            cluster = None
            if scheduler:
                client = Client(scheduler)
            else:
                cluster = LocalCluster(n_workers=jobs or os.cpu_count() or 1, threads_per_worker=1,
                                       processes=True, dashboard_address=None)
                client = Client(cluster)
            try:
                futures = {client.submit(execute, spec, pure=False, key=f"sphverify-{spec.key()}"): spec
                           for spec in todo}
                for fut in as_completed(futures):
                    finish(futures[fut], fut.result())
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
        elif (jobs or 1) > 1 and len(todo) > 1:
            from concurrent.futures import ProcessPoolExecutor, as_completed as cf_completed

            with ProcessPoolExecutor(max_workers=jobs) as pool:
                futures = {pool.submit(execute, spec): spec for spec in todo}
                for fut in cf_completed(futures):
                    finish(futures[fut], fut.result())
        else:
            for spec in todo:
                finish(spec, execute(spec))
    finally:
        if bar is not None:
            bar.close()
    return [results[s.key()] for s in specs]
