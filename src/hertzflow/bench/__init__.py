"""Throughput benchmarks: ``hertzflow bench`` (or ``python -m hertzflow.bench``).

Cell-updates per second of the jitted time loop (its CFL reduction and
admissibility check included, as in a real run), after a warm-up call that
compiles it; the compile time is reported separately.  For the 1D barotropic
Hertz scheme and for 2D Euler the hand-written Numba peers (``numba_peer.py``,
optional dependency ``numba``) run on the same grid and steps in the same run,
and the ratio is printed; PyClaw (``pyclaw_peer.py``) runs on 2D Euler too.
Results: a table on stdout and JSON lines appended to
``--out`` (default ``benchmarks/results/results.jsonl``), with the machine and
the JAX devices.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

CASES = {
    # name: (base case, overrides for a given size n)
    "hertz-1d": ("riemann_1d", lambda n: [f"grid.cells=[{n}]", "initial.right.volume_fraction=0.605"]),
    "hertz-full-1d": ("riemann_1d", lambda n: [f"grid.cells=[{n}]", "initial.right.volume_fraction=0.605",
                                               'material.energy="full"', "material.gruneisen=0.5"]),
    "euler-2d": ("sod", lambda n: ["grid.lower=[0.0, 0.0]", "grid.upper=[1.0, 1.0]", f"grid.cells=[{n}, {n}]",
                                   'numerics.limiter="minmod"', 'numerics.flux="rusanov"']),
    "hertz-2d": ("riemann_1d", lambda n: ["grid.lower=[-20.0, 0.0]", "grid.upper=[10.0, 10.0]", f"grid.cells=[{n}, {n}]",
                                          "initial.right.volume_fraction=0.605"]),
    "hertz-3d": ("riemann_1d", lambda n: ["grid.lower=[-20.0, 0.0, 0.0]", "grid.upper=[10.0, 10.0, 10.0]",
                                          f"grid.cells=[{n}, {n}, {n}]", "initial.right.volume_fraction=0.605"]),
    # the hyperelastic granular model (density, momentum, distortion: 7 variables in 2D, 13 in 3D)
    "granular-2d": ("shear_band_2d", lambda n: ["grid.lower=[-10.0, -10.0]", "grid.upper=[10.0, 10.0]",
                                                f"grid.cells=[{n}, {n}]", 'boundary.y_lower="transmissive"',
                                                'boundary.y_upper="transmissive"']),
    # the same with the traction-velocity flux of the collapse and track examples (numerics.flux = "acoustic")
    "granular-acoustic-2d": ("shear_band_2d", lambda n: CASES["granular-2d"][1](n) + ['numerics.flux="acoustic"']),
    # the same with constrained transport of the distortion (numerics.distortion = "constrained")
    "granular-constrained-2d": ("shear_band_2d", lambda n: CASES["granular-acoustic-2d"][1](n)
                                + ['numerics.distortion="constrained"']),
    "granular-3d": ("shear_band_2d", lambda n: ["grid.lower=[-10.0, -10.0, -10.0]", "grid.upper=[10.0, 10.0, 10.0]",
                                                f"grid.cells=[{n}, {n}, {n}]", 'boundary.y_lower="transmissive"',
                                                'boundary.y_upper="transmissive"', "initial.left.velocity=[0.0, 96.958, 0.0]",
                                                "initial.right.velocity=[0.0, -96.958, 0.0]"]),
}
DEFAULT_SIZES = {"hertz-1d": [10_000, 100_000, 1_000_000], "hertz-full-1d": [1_000_000], "euler-2d": [128, 512],
                 "hertz-2d": [512], "hertz-3d": [64], "granular-2d": [128, 256], "granular-acoustic-2d": [256],
                 "granular-constrained-2d": [256],
                 "granular-3d": [32]}


def machine():
    import jax

    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"host": platform.node(), "cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "jax": jax.__version__, "jax_backend": jax.default_backend(),
            "jax_devices": ", ".join(str(d) for d in jax.devices())}


def _examples():
    from ..cases import EXAMPLES

    return EXAMPLES


def bench_hertzflow(case, n, steps, precision="float64", devices=1, repeats=3):
    """``(cell-updates per second, compile seconds, simulation)`` for one configuration."""
    import jax.numpy as jnp

    from ..numerics.loop import advance
    from ..simulation import Simulation

    base, over = CASES[case]
    sim = Simulation.from_case(_examples() / f"{base}.toml",
                               over(n) + [f'numerics.precision="{precision}"', f"parallel.devices={devices}"])
    dx = tuple(jnp.asarray(v, sim.dtype) for v in sim.grid.dx)
    q0 = sim.initial_state()
    t0 = time.perf_counter()
    out = advance(sim.scheme, sim.eq, sim.faces, q0, 0.0, 1e3, 2, dx, 0.0)
    out["q"].block_until_ready()
    compile_s = time.perf_counter() - t0
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = advance(sim.scheme, sim.eq, sim.faces, q0, 0.0, 1e3, steps, dx, 0.0)
        out["q"].block_until_ready()
        best = min(best, time.perf_counter() - t0)
    if int(out["steps"]) != steps:
        raise RuntimeError(f"{case} at {n}: ran {int(out['steps'])} of {steps} steps (status {int(out['status'])})")
    return sim.grid.size * steps / best, compile_s, sim


#: the cases with a hand-written Numba peer (``numba_peer.py``)
NUMBA_PEERS = ("hertz-1d", "euler-2d")


def bench_numba(sim, steps, repeats=3):
    """``(cell-updates per second, compile seconds)`` of the Numba peer of ``sim`` (1D Hertz or
    2D Euler) on the same grid, initial state and steps, float64, all threads."""
    from . import numba_peer

    m = sim.eq.material
    q = np.asarray(sim.initial_state(), dtype=np.float64)
    if sim.eq.dim == 1:
        args = (q[0], q[1], float(m.k), float(m.critical_density), sim.grid.dx[0], float(sim.scheme.cfl))
        peer = numba_peer.run
    else:
        args = (q, float(m.gamma), sim.grid.dx[0], sim.grid.dx[1], float(sim.scheme.cfl))
        peer = numba_peer.run_euler_2d
    t0 = time.perf_counter()
    peer(*args, 2)
    compile_s = time.perf_counter() - t0
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        peer(*args, steps)
        best = min(best, time.perf_counter() - t0)
    return sim.grid.size * steps / best, compile_s


def bench_pyclaw(sim, steps, cups_hertzflow):
    """PyClaw on the same 2D Euler problem, grid and steps (``bench.pyclaw_peer``); rows for the JSON file."""
    import jax.numpy as jnp

    from ..numerics.step import stable_dt
    from . import pyclaw_peer

    if not pyclaw_peer.available():
        print("  (PyClaw peer skipped: pip install clawpack, which needs a Fortran compiler)")
        return []
    dx = tuple(jnp.asarray(v, sim.dtype) for v in sim.grid.dx)
    dt = float(stable_dt(sim.scheme, sim.eq, sim.initial_state(), dx)[0])
    n = sim.grid.cells[0]
    rows = []
    import warnings

    for split, label in ((False, "PyClaw unsplit"), (True, "PyClaw split")):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cups, setup = pyclaw_peer.run(n, steps, dt, split=split)
        rows.append(dict(code="pyclaw-" + ("split" if split else "unsplit"), case="euler-2d", cells=sim.grid.size,
                         shape=list(sim.grid.cells), precision="float64", devices=1, cell_updates_per_second=cups,
                         compile_seconds=setup))
        print(f"{label + ' (Fortran)':22s} {'euler-2d':20s} {sim.grid.size:11d} {'float64':>9s} {1:7d} "
              f"{cups / 1e6:8.1f} {setup:9.2f}   hertzflow/PyClaw = {cups_hertzflow / cups:.2f}")
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(prog="hertzflow bench", description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(DEFAULT_SIZES), choices=list(CASES))
    ap.add_argument("--sizes", type=int, nargs="+", default=None, help="cells per axis (default: per case)")
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--precision", nargs="+", default=["float64", "float32"], choices=["float64", "float32"])
    ap.add_argument("--devices", type=int, default=1, help="devices to split the grid over")
    ap.add_argument("--no-peer", action="store_true", help="skip the Numba and PyClaw peers")
    ap.add_argument("--out", default="benchmarks/results/results.jsonl")
    args = ap.parse_args(argv)

    from .. import __version__
    from ..io.config import CaseError

    import jax

    # the compile times reported are XLA's, not a load from the persistent cache of an earlier run
    jax.config.update("jax_enable_compilation_cache", False)

    info = machine()
    stamp = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    print(f"# {stamp}  {info['cpu']} ({info['cores']} cores), JAX {info['jax']}: {info['jax_devices']}")
    print(f"{'code':22s} {'case':20s} {'cells':>11s} {'precision':>9s} {'devices':>7s} {'Mcups':>8s} {'compile s':>9s}")
    rows = []
    for case in args.cases:
        for n in args.sizes or DEFAULT_SIZES[case]:
            for prec in args.precision:
                try:
                    cups, comp, sim = bench_hertzflow(case, n, args.steps, prec, args.devices)
                except (RuntimeError, CaseError) as err:  # a configuration that cannot run (or fit): say so, go on
                    print(f"{'hertzflow (JAX)':22s} {case:20s} {n:>11} {prec:>9s} {args.devices:7d}  failed: {err}")
                    continue
                rows.append(dict(code="hertzflow", case=case, cells=sim.grid.size, shape=list(sim.grid.cells),
                                 precision=prec, devices=args.devices, cell_updates_per_second=cups,
                                 compile_seconds=comp))
                print(f"{'hertzflow (JAX)':22s} {case:20s} {sim.grid.size:11d} {prec:>9s} {args.devices:7d} "
                      f"{cups / 1e6:8.1f} {comp:9.2f}")
                if case == "euler-2d" and prec == "float64" and not args.no_peer:
                    rows += bench_pyclaw(sim, args.steps, cups)
                if case in NUMBA_PEERS and prec == "float64" and not args.no_peer:
                    try:
                        cups_nb, comp_nb = bench_numba(sim, args.steps)
                    except ImportError:
                        print("  (Numba peer skipped: pip install numba)")
                        continue
                    rows.append(dict(code="numba-peer", case=case, cells=sim.grid.size, shape=list(sim.grid.cells),
                                     precision="float64", devices=os.cpu_count(), cell_updates_per_second=cups_nb,
                                     compile_seconds=comp_nb))
                    print(f"{'Numba peer (by hand)':22s} {case:20s} {sim.grid.size:11d} {'float64':>9s} "
                          f"{'threads':>7s} {cups_nb / 1e6:8.1f} {comp_nb:9.2f}   peer/hertzflow = {cups_nb / cups:.2f}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("a") as f:
        for r in rows:
            f.write(json.dumps({"time": stamp, "version": __version__, "steps": args.steps, **info, **r}) + "\n")
    print(f"appended {len(rows)} rows to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
