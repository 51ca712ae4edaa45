"""Convergence orders against exact solutions (issue: >= 0.8 on Riemann problems, >= 1.8 smooth)."""
import numpy as np
import pytest

from hertzflow.analysis import convergence
from hertzflow.exact import riemann_hertz


def fitted_orders(res):
    """Least-squares slope of log(error) against log(cells), per variable."""
    x = np.log(res["cells"].astype(float))
    return [-np.polyfit(x, np.log(res["errors"][:, j]), 1)[0] for j in range(res["errors"].shape[1])]


def test_riemann_hertz_order(examples):
    res = convergence.study(examples / "riemann_1d.toml", [400, 800, 1600, 3200])
    print("\n" + convergence.format_table(res))
    assert min(fitted_orders(res)) >= 0.8
    assert res["errors"][-1].max() < 5e-4


def test_sod_order(examples):
    res = convergence.study(examples / "sod.toml", [200, 400, 800, 1600])
    print("\n" + convergence.format_table(res))
    assert min(fitted_orders(res)) >= 0.8


def test_smooth_simple_wave_second_order(examples):
    res = convergence.study(examples / "simple_wave_1d.toml", [100, 200, 400, 800])
    print("\n" + convergence.format_table(res))
    assert min(fitted_orders(res)) >= 1.8
    assert np.all(res["orders"] >= 1.8)


def test_model_note_test_vector():
    """model.md: k = 1, rho_c = 1, rho 1.2 | 0.9 at rest."""
    s = riemann_hertz.solve(1.0, 1.0, left=(1.2, 0.0), right=(0.9, 0.0))
    assert s.density_star == pytest.approx(1.0844071, abs=1e-7)
    assert s.velocity_star == pytest.approx(0.1012818, abs=1e-7)
    assert s.speeds["right_shock"] == pytest.approx(0.5955882, abs=1e-7)
    assert s.speeds["left_head"] == pytest.approx(-1.0310900, abs=1e-7)
    assert s.speeds["left_tail"] == pytest.approx(-0.8419533, abs=1e-7)


def test_numerical_star_state_matches_test_vector():
    """The solver itself, on the dimensionless test vector (ideal of a 'demanding user')."""
    from hertzflow.simulation import run

    # k = 1 J/kg and rho_c = 1 from grain data: rho_s = 1/alpha_c, pick E to give k = 1.
    import math

    D, nu, alpha_c = 1.0, 0.0, 0.5
    rho_s = 1.0 / alpha_c
    m = rho_s * math.pi * D**3 / 6
    K = 1.0 * m / (0.4 * D**2.5)  # k = 0.4 K D^2.5 / m = 1
    E = K * 3 * (1 - nu**2) / math.sqrt(D)
    case = {
        "name": "vector",
        "material": dict(model="hertz", grain_density=rho_s, grain_diameter=D, young_modulus=E,
                         poisson_ratio=nu, critical_volume_fraction=alpha_c),
        "grid": {"lower": [-1.5], "upper": [1.0], "cells": [1000]},
        "time": {"end": 1.0, "outputs": 1},
        "initial": {"type": "riemann", "left": {"volume_fraction": 1.2 * alpha_c}, "right": {"volume_fraction": 0.9 * alpha_c}},
    }
    ds = run(case)
    x = ds.x.values
    rho = ds.density.isel(time=-1).values
    u = ds.velocity.isel(time=-1).values
    plateau = (x > -0.7) & (x < 0.5)
    assert np.median(rho[plateau]) == pytest.approx(1.0844071, rel=1e-4)
    assert np.median(u[plateau]) == pytest.approx(0.1012818, rel=1e-3)
    assert ds.attrs["l1_error_density"] < 2e-3
