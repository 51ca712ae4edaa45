"""numerics.positivity: Zhang-Shu scaling of the MUSCL-Hancock face values and an
a posteriori first-order fallback keep density and thermal energy positive near vacuum.

Measured with this file's cases (float64, CPU):

* ideal-gas double rarefaction ``u = -+5`` and ``-+10``, ``p = 0.4`` (vacuum forms:
  ``u_R - u_L >= 2 (a_L + a_R)/(gamma - 1) = 7.48``), with the Sod example's numerics
  (MC limiter, HLL, cfl 0.8): without the option both stop (``NonPhysicalError``:
  negative thermal energy at the centre after 0.007 s / 0.0014 s on 200 cells); with
  it they run to the end with L1(density) 1.58e-2 / 1.71e-2 (200 cells), and the
  -+5 case converges (1.10e-2 on 400, 6.28e-3 on 800 cells);
* Toro's 123 problem (``u = -+2``) survives without the option; with it the result
  is the same to round-off (nothing is limited);
* a loose layer (alpha = 0.3 above alpha = 1e-6) falling 0.5 m onto a floor, walls
  at both ends: without the option the run stops in its first step (at rest the
  signal speed is zero, so that step is the whole output interval); with it the
  layer lands, bounces and settles into a layer of alpha ~ 0.605 (barotropic;
  the full variant finishes too, its grains heated by the impact), mass
  conserved to 1e-15;
* the smooth simple wave keeps order 2.1 (50-100-200 cells) and its and the Riemann
  example's errors are unchanged to round-off (nothing is limited there).
"""
import json
from pathlib import Path

import numpy as np
import pytest

from conftest import case_dict
from hertzflow.simulation import NonPhysicalError, run

REFERENCE = Path(__file__).resolve().parent / "regression" / "examples.json"
# analysis.exact_for_case averages the exact velocity as (rho u)/rho: 0/0 in the vacuum
# gap (so l1_error_velocity is NaN there); density and pressure are unaffected.
exact_vacuum = pytest.mark.filterwarnings("ignore:invalid value encountered in divide:RuntimeWarning")


def _double_rarefaction(u, cells, positivity, bc="transmissive"):
    """Ideal gas ``(1, -u, 0.4) | (1, +u, 0.4)`` with the Sod example's numerics."""
    c = case_dict("sod")
    c["initial"]["left"] = {"density": 1.0, "velocity": -u, "pressure": 0.4}
    c["initial"]["right"] = {"density": 1.0, "velocity": u, "pressure": 0.4}
    c["grid"]["cells"] = [cells]
    # stop before the fan heads (speed u + a) reach the boundaries
    c["time"].update(end={2.0: 0.15, 5.0: 0.05, 10.0: 0.03}[u], outputs=1)
    c["numerics"]["positivity"] = positivity
    c["boundary"] = {"x_lower": bc, "x_upper": bc}
    return c


@exact_vacuum
@pytest.mark.parametrize("u", [5.0, 10.0])
def test_vacuum_rarefaction_stops_without_the_option(u):
    with pytest.raises(NonPhysicalError):
        run(_double_rarefaction(u, 200, False))


@exact_vacuum
@pytest.mark.parametrize("u, bound", [(5.0, 0.018), (10.0, 0.020)])
def test_vacuum_rarefaction_stays_positive_with_the_option(u, bound):
    ds = run(_double_rarefaction(u, 200, True))
    assert ds.attrs["status"] == "completed"
    rho = ds.density.isel(time=-1).values
    p = ds.pressure.isel(time=-1).values
    assert np.all(rho > 0) and np.all(p > 0)
    assert ds.attrs["l1_error_density"] < bound  # measured 0.0158 (u = 5), 0.0171 (u = 10)
    # the centre is (nearly) empty, as in the exact solution
    x = ds.x.values
    assert rho[np.abs(x - 0.5) < 0.02].max() < 0.02


@exact_vacuum
def test_vacuum_rarefaction_converges():
    """L1(density) of the -+5 problem: 1.58e-2 (200 cells) -> 6.28e-3 (800 cells)."""
    e200 = run(_double_rarefaction(5.0, 200, True)).attrs["l1_error_density"]
    e800 = run(_double_rarefaction(5.0, 800, True)).attrs["l1_error_density"]
    assert e800 < 0.5 * e200
    assert e800 < 8e-3


def test_toro_123_is_unchanged():
    """Toro's test 2 needs no limiting: the option changes nothing but round-off
    (a different XLA graph: 1e-14, not bit for bit)."""
    a = run(_double_rarefaction(2.0, 200, False))
    b = run(_double_rarefaction(2.0, 200, True))
    for name in ("density", "velocity", "pressure"):
        np.testing.assert_allclose(b[name].values, a[name].values, rtol=1e-12, atol=1e-14)


@exact_vacuum
def test_periodic_vacuum_conserves_to_round_off():
    """The first-order fallback keeps one flux per face (ghosts follow the cell they copy)."""
    ds = run(_double_rarefaction(10.0, 200, True, bc="periodic"))
    rho, u = ds.density.values, ds.velocity.values
    E = (rho * (ds.internal_energy.values + 0.5 * u * u)).sum(1)
    np.testing.assert_allclose(rho.sum(1), rho[0].sum(), rtol=1e-13)
    np.testing.assert_allclose((rho * u).sum(1), 0.0, atol=1e-12 * np.abs(rho * u).sum(1).max())
    np.testing.assert_allclose(E, E[0], rtol=1e-13)


# -- a granular gas falling onto a floor -----------------------------------------------
def _floor(positivity, energy="barotropic"):
    """Loose grains (alpha 0.3) in the upper half of a 1 m box over alpha = 1e-6,
    falling onto the floor under gravity, walls at both ends.  Soft grains
    (E = 1e7 Pa, rubber-like): the compacted layer is resolved (delta ~ 0.01,
    c ~ 20 m/s).  With the paper's stiff grains (E = 5e10 Pa) the runs also
    finish with the option, but the first contact is compacted far past the
    physical overlap in one step sized by the pressureless state and the layer
    is thrown back up (kinetic energy 10-1000 times the potential energy).
    """
    c = case_dict("riemann_1d")
    c["material"]["young_modulus"] = 1.0e7
    if energy == "full":
        c["material"].update(energy="full", gruneisen=0.5)
    c["grid"].update(lower=[0.0], upper=[1.0], cells=[100])
    c["time"].update(end=1.0, outputs=10, cfl=0.8)
    c["physics"] = {"gravity": [-9.81]}
    c["boundary"] = {"x_lower": "wall", "x_upper": "wall"}
    c["numerics"].update(limiter="mc", positivity=positivity)
    cold = {"pressure": 0.0} if energy == "full" else {}
    c["initial"] = {
        "type": "riemann",
        "position": 0.5,
        "left": {"volume_fraction": 1e-6, "velocity": 0.0, **cold},
        "right": {"volume_fraction": 0.3, "velocity": 0.0, **cold},
    }
    return c


def test_falling_layer_stops_without_the_option():
    """At rest the signal speed is zero: the first step is the whole output interval
    (0.1 s) and the predictor moves five cells of grains (alpha = 1.47).  (The full
    variant stops there too, measured: the round-off of e = E/rho - u^2/2 of cold
    falling grains fails ``admissible``.)"""
    with pytest.raises(NonPhysicalError):
        run(_floor(False))


@pytest.mark.parametrize("energy", ["barotropic", "full"])
def test_falling_layer_lands_on_the_floor(energy):
    ds = run(_floor(True, energy))
    assert ds.attrs["status"] == "completed"
    rho = ds.density.values
    mass = rho.sum(1)
    np.testing.assert_allclose(mass, mass[0], rtol=1e-13)
    assert np.all(rho > 0)
    x = ds.x.values
    alpha = ds.volume_fraction.isel(time=-1).values
    ke = (0.5 * rho * ds.velocity.values**2).sum(1)
    if energy == "full":
        # no collisional cooling in the model: the impact heats the grains (e up to
        # ~800 J/kg) and the thermal pressure keeps a quarter of them airborne
        assert np.all(ds.internal_energy.values >= 0)
        assert rho[-1][x < 0.3].sum() > 0.6 * mass[-1]
        return
    # all grains in one compacted layer of 0.5 * 0.3 / 0.605 = 0.248 m on the floor
    assert rho[-1][x < 0.3].sum() > 0.999 * mass[-1]
    assert 0.6 < alpha[0] < 0.62
    assert 0.22 < x[alpha > 0.5].max() < 0.27
    # landed and nearly at rest: kinetic energy < 1 % of its peak (impact at t = 0.32 s)
    assert ke[-1] < 0.01 * ke.max()


# -- smooth and reference solutions are unchanged ---------------------------------------
def test_simple_wave_stays_second_order():
    errs = []
    for n in (50, 100, 200):
        ds = run(case_dict("simple_wave_1d"), [f"grid.cells=[{n}]", "numerics.positivity=true"])
        errs.append([ds.attrs[f"l1_error_{k}"] for k in ("density", "velocity", "pressure")])
    e = np.array(errs)
    orders = np.log2(e[:-1] / e[1:])
    assert np.all(orders >= 1.8), orders  # measured 2.09-2.12
    ref = json.loads(REFERENCE.read_text())["simple_wave_1d"]  # 100 cells, option off
    for j, k in enumerate(("density", "velocity", "pressure")):
        assert e[1, j] == pytest.approx(ref[f"l1_error_{k}"], rel=0.02)  # measured: equal to 1e-12


def test_riemann_example_errors_unchanged():
    ds = run(case_dict("riemann_1d"), ["grid.cells=[500]", "numerics.positivity=true"])
    ref = json.loads(REFERENCE.read_text())["riemann_1d"]
    for k, v in ref.items():
        assert ds.attrs[k] == pytest.approx(v, rel=0.02)  # measured: identical to 1e-12
