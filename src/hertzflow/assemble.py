"""From a validated case to the objects a run needs: material, equations, faces, initial state.

The path of a run (docs/architecture.md): case file -> ``io.config`` ->
``assemble`` (once) -> ``numerics.loop`` (jitted) -> snapshots -> ``io.netcdf``.
"""
from __future__ import annotations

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

        return Hyperelastic(material=build_material(cfg), gravity=g, dim=d, gravity_on=any(v != 0.0 for v in g))
    return CompactionEuler(
        material=build_material(cfg),
        gravity=g,
        dim=d,
        energy=cfg.material.energy,
        gravity_on=any(v != 0.0 for v in g),
    )


def build_scheme(cfg: C.CaseConfig) -> Scheme:
    n = cfg.numerics
    return Scheme(
        reconstruction=n.reconstruction, limiter=n.limiter, flux=n.flux, cfl=float(cfg.time.cfl), positivity=n.positivity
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


def build_face(face):
    if face.type == "velocity":
        return B.ImposedVelocity(velocity=_signal(face))
    if face.type == "pressure":
        return B.ImposedPressure(pressure=_signal(face))
    return B.BOUNDARIES[face.type]()


def build_faces(cfg: C.CaseConfig):
    return tuple(
        (build_face(getattr(cfg.boundary, f"{a}_lower")), build_face(getattr(cfg.boundary, f"{a}_upper")))
        for a in "xyz"[: cfg.dim]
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
    if isinstance(init, C.SimpleWaveInitial):
        from .analysis.exact_for_case import simple_wave_params
        from .exact import simple_wave

        # exact cell averages of (rho, rho u): the finite-volume initial data
        rho, mom = simple_wave.simple_wave_cell_average(grid.edges(0), 0.0, **simple_wave_params(mat, init, grid))
        return np.stack([rho, mom / rho])
    raise TypeError(f"unknown initial condition {init!r}")
