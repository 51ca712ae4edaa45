"""Studies: continuum against the discrete Hertz bead chain (hertzflow.studies).

* ``wave_speed``: sound speed vs static force (c0 ~ F0^(1/6), Coste et al. 1997)
  and piston shock speeds vs amplitude (Rankine-Hugoniot, chain fronts,
  Nesterenko's solitary waves);
* ``chain_riemann``: the paper's Riemann problem, continuum vs exact vs the
  coarse-grained chain.

Tolerances are the measured values with a margin (quoted beside each).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from hertzflow import cli
from hertzflow.studies import STUDIES, study_kind

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
WAVE = EXAMPLES / "wave_speed_1d.toml"
CHAIN = EXAMPLES / "riemann_chain_1d.toml"

# a smaller Riemann problem for the default test run: half the domain and time
SMALL_RIEMANN = [
    "grid.lower=[-10.0]",
    "grid.upper=[5.0]",
    "grid.cells=[600]",
    "time.end=0.005",
    "time.outputs=10",
]


def _run(case, out, overrides=()):
    argv = ["run", str(case), "-o", str(out), "-q"]
    for o in overrides:
        argv += ["--set", o]
    return cli.main(argv)


# --------------------------------------------------------------------------- wave_speed


@pytest.fixture(scope="module")
def wave(tmp_path_factory):
    """The shipped wave_speed example, run once through the CLI (about 10 s)."""
    out = tmp_path_factory.mktemp("wave_speed")
    assert _run(WAVE, out) == 0
    return xr.load_dataset(out / "wave_speed_1d.nc"), out


def test_registry_and_outputs(wave, capsys):
    assert study_kind(WAVE) == "wave_speed" and study_kind(CHAIN) == "chain_riemann"
    assert {"wave_speed", "chain_riemann"} <= set(STUDIES)
    ds, out = wave
    assert (out / "wave_speed_1d.png").stat().st_size > 10_000
    assert ds.force.attrs["units"] == "N" and ds.continuum_speed.attrs["units"] == "m s-1"
    for name in ("continuum_speed", "chain_speed", "formula_speed", "coste_speed"):
        assert ds[name].dims == ("force",)
    for name in ("continuum_shock_speed", "rh_shock_speed", "chain_mean_front_speed", "nesterenko_speed"):
        assert ds[name].dims == ("force_ratio",)
    F = ds.force.values
    assert F.max() / F.min() >= 1e4  # four decades


def test_continuum_sound_speed_is_the_chain_c0(wave):
    ds, _ = wave
    c0 = ds.formula_speed.values
    # required 1 %; measured +9.3e-5 at every force (the pulse amplitude's nonlinearity)
    np.testing.assert_array_less(np.abs(ds.continuum_speed.values / c0 - 1), 1e-3)
    # the peak (parabolic fit) lags the numerical diffusion: measured +1.4e-3
    np.testing.assert_array_less(np.abs(ds.continuum_peak_speed.values / c0 - 1), 5e-3)
    # the discrete chain: measured +1.1e-4 vs c0, -2e-5 vs the continuum
    np.testing.assert_array_less(np.abs(ds.chain_speed.values / c0 - 1), 1e-3)
    np.testing.assert_array_less(np.abs(ds.continuum_speed.values / ds.chain_speed.values - 1), 1e-3)


def test_one_sixth_law(wave):
    ds, _ = wave
    a = ds.attrs
    # required 1 %; measured 0.166312 = (1/6)(1 - 2.1e-3): the (1 - delta0) factor in L
    for who in ("continuum", "chain", "formula"):
        assert a[f"slope_{who}"] == pytest.approx(1 / 6, rel=0.01)
    assert a["slope_coste"] == pytest.approx(1 / 6, rel=1e-12)
    # Coste's small-deformation law is the formula without (1 - delta0)
    d = ds.overlap_ratio.values
    np.testing.assert_allclose(ds.coste_speed.values * (1 - d), ds.formula_speed.values, rtol=1e-12)
    assert ds.overlap_ratio.values.max() < 4e-3  # so the factor stays below 0.4 %


def test_shock_speeds(wave):
    ds, _ = wave
    rh = ds.rh_shock_speed.values
    # continuum numerical vs Rankine-Hugoniot: measured |.| <= 2e-5
    np.testing.assert_array_less(np.abs(ds.continuum_shock_speed.values / rh - 1), 1e-3)
    assert np.all(rh > ds.attrs["reference_sound_speed"])
    assert np.all(np.diff(rh) > 0)
    # chain mean front runs ahead of the continuum shock: measured +0.09 % (F1/F0 = 1.5)
    # ... +2.5 % (F1/F0 = 8), growing with the amplitude
    mean = ds.chain_mean_front_speed.values / ds.continuum_shock_speed.values - 1
    assert np.all(mean > 0) and np.all(mean < 0.04)
    # momentum-equivalent front (= RH exactly if the mean piston force is F1): measured
    # +5e-5 ... +2.6e-3
    mom = ds.chain_momentum_front_speed.values / rh - 1
    assert np.all(np.abs(mom) < 5e-3)
    # the leading edge is a solitary wave of its own peak force: measured -0.15 % ... +1.1 %
    lead = ds.chain_leading_front_speed.values / ds.nesterenko_speed.values - 1
    assert np.all(np.abs(lead) < 0.03)
    assert np.all(ds.chain_leading_peak_force.values > ds.downstream_force.values)


@pytest.mark.parametrize(
    "override, words",
    [
        ("sound.forces=[-1.0, 2.0]", ["sound.forces[0]", "-1.0", "greater than 0"]),
        ("sound.forces=[1.0]", ["sound.forces", "at least 2"]),
        ("sound.colour=1", ["sound.colour", "unknown key"]),
        ("sound.domain=5.0", ["sound.domain = 5.0", ">= 10 * sound.width + sound.travel"]),
        ("shock.force_ratios=[0.5]", ["shock.force_ratios[0] = 0.5", "greater than 1"]),
        ("numerics.precision='float32'", ["numerics.precision = 'float32'", "float64"]),
        ("sound.chain_beads=100", ["sound.chain_beads = 100"]),
    ],
)
def test_wave_speed_bad_input(tmp_path, capsys, override, words):
    assert _run(WAVE, tmp_path, [override]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    for w in words:
        assert w in err
    assert not list(tmp_path.iterdir())  # nothing computed


# --------------------------------------------------------------------------- chain_riemann


@pytest.fixture(scope="module")
def riemann(tmp_path_factory):
    out = tmp_path_factory.mktemp("chain_riemann")
    assert _run(CHAIN, out, SMALL_RIEMANN) == 0
    return xr.load_dataset(out / "riemann_chain_1d.nc"), out


def test_chain_riemann_outputs(riemann):
    ds, out = riemann
    assert (out / "riemann_chain_1d.png").stat().st_size > 10_000
    assert float(ds.time[-1]) == pytest.approx(0.005)
    assert ds.chain_velocity.dims == ("time", "x_chain")
    assert ds.attrs["coarse_cell_width"] == pytest.approx(4 * 0.05)
    # beads fill the domain with the initial spacing D alpha_c / alpha
    x = ds.bead_position.values[0]
    L = np.diff(x)
    np.testing.assert_allclose(L[x[1:] < -0.1], 0.05 * 0.6 / 0.61, rtol=1e-6)
    np.testing.assert_allclose(L[x[:-1] > 0.1], 0.05 * 0.6 / 0.59, rtol=1e-6)
    # the chain conserves mass exactly; coarse-grained density is the same state far from the waves
    assert np.nanmax(np.abs(ds.chain_density.values[-1][ds.x_chain.values > 4.0] / (2700 * 0.59) - 1)) < 1e-9


def test_chain_riemann_agreement(riemann):
    ds, _ = riemann
    a = ds.attrs
    x0 = a["position"]
    # continuum vs exact: measured front travel -1.1e-3, plateau u -2.5e-5, p +3.3e-5
    assert (a["front_continuum"] - x0) / (a["front_exact"] - x0) - 1 == pytest.approx(0, abs=5e-3)
    for q in ("velocity", "pressure", "density"):
        assert a[f"plateau_{q}_continuum"] == pytest.approx(a[f"plateau_{q}_exact"], rel=1e-3)
    # chain vs continuum.  The chain conserves energy: its shock into the loose grains is a
    # dispersive front with a hot (oscillating) zone behind it, so it runs ahead of the
    # dissipative continuum shock (measured +9.0 % of the travel at 5 ms, +8.2 % at 10 ms),
    # at a slightly lower plateau velocity (measured -1.2 %) and higher mean contact
    # pressure (measured +7.1 %: a thermal part), with the same plateau density (-2.5e-4).
    front = (a["front_chain"] - x0) / (a["front_continuum"] - x0) - 1
    assert 0.0 < front < 0.15
    assert a["plateau_velocity_chain"] == pytest.approx(a["plateau_velocity_continuum"], rel=0.03)
    assert a["plateau_velocity_chain"] < a["plateau_velocity_continuum"]
    assert a["plateau_pressure_chain"] == pytest.approx(a["plateau_pressure_continuum"], rel=0.10)
    assert a["plateau_density_chain"] == pytest.approx(a["plateau_density_continuum"], rel=1e-3)
    # the rarefaction into the compacted grains is quasi-static for the chain: measured mean
    # |u - u_exact|/u* = 2.2e-2 (chain, 0.2 m cells), 8.8e-3 (continuum)
    assert a["fan_velocity_error_chain"] < 0.04
    assert a["fan_velocity_error_continuum"] < 0.015
    # the chain front is ahead at every snapshot after the first millisecond
    t = ds.time.values
    late = t > 0.001
    assert np.all(ds.front_chain.values[late] > ds.front_continuum.values[late])


@pytest.mark.parametrize(
    "override, words",
    [
        ("chain.left_end='glue'", ["chain.left_end = 'glue'", "'wall' or 'free'"]),
        ("chain.grains=3", ["chain.grains", "unknown key"]),
        ("chain.grains_per_cell=0.5", ["chain.grains_per_cell = 0.5"]),
        ("initial.left.volume_fraction=0.58", ["initial", "right-going shock"]),
        ("grid.cellz=3", ["grid.cellz", "unknown key"]),
    ],
)
def test_chain_riemann_bad_input(tmp_path, capsys, override, words):
    assert _run(CHAIN, tmp_path, [override]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    for w in words:
        assert w in err


# --------------------------------------------------------------------------- full size


@pytest.mark.slow
def test_chain_riemann_full_size(tmp_path):
    """The shipped case: 30 m, 2000 cells, 10 ms (measured numbers of docs/figures)."""
    assert _run(CHAIN, tmp_path) == 0
    a = xr.load_dataset(tmp_path / "riemann_chain_1d.nc").attrs
    x0 = a["position"]
    assert (a["front_continuum"] - x0) / (a["front_exact"] - x0) - 1 == pytest.approx(0, abs=2e-3)  # -4e-4
    front = (a["front_chain"] - x0) / (a["front_continuum"] - x0) - 1
    assert 0.04 < front < 0.12  # measured +8.2 %
    assert a["plateau_velocity_chain"] / a["plateau_velocity_continuum"] - 1 == pytest.approx(-0.017, abs=0.01)
    assert a["plateau_pressure_chain"] / a["plateau_pressure_continuum"] - 1 == pytest.approx(0.066, abs=0.03)
    assert a["fan_velocity_error_chain"] < 0.02  # measured 1.15e-2


@pytest.mark.slow
def test_wave_speed_refined(tmp_path):
    """Four times finer continuum grid: the peak speed converges to c0 as well."""
    assert _run(WAVE, tmp_path, ["sound.cells=1600", "shock.cells=4000", "shock.force_ratios=[2.0]"]) == 0
    ds = xr.load_dataset(tmp_path / "wave_speed_1d.nc")
    c0 = ds.formula_speed.values
    # measured: peak +8.0e-4 (+1.4e-3 on the shipped grid), centroid +8.8e-5 (+9.3e-5)
    np.testing.assert_array_less(np.abs(ds.continuum_peak_speed.values / c0 - 1), 1.2e-3)
    np.testing.assert_array_less(np.abs(ds.continuum_speed.values / c0 - 1), 2e-4)
    assert float(ds.continuum_shock_speed[0] / ds.rh_shock_speed[0]) == pytest.approx(1, abs=1e-4)
