"""Linear elastodynamics of a prestressed granular layer: the small-amplitude reference for the track.

A granular bed at rest under gravity is prestressed isotropically, ``p(y)`` rising with depth, and
its tangent stiffness follows from the energy (``tangent_moduli``: ``d sigma / d grad u`` by automatic
differentiation of the model's own stress).  For the Hertz energy with the classical shear term the
2D bulk modulus ``K2 = (C_xxxx + C_xxyy)/2`` grows with depth like ``p^(1/3)`` while the shear modulus
``G`` stays ``alpha mu``: the bed is an elastic layer whose Poisson ratio changes with depth.  A load
small against the prestress moves it by linear elastodynamics, ``rho d2u/dt2 = div(C : grad u)``,
whose solution does not depend on the finite-volume scheme:

* ``LayerModes`` solves it on the track's geometry (a 2D section, free-slip walls at ``x = 0`` and
  ``L``, no displacement at the rigid base ``y = 0``, a traction ``-P(x) s(t)`` on the surface
  ``y = H``).  The walls make a cosine series in ``x`` exact (``u_x = U(y) sin kx``, ``u_y = V(y) cos
  kx``, ``k = n pi / L``); each wavenumber is a 1D problem in ``y``, solved by linear finite elements
  with moduli and density per element, and its response to a half-sine pulse is the sum over its
  modes of the closed-form response of an undamped oscillator (Duhamel's integral).  The static
  response is ``K^-1 f`` per wavenumber.
* With uniform moduli its static stresses are those of Burmister's layer
  (:func:`hertzflow.analysis.track.layer_strip_stress`, plane strain with ``K2 = lambda + G``; tested).
* ``BoxModes`` is the same in 3D, between four free-slip walls: a double cosine series, each pair of
  wavenumbers the in-plane problem of ``LayerModes`` at ``k = |(k_x, k_z)|`` (with ``lambda + G`` of
  the 3D tangent), loaded by rectangles (sleepers).  Tested: a load uniform across the box gives
  Burmister's strip, and a rectangle on a thick layer the half-space's stress under its centre
  (:func:`hertzflow.analysis.track.rectangle_load_stress`).

Geometric (initial-stress) terms are left out: they are of order ``p / G`` (1e-4 in the ballast bed).
"""
from __future__ import annotations

import functools

import numpy as np


def tangent_moduli(eq, rho):
    """``C[..., i, j, k, l] = d sigma_ij / d H_kl`` at the isotropic rest state of density ``rho`` (the
    distortion ``(rho/rho_0)^(1/d) I``), for a displacement gradient ``H = grad u`` (current
    configuration: ``F -> (I + H) F``, ``A -> A (I + H)^-1``, ``rho -> rho / det(I + H)``), from the
    model's own stress by forward-mode automatic differentiation."""
    import jax
    import jax.numpy as jnp

    d = eq.dim
    rho = jnp.asarray(np.atleast_1d(np.asarray(rho, float)))

    def sigma(H, r):
        A0 = jnp.eye(d) * (r / eq.reference_density) ** (1.0 / d)
        F = jnp.eye(d) + H
        A = A0 @ jnp.linalg.inv(F)
        s, _ = eq.stress_from(r / jnp.linalg.det(F), tuple(tuple(A[i, j] for j in range(d)) for i in range(d)))
        return jnp.array([[s[i][j] for j in range(d)] for i in range(d)])

    C = jax.vmap(lambda r: jax.jacfwd(sigma)(jnp.zeros((d, d), rho.dtype), r))(rho)
    return np.asarray(C)


def bed_profile(eq, heights, thickness, gravity=9.81):
    """``(rho, K2, G)`` at ``heights`` above the base of a layer of ``thickness`` at rest under
    ``gravity`` (2D or 3D): the hydrostatic density ``rho(h = g (H - y))`` of the material, and
    ``K2 = (C_xxxx + C_xxyy)/2 = lambda + G`` and ``G = (C_xxxx - C_xxyy)/2`` of its tangent stiffness
    (in 2D ``K2`` is the plane-strain bulk modulus; in 3D ``lambda + G`` is what the in-plane problem
    of one horizontal wavenumber needs, :class:`BoxModes`).  Raises where the tangent is not isotropic
    to 1e-3 (the isotropic rest state of an isotropic energy is)."""
    import jax.numpy as jnp

    d = eq.dim
    if d not in (2, 3):
        raise ValueError(f"bed_profile: a 2D or 3D equation is needed, got dim = {d}")
    y = np.asarray(heights, float)
    rho = np.asarray(eq.material.density_from_enthalpy(jnp.asarray(gravity * (thickness - y))))
    C = tangent_moduli(eq, rho)
    lam, scale = C[:, 0, 0, 1, 1], C[:, 0, 0, 0, 0]
    g = 0.5 * (scale - lam)
    checks = []
    for i in range(d):
        for j in range(d):
            for k in range(d):
                for l in range(d):
                    # isotropic: C_ijkl = lambda d_ij d_kl + G (d_ik d_jl + d_il d_jk)
                    iso = lam * (i == j) * (k == l) + g * ((i == k) * (j == l) + (i == l) * (j == k))
                    checks.append(C[:, i, j, k, l] - iso)
    worst = max(float(np.max(np.abs(c) / scale)) for c in checks)
    if worst > 1e-3:
        raise ValueError(f"bed_profile: the tangent stiffness is not isotropic (relative deviation {worst:.1e})")
    return rho, lam + g, g


@functools.cache
def _blas_controller():
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def _one_blas_thread():
    """A context with one BLAS thread.  The controller finds the loaded libraries once: a
    ``threadpool_limits`` per call scans them every time (a quarter of an 800-mode layer's time)."""
    return _blas_controller().limit(limits=1, user_api="blas")


def half_sine_response(omega, t, duration):
    """Displacement of ``x'' + omega^2 x = sin(pi t / duration)`` on ``[0, duration]`` (0 after), from
    rest at ``t = 0``: the pulse is ``sin(W t) H(t) + sin(W (t - T)) H(t - T)`` with ``W T = pi``, and
    each part gives ``(sin W t - (W / omega) sin omega t) / (omega^2 - W^2)`` (at resonance its limit
    ``(sin W t - W t cos W t) / (2 W^2)``).  ``omega`` and ``t`` broadcast."""
    w = np.pi / float(duration)
    omega = np.asarray(omega, float)

    def part(t):
        t = np.asarray(t, float)
        near = np.abs(omega - w) < 1e-6 * w
        om = np.where(near, 2.0 * w, omega)
        r = (np.sin(w * t) - (w / om) * np.sin(om * t)) / (om * om - w * w)
        lim = (np.sin(w * t) - w * t * np.cos(w * t)) / (2.0 * w * w)
        return np.where(t > 0.0, np.where(near, lim, r), 0.0)

    t = np.asarray(t, float)
    return part(t) + part(t - duration)


class LayerModes:
    """Linear elastodynamics of a 2D layer ``0 <= x <= length``, ``0 <= y <= thickness`` (module
    docstring): free-slip walls at ``x = 0, length``, no displacement at ``y = 0``, surface traction.

    ``profile(y) -> (rho, K2, G)`` gives the density and the 2D moduli at heights ``y`` (arrays);
    ``elements``: linear elements along ``y`` (uniform); ``modes``: the wavenumbers ``n pi / length``,
    ``n = 0 .. modes - 1`` (800 reach ``k z = 30`` at 0.11 m below the surface: the 0.25 m strip's stresses
    below 0.06 m change by less than 1e-8 with 1600, measured).  Stresses are those of the element midpoints,
    interpolated linearly between them.
    """

    def __init__(self, profile, length, thickness, elements=48, modes=800):
        self.length, self.thickness = float(length), float(thickness)
        self.ne, self.nk = int(elements), int(modes)
        self.h = self.thickness / self.ne
        mid = (np.arange(self.ne) + 0.5) * self.h
        self.rho, self.k2, self.g = (np.asarray(v, float) * np.ones(self.ne) for v in profile(mid))
        self.k = np.arange(self.nk) * np.pi / self.length
        self._parts = self._assemble()
        self._eig = {}  # per wavenumber: its modes (computed once, on first use)

    # -- the 1D problem of one wavenumber --------------------------------------------------------
    def _assemble(self):
        """``(S0, S1, S2, M)``: the stiffness of wavenumber ``k`` is ``S0 + k S1 + k^2 S2``, ``M`` the
        consistent mass; unknowns ``(U_j, V_j)``, ``j = 1 .. ne`` (node 0, the base, is fixed).
        Energy density per element: ``K2 (kU + V')^2 / 2 + G (kU - V')^2 / 2 + G (U' - kV)^2 / 2``,
        with ``U, V`` linear and ``U', V'`` constant on each element (integrated exactly)."""
        ne, h = self.ne, self.h
        lin = h / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])  # int of products of the two hat functions
        U, V = [0, 2], [1, 3]  # an element's values (U0, V0, U1, V1)
        dU = np.array([-1.0, 0.0, 1.0, 0.0]) / h
        dV = np.array([0.0, -1.0, 0.0, 1.0]) / h
        half = lambda sel: np.bincount(sel, weights=[0.5 * h] * 2, minlength=4)  # noqa: E731 (int f)

        def parts(comp, d_other, sign):  # int (k f + sign g')^2 = k^2 [f f] + k [2 sign f g'] + [g' g']
            s2 = np.zeros((4, 4))
            s2[np.ix_(comp, comp)] = lin
            a = half(comp)
            return h * np.outer(d_other, d_other), sign * (np.outer(a, d_other) + np.outer(d_other, a)), s2

        terms = [(self.k2, parts(U, dV, 1.0)), (self.g, parts(U, dV, -1.0)), (self.g, parts(V, dU, -1.0))]
        me = np.zeros((4, 4))
        me[np.ix_(U, U)] = lin
        me[np.ix_(V, V)] = lin
        n = 2 * (ne + 1)
        rows = (2 * np.arange(ne)[:, None] + np.arange(4)[None, :])  # per element, its 4 global indices
        ii = np.repeat(rows, 4, axis=1).ravel()
        jj = np.tile(rows, (1, 4)).ravel()

        def total(coef, local):
            out = np.zeros((n, n))
            np.add.at(out, (ii, jj), (coef[:, None, None] * local[None]).reshape(ne, 16).ravel())
            return out[2:, 2:]  # the base node is fixed

        S = [sum(total(c, p[m]) for c, p in terms) for m in range(3)]
        return S[0], S[1], S[2], total(self.rho, me)

    def _dofs(self, n):
        """The unknowns kept for wavenumber ``n``: all ``(U_j, V_j)``, but at ``k = 0`` only ``V``
        (``u_x = U sin 0`` vanishes)."""
        return np.arange(1, 2 * self.ne, 2) if n == 0 else np.arange(2 * self.ne)

    def _matrices(self, n):
        """Stiffness and mass of wavenumber ``n`` on its unknowns (``_dofs``)."""
        S0, S1, S2, M = self._parts
        k, v = self.k[n], self._dofs(n)
        K = S0 + k * S1 + k * k * S2
        return K[np.ix_(v, v)], M[np.ix_(v, v)]

    def _modes(self, n):
        if n not in self._eig:
            from scipy import linalg

            K, M = self._matrices(n)
            with _one_blas_thread():  # small matrices: threads only contend
                w2, phi = linalg.eigh(K, M)
            self._eig[n] = (np.sqrt(np.maximum(w2, 0.0)), phi)
        return self._eig[n]

    # -- loads and probes ------------------------------------------------------------------------
    def strip_coefficients(self, centre, width, load=1.0):
        """Cosine coefficients ``p_n`` of a uniform pressure ``load`` on ``|x - centre| < width/2``."""
        return rectangle_coefficients(self.k, self.length, centre - 0.5 * width, centre + 0.5 * width, load)

    def _base_rows(self, y):
        """Per point at height ``y``: rows of the full unknowns ``(U_j, V_j)`` giving ``lambda U``,
        ``lambda V'``, ``G U``, ``G V'``, ``G U'``, ``G V`` (``lambda = K2 - G``) as element-midpoint
        values (where the linear elements are most accurate) interpolated linearly in ``y`` between
        the two nearest midpoints; shape ``(6, points, 2 ne)``.  Every stress is a combination of them
        with factors of the wavenumber and of the position along the layer."""
        h = self.h
        y = np.atleast_1d(np.asarray(y, float))
        s = np.clip(y / h - 0.5, 0.0, self.ne - 1.0)  # position in units of midpoints
        e0 = np.minimum(np.floor(s).astype(int), self.ne - 2)
        full = 2 * self.ne  # unknowns (U_j, V_j), j = 1 .. ne, before dropping U at k = 0
        rows = np.zeros((6, len(y), full))
        for p in range(len(y)):
            for e, w in ((e0[p], 1.0 - (s[p] - e0[p])), (e0[p] + 1, s[p] - e0[p])):
                # element e spans nodes e and e + 1, whose unknowns are 2 (node - 1) (+1); node 0 is fixed
                U, V, dU, dV = (np.zeros(full) for _ in range(4))
                for node, half, slope in ((e, 0.5, -1.0 / h), (e + 1, 0.5, 1.0 / h)):
                    if node >= 1:
                        iu, iv = 2 * node - 2, 2 * node - 1
                        U[iu], V[iv], dU[iu], dV[iv] = half, half, slope, slope
                lam, g = self.k2[e] - self.g[e], self.g[e]
                rows[:, p] += w * np.array([lam * U, lam * dV, g * U, g * dV, g * dU, g * V])
        return rows

    def _probe_rows(self, n, x, y):
        """Rows mapping the unknowns of wavenumber ``n`` to ``(sigma_xx, sigma_yy, sigma_xy)`` at the
        points ``(x, y)`` (``_base_rows``)."""
        k = self.k[n]
        x = np.atleast_1d(np.asarray(x, float))
        lu, ldv, gu, gdv, gdu, gv = self._base_rows(y)
        c, sn = np.cos(k * x)[:, None], np.sin(k * x)[:, None]
        rows = np.array([(k * lu + ldv + 2.0 * k * gu) * c, (k * lu + ldv + 2.0 * gdv) * c, (gdu - k * gv) * sn])
        return rows[:, :, self._dofs(n)]

    def _force(self, n, p_n):
        f = np.zeros(2 * self.ne)
        f[-1] = -p_n  # the surface node's V: traction sigma_yy = -P
        return f[self._dofs(n)]

    def static_stress(self, x, y, centre, width, load=1.0):
        """``(sigma_xx, sigma_yy, sigma_xy)`` at points ``(x, y)`` under a static strip load."""
        p = self.strip_coefficients(centre, width, load)
        out = 0.0
        for n in range(self.nk):
            K = self._matrices(n)[0]
            out = out + self._probe_rows(n, x, y) @ np.linalg.solve(K, self._force(n, p[n]))
        return out

    def pulse_stress(self, x, y, t, centre, width, duration, load=1.0, start=0.0):
        """``(sigma_xx, sigma_yy, sigma_xy)`` at points ``(x, y)`` and times ``t`` (shape ``(3, points,
        times)``) under a strip load ``load sin(pi (t - start)/duration)`` on ``[start, start +
        duration]``, the layer at rest before."""
        p = self.strip_coefficients(centre, width, load)
        tau = np.asarray(t, float) - start
        out = 0.0
        for n in range(self.nk):
            omega, phi = self._modes(n)
            c = (self._probe_rows(n, x, y) @ phi) * (phi.T @ self._force(n, p[n]))  # (3, points, modes)
            out = out + c @ half_sine_response(omega[:, None], tau[None, :], duration)
        return out


def rectangle_coefficients(k, length, lower, upper, load=1.0):
    """Cosine coefficients on ``[0, length]`` (wavenumbers ``k = n pi / length``) of ``load`` on
    ``lower < x < upper``: ``(upper - lower) load / length`` at ``k = 0``, ``2 load (sin k upper -
    sin k lower) / (length k)`` otherwise."""
    k = np.asarray(k, float)
    safe = np.where(k > 0, k, 1.0)
    out = np.where(k > 0, 2.0 * load * (np.sin(safe * upper) - np.sin(safe * lower)) / (length * safe), 0.0)
    return np.where(k > 0, out, (upper - lower) * load / length)


class BoxModes(LayerModes):
    """Linear elastodynamics of a 3D layer ``0 <= x <= length``, ``0 <= y <= thickness`` (up),
    ``0 <= z <= width``: free-slip walls on the four sides, no displacement at ``y = 0``, a normal
    traction on the surface (``profile`` and ``elements`` as for :class:`LayerModes`, with ``K2 =
    lambda + G`` of the 3D tangent, :func:`bed_profile`).

    The walls make a double cosine series exact: ``u_x = (k_x/k) U(y) sin k_x x cos k_z z``, ``u_z =
    (k_z/k) U(y) cos k_x x sin k_z z``, ``u_y = V(y) cos k_x x cos k_z z``.  With moduli that vary only
    in ``y``, each pair ``(k_x, k_z)`` is the in-plane problem of :class:`LayerModes` at ``k = |(k_x,
    k_z)|`` (it is a sum of four plane waves, each in plane strain along its own direction, all with
    the same ``U, V``; the motion across them is not loaded by a normal traction), so the same 1D
    elements serve.  Pairs with ``k <= kmax`` are kept (the default ``kmax``, 380 per metre, is the
    2D case's 800 modes on 6.6 m)."""

    def __init__(self, profile, length, thickness, width, elements=48, kmax=380.0):
        super().__init__(profile, length, thickness, elements=elements, modes=1)
        self.width, self.kmax = float(width), float(kmax)
        kx = np.arange(int(kmax * self.length / np.pi) + 1) * np.pi / self.length
        kz = np.arange(int(kmax * self.width / np.pi) + 1) * np.pi / self.width
        KX, KZ = np.meshgrid(kx, kz, indexing="ij")
        keep = np.hypot(KX, KZ) <= kmax
        self.kx, self.kz = KX[keep], KZ[keep]
        self.kk = np.hypot(self.kx, self.kz)
        self._batches = None

    def load_coefficients(self, rectangles, load=1.0):
        """Coefficient of each kept pair for a uniform pressure ``load`` on the union of disjoint
        ``rectangles`` ``((x0, x1), (z0, z1))``."""
        out = 0.0
        for (x0, x1), (z0, z1) in rectangles:
            out = out + (rectangle_coefficients(self.kx, self.length, x0, x1, load)
                         * rectangle_coefficients(self.kz, self.width, z0, z1))
        return out

    def _stiffness(self, k):
        S0, S1, S2, _ = self._parts
        return S0 + k[:, None, None] * S1 + (k * k)[:, None, None] * S2

    def _modes_all(self, chunk=512):
        """Per batch of pairs: ``(index, omega, phi)`` with ``K phi = omega^2 M phi``, ``phi^T M phi =
        1`` (all unknowns: at ``k = 0`` the ``U`` modes are not loaded and do not enter a stress)."""
        if self._batches is None:
            M = self._parts[3]
            Linv = np.linalg.inv(np.linalg.cholesky(M))
            self._batches = []
            # one BLAS thread: on 96 x 96 matrices OpenBLAS's threads only contend (3 s against 50 s
            # beside a running solver, measured)
            with _one_blas_thread():
                for lo in range(0, len(self.kk), chunk):
                    idx = np.arange(lo, min(lo + chunk, len(self.kk)))
                    w2, Q = np.linalg.eigh(Linv @ self._stiffness(self.kk[idx]) @ Linv.T)
                    self._batches.append((idx, np.sqrt(np.maximum(w2, 0.0)), Linv.T @ Q))
        return self._batches

    def _stresses(self, idx, x, y, z, u):
        """``(sigma_xx, sigma_yy, sigma_zz, sigma_xy, sigma_yz, sigma_xz)`` at the points, shape ``(6,
        points, times)``, summed over the pairs ``idx`` from their unknowns ``u`` (``(pairs, 2 ne,
        times)``, already scaled by the load's coefficients)."""
        x, z = np.atleast_1d(np.asarray(x, float)), np.atleast_1d(np.asarray(z, float))
        lu, ldv, gu, gdv, gdu, gv = np.einsum("rpd,qdt->rqpt", self._base_rows(y), u)  # each (pairs, points, t)
        k, kx, kz = self.kk[idx], self.kx[idx], self.kz[idx]
        safe = np.where(k > 0, k, 1.0)
        fx, fz = np.where(k > 0, kx / safe, 0.0), np.where(k > 0, kz / safe, 0.0)  # k = 0: no U
        cx, sx = np.cos(np.outer(kx, x))[..., None], np.sin(np.outer(kx, x))[..., None]  # (pairs, points, 1)
        cz, sz = np.cos(np.outer(kz, z))[..., None], np.sin(np.outer(kz, z))[..., None]
        k, kx, fx, fz = (v[:, None, None] for v in (k, kx, fx, fz))
        vol = k * lu + ldv  # lambda div u (over the pair's cos cos)
        shear = gdu - k * gv  # G (U' - k V)
        out = [(vol + 2.0 * kx * fx * gu) * cx * cz, (vol + 2.0 * gdv) * cx * cz,
               (vol + 2.0 * k * fz * fz * gu) * cx * cz, fx * shear * sx * cz, fz * shear * cx * sz,
               -2.0 * k * fx * fz * gu * sx * sz]
        return np.array([q.sum(axis=0) for q in out])

    def static_stress(self, x, y, z, rectangles, load=1.0):
        """The six stresses at points ``(x, y, z)`` under a static pressure on ``rectangles``
        (:meth:`load_coefficients`)."""
        from scipy import linalg

        c = self.load_coefficients(rectangles, load)
        f = np.zeros(2 * self.ne)
        f[-1] = -1.0  # the surface node's V: traction sigma_yy = -P
        # the stiffness is banded (each node couples to its neighbours: 3 unknowns either side), so each
        # pair is one banded Cholesky solve, in the upper form ab[3 + i - j, j] = K[i, j]
        d = 2 * self.ne
        i, j = np.triu_indices(d)
        band = j - i <= 3
        i, j = i[band], j[band]
        parts = [np.zeros((4, d)) for _ in range(3)]
        for part, S in zip(parts, self._parts[:3]):
            part[3 + i - j, j] = S[i, j]
        out = 0.0
        for lo in range(0, len(self.kk), 512):
            idx = np.arange(lo, min(lo + 512, len(self.kk)))
            u = np.array([linalg.solveh_banded(parts[0] + k * parts[1] + k * k * parts[2], f) for k in self.kk[idx]])
            out = out + self._stresses(idx, x, y, z, (u * c[idx, None])[..., None])
        return out[..., 0]

    def pulse_stress(self, x, y, z, t, rectangles, duration, load=1.0, start=0.0):
        """The six stresses at points ``(x, y, z)`` and times ``t`` (shape ``(6, points, times)``)
        under a pressure ``load sin(pi (t - start)/duration)`` on ``rectangles`` during ``[start,
        start + duration]``, the layer at rest before."""
        c = self.load_coefficients(rectangles, load)
        tau = np.asarray(t, float) - start
        out = 0.0
        for idx, omega, phi in self._modes_all():
            q = -phi[:, -1, :] * c[idx, None]  # modal force phi^T f, f = -c on the surface V
            h = half_sine_response(omega[:, :, None], tau[None, None, :], duration) * q[:, :, None]
            out = out + self._stresses(idx, x, y, z, np.einsum("qdm,qmt->qdt", phi, h))
        return out


def one_sleeper_change(case, cells, end, duration, centre, width, load, output, overrides=None):
    """Run the 2D track ``case`` with one sleeper of ``width`` at ``centre`` under one half-sine of
    ``load`` [Pa] and ``duration`` (its start as in the case), to ``end``, on ``cells``, no probes:
    ``x, y, -(sigma_yy(end) - sigma_yy(0)) / load, (sigma_xy(end) - sigma_xy(0)) / load``, the change
    the load makes against this reference (docs/ballast.md, "The step beside a sleeper's edge").
    ``overrides``: further case keys (dotted names); ``output``: the run's directory."""
    from ..simulation import run

    over = {"grid.cells": list(cells), "time.end": end, "time.outputs": 1, "boundary.y_upper.first": centre,
            "boundary.y_upper.width": width, "boundary.y_upper.number": 1, "boundary.y_upper.duration": duration,
            "boundary.y_upper.count": 1, "boundary.y_upper.amplitude": load, "output.probes": [],
            **(overrides or {})}
    ds = run(case, over, output=output).load()
    change = lambda v: (ds[v].isel(time=-1) - ds[v].isel(time=0)).values / load  # noqa: E731
    return ds.x.values, ds.y.values, -change("stress_yy"), change("stress_xy")


def at_depth(field, y, depth, surface):
    """The values of a 2D ``field`` (x, y) at ``depth`` below ``surface``, linear between the two cell
    rows (centres ``y``) around it."""
    h = surface - depth
    j = int(np.searchsorted(y, h)) - 1
    w = (h - y[j]) / (y[j + 1] - y[j])
    return (1.0 - w) * field[:, j] + w * field[:, j + 1]
