"""Exact reference solutions (numpy/scipy only, no JAX) for verification.

Modules
-------
``riemann_hertz``
    Exact Riemann solver of the 1D barotropic Hertz system (mass + momentum,
    ``p = (5/2) k rho_c delta^(3/2)``), with the sonic vacuum below ``rho_c``
    and cavitation (a gap opening between two free surfaces at ``rho_c``).
``riemann_ideal_gas``
    Exact Riemann solver of the ideal-gas Euler equations (Toro 2009, ch. 4),
    vacuum states and vacuum generation included.
``dust_fall``
    A uniform layer of loose grains falling onto a floor as a sticky
    pressureless gas (centre of mass and kinetic energy).
``simple_wave``
    Exact smooth right-going simple wave of the barotropic Hertz system on a
    periodic domain (before breaking), with point values, Gauss-Legendre cell
    averages and the breaking time, for convergence-order tests.

The submodules are imported lazily (``hertzflow.exact.riemann_hertz`` etc.).
"""

import importlib

__all__ = ["dust_fall", "riemann_hertz", "riemann_ideal_gas", "simple_wave"]


def __getattr__(name):
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
