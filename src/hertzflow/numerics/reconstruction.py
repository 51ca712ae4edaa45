"""Slope limiters and piecewise-linear reconstruction (Toro 2009, ch. 13-14).

A limiter maps the backward and forward differences ``(a, b)`` of a cell to a
limited slope (per cell width).  Registered by the names used in case files.
"""
from __future__ import annotations

import jax.numpy as jnp
from ..registry import registrar

LIMITERS: dict = {}
register_limiter = registrar(LIMITERS)


@register_limiter("minmod")
def minmod(a, b):
    """``minmod(a, b)``: the smaller slope when signs agree, else 0 (most diffusive TVD)."""
    return jnp.where(a * b > 0.0, jnp.where(jnp.abs(a) < jnp.abs(b), a, b), 0.0)


@register_limiter("vanleer")
def van_leer(a, b):
    """Van Leer's harmonic mean ``2ab/(a+b)`` when signs agree (van Leer 1974)."""
    ab = a * b
    return jnp.where(ab > 0.0, 2.0 * ab / jnp.where(ab > 0.0, a + b, 1.0), 0.0)


@register_limiter("mc")
def monotonized_central(a, b):
    """Monotonized central: ``minmod((a+b)/2, 2a, 2b)`` (van Leer 1977)."""
    c = 0.5 * (a + b)
    m = jnp.minimum(jnp.minimum(jnp.abs(c), 2.0 * jnp.abs(a)), 2.0 * jnp.abs(b))
    return jnp.where(a * b > 0.0, jnp.sign(c) * m, 0.0)
