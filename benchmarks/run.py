"""Throughput of the 1D barotropic Hertz MUSCL-Hancock scheme (cell-updates per second).

    python benchmarks/run.py [--cells 10000 100000 1000000] [--steps 40] [--no-peer]

Times the jitted hertzflow loop (CFL reduction and admissibility check
included, as in a real run) after a warm-up call that compiles it; the compile
time is reported separately.  In the same run it times the hand-written Numba
peer (``numba_peer.py``) on the same grid and steps.  Prints a table and
appends JSON lines to ``benchmarks/results/results.jsonl``.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def machine():
    import jax

    cpu = platform.processor() or ""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "host": platform.node(),
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "jax_device": str(jax.devices()[0]),
        "jax_backend": jax.default_backend(),
    }


def bench_hertzflow(n, steps, precision="float64"):
    import jax.numpy as jnp

    from hertzflow.numerics.loop import advance
    from hertzflow.simulation import Simulation

    sim = Simulation.from_case(
        HERE.parent / "examples" / "riemann_1d.toml",
        [f"grid.cells=[{n}]", f'numerics.precision="{precision}"', "initial.right.volume_fraction=0.605"],
    )
    dx = tuple(jnp.asarray(v, sim.dtype) for v in sim.grid.dx)
    q0 = sim.initial_state()
    t0 = time.perf_counter()
    out = advance(sim.scheme, sim.eq, sim.faces, jnp.copy(q0), 0.0, 1.0, 2, dx, 0.0)
    out[0].block_until_ready()
    compile_s = time.perf_counter() - t0
    best = np.inf
    for _ in range(3):
        q = jnp.copy(q0)
        q.block_until_ready()
        t0 = time.perf_counter()
        out = advance(sim.scheme, sim.eq, sim.faces, q, 0.0, 1.0, steps, dx, 0.0)
        out[0].block_until_ready()
        best = min(best, time.perf_counter() - t0)
    assert int(out[2]) == steps
    return n * steps / best, compile_s, sim


def bench_numba(sim, n, steps):
    sys.path.insert(0, str(HERE))
    import numba_peer

    m = sim.eq.material
    q = np.asarray(sim.initial_state())
    args = (q[0], q[1], float(m.k), float(m.critical_density), sim.grid.dx[0], sim.scheme.cfl)
    t0 = time.perf_counter()
    numba_peer.run(*args, 2)
    compile_s = time.perf_counter() - t0
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        numba_peer.run(*args, steps)
        best = min(best, time.perf_counter() - t0)
    return n * steps / best, compile_s


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--precision", nargs="+", default=["float64", "float32"])
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--out", default=str(HERE / "results" / "results.jsonl"))
    args = ap.parse_args(argv)

    import hertzflow

    info = machine()
    stamp = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    print(f"# {stamp}  {info['cpu']} ({info['cores']} cores), JAX {info['jax']} on {info['jax_device']}")
    print(f"{'scheme':34s} {'cells':>9s} {'precision':>9s} {'Mcups':>8s} {'compile s':>9s}")
    rows = []
    for n in args.cells:
        for prec in args.precision:
            cups, comp, sim = bench_hertzflow(n, args.steps, prec)
            rows.append(dict(code="hertzflow", scheme="hertz-barotropic muscl-hancock minmod rusanov", cells=n,
                             precision=prec, cell_updates_per_second=cups, compile_seconds=comp))
            print(f"{'hertzflow (JAX)':34s} {n:9d} {prec:>9s} {cups / 1e6:8.1f} {comp:9.2f}")
        if not args.no_peer:
            cups_nb, comp_nb = bench_numba(sim, n, args.steps)
            rows.append(dict(code="numba-peer", scheme="hertz-barotropic muscl-hancock minmod rusanov", cells=n,
                             precision="float64", cell_updates_per_second=cups_nb, compile_seconds=comp_nb))
            ratio = rows[-1]["cell_updates_per_second"] / next(
                r["cell_updates_per_second"] for r in rows if r["code"] == "hertzflow" and r["cells"] == n and r["precision"] == "float64")
            print(f"{'Numba peer (hand-written)':34s} {n:9d} {'float64':>9s} {cups_nb / 1e6:8.1f} {comp_nb:9.2f}   peer/hertzflow = {ratio:.2f}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("a") as f:
        for r in rows:
            f.write(json.dumps({"time": stamp, "version": hertzflow.__version__, "steps": args.steps, **info, **r}) + "\n")
    print(f"appended {len(rows)} rows to {out}")


if __name__ == "__main__":
    main()
