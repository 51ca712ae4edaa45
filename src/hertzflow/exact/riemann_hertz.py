"""Exact Riemann solver for the 1D barotropic Hertz system.

Equations (design note ``model.md`` section 1, barotropic variant)::

    rho_t + (rho u)_x = 0,    (rho u)_t + (rho u^2 + p)_x = 0,
    delta = max(0, 1 - rho_c/rho),      p = (5/2) k rho_c delta^(3/2),
    c^2 = (15/4) k delta^(1/2) (1 - delta)^2,
    w(rho) = (2/5) sqrt(15 k) delta^(5/4)        (w' = c/rho).

The construction is the classical one for the isentropic/barotropic gas
(Toro, "Riemann Solvers and Numerical Methods for Fluid Dynamics", 3rd ed.,
2009, ch. 4 and ch. 2.4; LeVeque, "Finite Volume Methods for Hyperbolic
Problems", 2002, ch. 13-14): the star velocity satisfies
``u* = u_L - f_L(rho*) = u_R + f_R(rho*)`` with, on side K,

* shock (``rho* > rho_K``):   ``f_K = sqrt((p* - p_K)(1/rho_K - 1/rho*))``,
* rarefaction (``rho* <= rho_K``): ``f_K = w(rho*) - w(rho_K)``.

``p(v)``, ``v = 1/rho``, is convex above ``rho_c`` and ``rho c`` increases with
``rho``, so both families are genuinely nonlinear there and Lax shocks /
centred fans are the admissible waves.  The root is found with ``brentq`` in
the overlap ``delta* in [0, 1]`` (equivalent to ``rho*`` above ``rho_c``, where
``p`` is invertible; the contact law saturates, ``p -> (5/2) k rho_c`` as
``rho -> inf``, so a collision faster than ``f_L(inf) + f_R(inf)`` has no
solution and raises ``ValueError``).

Sonic vacuum and separation (the physical choices of this module):

* A state below ``rho_c`` is a pressureless granular gas (``p = c = w = 0``).
  A shock into it is a compaction front; its speed follows from mass
  conservation, ``S = (rho* u* - rho_K u_K)/(rho* - rho_K)``, and the momentum
  condition is then satisfied automatically by the jump relation.
* ``f(delta=0) = u_R - u_L - w(rho_L) - w(rho_R) >= 0`` means the two sides
  separate at least as fast as fans can relax them to ``rho_c``: the star
  pressure is zero.  A compressed side then expands in a fan whose tail
  reaches ``rho_c`` with speed ``u_L + w(rho_L)`` (left) or ``u_R - w(rho_R)``
  (right); there ``c = 0`` so the tail moves with the grains and no mass
  crosses it (particle paths approach it only asymptotically).  A loose side
  (``rho_K <= rho_c``) carries no wave (reported as a zero-width fan,
  ``head = tail = u_K``).  Between the two tails the medium has *cavitated*:
  the gap is empty, ``rho = p = 0``, and each tail is a free surface (a
  contact-like boundary of grains just touching, at ``rho_c``, or of loose
  grains).  ``sample`` returns ``u = (x - x0)/t`` in the gap (free streaming,
  continuous with both free surfaces); the momentum there is zero anyway.
  When the tail speeds coincide the gap has zero width and the two sides meet
  at a pressureless contact.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy.optimize import brentq

__all__ = ["HertzRiemannSolution", "solve", "pressure", "sound_speed", "riemann_invariant_w"]

WaveKind = Literal["shock", "rarefaction"]


# ---------------------------------------------------------------------------
# Equation of state (vectorised, warning-free)
# ---------------------------------------------------------------------------
def _delta(rho, rho_c):
    rho = np.asarray(rho, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = 1.0 - rho_c / rho
    return np.where(rho > rho_c, d, 0.0)


def pressure(rho, k: float, rho_c: float):
    """Contact pressure ``p = (5/2) k rho_c delta^(3/2)`` (zero below ``rho_c``)."""
    d = _delta(rho, rho_c)
    return 2.5 * k * rho_c * d * np.sqrt(d)


def sound_speed(rho, k: float, rho_c: float):
    """Sound speed ``c = sqrt(15 k / 4) delta^(1/4) (1 - delta)`` (zero below ``rho_c``)."""
    d = _delta(rho, rho_c)
    return np.sqrt(3.75 * k) * np.sqrt(np.sqrt(d)) * (1.0 - d)


def riemann_invariant_w(rho, k: float, rho_c: float):
    """``w(rho) = (2/5) sqrt(15 k) delta^(5/4)``; ``u +- w`` are the Riemann invariants."""
    d = _delta(rho, rho_c)
    return 0.4 * np.sqrt(15.0 * k) * d * np.sqrt(np.sqrt(d))


def _p_of_delta(d, k, rho_c):
    return 2.5 * k * rho_c * d * np.sqrt(d)


def _w_of_delta(d, k):
    return 0.4 * np.sqrt(15.0 * k) * d * np.sqrt(np.sqrt(d))


def _c_of_delta(d, k):
    return np.sqrt(3.75 * k) * np.sqrt(np.sqrt(d)) * (1.0 - d)


def _fan_delta(g, k):
    """Invert ``w(delta) + c(delta) = g`` for ``delta`` (vectorised).

    With ``s = delta^(1/4)``: ``w + c = sqrt(15 k) (s/2 - s^5/10)``, increasing
    and concave on ``[0, 1]``.  Newton from the left bound ``s0 = 2 G`` (where
    the residual is ``<= 0``) converges monotonically from below.
    """
    G = np.clip(np.asarray(g, dtype=float) / np.sqrt(15.0 * k), 0.0, 0.4)
    s = np.minimum(2.0 * G, 1.0)
    for _ in range(60):
        h = 0.5 * s - 0.1 * s**5 - G
        dh = 0.5 - 0.5 * s**4
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(dh > 0.0, -h / dh, 0.0)
        s = np.clip(s + step, 0.0, 1.0)
        if np.all(np.abs(step) <= 1e-15 * np.maximum(s, 1e-300)):
            break
    return s**4


# ---------------------------------------------------------------------------
# Solution object
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class HertzRiemannSolution:
    """Exact solution of one barotropic Hertz Riemann problem.

    ``density_star``/``velocity_star`` are the unique star values, or ``nan``
    when the middle is pressureless and not a single state (cavitation gap, or
    a pressureless contact between different loose densities); the per-side
    values ``density_star_left/right``, ``velocity_star_left/right`` are always
    defined (state just inside each wave).  ``speeds`` holds ``'left_shock'``
    or ``'left_head'``/``'left_tail'`` and the same for the right.
    """

    k: float
    rho_c: float
    left: tuple[float, float]
    right: tuple[float, float]
    density_star: float
    velocity_star: float
    pressure_star: float
    left_wave: WaveKind
    right_wave: WaveKind
    speeds: dict = field(compare=False)
    density_star_left: float
    density_star_right: float
    velocity_star_left: float
    velocity_star_right: float
    cavitation: bool

    # -- sampling -----------------------------------------------------------
    def sample(self, x, t: float, x0: float = 0.0):
        """Return ``(rho, u, p)`` at positions ``x`` (array) and time ``t > 0``."""
        if not t > 0.0:
            raise ValueError("t must be > 0")
        xi = (np.asarray(x, dtype=float) - x0) / t
        k, rc = self.k, self.rho_c
        (rL, uL), (rR, uR) = self.left, self.right
        sp = self.speeds
        rho = np.empty_like(xi)
        u = np.empty_like(xi)

        # left side of the middle
        if self.left_wave == "shock":
            lim_L = sp["left_shock"]
            isL = xi < lim_L
            isfanL = np.zeros_like(xi, dtype=bool)
        else:
            lim_L = sp["left_tail"]
            isL = xi < sp["left_head"]
            isfanL = (~isL) & (xi < lim_L)
        if self.right_wave == "shock":
            lim_R = sp["right_shock"]
            isR = xi >= lim_R
            isfanR = np.zeros_like(xi, dtype=bool)
        else:
            lim_R = sp["right_tail"]
            isR = xi >= sp["right_head"]
            isfanR = (~isR) & (xi >= lim_R)
        isR &= ~(isL | isfanL)
        isfanR &= ~(isL | isfanL)

        mid = ~(isL | isfanL | isR | isfanR)
        # middle: single star state, or (cavitation) empty gap with a
        # pressureless contact at the free surfaces.
        if self.cavitation:
            rho[mid] = 0.0
            u[mid] = xi[mid]
        else:
            left_mid = mid & (xi < self.velocity_star_left)
            right_mid = mid & ~left_mid
            rho[left_mid] = self.density_star_left
            rho[right_mid] = self.density_star_right
            u[mid] = self.velocity_star_left

        rho[isL], u[isL] = rL, uL
        rho[isR], u[isR] = rR, uR
        if isfanL.any():
            wL = float(riemann_invariant_w(rL, k, rc))
            d = _fan_delta(uL + wL - xi[isfanL], k)
            rho[isfanL] = rc / (1.0 - d)
            u[isfanL] = uL + wL - _w_of_delta(d, k)
        if isfanR.any():
            wR = float(riemann_invariant_w(rR, k, rc))
            d = _fan_delta(xi[isfanR] - uR + wR, k)
            rho[isfanR] = rc / (1.0 - d)
            u[isfanR] = uR - wR + _w_of_delta(d, k)
        return rho, u, pressure(rho, k, rc)


# ---------------------------------------------------------------------------
# Solver
# ---------------------------------------------------------------------------
def _f_side(d, rhoK, dK, k, rho_c):
    """Velocity function ``f_K`` of the star overlap ``d`` (scalar)."""
    if rhoK >= rho_c and d <= dK:  # rarefaction (or trivial)
        return float(_w_of_delta(d, k) - _w_of_delta(dK, k))
    if rhoK >= rho_c:
        # shock from a compressed state: stable form of sqrt(dp dv) with
        # dv = (d - dK)/rho_c and (d^1.5 - dK^1.5) = (d-dK)(x^2+xy+y^2)/(x+y)
        x, y = np.sqrt(d), np.sqrt(dK)
        return float((d - dK) * np.sqrt(2.5 * k * (x * x + x * y + y * y) / (x + y)))
    # shock into the sonic vacuum (p_K = 0); zero while d = 0 (rho* <= rho_c)
    dv = 1.0 / rhoK - (1.0 - d) / rho_c
    return float(np.sqrt(_p_of_delta(d, k, rho_c) * dv))


def _shock_mass_flux(d, rhoK, dK, k, rho_c):
    """``m = sqrt((p* - p_K)/(1/rho_K - 1/rho*))`` (stable for weak shocks)."""
    if rhoK >= rho_c:
        x, y = np.sqrt(d), np.sqrt(dK)
        return float(rho_c * np.sqrt(2.5 * k * (x * x + x * y + y * y) / (x + y)))
    dv = 1.0 / rhoK - (1.0 - d) / rho_c
    return float(np.sqrt(_p_of_delta(d, k, rho_c) / dv))


def solve(k: float, rho_c: float, left, right) -> HertzRiemannSolution:
    """Solve the barotropic Hertz Riemann problem.

    Parameters
    ----------
    k : contact stiffness [J/kg] (``e_c = k delta^(5/2)``).
    rho_c : bulk density at the critical packing, ``rho_s alpha_c``.
    left, right : ``(rho, u)`` of each side, ``rho > 0`` (may be below ``rho_c``).
    """
    k, rho_c = float(k), float(rho_c)
    rL, uL = map(float, left)
    rR, uR = map(float, right)
    if not (k > 0 and rho_c > 0 and rL > 0 and rR > 0):
        raise ValueError("k, rho_c and both densities must be > 0")
    dL, dR = float(_delta(rL, rho_c)), float(_delta(rR, rho_c))
    wL, wR = float(_w_of_delta(dL, k)), float(_w_of_delta(dR, k))
    cL, cR = float(_c_of_delta(dL, k)), float(_c_of_delta(dR, k))
    du = uR - uL

    def fun(d):
        return _f_side(d, rL, dL, k, rho_c) + _f_side(d, rR, dR, k, rho_c) + du

    f0 = fun(0.0)
    if f0 >= 0.0:
        # pressureless middle: fans end at rho_c (or no wave on a loose side)
        uTL, uTR = uL + wL, uR - wR
        rTL, rTR = min(rL, rho_c), min(rR, rho_c)
        cav = uTR > uTL
        same = (not cav) and rTL == rTR
        speeds = {"left_head": uL - cL, "left_tail": uTL,
                  "right_head": uR + cR, "right_tail": uTR}
        return HertzRiemannSolution(
            k, rho_c, (rL, uL), (rR, uR),
            density_star=rTL if same else float("nan"),
            velocity_star=float("nan") if cav else uTL,
            pressure_star=0.0, left_wave="rarefaction", right_wave="rarefaction",
            speeds=speeds, density_star_left=rTL, density_star_right=rTR,
            velocity_star_left=uTL, velocity_star_right=uTR, cavitation=cav)

    f1 = fun(1.0)
    if f1 <= 0.0:
        raise ValueError(
            "no solution: the collision is faster than the saturated Hertz law "
            f"can stop (u_L - u_R = {-du:g} >= {-(f1 - du):g})")
    if fun(dL) == 0.0 and dL == dR:
        ds = dL  # trivial problem: keep the state exactly
    else:
        ds = brentq(fun, 0.0, 1.0, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
    fLs = _f_side(ds, rL, dL, k, rho_c)
    fRs = _f_side(ds, rR, dR, k, rho_c)
    us = 0.5 * ((uL - fLs) + (uR + fRs))
    rs = rho_c / (1.0 - ds) if ds < 1.0 else float("inf")
    ps = float(_p_of_delta(ds, k, rho_c))
    cs = float(_c_of_delta(ds, k))

    speeds: dict[str, float] = {}
    if rL >= rho_c and ds <= dL:
        lw: WaveKind = "rarefaction"
        speeds["left_head"], speeds["left_tail"] = uL - cL, us - cs
    else:
        lw = "shock"
        speeds["left_shock"] = uL - _shock_mass_flux(ds, rL, dL, k, rho_c) / rL
    if rR >= rho_c and ds <= dR:
        rw: WaveKind = "rarefaction"
        speeds["right_head"], speeds["right_tail"] = uR + cR, us + cs
    else:
        rw = "shock"
        speeds["right_shock"] = uR + _shock_mass_flux(ds, rR, dR, k, rho_c) / rR
    return HertzRiemannSolution(
        k, rho_c, (rL, uL), (rR, uR), density_star=rs, velocity_star=us,
        pressure_star=ps, left_wave=lw, right_wave=rw, speeds=speeds,
        density_star_left=rs, density_star_right=rs,
        velocity_star_left=us, velocity_star_right=us, cavitation=False)
