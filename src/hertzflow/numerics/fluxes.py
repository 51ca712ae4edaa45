"""Numerical fluxes: functions ``(equations, q_left, q_right, axis) -> F``, in a registry."""
from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import lax

from ..registry import registrar

# States are stacked arrays or tuples of per-variable arrays: combine leaf-wise.
_map = jax.tree_util.tree_map

FLUXES: dict = {}
register_flux = registrar(FLUXES)


def face_at(n_f, axis, dim, k):
    """Mask of face ``k`` of the ``n_f`` faces along ``axis`` of a ``dim``-dimensional face array,
    shaped to broadcast against it (boundary faces: ``k = 0`` and ``n_f - 1``)."""
    return (jnp.arange(n_f) == k).reshape([-1 if b == axis else 1 for b in range(dim)])


def paired(fn, ql, qr):
    """``(fn(ql), fn(qr))`` from one evaluation of ``fn`` on both states side by side.

    The states (variables first) are joined along the first cell axis, so XLA compiles one copy
    of ``fn``'s graph (a stress and its derivatives, for the granular model) instead of two: the
    3D granular step compiles in less time, and the arithmetic is the same cell by cell.  Outputs
    with the states' rank are split along axis 1, per-cell fields along axis 0.
    """
    n = ql.shape[1]
    out = fn(jnp.concatenate([ql, qr], axis=1))

    def half(k):
        return lambda x: lax.slice_in_dim(x, k * n, (k + 1) * n, axis=1 if x.ndim == ql.ndim else 0)

    return _map(half(0), out), _map(half(1), out)


@register_flux("rusanov")
def rusanov(eq, ql, qr, axis):
    """Local Lax-Friedrichs (Rusanov 1961; Toro 2009, sec. 10.5.1)."""
    (fl, sl), (fr, sr) = paired(lambda q: (eq.flux(q, axis), eq.max_speed(q, axis)), ql, qr)
    s = jnp.maximum(sl, sr)
    return _map(lambda a, b, l, r: 0.5 * (a + b) - 0.5 * s * (r - l), fl, fr, ql, qr)


@register_flux("hll")
def hll(eq, ql, qr, axis):
    """Harten-Lax-van Leer with Davis wave-speed estimates (Toro 2009, sec. 10.3)."""
    (fl, (sl_min, sl_max)), (fr, (sr_min, sr_max)) = paired(
        lambda q: (eq.flux(q, axis), eq.signal_speeds(q, axis)), ql, qr)
    sl = jnp.minimum(jnp.minimum(sl_min, sr_min), 0.0)
    sr = jnp.maximum(jnp.maximum(sl_max, sr_max), 0.0)
    # sl <= 0 <= sr, so this one formula covers the supersonic cases too.  In the weights
    # sr / width and sl / width (in [0, 1]): products such as sr * F underflow for tiny speeds
    # (loose grains moving at 1e-240 m/s), the weights do not (F(q, q) = F(q) exactly).
    width = sr - sl
    safe = jnp.where(width > 0.0, width, 1.0)
    wr, wl = sr / safe, sl / safe
    return _map(
        lambda a, b, l, r: jnp.where(width > 0.0, wr * a - wl * b + sl * wr * (r - l), 0.5 * (a + b)),
        fl, fr, ql, qr,
    )


@register_flux("acoustic")
def acoustic(eq, ql, qr, axis, balance=None, bound=None, surface=None, band=None):
    """The acoustic (traction-velocity) Godunov flux of the granular model (``Hyperelastic.acoustic_flux``);
    ``balance``: the equilibrium traction jump across each face (well-balanced first-order faces);
    ``surface``: whether the first / last face along ``axis`` is a loaded boundary (interior donor);
    ``band``: the radius of the dead band of the traction jump in the face velocity (``numerics.static_band``)."""
    return eq.acoustic_flux(ql, qr, axis, balance, bound, surface, band)
