"""Grain-scale Hertz contact constants (model.md section 1).

Two equal elastic spheres of diameter ``D`` pressed with overlap ``s`` carry
the force ``F = K s^(3/2)`` (Hertz; Johnson, *Contact Mechanics*, 1985, ch. 4),
with ``K = E_y sqrt(D) / (3 (1 - nu^2))``.  The continuum coefficient
``k = (2/5) K D^(5/2) / m`` makes the specific energy ``k delta^(5/2)`` equal to
the contact energy per grain mass when ``delta`` is the overlap over ``D``.
"""
from __future__ import annotations

import math


def hertz_constant(young_modulus: float, poisson_ratio: float, grain_diameter: float) -> float:
    """``K`` [N m^-3/2] in ``F = K s^(3/2)`` for two equal spheres."""
    return young_modulus * math.sqrt(grain_diameter) / (3.0 * (1.0 - poisson_ratio**2))


def grain_mass(grain_density: float, grain_diameter: float) -> float:
    """Mass of one spherical grain [kg]."""
    return grain_density * math.pi * grain_diameter**3 / 6.0


def contact_coefficient(
    grain_density: float, grain_diameter: float, young_modulus: float, poisson_ratio: float
) -> float:
    """``k`` [J/kg] of the Hertz contact energy ``e_c = k delta^(5/2)``."""
    K = hertz_constant(young_modulus, poisson_ratio, grain_diameter)
    m = grain_mass(grain_density, grain_diameter)
    return 0.4 * K * grain_diameter**2.5 / m


def chain_sound_speed(K: float, m: float, D: float, F0: float) -> float:
    """Long-wave sound speed ``c0 = L sqrt(k_lin/m)`` of a chain precompressed by ``F0`` [N]."""
    s0 = (F0 / K) ** (2.0 / 3.0)
    L = D - s0
    k_lin = 1.5 * K ** (2.0 / 3.0) * F0 ** (1.0 / 3.0)
    return L * math.sqrt(k_lin / m)
