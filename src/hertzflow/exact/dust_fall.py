"""A uniform layer of loose grains falling onto a floor as a sticky pressureless gas
(``examples/dust_fall_2d.toml``; docs/piles.md, "The kinetic flux between loose cells").

Every grain falls freely at ``-g t`` and stays where it lands.  With ``s = min(g t^2 / 2, H)``
the airborne grains fill ``[0, H - s]`` at their initial density ``rho_0`` and the landed part
``s / H`` of the mass lies in the bottom cell (centre ``dy / 2``); after ``sqrt(2 H / g)``
nothing moves.
"""
import numpy as np


def sticky_fall(t, height, density, width, cell, gravity=9.81):
    """Centre of mass ``((H - s)^2 / 2 + s dy / 2) / H`` [m] and kinetic energy
    ``rho_0 (H - s) W (g t)^2 / 2`` [J per unit length] at times ``t`` of a layer ``height`` high,
    ``width`` wide, at ``density`` [kg/m3], landing in a bottom cell ``cell`` high."""
    t = np.asarray(t, float)
    s = np.minimum(0.5 * gravity * t ** 2, height)
    centre = ((height - s) ** 2 / 2 + s * cell / 2) / height
    return centre, 0.5 * density * (height - s) * width * (gravity * t) ** 2
