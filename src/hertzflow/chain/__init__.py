"""Discrete 1D chain of Hertzian beads (velocity Verlet in JAX): the microscopic reference."""
from hertzflow.chain.hertz_chain import (
    Boundary,
    ChainResult,
    CoarseFields,
    HertzChain,
    beads_from_volume_fraction,
    chain_energy,
    coarse_grain,
    contact_pressure_from_force,
    simulate,
    stable_time_step,
)

__all__ = [
    "Boundary",
    "ChainResult",
    "CoarseFields",
    "HertzChain",
    "beads_from_volume_fraction",
    "chain_energy",
    "coarse_grain",
    "contact_pressure_from_force",
    "simulate",
    "stable_time_step",
]
