"""Deliberately broken adapters: negative controls that the checks must catch.

* :data:`no_grad_h` -- the reference with ``f_i = 1`` (no grad-h term): still
  momentum-conserving, but no longer the gradient of the thermal energy, so the
  variational check and the energy-conservation property fail.
* :data:`asymmetric_force` -- each particle of a pair feels only its own pressure
  term, so pair forces are not equal and opposite: momentum is not conserved.

* :data:`mass_slip` -- ``m_i`` where ``m_j`` belongs in the acceleration: invisible
  with equal masses, caught with unequal ones (momentum, the unequal-mass Sod row).
* :data:`receding_viscosity` -- receding pairs feel viscosity as if approaching:
  viscous forces and cooling in a pure expansion, ``dA/dt < 0``.
* :data:`entropy_from_total` -- ``dA/dt`` from the whole ``du/dt``: the entropy of an
  inviscid flow changes.
* :data:`switch_inverted` -- a Balsara switch used backwards: on in shear, off in
  compression.
* :data:`viscosity_ignored` -- asked for viscosity, evaluates without it (an adapter that
  sets a coefficient the code does not read): caught by ``viscosity_acts`` and by the
  suite's shock rows, invisible to the conservation properties.
* :data:`absolute_velocity` -- the viscosity of ``v_i . e_ij`` (``- v_j`` forgotten):
  conserves momentum and energy, but is not Galilean invariant: caught by the suite's
  moving square (``square/moving`` against the square at rest).
* :data:`signal_gamma` -- the signal speed (so the time step and the viscosity) from the
  sound speed of gamma = 5/3 whatever the gas's: conserves everything, invisible at
  gamma = 5/3; caught by the ``signal_speed`` property.
* :data:`step_sound_speed` -- the reference's own ``step`` taking ``cfl H / c`` (the sound
  speed alone, not the signal speed): about twice the declared Courant step; caught by
  ``step_timestep`` only (its derivatives are right).
* :data:`step_first_order` -- the reference's own ``step`` as kick-then-drift with the old
  acceleration (symplectic Euler): caught by ``step_energy_convergence`` and
  ``step_reversibility`` only.
* :data:`kernel_misnormalised` -- the kernel's normalisation 5% high, every density with
  it, the forces derived from those densities (so conserving, invariant and variational
  for its own kernel), declaring no kernel as a foreign code may: caught by the
  consistency study's density bias only.

The reference's own integrators have seeded bugs too, as configurations (they live in
its time line, not behind the adapter protocol), each caught by a suite check of the rows
run with individual time steps (``tests/problems/test_individual_verdicts.py``):
:data:`TIMELINE_FAULTS` -- ``limiter_asleep`` (the limiter never wakes a sleeping
neighbour: the limiter check, a neighbour 16x and more the step of one starting) and
``prediction_sign`` (the inactive neighbours' density predicted with the wrong sign: the
``sedov2d_dt`` row's energy order in dt, 1.0).

Use them as ``--adapter verification.broken:no_grad_h``.
"""
from verification.adapters.protocol import ReferenceCode, ReferenceStepper

__all__ = ["no_grad_h", "asymmetric_force", "mass_slip", "receding_viscosity", "entropy_from_total",
           "switch_inverted", "viscosity_ignored", "absolute_velocity", "signal_gamma", "step_sound_speed",
           "step_first_order", "kernel_misnormalised", "TIMELINE_FAULTS"]

# reference configurations (reference.runner.make_config keywords) with a seeded bug
TIMELINE_FAULTS = {"limiter_asleep": {"timesteps": "individual", "fault": "limiter_asleep"},
                   "prediction_sign": {"timesteps": "individual", "fault": "prediction_sign"}}


def no_grad_h():
    code = ReferenceCode(grad_h=False)
    code.name = "broken: no grad-h term (f_i = 1)"
    return code


def asymmetric_force():
    code = ReferenceCode(antisymmetric=False)
    code.name = "broken: asymmetric pair force"
    return code


def _faulty(fault, **kw):
    code = ReferenceCode(fault=fault, **kw)
    code.name = f"broken: {fault.replace('_', ' ')}"
    return code


def mass_slip():
    return _faulty("mass_slip")


def receding_viscosity():
    return _faulty("receding_viscosity")


def entropy_from_total():
    return _faulty("entropy_from_total")


def switch_inverted():
    code = _faulty("switch_inverted", switch="balsara")
    code.switch = "balsara"
    return code


class _ViscosityIgnored(ReferenceCode):
    def derivatives(self, x, v, m, A, h, box, *, gamma, viscous, formulation="entropy"):
        return super().derivatives(x, v, m, A, h, box, gamma=gamma, viscous=False, formulation=formulation)


def viscosity_ignored():
    code = _ViscosityIgnored()
    code.name = "broken: viscosity asked for, none applied"
    return code


def absolute_velocity():
    """The viscosity sees ``v_i . e_ij`` instead of ``v_ij . e_ij``: caught by the moving
    square (Galilean invariance), not by a flow at rest."""
    return _faulty("absolute_velocity")


def signal_gamma():
    return _faulty("signal_gamma")


def step_sound_speed():
    return ReferenceStepper(step_fault="sound_speed_step")


def step_first_order():
    return ReferenceStepper(step_fault="first_order")


def kernel_misnormalised():
    code = _faulty("kernel_norm")
    code.kernel = None  # declares none, as an adapter for a foreign code may: no variational check
    code.name = "broken: kernel normalised 5% high"
    return code
