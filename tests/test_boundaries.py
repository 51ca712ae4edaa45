"""Faces of the 2D/3D granular cases: noslip, Coulomb friction, loaded regions and sleepers.

Ghost cells are checked directly (cheap); the runs are small and shared through
module fixtures: a granular (hyperelastic) layer under gravity in a closed box
(floor under test, free-slip lid), compiled once per floor type and reused for
several friction coefficients; and two compaction-Euler loadings of a loose
packing (a pressure region, a train on sleepers).
"""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import case_dict
from hertzflow import assemble
from hertzflow.equations.compaction_euler import CompactionEuler
from hertzflow.equations.hyperelastic import Hyperelastic
from hertzflow.io.config import CaseError, load_case
from hertzflow.materials import HertzMaterial
from hertzflow.materials.granular import GranularMaterial
from hertzflow.numerics import boundaries as B
from hertzflow.numerics.fluxes import FLUXES
from hertzflow.numerics.reconstruction import LIMITERS
from hertzflow.numerics.signals import Signal
from hertzflow.simulation import Simulation, run

GRAINS = (2700.0, 0.05, 5e10, 0.25, 0.6)  # rho_s, D, E_y, nu, alpha_c0 (examples/shear_band_2d.toml)
NG = 2


def _equations(kind, d):
    if kind == "hertz":
        return CompactionEuler(material=HertzMaterial.from_grains(*GRAINS), gravity=(0.0,) * d, dim=d)
    mat = GranularMaterial.from_grains(*GRAINS, threshold_drop=0.04, shear_scale=0.1)
    return Hyperelastic(material=mat, gravity=(0.0,) * d, dim=d)


def _primitive(eq, shape, seed, shear=0.05, alpha=(0.605, 0.64)):
    """Random compacted states ``(nvar, *shape)``, moving, with a sheared distortion (hyperelastic)."""
    r = np.random.default_rng(seed)
    d = eq.dim
    alpha = r.uniform(*alpha, shape)
    w = [2700.0 * alpha] + [r.normal(0.0, 3.0, shape) for _ in range(d)]
    if isinstance(eq, Hyperelastic):
        s = (alpha / 0.6) ** (1.0 / d)
        for i in range(d):
            for j in range(d):
                w.append(s * ((i == j) + shear * r.normal(size=shape)))
    return jnp.asarray(np.stack(w))


# -- ghost cells (evaluated op by op: few shapes and faces, as each new one compiles) -------------
def _all_ghosts(eq, faces, w, where=None):
    """Ghosts of every face object in ``faces`` on every (axis, side) (or those in ``where``)."""
    where = where or [(a, s) for a in range(eq.dim) for s in (0, 1)]
    return [{k: np.asarray(f.ghosts(eq, w, *k, 0.0, NG)) for k in where} for f in faces]


@pytest.mark.parametrize("kind,d", [("hertz", 3), ("granular", 2)])
def test_noslip_ghosts_reverse_every_velocity_component(kind, d):
    """noslip: the reflected edge cells with every velocity component reversed, so the face
    velocity (mean of the two cells beside it) is zero, and the distortion copied (the strain of
    grains stuck to the wall is even through it; the free-slip wall mirrors it instead)."""
    eq = _equations(kind, d)
    w = _primitive(eq, (5,) * d, seed=d)
    noslip, wall = _all_ghosts(eq, [B.NoSlip(), B.Wall()], w)
    for axis in range(d):
        for side in (0, 1):
            g, gw = noslip[axis, side], wall[axis, side]
            mirrored = np.asarray(B._edge(w, axis, side, NG))
            np.testing.assert_array_equal(g[1 : 1 + d], -mirrored[1 : 1 + d])
            np.testing.assert_array_equal(g[0], gw[0])
            np.testing.assert_array_equal(g[1 + d :], mirrored[1 + d :])  # distortion: copied
            if kind == "granular":  # the free-slip wall mirrors the shear components instead
                shear = [eq.a_index(i, j) for i in range(d) for j in range(d) if (i == axis) != (j == axis)]
                np.testing.assert_array_equal(gw[shear], -mirrored[shear])
            near = NG - 1 if side == 0 else 0  # the ghost layer touching the face
            edge = np.asarray(B._replicate(w, axis, side, 1))
            face = 0.5 * (np.take(g, [near], axis=axis + 1) + edge)
            np.testing.assert_allclose(face[1 : 1 + d], 0.0, atol=1e-13)
            t = [b for b in range(d) if b != axis][0]  # the wall keeps the tangential velocity
            np.testing.assert_array_equal(gw[1 + t], mirrored[1 + t])


def test_friction_zero_is_the_wall_bit_for_bit():
    """3D (two tangential components), every face, three reconstructions; the 2D granular model in a
    run: test_friction_zero_equals_the_wall_in_a_run."""
    eq = _equations("hertz", 3)
    w = _primitive(eq, (5, 5, 5), seed=13)
    schemes = (("muscl-hancock", "minmod"), ("muscl-hancock", "mc"), ("godunov", "minmod"))
    faces = [B.Wall()] + [B.Friction(coefficient=0.0, reconstruction=r, limiter=l) for r, l in schemes]
    wall, *frictions = _all_ghosts(eq, faces, w)
    for f in frictions:
        for k in wall:
            np.testing.assert_array_equal(f[k], wall[k])


def _wall_columns(eq, profiles):
    """States uniform along y except the tangential velocity u_x (one profile per x, starting at the
    wall y = 0), at rest along y; loose (alpha = 0.6001, p = 44 kPa) so that the grains slide."""
    u = np.asarray(profiles, float)
    w = np.asarray(_primitive(eq, (1, 1), seed=3, shear=0.002, alpha=(0.6001, 0.6001)))
    w = np.broadcast_to(w, (w.shape[0],) + u.shape).copy()
    w[2] = 0.0
    w[1] = u
    return jnp.asarray(w)


PROFILES = [[20.0, 23.0, 25.0, 26.0], [20.0, 17.0, 16.0, 15.5], [20.0] * 4, [-10.0, -14.0, -15.0, -16.0]]
SCHEMES = [("godunov", "minmod"), ("muscl-hancock", "minmod"), ("muscl-hancock", "vanleer"), ("muscl-hancock", "mc")]


@pytest.mark.parametrize("kind", ["hertz", "granular"])
def test_friction_face_traction_is_the_coulomb_limit_while_sliding(kind):
    """The Rusanov flux of tangential momentum between the reconstructed face states at the wall is
    mu sigma_n while the grains slide (beta < 1), whatever the velocity gradient next to the wall
    (increasing, decreasing, uniform) and the limiter; a large mu holds them (beta = 1)."""
    eq = _equations(kind, 2)
    axis = 1
    w = _wall_columns(eq, PROFILES)

    def traction(w, f):
        g = f.ghosts(eq, w, axis, 0, 0.0, NG)
        ext = jnp.concatenate([g, w], axis=axis + 1)  # ghosts, then the interior
        if f.reconstruction == "godunov":
            left, right = ext[:, :, NG - 1 : NG], ext[:, :, NG : NG + 1]
        else:
            def slope(k):
                c = ext[:, :, k : k + 1]
                return LIMITERS[f.limiter](c - ext[:, :, k - 1 : k], ext[:, :, k + 1 : k + 2] - c)

            left = ext[:, :, NG - 1 : NG] + 0.5 * slope(NG - 1)
            right = ext[:, :, NG : NG + 1] - 0.5 * slope(NG)
        flux = FLUXES["rusanov"](eq, eq.to_conserved(left), eq.to_conserved(right), axis)
        # momentum flux into the edge cell, against u_t, and beta
        return -flux[1][:, 0] * jnp.sign(w[1, :, 0]), f.slip(eq, w[:, :, :1], axis)[:, 0]

    faces = [B.Friction(coefficient=mu, reconstruction=r, limiter=l) for mu in (0.3, 1e6) for r, l in SCHEMES]
    out = [traction(w, f) for f in faces]
    q0 = eq.to_conserved(w[:, :, :1])
    sigma_n = np.asarray(eq.stress(q0)[axis][axis] * -1.0 if kind == "granular" else eq.pressure(q0))[:, 0]
    for f, (tau, beta) in zip(faces, out):
        tau, beta = np.asarray(tau), np.asarray(beta)
        if f.coefficient < 1:
            assert np.all((beta > 0) & (beta < 0.5))
            np.testing.assert_allclose(tau, f.coefficient * sigma_n, rtol=1e-9, err_msg=f"{f}")
        else:
            assert np.all(beta == 1.0) and np.all(tau > 0)


def test_region_weights_are_the_covered_fractions():
    grid = assemble.Grid((-0.5, 0.0, -1.0), (0.5, 1.0, 1.0), (10, 4, 8))
    w = assemble.region_weight(grid, 1, [[-0.15, 0.22], [-0.5, 0.75]])
    assert w.shape == (10, 1, 8)
    np.testing.assert_allclose(w[:, 0, 3], [0, 0, 0, 0.5, 1, 1, 1, 0.2, 0, 0], atol=1e-12)
    np.testing.assert_allclose(w[4, 0], [0, 0, 1, 1, 1, 1, 1, 0], atol=1e-12)
    np.testing.assert_allclose(w[3, 0], 0.5 * np.array([0, 0, 1, 1, 1, 1, 1, 0]), atol=1e-12)
    assert assemble.region_weight(grid, 1, None) == 1.0


def test_region_ghosts_impose_weight_times_signal_through_pad():
    """3D, loaded faces on y and z (filled after x and y: their transverse axes carry ghost layers):
    the face velocity is weight * u_b, zero outside the region; the pressure face's ghost density
    is that of p = weight * p_b."""
    eq = _equations("hertz", 3)
    grid = assemble.Grid((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (4, 5, 6))
    w = _primitive(eq, grid.cells, seed=7)
    vel = B.ImposedVelocity(velocity=Signal(value=2.0), weight=assemble.region_weight(grid, 2, [[0.0, 0.5], [0.2, 0.6]]))
    pres = B.ImposedPressure(pressure=Signal(value=3e6), weight=assemble.region_weight(grid, 1, [[0.5, 1.0], [0.0, 0.5]]))
    faces = ((B.Transmissive(), B.Transmissive()), (B.Transmissive(), pres), (vel, B.Transmissive()))
    p = np.asarray(B.pad(eq, faces, w, 0.0))
    assert p.shape == (4, 8, 9, 10)
    inner = p[:, NG:-NG, NG:-NG]  # interior in x and y
    un = 0.5 * (inner[3, :, :, NG - 1] + inner[3, :, :, NG])  # z-velocity at the z_lower face
    np.testing.assert_allclose(un, 2.0 * vel.weight[:, :, 0], atol=1e-12)
    assert np.all(un[2:] == 0) and un[0, 1] == pytest.approx(2.0)  # x >= 0.5: outside (a wall)
    top = p[:, NG:-NG, -NG, NG:-NG]  # the y_upper ghost layer touching the face
    pb = 3e6 * pres.weight[:, 0]
    expected = eq.material.density_from_cold_pressure(jnp.asarray(pb), jnp.asarray(np.asarray(w)[0, :, -1]))
    np.testing.assert_allclose(top[0], expected, rtol=1e-12)
    assert np.all(pb[:2] == 0) and np.all(pb[2:, :3] == 3e6)
    # the corners (ghosts of x and y) extend the weights by their edge values
    assert np.isfinite(p).all()


def _face(cfg, name):
    grid = assemble.build_grid(cfg)
    faces = assemble.build_faces(cfg, grid)
    a, side = "xyz".index(name[0]), ("lower", "upper").index(name[2:])
    return faces[a][side]


def test_sleeper_weights_and_delays():
    c = _loose_case([0.0, 0.0], [2.0, 0.5], [32, 4])
    c["boundary"]["y_upper"] = {"type": "sleepers", "amplitude": 1e5, "duration": 1e-3, "first": 0.5,
                                "spacing": 0.6, "width": 0.25, "number": 3, "speed": 30.0}
    cfg, _ = load_case(c)
    f = _face(cfg, "y_upper")
    assert isinstance(f, B.SleeperLoad) and f.kind == "sleepers"
    x = assemble.build_grid(cfg).centers(0)
    weight, delay = f.weight[:, 0], f.delay[:, 0]
    for n in range(3):
        c_n = 0.5 + 0.6 * n
        covered = assemble.coverage(assemble.build_grid(cfg).edges(0), c_n - 0.125, c_n + 0.125)
        inside = covered > 0
        np.testing.assert_allclose(weight[inside], covered[inside], atol=1e-12)
        np.testing.assert_allclose(delay[inside], 0.6 * n / 30.0, rtol=1e-12)
        assert weight[inside].sum() * 2.0 / 32 == pytest.approx(0.25)  # the whole sleeper width is loaded
    assert np.all(weight[(x < 0.3) | (x > 1.9)] == 0)
    # the pressure under sleeper n at time t is the first sleeper's at t - n spacing/speed
    t = 0.0405
    load = np.asarray(f.load(t))[:, 0]
    k = int(np.argmax(weight * (delay > 0.03)))  # a fully covered cell of the third sleeper
    assert load[k] == pytest.approx(float(Signal(amplitude=1e5, duration=1e-3)(t - 0.04)) * weight[k])


# -- runs: a granular layer on a floor, in a closed box ------------------------------------
G, H, U, L = 9.81, 0.4, 2.0, 0.1  # gravity [m/s2], layer height and speed, box width [m]


def _layer_sim(floor):
    """An elastic granular layer (the grains of shear_band_2d, no dilatancy: threshold_drop = 0 and a
    classical shear modulus, so the normal stress on the floor stays the weight) at rest under gravity
    in a box with a free-slip lid, sliding at U along x; the discrete hydrostatic profile."""
    c = case_dict("shear_band_2d")
    c["material"].update(threshold_drop=0.0, shear_modulus=1.0e6)
    c["grid"] = {"lower": [0.0, 0.0], "upper": [L, H], "cells": [4, 16]}
    c["physics"] = {"gravity": [0.0, -G]}
    c["time"] = {"end": 0.04, "outputs": 8, "cfl": 0.8}
    c["boundary"] = {"x_lower": "periodic", "x_upper": "periodic", "y_lower": floor, "y_upper": "wall"}
    c["initial"] = {"type": "uniform", "state": {"volume_fraction": 0.61}}
    c["output"] = {"exact": False}
    sim = Simulation.from_case(c)
    eq, grid = sim.eq, sim.grid
    mat, dy = eq.material, grid.dx[1]
    rho, above = np.zeros(grid.cells[1]), 0.0
    for j in reversed(range(grid.cells[1])):  # p_j = g (mass above + half the cell's own)
        r = float(mat.critical_density)
        for _ in range(20):
            r = float(mat.density_from_cold_pressure(jnp.asarray(G * (above + 0.5 * r * dy)), jnp.asarray(r)))
        rho[j], above = r, above + r * dy
    w = np.zeros((3,) + grid.cells)
    w[0], w[1] = rho[None, :], U
    q0 = eq.to_conserved(jnp.asarray(eq.complete_primitive(w)))
    sim.initial_state = lambda: q0
    return sim


@pytest.fixture(scope="module")
def layers():
    out = {}
    for mu in (0.0, 0.2, 0.4):  # one compiled loop: the coefficient is a traced leaf
        out[mu] = _layer_sim({"type": "friction", "coefficient": mu}).run()
    out["wall"] = _layer_sim("wall").run()
    out["noslip"] = _layer_sim("noslip").run()
    return out


def _mean_velocity(ds):
    m = ds.density.sum(("x", "y"))
    return ((ds.density * ds.velocity_x).sum(("x", "y")) / m).values


def test_friction_zero_equals_the_wall_in_a_run(layers):
    a, b = layers[0.0], layers["wall"]
    assert a.attrs["steps"] == b.attrs["steps"]
    for k in ("density", "velocity_x", "velocity_y", "stress_xy", "pressure"):
        np.testing.assert_array_equal(a[k].values, b[k].values)
    np.testing.assert_allclose(_mean_velocity(b), U, rtol=1e-12)  # free slip: nothing slows the layer


def test_layer_sliding_on_a_friction_floor_decelerates_at_mu_g(layers):
    """Mean tangential momentum of the layer over 0.04 s of sliding: d<u>/dt = -mu sigma_n / (rho H)
    with sigma_n the weight per unit area (the edge cell's normal stress: 0.97 of it with 16 cells).
    Measured: 0.975 mu g for mu = 0.2 and 0.4 (all limiters; 0.969 first order)."""
    t = layers["wall"].time.values
    decel = {}
    for mu in (0.2, 0.4):
        ds = layers[mu]
        u = _mean_velocity(ds)
        slope, _ = np.polyfit(t, u, 1)
        decel[mu] = -slope
        assert decel[mu] == pytest.approx(mu * G, rel=0.2), (mu, decel[mu] / (mu * G))
        assert np.abs(u - (U - decel[mu] * t)).max() < 0.01 * U * mu  # steady: Coulomb while sliding
        assert ds.velocity_x.isel(time=-1, y=0).min() > 0.5 * U  # the floor cells still slide
        mass = ds.density.sum(("x", "y")).values
        np.testing.assert_allclose(mass, mass[0], rtol=1e-12)  # closed box: mirrored gravity at the floor
    assert decel[0.4] > 1.8 * decel[0.2]


def test_noslip_floor_holds_the_layer(layers):
    """A layer sliding over a noslip floor: the cells next to the floor stop (a shear wave carries the
    no-slip condition up the layer), while on the free-slip wall they keep sliding."""
    ds, free = layers["noslip"], layers["wall"]
    bottom = ds.velocity_x.isel(y=0).mean("x").values
    top = ds.velocity_x.isel(y=-1).mean("x").values
    assert bottom[1] < 0.2 * U and np.abs(bottom[1:]).max() < 0.2 * U
    assert top[1] > 0.9 * U  # not yet reached at the first output
    assert _mean_velocity(ds)[-1] < 0.8 * U
    assert np.abs(free.velocity_x.isel(y=0).values - U).max() < 1e-4 * U
    mass = ds.density.sum(("x", "y")).values
    np.testing.assert_allclose(mass, mass[0], rtol=1e-12)


# -- runs: loads on a loose packing (compaction Euler) ---------------------------------------
ALPHA0 = 0.60001  # just past the contact threshold: p_c = 1.4 kPa


def _loose_case(lower, upper, cells):
    c = case_dict("riemann_1d")
    c["grid"] = {"lower": lower, "upper": upper, "cells": cells}
    c["boundary"] = {"x_lower": "transmissive", "x_upper": "transmissive", "y_lower": "wall", "y_upper": "transmissive"}
    c["initial"] = {"type": "uniform", "state": {"volume_fraction": ALPHA0}}
    c["output"] = {"exact": False, "figures": False, "checkpoints": False}
    return c


def test_region_limited_pressure_loads_only_under_the_region():
    """A 1 MPa half-sine pulse (1 ms) on |x| < 0.125 m of the surface, traction-free elsewhere: 0.22 m
    deep after 0.6 ms, the pressure under the region is 353 kPa, 0.4 m aside 1.2 kPa (the initial 1.4 kPa)."""
    c = _loose_case([-0.5, 0.0], [0.5, 0.5], [16, 8])
    c["boundary"]["y_upper"] = {"type": "pressure", "amplitude": 1e6, "duration": 1e-3, "region": [[-0.125, 0.125]]}
    c["time"] = {"end": 6e-4, "outputs": 1}
    ds = run(c)
    p = ds.pressure.isel(time=-1).sel(y=0.28125, method="nearest")  # 4th cell from the surface
    under = float(p.sel(x=[-0.03125, 0.03125], method="nearest").mean())
    outside = float(p.sel(x=[-0.46875, -0.40625, 0.40625, 0.46875], method="nearest").max())
    assert under > 2e5 and under > 100 * outside, (under, outside)
    top = ds.pressure.isel(time=-1, y=-1)  # the surface cells: loaded only under the region
    assert float(top.sel(x=0.03125, method="nearest")) > 5e5 and float(top.isel(x=0)) < 1e-3 * 5e5


def test_sleeper_loads_arrive_delayed_by_spacing_over_speed(tmp_path):
    """Two sleepers (0.25 m wide, 0.625 m apart, aligned on cells), a half-sine of 1 MPa, 2 ms under
    each as a train passes at 62.5 m/s: sensors just under their centres see the same pulse,
    the second one spacing/speed = 10 ms later (to a time step)."""
    c = _loose_case([0.0, 0.0], [2.0, 0.5], [32, 8])
    spacing, speed = 0.625, 62.5
    c["boundary"]["y_upper"] = {"type": "sleepers", "amplitude": 1e6, "duration": 2e-3, "first": 0.5,
                                "spacing": spacing, "width": 0.25, "number": 2, "speed": speed}
    c["time"] = {"end": 0.015, "outputs": 1}
    # the same cell of each sleeper (its 3rd of 4), and the middle of the gap
    c["output"]["probes"] = [{"name": "s0", "position": [0.52, 0.45]}, {"name": "s1", "position": [1.145, 0.45]},
                             {"name": "gap", "position": [0.8125, 0.45]}]
    ds = run(c, output=tmp_path)
    t = ds.probe_time.values
    p = ds.probe_pressure.values  # (time, probe)
    dt = np.diff(t).max()
    t0, t1 = t[np.argmax(p[:, 0])], t[np.argmax(p[:, 1])]
    assert abs((t1 - t0) - spacing / speed) <= 3 * dt, (t1 - t0, dt)
    assert p[:, 1].max() == pytest.approx(p[:, 0].max(), rel=0.05)
    assert p[:, 0].max() > 5e5 and p[:, 2].max() < 0.3 * p[:, 0].max()  # between the sleepers: much less


# -- bad input: one line, naming the key ----------------------------------------------------
def _granular_2d():
    c = case_dict("shear_band_2d")
    c["grid"] = {"lower": [-1.0, 0.0], "upper": [1.0, 0.5], "cells": [8, 4]}
    c["boundary"] = {"x_lower": "transmissive", "x_upper": "transmissive", "y_lower": "wall", "y_upper": "transmissive"}
    c["initial"] = {"type": "uniform", "state": {"volume_fraction": 0.62}}
    return c


SLEEPERS = {"type": "sleepers", "amplitude": 1e5, "duration": 1e-3, "first": -0.5, "spacing": 0.6, "width": 0.25,
            "number": 2, "speed": 30.0}
BAD = [
    ({"y_lower": {"type": "friction", "coefficient": -0.1}}, "boundary.y_lower.coefficient = -0.1: input should be greater than or equal to 0"),
    ({"y_lower": "friction"}, "boundary.y_lower.coefficient: missing required key"),
    ({"y_lower": "sticky"}, "boundary.y_lower.type = 'sticky': allowed"),
    ({"y_upper": {"type": "pressure", "value": 1e5, "region": [[0.5, -0.5]]}}, "boundary.y_upper.region[0] = [0.5, -0.5]: needs lo < hi"),
    ({"y_upper": {"type": "pressure", "value": 1e5, "region": [[-2.0, 0.5]]}}, "boundary.y_upper.region[0] = [-2.0, 0.5]: must lie in the grid along x, [-1.0, 1.0]"),
    ({"y_upper": {"type": "pressure", "value": 1e5, "region": [[-0.5, 0.5], [0.0, 1.0]]}}, "boundary.y_upper.region = [[-0.5, 0.5], [0.0, 1.0]]: needs 1 interval(s) [lo, hi], one per transverse axis (x)"),
    ({"x_lower": {"type": "velocity", "value": 1.0, "region": [[0.1, 0.2, 0.3]]}}, "boundary.x_lower.region[0] = [0.1, 0.2, 0.3]: list should have at most 2 items"),
    ({"x_lower": {"type": "velocity", "value": 1.0, "region": [[0.1, 0.7]]}}, "boundary.x_lower.region[0] = [0.1, 0.7]: must lie in the grid along y, [0.0, 0.5]"),
    ({"y_upper": {**SLEEPERS, "width": 0.7}}, "boundary.y_upper.width = 0.7: must be < spacing = 0.6"),
    ({"y_upper": {**SLEEPERS, "spacing": 0.0}}, "boundary.y_upper.spacing = 0.0: input should be greater than 0"),
    ({"y_upper": {**SLEEPERS, "number": 0}}, "boundary.y_upper.number = 0: input should be greater than or equal to 1"),
    ({"y_upper": {**SLEEPERS, "speed": -30.0}}, "boundary.y_upper.speed = -30.0: input should be greater than 0"),
    ({"y_upper": {**SLEEPERS, "number": 4}}, "boundary.y_upper.first = -0.5: the sleepers (number = 4, spacing = 0.6, width = 0.25) span [-0.625, 1.425] along x: must lie in the grid, [-1.0, 1.0]"),
    ({"y_upper": {**SLEEPERS, "axis": "y"}}, "boundary.y_upper.axis = 'y': must be a grid axis other than the face's own axis 'y'"),
    ({"y_upper": {**SLEEPERS, "axis": "z"}}, "boundary.y_upper.axis = 'z': the grid has 2 axes"),
    ({"y_upper": {**SLEEPERS, "extent": [0.0, 0.1]}}, "boundary.y_upper.extent = [0.0, 0.1]: only in 3D"),
    ({"y_upper": {k: v for k, v in SLEEPERS.items() if k != "first"}}, "boundary.y_upper.first: missing required key"),
    ({"y_upper": {**SLEEPERS, "colour": 1}}, "boundary.y_upper.colour: unknown key"),
]


@pytest.mark.parametrize("faces,expected", BAD)
def test_bad_faces_one_line_case_errors(faces, expected):
    c = _granular_2d()
    c["boundary"].update(faces)
    with pytest.raises(CaseError) as err:
        load_case(c)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(expected), msg


def test_3d_sleepers_extent_and_regions_validate():
    c = _granular_2d()
    c["grid"] = {"lower": [-1.0, 0.0, -1.0], "upper": [1.0, 0.5, 1.0], "cells": [8, 4, 4]}
    c["boundary"].update(z_lower="transmissive", z_upper="transmissive")
    c["boundary"]["y_upper"] = {**SLEEPERS, "extent": [-0.75, 0.75]}
    c["boundary"]["x_lower"] = {"type": "velocity", "value": 1.0, "region": [[0.0, 0.25], [-0.5, 0.5]]}
    cfg, _ = load_case(c)
    f = _face(cfg, "y_upper")
    assert f.weight.shape == (8, 1, 4)
    np.testing.assert_allclose(f.weight[2, 0] / f.weight[2, 0, 1], [0.5, 1.0, 1.0, 0.5])  # extent: outer cells half
    c["boundary"]["y_upper"] = {**SLEEPERS, "extent": [-0.75, 1.5]}
    with pytest.raises(CaseError, match=r"^boundary.y_upper.extent = \[-0.75, 1.5\]: must lie in the grid along z"):
        load_case(c)
    c["boundary"]["y_upper"] = "noslip"
    c["boundary"]["x_lower"] = {"type": "velocity", "value": 1.0, "region": [[0.0, 0.25]]}
    with pytest.raises(CaseError, match=r"^boundary.x_lower.region = .*: needs 2 interval\(s\) .*\(y, z\)$"):
        load_case(c)
