"""Live slow-roll compensation of the analyzer (analysis/slow_roll.py, issue 19 item 3):
the analyzer's published 1X vectors minus the 1X vector it measured in the slow-roll range.

Reference: the analyzer is linear in its input at 1X, so the compensated 1X of a motion
``S + D`` (S: the slow-roll part, e.g. a bow, D: the dynamic response) must equal the
uncompensated 1X of ``D`` alone.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rod_rotor_sim.analysis.slow_roll import SlowRollCompensator
from rod_rotor_sim.analysis.stream import OrderFit, StreamAnalyzer, Trend
from rod_rotor_sim.nodes import ros_params as RP
from rod_rotor_sim.params import ConfigError

SPR = 256                                   # waveform samples per revolution


def _values(**upd):
    return {**{n: s.default for n, s in RP.ANALYZER_SCHEMA.items()}, **upd}


def _blocks(segments, vec):
    """Waveform blocks (one per revolution) of a pure 1X motion of every DOF column:
    ``segments`` [(rpm, revolutions)], ``vec(rpm)`` -> complex 1X vector [m] per column (12,)
    as ``A exp(-i lag)``: q = Re(V exp(i angle)).
    """
    t0, a0, out = 0.0, 0.0, []
    for rpm, revs in segments:
        w = rpm * math.pi / 30.0
        v = vec(rpm)
        for _ in range(revs):
            ang = a0 + 2 * math.pi * np.arange(SPR) / SPR
            t = t0 + (ang - a0) / w
            q = (v[None, :] * np.exp(1j * ang)[:, None]).real
            out.append((t, ang, np.full(SPR, rpm), q, np.zeros(SPR)))
            t0, a0 = t0 + 2 * math.pi / w, a0 + 2 * math.pi
    return out


def _trends(values, blocks, station='disk_1'):
    sa = StreamAnalyzer(values, timing=False)
    res = []
    for b in blocks:
        res += sa.push_waveform(*b)
    return [r for r in res if isinstance(r, Trend) and r.station == station], sa


def _x1(tr, probe='X'):
    k = tr.names.index(f'{probe}_1X')
    return tr.position[k] * np.exp(-1j * math.radians(tr.velocity[k]))


def test_compensated_trend_1x_is_the_dynamic_part_alone():
    rng = np.random.default_rng(5)
    bow = (rng.normal(size=12) + 1j * rng.normal(size=12)) * 2e-5          # slow-roll part
    dyn = (rng.normal(size=12) + 1j * rng.normal(size=12)) * 5e-5          # dynamic response

    def with_bow(rpm):
        return bow + (dyn if rpm > 1000 else 0.0)
    segs = [(150.0, 20), (1500.0, 20)]
    comp, sa = _trends(_values(**{'slow_roll.low_rpm': 140.0, 'slow_roll.high_rpm': 160.0}),
                       _blocks(segs, with_bow))
    ref, _ = _trends(_values(), _blocks(segs, lambda rpm: dyn if rpm > 1000 else 0 * dyn))
    raw, _ = _trends(_values(), _blocks(segs, with_bow))
    fast = [i for i, r in enumerate(comp) if r.position[0] > 1000][3:]
    assert len(fast) > 5 and len(comp) == len(ref) == len(raw)
    for i in fast:
        for p in 'XY':
            assert abs(_x1(comp[i], p) - _x1(ref[i], p)) < 1e-6 * abs(_x1(ref[i], p))
            assert abs(_x1(raw[i], p) - _x1(ref[i], p)) > 0.1 * abs(_x1(ref[i], p))
    # in the slow-roll range the compensated 1X is ~0; the slow-roll vector is the bow's
    slow = [r for r in comp if r.position[0] < 200][3:]
    assert max(abs(_x1(r)) for r in slow) < 1e-6 * abs(_x1(raw[5]))
    assert ('disk_1', 'X') in sa.slow_roll.vectors


def test_order_fits_and_pass_through():
    sr = SlowRollCompensator(100.0, 200.0)
    names = ['speed_rpm', 'X_1X', 'Y_1X']

    def trend(rpm, a, lag):
        return Trend(0.0, 'disk_1', names, [rpm, a, a], [math.nan, lag, lag], [])

    def fit(a, lag):
        return OrderFit(0.0, 'disk_1', ['x_0.5X', 'x_1X', 'y_1X'], [a, a, a], [lag] * 3,
                        [0.5, 1.0, 1.0])
    # nothing learnt yet: unchanged; NaN vectors pass
    out = sr([trend(1500.0, 3e-5, 10.0), fit(3e-5, 10.0)])
    assert out[0].position[1] == 3e-5 and out[1].amp == [3e-5] * 3
    out = sr([trend(150.0, 1e-5, 90.0), fit(1e-5, 90.0), trend(150.0, math.nan, math.nan)])
    assert out[0].position[1] == pytest.approx(0.0, abs=1e-18)           # learnt, subtracted
    assert out[1].amp[0] == 1e-5 and out[1].amp[1] == pytest.approx(0.0, abs=1e-18)
    assert math.isnan(out[2].position[1])
    # fast: V - S, closed form (lags 0 and 90 deg: 3e-5 - (-1j) 1e-5)
    out = sr([trend(1500.0, 3e-5, 0.0), fit(3e-5, 0.0)])
    want = abs(3e-5 - 1e-5 * np.exp(-1j * math.pi / 2))
    assert out[0].position[1] == pytest.approx(want, rel=1e-12)
    assert out[0].velocity[1] == pytest.approx(360.0 - math.degrees(math.atan2(1, 3)))
    assert out[1].amp[1] == pytest.approx(want, rel=1e-12) and out[1].amp[0] == 3e-5
    # a new slow-roll passage starts a new mean
    sr([trend(150.0, 2e-5, 0.0)])
    assert sr.vectors[('disk_1', 'X')] == pytest.approx(2e-5)


def test_off_by_default_and_bad_ranges():
    sa = StreamAnalyzer(_values(), timing=False)
    assert not sa.slow_roll.enabled
    items = [object()]
    assert sa.slow_roll(items) is items
    with pytest.raises(ConfigError, match='slow_roll.low_rpm'):
        SlowRollCompensator(300.0, 200.0)
