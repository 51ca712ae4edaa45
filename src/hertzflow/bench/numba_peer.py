"""Peer for the 1D benchmark: the same scheme hand-written in Numba.

Barotropic Hertz, MUSCL-Hancock on primitive variables (rho, u), minmod,
Rusanov flux, transmissive boundaries, CFL time step with the same reduction
each step: the arithmetic of ``hertzflow.numerics.step`` written as one fused
loop over cells, the best a CPU kernel without autodiff can do here.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


@njit(inline="always", fastmath=False)
def _pc(rho, k, rc):
    d = 1.0 - rc / rho
    if d <= 0.0:
        return 0.0, 0.0
    s = math.sqrt(d)
    return 2.5 * k * rc * d * s, 3.75 * k * s * (1.0 - d) ** 2


@njit(inline="always")
def _minmod(a, b):
    if a * b <= 0.0:
        return 0.0
    return a if abs(a) < abs(b) else b


@njit(parallel=True, cache=False)
def _step(r, m, rn, mn, fr, fm, k, rc, dt, dx):
    n = r.size
    # faces 0..n: left cell i-1, right cell i (transmissive ghosts by clamping)
    for f in prange(n + 1):
        rl = 0.0
        ml = 0.0
        rr = 0.0
        mr = 0.0
        for side in range(2):
            i = f - 1 + side
            ic = min(max(i, 0), n - 1)
            im = min(max(i - 1, 0), n - 1)
            ip = min(max(i + 1, 0), n - 1)
            rho, u = r[ic], m[ic] / r[ic]
            dr = _minmod(rho - r[im], r[ip] - rho)
            du = _minmod(u - m[im] / r[im], m[ip] / r[ip] - u)
            r0, u0 = rho - 0.5 * dr, u - 0.5 * du
            r1, u1 = rho + 0.5 * dr, u + 0.5 * du
            p0, _ = _pc(r0, k, rc)
            p1, _ = _pc(r1, k, rc)
            # Hancock: conservative half step with the flux difference
            c = 0.5 * dt / dx
            fr_d = r1 * u1 - r0 * u0
            fm_d = (r1 * u1 * u1 + p1) - (r0 * u0 * u0 + p0)
            if side == 0:  # plus face value of the left cell
                rl = r1 - c * fr_d
                ml = r1 * u1 - c * fm_d
            else:  # minus face value of the right cell
                rr = r0 - c * fr_d
                mr = r0 * u0 - c * fm_d
        ul, ur = ml / rl, mr / rr
        pl, c2l = _pc(rl, k, rc)
        pr, c2r = _pc(rr, k, rc)
        s = max(abs(ul) + math.sqrt(c2l), abs(ur) + math.sqrt(c2r))
        fr[f] = 0.5 * (ml + mr) - 0.5 * s * (rr - rl)
        fm[f] = 0.5 * (ml * ul + pl + mr * ur + pr) - 0.5 * s * (mr - ml)
    for i in prange(n):
        rn[i] = r[i] - dt / dx * (fr[i + 1] - fr[i])
        mn[i] = m[i] - dt / dx * (fm[i + 1] - fm[i])


@njit(parallel=True)
def _max_speed(r, m, k, rc):
    s = 0.0
    for i in prange(r.size):
        _, c2 = _pc(r[i], k, rc)
        s = max(s, abs(m[i] / r[i]) + math.sqrt(c2))
    return s


def run(rho, mom, k, rc, dx, cfl, steps):
    r, m = rho.copy(), mom.copy()
    rn, mn = np.empty_like(r), np.empty_like(m)
    fr, fm = np.empty(r.size + 1), np.empty(r.size + 1)
    for _ in range(steps):
        dt = cfl * dx / _max_speed(r, m, k, rc)
        _step(r, m, rn, mn, fr, fm, k, rc, dt, dx)
        r, rn = rn, r
        m, mn = mn, m
    return r, m
