"""Free surface and angle of repose of a deposit (model.md section 3).

The free surface is the contour ``alpha = alpha_c0 / 2`` (half the contact
threshold): in every vertical column of cells, the height at which the volume
fraction, scanned from the top, first reaches that level (linear
interpolation between cell centres).  The angle of repose is the slope of a
least-squares line through the surface heights against the horizontal
distance from the pile axis, fitted over the *middle of the flank*: the points
whose height lies between ``lo`` and ``hi`` (default 25 % and 75 %) of the way
from the foot (the lowest surface height, a layer or the floor) to the peak.
"""
from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class Repose:
    angle: float  # degrees; nan where the flank has fewer than 3 points
    slope: float
    intercept: float
    r: np.ndarray  # horizontal distances of the fitted points [m]
    h: np.ndarray  # their surface heights [m]
    residual: float  # rms distance of the fitted points from the line [m]
    peak: float
    foot: float


def surface_height(alpha, heights, level):
    """Height of the free surface in every column: ``alpha`` has the vertical axis last.

    Columns without grains above ``level`` get 0 (the floor)."""
    a = np.asarray(alpha, float)
    y = np.asarray(heights, float)
    above = a >= level
    any_ = above.any(axis=-1)
    # index of the highest cell at or above the level
    top = a.shape[-1] - 1 - np.argmax(above[..., ::-1], axis=-1)
    top = np.where(any_, top, 0)
    nxt = np.minimum(top + 1, a.shape[-1] - 1)
    a0 = np.take_along_axis(a, top[..., None], -1)[..., 0]
    a1 = np.take_along_axis(a, nxt[..., None], -1)[..., 0]
    y0, y1 = y[top], y[nxt]
    frac = np.where((nxt > top) & (a0 > a1), (a0 - level) / np.where(a0 > a1, a0 - a1, 1.0), 0.0)
    h = y0 + np.clip(frac, 0.0, 1.0) * (y1 - y0)
    return np.where(any_, h, 0.0)


def angle_of_repose(r, h, lo=0.25, hi=0.75) -> Repose:
    """Fit the flank ``h(r)`` between ``lo`` and ``hi`` of the way from foot to peak."""
    r = np.ravel(np.asarray(r, float))
    h = np.ravel(np.asarray(h, float))
    peak, foot = float(h.max()), float(h.min())
    band = (h >= foot + lo * (peak - foot)) & (h <= foot + hi * (peak - foot))
    rr, hh = r[band], h[band]
    if len(rr) < 3 or np.ptp(rr) == 0:
        return Repose(float("nan"), float("nan"), float("nan"), rr, hh, float("nan"), peak, foot)
    slope, intercept = np.polyfit(rr, hh, 1)
    res = float(np.sqrt(np.mean((hh - (slope * rr + intercept)) ** 2)))
    return Repose(float(np.degrees(np.arctan(abs(slope)))), float(slope), float(intercept), rr, hh, res, peak, foot)


def _above_floor(centres):
    """Heights of cell centres above the grid's lower face (uniform cells)."""
    return centres - float(centres[0] - 0.5 * (centres[1] - centres[0]))


def deposit(ds, up, axis_point, level, time=-1):
    """``(r, surface height)`` of every column of snapshot ``time`` of a result dataset.

    ``up``: index of the vertical axis; ``axis_point``: horizontal coordinates of the
    pile axis (the distance ``r`` is measured from it)."""
    dims = [d for d in ("x", "y", "z") if d in ds.dims]
    vert = dims[up]
    horiz = [d for d in dims if d != vert]
    a = ds["volume_fraction"].isel(time=time).transpose(*horiz, vert).values
    h = surface_height(a, _above_floor(ds[vert].values), level)
    grids = np.meshgrid(*[ds[d].values for d in horiz], indexing="ij")
    r = np.sqrt(sum((g - c) ** 2 for g, c in zip(grids, axis_point)))
    return r, h


def for_case(sim, ds) -> dict:
    """Attributes of a deposit run (``initial.type = 'body'``, 2D/3D): the angle of repose of
    the last snapshot and, when the run settled and held, how far its surface moved."""
    cfg = sim.cfg
    if cfg.initial.type != "body" or sim.grid.dim < 2:
        return {}
    up = next(a for a, v in enumerate(cfg.physics.gravity) if v != 0.0)
    centre = list(cfg.initial.center) or [0.0] * (sim.grid.dim - 1)
    level = 0.5 * float(sim.eq.material.critical_volume_fraction)
    r, h = deposit(ds, up, centre, level)
    fit = angle_of_repose(r, h)
    out = dict(angle_of_repose=fit.angle, angle_of_repose_residual=fit.residual, deposit_height=fit.peak,
               repose_fit_slope=fit.slope, repose_fit_intercept=fit.intercept,
               repose_fit_r0=float(fit.r.min()) if len(fit.r) else float("nan"),
               repose_fit_r1=float(fit.r.max()) if len(fit.r) else float("nan"),
               critical_volume_fraction=level * 2.0, pile_axis_x=float(centre[0]),
               pile_axis_z=float(centre[1]) if len(centre) > 1 else 0.0)
    st = ds.attrs.get("settled_time")
    if st is not None and len(ds.time) > 1:
        k = int(np.argmin(np.abs(ds.time.values - float(st))))
        if k < len(ds.time) - 1:
            _, h0 = deposit(ds, up, centre, level, time=k)
            out["surface_motion"] = float(np.max(np.abs(h - h0)))
            out["surface_motion_cells"] = out["surface_motion"] / sim.grid.dx[up]
            out["hold_time"] = float(ds.time.values[-1] - ds.time.values[k])
    out.update(kinetic_energy_left(ds, level, sim.grid.cell_volume))
    return out


def flank_angles(ds, after=-np.inf) -> np.ndarray:
    """Fitted flank angles [deg] of the snapshots at ``t >= after`` of a 2D deposit result (pile axis at
    x = 0, the issue's surface level ``alpha_c0 / 2`` from the run's attributes)."""
    level = 0.5 * float(ds.attrs["critical_volume_fraction"])
    return np.array([angle_of_repose(*deposit(ds, 1, [0.0], level, time=k)).angle
                     for k in np.flatnonzero(ds.time.values >= after)])


def grains_rms_speed(ds, level, time=-1) -> float:
    """rms speed [m/s] of snapshot ``time`` over the cells holding grains (volume fraction above ``level``,
    the free surface's ``alpha_c0 / 2``), not the dust above them."""
    snap = ds.isel(time=time)
    grains = snap["volume_fraction"].values > level
    speed2 = sum(snap[v].values ** 2 for v in ("velocity_x", "velocity_y", "velocity_z") if v in snap)
    return float(np.sqrt(np.mean(speed2[grains])))


def contact_speed(ds, time=-1) -> tuple[float, float]:
    """The mass-weighted rms and the largest speed [m/s] of snapshot ``time`` over the cells whose grains are
    in contact (``pressure > 0``, as in ``kinetic_energy_left``): how fast the grains that carry stress move."""
    snap = ds.isel(time=time)
    contact = snap["pressure"].values > 0.0
    speed2 = sum(snap[v].values ** 2 for v in ("velocity_x", "velocity_y", "velocity_z") if v in snap)[contact]
    return float(np.sqrt(np.average(speed2, weights=snap["density"].values[contact]))), float(np.sqrt(speed2.max()))


def surface_contact(snap):
    """``(contact, surface)`` masks of a 2D snapshot: the cells whose grains are in contact (``pressure > 0``),
    and those of them with a loose neighbour across a face (grains out of contact, volume fraction above
    1e-8): the free-surface cells of the grains that carry stress."""
    contact = snap["pressure"].values > 0.0
    loose = np.pad(~contact & (snap["volume_fraction"].values > 1e-8), 1)
    beside = loose[:-2, 1:-1] | loose[2:, 1:-1] | loose[1:-1, :-2] | loose[1:-1, 2:]
    return contact, contact & beside


def loose_cell_on_a_layer(case, overrides=(), alpha=0.5, end=0.5, outputs=10):
    """``case`` (a 2D granular deposit case: its material, numerics, relaxation and floor) as a compacted layer
    0.1 m deep on 4 x 12 cells of 1.25 cm, periodic across, with a loose cell of volume fraction ``alpha`` (below
    the contact threshold) put at rest on each of its columns (row 8), run for ``end`` s without drag or
    settling stop: is a loose cell resting on grains in contact a static state of the scheme
    (``numerics.resting_weight``, docs/piles.md)?  Returns the dataset."""
    import jax.numpy as jnp

    from ..simulation import Simulation

    sim = Simulation.from_case(case, ["grid.lower=[0.0, 0.0]", "grid.upper=[0.05, 0.15]", "grid.cells=[4, 12]",
                                      "boundary.x_lower='periodic'", "boundary.x_upper='periodic'",
                                      "initial.shape='layer'", "initial.height=0.1", f"time.end={end}",
                                      f"time.outputs={outputs}", "time.stop_kinetic_energy=1e-30",
                                      "preparation.damping_time=0", "preparation.until=0"] + list(overrides))
    q = np.array(sim.initial_state())
    q[:, :, 8] = np.asarray(sim.eq.rest_state(jnp.full((4,), alpha * sim.eq.material.grain_density, sim.dtype)))
    sim.initial_state = lambda: jnp.asarray(q)
    return sim.run()


def conserved_state(eq, snap):
    """The conserved state of the granular model ``eq`` (its ``conserved_names``) from one snapshot of its
    output: momenta from the velocities, the elastic density from the plastic dilation and the density of
    grains at rest from the rest fraction (numpy, variables first)."""
    rho = snap["density"].values

    def entry(name):
        if name.startswith("momentum_"):
            return rho * snap[f"velocity_{name[-1]}"].values
        if name == "elastic_density":
            return rho * np.exp(snap["plastic_dilation"].values)
        if name == "rest_density":
            return rho * snap["rest_fraction"].values
        return snap[name].values

    return np.stack([entry(n) for n in eq.conserved_names])


def run_from(case, q, overrides=(), build=None):
    """``case`` with ``overrides`` run from the conserved state ``q`` instead of its initial state; ``build(case,
    overrides)``: the simulation's constructor (default ``Simulation.from_case``; ``slope.inclined_simulation``
    for a slope).  Returns ``(dataset, equation)``."""
    import jax.numpy as jnp

    from ..simulation import Simulation

    sim = (Simulation.from_case if build is None else build)(case, list(overrides))
    q = np.asarray(q)
    sim.initial_state = lambda: jnp.asarray(q)
    return sim.run(), sim.eq


def column_tops(contact):
    """The cells in contact of a 2D mask (x, y) whose upper neighbour along y is not in contact: each run's top."""
    return contact & ~np.roll(contact, -1, axis=1)


def unbalanced_force(case, q, overrides=(), step=1.3e-4, build=None):
    """The unbalanced force of the state ``q`` of ``case`` (2D granular, with ``overrides``): its velocities set
    to zero and run for ``step`` s (about a step of the shipped deposit), ``|u| / (step |g|)`` per cell.  Returns
    the snapshot after it (pressure, contact) and that acceleration over g (docs/piles.md, "The deposit under a
    drag shorter than a time step").  ``build``: as for ``run_from``."""
    q = np.array(q)
    dim = q.ndim - 1
    q[1:1 + dim] = 0.0
    ds, eq = run_from(case, q, list(overrides) + [f"time.end={step}", "time.outputs=1",
                                                  "time.stop_kinetic_energy=1e-30", "preparation.damping_time=0",
                                                  "preparation.until=0"], build)
    snap = ds.isel(time=-1)
    speed = np.sqrt(sum(snap[f"velocity_{a}"].values ** 2 for a in "xyz"[:dim]))
    return snap, speed / float(snap.time) / float(np.linalg.norm(eq.gravity))


def layer_with_density_noise(case, overrides=(), noise=1e-3, seed=0):
    """A 2D granular ``case`` (with ``overrides``, a flat layer) at its initial equilibrium, and the same with the
    density of its grains (above ``alpha_c0/2``) multiplied by ``1 + noise N(0, 1)``, its distortion's volume and
    grains at rest with it (``det A`` and ``rho m`` follow ``rho``): returns ``(q_equilibrium, q_noisy)``, the
    control of docs/piles.md, "The deposit under a drag shorter than a time step"."""
    from ..simulation import Simulation

    sim = Simulation.from_case(case, list(overrides))
    eq = sim.eq
    q0 = np.asarray(sim.initial_state())
    grains = q0[0] > 0.5 * eq.material.grain_density * eq.material.critical_volume_fraction
    f = 1.0 + noise * np.random.default_rng(seed).standard_normal(q0[0].shape) * grains
    scale = np.ones_like(q0)
    scale[0] = f
    for i in range(eq.dim):
        for j in range(eq.dim):
            scale[eq.a_index(i, j)] = f ** (1.0 / eq.dim)
    for name in ("elastic_density", "rest_density"):
        if name in eq.conserved_names:
            scale[eq.conserved_names.index(name)] = f
    return q0, q0 * scale


def kinetic_energy_left(ds, level, cell_volume, time=-1) -> dict:
    """Where the kinetic energy of snapshot ``time`` is: ``kinetic_energy_last`` in all cells and
    ``kinetic_energy_last_deposit`` in the cells of the deposit (volume fraction at least ``level``,
    the free surface's ``alpha_c0/2``), and ``kinetic_energy_last_contact`` in those of them whose
    grains are in contact (``pressure > 0``), per unit length in 2D; divided by ``kinetic_energy_peak``
    (when the run has the settling criterion) as ``..._relative``.  The settling criterion
    (``time.stop_kinetic_energy``) reads the total; the split says whether what is left moves
    grains of the deposit or partly filled cells above and beside it (docs/piles.md)."""
    snap = ds.isel(time=time)
    speed2 = sum(snap[v] ** 2 for v in ("velocity_x", "velocity_y", "velocity_z") if v in snap)
    ke = 0.5 * snap["density"] * speed2
    total = float(ke.sum()) * cell_volume
    grains = float(ke.where(snap["volume_fraction"] >= level, 0.0).sum()) * cell_volume
    out = dict(kinetic_energy_last=total, kinetic_energy_last_deposit=grains)
    if "pressure" in snap:
        contact = (snap["volume_fraction"] >= level) & (snap["pressure"] > 0.0)
        out["kinetic_energy_last_contact"] = float(ke.where(contact, 0.0).sum()) * cell_volume
    peak = ds.attrs.get("kinetic_energy_peak")
    if peak:
        out.update({f"{k}_relative": v / peak for k, v in list(out.items())})
    return out


def summary(attrs) -> list[str]:
    """Lines that ``hertzflow run`` prints for a deposit result (the attributes of ``for_case`` and the
    settling criterion); empty for other results."""
    if "angle_of_repose" not in attrs:
        return []
    if np.isfinite(attrs["angle_of_repose"]):
        fit = (f"{attrs['angle_of_repose']:.1f} deg (flank fit from r = {attrs['repose_fit_r0']:.3f} to "
               f"{attrs['repose_fit_r1']:.3f} m, rms residual {1e3 * attrs['angle_of_repose_residual']:.1f} mm)")
    else:
        fit = "not measured (fewer than 3 surface points on the middle of the flank)"
    lines = [f"angle of repose: {fit}, deposit height {attrs['deposit_height']:.3f} m"]
    if "kinetic_energy_peak" in attrs:
        if attrs.get("settled"):
            line = f"settled at t = {attrs['settled_time']:.4g} s"
            if "surface_motion_cells" in attrs:
                line += f"; over the next {attrs['hold_time']:.4g} s its surface moved {attrs['surface_motion_cells']:.2f} cells"
            lines.append(line)
        elif "kinetic_energy_last_relative" in attrs:  # (a peak of exactly 0: nothing to divide by)
            lines.append("not settled (time.stop_kinetic_energy): the kinetic energy left is "
                         f"{attrs['kinetic_energy_last_relative']:.1e} of its peak, "
                         f"{attrs['kinetic_energy_last_deposit_relative']:.1e} in the deposit"
                         + (f", {attrs['kinetic_energy_last_contact_relative']:.1e} in its grains in contact"
                            if "kinetic_energy_last_contact_relative" in attrs else ""))
        else:
            lines.append("not settled (time.stop_kinetic_energy): no kinetic energy so far")
    return lines


@dataclasses.dataclass
class FlankStress:
    """The stress under a 2D flank, in the frame of the fitted slope, per band of depth below the surface."""
    angle: float  # the flank's fitted angle [deg]
    bands: list  # (shallowest, deepest) depth of each band [m], measured normal to the slope
    cells: np.ndarray  # cells of grains in contact in each band
    lateral_ratio: np.ndarray  # median K = sigma_ss / sigma_nn (slope-parallel over slope-normal stress)
    shear_ratio: np.ndarray  # median |sigma_ns| / |sigma_nn| (tan theta in an infinite slope)
    stress_ratio: np.ndarray  # median q/p, q = sqrt(((sxx - syy)/2)^2 + sxy^2), p = -(sxx + syy)/2
    at_yield: np.ndarray  # share of the band's cells with q/p >= 0.98 of ``peak`` (nan without a peak)


def flank_stress(ds, level, bands, time=-1, peak=None) -> FlankStress:
    """The stress state under the middle of a 2D flank (x horizontal, y up, pile axis at x = 0).

    The stress of snapshot ``time`` is rotated into the slope's frame (normal ``n = (sin t, cos t)``,
    along the slope ``s = (cos t, -sin t)``, ``t`` the fitted flank angle); cells of grains in contact
    (``volume_fraction > level``, ``p > 0``) over the fitted part of the flank are grouped by their depth
    below the surface, normal to the slope, in ``bands`` (pairs of depths in metres).  A cohesionless
    Mohr-Coulomb material at yield, ``q/p = sin phi``, holds a slope ``t`` with the lateral ratio ``K``
    where ``tan^2 t = sin^2 phi (1 + K)^2 / 4 - (1 - K)^2 / 4`` (from the Mohr circle through the slope's
    plane; ``K = 1`` gives ``tan t = sin phi``, and the largest slope, ``t = phi``, needs
    ``K = (1 + sin^2 phi) / cos^2 phi``)."""
    r, h = deposit(ds, 1, [0.0], level, time=time)
    fit = angle_of_repose(r, h)
    t = np.radians(fit.angle)
    s = ds.isel(time=time)
    sxx, syy, sxy = (s[f"stress_{c}"].transpose("x", "y").values for c in ("xx", "yy", "xy"))
    alpha = s["volume_fraction"].transpose("x", "y").values
    n, a = np.array([np.sin(t), np.cos(t)]), np.array([np.cos(t), -np.sin(t)])

    def along(u, v):
        return u[0] * v[0] * sxx + (u[0] * v[1] + u[1] * v[0]) * sxy + u[1] * v[1] * syy

    snn, sss, sns = along(n, n), along(a, a), along(n, a)
    p = -0.5 * (sxx + syy)
    q = np.sqrt((0.5 * (sxx - syy)) ** 2 + sxy ** 2)
    X, Y = np.meshgrid(ds.x.values, _above_floor(ds.y.values), indexing="ij")
    depth = (np.interp(X, r, h) - Y) * np.cos(t)
    fitted = (X >= fit.r.min()) & (X <= fit.r.max()) if len(fit.r) else np.zeros_like(X, bool)
    grains = fitted & (alpha > level) & (p > 0) & (snn < 0)
    cells, K, tau, qp, yld = [], [], [], [], []
    for lo, hi in bands:
        m = grains & (depth > lo) & (depth <= hi)
        cells.append(int(m.sum()))
        K.append(np.median(sss[m] / snn[m]) if m.any() else np.nan)
        tau.append(np.median(np.abs(sns[m] / snn[m])) if m.any() else np.nan)
        qp.append(np.median(q[m] / p[m]) if m.any() else np.nan)
        yld.append(np.mean(q[m] / p[m] >= 0.98 * peak) if (m.any() and peak is not None) else np.nan)
    return FlankStress(fit.angle, list(bands), np.array(cells), np.array(K), np.array(tau), np.array(qp),
                       np.array(yld))


def mohr_coulomb_slope(stress_ratio, lateral_ratio):
    """The steepest slope [deg] a cohesionless Mohr-Coulomb material at yield (``q/p = stress_ratio``,
    ``= sin phi``) holds with the lateral ratio ``K = sigma_ss / sigma_nn`` (:func:`flank_stress`);
    nan where no slope is at yield with that ``K``."""
    s, k = np.asarray(stress_ratio, float), np.asarray(lateral_ratio, float)
    t2 = s ** 2 * (1.0 + k) ** 2 / 4.0 - (1.0 - k) ** 2 / 4.0
    return np.where(t2 >= 0, np.degrees(np.arctan(np.sqrt(np.where(t2 >= 0, t2, 0.0)))), np.nan)
