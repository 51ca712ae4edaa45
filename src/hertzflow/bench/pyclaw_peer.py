"""PyClaw (Clawpack, Fortran kernels) on the 2D Euler benchmark problem: the peer of ``euler-2d``.

The same problem as ``hertzflow bench --cases euler-2d``: Sod's states
(``examples/sod.toml``) separated at ``x = 0.5`` on the unit square, ideal gas
``gamma = 1.4``, zero-order extrapolation at every face, the same grid and
the same number of steps at a fixed time step (the one hertzflow's CFL gives
for the initial state).  PyClaw's scheme is its own: Lax-Wendroff-LeVeque
wave propagation with the Roe solver ``euler_4wave_2D``, minmod limiter,
unsplit with transverse corrections (like hertzflow's unsplit step) and, as a
second row, dimensionally split (PyClaw's fastest mode); only the wall time of
``evolve_to_time`` is counted (setup and the first call excluded).

``clawpack`` is an optional benchmark dependency (``pip install clawpack``;
it builds from source and needs a Fortran compiler, e.g. ``apt-get install
gfortran``).
"""
from __future__ import annotations

import time

import numpy as np


def available() -> bool:
    try:
        from clawpack import pyclaw, riemann  # noqa: F401
    except ImportError:
        return False
    return True


def _setup(n, dt, split=False):
    from clawpack import pyclaw, riemann

    solver = pyclaw.ClawSolver2D(riemann.euler_4wave_2D)
    solver.all_bcs = pyclaw.BC.extrap
    solver.limiters = pyclaw.limiters.tvd.minmod
    solver.dimensional_split = split
    solver.transverse_waves = 0 if split else 2
    solver.dt_variable = False
    solver.dt_initial = dt
    solver.cfl_max = 1.0
    solver.cfl_desired = 0.9
    solver.verbosity = 0
    x = pyclaw.Dimension(0.0, 1.0, n, name="x")
    y = pyclaw.Dimension(0.0, 1.0, n, name="y")
    domain = pyclaw.Domain([x, y])
    state = pyclaw.State(domain, 4)
    gamma = 1.4
    state.problem_data["gamma"] = gamma
    state.problem_data["gamma1"] = gamma - 1.0
    xc, _ = state.grid.p_centers
    left = xc < 0.5
    rho = np.where(left, 1.0, 0.125)
    p = np.where(left, 1.0, 0.1)
    state.q[0] = rho
    state.q[1] = 0.0
    state.q[2] = 0.0
    state.q[3] = p / (gamma - 1.0)
    solution = pyclaw.Solution(state, domain)
    solver.setup(solution)
    solver.dt = dt
    return solver, solution


def run(n, steps, dt, repeats=3, split=False):
    """``(cell-updates per second, setup seconds)`` of ``steps`` fixed steps on an ``n x n`` grid
    (``split``: dimensional splitting, PyClaw's fastest 2D mode, instead of unsplit with transverse waves)."""
    best = np.inf
    t0 = time.perf_counter()
    solver, solution = _setup(n, dt, split)
    solver.evolve_to_time(solution, dt)  # first call: allocation of the work arrays
    setup_s = time.perf_counter() - t0
    for _ in range(repeats):
        solver, solution = _setup(n, dt, split)
        t0 = time.perf_counter()
        solver.evolve_to_time(solution, steps * dt)
        best = min(best, time.perf_counter() - t0)
    taken = solver.status.get("numsteps", steps) if hasattr(solver, "status") else steps
    return n * n * taken / best, setup_s
