"""Live slow-roll compensation of the analyzer's 1X vectors (issue 19 item 3; docs/MODEL.md
13.1).

What every condition-monitoring system offers and ``plot --slow-roll LO:HI`` does offline
(:func:`rod_rotor_sim.analysis.displays.slow_roll_compensate`): the 1X vector measured while the
shaft turns slowly (no dynamic response: runout, a bow, the probe's electrical runout) is
subtracted from every 1X vector afterwards, so what remains is the dynamic response.  Here it is
done on the analyzer's results as they are published: :class:`SlowRollCompensator` learns, per
station and probe direction, the mean 1X vector of the trend points whose speed lies in
``[low_rpm, high_rpm]`` (the latest such passage: a new one, after the speed left the range,
starts a new mean) and from then on subtracts it from the ``X_1X``/``Y_1X`` vectors of every
trend point; likewise the 1X ``x``/``y`` vectors of the order fits (machine axes, not the
probes': learnt from the order fits published while the station's latest trend speed is in the
range).  Before a slow-roll vector exists, results pass unchanged.  Vectors are
``A exp(-i lag)`` (amplitude 0-pk [m], phase lag [deg] behind the keyphasor), as the analyzer
publishes them.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..params import ConfigError
from .displays import lag_deg

PROBES = ('X', 'Y')


class SlowRollCompensator:
    """Learns slow-roll 1X vectors from trend results and subtracts them from the 1X vectors
    of trend and order-fit results (see the module docstring).  ``low_rpm`` < ``high_rpm``
    [rpm] is the slow-roll speed range; ``high_rpm`` <= 0 switches it off.
    """

    def __init__(self, low_rpm: float = 0.0, high_rpm: float = 0.0):
        self.low, self.high = float(low_rpm), float(high_rpm)
        if self.high > 0.0 and not self.low < self.high:
            raise ConfigError(f'slow_roll.low_rpm = {self.low:g} must be below '
                              f'slow_roll.high_rpm = {self.high:g}')
        # (station, 'X'/'Y' probe, or an order-fit name 'x_1X'/'y_1X') -> slow-roll 1X [m]
        self.vectors: dict[tuple[str, str], complex] = {}
        self._sum: dict[tuple[str, str], complex] = {}
        self._n: dict[tuple[str, str], int] = {}
        self._inside: dict[str, bool] = {}

    @classmethod
    def from_values(cls, values: dict) -> 'SlowRollCompensator':
        """From analyzer parameters ``slow_roll.low_rpm``, ``slow_roll.high_rpm`` (absent: off)."""
        return cls(values.get('slow_roll.low_rpm', 0.0), values.get('slow_roll.high_rpm', 0.0))

    @property
    def enabled(self) -> bool:
        return self.high > 0.0

    def __call__(self, results: list) -> list:
        """The analyzer's results with their 1X vectors compensated (others unchanged)."""
        if not self.enabled:
            return results
        out = []
        for r in results:
            if hasattr(r, 'position') and hasattr(r, 'names'):          # a Trend
                self._learn(r)
                r = self._trend(r)
            elif hasattr(r, 'amp') and hasattr(r, 'phase_deg'):         # an OrderFit
                r = self._order_fit(r)
            out.append(r)
        return out

    # ------------------------------------------------------------------ learning
    def _learn(self, trend) -> None:
        st = trend.station
        rpm = trend.position[trend.names.index('speed_rpm')]
        inside = self.low <= rpm <= self.high
        if inside and not self._inside.get(st, False):         # a new slow-roll passage
            for p in PROBES + ('x_1X', 'y_1X'):
                self._sum[(st, p)], self._n[(st, p)] = 0j, 0
        self._inside[st] = inside
        if not inside:
            return
        for p in PROBES:
            k = trend.names.index(f'{p}_1X')
            self._add((st, p), _vector(trend.position[k], trend.velocity[k]))

    def _add(self, key, v) -> None:
        if v is None:
            return
        self._sum[key] += v
        self._n[key] += 1
        self.vectors[key] = self._sum[key] / self._n[key]

    # ------------------------------------------------------------------ compensation
    def _trend(self, trend):
        pos, vel = list(trend.position), list(trend.velocity)
        hit = False
        for p in PROBES:
            sr = self.vectors.get((trend.station, p))
            k = trend.names.index(f'{p}_1X')
            v = _vector(pos[k], vel[k])
            if sr is None or v is None:
                continue
            pos[k], vel[k] = _amp_lag(v - sr)
            hit = True
        return dataclasses.replace(trend, position=pos, velocity=vel) if hit else trend

    def _order_fit(self, fit):
        amp, ph = list(fit.amp), list(fit.phase_deg)
        hit = False
        learn = self._inside.get(fit.station, False)
        for i, (name, order) in enumerate(zip(fit.names, fit.order)):
            if order != 1.0:
                continue
            key = (fit.station, name)
            v = _vector(amp[i], ph[i])
            if learn:
                self._add(key, v)
            sr = self.vectors.get(key)
            if sr is None or v is None:
                continue
            amp[i], ph[i] = _amp_lag(v - sr)
            hit = True
        return dataclasses.replace(fit, amp=amp, phase_deg=ph) if hit else fit


def _vector(amp: float, lag: float) -> complex | None:
    """``amp exp(-i lag)`` [lag in deg], or None where the analyzer had no vector (NaN)."""
    if not (math.isfinite(amp) and math.isfinite(lag)):
        return None
    return amp * complex(math.cos(math.radians(lag)), -math.sin(math.radians(lag)))


def _amp_lag(v: complex) -> tuple[float, float]:
    return abs(v), float(lag_deg(np.array([v]))[0])
