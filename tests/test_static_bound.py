"""The static bound of the acoustic flux on MUSCL-Hancock faces (``numerics.static_bound``, numerics.step).

At rest the acoustic flux's face velocity is ``(t_R - t_L)/(Z_L + Z_R)``, so a bed is static only where
the reconstructed traction is continuous; minmod clips the stress's extrema, and the bed creeps until
its traction is linear along every grid line (docs/ballast.md, "Why").  The bound takes at most the
jump of the cell tractions beyond the static balance, ``J = t_k+1 - t_k + dx_a (sum_{b != a}
d sigma_ib/dx_b + rho_f g_i)``, which vanishes in a discrete equilibrium.
"""
import tempfile

import jax.numpy as jnp
import numpy as np
import pytest

from conftest import EXAMPLES, case_dict
from hertzflow.io.config import CaseError, load_case
from hertzflow.numerics import step
from hertzflow.simulation import Simulation, run

H = 0.05


def _eq(d=2):
    c = case_dict("riemann_1d")
    c["material"] = {**c["material"], "model": "granular", "threshold_drop": 0.04, "shear_scale": 0.1,
                     "shear_modulus": 1e8}
    c["grid"] = {"lower": [0.0] * d, "upper": [8 * H] * d, "cells": [8] * d}
    c["boundary"] = {f"{a}_{s}": "periodic" for a in "xyz"[:d] for s in ("lower", "upper")}
    c["output"] = {"exact": False}
    c["numerics"] = {"flux": "acoustic", "static_bound": True}
    c["physics"] = {"gravity": [0.0, -9.81] if d == 2 else [0.0, 0.0, -9.81]}
    return Simulation.from_case(c).eq


def _state(eq, shape, rng, alpha=0.62, spread=2e-3, speed=0.0):
    """Compacted grains with a random distortion near the isotropic one (primitive variables)."""
    d = eq.dim
    iso = (alpha / 0.6) ** (1.0 / d)
    rho = 2700.0 * alpha * (1.0 + 1e-3 * rng.standard_normal(shape))
    u = [speed * rng.standard_normal(shape) for _ in range(d)]
    A = [iso * (i == j) + spread * rng.standard_normal(shape) for i in range(d) for j in range(d)]
    return jnp.asarray(np.stack([rho] + u + A))


def test_bound_removes_the_creep_of_a_jump_the_balance_accounts_for():
    """Two cells at rest with a traction jump: without the bound the face moves at ``jump / (Z_L + Z_R)``
    and carries mass; bounded by a zero jump beyond the balance it does not move, and the traction
    (momentum flux) is the same; a bound larger than the jump, or off, changes nothing."""
    eq = _eq()
    rng = np.random.default_rng(3)
    ql, qr = (eq.to_conserved(_state(eq, (1, 6), rng)) for _ in range(2))
    free = np.asarray(eq.acoustic_flux(ql, qr, 0))
    assert np.abs(free[0]).min() > 1.0  # kg/m2/s: the creep of an unbalanced jump
    sig_l, sig_r = eq.stress(ql), eq.stress(qr)
    jump = [sig_r[i][0] - sig_l[i][0] for i in range(2)]
    on = jnp.ones(ql.shape[1:], bool)
    held = np.asarray(eq.acoustic_flux(ql, qr, 0, bound=([0.0 * j for j in jump], on)))
    np.testing.assert_array_equal(held[0], 0.0)  # no mass
    np.testing.assert_array_equal(held[3:], 0.0)  # no distortion
    np.testing.assert_allclose(held[1:3], free[1:3], rtol=1e-12)  # the same traction
    for bound in (([2.0 * j for j in jump], on), ([0.0 * j for j in jump], ~on)):
        np.testing.assert_allclose(np.asarray(eq.acoustic_flux(ql, qr, 0, bound=bound)), free, rtol=1e-13)
    # of the opposite sign the jump is no creep either (minmod)
    np.testing.assert_array_equal(np.asarray(eq.acoustic_flux(ql, qr, 0, bound=([-j for j in jump], on)))[0], 0.0)


@pytest.mark.parametrize("d", [2, 3])
def test_bound_is_the_cell_jump_beyond_the_static_balance(d):
    """``_static_bounds`` against the formula evaluated with numpy on a random padded state (periodic
    axes: centred differences everywhere), on every axis and traction component."""
    eq = _eq(d)
    ng = step.GHOSTS
    n = (6, 5, 4)[:d]
    dx = (0.05, 0.04, 0.03)[:d]
    rng = np.random.default_rng(7)
    w = _state(eq, tuple(k + 2 * ng for k in n), rng, spread=1e-2)
    kinds = (("periodic", "periodic"),) * d
    out = step._static_bounds(eq, w, dx, kinds)
    q = eq.to_conserved(w)
    sig = [[np.asarray(s) for s in row] for row in eq.stress(q)]
    rho = np.asarray(w[0])
    contact = np.asarray(eq.in_contact(q))
    g = eq.gravity
    for a in range(d):
        J, on = out[a]
        for i in range(d):
            X = sum((np.roll(sig[i][b], -1, b) - np.roll(sig[i][b], 1, b)) / (2 * dx[b]) for b in range(d) if b != a)
            t = sig[i][a]
            ref = np.roll(t, -1, a) - t + dx[a] * (0.5 * (X + np.roll(X, -1, a)) + 0.5 * (rho + np.roll(rho, -1, a)) * g[i])
            # faces between padded cells ng-1+k and ng+k along a, the interior across
            sl = tuple(slice(ng - 1, ng + n[b]) if b == a else slice(ng, ng + n[b]) for b in range(d))
            np.testing.assert_allclose(np.asarray(J[i]), ref[sl], rtol=1e-10, atol=1e-8 * np.abs(ref).max())
        both = (contact & np.roll(contact, -1, a))[sl]
        inner = np.zeros(n[a] + 1, bool)
        inner[1:-1] = True
        expect = both & inner.reshape([-1 if b == a else 1 for b in range(d)])
        np.testing.assert_array_equal(np.asarray(on), expect)
        assert 0 < expect.sum() < expect.size


@pytest.mark.parametrize("direction", ["x", "diagonal"])
def test_static_bound_leaves_the_waves_of_a_riemann_pair(direction):
    """Moving grains have a momentum residual, so the bound seldom binds in a wave: the periodic 2D
    Riemann pairs of test_hyperelastic (compaction, along x and along the diagonal, acoustic flux)
    keep their L1 error against the exact solution to within 5 % (measured: +0.5 % and +2.7 %)."""
    import dataclasses

    from test_hyperelastic import T_END, _along, _exact_pair, _pair_sim

    exact = _exact_pair(T_END)
    err = []
    for bound in (False, True):
        sim = _pair_sim("granular", direction, threshold_drop=0.0)
        sim.scheme = dataclasses.replace(sim.scheme, flux="acoustic", static_bound=bound)
        err.append(np.mean(np.abs(_along(sim.run(), direction)[0] - exact)))
    assert err[1] < 1.05 * err[0], err
    assert err[1] != err[0]  # the bound does bind somewhere


SLOW = {"grid.cells": [48, 16], "grid.upper": [2.4, 0.4], "time.end": 0.105, "time.outputs": 21,
        "boundary.y_upper.first": 1.2, "boundary.y_upper.number": 1, "boundary.y_upper.duration": 0.2,
        "boundary.y_upper.count": 1, "boundary.y_upper.amplitude": 1e3, "relaxation.loose_grains": False,
        "output.probes": [{"name": "s", "position": [1.21, 0.2875]}]}


def _slow_load(**over):
    with tempfile.TemporaryDirectory() as tmp:
        ds = run(EXAMPLES / "ballast_track_2d.toml", {**SLOW, **over}, output=tmp)
    assert ds.attrs["status"] == "completed"
    sv = -(ds.stress_yy - ds.stress_yy.isel(time=0)).transpose("time", "x", "y").values
    i = int(np.searchsorted(ds.x.values, 1.2))  # the cell right of the sleeper's centre (a face)
    top = 0.5 * (sv[-1, i - 1, -1] + sv[-1, i, -1])
    column = 0.5 * (sv[-1, i - 1] + sv[-1, i]) / top  # at the sleeper's centre, by depth
    return ds, column, sv[-1]


@pytest.mark.slow  # 36-46 s of CI's 2 cores (2026-12-25); the bound's face-level tests above and below stay in CI
def test_static_bound_spreads_a_slow_load_where_minmod_carries_it_down_as_a_column():
    """A slow (0.2 s) 1 kPa sleeper load at its peak on 48 x 16 cells (2.4 x 0.4 m, the sleeper in the
    middle), the vertical stress under the sleeper over the top cell's: plain MUSCL-Hancock carries
    0.95 and 0.94 of it to 0.21 and 0.34 m (a column); with the bound 0.87 and 0.81 (the elastic layer
    on a rigid base: 0.67 and 0.52; first-order balanced faces on 132 x 16: 0.83 and 0.66).  The layer
    starts at rest and stays there to round-off until the load, the run stays mirror-symmetric about
    the sleeper, and the stress falls with depth."""
    plain = _slow_load(**{"time.outputs": 1})[1]
    ds, column, sv = _slow_load(**{"numerics.static_bound": True})
    depth = 0.4 - ds.y.values
    at = lambda z: float(np.interp(z, depth[::-1], column[::-1]))  # noqa: E731
    assert np.all(plain[[2, 7, 11]] > 0.9), plain  # 0.34, 0.21, 0.11 m: the column of plain MUSCL-Hancock
    assert at(0.2125) < 0.9 and at(0.3375) < 0.85, (at(0.2125), at(0.3375))
    assert np.all(np.diff(column[::-1][1:]) < 0)  # falls with depth below the top cell
    before = ds.sel(time=0.005)  # the load starts at 0.005 s
    assert float(np.abs(before.velocity_y).max()) < 1e-10 and float(np.abs(before.velocity_x).max()) < 1e-10
    assert np.abs(sv - sv[::-1]).max() < 1e-3 * np.abs(sv).max()


@pytest.mark.parametrize("numerics, needs", [
    ({"flux": "rusanov"}, "numerics.flux = 'acoustic'"),
    ({"flux": "acoustic", "reconstruction": "godunov"}, "reconstruction = 'muscl-hancock'"),
    ({"flux": "acoustic", "positivity": True}, "positivity = false"),
])
def test_static_bound_rejects_schemes_it_does_not_apply_to(tmp_path, numerics, needs):
    import tomllib

    case = tomllib.loads((EXAMPLES / "ballast_track_2d.toml").read_text())
    case["numerics"] = {**{k: v for k, v in case["numerics"].items() if k != "flux"}, **numerics, "static_bound": True}
    if numerics.get("flux") == "rusanov":
        case["numerics"].pop("surface_distortion")
    with pytest.raises(CaseError, match=r"numerics.static_bound = true: .*" + needs.replace("(", r"\(")):
        load_case(case)


def test_static_bound_is_not_for_one_dimension():
    c = case_dict("riemann_1d")
    c["material"] = {**c["material"], "model": "granular"}
    c["numerics"] = {"flux": "acoustic", "static_bound": True}
    with pytest.raises(CaseError, match="numerics.static_bound = true: .*2 or 3 grid axes"):
        load_case(c)


def test_static_bound_runs_in_one_pass():
    """Strips would cut the bound's stress gradients at their edges: with the bound the step takes the
    grid in one pass, whatever ``numerics.strip_cells`` says."""
    plain = step.Scheme(reconstruction="muscl-hancock", flux="acoustic", strip_cells=4096)
    assert step.strip_rows(plain, (256, 64)) > 0
    bounded = step.Scheme(reconstruction="muscl-hancock", flux="acoustic", strip_cells=4096, static_bound=True)
    assert step.strip_rows(bounded, (256, 64)) == 0
