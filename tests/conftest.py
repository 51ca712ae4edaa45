import os
from pathlib import Path

import pytest

import hertzflow  # noqa: F401  (float64)

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="session")
def examples():
    return EXAMPLES


def case_dict(name):
    import tomllib

    return tomllib.loads((EXAMPLES / f"{name}.toml").read_text())
