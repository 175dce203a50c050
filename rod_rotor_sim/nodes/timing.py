"""Time plumbing of the simulator node (pure numerics, no ROS): resampling the integration
samples onto the publish grid, keyphasor crossings, and real-time pacing.

All times are simulation seconds unless named ``wall``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi


CARRY = 3          # samples carried between blocks: a centred 4-point stencil at the seam


def cubic_interp(x: np.ndarray, y: np.ndarray, xq: np.ndarray) -> np.ndarray:
    """Piecewise-cubic Lagrange interpolation of ``y`` (n, k) at ``x`` (n,), strictly
    increasing, onto ``xq`` (m,) inside [x[0], x[-1]]: (m, k).

    Each query uses the 4 samples around its interval (one-sided at the ends), so the error is
    O(h^4) like cubic Hermite (O(h^2) for linear): with samples at 64 steps per revolution a
    1X sine is reproduced to ~4e-6 of its amplitude (linear: 1.2e-3).  With fewer than 4
    samples the order drops to what they allow; linear data are reproduced exactly.
    """
    x = np.ascontiguousarray(x, dtype=float)
    y = np.ascontiguousarray(np.asarray(y, dtype=float).reshape(len(x), -1))
    xq = np.ascontiguousarray(xq, dtype=float)
    return _interp(x, y, xq)


def _interp(x: np.ndarray, y: np.ndarray, xq: np.ndarray) -> np.ndarray:
    """:func:`cubic_interp` of C-contiguous float64 ``x`` (n,), ``y`` (n, k), ``xq`` (m,):
    the compiled kernel (nodes/_resample_kernel.py: the NumPy formulation's operations in its
    order, without its ~30 array calls per call) without the argument conversions.
    """
    if len(x) == 1:                   # (the kernel needs two samples)
        return np.repeat(y[:1], len(xq), axis=0)
    global _KERNEL
    if _KERNEL is None:
        from ._resample_kernel import cubic_interp_kernel
        _KERNEL = cubic_interp_kernel
    out = np.empty((len(xq), y.shape[1]))
    _KERNEL(x, y, xq, out)
    return out


_KERNEL = None     # the kernel, imported at the first call (numba loads only when used)


def _interp_clipped(x: np.ndarray, y: np.ndarray, xq: np.ndarray) -> np.ndarray:
    """:func:`_interp` at ``xq`` clipped to [x[0], x[-1]] (``np.clip``'s values, without its
    Python-level wrappers: ~4 array calls' worth of instructions at a live tick's sizes).
    """
    xc = np.maximum(xq, x[0])
    np.minimum(xc, x[-1], out=xc)
    return _interp(x, np.ascontiguousarray(y, dtype=float), xc)


class _Carry:
    """The last ``CARRY`` samples of the previous block, prepended to the next one."""

    def __init__(self):
        self._x: np.ndarray | None = None
        self._ys: tuple = ()

    def join(self, x: np.ndarray, *ys: np.ndarray) -> tuple[np.ndarray, ...]:
        """``x`` and each of ``ys`` (rows per sample) with the carried samples prepended: the
        new samples after the carried abscissa only (a strictly increasing abscissa).
        """
        if self._x is not None:
            if not x[0] > self._x[-1]:        # a seam repeating samples: keep the later ones
                keep = x > self._x[-1]
                x = x[keep]
                ys = tuple(y[keep] for y in ys)
            x = np.concatenate((self._x, x))
            ys = tuple(np.concatenate((c, y)) for c, y in zip(self._ys, ys))
        self._x = x[-CARRY:].copy()
        self._ys = tuple(y[-CARRY:].copy() for y in ys)
        return (x, *ys)

    def clear(self) -> None:
        self._x, self._ys = None, ()


class Resampler:
    """Cubic interpolation of irregular integration samples onto the grid ``t0 + j / rate``.

    The integration step changes with speed (fixed steps per revolution), the publish grid does
    not.  The last samples of each block are kept so that grid points between two blocks are
    interpolated from a centred stencil too; grid times come from an integer index so they
    never accumulate rounding.  At the default 120 steps per revolution there are ~4.3
    integration samples per 1 kHz grid interval at 2141.8 rpm, where linear interpolation
    would be off by 3.4e-4 of the 1X amplitude (1.4e-3 at 2X); the 4-point cubic
    (:func:`cubic_interp`) by 3e-7 (4e-6).  Content above rate/2 aliases as on any sampled
    channel.
    """

    def __init__(self, rate_hz: float, t0: float = 0.0):
        self._carry = _Carry()
        self.set_rate(rate_hz, t0)

    def set_rate(self, rate_hz: float, t0: float | None = None) -> None:
        """Change the rate; the new grid starts at ``t0`` (default: the next grid time)."""
        if not rate_hz > 0.0:
            raise ValueError(f'rate must be > 0 Hz, got {rate_hz}')
        if t0 is None:
            t0 = self.next_time
        self.rate = float(rate_hz)
        self._t0 = float(t0)
        self._j = 0

    @property
    def next_time(self) -> float:
        """The next grid time not yet emitted [s]."""
        return self._t0 + self._j / self.rate

    def push(self, t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Add samples ``t`` (n,), ``y`` (n, k); return grid times (m,) and values (m, k) for
        every grid time up to ``t[-1]``.
        """
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float).reshape(len(t), -1)
        if len(t) == 0:
            return np.empty(0), np.empty((0, y.shape[1]))
        ts, ys = self._carry.join(t, y)
        # grid indices j with t0 + j/rate in [ts[0], ts[-1]] and j >= self._j
        j_first = max(self._j, math.ceil((ts[0] - self._t0) * self.rate - 1e-9))
        j_last = math.floor((ts[-1] - self._t0) * self.rate + 1e-9)
        if j_last < j_first:
            self._j = max(self._j, j_first)
            return np.empty(0), np.empty((0, y.shape[1]))
        tg = self._t0 + np.arange(j_first, j_last + 1) / self.rate
        out = _interp_clipped(ts, ys, tg)
        self._j = j_last + 1
        return tg, out

    def restart(self, t0: float) -> None:
        """Forget the carried samples (after a discontinuity, e.g. a reset) and restart at t0."""
        self._carry.clear()
        self._t0, self._j = float(t0), 0


class WaveformResampler:
    """The ``waveform`` rows at a fixed number of samples per revolution, whatever the step.

    Sample ``j`` lies at the fractional step position ``u = j * steps_per_rev /
    samples_per_rev`` of the integration step sequence (each step advances ``u`` by
    ``samples_per_rev / steps_per_rev``): at constant speed ``samples_per_rev`` samples per
    revolution equally spaced in time -- exactly the sample times of the former one sample per
    step at ``steps_per_rev = samples_per_rev`` -- and at rest, where the step is bounded in
    time, the same time-bounded rate.  The sample time is linear in ``u`` between two steps;
    the states at that time are the 4-point cubic (:func:`cubic_interp`) of the integration
    samples.  ``set_steps_per_rev`` follows a retry's finer step without a seam.
    """

    def __init__(self, samples_per_rev: int, steps_per_rev: int):
        self.samples_per_rev = int(samples_per_rev)
        self._carry = _Carry()
        self._u = None                 # u of the last integration sample pushed
        self._j = 0                    # next sample index to emit
        self.set_steps_per_rev(steps_per_rev)

    def set_steps_per_rev(self, steps_per_rev: int) -> None:
        self._du = self.samples_per_rev / float(steps_per_rev)

    def push(self, t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Add integration samples ``t`` (n,), ``y`` (n, k) (one per step); return the
        waveform sample times (m,) and values (m, k) up to ``t[-1]``.
        """
        y = np.asarray(y, dtype=float).reshape(len(t), -1)
        span = self._take(t, y)
        if span is None:
            return np.empty(0), np.empty((0, y.shape[1]))
        ts, ys, us, j_first, j_last = span
        uj = np.arange(j_first, j_last + 1, dtype=float)
        np.minimum(np.maximum(uj, us[0], out=uj), us[-1], out=uj)      # np.clip's result
        tj = np.interp(uj, us, ts)
        return tj, _interp(ts, np.ascontiguousarray(ys, dtype=float), tj)

    def skip(self, t: np.ndarray, y: np.ndarray) -> int:
        """:meth:`push` without computing the samples: the same state afterwards (the next
        push gives what it would have given), returns how many samples were passed over.
        """
        span = self._take(t, np.asarray(y, dtype=float).reshape(len(t), -1))
        return 0 if span is None else span[4] - span[3] + 1

    def _take(self, t, y):
        """Join new samples to the carried ones: (t, y, u, first, last sample index due), or
        None when none is due.
        """
        t = np.asarray(t, dtype=float)
        if len(t) == 0:
            return None
        if self._u is None:            # the first sample ever is waveform sample 0
            u = self._du * np.arange(len(t))
        else:
            u = self._u + self._du * np.arange(1, len(t) + 1)
        self._u = float(u[-1])
        # u is carried with t and y, so the seam keeps the step positions
        ts, ys, us = self._carry.join(t, y, u)
        j_first = max(self._j, math.ceil(us[0] - 1e-9))
        j_last = math.floor(us[-1] + 1e-9)
        if j_last < j_first:
            return None
        self._j = j_last + 1
        return ts, ys, us, j_first, j_last


class KeyphasorDetector:
    """Instants where the continuous shaft angle crosses ``mark + 2 pi n``.

    Returns, per crossing, the linearly interpolated time and the revolution number ``n`` (the
    count of mark crossings of the unwrapped angle, so a dropped message shows as a gap in n).
    """

    def __init__(self, mark_rad: float = 0.0):
        self.mark = float(mark_rad)
        self._prev: tuple[float, float] | None = None

    def push(self, t: np.ndarray, angle: np.ndarray) -> list[tuple[float, int]]:
        t = np.asarray(t, dtype=float)
        a = np.asarray(angle, dtype=float)
        if len(t) == 0:
            return []
        rev = np.floor((a - self.mark) / TWO_PI)
        # crossings between consecutive samples: the last one of the previous call, then these
        # (the previous sample's revolution by the same arithmetic, without joining arrays)
        pairs = (np.nonzero(rev[1:] > rev[:-1])[0] + 1).tolist()
        prev = self._prev
        self._prev = (float(t[-1]), float(a[-1]))
        if prev is not None:
            if np.floor((prev[1] - self.mark) / TWO_PI) < rev[0]:
                pairs.insert(0, 0)
        out = []
        for k in pairs:
            # a forward crossing; several per step only if a step exceeds a revolution
            if k == 0:
                t0, a0 = prev
            else:
                t0, a0 = float(t[k - 1]), float(a[k - 1])
            t1, a1 = float(t[k]), float(a[k])
            for n in range(math.floor((a0 - self.mark) / TWO_PI) + 1, int(rev[k]) + 1):
                target = self.mark + TWO_PI * n
                frac = (target - a0) / (a1 - a0)
                out.append((t0 + frac * (t1 - t0), n))
        return out

    def restart(self) -> None:
        self._prev = None


@dataclass
class PaceStatus:
    requested: float          # requested real-time factor (0 = as fast as possible)
    achieved: float           # simulation s / wall s over the last window
    lag_s: float              # simulation time behind the wall-clock target [s]
    behind: bool              # cannot keep up with the requested factor
    slips: int                # times the target was re-anchored because the lag grew too big
    slipped_s: float          # simulation time given up by those re-anchors [s]


class Pacer:
    """Maps wall time to a simulation-time target for a real-time factor.

    ``target(wall)`` is how far the simulation should be; the node integrates up to it.  When the
    machine cannot keep up, the lag grows; past ``max_lag_wall`` wall seconds the target is
    re-anchored to the present (a "slip", counted and reported) so the node neither floods the
    network catching up nor drifts silently.  ``rtf = 0`` means as fast as possible.
    """

    def __init__(self, rtf: float, wall: float, sim: float, max_lag_wall: float = 0.5,
                 window_wall: float = 1.0):
        self.max_lag_wall = max_lag_wall
        self.window_wall = window_wall
        self.slips = 0
        self.slipped_s = 0.0
        self._hist: list[tuple[float, float]] = [(wall, sim)]
        self.set_rtf(rtf, wall, sim)

    def set_rtf(self, rtf: float, wall: float, sim: float) -> None:
        """Change the factor; the target continues from the present (no jump)."""
        if rtf < 0.0 or not math.isfinite(rtf):
            raise ValueError(f'real-time factor must be >= 0 and finite, got {rtf}')
        self.rtf = float(rtf)
        self._wall0, self._sim0 = float(wall), float(sim)

    def target(self, wall: float) -> float:
        """Simulation time [s] the run should have reached at ``wall``; inf for rtf = 0."""
        if self.rtf == 0.0:
            return math.inf
        return self._sim0 + self.rtf * (wall - self._wall0)

    def update(self, wall: float, sim: float) -> PaceStatus:
        """Record progress (sim reached at wall); re-anchor on excessive lag; return status."""
        lag = 0.0
        if self.rtf > 0.0:
            lag = self.target(wall) - sim
            if lag > self.max_lag_wall * self.rtf:
                self.slips += 1
                self.slipped_s += lag
                self._wall0, self._sim0 = wall, sim
                lag = 0.0
        self._hist.append((wall, sim))
        while len(self._hist) > 2 and wall - self._hist[1][0] >= self.window_wall:
            self._hist.pop(0)
        w0, s0 = self._hist[0]
        achieved = (sim - s0) / (wall - w0) if wall > w0 else 0.0
        full_window = wall - w0 >= 0.5 * self.window_wall
        behind = (self.rtf > 0.0 and full_window and achieved < 0.95 * self.rtf)
        return PaceStatus(self.rtf, achieved, lag, behind, self.slips, self.slipped_s)
