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
    "density_exact": ("kg m-3", "exact bulk density", None),
    "velocity_exact": ("m s-1", "exact velocity", None),
    "pressure_exact": ("Pa", "exact pressure", None),
}
AXES = "xyz"


class SnapshotWriter:
    """Append snapshots of named fields on a Cartesian grid to one NetCDF-4 file."""

    def __init__(self, path, grid, names, attrs=None, resume_count=None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.names = list(names)
        self.dims = tuple(AXES[: grid.dim])
        if resume_count is not None:
            self.count = self._truncate(resume_count)
            return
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
            f.attrs.update({"Conventions": "CF-1.10", **(attrs or {})})
        self.count = 0

    @classmethod
    def resume(cls, path, grid, names, count):
        """Reopen a result for appending, keeping its first ``count`` snapshots."""
        return cls(path, grid, names, resume_count=count)

    def _truncate(self, count):
        with h5netcdf.File(self.path, "r") as f:
            have = f.dimensions["time"].size
        if have < count:
            raise ValueError(f"{self.path}: holds {have} snapshots, the checkpoint expects {count}")
        if have > count:  # snapshots written after the checkpoint: drop them (they are recomputed)
            with replacing(self.path) as tmp:
                with h5netcdf.File(self.path, "r") as src, h5netcdf.File(tmp, "w") as dst:
                    dst.dimensions["time"] = None
                    for d in self.dims:
                        dst.dimensions[d] = src.dimensions[d].size
                    for name, var in src.variables.items():
                        data = var[...]
                        if var.dimensions and var.dimensions[0] == "time":
                            data = data[:count]
                            if data.shape[0] == 0:
                                data = None
                        v = dst.create_variable(name, var.dimensions, var.dtype, chunks=var.chunks)
                        if data is not None:
                            if var.dimensions[0] == "time":
                                dst.resize_dimension("time", count)
                            v[...] = data
                        v.attrs.update(dict(var.attrs))
                    dst.attrs.update(dict(src.attrs))
        return count

    def append(self, t, fields: dict):
        with replacing(self.path, copy_existing=True) as tmp, h5netcdf.File(tmp, "a") as f:
            i = f.dimensions["time"].size
            f.resize_dimension("time", i + 1)
            f.variables["time"][i] = t
            for n in self.names:
                f.variables[n][i, ...] = np.asarray(fields[n], dtype=np.float64)
        self.count += 1

    def set_attrs(self, **attrs):
        with replacing(self.path, copy_existing=True) as tmp, h5netcdf.File(tmp, "a") as f:
            f.attrs.update(attrs)

    def close(self):
        """Nothing is held open between updates."""
