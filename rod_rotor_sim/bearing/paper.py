"""The paper's approximate analytical film force (Hei & Zheng, eqs. 6-43; docs/MODEL.md 3.2-3.4).

The compiled kernel is :func:`._kernels.paper_kernel` (``make_kernel('paper', ld, zone=...,
n_terms=30, n_q=64)``); this module documents the reading and gives the pressure field for
inspection and tests.

Reading of the paper, step by step ([R] read, [D] decided here)
1. Reynolds equation (4) with R = -3 eps sin + 6 eps' cos + 6 eps th' sin, P(phi, +-1) = 0 [R].
2. Special solution P = Pp1(phi) + Pp2(lam) with Pp2'' = 0 and Pp2(+-1) = 0, so Pp2 = 0 [R];
   H^3 Pp1' = c3 + 6 eps' sin + 3 eps(1 - 2 th') cos (eq. 14) [R], integrated in closed form by
   the Sommerfeld substitution (eqs. 16-17) [R]; the sin/H^3 term in the cancellation-free form
   (cos pa - cos phi)(Ha + H)/(2 H^2 Ha^2) [D, algebraically identical].  The Sommerfeld angle is
   continued across branches so that the integrals are valid on zones longer than pi [D].
3. Pressure zone [pa, pc] (eqs. 18-20).  The extracted eq. 18 reads "phi = phi_a = 0,
   Pp1(phi_a) = 0; phi = phi_c = pi, dPp1/dphi = 0", and eq. 20 fixes c3 from Pp1(phi_c) = 0.
   With phi_c = pi fixed these are three conditions for two constants, so phi_c is read as the
   unknown Reynolds (Swift-Stieber) end: Pp1(pc) = Pp1'(pc) = 0 [R?/D, as docs/MODEL.md 3.3].
   Zones: ``paper`` pa = 0 (default, the paper's eq. 19); ``dynamic`` pa = phi0 (the phase where
   the source changes sign; = paper when static); ``gumbel`` [phi0, phi0 + pi] with
   Pp1 = 0 at both ends.  For ``paper`` the end is searched in (phi0 + pi, min(phi0 + 2 pi, 2 pi)).
   It has a root there exactly when phi0 <= pi/2 (A > 0 or B < 0: the residual at 2 pi is
   rho cos(phi0) (Jc - J0)).  For phi0 > pi/2 no zone from pa = 0 can end with P = P' = 0; the
   former fallback (the full period, P discontinuous at pa) made the force jump by O(100) at
   phi0 = +-pi, where the zone on the other side collapses to zero length, and diverged the
   rotor (issue 13).  There the zone start moves on with phi0: pa = 4 phi0 - 2 pi (0 at pi/2,
   where the root reaches 2 pi; the collapsed zone at pi, as at -pi+), for which a root always
   exists; the force is continuous in (eps, A, B) everywhere [D].
4. Homogeneous part Ph = Ph1(phi) Ph2(lam), Ph2 = cosh(k lam)/cosh k (eq. 31-32) [R].  The
   paper's transformation (33) reduces Ph1 to the Sturm-Liouville problem f'' + mu f = 0 with
   p = 1, q = 0, weight 1 (eq. 36) [R]: f_i = sin(i pi (phi - pa)/(pc - pa)) (eq. 38) [R].
5. Eigenvalue: separation of (4) with H frozen gives k_i = (B/D) i pi/(pc - pa).  The printed
   eq. 37 has D/B; for B/D = 1 (all the paper's cases) both agree; for B/D != 1 only (B/D) gives
   the long-bearing limit (k -> inf, Ph -> 0) and the short-bearing scaling, so (B/D) is used [D].
6. Coefficients r_i = -(2/Delta) int Pp1 f_i (eq. 39-40, orthogonality with weight 1) [R], and
   the effect of H on Ph is dropped in the final formula, exactly as the paper does [R].  This is
   the approximation that costs the accuracy (docs/BEARING.md: 15-45 % low in |F| static).
7. Forces Fr = -int int P cos, Ft = -int int P sin over the zone and lam in [-1, 1]
   (eqs. 21, 41-42), rotated with eq. 43 [R].  Gauss-Legendre with n_q = 64 nodes on the zone;
   the lam integral of cosh(k lam)/cosh k is 2 tanh(k)/k (exact) [D].
8. N = 30 terms (i = 30 in the paper) [R]; the series converges (N = 30 vs 120 within 0.5 %).
"""
from __future__ import annotations


import numpy as np

from . import _kernels as K
from .models import ZONES


def paper_pressure(eps, vr, vt, ld, phi, lam, zone='paper', n_terms=30, n_q=64):
    """Pressure P(phi, lam) of the paper's solution on its zone (zero outside), for arrays
    ``phi`` (rad, from h_max) and ``lam`` (= 2z/B), broadcast against each other.
    """
    A, B = K.reynolds_source(eps, vr, vt)
    phi, lam = np.broadcast_arrays(np.asarray(phi, float), np.asarray(lam, float))
    if A == 0.0 and B == 0.0:
        return np.zeros(phi.shape)
    pa, pc, c3 = K.zone(eps, A, B, ZONES[zone])
    delta = pc - pa
    xi, w = np.polynomial.legendre.leggauss(n_q)
    nodes = pa + (xi + 1.0) * delta / 2.0
    pp_nodes = np.array([K.pp1(eps, A, B, c3, pa, p) for p in nodes])
    i = np.arange(1, n_terms + 1)
    r = -np.array([(w * pp_nodes * np.sin(k * np.pi * (xi + 1.0) / 2.0)).sum() for k in i])
    k = ld * i * np.pi / delta
    # phi inside the zone, measured from pa modulo the period
    t = np.mod(phi - pa, 2 * np.pi)
    inside = t <= delta
    pp = np.array([K.pp1(eps, A, B, c3, pa, pa + x) for x in t.ravel()]).reshape(t.shape)
    ph = np.zeros(t.shape)
    for ri, ki, ii in zip(r, k, i):
        # cosh(k lam)/cosh(k) without overflow
        ph += ri * np.sin(ii * np.pi * t / delta) * np.exp(ki * (np.abs(lam) - 1.0)) * (
            (1.0 + np.exp(-2.0 * ki * np.abs(lam))) / (1.0 + np.exp(-2.0 * ki)))
    return np.where(inside, pp + ph, 0.0)
