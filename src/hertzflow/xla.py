"""What hertzflow asks of XLA beyond plain ``jax.numpy``.

:func:`materialize` holds values in memory at a point of the computation.  XLA's loop
fusion computes each output element of a fusion from the step's inputs, recomputing
whatever the element needs; a large intermediate that several fusions read is
recomputed in each of them.  On XLA:CPU the 3D acoustic matrix is such a value (its
forward derivatives of the stress: hundreds of operations per entry), read by every
fusion of the eigenvalue bound; so are the cube roots of the 3D shear invariant.  The
barrier is kept only where ``import hertzflow`` turned off XLA:CPU's
``cse_barrier_expander`` (jaxlib 0.10, see ``_tune_xla_cpu``); elsewhere XLA drops it
and the value is recomputed, with the same result (docs/performance.md).
"""
from __future__ import annotations

import os

import jax


def barriers_kept() -> bool:
    """Whether XLA keeps ``optimization_barrier`` through fusion in this process."""
    return "cse_barrier_expander" in os.environ.get("XLA_FLAGS", "")


def materialize(x):
    """``x`` (any pytree of arrays), computed once and stored before its users read it.

    The values are unchanged: a barrier is an identity for values and derivatives.
    """
    return jax.lax.optimization_barrier(x)
