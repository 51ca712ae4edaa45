"""Pressure and sound speed derived by autodiff against the closed forms of model.md §1."""
import jax.numpy as jnp
import numpy as np
import pytest

from hertzflow.materials import HertzMaterial, IdealGas, thermo
from hertzflow.materials import grains

BALLAST = dict(grain_density=2700.0, grain_diameter=0.05, young_modulus=5e10, poisson_ratio=0.25)


def test_k_from_grains():
    K = 5e10 * np.sqrt(0.05) / (3 * (1 - 0.25**2))
    m = 2700 * np.pi * 0.05**3 / 6
    k = 0.4 * K * 0.05**2.5 / m
    assert grains.contact_coefficient(**BALLAST) == pytest.approx(k, rel=1e-14)
    mat = HertzMaterial.from_grains(**BALLAST, critical_volume_fraction=0.6)
    assert mat.k == pytest.approx(k, rel=1e-14)


@pytest.mark.parametrize("alpha_c", [0.55, 0.6, 0.64])
def test_hertz_pressure_and_sound_speed_closed_forms(alpha_c):
    mat = HertzMaterial.from_grains(**BALLAST, critical_volume_fraction=alpha_c)
    alpha = np.linspace(alpha_c * 0.9, 0.95, 301)
    rho = jnp.asarray(2700.0 * alpha)
    p, c2 = thermo.cold_pressure_and_stiffness(mat, rho)
    d = np.maximum(1 - alpha_c / alpha, 0)
    rho_c = 2700.0 * alpha_c
    np.testing.assert_allclose(p, 2.5 * mat.k * rho_c * d**1.5, rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(c2, 3.75 * mat.k * np.sqrt(d) * (1 - d) ** 2, rtol=1e-12, atol=1e-9)
    # sonic vacuum below alpha_c: exactly zero, and finite derivatives
    assert np.all(np.asarray(p)[alpha < alpha_c] == 0) and np.all(np.isfinite(c2))


def test_continuum_speed_equals_chain_long_wave_speed():
    mat = HertzMaterial.from_grains(**BALLAST, critical_volume_fraction=0.6)
    K = grains.hertz_constant(5e10, 0.25, 0.05)
    m = grains.grain_mass(2700.0, 0.05)
    # rel 1e-10: delta = 1 - rho_c v cancels at small forces (round-off ~ eps/delta)
    for F0 in (1.0, 1e2, 1e4, 1e6):
        delta = (F0 / K) ** (2 / 3) / 0.05
        rho = 2700.0 * 0.6 / (1 - delta)
        _, c2 = thermo.cold_pressure_and_stiffness(mat, jnp.asarray(rho))
        assert np.sqrt(c2) == pytest.approx(grains.chain_sound_speed(K, m, 0.05, F0), rel=1e-10)


def test_full_energy_mie_gruneisen_sound_speed():
    mat = HertzMaterial.from_grains(**BALLAST, critical_volume_fraction=0.6, gruneisen=0.7)
    rho = jnp.asarray(2700.0 * np.linspace(0.55, 0.7, 50))
    ec = thermo.cold_energy(mat, rho)
    e = ec + 250.0  # a thermal part
    p, c2 = thermo.sound_speed_squared(mat, rho, e)
    pc, dpc = thermo.cold_pressure_and_stiffness(mat, rho)
    np.testing.assert_allclose(p, pc + 0.7 * rho * 250.0, rtol=1e-12)
    # closed form: c^2 = p_c' + Gamma (Gamma + 1) (e - e_c)
    np.testing.assert_allclose(c2, dpc + 0.7 * 1.7 * 250.0, rtol=1e-10)
    np.testing.assert_allclose(thermo.internal_energy(mat, rho, p), e, rtol=1e-12)


def test_ideal_gas_limit():
    gas = IdealGas(gamma=1.4)
    rho = jnp.asarray([0.125, 1.0, 3.0])
    e = jnp.asarray([2.0, 2.5, 1.0])
    p, c2 = thermo.sound_speed_squared(gas, rho, e)
    np.testing.assert_allclose(p, 0.4 * rho * e, rtol=1e-14)
    np.testing.assert_allclose(c2, 1.4 * p / rho, rtol=1e-14)


def test_inverse_pressure_and_riemann_invariant():
    mat = HertzMaterial.from_grains(**BALLAST, critical_volume_fraction=0.6)
    rho = jnp.asarray(2700.0 * np.array([0.605, 0.61, 0.63, 0.7]))
    p = thermo.cold_pressure(mat, rho)
    np.testing.assert_allclose(mat.density_from_cold_pressure(p, rho * 0.99), rho, rtol=1e-12)
    np.testing.assert_allclose(thermo.density_from_cold_pressure(mat, p, rho * 1.01), rho, rtol=1e-10)
    # w' = c / rho  (closed form vs autodiff sound speed)
    h = 1e-4
    dw = (mat.riemann_invariant(rho + h) - mat.riemann_invariant(rho - h)) / (2 * h)
    _, c2 = thermo.cold_pressure_and_stiffness(mat, rho)
    np.testing.assert_allclose(dw, np.sqrt(c2) / rho, rtol=1e-6)
    # generic quadrature of c/rho agrees with the closed form
    np.testing.assert_allclose(
        thermo.riemann_invariant_increment(mat, rho[1], rho[2]), mat.riemann_invariant_increment(rho[1], rho[2]), rtol=1e-6
    )


def test_fast_elementary_functions_match_numpy_to_a_few_ulp():
    """``thermo.rsqrt`` and the Gaussian shape law's ``1 - exp(-x)`` are written with faster XLA:CPU
    operations (docs/performance.md); their values and derivatives are those of the functions."""
    import jax

    from hertzflow.materials.granular import saturating_exponential

    eps = np.finfo(np.float64).eps
    x = np.concatenate([np.logspace(-300, 300, 2001), np.random.default_rng(3).uniform(0.0, 4.0, 2000)])
    r = np.asarray(jax.jit(thermo.rsqrt)(jnp.asarray(x)))
    assert np.max(np.abs(r * np.sqrt(x) - 1.0)) < 4 * eps
    mid = x[(x > 1e-200) & (x < 1e200)]
    dr = np.asarray(jax.jit(jax.vmap(jax.grad(thermo.rsqrt)))(jnp.asarray(mid)))
    assert np.allclose(dr, -0.5 * mid ** -1.5, rtol=8 * eps, atol=0.0)

    y = np.concatenate([np.logspace(-300, 1.5, 2001), np.random.default_rng(4).uniform(0.0, 30.0, 2000)])
    phi = np.asarray(jax.jit(saturating_exponential)(jnp.asarray(y)))
    assert np.max(np.abs(phi / -np.expm1(-y) - 1.0)) < 4 * eps
    grad = jax.jit(jax.vmap(jax.grad(saturating_exponential)))
    curv = jax.jit(jax.vmap(jax.grad(jax.grad(saturating_exponential))))
    # the derivatives exp(-y) and -exp(-y) come as 1 - phi: to the round-off of 1, relative where not small
    for fn, sign in ((grad, 1.0), (curv, -1.0)):
        got = np.asarray(fn(jnp.asarray(y)))
        assert np.max(np.abs(got - sign * np.exp(-y))) < 4 * eps
        near = y < 5.0
        assert np.allclose(got[near], sign * np.exp(-y[near]), rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_inverse_cube_root_and_roots_to_a_few_ulp(dtype):
    import jax

    eps = np.finfo(dtype).eps
    big = 250 if dtype == np.float64 else 30
    x = np.concatenate([np.logspace(-big, big, 4001), np.random.default_rng(5).uniform(0.05, 2.0, 4000)]).astype(dtype)
    y = np.asarray(jax.jit(thermo.inverse_cube_root)(jnp.asarray(x)), np.float64)
    exact = np.cbrt(x.astype(np.float64)) ** -1 if dtype == np.float32 else 1.0 / np.cbrt(x.astype(np.longdouble))
    assert np.max(np.abs(y / exact - 1.0)) < 3 * eps
    for d, ref in ((1, lambda v: v), (2, np.sqrt), (3, np.cbrt)):
        r = np.asarray(jax.jit(lambda v: thermo.root(v, d))(jnp.asarray(x)), np.float64)
        assert np.max(np.abs(r / ref(x.astype(np.float64)) - 1.0)) < 4 * eps, d
    if dtype == np.float64:
        mid = x[(x > 1e-60) & (x < 1e60)]
        g = np.asarray(jax.jit(jax.vmap(jax.grad(thermo.inverse_cube_root)))(jnp.asarray(mid)))
        c = np.cbrt(mid)
        assert np.allclose(g, -1.0 / (3.0 * mid * c), rtol=16 * eps, atol=0.0)
