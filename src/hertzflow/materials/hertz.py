"""Hertz contact energy of compacted grains (model.md section 1).

    delta(alpha) = 1 - alpha_c/alpha  (alpha >= alpha_c), else 0
    e_c = k delta^(5/2),  k = (2/5) K D^(5/2) / m

with ``K`` the Hertz constant of two equal spheres and ``m`` the grain mass
(``materials.grains``).  Closed forms used by the tests and by boundaries:
``p_c = (5/2) k rho_c delta^(3/2)``, ``c^2 = (15/4) k delta^(1/2) (1-delta)^2``,
Riemann invariants ``u +- (2/5) sqrt(15 k) delta^(5/4)``.
"""
from __future__ import annotations

import jax.numpy as jnp

from ..pytree import pytree_dataclass
from . import grains, thermo
from .base import Material, register_material


def overlap(rho, rho_c):
    """Dimensionless overlap ``delta = max(1 - rho_c/rho, 0)``."""
    return jnp.maximum(1.0 - rho_c / rho, 0.0)


@register_material("hertz")
@pytree_dataclass
class HertzMaterial(Material):
    """Grains in Hertzian contact above the critical volume fraction.

    Fields: ``grain_density`` rho_s [kg/m3], ``critical_volume_fraction``
    alpha_c [-], ``k`` [J/kg], ``gruneisen`` Gamma [-] (full-energy variant).
    """

    grain_density: float
    critical_volume_fraction: float
    k: float
    gruneisen: float = 0.0

    @classmethod
    def from_grains(
        cls,
        grain_density,
        grain_diameter,
        young_modulus,
        poisson_ratio,
        critical_volume_fraction,
        gruneisen=0.0,
        **fields,
    ):
        """The material of grains with these properties; ``fields`` go to subclasses' own fields."""
        k = grains.contact_coefficient(grain_density, grain_diameter, young_modulus, poisson_ratio)
        return cls(
            grain_density=float(grain_density),
            critical_volume_fraction=float(critical_volume_fraction),
            k=float(k),
            gruneisen=float(gruneisen),
            **fields,
        )

    @property
    def critical_density(self):
        return self.grain_density * self.critical_volume_fraction

    def cold_energy(self, v):
        """``k delta^(5/2)`` with ``delta = 1 - rho_c v`` (``v`` specific volume, m^3/kg).

        Written ``k delta^3 rsqrt(delta)`` so that the derived pressure and
        sound speed are products of ``delta`` and ``rsqrt(delta)`` (no pow, no
        division); the double-where guard keeps derivatives finite at 0.
        """
        d = 1.0 - self.critical_density * v
        inside = d > 0.0
        ds = jnp.where(inside, d, 1.0)
        return jnp.where(inside, self.k * ds * ds * ds * thermo.rsqrt(ds), 0.0)

    def density_from_cold_pressure(self, p, rho_guess):
        d = (jnp.maximum(p, 0.0) / (2.5 * self.k * self.critical_density)) ** (2.0 / 3.0)
        return jnp.where(p > 0, self.critical_density / (1.0 - d), jnp.minimum(rho_guess, self.critical_density))

    def riemann_invariant(self, rho):
        """``w(rho) = (2/5) sqrt(15 k) delta^(5/4)`` with ``dw/drho = c/rho``."""
        d = overlap(rho, self.critical_density)
        return 0.4 * jnp.sqrt(15.0 * self.k) * jnp.sqrt(d) * d ** 0.75

    def riemann_invariant_increment(self, rho_a, rho_b):
        return self.riemann_invariant(rho_b) - self.riemann_invariant(rho_a)

    # -- hydrostatics (numerics.well_balanced) ---------------------------------
    def enthalpy(self, rho):
        """Cold specific enthalpy ``h = e_c + p_c/rho = k delta^(3/2) (5/2 - 3/2 delta)`` [J/kg].

        ``dh = dp_c/rho``: at rest under gravity ``h + Phi`` is constant
        (``Phi = -g.x``), zero where the grains are out of contact.
        """
        d = overlap(rho, self.critical_density)
        return self.k * d * jnp.sqrt(d) * (2.5 - 1.5 * d)

    def density_from_enthalpy(self, h, iterations=5):
        """Inverse of :meth:`enthalpy` (``rho_c (1 - 16 eps)`` for ``h <= 0``: strictly out of contact
        whatever the rounding of ``1/rho``, so no sound speed): Newton in delta from the
        small-overlap root ``(h/(5k/2))^(2/3)`` (``h(delta)`` is convex for delta < 1/3, so
        the iterates approach the root from above after the first step)."""
        eta = jnp.maximum(h, 0.0) / self.k
        pos = eta > 0.0
        d = jnp.where(pos, (eta / 2.5) ** (2.0 / 3.0), 0.0)
        for _ in range(iterations):
            ds = jnp.where(pos, d, 1.0)
            r = jnp.sqrt(ds)
            f = ds * r * (2.5 - 1.5 * ds) - eta
            fp = 3.75 * r * (1.0 - ds)
            d = jnp.where(pos, jnp.clip(ds - f / fp, 0.0, 0.999), 0.0)
        loose = self.critical_density * (1.0 - 16.0 * jnp.finfo(jnp.result_type(h)).eps)
        return jnp.where(pos, self.critical_density / (1.0 - d), loose)
