"""Exact smooth right-going simple wave of the barotropic Hertz system.

Riemann invariants ``J+- = u +- w(rho)``, ``w = (2/5) sqrt(15 k) delta^(5/4)``,
constant along ``dx/dt = u +- c`` (Toro, "Riemann Solvers and Numerical
Methods for Fluid Dynamics", 3rd ed., 2009, sec. 2.4 / 4.4; Courant &
Friedrichs, "Supersonic Flow and Shock Waves", 1948, sec. 29-35).  Initial
data on a periodic domain of length ``L``::

    alpha(x, 0) = alpha0 + A sin(2 pi x / L),   rho = rho_s alpha,
    u(x, 0)     = w(rho(x, 0)) - w(rho_s alpha0)        (J- = -w(rho0) uniform)

so the solution is a simple wave: ``rho`` is constant along the straight
characteristics ``x = x0 + lambda(rho(x0, 0)) t`` with
``lambda = u + c = w(rho) - w(rho0) + c(rho)``, until they first cross at
``t_b = -1 / min_x0 d lambda/d x0`` (``d lambda/d rho > 0``: the Hertz system is
genuinely nonlinear above ``rho_c``).  All states must stay above the critical
packing: ``alpha0 - |A| > alpha_c``.

Parameters everywhere (keyword-only): ``k`` [J/kg], ``rho_s`` grain density,
``alpha_c`` critical packing (``rho_c = rho_s alpha_c``), ``alpha0`` mean
packing, ``A`` amplitude of the packing perturbation, ``L`` period.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize_scalar

__all__ = [
    "simple_wave_initial",
    "simple_wave_exact",
    "simple_wave_cell_average",
    "breaking_time",
    "characteristic_speed",
]


def _check(k, rho_s, alpha_c, alpha0, A, L):
    if not (k > 0 and rho_s > 0 and L > 0 and 0 < alpha_c < alpha0 - abs(A)):
        raise ValueError("need k, rho_s, L > 0 and alpha_c < alpha0 - |A| (all states compressed)")


def _delta(rho, rho_c):
    return 1.0 - rho_c / rho


def _w(rho, k, rho_c):
    d = _delta(rho, rho_c)
    return 0.4 * np.sqrt(15.0 * k) * d * np.sqrt(np.sqrt(d))


def _c(rho, k, rho_c):
    d = _delta(rho, rho_c)
    return np.sqrt(3.75 * k) * np.sqrt(np.sqrt(d)) * (1.0 - d)


def _alpha0_of(x0, alpha0, A, L):
    return alpha0 + A * np.sin(2.0 * np.pi * np.asarray(x0, dtype=float) / L)


def characteristic_speed(rho, *, k, rho_s, alpha_c, alpha0):
    """``lambda = u + c = w(rho) - w(rho_s alpha0) + c(rho)`` on the simple wave."""
    rho_c = rho_s * alpha_c
    return _w(rho, k, rho_c) - _w(rho_s * alpha0, k, rho_c) + _c(rho, k, rho_c)


def _dlambda_drho(rho, k, rho_c):
    # d(w + c)/d delta = sqrt(15 k)/8 delta^(-3/4) (1 - delta);  d delta/d rho = (1-delta)^2/rho_c
    d = _delta(rho, rho_c)
    return np.sqrt(15.0 * k) / 8.0 * (1.0 - d) ** 3 / (rho_c * d ** 0.75)


def simple_wave_initial(x, *, k, rho_s, alpha_c, alpha0, A, L):
    """Initial ``(rho, u)`` at positions ``x``."""
    _check(k, rho_s, alpha_c, alpha0, A, L)
    rho_c = rho_s * alpha_c
    rho = rho_s * _alpha0_of(x, alpha0, A, L)
    return rho, _w(rho, k, rho_c) - _w(rho_s * alpha0, k, rho_c)


def breaking_time(*, k, rho_s, alpha_c, alpha0, A, L):
    """First crossing of characteristics, ``t_b = -1 / min_x0 d lambda(x0)/d x0``."""
    _check(k, rho_s, alpha_c, alpha0, A, L)
    rho_c = rho_s * alpha_c
    kx = 2.0 * np.pi / L

    def slope(x0):
        rho = rho_s * _alpha0_of(x0, alpha0, A, L)
        return _dlambda_drho(rho, k, rho_c) * rho_s * A * kx * np.cos(kx * x0)

    xs = np.linspace(0.0, L, 2049)
    i = int(np.argmin(slope(xs)))
    h = L / 2048
    res = minimize_scalar(slope, bounds=(xs[i] - h, xs[i] + h), method="bounded",
                          options={"xatol": 1e-12 * L})
    smin = min(float(res.fun), float(slope(xs[i])))
    if smin >= 0.0:
        return float("inf")
    return -1.0 / smin


def simple_wave_exact(x, t, *, k, rho_s, alpha_c, alpha0, A, L, tol=1e-14, maxiter=100):
    """Exact ``(rho, u)`` at positions ``x`` and time ``0 <= t < t_b``.

    Solves ``F(x0) = x0 + lambda(x0) t - x = 0`` for the foot ``x0`` of the
    characteristic by Newton's method safeguarded by bisection on the bracket
    ``[x - lambda_max t, x - lambda_min t]`` (``F`` is increasing for
    ``t < t_b``; ``x0`` is not reduced modulo ``L``, the data are periodic).
    """
    _check(k, rho_s, alpha_c, alpha0, A, L)
    x = np.asarray(x, dtype=float)
    if t == 0:
        return simple_wave_initial(x, k=k, rho_s=rho_s, alpha_c=alpha_c, alpha0=alpha0, A=A, L=L)
    if t < 0 or t >= breaking_time(k=k, rho_s=rho_s, alpha_c=alpha_c, alpha0=alpha0, A=A, L=L):
        raise ValueError("t must lie in [0, breaking_time)")
    rho_c = rho_s * alpha_c
    kx = 2.0 * np.pi / L
    par = dict(k=k, rho_s=rho_s, alpha_c=alpha_c, alpha0=alpha0)
    lam_ext = characteristic_speed(rho_s * np.array([alpha0 - abs(A), alpha0 + abs(A)]), **par)
    lo = x - lam_ext.max() * t
    hi = x - lam_ext.min() * t
    x0 = 0.5 * (lo + hi)
    for _ in range(maxiter):
        rho = rho_s * _alpha0_of(x0, alpha0, A, L)
        F = x0 + characteristic_speed(rho, **par) * t - x
        dF = 1.0 + t * _dlambda_drho(rho, k, rho_c) * rho_s * A * kx * np.cos(kx * x0)
        lo = np.where(F < 0, x0, lo)
        hi = np.where(F > 0, x0, hi)
        xn = x0 - F / dF
        bad = ~((xn > lo) & (xn < hi))
        xn = np.where(bad, 0.5 * (lo + hi), xn)
        done = np.abs(xn - x0) <= tol * L
        x0 = xn
        if np.all(done):
            break
    rho = rho_s * _alpha0_of(x0, alpha0, A, L)
    return rho, _w(rho, k, rho_c) - _w(rho_s * alpha0, k, rho_c)


def simple_wave_cell_average(edges, t, *, k, rho_s, alpha_c, alpha0, A, L, order=8):
    """Cell averages of the conserved variables ``(rho, rho u)`` at time ``t``.

    ``edges`` are the ``N + 1`` cell faces; Gauss-Legendre quadrature with
    ``order`` nodes per cell (exact to ``O(h^(2 order))``).  Finite-volume
    errors must be measured against these, not point values, to see second
    (or higher) order.
    """
    edges = np.asarray(edges, dtype=float)
    xg, wg = np.polynomial.legendre.leggauss(order)
    a, b = edges[:-1, None], edges[1:, None]
    xq = 0.5 * (a + b) + 0.5 * (b - a) * xg[None, :]
    rho, u = simple_wave_exact(xq, t, k=k, rho_s=rho_s, alpha_c=alpha_c, alpha0=alpha0, A=A, L=L)
    return 0.5 * rho @ wg, 0.5 * (rho * u) @ wg
