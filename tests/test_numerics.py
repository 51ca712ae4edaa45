"""Schemes: flux consistency, limiters, conservation, boundaries, gravity, exact output times."""
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import case_dict
from hertzflow.equations.compaction_euler import CompactionEuler
from hertzflow.materials import HertzMaterial, IdealGas
from hertzflow.numerics.fluxes import FLUXES
from hertzflow.numerics.reconstruction import LIMITERS
from hertzflow.simulation import Simulation, run

HERTZ = HertzMaterial.from_grains(2700.0, 0.05, 5e10, 0.25, 0.6, gruneisen=0.5)


def _states(eq, n=64, seed=0):
    r = np.random.default_rng(seed)
    rho = 2700.0 * r.uniform(0.55, 0.7, n)
    w = [rho] + [r.normal(0, 20, n) for _ in range(eq.dim)]
    if eq.full:
        w.append(r.uniform(1e3, 1e6, n))  # thermal pressure p - p_c
    return eq.to_conserved(jnp.asarray(np.stack(w)))


@pytest.mark.parametrize("energy", ["barotropic", "full"])
@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("name", sorted(set(FLUXES) - {"acoustic"}))  # acoustic: granular only (test_hyperelastic)
def test_flux_consistency(name, dim, energy):
    eq = CompactionEuler(material=HERTZ, gravity=(0.0,) * dim, dim=dim, energy=energy)
    q = _states(eq)
    for axis in range(dim):
        np.testing.assert_allclose(FLUXES[name](eq, q, q, axis), eq.flux(q, axis), rtol=1e-12, atol=1e-6)


def test_primitive_round_trip():
    for eq in (
        CompactionEuler(material=HERTZ, gravity=(0.0, 0.0), dim=2, energy="full"),
        CompactionEuler(material=IdealGas(gamma=1.4), gravity=(0.0,), dim=1, energy="full"),
    ):
        q = _states(eq) if eq.material is HERTZ else jnp.asarray([[1.0, 0.5], [0.2, -0.1], [2.5, 1.0]])
        np.testing.assert_allclose(eq.to_conserved(eq.to_primitive(q)), q, rtol=1e-12)


@pytest.mark.parametrize("name", sorted(LIMITERS))
def test_limiters_tvd_region(name):
    lim = LIMITERS[name]
    a = jnp.linspace(-2, 2, 81)[:, None]
    b = jnp.linspace(-2, 2, 81)[None, :]
    s = np.asarray(lim(a, b))
    A, B = np.broadcast_arrays(np.asarray(a), np.asarray(b))
    assert np.all(s[A * B <= 0] == 0)  # extrema: no slope
    same = A * B > 0
    assert np.all(np.sign(s[same]) == np.sign(A[same]))
    assert np.all(np.abs(s[same]) <= 2 * np.minimum(np.abs(A[same]), np.abs(B[same])) + 1e-15)
    np.testing.assert_allclose(lim(jnp.asarray(0.3), jnp.asarray(0.3)), 0.3)  # linear data exact


def _conservation_case(bc, energy, reconstruction="muscl-hancock", flux="rusanov"):
    c = case_dict("riemann_1d")
    c["material"]["energy"] = energy
    if energy == "full":
        c["material"]["gruneisen"] = 0.6
    c["grid"]["cells"] = [200]
    c["time"].update(end=0.02, outputs=2)
    c["boundary"] = {"x_lower": bc, "x_upper": bc}
    c["numerics"].update(reconstruction=reconstruction, flux=flux)
    c["initial"]["left"]["velocity"] = 5.0
    return c


@pytest.mark.parametrize("energy", ["barotropic", "full"])
@pytest.mark.parametrize("bc", ["periodic", "wall"])
def test_conservation_to_round_off(bc, energy):
    ds = run(_conservation_case(bc, energy))
    dx = 30.0 / 200
    mass = ds.density.sum("x").values * dx
    np.testing.assert_allclose(mass, mass[0], rtol=1e-13)
    if bc == "periodic":
        mom = (ds.density * ds.velocity).sum("x").values * dx
        scale = float((ds.density * np.abs(ds.velocity)).sum("x")[0]) * dx
        np.testing.assert_allclose(mom, mom[0], atol=1e-12 * scale)
    if energy == "full":
        E = (ds.density * (ds.internal_energy + 0.5 * ds.velocity**2)).sum("x").values * dx
        np.testing.assert_allclose(E, E[0], rtol=1e-12)


def test_output_times_are_landed_exactly():
    sim = Simulation.from_case(_conservation_case("periodic", "barotropic"), ["time.outputs=7", "time.end=0.0123"])
    ds = sim.run()
    np.testing.assert_array_equal(ds.time.values, [0.0123 * i / 7 for i in range(8)])


def test_piston_drives_the_exact_shock():
    """A piston at 5 m/s into grains at alpha = 0.61: plateau velocity = 5 m/s, RH shock speed."""
    from hertzflow.analysis.chain_measure import continuum_piston_shock_speed

    c = case_dict("riemann_1d")
    c["grid"].update(lower=[0.0], upper=[20.0], cells=[800])
    c["time"].update(end=0.005, outputs=2)
    c["boundary"] = {"x_lower": {"type": "velocity", "value": 5.0}, "x_upper": "transmissive"}
    c["initial"] = {"type": "uniform", "state": {"volume_fraction": 0.61}}
    ds = run(c)
    u = ds.velocity.isel(time=-1).values
    x = ds.x.values
    m = HERTZ
    s = continuum_piston_shock_speed(m.k, m.critical_density, 2700 * 0.61, 5.0)
    assert np.median(u[x < 0.5 * s * 0.005]) == pytest.approx(5.0, rel=2e-3)
    front = x[np.argmin(np.abs(u - 2.5))]
    assert front == pytest.approx(s * 0.005, abs=3 * 20.0 / 800)


def test_imposed_pressure_holds_the_face_pressure():
    """A pressure step p_b on loose-then-compacted grains: the face region reaches p_b."""
    c = case_dict("riemann_1d")
    c["grid"].update(lower=[0.0], upper=[20.0], cells=[400])
    c["time"].update(end=0.004, outputs=2)
    pb = 2.0e6
    c["boundary"] = {"x_lower": {"type": "pressure", "value": pb}, "x_upper": "transmissive"}
    c["initial"] = {"type": "uniform", "state": {"volume_fraction": 0.605}}
    ds = run(c)
    p = ds.pressure.isel(time=-1).values
    assert np.median(p[5:40]) == pytest.approx(pb, rel=1e-2)


def test_pulse_signal_shapes():
    from hertzflow.numerics.signals import Signal

    s = Signal(value=1.0, amplitude=2.0, start=0.1, duration=0.2, period=0.5, count=2, shape="half-sine")
    t = jnp.asarray([0.0, 0.2, 0.35, 0.7, 1.2, 1.7])
    np.testing.assert_allclose(s(t), [1.0, 3.0, 1.0, 3.0, 1.0, 1.0], atol=1e-12)


@pytest.mark.parametrize("energy", ["barotropic", "full"])
def test_gravity_source_free_fall(energy):
    """Uniform grains, periodic, gravity g: every cell accelerates as u = g t exactly."""
    c = _conservation_case("periodic", energy)
    c["initial"] = {"type": "uniform", "state": {"volume_fraction": 0.61, "velocity": 0.0}}
    c["physics"] = {"gravity": [-9.81]}
    ds = run(c)
    t = ds.time.values[-1]
    np.testing.assert_allclose(ds.velocity.isel(time=-1).values, -9.81 * t, rtol=1e-10)
    if energy == "full":
        np.testing.assert_allclose(ds.internal_energy.isel(time=-1), ds.internal_energy.isel(time=0), rtol=1e-9)


@pytest.mark.parametrize("axis", ["x", "y"])
def test_2d_grid_reproduces_the_1d_solution(axis):
    """The same code path in 2D: a Riemann problem along x (or y), uniform across.

    Every row equals every other to round-off (1e-14), nothing moves across, and the
    rows match the 1D solution to a small fraction of its own error against
    the exact one (the unsplit CFL step is shorter in 2D: cfl / (s_x/dx + s_y/dy)).
    """
    from hertzflow.exact import riemann_hertz

    c = case_dict("riemann_1d")
    c["grid"]["cells"] = [200]
    c["time"].update(end=0.005, outputs=1)
    ds1 = run(c)
    c2 = case_dict("riemann_1d")
    n_across = 4
    if axis == "x":
        c2["grid"] = {"lower": [-20.0, 0.0], "upper": [10.0, 0.6], "cells": [200, n_across]}
        c2["boundary"] = {"x_lower": "transmissive", "x_upper": "transmissive", "y_lower": "periodic", "y_upper": "periodic"}
    else:
        c2["grid"] = {"lower": [0.0, -20.0], "upper": [0.6, 10.0], "cells": [n_across, 200]}
        c2["boundary"] = {"x_lower": "wall", "x_upper": "wall", "y_lower": "transmissive", "y_upper": "transmissive"}
        c2["initial"]["axis"] = "y"
    c2["time"].update(end=0.005, outputs=1)
    ds2 = run(c2)
    rho1 = ds1.density.isel(time=-1).values
    rho2 = ds2.density.isel(time=-1).values
    along = rho2 if axis == "x" else rho2.T
    for j in range(1, n_across):
        np.testing.assert_allclose(along[:, j], along[:, 0], rtol=1e-14)  # ulp: SIMD lanes
    across = ds2["velocity_y" if axis == "x" else "velocity_x"].isel(time=-1).values
    assert np.max(np.abs(across)) < 1e-11  # m/s, against u* = 13 m/s: round-off of the ulp above
    m = HERTZ
    x = ds1.x.values
    exact = riemann_hertz.solve(m.k, m.critical_density, (2700 * 0.61, 0.0), (2700 * 0.59, 0.0)).sample(x, 0.005)[0]
    err1 = np.mean(np.abs(rho1 - exact))
    err2 = np.mean(np.abs(along[:, 0] - exact))
    assert err2 < 1.3 * err1
    assert np.mean(np.abs(along[:, 0] - rho1)) < 0.3 * err1


@pytest.mark.parametrize("energy", ["barotropic", "full"])
def test_2d_conservation_periodic_and_walls(energy):
    """2D: a diagonal Riemann problem with oblique velocity; mass (walls and periodic),
    momentum (periodic) and energy (full) to round-off."""
    c = case_dict("riemann_1d")
    c["material"]["energy"] = energy
    if energy == "full":
        c["material"]["gruneisen"] = 0.6
    c["grid"] = {"lower": [-5.0, -5.0], "upper": [5.0, 5.0], "cells": [24, 24]}
    c["time"].update(end=0.004, outputs=2)
    c["initial"]["left"]["velocity"] = [4.0, -3.0]
    for bc in ("periodic", "wall"):
        c["boundary"] = {f: bc for f in ("x_lower", "x_upper", "y_lower", "y_upper")}
        ds = run(c)
        mass = ds.density.sum(("x", "y")).values
        np.testing.assert_allclose(mass, mass[0], rtol=1e-13)
        if bc == "periodic":
            for a in "xy":
                mom = (ds.density * ds[f"velocity_{a}"]).sum(("x", "y")).values
                scale = float((ds.density * np.abs(ds[f"velocity_{a}"])).sum(("x", "y"))[0])
                np.testing.assert_allclose(mom, mom[0], atol=1e-12 * scale)
        if energy == "full":
            E = (ds.density * (ds.internal_energy + 0.5 * (ds.velocity_x**2 + ds.velocity_y**2))).sum(("x", "y")).values
            np.testing.assert_allclose(E, E[0], rtol=1e-12)


def test_walls_hold_mass_under_gravity():
    """Ghost cells of a wall feel mirrored gravity in the predictor: no mass crosses the
    floor (without the mirroring, rho g dt/2 per step leaked: 2.5e-2 of the mass in a
    falling-grains run)."""
    c = case_dict("riemann_1d")
    c["grid"] = {"lower": [0.0], "upper": [2.0], "cells": [100]}
    c["time"].update(end=0.01, outputs=2)
    c["physics"] = {"gravity": [-9.81]}
    c["boundary"] = {"x_lower": "wall", "x_upper": "wall"}
    c["initial"] = {"type": "uniform", "state": {"volume_fraction": 0.61}}
    ds = run(c)
    mass = ds.density.sum("x").values
    np.testing.assert_allclose(mass, mass[0], rtol=1e-13)
    # a compacted layer starting uniform settles: velocities stay small against sqrt(g H)
    assert float(np.abs(ds.velocity).max()) < 0.1 * np.sqrt(9.81 * 2.0)


def test_3d_conservation_periodic():
    c = case_dict("riemann_1d")
    c["grid"] = {"lower": [-5.0, -5.0, -5.0], "upper": [5.0, 5.0, 5.0], "cells": [10, 10, 10]}
    c["time"].update(end=0.003, outputs=1)
    c["initial"]["left"]["velocity"] = [4.0, -3.0, 2.0]
    c["boundary"] = {f"{a}_{s}": "periodic" for a in "xyz" for s in ("lower", "upper")}
    ds = run(c)
    dims = ("x", "y", "z")
    mass = ds.density.sum(dims).values
    np.testing.assert_allclose(mass, mass[0], rtol=1e-13)
    for a in "xyz":
        mom = (ds.density * ds[f"velocity_{a}"]).sum(dims).values
        scale = float((ds.density * np.abs(ds[f"velocity_{a}"])).sum(dims)[0])
        np.testing.assert_allclose(mom, mom[0], atol=1e-12 * scale)


@pytest.mark.parametrize("base, over", [
    ("riemann_1d", ["grid.cells=[69]"]),  # 1D: a row is one cell
    ("sod", ["grid.lower=[0.0, 0.0]", "grid.upper=[1.0, 1.0]", "grid.cells=[69, 4]"]),
    # granular at rest, gravity along y, sleeper faces (a slow test: 40 s of CI's 2 cores, 2026-12-25; the granular
    # model's strips stay in CI with the shear band)
    pytest.param("ballast_track_2d", ["grid.cells=[69, 8]"], marks=pytest.mark.slow),
    # granular in motion, its distortion seeded with grid-scale noise that the curl cleaning acts on
    ("shear_band_2d", ["grid.cells=[69, 6]", "numerics.curl_cleaning=0.25"]),
    ("riemann_1d", ["grid.lower=[-20.0, 0.0, 0.0]", "grid.upper=[10.0, 10.0, 10.0]", "grid.cells=[69, 4, 4]",
                    "initial.right.volume_fraction=0.605"]),
])
def test_strips_give_the_one_pass_result(base, over):
    """``numerics.strip_cells``: the step computed strip by strip along x gives the one-pass state to
    round-off: two strips, each two sub-strips of 16 rows side by side (``strip_parts``, ``jax.vmap``), and
    a remainder of 5 rows in one piece (with
    ``numerics.curl_cleaning``, whose corner curls reach across the strip edges, on a distortion with
    noise of 1e-3)."""
    import dataclasses

    from hertzflow.cases import EXAMPLES
    from hertzflow.numerics.loop import advance
    from hertzflow.numerics.step import strip_rows

    out, speed = [], 0.0
    for cells, parts in ((0, 1), (1, 2)):
        sim = Simulation.from_case(EXAMPLES / f"{base}.toml", over + [f"numerics.strip_cells={cells}"])
        scheme = dataclasses.replace(sim.scheme, strip_parts=parts)
        q0 = sim.initial_state()
        if sim.scheme.curl_on:
            noise = 1e-3 * np.random.default_rng(5).standard_normal(q0[1 + sim.eq.dim:].shape)
            q0 = q0.at[1 + sim.eq.dim:].add(noise)
        assert strip_rows(scheme, q0.shape[1:]) == 16 * parts * cells
        dx = tuple(jnp.asarray(v, sim.dtype) for v in sim.grid.dx)
        speed = max(float(jnp.max(sim.eq.max_speed(q0, a))) for a in range(sim.eq.dim))
        res = advance(scheme, sim.eq, sim.faces, q0, 0.0, 1e3, 12, dx, 0.0)
        assert int(res["steps"]) == 12
        out.append(np.asarray(res["q"]))
    scale = np.max(np.abs(out[0]), axis=tuple(range(1, out[0].ndim)))
    dim = out[0].ndim - 1
    scale[1:1 + dim] = scale[0] * speed  # momentum: rho c (a component, or a layer at rest, is round-off)
    if sim.eq.nvar > 2 + dim:  # the distortion A (an off-diagonal entry may be round-off): scale |A|
        scale[1 + dim:] = np.max(scale[1 + dim:])
    err = np.max(np.abs(out[1] - out[0]), axis=tuple(range(1, out[0].ndim))) / scale
    assert np.all(err < 1e-13), err
    assert not np.array_equal(out[0], np.asarray(q0))  # the state moved


def test_strips_are_on_by_default_where_they_were_measured_to_pay():
    """The compaction equations strip by default in 1D and 2D, a sub-strip per CPU thread; 3D and the
    granular model keep one pass (slower in strips, docs/performance.md); a value the case sets is kept."""
    from hertzflow.assemble import cpu_threads
    from hertzflow.cases import EXAMPLES
    from hertzflow.numerics.step import strip_rows

    def rows(base, over):
        sim = Simulation.from_case(EXAMPLES / f"{base}.toml", over)
        return strip_rows(sim.scheme, tuple(sim.grid.cells))

    p = cpu_threads()  # a sub-strip per CPU thread for the compaction equations in 1D and 2D
    assert rows("riemann_1d", ["grid.cells=[1000000]"]) == 32768 * p
    assert rows("riemann_1d", ["grid.cells=[1000000]", 'numerics.precision="float32"']) == 32768 * p
    assert rows("riemann_1d", ["grid.cells=[1000]"]) == 0  # fewer cells than two strips: one pass
    assert rows("sod", ["grid.lower=[0.0, 0.0]", "grid.upper=[1.0, 1.0]", "grid.cells=[1024, 512]"]) == 32 * p
    assert rows("riemann_1d", ["grid.lower=[-20.0, 0.0]", "grid.upper=[10.0, 10.0]", "grid.cells=[1024, 512]"]) == 32 * p
    assert rows("riemann_1d", ["grid.lower=[-20.0, 0.0, 0.0]", "grid.upper=[10.0, 10.0, 10.0]",
                               "grid.cells=[64, 64, 64]"]) == 0
    assert rows("riemann_1d", ["grid.lower=[-20.0, 0.0, 0.0]", "grid.upper=[10.0, 10.0, 10.0]",
                               "grid.cells=[64, 64, 64]", "numerics.strip_cells=32768"]) == 16
    assert rows("shear_band_2d", ["grid.cells=[512, 512]"]) == 0
    assert rows("shear_band_2d", ["grid.cells=[512, 512]", "numerics.strip_cells=32768"]) == 64


def test_runs_that_differ_in_scheme_floats_share_one_compiled_loop():
    """``Scheme``'s float parameters are traced: two runs that differ only in ``time.cfl`` and
    ``numerics.vacuum_fraction`` compile the time loop once, and each uses its own values; the
    on/off flags follow the values (zero turns a part off)."""
    import dataclasses

    from hertzflow.cases import EXAMPLES
    from hertzflow.numerics.loop import advance
    from hertzflow.numerics.step import Scheme

    out, sizes = [], []
    for over in (["time.cfl=0.8", "numerics.vacuum_fraction=1e-8"], ["time.cfl=0.4", "numerics.vacuum_fraction=2e-8"]):
        sim = Simulation.from_case(EXAMPLES / "riemann_1d.toml", over + ["grid.cells=[64]"])
        dx = tuple(jnp.asarray(v, sim.dtype) for v in sim.grid.dx)
        res = advance(sim.scheme, sim.eq, sim.faces, sim.initial_state(), 0.0, 1e3, 1, dx, 0.0)
        out.append(float(res["t"]))
        sizes.append(advance._cache_size())
    assert sizes[1] == sizes[0], "the second run recompiled the loop"
    assert out[1] == pytest.approx(out[0] / 2, rel=1e-12)  # one step at half the CFL number: half the time
    s = Scheme(loose_friction=0.5, vacuum_fraction=1e-8, damping_time=0.0)
    assert s.friction_on and s.vacuum_on and not s.damping_on and not s.ramp_on
    assert not dataclasses.replace(s, loose_friction=0.0).friction_on
