"""Figures of a result: final profiles against the exact solution, and an x-t map.

Everything is drawn from the ``xarray.Dataset`` alone, so ``hertzflow plot``
can redraw the figures of any result file.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

def save_figure(fig, path) -> Path:
    """Lay out, write at 130 dpi, close; returns the path."""
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return Path(path)


_LABELS = {
    "density": r"$\rho$ [kg/m$^3$]",
    "velocity": r"$u$ [m/s]",
    "pressure": r"$p$ [Pa]",
    "contact_pressure": r"$p_c$ [Pa]",
    "volume_fraction": r"$\alpha$ [-]",
}


def profiles_1d(ds, path, time_index=-1):
    """Density, velocity and pressure at one time, numerical against exact if present."""
    names = ["density", "velocity", "pressure"]
    t = float(ds.time[time_index])
    fig, axes = plt.subplots(len(names), 1, figsize=(7.5, 8.0), sharex=True)
    x = ds.x.values
    for ax, n in zip(axes, names):
        ax.plot(x, ds[n].isel(time=time_index), "o", ms=2.5, mfc="none", color="C0", label="hertzflow")
        ex = f"{n}_exact"
        if ex in ds:
            ax.plot(x, ds[ex].isel(time=time_index), "-", lw=1.2, color="k", label="exact")
        ax.plot(x, ds[n].isel(time=0), ":", lw=1.0, color="0.5", label="t = 0")
        ax.set_ylabel(_LABELS.get(n, n))
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("x [m]")
    title = ds.attrs.get("case_name", "")
    errs = [f"{k} {ds.attrs[f'l1_error_{k}']:.2e}" for k in names if f"l1_error_{k}" in ds.attrs]
    fig.suptitle(f"{title}: t = {t:.4g} s" + (f"   (L1 rel. error: {', '.join(errs)})" if errs else ""), fontsize=9)
    return save_figure(fig, path)


def xt_map(ds, path, name="density"):
    """Space-time map of one field over all snapshots."""
    fig, ax = plt.subplots(figsize=(7.5, 4.0))
    m = ax.pcolormesh(ds.x.values, ds.time.values * 1e3, ds[name].values, shading="nearest", cmap="viridis")
    fig.colorbar(m, ax=ax, label=_LABELS.get(name, name))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("t [ms]")
    ax.set_title(f"{ds.attrs.get('case_name', '')}: {name}")
    return save_figure(fig, path)


def probes(ds, path):
    """Time series of pressure and velocity at the probes (sensors)."""
    fig, axes = plt.subplots(2, 1, figsize=(7.5, 5.5), sharex=True)
    t = ds.probe_time.values * 1e3
    vel = "probe_velocity" if "probe_velocity" in ds else "probe_velocity_x"
    for j, name in enumerate(ds.probe.values):
        where = ", ".join(f"{a} = {float(ds[f'probe_{a}'][j]):.3g} m" for a in "xyz" if f"probe_{a}" in ds)
        axes[0].plot(t, ds.probe_pressure.values[:, j], label=f"{name} ({where})")
        axes[1].plot(t, ds[vel].values[:, j])
    axes[0].set_ylabel(_LABELS["pressure"])
    axes[1].set_ylabel(_LABELS["velocity"])
    axes[1].set_xlabel("t [ms]")
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"{ds.attrs.get('case_name', '')}: probes (every time step)", fontsize=9)
    return save_figure(fig, path)


def line_cut(ds, path, time_index=-1):
    """2D/3D results: the fields along x through the middle of the other axes, at one time."""
    names = [n for n in ("density", "velocity_x", "velocity_y", "velocity_z", "pressure", "shear_strain",
                         "stress_xy", "non_hyperbolic") if n in ds]
    mid = {d: ds.sizes[d] // 2 for d in ("y", "z") if d in ds.dims}
    cut = ds.isel(time=time_index, **mid)
    fig, axes = plt.subplots(len(names), 1, figsize=(7.5, 1.6 * len(names) + 1.0), sharex=True)
    for ax, n in zip(np.atleast_1d(axes), names):
        ax.plot(ds.x.values, cut[n].values, "-", lw=1.2)
        ax.plot(ds.x.values, ds[n].isel(time=0, **mid).values, ":", lw=1.0, color="0.5")
        ax.set_ylabel(_LABELS.get(n, n.replace("_", " ")), fontsize=8)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[-1].set_xlabel("x [m]")
    where = ", ".join(f"{d} = {float(ds[d][i]):.3g} m" for d, i in mid.items())
    fig.suptitle(f"{ds.attrs.get('case_name', '')}: t = {float(ds.time[time_index]):.4g} s, cut at {where} "
                 "(dotted: t = 0)", fontsize=9)
    return save_figure(fig, path)


def case_figures(ds, directory) -> list[Path]:
    """All figures of a result, written as ``<name>*.png`` in ``directory``."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    name = ds.attrs.get("case_name", "result")
    out = []
    if "x" in ds.dims and "y" not in ds.dims:
        out.append(profiles_1d(ds, directory / f"{name}.png"))
        if ds.sizes["time"] > 2:
            out.append(xt_map(ds, directory / f"{name}_xt.png"))
    elif "x" in ds.dims:
        out.append(line_cut(ds, directory / f"{name}.png"))
    if "probe_time" in ds.dims and ds.sizes["probe_time"] > 1:
        out.append(probes(ds, directory / f"{name}_probes.png"))
    if "angle_of_repose" in ds.attrs and "y" in ds.dims:
        from .deposit_figures import deposit_figures

        out += deposit_figures(ds, directory)
    if "max_pressure" in ds:  # a track loaded through sleepers (analysis.track)
        from ..analysis.track import track_figures

        out += track_figures(ds, directory)
    return out
