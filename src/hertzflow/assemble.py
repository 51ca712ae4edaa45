"""From a validated case to the objects a run needs: material, equations, faces, initial state.

The path of a run (docs/architecture.md): case file -> ``io.config`` ->
``assemble`` (once) -> ``numerics.loop`` (jitted) -> snapshots -> ``io.netcdf``.
"""
from __future__ import annotations

import os

import jax
import jax.numpy as jnp
import numpy as np

from .equations.compaction_euler import CompactionEuler
from .grid import Grid
from .io import config as C
from .materials import HertzMaterial, IdealGas
from .materials import thermo
from .numerics import boundaries as B
from .numerics.signals import Signal
from .numerics.step import Scheme


def build_grid(cfg: C.CaseConfig) -> Grid:
    g = cfg.grid
    return Grid(tuple(map(float, g.lower)), tuple(map(float, g.upper)), tuple(map(int, g.cells)))


def build_material(cfg: C.CaseConfig):
    m = cfg.material
    if isinstance(m, C.IdealGasMaterialConfig):
        return IdealGas(gamma=float(m.gamma))
    if isinstance(m, C.GranularMaterialConfig):
        from .materials.granular import GranularMaterial

        return GranularMaterial.from_grains(
            m.grain_density, m.grain_diameter, m.young_modulus, m.poisson_ratio, m.critical_volume_fraction,
            threshold_drop=m.threshold_drop, shear_scale=m.shear_scale, shear_modulus=m.shear_modulus,
            shear_law=m.shear_law,
        )
    return HertzMaterial.from_grains(
        m.grain_density, m.grain_diameter, m.young_modulus, m.poisson_ratio, m.critical_volume_fraction, m.gruneisen
    )


def build_equations(cfg: C.CaseConfig):
    d = cfg.dim
    g = tuple(float(v) for v in cfg.physics.gravity) or (0.0,) * d
    if isinstance(cfg.material, C.GranularMaterialConfig):  # hyperelastic: density, momentum, distortion A
        from .equations.hyperelastic import Hyperelastic

        r = cfg.relaxation
        mat = build_material(cfg)
        ys = r.yield_strain
        if r.model == "yield" and ys is None:
            from .analysis.hyperbolicity import stress_ratio_peak

            ys = stress_ratio_peak(mat)[1]
        return Hyperelastic(
            material=mat, gravity=g, dim=d, gravity_on=any(v != 0.0 for v in g),
            relaxation=r.model, relaxation_time=float(r.time), yield_strain=float(ys or 0.0),
            loose_relaxation=bool(r.loose_grains), loose_time=float(r.loose_time),
            gpr=cfg.numerics.distortion == "gpr", surface_distortion=cfg.numerics.surface_distortion,
            loose_flux=cfg.numerics.loose_flux,
            traction_dissipation=float(cfg.numerics.traction_dissipation),
            dilatancy=r.dilatancy_angle > 0, dilatancy_sine=float(np.sin(np.radians(r.dilatancy_angle))),
            critical_dilation=float(r.critical_dilation or 0.0),
            hysteresis=r.static_yield_strain is not None, static_yield_strain=float(r.static_yield_strain or 0.0),
            stop_inertial_number=float(r.stop_inertial_number), grain_diameter=float(cfg.material.grain_diameter),
            weakening_strain=float(r.weakening_strain), healing_time=float(r.healing_time),
        )
    return CompactionEuler(
        material=build_material(cfg),
        gravity=g,
        dim=d,
        energy=cfg.material.energy,
        gravity_on=any(v != 0.0 for v in g),
    )


def well_balanced_axes(cfg: C.CaseConfig) -> tuple:
    """Axes with gravity that get the hydrostatic reconstruction (``numerics.well_balanced``)."""
    n, m = cfg.numerics, cfg.material
    applies = (not isinstance(m, C.IdealGasMaterialConfig) and m.energy == "barotropic"
               and (n.reconstruction == "muscl-hancock" or n.flux == "acoustic"))
    if n.well_balanced is False or not applies:
        return ()
    axes = tuple(a for a, v in enumerate(cfg.physics.gravity) if v != 0.0)
    if n.well_balanced == "auto":  # periodic along gravity: no rest state to keep
        axes = tuple(a for a in axes if getattr(cfg.boundary, f"{'xyz'[a]}_lower").type != "periodic")
    return axes


def lateral_balance(cfg: C.CaseConfig) -> bool:
    """``numerics.lateral_balance`` where it applies: well-balanced first-order acoustic faces in 2D or 3D."""
    n = cfg.numerics
    return bool(n.lateral_balance and n.reconstruction == "godunov" and n.flux == "acoustic"
                and len(cfg.grid.cells) > 1 and well_balanced_axes(cfg))


def _friction(cfg: C.CaseConfig) -> dict:
    """``relaxation.loose_friction`` and ``loose_support``: the coefficient, the gravity axis and side, and whether that side's
    boundary is a no-slip floor."""
    mu = float(cfg.relaxation.loose_friction)
    support = bool(cfg.relaxation.loose_support)
    g = list(cfg.physics.gravity)
    if (mu <= 0 and not support) or not any(g):
        return {}
    a = int(np.argmax(np.abs(g)))
    side = -1 if g[a] < 0 else 1
    face = getattr(cfg.boundary, f"{'xyz'[a]}_{'lower' if side < 0 else 'upper'}")
    return dict(loose_friction=mu, loose_support=support, friction_axis=a, friction_side=side,
                friction_floor=face.type == "noslip", friction_column=cfg.relaxation.loose_load == "column",
                resting_face=support and cfg.numerics.resting_weight != "shared",
                resting_stack=support and cfg.numerics.resting_weight == "stack")


#: strips where they were measured to pay (docs/performance.md, "Strips, per model" and "Sub-strips per
#: thread"): the compaction equations in 1D and 2D, in strips of one sub-strip per CPU thread
#: (``strip_parts``) of this many cells each (1D float32 at 10^6 cells: 64-76 against 49-55 M
#: cell-updates/s in one pass); the granular model (2D: -8 to -30 %) and 3D (Hertz 64^3: -17 %,
#: granular: -13 %) run faster in one pass
DEFAULT_STRIP_CELLS = 32768
#: 2D: sub-strips of 16384 cells (2D Hertz at 512^2 on 2 cores: 17.5, 17.6 M cell-updates/s against 15.3,
#: 15.2 with 32768; 2D Euler 14.0, 14.4 against 13.3-14.9 with 8192; 2026-12-22)
STRIP_CELLS_2D = 16384


def strip_cells(cfg: C.CaseConfig) -> int:
    """``numerics.strip_cells``, or where it is unset, ``DEFAULT_STRIP_CELLS`` (2D: ``STRIP_CELLS_2D``) for
    the cases measured to gain, else 0 (one pass)."""
    n = cfg.numerics
    if n.strip_cells is not None:
        return int(n.strip_cells)
    if not _strips_pay(cfg):
        return 0
    return STRIP_CELLS_2D if len(cfg.grid.cells) == 2 else DEFAULT_STRIP_CELLS


def _strips_pay(cfg: C.CaseConfig) -> bool:
    """The compaction equations in 1D and 2D (not the granular model, not 3D): where strips, and sub-strips
    per thread, were measured to pay."""
    return len(cfg.grid.cells) < 3 and not isinstance(cfg.material, C.GranularMaterialConfig)


def cpu_threads() -> int:
    """The CPU threads XLA:CPU runs a fusion on: the cores this process may use."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # (not on Linux)
        return max(os.cpu_count() or 1, 1)


def strip_parts(cfg: C.CaseConfig) -> int:
    """Sub-strips per strip (``Scheme.strip_parts``): one per CPU thread for the compaction equations in 1D
    and 2D, whose fusions XLA:CPU would otherwise split by variable (on 2 cores: 2D Hertz at 512^2 17.5
    against 10.5-12.0 M cell-updates/s, 2D Euler 14.0-14.4 against 12.8-13.4, 1D Hertz at 10^6 cells
    33.5-34.5 against 30.4-30.7; docs/performance.md, "Sub-strips per thread"); one for the granular
    model and in 3D, which run in one pass."""
    return cpu_threads() if _strips_pay(cfg) else 1


def build_scheme(cfg: C.CaseConfig, devices: int = 1) -> Scheme:
    """The numerics of ``cfg``; ``devices``: how many the grid is split over (strips only on one
    CPU device: on a GPU they would serialise the work that its threads share)."""
    n = cfg.numerics
    strips = devices == 1 and jax.default_backend() == "cpu" and not any(cfg.physics.gravity[:1]) and not n.positivity
    return Scheme(
        reconstruction=n.reconstruction, limiter=n.limiter, flux=n.flux, cfl=float(cfg.time.cfl), positivity=n.positivity,
        well_balanced=well_balanced_axes(cfg), lateral_balance=lateral_balance(cfg), lateral_walls=n.lateral_walls,
        vacuum_fraction=float(n.vacuum_fraction),
        strip_cells=strip_cells(cfg) if strips else 0, strip_parts=strip_parts(cfg) if strips else 1,
        damping_time=float(cfg.preparation.damping_time), damping_until=float(cfg.preparation.until),
        gravity_ramp=float(cfg.preparation.gravity_ramp), curl_cleaning=float(n.curl_cleaning),
        constrained=n.distortion == "constrained", static_bound=n.static_bound, static_band=float(n.static_band),
        **_friction(cfg),
    )


def _signal(face) -> Signal:
    return Signal(
        value=float(face.value),
        amplitude=float(face.amplitude),
        start=float(face.start),
        duration=float(face.duration),
        period=float(face.period),
        times=tuple(map(float, face.times)),
        values=tuple(map(float, face.values)),
        shape=face.shape,
        count=int(face.count),
    )


def coverage(edges, lo, hi):
    """Fraction of each cell ``[edges[k], edges[k+1]]`` inside ``[lo, hi]`` (0..1); fractions within
    1e-9 of 0 or 1 are rounded to them (an interval ending on a cell edge: the round-off of the edges
    would load the next cell with 1e-15 and, on one side only, break the symmetry of a case)."""
    e = np.asarray(edges, float)
    f = np.clip(np.minimum(e[1:], hi) - np.maximum(e[:-1], lo), 0.0, None) / (e[1:] - e[:-1])
    return np.where(f < 1e-9, 0.0, np.where(f > 1.0 - 1e-9, 1.0, f))


def _face_shape(grid: Grid, axis: int):
    return tuple(1 if b == axis else n for b, n in enumerate(grid.cells))


def _along(x, b, dim):
    return np.asarray(x).reshape([-1 if c == b else 1 for c in range(dim)])


def region_weight(grid: Grid, axis: int, region):
    """Per face cell of a face normal to ``axis``: the fraction inside ``region`` (one ``[lo, hi]``
    per transverse axis, in increasing axis order); 1.0 without a region."""
    if region is None:
        return 1.0
    w = np.ones(_face_shape(grid, axis))
    for b, (lo, hi) in zip([b for b in range(grid.dim) if b != axis], region):
        w = w * _along(coverage(grid.edges(b), lo, hi), b, grid.dim)
    return w


def sleeper_weight_and_delay(grid: Grid, axis: int, face):
    """``(weight, delay)`` per face cell of a ``sleepers`` face (``numerics.boundaries``)."""
    track = "xyz".index(face.axis)
    e = grid.edges(track)
    n = np.arange(face.number)
    cov = np.stack([coverage(e, c - 0.5 * face.width, c + 0.5 * face.width) for c in face.first + n * face.spacing])
    weight = _along(cov.sum(axis=0), track, grid.dim) * np.ones(_face_shape(grid, axis))
    delay = _along(np.argmax(cov, axis=0) * face.spacing / face.speed, track, grid.dim) * np.ones(_face_shape(grid, axis))
    if face.extent is not None:
        (other,) = [b for b in range(grid.dim) if b not in (axis, track)]
        weight = weight * _along(coverage(grid.edges(other), *face.extent), other, grid.dim)
    return weight, delay


def _vacuum(numerics):
    """Ghost volume fraction of the unloaded cells of a pressure face: the vacuum treatment's."""
    return float(numerics.vacuum_fraction) if numerics is not None else 0.0


def build_face(face, grid: Grid | None = None, axis: int = 0, numerics: C.NumericsConfig | None = None):
    """The boundary object of one face config; ``grid`` and ``axis`` (the face normal) place
    regions and sleepers on the face cells; ``numerics``: the reconstruction a friction face accounts for."""
    if face.type == "velocity":
        return B.ImposedVelocity(velocity=_signal(face), weight=region_weight(grid, axis, face.region))
    if face.type == "pressure":
        return B.ImposedPressure(pressure=_signal(face), weight=region_weight(grid, axis, face.region),
                                 dx=float(grid.dx[axis]), vacuum=_vacuum(numerics))
    if face.type == "sleepers":
        weight, delay = sleeper_weight_and_delay(grid, axis, face)
        return B.SleeperLoad(pressure=_signal(face), weight=weight, delay=delay, dx=float(grid.dx[axis]),
                            vacuum=_vacuum(numerics))
    if face.type == "friction":
        n = numerics or C.NumericsConfig()
        return B.Friction(coefficient=float(face.coefficient), reconstruction=n.reconstruction, limiter=n.limiter)
    return B.BOUNDARIES[face.type]()


def build_faces(cfg: C.CaseConfig, grid: Grid | None = None):
    """``faces[axis] = (lower, upper)``; ``grid``: the case's grid (built from ``cfg`` if not given)."""
    grid = build_grid(cfg) if grid is None else grid
    return tuple(
        tuple(build_face(getattr(cfg.boundary, f"{a}_{side}"), grid, axis, cfg.numerics) for side in ("lower", "upper"))
        for axis, a in enumerate("xyz"[: cfg.dim])
    )


# -- initial condition -------------------------------------------------------------
def _velocity_vector(v, d):
    return [float(c) for c in v] if isinstance(v, list) else [float(v)] + [0.0] * (d - 1)


def state_primitive(eq, material, s: C.StateConfig):
    """Primitive values ``(rho, u..., [p - p_c])`` of a uniform state."""
    d = eq.dim
    if isinstance(material, IdealGas):
        rho = float(s.density)
    else:
        rho = material.grain_density * float(s.volume_fraction)
    w = [rho] + _velocity_vector(s.velocity, d)
    if eq.full:  # primitive: thermal pressure p - p_c (0 on the cold curve)
        pc = float(thermo.cold_pressure(material, np.float64(rho)))
        w.append(0.0 if s.pressure is None else float(s.pressure) - pc)
    if hasattr(eq, "complete_primitive"):  # more state than (rho, u): hyperelastic adds the distortion A
        return np.asarray(eq.complete_primitive(np.array(w)))
    return np.array(w)


def initial_primitive(cfg: C.CaseConfig, eq, grid: Grid) -> np.ndarray:
    """Primitive fields ``(nvar, *cells)`` at t = 0."""
    mat = eq.material
    init = cfg.initial
    shape = grid.cells
    X = grid.mesh()
    if isinstance(init, C.RiemannInitial):
        a = "xyz".index(init.axis)
        wl, wr = state_primitive(eq, mat, init.left), state_primitive(eq, mat, init.right)
        # Exact cell averages: the cell cut by the discontinuity holds the
        # volume-weighted mix of the two conserved states, so the initial mass
        # and momentum are exact and the waves start from the right place.
        e = grid.edges(a)
        f = np.clip((init.position - e[:-1]) / (e[1:] - e[:-1]), 0.0, 1.0)
        f = f.reshape([-1 if b == a else 1 for b in range(grid.dim)])
        ql = np.asarray(eq.to_conserved(wl.reshape(-1, *[1] * grid.dim)))
        qr = np.asarray(eq.to_conserved(wr.reshape(-1, *[1] * grid.dim)))
        q = f[None] * ql + (1.0 - f[None]) * qr
        return np.broadcast_to(np.asarray(eq.to_primitive(q)), (len(wl),) + shape).copy()
    if isinstance(init, C.UniformInitial):
        w = state_primitive(eq, mat, init.state)
        return np.broadcast_to(w.reshape(-1, *[1] * grid.dim), (len(w),) + shape).copy()
    if isinstance(init, C.PulseInitial):
        w0 = state_primitive(eq, mat, init.state)
        w = np.broadcast_to(w0.reshape(-1, *[1] * grid.dim), (len(w0),) + shape).copy()
        rho0 = w0[0]
        rho = rho0 * (1.0 + init.amplitude * np.exp(-(((X[0] - init.center) / init.width) ** 2)))
        # right-going simple wave: u - w(rho) constant (Riemann invariant)
        du = np.asarray(mat.riemann_invariant_increment(np.full_like(rho, rho0), rho))
        w[0] = rho
        w[1] = w0[1] + du
        return w
    if isinstance(init, C.BodyInitial):
        return body_primitive(cfg, eq, grid, init)
    if isinstance(init, C.SimpleWaveInitial):
        from .analysis.exact_for_case import simple_wave_params
        from .exact import simple_wave

        # exact cell averages of (rho, rho u): the finite-volume initial data
        rho, mom = simple_wave.simple_wave_cell_average(grid.edges(0), 0.0, **simple_wave_params(mat, init, grid))
        return np.stack([rho, mom / rho])
    raise TypeError(f"unknown initial condition {init!r}")


def body_surface(cfg: C.CaseConfig, grid: Grid, init) -> tuple[int, np.ndarray]:
    """``(up axis, surface height above grid.lower at every cell's horizontal position)`` of a body."""
    up = next(a for a, v in enumerate(cfg.physics.gravity) if v != 0.0)
    X = grid.mesh()
    horiz = [a for a in range(grid.dim) if a != up]
    if init.shape == "layer":
        return up, np.full(grid.cells, init.height)
    if init.shape == "box":
        inside = np.ones(grid.cells, bool)
        for k, a in enumerate(horiz):
            inside &= np.abs(X[a] - init.center[k]) <= 0.5 * init.width[k]
        return up, np.where(inside, init.height, 0.0)
    r = np.sqrt(sum((X[a] - init.center[k]) ** 2 for k, a in enumerate(horiz))) if horiz else np.zeros(grid.cells)
    heap = init.height - r * np.tan(np.radians(init.angle))
    return up, np.maximum(np.maximum(heap, 0.0), init.base)


def body_primitive(cfg: C.CaseConfig, eq, grid: Grid, init) -> np.ndarray:
    """Point values at cell centres of a body at rest (exact discrete rest state of a layer)."""
    mat = eq.material
    up, surface = body_surface(cfg, grid, init)
    depth = surface - (grid.mesh()[up] - grid.lower[up])
    inside = depth > 0
    g = abs(float(cfg.physics.gravity[up]))
    if init.profile == "hydrostatic":
        rho = np.asarray(mat.density_from_enthalpy(np.maximum(depth, 0.0) * g))
    else:
        rho = np.full(grid.cells, mat.grain_density * init.volume_fraction)
    rho = np.where(inside, rho, mat.grain_density * init.vacuum)
    w = np.zeros((1 + grid.dim,) + grid.cells)
    w[0] = rho
    if hasattr(eq, "complete_primitive"):
        w = np.asarray(eq.complete_primitive(w))
        # vacuum: the distortion of the reference packing (Hyperelastic.rest_state explains why)
        w = np.where(inside[None], w, np.asarray(eq.to_primitive(eq.rest_state(jnp.asarray(rho)))))
    return w
