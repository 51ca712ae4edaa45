"""Compaction-modified Euler equations (model.md section 1), in 1, 2 or 3 D.

    d rho/dt     + div(rho u)             = 0
    d(rho u)/dt  + div(rho u u + p I)     = rho g
    dE/dt        + div((E + p) u)         = rho u.g        (energy = "full")

Barotropic: ``p = p_c(rho)`` from the contact energy.  Full: Mie-Gruneisen
``p = p_c + Gamma rho (e - e_c)``; an ideal gas is the case ``e_c = 0``.
Pressure and sound speed come from the energy by autodiff (``materials.thermo``).
Conserved ``q = (rho, rho u_1..u_d[, E])``; primitive ``w = (rho, u_1..u_d[, p_th])``
with the thermal pressure ``p_th = p - p_c(rho) = Gamma rho (e - e_c)``: limited
reconstruction keeps it between neighbouring values, so a cold granular state
(``p_th = 0``) is not pushed below its cold curve by the reconstruction.
"""
from __future__ import annotations

import jax.numpy as jnp

from ..materials import thermo
from ..pytree import pytree_dataclass, static
from .base import register_equations


def _pack(like, items):
    """Fields as the caller gave them: a stacked array, or a tuple (used inside
    the step, where XLA fuses per-variable arrays better than stacked ones)."""
    if isinstance(like, (tuple, list)):
        return tuple(items)
    return jnp.stack(items)


@register_equations("compaction_euler")
@pytree_dataclass
class CompactionEuler:
    material: object
    gravity: tuple = (0.0,)
    dim: int = static(1)
    energy: str = static("barotropic")
    #: compile the gravity source in (the value itself is traced)
    gravity_on: bool = static(False)

    # -- layout -----------------------------------------------------------
    @property
    def full(self) -> bool:
        return self.energy == "full"

    @property
    def nvar(self) -> int:
        return 1 + self.dim + (1 if self.full else 0)

    @property
    def conserved_names(self):
        axes = "xyz"[: self.dim]
        return ("density",) + tuple(f"momentum_{a}" for a in axes) + (("total_energy",) if self.full else ())

    @property
    def primitive_names(self):
        axes = "xyz"[: self.dim]
        return ("density",) + tuple(f"velocity_{a}" for a in axes) + (("thermal_pressure",) if self.full else ())

    # -- thermodynamics ---------------------------------------------------
    def _internal_energy(self, q):
        v = thermo.specific_volume(q[0])
        kinetic = 0.5 * sum(q[1 + a] * q[1 + a] for a in range(self.dim)) * v
        return (q[self.dim + 1] - kinetic) * v

    def pressure_and_c2(self, rho, e=None):
        """``(p, c^2)`` from density (and specific internal energy if full)."""
        if self.full:
            return thermo.sound_speed_squared(self.material, rho, e)
        return thermo.cold_pressure_and_stiffness(self.material, rho)

    def pressure(self, q):
        rho = q[0]
        if self.full:
            return thermo.pressure(self.material, rho, self._internal_energy(q))
        return thermo.cold_pressure(self.material, rho)

    def sound_speed(self, q):
        rho = q[0]
        e = self._internal_energy(q) if self.full else None
        _, c2 = self.pressure_and_c2(rho, e)
        return jnp.sqrt(jnp.maximum(c2, 0.0))

    def contact_pressure(self, q):
        return thermo.cold_pressure(self.material, q[0])

    # -- variables --------------------------------------------------------
    def rest_state(self, rho):
        """Conserved state at rest with density ``rho`` on the cold curve (no thermal energy)."""
        z = jnp.zeros_like(rho)
        return self.to_conserved(jnp.stack([rho] + [z] * self.dim + ([z] if self.full else [])))

    def to_primitive(self, q):
        rho = q[0]
        inv = thermo.specific_volume(rho)
        vel = [q[1 + a] * inv for a in range(self.dim)]
        out = [rho, *vel]
        if self.full:
            e = self._internal_energy(q)
            out.append(self.material.gruneisen * rho * (e - thermo.cold_energy(self.material, rho)))
        return _pack(q, out)

    def to_conserved(self, w):
        rho = w[0]
        vel = [w[1 + a] for a in range(self.dim)]
        out = [rho, *[rho * v for v in vel]]
        if self.full:
            e = thermo.cold_energy(self.material, rho) + w[self.dim + 1] * thermo.specific_volume(rho) / self.material.gruneisen
            out.append(rho * (e + 0.5 * sum(v * v for v in vel)))
        return _pack(w, out)

    # -- fluxes -----------------------------------------------------------
    def flux(self, q, axis: int):
        """Physical flux along ``axis`` (0 = x)."""
        rho = q[0]
        un = q[1 + axis] * thermo.specific_volume(rho)
        p = self.pressure(q)
        out = [q[1 + axis]]
        for a in range(self.dim):
            f = q[1 + a] * un
            out.append(f + p if a == axis else f)
        if self.full:
            out.append((q[self.dim + 1] + p) * un)
        return _pack(q, out)

    def signal_speeds(self, q, axis: int):
        """Slowest and fastest signal speeds ``(u_n - c, u_n + c)``."""
        un = q[1 + axis] * thermo.specific_volume(q[0])
        c = self.sound_speed(q)
        return un - c, un + c

    def max_speed(self, q, axis: int):
        un = q[1 + axis] * thermo.specific_volume(q[0])
        return jnp.abs(un) + self.sound_speed(q)

    def max_speeds(self, q):
        """``[max_speed(q, a) for a in axes]`` (the CFL step's interface; see ``Hyperelastic.max_speeds``)."""
        return [self.max_speed(q, a) for a in range(self.dim)]

    def source(self, q):
        """Gravity: ``(0, rho g, rho u.g)``."""
        rho = q[0]
        out = [jnp.zeros_like(rho)] + [rho * self.gravity[a] for a in range(self.dim)]
        if self.full:
            out.append(sum(q[1 + a] * self.gravity[a] for a in range(self.dim)))
        return _pack(q, out)

    # -- output -------------------------------------------------------------
    @property
    def output_names(self):
        """Fields written to results (names from ``io.netcdf.FIELDS``)."""
        names = ["density"]
        names += ["velocity"] if self.dim == 1 else [f"velocity_{a}" for a in "xyz"[: self.dim]]
        names += ["pressure", "volume_fraction", "sound_speed"]
        if self.full:
            names += ["internal_energy", "contact_pressure"]
        return tuple(names)

    def output_fields(self, q):
        """``{name: field}`` for ``output_names``."""
        v = thermo.specific_volume(q[0])
        out = {"density": q[0]}
        if self.dim == 1:
            out["velocity"] = q[1] * v
        else:
            for a in range(self.dim):
                out[f"velocity_{'xyz'[a]}"] = q[1 + a] * v
        out["pressure"] = self.pressure(q)
        out["volume_fraction"] = self.material.volume_fraction(q[0])
        out["sound_speed"] = self.sound_speed(q)
        if self.full:
            out["internal_energy"] = self._internal_energy(q)
            out["contact_pressure"] = self.contact_pressure(q)
        return out

    def admissible(self, q):
        """True where the state is physical: rho > 0, alpha <= 1 for grains,
        non-negative thermal energy ``e - e_c`` in the full variant (a relative
        round-off allowance, on the scale of the internal and kinetic energies,
        keeps cold states, ``e = e_c``, admissible, moving loose grains too)."""
        rho = q[0]
        ok = rho > 0.0
        if hasattr(self.material, "critical_volume_fraction"):
            ok = ok & (rho <= self.material.grain_density)
        if self.full:
            e = self._internal_energy(q)
            ec = thermo.cold_energy(self.material, rho)
            kinetic = 0.5 * sum(q[1 + a] * q[1 + a] for a in range(self.dim)) * thermo.specific_volume(rho) ** 2
            tol = 1.0e-9 if rho.dtype == jnp.float64 else 1.0e-4  # round-off of e - e_c in float32
            ok = ok & (e - ec >= -tol * (jnp.abs(ec) + jnp.abs(e) + kinetic))
        return ok
