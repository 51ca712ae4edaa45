"""Railway ballast under sleepers (examples/ballast_track_2d.toml, analysis.track).

One coarse run of the 2D track (5 cm x 2.5 cm cells, to 0.125 s: the first
axle over sleepers 1 to 6, the second over sleepers 1 and 2; about 45 s here)
shared by the physics checks, and the analysis functions on a synthetic result
whose arrival times are known.  On this grid the sensors sit 0.1125, 0.2125 and
0.3375 m deep, as in the full case (2.5 cm cells, docs/ballast.md).  (On 5 cm
cells the delay between sleepers 2 and 6 is 1.03 ms off, and on 10 cm x 5 cm
the two upper sensors under sleeper 6 arrive in the wrong order.)  This run amplifies round-off
(measured: a 1e-13 relative change of gravity moves the fields by 1e-3 of their scale at 0.01 s and
1e-2 at 0.125 s, the extremes by up to 0.1-1), so it checks physics with physical tolerances and is not
the example's regression fingerprint (tests/test_examples.py, a coarser and shorter run).
"""
import numpy as np
import pytest
import tomli_w
import xarray as xr

from conftest import EXAMPLES
from pieces import TRACK_3D_PIECE
from hertzflow.analysis import track

COARSE_2D = {"grid.cells": [132, 16], "time.end": 0.125, "time.outputs": 25}
SPACING, SPEED, START = 0.6, 30.0, 0.005


@pytest.fixture(scope="module")
def track_run(tmp_path_factory):
    from hertzflow.simulation import run

    out = tmp_path_factory.mktemp("track")
    ds = run(EXAMPLES / "ballast_track_2d.toml", COARSE_2D, output=out)
    return ds, out


def _groups(ds):
    """Probe indices per sleeper, ordered by depth."""
    n, depth = np.asarray(ds.attrs["probe_sleeper"]), np.asarray(ds.attrs["probe_depth"])
    return {int(k): sorted(np.flatnonzero(n == k), key=lambda j: depth[j]) for k in np.unique(n)}


def test_layer_at_rest_before_the_first_pulse(track_run):
    ds, _ = track_run
    assert ds.attrs["status"] == "completed"
    t = ds.probe_time.values
    before = t < START
    assert before.sum() > 10
    assert track.probe_speed(ds)[before].max() < 1e-6  # measured 2e-13 m/s
    snap = ds.sel(time=slice(0.0, START))  # t = 0 and the snapshot at the onset of the first pulse
    speed = np.sqrt(sum(snap[k] ** 2 for k in snap.data_vars if k.startswith("velocity_")))
    assert float(speed.max()) < 1e-6
    assert float(abs(snap.volume_fraction - snap.volume_fraction.isel(time=0)).max()) < 1e-12


def test_deeper_sensors_see_the_wave_later(track_run):
    ds, _ = track_run
    arrival = np.asarray(ds.attrs["arrival_time"])
    depth = np.asarray(ds.attrs["probe_depth"])
    for k, js in _groups(ds).items():
        assert len(js) == 3 and np.all(np.diff(depth[js]) > 0)
        assert np.all(np.diff(arrival[js]) > 0), (k, arrival[js])
    assert 100.0 < ds.attrs["vertical_wave_speed"] < 1000.0  # measured 329 m/s (306 m/s at 2.5 cm)


def test_the_load_moves_with_the_train(track_run):
    """Sensors at one depth under sleepers 2 and 6 (x = 1.2 and 3.6 m): the wave of their sleeper arrives
    (x6 - x2)/speed = 80 ms apart, to less than 1 ms (the ballast under sleeper 6 has been shaken by the
    four sleepers before it; measured 0.0-0.3 ms on this grid, 0.10-0.18 ms at 2.5 cm)."""
    ds, _ = track_run
    arrival = np.asarray(ds.attrs["arrival_time"])
    g = _groups(ds)
    assert sorted(g) == [1, 5]
    expected = 4 * SPACING / SPEED
    for a, b in zip(g[1], g[5]):
        assert abs((arrival[b] - arrival[a]) - expected) < 1e-3, (arrival[a], arrival[b])
    assert ds.attrs["apparent_load_speed"] == pytest.approx(SPEED, rel=0.02)
    # the load onset is where it should be: the arrival delay is a travel time of a fraction of a ms
    delay = np.asarray(ds.attrs["arrival_delay"])
    assert np.all((delay > 0) & (delay < 3e-3))


def test_peak_pressure_is_of_the_load(track_run):
    ds, _ = track_run
    peak = np.asarray(ds.attrs["peak_pressure"])
    for k, js in _groups(ds).items():
        assert 3e4 < peak[js[0]] < 3e5, peak[js]
    assert np.all(np.asarray(ds.attrs["peak_velocity"]) > 0)


#: the bed: 0.4 m deep on a rigid subgrade; the sleepers 0.25 m wide, 100 kPa
DEPTH, WIDTH, LOAD = 0.4, 0.25, 1e5


def test_vertical_stress_spreads_with_depth(track_run):
    """What a pressure cell laid flat in the ballast measures, the vertical stress ``-sigma_yy``: under
    the first load of sleepers 2 and 6 it falls with depth, and at the top sensor (0.11 m) it is
    within 10 % of a linear elastic layer on a rigid base (``track.layer_strip_stress``: 0.866-0.871 of
    the load for Poisson ratios 0.2-0.45).  Measured on this grid: 86.6, 77.8, 69.3 and 87.0, 79.4,
    73.3 kPa; the elastic layer gives 87, 66, 52: deeper down the model's load spreads less
    (docs/ballast.md).  Without the classical shear term (the bed's shear modulus then 13 p) the
    first sensor saw 44 kPa."""
    ds, _ = track_run
    sv = np.asarray(ds.attrs["first_peak_vertical_stress"])
    depth = np.asarray(ds.attrs["probe_depth"])
    elastic = [track.layer_strip_stress(depth[0], WIDTH, DEPTH, nu, LOAD)[0][0] for nu in (0.2, 0.45)]
    for k, js in _groups(ds).items():
        assert np.all(np.diff(sv[js]) < 0), (k, sv[js])
        assert min(elastic) * 0.9 < sv[js[0]] < max(elastic) * 1.1, (k, sv[js], elastic)
        assert np.all(sv[js] < LOAD), (k, sv[js])
    rest = np.asarray(ds.attrs["rest_vertical_stress"])
    np.testing.assert_allclose(rest, np.asarray(ds.attrs["rest_pressure"]), rtol=1e-6)  # isotropic at rest


@pytest.mark.xfail(strict=True, reason="measured: the mean stress peaks at 50.4, 45.5, 48.4 kPa under sleeper 2 "
                   "(the static elastic layer on a rigid base, Poisson 0.3: 47.6, 33.6, 30.8): it rises again "
                   "at the deepest sensor, where the horizontal stress grows next to the rigid subgrade. So does "
                   "the linear elastodynamics of the same bed under the same 10 ms pulse (0.50, 0.40, 0.41 of the "
                   "load, tests/test_elastodynamics.py), which the model follows at 10 Pa: for this bed and pulse "
                   "the claim is not the physics' (docs/ballast.md, 'Small loads')")
def test_peak_pressure_decreases_with_depth(track_run):
    ds, _ = track_run
    peak = np.asarray(ds.attrs["peak_pressure"])
    for k, js in _groups(ds).items():
        assert np.all(np.diff(peak[js]) < 0), (k, peak[js])


def test_max_pressure_is_highest_under_the_sleepers(track_run):
    ds, _ = track_run
    m = ds.max_pressure
    assert m.dims == ("x", "y")
    np.testing.assert_array_equal(m.values, ds.pressure.max("time").values)
    x = ds.x.values
    centres = 0.6 + SPACING * np.arange(10)
    under = np.min(np.abs(x[:, None] - centres[None, :]), axis=1) < 0.1
    between = np.min(np.abs(x[:, None] - centres[None, :]), axis=1) > 0.2
    loaded = x < 3.9  # sleepers 1 to 6 have been loaded by t = 0.125 s
    # the two rows of cells under the surface (the top row alone has gaps: under a sleeper whose ballast was
    # pushed aside by the sleepers before it, some surface cells are out of contact at its peak)
    top = m.isel(y=slice(-2, None)).max("y").values
    assert top[under & loaded].mean() > 5 * top[between & loaded].mean()  # measured 42 kPa against 3.4
    assert np.percentile(top[under & loaded], 25) > np.percentile(top[between & loaded], 75)
    # and the upper half of the layer is loaded more under a sleeper than between two sleepers
    col = m.isel(y=slice(4, None)).mean("y").values
    assert col[under & loaded].mean() > 2 * col[between & loaded].mean()


def test_track_outputs_are_written(track_run):
    ds, out = track_run
    with xr.open_dataset(out / "ballast_track_2d.nc") as f:
        assert "max_pressure" in f and f.max_pressure.attrs["units"] == "Pa"
        np.testing.assert_allclose(f.attrs["arrival_time"], ds.attrs["arrival_time"])
        assert f.attrs["arrival_fraction"] == track.FRACTION
    for suffix in ("_track_probes.png", "_max_pressure.png", "_probes.png"):
        assert (out / f"ballast_track_2d{suffix}").stat().st_size > 10_000


# -- the analysis on a synthetic result --------------------------------------------------------
C, T, A = 300.0, 0.01, 8e4  # wave speed [m/s], pulse duration [s], amplitude [Pa]
PROBES = [("a_top", 0.61, 0.3), ("a_deep", 0.61, 0.1), ("b_top", 1.81, 0.3), ("b_deep", 1.81, 0.1)]
RISE = T * np.arcsin(track.FRACTION) / np.pi  # a half-sine reaches 5 % of its amplitude after this


def _half_sine(t, t0, dur=T):
    s = (t - t0) / dur
    return np.where((s >= 0) & (s <= 1), np.sin(np.pi * s), 0.0)


def synthetic(nt=4001, end=0.1):
    """A 2D result with 4 sensors under sleepers 0 and 2 (0.1 and 0.3 m deep): each sees, 20 ms before its
    own sleeper's pulse, a small bump from the sleeper before (sleeper 0: none), then its own pulse
    delayed by depth / C, smaller deeper; at rest the pressure is 0 (the snapshot at t = 0 too)."""
    case = {"name": "synthetic", "grid": {"lower": [0.0, 0.0], "upper": [3.0, 0.4], "cells": [30, 4]},
            "boundary": {"y_upper": {"type": "sleepers", "first": 0.6, "spacing": SPACING, "width": 0.25,
                                     "number": 4, "speed": SPEED, "start": START, "amplitude": 1e5,
                                     "duration": T}}}
    t = np.linspace(0.0, end, nt)
    p = np.zeros((nt, len(PROBES)))
    for j, (_, x, y) in enumerate(PROBES):
        n = int(round((x - 0.6) / SPACING))
        depth = 0.4 - y
        onset = START + n * SPACING / SPEED
        p[:, j] = A * (1 - depth) * _half_sine(t, onset + depth / C)
        if n > 0:
            p[:, j] += 0.1 * A * _half_sine(t, onset - SPACING / SPEED + 0.002)
    x, y = np.linspace(0.05, 2.95, 30), np.linspace(0.05, 0.35, 4)
    times = np.linspace(0.0, end, 11)
    field = np.random.default_rng(0).uniform(0, 1e5, (11, 30, 4))
    ds = xr.Dataset(
        {"pressure": (("time", "x", "y"), field),
         "probe_x": ("probe", [q[1] for q in PROBES]), "probe_y": ("probe", [q[2] for q in PROBES]),
         "probe_pressure": (("probe_time", "probe"), p),
         "probe_velocity_x": (("probe_time", "probe"), 0.0 * p),
         "probe_velocity_y": (("probe_time", "probe"), -p / 1e6)},
        coords={"time": times, "x": x, "y": y, "probe": [q[0] for q in PROBES], "probe_time": t},
        attrs={"case": tomli_w.dumps(case), "case_name": "synthetic"})
    ds["pressure"][0] = 0.0
    return ds


def test_arrival_times_of_known_pulses():
    t = np.linspace(0.0, 0.05, 5001)
    t0 = np.array([0.01, 0.0123, 0.03])
    p = np.stack([5.0 + 7.0 * _half_sine(t, a) for a in t0], axis=1)
    got = track.arrival_times(t, p)
    np.testing.assert_allclose(got, t0 + RISE, atol=1e-7)  # linear interpolation between samples
    # another level; a window that starts after the first pulse; a baseline
    np.testing.assert_allclose(track.arrival_times(t, p, 0.5), t0 + T / 6, atol=1e-6)
    late = track.arrival_times(t, p[:, :1] + 2.0 * _half_sine(t, 0.035)[:, None], after=0.02)
    np.testing.assert_allclose(late, 0.035 + RISE, atol=1e-7)
    assert np.isnan(track.arrival_times(t, p[:, :1], after=0.0, before=0.005)[0])  # nothing in the window
    flat = track.arrival_times(t, np.ones((len(t), 1)))
    assert np.isnan(flat[0])
    np.testing.assert_allclose(track.arrival_times(t, p[:, :1], baseline=0.0), [t[0]])  # p > 5 % of 12 at once
    np.testing.assert_allclose(track.window_max(t, p, 0.0, 0.02), [12.0, 12.0, 5.0], atol=1e-6)


def test_analyse_a_synthetic_track():
    ds = synthetic()
    info = track.sleepers_of(ds)
    np.testing.assert_allclose(info["onsets"], START + SPACING / SPEED * np.arange(4))
    np.testing.assert_array_equal(track.probe_sleepers(ds, info), [0, 0, 2, 2])
    np.testing.assert_allclose(track.probe_depths(ds, info), [0.1, 0.3, 0.1, 0.3])
    a = track.analyse(ds)
    depth = np.array([0.1, 0.3, 0.1, 0.3])
    onset = START + SPACING / SPEED * np.array([0, 0, 2, 2])
    np.testing.assert_allclose(a["arrival_time"], onset + depth / C + RISE, atol=1e-7)
    np.testing.assert_allclose(a["arrival_delay"], depth / C + RISE, atol=1e-7)
    # the first disturbance: under sleeper 2, the bump of sleeper 1, 20 ms before its own pulse
    first = a["first_arrival_time"]
    np.testing.assert_allclose(first[:2], a["arrival_time"][:2], atol=1e-7)
    assert np.all(first[2:] < onset[2:] - 0.01)
    assert a["vertical_wave_speed"] == pytest.approx(C, rel=1e-4)
    assert a["apparent_load_speed"] == pytest.approx(SPEED, rel=1e-4)
    np.testing.assert_allclose(a["peak_pressure_increase"], A * (1 - depth), rtol=1e-5)
    np.testing.assert_allclose(a["first_peak_pressure"], a["peak_pressure"])
    np.testing.assert_allclose(a["peak_velocity"], a["peak_pressure"] / 1e6)
    np.testing.assert_allclose(a["rest_pressure"], 0.0)  # the snapshot at t = 0


def test_for_case_writes_the_map_attrs_and_figures(tmp_path):
    ds = synthetic()
    path = tmp_path / "synthetic.nc"
    ds.to_netcdf(path, engine="h5netcdf")
    attrs = track.for_case(ds, path)
    assert "max_pressure" in ds and attrs["arrival_time"].shape == (4,)
    with xr.open_dataset(path, engine="h5netcdf") as f:
        np.testing.assert_array_equal(f.max_pressure.values, ds.pressure.max("time").values)
        np.testing.assert_allclose(f.attrs["arrival_time"], attrs["arrival_time"])
        figs = track.track_figures(f.load(), tmp_path)
    assert [p.name for p in figs] == ["synthetic_track_probes.png", "synthetic_max_pressure.png"]
    assert all(p.stat().st_size > 10_000 for p in figs)
    # a result without a sleepers face is left alone
    plain = ds.copy()
    plain.attrs["case"] = tomli_w.dumps({"name": "x", "boundary": {"y_upper": {"type": "wall"}}})
    assert track.for_case(plain) == {} and track.track_figures(plain, tmp_path) == []


def test_strip_load_stresses_of_linear_elasticity():
    """The references of the vertical stress test: Boussinesq's strip load on a half-space (closed form)
    and the elastic layer on a rigid base (Fourier integral), which must give it for a thick layer."""
    z = np.array([1e-4, 0.05, 0.1125, 0.2125, 0.3375, 1.0])
    sv, sh = track.strip_load_stress(z, WIDTH, LOAD)
    np.testing.assert_allclose(sv[0], LOAD, rtol=1e-3)  # the load itself at the surface
    np.testing.assert_allclose(sh[0], LOAD, rtol=2e-3)  # and the same horizontal stress (a -> pi)
    np.testing.assert_allclose(sv[2:5] / LOAD, [0.850, 0.617, 0.433], atol=1e-3)
    assert sv[-1] == pytest.approx(2 * LOAD * WIDTH / (np.pi * z[-1]), rel=0.02)  # far below: Flamant's line load
    for nu in (0.2, 0.3, 0.45):
        lv, lh = track.layer_strip_stress(z[1:5], WIDTH, 200.0, nu, LOAD)
        np.testing.assert_allclose(lv, sv[1:5], rtol=1e-6)
        np.testing.assert_allclose(lh, sh[1:5], atol=1e-3 * LOAD)  # the far base's offset, 0.1 b/h
    lv, lh = track.layer_strip_stress([1e-3, 0.1125, 0.2125, 0.3375], WIDTH, DEPTH, 0.3, LOAD)
    assert lv[0] == pytest.approx(LOAD, rel=1e-4)
    # a rigid base holds the load up: more vertical stress than in a half-space, most near the base
    ratio = lv[1:] / sv[2:5]
    assert np.all(ratio > 1.0) and np.all(np.diff(ratio) > 0)
    np.testing.assert_allclose(lv[1:] / LOAD, [0.867, 0.665, 0.521], atol=2e-3)
    # and horizontal stress grows again next to the base, which holds the grains from spreading
    assert lh[3] > lh[2]
    for nu in (0.2, 0.3, 0.45):  # at the base no horizontal strain: sigma_h = nu / (1 - nu) sigma_v
        bv, bh = track.layer_strip_stress([DEPTH], WIDTH, DEPTH, nu, LOAD)
        assert bh[0] == pytest.approx(nu / (1 - nu) * bv[0], rel=1e-9)
    with pytest.raises(ValueError, match="must be in"):
        track.layer_strip_stress([0.5], WIDTH, DEPTH, 0.3)
    # a rectangle (3D sleepers): the load at the surface, the strip when long, a point load far below, and
    # the classical 0.336 q at one width below a square's centre
    np.testing.assert_allclose(track.rectangle_load_stress(1e-5, WIDTH, 0.4, LOAD), LOAD, rtol=1e-6)
    np.testing.assert_allclose(track.rectangle_load_stress(z[1:5], WIDTH, 1e4, LOAD), sv[1:5], rtol=1e-6)
    far = 5.0
    assert track.rectangle_load_stress(far, WIDTH, 0.4, LOAD) == pytest.approx(
        3 * LOAD * WIDTH * 0.4 / (2 * np.pi * far ** 2), rel=2e-3)
    assert track.rectangle_load_stress(WIDTH, WIDTH, WIDTH) == pytest.approx(0.336, abs=5e-4)


# -- the pressure (sleepers) face of the granular model ------------------------------------------------
def _granular(shear_modulus=0.0):
    from hertzflow.equations.hyperelastic import Hyperelastic
    from hertzflow.materials.granular import GranularMaterial

    mat = GranularMaterial.from_grains(2700.0, 0.05, 5e10, 0.25, 0.6, threshold_drop=0.04, shear_scale=0.1,
                                       shear_modulus=shear_modulus)
    return Hyperelastic(material=mat, gravity=(0.0, -9.81), dim=2, gravity_on=True)


@pytest.mark.parametrize("shear", [0.0, 0.03, 0.08])
def test_pressure_ghost_carries_the_imposed_normal_stress(shear):
    """The ghost of a loaded face keeps the edge cell's distortion and takes the density at which its
    normal stress is the load: with a sheared A the dilatancy of the Hertz ghost (zero-shear density)
    would add to the load (1.5 MPa for 100 kPa at a shear of 0.03)."""
    import jax.numpy as jnp

    from hertzflow.numerics import boundaries as B
    from hertzflow.numerics.signals import Signal

    eq = _granular()
    nx = 5
    rho = 2700.0 * np.linspace(0.58, 0.62, nx)[:, None] * np.ones((nx, 3))
    A = np.zeros((4, nx, 3))
    s = np.sqrt(rho / eq.reference_density)
    A[0], A[3], A[1] = s, s, s * shear  # a simple shear of the edge cells
    w = jnp.asarray(np.concatenate([rho[None], np.zeros((2, nx, 3)), A]))
    loads = np.array([0.0, 1e3, 1e5, 1e5, 3e5])
    face = B.SleeperLoad(pressure=Signal(value=1.0), weight=jnp.asarray(loads[:, None]), delay=0.0)
    g = face.ghosts(eq, w, 1, 1, 0.0, 2)
    sig, _ = eq.stress_from(g[0], eq.distortion(g))
    np.testing.assert_allclose(np.asarray(-sig[1][1])[:, 0], loads, rtol=1e-9, atol=1e-6)
    np.testing.assert_array_equal(np.asarray(g[3:]), np.asarray(w[3:, :, -1:].repeat(2, axis=2)))
    if shear == 0.0:  # no shear: the Hertz ghost
        expected = eq.material.density_from_cold_pressure(jnp.asarray(loads), w[0, :, -1])
        np.testing.assert_allclose(np.asarray(g[0, :, 0]), np.asarray(expected), rtol=1e-12)
    # an unloaded cell next to vacuum (numerics.vacuum_fraction): a vacuum ghost
    vac = B.SleeperLoad(pressure=Signal(value=1.0), weight=jnp.asarray(loads[:, None]), delay=0.0, vacuum=1e-8)
    gv = np.asarray(vac.ghosts(eq, w, 1, 1, 0.0, 2))
    assert gv[0, 0, 0] == pytest.approx(2700.0 * 1e-8) and np.allclose(gv[0, 1:], np.asarray(g[0, 1:]))


def test_pressure_ghost_of_a_layer_at_rest_is_at_rest():
    """The top cells of the hydrostatic layer, extrapolated to the face along their equilibrium, are at
    the contact threshold (p = 0): the outgoing invariant adds no velocity to the ghost."""
    import jax.numpy as jnp

    from hertzflow.numerics import boundaries as B

    eq = _granular()
    dy, mat = 0.025, eq.material
    rho = np.asarray(mat.density_from_enthalpy(jnp.asarray(9.81 * dy / 2 * np.ones(3))))  # top cell centre
    face = B.SleeperLoad(weight=0.0, dx=dy, vacuum=1e-8)
    rf = np.asarray(face.face_density(eq, jnp.asarray(rho), 1, 1))
    assert np.all(rf <= mat.critical_density * (1 + 1e-12))
    w = jnp.asarray(np.asarray(eq.to_primitive(eq.rest_state(jnp.asarray(rho[None, :])))))
    w = w.at[3:].set(w[3:] * np.sqrt(rho / eq.reference_density))
    g = np.asarray(face.ghosts(eq, w, 1, 1, 0.0, 2))
    assert np.abs(g[1:3]).max() < 1e-12


def test_3d_sleeper_load_spreads_as_a_strip_between_walls(tmp_path):
    """The small 3D track (2 m x 0.4 m x 0.6 m, 5 cm cells, two 0.25 m x 0.4 m sleepers between walls
    0.1 m from their ends, which mirror them: close to a strip with gaps): under the first pulse the
    vertical stress at 0.125, 0.225 and 0.325 m falls with depth and lies within 15 % of the strip on
    the 0.4 m layer on a rigid base (Poisson 0.2-0.45), above the lone rectangle on a half-space.
    Measured 79.1, 65.6 and 56.6 kPa; the layer gives 83.7-84.4, 64.3-65.6, 53.1-54.4; the rectangle
    78.2, 49.6, 31.5 (docs/ballast.md)."""
    from hertzflow.simulation import run

    ds = run(EXAMPLES / "ballast_track_3d.toml", dict(TRACK_3D_PIECE, **{"time.end": 0.008}), output=tmp_path)
    depth = np.asarray(ds.attrs["probe_depth"])
    np.testing.assert_allclose(depth, [0.125, 0.225, 0.325])
    sv = np.asarray(ds.attrs["first_peak_vertical_stress"])
    assert np.all(np.diff(sv) < 0), sv
    layer = np.array([track.layer_strip_stress(depth, WIDTH, DEPTH, nu, LOAD)[0] for nu in (0.2, 0.45)])
    assert np.all(sv > 0.85 * layer.min(axis=0)) and np.all(sv < 1.15 * layer.max(axis=0)), (sv, layer)
    assert np.all(sv > track.rectangle_load_stress(depth, WIDTH, 0.4, LOAD)), sv


@pytest.mark.slow  # a measured failure (30 s here): run with -m slow, beside the slow-load studies below
@pytest.mark.xfail(strict=True, reason="measured (since the loaded-face fixes of docs/ballast.md, 'Small loads'): at "
                   "the peak of a 0.2 s half-sine the vertical stress is 101, 101, 102 % of the load at 0.11, 0.21, "
                   "0.34 m (the elastic layer: 87, 67, 52 %); the spreading under the case's 10 ms pulse is mostly "
                   "dynamic. The acoustic flux's static states need a continuous traction on every face, minmod clips "
                   "the shear stress's extrema, and the bed creeps until it carries no shear; numerics.static_bound: "
                   "95, 89, 84 % on 132 x 16 and 91, 79, 67 % on 264 x 32; first-order faces with the lateral "
                   "balance: 92, 82, 71 % on 132 x 16 and 86, 73, 61 % on 264 x 32, and on 528 x 64 within 15 % of "
                   "the layer (the slow test below): the model passes, the scheme on this grid does not; a 10 Pa "
                   "load comes down as the same column, so it is the scheme's creep, not the Hertz law "
                   "(tests/test_elastodynamics.py; first-order faces with numerics.traction_dissipation = 0.01 meet this "
                   "claim, the slow test below) "
                   "(docs/ballast.md, 'Why' and 'Small loads')")
def test_slow_sleeper_load_spreads_as_an_elastic_layer(tmp_path):
    """One sleeper, loaded by a slow half-sine (0.2 s, 20 times the layer's first vertical period): at the
    load's peak the bed is in static equilibrium, and the vertical stress under the sleeper must fall
    with depth as in the elastic layer on a rigid base, to within 15 % (52 % of the load at 0.34 m)."""
    sv, layer = _slow_sleeper_stress(tmp_path)
    np.testing.assert_allclose(sv, layer, rtol=0.15)


def _slow_sleeper_stress(tmp_path, over=None):
    """The vertical stress under the sleeper at the peak of a slow (0.2 s) half-sine on the 2D case
    (132 x 16 cells unless ``over`` says otherwise), and the elastic layer's at the probes' depths."""
    from hertzflow.simulation import run

    dur = 0.2
    ds = run(EXAMPLES / "ballast_track_2d.toml",
             {"grid.cells": [132, 16], "time.end": 0.005 + dur / 2, "time.outputs": 1, "boundary.y_upper.first": 1.2,
              "boundary.y_upper.number": 1, "boundary.y_upper.duration": dur, "boundary.y_upper.count": 1,
              **(over or {})},
             output=tmp_path)
    under = np.asarray(ds.attrs["probe_sleeper"]) == 0
    depth = np.asarray(ds.attrs["probe_depth"])[under]
    sv = -ds.probe_stress_yy.values[-1][under]  # at the load's peak
    return sv, track.layer_strip_stress(depth, WIDTH, DEPTH, 0.3, LOAD)[0]


@pytest.mark.slow
@pytest.mark.parametrize("theta", [0.003, 0.01, 0.03])
def test_first_order_faces_with_a_small_traction_weight_spread_a_slow_load_on_the_case_grid(tmp_path, theta):
    """The claim of the xfail above on its own 132 x 16 grid: the first-order balanced acoustic faces
    (``reconstruction = "godunov"``, ``lateral_balance``) with ``numerics.traction_dissipation`` of
    0.003-0.03 spread the slow load as the elastic layer, to 15 %.  Measured, over the layer at 0.11, 0.21,
    0.34 m: 0.918, 0.988, 1.026 (0.003), 0.914, 0.991, 1.051 (0.01), 0.917, 0.993, 1.072 (0.03); with
    ``theta = 1`` 1.062, 1.238, 1.367, and MUSCL-Hancock with 0.01 0.93, 1.02, 1.22 (docs/ballast.md,
    "The traction weight").  About 30 s each."""
    sv, layer = _slow_sleeper_stress(tmp_path, {"numerics.reconstruction": "godunov",
                                                "numerics.traction_dissipation": theta})
    np.testing.assert_allclose(sv, layer, rtol=0.15)


@pytest.mark.slow
def test_first_order_balanced_faces_on_a_fine_grid_spread_a_slow_load_as_an_elastic_layer(tmp_path):
    """The model meets the claim of the test above where its scheme does not: with the first-order
    balanced acoustic faces (``reconstruction = "godunov"``, ``lateral_balance``) on 528 x 64 cells
    (about 9 minutes here) the vertical stress is 0.96, 1.06 and 1.13 times the elastic layer's at
    0.11, 0.21 and 0.34 m (on 132 x 16: 1.05, 1.23, 1.36; docs/ballast.md, "Why")."""
    sv, layer = _slow_sleeper_stress(tmp_path, {"numerics.reconstruction": "godunov", "grid.cells": [528, 64]})
    np.testing.assert_allclose(sv, layer, rtol=0.15)
