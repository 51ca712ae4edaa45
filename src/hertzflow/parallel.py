"""Domain decomposition: the state sharded along one grid axis over a device mesh.

The jitted time loop is written for one array; placing the state with a
``NamedSharding`` lets XLA's SPMD partitioner split every operation and insert
the halo exchanges (collective permutes for the shifted slices of the
stencil) and the all-reduce of the CFL maximum.  The same code runs on one
CPU, several CPU devices (``XLA_FLAGS=--xla_force_host_platform_device_count=N``),
GPUs, and several hosts after ``jax.distributed.initialize()``
(``hertzflow run ... --coordinator HOST:PORT --num-processes N --process-id I``,
one process per host; every process computes, process 0 writes the files).
"""
from __future__ import annotations

import os

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from .io.config import CaseError


def plan(cfg, grid):
    """``(n_devices, axis)`` for a case: validated, or chosen automatically."""
    available = jax.devices()
    par = cfg.parallel
    if par.axis == "auto":
        axis = int(np.argmax(grid.cells))
    else:
        axis = "xyz".index(par.axis)
        if axis >= grid.dim:
            raise CaseError(f"parallel.axis = '{par.axis}': the grid has {grid.dim} axis/axes")
    n_cells = grid.cells[axis]
    if par.devices == "auto":
        n = max(k for k in range(1, len(available) + 1) if n_cells % k == 0 and n_cells // k >= 4)
    else:
        n = int(par.devices)
        if n > len(available):
            raise CaseError(f"parallel.devices = {n}: only {len(available)} device(s) available ({jax.default_backend()})")
        if n_cells % n:
            raise CaseError(
                f"parallel.devices = {n}: must divide grid.cells[{axis}] = {n_cells} (cells per device must be equal)"
            )
    return n, axis


#: the time loop holds at least this many copies of the state (old and new state, face states,
#: fluxes); measured totals are 10-27 copies (docs/performance.md, "Memory per cell")
LOOP_STATE_COPIES = 4


def device_memory():
    """Bytes one device can hold: its allocator's limit (GPUs), else this host's physical memory
    shared by its local devices (CPU devices split from one host share it)."""
    device = jax.devices()[0]
    try:
        stats = device.memory_stats() or {}
    except Exception:  # CPU clients may not report
        stats = {}
    if stats.get("bytes_limit"):
        return int(stats["bytes_limit"])
    try:
        host = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None
    return int(host / max(1, len(jax.local_devices())))


def check_memory(grid, nvar, itemsize, devices):
    """Refuse, before any compute, a grid whose state cannot fit: ``LOOP_STATE_COPIES`` copies of
    ``nvar`` values per cell, split over ``devices`` devices, against one device's memory."""
    limit = device_memory()
    if not limit:
        return
    cells = grid.size
    need = LOOP_STATE_COPIES * nvar * itemsize * cells / devices
    if need > limit:
        largest = int(limit * devices / (LOOP_STATE_COPIES * nvar * itemsize))
        raise CaseError(
            f"grid.cells = {list(grid.cells)}: {cells:.3g} cells of {nvar} variables need at least "
            f"{need / 2**30:.3g} GiB per device in the time loop ({LOOP_STATE_COPIES} copies of the state), "
            f"and a {jax.default_backend()} device here has {limit / 2**30:.3g} GiB: at most about {largest:.3g} cells "
            f"(docs/performance.md, 'Memory per cell', gives the measured need per model)"
        )


def sharding(n, axis, dim):
    """Sharding of a state ``(nvar, *cells)`` split along grid ``axis`` over ``n`` devices."""
    mesh = Mesh(np.array(jax.devices()[:n]), ("space",))
    spec = [None] * (dim + 1)
    spec[axis + 1] = "space"
    return NamedSharding(mesh, PartitionSpec(*spec))


def place(q_host, n, axis, dim):
    """A global array from the same host data on every process, split over ``n`` devices."""
    sh = sharding(n, axis, dim)
    q_host = np.asarray(q_host)
    return jax.make_array_from_callback(q_host.shape, sh, lambda idx: q_host[idx])


def to_host(x) -> np.ndarray:
    """The full value of a (possibly multi-process) array on this host."""
    if getattr(x, "is_fully_addressable", True):
        return np.asarray(x)
    if x.sharding.is_fully_replicated:
        return np.asarray(x.addressable_data(0))
    from jax.experimental import multihost_utils

    return np.asarray(multihost_utils.process_allgather(x, tiled=True))


def is_writer() -> bool:
    """Only process 0 writes files in a multi-host run."""
    return jax.process_index() == 0


def initialize(coordinator, num_processes, process_id):
    """Join a multi-host run (``jax.distributed``); CPU hosts talk through gloo."""
    try:
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
    except Exception:  # pragma: no cover - backends without the option
        pass
    jax.distributed.initialize(coordinator_address=coordinator, num_processes=num_processes, process_id=process_id)
