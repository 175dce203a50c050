"""Time per evaluation of the film models inside a compiled loop (used by the benchmark and the
Fig. 5 reproduction).  Times are measured, never asserted.
"""
from __future__ import annotations

import math
import time

from .._jit import njit_cached
from ._dispatch import SOURCES, packed_force
from .models import film_force, make_packed


@njit_cached(*SOURCES)
def _orbit_loop(mid, pack, n, eps):
    # a whirling, breathing orbit so that every call sees a different state
    acc = 0.0
    for k in range(n):
        a = 0.001 * k
        e = eps * (1.0 + 0.1 * math.sin(7.0 * a))
        X = e * math.sin(a)
        Y = e * math.cos(a)
        fx, fy = packed_force(mid, X, Y, 0.05 * math.cos(3.0 * a), -0.04 * math.sin(5.0 * a),
                              pack)
        acc += fx + fy
    return acc


def us_per_eval(model, ld=1.0, n=200_000, eps=0.5, repeat=3, **options):
    """Best-of-``repeat`` microseconds per evaluation.  Kernel models: inside an njit loop,
    through ``packed_force`` (the entry point the rotor's compiled loop uses);
    ``fdm``/``fdm-gumbel``: one Python call (a full sparse LCP solve) per evaluation.
    """
    if model in ('fdm', 'fdm-gumbel'):
        best = math.inf
        for r in range(repeat):
            t0 = time.perf_counter()
            film_force(model, 0.1 * r, eps, 0.05, -0.04, ld, **options)
            best = min(best, time.perf_counter() - t0)
        return best * 1e6
    mid, pack = make_packed(model, ld, **options)
    _orbit_loop(mid, pack, 10, eps)      # compile / load from cache
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        _orbit_loop(mid, pack, n, eps)
        best = min(best, time.perf_counter() - t0)
    return best / n * 1e6
