"""Many devices, one code: runs split over 4 CPU devices equal the single-device runs
to round-off in 1D, 2D and 3D (XLA SPMD halo exchange), for the compaction equations and
the granular model."""
import json
import os
import subprocess
import sys

import pytest

from conftest import EXAMPLES
from pieces import TRACK_3D_PIECE
from hertzflow.io.config import CaseError
from hertzflow.simulation import Simulation

SCRIPT = r"""
import json, sys
import numpy as np
import hertzflow, jax
from hertzflow.simulation import run
case = sys.argv[1]
grids = {
    1: ["grid.cells=[400]"],
    2: ["grid.lower=[-20.0, 0.0]", "grid.upper=[10.0, 3.0]", "grid.cells=[64, 8]",
        'boundary.y_lower="wall"', 'boundary.y_upper="wall"', "initial.left.velocity=[2.0, 1.0]"],
    3: ["grid.lower=[-20.0, 0.0, 0.0]", "grid.upper=[10.0, 2.0, 1.0]", "grid.cells=[32, 4, 4]",
        'boundary.y_lower="wall"', 'boundary.y_upper="wall"', 'boundary.z_lower="periodic"',
        'boundary.z_upper="periodic"', "initial.left.velocity=[2.0, 1.0, -1.0]"],
}
out = {"devices": len(jax.devices())}
for d, ov in grids.items():
    ov = ov + ["time.outputs=2", 'material.energy="full"', "material.gruneisen=0.5"] if d == 2 else ov + ["time.outputs=2"]
    one = run(case, ov + ["parallel.devices=1"])
    many = run(case, ov + ["parallel.devices=4"])
    auto = run(case, ov)
    rel = max(float(np.max(np.abs(one[v].values - many[v].values)) / (np.max(np.abs(one[v].values)) + 1e-300))
              for v in one.data_vars)
    out[d] = {"rel": rel, "steps": [one.attrs["steps"], many.attrs["steps"]], "auto_devices": int(auto.attrs["devices_used"]),
              "auto_equal": bool(all(np.array_equal(auto[v].values, many[v].values) for v in one.data_vars))}
print(json.dumps(out))
"""


def test_four_cpu_devices_equal_one_to_round_off():
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4")
    r = subprocess.run([sys.executable, "-c", SCRIPT, str(EXAMPLES / "riemann_1d.toml")],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["devices"] == 4
    for d in ("1", "2", "3"):
        # round-off: the partitioned program fuses and vectorises differently (1e-15 per
        # step, measured up to 5e-13 after ~100 steps of the 2D full-energy case)
        assert out[d]["rel"] < 1e-11, (d, out[d])
        assert out[d]["steps"][0] == out[d]["steps"][1]
        assert out[d]["auto_devices"] == 4 and out[d]["auto_equal"]


#: the railway tracks (granular model with the shear term, gravity, acoustic flux, loose-grain relaxation,
#: sleeper loads from t = 0, no-slip subgrade), split along the track: the first 8 and 16 steps of the load.
#: The 3D piece is tests/pieces.py's, whose one-device run, here in the test's own process, shares its
#: compiled loop with the strip test and the fingerprint through the session's compilation cache; the
#: split runs are compiled in the 4-device subprocess (the probes are recorded, not compared: they are in
#: the NetCDF file, not in the dataset a run returns without an output folder).
TRACKS = {
    "ballast_track_2d": {"grid.cells": [64, 8], "time.end": 0.0005, "time.outputs": 1,
                         "boundary.y_upper.start": 0.0, "output.probes": []},
    "ballast_track_3d": dict(TRACK_3D_PIECE, **{"time.end": 0.0005}),
}

GRANULAR = r"""
import json, sys
import jax
from hertzflow.simulation import run
examples, cases, out = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]
for name, ov in cases.items():
    many = run(f"{examples}/{name}.toml", dict(ov, **{"parallel.devices": 4}))
    many.to_netcdf(f"{out}/{name}.nc")
print(json.dumps({"devices": len(jax.devices())}))
"""


#: Round-off of the granular fields, as their conditioning amplifies it.  The Hertz stress goes as
#: delta^(3/2) of the overlap delta = 1 - alpha_c/alpha, which gravity makes 1e-5 to 1e-4 in these beds,
#: so a 1-ulp change of the density moves the stress by ~1.5 eps / delta ~ 1e-12 of itself, and the
#: velocities follow.  Measured (2026-12-24, a Zen 5 VM, where the partitioned 2D program rounds the
#: density differently in a few cells: 1e-16): after the 8 steps of the 2D track the stress and
#: velocities differ by up to 4.3e-11 of their scale (1.2e-10 at the worst of 8 snapshots); on the
#: VM of 2026-12-18 every field agreed to 3.5e-16.  The shear strain gamma_s = sqrt(tr g - d) turns
#: an eps in tr g into sqrt(eps) where the bed is unsheared (2e-7 of its scale here), and the volume
#: error det(A) rho_0/rho - 1 is round-off itself (compared in absolute terms).  A halo or
#: partitioning defect moves a field by O(1) of its local value.
GRANULAR_TOLERANCE = {"shear_strain": 1e-5}
GRANULAR_ABSOLUTE = {"distortion_volume_error": 1e-13}


@pytest.mark.parametrize("name", ["ballast_track_2d", pytest.param("ballast_track_3d", marks=pytest.mark.slow)])
def test_granular_tracks_on_four_devices_equal_one(tmp_path, name):
    """The granular model split over 4 CPU devices, in 2D and 3D, equals one device to round-off as the
    fields' conditioning amplifies it: within 1e-8 of each field's scale (measured at most 4.3e-11 over
    these 8 and 16 steps; ``GRANULAR_TOLERANCE`` above).  Over longer runs the two drift apart as far as
    the case amplifies round-off: after 536 steps of the 2D track and 150 of the 3D one the largest
    difference, in the shear strain, is 1.9e-5 and 4.3e-5 of its scale, where a 1e-13 relative
    change of gravity on one device moves it by 3.0e-5 and 4.0e-5 (docs/parallel.md).

    The 3D track is a slow test (it made this the longest test of CI, 110-126 s of its 2 cores with both
    tracks, 2026-12-25): the compaction equations' 3D split stays in CI
    (``test_four_cpu_devices_equal_one_to_round_off``), and so does the granular model's 2D one."""
    import numpy as np
    import xarray as xr
    from hertzflow.simulation import run

    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4")
    tracks = {name: TRACKS[name]}
    split = subprocess.Popen([sys.executable, "-c", GRANULAR, str(EXAMPLES), json.dumps(tracks), str(tmp_path)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        ones = {name: run(EXAMPLES / f"{name}.toml", dict(ov, **{"parallel.devices": 1})) for name, ov in tracks.items()}
        stdout, stderr = split.communicate(timeout=600)
    finally:
        split.kill()
    assert split.returncode == 0, stderr[-2000:]
    assert json.loads(stdout.strip().splitlines()[-1])["devices"] == 4
    for name, one in ones.items():
        with xr.open_dataset(tmp_path / f"{name}.nc") as f:
            many = f.load()
        assert int(many.attrs["devices_used"]) == 4 and one.attrs["steps"] == many.attrs["steps"] >= 8, name
        assert float(np.max(np.abs(one.velocity_y.values[-1]))) > 1e-4, name  # the sleepers have set the bed moving
        for v in one.data_vars:
            diff = float(np.max(np.abs(one[v].values - many[v].values)))
            if v in GRANULAR_ABSOLUTE:
                assert diff < GRANULAR_ABSOLUTE[v], (name, v, diff)
                continue
            rel = diff / (float(np.max(np.abs(one[v].values))) + 1e-300)  # over the field's largest magnitude
            assert rel < GRANULAR_TOLERANCE.get(v, 1e-8), (name, v, rel)


def test_device_requests_are_validated_before_compute():
    with pytest.raises(CaseError, match=r"parallel.devices = 64: only 1 device"):
        Simulation.from_case(EXAMPLES / "riemann_1d.toml", ["parallel.devices=64"])
    with pytest.raises(CaseError, match=r"parallel.axis = 'y': the grid has 1 axis"):
        Simulation.from_case(EXAMPLES / "riemann_1d.toml", ['parallel.axis="y"'])


def test_two_processes_on_localhost_equal_one(tmp_path):
    """Multi-host through jax.distributed: two processes (one CPU device each, gloo
    collectives) split the grid; process 0 writes the result, equal to a 1-device run."""
    import socket

    import numpy as np
    import xarray as xr

    from hertzflow.simulation import run

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    sets = ["--set", "grid.cells=[400]", "--set", "time.outputs=4"]
    procs = [
        subprocess.Popen([sys.executable, "-m", "hertzflow.cli", "run", str(EXAMPLES / "riemann_1d.toml"), *sets,
                          "--set", "parallel.devices=2", "-o", str(tmp_path / "mh"), "-q", "--no-figures",
                          "--coordinator", f"127.0.0.1:{port}", "--num-processes", "2", "--process-id", str(i)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for i in range(2)
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1][-1500:] for o in outs]
    assert "wrote" in outs[0][0] and "wrote" not in outs[1][0]  # only process 0 writes
    ref = run(EXAMPLES / "riemann_1d.toml", ["grid.cells=[400]", "time.outputs=4"])
    with xr.open_dataset(tmp_path / "mh" / "riemann_1d.nc") as got:
        assert got.attrs["devices_used"] == 2
        for v in ("density", "velocity", "pressure"):
            scale = np.max(np.abs(ref[v].values))
            assert np.max(np.abs(got[v].values - ref[v].values)) <= 1e-11 * scale, v
