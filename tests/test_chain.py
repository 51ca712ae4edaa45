"""The discrete Hertz chain and its measurements (model.md section 1)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import hertzflow  # noqa: F401  (float64 in JAX)
from hertzflow.analysis.chain_measure import (
    chain_shock_speed,
    chain_solitary_wave,
    chain_wave_speed,
    continuum_piston_shock_state,
    continuum_piston_shock_speed,
    nesterenko_solitary_speed,
)
from hertzflow.chain import hertz_chain as hc
from hertzflow.chain.hertz_chain import (
    Boundary,
    HertzChain,
    beads_from_volume_fraction,
    chain_energy,
    coarse_grain,
    contact_pressure_from_force,
    simulate,
    stable_time_step,
)
from hertzflow.materials.grains import chain_sound_speed, contact_coefficient

BALLAST = dict(grain_density=2700.0, grain_diameter=0.05, young_modulus=5e10, poisson_ratio=0.25)
STEEL = dict(grain_density=7800.0, grain_diameter=0.008, young_modulus=2.1e11, poisson_ratio=0.3)
ALPHA_C = 0.6


@pytest.fixture(scope="module")
def ballast() -> HertzChain:
    return HertzChain.from_grains(**BALLAST)


@pytest.fixture(scope="module")
def steel() -> HertzChain:
    return HertzChain.from_grains(**STEEL)


def _pulse_ring(chain, F0, n_beads, amplitude, width):
    """Ring held at F0 with a Gaussian extra overlap (at rest)."""
    L0 = chain.spacing(F0)
    j = np.arange(n_beads) + 0.5
    extra = amplitude * (chain.D - L0) * np.exp(-((j - n_beads / 2) ** 2) / (2 * width**2))
    dx = L0 - extra
    x0 = np.concatenate([[0.0], np.cumsum(dx[:-1])])
    return x0, float(dx.sum())


# --------------------------------------------------------------------------- constants


def test_from_grains_matches_materials(ballast):
    k = contact_coefficient(**BALLAST)
    assert ballast.continuum_k == pytest.approx(k, rel=1e-14)
    assert ballast.m == pytest.approx(2700.0 * math.pi * 0.05**3 / 6.0, rel=1e-14)


def test_force_pressure_identity(ballast):
    """p = F rho_s alpha_c D / m equals (5/2) k rho_c delta^(3/2) for F = K (D delta)^(3/2)."""
    k = contact_coefficient(**BALLAST)
    rho_c = BALLAST["grain_density"] * ALPHA_C
    delta = np.logspace(-7, -1, 13)
    F = ballast.K * (ballast.D * delta) ** 1.5
    p = contact_pressure_from_force(F, ballast, ALPHA_C, BALLAST["grain_density"])
    np.testing.assert_allclose(p, 2.5 * k * rho_c * delta**1.5, rtol=1e-13)
    np.testing.assert_allclose(ballast.force(ballast.overlap(F)), F, rtol=1e-13)


def test_stable_time_step(ballast):
    s = 1e-5
    T = math.pi * math.sqrt(ballast.m / (1.5 * ballast.K * math.sqrt(s)))
    assert stable_time_step(ballast, s) == pytest.approx(0.05 * T, rel=1e-14)
    with pytest.raises(ValueError):
        stable_time_step(ballast, 0.0)


# --------------------------------------------------------------------------- integrator


def test_energy_conserved_on_compressed_ring(ballast):
    """Verlet: total energy of a precompressed ring with a strong pulse, 3000 steps."""
    F0, n = 100.0, 200
    x0, P = _pulse_ring(ballast, F0, n, amplitude=0.1, width=8.0)
    s0 = ballast.D - ballast.spacing(F0)
    errors = []
    for fraction, steps in ((0.05, 3000), (0.025, 6000)):
        dt = stable_time_step(ballast, 1.1 * s0, fraction)
        res = simulate(ballast, x0, np.zeros(n), dt, steps, steps // 100, Boundary.periodic(P))
        kin, pot = chain_energy(res, ballast)
        E = kin + pot
        E_static = n * float(ballast.energy(ballast.D - P / n))  # same ring, uniform
        assert kin.max() > 0.3 * (E[0] - E_static)  # the pulse really moves
        rel_total = np.max(np.abs(E - E[0])) / E[0]
        rel_dynamic = np.max(np.abs(E - E[0])) / (E[0] - E_static)
        errors.append(rel_dynamic)
        if fraction == 0.05:
            assert rel_total < 1e-6  # measured 4.7e-8 (secular trend 2e-9)
            assert rel_dynamic < 1e-4  # measured 4.1e-5 of the pulse energy
    assert errors[0] / errors[1] > 3.5  # second order in dt


def test_energy_conserved_with_collisions(ballast):
    """Sonic vacuum, one bead kicked: contacts open and close (F ~ s^(3/2) is not smooth)."""
    n = 100
    x0 = np.arange(n) * ballast.D
    v0 = np.zeros(n)
    v0[0] = 1.0
    s_max = (5.0 * ballast.m / (8.0 * ballast.K)) ** 0.4
    dt = stable_time_step(ballast, s_max)
    res = simulate(ballast, x0, v0, dt, 1000, 10)
    kin, pot = chain_energy(res, ballast)
    E = kin + pot
    assert np.max(np.abs(E - E[0])) / E[0] < 3e-3  # measured 1.0e-3
    assert np.all(np.diff(res.positions, axis=1) > 0.9 * ballast.D)  # ordered


def test_walls_and_end_force_hold_precompressed_chain(ballast):
    F0, n = 1e3, 50
    L0 = ballast.spacing(F0)
    x0 = np.arange(n) * L0
    dt = stable_time_step(ballast, ballast.D - L0)
    vscale = chain_sound_speed(ballast.K, ballast.m, ballast.D, F0) * (ballast.D - L0) / L0
    for b in (Boundary.walls(-L0, n * L0), Boundary.free(end_force=F0)):
        res = simulate(ballast, x0, np.zeros(n), dt, 400, 100, b)
        assert np.max(np.abs(res.velocities)) < 1e-9 * vscale
        np.testing.assert_allclose(res.forces, F0, rtol=1e-9)
    np.testing.assert_allclose(res.wall_forces, 0.0)


def test_piston_momentum_balance(ballast):
    """dP/dt = F_piston - F_wall: check P(t) against the integrated wall forces."""
    F0, n = 100.0, 100
    L0 = ballast.spacing(F0)
    x0 = np.arange(n) * L0
    v = 0.05
    dt = stable_time_step(ballast, 3 * (ballast.D - L0))
    b = Boundary.piston(-L0, v, n * L0)
    res = simulate(ballast, x0, np.zeros(n), dt, 2000, 1, b)
    P = ballast.m * res.velocities.sum(axis=1)
    net = res.wall_forces[:, 0] - res.wall_forces[:, 1]
    impulse = np.concatenate([[0.0], np.cumsum(0.5 * (net[1:] + net[:-1]) * dt)])
    assert np.max(np.abs(P - impulse)) < 1e-10 * np.max(np.abs(P))  # measured 3e-15
    xl, _ = b.wall_positions(res.times)
    np.testing.assert_allclose(xl, -L0 + v * res.times, rtol=0, atol=1e-15)


def test_periodic_requires_no_walls():
    with pytest.raises(ValueError):
        Boundary(left="wall", period=1.0)
    with pytest.raises(ValueError):
        Boundary(left="piston")


def test_simulate_reuses_compiled_loop(ballast, steel):
    x = np.arange(16) * 0.0049
    simulate(steel, x, np.zeros(16), 1e-7, 20, 10, Boundary.periodic(16 * 0.0049))
    size = hc._run._cache_size()
    simulate(steel, x, 1e-3 * np.ones(16), 3e-7, 20, 10, Boundary.periodic(16 * 0.00495))
    simulate(
        HertzChain(steel.K * 2, steel.m, steel.D), x, np.zeros(16), 2e-7, 20, 10,
        Boundary.periodic(16 * 0.0049),
    )
    assert hc._run._cache_size() == size


# --------------------------------------------------------------------------- continuum <-> beads


def test_beads_from_volume_fraction_round_trip(ballast):
    """Beads placed for alpha(x) are coarse-grained back to alpha(x)."""
    delta0, n = 2e-4, 200
    a0 = ALPHA_C / (1.0 - delta0)
    length = n * ballast.D * ALPHA_C / a0  # n beads at the mean alpha: the ring closes

    def alpha(x):
        return a0 * (1.0 + 5e-5 * np.sin(2 * np.pi * x / length))

    x = beads_from_volume_fraction(alpha, 0.0, length, ballast, ALPHA_C)
    assert x.size == n
    res = simulate(ballast, x, np.zeros(n), 1e-7, 1, 1, Boundary.periodic(length))
    edges = np.linspace(0.0, length, 21)
    cg = coarse_grain(res, ballast, edges, ALPHA_C, BALLAST["grain_density"])
    delta = 1.0 - ALPHA_C / cg.alpha[0]
    exact = 1.0 - ALPHA_C / alpha(cg.x_centres)
    # cell averages of a sine over 1/20 of its period, 10 contacts per cell
    np.testing.assert_allclose(delta, exact, rtol=0, atol=0.01 * delta0)
    np.testing.assert_allclose(cg.rho[0], BALLAST["grain_density"] * cg.alpha[0])
    k = contact_coefficient(**BALLAST)
    p_c = 2.5 * k * BALLAST["grain_density"] * ALPHA_C * np.maximum(delta, 0) ** 1.5
    np.testing.assert_allclose(cg.p[0], p_c, rtol=0.02)
    np.testing.assert_allclose(cg.u[0], 0.0)
    # rescaling the count to fill an arbitrary interval changes alpha by <= 1/(2 N_b)
    y = beads_from_volume_fraction(alpha, 0.0, 1.002 * length, ballast, ALPHA_C, rescale=True)
    assert y.size == n
    assert np.diff(y).mean() == pytest.approx(np.diff(x).mean() * 1.002, rel=1e-4)


def test_coarse_grain_uniform_ring_is_exact(ballast):
    F0, n = 300.0, 120
    L0 = ballast.spacing(F0)
    x0 = 0.013 + np.arange(n) * L0
    res = simulate(ballast, x0, np.full(n, 0.2), 1e-7, 10, 10, Boundary.periodic(n * L0))
    edges = np.linspace(0.0, n * L0, 7)
    cg = coarse_grain(res, ballast, edges, ALPHA_C, BALLAST["grain_density"])
    delta = (ballast.D - L0) / ballast.D
    np.testing.assert_allclose(cg.alpha, ALPHA_C / (1 - delta), rtol=1e-12)
    k = contact_coefficient(**BALLAST)
    np.testing.assert_allclose(
        cg.p, 2.5 * k * BALLAST["grain_density"] * ALPHA_C * delta**1.5, rtol=1e-8
    )
    np.testing.assert_allclose(cg.u, 0.2, rtol=1e-12)
    assert np.all(cg.n_beads.sum(axis=1) == n)


# --------------------------------------------------------------------------- sound speed


@pytest.mark.parametrize("grains", ["ballast", "steel"])
def test_wave_speed_matches_formula(grains, request):
    chain = request.getfixturevalue(grains)
    for F0 in (1.0, 100.0, 1e4):
        m = chain_wave_speed(chain, F0)
        assert m.predicted == chain_sound_speed(chain.K, chain.m, chain.D, F0)
        # required 1 %; measured 1.1e-4 (the pulse amplitude's nonlinearity)
        assert abs(m.relative_error) < 1e-3


def test_wave_speed_scales_as_force_to_one_sixth(ballast):
    F0 = np.logspace(0, 4, 5)
    c = [chain_wave_speed(ballast, f).speed for f in F0]
    slope = np.polyfit(np.log(F0), np.log(c), 1)[0]
    assert slope == pytest.approx(1.0 / 6.0, rel=0.01)  # measured 0.9979 / 6


# --------------------------------------------------------------------------- shocks


def test_continuum_piston_shock_matches_riemann_test_vector():
    """model.md test vector: its right shock is a piston at u* into rho = 0.9."""
    rho1, p1, s = continuum_piston_shock_state(1.0, 1.0, 0.9, 0.1012818)
    assert rho1 == pytest.approx(1.0844071, abs=2e-6)
    assert s == pytest.approx(0.5955882, abs=2e-6)
    # Rankine-Hugoniot: mass and momentum
    assert s * (rho1 - 0.9) == pytest.approx(rho1 * 0.1012818, rel=1e-12)
    assert 0.9 * s * 0.1012818 == pytest.approx(p1, rel=1e-12)


def test_continuum_weak_shock_tends_to_sound_speed():
    k, rho_c, rho0 = 1.0, 1.0, 1.01
    delta0 = 1 - rho_c / rho0
    c = math.sqrt(3.75 * k * delta0**0.5 * (1 - delta0) ** 2)
    s = continuum_piston_shock_speed(k, rho_c, rho0, 1e-7)
    assert s == pytest.approx(c, rel=1e-5)
    with pytest.raises(ValueError):
        continuum_piston_shock_speed(k, rho_c, rho0, -1.0)


def test_nesterenko_formula_limits():
    assert nesterenko_solitary_speed(3.0, 1.0, 1.0) == 3.0
    assert nesterenko_solitary_speed(3.0, 1.0 + 1e-4, 1.0) == pytest.approx(3.0, rel=1e-4)
    # sonic-vacuum limit: c0(F0) ~ F0^(1/6), xi -> infinity
    F0, Fm, c_m = 1e-12, 1.0, 2.0
    c0 = c_m * (F0 / Fm) ** (1 / 6)
    assert nesterenko_solitary_speed(c0, Fm, F0) == pytest.approx(
        nesterenko_solitary_speed(c_m, Fm, 0.0), rel=1e-5
    )
    assert nesterenko_solitary_speed(c_m, Fm, 0.0) == pytest.approx(math.sqrt(8 / 15) * c_m)


@pytest.mark.parametrize(
    "F0, v, tol_mean, tol_momentum",
    [
        (100.0, 0.0085, 0.01, 1e-4),  # F1/F0 = 1.15: measured mean +0.34 %, momentum +2e-5
        (100.0, 0.085, 0.03, 3e-3),  # F1/F0 = 2.6: measured +1.5 %, +8e-4
        (0.0, 0.1, 0.06, 0.015),  # sonic vacuum: measured +3.8 %, +0.70 %
    ],
)
def test_piston_front_vs_rankine_hugoniot(ballast, F0, v, tol_mean, tol_momentum):
    m = chain_shock_speed(ballast, F0, v)
    assert abs(m.mean_front_speed / m.continuum_speed - 1) < tol_mean
    assert abs(m.momentum_front_speed / m.continuum_speed - 1) < tol_momentum
    # the leading edge is solitary-wave-like: close to Nesterenko's speed for its own
    # peak force (measured -0.08 %, +0.46 %, +1.3 %)
    assert abs(m.leading_front_speed / m.nesterenko_speed - 1) < 0.03
    assert m.piston_force == pytest.approx(m.downstream_force, rel=1e-3)


def test_coarse_grained_piston_state_is_rankine_hugoniot(ballast):
    """Behind a weak piston shock, the coarse-grained state is the RH downstream state."""
    F0, n, v = 100.0, 400, 0.0085
    L0 = ballast.spacing(F0)
    rho_s = BALLAST["grain_density"]
    rho_c = rho_s * ALPHA_C
    rho0 = rho_c / (1 - (ballast.D - L0) / ballast.D)
    rho1, p1, s = continuum_piston_shock_state(ballast.continuum_k, rho_c, rho0, v)
    t_end = 0.6 * n * L0 / s
    dt = stable_time_step(ballast, 2 * (ballast.D - L0))
    steps = 100 * math.ceil(t_end / dt / 100)
    dt = t_end / steps
    res = simulate(ballast, np.arange(n) * L0, np.zeros(n), dt, steps, steps // 4,
                   Boundary.piston(-L0, v, n * L0))
    edges = np.linspace(0.0, n * L0, 21)
    cg = coarse_grain(res, ballast, edges, ALPHA_C, rho_s)
    behind = cg.x_centres < 0.4 * s * t_end  # well behind the front
    ahead = cg.x_centres > 1.2 * s * t_end
    d1 = 1 - rho_c / rho1
    np.testing.assert_allclose(1 - ALPHA_C / cg.alpha[-1, behind], d1, rtol=2e-3)
    np.testing.assert_allclose(cg.u[-1, behind], v, rtol=2e-2)
    np.testing.assert_allclose(cg.p[-1, behind], p1, rtol=3e-3)
    np.testing.assert_allclose(cg.u[-1, ahead], 0.0, atol=1e-3 * v)


# --------------------------------------------------------------------------- solitary wave


@pytest.mark.parametrize("kick", [0.1, 3.0])
def test_sonic_vacuum_solitary_wave_speed(ballast, kick):
    m = chain_solitary_wave(ballast, kick)
    assert np.std(m.peak_forces) < 1e-3 * m.peak_force  # fully formed, steady
    assert abs(m.relative_error) < 0.03  # measured +1.26 % (kick 0.1), +1.51 % (kick 3)
