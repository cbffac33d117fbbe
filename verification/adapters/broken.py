"""Deliberately broken adapters: negative controls that the checks must catch.

* :data:`no_grad_h` -- the reference with ``f_i = 1`` (no grad-h term): still
  momentum-conserving, but no longer the gradient of the thermal energy, so the
  variational check and the energy-conservation property fail.
* :data:`asymmetric_force` -- each particle of a pair feels only its own pressure
  term, so pair forces are not equal and opposite: momentum is not conserved.

Use them as ``--adapter verification.broken:no_grad_h``.
"""
from verification.adapters.protocol import ReferenceCode

__all__ = ["no_grad_h", "asymmetric_force"]


def no_grad_h():
    code = ReferenceCode(grad_h=False)
    code.name = "broken: no grad-h term (f_i = 1)"
    return code


def asymmetric_force():
    code = ReferenceCode(antisymmetric=False)
    code.name = "broken: asymmetric pair force"
    return code
