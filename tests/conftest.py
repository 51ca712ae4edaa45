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


#: the modules with the longest runs, collected first: with pytest-xdist (``--dist loadscope``, one
#: module per worker at a time) a long module started last would run alone while the other workers idle
FIRST = ("test_examples.py", "test_ballast.py", "test_piles.py", "test_numerics.py", "test_boundaries.py",
         "test_hyperelastic.py")


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(FIRST)))  # stable: the rest keep their order
