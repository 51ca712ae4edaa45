"""One finite-volume step: first-order Godunov or unsplit MUSCL-Hancock.

MUSCL-Hancock (van Leer 1984; Toro 2009, sec. 14.4), in any dimension:
1. limited slopes of the primitive variables along each axis;
2. face values ``w -+ slope/2`` evolved by half a step with the flux
   differences of *all* axes and half the source (unsplit predictor);
3. a numerical flux (Rusanov, HLL) at each face between the evolved values;
4. conservative update ``q - dt sum_a (F_{a,i+1/2} - F_{a,i-1/2}) / dx_a + dt S(q)``.
Godunov: the same with zero slopes and no predictor.
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from ..grid import GHOSTS
from .boundaries import pad
from . import positivity as _positivity
from .fluxes import FLUXES
from .reconstruction import LIMITERS


@dataclasses.dataclass(frozen=True)
class Scheme:
    """The compile-time choice of numerics (hashable: a static jit argument)."""

    reconstruction: str = "muscl-hancock"
    limiter: str = "minmod"
    flux: str = "rusanov"
    cfl: float = 0.8
    #: Zhang-Shu scaling + a posteriori first-order fallback (``numerics.positivity``)
    positivity: bool = False


def _sl(x, axis, start, stop):
    return jax.lax.slice_in_dim(x, start, stop, axis=axis + 1)


def _crop(x, dim, keep_axis, lo, hi_off):
    """Crop every spatial axis except ``keep_axis`` to ``[lo, n - hi_off)``."""
    for b in range(dim):
        if b != keep_axis:
            x = _sl(x, b, lo, x.shape[b + 1] - hi_off)
    return x


def flux_divergence(scheme, eq, faces, q, t, dt, dx):
    """``(-sum_a dF_a/dx_a, q_half)`` over interior cells.

    ``q_half`` is the state at which the source is evaluated: the Hancock
    half-step cell state (second order in time), or ``q`` for Godunov.
    """
    w = pad(eq, faces, eq.to_primitive(q), t, GHOSTS)
    kinds = tuple((getattr(lo, "kind", None), getattr(hi, "kind", None)) for lo, hi in faces)
    return _divergence(scheme, eq, w, dt, dx, q=q, kinds=kinds)


def flux_divergence_padded(scheme, eq, qp, dt, dx):
    """The same on a conserved state that already carries its ghost layers."""
    return _divergence(scheme, eq, eq.to_primitive(qp), dt, dx)


def _face_divergence(eq, numflux, minus, plus, dx):
    """``-sum_a dF_a/dx_a`` over the interior from evolved face states on region R."""
    dim = eq.dim
    rhs = 0.0
    for a in range(dim):
        m = _crop(minus[a], dim, a, 1, 1)
        p = _crop(plus[a], dim, a, 1, 1)
        n_r = m.shape[a + 1]  # = n + 2
        f = numflux(eq, _sl(p, a, 0, n_r - 1), _sl(m, a, 1, n_r), a)  # n + 1 faces
        rhs = rhs - (_sl(f, a, 1, f.shape[a + 1]) - _sl(f, a, 0, f.shape[a + 1] - 1)) / dx[a]
    return rhs


def _divergence(scheme, eq, w, dt, dx, q=None, kinds=None):
    dim = eq.dim
    ng = GHOSTS
    n_pad = w.shape[1:]
    numflux = FLUXES[scheme.flux]

    if scheme.reconstruction == "godunov":
        # faces between padded cells ng-1 .. n+ng along each axis
        rhs = 0.0
        for a in range(dim):
            wa = _crop(w, dim, a, ng, ng)
            qa = eq.to_conserved(_sl(wa, a, ng - 1, n_pad[a] - ng + 1))
            ql = _sl(qa, a, 0, qa.shape[a + 1] - 1)
            qr = _sl(qa, a, 1, qa.shape[a + 1])
            f = numflux(eq, ql, qr, a)
            rhs = rhs - (_sl(f, a, 1, f.shape[a + 1]) - _sl(f, a, 0, f.shape[a + 1] - 1)) / dx[a]
        return rhs, eq.to_conserved(_crop(w, dim, -1, ng, ng)) if eq.gravity_on else None

    limiter = LIMITERS[scheme.limiter]
    # Region R: padded indices 1 .. N-2 on every axis (one ghost layer each side).
    wc = w
    for b in range(dim):
        wc = _sl(wc, b, 1, n_pad[b] - 1)
    minus, plus = [], []
    for a in range(dim):
        wa = _crop(w, dim, a, 1, 1)
        back = _sl(wa, a, 1, n_pad[a] - 1) - _sl(wa, a, 0, n_pad[a] - 2)
        fwd = _sl(wa, a, 2, n_pad[a]) - _sl(wa, a, 1, n_pad[a] - 1)
        half = 0.5 * limiter(back, fwd)
        if scheme.positivity:
            half = _positivity.scale_slopes(eq, wc, half)
        minus.append(eq.to_conserved(wc - half))
        plus.append(eq.to_conserved(wc + half))
    pred = 0.0
    for a in range(dim):
        pred = pred - (0.5 * dt / dx[a]) * (eq.flux(plus[a], a) - eq.flux(minus[a], a))
    if eq.gravity_on:
        pred = pred + 0.5 * dt * eq.source(eq.to_conserved(wc))
        if kinds:
            pred = mirror_gravity(eq, eq.to_conserved(wc), pred, dt, kinds)
    if scheme.positivity:
        if q is None:  # a pre-padded state: take the interior from w
            q = eq.to_conserved(_crop(w, dim, -1, ng, ng))
        return _positivity.divergence(
            eq, q, wc, minus, plus, pred, dt, dx,
            lambda m, p: _face_divergence(eq, numflux, m, p, dx), kinds or ((None, None),) * dim,
        )
    rhs = _face_divergence(eq, numflux, [m + pred for m in minus], [p + pred for p in plus], dx)
    q_half = None
    if eq.gravity_on:
        q_half = eq.to_conserved(wc) + pred
        for b in range(dim):
            q_half = _sl(q_half, b, 1, q_half.shape[b + 1] - 1)
    return rhs, q_half


#: boundaries whose ghost cells mirror the interior (normal velocity reversed)
MIRRORING = ("wall", "velocity")


def mirror_gravity(eq, qc, pred, dt, kinds):
    """Ghost cells of a wall or piston mirror the interior, so they must feel mirrored
    gravity too: else both face states of the wall face fall with ``dt g / 2`` after the
    predictor and mass crosses the wall (``rho g dt / 2`` per unit area and time;
    measured 2.5e-2 of the mass in a run of grains falling onto a floor)."""
    for a, sides in enumerate(kinds):
        flipped = dataclasses.replace(eq, gravity=tuple(-g if b == a else g for b, g in enumerate(eq.gravity)))
        n = qc.shape[a + 1]
        for side, kind in enumerate(sides):
            if kind not in MIRRORING:
                continue
            lo, hi = (0, 1) if side == 0 else (n - 1, n)
            g = jax.lax.slice_in_dim(qc, lo, hi, axis=a + 1)
            fix = 0.5 * dt * (flipped.source(g) - eq.source(g))
            pred = jax.lax.dynamic_update_slice_in_dim(
                pred, jax.lax.slice_in_dim(pred, lo, hi, axis=a + 1) + fix, lo, axis=a + 1
            )
    return pred


def step(scheme, eq, faces, q, t, dt, dx):
    """Advance ``q`` (interior cells, variables first) from ``t`` to ``t + dt``."""
    rhs, q_half = flux_divergence(scheme, eq, faces, q, t, dt, dx)
    q_new = q + dt * rhs
    if eq.gravity_on:
        q_new = q_new + dt * eq.source(q_half)
    return q_new


def stable_dt(scheme, eq, q, dx):
    """CFL step for the unsplit scheme: ``cfl / sum_a (max|s_a| / dx_a + sqrt(|g_a| / 2 dx_a))``."""
    rate = 0.0
    for a in range(eq.dim):
        rate = rate + jnp.max(eq.max_speed(q, a)) / dx[a]
        if eq.gravity_on:  # a grain at rest falls one cell in sqrt(2 dx / g): pressureless gas at rest
            rate = rate + jnp.sqrt(jnp.abs(eq.gravity[a]) / (2.0 * dx[a]))
    return scheme.cfl / rate, rate
