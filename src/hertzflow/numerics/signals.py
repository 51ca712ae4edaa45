"""Time-dependent boundary values: a constant, a table, and repeated pulses.

``value(t) = value + interp(t; times, values) + amplitude * sum_n shape((t - start - n period)/duration)``
with ``shape`` a half-sine, haversine or square window of length ``duration``
(a sleeper load pulse repeated as axles pass, or a piston that starts moving).
"""
from __future__ import annotations

import jax.numpy as jnp

from ..pytree import pytree_dataclass, static

SHAPES = ("half-sine", "haversine", "square", "step")


@pytree_dataclass
class Signal:
    value: float = 0.0
    amplitude: float = 0.0
    start: float = 0.0
    duration: float = 0.0
    period: float = 0.0
    times: tuple = ()
    values: tuple = ()
    shape: str = static("half-sine")
    count: int = static(0)  # number of pulses (0 with period > 0: unbounded)

    def __call__(self, t):
        out = jnp.asarray(self.value, dtype=jnp.result_type(float)) + 0.0 * t
        if len(self.times):
            out = out + jnp.interp(t, jnp.asarray(self.times), jnp.asarray(self.values))
        if self.shape == "step":
            return out + jnp.where(t >= self.start, self.amplitude, 0.0)
        tau = t - self.start
        if self.count != 1:
            n = jnp.floor(tau / jnp.where(self.period > 0, self.period, 1.0))
            if self.count > 1:
                n = jnp.clip(n, 0, self.count - 1)
            tau = jnp.where(self.period > 0, tau - jnp.maximum(n, 0.0) * self.period, tau)
        dur = jnp.where(self.duration > 0, self.duration, 1.0)
        s = tau / dur
        inside = (s >= 0.0) & (s <= 1.0) & (self.duration > 0)
        if self.shape == "half-sine":
            w = jnp.sin(jnp.pi * s)
        elif self.shape == "haversine":
            w = jnp.sin(jnp.pi * s) ** 2
        else:  # square
            w = jnp.ones_like(s)
        return out + jnp.where(inside, self.amplitude * w, 0.0)
