"""Compiled hot path: the nonlinear force vector, the (improved) Newmark block loop and the
right-hand side for the SciPy reference.  All quantities dimensionless (see ``model.py``);
time is ``T = omega_ref t``.

The film force is ``bearing._dispatch.packed_force(mid, X, Y, X', Y', pack) -> (Fx, Fy)``
(paper sign, ``' = d/dtau``): the bearing model is an integer id ``mid`` and its data a tuple of
arrays whose types are the same for every model (``bearing.make_packed``).  So every function
here has one signature for all bearing models, is compiled once and cached on disk
(``cache=True``); a fresh process loads it instead of compiling.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._jit import njit_cached
from ..bearing import _dispatch as BD
from ..bearing._dispatch import packed_force

# --- indices into the float parameter vector ``par`` -----------------------------------------
P_SIGMA1 = 0        # sigma at wbar = 1 (sigma = sigma1 wbar in 'speed' mode)
P_SIGMA_FIX = 1     # > 0: sigma held at this value ('fixed' mode); <= 0: speed mode
P_ECC1 = 2          # ebar of disk 1
P_ECC2 = 3
P_PH1 = 4           # unbalance phase of disk 1 [rad]
P_PH2 = 5
P_MO1 = 6           # mbar of disk 1 (unbalance mass)
P_MO2 = 7
P_KR = 8            # cubic joint stiffness KR
P_EPS_FILM = 9      # eps_film_max: film force frozen beyond this circle
P_RUB_EPS = 10      # wall eccentricity
P_KRUB = 11         # wall penalty stiffness [m g / c]
P_MU = 12           # Coulomb friction coefficient
P_R_C = 13          # R/c: slip speed of the journal surface is wbar R/c
P_W_FILM_MIN = 14   # floor of wbar in X' = X./wbar (the film's squeeze speed)
P_SPR = 15          # steps per revolution
P_GAMMA = 16
P_ALPHA = 17
P_NCORR = 18        # improved-Newmark corrections (0 = plain Newmark)
P_W_DT_MIN = 19     # floor of wbar in dt = 2 pi/(S wbar)
P_DIVERGE = 20      # |X| beyond this (clearances) = diverged
P_VSLIP = 21        # friction regularisation speed (clearances per T)
P_GRAV = 22         # gravity factor (1 = on)
P_FILM_ON = 23      # 1 = film forces on
P_TANGENT = 24      # 1 = journal forces linearised into K~ every step; 0 = explicit (paper)
P_RUB_C = 25        # wall contact damping [m g/(c omega_ref)] on the radial penetration rate
N_PAR = 26

# --- indices into the clock vector -------------------------------------------------------------
C_T = 0             # time T
C_PHI = 1           # shaft angle [rad], continuous
C_W = 2             # current wbar
C_WT = 3            # target wbar
C_RATE = 4          # |d wbar/dT| of the ramp (0 = step change)
C_DT_LAST = 5       # dt of the last factorisation
C_W_LAST = 6        # wbar of the last factorisation
C_DIRTY = 7         # 1: parameters changed -> refactor, recompute q.. from the equation
C_WDOT = 8          # d wbar/dT at the current time
N_CLOCK = 9

ST_OK = 0
ST_DIVERGED = 1
ST_EVENTS_FULL = 2

N = 12
# Functions that call the film force: cached, and recompiled when any bearing source changes
# (numba itself only watches this file).
_FILM_SOURCES = BD.SOURCES


@njit_cached(*_FILM_SOURCES, inline='always')
def _station(X, Y, Xd, Yd, wbar, mid, pk, par):
    """Force on one journal [m g] in +x/+y: film (frozen beyond eps_film_max) + wall rub."""
    eps = math.sqrt(X * X + Y * Y)
    fx = 0.0
    fy = 0.0
    if par[P_FILM_ON] > 0.0:
        wf = max(wbar, par[P_W_FILM_MIN])
        # sigma F(X, Y, X./wf, Y./wf) with sigma = sigma1 wf keeps the squeeze film at rest
        sig = par[P_SIGMA_FIX] if par[P_SIGMA_FIX] > 0.0 else par[P_SIGMA1] * wf
        xf = X
        yf = Y
        emax = par[P_EPS_FILM]
        if eps > emax:          # film models are singular at eps = 1: freeze on the circle
            s = emax / eps
            xf = X * s
            yf = Y * s
        Fx, Fy = packed_force(mid, xf, yf, Xd / wf, Yd / wf, pk)
        fx = -sig * Fx
        fy = -sig * Fy
    pen = eps - par[P_RUB_EPS]
    if pen > 0.0 and par[P_KRUB] > 0.0:
        nx = X / eps
        ny = Y / eps
        # penalty + damping on the penetration rate; the wall only pushes (no adhesion)
        fn = max(0.0, par[P_KRUB] * pen + par[P_RUB_C] * (Xd * nx + Yd * ny))
        # unit vector of the surface motion of a journal spinning about -z (from +y to +x)
        tx = ny
        ty = -nx
        vs = Xd * tx + Yd * ty + wbar * par[P_R_C]
        ft = -par[P_MU] * fn * vs / math.sqrt(vs * vs + par[P_VSLIP] ** 2)
        fx += -fn * nx + ft * tx
        fy += -fn * ny + ft * ty
    return fx, fy


@njit_cached(*_FILM_SOURCES)
def force(q, v, wbar, wdot, phi, mid, pk, W, par, f):
    """Right-hand side P(q, q., T) without the linear M, G, K terms, written into ``f``."""
    g = par[P_GRAV]
    for i in range(N):
        f[i] = g * W[i]
    w2 = wbar * wbar
    for j in range(2):
        me = par[P_MO1 + j] * par[P_ECC1 + j]
        if me != 0.0:
            ph = phi + par[P_PH1 + j]
            s = math.sin(ph)
            c = math.cos(ph)
            ix = 2 + 4 * j
            f[ix] += me * (w2 * s - wdot * c)
            f[ix + 1] += me * (w2 * c + wdot * s)
    kr = par[P_KR]
    if kr != 0.0:
        dx = q[6] - q[2]
        dy = q[7] - q[3]
        fx = kr * dx * dx * dx
        fy = kr * dy * dy * dy
        f[2] += fx
        f[3] += fy
        f[6] -= fx
        f[7] -= fy
    fx, fy = _station(q[0], q[1], v[0], v[1], wbar, mid, pk, par)
    f[0] += fx
    f[1] += fy
    fx, fy = _station(q[10], q[11], v[10], v[11], wbar, mid, pk, par)
    f[10] += fx
    f[11] += fy


@njit(cache=True)
def lu_factor(a, piv):
    """In-place LU with partial pivoting of a small dense matrix."""
    n = a.shape[0]
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                t = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = t
        d = a[k, k]
        for i in range(k + 1, n):
            a[i, k] /= d
            m = a[i, k]
            if m != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= m * a[k, j]


@njit(cache=True)
def lu_solve(a, piv, b):
    """Solve in place: ``b`` <- a^-1 b using the factors of :func:`lu_factor`."""
    n = a.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            t = b[k]
            b[k] = b[p]
            b[p] = t
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= a[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= a[i, j] * b[j]
        b[i] = s / a[i, i]


@njit(cache=True)
def _residual_acc(q, v, wbar, f, minv, G, K, out):
    """out = M^-1 (f - wbar G v - K q) (M diagonal)."""
    for i in range(N):
        s = f[i]
        for j in range(N):
            s -= wbar * G[i, j] * v[j] + K[i, j] * q[j]
        out[i] = s * minv[i]


@njit(cache=True)
def speed_profile(w0, wt, rate, dt):
    """Advance the speed over one step.  Returns (w1, dphi, wdot1): speed and its rate at the
    end of the step and the exact angle increment of the piecewise-linear speed."""
    if rate > 0.0 and w0 != wt:
        sg = 1.0 if wt > w0 else -1.0
        tr = abs(wt - w0) / rate
        if tr > dt:
            return w0 + sg * rate * dt, w0 * dt + 0.5 * sg * rate * dt * dt, sg * rate
        return wt, w0 * tr + 0.5 * sg * rate * tr * tr + wt * (dt - tr), 0.0
    return wt, wt * dt, 0.0


@njit(cache=True)
def step_size(wbar, par):
    return 2.0 * math.pi / (par[P_SPR] * max(wbar, par[P_W_DT_MIN]))


@njit_cached(*_FILM_SOURCES)
def run_block(n, mid, pk, M, minv, G, K, W, par, clock, q, v, a, Kt, piv,
              t_out, phi_out, w_out, q_out, ev, ev_kind, ev_n, cstate, cpeak):
    """Integrate ``n`` steps of (improved) Newmark; writes outputs row by row.

    State ``q, v = dq/dT, a = d2q/dT2`` and ``clock`` are updated in place.  Returns
    ``(steps_done, status)``; on ``ST_DIVERGED`` the state is left at the last finite step and
    ``q``/``v`` hold the offending values in ``a`` (not copied out).  Events: rows of ``ev`` are
    (T, station, eps, penetration, normal force); ``ev_kind`` 0 = start, 1 = end.
    """
    f = np.empty(N)
    pt = np.empty(N)
    q1 = np.empty(N)
    v1 = np.empty(N)
    a1 = np.empty(N)
    dq = np.empty(N)
    gam = par[P_GAMMA]
    alp = par[P_ALPHA]
    ncorr = int(par[P_NCORR])
    lim = par[P_DIVERGE]
    tangent = par[P_TANGENT] > 0.0
    jac = np.zeros((2, 2, 4))
    if clock[C_DIRTY] > 0.0:
        # parameters changed (or first call): the acceleration follows from the equation
        force(q, v, clock[C_W], clock[C_WDOT], clock[C_PHI], mid, pk, W, par, f)
        _residual_acc(q, v, clock[C_W], f, minv, G, K, a)
    for i in range(n):
        w0 = clock[C_W]
        dt = step_size(w0, par)
        w1, dphi, wdot = speed_profile(w0, clock[C_WT], clock[C_RATE], dt)
        phi1 = clock[C_PHI] + dphi
        a0 = 1.0 / (alp * dt * dt)
        c1 = gam / (alp * dt)
        c2 = 1.0 / (alp * dt)
        c3 = 0.5 / alp - 1.0
        c4 = gam / alp - 1.0
        c5 = dt * (0.5 * gam / alp - 1.0)
        # predictor: nonlinear forces explicit at the state at t, time-dependent terms at t+dt
        force(q, v, w1, wdot, phi1, mid, pk, W, par, f)
        if tangent:
            _journal_jacobian(q, v, w1, mid, pk, par, jac, f, W)
            for r in range(N):
                for c in range(N):
                    Kt[r, c] = K[r, c] + a0 * M[r, c] + c1 * w1 * G[r, c]
            for s in range(2):
                o = 10 * s
                for r in range(2):
                    for c in range(2):
                        Kt[o + r, o + c] -= jac[s, r, c] + c1 * jac[s, r, 2 + c]
            lu_factor(Kt, piv)
            clock[C_DIRTY] = 0.0
        elif dt != clock[C_DT_LAST] or w1 != clock[C_W_LAST] or clock[C_DIRTY] > 0.0:
            for r in range(N):
                for c in range(N):
                    Kt[r, c] = K[r, c] + a0 * M[r, c] + c1 * w1 * G[r, c]
            lu_factor(Kt, piv)
            clock[C_DT_LAST] = dt
            clock[C_W_LAST] = w1
            clock[C_DIRTY] = 0.0
        for r in range(N):
            pt[r] = (a0 * q[r] + c2 * v[r] + c3 * a[r]) * M[r, r]
        for r in range(N):
            s = 0.0
            for c in range(N):
                s += G[r, c] * (c1 * q[c] + c4 * v[c] + c5 * a[c])
            pt[r] += f[r] + w1 * s
        if tangent:
            # linearly implicit journal forces: f(q1, v1) ~ f + Jq dq + Jv dv, dv from Newmark
            for s_ in range(2):
                o = 10 * s_
                for r in range(2):
                    acc = 0.0
                    for c in range(2):
                        jq = jac[s_, r, c]
                        jv = jac[s_, r, 2 + c]
                        acc += -(jq + c1 * jv) * q[o + c] \
                            - jv * ((c4 + 1.0) * v[o + c] + c5 * a[o + c])
                    pt[o + r] += acc
        lu_solve(Kt, piv, pt)
        for r in range(N):
            q1[r] = pt[r]
            d = q1[r] - q[r]
            a1[r] = a0 * d - c2 * v[r] - c3 * a[r]
            v1[r] = c1 * d - c4 * v[r] - c5 * a[r]
        # corrections: remove the unbalanced acceleration with the constant K~ (eqs. 50-59)
        for _k in range(ncorr):
            force(q1, v1, w1, wdot, phi1, mid, pk, W, par, f)
            _residual_acc(q1, v1, w1, f, minv, G, K, dq)
            for r in range(N):
                dq[r] = (dq[r] - a1[r]) * M[r, r]
            lu_solve(Kt, piv, dq)
            for r in range(N):
                q1[r] += dq[r]
                v1[r] += c1 * dq[r]
                a1[r] += a0 * dq[r]
        bad = False
        for r in range(N):
            if not (abs(q1[r]) < lim and abs(v1[r]) < 1e3 * lim):   # also catches NaN
                bad = True
        if bad:
            for r in range(N):
                a[r] = q1[r]     # hand the offending state to the caller for the message
            return i, ST_DIVERGED
        for r in range(N):
            q[r] = q1[r]
            v[r] = v1[r]
            a[r] = a1[r]
        clock[C_T] += dt
        clock[C_PHI] = phi1
        clock[C_W] = w1
        clock[C_WDOT] = wdot
        t_out[i] = clock[C_T]
        phi_out[i] = phi1
        w_out[i] = w1
        for r in range(N):
            q_out[i, r] = q1[r]
        full = _track_contacts(q, clock[C_T], par, ev, ev_kind, ev_n, cstate, cpeak)
        if full and i + 1 < n:
            return i + 1, ST_EVENTS_FULL
    return n, ST_OK


@njit_cached(*_FILM_SOURCES)
def _journal_jacobian(q, v, wbar, mid, pk, par, jac, f, W):
    """Forward-difference Jacobian d(fx, fy)/d(X, Y, X., Y.) of both journals' film + rub
    forces; jac[s, i, j].  The step only affects convergence, not the converged result."""
    for s in range(2):
        o = 10 * s
        x0 = q[o]
        y0 = q[o + 1]
        u0 = v[o]
        w0 = v[o + 1]
        # base value = journal rows of the force vector minus their weight (nothing else acts)
        fx0 = f[o] - par[P_GRAV] * W[o]
        fy0 = f[o + 1] - par[P_GRAV] * W[o + 1]
        for j in range(4):
            st0 = x0
            if j == 1:
                st0 = y0
            elif j == 2:
                st0 = u0
            elif j == 3:
                st0 = w0
            h = 1e-7 * (1.0 + abs(st0))
            if j == 0:
                fx, fy = _station(x0 + h, y0, u0, w0, wbar, mid, pk, par)
            elif j == 1:
                fx, fy = _station(x0, y0 + h, u0, w0, wbar, mid, pk, par)
            elif j == 2:
                fx, fy = _station(x0, y0, u0 + h, w0, wbar, mid, pk, par)
            else:
                fx, fy = _station(x0, y0, u0, w0 + h, wbar, mid, pk, par)
            jac[s, 0, j] = (fx - fx0) / h
            jac[s, 1, j] = (fy - fy0) / h


@njit(cache=True)
def _track_contacts(q, T, par, ev, ev_kind, ev_n, cstate, cpeak):
    """Record wall-contact start/end events of both journals; True when the buffer is full."""
    cap = ev.shape[0]
    for s in range(2):
        ix = 0 if s == 0 else 10
        eps = math.sqrt(q[ix] ** 2 + q[ix + 1] ** 2)
        pen = eps - par[P_RUB_EPS]
        if pen > 0.0:
            fn = par[P_KRUB] * pen
            if cstate[s] == 0:
                cstate[s] = 1
                k = ev_n[0]
                ev[k, 0] = T
                ev[k, 1] = s
                ev[k, 2] = eps
                ev[k, 3] = pen
                ev[k, 4] = fn
                ev_kind[k] = 0
                ev_n[0] = k + 1
                cpeak[s, 0] = eps
                cpeak[s, 1] = pen
                cpeak[s, 2] = fn
            elif pen > cpeak[s, 1]:
                cpeak[s, 0] = eps
                cpeak[s, 1] = pen
                cpeak[s, 2] = fn
        elif cstate[s] == 1:
            cstate[s] = 0
            k = ev_n[0]
            ev[k, 0] = T
            ev[k, 1] = s
            ev[k, 2] = cpeak[s, 0]      # end events carry the peak of the contact
            ev[k, 3] = cpeak[s, 1]
            ev[k, 4] = cpeak[s, 2]
            ev_kind[k] = 1
            ev_n[0] = k + 1
    return ev_n[0] >= cap - 2


@njit_cached(*_FILM_SOURCES)
def rhs(y, wbar, wdot, phi, mid, pk, minv, G, K, W, par, f, dy):
    """First-order form for the SciPy integrators: y = [q, q.], dy = [q., q..]."""
    q = y[:N]
    v = y[N:]
    force(q, v, wbar, wdot, phi, mid, pk, W, par, f)
    for i in range(N):
        dy[i] = v[i]
    _residual_acc(q, v, wbar, f, minv, G, K, dy[N:])
