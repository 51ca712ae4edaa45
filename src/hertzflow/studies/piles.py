"""Study ``piles``: one deposit case (``initial.type = "body"``) run in several variants.

A case file with ``study = "piles"`` is an ordinary 2D/3D case of grains under
gravity plus a ``[piles]`` section listing variants, each a name and a list of
``--set`` overrides applied to the base case::

    [[piles.variant]]
    name = "yield, no-slip floor"
    set = ['relaxation.model = "yield"', 'boundary.y_lower = "noslip"']

Every variant runs to its end (or its settling criterion, or a non-physical
stop, which is recorded, not raised) into ``DIR/<name>_runs/<variant>/`` and is
measured on its snapshots:

* ``status``: ``completed``, ``settled`` (kinetic energy below
  ``time.stop_kinetic_energy`` of its peak) or the reason it stopped;
* the kinetic energy history ``sum rho |u|^2 / 2 dV`` and its last value over
  its peak;
* the surface (``alpha = alpha_c0 / 2``): the peak height at the start and at
  the end, the angle of repose at the end (``analysis.repose``), and how far the
  surface moved between the last two snapshots, in cells (``< 1``: at rest to
  the resolution);
* the largest grain speed (``alpha > alpha_c0 / 2``) in the last snapshot.

Outputs: ``<name>.nc`` (one row per variant, histories on a common time axis)
and ``<name>.png`` (final surfaces; kinetic energy against time).
"""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numpy as np
import xarray as xr
from pydantic import Field

from typing import Literal

import pydantic

from ..io.config import CaseError, _one_line, _Strict, apply_overrides, read_case, validate
from ..io.figures import save_figure
from . import register_study, write_study_outputs


class Variant(_Strict):
    name: str = Field(description="label of the variant (figures, output folder)")
    set: list[str] = Field(default_factory=list, description="overrides 'section.key=value' of the base case")


class PilesConfig(_Strict):
    variant: list[Variant] = Field(min_length=1, description="the variants to run")


class _StudyKeys(_Strict):
    study: Literal["piles"]
    piles: PilesConfig


def load(case_path, overrides=None):
    """Validate a ``piles`` study: (base case config, [(variant name, config)])."""
    data = dict(read_case(case_path, overrides))
    keys = {k: data.pop(k) for k in ("study", "piles") if k in data}
    try:
        pc = _StudyKeys.model_validate(keys).piles
    except pydantic.ValidationError as err:
        raise CaseError(_one_line(err, keys)) from None
    base = validate(data)
    if base.initial.type != "body" or base.dim < 2:
        raise CaseError("study = 'piles': needs a 2D or 3D case with initial.type = 'body'")
    names = [v.name for v in pc.variant]
    if len(set(names)) != len(names):
        raise CaseError(f"piles.variant: names must be unique, got {names}")
    cases = []
    for v in pc.variant:
        try:
            cfg = validate(apply_overrides(data, v.set))
        except CaseError as err:
            raise CaseError(f"piles.variant '{v.name}': {err}") from None
        cases.append((v.name, cfg))
    return base, cases


def _slug(name):
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "variant"


def measure(sim, ds, status) -> dict:
    from ..analysis import repose

    cfg = sim.cfg
    up = next(a for a, v in enumerate(cfg.physics.gravity) if v != 0.0)
    centre = list(cfg.initial.center) or [0.0] * (sim.grid.dim - 1)
    level = 0.5 * float(sim.eq.material.critical_volume_fraction)
    vel = [k for k in ds.data_vars if k.startswith("velocity_")]
    speed2 = sum(ds[k] ** 2 for k in vel)
    ke = (0.5 * ds["density"] * speed2).sum([d for d in ds["density"].dims if d != "time"]).values * sim.grid.cell_volume
    r0, h0 = repose.deposit(ds, up, centre, level, time=0)
    r1, h1 = repose.deposit(ds, up, centre, level, time=-1)
    _, hp = repose.deposit(ds, up, centre, level, time=-2) if len(ds.time) > 1 else (None, h1)
    fit = repose.angle_of_repose(r1, h1)
    last = ds.isel(time=-1)
    grains = last["volume_fraction"].values > level
    sp = np.sqrt(sum(last[k].values ** 2 for k in vel))
    return dict(
        status=status, end_time=float(ds.time.values[-1]), times=ds.time.values, kinetic_energy=ke,
        ke_last_over_peak=float(ke[-1] / ke.max()) if ke.max() > 0 else 0.0,
        height_start=float(h0.max()), height_end=float(h1.max()), angle_start=repose.angle_of_repose(r0, h0).angle,
        angle_end=fit.angle, surface_motion_last_cells=float(np.max(np.abs(h1 - hp)) / sim.grid.dx[up]),
        max_grain_speed=float(sp[grains].max()) if grains.any() else 0.0,
        surface_r=np.ravel(r1), surface_h=np.ravel(h1), surface_r0=np.ravel(r0), surface_h0=np.ravel(h0),
        mass_added_relative=float(ds.attrs.get("vacuum_mass_added_relative", 0.0)),
    )


def compute(case_path, overrides=None, output=None, progress=False):
    from ..simulation import NonPhysicalError, Simulation

    base, cases = load(case_path, overrides)
    out = Path(output) / f"{base.name}_runs" if output is not None else None
    rows = []
    for name, cfg in cases:
        sim = Simulation.from_case(cfg)
        d = out / _slug(name) if out is not None else Path("/tmp") / f"hertzflow_{base.name}" / _slug(name)
        try:
            ds = sim.run(output=d, progress=progress, figures=False)
            status = "settled" if ds.attrs.get("settled") else "completed"
        except NonPhysicalError as err:
            status = "stopped: " + err.diagnostic["reason"] + f" at t = {err.diagnostic['time']:.4g} s"
            ds = xr.open_dataset(d / f"{cfg.name}.nc").load()
        rows.append((name, measure(sim, ds, status)))
        if progress:
            m = rows[-1][1]
            print(f"{name}: {status}; angle {m['angle_end']:.1f} deg, peak {m['height_start']:.3f} -> "
                  f"{m['height_end']:.3f} m, KE last/peak {m['ke_last_over_peak']:.2e}")
    return base, rows


def to_dataset(base, rows) -> xr.Dataset:
    n = len(rows)
    T = max(len(m["times"]) for _, m in rows)
    S = max(len(m["surface_r"]) for _, m in rows)

    def pad(a, size):
        a = np.asarray(a, float)
        return np.concatenate([a, np.full(size - len(a), np.nan)])

    data = {
        "status": (("variant",), np.array([m["status"] for _, m in rows], dtype=object)),
        "times": (("variant", "sample"), np.stack([pad(m["times"], T) for _, m in rows]), {"units": "s"}),
        "kinetic_energy": (("variant", "sample"), np.stack([pad(m["kinetic_energy"], T) for _, m in rows]),
                           {"units": "J m-1" if base.dim == 2 else "J"}),
    }
    for k in ("surface_r", "surface_h", "surface_r0", "surface_h0"):
        data[k] = (("variant", "column"), np.stack([pad(m[k], S) for _, m in rows]), {"units": "m"})
    for k in ("end_time", "ke_last_over_peak", "height_start", "height_end", "angle_start", "angle_end",
              "surface_motion_last_cells", "max_grain_speed", "mass_added_relative"):
        data[k] = (("variant",), np.array([m[k] for _, m in rows], float))
    ds = xr.Dataset(data, coords={"variant": [name for name, _ in rows]})
    ds["angle_end"].attrs["units"] = "degree"
    ds.attrs.update(case_name=base.name, title=f"hertzflow study piles: {base.name}", description=base.description)
    return ds


def figure(ds, path):
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.5))
    r0, h0 = ds["surface_r0"].values[0], ds["surface_h0"].values[0]
    o = np.argsort(r0)
    a.plot(r0[o], h0[o], "k--", label="start")
    for v in ds.variant.values:
        row = ds.sel(variant=v)
        r, h = row["surface_r"].values, row["surface_h"].values
        o = np.argsort(r)
        a.plot(r[o], h[o], ".-", ms=3, label=f"{v}: {float(row['angle_end']):.0f} deg ({str(row['status'].values)[:24]})")
        t, ke = row["times"].values, row["kinetic_energy"].values
        b.semilogy(t, np.where(ke > 0, ke, np.nan), ".-", ms=3, label=v)
    a.set_xlabel("distance from the pile axis [m]")
    a.set_ylabel("surface height (alpha = alpha_c0/2) [m]")
    a.legend(fontsize=7)
    b.set_xlabel("time [s]")
    b.set_ylabel("kinetic energy")
    b.legend(fontsize=7)
    fig.suptitle(ds.attrs.get("description", ""), fontsize=9)
    return save_figure(fig, path)


def run(case, overrides=None, output=None, progress=False):
    base, rows = compute(case, overrides, output, progress)
    ds = to_dataset(base, rows)
    if output is not None:
        write_study_outputs(ds, output, figure)
    return ds


@register_study("piles")
def cli(case, overrides, output: Path, progress=True) -> int:
    ds = run(case, overrides, output, progress)
    for v in ds.variant.values:
        row = ds.sel(variant=v)
        print(f"{v:40s} {str(row['status'].values):48s} angle {float(row['angle_end']):5.1f} deg  "
              f"surface moved {float(row['surface_motion_last_cells']):.2f} cells in the last interval")
    print(f"wrote {output / (ds.attrs['case_name'] + '.nc')}")
    return 0
