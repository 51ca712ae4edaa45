"""Figures of deposits (runs with ``initial.type = "body"`` in 2D/3D): images and an animation.

* ``<name>_deposit.png``: volume fraction, pressure and speed in the last
  snapshot (2D; 3D: the mid-plane through the pile axis), with the free
  surface ``alpha = alpha_c0/2`` and the fitted flank of the angle of repose;
  3D adds the map of the surface height seen from above.
* ``<name>_collapse.gif``: the volume fraction at every snapshot (2D; 3D: the
  mid-plane), the movie of the collapse.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .figures import save_figure  # noqa: E402


def _plane(ds, time):
    """The vertical plane (x, y) of a snapshot: 2D as is, 3D the cut through the pile axis."""
    snap = ds.isel(time=time)
    if "z" in ds.dims:
        zc = float(ds.attrs.get("pile_axis_z", ds.z.values[0]))
        snap = snap.sel(z=zc, method="nearest")
    return snap


def _speed(snap):
    return np.sqrt(sum(snap[k] ** 2 for k in snap.data_vars if k.startswith("velocity_")))


def deposit_figure(ds, path):
    snap = _plane(ds, -1)
    x, y = ds.x.values, ds.y.values
    panels = [("volume fraction", snap["volume_fraction"].values, "viridis"),
              ("pressure [Pa]", snap["pressure"].values, "magma"),
              ("speed [m/s]", _speed(snap).values, "plasma")]
    three = "z" in ds.dims
    fig, axes = plt.subplots(len(panels) + (1 if three else 0), 1, figsize=(8, 2.4 * (len(panels) + three) + 0.6))
    alpha_c = float(ds.attrs.get("critical_volume_fraction", 0.6))
    for ax, (label, f, cmap) in zip(axes, panels):
        im = ax.pcolormesh(x, y, f.T, shading="auto", cmap=cmap)
        fig.colorbar(im, ax=ax, label=label)
        ax.contour(x, y, snap["volume_fraction"].values.T, levels=[0.5 * alpha_c], colors="w", linewidths=0.8)
        ax.set_aspect("equal")
        ax.set_ylabel("y [m]")
    ang = ds.attrs.get("angle_of_repose", float("nan"))
    if "repose_fit_slope" in ds.attrs and np.isfinite(ang):
        s, c = ds.attrs["repose_fit_slope"], ds.attrs["repose_fit_intercept"]
        r = np.asarray([ds.attrs["repose_fit_r0"], ds.attrs["repose_fit_r1"]])
        ax0 = axes[0]
        x0 = float(ds.attrs.get("pile_axis_x", 0.0))
        drawn = False
        for sign in (1, -1):
            xs = x0 + sign * r
            if xs.min() >= x.min() - 1e-9 and xs.max() <= x.max() + 1e-9:
                ax0.plot(xs, s * r + c, "r-", lw=1.5, label=f"flank fit: {ang:.1f} deg")
                drawn = True
        if drawn:
            ax0.legend(fontsize=7, loc="upper right")
    axes[len(panels) - 1].set_xlabel("x [m]")
    if three:
        from ..analysis.repose import deposit

        _, h = deposit(ds, 1, [0.0, 0.0], 0.5 * alpha_c)  # (x, z) map of the surface height
        im = axes[-1].pcolormesh(x, ds.z.values, h.T, shading="auto", cmap="terrain")
        fig.colorbar(im, ax=axes[-1], label="surface height [m]")
        axes[-1].set_aspect("equal")
        axes[-1].set_xlabel("x [m]")
        axes[-1].set_ylabel("z [m]")
    fig.suptitle(f"{ds.attrs.get('case_name', '')}: t = {float(ds.time[-1]):.3g} s, angle of repose {ang:.1f} deg "
                 f"({ds.attrs.get('status', '')}, settled: {bool(ds.attrs.get('settled', 0))})", fontsize=9)
    return save_figure(fig, path)


def collapse_animation(ds, path, fps=8):
    from matplotlib.animation import FuncAnimation, PillowWriter

    x, y = ds.x.values, ds.y.values
    fig, ax = plt.subplots(figsize=(8, 3.2))
    snap = _plane(ds, 0)
    im = ax.pcolormesh(x, y, snap["volume_fraction"].values.T, shading="auto", vmin=0.0,
                       vmax=float(ds["volume_fraction"].max()), cmap="viridis")
    fig.colorbar(im, ax=ax, label="volume fraction")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    title = ax.set_title("")

    def frame(k):
        s = _plane(ds, k)
        im.set_array(s["volume_fraction"].values.T.ravel())
        title.set_text(f"{ds.attrs.get('case_name', '')}: t = {float(ds.time[k]):.3f} s")
        return im, title

    anim = FuncAnimation(fig, frame, frames=ds.sizes["time"], blit=False)
    anim.save(path, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return Path(path)


def deposit_figures(ds, directory) -> list[Path]:
    directory = Path(directory)
    name = ds.attrs.get("case_name", "result")
    out = [deposit_figure(ds, directory / f"{name}_deposit.png")]
    if ds.sizes["time"] > 2:
        out.append(collapse_animation(ds, directory / f"{name}_collapse.gif"))
    return out
