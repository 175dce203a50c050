"""Compiled hot path on bearing pedestals (``support.model = pedestal``, docs/MODEL.md section
14): the 16-DOF twins of the rigid-support kernels in :mod:`._kernels` (force, housing
elimination, Newmark step, block loop, tangent predictor) and the generic entry points over both
support models, :func:`force` and :func:`rhs`, which dispatch on the state's size (12 DOFs:
rigid, 16: pedestals).

This module imports the shared leaf kernels, the parameter/clock indices and the workspace
layout from :mod:`._kernels`; that module imports nothing from here (no cycle).  The rigid
supports' step compiles none of this (docs/ROTOR.md "Cold start").

Pedestals (16 DOFs): the film acts on r = x_journal - x_housing (E: +1 on the journal, -1 on its
housing) and a housing couples to nothing else, so its K0 block is diagonal (D_h = k_p + a0 m_p
+ c1 c_p).  Its two rows, D_h x_h + J (x_j - x_h) = b_h, give x_h = Q (b_h - J x_j) with the
2x2 Q = (D_h - J)^-1, and the journal block becomes S - J - J Q J with the right-hand side
b_j - J Q b_h: the rotor is condensed exactly as on rigid supports and each step adds only 2x2
products per bearing (:func:`_factor_journals_ped`, :func:`_solve_step_ped`).
"""
from __future__ import annotations

import math

from .._jit import HOT, IN_CALLER, INLINE, njit_cached
from ..params.vocabulary import MODEL_FAST
from . import _kernels as _K
from ._kernels import (
    _condense, _FILM_SOURCES, _film_jacobian, _force_rigid, _force_rotor, _jdof, _residual_acc,
    _station, _station_fd_jacobian, _track_contacts, C_DIRTY, C_DT_LAST,
    C_PHI, C_RATE, C_SUB_GOOD, C_SUB_M, C_SUB_MISS, C_SUB_PEAK, C_SUB_REJ, C_SUB_STEPS,
    C_SUB_TANGENT, C_T, C_W, C_W_LAST, C_WDOT, C_WT, EXPLICIT_LEVELS, H0, IS_LENGTH, lu_factor,
    lu_solve, N, N_JOURNAL, N_PED, N_ROTOR, P_ALPHA, P_BETA, P_DIVERGE, P_FILM_ON, P_GAMMA,
    P_GRAV, P_KRUB, P_LOOSE_GAP, P_LOOSE_K, P_LOOSE_ON, P_NCORR, P_PED_REST, P_RUB_EPS,
    P_SUB_MAX, P_SUB_TOL, P_TANGENT, ROW_Q, speed_profile, ST_DIVERGED, ST_EVENTS_FULL, ST_OK,
    step_size, SUB_RELAX, WS_COND, WS_D, WS_K0, WS_STEP, WS_VEC,
)

# numba's own cache only watches this file: every function here is also keyed on the kernels
# it calls and the indices it reads (_kernels.py) and on the film sources
_SOURCES = _FILM_SOURCES + (_K.__file__,)


@njit_cached(*_SOURCES, **HOT)
def force(q, v, wbar, wdot, phi, mid, pk, W, par, f):
    """Right-hand side P(q, q., T) without the linear M, G, K terms, written into ``f``
    (12 DOFs: rigid supports; 16: pedestals), the rotor faults' terms compiled in (their
    flags in ``par`` say which act).
    """
    if q.shape[0] > N:
        _force_ped(q, v, wbar, wdot, phi, mid, pk, W, par, f, par)
    else:
        _force_rigid(q, v, wbar, wdot, phi, mid, pk, W, par, f, par)


@njit_cached(*_SOURCES, **HOT)
def rhs(y, wbar, wdot, phi, mid, pk, minv, G, K, W, par, f, dy):
    """First-order form for the SciPy integrators: y = [q, q.], dy = [q., q..]."""
    n = y.shape[0] // 2
    q = y[:n]
    v = y[n:]
    force(q, v, wbar, wdot, phi, mid, pk, W, par, f)
    for i in range(n):
        dy[i] = v[i]
    _residual_acc(q, v, wbar, f, minv, G, K, par[P_BETA], par, dy[n:])


@njit_cached(*_SOURCES, **INLINE, **HOT)
def _force_ped(q, v, wbar, wdot, phi, mid, pk, W, par, f, faults):
    """:func:`force` on pedestals (``faults``: as ``_kernels._force_rotor``)."""
    _force_rotor(q, v, wbar, wdot, phi, W, par, f, faults)
    _force_ped_rest(q, W, par, f)
    _force_housed(q, v, wbar, mid, pk, par, f)


@njit_cached(*_SOURCES, **INLINE, **HOT)
def _force_ped_rest(q, W, par, f):
    """Pedestals: the housings' weight and the loose hold-down (the film: _force_housed)."""
    g = par[P_GRAV]
    for i in range(N, N_PED):
        f[i] = g * W[i]
    if par[P_LOOSE_ON] != 0.0:
        _looseness(q, par, f)


@njit_cached(*_SOURCES, **INLINE, **HOT)
def _force_housed(q, v, wbar, mid, pk, par, f):
    """Pedestal model (docs/MODEL.md 14.1): the film and the bearing wall act on the journal
    relative to its housing (the bore moves with the housing), and equal and opposite on the
    housing.
    """
    # unrolled by hand (as in _force_rigid): constant indices
    fx, fy = _station(q[0] - q[H0], q[1] - q[H0 + 1], v[0] - v[H0], v[1] - v[H0 + 1],
                      wbar, mid, pk, par)
    f[0] += fx
    f[1] += fy
    f[H0] -= fx
    f[H0 + 1] -= fy
    fx, fy = _station(q[10] - q[H0 + 2], q[11] - q[H0 + 3], v[10] - v[H0 + 2],
                      v[11] - v[H0 + 3], wbar, mid, pk, par)
    f[10] += fx
    f[11] += fy
    f[H0 + 2] -= fx
    f[H0 + 3] -= fy


@njit_cached(*_SOURCES, **HOT)
def _looseness(q, par, f):
    """Loose hold-down (docs/MODEL.md 14.2): beyond the free play ``g`` about its rest
    position the housing also meets the hold-down's contact stiffness k_c (a bilinear,
    dead-band spring per direction; the pedestal's own k_p is linear and in K).
    """
    g = par[P_LOOSE_GAP]
    for s in range(2):
        kc = par[P_LOOSE_K + s]
        if kc == 0.0:
            continue
        for k in range(2):
            i = H0 + 2 * s + k
            d = q[i] - par[P_PED_REST + 2 * s + k]
            if d > g:
                f[i] -= kc * (d - g)
            elif d < -g:
                f[i] -= kc * (d + g)


@njit_cached(*_SOURCES, **INLINE, **HOT)
def _journal_forces_jac_ped(q, v, wbar, mid, pk, par, f, jac):
    """Pedestals: :func:`_journal_forces_jac` of each journal relative to its housing (the
    film and the wall are the housing's), the force's reaction added to the housing.
    """
    for s in range(2):
        o = 10 * s
        h = H0 + 2 * s
        x0 = q[o] - q[h]
        y0 = q[o + 1] - q[h + 1]
        u0 = v[o] - v[h]
        w0 = v[o + 1] - v[h + 1]
        near_wall = par[P_KRUB] > 0.0 and \
            math.sqrt(x0 * x0 + y0 * y0) - par[P_RUB_EPS] > -1e-6
        if mid == MODEL_FAST and par[P_FILM_ON] > 0.0 and not near_wall:
            fx, fy = _film_jacobian(x0, y0, u0, w0, wbar, mid, pk, par, jac, s)
        else:
            fx, fy = _station(x0, y0, u0, w0, wbar, mid, pk, par)
            _station_fd_jacobian(x0, y0, u0, w0, fx, fy, wbar, mid, pk, par, jac, s)
        f[o] += fx
        f[o + 1] += fy
        f[h] -= fx
        f[h + 1] -= fy


@njit_cached(*_SOURCES, **INLINE, **HOT)
def _factor_journals_ped(ws, piv, jac, c1, tangent):
    """Pedestals: LU of S - J - J Q J, with Q, J Q and Q J kept for :func:`_solve_step_ped`
    (see above).
    """
    CD = ws[WS_COND]
    C = ws[WS_STEP]
    for i in range(N_JOURNAL):
        for k in range(N_JOURNAL):
            C[i, k] = CD[N_ROTOR + i, N_ROTOR + k]
    _factor_housings(ws, jac, c1, tangent)
    lu_factor(C, piv, N_JOURNAL)


@njit_cached(*_SOURCES, **INLINE, **HOT)
def _factor_housings(ws, jac, c1, tangent):
    """Pedestals: per bearing Q = (D_h - J)^-1, J Q, Q J into ws[WS_STEP] rows ROW_Q + s, and
    the journal block (ws[WS_STEP][:4, :4]) reduced by J + J Q J (= J Q D_h).
    """
    A0 = ws[WS_K0]
    C = ws[WS_STEP]
    for s in range(2):
        h = H0 + 2 * s
        j00 = j01 = j10 = j11 = 0.0
        if tangent:
            j00 = jac[s, 0, 0] + c1 * jac[s, 0, 2]
            j01 = jac[s, 0, 1] + c1 * jac[s, 0, 3]
            j10 = jac[s, 1, 0] + c1 * jac[s, 1, 2]
            j11 = jac[s, 1, 1] + c1 * jac[s, 1, 3]
        a00 = A0[h, h]
        a11 = A0[h + 1, h + 1]
        d00 = a00 - j00
        d11 = a11 - j11
        r = 1.0 / (d00 * d11 - j01 * j10)
        q00 = d11 * r
        q01 = j01 * r
        q10 = j10 * r
        q11 = d00 * r
        jq00 = j00 * q00 + j01 * q10
        jq01 = j00 * q01 + j01 * q11
        jq10 = j10 * q00 + j11 * q10
        jq11 = j10 * q01 + j11 * q11
        row = C[ROW_Q + s]
        row[0] = q00
        row[1] = q01
        row[2] = q10
        row[3] = q11
        row[4] = jq00
        row[5] = jq01
        row[6] = jq10
        row[7] = jq11
        row[8] = q00 * j00 + q01 * j10
        row[9] = q00 * j01 + q01 * j11
        row[10] = q10 * j00 + q11 * j10
        row[11] = q10 * j01 + q11 * j11
        # J + J Q J = J (I + Q J) = J Q D with D = diag(A0[h, h], A0[h+1, h+1]), since
        # Q (D - J) = I: four products instead of twelve (no difference taken: no cancellation)
        o = 2 * s
        C[o, o] -= jq00 * a00
        C[o, o + 1] -= jq01 * a11
        C[o + 1, o] -= jq10 * a00
        C[o + 1, o + 1] -= jq11 * a11


@njit_cached(*_SOURCES, **INLINE, **HOT)
def _solve_step_ped(b, ws, piv):
    """Pedestals: :func:`_solve_step` with x_journal from b_journal - K0_JR w - J Q b_h, then
    x_h = Q b_h - Q J x_journal (the factors of :func:`_factor_journals_ped`).
    """
    CD = ws[WS_COND]
    C = ws[WS_STEP]
    w8 = C[4]
    x4 = C[5]
    for i in range(N_ROTOR):
        s = 0.0
        for j in range(N_ROTOR):
            s += CD[i, j] * b[2 + j]
        w8[i] = s
    for i in range(N_JOURNAL):
        s = b[_jdof(i)]
        for j in range(N_ROTOR):
            s -= CD[N_ROTOR + i, j] * w8[j]
        x4[i] = s
    _housing_rhs(b, C, x4)
    lu_solve(C, piv, x4, N_JOURNAL)
    for i in range(N_ROTOR):
        s = w8[i]
        for k in range(N_JOURNAL):
            s -= CD[i, N_ROTOR + k] * x4[k]
        b[2 + i] = s
    for i in range(N_JOURNAL):
        b[_jdof(i)] = x4[i]
    _housing_back(b, C, x4)


@njit_cached(*_SOURCES, **INLINE, **HOT)
def _housing_rhs(b, C, x4):
    """Pedestals: the journal right-hand side ``x4`` less J Q b_h (see _solve_step)."""
    for s_ in range(2):
        row = C[ROW_Q + s_]
        h = H0 + 2 * s_
        x4[2 * s_] -= row[4] * b[h] + row[5] * b[h + 1]
        x4[2 * s_ + 1] -= row[6] * b[h] + row[7] * b[h + 1]


@njit_cached(*_SOURCES, **INLINE, **HOT)
def _housing_back(b, C, x4):
    """Pedestals: the housings x_h = Q b_h - Q J x_journal into ``b`` (see _solve_step)."""
    for s_ in range(2):
        row = C[ROW_Q + s_]
        h = H0 + 2 * s_
        bx = b[h]
        by = b[h + 1]
        xj = x4[2 * s_]
        yj = x4[2 * s_ + 1]
        b[h] = row[0] * bx + row[1] * by - (row[8] * xj + row[9] * yj)
        b[h + 1] = row[2] * bx + row[3] * by - (row[10] * xj + row[11] * yj)


@njit_cached(*_SOURCES, **HOT)
def _residual_acc_ped(q, v, f, minv, D, K, out):
    """:func:`_kernels._residual_acc_d` on the 16 DOFs of the pedestal model: the housings'
    rows of D and K are diagonal (the same arithmetic; constant bounds, so both loops unroll).
    """
    for i in range(N):
        s = f[i]
        for j in range(N):
            s -= D[i, j] * v[j] + K[i, j] * q[j]
        out[i] = s * minv[i]
    for i in range(N, N_PED):
        out[i] = (f[i] - D[i, i] * v[i] - K[i, i] * q[i]) * minv[i]


# part of run_block_ped (its one caller), as the rigid _newmark_step of run_block (its call
# passed ~150 scalars each step)
@njit_cached(*_SOURCES, **IN_CALLER, **HOT)
def _newmark_step_ped(dt, w1, wdot, phi1, mid, pk, M, minv, G, K, W, par, clock, q, v, a, ws,
                      piv, q1, v1, a1, f, pt, dq, jac, tangent, faults):
    """:func:`_newmark_step` on pedestals (16 DOFs: the housings' x, y follow the rotor's 12):
    the film on the journals relative to their housings, the housings eliminated per step.
    """
    gam = par[P_GAMMA]
    alp = par[P_ALPHA]
    ncorr = int(par[P_NCORR])
    a0 = 1.0 / (alp * dt * dt)
    c1 = gam / (alp * dt)
    c2 = 1.0 / (alp * dt)
    c3 = 0.5 / alp - 1.0
    c4 = gam / alp - 1.0
    c5 = dt * (0.5 * gam / alp - 1.0)
    D = ws[WS_D]
    n = N_PED
    if dt != clock[C_DT_LAST] or w1 != clock[C_W_LAST] or clock[C_DIRTY] > 0.0:
        _condense(c1, a0, w1, par[P_BETA], M, G, K, par, ws, piv)
        clock[C_DT_LAST] = dt
        clock[C_W_LAST] = w1
        clock[C_DIRTY] = 0.0
    # predictor: nonlinear forces explicit at the state at t, time-dependent terms at t+dt
    if tangent:
        _force_rotor(q, v, w1, wdot, phi1, W, par, f, faults)
        _force_ped_rest(q, W, par, f)
        _journal_forces_jac_ped(q, v, w1, mid, pk, par, f, jac)
    else:
        _force_ped(q, v, w1, wdot, phi1, mid, pk, W, par, f, faults)
    _factor_journals_ped(ws, piv, jac, c1, tangent)
    for r in range(N):
        pt[r] = (a0 * q[r] + c2 * v[r] + c3 * a[r]) * M[r, r]
        dq[r] = c1 * q[r] + c4 * v[r] + c5 * a[r]
    for r in range(N, n):     # housings (pedestals)
        pt[r] = (a0 * q[r] + c2 * v[r] + c3 * a[r]) * M[r, r]
        dq[r] = c1 * q[r] + c4 * v[r] + c5 * a[r]
    for r in range(N):
        s = 0.0
        for c in range(N):
            s += D[r, c] * dq[c]
        pt[r] += f[r] + s
    for r in range(N, n):               # housings: diagonal D
        pt[r] += f[r] + D[r, r] * dq[r]
    if tangent:
        # pedestals: the same on the journal-housing relative motion r, reaction on the housing
        for s_ in range(2):
            o = 10 * s_
            h = H0 + 2 * s_
            for r in range(2):
                acc = 0.0
                for c in range(2):
                    jq = jac[s_, r, c]
                    jv = jac[s_, r, 2 + c]
                    acc += -(jq + c1 * jv) * (q[o + c] - q[h + c]) \
                        - jv * ((c4 + 1.0) * (v[o + c] - v[h + c]) + c5 * (a[o + c] - a[h + c]))
                pt[o + r] += acc
                pt[h + r] -= acc
    _solve_step_ped(pt, ws, piv)
    for r in range(N):
        q1[r] = pt[r]
        d = q1[r] - q[r]
        a1[r] = a0 * d - c2 * v[r] - c3 * a[r]
        v1[r] = c1 * d - c4 * v[r] - c5 * a[r]
    for r in range(N, n):     # housings (pedestals)
        q1[r] = pt[r]
        d = q1[r] - q[r]
        a1[r] = a0 * d - c2 * v[r] - c3 * a[r]
        v1[r] = c1 * d - c4 * v[r] - c5 * a[r]
    # corrections: remove the unbalanced acceleration with the constant K~ (eqs. 50-59)
    nc = max(ncorr, 1)
    for k in range(nc):
        _force_ped(q1, v1, w1, wdot, phi1, mid, pk, W, par, f, faults)
        _residual_acc_ped(q1, v1, f, minv, D, K, dq)
        for r in range(N):
            dq[r] = (dq[r] - a1[r]) * M[r, r]
        for r in range(N, n):     # housings (pedestals)
            dq[r] = (dq[r] - a1[r]) * M[r, r]
        _solve_step_ped(dq, ws, piv)
        if k < ncorr:              # ncorr = 0: the correction only measures the error
            for r in range(N):
                q1[r] += dq[r]
                v1[r] += c1 * dq[r]
                a1[r] += a0 * dq[r]
            for r in range(N, n):     # housings (pedestals)
                q1[r] += dq[r]
                v1[r] += c1 * dq[r]
                a1[r] += a0 * dq[r]
    err = 0.0
    for r in range(N):
        if IS_LENGTH[r]:
            e = abs(dq[r])
            if not e <= err:        # also NaN -> inf below
                err = e if e == e else math.inf
    for r in range(N, n):     # housings (pedestals): lengths
        e = abs(dq[r])
        if not e <= err:
            err = e if e == e else math.inf
    for r in range(N):
        if not (abs(q1[r]) < par[P_DIVERGE] and abs(v1[r]) < 1e3 * par[P_DIVERGE]):
            return math.inf
    for r in range(N, n):     # housings (pedestals)
        if not (abs(q1[r]) < par[P_DIVERGE] and abs(v1[r]) < 1e3 * par[P_DIVERGE]):
            return math.inf
    return err


@njit_cached(*_SOURCES, **HOT)
def run_block_ped(n, mid, pk, M, minv, G, K, W, par, clock, q, v, a, ws, piv, jac,
                  t_out, phi_out, w_out, q_out, h_out, h_scale, hv_scale, ev, ev_kind, ev_n,
                  cstate, cpeak, faults):
    """:func:`run_block` on pedestals (16 DOFs, :func:`_newmark_step_ped`).  ``q_out`` (n, 12)
    rows: the probes' view of the 12 rotor DOFs (journals relative to their housings);
    ``h_out`` (n, 12): the housings' q times ``h_scale`` (the clearance: [m]; xHA, yHA, xHB,
    yHB), their dq/dT times ``hv_scale`` (c omega_ref: [m/s]), and the journals' absolute q
    (xA, yA, xB, yB; dimensionless).  Scaled here, the caller copies nothing per sample.
    ``faults``: as :func:`run_block`.
    """
    vec = ws[WS_VEC]            # scratch vectors (this function allocates nothing)
    f = vec[0]
    pt = vec[1]
    q1 = vec[2]
    v1 = vec[3]
    a1 = vec[4]
    dq = vec[5]
    qw = vec[6]
    vw = vec[7]
    aw = vec[8]
    nd = N_PED                  # DOFs (a constant: the loops unroll)
    tol = par[P_SUB_TOL]
    base_tan = par[P_TANGENT] > 0.0
    # levels: explicit base: 0..n_exp-1 explicit with m = 2^level, then tangent m = 2^(l-n_exp)
    n_exp = 0 if base_tan else EXPLICIT_LEVELS
    # P_SUB_MAX < 1: step control off (integration.step_control = fixed): level 0 only
    top = n_exp + int(round(math.log2(par[P_SUB_MAX]))) if par[P_SUB_MAX] >= 1.0 else 0
    if clock[C_DIRTY] > 0.0:
        # parameters changed (or first call): the acceleration follows from the equation
        # (the pedestals' force itself)
        _force_ped(q, v, clock[C_W], clock[C_WDOT], clock[C_PHI], mid, pk, W, par, f,
                   faults)
        _residual_acc(q, v, clock[C_W], f, minv, G, K, par[P_BETA], par, a)
    lev = min(max(0, int(clock[C_SUB_M])), top)
    for i in range(n):
        dt = step_size(clock[C_W], par)
        while True:
            lin = base_tan or lev >= n_exp
            m = 2 ** (lev - n_exp) if lin else 2 ** lev
            # sub-step 0 reads the state at t (kept until the step is accepted), later ones
            # the intermediate state qw; each writes q1 (m = 1: no copies beyond the plain loop)
            ww = clock[C_W]
            phw = clock[C_PHI]
            wdw = clock[C_WDOT]
            h = dt / m
            emax = 0.0
            for _j in range(m):
                w1, dphi, wdot = speed_profile(ww, clock[C_WT], clock[C_RATE], h)
                phi1 = phw + dphi
                q0, v0, a0 = (q, v, a) if _j == 0 else (qw, vw, aw)
                e = _newmark_step_ped(h, w1, wdot, phi1, mid, pk, M, minv, G, K, W, par, clock,
                                      q0, v0, a0, ws, piv, q1, v1, a1, f, pt, dq, jac, lin,
                                      faults)
                if not e <= emax:
                    emax = e
                if not e <= tol and lev < top:
                    break                       # reject: retry the output step finer
                if e == math.inf:
                    break
                if _j < m - 1:
                    for r in range(nd):
                        qw[r] = q1[r]
                        vw[r] = v1[r]
                        aw[r] = a1[r]
                ww = w1
                phw = phi1
                wdw = wdot
            if emax == math.inf and lev >= top:
                for r in range(nd):
                    a[r] = q1[r]     # hand the offending state to the caller for the message
                clock[C_SUB_M] = lev
                return i, ST_DIVERGED
            if emax <= tol or lev >= top:
                break
            lev += 1
            clock[C_SUB_REJ] += 1.0
        if not emax <= tol:
            clock[C_SUB_MISS] += 1.0            # finest sub-step still above tolerance
        if lev > 0:
            clock[C_SUB_STEPS] += 1.0
            if m > clock[C_SUB_PEAK]:
                clock[C_SUB_PEAK] = m
            if lin and not base_tan:
                clock[C_SUB_TANGENT] += 1.0
            if emax < 0.1 * tol:
                clock[C_SUB_GOOD] += 1.0
                if clock[C_SUB_GOOD] >= SUB_RELAX:
                    lev -= 1
                    clock[C_SUB_GOOD] = 0.0
            else:
                clock[C_SUB_GOOD] = 0.0
        for r in range(nd):
            q[r] = q1[r]
            v[r] = v1[r]
            a[r] = a1[r]
        clock[C_T] += dt
        clock[C_PHI] = phw
        clock[C_W] = ww
        clock[C_WDOT] = wdw
        t_out[i] = clock[C_T]
        phi_out[i] = phw
        w_out[i] = ww
        for r in range(N):
            q_out[i, r] = q1[r]
        for s_ in range(2):     # the probes' view: journals relative to their housings
            for k in range(2):
                q_out[i, 10 * s_ + k] -= q1[H0 + 2 * s_ + k]
        for r in range(nd - N):
            h_out[i, r] = q1[N + r] * h_scale
            h_out[i, nd - N + r] = v1[N + r] * hv_scale
        for s_ in range(2):     # the journals where they are (the validity check's chord)
            h_out[i, 8 + 2 * s_] = q1[10 * s_]
            h_out[i, 9 + 2 * s_] = q1[10 * s_ + 1]
        full = _track_contacts(q, clock[C_T], par, ev, ev_kind, ev_n, cstate, cpeak)
        if full and i + 1 < n:
            clock[C_SUB_M] = lev
            return i + 1, ST_EVENTS_FULL
    clock[C_SUB_M] = lev
    return n, ST_OK
