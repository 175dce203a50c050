"""The live analyzer's computations on streams, without ROS: :class:`StreamAnalyzer`.

Fed waveform blocks (all channels at the integration rate, with the continuous shaft angle) and
the bearings' probe samples, it returns what the ``rotor_analyzer`` node publishes, in the order
it publishes it (docs/NODES.md): Poincaré points per revolution and station, every
``spectrum_every_revs`` revolutions the sliding-window spectra, the 0.5X/1X/2X order fits and
the motion class with the input statistics, and per ``trend_every_revs`` revolutions the
condition-monitoring trend of every station (direct, gap, DC and the 0.5X/1X/2X vectors against
the keyphasor).  The live node (:mod:`rod_rotor_sim.nodes.analyzer`) and the offline scenario
engine call exactly this code; :mod:`rod_rotor_sim.nodes.analyzer_messages` turns the results
into messages.

One path, one or many blocks: :meth:`StreamAnalyzer.push_waveforms` takes a list of blocks
(a live node passes one) and computes the once-per-revolution instants of all blocks, all trend
windows, all spectra and all order fits of the list in a few vectorised calls, with results
equal (to rounding, ~1e-15 of a result's scale) to feeding the blocks one by one: each block's
key pulses are found on the block plus the three samples before it, as a block-by-block stream
sees them, and every window is evaluated on the samples it covers only.  Pushes of 0.5-1 s of
simulation cost least per simulated second (a push has a fixed cost of a few ms; much longer
ones leave the caches).  :class:`AnalyzerProcess` runs one in a child process, for a caller
that has a core to spare.

Robustness (as the node always had it): a block not newer than the newest one seen (late,
duplicated) is dropped; a gap in the sample times (a dropped block) or a speed change beyond
``speed_change_tolerance`` restarts the spectrum windows, so no spectrum or class mixes two
operating points or straddles missing data; the trend keeps its own key-pulse history through
speed changes (run-ups trend) and restarts on a gap.  Probe samples are kept in arrival order;
late or duplicated ones are dropped, so a window's values do not depend on when its samples
arrived, only whether (a bearing window waits until its samples reach its end).

Units: times [s], angles [rad], displacements [m] (SI, the waveform's), probe outputs [V].
"""
from __future__ import annotations

import collections
import functools
import math
import os
import time
from dataclasses import dataclass

import numpy as np

from rod_rotor_sim.analysis import classify, displays, poincare, slow_roll, spectra
from rod_rotor_sim.params.vocabulary import BEARING_STATIONS, DISPLACEMENT_STATIONS

#: (station, x column, y column) of the waveform's q for every displacement station
DISPLACEMENT = [(s, ix, iy) for s, (ix, iy) in DISPLACEMENT_STATIONS.items()]
# trend sources: bearings read through their probe stream, the other stations (disks) through
# virtual probes on the waveform's true motion
PROBED = list(BEARING_STATIONS)
VIRTUAL = [(s, ix, iy) for s, ix, iy in DISPLACEMENT if s not in BEARING_STATIONS]
VIRTUAL_COLS = [c for _, ix, iy in VIRTUAL for c in (ix, iy)]

ORDERS = (0.5, 1.0, 2.0)
ORDER_NAMES = [f'{axis}_{o:g}X' for axis in 'xy' for o in ORDERS]
MIN_WINDOW_REVS = 4
MAX_PERIOD = 8
# Order fits and the classifier's spectral test need only low orders: feed them every d-th
# sample, keeping at least this many samples per revolution (cost grows with the record).
ANALYSIS_SAMPLES_PER_REV = 64
#: trend layout (docs/NODES.md): per probe P in X, Y: (name, RevolutionVectors field, order)
TREND_VECTORS = (('0.5X', 'x05', 0.5), ('1X', 'x1', 1.0), ('2X', 'x2', 2.0))
PROBE_SAMPLES_MAX = 1 << 18      # per bearing: ~4 min at 1 kHz with the shaft (nearly) stopped
TREND_PENDING_MAX = 64           # windows waiting for probe samples (no probe stream)
MIN_SAMPLES_PER_ORDER = 7        # probe samples per revolution and order for a trend vector
TREND_SAMPLES_PER_REV = 64       # trend windows resampled uniform in shaft angle (displays)
SPECTRA_PER_CALL = 4             # spectrum windows (x 8 signals) per FFT call
#: diagnostic levels of :class:`Status` (diagnostic_msgs/DiagnosticStatus values)
OK, WARN, ERROR = 0, 1, 2
NAN = math.nan

#: parameters :meth:`StreamAnalyzer.set_values` may change while running
RUNTIME = ('spectrum_max_order', 'speed_change_tolerance', 'trend_every_revs')
_REQUIRED = ('window_revs', 'spectrum_every_revs', 'poincare_points', 'spectrum_max_order',
             'keyphasor.mark_deg', 'speed_change_tolerance', 'trend_every_revs',
             'trend_window_revs', 'probes.sensitivity_v_per_mm', 'probes.x_angle_deg',
             'probes.y_angle_deg')


def trend_names(probed: bool) -> list[str]:
    """Names of a station's ``trend`` message: probe-read stations carry the gap voltage and
    the centerline position, virtual probes do not.
    """
    names = ['speed_rpm']
    for p in 'XY':
        names += [f'{p}_direct_pp'] + ([f'{p}_gap_v'] if probed else []) + [f'{p}_dc']
        names += [f'{p}_{o}' for o, _, _ in TREND_VECTORS]
    return names + (['centerline_x', 'centerline_y'] if probed else [])


def trend_orders(names: list[str]) -> list[float]:
    """The ``effort`` of a trend message: the order of each vector, NaN for the rest."""
    order = {f'{p}_{o}': x for p in 'XY' for o, _, x in TREND_VECTORS}
    return [order.get(n, NAN) for n in names]


# ---------------------------------------------------------------------------- results
@dataclass(slots=True)
class PoincarePoint:
    """Once-per-revolution point of ``station`` at the key pulse ``t`` [s]: x, y [m]."""

    t: float
    station: str
    x: float
    y: float


@dataclass(slots=True)
class Spectrum:
    """Sliding-window spectrum of ``station`` ending at ``t`` [s]: frequencies [Hz], orders
    [x running speed], amplitude [m] of the radial motion sqrt(Ax^2 + Ay^2), up to
    ``spectrum_max_order``.
    """

    t: float
    station: str
    freq_hz: list
    orders: list
    amp: list


@dataclass(slots=True)
class OrderFit:
    """0.5X/1X/2X of x and y of ``station`` (``names`` = ORDER_NAMES): amplitude [m, 0-pk],
    phase lag [deg] behind the keyphasor, order.
    """

    t: float
    station: str
    names: list
    amp: list
    phase_deg: list
    order: list


@dataclass(slots=True)
class Trend:
    """Trend values of ``station`` over the window ending at the key pulse ``t`` [s]:
    ``names`` (:func:`trend_names`), ``position`` values, ``velocity`` phase lags [deg] (NaN
    where no vector), ``effort`` orders (NaN where no vector).
    """

    t: float
    station: str
    names: list
    position: list
    velocity: list
    effort: list


@dataclass(slots=True)
class Status:
    """One diagnostic status: name suffix (after ``'<node>: '``), level (OK/WARN/ERROR),
    message, values [(key, value)] (value str, int or float; formatted by the message layer).
    """

    suffix: str
    level: int
    message: str
    values: list


@dataclass(slots=True)
class MotionReport:
    """The motion class of every station with at least 2 MAX_PERIOD + 1 Poincaré points, then
    the ``input`` status, stamped at the end ``t`` [s] of the spectrum window.
    """

    t: float
    statuses: list


# ---------------------------------------------------------------------------- numerics
def _cubic_multi(values: np.ndarray, lo, n, pos) -> np.ndarray:
    """:func:`rod_rotor_sim.analysis.poincare._cubic_at` of many records at once: record r is
    ``values[lo[r]:lo[r] + n[r]]`` (n >= 4), read at its local fractional position ``pos[r]``;
    the same arithmetic element for element, so equal to the one-record call bit for bit.
    """
    # np.minimum/np.maximum: np.clip's own overhead was a third of the block path
    i = np.minimum(np.maximum(np.floor(pos).astype(np.int64), 0), n - 2)
    j0 = np.minimum(np.maximum(i - 1, 0), n - 4)
    s = pos - j0
    w0 = -(s - 1) * (s - 2) * (s - 3) / 6.0
    w1 = s * (s - 2) * (s - 3) / 2.0
    w2 = -s * (s - 1) * (s - 3) / 2.0
    w3 = s * (s - 1) * (s - 2) / 6.0
    b = lo + j0
    return (values[b] * w0[:, None] + values[b + 1] * w1[:, None]
            + values[b + 2] * w2[:, None] + values[b + 3] * w3[:, None])


def keys_of_records(t, angle, lo, hi, after, phase: float = 0.0):
    """Key-pulse instants of many records of one sampled stream: record r is samples
    ``lo[r]:hi[r]`` of ``t`` [s] and the continuous ``angle`` [rad], its pulses those
    :func:`rod_rotor_sim.analysis.poincare.keyphasor_times` finds on the record alone, later
    than ``after[r]`` [s].  Returns (keys, record of each key, local fractional sample position
    of each key), ordered by record then time.
    """
    t = np.asarray(t, dtype=float)
    a = np.asarray(angle, dtype=float)
    lo = np.asarray(lo, dtype=np.int64)
    hi = np.asarray(hi, dtype=np.int64)
    after = np.asarray(after, dtype=float)
    n = hi - lo
    small = n < 4
    keys, recs, poss = [], [], []
    for r in np.flatnonzero(small):         # < 4 samples: the plain function, no cubic
        if n[r] < 2:
            continue
        tr, ar = t[lo[r]:hi[r]], a[lo[r]:hi[r]]
        pos = poincare.section_positions(ar, phase)
        k = poincare.keyphasor_times(tr, ar, phase)
        m = k > after[r]
        keys.append(k[m])
        poss.append(pos[m])
        recs.append(np.full(int(m.sum()), r, dtype=np.int64))
    big = np.flatnonzero(~small)
    if big.size:
        span_lo, span_hi = int(lo[big].min()), int(hi[big].max())
        seg = a[span_lo:span_hi]
        rev = np.floor((seg - phase) / poincare.TWO_PI + 1e-9)
        cross = np.flatnonzero(np.diff(rev) > 0) + span_lo        # global i: crossing in (i, i+1]
        # crossings of record r: lo <= i <= hi - 2
        c0 = np.searchsorted(cross, lo[big])
        c1 = np.searchsorted(cross, hi[big] - 1)
        cnt = c1 - c0
        rec = np.repeat(big, cnt)
        gi = cross[np.repeat(c0 - np.cumsum(cnt) + cnt, cnt) + np.arange(cnt.sum())]
        li = gi - lo[rec]                                          # local index, as per record
        nr = n[rec]
        target = (rev[gi + 1 - span_lo]) * poincare.TWO_PI + phase
        da = a[gi + 1] - a[gi]
        safe = np.where(da > 0, da, 1.0)
        frac = np.where(da > 0, (target - a[gi]) / safe, 1.0)
        pos = li + np.clip(frac, 0.0, 1.0)
        for _ in range(2):                  # the two secant corrections of section_positions
            f = _cubic_multi(a[:, None], lo[rec], nr, pos)[:, 0] - target
            pos = np.clip(pos - f / safe, li, li + 1)
        # a record starting exactly on the mark reports its first sample
        x0 = (a[lo[big]] - phase) / poincare.TWO_PI
        on = big[np.abs(x0 - np.round(x0)) < 1e-9]
        rec = np.concatenate((on, rec))
        pos = np.concatenate((np.zeros(on.size), pos))
        first = np.concatenate((np.zeros(on.size, dtype=np.int64), np.ones(rec.size - on.size,
                                                                           dtype=np.int64)))
        order = np.lexsort((pos, first, rec))
        rec, pos = rec[order], pos[order]
        k = _cubic_multi(t[:, None], lo[rec], n[rec], pos)[:, 0]
        m = k > after[rec]
        keys.append(k[m])
        recs.append(rec[m])
        poss.append(pos[m])
    if not keys:
        return np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(0)
    keys, recs, poss = np.concatenate(keys), np.concatenate(recs), np.concatenate(poss)
    order = np.argsort(recs, kind='stable')
    return keys[order], recs[order], poss[order]


def points_of_records(t, q, lo, hi, keys, rec) -> np.ndarray:
    """:func:`rod_rotor_sim.analysis.poincare.from_keyphasor` of many records: ``q`` (n, k)
    of record ``rec[j]`` (samples ``lo:hi`` of ``t``) at ``keys[j]`` (inside the record).
    """
    t = np.asarray(t, dtype=float)
    lo = np.asarray(lo, dtype=np.int64)[rec]
    n = np.asarray(hi, dtype=np.int64)[rec] - lo
    if not len(keys):
        return np.zeros((0, q.shape[1]))
    i = np.clip(np.searchsorted(t, keys, side='right') - 1 - lo, 0, np.maximum(n - 2, 0))
    dt = t[lo + np.minimum(i + 1, n - 1)] - t[lo + i]
    pos = i + np.where(dt > 0, (keys - t[lo + i]) / np.where(dt > 0, dt, 1.0), 0.0)
    out = np.empty((len(keys), q.shape[1]))
    small = n < 4
    if small.any():                          # fewer than 4 samples: the plain function
        for j in np.flatnonzero(small):
            out[j] = poincare.from_keyphasor(t[lo[j]:lo[j] + n[j]], q[lo[j]:lo[j] + n[j]],
                                             keys[j:j + 1])[0]
    big = ~small
    out[big] = _cubic_multi(q, lo[big], n[big], pos[big])
    return out


@functools.lru_cache(maxsize=16)
def _grid_map(w: int, n_per_rev: int) -> np.ndarray:
    """(w N, w + 1) linear map from a window's w + 1 key pulses to its sample instants at N
    points per revolution uniform in shaft angle: the interpolation of
    :func:`rod_rotor_sim.analysis.displays.revolution_vectors` (not-a-knot cubic through the
    pulses from 4 of them, linear below), applied to unit vectors once (read-only).
    """
    rev = (np.arange(w)[:, None] + np.arange(n_per_rev)[None, :] / n_per_rev).ravel()
    eye = np.eye(w + 1)
    x = np.arange(w + 1, dtype=float)
    if w + 1 >= 4:
        from scipy.interpolate import CubicSpline
        m = CubicSpline(x, eye, axis=0)(rev)
    else:
        m = np.stack([np.interp(rev, x, eye[:, j]) for j in range(w + 1)], axis=1)
    m.setflags(write=False)
    return m


@functools.lru_cache(maxsize=16)
def _dft_matrix(n_per_rev: int, w: int) -> tuple[np.ndarray, float]:
    """(real (w N, 6) [Re, Im of e1, e2, e05], gain) of the window DFT of
    :func:`rod_rotor_sim.analysis.displays.revolution_vectors` (its kernels, read-only).
    """
    gain, e1, e2, e05 = displays._order_kernels(n_per_rev, w)
    k = np.column_stack([f(e) for e in (e1, e2, e05) for f in (np.real, np.imag)])
    k.setflags(write=False)
    return k, gain


def _segment_reduce(ufunc, a: np.ndarray, start, stop, empty: float) -> np.ndarray:
    """``ufunc.reduce(a[start[i]:stop[i]], axis=0)`` for many (overlapping) segments at once,
    ``empty`` where a segment is empty.
    """
    start = np.asarray(start, dtype=np.int64)
    stop = np.asarray(stop, dtype=np.int64)
    lo = int(start.min())
    hi = max(int(stop.max()), lo)
    # the span the segments cover, plus one row: reduceat wants indices < len, stop may be hi
    pad = np.concatenate((a[lo:hi], np.zeros((1,) + a.shape[1:])))
    idx = np.empty(2 * start.size, dtype=np.int64)
    idx[0::2], idx[1::2] = start - lo, stop - lo
    out = ufunc.reduceat(pad, np.minimum(np.maximum(idx, 0), hi - lo), axis=0)[::2]
    bad = stop <= start
    if bad.any():
        out[bad] = empty
    return out


def _linear_read(tq, t, s) -> np.ndarray:
    """``displays._linear`` for 2-D ``s``: linear reading at ``tq``, clamped at the ends."""
    i = np.minimum(np.maximum(np.searchsorted(t, tq) - 1, 0), t.size - 2)
    f = np.minimum(np.maximum((tq - t[i]) / (t[i + 1] - t[i]), 0.0), 1.0)[:, None]
    return s[i] * (1.0 - f) + s[i + 1] * f


def _cubic_bounded(tq, t, s, lo, hi) -> np.ndarray:
    """``displays._cubic4`` with query j reading only samples ``lo[j]:hi[j]`` of ``t``, ``s``
    (the same arithmetic as that function on the slice, element for element; linear where a
    slice has fewer than 4 samples, as there).
    """
    out = np.empty((tq.size, s.shape[1]))
    few = hi - lo < 4
    if few.any():
        j = np.flatnonzero(few)
        i = np.minimum(np.maximum(np.searchsorted(t, tq[j]) - 1, lo[j]), hi[j] - 2)
        f = np.minimum(np.maximum((tq[j] - t[i]) / (t[i + 1] - t[i]), 0.0), 1.0)[:, None]
        out[j] = s[i] * (1.0 - f) + s[i + 1] * f
    j = np.flatnonzero(~few)
    tj = tq[j]
    i0 = np.minimum(np.maximum(np.searchsorted(t, tj) - 2, lo[j]), hi[j] - 4)
    tn = t[i0[:, None] + np.arange(4)]                   # (q, 4) node times
    d = tj[:, None] - tn
    acc = 0.0
    for a in range(4):
        w = np.ones(tj.shape)
        for b in range(4):
            if b != a:
                w = w * d[:, b] / (tn[:, a] - tn[:, b])
        acc = acc + w[:, None] * s[i0 + a]
    out[j] = acc
    return out


def window_vectors(t, s, kk, interp: str = 'linear',
                   samples_per_rev: int = TREND_SAMPLES_PER_REV, bounds=None) -> dict:
    """:func:`rod_rotor_sim.analysis.displays.revolution_vectors` of many windows at once.

    ``t`` [s] (n,), ``s`` (n, m) signals, ``kk`` (W, w + 1) the key pulses of W windows of w
    revolutions each (inside ``[t[0], t[-1]]``).  Every window is read from the samples it
    covers only (``interp`` 'linear' or 'cubic' as there), so the result of a window does not
    depend on the others; ``bounds`` (lo, hi) (W,) restricts the cubic reading of window i to
    samples ``lo[i]:hi[i]`` (as revolution_vectors on that slice).  Returns arrays with a
    leading axis of W: ``rpm`` (W,), and ``direct_pp``, ``mean`` (W, m), ``x1``, ``x2``,
    ``x05`` complex 0-pk (W, m) (x05 NaN for an odd w).
    """
    t = np.asarray(t, dtype=float)
    s = np.asarray(s, dtype=float)
    kk = np.asarray(kk, dtype=float)
    n_win, w1 = kk.shape
    w = w1 - 1
    m = s.shape[1]
    N = int(samples_per_rev)
    grid = _grid_map(w, N)
    base = kk[:, :1]
    tgrid = base + (kk - base) @ grid.T                           # (W, w N)
    tq = tgrid.ravel()
    if interp == 'cubic' and bounds is not None:
        per = w * N
        v = _cubic_bounded(tq, t, s, np.repeat(np.asarray(bounds[0]), per),
                           np.repeat(np.asarray(bounds[1]), per))
    elif interp == 'cubic' and t.size >= 4:
        v = displays._cubic4(tq, t, s)
    else:
        v = _linear_read(tq, t, s)
    v = v.reshape(n_win, w * N, m)
    kern, gain = _dft_matrix(N, w)
    p = gain * np.einsum('wkm,kj->wmj', v, kern)                  # (W, m, 6)
    x1 = p[..., 0] + 1j * p[..., 1]
    x2 = p[..., 2] + 1j * p[..., 3]
    x05 = p[..., 4] + 1j * p[..., 5] if w % 2 == 0 else np.full((n_win, m), NAN + 0j)
    ia = np.searchsorted(t, kk[:, 0])
    ib = np.searchsorted(t, kk[:, -1])
    e0 = _linear_read(kk[:, 0], t, s)
    e1 = _linear_read(kk[:, -1], t, s)
    hi = np.maximum(np.maximum(e0, e1), _segment_reduce(np.maximum, s, ia, ib, -np.inf))
    lo = np.minimum(np.minimum(e0, e1), _segment_reduce(np.minimum, s, ia, ib, np.inf))
    return {'rpm': 60.0 * w / (kk[:, -1] - kk[:, 0]), 'direct_pp': hi - lo,
            'mean': v.mean(axis=1), 'x1': x1, 'x2': x2, 'x05': x05}


def trend_rows(rv: dict, col: int, scale: float = 1.0, v0=None, max_order=None):
    """(position, velocity) arrays (W, names) of W trend messages in :func:`trend_names`
    order (without the centerline) from :func:`window_vectors` ``rv`` (columns X, Y of one
    station from ``col``): values divided by ``scale`` (probe sensitivity [V/m] for voltages,
    1 for metres); ``v0`` (W,) the probe output with the journal centred [V] (probe-read: adds
    the gap voltage [V], DC = (gap - v0)/S) or None (virtual probes: DC = mean).  Vectors of
    orders above ``max_order`` (W,) are NaN (too few samples per revolution to read them).
    """
    rpm = rv['rpm']
    n_win = rpm.size
    amp, lag = [], []
    for _, attr, order in TREND_VECTORS:
        vec = rv[attr][:, col:col + 2]
        if max_order is not None:
            vec = np.where((order <= max_order)[:, None], vec, NAN)
        vec = vec / scale
        amp.append(np.abs(vec))
        lag.append(displays.lag_deg(vec))
    direct = rv['direct_pp'][:, col:col + 2] / scale
    mean = rv['mean'][:, col:col + 2]
    nan = np.full(n_win, NAN)
    pos, vel = [rpm], [nan]
    for c in (0, 1):
        dc = [mean[:, c], (mean[:, c] - v0) / scale] if v0 is not None else [mean[:, c] / scale]
        pos += [direct[:, c]] + dc + [a[:, c] for a in amp]
        vel += [nan] * (1 + len(dc)) + [g[:, c] for g in lag]
    return np.column_stack(pos), np.column_stack(vel)


def amplitude_spectra(x: np.ndarray, n_keep: int) -> np.ndarray:
    """:func:`rod_rotor_sim.analysis.spectra.amplitude_spectrum` (Hann, constant detrend,
    one FFT) of the rows of ``x`` (r, n), the first ``n_keep`` lines: peak amplitude in the
    unit of ``x``.
    """
    n = x.shape[-1]
    w = spectra._window('hann', n)      # amplitude_spectrum's window (cached, read-only)
    spec = np.fft.rfft((x - x.mean(axis=-1, keepdims=True)) * w, axis=-1)[:, :n_keep]
    amp = 2.0 * np.abs(spec) / w.sum()
    amp[:, 0] *= 0.5
    if n % 2 == 0 and n_keep == n // 2 + 1:
        amp[:, -1] *= 0.5
    return amp


def order_fits(t, x, keys, orders=ORDERS):
    """:func:`rod_rotor_sim.analysis.spectra.order_amplitude_phase` of the columns of ``x``
    (n, c) at once: least squares in the shaft-angle domain (angle 2 pi k at key k, linear in
    between) with a constant, by the normal equations (the basis is nearly orthogonal over the
    window).  ``t`` increasing.  Returns (amp (c, orders), phase_deg (c, orders)).
    """
    keys = keys[(keys >= t[0]) & (keys <= t[-1])]
    if keys.size < 2:
        raise ValueError('need at least two keyphasor pulses inside the record')
    i0, i1 = np.searchsorted(t, (keys[0], keys[-1]))           # t in [first, last key)
    theta = 2.0 * math.pi * np.interp(t[i0:i1], keys, np.arange(keys.size, dtype=float))
    a = np.empty((i1 - i0, 1 + 2 * len(orders)))
    a[:, 0] = 1.0
    if tuple(orders) == (0.5, 1.0, 2.0):
        # the analyzer's orders by double angles: two trigonometric calls instead of six
        c, s = np.cos(0.5 * theta), np.sin(0.5 * theta)
        for j in range(3):
            a[:, 1 + 2 * j], a[:, 2 + 2 * j] = c, s
            c, s = c * c - s * s, 2.0 * s * c
    else:
        for j, o in enumerate(orders):
            a[:, 1 + 2 * j], a[:, 2 + 2 * j] = np.cos(o * theta), np.sin(o * theta)
    xs = x[i0:i1]
    try:
        coef = np.linalg.solve(a.T @ a, a.T @ xs)
    except np.linalg.LinAlgError:           # degenerate record: the minimum-norm solution
        coef = np.linalg.lstsq(a, xs, rcond=None)[0]
    c, s = coef[1::2].T, coef[2::2].T
    return np.hypot(c, s), np.degrees(np.arctan2(s, c))


def check_block(t, angle, rpm, q, contact):
    """A waveform block as float arrays, shapes checked: ``t``, ``angle``, ``rpm``,
    ``contact`` (n,), ``q`` (n, 12); ValueError names what does not fit.
    """
    t = np.asarray(t, dtype=float).ravel()
    n = t.size
    angle = np.asarray(angle, dtype=float).ravel()
    rpm = np.asarray(rpm, dtype=float).ravel()
    q = np.asarray(q, dtype=float)
    contact = np.asarray(contact, dtype=float).ravel()
    if angle.size != n or rpm.size != n or contact.size != n or q.shape != (n, 12):
        raise ValueError(f'waveform block: t {n}, angle {angle.size}, rpm {rpm.size}, '
                         f'q {q.shape} (want ({n}, 12)), contact {contact.size}')
    return t, angle, rpm, q, contact


# ---------------------------------------------------------------------------- state
class _Samples:
    """Growing 2-D sample store addressed by absolute row number (rows since the start):
    appends are amortised O(rows), old rows are dropped with :meth:`forget`.
    """

    def __init__(self, ncol: int):
        self.arr = np.empty((1024, ncol))
        self.base = 0           # absolute row of arr[0]
        self.lo = 0             # first kept absolute row
        self.hi = 0             # one past the last absolute row

    def append(self, rows: np.ndarray) -> None:
        n = len(rows)
        used = self.hi - self.lo
        if self.hi + n - self.base > len(self.arr):
            kept = self.arr[self.lo - self.base:self.hi - self.base]
            if used + n <= len(self.arr) // 2:        # room: move the kept rows to the front
                self.arr[:used] = kept.copy()
            else:                                     # grow (fresh pages cost: not often)
                new = np.empty((2 * (used + n), self.arr.shape[1]))
                new[:used] = kept
                self.arr = new
            self.base = self.lo
        self.arr[self.hi - self.base:self.hi - self.base + n] = rows
        self.hi += n

    def view(self) -> np.ndarray:
        """Kept rows: row ``r`` of the view is absolute row ``self.lo + r``."""
        return self.arr[self.lo - self.base:self.hi - self.base]

    def forget(self, before: int) -> None:
        self.lo = max(self.lo, min(int(before), self.hi))


class ProbeBuffer:
    """The samples of one bearing's probe stream: ``t`` [s] (increasing), ``v`` (n, 3) X, Y
    probe and centred output [V]; samples not newer than the newest kept are dropped (``late``
    counts them), at most ``max_samples`` are kept.
    """

    def __init__(self, max_samples: int = PROBE_SAMPLES_MAX):
        self.max_samples = max_samples
        self.t = np.empty(0)
        self.v = np.empty((0, 3))
        self.late = 0

    def push(self, t, v) -> None:
        t = np.asarray(t, dtype=float).ravel()
        v = np.asarray(v, dtype=float).reshape(-1, 3)
        if t.size != len(v):
            raise ValueError(f'probe samples: {t.size} times, {len(v)} values')
        if not t.size:
            return
        last = self.t[-1] if self.t.size else -math.inf
        newest = np.maximum.accumulate(np.concatenate(([last], t)))[:-1]
        keep = t > newest                  # late or duplicated samples are dropped
        self.late += int(np.count_nonzero(~keep))
        if not keep.all():
            t, v = t[keep], v[keep]
        self.t = np.concatenate((self.t, t))[-self.max_samples:]
        self.v = np.concatenate((self.v, v))[-self.max_samples:]

    def trim(self, t_from: float) -> None:
        """Forget samples before the one at or before ``t_from`` (minus two for the cubic)."""
        i = max(int(np.searchsorted(self.t, t_from, 'right')) - 3, 0)
        if i:
            self.t, self.v = self.t[i:], self.v[i:]


class WindowState:
    """The spectrum window's operating point: ``ref_rpm`` the speed when it (re)started (None
    before its first block), ``start`` its first absolute sample, ``key0`` its first absolute
    key pulse, ``max_samples`` its length, ``max_points`` the Poincaré history of the class.
    """

    def __init__(self, max_samples: int, max_points: int):
        self.max_samples = max_samples
        self.max_points = max_points
        self.ref_rpm: float | None = None
        self.start = 0
        self.key0 = 0
        self.blocks = 0                     # blocks since the (re)start


# waveform sample store columns: t, angle, rpm, q (12), contact, virtual probe signals
_T, _A, _R, _Q = 0, 1, 2, 3
_C = _Q + 12
_V = _C + 1


class StreamAnalyzer:
    """Everything the live analyzer computes, stepped by waveform blocks and probe samples.

    ``values``: the analyzer parameters by the names of ``nodes/ros_params.ANALYZER_SCHEMA``
    (every one given: the caller fills the defaults).  ``timing``: measure the compute time
    (``compute_s`` [s], reported as ``compute_s_total`` in the input status); False reports 0,
    for reproducible output.  ``probe_slow_decode``: set by the caller (messages it decoded the
    slow way), reported in the input status.  ``stats`` counts blocks, gaps, restarts, trend
    points ... (the input status' values).
    """

    def __init__(self, values: dict, *, timing: bool = True):
        missing = [k for k in _REQUIRED if k not in values]
        if missing:
            raise ValueError(f'StreamAnalyzer: missing parameter(s) {", ".join(missing)}')
        self.values = dict(values)
        self.timing = timing
        self.mark = math.radians(self.values['keyphasor.mark_deg'])
        self.stats: collections.Counter = collections.Counter()
        self.compute_s = 0.0
        self.probe_slow_decode = 0
        self.window: WindowState | None = None       # sized from the first block
        self.revs_since = 0
        self.last_t: float | None = None
        self.dt: float | None = None
        self.last_class: dict[str, classify.Classification] = {}
        self._wave = _Samples(_V + 2 * len(VIRTUAL))
        self._keys = _Samples(14)                 # key time, point (12), block contact
        self._prev_len = 0                        # samples of the last kept block
        # trend state: its own key-pulse history (continuous across the spectrum windows'
        # speed-change restarts, so run-ups and coast-downs trend; cleared on a gap), the
        # recent waveform blocks of the virtually probed stations, the probe streams and,
        # per bearing, the windows that wait for their probe samples
        self.trend_w = int(self.values['trend_window_revs'])
        self.sens = self.values['probes.sensitivity_v_per_mm'] * 1e3          # V/m
        self.probe_deg = (self.values['probes.x_angle_deg'], self.values['probes.y_angle_deg'])
        self.trend_keys: collections.deque = collections.deque(maxlen=self.trend_w + 1)
        self.trend_count = 0
        self.trend_tail = False                   # a previous block for the trend's pulses
        self.trend_wave: collections.deque = collections.deque()    # (start, t0) of blocks
        self.pending = {b: collections.deque() for b in PROBED}
        self.probes = {b: ProbeBuffer() for b in PROBED}
        self.trend_names = {s: trend_names(s in BEARING_STATIONS) for s, _, _ in DISPLACEMENT}
        self.trend_effort = {s: trend_orders(n) for s, n in self.trend_names.items()}
        # slow_roll.low_rpm/high_rpm: 1X vectors published minus the slow-roll vector
        self.slow_roll = slow_roll.SlowRollCompensator.from_values(self.values)

    # ------------------------------------------------------------------ parameters
    def set_values(self, changes: dict) -> None:
        """Apply runtime parameter changes (names of :data:`RUNTIME`; validated by the
        caller); they take effect at the next block or key pulse.
        """
        bad = [k for k in changes if k not in RUNTIME]
        if bad:
            raise ValueError(f'not changeable while running: {", ".join(bad)}')
        self.values.update(changes)

    def pending_end(self, bearing: str) -> float | None:
        """End [s] of the oldest window of ``bearing`` waiting for probe samples, or None."""
        pend = self.pending[bearing]
        return float(pend[0][-1]) if pend else None

    # ------------------------------------------------------------------ input
    def push_waveform(self, t, angle, rpm, q, contact) -> list:
        """One waveform block: ``t`` [s] (n,), ``angle`` [rad] (n,), ``rpm`` (n,), ``q``
        (n, 12) SI, ``contact`` (n,) (> 0.5: a journal at the wall).  Returns the results in
        publishing order.
        """
        return self.push_waveforms([(t, angle, rpm, q, contact)])

    def push_probes(self, bearing: str, t, v) -> list:
        """Probe samples of ``bearing`` ('bearing_a'/'bearing_b'): ``t`` [s] (m,), ``v`` (m, 3)
        X, Y, centred output [V].  Returns the trend results of the windows they complete.
        """
        c0 = time.perf_counter() if self.timing else 0.0
        if bearing not in self.probes:
            raise ValueError(f'no probe stream {bearing!r}: one of {", ".join(PROBED)}')
        self.probes[bearing].push(t, v)
        out = self.slow_roll(self._count_probe_results(
            self._probe_trends(bearing, self._ready_probe_windows(bearing))))
        self._trim_probes(bearing)
        self._probe_stats()
        if self.timing:
            self.compute_s += time.perf_counter() - c0
        return out

    def push_waveforms(self, blocks) -> list:
        """Many waveform blocks (tuples as :meth:`push_waveform` takes), in time order: the
        results of feeding them one by one, computed in a few vectorised calls.
        """
        c0 = time.perf_counter() if self.timing else 0.0
        blocks = [check_block(*b) for b in blocks]
        blocks = [b for b in blocks if len(b[0]) >= 2]
        if not blocks:
            return []
        out = self.slow_roll(self._run(self._plan(blocks)))
        if self.timing:
            self.compute_s += time.perf_counter() - c0
        return out

    # ------------------------------------------------------------------ block plan
    def _plan(self, blocks) -> list:
        """Operating-point bookkeeping of every block (late, gap, speed change, restarts) and
        the kept blocks appended to the sample store.  Returns one step per block:
        ``('late',)`` or ``('block', gap, speed_restart, first absolute sample, length,
        restart, has_prev (the window holds samples before it), contact)``.
        """
        v = self.values
        if self.window is None:
            t, angle = blocks[0][0], blocks[0][1]
            # samples per revolution: n samples span n - 1 steps (the node had n / revs:
            # 257 for the simulator's 256, a window of 32.125 revolutions, lines off the Hann
            # bins and a prime factor that made every FFT 7x slower)
            revs = max((angle[-1] - angle[0]) / (2 * math.pi), 1e-9)
            spr = max(8, int(round((len(t) - 1) / revs)))
            self.window = WindowState(v['window_revs'] * spr,
                                      max(v['poincare_points'], 2 * MAX_PERIOD + 1))
        w = self.window
        tol = v['speed_change_tolerance']
        # per-block statistics, vectorised over blocks of one length
        nb = len(blocks)
        dts = np.empty(nb)
        rmax, rmin, cmax = np.empty(nb), np.empty(nb), np.empty(nb)
        by_len = collections.defaultdict(list)
        for i, b in enumerate(blocks):
            by_len[len(b[0])].append(i)
        for _, idx in by_len.items():
            tt = np.stack([blocks[i][0] for i in idx])
            rr = np.stack([blocks[i][2] for i in idx])
            dts[idx] = np.median(np.diff(tt, axis=1), axis=1)
            rmax[idx], rmin[idx] = rr.max(axis=1), rr.min(axis=1)
            cmax[idx] = np.stack([blocks[i][4] for i in idx]).max(axis=1)
        steps = []
        kept = []
        start = self._wave.hi
        for i, b in enumerate(blocks):
            t = b[0]
            dt = float(dts[i])
            gap = False
            if self.last_t is not None:
                if t[0] <= self.last_t:
                    steps.append(('late',))           # already superseded by newer samples
                    continue
                if t[0] - self.last_t > 1.5 * max(dt, self.dt or dt):
                    gap = True
            restart = gap
            if gap:
                w.ref_rpm = None
            # the window's operating point is the speed when it (re)started; any sample off
            # it by more than the tolerance restarts the window at the speed of the block's end
            speed = False
            if w.ref_rpm is not None and max(rmax[i] - w.ref_rpm, w.ref_rpm - rmin[i]) > \
                    tol * max(w.ref_rpm, 1.0):
                speed = restart = True
                w.ref_rpm = None
            if w.ref_rpm is None:
                w.ref_rpm = float(b[2][-1])
            if restart:
                w.blocks = 0
            # the window's last samples before the block: its crossing with the previous one
            has_prev = w.blocks > 0
            w.blocks += 1
            steps.append(('block', gap, speed, start, len(t), restart, has_prev,
                          bool(cmax[i] > 0.5)))
            kept.append(b)
            self.last_t, self.dt = float(t[-1]), dt
            start += len(t)
        if kept:
            rows = np.empty((start - self._wave.hi, self._wave.arr.shape[1]))
            for c, col in ((_T, 0), (_A, 1), (_R, 2), (_C, 4)):
                rows[:, c] = np.concatenate([b[col] for b in kept])
            rows[:, _Q:_C] = np.concatenate([b[3] for b in kept])
            # X, Y virtual probe of every virtually probed station (displays.probe_signal)
            for j in range(len(VIRTUAL)):
                for p, a in enumerate(self.probe_deg):
                    rows[:, _V + 2 * j + p] = displays.probe_signal(
                        rows[:, _Q + VIRTUAL_COLS[2 * j]], rows[:, _Q + VIRTUAL_COLS[2 * j + 1]],
                        a)
            self._wave.append(rows)
        return steps

    def _run(self, steps) -> list:
        """Key pulses and Poincaré points of every block, then the windows they close, the
        analyses, and the results in publishing order.
        """
        w = self.window
        G = self._wave.view()
        off = self._wave.lo
        gt, ga = G[:, _T], G[:, _A]
        # records for the key pulses: sections (window tail + block; alone after a restart)
        # and, after a speed-change restart, the trend's (previous block's tail + block)
        lo, hi, after, kind, where = [], [], [], [], []
        win_start = w.start
        prev_len = self._prev_len
        for j, st in enumerate(steps):
            if st[0] != 'block':
                continue
            _, gap, speed, s, n, restart, has_prev, _ = st
            ls = s - off
            if restart:
                win_start = s
            if not has_prev:
                lo.append(ls)
                after.append(-math.inf)
            else:
                tail = max(s - 3, win_start) - off
                lo.append(tail)
                after.append(float(gt[ls - 1]))
            hi.append(ls + n)
            kind.append(0)
            where.append(j)
            if speed and prev_len:
                lo.append(ls - min(3, prev_len))
                hi.append(ls + n)
                after.append(float(gt[ls - 1]))
                kind.append(1)
                where.append(j)
            prev_len = n
        keys, rec, _ = keys_of_records(gt, ga, lo, hi, after, self.mark)
        kind = np.asarray(kind, dtype=np.int64)
        sect = kind[rec] == 0
        pts = points_of_records(gt, G[:, _Q:_C], lo, hi, keys[sect], rec[sect])
        # keys per step: sections and (speed restarts) trend
        nrec = len(lo)
        bounds = np.searchsorted(rec, np.arange(nrec + 1))
        sec_keys = {}
        trend_keys = {}
        sec_pts = {}
        ps = 0
        for r in range(nrec):
            a, b = bounds[r], bounds[r + 1]
            if kind[r] == 0:
                sec_keys[where[r]] = keys[a:b]
                sec_pts[where[r]] = pts[ps:ps + (b - a)]
                ps += b - a
            else:
                trend_keys[where[r]] = keys[a:b]
        return self._windows(steps, sec_keys, sec_pts, trend_keys)

    # ------------------------------------------------------------------ windows
    def _windows(self, steps, sec_keys, sec_pts, trend_keys) -> list:
        v = self.values
        w = self.window
        G = self._wave.view()
        off = self._wave.lo
        gt = G[:, _T]
        every_spec = int(v['spectrum_every_revs'])
        every_trend = int(v['trend_every_revs'])
        # pass 1: the state machine of the block-by-block stream, recording what each block
        # publishes: points, analyses, virtual windows, bearing windows (or their fates)
        events = []
        analyses = []
        virtual = []
        probe_jobs = {b: [] for b in PROBED}
        kh = self._keys.hi                  # absolute key count (appended after the loop)
        new_keys, new_pts, new_contact = [], [], []
        for j, st in enumerate(steps):
            if st[0] == 'late':
                events.append(('late',))
                continue
            _, gap, speed, s, n, restart, _, contact = st
            ev = {'gap': gap, 'speed': speed, 'analysis': None, 'virtual': [], 'drops': {},
                  'probe': {}}
            if restart:
                w.start, w.key0, self.revs_since = s, kh, 0
            k = sec_keys[j]
            if len(k):
                new_keys.append(k)
                new_pts.append(sec_pts[j])
                new_contact.append(np.full(len(k), float(contact)))
            kh += len(k)
            ev['keys'] = (kh - len(k), kh)
            self.revs_since += len(k)
            if self.revs_since >= every_spec:
                self.revs_since = 0
                ev['analysis'] = len(analyses)
                analyses.append((s + n, max(s + n - w.max_samples, w.start),
                                 max(w.key0, kh - w.max_points), kh))
            # trend: the sections' pulses unless the spectrum window just restarted
            if gap:
                self.trend_keys.clear()
                self.trend_wave.clear()
                self.trend_tail = False
                self.trend_count = 0
            tk = k
            if restart and not gap:
                tk = trend_keys.get(j, k) if self.trend_tail else k
            self.trend_tail = True
            self.trend_wave.append((s, float(gt[s - off])))
            for key in tk:
                self.trend_keys.append(float(key))
                self.trend_count += 1
                if len(self.trend_keys) > self.trend_w and self.trend_count >= every_trend:
                    self.trend_count = 0
                    kk = np.array(self.trend_keys)
                    if self.trend_wave[0][1] <= kk[0]:
                        ev['virtual'].append(len(virtual))
                        virtual.append(kk)
                    for b in PROBED:
                        pend = self.pending[b]
                        if len(pend) >= TREND_PENDING_MAX:
                            pend.popleft()
                            ev['drops'][b] = ev['drops'].get(b, 0) + 1
                        pend.append(kk)
            # keep the blocks that reach the oldest key still needed
            tw = self.trend_wave
            if self.trend_keys:
                while len(tw) > 1 and tw[1][1] <= self.trend_keys[0]:
                    tw.popleft()
            else:
                while len(tw) > 2:
                    tw.popleft()
            for b in PROBED:
                ready = self._ready_probe_windows(b)
                if ready:
                    ev['probe'][b] = (len(probe_jobs[b]), len(probe_jobs[b]) + len(ready))
                    probe_jobs[b] += ready
            self._prev_len = n
            events.append(ev)
        if new_keys:
            rows = np.empty((kh - self._keys.hi, 14))
            rows[:, 0] = np.concatenate(new_keys)
            rows[:, 1:13] = np.concatenate(new_pts)
            rows[:, 13] = np.concatenate(new_contact)
            self._keys.append(rows)
        # pass 2: the numerics, all windows of a kind in one call
        pp = self._keys.view()
        koff = self._keys.lo
        vt = self._virtual_trends(G, virtual)
        an = self._analyses(G, off, pp, koff, analyses)
        pt = self._probe_trends_all(probe_jobs)
        # pass 3: results and statistics in publishing order
        out = []
        stats = self.stats
        for ev in events:
            stats['blocks'] += 1
            if isinstance(ev, tuple):           # late
                stats['late_blocks'] += 1
                continue
            if ev['gap']:
                stats['gaps'] += 1
                stats['restarts'] += 1
                stats['restart: gap in the samples (dropped block)'] += 1
            if ev['speed']:
                stats['restarts'] += 1
                stats['restart: speed change'] += 1
            k0, k1 = ev['keys']
            for r in range(k0 - koff, k1 - koff):
                t_key = float(pp[r, 0])
                for s, ix, iy in DISPLACEMENT:
                    out.append(PoincarePoint(t_key, s, float(pp[r, 1 + ix]),
                                             float(pp[r, 1 + iy])))
            stats['revolutions'] += k1 - k0
            if ev['analysis'] is not None and an[ev['analysis']] is not None:
                res, t_end = an[ev['analysis']]
                out += res[:-1]
                statuses = res[-1] + [self._input_status()]
                out.append(MotionReport(t_end, statuses))
            for i in ev['virtual']:
                out += vt[i]
                stats['trend_points'] += len(vt[i])
            for b, nd in ev['drops'].items():
                stats['trend: no probe samples'] += nd
            for b in PROBED:
                if b in ev['probe']:
                    a, z = ev['probe'][b]
                    out += self._count_probe_results(pt[b][a:z])
            self._probe_stats()
        for b in PROBED:
            self._trim_probes(b)
        # what later blocks need: the spectrum window (its tail included), the trend's blocks
        hi = self._wave.hi
        keep = min(max(hi - w.max_samples, w.start), hi - 3)
        if self.trend_wave:
            keep = min(keep, self.trend_wave[0][0])
        self._wave.forget(keep)
        self._keys.forget(max(self._keys.hi - w.max_points, w.key0))
        return out

    def _count_probe_results(self, results) -> list:
        """The Trends of :meth:`_probe_trends` results; the skipped windows counted."""
        out = []
        for r in results:
            if isinstance(r, str):
                self.stats[r] += 1
            else:
                out.append(r)
                self.stats['trend_points'] += 1
        return out

    def _ready_probe_windows(self, bearing: str) -> list:
        """Pop the waiting windows of ``bearing`` that its probe samples cover."""
        pb, pend = self.probes[bearing], self.pending[bearing]
        ready = []
        while pend and pb.t.size and pb.t[-1] >= pend[0][-1]:
            ready.append(pend.popleft())
        return ready

    def _trim_probes(self, bearing: str) -> None:
        """Keep what the next windows need: from the oldest key still in use."""
        start = [self.trend_keys[0]] if self.trend_keys else []
        pend = self.pending[bearing]
        start += [pend[0][0]] if pend else []
        if start or self.last_t is not None:
            self.probes[bearing].trim(min(start) if start else self.last_t)

    def _probe_stats(self) -> None:
        self.stats['probe_late'] = sum(p.late for p in self.probes.values())
        self.stats['probe_slow_decode'] = self.probe_slow_decode

    # ------------------------------------------------------------------ trends
    def _virtual_trends(self, G, windows) -> list:
        """Trend results of the virtually probed stations, per window (list of lists)."""
        if not windows:
            return []
        kk = np.stack(windows)
        rv = window_vectors(G[:, _T], G[:, _V:], kk)
        out = [[] for _ in windows]
        for j, (s, _, _) in enumerate(VIRTUAL):
            pos, vel = trend_rows(rv, 2 * j)
            names, effort = self.trend_names[s], self.trend_effort[s]
            for i, (p, q) in enumerate(zip(pos.tolist(), vel.tolist())):
                out[i].append(Trend(float(kk[i, -1]), s, names, p, q, effort))
        return out

    def _probe_trends(self, bearing: str, windows) -> list:
        """Per window of ``bearing``: its Trend, or the name of the statistic that skipped it
        ('trend: probe samples missing', 'trend: probe gap').
        """
        if not windows:
            return []
        return self._probe_trends_of([bearing], np.stack(windows), [self._span(bearing,
                                                                               windows)])[0]

    def _probe_trends_all(self, jobs: dict) -> dict:
        """:meth:`_probe_trends` of every bearing; bearings with the same windows over the
        same sample times (the simulator's probes share one grid) in one pass.
        """
        out = {b: [] for b in PROBED}
        todo = [b for b in PROBED if jobs[b]]
        if len(todo) > 1:
            kk = np.stack(jobs[todo[0]])
            spans = [self._span(b, jobs[b]) for b in todo]
            if all(len(jobs[b]) == len(kk) and np.array_equal(np.stack(jobs[b]), kk)
                   for b in todo[1:]) and \
                    all(np.array_equal(sp[0], spans[0][0]) for sp in spans[1:]):
                for b, r in zip(todo, self._probe_trends_of(todo, kk, spans)):
                    out[b] = r
                return out
        for b in todo:
            out[b] = self._probe_trends(b, jobs[b])
        return out

    def _span(self, bearing: str, windows):
        """(t, v, i0, i1, a0) of the probe samples the windows cover, with two neighbours
        either side for the cubic (as reading each window from its own samples: the rest of
        the stream is not touched); i0, i1 the sample at or before each window's start and
        the first at or after its end, local to the span that starts at sample a0.
        """
        pb = self.probes[bearing]
        kk0 = np.array([k[0] for k in windows])
        kk1 = np.array([k[-1] for k in windows])
        i0 = np.searchsorted(pb.t, kk0, 'right') - 1
        i1 = np.searchsorted(pb.t, kk1, 'left')
        a0 = max(int(i0.min()) - 2, 0)
        b0 = int(i1.max()) + 3
        return pb.t[a0:b0], pb.v[a0:b0], i0 - a0, i1 - a0, a0

    def _probe_trends_of(self, bearings, kk, spans) -> list:
        """Per bearing, per window: Trend or skip reason; the bearings' spans have equal
        sample times (one reading of all their X, Y columns).
        """
        t, _, i0, i1, a0 = spans[0]
        n = len(kk)
        missing = i0 < -a0
        step = np.diff(t)
        smax = _segment_reduce(np.maximum, step, np.maximum(i0, 0), i1, -np.inf)
        smin = _segment_reduce(np.minimum, step, np.maximum(i0, 0), i1, np.inf)
        gap = ~missing & (i1 > i0) & (smax > 1.5 * smin)      # lost samples inside the window
        ok = ~missing & ~gap
        out = []
        skip = [None] * n
        for i in np.flatnonzero(missing):
            skip[i] = 'trend: probe samples missing'
        for i in np.flatnonzero(gap):
            skip[i] = 'trend: probe gap'
        if not ok.any():
            return [list(skip) for _ in bearings]
        kk_ok, a, b = kk[ok], i0[ok], i1[ok]
        # a 1 kHz probe stream is sparse (28 samples/rev at 2142 rpm): cubic reading, each
        # window from its samples up to the first at or after its end -- what is there when
        # the window becomes ready whenever the rest arrives, so the values do not depend on it
        sig = np.concatenate([sp[1][:, :2] for sp in spans], axis=1)
        rv = window_vectors(t, sig, kk_ok, interp='cubic',
                            bounds=(np.maximum(a - 2, 0), b + 1))
        # order k needs >= 7k samples per revolution (cubic reading within ~1 %)
        max_order = (b - a) / self.trend_w / MIN_SAMPLES_PER_ORDER
        for j, (bearing, sp) in enumerate(zip(bearings, spans)):
            res = list(skip)
            v0 = _segment_reduce(np.add, sp[1][:, 2], a, b + 1, NAN) / (b + 1 - a)
            pos, vel = trend_rows(rv, 2 * j, self.sens, v0, max_order=max_order)
            cx, cy = displays.gap_to_position(rv['mean'][:, 2 * j], rv['mean'][:, 2 * j + 1],
                                              v0, self.sens, self.probe_deg)
            pos = np.column_stack((pos, cx, cy))
            vel = np.column_stack((vel, np.full((len(kk_ok), 2), NAN)))
            names, effort = self.trend_names[bearing], self.trend_effort[bearing]
            for i, p, q in zip(np.flatnonzero(ok), pos.tolist(), vel.tolist()):
                res[i] = Trend(float(kk[i, -1]), bearing, names, p, q, effort)
            out.append(res)
        return out

    # ------------------------------------------------------------------ analyses
    def _analyses(self, G, off, pp, koff, jobs) -> list:
        """Per analysis job (end, start sample, first key, end key; absolute): (results
        without the input status, stamp) or None when the window is too short.
        """
        out = [None] * len(jobs)
        if not jobs:
            return out
        max_order = self.values['spectrum_max_order']
        cols = [c for _, ix, iy in DISPLACEMENT for c in (ix, iy)]
        prep = []
        for j, (end, start, k0, k1) in enumerate(jobs):
            seg = G[start - off:end - off]
            t = seg[:, _T]
            keys = pp[k0 - koff:k1 - koff, 0]
            keys = keys[(keys >= t[0]) & (keys <= t[-1])]
            if len(keys) < MIN_WINDOW_REVS + 1:
                continue
            if len(keys) % 2 == 0:              # even number of revolutions: 0.5X phase defined
                keys = keys[1:]
            running_hz = float(np.mean(seg[:, _R])) / 60.0
            if running_hz <= 0.0:
                continue
            prep.append((j, seg, t, keys, running_hz))
        # spectra: all windows of one length in one FFT
        by_len = collections.defaultdict(list)
        for p in prep:
            by_len[len(p[2])].append(p)
        by_job = {}
        for n, group in by_len.items():
            ts = np.stack([p[2] for p in group])
            fs = 1.0 / np.median(np.diff(ts, axis=1), axis=1)
            n_keep = 0
            keeps = []
            for p, f in zip(group, fs):
                freq = np.fft.rfftfreq(n, 1.0 / float(f))
                orders = freq / p[4]
                keep = orders <= max_order
                keeps.append((freq, orders, keep))
                n_keep = max(n_keep, int(np.flatnonzero(keep)[-1]) + 1 if keep.any() else 0)
            # a few windows per FFT call: the batch stays in the cache (a 100 MB batch of
            # the whole demo ran 10x slower per transform)
            qcols = _Q + np.array(cols)
            for c0 in range(0, len(group), SPECTRA_PER_CALL):
                part = group[c0:c0 + SPECTRA_PER_CALL]
                x = np.stack([p[1][:, qcols].T for p in part]).reshape(-1, n)
                amp = amplitude_spectra(x, max(n_keep, 1)).reshape(len(part), len(cols), -1)
                for g, p in enumerate(part):
                    by_job[p[0]] = (float(fs[c0 + g]), keeps[c0 + g], amp[g])
        for j, seg, t, keys, running_hz in prep:
            fs, (freq, orders, keep), amp = by_job[j]
            t_end = float(t[-1])
            nk = int(np.count_nonzero(keep))
            contact = bool(np.any(pp[jobs[j][2] - koff:jobs[j][3] - koff, 13] > 0.5))
            spr = len(t) / max(len(keys) - 1, 1) if len(keys) > 1 else ANALYSIS_SAMPLES_PER_REV
            d = max(1, int(spr // ANALYSIS_SAMPLES_PER_REV))
            td, qd = t[::d], seg[::d, _Q:_C]
            fit_amp, fit_ph = order_fits(td, qd[:, cols], keys)
            pts_all = pp[jobs[j][2] - koff:jobs[j][3] - koff, 1:13]
            res, statuses = [], []
            fl, ol = freq[keep].tolist(), orders[keep].tolist()
            for k, (s, ix, iy) in enumerate(DISPLACEMENT):
                ax, ay = amp[2 * k, :nk], amp[2 * k + 1, :nk]
                res.append(Spectrum(t_end, s, fl, ol, np.hypot(ax, ay).tolist()))
                res.append(OrderFit(t_end, s, ORDER_NAMES,
                                    np.concatenate((fit_amp[2 * k], fit_amp[2 * k + 1])).tolist(),
                                    np.concatenate((fit_ph[2 * k], fit_ph[2 * k + 1])).tolist(),
                                    [float(o) for o in ORDERS * 2]))
                if len(pts_all) >= 2 * MAX_PERIOD + 1:
                    c = classify.classify_motion(pts_all[:, [ix, iy]], x=qd[:, ix], fs=fs / d,
                                                 running_hz=running_hz, contact=contact,
                                                 max_period=MAX_PERIOD)
                    self.last_class[s] = c
                    statuses.append(_motion_status(s, c, running_hz, len(pts_all)))
            res.append(statuses)
            out[j] = (res, t_end)
        return out

    def _input_status(self) -> Status:
        st = self.stats
        values = [(k, v) for k, v in sorted(st.items())]
        values.append(('compute_s_total', float(self.compute_s)))
        level = WARN if (st['gaps'] or st['late_blocks']) else OK
        return Status('input', level, f'{st["blocks"]} blocks, {st["gaps"]} gaps, '
                      f'{st["late_blocks"]} late', values)


def _motion_status(station: str, c: classify.Classification, running_hz: float,
                   n_points: int) -> Status:
    level = WARN if c.motion == 'rub' else OK
    dom = '' if c.dominant_order is None else f'{c.dominant_order:.3g}'
    values = [('motion', c.motion), ('period', c.period), ('dominant_order', dom),
              ('confidence', float(c.confidence)), ('running_hz', running_hz),
              ('poincare_points', n_points)]
    if 'underlying' in c.details:
        values.append(('underlying', c.details['underlying']))
    return Status(f'{station} motion', level, f'{c.motion}, dominant order {dom or "-"}', values)


# ---------------------------------------------------------------------------- second core
#: bytes of each of the memories a forked :class:`AnalyzerProcess` shares with its child for
#: the pushed arrays (the demo's 1 s batches are ~2 MB); a larger push goes through the pipe
SHARED_PUSH_BYTES = 8 << 20
#: how many such memories: so many pushes may be outstanding and still go through shared memory
#: (a caller may then run that many pushes ahead of the results it has read)
SHARED_PUSH_BUFFERS = 4


def _to_shared(buf: np.ndarray, probes: dict, blocks) -> tuple | None:
    """Copy a push's arrays into ``buf`` (float64); their (offset, shape) layout, or None if
    they do not fit (or are not numbers).
    """
    off = 0

    def put(a):
        nonlocal off
        a = np.asarray(a, dtype=float)
        n = a.size
        if off + n > buf.size:
            raise OverflowError
        np.copyto(buf[off:off + n].reshape(a.shape), a)
        off += n
        return off - n, a.shape
    try:
        return ({b: (put(t), put(v)) for b, (t, v) in probes.items()},
                [tuple(put(a) for a in blk) for blk in blocks])
    except (OverflowError, TypeError, ValueError):
        return None


def _from_shared(buf: np.ndarray, layout) -> tuple[dict, list]:
    """The arrays of :func:`_to_shared`, copied out (the parent reuses the memory)."""
    def get(m):
        off, shape = m
        return buf[off:off + math.prod(shape)].reshape(shape).copy()
    probes, blocks = layout
    return ({b: (get(t), get(v)) for b, (t, v) in probes.items()},
            [tuple(get(m) for m in blk) for blk in blocks])


def _worker(conn, values: dict, timing: bool, encode, parent_end=None, shared=None,
            first=None) -> None:
    """The child of :class:`AnalyzerProcess`: ``first()``'s answer if there is one, then a
    StreamAnalyzer answering requests.
    """
    import signal
    if parent_end is not None:
        # a forked child inherits the parent's end of the pipe: closed here, a parent killed
        # outright gives EOF on recv and a broken pipe on send instead of a child that waits
        # forever (on a full pipe it would be reading itself)
        parent_end.close()
    # Ctrl-C (or a SIGTERM to the process group) reaches the whole group: the parent decides
    # (it finishes its file and closes this child); the child itself ignores both, and ends
    # when the parent closes it or goes away (below)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if parent_end is not None:
        # forked: what the parent left here (~140k objects) stays for the child's life; out
        # of the collector's generations, a full collection does not walk it (~0.1 CPU-s
        # each) nor copy its pages
        import gc
        gc.freeze()
    if first is not None:
        try:
            answer = ('ok', first())
        except Exception as exc:            # noqa: BLE001  reported to the parent, raised there
            answer = ('error', f'{type(exc).__name__}: {exc}')
        try:
            conn.send(answer)
        except OSError:                     # the parent went away
            return
    sa = StreamAnalyzer(values, timing=timing)
    parent = os.getppid()
    idle_s, pushed = 0.0, False         # waiting for the next request, after the first push
    while True:
        waiting_since = time.monotonic()
        try:
            # a forked child holds the parent's end of the pipe too, so a parent killed
            # outright gives no EOF here: it is noticed by the child's new parent process id
            if not conn.poll(0.5):
                if os.getppid() != parent:
                    return
                continue
            msg = conn.recv()
        except (EOFError, OSError):         # the parent went away
            return
        if pushed:
            idle_s += time.monotonic() - waiting_since
        if msg[0] == 'close':
            conn.send(('ok', (dict(sa.stats), sa.compute_s, idle_s)))
            return
        pushed = pushed or msg[0] in ('push', 'push_shared')
        try:
            if msg[0] in ('push', 'push_shared'):
                probes, blocks = (msg[1], msg[2]) if msg[0] == 'push' else \
                    _from_shared(shared[msg[1]], msg[2])
                out = []
                for bearing, (t, v) in probes.items():
                    out += sa.push_probes(bearing, t, v)
                out += sa.push_waveforms(blocks)
                conn.send(('ok', [encode(r) for r in out] if encode else out))
            elif msg[0] == 'set':                 # checked by the parent: no answer
                sa.set_values(msg[1])
            else:
                conn.send(('error', f'unknown request {msg[0]!r}'))
        except (BrokenPipeError, ConnectionError):     # the parent went away
            return
        except Exception as exc:            # noqa: BLE001  reported to the parent, raised there
            try:
                conn.send(('error', f'{type(exc).__name__}: {exc}'))
            except OSError:
                return


class AnalyzerProcess:
    """A :class:`StreamAnalyzer` in a child process, so that its work overlaps the caller's
    (the offline engine's simulation on one core, the analysis on the other).

    :meth:`push` sends probe samples and waveform blocks (as :meth:`StreamAnalyzer.push_probes`
    then :meth:`StreamAnalyzer.push_waveforms` take them) and returns at once;
    :meth:`results` returns the results of the oldest outstanding push, waiting for them if
    need be -- the same results, in the same order, as the in-process analyzer gives for the
    same pushes.  Pushes of ~0.5-1 s of simulation amortise the per-call cost.  ``start``:
    the multiprocessing start method (default 'fork' where there is one: no second interpreter
    start-up or imports; the caller must not hold threads a fork would break, e.g. a DDS
    context).  ``encode``: a function applied to every result in the child, whose return
    values :meth:`results` gives instead (e.g. to CDR bytes: the results' own pickling cost
    the caller about half of what the analysis saved it, measured).  An error in the child
    raises RuntimeError at :meth:`results`.  ``first``: a function (no arguments) the child
    calls before anything else, whose return value :meth:`first_result` gives: a piece of the
    caller's own start-up done on the second core (the offline engine's static equilibrium).

    A push never waits for the child: up to :data:`SHARED_PUSH_BUFFERS` outstanding pushes go
    through shared memory (a few hundred bytes of layout in the pipe), so a caller may push
    the next batch before it reads the last one's results and the child never idles between
    them; a push through the pipe (too large, or no memory free) first reads every outstanding
    push's results, kept for :meth:`results` (the child may be blocked sending them: a large
    push into its full pipe meanwhile would wait forever).  :meth:`ready` says whether
    :meth:`results` would return without waiting for the child to compute.
    """

    def __init__(self, values: dict, *, timing: bool = False, start: str | None = None,
                 encode=None, first=None):
        import multiprocessing as mp
        missing = [k for k in _REQUIRED if k not in values]
        if missing:                         # fail here, not in the child
            raise ValueError(f'StreamAnalyzer: missing parameter(s) {", ".join(missing)}')
        if start is None:
            start = 'fork' if 'fork' in mp.get_all_start_methods() else 'spawn'
        ctx = mp.get_context(start)
        self._conn, child = ctx.Pipe()
        # forked: the pushed arrays through memory both processes map (a copy in, a copy
        # out) instead of pickled through the pipe (the demo's 66 MB of waveform cost the
        # parent ~0.2 CPU-s pickling and writing, the child as much reading); one memory per
        # outstanding push (the child copies a push out when it takes it up, and is done with
        # its memory when its results are read; pages are only mapped when first written)
        self._shared = None
        if start == 'fork':
            import mmap
            self._shared = [np.frombuffer(mmap.mmap(-1, SHARED_PUSH_BYTES), dtype=np.float64)
                            for _ in range(SHARED_PUSH_BUFFERS)]
        self._proc = ctx.Process(target=_worker,
                                 args=(child, dict(values), timing, encode,
                                       self._conn if start == 'fork' else None,
                                       self._shared, first),
                                 daemon=True, name='stream-analyzer')
        self._proc.start()
        child.close()
        self._first = first is not None     # first()'s answer not read yet
        self.outstanding = 0
        # per outstanding push, oldest first: the shared memory it uses (None: the pipe)
        self._memory_of: collections.deque = collections.deque()
        self._read: collections.deque = collections.deque()     # answers read ahead, in order
        self.stats: dict | None = None      # the child's statistics, after close()
        self.compute_s: float | None = None
        # how well the two processes overlap [s wall]: the caller's waits for answers not yet
        # there, and (after close()) the child's time waiting for requests after the first push
        self.waited_s = 0.0
        self.child_idle_s: float | None = None

    def push(self, probes: dict | None = None, blocks=()) -> None:
        """Queue probe samples ``{bearing: (t, v)}`` and then waveform blocks."""
        probes, blocks = dict(probes or {}), list(blocks)
        # a memory no unanswered push uses (the child is done with those of answered ones)
        busy = {m for m in self._memory_of if m is not None}
        free = [m for m in range(len(self._shared or ())) if m not in busy]
        layout = _to_shared(self._shared[free[0]], probes, blocks) if free else None
        try:
            if layout is not None:
                self._conn.send(('push_shared', free[0], layout))
                self._memory_of.append(free[0])
            else:
                while len(self._read) < len(self._memory_of):      # (see the class docstring)
                    self._read.append(self._answer())
                self._conn.send(('push', probes, blocks))
                self._memory_of.append(None)
        except OSError:                     # (a broken pipe: as results() says it)
            raise RuntimeError('the analyzer process ended unexpectedly') from None
        self.outstanding += 1

    def ready(self) -> bool:
        """True when :meth:`results` would not wait for the child's computation: the oldest
        outstanding push has been answered (or there is none).
        """
        if self._first and self._conn.poll(0):
            self._skip_first()              # (it comes first: not an answer to a push)
        return (not self.outstanding or bool(self._read)
                or (not self._first and self._conn.poll(0)))

    def set_values(self, changes: dict) -> None:
        """:meth:`StreamAnalyzer.set_values`, applied after the pushes sent before it."""
        bad = [k for k in changes if k not in RUNTIME]
        if bad:
            raise ValueError(f'not changeable while running: {", ".join(bad)}')
        self._conn.send(('set', dict(changes)))

    def first_result(self):
        """What ``first()`` returned in the child (waits for it; once).  RuntimeError if it
        raised or the child ended.
        """
        if not self._first:
            raise RuntimeError('first_result: no first() answer outstanding')
        try:
            kind, payload = self._conn.recv()
        except EOFError:
            raise RuntimeError('the analyzer process ended unexpectedly') from None
        self._first = False
        if kind == 'error':
            raise RuntimeError(f'analyzer process: {payload}')
        return payload

    def results(self) -> list:
        """The results of the oldest outstanding push (waits for the child)."""
        if not self.outstanding:
            self._skip_first()
            return []
        kind, payload = self._read.popleft() if self._read else self._answer()
        self.outstanding -= 1
        self._memory_of.popleft()
        if kind == 'error':
            raise RuntimeError(f'analyzer process: {payload}')
        return payload or []

    def _answer(self) -> tuple:
        """The child's next answer to a push: ('ok', results) or ('error', text)."""
        self._skip_first()
        try:
            if not self._conn.poll(0):
                waiting_since = time.monotonic()
                self._conn.poll(None)
                self.waited_s += time.monotonic() - waiting_since
            return self._conn.recv()
        except EOFError:
            raise RuntimeError('the analyzer process ended unexpectedly') from None

    def _skip_first(self) -> None:
        """Read first()'s answer if it is still due (it comes before any result)."""
        if self._first:
            try:
                self.first_result()
            except RuntimeError:
                pass

    def close(self) -> list:
        """Collect the outstanding results (returned, in push order), stop the child, keep
        its final ``stats`` and ``compute_s``.
        """
        out = []
        if self._proc.is_alive():
            while self.outstanding or self._first:
                out += self.results()
            self._conn.send(('close',))
            kind, payload = self._conn.recv()
            self.stats, self.compute_s, self.child_idle_s = payload
        self._proc.join(timeout=10)
        self._conn.close()
        return out

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if exc[0] is None:
            self.close()
        else:                               # an error on our side: do not wait for results
            self._proc.kill()
            self._proc.join(timeout=10)
