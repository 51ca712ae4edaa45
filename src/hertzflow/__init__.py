"""hertzflow: a continuum model of granular media on JAX.

Compaction-modified Euler equations with a Hertz contact energy (1D), extended
by Finger-tensor invariants in 2D/3D.  See ``docs/theory.md``.
"""
import os


def _tune_xla_cpu():
    """XLA:CPU settings for the versions where we measured them (docs/performance.md).

    With jaxlib 0.10:

    * YNNPACK fusions off.  The YNN fusion pass splits element-wise equation-of-state
      code inside reductions (the CFL time step) into one materialised array per
      operation: a max over the sound speed of 10^6 cells took 30 ms instead of 3.4 ms.
    * ``optimization_barrier`` kept.  XLA:CPU removes every barrier before fusion
      (its pass ``cse_barrier_expander``), so :func:`hertzflow.xla.materialize` could not
      hold a shared intermediate in memory; with the barriers kept the 3D granular step
      does half the operations and runs 1.75 times faster.

    Only set for measured jaxlib versions (an unknown flag aborts XLA), never over a
    user's own setting of either flag, and only takes effect if no JAX computation ran
    before ``import hertzflow``.  Opt out with ``HERTZFLOW_XLA_DEFAULTS=0``.
    """
    if os.environ.get("HERTZFLOW_XLA_DEFAULTS", "1") == "0":
        return
    try:
        import jaxlib

        version = jaxlib.__version__
    except Exception:  # pragma: no cover
        return
    if not version.startswith("0.10."):
        return
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_cpu_experimental_ynn_fusion_type" not in flags:
        flags += " --xla_cpu_experimental_ynn_fusion_type="
    if "xla_disable_hlo_passes" not in flags:
        flags += " --xla_disable_hlo_passes=cse_barrier_expander"
    os.environ["XLA_FLAGS"] = flags.strip()


_tune_xla_cpu()

import jax  # noqa: E402

# float64 by default; float32 is selected per run (numerics.precision).
jax.config.update("jax_enable_x64", True)

#: the cache's size limit, least recently used entries evicted beyond it
COMPILATION_CACHE_BYTES = 2 << 30


def _compilation_cache():
    """JAX's persistent compilation cache, so that a case run again (another process, another day)
    skips XLA's compile: 30-60 s for a 3D granular loop on a laptop-class CPU (docs/performance.md).

    In ``$HERTZFLOW_COMPILATION_CACHE`` if set (``0``: off), else ``$XDG_CACHE_HOME/hertzflow/jax``
    (``~/.cache/hertzflow/jax``), at most ``COMPILATION_CACHE_BYTES``; never over a user's own
    ``JAX_COMPILATION_CACHE_DIR`` / ``jax_compilation_cache_dir``.  Entries are keyed by the
    compiled program, the JAX and XLA versions and flags: a hit runs the same machine code, bit
    for bit.  Only compiles that took over a second are stored (JAX's default).
    """
    setting = os.environ.get("HERTZFLOW_COMPILATION_CACHE", "")
    if setting == "0" or os.environ.get("JAX_COMPILATION_CACHE_DIR") or jax.config.jax_compilation_cache_dir:
        return
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    path = setting or os.path.join(base, "hertzflow", "jax")
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:  # read-only home: run without the cache
        return
    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_compilation_cache_max_size", COMPILATION_CACHE_BYTES)  # locks the cache (filelock)


_compilation_cache()

__version__ = "0.1.0"

from .simulation import run  # noqa: E402

__all__ = ["run", "__version__"]
