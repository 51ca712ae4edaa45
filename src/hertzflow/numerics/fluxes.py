"""Numerical fluxes: functions ``(equations, q_left, q_right, axis) -> F``, in a registry."""
from __future__ import annotations

import jax
import jax.numpy as jnp
from ..registry import registrar

# States are stacked arrays or tuples of per-variable arrays: combine leaf-wise.
_map = jax.tree_util.tree_map

FLUXES: dict = {}
register_flux = registrar(FLUXES)


@register_flux("rusanov")
def rusanov(eq, ql, qr, axis):
    """Local Lax-Friedrichs (Rusanov 1961; Toro 2009, sec. 10.5.1)."""
    fl, fr = eq.flux(ql, axis), eq.flux(qr, axis)
    s = jnp.maximum(eq.max_speed(ql, axis), eq.max_speed(qr, axis))
    return _map(lambda a, b, l, r: 0.5 * (a + b) - 0.5 * s * (r - l), fl, fr, ql, qr)


@register_flux("hll")
def hll(eq, ql, qr, axis):
    """Harten-Lax-van Leer with Davis wave-speed estimates (Toro 2009, sec. 10.3)."""
    fl, fr = eq.flux(ql, axis), eq.flux(qr, axis)
    sl_min, sl_max = eq.signal_speeds(ql, axis)
    sr_min, sr_max = eq.signal_speeds(qr, axis)
    sl = jnp.minimum(jnp.minimum(sl_min, sr_min), 0.0)
    sr = jnp.maximum(jnp.maximum(sl_max, sr_max), 0.0)
    # sl <= 0 <= sr, so this one formula covers the supersonic cases too.
    width = sr - sl
    safe = jnp.where(width > 0.0, width, 1.0)
    return _map(
        lambda a, b, l, r: jnp.where(width > 0.0, (sr * a - sl * b + sl * sr * (r - l)) / safe, 0.5 * (a + b)),
        fl, fr, ql, qr,
    )


@register_flux("acoustic")
def acoustic(eq, ql, qr, axis):
    """The acoustic (traction-velocity) Godunov flux of the granular model (``Hyperelastic.acoustic_flux``)."""
    return eq.acoustic_flux(ql, qr, axis)
