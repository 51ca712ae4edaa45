"""What a material is: an energy law plus its parameters, and a registry.

A new energy law is one small class::

    @register_material("my_law")
    @pytree_dataclass
    class MyLaw(Material):
        grain_density: float
        stiffness: float
        gruneisen: float = 0.0
        def cold_energy(self, v):            # J/kg of the specific volume v = 1/rho
            alpha = 1.0 / (self.grain_density * v)
            return self.stiffness * jnp.maximum(alpha - 0.6, 0.0) ** 3

Pressure, sound speed and their inverses then come from ``thermo`` by
automatic differentiation.
"""
from __future__ import annotations

from ..registry import registrar

MATERIALS: dict[str, type] = {}


#: register a material class under the name used in case files (``cls.registry_name``)
register_material = registrar(MATERIALS, attribute="registry_name")


class Material:
    """Base class: subclasses define ``cold_energy(v)`` (``v = 1/rho``) and a ``gruneisen`` field."""

    # Subclasses are pytree dataclasses with a ``grain_density`` field: the
    # bulk density per unit volume fraction (kg/m3; 1 for a plain gas).

    def cold_energy(self, v):
        """Cold (contact) specific energy [J/kg] of the specific volume ``v`` [m^3/kg]."""
        raise NotImplementedError

    def volume_fraction(self, rho):
        return rho / self.grain_density

    # Optional closed forms; the defaults in ``thermo`` are generic.
    def density_from_cold_pressure(self, p, rho_guess):
        from . import thermo

        return thermo.density_from_cold_pressure(self, p, rho_guess)

    def riemann_invariant_increment(self, rho_a, rho_b):
        from . import thermo

        return thermo.riemann_invariant_increment(self, rho_a, rho_b)
