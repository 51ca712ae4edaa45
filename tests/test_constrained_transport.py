"""Constrained transport of the distortion (``numerics.distortion = "constrained"``, numerics.step).

The conservative form ``dA_ij/dt + d(A_ik u_k)/dx_j = 0`` changes each row ``A_i`` by a gradient, so
``curl A_i`` is constant; constrained transport keeps a node-centred discrete curl of ``A_i`` to
round-off, where the plain face fluxes let it drift, and leaves grid-aligned problems unchanged.
"""
import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

from conftest import case_dict
from hertzflow.io.config import CaseError, load_case
from hertzflow.numerics.loop import advance
from hertzflow.simulation import Simulation

H = 0.05  # cell size [m]


def _sim(cells, **numerics):
    c = case_dict("riemann_1d")
    c["material"] = {**c["material"], "model": "granular", "threshold_drop": 0.04, "shear_scale": 0.1,
                     "shear_modulus": 1e8}
    d = len(cells)
    c["grid"] = {"lower": [0.0] * d, "upper": [n * H for n in cells], "cells": list(cells)}
    c["boundary"] = {f"{a}_{s}": "periodic" for a in "xyz"[:d] for s in ("lower", "upper")}
    c["time"].update(end=1e-3, outputs=1)
    c["output"] = {"exact": False}
    c["numerics"] = {"flux": "acoustic", **numerics}
    return Simulation.from_case(c)


def _advance(sim, q0, stop, constrained):
    dx = tuple(jnp.asarray(v, jnp.float64) for v in sim.grid.dx)
    scheme = dataclasses.replace(sim.scheme, constrained=constrained)
    out = advance(scheme, sim.eq, sim.faces, q0, 0.0, stop, 100000, dx, 1e-12 * stop)
    assert int(out["status"]) == 1
    return np.asarray(out["q"]), int(out["steps"])


def _stirred(sim, amplitude=2.0):
    """Compacted grains (volume fraction 0.62, compatible isotropic distortion) stirred by a smooth,
    periodic velocity field with both rotation and compression, along no grid axis."""
    eq = sim.eq
    X = sim.grid.mesh()
    d = eq.dim
    L = [n * H for n in sim.grid.cells]
    k = [2 * np.pi / l for l in L]
    u = []
    for a in range(d):
        b, c = (a + 1) % d, (a + 2) % d
        u.append(amplitude * (np.sin(k[b] * X[b] + 0.3 * a) * np.cos(k[c] * X[c] if d == 3 else 0.0)
                              + 0.5 * np.cos(k[a] * X[a] + k[b] * X[b])))
    alpha = 0.62
    rho = 2700.0 * alpha * np.ones_like(X[0])
    iso = (alpha / 0.6) ** (1.0 / d)
    A = [iso * (i == j) * np.ones_like(rho) for i in range(d) for j in range(d)]
    w = np.stack([rho] + u + A)
    return eq.to_conserved(jnp.asarray(w))


def _node_curl(A, d):
    """The node-centred curl that constrained transport keeps: for each row ``i`` and pair ``a < b``,
    ``delta_b mean_a A_ia - delta_a mean_b A_ib`` (periodic; differences and means of neighbours)."""
    mean = lambda f, ax: 0.5 * (f + np.roll(f, -1, ax))  # noqa: E731 (cell i and i + 1: at i + 1/2)
    diff = lambda f, ax: (np.roll(f, -1, ax) - f) / H  # noqa: E731
    out = []
    for i in range(d):
        for a in range(d):
            for b in range(a + 1, d):
                out.append(diff(mean(A[i][a], a), b) - diff(mean(A[i][b], b), a))
    return np.stack(out)


def _distortion(eq, q):
    return [[q[eq.a_index(i, j)] for j in range(eq.dim)] for i in range(eq.dim)]


@pytest.mark.parametrize("cells", [(32, 24), pytest.param((10, 8, 12), marks=pytest.mark.slow)], ids=["2d", "3d"])
def test_constrained_transport_keeps_the_node_curl(cells):  # 3D: a slow test (33 s of CI's 2 cores, 2026-12-25)
    """From a curl-free state stirred along no grid axis, the node curl of ``A`` stays at round-off with
    constrained transport (relative to the change of ``A`` over a cell); the plain face fluxes let it drift
    by a part in a hundred or so (the measured values below)."""
    sim = _sim(cells)
    eq = sim.eq
    d = eq.dim
    q0 = _stirred(sim)
    stop = 2e-3 if d == 2 else 3e-4  # 2D: a wave crosses the grid about once
    curl0 = _node_curl(_distortion(eq, np.asarray(q0)), d)
    assert np.abs(curl0).max() < 1e-12
    result = {}
    for constrained in (True, False) if d == 2 else (True,):  # 3D: one compile (the drift is measured below)
        q, steps = _advance(sim, q0, stop, constrained)
        dA = [[q[eq.a_index(i, j)] - np.asarray(q0[eq.a_index(i, j)]) for j in range(d)] for i in range(d)]
        change = max(np.abs(x).max() for row in dA for x in row)
        result[constrained] = (np.abs(_node_curl(dA, d)).max() * H, change, steps)
    kept, change, steps = result[True]
    assert steps > 20 and change > 5e-4  # the stirring deforms the grains
    # measured (the curl times the cell size; A is about 1): 2D 3.4e-15 against 3.5e-4 (A changed by
    # 2.2e-3) after 205 steps, 3D 1.8e-15 against 1.1e-4 (A changed by 1.0e-3) after 48
    assert kept < 1e-14 * steps, result
    if d == 2:
        assert result[False][0] > 0.05 * change, result


def test_constrained_transport_leaves_a_grid_aligned_problem_unchanged():
    """A compaction and shear Riemann problem along x on a 2D grid: the faces across x carry the cell
    values, the node values return the face values along x, and the run equals the plain one to round-off."""
    sim = _sim((64, 4))
    eq = sim.eq
    X = sim.grid.mesh()
    left = X[0] < 32 * H
    alpha = np.where(left, 0.63, 0.61)
    rho = 2700.0 * alpha
    u = [np.zeros_like(rho), np.where(left, 1.5, -0.5)]  # a transverse jump: shear waves along x
    iso = (alpha / 0.6) ** 0.5
    A = [iso, np.where(left, 0.02, 0.0) * iso, 0 * iso, iso]
    q0 = eq.to_conserved(jnp.asarray(np.stack([rho] + u + A)))
    a, steps = _advance(sim, q0, 2e-3, True)
    b, steps_b = _advance(sim, q0, 2e-3, False)
    assert steps == steps_b > 20
    assert np.abs(b[2] - np.asarray(q0[2])).max() > 100.0  # the shear waves carry momentum
    for k in range(eq.nvar):
        scale = max(np.abs(b[k]).max(), 1e-300)
        assert np.abs(a[k] - b[k]).max() <= 1e-12 * scale, (eq.conserved_names[k], np.abs(a[k] - b[k]).max())


@pytest.mark.parametrize("grid, numerics, message", [
    ([20], {}, "granular model in 2D or 3D"),
    ([8, 8], {"reconstruction": "godunov"}, "needs numerics.reconstruction = 'muscl-hancock'"),
    ([8, 8], {"positivity": True}, "numerics.positivity = false"),
])
def test_constrained_transport_rejects_what_it_cannot_do(grid, numerics, message):
    c = case_dict("riemann_1d")
    c["material"] = {**c["material"], "model": "granular"}
    d = len(grid)
    c["grid"] = {"lower": [0.0] * d, "upper": [1.0] * d, "cells": grid}
    c["boundary"] = {f"{a}_{s}": "periodic" for a in "xyz"[:d] for s in ("lower", "upper")}
    c["numerics"] = {"distortion": "constrained", **numerics}
    with pytest.raises(CaseError) as err:
        load_case(c)
    assert str(err.value).startswith("numerics.distortion = 'constrained'"), str(err.value)
    assert message in str(err.value)


def test_constrained_transport_keeps_a_heap_under_the_gravity_ramp_compatible():
    """The 20 degree heap of examples/pile_stability_2d.toml built stress-free and loaded by the gravity
    ramp (its variant "..., gravity ramp", coarsened to 24 x 8, to 1 s): constrained transport keeps the
    incompatibility of the bulk's distortion far below that of the plain faces, and the bulk creeps more
    slowly.  It still creeps (docs/piles.md, "constrained transport keeps the heap in contact longer")."""
    import tomllib

    from conftest import EXAMPLES
    from hertzflow.analysis import heap
    from hertzflow.simulation import run

    case = tomllib.loads((EXAMPLES / "pile_stability_2d.toml").read_text())
    variant = next(v["set"] for v in case["piles"]["variant"] if v["name"].endswith("gravity ramp"))
    case = {k: v for k, v in case.items() if k not in ("study", "piles")}
    late = {}
    for label, extra in (("constrained", ['numerics.distortion="constrained"']), ("plain", [])):
        ds = run(case, variant + extra + ["grid.cells=[24,8]", "time.end=1.0", "time.outputs=4"])
        rows = [(heap.involution(ds, k)["curl_rms"], heap.stress_state(ds, k)["bulk_speed"])
                for k in range(len(ds.time)) if ds.time.values[k] >= 0.5]
        late[label] = np.max(rows, axis=0)
    # measured (largest over 0.5-1 s): curl_h(A) dx 3.9e-3 against 5.4e-2, bulk speed 3.0 against 20.7 mm/s
    assert late["constrained"][0] < 0.25 * late["plain"][0], late
    assert late["constrained"][1] < 0.5 * late["plain"][1], late
    assert late["constrained"][1] > 1e-4, late  # it still creeps
