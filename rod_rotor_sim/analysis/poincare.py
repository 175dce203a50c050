"""Once-per-revolution (Poincaré) sections of rotor signals.

Two sources of the section instants:

* offline, from the continuous (unwrapped) shaft angle [rad] that the simulator returns:
  :func:`from_angle` samples every signal where the angle crosses ``phase + 2 pi k``;
* on streams, from keyphasor instants [s] (one pulse per revolution):
  :func:`from_keyphasor` interpolates the signals at the key times.

Both interpolate with a local cubic (4-point Lagrange) polynomial, so a section that falls between
two samples is recovered to O(dt^4) rather than the O(dt^2) of linear interpolation; when the
section falls on a sample (the simulator's ``steps_per_rev`` grid) the sample is returned exactly.
Everything here is pure NumPy and O(n) in the window length, cheap enough for a live node.
"""
from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def _as_2d(sig, n: int) -> tuple[np.ndarray, bool]:
    a = np.asarray(sig, dtype=float)
    if a.shape[0] != n:
        raise ValueError(f'signal has {a.shape[0]} samples, the time base has {n}')
    if a.ndim == 1:
        return a[:, None], True
    return a.reshape(n, -1), False


def _cubic_at(values: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """Evaluate ``values`` (n, k) at fractional sample positions ``pos`` (m,) by 4-point
    Lagrange interpolation (falls back to fewer points at the ends).
    """
    n = values.shape[0]
    if n == 1:
        return np.repeat(values, len(pos), axis=0)
    i = np.floor(pos).astype(int)
    i = np.clip(i, 0, n - 2)
    u = pos - i                                   # in [0, 1] between samples i and i+1
    if n < 4:
        return values[i] * (1 - u)[:, None] + values[i + 1] * u[:, None]
    j0 = np.clip(i - 1, 0, n - 4)                 # stencil j0 .. j0+3 containing i, i+1
    s = pos - j0                                  # position inside the stencil, in [0, 3]
    w0 = -(s - 1) * (s - 2) * (s - 3) / 6.0
    w1 = s * (s - 2) * (s - 3) / 2.0
    w2 = -s * (s - 1) * (s - 3) / 2.0
    w3 = s * (s - 1) * (s - 2) / 6.0
    return (values[j0] * w0[:, None] + values[j0 + 1] * w1[:, None]
            + values[j0 + 2] * w2[:, None] + values[j0 + 3] * w3[:, None])


def section_positions(angle, phase: float = 0.0) -> np.ndarray:
    """Fractional sample indices where the unwrapped ``angle`` [rad] crosses ``phase + 2 pi k``.

    The angle must be non-decreasing (the shaft turns one way).  A crossing exactly on a sample
    is reported once, at that sample.
    """
    a = np.asarray(angle, dtype=float)
    if a.ndim != 1 or a.size < 2:
        return np.zeros(0)
    # revolution counter of each sample; a crossing lies where it increments
    r = np.floor((a - phase) / TWO_PI + 1e-9)
    idx = np.nonzero(np.diff(r) > 0)[0]           # crossing in (a[i], a[i+1]]
    out = []
    if abs((a[0] - phase) / TWO_PI - round((a[0] - phase) / TWO_PI)) < 1e-9:
        out.append(np.array([0.0]))
    target = (r[idx + 1]) * TWO_PI + phase        # first crossing after sample i
    da = a[idx + 1] - a[idx]
    frac = np.where(da > 0, (target - a[idx]) / np.where(da > 0, da, 1.0), 1.0)
    # the angle is nearly linear over one step: refine the position with the cubic of the angle
    pos = idx + np.clip(frac, 0.0, 1.0)
    if a.size >= 4 and len(pos):
        for _ in range(2):                        # two secant corrections on the cubic angle
            f = _cubic_at(a[:, None], pos)[:, 0] - target
            pos = np.clip(pos - f / np.where(da > 0, da, 1.0), idx, idx + 1)
    out.append(pos)
    return np.concatenate(out)


def from_angle(angle, *signals, phase: float = 0.0):
    """Poincaré section of ``signals`` once per revolution of the shaft ``angle``.

    Parameters
    ----------
    angle : (n,) array, rad
        Continuous (unwrapped) shaft angle, e.g. ``Block.angle``.
    *signals : (n,) or (n, k) arrays
        Any quantities sampled with ``angle`` (displacements in m, tilts in rad, ...).
    phase : float, rad
        Section at ``angle = phase + 2 pi k`` (0: the unbalance top-dead-centre, tau = 2 pi k).

    Returns
    -------
    One array per signal, (m,) or (m, k), in the signal's unit: the array itself for one signal,
    a tuple for several (``px, py = from_angle(angle, x, y)``).
    """
    a = np.asarray(angle, dtype=float)
    pos = section_positions(a, phase)
    out = []
    for sig in signals:
        v, flat = _as_2d(sig, a.size)
        s = _cubic_at(v, pos) if len(pos) else np.zeros((0, v.shape[1]))
        out.append(s[:, 0] if flat else s.reshape((len(pos),) + np.shape(sig)[1:]))
    if not signals:
        return pos
    return out[0] if len(out) == 1 else tuple(out)


def keyphasor_times(t, angle, phase: float = 0.0) -> np.ndarray:
    """Key-pulse instants [s] (angle crossing ``phase + 2 pi k``) of a sampled angle stream."""
    tt = np.asarray(t, dtype=float)
    pos = section_positions(angle, phase)
    return _cubic_at(tt[:, None], pos)[:, 0] if len(pos) else np.zeros(0)


def from_keyphasor(t, signals, t_keys):
    """Poincaré section of streamed ``signals`` at keyphasor instants ``t_keys``.

    Parameters
    ----------
    t : (n,) array, s
        Sample times, increasing and uniformly spaced (the interpolation works in sample
        index; for a slowly varying step it stays accurate to the step variation).
    signals : (n,) or (n, k) array, or a sequence of (n,) arrays
        Sampled quantities.  A sequence returns a tuple, one section per signal.
    t_keys : (m,) array, s
        Key-pulse times.  Keys outside ``[t[0], t[-1]]`` are dropped (no extrapolation).

    Returns
    -------
    Section values at the kept keys, same layout as ``signals`` (cubic interpolation in time).
    """
    tt = np.asarray(t, dtype=float)
    keys = np.asarray(t_keys, dtype=float)
    keys = keys[(keys >= tt[0]) & (keys <= tt[-1])]
    i = np.clip(np.searchsorted(tt, keys, side='right') - 1, 0, max(tt.size - 2, 0))
    dt = tt[np.minimum(i + 1, tt.size - 1)] - tt[i]
    pos = i + np.where(dt > 0, (keys - tt[i]) / np.where(dt > 0, dt, 1.0), 0.0)
    if isinstance(signals, (list, tuple)):
        return tuple(from_keyphasor(tt, s, keys) for s in signals)
    v, flat = _as_2d(signals, tt.size)
    s = _cubic_at(v, pos) if len(pos) else np.zeros((0, v.shape[1]))
    return s[:, 0] if flat else s.reshape((len(pos),) + np.shape(signals)[1:])
