"""Equation sets and their registry.

An equation set is a small pytree object with pure functions on state arrays
whose first axis is the variable (``q[i]`` is a field on the grid):
``to_primitive``, ``to_conserved``, ``flux(q, axis)``, ``signal_speeds(q, axis)``,
``max_speed(q, axis)``, ``max_speeds(q)`` (every axis, for the CFL step),
``source(q)``, ``admissible_min(q)`` and named ``conserved_names`` /
``primitive_names`` (Trixi.jl style).
"""
from __future__ import annotations

from ..registry import registrar

EQUATIONS: dict[str, type] = {}


register_equations = registrar(EQUATIONS)
