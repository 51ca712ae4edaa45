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
    layer_at_rest(FIG / "layer_at_rest.png")
    slope(FIG / "slope_10deg.png")
    slope_angles(FIG / "slope_angles.png")
    deposits()


def layer_at_rest(path):
    """The 1D layer of tests/test_well_balanced.py over 1 s, with and without well-balancing."""
    import importlib.util

    import matplotlib.pyplot as plt

    spec = importlib.util.spec_from_file_location("twb", ROOT / "tests" / "test_well_balanced.py")
    twb = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(twb)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for wb, label in ((True, "well-balanced"), (False, "standard MUSCL-Hancock")):
        c = twb.layer_case(wb=wb)
        c["time"]["outputs"] = 20
        ds = run(c)
        grains = ds["volume_fraction"] > 0.3
        speed = np.abs(ds["velocity"]).where(grains).max("x").values
        ax.semilogy(ds.time.values[1:], speed[1:], "o-", ms=3, label=label)
    ax.axhline(1e-6, color="k", ls=":", label="criterion 1e-6 m/s")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("largest grain speed [m/s]")
    ax.set_title("0.4 m granite layer at rest under gravity (40 cells, walls)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


SLOPE_RUNS = {  # name: overrides of the pile material's case (docs/piles.md, the infinite slope)
    "default (MUSCL-Hancock, Rusanov)": [],
    "HLL": ['numerics.flux="hll"'],
    "Godunov (first order)": ['numerics.reconstruction="godunov"'],
    "yield relaxation": ['relaxation.model="yield"'],
    "loose-grain relaxation": ["relaxation.loose_grains=true"],
    "acoustic flux": ['numerics.flux="acoustic"'],
}


def _pile_material():
    """The case dict of ``pile_stability_2d`` (the slope runs' material, numerics and floor) and its material."""
    import tomllib

    from hertzflow.simulation import Simulation

    case = tomllib.loads((ROOT / "examples" / "pile_stability_2d.toml").read_text())
    return case, Simulation.from_case({k: v for k, v in case.items() if k not in ("study", "piles")}).eq.material


def slope(path, theta=10.0, row=3):
    """The 10 degree infinite slope with the pile material: the energy's friction against what the
    schemes do with it; prints the numbers quoted in docs/piles.md."""
    from hertzflow.analysis import slope as S
    from hertzflow.analysis.hyperbolicity import direct_shear_peak

    case, mat = _pile_material()
    runs = {}
    for name, over in SLOPE_RUNS.items():
        try:
            runs[name] = S.inclined_layer(case, theta, over, end=1.0, outputs=20)
        except Exception as err:  # a run that stops non-physically is reported, not drawn
            print(f"{name}: {err}")
    S.figure(mat, runs, theta, row, path)
    print("direct-shear peak (ratio, shear):", direct_shear_peak(mat))
    for name, ds in runs.items():
        h = S.history(ds, row)
        print(f"{name}: t=1 s speed {h['speed'][-1]:.4f} m/s (0.3 s: {h['speed'][6]:.4f}), A_yy/A_xx {h['anisotropy'][-1]:.4f}, "
              f"tau/sigma_yy {h['ratio'][-1]:.3f} (max {np.nanmax(h['ratio']):.3f}), "
              f"sigma_xx/sigma_yy {h['lateral'][-1]:.3f}, shear {h['shear'][-1]:.4f}, "
              f"volume error {h['volume_error'][-1]:+.4f}")


def slope_angles(path, angles=(10, 20, 25, 30, 33, 36, 40)):
    """Stand or slide against the slope angle, acoustic flux and Rusanov, both prepared by dynamic
    relaxation; prints the records quoted in docs/piles.md."""
    from hertzflow.analysis import slope as S
    from hertzflow.analysis.hyperbolicity import direct_shear_peak

    case, mat = _pile_material()
    sweeps = {name: S.angle_sweep(case, angles, over) for name, over in
              (("acoustic flux", ['numerics.flux="acoustic"']), ("Rusanov", []))}
    peak = float(np.degrees(np.arctan(direct_shear_peak(mat)[0])))
    S.angle_figure(sweeps, peak, path)
    for name, recs in sweeps.items():
        for r in recs:
            print(f"{name}: {r['theta']:4.0f} deg: bulk {r['bulk_speed']:.2e} m/s, max {r['max_speed']:.3f} m/s, "
                  f"tau/sigma_yy {r['ratio']:.3f} (tan {np.tan(np.radians(r['theta'])):.3f})")


def deposits():
    """The deposit examples and studies (slow: about half an hour on 2 cores)."""
    from hertzflow.studies import piles

    with tempfile.TemporaryDirectory() as tmp:
        for name in ("column_collapse_2d", "column_collapse_3d"):
            run(ROOT / "examples" / f"{name}.toml", output=tmp)
            for f in list(Path(tmp).glob(f"{name}*.png")) + list(Path(tmp).glob(f"{name}*.gif")):
                shutil.copy(f, FIG / f.name)
        for name in ("pile_stability_2d", "repose_study_2d"):
            piles.run(ROOT / "examples" / f"{name}.toml", output=tmp)
            shutil.copy(Path(tmp) / f"{name}.png", FIG / f"{name}.png")


if __name__ == "__main__":
    main()
