"""Virtual proximity probes, API 670 practice (pure numerics, no ROS).

An X/Y pair per bearing, mounted 90 degrees apart, by default 45 degrees either side of top
dead centre.  Model coordinates: x horizontal, y vertical **down** (gravity +y), so top dead
centre is the direction (0, -1).  A probe at angle ``a`` from top dead centre (positive toward
+x) looks along the unit vector ``u = (sin a, -cos a)`` from the shaft centre to the probe tip.

Motion of the shaft toward the probe shrinks the gap; the driver's output is negative and
proportional to the gap (API 670: -7.87 V/mm, i.e. -200 mV/mil), so it becomes *less* negative
as the shaft approaches::

    gap = gap0 - (x ux + y uy) + runout(surface angle)
    V   = -S gap + noise + glitches

Runout is a fixed once-and-twice-per-revolution surface pattern of the shaft (scaled to the
requested peak-to-peak value), read at the body angle under the probe, so the X and Y probes see
it 90 degrees apart as on a real machine.  Glitches are single-sample spikes of random sign
(a loose connector, a scratch on the target) at a mean rate per probe (Poisson in the samples).
The displacement topics stay the true shaft motion: these faults exist in the probe voltages
only, which makes them a ground truth for CM algorithms.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# Runout pattern p(phi) = cos phi + 0.5 cos(2 phi + 1); its peak-to-peak value, computed once.
_PHI = np.linspace(0.0, 2.0 * math.pi, 4097)
_PATTERN_PP = float(np.ptp(np.cos(_PHI) + 0.5 * np.cos(2.0 * _PHI + 1.0)))


def runout_pattern(phi: np.ndarray) -> np.ndarray:
    """Surface runout pattern with unit peak-to-peak amplitude at body angle ``phi`` [rad]."""
    return (np.cos(phi) + 0.5 * np.cos(2.0 * phi + 1.0)) / _PATTERN_PP


@dataclass
class ProbePair:
    """One X/Y proximity probe pair.

    Attributes: ``sensitivity`` [V/m], ``gap`` [m] with the journal centred, probe positions
    ``x_angle``/``y_angle`` [rad from top dead centre, toward +x], ``noise_v`` [V rms],
    ``runout_pp`` [m peak to peak], ``glitch_rate`` [1/s per probe] and ``glitch_v`` [V] of the
    single-sample spikes, ``seed`` for the noise generator.
    """

    sensitivity: float = 7.87e3
    gap: float = 1.27e-3
    x_angle: float = math.radians(45.0)
    y_angle: float = math.radians(-45.0)
    noise_v: float = 0.0
    runout_pp: float = 0.0
    glitch_rate: float = 0.0
    glitch_v: float = 2.0
    seed: int = 0
    _rng: np.random.Generator = field(init=False, repr=False)
    _glitch_rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self):
        # noise and glitches draw from streams of their own, a fixed number of values per
        # sample: the realisation is the same however the samples are split into blocks
        # (live ticks or offline chunks), so a scenario played live and offline agrees
        self._rng = np.random.default_rng([self.seed, 0])
        self._glitch_rng = np.random.default_rng([self.seed, 1])

    @classmethod
    def from_params(cls, values: dict, seed_offset: int = 0) -> 'ProbePair':
        """Build from the node's ``probes.*`` parameter values (mm, deg, um units)."""
        return cls(sensitivity=values['probes.sensitivity_v_per_mm'] * 1e3,
                   gap=values['probes.gap_mm'] * 1e-3,
                   x_angle=math.radians(values['probes.x_angle_deg']),
                   y_angle=math.radians(values['probes.y_angle_deg']),
                   noise_v=values['probes.noise_v'],
                   runout_pp=values['probes.runout_um'] * 1e-6,
                   glitch_rate=values.get('probes.glitch_rate_hz', 0.0),
                   glitch_v=values.get('probes.glitch_v', 2.0),
                   seed=values['probes.seed'] + seed_offset)

    @staticmethod
    def direction(angle: float) -> tuple[float, float]:
        """Unit vector (x, y-down) from the shaft centre toward a probe at ``angle`` [rad]."""
        return math.sin(angle), -math.cos(angle)

    @property
    def zero_voltage(self) -> float:
        """Output [V] with the journal centred and no runout/noise: -S gap0."""
        return -self.sensitivity * self.gap

    def gaps(self, x, y, shaft_angle) -> tuple[np.ndarray, np.ndarray]:
        """Gaps [m] of the X and Y probe for centre displacement x, y [m] at shaft angle [rad]."""
        g = self._gaps(x, y, shaft_angle)
        return g[..., 0], g[..., 1]

    def _gaps(self, x, y, shaft_angle) -> np.ndarray:
        """:meth:`gaps` of both probes in one array (..., 2): X, Y (each probe's arithmetic as
        for one, in one array operation for the two: a live tick's arrays are ~10 samples, so
        the number of numpy calls, not the samples, makes the cost).
        """
        x = np.asarray(x, dtype=float)[..., None]
        y = np.asarray(y, dtype=float)[..., None]
        (xx, xy), (yx, yy) = self.direction(self.x_angle), self.direction(self.y_angle)
        g = self.gap - (x * np.array((xx, yx)) + y * np.array((xy, yy)))
        if self.runout_pp > 0.0:
            # body angle under a probe fixed at a, for a shaft turning with the angle
            phi = np.asarray(shaft_angle)[..., None] - np.array((self.x_angle, self.y_angle))
            g = g + self.runout_pp * runout_pattern(phi)
        return g

    def voltages(self, x, y, shaft_angle, dt: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """X and Y probe output [V] (negative, API 670 sign) including runout and noise, and
        glitches when the sample spacing ``dt`` [s] is given.
        """
        v = -self.sensitivity * self._gaps(x, y, shaft_angle)       # (..., 2): X, Y
        if v.ndim == 1:                                              # one sample
            if self.noise_v > 0.0:
                v = v + self._rng.normal(0.0, self.noise_v, 2)
            return v[0], v[1]
        n = v.size // 2
        if self.noise_v > 0.0:
            v = v + self._rng.normal(0.0, self.noise_v, (n, 2)).reshape(v.shape)
        if self.glitch_rate > 0.0 and dt > 0.0:
            p = min(1.0, self.glitch_rate * dt)          # per-sample spike probability
            u = self._glitch_rng.random((n, 2, 2))        # (sample, probe, hit/sign)
            spikes = np.where(u[..., 0] < p, np.where(u[..., 1] < 0.5, -self.glitch_v,
                                                      self.glitch_v), 0.0)
            v = v + spikes.reshape(v.shape)
        return v[..., 0], v[..., 1]

    def displacement(self, vx, vy) -> tuple[np.ndarray, np.ndarray]:
        """Centre position (x, y) [m] from noise- and runout-free probe voltages (the inverse)."""
        dx = self.gap + np.asarray(vx) / self.sensitivity  # motion toward the X probe
        dy = self.gap + np.asarray(vy) / self.sensitivity
        (ax, ay), (bx, by) = self.direction(self.x_angle), self.direction(self.y_angle)
        det = ax * by - ay * bx
        return (dx * by - dy * ay) / det, (ax * dy - bx * dx) / det
