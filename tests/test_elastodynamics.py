"""The ballast bed under a small sleeper load against linear elastodynamics (``analysis.elastodynamics``).

A 10 Pa pulse is small against the bed's prestress below its top cells (0.1-6 kPa), so the model must
give the response of a linear elastic layer with the tangent stiffness of its own energy, whatever the
scheme: an independent reference (a cosine series along the track, finite elements across the layer,
modal superposition in time) that does not use the finite-volume code; in 3D the same between four
walls (``BoxModes``), for the small track piece of tests/test_ballast.py.
"""
from __future__ import annotations

import numpy as np
import pytest

from conftest import EXAMPLES

LOAD, DURATION, START = 10.0, 0.01, 0.005  # Pa, s, s: the case's pulse, scaled down 10^4 times
SLEEPER, WIDTH, LENGTH, DEPTH = 1.2, 0.25, 6.6, 0.4


def _uniform(nu, g=6.0e7, rho=1620.0):
    """A homogeneous layer of plane-strain Poisson ratio ``nu``: ``K2 = lambda + G``."""
    lam = 2.0 * g * nu / (1.0 - 2.0 * nu)
    return lambda y: (rho * np.ones_like(y), (lam + g) * np.ones_like(y), g * np.ones_like(y))


def test_layer_modes_give_burmisters_layer_in_the_static_limit():
    """Uniform moduli: the static stresses under the strip are those of the layer bonded to a rigid base
    (``track.layer_strip_stress``, an independent Airy-function solution) to 1e-3 of the load, and a slow
    half-sine (10 s, 2500 times the layer's first period) at its peak gives the static field to 1e-3."""
    from hertzflow.analysis import track
    from hertzflow.analysis.elastodynamics import LayerModes

    y = np.array([0.2875, 0.1875, 0.0625])
    x = np.full(3, 3.3)
    for nu in (0.2, 0.3, 0.45):
        m = LayerModes(_uniform(nu), LENGTH, DEPTH)
        sxx, syy, sxy = m.static_stress(x, y, 3.3, WIDTH)
        v, h = track.layer_strip_stress(DEPTH - y, WIDTH, DEPTH, nu)
        np.testing.assert_allclose(-syy, v, atol=1e-3)
        np.testing.assert_allclose(-sxx, h, atol=1e-3)
        np.testing.assert_allclose(sxy, 0.0, atol=1e-12)  # the centre line of a symmetric load
    slow = m.pulse_stress(x, y, [5.0], 3.3, WIDTH, 10.0)[:, :, 0]
    np.testing.assert_allclose(slow, np.array([sxx, syy, sxy]), atol=1e-3)


def test_layer_modes_carry_a_wave_at_the_p_wave_speed():
    """Uniform moduli: the front of a short pulse reaches a point 0.3 m below the strip after
    ``0.3 / sqrt((K2 + G)/rho)``, and not before."""
    from hertzflow.analysis.elastodynamics import LayerModes

    prof = _uniform(0.3)
    rho, k2, g = (float(v[0]) for v in prof(np.zeros(1)))
    c = np.sqrt((k2 + g) / rho)
    m = LayerModes(prof, LENGTH, DEPTH, elements=96)
    t = np.linspace(0.0, 2.5e-3, 251)
    s = -m.pulse_stress([3.3], [0.1], t, 3.3, WIDTH, 2e-4)[1, 0]
    arrival = t[np.argmax(s > 0.05 * s.max())]
    assert 0.85 * 0.3 / c < arrival < 1.1 * 0.3 / c, (arrival, 0.3 / c)


def test_bed_tangent_moduli_are_the_energys():
    """The tangent stiffness of the ballast bed at rest: isotropic, its shear modulus that of the classical
    term, ``alpha mu`` = 60 MPa (the contact threshold's own ``13 p`` on top), its 2D bulk modulus
    ``rho dp/drho`` of the Hertz law (``thermo.cold_pressure_and_stiffness``), rising with depth; and
    the autodiff tangent equals central finite differences of the stress."""
    import jax
    import jax.numpy as jnp

    from hertzflow.analysis.elastodynamics import bed_profile, tangent_moduli
    from hertzflow.materials import thermo
    from hertzflow.simulation import Simulation

    eq = Simulation.from_case(EXAMPLES / "ballast_track_2d.toml").eq
    y = np.array([0.39, 0.2875, 0.1875, 0.0625])
    rho, k2, g = bed_profile(eq, y, DEPTH)
    _, c2 = thermo.cold_pressure_and_stiffness(eq.material, jnp.asarray(rho))
    np.testing.assert_allclose(k2, rho * np.asarray(c2), rtol=1e-6)
    assert np.all(np.diff(k2) > 0) and 2e7 < k2[0] < k2[-1] < 3e8
    p = np.asarray(thermo.cold_pressure(eq.material, jnp.asarray(rho)))
    np.testing.assert_allclose(g, 0.6 * 1e8, rtol=2e-3)
    assert np.all(g > 0.6e8) and np.all(g - 0.6e8 < 30 * p)

    C = tangent_moduli(eq, rho[1:2])[0]
    d = 1e-7

    @jax.jit
    def stress(r, A):
        s, _ = eq.stress_from(r, tuple(tuple(A[i, j] for j in range(2)) for i in range(2)))
        return jnp.array([[s[i][j] for j in range(2)] for i in range(2)])

    def sigma(H):  # numpy for the deformation, the model's stress for the rest
        A = np.eye(2) * np.sqrt(rho[1] / eq.reference_density) @ np.linalg.inv(np.eye(2) + H)
        return np.asarray(stress(jnp.asarray(rho[1] / np.linalg.det(np.eye(2) + H)), jnp.asarray(A)))

    for k in range(2):
        for l in range(2):
            e = np.zeros((2, 2))
            e[k, l] = d
            np.testing.assert_allclose((sigma(e) - sigma(-e)) / (2 * d), C[:, :, k, l], atol=1e-5 * C.max())


@pytest.fixture(scope="module")
def reference():
    from hertzflow.analysis.elastodynamics import LayerModes, bed_profile
    from hertzflow.simulation import Simulation

    eq = Simulation.from_case(EXAMPLES / "ballast_track_2d.toml").eq
    return LayerModes(lambda y: bed_profile(eq, y, DEPTH), LENGTH, DEPTH)


def _pulse(tmp_path, amplitude=LOAD, end=0.025, **over):
    """The 2D track case, one sleeper at x = 1.2 m, one half-sine of 10 ms; returns the time and
    ``-delta sigma_yy`` at the three probes under it, their positions and their mean stress change
    (132 x 16 cells unless ``over`` says otherwise)."""
    from hertzflow.simulation import run

    case = {"grid.cells": [132, 16], "time.end": end, "time.outputs": 1, "boundary.y_upper.first": SLEEPER,
            "boundary.y_upper.number": 1, "boundary.y_upper.duration": DURATION, "boundary.y_upper.count": 1,
            "boundary.y_upper.amplitude": amplitude, **over}
    ds = run(EXAMPLES / "ballast_track_2d.toml", case, output=tmp_path)
    under = np.flatnonzero(np.asarray(ds.attrs["probe_sleeper"]) == 0)
    s = -(ds.probe_stress_yy.values[:, under] - ds.probe_stress_yy.values[0, under])
    mean = ds.probe_pressure.values[:, under] - ds.probe_pressure.values[0, under]  # -tr(sigma)/2
    return ds.probe_time.values, s, ds.probe_x.values[under], ds.probe_y.values[under], mean


@pytest.fixture(scope="module")
def small_pulse(tmp_path_factory):
    return _pulse(tmp_path_factory.mktemp("small"))


def test_small_sleeper_pulse_follows_linear_elastodynamics(small_pulse, reference):
    """Under a 10 Pa, 10 ms sleeper pulse on the test's grid (5 x 2.5 cm cells) the vertical stress at
    0.11, 0.21 and 0.34 m follows the linear layer: its peak within 8 % of the reference's (measured
    0.84, 0.71, 0.61 of the load against 0.89, 0.75, 0.64), its history within 15 % of that peak (rms)
    up to 5 ms after the pulse.  Before the surface faces took the edge cells as donors (and the
    loaded ghosts sat at the face's potential), the same run gave 10.5, 9.7 and 8.5 times the load
    (docs/ballast.md, "Small loads").  The mean stress ``-tr(sigma)/2`` peaks within 8 % of the
    reference's too, which falls from 0.11 to 0.21 m and rises again at 0.34 m, next to the rigid base
    (0.50, 0.40, 0.41 of the load; the static layer: 0.50, 0.37, 0.35)."""
    t, s, x, y, mean = small_pulse
    ref = reference.pulse_stress(x, y, t[::4], SLEEPER, WIDTH, DURATION, load=LOAD, start=START)
    ref_v, ref_m = -ref[1].T, -0.5 * (ref[0] + ref[1]).T
    s = s[::4]
    peak = ref_v.max(axis=0)
    np.testing.assert_allclose(s.max(axis=0), peak, rtol=0.08)
    window = t[::4] < START + DURATION + 0.005
    rms = np.sqrt(np.mean((s[window] - ref_v[window]) ** 2, axis=0))
    assert np.all(rms < 0.15 * peak), (rms / peak)
    np.testing.assert_allclose(mean[::4].max(axis=0), ref_m.max(axis=0), rtol=0.08)
    assert ref_m.max(axis=0)[2] > ref_m.max(axis=0)[1]


@pytest.mark.parametrize("faces", ["muscl-hancock", pytest.param("godunov", marks=pytest.mark.slow)])
def test_bed_response_is_linear_in_a_small_sleeper_load(small_pulse, tmp_path, faces):
    """A 10 mPa pulse gives 1e-3 of the 10 Pa pulse's stresses at the sensors, to 6 % of the load at
    every time (on the 10 Pa run's times: the CFL steps differ), on MUSCL-Hancock faces and on the
    first-order balanced faces: no part of the response is independent of the load.  Measured 2.3 and
    5.0 %: the limiters and the contact switches are not linear, and at 1 mPa the first-order bed's
    rest noise (1e-4 Pa) shows.  Before the fixes of docs/ballast.md, "Small loads", any load, down to
    1 mPa, pressed the bed with 80-100 Pa.  The first-order faces' two runs are a slow test (2026-12-25:
    CI time; the MUSCL-Hancock faces the example uses stay in CI)."""
    def on(t, t1, s1):
        return np.stack([np.interp(t, t1, s1[:, j]) for j in range(s1.shape[1])], axis=1)

    for over in ({} if faces == "muscl-hancock" else {"numerics.reconstruction": "godunov"},):
        if over:
            t, s = _pulse(tmp_path / "big", end=0.016, **over)[:2]
        else:  # the 10 Pa run of the test above, over the same 16 ms
            t, s = small_pulse[:2]
            s = s[t <= 0.016]
            t = t[t <= 0.016]
        t1, s1 = _pulse(tmp_path / f"small{len(over)}", amplitude=1e-2, end=0.016, **over)[:2]
        assert 0.6 * LOAD < s.max() < LOAD
        np.testing.assert_allclose(on(t, t1, s1) * (LOAD / 1e-2), s, atol=0.06 * LOAD)


# -- the sleeper's edge: a 0.3 m sleeper at x = 1.2 m, its edges on cell faces of every grid below -------

EDGE_WIDTH, EDGE = 0.3, SLEEPER - 0.15


def _edge_field(tmp_path, cells, end, duration, **over):
    """The 2D case with one 0.3 m sleeper under a 10 Pa half-sine of ``duration`` from 5 ms: the change of
    ``-sigma_yy`` and ``sigma_xy`` over the load, at ``end``, divided by the load, with the cell centres."""
    from hertzflow.analysis.elastodynamics import one_sleeper_change

    return one_sleeper_change(EXAMPLES / "ballast_track_2d.toml", cells, end, duration, SLEEPER, EDGE_WIDTH, LOAD,
                              tmp_path, over)


def _at_depth(field, y, depth):
    from hertzflow.analysis.elastodynamics import at_depth

    return at_depth(field, y, depth, DEPTH)


def test_at_depth_interpolates_between_the_cell_rows():
    """``at_depth`` is exact on a field linear in ``y`` and picks the rows around the depth."""
    from hertzflow.analysis.elastodynamics import at_depth

    y = (np.arange(16) + 0.5) * 0.025
    field = 3.0 * y[None, :] + np.arange(4.0)[:, None]
    for depth in (0.11, 0.2125, 0.39):
        np.testing.assert_allclose(at_depth(field, y, depth, 0.4), 3.0 * (0.4 - depth) + np.arange(4.0), rtol=1e-13)


@pytest.mark.slow
def test_step_beside_a_sleeper_edge_shrinks_with_the_grid_in_2d(tmp_path):
    """Under the 10 ms, 10 Pa pulse the model's vertical stress steps across the plane of the sleeper's
    edge where the linear bed is smooth (the 3D xfail below), but the step converges: at the pulse's peak
    the load missing outside the edge (the linear bed's ``int sigma_yy dx`` over the 0.6 m beside it, less
    the model's) falls with every halving of the cells, 0.11 m down by more than 1.4 times (measured
    0.0096, 0.0060, 0.0033 load x m on 132 x 16, 264 x 32, 528 x 64; 0.0024 on 1056 x 128) and 0.21 m
    down by more than 2.5 times (0.0093, 0.0032, 0.0010); and on 528 x 64 the two cells beside the
    edge are within 0.05 of the load of the linear bed 0.21 m down (measured 0.388/0.486 against
    0.406/0.445; on 1056 x 128 within 0.1 at 0.11 m: 0.396/0.583 against 0.457/0.496).  About 2 minutes
    here (docs/ballast.md, "The step beside a sleeper's edge")."""
    from hertzflow.analysis.elastodynamics import LayerModes, bed_profile
    from hertzflow.simulation import Simulation

    eq = Simulation.from_case(EXAMPLES / "ballast_track_2d.toml", {"grid.cells": [8, 4]}).eq
    fine = LayerModes(lambda h: bed_profile(eq, h, DEPTH), LENGTH, DEPTH, elements=96, modes=1600)
    deficits, beside = [], None
    for k in range(3):
        x, y, syy, _ = _edge_field(tmp_path / str(k), (132 << k, 16 << k), START + DURATION / 2, DURATION)
        out = np.flatnonzero((x > EDGE - 0.6) & (x < EDGE))
        row = []
        for depth in (0.11, 0.21):
            m = _at_depth(syy, y, depth)
            pts = np.r_[x[out], x[out[-1] + 1]]
            ref = -fine.pulse_stress(pts, np.full(len(pts), 0.4 - depth), [START + DURATION / 2], SLEEPER,
                                     EDGE_WIDTH, DURATION, load=1.0, start=START)[1, :, 0]
            row.append((ref[:-1].sum() - m[out].sum()) * (x[1] - x[0]))
            beside = (m[out[-1]:out[-1] + 2], ref[-2:])
        deficits.append(row)
    d = np.array(deficits)
    assert np.all(d > 0), d
    assert np.all(d[:-1, 0] / d[1:, 0] > 1.4) and np.all(d[:-1, 1] / d[1:, 1] > 2.5), d
    np.testing.assert_allclose(*beside, atol=0.05)  # 528 x 64, 0.21 m down


SLOW = 0.2  # s: a half-sine 20 times the layer's first vertical period, static at its peak


@pytest.mark.slow
@pytest.mark.parametrize("over", [
    pytest.param({}, id="default", marks=pytest.mark.xfail(strict=True, reason="measured: the rms is 0.154 and 0.217 of "
                 "the load at 0.11 and 0.21 m, and the shear on the edge's plane -0.008 and -0.009 (the layer: -0.206, "
                 "-0.152): the loaded column has crept down past its neighbour, which carries 0.004 of the load "
                 "(linear: 0.358); a column down to the base, as at 100 kPa (tests/test_ballast.py)")),
    pytest.param({"numerics.reconstruction": "godunov", "numerics.traction_dissipation": 0.01}, id="first-order-0.01")])
def test_small_slow_sleeper_load_spreads_as_the_static_linear_layer(tmp_path, over, reference):
    """A 10 Pa load on a 0.3 m sleeper applied over 0.2 s (132 x 16 cells, about 30 s): at its peak the bed is
    the static linear layer.  Within 0.6 m of the sleeper's centre, 0.11 and 0.21 m down, the vertical
    stress is the layer's to 0.09 of the load (rms), and the shear on the plane of the sleeper's edge (the
    mean of the two cells beside it) to 25 %.  The Godunov face velocity creeps the bed where the traction
    jumps, until its columns hold no shear (the default).  The first-order balanced faces with
    ``numerics.traction_dissipation = 0.01`` slow the creep 100 times: rms 0.069 and 0.044, shear -0.238 and
    -0.175 against -0.206 and -0.152 (the same faces with the weight 1: rms 0.139 and 0.163; MUSCL-Hancock
    with 0.01: 0.102 and 0.070, and with 0.003 0.205, from a disturbance 0.5-0.8 m from the sleeper;
    docs/ballast.md, "The traction weight")."""
    x, y, syy, sxy = _edge_field(tmp_path, (132, 16), START + SLOW / 2, SLOW, **over)
    near = np.abs(x - SLEEPER) < 0.6
    i = int(np.searchsorted(x, EDGE))  # the first cell inside
    for depth in (0.11, 0.21):
        ref = reference.static_stress(x[near], np.full(int(near.sum()), 0.4 - depth), SLEEPER, EDGE_WIDTH)
        rms = np.sqrt(np.mean((_at_depth(syy, y, depth)[near] + ref[1]) ** 2))
        assert rms < 0.09, (depth, rms)
        k = i - int(np.argmax(near))
        np.testing.assert_allclose(_at_depth(sxy, y, depth)[i - 1:i + 1].mean(), ref[2][k - 1:k + 1].mean(), rtol=0.25,
                                   err_msg=f"{depth} m")


# -- 3D: the small track piece of tests/test_ballast.py -----------------------------------------------

PIECE, SLEEPER3, ACROSS = (2.0, 0.4, 0.6), 0.6, (0.1, 0.5)  # m: the piece, sleeper 1's centre, its extent in z
RECT = [((SLEEPER3 - WIDTH / 2, SLEEPER3 + WIDTH / 2), ACROSS)]


def test_box_modes_reduce_to_the_plane_strain_layer_and_give_loves_rectangle():
    """Uniform moduli.  A load uniform across the box is Burmister's strip to 3e-4 of the load (measured 1.5e-4), with the
    plane-strain ``sigma_zz = nu (sigma_xx + sigma_yy)``; a 0.25 x 0.4 m rectangle on a 2 m thick layer
    gives, 0.1-0.2 m under its centre, the vertical stress of the half-space (Holl's form of
    Boussinesq's integral, ``track.rectangle_load_stress``) to 1e-3 (measured 3e-4: the rigid base
    2 m down); and a square load is symmetric under ``x <-> z``."""
    from hertzflow.analysis import track
    from hertzflow.analysis.elastodynamics import BoxModes

    nu = 0.3
    y = np.array([0.2875, 0.1875, 0.0625])
    m = BoxModes(_uniform(nu), LENGTH, DEPTH, 0.3)
    sxx, syy, szz, sxy, syz, sxz = m.static_stress(np.full(3, 3.3), y, np.full(3, 0.1),
                                                   [((3.3 - WIDTH / 2, 3.3 + WIDTH / 2), (0.0, 0.3))])
    v, h = track.layer_strip_stress(DEPTH - y, WIDTH, DEPTH, nu)
    np.testing.assert_allclose(-syy, v, atol=3e-4)
    np.testing.assert_allclose(-sxx, h, atol=3e-4)
    np.testing.assert_allclose(szz, nu * (sxx + syy), atol=1e-12)
    np.testing.assert_allclose([sxy, syz, sxz], 0.0, atol=1e-12)

    m = BoxModes(_uniform(nu), 2.0, 2.0, 2.0, elements=240, kmax=250)
    d = np.array([0.1, 0.15, 0.2])
    s = m.static_stress(np.ones(3), 2.0 - d, np.ones(3), [((0.875, 1.125), (0.8, 1.2))])
    np.testing.assert_allclose(-s[1], track.rectangle_load_stress(d, WIDTH, 0.4), atol=1e-3)
    sq = [((0.85, 1.15), (0.85, 1.15))]
    a = m.static_stress(np.full(3, 1.05), 2.0 - d, np.full(3, 0.95), sq)
    b = m.static_stress(np.full(3, 0.95), 2.0 - d, np.full(3, 1.05), sq)
    np.testing.assert_allclose(a[[0, 1, 2, 3, 4, 5]], b[[2, 1, 0, 4, 3, 5]], atol=1e-9)
    assert np.all(np.abs(a[[3, 4, 5]]) > 1e-3)  # the shear stresses are not trivially 0 there


@pytest.fixture(scope="module")
def reference_3d():
    """The 3D bed of examples/ballast_track_3d.toml on the test piece (``kmax`` 180 per metre: the
    probes' stresses change by less than 1e-4 of the load from 380, measured)."""
    from hertzflow.analysis.elastodynamics import BoxModes, bed_profile
    from hertzflow.simulation import Simulation

    eq = Simulation.from_case(EXAMPLES / "ballast_track_3d.toml", {"grid.cells": [4, 4, 4]}).eq
    return BoxModes(lambda y: bed_profile(eq, y, DEPTH), PIECE[0], DEPTH, PIECE[2], kmax=180.0)


def test_box_modes_of_the_3d_bed_are_static_under_a_slow_pulse(reference_3d):
    """The modal superposition at the peak of a slow half-sine (10 s) is the static solution to 1e-3."""
    x, y, z = np.full(3, 0.575), np.array([0.2875, 0.1875, 0.0625]), np.full(3, 0.325)
    static = reference_3d.static_stress(x, y, z, RECT)
    slow = reference_3d.pulse_stress(x, y, z, [5.0], RECT, 10.0)[..., 0]
    np.testing.assert_allclose(slow, static, atol=1e-3)
    assert 0.4 < -static[1, 2] < -static[1, 1] < -static[1, 0] < 1.0


@pytest.mark.slow  # 85-100 s of CI's 2 cores (2026-12-24), the longest test; its 2D twin above and the 3D strip
# test (tests/test_ballast.py, the same bed and sleeper faces in 3D) stay in CI
def test_small_sleeper_pulse_in_3d_follows_linear_elastodynamics(reference_3d, tmp_path):
    """The 3D piece (2 x 0.4 x 0.6 m, 5 x 2.5 x 5 cm cells), one 0.25 x 0.4 m sleeper between walls 0.1 m
    from its ends, loaded by 10 Pa for 10 ms: the vertical stress under it at 0.11, 0.21 and 0.34 m
    peaks within 10 % of the linear box's (measured -8.2, +0.8, +7.5 %), and follows its history within
    20 % of that peak (rms, measured 5.8, 9.8, 14.4 %) until 5 ms after the pulse; the mean stress
    ``-tr(sigma)/3`` peaks within 10 % of the reference's (measured -3, +4, +3 %).  On 80 x 32 x 24
    cells the peaks are -8.2, -3.1, +2.2 % off and the rms 4.1, 4.7, 8.0 % (docs/ballast.md, "Small
    loads"): the deeper sensors converge, the top one does not move between the two grids."""
    from hertzflow.simulation import run

    probes = [{"name": f"s1_{k}", "position": [SLEEPER3, y, 0.3]} for k, y in (("a", 0.2875), ("b", 0.1875),
                                                                                ("c", 0.0625))]
    ds = run(EXAMPLES / "ballast_track_3d.toml",
             {"grid.upper": list(PIECE), "grid.cells": [40, 16, 12], "time.end": START + DURATION + 0.005,
              "time.outputs": 1, "boundary.y_upper.number": 1, "boundary.y_upper.extent": list(ACROSS),
              "boundary.y_upper.start": START, "boundary.y_upper.amplitude": LOAD, "output.probes": probes},
             output=tmp_path)
    t = ds.probe_time.values[::4]
    s = -(ds.probe_stress_yy.values[::4] - ds.probe_stress_yy.values[0])
    mean = ds.probe_pressure.values[::4] - ds.probe_pressure.values[0]
    ref = reference_3d.pulse_stress(ds.probe_x.values, ds.probe_y.values, ds.probe_z.values, t, RECT, DURATION,
                                    load=LOAD, start=START)
    ref_v, ref_m = -ref[1].T, -(ref[0] + ref[1] + ref[2]).T / 3.0
    peak = ref_v.max(axis=0)
    np.testing.assert_allclose(s.max(axis=0), peak, rtol=0.10)
    rms = np.sqrt(np.mean((s - ref_v) ** 2, axis=0))
    assert np.all(rms < 0.20 * peak), (rms / peak)
    np.testing.assert_allclose(mean.max(axis=0), ref_m.max(axis=0), rtol=0.10)


@pytest.mark.slow  # a measured failure (46 s here): run with -m slow, beside the slow edge studies
@pytest.mark.xfail(strict=True, reason="measured: at the top sensor's depth the two cells beside the sleeper's edge "
                   "carry 0.131 and 0.760 of the load where the linear bed has 0.318 and 0.593; the vertical stress "
                   "steps across the vertical plane through the edge, with the MC and van Leer limiters, first-order "
                   "faces and constrained transport; the step converges, slowly: 0.205/0.713 (linear 0.390/0.535) on "
                   "24 x 32 x 24 and 0.303/0.638 (0.426/0.499) on 48 x 64 x 48 at 0.11 m, and the 2D track is within "
                   "0.1 on 1056 x 128 (the slow test above; docs/ballast.md, 'The step beside a sleeper's edge')")
def test_vertical_stress_beside_a_sleeper_edge_follows_linear_elastodynamics(tmp_path):
    """A 0.3 x 0.3 m sleeper in the middle of a 0.6 x 0.4 x 0.6 m box (5 x 2.5 x 5 cm cells), 10 Pa, at the
    load's peak (10 ms): 0.11 m down, the vertical stress of the two cells on either side of the plane
    through the sleeper's edge is that of the linear bed to 0.1 of the load (the linear bed is smooth
    there: 0.318 and 0.593)."""
    from hertzflow.analysis.elastodynamics import BoxModes, bed_profile
    from hertzflow.simulation import Simulation, run

    size, rect = 0.6, [((0.15, 0.45), (0.15, 0.45))]
    ds = run(EXAMPLES / "ballast_track_3d.toml",
             {"grid.upper": [size, DEPTH, size], "grid.cells": [12, 16, 12], "time.end": START + DURATION / 2,
              "time.outputs": 1, "boundary.y_upper.number": 1, "boundary.y_upper.first": size / 2,
              "boundary.y_upper.width": 0.3, "boundary.y_upper.extent": [0.15, 0.45],
              "boundary.y_upper.start": START, "boundary.y_upper.amplitude": LOAD, "output.probes": []},
             output=tmp_path)
    x, y, z = ds.x.values, ds.y.values, ds.z.values
    jy, iz, edge = int(np.argmin(np.abs(y - 0.2875))), len(z) // 2, int(np.searchsorted(x, 0.15))
    s = -(ds.stress_yy.isel(time=-1) - ds.stress_yy.isel(time=0)).values[edge - 1:edge + 1, jy, iz] / LOAD
    eq = Simulation.from_case(EXAMPLES / "ballast_track_3d.toml", {"grid.cells": [4, 4, 4]}).eq
    box = BoxModes(lambda h: bed_profile(eq, h, DEPTH), size, DEPTH, size, kmax=180.0)
    ref = -box.pulse_stress(x[edge - 1:edge + 1], np.full(2, y[jy]), np.full(2, z[iz]), [START + DURATION / 2], rect,
                            DURATION, load=LOAD, start=START)[1, :, 0] / LOAD
    assert 0.25 < ref[0] < ref[1] < 0.7  # the linear bed: smooth across the edge
    np.testing.assert_allclose(s, ref, atol=0.1)
