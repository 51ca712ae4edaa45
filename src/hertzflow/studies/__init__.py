"""Studies: case files that run several simulations (``study = "<kind>"`` at top level).

Each kind validates its own keys and writes its data (NetCDF) and figures.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

from ..registry import registrar

STUDIES: dict = {}


register_study = registrar(STUDIES)


def write_study_outputs(ds, output_dir, figure) -> list:
    """``DIR/<name>.nc`` and ``DIR/<name>.png`` (drawn by ``figure(ds, path)``) of a study."""
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    nc = out / f"{ds.attrs['case_name']}.nc"
    ds.to_netcdf(nc, engine="h5netcdf")
    return [nc, figure(ds, out / f"{ds.attrs['case_name']}.png")]


def study_kind(path) -> str | None:
    """The study kind of a case file, or None for a plain simulation case."""
    p = Path(path)
    if not p.exists():
        return None
    try:
        kind = tomllib.loads(p.read_text()).get("study")
    except tomllib.TOMLDecodeError:
        return None
    if kind is None:
        return None
    from ..io.config import CaseError

    # import the study modules so that they register themselves
    from . import chain_riemann, piles, wave_speed  # noqa: F401

    if kind not in STUDIES:
        raise CaseError(f"study = {kind!r}: allowed {sorted(STUDIES)}")
    return kind
