"""The standard condition-monitoring displays as numbers (Bently ADRE / System 1 practice,
API 670 monitors): pure NumPy, no plotting, no file I/O (docs/ANALYSIS.md, "Standard displays").

A monitor sees a shaft through an X/Y proximity-probe pair and a once-per-revolution keyphasor.
Everything here starts from that:

* :func:`probe_signal` -- shaft-centre motion seen by a probe at ``angle`` from top dead centre
  (motion *toward* the probe positive, as a monitor displays it);
* :func:`revolution_vectors` -- per revolution between consecutive key pulses: direct pk-pk,
  the 1X and 2X vectors (one revolution) and the 0.5X vector (two revolutions), with the shaft
  angle taken linear in time between the pulses (what a tracking filter assumes);
* :func:`bin_by_speed` -- vector averages in speed bins (Bode / polar of a run-up or coast-down);
* :func:`spectrum_windows` -- half (one probe) or full (X/Y orbit, forward/reverse) spectra of
  consecutive windows: cascade (against speed) and waterfall (against time);
* :func:`gap_to_position`, :func:`centerline` -- the shaft's average position in the clearance
  circle from the gap (DC) voltages, per revolution;
* :func:`orbit_window` -- the last revolutions of an orbit with the keyphasor marks.

Conventions: a vector is ``A exp(-i phi)`` with ``A`` the 0-pk amplitude and ``phi`` the phase
*lag* [deg, 0..360) behind the keyphasor: the filtered signal is ``A cos(order theta - phi)``,
theta = 0 at a key pulse (the analyzer's ``orders`` topic uses the same definition).  The shaft
turns from +y toward +x (y down), so the forward orbit is ``z = y + i x`` (as
:func:`rod_rotor_sim.analysis.spectra.full_spectrum`).  Lengths are in the unit of the input
(metres from the rig); :func:`scale_amplitude` converts to um or mil, 0-pk or pk-pk.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from .poincare import keyphasor_times
from .spectra import amplitude_spectrum, full_spectrum

#: metres -> display unit
UNIT_SCALE = {'um': 1e6, 'mil': 1.0 / 25.4e-6}
#: amplitude conventions: factor on the 0-pk amplitude of a filtered vector
AMP_FACTOR = {'pp': 2.0, '0-pk': 1.0}
#: the rig's default probe pair: X at 45 deg right of top dead centre, Y at 45 deg left
DEFAULT_PROBE_ANGLES_DEG = (45.0, -45.0)


@dataclass
class ShaftRecord:
    """What the displays read, from any source (simulate output or MCAP recording).

    ``t`` [s]; ``angle`` continuous shaft angle [rad] or None; ``speed_rpm`` or None;
    ``stations`` name -> (x, y) [m] in model coordinates (x horizontal, y down), sampled at ``t``;
    ``keyphasor`` key-pulse instants [s]; ``clearance`` radial bearing clearance [m] or None;
    ``gap`` bearing station -> (t [s], vx, vy [V], v_centred [V]) probe outputs or absent;
    ``probe_angles_deg`` (X, Y) probe positions from top dead centre (toward +x positive);
    ``sensitivity`` probe scale factor [V/m] (API 670: 7.87 V/mm); ``source`` for titles.
    """

    t: np.ndarray
    stations: dict
    keyphasor: np.ndarray
    angle: np.ndarray | None = None
    speed_rpm: np.ndarray | None = None
    clearance: float | None = None
    gap: dict = field(default_factory=dict)
    probe_angles_deg: tuple = DEFAULT_PROBE_ANGLES_DEG
    sensitivity: float = 7.87e3
    source: str = ''

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=float)
        self.keyphasor = np.asarray(self.keyphasor, dtype=float)


def keyphasor_from_angle(t, angle, mark_deg: float = 0.0) -> np.ndarray:
    """Key-pulse instants [s]: the continuous shaft angle crossing ``mark_deg + 360 n``."""
    return keyphasor_times(t, angle, math.radians(mark_deg))


def probe_signal(x, y, angle_deg: float) -> np.ndarray:
    """Motion toward a probe at ``angle_deg`` from top dead centre (toward +x positive) [unit of
    x, y]: the probe looks along ``u = (sin a, -cos a)`` in model coordinates (y down).
    """
    a = math.radians(angle_deg)
    return np.asarray(x) * math.sin(a) - np.asarray(y) * math.cos(a)


def scale_amplitude(amp_m, unit: str = 'um', kind: str = 'pp'):
    """0-pk amplitude [m] of a filtered vector -> display value in ``unit``, ``kind`` pp|0-pk."""
    return np.asarray(amp_m) * UNIT_SCALE[unit] * AMP_FACTOR[kind]


def amplitude_label(unit: str = 'um', kind: str = 'pp') -> str:
    return f"{'µm' if unit == 'um' else 'mil'} {'pk-pk' if kind == 'pp' else '0-pk'}"


def lag_deg(vec) -> np.ndarray:
    """Phase lag [deg, 0..360) of vectors ``A exp(-i phi)``."""
    return np.mod(-np.degrees(np.angle(vec)), 360.0)


@dataclass
class RevolutionVectors:
    """Per-revolution values of one signal (arrays of the number of revolutions ``n``).

    Revolution k starts at key pulse ``t0[k]``; its values are taken over the ``window_revs``
    revolutions from there up to ``t1[k]`` (complete windows only).  ``rpm`` = 60 x
    window_revs/(t1 - t0); ``direct_pp`` peak-to-peak of the unfiltered signal; ``mean`` its
    average (DC); ``x1``, ``x2``, ``x05`` the 1X, 2X and 0.5X vectors, complex 0-pk
    ``A exp(-i phi)``.
    """

    t0: np.ndarray
    t1: np.ndarray
    rpm: np.ndarray
    direct_pp: np.ndarray
    mean: np.ndarray
    x1: np.ndarray
    x2: np.ndarray
    x05: np.ndarray

    @property
    def t_mid(self) -> np.ndarray:
        return 0.5 * (self.t0 + self.t1)

    def __len__(self):
        return len(self.t0)


def revolution_vectors(t, s, keys, samples_per_rev: int = 64,
                       window_revs: int = 2, interp: str = 'linear') -> RevolutionVectors:
    """Direct pk-pk, DC, 1X, 2X and 0.5X vectors of ``s``, one set per revolution.

    Each window of ``window_revs`` revolutions (key pulse k to key pulse k + window_revs) is
    resampled at ``samples_per_rev`` points per revolution uniform in shaft angle -- the instants
    interpolated through the key pulses (cubic in the revolution count, so constant-acceleration
    run-ups and coast-downs are tracked; a monitor's tracking filter assumes the same) -- and the
    order components are the DFT bins.  With the default two revolutions the
    0.5X line (whirl, rub) does not leak into 1X/2X, and the 0.5X phase is referred to the first
    pulse of the window (so it alternates by 180 deg from one revolution to the next); the
    result is exact for signals made of these orders at constant speed.  ``window_revs = 1``
    gives single-revolution vectors (no 0.5X).  ``window_revs >= 4`` applies a Hann taper over
    the window (still exact for the k/window_revs orders, which fall on bins at least two bins
    apart), a narrower tracking filter whose sidelobes keep non-synchronous lines (oil whip at
    ~0.45X) out of the 1X vector, at the price of more smearing on a fast run-up.  Key pulses
    outside ``[t[0], t[-1]]`` are dropped.

    ``interp`` is how ``s`` is read at the uniform-angle instants: ``'linear'`` (default) or
    ``'cubic'`` (4-point Lagrange through the neighbouring samples, :func:`_cubic4`).  Linear
    interpolation attenuates order k by about ``(pi k / n)**2 / 3`` at ``n`` samples per
    revolution (1X -0.4 %, 2X -1.7 % for a 1 kHz probe stream at 2142 rpm, n = 28); the cubic
    one keeps such sparse streams within 4e-5 (1X) and 6e-4 (2X) there.  ``s`` may be 2-D,
    ``(len(t), m)``: m signals on one time base in one pass (the live analyzer's trend); every
    field then has a trailing axis of m.
    """
    t = np.asarray(t, dtype=float)
    s = np.asarray(s, dtype=float)
    w = int(window_revs)
    if w < 1:
        raise ValueError('window_revs must be >= 1')
    N = int(samples_per_rev)
    k, n, tgrid = _angle_grid(t, keys, N)
    gain, e1, e2, e05 = _order_kernels(N, w)
    if interp == 'cubic':
        def read(tq):
            return _cubic4(tq, t, s)
    elif interp == 'linear':
        def read(tq):
            return _linear(tq, t, s)
    else:
        raise ValueError(f"interp must be 'linear' or 'cubic', not {interp!r}")
    m = max(n - w + 1, 0)              # complete windows only
    tail = s.shape[1:]
    if m == 0:
        e = np.zeros((0,) + tail)
        return RevolutionVectors(k[:0], k[:0], k[:0], e, e, e + 0j, e + 0j, e + 0j)
    # every revolution's samples read once (a window of w revolutions shares them with its
    # neighbours: the reading was 4/5 of the time); the DFT bins and mean window by window
    # as before (the same dot products, so the same rounding as the analyzer's stream)
    v = read(tgrid.ravel())
    x1, x2, x05 = (np.full((m,) + tail, np.nan + 0j) for _ in range(3))
    for i in range(m):
        vi = v[i * N:(i + w) * N]
        x1[i] = gain * (e1 @ vi)
        x2[i] = gain * (e2 @ vi)
        if w % 2 == 0:
            x05[i] = gain * (e05 @ vi)
    mean = _window_means(v, N, w)
    # direct pk-pk: extremes of the raw samples between the window's first and last pulse
    # and of the signal at the pulses themselves, revolution by revolution, then per window
    ia = np.searchsorted(t, k[:n + 1])
    ends = _linear(k[:n + 1], t, s)
    hi = np.full((n,) + tail, -np.inf)
    lo = np.full((n,) + tail, np.inf)
    has = ia[1:] > ia[:-1]                          # revolutions with a raw sample
    if has.any():
        hi[has] = _seg_reduce(np.maximum, s, ia, has)
        lo[has] = _seg_reduce(np.minimum, s, ia, has)
    first, last = ends[:m], ends[w:w + m]
    whi = functools.reduce(np.maximum, [hi[r:r + m] for r in range(w)] + [first, last])
    wlo = functools.reduce(np.minimum, [lo[r:r + m] for r in range(w)] + [first, last])
    direct = whi - wlo
    t0, t1 = k[:m], k[w:w + m]
    return RevolutionVectors(t0, t1, 60.0 * w / (t1 - t0), direct, mean, x1, x2, x05)


def _angle_grid(t, keys, N: int):
    """``(pulses inside [t[0], t[-1]], revolutions n, instants (n, N))``: ``N`` instants per
    revolution at uniform shaft angle, t(revolution count) through the key pulses, cubic (a
    run-up or coast-down at constant acceleration is tracked; linear for < 4 pulses).
    """
    k = np.asarray(keys, dtype=float)
    k = k[(k >= t[0]) & (k <= t[-1])]
    n = max(len(k) - 1, 0)
    rev = (np.arange(n)[:, None] + (np.arange(N) / N)[None, :]).ravel()
    if len(k) >= 4:
        tgrid = uniform_spline(k, rev).reshape(n, N)
    else:
        tgrid = np.interp(rev, np.arange(len(k), dtype=float), k).reshape(n, N)
    return k, n, tgrid


def _window_means(v, N: int, w: int) -> np.ndarray:
    """Mean of every window of ``w`` revolutions of ``N`` samples of ``v`` (axis 0), one
    window per revolution -- one reduction over a sliding view, the same sums as the
    window-by-window ``mean`` it replaces (bit for bit, tested).
    """
    from numpy.lib.stride_tricks import sliding_window_view
    m = max(len(v) // N - w + 1, 0)
    if m == 0:
        return np.empty((0,) + v.shape[1:])
    return sliding_window_view(v, w * N, axis=0)[::N][:m].mean(axis=-1)


def revolution_means(t, signals, keys, samples_per_rev: int = 64, window_revs: int = 2):
    """``(t0, t1, rpm, [mean of each signal])`` per revolution: the ``t0``, ``t1``, ``rpm``
    and ``mean`` of :func:`revolution_vectors` (linear reading), equal to them bit for bit,
    without the order vectors and pk-pk (the centerline's only need: a tenth of the time).
    """
    t = np.asarray(t, dtype=float)
    w = int(window_revs)
    if w < 1:
        raise ValueError('window_revs must be >= 1')
    N = int(samples_per_rev)
    k, n, tgrid = _angle_grid(t, keys, N)
    m = max(n - w + 1, 0)
    tq = tgrid.ravel()
    means = [_window_means(np.interp(tq, t, np.asarray(s, dtype=float)), N, w)[:m]
             for s in signals]
    t0, t1 = k[:m], k[w:w + m]
    return t0, t1, 60.0 * w / (t1 - t0), means


def _seg_reduce(ufunc, s, ia, has) -> np.ndarray:
    """``ufunc.reduce`` of ``s[ia[j]:ia[j + 1]]`` for the revolutions j where ``has`` (at
    least one sample each), in one ``reduceat``.
    """
    starts = ia[:-1][has]
    # reduceat reduces from each start to the next start; the segments of `has` revolutions
    # end at ia[j + 1], so put each end in as a start too and keep every other result
    idx = np.empty(2 * starts.size, dtype=np.intp)
    idx[0::2] = starts
    idx[1::2] = ia[1:][has]
    if idx[-1] >= len(s):               # the final end is past the array: reduceat's limit
        idx = idx[:-1]
    return ufunc.reduceat(s, idx, axis=0)[0::2]


def uniform_spline(y, xq) -> np.ndarray:
    """The not-a-knot cubic spline through ``(i, y[i])``, i = 0 .. n-1 (unit-spaced nodes,
    n >= 4), evaluated at ``xq`` (beyond the ends: the end pieces continued) -- what
    ``scipy.interpolate.CubicSpline(np.arange(n), y)(xq)`` gives (to ~1e-15 relative, tested),
    in NumPy: the displays' only use of SciPy was this, and importing its interpolate
    package cost 0.5 CPU-s of a 2-s ``plot``.  ``y`` of shape (n,) or (n, m); the result has
    shape ``xq.shape + y.shape[1:]``.

    With unit spacing the second derivatives M obey ``M[i-1] + 4 M[i] + M[i+1] = 6 d[i]``
    (``d`` the second differences of ``y``); not-a-knot (M linear over the first two and the
    last two intervals) gives ``M[1] = d[1]``, ``M[n-2] = d[n-2]`` directly, and the interior
    is a [1, 4, 1] Toeplitz system, diagonal in the sine basis (eigenvalues
    4 + 2 cos(pi j/(m+1)) in (2, 6): well conditioned), solved with two FFT sine transforms.
    """
    y = np.asarray(y, dtype=float)
    xq = np.asarray(xq, dtype=float)
    n = len(y)
    if n < 4:
        raise ValueError('uniform_spline needs at least 4 nodes')
    d = y[2:] - 2.0 * y[1:-1] + y[:-2]              # d[i - 1] = second difference at node i
    M = np.empty_like(y)
    M[1], M[-2] = d[0], d[-1]
    m = n - 4                                       # unknown interior M[2] .. M[n-3]
    if m > 0:
        rhs = 6.0 * d[1:-1]
        rhs[0] -= M[1]
        rhs[-1] -= M[-2]
        lam = 4.0 + 2.0 * np.cos(np.pi * np.arange(1, m + 1) / (m + 1))
        lam = lam.reshape((m,) + (1,) * (y.ndim - 1))
        M[2:-2] = (2.0 / (m + 1)) * _dst1(_dst1(rhs) / lam)
    M[0] = 2.0 * M[1] - M[2]
    M[-1] = 2.0 * M[-2] - M[-3]
    # piece i in powers of t = x - i (Horner: half the time of the M-form at 1e5 points)
    c1 = (y[1:] - y[:-1]) - (2.0 * M[:-1] + M[1:]) / 6.0
    c2, c3 = 0.5 * M[:-1], (M[1:] - M[:-1]) / 6.0
    i = xq.astype(np.intp)              # truncation = floor once clipped to the pieces
    np.clip(i, 0, n - 2, out=i)
    t = xq - i
    if y.ndim > 1:
        t = t[..., None]
    return y[i] + t * (c1[i] + t * (c2[i] + t * c3[i]))


def _dst1(x) -> np.ndarray:
    """DST-I along axis 0, ``X[j] = sum_k x[k] sin(pi (j+1)(k+1)/(m+1))``, by one real FFT of
    the odd extension (length 2 (m+1)).
    """
    m = len(x)
    z = np.zeros((2 * (m + 1),) + x.shape[1:])
    z[1:m + 1] = x
    z[m + 2:] = -x[::-1]
    return -0.5 * np.fft.rfft(z, axis=0)[1:m + 1].imag


@functools.lru_cache(maxsize=16)
def _order_kernels(N: int, w: int):
    """(gain, e1, e2, e05) of the window DFT: ``w`` revolutions at ``N`` points each, periodic
    Hann taper for ``w >= 4`` (built once per (N, w)).
    """
    theta = 2.0 * np.pi * np.arange(w * N) / N           # shaft angle in the window [rad]
    taper = np.hanning(w * N + 1)[:-1] if w >= 4 else np.ones(w * N)     # periodic Hann
    gain = 2.0 / taper.sum()
    e1, e2, e05 = (taper * np.exp(-1j * o * theta) for o in (1.0, 2.0, 0.5))
    for e in (e1, e2, e05):
        e.flags.writeable = False
    return gain, e1, e2, e05


def _linear(tq, t, s) -> np.ndarray:
    """``s(t)`` read at ``tq`` (1-D) by linear interpolation, ``s`` of shape (len(t),) or
    (len(t), m); ``numpy.interp`` for the 1-D case, clamped at the ends like it.
    """
    if s.ndim == 1:
        return np.interp(tq, t, s)
    i = np.clip(np.searchsorted(t, tq) - 1, 0, t.size - 2)
    f = np.clip((tq - t[i]) / (t[i + 1] - t[i]), 0.0, 1.0)[:, None]
    return s[i] * (1.0 - f) + s[i + 1] * f


def _cubic4(tq, t, s) -> np.ndarray:
    """``s(t)`` read at ``tq`` (1-D) by 4-point Lagrange interpolation (the two samples
    either side; one-sided at the ends; ``t`` increasing, at least 4 samples, else linear);
    ``s`` of shape (len(t),) or (len(t), m).  Vectorised: a few microseconds where a spline
    would cost hundreds.
    """
    t = np.asarray(t, dtype=float)
    tq = np.asarray(tq, dtype=float)
    if t.size < 4:
        return _linear(tq, t, s)
    i0 = np.clip(np.searchsorted(t, tq) - 2, 0, t.size - 4)
    tn = t[i0[:, None] + np.arange(4)]                   # (q, 4) node times
    d = tq[:, None] - tn                                 # distance to each node
    out = 0.0
    for j in range(4):
        w = np.ones(tq.shape)
        for m in range(4):
            if m != j:
                w = w * d[:, m] / (tn[:, j] - tn[:, m])
        out = out + (w if s.ndim == 1 else w[:, None]) * s[i0 + j]
    return out


@dataclass
class SpeedBins:
    """Vector averages in speed bins: ``rpm`` (mean speed of the bin), ``vec`` (complex mean of
    the revolutions' vectors), ``count`` (revolutions), ``direct_pp`` (mean).
    """

    rpm: np.ndarray
    vec: np.ndarray
    count: np.ndarray
    direct_pp: np.ndarray


def bin_by_speed(rv: RevolutionVectors, width_rpm: float = 10.0, order: str = 'x1') -> SpeedBins:
    """Bode / polar data: the revolutions' ``order`` vectors averaged (as complex numbers) in
    speed bins ``width_rpm`` wide, in the order the speeds were first visited (a coast-down
    stays in time order, so run-up and coast-down of one log give separate curves only if
    passed separately).
    """
    vec = getattr(rv, order)
    ok = np.isfinite(vec) & np.isfinite(rv.rpm)
    if width_rpm <= 0:
        sel = np.flatnonzero(ok)
        return SpeedBins(rv.rpm[sel], vec[sel], np.ones(sel.size, int), rv.direct_pp[sel])
    idx = np.floor(np.where(ok, rv.rpm, 0.0) / width_rpm).astype(np.int64)
    rpm, out, cnt, dpp = [], [], [], []
    seen = []
    for b in idx[ok]:
        if b not in seen:
            seen.append(b)
    for b in seen:
        m = ok & (idx == b)
        rpm.append(rv.rpm[m].mean())
        out.append(vec[m].mean())
        cnt.append(int(m.sum()))
        dpp.append(rv.direct_pp[m].mean())
    return SpeedBins(np.array(rpm), np.array(out, dtype=complex), np.array(cnt, int),
                     np.array(dpp))


@dataclass
class SpectrumWindow:
    """One spectrum of a cascade/waterfall: window centre ``t`` [s], mean ``rpm``, ``freq_hz``
    (negative = reverse whirl for a full spectrum), ``amp`` 0-pk (radius for a full spectrum).
    """

    t: float
    rpm: float
    freq_hz: np.ndarray
    amp: np.ndarray


def _uniform(t, *signals):
    """Resample onto a uniform time grid of the same length (the rotor's step is uniform in shaft
    angle, not in time, while the speed changes).
    """
    t = np.asarray(t, dtype=float)
    tu = np.linspace(t[0], t[-1], t.size)
    return (tu,) + tuple(np.interp(tu, t, np.asarray(s, dtype=float)) for s in signals)


def spectrum_windows(t, keys, x, y=None, revs: int = 8, step_revs: int | None = None,
                     full: bool = False) -> list[SpectrumWindow]:
    """Spectra of consecutive windows of ``revs`` revolutions (key pulse to key pulse, every
    ``step_revs``, default ``revs``): half spectrum of ``x``, or the full spectrum of the orbit
    (``full=True``; needs ``y``).  Hann window; amplitudes are 0-pk lines (circle radii).
    """
    t = np.asarray(t, dtype=float)
    k = np.asarray(keys, dtype=float)
    k = k[(k >= t[0]) & (k <= t[-1])]
    step = int(step_revs or revs)
    out = []
    for i in range(0, len(k) - revs, step):
        a, b = k[i], k[i + revs]
        m = (t >= a) & (t < b)
        if m.sum() < 16:
            continue
        rpm = 60.0 * revs / (b - a)
        if full:
            tu, xu, yu = _uniform(t[m], x[m], y[m])
            fs = (tu.size - 1) / (tu[-1] - tu[0])
            sp = full_spectrum(xu, yu, fs)
        else:
            tu, xu = _uniform(t[m], x[m])
            fs = (tu.size - 1) / (tu[-1] - tu[0])
            sp = amplitude_spectrum(xu, fs)
        out.append(SpectrumWindow(0.5 * (a + b), rpm, sp.freq_hz, sp.amp))
    return out


def forward_reverse(x, y, keys, t, order: float = 1.0, revs: int | None = None):
    """(forward, reverse) 0-pk radius of the ``order`` whirl component of the orbit (x, y) over
    the last ``revs`` revolutions (default all), from the keyphasor-tracked order vectors of both
    probes: a vector pair X, Y gives forward |Y + iX|/2 and reverse |conj(Y) + i conj(X)|/2
    (z = y + i x forward).
    """
    t = np.asarray(t, dtype=float)
    k = np.asarray(keys, dtype=float)
    k = k[(k >= t[0]) & (k <= t[-1])]
    if revs:
        k = k[-(int(revs) + 1):]
    if len(k) < 3:
        raise ValueError('need at least two revolutions between key pulses')
    name = {1.0: 'x1', 2.0: 'x2', 0.5: 'x05'}[float(order)]
    vx = np.nanmean(getattr(revolution_vectors(t, x, k), name))
    vy = np.nanmean(getattr(revolution_vectors(t, y, k), name))
    # x = Re(vx e^{i theta}), so z = y + i x = (vy + i vx)/2 e^{i theta}
    #                                       + (conj vy + i conj vx)/2 e^{-i theta}
    return abs(vy + 1j * vx) / 2.0, abs(np.conj(vy) + 1j * np.conj(vx)) / 2.0


def gap_to_position(vx, vy, v_centred, sensitivity: float,
                    angles_deg=DEFAULT_PROBE_ANGLES_DEG):
    """Shaft-centre position (x, y) [m, model coordinates] from the X/Y probe outputs [V].

    API 670 probe: output ``V = -S gap``; the shaft moving toward a probe by ``d`` shrinks the gap,
    so ``d = (V - V_centred)/S`` with ``V_centred`` the output with the journal centred; the two
    probe directions ``u = (sin a, -cos a)`` then give x, y.
    """
    dx = (np.asarray(vx, dtype=float) - v_centred) / sensitivity
    dy = (np.asarray(vy, dtype=float) - v_centred) / sensitivity
    a, b = (math.radians(v) for v in angles_deg)
    ax, ay, bx, by = math.sin(a), -math.cos(a), math.sin(b), -math.cos(b)
    det = ax * by - ay * bx
    return (dx * by - dy * ay) / det, (ax * dy - bx * dx) / det


@dataclass
class Centerline:
    """Average shaft position per revolution: ``t`` [s], ``rpm``, ``x``, ``y`` [m] (y down),
    ``eccentricity`` (|e|/c, NaN without c), ``attitude_deg`` (angle of the position from the
    load direction +y, toward the direction of rotation).
    """

    t: np.ndarray
    rpm: np.ndarray
    x: np.ndarray
    y: np.ndarray
    eccentricity: np.ndarray
    attitude_deg: np.ndarray


def centerline(t, x, y, keys, clearance: float | None = None) -> Centerline:
    """Shaft centerline: the DC (revolution-average) position of the journal, per revolution."""
    t0, t1, rpm, (mx, my) = revolution_means(t, (x, y), keys)
    e = np.hypot(mx, my) / clearance if clearance else np.full(len(mx), np.nan)
    # rotation goes from +y toward +x: attitude measured from +y (load) toward +x
    att = np.degrees(np.arctan2(mx, my))
    return Centerline(0.5 * (t0 + t1), rpm, mx, my, e, att)


@dataclass
class OrbitWindow:
    """Samples of the last revolutions: ``t`` [s], ``x``, ``y`` [m], ``x1``, ``y1`` the 1X
    filtered orbit (from the window's average 1X vectors), ``keys`` key-pulse instants in the
    window and ``kx``, ``ky`` the position at them (the keyphasor dot).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    x1: np.ndarray
    y1: np.ndarray
    keys: np.ndarray
    kx: np.ndarray
    ky: np.ndarray


def orbit_window(t, x, y, keys, revs: int = 2) -> OrbitWindow:
    """The last ``revs`` complete revolutions of an orbit with keyphasor marks and 1X filter."""
    t = np.asarray(t, dtype=float)
    k = np.asarray(keys, dtype=float)
    k = k[(k >= t[0]) & (k <= t[-1])]
    if len(k) < 2:
        raise ValueError('need at least two key pulses for an orbit')
    k = k[-(int(revs) + 1):]
    m = (t >= k[0]) & (t <= k[-1])
    tw = t[m]
    w = 2 if len(k) > 2 else 1
    vx = np.mean(revolution_vectors(t, x, k, window_revs=w).x1)
    vy = np.mean(revolution_vectors(t, y, k, window_revs=w).x1)
    theta = 2.0 * np.pi * np.interp(tw, k, np.arange(len(k), dtype=float))
    ex = np.exp(1j * theta)
    return OrbitWindow(tw, np.asarray(x)[m], np.asarray(y)[m], (vx * ex).real, (vy * ex).real,
                       k, np.interp(k, t, x), np.interp(k, t, y))


def _shaft_turns(t, keys) -> np.ndarray:
    """Revolutions since the first key pulse at the instants ``t`` [s]: the inverse of the
    pulse-time interpolation of :func:`revolution_vectors` (the instant as a cubic spline of the
    revolution count from 4 pulses, else linear), so a vector subtracted with this angle is
    exactly the vector that function measures; continued linearly beyond the first and the
    last pulse.
    """
    k = np.asarray(keys, dtype=float)
    n = np.arange(len(k), dtype=float)
    t = np.asarray(t, dtype=float)
    if len(k) >= 4:
        ng = np.linspace(0.0, n[-1], 256 * (len(k) - 1) + 1)     # 256 nodes per revolution
        out = np.interp(t, uniform_spline(k, ng), ng)
    else:
        out = np.interp(t, k, n)
    lo, hi = t < k[0], t > k[-1]
    out[lo] = (t[lo] - k[0]) / (k[1] - k[0])
    out[hi] = n[-1] + (t[hi] - k[-1]) / (k[-1] - k[-2])
    return out


def slow_roll_vectors(rec: ShaftRecord, lo_rpm: float, hi_rpm: float,
                      filter_revs: int = 2) -> dict:
    """The slow-roll 1X vectors: station -> (Vx, Vy), the complex 1X vectors (0-pk, ``A
    exp(-i phi)`` as :func:`revolution_vectors`) of the station's x and y motion [m], averaged
    over the revolutions whose speed lies in ``[lo_rpm, hi_rpm]``.

    At slow roll the dynamic response is negligible, so what remains at 1X is what does not
    come from the rotor's dynamics: shaft bow, probe-track runout, a bent probe target
    (Bently & Hatch, *Fundamentals of Rotating Machinery Diagnostics*, 2002, ch. 6).  Raises
    ``ValueError`` when no complete revolution lies in the range.
    """
    if not (math.isfinite(lo_rpm) and math.isfinite(hi_rpm) and 0.0 <= lo_rpm < hi_rpm):
        raise ValueError(f'slow-roll range {lo_rpm:g}:{hi_rpm:g} rpm: need 0 <= LO < HI')
    out = {}
    for name, (x, y) in rec.stations.items():
        vec = []
        for s in (x, y):
            rv = revolution_vectors(rec.t, s, rec.keyphasor, window_revs=filter_revs)
            sel = (rv.rpm >= lo_rpm) & (rv.rpm <= hi_rpm) & np.isfinite(rv.x1)
            if not sel.any():
                have = rv.rpm[np.isfinite(rv.rpm)]
                span = f'{have.min():.0f}-{have.max():.0f} rpm' if have.size else 'none'
                raise ValueError(f'no complete revolution between {lo_rpm:g} and {hi_rpm:g} rpm '
                                 f'for the slow-roll vector (the record has {span})')
            vec.append(complex(np.mean(rv.x1[sel])))
        out[name] = tuple(vec)
    return out


def slow_roll_compensate(rec: ShaftRecord, lo_rpm: float, hi_rpm: float,
                         filter_revs: int = 2) -> tuple[ShaftRecord, dict]:
    """A copy of ``rec`` whose station motions have the slow-roll 1X vector
    (:func:`slow_roll_vectors`) subtracted, sample by sample: ``x - Re(Vx exp(i theta(t)))``,
    theta the keyphasor angle.  Every 1X vector computed from the result is then the raw one
    minus the slow-roll vector (what a monitor's slow-roll compensation does to Bode, polar
    and trend plots), and the compensated waveform and orbit are what the dynamics alone
    produce.  The DC position (gap) is unchanged.  Returns ``(record, vectors)``.
    """
    vecs = slow_roll_vectors(rec, lo_rpm, hi_rpm, filter_revs)
    e = np.exp(2j * np.pi * _shaft_turns(rec.t, rec.keyphasor))
    st = {name: (np.asarray(x, dtype=float) - (vecs[name][0] * e).real,
                 np.asarray(y, dtype=float) - (vecs[name][1] * e).real)
          for name, (x, y) in rec.stations.items()}
    out = ShaftRecord(rec.t, st, rec.keyphasor, angle=rec.angle, speed_rpm=rec.speed_rpm,
                      clearance=rec.clearance, gap=rec.gap, probe_angles_deg=rec.probe_angles_deg,
                      sensitivity=rec.sensitivity,
                      source=f'{rec.source} (slow-roll compensated {lo_rpm:g}-{hi_rpm:g} rpm)')
    return out, vecs
