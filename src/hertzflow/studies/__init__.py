"""Studies: case files that run several simulations (``study = "<kind>"`` at top level).

Each kind validates its own keys and writes its data (NetCDF) and figures.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

STUDIES: dict = {}


def register_study(name):
    def deco(f):
        STUDIES[name] = f
        return f

    return deco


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
    from . import chain_riemann, wave_speed  # noqa: F401

    if kind not in STUDIES:
        raise CaseError(f"study = {kind!r}: allowed {sorted(STUDIES)}")
    return kind
