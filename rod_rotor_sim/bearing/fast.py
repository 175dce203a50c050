"""``fast``: the converged FDM (Reynolds cavitation) tabulated and interpolated.

Reduction (the exact fact it rests on).  In the line-of-centres frame the Reynolds right-hand
side is ``-rho sin(phi - phi0)``, ``rho = hypot(3(eps - 2 eps th'), 6 eps') >= 0``,
``phi0 = atan2(6 eps', 3(eps - 2 eps th'))``.  The operator depends on eps and L/D only, and the
cavitation LCP (P >= 0, w = A P - f >= 0, P.w = 0) is positively homogeneous in f: if P solves
it for f, then rho P solves it for rho f, rho >= 0.  So the FDM force is exactly
``rho * G(eps, phi0; L/D, film)``; at rho = 0 the film carries no load (P = 0 is the solution).
Both film conditions keep this: the inlet line phi = 0 is fixed in the same frame.

Data: ``data/fast_table.npz`` from :mod:`.generate_table` - G at 10 L/D nodes (0.2 ... 1.8,
geometric), 40 eccentricity nodes ``eps = EPS_MAX (1 - (1 - u)^2)`` (u uniform: dense near
eps = 1), 72 phases, both film conditions, float32 (~0.4 MB).

Interpolation [D]: ``G (1 - eps^2)^1.5`` (bounded as eps -> 1) is splined in log(L/D) once, at
:func:`make_fast_kernel` time; then per cell a C1 bicubic Hermite patch in (u, phi0) with
derivatives from cubic splines (not-a-knot in u, periodic in phi0).  The kernel finds the cell
and evaluates 16 coefficients per component: no allocation, O(1).
"""
from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import numpy as np
from numba import njit

from .._jit import HOT, njit_cached
from . import _kernels as K

DATA = Path(__file__).with_name('data') / 'fast_table.npz'
_HERMITE = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0],
                     [-3.0, 3.0, -2.0, -1.0], [2.0, -2.0, 1.0, 1.0]])


@lru_cache(maxsize=4)
def load_table(path=str(DATA)):
    if not Path(path).exists():
        raise FileNotFoundError(f'{path} missing: run python -m rod_rotor_sim.bearing.'
                                'generate_table')
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def _coef_cache_file(ld, film, path):
    """Disk-cache file of the patches for (ld, film, table): keyed on the table's bytes and
    this file's source (so an edit of the spline code or a regenerated table invalidates it);
    in NUMBA_CACHE_DIR if set, else next to numba's own cache (``__pycache__``).
    """
    import hashlib
    import os
    h = hashlib.sha256()
    h.update(Path(path).read_bytes())
    h.update(Path(__file__).read_bytes())
    h.update(f'{float(ld)!r}|{film}'.encode())
    base = os.environ.get('NUMBA_CACHE_DIR') or str(Path(__file__).parent / '__pycache__')
    return Path(base) / f'fast_coef_{h.hexdigest()[:24]}.npz'


@lru_cache(maxsize=16)
def _coefficients(ld, film, path=str(DATA)):
    """Bicubic patches (coef, du, dphi, eps_max) of the table at L/D ``ld``.  Computed once
    per (ld, film, table) and kept on disk: a warm start loads them (~5 ms) instead of
    importing SciPy and splining (~0.5 s).
    """
    import os
    import tempfile
    t = load_table(path)
    key = f'F_{film}'
    if key not in t:
        raise ValueError(f"film must be one of {[k[2:] for k in t if k.startswith('F_')]}")
    lds = t['ld']
    if not (lds[0] * (1 - 1e-9) <= ld <= lds[-1] * (1 + 1e-9)):
        raise ValueError(f"'fast' is tabulated for L/D in [{lds[0]:.3g}, {lds[-1]:.3g}], "
                         f'got {ld}; use fdm or regenerate the table')
    cache = _coef_cache_file(ld, film, path)
    try:
        with np.load(cache) as z:
            return (np.ascontiguousarray(z['coef']), float(z['du']), float(z['dph']),
                    float(z['eps_max']))
    except (OSError, KeyError, ValueError):
        pass
    out = _compute_coefficients(t, key, ld)
    try:                    # atomic: concurrent workers may write the same entry
        cache.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=cache.parent, suffix='.npz.tmp')
        with os.fdopen(fd, 'wb') as fh:
            np.savez(fh, coef=out[0], du=out[1], dph=out[2], eps_max=out[3])
        os.replace(tmp, cache)
    except OSError:         # read-only install: recompute next time
        pass
    return out


def _compute_coefficients(t, key, ld):
    from scipy.interpolate import CubicSpline      # here: importing the kernels stays light
    lds = t['ld']
    u, eps = t['u'], t['eps']
    tab = t[key].astype(float) * ((1.0 - eps ** 2) ** 1.5)[None, :, None, None]
    g = CubicSpline(np.log(lds), tab, axis=0)(math.log(ld))        # (n_u, n_phi0, 2)
    nu, nph = g.shape[:2]
    du = u[1] - u[0]
    dph = 2 * np.pi / nph
    gp = np.concatenate([g, g[:, :1]], axis=1)
    phis = np.arange(nph + 1) * dph
    fu = CubicSpline(u, g, axis=0)(u, 1) * du
    fp = CubicSpline(phis, gp, axis=1, bc_type='periodic')(phis[:-1], 1) * dph
    fup = CubicSpline(u, fp, axis=0)(u, 1) * du
    # corner data per cell (iu, ip): F[a, b] with a, b in {0, 1}
    nxt = (np.arange(nph) + 1) % nph
    coef = np.zeros((nu - 1, nph, 2, 4, 4))
    for c in range(2):
        def corners(arr):
            return (arr[:-1, :, c], arr[:-1, nxt, c], arr[1:, :, c], arr[1:, nxt, c])
        f00, f01, f10, f11 = corners(g)
        u00, u01, u10, u11 = corners(fu)
        p00, p01, p10, p11 = corners(fp)
        x00, x01, x10, x11 = corners(fup)
        Fm = np.array([[f00, f01, p00, p01], [f10, f11, p10, p11],
                       [u00, u01, x00, x01], [u10, u11, x10, x11]])  # (4, 4, nu-1, nph)
        coef[:, :, c] = np.einsum('ia,abuv,jb->uvij', _HERMITE, Fm, _HERMITE)
    return coef, float(du), float(dph), float(t['eps_max'])


def make_fast_kernel(ld, film='periodic', path=str(DATA)):
    """(fast_kernel, args) for L/D ``ld`` and film condition ``film``."""
    coef, du, dph, eps_max = _coefficients(float(ld), film, path)
    return fast_kernel, (coef, du, dph, eps_max)


@njit(cache=True, inline='always')
def _cell(x, phi0, coef, du, dph):
    """Table cell of (x, phi0) and the local coordinates in it: (iu, t, ip, s); x is clamped to
    the last eps cell, phi0 wraps around the period.
    """
    nu = coef.shape[0]
    nph = coef.shape[1]
    xu = x / du
    iu = int(xu)
    if iu > nu - 1:
        iu = nu - 1
    t = xu - iu
    xp = (phi0 + math.pi) / dph
    ip = int(math.floor(xp))
    s = xp - ip
    return iu, t, ip % nph, s


@njit(cache=True, **HOT)
def fast_rt(eps, vr, vt, coef, du, dph, eps_max):
    """(Fr, Ft) = rho G(eps, phi0) from the bicubic table."""
    A, B = K.reynolds_source(eps, vr, vt)
    rho = math.sqrt(A * A + B * B)      # not hypot (its overflow guard costs; values are O(1))
    if rho == 0.0:
        return 0.0, 0.0
    phi0 = math.atan2(B, A)
    x = 1.0 - math.sqrt(max(0.0, 1.0 - eps / eps_max))
    iu, t, ip, s = _cell(x, phi0, coef, du, dph)
    out0 = 0.0
    out1 = 0.0
    for c in range(2):
        acc = 0.0
        ti = 1.0
        for i in range(4):
            row = coef[iu, ip, c, i, 3]
            row = row * s + coef[iu, ip, c, i, 2]
            row = row * s + coef[iu, ip, c, i, 1]
            row = row * s + coef[iu, ip, c, i, 0]
            acc += ti * row
            ti *= t
        if c == 0:
            out0 = acc
        else:
            out1 = acc
    one = 1.0 - eps * eps
    scale = rho / (one * math.sqrt(one))      # (1 - eps^2)^1.5 without pow
    return scale * out0, scale * out1


@njit_cached(K.__file__, **HOT)
def fast_kernel(X, Y, Xd, Yd, args):
    """Tabulated FDM; args = (coef, du, dphi, eps_max) from :func:`make_fast_kernel`."""
    eps, sn, cs, vr, vt = K.polar_state(X, Y, Xd, Yd)
    Fr, Ft = fast_rt(eps, vr, vt, args[0], args[1], args[2], args[3])
    return K.to_xy(Fr, Ft, sn, cs)


@njit(cache=True, **HOT)
def _patch(x, phi0, coef, du, dph):
    """Bicubic patch at (x, phi0): (h0, h1, dh0/dx, dh1/dx, dh0/dphi0, dh1/dphi0), where
    ``h = G (1 - eps^2)^1.5`` (the splined quantity) and x = 1 - sqrt(1 - eps/eps_max).
    """
    iu, t, ip, s = _cell(x, phi0, coef, du, dph)
    h0 = 0.0
    h1 = 0.0
    ht0 = 0.0
    ht1 = 0.0
    hs0 = 0.0
    hs1 = 0.0
    for c in range(2):
        acc = 0.0
        acc_t = 0.0
        acc_s = 0.0
        ti = 1.0          # t^i
        tim = 0.0         # i t^(i-1)
        for i in range(4):
            c0 = coef[iu, ip, c, i, 0]
            c1 = coef[iu, ip, c, i, 1]
            c2 = coef[iu, ip, c, i, 2]
            c3 = coef[iu, ip, c, i, 3]
            row = ((c3 * s + c2) * s + c1) * s + c0
            drow = (3.0 * c3 * s + 2.0 * c2) * s + c1
            acc += ti * row
            acc_t += tim * row
            acc_s += ti * drow
            tim = (i + 1) * ti
            ti *= t
        if c == 0:
            h0, ht0, hs0 = acc, acc_t, acc_s
        else:
            h1, ht1, hs1 = acc, acc_t, acc_s
    return h0, h1, ht0 / du, ht1 / du, hs0 / dph, hs1 / dph


@njit(cache=True, **HOT)
def fast_rt_jac(eps, vr, vt, coef, du, dph, eps_max):
    """(Fr, Ft) of :func:`fast_rt` and their exact derivatives of the interpolant.

    Returns ``(Fr, Ft, dFr/deps, dFt/deps, dFr/dvr, dFt/dvr, dFr/dvt, dFt/dvt)`` with eps, vr,
    vt held independent (polar derivatives; :func:`fast_xy_jac` chains them to x, y).  From
    ``F = rho G(eps, phi0)``, ``A = 3 (eps - 2 vt) = rho cos phi0``, ``B = 6 vr = rho sin phi0``:
    ``dF/dA = G cos phi0 - G_phi0 sin phi0``, ``dF/dB = G sin phi0 + G_phi0 cos phi0``.
    At rho = 0 (F = 0, a cone point) the one-sided derivatives along +A and +B are returned.
    At eps >= eps_max the eccentricity derivative is 0 (the clamp of the state).
    """
    A, B = K.reynolds_source(eps, vr, vt)      # A = 3 (eps - 2 vt), B = 6 vr (derivatives below)
    rho = math.sqrt(A * A + B * B)
    if rho == 0.0:
        ca, sa = 1.0, 0.0
    else:
        ca, sa = A / rho, B / rho
    phi0 = math.atan2(sa, ca)
    arg = max(0.0, 1.0 - eps / eps_max)
    r = math.sqrt(arg)
    x = 1.0 - r
    h0, h1, hx0, hx1, hp0, hp1 = _patch(x, phi0, coef, du, dph)
    one = 1.0 - eps * eps
    w = 1.0 / (one * math.sqrt(one))          # G = h w, w = (1 - eps^2)^-1.5
    dw = 3.0 * eps * w / one                  # dw/deps
    dxde = 0.5 / (eps_max * r) if r > 0.0 else 0.0
    g0 = h0 * w
    g1 = h1 * w
    ge0 = hx0 * dxde * w + h0 * dw            # dG/deps at fixed phi0
    ge1 = hx1 * dxde * w + h1 * dw
    gp0 = hp0 * w
    gp1 = hp1 * w
    if rho == 0.0:
        # F = 0; derivative along +A is G(eps, 0), along +B is G(eps, pi/2)
        fa0, fa1 = g0, g1
        b0, b1, _a, _b, _c, _d = _patch(x, 0.5 * math.pi, coef, du, dph)
        fb0, fb1 = b0 * w, b1 * w
    else:
        fa0 = g0 * ca - gp0 * sa
        fa1 = g1 * ca - gp1 * sa
        fb0 = g0 * sa + gp0 * ca
        fb1 = g1 * sa + gp1 * ca
    if eps >= eps_max:
        ge0 = 0.0
        ge1 = 0.0
    # A depends on eps (3) and vt (-6), B on vr (6)
    return (rho * g0, rho * g1, rho * ge0 + 3.0 * fa0, rho * ge1 + 3.0 * fa1,
            6.0 * fb0, 6.0 * fb1, -6.0 * fa0, -6.0 * fa1)


@njit(cache=True, **HOT)
def fast_xy_jac(X, Y, Xd, Yd, coef, du, dph, eps_max):
    """(Fx, Fy) of :func:`fast_kernel` and its analytic Jacobian with respect to
    (X, Y, X', Y'): returns ``(Fx, Fy, J)`` as 10 floats, ``Fx, Fy, dFx/dX, dFx/dY, dFx/dX',
    dFx/dY', dFy/dX, dFy/dY, dFy/dX', dFy/dY'`` (dimensionless, as the force).

    Chain rule through the polar state of ``_kernels.polar_state``: e_r = (sin th, cos th) =
    (X, Y)/eps, e_t = (cos th, -sin th), vr = e_r.V, vt = e_t.V, F = Fr e_r + Ft e_t;
    d e_r/d th = e_t, d e_t/d th = -e_r, d th/d(X, Y) = e_t/eps.  Not defined at
    eps <= 1e-12, where the polar frame is undefined (the kernel takes it along the velocity):
    ``_dispatch.packed_force_jac`` uses central differences of the force there.
    """
    eps_raw = math.sqrt(X * X + Y * Y)
    if eps_raw <= 1e-12:
        raise ValueError('fast_xy_jac: undefined at the polar origin (use packed_force_jac)')
    erx = X / eps_raw
    ery = Y / eps_raw
    etx = ery
    ety = -erx
    vr = erx * Xd + ery * Yd
    vt = etx * Xd + ety * Yd
    eps = eps_raw
    clamped = eps > K.EPS_MAX
    if clamped:
        eps = K.EPS_MAX
    Fr, Ft, Fr_e, Ft_e, Fr_r, Ft_r, Fr_t, Ft_t = fast_rt_jac(eps, vr, vt, coef, du, dph,
                                                             eps_max)
    if clamped:
        Fr_e = 0.0
        Ft_e = 0.0
    # d/dX = e_rx d/deps + (e_tx/eps_raw) [d/dth + vt d/dvr - vr d/dvt] (vr, vt via e_r, e_t)
    # polar force derivative along th (frame rotation + vr/vt change), components r and t:
    ar = vt * Fr_r - vr * Fr_t - Ft          # d(F.e_r-part)/dth  incl. d e_t/dth = -e_r
    at = vt * Ft_r - vr * Ft_t + Fr          # d e_r/dth = e_t
    inv = 1.0 / eps_raw
    # dF_(r,t)/dX and /dY in the rotating basis
    rX = Fr_e * erx + ar * etx * inv
    tX = Ft_e * erx + at * etx * inv
    rY = Fr_e * ery + ar * ety * inv
    tY = Ft_e * ery + at * ety * inv
    # velocity derivatives: vr = e_r.V, vt = e_t.V
    rU = Fr_r * erx + Fr_t * etx
    tU = Ft_r * erx + Ft_t * etx
    rW = Fr_r * ery + Fr_t * ety
    tW = Ft_r * ery + Ft_t * ety
    Fx = Fr * erx + Ft * etx
    Fy = Fr * ery + Ft * ety
    return (Fx, Fy,
            rX * erx + tX * etx, rY * erx + tY * etx, rU * erx + tU * etx, rW * erx + tW * etx,
            rX * ery + tX * ety, rY * ery + tY * ety, rU * ery + tU * ety, rW * ery + tW * ety)
