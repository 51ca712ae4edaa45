"""Plastic dilatancy of the yield relaxation (``relaxation.dilatancy_angle``): the elastic density
``rho_e = rho J_p``, its stress, its transport with the mass, the dilation law and its dissipation."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import case_dict
from hertzflow.equations.hyperelastic import Hyperelastic
from hertzflow.io.config import CaseError, load_case
from hertzflow.materials.granular import GranularMaterial, shear_strain_squared
from hertzflow.simulation import Simulation

MAT = GranularMaterial.from_grains(2700.0, 0.05, 5.0e7, 0.25, 0.6, threshold_drop=0.045, shear_scale=0.1)
SINE, ZMAX = float(np.sin(np.radians(15.0))), 0.05


def _eqs(d=2, **kw):
    plain = Hyperelastic(material=MAT, gravity=(0.0,) * d, dim=d, relaxation="yield", yield_strain=0.07, **kw)
    dil = Hyperelastic(material=MAT, gravity=(0.0,) * d, dim=d, relaxation="yield", yield_strain=0.07,
                       dilatancy=True, dilatancy_sine=SINE, critical_dilation=ZMAX, **kw)
    return plain, dil


def _states(d, n, seed, shear=0.1):
    """Conserved states in contact (alpha 0.6-0.66), sheared, moving; ``J_p`` in 1-1.05."""
    r = np.random.default_rng(seed)
    alpha = r.uniform(0.6, 0.66, n)
    A = (alpha / 0.6)[:, None, None] ** (1.0 / d) * (np.eye(d)[None] + shear * r.standard_normal((n, d, d)))
    rho = 2700.0 * alpha
    u = r.normal(0.0, 0.5, (d, n))
    J = np.exp(r.uniform(0.0, ZMAX, n))
    q = np.concatenate([rho[None], rho * u, A.reshape(n, d * d).T])
    return jnp.asarray(q), jnp.asarray(rho * J)


def _with(q, rho_e):
    return jnp.concatenate([q, rho_e[None]])


@pytest.mark.parametrize("d", [2, 3])
def test_without_plastic_dilation_the_equations_are_the_isochoric_ones(d):
    """``J_p = 1`` (``rho_e = rho``): stress, fluxes, wave speeds and contact are those without dilatancy, to
    round-off; the elastic density's flux is the mass flux."""
    plain, dil = _eqs(d)
    q, _ = _states(d, 32, 1)
    qd = _with(q, q[0])
    np.testing.assert_allclose(np.stack([np.stack(r) for r in dil.stress(qd)]),
                               np.stack([np.stack(r) for r in plain.stress(q)]), rtol=1e-12, atol=1e-9)
    for a in range(d):
        np.testing.assert_allclose(np.asarray(dil.max_speed(qd, a)), np.asarray(plain.max_speed(q, a)), rtol=1e-12)
        f, fd = np.asarray(plain.flux(q, a)), np.asarray(dil.flux(qd, a))
        np.testing.assert_allclose(fd[:-1], f, rtol=1e-12, atol=1e-6)
        np.testing.assert_allclose(fd[-1], f[0], rtol=1e-14)
    np.testing.assert_array_equal(np.asarray(dil.in_contact(qd)), np.asarray(plain.in_contact(q)))
    assert dil.nvar == plain.nvar + 1 and dil.conserved_names[-1] == "elastic_density"


@pytest.mark.parametrize("d", [2, 3])
def test_plastically_dilated_grains_carry_the_stress_of_their_elastic_density(d):
    """The energy is ``e(v/J_p, A)`` per unit mass at fixed ``J_p``, so ``sigma(rho, A, rho J_p) = sigma_0(rho J_p,
    A) / J_p`` (``sigma_0``: no dilatancy): the packing that dilated plastically is compressed elastically at
    its old density.  The pressure is also ``-d e/d v`` by finite differences at fixed ``J_p``."""
    plain, dil = _eqs(d)
    q, rho_e = _states(d, 32, 2)
    J = np.asarray(rho_e / q[0])
    s = np.stack([np.stack(r) for r in dil.stress(_with(q, rho_e))])
    q0 = q.at[0].set(rho_e)  # the isochoric equations at the elastic density
    s0 = np.stack([np.stack(r) for r in plain.stress(q0)])
    np.testing.assert_allclose(s, s0 / J, rtol=1e-12, atol=1e-9 * np.abs(s0).max())
    assert np.all(np.asarray(dil.pressure(_with(q, rho_e))) > np.asarray(plain.pressure(q)))
    A = dil.distortion(q)
    v = 1.0 / np.asarray(q[0])
    h = 1e-7 * v

    def e(vv):
        return np.asarray(MAT.energy(jnp.asarray(vv / J), A))

    p_fd = -(e(v + h) - e(v - h)) / (2.0 * h)
    np.testing.assert_allclose(np.asarray(dil.pressure(_with(q, rho_e))), p_fd, rtol=1e-6)


def test_a_uniform_plastic_dilation_is_carried_with_the_mass():
    """Both fluxes carry ``rho_e`` with the donor of the mass: across any face between states of the same
    ``J_p`` the flux of ``rho_e`` is ``J_p`` times the mass flux, so a uniform ``J_p`` stays uniform."""
    _, dil = _eqs(2)
    q, _ = _states(2, 64, 3)
    J = 1.03
    qd = _with(q, J * q[0])
    ql, qr = qd[:, :32], qd[:, 32:]
    for a in range(2):
        f = np.asarray(dil.acoustic_flux(ql, qr, a))
        np.testing.assert_allclose(f[-1], J * f[0], rtol=1e-13, atol=1e-12)
        f = np.asarray(dil.flux(qd, a))
        np.testing.assert_allclose(f[-1], J * f[0], rtol=1e-13)


def test_plastic_shear_dilates_towards_the_critical_state():
    """The yield relaxation's plastic shear ``d gamma_p = gamma_s - gamma_s'`` dilates by ``zeta' = zeta_max -
    (zeta_max - zeta) exp(-sin psi d gamma_p / zeta_max)`` at fixed density and distortion volume; below the
    yield strain nothing changes, at the critical state no more dilation, and loose grains forget it."""
    _, dil = _eqs(2, loose_relaxation=True, loose_time=0.0)
    q, rho_e = _states(2, 64, 4, shear=0.15)
    small, _ = _states(2, 64, 5, shear=0.02)
    q = jnp.where(np.arange(64) % 3 == 0, small, q)  # a third below the yield strain
    q = q.at[0, 58:].set(2700.0 * 0.3)  # loose grains
    rho = np.asarray(q[0])
    zeta = np.array(jnp.log(rho_e / q[0]))
    zeta[:4] = ZMAX  # at the critical state
    zeta[58:] = 0.04
    rho_e = jnp.asarray(rho * np.exp(zeta))
    out = np.asarray(dil.relax(_with(q, rho_e), 1e-3))
    g_b = np.sqrt(np.asarray(shear_strain_squared(dil.distortion(q))))
    g_a = np.sqrt(np.asarray(shear_strain_squared(dil.distortion(jnp.asarray(out)))))
    contact = np.asarray(dil.in_contact(_with(q, rho_e)))
    over = (g_b > 0.07) & contact
    assert over[4:].sum() > 10 and (contact & ~over).sum() > 5 and (~contact).sum() > 3
    expect = ZMAX - (ZMAX - zeta) * np.exp(-SINE * (g_b - g_a) / ZMAX)
    zeta_a = np.log(out[-1] / rho)
    np.testing.assert_allclose(zeta_a[over], expect[over], rtol=1e-10, atol=1e-14)
    assert np.all(zeta_a[over][4:] > zeta[over][4:])
    np.testing.assert_allclose(zeta_a[:4][contact[:4]], ZMAX, rtol=1e-12)
    np.testing.assert_allclose(zeta_a[contact & ~over], zeta[contact & ~over], rtol=1e-12)
    np.testing.assert_allclose(out[-1][~contact], rho[~contact], rtol=1e-14)
    np.testing.assert_array_equal(out[0], rho)


def test_plastic_dilation_below_the_friction_angle_dissipates():
    """The dilating return mapping raises the compaction energy (the work against the pressure,
    ``p sin psi d gamma_p``) while lowering the shear energy (``~ tau d gamma_p``): it dissipates where
    ``sin psi`` is below the stress ratio ``tau/p`` at yield (``psi`` below the friction angle, the bound of a
    non-negative plastic dissipation), and then not where ``psi`` is far above it.  Measured on states just
    past the yield strain of the ballast set."""
    from hertzflow.analysis.hyperbolicity import stress_ratio_peak

    peak, strain = stress_ratio_peak(MAT)

    def energy_change(psi):
        eq = Hyperelastic(material=MAT, gravity=(0.0, 0.0), dim=2, relaxation="yield", yield_strain=strain,
                          dilatancy=True, dilatancy_sine=float(np.sin(np.radians(psi))), critical_dilation=ZMAX)
        n = 32
        alpha = np.linspace(0.605, 0.65, n)
        g = strain * np.linspace(1.05, 1.3, n)  # simple shear past the yield strain
        s = (alpha / 0.6) ** 0.5
        A = np.stack([s, -g * s, 0.0 * s, s])
        q = jnp.asarray(np.concatenate([2700.0 * alpha[None], np.zeros((2, n)), A, 2700.0 * alpha[None]]))
        out = eq.relax(q, 1e-3)
        e = lambda x: np.asarray(x[0] * eq._gradients(x[0], eq.distortion(x), x[-1])[0])  # noqa: E731
        return e(out) - e(q)

    assert np.degrees(np.arcsin(peak)) > 30.0
    assert np.all(energy_change(0.0) < 0.0)
    assert np.all(energy_change(15.0) < 0.0)
    assert np.all(energy_change(80.0) > 0.0)


def test_case_keys_of_the_dilatancy_are_checked():
    c = case_dict("slump_ballast_2d")
    c["relaxation"] = {**c["relaxation"], "dilatancy_angle": 15.0, "critical_dilation": 0.05}
    eq = Simulation.from_case(c).eq
    assert eq.dilatancy and eq.dilatancy_sine == pytest.approx(SINE) and eq.critical_dilation == 0.05
    assert "plastic_dilation" in eq.output_names
    for bad, msg in [({"dilatancy_angle": 15.0}, "needs relaxation.critical_dilation"),
                     ({"critical_dilation": 0.05}, "only used with relaxation.dilatancy_angle"),
                     ({"dilatancy_angle": 95.0, "critical_dilation": 0.05}, "dilatancy_angle"),
                     ({"dilatancy_angle": 15.0, "critical_dilation": 0.0}, "critical_dilation"),
                     ({"model": "maxwell", "dilatancy_angle": 15.0, "critical_dilation": 0.05}, "needs relaxation.model = 'yield'")]:
        c = case_dict("slump_ballast_2d")
        c["relaxation"] = {**c["relaxation"], **bad}
        with pytest.raises(CaseError, match=msg):
            load_case(c)


def test_dilatancy_study_runs_the_ballast_set_with_each_flow_rule():
    """examples/slump_dilatancy_2d.toml: the slump case of the ballast set, with the isochoric flow and
    dilatant ones; every variant is a valid case, and the first is the example's own equations."""
    from hertzflow.studies import piles

    base, variants = piles.load("examples/slump_dilatancy_2d.toml")
    plain = Simulation.from_case("examples/slump_ballast_2d.toml").eq
    eqs = [Simulation.from_case(cfg).eq for _, cfg in variants]
    assert not eqs[0].dilatancy and eqs[0].nvar == plain.nvar
    for (name, _), e in zip(variants, eqs):
        assert e.dilatancy == ("psi 0" not in name), name
        assert not e.dilatancy or (e.critical_dilation > 0 and 0 < e.dilatancy_sine < 1)
        steep = name.startswith("Dalpha 0.05")
        assert float(e.material.threshold_drop) == (0.05 if steep else float(plain.material.threshold_drop)), name
    assert sum(e.dilatancy for e in eqs) == 6


def test_a_dilatant_slump_dilates_its_flank_within_the_critical_state(tmp_path):
    """A coarse slump (24 x 6, 0.3 s) with psi = 15 and zeta_max = 0.05: the mass is kept (walls and floor),
    the plastic dilation stays in [0, zeta_max], grows where the edge fails and nowhere in the block's
    untouched top-left corner, and the loose grains above the grains carry none."""
    import hertzflow

    ds = hertzflow.run("examples/slump_ballast_2d.toml", ["grid.cells=[24, 6]", "time.end=0.3", "time.outputs=3",
                                                          "relaxation.dilatancy_angle=15.0",
                                                          "relaxation.critical_dilation=0.05"], output=tmp_path)
    z = ds.plastic_dilation.isel(time=-1).transpose("x", "y").values
    alpha = ds.volume_fraction.isel(time=-1).transpose("x", "y").values
    assert z.min() >= -1e-12 and z.max() <= 0.05 + 1e-12
    assert z.max() > 0.01
    assert np.all(z[:4, :3] < 1e-3 * z.max())  # the block's centre (x < 0.2 m, low) is not sheared
    assert np.all(np.abs(z[alpha < 0.1]) < 1e-12)
    m = ds.density.sum(("x", "y")).values
    assert m[-1] == pytest.approx(m[0], rel=1e-6)


@pytest.mark.slow
def test_dilatant_flow_within_a_critical_state_keeps_the_slumps_isochoric_angle(tmp_path):
    """The slump of the ballast set (96 x 24, 4 s) with psi = 15 and zeta_max = 0.05: a steady dilatant flow
    along a slope would hold sin phi cos psi / (1 - sin phi sin psi) = 37.8 degrees (Davis 1968), but the
    failed wedge reaches the critical state before it stops, and every flank of the last second stays at
    or below the isochoric atan(sin phi) (33.6 degrees), as without dilatancy (31.0-32.0; measured
    31.8-32.7, docs/piles.md, "Plastic dilatancy on the slump"); the wedge has dilated to zeta_max."""
    from hertzflow.analysis import repose
    from hertzflow.analysis.hyperbolicity import stress_ratio_peak
    from hertzflow.simulation import run

    over = ["time.end=4.0", "time.outputs=40", "relaxation.dilatancy_angle=15.0", "relaxation.critical_dilation=0.05"]
    ds = run("examples/slump_ballast_2d.toml", over, output=tmp_path)
    sim = Simulation.from_case("examples/slump_ballast_2d.toml", over)
    peak = stress_ratio_peak(sim.eq.material)[0]
    level = 0.5 * float(ds.attrs["critical_volume_fraction"])
    late = np.flatnonzero(ds.time.values >= ds.time.values[-1] - 1.0)
    flanks = np.array([repose.angle_of_repose(*repose.deposit(ds, 1, [0.0], level, time=k)).angle for k in late])
    davis = np.degrees(np.arctan(peak * np.cos(np.radians(15.0)) / (1.0 - peak * np.sin(np.radians(15.0)))))
    assert davis > 37.0
    assert np.all((flanks > 30.0) & (flanks <= np.degrees(np.arctan(peak)))), flanks
    grains = ds.volume_fraction.isel(time=-1).values > level
    assert ds.plastic_dilation.isel(time=-1).values[grains].max() == pytest.approx(0.05, rel=0.02)
