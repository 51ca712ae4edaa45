"""The shipped example cases (``examples/*.toml``)."""
from __future__ import annotations

import tomllib
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parent / "examples"


def shipped() -> dict[str, Path]:
    return {p.stem: p for p in sorted(EXAMPLES.glob("*.toml"))}


def resolve(name_or_path: str) -> Path:
    """A case path, or the name of a shipped example."""
    p = Path(name_or_path)
    if p.exists() or p.suffix == ".toml":
        return p
    return shipped().get(name_or_path, p)


def describe(path: Path) -> str:
    try:
        return tomllib.loads(path.read_text()).get("description", "")
    except tomllib.TOMLDecodeError:
        return "(not valid TOML)"
