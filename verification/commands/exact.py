"""``sphverify exact riemann|sedov|noh``: exact solutions on the command line."""
from __future__ import annotations

import math

from verification.commands.args import UsageError, parse_floats, parse_integer

HELP = "print an exact solution (riemann, sedov, noh)"  # NumPy is imported by the handlers only (``--help`` stays fast)


def add_parser(sub):
    p = sub.add_parser("exact", help=HELP)
    ps = p.add_subparsers(dest="problem", metavar="PROBLEM")
    ps.required = True

    r = ps.add_parser("riemann", help="exact Riemann problem of an ideal gas (Toro)")
    r.add_argument("--left", default="1,0,1", help="left state RHO,U,P (default Sod: 1,0,1)")
    r.add_argument("--right", default="0.125,0,0.1", help="right state RHO,U,P (default Sod: 0.125,0,0.1)")
    r.add_argument("--gamma", default="1.4")
    r.add_argument("--x0", default="0", help="interface position")
    r.add_argument("--t", default=None, help="time at which to sample")
    r.add_argument("--x", default=None, help="positions X1,X2,... (default 11 points in [x0-0.5, x0+0.5])")
    r.add_argument("--precision", default=None, metavar="DIGITS",
                   help="solve with mpmath at this many decimal digits (>= 15) instead of float64: "
                        "for states spanning more than float64 resolves (1e-300 beside 1e300)")
    r.add_argument("--json", action="store_true")
    r.set_defaults(handler=_riemann)

    s = ps.add_parser("sedov", help="Sedov-Taylor point blast (Kamm & Timmes)")
    s.add_argument("--gamma", default="1.4")
    s.add_argument("--nu", default="3", help="1 planar, 2 cylindrical, 3 spherical")
    s.add_argument("--energy", default="1")
    s.add_argument("--rho0", default="1", help="ambient density coefficient: rho = rho0 r^-omega")
    s.add_argument("--omega", default="0", help="ambient density exponent, 0 <= omega < nu (default 0: uniform)")
    s.add_argument("--t", default="1")
    s.add_argument("--r", default=None, help="radii R1,R2,... (default 11 points in [0, 1.2 R_shock])")
    s.add_argument("--json", action="store_true")
    s.set_defaults(handler=_sedov)

    n = ps.add_parser("noh", help="Noh implosion")
    n.add_argument("--gamma", default=str(5.0 / 3.0))
    n.add_argument("--nu", default="3")
    n.add_argument("--rho0", default="1")
    n.add_argument("--t", default="0.6")
    n.add_argument("--r", default=None, help="radii R1,R2,... (default 11 points in [0, 2 R_shock])")
    n.add_argument("--json", action="store_true")
    n.set_defaults(handler=_noh)
    p.set_defaults(handler=lambda a: p.error("choose riemann, sedov or noh"))


def _one(text, name):
    return parse_floats(text, name, count=1)[0]


def _nu(text):
    v = _one(text, "--nu")
    if v not in (1.0, 2.0, 3.0):
        raise UsageError(f"--nu must be 1, 2 or 3, got {text!r}")
    return int(v)


def _table(headers, rows):
    out = ["  ".join(f"{h:>14s}" for h in headers)]
    for row in rows:
        out.append("  ".join(f"{v:>14.7g}" if isinstance(v, float) else f"{str(v):>14s}" for v in row))
    return "\n".join(out)


def _value(v):
    """A float, or for an mpmath value beyond float64's range its decimal text."""
    import mpmath

    f = float(v)
    if math.isfinite(f) or not isinstance(v, mpmath.mpf) or not mpmath.isfinite(v):
        return f
    return mpmath.nstr(v, 12)


def _riemann(args):
    import numpy as np

    from verification.output.jsonio import dumps

    from analytic import riemann

    left = parse_floats(args.left, "--left", 3)
    right = parse_floats(args.right, "--right", 3)
    gamma, x0 = _one(args.gamma, "--gamma"), _one(args.x0, "--x0")
    precision = None if args.precision is None else parse_integer(args.precision, "--precision", 15, 1000)
    sol = riemann.solve(left, right, gamma=gamma, precision=precision)
    out = {"gamma": gamma, "left": left, "right": right, "x0": x0,
           "p_star": _value(sol.p_star), "u_star": _value(sol.u_star),
           "rho_star_left": _value(sol.rho_star_left), "rho_star_right": _value(sol.rho_star_right),
           "left_wave": sol.left_wave, "right_wave": sol.right_wave,
           "vacuum": bool(sol.vacuum), "vacuum_generated": bool(sol.vacuum_generated),
           "wave_speeds": {k: float(getattr(sol.speeds, k)) for k in
                           ("left_head", "left_tail", "contact", "right_tail", "right_head")},
           "precision": precision,
           "samples": []}
    if args.t is not None:
        t = _one(args.t, "--t")
        if not t > 0:
            raise UsageError(f"--t must be positive, got {args.t!r}")
        x = np.array(parse_floats(args.x, "--x")) if args.x is not None else np.linspace(x0 - 0.5, x0 + 0.5, 11)
        rho, u, p, _ = sol.sample(x, t, x0=x0)
        out["t"] = t
        out["samples"] = [{"x": float(a), "rho": _value(b), "u": _value(c), "p": _value(d)}
                          for a, b, c, d in zip(x, rho, u, p)]
    elif args.x is not None:
        raise UsageError("--x needs --t (the time at which to sample)")
    if args.json:
        print(dumps(out))
        return 0
    print(f"Riemann problem, gamma = {gamma:g}: left {left}, right {right}")
    print(f"  waves: left {sol.left_wave}, right {sol.right_wave}; vacuum: {sol.vacuum}")
    print(_table(["p_star", "u_star", "rho_star_L", "rho_star_R"],
                 [[out["p_star"], out["u_star"], out["rho_star_left"], out["rho_star_right"]]]))
    if out["samples"]:
        print(f"\nsampled at t = {out['t']:g}:")
        print(_table(["x", "rho", "u", "p"], [[s["x"], s["rho"], s["u"], s["p"]] for s in out["samples"]]))
    return 0


def _radial(args, sol, default_max, label):
    import numpy as np

    t = _one(args.t, "--t")
    if not t > 0:
        raise UsageError(f"--t must be positive, got {args.t!r}")
    R = float(sol.shock_radius(t))
    r = np.array(parse_floats(args.r, "--r")) if args.r is not None else np.linspace(0.0, default_max * R, 11)
    if np.any(r < 0):
        raise UsageError("--r: radii must not be negative")
    rho, u, p = sol.profile(r, t)
    return t, R, [{"r": float(a), "rho": float(b), "u": float(c), "p": float(d)}
                  for a, b, c, d in zip(r, rho, u, p)]


def _print_radial(title, scalars, samples):
    print(title)
    for k, v in scalars.items():
        print(f"  {k} = {v!r}")
    print(_table(["r", "rho", "u", "p"], [[s["r"], s["rho"], s["u"], s["p"]] for s in samples]))


def _sedov(args):
    from verification.output.jsonio import dumps

    from analytic import sedov  # (and mpmath): imported by the command that needs it, not by every CLI call

    sol = sedov.solve(gamma=_one(args.gamma, "--gamma"), nu=_nu(args.nu), energy=_one(args.energy, "--energy"),
                      rho0=_one(args.rho0, "--rho0"), omega=_one(args.omega, "--omega"))
    t, R, samples = _radial(args, sol, 1.2, "sedov")
    out = {"gamma": sol.gamma, "nu": sol.nu, "energy": sol.energy, "rho0": sol.rho0, "omega": sol.omega,
           "family": sol.family, "t": t, "alpha": sol.alpha, "shock_radius": R,
           "vacuum_radius": float(sol.vacuum_radius(t)), "samples": samples}
    if args.json:
        print(dumps(out))
    else:
        scalars = {"family": sol.family, "alpha": sol.alpha, "shock_radius": R, "t": t}
        if sol.family == "vacuum":
            scalars["vacuum_radius"] = out["vacuum_radius"]
        _print_radial(f"Sedov-Taylor blast, gamma = {sol.gamma:g}, nu = {sol.nu}, omega = {sol.omega:g}",
                      scalars, samples)
    return 0


def _noh(args):
    from verification.output.jsonio import dumps

    from analytic import noh

    sol = noh.solve(gamma=_one(args.gamma, "--gamma"), nu=_nu(args.nu), rho0=_one(args.rho0, "--rho0"))
    t, R, samples = _radial(args, sol, 2.0, "noh")
    out = {"gamma": sol.gamma, "nu": sol.nu, "rho0": sol.rho0, "t": t, "shock_radius": R,
           "shock_speed": sol.shock_speed, "rho_shocked": sol.rho_shocked, "p_shocked": sol.p_shocked,
           "samples": samples}
    if args.json:
        print(dumps(out))
    else:
        _print_radial(f"Noh implosion, gamma = {sol.gamma:g}, nu = {sol.nu}",
                      {"shock_radius": R, "rho_shocked": sol.rho_shocked, "t": t}, samples)
    return 0
