"""Boundary conditions per face, filling ghost cells of primitive variables.

Registered by the names used in case files (PyClaw style): ``transmissive``
(zero-gradient extrapolation), ``wall`` (reflective), ``periodic``,
``velocity`` (a piston: mirrored state with normal velocity ``2 u_b - u``, so
the face moves at ``u_b(t)``) and ``pressure`` (imposed normal stress:
ghost density with ``p(rho_b) = p_b(t)``, velocity from the outgoing Riemann
invariant ``u -+ w(rho)``, exact for a rarefaction, Toro 2009 sec. 6.3).
Ghosts are filled axis by axis, so corners are consistent in 2D/3D.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from ..grid import GHOSTS
from ..materials import thermo
from ..pytree import pytree_dataclass
from .signals import Signal
from ..registry import registrar

BOUNDARIES: dict = {}
register_boundary = registrar(BOUNDARIES, attribute="kind")


def _take(w, axis, start, stop):
    return jax.lax.slice_in_dim(w, start, stop, axis=axis + 1)


def _edge(w, axis, side, ng):
    """The ``ng`` interior layers next to the face, ordered outward-mirrored."""
    n = w.shape[axis + 1]
    if side == 0:
        return jnp.flip(_take(w, axis, 0, ng), axis=axis + 1)
    return jnp.flip(_take(w, axis, n - ng, n), axis=axis + 1)


def _replicate(w, axis, side, ng):
    n = w.shape[axis + 1]
    layer = _take(w, axis, 0, 1) if side == 0 else _take(w, axis, n - 1, n)
    return jnp.concatenate([layer] * ng, axis=axis + 1)


@register_boundary("transmissive")
@pytree_dataclass
class Transmissive:
    """Zero-gradient outflow: ghosts copy the edge cell."""

    def ghosts(self, eq, w, axis, side, t, ng):
        return _replicate(w, axis, side, ng)


@register_boundary("periodic")
@pytree_dataclass
class Periodic:
    """Periodic: ghosts come from the opposite face (both faces must be periodic)."""

    def ghosts(self, eq, w, axis, side, t, ng):
        n = w.shape[axis + 1]
        return _take(w, axis, n - ng, n) if side == 0 else _take(w, axis, 0, ng)


@register_boundary("velocity")
@pytree_dataclass
class ImposedVelocity:
    """Face moving with normal velocity ``u_b(t)`` [m/s] (a piston); 0 is a wall."""

    velocity: Signal = Signal()

    def ghosts(self, eq, w, axis, side, t, ng):
        g = _edge(w, axis, side, ng)
        ub = self.velocity(t)
        if hasattr(eq, "mirror"):  # tensor state (hyperelastic: the distortion A) mirrors too
            return eq.mirror(g, axis).at[1 + axis].add(2.0 * ub)
        return g.at[1 + axis].set(2.0 * ub - g[1 + axis])


@register_boundary("wall")
@pytree_dataclass
class Wall(ImposedVelocity):
    """Reflective wall at rest (a piston with zero velocity)."""


@register_boundary("pressure")
@pytree_dataclass
class ImposedPressure:
    """Face loaded by the normal pressure ``p_b(t)`` [Pa] (a load pulse)."""

    pressure: Signal = Signal()

    def ghosts(self, eq, w, axis, side, t, ng):
        g = _replicate(w, axis, side, ng)
        pb = self.pressure(t)
        rho_i, un_i = g[0], g[1 + axis]
        # Outgoing invariant: across the wave entering through the lower face
        # u - w is constant (u + w at the upper face).
        sign = 1.0 if side == 0 else -1.0
        if eq.full:  # acoustic impedance; primitive w[-1] is the thermal pressure
            rho_b = rho_i
            pc = thermo.cold_pressure(eq.material, rho_i)
            p_i = g[eq.dim + 1] + pc
            z = rho_i * eq.sound_speed(eq.to_conserved(g)) + 1e-300
            un_b = un_i + sign * (pb - p_i) / z
            g = g.at[eq.dim + 1].set(jnp.maximum(pb - pc, 0.0))
        else:
            rho_b = eq.material.density_from_cold_pressure(jnp.broadcast_to(pb, rho_i.shape), rho_i)
            un_b = un_i + sign * eq.material.riemann_invariant_increment(rho_i, rho_b)
        return g.at[0].set(rho_b).at[1 + axis].set(un_b)


def pad(eq, faces, w, t, ng=GHOSTS):
    """Add ``ng`` ghost layers on every face; ``faces[axis] = (lower, upper)``."""
    for axis, (lo, hi) in enumerate(faces):
        w = jnp.concatenate(
            [lo.ghosts(eq, w, axis, 0, t, ng), w, hi.ghosts(eq, w, axis, 1, t, ng)], axis=axis + 1
        )
    return w
