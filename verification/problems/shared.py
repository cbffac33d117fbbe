"""What several problems share: the table of solver configurations compared on them, the
configurations an adapter can run, and the bands that more than one problem expects.

The bands come from the physics and the literature, never from this solver's numbers:

* **discontinuities** (Sod, Noh, Sedov): first order at best, ``[0.6, 1.2]``: a
  shock-capturing scheme is first order at a discontinuity (Godunov's theorem for
  monotone schemes; Price 2012, JCP 231, 759 for SPH; Borrow et al. 2022, MNRAS 511,
  2367 measure ~0.85 for SWIFT's SPHENIX on Sod).
* **smooth inviscid flow in 1-D on a lattice** (sound wave): second order, ``[1.6, 2.4]``:
  the kernel's second-order truncation error with no zeroth-order (E0) error on a
  1-D lattice, until the wave's O(A^2) nonlinear floor.
* **smooth multi-D flow at a fixed neighbour number** (2-D/3-D sound waves): SPH does
  not converge formally at fixed neighbour number (Zhu, Hernquist & Li 2015, ApJ 800, 6;
  Dehnen & Aly 2012, MNRAS 425, 1068); over practical ladders the error still falls
  (Springel 2010, MNRAS 401, 791). The band asks only that it falls: ``[0.2, 2.4]``.

A problem's own band (Gresho, Kelvin-Helmholtz, the leapfrog's ``dt^2``) is declared in
its module, with its source.
"""
from __future__ import annotations

from verification.checks.verdict import Band

__all__ = ["CONFIGS", "GLASS", "ADAPTER_LABELS", "SHOCK", "SMOOTH_1D", "SMOOTH_MULTID"]

CONFIGS = {  # the small set of configurations compared on each problem
    "default": {},
    "balsara": {"viscosity": "balsara"},
    "cullen_dehnen": {"viscosity": "cullen_dehnen"},
    "wendland4": {"kernel": "wendland4"},
    "energy": {"formulation": "energy"},
    "individual": {"timesteps": "individual"},  # power-of-two bins with the Saitoh-Makino limiter
    "conduction": {"conduction": 1.0},  # Price (2008) artificial conduction, alpha_u = 1
    # multi-D at its best (issue 14; Dehnen & Aly 2012): higher-order kernels, large
    # neighbour numbers (Wendland C6 at ~100 neighbours in 2-D: support radius 5.64
    # spacings), relaxed glass initial conditions (the scene's lattice="glass")
    "quintic": {"kernel": "quintic"},
    "wendland6": {"kernel": "wendland6"},
    "wendland6_ngb100": {"kernel": "wendland6", "eta": 5.64},
    "wendland6_ngb200": {"kernel": "wendland6", "eta": 3.63},  # 3-D: 4/3 pi 3.63^3 = 200 neighbours
    "wendland6_ngb200_2d": {"kernel": "wendland6", "eta": 7.98},  # 2-D: pi 7.98^2 = 200 neighbours
    "wendland2": {"kernel": "wendland2"},
    # Kelvin-Helmholtz: the shear must not be damped by the viscosity meant for shocks
    "inviscid": {"viscosity": "off"},
    "viscous": {"viscosity": "none"},  # constant alpha (the switch "none") where the scene has none
    "cullen_dehnen_conduction": {"viscosity": "cullen_dehnen", "conduction": 1.0},
    # the Cullen-Dehnen switch with the sound speed in alpha_loc (Phantom's form)
    "cullen_dehnen_sound": {"viscosity": "cullen_dehnen", "cd_speed": "sound"},
    "cullen_dehnen_wendland6_ngb100": {"viscosity": "cullen_dehnen", "kernel": "wendland6", "eta": 5.64},
}
# configurations on a relaxed glass: label -> (the lattice configuration it mirrors, config)
GLASS = {"glass": ("default", {}), "wendland6_ngb100_glass": ("wendland6_ngb100", {"kernel": "wendland6", "eta": 5.64})}

# configurations an adapter can run (the protocol has one viscosity on/off and entropy)
# (and the square test's constant-alpha runs at rest, moving and translated: viscosity on/off is in the protocol)
ADAPTER_LABELS = ("default", "viscous", "moving", "shifted")

SHOCK = Band(0.6, 1.2, ("rho", "u", "p"),
             "first order at discontinuities (Godunov; Price 2012; Borrow et al. 2022 measure ~0.85 for SPHENIX)")
SMOOTH_1D = Band(1.6, 2.4, ("rho", "u", "p"),
                 "second order for a smooth inviscid flow on a 1-D lattice (kernel truncation error, no E0 error)")
SMOOTH_MULTID = Band(0.2, 2.4, ("rho", "u", "p"),
                     "must fall: no formal convergence at fixed neighbour number (Zhu et al. 2015; Dehnen & Aly 2012)")


