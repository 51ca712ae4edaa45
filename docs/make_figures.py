"""Regenerate every figure and table of the docs (``python docs/make_figures.py``).

Runs the shipped examples at their case-file resolution, the convergence
studies, and writes PNGs into ``docs/figures`` and the tables into
``docs/figures/tables.md``.  Takes a few minutes on 2 cores.
"""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from hertzflow.analysis import convergence
from hertzflow.simulation import run

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"
STUDIES = {
    "riemann_1d": [400, 800, 1600, 3200],
    "sod": [200, 400, 800, 1600],
    "simple_wave_1d": [100, 200, 400, 800, 1600],
}


def main():
    FIG.mkdir(parents=True, exist_ok=True)
    tables = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in STUDIES:
            ds = run(ROOT / "examples" / f"{name}.toml", output=tmp)
            for png in Path(tmp).glob(f"{name}*.png"):
                shutil.copy(png, FIG / png.name)
            errs = ", ".join(f"{k[9:]} {v:.3e}" for k, v in ds.attrs.items() if k.startswith("l1_error_"))
            tables.append(f"### {name} ({ds.sizes['x']} cells)\n\nL1 error (relative to the wave amplitude): {errs}\n")
    for name, cells in STUDIES.items():
        res = convergence.study(ROOT / "examples" / f"{name}.toml", cells)
        convergence.figure(res, FIG / f"{name}_convergence.png")
        x = np.log(res["cells"].astype(float))
        fit = [-np.polyfit(x, np.log(res["errors"][:, j]), 1)[0] for j in range(3)]
        tables.append(
            f"### {name}: grid convergence\n\n```\n{convergence.format_table(res)}\n```\n"
            f"least-squares order: density {fit[0]:.2f}, velocity {fit[1]:.2f}, pressure {fit[2]:.2f}\n"
        )
    (FIG / "tables.md").write_text("\n".join(tables))
    print((FIG / "tables.md").read_text())


if __name__ == "__main__":
    main()
