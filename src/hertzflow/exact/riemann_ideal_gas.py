"""Exact Riemann solver for the 1D Euler equations of an ideal gas.

Follows Toro, "Riemann Solvers and Numerical Methods for Fluid Dynamics",
3rd ed., Springer 2009, ch. 4: the pressure function ``f_L(p) + f_R(p) + du``
(eqs. 4.5-4.9), the star densities of shocks and fans (sec. 4.3), the
sampling of the full wave pattern (sec. 4.5), and the vacuum cases (sec. 4.6:
vacuum right state, vacuum left state, and vacuum generation when
``2 (a_L + a_R)/(gamma - 1) <= u_R - u_L``).  The star pressure is found with
``scipy.optimize.brentq`` on a bracket rather than Toro's Newton iteration.

In a vacuum region ``rho = p = 0`` and ``sample`` returns the free-streaming
velocity ``u = (x - x0)/t`` limited to the adjacent vacuum-front speeds (the
velocity is immaterial there: the momentum vanishes).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy.optimize import brentq

__all__ = ["IdealGasRiemannSolution", "solve"]

WaveKind = Literal["shock", "rarefaction", "none"]


def _f_side(p, rho, pK, a, g):
    """Toro eq. (4.6)/(4.7): velocity change across the K-wave at pressure p."""
    if p > pK:
        A = 2.0 / ((g + 1.0) * rho)
        B = (g - 1.0) / (g + 1.0) * pK
        return (p - pK) * np.sqrt(A / (p + B))
    return 2.0 * a / (g - 1.0) * ((p / pK) ** ((g - 1.0) / (2.0 * g)) - 1.0)


@dataclass(frozen=True)
class IdealGasRiemannSolution:
    """Exact solution of one ideal-gas Riemann problem.

    ``density_star_left/right`` are the densities on either side of the
    contact.  ``speeds`` holds ``'left_shock'`` or ``'left_head'``/``'left_tail'``
    (same for the right) and ``'contact'`` unless a vacuum separates the sides
    (``vacuum=True``; then ``pressure_star = 0`` and ``velocity_star = nan``).
    """

    gamma: float
    left: tuple[float, float, float]
    right: tuple[float, float, float]
    pressure_star: float
    velocity_star: float
    density_star_left: float
    density_star_right: float
    left_wave: WaveKind
    right_wave: WaveKind
    speeds: dict = field(compare=False)
    vacuum: bool

    def sample(self, x, t: float, x0: float = 0.0):
        """Return ``(rho, u, p)`` at positions ``x`` (array) and time ``t > 0``."""
        if not t > 0.0:
            raise ValueError("t must be > 0")
        xi = np.asarray(x, dtype=float)
        xi = (xi - x0) / t
        g = self.gamma
        (rL, uL, pL), (rR, uR, pR) = self.left, self.right
        sp = self.speeds
        rho = np.zeros_like(xi)
        u = np.zeros_like(xi)
        p = np.zeros_like(xi)
        gm, gp = g - 1.0, g + 1.0

        # where the left- and right-side patterns end
        if self.vacuum:
            endL = sp.get("left_tail", -np.inf)
            endR = sp.get("right_tail", np.inf)
        else:
            endL = endR = sp["contact"]

        # --- left side --------------------------------------------------
        if rL > 0.0:
            aL = np.sqrt(g * pL / rL)
            sideL = xi < endL
            if self.left_wave == "shock":
                isL = sideL & (xi < sp["left_shock"])
                fan = np.zeros_like(sideL)
            else:
                isL = sideL & (xi < sp["left_head"])
                fan = sideL & ~isL & (xi < sp["left_tail"])
            star = sideL & ~isL & ~fan
            rho[isL], u[isL], p[isL] = rL, uL, pL
            rho[star], u[star], p[star] = self.density_star_left, self.velocity_star, self.pressure_star
            if fan.any():
                q = np.maximum(2.0 / gp + gm / (gp * aL) * (uL - xi[fan]), 0.0)
                rho[fan] = rL * q ** (2.0 / gm)
                u[fan] = 2.0 / gp * (aL + 0.5 * gm * uL + xi[fan])
                p[fan] = pL * q ** (2.0 * g / gm)
        # --- right side -------------------------------------------------
        if rR > 0.0:
            aR = np.sqrt(g * pR / rR)
            sideR = xi >= endR
            if self.right_wave == "shock":
                isR = sideR & (xi >= sp["right_shock"])
                fan = np.zeros_like(sideR)
            else:
                isR = sideR & (xi >= sp["right_head"])
                fan = sideR & ~isR & (xi >= sp["right_tail"])
            star = sideR & ~isR & ~fan
            rho[isR], u[isR], p[isR] = rR, uR, pR
            rho[star], u[star], p[star] = self.density_star_right, self.velocity_star, self.pressure_star
            if fan.any():
                q = np.maximum(2.0 / gp - gm / (gp * aR) * (uR - xi[fan]), 0.0)
                rho[fan] = rR * q ** (2.0 / gm)
                u[fan] = 2.0 / gp * (-aR + 0.5 * gm * uR + xi[fan])
                p[fan] = pR * q ** (2.0 * g / gm)
        # --- vacuum -----------------------------------------------------
        if self.vacuum:
            gap = (xi >= endL) & (xi < endR)
            lo = endL if np.isfinite(endL) else endR
            hi = endR if np.isfinite(endR) else endL
            u[gap] = np.clip(xi[gap], lo, hi)
        return rho, u, p


def solve(gamma: float, left, right) -> IdealGasRiemannSolution:
    """Solve the ideal-gas Riemann problem; ``left``/``right`` are ``(rho, u, p)``.

    A side with ``rho = 0`` (and ``p = 0``) is a vacuum state (Toro sec. 4.6).
    """
    g = float(gamma)
    rL, uL, pL = map(float, left)
    rR, uR, pR = map(float, right)
    if not g > 1.0:
        raise ValueError("gamma must be > 1")
    for r, p in ((rL, pL), (rR, pR)):
        if r < 0 or p < 0 or (r > 0) != (p > 0):
            raise ValueError("states need rho, p > 0, or rho = p = 0 (vacuum)")
    if rL == 0 and rR == 0:
        raise ValueError("both states are vacuum")
    gm = g - 1.0
    aL = np.sqrt(g * pL / rL) if rL > 0 else 0.0
    aR = np.sqrt(g * pR / rR) if rR > 0 else 0.0

    # ---- vacuum cases (Toro sec. 4.6) ---------------------------------
    if rL == 0.0 or rR == 0.0 or 2.0 * (aL + aR) / gm <= uR - uL:
        speeds: dict[str, float] = {}
        lw: WaveKind = "none"
        rw: WaveKind = "none"
        if rL > 0.0:
            lw = "rarefaction"
            speeds["left_head"], speeds["left_tail"] = uL - aL, uL + 2.0 * aL / gm
        if rR > 0.0:
            rw = "rarefaction"
            speeds["right_head"], speeds["right_tail"] = uR + aR, uR - 2.0 * aR / gm
        speeds = {key: float(v) for key, v in speeds.items()}
        return IdealGasRiemannSolution(
            g, (rL, uL, pL), (rR, uR, pR), pressure_star=0.0,
            velocity_star=float("nan"), density_star_left=0.0, density_star_right=0.0,
            left_wave=lw, right_wave=rw, speeds=speeds, vacuum=True)

    du = uR - uL

    def fun(p):
        return _f_side(p, rL, pL, aL, g) + _f_side(p, rR, pR, aR, g) + du

    if fun(pL) == 0.0 and (rL, uL, pL) == (rR, uR, pR):
        ps = pL
    else:
        hi = max(pL, pR)
        while fun(hi) <= 0.0:
            hi *= 10.0
        ps = brentq(fun, 0.0, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
    fL = _f_side(ps, rL, pL, aL, g)
    fR = _f_side(ps, rR, pR, aR, g)
    us = 0.5 * (uL + uR) + 0.5 * (fR - fL)

    gr = gm / (g + 1.0)
    speeds = {"contact": us}
    if ps > pL:
        lw = "shock"
        rsL = rL * (ps / pL + gr) / (gr * ps / pL + 1.0)
        speeds["left_shock"] = uL - aL * np.sqrt((g + 1) / (2 * g) * ps / pL + gm / (2 * g))
    else:
        lw = "rarefaction"
        rsL = rL * (ps / pL) ** (1.0 / g)
        speeds["left_head"] = uL - aL
        speeds["left_tail"] = us - aL * (ps / pL) ** (gm / (2 * g))
    if ps > pR:
        rw = "shock"
        rsR = rR * (ps / pR + gr) / (gr * ps / pR + 1.0)
        speeds["right_shock"] = uR + aR * np.sqrt((g + 1) / (2 * g) * ps / pR + gm / (2 * g))
    else:
        rw = "rarefaction"
        rsR = rR * (ps / pR) ** (1.0 / g)
        speeds["right_head"] = uR + aR
        speeds["right_tail"] = us + aR * (ps / pR) ** (gm / (2 * g))
    speeds = {key: float(v) for key, v in speeds.items()}
    return IdealGasRiemannSolution(
        g, (rL, uL, pL), (rR, uR, pR), pressure_star=float(ps), velocity_star=float(us),
        density_star_left=float(rsL), density_star_right=float(rsR),
        left_wave=lw, right_wave=rw, speeds=speeds, vacuum=False)
