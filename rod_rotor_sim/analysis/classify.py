"""Motion classification of a settled rotor response.

Three independent pieces of evidence are combined (docs/ANALYSIS.md, "Classification"):

1. **Poincaré return test** (once-per-revolution points): the response is period-n if every
   point returns to within ``tol`` of itself after n revolutions, n = 1 .. ``max_period``;
   ``tol = rel_tol * orbit size`` so the test is independent of units and amplitude.  The n
   cluster centres are returned as the period-n points.  If the returns pass but a cluster is
   wider than ``tol`` (the points drift: a transient that has not settled) the result is still
   period-n, with ``details['settling'] = True`` and confidence 0.55.  When no period passes,
   the return distance of the best n is compared between the record's two halves: a stationary
   (quasi-periodic or chaotic) set gives the same distance in both (measured ratio 0.92 .. 1.0),
   a whirl still growing or converging onto a limit cycle does not (0.03 .. 0.1 while the
   paper rotor's whip builds up at wbar 1.6): outside ``STATIONARY_RATIO`` the label stands with
   ``details['settling'] = True`` and confidence 0.55.
2. **Spectrum** of a continuous signal (optional ``x``): period-n has lines only at k/n orders;
   quasi-periodic motion has discrete lines of which at least one is incommensurate with the
   running speed (not k/n for n <= ``max_period``); chaos has a continuous spectrum
   (low fraction of the power in discrete lines).
3. **0-1 test** (:mod:`.chaos`) on the Poincaré coordinates: K ~ 0 regular, K ~ 1 chaotic; it
   needs no tolerance and decides quasi-periodic vs chaotic when the return test fails.

``contact=True`` (the caller saw journal-wall contact, e.g. ``ContactEvent`` or eps >= the wall
clearance) makes the motion ``'rub'``; the underlying regime stays in ``details['underlying']``
and ``period``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from . import chaos

MOTIONS_NONPERIODIC = ('quasi-periodic', 'chaotic', 'rub')
ZERO_ONE_DECISIVE_POINTS = 100   # Poincaré points from which a decisive K (<= 0.2, >= 0.8) decides
#: second-half / first-half return distance outside this range: the non-periodic set is not
#: stationary (a transient), see the module docstring
STATIONARY_RATIO = (0.4, 2.5)


def return_trend(pts: np.ndarray, d: np.ndarray) -> tuple[int, float]:
    """(n, ratio): the best return period n of the record (``d`` = its
    :func:`return_distances`) and the ratio of its return distance over the second half to that
    over the first half (nan if a half is too short).
    """
    n = int(np.argmin(d)) + 1
    half = pts.shape[0] // 2
    if half < 2 * n + 1:
        return n, float('nan')
    d1 = _return_distance(pts[:half], n)
    d2 = _return_distance(pts[half:], n)
    return n, float(d2 / d1) if d1 > 0 else float('nan')


@dataclass
class Classification:
    """Result of :func:`classify_motion`.

    ``motion``: ``'period-n'``, ``'quasi-periodic'``, ``'chaotic'`` or ``'rub'``;
    ``period``: n for period-n (and rub on a period-n orbit), else 0;
    ``confidence``: 0.5 (undecided) .. 1 (all evidence agrees);
    ``dominant_order``: order (multiple of running speed) of the largest non-DC spectral line,
    None without a continuous signal; ``points``: the n Poincaré cluster centres (n, d) for
    period-n, else None; ``details``: the evidence (tolerance, return distances, K, line
    fraction, incommensurate lines ...).
    """

    motion: str
    period: int
    confidence: float
    dominant_order: float | None
    details: dict = field(default_factory=dict)
    points: np.ndarray | None = None


def _points(poincare_xy) -> np.ndarray:
    p = np.asarray(poincare_xy, dtype=float)
    if p.ndim == 1:
        p = p[:, None]
    return p.reshape(p.shape[0], -1)


def return_distances(pts: np.ndarray, max_period: int) -> np.ndarray:
    """d[n-1] = max_j |p[j+n] - p[j]| for n = 1..max_period (inf where too few points)."""
    d = np.full(max_period, np.inf)
    m = pts.shape[0]
    top = min(max_period, (m - 1) // 2)          # at least two full returns
    if top < 1:
        return d
    # every period at once: the pairs (j, j + n) of all n in one gather, the largest
    # distance per period by reduceat (the same elementwise arithmetic as one period alone)
    j, jn, starts = _return_pairs(m, top)
    dist = np.sqrt(((pts[jn] - pts[j]) ** 2).sum(axis=1))
    d[:top] = np.maximum.reduceat(dist, starts)
    return d


@lru_cache(maxsize=64)
def _return_pairs(m: int, top: int) -> tuple:
    """(j, j + n, where each n's pairs start) of :func:`return_distances`, n = 1..top, for m
    points (read-only; cached: the analyzer's records have a few lengths).
    """
    lens = m - np.arange(1, top + 1)
    starts = np.cumsum(lens) - lens
    j = np.arange(lens.sum()) - np.repeat(starts, lens)
    jn = j + np.repeat(np.arange(1, top + 1), lens)
    for a in (j, jn, starts):
        a.setflags(write=False)
    return j, jn, starts


def _return_distance(pts: np.ndarray, n: int) -> float:
    """max_j |p[j+n] - p[j]| (:func:`return_distances` of period n alone)."""
    if pts.shape[0] < 2 * n + 1:
        return np.inf
    return np.sqrt(((pts[n:] - pts[:-n]) ** 2).sum(axis=1)).max()


@lru_cache(maxsize=16)
def _hann(n: int) -> np.ndarray:
    """``np.hanning(n)``, read-only (the analyzer's records have a few lengths)."""
    w = np.hanning(n)
    w.setflags(write=False)
    return w


# ---------------------------------------------------------------------------- the 0-1 test
# chaos.zero_one_test in one compiled function (its numpy form was two thirds of a
# quasi-periodic record's classification) that does the same floating-point operations in
# the same order -- numpy's pairwise summation of every sum and mean included -- so K is equal
# bit for bit (test_classify_fast).  numpy sums up to 128 terms with 8 accumulators and splits
# longer ones recursively: the compiled code does the former, longer records (and any record
# giving a NaN) take chaos.zero_one_test.  Compiled (or loaded from numba's cache) at the first
# call; module-level plain functions, so that numba caches them (a closure it would not).
_PAIRWISE_BLOCK = 128
_k01_kernel = None
_psum_nb = None


def _psum_py(a, n):
    """The pairwise sum numpy does of ``a[0:n]``, n <= 128 (compiled by :func:`_k01_compiled`)."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[i]
        return res
    r0, r1, r2, r3, r4, r5, r6, r7 = a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]
    i = 8
    while i < n - (n % 8):
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[i]
        i += 1
    return res


def _k01_py(phi, cos_arg, sin_arg, osc_num, osc_den, lc, n_cut, w):
    """K of chaos.zero_one_test (phi not constant), NaN where it would take np.median's NaN
    path; ``w`` scratch (4 n + n_c (n_cut + 3) floats).  Compiled by :func:`_k01_compiled`.
    """
    psum = _psum_nb
    n_c, n = cos_arg.shape
    x = w[:n]
    p = w[n:2 * n]
    q = w[2 * n:3 * n]
    t = w[3 * n:4 * n]
    kc = w[4 * n:4 * n + n_c]
    row = w[4 * n + n_c:4 * n + n_c + n_cut]
    # phi = (phi - phi.mean()) / phi.std()
    mean = psum(phi, n) / n
    for j in range(n):
        d0 = phi[j] - mean
        t[j] = d0 * d0
    std = math.sqrt(psum(t, n) / n)
    for j in range(n):
        x[j] = (phi[j] - mean) / std
    m2 = psum(x, n) / n
    mean2 = m2 ** 2
    for k in range(n_cut):
        row[k] = lc[k] * lc[k]
    lc2 = psum(row, n_cut)
    for c in range(n_c):
        sp = 0.0
        sq = 0.0
        for j in range(n):              # np.cumsum(phi * cos_arg), sequential
            a = x[j] * cos_arg[c, j]
            b = x[j] * sin_arg[c, j]
            if j == 0:
                sp = a
                sq = b
            else:
                sp = sp + a
                sq = sq + b
            p[j] = sp
            q[j] = sq
        for k in range(n_cut):          # the mean square displacement of lag k + 1
            lag = k + 1
            nw = n - lag
            for i in range(nw):
                dp = p[i + lag] - p[i]
                dq = q[i + lag] - q[i]
                t[i] = dp * dp + dq * dq
            row[k] = psum(t, nw) / nw - mean2 * osc_num[c, k] / osc_den[c, 0]
        dmean = psum(row, n_cut) / n_cut
        for k in range(n_cut):
            row[k] = row[k] - dmean
        for k in range(n_cut):
            t[k] = row[k] * row[k]
        dc2 = psum(t, n_cut)
        for k in range(n_cut):
            t[k] = row[k] * lc[k]
        num = psum(t, n_cut)
        denom = math.sqrt(lc2 * dc2)
        kc[c] = num / denom if denom > 0 else 0.0
        if kc[c] != kc[c]:
            return math.nan
    s = np.sort(kc)
    h = n_c // 2
    return s[h] if n_c % 2 else (s[h - 1] + s[h]) / 2.0


def _k01_compiled():
    """The compiled 0-1 test (compiled, or loaded from numba's cache, once per process)."""
    global _k01_kernel, _psum_nb
    if _k01_kernel is None:
        from rod_rotor_sim._jit import njit_cached
        _psum_nb = njit_cached()(_psum_py)
        _k01_kernel = njit_cached()(_k01_py)
    return _k01_kernel


def warm_up() -> None:
    """Compile (or load from numba's cache) the compiled 0-1 test now, not at an analyzer's
    first classification (``rod-rotor-sim warmup``; a cold compile is a few CPU seconds).
    """
    zero_one_k(np.sin(np.arange(32.0)))


def zero_one_k(phi) -> float:
    """:func:`.chaos.zero_one_test` ``(phi)`` with the default frequencies, equal bit for bit
    (see the section comment); dimensionless K.
    """
    phi = np.ascontiguousarray(phi, dtype=float).ravel()
    n = phi.size
    if n < 20 or n > _PAIRWISE_BLOCK:
        return chaos.zero_one_test(phi)
    if np.ptp(phi) <= 1e-12 * max(1.0, np.abs(phi).max()):
        return 0.0
    _c, cos_arg, sin_arg, osc_num, osc_den = chaos._tables(
        n, 100, chaos.DEFAULT_SEED, (np.pi / 5, 4 * np.pi / 5))
    n_cut, lc = _k01_lags(n)
    k = _k01_compiled()(phi, cos_arg, sin_arg, osc_num, osc_den, lc, n_cut,
                        np.empty(4 * n + cos_arg.shape[0] + n_cut))
    return chaos.zero_one_test(phi) if math.isnan(k) else float(k)


def _clip01(v: float) -> float:
    """``float(np.clip(v, 0, 1))`` of a float (NaN stays NaN), without numpy's per-call cost."""
    v = float(v)
    return v if math.isnan(v) else (0.0 if v < 0.0 else (1.0 if v > 1.0 else v))


def _median_small(vals: list) -> float:
    """``float(np.median(vals))`` of one or two floats (the 0-1 test's K per coordinate), else
    np.median itself.
    """
    if len(vals) == 1:
        return float(vals[0])
    if len(vals) == 2:
        a, b = float(vals[0]), float(vals[1])
        return math.nan if math.isnan(a) or math.isnan(b) else (a + b) / 2.0
    return float(np.median(vals))


@lru_cache(maxsize=16)
def _k01_lags(n: int) -> tuple:
    """(n_cut, the lags 1..n_cut less their mean) of :func:`zero_one_k` for n points; not to
    be written to (left writeable: the compiled kernel's signature has a writeable array).
    """
    n_cut = max(n // 10, 3)
    lags = np.arange(1, n_cut + 1)
    return n_cut, lags - lags.mean()


def _refined_order(power: np.ndarray, k: int, orders: np.ndarray) -> float:
    """Line position by a parabola through the log power of the peak bin and its neighbours
    (accurate to a few hundredths of a bin for a Hann window).
    """
    if 0 < k < power.size - 1 and power[k - 1] > 0 and power[k + 1] > 0:
        a, b, c = np.log(power[k - 1]), np.log(power[k]), np.log(power[k + 1])
        den = a - 2 * b + c
        delta = 0.5 * (a - c) / den if den < 0 else 0.0
        delta = min(max(delta, -0.5), 0.5)          # (np.clip's result, a tenth of its cost)
        return float(orders[k] + delta * (orders[1] - orders[0]))
    return float(orders[k])


@lru_cache(maxsize=64)
def _rationals(max_period: int, top: float) -> np.ndarray:
    """Sorted distinct k/m, m = 1..max_period, k = 0..int(top m) + 1 (read-only; cached: the
    grid depends only on the record's sampling, and building it per call cost ~7 ms).  IEEE
    division is correctly rounded, so k/m equals float(Fraction(k, m)).
    """
    out = np.unique(np.concatenate([np.arange(0, int(top * m) + 2) / m
                                    for m in range(1, max_period + 1)]))
    out.setflags(write=False)
    return out


@lru_cache(maxsize=64)
def _order_axis(n: int, fs: float, running_hz: float) -> tuple:
    """(orders of the rfft bins of n samples at ``fs`` [Hz], running speed ``running_hz``
    [Hz]; the synchronous band, +-2 bins around every integer order, as an array and as a
    tuple of bools) of :func:`spectral_evidence`, read-only (cached: a steady speed classifies
    one record length again and again).
    """
    orders = np.fft.rfftfreq(n, 1.0 / fs) / running_hz
    res = orders[1] if n > 1 else 1.0
    sync = np.abs(orders - np.round(orders)) <= 2.5 * res
    for a in (orders, sync):
        a.setflags(write=False)
    return orders, sync, tuple(sync.tolist())


def spectral_evidence(x, fs: float, running_hz: float, max_period: int = 8,
                      n_lines: int = 12) -> dict:
    """Line structure of the spectrum of ``x`` (any unit).

    Returns the dominant order, ``line_fraction`` (share of the non-DC power in the
    ``n_lines`` strongest discrete lines), ``async_line_fraction`` (the same share after the
    synchronous lines at integer orders are removed -- chaos is broadband there, quasi-periodic
    motion is not, while the 1X forced response dominates both), and the strong lines that are
    not k/n orders for n <= ``max_period`` (``incommensurate``), judged against the record's
    order resolution with interpolated line positions.
    """
    x = np.asarray(x, dtype=float)
    x = x - x.mean()
    n = x.size
    w = _hann(n)
    power = np.abs(np.fft.rfft(x * w)) ** 2
    orders, sync, sync_bins = _order_axis(n, fs, running_hz)
    res = orders[1] if n > 1 else 1.0                # order resolution of the record
    power[:3] = 0.0                                 # DC and its window leakage
    total = power.sum()
    empty = {'dominant_order': None, 'line_fraction': 1.0, 'async_line_fraction': 1.0,
             'incommensurate': [], 'lines': [], 'order_resolution': float(res)}
    if total <= 0.0:
        return empty
    # local maxima, strongest first; a Hann line occupies +-2 bins
    interior = np.nonzero((power[1:-1] >= power[:-2]) & (power[1:-1] > power[2:]))[0] + 1
    peaks = interior[np.argsort(power[interior])[::-1]]
    if peaks.size == 0:
        return empty

    # (the loop on Python numbers: numpy scalars cost ~1 us per element read)
    peak_bins, peak_power = peaks.tolist(), power[peaks].tolist()
    weakest = float(1e-8 * power[peaks[0]])
    size = power.size

    def pick(mask_out):
        taken = np.zeros(size, dtype=bool)
        taken_bins = bytearray(size)
        chosen = []
        for k, pk in zip(peak_bins, peak_power):
            if len(chosen) >= n_lines or pk < weakest:
                break
            if taken_bins[k] or (mask_out is not None and mask_out[k]):
                continue
            lo, hi = max(k - 2, 0), min(k + 3, size)
            taken[lo:hi] = True
            taken_bins[lo:hi] = b'\x01' * (hi - lo)
            chosen.append(k)
        return chosen, taken

    lines, taken = pick(None)
    line_fraction = float(power[taken].sum() / total)
    rest = power[~sync].sum()
    if rest > 1e-6 * total:
        _, taken_a = pick(sync_bins)
        async_fraction = float(power[taken_a & ~sync].sum() / rest)
    else:
        async_fraction = 1.0
    amp = np.sqrt(power)
    strong = [k for k in lines if amp[k] >= 0.05 * amp[lines[0]]]
    rationals = _rationals(max_period, float(orders[-1]))
    line_orders = [_refined_order(power, k, orders) for k in strong]
    incommensurate = [o for o in line_orders if np.abs(rationals - o).min() > 0.3 * res]
    return {'dominant_order': line_orders[0], 'line_fraction': line_fraction,
            'async_line_fraction': async_fraction, 'incommensurate': incommensurate,
            'lines': [(o, float(amp[k] / amp[lines[0]])) for o, k in zip(line_orders, strong)],
            'order_resolution': float(res)}


def classify_motion(poincare_xy, x=None, fs: float | None = None,
                    running_hz: float | None = None, contact: bool = False, *,
                    orbit_size: float | None = None, rel_tol: float = 0.01,
                    max_period: int = 8) -> Classification:
    """Classify a settled response.

    Parameters
    ----------
    poincare_xy : (m,) or (m, d) array
        Once-per-revolution points (e.g. x, y of one station, m or dimensionless), oldest first.
    x : (n,) array, optional
        A continuous signal of the same response (same unit), sampled at ``fs`` [Hz] while the
        shaft runs at ``running_hz`` [Hz]; enables the spectral evidence and the orbit size.
    contact : bool
        The caller observed journal-bearing wall contact during the record.
    orbit_size : float, optional
        Length scale for the tolerance (signal unit); default: peak-to-peak of ``x`` or, without
        ``x``, of the Poincaré points (floored at 1e-6 of their magnitude).
    rel_tol : float
        Return tolerance relative to the orbit size (default 1 %).
    max_period : int
        Largest period n tested (>= 8 recommended; needs m >= 2 n + 1 points).
    """
    pts = _points(poincare_xy)
    m = pts.shape[0]
    if m < 3:
        raise ValueError('need at least 3 Poincaré points')
    spec = None
    if x is not None and fs and running_hz:
        spec = spectral_evidence(x, fs, running_hz, max_period)
    if orbit_size is None:
        if x is not None:
            orbit_size = float(np.ptp(np.asarray(x, dtype=float)))
        orbit_size = max(orbit_size or 0.0, float(np.ptp(pts, axis=0).max()))
    floor = 1e-6 * max(float(np.abs(pts).max()), 1e-300)
    tol = max(rel_tol * orbit_size, floor)
    d = return_distances(pts, max_period)
    details = {'tol': tol, 'orbit_size': orbit_size, 'return_distance': d.tolist(),
               'n_points': m}
    if spec is not None:
        details.update({k: spec[k] for k in ('line_fraction', 'async_line_fraction',
                                             'incommensurate', 'lines')})
    dominant = spec['dominant_order'] if spec else None

    periodic = np.nonzero(d <= tol)[0]
    if periodic.size:
        n = int(periodic[0] + 1)
        start = m - n * ((m // n))                   # align to the last complete cycles
        centres = np.stack([pts[start + j::n].mean(axis=0) for j in range(n)])
        sep = np.inf
        if n > 1:
            diff = centres[:, None, :] - centres[None, :, :]
            dist = np.sqrt((diff ** 2).sum(-1))
            sep = float(dist[~np.eye(n, dtype=bool)].min())
        # cluster spread: every point of a cluster within tol of its centre.  Consecutive
        # returns can pass while the points still drift (a slowly settling transient).
        spread = max(float(np.sqrt(((pts[start + j::n] - centres[j]) ** 2).sum(-1)).max())
                     for j in range(n))
        settling = spread > tol
        details.update({'points': centres.tolist(), 'cluster_separation': sep,
                        'cluster_spread': spread, 'settling': settling})
        # margin of the return test: 1 when the points return exactly, 0 at the tolerance
        margin = 1.0 - max(d[n - 1], min(spread, tol)) / tol
        conf = 0.75 + 0.25 * margin if not settling else 0.55
        if spec is not None:
            # spectral agreement: no strong line off the k/n grid
            harmonic = all(abs(o * n - round(o * n)) <= 0.5 * spec['order_resolution'] * n
                           for o, _ in spec['lines'])
            conf = conf if harmonic else 0.5 + 0.5 * (conf - 0.5)
            details['spectrum_harmonic'] = harmonic
        motion = f'period-{n}'
        out = Classification(motion, n, float(np.clip(conf, 0.5, 1.0)), dominant, details,
                             centres)
    else:
        k_vals = [zero_one_k(pts[:, j]) for j in range(pts.shape[1])
                  if m >= 20 and np.ptp(pts[:, j]) > 0]
        k01 = _median_small(k_vals) if k_vals else None
        details['zero_one_K'] = k01
        votes = []                                    # each in [0, 1]: 1 = chaotic
        if k01 is not None:
            votes.append(_clip01(k01))
        if spec is not None:
            # discrete asynchronous spectrum -> 0, continuous -> 1
            lf = spec['async_line_fraction']
            votes.append(_clip01((0.9 - lf) / 0.4))
        score = float(np.mean(votes)) if votes else 0.5
        # The 0-1 test decides on its own when it is decisive on enough points: the
        # asynchronous line fraction depends on the record length (a 100-revolution record of
        # the chaotic Duffing attractor puts 96 % of its asynchronous power into 12 "lines",
        # 400 revolutions 83 %), and averaging it in labelled that attractor quasi-periodic
        # with K = 0.95.  Quasi-periodic sequences give K < 0.2 from 100 points on (K is
        # unreliable below that, so short records keep the average).
        if k01 is not None and m >= ZERO_ONE_DECISIVE_POINTS and (k01 >= 0.8 or k01 <= 0.2):
            score = _clip01(k01)
            details['zero_one_decisive'] = True
        details['chaos_score'] = score
        motion = 'chaotic' if score > 0.5 else 'quasi-periodic'
        conf = 0.5 + abs(score - 0.5)
        if motion == 'quasi-periodic' and spec is not None and not spec['incommensurate']:
            conf = 0.5 + 0.5 * (conf - 0.5)           # no incommensurate line: weaker evidence
        n_best, ratio = return_trend(pts, d)
        lo, hi = STATIONARY_RATIO
        settling = bool(ratio < lo or ratio > hi)      # nan (short record): not judged
        details.update({'return_trend': ratio, 'return_trend_period': n_best,
                        'settling': settling})
        if settling:
            conf = min(conf, 0.55)
        out = Classification(motion, 0, float(conf), dominant, details, None)
    if contact:
        out.details['underlying'] = out.motion
        out.motion = 'rub'
    return out
