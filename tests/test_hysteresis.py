"""Static and dynamic yield of the yield relaxation (``relaxation.static_yield_strain``): grains at rest hold
up to the static yield strain, flowing ones yield at ``relaxation.yield_strain``, and a flow whose plastic
shear rate falls below the quasi-static limit ``I_stop sqrt(p / rho_s) / d`` comes to rest."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import case_dict
from hertzflow.equations.hyperelastic import Hyperelastic
from hertzflow.io.config import CaseError, load_case
from hertzflow.materials.granular import GranularMaterial, shear_strain_squared
from hertzflow.simulation import Simulation

MAT = GranularMaterial.from_grains(2700.0, 0.05, 5.0e7, 0.25, 0.6, threshold_drop=0.07, shear_scale=0.1)
YD, YS, ISTOP, D = 0.04, 0.06, 1e-3, 0.05


def _eqs(d=2):
    plain = Hyperelastic(material=MAT, gravity=(0.0,) * d, dim=d, relaxation="yield", yield_strain=YD)
    hyst = Hyperelastic(material=MAT, gravity=(0.0,) * d, dim=d, relaxation="yield", yield_strain=YD,
                        hysteresis=True, static_yield_strain=YS, stop_inertial_number=ISTOP, grain_diameter=D)
    return plain, hyst


def _sheared(d, gam, m, alpha=0.605, seed=0):
    """Conserved states in contact with shear strain ``gam`` (a pure shear along random axes), at rest
    fraction ``m``; the last entry is ``rho m``."""
    r = np.random.default_rng(seed)
    n = np.size(gam)
    l = (gam + np.sqrt(np.asarray(gam) ** 2 + 4.0)) / 2.0 if d == 2 else None
    out = []
    for k in range(n):
        Q, _ = np.linalg.qr(r.standard_normal((d, d)))
        if d == 2:
            U = np.diag([l[k], 1.0 / l[k]])
        else:  # diag(s, 1/s, 1) with tr(U^2) - 3 = gam^2 (det 1)
            s = np.sqrt((2.0 + gam[k] ** 2 + np.sqrt((2.0 + gam[k] ** 2) ** 2 - 4.0)) / 2.0)
            U = np.diag([s, 1.0 / s, 1.0])
        out.append((alpha / 0.6) ** (1.0 / d) * Q @ U @ Q.T)
    A = np.stack(out)
    rho = np.full(n, 2700.0 * alpha)
    q = np.concatenate([rho[None], np.zeros((d, n)), A.reshape(n, d * d).T, (rho * np.asarray(m))[None]])
    return jnp.asarray(q)


def _rate_limit(eq, q):
    return ISTOP * np.sqrt(np.asarray(eq.pressure(q)) / 2700.0) / D


@pytest.mark.parametrize("d", [2, 3])
def test_grains_at_rest_hold_to_the_static_yield_and_flowing_grains_to_the_dynamic_one(d):
    """One step of the relaxation from shear strains between and beyond the two yields: grains at rest
    (``m = 1``) keep a strain below the static yield, and beyond it return to it and fail (``m = 0``);
    flowing grains (``m = 0``) return to the dynamic yield, and go on flowing where the strain taken beyond
    it in the step, over ``dt``, is above the quasi-static rate, else they come to rest (``m = 1``).  The
    stress, flux and contact are those without hysteresis, and ``rho m`` is carried with the mass."""
    plain, hyst = _eqs(d)
    gam = np.array([0.03, 0.05, 0.05, 0.0600001, 0.065, 0.0400001, 0.045, 0.03])
    m = np.array([1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    q = _sheared(d, gam, m)
    dt = 1e-4
    limit = _rate_limit(hyst, q)
    assert np.all((limit > 0.05) & (limit < 0.5))  # 1/s: the excess 1e-7 of two cells is below, 5e-3 above
    out = hyst.relax(q, dt)
    g = np.asarray(hyst.output_fields(out)["shear_strain"])
    np.testing.assert_allclose(g, [0.03, 0.05, YD, YS, YS, YD, YD, 0.03], rtol=5e-4)  # the return lands a little below
    np.testing.assert_array_equal(np.asarray(hyst.rest_fraction(out)), [1, 1, 0, 0, 0, 1, 0, 1])
    # without hysteresis the yield is the dynamic one everywhere
    g0 = np.asarray(plain.output_fields(plain.relax(q[:-1], dt))["shear_strain"])
    np.testing.assert_allclose(g0, np.minimum(gam, YD), rtol=5e-4)
    np.testing.assert_allclose(np.stack([np.stack(r) for r in hyst.stress(q)]),
                               np.stack([np.stack(r) for r in plain.stress(q[:-1])]), rtol=1e-13)
    np.testing.assert_array_equal(np.asarray(hyst.in_contact(q)), np.asarray(plain.in_contact(q[:-1])))
    assert hyst.nvar == plain.nvar + 1 and hyst.conserved_names[-1] == "rest_density"
    u = jnp.asarray(np.random.default_rng(1).normal(0.0, 0.3, (d, q.shape[1])))
    qm = q.at[1:1 + d].set(q[0] * u).at[-1].set(0.7 * q[0])
    ql, qr = qm[:, :4], qm[:, 4:]
    for a in range(d):
        np.testing.assert_allclose(np.asarray(hyst.flux(qm, a))[-1], 0.7 * np.asarray(hyst.flux(qm, a))[0], rtol=1e-13)
        f = np.asarray(hyst.acoustic_flux(ql, qr, a))
        np.testing.assert_allclose(f[-1], 0.7 * f[0], rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(f[:-1], np.asarray(plain.acoustic_flux(ql[:-1], qr[:-1], a)), rtol=1e-13, atol=1e-12)


def test_a_slow_load_sticks_and_slips_and_a_fast_one_flows():
    """Shear at a constant rate, one relaxation per step.  Below the quasi-static rate the grains stick and
    slip: the strain rises to the static yield, the grains fail and drop to the dynamic yield, come to rest
    there (their plastic rate is the load's), and the cycle repeats.  Above it they fail at the static
    yield and then flow at the dynamic one; when the load stops, they come to rest at the dynamic yield
    strain."""
    _, hyst = _eqs(2)
    dt = 1e-3
    q0 = _sheared(2, np.array([0.0]), np.array([1.0]))
    limit = float(_rate_limit(hyst, q0)[0])

    def shear(q, rate, steps):
        """``steps`` steps of simple shear ``u_x = rate y``: ``A <- A (1 - L dt)``, then the relaxation."""
        F = [[1.0, -rate * dt], [0.0, 1.0]]

        def one(q, _):
            A = hyst.distortion(q)
            for i in range(2):
                for j in range(2):
                    q = q.at[hyst.a_index(i, j)].set(sum(A[i][k] * F[k][j] for k in range(2)))
            q = hyst.relax(q, dt)
            return q, (jnp.sqrt(shear_strain_squared(hyst.distortion(q)))[0], hyst.rest_fraction(q)[0])

        q, hist = jax.jit(lambda q: jax.lax.scan(one, q, None, length=steps))(q)
        return q, np.stack([np.asarray(h) for h in hist], axis=1)

    slow_rate = 0.3 * limit
    _, slow = shear(q0, slow_rate, int((YS + 2.5 * (YS - YD)) / (slow_rate * dt)))
    fails = np.flatnonzero(np.diff(slow[:, 1]) < 0) + 1  # steps where the grains went from rest to flowing
    assert len(fails) >= 2, fails  # at least two cycles
    assert slow[:, 0].max() == pytest.approx(YS, rel=1e-3) and slow[fails[0]:, 0].min() == pytest.approx(YD, rel=1e-3)
    # the slip: the grains fail at the static yield, drop to the dynamic one in the next step, and are at rest in the next
    assert np.all(slow[fails + 1, 1] == 0.0) and np.all(slow[fails + 2, 1] == 1.0)
    assert np.mean(slow[:, 1]) > 0.99
    fast_rate = 30.0 * limit
    q, fast = shear(q0, fast_rate, int(YS / (fast_rate * dt)) + 50)
    first = int(np.flatnonzero(fast[:, 1] == 0.0)[0])
    assert fast[:, 0].max() == pytest.approx(YS, rel=1e-3) and np.all(fast[first:, 1] == 0.0)
    assert fast[-1, 0] == pytest.approx(YD, rel=1e-3)
    q, stop = shear(q, 0.0, 3)
    assert stop[-1, 1] == 1.0 and stop[-1, 0] == pytest.approx(YD, rel=1e-3)


def test_case_keys_of_the_hysteresis_are_checked():
    c = case_dict("repose_ballast_2d")
    c["relaxation"] = {**c["relaxation"], "static_yield_strain": 0.05, "stop_inertial_number": 2e-3}
    eq = Simulation.from_case(c).eq
    assert eq.hysteresis and eq.static_yield_strain == 0.05 and eq.stop_inertial_number == 2e-3
    assert eq.grain_diameter == 0.05 and "rest_fraction" in eq.output_names
    unset = {"static_yield_strain": None}  # the shipped set has a static yield: these keys need one
    for bad, msg in [({"static_yield_strain": 0.03}, "must be above relaxation.yield_strain = 0.04"),
                     ({**unset, "stop_inertial_number": 2e-3}, "only used with relaxation.static_yield_strain"),
                     ({**unset, "healing_time": 0.1}, "healing_time: only used with relaxation.static_yield_strain"),
                     ({**unset, "weakening_strain": 0.01}, "weakening_strain: only used with relaxation.static_yield_strain"),
                     ({"static_yield_strain": 0.05, "healing_time": -1.0}, "healing_time"),
                     ({"static_yield_strain": 0.05, "stop_inertial_number": 0.0}, "stop_inertial_number"),
                     ({"model": "maxwell", "static_yield_strain": 0.05}, "needs relaxation.model = 'yield'")]:
        c = case_dict("repose_ballast_2d")
        c["relaxation"] = {k: v for k, v in {**c["relaxation"], **bad}.items() if v is not None}
        with pytest.raises(CaseError, match=msg):
            load_case(c)
    c = case_dict("repose_ballast_2d")
    del c["relaxation"]["yield_strain"]
    with pytest.raises(CaseError, match="needs relaxation.yield_strain"):
        load_case(c)


def test_a_slump_with_a_static_yield_holds_its_edge_beyond_the_dynamic_yield(tmp_path):
    """A coarse slump of the shipped ballast set (24 x 6, 0.4 s; static yield strain 0.06): grains
    at its edge, loaded slowly by gravity, are at rest (``m = 1``) with shear strains between the dynamic
    yield (0.04, the most the set's own relaxation lets them take) and the static one, and no grains pass
    the static yield; the mass is kept (walls and floor) and ``rho m`` stays within ``[0, rho]``."""
    import hertzflow

    ds = hertzflow.run("examples/repose_ballast_2d.toml", ["grid.cells=[24, 6]", "time.end=0.4", "time.outputs=8"],
                       output=tmp_path)
    assert Simulation.from_case("examples/repose_ballast_2d.toml").eq.static_yield_strain == YS
    m = ds.rest_fraction.transpose("time", "x", "y").values
    assert m.min() >= 0.0 and m.max() <= 1.0
    g = ds.shear_strain.transpose("time", "x", "y").values
    grains = (ds.volume_fraction.transpose("time", "x", "y").values > 0.3) & (ds.pressure.transpose("time", "x", "y").values > 0)
    held = grains & (m == 1.0) & (g > 1.1 * YD)
    assert held[-1].sum() >= 2, held[-1].sum()  # measured: 2 cells at 0.047-0.049 at 0.4 s
    assert g[held].max() > 1.4 * YD, g[held].max()  # measured: 0.0591 at 0.3 s, then the cell failed
    assert g[grains].max() <= YS * (1 + 1e-3)
    mass = ds.density.sum(("x", "y")).values
    assert mass[-1] == pytest.approx(mass[0], rel=1e-6)


@pytest.mark.slow
def test_a_static_yield_raises_the_shipped_slumps_flank_but_not_in_order(tmp_path):
    """The shipped set's slump (96 x 24, 8 s, the kinetic flux between loose cells): with its static yield
    strain of 0.06 the flank over the last 1.5 s lies in 38-40.5 degrees (measured 38.7-39.4; 32.6-33.0
    without a static yield), and with 0.05 below 33 (measured 31.1-31.8): the angle is set by the slips, not
    in order with the static yield; in neither do the grains stop (docs/piles.md, "A static and a dynamic
    yield"; about 6 minutes here)."""
    import hertzflow
    from hertzflow.analysis import repose

    flanks = {}
    for ys in (0.06, 0.05):
        ds = hertzflow.run("examples/repose_ballast_2d.toml",
                           [f"relaxation.static_yield_strain={ys}", "time.end=8.0", "time.outputs=80"],
                           output=tmp_path / str(ys))
        flanks[ys] = repose.flank_angles(ds, 6.5 - 1e-9)
        assert ds.attrs["kinetic_energy_last_relative"] > 1e-5  # not settled
    assert np.all((flanks[0.06] >= 38.0) & (flanks[0.06] <= 40.5)), flanks[0.06]
    assert np.all(flanks[0.05] < 33.0), flanks[0.05]
