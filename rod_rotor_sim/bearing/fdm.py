"""Finite-difference (finite-volume) reference solution of the dimensionless Reynolds equation

    d/dphi(H^3 dP/dphi) + (D/B)^2 d/dlam(H^3 dP/dlam) = -rho sin(phi - phi0),   H = 1 + eps cos phi

(docs/MODEL.md 3.1; phi from the maximum film thickness in the direction of rotation, lam = 2z/B,
P = p psi^2/(2 mu omega), P(phi, +-1) = 0).  Forces in units of mu omega R^3 B / c^2.

Discretisation [D]
* phi: ``n_phi`` nodes over one period, uniform in the Sommerfeld angle of a *grid* eccentricity
  ``eps_g = stretch * eps`` (spacing proportional to H(eps_g)), which puts the nodes where the
  pressure peak is when eps -> 1.  lam: ``n_lam`` uniform cells on [0, 1] using the symmetry
  dP/dlam(0) = 0 (or on [-1, 1] without it, ``full_lambda=True``, used to test the symmetry).
* Cell-centred fluxes: H^3 at the (mapped) half nodes, the right-hand side integrated exactly
  over each cell, the force integrals with the exact cell integrals of cos/sin (so the scheme
  is second order in the smooth part; the free boundary makes it ~first to second order).
* Reynolds / Swift-Stieber cavitation as the LCP  P >= 0, w = A P - f >= 0, P.w = 0
  (A = -L, an M-matrix), solved by a primal-dual active-set iteration with sparse LU solves;
  it terminates in a finite number of steps (typically 3-8 cold, 1-3 warm-started).
* ``cavitation='gumbel'``: the half-Sommerfeld film - full linear solution, negative pressure
  set to zero afterwards (the classic comparison for pi-film models).
* film condition: ``'periodic'`` (no inlet: the film is periodic in phi) or ``'inlet'``
  (P = 0 on the line phi = 0 at the maximum film thickness, as in Raimondi & Boyd 1958).

Homogeneity: the LCP is positively homogeneous in its right-hand side, so P(rho, phi0) =
rho P(1, phi0).  :class:`FDMGrid` therefore solves the unit problem; ``fdm_force`` scales.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from . import _kernels as K

DEFAULT_N_PHI = 180
DEFAULT_N_LAM = 24
DEFAULT_STRETCH = 0.8


def phi_grid(eps_g, n):
    """Nodes and cell faces in phi: uniform in the Sommerfeld angle of eps_g."""
    kk = math.sqrt((1.0 + eps_g) / (1.0 - eps_g))
    alpha = 2.0 * np.pi * np.arange(n) / n
    half = alpha + np.pi / n

    def phi_of(a):
        return 2.0 * np.arctan2(kk * np.sin(0.5 * a), np.cos(0.5 * a))

    nodes = phi_of(alpha)
    faces = phi_of(half)              # face i is between node i and node i+1
    faces = np.where(faces < nodes, faces + 2 * np.pi, faces)
    return nodes, faces


class FDMGrid:
    """Assembled operator for one (eps, L/D, grid, film); solves the unit-rho problem.

    ``solve(phi0)`` returns (Fr, Ft) per unit rho (line-of-centres frame, paper signs).
    """

    def __init__(self, eps, ld, n_phi=DEFAULT_N_PHI, n_lam=DEFAULT_N_LAM, film='periodic',
                 cavitation='reynolds', stretch=DEFAULT_STRETCH, full_lambda=False):
        self._args = (eps, ld, n_phi, n_lam, film, cavitation, stretch, full_lambda)
        if film not in ('inlet', 'periodic'):
            raise ValueError(f"film must be 'inlet' or 'periodic', got {film!r}")
        if cavitation not in ('reynolds', 'gumbel'):
            raise ValueError(f"cavitation must be 'reynolds' or 'gumbel', got {cavitation!r}")
        self.eps, self.ld, self.cavitation = float(eps), float(ld), cavitation
        n, m = int(n_phi), int(n_lam)
        self.n, self.m = n, m
        phi, face = phi_grid(stretch * eps, n)
        face_lo = np.roll(face, 1)
        face_lo[0] -= 2 * np.pi
        self.phi = phi
        wphi = face - face_lo                      # cell widths
        dphi = np.roll(phi, -1) - phi              # node spacing i -> i+1
        dphi[-1] += 2 * np.pi
        h3f = (1.0 + eps * np.cos(face)) ** 3       # H^3 at faces
        h3n = (1.0 + eps * np.cos(phi)) ** 3
        if full_lambda:
            hl = 2.0 / (m + 1)
            lam = -1.0 + hl * (np.arange(m) + 1)
            wl = np.full(m, hl)
        else:
            hl = 1.0 / m
            lam = hl * np.arange(m)
            wl = np.full(m, hl)
            wl[0] = 0.5 * hl
        self.lam = lam
        self.full = full_lambda
        I, J = np.meshgrid(np.arange(n), np.arange(m), indexing='ij')
        idx = I * m + J
        ae = (h3f / dphi)[:, None] * wl[None, :]               # flux i -> i+1
        dl = (self.ld ** -2) * (h3n * wphi)[:, None] / hl * np.ones((1, m))
        rows, cols, vals = [], [], []
        diag = np.zeros((n, m))
        east = ((I + 1) % n) * m + J
        rows += [idx.ravel(), east.ravel()]
        cols += [east.ravel(), idx.ravel()]
        vals += [-ae.ravel(), -ae.ravel()]
        diag += ae + np.roll(ae, 1, axis=0)
        # lam fluxes: north face always present (Dirichlet P = 0 beyond the last node)
        diag += dl
        north = J + 1 < m
        rows += [idx[north], (idx + 1)[north]]
        cols += [(idx + 1)[north], idx[north]]
        vals += [-dl[north], -dl[north]]
        # south face: couples to j-1 (counted above as its north); at j = 0 symmetry (no
        # flux) or, for the full domain, Dirichlet
        diag[:, 1:] += dl[:, :-1]
        if full_lambda:
            diag[:, 0] += dl[:, 0]
        rows.append(idx.ravel())
        cols.append(idx.ravel())
        vals.append(diag.ravel())
        N = n * m
        self.A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                       np.concatenate(cols))), shape=(N, N))
        self.d = diag.ravel()
        # rhs f = -int R = int sin(phi - phi0) = cos(phi0) fs - sin(phi0) fc
        self.fs = ((np.cos(face_lo) - np.cos(face))[:, None] * wl[None, :]).ravel()
        self.fc = ((np.sin(face) - np.sin(face_lo))[:, None] * wl[None, :]).ravel()
        mult = 1.0 if full_lambda else 2.0
        self.qc = mult * self.fc.copy()            # int cos over cell x lam weight
        self.qs = mult * self.fs.copy()            # int sin over cell x lam weight
        fixed = np.zeros((n, m), bool)
        if film == 'inlet':
            fixed[0, :] = True
        self.fixed = fixed.ravel()
        coo = self.A.tocoo()
        self._coo = (coo.row, coo.col, coo.data)

    def _solve_sub(self, free, f):
        """Solve A_FF P_F = f_F (A symmetric positive definite).  With a fully cavitated phi row
        the free set is numbered from that row, so the lam-fastest numbering gives a band of
        width <= n_lam and a banded Cholesky (LAPACK pbsv) is used; otherwise sparse LU.
        """
        P = np.zeros(self.A.shape[0])
        rows_busy = free.reshape(self.n, self.m).any(axis=1)
        empty = np.flatnonzero(~rows_busy)
        if empty.size:
            start = empty[0]
            order = np.roll(np.arange(self.A.shape[0]), -start * self.m)
            fo = free[order]
            sel = order[fo]                     # free nodes in band order
            pos = np.full(self.A.shape[0], -1)
            pos[sel] = np.arange(sel.size)
            r, c, v = self._coo
            pr, pc = pos[r], pos[c]
            keep = (pr >= 0) & (pc >= 0) & (pr >= pc)
            pr, pc, v = pr[keep], pc[keep], v[keep]
            u = int((pr - pc).max()) if pr.size else 0
            band = np.zeros((sel.size, u + 1))
            band[pr, pr - pc] = v
            P[sel] = K.band_cholesky_solve(band, f[sel])
            return P
        sub = self.A[free][:, free].tocsc()
        P[free] = splu(sub).solve(f[free])
        return P

    def pressure(self, phi0, warm=None, max_iter=400):
        """Unit-rho pressure field (flattened, n_phi x n_lam) and the final free set."""
        f = math.cos(phi0) * self.fs - math.sin(phi0) * self.fc
        if self.cavitation == 'gumbel':
            free = ~self.fixed
            P = self._solve_sub(free, f)
            return np.maximum(P, 0.0), free
        if warm is None and self.n > DEFAULT_N_PHI and not self.full:
            # fine grids: the active set moves ~one node per iteration, so start from the
            # solution of the half grid (coarse-to-fine), interpolated onto this grid
            eps, ld, n_phi, n_lam, film, cav, stretch, full = self._args
            coarse = FDMGrid(eps, ld, n_phi // 2, max(n_lam // 2, 4), film, cav, stretch)
            Pc, _ = coarse.pressure(phi0)
            warm = self._interp_free(coarse, Pc)
        if warm is None:
            # cold start: the long-bearing Reynolds zone (phi0, phi_c) in every lam row
            A, B = 3.0 * math.cos(phi0), 3.0 * math.sin(phi0)
            pa, pc, _ = K.zone(self.eps, A, B, K.ZONE_DYNAMIC)
            inz = ((self.phi - pa) % (2 * np.pi)) < (pc - pa)
            free = (np.repeat(inz, self.m) | (f > 0)) & ~self.fixed
        else:
            free = warm.copy()
        for _ in range(max_iter):
            P = self._solve_sub(free, f)
            w = self.A @ P - f
            new = ((P - w / self.d) > 0.0) & ~self.fixed
            if np.array_equal(new, free):
                return np.maximum(P, 0.0), free
            free = new
        raise RuntimeError(f'active-set LCP did not converge (eps={self.eps}, phi0={phi0})')

    def _interp_free(self, coarse, Pc):
        Pc = Pc.reshape(coarse.n, coarse.m)
        lam_c = np.append(coarse.lam, 1.0)
        Pc = np.hstack([Pc, np.zeros((coarse.n, 1))])
        rows = np.array([np.interp(self.lam, lam_c, Pc[i]) for i in range(coarse.n)])
        src = np.concatenate([coarse.phi - 2 * np.pi, coarse.phi, coarse.phi + 2 * np.pi])
        out = np.empty((self.n, self.m))
        for j in range(self.m):
            out[:, j] = np.interp(self.phi, src, np.tile(rows[:, j], 3))
        return (out.ravel() > 0.0) & ~self.fixed

    def solve(self, phi0, warm=None):
        """(Fr, Ft, free) per unit rho for source -sin(phi - phi0)."""
        P, free = self.pressure(phi0, warm)
        return -(P @ self.qc), -(P @ self.qs), free

    def shifted_free_set(self, P, dphi):
        """Warm start for a source phase moved by dphi: the previous field shifted by dphi
        (exact for eps = 0), interpolated periodically on the non-uniform phi grid.
        """
        Pm = P.reshape(self.n, self.m)
        src = np.concatenate([self.phi - 2 * np.pi, self.phi, self.phi + 2 * np.pi])
        tgt = (self.phi - dphi)
        out = np.empty_like(Pm)
        for j in range(self.m):
            col = np.tile(Pm[:, j], 3)
            out[:, j] = np.interp(tgt, src, col)
        return (out.ravel() > 0.0) & ~self.fixed

    def sweep(self, phi0s):
        """Unit-rho (Fr, Ft) for an increasing sequence of source phases, warm-started."""
        res = np.zeros((len(phi0s), 2))
        warm = None
        P = None
        for c, p0 in enumerate(phi0s):
            if P is not None:
                warm = self.shifted_free_set(P, p0 - phi0s[c - 1])
            P, free = self.pressure(p0, warm)
            res[c] = -(P @ self.qc), -(P @ self.qs)
        return res


def fdm_rt(eps, vr, vt, ld, cavitation='reynolds', film='periodic', n_phi=DEFAULT_N_PHI,
           n_lam=DEFAULT_N_LAM, stretch=DEFAULT_STRETCH):
    """(Fr, Ft) in the line-of-centres frame for eps, vr = eps', vt = eps th'."""
    A, B = K.reynolds_source(eps, vr, vt)
    rho = math.hypot(A, B)
    if rho == 0.0:
        return 0.0, 0.0
    g = FDMGrid(eps, ld, n_phi, n_lam, film, cavitation, stretch)
    fr, ft, _ = g.solve(math.atan2(B, A))
    return rho * fr, rho * ft


def fdm_force(X, Y, Xd, Yd, ld, cavitation='reynolds', film='periodic', n_phi=DEFAULT_N_PHI,
              n_lam=DEFAULT_N_LAM, stretch=DEFAULT_STRETCH, **_ignored):
    """FDM film force (Fx, Fy) (paper signs) for the state (X, Y, X', Y')."""
    if ld <= 0 or not math.isfinite(ld):
        raise ValueError(f'L/D must be > 0, got {ld}')
    eps, sn, cs, vr, vt = K.polar_state(X, Y, Xd, Yd)
    if math.hypot(X, Y) >= 1.0:
        raise ValueError(f'eps = {math.hypot(X, Y):.6g} >= 1: journal touches the bearing')
    eps = math.hypot(X, Y) if eps > 0.0 else 0.0   # no EPS_MAX clamp for the reference
    fr, ft = fdm_rt(eps, vr, vt, ld, cavitation, film, n_phi, n_lam, stretch)
    fx, fy = K.to_xy(fr, ft, sn, cs)
    return float(fx), float(fy)
