"""Compiled hot path: the nonlinear force vector and the (improved) Newmark block loop on rigid
supports, and the leaf kernels shared with the pedestal model.  All quantities dimensionless
(see ``model.py``); time is ``T = omega_ref t``.

The film force is ``bearing._dispatch.packed_force(mid, X, Y, X', Y', pack) -> (Fx, Fy)``
(paper sign, ``' = d/dtau``): the bearing model is an integer id ``mid`` and its data a tuple of
arrays whose types are the same for every model of its family (the table, ``fast``; the
analytic films; ``bearing._dispatch``).  So every function here has one signature per family,
is compiled once and cached on disk (``cache=True``); a fresh process loads it instead of
compiling.

The pedestal twins (``support.model = pedestal``) and the generic ``force`` and ``rhs`` over
both support models are in :mod:`._kernels_ped`, which imports from here (never the reverse).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._jit import HOT, IN_CALLER, INLINE, njit_cached
from ..bearing import _dispatch as BD
from ..bearing._dispatch import packed_force, packed_force_jac
from ..params.vocabulary import IS_TRANSLATION, MODEL_FAST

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
P_SUB_TOL = 26      # step control: error estimate [clearances] above which a step is refined
P_SUB_MAX = 27      # step control: most sub-steps per output step (a power of 2; 0 = off)
P_SEAL_EPS = 28     # seal/casing clearance at the disks [c]; <= 0: no seal
P_SEAL_C = 29       # seal contact damping (same damping ratio as the wall, disk mass)
P_BETA = 30         # shaft/joint damping C = P_BETA K (stiffness-proportional, per unit T)
P_JZ1 = 31          # polar inertia of disk 1 [m c^2] (the Jp wbar. term of a speed change)
P_JZ2 = 32
# --- rotor faults (docs/MODEL.md section 13; rotor/faults.py fills them; all 0 = off) ---------
P_BOW_ON = 33       # 1: shaft bow on: f += BS sin(phi) + BC cos(phi) (K times the rotating bow)
P_BOW_S = 34        # 12 values: BS
P_BOW_C = 46        # 12 values: BC
P_MIS_ON = 58       # 1: coupling at journal A on (misalignment, section 13.2)
P_MIS_K = 59        # mean radial coupling stiffness [m g/c]
P_MIS_KT = 60       # angular coupling stiffness k_theta c/(l^2 m g) [m g/c]
P_MIS_KAPPA = 61    # coupling anisotropy: rotor-fixed stiffnesses k (1 +- kappa)
P_MIS_ANG = 62      # rotor-fixed angle of the coupling's stiff axis from the notch [rad]
P_MIS_DX = 63       # driver shaft offset at the coupling, x [c]
P_MIS_DY = 64       # ... y [c]
P_MIS_AX = 65       # driver shaft slope dx/dz times l/c [c]
P_MIS_AY = 66       # ... dy/dz times l/c
P_CR_MODEL = 67     # breathing joint: 0 off, 1 open, 2 cosine (Mayes-Davies), 3 switching (Gasch)
P_CR_LOSS = 68      # stiffness loss in the weak direction (fraction of the shaft stiffness)
P_CR_ANG = 69       # rotor-fixed angle of the weak direction from the notch [rad]
P_CR_SIGN = 70      # model.k_sign: the y-plane tilt DOF is s theta_x
P_CR_A = 71         # disk 1, 2 axial positions a_j/l (the chord under the joint)
P_CR_KP = 73        # 36 values: the intact shaft's plane stiffness Kp (6 x 6, row-major) on
#                     (wA, w1, w1', w2, w2', wB), w' = thy (x plane) or s thx (y plane)
# --- bearing pedestals (support.model = pedestal, docs/MODEL.md section 14) -------------------
P_PED_C = 109       # 4 values: viscous damping of the housing DOFs (xHA, yHA, xHB, yHB)
#                     [m g/(c omega_ref)] (the stiffness and mass are in K and M)
P_LOOSE_ON = 113    # 1: loose hold-down on (fault 'looseness', section 14.2)
P_LOOSE_GAP = 114   # free play about the rest position [c]
P_LOOSE_K = 115     # 2 values: hold-down contact stiffness at housings A, B [m g/c]
P_PED_REST = 117    # 4 values: rest positions of the housing DOFs [c] (centre of the free play)
N_PAR = 121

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
C_SUB_M = 9         # step-control level now (0 = plain steps; see run_block)
C_SUB_STEPS = 10    # output steps integrated with more than one sub-step (cumulative)
C_SUB_REJ = 11      # rejected output-step attempts (cumulative)
C_SUB_PEAK = 12     # most sub-steps used for one output step
C_SUB_MISS = 13     # output steps accepted above the tolerance at the finest sub-step
C_SUB_GOOD = 14     # consecutive refined steps well inside the tolerance (to coarsen again)
C_SUB_TANGENT = 15  # explicit treatment: output steps that fell back to the tangent one (stiff)
N_CLOCK = 16
#: explicit treatment: sub-step levels (m = 1 ... 2^(EXPLICIT_LEVELS - 1)) before the tangent
#: fallback
EXPLICIT_LEVELS = 5

#: refined output steps well inside the tolerance before the sub-step count halves again
SUB_RELAX = 16.0
#: DOFs that are lengths (clearances): the error estimate is taken over these
IS_LENGTH = np.array(IS_TRANSLATION)

ST_OK = 0
ST_DIVERGED = 1
ST_EVENTS_FULL = 2

N = 12             # rotor DOFs; the rigid-support model has exactly these
#: support.model = pedestal: 4 housing DOFs (xHA, yHA, xHB, yHB) follow the rotor's, so q has
#: N_PED entries.  Every function takes its size from its arrays: a 12-entry state is the
#: rigid-support model, on the same arithmetic as before the pedestals existed.
N_PED = 16
H0 = 12            # first housing DOF
# Functions that call the film force: cached, and recompiled when any bearing source changes
# (numba itself only watches this file).
_FILM_SOURCES = BD.SOURCES


@njit_cached(*_FILM_SOURCES, **INLINE, **HOT)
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
        cx, cy = _wall(X, Y, Xd, Yd, eps, pen, par[P_RUB_C], wbar, par)
        fx += cx
        fy += cy
    return fx, fy


@njit_cached(**HOT)
def _wall(X, Y, Xd, Yd, r, pen, damping, wbar, par):
    """Contact force [m g] of a rigid circular wall on a point at (X, Y), r = |(X, Y)|, pressed
    ``pen`` > 0 clearances into it: penalty ``par[P_KRUB]`` + ``damping`` on the penetration
    rate (the wall only pushes, no adhesion) and Coulomb friction against the surface speed of
    a journal spinning about -z.  The bearing wall (:func:`_station`) and the seal
    (:func:`_seal`) are this model on their own circles.
    """
    nx = X / r
    ny = Y / r
    fn = max(0.0, par[P_KRUB] * pen + damping * (Xd * nx + Yd * ny))
    # unit vector of the surface motion of a journal spinning about -z (from +y to +x)
    tx = ny
    ty = -nx
    vs = Xd * tx + Yd * ty + wbar * par[P_R_C]
    ft = -par[P_MU] * fn * vs / math.sqrt(vs * vs + par[P_VSLIP] ** 2)
    return -fn * nx + ft * tx, -fn * ny + ft * ty


@njit_cached(**HOT)
def _seal(X, Y, Xd, Yd, wbar, par):
    """Seal/casing rub at a disk [m g]: the bearing-wall model (:func:`_wall`) on a circle of
    radius ``par[P_SEAL_EPS]`` clearances about the bearing centre line.
    """
    r = math.sqrt(X * X + Y * Y)
    pen = r - par[P_SEAL_EPS]
    if pen <= 0.0 or par[P_KRUB] <= 0.0:
        return 0.0, 0.0
    return _wall(X, Y, Xd, Yd, r, pen, par[P_SEAL_C], wbar, par)


# The Newmark loop has one step function per support model (_newmark_step here,
# _newmark_step_ped in _kernels_ped.py) and each its own force, Jacobian and solve: pedestal
# code inlined into the rigid-support step, even where it never runs, made that step ~15 %
# slower (larger function, other register and unrolling choices), and called out of line it
# cost the pedestal step ~20 %.
@njit_cached(*_FILM_SOURCES, **HOT)
def _force_rigid(q, v, wbar, wdot, phi, mid, pk, W, par, f, faults):
    """The force P(q, q., T) on rigid supports (12 DOFs; the generic one, over both support
    models: ``_kernels_ped.force``); ``faults``: as :func:`_force_rotor`.
    """
    _force_rotor(q, v, wbar, wdot, phi, W, par, f, faults)
    fx, fy = _station(q[0], q[1], v[0], v[1], wbar, mid, pk, par)
    f[0] += fx
    f[1] += fy
    fx, fy = _station(q[10], q[11], v[10], v[11], wbar, mid, pk, par)
    f[10] += fx
    f[11] += fy


@njit_cached(**INLINE, **HOT)
def _force_rotor(q, v, wbar, wdot, phi, W, par, f, faults):
    """Every term of :func:`force` but the journals' film and wall forces, written into ``f``:
    gravity, unbalance, the spin-up term, the cubic joint stiffness, the seal rub and the rotor
    faults (the 12 rotor DOFs; the housings': _force_ped_rest).  ``faults``: ``par`` when a
    rotor fault is on (its slots are read from it), or None: a rotor without faults, whose
    compile leaves their terms out (``rotor.faults.active``).
    """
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
    if wdot != 0.0:
        # speed change: d/dT of the disks' spin angular momentum wbar Jz about their tilted
        # axes gives wbar. G q next to wbar G q. (docs/MODEL.md 1.2); G[tx, ty] = -Jz
        for j in range(2):
            jz = par[P_JZ1 + j]
            tx = 4 + 4 * j
            f[tx] += wdot * jz * q[tx + 1]
            f[tx + 1] -= wdot * jz * q[tx]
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
    if par[P_SEAL_EPS] > 0.0:
        for j in range(2):
            ix = 2 + 4 * j
            fx, fy = _seal(q[ix], q[ix + 1], v[ix], v[ix + 1], wbar, par)
            f[ix] += fx
            f[ix + 1] += fy
    # None: numba prunes this branch before typing (the step of a rotor without faults
    # compiles none of it: 3.6 G instructions of a cold start, docs/ROTOR.md "Cold start")
    if faults is not None:
        if faults[P_BOW_ON] != 0.0:
            _bow(phi, faults, f)
        if faults[P_MIS_ON] != 0.0:
            _coupling(q, phi, faults, f)
        if faults[P_CR_MODEL] != 0.0:
            _breathing(q, phi, faults, f)


@njit_cached(**HOT)
def _bow(phi, par, f):
    """Shaft bow (docs/MODEL.md 13.1): the shaft's elastic force acts on the deflection from
    its bowed, stress-free shape q_b(phi), which turns with the shaft, so -K (q - q_b) adds
    K q_b(phi) = BS sin(phi) + BC cos(phi) (BS, BC precomputed from K and the bow).
    """
    s = math.sin(phi)
    c = math.cos(phi)
    for i in range(N):
        f[i] += par[P_BOW_S + i] * s + par[P_BOW_C + i] * c


@njit_cached(**HOT)
def _coupling(q, phi, par, f):
    """Flexible coupling at journal A to a misaligned driver (docs/MODEL.md 13.2).

    Radial spring on the offset d - w_A and an angular one on the slope mismatch a - s (s the
    chord slope (wB - wA)/l, applied as the couple -/+ M/l on journals A/B), both with the
    rotor-fixed stiffness k (I + kappa R2(psi)), R2 = [[-cos 2psi, sin 2psi], [sin 2psi,
    cos 2psi]] in (x, y), psi = phi + coupling angle: stiff axis k (1 + kappa), soft k (1 - kappa).
    """
    ps = 2.0 * (phi + par[P_MIS_ANG])
    kap = par[P_MIS_KAPPA]
    c2 = kap * math.cos(ps)
    s2 = kap * math.sin(ps)
    dx = par[P_MIS_DX] - q[0]
    dy = par[P_MIS_DY] - q[1]
    k = par[P_MIS_K]
    f[0] += k * ((1.0 - c2) * dx + s2 * dy)
    f[1] += k * (s2 * dx + (1.0 + c2) * dy)
    kt = par[P_MIS_KT]
    if kt != 0.0:
        ax = par[P_MIS_AX] - (q[10] - q[0])
        ay = par[P_MIS_AY] - (q[11] - q[1])
        mx = kt * ((1.0 - c2) * ax + s2 * ay)
        my = kt * (s2 * ax + (1.0 + c2) * ay)
        f[0] -= mx
        f[1] -= my
        f[10] += mx
        f[11] += my


@njit_cached(**HOT)
def _breathing(q, phi, par, f):
    """Breathing joint / crack (docs/MODEL.md 13.3): the shaft loses the fraction
    ``loss * g`` of its stiffness in the rotor-fixed weak direction n = (sin psi, cos psi),
    psi = phi + angle, so the force K_shaft q is reduced by loss g (n . (Kp w)_i) n at every
    plane pair i.  g = 1 (open), (1 + cos a)/2 (Mayes-Davies; a = angle between n and the
    joint's bending deflection u), 1 if u . n > 0 else 0 (Gasch switching).  u = the mean
    deflection of the two disks from the bearing chord.
    """
    ps = phi + par[P_CR_ANG]
    nx = math.sin(ps)
    ny = math.cos(ps)
    model = par[P_CR_MODEL]
    g = 1.0
    if model > 1.0:
        a1 = par[P_CR_A]
        a2 = par[P_CR_A + 1]
        ux = 0.5 * (q[2] - (1.0 - a1) * q[0] - a1 * q[10] + q[6] - (1.0 - a2) * q[0] - a2 * q[10])
        uy = 0.5 * (q[3] - (1.0 - a1) * q[1] - a1 * q[11] + q[7] - (1.0 - a2) * q[1] - a2 * q[11])
        un = ux * nx + uy * ny
        if model > 2.0:
            g = 1.0 if un > 0.0 else 0.0
        else:
            g = 0.5 * (1.0 + un / math.sqrt(ux * ux + uy * uy + 1e-24))
    if g == 0.0:
        return
    sg = par[P_CR_SIGN]
    # plane pairs: (x DOF, y DOF, y factor): (XA, YA), (XO1, YO1), (TY1, s TX1), (XO2, YO2),
    # (TY2, s TX2), (XB, YB)
    h = g * par[P_CR_LOSS]
    for i in range(6):
        rx = 0.0
        ry = 0.0
        for k in range(6):
            kp = par[P_CR_KP + 6 * k + i]
            rx += kp * q[_PX[k]]
            ry += kp * q[_PY[k]] * _ps_factor(k, sg)
        fn = h * (rx * nx + ry * ny)
        f[_PX[i]] += fn * nx
        f[_PY[i]] += fn * ny * _ps_factor(i, sg)


_PX = (0, 2, 5, 6, 9, 10)       # x-plane DOF of plane pair i (XA, XO1, TY1, XO2, TY2, XB)
_PY = (1, 3, 4, 7, 8, 11)       # y-plane DOF (YA, YO1, TX1, YO2, TX2, YB)


@njit(cache=True, **HOT)
def _ps_factor(i, sg):
    """Factor of the y-plane DOF of pair i: s for the tilts (w' = s thx), 1 otherwise."""
    return sg if (i == 2 or i == 4) else 1.0


@njit_cached(**HOT)
def lu_factor(a, piv, n):
    """In-place LU with partial pivoting of the leading n x n block of ``a``."""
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


@njit_cached(**HOT)
def lu_solve(a, piv, b, n):
    """Solve in place: ``b[:n]`` <- a^-1 b using the factors of :func:`lu_factor`."""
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


@njit_cached(**HOT)
def _residual_acc(q, v, wbar, f, minv, G, K, beta, par, out):
    """Acceleration out = M^-1 (f - (wbar G + beta K) v - K q) (M diagonal; beta K: damping);
    the housing DOFs of the pedestal model (if any): M^-1 (f - k_p q - c_p v).
    """
    for i in range(N):
        s = f[i]
        for j in range(N):
            s -= wbar * G[i, j] * v[j] + K[i, j] * (q[j] + beta * v[j])
        out[i] = s * minv[i]
    for i in range(N, q.shape[0]):      # housings: diagonal, their own damping (not beta)
        out[i] = (f[i] - K[i, i] * q[i] - par[P_PED_C + i - N] * v[i]) * minv[i]


@njit_cached(**HOT)
def speed_profile(w0, wt, rate, dt):
    """Advance the speed over one step.  Returns (w1, dphi, wdot1): speed and its rate at the
    end of the step and the exact angle increment of the piecewise-linear speed.
    """
    if rate > 0.0 and w0 != wt:
        sg = 1.0 if wt > w0 else -1.0
        tr = abs(wt - w0) / rate
        if tr > dt:
            return w0 + sg * rate * dt, w0 * dt + 0.5 * sg * rate * dt * dt, sg * rate
        return wt, w0 * tr + 0.5 * sg * rate * tr * tr + wt * (dt - tr), 0.0
    return wt, wt * dt, 0.0


@njit_cached(**HOT)
def step_size(wbar, par):
    return 2.0 * math.pi / (par[P_SPR] * max(wbar, par[P_W_DT_MIN]))


# --- the step matrix K~ by block elimination ---------------------------------------------
# K~ = K0 - E J E^T: K0 = (1 + c1 beta) K + a0 M + c1 wbar G is constant while the step and the
# speed are, and the tangent treatment changes only the four journal rows/columns (E selects
# the journal DOFs 0, 1, 10, 11; J = dF/dq + c1 dF/dq.).  So the eight rotor DOFs 2-9 are
# eliminated once (_condense) and each step factors only the 4x4 journal Schur complement
# (_factor_journals); a solve (_solve_step) is then three small mat-vecs and a 4x4 LU solve,
# ~6x cheaper than an LU of K~ and its solve.
# Pedestals (16 DOFs): the housings are eliminated per step in _kernels_ped.py (its
# docstring); the rotor is condensed here as on rigid supports.
N_ROTOR = 8         # DOFs 2 ... 9 (disks); rotor index i is DOF 2 + i
N_JOURNAL = 4       # DOFs 0, 1, 10, 11; journal index l is DOF l (l < 2) or l + 8
#: workspace planes ``ws[k]`` (n x n each, :func:`workspace`)
WS_D = 0            # D = wbar G + beta K (velocity matrix; + C_h on the housings)
WS_K0 = 1           # K0 (kept: its housing diagonal D_h is read per step)
WS_COND = 2         # [:8, :8] RR^-1, [:8, 8:12] B = RR^-1 K0_RJ, [8:12, :8] K0_JR,
#                     [8:12, 8:12] Schur S
WS_STEP = 3         # [:4, :4] LU of the journal block (per step), row 4: w (8), row 5: x (4);
#                     rows 6, 7: pedestal A, B: Q, J Q, Q J (2x2 row-major each); scratch
WS_VEC = 4          # rows: scratch vectors of run_block
N_WS = 5
ROW_Q = 6           # WS_STEP row of bearing A's Q, J Q, Q J (B: ROW_Q + 1)


@njit(cache=True, inline='always', **HOT)
def _jdof(i):
    """DOF index of journal index ``i`` (0, 1, 10, 11)."""
    return i if i < 2 else i + 8


def workspace(n: int = N):
    """``(ws, piv, jac)`` for :func:`run_block` on ``n`` DOFs (12 rigid, 16 on pedestals):
    the condensed step matrix (kept between calls, so it is only rebuilt when the step, the
    speed or a parameter changes), its pivots, the journal Jacobian and scratch.
    """
    return np.zeros((N_WS, n, n)), np.zeros(n, dtype=np.int64), np.zeros((2, 2, 4))


@njit_cached(**HOT)
def _condense(c1, a0, w1, beta, M, G, K, par, ws, piv):
    """Eliminate the rotor DOFs from K0 = (1 + c1 beta) K + a0 M + c1 wbar G into ``ws``.

    Writes D = wbar G + beta K, RR^-1 (inverse of K0's 8x8 rotor block), B = RR^-1 K0_RJ (8x4),
    K0_JR (4x8) and the Schur complement S = K0_JJ - K0_JR B (4x4) (layout: ``WS_*``).
    Pedestals (16 DOFs): the housings' diagonal of D (C_h: their damping; the shaft's beta
    does not act on the pedestal) and of K0 (D_h = k_p + a0 m_p + c1 c_p).
    """
    D = ws[WS_D]
    A0 = ws[WS_K0]
    CD = ws[WS_COND]
    SC = ws[WS_STEP]
    for r in range(N):
        for c in range(N):
            D[r, c] = w1 * G[r, c] + beta * K[r, c]
            A0[r, c] = K[r, c] * (1.0 + c1 * beta) + a0 * M[r, c] + c1 * w1 * G[r, c]
    for i in range(N, M.shape[0]):
        ch = par[P_PED_C + i - N]
        D[i, i] = ch
        A0[i, i] = K[i, i] + a0 * M[i, i] + c1 * ch
    for i in range(N_ROTOR):
        for j in range(N_ROTOR):
            SC[i, j] = A0[2 + i, 2 + j]
    lu_factor(SC, piv, N_ROTOR)
    col = SC[N_ROTOR + 2]               # scratch row
    for k in range(N_ROTOR):            # RR^-1, column by column
        for i in range(N_ROTOR):
            col[i] = 1.0 if i == k else 0.0
        lu_solve(SC, piv, col, N_ROTOR)
        for i in range(N_ROTOR):
            CD[i, k] = col[i]
    for i in range(N_ROTOR):
        for k in range(N_JOURNAL):
            s = 0.0
            for j in range(N_ROTOR):
                s += CD[i, j] * A0[2 + j, _jdof(k)]
            CD[i, N_ROTOR + k] = s
    for i in range(N_JOURNAL):
        for j in range(N_ROTOR):
            CD[N_ROTOR + i, j] = A0[_jdof(i), 2 + j]
    for i in range(N_JOURNAL):
        for k in range(N_JOURNAL):
            s = A0[_jdof(i), _jdof(k)]
            for j in range(N_ROTOR):
                s -= CD[N_ROTOR + i, j] * CD[j, N_ROTOR + k]
            CD[N_ROTOR + i, N_ROTOR + k] = s


@njit_cached(**INLINE, **HOT)
def _factor_journals(ws, piv, jac, c1, tangent):
    """LU of S - J, the journal block of K~ after elimination (J = 0: explicit), into
    ws[WS_STEP][:4, :4] with pivots ``piv[:4]``.
    """
    CD = ws[WS_COND]
    C = ws[WS_STEP]
    for i in range(N_JOURNAL):
        for k in range(N_JOURNAL):
            C[i, k] = CD[N_ROTOR + i, N_ROTOR + k]
    if tangent:
        for s in range(2):
            for r in range(2):
                for c in range(2):
                    C[2 * s + r, 2 * s + c] -= jac[s, r, c] + c1 * jac[s, r, 2 + c]
    lu_factor(C, piv, N_JOURNAL)


@njit_cached(**INLINE, **HOT)
def _solve_step(b, ws, piv):
    """Solve K~ x = b in place (``b`` <- x) with the factors of :func:`_condense` and
    :func:`_factor_journals`: w = RR^-1 b_rotor, x_journal = (S - J)^-1 (b_journal - K0_JR w),
    x_rotor = w - B x_journal.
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
    lu_solve(C, piv, x4, N_JOURNAL)
    for i in range(N_ROTOR):
        s = w8[i]
        for k in range(N_JOURNAL):
            s -= CD[i, N_ROTOR + k] * x4[k]
        b[2 + i] = s
    for i in range(N_JOURNAL):
        b[_jdof(i)] = x4[i]


@njit_cached(**HOT)
def _residual_acc_d(q, v, f, minv, D, K, out):
    """Acceleration out = M^-1 (f - D v - K q) with D = wbar G + beta K (+ C_h) from
    :func:`_condense`.  The housings (if any) couple to nothing in D and K: diagonal there.
    """
    for i in range(N):
        s = f[i]
        for j in range(N):
            s -= D[i, j] * v[j] + K[i, j] * q[j]
        out[i] = s * minv[i]
    for i in range(N, q.shape[0]):
        out[i] = (f[i] - D[i, i] * v[i] - K[i, i] * q[i]) * minv[i]


# part of run_block (its one caller; _jit.IN_CALLER): a call passed ~150 scalars (every
# array argument is 7) each step; inlined, a tangent step takes 7 % fewer instructions
@njit_cached(*_FILM_SOURCES, **IN_CALLER, **HOT)
def _newmark_step(dt, w1, wdot, phi1, mid, pk, M, minv, G, K, W, par, clock, q, v, a, ws, piv,
                  q1, v1, a1, f, pt, dq, jac, tangent, faults):
    """One (improved) Newmark step of length ``dt`` from (q, v, a) into (q1, v1, a1).

    Returns the error estimate: the largest translation of the Newton correction that would
    still remove the unbalanced acceleration at the end of the step (the last correction
    applied, or, with no corrections, the one not applied), in clearances.  Non-finite
    values give +inf.  ``tangent``: journal forces linearised into K~ (else explicit).
    ``ws``/``piv``: the workspace of the condensed K~ (rebuilt here when dt, wbar or a
    parameter changed).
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
    if dt != clock[C_DT_LAST] or w1 != clock[C_W_LAST] or clock[C_DIRTY] > 0.0:
        _condense(c1, a0, w1, par[P_BETA], M, G, K, par, ws, piv)
        clock[C_DT_LAST] = dt
        clock[C_W_LAST] = w1
        clock[C_DIRTY] = 0.0
    # predictor: nonlinear forces explicit at the state at t, time-dependent terms at t+dt
    if tangent:
        # inlined by LLVM (_jit.INLINE; a plain call made the default step ~2 % dearer)
        _force_rotor(q, v, w1, wdot, phi1, W, par, f, faults)
        _journal_forces_jac(q, v, w1, mid, pk, par, f, jac)
    else:
        _force_rigid(q, v, w1, wdot, phi1, mid, pk, W, par, f, faults)
    _factor_journals(ws, piv, jac, c1, tangent)
    for r in range(N):
        pt[r] = (a0 * q[r] + c2 * v[r] + c3 * a[r]) * M[r, r]
        dq[r] = c1 * q[r] + c4 * v[r] + c5 * a[r]
    for r in range(N):
        s = 0.0
        for c in range(N):
            s += D[r, c] * dq[c]
        pt[r] += f[r] + s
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
    _solve_step(pt, ws, piv)
    for r in range(N):
        q1[r] = pt[r]
        d = q1[r] - q[r]
        a1[r] = a0 * d - c2 * v[r] - c3 * a[r]
        v1[r] = c1 * d - c4 * v[r] - c5 * a[r]
    # corrections: remove the unbalanced acceleration with the constant K~ (eqs. 50-59)
    nc = max(ncorr, 1)
    for k in range(nc):
        _force_rigid(q1, v1, w1, wdot, phi1, mid, pk, W, par, f, faults)
        _residual_acc_d(q1, v1, f, minv, D, K, dq)
        for r in range(N):
            dq[r] = (dq[r] - a1[r]) * M[r, r]
        _solve_step(dq, ws, piv)
        if k < ncorr:              # ncorr = 0: the correction only measures the error
            for r in range(N):
                q1[r] += dq[r]
                v1[r] += c1 * dq[r]
                a1[r] += a0 * dq[r]
    err = 0.0
    for r in range(N):
        if IS_LENGTH[r]:
            e = abs(dq[r])
            if not e <= err:        # also NaN -> inf below
                err = e if e == e else math.inf
    for r in range(N):
        if not (abs(q1[r]) < par[P_DIVERGE] and abs(v1[r]) < 1e3 * par[P_DIVERGE]):
            return math.inf
    return err


@njit_cached(*_FILM_SOURCES, **HOT)
def run_block(n, mid, pk, M, minv, G, K, W, par, clock, q, v, a, ws, piv, jac,
              t_out, phi_out, w_out, q_out, ev, ev_kind, ev_n, cstate, cpeak, faults):
    """Integrate ``n`` output steps of (improved) Newmark; writes outputs row by row.

    State ``q, v = dq/dT, a = d2q/dT2`` and ``clock`` are updated in place; ``ws, piv, jac``
    (:func:`workspace`) hold the condensed step matrix between calls and the scratch.  Returns
    ``(steps_done, status)``; on ``ST_DIVERGED`` the state is left at the last good step and
    the offending values are in ``a`` (not copied out).  Events: rows of ``ev`` are
    (T, station, eps, penetration, normal force); ``ev_kind`` 0 = start, 1 = end.

    Step control: each output step ``dt`` is integrated in ``m`` equal sub-steps (m = 1, 2, 4,
    ... ``par[P_SUB_MAX]``).  A sub-step whose error estimate (:func:`_newmark_step`) exceeds
    ``par[P_SUB_TOL]`` clearances, or that leaves the finite range, rejects the whole output
    step, which is retried from its start one level finer.  With the explicit treatment the
    levels go m = 1 ... ``EXPLICIT_SUB_MAX`` explicit, then (a stiff state: the light journal
    on the squeeze film near the wall needs steps far below that) the tangent treatment for
    this step, m = 1 ... ``P_SUB_MAX``.  The level drops again after ``SUB_RELAX`` output steps
    well inside the tolerance.  Where a model is smooth and the step adequate (the normal
    case) the level stays 0 and the result is bit-identical to the plain loop.  Counters in
    ``clock`` (C_SUB_*) say what it did.  ``faults``: ``par`` or None (:func:`_force_rotor`;
    each is a signature of its own).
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
    tol = par[P_SUB_TOL]
    base_tan = par[P_TANGENT] > 0.0
    # levels: explicit base: 0..n_exp-1 explicit with m = 2^level, then tangent m = 2^(l-n_exp)
    n_exp = 0 if base_tan else EXPLICIT_LEVELS
    # P_SUB_MAX < 1: step control off (integration.step_control = fixed): level 0 only
    top = n_exp + int(round(math.log2(par[P_SUB_MAX]))) if par[P_SUB_MAX] >= 1.0 else 0
    if clock[C_DIRTY] > 0.0:
        # parameters changed (or first call): the acceleration follows from the equation
        # (the rigid supports' force itself: the generic one would compile the pedestals' too)
        _force_rigid(q, v, clock[C_W], clock[C_WDOT], clock[C_PHI], mid, pk, W, par, f,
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
                e = _newmark_step(h, w1, wdot, phi1, mid, pk, M, minv, G, K, W, par, clock,
                                  q0, v0, a0, ws, piv, q1, v1, a1, f, pt, dq, jac, lin,
                                  faults)
                if not e <= emax:
                    emax = e
                if not e <= tol and lev < top:
                    break                       # reject: retry the output step finer
                if e == math.inf:
                    break
                if _j < m - 1:
                    for r in range(N):
                        qw[r] = q1[r]
                        vw[r] = v1[r]
                        aw[r] = a1[r]
                ww = w1
                phw = phi1
                wdw = wdot
            if emax == math.inf and lev >= top:
                for r in range(N):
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
        for r in range(N):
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
        full = _track_contacts(q, clock[C_T], par, ev, ev_kind, ev_n, cstate, cpeak)
        if full and i + 1 < n:
            clock[C_SUB_M] = lev
            return i + 1, ST_EVENTS_FULL
    clock[C_SUB_M] = lev
    return n, ST_OK


@njit_cached(*_FILM_SOURCES, **INLINE, **HOT)
def _journal_forces_jac(q, v, wbar, mid, pk, par, f, jac):
    """Add both journals' film + wall forces (:func:`_station`) to ``f`` and write their
    Jacobian d(fx, fy)/d(X, Y, X., Y.) into jac[s, i, j] (the tangent treatment's predictor).

    ``fast`` film off the wall: analytic (:func:`_film_jacobian`, the exact derivative of the
    table's interpolant; the force comes from the same call).  Every other model, and a
    journal within 1e-6 c of the wall (rub is not smooth there): forward differences of the
    whole station force (:func:`_station_fd_jacobian`).
    """
    for s in range(2):
        o = 10 * s
        x0 = q[o]
        y0 = q[o + 1]
        u0 = v[o]
        w0 = v[o + 1]
        near_wall = par[P_KRUB] > 0.0 and \
            math.sqrt(x0 * x0 + y0 * y0) - par[P_RUB_EPS] > -1e-6
        if mid == MODEL_FAST and par[P_FILM_ON] > 0.0 and not near_wall:
            fx, fy = _film_jacobian(x0, y0, u0, w0, wbar, mid, pk, par, jac, s)
        else:
            fx, fy = _station(x0, y0, u0, w0, wbar, mid, pk, par)
            _station_fd_jacobian(x0, y0, u0, w0, fx, fy, wbar, mid, pk, par, jac, s)
        f[o] += fx
        f[o + 1] += fy


@njit_cached(*_FILM_SOURCES, **INLINE, **HOT)
def _film_jacobian(X, Y, Xd, Yd, wbar, mid, pk, par, jac, s):
    """Analytic jac[s] of the film force of :func:`_station` (no rub): f = -sigma F(xf, yf,
    X./wf, Y./wf), (xf, yf) = (X, Y) frozen onto the circle eps_film_max beyond it, whose
    derivative is the projection (emax/eps)(I - n n^T).  Returns the film force (fx, fy).
    """
    wf = max(wbar, par[P_W_FILM_MIN])
    sig = par[P_SIGMA_FIX] if par[P_SIGMA_FIX] > 0.0 else par[P_SIGMA1] * wf
    eps = math.sqrt(X * X + Y * Y)
    emax = par[P_EPS_FILM]
    xf = X
    yf = Y
    frozen = eps > emax
    sc = 1.0
    if frozen:
        sc = emax / eps
        xf = X * sc
        yf = Y * sc
    r = packed_force_jac(mid, xf, yf, Xd / wf, Yd / wf, pk)
    a00 = r[2]
    a01 = r[3]
    a10 = r[6]
    a11 = r[7]
    if frozen:
        nx = X / eps
        ny = Y / eps
        p00 = sc * (1.0 - nx * nx)
        p01 = -sc * nx * ny
        p11 = sc * (1.0 - ny * ny)
        a00, a01 = a00 * p00 + a01 * p01, a00 * p01 + a01 * p11
        a10, a11 = a10 * p00 + a11 * p01, a10 * p01 + a11 * p11
    sv = sig / wf
    jac[s, 0, 0] = -sig * a00
    jac[s, 0, 1] = -sig * a01
    jac[s, 0, 2] = -sv * r[4]
    jac[s, 0, 3] = -sv * r[5]
    jac[s, 1, 0] = -sig * a10
    jac[s, 1, 1] = -sig * a11
    jac[s, 1, 2] = -sv * r[8]
    jac[s, 1, 3] = -sv * r[9]
    return -sig * r[0], -sig * r[1]


@njit_cached(*_FILM_SOURCES, **HOT)
def _station_fd_jacobian(x0, y0, u0, w0, fx0, fy0, wbar, mid, pk, par, jac, s):
    """Forward-difference jac[s] of the station force (:func:`_station`) at (x0, y0, u0, w0),
    whose value there is (fx0, fy0).  The step only affects convergence, not the converged
    result.
    """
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


@njit_cached(**HOT)
def _track_contacts(q, T, par, ev, ev_kind, ev_n, cstate, cpeak):
    """Record wall-contact start/end events of both journals; True when the buffer is full.
    ``q`` has the 12 rotor DOFs, or more with the pedestals' housings (journal relative to
    its housing then).
    """
    cap = ev.shape[0]
    for s in range(2):
        ix = 0 if s == 0 else 10
        if q.shape[0] > N:
            eps = math.sqrt((q[ix] - q[H0 + 2 * s]) ** 2 + (q[ix + 1] - q[H0 + 2 * s + 1]) ** 2)
        else:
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
