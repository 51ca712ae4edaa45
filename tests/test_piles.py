"""Deposits: free surface and angle of repose, the settling criterion, the relaxation of the
distortion, the vacuum's mass, and the issue's pile criteria (measured: not met, docs/piles.md)."""
import tomllib
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

import hertzflow
from hertzflow.analysis import repose
from hertzflow.equations.hyperelastic import Hyperelastic
from hertzflow.materials.granular import GranularMaterial, determinant, shear_strain_squared
from hertzflow.simulation import Simulation

MAT = GranularMaterial.from_grains(2700.0, 0.05, 5.0e7, 0.25, 0.6, threshold_drop=0.04, shear_scale=0.1)


@pytest.mark.parametrize("angle", [22.0, 35.0, 44.0])
def test_angle_of_repose_of_a_wedge(angle):
    """A wedge drawn on a grid (cell-averaged volume fraction) gives back its angle."""
    x = (np.arange(120) + 0.5) * 0.01
    y = (np.arange(60) + 0.5) * 0.01
    top = np.clip(0.5 - x * np.tan(np.radians(angle)), 0.0, None)
    # fraction of each cell below the surface (1D vertical average is enough here)
    frac = np.clip((top[:, None] - (y[None, :] - 0.005)) / 0.01, 0.0, 1.0)
    alpha = 0.6 * frac
    h = repose.surface_height(alpha, y - 0.005 + 0.005, 0.3)
    fit = repose.angle_of_repose(x, h)
    assert fit.angle == pytest.approx(angle, abs=0.5)
    assert fit.residual < 0.01


def _shear_case(relax):
    over = ["grid.lower=[-0.2,0.0]", "grid.upper=[0.2,0.1]", "grid.cells=[16,4]", 'boundary.x_lower="periodic"',
            'boundary.x_upper="periodic"', "initial.left.velocity=[0.0,1.0]", "initial.right.velocity=[0.0,-1.0]",
            "time.end=0.03", "time.outputs=3", "time.stop_kinetic_energy=1e-6", "time.settle_window=0.002",
            "time.hold=0.005"]
    if relax:
        over += ['relaxation.model="maxwell"', "relaxation.time=1e-5"]
    return hertzflow.run("examples/shear_band_2d.toml", over)


def test_settling_criterion_with_maxwell_relaxation():
    """Counter-sliding layers: with Maxwell relaxation (a viscous fluid at low frequency) the
    shear flow decays, the run settles long before time.end and holds; elastic, only the
    scheme's dissipation (16 cells: strong) damps the shear waves, twice as slowly."""
    ds = _shear_case(True)
    ke = (0.5 * ds.density * (ds.velocity_x ** 2 + ds.velocity_y ** 2)).sum(["x", "y"]).values
    assert ds.attrs["settled"] == 1
    assert ds.attrs["settled_time"] < 0.01
    assert ds.time.values[-1] == pytest.approx(ds.attrs["settled_time"] + 0.005)
    assert ke[-1] < 1e-6 * ds.attrs["kinetic_energy_peak"] / (0.025 * 0.025)
    elastic = _shear_case(False)
    # measured: 3.9 ms with relaxation, 8.8 ms without
    assert elastic.attrs.get("settled_time", np.inf) > 1.5 * ds.attrs["settled_time"]


def _random_distortion(d, n, rng, scale=0.2):
    A = np.eye(d)[None] + scale * rng.standard_normal((n, d, d))
    A[np.linalg.det(A) <= 0] = np.eye(d)
    return A


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("model", ["maxwell", "yield"])
def test_relaxation_keeps_volume_and_dissipates(d, model):
    rng = np.random.default_rng(3)
    A = _random_distortion(d, 64, rng)
    eq = Hyperelastic(material=MAT, gravity=(0.0,) * d, dim=d, relaxation=model, relaxation_time=0.0 if model == "yield" else 1e-3,
                      yield_strain=0.05)
    rho = np.full(64, 2700.0 * 0.62)
    q = jnp.asarray(np.concatenate([rho[None], np.zeros((d, 64)), A.reshape(64, d * d).T]))
    out = eq.relax(q, 5e-4)
    Ab, Aa = eq.distortion(q), eq.distortion(out)
    np.testing.assert_allclose(np.asarray(determinant(Aa)), np.asarray(determinant(Ab)), rtol=1e-12)
    g_b, g_a = np.asarray(shear_strain_squared(Ab)), np.asarray(shear_strain_squared(Aa))
    v = 1.0 / rho
    e_b, e_a = np.asarray(MAT.energy(v, Ab)), np.asarray(MAT.energy(v, Aa))
    assert np.all(g_a <= g_b + 1e-14)
    assert np.all(e_a <= e_b + 1e-9 * np.abs(e_b))
    if model == "yield":
        over = np.sqrt(g_b) > 0.05
        assert over.any()
        # back to the yield strain (to first order in the strain), below it untouched
        assert np.all(np.abs(np.sqrt(g_a[over]) - 0.05) < 0.05 * 0.25)
        np.testing.assert_array_equal(np.asarray(out)[:, ~over], np.asarray(q)[:, ~over])


@pytest.mark.parametrize("d", [2, 3])
def test_loose_grain_relaxation_forgets_shear_and_volume(d):
    """``relaxation.loose_grains`` at once: a loose cell (alpha 0.3) whose distortion has drifted (sheared,
    ``rho_0 det A`` 40 times its density) comes out as ``(rho/rho_0)^(1/d) R``, with the rotation ``R`` of
    its polar decomposition; a cell in contact is left alone (no yield relaxation asked)."""
    rng = np.random.default_rng(5)
    A = _random_distortion(d, 16, rng, scale=0.5) * 40.0 ** (1.0 / d)
    alpha = np.where(np.arange(16) < 8, 0.3, 0.62)
    A[8:] = np.eye(d) * (0.62 / 0.6) ** (1.0 / d)  # in contact, isotropic
    A[8:, 0, 1] += 0.01
    rho = 2700.0 * alpha
    eq = Hyperelastic(material=MAT, gravity=(0.0,) * d, dim=d, loose_relaxation=True, loose_time=0.0)
    q = jnp.asarray(np.concatenate([rho[None], np.zeros((d, 16)), A.reshape(16, d * d).T]))
    assert not np.any(np.asarray(eq.in_contact(q))[:8]) and np.all(np.asarray(eq.in_contact(q))[8:])
    out = np.asarray(eq.relax(q, 1e-3))
    Aa = out[1 + d:].T.reshape(16, d, d)
    iso = (rho[:8] / eq.reference_density) ** (1.0 / d)
    R = Aa[:8] / iso[:, None, None]
    np.testing.assert_allclose(np.einsum("nki,nkj->nij", R, R), np.broadcast_to(np.eye(d), (8, d, d)), atol=1e-10)
    np.testing.assert_allclose(np.linalg.det(Aa[:8]) * eq.reference_density, rho[:8], rtol=1e-10)
    np.testing.assert_array_equal(out[:, 8:], np.asarray(q)[:, 8:])


def test_relaxation_leaves_rigid_rotations():
    th = np.linspace(0.1, 2.0, 8)
    A = np.stack([np.stack([np.cos(th), -np.sin(th)]), np.stack([np.sin(th), np.cos(th)])]) * 1.01
    q = jnp.asarray(np.concatenate([np.full((1, 8), 1674.0), np.zeros((2, 8)), A.reshape(4, 8)]))
    eq = Hyperelastic(material=MAT, gravity=(0.0, 0.0), dim=2, relaxation="maxwell", relaxation_time=0.0)
    np.testing.assert_allclose(np.asarray(eq.relax(q, 1e-3)), np.asarray(q), atol=1e-14)


@pytest.fixture(scope="module")
def heap():
    """A 20 degree heap on a rough floor: the acoustic flux, yield relaxation and loose support (the
    best-behaved variant of docs/piles.md: 0.300 -> 0.298 m in 1 s on this grid, still creeping)."""
    from pathlib import Path

    case = tomllib.loads(Path("examples/pile_stability_2d.toml").read_text())
    case.pop("study"), case.pop("piles")
    return hertzflow.run(case, ['numerics.flux="acoustic"', 'relaxation.model="yield"', "relaxation.loose_support=true",
                                "grid.cells=[24,8]", "time.end=0.5", "time.outputs=5",
                                "time.stop_kinetic_energy=0", "time.hold=0", "time.settle_window=0"])


def test_heap_run_reports_its_deposit(heap):
    assert heap.attrs["status"] == "completed"
    assert np.isfinite(heap.attrs["angle_of_repose"])
    assert abs(heap.attrs["vacuum_mass_added_relative"]) < 1e-6
    last = heap.isel(time=-1)
    ke = 0.5 * last.density * (last.velocity_x ** 2 + last.velocity_y ** 2)
    assert heap.attrs["kinetic_energy_last"] == pytest.approx(float(ke.sum()) * 0.05 * 0.05, rel=1e-12)
    assert 0.0 <= heap.attrs["kinetic_energy_last_deposit"] <= heap.attrs["kinetic_energy_last"]
    assert "kinetic_energy_last_relative" not in heap.attrs  # no settling criterion: no peak to divide by
    (line,) = repose.summary(heap.attrs)  # what hertzflow run prints: no criterion, no settling line
    assert line.startswith(f"angle of repose: {heap.attrs['angle_of_repose']:.1f} deg")


def test_deposit_summary_says_whether_and_when_the_run_settled():
    fit = dict(angle_of_repose=37.84, repose_fit_r0=0.181, repose_fit_r1=0.369, angle_of_repose_residual=0.0064,
               deposit_height=0.294, kinetic_energy_peak=7.27)
    left = dict(kinetic_energy_last_relative=1.4e-3, kinetic_energy_last_deposit_relative=4.6e-5)
    angle, moving = repose.summary(dict(fit, settled=0, **left))
    _, contact = repose.summary(dict(fit, settled=0, kinetic_energy_last_contact_relative=2.1e-6, **left))
    assert contact.endswith("4.6e-05 in the deposit, 2.1e-06 in its grains in contact")
    assert angle == ("angle of repose: 37.8 deg (flank fit from r = 0.181 to 0.369 m, rms residual 6.4 mm), "
                     "deposit height 0.294 m")
    assert moving == "not settled (time.stop_kinetic_energy): the kinetic energy left is 1.4e-03 of its peak, 4.6e-05 in the deposit"
    _, held = repose.summary(dict(fit, settled=1, settled_time=2.5, hold_time=1.0, surface_motion_cells=0.25, **left))
    assert held == "settled at t = 2.5 s; over the next 1 s its surface moved 0.25 cells"
    assert repose.summary({"l1_error_density": 1e-3}) == []  # not a deposit
    _, still = repose.summary(dict(fit, kinetic_energy_peak=0.0, settled=0))  # never moved: no relative values
    assert still == "not settled (time.stop_kinetic_energy): no kinetic energy so far"
    no_criterion = {k: v for k, v in fit.items() if k != "kinetic_energy_peak"}
    (early,) = repose.summary(dict(no_criterion, angle_of_repose=float("nan")))
    assert early == ("angle of repose: not measured (fewer than 3 surface points on the middle of the flank), "
                     "deposit height 0.294 m")


def test_kinetic_energy_left_is_split_between_the_deposit_and_the_cells_above():
    """Three moving cells, two of the deposit (alpha 0.61 with grains in contact, 0.58 without: p = 0) and
    one partly filled (alpha 0.005): each carries its own 1/2 rho u^2, divided by the run's peak."""
    import xarray as xr

    alpha = np.array([[[0.58, 0.005], [0.61, 0.0]]])
    rho = 2700.0 * alpha
    u = np.array([[[0.002, 0.0], [0.001, 0.0]]])
    v = np.array([[[0.0, -0.35], [0.0, 0.0]]])
    p = np.array([[[0.0, 0.0], [120.0, 0.0]]])
    dims = ("time", "x", "y")
    ds = xr.Dataset({"density": (dims, rho), "velocity_x": (dims, u), "velocity_y": (dims, v),
                     "volume_fraction": (dims, alpha), "pressure": (dims, p)}, attrs={"kinetic_energy_peak": 2.0})
    out = repose.kinetic_energy_left(ds, 0.3, 0.01)
    loose, contact = 0.5 * 1566.0 * 0.002 ** 2 * 0.01, 0.5 * 1647.0 * 0.001 ** 2 * 0.01
    grains, dust = loose + contact, 0.5 * 13.5 * 0.35 ** 2 * 0.01
    assert out["kinetic_energy_last_deposit"] == pytest.approx(grains, rel=1e-12)
    assert out["kinetic_energy_last_contact"] == pytest.approx(contact, rel=1e-12)
    assert out["kinetic_energy_last"] == pytest.approx(grains + dust, rel=1e-12)
    assert out["kinetic_energy_last_relative"] == pytest.approx((grains + dust) / 2.0, rel=1e-12)
    assert out["kinetic_energy_last_deposit_relative"] == pytest.approx(grains / 2.0, rel=1e-12)
    assert out["kinetic_energy_last_contact_relative"] == pytest.approx(contact / 2.0, rel=1e-12)


def test_surface_contact_marks_the_grains_in_contact_with_a_loose_neighbour():
    """``repose.surface_contact``: cells in contact (``pressure > 0``) that share a face, not a corner, with a loose
    cell holding grains; an empty neighbour or the grid's edge does not count."""
    import xarray as xr

    p = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    alpha = np.array([[0.6, 0.6, 0.6], [0.6, 0.6, 0.3], [0.6, 0.0, 0.0]])
    snap = xr.Dataset({"pressure": (("x", "y"), p), "volume_fraction": (("x", "y"), alpha)})
    contact, surface = repose.surface_contact(snap)
    np.testing.assert_array_equal(contact, p > 0)
    # (0, 2) and (1, 1) share a face with the loose cell (1, 2); (2, 0) is beside an empty cell only, and (0, 1)
    # touches the loose cell at a corner only
    np.testing.assert_array_equal(surface, [[False, False, True], [False, True, False], [False, False, False]])


def test_contact_speed_is_the_mass_weighted_rms_over_the_grains_in_contact():
    """``repose.contact_speed``: over the cells with ``pressure > 0`` only, weighted by their density."""
    import xarray as xr

    alpha = np.array([[[0.61, 0.62], [0.58, 0.005]]])
    u = np.array([[[0.003, 0.0], [0.5, 0.0]]])
    v = np.array([[[0.0, 0.001], [0.0, -0.35]]])
    p = np.array([[[100.0, 300.0], [0.0, 0.0]]])
    dims = ("time", "x", "y")
    ds = xr.Dataset({"density": (dims, 2700.0 * alpha), "velocity_x": (dims, u), "velocity_y": (dims, v),
                     "volume_fraction": (dims, alpha), "pressure": (dims, p)})
    rms, top = repose.contact_speed(ds)
    assert rms == pytest.approx(np.sqrt((0.61 * 0.003 ** 2 + 0.62 * 0.001 ** 2) / 1.23), rel=1e-12)
    assert top == pytest.approx(0.003, rel=1e-12)


@pytest.mark.parametrize("over", [[], ["relaxation.dilatancy_angle=15", "relaxation.critical_dilation=0.05"]],
                         ids=["shipped", "dilatancy"])
def test_conserved_state_is_read_back_from_a_snapshot(over):
    """``repose.conserved_state``: the conserved variables of the granular model from its output (momenta from the
    velocities, the grains at rest from the rest fraction, the elastic density from the plastic dilation), exact
    to round-off on a state with all of them non-trivial."""
    import xarray as xr

    from conftest import EXAMPLES

    sim = Simulation.from_case(EXAMPLES / "repose_ballast_2d.toml", ["grid.cells=[6,4]"] + over)
    eq = sim.eq
    q = np.array(sim.initial_state())
    rng = np.random.default_rng(3)
    q[1:3] = q[0] * rng.normal(0.0, 0.1, (2,) + q.shape[1:])
    for c in eq.carried:  # rho m in [0, rho]; rho_e = rho J_p with J_p in [1, 1.05]
        scale = rng.uniform(0.0, 1.0, q.shape[1:]) if eq.conserved_names[c] == "rest_density" else rng.uniform(
            1.0, 1.05, q.shape[1:])
        q[c] = q[0] * scale
    fields = {k: (("x", "y"), np.asarray(v)) for k, v in eq.output_fields(jnp.asarray(q)).items()}
    back = repose.conserved_state(eq, xr.Dataset(fields))
    assert set(eq.conserved_names[c] for c in eq.carried) == {"rest_density", "elastic_density"} & set(eq.conserved_names)
    np.testing.assert_allclose(back, q, rtol=1e-12, atol=1e-12 * np.abs(q).max())


@pytest.mark.xfail(strict=True, reason="measured: no variant of the model stands a 20 degree heap: with the acoustic "
                   "flux its surface moves less than a cell in 0.5 s, but the grains creep at 0.02 m/s rms and the "
                   "kinetic energy does not decay; the gravity-ramp heap with well-balanced first-order acoustic "
                   "faces, lateral balance, surface_distortion = 'contact' and loose_grains holds its stress ratio "
                   "for 6 s, but its surface cells, at the contact threshold, fall at 1-3.5 mm/s, and their fall "
                   "holds back the stress imbalance that would compact them; constrained transport of the "
                   "distortion keeps the gravity-ramp heap compatible and halves its creep, but it creeps "
                   "(docs/piles.md)")
def test_heap_below_the_friction_angle_stands(heap):
    """The issue's criterion: a pile below the angle of repose stands: its surface moves < 1 cell, and it is
    at rest (kinetic energy below 1e-6 of its peak, the settling criterion of the collapse)."""
    r0, h0 = repose.deposit(heap, 1, [0.0], 0.3, time=0)
    r1, h1 = repose.deposit(heap, 1, [0.0], 0.3, time=-1)
    assert np.max(np.abs(h1 - h0)) < 0.05  # one cell of this grid
    ke = (heap.density * (heap.velocity_x ** 2 + heap.velocity_y ** 2)).sum(("x", "y")).values
    assert ke[-1] < 1e-6 * ke.max()


def test_piles_study_runs_every_variant(tmp_path):
    from hertzflow.studies import piles

    ds = piles.run("examples/repose_study_2d.toml", ["grid.cells=[48,8]", "time.end=0.04", "time.outputs=2"],
                   output=tmp_path)
    assert list(ds.variant.values) == [f"Dalpha {a}, gamma_0 {g}" for a in (0.02, 0.04, 0.06) for g in (0.1, 0.05)]
    # a run that stops non-physically is recorded with its reason, not raised (on this coarse
    # grid the steeper dilatancy laws, gamma_0 = 0.05, do stop)
    assert all(s in ("completed", "settled") or s.startswith("stopped: ") for s in ds.status.values)
    assert "completed" in list(ds.status.values)
    assert np.all(np.isfinite(ds.angle_start.values)) and np.all(ds.height_end.values > 0)
    assert (tmp_path / "repose_study_2d.nc").exists() and (tmp_path / "repose_study_2d.png").exists()


def test_piles_study_rejects_bad_variants(tmp_path):
    from hertzflow.io.config import CaseError
    from hertzflow.studies import piles

    text = Path("examples/repose_study_2d.toml").read_text().replace(
        "material.threshold_drop = 0.02", "material.threshold_drop = 0.7")
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(CaseError, match="piles.variant 'Dalpha 0.02, gamma_0 0.1': material.threshold_drop = 0.7"):
        piles.load(p)


@pytest.mark.parametrize("d", [2, 3])
def test_polar_rotation_of_strong_shears(d):
    """The rotation of the polar decomposition is orthogonal and A = R U with U symmetric, up to shears of 30."""
    from hertzflow.equations.hyperelastic import _polar_rotation

    rng = np.random.default_rng(1)
    A = _random_distortion(d, 200, rng, scale=1.0)
    A[:50] += 30.0 * rng.standard_normal((50, d, d)) * (np.arange(d)[None, :, None] < np.arange(d)[None, None, :])
    A[np.linalg.det(A) <= 0] = np.eye(d)
    A /= np.abs(np.linalg.det(A))[:, None, None] ** (1.0 / d)
    R = np.asarray(_polar_rotation([[jnp.asarray(A[:, i, j]) for j in range(d)] for i in range(d)])).transpose(2, 0, 1)
    np.testing.assert_allclose(np.einsum("nki,nkj->nij", R, R), np.broadcast_to(np.eye(d), R.shape), atol=1e-10)
    U = np.einsum("nki,nkj->nij", R, A)
    np.testing.assert_allclose(U, U.transpose(0, 2, 1), atol=1e-8 * np.abs(U).max())
    assert np.all(np.linalg.eigvalsh(0.5 * (U + U.transpose(0, 2, 1))) > 0)


@pytest.mark.parametrize("over, message", [
    (["time.hold=1.0"], "time.hold: needs time.stop_kinetic_energy > 0"),
    (["time.settle_window=0.1"], "time.settle_window: needs time.stop_kinetic_energy > 0"),
    (["physics.gravity=[0.0, 0.0]"], "physics.gravity = [0.0, 0.0]: initial.type = 'body' needs gravity along exactly one axis"),
    (["initial.height=0.6"], "initial.height = 0.6: must be within the grid along 'y'"),
    (['initial.shape="box"', "initial.center=[0.0, 1.0]"], "initial.center = [0.0, 1.0]: needs 1 component(s)"),
    (['initial.shape="heap"', 'initial.center=[0.0]'], "initial.angle: missing"),
    (['initial.profile="uniform"'], "initial.volume_fraction: missing"),
    (["initial.vacuum=1e-9"], "initial.vacuum = 1e-09: must be >= numerics.vacuum_fraction = 1e-08"),
    (['relaxation.model="yield"', "relaxation.yield_strain=-1"], "relaxation.yield_strain = -1"),
    (["relaxation.yield_strain=0.1"], "relaxation.yield_strain: only used with relaxation.model = 'yield'"),
    (['material.model="hertz"', 'relaxation.model="maxwell"'], "relaxation.model = 'maxwell': relaxes the distortion"),
    (["numerics.vacuum_fraction=0.5"], "numerics.vacuum_fraction = 0.5"),
    (['numerics.distortion="nonsense"'], "numerics.distortion = 'nonsense'"),
])
def test_deposit_keys_are_validated(over, message):
    from hertzflow.io.config import CaseError, load_case

    base = ['initial.type="body"', 'initial.shape="layer"', "initial.height=0.3", "physics.gravity=[0.0, -9.81]",
            "numerics.vacuum_fraction=1e-8", "grid.lower=[0.0, 0.0]", "grid.upper=[1.0, 0.5]"]
    case = tomllib.loads(Path("examples/shear_band_2d.toml").read_text())
    case["initial"] = {"type": "body", "shape": "layer", "height": 0.3}
    if 'material.model="hertz"' in over:
        for k in ("threshold_drop", "shear_scale"):
            case["material"].pop(k)
    with pytest.raises(CaseError) as err:
        load_case(case, base + over)
    assert message in str(err.value)
    assert "\n" not in str(err.value)


# -- dynamic relaxation, direct shear, the infinite slope ------------------------------------------------

def test_preparation_damps_the_momentum_exactly_and_only_before_until():
    """``[preparation]``: the momentum of a uniform block decays by ``exp(-t/tau)`` up to ``until``, then stays."""
    ds = hertzflow.run("examples/shear_band_2d.toml", [
        "grid.cells=[8, 4]", "time.end=0.04", "time.outputs=4", 'boundary.x_lower="periodic"',
        'boundary.x_upper="periodic"', "initial.left.velocity=[1.0, 2.0]", "initial.right.velocity=[1.0, 2.0]",
        "preparation.damping_time=0.01", "preparation.until=0.02"])
    u = ds["velocity_x"].mean(("x", "y")).values
    np.testing.assert_allclose(u, [1.0, np.exp(-1.0), np.exp(-2.0), np.exp(-2.0), np.exp(-2.0)], rtol=1e-12)
    np.testing.assert_allclose(ds["velocity_y"].mean(("x", "y")).values[-1], 2.0 * np.exp(-2.0), rtol=1e-9)


def test_preparation_keys_are_validated():
    from hertzflow.io.config import CaseError

    with pytest.raises(CaseError, match="preparation: damping_time = 0.01 and until = 0.0 must be set together"):
        Simulation.from_case("examples/shear_band_2d.toml", ["preparation.damping_time=0.01"])
    with pytest.raises(CaseError, match="preparation.until = -1"):
        Simulation.from_case("examples/shear_band_2d.toml", ["preparation.until=-1"])
    with pytest.raises(CaseError, match="relaxation.loose_friction = 0.5: needs material.model = 'granular' and gravity"):
        Simulation.from_case("examples/shear_band_2d.toml", ["relaxation.loose_friction=0.5"])
    with pytest.raises(CaseError, match="relaxation.loose_friction = -1"):
        Simulation.from_case("examples/pile_stability_2d.toml", ["relaxation.loose_friction=-1"])
    with pytest.raises(CaseError, match="relaxation.loose_load = 'column': the load of the loose grains' friction, needs "
                       "relaxation.loose_friction > 0"):
        Simulation.from_case("examples/repose_ballast_2d.toml", ["relaxation.loose_load='column'",
                                                                 "relaxation.loose_friction=0"])
    with pytest.raises(CaseError, match="relaxation.loose_load"):
        Simulation.from_case("examples/pile_stability_2d.toml", ["relaxation.loose_load='stack'"])
    with pytest.raises(CaseError, match="relaxation.loose_support = true: needs material.model = 'granular' and gravity"):
        Simulation.from_case("examples/shear_band_2d.toml", ["relaxation.loose_support=true"])
    with pytest.raises(CaseError, match="numerics.resting_weight = 'stack': needs material.model = 'granular', "
                       "numerics.flux = 'acoustic', reconstruction = 'godunov' and relaxation.loose_support = true"):
        Simulation.from_case("examples/repose_ballast_2d.toml", ["numerics.resting_weight='stack'",
                                                                 "relaxation.loose_support=false"])
    with pytest.raises(CaseError, match="numerics.resting_weight"):
        Simulation.from_case("examples/repose_ballast_2d.toml", ["numerics.resting_weight='column'"])


def _pile_material():
    case = tomllib.loads(Path("examples/pile_stability_2d.toml").read_text())
    case.pop("study"), case.pop("piles")
    return case, Simulation.from_case(case).eq.material


def test_direct_shear_holds_the_normal_stress_and_peaks_above_the_fixed_volume_ratio():
    """Simple shear at a fixed normal stress: sigma_yy is held, the layer dilates, the ratio is the
    same at 0.5 and 5 kPa (set by the shear law, not the compaction), equals the fixed-volume
    ratio at small shear, and peaks higher (0.69, 34.7 degrees, against 0.59 at fixed volume)."""
    from hertzflow.analysis import hyperbolicity as H

    _, mat = _pile_material()
    shears = np.array([0.005, 0.02, 0.05, 0.07, 0.1])
    lo, hi = H.direct_shear(mat, 500.0, shears), H.direct_shear(mat, 5.0e3, shears)
    np.testing.assert_allclose(hi["normal_stress"], 5.0e3, rtol=1e-9)
    assert np.all(np.diff(hi["dilation"]) > 0) and hi["dilation"][0] > 0
    np.testing.assert_allclose(lo["ratio"], hi["ratio"], rtol=0.02)
    fixed, _, _ = H.stress_ratio(mat, float(hi["alpha"][0]), shears[:1])
    np.testing.assert_allclose(hi["ratio"][0], fixed[0], rtol=0.01)
    peak, at = H.direct_shear_peak(mat)
    assert 0.68 < peak < 0.70 and 0.065 < at < 0.075
    assert peak > H.stress_ratio_peak(mat)[0] + 0.08


def _slope_speed(ds):
    last = ds.isel(time=-1)
    grains = last["volume_fraction"].values > 0.3
    return float(np.abs(last["velocity_x"].values[grains]).max())


@pytest.mark.xfail(strict=True, reason="measured: with the defaults a 10 degree slope slides at 0.45 m/s after 1 s: "
                   "the distortion of the free-surface cells drifts into the layer, which loses its lateral stress "
                   "(docs/piles.md)")
def test_infinite_slope_below_the_direct_shear_friction_angle_holds():
    """At 10 degrees, far below the direct-shear friction angle (34.7), an infinite slope must hold."""
    from hertzflow.analysis.slope import inclined_layer

    case, _ = _pile_material()
    assert _slope_speed(inclined_layer(case, 10.0, end=1.0, outputs=2)) < 1e-3


ACOUSTIC = ['numerics.flux="acoustic"']
PREPARED = ACOUSTIC + ["preparation.damping_time=0.02", "preparation.until=0.5"]


def test_infinite_slope_holds_with_the_acoustic_flux_and_no_dissipation():
    """With ``numerics.flux = "acoustic"`` and nothing else (no relaxation, no damping) the default 10 degree
    slope holds: released at once, the layer rings elastically about rest (the mean velocity of the grains
    in contact swings between +-0.044 m/s and decays; Rusanov's slides at 0.45 m/s) and its shear stress,
    averaged over the ringing, balances the weight: ``tau/sigma_yy = tan 10`` (measured 0.178)."""
    from hertzflow.analysis.slope import history, inclined_layer

    case, _ = _pile_material()
    ds = inclined_layer(case, 10.0, ACOUSTIC, end=1.0, outputs=20)
    rho, ux = ds.density.values, ds.velocity_x.values
    dense = ds.volume_fraction.values > 0.59
    mean = (rho * ux * dense).sum((1, 2)) / (rho * dense).sum((1, 2))
    assert np.abs(mean).max() < 0.06 and abs(np.mean(mean[10:])) < 5e-3  # swings about zero, no drift
    assert np.abs(mean[-6:]).max() < 0.7 * np.abs(mean[:6]).max()  # and the ringing decays
    h = history(ds, 4)
    np.testing.assert_allclose(np.mean(h["ratio"][-10:]), np.tan(np.radians(10.0)), rtol=0.05)
    assert abs(h["anisotropy"][-1] - 1.0) < 0.01  # Rusanov: 1.26


@pytest.mark.parametrize("theta", [30.0, 40.0])
def test_infinite_slope_stands_below_the_direct_shear_angle_and_slides_above(theta):
    """The acoustic flux and a dynamic-relaxation preparation (momentum drag 0.02 s until 0.5 s, then free):
    at 30 degrees, below the direct-shear friction angle of the energy (34.7), the layer stands after the
    release with ``tau/sigma_yy = tan 30`` (measured: 0.577, grains below 2e-3 m/s); at 40 degrees the
    stress ratio climbs to the peak (0.69) during the preparation, the layer fails and slides (2 m/s at
    1.5 s; followed to 1 s here).  Rusanov with the same preparation slides at 30 degrees (3.4 m/s)."""
    from hertzflow.analysis.slope import history, inclined_layer

    case, _ = _pile_material()
    ds = inclined_layer(case, theta, PREPARED, end=1.5 if theta < 34.7 else 1.0, outputs=15)
    after = ds.sel(time=slice(1.0, None))
    speed = float(np.abs(after["velocity_x"].values[:, :, :9]).max())  # rows 0-8 of the 12 in the layer
    if theta < 34.7:
        assert speed < 5e-3
        np.testing.assert_allclose(history(ds, 4)["ratio"][-5:], np.tan(np.radians(theta)), rtol=0.02)
    else:
        assert float(np.abs(ds["velocity_x"].isel(time=-1).values[:, :9]).max()) > 0.5  # the bulk slides


@pytest.mark.parametrize("lateral", [True, False])
def test_infinite_slope_at_rest_with_first_order_faces_balanced_along_the_slope(lateral):
    """``numerics.lateral_balance`` on the 10 degree slope with well-balanced first-order acoustic faces and
    a drag until 0.5 s: the shear stress jump ``-rho g_x dy`` across the faces is a stationary wave too,
    so after the release the bulk comes to rest (measured at 1 s: 1.5e-7 to 1.3e-6 m/s in rows 0-10,
    falling) with ``tau/sigma_yy = tan 10``.  Balancing only the weight along y leaves the cells at a
    steady ``u_x`` of 6-9e-4 m/s that cancels that jump in the face velocity (docs/piles.md)."""
    from hertzflow.analysis.slope import history, inclined_layer

    case, _ = _pile_material()
    ds = inclined_layer(case, 10.0, PREPARED + ['numerics.reconstruction="godunov"', f"numerics.lateral_balance={str(lateral).lower()}"],
                        end=1.0, outputs=4)
    bulk = np.abs(ds.velocity_x.values[:, :, :11]).max((1, 2))  # rows 0-10 of the 12 in the layer
    if lateral:
        assert bulk[-1] < 1e-5 and bulk[-1] < 0.3 * bulk[-2]  # at rest, and still slowing
        np.testing.assert_allclose(history(ds, 4)["ratio"][-1], np.tan(np.radians(10.0)), rtol=2e-3)
    else:
        assert bulk[-1] > 3e-4


def test_infinite_slope_bulk_comes_to_rest_with_loose_grain_relaxation():
    """With the surface cells' distortion relaxed (``relaxation.loose_grains``) the bulk of the 10 degree
    slope comes to rest on the no-slip floor, and its shear stress balances the weight: ``tau/sigma_yy =
    tan 10`` (measured: 0.177; speed 5e-6 to 1e-4 m/s at the fourth row after 1 s).  The two surface rows, out
    of contact, keep creeping at 0.1-0.18 m/s (nothing but the scheme's dissipation holds them)."""
    from hertzflow.analysis.slope import history, inclined_layer

    case, _ = _pile_material()
    ds = inclined_layer(case, 10.0, ["relaxation.loose_grains=true"], end=1.0, outputs=10)
    last = ds.isel(time=-1)
    assert float(np.abs(last["velocity_x"].values[:, :9]).max()) < 2e-2  # rows 0-8 of the 12 in the layer
    h = history(ds, 3)
    assert h["speed"][-1] < 1e-3  # from 3e-2 at 0.05 s: a decaying elastic oscillation
    np.testing.assert_allclose(h["ratio"][-3:], np.tan(np.radians(10.0)), rtol=0.03)
    assert abs(h["anisotropy"][-1] - 1.0) < 0.01


def test_level_layer_of_the_slope_helper_stays_at_rest():
    """``analysis.slope.inclined_layer`` at 0 degrees is the well-balanced layer: at rest, and its
    distortion stays isotropic.  Its scale drifts from the density (Rusanov's dissipation diffuses
    ``A = s(y) I`` along the depth: measured 1.8e-4 in 0.05 s), which the energy does not see."""
    from hertzflow.analysis.slope import history, inclined_layer

    case, _ = _pile_material()
    ds = inclined_layer(case, 0.0, end=0.1, outputs=2)
    h = history(ds, 5)
    assert np.max(h["speed"]) < 1e-9
    np.testing.assert_allclose(h["anisotropy"], 1.0, atol=1e-12)
    assert 0.0 < np.max(np.abs(h["volume_error"])) < 1e-3


def _friction_column(mu, floor, alphas, u):
    """One column of cells (x periodic, 1 wide) with volume fractions ``alphas`` (bottom first) and
    tangential velocities ``u``, and the scheme of ``relaxation.loose_friction = mu``."""
    import dataclasses

    from hertzflow.numerics.step import Scheme

    eq = Hyperelastic(material=MAT, gravity=(0.0, -9.81), dim=2, gravity_on=True)
    a = np.asarray(alphas, float)[None, :]
    rho = MAT.grain_density * a
    s = np.sqrt(a / MAT.critical_volume_fraction)
    q = np.stack([rho, rho * np.asarray(u, float)[None, :], np.zeros_like(rho), s, 0 * s, 0 * s, s])
    scheme = dataclasses.replace(Scheme(), loose_friction=mu, friction_axis=1, friction_side=-1, friction_floor=floor)
    return eq, scheme, jnp.asarray(q)


def test_loose_friction_is_coulomb_and_conserves_momentum():
    """``relaxation.loose_friction``: a loose cell (out of contact) sliding on grains in contact loses
    ``mu rho g dt`` of momentum per unit volume, and the cell below gains it; a long step stops the
    relative motion exactly (no reversal); grains in contact, or above a dilute cell, feel nothing."""
    from hertzflow.numerics.step import loose_friction

    mu, dt = 0.5, 1e-3
    eq, scheme, q = _friction_column(mu, False, [0.62, 0.62, 0.5, 0.5, 0.1, 0.05], [0.0, 0.0, 1.0, 0.5, 2.0, 3.0])
    out = np.asarray(loose_friction(scheme, eq, q, dt))
    q = np.asarray(q)
    dm = out[1, 0] - q[1, 0]
    f = mu * 9.81 * dt * q[0, 0]  # the Coulomb impulse of each cell's weight
    # cells 2-5 are loose: 2 slides forward on 1 (in contact), 3 lags behind 2 and is pulled, 4 slides on
    # 3; 5 sits on 4 (alpha 0.1 < alpha_c0/2): free flight.  Cells 0 and 1 are in contact.
    np.testing.assert_allclose(dm, [0.0, f[2], -f[2] - f[3], f[3] + f[4], -f[4], 0.0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(dm.sum(), 0.0, atol=1e-12 * np.abs(q[1]).sum())  # momentum conserved
    ke = lambda x: 0.5 * np.sum(x[1] ** 2 / x[0])  # noqa: E731
    assert ke(out) < ke(q)
    # a long step: the relative velocity of the pair stops, it is not reversed
    eq, scheme, q = _friction_column(mu, False, [0.62, 0.5], [0.0, 1.0])
    out = np.asarray(loose_friction(scheme, eq, q, 10.0))
    u = out[1, 0] / out[0, 0]
    np.testing.assert_allclose(u[1], u[0], rtol=1e-12)
    np.testing.assert_allclose(out[1, 0].sum(), np.asarray(q)[1, 0].sum(), rtol=1e-12)


def test_loose_friction_of_a_stack_carries_the_weight_above():
    """``relaxation.loose_load = "column"``: the friction of a loose cell on the cell below takes the weight of
    the unbroken run of loose cells from it upwards, not only its own (the same column as the test above:
    Coulomb impulses ``mu W g dt``, ``W`` the run's mass per unit volume; momentum conserved).  The run ends
    at a cell in contact or an empty one; a run standing on a dilute cell (below ``alpha_c0/2``) feels no
    friction, as before."""
    import dataclasses

    from hertzflow.numerics.step import loose_friction

    mu, dt = 0.5, 1e-3
    alphas = [0.62, 0.62, 0.5, 0.5, 0.1, 0.05, 0.0, 0.3]
    eq, scheme, q = _friction_column(mu, False, alphas, [0.0, 0.0, 1.0, 0.5, 2.0, 3.0, 0.0, 1.0])
    out = np.asarray(loose_friction(dataclasses.replace(scheme, friction_column=True), eq, q, dt))
    q = np.asarray(q)
    rho = q[0, 0]
    w = np.array([0.0, 0.0, rho[2:6].sum(), rho[3:6].sum(), rho[4:6].sum(), rho[5], 0.0, rho[7]])
    f = mu * 9.81 * dt * w
    dm = out[1, 0] - q[1, 0]
    # 2 slides forward on 1 carrying 3-5, 3 lags behind 2, 4 slides on 3; 5 is on a dilute cell (free),
    # 6 is empty and 7 rests on it (free)
    np.testing.assert_allclose(dm, [0.0, f[2], -f[2] - f[3], f[3] + f[4], -f[4], 0.0, 0.0, 0.0], rtol=1e-12,
                               atol=1e-15)
    np.testing.assert_allclose(dm.sum(), 0.0, atol=1e-12 * np.abs(q[1]).sum())
    assert f[2] > 2 * mu * 9.81 * dt * rho[2]  # more than its own weight's friction
    # gravity towards the upper end: the same runs, read the other way
    from hertzflow.numerics.step import _loose_column

    m = jnp.asarray([[5.0, 1.0, 2.0, 3.0, 0.0, 4.0, 1.0]])
    loose = m > 0.5
    loose = loose.at[0, 0].set(False)
    np.testing.assert_array_equal(_loose_column(m * loose, loose, 1, -1), [[0, 6, 5, 3, 0, 5, 1]])
    np.testing.assert_array_equal(_loose_column(m * loose, loose, 1, 1), [[0, 1, 3, 6, 0, 4, 5]])


def test_loose_support_stops_the_approach_and_conserves_momentum():
    """``relaxation.loose_support``: a loose cell falling onto grains below (or onto a no-slip floor) takes the
    velocity of what it rests on along gravity (a reduced-mass impulse, handed to the cell below: momentum
    conserved); a loose cell moving away from its support, or above a dilute cell, is left alone."""
    import dataclasses

    from hertzflow.numerics.step import loose_friction

    eq, scheme, q = _friction_column(0.0, True, [0.5, 0.62, 0.5, 0.5, 0.1, 0.05], [0.0] * 6)
    scheme = dataclasses.replace(scheme, loose_support=True)
    q = np.asarray(q).copy()
    v = np.array([-0.3, -0.1, -0.5, 0.4, -1.0, -2.0])  # vertical velocities, bottom first
    q[2] = q[0] * v
    out = np.asarray(loose_friction(scheme, eq, jnp.asarray(q), 1e-3))
    u = out[2, 0] / out[0, 0]
    # 0: loose on the floor, falling: stopped.  1: in contact.  2: loose, falling onto 1: both move together
    # (and 1 gets its momentum).  3: loose, rising off 2: free.  4: loose on 3, falling: joins it.  5: on 4
    # (alpha 0.1 < alpha_c0/2): free flight.
    m = q[0, 0]
    pair = lambda i, j: (m[i] * v[i] + m[j] * v[j]) / (m[i] + m[j])  # noqa: E731
    np.testing.assert_allclose(u, [0.0, pair(1, 2), pair(1, 2), pair(3, 4), pair(3, 4), v[5]], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(out[2, 0, 1:].sum(), q[2, 0, 1:].sum(), rtol=1e-12)  # the floor took cell 0's
    np.testing.assert_array_equal(out[1], q[1])  # nothing along the floor: no friction asked


def test_a_loose_stack_on_grains_gives_its_weight_to_its_lowest_cell():
    """``numerics.resting_weight = "stack"``: partly filled loose cells (below ``alpha_c0/2``) resting on the
    lowest loose cell of a run on grains in contact, and not moving away from the cell below, give the gravity
    impulse of their step, ``rho g dt``, to that lowest cell (whose face with the grains carries the whole run's
    weight); momentum is conserved.  A denser loose cell falls into the cell below (and breaks the chain), as do
    cells above a dilute cell or an empty one, and a cell rising off the cell below keeps its gravity."""
    from hertzflow.numerics.step import _stack_weight

    dt, g = 1e-3, 9.81
    # bottom first: 0-1 in contact; 2 the run's lowest cell; 3 (partly filled) rests on it; 4 on the dilute 3,
    # 6 on the empty 5: free.  7 in contact, 8 the lowest loose cell, 9 (dense) on it falls, 10 (partly filled)
    # rests on the falling 9: the chain is broken.  11 in contact, 12 the lowest loose cell, 13 rises off it
    alphas = [0.62, 0.62, 0.5, 0.1, 0.05, 0.0, 0.5, 0.62, 0.45, 0.5, 0.2, 0.62, 0.5, 0.2]
    v = np.array([0.0, 0.0, 0.0, -g * dt, -g * dt, 0.0, -g * dt, 0.0, 0.0, -g * dt, -g * dt, 0.0, 0.0, 0.5])
    eq, _, q = _friction_column(0.0, False, alphas, [0.0] * len(alphas))
    q = np.asarray(q).copy()
    q[2] = q[0] * v
    rho = q[0, 0]
    loose = ~np.asarray(eq.in_contact(jnp.asarray(q)))
    below = np.concatenate([[0.0], rho[:-1]])
    out = np.asarray(_stack_weight(eq, jnp.asarray(q), jnp.asarray(loose & (rho > 0)),
                                   jnp.asarray(below >= 0.3 * MAT.grain_density), 1, -1, dt))
    dm = out[2, 0] - q[2, 0]
    w = g * dt * rho
    expected = np.zeros_like(dm)
    expected[3], expected[2] = w[3], -w[3]  # its gravity taken back and given to the lowest cell
    np.testing.assert_allclose(dm, expected, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(dm.sum(), 0.0, atol=1e-12 * np.abs(q[2]).sum())
    np.testing.assert_array_equal(out[1], q[1])


def test_a_loose_cell_resting_on_a_layer_comes_to_rest_with_its_weight_on_the_face():
    """``repose.loose_cell_on_a_layer``: the shipped set's scheme (first-order acoustic faces, loose-grain
    closures) on a compacted layer with a loose cell (volume fraction 0.5, below the contact threshold 0.6) put
    on it at rest, no drag; the start throws up a little dust (0.002) onto it.  ``numerics.resting_weight =
    "stack"``: the pair and its dust have a static state, and reach it: the largest grain speed falls to 2.8e-9
    m/s by 0.5 s, about four times less every 0.05 s, and the layer's top cell carries the weight of everything
    loose above it exactly.  ``"cell"`` holds the loose cell but not its dust, which keeps it at 1.0e-5 m/s.
    The default, ``"shared"``, has no static state: the face takes half the loose cell's weight, the support
    impulses stop the rest, and the pair keeps a velocity that moves no grain (0.82 mm/s, steady from 0.2 s)."""
    out = {}
    for mode in ("stack", "cell", "shared"):
        ds = repose.loose_cell_on_a_layer("examples/repose_ballast_2d.toml", [f"numerics.resting_weight='{mode}'"])
        assert ds.attrs["status"] == "completed"
        speed = np.hypot(ds.velocity_x.values, ds.velocity_y.values)
        grains = ds.volume_fraction.values > 0.3
        out[mode] = [float(speed[k][grains[k]].max()) for k in range(len(ds.time))], ds.isel(time=-1)
    stack, last = out["stack"]
    assert stack[-1] < 1e-7 and stack[-1] < 0.1 * stack[-3]  # still falling
    dy, rho = float(ds.y[1] - ds.y[0]), last.density.values[0]
    assert rho[8] > 0.49 * 2700.0 and not last.pressure.values[0, 8] > 0 and rho[9] > 1e-3 * 2700.0  # loose, dust on it
    np.testing.assert_allclose(-float(last.stress_yy[0, 7]), 9.81 * dy * (rho[8:].sum() + 0.5 * rho[7]), rtol=1e-6)
    cell, shared = out["cell"][0], out["shared"][0]
    for steady, lo, hi in ((cell, 3e-6, 3e-5), (shared, 3e-4, 3e-3)):
        assert lo < steady[-1] < hi and abs(steady[-1] - steady[-3]) < 0.02 * steady[-1]


def test_loose_friction_on_a_noslip_floor():
    from hertzflow.numerics.step import loose_friction

    mu, dt = 0.4, 2e-3
    for floor, expected in ((True, 1.0 - mu * 9.81 * dt), (False, 1.0)):
        eq, scheme, q = _friction_column(mu, floor, [0.5, 0.0], [1.0, 0.0])
        out = np.asarray(loose_friction(scheme, eq, q, dt))
        np.testing.assert_allclose(out[1, 0, 0] / out[0, 0, 0], expected, rtol=1e-12)


@pytest.fixture(scope="module")
def dust_fall():
    """examples/dust_fall_2d.toml (a dust layer, volume fraction 0.01, falling onto the floor; 4 x 40 cells)
    with either flux between loose cells (``numerics.loose_flux``)."""
    from conftest import EXAMPLES

    return {flux: hertzflow.run(EXAMPLES / "dust_fall_2d.toml", [f'numerics.loose_flux="{flux}"'])
            for flux in ("kinetic", "acoustic")}


def test_dust_falls_onto_the_floor_as_a_sticky_pressureless_gas(dust_fall):
    """Loose grains are a pressureless gas: a uniform dust layer of height ``H`` falls freely, all at
    ``-g t``, and lands on the floor, where it stays (sticky particles: the exact solution of pressureless
    gas dynamics).  With ``s = g t^2 / 2`` the airborne dust fills ``[0, H - s]`` and the landed part
    ``s / H`` of the mass lies in the bottom cell, so the centre of mass is at
    ``((H - s)^2 / 2 + s dy / 2) / H`` and the kinetic energy is ``rho_0 (H - s) W (g t)^2 / 2`` (``W``:
    the strip's width); after ``sqrt(2 H / g)`` (0.247 s) nothing moves.  The kinetic flux between loose
    cells (``numerics.loose_flux = "kinetic"``, the example's) follows this (measured: centre of mass
    within 0.33 dy, kinetic energy within 2.2 % of its peak up to 0.21 s, none left from 0.29 s, mass
    added by the vacuum 5e-7 of the total).  The acoustic flux holds the last dust above the floor by the
    ram pressure of its collisions, falling at 0.33 m/s (``sqrt(g dy)`` = 0.31), and at 0.4 s keeps
    7.5e-3 of the peak kinetic energy (docs/piles.md, "The kinetic flux between loose cells")."""
    from hertzflow.exact.dust_fall import sticky_fall

    ke_end = {}
    for flux, ds in dust_fall.items():
        t, y = ds.time.values, ds.y.values
        dx, dy = float(ds.x[1] - ds.x[0]), float(y[1] - y[0])
        rho, v = ds.density.values, ds.velocity_y.values
        m = rho.sum(axis=(1, 2))
        ke = 0.5 * (rho * v ** 2).sum(axis=(1, 2)) * dx * dy  # J per metre of the strip
        ke_end[flux] = ke[-1] / ke.max()
        if flux != "kinetic":
            continue
        assert np.abs(m / m[0] - 1.0).max() < 1e-6  # the bound on the vacuum's mass
        zc = (rho * y[None, None, :]).sum(axis=(1, 2)) / m
        centre, exact = sticky_fall(t, 0.3, 0.01 * MAT.grain_density, ds.x.size * dx, dy)
        np.testing.assert_allclose(zc, centre, atol=0.4 * dy)
        fall = t <= 0.21
        np.testing.assert_allclose(ke[fall], exact[fall], rtol=0.0, atol=0.03 * exact.max())
        assert np.all(ke[t >= 0.29] < 1e-6 * ke.max())
    assert ke_end["kinetic"] < 1e-6
    assert ke_end["acoustic"] > 1e-3  # the hovering dust (measured 7.5e-3)


@pytest.mark.parametrize("mu", [0.69, 0.1])
def test_infinite_slope_on_a_coulomb_floor(mu):
    """A 10 degree slope (tan 10 = 0.176) on a ``friction`` floor: held statically by mu = 0.69, as on the
    no-slip floor; on mu = 0.1 the layer slides as a Coulomb block, g (sin 10 - mu cos 10) = 0.737 m/s2
    (measured 0.778: the friction takes the normal stress of the edge cell, 96 % of the weight)."""
    import copy

    from hertzflow.analysis.slope import history, inclined_layer

    case, _ = _pile_material()
    case = copy.deepcopy(case)
    case["boundary"]["y_lower"] = {"type": "friction", "coefficient": mu}
    holds = mu > np.tan(np.radians(10.0))
    # (sliding, the surface cells stop non-physically at 0.95 s: the layer is followed to 0.6 s)
    ds = inclined_layer(case, 10.0, ["relaxation.loose_grains=true"], end=1.0 if holds else 0.6, outputs=10)
    h = history(ds, 3)
    floor = ds.isel(x=0, y=0)["velocity_x"].values
    if holds:
        assert h["speed"][-1] < 1e-3 and abs(floor[-1]) < 1e-3
        np.testing.assert_allclose(h["ratio"][-3:], np.tan(np.radians(10.0)), rtol=0.03)
    else:
        mean = ((ds.density * ds.velocity_x).sum(("x", "y")) / ds.density.sum(("x", "y"))).values
        accel = np.diff(mean)[2:] / np.diff(ds.time.values)[2:]  # after the first 0.1 s
        coulomb = 9.81 * (np.sin(np.radians(10.0)) - mu * np.cos(np.radians(10.0)))
        np.testing.assert_allclose(accel, coulomb, rtol=0.07)
        assert floor[-1] > 0.4


def _late_flanks(ds, after):
    """Flank angles of the snapshots at ``t >= after`` (the issue's fit, level alpha_c0 / 2)."""
    return repose.flank_angles(ds, after)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured: the flank swings by 10 degrees over the last second (27.6-36.9, "
                   "rerun 31.5-41.6): the deposit does not settle; on first-order balanced faces it no longer swings "
                   "but creeps, 39.0 at 3 s to 31.2 at 10 s on 48 x 20, and holds at 32.0-33.1 from 3 to 10 s on "
                   "96 x 40, below the ballast range; direct-shear angles of 44.5 and 49.8 degrees end at 33-35 "
                   "there too, and on 192 x 80 the flank is at 25 degrees at 3 s (docs/piles.md)")
def test_ballast_parameter_set_gives_a_flank_of_35_to_45_degrees(tmp_path):
    """The candidate ballast set (examples/column_collapse_ballast_2d.toml, full size, 3 s; about a minute
    here, direct-shear angle 39.5 degrees): the deposit's flank, every snapshot of the last second, lies
    in the 35-45 degree range of railway ballast."""
    from conftest import EXAMPLES
    from hertzflow.analysis.hyperbolicity import direct_shear_peak
    from hertzflow.simulation import run

    sim = Simulation.from_case(EXAMPLES / "column_collapse_ballast_2d.toml")
    ratio, _ = direct_shear_peak(sim.eq.material)
    assert np.degrees(np.arctan(ratio)) == pytest.approx(39.5, abs=0.1)
    ds = run(EXAMPLES / "column_collapse_ballast_2d.toml", output=tmp_path)
    assert ds.attrs["status"] == "completed"
    flanks = _late_flanks(ds, ds.time.values[-1] - 1.0)
    assert np.all((flanks >= 35.0) & (flanks <= 45.0)), flanks


@pytest.fixture(scope="module")
def slump(tmp_path_factory):
    """examples/slump_ballast_2d.toml, full size (96 x 24 cells, 6 s; about two minutes here)."""
    from conftest import EXAMPLES
    from hertzflow.simulation import run

    return run(EXAMPLES / "slump_ballast_2d.toml", output=tmp_path_factory.mktemp("slump"))


@pytest.mark.slow
def test_ballast_slump_keeps_its_top(slump):
    """A low block (a = 0.5) fails only at its edge, as in experiments on granular columns (Lube et al.,
    Phys. Rev. E 72, 041301, 2005: final height = initial height for a < 1.15 in 2D): its top stays within
    a cell of 0.2 m, the failed grains run out beyond the block's edge, and a flank forms between them."""
    assert slump.attrs["status"] in ("completed", "settled")
    r, h = repose.deposit(slump, 1, [0.0], 0.3, time=-1)
    cell = float(slump.y.values[1] - slump.y.values[0])
    assert abs(h.max() - 0.2) < cell
    assert np.all(h[r < 0.2] > 0.2 - cell)  # the middle of the top has not moved
    assert r[h > 0.5 * cell].max() > 0.4 + 4 * cell  # the foot has run out beyond the edge (x = 0.4)
    assert np.isfinite(slump.attrs["angle_of_repose"])


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured (2026-12-24): the flank converges with the grid, to 31.0-33.7 degrees "
                   "from 2 to 6 s on 96 x 24 and 31.4-32.5 from 1 to 4 s on 192 x 48, below the ballast range and 8 "
                   "degrees below the material's direct-shear angle (39.5); direct-shear angles of 44.5 and 49.8 give "
                   "32.9-35.8 and 32.1-34.2 on 96 x 24 (44.5: 33.6-34.4 on 192 x 48); the block's face fails by shedding grains out of contact "
                   "(2-3 % of the mass, a fifth to two fifths of the momentum) while the grains in contact creep "
                   "(docs/piles.md, 'The slump of a low block')")
def test_ballast_slump_gives_a_flank_of_35_to_45_degrees(slump):
    """The angle of repose where experiments read it (examples/slump_ballast_2d.toml): the flank of a low
    block of the ballast set after slumping, every snapshot of the last second, lies in the 35-45 degree
    range of railway ballast."""
    flanks = _late_flanks(slump, slump.time.values[-1] - 1.0)
    assert np.all((flanks >= 35.0) & (flanks <= 45.0)), flanks


@pytest.fixture(scope="module")
def repose_ballast(tmp_path_factory):
    """examples/repose_ballast_2d.toml, full size (96 x 24 cells, 6 s; about four minutes here)."""
    from conftest import EXAMPLES
    from hertzflow.simulation import run

    return run(EXAMPLES / "repose_ballast_2d.toml", output=tmp_path_factory.mktemp("repose"))


def _dynamic_yield_set(loose_flux):
    """The shipped ballast set without its static yield, with ``loose_flux`` between loose cells: the set
    as shipped on 2026-12-24 (``"acoustic"``), one yield strain for grains at rest and flowing;
    docs/make_figures.dynamic_yield_set builds the same case."""
    from conftest import EXAMPLES

    case = tomllib.loads((EXAMPLES / "repose_ballast_2d.toml").read_text())
    del case["relaxation"]["static_yield_strain"]
    case["numerics"]["loose_flux"] = loose_flux
    return case


@pytest.fixture(scope="module")
def repose_dynamic(tmp_path_factory):
    """The shipped slump with one yield and the acoustic flux between loose cells (6 s; three minutes here)."""
    from hertzflow.simulation import run

    return run(_dynamic_yield_set("acoustic"), output=tmp_path_factory.mktemp("repose_dynamic"))


@pytest.mark.slow
def test_shipped_ballast_set_gives_a_flank_of_35_to_45_degrees(repose_ballast):
    """The shipped parameter set for railway ballast (examples/repose_ballast_2d.toml: a steeper energy
    yielding below its stress-ratio peak once flowing, held to a higher static yield at rest, with the
    kinetic flux between loose cells): the low block keeps its top and slumps into a flank that lies in the
    35-45 degree range of ballast in every snapshot of the last second, within 2 degrees of the slope of a
    coaxial flow at the dynamic yield, atan(q/p) = 39.0 (measured 39.3-40.4 from 5 to 6 s, still settling;
    38.9-39.4 from 7 to 8 s on these 96 x 24 cells, 37.6-38.6 on 144 x 36 and 39.5-39.7 on 192 x 48:
    docs/piles.md, "The shipped set with a static yield"), and its grains have slowed to a few mm/s."""
    from hertzflow.analysis.hyperbolicity import stress_ratio

    ds = repose_ballast
    assert ds.attrs["status"] in ("completed", "settled")
    r, h = repose.deposit(ds, 1, [0.0], 0.3, time=-1)
    cell = float(ds.y.values[1] - ds.y.values[0])
    assert abs(h.max() - 0.2) < cell and np.all(h[r < 0.2] > 0.2 - cell)
    flanks = _late_flanks(ds, ds.time.values[-1] - 1.0)
    assert np.all((flanks >= 35.0) & (flanks <= 45.0)), flanks
    sim = Simulation.from_case("examples/repose_ballast_2d.toml")
    ratio = float(np.asarray(stress_ratio(sim.eq.material, 0.62, np.array([sim.eq.yield_strain]), 2)[0])[0])
    assert np.all(np.abs(flanks - np.degrees(np.arctan(ratio))) < 2.0), (flanks, ratio)
    assert repose.grains_rms_speed(ds, 0.5 * float(ds.attrs["critical_volume_fraction"])) < 3e-3


@pytest.mark.slow
def test_kinetic_energy_left_in_the_dynamic_yield_slump_is_that_of_cells_falling_at_sqrt_g_dy(repose_dynamic):
    """What the settling criterion sees at the end of the slump of the shipped set without its static yield
    and with the acoustic flux between loose cells (the set shipped on 2026-12-24): over 90 % of the kinetic energy
    is outside the deposit, in partly filled cells above the surface, and they fall at the speed at which the
    ram pressure of their pressureless collision with the cell below, rho u^2, carries their weight over a
    cell, sqrt(g dy) (measured at 6 s: 98 % at 0.338 m/s against 0.350; 0.244 against 0.248 on the tall
    column's 192 x 80 cells; docs/piles.md, "Where the kinetic energy left is")."""
    ds = repose_dynamic
    assert ds.attrs["kinetic_energy_last_deposit"] < 0.1 * ds.attrs["kinetic_energy_last"]
    last = ds.isel(time=-1)
    ke = (0.5 * last.density * (last.velocity_x ** 2 + last.velocity_y ** 2)).values
    outside = ke * (last.volume_fraction.values < 0.5 * ds.attrs["critical_volume_fraction"])
    fall = float((outside * -last.velocity_y.values).sum() / outside.sum())
    dy = float(ds.y.values[1] - ds.y.values[0])
    assert fall == pytest.approx(np.sqrt(9.81 * dy), rel=0.05), fall


@pytest.fixture(scope="module")
def repose_dynamic_kinetic(tmp_path_factory):
    """The shipped slump with one yield and the kinetic flux between loose cells (6 s; three minutes here)."""
    from hertzflow.simulation import run

    return run(_dynamic_yield_set("kinetic"), output=tmp_path_factory.mktemp("repose_dynamic_kinetic"))


@pytest.mark.slow
def test_kinetic_loose_flux_lands_the_hovering_dust_of_the_dynamic_yield_slump(repose_dynamic, repose_dynamic_kinetic):
    """The slump of the shipped set without its static yield (one yield strain, as shipped on 2026-12-24)
    with ``numerics.loose_flux = "kinetic"`` against the acoustic flux, at 6 s
    (docs/piles.md, "The kinetic flux between loose cells"): the kinetic energy left is under a fifth of the
    acoustic flux's (measured 0.075), the vacuum treatment adds no mass (under 1e-9 of the total; 4e-7 with the
    acoustic flux), and the deposit's part is within a factor 3 of the acoustic flux's.  Most of what is left
    is still outside the deposit (measured 85 %), no longer hovering but a stream that the creeping loose
    surface cells send over the edges of the staircase flank; fed at rest and draining at its own speed, it
    falls at ``sqrt(g dy)`` (measured 0.346 m/s against 0.350 at 6 s, 0.398 at 8 s)."""
    kin, ac = repose_dynamic_kinetic, repose_dynamic
    assert kin.attrs["kinetic_energy_last_relative"] < 0.2 * ac.attrs["kinetic_energy_last_relative"]
    assert kin.attrs["vacuum_mass_added_relative"] < 1e-9 < ac.attrs["vacuum_mass_added_relative"]
    ratio = kin.attrs["kinetic_energy_last_deposit"] / ac.attrs["kinetic_energy_last_deposit"]
    assert 1 / 3 < ratio < 3, ratio
    last = kin.isel(time=-1)
    ke = (0.5 * last.density * (last.velocity_x ** 2 + last.velocity_y ** 2)).values
    outside = ke * (last.volume_fraction.values < 0.5 * kin.attrs["critical_volume_fraction"])
    assert outside.sum() > 0.5 * ke.sum()
    fall = float((outside * -last.velocity_y.values).sum() / outside.sum())
    dy = float(kin.y.values[1] - kin.y.values[0])
    assert fall == pytest.approx(np.sqrt(9.81 * dy), rel=0.15), fall


def _shipped_set_on_the_column(ballast_set=None):
    """column_collapse_ballast_2d's tall column (a = 2) with the material, relaxation and faces of a ballast
    set (a case dict; by default the shipped one, repose_ballast_2d); docs/make_figures.shipped_set_on_the_column
    builds the same case."""
    from conftest import EXAMPLES

    column = tomllib.loads((EXAMPLES / "column_collapse_ballast_2d.toml").read_text())
    shipped = ballast_set or tomllib.loads((EXAMPLES / "repose_ballast_2d.toml").read_text())
    for section in ("material", "relaxation", "numerics"):
        column[section] = shipped[section]
    return column


@pytest.mark.slow
@pytest.mark.parametrize("ballast_set, top", [("shipped", (0.31, 0.35)), ("dynamic yield", (0.29, 0.31))])
def test_shipped_ballast_set_on_the_tall_collapse_gives_a_ballast_flank(ballast_set, top, tmp_path):
    """The shipped set on the tall column (0.4 m high, 0.2 m half-width), 96 x 40 cells to 4 s (about four
    minutes here): every snapshot over 3-4 s has its flank in the 35-45 degree range of ballast, and the
    grains in contact slow down over that second, to under 1 cm/s.  With its static yield the column keeps
    more of its height (measured: top 0.328 m, flank 39.9-42.6 degrees and falling, grains at 10.5 mm/s at
    3 s and 6.1 at 4 s; docs/piles.md, "The shipped set with a static yield").  With one yield strain (the
    set as shipped on 2026-12-24) it falls to a quarter of its height: top 0.297 m, 37.4-38.5 degrees,
    4.2 mm/s; 37.1-37.8 from 4 to 8 s; on 192 x 80 the deposit's surface is the same to a cell, its fitted
    flank 33.8-34.5 at 2-5 s (docs/piles.md, "The shipped set on the tall collapse")."""
    from hertzflow.simulation import run

    case = _shipped_set_on_the_column(None if ballast_set == "shipped" else _dynamic_yield_set("acoustic"))
    ds = run(case, ["grid.cells=[96,40]", "time.end=4.0", "time.outputs=40"], output=tmp_path)
    assert ds.attrs["status"] == "completed"
    r, h = repose.deposit(ds, 1, [0.0], 0.3, time=-1)
    assert top[0] <= h.max() <= top[1], h.max()
    flanks = _late_flanks(ds, 3.0)
    assert np.all((flanks >= 35.0) & (flanks <= 45.0)), flanks
    before, after = repose.grains_rms_speed(ds, 0.3, -11), repose.grains_rms_speed(ds, 0.3)
    assert after < min(1e-2, before), (before, after)


def test_mohr_coulomb_slope_is_the_mohr_circle_through_the_slope_plane():
    """A stress at yield built from (phi, K, the slope the formula gives) has q/p = sin phi; K = 1 gives
    tan t = sin phi, and the steepest slope, t = phi, needs K = (1 + sin^2 phi) / cos^2 phi."""
    phi = np.radians(41.5)
    s = np.sin(phi)
    for K in (0.4, 0.8, 1.0, 1.5, 2.5):
        t = np.radians(float(repose.mohr_coulomb_slope(s, K)))
        snn, sss, sns = -1.0, -K, np.tan(t)  # the slope's frame: normal, along, shear
        p, q = -0.5 * (snn + sss), np.hypot(0.5 * (snn - sss), sns)
        assert q / p == pytest.approx(s, rel=1e-12)
    assert float(repose.mohr_coulomb_slope(s, 1.0)) == pytest.approx(np.degrees(np.arctan(s)), rel=1e-12)
    kmax = (1 + s ** 2) / np.cos(phi) ** 2
    assert float(repose.mohr_coulomb_slope(s, kmax)) == pytest.approx(41.5, rel=1e-9)
    assert float(repose.mohr_coulomb_slope(s, kmax * 1.01)) < 41.5 > float(repose.mohr_coulomb_slope(s, 0.99 * kmax))


@pytest.mark.parametrize("angle,K", [(31.5, 0.8), (40.0, 2.0)])
def test_flank_stress_reads_the_slope_frame_of_a_drawn_wedge(angle, K):
    """A wedge at ``angle`` drawn on a grid, with a uniform stress given in the slope's frame: the flank's
    stress comes back as its lateral ratio K, tan(angle) and q/p, over the bands below the surface."""
    import xarray as xr

    x = (np.arange(120) + 0.5) * 0.01
    y = (np.arange(60) + 0.5) * 0.01
    t = np.radians(angle)
    top = np.clip(0.5 - x * np.tan(t), 0.0, None)
    frac = np.clip((top[:, None] - (y[None, :] - 0.005)) / 0.01, 0.0, 1.0)
    snn, sss, sns = -1.0e3, -K * 1.0e3, 1.0e3 * np.tan(t)
    n, a = np.array([np.sin(t), np.cos(t)]), np.array([np.cos(t), -np.sin(t)])
    # sigma = snn n n + sss a a + sns (n a + a n)
    sig = snn * np.outer(n, n) + sss * np.outer(a, a) + sns * (np.outer(n, a) + np.outer(a, n))
    full = np.ones((1, 120, 60))
    ds = xr.Dataset({"volume_fraction": (("time", "x", "y"), 0.6 * frac[None]),
                     "stress_xx": (("time", "x", "y"), sig[0, 0] * full),
                     "stress_yy": (("time", "x", "y"), sig[1, 1] * full),
                     "stress_xy": (("time", "x", "y"), sig[0, 1] * full)},
                    coords={"time": [0.0], "x": x, "y": y})
    p, q = -0.5 * (sig[0, 0] + sig[1, 1]), np.hypot(0.5 * (sig[0, 0] - sig[1, 1]), sig[0, 1])
    f = repose.flank_stress(ds, 0.3, [(0.01, 0.03), (0.03, 0.08)], peak=q / p)
    assert f.angle == pytest.approx(angle, abs=0.5)
    assert np.all(f.cells > 5)
    # the fitted angle is within half a degree, so the frame is too
    np.testing.assert_allclose(f.lateral_ratio, K, rtol=0.05)
    np.testing.assert_allclose(f.shear_ratio, np.tan(t), rtol=0.05)
    np.testing.assert_allclose(f.stress_ratio, q / p, rtol=1e-12)
    np.testing.assert_array_equal(f.at_yield, 1.0)


def test_slump_study_gives_each_variant_the_loose_friction_of_its_direct_shear_peak():
    """examples/slump_study_2d.toml: every variant is a valid case, and its loose friction is the
    direct-shear peak of its own material (to the 3 decimals written in the file)."""
    from hertzflow import assemble
    from hertzflow.analysis.hyperbolicity import direct_shear_peak
    from hertzflow.studies import piles

    base, variants = piles.load("examples/slump_study_2d.toml")
    assert base.initial.shape == "box" and len(variants) == 7
    for name, cfg in variants:
        ratio, _ = direct_shear_peak(assemble.build_equations(cfg).material)
        assert cfg.relaxation.loose_friction == pytest.approx(ratio, abs=6e-4), name


def _heap_on_the_slump_faces(angle, end, tmp_path, case="slump_ballast_2d"):
    """A heap 0.2 m high at ``angle`` with the slump's (``case``'s) material, faces and options (96 x 24)."""
    from conftest import EXAMPLES
    from hertzflow.simulation import run

    return run(EXAMPLES / f"{case}.toml",
               ['initial.shape="heap"', f"initial.angle={angle}", "initial.height=0.2", f"time.end={end}",
                f"time.outputs={int(10 * end)}"], output=tmp_path)


def _heap_flanks_and_motion(angle, end, tmp_path, last=None, case="slump_ballast_2d"):
    """A heap on the slump's faces (``_heap_on_the_slump_faces``): its flank angles (all snapshots, or those of
    the ``last`` seconds) and how far its surface moved over the last second, in cells."""
    ds = _heap_on_the_slump_faces(angle, end, tmp_path, case=case)
    flanks = _late_flanks(ds, 0.0 if last is None else ds.time.values[-1] - last)
    return flanks, _surface_moved_in_cells(ds, 10)


def _surface_moved_in_cells(ds, snapshots):
    """How far the free surface (``alpha = 0.3``) moved over the last ``snapshots`` intervals, in cells."""
    _, h1 = repose.deposit(ds, 1, [0.0], 0.3, time=-1)
    _, h0 = repose.deposit(ds, 1, [0.0], 0.3, time=-1 - snapshots)
    return float(np.max(np.abs(h1 - h0))) / float(ds.y.values[1] - ds.y.values[0])


@pytest.mark.slow
def test_heap_below_the_slumps_angle_keeps_its_flank(tmp_path):
    """On the slump's faces (its angle of repose: 31.5 degrees), a 25 degree heap of the ballast set keeps
    its flank within a degree for 5 s, and over the last second its surface moves less than a cell
    (measured 24.6 degrees throughout, 0.13 cell; the grains creep at 0.5 mm/s and the top settles by
    1.1 cm, so the kinetic-energy criterion is not met: docs/piles.md)."""
    flanks, moved = _heap_flanks_and_motion(25.0, 5.0, tmp_path)
    assert np.all(np.abs(flanks - 25.0) < 1.0), flanks
    assert moved < 1.0  # the last second


@pytest.mark.slow
def test_heap_below_the_shipped_ballast_sets_angle_keeps_its_flank(tmp_path):
    """On the faces of examples/repose_ballast_2d.toml (its angle of repose: 39 degrees), a 30 degree heap of
    the shipped ballast set keeps its flank within a degree for 5 s, and over the last second its surface
    moves less than a cell (measured 30.0-30.1 degrees, 0.08 cell; the top settles from 0.200 to 0.193 m and
    the grains creep at 0.45 mm/s; with one yield strain 30.0 degrees, 0.56 cell, 0.189 m: docs/piles.md)."""
    flanks, moved = _heap_flanks_and_motion(30.0, 5.0, tmp_path, case="repose_ballast_2d")
    assert np.all(np.abs(flanks - 30.0) < 1.0), flanks
    assert moved < 1.0  # the last second


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured (2026-12-25): a 50 degree heap of the shipped set creeps through the "
                   "slump's 39 degrees without stopping there: 45.7 at 15 s, 40.0-40.5 at 29-30 s, 39.2 at 35 s, 37.2 at "
                   "45 s, 35.0-35.5 at 59-60 s, its grains at about 1 mm/s (docs/piles.md, 'The shipped set with a "
                   "static yield'); with one yield strain it crept through 36 to 20-25 degrees")
def test_heap_above_the_shipped_ballast_sets_angle_slumps_to_it(tmp_path):
    """A 50 degree heap of the shipped ballast set (examples/repose_ballast_2d.toml's faces) slumps within
    60 s to the slump's angle, the slope of a coaxial flow at the dynamic yield (atan(q/p) = 39.0 degrees,
    about which the slump's flank lies at 37.6-39.7 over 7-8 s on three grids): over its last second the
    flank is within 1.5 degrees of it and its surface moves less than a cell (about 20 minutes here)."""
    flanks, moved = _heap_flanks_and_motion(50.0, 60.0, tmp_path, last=1.0, case="repose_ballast_2d")
    assert np.all(np.abs(flanks - 39.0) < 1.5), flanks
    assert moved < 1.0  # the last second


@pytest.mark.slow
def test_shipped_ballast_set_keeps_its_flank_in_the_ballast_range_for_30_s(tmp_path):
    """examples/repose_ballast_2d.toml run on to 30 s: every flank of the last 20 s lies in 35-45 degrees
    (measured 38.2-39.9 from 10 to 30 s; 36.5-38.9 in a run with ten snapshots a second instead of two,
    which parts from this one after 8 s: the grid-scale slips make the late flank chaotic; with one yield
    strain, as shipped on 2026-12-24, the flank crept to 34.5-35.2 degrees at 12-28 s and 33.6 at 30 s:
    docs/piles.md, "The shipped set with a static yield"; about 10 minutes here)."""
    from conftest import EXAMPLES
    from hertzflow.simulation import run

    ds = run(EXAMPLES / "repose_ballast_2d.toml", ["time.end=30.0", "time.outputs=60"], output=tmp_path)
    flanks = _late_flanks(ds, 10.0)
    assert np.all((flanks >= 35.0) & (flanks <= 45.0)), flanks


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured (2026-12-25): continued from 8 s under a momentum drag of 5 ms decay "
                   "time, the shipped set's grains in contact keep an rms speed of 0.64 mm/s over 2 s (0.79 without "
                   "the drag), up to 10 mm/s, 78 % of their kinetic energy in the 43 of 476 cells in contact next to "
                   "a loose cell: the scheme drives its free-surface cells, and the deposit is not a static state of it "
                   "(docs/piles.md, 'The loose surface rows: memory and load')")
def test_shipped_deposit_comes_to_rest_under_a_momentum_drag(tmp_path):
    """The shipped set's slump (examples/repose_ballast_2d.toml) at 8 s, continued for 1 s under a momentum drag
    of 5 ms decay time (``[preparation]``, 200 decay times): if the deposit were a static state of the scheme and
    only inertia were left, the grains in contact would stop, rms speed under 0.01 mm/s over the last half
    second (about 8 minutes here)."""
    from conftest import EXAMPLES

    case = EXAMPLES / "repose_ballast_2d.toml"
    run_case = Simulation.from_case(case, ["time.end=8.0", "time.outputs=8"])
    run_case.run(output=tmp_path / "slump")
    q8 = np.load(tmp_path / "slump" / "repose_ballast_2d.checkpoint.npz")["q"]
    sim = Simulation.from_case(case, ["preparation.damping_time=0.005", "preparation.until=1.0", "time.end=1.0",
                                      "time.outputs=10", "time.stop_kinetic_energy=1e-30"])
    sim.initial_state = lambda: jnp.asarray(q8)
    ds = sim.run()
    rms = [repose.contact_speed(ds, k)[0] for k in range(5, 11)]
    assert max(rms) < 1e-5, rms


DRAG_BELOW_A_STEP = ["preparation.damping_time=0.00005", "time.stop_kinetic_energy=1e-30"]


@pytest.mark.slow
def test_a_flat_layer_settles_under_a_drag_shorter_than_a_time_step():
    """The control of the deposit's test below: a flat layer of the shipped set (16 x 24 cells, periodic across)
    whose density is perturbed by 1e-3 (``repose.layer_with_density_noise``), run under a momentum drag of
    0.05 ms decay time (below the 0.13 ms step, the slowest dynamics of the scheme), settles towards its
    equilibrium: the median unbalanced force of its cells in contact below the top row (``repose.unbalanced_force``)
    falls from 4.9 g to below 5e-3 g in 0.5 s, and keeps falling over the last 0.3 s (measured 4.9 g, 0.012 g
    at 0.1 s, 0.0021 g at 0.5 s; at equilibrium 5e-7 g; docs/piles.md, "The deposit under a drag shorter than a
    time step")."""
    from conftest import EXAMPLES

    case = EXAMPLES / "repose_ballast_2d.toml"
    layer = ["grid.cells=[16,24]", "grid.upper=[0.2,0.3]", "boundary.x_lower='periodic'",
             "boundary.x_upper='periodic'", "initial={type='body', shape='layer', height=0.2}"]
    q0, q = repose.layer_with_density_noise(case, layer)

    def below_top(state):
        snap, acc = repose.unbalanced_force(case, state, layer)
        contact = snap.pressure.values > 0.0
        return float(np.median(acc[contact & ~repose.column_tops(contact)]))

    assert below_top(q0) < 1e-5
    start = below_top(q)
    assert start > 1.0
    ds, eq = repose.run_from(case, q, layer + DRAG_BELOW_A_STEP + ["preparation.until=0.5", "time.end=0.5",
                                                                   "time.outputs=5"])
    force = [below_top(repose.conserved_state(eq, ds.isel(time=k))) for k in (2, 3, 4, 5)]
    assert force[-1] < 5e-3 and np.all(np.diff(force) < 0), force


def test_infinite_slope_of_the_shipped_set_is_a_static_state_under_a_drag_shorter_than_a_time_step():
    """A flat surface on a slope has a static state of the scheme: the shipped set's infinite slope at 30 degrees
    (``slope.inclined_simulation``, 4 x 24 cells, 0.2 m deep, with ``lateral_balance`` and
    ``numerics.resting_weight = "stack"``), prepared for 1.5 s under a 5 ms drag, stays balanced for 0.5 s under
    the drag shorter than a step: the median unbalanced force below its top row is below 1e-5 g and in its top row
    (with the dust on it) below 1e-4 g, and its shear stress is ``tan 30`` of the normal one to 1e-4 (measured
    5.6e-6 g, 1.4e-5 g, 0.577338; without ``"stack"`` the top cell and its dust, 0.059, fall along gravity at
    0.044 g, half the dust's weight over the pair's mass: docs/piles.md, "The deposit under a drag shorter than a
    time step")."""
    from conftest import EXAMPLES
    from hertzflow.analysis.slope import inclined_simulation

    case = EXAMPLES / "repose_ballast_2d.toml"
    over = ["numerics.lateral_balance=true", "numerics.resting_weight='stack'", "time.stop_kinetic_energy=1e-30"]

    def build(c, o):
        return inclined_simulation(c, 30.0, o, cells=24, height=0.2, depth=0.3, width=0.05)

    sim = build(case, over + ["preparation.damping_time=0.005", "preparation.until=1.5", "time.end=1.5",
                              "time.outputs=1"])
    q = repose.conserved_state(sim.eq, sim.run().isel(time=-1))
    ds, eq = repose.run_from(case, q, over + DRAG_BELOW_A_STEP + ["preparation.until=0.5", "time.end=0.5",
                                                                  "time.outputs=1"], build)
    snap, acc = repose.unbalanced_force(case, repose.conserved_state(eq, ds.isel(time=-1)), over, build=build)
    contact = snap.pressure.values > 0.0
    top = repose.column_tops(contact)
    assert np.median(acc[contact & ~top]) < 1e-5 and np.median(acc[top]) < 1e-4
    ratio = -snap.stress_xy.values[:, 2:14] / snap.stress_yy.values[:, 2:14]
    np.testing.assert_allclose(ratio, np.tan(np.radians(30.0)), rtol=1e-4)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured (2026-12-25): the 30 degree heap of the shipped set (with the lateral "
                   "balance, 'stack' and lateral_walls) creeps at 0.11 mm/s at 3 s; under the drag shorter than a step "
                   "the median unbalanced force of its cells in contact away from its staircase surface grows from "
                   "0.0034 g to 0.09 g in 0.5 s, where the infinite slope at the same angle stays at 6e-6 g "
                   "(docs/piles.md, 'The deposit under a drag shorter than a time step'); with numerics.static_band "
                   "= 0.5 it comes to rest without drag (test below), but continued from 10 s under this drag its "
                   "force still grows, from 1e-4 g to 0.014-0.018 g ('A dead band of the face velocity')")
def test_heap_below_the_shipped_sets_angle_settles_under_a_drag_shorter_than_a_time_step(tmp_path):
    """A 30 degree heap of the shipped set (9 degrees below its slump's angle) with the balanced faces' static-state
    options, run for 3 s and continued for 0.5 s under the drag shorter than a step, settles as the infinite slope
    at 30 degrees does: the median unbalanced force of its cells in contact not next to a loose cell is below
    1e-3 g at the end (about 1.5 minutes here)."""
    from conftest import EXAMPLES

    case = EXAMPLES / "repose_ballast_2d.toml"
    heap = ['initial.shape="heap"', "initial.angle=30.0", "initial.height=0.2", "numerics.lateral_balance=true",
            "numerics.resting_weight='stack'", "numerics.lateral_walls=true"]
    Simulation.from_case(case, heap + ["time.end=3.0", "time.outputs=3"]).run(output=tmp_path)
    q = np.load(tmp_path / "repose_ballast_2d.checkpoint.npz")["q"]
    ds, eq = repose.run_from(case, q, heap + DRAG_BELOW_A_STEP + ["preparation.until=0.5", "time.end=0.5",
                                                                  "time.outputs=1"])
    snap, acc = repose.unbalanced_force(case, repose.conserved_state(eq, ds.isel(time=-1)), heap)
    contact, surface = repose.surface_contact(snap)
    assert np.median(acc[contact & ~surface]) < 1e-3


def _heap_with_a_dead_band(angle):
    """The overrides of a heap of ``angle`` degrees of the shipped set with ``numerics.static_band = 0.5``, ``"stack"``
    and ``lateral_walls``, run without the settling stop (docs/piles.md, "A dead band of the face velocity")."""
    return ['initial.shape="heap"', f"initial.angle={angle}", "initial.height=0.2", "numerics.resting_weight='stack'",
            "numerics.lateral_walls=true", "numerics.static_band=0.5", "time.stop_kinetic_energy=1e-30"]


@pytest.mark.slow
def test_heap_below_the_shipped_sets_angle_comes_to_rest_with_a_dead_band_of_the_face_velocity(tmp_path):
    """With ``numerics.static_band = 0.5`` (and the balanced faces' static-state options of the test above), the
    30 degree heap of the shipped set comes to rest where it creeps without: over 10 s the rms speed of its grains
    in contact falls below 0.01 mm/s and below 0.3 of its value at 1 s (measured 0.033 and 0.0057 mm/s; without
    the band 0.16 mm/s at 1 s and 0.072 at 10 s), their kinetic energy falls below 1e-6 of the run's peak (2.5e-8;
    4.1e-6 without), and no near-vacuum cell beside the rested free faces runs away (below 50 m/s in every
    snapshot; measured at most 26 m/s, 150-180 m/s without ``BAND_HOLD``). The dust falling off the staircase at
    sqrt(g dy) keeps the whole heap's kinetic energy above the settling criterion (docs/piles.md, "A dead band of
    the face velocity"; about 4 minutes here)."""
    from conftest import EXAMPLES

    case = EXAMPLES / "repose_ballast_2d.toml"
    heap = _heap_with_a_dead_band(30.0)
    ds = Simulation.from_case(case, heap + ["time.end=10.0", "time.outputs=10"]).run(output=tmp_path)
    rms = [repose.contact_speed(ds, k)[0] for k in range(1, 11)]
    assert rms[-1] < 1e-5 and rms[-1] < 0.3 * rms[0], rms
    cell = float(ds.x[1] - ds.x[0]) * float(ds.y[1] - ds.y[0])
    left = repose.kinetic_energy_left(ds, 0.3, cell)
    assert left["kinetic_energy_last_contact_relative"] < 1e-6, left
    speed = np.hypot(ds.velocity_x, ds.velocity_y).where(ds.volume_fraction < 1e-3)
    assert float(speed.max()) < 50.0


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured (2026-12-25): with numerics.static_band = 0.5 a 60 degree heap of the "
                   "shipped set does not slump: its fitted flank stays at 59.5-65.5 degrees over 20 s. Its faces rest, "
                   "and the static yield lets the stress ratio reach q/p = 1.01, a tension that holds it; with a static "
                   "yield of 0.0401 (q/p 0.81) it fails towards 40 degrees, but then the 30 degree heap creeps "
                   "(docs/piles.md, 'A dead band of the face velocity')")
def test_heap_above_the_shipped_sets_angle_slumps_with_a_dead_band_of_the_face_velocity(tmp_path):
    """The other half of the pile-stability case with the dead band that brings the 30 degree heap to rest (test
    above): a 60 degree heap of the shipped set, with the same options, slumps over 20 s to within 3 degrees of
    the slump's 39 (about 6 minutes here)."""
    from conftest import EXAMPLES

    case = EXAMPLES / "repose_ballast_2d.toml"
    heap = _heap_with_a_dead_band(60.0)
    ds = Simulation.from_case(case, heap + ["time.end=20.0", "time.outputs=20"]).run(output=tmp_path)
    flank = repose.angle_of_repose(*repose.deposit(ds, 1, [0.0], 0.3, time=-1)).angle
    assert abs(flank - 39.0) < 3.0, flank


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured (2026-12-25): under the drag shorter than a step, with the lateral "
                   "balance, numerics.resting_weight = 'stack' and lateral_walls, the median unbalanced force of the "
                   "deposit's cells in contact away from its surface grows from 0.0028 g to 0.028 g at 0.1 s and 0.039 "
                   "g at 1 s (0.060 g without the options); next to a loose cell it stays at 0.03-0.05 g: no static "
                   "state of the scheme is near the deposit (docs/piles.md, 'The deposit under a drag shorter than a "
                   "time step')")
def test_shipped_deposit_settles_under_a_drag_shorter_than_a_time_step(tmp_path):
    """The shipped set's slump at 8 s, continued for 0.5 s under the drag of the flat layer's test above (with the
    static-state options of the balanced faces), settles as the layer does: the median unbalanced force of its
    cells in contact not next to a loose cell falls below its value at 8 s (about 5 minutes here)."""
    from conftest import EXAMPLES

    case = EXAMPLES / "repose_ballast_2d.toml"
    Simulation.from_case(case, ["time.end=8.0", "time.outputs=8"]).run(output=tmp_path / "slump")
    q8 = np.load(tmp_path / "slump" / "repose_ballast_2d.checkpoint.npz")["q"]
    options = ["numerics.lateral_balance=true", "numerics.resting_weight='stack'", "numerics.lateral_walls=true"]

    def away_from_surface(state):
        snap, acc = repose.unbalanced_force(case, state, options)
        contact, surface = repose.surface_contact(snap)
        return float(np.median(acc[contact & ~surface]))

    ds, eq = repose.run_from(case, q8, options + DRAG_BELOW_A_STEP + ["preparation.until=0.5", "time.end=0.5",
                                                                      "time.outputs=5"])
    start, end = away_from_surface(q8), away_from_surface(repose.conserved_state(eq, ds.isel(time=-1)))
    assert end < start, (start, end)


@pytest.mark.slow
def test_heap_above_the_slumps_angle_slumps_to_it(slump, tmp_path):
    """A 50 degree heap of the ballast set on the slump's faces slumps, over 20 s, to the slump's own angle:
    over its last second the flank is within 1.5 degrees of the block's final flank, and its surface
    moves less than a cell (measured 31.8-32.1 against 31.4; a creep, not an avalanche: 42.8 degrees at
    5 s, 34.8 at 10 s; about 5 minutes here)."""
    flanks, moved = _heap_flanks_and_motion(50.0, 20.0, tmp_path, last=1.0)
    assert np.all(np.abs(flanks - slump.attrs["angle_of_repose"]) < 1.5), (flanks, slump.attrs["angle_of_repose"])
    assert moved < 1.0  # the last second


@pytest.mark.parametrize("floor", ["noslip", "wall"])
def test_lateral_walls_carry_the_half_cell_of_the_lateral_stress_gradients(floor):
    """``numerics.lateral_walls``: with the lateral balance, a floor takes the half cell of the lateral stress
    gradients between it and its cells' centres, ``t_wall = t_cell + (dy/2) (d sigma_iy/dx + rho g_i)``, as it
    takes the half cell of the weight: the floor row's update changes by ``-X_i/2``, ``X_i = d sigma_ix/dx``, in
    the normal component on any wall (the side walls too, with ``X_x = d sigma_xy/dy``) and in the tangential
    one on a no-slip floor only (a free-slip wall carries no shear), and nowhere else.  On the shipped slump's
    deposit at rest the floor row otherwise accelerates at a median 0.11 g (docs/piles.md, "The weight of a loose
    cell on its support")."""
    import dataclasses

    from hertzflow.numerics.boundaries import pad
    from hertzflow.numerics.step import GHOSTS, _lateral_terms, face_kinds, flux_divergence

    sim = Simulation.from_case("examples/repose_ballast_2d.toml", [
        "grid.cells=[8, 5]", "grid.upper=[0.1, 0.0625]", "initial.shape='layer'", "initial.height=0.05",
        f"boundary.y_lower='{floor}'", "relaxation.loose_support=false", "relaxation.loose_friction=0"])
    eq, faces, dx = sim.eq, sim.faces, tuple(sim.grid.dx)
    q = np.array(sim.initial_state())
    x = np.asarray(sim.grid.mesh()[0])
    q[eq.a_index(0, 1)] = q[eq.a_index(0, 0)] * 0.02 * np.sin(2 * np.pi * x / 0.1)  # a shear varying along x
    q = jnp.asarray(q)
    assert bool(np.all(np.asarray(eq.in_contact(q))[:, :4])) and not np.any(np.asarray(eq.in_contact(q))[:, 4])
    on = dataclasses.replace(sim.scheme, lateral_walls=True)
    rhs = {s.lateral_walls: np.asarray(flux_divergence(s, eq, faces, q, 0.0, 1e-4, dx)[0]) for s in (sim.scheme, on)}
    (Xs, _), (X, _) = _lateral_terms(eq, pad(eq, faces, eq.to_primitive(q), 0.0, GHOSTS), dx, face_kinds(faces))
    change = rhs[True] - rhs[False]
    for i in range(2):
        expected = np.zeros_like(change[1 + i])
        if i == 1 or floor == "noslip":
            expected[:, 0] = -0.5 * np.asarray(X[i])[:, 1]  # the floor row
        if i == 0:  # the side walls (free slip): their normal component, X_x = d sigma_xy/dy
            expected[0, :4] += -0.5 * np.asarray(Xs[0])[1, :4]  # where the edge cell is in contact
            expected[-1, :4] += -0.5 * np.asarray(Xs[0])[-2, :4]
        np.testing.assert_allclose(change[1 + i], expected, rtol=1e-9, atol=1e-9 * np.abs(rhs[False][1 + i]).max())
    assert np.abs(np.asarray(X[0])[:, 1]).max() > 0 and np.abs(np.asarray(X[1])[:, 1]).max() > 0
    np.testing.assert_array_equal(np.delete(change, [1, 2], axis=0), 0.0)
