"""Where the hyperelastic granular system loses hyperbolicity (model.md section 2).

The system is hyperbolic in direction ``n`` when the eigenvalues of its flux
Jacobian along ``n`` are real (and a full set of eigenvectors exists).  By
rotation invariance the x-direction Jacobian of *rotated* states covers every
direction: for a state ``(rho, u, A)`` and a rotation ``R`` of the current
frame, ``x' = R x``, the rotated state is ``(rho, R u, A R^T)`` and
``n = R^T e_x``.

* :func:`hyperbolicity_map`: simple shear ``F = [[1, gamma], [0, 1]]`` at the
  volume fraction ``alpha`` (``A = (alpha/alpha_c0)^(1/d) F^-1``), over a grid of
  ``(alpha, gamma)``; the x-direction Jacobian (``jax.jacfwd`` of the flux) of
  each state rotated through the sampled directions; its eigenvalues
  (``numpy.linalg.eigvals``) and where their imaginary parts are non-zero.
* :func:`stress_ratio`: ``|tau|/p`` along the same simple shears (``tau =
  sigma_xy``, ``p = -tr(sigma)/d``).
* :func:`direct_shear`: ``tau/sigma_n`` along simple shears at a fixed normal
  stress ``sigma_n`` (the layer dilates or contracts normal to the shear plane, as
  in a shear box or an infinite slope): the friction the material offers a slope.
* :func:`non_hyperbolic`: the per-cell flag used by runs (field
  ``non_hyperbolic``), from the acoustic matrix ``M(n)`` in the sampled directions;
  :func:`non_hyperbolic_fraction`: the fraction of cells in that region.
* :func:`figure_map`, :func:`figure_stress_ratio`: figures (matplotlib, Agg).
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from ..equations.hyperelastic import Hyperelastic


def simple_shear_state(eq, alpha, gamma, velocity=None):
    """Conserved state (``nvar``,) of the simple shear ``gamma`` (x displaced along y) at ``alpha``."""
    d = eq.dim
    m = eq.material
    s = (alpha / m.critical_volume_fraction) ** (1.0 / d)
    A = s * np.eye(d)
    A[0, 1] = -s * gamma  # F = I + gamma e_x e_y^T  ->  A = F^-1 = I - gamma e_x e_y^T
    u = np.zeros(d) if velocity is None else np.asarray(velocity, float)
    w = np.concatenate([[m.grain_density * alpha], u, A.ravel()])
    return np.asarray(eq.to_conserved(jnp.asarray(w)))


def rotation_to_x(n):
    """A rotation ``R`` (det +1) with ``R n = e_x``."""
    n = np.asarray(n, float) / np.linalg.norm(n)
    d = len(n)
    basis = [n] + [np.eye(d)[k] for k in range(d)]
    Q = []
    for v in basis:
        for b in Q:
            v = v - (v @ b) * b
        if np.linalg.norm(v) > 1e-8:
            Q.append(v / np.linalg.norm(v))
        if len(Q) == d:
            break
    R = np.array(Q)  # rows: n, then completing vectors
    if np.linalg.det(R) < 0:
        R[-1] *= -1.0
    return R


def rotate_state(eq, q, R):
    """The conserved state seen in the rotated frame ``x' = R x``: ``(rho, R m, A R^T)``."""
    d = eq.dim
    q = np.asarray(q, float)
    A = q[1 + d:].reshape(d, d)
    return np.concatenate([q[:1], R @ q[1:1 + d], (A @ R.T).ravel()])


def _jacobian_fn(eq):
    return jax.jit(jax.vmap(jax.jacfwd(lambda q: eq.flux(q, 0))))


def x_jacobian_eigenvalues(eq, states):
    """Eigenvalues (``N, nvar``, complex) of the x-direction flux Jacobians of ``states`` (``N, nvar``)."""
    J = np.asarray(_jacobian_fn(eq)(jnp.asarray(states)))
    return np.linalg.eigvals(J)


@dataclasses.dataclass
class HyperbolicityMap:
    """Result of :func:`hyperbolicity_map` (arrays indexed ``[alpha, gamma]``)."""

    alphas: np.ndarray
    shears: np.ndarray
    #: max over directions of max |Im lambda| / max |lambda| (0: real spectrum)
    imag_ratio: np.ndarray
    #: True where all eigenvalues are real in every sampled direction
    hyperbolic: np.ndarray
    #: max |lambda| over directions [m/s]
    max_speed: np.ndarray
    #: the direction (angle from x in the x-y plane, radians) with the largest imaginary part
    worst_angle: np.ndarray
    directions: np.ndarray
    tol: float

    def first_loss(self):
        """Per alpha, the smallest sampled gamma where hyperbolicity is lost (nan if none)."""
        out = np.full(len(self.alphas), np.nan)
        for i in range(len(self.alphas)):
            bad = np.nonzero(~self.hyperbolic[i])[0]
            if len(bad):
                out[i] = self.shears[bad[0]]
        return out


def hyperbolicity_map(material, alphas, shears, dim=2, directions=None, tol=1e-7) -> HyperbolicityMap:
    """Eigenvalues of the x-direction flux Jacobian for rotated simple-shear states.

    ``material``: a :class:`~hertzflow.materials.granular.GranularMaterial`;
    ``alphas``, ``shears``: 1D arrays; ``directions``: unit vectors (default:
    those of ``Hyperelastic.sample_directions``, 12 angles in 2D).  A state is
    non-hyperbolic when ``max |Im lambda| > tol * max |lambda|`` in some direction.
    """
    eq = Hyperelastic(material=material, gravity=(0.0,) * dim, dim=dim)
    dirs = np.asarray(eq.sample_directions() if directions is None else directions, float)
    alphas = np.asarray(alphas, float)
    shears = np.asarray(shears, float)
    states = []
    for a in alphas:
        for g in shears:
            q = simple_shear_state(eq, a, g)
            for n in dirs:
                states.append(rotate_state(eq, q, rotation_to_x(n)))
    ev = x_jacobian_eigenvalues(eq, np.array(states))
    shape = (len(alphas), len(shears), len(dirs))
    mod = np.abs(ev).max(axis=1).reshape(shape)
    imag = np.abs(ev.imag).max(axis=1).reshape(shape)
    ratio = np.where(mod > 0, imag / np.where(mod > 0, mod, 1.0), 0.0)
    worst = np.argmax(ratio, axis=2)
    angles = np.arctan2(dirs[:, 1], dirs[:, 0])
    r = ratio.max(axis=2)
    return HyperbolicityMap(alphas, shears, r, r <= tol, mod.max(axis=2), angles[worst], dirs, tol)


def simple_shear_states(eq, alpha, shears):
    """Conserved states (``nvar, N``) of the simple shears ``shears`` at the volume fraction ``alpha``, at rest."""
    g = np.asarray(shears, float)
    s = (alpha / float(eq.material.critical_volume_fraction)) ** (1.0 / eq.dim)
    return _sheared_states(eq, s, g, np.ones_like(g))


def stress_ratio(material, alpha, shears, dim=2):
    """``(|tau|/p, tau, p)`` along simple shears at fixed volume fraction ``alpha``."""
    eq = Hyperelastic(material=material, gravity=(0.0,) * dim, dim=dim)
    sig, p = _stress(eq, jnp.asarray(simple_shear_states(eq, alpha, shears)))
    tau = np.asarray(sig[0][1])
    p = np.asarray(p)
    return np.abs(tau) / np.where(p > 0, p, np.inf), tau, p


def stress_ratio_peak(material, alpha=None, dim=2, samples=4001):
    """``(peak |tau|/p, shear strain at the peak)`` along simple shear (independent of ``alpha``)."""
    alpha = float(material.critical_volume_fraction) + 0.02 if alpha is None else alpha
    g0 = float(getattr(material, "shear_scale", 0.1))
    shears = np.linspace(1e-4 * g0, 4.0 * g0, samples)
    ratio, _, _ = stress_ratio(material, alpha, shears, dim)
    k = int(np.argmax(ratio))
    return float(ratio[k]), float(shears[k])


def _sheared_states(eq, s, shears, stretch):
    """States of ``F = [[1, gamma], [0, lambda]]`` (extra axes unstretched) on the isotropic ``A = s I``."""
    d = eq.dim
    m = eq.material
    g = np.broadcast_to(np.asarray(shears, float), np.shape(stretch))
    lam = np.asarray(stretch, float)
    rho = float(m.grain_density) * float(m.critical_volume_fraction) * s ** d / lam
    rows = [rho] + [np.zeros_like(lam)] * d
    for i in range(d):
        for j in range(d):
            a = s if i == j else 0.0
            if (i, j) == (0, 1):
                a = -s * g / lam
            elif (i, j) == (1, 1):
                a = s / lam
            rows.append(np.broadcast_to(a, lam.shape).astype(float))
    return np.stack(rows)


def _bisect(f, lo, hi, shape, iters=80):
    """Vectorised bisection of ``f(x) = 0`` with ``f(lo) < 0 < f(hi)``, element-wise."""
    lo, hi = np.full(shape, lo), np.full(shape, hi)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        neg = f(mid) < 0
        lo, hi = np.where(neg, mid, lo), np.where(neg, hi, mid)
    return 0.5 * (lo + hi)


def direct_shear(material, normal_stress, shears, dim=2):
    """Simple shear at a fixed normal stress: ``dict(ratio, dilation, lateral, alpha)`` per shear.

    The packing starts isotropic at the pressure ``normal_stress`` (``A = s I``); each
    simple shear ``gamma`` (x displaced along y) is applied with the stretch ``lambda``
    normal to the shear plane that keeps ``sigma_yy = -normal_stress``.  ``ratio`` is
    ``tau/sigma_n``, the Coulomb friction such a layer offers (an infinite slope at
    ``theta`` can stand only where ``max ratio >= tan theta``); ``dilation = lambda - 1``;
    ``lateral = sigma_xx/sigma_yy``; ``alpha`` the volume fraction.
    """
    eq = Hyperelastic(material=material, gravity=(0.0,) * dim, dim=dim)
    g = np.atleast_1d(np.asarray(shears, float))
    sn = float(normal_stress)

    def stresses(s, lam, gam):
        sig, _ = _stress(eq, jnp.asarray(_sheared_states(eq, s, gam, lam)))
        return [[np.asarray(c) for c in row] for row in sig]

    s0 = float(_bisect(lambda s: -stresses(s, np.ones(1), np.zeros(1))[1][1] - sn, 1.0, 1.5, (1,))[0])
    lam = _bisect(lambda lam: sn + stresses(s0, lam, g)[1][1], 0.5, 2.0, g.shape)  # sigma_yy rises with lambda
    sig = stresses(s0, lam, g)
    rho = float(material.grain_density) * float(material.critical_volume_fraction) * s0 ** dim / lam
    return dict(ratio=np.abs(sig[0][1]) / sn, dilation=lam - 1.0, lateral=sig[0][0] / sig[1][1],
                alpha=rho / float(material.grain_density), normal_stress=-sig[1][1])


def direct_shear_peak(material, normal_stress=5.0e3, dim=2, samples=801):
    """``(peak tau/sigma_n, shear at the peak)`` of :func:`direct_shear`: ``atan`` of the first is the
    steepest infinite slope the material can hold."""
    g0 = float(getattr(material, "shear_scale", 0.1))
    shears = np.linspace(1e-3 * g0, 3.0 * g0, samples)
    r = direct_shear(material, normal_stress, shears, dim)["ratio"]
    k = int(np.argmax(r))
    return float(r[k]), float(shears[k])


@jax.jit
def _stress(eq, q):
    return eq.stress_state(q)


def non_hyperbolic(eq, q):
    """Per-cell bool field: not hyperbolic in some sampled direction (``Hyperelastic.non_hyperbolic``)."""
    return eq.non_hyperbolic(q)


def non_hyperbolic_fraction(eq, q):
    """Fraction of cells flagged by :func:`non_hyperbolic`."""
    return jnp.mean(eq.non_hyperbolic(q).astype(jnp.float64))


# -- figures ---------------------------------------------------------------------------
def figure_map(result: HyperbolicityMap, path, peak_shear=None, title=None):
    """Map of ``max |Im lambda| / max |lambda|`` over (gamma, alpha), with the loss boundary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    im = ax.pcolormesh(result.shears, result.alphas, result.imag_ratio, shading="nearest", cmap="magma_r")
    fig.colorbar(im, ax=ax, label=r"max $|\mathrm{Im}\,\lambda|$ / max $|\lambda|$")
    ax.contour(result.shears, result.alphas, result.hyperbolic.astype(float), levels=[0.5], colors="c")
    if peak_shear is not None:
        ax.axvline(peak_shear, color="w", ls="--", lw=1, label=r"stress-ratio peak $\gamma_0/\sqrt{2}$")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel(r"simple shear $\gamma$ [-]")
    ax.set_ylabel(r"volume fraction $\alpha$ [-]")
    ax.set_title(title or "x-direction flux Jacobian: complex eigenvalues (cyan: boundary)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def figure_stress_ratio(material, alphas, shears, path, dim=2):
    """``|tau|/p`` against the simple shear at several volume fractions."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for a in alphas:
        r, _, _ = stress_ratio(material, a, shears, dim)
        ax.plot(shears, r, label=rf"$\alpha$ = {a:g}")
    g0 = float(material.shear_scale)
    ax.axvline(g0 / np.sqrt(2.0), color="k", ls=":", lw=1, label=r"$\gamma_0/\sqrt{2}$")
    ax.set_xlabel(r"simple shear $\gamma$ [-]")
    ax.set_ylabel(r"stress ratio $|\tau|/p$ [-]")
    ax.set_title("simple shear at fixed volume (the curves coincide: no dependence on alpha)", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# -- the documentation figures ------------------------------------------------------------
def shear_riemann_case(material_keys, speed_ratio, cells=200, end=0.01):
    """A case dict: the same packing (alpha = 0.62) sliding at ``+-U`` along y on either side of x = 0.

    ``U = speed_ratio * c_s`` with ``c_s`` the shear-wave speed at rest; behind the two shear
    waves the simple shear is ``U / c_s = speed_ratio`` (as long as the response is hyperbolic).
    """
    from ..materials.granular import GranularMaterial

    keys = dict(material_keys)
    m = GranularMaterial.from_grains(
        keys["grain_density"], keys["grain_diameter"], keys["young_modulus"], keys["poisson_ratio"],
        keys["critical_volume_fraction"], threshold_drop=keys.get("threshold_drop", 0.0),
        shear_scale=keys.get("shear_scale", 0.1), shear_modulus=keys.get("shear_modulus", 0.0),
        shear_law=keys.get("shear_law", "gaussian"),
    )
    eq = Hyperelastic(material=m, gravity=(0.0, 0.0), dim=2)
    q = simple_shear_states(eq, 0.62, [0.0])
    M = np.array(eq.acoustic_matrix(jnp.asarray(q), (1.0, 0.0)))[:, :, 0]
    cs = float(np.sqrt(np.linalg.eigvalsh(M)[0]))
    U = speed_ratio * cs
    return {
        "name": f"shear_riemann_{speed_ratio:g}",
        "material": {"model": "granular", **keys},
        "grid": {"lower": [-10.0, 0.0], "upper": [10.0, 0.4], "cells": [cells, 4]},
        "time": {"end": end, "outputs": 1},
        "boundary": {"x_lower": "transmissive", "x_upper": "transmissive", "y_lower": "periodic", "y_upper": "periodic"},
        "initial": {"type": "riemann", "position": 0.0,
                    "left": {"volume_fraction": 0.62, "velocity": [0.0, U]},
                    "right": {"volume_fraction": 0.62, "velocity": [0.0, -U]}},
        "output": {"exact": False},
    }, cs


def make_figures(directory):
    """The figures of docs/hyperelastic.md; returns the measured numbers quoted there."""
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..materials.granular import GranularMaterial
    from ..simulation import run

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    keys = dict(grain_density=2700.0, grain_diameter=0.05, young_modulus=5e10, poisson_ratio=0.25,
                critical_volume_fraction=0.6, threshold_drop=0.04, shear_scale=0.1)
    m = GranularMaterial.from_grains(*[keys[k] for k in ("grain_density", "grain_diameter", "young_modulus",
                                                          "poisson_ratio", "critical_volume_fraction")],
                                     threshold_drop=0.04, shear_scale=0.1)
    numbers = {}
    g = np.linspace(0.0, 0.3, 601)
    figure_stress_ratio(m, [0.61, 0.65, 0.72], g, out / "hyperelastic_stress_ratio.png")
    r, _, _ = stress_ratio(m, 0.61, np.linspace(0.06, 0.08, 20001))
    numbers["stress_ratio_peak"] = float(r.max())
    numbers["stress_ratio_peak_shear"] = float(np.linspace(0.06, 0.08, 20001)[np.argmax(r)])
    res = hyperbolicity_map(m, np.linspace(0.585, 0.7, 24), np.linspace(0.0, 0.3, 61))
    figure_map(res, out / "hyperelastic_hyperbolicity_map.png", peak_shear=0.1 / np.sqrt(2.0))
    fine = hyperbolicity_map(m, [0.61, 0.65], np.arange(0.07, 0.0741, 0.00025))
    numbers["first_loss"] = [float(v) for v in fine.first_loss()]

    fig, axes = plt.subplots(2, 1, figsize=(6.4, 5.4), sharex=True)
    for ratio in (0.05, 0.1):
        case, cs = shear_riemann_case(keys, ratio)
        ds = run(case)
        x = ds.x.values
        axes[0].plot(x, ds.velocity_y.isel(time=-1, y=0), label=rf"$U = {ratio:g}\,c_s$")
        axes[1].semilogy(x, np.maximum(ds.shear_strain.isel(time=-1, y=0), 1e-4), label=rf"$U = {ratio:g}\,c_s$")
        nh = ds.non_hyperbolic.isel(time=-1, y=0).values
        if nh.any():
            axes[1].plot(x[nh > 0], ds.shear_strain.isel(time=-1, y=0).values[nh > 0], "rx", label="non_hyperbolic")
        numbers[f"shear_riemann_{ratio:g}"] = dict(
            shear_max=float(ds.shear_strain.isel(time=-1).max()),
            non_hyperbolic_fraction=float(ds.non_hyperbolic.isel(time=-1).mean()),
            c_s=cs,
        )
    axes[0].set_ylabel(r"$u_y$ [m/s]")
    axes[1].set_ylabel(r"$\gamma_s$ [-]")
    axes[1].axhline(0.1 / np.sqrt(2.0), color="k", ls=":", lw=1)
    axes[1].set_xlabel("x [m]")
    axes[0].legend(fontsize=8)
    axes[1].legend(fontsize=8)
    axes[0].set_title(r"packings ($\alpha$ = 0.62) sliding at $\pm U$, after 10 ms", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "hyperelastic_shear_band.png", dpi=120)
    plt.close(fig)
    return numbers


if __name__ == "__main__":  # python -m hertzflow.analysis.hyperbolicity docs/figures
    import json
    import sys

    print(json.dumps(make_figures(sys.argv[1] if len(sys.argv) > 1 else "docs/figures"), indent=2))
