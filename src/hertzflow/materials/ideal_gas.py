"""Ideal gas: no cold energy, ``p = (gamma - 1) rho e`` (the classical Euler limit)."""
from __future__ import annotations

import jax.numpy as jnp

from ..pytree import pytree_dataclass
from .base import Material, register_material


@register_material("ideal_gas")
@pytree_dataclass
class IdealGas(Material):
    """Calorically perfect gas; ``gruneisen = gamma - 1``."""

    gamma: float
    grain_density: float = 1.0

    @property
    def gruneisen(self):
        return self.gamma - 1.0

    def cold_energy(self, v):
        return jnp.zeros_like(v)
