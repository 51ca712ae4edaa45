"""The jitted time loop between two output times (``lax.while_loop``).

Each step takes the CFL time step from the state, shortened so that the loop
lands exactly on ``t_stop``.  The loop stops early, with a status code, when
the state leaves the admissible set (NaN, rho <= 0, ...) or the step collapses
below ``dt_min``; ``max_steps`` bounds one call so the driver can report
progress.  The driver recovers the last good state by replaying the chunk
(the loop is deterministic), so the hot loop carries no second copy.
"""
from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from .step import stable_dt, step

RUNNING, DONE, NONPHYSICAL, DT_COLLAPSE = 0, 1, 2, 3


def _check(eq, q):
    ok = jnp.all(eq.admissible(q)) & jnp.all(jnp.isfinite(q))
    return ok


@functools.partial(jax.jit, static_argnames=("scheme", "capacity"))
def advance(scheme, eq, faces, q, t, t_stop, max_steps, dx, dt_min, probes=None, capacity=0):
    """Advance from ``t`` towards ``t_stop``; returns ``(q, t, steps, status)``.

    With ``probes`` (flat cell indices), also records the conserved state of
    those cells after every step: returns ``(q, t, steps, status, times,
    samples)`` with ``samples[k] = q[:, probes]`` after step ``k`` (buffers of
    ``capacity`` rows, ``max_steps <= capacity``).  Recording reads a few
    cells and does not change the steps.
    """
    t = jnp.asarray(t, jnp.float64)
    t_stop = jnp.asarray(t_stop, jnp.float64)
    dtype = q.dtype
    record = probes is not None

    def cond(c):
        status, n = c[3], c[2]
        return (status == RUNNING) & (n < max_steps)

    def body(c):
        q, t, n, status = c[:4]
        dt_cfl, rate = stable_dt(scheme, eq, q, dx)
        dt_cfl = jnp.where(rate > 0, dt_cfl, jnp.inf).astype(jnp.float64)
        remaining = t_stop - t
        last = dt_cfl >= remaining * (1.0 - 1e-12)
        dt = jnp.where(last, remaining, dt_cfl)
        q_new = step(scheme, eq, faces, q, t, dt.astype(dtype), dx)
        ok = _check(eq, q_new)
        t_new = jnp.where(last, t_stop, t + dt)
        ok = ok & ~jnp.isnan(rate)  # a NaN signal speed must stop the run, not lift the CFL limit
        status = jnp.where(
            ~ok, NONPHYSICAL, jnp.where((~last) & (dt < dt_min), DT_COLLAPSE, jnp.where(last, DONE, RUNNING))
        )
        out = (q_new, t_new, n + 1, status.astype(jnp.int32))
        if record:
            times, samples = c[4], c[5]
            cells = q_new.reshape(q_new.shape[0], -1)[:, probes]
            out = out + (times.at[n].set(t_new), samples.at[n].set(cells))
        return out

    init = (q, t, jnp.asarray(0, jnp.int32), jnp.where(t >= t_stop, DONE, RUNNING).astype(jnp.int32))
    if record:
        init = init + (jnp.zeros((capacity,), jnp.float64), jnp.zeros((capacity, q.shape[0], probes.shape[0]), dtype))
    return jax.lax.while_loop(cond, body, init)
