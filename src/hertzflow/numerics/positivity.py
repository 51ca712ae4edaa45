"""Positivity (admissibility) limiting for MUSCL-Hancock: ``numerics.positivity = true``.

Near vacuum (a strong rarefaction, grains falling away from a wall) the
second-order face values, and above all the Hancock-evolved ones, can have
negative density or thermal energy: the flux is then evaluated at a state with
no sound speed and the update leaves the admissible set (the run stops with
``NonPhysicalError``).  With the option on, the MUSCL-Hancock step of
``numerics.step`` gets the following (with it off nothing changes, bit for bit;
``reconstruction = "godunov"`` is not affected):

1. **Scaling of the reconstruction** (Zhang & Shu, J. Comput. Phys. 229,
   3091-3120 and 8918-8934, 2010).  Per cell and axis the face values are
   ``w -+ h``; in the primitive variables (rho, u, p_th) the density and the
   thermal pressure are linear, so the face pair averages to the cell mean
   exactly and the Zhang-Shu factor
   ``theta = min(1, (mean - eps)/(mean - min_face))``, ``eps = FLOOR mean``,
   scales their slopes towards the mean.  (With the TVD limiters the faces
   already lie between the neighbouring means: this only bites next to a cell
   below the floor.)

2. **Scaling of the Hancock-evolved face values.**  The predictor adds the
   same increment ``P = -dt/2 sum_a (F_a(w+h) - F_a(w-h))/dx_a + dt/2 S`` to
   every face of a cell, so the evolved faces spread around the half-step mean
   ``q_h = q(w) + P`` (their densities average to ``rho_h``).  Where ``q_h`` is
   admissible (``rho_h > FLOOR rho``, thermal energy ``>= -`` the round-off
   allowance of ``eq.admissible``) they are scaled towards it as Zhang & Shu
   do: first the density, ``theta_1 = min(1, (rho_h - eps)/(rho_h - min_faces
   rho))``, one factor per cell over all its faces; then, full-energy variant,
   the whole state vector with ``theta_2`` such that the thermal energy per
   volume ``g(q) = E - |m|^2/(2 rho) - rho e_c(rho)`` stays
   ``>= FLOOR g(q_h)``.  ``g`` is concave in the conserved variables (the
   kinetic part is convex, ``d^2(rho e_c)/d rho^2 = c_c^2/rho >= 0``), so the
   linear estimate ``t = (g_h - eps_g)/(g_h - g_face)`` is safe, the bound
   Zhang & Shu use for the pressure.  One departure: the faces of a cell
   whose density is scaled keep the velocity and thermal pressure of their
   *unpredicted* values.  Scaling the density alone leaves a momentum whose
   ratio to a density near ``eps`` is unbounded; measured: velocities of
   ~1e12 m/s in near-vacuum cells and a collapsed time step in the stiff
   falling-layer case of ``tests/test_positivity.py``.  Where ``q_h`` is not
   admissible the cell uses its cell mean on all its faces (first order).

3. **A posteriori check of the update** (in the spirit of MOOD, Clain, Diot
   and Loubere, J. Comput. Phys. 230, 2011, 4028-4050).  Steps 1-2 make the
   face states admissible, but MUSCL-Hancock is not the forward-Euler /
   SSP-RK setting of Zhang & Shu, whose proof needs the cell mean to be a
   convex combination of the face values in *conserved* variables: the
   predictor shifts that mean by ``P``, and the primitive reconstruction does
   not preserve the mean of momentum and energy.  So the new state is
   computed and checked (``eq.admissible``, finite, ``rho_new >= FLOOR rho``);
   every bad cell is recomputed with its cell mean on all its faces, a cell
   still bad also sends its neighbours to first order, and after
   ``MAX_SWEEPS`` sweeps the whole step is redone first order.  A first-order
   cell takes its gravity source after the fluxes, at ``q_f + dt S(q_f)/2``
   (exact for constant gravity): the total energy gains exactly the kinetic
   energy the momentum gains, so a cold cell is not pushed below its cold
   curve (at ``q^n`` it would lose ``rho |g dt|^2 / 2``).  Fluxes stay one per
   face (a ghost cell follows the cell it copies, across the domain when
   periodic): mass, momentum and energy stay conserved to round-off.

4. **Vacuum and round-off.**  Two failures no limiter prevents: a density that
   decays geometrically in an emptying cell (grains leaving a wall) until it
   underflows (``thermo`` returns a NaN sound speed below ~1e-154 kg/m3, and
   the time loop then takes one step to the next output time), and a density
   or thermal energy negative by round-off (a flux difference of dense
   neighbours; the kinetic and total energy of moving cold grains).  A cell
   that falls below ``VACUUM = 1e-100`` times the largest density, or below
   zero by less than ``ROUND = 1e-14`` of its densest neighbour, keeps a
   scaled copy of its old state (same velocity, same specific energies); a
   thermal energy within ``-+ROUND (|E| + rho |e_c|)`` of zero is set to
   ``+ROUND (|E| + rho |e_c|)``.  Either changes a total by at most some 50
   ulps of that one cell's values (and by ``1e-100 rho_max`` for the vacuum
   level).

What is guaranteed, and under which CFL condition (``lambda_a = dt/dx_a``;
``s_a`` the speeds the numerical flux uses at a cell's faces, i.e. of the face
states; ``time.cfl`` bounds ``sum_a lambda_a max(|u_a| + c)`` of the cell
*means*, so face speeds can exceed it):

* Density after steps 1-2, Rusanov or HLL, any dimension: with admissible
  evolved faces whose densities average to ``rho_h``, the mass fluxes give
  ``rho_new >= rho - 2 rho_h sum_a lambda_a s_a`` plus non-negative inflow
  terms, so ``sum_a lambda_a s_a <= rho / (2 rho_h)`` keeps it positive: the
  Zhang-Shu bound 1/2 (two-point face average, ``omega_1 = 1/2``), tighter in a
  cell the predictor compresses (``rho_h > rho``), looser in one it expands
  (``rho_h < rho``, the near-vacuum case).  The shipped examples run at
  ``time.cfl = 0.8``, outside this bound: there step 3 keeps the density
  positive.  The thermal energy has no such a priori bound (see 3).
* Step 3's last resort is the first-order Godunov step with the same flux:
  positive density under ``sum_a lambda_a s_a <= 1`` (so under
  ``time.cfl <= 1``, all faces being cell means), positive ideal-gas pressure
  under the same condition for Rusanov (Perthame & Shu, Numer. Math. 73, 1996,
  119-130) and for HLL with speeds that bound the exact ones (Einfeldt et al.,
  J. Comput. Phys. 92, 1991, 273-295).  For the Hertz Mie-Gruneisen law the
  admissible set is convex (above) but the Perthame-Shu lemma is not proven
  here.  So a step is admissible whenever its first-order step is; where that
  fails too (``time.cfl`` above 1; a step sized by the zero sound speed of
  loose grains that compacts them past alpha = 1, which ``eq.admissible`` also
  rejects) the run stops as before.
* Admissible is not accurate: loose grains of the paper's stiffness
  (E = 5e10 Pa) falling onto a floor finish with the option, mass conserved,
  but their first contact is compacted far past the physical overlap in one
  step sized by the pressureless state, and the kinetic energy ends 10 to
  1000 times the potential energy released (measured); soft grains
  (E = 1e7 Pa) settle correctly.

Measured (``tests/test_positivity.py``, CPU): ideal-gas double rarefactions
``u = -+5, -+10`` (vacuum forms) with the Sod example's numerics stop without
the option and finish with it (L1 density 1.6e-2 / 1.7e-2 on 200 cells; the -+5
case 6.3e-3 on 800); Toro's 123 problem, the simple wave (order 2.1) and the
Riemann example are unchanged (nothing is limited); a loose layer falling onto
a floor between walls stops in its first step without the option and settles
into a compacted layer with it, mass conserved to 1e-15.  Cost when nothing is
limited: 13.5 -> 10.3 M cell-updates/s (riemann_1d, barotropic) and 11.8 -> 7.9
(sod, full energy), 20 000 cells on 2 CPU cores.

``FLOOR = 1e-13`` (at least 16 machine epsilons in float32) is relative to each
cell's own density or thermal energy.  Written for ``CompactionEuler``.
"""
from __future__ import annotations


import jax
import jax.numpy as jnp

from ..materials import thermo

FLOOR = 1.0e-13
#: local first-order sweeps before the whole step is redone first order
MAX_SWEEPS = 4
#: vacuum level, relative to the largest density: a cell that would fall below it
#: (underflow, or a negative density of round-off size) keeps a scaled copy of its state
VACUUM = 1.0e-100
#: round-off size, relative: of the densest neighbour for a negative density, of
#: ``|E| + rho |e_c|`` for a negative thermal energy (about 50 ulps)
ROUND = 1.0e-14


def _floor(dtype):
    return max(FLOOR, 16.0 * float(jnp.finfo(dtype).eps))


def _thermal(eq, q):
    """Thermal energy per volume ``rho (e - e_c) = E - |m|^2/(2 rho) - rho e_c``."""
    rho = q[0]
    return rho * (eq._internal_energy(q) - thermo.cold_energy(eq.material, rho))


def _allowance(eq, q):
    """The round-off allowance of ``admissible`` (per volume)."""
    rho = q[0]
    e = eq._internal_energy(q)
    return 1.0e-9 * rho * (jnp.abs(thermo.cold_energy(eq.material, rho)) + jnp.abs(e))


# -- 1. the reconstruction --------------------------------------------------------
def scale_slopes(eq, wc, half):
    """Zhang-Shu scaling of one axis' primitive half-slopes ``half`` (faces ``wc -+ half``).

    Density and (full variant) thermal pressure: ``theta = min(1, (mean - eps) /
    (mean - min_face))`` with ``min_face = mean - |half|`` and ``eps = FLOOR mean``.
    """
    fl = _floor(wc.dtype)
    comps = [0] + ([eq.dim + 1] if eq.full else [])
    for k in comps:
        mean = jnp.maximum(wc[k], 0.0)
        h = jnp.abs(half[k])
        theta = jnp.where(h > (1.0 - fl) * mean, (1.0 - fl) * mean / jnp.where(h > 0, h, 1.0), 1.0)
        half = half.at[k].set(theta * half[k])
    return half


# -- 2. the Hancock-evolved face values ------------------------------------------
def _scale_evolved(eq, qc, qh, faces, unpredicted):
    """Evolved faces scaled towards the half-step mean ``qh``, and where ``qh`` is
    admissible; elsewhere the cell mean ``qc``.  ``unpredicted``: the same faces
    before the predictor (admissible)."""
    fl = _floor(qc.dtype)
    rho_h = qh[0]
    ok = (rho_h > fl * qc[0]) & jnp.all(jnp.isfinite(qh), axis=0)
    if eq.full:
        g_h = _thermal(eq, qh)
        tol = _allowance(eq, qh)
        ok = ok & (g_h >= -tol)
    # density (Zhang-Shu's first step), one theta per cell over all its faces
    eps = fl * rho_h
    rmin = faces[0][0]
    for f in faces[1:]:
        rmin = jnp.minimum(rmin, f[0])
    den = rho_h - rmin
    theta1 = jnp.where(rmin < eps, (rho_h - eps) / jnp.where(den > 0, den, 1.0), 1.0)
    theta1 = jnp.clip(theta1, 0.0, 1.0)
    scaled = []
    for f, f0 in zip(faces, unpredicted):
        # The momentum of a face whose density is pulled to ~eps is meaningless
        # (|m|/rho unbounded): such a face keeps the velocity (and thermal
        # pressure) of its unpredicted value, which the TVD limiter bounds.
        w0 = eq.to_primitive(f0)
        g = eq.to_conserved(w0.at[0].set(rho_h + theta1 * (f[0] - rho_h)))
        scaled.append(jnp.where(theta1 < 1.0, g, f))
    faces = scaled
    if eq.full:  # the whole vector, for the thermal energy (concave: linear bound)
        target = fl * jnp.maximum(g_h, 0.0) - tol
        theta2 = jnp.ones_like(rho_h)
        for f in faces:
            g_f = _thermal(eq, f)
            den = g_h - g_f
            t = jnp.where(g_f < target, (g_h - target) / jnp.where(den > 0, den, 1.0), 1.0)
            theta2 = jnp.minimum(theta2, jnp.clip(t, 0.0, 1.0))
        faces = [jnp.where(theta2 < 1.0, qh + theta2 * (f - qh), f) for f in faces]
    ok = ok & jnp.all(jnp.stack([jnp.all(jnp.isfinite(f), axis=0) for f in faces]), axis=0)
    faces = [jnp.where(ok, f, qc) for f in faces]
    return faces, ok, qh


# -- 3. a posteriori check ---------------------------------------------------------
def _fslice(x, axis, start, stop):
    return jax.lax.slice_in_dim(x, start, stop, axis=axis)


def _pad_flags(b, periodic):
    """Interior flags -> region R (one ghost layer): a ghost follows the cell it copies."""
    for a, per in enumerate(periodic):
        n = b.shape[a]
        lo = _fslice(b, a, n - 1, n) if per else _fslice(b, a, 0, 1)
        hi = _fslice(b, a, 0, 1) if per else _fslice(b, a, n - 1, n)
        b = jnp.concatenate([lo, b, hi], axis=a)
    return b


def _dilate(b, periodic):
    bp = _pad_flags(b, periodic)
    dim = b.ndim
    out = b
    for a in range(dim):
        c = bp
        for k in range(dim):
            if k != a:
                c = _fslice(c, k, 1, c.shape[k] - 1)
        n = b.shape[a]
        out = out | _fslice(c, a, 0, n) | _fslice(c, a, 2, n + 2)
    return out


def _stencil_max(x, periodic):
    """Maximum of ``x`` over each interior cell and its face neighbours."""
    xp = x
    for a, per in enumerate(periodic):
        n = xp.shape[a]
        lo = _fslice(xp, a, n - 1, n) if per else _fslice(xp, a, 0, 1)
        hi = _fslice(xp, a, 0, 1) if per else _fslice(xp, a, n - 1, n)
        xp = jnp.concatenate([lo, xp, hi], axis=a)
    out = x
    for a in range(x.ndim):
        c = xp
        for k in range(x.ndim):
            if k != a:
                c = _fslice(c, k, 1, c.shape[k] - 1)
        n = x.shape[a]
        out = jnp.maximum(out, jnp.maximum(_fslice(c, a, 0, n), _fslice(c, a, 2, n + 2)))
    return out


def _interior(x, dim):
    for b in range(dim):
        x = jax.lax.slice_in_dim(x, 1, x.shape[b + 1] - 1, axis=b + 1)
    return x


def divergence(eq, q, wc, minus, plus, pred, dt, dx, face_rhs, kinds, source=None):
    """``(rhs, q_half)`` of the positivity-limited MUSCL-Hancock step.

    ``q``: interior conserved state; ``wc``: primitive state on region R (the
    interior and one ghost layer); ``minus``/``plus``: per axis, conserved
    unpredicted face values on R (slopes already scaled by ``scale_slopes``);
    ``pred``: the Hancock increment on R; ``face_rhs(minus, plus)``: the flux
    divergence over the interior from face states on R; ``kinds``: per axis, the
    boundary names ``(lower, upper)``.  The new state is
    ``q + dt rhs + dt S(q_half)``, as ``numerics.step.step`` computes it.
    """
    dim = eq.dim
    source = source or eq.source
    fl = _floor(q.dtype)
    periodic = tuple(lo == "periodic" for lo, _ in kinds)
    qc = eq.to_conserved(wc)
    # (wall ghost cells already carry mirrored gravity: numerics.step.mirror_gravity)
    evolved, ok_r, qh_r = _scale_evolved(
        eq, qc, qc + pred, [m + pred for m in minus] + [p + pred for p in plus], minus + plus
    )
    em, ep = evolved[:dim], evolved[dim:]
    first0 = ~_interior(ok_r[None], dim)[0]
    qh0 = _interior(qh_r, dim)

    def update(rhs, first, qh):
        """New state and the source state.  A first-order cell takes its source after
        the fluxes, at ``q_f + dt S(q_f)/2`` (exact for constant gravity): the total
        energy then gains exactly the kinetic energy the momentum gains, so the
        thermal energy of a cold cell is not pushed below zero by the source."""
        q_f = q + dt * rhs
        if not eq.gravity_on:
            return q_f, qh
        qh = jnp.where(first, q_f + 0.5 * dt * source(q_f), qh)
        return q_f + dt * source(qh), qh

    tiny = VACUUM * jnp.max(q[0])
    round_off = ROUND * _stencil_max(q[0], periodic)

    def thermal_scale(q_new):  # |E| + rho |e_c|: the round-off scale of the thermal energy
        return jnp.abs(q_new[dim + 1]) + q_new[0] * jnp.abs(thermo.cold_energy(eq.material, q_new[0]))

    def repairable_density(q_new):
        return (q_new[0] < tiny) & (q_new[0] > -round_off)

    def repairable_thermal(q_new):
        if not eq.full:
            return jnp.zeros(q_new.shape[1:], bool)
        g, sc = _thermal(eq, q_new), thermal_scale(q_new)
        return (q_new[0] > 0) & (g < ROUND * sc) & (g > -ROUND * sc)

    def good(q_new):
        ok = eq.admissible(q_new) & (q_new[0] >= fl * q[0])
        fixable = repairable_density(q_new) | repairable_thermal(q_new)
        return jnp.all(jnp.isfinite(q_new), axis=0) & (ok | fixable)

    def with_flags(bad):
        br = _pad_flags(bad, periodic)
        rhs = face_rhs([jnp.where(br, qc, f) for f in em], [jnp.where(br, qc, f) for f in ep])
        q_new, qh = update(rhs, bad | first0, qh0)
        return rhs, qh, q_new

    def next_flags(bad, q_new, sweep):
        now = ~good(q_new)
        grown = bad | now | _dilate(bad & now, periodic)
        return jnp.where((sweep >= MAX_SWEEPS - 1) & jnp.any(now), True, grown)

    # Sweep -1 is the unlimited update (no cell flagged: with_flags(bad0) is face_rhs(em, ep)), so
    # the loop holds the only copy of the face fluxes' graph: XLA compiles it once, not twice.
    bad0 = jnp.zeros(q.shape[1:], bool)

    def cond(s):
        bad, _, _, q_new, sweep = s
        return (sweep < 0) | jnp.any(next_flags(bad, q_new, sweep) & ~bad)

    def body(s):
        bad, _, _, q_new, sweep = s
        bad = jnp.where(sweep < 0, bad0, next_flags(bad, q_new, sweep))
        return (bad,) + with_flags(bad) + (sweep + 1,)

    init = (bad0, jnp.zeros_like(q), qh0, q, jnp.asarray(-1, jnp.int32))
    _, rhs, qh, q_new, _ = jax.lax.while_loop(cond, body, init)
    # Vacuum: a density below ``tiny`` (underflow ahead) or negative by round-off
    # (a flux difference of dense neighbours) is replaced by a scaled copy of the
    # cell's old state (same velocity and specific energies): a mass change below
    # ``tiny + 1e-14 rho + ROUND rho_neighbour``.  A thermal energy of round-off size
    # (cold grains in motion: ``e - e_c`` is the difference of two nearly equal
    # energies) is set to ``ROUND (|E| + rho |e_c|)``, robustly admissible.
    finite = jnp.all(jnp.isfinite(q_new), axis=0)
    fix = repairable_density(q_new) & finite
    q_fix = jnp.where(fix, q * (jnp.maximum(tiny, 1.0e-14 * q[0]) / q[0]), q_new)
    if eq.full:
        fix_e = repairable_thermal(q_new) & finite & ~fix
        lift = ROUND * thermal_scale(q_new) - _thermal(eq, q_new)
        q_fix = jnp.where(fix_e, q_fix.at[dim + 1].add(lift), q_fix)
        fix = fix | fix_e
    src = dt * source(qh) if eq.gravity_on else 0.0
    rhs = jnp.where(fix, (q_fix - q - src) / dt, rhs)
    return rhs, (qh if eq.gravity_on else None)
