"""Property-based tests (hypothesis) of the physics kernels and of input validation."""
import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from conftest import EXAMPLES
from hertzflow.equations.compaction_euler import CompactionEuler
from hertzflow.io.config import CaseError, load_case
from hertzflow.materials import HertzMaterial, thermo
from hertzflow.numerics.fluxes import FLUXES

MAT = HertzMaterial.from_grains(2700.0, 0.05, 5e10, 0.25, 0.6, gruneisen=0.8)
EQ = {e: CompactionEuler(material=MAT, gravity=(0.0,), dim=1, energy=e) for e in ("barotropic", "full")}
SETTINGS = settings(max_examples=60, deadline=None)

alphas = st.floats(0.05, 0.97)
# no speeds near the subnormal range: XLA:CPU flushes subnormals to zero, so a velocity of 1e-309 m/s
# (from a momentum that is still normal) is 0 inside the flux, while the exact flux takes the momentum as
# it is (found on CI: the acoustic flux at u = 1.1e-309)
speeds = st.floats(-300.0, 300.0).filter(lambda u: u == 0.0 or abs(u) > 1e-290)
thermal = st.floats(0.0, 1e7)


def _state(eq, alpha, u, pth):
    w = [np.array([2700.0 * alpha]), np.array([u])] + ([np.array([pth])] if eq.full else [])
    return eq.to_conserved(jnp.asarray(np.stack(w)))


@SETTINGS
@given(alphas, thermal)
def test_pressure_and_squared_sound_speed_non_negative(alpha, pth):
    rho = jnp.asarray([2700.0 * alpha])
    p, c2 = thermo.cold_pressure_and_stiffness(MAT, rho)
    assert p[0] >= 0 and c2[0] >= 0
    q = _state(EQ["full"], alpha, 0.0, pth)
    assert EQ["full"].pressure(q)[0] >= p[0] - 1e-9 * abs(p[0]) and EQ["full"].sound_speed(q)[0] >= 0


@SETTINGS
@given(st.floats(0.05, 0.6))
def test_loose_grains_are_exactly_energy_free(alpha):
    rho = jnp.asarray([2700.0 * alpha])
    assert float(thermo.cold_energy(MAT, rho)[0]) == 0.0
    p, c2 = thermo.cold_pressure_and_stiffness(MAT, rho)
    assert float(p[0]) == 0.0 and float(c2[0]) == 0.0


@SETTINGS
@given(st.sampled_from(sorted(set(FLUXES) - {"acoustic"})), st.sampled_from(["barotropic", "full"]), alphas, speeds, thermal,
       alphas, speeds, thermal)
def test_numerical_flux_consistency_and_mirror_symmetry(name, energy, a1, u1, p1, a2, u2, p2):
    eq = EQ[energy]
    ql, qr = _state(eq, a1, u1, p1), _state(eq, a2, u2, p2)
    f = FLUXES[name]
    np.testing.assert_allclose(f(eq, ql, ql, 0), eq.flux(ql, 0), rtol=1e-12, atol=1e-9)
    mirror = jnp.asarray([1.0, -1.0] + ([1.0] if eq.full else []))[:, None]
    # reflecting x -> -x swaps the sides and flips momentum and the mass/energy fluxes
    f_ref = f(eq, mirror * qr, mirror * ql, 0)
    np.testing.assert_allclose(f_ref, -mirror * f(eq, ql, qr, 0), rtol=1e-11, atol=1e-6)


def _granular_state(eq, alpha, u, v, shear):
    A = (alpha / 0.6) ** 0.5 * np.array([[1.0, shear], [0.3 * shear, 1.0 - 0.5 * shear]])
    rho = 2700.0 * alpha
    return jnp.asarray(np.concatenate([[rho, rho * u, rho * v], A.ravel()]))[:, None]


shears = st.floats(-0.12, 0.12)
_JIT = {}


def _jitted(name):
    """The flux ``name`` along x, compiled once (eager calls would dominate the test's time)."""
    if name not in _JIT:
        _JIT[name] = jax.jit(lambda eq, ql, qr: FLUXES[name](eq, ql, qr, 0))
    return _JIT[name]


#: the granular model's fluxes, and the acoustic flux with ``numerics.loose_flux = "kinetic"``
GRANULAR_FLUXES = sorted(FLUXES) + ["acoustic+kinetic"]


@SETTINGS
@given(st.sampled_from(GRANULAR_FLUXES), alphas, speeds, speeds, shears, alphas, speeds, speeds, shears)
@example("acoustic", 0.5, 4.268511867728395e-247, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0)  # found on CI: Z_L u_L underflowed
@example("hll", 0.5, 3.6066340401769005e-239, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0)  # found on CI: s_R F underflowed
@example("acoustic", 0.5, 0.0, 0.0, 0.0, 0.25, 0.0, 1.0, 0.0)  # found on CI: u*_n = 0 took the right side's A
@example("acoustic+kinetic", 0.3, 0.0, 1.0, 0.0, 0.2, 0.0, -2.0, 0.1)  # loose, u_n = 0 on both: A moves along
@example("acoustic+kinetic", 0.3, 1.0, 0.5, 0.0, 0.2, -2.0, 0.0, 0.1)  # loose, colliding
def test_granular_flux_consistency_and_mirror_symmetry(name, a1, u1, v1, g1, a2, u2, v2, g2):
    """Every flux of the granular model, on sheared 2D states in and out of contact: ``F(q, q)`` is the
    exact flux, and reflecting ``x -> -x`` (``Hyperelastic.mirror``) swaps the sides and flips the flux."""
    import dataclasses

    from hertzflow.equations.hyperelastic import Hyperelastic
    from hertzflow.materials.granular import GranularMaterial

    eq = Hyperelastic(material=GranularMaterial.from_grains(2700.0, 0.05, 5e10, 0.25, 0.6, threshold_drop=0.04,
                                                            shear_scale=0.1), gravity=(0.0, 0.0), dim=2)
    if name == "acoustic+kinetic":
        eq, name = dataclasses.replace(eq, loose_flux="kinetic"), "acoustic"
    ql, qr = _granular_state(eq, a1, 0.1 * u1, 0.1 * v1, g1), _granular_state(eq, a2, 0.1 * u2, 0.1 * v2, g2)
    f = _jitted(name)
    scale = float(np.abs(eq.flux(ql, 0)).max() + np.abs(eq.flux(qr, 0)).max())
    np.testing.assert_allclose(f(eq, ql, ql), eq.flux(ql, 0), rtol=1e-11, atol=1e-12 * scale)
    flip = eq.mirror(jnp.ones((eq.nvar, 1)), 0)
    np.testing.assert_allclose(f(eq, flip * qr, flip * ql), -flip * f(eq, ql, qr), rtol=1e-10, atol=1e-11 * scale)


KEYS = {
    "material.young_modulus": st.floats(-1e12, 0.0),
    "material.grain_density": st.floats(-1e4, 0.0),
    "material.critical_volume_fraction": st.one_of(st.floats(-5.0, 0.0), st.floats(1.0, 5.0)),
    "time.cfl": st.one_of(st.floats(-1.0, 0.0), st.floats(1.0001, 10.0)),
    "time.end": st.floats(-1.0, 0.0),
    "initial.left.volume_fraction": st.one_of(st.floats(-1.0, 0.0), st.floats(1.0, 3.0)),
}


@SETTINGS
@given(st.sampled_from(sorted(KEYS)).flatmap(lambda k: st.tuples(st.just(k), KEYS[k])))
def test_out_of_range_values_are_named_in_one_line(item):
    key, value = item
    try:
        load_case(EXAMPLES / "riemann_1d.toml", {key: value})
    except CaseError as err:
        msg = str(err)
        assert key in msg and "\n" not in msg
    else:
        raise AssertionError(f"{key} = {value} was accepted")


# -- malformed case files and command lines, through the command line ---------------------
import copy  # noqa: E402
import tomllib  # noqa: E402

import tomli_w  # noqa: E402
from hypothesis import HealthCheck  # noqa: E402

from hertzflow import cli  # noqa: E402

BASE = tomllib.loads((EXAMPLES / "riemann_1d.toml").read_text())


def _paths(d, prefix=()):
    for k, v in d.items():
        yield prefix + (k,)
        if isinstance(v, dict):
            yield from _paths(v, prefix + (k,))


PATHS = [p for p in _paths(BASE) if p[0] not in ("description",)]
BAD_VALUES = st.one_of(st.text(min_size=1, max_size=8).filter(lambda s: not s.strip().lstrip("-").replace(".", "").isdigit()),
                       st.lists(st.text(max_size=3), min_size=2, max_size=3), st.just({"nested": 1}))


def _mutate(data, kind, path, value):
    d = copy.deepcopy(data)
    node = d
    for k in path[:-1]:
        node = node[k]
    if kind == "drop":
        if path in (("description",),) or path[0] in ("numerics", "boundary") or path[-1] in ("position", "velocity", "outputs", "cfl", "energy"):
            return None  # optional keys: dropping them is valid
        del node[path[-1]]
    elif kind == "unknown":
        node = node if isinstance(node.get(path[-1]), dict) is False else node[path[-1]]
        node["no_such_key"] = 1
    else:
        if isinstance(node[path[-1]], dict) or path[-1] in ("name", "description"):
            return None
        node[path[-1]] = value
    return d


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from(["drop", "unknown", "retype"]), path=st.sampled_from(PATHS), value=BAD_VALUES)
def test_malformed_case_files_exit_2_with_one_line(tmp_path_factory, capsys, kind, path, value):
    data = _mutate(BASE, kind, path, value)
    if data is None:
        return
    d = tmp_path_factory.mktemp("case")
    f = d / "case.toml"
    f.write_text(tomli_w.dumps(data))
    out = d / "out"
    code = cli.main(["run", str(f), "-o", str(out), "-q"])
    err = capsys.readouterr().err
    assert code == 2, (kind, path, value, err)
    assert err.count("\n") == 1 and err.startswith("hertzflow: error: ") and "Traceback" not in err
    assert not out.exists(), "nothing may be computed or written"


ARGS = st.lists(st.sampled_from(["run", "cases", "plot", "convergence", "--set", "x", "a.b", "=", "--cells", "-o",
                                 "--restart", "--bogus", "grid.cells=[", "time.cfl=abc", "--quiet"]), min_size=1, max_size=5)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(argv=ARGS)
def test_random_command_lines_never_trace_back(capsys, argv):
    try:
        code = cli.main(argv)
    except SystemExit as e:  # argparse: --help or an error
        code = e.code
    err = capsys.readouterr().err
    assert "Traceback" not in err
    if code not in (0, None):
        assert code == 2 and err.count("\n") == 1, (argv, err)
