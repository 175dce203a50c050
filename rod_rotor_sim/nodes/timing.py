"""Time plumbing of the simulator node (pure numerics, no ROS): resampling the integration
samples onto the publish grid, keyphasor crossings, and real-time pacing.

All times are simulation seconds unless named ``wall``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi


class Resampler:
    """Linear interpolation of irregular integration samples onto the grid ``t0 + j / rate``.

    The integration step changes with speed (fixed steps per revolution), the publish grid does
    not.  The last sample of each block is kept so that grid points between two blocks are
    interpolated too; grid times come from an integer index so they never accumulate rounding.
    With ~10 integration samples per grid interval at the default rates, linear interpolation
    is well inside the probe's own bandwidth; content above rate/2 aliases as on any sampled
    channel (the waveform topic carries the full-rate samples).
    """

    def __init__(self, rate_hz: float, t0: float = 0.0):
        self._prev_t: float | None = None
        self._prev_y: np.ndarray | None = None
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
        every grid time up to ``t[-1]``."""
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float).reshape(len(t), -1)
        if len(t) == 0:
            return np.empty(0), np.empty((0, y.shape[1]))
        if self._prev_t is not None:
            ts = np.concatenate(([self._prev_t], t))
            ys = np.vstack((self._prev_y, y))
        else:
            ts, ys = t, y
        # grid indices j with t0 + j/rate in [ts[0], ts[-1]] and j >= self._j
        j_first = max(self._j, math.ceil((ts[0] - self._t0) * self.rate - 1e-9))
        j_last = math.floor((ts[-1] - self._t0) * self.rate + 1e-9)
        self._prev_t, self._prev_y = float(t[-1]), y[-1].copy()
        if j_last < j_first:
            self._j = max(self._j, j_first)
            return np.empty(0), np.empty((0, y.shape[1]))
        tg = self._t0 + np.arange(j_first, j_last + 1) / self.rate
        out = np.empty((len(tg), y.shape[1]))
        for c in range(y.shape[1]):
            out[:, c] = np.interp(tg, ts, ys[:, c])
        self._j = j_last + 1
        return tg, out

    def restart(self, t0: float) -> None:
        """Forget the carried sample (after a discontinuity, e.g. a reset) and restart at t0."""
        self._prev_t = self._prev_y = None
        self._t0, self._j = float(t0), 0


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
        if self._prev is not None:
            t = np.concatenate(([self._prev[0]], t))
            a = np.concatenate(([self._prev[1]], a))
        self._prev = (float(t[-1]), float(a[-1]))
        if len(t) < 2:
            return []
        rev = np.floor((a - self.mark) / TWO_PI)
        out = []
        for k in np.nonzero(rev[1:] > rev[:-1])[0]:
            # a forward crossing; several per step only if a step exceeds a revolution
            for n in range(int(rev[k]) + 1, int(rev[k + 1]) + 1):
                target = self.mark + TWO_PI * n
                frac = (target - a[k]) / (a[k + 1] - a[k])
                out.append((float(t[k] + frac * (t[k + 1] - t[k])), n))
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
