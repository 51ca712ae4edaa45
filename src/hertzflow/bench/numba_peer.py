"""Peers for the benchmarks: the same schemes hand-written in Numba.

1D barotropic Hertz (``run``) and 2D Euler for an ideal gas (``run_euler_2d``):
MUSCL-Hancock on primitive variables, minmod, Rusanov flux, transmissive
boundaries, a CFL time step with the same reduction each step: the arithmetic
of ``hertzflow.numerics.step`` written as parallel loops over cells, what a
CPU kernel without autodiff does by hand.  ``tests/test_bench.py`` checks that
each gives hertzflow's result to round-off, so the benchmark compares the same
scheme.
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


# --- 2D Euler, ideal gas ---------------------------------------------------------------------------
# The scheme of hertzflow's 2D step (``numerics.step``, unsplit MUSCL-Hancock): minmod slopes of the
# primitive variables (rho, u, v, p) along x and y, face states evolved by half a step with the flux
# differences of both axes, Rusanov at the faces (``|u_n| + c`` of both sides), conservative update,
# transmissive boundaries (ghosts copy the edge cell), CFL step ``cfl / (max s_x / dx + max s_y / dy)``
# and an admissibility check every step (finite, rho > 0, p > 0), as hertzflow's loop does.  Written
# the way one would by hand for a CPU: four passes over the grid (face states, x fluxes, y fluxes,
# update with the next step's CFL maxima), rows in parallel, each inner loop over the contiguous axis.


@njit
def _prim(q, ci, cj, g1):
    r = q[0, ci, cj]
    u, v = q[1, ci, cj] / r, q[2, ci, cj] / r
    return r, u, v, g1 * (q[3, ci, cj] - 0.5 * (q[1, ci, cj] * u + q[2, ci, cj] * v))


@njit
def _cons(r, u, v, p, g1):
    """Conserved state and its x and y fluxes from a primitive state."""
    mu, mv = r * u, r * v
    en = p / g1 + 0.5 * (mu * u + mv * v)
    return (r, mu, mv, en), (mu, mu * u + p, mv * u, (en + p) * u), (mv, mu * v, mv * v + p, (en + p) * v)


@njit
def _store(out, i, j, c, e):
    out[0, i, j] = c[0] + e[0]
    out[1, i, j] = c[1] + e[1]
    out[2, i, j] = c[2] + e[2]
    out[3, i, j] = c[3] + e[3]


@njit(parallel=True)
def _faces_2d(q, xm, xp, ym, yp, g1, hx, hy):
    """Evolved face states of the cells with one ghost layer (``xm[:, i, j]``: the face state at
    the lower x face of interior cell ``(i - 1, j - 1)``; indices clamped: transmissive ghosts)."""
    nx, ny = q.shape[1], q.shape[2]
    for ii in prange(nx + 2):
        i = np.int64(ii)  # a parfor index may be unsigned: min(i, nx - 1) would be a float
        ic, im, ip = min(max(i - 1, 0), nx - 1), min(max(i - 2, 0), nx - 1), min(i, nx - 1)
        for j in range(ny + 2):
            jc, jm, jp = min(max(j - 1, 0), ny - 1), min(max(j - 2, 0), ny - 1), min(j, ny - 1)
            r, u, v, p = _prim(q, ic, jc, g1)
            r0, u0, v0, p0 = _prim(q, im, jc, g1)
            r1, u1, v1, p1 = _prim(q, ip, jc, g1)
            hr, hu, hv, hp = (0.5 * _minmod(r - r0, r1 - r), 0.5 * _minmod(u - u0, u1 - u),
                              0.5 * _minmod(v - v0, v1 - v), 0.5 * _minmod(p - p0, p1 - p))
            r0, u0, v0, p0 = _prim(q, ic, jm, g1)
            r1, u1, v1, p1 = _prim(q, ic, jp, g1)
            kr, ku, kv, kp = (0.5 * _minmod(r - r0, r1 - r), 0.5 * _minmod(u - u0, u1 - u),
                              0.5 * _minmod(v - v0, v1 - v), 0.5 * _minmod(p - p0, p1 - p))
            cxm, fxm, _ = _cons(r - hr, u - hu, v - hv, p - hp, g1)
            cxp, fxp, _ = _cons(r + hr, u + hu, v + hv, p + hp, g1)
            cym, _, gym = _cons(r - kr, u - ku, v - kv, p - kp, g1)
            cyp, _, gyp = _cons(r + kr, u + ku, v + kv, p + kp, g1)
            # unsplit Hancock predictor: -(dt/2) (dF/dx + dG/dy), added to all four face states
            e = (-hx * (fxp[0] - fxm[0]) - hy * (gyp[0] - gym[0]), -hx * (fxp[1] - fxm[1]) - hy * (gyp[1] - gym[1]),
                 -hx * (fxp[2] - fxm[2]) - hy * (gyp[2] - gym[2]), -hx * (fxp[3] - fxm[3]) - hy * (gyp[3] - gym[3]))
            _store(xm, i, j, cxm, e)
            _store(xp, i, j, cxp, e)
            _store(ym, i, j, cym, e)
            _store(yp, i, j, cyp, e)


@njit
def _rusanov(l0, l1, l2, l3, r0, r1, r2, r3, g1, gam):
    """Rusanov flux along the first momentum component (swap components for y)."""
    ul, ur = l1 / l0, r1 / r0
    pl = g1 * (l3 - 0.5 * (l1 * l1 + l2 * l2) / l0)
    pr = g1 * (r3 - 0.5 * (r1 * r1 + r2 * r2) / r0)
    s = max(abs(ul) + math.sqrt(gam * pl / l0), abs(ur) + math.sqrt(gam * pr / r0))
    return (0.5 * (l1 + r1) - 0.5 * s * (r0 - l0),
            0.5 * (l1 * ul + pl + r1 * ur + pr) - 0.5 * s * (r1 - l1),
            0.5 * (l2 * ul + r2 * ur) - 0.5 * s * (r2 - l2),
            0.5 * ((l3 + pl) * ul + (r3 + pr) * ur) - 0.5 * s * (r3 - l3))


@njit(parallel=True)
def _fluxes_2d(xm, xp, ym, yp, fx, fy, g1, gam):
    nx, ny = fy.shape[1], fx.shape[2]
    for i in prange(nx + 1):  # x faces: left = plus state of padded cell i, right = minus of i + 1
        for j in range(ny):
            f0, f1, f2, f3 = _rusanov(xp[0, i, j + 1], xp[1, i, j + 1], xp[2, i, j + 1], xp[3, i, j + 1],
                                      xm[0, i + 1, j + 1], xm[1, i + 1, j + 1], xm[2, i + 1, j + 1],
                                      xm[3, i + 1, j + 1], g1, gam)
            fx[0, i, j], fx[1, i, j], fx[2, i, j], fx[3, i, j] = f0, f1, f2, f3
    for i in prange(nx):  # y faces, the momentum components swapped
        for j in range(ny + 1):
            f0, f2, f1, f3 = _rusanov(yp[0, i + 1, j], yp[2, i + 1, j], yp[1, i + 1, j], yp[3, i + 1, j],
                                      ym[0, i + 1, j + 1], ym[2, i + 1, j + 1], ym[1, i + 1, j + 1],
                                      ym[3, i + 1, j + 1], g1, gam)
            fy[0, i, j], fy[1, i, j], fy[2, i, j], fy[3, i, j] = f0, f1, f2, f3


@njit(parallel=True)
def _update_2d(q, qn, fx, fy, dt, dx, dy, g1, gam, smax):
    """``qn = q - dt div F``; per row of the new state: the largest ``|u| + c``, ``|v| + c``, and a
    non-admissible flag (the next step's CFL reduction and this step's check)."""
    nx, ny = q.shape[1], q.shape[2]
    for i in prange(nx):
        sx, sy, bad = 0.0, 0.0, 0.0
        for j in range(ny):
            for k in range(4):
                qn[k, i, j] = q[k, i, j] - dt / dx * (fx[k, i + 1, j] - fx[k, i, j]) \
                    - dt / dy * (fy[k, i, j + 1] - fy[k, i, j])
            r = qn[0, i, j]
            u, v = qn[1, i, j] / r, qn[2, i, j] / r
            p = g1 * (qn[3, i, j] - 0.5 * (qn[1, i, j] * u + qn[2, i, j] * v))
            c = math.sqrt(gam * p / r) if (r > 0.0 and p > 0.0) else 0.0
            if not (r > 0.0 and p > 0.0 and math.isfinite(qn[3, i, j]) and math.isfinite(u + v)):
                bad = 1.0
            sx = max(sx, abs(u) + c)
            sy = max(sy, abs(v) + c)
        smax[0, i], smax[1, i], smax[2, i] = sx, sy, bad


def _speeds_2d(q, gam):
    r = q[0]
    u, v = q[1] / r, q[2] / r
    p = (gam - 1.0) * (q[3] - 0.5 * r * (u * u + v * v))
    if not (np.all(r > 0.0) and np.all(p > 0.0) and np.all(np.isfinite(q))):
        raise RuntimeError("2D Euler peer: the initial state is not admissible (rho, p > 0, finite)")
    c = np.sqrt(gam * p / r)
    return float((np.abs(u) + c).max()), float((np.abs(v) + c).max())


def run_euler_2d(q0, gamma, dx, dy, cfl, steps):
    """``steps`` steps of the 2D Euler scheme from the conserved state ``q0`` (4, nx, ny); returns
    the state and the times of the steps.  Raises if the state leaves the admissible set."""
    q = np.array(q0, dtype=np.float64)
    _, nx, ny = q.shape
    g1, gam = gamma - 1.0, gamma
    xm, xp, ym, yp = (np.empty((4, nx + 2, ny + 2)) for _ in range(4))
    fx, fy = np.empty((4, nx + 1, ny)), np.empty((4, nx, ny + 1))
    qn = np.empty_like(q)
    smax = np.empty((3, nx))
    sx, sy = _speeds_2d(q, gam)
    t = 0.0
    for n in range(steps):
        dt = cfl / (sx / dx + sy / dy)
        _faces_2d(q, xm, xp, ym, yp, g1, 0.5 * dt / dx, 0.5 * dt / dy)
        _fluxes_2d(xm, xp, ym, yp, fx, fy, g1, gam)
        _update_2d(q, qn, fx, fy, dt, dx, dy, g1, gam, smax)
        if smax[2].max() > 0.0:
            raise RuntimeError(f"2D Euler peer: state not admissible after step {n + 1}")
        q, qn = qn, q
        sx, sy = float(smax[0].max()), float(smax[1].max())
        t += dt
    return q, t
