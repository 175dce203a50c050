"""Simulation time [s] -> ROS stamp parts, the one conversion every layer uses.

A stamp is integer nanoseconds split into (sec, nanosec): rounding the whole time to the
nanosecond first and splitting after means a fraction within 0.5 ns of a whole second carries
into ``sec`` instead of jumping back (``int(t)`` + ``round(frac * 1e9) % 1e9`` did).
"""
from __future__ import annotations

import numpy as np

NS_PER_S = 1_000_000_000


def time_ns(t: float) -> int:
    """Simulation time ``t`` [s] -> integer nanoseconds (round half to even)."""
    return int(round(float(t) * 1e9))


def stamp_parts(t: float) -> tuple[int, int]:
    """(sec, nanosec) of ``t`` [s]; 0 <= nanosec < 1e9."""
    return divmod(time_ns(t), NS_PER_S)


def stamps_parts(t) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`stamp_parts` of an array of times [s]: (sec, nanosec) int64 arrays,
    element for element equal to the scalar conversion.
    """
    ns = np.rint(np.asarray(t, dtype=float) * 1e9).astype(np.int64)
    return np.divmod(ns, NS_PER_S)


def stamp_seconds(sec: int, nanosec: int) -> float:
    """The inverse: a stamp -> seconds."""
    return sec + nanosec * 1e-9
