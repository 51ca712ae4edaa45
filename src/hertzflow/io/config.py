"""Case files: TOML -> validated, typed configuration (pydantic v2).

Every key is checked before any compute: unknown keys, missing keys, wrong
types and values out of range raise :class:`CaseError` with one line naming
the key, the value and what is allowed.  ``--set section.key=value``
overrides reach every key (values are parsed as TOML, else taken as strings).
"""
from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import pydantic
from pydantic import BaseModel, ConfigDict, Field, model_validator


class CaseError(ValueError):
    """A case file or override that cannot be run; the message is one line."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


Positive = Annotated[float, Field(gt=0)]
Fraction = Annotated[float, Field(gt=0, lt=1)]


# -- material -----------------------------------------------------------------
class HertzMaterialConfig(_Strict):
    model: Literal["hertz"]
    energy: Literal["barotropic", "full"] = "barotropic"
    grain_density: Positive = Field(description="grain (solid) density rho_s [kg/m3]")
    grain_diameter: Positive = Field(description="grain diameter D [m]")
    young_modulus: Positive = Field(description="Young's modulus of the grains E_y [Pa]")
    poisson_ratio: Annotated[float, Field(gt=-1, lt=0.5)] = Field(description="Poisson ratio nu [-]")
    critical_volume_fraction: Fraction = Field(description="contact threshold alpha_c [-]")
    gruneisen: Annotated[float, Field(ge=0)] = Field(0.0, description="Gruneisen coefficient Gamma (energy = 'full') [-]")

    @model_validator(mode="after")
    def _full_needs_gruneisen(self):
        if self.energy == "full" and self.gruneisen <= 0:
            raise ValueError("material.gruneisen: must be > 0 when energy = 'full'")
        return self


class IdealGasMaterialConfig(_Strict):
    model: Literal["ideal_gas"]
    energy: Literal["full"] = "full"
    gamma: Annotated[float, Field(gt=1)] = Field(1.4, description="ratio of specific heats [-]")


class GranularMaterialConfig(_Strict):
    """Hertz grains with a shear-dependent contact threshold (model.md section 2): the
    hyperelastic equations (density, momentum, distortion A), barotropic, in 1, 2 or 3D."""

    model: Literal["granular"]
    energy: Literal["barotropic"] = "barotropic"
    grain_density: Positive = Field(description="grain (solid) density rho_s [kg/m3]")
    grain_diameter: Positive = Field(description="grain diameter D [m]")
    young_modulus: Positive = Field(description="Young's modulus of the grains E_y [Pa]")
    poisson_ratio: Annotated[float, Field(gt=-1, lt=0.5)] = Field(description="Poisson ratio nu [-]")
    critical_volume_fraction: Fraction = Field(description="contact threshold at zero shear alpha_c0 [-]")
    threshold_drop: Annotated[float, Field(ge=0)] = Field(
        0.0, description="drop Dalpha of the threshold with shear, alpha_c = alpha_c0 - Dalpha phi(gamma_s) [-] "
        "(< critical_volume_fraction)"
    )
    shear_scale: Positive = Field(0.1, description="shear strain gamma_0 of the threshold law [-]")
    shear_law: Literal["gaussian", "rational", "linear-saturating"] = Field(
        "gaussian",
        description="phi(gamma_s), x = gamma_s^2/gamma_0^2: 'gaussian' 1 - exp(-x), 'rational' x/(1 + x), "
        "'linear-saturating' min(gamma_s/gamma_0, 1)",
    )
    shear_modulus: Annotated[float, Field(ge=0)] = Field(
        0.0, description="optional classical shear energy mu/(2 rho_s) gamma_s^2, mu [Pa] (0: off)"
    )

    @model_validator(mode="after")
    def _threshold_stays_positive(self):
        if self.threshold_drop >= self.critical_volume_fraction:
            raise ValueError(
                f"material.threshold_drop = {self.threshold_drop}: must be < critical_volume_fraction "
                f"= {self.critical_volume_fraction}"
            )
        return self


MaterialConfig = Annotated[
    Union[HertzMaterialConfig, IdealGasMaterialConfig, GranularMaterialConfig], Field(discriminator="model")
]


# -- grid, time, numerics -----------------------------------------------------
class GridConfig(_Strict):
    lower: Annotated[list[float], Field(min_length=1, max_length=3)] = Field(description="lower corner [m]")
    upper: Annotated[list[float], Field(min_length=1, max_length=3)] = Field(description="upper corner [m]")
    cells: Annotated[list[Annotated[int, Field(ge=4)]], Field(min_length=1, max_length=3)] = Field(
        description="cells per axis (>= 4)"
    )

    @model_validator(mode="after")
    def _consistent(self):
        if not (len(self.lower) == len(self.upper) == len(self.cells)):
            raise ValueError("grid.lower, grid.upper, grid.cells: must have the same length (1, 2 or 3)")
        for i, (lo, up) in enumerate(zip(self.lower, self.upper)):
            if not up > lo:
                raise ValueError(f"grid.upper[{i}] = {up}: must be > grid.lower[{i}] = {lo}")
        return self


class TimeConfig(_Strict):
    end: Positive = Field(description="end time [s]")
    outputs: Annotated[int, Field(ge=1, le=100000)] = Field(10, description="snapshots after t = 0")
    cfl: Annotated[float, Field(gt=0, le=1)] = Field(0.8, description="Courant number")
    dt_min: Annotated[float, Field(ge=0)] = Field(
        0.0, description="smallest allowed step [s] (0: 1e-12 * end)"
    )
    stop_kinetic_energy: Annotated[float, Field(ge=0, lt=1)] = Field(
        0.0,
        description="settling criterion: stop (before time.end) after the first step at which the kinetic energy "
        "is below this fraction of its peak, with a snapshot of the settled state (0: off)",
    )
    hold: Annotated[float, Field(ge=0)] = Field(
        0.0, description="after settling (time.stop_kinetic_energy), continue this long and write a last snapshot [s]"
    )
    settle_window: Annotated[float, Field(ge=0)] = Field(
        0.0, description="the kinetic energy must stay below time.stop_kinetic_energy of its peak this long [s] "
        "(an oscillation passes through zero kinetic energy twice a period)"
    )


class NumericsConfig(_Strict):
    reconstruction: Literal["muscl-hancock", "godunov"] = "muscl-hancock"
    limiter: Literal["minmod", "vanleer", "mc"] = "minmod"
    flux: Literal["rusanov", "hll", "acoustic"] = Field(
        "rusanov",
        description="numerical flux: Rusanov (local Lax-Friedrichs), HLL, or 'acoustic' (granular model: the "
        "traction-velocity Godunov solver, no dissipation for grains at rest under continuous traction)",
    )
    precision: Literal["float64", "float32"] = "float64"
    positivity: bool = Field(
        False,
        description="keep density (and thermal energy) positive near vacuum: Zhang-Shu scaling of the "
        "MUSCL-Hancock face values and a first-order fallback in cells whose update is not admissible",
    )
    well_balanced: Literal["auto"] | bool = Field(
        "auto",
        description="hydrostatic reconstruction and well-balanced gravity, so that grains at rest under gravity "
        "stay at rest (barotropic hertz and granular materials, MUSCL-Hancock; with reconstruction = 'godunov' "
        "and flux = 'acoustic': the hydrostatic jump as a stationary wave of the flux); 'auto': on where it "
        "applies, along gravity axes that are not periodic",
    )
    lateral_balance: bool = Field(
        True,
        description="with well-balanced first-order acoustic faces (reconstruction = 'godunov', flux = "
        "'acoustic', 2D and 3D): each face also takes as a stationary wave the traction jump that the lateral "
        "stress gradients and the weight balance at rest, -dx_a (sum_{b != a} d sigma_ib/dx_b + rho g_i) for "
        "every component i, bounded by the jump itself; false: the weight along gravity only",
    )
    lateral_walls: bool = Field(
        False,
        description="with numerics.lateral_balance: a wall also takes the half cell of the lateral stress "
        "gradients between it and the edge cell's centre, t_wall = t_cell -+ dx_a/2 (sum_{b != a} d sigma_ib/dx_b), "
        "in the normal component (any wall) and the tangential ones (noslip), as it takes the half cell of the "
        "weight: the static state of the cells on a floor under a sloping surface (docs/piles.md, 'The weight of "
        "a loose cell on its support')",
    )
    static_bound: bool = Field(
        False,
        description="granular model, MUSCL-Hancock with flux = 'acoustic' (2D/3D): the traction jump that "
        "drives the face velocity is bounded by the jump of the cell tractions beyond the static balance, "
        "t_k+1 - t_k + dx_a (sum_{b != a} d sigma_ib/dx_b + rho g_i), so that a bed at rest in equilibrium "
        "does not creep where the limiter clips the stress's extrema (docs/ballast.md); computed in one pass "
        "(no strips)",
    )
    traction_dissipation: Annotated[float, Field(ge=0, le=1)] = Field(
        1.0,
        description="granular model with flux = 'acoustic': weight theta of the traction jump in the face velocity, "
        "u* = (Z_L u_L + Z_R u_R + theta (t_R - t_L)) / (Z_L + Z_R) (1: Godunov's acoustic solver); theta < 1 slows "
        "the creep of a bed under a static load by theta, and damps odd-even modes by as much (0: not at all; "
        "docs/ballast.md, 'The traction weight')",
    )
    static_band: Annotated[float, Field(ge=0, le=10)] = Field(
        0.0,
        description="well-balanced first-order acoustic faces (reconstruction = 'godunov', flux = 'acoustic', "
        "gravity): a dead band of the traction jump that drives the face velocity, beyond the static balance, of "
        "radius static_band rho_f |g| dx_a (that many of the face's cell weights): a face whose jump lies within it "
        "is at rest, and a larger jump is shortened by it; the faces' static states then tolerate a traction "
        "mismatch of that size, which the staircase surface of a heap needs; measured, a 30 degree heap then comes "
        "to rest, and heaps of 50 and 60 degrees stand too (docs/piles.md, 'A dead band of the face velocity'); "
        "0: off",
    )
    surface_distortion: Literal["donor", "contact"] = Field(
        "donor",
        description="granular model, flux = 'acoustic': the distortion carried across a face between grains in "
        "contact and loose grains or vacuum: 'donor' (upwind by the face velocity, as the mass) or 'contact' "
        "(the side in contact: the drifting distortion of loose grains does not enter the grains in contact)",
    )
    loose_flux: Literal["acoustic", "kinetic"] = Field(
        "acoustic",
        description="granular model, flux = 'acoustic': the flux of a face between two cells out of contact (a "
        "pressureless granular gas): 'acoustic' (the acoustic solver with the impedance rho |du|) or 'kinetic' "
        "(the kinetic flux of pressureless gas dynamics, each side's mass, momentum and distortion carried out "
        "at its own normal velocity: colliding loose grains merge and separating ones leave vacuum, docs/piles.md)",
    )
    resting_weight: Literal["shared", "cell", "stack"] = Field(
        "shared",
        description="granular model, well-balanced first-order acoustic faces with relaxation.loose_support: the "
        "weight of a loose cell resting on grains in contact: 'shared' (the face between them takes the mean of "
        "their two densities as its static jump, and the support impulses carry the rest of the loose cell's "
        "weight); 'cell' (unless it moves away, the face carries the loose cell's whole weight and the support "
        "cell's half cell, so that the pair has a static state); 'stack' (the face carries the weight of the "
        "whole run of loose cells above, whose upper cells hand their gravity down to the lowest one: a loose "
        "stack has a static state too); docs/piles.md, 'The weight of a loose cell on its support'",
    )
    distortion: Literal["conservative", "gpr", "constrained"] = Field(
        "conservative",
        description="granular model: evolve the distortion A in conservative form; 'gpr': add the "
        "Godunov-Peshkov-Romenski term u_k (dA_ij/dx_k - dA_ik/dx_j) so that A is carried by the flow "
        "where curl A has drifted; 'constrained' (2D/3D, MUSCL-Hancock): conservative form with constrained "
        "transport, the flux of A_ij along x_j taken from node values of A_ik u_k, so that a discrete curl A "
        "stays zero to round-off",
    )
    curl_cleaning: Annotated[float, Field(ge=0, le=0.5)] = Field(
        0.0,
        description="granular model in 2D/3D: parabolic cleaning of the involution curl A = 0, dA_i/dt = "
        "-nu curl curl A_i (each row of the distortion), given as the diffusion number nu dt / h^2 of a step "
        "(h: the smallest cell size; stable up to 0.5 in 2D, 0.25 in 3D); it damps the incompatible part of A "
        "and leaves a gradient unchanged (0: off)",
    )
    vacuum_fraction: Annotated[float, Field(ge=0, lt=0.01)] = Field(
        0.0,
        description="vacuum treatment: after every step, cells below this volume fraction are reset to rest at it "
        "(isotropic distortion); the mass this adds is reported (0: off)",
    )
    strip_cells: Annotated[int, Field(ge=0, le=100_000_000)] | None = Field(
        None,
        description="on one CPU device: compute each step in strips along x, each strip one sub-strip per "
        "CPU thread (the compaction equations in 1D and 2D) of about this many cells (at least 16 rows), so "
        "that its intermediates stay in cache (same results); unset: where that was measured to pay, 16384 "
        "in 2D (the compaction equations: 2D Euler and 2D Hertz at 512^2 1.7x and 1.6x on 2 cores) and "
        "32768 in 1D (1.6x at 10^6 cells in float64, 1.3x in float32), else one pass (the granular model "
        "and 3D ran 8-30 % slower in strips); never with gravity along x, numerics.positivity or "
        "numerics.static_bound; 0: one pass",
    )


class ParallelConfig(_Strict):
    """Domain decomposition over devices (XLA SPMD: halos are exchanged by the compiler)."""

    devices: Literal["auto"] | Annotated[int, Field(ge=1)] = Field(
        "auto", description="number of devices; 'auto': all that divide the decomposed axis evenly"
    )
    axis: Literal["auto", "x", "y", "z"] = Field("auto", description="grid axis split across devices ('auto': the longest)")


class RelaxationConfig(_Strict):
    """Irreversibility of the distortion (model.md section 2), all off by default: the default
    runs use no dissipation but the scheme's own."""

    model: Literal["none", "maxwell", "yield"] = Field(
        "none",
        description="'maxwell': the shear part of the distortion relaxes towards isotropy everywhere with time "
        "relaxation.time; 'yield': only where the shear strain exceeds relaxation.yield_strain, back to it",
    )
    time: Annotated[float, Field(ge=0)] = Field(
        0.0, description="relaxation time tau [s] (0: instantaneous; integrated exactly, stable for any tau)"
    )
    yield_strain: Annotated[float, Field(gt=0)] | None = Field(
        None, description="shear strain gamma_s beyond which 'yield' relaxes (default: the stress-ratio peak of the material)"
    )
    loose_grains: bool = Field(
        False, description="grains out of contact (delta <= 0) forget their distortion: relaxed to isotropy, and "
        "its volume to the density's (rho_0 det A = rho), with relaxation.loose_time"
    )
    loose_time: Annotated[float, Field(ge=0)] = Field(0.0, description="relaxation time of loose grains [s] (0: at once)")
    loose_friction: Annotated[float, Field(ge=0, le=10)] = Field(
        0.0, description="Coulomb friction coefficient of loose grains (out of contact) on the grains below them "
        "(along gravity) and on a no-slip floor: a closure for partly filled surface cells (0: off)"
    )
    dilatancy_angle: Annotated[float, Field(ge=0, lt=90)] = Field(
        0.0, description="dilatancy angle psi [degrees] of the 'yield' relaxation's plastic flow: each unit of "
        "plastic shear dilates the packing by sin psi (d ln J_p = sin psi d gamma_p), carried by the grains as the "
        "elastic density rho J_p (0: isochoric plastic flow, the default)"
    )
    critical_dilation: Annotated[float, Field(gt=0, le=1)] | None = Field(
        None, description="largest plastic dilation zeta_max = ln J_p, approached exponentially: the critical state, "
        "beyond which the plastic flow is isochoric (needed with relaxation.dilatancy_angle > 0)"
    )
    static_yield_strain: Annotated[float, Field(gt=0)] | None = Field(
        None, description="shear strain up to which grains at rest hold before the 'yield' relaxation lets them flow "
        "(above relaxation.yield_strain, which becomes the yield of flowing grains); grains whose plastic shear rate "
        "falls below relaxation.stop_inertial_number come to rest and hold again up to it (None: no hysteresis)"
    )
    stop_inertial_number: Annotated[float, Field(gt=0, le=1)] = Field(
        1e-3, description="inertial number I = gamma' d / sqrt(p / rho_s) below which a plastic flow stops "
        "(relaxation.static_yield_strain; the quasi-static limit of granular flow, about 1e-3)"
    )
    weakening_strain: Annotated[float, Field(ge=0, le=1)] = Field(
        0.0, description="plastic shear strain over which flowing grains lose their static yield "
        "(relaxation.static_yield_strain; slip weakening, 0: at once)"
    )
    healing_time: Annotated[float, Field(ge=0)] = Field(
        0.0, description="time [s] in which grains at rest regain their static yield (relaxation.static_yield_strain; "
        "0: at once)"
    )
    loose_support: bool = Field(
        False, description="loose grains (out of contact) resting on grains or on a no-slip floor below them are "
        "held: their approach velocity is stopped and its momentum handed to the cell below (unilateral contact, "
        "momentum conserved), so that partly filled surface cells rest instead of raining into the grains"
    )
    loose_load: Literal["own", "column"] = Field(
        "own", description="normal load of relaxation.loose_friction on a loose cell's contact with the cell below: "
        "'own': its own weight; 'column': the weight of the unbroken run of loose cells from it upwards (a stack of "
        "loose surface cells rests on its lowest cell, whose contact then carries the whole stack's friction)"
    )


class PreparationConfig(_Strict):
    """Dynamic relaxation (Otter 1966): a momentum drag during a preparation phase, so that a body
    released out of equilibrium (a heap built stress-free) settles into a static state of the model
    before the physical run; off by default, and no drag acts after ``until``."""

    damping_time: Annotated[float, Field(ge=0)] = Field(
        0.0, description="momentum decay time during the preparation [s] (integrated exactly; 0: off)"
    )
    until: Annotated[float, Field(ge=0)] = Field(0.0, description="end of the preparation phase [s]")
    gravity_ramp: Annotated[float, Field(ge=0)] = Field(
        0.0, description="gravity rises from 0 to its value over this time [s] as sin^2(pi t / 2 T), so that a "
        "body built stress-free (its equilibrium without gravity) is loaded through quasi-static states "
        "(0: full gravity from the start)"
    )


class PhysicsConfig(_Strict):
    gravity: list[float] = Field(default_factory=list, description="gravity vector [m/s2] (one per axis)")


# -- boundaries -----------------------------------------------------------------
class SignalConfig(_Strict):
    value: float = 0.0
    amplitude: float = 0.0
    start: Annotated[float, Field(ge=0)] = 0.0
    duration: Annotated[float, Field(ge=0)] = 0.0
    period: Annotated[float, Field(ge=0)] = 0.0
    count: Annotated[int, Field(ge=0)] = 0
    shape: Literal["half-sine", "haversine", "square", "step"] = "half-sine"
    times: list[float] = Field(default_factory=list)
    values: list[float] = Field(default_factory=list)

    @model_validator(mode="after")
    def _table(self):
        if len(self.times) != len(self.values):
            raise ValueError("times, values: must have the same length")
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ValueError("times: must be increasing")
        if self.amplitude != 0 and self.shape != "step" and self.duration <= 0:
            raise ValueError(f"duration = {self.duration}: a pulse needs duration > 0")
        return self


class SimpleFace(_Strict):
    """``wall``: free slip; ``noslip``: a wall at rest that holds the grains (every velocity component
    reversed in the ghost cells)."""

    type: Literal["transmissive", "wall", "periodic", "noslip"]


class FrictionFace(_Strict):
    """A Coulomb frictional wall: shear traction ``mu sigma_n`` while the grains slide on it, no slip below
    (``numerics.boundaries``); ``coefficient = 0`` is the free-slip ``wall``."""

    type: Literal["friction"]
    coefficient: Annotated[float, Field(ge=0)] = Field(description="Coulomb friction coefficient mu [-]")


#: ``[lo, hi]`` along one axis [m]
Interval = Annotated[list[float], Field(min_length=2, max_length=2)]
_REGION = (
    "loaded part of the face: one [lo, hi] per transverse axis in axis order (2D: one, 3D: two) [m]; "
    "outside it the face imposes zero (velocity: a wall; pressure: traction-free); default: the whole face"
)


class VelocityFace(SignalConfig):
    type: Literal["velocity"]
    region: list[Interval] | None = Field(None, description=_REGION)


class PressureFace(SignalConfig):
    type: Literal["pressure"]
    region: list[Interval] | None = Field(None, description=_REGION)


class SleepersFace(SignalConfig):
    """A train loading the face through sleepers: the signal is the pressure under the first sleeper;
    sleeper ``n`` (centred at ``first + n spacing``) carries it delayed by ``n spacing / speed``;
    traction-free between the sleepers."""

    type: Literal["sleepers"]
    first: float = Field(description="centre of the first sleeper along the track axis [m]")
    spacing: Positive = Field(description="distance between sleeper centres [m]")
    width: Positive = Field(description="sleeper width along the track [m] (< spacing)")
    number: Annotated[int, Field(ge=1)] = Field(description="number of sleepers")
    speed: Positive = Field(description="train speed [m/s]")
    axis: Literal["x", "y", "z"] = Field("x", description="track axis (a grid axis other than the face's own)")
    extent: Interval | None = Field(
        None, description="3D: sleeper length, [lo, hi] along the remaining transverse axis [m]; default: the whole face"
    )


FaceConfig = Annotated[
    Union[SimpleFace, FrictionFace, VelocityFace, PressureFace, SleepersFace], Field(discriminator="type")
]


class BoundaryConfig(_Strict):
    x_lower: FaceConfig = SimpleFace(type="transmissive")
    x_upper: FaceConfig = SimpleFace(type="transmissive")
    y_lower: FaceConfig = SimpleFace(type="transmissive")
    y_upper: FaceConfig = SimpleFace(type="transmissive")
    z_lower: FaceConfig = SimpleFace(type="transmissive")
    z_upper: FaceConfig = SimpleFace(type="transmissive")

    @model_validator(mode="before")
    @classmethod
    def _names(cls, data):
        # `x_lower = "wall"` is shorthand for `x_lower = { type = "wall" }`
        if isinstance(data, dict):
            return {k: ({"type": v} if isinstance(v, str) else v) for k, v in data.items()}
        return data

    @model_validator(mode="after")
    def _periodic_pairs(self):
        for a in "xyz":
            lo, hi = getattr(self, f"{a}_lower").type, getattr(self, f"{a}_upper").type
            if (lo == "periodic") != (hi == "periodic"):
                raise ValueError(
                    f"boundary.{a}_lower = '{lo}', boundary.{a}_upper = '{hi}': periodic must be set on both faces"
                )
        return self

    @model_validator(mode="after")
    def _loaded_faces(self):
        for name in (f"{a}_{s}" for a in "xyz" for s in ("lower", "upper")):
            f = getattr(self, name)
            for i, iv in enumerate(getattr(f, "region", None) or []):
                if not iv[0] < iv[1]:
                    raise ValueError(f"boundary.{name}.region[{i}] = {iv}: needs lo < hi")
            if f.type != "sleepers":
                continue
            if not f.width < f.spacing:
                raise ValueError(f"boundary.{name}.width = {f.width}: must be < spacing = {f.spacing}")
            if f.axis == name[0]:
                raise ValueError(
                    f"boundary.{name}.axis = '{f.axis}': must be a grid axis other than the face's own axis '{name[0]}'"
                )
            if f.extent is not None and not f.extent[0] < f.extent[1]:
                raise ValueError(f"boundary.{name}.extent = {f.extent}: needs lo < hi")
        return self

    def _check_grid(self, grid: "GridConfig"):
        """Checks of regions and sleepers against the grid (called by ``CaseConfig``)."""
        d = len(grid.cells)

        def inside(name, key, iv, b):
            lo, hi, along = grid.lower[b], grid.upper[b], "xyz"[b]
            if not (lo <= iv[0] and iv[1] <= hi):
                raise ValueError(f"boundary.{name}.{key} = {iv}: must lie in the grid along {along}, [{lo}, {hi}]")

        for name in (f"{a}_{s}" for a in "xyz"[:d] for s in ("lower", "upper")):
            f = getattr(self, name)
            own = "xyz".index(name[0])
            across = [b for b in range(d) if b != own]
            region = getattr(f, "region", None)
            if region is not None:
                axes = ", ".join("xyz"[b] for b in across) or "none in 1D"
                if len(region) != len(across):
                    raise ValueError(
                        f"boundary.{name}.region = {region}: needs {len(across)} interval(s) [lo, hi], one per "
                        f"transverse axis ({axes})"
                    )
                for i, (iv, b) in enumerate(zip(region, across)):
                    inside(name, f"region[{i}]", iv, b)
            if f.type != "sleepers":
                continue
            if d == 1:
                raise ValueError(f"boundary.{name}.type = 'sleepers': needs a 2D or 3D grid")
            track = "xyz".index(f.axis)
            if track >= d:
                raise ValueError(f"boundary.{name}.axis = '{f.axis}': the grid has {d} axes")
            span = [f.first - 0.5 * f.width, f.first + (f.number - 1) * f.spacing + 0.5 * f.width]
            lo, hi = grid.lower[track], grid.upper[track]
            if not (lo <= span[0] and span[1] <= hi):
                raise ValueError(
                    f"boundary.{name}.first = {f.first}: the sleepers (number = {f.number}, spacing = {f.spacing}, "
                    f"width = {f.width}) span [{span[0]:g}, {span[1]:g}] along {f.axis}: must lie in the grid, [{lo}, {hi}]"
                )
            if f.extent is not None:
                if d != 3:
                    raise ValueError(f"boundary.{name}.extent = {f.extent}: only in 3D (the sleeper length)")
                (other,) = [b for b in across if b != track]
                inside(name, "extent", f.extent, other)


# -- initial condition ----------------------------------------------------------
class StateConfig(_Strict):
    """A uniform state: granular (volume_fraction) or gas (density, pressure)."""

    volume_fraction: Fraction | None = Field(None, description="solid volume fraction alpha [-]")
    density: Positive | None = Field(None, description="bulk density [kg/m3] (gas cases)")
    velocity: float | list[float] = Field(0.0, description="velocity [m/s] (a list in 2D/3D)")
    pressure: Annotated[float, Field(ge=0)] | None = Field(
        None, description="pressure [Pa] (full energy; granular default: the contact pressure, no thermal part)"
    )


class RiemannInitial(_Strict):
    type: Literal["riemann"]
    position: float = 0.0
    axis: Literal["x", "y", "z"] = "x"
    left: StateConfig
    right: StateConfig


class UniformInitial(_Strict):
    type: Literal["uniform"]
    state: StateConfig


class PulseInitial(_Strict):
    """A small Gaussian compression pulse on a uniform state, travelling right (simple wave)."""

    type: Literal["pulse"]
    state: StateConfig
    amplitude: Annotated[float, Field(gt=-1, lt=1)] = Field(description="relative volume-fraction amplitude")
    center: float = 0.0
    width: Positive = Field(description="Gaussian half-width [m]")


class SimpleWaveInitial(_Strict):
    """Right-going smooth simple wave ``alpha0 + A sin(2 pi x/L)`` (periodic), exact before breaking."""

    type: Literal["simple_wave"]
    volume_fraction: Fraction
    amplitude: Annotated[float, Field(gt=0, lt=1)] = Field(description="volume-fraction amplitude A [-]")


class BodyInitial(_Strict):
    """A body of grains at rest under gravity, in vacuum: a layer, a box (a column) or a heap.

    ``up`` is the axis opposite to gravity; heights are measured along it from
    ``grid.lower``.  ``profile = "hydrostatic"``: the volume fraction that
    balances the weight of the grains above, ``h(rho) = |g| (surface - height)``
    (the exact rest state of a layer; a column or heap so compacted then
    collapses or stands by its shear strength); ``"uniform"``: ``volume_fraction``.
    """

    type: Literal["body"]
    shape: Literal["layer", "box", "heap"] = Field(description="'layer': the full width; 'box': a rectangle or "
                                                  "cuboid; 'heap': a wedge (2D) or cone (3D)")
    height: Positive = Field(description="top of the layer or box, peak of the heap, above grid.lower [m]")
    center: list[float] = Field(default_factory=list, description="box/heap: centre along the horizontal axes [m]")
    width: list[Annotated[float, Field(gt=0)]] = Field(
        default_factory=list, description="box: full width along each horizontal axis [m]"
    )
    angle: Annotated[float, Field(gt=0, lt=90)] | None = Field(None, description="heap: slope of the flanks [degrees]")
    base: Annotated[float, Field(ge=0)] = Field(0.0, description="heap: height of a flat layer under it [m]")
    profile: Literal["hydrostatic", "uniform"] = "hydrostatic"
    volume_fraction: Fraction | None = Field(None, description="profile 'uniform': the packing [-]")
    vacuum: Annotated[float, Field(gt=0, lt=0.01)] = Field(
        1e-8, description="volume fraction outside the body [-] (match numerics.vacuum_fraction)"
    )


InitialConfig = Annotated[
    Union[RiemannInitial, UniformInitial, PulseInitial, SimpleWaveInitial, BodyInitial], Field(discriminator="type")
]


class ProbeConfig(_Strict):
    """A sensor: the cell containing ``position`` is recorded after every time step."""

    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]+$")]
    position: Annotated[list[float], Field(min_length=1, max_length=3)] = Field(description="point [m], one value per axis")


class OutputConfig(_Strict):
    figures: bool = True
    probes: list[ProbeConfig] = Field(default_factory=list, description="sensors recorded at every step")
    exact: bool = Field(True, description="compare with the exact solution when the case has one")
    vtk: bool = Field(False, description="also write a ParaView time series: DIR/<name>.pvd + DIR/<name>_vtk/*.vti")
    checkpoints: bool = Field(True, description="write DIR/<name>.checkpoint.npz (for --restart)")
    checkpoint_interval: Annotated[float, Field(gt=0)] = Field(
        300.0, description="wall-clock seconds between checkpoints (also written at every snapshot) [s]"
    )


class CaseConfig(_Strict):
    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]+$")]
    description: str = ""
    material: MaterialConfig
    grid: GridConfig
    time: TimeConfig
    numerics: NumericsConfig = NumericsConfig()
    physics: PhysicsConfig = PhysicsConfig()
    relaxation: RelaxationConfig = RelaxationConfig()
    preparation: PreparationConfig = PreparationConfig()
    parallel: ParallelConfig = ParallelConfig()
    boundary: BoundaryConfig = BoundaryConfig()
    initial: InitialConfig
    output: OutputConfig = OutputConfig()

    @property
    def dim(self) -> int:
        return len(self.grid.cells)

    @model_validator(mode="after")
    def _cross_checks(self):
        d = self.dim
        if self.numerics.flux == "acoustic" and not isinstance(self.material, GranularMaterialConfig):
            raise ValueError(f"numerics.flux = 'acoustic': needs material.model = 'granular' (the traction-velocity "
                             f"solver of the hyperelastic model), not {self.material.model!r}; use 'rusanov' or 'hll'")
        if self.numerics.curl_cleaning > 0 and (not isinstance(self.material, GranularMaterialConfig) or d < 2):
            raise ValueError(f"numerics.curl_cleaning = {self.numerics.curl_cleaning}: cleans the distortion of the "
                             f"granular model in 2D or 3D (material.model = 'granular', 2 or 3 grid axes); use 0 here")
        if d == 3 and self.numerics.curl_cleaning > 0.25:
            raise ValueError(f"numerics.curl_cleaning = {self.numerics.curl_cleaning}: must be <= 0.25 in 3D (the "
                             f"stability limit of the explicit diffusion; 0.5 in 2D)")
        if self.numerics.distortion == "constrained":
            n = self.numerics
            if not isinstance(self.material, GranularMaterialConfig) or d < 2:
                raise ValueError("numerics.distortion = 'constrained': constrained transport of the distortion of the "
                                 "granular model in 2D or 3D (material.model = 'granular', 2 or 3 grid axes)")
            if n.reconstruction != "muscl-hancock" or n.positivity:
                raise ValueError("numerics.distortion = 'constrained': needs numerics.reconstruction = 'muscl-hancock' "
                                 "and numerics.positivity = false (it builds on the Hancock half-step cell states)")
        if self.numerics.static_bound:
            n = self.numerics
            if not (isinstance(self.material, GranularMaterialConfig) and d >= 2 and n.flux == "acoustic"
                    and n.reconstruction == "muscl-hancock" and not n.positivity):
                raise ValueError("numerics.static_bound = true: bounds the traction jump of the acoustic flux on "
                                 "MUSCL-Hancock faces; needs material.model = 'granular', 2 or 3 grid axes, "
                                 "numerics.flux = 'acoustic', reconstruction = 'muscl-hancock' and positivity = false")
        if self.numerics.traction_dissipation != 1.0 and not (
                isinstance(self.material, GranularMaterialConfig) and self.numerics.flux == "acoustic"):
            raise ValueError(f"numerics.traction_dissipation = {self.numerics.traction_dissipation}: weighs the traction "
                             "jump of the acoustic flux; needs material.model = 'granular' and numerics.flux = 'acoustic'")
        if self.numerics.static_band > 0 and not (
                self.numerics.flux == "acoustic" and self.numerics.reconstruction == "godunov"
                and any(self.physics.gravity) and self.numerics.well_balanced is not False):
            raise ValueError(f"numerics.static_band = {self.numerics.static_band}: a dead band of the balanced faces' "
                             "traction jump; needs numerics.flux = 'acoustic', reconstruction = 'godunov', gravity and "
                             "numerics.well_balanced not false")
        if self.physics.gravity and len(self.physics.gravity) != d:
            raise ValueError(f"physics.gravity = {self.physics.gravity}: needs {d} component(s), one per axis")
        gas = isinstance(self.material, IdealGasMaterialConfig)
        states = []
        init = self.initial
        if isinstance(init, RiemannInitial):
            states = [("initial.left", init.left), ("initial.right", init.right)]
            if "xyz".index(init.axis) >= d:
                raise ValueError(f"initial.axis = '{init.axis}': the grid has {d} axis/axes")
        elif isinstance(init, (UniformInitial, PulseInitial)):
            states = [("initial.state", init.state)]
        elif isinstance(init, BodyInitial):
            if gas:
                raise ValueError("initial.type = 'body': needs a granular material (hertz or granular)")
            g = self.physics.gravity
            down = [a for a, v in enumerate(g) if v != 0]
            if len(down) != 1:
                raise ValueError(f"physics.gravity = {g}: initial.type = 'body' needs gravity along exactly one axis")
            up = down[0]
            if not self.grid.lower[up] < self.grid.lower[up] + init.height <= self.grid.upper[up]:
                raise ValueError(f"initial.height = {init.height}: must be within the grid along '{'xyz'[up]}' "
                                 f"(0 < height <= {self.grid.upper[up] - self.grid.lower[up]})")
            nh = d - 1
            if init.shape in ("box", "heap") and len(init.center) != nh:
                raise ValueError(f"initial.center = {init.center}: needs {nh} component(s), one per horizontal axis")
            if init.shape == "box" and len(init.width) != nh:
                raise ValueError(f"initial.width = {init.width}: needs {nh} component(s), one per horizontal axis")
            if init.shape == "heap" and init.angle is None:
                raise ValueError("initial.angle: missing (a heap needs the slope of its flanks, in degrees)")
            if init.profile == "uniform" and init.volume_fraction is None:
                raise ValueError("initial.volume_fraction: missing (profile = 'uniform' needs it)")
            if self.material.energy != "barotropic":
                raise ValueError("initial.type = 'body': needs material.energy = 'barotropic'")
            if init.vacuum < self.numerics.vacuum_fraction:
                raise ValueError(f"initial.vacuum = {init.vacuum}: must be >= numerics.vacuum_fraction = "
                                 f"{self.numerics.vacuum_fraction} (else the vacuum treatment adds mass at once)")
        elif isinstance(init, SimpleWaveInitial):
            if gas or self.material.energy != "barotropic" or d != 1:
                raise ValueError("initial.type = 'simple_wave': needs a 1D barotropic hertz material")
            if init.volume_fraction - init.amplitude <= self.material.critical_volume_fraction:
                raise ValueError(
                    f"initial.amplitude = {init.amplitude}: volume_fraction - amplitude must stay above "
                    f"material.critical_volume_fraction = {self.material.critical_volume_fraction}"
                )
            if init.volume_fraction + init.amplitude >= 1:
                raise ValueError(f"initial.amplitude = {init.amplitude}: volume_fraction + amplitude must stay below 1")
            if self.boundary.x_lower.type != "periodic":
                raise ValueError("boundary.x_lower: the simple wave needs periodic boundaries")
        for where, s in states:
            if gas:
                if s.density is None or s.pressure is None:
                    raise ValueError(f"{where}: an ideal-gas state needs density and pressure")
                if s.volume_fraction is not None:
                    raise ValueError(f"{where}.volume_fraction: not used by an ideal gas (give density)")
            else:
                if s.volume_fraction is None:
                    raise ValueError(f"{where}.volume_fraction: missing (a granular state needs it)")
                if s.density is not None:
                    raise ValueError(f"{where}.density: give volume_fraction for granular states, not density")
                if s.pressure is not None and self.material.energy != "full":
                    raise ValueError(f"{where}.pressure: only for energy = 'full' (barotropic pressure is p_c(alpha))")
            v = s.velocity
            if isinstance(v, list) and len(v) != d:
                raise ValueError(f"{where}.velocity = {v}: needs {d} component(s)")
        names = [p.name for p in self.output.probes]
        if len(set(names)) != len(names):
            raise ValueError(f"output.probes: names must be unique, got {names}")
        for i, pr in enumerate(self.output.probes):
            if len(pr.position) != d:
                raise ValueError(f"output.probes[{i}].position = {pr.position}: needs {d} component(s)")
            for a, x in enumerate(pr.position):
                if not self.grid.lower[a] <= x <= self.grid.upper[a]:
                    raise ValueError(
                        f"output.probes[{i}].position[{a}] = {x}: must lie in the grid, "
                        f"[{self.grid.lower[a]}, {self.grid.upper[a]}]"
                    )
        if self.numerics.well_balanced is True:
            n = self.numerics
            ok = not gas and self.material.energy == "barotropic" and (n.reconstruction == "muscl-hancock"
                                                                        or n.flux == "acoustic")
            if not ok:
                raise ValueError("numerics.well_balanced = true: needs a barotropic hertz or granular material and "
                                 "reconstruction = 'muscl-hancock' (or 'godunov' with flux = 'acoustic')")
        if self.numerics.surface_distortion != "donor" and not (
                isinstance(self.material, GranularMaterialConfig) and self.numerics.flux == "acoustic"):
            raise ValueError(f"numerics.surface_distortion = '{self.numerics.surface_distortion}': needs "
                             "material.model = 'granular' and numerics.flux = 'acoustic'")
        if self.numerics.loose_flux != "acoustic" and not (
                isinstance(self.material, GranularMaterialConfig) and self.numerics.flux == "acoustic"):
            raise ValueError(f"numerics.loose_flux = '{self.numerics.loose_flux}': needs "
                             "material.model = 'granular' and numerics.flux = 'acoustic'")
        if self.numerics.resting_weight != "shared" and not (
                isinstance(self.material, GranularMaterialConfig) and self.numerics.flux == "acoustic"
                and self.numerics.reconstruction == "godunov" and self.relaxation.loose_support
                and self.numerics.well_balanced is not False):
            raise ValueError(f"numerics.resting_weight = '{self.numerics.resting_weight}': needs material.model = "
                             "'granular', numerics.flux = 'acoustic', reconstruction = 'godunov' and "
                             "relaxation.loose_support = true")
        if self.numerics.lateral_walls and not self.numerics.lateral_balance:
            raise ValueError("numerics.lateral_walls = true: needs numerics.lateral_balance = true")
        if self.numerics.vacuum_fraction > 0 and gas:
            raise ValueError("numerics.vacuum_fraction: only for granular materials (hertz or granular)")
        pr = self.preparation
        if (pr.damping_time > 0) != (pr.until > 0):
            raise ValueError(f"preparation: damping_time = {pr.damping_time} and until = {pr.until} must be set "
                             "together (both > 0) or not at all")
        if pr.gravity_ramp > 0 and not any(self.physics.gravity):
            raise ValueError(f"preparation.gravity_ramp = {pr.gravity_ramp}: needs physics.gravity")
        r = self.relaxation
        if r.loose_friction > 0 and not (isinstance(self.material, GranularMaterialConfig) and any(self.physics.gravity)):
            raise ValueError(f"relaxation.loose_friction = {r.loose_friction}: needs material.model = 'granular' "
                             "and gravity")
        if r.loose_load != "own" and r.loose_friction <= 0:
            raise ValueError(f"relaxation.loose_load = '{r.loose_load}': the load of the loose grains' friction, needs "
                             "relaxation.loose_friction > 0")
        if r.loose_support and not (isinstance(self.material, GranularMaterialConfig) and any(self.physics.gravity)):
            raise ValueError("relaxation.loose_support = true: needs material.model = 'granular' and gravity")
        if (r.model != "none" or r.loose_grains) and not isinstance(self.material, GranularMaterialConfig):
            raise ValueError(f"relaxation.model = '{r.model}': relaxes the distortion, needs material.model = 'granular'")
        if r.dilatancy_angle > 0 and r.model != "yield":
            raise ValueError(f"relaxation.dilatancy_angle = {r.dilatancy_angle}: dilates the yield relaxation's "
                             "plastic flow, needs relaxation.model = 'yield'")
        if r.dilatancy_angle > 0 and r.critical_dilation is None:
            raise ValueError(f"relaxation.dilatancy_angle = {r.dilatancy_angle}: needs relaxation.critical_dilation "
                             "(the largest plastic dilation ln J_p, in (0, 1])")
        if r.static_yield_strain is not None and r.model != "yield":
            raise ValueError(f"relaxation.static_yield_strain = {r.static_yield_strain}: the static yield of the "
                             "yield relaxation, needs relaxation.model = 'yield'")
        if r.static_yield_strain is not None and r.yield_strain is None:
            raise ValueError(f"relaxation.static_yield_strain = {r.static_yield_strain}: needs relaxation.yield_strain "
                             "(the yield of flowing grains, below it)")
        if r.static_yield_strain is not None and r.static_yield_strain <= r.yield_strain:
            raise ValueError(f"relaxation.static_yield_strain = {r.static_yield_strain}: must be above "
                             f"relaxation.yield_strain = {r.yield_strain} (grains at rest hold more than flowing ones)")
        for key in ("stop_inertial_number", "weakening_strain", "healing_time"):
            if getattr(r, key) != type(r).model_fields[key].default and r.static_yield_strain is None:
                raise ValueError(f"relaxation.{key}: only used with relaxation.static_yield_strain")
        if r.critical_dilation is not None and r.dilatancy_angle == 0:
            raise ValueError("relaxation.critical_dilation: only used with relaxation.dilatancy_angle > 0")
        if r.yield_strain is not None and r.model != "yield":
            raise ValueError("relaxation.yield_strain: only used with relaxation.model = 'yield'")
        if self.time.settle_window > 0 and not self.time.stop_kinetic_energy:
            raise ValueError("time.settle_window: needs time.stop_kinetic_energy > 0")
        if self.time.hold > 0 and not self.time.stop_kinetic_energy:
            raise ValueError("time.hold: needs time.stop_kinetic_energy > 0 (it is the time held after settling)")
        axes_used = "xyz"[:d]
        for a in "xyz":
            for side in ("lower", "upper"):
                f = getattr(self.boundary, f"{a}_{side}")
                if a not in axes_used and f.type != "transmissive":
                    raise ValueError(f"boundary.{a}_{side}: the grid has no {a} axis")
        self.boundary._check_grid(self.grid)
        return self


# -- loading ---------------------------------------------------------------------
def parse_override(item: str) -> tuple[list[str], Any]:
    """``'section.key=value'`` -> (path, value); the value is parsed as TOML."""
    if "=" not in item:
        raise CaseError(f"--set {item!r}: expected section.key=value")
    key, raw = item.split("=", 1)
    key = key.strip()
    path = key.split(".")
    if not key or any(not p for p in path):
        raise CaseError(f"--set {item!r}: expected section.key=value")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return path, value


def apply_overrides(data: dict, overrides) -> dict:
    data = copy.deepcopy(data)
    if isinstance(overrides, dict):
        items = [(k.split("."), v) for k, v in overrides.items()]
    else:
        items = [parse_override(o) for o in (overrides or [])]
    for path, value in items:
        node = data
        for part in path[:-1]:
            nxt = node.get(part)
            if isinstance(nxt, str) and path[0] == "boundary":
                nxt = node[part] = {"type": nxt}  # face shorthand -> table
            if nxt is None:
                nxt = node[part] = {}
            if not isinstance(nxt, dict):
                raise CaseError(f"--set {'.'.join(path)}: {part!r} is a value, not a section")
            node = nxt
        node[path[-1]] = value
    return data


def _format_loc(loc) -> str:
    parts = []
    for p in loc:
        if isinstance(p, int):
            parts.append(f"[{p}]")
        elif p in ("hertz", "ideal_gas", "granular", "riemann", "uniform", "pulse", "simple_wave", "body", "velocity", "pressure", "transmissive", "wall", "periodic", "noslip", "friction", "sleepers") or "[" in str(p) or p.startswith("function-"):
            continue  # discriminator tags and validator names carry no key
        else:
            parts.append(("." if parts else "") + str(p))
    return "".join(parts)


def _lookup(data, loc):
    node = data
    for p in loc:
        if isinstance(node, dict) and p in node:
            node = node[p]
        elif isinstance(node, list) and isinstance(p, int) and p < len(node):
            node = node[p]
        elif isinstance(node, dict):
            continue
        else:
            return None
    return node


def _one_line(err: pydantic.ValidationError, data: dict) -> str:
    e = err.errors()[0]
    loc = _format_loc(e["loc"])
    kind = e["type"]
    msg = e["msg"]
    if kind == "extra_forbidden":
        return f"{loc}: unknown key (value {e['input']!r}); check the spelling against the case-file reference"
    if kind == "missing":
        return f"{loc}: missing required key"
    if kind == "value_error":
        return msg.removeprefix("Value error, ")
    if kind == "union_tag_invalid":
        ctx = e.get("ctx", {})
        return f"{loc}.{ctx.get('discriminator', 'type').strip(chr(39))} = {ctx.get('tag')!r}: allowed {ctx.get('expected_tags')}"
    if kind == "union_tag_not_found":
        return f"{loc}: missing required key {e.get('ctx', {}).get('discriminator', 'type')}"
    return f"{loc} = {e['input']!r}: {msg[0].lower() + msg[1:]}"


def validate(data: dict) -> CaseConfig:
    try:
        return CaseConfig.model_validate(data)
    except pydantic.ValidationError as err:
        raise CaseError(_one_line(err, data)) from None


def read_case(source, overrides=None) -> dict:
    """The raw case dict of a path or a dict, overrides applied (not validated yet)."""
    if isinstance(source, dict):
        data = source
    else:
        path = Path(source)
        if not path.exists():
            raise CaseError(f"{source}: no such case file")
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as err:
            raise CaseError(f"{source}: not valid TOML ({err})") from None
    return apply_overrides(data, overrides)


def resolved(model) -> dict:
    """A config (or a section of one) as a dict that TOML can hold: unset keys are left out (TOML has
    no null), and reading it back gives the same config."""
    return model.model_dump(exclude_none=True, mode="json")


def load_case(source, overrides=None) -> tuple[CaseConfig, dict]:
    """Load a case from a path, a dict or a config; returns (config, resolved dict)."""
    if isinstance(source, CaseConfig):
        source = source.model_dump(exclude_none=True)
    cfg = validate(read_case(source, overrides))
    return cfg, resolved(cfg)
