"""Compiled kernel of :func:`rod_rotor_sim.nodes.timing.cubic_interp` (numba, cached on disk).

At the live simulator's tick (~10 grid points, ~45 integration samples) the NumPy formulation
was a few dozen array calls of a few elements each: its call overhead, not the arithmetic, was
most of the resampling's instructions. The kernel does the same floating-point operations in
the same order (the Lagrange factors in ascending m, the stencil's products summed in
ascending j from 0.0), so for two or more columns it gives the NumPy formulation's bits
(``np.einsum`` sums a single column in another order: there the two differ in the last bit).
"""
from __future__ import annotations

from .._jit import HOT, njit_cached


@njit_cached(**HOT)
def cubic_interp_kernel(x, y, xq, out):
    """Piecewise-cubic Lagrange interpolation of ``y`` (n, k) at ``x`` (n,), strictly
    increasing, n >= 2, onto ``xq`` (m,) inside [x[0], x[-1]], into ``out`` (m, k).
    """
    n = x.shape[0]
    k = y.shape[1]
    p = min(4, n)
    a = 0
    for r in range(xq.shape[0]):
        xr = xq[r]
        # a = searchsorted(x, xr, side='right'): where the queries increase (every caller's)
        # it walks on from the last query's, else (and for a NaN) a binary search
        if r > 0 and xr >= xq[r - 1]:
            while a < n and x[a] <= xr:
                a += 1
        else:
            a = 0
            b = n
            while a < b:
                h = (a + b) >> 1
                if x[h] <= xr:
                    a = h + 1
                else:
                    b = h
        # the interval [0, n - 2] and its stencil's first node
        i = min(max(a - 1, 0), n - 2)
        lo = min(max(i - 1, 0), n - p)
        if p == 4:
            # the Lagrange factors of node j in ascending m != j, multiplied left to right:
            # the loop below written out (the same operations in the same order)
            x0 = x[lo]
            x1 = x[lo + 1]
            x2 = x[lo + 2]
            x3 = x[lo + 3]
            w0 = (xr - x1) / (x0 - x1) * ((xr - x2) / (x0 - x2)) * ((xr - x3) / (x0 - x3))
            w1 = (xr - x0) / (x1 - x0) * ((xr - x2) / (x1 - x2)) * ((xr - x3) / (x1 - x3))
            w2 = (xr - x0) / (x2 - x0) * ((xr - x1) / (x2 - x1)) * ((xr - x3) / (x2 - x3))
            w3 = (xr - x0) / (x3 - x0) * ((xr - x1) / (x3 - x1)) * ((xr - x2) / (x3 - x2))
            for c in range(k):
                s = 0.0 + w0 * y[lo, c]
                s += w1 * y[lo + 1, c]
                s += w2 * y[lo + 2, c]
                s += w3 * y[lo + 3, c]
                out[r, c] = s
            continue
        w0 = w1 = w2 = 0.0
        for j in range(p):
            wj = 1.0
            first = True
            for m in range(p):
                if m != j:
                    qm = (xr - x[lo + m]) / (x[lo + j] - x[lo + m])
                    if first:
                        wj = qm
                        first = False
                    else:
                        wj = wj * qm
            if j == 0:
                w0 = wj
            elif j == 1:
                w1 = wj
            else:
                w2 = wj
        for c in range(k):
            s = 0.0 + w0 * y[lo, c]
            s += w1 * y[lo + 1, c]
            if p > 2:
                s += w2 * y[lo + 2, c]
            out[r, c] = s


def warm_up() -> None:
    """Compile (or load) the kernel with the argument types :func:`cubic_interp` passes (the
    live rig's film warm-up calls this: a first compile is ~1.3 CPU s at the first tick).
    """
    import numpy as np
    cubic_interp_kernel(np.arange(5.0), np.zeros((5, 2)), np.array([0.5]), np.empty((1, 2)))
