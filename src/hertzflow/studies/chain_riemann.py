"""Study ``chain_riemann``: the paper's Riemann problem, continuum against the bead chain.

A case file with ``study = "chain_riemann"`` (``examples/riemann_chain_1d.toml``)
is an ordinary 1D barotropic Hertz Riemann case (same keys as
``examples/riemann_1d.toml``) plus a ``[chain]`` section.  The study solves it

* with the continuum (hertzflow, the case as given),
* exactly (``exact.riemann_hertz``), and
* with the discrete chain of Hertzian beads: bead centres placed from the
  initial volume-fraction profile (``chain.hertz_chain.beads_from_volume_fraction``,
  spacing ``L = D alpha_c / alpha``: overlapping beads where ``alpha >
  alpha_c``, beads with gaps, free until hit, where ``alpha < alpha_c``),
  velocities from the initial states, integrated to the same end time and
  coarse-grained (``coarse_grain``) onto cells ``grains_per_cell`` diameters
  wide over the continuum domain.

``[chain]`` keys: ``grains_per_cell`` (coarse cell width in diameters),
``left_end`` / ``right_end`` (``"wall"``: a ghost bead one spacing of the end
state away, which holds that state's force; ``"free"``), ``extend`` (the chain
reaches this far beyond both ends of the continuum domain [m]) and
``dt_fraction`` (time step as a fraction of the shortest contact period).

Measured (each at every snapshot and at the end time, ``attrs`` of the
output): the right front position, where the velocity crosses half the exact
star velocity (last crossing from above, linear interpolation); and the
plateau averages of velocity, contact pressure and density over the middle
60 % of the exact star region (between the left wave's tail and the right
shock).  The chain is dispersive and conserves energy, so its shock is an
oscillatory front; these averages are what can be compared.

Outputs: ``<name>.nc`` and ``<name>.png`` (density, velocity and contact
pressure of the three solutions; front position against time).
"""
from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import pydantic
from pydantic import Field

from ..io.config import (
    CaseConfig,
    CaseError,
    HertzMaterialConfig,
    RiemannInitial,
    _one_line,
    _Strict,
    read_case,
    resolved as resolved_dict,  # the local name `resolved` is the caller's dict
    validate,
)
from . import register_study, write_study_outputs
from ..io.figures import save_figure

__all__ = ["ChainConfig", "load", "compute", "run", "measure", "format_summary", "write_outputs"]


class ChainConfig(_Strict):
    """``[chain]``: the discrete bead chain solving the same Riemann problem."""

    grains_per_cell: Annotated[float, Field(ge=1)] = Field(4.0, description="coarse-graining cell width [grain diameters]")
    left_end: Literal["wall", "free"] = Field("wall", description="left end of the chain")
    right_end: Literal["wall", "free"] = Field("free", description="right end of the chain")
    extend: Annotated[float, Field(ge=0)] = Field(0.0, description="chain length beyond each end of the domain [m]")
    dt_fraction: Annotated[float, Field(gt=0, le=0.2)] = Field(
        0.05, description="time step / shortest contact period of the chain"
    )


class _StudyKeys(_Strict):
    study: Literal["chain_riemann"]
    chain: ChainConfig = ChainConfig()


def load(case_path, overrides=None) -> tuple[CaseConfig, ChainConfig, dict]:
    """Validate a ``chain_riemann`` case: (continuum config, chain config, resolved dict)."""
    data = read_case(case_path, overrides)
    keys = {k: data[k] for k in ("study", "chain") if k in data}
    try:
        chain = _StudyKeys.model_validate(keys).chain
    except pydantic.ValidationError as err:
        raise CaseError(_one_line(err, keys)) from None
    continuum = {k: v for k, v in data.items() if k not in ("study", "chain")}
    cfg = validate(continuum)
    if cfg.dim != 1:
        raise CaseError(f"grid.cells = {cfg.grid.cells}: the chain_riemann study is 1D (one axis)")
    if not isinstance(cfg.material, HertzMaterialConfig) or cfg.material.energy != "barotropic":
        raise CaseError(
            f"material: the chain_riemann study needs model = 'hertz', energy = 'barotropic' "
            f"(got model = {cfg.material.model!r}, energy = {cfg.material.energy!r})"
        )
    if not isinstance(cfg.initial, RiemannInitial):
        raise CaseError(f"initial.type = {cfg.initial.type!r}: the chain_riemann study needs 'riemann'")
    for side in ("left", "right"):
        if isinstance(getattr(cfg.initial, side).velocity, list):
            raise CaseError(f"initial.{side}.velocity: give one number in 1D")
    sol = _exact(cfg)
    if sol.right_wave != "shock" or not sol.velocity_star > 0:
        raise CaseError(
            f"initial: the chain_riemann study measures a right-going shock; left = "
            f"{cfg.initial.left.volume_fraction}, right = {cfg.initial.right.volume_fraction} give a right "
            f"{sol.right_wave} (use a denser left state)"
        )
    resolved = {"study": "chain_riemann", **resolved_dict(cfg), "chain": resolved_dict(chain)}
    return cfg, chain, resolved


# --------------------------------------------------------------------------- the three solutions


def _states(cfg):
    m, init = cfg.material, cfg.initial
    rs = m.grain_density
    return (rs * init.left.volume_fraction, float(init.left.velocity)), (rs * init.right.volume_fraction, float(init.right.velocity))


def _chain_of(cfg):
    from ..chain.hertz_chain import HertzChain

    m = cfg.material
    return HertzChain.from_grains(m.grain_density, m.grain_diameter, m.young_modulus, m.poisson_ratio)


def _exact(cfg):
    from ..exact import riemann_hertz

    ch = _chain_of(cfg)
    left, right = _states(cfg)
    rho_c = cfg.material.grain_density * cfg.material.critical_volume_fraction
    return riemann_hertz.solve(ch.continuum_k, rho_c, left=left, right=right)


def run_chain(cfg: CaseConfig, chain_cfg: ChainConfig, times):
    """Integrate the bead chain of the case; returns (chain, ChainResult)."""
    from ..chain.hertz_chain import Boundary, beads_from_volume_fraction, simulate, stable_time_step

    ch = _chain_of(cfg)
    m, init = cfg.material, cfg.initial
    ac = m.critical_volume_fraction
    aL, aR = init.left.volume_fraction, init.right.volume_fraction
    uL, uR = float(init.left.velocity), float(init.right.velocity)
    x0p = init.position
    lo = cfg.grid.lower[0] - chain_cfg.extend
    hi = cfg.grid.upper[0] + chain_cfg.extend
    x = beads_from_volume_fraction(lambda s: np.where(s < x0p, aL, aR), lo, hi, ch, ac)
    v = np.where(x < x0p, uL, uR)
    LL, LR = ch.D * ac / aL, ch.D * ac / aR
    bnd = Boundary(left=chain_cfg.left_end, right=chain_cfg.right_end, x_left=float(x[0] - LL), x_right=float(x[-1] + LR))
    sol = _exact(cfg)
    d_star = max(0.0, 1.0 - ac * m.grain_density / sol.density_star) if np.isfinite(sol.density_star) else 0.0
    d_max = max(1.0 - ac / aL, 1.0 - ac / aR, d_star)
    if d_max <= 0.0:
        raise CaseError("initial: no state is above material.critical_volume_fraction: the chain has no contacts")
    dt_max = stable_time_step(ch, 2.0 * d_max * ch.D, chain_cfg.dt_fraction)
    n_out = len(times) - 1
    T = float(times[-1])
    save_every = int(math.ceil(T / (n_out * dt_max)))
    dt = T / (n_out * save_every)
    res = simulate(ch, x, v, dt, n_out * save_every, save_every, bnd)
    return ch, res


def front_position(x, u, half):
    """Rightmost position where ``u`` falls through ``half`` (linear interpolation); NaN cells skipped."""
    ok = np.isfinite(u)
    x, u = np.asarray(x)[ok], np.asarray(u)[ok]
    above = np.nonzero(u > half)[0]
    if above.size == 0:
        return float("nan")
    j = int(above.max())
    if j + 1 >= u.size:
        return float(x[j])
    return float(x[j] + (u[j] - half) / (u[j] - u[j + 1]) * (x[j + 1] - x[j]))


def _plateau(sol, t, x0):
    left = sol.speeds.get("left_tail", sol.speeds.get("left_shock"))
    xa, xb = x0 + left * t, x0 + sol.speeds["right_shock"] * t
    w = xb - xa
    return xa + 0.2 * w, xb - 0.2 * w


def measure(ds) -> dict:
    """Front positions and plateau averages at the last snapshot (from the output Dataset)."""
    a = ds.attrs
    t = float(ds.time[-1])
    xa, xb = a["plateau_lower"], a["plateau_upper"]
    out = {}
    x, xc = ds.x.values, ds.x_chain.values
    mc = (x > xa) & (x < xb)
    mch = (xc > xa) & (xc < xb)
    out["front_exact"] = a["position"] + a["right_shock_speed"] * t
    out["front_continuum"] = float(ds.front_continuum[-1])
    out["front_chain"] = float(ds.front_chain[-1])
    for q, name in (("velocity", "velocity"), ("pressure", "pressure"), ("density", "density")):
        out[f"plateau_{q}_exact"] = a[f"{q}_star"]
        out[f"plateau_{q}_continuum"] = float(np.mean(ds[name].values[-1][mc]))
        out[f"plateau_{q}_chain"] = float(np.nanmean(ds[f"chain_{name}"].values[-1][mch]))
    # the rarefaction fan (quasi-static for the chain): mean |u - u_exact| / u*
    if "left_head_speed" in a:
        fa, fb = a["position"] + a["left_head_speed"] * t, a["position"] + a["left_tail_speed"] * t
        us = a["velocity_star"]
        fan = (x > fa) & (x < fb)
        fanc = (xc > fa) & (xc < fb)
        out["fan_velocity_error_continuum"] = float(np.mean(np.abs(ds.velocity.values[-1][fan] - ds.velocity_exact.values[-1][fan])) / us)
        out["fan_velocity_error_chain"] = float(
            np.nanmean(np.abs(ds.chain_velocity.values[-1][fanc] - ds.chain_velocity_exact.values[-1][fanc])) / us
        )
    # front speeds fitted over the last two thirds of the snapshots
    tt = ds.time.values
    fit = slice(max(1, len(tt) // 3), None)
    for who in ("continuum", "chain"):
        f = ds[f"front_{who}"].values
        ok = np.isfinite(f[fit])
        out[f"front_speed_{who}"] = float(np.polyfit(tt[fit][ok], f[fit][ok], 1)[0]) if ok.sum() >= 2 else float("nan")
    out["front_speed_exact"] = a["right_shock_speed"]
    return out


def compute(cfg: CaseConfig, chain_cfg: ChainConfig, progress: bool = False, resolved: dict | None = None):
    """Continuum, chain and exact solutions; returns the Dataset written to ``<name>.nc``."""
    import tomli_w
    import xarray as xr

    from .. import __version__, simulation
    from ..chain.hertz_chain import coarse_grain

    continuum_case = {k: v for k, v in (resolved or resolved_dict(cfg)).items() if k not in ("study", "chain")}
    ds_c = simulation.run(continuum_case, progress=progress, figures=False)
    times = ds_c.time.values
    if progress:
        print(f"chain_riemann: integrating the bead chain to t = {times[-1]:g} s", file=sys.stderr, flush=True)
    ch, res = run_chain(cfg, chain_cfg, times)
    if not np.allclose(res.times, times, rtol=1e-9, atol=1e-15 * times[-1]):
        raise RuntimeError("chain and continuum snapshot times differ")
    m = cfg.material
    lo, hi = cfg.grid.lower[0], cfg.grid.upper[0]
    n_cg = max(1, int(round((hi - lo) / (chain_cfg.grains_per_cell * ch.D))))
    edges = np.linspace(lo, hi, n_cg + 1)
    cg = coarse_grain(res, ch, edges, m.critical_volume_fraction, m.grain_density)

    sol = _exact(cfg)
    x0 = cfg.initial.position
    x, xc = ds_c.x.values, cg.x_centres
    (rL, uL), (rR, uR) = _states(cfg)

    def exact_at(xs, t):
        if t <= 0:
            rho = np.where(xs < x0, rL, rR)
            from ..exact.riemann_hertz import pressure

            return rho, np.where(xs < x0, uL, uR), pressure(rho, sol.k, sol.rho_c)
        return sol.sample(xs, t, x0=x0)

    ex_c = [exact_at(x, t) for t in times]
    ex_ch = [exact_at(xc, t) for t in times]
    us = sol.velocity_star
    half = 0.5 * us
    vel = ds_c.velocity.values
    fronts = {
        "front_continuum": [front_position(x, vel[i], half) for i in range(len(times))],
        "front_chain": [front_position(xc, cg.u[i], half) for i in range(len(times))],
        "front_exact": [x0 + sol.speeds["right_shock"] * t for t in times],
    }
    T = times[-1]
    pa, pb = _plateau(sol, T, x0)

    def var(dims, values, units, long_name):
        return (dims, np.asarray(values, dtype=float), {"units": units, "long_name": long_name})

    data = {
        "density": var(("time", "x"), ds_c.density.values, "kg m-3", "continuum bulk density"),
        "velocity": var(("time", "x"), vel, "m s-1", "continuum velocity"),
        "pressure": var(("time", "x"), ds_c.pressure.values, "Pa", "continuum contact pressure"),
        "volume_fraction": var(("time", "x"), ds_c.volume_fraction.values, "1", "continuum volume fraction"),
        "density_exact": var(("time", "x"), [e[0] for e in ex_c], "kg m-3", "exact bulk density"),
        "velocity_exact": var(("time", "x"), [e[1] for e in ex_c], "m s-1", "exact velocity"),
        "pressure_exact": var(("time", "x"), [e[2] for e in ex_c], "Pa", "exact contact pressure"),
        "chain_density": var(("time", "x_chain"), cg.rho, "kg m-3", "coarse-grained chain bulk density"),
        "chain_velocity": var(("time", "x_chain"), cg.u, "m s-1", "coarse-grained chain velocity"),
        "chain_pressure": var(("time", "x_chain"), cg.p, "Pa", "coarse-grained chain contact pressure"),
        "chain_volume_fraction": var(("time", "x_chain"), cg.alpha, "1", "coarse-grained chain volume fraction"),
        "chain_velocity_exact": var(("time", "x_chain"), [e[1] for e in ex_ch], "m s-1", "exact velocity on chain cells"),
        "bead_position": var(("time", "bead"), res.positions, "m", "bead centre"),
        "bead_velocity": var(("time", "bead"), res.velocities, "m s-1", "bead velocity"),
    }
    for k, v in fronts.items():
        data[k] = var(("time",), v, "m", f"right front position ({k[6:]}): velocity = u*/2")
    coords = {
        "time": ("time", times, {"units": "s", "long_name": "time"}),
        "x": ("x", x, {"units": "m", "long_name": "continuum cell centre"}),
        "x_chain": ("x_chain", xc, {"units": "m", "long_name": "coarse-graining cell centre"}),
        "bead": ("bead", np.arange(res.n_beads), {"units": "1", "long_name": "bead index"}),
    }
    attrs = {
        "title": f"hertzflow study chain_riemann: {cfg.name}",
        "study": "chain_riemann",
        "case_name": cfg.name,
        "case": tomli_w.dumps(resolved if resolved is not None else resolved_dict(cfg)),
        "hertzflow_version": __version__,
        "position": float(x0),
        "density_star": float(sol.density_star),
        "velocity_star": float(us),
        "pressure_star": float(sol.pressure_star),
        "right_shock_speed": float(sol.speeds["right_shock"]),
        "plateau_lower": float(pa),
        "plateau_upper": float(pb),
        "grain_diameter": ch.D,
        "coarse_cell_width": float(edges[1] - edges[0]),
        "chain_time_step": res.dt,
        "chain_beads": res.n_beads,
        "chain_left_end": chain_cfg.left_end,
        "chain_right_end": chain_cfg.right_end,
        "Conventions": "CF-1.10",
    }
    for key in ("left_head", "left_tail", "left_shock"):
        if key in sol.speeds:
            attrs[f"{key}_speed"] = float(sol.speeds[key])
    ds = xr.Dataset(data, coords=coords, attrs=attrs)
    ds.attrs.update({k: float(v) for k, v in measure(ds).items()})
    return ds


def format_summary(ds) -> str:
    a = ds.attrs
    t = float(ds.time[-1])
    rel = lambda v, ref: v / ref - 1  # noqa: E731
    lines = [
        f"{a['case_name']}: Riemann problem at t = {t:g} s, continuum vs bead chain "
        f"({a['chain_beads']} beads, coarse cells {a['coarse_cell_width']:.3g} m)",
        f"{'':22s} {'exact':>12} {'continuum':>12} {'chain':>12} {'cont/ex-1':>10} {'chain/cont-1':>12}",
    ]
    rows = [
        ("front position [m]", "front"),
        ("front speed [m/s]", "front_speed"),
        ("plateau u [m/s]", "plateau_velocity"),
        ("plateau p [Pa]", "plateau_pressure"),
        ("plateau rho [kg/m3]", "plateau_density"),
    ]
    for label, key in rows:
        e, c, h = a[f"{key}_exact"], a[f"{key}_continuum"], a[f"{key}_chain"]
        if key == "front":  # compare distances travelled from the initial discontinuity
            lines.append(f"{'front position [m]':22s} {e:12.6g} {c:12.6g} {h:12.6g}")
            label, (e, c, h) = "front travel [m]", (v - a["position"] for v in (e, c, h))
        lines.append(f"{label:22s} {e:12.6g} {c:12.6g} {h:12.6g} {rel(c, e):+10.2e} {rel(h, c):+12.2e}")
    if "fan_velocity_error_chain" in a:
        lines.append(
            f"rarefaction: mean |u - u_exact|/u*: continuum {a['fan_velocity_error_continuum']:.2e}, "
            f"chain {a['fan_velocity_error_chain']:.2e}"
        )
    return "\n".join(lines)


def figure(ds, path):
    """Density, velocity, contact pressure at the end time; front position against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a = ds.attrs
    t = float(ds.time[-1])
    fig, axes = plt.subplots(4, 1, figsize=(8.0, 11.0), gridspec_kw={"height_ratios": [1, 1, 1, 0.8]})
    x, xc = ds.x.values, ds.x_chain.values
    labels = [("density", r"$\rho$ [kg/m$^3$]"), ("velocity", r"$u$ [m/s]"), ("pressure", r"contact pressure $p_c$ [Pa]")]
    for ax, (n, lab) in zip(axes[:3], labels):
        if n == "velocity":
            ax.plot(ds.bead_position.values[-1], ds.bead_velocity.values[-1], ".", ms=1.5, color="0.75", label="beads", zorder=0)
        ax.plot(xc, ds[f"chain_{n}"].values[-1], "-", lw=0.8, color="C1", marker="o", ms=2, label=f"bead chain, coarse-grained ({a['coarse_cell_width']:.2g} m cells)")
        ax.plot(x, ds[n].values[-1], "-", lw=2.2, color="C0", alpha=0.8, label="continuum (hertzflow)")
        ax.plot(x, ds[f"{n}_exact"].values[-1], "--", lw=0.9, color="k", label="exact")
        ax.axvspan(a["plateau_lower"], a["plateau_upper"], color="C2", alpha=0.07, lw=0)
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7.5, loc="upper right")
    axes[2].set_xlabel("x [m]")
    for ax in axes[:2]:
        ax.sharex(axes[2])
        plt.setp(ax.get_xticklabels(), visible=False)
    ax = axes[3]
    ms = ds.time.values * 1e3
    ax.plot(ms, ds.front_exact, "-", color="k", lw=1.0, label="exact shock")
    ax.plot(ms, ds.front_continuum, "o", mfc="none", color="C0", label="continuum")
    ax.plot(ms, ds.front_chain, "x", color="C1", label="bead chain")
    ax.set_xlabel("t [ms]")
    ax.set_ylabel("front (u = u*/2) [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7.5)
    fig.suptitle(
        f"{a['case_name']}: t = {t * 1e3:.3g} ms; front (u = u*/2): chain {a['front_chain']:.3g} m, continuum "
        f"{a['front_continuum']:.3g} m, exact {a['front_exact']:.3g} m\nplateau (shaded) chain/continuum - 1: "
        f"u {a['plateau_velocity_chain'] / a['plateau_velocity_continuum'] - 1:+.1%}, "
        f"p {a['plateau_pressure_chain'] / a['plateau_pressure_continuum'] - 1:+.1%}, "
        f"rho {a['plateau_density_chain'] / a['plateau_density_continuum'] - 1:+.2%}",
        fontsize=8.5,
    )
    return save_figure(fig, path)


def write_outputs(ds, output_dir) -> list[Path]:
    return write_study_outputs(ds, output_dir, figure)


def run(case, overrides=None, output=None, progress: bool = False):
    """Python entry point: validate, compute, optionally write; returns the Dataset."""
    cfg, chain_cfg, resolved = load(case, overrides)
    ds = compute(cfg, chain_cfg, progress=progress, resolved=resolved)
    if output is not None:
        write_outputs(ds, output)
    return ds


@register_study("chain_riemann")
def main(case_path, overrides, output_dir: Path, progress: bool = False) -> int:
    cfg, chain_cfg, resolved = load(case_path, overrides)  # validates before any compute
    ds = compute(cfg, chain_cfg, progress=progress, resolved=resolved)
    paths = write_outputs(ds, output_dir)
    print(format_summary(ds))
    for p in paths:
        print(f"wrote {p}")
    return 0
