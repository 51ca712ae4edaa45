"""hertzflow: a continuum model of granular media on JAX.

Compaction-modified Euler equations with a Hertz contact energy (1D), extended
by Finger-tensor invariants in 2D/3D.  See ``docs/theory.md``.
"""
import jax

# float64 by default; float32 is selected per run (numerics.precision).
jax.config.update("jax_enable_x64", True)

__version__ = "0.1.0"
