"""A 1D chain of equal Hertzian beads: the microscopic reference (model.md section 1).

``N`` beads of mass ``m`` and diameter ``D`` on a line, ordered, with centres
``x_0 < x_1 < ... < x_{N-1}``.  Neighbours ``i, i+1`` overlap by
``s_i = D - (x_{i+1} - x_i)`` and push each other apart with the Hertz force
``F_i = K s_i^(3/2)`` when ``s_i > 0``; beads with a gap do not interact.  The
contact energy is ``(2/5) K s^(5/2)``.

Time integration is velocity Verlet (symplectic, second order, time
reversible), with the whole time loop in :func:`jax.lax.scan`, in float64.

Boundaries (:class:`Boundary`):

* free ends, optionally with a constant external force ``end_force`` pushing
  bead 0 to the right and bead ``N-1`` to the left (a static confinement);
* walls and pistons: a wall is a *ghost bead* of the same diameter and Hertz
  constant whose centre is imposed, ``x_w(t) = x_w0 + v_w t``; it pushes the end
  bead with the Hertz force of the overlap ``D - |x_end - x_w|``.  A fixed wall
  has ``v_w = 0``, a piston ``v_w != 0``.  (A ghost bead, not a flat plane, so
  that a wall holds a uniformly precompressed chain at the same force as the
  interior contacts.)
* periodic: a ring, bead ``N-1`` touches bead ``0`` shifted by the period
  ``P``; the cleanest way to keep a uniformly precompressed chain.

Time step: the stiffest linearised contact at overlap ``s_max`` has stiffness
``k_lin = (3/2) K s_max^(1/2)``; the highest normal mode of a chain of such
contacts has ``omega_max = 2 sqrt(k_lin/m)``, the shortest contact period is
``T_min = 2 pi / omega_max``, and :func:`stable_time_step` returns
``0.05 T_min`` (Verlet is stable for ``omega dt < 2``, i.e. ``dt < T_min/pi``).

JIT reuse: the compiled loop depends only on the number of beads, on
``save_every`` and the number of saves, and on which boundary terms exist;
all physical numbers (``K, m, D, dt``, wall positions and velocities, forces,
period) are traced arrays, so a new chain or a new ``dt`` does not recompile.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from hertzflow.materials.grains import grain_mass, hertz_constant

__all__ = [
    "HertzChain",
    "Boundary",
    "ChainResult",
    "CoarseFields",
    "simulate",
    "stable_time_step",
    "chain_energy",
    "coarse_grain",
    "beads_from_volume_fraction",
    "contact_pressure_from_force",
]


# --------------------------------------------------------------------------- chain


@dataclass(frozen=True)
class HertzChain:
    """Equal Hertzian beads: ``F = K s^(3/2)`` [N], mass ``m`` [kg], diameter ``D`` [m]."""

    K: float
    m: float
    D: float

    @classmethod
    def from_grains(
        cls, grain_density: float, grain_diameter: float, young_modulus: float, poisson_ratio: float
    ) -> "HertzChain":
        """Chain of spheres of the given material (``materials.grains`` constants)."""
        return cls(
            K=hertz_constant(young_modulus, poisson_ratio, grain_diameter),
            m=grain_mass(grain_density, grain_diameter),
            D=float(grain_diameter),
        )

    @property
    def continuum_k(self) -> float:
        """``k = (2/5) K D^(5/2) / m`` [J/kg], the continuum contact coefficient.

        Equal to ``materials.grains.contact_coefficient`` for the same grains.
        """
        return 0.4 * self.K * self.D**2.5 / self.m

    def force(self, overlap):
        """Hertz force ``K max(s, 0)^(3/2)`` (numpy)."""
        s = np.maximum(np.asarray(overlap, dtype=float), 0.0)
        return self.K * s * np.sqrt(s)

    def overlap(self, force):
        """Overlap ``(F/K)^(2/3)`` that carries the force ``F >= 0`` (numpy)."""
        return (np.asarray(force, dtype=float) / self.K) ** (2.0 / 3.0)

    def energy(self, overlap):
        """Contact energy ``(2/5) K max(s, 0)^(5/2)`` [J] (numpy)."""
        s = np.maximum(np.asarray(overlap, dtype=float), 0.0)
        return 0.4 * self.K * s * s * np.sqrt(s)

    def spacing(self, force: float) -> float:
        """Centre spacing ``L = D - (F/K)^(2/3)`` of a chain held at force ``F``."""
        return self.D - float(self.overlap(force))


def stable_time_step(chain: HertzChain, max_overlap: float, fraction: float = 0.05) -> float:
    """``dt = fraction * T_min`` with ``T_min = pi sqrt(m / k_lin(max_overlap))``.

    ``k_lin = (3/2) K s^(1/2)`` is the contact stiffness at the largest overlap
    expected in the run; ``T_min = 2 pi / omega_max`` is the period of the
    chain's highest mode, ``omega_max = 2 sqrt(k_lin/m)``.
    """
    if max_overlap <= 0.0:
        raise ValueError("max_overlap must be positive")
    k_lin = 1.5 * chain.K * math.sqrt(max_overlap)
    return fraction * math.pi * math.sqrt(chain.m / k_lin)


def contact_pressure_from_force(force, chain: HertzChain, alpha_c: float, grain_density: float):
    """Continuum contact pressure of a contact force: ``p = F rho_s alpha_c D / m``.

    With ``F = K (D delta)^(3/2)`` and ``k = (2/5) K D^(5/2)/m`` this is exactly
    ``p_c = (5/2) k rho_c delta^(3/2)``, ``rho_c = rho_s alpha_c`` (model.md).
    """
    return np.asarray(force, dtype=float) * grain_density * alpha_c * chain.D / chain.m


# --------------------------------------------------------------------------- boundary


@dataclass(frozen=True)
class Boundary:
    """Boundary conditions of a chain; build with the classmethods.

    ``left`` / ``right``: ``"free"`` or ``"wall"`` (a ghost bead with imposed
    centre ``x_left + left_velocity t`` or ``x_right + right_velocity t``).
    ``end_force``: constant force pushing both end beads inward (free ends).
    ``period``: if set, the chain is a ring of that length and the other
    fields must be left at their defaults.
    """

    left: str = "free"
    right: str = "free"
    x_left: float = 0.0
    left_velocity: float = 0.0
    x_right: float = 0.0
    right_velocity: float = 0.0
    end_force: float = 0.0
    period: float | None = None

    def __post_init__(self) -> None:
        for side in (self.left, self.right):
            if side not in ("free", "wall"):
                raise ValueError(f"boundary side must be 'free' or 'wall', got {side!r}")
        if self.period is not None:
            if self.period <= 0.0:
                raise ValueError("period must be positive")
            if self.left != "free" or self.right != "free" or self.end_force != 0.0:
                raise ValueError("a periodic chain has no walls and no end force")

    @classmethod
    def free(cls, end_force: float = 0.0) -> "Boundary":
        """Free ends; ``end_force`` > 0 pushes both end beads inward."""
        return cls(end_force=float(end_force))

    @classmethod
    def walls(cls, x_left: float, x_right: float) -> "Boundary":
        """Fixed ghost-bead walls with centres ``x_left`` and ``x_right``."""
        return cls(left="wall", right="wall", x_left=float(x_left), x_right=float(x_right))

    @classmethod
    def piston(
        cls, x_piston: float, velocity: float, x_right_wall: float | None = None
    ) -> "Boundary":
        """Left piston ``x_w(t) = x_piston + velocity t``; optional fixed right wall."""
        if x_right_wall is None:
            return cls(left="wall", x_left=float(x_piston), left_velocity=float(velocity))
        return cls(
            left="wall",
            right="wall",
            x_left=float(x_piston),
            left_velocity=float(velocity),
            x_right=float(x_right_wall),
        )

    @classmethod
    def periodic(cls, period: float) -> "Boundary":
        """Ring of length ``period``: bead ``N-1`` touches bead 0 at ``x_0 + period``."""
        return cls(period=float(period))

    @property
    def is_periodic(self) -> bool:
        return self.period is not None

    def wall_positions(self, t):
        """Centres of the left and right ghost beads at times ``t`` (numpy)."""
        t = np.asarray(t, dtype=float)
        return self.x_left + self.left_velocity * t, self.x_right + self.right_velocity * t


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class ChainResult:
    """Saved states of a chain run (numpy arrays; first row is the initial state).

    ``forces[:, i]`` is the force of contact ``(i, i+1)`` (``N-1`` contacts, or
    ``N`` for a ring, the last one closing it); ``wall_forces[:, 0/1]`` the
    forces of the left/right ghost-bead walls on the end beads (zero for free
    ends).
    """

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    forces: np.ndarray
    wall_forces: np.ndarray
    boundary: Boundary
    dt: float

    @property
    def n_beads(self) -> int:
        return self.positions.shape[1]

    def spacings(self) -> np.ndarray:
        """Centre distances of the contacts, same layout as ``forces``."""
        dx = np.diff(self.positions, axis=1)
        if self.boundary.is_periodic:
            close = self.positions[:, :1] + self.boundary.period - self.positions[:, -1:]
            dx = np.concatenate([dx, close], axis=1)
        return dx


# --------------------------------------------------------------------------- integrator


def _forces(x, t, prm, periodic: bool):
    """Net force on each bead, contact forces, wall forces (jax)."""
    K, D = prm["K"], prm["D"]
    dx = x[1:] - x[:-1]
    if periodic:
        dx = jnp.concatenate([dx, x[:1] + prm["period"] - x[-1:]])
    s = jnp.maximum(D - dx, 0.0)
    F = K * s * jnp.sqrt(s)
    if periodic:
        f = jnp.roll(F, 1) - F
        zero = jnp.zeros((), dtype=x.dtype)
        return f, F, jnp.stack([zero, zero])
    zero = jnp.zeros((1,), dtype=x.dtype)
    f = jnp.concatenate([zero, F]) - jnp.concatenate([F, zero])
    xl = prm["x_left"] + prm["v_left"] * t
    xr = prm["x_right"] + prm["v_right"] * t
    sl = jnp.maximum(D - (x[0] - xl), 0.0)
    sr = jnp.maximum(D - (xr - x[-1]), 0.0)
    Fl = prm["left_on"] * K * sl * jnp.sqrt(sl)
    Fr = prm["right_on"] * K * sr * jnp.sqrt(sr)
    f = f.at[0].add(Fl + prm["end_force"])
    f = f.at[-1].add(-Fr - prm["end_force"])
    return f, F, jnp.stack([Fl, Fr])


@partial(jax.jit, static_argnames=("n_saves", "save_every", "periodic"))
def _run(x0, v0, prm, *, n_saves: int, save_every: int, periodic: bool):
    dt = prm["dt"]
    inv_m = 1.0 / prm["m"]

    def step(carry, _):
        x, v, a, n = carry
        v_half = v + 0.5 * dt * a
        x_new = x + dt * v_half
        f, _, _ = _forces(x_new, (n + 1) * dt, prm, periodic)
        a_new = f * inv_m
        return (x_new, v_half + 0.5 * dt * a_new, a_new, n + 1), None

    def block(carry, _):
        carry, _ = jax.lax.scan(step, carry, None, length=save_every)
        x, v, _, n = carry
        _, F, Fw = _forces(x, n * dt, prm, periodic)
        return carry, (n * dt, x, v, F, Fw)

    f0, F0, Fw0 = _forces(x0, 0.0 * dt, prm, periodic)
    carry0 = (x0, v0, f0 * inv_m, jnp.zeros((), dtype=x0.dtype))
    _, (t, x, v, F, Fw) = jax.lax.scan(block, carry0, None, length=n_saves)
    cat = lambda a0, a: jnp.concatenate([a0[None], a], axis=0)  # noqa: E731
    return cat(0.0 * dt, t), cat(x0, x), cat(v0, v), cat(F0, F), cat(Fw0, Fw)


def simulate(
    chain: HertzChain,
    x0,
    v0,
    dt: float,
    n_steps: int,
    save_every: int,
    boundary: Boundary | None = None,
) -> ChainResult:
    """Integrate the chain with velocity Verlet for ``n_steps`` steps of ``dt``.

    ``x0``, ``v0``: initial centres (increasing) and velocities of the beads.
    The state is saved at ``t = 0`` and every ``save_every`` steps;
    ``n_steps`` must be a multiple of ``save_every``.  Default boundary: free.
    """
    boundary = Boundary.free() if boundary is None else boundary
    x0 = np.asarray(x0, dtype=np.float64)
    v0 = np.asarray(v0, dtype=np.float64)
    if x0.ndim != 1 or x0.shape != v0.shape or x0.size < 2:
        raise ValueError("x0 and v0 must be 1D arrays of the same length >= 2")
    if np.any(np.diff(x0) <= 0.0):
        raise ValueError("bead centres must be strictly increasing")
    if boundary.is_periodic and x0[-1] - x0[0] >= boundary.period:
        raise ValueError("a ring needs x0[-1] - x0[0] < period")
    if n_steps <= 0 or save_every <= 0 or n_steps % save_every:
        raise ValueError("n_steps must be a positive multiple of save_every")
    if not dt > 0.0:
        raise ValueError("dt must be positive")
    prm = {
        "K": chain.K,
        "m": chain.m,
        "D": chain.D,
        "dt": dt,
        "x_left": boundary.x_left,
        "v_left": boundary.left_velocity,
        "x_right": boundary.x_right,
        "v_right": boundary.right_velocity,
        "left_on": 1.0 if boundary.left == "wall" else 0.0,
        "right_on": 1.0 if boundary.right == "wall" else 0.0,
        "end_force": boundary.end_force,
        "period": boundary.period if boundary.period is not None else 0.0,
    }
    prm = {k: jnp.asarray(val, dtype=jnp.float64) for k, val in prm.items()}
    out = _run(
        jnp.asarray(x0),
        jnp.asarray(v0),
        prm,
        n_saves=n_steps // save_every,
        save_every=save_every,
        periodic=boundary.is_periodic,
    )
    t, x, v, F, Fw = (np.asarray(a) for a in out)
    return ChainResult(t, x, v, F, Fw, boundary, float(dt))


# --------------------------------------------------------------------------- energy


def chain_energy(result: ChainResult, chain: HertzChain) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic and potential energy [J] at the saved times.

    The potential includes the contacts, the ghost-bead walls (a moving
    piston does work, so the total is then not conserved) and the end force
    (``end_force * (x_{N-1} - x_0)``).
    """
    kinetic = 0.5 * chain.m * np.sum(result.velocities**2, axis=1)
    potential = np.sum(chain.energy(chain.D - result.spacings()), axis=1)
    b = result.boundary
    if not b.is_periodic:
        x = result.positions
        xl, xr = b.wall_positions(result.times)
        if b.left == "wall":
            potential = potential + chain.energy(chain.D - (x[:, 0] - xl))
        if b.right == "wall":
            potential = potential + chain.energy(chain.D - (xr - x[:, -1]))
        potential = potential + b.end_force * (x[:, -1] - x[:, 0])
    return kinetic, potential


# --------------------------------------------------------------------------- coarse graining


@dataclass(frozen=True)
class CoarseFields:
    """Continuum fields of a chain on cells (arrays ``(n_times, n_cells)``).

    Cells without any contact midpoint (``alpha``, ``p``) or bead centre
    (``u``) hold NaN.
    """

    times: np.ndarray
    x_edges: np.ndarray
    x_centres: np.ndarray
    alpha: np.ndarray
    rho: np.ndarray
    u: np.ndarray
    p: np.ndarray
    n_beads: np.ndarray
    n_contacts: np.ndarray


def _cell_sums(pos, values, x_edges, period):
    """Per-time, per-cell sums and counts of ``values`` located at ``pos``."""
    if period is not None:
        pos = x_edges[0] + np.mod(pos - x_edges[0], period)
    n_t, n_p = pos.shape
    n_c = x_edges.size - 1
    cell = np.searchsorted(x_edges, pos, side="right") - 1
    ok = (cell >= 0) & (cell < n_c)
    rows = np.broadcast_to(np.arange(n_t)[:, None], (n_t, n_p))
    sums = np.zeros((n_t, n_c))
    counts = np.zeros((n_t, n_c))
    np.add.at(sums, (rows[ok], cell[ok]), values[ok])
    np.add.at(counts, (rows[ok], cell[ok]), 1.0)
    return sums, counts


def coarse_grain(
    result: ChainResult,
    chain: HertzChain,
    x_edges,
    alpha_c: float,
    grain_density: float,
) -> CoarseFields:
    """Per-cell averages of a chain run as continuum fields (model.md section 1).

    Each contact ``(i, i+1)`` is located at its midpoint and carries a centre
    spacing ``L_i`` and a force ``F_i``; each bead is located at its centre.
    In each cell:

    * ``alpha = alpha_c D n / sum(L_i)`` over the ``n`` contacts in the cell:
      the harmonic mean of the local ``alpha_c D / L_i`` (specific volume is
      averaged, so mass is counted right), from ``delta = 1 - alpha_c/alpha
      = overlap/D``;
    * ``rho = grain_density * alpha``;
    * ``u`` = mass-weighted (equal masses: plain) mean of the bead velocities;
    * ``p`` = mean of ``F_i rho_s alpha_c D / m`` (= ``(5/2) k rho_c
      delta^(3/2)`` contact by contact).

    Simple box averaging, no smoothing kernel: choose cells several beads wide.
    For a ring, positions are wrapped into ``[x_edges[0], x_edges[0] + period)``.
    """
    x_edges = np.asarray(x_edges, dtype=float)
    if x_edges.ndim != 1 or x_edges.size < 2 or np.any(np.diff(x_edges) <= 0.0):
        raise ValueError("x_edges must be increasing, with at least two edges")
    period = result.boundary.period
    L = result.spacings()
    x = result.positions
    mid = x[:, :-1] + 0.5 * L[:, : x.shape[1] - 1]
    if result.boundary.is_periodic:
        mid = np.concatenate([mid, x[:, -1:] + 0.5 * L[:, -1:]], axis=1)
    L_sum, n_c = _cell_sums(mid, L, x_edges, period)
    p_each = contact_pressure_from_force(result.forces, chain, alpha_c, grain_density)
    p_sum, _ = _cell_sums(mid, p_each, x_edges, period)
    v_sum, n_b = _cell_sums(x, result.velocities, x_edges, period)
    with np.errstate(invalid="ignore", divide="ignore"):
        alpha = np.where(n_c > 0, alpha_c * chain.D * n_c / L_sum, np.nan)
        p = np.where(n_c > 0, p_sum / n_c, np.nan)
        u = np.where(n_b > 0, v_sum / n_b, np.nan)
    return CoarseFields(
        times=result.times,
        x_edges=x_edges,
        x_centres=0.5 * (x_edges[1:] + x_edges[:-1]),
        alpha=alpha,
        rho=grain_density * alpha,
        u=u,
        p=p,
        n_beads=n_b.astype(int),
        n_contacts=n_c.astype(int),
    )


# --------------------------------------------------------------------------- continuum -> beads


def beads_from_volume_fraction(
    alpha_of_x: Callable[[np.ndarray], np.ndarray],
    x_lower: float,
    x_upper: float,
    chain: HertzChain,
    alpha_c: float,
    rescale: bool = False,
    n_quadrature: int | None = None,
) -> np.ndarray:
    """Bead centres in ``[x_lower, x_upper]`` whose spacing follows ``alpha(x)``.

    The local spacing is ``L = D alpha_c / alpha`` (``delta = overlap/D``), so the
    bead number density is ``n(x) = alpha / (alpha_c D)``.  With the cumulative
    count ``N(x) = int_{x_lower}^x n`` (trapezoidal rule on a fine grid), bead
    ``i`` sits at ``N(x_i) = i + 1/2``, the centre of its own share of the mass,
    for the ``N_b = round(N(x_upper))`` beads that fit.

    The spacing then follows ``alpha`` exactly, and the ends are whatever is
    left over (up to half a spacing).  For a ring of period ``x_upper -
    x_lower`` the closing contact is right only if ``N(x_upper)`` is an integer:
    choose the interval so, or pass ``rescale=True`` to stretch the count to
    ``N_b`` (``N(x_i) = (i + 1/2) N(x_upper)/N_b``), which changes ``alpha`` by
    up to ``1/(2 N_b)`` relatively: harmless for a loose packing, but it wipes
    out a small overlap ``delta = 1 - alpha_c/alpha`` unless ``N_b delta >> 1``.

    ``alpha_of_x`` must be vectorised and positive on the interval.
    """
    if not x_upper > x_lower:
        raise ValueError("x_upper must be greater than x_lower")
    length = x_upper - x_lower
    if n_quadrature is None:
        n_quadrature = max(4001, int(40 * length / chain.D) + 1)
    xq = np.linspace(x_lower, x_upper, n_quadrature)
    alpha = np.asarray(alpha_of_x(xq), dtype=float) * np.ones_like(xq)
    if np.any(~np.isfinite(alpha)) or np.any(alpha <= 0.0):
        raise ValueError("alpha_of_x must be finite and positive on the interval")
    n = alpha / (alpha_c * chain.D)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (n[1:] + n[:-1]) * np.diff(xq))])
    total = cum[-1]
    n_beads = int(round(total))
    if n_beads < 2:
        raise ValueError("the interval holds fewer than two beads")
    targets = np.arange(n_beads) + 0.5
    if rescale:
        targets = targets * (total / n_beads)
    return np.interp(targets, cum, xq)
