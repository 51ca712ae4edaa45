"""Well-balanced gravity (numerics.well_balanced) and the vacuum treatment (numerics.vacuum_fraction).

The issue's criterion: a compacted horizontal layer under gravity, started at
its equilibrium, stays at rest -- the largest velocity after 1 s is below
1e-6 m/s -- and the vacuum treatment adds less than 1e-6 of the mass.
"""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import hertzflow
from hertzflow.materials import HertzMaterial, thermo
from hertzflow.numerics import well_balanced as WB

BALLAST = dict(grain_density=2700.0, grain_diameter=0.05, young_modulus=5.0e10, poisson_ratio=0.25,
               critical_volume_fraction=0.6)


def layer_case(model="hertz", dim=1, cells=40, wb=True, end=1.0):
    mat = dict(model=model, **BALLAST)
    if model == "granular":
        mat.update(threshold_drop=0.04, shear_scale=0.1)
    up = "xy"[dim - 1]
    boundary = {f"{up}_lower": "wall", f"{up}_upper": "wall"}
    if dim == 2:
        boundary.update(x_lower="periodic", x_upper="periodic")
    return dict(
        name="layer", material=mat,
        grid=dict(lower=[0.0] * dim, upper=([0.1] if dim == 2 else []) + [0.5], cells=([4] if dim == 2 else []) + [cells]),
        time=dict(end=end, outputs=1), physics=dict(gravity=[0.0] * (dim - 1) + [-9.81]),
        numerics=dict(well_balanced=wb, vacuum_fraction=1e-8), boundary=boundary,
        # surface at 0.4 m: on a cell face for 20 and 40 cells over 0.5 m
        initial=dict(type="body", shape="layer", height=0.4), output=dict(exact=False),
    )


def grain_speed(ds):
    """Largest speed over the grains (volume fraction above alpha_c / 2) in the last snapshot."""
    last = ds.isel(time=-1)
    grains = last["volume_fraction"].values > 0.3
    speed = np.sqrt(sum(last[k].values ** 2 for k in ds.data_vars if k.startswith("velocity") and not k.endswith("exact")))
    return float(speed[grains].max())


@pytest.fixture(scope="module")
def layer_1d():
    return hertzflow.run(layer_case())


def test_layer_at_rest_1d(layer_1d):
    ds = layer_1d
    assert ds.attrs["status"] == "completed"
    # measured 3.8e-12 m/s after 1 s (35700 steps): round-off
    assert grain_speed(ds) < 1e-6
    assert abs(ds.attrs["vacuum_mass_added_relative"]) < 1e-6
    a0, a1 = ds["volume_fraction"].isel(time=0).values, ds["volume_fraction"].isel(time=-1).values
    assert np.max(np.abs(a1 - a0)) < 1e-12


def test_layer_moves_without_well_balancing():
    """The same layer with the standard scheme: a spurious current (measured 0.415 m/s after 1 s)."""
    ds = hertzflow.run(layer_case(wb=False, end=0.2))
    assert grain_speed(ds) > 1e-2


def test_layer_at_rest_2d_granular():
    """The hyperelastic granular model (isotropic distortion), periodic across, walls below and above."""
    ds = hertzflow.run(layer_case("granular", dim=2, cells=20))
    assert ds.attrs["status"] == "completed"
    assert grain_speed(ds) < 1e-6  # measured 4.1e-12 m/s (8 x 40 cells)
    assert abs(ds.attrs["vacuum_mass_added_relative"]) < 1e-6
    assert float(ds["non_hyperbolic"].isel(time=-1).max()) == 0.0


@pytest.mark.parametrize("wb", [True, False])
def test_layer_at_rest_2d_granular_first_order_acoustic(wb):
    """``reconstruction = 'godunov'`` with the acoustic flux: the hydrostatic jump between cell centres,
    ``-rho g dx``, is a stationary wave of the flux (numerics.well_balanced), and the layer stays at rest
    (4 x 10 cells: measured 5e-9 m/s after 1 s).  Without it the grains do not move either, but every
    cell keeps the velocity ``-g dx / (2 c)`` whose impedance term cancels the hydrostatic jump in the face
    velocity ``u*`` (measured -7e-4 m/s, ``c`` = 355 m/s, within 2.8 % at 0.3 s): a velocity that moves no
    grain, which the kinetic energy of a deposit never loses (docs/piles.md)."""
    case = layer_case("granular", dim=2, cells=10, end=1.0 if wb else 0.3)
    case["numerics"].update(reconstruction="godunov", flux="acoustic", well_balanced=wb)
    ds = hertzflow.run(case)
    assert ds.attrs["status"] == "completed"
    a0, a1 = ds["volume_fraction"].isel(time=0).values, ds["volume_fraction"].isel(time=-1).values
    if wb:
        assert grain_speed(ds) < 1e-6
        assert np.max(np.abs(a1 - a0)) < 1e-9
    else:
        last = ds.isel(time=-1, x=0, y=slice(1, 6))  # the bulk, away from the walls
        v, c = last.velocity_y.values, last.sound_speed.values
        np.testing.assert_allclose(v, -9.81 * float(ds.y[1] - ds.y[0]) / (2 * c), rtol=0.05)
        assert np.max(np.abs(a1 - a0)) < 1e-4  # measured 1.0e-5: the grains hardly move
    assert abs(ds.attrs["vacuum_mass_added_relative"]) < 1e-6


def test_enthalpy_inverse_and_derivative():
    m = HertzMaterial.from_grains(**BALLAST)
    rho_c = m.critical_density
    rho = rho_c / (1.0 - jnp.asarray([1e-9, 1e-6, 1e-4, 1e-2, 0.1, 0.3]))
    h = m.enthalpy(rho)
    back = m.density_from_enthalpy(h)
    d, d_back = 1 - rho_c / rho, 1 - rho_c / back
    np.testing.assert_allclose(np.asarray(d_back), np.asarray(d), rtol=1e-9)
    # dh/drho = c^2/rho (dh = dp/rho), against the autodiff stiffness of the energy
    dh = jax.vmap(jax.grad(lambda r: m.enthalpy(r)))(rho)
    _, c2 = thermo.cold_pressure_and_stiffness(m, rho)
    np.testing.assert_allclose(np.asarray(dh), np.asarray(c2 / rho), rtol=1e-9)
    # h = e_c + p_c / rho
    np.testing.assert_allclose(np.asarray(h), np.asarray(thermo.cold_energy(m, rho) + thermo.cold_pressure(m, rho) / rho),
                               rtol=1e-9)
    # out of contact: strictly below rho_c (no sound speed)
    loose = m.density_from_enthalpy(jnp.asarray([0.0, -1.0]))
    assert np.all(np.asarray(loose) < rho_c)
    assert np.all(np.asarray(thermo.cold_pressure_and_stiffness(m, loose)[1]) == 0.0)


def test_source_is_gravity_to_second_order():
    """S = (p(h0+) - p(h0-))/dx = rho g + O(dx^2) in a compacted cell; exactly rho g out of contact."""
    from hertzflow.equations.compaction_euler import CompactionEuler

    # soft grains, so that g dx / c^2 is large enough for the truncation error to show above round-off
    m = HertzMaterial(grain_density=2700.0, critical_volume_fraction=0.6, k=50.0)
    eq = CompactionEuler(material=m, gravity=(-9.81,), dim=1, gravity_on=True)
    rho = jnp.asarray([m.critical_density * 1.01])
    errs = []
    for dx in (0.04, 0.02, 0.01):
        phi = (jnp.asarray(0.5 * 9.81 * dx), jnp.asarray(-0.5 * 9.81 * dx), jnp.asarray(9.81 * dx))
        s = WB.momentum_source(eq, rho, phi, dx)
        errs.append(abs(float(s[0]) / (float(rho[0]) * -9.81) - 1.0))
    order = np.log2(errs[0] / errs[1]), np.log2(errs[1] / errs[2])
    assert min(order) > 1.9, (errs, order)
    loose = jnp.asarray([m.critical_density * 0.5])
    phi = (jnp.asarray(0.5 * 9.81 * 0.01), jnp.asarray(-0.5 * 9.81 * 0.01), jnp.asarray(9.81 * 0.01))
    assert float(WB.momentum_source(eq, loose, phi, 0.01)[0]) == pytest.approx(float(loose[0]) * -9.81, rel=1e-15)


def test_gravity_ramp_values():
    from hertzflow.equations.compaction_euler import CompactionEuler
    from hertzflow.numerics.step import ramped_gravity

    m = HertzMaterial(grain_density=2700.0, critical_volume_fraction=0.6, k=50.0)
    eq = CompactionEuler(material=m, gravity=(-9.81,), dim=1, gravity_on=True)
    for t, f in ((0.0, 0.0), (0.05, 0.5), (0.1, 1.0), (0.3, 1.0), (0.025, np.sin(np.pi / 8) ** 2)):
        assert float(ramped_gravity(eq, jnp.asarray(t), 0.1).gravity[0]) == pytest.approx(-9.81 * f, rel=1e-14, abs=1e-300)


def ramp_column_case(end, **relaxation):
    """The granular layer built stress-free (uniform, at the contact threshold; soft grains, E = 5e7 Pa,
    acoustic flux, loose support and ``relaxation``) under gravity ramped up over 0.3 s, with a drag until
    0.5 s, run to ``end``."""
    case = layer_case("granular", dim=2, cells=20, end=end)
    case["material"]["young_modulus"] = 5.0e7
    case["initial"].update(profile="uniform", volume_fraction=0.6)
    case["preparation"] = dict(gravity_ramp=0.3, damping_time=0.02, until=0.5)
    case["relaxation"] = dict(loose_support=True, **relaxation)
    case["numerics"]["flux"] = "acoustic"
    return case


def test_gravity_ramp_loads_a_stress_free_layer_into_the_equilibrium_of_full_gravity():
    """``preparation.gravity_ramp``: a granular layer built stress-free (uniform, at the contact
    threshold; soft grains, E = 5e7 Pa, acoustic flux, loose support) under a gravity ramped up over
    0.3 s, with a drag until 0.5 s, is at 0.6 s a static equilibrium of the full gravity in its bulk:
    ``d sigma_yy/dy = rho |g|`` between neighbours in contact below the two top cells (measured within
    1.8e-3), grains there at rest (measured 2e-4 m/s), mass conserved.  The top cells are not: the
    stress-free start has no stiffness, so the first compaction leaves a partly filled surface cell out
    of contact (measured -3e-3 m/s; docs/piles.md)."""
    ds = hertzflow.run(ramp_column_case(0.6))
    assert ds.attrs["status"] == "completed"
    last = ds.isel(time=-1, x=0)
    rho, s, a = last.density.values, last.stress_yy.values, last.volume_fraction.values
    dy = float(ds.y[1] - ds.y[0])
    contact = np.flatnonzero(a > 0.6)
    bulk = contact[:-2]
    assert len(bulk) >= 12 and np.all(np.diff(contact) == 1)
    i = bulk[:-1]
    balance = (s[i + 1] - s[i]) / dy / (9.81 * 0.5 * (rho[i] + rho[i + 1]))
    assert np.max(np.abs(balance - 1.0)) < 5e-3, balance
    assert np.max(np.abs(last.velocity_y.values[bulk])) < 1e-3
    assert abs(ds.attrs["vacuum_mass_added_relative"]) < 1e-6
    assert float(rho.sum() * dy) == pytest.approx(0.4 * 0.6 * 2700.0, rel=1e-6)  # the stress-free layer's mass


def test_curl_cleaning_leaves_a_column_loaded_by_the_gravity_ramp_as_it_is():
    """``numerics.curl_cleaning`` acts on the grains in contact and on the loose ones each among
    themselves, not across the free surface, where ``A`` jumps to that of the vacuum above.  The column
    of the gravity-ramp test (compatible: ``A = diag(s, s_y(y))``), with yield relaxation, cleaned at
    ``s = 0.25`` and run to 1.5 s, keeps its uniaxial state: stress ratio ``q/p`` 0.02-0.06 below the
    surface, within 0.002 of the run without cleaning.  Cleaning across the surface (where the yield
    relaxation of the dilute cells above, whose distortion means nothing, makes ``A`` jump) gave
    0.16-0.22 and a column stretched by 1.5 % (in the pile case: 0.5, the friction peak,
    docs/piles.md)."""
    case = ramp_column_case(1.5, model="yield")
    case["numerics"]["curl_cleaning"] = 0.25
    ds = hertzflow.run(case)
    assert ds.attrs["status"] == "completed"
    last = ds.isel(time=-1, x=0)
    bulk = np.flatnonzero(last.volume_fraction.values > 0.6)[2:-3]
    sxx, syy, sxy = (last[f"stress_{c}"].values[bulk] for c in ("xx", "yy", "xy"))
    ratio = np.sqrt(((sxx - syy) / 2) ** 2 + sxy ** 2) / (-(sxx + syy) / 2)
    assert len(bulk) >= 10 and np.all(ratio < 0.1), ratio
    stretch = last.distortion_yy.values[bulk] / last.distortion_xx.values[bulk]
    assert np.all(np.abs(stretch - 1.0) < 0.01), stretch
