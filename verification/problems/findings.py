"""The measured reasons printed under a failing row of the report, by problem and label.

Presentation only (:data:`verification.studies.suite.PRESENTATION_ONLY`): editing a reason
keeps the suite's cache. Each reason was measured on this solver; a row keeps failing until
the method, not the band, changes.
"""

_SEDOV2D = ("the blast's L1 rho converges at ~0.5 over n = 64-192 (where the shock spans 8-24 supports), "
            "below the band's 0.6: the local orders (default 0.58, 0.77, 0.14) fall as the error at the shock "
            "shrinks and the centre's, where the exact density vanishes and SPH's cannot (binned L1 0.063 at "
            "n = 128, 0.067 at 192), takes over; the energy error also grows with n (0.37% at 64, 0.56% at 192; "
            "the energy is deposited over a fixed number of spacings, so the initial hot spot shrinks as n grows)")

_AXIS_FLOOR = ("along a lattice axis the compressed lattice's density bias shifts the sound speed by a fixed "
               "amount (see the phase table), so the error floors: SPH at fixed neighbour number on a lattice "
               "does not converge here; along the diagonal it does (the diagonal row)")

FINDINGS = {
    'kh': {"cullen_dehnen": "the switch keeps alpha at alpha_min = 0.1 in the layer (measured: mean 0.100 over "
                                 "t = 0-0.8, n = 128), so what is left is not the viscosity for shocks: the mode's "
                                 "shortfall (M about a fifth of linear theory's at t = 1.5 at both n = 128 and 256) "
                                 "does not fall with resolution at ~41 neighbours, the zeroth-order (E0) error "
                                 "McNally et al. (2012) trace SPH's poor growth to; Wendland C6 at ~100 neighbours, "
                                 "with a smaller E0 error, converges (growth error 0.98, 0.55, 0.33 at n = 64, 128, "
                                 "256; M 53% of linear theory's at 256: the cullen_dehnen_wendland6_ngb100 row)"},
    'noh2d': {"cullen_dehnen": "the Cullen-Dehnen switch in a cold strong shock: v_sig^2 dominates h^2 A in "
                                 "alpha_loc, so alpha at the shock stays ~0.2 (alpha_max 1; 0.36 with alpha_max 2, "
                                 "measured at n = 32) and the inflow penetrates the shock (L1 rho ~3, not falling); "
                                 "with the sound speed in alpha_loc instead, as Phantom has it, alpha reaches 1 at "
                                 "the shock and the row converges (the cullen_dehnen_sound row)"},
    'sedov2d': {label: _SEDOV2D for label in ("default", "energy", "individual", "balsara")},
    # (the 2-D axis rows with the quintic and Wendland kernels pass since the wave is judged on
    # its mode with the mean state removed: their density's lattice bias, a constant, had
    # floored the particle L1)
    'soundwave2d': {label: _AXIS_FLOOR for label in ("quintic", "wendland6", "wendland6_ngb100")},
    'soundwave3d': {"default": _AXIS_FLOOR,
                "wendland6_ngb200": "the Wendland C6 kernel at ~200 neighbours over-estimates the lattice's "
                                    "density by a fixed 5e-4 (Dehnen & Aly 2012 discuss this bias of Wendland "
                                    "kernels), five times the wave's amplitude: reported as its lattice bias, and "
                                    "its density and pressure modes converge with it removed; its velocity's mode "
                                    "error does not fall (order -0.30 over n = 12-32), the axis wave's "
                                    "sound-speed floor"},
}
