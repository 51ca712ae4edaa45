"""Every shipped simulation example runs on a coarse grid and matches its stored error norms.

Regenerate the reference after an intended change of the numbers with
``python tests/test_examples.py --update`` (and say why in the commit).
"""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
REFERENCE = HERE / "regression" / "examples.json"
EXAMPLES = HERE.parent / "examples"
COARSE = {"riemann_1d": [500], "sod": [200], "simple_wave_1d": [100], "shear_band_2d": [100, 4]}


def _run(name, tmp):
    from hertzflow.simulation import run

    cells = ", ".join(map(str, COARSE[name]))
    return run(EXAMPLES / f"{name}.toml", [f"grid.cells=[{cells}]"], output=tmp)


def _norms(ds):
    """L1 errors against the exact solution; without one, the final mean and extremes
    of every field (a regression fingerprint)."""
    norms = {k: float(v) for k, v in ds.attrs.items() if k.startswith("l1_error_")}
    if norms:
        return norms
    last = ds.isel(time=-1)
    for name in sorted(last.data_vars):
        v = last[name].values
        norms.update({f"{name}_mean": float(v.mean()), f"{name}_min": float(v.min()), f"{name}_max": float(v.max())})
    return norms


def test_every_example_is_covered():
    from hertzflow.studies import study_kind

    plain = {p.stem for p in EXAMPLES.glob("*.toml") if study_kind(p) is None}
    assert plain == set(COARSE), "add new simulation examples to COARSE and the reference file"


@pytest.mark.parametrize("name", sorted(COARSE))
def test_example_matches_stored_norms(name, tmp_path):
    ref = json.loads(REFERENCE.read_text())[name]
    ds = _run(name, tmp_path)
    got = _norms(ds)
    assert set(got) == set(ref)
    for k in ref:
        assert got[k] == pytest.approx(ref[k], rel=1e-6, abs=1e-9 * max(1.0, abs(ref[k]))), k
    assert (tmp_path / f"{name}.nc").exists() and (tmp_path / f"{name}.png").exists()


if __name__ == "__main__" and "--update" in sys.argv:
    import tempfile

    out = {}
    for name in sorted(COARSE):
        with tempfile.TemporaryDirectory() as d:
            out[name] = _norms(_run(name, d))
    REFERENCE.write_text(json.dumps(out, indent=2) + "\n")
    print(REFERENCE.read_text())
