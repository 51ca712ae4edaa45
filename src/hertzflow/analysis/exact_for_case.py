"""The exact solution that belongs to a case, when it has one, and L1 errors.

Riemann problems (barotropic Hertz, ideal gas) and the smooth simple wave
are compared in cell averages (density, momentum / density, pressure).  Only 1D cases with an exact solution return one.
"""
from __future__ import annotations

import numpy as np

from ..io import config as C
from ..materials import HertzMaterial, IdealGas
from ..materials import thermo


def simple_wave_params(m, init, g):
    """Keyword parameters of ``exact.simple_wave`` for a case."""
    return dict(
        k=float(m.k),
        rho_s=float(m.grain_density),
        alpha_c=float(m.critical_volume_fraction),
        alpha0=float(init.volume_fraction),
        A=float(init.amplitude),
        L=float(g.upper[0] - g.lower[0]),
    )


def exact_solution(sim):
    """``t -> {'density', 'velocity', 'pressure'}`` as exact cell averages, or None."""
    cfg, eq, grid = sim.cfg, sim.eq, sim.grid
    if grid.dim != 1 or eq.gravity_on:
        return None
    faces = cfg.boundary
    init = cfg.initial
    m = eq.material
    x = grid.centers(0)
    if isinstance(init, C.RiemannInitial):
        if not (faces.x_lower.type == faces.x_upper.type == "transmissive"):
            return None
        wl = _state(eq, m, init.left)
        wr = _state(eq, m, init.right)
        if isinstance(m, IdealGas):
            from ..exact import riemann_ideal_gas

            sol = riemann_ideal_gas.solve(float(m.gamma), left=wl, right=wr)
        elif isinstance(m, HertzMaterial) and not eq.full:
            from ..exact import riemann_hertz

            sol = riemann_hertz.solve(float(m.k), float(m.critical_density), left=wl, right=wr)
        else:
            return None
        rho0 = np.where(x < init.position, wl[0], wr[0])
        u0 = np.where(x < init.position, wl[1], wr[1])
        p0 = np.where(x < init.position, _p(eq, m, wl), _p(eq, m, wr))

        # Cell averages over 16 sub-points per cell: point samples of a
        # discontinuity make measured orders jump with the shock's position in
        # its cell; averages give the finite-volume error its O(dx) meaning.
        edges = grid.edges(0)
        sub = (np.arange(16) + 0.5) / 16
        xs = edges[:-1, None] + (edges[1:] - edges[:-1])[:, None] * sub[None, :]

        def at(t):
            if t <= 0:
                return {"density": rho0, "velocity": u0, "pressure": p0}
            rho, u, p = (v.reshape(xs.shape) for v in sol.sample(xs.ravel(), t, x0=init.position))
            return {"density": rho.mean(1), "velocity": (rho * u).mean(1) / rho.mean(1), "pressure": p.mean(1)}

        return at
    if isinstance(init, C.SimpleWaveInitial):
        from ..exact import simple_wave

        params = simple_wave_params(m, init, grid)
        edges = grid.edges(0)

        def at(t):
            rho, mom = simple_wave.simple_wave_cell_average(edges, t, **params)
            p = np.asarray(thermo.cold_pressure(m, rho))
            return {"density": rho, "velocity": mom / rho, "pressure": p}

        return at
    return None


def _state(eq, m, s):
    v = s.velocity[0] if isinstance(s.velocity, list) else s.velocity
    if isinstance(m, IdealGas):
        return (float(s.density), float(v), float(s.pressure))
    return (float(m.grain_density * s.volume_fraction), float(v))


def _p(eq, m, w):
    if isinstance(m, IdealGas):
        return w[2]
    return float(thermo.cold_pressure(m, np.float64(w[0])))


def l1_errors(sim, ds, time_index=-1) -> dict:
    """L1 errors relative to the wave amplitude, at one snapshot:

        ||q - q_exact||_1 / (|Omega| (max q_exact - min q_exact))

    (a background density of 1600 kg/m3 must not make a wrong wave look
    accurate); the plain mean absolute error where the exact field is uniform.
    """
    out = {}
    for name in ("density", "velocity", "pressure"):
        num = ds[name].isel(time=time_index).values
        ex = ds[f"{name}_exact"].isel(time=time_index).values
        err = float(np.mean(np.abs(num - ex)))
        span = float(np.max(ex) - np.min(ex))
        out[name] = err / span if span > 0 else err
    return out
