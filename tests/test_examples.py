"""Every shipped simulation example runs on a coarse grid and matches its stored error norms.

Regenerate the reference after an intended change of the numbers with
``python tests/test_examples.py --update`` (and say why in the commit); ``--update NAME ...``
regenerates only those examples.
"""
import json
import sys
from pathlib import Path

import pytest

from pieces import TRACK_3D_PIECE

HERE = Path(__file__).resolve().parent
REFERENCE = HERE / "regression" / "examples.json"
EXAMPLES = HERE.parent / "examples"
COARSE = {"riemann_1d": [500], "sod": [200], "simple_wave_1d": [100], "shear_band_2d": [100, 4],
          # a list: grid.cells; a dict: overrides.  The track cases: a short time (tests/test_ballast.py
          # checks their physics); the 3D one a 2 m x 0.4 m x 0.6 m piece with two sleepers at 5 cm cells
          # (to 0.01 s: at 0.03 s the rattling surface cells make the fingerprint chaotic, a 1e-13
          # relative change of gravity moving the extreme stresses by 43 % of their scale)
          "ballast_track_2d": {"grid.cells": [66, 8], "time.end": 0.01, "time.outputs": 3},
          # (2 ms of the first pulse, with the probes of tests/test_ballast.py's strip test, which runs the same
          # piece: the two share one compiled loop and output fields, tests/pieces.py)
          "ballast_track_3d": dict(TRACK_3D_PIECE, **{"time.end": 0.002})}

# deposits: a short, coarse collapse (tests/test_piles.py checks their physics and measurements)
COARSE.update({
    "column_collapse_2d": {"grid.cells": [24, 10], "time.end": 0.2, "time.outputs": 2},
    "column_collapse_ballast_2d": {"grid.cells": [24, 10], "time.end": 0.2, "time.outputs": 2},
    "column_collapse_3d": {"grid.cells": [12, 5, 12], "time.end": 0.1, "time.outputs": 2},
    "slump_ballast_2d": {"grid.cells": [24, 6], "time.end": 0.2, "time.outputs": 2},
    "repose_ballast_2d": {"grid.cells": [24, 6], "time.end": 0.2, "time.outputs": 2},
    "dust_fall_2d": {},  # already small (4 x 40 cells, 0.4 s): the case of tests/test_piles.py's dust test
})

# Fingerprints that amplify round-off: a 1e-13 relative change of gravity moves their numbers by up to
# (measured, 2026-12-17) 2.4e-5 (ballast_track_2d; 1.2e-5 with the shear term and acoustic flux of 2026-12-18), 3.1e-4 (column_collapse_2d) and 2.1e-3
# (column_collapse_3d), and (2026-12-18) 3.3e-7 (column_collapse_ballast_2d) and 7.8e-7
# (ballast_track_3d) of the scale of the field (the largest |mean|, |min|, |max| of it).  The 3D track
# responds more to round-off in the shear invariant: its surface cells sit at the contact threshold, and
# the 1.5-ulp cube root that replaced a 59-ulp power (2026-12-18) moved its fingerprint by 1.4e-3 of the
# scale (column_collapse_3d: 9.6e-4), and holding the 3D eigenvalue bound's symmetric matrix in memory
# and its cube roots (`hertzflow.xla.materialize`, which moves where XLA contracts multiply-adds) moved
# column_collapse_3d's extremes by up to 2.1e-3 and its means by 3e-6 (ballast_track_3d: 1.4e-7).  Holding the
# acoustic flux's face stresses and speeds in memory (2026-12-18) moved column_collapse_2d by 3.1e-4 and
# column_collapse_3d by 9.8e-4 of the scale, their responses to the 1e-13 change of gravity.  The acoustic
# flux's symmetric distortion donor where u*_n = 0 (at free-slip walls: 2026-12-18) is a change of the scheme,
# not round-off: it moved the collapse fingerprints by up to 1.7e-2 (column_collapse_2d's shear stress
# extremes), 8.6e-3 (column_collapse_ballast_2d) and 1.8e-3 (column_collapse_3d) of the scale.  Other CPUs
# round differently (FMA, vector widths: the ballast fingerprint of one VM failed on another at 1e-6).  On
# the Zen 5 VM of 2026-12-24 column_collapse_2d's stress extremes moved by 2.8e-4 of the scale, 0.9 of the
# stored response and 2.0 of that VM's own (1.4e-4), while its means moved by 1.2e-6: one cell's extreme
# follows the contact switches of the surface cells, where a rounding difference acts no less than a 1e-13
# change of gravity.  So each number is compared within MARGIN times the response times the field's scale
# (column_collapse_3d: 1.05e-2 of it, above the 1.8e-3 by which the distortion donor's change moved it; the
# 2D collapses, 1.6e-3 and 1.7e-6, stay below the changes of that kind).
# slump_ballast_2d (2026-12-24): 2.4e-5, in the mean of distortion_xy (cells switching in and out of the
# vacuum reset; its extremes moved by 2e-12).  repose_ballast_2d (2026-12-24), the same case with another
# material: 5.2e-7 (distortion_xy mean), given the slump's 2.4e-5, since the cells that switch are the same kind.
ROUND_OFF = {"ballast_track_2d": 2.4e-5, "column_collapse_2d": 3.1e-4, "column_collapse_3d": 2.1e-3,
             "column_collapse_ballast_2d": 3.3e-7, "ballast_track_3d": 1.4e-3, "slump_ballast_2d": 2.4e-5,
             "repose_ballast_2d": 2.4e-5}
MARGIN = 5.0


def _scales(norms):
    """Per field, the largest magnitude of its fingerprint numbers."""
    out = {}
    for k, v in norms.items():
        field = k.rsplit("_", 1)[0]
        out[field] = max(out.get(field, 0.0), abs(v))
    return out


def _run(name, tmp):
    from hertzflow.simulation import run

    if isinstance(COARSE[name], dict):
        return run(EXAMPLES / f"{name}.toml", COARSE[name], output=tmp)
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


#: fingerprints that differ only in traced parameters (material, loose friction) and so share one compiled
#: loop, when they run on the same pytest-xdist worker
SHARED = {"column_collapse_2d": "collapse_2d", "column_collapse_ballast_2d": "collapse_2d",
          "slump_ballast_2d": "slump_2d", "repose_ballast_2d": "slump_2d"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=[pytest.mark.xdist_group(SHARED[n])] if n in SHARED else [])
                                  for n in sorted(COARSE)])
def test_example_matches_stored_norms(name, tmp_path):
    ref = json.loads(REFERENCE.read_text())[name]
    ds = _run(name, tmp_path)
    got = _norms(ds)
    assert set(got) == set(ref)
    scale = _scales(ref)
    for k in ref:
        tol = max(1e-9 * max(1.0, abs(ref[k])), MARGIN * ROUND_OFF.get(name, 0.0) * scale[k.rsplit("_", 1)[0]])
        assert got[k] == pytest.approx(ref[k], rel=1e-6, abs=tol), k
    assert (tmp_path / f"{name}.nc").exists() and (tmp_path / f"{name}.png").exists()


if __name__ == "__main__" and "--update" in sys.argv:
    import tempfile

    # --update NAME ...: only these entries (the others keep their stored numbers)
    names = [a for a in sys.argv[1:] if a != "--update"] or sorted(COARSE)
    out = json.loads(REFERENCE.read_text()) if REFERENCE.exists() else {}
    for name in names:
        with tempfile.TemporaryDirectory() as d:
            out[name] = _norms(_run(name, d))
    out = dict(sorted(out.items()))
    REFERENCE.write_text(json.dumps(out, indent=2) + "\n")
    print(REFERENCE.read_text())
