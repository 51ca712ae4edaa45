"""Thermodynamics derived from an energy law by automatic differentiation.

A material only supplies its cold (contact) energy ``e_c(rho)`` [J/kg] and,
for the full-energy variant, a Gruneisen coefficient.  Everything else is
derived here, once, with forward-mode derivatives (``jax.jvp`` with a unit
tangent is the element-wise derivative of an element-wise law):

    p_c = rho^2 de_c/drho                                  (model.md section 1)
    c_c^2 = dp_c/drho                                       (barotropic)
    p(rho, e) = p_c + Gamma rho (e - e_c)                   (Mie-Gruneisen)
    c^2 = dp/drho|_e + p/rho^2 dp/de|_rho                   (isentropic sound speed)
"""
from __future__ import annotations

import jax
import jax.numpy as jnp


def _derivative(f, x):
    """Element-wise derivative of the element-wise function ``f`` at ``x``."""
    return jax.jvp(f, (x,), (jnp.ones_like(x),))


def cold_pressure(material, rho):
    """Contact pressure ``p_c = rho^2 de_c/drho`` [Pa]."""
    _, de = _derivative(material.cold_energy, rho)
    return rho * rho * de


def cold_pressure_and_stiffness(material, rho):
    """``(p_c, dp_c/drho)``: the barotropic pressure and squared sound speed."""
    return _derivative(lambda r: cold_pressure(material, r), rho)


def pressure(material, rho, e):
    """Mie-Gruneisen pressure with the cold curve of ``material`` [Pa]."""
    ec = material.cold_energy(rho)
    return cold_pressure(material, rho) + material.gruneisen * rho * (e - ec)


def sound_speed_squared(material, rho, e):
    """Isentropic ``c^2 = dp/drho|_e + (p/rho^2) dp/de|_rho`` [m^2/s^2]."""
    p, dp_drho = jax.jvp(lambda r: pressure(material, r, e), (rho,), (jnp.ones_like(rho),))
    _, dp_de = jax.jvp(lambda s: pressure(material, rho, s), (e,), (jnp.ones_like(e),))
    return p, dp_drho + p / (rho * rho) * dp_de


def internal_energy(material, rho, p):
    """Invert the Mie-Gruneisen law: ``e = e_c + (p - p_c) / (Gamma rho)``."""
    return material.cold_energy(rho) + (p - cold_pressure(material, rho)) / (material.gruneisen * rho)


def density_from_cold_pressure(material, p, rho_guess, iterations=30):
    """Density with ``p_c(rho) = p``, by Newton's method from ``rho_guess``.

    Used by imposed-pressure boundaries for energy laws without a closed-form
    inverse.  Where ``p <= 0`` the guess is returned (a sonic-vacuum state).
    """

    def body(_, r):
        pc, dp = cold_pressure_and_stiffness(material, r)
        r_new = r - (pc - p) / jnp.where(dp > 0, dp, 1.0)
        return jnp.where(dp > 0, jnp.maximum(r_new, 0.5 * r), 1.01 * r)

    rho = jax.lax.fori_loop(0, iterations, body, rho_guess)
    return jnp.where(p > 0, rho, rho_guess)


def riemann_invariant_increment(material, rho_a, rho_b, nodes=8):
    """``w(rho_b) - w(rho_a)``, with ``dw = c/rho drho`` (barotropic), by Gauss-Legendre."""
    half = 0.5 * (rho_b - rho_a)
    mid = 0.5 * (rho_b + rho_a)
    total = jnp.zeros_like(rho_a)
    for xi, wi in zip(_GL[nodes][0], _GL[nodes][1]):
        r = mid + half * xi
        _, c2 = cold_pressure_and_stiffness(material, r)
        total = total + wi * jnp.sqrt(jnp.maximum(c2, 0.0)) / r
    return half * total


def _gauss_legendre(n):
    import numpy as np

    return tuple(float(v) for v in np.polynomial.legendre.leggauss(n)[0]), tuple(
        float(v) for v in np.polynomial.legendre.leggauss(n)[1]
    )


_GL = {n: _gauss_legendre(n) for n in (4, 8, 16)}
