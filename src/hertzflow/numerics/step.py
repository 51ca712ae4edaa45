"""One finite-volume step: first-order Godunov or unsplit MUSCL-Hancock.

MUSCL-Hancock (van Leer 1984; Toro 2009, sec. 14.4), in any dimension:
1. limited slopes of the primitive variables along each axis;
2. face values ``w -+ slope/2`` evolved by half a step with the flux
   differences of *all* axes and half the source (unsplit predictor);
3. a numerical flux (Rusanov, HLL) at each face between the evolved values;
4. conservative update ``q - dt sum_a (F_{a,i+1/2} - F_{a,i-1/2}) / dx_a + dt S(q)``.
Godunov: the same with zero slopes and no predictor.
"""
from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp

from ..grid import GHOSTS
from ..pytree import pytree_dataclass, static
from .boundaries import pad
from . import positivity as _positivity
from . import well_balanced as _wb
from ..xla import materialize
from .fluxes import FLUXES, face_at, paired
from .reconstruction import LIMITERS


@pytree_dataclass
class Scheme:
    """The choice of numerics.  Strings, flags and integers select the compiled code (static);
    the float parameters are traced leaves, so runs that differ only in them (``time.cfl``,
    ``relaxation.loose_friction``, ...) share one compiled loop.  Whether a part controlled by a
    float is on is a static flag (``*_on``) derived from the value when the scheme is built.
    """

    reconstruction: str = static("muscl-hancock")
    limiter: str = static("minmod")
    flux: str = static("rusanov")
    cfl: float = 0.8
    #: Zhang-Shu scaling + a posteriori first-order fallback (``numerics.positivity``)
    positivity: bool = static(False)
    #: axes with hydrostatic reconstruction and well-balanced gravity (``numerics.well_balanced``)
    well_balanced: tuple = static(())
    #: well-balanced first-order acoustic faces also balance the lateral stress gradients and every
    #: component of the weight (``numerics.lateral_balance``; 2D and 3D)
    lateral_balance: bool = static(False)
    #: MUSCL-Hancock acoustic faces: the traction jump in the face velocity bounded by the cell jump
    #: beyond the static balance (``numerics.static_bound``)
    static_bound: bool = static(False)
    #: vacuum treatment: cells below this volume fraction are reset to rest at it (0: off)
    vacuum_fraction: float = 0.0
    #: flux divergence computed in strips of about this many cells along the first axis,
    #: so that the step's intermediates stay in cache (``numerics.strip_cells``; 0: off)
    strip_cells: int = static(0)
    #: each strip evaluated as this many sub-strips side by side (``jax.vmap``), one per CPU thread:
    #: XLA:CPU then splits every fusion of the strip by sub-strip, not by variable (``strip_rows``)
    strip_parts: int = static(1)
    #: dynamic relaxation: momentum decay time while ``t < damping_until`` (``[preparation]``; 0: off)
    damping_time: float = 0.0
    damping_until: float = 0.0
    #: gravity ramped from 0 over this time (``preparation.gravity_ramp``; 0: off)
    gravity_ramp: float = 0.0
    #: Coulomb friction of loose grains on the grains below them (``relaxation.loose_friction``; 0: off),
    #: along the gravity axis ``friction_axis`` (``friction_side`` -1: gravity towards its lower end),
    #: and on that end's wall when ``friction_floor`` (a no-slip floor)
    loose_friction: float = 0.0
    #: loose grains resting on grains (or the floor) below are held there (``relaxation.loose_support``)
    loose_support: bool = static(False)
    friction_axis: int = static(0)
    friction_side: int = static(-1)
    friction_floor: bool = static(False)
    #: the friction's normal load is the weight of the run of loose cells above too (``relaxation.loose_load``)
    friction_column: bool = static(False)
    #: well-balanced first-order faces: a loose cell resting on grains in contact puts its whole weight on
    #: their face (``numerics.resting_weight = "cell"`` or ``"stack"``; ``_balanced_faces``)
    resting_face: bool = static(False)
    #: ... and the weight of the whole loose stack above it, its upper cells' gravity handed down the stack
    #: (``numerics.resting_weight = "stack"``; ``_stack_weight``)
    resting_stack: bool = static(False)
    #: with ``lateral_balance``: walls carry the half cell of the lateral stress gradients between them and the
    #: edge cell's centre (``numerics.lateral_walls``; ``_balanced_faces``)
    lateral_walls: bool = static(False)
    #: the dead band of the balanced faces' traction jump, in face cell weights ``rho_f |g| dx_a``
    #: (``numerics.static_band``; 0: off; ``_balanced_faces``)
    static_band: float = 0.0
    #: parabolic cleaning of curl A (granular model, ``numerics.curl_cleaning``): the diffusion number
    #: ``nu dt / h^2`` of ``dA_i/dt = -nu curl curl A_i`` per step, ``h`` the smallest cell size (0: off)
    curl_cleaning: float = 0.0
    #: constrained transport of the distortion (granular model, ``numerics.distortion = "constrained"``):
    #: the fluxes of ``A_ia`` along ``a`` come from node values of ``psi_i = A_ik u_k`` (``constrained_transport``)
    constrained: bool = static(False)
    #: derived, not to be set: which parts controlled by a float are on (its value > 0)
    vacuum_on: bool = static(False)
    damping_on: bool = static(False)
    ramp_on: bool = static(False)
    friction_on: bool = static(False)
    curl_on: bool = static(False)
    band_on: bool = static(False)

    def __post_init__(self):
        # from concrete values only: inside a jitted function the leaves are tracers, and the flags
        # come with the tree structure
        for flag, value in (("vacuum_on", self.vacuum_fraction), ("damping_on", self.damping_time),
                            ("ramp_on", self.gravity_ramp), ("friction_on", self.loose_friction),
                            ("curl_on", self.curl_cleaning), ("band_on", self.static_band)):
            if isinstance(value, (int, float)):
                object.__setattr__(self, flag, value > 0.0)


def _sl(x, axis, start, stop):
    return jax.lax.slice_in_dim(x, start, stop, axis=axis + 1)


def _crop(x, dim, keep_axis, lo, hi_off):
    """Crop every spatial axis except ``keep_axis`` to ``[lo, n - hi_off)``."""
    for b in range(dim):
        if b != keep_axis:
            x = _sl(x, b, lo, x.shape[b + 1] - hi_off)
    return x


def flux_divergence(scheme, eq, faces, q, t, dt, dx):
    """``(-sum_a dF_a/dx_a, q_half)`` over interior cells.

    ``q_half`` is the state at which the source is evaluated: the Hancock
    half-step cell state (second order in time), or ``q`` for Godunov.
    """
    w = pad(eq, faces, eq.to_primitive(q), t, GHOSTS)
    kinds = face_kinds(faces)
    rows = strip_rows(scheme, q.shape[1:])
    if rows and not any(_surfaces(scheme, kinds)[0]):  # strip edges would take the loaded faces' place
        return _strips(scheme, eq, w, q, dt, dx, kinds, rows)
    return _divergence(scheme, eq, w, dt, dx, q=q, kinds=kinds)


def strip_rows(scheme, shape):
    """Rows (along the first axis) per strip of ``_strips``, or 0 for one pass over the grid.

    Strips need the first axis free of anything non-local along it: no gravity along it (no
    hydrostatic reconstruction or mirrored wall gravity there) and no positivity limiting
    (its fallback spreads over the whole grid), no static bound (its stress gradients reach past
    the strip's slopes); ``assemble.build_scheme`` sets
    ``strip_cells = 0`` otherwise.  Measured on 2 cores, 2D Euler at 512^2: one pass 7.2-7.6 M
    cell-updates/s, strips of two sub-strips of 16384 cells 12.8-12.9; 1D Hertz at 10^6 cells, float64:
    20-23 and 35 with two sub-strips of 32768 (docs/performance.md).  In 1D a row is one cell.

    With ``scheme.strip_parts = P`` a strip is ``P`` sub-strips of ``strip_cells`` cells each (at
    least 16 rows), so its rows are a multiple of ``P``.
    """
    if scheme.strip_cells <= 0 or scheme.positivity or scheme.static_bound:  # (its stencil is wider)
        return 0
    per_row = 1
    for n in shape[1:]:
        per_row *= n
    rows = max(MIN_STRIP_ROWS, scheme.strip_cells // per_row) * max(scheme.strip_parts, 1)
    return rows if shape[0] >= 2 * rows else 0


#: a strip recomputes the slopes of 2 rows beyond its edges: at least 16 rows keeps that below 1/8
MIN_STRIP_ROWS = 16


def _strips(scheme, eq, w, q, dt, dx, kinds, rows):
    """``_divergence`` strip by strip along the first axis (a ``fori_loop`` over whole strips,
    then the remainder), from the padded primitive state ``w``: the same numbers as one pass."""
    ng = GHOSTS
    kinds = ((None, None),) + tuple(kinds[1:])  # strip edges are interior faces; axis 0 has no gravity
    n0 = q.shape[1]
    count, rest = divmod(n0, rows)
    gravity = eq.gravity_on
    parts = max(scheme.strip_parts, 1)

    def one(start, size):
        ws = jax.lax.dynamic_slice_in_dim(w, start, size + 2 * ng, axis=1)
        qs = jax.lax.dynamic_slice_in_dim(q, start, size, axis=1)
        return _divergence(scheme, eq, ws, dt, dx, q=qs, kinds=kinds)

    def strip(start, size):
        if parts == 1 or size % parts:
            return one(start, size)
        # the sub-strips stacked along a new leading axis: XLA:CPU splits each fusion along it, a sub-strip
        # per thread, where it would split the variables (2 + 1 of the 2D Hertz step's 3, measured 1.5x)
        h = size // parts
        ws = jnp.stack([jax.lax.dynamic_slice_in_dim(w, start + k * h, h + 2 * ng, axis=1) for k in range(parts)])
        qs = jnp.stack([jax.lax.dynamic_slice_in_dim(q, start + k * h, h, axis=1) for k in range(parts)])
        out = jax.vmap(lambda a, b: _divergence(scheme, eq, a, dt, dx, q=b, kinds=kinds))(ws, qs)
        join = lambda x: jnp.concatenate(list(x), axis=1)  # noqa: E731 (sub-strips back in a row)
        return join(out[0]), join(out[1]) if gravity else None

    def body(i, acc):
        rhs, qh = strip(i * rows, rows)
        put = lambda a, x: jax.lax.dynamic_update_slice_in_dim(a, x, i * rows, axis=1)  # noqa: E731
        return (put(acc[0], rhs), put(acc[1], qh) if gravity else None)

    acc = (jnp.zeros_like(q), jnp.zeros_like(q) if gravity else None)
    rhs, qh = jax.lax.fori_loop(0, count, body, acc)
    if rest:
        r, h = strip(count * rows, rest)
        rhs = jax.lax.dynamic_update_slice_in_dim(rhs, r, count * rows, axis=1)
        if gravity:
            qh = jax.lax.dynamic_update_slice_in_dim(qh, h, count * rows, axis=1)
    return rhs, qh


def flux_divergence_padded(scheme, eq, qp, dt, dx):
    """The same on a conserved state that already carries its ghost layers."""
    return _divergence(scheme, eq, eq.to_primitive(qp), dt, dx)


def _face_divergence(eq, numflux, minus, plus, dx, centre=None, bounds=None, surfaces=None):
    """``-sum_a dF_a/dx_a`` over the interior from evolved face states on region R.

    ``centre`` (conserved cell states on R at the half step): constrained transport of the
    distortion (``constrained_transport``); the faces along each axis are then also computed on
    the ghost layer of R across it, whose values the nodes on the boundary need.  ``bounds``
    (``numerics.static_bound``, from ``_static_bounds``): per axis, the bound of the acoustic
    flux's traction jump on the interior faces.  ``surfaces`` (acoustic flux, from ``_surfaces``): per
    axis, whether its lower / upper boundary faces are loaded boundaries."""
    dim = eq.dim
    keep = 0 if centre is not None else 1
    fluxes = []
    for a in range(dim):
        m = _crop(minus[a], dim, a, keep, keep)
        p = _crop(plus[a], dim, a, keep, keep)
        n_r = m.shape[a + 1]  # = n + 2
        extra = {} if bounds is None else {"bound": _widen(bounds[a], dim, a) if keep == 0 else bounds[a]}
        if surfaces is not None and any(surfaces[a]):
            extra["surface"] = surfaces[a]
        fluxes.append(numflux(eq, _sl(p, a, 0, n_r - 1), _sl(m, a, 1, n_r), a, **extra))  # n + 1 faces
    if centre is not None:
        # held in memory: each node value reads faces of every axis, and XLA would recompute the fluxes
        fluxes = constrained_transport(eq, materialize(fluxes), centre)
    rhs = 0.0
    for a, f in enumerate(fluxes):
        rhs = rhs - (_sl(f, a, 1, f.shape[a + 1]) - _sl(f, a, 0, f.shape[a + 1] - 1)) / dx[a]
    return rhs


def _means(x, skip=None):
    """The mean of neighbours (n -> n - 1) along every axis of ``x`` (an array without the variable
    axis) but ``skip``."""
    for b in range(x.ndim):
        if b != skip:
            n = x.shape[b]
            x = 0.5 * (jax.lax.slice_in_dim(x, 0, n - 1, axis=b) + jax.lax.slice_in_dim(x, 1, n, axis=b))
    return x


def constrained_transport(eq, fluxes, centre):
    """Face fluxes of the distortion that keep a discrete ``curl A`` exactly (``numerics.distortion =
    "constrained"``).

    In ``dA_ij/dt + d(A_ik u_k)/dx_j = 0`` the component ``A_ij`` has a flux along ``x_j`` only, the
    same scalar ``psi_i = A_ik u_k`` for every ``j``: ``A_i`` changes by a gradient, and
    ``curl A_i = 0`` is kept.  A Godunov scheme evaluates ``psi_i`` separately at the faces of each
    axis, and the discrete curl drifts; the drift is a zero-energy mode (a column under a load slides
    past its neighbours with its distortion turned into rotations, docs/ballast.md).  Here ``psi_i``
    is first brought to the grid's nodes (corners), and the flux of ``A_ia`` on a face along ``a`` is
    the mean of its nodes: the update of ``A_i`` is then a discrete gradient (differences along
    ``a``, means along the other axes) of node values, and the node-centred discrete curl
    (the same differences and means, which commute) does not change.  The flux-interpolated
    constrained transport of Toth (2000, J. Comput. Phys. 161, 605) for the cell-centred
    magnetic field, with the corner values of Gardiner and Stone (2005, J. Comput. Phys. 205,
    509: face values carried to the corner by the cell-to-face derivatives, here averaged over both
    sides instead of upwinded, since the transverse distortion has speed 0):

        psi_node = sum_a mean_{b != a}(psi on the faces along a) - (d - 1) mean_all(psi of the cells)

    which returns the face value of a one-dimensional problem along any axis (the faces across it
    then carry the cell values), so a grid-aligned wave is computed as without it.

    ``fluxes[a]``: faces along ``a`` (n + 1) by the cells of region R across (n + 2);
    ``centre``: conserved states on R.  Returns the fluxes on the interior faces (n + 1 by n).
    """
    d = eq.dim
    psi = eq.distortion_potentials(centre)  # per row i of A, on R
    out = [_crop(f, d, a, 1, 1) for a, f in enumerate(fluxes)]
    for i in range(d):
        node = -(d - 1) * _means(psi[i]) + sum(_means(fluxes[a][eq.a_index(i, a)], skip=a) for a in range(d))
        for a in range(d):
            out[a] = out[a].at[eq.a_index(i, a)].set(_means(node, skip=a))
    return out


def _divergence(scheme, eq, w, dt, dx, q=None, kinds=None):
    rhs, q_half = _divergence_fluxes(scheme, eq, w, dt, dx, q, kinds)
    if getattr(eq, "gpr", False):
        rhs = rhs + eq.nonconservative(w, dx, GHOSTS)
    if scheme.curl_on:  # nu = s h^2 / dt: the update adds s h^2 (-curl curl A)
        h = functools.reduce(jnp.minimum, dx)
        nu = jnp.where(dt > 0.0, scheme.curl_cleaning * h * h / jnp.where(dt > 0.0, dt, 1.0), 0.0)
        rhs = rhs + nu * eq.curl_diffusion(w, dx, GHOSTS, contact=eq.in_contact(w))
    return rhs, q_half


def _divergence_fluxes(scheme, eq, w, dt, dx, q=None, kinds=None):
    dim = eq.dim
    ng = GHOSTS
    n_pad = w.shape[1:]
    numflux = FLUXES[scheme.flux]

    if scheme.reconstruction == "godunov":
        # faces between padded cells ng-1 .. n+ng along each axis
        balanced = scheme.well_balanced if eq.gravity_on else ()
        kinds = kinds or ((None, None),) * dim
        rhs = 0.0
        lateral = _lateral_terms(eq, w, dx, kinds) if (balanced and scheme.lateral_balance) else None
        surfaces = _surfaces(scheme, kinds)
        if scheme.resting_face:
            runs = _loose_runs(eq, w, scheme.friction_axis, scheme.friction_side, scheme.resting_stack, dt)[None]
        for a in range(dim):
            wa = _crop(w, dim, a, ng, ng)
            qa = eq.to_conserved(_sl(wa, a, ng - 1, n_pad[a] - ng + 1))
            ql = _sl(qa, a, 0, qa.shape[a + 1] - 1)
            qr = _sl(qa, a, 1, qa.shape[a + 1])
            if a in balanced or lateral is not None:
                # the weight components these faces carry: their own (normal) one on each axis with
                # gravity; with the lateral balance, the first such axis carries the others too
                carry = (a,) if a in balanced else ()
                if lateral is not None and a == balanced[0]:
                    carry += tuple(i for i in range(dim) if i not in balanced)
                resting = None
                if scheme.resting_face and a == scheme.friction_axis:  # the loose runs' weights, paired as ql, qr
                    ra = _sl(_crop(runs, dim, a, ng, ng), a, ng - 1, n_pad[a] - ng + 1)
                    resting = (_sl(ra, a, 0, ra.shape[a + 1] - 1)[0], _sl(ra, a, 1, ra.shape[a + 1])[0])
                f, extra = _balanced_faces(eq, numflux, ql, qr, a, dx[a], kinds[a],
                                           None if lateral is None else lateral[a], carry, surfaces[a],
                                           resting=resting, side=scheme.friction_side, walls=scheme.lateral_walls,
                                           dt=dt, band=scheme.static_band if scheme.band_on else None)
                rhs = rhs + extra
            else:
                f = numflux(eq, ql, qr, a, **({"surface": surfaces[a]} if any(surfaces[a]) else {}))
            rhs = rhs - (_sl(f, a, 1, f.shape[a + 1]) - _sl(f, a, 0, f.shape[a + 1] - 1)) / dx[a]
        return rhs, eq.to_conserved(_crop(w, dim, -1, ng, ng)) if eq.gravity_on else None

    limiter = LIMITERS[scheme.limiter]
    # Region R: padded indices 1 .. N-2 on every axis (one ghost layer each side).
    wc = w
    for b in range(dim):
        wc = _sl(wc, b, 1, n_pad[b] - 1)
    wb = scheme.well_balanced if eq.gravity_on else ()
    kinds = kinds or ((None, None),) * dim
    surfaces = _surfaces(scheme, kinds)
    minus, plus = [], []
    for a in range(dim):
        wa = _crop(w, dim, a, 1, 1)
        back = _sl(wa, a, 1, n_pad[a] - 1) - _sl(wa, a, 0, n_pad[a] - 2)
        fwd = _sl(wa, a, 2, n_pad[a]) - _sl(wa, a, 1, n_pad[a] - 1)
        half = 0.5 * limiter(back, fwd)
        if scheme.positivity:
            half = _positivity.scale_slopes(eq, wc, half)
        lo_w, hi_w = wc - half, wc + half
        if a in wb:  # hydrostatic reconstruction of the density
            phi = _wb.potentials(eq, a, n_pad[a] - 2 * ng, 0, n_pad[a], ng, kinds[a], dx[a], w.dtype)
            rm, rp = _wb.face_densities(eq, wa, a, limiter, half[0], phi)
            lo_w, hi_w = lo_w.at[0].set(rm), hi_w.at[0].set(rp)
        minus.append(eq.to_conserved(lo_w))
        plus.append(eq.to_conserved(hi_w))
    pred = 0.0
    for a in range(dim):
        f_plus, f_minus = paired(lambda q: eq.flux(q, a), plus[a], minus[a])
        pred = pred - (0.5 * dt / dx[a]) * (f_plus - f_minus)
    if eq.gravity_on:
        qc = eq.to_conserved(wc)
        if wb:
            phis = [_wb.potentials(eq, a, n_pad[a] - 2 * ng, 1, n_pad[a] - 1, ng, kinds[a], dx[a], w.dtype) for a in wb]
            src = _wb.source(eq, qc, wb, phis, dx)
        else:
            src = eq.source(qc)
        pred = pred + 0.5 * dt * _hold_vacuum(scheme, eq, qc, src)
        # walls on the well-balanced axes reflect the potential itself
        pred = mirror_gravity(eq, qc, pred, dt, tuple((None, None) if a in wb else k for a, k in enumerate(kinds)))
    if scheme.positivity:
        if q is None:  # a pre-padded state: take the interior from w
            q = eq.to_conserved(_crop(w, dim, -1, ng, ng))
        return _positivity.divergence(
            eq, q, wc, minus, plus, pred, dt, dx,
            lambda m, p: _face_divergence(eq, numflux, m, p, dx, surfaces=surfaces), kinds,
            source=lambda qi: gravity_source(scheme, eq, qi, kinds, dx),
        )
    centre = eq.to_conserved(wc) + pred if scheme.constrained else None
    # held in memory: each face's flux components read them (XLA would recompute the cell stresses)
    bounds = materialize(_static_bounds(eq, w, dx, kinds)) if scheme.static_bound else None
    rhs = _face_divergence(eq, numflux, [m + pred for m in minus], [p + pred for p in plus], dx, centre=centre,
                           bounds=bounds, surfaces=surfaces)
    q_half = None
    if eq.gravity_on:
        q_half = eq.to_conserved(wc) + pred
        for b in range(dim):
            q_half = _sl(q_half, b, 1, q_half.shape[b + 1] - 1)
    return rhs, q_half


#: boundaries whose ghost cells mirror the interior (normal velocity reversed)
MIRRORING = _wb.MIRRORING
#: loaded boundaries (an imposed pressure, sleepers): their ghosts are the load or the vacuum above the surface
LOADED = _wb.LOADED


def _surfaces(scheme, kinds):
    """Per axis, ``(lower, upper)``: whether that boundary face is loaded, and so (acoustic flux) the
    grains' surface fixed at the face, whose donor is the edge cell (``Hyperelastic.acoustic_flux``)."""
    on = scheme.flux == "acoustic"
    return tuple((on and lo in LOADED, on and hi in LOADED) for lo, hi in kinds)


def _lateral_terms(eq, w, dx, kinds):
    """Per axis ``a``: ``(X, t)`` on the cells of the faces along ``a`` (one ghost layer along ``a``,
    the interior along the other axes), from the padded primitive state ``w``: the tractions
    ``t[i] = sigma_ia`` and ``X[i] = sum_{b != a} d sigma_ib / dx_b``, the stress gradients that the
    static balance sets against the jump of ``t`` across the faces (``numerics.lateral_balance``).
    Centred differences; one-sided next to a boundary that is not periodic (a mirroring wall's ghost
    has the same normal stress: a centred difference would halve the gradient there)."""
    dim, ng = eq.dim, GHOSTS
    n_pad = w.shape[1:]
    sig = eq.stress(eq.to_conserved(w))
    sl = jax.lax.slice_in_dim
    deriv = {}
    for b in range(dim):
        n = n_pad[b]
        for i in range(dim):
            s = sig[i][b]
            c = (sl(s, 2, n, axis=b) - sl(s, 0, n - 2, axis=b)) / (2.0 * dx[b])  # padded cells 1 .. n-2
            if kinds[b][0] != "periodic":
                one = (sl(s, ng + 1, ng + 2, axis=b) - sl(s, ng, ng + 1, axis=b)) / dx[b]
                c = jax.lax.dynamic_update_slice_in_dim(c, one, ng - 1, axis=b)
            if kinds[b][1] != "periodic":
                one = (sl(s, n - ng - 1, n - ng, axis=b) - sl(s, n - ng - 2, n - ng - 1, axis=b)) / dx[b]
                c = jax.lax.dynamic_update_slice_in_dim(c, one, n - ng - 2, axis=b)
            deriv[b, i] = sl(c, ng - 1, n - ng - 1, axis=b)  # the interior along b

    out = []
    for a in range(dim):
        X = [sum(_face_cells(deriv[b, i], a, n_pad, skip=(b,)) for b in range(dim) if b != a) for i in range(dim)]
        out.append((X, [_face_cells(sig[i][a], a, n_pad) for i in range(dim)]))
    return out


def _face_cells(x, a, n_pad, skip=(), first=0):
    """The cells of the faces along ``a`` from a padded array ``x`` (spatial axes from ``first`` on):
    padded ``ng-1 .. n-ng`` along ``a`` (one ghost layer each side), the interior along the other
    axes but those in ``skip``."""
    ng = GHOSTS
    for e in range(len(n_pad)):
        if e not in skip:
            lo, hi = (ng - 1, n_pad[e] - ng + 1) if e == a else (ng, n_pad[e] - ng)
            x = jax.lax.slice_in_dim(x, lo, hi, axis=e + first)
    return x


def _static_bounds(eq, w, dx, kinds):
    """Per axis ``a``: ``(J, on)`` on the interior faces along ``a`` (``numerics.static_bound``): ``J[i]``,
    the jump of the cell tractions ``sigma_ia`` across each face beyond the one that the lateral stress
    gradients and the weight balance at rest, ``t_i,k+1 - t_i,k + dx_a (mean of sum_{b != a}
    d sigma_ib/dx_b + rho_f g_i)``: zero in a discrete static equilibrium; ``on``: faces between two
    cells in contact that are not on the boundary."""
    dim, n_pad = eq.dim, w.shape[1:]
    sl = jax.lax.slice_in_dim
    contact_pad = eq.in_contact(w)  # primitive states: w[0] is the density
    out = []
    for a, (X, t) in enumerate(_lateral_terms(eq, w, dx, kinds)):
        contact, rho = _face_cells(contact_pad, a, n_pad), _face_cells(w[0], a, n_pad)
        n_f = rho.shape[a] - 1
        pair = lambda x, k: sl(x, k, n_f + k, axis=a)  # noqa: E731 (the cells below / above each face)
        inner = (jnp.arange(n_f) > 0) & (jnp.arange(n_f) < n_f - 1)
        on = pair(contact, 0) & pair(contact, 1) & inner.reshape([-1 if b == a else 1 for b in range(dim)])
        rho_f = 0.5 * (pair(rho, 0) + pair(rho, 1))
        J = [pair(t[i], 1) - pair(t[i], 0) + dx[a] * (0.5 * (pair(X[i], 0) + pair(X[i], 1)) + rho_f * eq.gravity[i])
             for i in range(dim)]
        out.append((J, on))
    return out


def _widen(bound, dim, a):
    """A bound on the interior faces, padded with unbounded faces on the ghost layer across ``a``."""
    J, on = bound
    width = [(1, 1) if b != a else (0, 0) for b in range(dim)]
    return [jnp.pad(j, width) for j in J], jnp.pad(on, width)


def _loose_runs(eq, w, axis, side, stack=True, dt=0.0):
    """On the padded primitive state ``w``: per loose cell, the weight (density) it puts on the face of the grains
    in contact below it, if it rests on them (zero in cells in contact; the ghost layers along ``axis``
    weightless): its own (``numerics.resting_weight = "cell"``) or, ``stack``, its own and that of the cells that
    ``_stack_weight`` hands down to it: the unbroken run above it of partly filled cells (below ``alpha_c0/2``),
    each on a cell of at least ``alpha_c0/2`` and not rising off it faster than gravity brings back in ``dt``."""
    loose = ~eq.in_contact(w) & (w[0] > 0.0)
    n = w.shape[1 + axis]
    inner = (jnp.arange(n) >= GHOSTS) & (jnp.arange(n) < n - GHOSTS)
    mass = jnp.where(inner.reshape([-1 if b == axis else 1 for b in range(eq.dim)]) & loose, w[0], 0.0)
    if not stack:
        return mass
    below = lambda x: _neighbour(x, axis, side)  # noqa: E731
    half = _half_packing(eq)
    rise = -side * (w[1 + axis] - below(w[1 + axis]))
    resting = (w[0] < half) & (below(w[0]) >= half) & (rise <= jnp.abs(eq.gravity[axis]) * dt)
    run = loose & (resting | (below(eq.in_contact(w).astype(w.dtype)) > 0.5))
    return _loose_column(jnp.where(run, mass, 0.0), run, axis, side)


def _balanced_faces(eq, numflux, ql, qr, a, h, kinds, lateral, carry, surface=(False, False), resting=None,
                    side=-1, walls=False, dt=0.0, band=None):
    """Well-balanced first-order faces along gravity axis ``a`` (acoustic flux, ``numerics.well_balanced``).

    Cell centres are ``h`` apart, so a column at rest has the traction jump ``J = -rho_f g_a h``
    across each face (``rho_f``: the mean of its two cells).  The acoustic flux takes ``J`` as a
    stationary wave (``Hyperelastic.acoustic_flux``), on faces with grains in contact on either
    side; and the weight is taken where those faces carry it: each face of a cell contributes
    half a cell of gravity, ``-J/(2h)`` where it carries a jump, ``rho g_a / 2`` where not.  At a
    mirroring wall (whose ghost mirrors the potential, no jump) the wall carries the half cell
    between itself and the centre of a cell in contact.  A discrete column with these jumps at
    rest is then an exact steady state.  Returns ``(flux, extra source)``: the source beyond
    ``rho g`` of ``gravity_source``.

    ``lateral`` (``numerics.lateral_balance``, from ``_lateral_terms``; faces along any axis): the
    stationary wave is the whole static balance of every traction component,
    ``-h (sum_{b != a} d sigma_ib/dx_b + rho_f g_i)``, its lateral part bounded by the jump beyond the
    weight (it removes at most that jump and never reverses it).  In 2D and 3D the lateral stress
    gradients of a heap are otherwise waves of the faces along x, which keep its bulk creeping at a
    first-order rate (docs/piles.md).  ``carry``: the weight components these faces carry (their own
    normal one; with ``lateral``, on the first gravity axis, the components along axes without gravity
    balance too), and a no-slip wall also carries the tangential half cell.

    ``surface``: whether the lower / upper boundary face is loaded (``_surfaces``).  Its ghost is the
    load (or the vacuum) at the face itself, so the static jump there is the edge cell's half cell,
    ``-rho g_a h / 2``, where that cell is in contact, the face's traction is the ghost side's
    one-sided one (``t*_R = t*_L + J``: the load, or zero), and the face carries the edge cell's weight
    ``rho g``.  Measured, with a full cell of the mean density there: any load on the ballast bed, down
    to 1 mPa, pressed it with about 80 Pa.

    ``band`` (``numerics.static_band``): the radius of the face velocity's dead band, in the face's cell weights
    ``rho_f |g| hf`` (``Hyperelastic.acoustic_flux``), on the faces that carry a static jump.
    """
    g = eq.gravity[a]
    n_f = ql.shape[a + 1]
    at = functools.partial(face_at, n_f, a, ql.ndim - 1)
    lower, upper = (k in MIRRORING for k in kinds)
    wall = (at(0) & lower) | (at(n_f - 1) & upper)
    edge = (at(0) & surface[0]) | (at(n_f - 1) & surface[1])  # loaded boundary faces
    rho_cell = jnp.where(at(0), qr[0], ql[0])  # the interior cell of a boundary face
    cl, cr = eq.in_contact(ql), eq.in_contact(qr)
    contact = jnp.where(edge, jnp.where(at(0), cr, cl), cl | cr)  # at a loaded face, the interior cell's
    applied = contact & ~wall
    rho_f = jnp.where(edge, rho_cell, 0.5 * (ql[0] + qr[0]))
    if resting is not None:  # the support is the side gravity points to (side -1: the lower, L)
        q_sup, q_up, c_sup, c_up, run = (ql, qr, cl, cr, resting[1]) if side < 0 else (qr, ql, cr, cl, resting[0])
        # unilateral: not where the loose cell moves away faster than one step of gravity brings back
        rise = -side * (q_up[1 + a] / jnp.where(q_up[0] > 0.0, q_up[0], 1.0) - q_sup[1 + a] / q_sup[0])
        on_rest = applied & ~edge & c_sup & ~c_up & (run > 0.0) & (rise <= jnp.abs(g) * dt)
        rho_f = jnp.where(on_rest, 0.5 * q_sup[0] + run, rho_f)
    hf = jnp.where(edge, 0.5 * h, h)  # the distance from the cell centre to the next state
    jump = jnp.where(applied, -rho_f * g * hf, 0.0)
    if lateral is None:  # the normal component's weight only
        balance = tuple(jump if i == a else None for i in range(eq.dim))
    else:  # numerics.lateral_balance: the whole static balance, -h (sum_{b != a} d sigma_ib/dx_b + rho g_i)
        X, t = lateral
        pair = lambda x, k: jax.lax.slice_in_dim(x, k, n_f + k, axis=a)  # noqa: E731 (the cells below / above)
        balance = []
        for i in range(eq.dim):
            weight = -hf * rho_f * eq.gravity[i]
            rest = pair(t[i], 1) - pair(t[i], 0) - weight  # the jump beyond the weight's
            x_in = jnp.where(at(0), pair(X[i], 1), pair(X[i], 0))  # the interior cell's, at a loaded face
            lat = jnp.where(edge, -hf * x_in, -0.5 * h * (pair(X[i], 0) + pair(X[i], 1)))
            # it takes away at most the whole jump and never reverses it (minmod): measured, without
            # this bound the stress-free heap of docs/piles.md fails at 0.06 s under the gravity ramp
            lat = LIMITERS["minmod"](lat, rest)
            balance.append(jnp.where(applied, weight + lat, 0.0))
        balance = tuple(balance)
    if band is not None:
        g_abs = jnp.sqrt(sum(g_i * g_i for g_i in eq.gravity))
        band = jnp.where(applied, band * rho_f * g_abs * hf, 0.0)
    f = numflux(eq, ql, qr, a, balance=balance, surface=surface, band=band)  # the acoustic flux: it takes both
    if resting is not None:  # the face traction at rest is the support's one-sided one: t* = t_sup + its half cell
        for i in range(eq.dim):
            if balance[i] is not None:
                weight = -h * rho_f * eq.gravity[i]
                half = -0.5 * h * q_sup[0] * eq.gravity[i]  # the support's half cell
                offset = half if side < 0 else weight - half  # t* = t_L + offset at rest
                f = f.at[1 + i].add(jnp.where(on_rest, -(offset - 0.5 * weight), 0.0))
    if any(surface):  # the loaded face's traction is the ghost side's: t*_R = t* + J/2 (upper), t*_L = t* - J/2
        side = jnp.where(at(0), 0.5, -0.5)
        for i in range(eq.dim):
            if balance[i] is not None:
                f = f.at[1 + i].add(jnp.where(edge, side * balance[i], 0.0))
    if walls and lateral is not None:  # the wall's half cell of the lateral stress gradients, as of the weight below
        X, _ = lateral
        pair = lambda x, k: jax.lax.slice_in_dim(x, k, n_f + k, axis=a)  # noqa: E731
        noslip = (at(0) & (kinds[0] == "noslip")) | (at(n_f - 1) & (kinds[1] == "noslip"))
        for i in range(eq.dim):
            x_in = jnp.where(at(0), pair(X[i], 1), pair(X[i], 0))
            held = wall if i == a else noslip
            f = f.at[1 + i].add(jnp.where(held & contact, 0.5 * h * x_in, 0.0) * jnp.where(at(0), -1.0, 1.0))
    if not carry:  # no weight along a: these faces carry none
        return f, 0.0
    cells = lambda x, k: jax.lax.slice_in_dim(x, k, n_f - 1 + k, axis=a)  # noqa: E731 (face k below/above)
    rho = cells(qr[0], 0)  # the interior cells along a
    lo_on, hi_on = cells(applied, 0), cells(applied, 1)
    out = jnp.zeros((ql.shape[0],) + rho.shape, ql.dtype)
    for i in carry:
        g_i = eq.gravity[i]
        # the wall's half cell: t = t_cell + rho g h / 2 at a lower wall, - rho g h / 2 at an upper one;
        # the tangential part only where the wall holds the grains (noslip)
        held = wall if i == a else (at(0) & (kinds[0] == "noslip")) | (at(n_f - 1) & (kinds[1] == "noslip"))
        half = jnp.where(held & contact, 0.5 * rho_cell * g_i * h, 0.0) * jnp.where(at(0), -1.0, 1.0)
        f = f.at[1 + i].add(half)
        # the weight where the faces carry it (rho_f g where applied), minus the rho g of gravity_source
        carried = jnp.where(applied, rho_f * g_i, 0.0)
        lo, hi = cells(carried, 0), cells(carried, 1)
        if resting is not None:  # a resting face balances both its cells' shares exactly (the support's half cell,
            # the whole loose cell)
            lo_on, hi_on = lo_on & ~cells(on_rest, 0), hi_on & ~cells(on_rest, 1)
        extra = 0.5 * (jnp.where(lo_on, lo - rho * g_i, 0.0) + jnp.where(hi_on, hi - rho * g_i, 0.0))
        out = out.at[1 + i].set(extra)
    return f, out


def mirror_gravity(eq, qc, pred, dt, kinds):
    """Ghost cells of a wall or piston mirror the interior, so they must feel mirrored
    gravity too: else both face states of the wall face fall with ``dt g / 2`` after the
    predictor and mass crosses the wall (``rho g dt / 2`` per unit area and time;
    measured 2.5e-2 of the mass in a run of grains falling onto a floor)."""
    for a, sides in enumerate(kinds):
        flipped = dataclasses.replace(eq, gravity=tuple(-g if b == a else g for b, g in enumerate(eq.gravity)))
        n = qc.shape[a + 1]
        for side, kind in enumerate(sides):
            if kind not in MIRRORING:
                continue
            lo, hi = (0, 1) if side == 0 else (n - 1, n)
            g = jax.lax.slice_in_dim(qc, lo, hi, axis=a + 1)
            fix = 0.5 * dt * (flipped.source(g) - eq.source(g))
            pred = jax.lax.dynamic_update_slice_in_dim(
                pred, jax.lax.slice_in_dim(pred, lo, hi, axis=a + 1) + fix, lo, axis=a + 1
            )
    return pred


def _hold_vacuum(scheme, eq, q, src):
    """No gravity in vacuum cells (``numerics.vacuum_fraction``): they are held at rest, and
    a vacuum that fell onto a free surface at rest would make Rusanov's dissipation
    (speed ``g dt/2``) lift grains off it."""
    if not scheme.vacuum_on:
        return src
    return jnp.where(_held(scheme, eq, q)[None], 0.0, src)


#: vacuum cells up to this relative excess over ``vacuum_fraction`` are held at rest: the
#: grains a round-off velocity lifts off a free surface at rest stay in the vacuum cell
#: instead of falling back (a falling dilute cell gives Rusanov's dissipation a speed
#: ``|u|`` that pumps more grains off the surface: measured, a layer at rest blows up)
VACUUM_BAND = 1.0e-3


#: with ``numerics.static_band``, cells up to this many vacuum fractions are held: the band rests the faces of a
#: free surface, and the near-vacuum cells beside them, which their grains no longer fill, took the faces' static
#: tractions on their own mass (measured, the 30 degree heap of docs/piles.md: 100-1000 m/s at 1-20 vacuum
#: fractions, and at most 26 m/s with this hold)
BAND_HOLD = 100.0


def _held(scheme, eq, q):
    excess = BAND_HOLD if scheme.band_on else 1.0 + VACUUM_BAND
    return q[0] <= scheme.vacuum_fraction * excess * eq.material.grain_density


def gravity_source(scheme, eq, q, kinds, dx):
    """The source of interior states ``q``: ``eq.source``, well-balanced along ``scheme.well_balanced``."""
    if not scheme.well_balanced or scheme.reconstruction == "godunov":  # Godunov: in its faces
        return _hold_vacuum(scheme, eq, q, eq.source(q))
    ng = GHOSTS
    phis = [_wb.potentials(eq, a, q.shape[a + 1], ng, ng + q.shape[a + 1], ng, kinds[a], dx[a], q.dtype)
            for a in scheme.well_balanced]
    return _hold_vacuum(scheme, eq, q, _wb.source(eq, q, scheme.well_balanced, phis, dx))


def face_kinds(faces):
    return tuple((getattr(lo, "kind", None), getattr(hi, "kind", None)) for lo, hi in faces)


def step(scheme, eq, faces, q, t, dt, dx):
    """Advance ``q`` (interior cells, variables first) from ``t`` to ``t + dt``.

    Returns ``(q_new, mass_added)``: the mass per unit cell volume the vacuum
    treatment added (``numerics.vacuum_fraction``; 0 when off).
    """
    if scheme.ramp_on and eq.gravity_on:
        eq = ramped_gravity(eq, t + 0.5 * dt, scheme.gravity_ramp)
    rhs, q_half = flux_divergence(scheme, eq, faces, q, t, dt, dx)
    q_new = q + dt * rhs
    if eq.gravity_on:
        q_new = q_new + dt * gravity_source(scheme, eq, q_half, face_kinds(faces), dx)
    if hasattr(eq, "relax"):
        q_new = eq.relax(q_new, dt)
    if scheme.friction_on or scheme.loose_support:
        q_new = loose_friction(scheme, eq, q_new, dt)
    if scheme.damping_on:  # exact decay of the momentum, during the preparation only
        keep = jnp.where(t < scheme.damping_until, jnp.exp(-dt / scheme.damping_time), 1.0).astype(q.dtype)
        q_new = q_new.at[1:1 + eq.dim].multiply(keep)
    if scheme.vacuum_on:
        return vacuum(scheme, eq, q_new)
    return q_new, jnp.zeros((), q.dtype)


def ramped_gravity(eq, t, ramp):
    """``eq`` with gravity ``g sin^2(pi t / 2 T)`` for ``t < T = ramp``, ``g`` after (``preparation.gravity_ramp``).

    At the middle of the step (second order in time).  The ramp starts and ends with zero rate,
    so a body built stress-free (at equilibrium without gravity) is loaded through a sequence of
    near-static states instead of being dropped: the gravity turn-on of geomechanics codes.
    Everything that uses gravity within the step (source, hydrostatic reconstruction, wall
    mirrors, loose-grain contact) sees the same value; the CFL step keeps the full one.
    """
    s = jnp.clip(t / ramp, 0.0, 1.0)
    f = jnp.sin(0.5 * jnp.pi * s) ** 2
    return dataclasses.replace(eq, gravity=tuple(g * f.astype(jnp.asarray(g).dtype) for g in eq.gravity))


def loose_friction(scheme, eq, q, dt):
    """Coulomb friction of loose grains on the grains they rest on (``relaxation.loose_friction``).

    A cell out of contact (``delta <= 0``: an energy-free gas, no stress) whose neighbour below
    (along gravity) holds grains (volume fraction at least ``alpha_c0/2``) rests on it with the
    normal force ``rho |g_n|`` per unit volume; their tangential relative velocity is resisted by
    the traction ``mu rho |g_n|`` and at most stopped: the impulse per unit volume is
    ``min(mu rho |g_n| dt, |du| rho rho_b/(rho + rho_b))`` against ``du``, and the cell below gets
    its opposite (momentum is conserved; a no-slip floor takes the impulse of the bottom row).
    A sub-cell closure for the surface: grains at a free surface are held by their weight's
    friction, which a partly filled cell out of contact cannot carry (docs/piles.md).

    With ``scheme.loose_support`` (``relaxation.loose_support``) the normal part of that contact comes
    first: a loose cell approaching its support along gravity takes its velocity (the reduced-mass
    impulse ``reduced * du_n`` goes to the cell below, or into a no-slip floor); one moving away is left
    free.  With ``loose_friction = 0`` only the support acts."""
    d, a, side = eq.dim, scheme.friction_axis, scheme.friction_side
    rho = q[0]
    safe = jnp.where(rho > 0.0, rho, 1.0)
    loose = ~eq.in_contact(q) & (rho > 0.0)

    def below(x):  # the neighbour on the gravity side (zero beyond the grid)
        return _neighbour(x, x.ndim - d + a, side)

    qb = below(q)
    has = below(jnp.ones_like(rho)) > 0.5
    rho_b = qb[0]
    dense = rho_b >= _half_packing(eq)
    floor = ~has & scheme.friction_floor
    on = loose & ((has & dense) | floor)
    tang = [b for b in range(d) if b != a]
    safe_b = jnp.where(rho_b > 0.0, rho_b, 1.0)
    reduced = jnp.where(has, rho * rho_b / jnp.maximum(rho + rho_b, 1e-300), rho)  # the floor: infinite mass
    out = q
    if scheme.resting_stack:  # the weight of a loose stack on grains in contact goes down to its lowest cell
        out = _stack_weight(eq, q, loose, has & dense, a, side, dt)
        q = out
    if scheme.loose_support:  # unilateral contact: the approach along gravity is stopped (reduced-mass impulse)
        rel = q[1 + a] / safe - jnp.where(has, qb[1 + a] / safe_b, 0.0)
        p = jnp.where(on & (rel * side > 0.0), reduced * rel, 0.0)
        out = out.at[1 + a].add(_neighbour(p, a, -side) - p)
    if not scheme.friction_on:
        return out
    # the support changed only the momentum along gravity: the tangential velocities are those of q
    du = [q[1 + b] / safe - jnp.where(has, qb[1 + b] / safe_b, 0.0) for b in tang]
    speed = jnp.sqrt(sum(x * x for x in du))
    load = _loose_column(rho * loose, loose, a, side) if scheme.friction_column else rho
    impulse = jnp.minimum(scheme.loose_friction * load * jnp.abs(eq.gravity[a]) * dt, speed * reduced)
    per = jnp.where(on & (speed > 0.0), impulse / jnp.where(speed > 0.0, speed, 1.0), 0.0)
    for b, x in zip(tang, du):
        p = per * x  # taken from the loose cell, given to the cell below (what the cell above gives)
        out = out.at[1 + b].add(_neighbour(p, a, -side) - p)
    return out


def _stack_weight(eq, q, loose, dense_below, a, side, dt):
    """``numerics.resting_weight = "stack"``: partly filled loose cells (below ``alpha_c0/2``) resting on a loose
    cell that rests on grains in contact, and not moving away from the cell below, give their weight to that
    lowest loose cell, whose face with the grains carries the whole run's (``_balanced_faces``, ``_loose_runs``):
    their gravity impulse ``rho g dt`` goes down the run, and such a stack at rest stays at rest (momentum is
    conserved).  Denser loose cells on a loose cell are a packing with a gap below: they fall into it (merging
    through ``loose_support``) and compact, as with ``"cell"``.  Measured (docs/piles.md): holding every loose
    stack so keeps a slumping block's dilated wedge loose and rigid, and was removed."""
    d = eq.dim
    rho = q[0]
    safe = jnp.where(rho > 0.0, rho, 1.0)
    v = q[1 + a] / safe
    below = lambda x: _neighbour(x, x.ndim - d + a, side)  # noqa: E731
    contact_below = below(eq.in_contact(q).astype(rho.dtype)) > 0.5
    bottom = loose & contact_below  # the lowest cell of a run on grains in contact
    rel = v - below(v)
    dilute = rho < _half_packing(eq)  # partly filled
    # approaching the cell below, or at rest
    candidate = loose & dilute & dense_below & ~contact_below & (rel * side >= 0.0)
    # ... on an unbroken chain of such cells down to a lowest cell on grains in contact
    upper = candidate & (_loose_column(bottom.astype(rho.dtype), candidate | bottom, a, -side) > 0.0)
    impulse = jnp.where(upper, rho * eq.gravity[a] * dt, 0.0)  # the gravity these cells got in the step
    given = _loose_column(impulse, upper | bottom, a, side) - impulse  # what the upper cells of my run give
    return q.at[1 + a].add(jnp.where(bottom, given, 0.0) - impulse)


def _half_packing(eq):
    """The density of half the contact threshold, ``alpha_c0/2``: a cell at least this dense supports loose grains
    (``loose_friction``); a loose cell below it is partly filled (``numerics.resting_weight = "stack"``, whose
    ``_loose_runs`` and ``_stack_weight`` must agree on it)."""
    return 0.5 * eq.material.critical_volume_fraction * eq.material.grain_density


def _loose_column(m, loose, axis, side):
    """Per cell, the sum of ``m`` over the unbroken run of ``loose`` cells from it upwards (against gravity,
    which points to ``side`` along ``axis``); zero where the cell is not loose.  The weight per unit volume
    that a stack of loose cells puts on the contact of each of them with the cell below
    (``relaxation.loose_load = "column"``)."""
    if side > 0:  # make "up" the increasing index
        m, loose = jnp.flip(m, axis), jnp.flip(loose, axis)
    n = m.shape[axis]
    above = jnp.flip(jnp.cumsum(jnp.flip(m, axis), axis=axis), axis)  # sum over k >= i
    above = jnp.concatenate([above, jnp.zeros_like(jax.lax.slice_in_dim(above, 0, 1, axis=axis))], axis=axis)
    shape = [1] * m.ndim
    shape[axis] = n
    index = jnp.broadcast_to(jnp.arange(n).reshape(shape), m.shape)
    stop = jax.lax.cummin(jnp.where(loose, n, index), axis=axis, reverse=True)  # the first cell k >= i not loose
    run = jax.lax.slice_in_dim(above, 0, n, axis=axis) - jnp.take_along_axis(above, stop, axis=axis)
    out = jnp.where(loose, run, 0.0)
    return jnp.flip(out, axis) if side > 0 else out


def _neighbour(x, axis, side):
    """``x`` shifted so that cell ``i`` holds cell ``i + side`` (``side`` = -1 or 1), zero beyond the grid."""
    n = x.shape[axis]
    inner = jax.lax.slice_in_dim(x, 0, n - 1, axis=axis) if side < 0 else jax.lax.slice_in_dim(x, 1, n, axis=axis)
    zero = jnp.zeros_like(jax.lax.slice_in_dim(x, 0, 1, axis=axis))
    return jnp.concatenate([zero, inner] if side < 0 else [inner, zero], axis=axis)


def vacuum(scheme, eq, q):
    """Cells below ``vacuum_fraction`` (volume fraction) are reset to rest at that fraction,
    with an isotropic distortion (no memory), and cells up to ``VACUUM_BAND`` above it are
    held at rest (keeping their mass): the dilute region holds still instead of raining
    grains at ``g t``.  Returns the state and the mass added (sum of density increments)."""
    rho_v = scheme.vacuum_fraction * eq.material.grain_density
    held = _held(scheme, eq, q)
    rho = jnp.maximum(q[0], rho_v)
    q_new = jnp.where(held[None], eq.rest_state(rho), q)
    return q_new, jnp.sum(jnp.where(held, rho - q[0], 0.0))


def stable_dt(scheme, eq, q, dx):
    """CFL step for the unsplit scheme: ``cfl / sum_a (max|s_a| / dx_a + sqrt(|g_a| / 2 dx_a))``."""
    rate = 0.0
    speeds = eq.max_speeds(q)
    for a in range(eq.dim):
        rate = rate + jnp.max(speeds[a]) / dx[a]
        if eq.gravity_on:  # a grain at rest falls one cell in sqrt(2 dx / g): pressureless gas at rest
            rate = rate + jnp.sqrt(jnp.abs(eq.gravity[a]) / (2.0 * dx[a]))
    return scheme.cfl / rate, rate
