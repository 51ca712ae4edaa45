"""NetCDF-4 results with CF-style metadata (written with h5netcdf, read with xarray).

Snapshots are appended along an unlimited ``time`` dimension and flushed one
by one, so a run that stops early leaves every snapshot written so far
readable.  Global attributes hold the resolved case file (TOML), the package
version and the JAX backend.
"""
from __future__ import annotations

from pathlib import Path

import h5netcdf
import numpy as np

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

    def __init__(self, path, grid, names, attrs=None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.names = list(names)
        self.dims = tuple(AXES[: grid.dim])
        self.f = h5netcdf.File(self.path, "w")
        f = self.f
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
        f.flush()
        self.count = 0

    def append(self, t, fields: dict):
        f = self.f
        i = self.count
        f.resize_dimension("time", i + 1)
        f.variables["time"][i] = t
        for n in self.names:
            f.variables[n][i, ...] = np.asarray(fields[n], dtype=np.float64)
        f.flush()
        self.count += 1

    def set_attrs(self, **attrs):
        self.f.attrs.update(attrs)
        self.f.flush()

    def close(self):
        if self.f is not None:
            self.f.close()
            self.f = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
