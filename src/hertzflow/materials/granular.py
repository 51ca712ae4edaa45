"""Granular energy with a shear-dependent contact threshold (model.md section 2).

The state of deformation is the distortion ``A = F^-1`` (d x d); the Finger
tensor ``G = A^T A``, its unimodular part ``g = G / det(G)^(1/d)`` and the
equivalent simple shear

    gamma_s^2 = tr(g) - d = |A|_F^2 / det(A)^(2/d) - d          (>= 0, = gamma^2 in simple shear)

The volume is *not* taken from ``det A``: as model.md prescribes, the volume
fraction comes from the mass equation, ``alpha = rho / rho_s``.  The energy is
therefore a function ``e(v, A)`` of the specific volume ``v = 1/rho`` and of
``A`` through ``g`` only (``e(v, lambda A) = e(v, A)``):

    alpha_c(gamma_s) = alpha_c0 - Dalpha * phi(gamma_s^2 / gamma_0^2)       (contact threshold)
    delta            = 1 - alpha_c(gamma_s) / alpha = 1 - rho_s alpha_c(gamma_s) v
    e(v, A)          = k delta^(5/2)  (delta > 0), else 0
                       + mu / (2 rho_s) * gamma_s^2                          (optional, mu = 0 by default)

Shape laws ``phi(x)``, ``x = gamma_s^2 / gamma_0^2`` (``shear_law``):

* ``"gaussian"`` (default): ``phi = 1 - exp(-x)``; the stress ratio ``|tau|/p``
  peaks at ``gamma_s = gamma_0/sqrt(2)`` at about ``0.858 Dalpha / (gamma_0 alpha_c)``.
* ``"rational"``: ``phi = x / (1 + x)``, smooth, saturating algebraically; the
  ratio peaks at ``gamma_s = gamma_0/sqrt(3)`` at about ``0.650 Dalpha / (gamma_0 alpha_c)``.
* ``"linear-saturating"``: ``phi = min(gamma_s/gamma_0, 1)``, a Coulomb-like law
  with a kink at zero shear (the ratio jumps to ``Dalpha/(gamma_0 alpha_c)`` at
  once) and at ``gamma_s = gamma_0``, where the shear resistance drops to zero.

The optional classical shear term ``mu/(2 rho_s) gamma_s^2`` [J/kg] is an
Eulerian neo-Hookean energy per unit grain mass: in a small simple shear it
gives ``tau = alpha mu gamma`` (shear modulus ``alpha mu``), and it is
convex in shear (a hyperbolic background) but acts on loose grains too.

``cold_energy(v)`` (inherited from :class:`HertzMaterial`) is the energy at
zero shear, so every 1D tool (exact Riemann solver, imposed-pressure
boundaries, Riemann invariants) applies unchanged: in 1D ``gamma_s = 0``
identically and this material *is* the Hertz material.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from ..pytree import pytree_dataclass, static
from . import thermo
from .base import register_material
from .hertz import HertzMaterial

SHEAR_LAWS = ("gaussian", "rational", "linear-saturating")


@jax.custom_jvp
def saturating_exponential(x):
    """``1 - exp(-x)`` (``-expm1(-x)``), accurate for small ``x``, as ``2 tanh(x/2) / (1 + tanh(x/2))``.

    XLA:CPU's float64 ``expm1`` costs 2.5 ns per element here, its ``tanh`` 1.2 (10^6 elements,
    within 2.2 ulp of ``numpy.expm1`` for ``x`` in 1e-300..30); the derivative ``exp(-x)`` is
    ``1 - phi``, so every derivative of the energy is a polynomial in ``phi``.
    """
    t = jnp.tanh(0.5 * x)
    return 2.0 * t / (1.0 + t)


@saturating_exponential.defjvp
def _saturating_exponential_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    phi = saturating_exponential(x)
    return phi, (1.0 - phi) * dx


def determinant(A):
    """``det A`` of a nested d x d tuple of fields (d <= 3)."""
    d = len(A)
    if d == 1:
        return A[0][0]
    if d == 2:
        return A[0][0] * A[1][1] - A[0][1] * A[1][0]
    return (
        A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1])
        - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0])
        + A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0])
    )


def shear_strain_squared(A):
    """``gamma_s^2 = tr(g) - d`` of the distortion ``A`` (nested ``A[i][j]`` of fields).

    Zero for ``d = 1``.  Where ``det A <= 0`` (not admissible) the value is 0,
    so that a bad face state gives no NaN (the cell check reports it).
    """
    d = len(A)
    if d == 1:
        return jnp.zeros_like(A[0][0])
    det = determinant(A)
    ok = det > 0.0
    ds = jnp.where(ok, det, 1.0)
    fro = sum(A[i][j] * A[i][j] for i in range(d) for j in range(d))
    if d == 2:
        scale = 1.0 / ds
    else:
        y = thermo.inverse_cube_root(ds)
        scale = y * y
    return jnp.where(ok, fro * scale - d, 0.0)


@register_material("granular")
@pytree_dataclass
class GranularMaterial(HertzMaterial):
    """Hertz grains whose contact threshold drops with shear (Reynolds dilatancy).

    Fields (besides :class:`HertzMaterial`'s ``grain_density``,
    ``critical_volume_fraction`` = alpha_c0, ``k``): ``threshold_drop`` Dalpha
    [-], ``shear_scale`` gamma_0 [-], ``shear_modulus`` mu [Pa] (optional
    classical shear term, 0: off), ``shear_law`` (static: one of ``SHEAR_LAWS``).
    """

    threshold_drop: float = 0.0
    shear_scale: float = 0.1
    shear_modulus: float = 0.0
    shear_law: str = static("gaussian")

    @classmethod
    def from_grains(
        cls,
        grain_density,
        grain_diameter,
        young_modulus,
        poisson_ratio,
        critical_volume_fraction,
        threshold_drop=0.0,
        shear_scale=0.1,
        shear_modulus=0.0,
        shear_law="gaussian",
    ):
        if shear_law not in SHEAR_LAWS:
            raise ValueError(f"shear_law = {shear_law!r}: allowed {SHEAR_LAWS}")
        return super().from_grains(
            grain_density, grain_diameter, young_modulus, poisson_ratio, critical_volume_fraction,
            threshold_drop=float(threshold_drop), shear_scale=float(shear_scale),
            shear_modulus=float(shear_modulus), shear_law=shear_law,
        )

    # -- shear dependence -------------------------------------------------------
    def shape(self, gamma2):
        """``phi`` as a function of ``gamma_s^2`` (bounded by 1, ``phi(0) = 0``)."""
        x = gamma2 / (self.shear_scale * self.shear_scale)
        if self.shear_law == "gaussian":
            return saturating_exponential(x)
        if self.shear_law == "rational":
            return x / (1.0 + x)
        if self.shear_law == "linear-saturating":
            pos = x > 0.0
            s = jnp.where(pos, jnp.sqrt(jnp.where(pos, x, 1.0)), 0.0)  # zero (sub)gradient at x = 0
            return jnp.minimum(s, 1.0)
        raise ValueError(f"shear_law = {self.shear_law!r}: allowed {SHEAR_LAWS}")

    def threshold(self, gamma2):
        """Contact threshold ``alpha_c(gamma_s) = alpha_c0 - Dalpha phi``."""
        return self.critical_volume_fraction - self.threshold_drop * self.shape(gamma2)

    def overlap(self, v, A):
        """``delta = 1 - rho_s alpha_c(gamma_s) v`` (may be negative: no contact)."""
        return 1.0 - self.grain_density * self.threshold(shear_strain_squared(A)) * v

    def energy(self, v, A):
        """Specific energy ``e(v, A)`` [J/kg]; ``v = 1/rho``, ``A[i][j]`` fields of the distortion."""
        g2 = shear_strain_squared(A)
        d = 1.0 - self.grain_density * self.threshold(g2) * v
        inside = d > 0.0
        ds = jnp.where(inside, d, 1.0)
        e = jnp.where(inside, self.k * ds * ds * ds * thermo.rsqrt(ds), 0.0)
        return e + (0.5 * self.shear_modulus / self.grain_density) * g2
