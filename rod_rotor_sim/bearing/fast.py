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

from .._jit import njit_cached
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


@lru_cache(maxsize=16)
def _coefficients(ld, film, path=str(DATA)):
    from scipy.interpolate import CubicSpline      # here: importing the kernels stays light
    t = load_table(path)
    key = f'F_{film}'
    if key not in t:
        raise ValueError(f"film must be one of {[k[2:] for k in t if k.startswith('F_')]}")
    lds = t['ld']
    if not (lds[0] * (1 - 1e-9) <= ld <= lds[-1] * (1 + 1e-9)):
        raise ValueError(f"'fast' is tabulated for L/D in [{lds[0]:.3g}, {lds[-1]:.3g}], "
                         f'got {ld}; use fdm or regenerate the table')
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


@njit(cache=True)
def fast_rt(eps, vr, vt, coef, du, dph, eps_max):
    """(Fr, Ft) = rho G(eps, phi0) from the bicubic table."""
    A = 3.0 * (eps - 2.0 * vt)
    B = 6.0 * vr
    rho = math.hypot(A, B)
    if rho == 0.0:
        return 0.0, 0.0
    phi0 = math.atan2(B, A)
    x = 1.0 - math.sqrt(max(0.0, 1.0 - eps / eps_max))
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
    ip = ip % nph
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
    scale = rho / (1.0 - eps * eps) ** 1.5
    return scale * out0, scale * out1


@njit_cached(K.__file__)
def fast_kernel(X, Y, Xd, Yd, args):
    """Tabulated FDM; args = (coef, du, dphi, eps_max) from :func:`make_fast_kernel`."""
    eps, th, vr, vt = K.polar_state(X, Y, Xd, Yd)
    Fr, Ft = fast_rt(eps, vr, vt, args[0], args[1], args[2], args[3])
    return K.to_xy(Fr, Ft, th)
