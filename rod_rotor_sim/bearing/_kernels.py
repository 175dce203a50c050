"""numba kernels of the oil-film force models (dimensionless, docs/MODEL.md section 3).

Every public kernel has the signature ``kernel(X, Y, Xd, Yd, args) -> (Fx, Fy)``:

* ``X, Y`` journal centre in units of the radial clearance c (``(X, Y) = eps (sin th, cos th)``,
  y down, th measured from +y towards +x = direction of rotation),
* ``Xd, Yd`` = dX/dtau, dY/dtau with tau = omega t,
* ``(Fx, Fy)`` the paper's force, positive in the **negative** x / y direction, in units of
  mu omega R^3 B / c^2; the force on the journal is ``-(Fx, Fy)`` in those units
  (``-sigma (Fx, Fy)`` in units of m g).

Inside the kernels the state is used as (eps, sin th, cos th, vr, vt) with ``vr = eps'`` and
``vt = eps th'`` (not th'), so that eps -> 0 is regular; th itself is never formed
(:func:`polar_state`).  The Reynolds right-hand side is
``R(phi) = -A sin(phi) + B cos(phi)`` with ``A = 3 (eps - 2 vt)``, ``B = 6 vr``, i.e.
``R = -rho sin(phi - phi0)``, ``rho = hypot(A, B) >= 0``, ``phi0 = atan2(B, A)``.

Beyond ``EPS_MAX`` the kernels evaluate the film at ``EPS_MAX`` along the same direction, so
they stay finite; the caller (rotor) owns the contact (rub) model beyond its ``eps_film_max``.
No kernel allocates: the paper kernel works on preallocated arrays passed in ``args``; the
kernels are compiled without reference counting (``_jit.HOT``), which numba only accepts for
code that does not allocate.  The FDM helper at the end keeps it.
"""
from __future__ import annotations

import math

from numba import njit

from .._jit import HOT

EPS_MAX = 0.995
TWO_PI = 2.0 * math.pi
HALF_PI = 0.5 * math.pi


@njit(cache=True, inline='always')
def reynolds_source(eps, vr, vt):
    """Coefficients (A, B) of the Reynolds right-hand side R(phi) = -A sin(phi) + B cos(phi):
    A = 3 (eps - 2 vt) (wedge, with the whirl term), B = 6 vr (squeeze); docs/MODEL.md 3.1.
    The one place this is written: every film model (paper, short, long, fdm, fast) uses it.
    """
    return 3.0 * (eps - 2.0 * vt), 6.0 * vr


ZONE_PAPER, ZONE_DYNAMIC, ZONE_GUMBEL = 0, 1, 2


# --------------------------------------------------------------------------- kinematics
@njit(cache=True, inline='always')
def polar_state(X, Y, Xd, Yd):
    """(X, Y, X', Y') -> (eps, sin th, cos th, vr, vt), vr = eps', vt = eps th', th the angle of
    the line of centres from +y towards +x; eps clamped to EPS_MAX.

    At eps = 0 the line of centres is taken along the velocity (the limit of a journal leaving
    the centre), so the force stays continuous in the squeeze velocity.  The angle itself is
    never formed: its sine and cosine are (X, Y)/eps (no atan2/sin/cos in the hot path).
    """
    eps = math.sqrt(X * X + Y * Y)
    if eps > 1e-12:
        s = X / eps
        c = Y / eps
        vr = s * Xd + c * Yd
        vt = c * Xd - s * Yd
    else:
        v = math.sqrt(Xd * Xd + Yd * Yd)
        if v > 0.0:
            s = Xd / v
            c = Yd / v
        else:
            s = 0.0
            c = 1.0
        vr = v
        vt = 0.0
        eps = 0.0
    if eps > EPS_MAX:
        eps = EPS_MAX
    return eps, s, c, vr, vt


@njit(cache=True, inline='always')
def to_xy(Fr, Ft, s, c):
    """Line-of-centres (Fr, Ft) -> (Fx, Fy), paper eq. 43; s, c = sin th, cos th."""
    return Fr * s + Ft * c, Fr * c - Ft * s


# --------------------------------------------------------------------------- primitives
@njit(cache=True, **HOT)
def prim_c(eps, se, q, c, s, phi):
    """prim() with se = sqrt(1 - eps^2), q = (1 - eps^2)^2.5, c, s = cos, sin(phi) given.

    sin/cos of the Sommerfeld angle come algebraically from phi (paper eq. 16), so only one
    atan2 is needed; the branch is the one closest to phi (|alpha - phi| < pi/2 for eps < 1).
    """
    h = 1.0 + eps * c
    sa = se * s / h
    ca = (eps + c) / h
    a = math.atan2(sa, ca)
    a += TWO_PI * math.floor((phi - a) / TWO_PI + 0.5)
    i0 = (a - 2.0 * eps * sa + 0.5 * eps * eps * (a + sa * ca)) / q
    i1 = ((1.0 + eps * eps) * sa - 1.5 * eps * a - 0.5 * eps * sa * ca) / q
    i2 = (0.5 * (a + sa * ca) - 2.0 * eps * sa + eps * eps * a) / q
    return i0, i1, i2


@njit(cache=True, **HOT)
def prim(eps, phi):
    """Antiderivatives from 0 of 1/H^3, cos/H^3 and cos^2/H^3 (H = 1 + eps cos phi), via the
    Sommerfeld substitution (docs/MODEL.md 3.2), continued across branches.
    """
    e2 = 1.0 - eps * eps
    return prim_c(eps, math.sqrt(e2), e2 * e2 * math.sqrt(e2), math.cos(phi), math.sin(phi),
                  phi)


@njit(cache=True, **HOT)
def js(eps, pa, pb):
    """int_pa^pb sin/H^3 = [1/(2 eps H^2)], written without the 1/eps cancellation."""
    ha = 1.0 + eps * math.cos(pa)
    hb = 1.0 + eps * math.cos(pb)
    return (math.cos(pa) - math.cos(pb)) * (ha + hb) / (2.0 * hb * hb * ha * ha)


@njit(cache=True, **HOT)
def jsc(eps, pa, pb):
    """int_pa^pb sin cos/H^3 = [1/(eps^2) (1/H - 1/(2H^2))], cancellation-free form."""
    ca = math.cos(pa)
    cb = math.cos(pb)
    ha = 1.0 + eps * ca
    hb = 1.0 + eps * cb
    return (ca - cb) * (ha * cb + hb * ca) / (2.0 * ha * ha * hb * hb)


@njit(cache=True, **HOT)
def moments(eps, pa, pb):
    """Integrals over [pa, pb] of (1, cos, sin, cos^2, sin cos, sin^2) / H^3."""
    a0, a1, a2 = prim(eps, pa)
    b0, b1, b2 = prim(eps, pb)
    j0 = b0 - a0
    jc = b1 - a1
    jcc = b2 - a2
    return j0, jc, js(eps, pa, pb), jcc, jsc(eps, pa, pb), j0 - jcc


@njit(cache=True, **HOT)
def pp1(eps, A, B, c3, pa, phi):
    """Long-bearing pressure Pp1(phi) with Pp1(pa) = 0 (docs/MODEL.md eq. 17):
    H^3 Pp1' = c3 + A cos(phi) + B sin(phi).
    """
    a0, a1, _ = prim(eps, pa)
    b0, b1, _ = prim(eps, phi)
    return c3 * (b0 - a0) + A * (b1 - a1) + B * js(eps, pa, phi)


@njit(cache=True, **HOT)
def zone(eps, A, B, mode):
    """Pressure zone [pa, pc] and c3 of the long-bearing special solution (docs/MODEL.md 3.3).

    mode 0 'paper': pa = 0, Reynolds end pc; 1 'dynamic': pa = phi0, Reynolds end;
    2 'gumbel': [phi0, phi0 + pi], P = 0 at both ends.  Returns (pa, pc, c3).
    """
    phi0 = math.atan2(B, A)
    if mode == ZONE_GUMBEL:
        pa = phi0
        pc = phi0 + math.pi
        j0, jc, jsn, _, _, _ = moments(eps, pa, pc)
        c3 = -(A * jc + B * jsn) / j0
        return pa, pc, c3
    pa = 0.0 if mode == ZONE_PAPER else phi0
    if mode == ZONE_PAPER and phi0 > HALF_PI:
        # No Reynolds end exists from pa = 0 when phi0 > pi/2 (the full-period fallback had
        # P discontinuous at pa and a force jump at phi0 = +-pi, docs/BEARING.md).  Move the
        # zone start on with phi0 instead: pa = 4 phi0 - 2 pi, 0 at pi/2 (continuous with the
        # root reaching 2 pi there) and the zone collapsing at phi0 = pi exactly as it does
        # at phi0 -> -pi+.  A root then always exists in the bracket below [D].
        pa = 4.0 * phi0 - TWO_PI
    lo = phi0 + math.pi
    hi = phi0 + TWO_PI
    if hi > pa + TWO_PI:       # paper zone: never longer than one period [D]
        hi = pa + TWO_PI
    e2 = 1.0 - eps * eps
    se = math.sqrt(e2)
    q = e2 * e2 * se
    cpa = math.cos(pa)
    a0, a1, _ = prim_c(eps, se, q, cpa, math.sin(pa), pa)
    ha = 1.0 + eps * cpa
    rho = math.hypot(A, B)
    # F(pc) = A Jc + B Js - g(pc) J0 is decreasing on [lo, hi] (F' = -g'(pc) J0, g' > 0)
    pc = hi
    c = math.cos(hi)
    s = math.sin(hi)
    b0, b1, _ = prim_c(eps, se, q, c, s, hi)
    h = 1.0 + eps * c
    fhi = A * (b1 - a1) + B * (cpa - c) * (ha + h) / (2.0 * h * h * ha * ha) \
        - (A * c + B * s) * (b0 - a0)
    if fhi < 0.0:
        pc = lo + 0.4 * (hi - lo)
        for _it in range(60):
            c = math.cos(pc)
            s = math.sin(pc)
            b0, b1, b2 = prim_c(eps, se, q, c, s, pc)
            h = 1.0 + eps * c
            j0 = b0 - a0
            f = A * (b1 - a1) + B * (cpa - c) * (ha + h) / (2.0 * h * h * ha * ha) \
                - (A * c + B * s) * j0
            if f > 0.0:
                lo = pc
            else:
                hi = pc
            if abs(f) <= 1e-14 * rho * j0 or hi - lo < 1e-13:
                break
            dg = -A * s + B * c                     # g'(pc) > 0 on the bracket
            if dg * j0 > 0.0:
                new = pc + f / (dg * j0)            # Newton: F' = -g'(pc) J0
                if not (lo < new < hi):
                    new = 0.5 * (lo + hi)           # bisection safeguard
            else:
                new = 0.5 * (lo + hi)
            if abs(new - pc) < 1e-13:
                pc = new
                break
            pc = new
    c3 = -(A * math.cos(pc) + B * math.sin(pc))
    return pa, pc, c3


# --------------------------------------------------------------------------- classic models
@njit(cache=True, **HOT)
def short_rt(eps, vr, vt, ld):
    """Ocvirk short bearing with squeeze, dynamic pi film on (phi0, phi0 + pi) -> (Fr, Ft).
    lambda-integrated pressure: (2/3) ld^2 (A sin - B cos)/H^3 (docs/MODEL.md 3.6).
    """
    A, B = reynolds_source(eps, vr, vt)
    if A == 0.0 and B == 0.0:
        return 0.0, 0.0
    phi0 = math.atan2(B, A)
    _, _, _, jcc, jscv, jss = moments(eps, phi0, phi0 + math.pi)
    k = 2.0 / 3.0 * ld * ld
    return -k * (A * jscv - B * jcc), -k * (A * jss - B * jscv)


@njit(cache=True, **HOT)
def long_rt(eps, vr, vt, mode):
    """Infinitely long bearing, P = Pp1 on the zone of ``mode`` -> (Fr, Ft).

    With P = 0 at both zone ends, integration by parts gives
    int P cos = -int (c3 + g) sin/H^3 and int P sin = int (c3 + g) cos/H^3; x2 for lambda.
    """
    A, B = reynolds_source(eps, vr, vt)
    if A == 0.0 and B == 0.0:
        return 0.0, 0.0
    pa, pc, c3 = zone(eps, A, B, mode)
    _, jc, jsn, jcc, jscv, jss = moments(eps, pa, pc)
    ipc = -(c3 * jsn + A * jscv + B * jss)
    ips = c3 * jc + A * jcc + B * jscv
    return -2.0 * ipc, -2.0 * ips


@njit(cache=True, **HOT)
def short_kernel(X, Y, Xd, Yd, args):
    """Short (Ocvirk) bearing; args = (ld,)."""
    eps, sn, cs, vr, vt = polar_state(X, Y, Xd, Yd)
    Fr, Ft = short_rt(eps, vr, vt, args[0])
    return to_xy(Fr, Ft, sn, cs)


@njit(cache=True, **HOT)
def long_kernel(X, Y, Xd, Yd, args):
    """Long (Sommerfeld) bearing; args = (zone_mode,) as a float (0 paper, 1 dynamic, 2 gumbel)."""
    eps, sn, cs, vr, vt = polar_state(X, Y, Xd, Yd)
    Fr, Ft = long_rt(eps, vr, vt, int(args[0]))
    return to_xy(Fr, Ft, sn, cs)


# --------------------------------------------------------------------------- paper's solution
@njit(cache=True, inline='always')
def _pp1_node(eps, se, iq, c3, A, B, a0, a1, cpa, ha, k2, c, s, phi):
    """Pp1(phi) with Pp1(pa) = 0 from cos/sin(phi) (the integrand of paper_rt; see pp1)."""
    h = 1.0 + eps * c
    ih = 1.0 / h
    sa = se * s * ih
    ca = (eps + c) * ih
    a = math.atan2(sa, ca)
    a += TWO_PI * math.floor((phi - a) / TWO_PI + 0.5)
    i0 = (a - 2.0 * eps * sa + 0.5 * eps * eps * (a + sa * ca)) * iq
    i1 = ((1.0 + eps * eps) * sa - 1.5 * eps * a - 0.5 * eps * sa * ca) * iq
    return c3 * (i0 - a0) + A * (i1 - a1) + B * (cpa - c) * (ha + h) * (k2 * ih * ih)


@njit(cache=True, **HOT)
def paper_rt(eps, vr, vt, ld, mode, xi, w, ST, ipi, work):
    """Paper's analytical finite-bearing force (docs/MODEL.md 3.4, vectorised) -> (Fr, Ft).

    xi, w: Gauss-Legendre nodes/weights on [-1, 1] (n_q, symmetric: xi[n_q-1-j] = -xi[j]);
    ST[j, i] = sin((i+1) pi (xi_j + 1)/2) (n_q, n_terms); ipi[i] = (i+1) pi; work: scratch
    (7, max(n_q, n_terms)), overwritten (no allocation per call).
    P = Pp1 + sum_i r_i sin(i pi (phi - pa)/D) cosh(k_i lam)/cosh(k_i), k_i = ld i pi / D,
    r_i = -(2/D) int Pp1 sin(i pi (phi - pa)/D) dphi, D = pc - pa.  Integrated over lam in
    [-1, 1]: Pbar = 2 Pp1 + sum_i 2 r_i (tanh k_i / k_i) sin(...).

    Cost (docs/BEARING.md): one cos/sin pair per *pair* of symmetric nodes (angle addition about
    the zone centre), one atan2 per node, the three sine-series projections as contiguous
    inner loops over i (vectorised), and tanh k_i = (1 - E_i)/(1 + E_i) with
    E_i = exp(-2 k_i) from one exp (k_i = (i+1) k_0).  Same sums as the direct form; results
    agree with it to ~1e-13 relative.
    """
    A, B = reynolds_source(eps, vr, vt)
    if A == 0.0 and B == 0.0:
        return 0.0, 0.0
    pa, pc, c3 = zone(eps, A, B, mode)
    half = 0.5 * (pc - pa)
    mid = pa + half
    e2 = 1.0 - eps * eps
    se = math.sqrt(e2)
    q = e2 * e2 * se
    cpa = math.cos(pa)
    a0, a1, _ = prim_c(eps, se, q, cpa, math.sin(pa), pa)
    iq = 1.0 / q
    ha = 1.0 + eps * cpa
    k2 = 0.5 / (ha * ha)
    cm = math.cos(mid)
    sm = math.sin(mid)
    nq = xi.shape[0]
    nt = ST.shape[1]
    for j in range((nq + 1) // 2):
        jj = nq - 1 - j                  # xi[jj] = -xi[j] >= 0
        d = half * xi[jj]
        cd = math.cos(d)
        sd = math.sin(d)
        c = cm * cd - sm * sd            # phi = mid + d
        s = sm * cd + cm * sd
        p = _pp1_node(eps, se, iq, c3, A, B, a0, a1, cpa, ha, k2, c, s, mid + d)
        work[0, jj] = w[jj] * p
        work[1, jj] = w[jj] * c
        work[2, jj] = w[jj] * s
        work[3, jj] = p
        if jj != j:
            c = cm * cd + sm * sd        # phi = mid - d
            s = sm * cd - cm * sd
            p = _pp1_node(eps, se, iq, c3, A, B, a0, a1, cpa, ha, k2, c, s, mid - d)
            work[0, j] = w[j] * p
            work[1, j] = w[j] * c
            work[2, j] = w[j] * s
            work[3, j] = p
    fr = 0.0
    ft = 0.0
    bs = work[4]           # b_i = -r_i
    mc = work[5]
    ms = work[6]
    for i in range(nt):
        bs[i] = 0.0
        mc[i] = 0.0
        ms[i] = 0.0
    for j in range(nq):
        u0 = work[0, j]
        u1 = work[1, j]
        u2 = work[2, j]
        fr -= 2.0 * work[3, j] * u1
        ft -= 2.0 * work[3, j] * u2
        for i in range(nt):
            st = ST[j, i]
            bs[i] += u0 * st
            mc[i] += u1 * st
            ms[i] += u2 * st
    k0 = ld * ipi[0] / (2.0 * half)
    e0 = math.exp(-2.0 * k0)
    ek = 1.0
    for i in range(nt):
        k = ld * ipi[i] / (2.0 * half)
        ek *= e0
        coef = -2.0 * bs[i] * ((1.0 - ek) / (1.0 + ek)) / k
        fr -= coef * mc[i]
        ft -= coef * ms[i]
    return half * fr, half * ft


@njit(cache=True, **HOT)
def paper_kernel(X, Y, Xd, Yd, args):
    """Paper's analytical solution; args = (ld, mode, xi, w, S, ipi, work)."""
    eps, sn, cs, vr, vt = polar_state(X, Y, Xd, Yd)
    Fr, Ft = paper_rt(eps, vr, vt, args[0], int(args[1]), args[2], args[3], args[4], args[5],
                      args[6])
    return to_xy(Fr, Ft, sn, cs)


# --------------------------------------------------------------------------- FDM helper
@njit(cache=True)
def band_cholesky_solve(band, b):
    """Solve S x = b for SPD S in lower band storage band[i, k] = S[i, i - k], k = 0..u.

    Used by the FDM active-set iteration (single-threaded, so it does not fight over the CPU
    with BLAS threads).  ``band`` is overwritten by its Cholesky factor; returns x.
    """
    n, w = band.shape
    u = w - 1
    for i in range(n):
        for k in range(min(i, u), 0, -1):
            j = i - k
            s = band[i, k]
            # sum_p L[i, p] L[j, p] over p in [max(i - u, 0), j)
            for q in range(k + 1, min(i, u) + 1):
                p = i - q
                s -= band[i, q] * band[j, j - p]
            band[i, k] = s / band[j, 0]
        s = band[i, 0]
        for q in range(1, min(i, u) + 1):
            s -= band[i, q] * band[i, q]
        band[i, 0] = math.sqrt(s)
    x = b.copy()
    for i in range(n):                     # L y = b
        s = x[i]
        for q in range(1, min(i, u) + 1):
            s -= band[i, q] * x[i - q]
        x[i] = s / band[i, 0]
    for i in range(n - 1, -1, -1):         # L^T x = y
        s = x[i]
        for q in range(1, min(n - 1 - i, u) + 1):
            s -= band[i + q, q] * x[i + q]
        x[i] = s / band[i, 0]
    return x
