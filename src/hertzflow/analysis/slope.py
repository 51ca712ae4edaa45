"""The infinite slope: a granular layer on a rough floor, periodic along the slope, under gravity
tilted by ``theta`` (docs/piles.md).

It separates what a heap needs from the material (the friction of the energy in direct shear,
:func:`hertzflow.analysis.hyperbolicity.direct_shear`: a layer can hold the slope only where
``max tau/sigma_n >= tan theta``) from what the scheme does with it: the layer is uniform along
the slope, so the exact solution keeps ``A_xx`` and ``A_yx`` fixed and ``A_yy`` tied to the
density (``rho = rho_0 det A``), and its shear stress must come to ``rho g sin(theta)`` times the
depth.  :func:`inclined_layer` runs it; :func:`history` reads the state at one depth.
"""
from __future__ import annotations

import copy
import dataclasses

import numpy as np


def inclined_layer(case: dict, theta: float, overrides=(), end=0.3, outputs=15, cells=16, height=0.3, depth=0.4):
    """Run ``case`` (a granular case dict: its material, numerics, relaxation and floor) as a layer of
    ``height`` on a slope of ``theta`` degrees; returns the result dataset."""
    return inclined_simulation(case, theta, [f"time.end={end}", f"time.outputs={outputs}", *overrides], cells, height,
                               depth).run()


def inclined_simulation(case, theta: float, overrides=(), cells=16, height=0.3, depth=0.4, width=None):
    """The simulation of :func:`inclined_layer` (``case``: a granular case dict or file), not run: a layer of
    ``height`` on 4 x ``cells`` cells over ``width`` (default ``depth / 4``) x ``depth``, periodic along the
    slope, built with gravity along -y (the body's hydrostatics) and then tilted by ``theta`` degrees."""
    import jax.numpy as jnp

    from ..io.config import read_case
    from ..simulation import Simulation

    case = copy.deepcopy(case) if isinstance(case, dict) else read_case(case)
    for key in ("study", "piles"):
        case.pop(key, None)
    case.update(grid=dict(lower=[0.0, 0.0], upper=[depth / 4 if width is None else width, depth], cells=[4, cells]),
                time=dict(end=0.3, outputs=15), initial=dict(type="body", shape="layer", height=height),
                physics=dict(gravity=[0.0, -9.81]))
    case.setdefault("boundary", {}).update(x_lower="periodic", x_upper="periodic")
    case.setdefault("output", {})["exact"] = False
    sim = Simulation.from_case(case, list(overrides))
    g = 9.81 * np.array([np.sin(np.radians(theta)), -np.cos(np.radians(theta))])
    object.__setattr__(sim, "eq", dataclasses.replace(sim.eq, gravity=tuple(jnp.asarray(v, sim.dtype) for v in g)))
    return sim


def history(ds, row: int) -> dict:
    """Per snapshot at cell row ``row`` (from the floor): ``anisotropy`` ``A_yy/A_xx`` (1 in the exact
    solution up to the density change), ``volume_error`` ``rho_0 det A / rho - 1`` relative to the
    start, ``ratio`` ``|sigma_xy/sigma_yy|``, ``lateral`` ``sigma_xx/sigma_yy``, ``speed`` ``|u_x|``."""
    s = ds.isel(x=0, y=row)
    axx, axy, ayx, ayy = (s[f"distortion_{c}"].values for c in ("xx", "xy", "yx", "yy"))
    det = axx * ayy - axy * ayx
    vol = det / s["density"].values
    syy = np.where(s["stress_yy"].values != 0.0, s["stress_yy"].values, np.nan)
    return dict(time=ds.time.values, anisotropy=ayy / axx, volume_error=vol / vol[0] - 1.0,
                ratio=np.abs(s["stress_xy"].values / syy), lateral=s["stress_xx"].values / syy,
                speed=np.abs(s["velocity_x"].values), shear=s["shear_strain"].values)


def figure(material, runs: dict, theta: float, row: int, path):
    """Left: ``tau/sigma_n`` in direct shear and ``tau/p`` at fixed volume (the energy).  Right: the
    stress ratio and the distortion's anisotropy at one depth of the slope, per run (the scheme)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .hyperbolicity import direct_shear, stress_ratio

    g0 = float(material.shear_scale)
    gam = np.linspace(1e-3, 3.0 * g0, 301)
    ds_ = direct_shear(material, 5.0e3, gam)
    fixed, _, _ = stress_ratio(material, float(ds_["alpha"][0]), gam)
    fig, ax = plt.subplots(1, 4, figsize=(18, 4.2))
    ax[0].plot(gam, ds_["ratio"], label=r"direct shear, $\tau/\sigma_n$ at $\sigma_n$ = 5 kPa")
    ax[0].plot(gam, fixed, "--", label=r"fixed volume, $\tau/p$")
    ax[0].axhline(np.tan(np.radians(theta)), color="k", lw=0.8, ls=":", label=f"tan {theta:g} deg")
    ax[0].set(xlabel=r"shear strain $\gamma$", ylabel="stress ratio", title="the energy")
    ax[0].legend(fontsize=8)
    for name, ds in runs.items():
        h = history(ds, row)
        ax[1].plot(h["time"], h["ratio"], label=name)
        ax[2].plot(h["time"], h["anisotropy"], label=name)
        ax[3].semilogy(h["time"][1:], np.maximum(h["speed"][1:], 1e-6), label=name)
    ax[1].axhline(np.tan(np.radians(theta)), color="k", lw=0.8, ls=":")
    ax[1].set(xlabel="t [s]", ylabel=r"$|\sigma_{xy}/\sigma_{yy}|$", title=f"slope {theta:g} deg, row {row}: stress ratio")
    ax[2].set(xlabel="t [s]", ylabel=r"$A_{yy}/A_{xx}$ (exact: 1)", title="distortion anisotropy (numerical)")
    ax[3].set(xlabel="t [s]", ylabel=r"$|u_x|$ [m/s]", title="speed along the slope")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def angle_sweep(case: dict, angles, overrides=(), end=1.5, release=0.5, rows=9, row=4) -> list[dict]:
    """Stand or slide: the slope of ``case`` at each of ``angles`` (degrees), prepared by dynamic relaxation
    (a momentum drag of 0.02 s until ``release``) and then free until ``end``.  Per angle: the largest
    speed of the bottom ``rows`` rows from ``release + 0.5 s`` on (``bulk_speed``), the largest speed
    anywhere at the end (``max_speed``: the surface rows included), and the mean stress ratio
    ``tau/sigma_yy`` at ``row`` over the last five snapshots (``tan theta`` where the slope stands)."""
    out = []
    prep = ["preparation.damping_time=0.02", f"preparation.until={release}"]
    for theta in angles:
        ds = inclined_layer(case, float(theta), list(overrides) + prep, end=end, outputs=int(round(end / 0.1)))
        after = ds.sel(time=slice(release + 0.5, None))["velocity_x"].values
        out.append(dict(theta=float(theta), bulk_speed=float(np.abs(after[:, :, :rows]).max()),
                        max_speed=float(np.abs(ds["velocity_x"].isel(time=-1).values).max()),
                        ratio=float(np.mean(history(ds, row)["ratio"][-5:]))))
    return out


def angle_figure(sweeps: dict, friction_angle: float, path):
    """Bulk speed after the release and stress ratio against the slope angle, per scheme (``sweeps``:
    name -> ``angle_sweep`` records), with the direct-shear friction angle of the energy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for name, recs in sweeps.items():
        th = np.array([r["theta"] for r in recs])
        ax[0].semilogy(th, np.maximum([r["bulk_speed"] for r in recs], 1e-6), "o-", label=name)
        ax[1].plot(th, [r["ratio"] for r in recs], "o", label=name)
    t = np.linspace(0.0, max(r["theta"] for recs in sweeps.values() for r in recs), 100)
    ax[1].plot(t, np.tan(np.radians(t)), "k:", label=r"$\tan\theta$ (equilibrium)")
    for a in ax:
        a.axvline(friction_angle, color="r", lw=0.8, ls="--", label=f"direct-shear angle {friction_angle:.1f} deg")
    ax[0].set(xlabel="slope angle [deg]", ylabel="largest bulk speed after release [m/s]", title="stand or slide")
    ax[1].set(xlabel="slope angle [deg]", ylabel=r"$\tau/\sigma_{yy}$ at the 5th row", title="stress ratio")
    ax[0].legend(fontsize=8)
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
