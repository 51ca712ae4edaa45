"""Case files and the command line: bad input answered in one line with exit 2, before any compute."""
import subprocess
import sys
import tomllib

import numpy as np
import pytest
import xarray as xr

from conftest import EXAMPLES, case_dict
from hertzflow import cli
from hertzflow.io.config import CaseError, load_case
from hertzflow.simulation import NonPhysicalError, run

BAD = [
    ("material.young_modulus=-5", "material.young_modulus = -5"),
    ("material.grain_diameter=0", "material.grain_diameter = 0"),
    ("material.poisson_ratio=0.7", "material.poisson_ratio = 0.7"),
    ("material.critical_volume_fraction=1.2", "material.critical_volume_fraction = 1.2"),
    ("material.colour=1", "material.colour: unknown key"),
    ("initial.left.volume_fraction=1.5", "initial.left.volume_fraction = 1.5"),
    ("initial.right.volume_fraction=0", "initial.right.volume_fraction = 0"),
    ("time.cfl=1.5", "time.cfl = 1.5"),
    ("time.cfl=0", "time.cfl = 0"),
    ("time.end=-1", "time.end = -1"),
    ('boundary.x_lower="bogus"', "boundary.x_lower.type = 'bogus'"),
    ('numerics.limiter="superbee"', "numerics.limiter = 'superbee'"),
    ('numerics.flux="roe"', "numerics.flux = 'roe'"),
    ('grid.cells="many"', "grid.cells = 'many'"),
    ("grid.cells=[2]", "grid.cells[0] = 2"),
    ("grid.cells=[100000000000]", "grid.cells = [100000000000]: 1e+11 cells of 2 variables need at least"),
    ("grid.upper=[-30.0]", "grid.upper[0] = -30.0"),
    ('material.energy="full"', "material.gruneisen"),
    ('boundary.x_lower="periodic"', "periodic must be set on both faces"),
    ("time.outputs=0", "time.outputs = 0"),
    ("preparation.gravity_ramp=-1", "preparation.gravity_ramp = -1"),
    ("preparation.gravity_ramp=0.1", "preparation.gravity_ramp = 0.1: needs physics.gravity"),
    ("numerics.curl_cleaning=0.6", "numerics.curl_cleaning = 0.6"),
    ("numerics.curl_cleaning=0.1", "numerics.curl_cleaning = 0.1: cleans the distortion of the granular model in 2D"),
    ("numerics.traction_dissipation=1.5", "numerics.traction_dissipation = 1.5"),
    ("numerics.traction_dissipation=0.1", "numerics.traction_dissipation = 0.1: weighs the traction jump of the acoustic"),
    ("numerics.static_band=-0.5", "numerics.static_band = -0.5"),
    ("numerics.static_band=0.5", "numerics.static_band = 0.5: a dead band of the balanced faces' traction jump"),
]


@pytest.mark.parametrize("override,expected", BAD)
def test_bad_input_one_line_exit_2(override, expected, capsys, tmp_path):
    code = cli.main(["run", str(EXAMPLES / "riemann_1d.toml"), "--set", override, "-o", str(tmp_path), "-q"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and expected in err, err
    assert "Traceback" not in err
    assert not any(tmp_path.iterdir()), "nothing may be computed or written"


def test_missing_key_and_missing_file(tmp_path, capsys):
    c = case_dict("riemann_1d")
    del c["material"]["young_modulus"]
    with pytest.raises(CaseError, match=r"^material.young_modulus: missing required key$"):
        load_case(c)
    assert cli.main(["run", str(tmp_path / "nope.toml")]) == 2
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'x'\n[grid\n")
    assert cli.main(["run", str(bad)]) == 2
    assert "not valid TOML" in capsys.readouterr().err


def test_subprocess_no_traceback(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "hertzflow.cli", "run", str(EXAMPLES / "riemann_1d.toml"), "--set", "time.cfl=2"],
        capture_output=True, text=True, cwd=tmp_path,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "time.cfl = 2" in r.stderr


def test_set_reaches_nested_keys():
    cfg, resolved = load_case(EXAMPLES / "riemann_1d.toml", ["grid.cells=[4000]", "initial.left.volume_fraction=0.62",
                                                              'boundary.x_upper={type="velocity", value=-1.5}'])
    assert cfg.grid.cells == [4000] and cfg.initial.left.volume_fraction == 0.62
    assert cfg.boundary.x_upper.value == -1.5 and resolved["grid"]["cells"] == [4000]


def test_cases_lists_shipped_examples(capsys):
    assert cli.main(["cases"]) == 0
    out = capsys.readouterr().out
    for name in ("riemann_1d", "sod", "simple_wave_1d"):
        assert name in out


def test_netcdf_layout_and_metadata(tmp_path):
    assert cli.main(["run", str(EXAMPLES / "riemann_1d.toml"), "--set", "grid.cells=[300]", "-o", str(tmp_path), "-q"]) == 0
    ds = xr.open_dataset(tmp_path / "riemann_1d.nc")
    assert set(ds.coords) >= {"time", "x"} and ds.time.size == 11
    for v, units in [("density", "kg m-3"), ("velocity", "m s-1"), ("pressure", "Pa"), ("volume_fraction", "1")]:
        assert ds[v].dims == ("time", "x") and ds[v].attrs["units"] == units
    assert ds.x.attrs["units"] == "m" and ds.time.attrs["units"] == "s"
    assert tomllib.loads(ds.attrs["case"])["grid"]["cells"] == [300]
    assert ds.attrs["hertzflow_version"] and ds.attrs["jax_backend"] == "cpu"
    assert (tmp_path / "riemann_1d.png").exists() and (tmp_path / "riemann_1d_xt.png").exists()
    # the plot command redraws from the file alone
    assert cli.main(["plot", str(tmp_path / "riemann_1d.nc"), "-o", str(tmp_path / "re")]) == 0
    assert (tmp_path / "re" / "riemann_1d.png").exists()


def test_full_energy_writes_internal_energy(tmp_path):
    ds = run(EXAMPLES / "riemann_1d.toml", ['material.energy="full"', "material.gruneisen=0.5", "grid.cells=[200]"],
             output=tmp_path, figures=False)
    f = xr.open_dataset(tmp_path / "riemann_1d.nc")
    assert f.internal_energy.attrs["units"] == "J kg-1"
    # cold start: internal energy equals the contact energy; shocks heat the grains
    assert float((f.internal_energy.isel(time=-1) - f.internal_energy.isel(time=0)).max()) > 0


def test_nonphysical_run_stops_with_diagnostic_and_keeps_snapshots(tmp_path, capsys):
    over = ["initial.left.velocity=3000.0", "initial.right.velocity=-3000.0", "grid.cells=[200]"]
    with pytest.raises(NonPhysicalError) as info:
        run(EXAMPLES / "riemann_1d.toml", over, output=tmp_path)
    d = info.value.diagnostic
    assert d["cell"][0] in range(125, 140) and "volume fraction" in str(info.value) and d["time"] > 0
    ds = xr.open_dataset(tmp_path / "riemann_1d.nc")
    assert ds.attrs["status"].startswith("stopped") and ds.time.size >= 2
    assert np.all(ds.volume_fraction.isel(time=-1) <= 1.0)  # the last good state
    code = cli.main(["run", str(EXAMPLES / "riemann_1d.toml"), "-o", str(tmp_path / "c"), "-q"] + sum([["--set", o] for o in over], []))
    err = capsys.readouterr().err
    assert code == 3 and "t = " in err and "cell [" in err


def test_probes_record_every_step(tmp_path):
    probes = 'output.probes=[{name="a", position=[-5.0]}, {name="b", position=[3.0]}]'
    ds = run(EXAMPLES / "riemann_1d.toml", ["grid.cells=[300]", "time.outputs=2", probes], output=tmp_path)
    assert ds.sizes["probe_time"] == ds.attrs["steps"] and list(ds.probe.values) == ["a", "b"]
    # the probe sample at an output time is the snapshot's value in that cell
    for j in range(2):
        i = int(np.argmin(np.abs(ds.x.values - ds.probe_x.values[j])))
        k = int(np.argmin(np.abs(ds.probe_time.values - ds.time.values[-1])))
        assert ds.probe_time.values[k] == ds.time.values[-1]
        assert ds.probe_pressure.values[k, j] == ds.pressure.isel(time=-1).values[i]
    assert np.all(np.diff(ds.probe_time.values) > 0)
    assert (tmp_path / "riemann_1d_probes.png").exists()
    with pytest.raises(CaseError, match=r"output.probes\[0\].position\[0\] = 50.0: must lie in the grid"):
        load_case(EXAMPLES / "riemann_1d.toml", ['output.probes=[{name="far", position=[50.0]}]'])


def test_time_step_collapse_stops_with_a_diagnostic(tmp_path):
    over = ["grid.cells=[200]", "time.dt_min=1e-3"]  # far above the CFL step (~1e-4 s)
    with pytest.raises(NonPhysicalError, match=r"time step collapsed below time.dt_min at t = "):
        run(EXAMPLES / "riemann_1d.toml", over, output=tmp_path)
    ds = xr.open_dataset(tmp_path / "riemann_1d.nc")
    assert ds.attrs["status"].startswith("stopped: time step collapsed")


_CACHE_PROBE = """
import sys
import jax.monitoring
hits = []
jax.monitoring.register_event_listener(lambda name, **kw: hits.append(name) if name.endswith("/cache_hits") else None)
import jax, hertzflow
if sys.argv[2] == "run":  # else only where the cache is
    hertzflow.run(sys.argv[1], ["grid.cells=[64]", "time.end=0.02", "time.outputs=1", "output.exact=false"])
print(jax.config.jax_compilation_cache_dir, len(hits))
"""


def test_a_case_run_again_in_a_new_process_loads_its_compiled_loop_from_the_cache(tmp_path):
    """``HERTZFLOW_COMPILATION_CACHE`` (default ``$XDG_CACHE_HOME/hertzflow/jax``): the first process
    compiles and stores the run's programs, a second one loads them (JAX's cache-hit events); ``0``
    switches the cache off, and a user's own ``JAX_COMPILATION_CACHE_DIR`` is kept."""
    import os

    case = str(EXAMPLES / "riemann_1d.toml")

    def probe(run="run", **env):
        e = {k: v for k, v in os.environ.items() if k not in ("HERTZFLOW_COMPILATION_CACHE", "JAX_COMPILATION_CACHE_DIR")}
        e.update(env)
        # programs that compile in under a second are not stored (JAX's default): store them all here
        e["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = "0"
        r = subprocess.run([sys.executable, "-c", _CACHE_PROBE, case, run], capture_output=True, text=True, env=e,
                           cwd=tmp_path, timeout=300)
        assert r.returncode == 0, r.stderr
        path, hits = r.stdout.split()[-2:]
        return path, int(hits)

    cache = tmp_path / "cache"
    assert probe(HERTZFLOW_COMPILATION_CACHE=str(cache)) == (str(cache), 0)
    assert any(cache.iterdir())
    path, hits = probe(HERTZFLOW_COMPILATION_CACHE=str(cache))
    assert path == str(cache) and hits >= 1
    assert probe(HERTZFLOW_COMPILATION_CACHE="0") == ("None", 0)
    own = tmp_path / "own"  # the configuration only (no run): the cache directory chosen
    assert probe("config", JAX_COMPILATION_CACHE_DIR=str(own)) == (str(own), 0)
    xdg = tmp_path / "xdg"  # the default: the user's cache directory
    assert probe("config", XDG_CACHE_HOME=str(xdg))[0] == str(xdg / "hertzflow" / "jax")
