import os
import shutil
import tempfile
from pathlib import Path

import pytest

# One persistent compilation cache for the session, fresh (a stale cache must not hide a compile
# error) and shared by the pytest-xdist workers and the subprocesses the tests start, which inherit
# this variable from the first process (the controller); it removes the cache when the session ends.
if "HERTZFLOW_COMPILATION_CACHE" not in os.environ:
    os.environ["HERTZFLOW_COMPILATION_CACHE"] = _SESSION_CACHE = tempfile.mkdtemp(prefix="hertzflow-test-cache-")
else:
    _SESSION_CACHE = None

import hertzflow  # noqa: E402,F401  (float64)

import jax.monitoring  # noqa: E402

#: compile seconds this process loaded from the cache instead of compiling (JAX's own accounting)
_SAVED = []
jax.monitoring.register_event_duration_secs_listener(
    lambda name, secs, **kw: _SAVED.append(secs) if name == "/jax/compilation_cache/compile_time_saved_sec" else None)


def pytest_sessionfinish(session):
    if _SAVED and os.path.isdir(os.environ["HERTZFLOW_COMPILATION_CACHE"]):
        Path(os.environ["HERTZFLOW_COMPILATION_CACHE"], f"saved-{os.getpid()}.txt").write_text(
            f"{len(_SAVED)} {sum(_SAVED)}")


def pytest_terminal_summary(terminalreporter):
    """One line: what the shared cache saved the test processes (not their subprocesses)."""
    cache = os.environ.get("HERTZFLOW_COMPILATION_CACHE", "")
    done = [p.read_text().split() for p in Path(cache).glob("saved-*.txt")] if os.path.isdir(cache) else []
    if done:
        hits, secs = sum(int(h) for h, _ in done), sum(float(s) for _, s in done)
        terminalreporter.write_line(f"compilation cache: {hits} compiled programs loaded, {secs:.0f} s of compiling saved")


def pytest_unconfigure(config):
    if _SESSION_CACHE and not hasattr(config, "workerinput"):
        shutil.rmtree(_SESSION_CACHE, ignore_errors=True)


ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="session")
def examples():
    return EXAMPLES


def case_dict(name):
    import tomllib

    return tomllib.loads((EXAMPLES / f"{name}.toml").read_text())


#: the modules with the longest runs, longest first (their measured CI time, 2026-12-24: 233 s for
#: test_elastodynamics, 165 s over the four tests of test_parallel (before its 3D granular split became a slow test, 2026-12-25: about 26 s of the 126 s are left), then 99, 95, 92, ...).  pytest-xdist
#: hands out work units in this order (``--no-loadscope-reorder`` in pyproject.toml: its default reorder
#: puts the modules with the most tests first, and so every one-test unit of SPREAD last, where a 110 s
#: one ran alone at the end), two units queued per worker, so a long unit started last would run alone
#: while the other worker idles
FIRST = ("test_elastodynamics.py", "test_parallel.py", "test_ballast.py", "test_numerics.py", "test_hyperelastic.py",
         "test_piles.py", "test_examples.py", "test_static_bound.py", "test_well_balanced.py",
         "test_constrained_transport.py", "test_boundaries.py", "test_dilatancy.py", "test_positivity.py",
         "test_bench.py", "test_cli_config.py", "test_restart.py", "test_properties.py", "test_verification.py")
#: modules whose tests share nothing (no module fixture, no compiled step): each test is its own work unit
SPREAD = ("test_examples.py", "test_parallel.py", "test_static_bound.py")


@pytest.hookimpl(tryfirst=True)  # before pytest-xdist reads the groups
def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(FIRST)))  # stable: the rest keep their order
    for item in items:  # --dist loadgroup: a module is one work unit, unless it is in SPREAD
        if item.path.name not in SPREAD and item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.path.stem))
