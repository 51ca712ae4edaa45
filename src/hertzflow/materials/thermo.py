"""Thermodynamics derived from an energy law by automatic differentiation.

A material supplies its cold (contact) energy as a function of the specific
volume, ``e_c(v)`` [J/kg] with ``v = 1/rho`` [m^3/kg], and a Gruneisen
coefficient for the full-energy variant.  Everything else is derived here
with forward-mode derivatives (``jax.jvp`` with a unit tangent is the
element-wise derivative of an element-wise law):

    p_c   = -de_c/dv                                       (model.md: p = rho^2 de/drho)
    c_c^2 = dp_c/drho = v^2 d^2e_c/dv^2                     (barotropic)
    p(rho, e) = p_c + Gamma rho (e - e_c)                   (Mie-Gruneisen)
    c^2 = dp/drho|_e + p/rho^2 dp/de|_rho                   (isentropic sound speed)

Differentiating in ``v`` rather than ``rho`` is the same thermodynamics
(``rho^2 d/drho = -d/dv``) without the divisions that the chain rule through
``1/rho`` would add to every evaluation: the one division, ``v = 1/rho``, is
shared with the velocity ``u = (rho u) v``.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from ..xla import materialize


def _jvp1(f, x):
    return jax.jvp(f, (x,), (jnp.ones_like(x),))


def specific_volume(rho):
    return 1.0 / rho


def cold_energy(material, rho):
    """``e_c(rho)`` [J/kg]."""
    return material.cold_energy(specific_volume(rho))


def cold_pressure(material, rho):
    """Contact pressure ``p_c = -de_c/dv = rho^2 de_c/drho`` [Pa]."""
    _, de = _jvp1(material.cold_energy, specific_volume(rho))
    return -de


def cold_pressure_and_stiffness(material, rho):
    """``(p_c, dp_c/drho)``: the barotropic pressure and squared sound speed."""
    v = specific_volume(rho)
    minus_p, d2e = _jvp1(lambda s: _jvp1(material.cold_energy, s)[1], v)
    # where(d2e == 0): a near-vacuum state (v*v overflows) without contact stays at c = 0, not NaN
    return -minus_p, jnp.where(d2e == 0.0, 0.0, v * v * d2e)


def pressure(material, rho, e):
    """Mie-Gruneisen pressure with the cold curve of ``material`` [Pa]."""
    v = specific_volume(rho)
    ec, de = _jvp1(material.cold_energy, v)
    return -de + material.gruneisen * rho * (e - ec)


def sound_speed_squared(material, rho, e):
    """``(p, c^2)`` with ``c^2 = dp/drho|_e + (p/rho^2) dp/de|_rho`` [Pa, m^2/s^2]."""
    v = specific_volume(rho)
    g = material.gruneisen

    def cold(s):  # (e_c, -p_c) and their v-derivatives in one pass
        return _jvp1(material.cold_energy, s)

    (ec, de), (dec, d2e) = jax.jvp(cold, (v,), (jnp.ones_like(v),))
    pc = -de
    p = pc + g * rho * (e - ec)
    # d/drho = -v^2 d/dv at fixed e:  dp_c/drho = v^2 e_c'',  d(e_c)/drho = -v^2 e_c' = p_c v^2
    dp_drho = jnp.where(d2e == 0.0, 0.0, v * v * d2e) + g * (e - ec) - g * rho * jnp.where(pc == 0.0, 0.0, pc * v * v)
    dp_de = g * rho
    return p, dp_drho + p * v * v * dp_de


def internal_energy(material, rho, p):
    """Invert the Mie-Gruneisen law: ``e = e_c + (p - p_c) / (Gamma rho)``."""
    return cold_energy(material, rho) + (p - cold_pressure(material, rho)) / (material.gruneisen * rho)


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
    for xi, wi in zip(*_GL[nodes]):
        r = mid + half * xi
        _, c2 = cold_pressure_and_stiffness(material, r)
        total = total + wi * jnp.sqrt(jnp.maximum(c2, 0.0)) / r
    return half * total


def _gauss_legendre(n):
    import numpy as np

    x, w = np.polynomial.legendre.leggauss(n)
    return tuple(map(float, x)), tuple(map(float, w))


_GL = {n: _gauss_legendre(n) for n in (4, 8, 16)}


@jax.custom_jvp
def rsqrt(x):
    """``1/sqrt(x)`` whose derivatives are products (``d rsqrt = -r^3/2``), no divisions.

    Energy laws with half-integer powers (Hertz: ``delta^(5/2) = delta^3 rsqrt(delta)``)
    then differentiate into polynomials of ``delta`` and ``rsqrt(delta)``.

    Computed as ``sqrt(x) / x``: XLA:CPU's float64 ``rsqrt`` (and ``1/sqrt(x)``, which its
    simplifier turns into one) costs 2.4 ns per element here against 0.6 for a square root and a
    division (measured over 10^6 cells, docs/performance.md).  ``x > 0`` (callers guard 0).
    """
    return jnp.sqrt(x) / x


@jax.custom_jvp
def inverse_cube_root(x):
    """``x^(-1/3)`` for ``x > 0`` (subnormal ``x`` is taken as the smallest normal number).

    XLA:CPU's ``x ** (-1/3)`` (a ``power``) costs 7-11 ns per element here and is 59 ulp off;
    ``cbrt`` 8-12 ns.  Here: the classical exponent-dividing seed on the high 32 bits (within 11 %),
    then Newton's division-free ``y (4 - x y^3) / 3`` (five steps in float64, four in float32):
    1.0 ns and 1.5 ulp, in one loop fusion with its users (docs/performance.md).  The derivative
    ``-y^4/3`` is a product.
    """
    dtype = jnp.result_type(x)
    f64 = dtype == jnp.float64
    x = jnp.maximum(x, jnp.finfo(dtype).tiny)
    if f64:  # the seed from the high word (exponent and 20 bits of mantissa), divided by 3 as a product
        u = jnp.uint64
        hi = jax.lax.bitcast_convert_type(x, u) >> u(32)
        third = (hi * u(0xAAAAAAAB)) >> u(33)  # hi // 3, exact for hi < 2^32
        y = jax.lax.bitcast_convert_type((u(0x5540A3D7) - third) << u(32), jnp.float64)
    else:
        i = jax.lax.bitcast_convert_type(x, jnp.int32)
        y = jax.lax.bitcast_convert_type(jnp.int32(0x54AFC963) - i // 3, dtype)
    for _ in range(5 if f64 else 4):
        y = y * (4.0 - x * y * y * y) * (1.0 / 3.0)
    return y


@inverse_cube_root.defjvp
def _inverse_cube_root_jvp(primals, tangents):
    (x,), (t,) = primals, tangents
    # held in memory where derivatives are taken: the 3D acoustic matrix reads y in many fusions,
    # each of which would redo the seed and the Newton steps (3D max_speed 6.9 -> 6.2 ms on 32^3)
    y = materialize(inverse_cube_root(x))
    y2 = y * y
    return y, (-1.0 / 3.0) * y2 * y2 * t


def root(x, d):
    """``x^(1/d)`` for ``d`` = 1, 2, 3 (``x > 0``) without XLA's ``power``: ``x``, ``sqrt(x)``, ``x y^2``."""
    if d == 1:
        return x
    if d == 2:
        return jnp.sqrt(x)
    y = inverse_cube_root(x)
    return x * y * y


@rsqrt.defjvp
def _rsqrt_jvp(primals, tangents):
    (x,), (t,) = primals, tangents
    r = rsqrt(x)
    return r, -0.5 * r * r * r * t
