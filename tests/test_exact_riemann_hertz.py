"""Tests of the exact barotropic Hertz Riemann solver (hertzflow.exact.riemann_hertz)."""

import numpy as np
import pytest

from hertzflow.exact.riemann_hertz import pressure, riemann_invariant_w, solve, sound_speed

K, RC = 1.0, 1.0


def _rh_residuals(sol, side):
    """Mass and momentum Rankine-Hugoniot residuals across the shock on ``side``."""
    rK, uK = sol.left if side == "left" else sol.right
    S = sol.speeds[f"{side}_shock"]
    rs, us = sol.density_star, sol.velocity_star
    pK, ps = float(pressure(rK, K, RC)), sol.pressure_star
    mass = rs * (us - S) - rK * (uK - S)
    mom = (rs * us * (us - S) + ps) - (rK * uK * (uK - S) + pK)
    scale = max(abs(rK * (uK - S)), abs(rs * (us - S)), 1e-300)
    return mass / scale, mom / max(scale * (abs(us) + abs(uK)) + ps + pK, 1e-300)


def test_reference_vector():
    sol = solve(K, RC, left=(1.2, 0.0), right=(0.9, 0.0))
    assert sol.left_wave == "rarefaction" and sol.right_wave == "shock"
    assert sol.density_star == pytest.approx(1.0844071, abs=1e-6)
    assert sol.velocity_star == pytest.approx(0.1012818, abs=1e-6)
    assert sol.speeds["right_shock"] == pytest.approx(0.5955882, abs=1e-6)
    assert sol.speeds["left_head"] == pytest.approx(-1.0310900, abs=1e-6)
    assert sol.speeds["left_tail"] == pytest.approx(-0.8419533, abs=1e-6)
    # shock into the sonic vacuum: mass and momentum jump conditions
    m, q = _rh_residuals(sol, "right")
    assert abs(m) < 1e-12 and abs(q) < 1e-12


def test_eos_closed_forms():
    rho = np.linspace(1.01, 3.0, 50)
    h = 1e-6
    dw = (riemann_invariant_w(rho + h, K, RC) - riemann_invariant_w(rho - h, K, RC)) / (2 * h)
    np.testing.assert_allclose(dw, sound_speed(rho, K, RC) / rho, rtol=1e-7)
    dp = (pressure(rho + h, K, RC) - pressure(rho - h, K, RC)) / (2 * h)
    np.testing.assert_allclose(dp, sound_speed(rho, K, RC) ** 2, rtol=1e-7)
    loose = np.array([0.2, 0.9, 1.0])
    for f in (pressure, sound_speed, riemann_invariant_w):
        assert np.all(f(loose, K, RC) == 0.0)


@pytest.mark.parametrize(
    "left,right",
    [((1.2, 0.0), (0.9, 0.0)),      # reference problem
     ((1.1, 0.5), (1.05, -0.3)),    # two shocks
     ((1.2, -0.05), (1.15, 0.05)),  # two rarefactions
     ((1.2, -1.0), (1.3, 1.0)),     # cavitation
     ((1.2, 0.0), (0.9, 1.0)),      # separation from loose grains
     ((0.8, 0.4), (0.95, -0.4))],   # two loose streams colliding
)
def test_mirror_symmetry(left, right):
    sol = solve(K, RC, left=left, right=right)
    mir = solve(K, RC, left=(right[0], -right[1]), right=(left[0], -left[1]))
    assert mir.left_wave == sol.right_wave and mir.right_wave == sol.left_wave
    assert mir.pressure_star == pytest.approx(sol.pressure_star, rel=1e-12, abs=1e-15)
    np.testing.assert_allclose(mir.density_star_left, sol.density_star_right, rtol=1e-12)
    np.testing.assert_allclose(-mir.velocity_star_right, sol.velocity_star_left, rtol=1e-12,
                               atol=1e-15)
    for key, val in sol.speeds.items():
        side, kind = key.split("_")
        other = ("right" if side == "left" else "left") + "_" + kind
        assert -mir.speeds[other] == pytest.approx(val, rel=1e-12, abs=1e-15)
    x = np.random.default_rng(0).uniform(-3, 3, 400)
    r1, u1, p1 = sol.sample(x, 1.3, x0=0.2)
    r2, u2, p2 = mir.sample(-x, 1.3, x0=-0.2)
    np.testing.assert_allclose(r2, r1, rtol=1e-10)
    np.testing.assert_allclose(-u2, u1, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(p2, p1, rtol=1e-10, atol=1e-15)


def test_two_shock_collision():
    sol = solve(K, RC, left=(1.1, 0.5), right=(1.05, -0.3))
    assert sol.left_wave == sol.right_wave == "shock"
    assert sol.density_star > 1.1
    for side in ("left", "right"):
        m, q = _rh_residuals(sol, side)
        assert abs(m) < 1e-10 and abs(q) < 1e-10
    # Lax entropy conditions
    cs = float(sound_speed(sol.density_star, K, RC))
    assert 0.5 - sound_speed(1.1, K, RC) > sol.speeds["left_shock"] > sol.velocity_star - cs
    assert -0.3 + sound_speed(1.05, K, RC) < sol.speeds["right_shock"] < sol.velocity_star + cs
    # sampled states on either side of each shock
    t = 0.7
    for side, sgn in (("left", -1), ("right", 1)):
        S = sol.speeds[f"{side}_shock"]
        r_out, u_out, _ = sol.sample(np.array([S * t + sgn * 1e-9]), t)
        r_in, u_in, _ = sol.sample(np.array([S * t - sgn * 1e-9]), t)
        assert r_out[0] == getattr(sol, side)[0] and r_in[0] == sol.density_star


def test_two_rarefactions_invariants():
    left, right = (1.2, -0.05), (1.15, 0.05)
    sol = solve(K, RC, left=left, right=right)
    assert sol.left_wave == sol.right_wave == "rarefaction" and not sol.cavitation
    assert RC < sol.density_star < 1.15
    sp, t = sol.speeds, 2.0
    # left fan: J+ = u + w constant, xi = u - c
    xi = np.linspace(sp["left_head"], sp["left_tail"], 201)[1:-1]
    rho, u, _ = sol.sample(xi * t, t)
    w = riemann_invariant_w(rho, K, RC)
    np.testing.assert_allclose(u + w, left[1] + riemann_invariant_w(left[0], K, RC), atol=1e-12)
    np.testing.assert_allclose(u - sound_speed(rho, K, RC), xi, atol=1e-12)
    # right fan: J- = u - w constant, xi = u + c
    xi = np.linspace(sp["right_tail"], sp["right_head"], 201)[1:-1]
    rho, u, _ = sol.sample(xi * t, t)
    w = riemann_invariant_w(rho, K, RC)
    np.testing.assert_allclose(u - w, right[1] - riemann_invariant_w(right[0], K, RC), atol=1e-12)
    np.testing.assert_allclose(u + sound_speed(rho, K, RC), xi, atol=1e-12)
    # continuity at heads and tails
    for key, ref in (("left_head", left), ("right_head", right)):
        r, uu, _ = sol.sample(np.array([sp[key] * t]) * (1 + 1e-12), t)
        assert abs(r[0] - ref[0]) < 1e-9
    for key in ("left_tail", "right_tail"):
        r, uu, _ = sol.sample(np.array([sp[key] * t]), t)
        assert abs(r[0] - sol.density_star) < 1e-9 and abs(uu[0] - sol.velocity_star) < 1e-9
    # the velocity functions agree at the root
    wS = riemann_invariant_w(sol.density_star, K, RC)
    assert abs((left[1] + riemann_invariant_w(left[0], K, RC) - wS)
               - (right[1] - riemann_invariant_w(right[0], K, RC) + wS)) < 1e-12


def test_cavitation_between_free_surfaces():
    left, right = (1.2, -1.0), (1.3, 1.0)
    sol = solve(K, RC, left=left, right=right)
    assert sol.cavitation and sol.pressure_star == 0.0
    assert np.isnan(sol.velocity_star) and np.isnan(sol.density_star)
    uTL = left[1] + float(riemann_invariant_w(left[0], K, RC))
    uTR = right[1] - float(riemann_invariant_w(right[0], K, RC))
    assert sol.speeds["left_tail"] == pytest.approx(uTL) and sol.velocity_star_left == uTL
    assert sol.speeds["right_tail"] == pytest.approx(uTR) and sol.velocity_star_right == uTR
    assert sol.density_star_left == sol.density_star_right == RC
    t = 1.0
    x = np.linspace(uTL, uTR, 50)[1:-1] * t
    rho, u, p = sol.sample(x, t)
    assert np.all(rho == 0) and np.all(p == 0)
    np.testing.assert_allclose(u, x / t)
    # fans reach rho_c continuously at the free surfaces
    r, _, p = sol.sample(np.array([uTL - 1e-10, uTR + 1e-10]) * t, t)
    np.testing.assert_allclose(r, RC, atol=1e-6)
    np.testing.assert_allclose(p, 0.0, atol=1e-9)


def test_separation_from_loose_side():
    sol = solve(K, RC, left=(1.2, 0.0), right=(0.9, 1.0))
    assert sol.cavitation and sol.speeds["right_head"] == sol.speeds["right_tail"] == 1.0
    rho, u, p = sol.sample(np.array([0.5, 1.5]), 1.0)
    np.testing.assert_array_equal(rho, [0.0, 0.9])
    np.testing.assert_array_equal(p, [0.0, 0.0])


def test_loose_streams_collide_and_compact():
    sol = solve(K, RC, left=(0.8, 0.4), right=(0.95, -0.4))
    assert sol.left_wave == sol.right_wave == "shock" and sol.density_star > RC
    for side in ("left", "right"):
        m, q = _rh_residuals(sol, side)
        assert abs(m) < 1e-10 and abs(q) < 1e-10


@pytest.mark.parametrize("state", [(1.2, 0.3), (0.7, -0.2), (1.0, 0.0)])
def test_trivial_problem(state):
    sol = solve(K, RC, left=state, right=state)
    assert sol.density_star == state[0] and sol.velocity_star == state[1]
    assert not sol.cavitation
    rho, u, p = sol.sample(np.linspace(-4, 4, 101), 1.0)
    np.testing.assert_array_equal(rho, state[0])
    np.testing.assert_array_equal(u, state[1])
    np.testing.assert_allclose(p, pressure(state[0], K, RC), rtol=1e-15)


def test_weak_shock_and_physical_units():
    # glass-like scales: k [J/kg], rho_c [kg/m^3]; weak compressive problem
    k, rc = 2.0e4, 1500.0
    sol = solve(k, rc, left=(1560.0, 1e-3), right=(1560.0, 0.0))
    assert sol.left_wave == sol.right_wave == "shock"
    c0 = float(sound_speed(1560.0, k, rc))
    assert sol.speeds["right_shock"] == pytest.approx(c0, rel=1e-3)
    rs, us, ps = sol.density_star, sol.velocity_star, sol.pressure_star
    S = sol.speeds["right_shock"]
    assert abs(rs * (us - S) - 1560.0 * (0.0 - S)) < 1e-10 * 1560.0 * abs(S)
    pK = float(pressure(1560.0, k, rc))
    assert abs(rs * us * (us - S) + ps - pK) < 1e-10 * pK


def test_unstoppable_collision_raises():
    with pytest.raises(ValueError):
        solve(K, RC, left=(1.2, 10.0), right=(1.2, -10.0))
    with pytest.raises(ValueError):
        solve(K, RC, left=(0.0, 0.0), right=(1.2, 0.0))
