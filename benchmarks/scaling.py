"""Strong and weak scaling over XLA devices: ``python benchmarks/scaling.py [--devices 1 2 4] [--case hertz-2d]``.

Each device count runs in its own process (on a CPU the host is split into N
XLA devices with ``--xla_force_host_platform_device_count``, which must be set
before JAX starts).  Strong scaling: the same grid on 1, 2, 4 ... devices;
weak scaling: the grid grows with the device count along the decomposed axis
(``base`` cells per device).  Prints a table, appends JSON lines to
``benchmarks/results/scaling.jsonl`` and, with ``--figure``, draws
``benchmarks/results/scaling.png``.  On a GPU host run it with the GPUs visible:
the device count is then the number of GPUs used.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def one(case, size, devices, steps, precision):
    env = dict(os.environ)
    if "cuda" not in env.get("JAX_PLATFORMS", "") and not env.get("CUDA_VISIBLE_DEVICES"):
        flags = env.get("XLA_FLAGS", "")
        env["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={devices}".strip()
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "r.jsonl"
        cmd = [sys.executable, "-m", "hertzflow.cli", "bench", "--cases", case, "--sizes", str(size), "--steps",
               str(steps), "--precision", precision, "--devices", str(devices), "--no-peer", "--out", str(out)]
        subprocess.run(cmd, check=True, env=env, cwd=ROOT, stdout=subprocess.DEVNULL)
        return json.loads(out.read_text().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="hertz-2d")
    ap.add_argument("--devices", type=int, nargs="+", default=[1, 2, 4])
    ap.add_argument("--size", type=int, default=512, help="strong scaling: cells per axis")
    ap.add_argument("--base", type=int, default=256, help="weak scaling: cells per axis on one device")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--precision", default="float64")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "scaling.jsonl"))
    ap.add_argument("--figure", action="store_true")
    args = ap.parse_args(argv)
    rows = []
    print(f"{'kind':6s} {'devices':>7s} {'cells':>10s} {'Mcups':>8s} {'efficiency':>10s}")
    for kind in ("strong", "weak"):
        ref = None
        for n in args.devices:
            # weak: the square grid's area grows with n (side * sqrt(n), rounded to a multiple of n)
            size = args.size if kind == "strong" else int(round(args.base * n ** 0.5 / n)) * n
            r = one(args.case, size, n, args.steps, args.precision)
            cups = r["cell_updates_per_second"]
            ref = ref or cups
            eff = cups / (ref * n) if kind == "strong" else cups / (ref * n)
            rows.append(dict(kind=kind, **r, efficiency=eff))
            print(f"{kind:6s} {n:7d} {r['cells']:10d} {cups / 1e6:8.2f} {eff:10.2f}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("a") as f:
        for r in rows:
            f.write(json.dumps(r) + "\n")
    if args.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 4))
        for kind in ("strong", "weak"):
            rr = [r for r in rows if r["kind"] == kind]
            ax.plot([r["devices"] for r in rr], [r["cell_updates_per_second"] / 1e6 for r in rr], "o-", label=kind)
        ax.set_xlabel("devices")
        ax.set_ylabel("M cell-updates / s")
        ax.set_title(f"{args.case}, {rows[0]['jax_backend']}: {rows[0]['cpu']}", fontsize=8)
        ax.legend()
        fig.tight_layout()
        fig.savefig(out.with_suffix(".png"), dpi=130)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
