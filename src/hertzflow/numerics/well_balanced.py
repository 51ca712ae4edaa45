"""Well-balanced gravity for compacted grains at rest: ``numerics.well_balanced``.

At rest under gravity the contact pressure balances the weight,
``grad p_c = rho g``; for a barotropic material this is ``h(rho) + Phi = const``
with the cold enthalpy ``h = e_c + p_c/rho`` (``dh = dp_c/rho``) and the
potential ``Phi = -g.x``.  A standard MUSCL-Hancock step does not preserve this
state: the truncation errors of the flux difference and of ``rho g`` do not
cancel, and Rusanov's dissipation then drives a steady current of order
``c dx |grad rho|/rho`` (near the free surface, where ``c -> 0`` and the profile
is singular, much more).  Following Kaeppeli and Mishra (J. Comput. Phys. 259,
2014, 199-219), in every cell in contact (``h_i > 0``) and along every axis
with gravity:

1. the *local equilibrium* through the cell centre is
   ``h_0(x) = h_i + Phi_i - Phi(x)``, i.e. ``h_0 = h_i -+ g_a dx_a / 2`` at the two faces;
2. the reconstruction is that equilibrium plus limited slopes of the
   equilibrium variable ``H = h + Phi`` (constant at rest, so the slopes
   vanish): face densities ``rho(h_0 -+ slope/2)`` (``rho_c`` where the
   argument is <= 0: the face is out of contact);
3. the momentum source is the pressure difference of the local equilibrium,
   ``S_a = (p_c(h_0^+) - p_c(h_0^-)) / dx_a + rho_i g_a f_a``, which equals
   ``rho g_a`` to second order (``dp = rho dh``); ``f_a`` is the part of the
   cell where the equilibrium is out of contact (``h_0 < 0``: the top cell of a
   layer whose surface lies inside it), whose grains fall freely.

At a discrete rest state the two face states of every face are then equal,
the numerical flux reduces to the pressure ``p_c`` of that common state
(Rusanov and HLL both), and the flux difference cancels ``S_a`` to round-off,
in the Hancock predictor and in the update: the layer stays at rest
(``tests/test_well_balanced.py``).  Cells out of contact (a pressureless
granular gas, ``h_i = 0``) use the standard reconstruction and ``rho g``; the
two rules meet continuously as ``rho -> rho_c`` (both give ``rho_c g``).

Walls: ghost cells mirror the interior, including its potential (``Phi`` is
reflected at the wall), so gravity points into the wall on both sides and the
wall face, too, is balanced.  The distortion of the hyperelastic model is
reconstructed as usual: an isotropic ``A`` carries no shear stress, so the
layer at rest (``A = s I``) is balanced exactly; a sheared deposit is balanced
to truncation error.  Needs a material with ``enthalpy``/``density_from_enthalpy``
(Hertz and granular grains, barotropic).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..materials import thermo

#: boundaries whose ghost cells mirror the interior (the potential is reflected there)
MIRRORING = ("wall", "velocity", "noslip", "friction")
#: boundaries whose ghost cells stand for an imposed load at the face: they sit at the face's potential,
#: so that a ghost in contact is not reconstructed as grains under the weight of half a ghost cell
LOADED = ("pressure", "sleepers")


def _positions(n_interior, n_pad, ng, kinds):
    """Cell centres and faces along one axis in units of dx (interior from 0 to n), reflected at mirroring faces
    and held at a loaded face (its ghosts are the load, not grains: measured, with ghosts continuing the
    potential a sleeper's loaded ghost, in contact, had the weight of half a ghost cell at its face,
    ``rho g dx/4``, and any load, however small, pressed the ballast bed with about 100 Pa)."""
    j = np.arange(n_pad, dtype=float)
    xc = j - ng + 0.5
    lo, hi = xc - 0.5, xc + 0.5
    L = float(n_interior)
    lower, upper = kinds

    def reflect(x):
        if lower in MIRRORING:
            x = np.where(x < 0.0, -x, x)
        if upper in MIRRORING:
            x = np.where(x > L, 2.0 * L - x, x)
        if lower in LOADED:
            x = np.maximum(x, 0.0)
        if upper in LOADED:
            x = np.minimum(x, L)
        return x

    return reflect(xc), reflect(lo), reflect(hi)


def _along(x, axis, ndim):
    shape = [1] * ndim
    shape[axis] = -1
    return jnp.asarray(x).reshape(shape)


def potentials(eq, axis, n_interior, start, stop, ng, kinds, dx, dtype):
    """Potential differences of padded cells ``start..stop`` along ``axis`` (index 0 = first ghost),
    broadcastable over the grid: ``(Phi_centre - Phi_lower_face, Phi_centre - Phi_upper_face,
    Phi_centre - Phi_previous_centre)`` with ``Phi = -g_a x_a``.  Differences are taken in
    units of dx first (exact), so a rest state is not spoilt by the round-off of large ``Phi``."""
    n_pad = n_interior + 2 * ng
    xc, lo, hi = _positions(n_interior, n_pad, ng, kinds)
    back = np.concatenate([[xc[0] - (xc[0] - 1.0)], np.diff(xc)])  # first: as if continued
    s = -eq.gravity[axis] * dx
    return tuple(_along(jnp.asarray(v[start:stop], dtype) * s, axis, eq.dim) for v in (xc - lo, xc - hi, back))


#: a face whose equilibrium enthalpy is below this fraction of the cell's hydrostatic drop
#: ``|g| dx`` is at the free surface (its position then known to 1e-6 of a cell)
SURFACE = 1.0e-6


def _tolerance(eq, rho, drop):
    """Enthalpy below which a face is out of contact: the larger of its round-off
    ``~ c^2 eps`` (``dh = c^2 drho/rho``, ``drho ~ eps rho``) and ``SURFACE |g| dx``."""
    _, c2 = thermo.cold_pressure_and_stiffness(eq.material, rho)
    return jnp.maximum(64.0 * float(jnp.finfo(rho.dtype).eps) * c2, SURFACE * drop)


def _snap(eq, h, tol):
    """Enthalpies within round-off of zero are zero: a face at the free surface must have
    no contact at all (the sound speed grows like delta^(1/4): a face at delta = 1e-12
    still carries sound at 5 % of that at delta = 1e-6, and Rusanov's dissipation would
    then spray grains into the vacuum above)."""
    return jnp.where(h > tol, h, 0.0)


def _equilibrium_pressure(eq, h):
    rho = eq.material.density_from_enthalpy(h)
    return thermo.cold_pressure(eq.material, rho)


def momentum_source(eq, rho, phi, dx_a):
    """``S_a`` of the local equilibrium (rule 3 of the module docstring) for cells with
    density ``rho`` and potential differences ``phi`` (:func:`potentials`)."""
    d_lo, d_hi, _ = phi
    h = eq.material.enthalpy(rho)
    g_eff = (d_hi - d_lo) / dx_a  # gravity of the cell (reversed in mirrored ghosts)
    drop = jnp.abs(g_eff) * dx_a
    tol = _tolerance(eq, rho, drop)
    h_lo, h_hi = _snap(eq, h + d_lo, tol), _snap(eq, h + d_hi, tol)
    f = jnp.clip(0.5 - h / jnp.where(drop > 0, drop, 1.0), 0.0, 1.0)
    f = jnp.where(drop > 0, f, 0.0)
    wb = (_equilibrium_pressure(eq, h_hi) - _equilibrium_pressure(eq, h_lo)) / dx_a + rho * g_eff * f
    return jnp.where(h > 0.0, wb, rho * g_eff)


def source(eq, q, axes, phis, dx):
    """Gravity source of conserved states ``q`` (all variables): ``eq.source`` with the
    momentum along each axis in ``axes`` replaced by the well-balanced one."""
    s = eq.source(q)
    for a, phi in zip(axes, phis):
        s = s.at[1 + a].set(momentum_source(eq, q[0], phi, dx[a]))
    return s


def face_densities(eq, wa, axis, limiter, half_rho, phi_all):
    """Face densities ``(rho^-, rho^+)`` on region R from the hydrostatic reconstruction.

    ``wa``: primitive states with all padded cells along ``axis`` (region R
    across); ``half_rho``: the standard half slopes of the density (used out of
    contact); ``phi_all``: potential differences of all padded cells along ``axis``.
    """
    n = wa.shape[axis + 1]
    sl = lambda x, a, b: jax.lax.slice_in_dim(x, a, b, axis=axis)
    rho = wa[0]
    h = eq.material.enthalpy(rho)
    d_lo, d_hi, d_back = phi_all
    dH_all = (sl(h, 1, n) - sl(h, 0, n - 1)) + sl(d_back, 1, n)  # H_j - H_{j-1}, j = 1..n-1
    dH = 0.5 * limiter(sl(dH_all, 0, n - 2), sl(dH_all, 1, n - 1))
    hc, lo, hi = sl(h, 1, n - 1), sl(d_lo, 1, n - 1), sl(d_hi, 1, n - 1)
    rc = sl(rho, 1, n - 1)
    tol = _tolerance(eq, rc, jnp.abs(hi - lo))
    contact = hc > 0.0
    rm = eq.material.density_from_enthalpy(_snap(eq, hc + lo - dH, tol))
    rp = eq.material.density_from_enthalpy(_snap(eq, hc + hi + dH, tol))
    return jnp.where(contact, rm, rc - half_rho), jnp.where(contact, rp, rc + half_rho)
