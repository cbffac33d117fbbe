"""Ideal-gas equation of state (physics.md sec. 3):
``P = A rho^gamma = (gamma - 1) rho u``, ``c^2 = gamma P / rho``."""
from __future__ import annotations

import numpy as np


def powers(rho, gamma):
    """``rho^(gamma-1)`` and ``rho^gamma``, the two powers the functions below take: a
    caller that evaluates the EOS twice at one density (after a step's kick) passes them
    back instead of computing them again (the same numbers, bit for bit)."""
    return rho ** (gamma - 1.0), rho**gamma


def pressure_from_entropy(A, rho, gamma, rho_powers=None):
    return A * (rho**gamma if rho_powers is None else rho_powers[1])


def energy_from_entropy(A, rho, gamma, rho_powers=None):
    """``u = A rho^(gamma-1) / (gamma - 1)``."""
    return A * (rho ** (gamma - 1.0) if rho_powers is None else rho_powers[0]) / (gamma - 1.0)


def entropy_from_energy(u, rho, gamma, rho_powers=None):
    """``A = (gamma - 1) u / rho^(gamma-1)``."""
    return (gamma - 1.0) * u / (rho ** (gamma - 1.0) if rho_powers is None else rho_powers[0])


def pressure_from_energy(u, rho, gamma):
    return (gamma - 1.0) * rho * u


def sound_speed(P, rho, gamma):
    return np.sqrt(gamma * P / rho)
