"""ParaView output: one VTK ImageData file (``.vti``) per snapshot and a ``.pvd`` time series.

``DIR/<name>.pvd`` lists ``DIR/<name>_vtk/<name>_NNNNN.vti`` with their
simulated times, so ParaView opens the whole run as one animated dataset;
fields are cell data, the velocity a 3-component vector (zeros for the axes a
1D or 2D grid lacks).  Files are written with pyevtk and renamed into place,
and the ``.pvd`` is rewritten atomically after each snapshot, so a killed run
leaves a readable series.
"""
from __future__ import annotations

import os
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .atomic import replacing

VECTOR = "velocity"


class VTKSeries:
    def __init__(self, directory, name, grid, resume_count=None):
        self.directory = Path(directory)
        self.name = name
        self.grid = grid
        self.folder = self.directory / f"{name}_vtk"
        self.folder.mkdir(parents=True, exist_ok=True)
        self.pvd = self.directory / f"{name}.pvd"
        self.entries: list[tuple[float, str]] = []
        if resume_count is not None:
            self.entries = _read_pvd(self.pvd)[:resume_count]
            self._write_pvd()
        else:
            for old in self.folder.glob(f"{name}_*.vti"):
                old.unlink()
            self._write_pvd()

    def _cells(self, a):
        a = np.asarray(a, dtype=np.float64)
        a = a.reshape(a.shape + (1,) * (3 - a.ndim))
        return np.ascontiguousarray(a)

    def append(self, t, fields: dict):
        from pyevtk.hl import imageToVTK

        g = self.grid
        d = g.dim
        cell = {}
        comps = []
        for axis in "xyz":
            key = VECTOR if d == 1 and axis == "x" else f"{VECTOR}_{axis}"
            comps.append(self._cells(fields[key]) if key in fields else None)
        shape = next(c.shape for c in comps if c is not None)
        cell[VECTOR] = tuple(c if c is not None else np.zeros(shape) for c in comps)
        for k, v in fields.items():
            if not k.startswith(VECTOR):
                cell[k] = self._cells(v)
        origin = tuple(list(g.lower) + [0.0] * (3 - d))
        spacing = tuple(list(g.dx) + [1.0] * (3 - d))
        index = len(self.entries)
        base = self.folder / f"{self.name}_{index:05d}"
        tmp = self.folder / f".{self.name}_{index:05d}.{os.getpid()}"
        written = imageToVTK(str(tmp), origin=origin, spacing=spacing, cellData=cell)
        os.replace(written, str(base) + ".vti")
        self.entries.append((float(t), f"{self.folder.name}/{base.name}.vti"))
        self._write_pvd()

    def _write_pvd(self):
        lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
                 "  <Collection>"]
        for t, f in self.entries:
            lines.append(f'    <DataSet timestep="{t!r}" group="" part="0" file={quoteattr(f)}/>')
        lines += ["  </Collection>", "</VTKFile>", ""]
        with replacing(self.pvd) as tmp:
            tmp.write_text("\n".join(lines))


def _read_pvd(path):
    import xml.etree.ElementTree as ET

    if not Path(path).exists():
        return []
    root = ET.parse(path).getroot()
    return [(float(e.get("timestep")), e.get("file")) for e in root.iter("DataSet")]
