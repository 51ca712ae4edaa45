"""Boundary conditions per face, filling ghost cells of primitive variables.

Registered by the names used in case files (PyClaw style):

* ``transmissive``: zero-gradient extrapolation (ghosts copy the edge cell);
* ``periodic``: ghosts from the opposite face;
* ``wall``: reflective, free-slip: ghosts mirror the interior (``eq.mirror``
  where the equations have one, so the distortion of the hyperelastic model
  mirrors too), normal velocity reversed, tangential velocity kept;
* ``noslip``: a wall at rest that also holds the grains: the mirror image with
  *every* velocity component reversed, so the face velocity is zero (normal
  and tangential), and the distortion of the hyperelastic model *copied*, not
  mirrored (below);
* ``friction``: a Coulomb frictional wall of coefficient ``mu`` (below);
* ``velocity``: a piston: mirrored state with normal velocity ``2 u_b - u``,
  so the face moves at ``u_b(t)``;
* ``pressure``: imposed normal stress: ghost density with ``p(rho_b) =
  p_b(t)``, velocity from the outgoing Riemann invariant ``u -+ w(rho)``, exact
  for a rarefaction (Toro 2009 sec. 6.3).  With a distortion (the granular
  model) the ghost keeps the edge cell's ``A`` and its density makes its
  *normal stress* ``p_b`` (:func:`_sheared_pressure_ghost`).  Under gravity the
  invariant is taken at the edge density extrapolated to the face along its
  hydrostatic equilibrium, and unloaded face cells get a vacuum ghost
  (``numerics.vacuum_fraction``, like a free surface inside the grid): a layer
  at rest under a traction-free face stays at rest (docs/ballast.md);
* ``sleepers``: a pressure face loaded by a train through ``number`` sleepers
  (below).

Loaded faces limited to a region: a ``velocity`` or ``pressure`` face carries a
per-face-cell ``weight`` in [0, 1], the fraction of the face cell inside the
case file's ``region`` (computed by ``assemble.build_faces`` from the grid);
the imposed value is ``weight * signal(t)``: zero velocity (a wall) or zero
pressure (a traction-free surface) outside the region, a cut cell carries its
covered fraction.  Without a region the weight is the scalar 1.

Coulomb friction (``friction``).  The normal direction is a wall (mirror
image).  Tangentially the wall lets the grains slide with the traction

    tau = mu sigma_n,   sigma_n = max(0, -sigma_nn),

``sigma_nn`` the normal stress of the edge cell (``-p`` for the compaction
Euler equations), and holds them when less is needed.  Ghosts only set states,
so the traction is imposed through the numerical flux: the ghost's shear
stress is the mirror image of the interior's, so the central part of the
Rusanov flux (or HLL, which equals Rusanov at a mirrored face) carries no
shear traction, and a jump ``J`` of the tangential velocity between the two
face states gives the dissipative traction ``s rho J / 2`` (plus ``rho u_n
u_t J/(2 u_t)``, which vanishes with ``u_n`` at the wall).  The ghost is set
so that the face jump is

    J = 2 beta u_t,   beta = min(1, mu sigma_n / (s rho |u_t|)),

``s`` the Rusanov speed ``eq.max_speed`` of the edge cell along the normal,
``rho``, ``u_t`` its density and tangential velocity: the traction is then
``mu sigma_n`` while sliding (``beta < 1``), and ``beta = 1`` (the no-slip
jump ``2 u_t``) when holding the grains needs less.  With first-order
reconstruction the ghost is ``u_t^g = (1 - 2 beta) u_t``.  With MUSCL-Hancock
the limited slope of the edge cell would eat part of a small jump (with
minmod, half of it as soon as the velocity grows away from the wall: a layer
then slides with half the friction); the ghosts are therefore the mirror
image shifted by ``x``, ``u_t^g,k = u_t,k - x``, with ``x`` the cell-average
jump whose limited reconstruction leaves ``J`` at the face: ``x - lim(x,
|d|)/2 = J`` (``d`` the difference between the edge cell and the next one),
solved in closed form for minmod, van Leer and MC (bisection for other
limiters); the shifted mirror makes the two face states differ by exactly
``J`` whatever the sign of ``d``.  Approximations: ``beta`` and ``s`` use the
edge cell, not the face states (``s`` in the flux is the larger of the two
face states' speeds; equal for states at rest normally), and the Hancock
predictor moves both face states by nearly, not exactly, the same amount.
Measured: the flux traction is ``mu sigma_n`` to 1e-9 at the reconstructed
faces, and a sliding layer decelerates at 0.975 ``mu g`` (0.97: the weight
the edge cell carries) for minmod, van Leer and MC (``tests/test_boundaries.py``).
``mu = 0`` is the free-slip ``wall`` exactly (``beta = 0``, ``x = 0``); where
``|u_t| = 0``, ``beta = 1`` (0 if also ``mu sigma_n = 0``: the same ghost).

Static friction (the granular model, ``Friction.static``): where the wall can
hold the grains, with the shear stress of the edge cell and the no-slip jump's
traction together within the limit, ``|sigma_nt| + s rho |u_t| <= mu
sigma_n``, the face is ``noslip``: the ghost copies the distortion, so the
central flux carries ``sigma_nt`` and a layer on a slope is held elastically.
Elsewhere the distortion is mirrored and the traction is ``mu sigma_n`` while
sliding, as above.

Sleepers (``sleepers``): sleeper ``n = 0 .. number-1`` covers ``first + n
spacing -+ width/2`` along the track axis (and ``extent`` along the third axis
in 3D, by default the whole face) and carries ``p_b(t - n spacing/speed)``,
``p_b`` the signal of the first sleeper: a train at ``speed`` passing the
sleepers one after the other.  Stored per face cell as a ``weight`` (covered
fraction) and a ``delay``; a cell cut by two sleepers (a gap narrower than a
cell) takes the sum of their fractions and the delay of the one covering more
of it.  Outside the sleepers the face is traction-free (pressure 0); ghosts
as for ``pressure`` with the per-cell pressure.

Ghosts are filled axis by axis, so corners are consistent in 2D/3D; per-cell
arrays are extended into the ghost layers of the axes filled before (edge
values).  ``kind`` is the registered name; ``numerics.well_balanced.MIRRORING``
lists the faces whose ghosts mirror the interior (mirrored gravity there).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from ..grid import GHOSTS
from ..materials import thermo
from ..pytree import pytree_dataclass, static
from .signals import Signal
from ..registry import registrar

BOUNDARIES: dict = {}
register_boundary = registrar(BOUNDARIES, attribute="kind")


def _take(w, axis, start, stop):
    return jax.lax.slice_in_dim(w, start, stop, axis=axis + 1)


def _edge(w, axis, side, ng):
    """The ``ng`` interior layers next to the face, ordered outward-mirrored."""
    n = w.shape[axis + 1]
    if side == 0:
        return jnp.flip(_take(w, axis, 0, ng), axis=axis + 1)
    return jnp.flip(_take(w, axis, n - ng, n), axis=axis + 1)


def _replicate(w, axis, side, ng):
    n = w.shape[axis + 1]
    layer = _take(w, axis, 0, 1) if side == 0 else _take(w, axis, n - 1, n)
    return jnp.concatenate([layer] * ng, axis=axis + 1)


@register_boundary("transmissive")
@pytree_dataclass
class Transmissive:
    """Zero-gradient outflow: ghosts copy the edge cell."""

    def ghosts(self, eq, w, axis, side, t, ng):
        return _replicate(w, axis, side, ng)


@register_boundary("periodic")
@pytree_dataclass
class Periodic:
    """Periodic: ghosts come from the opposite face (both faces must be periodic)."""

    def ghosts(self, eq, w, axis, side, t, ng):
        n = w.shape[axis + 1]
        return _take(w, axis, n - ng, n) if side == 0 else _take(w, axis, 0, ng)


def _fit(x, shape, axis):
    """A per-face-cell array (size 1 along ``axis``) extended to the transverse ``shape`` of the
    ghost block: axes already padded (filled before ``axis``) get their ghost layers by edge values."""
    x = jnp.asarray(x)
    if x.ndim == 0:
        return x
    pads = [(0, 0) if b == axis or n == s else ((s - n) // 2, (s - n) // 2)
            for b, (n, s) in enumerate(zip(x.shape, shape))]
    return jnp.pad(x, pads, mode="edge") if any(p != (0, 0) for p in pads) else x


def _mirror(eq, g, axis):
    """Mirror image of the states ``g`` across a plane normal to ``axis`` (normal velocity reversed)."""
    if hasattr(eq, "mirror"):  # tensor state (hyperelastic: the distortion A) mirrors too
        return eq.mirror(g, axis)
    return g.at[1 + axis].set(-g[1 + axis])


@register_boundary("velocity")
@pytree_dataclass
class ImposedVelocity:
    """Face moving with normal velocity ``weight * u_b(t)`` [m/s] (a piston); 0 is a wall."""

    velocity: Signal = Signal()
    #: fraction of each face cell inside the loaded region (scalar 1: the whole face)
    weight: object = 1.0

    def ghosts(self, eq, w, axis, side, t, ng):
        g = _edge(w, axis, side, ng)
        ub = _fit(self.weight, g.shape[1:], axis) * self.velocity(t)
        return _mirror(eq, g, axis).at[1 + axis].add(2.0 * ub)


@register_boundary("wall")
@pytree_dataclass
class Wall(ImposedVelocity):
    """Reflective wall at rest (a piston with zero velocity): free slip."""


@register_boundary("noslip")
@pytree_dataclass
class NoSlip:
    """Wall at rest holding the grains: the edge cells reflected with every velocity component
    reversed (the odd extension of the velocity through the wall) and the distortion copied.

    Grains stuck to the wall have an odd displacement through it, so the strain components
    ``dd_i/dx_axis`` are even: ``A_ij`` with ``j = axis``, the shear strain across the wall
    included, is copied (for the in-plane ``A_ij``, ``j != axis``, the same holds for states
    uniform along the wall, the case that matters).  The ghost then has the interior's shear
    stress, and the central part of the numerical flux carries it: the wall holds a static shear
    load.  The mirror image (``A_xy -> -A_xy``, a free-slip symmetry plane) would carry none;
    only Rusanov's dissipation ``s rho u_t`` would resist, and a layer on a slope would creep at
    ``u_t ~ 2 tau / (s rho)``: measured 0.078 m/s at 10 degrees (docs/piles.md)."""

    def ghosts(self, eq, w, axis, side, t, ng):
        g = _edge(w, axis, side, ng)
        d = eq.dim
        return g.at[1 : 1 + d].set(-g[1 : 1 + d])


def _minmod_inverse(J, D):
    # x - min(x, D)/2 = J:  x = 2J while 2J <= D, else J + D/2
    return jnp.where(2.0 * J <= D, 2.0 * J, J + 0.5 * D)


def _vanleer_inverse(J, D):
    # x - xD/(x + D) = x^2/(x + D) = J
    return 0.5 * (J + jnp.sqrt(J * J + 4.0 * J * D))


def _mc_inverse(J, D):
    # x - min(2x, 2D, (x + D)/2)/2 = J: 0 for x <= D/3, (3x - D)/4 up to x = 3D, then x - D
    return jnp.where(J > 0.0, jnp.where(J <= 2.0 * D, (4.0 * J + D) / 3.0, J + D), 0.0)


#: per limiter (numerics.reconstruction): the cell-average jump x >= 0 whose limited face jump is J >= 0,
#: next to an interior difference D >= 0
_INVERSE_JUMP = {"minmod": _minmod_inverse, "vanleer": _vanleer_inverse, "mc": _mc_inverse}


@register_boundary("friction")
@pytree_dataclass
class Friction:
    """Coulomb frictional wall: the face jump of the tangential velocity is ``2 beta u_t`` with
    ``beta = min(1, mu sigma_n / (s rho |u_t|))`` (module docstring): the shear traction is
    ``mu sigma_n`` while sliding, no-slip below it."""

    #: friction coefficient mu [-]
    coefficient: float = 0.0
    #: the scheme's reconstruction and limiter: the ghost is chosen so that the *reconstructed* face jump is right
    reconstruction: str = static("muscl-hancock")
    limiter: str = static("minmod")

    def _loads(self, eq, edge, axis):
        """``(sigma, sigma_n, needed)`` of the edge cells (primitive ``edge``, one layer along ``axis``):
        the stress (None without a distortion), the normal compression and the traction of the no-slip
        jump ``2 u_t`` (``beta = 1``), ``s rho |u_t|``."""
        d = eq.dim
        q = eq.to_conserved(edge)
        sig = eq.stress(q) if hasattr(eq, "stress") else None
        sigma_nn = sig[axis][axis] if sig is not None else -eq.pressure(q)
        ut = jnp.sqrt(sum(edge[1 + b] * edge[1 + b] for b in range(d) if b != axis))
        return sig, jnp.maximum(-sigma_nn, 0.0), eq.max_speed(q, axis) * edge[0] * ut

    def _beta(self, sigma_n, needed):
        tiny = jnp.finfo(needed.dtype).tiny
        return jnp.minimum(1.0, self.coefficient * sigma_n / jnp.maximum(needed, tiny))

    def slip(self, eq, edge, axis):
        """``beta`` of the edge cells (primitive ``edge``, one layer along ``axis``)."""
        _, sigma_n, needed = self._loads(eq, edge, axis)
        return self._beta(sigma_n, needed)

    def static(self, eq, edge, axis):
        """``(stick, beta)`` of the edge cells of a granular material.  ``stick`` where the grains can be
        held, the wall's shear stress and the no-slip velocity jump together within the Coulomb limit,
        ``|sigma_nt| + s rho |u_t| <= mu sigma_n``: the ghosts then copy the distortion (as ``noslip``),
        the central flux carries ``sigma_nt`` and ``beta = 1``.  Elsewhere the grains slide: the
        mirrored distortion (no shear in the central flux) and ``beta`` of :meth:`slip`."""
        sig, sigma_n, needed = self._loads(eq, edge, axis)
        tau = jnp.sqrt(sum(sig[axis][b] * sig[axis][b] for b in range(eq.dim) if b != axis))
        stick = tau + needed <= self.coefficient * sigma_n
        return stick, jnp.where(stick, 1.0, self._beta(sigma_n, needed))

    def average_jump(self, jump, d):
        """The jump ``x`` of cell averages (edge minus ghost) whose limited reconstruction leaves the
        face jump ``jump``: ``x - lim(x, |d|)/2 = |jump|`` (sign of ``jump``), ``d`` the interior difference
        next to the edge cell; ghosts ``u_k - x`` make this hold whatever the sign of ``d``."""
        if self.reconstruction == "godunov":
            return jump
        target, slope = jnp.abs(jump), jnp.abs(d)
        if self.limiter in _INVERSE_JUMP:
            x = _INVERSE_JUMP[self.limiter](target, slope)
        else:  # another limiter: bisection, face_jump(J) <= J <= face_jump(J + |d|), face_jump monotone
            from .reconstruction import LIMITERS

            lim = LIMITERS[self.limiter]
            lo, hi = target, target + slope
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                good = mid - 0.5 * lim(mid, slope) >= target
                lo, hi = jnp.where(good, lo, mid), jnp.where(good, mid, hi)
            x = jnp.where(target - 0.5 * lim(target, slope) >= target, target, hi)
        return jnp.sign(jump) * x

    def ghosts(self, eq, w, axis, side, t, ng):
        g = _edge(w, axis, side, ng)
        out = _mirror(eq, g, axis)
        tangential = [b for b in range(eq.dim) if b != axis]
        if not tangential:
            return out
        n = w.shape[axis + 1]
        edge = _replicate(w, axis, side, 1)
        inner = _take(w, axis, 1, 2) if side == 0 else _take(w, axis, n - 2, n - 1)
        if hasattr(eq, "a_index"):  # static friction: the distortion (shear stress) below the Coulomb limit
            stick, beta = self.static(eq, edge, axis)
            held = jnp.broadcast_to(stick, g.shape[1:])[None]
            out = jnp.where(held, g.at[1 + axis].set(-g[1 + axis]), out)
        else:
            beta = self.slip(eq, edge, axis)
        for b in tangential:
            x = self.average_jump(2.0 * beta * edge[1 + b], inner[1 + b] - edge[1 + b])
            out = out.at[1 + b].set(g[1 + b] - x)
        return out


@register_boundary("pressure")
@pytree_dataclass
class ImposedPressure:
    """Face loaded by the normal pressure ``weight * p_b(t)`` [Pa] (a load pulse)."""

    pressure: Signal = Signal()
    #: fraction of each face cell inside the loaded region (scalar 1: the whole face)
    weight: object = 1.0
    #: cell size along the face normal [m] (set by ``assemble``; 0: no hydrostatic extrapolation)
    dx: float = static(0.0)
    #: volume fraction of the ghost of an unloaded face cell (``numerics.vacuum_fraction``, set by
    #: ``assemble``); 0: the edge density capped at the contact threshold
    vacuum: float = static(0.0)

    def load(self, t):
        """The imposed pressure per face cell (or a scalar)."""
        return self.weight * self.pressure(t)

    def face_density(self, eq, rho, axis, side):
        """The edge cells' density extrapolated to the face along their hydrostatic equilibrium
        (``numerics.well_balanced``: ``h_face = h -+ g_a dx/2``) where gravity acts along the normal
        and the grains are in contact; else ``rho``.  At rest under gravity the outgoing Riemann
        invariant is that of the face state (``p = 0`` at a free surface), so the ghost is at rest."""
        mat = eq.material
        if not hasattr(mat, "enthalpy") or not eq.gravity_on or not self.dx:
            return rho
        h = mat.enthalpy(rho)
        half = 0.5 * self.dx * eq.gravity[axis] * (1.0 if side == 1 else -1.0)
        return jnp.where(h > 0.0, mat.density_from_enthalpy(jnp.maximum(h + half, 0.0)), rho)

    def ghosts(self, eq, w, axis, side, t, ng):
        g = _replicate(w, axis, side, ng)
        pb = _fit(self.load(t), g.shape[1:], axis)
        rho_i, un_i = g[0], g[1 + axis]
        # Outgoing invariant: across the wave entering through the lower face
        # u - w is constant (u + w at the upper face).
        sign = 1.0 if side == 0 else -1.0
        if eq.full:  # acoustic impedance; primitive w[-1] is the thermal pressure
            rho_b = rho_i
            pc = thermo.cold_pressure(eq.material, rho_i)
            p_i = g[eq.dim + 1] + pc
            z = rho_i * eq.sound_speed(eq.to_conserved(g)) + 1e-300
            un_b = un_i + sign * (pb - p_i) / z
            g = g.at[eq.dim + 1].set(jnp.maximum(pb - pc, 0.0))
        else:
            pb = jnp.broadcast_to(pb, rho_i.shape)
            rho_f = self.face_density(eq, rho_i, axis, side)
            if hasattr(eq, "stress_from"):  # a distortion: the normal *stress* of the ghost is p_b
                rho_b, un_b = _sheared_pressure_ghost(eq, g, axis, pb, rho_f, sign)
            else:
                rho_b = eq.material.density_from_cold_pressure(pb, rho_f)
                un_b = un_i + sign * eq.material.riemann_invariant_increment(rho_f, rho_b)
            if self.vacuum:  # unloaded: vacuum above, like a free surface inside the grid (at rest, balanced)
                rho_b = jnp.where(pb > 0.0, rho_b, self.vacuum * eq.material.grain_density)
        g = g.at[0].set(rho_b).at[1 + axis].set(un_b)
        # the ghost's grains: no plastic dilation (its stress was found so), and at rest
        for c in getattr(eq, "carried", ()):
            g = g.at[c].set(rho_b)
        return g


#: overlap at which :func:`_sheared_pressure_ghost` samples the normal stress of a distortion
_DELTA_REF = 1.0e-3


def _sheared_pressure_ghost(eq, g, axis, pb, rho_f, sign):
    """Ghost density and normal velocity of a pressure face for equations with a distortion ``A``
    (hyperelastic, granular material).  The ghost keeps the edge cell's ``A``; its density is the one at
    which the normal stress ``-sigma_nn(rho, A)`` equals ``p_b``.  For the granular energy
    ``k delta^(5/2)`` with the shear-dependent threshold ``alpha_c(A)``, at fixed ``A``,

        -sigma_nn = C(A) delta^(3/2) + s_0(A),   delta = 1 - rho_s alpha_c(A) / rho,

    (``s_0``: the classical shear term's normal stress at ``delta = 0``, exact for ``shear_modulus = 0``;
    with it the dependence of that term on ``rho`` is neglected), so ``C`` and ``s_0`` follow from two
    stress evaluations and ``delta_b = ((p_b - s_0)/C)^(2/3)``.  Without shear ``C = (5/2) k rho_c`` and
    this is the Hertz ghost.  The zero-shear ghost (``density_from_cold_pressure``) would make the
    ghost's normal stress that of ``p_b`` *plus* the dilatancy of ``A``: measured on the ballast case,
    3.4 MPa against a 99 kPa load 4.5 ms into the pulse, growing until the run failed.  The normal velocity follows
    the outgoing Riemann invariant of the Hertz law with ``k' = C/((5/2) rho_s alpha_c(A))``."""
    from ..materials.granular import shear_strain_squared

    mat = eq.material
    A = eq.distortion(g)
    ac = mat.threshold(shear_strain_squared(A)) if hasattr(mat, "threshold") else mat.critical_volume_fraction
    rc = mat.grain_density * ac

    def snn(rho):
        return -eq.stress_from(rho, A)[0][axis][axis]

    s0 = snn(rc * (1.0 - 1e-12))  # out of contact: only the classical shear term
    C = (snn(rc / (1.0 - _DELTA_REF)) - s0) / _DELTA_REF ** 1.5
    ok = (pb > s0) & (C > 0.0)
    d = jnp.where(ok, (jnp.maximum(pb - s0, 0.0) / jnp.where(ok, C, 1.0)) ** (2.0 / 3.0), 0.0)
    d = jnp.minimum(d, 0.5)
    rho_b = jnp.where(ok & (pb > 0.0), rc / (1.0 - d), jnp.minimum(rho_f, rc))
    k_eff = jnp.maximum(C, 0.0) / (2.5 * rc)

    def invariant(rho):
        dd = jnp.maximum(1.0 - rc / rho, 0.0)
        return 0.4 * jnp.sqrt(15.0 * k_eff) * jnp.sqrt(dd) * dd ** 0.75

    return rho_b, g[1 + axis] + sign * (invariant(rho_b) - invariant(rho_f))


@register_boundary("sleepers")
@pytree_dataclass
class SleeperLoad(ImposedPressure):
    """Train load through sleepers: ``weight * p_b(t - delay)`` per face cell (module docstring);
    ``pressure`` is the signal of the first sleeper."""

    #: per face cell: arrival delay ``n spacing / speed`` of the sleeper over it [s]
    delay: object = 0.0

    def load(self, t):
        return self.weight * self.pressure(t - self.delay)


def pad(eq, faces, w, t, ng=GHOSTS):
    """Add ``ng`` ghost layers on every face; ``faces[axis] = (lower, upper)``."""
    for axis, (lo, hi) in enumerate(faces):
        w = jnp.concatenate(
            [lo.ghosts(eq, w, axis, 0, t, ng), w, hi.ghosts(eq, w, axis, 1, t, ng)], axis=axis + 1
        )
    return w
