"""Tests of the exact Hertz simple wave (hertzflow.exact.simple_wave)."""

import numpy as np
import pytest

from hertzflow.exact.riemann_hertz import riemann_invariant_w, sound_speed
from hertzflow.exact.simple_wave import (
    breaking_time,
    characteristic_speed,
    simple_wave_cell_average,
    simple_wave_exact,
    simple_wave_initial,
)

P = dict(k=1.0, rho_s=1.0, alpha_c=0.6, alpha0=0.64, A=0.01, L=1.0)
# dimensional case: glass-like grains, k [J/kg], rho_s [kg/m^3], L [m]
PD = dict(k=2.0e4, rho_s=2500.0, alpha_c=0.6, alpha0=0.63, A=0.005, L=0.2)


def test_initial_data_and_invariant():
    x = np.linspace(0, 1, 101)
    rho, u = simple_wave_initial(x, **P)
    np.testing.assert_allclose(rho, 0.64 + 0.01 * np.sin(2 * np.pi * x), rtol=1e-15)
    rho_c = P["rho_s"] * P["alpha_c"]
    jm = u - riemann_invariant_w(rho, P["k"], rho_c)
    np.testing.assert_allclose(jm, -riemann_invariant_w(0.64, P["k"], rho_c), atol=1e-15)
    r0, u0 = simple_wave_exact(x, 0.0, **P)
    np.testing.assert_array_equal(r0, rho)
    np.testing.assert_array_equal(u0, u)
    # t -> 0+ goes through the Newton solve and must agree too
    r1, u1 = simple_wave_exact(x, 1e-12, **P)
    np.testing.assert_allclose(r1, rho, rtol=1e-11)


@pytest.mark.parametrize("par", [P, PD], ids=["dimensionless", "glass"])
def test_invariants_and_characteristics(par):
    tb = breaking_time(**par)
    t = 0.9 * tb
    L = par["L"]
    x = np.linspace(-0.5 * L, 1.5 * L, 801)
    rho, u = simple_wave_exact(x, t, **par)
    rho_c = par["rho_s"] * par["alpha_c"]
    w = riemann_invariant_w(rho, par["k"], rho_c)
    w0 = riemann_invariant_w(par["rho_s"] * par["alpha0"], par["k"], rho_c)
    np.testing.assert_allclose(u - w, -w0, atol=1e-14 * (abs(w0) + 1))
    # periodic in x
    n = 400
    np.testing.assert_allclose(rho[n:], rho[:-n], rtol=1e-12)
    # the foot of the characteristic carries the same J+ (rho): x0 = x - lambda t
    lam = characteristic_speed(rho, k=par["k"], rho_s=par["rho_s"], alpha_c=par["alpha_c"],
                               alpha0=par["alpha0"])
    np.testing.assert_allclose(lam, u + sound_speed(rho, par["k"], rho_c), rtol=1e-13)
    r0, _ = simple_wave_initial(x - lam * t, **par)
    np.testing.assert_allclose(r0, rho, rtol=1e-12)


@pytest.mark.parametrize("par", [P, PD], ids=["dimensionless", "glass"])
def test_pde_residual(par):
    tb = breaking_time(**par)
    t = 0.5 * tb
    L = par["L"]
    x = np.linspace(0, L, 64, endpoint=False)
    rho_c = par["rho_s"] * par["alpha_c"]
    kk = par["k"]
    h = 1e-3 * L
    dt = h / sound_speed(par["rho_s"] * par["alpha0"], kk, rho_c)  # same resolution in x and t

    def q(xx, tt):
        r, u = simple_wave_exact(xx, tt, **par)
        p = 2.5 * kk * rho_c * (1 - rho_c / r) ** 1.5
        return r, r * u, r * u * u + p

    def d4(f, a, e):  # fourth-order central difference
        return (-f(a + 2 * e) + 8 * f(a + e) - 8 * f(a - e) + f(a - 2 * e)) / (12 * e)

    drho_dt = d4(lambda s: q(x, s)[0], t, dt)
    dm_dx = d4(lambda s: q(s, t)[1], x, h)
    dm_dt = d4(lambda s: q(x, s)[1], t, dt)
    dF_dx = d4(lambda s: q(s, t)[2], x, h)
    assert np.max(np.abs(drho_dt + dm_dx)) < 1e-6 * np.max(np.abs(dm_dx))
    assert np.max(np.abs(dm_dt + dF_dx)) < 1e-6 * np.max(np.abs(dF_dx))


@pytest.mark.parametrize("par", [P, PD, dict(P, A=-0.02)], ids=["dimless", "glass", "neg"])
def test_breaking_time_against_characteristic_crossing(par):
    tb = breaking_time(**par)
    x0 = np.linspace(0, par["L"], 200001)
    rho0, _ = simple_wave_initial(x0, **par)
    lam = characteristic_speed(rho0, k=par["k"], rho_s=par["rho_s"], alpha_c=par["alpha_c"],
                               alpha0=par["alpha0"])
    dlam = np.diff(lam)
    t_cross = np.min(-np.diff(x0)[dlam < 0] / dlam[dlam < 0])  # first neighbour crossing
    assert tb == pytest.approx(t_cross, rel=1e-6)
    with pytest.raises(ValueError):
        simple_wave_exact(x0[:5], 1.01 * tb, **par)


def test_cell_average():
    N = 50
    edges = np.linspace(0.0, 1.0, N + 1)
    rb, mb = simple_wave_cell_average(edges, 0.0, **P)
    h = edges[1] - edges[0]
    exact = P["rho_s"] * (P["alpha0"] + P["A"] / (2 * np.pi * h)
                          * (np.cos(2 * np.pi * edges[:-1]) - np.cos(2 * np.pi * edges[1:])))
    np.testing.assert_allclose(rb, exact, rtol=1e-14)
    # at t > 0 the averages converge to a fine quadrature, conserve mass and momentum
    tb = breaking_time(**P)
    rb, mb = simple_wave_cell_average(edges, 0.6 * tb, **P)
    rb16, mb16 = simple_wave_cell_average(edges, 0.6 * tb, **P, order=16)
    np.testing.assert_allclose(rb, rb16, rtol=1e-13)
    np.testing.assert_allclose(mb, mb16, rtol=1e-10, atol=1e-15)
    r0, m0 = simple_wave_cell_average(edges, 0.0, **P)
    assert np.sum(rb) * h == pytest.approx(np.sum(r0) * h, rel=1e-13)
    assert np.sum(mb) * h == pytest.approx(np.sum(m0) * h, rel=1e-9, abs=1e-14)


def test_rejects_uncompressed_states():
    with pytest.raises(ValueError):
        simple_wave_initial(np.zeros(3), **dict(P, A=0.05))
