"""Measurements on the discrete Hertz chain, and the continuum formulas they check.

* :func:`chain_wave_speed`: long-wave sound speed of a precompressed ring,
  from the travel of a small Gaussian simple wave; compare with
  ``materials.grains.chain_sound_speed`` (``c0 = L sqrt(k_lin/m)``).
* :func:`chain_shock_speed`: a piston driven at constant velocity into a
  precompressed chain; mean and leading-edge front speeds, compared with the
  Rankine-Hugoniot shock speed of the barotropic Hertz Euler equations
  (:func:`continuum_piston_shock_speed`).
* :func:`chain_solitary_wave`: a sonic-vacuum (``F0 = 0``) chain with one
  kicked bead; speed and peak force of the solitary wave, compared with
  Nesterenko's formula (:func:`nesterenko_solitary_speed`).

Positions along the chain are measured in the *reference* configuration
``X_i = i L0`` (bead index times the upstream spacing): for a medium at rest
upstream this is the lab-frame distance travelled into it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from hertzflow.chain.hertz_chain import Boundary, HertzChain, simulate, stable_time_step
from hertzflow.materials.grains import chain_sound_speed

__all__ = [
    "WaveSpeedMeasurement",
    "ShockMeasurement",
    "SolitaryWaveMeasurement",
    "chain_wave_speed",
    "chain_shock_speed",
    "chain_solitary_wave",
    "continuum_piston_shock_state",
    "continuum_piston_shock_speed",
    "nesterenko_solitary_speed",
    "nesterenko_solitary_speed_chain",
]


# --------------------------------------------------------------------------- formulas


def nesterenko_solitary_speed(c0: float, Fm: float, F0: float) -> float:
    """Nesterenko's solitary-wave speed (model.md section 1).

    ``xi = (Fm/F0)^(2/3)``, ``Vs = c0/(xi - 1) sqrt((4/15)(3 + 2 xi^(5/2) - 5 xi))``,
    ``c0`` the long-wave sound speed at the precompression ``F0``.  In the sonic
    vacuum (``F0 == 0``) the limit is ``Vs = sqrt(8/15) c0(Fm)``: then pass as
    ``c0`` the sound speed at the *peak* force ``Fm`` (or use
    :func:`nesterenko_solitary_speed_chain`).
    """
    if Fm <= 0.0 or F0 < 0.0:
        raise ValueError("need Fm > 0 and F0 >= 0")
    if F0 == 0.0:
        return math.sqrt(8.0 / 15.0) * c0
    xi = (Fm / F0) ** (2.0 / 3.0)
    if abs(xi - 1.0) < 1e-6:
        return c0  # the weak-wave limit: 3 + 2 xi^(5/2) - 5 xi = (15/4)(xi - 1)^2 + O((xi - 1)^3)
    return c0 / (xi - 1.0) * math.sqrt((4.0 / 15.0) * (3.0 + 2.0 * xi**2.5 - 5.0 * xi))


def nesterenko_solitary_speed_chain(chain: HertzChain, Fm: float, F0: float) -> float:
    """:func:`nesterenko_solitary_speed` with ``c0`` computed for ``chain``."""
    c0 = chain_sound_speed(chain.K, chain.m, chain.D, Fm if F0 == 0.0 else F0)
    return nesterenko_solitary_speed(c0, Fm, F0)


def _pressure(k: float, rho_c: float, rho: float) -> float:
    delta = max(1.0 - rho_c / rho, 0.0)
    return 2.5 * k * rho_c * delta**1.5


def continuum_piston_shock_state(k: float, rho_c: float, rho0: float, v: float):
    """Shock of the barotropic Hertz Euler equations driven by a piston at ``v > 0``.

    Upstream ``(rho0, u = 0, p0 = p_c(rho0))``, downstream ``(rho1, u = v, p1)``.
    Rankine-Hugoniot: mass ``s (rho1 - rho0) = rho1 v``, momentum
    ``rho0 s v = p1 - p0``; eliminating ``s``, ``v^2 = (p1 - p0)(1/rho0 - 1/rho1)``,
    solved for ``rho1`` with Brent's method on ``delta1 = 1 - rho_c/rho1``.
    ``rho0 < rho_c`` (sonic vacuum upstream) is allowed.

    Returns ``(rho1, p1, s)``.
    """
    if not v > 0.0:
        raise ValueError("piston velocity must be positive (compressive)")
    p0 = _pressure(k, rho_c, rho0)
    delta0 = max(1.0 - rho_c / rho0, 0.0)

    def residual(delta1: float) -> float:
        rho1 = rho_c / (1.0 - delta1)
        return (_pressure(k, rho_c, rho1) - p0) * (1.0 / rho0 - 1.0 / rho1) - v * v

    hi = 1.0 - 1e-12
    if residual(hi) <= 0.0:
        raise ValueError("piston too fast: no Hertz shock state with delta < 1")
    delta1 = brentq(residual, delta0, hi, xtol=1e-16, rtol=4 * np.finfo(float).eps, maxiter=500)
    rho1 = rho_c / (1.0 - delta1)
    p1 = _pressure(k, rho_c, rho1)
    return rho1, p1, rho1 * v / (rho1 - rho0)


def continuum_piston_shock_speed(k: float, rho_c: float, rho0: float, v: float) -> float:
    """Lab-frame shock speed ``s = rho1 v / (rho1 - rho0)``.

    See :func:`continuum_piston_shock_state`.
    """
    return continuum_piston_shock_state(k, rho_c, rho0, v)[2]


# --------------------------------------------------------------------------- helpers


def _linear_slope(t: np.ndarray, y: np.ndarray) -> float:
    return float(np.polyfit(t, y, 1)[0])


def _plan(t_total: float, dt_max: float, n_frames: int) -> tuple[float, int]:
    """``(dt, save_every)`` with ``n_frames * save_every * dt = t_total`` and ``dt <= dt_max``.

    ``save_every`` is rounded up to a power of two, so that runs of similar
    length share one compiled loop.
    """
    need = t_total / (n_frames * dt_max)
    save_every = 1 << max(0, math.ceil(math.log2(max(need, 1.0))))
    return t_total / (n_frames * save_every), save_every


# --------------------------------------------------------------------------- sound speed


@dataclass(frozen=True)
class WaveSpeedMeasurement:
    """Measured pulse speed and the long-wave formula ``chain_sound_speed``."""

    speed: float
    predicted: float
    times: np.ndarray
    centroids: np.ndarray  # reference-configuration position of the pulse centroid [m]

    @property
    def relative_error(self) -> float:
        return self.speed / self.predicted - 1.0


def chain_wave_speed(
    chain: HertzChain,
    F0: float,
    n_beads: int = 400,
    pulse_width: float = 25.0,
    amplitude: float = 1e-3,
    travel: float = 150.0,
    n_frames: int = 30,
    dt_fraction: float = 0.05,
) -> WaveSpeedMeasurement:
    """Long-wave sound speed of a ring precompressed by ``F0`` [N], measured.

    A right-going simple wave is put on the ring: the extra overlap of contact
    ``i`` is ``amplitude * s0 * exp(-(i + 1/2 - i0)^2 / (2 w^2))`` (``w =
    pulse_width`` beads, ``i0 = n_beads/4``, ``s0`` the static overlap) and the
    bead velocities are ``u = c0 * strain`` (in phase), so that the pulse runs
    one way.  The ring's period is shortened by the total extra overlap so that
    all contacts away from the pulse carry exactly ``F0``.  The centroid of the
    extra overlap, in a window of +-4 w around its peak, is tracked over
    ``n_frames`` frames while the pulse travels ``travel`` beads; the speed is
    the least-squares slope (reference-configuration distance ``index * L0``).
    """
    if F0 <= 0.0:
        raise ValueError("the long-wave sound speed needs F0 > 0")
    L0 = chain.spacing(F0)
    s0 = chain.D - L0
    c0 = chain_sound_speed(chain.K, chain.m, chain.D, F0)
    i0 = n_beads / 4.0
    if i0 + travel + 4.0 * pulse_width > n_beads:
        raise ValueError("ring too short for this pulse and travel")
    j = np.arange(n_beads) + 0.5  # contact (i, i+1) sits at i + 1/2
    extra = amplitude * s0 * np.exp(-((j - i0) ** 2) / (2.0 * pulse_width**2))
    dx = L0 - extra
    x0 = np.concatenate([[0.0], np.cumsum(dx[:-1])])
    period = float(np.sum(dx))
    strain_at_bead = 0.5 * (extra + np.roll(extra, 1)) / L0
    v0 = c0 * strain_at_bead

    dt_max = stable_time_step(chain, s0 * (1.0 + amplitude), dt_fraction)
    dt, save_every = _plan(travel * L0 / c0, dt_max, n_frames)
    res = simulate(chain, x0, v0, dt, n_frames * save_every, save_every, Boundary.periodic(period))

    e = chain.D - res.spacings() - s0  # extra overlap per contact
    idx = np.arange(n_beads) + 0.5
    half = int(math.ceil(4.0 * pulse_width))
    cent = np.empty(res.times.size)
    for n, row in enumerate(e):
        k = int(np.argmax(row))
        sl = slice(max(k - half, 0), min(k + half + 1, n_beads))
        w = row[sl]
        cent[n] = np.sum(w * idx[sl]) / np.sum(w)
    cent = cent * L0
    return WaveSpeedMeasurement(_linear_slope(res.times, cent), c0, res.times, cent)


# --------------------------------------------------------------------------- piston shock


@dataclass(frozen=True)
class ShockMeasurement:
    """A piston at ``piston_velocity`` driven into a chain held at ``F0``.

    Speeds are lab-frame (the upstream chain is at rest), from least-squares
    fits over the last two thirds of the run.

    * ``mean_front_speed``: the contact index where the overlap, smoothed by a
      moving average over ``smoothing`` contacts, last exceeds the halfway
      value ``(s0 + s_down)/2``; ``s_down`` is the measured mean overlap next to
      the piston (the first quarter of the compressed zone).
    * ``momentum_front_speed``: the equivalent sharp front ``n(t) = P(t)/(m v)``
      (beads the chain's momentum would set moving at the piston speed); by the
      momentum balance it is ``L0 (<F_piston> - F0)/(m v)``, which equals the
      Rankine-Hugoniot speed exactly when the mean piston force equals the
      continuum downstream force.
    * ``leading_front_speed``: the last contact whose force exceeds
      ``F0 + (F_down - F0)/2`` (the leading, solitary-wave-like edge).
    * ``continuum_speed``, ``continuum_force``: Rankine-Hugoniot shock speed and
      downstream contact force of the barotropic Hertz Euler equations for the
      same piston (:func:`continuum_piston_shock_state`).
    * ``leading_peak_force``: largest contact force in the last frame, and
      ``nesterenko_speed`` the solitary-wave speed of that amplitude on ``F0``.
    """

    F0: float
    piston_velocity: float
    mean_front_speed: float
    momentum_front_speed: float
    leading_front_speed: float
    continuum_speed: float
    continuum_force: float
    downstream_force: float
    piston_force: float
    leading_peak_force: float
    nesterenko_speed: float
    times: np.ndarray
    mean_front: np.ndarray  # reference positions [m] (index * L0) of the fronts
    momentum_front: np.ndarray
    leading_front: np.ndarray


def chain_shock_speed(
    chain: HertzChain,
    F0: float,
    piston_velocity: float,
    n_beads: int = 600,
    n_frames: int = 60,
    smoothing: int = 20,
    travel_fraction: float = 0.75,
    dt_fraction: float = 0.05,
) -> ShockMeasurement:
    """Push a chain precompressed by ``F0 >= 0`` with a piston; measure the fronts.

    ``n_beads`` beads at the static spacing ``L0 = D - (F0/K)^(2/3)`` between a
    left piston ghost bead (centre ``-L0 + v t``) and a fixed right ghost-bead
    wall at ``n_beads L0``, both holding ``F0``.  The run lasts until a front
    at the Nesterenko speed of an amplitude ``F0 + 3 (F1 - F0)`` (``F1`` the
    continuum downstream force; the leading solitary waves of a dispersive
    shock reach about twice the jump) has crossed ``travel_fraction`` of the
    chain.  See :class:`ShockMeasurement` for the definitions.  The continuum
    state uses ``rho_c = 1`` (the speed does not depend on ``rho_c``: in terms
    of ``delta``, ``v^2 = (5/2) k (delta1^(3/2) - delta0^(3/2))(delta1 - delta0)``).
    """
    if F0 < 0.0 or not piston_velocity > 0.0:
        raise ValueError("need F0 >= 0 and a positive (compressive) piston velocity")
    v = float(piston_velocity)
    L0 = chain.spacing(F0)
    s0 = chain.D - L0
    k = chain.continuum_k
    rho_c = 1.0
    rho0 = rho_c / (1.0 - s0 / chain.D)
    rho1, _, s_rh = continuum_piston_shock_state(k, rho_c, rho0, v)
    s1 = chain.D * (1.0 - rho_c / rho1)
    F1 = float(chain.force(s1))
    F_lead = F0 + 3.0 * (F1 - F0)
    v_lead = nesterenko_solitary_speed_chain(chain, F_lead, F0)
    t_total = travel_fraction * n_beads * L0 / max(v_lead, s_rh)
    dt_max = stable_time_step(chain, float(chain.overlap(F_lead)), dt_fraction)
    dt, save_every = _plan(t_total, dt_max, n_frames)

    x0 = np.arange(n_beads) * L0
    boundary = Boundary.piston(-L0, v, n_beads * L0)
    res = simulate(chain, x0, np.zeros_like(x0), dt, n_frames * save_every, save_every, boundary)

    overlap = chain.D - res.spacings()  # (n_t, n_beads - 1)
    n_contacts = overlap.shape[1]
    mom = np.sum(res.velocities, axis=1) / v  # beads set moving at v
    kernel = np.ones(smoothing) / smoothing
    mean_front = np.zeros(res.times.size)
    lead_front = np.zeros(res.times.size)
    s_down = np.full(res.times.size, np.nan)
    F_down = np.full(res.times.size, np.nan)
    for n in range(1, res.times.size):
        zone = max(2, int(mom[n] / 4.0))
        s_down[n] = np.mean(overlap[n, :zone])
        F_down[n] = np.mean(res.forces[n, :zone])
        smooth = np.convolve(overlap[n], kernel, mode="same")
        above = np.nonzero(smooth > 0.5 * (s0 + s_down[n]))[0]
        mean_front[n] = above.max() + 0.5 if above.size else 0.0
        above = np.nonzero(res.forces[n] > F0 + 0.5 * (F_down[n] - F0))[0]
        lead_front[n] = above.max() + 0.5 if above.size else 0.0
    if lead_front[-1] > n_contacts - smoothing:
        raise RuntimeError("the front reached the right wall: lower travel_fraction")
    fit = slice(res.times.size // 3, None)
    t = res.times[fit]
    late = slice(res.times.size // 2, None)
    Fm = float(res.forces[-1].max())
    return ShockMeasurement(
        F0=float(F0),
        piston_velocity=v,
        mean_front_speed=L0 * _linear_slope(t, mean_front[fit]),
        momentum_front_speed=L0 * _linear_slope(t, mom[fit]),
        leading_front_speed=L0 * _linear_slope(t, lead_front[fit]),
        continuum_speed=s_rh,
        continuum_force=F1,
        downstream_force=float(np.mean(F_down[late])),
        piston_force=float(np.mean(res.wall_forces[late, 0])),
        leading_peak_force=Fm,
        nesterenko_speed=nesterenko_solitary_speed_chain(chain, Fm, F0),
        times=res.times,
        mean_front=L0 * mean_front,
        momentum_front=L0 * mom,
        leading_front=L0 * lead_front,
    )


# --------------------------------------------------------------------------- solitary wave


@dataclass(frozen=True)
class SolitaryWaveMeasurement:
    """Solitary wave of a sonic-vacuum chain (``F0 = 0``) started by one kicked bead.

    ``speed`` from the arrival times of the force peak at the contacts in
    ``contacts`` (least squares, spacing ``D``); ``peak_force`` the mean of the
    peak contact forces there (the fully formed wave); ``nesterenko_speed`` =
    ``sqrt(8/15) c0(peak_force)``.
    """

    speed: float
    peak_force: float
    nesterenko_speed: float
    contacts: np.ndarray
    peak_times: np.ndarray
    peak_forces: np.ndarray

    @property
    def relative_error(self) -> float:
        return self.speed / self.nesterenko_speed - 1.0


def chain_solitary_wave(
    chain: HertzChain,
    kick_velocity: float,
    n_beads: int = 160,
    first_contact: int = 40,
    last_contact: int = 130,
    dt_fraction: float = 0.05,
) -> SolitaryWaveMeasurement:
    """Kick bead 0 of a chain of touching beads (spacing ``D``, free ends) and measure.

    The arrival time of the wave at a contact is the time of its force peak,
    refined by a parabola through the three saved values around the maximum
    (the state is saved every step).
    """
    if not 0 < first_contact < last_contact < n_beads - 1:
        raise ValueError("need 0 < first_contact < last_contact < n_beads - 1")
    v = float(kick_velocity)
    # largest overlap: the first two-bead collision, (1/2)(m/2) v^2 = (2/5) K s^(5/2)
    s_max = (5.0 * chain.m * v * v / (8.0 * chain.K)) ** 0.4
    Fm_guess = float(chain.force(s_max))
    v_guess = nesterenko_solitary_speed_chain(chain, 0.5 * Fm_guess, 0.0)
    t_total = (last_contact + 10) * chain.D / v_guess
    dt_max = stable_time_step(chain, s_max, dt_fraction)
    n_steps = int(math.ceil(t_total / dt_max))
    n_steps = 256 * int(math.ceil(n_steps / 256))  # few distinct shapes -> few compiles
    dt = t_total / n_steps
    x0 = np.arange(n_beads) * chain.D
    v0 = np.zeros(n_beads)
    v0[0] = v
    res = simulate(chain, x0, v0, dt, n_steps, 1, Boundary.free())
    contacts = np.arange(first_contact, last_contact + 1)
    F = res.forces[:, contacts]
    j = np.argmax(F, axis=0)
    if np.any(j == 0) or np.any(j == F.shape[0] - 1):
        raise RuntimeError("the wave did not pass all measuring contacts")
    cols = np.arange(contacts.size)
    fm, f0, fp = F[j - 1, cols], F[j, cols], F[j + 1, cols]
    denom = fm - 2.0 * f0 + fp
    shift = 0.5 * (fm - fp) / denom
    peak_t = res.times[j] + shift * dt
    peak_F = f0 - 0.25 * (fm - fp) * shift
    speed = chain.D / _linear_slope(contacts.astype(float), peak_t)
    Fm = float(np.mean(peak_F))
    return SolitaryWaveMeasurement(
        speed=speed,
        peak_force=Fm,
        nesterenko_speed=nesterenko_solitary_speed_chain(chain, Fm, 0.0),
        contacts=contacts,
        peak_times=peak_t,
        peak_forces=peak_F,
    )
