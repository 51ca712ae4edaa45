"""Grid-convergence studies against an exact solution: L1 errors and observed orders.

The observed order between two resolutions is ``log(E_coarse/E_fine) / log(N_fine/N_coarse)``.
Expected (Toro 2009, ch. 13-14): about 1 for discontinuous solutions (shock
and contact errors dominate), about 2 for smooth ones with MUSCL-Hancock.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

VARIABLES = ("density", "velocity", "pressure")


def study(case, cells, overrides=None):
    """Run ``case`` at each resolution in ``cells``; returns a table (dict of arrays)."""
    from ..simulation import run

    rows = []
    for n in cells:
        ov = list(overrides or []) + [f"grid.cells=[{int(n)}]", "time.outputs=1"]
        ds = run(case, ov)
        if "l1_error_density" not in ds.attrs:
            raise ValueError("this case has no exact solution to measure convergence against")
        rows.append([ds.attrs[f"l1_error_{v}"] for v in VARIABLES])
    errors = np.array(rows)
    cells = np.asarray(cells, dtype=float)
    orders = np.log(errors[:-1] / errors[1:]) / np.log(cells[1:, None] / cells[:-1, None])
    return {"cells": cells.astype(int), "errors": errors, "orders": orders, "name": ds.attrs["case_name"]}


def format_table(res) -> str:
    head = f"{'cells':>8} " + " ".join(f"{'L1 ' + v:>14} {'order':>6}" for v in VARIABLES)
    lines = [head]
    for i, n in enumerate(res["cells"]):
        parts = []
        for j in range(len(VARIABLES)):
            o = f"{res['orders'][i - 1, j]:6.2f}" if i > 0 else f"{'':>6}"
            parts.append(f"{res['errors'][i, j]:14.4e} {o}")
        lines.append(f"{n:8d} " + " ".join(parts))
    return "\n".join(lines)


def figure(res, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    n = res["cells"]
    for j, v in enumerate(VARIABLES):
        ax.loglog(n, res["errors"][:, j], "o-", label=v)
    for order, style in ((1, "k--"), (2, "k:")):
        ref = res["errors"][0].max() * (n / n[0]) ** (-order)
        ax.loglog(n, ref, style, lw=0.8, label=f"order {order}")
    ax.set_xlabel("cells")
    ax.set_ylabel("relative L1 error")
    ax.set_title(f"{res['name']}: grid convergence")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return Path(path)
