"""Heaps at rest, in 2D result datasets: the stressed bulk, its stress ratio and grain speed, and the
incompatibility of its distortion (docs/piles.md).  Used by the pile tests and ``docs/make_figures.py``."""
from __future__ import annotations

import numpy as np


def stress_state(ds, k):
    """Stress ratio ``q/p`` and grain speed of snapshot ``k`` of a 2D heap; ``bulk``: stressed cells
    (``p`` above 1e-3 of its largest value) whose eight neighbours are stressed too."""
    s = ds.isel(time=k)
    sxx, syy, sxy = s.stress_xx.values, s.stress_yy.values, s.stress_xy.values
    p = -(sxx + syy) / 2
    q = np.sqrt(((sxx - syy) / 2) ** 2 + sxy ** 2)
    stressed = p > 1e-3 * max(float(p.max()), 1e-300)
    ratio = np.where(stressed, q / np.where(stressed, p, 1.0), 0.0)
    speed = np.sqrt(s.velocity_x.values ** 2 + s.velocity_y.values ** 2)
    pad = np.pad(stressed, 1)
    bulk = stressed & np.all([np.roll(np.roll(pad, i, 0), j, 1)[1:-1, 1:-1] for i in (-1, 0, 1) for j in (-1, 0, 1)], axis=0)
    return dict(stressed=stressed, bulk=bulk, ratio=ratio, speed=speed, grains=s.volume_fraction.values > 0.3,
                bulk_speed=float(np.sqrt(np.mean(speed[bulk] ** 2))) if bulk.any() else 0.0)


def grid_scale(u):
    """``(smooth, grid-scale)`` parts of a 2D field: the [1 2 1] x [1 2 1] / 16 filter (edge cells
    repeated) removes the (-1)^i, (-1)^j and (-1)^(i+j) modes exactly; the rest is the grid-scale part."""
    up = np.pad(u, 1, mode="edge")
    w = np.outer([1.0, 2.0, 1.0], [1.0, 2.0, 1.0]) / 16.0
    smooth = sum(w[i, j] * up[i:i + u.shape[0], j:j + u.shape[1]] for i in range(3) for j in range(3))
    return smooth, u - smooth


def involution(ds, k):
    """Snapshot ``k`` of a 2D heap: the incompatibility ``|curl_h A| dx`` (central differences, row by row,
    ``D_x A_iy - D_y A_ix``) and the smooth and grid-scale parts of the grain velocity, rms over the bulk
    of :func:`stress_state` (its interior cells, where the central differences are defined)."""
    st = stress_state(ds, k)
    s = ds.isel(time=k)
    dx, dy = float(ds.x[1] - ds.x[0]), float(ds.y[1] - ds.y[0])
    inner = st["bulk"].copy()
    inner[[0, -1], :] = False
    inner[:, [0, -1]] = False
    curl = np.zeros(inner.shape)
    for i in "xy":
        ax, ay = s[f"distortion_{i}x"].values, s[f"distortion_{i}y"].values
        c = np.zeros(inner.shape)
        c[1:-1, 1:-1] = (ay[2:, 1:-1] - ay[:-2, 1:-1]) / (2 * dx) - (ax[1:-1, 2:] - ax[1:-1, :-2]) / (2 * dy)
        curl += c * c
    curl = np.sqrt(curl) * dx
    parts = [grid_scale(s[f"velocity_{a}"].values) for a in "xy"]
    smooth = np.sqrt(sum(p[0] ** 2 for p in parts))
    osc = np.sqrt(sum(p[1] ** 2 for p in parts))

    def rms(f):
        return float(np.sqrt(np.mean(f[inner] ** 2))) if inner.any() else float("nan")

    return dict(inner=inner, curl=curl, osc=osc, curl_rms=rms(curl), shear_rms=rms(s.shear_strain.values),
                smooth_rms=rms(smooth), osc_rms=rms(osc), cells=int(inner.sum()))
