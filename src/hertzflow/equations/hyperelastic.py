"""Hyperelastic granular equations with dilatancy (model.md section 2), barotropic, 1-3 D.

    d rho/dt      + div(rho u)              = 0
    d(rho u)/dt   + div(rho u (x) u - sigma) = rho g
    dA_ij/dt      + d(A_ik u_k)/dx_j         = 0            (conservative form)

``A = F^-1`` is the distortion (cobasis).  The code uses the **conservative
form** above, without the Godunov-Peshkov-Romenski term
``u_k (dA_ij/dx_k - dA_ik/dx_j)``: that term is non-conservative and needs
gradients inside the step, which the finite-volume interface here (``flux``,
``source(q)``) does not offer.  The involution ``curl A = 0`` is therefore
only kept up to truncation error; ``tests/test_hyperelastic.py`` measures the
drift (docs/hyperelastic.md).  In the x-direction Jacobian the two forms differ
only in the transverse components ``A_ij`` (``j != x``): eigenvalue 0 here, ``u_x``
in GPR; the acoustic part, which sets the time step, is the same.

Stress, with the volume fraction taken from the mass equation (``alpha = rho/rho_s``)
and ``e(v, A)`` depending on ``A`` only through its unimodular part
(``materials.granular``):

    sigma = -p I - rho A^T (de/dA)|_v ,     p = -de/dv|_A = rho^2 de/drho

``A^T de/dA`` is traceless (``e`` is invariant under ``A -> lambda A``), so
``p = -tr(sigma)/d`` is the mean stress.  Derivatives are automatic: reverse
mode of the sum of the (cell-wise) energy gives the per-cell gradient.

Layout: conserved ``q = (rho, rho u_1..u_d, A_11, A_12, .., A_dd)`` (row-major
A), primitive ``w = (rho, u_1..u_d, A_11, .., A_dd)``: the velocity stays at
indices ``1..d`` as the boundaries expect.  A primitive state with only
``1 + d`` entries (density and velocity) is completed with the isotropic
distortion ``A = (alpha/alpha_c0)^(1/d) I``: the reference configuration is
the loose packing at the contact threshold, ``rho_0 = rho_s alpha_c0``, so that
``det A = rho/rho_0`` is consistent with the mass equation.  With plastic dilatancy
(``relaxation.dilatancy_angle``) the layout ends with the elastic density ``rho_e = rho J_p``
(conserved and primitive alike), carried like the mass: the energy's compaction is that of
``rho_e``, and the yield relaxation raises it as it dilates the packing (``relax``).  With a static
yield (``relaxation.static_yield_strain``) the last entry is the density of grains at rest ``rho m``,
carried like the mass too: ``m = 1`` holds up to the static yield strain, ``m = 0`` flows at the
dynamic one (``relax``).

Wave speeds (direction ``n``, in the frame moving with ``u_n``): plane waves give
``c^2 u' = M(n) u'`` with the d x d matrix

    M(n) u' = -(1/rho) dsigma[rho (n.u'), (A u') (x) n] n ,

the acoustic tensor over rho in these variables.  The eigenvalues of the
flux Jacobian along ``n`` are ``u_n +- sqrt(lambda(M))``, ``u_n`` and ``0``; so
``max_speed = |u_n| + sqrt(spectral radius of M)`` is exact where all
``lambda(M) >= 0`` (hyperbolic) and an upper bound on the modulus of every
eigenvalue where some are negative or complex (loss of hyperbolicity): the
safeguard keeps Rusanov's dissipation at least as large as the growth rate
of the ill-posed modes at the grid scale.  The spectral radius is exact in
closed form for d <= 2; for d = 3 it is computed from the symmetric part of
``M`` (``M`` is symmetric up to round-off for these energies, tested).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..materials import thermo
from ..materials.granular import determinant, shear_strain_squared
from ..numerics.fluxes import face_at, paired
from ..numerics.reconstruction import minmod
from ..pytree import pytree_dataclass, static
from ..xla import materialize
from .base import register_equations


def _pack(like, items):
    if isinstance(like, (tuple, list)):
        return tuple(items)
    return jnp.stack(items)


@register_equations("hyperelastic")
@pytree_dataclass
class Hyperelastic:
    material: object
    gravity: tuple = (0.0,)
    dim: int = static(1)
    gravity_on: bool = static(False)
    #: directions sampled per cell by ``non_hyperbolic`` (2D: angles in [0, pi))
    directions: int = static(12)
    #: relaxation of the distortion (``[relaxation]``): "none", "maxwell" or "yield"
    relaxation: str = static("none")
    relaxation_time: float = 0.0
    yield_strain: float = 0.0
    loose_relaxation: bool = static(False)
    loose_time: float = 0.0
    #: the Godunov-Peshkov-Romenski term ``u_k (dA_ij/dx_k - dA_ik/dx_j)`` (``numerics.distortion = "gpr"``)
    gpr: bool = static(False)
    #: the distortion flux of the acoustic flux across a face between grains in contact and loose
    #: grains or vacuum: "donor" (upwind by ``u*``, as mass and momentum) or "contact" (``numerics.surface_distortion``)
    surface_distortion: str = static("donor")
    #: the flux of a face between two cells out of contact: "acoustic" or "kinetic" (``numerics.loose_flux``)
    loose_flux: str = static("acoustic")
    #: weight ``theta`` of the traction jump in the acoustic flux's face velocity (``numerics.traction_dissipation``)
    traction_dissipation: float = static(1.0)
    #: plastic dilatancy of the yield relaxation (``relaxation.dilatancy_angle > 0``): one more conserved
    #: variable, the elastic density ``rho_e = rho J_p`` (after the distortion in the layout)
    dilatancy: bool = static(False)
    #: ``sin psi``: plastic dilation per unit plastic shear, ``d ln J_p = sin psi d gamma_p``
    dilatancy_sine: float = 0.0
    #: ``zeta_max``: the largest plastic dilation ``ln J_p`` (the critical state: no more dilation beyond it)
    critical_dilation: float = 0.0
    #: static and dynamic yield of the yield relaxation (``relaxation.static_yield_strain``): one more conserved
    #: variable, the density of grains at rest ``rho m`` (last in the layout; ``m = 1``: yield at the static
    #: strain, ``m = 0``: flowing, yield at ``yield_strain``)
    hysteresis: bool = static(False)
    static_yield_strain: float = 0.0
    #: ``I_stop``: a cell whose plastic shear rate is below ``I_stop sqrt(p / rho_s) / d`` is at rest (``relax``)
    stop_inertial_number: float = 0.0
    grain_diameter: float = 0.0
    #: plastic shear over which flowing grains lose their static yield (0: at once) and the time in which
    #: grains at rest regain it (0: at once)
    weakening_strain: float = 0.0
    healing_time: float = 0.0

    energy = "barotropic"
    full = False

    # -- layout -----------------------------------------------------------
    @property
    def nvar(self) -> int:
        return 1 + self.dim + self.dim * self.dim + (1 if self.dilatancy else 0) + (1 if self.hysteresis else 0)

    @property
    def elastic_index(self) -> int:
        """Index of the elastic density ``rho_e`` (``dilatancy`` only): after the distortion."""
        return 1 + self.dim + self.dim * self.dim

    @property
    def rest_index(self) -> int:
        """Index of ``rest_density``, the density of grains at rest ``rho m`` (``hysteresis`` only): the last."""
        return self.nvar - 1

    @property
    def carried(self) -> tuple:
        """Indices of the densities carried with the mass (same donor, same velocity): ``rho_e``, ``rho m``."""
        return ((self.elastic_index,) if self.dilatancy else ()) + ((self.rest_index,) if self.hysteresis else ())

    def elastic_density(self, q):
        """``rho_e = rho J_p`` of conserved or primitive states (the same entry in both): the density that
        the energy's compaction sees; ``rho`` itself without ``dilatancy``."""
        return q[self.elastic_index] if self.dilatancy else q[0]

    def a_index(self, i: int, j: int) -> int:
        return 1 + self.dim + i * self.dim + j

    @property
    def _a_names(self):
        ax = "xyz"
        return tuple(f"distortion_{ax[i]}{ax[j]}" for i in range(self.dim) for j in range(self.dim))

    @property
    def conserved_names(self):
        axes = "xyz"[: self.dim]
        return ("density",) + tuple(f"momentum_{a}" for a in axes) + self._a_names + self._e_names

    @property
    def primitive_names(self):
        axes = "xyz"[: self.dim]
        return ("density",) + tuple(f"velocity_{a}" for a in axes) + self._a_names + self._e_names

    @property
    def _e_names(self):
        return (("elastic_density",) if self.dilatancy else ()) + (("rest_density",) if self.hysteresis else ())

    def distortion(self, q):
        d = self.dim
        return tuple(tuple(q[self.a_index(i, j)] for j in range(d)) for i in range(d))

    def distortion_potentials(self, q):
        """``psi_i = A_ik u_k`` of conserved states ``q``: the flux of ``A_ij`` along ``x_j`` (any ``j``)."""
        d = self.dim
        rho = q[0]
        inv = jnp.where(rho > 0.0, 1.0 / jnp.where(rho > 0.0, rho, 1.0), 0.0)
        u = [q[1 + k] * inv for k in range(d)]
        return tuple(sum(q[self.a_index(i, k)] * u[k] for k in range(d)) for i in range(d))

    @property
    def reference_density(self):
        """``rho_0 = rho_s alpha_c0``: ``det A = rho/rho_0`` for the initial isotropic distortion."""
        return self.material.grain_density * self.material.critical_volume_fraction

    # -- variables --------------------------------------------------------
    def complete_primitive(self, w):
        """``(rho, u..)`` -> ``(rho, u.., A)`` with ``A = (rho/rho_0)^(1/d) I``."""
        d = self.dim
        rho = w[0]
        s = (rho / self.reference_density) ** (1.0 / d)
        zero = jnp.zeros_like(s) if not isinstance(rho, float) else 0.0
        A = [s if i == j else zero for i in range(d) for j in range(d)]
        items = [w[a] for a in range(1 + d)] + A + [rho] * len(self.carried)
        if isinstance(w, np.ndarray):
            return np.stack([np.broadcast_to(np.asarray(x, dtype=float), np.shape(rho)) for x in items])
        return _pack(w, items)

    def rest_state(self, rho):
        """Conserved state of a vacuum cell: grains at rest with density ``rho`` and the
        distortion ``A = I`` of the reference packing (not ``(rho/rho_0)^(1/d) I``).

        The energy sees ``A`` only through its unimodular part, so the scale of a
        vacuum cell's ``A`` is free; it is chosen equal to that of the grains next to
        it (``alpha ~ alpha_c0``): the fluxes of ``A`` across a free surface then mix
        two nearly equal isotropic distortions.  With ``(rho/rho_0)^(1/d) I`` (1e-3 I
        at ``alpha = 1e-6``) the transport of ``A_xx`` but not ``A_yy`` out of a
        spreading surface cell makes a spurious shear of order one there, and the
        dilatancy turns it into a contact pressure of 1e9 Pa: measured, a collapsing
        column explodes at 50 m/s in 0.06 s."""
        z = jnp.zeros_like(rho)
        one = jnp.ones_like(rho)
        d = self.dim
        A = [one if i == j else z for i in range(d) for j in range(d)]
        return jnp.stack([rho] + [z] * d + A + [rho] * len(self.carried))

    def to_primitive(self, q):
        rho = q[0]
        inv = thermo.specific_volume(rho)
        d = self.dim
        out = [rho] + [q[1 + a] * inv for a in range(d)] + [q[k] for k in range(1 + d, self.nvar)]
        return _pack(q, out)

    def to_conserved(self, w):
        if len(w) == 1 + self.dim:
            w = self.complete_primitive(w)
        rho = w[0]
        d = self.dim
        out = [rho] + [rho * w[1 + a] for a in range(d)] + [w[k] for k in range(1 + d, self.nvar)]
        return _pack(w, out)

    # -- constitutive law -------------------------------------------------
    def _gradients(self, rho, A, rho_e=None):
        """``(e, de/dv, de/dA)`` per cell (reverse mode of the cell-wise sum).

        ``rho_e``: the elastic density ``rho J_p`` (plastic dilatancy): the energy is
        ``e(v / J_p, A)`` and ``de/dv`` is taken at fixed ``J_p``, since ``J_p`` is carried by the
        grains (``rho_e`` obeys the mass equation)."""
        v = thermo.specific_volume(rho)
        if rho_e is None:
            ratio = 1.0
        else:  # v_e / v = rho / rho_e = 1 / J_p
            ok = (rho_e > 0.0) & (rho > 0.0)
            ratio = jnp.where(ok, rho / jnp.where(ok, rho_e, 1.0), 1.0)

        def total(v, A):
            e = self.material.energy(v * ratio, A)
            return jnp.sum(e), e

        (dv, dA), e = jax.grad(total, argnums=(0, 1), has_aux=True)(v, A)
        return e, dv, dA

    def stress_from(self, rho, A, rho_e=None):
        """Cauchy stress ``sigma[i][j]`` (symmetrised) and the mean pressure ``p``; ``rho_e``: the elastic
        density (plastic dilatancy; None: ``rho``)."""
        d = self.dim
        _, dv, dA = self._gradients(rho, A, rho_e)
        p = -dv
        # rho A^T dE/dA
        t = [[rho * sum(A[m][i] * dA[m][j] for m in range(d)) for j in range(d)] for i in range(d)]
        sig = [[None] * d for _ in range(d)]
        for i in range(d):
            for j in range(d):
                s = -0.5 * (t[i][j] + t[j][i])
                sig[i][j] = s - p if i == j else s
        return tuple(tuple(r) for r in sig), p

    def stress_state(self, q):
        """``stress_from`` of conserved (or primitive) states ``q``: ``(sigma, p)``."""
        return self.stress_from(q[0], self.distortion(q), self._rho_e(q))

    def stress(self, q):
        return self.stress_state(q)[0]

    def _rho_e(self, q):
        return q[self.elastic_index] if self.dilatancy else None

    def pressure(self, q):
        """Mean stress ``p = -tr(sigma)/d`` (= rho^2 de/drho)."""
        _, dv, _ = self._gradients(q[0], self.distortion(q), self._rho_e(q))
        return -dv

    # -- waves ------------------------------------------------------------
    def wave_tensor(self, q, ls=None):
        """``C[i][j][k][l] = -(1/rho) dsigma_ij[T_kl]`` with the tangents ``T_kl = (rho delta_kl, A_:k (x) e_l)``.

        ``M(n)_ik = sum_jl C_ijkl n_j n_l``: one set of ``d^2`` forward derivatives
        of the stress serves every direction.  ``ls``: the ``l`` to compute
        (others are None), e.g. ``(axis,)`` for the grid direction ``axis``.  With plastic dilatancy
        the elastic density is compressed with the density (``rho_e delta_kl``): ``J_p`` is the grains'.
        """
        d = self.dim
        rho = q[0]
        A = self.distortion(q)
        ls = range(d) if ls is None else ls
        rho_e = self._rho_e(q)

        def stress(rho, A, rho_e=None):
            return self.stress_from(rho, A, rho_e)[0]

        zero = jnp.zeros_like(rho)
        inv = -1.0 / rho
        C = [[[[None] * d for _ in range(d)] for _ in range(d)] for _ in range(d)]
        for k in range(d):
            for l in ls:
                drho = rho if k == l else zero
                dA = tuple(tuple(A[i][k] if j == l else zero for j in range(d)) for i in range(d))
                if rho_e is None:
                    _, ds = jax.jvp(stress, (rho, A), (drho, dA))
                else:
                    _, ds = jax.jvp(stress, (rho, A, rho_e), (drho, dA, rho_e if k == l else zero))
                for i in range(d):
                    for j in range(d):
                        C[i][j][k][l] = ds[i][j] * inv
        return C

    @staticmethod
    def _contract(C, n):
        d = len(n)
        return tuple(
            tuple(
                sum(C[i][j][k][l] * (n[j] * n[l]) for j in range(d) for l in range(d) if n[j] != 0.0 and n[l] != 0.0)
                for k in range(d)
            )
            for i in range(d)
        )

    def acoustic_matrix(self, q, n):
        """``M(n)`` (nested ``M[i][k]`` of fields): ``c^2`` of the plane waves along the unit ``n`` (floats)."""
        ls = tuple(l for l in range(self.dim) if n[l] != 0.0)
        return self._contract(self.wave_tensor(q, ls), n)

    def wave_speed(self, q, axis: int, C=None):
        """Fastest acoustic speed along ``axis``: ``sqrt(spectral radius of M(e_axis))``.
        ``C``: a precomputed ``wave_tensor(q)`` (else only its ``l = axis`` part is computed)."""
        n = tuple(1.0 if a == axis else 0.0 for a in range(self.dim))
        C = self.wave_tensor(q, (axis,)) if C is None else C
        _, rad, _ = _eigen_bounds(self._contract(C, n))
        return jnp.sqrt(jnp.maximum(rad, 0.0))

    def signal_speeds(self, q, axis: int):
        un = q[1 + axis] * thermo.specific_volume(q[0])
        c = self.wave_speed(q, axis)
        return un - c, un + c

    def max_speed(self, q, axis: int, C=None):
        un = q[1 + axis] * thermo.specific_volume(q[0])
        return jnp.abs(un) + self.wave_speed(q, axis, C)

    def max_speeds(self, q):
        """``[max_speed(q, a) for a in axes]`` from one wave tensor (one derivative graph, not one per axis)."""
        C = self.wave_tensor(q)
        return [self.max_speed(q, a, C) for a in range(self.dim)]

    def sample_directions(self):
        """Unit directions checked by ``non_hyperbolic`` (n and -n are equivalent)."""
        d = self.dim
        if d == 1:
            return [(1.0,)]
        if d == 2:
            th = np.pi * np.arange(self.directions) / self.directions
            return [(float(np.cos(t)), float(np.sin(t))) for t in th]
        dirs = []
        for v in ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, -1, 0], [1, 0, 1], [1, 0, -1], [0, 1, 1],
                  [0, 1, -1], [1, 1, 1], [1, 1, -1], [1, -1, 1], [-1, 1, 1]):
            v = np.asarray(v, float)
            dirs.append(tuple(float(c) for c in v / np.linalg.norm(v)))
        return dirs

    def non_hyperbolic(self, q, tol=1e-10, C=None):
        """Per-cell flag: ``M(n)`` has a negative or complex eigenvalue for a sampled ``n``.

        ``tol`` is relative to the spectral radius (round-off where shear-wave
        eigenvalues vanish).  ``C``: a precomputed ``wave_tensor(q)``.
        """
        C = self.wave_tensor(q) if C is None else C
        d = self.dim
        # all directions at once (one eigenvalue graph for XLA to compile, not one per direction)
        N = jnp.asarray(np.asarray(self.sample_directions()).reshape((-1, d) + (1,) * jnp.ndim(q[0])), q.dtype)
        M = tuple(tuple(sum(C[i][j][k][l] * (N[:, j] * N[:, l]) for j in range(d) for l in range(d))
                        for k in range(d)) for i in range(d))
        lmin, rad, cplx = _eigen_bounds(M)
        return jnp.any(cplx | (lmin < -tol * rad), axis=0)

    # -- fluxes -----------------------------------------------------------
    def flux(self, q, axis: int):
        d = self.dim
        rho = q[0]
        inv = thermo.specific_volume(rho)
        u = [q[1 + k] * inv for k in range(d)]
        A = self.distortion(q)
        sig, _ = self.stress_state(q)
        out = [q[1 + axis]]
        for i in range(d):
            out.append(q[1 + i] * u[axis] - sig[i][axis])
        zero = jnp.zeros_like(rho)
        for i in range(d):
            Au = sum(A[i][k] * u[k] for k in range(d))
            for j in range(d):
                out.append(Au if j == axis else zero)
        out += [q[c] * u[axis] for c in self.carried]
        return _pack(q, out)

    def acoustic_flux(self, ql, qr, axis: int, balance=None, bound=None, surface=None, band=None):
        """Godunov-type flux from the acoustic (traction-velocity) Riemann problem of each face.

        Impedances ``Z_k = rho_k (max(c_L, c_R) + |u_nR - u_nL|)`` (``c``: each side's fastest
        acoustic speed along ``axis``; the faster one, so that loose grains about to be compacted
        resist a shock as a packing does: with each side's own, the 1D Riemann error at 800 cells
        is 8.4e-4 against 5.5e-4, docs/hyperelastic.md) give the face velocity and traction
        (Godunov's acoustic solver for solids: e.g.
        Miller & Colella, J. Comput. Phys. 167 (2001); Toro 2009, sec. 9.3 for the scalar
        case), from the tractions ``t_i = sigma_{i,axis}``:

            u* = (Z_L u_L + Z_R u_R + t_R - t_L) / (Z_L + Z_R)
            t* = (Z_R t_L + Z_L t_R + Z_L Z_R (u_R - u_L)) / (Z_L + Z_R)

        and the donor cell of ``u*_n`` carries mass, momentum and distortion:
        ``(rho u*_n, rho u u*_n - t*, A u* (column axis))``; with ``surface_distortion = "contact"``
        the distortion of a face between grains in contact and loose grains (or vacuum) is the one of
        the side in contact, whichever way ``u*`` points: the distortion of loose grains means nothing
        to the energy and drifts (docs/piles.md), and a free surface moving into its grains moves with
        their deformation.  Grains at rest with continuous
        traction see no dissipation at all (``u* = 0``), whatever their distortion and density
        jumps: a static stress field balanced by gravity is kept, where Rusanov diffuses the
        distortion at the acoustic speed.  A traction-free vacuum side (``Z_R = 0``) gives the
        free-surface condition ``t* = 0``.  Two loose cells (``c = 0``) collide with the
        momentum flux of a pressureless gas.

        ``balance``: per traction component (None: none), the jump ``t_R - t_L`` of the static
        equilibrium across each face (``-rho g_axis dx`` in the normal component for first-order faces
        along gravity, ``numerics.well_balanced``; every component with ``numerics.lateral_balance``),
        a stationary wave of the Riemann problem (Desveaux, Zenk, Berthon & Klingenberg, Int. J.
        Numer. Meth. Fluids 81 (2016); Chalons, Kestener, Kokh & Stauffert, Commun. Math. Sci. 15
        (2017)): ``u*`` sees only the jump beyond it, and the face traction is the mean of the two
        one-sided ones, ``t*_R = t*_L + balance``.  A column at rest in that equilibrium then has
        ``u* = 0`` at every face: without it, the cells of a resting layer keep the velocity
        ``-g dx / (2 c)`` that cancels the hydrostatic jump in ``u*`` (docs/piles.md).

        ``bound`` (``numerics.static_bound``, MUSCL-Hancock faces): ``(J, on)``, per traction component
        the jump of the cell tractions beyond the static balance (``numerics.step._static_bounds``);
        where ``on``, ``u*`` sees ``minmod(t_R - t_L, J)`` instead of the reconstructed jump.  At rest in
        a discrete equilibrium ``J = 0`` and the faces do not creep, where minmod's clipped extrema
        would make them (docs/ballast.md, "Why"); in a wave the cells' momentum residual makes ``J``
        the larger, and the flux hardly changes.  ``t*`` keeps the reconstructed tractions.

        ``band`` (``numerics.static_band``, balanced first-order faces): per face, the radius ``b`` of a dead band of
        the traction jump beyond the static balance, ``j = t_R - t_L - balance``: ``u*`` sees ``j (1 - b/|j|)`` where
        ``|j| > b`` and nothing within it (the vector's length: the same in any frame of the face).  A face is then at
        rest wherever its cells are and its jump lies within the band, so that static states need no more than
        that: on a staircase free surface the two free faces of a corner cell each ask for their own traction of
        its one shear stress, which no state gives exactly (docs/piles.md, "A dead band of the face velocity").
        ``t*`` is unchanged, and so is the flux wherever ``|j| > b`` but for the band's length.

        ``traction_dissipation`` (``theta``, ``numerics.traction_dissipation``): ``u*`` takes ``theta (t_R -
        t_L)``: the static limit is this solver's low-Mach problem (Dellacherie, J. Comput. Phys. 229 (2010);
        Rieper, J. Comput. Phys. 230 (2011), whose fixes scale a jump term of the face flux).  The jump term
        moves the faces of a bed at rest wherever the reconstructed traction is not continuous (at a load's
        edge, at clipped extrema), and a slowly loaded bed creeps until its columns carry no shear;
        ``theta < 1`` slows that creep by ``theta`` and damps odd-even modes by as much (docs/ballast.md,
        "The traction weight").

        ``surface``: ``(lower, upper)``, whether the first / last face along ``axis`` is a loaded boundary
        (a ``pressure`` or ``sleepers`` face, whose ghost is the load or the vacuum above a free
        surface).  Such a face is the grains' surface fixed at the grid face, for small displacements:
        what crosses it is the edge cell's (its face state is the donor of mass, momentum and
        distortion whichever way ``u*`` points).  With the upwind donor a surface that sinks draws in
        the vacuum ghost (or the load's ghost), and one that rises loses its grains for good, so the
        edge cell's density follows the surface's displacement ``eta`` as ``eta/dx`` instead of the
        strain: measured under a 10 Pa sleeper pulse on the ballast bed, the surface cells beside the
        sleeper lost 10 Pa of compression and the bed carried twice the load, the more so on finer
        grids (docs/ballast.md, "Small loads").
        """
        d = self.dim

        def parts(q):
            rho = q[0]
            inv = thermo.specific_volume(rho)
            u = [q[1 + k] * inv for k in range(d)]
            A = self.distortion(q)
            sig, _ = self.stress_state(q)
            return rho, u, A, [sig[i][axis] for i in range(d)], self.wave_speed(q, axis)

        # held in memory: each of the flux's components reads them, and XLA would recompute the stress
        # and the wave speed in every one of their fusions (measured: 8 times Rusanov's cost)
        (rL, uL, AL, tL, cL), (rR, uR, AR, tR, cR) = materialize(paired(parts, ql, qr))
        jump = jnp.abs(uR[axis] - uL[axis])
        c = jnp.maximum(cL, cR) + jump
        ZL, ZR = rL * c, rR * c
        zs = ZL + ZR
        ok = zs > 0.0
        safe = jnp.where(ok, zs, 1.0)
        # the same formulas with the weights w = Z_L / (Z_L + Z_R) and 1 - w: products such as
        # Z_L u_L underflow for tiny impedances and velocities, the weights do not (u* = u for q_L = q_R)
        wL = jnp.where(ok, ZL / safe, 0.5)
        wR = 1.0 - wL
        if balance is not None:  # the equilibrium's own jump is no wave
            tR = [tR[i] if balance[i] is None else tR[i] - balance[i] for i in range(d)]
        jumps = [tR[i] - tL[i] for i in range(d)]
        if bound is not None:  # numerics.static_bound: no more than the jump beyond the static balance
            J, on = bound
            jumps = [jnp.where(on, minmod(jumps[i], J[i]), jumps[i]) for i in range(d)]
        if band is not None:  # numerics.static_band: a dead band of radius band (the jump vector's length)
            size = jnp.sqrt(sum(j * j for j in jumps))
            keep = jnp.where(size > band, 1.0 - band / jnp.where(size > band, size, 1.0), 0.0)
            jumps = [keep * j for j in jumps]
        if self.traction_dissipation != 1.0:  # numerics.traction_dissipation
            jumps = [self.traction_dissipation * j for j in jumps]
        us = [wL * uL[i] + wR * uR[i] + jnp.where(ok, jumps[i] / safe, 0.0) for i in range(d)]
        ts = [wR * tL[i] + wL * tR[i] + ZL * wR * (uR[i] - uL[i]) for i in range(d)]
        if balance is not None:  # (t*_L + t*_R) / 2
            ts = [ts[i] if balance[i] is None else ts[i] + 0.5 * balance[i] for i in range(d)]
        un = us[axis]
        left = un > 0.0
        lower = upper = None
        if surface is not None and any(surface):  # a loaded boundary face: the interior is the donor
            n_f = un.shape[axis]
            no = jnp.zeros((), bool)
            lower = face_at(n_f, axis, d, 0) if surface[0] else no
            upper = face_at(n_f, axis, d, n_f - 1) if surface[1] else no
            left = (left | upper) & ~lower

        def donor(a, b):
            return jnp.where(left, a, b)

        out = [donor(ql[0], qr[0]) * un]
        for i in range(d):
            out.append(donor(ql[1 + i], qr[1 + i]) * un - ts[i])
        zero = jnp.zeros_like(un)
        # the distortion's donor: upwind of u*_n; where u*_n = 0 (and the tangential u* moves A along the
        # face) the mean of the two sides, so that the flux keeps the mirror symmetry x -> -x (found by
        # tests/test_properties.py: two loose states with u*_n = 0 took the right side's A)
        still = un == 0.0
        first = jnp.where(still, 0.5, jnp.where(left, 1.0, 0.0))
        if self.surface_distortion == "contact" or self.loose_flux == "kinetic":
            cl, cr = self.in_contact(ql), self.in_contact(qr)
        if self.surface_distortion == "contact":  # the free surface's distortion is that of its grains
            first = jnp.where(cl & ~cr, 1.0, jnp.where(cr & ~cl, 0.0, first))
        if lower is not None:
            first = jnp.where(upper, 1.0, jnp.where(lower, 0.0, first))
        for i in range(d):
            # selected, not weighted, where one side is the donor: 0 * A of the other side is not 0 if
            # that A is not finite
            Au = sum(jnp.where(first == 1.0, AL[i][k], jnp.where(first == 0.0, AR[i][k],
                                                                  first * AL[i][k] + (1.0 - first) * AR[i][k])) * us[k]
                     for k in range(d))
            for j in range(d):
                out.append(Au if j == axis else zero)
        # the elastic density and the grains at rest go with the mass (same donor): J_p and m are the grains'
        out += [donor(ql[c], qr[c]) * un for c in self.carried]
        if self.loose_flux == "kinetic":  # numerics.loose_flux: two cells out of contact, a pressureless gas
            gas = ~cl & ~cr
            if lower is not None:  # a loaded boundary face keeps its interior donor
                gas = gas & ~lower & ~upper
            out = [jnp.where(gas, k, o) for k, o in zip(self._kinetic_flux(ql, qr, uL, uR, AL, AR, axis), out)]
        return _pack(ql, out)

    def _kinetic_flux(self, ql, qr, uL, uR, AL, AR, axis):
        """The kinetic flux of pressureless gas dynamics (Bouchut, Jin & Li, SIAM J. Numer. Anal. 41 (2003)
        135-158): each side carries its own mass, momentum and distortion out at its own normal velocity,
        ``F = q_L max(u_nL, 0) + q_R min(u_nR, 0)`` (the distortion's ``A u``: the side's, where it flows
        out; the mean of the two where ``u_n = 0`` on both), with no traction.  Colliding loose cells merge
        with the momentum of both (an inelastic, sticky collision: their relative kinetic energy is lost),
        and separating ones leave vacuum between them.  The acoustic flux instead gives two loose cells the
        impedance ``rho |du|``: its ram pressure ``rho u^2`` holds a dilute cell falling at ``sqrt(g dx)``
        above another, with almost no mass crossing (docs/piles.md, "Where the kinetic energy left is"),
        and separating ones pull on each other.  Positive under the CFL step of ``stable_dt`` (a cell sends
        out at most ``rho dt sum_a |u_a| / dx_a``)."""
        d = self.dim
        outL, outR = uL[axis] > 0.0, uR[axis] < 0.0
        pL, pR = jnp.where(outL, uL[axis], 0.0), jnp.where(outR, uR[axis], 0.0)
        flux = [ql[0] * pL + qr[0] * pR]
        flux += [ql[1 + i] * pL + qr[1 + i] * pR for i in range(d)]
        zero = jnp.zeros_like(pL)
        # the distortion's flux A u is not proportional to u_n: where neither side moves across the face
        # (u_n = 0 on both), A is carried along it by the mean of the two sides (consistent, mirror symmetric)
        along = (uL[axis] == 0.0) & (uR[axis] == 0.0)
        for i in range(d):
            AuL, AuR = (sum(A[i][k] * u[k] for k in range(d)) for A, u in ((AL, uL), (AR, uR)))
            # selected, not weighted: 0 * A of a side that sends nothing is not 0 if that A is not finite
            Au = jnp.where(outL, AuL, 0.0) + jnp.where(outR, AuR, 0.0)
            Au = jnp.where(along, 0.5 * (AuL + AuR), Au)
            flux += [Au if j == axis else zero for j in range(d)]
        flux += [ql[c] * pL + qr[c] * pR for c in self.carried]
        return flux

    def source(self, q):
        rho = q[0]
        zero = jnp.zeros_like(rho)
        out = [zero] + [rho * self.gravity[a] for a in range(self.dim)] + [zero] * (self.nvar - 1 - self.dim)
        return _pack(q, out)

    def mirror(self, w, axis: int):
        """Mirror image of primitive states across a plane normal to ``axis``.

        ``x_axis -> -x_axis`` maps ``u_axis -> -u_axis`` and ``A -> R A R`` with
        ``R = diag(.., -1 (axis), ..)``: the components ``A_ij`` with exactly one
        index equal to ``axis`` change sign (``det A`` is kept).
        """
        idx = [1 + axis] + [self.a_index(i, j) for i in range(self.dim) for j in range(self.dim)
                            if (i == axis) != (j == axis)]
        sign = np.ones(self.nvar)
        sign[idx] = -1.0
        if isinstance(w, (tuple, list)):
            return tuple(x * s if s < 0 else x for x, s in zip(w, sign))
        return w * jnp.asarray(sign, w.dtype).reshape((-1,) + (1,) * (w.ndim - 1))

    def admissible(self, q):
        """rho > 0, alpha <= 1, det A > 0."""
        rho = q[0]
        return (rho > 0.0) & (rho <= self.material.grain_density) & (determinant(self.distortion(q)) > 0.0)

    # -- the GPR term -------------------------------------------------------------
    def nonconservative(self, w, dx, ng):
        """``-u_k (dA_ij/dx_k - dA_ik/dx_j)`` over the interior from padded primitive states ``w``.

        The term of the Godunov-Peshkov-Romenski form (Peshkov and Romenski 2016;
        Dumbser et al. 2016) that vanishes where ``curl A = 0``; with it the
        distortion obeys the transport law ``DA/Dt + A grad(u) = 0`` even where
        the involution has drifted.  Without it, the components ``A_ij`` with
        ``j != k`` are not carried by the velocity ``u_k`` (their characteristic
        speed along ``x_k`` is 0, not ``u_k``): a body that moves across the grid
        leaves part of its distortion behind, and the mismatch reads as shear
        strain.  Central differences of the cell values (second order in space,
        first in time: added with the flux divergence).
        """
        d = self.dim
        n = [w.shape[a + 1] - 2 * ng for a in range(d)]

        def interior(x, skip=None):
            for b in range(d):
                if b != skip:
                    x = jax.lax.slice_in_dim(x, ng, ng + n[b], axis=b)
            return x

        def deriv(field, k):
            f = interior(field, skip=k)
            hi = jax.lax.slice_in_dim(f, ng + 1, ng + 1 + n[k], axis=k)
            lo = jax.lax.slice_in_dim(f, ng - 1, ng - 1 + n[k], axis=k)
            return (hi - lo) / (2.0 * dx[k])

        u = [interior(w[1 + k]) for k in range(d)]
        out = [jnp.zeros_like(u[0])] * (1 + d)
        for i in range(d):
            for j in range(d):
                t = 0.0
                for k in range(d):
                    if k != j:
                        t = t + u[k] * (deriv(w[self.a_index(i, j)], k) - deriv(w[self.a_index(i, k)], j))
                out.append(-t)
        out += [out[0]] * (self.nvar - len(out))  # the elastic density: no such term
        return jnp.stack(out)

    # -- curl cleaning --------------------------------------------------------
    def in_contact(self, w):
        """Cells whose grains are in contact (positive overlap), from primitive (or conserved) states."""
        return self.material.overlap(thermo.specific_volume(self.elastic_density(w)), self.distortion(w)) > 0.0

    def curl_diffusion(self, w, dx, ng, contact=None):
        """``-curl curl A_i`` (each row ``A_i`` of the distortion) over the interior, from padded
        primitive states ``w``: the operator of ``numerics.curl_cleaning``.

        ``dA_i/dt = -nu curl(curl A_i)`` diffuses the incompatible part of the distortion,
        ``c_jk = dA_ik/dx_j - dA_ij/dx_k``: ``dc/dt = nu lap(c)``, and leaves a gradient
        ``A_i = grad X_i`` alone (a parabolic curl cleaning, the counterpart of the parabolic
        divergence cleaning of MHD, Dedner et al., J. Comput. Phys. 175 (2002) 645-673; the
        hyperbolic (GLM) cleaning of curl involutions is Dumbser, Fambri, Gaburro and Reinarz,
        J. Comput. Phys. 404 (2020) 109088).
        Discretely ``c_jk`` lives on the cell edges (corners in 2D), from differences across
        ``j`` and ``k`` averaged along the other: a discrete gradient of node values has
        ``c = 0`` exactly and is not changed.  Zero in 1D.

        ``contact`` (padded cells, optional; the scheme passes ``self.in_contact``): the curls are
        kept only on edges whose cells are all in contact or all out of contact, ``-C^T M C``
        (still zero on gradients, and no less stable).  The grains in contact and the loose or
        dilute ones are cleaned each among themselves, not across the free surface: there ``A``
        jumps to that of the cells beyond, which no deformation of the grains made (the
        distortion of energy-free cells is carried by their flux alone and drifts from their
        density), and cleaning that jump moves it into the grains.  Measured: a column under the
        gravity ramp stretched by 5 % and its bulk driven to the friction peak (docs/piles.md).
        """
        d = self.dim
        n = [w.shape[a + 1] - 2 * ng for a in range(d)]

        def diff(f, a):  # to the half points along a
            return (jax.lax.slice_in_dim(f, 1, f.shape[a], axis=a)
                    - jax.lax.slice_in_dim(f, 0, f.shape[a] - 1, axis=a)) / dx[a]

        def avg(f, a):
            return 0.5 * (jax.lax.slice_in_dim(f, 1, f.shape[a], axis=a)
                          + jax.lax.slice_in_dim(f, 0, f.shape[a] - 1, axis=a))

        def both(f, a):  # a cell mask on the half points along a: true where both cells are
            return (jax.lax.slice_in_dim(f, 1, f.shape[a], axis=a) & jax.lax.slice_in_dim(f, 0, f.shape[a] - 1, axis=a))

        def crop(f, skip):  # centre positions 1 .. N-2 on the axes not in skip, then the interior
            for b in range(d):
                if b not in skip:
                    f = jax.lax.slice_in_dim(f, 1, f.shape[b] - 1, axis=b)
                f = jax.lax.slice_in_dim(f, ng - 1, ng - 1 + n[b], axis=b)
            return f

        out = [jnp.zeros(tuple(n), w.dtype)] * (1 + d)
        for i in range(d):
            b = [w[self.a_index(i, k)] for k in range(d)]
            c = {}
            for j in range(d):
                for k in range(j + 1, d):  # c_jk, staggered along j and k
                    c[j, k] = avg(diff(b[k], j), k) - avg(diff(b[j], k), j)
                    if contact is not None:
                        same = both(both(contact, j), k) | both(both(~contact, j), k)
                        c[j, k] = jnp.where(same, c[j, k], 0.0)
            for l in range(d):
                # dA_il/dt = -(curl curl A_i)_l = sum_j d_j c_jl
                t = out[0]  # zeros (and the result in 1D, where there is no curl)
                for j in range(d):
                    if j != l:
                        cjl = c[j, l] if j < l else -c[l, j]
                        t = t + crop(avg(diff(cjl, j), l), skip=(j, l))
                out.append(t)
        out += [out[0]] * (self.nvar - len(out))  # the elastic density: not cleaned
        return jnp.stack(out)

    # -- irreversibility: relaxation of the distortion (model.md section 2) ------
    def relax(self, q, dt):
        """Relax the shear part of ``A`` towards isotropy, keeping ``det A`` where grains are in contact
        (operator split, after the step).

        With ``A = det(A)^(1/d) R U`` (polar decomposition, ``det U = 1``), ``U`` is
        replaced by ``(1 - theta) U + theta I`` and the result rescaled to the old
        ``det A``; the rotation ``R`` is kept, so a rigid rotation is untouched.
        ``theta`` per cell: ``1 - exp(-dt/tau)`` for the Maxwell model (exact for
        the linear relaxation of ``U - I``, stable for any ``dt/tau``); for
        ``"yield"``, only where ``gamma_s > yield_strain``, ``theta = (1 -
        yield_strain/gamma_s)(1 - exp(-dt/tau))``, which brings ``gamma_s`` back to
        the yield strain (to first order in the strain) at ``tau = 0`` -- a return
        mapping to the friction peak; for loose grains (``delta <= 0``) with their
        own time, and their ``det A`` brought to the density's, ``rho / rho_0``, with the
        same ``theta`` (geometrically), since no energy holds it there.  The convex
        combination of ``U`` and ``I`` is symmetric positive definite, so ``det A > 0``
        is kept; the energy depends on ``A`` only
        through ``U``, and lowering the shear lowers it: the relaxation dissipates.

        Plastic dilatancy (``dilatancy``): the plastic shear ``d gamma_p`` that the yield relaxation
        takes out of ``gamma_s`` dilates the packing, ``d zeta = sin psi (1 - zeta/zeta_max) d gamma_p``
        for ``zeta = ln J_p = ln(rho_e/rho)``, integrated exactly over the step,

            zeta' = zeta_max - (zeta_max - zeta) exp(-sin psi d gamma_p / zeta_max),

        so that ``zeta`` approaches the critical state ``zeta_max`` (no dilation at large strain: the
        critical state of soil mechanics, Schofield & Wroth 1968).  At fixed ``rho`` the elastic density
        rises (the grains push apart): the flow that follows dilates, with ``sin psi`` per unit plastic
        shear, the non-isochoric flow rule of a dilatancy angle ``psi`` (Davis 1968).  Loose grains forget
        it with their distortion (``zeta -> (1 - theta) zeta``).
        """
        d = self.dim
        if d == 1 or (self.relaxation == "none" and not self.loose_relaxation):
            return q
        A = self.distortion(q)
        det = determinant(A)
        s = thermo.root(det, d)
        Ah = [[A[i][j] / s for j in range(d)] for i in range(d)]
        R = _polar_rotation(Ah)
        g2 = shear_strain_squared(A)


        theta = jnp.zeros_like(det)
        if self.relaxation == "maxwell":
            theta = theta + jnp.where(self.relaxation_time > 0, -jnp.expm1(-dt / jnp.maximum(self.relaxation_time, 1e-300)), 1.0)
        elif self.relaxation == "yield":
            gam = jnp.sqrt(jnp.maximum(g2, 0.0))
            ys = self.yield_strain
            if self.hysteresis:
                ys, rest = self._yield_and_rest(q, gam, dt)
            over = gam > ys
            back = jnp.where(over, 1.0 - ys / jnp.where(over, gam, 1.0), 0.0)
            fac = jnp.where(self.relaxation_time > 0, -jnp.expm1(-dt / jnp.maximum(self.relaxation_time, 1e-300)), 1.0)
            theta = back * fac
        if self.loose_relaxation:
            loose = ~self.in_contact(q)
            fl = jnp.where(self.loose_time > 0, -jnp.expm1(-dt / jnp.maximum(self.loose_time, 1e-300)), 1.0)
            theta = jnp.where(loose, jnp.maximum(theta, fl), theta)
        B = [[(1.0 - theta) * Ah[i][j] + theta * R[i][j] for j in range(d)] for i in range(d)]
        det_b = determinant(B)
        if self.dilatancy:
            rho_e = self._dilate(q, gam if self.relaxation == "yield" else None, B, loose if self.loose_relaxation else None,
                                 fl if self.loose_relaxation else None)
        scale = s / thermo.root(det_b, d)
        # a distortion that is no longer invertible (det A <= 0: dilute grains sheared by a
        # flux difference) cannot be relaxed keeping det A: such cells restart isotropic
        iso = thermo.root(q[0] / self.reference_density, d)
        if self.loose_relaxation:
            # loose grains forget the volume of their distortion too (rho_0 det A -> rho): it drifts from
            # the density where no energy holds it, and a cell coming into contact brought the drift with
            # it (measured: |A| ~ 1e5 and a heap failing at 2.5 s, docs/piles.md)
            scale = jnp.where(loose, scale * (iso / s) ** fl, scale)
        broken = ~(det > 0.0) | ~(det_b > 0.0) | ~jnp.isfinite(scale)
        out = q
        for i in range(d):
            for j in range(d):
                new = jnp.where(broken, iso if i == j else 0.0, B[i][j] * scale)
                out = out.at[self.a_index(i, j)].set(new)
        if self.dilatancy:
            out = out.at[self.elastic_index].set(rho_e)
        if self.hysteresis:
            out = out.at[self.rest_index].set(q[0] * rest)
        return out

    def rest_fraction(self, q):
        """``m = rho m / rho`` in [0, 1] (``hysteresis`` only; 1 where there are no grains)."""
        rho = q[0]
        ok = rho > 0.0
        return jnp.where(ok, jnp.clip(q[self.rest_index] / jnp.where(ok, rho, 1.0), 0.0, 1.0), 1.0)

    def _yield_and_rest(self, q, gam, dt):
        """Static and dynamic yield (``relax``, ``hysteresis``): this step's yield strain, and the fraction
        ``m`` of grains at rest after it.

        A cell's yield strain is ``gamma_d + m (gamma_st - gamma_d)``: static where its grains are at rest
        (``m = 1``), dynamic where they flow (``m = 0``).  The shear strain this step took beyond it, over
        ``dt``, is its plastic shear rate (the return to the yield strain lands on it, or a little below: to
        first order in the strain).  Grains at rest (``m = 1``) fail where they pass the static yield
        strain; grains that flow go on flowing while that rate exceeds the quasi-static limit of granular
        flow, ``I_stop sqrt(p / rho_s) / d`` (inertial number ``I = gamma' d / sqrt(p / rho_s)``, GDR MiDi,
        Eur. Phys. J. E 14 (2004) 341-365).  Where they flow they lose the static yield, at once or over
        the plastic shear ``weakening_strain`` (``m -= d gamma_p / gamma_w``: slip weakening); elsewhere
        they are at rest and regain it, at once or in ``healing_time`` (``1 - m`` decays exponentially).
        So a packing at rest takes shear up to the static yield strain and fails beyond it, flows at the
        dynamic yield, and when the flow slows below ``I_stop`` it stops and holds again up to the static
        strain: the hysteresis between the angles at which grains start and stop flowing (Pouliquen,
        Phys. Fluids 11 (1999) 542: ``h_start`` above ``h_stop``).  Under a slow steady load this is a
        stick-slip between the two yields."""
        m = self.rest_fraction(q)
        ys = self.yield_strain + m * (self.static_yield_strain - self.yield_strain)
        p = jnp.maximum(self.pressure(q), 0.0)
        limit = self.stop_inertial_number * jnp.sqrt(p / self.material.grain_density) / self.grain_diameter
        excess = jnp.maximum(gam - ys, 0.0)
        # grains at rest fail as soon as they pass the static yield; flowing ones stop below the limit rate
        flowing = excess > jnp.where(m >= 1.0 - 1e-9, 0.0, limit * dt)
        gw, th = self.weakening_strain, self.healing_time
        weak = jnp.where(gw > 0, jnp.maximum(m - excess / jnp.where(gw > 0, gw, 1.0), 0.0), 0.0)
        heal = jnp.where(th > 0, 1.0 - (1.0 - m) * jnp.exp(-dt / jnp.where(th > 0, th, 1.0)), 1.0)
        return ys, jnp.where(flowing, weak, heal)

    def plastic_dilation(self, q):
        """``zeta = ln J_p = ln(rho_e / rho)`` (``dilatancy`` only; 0 where either density is not positive)."""
        rho, rho_e = q[0], q[self.elastic_index]
        ok = (rho > 0.0) & (rho_e > 0.0)
        return jnp.where(ok, jnp.log(jnp.where(ok, rho_e, 1.0) / jnp.where(ok, rho, 1.0)), 0.0)

    def _dilate(self, q, gam, B, loose, fl):
        """The elastic density after the plastic shear ``gam - gamma_s(B)`` (``relax``)."""
        rho, rho_e = q[0], q[self.elastic_index]
        ok = (rho > 0.0) & (rho_e > 0.0)
        zeta = self.plastic_dilation(q)
        if gam is not None:
            after = jnp.sqrt(jnp.maximum(shear_strain_squared(B), 0.0))
            dg = jnp.maximum(gam - after, 0.0)
            zm = self.critical_dilation
            grow = jnp.where(zeta < zm, (zm - zeta) * -jnp.expm1(-self.dilatancy_sine * dg / zm), 0.0)
            zeta = zeta + grow
        if loose is not None:
            zeta = jnp.where(loose, zeta * (1.0 - fl), zeta)
        return jnp.where(ok, rho * jnp.exp(zeta), rho)

    # -- output -------------------------------------------------------------
    @property
    def output_names(self):
        d = self.dim
        names = ["density"]
        names += ["velocity"] if d == 1 else [f"velocity_{a}" for a in "xyz"[:d]]
        names += ["pressure", "volume_fraction", "sound_speed", "distortion_volume_error"]
        if d > 1:
            names += ["shear_strain", "contact_threshold"]
            names += [f"stress_{'xyz'[i]}{'xyz'[j]}" for i in range(d) for j in range(i, d)]
            names += list(self._a_names)
            names += ["non_hyperbolic"]
        if self.dilatancy:
            names += ["plastic_dilation"]
        if self.hysteresis:
            names += ["rest_fraction"]
        return tuple(names)

    def output_fields(self, q):
        d = self.dim
        rho = q[0]
        v = thermo.specific_volume(rho)
        A = self.distortion(q)
        out = {"density": rho}
        if d == 1:
            out["velocity"] = q[1] * v
        else:
            for a in range(d):
                out[f"velocity_{'xyz'[a]}"] = q[1 + a] * v
        sig, p = self.stress_state(q)
        out["pressure"] = p
        out["volume_fraction"] = self.material.volume_fraction(rho)
        C = self.wave_tensor(q)
        out["sound_speed"] = jnp.max(jnp.stack([self.wave_speed(q, a, C) for a in range(d)]), axis=0)
        out["distortion_volume_error"] = self.reference_density * determinant(A) * v - 1.0
        if d > 1:
            g2 = shear_strain_squared(A)
            out["shear_strain"] = jnp.sqrt(jnp.maximum(g2, 0.0))
            out["contact_threshold"] = self.material.threshold(g2)
            for i in range(d):
                for j in range(i, d):
                    out[f"stress_{'xyz'[i]}{'xyz'[j]}"] = sig[i][j]
            for i in range(d):
                for j in range(d):
                    out[f"distortion_{'xyz'[i]}{'xyz'[j]}"] = A[i][j]
            out["non_hyperbolic"] = self.non_hyperbolic(q, C=C).astype(rho.dtype)
        if self.dilatancy:
            out["plastic_dilation"] = self.plastic_dilation(q)
        if self.hysteresis:
            out["rest_fraction"] = self.rest_fraction(q)
        return out


# -- polar decomposition ----------------------------------------------------------------
def _polar_rotation(A):
    """Rotation ``R`` of the polar decomposition ``A = R U`` (``det A > 0``), nested lists of fields.

    2D in closed form; 3D by Higham's scaled Newton iteration
    ``X <- (g X + X^-T / g)/2``, ``g = sqrt(|X^-1|_F / |X|_F)`` (Higham 1986),
    which converges to round-off in about ten steps even for strongly sheared
    ``A`` (unscaled, eight steps leave a shear of 10 unconverged: measured, the
    relaxation then blows the distortion up at a no-slip floor).
    """
    d = len(A)
    if d == 2:
        p, q = A[0][0] + A[1][1], A[1][0] - A[0][1]
        n = jnp.sqrt(p * p + q * q)
        n = jnp.where(n > 0, n, 1.0)
        return [[p / n, -q / n], [q / n, p / n]]

    def newton(_, X):
        X = [[X[i, j] for j in range(3)] for i in range(3)]
        det = determinant(X)
        cof = [[X[(i + 1) % 3][(j + 1) % 3] * X[(i + 2) % 3][(j + 2) % 3]
                - X[(i + 1) % 3][(j + 2) % 3] * X[(i + 2) % 3][(j + 1) % 3] for j in range(3)] for i in range(3)]
        inv_t = [[cof[i][j] / det for j in range(3)] for i in range(3)]  # X^-T
        nx = sum(X[i][j] * X[i][j] for i in range(3) for j in range(3))
        ni = sum(inv_t[i][j] * inv_t[i][j] for i in range(3) for j in range(3))
        g = (ni / nx) ** 0.25
        return jnp.stack([jnp.stack([0.5 * (g * X[i][j] + inv_t[i][j] / g) for j in range(3)]) for i in range(3)])

    # a loop, not unrolled: unrolled, the twelve iterations took XLA:CPU 13 s to compile, as a loop 0.6 s
    X = jax.lax.fori_loop(0, 12, newton, jnp.stack([jnp.stack(list(r)) for r in A]))
    return [[X[i, j] for j in range(3)] for i in range(3)]


# -- eigenvalues of small matrices of fields ----------------------------------------
def _eigen_bounds(M):
    d = len(M)
    if d == 1:
        m = M[0][0]
        return m, jnp.abs(m), jnp.zeros(jnp.shape(m), bool)
    if d == 2:
        tr = M[0][0] + M[1][1]
        det = M[0][0] * M[1][1] - M[0][1] * M[1][0]
        half = 0.5 * tr
        disc = half * half - det
        cplx = disc < 0.0
        r = jnp.sqrt(jnp.maximum(disc, 0.0))
        lo, hi = half - r, half + r
        rad = jnp.where(cplx, jnp.sqrt(jnp.abs(det)), jnp.maximum(jnp.abs(lo), jnp.abs(hi)))
        return jnp.where(cplx, half, lo), rad, cplx
    # d = 3: symmetric part, trigonometric closed form (Smith 1961).  The six entries are
    # materialised: otherwise XLA:CPU fuses their forward derivatives of the stress (about 330
    # operations per entry and face state) into each of the several fusions that the closed form's
    # divisions, square roots and acos split it into.  55 166 -> 31 423 fused operations per 3D
    # step, 0.29 -> 0.39 M cell-updates/s (docs/performance.md, "Materialising on XLA:CPU").
    S = [[0.5 * (M[i][j] + M[j][i]) for j in range(3)] for i in range(3)]
    S = materialize(S)
    lo, hi = _sym3_extremes(S)
    rad = jnp.maximum(jnp.abs(lo), jnp.abs(hi))
    return lo, rad, jnp.zeros(jnp.shape(lo), bool)


def _sym3_extremes(S):
    """Smallest and largest eigenvalue of a symmetric 3 x 3 matrix of fields."""
    q = (S[0][0] + S[1][1] + S[2][2]) / 3.0
    p1 = S[0][1] ** 2 + S[0][2] ** 2 + S[1][2] ** 2
    p2 = (S[0][0] - q) ** 2 + (S[1][1] - q) ** 2 + (S[2][2] - q) ** 2 + 2.0 * p1
    p = jnp.sqrt(p2 / 6.0)
    tiny = p <= 1e-300 + 1e-14 * jnp.abs(q)
    ps = jnp.where(tiny, 1.0, p)
    B = [[(S[i][j] - (q if i == j else 0.0)) / ps for j in range(3)] for i in range(3)]
    detB = (
        B[0][0] * (B[1][1] * B[2][2] - B[1][2] * B[2][1])
        - B[0][1] * (B[1][0] * B[2][2] - B[1][2] * B[2][0])
        + B[0][2] * (B[1][0] * B[2][1] - B[1][1] * B[2][0])
    )
    r = jnp.clip(0.5 * detB, -1.0, 1.0)
    phi = jnp.arccos(r) / 3.0
    hi = q + 2.0 * p * jnp.cos(phi)
    lo = q + 2.0 * p * jnp.cos(phi + 2.0 * np.pi / 3.0)
    return jnp.where(tiny, q, lo), jnp.where(tiny, q, hi)
