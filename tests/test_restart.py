"""Restart without loss: a run killed with SIGKILL mid-way and restarted ends bit for bit
where the uninterrupted run ends; the snapshots of the killed run stay readable and
the restart appends to them."""
import os
import signal
import subprocess
import sys
import time

import h5netcdf
import numpy as np
import pytest
import xarray as xr

from conftest import EXAMPLES
from hertzflow import cli
from hertzflow.simulation import run

CASE = str(EXAMPLES / "riemann_1d.toml")
SETS = ["grid.cells=[12000]", "time.outputs=40", "output.checkpoint_interval=0.2",
        'output.probes=[{name="left", position=[-10.0]}, {name="right", position=[4.0]}]']


def _count(path):
    try:
        with h5netcdf.File(path, "r") as f:
            return f.dimensions["time"].size
    except (OSError, KeyError):
        return 0


def test_sigkill_then_restart_is_bit_for_bit(tmp_path):
    ref_dir, cut_dir = tmp_path / "ref", tmp_path / "cut"
    run(CASE, SETS, output=ref_dir, figures=False)

    args = [sys.executable, "-m", "hertzflow.cli", "run", CASE, "-o", str(cut_dir), "-q", "--no-figures"]
    for s in SETS:
        args += ["--set", s]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    nc = cut_dir / "riemann_1d.nc"
    ckpt = cut_dir / "riemann_1d.checkpoint.npz"
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and not (_count(nc) >= 8 and ckpt.exists()):
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before it could be killed: make the case longer"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL

    # what the killed run left is readable: a prefix of the snapshots, no partial file
    with xr.open_dataset(nc) as part:
        n_part = part.sizes["time"]
        assert 8 <= n_part < 41
        with xr.open_dataset(ref_dir / "riemann_1d.nc") as ref:
            np.testing.assert_array_equal(part.time.values, ref.time.values[:n_part])
            np.testing.assert_array_equal(part.density.values, ref.density.values[:n_part])
    # a kill during a write can leave only a hidden temporary file beside the intact one
    assert all(p.name.startswith(".riemann_1d") for p in cut_dir.iterdir() if p.name.startswith("."))

    restart = ["run", CASE, "--restart", str(cut_dir), "-q", "--no-figures"] + sum([["--set", s] for s in SETS], [])
    assert cli.main(restart) == 0
    assert not [p for p in cut_dir.iterdir() if p.name.startswith(".")], "temporary files not cleaned"
    with xr.open_dataset(nc) as got, xr.open_dataset(ref_dir / "riemann_1d.nc") as ref:
        assert got.sizes["time"] == ref.sizes["time"] == 41
        for name in ref.data_vars:
            np.testing.assert_array_equal(got[name].values, ref[name].values, err_msg=name)
        np.testing.assert_array_equal(got.time.values, ref.time.values)
        assert got.sizes["probe_time"] == ref.attrs["steps"]  # every step, none lost or doubled
        assert got.attrs["status"] == "completed"
        assert got.attrs["l1_error_density"] == ref.attrs["l1_error_density"]


def test_restart_refuses_a_different_case_or_no_checkpoint(tmp_path, capsys):
    small = ["grid.cells=[200]", "time.outputs=2"]
    run(CASE, small, output=tmp_path, figures=False)
    code = cli.main(["run", CASE, "--restart", str(tmp_path), "-q", "--set", "grid.cells=[300]", "--set", "time.outputs=2"])
    assert code == 2 and "differ at grid.cells" in capsys.readouterr().err
    code = cli.main(["run", CASE, "--restart", str(tmp_path / "nothing"), "-q"])
    assert code == 2 and "no checkpoint" in capsys.readouterr().err


def test_restart_of_a_finished_run_changes_nothing(tmp_path):
    small = ["grid.cells=[200]", "time.outputs=3"]
    first = run(CASE, small, output=tmp_path, figures=False)
    again = run(CASE, small, output=tmp_path, figures=False, restart=True)
    assert again.sizes["time"] == 4
    np.testing.assert_array_equal(again.density.values, first.density.values)
