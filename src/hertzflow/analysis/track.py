"""A railway track loaded through sleepers (model.md section 4): what the sensors saw.

From a result ``Dataset`` of a case whose boundary has a ``sleepers`` face:

* **arrival time** at each probe.  The pressure ``p(t)`` of the probe (sampled
  at every time step) is compared with a *baseline* ``p_0``; the arrival is the
  first time at which ``p(t) - p_0`` exceeds ``fraction`` (default 5 %) of the
  largest increase ``max_t (p - p_0)`` over the search window, interpolated
  linearly between the two samples that straddle that level.  Two windows:

  - ``first_arrival_time``: from ``t = 0`` with ``p_0 = p(t = 0)`` (the rest
    state), the largest increase taken up to the end of the window below: the
    first disturbance, whichever sleeper it came from (under a passing train,
    usually the sleeper *before* the one above the sensor);
  - ``arrival_time``: from the *onset* of the sleeper above the probe (the
    nearest sleeper centre along the track, ``t_n = start + n spacing/speed``)
    to the onset of the next one (``t_n + spacing/speed``), with ``p_0 = p(t_n)``
    and the largest increase taken in that window: the wave of that sleeper's
    first load, whatever comes later (a second axle on disturbed ballast).
    ``arrival_delay = arrival_time - t_n`` is its travel time from the surface
    to the sensor (plus the time the half-sine takes to reach 5 % of its
    amplitude, 1.6 % of its duration, the same for every sensor).

  A probe whose pressure never rises gets ``nan``.
* **peaks**: the largest pressure (``peak_pressure``), its rise over the rest
  state (``peak_pressure_increase``) and the largest speed ``|u|``
  (``peak_velocity``) over the whole record; ``first_peak_pressure``: the
  largest pressure in the window of ``arrival_time`` (the first load of the
  sleeper above).  The same for the *vertical stress* ``-sigma_vv`` (compression
  positive, ``v`` the axis normal to the loaded surface; what a pressure cell
  laid flat in the ballast measures): ``peak_vertical_stress``,
  ``first_peak_vertical_stress``, ``rest_vertical_stress``.  ``pressure`` is the
  mean stress ``-tr(sigma)/d``; under a strip load the two differ (at 0.11 m
  below a 0.25 m strip on an elastic half-space, 85 % and 53 % of the load:
  ``strip_load_stress``).
* **wave speed**: for sensors under the same sleeper at different depths, the
  slope of depth against ``arrival_delay`` (least squares), averaged over the
  sleepers (``vertical_wave_speed``); for sensors at the same depth under
  different sleepers, the track distance over the difference of their
  ``arrival_time``, which must be the train speed (``apparent_load_speed``).
* **maximum pressure**: ``max_pressure``, the largest pressure of every cell
  over the snapshots (not every step: between snapshots a peak can be missed).

Per-probe attributes are arrays in the order of the ``probe`` coordinate.
``for_case`` writes them into the result file with the ``max_pressure``
variable; ``track_figures`` draws the histories (one panel per sensor depth)
and the map of the maximum pressure with the sleepers marked.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

#: default level of the arrival pick, as a fraction of the largest pressure rise
FRACTION = 0.05


# -- the case's sleepers ----------------------------------------------------------------
def sleepers_of(ds) -> dict | None:
    """Geometry and timing of the ``sleepers`` face of the case stored in ``ds.attrs['case']``
    (None when the case has none): face name, track axis, vertical axis, surface coordinate,
    sleeper centres, width, extent, speed, and the onset time of the first pulse under each sleeper."""
    text = ds.attrs.get("case")
    if not text:
        return None
    case = tomllib.loads(text)
    for name, face in (case.get("boundary") or {}).items():
        if not (isinstance(face, dict) and face.get("type") == "sleepers"):
            continue
        vertical = "xyz".index(name[0])
        upper = name.endswith("upper")
        n = np.arange(int(face["number"]))
        centres = float(face["first"]) + n * float(face["spacing"])
        return dict(
            face=name, vertical=vertical, upper=upper, track="xyz".index(face.get("axis", "x")),
            surface=float(case["grid"]["upper" if upper else "lower"][vertical]),
            centres=centres, width=float(face["width"]), spacing=float(face["spacing"]),
            speed=float(face["speed"]), extent=face.get("extent"), amplitude=float(face.get("amplitude", 0.0)),
            onsets=float(face.get("start", 0.0)) + n * float(face["spacing"]) / float(face["speed"]),
        )
    return None


def applies(cfg) -> bool:
    """Whether a case (``CaseConfig``) has a ``sleepers`` face."""
    return any(getattr(cfg.boundary, f"{a}_{s}").type == "sleepers" for a in "xyz" for s in ("lower", "upper"))


def probe_positions(ds) -> np.ndarray:
    """``(P, d)`` cell centres of the probes."""
    axes = [a for a in "xyz" if f"probe_{a}" in ds]
    return np.stack([ds[f"probe_{a}"].values for a in axes], axis=1)


def probe_depths(ds, info) -> np.ndarray:
    """Depth of every probe below the loaded surface [m] (cell centres)."""
    v = probe_positions(ds)[:, info["vertical"]]
    return info["surface"] - v if info["upper"] else v - info["surface"]


def probe_sleepers(ds, info) -> np.ndarray:
    """Index of the sleeper above each probe: the nearest centre along the track (-1 if farther
    than half a spacing)."""
    s = probe_positions(ds)[:, info["track"]]
    d = np.abs(s[:, None] - info["centres"][None, :])
    n = np.argmin(d, axis=1)
    return np.where(d[np.arange(len(s)), n] <= 0.5 * info["spacing"], n, -1)


# -- picks and peaks -----------------------------------------------------------------------
def arrival_times(t, p, fraction=FRACTION, after=None, before=None, baseline=None) -> np.ndarray:
    """First time ``p - p_0`` exceeds ``fraction`` of its largest value, per column of ``p``.

    ``t``: ``(K,)`` sample times; ``p``: ``(K, P)``; ``after``, ``before``: per column (or scalar)
    search window (default: the whole record); ``baseline``: per column ``p_0`` (default: ``p`` at the
    window start, interpolated).  Linear interpolation between the straddling samples; ``nan``
    where ``p`` never rises above ``p_0`` in the window."""
    t = np.asarray(t, float)
    p = np.asarray(p, float).reshape(len(t), -1)
    P = p.shape[1]
    after = np.broadcast_to(np.asarray(t[0] if after is None else after, float), (P,))
    before = np.broadcast_to(np.asarray(np.inf if before is None else before, float), (P,))
    base = None if baseline is None else np.broadcast_to(np.asarray(baseline, float), (P,))
    out = np.full(P, np.nan)
    for j in range(P):
        m = (t >= after[j]) & (t <= before[j])
        if not m.any():
            continue
        tt, pp = t[m], p[m, j]
        p0 = np.interp(after[j], t, p[:, j]) if base is None else base[j]
        rise = pp - p0
        top = rise.max()
        if not top > 0:
            continue
        level = fraction * top
        k = int(np.argmax(rise > level))
        if k == 0:
            out[j] = tt[0]
            continue
        r0, r1 = rise[k - 1], rise[k]
        out[j] = tt[k - 1] + (level - r0) / (r1 - r0) * (tt[k] - tt[k - 1])
    return out


def window_max(t, p, after, before) -> np.ndarray:
    """Largest value of every column of ``p`` over ``after <= t <= before`` (per column; nan if empty)."""
    t = np.asarray(t, float)
    p = np.asarray(p, float).reshape(len(t), -1)
    out = np.full(p.shape[1], np.nan)
    for j in range(p.shape[1]):
        m = (t >= np.broadcast_to(after, out.shape)[j]) & (t <= np.broadcast_to(before, out.shape)[j])
        if m.any():
            out[j] = p[m, j].max()
    return out


def probe_speed(ds) -> np.ndarray:
    """``|u|`` at the probes, ``(K, P)``."""
    comps = [ds[f"probe_velocity_{a}"].values for a in "xyz" if f"probe_velocity_{a}" in ds]
    if not comps:
        return np.abs(ds["probe_velocity"].values)
    return np.sqrt(sum(c * c for c in comps))


def rest_pressure(ds, field="pressure") -> np.ndarray:
    """``field`` of the probe cells at ``t = 0`` (from the first snapshot; the first sample if absent)."""
    if field in ds and "time" in ds.dims:
        p0 = ds[field].isel(time=0)
        pos = probe_positions(ds)
        dims = [d for d in ("x", "y", "z") if d in p0.dims]
        return np.array([float(p0.sel({d: pos[j, a] for a, d in enumerate(dims)}, method="nearest"))
                         for j in range(len(pos))])
    return ds[f"probe_{field}"].values[0]


def max_pressure(ds):
    """``max_pressure``: the largest pressure of every cell over the snapshots (a DataArray)."""
    m = ds["pressure"].max("time")
    m.attrs = {"units": "Pa", "long_name": "maximum pressure over the snapshots"}
    return m.rename("max_pressure")


def strip_load_stress(depth, width, load=1.0):
    """``(sigma_v, sigma_h)``, compression positive, under the centre line of a uniform strip load
    ``load`` of ``width`` on a linear elastic half-space, at ``depth`` below its surface (plane
    strain; Poulos & Davis, Elastic Solutions for Soil and Rock Mechanics, 1974, sec. 3.1):
    ``sigma_v = (q/pi)(a + sin a)``, ``sigma_h = (q/pi)(a - sin a)``, ``a = 2 atan(width / (2 depth))``,
    the angle the strip subtends.  Neither depends on the elastic constants."""
    a = 2.0 * np.arctan(0.5 * np.asarray(width, float) / np.asarray(depth, float))
    return load * (a + np.sin(a)) / np.pi, load * (a - np.sin(a)) / np.pi


def rectangle_load_stress(depth, width, length, load=1.0):
    """Vertical stress, compression positive, under the centre of a uniform load ``load`` on a
    ``width`` x ``length`` rectangle on a linear elastic half-space, at ``depth`` (Holl's form of
    Boussinesq's integral for the corner of a ``B x L`` rectangle,
    ``sigma_v = (q/2pi) [atan(L B / (z R3)) + L B z / R3 (1/R1^2 + 1/R2^2)]`` with ``R1^2 = L^2 + z^2``,
    ``R2^2 = B^2 + z^2``, ``R3^2 = L^2 + B^2 + z^2``; Poulos & Davis 1974, sec. 3.6), four times over
    the quarters of the rectangle.  A long rectangle gives :func:`strip_load_stress` (tested)."""
    z = np.asarray(depth, float)
    b, l = 0.5 * float(width), 0.5 * float(length)
    r1, r2, r3 = np.sqrt(l * l + z * z), np.sqrt(b * b + z * z), np.sqrt(l * l + b * b + z * z)
    corner = (np.arctan(l * b / (z * r3)) + l * b * z / r3 * (1.0 / r1 ** 2 + 1.0 / r2 ** 2)) / (2.0 * np.pi)
    return 4.0 * load * corner


def layer_strip_stress(depth, width, thickness, poisson, load=1.0):
    """``(sigma_v, sigma_h)``, compression positive, under the centre line of a uniform strip load on
    a linear elastic layer of ``thickness`` bonded to a rigid base (no displacement there: a rough
    rigid subgrade), plane strain (Burmister's layer problem; Poulos & Davis 1974, sec. 3.3).

    Fourier transform along the surface: for each wavenumber ``k`` the Airy stress function
    ``f(z) cos(kx)``, ``f = (c1 + c2 kz) exp(-kz) + (c3 + c4 k(h - z)) exp(-k(h - z))`` (the
    biharmonic solutions, written to stay bounded), takes the load's transform ``(2q/pi) sin(kb)/k``
    (``b`` the half width) as its surface normal stress, no shear there, and zero displacement at
    the base: from plane-strain Hooke's law ``u`` is proportional to ``(1 - nu) f2 + nu k^2 f`` and
    ``w`` to ``(1 - nu) f3 - (2 - nu) k^2 f1`` (``fn``: the n-th derivative in ``z``).  Then
    ``sigma_v = int k^2 f dk`` and ``sigma_h = -int f2 dk`` at ``x = 0``.  The stresses depend on
    ``poisson`` but not on the modulus; a thick layer gives :func:`strip_load_stress` (tested).
    """
    from scipy import integrate

    b, h, nu = 0.5 * float(width), float(thickness), float(poisson)

    def parts(k, z):  # the four solutions and their first three z-derivatives
        s, r = k * z, k * (h - z)
        e1, e2 = np.exp(-s), np.exp(-r)
        g = np.array([e1, s * e1, e2, r * e2])
        g1 = k * np.array([-e1, (1 - s) * e1, e2, -(1 - r) * e2])
        g2 = k * k * np.array([e1, (s - 2) * e1, e2, (r - 2) * e2])
        g3 = k ** 3 * np.array([-e1, (3 - s) * e1, e2, -(3 - r) * e2])
        return g, g1, g2, g3

    def coefficients(k):
        g0, g01, _, _ = parts(k, 0.0)
        gh, gh1, gh2, gh3 = parts(k, h)
        m = np.array([k * k * g0, k * g01, (1 - nu) * gh2 + nu * k * k * gh,
                      ((1 - nu) * gh3 - (2 - nu) * k * k * gh1) / k])
        return np.linalg.solve(m, [2.0 * load / np.pi * np.sin(k * b) / k, 0.0, 0.0, 0.0])

    def vertical(k, z):
        return k * k * (coefficients(k) @ parts(k, z)[0])

    def horizontal(k, z):
        return -(coefficients(k) @ parts(k, z)[2])

    out = []
    for z in np.atleast_1d(np.asarray(depth, float)):
        if not 0.0 < z <= h:
            raise ValueError(f"depth {z}: must be in (0, thickness = {h}]")
        # the integrands fall as exp(-kz); the base acts below k ~ 1/h, a narrow range for a thick layer
        top, edges = 40.0 / z, [0.0]
        edges += [e for e in (10.0 / h, 1.0 / b) if e < top] + [top]
        edges = sorted(set(edges))
        out.append([sum(integrate.quad(f, lo, hi, args=(z,), limit=400)[0] for lo, hi in zip(edges, edges[1:]))
                    for f in (vertical, horizontal)])
    out = np.array(out).T
    return out[0], out[1]


def _fit_speed(dist, times):
    ok = np.isfinite(times)
    if ok.sum() < 2 or np.ptp(np.asarray(times)[ok]) <= 0:
        return np.nan
    slope = np.polyfit(np.asarray(times)[ok], np.asarray(dist)[ok], 1)[0]
    return float(slope)


def analyse(ds, fraction=FRACTION) -> dict:
    """The attributes of a track result (module docstring); ``{}`` without a sleepers face."""
    info = sleepers_of(ds)
    if info is None:
        return {}
    out = {"arrival_fraction": float(fraction)}
    if "probe_time" not in ds.dims or ds.sizes["probe_time"] < 2:
        return out
    t = ds["probe_time"].values
    p = ds["probe_pressure"].values
    p_rest = rest_pressure(ds)
    n = probe_sleepers(ds, info)
    onset = np.where(n >= 0, info["onsets"][np.maximum(n, 0)], 0.0)
    end = np.where(n >= 0, onset + info["spacing"] / info["speed"], np.inf)
    first = arrival_times(t, p, fraction, after=0.0, before=end, baseline=p_rest)
    arrival = arrival_times(t, p, fraction, after=onset, before=end)
    arrival = np.where(n >= 0, arrival, first)
    delay = np.where(n >= 0, arrival - onset, np.nan)
    depth = probe_depths(ds, info)
    speed = probe_speed(ds)
    out.update(
        first_arrival_time=first, arrival_time=arrival, arrival_delay=delay, probe_sleeper=n.astype(np.int64),
        sleeper_onset=onset, probe_depth=depth, peak_pressure=p.max(axis=0),
        peak_pressure_increase=(p - p_rest[None, :]).max(axis=0), peak_pressure_time=t[np.argmax(p, axis=0)],
        first_peak_pressure=window_max(t, p, onset, end),
        peak_velocity=speed.max(axis=0), rest_pressure=p_rest,
    )
    v = "xyz"[info["vertical"]]
    if f"probe_stress_{v}{v}" in ds:
        sv = -ds[f"probe_stress_{v}{v}"].values
        out.update(peak_vertical_stress=sv.max(axis=0), first_peak_vertical_stress=window_max(t, sv, onset, end),
                   rest_vertical_stress=-rest_pressure(ds, f"stress_{v}{v}"))
    # wave speed down the layer: sensors under one sleeper at several depths
    vert = [_fit_speed(depth[n == k], delay[n == k]) for k in np.unique(n[n >= 0]) if (n == k).sum() >= 2]
    vert = [v for v in vert if np.isfinite(v)]
    out["vertical_wave_speed"] = float(np.mean(vert)) if vert else float("nan")
    # speed of the load along the track: sensors at one depth under several sleepers
    along = probe_positions(ds)[:, info["track"]]
    horiz = []
    for d in np.unique(np.round(depth, 6)):
        sel = (np.round(depth, 6) == d) & (n >= 0)
        if sel.sum() >= 2:
            horiz.append(_fit_speed(along[sel], arrival[sel]))
    horiz = [v for v in horiz if np.isfinite(v)]
    out["apparent_load_speed"] = float(np.mean(horiz)) if horiz else float("nan")
    return out


# -- into the result ------------------------------------------------------------------------
def write(path, ds, attrs) -> None:
    """Add ``max_pressure`` (when ``ds`` has it) and ``attrs`` to the result file at ``path`` (atomic)."""
    import h5netcdf

    from ..io.atomic import replacing

    with replacing(Path(path), copy_existing=True) as tmp, h5netcdf.File(tmp, "a") as f:
        if "max_pressure" in ds and "max_pressure" not in f.variables:
            m = ds["max_pressure"]
            v = f.create_variable("max_pressure", m.dims, "f8", data=np.asarray(m.values, np.float64))
            v.attrs.update(m.attrs)
        f.attrs.update({k: (np.asarray(v) if isinstance(v, np.ndarray) else v) for k, v in attrs.items()})


def for_case(ds, path=None, fraction=FRACTION) -> dict:
    """Track analysis of a finished run with a ``sleepers`` face: adds ``max_pressure`` and the
    attributes of :func:`analyse` to ``ds`` (in place) and to the file ``path`` if given."""
    if sleepers_of(ds) is None or "pressure" not in ds:
        return {}
    ds["max_pressure"] = max_pressure(ds)
    attrs = analyse(ds, fraction)
    ds.attrs.update(attrs)
    if path is not None:
        write(path, ds, attrs)
    return attrs


# -- figures ----------------------------------------------------------------------------------
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def history_figure(ds, path):
    """Pressure (solid) and vertical stress (dotted, where recorded) and velocity at the probes against
    time, one row of panels per sensor depth, the arrival times dashed."""
    from ..io.figures import save_figure

    plt = _plt()
    info = sleepers_of(ds)
    depth = np.round(probe_depths(ds, info), 4)
    depths = np.unique(depth)
    t = ds["probe_time"].values * 1e3
    p = ds["probe_pressure"].values / 1e3
    vname = f"probe_velocity_{'xyz'[info['vertical']]}"
    v = ds[vname].values if vname in ds else probe_speed(ds)
    sname = "probe_stress_" + 2 * "xyz"[info["vertical"]]
    sv = -ds[sname].values / 1e3 if sname in ds else None
    arrival = np.asarray(ds.attrs.get("arrival_time", np.full(p.shape[1], np.nan)), float)
    names = [str(s) for s in ds["probe"].values]
    along = probe_positions(ds)[:, info["track"]]
    fig, axes = plt.subplots(len(depths), 2, figsize=(11, 2.3 * len(depths) + 0.8), sharex=True, squeeze=False)
    for r, d in enumerate(depths):
        for c, j in enumerate(np.flatnonzero(depth == d)):
            col = f"C{c}"
            label = f"{names[j]} ({'xyz'[info['track']]} = {along[j]:.3g} m)"
            axes[r, 0].plot(t, p[:, j], color=col, lw=0.9, label=label)
            if sv is not None:
                axes[r, 0].plot(t, sv[:, j], color=col, lw=0.9, ls=":")
            axes[r, 1].plot(t, v[:, j], color=col, lw=0.9)
            if np.isfinite(arrival[j]):
                for ax in axes[r]:
                    ax.axvline(arrival[j] * 1e3, color=col, ls="--", lw=0.7)
        _clip(axes[r, 0], p[:, depth == d] if sv is None else np.concatenate([p[:, depth == d], sv[:, depth == d]]))
        _clip(axes[r, 1], v[:, depth == d], symmetric=True)
        axes[r, 0].set_ylabel(f"p{'' if sv is None else ', -sigma_' + 2 * 'xyz'[info['vertical']] + ' (dotted)'} [kPa]"
                              f"\ndepth {d:.3g} m", fontsize=8)
        axes[r, 1].set_ylabel(f"u_{'xyz'[info['vertical']]} [m/s]")
        axes[r, 0].legend(fontsize=7, loc="upper right")
        for ax in axes[r]:
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [ms]")
    fig.suptitle(f"{ds.attrs.get('case_name', '')}: sensors (every time step; dashed: arrival of the wave of the "
                 f"sleeper above, {100 * float(ds.attrs.get('arrival_fraction', FRACTION)):.0f} % of the rise)",
                 fontsize=9)
    return save_figure(fig, path)


def _clip(ax, values, symmetric=False, q=99.5, margin=1.3):
    """Limit the y axis to ``margin`` times the ``q``-th percentile of ``|values|`` when isolated spikes
    (grains rattling on loosened ballast, a few samples) go far beyond it; say so on the panel."""
    raw = np.asarray(values, float)
    raw = raw[np.isfinite(raw)]
    a = np.abs(raw)
    if not a.size:
        return
    top = margin * float(np.percentile(a, q))
    if top > 0 and a.max() > top:
        ax.set_ylim(-top if symmetric else min(0.0, float(raw.min())) - 0.03 * top, top)
        ax.text(0.01, 0.97, f"axis clipped; extreme {a.max():.3g}", transform=ax.transAxes, fontsize=6,
                va="top", color="0.3")


def _sleeper_bars(ax, info, y, height):
    from matplotlib.patches import Rectangle

    for c in info["centres"]:
        ax.add_patch(Rectangle((c - 0.5 * info["width"], y), info["width"], height, color="k", clip_on=False))


def max_pressure_figure(ds, path):
    """Map of the maximum pressure: 2D the section; 3D the section along the track through the
    probes and the map of the layer under the sleepers seen from above.  Sleepers in black."""
    from ..io.figures import save_figure

    plt = _plt()
    info = sleepers_of(ds)
    m = ds["max_pressure"] / 1e3
    dims = [d for d in ("x", "y", "z") if d in m.dims]
    vert, track = dims[info["vertical"]], dims[info["track"]]
    pos = probe_positions(ds) if "probe" in ds.dims else np.zeros((0, len(dims)))
    top = m.isel({vert: -1 if info["upper"] else 0})
    h = float(np.ptp(ds[vert].values) + (ds[vert].values[1] - ds[vert].values[0]))
    bar = 0.06 * h
    panels = 2 if len(dims) == 3 else 1
    fig, axes = plt.subplots(panels + 1, 1, figsize=(11, 2.6 * panels + 2.2), squeeze=False,
                             gridspec_kw={"height_ratios": [2.2] * panels + [1.2]})
    axes = axes[:, 0]
    if len(dims) == 3:
        other = next(d for d in dims if d not in (vert, track))
        oc = float(np.median(pos[:, dims.index(other)])) if len(pos) else float(ds[other].values.mean())
        sec = m.sel({other: oc}, method="nearest")
        title = f"section {other} = {float(sec[other]):.3g} m"
    else:
        sec, title = m, "section"
    # colour scale to the 99.5th percentile: isolated spikes (grains rattling on loosened ballast) would
    # otherwise hide the load paths; the line plot below shows the extremes
    top_c = float(np.nanpercentile(m.values, 99.5)) or None
    img = axes[0].pcolormesh(ds[track].values, ds[vert].values, sec.transpose(vert, track).values,
                             shading="nearest", cmap="magma", vmax=top_c)
    fig.colorbar(img, ax=axes[0], label="max p [kPa]", extend="max")
    s = info["surface"]
    _sleeper_bars(axes[0], info, s if info["upper"] else s - bar, bar)
    for j in range(len(pos)):
        axes[0].plot(pos[j, info["track"]], pos[j, info["vertical"]], "o", ms=4, mfc="none", mec="c")
    axes[0].set_ylabel(f"{vert} [m]")
    axes[0].set_title(f"{ds.attrs.get('case_name', '')}: maximum pressure over the snapshots, {title} "
                      "(black: sleepers; circles: sensors; colours to the 99.5th percentile)", fontsize=9)
    if len(dims) == 3:
        plan = top.transpose(other, track)
        img = axes[1].pcolormesh(ds[track].values, ds[other].values, plan.values, shading="nearest", cmap="magma",
                                 vmax=top_c)
        fig.colorbar(img, ax=axes[1], label="max p [kPa]", extend="max")
        ext = info["extent"] or [float(ds[other].values[0]), float(ds[other].values[-1])]
        from matplotlib.patches import Rectangle

        for c in info["centres"]:
            axes[1].add_patch(Rectangle((c - 0.5 * info["width"], ext[0]), info["width"], ext[1] - ext[0],
                                        fill=False, ec="c", lw=0.8))
        axes[1].set_ylabel(f"{other} [m]")
        axes[1].set_title(f"the cells under the surface ({vert} = {float(top[vert]):.3g} m), sleepers outlined",
                          fontsize=9)
    # along the track: the surface cells and the deepest cells
    bottom = m.isel({vert: 0 if info["upper"] else -1})
    if len(dims) == 3:
        top_line, bottom_line = top.sel({other: oc}, method="nearest"), bottom.sel({other: oc}, method="nearest")
    else:
        top_line, bottom_line = top, bottom
    ax = axes[-1]
    ax.plot(ds[track].values, top_line.values, label=f"surface cells ({vert} = {float(top[vert]):.3g} m)")
    ax.plot(ds[track].values, bottom_line.values, label=f"bottom cells ({vert} = {float(bottom[vert]):.3g} m)")
    for c in info["centres"]:
        ax.axvspan(c - 0.5 * info["width"], c + 0.5 * info["width"], color="0.85", zorder=0)
    _clip(ax, np.concatenate([top_line.values.ravel(), bottom_line.values.ravel()]), q=99.0)
    ax.set_ylabel("max p [kPa]")
    ax.set_xlabel(f"{track} [m] (along the track; grey: sleepers)")
    ax.legend(fontsize=7, loc="upper right", framealpha=0.9)
    ax.grid(alpha=0.3)
    for a in axes:
        a.set_xlim(float(ds[track].values[0]), float(ds[track].values[-1]))
    return save_figure(fig, path)


def track_figures(ds, directory) -> list[Path]:
    """``<name>_track_probes.png`` (when the result has probes) and ``<name>_max_pressure.png``."""
    if sleepers_of(ds) is None or "max_pressure" not in ds:
        return []
    directory = Path(directory)
    name = ds.attrs.get("case_name", "result")
    out = []
    if "probe_time" in ds.dims and ds.sizes["probe_time"] > 1:
        out.append(history_figure(ds, directory / f"{name}_track_probes.png"))
    out.append(max_pressure_figure(ds, directory / f"{name}_max_pressure.png"))
    return out
