"""Study ``wave_speed``: sound and shock speeds of the continuum against the bead chain.

A case file with ``study = "wave_speed"`` (``examples/wave_speed_1d.toml``)
compares, for a precompressed chain of Hertzian beads and the continuum that
model.md section 1 builds from it:

Sound part (``[sound]``), for each static force ``F0`` in ``forces``:

* ``continuum_speed``: a small right-going Gaussian simple wave (initial
  condition ``pulse``) on the uniform state ``alpha0 = alpha_c / (1 - delta0)``,
  ``delta0 = (F0/K)^(2/3) / D``, in a periodic domain, solved by hertzflow; the
  speed is the least-squares slope of the centroid of the density excess
  ``rho - rho0`` (window of +-5 pulse widths around the peak) over the
  snapshots.  ``continuum_peak_speed`` is the same from the peak position
  refined by a parabola through the three largest cells (sub-cell accuracy).
  The pulse amplitude is given as the relative extra *overlap* ``amplitude =
  d delta / delta0`` (the same meaning as in the chain), i.e. a relative
  volume-fraction amplitude ``amplitude * delta0 / (1 - delta0)``: at small
  forces ``delta0`` is ~1e-5, so a fixed alpha amplitude would not be a small
  wave at all.
* ``formula_speed``: ``c0 = L sqrt(k_lin/m)``, ``L = D (1 - delta0)``,
  ``k_lin = (3/2) K^(2/3) F0^(1/3)`` (``materials.grains.chain_sound_speed``);
  the continuum sound speed is exactly this (model.md).
* ``chain_speed``: the discrete ring, ``analysis.chain_measure.chain_wave_speed``.
* ``coste_speed``: the small-deformation law ``c = D sqrt(3/2) K^(1/3)
  F0^(1/6) / sqrt(m)`` (Coste, Falcon & Fauve, Phys. Rev. E 56, 6104, 1997,
  their long-wave sound speed of a chain of beads of diameter ``2R = D``
  under the static force ``F0``, with the spacing taken as ``D``).  It is the
  formula without the factor ``(1 - delta0)``; the form was not checked
  against the paper's text here (only its abstract was at hand).

Shock part (``[shock]``), on the state precompressed by ``reference_force``
``F0``, for each downstream/upstream force ratio ``r`` in ``force_ratios``:
the piston velocity ``v`` that gives the downstream force ``F1 = r F0`` by
Rankine-Hugoniot (``v^2 = (p1 - p0)(1/rho0 - 1/rho1)``), then

* ``rh_shock_speed``: the Rankine-Hugoniot shock speed
  (``analysis.chain_measure.continuum_piston_shock_speed``);
* ``continuum_shock_speed``: hertzflow with ``x_lower = {type = "velocity",
  value = v}``; the shock position is where the density crosses
  ``(rho0 + rho1)/2`` (linear interpolation), fitted over the last three
  quarters of the snapshots;
* ``chain_mean_front_speed``, ``chain_momentum_front_speed``,
  ``chain_leading_front_speed``, ``chain_leading_peak_force``: the chain
  pushed by the same piston (``chain_measure.chain_shock_speed``);
* ``nesterenko_speed``: Nesterenko's solitary-wave speed for the chain's
  measured leading peak force on ``F0``.

Outputs: ``<name>.nc`` (dimensions ``force`` and ``force_ratio``) and
``<name>.png``; a table on stdout.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated

import numpy as np
import pydantic
from pydantic import Field, model_validator

from ..io.config import (
    CaseError,
    HertzMaterialConfig,
    NumericsConfig,
    _one_line,
    _Strict,
    read_case,
    resolved as resolved_dict,  # the local name `resolved` is the caller's dict
)
from . import register_study, write_study_outputs
from ..io.figures import save_figure

__all__ = ["WaveSpeedStudy", "load", "compute", "run", "write_outputs", "format_table"]

Positive = Annotated[float, Field(gt=0)]


# --------------------------------------------------------------------------- configuration


class SoundConfig(_Strict):
    """``[sound]``: the small-pulse wave speed against the static force."""

    forces: Annotated[list[Positive], Field(min_length=2)] = Field(
        default_factory=lambda: [1.0, 10.0, 100.0, 1e3, 1e4], description="static contact forces F0 [N]"
    )
    amplitude: Annotated[float, Field(gt=0, le=0.05)] = Field(
        1e-3, description="pulse amplitude as relative extra overlap d(delta)/delta0 [-] (continuum and chain)"
    )
    width: Positive = Field(0.5, description="continuum pulse half-width w, alpha excess ~ exp(-(x/w)^2) [m]")
    domain: Positive = Field(20.0, description="length of the periodic continuum domain [m]")
    cells: Annotated[int, Field(ge=16)] = Field(400, description="continuum cells")
    travel: Positive = Field(10.0, description="distance the continuum pulse travels [m]")
    outputs: Annotated[int, Field(ge=3, le=10000)] = Field(20, description="continuum snapshots fitted")
    cfl: Annotated[float, Field(gt=0, le=1)] = Field(0.8, description="Courant number")
    chain_beads: Annotated[int, Field(ge=20)] = Field(400, description="beads in the chain ring")
    chain_pulse_width: Positive = Field(25.0, description="chain pulse width (Gaussian sigma) [beads]")
    chain_travel: Positive = Field(150.0, description="distance the chain pulse travels [beads]")

    @model_validator(mode="after")
    def _fits(self):
        if 10.0 * self.width + self.travel > self.domain:
            raise ValueError(
                f"sound.domain = {self.domain}: must hold the pulse and its travel, "
                f">= 10 * sound.width + sound.travel = {10.0 * self.width + self.travel:g} m"
            )
        if self.domain / self.cells > 0.5 * self.width:
            raise ValueError(
                f"sound.cells = {self.cells}: the pulse needs >= 2 cells per width, "
                f"cells >= {math.ceil(2 * self.domain / self.width)}"
            )
        need = self.chain_beads / 4.0 + self.chain_travel + 4.0 * self.chain_pulse_width
        if need > self.chain_beads:
            raise ValueError(
                f"sound.chain_beads = {self.chain_beads}: the ring must hold the pulse and its travel, "
                f"chain_beads/4 + chain_travel + 4 chain_pulse_width = {need:g} <= chain_beads"
            )
        return self


class ShockConfig(_Strict):
    """``[shock]``: piston-driven shocks into the state held at ``reference_force``."""

    reference_force: Positive = Field(1e3, description="upstream static force F0 [N]")
    force_ratios: Annotated[list[Annotated[float, Field(gt=1)]], Field(min_length=1)] = Field(
        default_factory=lambda: [1.25, 1.5, 2.0, 4.0, 8.0], description="downstream/upstream force F1/F0 (> 1)"
    )
    domain: Positive = Field(20.0, description="continuum domain length [m]")
    cells: Annotated[int, Field(ge=16)] = Field(1000, description="continuum cells")
    outputs: Annotated[int, Field(ge=4, le=10000)] = Field(20, description="continuum snapshots")
    cfl: Annotated[float, Field(gt=0, le=1)] = Field(0.8, description="Courant number")
    chain_beads: Annotated[int, Field(ge=100)] = Field(600, description="beads in the piston-driven chain")


class WaveSpeedStudy(_Strict):
    study: str
    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]+$")]
    description: str = ""
    material: HertzMaterialConfig
    numerics: NumericsConfig = NumericsConfig()
    sound: SoundConfig = SoundConfig()
    shock: ShockConfig = ShockConfig()

    @model_validator(mode="after")
    def _checks(self):
        if self.study != "wave_speed":
            raise ValueError(f"study = {self.study!r}: this loader reads study = 'wave_speed'")
        if self.material.energy != "barotropic":
            raise ValueError(
                f"material.energy = {self.material.energy!r}: the wave_speed study needs 'barotropic' "
                "(the chain and Rankine-Hugoniot references are barotropic)"
            )
        if self.numerics.precision != "float64":
            raise ValueError(
                f"numerics.precision = {self.numerics.precision!r}: the wave_speed study needs 'float64' "
                "(at small forces the pulse is a ~1e-9 relative density change)"
            )
        return self


def load(case_path, overrides=None) -> tuple[WaveSpeedStudy, dict]:
    """Validate a ``wave_speed`` case; returns (config, resolved dict). Raises :class:`CaseError`."""
    data = read_case(case_path, overrides)
    try:
        cfg = WaveSpeedStudy.model_validate(data)
    except pydantic.ValidationError as err:
        raise CaseError(_one_line(err, data)) from None
    return cfg, resolved_dict(cfg)


# --------------------------------------------------------------------------- physics helpers


def _chain(mat: HertzMaterialConfig):
    from ..chain.hertz_chain import HertzChain

    return HertzChain.from_grains(mat.grain_density, mat.grain_diameter, mat.young_modulus, mat.poisson_ratio)


def coste_speed(K: float, m: float, D: float, F0: float) -> float:
    """Small-deformation Hertz-chain sound speed ``D sqrt(3/2) K^(1/3) F0^(1/6) / sqrt(m)`` [m/s].

    The long-wave limit of the chain linearised about ``F0`` with the spacing
    taken as ``D`` (Coste, Falcon & Fauve 1997); ``chain_sound_speed`` is this
    times ``1 - delta0``.
    """
    return D * math.sqrt(1.5) * K ** (1.0 / 3.0) * F0 ** (1.0 / 6.0) / math.sqrt(m)


def _mat_dict(mat: HertzMaterialConfig) -> dict:
    return resolved_dict(mat)


def _base_case(cfg: WaveSpeedStudy, name: str) -> dict:
    return {
        "name": name,
        "material": _mat_dict(cfg.material),
        "numerics": resolved_dict(cfg.numerics),
        "output": {"figures": False, "exact": False},
    }


def _pulse_position(x, excess, width, period):
    """Centroid (window +-5 w around the peak, periodic) and parabolic peak of ``excess``."""
    dx = x[1] - x[0]
    k = int(np.argmax(excess))
    n = x.size
    half = int(math.ceil(5.0 * width / dx))
    idx = np.arange(k - half, k + half + 1)
    xs = x[k] + (idx - k) * dx  # unwrapped positions
    w = excess[idx % n]
    centroid = float(np.sum(w * xs) / np.sum(w))
    y0, y1, y2 = excess[(k - 1) % n], excess[k], excess[(k + 1) % n]
    peak = float(x[k] + 0.5 * (y0 - y2) / (y0 - 2.0 * y1 + y2) * dx)
    return centroid, peak


def _unwrap(pos, period):
    pos = np.asarray(pos, dtype=float)
    return np.concatenate([[pos[0]], pos[0] + np.cumsum((np.diff(pos) + 0.5 * period) % period - 0.5 * period)])


def continuum_sound_speed(cfg: WaveSpeedStudy, F0: float) -> dict:
    """Pulse speed of the continuum on the state held at ``F0`` (see module docstring)."""
    from .. import simulation
    from ..materials.grains import chain_sound_speed

    s = cfg.sound
    mat = cfg.material
    ch = _chain(mat)
    delta0 = float(ch.overlap(F0)) / ch.D
    alpha0 = mat.critical_volume_fraction / (1.0 - delta0)
    c0 = chain_sound_speed(ch.K, ch.m, ch.D, F0)
    case = _base_case(cfg, "wave_speed_pulse")
    case.update(
        grid={"lower": [0.0], "upper": [s.domain], "cells": [s.cells]},
        time={"end": s.travel / c0, "outputs": s.outputs, "cfl": s.cfl},
        boundary={"x_lower": "periodic", "x_upper": "periodic"},
        initial={
            "type": "pulse",
            "state": {"volume_fraction": alpha0, "velocity": 0.0},
            "amplitude": s.amplitude * delta0 / (1.0 - delta0),
            "center": 5.0 * s.width,
            "width": s.width,
        },
    )
    ds = simulation.run(case)
    x = ds.x.values
    rho0 = mat.grain_density * alpha0
    cen, peak = zip(*(_pulse_position(x, r - rho0, s.width, s.domain) for r in ds.density.values))
    t = ds.time.values
    cen, peak = _unwrap(cen, s.domain), _unwrap(peak, s.domain)
    return {
        "speed": float(np.polyfit(t, cen, 1)[0]),
        "peak_speed": float(np.polyfit(t, peak, 1)[0]),
        "delta": delta0,
        "alpha": alpha0,
        "formula": c0,
    }


def continuum_shock(cfg: WaveSpeedStudy, ratio: float) -> dict:
    """Piston shock of the continuum giving ``F1 = ratio * F0``; measured and RH speeds."""
    from .. import simulation
    from ..analysis.chain_measure import continuum_piston_shock_state

    sh = cfg.shock
    mat = cfg.material
    ch = _chain(mat)
    k = ch.continuum_k
    rho_c = mat.grain_density * mat.critical_volume_fraction
    F0 = sh.reference_force
    d0 = float(ch.overlap(F0)) / ch.D
    d1 = float(ch.overlap(ratio * F0)) / ch.D
    if d1 >= 1.0:
        raise CaseError(f"shock.force_ratios: {ratio:g} * reference_force exceeds the Hertz law's range (overlap >= D)")
    rho0, rho1 = rho_c / (1.0 - d0), rho_c / (1.0 - d1)
    p = lambda d: 2.5 * k * rho_c * d**1.5  # noqa: E731
    v = math.sqrt((p(d1) - p(d0)) * (1.0 / rho0 - 1.0 / rho1))
    rho1_rh, _, s_rh = continuum_piston_shock_state(k, rho_c, rho0, v)
    case = _base_case(cfg, "wave_speed_shock")
    case.update(
        grid={"lower": [0.0], "upper": [sh.domain], "cells": [sh.cells]},
        time={"end": 0.8 * sh.domain / s_rh, "outputs": sh.outputs, "cfl": sh.cfl},
        boundary={"x_lower": {"type": "velocity", "value": v}, "x_upper": "transmissive"},
        initial={"type": "uniform", "state": {"volume_fraction": mat.critical_volume_fraction / (1.0 - d0), "velocity": 0.0}},
    )
    ds = simulation.run(case)
    x = ds.x.values
    half = 0.5 * (rho0 + rho1_rh)
    pos = []
    for r in ds.density.values[1:]:
        j = int(np.nonzero(r > half)[0].max())
        pos.append(x[j] + (r[j] - half) / (r[j] - r[j + 1]) * (x[j + 1] - x[j]))
    t = ds.time.values[1:]
    fit = slice(len(t) // 4, None)
    return {
        "piston_velocity": v,
        "rh_speed": s_rh,
        "speed": float(np.polyfit(t[fit], np.asarray(pos)[fit], 1)[0]),
        "downstream_density": rho1_rh,
        "downstream_force": float(ch.force(d1 * ch.D)),
    }


# --------------------------------------------------------------------------- the study


def compute(cfg: WaveSpeedStudy, progress: bool = False, resolved: dict | None = None):
    """Run every measurement; returns the ``xarray.Dataset`` written to ``<name>.nc``."""
    import tomli_w
    import xarray as xr

    from .. import __version__
    from ..analysis.chain_measure import chain_shock_speed, chain_wave_speed, nesterenko_solitary_speed_chain
    from ..materials.grains import chain_sound_speed

    def say(msg):
        if progress:
            print(msg, file=sys.stderr, flush=True)

    ch = _chain(cfg.material)
    s = cfg.sound
    forces = np.asarray(s.forces, dtype=float)
    rows = []
    for F0 in forces:
        cont = continuum_sound_speed(cfg, float(F0))
        chain = chain_wave_speed(
            ch, float(F0), n_beads=s.chain_beads, pulse_width=s.chain_pulse_width,
            amplitude=s.amplitude, travel=s.chain_travel,
        )
        rows.append(
            dict(
                continuum_speed=cont["speed"],
                continuum_peak_speed=cont["peak_speed"],
                chain_speed=chain.speed,
                formula_speed=chain_sound_speed(ch.K, ch.m, ch.D, float(F0)),
                coste_speed=coste_speed(ch.K, ch.m, ch.D, float(F0)),
                overlap_ratio=cont["delta"],
                volume_fraction=cont["alpha"],
            )
        )
        say(f"wave_speed: F0 = {F0:g} N: continuum {cont['speed']:.6g} m/s, chain {chain.speed:.6g} m/s")

    sh = cfg.shock
    F0s = sh.reference_force
    ratios = np.asarray(sh.force_ratios, dtype=float)
    srows = []
    for r in ratios:
        cs = continuum_shock(cfg, float(r))
        m = chain_shock_speed(ch, F0s, cs["piston_velocity"], n_beads=sh.chain_beads)
        srows.append(
            dict(
                piston_velocity=cs["piston_velocity"],
                rh_shock_speed=cs["rh_speed"],
                continuum_shock_speed=cs["speed"],
                chain_mean_front_speed=m.mean_front_speed,
                chain_momentum_front_speed=m.momentum_front_speed,
                chain_leading_front_speed=m.leading_front_speed,
                chain_leading_peak_force=m.leading_peak_force,
                nesterenko_speed=nesterenko_solitary_speed_chain(ch, m.leading_peak_force, F0s),
                downstream_force=cs["downstream_force"],
                chain_downstream_force=m.downstream_force,
            )
        )
        say(f"wave_speed: F1/F0 = {r:g}: continuum shock {cs['speed']:.6g} m/s, chain mean front {m.mean_front_speed:.6g} m/s")

    units = {
        "continuum_speed": ("m s-1", "continuum pulse speed (density-excess centroid)"),
        "continuum_peak_speed": ("m s-1", "continuum pulse speed (parabolic peak)"),
        "chain_speed": ("m s-1", "discrete chain pulse speed"),
        "formula_speed": ("m s-1", "c0 = L sqrt(k_lin/m), L = D (1 - delta0)"),
        "coste_speed": ("m s-1", "Coste et al. law D sqrt(3/2) K^(1/3) F0^(1/6) / sqrt(m)"),
        "overlap_ratio": ("1", "static overlap over diameter delta0"),
        "volume_fraction": ("1", "volume fraction alpha0 = alpha_c/(1 - delta0)"),
        "piston_velocity": ("m s-1", "piston velocity"),
        "rh_shock_speed": ("m s-1", "Rankine-Hugoniot shock speed (barotropic continuum)"),
        "continuum_shock_speed": ("m s-1", "continuum numerical shock speed"),
        "chain_mean_front_speed": ("m s-1", "chain mean (smoothed overlap) front speed"),
        "chain_momentum_front_speed": ("m s-1", "chain momentum-equivalent front speed"),
        "chain_leading_front_speed": ("m s-1", "chain leading (solitary-like) front speed"),
        "chain_leading_peak_force": ("N", "largest contact force in the chain (leading wave)"),
        "nesterenko_speed": ("m s-1", "Nesterenko solitary-wave speed for the leading peak force"),
        "downstream_force": ("N", "continuum downstream contact force F1"),
        "chain_downstream_force": ("N", "chain mean contact force next to the piston"),
    }
    data = {}
    for name in rows[0]:
        data[name] = ("force", np.array([r[name] for r in rows]), dict(zip(("units", "long_name"), units[name])))
    for name in srows[0]:
        data[name] = ("force_ratio", np.array([r[name] for r in srows]), dict(zip(("units", "long_name"), units[name])))
    coords = {
        "force": ("force", forces, {"units": "N", "long_name": "static contact force F0"}),
        "force_ratio": ("force_ratio", ratios, {"units": "1", "long_name": "downstream/upstream contact force F1/F0"}),
    }
    slope = lambda c: float(np.polyfit(np.log(forces), np.log(c), 1)[0])  # noqa: E731
    attrs = {
        "title": f"hertzflow study wave_speed: {cfg.name}",
        "study": "wave_speed",
        "case_name": cfg.name,
        "case": tomli_w.dumps(resolved if resolved is not None else resolved_dict(cfg)),
        "hertzflow_version": __version__,
        "reference_force": float(F0s),
        "reference_force_units": "N",
        "reference_sound_speed": chain_sound_speed(ch.K, ch.m, ch.D, F0s),
        "hertz_constant_K": ch.K,
        "grain_mass": ch.m,
        "grain_diameter": ch.D,
        "slope_continuum": slope([r["continuum_speed"] for r in rows]),
        "slope_chain": slope([r["chain_speed"] for r in rows]),
        "slope_formula": slope([r["formula_speed"] for r in rows]),
        "slope_coste": slope([r["coste_speed"] for r in rows]),
        "Conventions": "CF-1.10",
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def format_table(ds) -> str:
    lines = [
        f"{ds.attrs['case_name']}: sound speed vs static force",
        f"{'F0 [N]':>9} {'delta0':>10} {'continuum':>10} {'peak':>10} {'chain':>10} {'formula':>10} {'Coste':>10}"
        f" {'cont/f-1':>10} {'chain/f-1':>10}",
    ]
    for i, F in enumerate(ds.force.values):
        g = lambda n: float(ds[n].values[i])  # noqa: E731
        f = g("formula_speed")
        lines.append(
            f"{F:9.3g} {g('overlap_ratio'):10.3e} {g('continuum_speed'):10.3f} {g('continuum_peak_speed'):10.3f}"
            f" {g('chain_speed'):10.3f} {f:10.3f} {g('coste_speed'):10.3f}"
            f" {g('continuum_speed') / f - 1:+10.2e} {g('chain_speed') / f - 1:+10.2e}"
        )
    a = ds.attrs
    lines.append(
        f"log-log slope (1/6 = 0.166667): continuum {a['slope_continuum']:.6f}, chain {a['slope_chain']:.6f}, "
        f"formula {a['slope_formula']:.6f}, Coste {a['slope_coste']:.6f}"
    )
    lines.append(
        f"shock speed vs amplitude, F0 = {a['reference_force']:g} N (c0 = {a['reference_sound_speed']:.3f} m/s)"
    )
    lines.append(
        f"{'F1/F0':>7} {'v [m/s]':>9} {'RH':>9} {'continuum':>10} {'chain mean':>10} {'chain mom':>10}"
        f" {'cont/RH-1':>10} {'mean/RH-1':>10} {'mom/RH-1':>10} {'Fm/F0':>7} {'lead':>9} {'Nesterenko':>10}"
    )
    for i, r in enumerate(ds.force_ratio.values):
        g = lambda n: float(ds[n].values[i])  # noqa: E731
        rh = g("rh_shock_speed")
        lines.append(
            f"{r:7.3g} {g('piston_velocity'):9.4g} {rh:9.3f} {g('continuum_shock_speed'):10.3f}"
            f" {g('chain_mean_front_speed'):10.3f} {g('chain_momentum_front_speed'):10.3f}"
            f" {g('continuum_shock_speed') / rh - 1:+10.2e} {g('chain_mean_front_speed') / rh - 1:+10.2e}"
            f" {g('chain_momentum_front_speed') / rh - 1:+10.2e} {g('chain_leading_peak_force') / a['reference_force']:7.3g}"
            f" {g('chain_leading_front_speed'):9.3f} {g('nesterenko_speed'):10.3f}"
        )
    return "\n".join(lines)


def figure(ds, path, cfg: WaveSpeedStudy | None = None):
    """Two panels: log-log sound speed vs force; shock speed vs amplitude."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..analysis.chain_measure import nesterenko_solitary_speed

    F = ds.force.values
    fig = plt.figure(figsize=(11.5, 5.6))
    gs = fig.add_gridspec(2, 2, height_ratios=[3, 1.2])
    a1 = fig.add_subplot(gs[0, 0])
    a3 = fig.add_subplot(gs[1, 0], sharex=a1)
    a2 = fig.add_subplot(gs[:, 1])
    Ff = np.logspace(np.log10(F.min()) - 0.3, np.log10(F.max()) + 0.3, 200)
    K, m = ds.attrs["hertz_constant_K"], ds.attrs["grain_mass"]
    D = ds.attrs["grain_diameter"]
    coste = D * math.sqrt(1.5) * K ** (1 / 3) * Ff ** (1 / 6) / math.sqrt(m)
    delta = (Ff / K) ** (2 / 3) / D
    a1.loglog(Ff, coste * (1 - delta), "-", color="k", lw=1.2, label=r"$c_0 = L\sqrt{k_{lin}/m}$ (formula)")
    a1.loglog(Ff, coste, "--", color="C3", lw=1.0, label=r"Coste et al.: $D\sqrt{3/2}K^{1/3}F_0^{1/6}/\sqrt{m}$")
    a1.loglog(F, ds.continuum_speed, "o", ms=7, mfc="none", color="C0", label="continuum (hertzflow pulse)")
    a1.loglog(F, ds.chain_speed, "x", ms=7, color="C1", label="bead chain")
    a1.set_ylabel("sound speed [m/s]")
    plt.setp(a1.get_xticklabels(), visible=False)
    f = ds.formula_speed.values
    a3.semilogx(Ff, 100 * (1 / (1 - delta) - 1), "--", color="C3", lw=1.0)
    a3.semilogx(F, 100 * (ds.continuum_speed.values / f - 1), "o", ms=6, mfc="none", color="C0")
    a3.semilogx(F, 100 * (ds.chain_speed.values / f - 1), "x", ms=6, color="C1")
    a3.axhline(0.0, color="k", lw=1.0)
    a3.set_xlabel(r"static force $F_0$ [N]")
    a3.set_ylabel("speed/formula - 1 [%]", fontsize=8)
    a3.grid(alpha=0.3, which="both")
    a1.set_title(f"sound speed: slope continuum {ds.attrs['slope_continuum']:.4f} (1/6 = 0.1667)", fontsize=9)
    a1.grid(alpha=0.3, which="both")
    a1.legend(fontsize=8)

    r = ds.force_ratio.values
    F0 = ds.attrs["reference_force"]
    c0 = ds.attrs["reference_sound_speed"]
    # Rankine-Hugoniot curve
    rr = np.logspace(0.0, np.log10(max(r.max(), (ds.chain_leading_peak_force.values / F0).max()) * 1.2), 120)[1:]
    from ..analysis.chain_measure import continuum_piston_shock_state

    kcont = 0.4 * K * D**2.5 / m
    d0 = (F0 / K) ** (2 / 3) / D
    rh = []
    for q in rr:
        d1 = (q * F0 / K) ** (2 / 3) / D
        v = math.sqrt(2.5 * kcont * (d1**1.5 - d0**1.5) * (d1 - d0))
        rh.append(continuum_piston_shock_state(kcont, 1.0, 1.0 / (1 - d0), v)[2])
    nest = [nesterenko_solitary_speed(c0, q * F0, F0) for q in rr]
    a2.semilogx(rr, rh, "-", color="k", lw=1.2, label="Rankine-Hugoniot (continuum), vs $F_1/F_0$")
    a2.semilogx(rr, nest, "--", color="C3", lw=1.0, label="Nesterenko solitary wave, vs $F_m/F_0$")
    a2.semilogx(r, ds.continuum_shock_speed, "o", ms=7, mfc="none", color="C0", label="continuum shock (hertzflow)")
    a2.semilogx(r, ds.chain_mean_front_speed, "x", ms=7, color="C1", label="chain mean front")
    a2.semilogx(r, ds.chain_momentum_front_speed, "+", ms=8, color="C2", label="chain momentum front")
    a2.semilogx(ds.chain_leading_peak_force.values / F0, ds.chain_leading_front_speed, "^", ms=6, mfc="none",
                color="C4", label="chain leading front, at its peak $F_m/F_0$")
    a2.axhline(c0, color="0.6", lw=0.8, ls=":")
    a2.set_xlabel(r"amplitude: $F_1/F_0$ (shock) or $F_m/F_0$ (solitary wave)")
    a2.set_ylabel("front speed [m/s]")
    a2.set_title(f"shocks on $F_0$ = {F0:g} N ($c_0$ = {c0:.1f} m/s, dotted)", fontsize=9)
    a2.grid(alpha=0.3, which="both")
    a2.legend(fontsize=7.5)
    fig.suptitle(f"{ds.attrs['case_name']}: continuum vs Hertz bead chain", fontsize=10)
    return save_figure(fig, path)


def write_outputs(ds, output_dir) -> list[Path]:
    return write_study_outputs(ds, output_dir, figure)


def run(case, overrides=None, output=None, progress: bool = False):
    """Python entry point: validate, compute, optionally write; returns the Dataset."""
    cfg, resolved = load(case, overrides)
    ds = compute(cfg, progress=progress, resolved=resolved)
    if output is not None:
        write_outputs(ds, output)
    return ds


@register_study("wave_speed")
def main(case_path, overrides, output_dir: Path, progress: bool = False) -> int:
    cfg, resolved = load(case_path, overrides)  # validates before any compute
    ds = compute(cfg, progress=progress, resolved=resolved)
    paths = write_outputs(ds, output_dir)
    print(format_table(ds))
    for p in paths:
        print(f"wrote {p}")
    return 0
