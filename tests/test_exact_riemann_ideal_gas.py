"""Tests of the exact ideal-gas Riemann solver against Toro (2009), ch. 4."""

import numpy as np
import pytest

from hertzflow.exact.riemann_ideal_gas import solve

G = 1.4

# Toro, 3rd ed., Table 4.1 (data) and Table 4.2 (exact star values, as printed:
# kept as strings so that the tolerance is half a unit of the last digit).
TORO = [
    # left (rho, u, p)          right (rho, u, p)               p*     u*     rho*L  rho*R
    ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), "0.30313", "0.92745", "0.42632", "0.26557"),
    ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), "0.00189", "0.00000", "0.02185", "0.02185"),
    ((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), "460.894", "19.5975", "0.57506", "5.99924"),
    ((1.0, 0.0, 0.01), (1.0, 0.0, 100.0), "46.0950", "-6.19633", "5.99242", "0.57511"),
    ((5.99924, 19.5975, 460.894), (5.99242, -6.19633, 46.0950),
     "1691.64", "8.68975", "14.2823", "31.0426"),
]


def _matches_printed(value, printed):
    decimals = len(printed.split(".")[1])
    return abs(value - float(printed)) <= 0.5 * 10.0**-decimals * (1 + 1e-9)


@pytest.mark.parametrize("case", range(4))
def test_toro_table_4_2(case):
    left, right, *ref = TORO[case]
    sol = solve(G, left=left, right=right)
    assert not sol.vacuum
    got = (sol.pressure_star, sol.velocity_star, sol.density_star_left, sol.density_star_right)
    for g, r in zip(got, ref):
        assert _matches_printed(g, r), (g, r)


def test_toro_test5_two_shocks():
    # The data of test 5 are the star states of tests 3 and 4 rounded to six
    # digits, so the exact solution of the rounded data (p* = 1691.647,
    # u* = 8.689774) differs from Toro's printed 1691.64 / 8.68975 in the last
    # digit: compare to 1e-5 relative.
    left, right, *ref = TORO[4]
    ps, us, rl, rr = map(float, ref)
    sol = solve(G, left=left, right=right)
    assert sol.left_wave == sol.right_wave == "shock"
    assert sol.pressure_star == pytest.approx(ps, rel=1e-5)
    assert sol.velocity_star == pytest.approx(us, rel=1e-5)
    assert sol.density_star_left == pytest.approx(rl, rel=1e-5)
    assert sol.density_star_right == pytest.approx(rr, rel=1e-5)


def test_rankine_hugoniot_and_isentropic_fans():
    for left, right, *_ in TORO:
        sol = solve(G, left=left, right=right)
        for side, state, rs in (("left", left, sol.density_star_left),
                                ("right", right, sol.density_star_right)):
            r, u, p = state
            us, ps = sol.velocity_star, sol.pressure_star
            if f"{side}_shock" in sol.speeds:
                S = sol.speeds[f"{side}_shock"]
                E = p / (G - 1) + 0.5 * r * u * u
                Es = ps / (G - 1) + 0.5 * rs * us * us
                res = [rs * (us - S) - r * (u - S),
                       rs * us * (us - S) + ps - r * u * (u - S) - p,
                       (Es + ps) * us - Es * S - (E + p) * u + E * S]
                scale = r * abs(u - S) * (1 + abs(u) + abs(S)) ** 2 + p + ps
                assert max(abs(v) for v in res) < 1e-12 * scale
            else:
                assert ps / rs**G == pytest.approx(p / r**G, rel=1e-12)
                t = 0.1
                xi = np.linspace(sol.speeds[f"{side}_head"], sol.speeds[f"{side}_tail"], 101)
                rho, uu, pp = sol.sample(xi * t, t)
                np.testing.assert_allclose(pp / rho**G, p / r**G, rtol=1e-10)
                a = np.sqrt(G * pp / rho)
                np.testing.assert_allclose(uu + (a if side == "right" else -a), xi,
                                           rtol=1e-10, atol=1e-10)


def test_sod_profile_and_contact():
    sol = solve(G, left=(1.0, 0.0, 1.0), right=(0.125, 0.0, 0.1))
    x = np.linspace(0.0, 1.0, 1001)
    rho, u, p = sol.sample(x, 0.25, x0=0.5)
    assert rho[0] == 1.0 and rho[-1] == 0.125 and np.all(np.diff(p) <= 1e-15)
    c = 0.5 + sol.velocity_star * 0.25
    r, uu, pp = sol.sample(np.array([c - 1e-9, c + 1e-9]), 0.25, x0=0.5)
    np.testing.assert_allclose(r, [sol.density_star_left, sol.density_star_right])
    np.testing.assert_allclose(pp, sol.pressure_star)
    np.testing.assert_allclose(uu, sol.velocity_star)


def test_mirror_symmetry():
    left, right = (1.0, 0.3, 1000.0), (0.5, -0.2, 0.01)
    sol = solve(G, left=left, right=right)
    mir = solve(G, left=(right[0], -right[1], right[2]), right=(left[0], -left[1], left[2]))
    assert mir.pressure_star == pytest.approx(sol.pressure_star, rel=1e-12)
    assert mir.velocity_star == pytest.approx(-sol.velocity_star, rel=1e-12)
    x = np.random.default_rng(1).uniform(-1, 1, 300)
    r1, u1, p1 = sol.sample(x, 0.01)
    r2, u2, p2 = mir.sample(-x, 0.01)
    np.testing.assert_allclose(r2, r1, rtol=1e-10)
    np.testing.assert_allclose(-u2, u1, rtol=1e-10)
    np.testing.assert_allclose(p2, p1, rtol=1e-10)


def test_trivial_problem():
    st = (0.7, -0.4, 2.0)
    sol = solve(G, left=st, right=st)
    assert sol.pressure_star == 2.0 and sol.velocity_star == -0.4
    rho, u, p = sol.sample(np.linspace(-3, 3, 61), 1.0)
    np.testing.assert_array_equal(rho, 0.7)
    np.testing.assert_array_equal(u, -0.4)
    np.testing.assert_array_equal(p, 2.0)


def test_vacuum_generation():
    left, right = (1.0, -10.0, 1.0), (1.0, 10.0, 1.0)
    sol = solve(G, left=left, right=right)
    a = np.sqrt(G)
    assert sol.vacuum and sol.pressure_star == 0.0
    assert sol.speeds["left_tail"] == pytest.approx(-10.0 + 2 * a / (G - 1))
    assert sol.speeds["right_tail"] == pytest.approx(10.0 - 2 * a / (G - 1))
    x = np.linspace(-15, 15, 301)
    rho, u, p = sol.sample(x, 1.0)
    gap = (x > sol.speeds["left_tail"]) & (x < sol.speeds["right_tail"])
    assert np.all(rho[gap] == 0) and np.all(p[gap] == 0)
    assert np.all(rho[~gap] >= 0) and np.all(np.isfinite(u))
    fan = (x > -10 - a) & (x < sol.speeds["left_tail"])
    np.testing.assert_allclose(p[fan] / rho[fan] ** G, 1.0, rtol=1e-10)
    # the fan is continuous with the vacuum at its tail
    r, _, pp = sol.sample(np.array([sol.speeds["left_tail"] - 1e-6]), 1.0)
    assert r[0] < 1e-10 and pp[0] < 1e-12


@pytest.mark.parametrize("vac_side", ["left", "right"])
def test_vacuum_state(vac_side):
    gas, vac = (1.0, 0.5, 1.0), (0.0, 0.0, 0.0)
    sol = solve(G, left=vac, right=gas) if vac_side == "left" else solve(G, left=gas, right=vac)
    a = np.sqrt(G)
    assert sol.vacuum
    if vac_side == "right":
        front = sol.speeds["left_tail"]
        assert front == pytest.approx(0.5 + 2 * a / (G - 1))
        rho, _, _ = sol.sample(np.array([front + 0.1, front - 0.1, 0.5 - a - 0.1]), 1.0)
        assert rho[0] == 0 and 0 < rho[1] < 1 and rho[2] == 1.0
    else:
        front = sol.speeds["right_tail"]
        assert front == pytest.approx(0.5 - 2 * a / (G - 1))
        rho, _, _ = sol.sample(np.array([front - 0.1, front + 0.1, 0.5 + a + 0.1]), 1.0)
        assert rho[0] == 0 and 0 < rho[1] < 1 and rho[2] == 1.0


def test_bad_input():
    with pytest.raises(ValueError):
        solve(G, left=(1.0, 0.0, -1.0), right=(1.0, 0.0, 1.0))
    with pytest.raises(ValueError):
        solve(1.0, left=(1.0, 0.0, 1.0), right=(1.0, 0.0, 1.0))
