"""Hyperelastic granular equations (model.md section 2): stress, waves, hyperbolicity, 2D vs 1D, curl drift.

The 2D runs share one grid shape and one set of faces (P x P, periodic), so the
jitted loop is compiled once for each equation set and reused.
"""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import EXAMPLES as EXAMPLES_DIR, case_dict
from hertzflow.analysis import hyperbolicity as H
from hertzflow.equations.hyperelastic import Hyperelastic
from hertzflow.exact import riemann_hertz
from hertzflow.io.config import CaseError, load_case
from hertzflow.io.netcdf import FIELDS
from hertzflow.materials import HertzMaterial
from hertzflow.materials.granular import SHEAR_LAWS, GranularMaterial, shear_strain_squared
from hertzflow.simulation import Simulation, run

GRAINS = (2700.0, 0.05, 5e10, 0.25, 0.6)  # rho_s, D, E_y, nu, alpha_c0 of examples/riemann_1d.toml
HERTZ = HertzMaterial.from_grains(*GRAINS)


def granular(**kw):
    kw = {"threshold_drop": 0.04, "shear_scale": 0.1, **kw}
    return GranularMaterial.from_grains(*GRAINS, **kw)


def _state(eq, alpha, A, u=None):
    d = eq.dim
    u = np.zeros(d) if u is None else np.asarray(u, float)
    return jnp.asarray(np.concatenate([[2700.0 * alpha], 2700.0 * alpha * u, np.asarray(A, float).ravel()]))


def _random_states(eq, n, seed, shear=0.08):
    r = np.random.default_rng(seed)
    d = eq.dim
    out = []
    for _ in range(n):
        alpha = r.uniform(0.58, 0.7)
        A = (alpha / 0.6) ** (1.0 / d) * (np.eye(d) + shear * r.normal(size=(d, d)))
        out.append(np.asarray(_state(eq, alpha, A, r.normal(0, 20, d))))
    return jnp.asarray(np.stack(out, axis=1))  # (nvar, n)


# -- case files -------------------------------------------------------------------
def _granular_case(**material):
    c = case_dict("riemann_1d")
    c["material"] = {**c["material"], "model": "granular", **material}
    return c


def test_case_file_builds_the_hyperelastic_equations():
    sim = Simulation.from_case(_granular_case(threshold_drop=0.04, shear_scale=0.1, shear_law="rational"))
    assert isinstance(sim.eq, Hyperelastic) and sim.eq.nvar == 3
    assert sim.eq.material.shear_law == "rational" and float(sim.eq.material.threshold_drop) == 0.04
    for n in sim.eq.output_names:
        assert n in FIELDS, n
    eq2 = Hyperelastic(material=granular(), gravity=(0.0, 0.0), dim=2)
    for n in eq2.output_names:
        assert n in FIELDS, n


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("threshold_drop", 0.6, "material.threshold_drop = 0.6: must be < critical_volume_fraction = 0.6"),
        ("threshold_drop", -0.01, "material.threshold_drop = -0.01: input should be greater than or equal to 0"),
        ("shear_scale", 0.0, "material.shear_scale = 0.0: input should be greater than 0"),
        ("shear_modulus", -1.0, "material.shear_modulus = -1.0: input should be greater than or equal to 0"),
        ("poisson_ratio", 0.5, "material.poisson_ratio = 0.5: input should be less than 0.5"),
    ],
)
def test_case_file_ranges(key, value, message):
    with pytest.raises(CaseError) as err:
        load_case(_granular_case(**{key: value}))
    assert str(err.value).startswith(message)


def test_case_file_rejects_unknown_shear_law_and_full_energy():
    with pytest.raises(CaseError, match="shear_law"):
        load_case(_granular_case(shear_law="cubic"))
    with pytest.raises(CaseError, match="energy"):
        load_case(_granular_case(energy="full"))
    c = case_dict("riemann_1d")
    c["numerics"]["flux"] = "acoustic"
    with pytest.raises(CaseError, match="numerics.flux = 'acoustic': needs material.model = 'granular'"):
        load_case(c)
    g = _granular_case()
    g.setdefault("numerics", {})["surface_distortion"] = "contact"
    with pytest.raises(CaseError, match="numerics.surface_distortion = 'contact': needs material.model = 'granular' "
                                        "and numerics.flux = 'acoustic'"):
        load_case(g)
    g = _granular_case()
    g.setdefault("numerics", {})["loose_flux"] = "kinetic"
    with pytest.raises(CaseError, match="numerics.loose_flux = 'kinetic': needs material.model = 'granular' "
                                        "and numerics.flux = 'acoustic'"):
        load_case(g)
    g["numerics"]["loose_flux"] = "upwind"
    with pytest.raises(CaseError, match="loose_flux"):
        load_case(g)


# -- stress -------------------------------------------------------------------------
@pytest.mark.parametrize("d", [1, 2, 3])
def test_pure_compaction_stress_is_the_hertz_pressure(d):
    """A = s I (no shear): sigma = -p_c I with p_c = (5/2) k rho_c delta^(3/2), whatever s (only rho counts)."""
    eq = Hyperelastic(material=granular(), gravity=(0.0,) * d, dim=d)
    alpha = np.array([0.55, 0.6, 0.605, 0.61, 0.65, 0.75])
    for s in (1.0, 1.07):  # the volumetric part of A does not enter the energy
        q = jnp.stack([jnp.asarray(2700.0 * alpha)] + [jnp.zeros(6)] * d
                      + [jnp.full(6, s if i == j else 0.0) for i in range(d) for j in range(d)])
        sig, p = jax.jit(lambda q: eq.stress_from(q[0], eq.distortion(q)))(q)
        delta = np.maximum(1.0 - 0.6 / alpha, 0.0)
        pc = 2.5 * HERTZ.k * HERTZ.critical_density * delta**1.5
        np.testing.assert_allclose(p, pc, rtol=1e-12, atol=1e-9)  # cancellation in delta = 1 - alpha_c/alpha
        for i in range(d):
            for j in range(d):
                np.testing.assert_allclose(sig[i][j], -pc if i == j else 0.0, rtol=1e-12, atol=1e-9 * pc.max())


@pytest.mark.parametrize("law", SHEAR_LAWS)
@pytest.mark.parametrize("d", [2, 3])
def test_stress_against_finite_differences_of_the_energy(d, law):
    """Sheared states: sigma = -p I - rho A^T de/dA|_v, p = -de/dv, by central differences; and the
    equivalent form sigma = -rho A^T d(e(rho_0 det A, A))/dA when rho = rho_0 det A."""
    m = granular(shear_law=law, shear_modulus=2.0e6)
    eq = Hyperelastic(material=m, gravity=(0.0,) * d, dim=d)
    r = np.random.default_rng(3)
    e = lambda v, A: float(m.energy(jnp.asarray(v), tuple(tuple(jnp.asarray(A[i, j]) for j in range(d)) for i in range(d))))
    for _ in range(3):
        A = (np.eye(d) + 0.06 * r.normal(size=(d, d))) * 1.02
        rho = 2700.0 * 0.62
        v = 1.0 / rho
        hv, hA = 1e-6 * v, 1e-6
        p = -(e(v + hv, A) - e(v - hv, A)) / (2 * hv)
        dA = np.zeros((d, d))
        for i in range(d):
            for j in range(d):
                E = np.zeros((d, d))
                E[i, j] = hA
                dA[i, j] = (e(v, A + E) - e(v, A - E)) / (2 * hA)
        sig_fd = -p * np.eye(d) - rho * A.T @ dA
        sig, pa = eq.stress_from(jnp.asarray(rho), tuple(tuple(jnp.asarray(A[i, j]) for j in range(d)) for i in range(d)))
        sig = np.array([[float(sig[i][j]) for j in range(d)] for i in range(d)])
        scale = np.abs(sig_fd).max()
        np.testing.assert_allclose(sig, sig_fd, atol=1e-6 * scale)
        np.testing.assert_allclose(float(pa), -np.trace(sig) / d, rtol=1e-12)  # A^T de/dA is traceless
        assert np.abs(sig - sig.T).max() < 1e-6 * scale  # symmetric before symmetrisation (FD)
        # rho tied to det A: e~(A) = e(1/(rho_0 det A), A), sigma = -rho A^T de~/dA
        rho0 = rho / np.linalg.det(A)
        et = lambda A: e(1.0 / (rho0 * np.linalg.det(A)), A)
        dAt = np.zeros((d, d))
        for i in range(d):
            for j in range(d):
                E = np.zeros((d, d))
                E[i, j] = hA
                dAt[i, j] = (et(A + E) - et(A - E)) / (2 * hA)
        np.testing.assert_allclose(sig, -rho * A.T @ dAt, atol=1e-6 * scale)


def test_simple_shear_gamma_s_equals_gamma():
    for d in (2, 3):
        for g in (0.0, 0.1, 0.5):
            A = np.eye(d)
            A[0, 1] = -g
            A *= 1.3  # volume does not count
            g2 = shear_strain_squared(tuple(tuple(jnp.asarray(A[i, j]) for j in range(d)) for i in range(d)))
            assert float(g2) == pytest.approx(g * g, abs=1e-14)


def test_stress_ratio_peak_is_a_friction_coefficient():
    """model.md: simple shear at fixed volume, |tau|/p rises to a maximum and falls; the maximum does
    not depend on the compaction; gaussian law: ~0.86 Dalpha/(gamma_0 alpha_c) at gamma_0/sqrt(2) (~0.59)."""
    m = granular()
    g = np.linspace(0.0, 0.3, 3001)
    peaks = []
    for alpha in (0.61, 0.65, 0.72):
        ratio, tau, p = H.stress_ratio(m, alpha, g)
        i = int(np.argmax(ratio))
        assert 0 < i < len(g) - 1 and ratio[-1] < 0.3 * ratio[i]  # rises, then falls
        assert np.all(np.diff(ratio[: i + 1]) > 0) and np.all(np.diff(ratio[i:]) < 0)
        assert np.all(tau[1:] > 0)  # positive gamma, positive shear stress
        # closed form: |tau|/p = Dalpha phi'(gamma) / alpha_c(gamma), independent of alpha
        phi_p = 2 * g / 0.01 * np.exp(-g * g / 0.01)
        closed = 0.04 * phi_p / (0.6 - 0.04 * (1 - np.exp(-g * g / 0.01)))
        np.testing.assert_allclose(ratio[1:], closed[1:], rtol=1e-10)
        peaks.append((g[i], ratio[i]))
    (g0, r0), *rest = peaks
    for gi, ri in rest:
        assert gi == g0 and ri == pytest.approx(r0, rel=1e-12)
    assert g0 == pytest.approx(0.1 / np.sqrt(2), abs=0.002)
    assert r0 == pytest.approx(0.59, abs=0.005)  # 0.5875; 0.86*Dalpha/(gamma_0 alpha_c0) = 0.573
    assert r0 == pytest.approx(0.8578 * 0.04 / (0.1 * (0.6 - 0.04 * (1 - np.exp(-0.5)))), rel=2e-3)


# -- wave speeds ---------------------------------------------------------------------
@pytest.mark.parametrize("d", [1, 2, 3])
def test_max_speed_against_the_flux_jacobian_eigenvalues(d):
    """max_speed = max |eigenvalue| of jax.jacfwd(flux) where the spectrum is real, and an upper bound
    on |eigenvalue| (the safeguard) where it is complex; some sampled states are of each kind."""
    eq = Hyperelastic(material=granular(), gravity=(0.0,) * d, dim=d)
    q = _random_states(eq, 48, seed=d)

    @jax.jit
    def jac_and_speed(q):
        J = [jax.vmap(jax.jacfwd(lambda s: eq.flux(s, a)), in_axes=1)(q) for a in range(d)]
        return J, [eq.max_speed(q, a) for a in range(d)], [eq.signal_speeds(q, a) for a in range(d)]

    Js, speeds, signals = jac_and_speed(q)
    n_real = n_cplx = 0
    for axis in range(d):
        ev = np.linalg.eigvals(np.asarray(Js[axis]))
        top = np.abs(ev).max(axis=1)
        s = np.asarray(speeds[axis])
        real = np.abs(ev.imag).max(axis=1) <= 1e-9 * top
        # loose grains (alpha < alpha_c(gamma_s)): no wave speed, u_n is a defective eigenvalue (Jordan
        # block) that eigvals finds to ~sqrt(eps) only
        c = s - np.abs(np.asarray(q[1 + axis] / q[0]))
        tol = np.where(c > 1e-6 * s, 1e-10, 1e-6)
        assert np.all(np.abs(s - top)[real] <= tol[real] * top[real])
        assert np.all(s >= top * (1 - tol))
        lo, hi = signals[axis]
        np.testing.assert_allclose(hi - lo, 2 * c, rtol=1e-12, atol=1e-9)
        n_real += real.sum()
        n_cplx += (~real).sum()
    assert n_real > 0 and (d == 1 or n_cplx > 0)


def test_acoustic_matrix_is_symmetric():
    """M(n) is symmetric to round-off (the d = 3 eigen bound uses this)."""
    for d in (2, 3):
        eq = Hyperelastic(material=granular(shear_modulus=1e6), gravity=(0.0,) * d, dim=d)
        q = _random_states(eq, 16, seed=7)
        n = tuple(np.ones(d) / np.sqrt(d))
        M = np.array(eq.acoustic_matrix(q, n))
        assert np.abs(M - np.swapaxes(M, 0, 1)).max() < 1e-12 * np.abs(M).max()


# -- 1D --------------------------------------------------------------------------
def test_1d_hyperelastic_reproduces_the_1d_solver():
    """In 1D gamma_s = 0 identically: whatever Dalpha, the paper's Riemann problem gives the compaction-Euler
    results to round-off, with the same number of steps and the same error against the exact solution."""
    c = case_dict("riemann_1d")
    c["grid"]["cells"] = [200]
    c["time"].update(end=0.005, outputs=1)
    ds1 = run(c)
    g = _granular_case(threshold_drop=0.04, shear_scale=0.1)
    g["grid"], g["time"] = c["grid"], c["time"]
    dsg = run(g)
    assert dsg.attrs["steps"] == ds1.attrs["steps"]
    for k in ("density", "velocity", "pressure"):
        a, b = ds1[k].values[-1], dsg[k].values[-1]
        assert np.max(np.abs(a - b)) <= 1e-13 * np.max(np.abs(a)), k  # measured: 3e-16, 4e-14, 3e-14
    assert dsg.attrs["l1_error_density"] == pytest.approx(ds1.attrs["l1_error_density"], rel=1e-10)
    assert np.abs(dsg.distortion_volume_error.values).max() < 1e-13  # A carries rho/rho_0 exactly


# -- 2D: periodic Riemann pairs along x and along the diagonal ------------------------------
P, H_1D, T_END = 64, 0.15, 1.0e-3  # cells per axis, 1D spacing [m], end time [s]
K1, K2 = P // 4, 3 * P // 4  # discontinuities at s = K1 h and K2 h (compacted in between)


def _fraction(k):
    """Compacted fraction of 1D cell k (centre (k+1) h): the cut cells are halves."""
    return np.where((k >= K1) & (k <= K2 - 2), 1.0, 0.0) + 0.5 * ((k == K1 - 1) | (k == K2 - 1))


def _pair_sim(model, direction, **material):
    c = _granular_case(**material) if model == "granular" else case_dict("riemann_1d")
    dx = H_1D if direction == "x" else H_1D * np.sqrt(2.0)
    low = 0.5 * H_1D if direction == "x" else 0.0  # cell centres at s = (k + 1) h either way
    c["grid"] = {"lower": [low, low], "upper": [low + P * dx] * 2, "cells": [P, P]}
    c["boundary"] = {f: "periodic" for f in ("x_lower", "x_upper", "y_lower", "y_upper")}
    c["time"].update(end=T_END, outputs=1)
    c["output"] = {"exact": False}
    sim = Simulation.from_case(c)
    i, j = np.meshgrid(np.arange(P), np.arange(P), indexing="ij")
    k = i if direction == "x" else (i + j) % P
    ql, qr = (np.asarray(sim.eq.to_conserved(jnp.asarray([2700.0 * a, 0.0, 0.0])))[:, None, None] for a in (0.61, 0.59))
    f = _fraction(k)[None]
    q0 = jnp.asarray(f * ql + (1 - f) * qr)
    sim.initial_state = lambda: q0
    return sim


def _reference_1d():
    c = case_dict("riemann_1d")
    c["grid"] = {"lower": [0.5 * H_1D], "upper": [0.5 * H_1D + P * H_1D], "cells": [P]}
    c["boundary"] = {"x_lower": "periodic", "x_upper": "periodic"}
    c["time"].update(end=T_END, outputs=1)
    c["output"] = {"exact": False}
    sim = Simulation.from_case(c)
    k = np.arange(P)
    ql, qr = (np.asarray(sim.eq.to_conserved(jnp.asarray([2700.0 * a, 0.0])))[:, None] for a in (0.61, 0.59))
    f = _fraction(k)[None]
    q0 = jnp.asarray(f * ql + (1 - f) * qr)
    sim.initial_state = lambda: q0
    return sim.run()


def _exact_pair(t):
    """Cell averages (16 sub-points per 1D cell) of the two Riemann problems, before they interact."""
    m = HERTZ
    s = (np.arange(P) + 1.0) * H_1D
    xs = s[:, None] + H_1D * ((np.arange(16) + 0.5) / 16 - 0.5)[None]
    loose, dense = (2700 * 0.59, 0.0), (2700 * 0.61, 0.0)
    r1 = riemann_hertz.solve(m.k, m.critical_density, loose, dense).sample(xs.ravel(), t, x0=K1 * H_1D)[0]
    r2 = riemann_hertz.solve(m.k, m.critical_density, dense, loose).sample(xs.ravel(), t, x0=K2 * H_1D)[0]
    rho = np.where(xs.ravel() < 0.5 * (K1 + K2) * H_1D, r1, r2).reshape(xs.shape)
    return rho.mean(axis=1)


@pytest.fixture(scope="module")
def pair_runs():
    out = {"1d": _reference_1d(), "exact": _exact_pair(T_END)}
    for direction in ("x", "diagonal"):
        out[("granular", direction)] = _pair_sim("granular", direction, threshold_drop=0.0).run()
        out[("hertz", direction)] = _pair_sim("hertz", direction).run()
    return out


def _along(ds, direction):
    rho = ds.density.isel(time=-1).values
    if direction == "x":
        return rho[:, 0], rho - rho[:, :1]
    i, j = np.meshgrid(np.arange(P), np.arange(P), indexing="ij")
    k = (i + j) % P
    prof = np.array([rho[k == kk].mean() for kk in range(P)])
    return prof, rho - prof[k]


@pytest.mark.parametrize("direction", ["x", "diagonal"])
def test_2d_without_shear_dependence_is_compaction_euler(pair_runs, direction):
    """Dalpha = 0, mu = 0: the 2D hyperelastic run equals the 2D compaction-Euler run to round-off
    (same steps), stays one-dimensional, and matches the 1D solution within the measured tolerance."""
    dh = pair_runs[("granular", direction)]
    de = pair_runs[("hertz", direction)]
    assert dh.attrs["steps"] == de.attrs["steps"]
    for name in ("density", "velocity_x", "velocity_y"):
        a, b = dh[name].values[-1], de[name].values[-1]
        assert np.max(np.abs(a - b)) <= 1e-12 * max(np.max(np.abs(b)), 1.0), name
    prof, spread = _along(dh, direction)
    assert np.max(np.abs(spread)) < 1e-10  # constant across (kg/m3, against 1647)
    ux, uy = dh.velocity_x.values[-1], dh.velocity_y.values[-1]
    if direction == "x":
        assert np.max(np.abs(uy)) < 1e-10
    else:
        assert np.max(np.abs(ux - uy)) < 1e-10  # velocity along the diagonal
    exact = pair_runs["exact"]
    rho1 = pair_runs["1d"].density.values[-1]
    err1 = np.mean(np.abs(rho1 - exact))
    err2 = np.mean(np.abs(prof - exact))
    gap = np.mean(np.abs(prof - rho1))
    # measured (P = 64, t = 1 ms): x: err2/err1 = 1.156, gap/err1 = 0.245; diagonal: 1.413, 0.449
    ratio, gap_max = (1.3, 0.35) if direction == "x" else (1.6, 0.6)
    assert err2 < ratio * err1, (err1, err2)
    assert gap < gap_max * err1, (err1, gap)


# -- curl A -------------------------------------------------------------------------
def _curl_ratio(A, dx):
    """``sum |D_x A_i1 - D_y A_i0| / sum (|D_x A| + |D_y A|)`` with periodic central differences."""
    D = lambda f, ax, h: (np.roll(f, -1, ax) - np.roll(f, 1, ax)) / (2 * h)
    curl = sum(np.abs(D(A[i][1], 0, dx) - D(A[i][0], 1, dx)).sum() for i in range(2))
    grad = sum(np.abs(D(A[i][j], ax, dx)).sum() for i in range(2) for j in range(2) for ax in (0, 1))
    return curl / grad


def _compatible_pulse():
    """A compatible pulse on the periodic grid of ``_pair_sim``: ``A = s0 (I - D Y)``, ``Y = grad psi``,
    with the same central differences ``D`` that measure the curl (``curl_h A = 0`` to round-off)."""
    sim = _pair_sim("granular", "x", threshold_drop=0.04)
    eq = sim.eq
    X = sim.grid.mesh()
    L = P * H_1D
    c0, w, eps = 0.5 * H_1D + 0.5 * L, 8 * H_1D, 0.003
    r2 = (X[0] - c0) ** 2 + (X[1] - c0) ** 2
    psi_g = [-2 * eps * (X[a] - c0) * np.exp(-r2 / w**2) for a in range(2)]  # grad psi, psi = eps w^2 exp(-r^2/w^2)
    D = lambda f, ax: (np.roll(f, -1, ax) - np.roll(f, 1, ax)) / (2 * H_1D)
    s0 = np.sqrt(0.62 / 0.6)
    A = [[s0 * ((i == j) - D(psi_g[i], j)) for j in range(2)] for i in range(2)]
    det = A[0][0] * A[1][1] - A[0][1] * A[1][0]
    rho = eq.reference_density * det
    w0 = np.stack([rho, 0 * rho, 0 * rho, A[0][0], A[0][1], A[1][0], A[1][1]])
    assert _curl_ratio(A, H_1D) < 1e-12  # round-off
    return sim, eq.to_conserved(jnp.asarray(w0))


def _advance_pulse(sim, q0, scheme=None, start=0.0, stop=T_END):
    """The compiled loop from ``start`` to ``stop`` on the periodic grid of ``_pair_sim``: its result dict."""
    from hertzflow.numerics.loop import advance

    dx = tuple(jnp.asarray(v, jnp.float64) for v in sim.grid.dx)  # as Simulation.run: the compiled loop is reused
    out = advance(scheme or sim.scheme, sim.eq, sim.faces, q0, start, stop, 10000, dx, 1e-12 * T_END)
    assert int(out["status"]) == 1
    return out


@pytest.fixture(scope="module")
def pulse():
    sim, q0 = _compatible_pulse()
    return sim, q0, _advance_pulse(sim, q0)["q"]


def _distortion(eq, q):
    return [[np.asarray(q[eq.a_index(i, j)]) for j in range(2)] for i in range(2)]


def test_curl_of_the_distortion_drifts_at_truncation_level(pulse):
    """Conservative form: curl A = 0 is not built in.  The compatible pulse radiates waves; the drift of
    curl_h A is measured relative to |grad_h A|."""
    from hertzflow.simulation import _fields

    sim, _, qT = pulse
    eq = sim.eq
    f = _fields(eq, qT)
    drift = _curl_ratio(_distortion(eq, qT), H_1D)
    # measured 0.0136 (P = 64, w = 8 cells, t = 1 ms); 0.027 at P = 32, 0.0059 at P = 128 (docs/hyperelastic.md)
    assert drift < 0.02
    assert drift > 1e-6  # it does drift: the conservative form does not preserve the discrete curl
    assert float(f["non_hyperbolic"].max()) == 0.0  # small shear: hyperbolic everywhere
    assert float(f["shear_strain"].max()) < 0.05
    assert np.abs(np.asarray(f["distortion_volume_error"])).max() < 1e-4  # measured 2.3e-5: det A vs rho


def test_curl_diffusion_is_the_discrete_curl_curl():
    """``Hyperelastic.curl_diffusion`` on a Fourier mode of the incompatible part is ``-k_h^2`` times it
    (``k_h = 2 sin(k h / 2) / h``, the edge-centred differences), on a discrete gradient of node values it
    is zero to round-off (2D and 3D), and in 1D it is zero."""
    ng, h = 2, 0.1
    rng = np.random.default_rng(3)
    for d, n in ((2, 12), (3, 6)):
        eq = Hyperelastic(material=None, dim=d)
        N = n + 2 * ng
        x = (np.arange(N) - ng + 0.5) * h
        k = 2 * np.pi / (n * h)
        w = np.zeros((eq.nvar,) + (N,) * d)
        mode = np.sin(k * x).reshape((N,) + (1,) * (d - 1)) * np.ones((N,) * d)  # varies along x
        w[eq.a_index(0, 1)] = mode  # A_xy(x): curl of row x, c_xy = dA_xy/dx != 0
        r = np.asarray(eq.curl_diffusion(jnp.asarray(w), (h,) * d, ng))
        inner = (slice(ng, ng + n),) * d
        kh2 = (2 * np.sin(k * h / 2) / h) ** 2
        np.testing.assert_allclose(r[eq.a_index(0, 1)], -kh2 * mode[inner], atol=1e-12 * kh2)
        others = [m for m in range(eq.nvar) if m != eq.a_index(0, 1)]
        assert np.abs(r[others]).max() < 1e-12 * kh2
        # a discrete gradient: A_ij = d_j X_i from node values X_i, averaged to the cell centres
        for i in range(d):
            X = rng.normal(size=(N + 1,) * d)
            for j in range(d):
                g = np.diff(X, axis=j) / h
                for m in range(d):
                    if m != j:
                        g = 0.5 * (np.take(g, range(1, N + 1), axis=m) + np.take(g, range(N), axis=m))
                w[eq.a_index(i, j)] = g
        r = np.asarray(eq.curl_diffusion(jnp.asarray(w), (h,) * d, ng))
        assert np.abs(r).max() < 1e-12 * np.abs(w).max() / h**2
    eq1 = Hyperelastic(material=None, dim=1)
    assert np.abs(np.asarray(eq1.curl_diffusion(jnp.ones((3, 8)), (h,), ng))).max() == 0.0


def test_curl_cleaning_holds_the_involution_and_not_the_waves(pulse):
    """``numerics.curl_cleaning``: on the compatible pulse, the drift of ``curl_h A`` falls well below that
    of the conservative form, while the waves (density) move by much less than their own amplitude."""
    import dataclasses

    sim, q0, plain = pulse
    scheme = dataclasses.replace(sim.scheme, curl_cleaning=0.25)
    assert scheme.curl_on and not sim.scheme.curl_on
    clean = _advance_pulse(sim, q0, scheme)["q"]
    eq = sim.eq
    drift, drift0 = _curl_ratio(_distortion(eq, clean), H_1D), _curl_ratio(_distortion(eq, plain), H_1D)
    # measured (s = 0.25): drift 0.0100 against 0.0136; density change 5.9e-4 of the waves' amplitude
    assert drift < 0.85 * drift0, (drift, drift0)
    wave = np.abs(np.asarray(plain[0] - q0[0])).max()
    assert np.abs(np.asarray(clean[0] - plain[0])).max() < 3e-3 * wave


def test_curl_cleaning_damps_a_grid_scale_incompatibility_at_its_exact_rate(pulse):
    """Loose grains at rest (energy-free, so nothing moves) with an incompatible ``A_xy = eps sin(k x)``,
    four cells a wavelength, and a compatible ``A_xx = s + eps cos(k x)``: each step multiplies the first
    by ``1 - 4 s sin^2(k h / 2)`` (the diffusion number ``s``) and leaves the second exactly as it is."""
    import dataclasses

    sim, _, _ = pulse
    eq = sim.eq
    X = sim.grid.mesh()
    k, eps, s = np.pi / (2 * H_1D), 0.01, 0.25
    alpha = 0.5  # below the lowest contact threshold, 0.56
    iso = np.sqrt(alpha / 0.6)
    axy, axx = eps * np.sin(k * X[0]), iso + eps * np.cos(k * X[0])
    rho = 2700.0 * alpha * np.ones_like(axx)
    zero = 0 * rho
    q0 = jnp.asarray(np.stack([rho, zero, zero, axx, axy, zero, iso + zero]))
    scheme = dataclasses.replace(sim.scheme, curl_cleaning=s)
    q, n = q0, 0
    for stop in (1, 2, 3):  # nothing limits the step: one step per call
        out = _advance_pulse(sim, q, scheme, (stop - 1) * T_END, stop * T_END)
        q, n = out["q"], n + int(out["steps"])
    assert n == 3
    q = np.asarray(q)
    assert np.abs(q[1:3]).max() == 0.0  # at rest: nothing but the cleaning acts
    factor = (1.0 - 4.0 * s * np.sin(k * H_1D / 2) ** 2) ** n
    np.testing.assert_allclose(q[eq.a_index(0, 1)], factor * axy, atol=1e-12)
    np.testing.assert_allclose(q[eq.a_index(0, 0)], axx, rtol=0, atol=1e-14)


# -- hyperbolicity --------------------------------------------------------------------
def test_hyperbolicity_is_lost_past_the_stress_ratio_peak():
    """Real spectrum at zero shear (and up to the peak of |tau|/p), complex past it, for every compaction:
    the softening branch is where the system stops being hyperbolic (model.md)."""
    m = granular()
    alphas = [0.61, 0.65]
    shears = np.array([0.0, 0.02, 0.05, 0.068, 0.0715, 0.0730, 0.09, 0.15, 0.3])
    res = H.hyperbolicity_map(m, alphas, shears)
    assert res.hyperbolic[:, :5].all()  # up to gamma = 0.0715 < peak 0.07220
    assert not res.hyperbolic[:, 5:].any()  # from gamma = 0.0730 on
    assert res.imag_ratio[:, 0].max() == 0.0
    np.testing.assert_allclose(res.first_loss(), 0.0730)
    # the per-cell diagnostic agrees on the same states (its own sampled directions)
    eq = Hyperelastic(material=m, gravity=(0.0, 0.0), dim=2)
    q = np.stack([H.simple_shear_state(eq, a, g) for a in alphas for g in shears], axis=1)
    flag = np.asarray(H.non_hyperbolic(eq, jnp.asarray(q))).reshape(len(alphas), len(shears))
    np.testing.assert_array_equal(flag, ~res.hyperbolic)
    assert float(H.non_hyperbolic_fraction(eq, jnp.asarray(q))) == pytest.approx(4 / 9)
    # no shear dependence: hyperbolic (shear waves of zero speed) at every shear
    res0 = H.hyperbolicity_map(granular(threshold_drop=0.0, shear_modulus=1e6), [0.62], shears)
    assert res0.hyperbolic.all()


# -- mirror (wall boundaries) ------------------------------------------------------------
def test_mirror_flips_normal_velocity_and_mixed_distortion_components():
    eq = Hyperelastic(material=granular(shear_modulus=1e6), gravity=(0.0,) * 3, dim=3)
    q = _random_states(eq, 8, seed=11)
    w = eq.to_primitive(q)
    for axis in range(3):
        R = np.eye(3)
        R[axis, axis] = -1.0
        wm = eq.mirror(w, axis)
        np.testing.assert_array_equal(eq.mirror(wm, axis), w)
        A = np.asarray(w[4:]).reshape(3, 3, -1)
        Am = np.asarray(wm[4:]).reshape(3, 3, -1)
        np.testing.assert_allclose(Am, np.einsum("ij,jkn,kl->iln", R, A, R), rtol=0, atol=0)
        np.testing.assert_allclose(wm[1:4], R @ np.asarray(w[1:4]))
        # the stress of the mirror image is the mirrored stress
        s = np.array(eq.stress(q))
        sm = np.array(eq.stress(eq.to_conserved(wm)))
        np.testing.assert_allclose(sm, np.einsum("ij,jkn,kl->iln", R, s, R), rtol=1e-12, atol=1e-6)


def test_wall_ghosts_mirror_the_distortion():
    from hertzflow.numerics import boundaries as B

    eq = Hyperelastic(material=granular(), gravity=(0.0, 0.0), dim=2)
    w = eq.to_primitive(_random_states(eq, 6, seed=5).reshape(7, 6, 1))
    g = B.Wall().ghosts(eq, w, 0, 0, 0.0, 2)
    np.testing.assert_allclose(g, eq.mirror(jnp.flip(w[:, :2], axis=1), 0))


def test_wall_is_the_mirror_of_the_full_domain():
    """A shear and compression pulse reflected by a wall at x = 0 equals, to round-off, the full-domain run
    of the mirror-symmetric data (u_x odd, u_y even, A_xy and A_yx odd).  Measured: 4e-15
    (density) and 2e-13 (stress_xy) relative; without it the shear stress is wrong by O(1)."""
    out = {}
    for name, lower, cells, xl in (("full", -5.0, 100, "transmissive"), ("half", 0.0, 50, "wall")):
        c = _granular_case(threshold_drop=0.04, shear_scale=0.1)
        c["grid"] = {"lower": [lower, 0.0], "upper": [5.0, 0.2], "cells": [cells, 4]}
        c["time"].update(end=0.004, outputs=1)
        c["boundary"] = {"x_lower": xl, "x_upper": "transmissive", "y_lower": "periodic", "y_upper": "periodic"}
        c["initial"] = {"type": "uniform", "state": {"volume_fraction": 0.62}}
        c["output"] = {"exact": False}
        sim = Simulation.from_case(c)
        x = sim.grid.mesh()[0]
        w = np.asarray(sim.eq.to_primitive(sim.initial_state())).copy()
        bump = lambda x0: np.exp(-(((x - x0) / 0.5) ** 2))
        w[1] = 5.0 * (bump(2.0) - bump(-2.0))
        w[2] = 40.0 * (bump(2.0) + bump(-2.0))
        q0 = sim.eq.to_conserved(jnp.asarray(w))
        sim.initial_state = lambda q0=q0: q0
        out[name] = sim.run()
    assert out["full"].attrs["steps"] == out["half"].attrs["steps"]
    for k in ("density", "velocity_x", "velocity_y", "stress_xy", "shear_strain"):
        a = out["full"][k].isel(time=-1).values[50:]
        b = out["half"][k].isel(time=-1).values
        tol = 1e-9 if k == "shear_strain" else 1e-11 * np.abs(a).max()  # gamma_s = sqrt(round-off) near 0
        assert np.abs(a - b).max() <= tol, k


# -- trust, for this model too: conservation and flux consistency ---------------------------
@pytest.mark.parametrize("flux", ["rusanov", "hll", "acoustic"])
def test_flux_consistency_on_sheared_states(flux):
    from hertzflow.numerics.fluxes import FLUXES

    for d in (2, 3):
        eq = Hyperelastic(material=granular(), gravity=(0.0,) * d, dim=d)
        q = _random_states(eq, 16, seed=d)
        for axis in range(d):
            np.testing.assert_allclose(FLUXES[flux](eq, q, q, axis), eq.flux(q, axis), rtol=1e-11, atol=1e-6)


def _traction_x(eq, alpha, A):
    sig = eq.stress(_state(eq, alpha, A)[:, None])
    return np.array([float(sig[0][0][0]), float(sig[1][0][0])])


@pytest.mark.parametrize("side", ["left", "right"])
def test_acoustic_flux_surface_distortion_is_that_of_the_grains_in_contact(side):
    """``numerics.surface_distortion = "contact"``: across a face between grains in contact (compacted,
    sheared) and loose grains whose distortion has drifted (``A`` of order 40), moving into the grains,
    the distortion flux is ``A_contact u*``; the upwind donor ("donor", the default) carries the loose
    cell's ``A``.  Mass and momentum fluxes are the same in both."""
    import dataclasses

    from hertzflow.numerics.fluxes import FLUXES

    eq = Hyperelastic(material=granular(), gravity=(0.0, 0.0), dim=2)
    A_c = np.array([[1.0, 0.002], [0.0, 1.0]]) * (0.6001 / 0.6) ** 0.5  # barely in contact: 55 kPa
    A_l = np.array([[40.0, -25.0], [3.0, 30.0]])
    sign = 1.0 if side == "left" else -1.0  # the loose cell on this side moves into the grains
    loose = _state(eq, 0.3, A_l, u=[2.0 * sign, 0.3])[:, None]
    dense = _state(eq, 0.6001, A_c)[:, None]
    ql, qr = (loose, dense) if side == "left" else (dense, loose)
    assert bool(eq.in_contact(dense)[0]) and not bool(eq.in_contact(loose)[0])
    donor = np.asarray(FLUXES["acoustic"](eq, ql, qr, 0))[:, 0]
    contact = np.asarray(FLUXES["acoustic"](dataclasses.replace(eq, surface_distortion="contact"), ql, qr, 0))[:, 0]
    np.testing.assert_array_equal(contact[:3], donor[:3])
    assert donor[0] * sign > 0.0  # mass flows from the loose cell into the grains
    # row i of A carries sum_k A_ik u*_k in column x: one face velocity u* with each side's A
    u_contact = np.linalg.solve(A_c, contact[[3, 5]])
    u_donor = np.linalg.solve(A_l, donor[[3, 5]])
    np.testing.assert_allclose(u_contact, u_donor, rtol=1e-10)
    np.testing.assert_allclose(u_contact[0], donor[0] / float(loose[0, 0]), rtol=1e-12)  # u*_n


def test_acoustic_flux_keeps_grains_at_rest_under_continuous_traction():
    """Two states at rest with the same traction on the face (sigma_xx, sigma_yx) but different distortions
    and densities (a sheared state next to one strained differently across the face): the acoustic flux
    carries no mass and no distortion, and the momentum flux is the traction; Rusanov diffuses both states
    into each other (here ~1e2 kg/m2/s of mass)."""
    from scipy.optimize import fsolve

    from hertzflow.numerics.fluxes import FLUXES

    eq = Hyperelastic(material=granular(), gravity=(0.0, 0.0), dim=2)
    AL = np.array([[1.02, 0.03], [0.01, 0.99]])
    target = _traction_x(eq, 0.6 * np.linalg.det(AL), AL)

    def right(v):  # A_yy changed by 1.5 %: solve A_xx, A_xy for the same traction (alpha = alpha_c0 det A)
        A = np.array([[v[0], v[1]], [0.01, 0.99 * 1.015]])
        return A

    v = fsolve(lambda v: (_traction_x(eq, 0.6 * np.linalg.det(right(v)), right(v)) - target) / abs(target[0]),
               [1.02, 0.03], xtol=1e-14)
    AR = right(v)
    np.testing.assert_allclose(_traction_x(eq, 0.6 * np.linalg.det(AR), AR), target, rtol=1e-10, atol=1e-9 * abs(target[0]))
    ql = _state(eq, 0.6 * np.linalg.det(AL), AL)[:, None]
    qr = _state(eq, 0.6 * np.linalg.det(AR), AR)[:, None]
    assert abs(float(qr[0, 0] - ql[0, 0])) > 10.0 and abs(float(qr[6, 0] - ql[6, 0])) > 0.01
    f = np.asarray(FLUXES["acoustic"](eq, ql, qr, 0))[:, 0]
    scale = abs(target[0])
    assert np.abs(f[[0, 3, 4, 5, 6]]).max() < 1e-10 * scale  # mass and distortion: none
    np.testing.assert_allclose(f[1:3], -target, rtol=1e-9, atol=1e-9 * scale)  # momentum: the traction
    assert abs(float(FLUXES["rusanov"](eq, ql, qr, 0)[0, 0])) > 1.0


def test_acoustic_flux_free_surface():
    """Compacted grains at rest next to a vacuum cell: the face is traction-free (momentum flux 0) and the
    grains expand into the vacuum at the acoustic solver's face velocity ``u* = -sigma_xx / (rho c)``."""
    from hertzflow.numerics.fluxes import FLUXES

    eq = Hyperelastic(material=granular(), gravity=(0.0, 0.0), dim=2)
    A = (0.62 / 0.6) ** 0.5 * np.eye(2)
    ql = _state(eq, 0.62, A)[:, None]
    qr = eq.rest_state(jnp.full((1,), 2700.0 * 1e-8))
    sxx = float(eq.stress(ql)[0][0][0])
    c = float(eq.wave_speed(ql, 0)[0])
    f = np.asarray(FLUXES["acoustic"](eq, ql, qr, 0))[:, 0]
    assert sxx < 0.0
    assert np.abs(f[1:3]).max() < 1e-6 * abs(sxx)
    np.testing.assert_allclose(f[0], -sxx / c, rtol=1e-6)  # rho_L u*
    np.testing.assert_allclose(f[3], A[0, 0] * (-sxx / (2700.0 * 0.62 * c)), rtol=1e-6)  # A_xx u*


def test_kinetic_loose_flux_is_the_pressureless_gas_flux():
    """``numerics.loose_flux = "kinetic"``: between two cells out of contact the flux is the kinetic flux of
    pressureless gas, ``q_L max(u_nL, 0) + q_R min(u_nR, 0)`` (the distortion: ``A u`` of each side that
    sends), with no traction, along either axis.  A dilute cell falling at ``sqrt(g dy)`` onto a denser loose
    one crosses the face with all its mass and the momentum it carries, ``rho u^2``; the acoustic flux takes the
    same momentum (the collision's ram pressure) with a few per cent of the mass, so the cell slows and hovers,
    and it pulls separating loose cells together.  A face with grains in contact on
    one side keeps the acoustic flux."""
    import dataclasses

    from hertzflow.numerics.fluxes import FLUXES

    eq = Hyperelastic(material=granular(), gravity=(0.0, 0.0), dim=2)
    kin = dataclasses.replace(eq, loose_flux="kinetic")
    A1, A2 = np.array([[0.8, 0.1], [-0.05, 0.7]]), np.array([[3.0, -1.0], [0.5, 2.0]])

    def expected(ql, qr, uL, uR, axis):
        outL, outR = uL[axis] > 0, uR[axis] < 0
        f = np.zeros(7)
        for q, u, A, out in ((ql, uL, A1, outL), (qr, uR, A2, outR)):
            if out:
                f[:3] += np.asarray(q)[:3, 0] * u[axis]
                f[[3 + axis, 5 + axis]] += A @ u  # row i of A carries (A u)_i in the column of the axis
        return f

    for axis in (0, 1):
        # falling onto a denser loose cell at rest (the upper cell moves against the axis), colliding, separating
        for nt_l, nt_r in (((0.0, 0.0), (-0.35, 0.1)), ((0.5, 0.3), (-0.3, -0.2)), ((-0.4, -0.2), (0.25, 0.1))):
            uL, uR = (np.array(nt)[[axis, 1 - axis]] for nt in (nt_l, nt_r))  # (normal, tangential) -> (x, y)
            ql, qr = _state(eq, 0.3, A1, uL)[:, None], _state(eq, 0.005, A2, uR)[:, None]
            assert not bool(eq.in_contact(ql)[0]) and not bool(eq.in_contact(qr)[0])
            f = np.asarray(FLUXES["acoustic"](kin, ql, qr, axis))[:, 0]
            np.testing.assert_allclose(f, expected(ql, qr, uL, uR, axis), rtol=1e-13, atol=1e-300)
        # the suspended cell: all its mass crosses with the kinetic flux, a few per cent with the acoustic one
        uR = np.zeros(2)
        uR[axis] = -np.sqrt(9.81 * 0.0125)
        ql, qr = _state(eq, 0.3, A1)[:, None], _state(eq, 0.005, A2, uR)[:, None]
        f_kin = np.asarray(FLUXES["acoustic"](kin, ql, qr, axis))[:, 0]
        f_ac = np.asarray(FLUXES["acoustic"](eq, ql, qr, axis))[:, 0]
        rho_r = float(qr[0, 0])
        np.testing.assert_allclose(f_kin[0], rho_r * uR[axis], rtol=1e-13)
        assert abs(f_ac[0]) < 0.05 * abs(f_kin[0])
        # both take the ram pressure rho u^2 from it: with the kinetic flux its mass goes too, at its speed
        np.testing.assert_allclose([f_kin[1 + axis], f_ac[1 + axis]], rho_r * uR[axis] ** 2, rtol=1e-10)
        # separating: nothing crosses, no traction; the acoustic flux pulls (a tension -t* < 0)
        uL, uR = np.zeros(2), np.zeros(2)
        uL[axis], uR[axis] = -0.1, 0.2
        ql, qr = _state(eq, 0.3, A1, uL)[:, None], _state(eq, 0.005, A2, uR)[:, None]
        np.testing.assert_array_equal(np.asarray(FLUXES["acoustic"](kin, ql, qr, axis)), 0.0)
        assert float(FLUXES["acoustic"](eq, ql, qr, axis)[1 + axis, 0]) < 0.0
    # grains in contact on one side: the acoustic flux
    A_c = (0.6001 / 0.6) ** 0.5 * np.eye(2)
    dense, loose = _state(eq, 0.6001, A_c)[:, None], _state(eq, 0.3, A1, [-1.0, 0.2])[:, None]
    assert bool(eq.in_contact(dense)[0])
    for ql, qr in ((dense, loose), (loose, dense)):
        np.testing.assert_array_equal(np.asarray(FLUXES["acoustic"](kin, ql, qr, 0)),
                                      np.asarray(FLUXES["acoustic"](eq, ql, qr, 0)))


@pytest.mark.parametrize("theta", [0.0, 0.01, 0.5])
def test_acoustic_flux_traction_dissipation_weighs_the_traction_jump_of_the_face_velocity(theta):
    """``numerics.traction_dissipation = theta``: between two states at rest with different tractions (a
    sheared, compacted state beside a less compacted one) the face velocity is ``theta`` times Godunov's
    ``(t_R - t_L) / (Z_L + Z_R)``, in both components, so mass and distortion fluxes scale by ``theta``;
    the face traction, the mean of the two, is unchanged."""
    import dataclasses

    from hertzflow.numerics.fluxes import FLUXES

    eq = Hyperelastic(material=granular(), gravity=(0.0, 0.0), dim=2)
    AL, AR = np.array([[1.02, 0.03], [0.01, 0.99]]), np.array([[1.005, -0.01], [0.0, 1.0]])
    ql, qr = (_state(eq, 0.6 * np.linalg.det(A), A)[:, None] for A in (AL, AR))
    tl, tr = _traction_x(eq, 0.6 * np.linalg.det(AL), AL), _traction_x(eq, 0.6 * np.linalg.det(AR), AR)
    assert np.all(np.abs(tr - tl) > 0.05 * np.abs(tl).max())
    one = np.asarray(FLUXES["acoustic"](eq, ql, qr, 0))[:, 0]
    f = np.asarray(FLUXES["acoustic"](dataclasses.replace(eq, traction_dissipation=theta), ql, qr, 0))[:, 0]
    z = float(ql[0, 0] + qr[0, 0]) * max(float(eq.wave_speed(ql, 0)[0]), float(eq.wave_speed(qr, 0)[0]))
    np.testing.assert_allclose(one[0] / float(qr[0, 0] if one[0] < 0 else ql[0, 0]), (tr - tl)[0] / z, rtol=1e-9)
    np.testing.assert_allclose(f[[0, 3, 4, 5, 6]], theta * one[[0, 3, 4, 5, 6]], rtol=1e-9, atol=1e-300)
    np.testing.assert_allclose(f[1:3], one[1:3], rtol=1e-12)  # at rest: -t*, whatever theta


def test_acoustic_flux_dead_band_rests_a_face_within_it_and_shortens_a_larger_jump():
    """``numerics.static_band``: a face between two states at rest whose traction jump (beyond the static
    balance) is shorter than the band ``b`` has no face velocity: no mass, momentum transport or distortion
    crosses, and the traction is the mean of the two sides, as without the band.  Beyond it the face velocity
    sees the jump shortened by ``b`` along itself, ``j (1 - b/|j|)``: the jump-driven part of the flux scales by
    ``1 - b/|j|`` in every component; ``b = 0`` is the flux without the band, to the last bit."""
    from hertzflow.numerics.fluxes import FLUXES

    eq = Hyperelastic(material=granular(), gravity=(0.0, 0.0), dim=2)
    AL, AR = np.array([[1.02, 0.03], [0.01, 0.99]]), np.array([[1.005, -0.01], [0.0, 1.0]])
    ql, qr = (_state(eq, 0.6 * np.linalg.det(A), A)[:, None] for A in (AL, AR))
    jump = _traction_x(eq, 0.6 * np.linalg.det(AR), AR) - _traction_x(eq, 0.6 * np.linalg.det(AL), AL)
    size = float(np.hypot(*jump))
    one = np.asarray(FLUXES["acoustic"](eq, ql, qr, 0))[:, 0]
    np.testing.assert_array_equal(np.asarray(FLUXES["acoustic"](eq, ql, qr, 0, band=jnp.zeros(1)))[:, 0], one)
    assert np.all(np.abs(one[[0, 3, 5]]) > 0.0)  # mass, and the column of A along x
    for b in (0.999 * size, 0.3 * size):
        f = np.asarray(FLUXES["acoustic"](eq, ql, qr, 0, band=jnp.full(1, b)))[:, 0]
        np.testing.assert_allclose(f[1:3], one[1:3], rtol=1e-12)  # at rest: -t*, whatever the band
        np.testing.assert_allclose(f[[0, 3, 4, 5, 6]], (1.0 - b / size) * one[[0, 3, 4, 5, 6]], rtol=1e-9, atol=1e-300)
    f = np.asarray(FLUXES["acoustic"](eq, ql, qr, 0, band=jnp.full(1, 1.001 * size)))[:, 0]
    np.testing.assert_array_equal(f[[0, 3, 4, 5, 6]], 0.0)
    np.testing.assert_allclose(f[1:3], one[1:3], rtol=1e-12)


def test_acoustic_flux_converges_on_the_1d_riemann_problem():
    """The paper's Riemann problem (a shock into loose grains, a rarefaction into compacted ones) with the
    granular model: the acoustic flux converges to the exact solution at first order and is as accurate as
    Rusanov.  Measured L1 density errors at 200 / 400 cells: 1.86e-3 / 9.05e-4 (Rusanov: 2.29e-3 / 1.22e-3)."""
    errs = {}
    for flux, n in (("acoustic", 200), ("acoustic", 400), ("rusanov", 400)):
        g = _granular_case(threshold_drop=0.04, shear_scale=0.1)
        g["grid"]["cells"] = [n]
        g["time"].update(end=0.005, outputs=1)
        g["numerics"]["flux"] = flux
        errs[flux, n] = run(g).attrs["l1_error_density"]
    assert np.log2(errs["acoustic", 200] / errs["acoustic", 400]) > 0.8
    assert errs["acoustic", 400] < errs["rusanov", 400]


def test_2d_conservation_with_shear_dependence():
    """Mass, momentum and distortion integrals with periodic boundaries, mass with walls,
    on an oblique Riemann problem with the shear-dependent threshold on."""
    c = _granular_case(threshold_drop=0.04, shear_scale=0.1)
    c["grid"] = {"lower": [-5.0, -5.0], "upper": [5.0, 5.0], "cells": [24, 24]}
    c["time"].update(end=0.003, outputs=2)
    c["initial"]["left"]["velocity"] = [4.0, -3.0]
    for bc in ("periodic", "wall"):
        c["boundary"] = {f: bc for f in ("x_lower", "x_upper", "y_lower", "y_upper")}
        sim = Simulation.from_case(c)
        ds = sim.run()
        mass = ds.density.sum(("x", "y")).values
        np.testing.assert_allclose(mass, mass[0], rtol=1e-13)
        if bc == "periodic":
            for a in "xy":
                mom = (ds.density * ds[f"velocity_{a}"]).sum(("x", "y")).values
                scale = float((ds.density * np.abs(ds[f"velocity_{a}"])).sum(("x", "y"))[0])
                np.testing.assert_allclose(mom, mom[0], atol=1e-12 * scale)


def test_hyperbolicity_command(tmp_path, capsys):
    from hertzflow import cli

    case = str(EXAMPLES_DIR / "riemann_1d.toml")
    sets = ["--set", 'material.model="granular"', "--set", "material.threshold_drop=0.04",
            "--set", "material.shear_scale=0.1"]
    code = cli.main(["hyperbolicity", case, *sets, "--alphas", "0.61", "0.7", "3", "--shears", "0.0", "0.1", "11",
                     "-o", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0 and (tmp_path / "riemann_1d_hyperbolicity.png").exists()
    losses = [float(line.split()[1]) for line in out.splitlines()[1:4]]
    assert losses == [0.08, 0.08, 0.08]  # first sampled shear past the peak at 0.0722
    assert cli.main(["hyperbolicity", case, "-o", str(tmp_path)]) == 2  # a hertz material has no shear


def test_run_reports_the_non_hyperbolic_fraction(tmp_path, capsys):
    """Past the stress-ratio peak (sliding at 0.1 c_s), a run flags cells in every snapshot
    and the command line prints the fraction."""
    import tomli_w

    from hertzflow import cli

    keys = dict(grain_density=2700.0, grain_diameter=0.05, young_modulus=5e10, poisson_ratio=0.25,
                critical_volume_fraction=0.6, threshold_drop=0.04, shear_scale=0.1)
    case, _ = H.shear_riemann_case(keys, 0.1, cells=100, end=0.004)
    case["time"]["outputs"] = 2
    f = tmp_path / "shear.toml"
    f.write_text(tomli_w.dumps(case))
    assert cli.main(["run", str(f), "-o", str(tmp_path), "-q", "--no-figures"]) == 0
    out = capsys.readouterr().out
    line = next(l for l in out.splitlines() if l.startswith("cells outside the hyperbolic region"))
    import xarray as xr

    with xr.open_dataset(tmp_path / f"{case['name']}.nc") as ds:
        frac = ds.non_hyperbolic.mean(("x", "y")).values
    assert ds.sizes["time"] == 3 and frac[0] == 0.0 and frac.max() > 0.0
    assert f"{frac.max():.2%}" in line
