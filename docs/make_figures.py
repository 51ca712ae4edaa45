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
import xarray as xr

from hertzflow.analysis import convergence, repose
from hertzflow.analysis.heap import grid_scale, involution as heap_involution, stress_state as heap_stress_state
from hertzflow.simulation import Simulation, run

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
    runs = heap_gravity_ramp(FIG / "heap_gravity_ramp.png")
    heap_curl(FIG / "heap_curl.png", {k: runs[k] for k in HEAP_CURL})  # the same runs, to the end of the ramp
    heap_curl_cleaning(FIG / "heap_curl_cleaning.png", runs[HEAP_CURL[0]])  # s = 0: the 48 x 16 drag run
    heap_cleaning_variants()
    heap_constrained()
    resting_velocity_and_surface_cleaning(FIG / "resting_velocity.png")
    heap_first_order_grids()
    lateral_balance(FIG / "lateral_balance.png")
    collapse_first_order(FIG / "collapse_first_order.png")
    dust_fall(FIG / "dust_fall.png")
    slump(FIG / "slump_ballast.png")
    slump_dilatancy(FIG / "slump_dilatancy.png")
    repose_ballast(FIG / "repose_ballast.png")
    static_yield(FIG / "static_yield.png")
    shipped_set_grids(FIG / "shipped_set_grids.png")
    loose_surface(FIG / "loose_surface.png")
    deposit_under_drag(FIG / "deposit_under_drag.png")
    resting_weight(FIG / "resting_weight.png")
    surface_flips()
    drag_limit(FIG / "drag_limit.png")
    slope_and_heap_under_drag()
    static_band(FIG / "static_band.png")
    collapse_shipped_set(FIG / "collapse_shipped_set.png")
    heaps_on_slump_faces(FIG / "heaps_on_slump_faces.png")
    heaps_first_order(FIG / "heaps_first_order.png")
    ballast_tracks(FIG / "ballast_vertical_stress.png")
    slow_load(FIG / "ballast_slow_load.png")
    small_load(FIG / "ballast_small_load.png")
    small_load_3d(FIG / "ballast_small_load_3d.png")
    small_load_edges(FIG / "ballast_small_load_edges.png")
    edge_convergence_2d(FIG / "ballast_edge_convergence.png")
    traction_weight(FIG / "ballast_traction_weight.png")
    deposits()


def _well_balanced_tests():
    """tests/test_well_balanced.py as a module (its layer cases)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("twb", ROOT / "tests" / "test_well_balanced.py")
    twb = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(twb)
    return twb


def layer_at_rest(path):
    """The 1D layer of tests/test_well_balanced.py over 1 s, with and without well-balancing."""
    import matplotlib.pyplot as plt

    twb = _well_balanced_tests()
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


#: the variant of pile_stability_2d that loads its 20 degree heap by a gravity ramp (with a drag during it), and
#: the figure's runs: that variant, without the drag, and on a grid twice as fine (to the end of the ramp)
HEAP_RAMP_VARIANT = "20 deg, acoustic, yield, support, friction, gravity ramp"
HEAP_RAMP = {
    "ramp 0.5 s + drag, 48 x 16": lambda v: v,
    "ramp 0.5 s, 48 x 16": lambda v: [o for o in v if not o.startswith(("preparation.damping_time", "preparation.until"))],
    "ramp 0.5 s + drag, 96 x 32": lambda v: v + ["grid.cells=[96,32]", "time.end=0.5", "time.outputs=5"],
}


def heap_gravity_ramp(path, runs=None):
    """The 20 degree heap (acoustic flux, yield, loose support, friction 0.69) built stress-free and
    loaded by ``preparation.gravity_ramp = 0.5``: bulk grain speed against time, and the stress ratio
    and speed at the end of the ramp (about 10 minutes on 2 cores).  ``runs``: {label: dataset} already
    computed as ``HEAP_RAMP`` says.  Returns the runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = _heap_ramp_runs(HEAP_RAMP) if runs is None else runs
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for label, ds in runs.items():
        st = [heap_stress_state(ds, k) for k in range(len(ds.time))]
        axes[0].plot(ds.time, [1e3 * s["bulk_speed"] for s in st], "o-", ms=3, label=label)
    axes[0].axvline(0.5, color="k", lw=0.5)
    axes[0].set(xlabel="t [s]", ylabel="rms grain speed in the bulk [mm/s]",
                title="gravity ramp 0 -> 0.5 s, then free")
    axes[0].legend(fontsize=8)
    ds = next(iter(runs.values()))
    k = int(np.argmin(np.abs(ds.time.values - 0.5)))
    s = heap_stress_state(ds, k)
    ext = [float(ds.x[0]), float(ds.x[-1]), float(ds.y[0]), float(ds.y[-1])]
    im = axes[1].imshow(np.where(s["stressed"], s["ratio"], np.nan).T, origin="lower", extent=ext, vmin=0, vmax=0.6,
                        aspect="auto")
    fig.colorbar(im, ax=axes[1], label="q/p (friction peak 0.59)")
    axes[1].set(xlabel="x [m]", ylabel="y [m]", title=f"stress ratio at t = {float(ds.time[k]):.1f} s")
    im = axes[2].imshow(1e3 * np.where(s["grains"], s["speed"], np.nan).T, origin="lower", extent=ext, aspect="auto",
                        norm=matplotlib.colors.LogNorm(0.5, 200))
    fig.colorbar(im, ax=axes[2], label="grain speed [mm/s]")
    axes[2].set(xlabel="x [m]", title=f"speed at t = {float(ds.time[k]):.1f} s (drag on)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return runs


#: the runs of ``heap_curl``: those of ``HEAP_RAMP`` with the drag, on two grids (to the end of the ramp)
HEAP_CURL = ("ramp 0.5 s + drag, 48 x 16", "ramp 0.5 s + drag, 96 x 32")


def _heap_ramp_case():
    """``(case, overrides)``: pile_stability_2d without its study keys, and the overrides of
    ``HEAP_RAMP_VARIANT``."""
    case, _ = _pile_material()
    variant = next(v["set"] for v in case["piles"]["variant"] if v["name"] == HEAP_RAMP_VARIANT)
    return {k: v for k, v in case.items() if k not in ("study", "piles")}, variant


def _heap_ramp_runs(labels):
    """The runs of ``HEAP_RAMP`` named in ``labels``, to 2 s (the fine grid to 0.5 s)."""
    case, variant = _heap_ramp_case()
    return {k: run(case, HEAP_RAMP[k](variant + ["time.end=2.0", "time.outputs=20"])) for k in labels}


def heap_curl(path, runs=None):
    """The 20 degree heap under the gravity ramp (``HEAP_RAMP_VARIANT``, drag on) on two grids: the
    incompatibility of the distortion and the grid-scale part of the velocity against time, and their
    maps at the end of the ramp on the finer grid (about 4 minutes on 2 cores).  Prints the table of
    docs/piles.md.  ``runs``: {label: dataset} of the ``HEAP_CURL`` runs, already computed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = _heap_ramp_runs(HEAP_CURL) if runs is None else runs
    runs = {k.rsplit(", ", 1)[-1]: ds.sel(time=ds.time <= 0.5 + 1e-9) for k, ds in runs.items()}  # the ramp
    fig, axes = plt.subplots(1, 4, figsize=(19, 4))
    print("| grid | t [s] | bulk cells | shear strain, rms | curl_h(A) dx, rms | speed: smooth / grid-scale, rms [mm/s] |")
    print("|---|---|---|---|---|---|")
    for n, (label, ds) in enumerate(runs.items()):
        col = f"C{n}"
        st = [heap_involution(ds, k) for k in range(1, len(ds.time))]
        t = ds.time.values[1:]
        for tk, r in zip(t, st):
            print(f"| {label} | {tk:.1f} | {r['cells']} | {r['shear_rms']:.1e} | {r['curl_rms']:.1e} | "
                  f"{1e3 * r['smooth_rms']:.1f} / {1e3 * r['osc_rms']:.1f} |")
        axes[0].semilogy(t, [r["curl_rms"] for r in st], "o-", color=col, label=f"curl_h(A) dx, {label}")
        axes[0].semilogy(t, [r["shear_rms"] for r in st], "s--", color=col, label=f"shear strain, {label}")
        axes[1].plot(t, [1e3 * r["smooth_rms"] for r in st], "o-", color=col, label=f"smooth, {label}")
        axes[1].plot(t, [1e3 * r["osc_rms"] for r in st], "s--", color=col, label=f"grid scale, {label}")
    axes[0].set(xlabel="t [s]", ylabel="rms over the bulk", title="incompatibility of A (gravity ramp, drag on)")
    axes[1].set(xlabel="t [s]", ylabel="grain speed, rms over the bulk [mm/s]", title="smooth and grid-scale speed")
    for a in axes[:2]:
        a.legend(fontsize=7)
    ds = list(runs.values())[-1]
    r = heap_involution(ds, len(ds.time) - 1)
    ext = [float(ds.x[0]), float(ds.x[-1]), float(ds.y[0]), float(ds.y[-1])]
    im = axes[2].imshow(np.where(r["inner"], r["curl"], np.nan).T, origin="lower", extent=ext, aspect="auto")
    fig.colorbar(im, ax=axes[2], label="|curl_h A| dx")
    axes[2].set(xlabel="x [m]", ylabel="y [m]", title=f"{list(runs)[-1]}, t = {float(ds.time[-1]):.1f} s")
    im = axes[3].imshow(1e3 * np.where(r["inner"], r["osc"], np.nan).T, origin="lower", extent=ext, aspect="auto")
    fig.colorbar(im, ax=axes[3], label="grid-scale speed [mm/s]")
    axes[3].set(xlabel="x [m]", title="grid-scale part of the grain velocity")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    c, o = r["curl"][r["inner"]], r["osc"][r["inner"]]
    print(f"correlation of |curl_h A| and the grid-scale speed over the bulk at the end: {np.corrcoef(c, o)[0, 1]:.2f}")


def corner_curl(s, dx, dy):
    """``|curl_h A| dx`` of a 2D snapshot on the cell corners: the edge-centred differences of
    ``numerics.curl_cleaning`` (``D_x avg_y A_iy - D_y avg_x A_ix``, row by row), shape (nx-1, ny-1)."""
    tot = 0.0
    for i in "xy":
        ax, ay = s[f"distortion_{i}x"].values, s[f"distortion_{i}y"].values
        c = ((ay[1:, 1:] + ay[1:, :-1]) - (ay[:-1, 1:] + ay[:-1, :-1])) / (2 * dx) \
            - ((ax[1:, 1:] + ax[:-1, 1:]) - (ax[1:, :-1] + ax[:-1, :-1])) / (2 * dy)
        tot = tot + c * c
    return np.sqrt(tot) * dx


#: the diffusion numbers of ``heap_curl_cleaning``
HEAP_CLEANING = (0.0, 0.1, 0.5)


def heap_curl_cleaning(path, plain=None):
    """The gravity-ramp heap (``HEAP_RAMP_VARIANT``, drag on, 48 x 16, to 2 s) with
    ``numerics.curl_cleaning`` = ``HEAP_CLEANING``: incompatibility (corner and central curls),
    largest ``|A|``, bulk speed and the height of the heap at its axis against time (about 6 minutes on
    2 cores).  Prints the table of docs/piles.md.  ``plain``: the run without cleaning, if computed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    case, variant = _heap_ramp_case()
    runs = {s: plain if s == 0.0 and plain is not None else
            run(case, variant + ["time.end=2.0", "time.outputs=20", f"numerics.curl_cleaning={s}"])
            for s in HEAP_CLEANING}
    fig, axes = plt.subplots(1, 4, figsize=(19, 4))
    print("| s | t [s] | `curl_h(A) dx`: central / corners, rms | largest abs(A_ij) | speed: smooth / grid-scale, "
          "rms [mm/s] | bulk speed [mm/s] | stressed cells | median q/p | height at the axis [m] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for n, (sv, ds) in enumerate(runs.items()):
        dx, dy = float(ds.x[1] - ds.x[0]), float(ds.y[1] - ds.y[0])
        rows = []
        for k in range(1, len(ds.time)):
            snap = ds.isel(time=k)
            st, inv = heap_stress_state(ds, k), heap_involution(ds, k)
            b = st["bulk"]
            corners = b[1:, 1:] & b[:-1, 1:] & b[1:, :-1] & b[:-1, :-1]
            cc = corner_curl(snap, dx, dy)
            amax = max(float(np.abs(snap[f"distortion_{c}"].values).max()) for c in ("xx", "xy", "yx", "yy"))
            height = dy * float((snap.volume_fraction.values[0] > 0.3).sum())
            ratio = float(np.median(st["ratio"][st["stressed"]])) if st["stressed"].any() else float("nan")
            rows.append(dict(t=float(ds.time[k]), central=inv["curl_rms"], corner=float(np.sqrt(np.mean(cc[corners] ** 2))),
                             amax=amax, smooth=inv["smooth_rms"], grid=inv["osc_rms"], bulk=st["bulk_speed"],
                             stressed=int(st["stressed"].sum()), ratio=ratio, height=height))
        for r in rows:
            if any(abs(r["t"] - t) < 1e-6 for t in (0.5, 1.0, 2.0)):
                print(f"| {sv} | {r['t']:.1f} | {r['central']:.1e} / {r['corner']:.1e} | {r['amax']:.3g} | "
                      f"{1e3 * r['smooth']:.1f} / {1e3 * r['grid']:.1f} | {1e3 * r['bulk']:.0f} | {r['stressed']} | "
                      f"{r['ratio']:.2f} | {r['height']:.3f} |")
        t = [r["t"] for r in rows]
        col, lab = f"C{n}", f"s = {sv}"
        axes[0].semilogy(t, [r["corner"] for r in rows], "o-", color=col, label=f"corners, {lab}")
        axes[0].semilogy(t, [r["central"] for r in rows], "s--", color=col, label=f"central, {lab}")
        axes[1].semilogy(t, [r["amax"] for r in rows], "o-", color=col, label=lab)
        axes[2].plot(t, [1e3 * r["bulk"] for r in rows], "o-", color=col, label=lab)
        axes[3].plot(t, [r["height"] for r in rows], "o-", color=col, label=lab)
    axes[0].set(xlabel="t [s]", ylabel="|curl_h A| dx, rms over the bulk", title="incompatibility of A")
    axes[1].set(xlabel="t [s]", ylabel="largest |A_ij| on the grid", title="distortion of the loose grains")
    axes[2].set(xlabel="t [s]", ylabel="rms grain speed in the bulk [mm/s]", title="creep (ramp to 0.5 s, drag on)")
    axes[3].set(xlabel="t [s]", ylabel="height at the axis [m]", title="heap top (cells with alpha > 0.3)")
    for a in axes:
        a.axvline(0.5, color="k", lw=0.5)
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return runs


#: ``heap_cleaning_variants``: the cleaned heap (s = 0.1) with one part changed at a time
HEAP_CLEANING_VARIANTS = {
    "MUSCL-Hancock, s = 0.1": ["numerics.curl_cleaning=0.1"],
    "no loose support": ["numerics.curl_cleaning=0.1", "relaxation.loose_support=false"],
    "no loose friction": ["numerics.curl_cleaning=0.1", "relaxation.loose_friction=0"],
    "CFL 0.4": ["numerics.curl_cleaning=0.1", "time.cfl=0.4"],
    "Godunov (first order)": ["numerics.curl_cleaning=0.1", 'numerics.reconstruction="godunov"'],
    "Godunov, s = 0": ['numerics.reconstruction="godunov"'],
    "Godunov, 96 x 32": ["numerics.curl_cleaning=0.1", 'numerics.reconstruction="godunov"', "grid.cells=[96,32]"],
}


def resting_velocity_and_surface_cleaning(path):
    """Three measurements of docs/piles.md, "Velocities that move no grain" (about 5 minutes on 2 cores):
    (a) the granite layer of tests/test_well_balanced.py at 1 s with first-order acoustic faces, with and
    without the stationary hydrostatic wave, against ``-g dy / (2 c)``; (b) the gravity-ramp column of the
    curl-cleaning test at 1.5 s: ``q/p`` without cleaning, with it, and with the curls cleaned across the
    free surface too (the operator before 2026-12-17 night, by declaring every cell in contact); (c) the
    gravity-ramp heap (``HEAP_RAMP_VARIANT``) with well-balanced first-order acoustic faces and no
    cleaning, to 8 s: bulk speed, median ``q/p`` and height at the axis.  Prints (c)'s table."""
    import contextlib

    import jax
    import jax.numpy as jnp
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hertzflow.equations.hyperelastic import Hyperelastic

    twb = _well_balanced_tests()
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.2))
    ax = axes[0]
    for wb, style in ((False, "o-"), (True, "s-")):
        case = twb.layer_case("granular", dim=2, cells=20)
        case["numerics"].update(reconstruction="godunov", flux="acoustic", well_balanced=wb)
        last = run(case).isel(time=-1, x=0)
        grains = last.volume_fraction.values > 0.3
        y = last.y.values[grains]
        ax.plot(1e3 * last.velocity_y.values[grains], y, style, ms=3,
                label=f"cell velocity, {'stationary hydrostatic wave' if wb else 'plain acoustic faces'}")
        if not wb:
            dy = float(last.y[1] - last.y[0])
            ax.plot(-1e3 * 9.81 * dy / (2 * last.sound_speed.values[grains]), y, "k:", label="-g dy / (2 c)")
    ax.set_xlabel("vertical velocity after 1 s [mm/s]")
    ax.set_ylabel("y [m]")
    ax.set_title("granite layer at rest, first-order acoustic faces (4 x 20 cells)", fontsize=9)
    ax.legend(fontsize=7)

    @contextlib.contextmanager
    def across_the_surface():  # jitted loops traced with the real in_contact must not be reused
        keep = Hyperelastic.in_contact
        Hyperelastic.in_contact = lambda self, w: jnp.ones(w.shape[1:], bool)
        jax.clear_caches()
        try:
            yield
        finally:
            Hyperelastic.in_contact = keep
            jax.clear_caches()

    ax = axes[1]
    for label, s, ctx in (("no cleaning", 0.0, contextlib.nullcontext), ("curl cleaning s = 0.25", 0.25, contextlib.nullcontext),
                          ("cleaned across the free surface", 0.25, across_the_surface)):
        case = twb.ramp_column_case(1.5, model="yield")
        case["numerics"]["curl_cleaning"] = s
        with ctx():
            last = run(case).isel(time=-1, x=0)
        sxx, syy, sxy = (last[f"stress_{c}"].values for c in ("xx", "yy", "xy"))
        p = -(sxx + syy) / 2
        on = p > 0
        ax.plot(np.sqrt(((sxx - syy) / 2) ** 2 + sxy ** 2)[on] / p[on], last.y.values[on], "o-", ms=3, label=label)
    ax.set_xlabel("stress ratio q/p at 1.5 s")
    ax.set_title("column under the gravity ramp (yield relaxation, 4 x 20 cells)", fontsize=9)
    ax.legend(fontsize=7)

    case, variant = _heap_ramp_case()
    ds = run(case, variant + ['numerics.reconstruction="godunov"', "time.end=8.0", "time.outputs=40"])
    dy = float(ds.y[1] - ds.y[0])
    rows = []
    for k in range(1, len(ds.time)):
        st = heap_stress_state(ds, k)
        rows.append((float(ds.time[k]), 1e3 * st["bulk_speed"], float(np.median(st["ratio"][st["bulk"]])),
                     dy * float((ds.volume_fraction.values[k][0] > 0.3).sum())))
    t, speed, ratio, height = map(np.array, zip(*rows))
    ax = axes[2]
    ax.plot(t, speed, "o-", ms=3, label="bulk speed [mm/s]")
    ax.plot(t, 10 * ratio, "s-", ms=3, label="10 x median q/p of the bulk")
    ax.plot(t, 10 * height, "^-", ms=3, label="10 x height at the axis [m]")
    ax.axhline(10 * 0.59, color="k", ls=":", lw=0.8, label="10 x friction peak 0.59")
    ax.set_xlabel("time [s]")
    ax.set_title("20 degree heap, gravity ramp, first-order well-balanced acoustic faces, no cleaning", fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    print("| t [s] | bulk speed [mm/s] | median q/p (bulk) | height at the axis [m] |")
    print("|---|---|---|---|")
    for r in rows:
        if any(abs(r[0] - x) < 1e-6 for x in (1.0, 2.0, 4.0, 6.0, 8.0)):
            print(f"| {r[0]:.0f} | {r[1]:.2f} | {r[2]:.2f} | {r[3]:.3f} |")


def heap_first_order_grids(grids=((48, 16), (96, 32))):
    """The table of docs/piles.md, "This creep falls with the grid": the gravity-ramp heap with
    well-balanced first-order acoustic faces and no cleaning, to 3 s, on two grids (about 5 minutes)."""
    case, variant = _heap_ramp_case()
    print("| grid | bulk speed at 1 / 2 / 3 s [mm/s] | median bulk q/p at 1 / 2 / 3 s | mean bulk `gamma_s` at 1 / 3 s |")
    print("|---|---|---|---|")
    for nx, ny in grids:
        ds = run(case, variant + ['numerics.reconstruction="godunov"', f"grid.cells=[{nx},{ny}]", "time.end=3.0",
                                  "time.outputs=3"])
        st = [heap_stress_state(ds, k) for k in (1, 2, 3)]
        speed = " / ".join(f"{1e3 * x['bulk_speed']:.2f}" for x in st)
        ratio = " / ".join(f"{float(np.median(x['ratio'][x['bulk']])):.2f}" for x in st)
        gam = " / ".join(f"{float(ds.shear_strain.values[k][st[k - 1]['bulk']].mean()):.3f}" for k in (1, 3))
        print(f"| {nx} x {ny} | {speed} | {ratio} | {gam} |")


#: the gravity-ramp heap with well-balanced first-order acoustic faces (docs/piles.md, "Balancing the
#: lateral stress"): label -> overrides
LATERAL_VARIANTS = {
    "weight along y only (lateral_balance = false)": ["numerics.lateral_balance=false"],
    "lateral balance": [],
    "lateral balance, surface_distortion = contact": ['numerics.surface_distortion="contact"'],
    "lateral balance, contact, loose_grains": ['numerics.surface_distortion="contact"', "relaxation.loose_grains=true"],
}


def lateral_balance(path, end=6.0):
    """``numerics.lateral_balance`` and ``numerics.surface_distortion``: the 10 degree slope (bulk velocity per
    row at 1 s, with and without the lateral balance) and the gravity-ramp heap (48 x 16, first-order
    acoustic faces, to ``end``) in the variants of ``LATERAL_VARIANTS``: bulk speed and median bulk ``q/p``
    against time; prints the numbers of docs/piles.md (about 10 minutes)."""
    import matplotlib.pyplot as plt

    from hertzflow.analysis.slope import inclined_layer

    case, _ = _pile_material()
    slope_runs = {}
    for lateral in (True, False):
        slope_runs[lateral] = inclined_layer(
            case, 10.0, ['numerics.flux="acoustic"', "preparation.damping_time=0.02", "preparation.until=0.5",
                         'numerics.reconstruction="godunov"', f"numerics.lateral_balance={str(lateral).lower()}"],
            end=1.0, outputs=10)
    heap, variant = _heap_ramp_case()
    fig, ax = plt.subplots(1, 3, figsize=(14, 4))
    for lateral, ds in slope_runs.items():
        u = np.abs(ds.velocity_x.values[-1, 0, :12])
        print(f"slope, lateral_balance = {lateral}: |u_x| at 1 s per row: " + " ".join(f"{x:.1e}" for x in u))
        ax[0].semilogy(np.arange(12), u, "o-", label=f"lateral_balance = {str(lateral).lower()}")
    ax[0].set_xlabel("cell row (floor = 0, surface row = 11)")
    ax[0].set_ylabel("|u_x| at 1 s [m/s]")
    ax[0].set_title("10 deg slope, first-order acoustic faces,\ndrag until 0.5 s", fontsize=9)
    ax[0].legend(fontsize=8)
    print("| variant | bulk speed at 1 / 3 / 6 s [mm/s] | median bulk q/p at 1 / 3 / 6 s | mean bulk gamma_s at 1 / 6 s |")
    print("|---|---|---|---|")
    for label, sets in LATERAL_VARIANTS.items():
        ds = run(heap, variant + ['numerics.reconstruction="godunov"', f"time.end={end}", f"time.outputs={int(2 * end)}"]
                 + sets)
        ks = range(1, len(ds.time))
        st = {k: heap_stress_state(ds, k) for k in ks}
        t = ds.time.values[1:]
        speed = np.array([st[k]["bulk_speed"] for k in ks])
        ratio = np.array([float(np.median(st[k]["ratio"][st[k]["bulk"]])) for k in ks])
        gam = {k: float(ds.shear_strain.values[k][st[k]["bulk"]].mean()) for k in ks}
        at = lambda time: int(np.argmin(np.abs(t - time)))  # noqa: E731
        print(f"| {label} | " + " / ".join(f"{1e3 * speed[at(x)]:.2f}" for x in (1, 3, end)) + " | "
              + " / ".join(f"{ratio[at(x)]:.2f}" for x in (1, 3, end)) + " | "
              + f"{gam[1 + at(1)]:.4f} / {gam[1 + at(end)]:.4f} |")
        ax[1].semilogy(t, 1e3 * speed, "o-", ms=3, label=label)
        ax[2].plot(t, ratio, "o-", ms=3, label=label)
    ax[1].set_xlabel("time [s]")
    ax[1].set_ylabel("bulk speed [mm/s]")
    ax[1].set_title("20 deg heap, 48 x 16, first-order acoustic faces", fontsize=9)
    ax[2].set_xlabel("time [s]")
    ax[2].set_ylabel("median bulk q/p")
    ax[2].axhline(0.69, color="k", ls=":", label="friction peak (direct shear)")
    ax[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def heap_cleaning_variants():
    """The table of docs/piles.md: the gravity-ramp heap (drag on, 48 x 16, 2 s) in the variants of
    ``HEAP_CLEANING_VARIANTS``, and the stress ratio against depth below the surface in the last one
    (about 15 minutes on 2 cores)."""
    case, variant = _heap_ramp_case()
    print("| variant | bulk speed [mm/s] | smooth / grid-scale [mm/s] | stressed cells | height at the axis [m] |")
    print("|---|---|---|---|---|")
    for label, sets in HEAP_CLEANING_VARIANTS.items():
        ds = run(case, variant + ["time.end=2.0", "time.outputs=20"] + sets)
        k = len(ds.time) - 1
        st, inv = heap_stress_state(ds, k), heap_involution(ds, k)
        dy = float(ds.y[1] - ds.y[0])
        height = dy * float((ds.isel(time=k).volume_fraction.values[0] > 0.3).sum())
        print(f"| {label} | {1e3 * st['bulk_speed']:.1f} | {1e3 * inv['smooth_rms']:.1f} / {1e3 * inv['osc_rms']:.1f} | "
              f"{int(st['stressed'].sum())} | {height:.3f} |")
    stressed, ratio = st["stressed"], st["ratio"]
    depth = np.full(stressed.shape, -1)
    for i in range(stressed.shape[0]):
        rows = np.flatnonzero(stressed[i])
        if rows.size:
            depth[i, : rows.max() + 1] = rows.max() - np.arange(rows.max() + 1)
    for d in (0, 1, 2, 3, 5, 8, 12):
        m = stressed & (depth == d)
        if m.any():
            print(f"{label}, {d} cells below the surface: median q/p {np.median(ratio[m]):.2f}, "
                  f"above 0.55: {(ratio[m] > 0.55).mean():.0%}, speed {1e3 * np.sqrt(np.mean(st['speed'][m] ** 2)):.1f} mm/s")


COLLAPSE_FIRST_ORDER = ['numerics.reconstruction="godunov"', 'numerics.surface_distortion="contact"',
                        "relaxation.loose_grains=true"]
COLLAPSE_RUNS = {  # label: (overrides, end)
    "MUSCL-Hancock (the example), 48 x 20": ([], 3.0),
    "first-order balanced faces, 48 x 20": (COLLAPSE_FIRST_ORDER, 10.0),
    "first-order balanced faces, 96 x 40": (COLLAPSE_FIRST_ORDER + ["grid.cells=[96,40]"], 10.0),
}


def collapse_first_order(path, runs=None):
    """The ballast collapse (``column_collapse_ballast_2d``) with the example's MUSCL-Hancock faces and with
    well-balanced first-order acoustic faces (lateral balance, ``surface_distortion = "contact"``,
    ``relaxation.loose_grains``) on two grids: flank angle and kinetic energy against time, and the table of
    docs/piles.md (about 35 minutes on 2 cores).  ``runs``: the datasets of ``COLLAPSE_RUNS`` by label, if
    already computed."""
    import matplotlib.pyplot as plt

    case = ROOT / "examples" / "column_collapse_ballast_2d.toml"
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    print("| faces, grid | flank 2-3 s: min-max [deg] | flank at 3 / 5 / 10 s [deg] | height at 3 / 10 s [m] "
          "| dense KE / peak at 3 / 10 s | dense rms speed at 3 / 10 s [mm/s] |")
    print("|---|---|---|---|---|---|")
    for label, (sets, end) in COLLAPSE_RUNS.items():
        if runs is not None:
            ds = runs[label]
        else:
            ds = run(case, sets + [f"time.end={end}", f"time.outputs={int(10 * end)}"])
        t = ds.time.values
        level = 0.5 * float(ds.attrs["critical_volume_fraction"])
        fits = [repose.angle_of_repose(*repose.deposit(ds, 1, [0.0], level, time=k)) for k in range(len(t))]
        angle = np.array([f.angle for f in fits])
        e = 0.5 * ds.density * (ds.velocity_x ** 2 + ds.velocity_y ** 2)
        ke = e.sum(("x", "y")).values
        ke_dense = e.where(ds.volume_fraction > level).sum(("x", "y")).values  # the grains, not the dust
        late = angle[(t >= 2.0 - 1e-9) & (t <= 3.0 + 1e-9)]

        def at(x, value):  # the value at time x, if the run got there
            return value(int(np.argmin(np.abs(t - x)))) if x <= t[-1] + 1e-9 else "-"

        def rms(k):
            return f"{1e3 * repose.grains_rms_speed(ds, level, k):.1f}"

        print(f"| {label} | {late.min():.1f}-{late.max():.1f} | "
              + " / ".join(at(x, lambda k: f"{angle[k]:.1f}") for x in (3, 5, 10)) + " | "
              + " / ".join(at(x, lambda k: f"{fits[k].peak:.3f}") for x in (3, 10)) + " | "
              + " / ".join(at(x, lambda k: f"{ke_dense[k] / ke.max():.1e}") for x in (3, 10)) + " | "
              + " / ".join(at(x, rms) for x in (3, 10)) + " |")
        ax[0].plot(t, angle, "-", label=label)
        ax[1].semilogy(t[1:], ke[1:] / ke.max(), "-", label=label)
        ax[1].semilogy(t[1:], ke_dense[1:] / ke.max(), ":", color=ax[1].lines[-1].get_color())
    ax[0].axhline(39.5, color="k", ls=":", label="direct-shear angle of the material")
    ax[0].set_ylim(20, 60)
    _flank_figure(fig, ax, path, "flank angle [deg]", "kinetic energy / peak (dotted: alpha > alpha_c0/2)",
                  "column_collapse_ballast_2d", 7)


SLUMP_GRIDS = {"48 x 12": ("48,12", 10.0), "96 x 24 (the example)": ("96,24", 6.0), "192 x 48": ("192,48", 4.0)}


def dust_fall(path, runs=None):
    """``examples/dust_fall_2d.toml`` with both fluxes between loose cells (``numerics.loose_flux``) against the
    sticky pressureless gas: centre of mass and kinetic energy against time (docs/piles.md, "The kinetic flux
    between loose cells"; tests/test_piles.py checks the same numbers).  ``runs``: datasets by flux."""
    import matplotlib.pyplot as plt

    from hertzflow.exact.dust_fall import sticky_fall

    case = ROOT / "examples" / "dust_fall_2d.toml"
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for flux in ("kinetic", "acoustic"):
        ds = runs[flux] if runs is not None else run(case, [f'numerics.loose_flux="{flux}"'])
        t, y = ds.time.values, ds.y.values
        dx, dy = float(ds.x[1] - ds.x[0]), float(y[1] - y[0])
        rho, v = ds.density.values, ds.velocity_y.values
        m = rho.sum(axis=(1, 2))
        ax[0].plot(t, 100 * (rho * y[None, None, :]).sum(axis=(1, 2)) / m, "o", ms=3, label=f"loose_flux = {flux}")
        ax[1].semilogy(t[1:], (0.5 * (rho * v ** 2).sum(axis=(1, 2)) * dx * dy)[1:], "o", ms=3, label=flux)
    tt = np.linspace(0.0, float(t[-1]), 400)
    centre, ke = sticky_fall(tt, 0.3, 0.01 * 2700.0, ds.x.size * dx, dy)
    ax[0].plot(tt, 100 * centre, "k-", lw=1, label="sticky pressureless gas (exact)")
    ax[1].semilogy(tt[ke > 0], ke[ke > 0], "k-", lw=1, label="exact")
    ax[0].set_ylabel("centre of mass [cm]")
    ax[1].set_ylabel("kinetic energy [J/m]")
    ax[1].set_ylim(1e-4, 1.0)
    for a in ax:
        a.set_xlabel("time [s]")
        a.legend(fontsize=8)
    ax[0].set_title("dust_fall_2d: a dust layer (alpha 0.01, 0.3 m) falls onto the floor", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def slump(path, runs=None):
    """The slump of a low block of ballast (``examples/slump_ballast_2d.toml``, a = 0.5) on three grids:
    flank angle and the share of the mass out of contact against time, and the volume fraction with the
    speed at 0.3 s on the example's grid (docs/piles.md, "The slump of a low block"; about 15 minutes on
    2 cores).  ``runs``: the datasets by the labels of ``SLUMP_GRIDS``, if already computed."""
    import matplotlib.pyplot as plt

    from hertzflow.analysis.hyperbolicity import stress_ratio_peak
    from hertzflow.simulation import Simulation

    case = ROOT / "examples" / "slump_ballast_2d.toml"
    peak, _ = stress_ratio_peak(Simulation.from_case(case).eq.material)
    flanks = {}
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    print("| grid | flank at 1 / 2 / 4 / 6 / 10 s [deg] | height at the end [m] | foot at the end [m] "
          "| mass out of contact at 0.3 s / end | its share of the momentum at 0.3 s / end | grains' rms speed at the end [mm/s] |")
    print("|---|---|---|---|---|---|---|")
    for label, (cells, end) in SLUMP_GRIDS.items():
        ds, t, level, angle = _grid_run(case, runs, label, cells, end)
        dust = (ds.volume_fraction < level)
        speed = np.sqrt(ds.velocity_x ** 2 + ds.velocity_y ** 2)
        mass = (ds.density.where(dust).sum(("x", "y")) / ds.density.sum(("x", "y"))).values
        mom = ((ds.density * speed).where(dust).sum(("x", "y"))
               / ((ds.density * speed).sum(("x", "y")) + 1e-300)).values
        r, h = repose.deposit(ds, 1, [0.0], level, time=-1)
        cell = float(ds.y.values[1] - ds.y.values[0])
        k3 = int(np.argmin(np.abs(t - 0.3)))

        def at(x, fmt):
            return fmt(int(np.argmin(np.abs(t - x)))) if x <= t[-1] + 1e-9 else "-"

        print(f"| {label} | " + " / ".join(at(x, lambda k: f"{angle[k]:.1f}") for x in (1, 2, 4, 6, 10))
              + f" | {h.max():.3f} | {r[h > 0.5 * cell].max():.3f} | {mass[k3]:.3f} / {mass[-1]:.3f} "
              f"| {mom[k3]:.2f} / {mom[-1]:.2f} | {1e3 * repose.grains_rms_speed(ds, level, len(t) - 1):.1f} |")
        ax[0].plot(t, angle, "-", label=label)
        ax[1].plot(t[1:], mass[1:], "-", label=label)
        flanks[label] = repose.flank_stress(ds, level, [(cell, 3 * cell), (3 * cell, 6 * cell), (6 * cell, 12 * cell)],
                                            peak=peak)
        if label.endswith("(the example)"):
            s = ds.isel(time=k3)
            im = ax[2].pcolormesh(ds.x.values, ds.y.values, s.volume_fraction.values.T, cmap="viridis",
                                  vmin=0.0, vmax=0.6, shading="nearest")
            step = 3
            ax[2].quiver(ds.x.values[::step], ds.y.values[::step], s.velocity_x.values[::step, ::step].T,
                         s.velocity_y.values[::step, ::step].T, color="w", scale=20, width=0.002)
            fig.colorbar(im, ax=ax[2], label="volume fraction")
            ax[2].set_xlim(0.2, 0.8)
            ax[2].set_aspect("equal")
            ax[2].set_title(f"{label}, t = {t[k3]:.1f} s: volume fraction, velocity", fontsize=9)
            ax[2].set_xlabel("x [m]")
            ax[2].set_ylabel("y [m]")
    ax[0].axhline(39.5, color="k", ls=":", label="direct-shear angle of the material")
    ax[0].set_ylim(20, 60)
    ax[1].legend(fontsize=8)
    print(f"\nStress under the flank at the end (stress-ratio peak {peak:.3f}): depth bands of 1-3, 3-6 and 6-12 cells")
    print("| grid | flank [deg] | K = sigma_ss / sigma_nn | tau / sigma_nn | q/p | share at yield "
          "| Mohr-Coulomb slope of that K [deg] |")
    print("|---|---|---|---|---|---|---|")
    for label, f in flanks.items():
        def row(v, fmt):
            return " / ".join(fmt.format(x) for x in v)
        print(f"| {label} | {f.angle:.1f} | {row(f.lateral_ratio, '{:.2f}')} | {row(f.shear_ratio, '{:.2f}')} "
              f"| {row(f.stress_ratio, '{:.3f}')} | {row(f.at_yield, '{:.2f}')} "
              f"| {row(repose.mohr_coulomb_slope(peak, f.lateral_ratio), '{:.1f}')} |")
    _flank_figure(fig, ax[:2], path, "flank angle [deg]", "mass out of contact (alpha < alpha_c0/2) / total",
                  "slump_ballast_2d: a low block (a = 0.5), first-order balanced faces", 8)


def slump_dilatancy(path, runs=None, end=4.0, shown="psi 15, zeta_max 0.5"):
    """The slump of ``slump_ballast_2d`` with the plastic dilatancy of the yield relaxation: the variants of
    ``examples/slump_dilatancy_2d.toml`` to ``end`` on 96 x 24; flank angle against time, the flank's stress
    (``repose.flank_stress``) and the plastic dilation at the end of variant ``shown`` (docs/piles.md, "Plastic dilatancy on the
    slump"; about 10 minutes on 2 cores).  ``runs``: the datasets by variant name, if already computed."""
    import matplotlib.pyplot as plt

    from hertzflow.analysis.hyperbolicity import stress_ratio_peak
    from hertzflow.simulation import Simulation
    from hertzflow.studies import piles

    _, variants = piles.load(ROOT / "examples" / "slump_dilatancy_2d.toml", [f"time.end={end}", f"time.outputs={int(10 * end)}"])
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    print("| variant | flank over the last second [deg] | `K`, 3-6 / 6-12 cells | `tau/sigma_n`, 3-6 / 6-12 cells "
          "| plastic dilation: grains' mean / max | grains' rms speed at the end [mm/s] |")
    print("|---|---|---|---|---|---|")
    last = isochoric = None
    for name, cfg in variants:
        sim = Simulation.from_case(cfg)
        if runs is not None and name in runs:
            ds = runs[name]
        else:
            with tempfile.TemporaryDirectory() as tmp:
                ds = sim.run(output=tmp, progress=False, figures=False).load()
        t = ds.time.values
        level = 0.5 * float(ds.attrs["critical_volume_fraction"])
        angle = _flank_angles(ds, level)
        cell = float(ds.y.values[1] - ds.y.values[0])
        peak = stress_ratio_peak(sim.eq.material)[0]
        isochoric = peak if isochoric is None else isochoric  # the first variant: no dilatancy
        fs = repose.flank_stress(ds, level, [(3 * cell, 6 * cell), (6 * cell, 12 * cell)], time=-1, peak=peak)
        grains = ds.volume_fraction.isel(time=-1).values > level
        z = ds.plastic_dilation.isel(time=-1).values[grains] if "plastic_dilation" in ds else np.zeros(1)
        tail = angle[t >= t[-1] - 1.0 - 1e-9]
        print(f"| {name} | {np.nanmin(tail):.1f}-{np.nanmax(tail):.1f} | {fs.lateral_ratio[0]:.2f} / "
              f"{fs.lateral_ratio[1]:.2f} | {fs.shear_ratio[0]:.3f} / {fs.shear_ratio[1]:.3f} | {z.mean():.3f} / "
              f"{z.max():.3f} | {1e3 * repose.grains_rms_speed(ds, level, -1):.1f} |")
        ax[0].plot(t, angle, "-", label=name)
        ax[1].plot(fs.lateral_ratio, [4.5, 9.0], "o-", label=name)
        if name == shown:
            last = (name, ds)
    ax[0].axhline(np.degrees(np.arctan(isochoric)), color="k", ls=":", label="atan(sin phi), isochoric flow")
    ax[0].set_ylim(25, 50)
    ax[1].set_xlabel("K = sigma_ss / sigma_nn under the flank at the end")
    ax[1].set_ylabel("depth below the surface [cells]")
    ax[1].invert_yaxis()
    ax[1].legend(fontsize=7)
    name, ds = last
    s = ds.isel(time=-1)
    im = ax[2].pcolormesh(ds.x, ds.y, s.plastic_dilation.where(s.volume_fraction > 0.3).transpose("y", "x"),
                          shading="auto", cmap="viridis")
    fig.colorbar(im, ax=ax[2], label="plastic dilation ln J_p")
    ax[2].set_aspect("equal")
    ax[2].set_xlabel("x [m]")
    ax[2].set_ylabel("y [m]")
    ax[2].set_xlim(0.0, 0.7)
    ax[2].set_ylim(0.0, 0.25)
    ax[2].set_title(f"{name}, t = {float(s.time):.1f} s", fontsize=9)
    _save_with_flank_panel(fig, ax[0], path, 7)


def dynamic_yield_set(loose_flux="acoustic"):
    """The shipped ballast set (``examples/repose_ballast_2d.toml``) without its static yield, with ``loose_flux``
    between loose cells: the set as shipped on 2026-12-24, one yield strain (0.04) for grains at rest and
    flowing; the figures of docs/piles.md up to "A static and a dynamic yield" were made with it."""
    import tomllib

    case = tomllib.loads((ROOT / "examples" / "repose_ballast_2d.toml").read_text())
    del case["relaxation"]["static_yield_strain"]
    case["numerics"]["loose_flux"] = loose_flux
    return case


def _example(case):
    """A case by name: ``"repose_dynamic"`` is ``dynamic_yield_set()``, other names are files of examples/."""
    return dynamic_yield_set() if case == "repose_dynamic" else ROOT / "examples" / f"{case}.toml"


#: the slump with yield below the stress-ratio peak: label -> (case, overrides, end [s]); ``"repose_dynamic"``
#: is the ballast set shipped on 2026-12-24 (Dalpha 0.07, yield at gamma_s = 0.04; ``dynamic_yield_set``)
YIELD_SLUMPS = {
    "ballast set (0.045), yield at its peak": ("slump_ballast_2d", [], 8.0),
    "0.05, at its peak": ("slump_ballast_2d", ["material.threshold_drop=0.05", "relaxation.loose_friction=0.984"], 8.0),
    "0.055, yield 0.05": ("slump_ballast_2d", ["material.threshold_drop=0.055", "relaxation.yield_strain=0.05",
                                               "relaxation.loose_friction=0.996"], 8.0),
    "0.06, yield 0.045": ("slump_ballast_2d", ["material.threshold_drop=0.06", "relaxation.yield_strain=0.045",
                                               "relaxation.loose_friction=1.05"], 8.0),
    "0.06, yield 0.05": ("slump_ballast_2d", ["material.threshold_drop=0.06", "relaxation.yield_strain=0.05",
                                              "relaxation.loose_friction=1.19"], 8.0),
    "0.07, yield 0.035": ("slump_ballast_2d", ["material.threshold_drop=0.07", "relaxation.yield_strain=0.035",
                                               "relaxation.loose_friction=1.008"], 8.0),
    "0.07, yield 0.04 (repose_ballast_2d)": ("repose_dynamic", [], 8.0),
    "0.07, yield 0.04, 192 x 48": ("repose_dynamic", ["grid.cells=[192,48]"], 3.0),
    "0.07, yield 0.045": ("slump_ballast_2d", ["material.threshold_drop=0.07", "relaxation.yield_strain=0.045",
                                               "relaxation.loose_friction=1.50"], 6.0),
    "0.08, yield 0.035": ("slump_ballast_2d", ["material.threshold_drop=0.08", "relaxation.yield_strain=0.035",
                                               "relaxation.loose_friction=1.335"], 6.0),
}


def repose_ballast(path, runs=None):
    """The slump of a low block with energies that yield below their stress-ratio peak (``YIELD_SLUMPS``): flank
    angle and the grains' rms speed against time (docs/piles.md, "A ballast set that stops in the ballast
    range"; about an hour on 2 cores).  ``runs``: the datasets by label, if already computed."""
    import matplotlib.pyplot as plt

    from hertzflow.analysis.hyperbolicity import stress_ratio
    from hertzflow.simulation import Simulation

    fig, ax = plt.subplots(1, 2, figsize=(12, 4))
    print("| Dalpha, yield strain | `q/p` at yield | to [s] | flank over the last second [deg] | atan(q/p) [deg] "
          "| grains' rms speed at the end [mm/s] |")
    print("|---|---|---|---|---|---|")
    for label, (case, over, end) in YIELD_SLUMPS.items():
        over = over + [f"time.end={end}", f"time.outputs={int(10 * end)}"]
        ds = runs[label] if runs is not None else run(_example(case), over)
        t = ds.time.values
        level = 0.5 * float(ds.attrs["critical_volume_fraction"])
        angle = _flank_angles(ds, level)
        speed = np.array([repose.grains_rms_speed(ds, level, k) for k in range(len(t))])
        tail = angle[t >= t[-1] - 1.0 - 1e-9]
        eq = Simulation.from_case(_example(case), over).eq
        ratio = float(np.asarray(stress_ratio(eq.material, 0.62, np.array([eq.yield_strain]), 2)[0])[0])
        print(f"| {label} | {ratio:.3f} | {end:g} | {np.nanmin(tail):.1f}-{np.nanmax(tail):.1f} | "
              f"{np.degrees(np.arctan(ratio)):.1f} | {1e3 * speed[-1]:.1f} |")
        style = "--" if "192" in label else "-"
        ax[0].plot(t, angle, style, label=label)
        ax[1].semilogy(t[1:], 1e3 * speed[1:], style, label=label)
    ax[0].set_ylim(25, 50)
    _flank_figure(fig, ax, path, "flank angle [deg]", "grains' rms speed [mm/s]",
                  "slump of a low block (a = 0.5), yield below the stress-ratio peak", 7)


KINETIC = 'numerics.loose_flux="kinetic"'
#: the slump of the set of 2026-12-24 (``dynamic_yield_set``) with a static yield (``relaxation.static_yield_strain``):
#: label -> (overrides, end [s]); "static 0.06, kinetic" is the set shipped since 2026-12-25
STATIC_YIELD_SLUMPS = {
    "acoustic flux (the example)": ([], 8.0),
    "kinetic flux": ([KINETIC], 8.0),
    "static 0.06, acoustic": (["relaxation.static_yield_strain=0.06"], 8.0),
    "static 0.06, kinetic": (["relaxation.static_yield_strain=0.06", KINETIC], 8.0),
    "static 0.05, kinetic": (["relaxation.static_yield_strain=0.05", KINETIC], 8.0),
    "static 0.07, kinetic": (["relaxation.static_yield_strain=0.07", KINETIC], 8.0),
    "static 0.06, kinetic, healing 0.2 s, weakening 0.01": (
        ["relaxation.static_yield_strain=0.06", KINETIC, "relaxation.healing_time=0.2",
         "relaxation.weakening_strain=0.01"], 8.0),
    "static 0.06, kinetic, 192 x 48": (["relaxation.static_yield_strain=0.06", KINETIC, "grid.cells=[192, 48]"], 8.0),
}


def static_yield(path, runs=None):
    """The shipped set's slump with a static and a dynamic yield (``STATIC_YIELD_SLUMPS``): flank angle and the
    kinetic energy left (all cells, and the grains in contact) against time, and the table of docs/piles.md,
    "A static and a dynamic yield" (about an hour on 2 cores).  ``runs``: the datasets by label, if computed."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(12, 4))
    print("| variant | cells, to [s] | flank over the last second [deg] | kinetic energy left at the end: all, "
          "deposit, grains in contact |")
    print("|---|---|---|---|")
    for i, (label, (over, end)) in enumerate(STATIC_YIELD_SLUMPS.items()):
        over = over + [f"time.end={end}", f"time.outputs={int(10 * end)}"]
        ds = runs[label] if runs is not None else run(dynamic_yield_set(), over)
        t = ds.time.values
        level = 0.5 * float(ds.attrs["critical_volume_fraction"])
        cell = float(ds.x[1] - ds.x[0]) * float(ds.y[1] - ds.y[0])
        angle = _flank_angles(ds, level)
        left = [repose.kinetic_energy_left(ds, level, cell, time=k) for k in range(len(t))]
        tail = angle[t >= t[-1] - 1.0 - 1e-9]
        last = left[-1]
        print(f"| {label} | {ds.sizes['x']} x {ds.sizes['y']}, {end:g} | {np.nanmin(tail):.1f}-{np.nanmax(tail):.1f} | "
              f"{last['kinetic_energy_last_relative']:.1e}, {last['kinetic_energy_last_deposit_relative']:.1e}, "
              f"{last['kinetic_energy_last_contact_relative']:.1e} |")
        style = "--" if "192" in label else "-"
        colour = f"C{i}"
        ax[0].plot(t, angle, style, color=colour, label=label)
        ax[1].semilogy(t[1:], [x["kinetic_energy_last_relative"] for x in left[1:]], style, color=colour, lw=0.8)
        ax[1].semilogy(t[1:], [x["kinetic_energy_last_contact_relative"] for x in left[1:]], ":", color=colour, lw=0.8)
    ax[0].set_ylim(25, 50)
    ax[1].axhline(1e-6, color="k", lw=0.8)
    _flank_figure(fig, ax, path, "flank angle [deg]", "kinetic energy left / peak (dotted: grains in contact)",
                  "slump of the shipped ballast set with a static and a dynamic yield", 7)


#: the shipped set's slump (``examples/repose_ballast_2d.toml``, static yield 0.06, kinetic flux) on three grids:
#: label -> (cells, end [s])
SHIPPED_GRIDS = {"96 x 24": ("96,24", 30.0), "144 x 36": ("144,36", 12.0), "192 x 48": ("192,48", 8.0)}


def shipped_set_grids(path, runs=None):
    """The shipped set's slump on three grids (``SHIPPED_GRIDS``): flank angle and the kinetic energy left (all
    cells, and the grains in contact) against time, and the table of docs/piles.md, "The shipped set with a
    static yield" (about 2 hours on 2 cores).  ``runs``: the datasets by label, if already computed."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(12, 4))
    print("| grid | to [s] | flank over 4-5, 7-8, 11-12, 20-30 s [deg] | top at the end [m] | grains' rms speed at "
          "the end [mm/s] | kinetic energy left at the end: all, deposit, grains in contact |")
    print("|---|---|---|---|---|---|")
    for i, (label, (cells, end)) in enumerate(SHIPPED_GRIDS.items()):
        ds, t, level, angle = _grid_run(ROOT / "examples" / "repose_ballast_2d.toml", runs, label, cells, end)
        cell = float(ds.x[1] - ds.x[0]) * float(ds.y[1] - ds.y[0])
        left = [repose.kinetic_energy_left(ds, level, cell, time=k) for k in range(len(t))]
        spans = []
        for a, b in ((4, 5), (7, 8), (11, 12), (20, 30)):
            x = angle[(t >= a - 1e-9) & (t <= b + 1e-9)]
            spans.append(f"{np.nanmin(x):.1f}-{np.nanmax(x):.1f}" if t[-1] >= b - 1e-9 else "-")
        _, h = repose.deposit(ds, 1, [0.0], level, time=-1)
        last = left[-1]
        speed = 1e3 * repose.grains_rms_speed(ds, level, -1)
        print(f"| {label} | {end:g} | {', '.join(spans)} | {h.max():.3f} | {speed:.1f} | "
              f"{last['kinetic_energy_last_relative']:.1e}, {last['kinetic_energy_last_deposit_relative']:.1e}, "
              f"{last['kinetic_energy_last_contact_relative']:.1e} |")
        colour = f"C{i}"
        ax[0].plot(t, angle, "-", color=colour, label=label)
        ax[1].semilogy(t[1:], [x["kinetic_energy_last_relative"] for x in left[1:]], "-", color=colour, lw=0.8,
                       label=label)
        ax[1].semilogy(t[1:], [x["kinetic_energy_last_contact_relative"] for x in left[1:]], ":", color=colour, lw=0.8)
    ax[0].set_ylim(30, 50)
    ax[1].axhline(1e-6, color="k", lw=0.8)
    _flank_figure(fig, ax, path, "flank angle [deg]", "kinetic energy left / peak (dotted: grains in contact)",
                  "slump of the shipped ballast set (static yield 0.06, kinetic flux) on three grids", 8)


#: the shipped set's slump with the loose surface cells' closures varied (docs/piles.md, "The loose surface
#: rows: memory and load"): label -> (overrides, end [s])
LOOSE_SURFACE_VARIANTS = {
    "as shipped": ([], 8.0),
    "loose_time 0.07 s": (["relaxation.loose_time=0.07"], 8.0),
    "loose_time 1 s": (["relaxation.loose_time=1.0"], 8.0),
    "loose_time 10 s": (["relaxation.loose_time=10.0"], 8.0),
    "loose_load column": (['relaxation.loose_load="column"'], 16.0),
}


def kinetic_energy_budget(ds, time=-1):
    """Where a deposit snapshot's kinetic energy is, as fractions of it: grains in contact, and loose cells
    (out of contact) with volume fraction above 0.3, between 1e-3 and 0.3, and below 1e-3 (dust)."""
    s = ds.isel(time=time)
    a, rho = s.volume_fraction.values, s.density.values
    ke = 0.5 * rho * sum(s[f"velocity_{c}"].values ** 2 for c in "xyz"[:a.ndim])
    contact = s.pressure.values > 0.0  # grains in contact, as in repose.kinetic_energy_left
    total = ke.sum()
    parts = {"contact": contact, "loose above 0.3": ~contact & (a > 0.3),
             "loose 1e-3 to 0.3": ~contact & (a <= 0.3) & (a > 1e-3), "dust below 1e-3": ~contact & (a <= 1e-3)}
    return {k: float(ke[m].sum() / total) for k, m in parts.items()}


def loose_surface(path, runs=None):
    """The shipped set's slump with the loose grains' memory (``relaxation.loose_time``) and the load of their
    friction (``relaxation.loose_load``) varied (``LOOSE_SURFACE_VARIANTS``; 96 x 24): flank angle and kinetic
    energy left against time, the table of docs/piles.md, "The loose surface rows: memory and load", and where
    the kinetic energy is at 8 s (about 40 minutes on 2 cores).  ``runs``: the datasets by label, if computed."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(12, 4))
    print("| variant | to [s] | flank over 4-5, 7-8 s, the last second [deg] | kinetic energy left at 8 s: all, "
          "deposit, grains in contact | at the end | share of the kinetic energy at 8 s: in contact, loose "
          "above 0.3, 1e-3 to 0.3, below 1e-3 |")
    print("|---|---|---|---|---|---|")
    for i, (label, (over, end)) in enumerate(LOOSE_SURFACE_VARIANTS.items()):
        ds, t, level, angle = _grid_run(ROOT / "examples" / "repose_ballast_2d.toml", runs, label, "96,24", end, over)
        cell = float(ds.x[1] - ds.x[0]) * float(ds.y[1] - ds.y[0])
        left = [repose.kinetic_energy_left(ds, level, cell, time=k) for k in range(len(t))]
        spans = [angle[(t >= a - 1e-9) & (t <= b + 1e-9)] for a, b in ((4, 5), (7, 8), (t[-1] - 1, t[-1]))]
        k8 = int(np.argmin(np.abs(t - 8.0)))
        share = kinetic_energy_budget(ds, k8)
        fmt = lambda x: (f"{x['kinetic_energy_last_relative']:.1e}, {x['kinetic_energy_last_deposit_relative']:.1e}, "  # noqa: E731
                         f"{x['kinetic_energy_last_contact_relative']:.1e}")
        print(f"| {label} | {end:g} | {', '.join(f'{np.nanmin(x):.1f}-{np.nanmax(x):.1f}' for x in spans)} | "
              f"{fmt(left[k8])} | {fmt(left[-1]) if k8 < len(t) - 1 else '-'} | "
              f"{', '.join(f'{v:.2f}' for v in share.values())} |")
        colour = f"C{i}"
        ax[0].plot(t, angle, "-", color=colour, label=label)
        ax[1].semilogy(t[1:], [x["kinetic_energy_last_relative"] for x in left[1:]], "-", color=colour, lw=0.8)
        ax[1].semilogy(t[1:], [x["kinetic_energy_last_contact_relative"] for x in left[1:]], ":", color=colour, lw=0.8)
    ax[0].set_ylim(25, 50)
    ax[1].axhline(1e-6, color="k", lw=0.8)
    _flank_figure(fig, ax, path, "flank angle [deg]", "kinetic energy left / peak (dotted: grains in contact)",
                  "shipped set's slump (96 x 24): memory of loose grains and the load of their friction", 8)


#: momentum drag times [s] of ``deposit_under_drag`` (0: none), applied for ``DRAG_UNTIL`` s
DRAG_TIMES = (0.0, 0.05, 0.005)
DRAG_UNTIL, DRAG_END = 2.0, 4.0


def deposit_under_drag(path, start=None, runs=None):
    """Is the shipped set's deposit a static state of the scheme?  Its slump's state at 8 s (the checkpoint of a
    run to 8 s written in ``start``, else computed) continued for ``DRAG_END`` s, with a momentum drag of decay
    time ``DRAG_TIMES`` (``[preparation]``) for the first ``DRAG_UNTIL`` s: the rms and largest speed of the
    grains in contact and the flank against time (docs/piles.md, "The loose surface rows: memory and load";
    about 25 minutes on 2 cores).  ``runs``: the continued datasets by drag time, if computed."""
    import matplotlib.pyplot as plt

    if runs is None:
        q8 = _slump_state_at_8s(start)
        runs = {tau: _continued(q8, [f"preparation.damping_time={tau}",
                                     f"preparation.until={DRAG_UNTIL if tau else 0.0}", f"time.end={DRAG_END}",
                                     f"time.outputs={int(10 * DRAG_END)}"]) for tau in DRAG_TIMES}
        deposit_from_rest(q8)
    fig, ax = plt.subplots(1, 2, figsize=(12, 4))
    print("| drag decay time [s] | grains in contact: rms speed over 0-2 s, 2-4 s [mm/s] | largest speed over 0-2 s, "
          "2-4 s [mm/s] | flank at 0, 2, 4 s [deg] | over 0-2 s, the share of their kinetic energy next to a loose "
          "cell, in each column's top cell in contact |")
    print("|---|---|---|---|---|")
    for i, (tau, ds) in enumerate(runs.items()):
        t = ds.time.values
        rms, top = 1e3 * np.array([repose.contact_speed(ds, k) for k in range(len(t))]).T
        angle = _flank_angles(ds, 0.5 * float(ds.attrs["critical_volume_fraction"]))
        early, late = t <= DRAG_UNTIL + 1e-9, t > DRAG_UNTIL + 1e-9
        at = [angle[int(np.argmin(np.abs(t - x)))] for x in (0.0, DRAG_UNTIL, DRAG_END)]
        near, column_top = _surface_share(ds, np.flatnonzero(early & (t > 0.0)))
        print(f"| {tau:g} | {np.sqrt(np.mean(rms[early] ** 2)):.2f}, {np.sqrt(np.mean(rms[late] ** 2)):.2f} | "
              f"{top[early].max():.1f}, {top[late].max():.1f} | {', '.join(f'{x:.1f}' for x in at)} | "
              f"{near:.2f}, {column_top:.2f} |")
        label = f"drag {tau:g} s to {DRAG_UNTIL:g} s" if tau else "no drag"
        ax[0].semilogy(t, rms, "-", color=f"C{i}", label=label)
        ax[0].semilogy(t, top, ":", color=f"C{i}", lw=0.8)
        ax[1].plot(t, angle, "-", color=f"C{i}", label=label)
    ax[0].axvline(DRAG_UNTIL, color="k", lw=0.8)
    ax[0].set_ylabel("speed of the grains in contact [mm/s] (dotted: largest)")
    ax[0].set_xlabel("time after 8 s of slump [s]")
    ax[0].legend(fontsize=8)
    ax[1].set_xlabel("time after 8 s of slump [s]")
    ax[1].set_ylabel("flank angle [deg]")
    ax[1].set_title("shipped set's deposit from 8 s, with and without a momentum drag", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


#: the static-state options of ``resting_weight``: label -> overrides of the shipped set
RESTING_VARIANTS = {
    "shipped ('shared')": [],
    "resting_weight 'cell'": ["numerics.resting_weight='cell'"],
    "resting_weight 'stack'": ["numerics.resting_weight='stack'"],
    "lateral_walls": ["numerics.lateral_walls=true"],
}
RESTING_DRAG, RESTING_DRAG_END = 0.005, 1.0


def resting_weight(path, start=None, runs=None):
    """A loose cell resting on grains in contact, and the floor row under a flank (docs/piles.md, "The weight of
    a loose cell on its support"): (left) ``repose.loose_cell_on_a_layer`` with each ``numerics.resting_weight``;
    (middle) the shipped slump's state at 8 s (the checkpoint in ``start``, else computed) continued for
    ``RESTING_DRAG_END`` s under a momentum drag of ``RESTING_DRAG`` s with each of ``RESTING_VARIANTS``: the rms
    speed of the grains in contact; (right) the slump run from the start with each (96 x 24, 8 s): the flank.
    Prints the tables (about 40 minutes on 2 cores).  ``runs``: ``{"pair": {mode: ds}, "drag": {label: ds},
    "slump": {label: ds}}``, any part given."""
    import matplotlib.pyplot as plt

    runs = dict(runs or {})
    case = ROOT / "examples" / "repose_ballast_2d.toml"
    with tempfile.TemporaryDirectory() as tmp:
        if "pair" not in runs:
            runs["pair"] = {m: repose.loose_cell_on_a_layer(case, [f"numerics.resting_weight='{m}'"])
                            for m in ("shared", "cell", "stack")}
        if "slump" not in runs:
            runs["slump"] = {}
            for label, over in RESTING_VARIANTS.items():
                out = Path(tmp) / f"slump{len(runs['slump'])}"
                runs["slump"][label] = run(case, over + ["time.end=8", "time.outputs=80"], output=out)
                if not over and start is None:
                    start = out
        if "drag" not in runs:
            q8 = _slump_state_at_8s(start)
            runs["drag"] = {label: _continued(q8, over + [
                f"preparation.damping_time={RESTING_DRAG}", f"preparation.until={RESTING_DRAG_END}",
                f"time.end={RESTING_DRAG_END}", f"time.outputs={int(10 * RESTING_DRAG_END)}"])
                for label, over in RESTING_VARIANTS.items()}
    fig, ax = plt.subplots(1, 3, figsize=(16, 4))
    print("| `numerics.resting_weight` | largest grain speed at 0.1, 0.2, 0.3, 0.5 s [m/s] | top cell's `-sigma_yy` "
          "against the weight above it (loose cells and its own half cell) [Pa] |")
    print("|---|---|---|")
    for i, (mode, ds) in enumerate(runs["pair"].items()):
        t = ds.time.values
        speed = np.hypot(ds.velocity_x.values, ds.velocity_y.values)
        top = [speed[k][ds.volume_fraction.values[k] > 0.3].max() for k in range(len(t))]
        last = ds.isel(time=-1)
        rho, dy = last.density.values[0], float(ds.y[1] - ds.y[0])
        at = [top[int(np.argmin(np.abs(t - x)))] for x in (0.1, 0.2, 0.3, 0.5)]
        print(f"| '{mode}' | {', '.join(f'{x:.2g}' for x in at)} | {-float(last.stress_yy[0, 7]):.2f} against "
              f"{9.81 * dy * (rho[8:].sum() + 0.5 * rho[7]):.2f} |")
        ax[0].semilogy(t[1:], top[1:], "o-", color=f"C{i}", label=f"resting_weight '{mode}'")
    ax[0].set_xlabel("time [s]")
    ax[0].set_ylabel("largest grain speed [m/s]")
    ax[0].set_title("a loose cell (0.5) put at rest on a layer, no drag", fontsize=9)
    ax[0].legend(fontsize=8)
    print()
    print(f"| variant | from the deposit at 8 s under a {RESTING_DRAG * 1e3:g} ms drag: grains in contact, rms speed "
          f"over 0-0.5, 0.5-1 s [mm/s] | largest [mm/s] | slump from the start: flank over 4-5, 7-8 s [deg] | "
          "kinetic energy left at 8 s: all, grains in contact |")
    print("|---|---|---|---|---|")
    for i, label in enumerate(RESTING_VARIANTS):
        ds = runs["drag"][label]
        t = ds.time.values
        rms, top = 1e3 * np.array([repose.contact_speed(ds, k) for k in range(len(t))]).T
        early, late = (t > 0) & (t <= 0.5 + 1e-9), t > 0.5 + 1e-9
        sl, ts, level, angle = _grid_run(case, runs["slump"], label, "96,24", 8.0)
        cell = float(sl.x[1] - sl.x[0]) * float(sl.y[1] - sl.y[0])
        left = repose.kinetic_energy_left(sl, level, cell)
        spans = [angle[(ts >= a - 1e-9) & (ts <= b + 1e-9)] for a, b in ((4, 5), (7, 8))]
        print(f"| {label} | {np.sqrt(np.mean(rms[early] ** 2)):.2f}, {np.sqrt(np.mean(rms[late] ** 2)):.2f} | "
              f"{top[t > 0].max():.1f} | {', '.join(f'{np.nanmin(x):.1f}-{np.nanmax(x):.1f}' for x in spans)} | "
              f"{left['kinetic_energy_last_relative']:.1e}, {left['kinetic_energy_last_contact_relative']:.1e} |")
        ax[1].semilogy(t[1:], rms[1:], "-", color=f"C{i}", label=label)
        ax[2].plot(ts, angle, "-", color=f"C{i}", label=label)
    ax[1].set_xlabel("time after 8 s of slump [s]")
    ax[1].set_ylabel("rms speed of the grains in contact [mm/s]")
    ax[1].set_title(f"the shipped deposit under a {RESTING_DRAG * 1e3:g} ms drag", fontsize=9)
    ax[1].legend(fontsize=8)
    ax[2].set_ylim(25, 55)
    ax[2].set_title("the slump from the start (96 x 24)", fontsize=9)
    _save_with_flank_panel(fig, ax[2], path, 8)


def surface_flips(start=None, end=0.5):
    """Which cells of the shipped deposit change between contact and loose, and why: its slump's state at 8 s (the
    checkpoint in ``start``, else computed) continued for ``end`` s under the 5 ms drag with 400 snapshots a
    second; for the cells above 0.5 that lose or regain contact between two snapshots, the change of their volume
    fraction and contact threshold, and their volume fraction and shear strain before (printed; docs/piles.md,
    "The weight of a loose cell on its support")."""
    ds = _continued(_slump_state_at_8s(start), [f"preparation.damping_time={RESTING_DRAG}", f"preparation.until={end}", f"time.end={end}",
                         f"time.outputs={int(400 * end)}"])
    a, th, g = ds.volume_fraction.values, ds.contact_threshold.values, ds.shear_strain.values
    c = ds.pressure.values > 0.0
    for loses, label in ((True, "to loose"), (False, "to contact")):
        rows = []
        for k in range(1, len(ds.time)):
            m = ((c[k - 1] & ~c[k]) if loses else (~c[k - 1] & c[k])) & (a[k] > 0.5)
            rows += [(a[k][m] - a[k - 1][m]), (th[k][m] - th[k - 1][m]), a[k - 1][m], g[k - 1][m], g[k][m]]
        da, dth, a0, g0, g1 = (np.concatenate(rows[i::5]) for i in range(5))
        print(f"{label}: {len(da)} in {end:g} s; median change of the volume fraction {np.median(da):.1e}, of the "
              f"threshold {np.median(dth):.1e} (the threshold moved more in {np.mean(np.abs(dth) > np.abs(da)):.0%}); "
              f"before: volume fraction {np.median(a0):.4f}, shear strain {np.median(g0):.3f}; after: {np.median(g1):.3f}")


#: the drags of ``drag_limit``: label -> overrides of the shipped set (decay time of the momentum drag, options)
DRAG_LIMIT_VARIANTS = {
    "5 ms": ["preparation.damping_time=0.005"],
    "0.5 ms": ["preparation.damping_time=0.0005"],
    "0.05 ms": ["preparation.damping_time=0.00005"],
    "0.05 ms, lateral_balance, 'stack'": ["preparation.damping_time=0.00005", "numerics.lateral_balance=true",
                                          "numerics.resting_weight='stack'"],
    "0.05 ms, lateral_balance, 'stack', lateral_walls": [
        "preparation.damping_time=0.00005", "numerics.lateral_balance=true", "numerics.resting_weight='stack'",
        "numerics.lateral_walls=true"],
}


def drag_limit(path, start=None, runs=None, end=1.0):
    """Is there a static state of the scheme near the shipped deposit?  Its slump's state at 8 s (the run to 8 s
    written in ``start``, else computed) continued for ``end`` s under momentum drags down to a decay time below the
    time step (``DRAG_LIMIT_VARIANTS``), where each step's velocity is the acceleration of that step: per drag the
    rms and largest speed of the grains in contact, the cells in contact, the cells flowing (rest fraction below
    1), the kinetic energy against the slump's peak, and the unbalanced force at 0, 0.1 s and ``end``
    (``_imbalance``), printed, and the speeds against time; then the control, ``layer_under_drag``
    (docs/piles.md, "The deposit under a drag shorter than a time step"; about 15 minutes on 2 cores).
    ``runs``: the continued datasets by label, if computed."""
    import matplotlib.pyplot as plt

    with tempfile.TemporaryDirectory() as tmp:
        if start is None:
            start = Path(tmp) / "slump"
            run(ROOT / "examples" / "repose_ballast_2d.toml", ["time.end=8", "time.outputs=80"], output=start)
        q8 = np.load(Path(start) / "repose_ballast_2d.checkpoint.npz")["q"]
        slump_ds = xr.open_dataset(Path(start) / "repose_ballast_2d.nc")
        peak = float(_kinetic_energy(slump_ds).max())
        slump_ds.close()
    if runs is None:
        runs = {label: _continued(q8, over + [f"preparation.until={end}", f"time.end={end}",
                                              f"time.outputs={int(10 * end)}"])
                for label, over in DRAG_LIMIT_VARIANTS.items()}
    print("| drag decay time, options | grains in contact: rms speed over 0-0.5, 0.5-1 s [mm/s] | largest [mm/s] | "
          "cells in contact at 0 s, fewest after, at 1 s | cells flowing, in all snapshots | kinetic energy over "
          "0.1-1 s, of the slump's peak | unbalanced force at 0, 0.1, 1 s, median over g: next to a loose cell; "
          "other cells in contact |")
    print("|---|---|---|---|---|---|---|")
    fig, ax = plt.subplots(figsize=(7, 4))
    for i, (label, ds) in enumerate(runs.items()):
        t = ds.time.values
        rms, top = 1e3 * np.array([repose.contact_speed(ds, k) for k in range(len(t))]).T
        early, late = (t > 0) & (t <= 0.5 * end + 1e-9), t > 0.5 * end + 1e-9
        contact = (ds.pressure.values > 0.0).sum(axis=(1, 2))
        flowing = int(((ds.rest_fraction.values < 1.0) & (ds.pressure.values > 0.0)).sum())
        ke = _kinetic_energy(ds)[t > 0] / peak
        over = [o for o in DRAG_LIMIT_VARIANTS[label] if not o.startswith("preparation.")]
        eq = Simulation.from_case(ROOT / "examples" / "repose_ballast_2d.toml", over).eq
        force = [_imbalance(repose.conserved_state(eq, ds.isel(time=k)), over)
                 for k in (0, int(np.argmin(np.abs(t - 0.1))), -1)]
        print(f"| {label} | {np.sqrt(np.mean(rms[early] ** 2)):.3f}, {np.sqrt(np.mean(rms[late] ** 2)):.3f} | "
              f"{top[t > 0].max():.2f} | {contact[0]}, {contact[1:].min()}, {contact[-1]} | {flowing} | "
              f"{ke.min():.1e}-{ke.max():.1e} | {', '.join(f'{a:.3f}' for a, _ in force)}; "
              f"{', '.join(f'{b:.4f}' for _, b in force)} |")
        ax.semilogy(t[1:], rms[1:], "-", color=f"C{i}", label=label)
        ax.semilogy(t[1:], top[1:], ":", color=f"C{i}", lw=0.8)
    ax.set_xlabel("time after 8 s of slump [s]")
    ax.set_ylabel("grains in contact: rms speed [mm/s] (dotted: largest)")
    ax.set_title("the shipped deposit under drags down to below the time step", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    layer_under_drag()
    return runs


def _imbalance(q, over, case_over=(), split=True):
    """The unbalanced force of the state ``q`` of ``repose_ballast_2d`` with ``case_over`` and ``over``
    (``repose.unbalanced_force``): the median over g of the cells in contact next to a loose cell and of the
    others (``split``), or of the cells in contact below each column's top cell in contact and of those top
    cells."""
    snap, acc = repose.unbalanced_force(ROOT / "examples" / "repose_ballast_2d.toml", q, list(case_over) + list(over))
    contact, surface = repose.surface_contact(snap)
    if not split:
        top = repose.column_tops(contact)
        return float(np.median(acc[contact & ~top])), float(np.median(acc[top]))
    return float(np.median(acc[surface])), float(np.median(acc[contact & ~surface]))


#: the control of ``drag_limit``: a flat layer of the shipped set, periodic along x (16 x 24 cells)
LAYER_UNDER_DRAG = ["grid.cells=[16,24]", "grid.upper=[0.2,0.3]", "boundary.x_lower='periodic'",
                    "boundary.x_upper='periodic'", "initial={type='body', shape='layer', height=0.2}"]


def layer_under_drag(noise=1e-3, end=0.5):
    """The control of ``drag_limit``: the flat layer ``LAYER_UNDER_DRAG`` at its equilibrium, its density (with
    its distortion's volume and its grains at rest) multiplied by ``1 + noise N(0, 1)`` in the grains, then run
    for ``end`` s under the drag of 0.05 ms: the unbalanced force of the cells in contact below the top row and
    of the top row (``_imbalance``), printed every 0.1 s."""
    q0, q = repose.layer_with_density_noise(ROOT / "examples" / "repose_ballast_2d.toml", LAYER_UNDER_DRAG, noise)
    print(f"flat layer at equilibrium, unbalanced force below the top row, top row (median over g): "
          f"{', '.join(f'{x:.1e}' for x in _imbalance(q0, [], LAYER_UNDER_DRAG, split=False))}")
    ds, eq = repose.run_from(ROOT / "examples" / "repose_ballast_2d.toml", q, LAYER_UNDER_DRAG + [
        "preparation.damping_time=0.00005", f"preparation.until={end}", f"time.end={end}",
        f"time.outputs={int(10 * end)}", "time.stop_kinetic_energy=1e-30"])
    for k in range(len(ds.time)):
        snap = ds.isel(time=k)
        below, top = _imbalance(q if k == 0 else repose.conserved_state(eq, snap), [], LAYER_UNDER_DRAG,
                                split=False)
        print(f"with density noise {noise:g}, {float(snap.time):.1f} s under the 0.05 ms drag: {below:.1e}, {top:.1e}")


def slope_and_heap_under_drag(angle=30.0, heap_cells=None):
    """The same material, options and angle with a flat surface and with a staircase one: the infinite slope of
    ``angle`` degrees (``slope.inclined_simulation``: 4 x 24 cells, 0.2 m deep, the shipped set with
    ``lateral_balance``, with and without ``numerics.resting_weight = "stack"``), prepared for 1.5 s under a 5 ms
    drag, and the heap of ``angle`` degrees (96 x 24, with ``lateral_balance``, ``"stack"`` and
    ``lateral_walls``) run for 3 s; each then continued for 0.5 s under the 0.05 ms drag, its unbalanced force
    printed every 0.1 s (docs/piles.md, "The deposit under a drag shorter than a time step"; about 5 minutes).
    ``heap_cells``: the heap's grid instead, ``"192,48"`` for the finer one of the docs (10 minutes more)."""
    from hertzflow.analysis import slope as slope_analysis

    case = ROOT / "examples" / "repose_ballast_2d.toml"
    frozen = ["preparation.damping_time=0.00005", "preparation.until=0.5", "time.end=0.5", "time.outputs=5",
              "time.stop_kinetic_energy=1e-30"]

    def build(c, over):
        return slope_analysis.inclined_simulation(c, angle, over, cells=24, height=0.2, depth=0.3, width=0.05)

    for stack in ([], ["numerics.resting_weight='stack'"]):
        over = ["numerics.lateral_balance=true", "time.stop_kinetic_energy=1e-30"] + stack
        sim = build(case, over + ["preparation.damping_time=0.005", "preparation.until=1.5", "time.end=1.5",
                                  "time.outputs=3"])
        q = repose.conserved_state(sim.eq, sim.run().isel(time=-1))
        ds, eq = repose.run_from(case, q, over + frozen, build)
        for k in range(len(ds.time)):
            snap, acc = repose.unbalanced_force(case, repose.conserved_state(eq, ds.isel(time=k)), over, build=build)
            contact = snap.pressure.values > 0.0
            top = repose.column_tops(contact)
            ratio = -float(snap.stress_xy.values[0, 5] / snap.stress_yy.values[0, 5])
            mode = stack[0].split('=')[1] if stack else "'shared'"
            print(f"{angle:g} degree slope, resting_weight {mode}, {float(ds.time[k]):.1f} s under the 0.05 ms drag: "
                  f"unbalanced force below the top row {np.median(acc[contact & ~top]):.1e} g, top row "
                  f"{np.median(acc[top]):.1e} g; tau/sigma_yy at row 5 {ratio:.6f} (tan {np.tan(np.radians(angle)):.6f})")
    options = ["numerics.lateral_balance=true", "numerics.resting_weight='stack'", "numerics.lateral_walls=true"]
    heap = ['initial.shape="heap"', f"initial.angle={angle}", "initial.height=0.2"] + options
    heap += [f"grid.cells=[{heap_cells}]"] if heap_cells else []
    with tempfile.TemporaryDirectory() as tmp:
        run(case, heap + ["time.end=3", "time.outputs=6"], output=tmp)
        q = np.load(Path(tmp) / "repose_ballast_2d.checkpoint.npz")["q"]
    snap, acc = repose.unbalanced_force(case, q, heap)
    _surface_classes(snap, acc, f"{angle:g} degree heap at 3 s")
    ds, eq = repose.run_from(case, q, heap + frozen)
    for k in range(len(ds.time)):
        print(f"{angle:g} degree heap at 3 s, {float(ds.time[k]):.1f} s under the 0.05 ms drag: unbalanced force "
              f"next to a loose cell, other cells in contact (median over g): "
              f"{', '.join(f'{x:.4f}' for x in _imbalance(repose.conserved_state(eq, ds.isel(time=k)), heap))}")


STATIC_BAND_HEAPS = {  # label: (angle, overrides, end): the heaps of docs/piles.md, "A dead band of the face velocity"
    "30 degrees, no band": (30.0, [], 10.0),
    "30 degrees, static_band 0.5": (30.0, ["numerics.static_band=0.5"], 10.0),
    "50 degrees, static_band 0.5": (50.0, ["numerics.static_band=0.5"], 20.0),
}


def static_band(path, heaps=None):
    """Heaps of the shipped set (96 x 24, with ``"stack"`` and ``lateral_walls``) with and without the dead band of
    the face velocity (``STATIC_BAND_HEAPS``): per heap the rms speed of the grains in contact at 1, 3 and the end,
    their kinetic energy, that of the loose cells and that of the dust against the run's peak at the end, the
    fastest near-vacuum cell and the flank, printed; the speeds and the flanks against time drawn (docs/piles.md,
    "A dead band of the face velocity"; about 12 minutes on 2 cores).  ``heaps``: the datasets by label, if
    computed.  Returns them."""
    import matplotlib.pyplot as plt

    case = ROOT / "examples" / "repose_ballast_2d.toml"
    options = ["numerics.resting_weight='stack'", "numerics.lateral_walls=true", "time.stop_kinetic_energy=1e-30"]
    if heaps is None:
        heaps = {}
        for label, (angle, over, end) in STATIC_BAND_HEAPS.items():
            heap = ['initial.shape="heap"', f"initial.angle={angle}", "initial.height=0.2"] + options + over
            heaps[label] = run(case, heap + [f"time.end={end}", f"time.outputs={int(2 * end)}"])
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4))
    for i, (label, ds) in enumerate(heaps.items()):
        t = ds.time.values
        rms = 1e3 * np.array([repose.contact_speed(ds, k)[0] for k in range(len(t))])
        flank = np.array([repose.angle_of_repose(*repose.deposit(ds, 1, [0.0], 0.3, time=k)).angle
                          for k in range(len(t))])
        last = ds.isel(time=-1)
        alpha, contact = last.volume_fraction.values, last.pressure.values > 0.0
        ke = 0.5 * last.density.values * (last.velocity_x.values ** 2 + last.velocity_y.values ** 2)
        cell = float(ds.x[1] - ds.x[0]) * float(ds.y[1] - ds.y[0])
        peak = float(ds.attrs["kinetic_energy_peak"])  # over every step, not the snapshots
        shares = [ke[m].sum() * cell / peak for m in (contact, ~contact & (alpha >= 1e-3), ~contact & (alpha < 1e-3))]
        near_vacuum = np.hypot(ds.velocity_x, ds.velocity_y).where(ds.volume_fraction < 1e-3).max(("x", "y")).values
        at = [int(np.argmin(np.abs(t - x))) for x in (1.0, 3.0)]
        print(f"{label}: rms speed of the grains in contact at 1, 3, {t[-1]:g} s: "
              f"{', '.join(f'{rms[k]:.4f}' for k in at + [-1])} mm/s; kinetic energy at the end, of the peak: in "
              f"contact {shares[0]:.1e}, loose {shares[1]:.1e}, dust {shares[2]:.1e}; fastest near-vacuum cell "
              f"{np.nanmax(near_vacuum):.2f} m/s (at {t[int(np.nanargmax(near_vacuum))]:g} s); flank "
              f"{', '.join(f'{t[k]:g} s {flank[k]:.2f}' for k in range(1, len(t), 2))} degrees")
        ax.semilogy(t[1:], rms[1:], color=f"C{i}", label=label)
        bx.plot(t[1:], flank[1:], color=f"C{i}", label=label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("grains in contact: rms speed [mm/s]")
    bx.set_xlabel("time [s]")
    bx.set_ylabel("flank [degrees]")
    ax.set_title("heaps of the shipped set, 96 x 24, 'stack', lateral_walls", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return heaps


def _surface_classes(snap, acc, label):
    """Print, for the cells in contact of a 2D deposit snapshot with its pile axis on a wall at x = 0: those with
    a free face along x only, along y (above) only, both (staircase corners), and none (the bulk), their number,
    median unbalanced force ``acc`` over g, stress ratio ``q/p`` and pressure."""
    c = snap.pressure.values > 0.0
    pad = np.pad(c, 1, constant_values=False)
    free_x = c & (~pad[2:, 1:-1] | ~pad[:-2, 1:-1])
    free_x[0] = c[0] & ~c[1]  # x = 0 is the symmetry wall, not a free face
    free_y = c & ~pad[1:-1, 2:]
    sxx, syy, sxy = snap.stress_xx.values, snap.stress_yy.values, snap.stress_xy.values
    p = -0.5 * (sxx + syy)
    ratio = np.hypot(0.5 * (sxx - syy), sxy) / np.where(p > 0.0, p, np.inf)
    for name, m in (("free along x only", free_x & ~free_y), ("free above only", free_y & ~free_x),
                    ("corners", free_x & free_y), ("bulk", c & ~free_x & ~free_y)):
        if m.any():
            print(f"{label}, {name} ({m.sum()}): unbalanced force {np.median(acc[m]):.4f} g, q/p {np.median(ratio[m]):.3f},"
                  f" pressure {np.median(p[m]):.0f} Pa (medians)")


def _kinetic_energy(ds):
    """The kinetic energy per unit depth [J/m] of every snapshot of a 2D dataset (the cell area left out: a ratio
    of two of these is what is used)."""
    return (0.5 * ds.density * (ds.velocity_x ** 2 + ds.velocity_y ** 2)).sum(("x", "y")).values


def _slump_state_at_8s(start=None):
    """The conserved state of the shipped slump at 8 s: the checkpoint of a run to 8 s written in ``start``, else
    computed (about 7 minutes on 2 cores)."""
    with tempfile.TemporaryDirectory() as tmp:
        if start is None:
            start = Path(tmp) / "slump"
            run(ROOT / "examples" / "repose_ballast_2d.toml", ["time.end=8", "time.outputs=80"], output=start)
        return np.load(Path(start) / "repose_ballast_2d.checkpoint.npz")["q"]


def _continued(q, over):
    """``examples/repose_ballast_2d.toml`` with the overrides ``over`` (and no settling stop), started from the
    state ``q`` instead of its initial state: its dataset."""
    return repose.run_from(ROOT / "examples" / "repose_ballast_2d.toml", q, over + ["time.stop_kinetic_energy=1e-30"])[0]


def _surface_share(ds, times):
    """Over the snapshots ``times``: the shares of the kinetic energy of the grains in contact that are in cells
    next to a loose cell (``repose.surface_contact``) and in the top cell in contact of each column."""
    total = near = column_top = 0.0
    for k in times:
        s = ds.isel(time=int(k))
        contact, surface = repose.surface_contact(s)
        ke = 0.5 * s.density.values * (s.velocity_x.values ** 2 + s.velocity_y.values ** 2)
        rows = np.arange(contact.shape[1])
        top = contact & (rows[None, :] == np.where(contact, rows[None, :], -1).max(axis=1, keepdims=True))
        total, near, column_top = total + ke[contact].sum(), near + ke[surface].sum(), column_top + ke[top].sum()
    return near / total, column_top / total


def deposit_from_rest(q8, end=1e-3):
    """The shipped slump's state ``q8`` with its velocities set to zero, run for ``end`` s: the acceleration
    over g of the cells in contact next to a loose cell and of the other cells in contact (median, 90th
    percentile, largest), printed (docs/piles.md, "The loose surface rows: memory and load")."""
    s, acc = repose.unbalanced_force(ROOT / "examples" / "repose_ballast_2d.toml", q8, step=end)
    contact, surface = repose.surface_contact(s)
    for label, m in (("next to a loose cell", surface), ("other", contact & ~surface)):
        print(f"from rest, {end:g} s ({s.attrs['steps']} steps): cells in contact {label} ({m.sum()}): |a|/g median "
              f"{np.median(acc[m]):.3f}, 90 % {np.percentile(acc[m], 90):.3f}, largest {acc[m].max():.3f}")


COLLAPSE_SHIPPED_GRIDS = {"48 x 20": ("48,20", 6.0), "96 x 40": ("96,40", 8.0), "192 x 80": ("192,80", 5.0)}


def shipped_set_on_the_column(shipped=None):
    """The case of ``column_collapse_ballast_2d`` (the tall column, a = 2) with the material, relaxation and
    faces of the ballast set ``shipped`` (a case dict; by default the set of 2026-12-24, ``dynamic_yield_set``,
    with which the figure of docs/piles.md, "The shipped set on the tall collapse", was made)."""
    import tomllib

    column = tomllib.loads((ROOT / "examples" / "column_collapse_ballast_2d.toml").read_text())
    shipped = dynamic_yield_set() if shipped is None else shipped
    for section in ("material", "relaxation", "numerics"):
        column[section] = shipped[section]
    return column


def collapse_shipped_set(path, runs=None):
    """The tall column with the shipped ballast set and its faces (``shipped_set_on_the_column``) on three
    grids: flank angle against time, and the deposit's surface at the end with the column (docs/piles.md,
    "The shipped set on the tall collapse"; about 40 minutes on 2 cores).  ``runs``: the datasets by the
    labels of ``COLLAPSE_SHIPPED_GRIDS``, if already computed."""
    import matplotlib.pyplot as plt

    case = shipped_set_on_the_column()
    fig, ax = plt.subplots(1, 2, figsize=(12, 4))
    print("| grid | to [s] | flank over each second from 2 s [deg] | top / foot at the end [m] "
          "| KE left / peak: all cells, deposit |")
    print("|---|---|---|---|---|")
    for label, (cells, end) in COLLAPSE_SHIPPED_GRIDS.items():
        ds, t, level, angle = _grid_run(case, runs, label, cells, end)
        spans = []
        for a in range(2, int(round(t[-1]))):
            x = angle[(t >= a - 1e-9) & (t <= a + 1 + 1e-9)]
            spans.append(f"{np.nanmin(x):.1f}-{np.nanmax(x):.1f}")
        r, h = repose.deposit(ds, 1, [0.0], level, time=-1)
        order = np.argsort(r)
        cell = float(ds.y.values[1] - ds.y.values[0])
        left = repose.kinetic_energy_left(ds, level, cell * float(ds.x.values[1] - ds.x.values[0]))
        print(f"| {label} | {t[-1]:g} | {', '.join(spans)} | {h.max():.3f} / {r[h > 0.5 * cell].max():.3f} "
              f"| {left['kinetic_energy_last_relative']:.1e}, {left['kinetic_energy_last_deposit_relative']:.1e} |")
        ax[0].plot(t, angle, "-", label=label)
        ax[1].plot(r[order], h[order], "-", label=f"{label}, t = {t[-1]:g} s")
    r0, h0 = repose.deposit(ds, 1, [0.0], level, time=0)
    order = np.argsort(r0)
    ax[1].plot(r0[order], h0[order], "k:", label="the column at t = 0")
    ax[1].set_aspect("equal")
    ax[1].set_xlabel("x [m]")
    ax[1].set_ylabel("surface height [m]")
    ax[1].legend(fontsize=8)
    ax[0].set_ylim(25, 60)
    fig.suptitle("Tall column (a = 2) of the shipped ballast set: flank angle (left) and deposit (right)", fontsize=10)
    _save_with_flank_panel(fig, ax[0], path, 8)


def heaps_on_slump_faces(path, runs=None, slump_angle=None):
    """Heaps of the ballast set at 25 and 50 degrees with the slump's faces and options
    (``examples/slump_ballast_2d.toml``, 96 x 24): flank angle and the grains' rms speed against time, with
    the slump's final flank (docs/piles.md, "Heaps below and above the slump's angle"; about 7 minutes
    here).  ``runs``: datasets by heap angle; ``slump_angle``: the block's final flank, if known."""
    import matplotlib.pyplot as plt

    case = ROOT / "examples" / "slump_ballast_2d.toml"
    if slump_angle is None:
        slump_angle = run(case).attrs["angle_of_repose"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for angle, end in ((25.0, 5.0), (50.0, 20.0)):
        ds = runs[angle] if runs is not None else run(case, ['initial.shape="heap"', f"initial.angle={angle}",
                                                             "initial.height=0.2", f"time.end={end}",
                                                             f"time.outputs={int(10 * end)}"])
        t = ds.time.values
        level = 0.5 * float(ds.attrs["critical_volume_fraction"])
        flank = _flank_angles(ds, level)
        rms = [1e3 * repose.grains_rms_speed(ds, level, k) for k in range(len(t))]
        ax[0].plot(t, flank, "-", label=f"{angle:.0f} degree heap")
        ax[1].semilogy(t[1:], rms[1:], "-", label=f"{angle:.0f} degree heap")
    ax[0].axhline(slump_angle, color="k", ls=":", label=f"the slump's final flank ({slump_angle:.1f} deg)")
    ax[0].set_ylabel("flank angle [deg]")
    ax[1].set_ylabel("rms speed of the grains in contact [mm/s]")
    for a in ax:
        a.set_xlabel("time [s]")
        a.legend(fontsize=8)
    fig.suptitle("Heaps of the ballast set on the slump's faces (96 x 24): below its angle they stand, above they "
                 "creep down to it", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _grid_run(case, runs, label, cells, end, over=()):
    """One run of a study: ``runs[label]`` if given, else ``case`` with the overrides ``over`` run to ``end`` on
    ``cells`` (10 snapshots a second); with its times, free-surface level and flank angles."""
    ds = runs[label] if runs is not None else run(case, [*over, f"grid.cells=[{cells}]", f"time.end={end}",
                                                         f"time.outputs={int(10 * end)}"])
    level = 0.5 * float(ds.attrs["critical_volume_fraction"])
    return ds, ds.time.values, level, _flank_angles(ds, level)


def _flank_angles(ds, level):
    """The fitted flank angle [deg] of every snapshot of a 2D deposit (pile axis at x = 0, surface at ``level``)."""
    return np.array([repose.angle_of_repose(*repose.deposit(ds, 1, [0.0], level, time=k)).angle
                     for k in range(len(ds.time))])


def _save_with_flank_panel(fig, ax, path, legend):
    """Finish a figure's flank-angle-against-time panel ``ax`` (with the ballast range) and save the figure."""
    import matplotlib.pyplot as plt

    ax.axhspan(35, 45, color="0.9", label="railway ballast, 35-45 deg")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("flank angle [deg]")
    ax.legend(fontsize=legend)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _flank_figure(fig, ax, path, left, right, title, legend):
    """Finish and save a (flank angle, second quantity) against time figure, with the ballast range."""
    import matplotlib.pyplot as plt

    ax[0].axhspan(35, 45, color="0.9", label="railway ballast, 35-45 deg")
    for a in ax:
        a.set_xlabel("time [s]")
    ax[0].set_ylabel(left)
    ax[0].legend(fontsize=legend)
    ax[1].set_ylabel(right)
    ax[1].set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


#: materials of the heaps of ``heaps_first_order``: threshold drop and the matching loose friction
HEAP_MATERIALS = {
    "direct shear 39.5 deg (the ballast set)": ["material.threshold_drop=0.045", "relaxation.loose_friction=0.824"],
    "direct shear 44.5 deg": ["material.threshold_drop=0.05", "relaxation.loose_friction=0.984"],
}
HEAP_FIRST_ORDER_RUNS = {  # label: (material, heap angle [deg], end [s], cells)
    "44.5: 30 deg heap": ("direct shear 44.5 deg", 30.0, 4.0, "48,16"),
    "44.5: 38 deg heap": ("direct shear 44.5 deg", 38.0, 10.0, "48,16"),
    "44.5: 38 deg heap (fine)": ("direct shear 44.5 deg", 38.0, 4.0, "96,32"),
    "44.5: 44 deg heap": ("direct shear 44.5 deg", 44.0, 6.0, "48,16"),
    "44.5: 55 deg heap": ("direct shear 44.5 deg", 55.0, 10.0, "48,16"),
    "39.5: 30 deg heap": ("direct shear 39.5 deg (the ballast set)", 30.0, 10.0, "48,16"),
    "39.5: 38 deg heap": ("direct shear 39.5 deg (the ballast set)", 38.0, 10.0, "48,16"),
    "39.5: 50 deg heap": ("direct shear 39.5 deg (the ballast set)", 50.0, 10.0, "48,16"),
    "39.5: 50 deg heap (fine)": ("direct shear 39.5 deg (the ballast set)", 50.0, 10.0, "96,32"),
}


def heaps_first_order(path, runs=None):
    """Heaps built stress-free and loaded by the gravity ramp (``HEAP_RAMP_VARIANT``) of the ballast
    materials, on well-balanced first-order acoustic faces with ``surface_distortion = "contact"`` and
    ``relaxation.loose_grains``: flank angle (``repose.angle_of_repose`` of the ``alpha_c0/2`` contour)
    and the grains' rms speed against time, for heaps below and above the material's direct-shear angle
    (docs/piles.md; about 40 minutes on 2 cores).  ``runs``: the datasets of ``HEAP_FIRST_ORDER_RUNS``
    by label, if already computed."""
    import matplotlib.pyplot as plt

    case, variant = _heap_ramp_case()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    print("| heap | flank at 0 / 1 / 4 / end [deg] | end [s] | apex drop [m] | surface moved over the last "
          "second [cells] | grains' rms speed at the end [mm/s] | median bulk q/p at 1 s / end |")
    print("|---|---|---|---|---|---|---|")
    for label, (material, angle, end, cells) in HEAP_FIRST_ORDER_RUNS.items():
        if runs is not None:
            ds = runs[label]
        else:
            ds = run(case, variant + COLLAPSE_FIRST_ORDER + HEAP_MATERIALS[material] + [
                f"initial.angle={angle}", f"grid.cells=[{cells}]", f"time.end={end}", f"time.outputs={int(2 * end)}"])
        t = ds.time.values
        level = 0.5 * float(ds.attrs["critical_volume_fraction"])
        dy = float(ds.y[1] - ds.y[0])
        prof = [repose.deposit(ds, 1, [0.0], level, time=k) for k in range(len(t))]
        flank = np.array([repose.angle_of_repose(r, h).angle for r, h in prof])
        speed = [repose.grains_rms_speed(ds, level, k) for k in range(len(t))]
        last = int(np.argmin(np.abs(t - (t[-1] - 1.0))))
        moved = np.max(np.abs(prof[-1][1] - prof[last][1])) / dy
        at = [flank[int(np.argmin(np.abs(t - x)))] for x in (0.0, 1.0, 4.0)] + [flank[-1]]
        states = [heap_stress_state(ds, k) for k in (int(np.argmin(np.abs(t - 1.0))), len(t) - 1)]
        ratio = " / ".join(f"{np.median(st['ratio'][st['bulk']]):.2f}" for st in states)
        print(f"| {label}, {cells.replace(',', ' x ')} | " + " / ".join(f"{a:.1f}" for a in at)
              + f" | {t[-1]:.0f} | {prof[0][1].max() - prof[-1][1].max():.3f} | {moved:.2f} | {1e3 * speed[-1]:.1f} "
              + f"| {ratio} |")
        line = ax[0].plot(t, flank, "-" if cells == "48,16" else "--", label=f"{label}, {cells.replace(',', ' x ')}")
        ax[1].semilogy(t[1:], 1e3 * np.array(speed[1:]), line[0].get_linestyle(), color=line[0].get_color())
    for a in (39.5, 44.5):
        ax[0].axhline(a, color="k", ls=":", lw=0.8)
    _flank_figure(fig, ax, path, "flank angle [deg] (dotted: direct-shear angles)",
                  "grains' rms speed [mm/s] (alpha > alpha_c0/2)", "heaps on first-order balanced faces, gravity ramp", 6)


#: the ballast bed before 2026-12-18: no classical shear term (shear modulus 13 p), Rusanov, loose grains
#: keeping their distortion
#: (to 0.125 s, past the first pulse of sleeper 6: since the loaded ghosts sit at the face's potential,
#: 2026-12-18, this bed's rattling surface stops non-physically at 0.128 s, beside sleeper 1)
BALLAST_BEFORE = ["material.shear_modulus=0", 'numerics.flux="rusanov"', 'numerics.surface_distortion="donor"',
                  "relaxation.loose_grains=false", "time.end=0.125", "time.outputs=25"]
#: the small 3D piece of docs/ballast.md: 2 m x 0.4 m x 0.6 m, two sleepers 0.4 m long, 5 cm cells, 15 ms
BALLAST_3D_SMALL = {"grid.upper": [2.0, 0.4, 0.6], "grid.cells": [40, 8, 12], "time.end": 0.015, "time.outputs": 3,
                    "boundary.y_upper.number": 2, "boundary.y_upper.extent": [0.1, 0.5], "boundary.y_upper.start": 0.0,
                    "output.probes": [{"name": "s1_d11", "position": [0.6, 0.2875, 0.3]},
                                      {"name": "s1_d21", "position": [0.6, 0.1875, 0.3]},
                                      {"name": "s1_d34", "position": [0.6, 0.0625, 0.3]}]}


def ballast_tracks(path):
    """docs/ballast.md: the 2D track at its case-file resolution (its figures copied), the same bed as
    before 2026-12-18 (``BALLAST_BEFORE``), the first-pulse vertical stress against depth of both with
    the linear elastic references (figure ``path``), and the small 3D piece (its maximum-pressure map
    copied as ``ballast_track_3d_small_max_pressure.png``).  About 3 minutes on 2 cores."""
    from hertzflow.analysis import track

    with tempfile.TemporaryDirectory() as tmp:
        now = run(ROOT / "examples" / "ballast_track_2d.toml", output=tmp)
        for png in ("ballast_track_2d_track_probes.png", "ballast_track_2d_max_pressure.png"):
            shutil.copy(Path(tmp) / png, FIG / png)
    with tempfile.TemporaryDirectory() as tmp:
        before = run(ROOT / "examples" / "ballast_track_2d.toml", BALLAST_BEFORE, output=tmp)
    with tempfile.TemporaryDirectory() as tmp:
        small = run(ROOT / "examples" / "ballast_track_3d.toml", BALLAST_3D_SMALL, output=tmp)
        shutil.copy(Path(tmp) / "ballast_track_3d_max_pressure.png", FIG / "ballast_track_3d_small_max_pressure.png")
    d = np.asarray(small.attrs["probe_depth"])
    print("3D piece: depths", d, "first-pulse vertical stress [kPa]",
          np.round(np.asarray(small.attrs["first_peak_vertical_stress"]) / 1e3, 1),
          "rectangle on a half-space [%]", np.round(100 * track.rectangle_load_stress(d, 0.25, 0.4), 1))
    vertical_stress_figure(now, before, path)
    for ds, label in ((now, "now"), (before, "before")):
        print(label, "first-pulse vertical stress [kPa]", np.round(np.asarray(ds.attrs["first_peak_vertical_stress"]) / 1e3, 1),
              "pressure", np.round(np.asarray(ds.attrs["first_peak_pressure"]) / 1e3, 1),
              "record peaks", np.round(np.asarray(ds.attrs["peak_pressure"]) / 1e3, 1),
              "peak velocity", np.round(np.asarray(ds.attrs["peak_velocity"]), 3),
              "arrival delay [ms]", np.round(np.asarray(ds.attrs["arrival_delay"]) * 1e3, 2),
              "vertical wave speed", round(float(ds.attrs["vertical_wave_speed"]), 1),
              "load speed", round(float(ds.attrs["apparent_load_speed"]), 2),
              "min volume fraction", float(ds.volume_fraction.min()), "max pressure [kPa]",
              float(ds.pressure.max()) / 1e3)
    return now, before


HEAP_CONSTRAINED_VARIANTS = {"constrained": ['numerics.distortion="constrained"'], "plain": []}


def heap_constrained(times=(0.5, 1.0, 1.5, 2.0), variants=None):
    """The table of docs/piles.md, "constrained transport keeps the heap in contact longer": the
    gravity-ramp heap (``HEAP_RAMP_VARIANT``, drag on, 48 x 16, to 2 s) with and without
    ``numerics.distortion = "constrained"`` (about 1 minute on 2 cores); ``variants``: label ->
    overrides (default ``HEAP_CONSTRAINED_VARIANTS``), one column entry each, in order."""
    case, variant = _heap_ramp_case()
    variants = HEAP_CONSTRAINED_VARIANTS if variants is None else variants
    runs = {label: run(case, variant + extra + ["time.end=2.0", "time.outputs=20"]) for label, extra in variants.items()}
    print("(" + " / ".join(runs) + ")")
    print("| t [s] | bulk cells | rms speed [mm/s] | curl_h(A) dx, rms | largest q/p in the bulk | surface moved [m] |")
    for t in times:
        row = []
        for ds in runs.values():
            k = int(np.argmin(np.abs(ds.time.values - t)))
            st, inv = heap_stress_state(ds, k), heap_involution(ds, k)
            h0 = repose.deposit(ds, 1, [0.0], 0.3, time=0)[1]
            h = repose.deposit(ds, 1, [0.0], 0.3, time=k)[1]
            row.append((int(st["bulk"].sum()), 1e3 * st["bulk_speed"], inv["curl_rms"], float(st["ratio"][st["bulk"]].max()),
                        float(np.max(np.abs(h - h0)))))
        cols = [" / ".join(fmt.format(r[c]) for r in row) for c, fmt in enumerate(("{}", "{:.1f}", "{:.1e}", "{:.2f}", "{:.3f}"))]
        print(f"| {t} | " + " | ".join(cols) + " |")
    return runs


#: docs/ballast.md, "Why": one sleeper at x = 1.2 m under a slow (0.2 s) 1 kPa half-sine, to the load's peak,
#: on the grid of tests/test_ballast.py, without relaxation.loose_grains (the bed stays linear)
SLOW_LOAD = {"grid.cells": [132, 16], "time.end": 0.105, "time.outputs": 1, "boundary.y_upper.first": 1.2,
             "boundary.y_upper.number": 1, "boundary.y_upper.duration": 0.2, "boundary.y_upper.count": 1,
             "boundary.y_upper.amplitude": 1e3, "relaxation.loose_grains": False}
SLOW_LOAD_SCHEMES = {
    "MUSCL-Hancock (the case)": {},
    "MUSCL-Hancock, 264 x 32": {"grid.cells": [264, 32]},
    "constrained transport": {"numerics.distortion": "constrained"},
    "first order, lateral balance": {"numerics.reconstruction": "godunov"},
    "first order, lateral balance, 264 x 32": {"numerics.reconstruction": "godunov", "grid.cells": [264, 32]},
    "first order, lateral balance, 528 x 64": {"numerics.reconstruction": "godunov", "grid.cells": [528, 64]},
    "MUSCL-Hancock, static_bound": {"numerics.static_bound": True},
    "MUSCL-Hancock, static_bound, 264 x 32": {"numerics.static_bound": True, "grid.cells": [264, 32]},
}


def slow_load(path, schemes=SLOW_LOAD_SCHEMES):
    """docs/ballast.md, "Why": the vertical stress under a slowly loaded sleeper, over that of the top
    cell, against depth (under the sleeper) and across the bed at 0.21 m depth, for the schemes of
    ``SLOW_LOAD_SCHEMES``, with the elastic layer on a rigid base.  About 16 minutes on 2 cores."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy.interpolate import RegularGridInterpolator

    from hertzflow.analysis import track

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.8))
    z = np.linspace(0.0125, 0.39, 60)
    ax[0].plot(track.layer_strip_stress(z, 0.25, 0.4, 0.3, 1.0)[0], z, "k", lw=1.2,
               label="elastic layer on a rigid base (Poisson 0.3)")
    for k, (label, over) in enumerate(schemes.items()):
        with tempfile.TemporaryDirectory() as tmp:
            ds = run(ROOT / "examples" / "ballast_track_2d.toml", {**SLOW_LOAD, **over}, output=tmp)
        x, y = ds.x.values, ds.y.values
        sv = -(ds.stress_yy.isel(time=-1) - ds.stress_yy.isel(time=0)).transpose("x", "y").values
        f = RegularGridInterpolator((x, y), sv, bounds_error=False, fill_value=None)
        top = float(f([(1.2, y[-1])])[0])
        depth = 0.4 - y
        ax[0].plot(f(np.stack([np.full_like(y, 1.2), y], axis=1)) / top, depth, "o-", ms=3, color=f"C{k}", label=label)
        xs = np.linspace(0.6, 1.8, 241)
        ax[1].plot(xs, f(np.stack([xs, np.full_like(xs, 0.4 - 0.2125)], axis=1)) / top, color=f"C{k}", label=label)
        r = f([(1.2, 0.4 - d) for d in (0.1125, 0.2125, 0.3375)]) / top
        print("slow load:", label, "vertical stress over the top cell's at 0.11/0.21/0.34 m", np.round(r, 3))
    ax[0].invert_yaxis()
    ax[0].set_xlabel("vertical stress / that of the top cell")
    ax[0].set_ylabel("depth under the sleeper [m]")
    ax[0].legend(fontsize=7)
    ax[1].axvspan(1.075, 1.325, color="0.9", label="sleeper")
    ax[1].set_xlabel("x [m]")
    ax[1].set_ylabel("vertical stress at 0.21 m / that of the top cell")
    ax[1].set_title("across the bed at 0.21 m depth", fontsize=9)
    fig.suptitle("A slow (0.2 s) 1 kPa sleeper load at its peak: MUSCL-Hancock creeps into a column without shear;\n"
                 "first-order balanced faces and the static bound converge towards the elastic layer", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


#: docs/ballast.md, "Small loads": one sleeper at x = 1.2 m under the case's 10 ms half-sine scaled down to
#: 10 Pa, against the linear elastodynamics of the bed (``analysis.elastodynamics``)
SMALL_LOAD = {"time.end": 0.025, "time.outputs": 1, "boundary.y_upper.first": 1.2, "boundary.y_upper.number": 1,
              "boundary.y_upper.duration": 0.01, "boundary.y_upper.count": 1, "boundary.y_upper.amplitude": 10.0}
SMALL_LOAD_SCHEMES = {
    "MUSCL-Hancock, 132 x 16 (the test's grid)": {"grid.cells": [132, 16]},
    "MUSCL-Hancock, 264 x 32": {"grid.cells": [264, 32]},
    "first order, lateral balance, 264 x 32": {"grid.cells": [264, 32], "numerics.reconstruction": "godunov"},
    "MUSCL-Hancock, static_bound, 264 x 32": {"grid.cells": [264, 32], "numerics.static_bound": True},
}


def _plot_sensors(ax, t, s, ref, k, label):
    """One run's three sensor histories ``s`` (in colour ``k``); prints its peaks beside the reference's."""
    for j in range(3):
        ax[j].plot(t * 1e3, s[:, j], color=f"C{k}", lw=1, label=label.split(": ", 1)[1])
    print(label, "peak / load", np.round(s.max(axis=0), 3), "reference at its probes", np.round(ref.max(axis=0), 3))


def _finish_histories(fig, ax, path, title):
    """Labels, legend and title of a row of sensor histories (``small_load``, ``small_load_3d``); saves it."""
    import matplotlib.pyplot as plt

    ax[0].set_ylabel("vertical stress / load")
    ax[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def small_load(path, schemes=SMALL_LOAD_SCHEMES):
    """docs/ballast.md, "Small loads": the vertical stress at the three sensors under a 10 Pa sleeper pulse,
    per scheme of ``SMALL_LOAD_SCHEMES``, with the linear elastodynamics of the bed (the tangent stiffness of
    its energy, ``analysis.elastodynamics.LayerModes``).  Prints the peaks.  About 2 minutes on 2 cores."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hertzflow.analysis.elastodynamics import LayerModes, bed_profile
    from hertzflow.simulation import Simulation

    eq = Simulation.from_case(ROOT / "examples" / "ballast_track_2d.toml").eq
    modes = LayerModes(lambda y: bed_profile(eq, y, 0.4), 6.6, 0.4)
    load = SMALL_LOAD["boundary.y_upper.amplitude"]
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2), sharey=True)
    t_ref = np.linspace(0.0, SMALL_LOAD["time.end"], 501)
    ref = -modes.pulse_stress(np.full(3, 1.2), np.array([0.2875, 0.1875, 0.0625]), t_ref, 1.2, 0.25, 0.01,
                              load=load, start=0.005)[1]
    for j, d in enumerate((0.1125, 0.2125, 0.3375)):
        ax[j].plot(t_ref * 1e3, ref[j] / load, "k", lw=1.5, label="linear elastodynamics of the bed")
        ax[j].set_title(f"{d:.2f} m under the sleeper", fontsize=9)
        ax[j].set_xlabel("t [ms]")
    print("small load: linear elastodynamics, peak / load at 0.11/0.21/0.34 m", np.round(ref.max(axis=1) / load, 3))
    for k, (label, over) in enumerate(schemes.items()):
        with tempfile.TemporaryDirectory() as tmp:
            ds = run(ROOT / "examples" / "ballast_track_2d.toml", {**SMALL_LOAD, **over}, output=tmp)
        under = np.flatnonzero(np.asarray(ds.attrs["probe_sleeper"]) == 0)
        s = -(ds.probe_stress_yy.values[:, under] - ds.probe_stress_yy.values[0, under]) / load
        r = -modes.pulse_stress(ds.probe_x.values[under], ds.probe_y.values[under], ds.probe_time.values, 1.2, 0.25,
                                0.01, load=load, start=0.005)[1].T / load
        _plot_sensors(ax, ds.probe_time.values, s, r, k, "small load: " + label)
    _finish_histories(fig, ax, path, "A 10 Pa, 10 ms sleeper pulse on the ballast bed (x = 1.2 m) against the linear "
                      "elastodynamics of its tangent stiffness")


SMALL_LOAD_3D = {"grid.upper": [2.0, 0.4, 0.6], "time.end": 0.02, "time.outputs": 1, "boundary.y_upper.number": 1,
                 "boundary.y_upper.extent": [0.1, 0.5], "boundary.y_upper.start": 0.005,
                 "boundary.y_upper.amplitude": 10.0,
                 "output.probes": [{"name": f"s1_{k}", "position": [0.6, y, 0.3]}
                                   for k, y in (("a", 0.2875), ("b", 0.1875), ("c", 0.0625))]}
SMALL_LOAD_3D_SCHEMES = {
    "MUSCL-Hancock, 40 x 16 x 12 (the test's grid)": {"grid.cells": [40, 16, 12]},
    "MUSCL-Hancock, 80 x 32 x 24": {"grid.cells": [80, 32, 24]},
    "first order, lateral balance, 40 x 16 x 12": {"grid.cells": [40, 16, 12], "numerics.reconstruction": "godunov"},
    "MUSCL-Hancock, static_bound, 40 x 16 x 12": {"grid.cells": [40, 16, 12], "numerics.static_bound": True},
}


def small_load_3d(path, schemes=SMALL_LOAD_3D_SCHEMES):
    """docs/ballast.md, "Small loads": the same on the 3D piece of the tests (2 x 0.4 x 0.6 m, one 0.25 x 0.4 m
    sleeper at x = 0.6 m between walls), against ``analysis.elastodynamics.BoxModes``.  Prints the peaks.
    About 14 minutes on 2 cores (the 80 x 32 x 24 run: 10)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hertzflow.analysis.elastodynamics import BoxModes, bed_profile
    from hertzflow.simulation import Simulation

    eq = Simulation.from_case(ROOT / "examples" / "ballast_track_3d.toml", {"grid.cells": [4, 4, 4]}).eq
    box = BoxModes(lambda y: bed_profile(eq, y, 0.4), 2.0, 0.4, 0.6, kmax=180.0)
    rect = [((0.475, 0.725), (0.1, 0.5))]
    load = SMALL_LOAD_3D["boundary.y_upper.amplitude"]
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2), sharey=True)
    t_ref = np.linspace(0.0, SMALL_LOAD_3D["time.end"], 401)
    for k, (label, over) in enumerate(schemes.items()):
        with tempfile.TemporaryDirectory() as tmp:
            ds = run(ROOT / "examples" / "ballast_track_3d.toml", {**SMALL_LOAD_3D, **over}, output=tmp)
        x, y, z = ds.probe_x.values, ds.probe_y.values, ds.probe_z.values
        if k == 0:  # the reference at the test grid's probes
            ref = -box.pulse_stress(x, y, z, t_ref, rect, 0.01, load=load, start=0.005)[1] / load
            for j in range(3):
                ax[j].plot(t_ref * 1e3, ref[j], "k", lw=1.5, label="linear elastodynamics of the bed")
                ax[j].set_title(f"{0.4 - y[j]:.3f} m under the sleeper ({x[j]:.3f}, {z[j]:.3f})", fontsize=9)
                ax[j].set_xlabel("t [ms]")
        s = -(ds.probe_stress_yy.values - ds.probe_stress_yy.values[0]) / load
        r = -box.pulse_stress(x, y, z, ds.probe_time.values[::4], rect, 0.01, load=load, start=0.005)[1].T / load
        _plot_sensors(ax, ds.probe_time.values, s, r, k, "small load 3D: " + label)
    _finish_histories(fig, ax, path, "A 10 Pa, 10 ms sleeper pulse on the 3D piece (0.25 x 0.4 m sleeper between walls) "
                      "against the linear elastodynamics of its tangent stiffness")


def small_load_edges(path, grids=((12, 16, 12), (24, 32, 24))):
    """docs/ballast.md, "The 3D piece against linear elastodynamics": a 0.3 x 0.3 m sleeper in the middle of a
    0.6 x 0.4 x 0.6 m box, 10 Pa, at the load's peak (10 ms): the vertical stress across the sleeper's centre at
    the depth of the top sensor, and the section through the centre, against ``BoxModes``.  Prints the values
    beside the sleeper's edge and the displacement gradient of the cells there.  About 3 minutes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hertzflow.analysis.elastodynamics import BoxModes, bed_profile
    from hertzflow.simulation import Simulation

    size, width, load = 0.6, 0.3, 10.0
    rect = [((0.15, 0.45), (0.15, 0.45))]
    eq = Simulation.from_case(ROOT / "examples" / "ballast_track_3d.toml", {"grid.cells": [4, 4, 4]}).eq
    box = BoxModes(lambda y: bed_profile(eq, y, 0.4), size, 0.4, size, kmax=180.0)
    fig, ax = plt.subplots(1, 1 + len(grids), figsize=(5 + 4.5 * len(grids), 4.6), constrained_layout=True)
    xs = np.linspace(0.0025, size - 0.0025, 240)
    for k, cells in enumerate(grids):
        over = {"grid.upper": [size, 0.4, size], "grid.cells": list(cells), "time.end": 0.01, "time.outputs": 1,
                "boundary.y_upper.number": 1, "boundary.y_upper.first": size / 2, "boundary.y_upper.width": width,
                "boundary.y_upper.extent": [0.15, 0.45], "boundary.y_upper.start": 0.005,
                "boundary.y_upper.amplitude": load, "output.probes": []}
        with tempfile.TemporaryDirectory() as tmp:
            ds = run(ROOT / "examples" / "ballast_track_3d.toml", over, output=tmp).load()
        x, y, z = ds.x.values, ds.y.values, ds.z.values
        iz, jy = len(z) // 2, int(np.argmin(np.abs(y - 0.2875)))
        d = -(ds.stress_yy.isel(time=-1) - ds.stress_yy.isel(time=0)).values / load
        row = d[:, jy, iz]
        ref = -box.pulse_stress(xs, np.full(len(xs), y[jy]), np.full(len(xs), z[iz]), [0.01], rect, 0.01,
                                load=load, start=0.005)[1, :, 0] / load
        ax[0].step(x, row, where="mid", color=f"C{k}", label=f"hertzflow {cells[0]} x {cells[1]} x {cells[2]}, "
                   f"{0.4 - y[jy]:.3f} m deep")
        ax[0].plot(xs, ref, color=f"C{k}", ls="--", lw=1, label=f"linear elastodynamics, {0.4 - y[jy]:.3f} m deep")
        sec = d[:, :, iz].T
        im = ax[1 + k].imshow(sec, origin="lower", extent=[0, size, 0, 0.4], vmin=0, vmax=1, cmap="viridis",
                              aspect="auto")
        ax[1 + k].contour(x, y, sec, levels=[0.2, 0.4, 0.6, 0.8], colors="w", linewidths=0.8)
        refsec = -box.pulse_stress(np.repeat(x, len(y)), np.tile(y, len(x)), np.full(len(x) * len(y), z[iz]), [0.01],
                                   rect, 0.01, load=load, start=0.005)[1, :, 0].reshape(len(x), len(y)).T / load
        ax[1 + k].contour(x, y, refsec, levels=[0.2, 0.4, 0.6, 0.8], colors="k", linestyles="--", linewidths=0.8)
        ax[1 + k].set(xlabel="x [m]", ylabel="y [m]", title=f"section z = {z[iz]:.3f} m, {cells[0]} x {cells[1]} x {cells[2]}")
        edge = int(np.searchsorted(x, 0.15))  # the first cell under the sleeper
        a0 = ds.distortion_xx.isel(time=0).values
        grad = {c: -((ds[f"distortion_{c}"].isel(time=-1) - ds[f"distortion_{c}"].isel(time=0)).values / a0)[
            edge - 1, jy, iz] for c in ("yx", "xy")}
        print(f"edges {cells}: vertical stress / load at {0.4 - y[jy]:.3f} m beside the edge", np.round(row[edge - 1:edge + 1], 3),
              "linear", np.round(-box.pulse_stress(x[edge - 1:edge + 1], np.full(2, y[jy]), np.full(2, z[iz]), [0.01], rect,
                                                   0.01, load=load, start=0.005)[1, :, 0] / load, 3),
              "; outer cell du_y/dx, du_x/dy", {c: float(f"{v:.3g}") for c, v in grad.items()})
    fig.colorbar(im, ax=ax[1:], shrink=0.8)
    ax[0].axvspan(0.15, 0.45, color="0.9")
    ax[0].set(xlabel="x [m] (sleeper shaded)", ylabel="vertical stress / load",
              title="across the sleeper's centre at the load's peak")
    ax[0].legend(fontsize=7)
    fig.suptitle("10 Pa on a 0.3 x 0.3 m sleeper, at 10 ms: vertical stress / load of hertzflow (colour, white "
                 "contours 0.2-0.8) and of the linear elastodynamics of the bed (black dashed)", fontsize=9)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _edge_run(cells, end, duration, **over):
    """The 2D track with one 0.3 m sleeper at x = 1.2 m (edges on cell faces) under a 10 Pa half-sine of
    ``duration`` from 5 ms: ``x, y, -delta sigma_yy / load, delta sigma_xy / load`` at ``end``."""
    from hertzflow.analysis.elastodynamics import one_sleeper_change

    with tempfile.TemporaryDirectory() as tmp:
        return one_sleeper_change(ROOT / "examples" / "ballast_track_2d.toml", cells, end, duration, 1.2, 0.3, 10.0,
                                  tmp, over)


def _edge_axes(plt, n):
    fig, ax = plt.subplots(1, n, figsize=(5.2 * n, 4.4), constrained_layout=True)
    for a in ax:
        a.axvspan(1.05, 1.35, color="0.92")
        a.set(xlim=(0.6, 1.3), xlabel="x [m] (sleeper shaded; its edge at 1.05 m)")
    return fig, ax


def _edge_row(field, y, depth):
    from hertzflow.analysis.elastodynamics import at_depth

    return at_depth(field, y, depth, 0.4)


def edge_convergence_2d(path, grids=((132, 16), (264, 32), (528, 64), (1056, 128))):
    """docs/ballast.md, "The step beside a sleeper's edge": the 2D track under a 10 Pa, 10 ms pulse on a
    0.3 m sleeper, at the load's peak: the vertical stress across the sleeper's edge 0.11 and 0.21 m down on
    four grids against ``LayerModes``.  About 8 minutes (5 of them for 1056 x 128)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hertzflow.analysis.elastodynamics import LayerModes, bed_profile
    from hertzflow.simulation import Simulation

    eq = Simulation.from_case(ROOT / "examples" / "ballast_track_2d.toml", {"grid.cells": [8, 4]}).eq
    layer = LayerModes(lambda h: bed_profile(eq, h, 0.4), 6.6, 0.4, elements=96, modes=1600)
    fig, ax = _edge_axes(plt, 2)
    xs = np.linspace(0.6, 1.3, 141)
    for k, cells in enumerate(grids):
        x, y, syy, _ = _edge_run(cells, 0.01, 0.01)
        for a, depth in zip(ax, (0.11, 0.21)):
            a.step(x, _edge_row(syy, y, depth), where="mid", color=f"C{k}", label=f"hertzflow {cells[0]} x {cells[1]}")
    for a, depth in zip(ax, (0.11, 0.21)):
        ref = -layer.pulse_stress(xs, np.full(len(xs), 0.4 - depth), [0.01], 1.2, 0.3, 0.01, start=0.005)[1, :, 0]
        a.plot(xs, ref, "k--", lw=1.2, label="linear elastodynamics")
        a.set(ylabel="vertical stress / load", title=f"{depth} m deep, at the load's peak (10 ms)")
    ax[0].legend(fontsize=8)
    fig.suptitle("10 Pa, 10 ms on a 0.3 m sleeper (2D track): the step beside the edge shrinks with the grid", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


TRACTION_WEIGHTS = {
    "MUSCL-Hancock, theta = 1 (the default)": {},
    "MUSCL-Hancock, theta = 0.01": {"numerics.traction_dissipation": 0.01},
    "MUSCL-Hancock, theta = 0.003": {"numerics.traction_dissipation": 0.003},
    "first order, lateral balance, theta = 1": {"numerics.reconstruction": "godunov"},
    "first order, lateral balance, theta = 0.01": {"numerics.reconstruction": "godunov",
                                                   "numerics.traction_dissipation": 0.01},
}


def traction_weight(path, schemes=TRACTION_WEIGHTS):
    """docs/ballast.md, "The traction weight": a 10 Pa load over 0.2 s on a 0.3 m sleeper (132 x 16), at its
    peak: the vertical stress and the shear stress across the sleeper's edge, 0.11 and 0.21 m down, against
    the static linear layer (``LayerModes.static_stress``).  About 3 minutes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hertzflow.analysis.elastodynamics import LayerModes, bed_profile
    from hertzflow.simulation import Simulation

    eq = Simulation.from_case(ROOT / "examples" / "ballast_track_2d.toml", {"grid.cells": [8, 4]}).eq
    layer = LayerModes(lambda h: bed_profile(eq, h, 0.4), 6.6, 0.4)
    fig, ax = _edge_axes(plt, 4)
    xs = np.linspace(0.6, 1.3, 141)
    for k, (label, over) in enumerate(schemes.items()):
        x, y, syy, sxy = _edge_run((132, 16), 0.105, 0.2, **over)
        for m, (field, depth) in enumerate(((syy, 0.11), (syy, 0.21), (sxy, 0.11), (sxy, 0.21))):
            ax[m].step(x, _edge_row(field, y, depth), where="mid", color=f"C{k}", label=label)
    for m, depth in enumerate((0.11, 0.21)):
        ref = layer.static_stress(xs, np.full(len(xs), 0.4 - depth), 1.2, 0.3)
        ax[m].plot(xs, -ref[1], "k--", lw=1.2, label="static linear layer")
        ax[2 + m].plot(xs, ref[2], "k--", lw=1.2, label="static linear layer")
        ax[m].set(ylabel="vertical stress / load", title=f"vertical stress, {depth} m deep")
        ax[2 + m].set(ylabel="shear stress / load", title=f"shear stress, {depth} m deep")
    ax[0].legend(fontsize=7)
    fig.suptitle("10 Pa over 0.2 s on a 0.3 m sleeper (2D track, 132 x 16), at its peak: the default creeps into "
                 "a column; first-order faces with a small traction weight follow the static layer", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def vertical_stress_figure(now, before, path, thickness=0.4):
    """First-pulse vertical and mean stress against depth of two track results (``ballast_tracks``) with
    the linear elastic layer on a rigid base and the half-space."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hertzflow.analysis import track

    info = track.sleepers_of(now)
    load, width = info["amplitude"], info["width"]
    z = np.linspace(0.01, thickness, 60)
    fig, ax = plt.subplots(1, 2, figsize=(10, 5.6), sharey=True)
    for nu, ls in ((0.2, ":"), (0.3, "-"), (0.45, "--")):
        v, h = track.layer_strip_stress(z, width, thickness, nu, load)
        ax[0].plot(v / 1e3, z, "k", ls=ls, lw=0.9, label=f"elastic layer on a rigid base, Poisson {nu}")
        ax[1].plot(0.5 * (v + h) / 1e3, z, "k", ls=ls, lw=0.9)
    bv, bh = track.strip_load_stress(z, width, load)
    ax[0].plot(bv / 1e3, z, color="0.6", lw=2, alpha=0.6, label="elastic half-space (Boussinesq)")
    ax[1].plot(0.5 * (bv + bh) / 1e3, z, color="0.6", lw=2, alpha=0.6)
    for ds, label, mark in ((now, "hertzflow, shear modulus 60 MPa, acoustic flux", "o"),
                            (before, "hertzflow before (shear modulus 13 p, Rusanov)", "s")):
        d = np.asarray(ds.attrs["probe_depth"])
        n = np.asarray(ds.attrs["probe_sleeper"])
        for k, c in zip(np.unique(n), ("C0", "C1")):
            sel = n == k
            ax[0].plot(np.asarray(ds.attrs["first_peak_vertical_stress"])[sel] / 1e3, d[sel], mark + "-", color=c,
                       mfc="none" if mark == "s" else c, label=f"{label}, sleeper {k + 1}")
            ax[1].plot(np.asarray(ds.attrs["first_peak_pressure"])[sel] / 1e3, d[sel], mark + "-", color=c,
                       mfc="none" if mark == "s" else c)
    ax[0].set_xlabel("vertical stress -sigma_yy, first pulse peak [kPa]")
    ax[1].set_xlabel("mean stress (pressure) -tr(sigma)/2, first pulse peak [kPa]")
    ax[0].set_ylabel("depth below the sleeper [m]")
    ax[0].invert_yaxis()
    for a in ax:
        a.axvline(load / 1e3, color="0.8", lw=0.8)
        a.set_xlim(0, 1.05 * load / 1e3)
        a.grid(alpha=0.3)
    fig.legend(*ax[0].get_legend_handles_labels(), fontsize=7, loc="lower center", ncol=3)
    fig.suptitle("ballast_track_2d (2.5 cm cells): 100 kPa on a 0.25 m sleeper over 0.4 m of ballast on a rigid "
                 "subgrade", fontsize=9)
    fig.tight_layout(rect=(0, 0.13, 1, 1))
    fig.savefig(path, dpi=130)
    plt.close(fig)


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
