"""NetCDF-4 results with CF-style metadata (written with h5netcdf, read with xarray).

Snapshots are appended along an unlimited ``time`` dimension.  Every update
is atomic (``io.atomic``: a copy is extended and renamed over the file), so a
run killed at any instant leaves a readable file holding every snapshot
written so far.  The copy costs one read of the file per snapshot, which is
negligible for 1D/2D results and the price of never losing data.  Global
attributes hold the resolved case file (TOML), the package version and the
JAX backend.
"""
from __future__ import annotations

from pathlib import Path

import h5netcdf
import numpy as np

from .atomic import replacing

#: CF metadata per output variable: (units, long_name, standard_name or None)
FIELDS = {
    "density": ("kg m-3", "bulk density", None),
    "velocity": ("m s-1", "velocity", None),
    "velocity_x": ("m s-1", "velocity, x component", None),
    "velocity_y": ("m s-1", "velocity, y component", None),
    "velocity_z": ("m s-1", "velocity, z component", None),
    "pressure": ("Pa", "pressure", None),
    "contact_pressure": ("Pa", "contact (cold) pressure p_c", None),
    "volume_fraction": ("1", "solid volume fraction alpha", "solid_volume_fraction"),
    "internal_energy": ("J kg-1", "specific internal energy", None),
    "sound_speed": ("m s-1", "sound speed", "speed_of_sound"),
    # hyperelastic equations (equations/hyperelastic.py): distortion A, stress, hyperbolicity
    "shear_strain": ("1", "equivalent simple shear gamma_s = sqrt(tr g - d) of the distortion", None),
    "contact_threshold": ("1", "shear-dependent contact threshold alpha_c(gamma_s)", None),
    "distortion_volume_error": ("1", "rho_0 det(A)/rho - 1: volume of the distortion against the mass equation", None),
    **{f"distortion_{i}{j}": ("1", f"distortion A = F^-1, {i}{j} component", None) for i in "xyz" for j in "xyz"},
    "stress_xx": ("Pa", "Cauchy stress, xx component", None),
    "stress_xy": ("Pa", "Cauchy stress, xy component", None),
    "stress_xz": ("Pa", "Cauchy stress, xz component", None),
    "stress_yy": ("Pa", "Cauchy stress, yy component", None),
    "stress_yz": ("Pa", "Cauchy stress, yz component", None),
    "stress_zz": ("Pa", "Cauchy stress, zz component", None),
    "plastic_dilation": ("1", "plastic dilation zeta = ln J_p = ln(rho_e/rho) of the yield relaxation's dilatancy", None),
    "rest_fraction": ("1", "fraction m of grains at rest (relaxation.static_yield_strain): 1 holds up to the static "
                      "yield strain, 0 flows at relaxation.yield_strain", None),
    "rest_density": ("kg m-3", "density of grains at rest rho m (relaxation.static_yield_strain), carried like the mass",
                     None),
    "elastic_density": ("kg m-3", "elastic density rho_e = rho J_p: the density the compaction energy sees", None),
    "non_hyperbolic": ("1", "1 where the acoustic tensor has a negative or complex eigenvalue (sampled directions)", None),
    "density_exact": ("kg m-3", "exact bulk density", None),
    "velocity_exact": ("m s-1", "exact velocity", None),
    "pressure_exact": ("Pa", "exact pressure", None),
}
AXES = "xyz"


class SnapshotWriter:
    """Append snapshots of named fields on a Cartesian grid to one NetCDF-4 file."""

    def __init__(self, path, grid, names, attrs=None, resume_count=None, probes=None, probe_fields=(),
                 probe_count=0):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.names = list(names)
        self.dims = tuple(AXES[: grid.dim])
        self.probe_fields = list(probe_fields) if probes else []
        if resume_count is not None:
            self.count = self._truncate(resume_count, probe_count)
            self.probe_count = probe_count
            return
        self.probe_count = 0
        with replacing(self.path) as tmp, h5netcdf.File(tmp, "w") as f:
            f.dimensions["time"] = None
            for a, name in enumerate(self.dims):
                f.dimensions[name] = grid.cells[a]
                v = f.create_variable(name, (name,), "f8", data=grid.centers(a))
                v.attrs.update(units="m", long_name=f"cell centre, {name}", axis=name.upper())
            tv = f.create_variable("time", ("time",), "f8")
            tv.attrs.update(units="s", long_name="time", standard_name="time", axis="T")
            for n in self.names:
                units, long_name, std = FIELDS.get(n, ("1", n, None))
                v = f.create_variable(n, ("time",) + self.dims, "f8", chunks=(1,) + tuple(grid.cells))
                v.attrs.update(units=units, long_name=long_name)
                if std:
                    v.attrs["standard_name"] = std
            if probes:
                f.dimensions["probe"] = len(probes)
                f.dimensions["probe_time"] = None
                import h5py

                pn = f.create_variable("probe", ("probe",), h5py.string_dtype())
                pn[:] = np.array([p[0] for p in probes], dtype=object)
                pn.attrs["long_name"] = "probe name"
                for a, ax in enumerate(self.dims):
                    v = f.create_variable(f"probe_{ax}", ("probe",), "f8", data=np.array([p[1][a] for p in probes]))
                    v.attrs.update(units="m", long_name=f"probe cell centre, {ax}")
                v = f.create_variable("probe_time", ("probe_time",), "f8")
                v.attrs.update(units="s", long_name="time of the probe samples (every step)")
                for n in self.probe_fields:
                    units, long_name, _ = FIELDS.get(n, ("1", n, None))
                    v = f.create_variable(f"probe_{n}", ("probe_time", "probe"), "f8", chunks=(1024, len(probes)))
                    v.attrs.update(units=units, long_name=f"{long_name} at the probes")
            f.attrs.update({"Conventions": "CF-1.10", **(attrs or {})})
        self.count = 0

    @classmethod
    def resume(cls, path, grid, names, count, probes=None, probe_fields=(), probe_count=0):
        """Reopen a result for appending, keeping its first ``count`` snapshots."""
        return cls(path, grid, names, resume_count=count, probes=probes, probe_fields=probe_fields,
                   probe_count=probe_count)

    def _truncate(self, count, probe_count=0):
        keep = {"time": count, "probe_time": probe_count}
        with h5netcdf.File(self.path, "r") as f:
            have = {d: f.dimensions[d].size for d in keep if d in f.dimensions}
        if have["time"] < count or have.get("probe_time", 0) < (probe_count if "probe_time" in have else 0):
            raise ValueError(f"{self.path}: holds {have}, the checkpoint expects {keep}")
        if any(have[d] > keep[d] for d in have):  # written after the checkpoint: dropped, recomputed
            with replacing(self.path) as tmp:
                with h5netcdf.File(self.path, "r") as src, h5netcdf.File(tmp, "w") as dst:
                    for d, dim in src.dimensions.items():
                        dst.dimensions[d] = None if d in keep else dim.size
                    for d in have:
                        if keep[d]:
                            dst.resize_dimension(d, keep[d])
                    for name, var in src.variables.items():
                        v = dst.create_variable(name, var.dimensions, var.dtype, chunks=var.chunks)
                        lead = var.dimensions[0] if var.dimensions else None
                        n = keep.get(lead)
                        if n is None:
                            v[...] = var[...]
                        elif n:
                            v[...] = var[:n]
                        v.attrs.update(dict(var.attrs))
                    dst.attrs.update(dict(src.attrs))
        return count

    def append(self, t, fields: dict, probe_times=None, probe_values=None):
        """One snapshot, and the probe samples recorded since the last one, in one atomic update."""
        with replacing(self.path, copy_existing=True) as tmp, h5netcdf.File(tmp, "a") as f:
            i = f.dimensions["time"].size
            f.resize_dimension("time", i + 1)
            f.variables["time"][i] = t
            for n in self.names:
                f.variables[n][i, ...] = np.asarray(fields[n], dtype=np.float64)
            if self.probe_fields and probe_times is not None and len(probe_times):
                j = f.dimensions["probe_time"].size
                k = len(probe_times)
                f.resize_dimension("probe_time", j + k)
                f.variables["probe_time"][j:j + k] = probe_times
                for n in self.probe_fields:
                    f.variables[f"probe_{n}"][j:j + k, :] = probe_values[n]
                self.probe_count = j + k
        self.count += 1

    def set_attrs(self, **attrs):
        with replacing(self.path, copy_existing=True) as tmp, h5netcdf.File(tmp, "a") as f:
            f.attrs.update(attrs)

    def close(self):
        """Nothing is held open between updates."""
