"""Figures and CSV tables of the standard displays (``rod-rotor-sim plot``).

The numbers come from :mod:`.displays`; this module only lays them out (matplotlib, Agg) and
writes the table behind each figure.  Every amplitude column names its unit and convention
(``um pk-pk``, ``mil 0-pk`` ...), phase columns are lag behind the keyphasor [deg].
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import displays as D

KINDS = ('bode', 'polar', 'cascade', 'waterfall', 'full-spectrum', 'centerline', 'orbit', 'trend')
BEARING_STATIONS = ('bearing_a', 'bearing_b')
#: the displays computed per revolution, which a long recording gives segment by segment
STREAMED_KINDS = ('trend', 'bode', 'polar')


class DisplayError(ValueError):
    """The record cannot give this display (one line for the user)."""


@dataclass
class Options:
    """``unit`` um|mil, ``amp`` pp|0-pk, ``revs`` window length for spectra/orbit [rev],
    ``rpm_bin`` Bode/polar speed bin [rpm] (0: every revolution), ``max_order`` spectra x-range,
    ``filter_revs`` revolutions of the 1X/2X/0.5X tracking filter (>= 4: Hann-tapered).
    """

    unit: str = 'um'
    amp: str = 'pp'
    revs: int | None = None
    rpm_bin: float = 10.0
    max_order: float = 4.0
    filter_revs: int = 2


def _probes(rec: D.ShaftRecord, station: str):
    """(label, signal) of the X and Y probes at ``station`` (virtual probes on the disks)."""
    (nx, ny), (x, y) = _probe_labels(rec, station), rec.stations[station]
    ax, ay = rec.probe_angles_deg
    return [(nx, D.probe_signal(x, y, ax)), (ny, D.probe_signal(x, y, ay))]


def _probe_labels(rec: D.ShaftRecord, station: str):
    """The X and Y probes' labels at ``station`` (DisplayError if the record has none)."""
    if station not in rec.stations:
        raise DisplayError(f'no station {station!r} in {rec.source} '
                           f'(have {", ".join(rec.stations)})')
    ax, ay = rec.probe_angles_deg
    return f'X ({ax:+g}°)', f'Y ({ay:+g}°)'


def _write_csv(path: Path, header: list[str], cols, comments: list[str]) -> Path:
    table = np.column_stack([np.asarray(c, dtype=float) for c in cols]) if len(cols[0]) else \
        np.zeros((0, len(header)))
    with open(path, 'w') as fh:
        for c in comments:
            fh.write(f'# {c}\n')
        np.savetxt(fh, table, delimiter=',', header=','.join(header), comments='', fmt='%.9g')
    return path


def _fig(title, rec, **kw):
    """A Figure on an Agg canvas: matplotlib.figure, not pyplot (0.3 CPU-s less to import,
    no global figure registry to close).  A caller's preload of these imports is joined
    first (:func:`rod_rotor_sim._threads.drawing_ready`): the display's data are computed
    before its figure, so the reading overlaps the imports.
    """
    from .._threads import drawing_ready
    drawing_ready()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(**kw)
    FigureCanvasAgg(fig)
    fig.suptitle(f'{title} — {Path(rec.source.split(" ")[0]).name}', fontsize=10)
    return fig


#: fixed margins per display (fractions of the figure) instead of tight_layout, which
#: measured every tick label's extent (0.33 CPU-s of the trend's 1 s of drawing); chosen
#: for the labels these displays have (checked on the PNGs)
MARGINS = {
    'bode': dict(left=0.1, right=0.97, bottom=0.08, top=0.92, hspace=0.12),
    'polar': dict(left=0.08, right=0.92, bottom=0.06, top=0.86),
    'cascade': dict(left=0.1, right=0.97, bottom=0.09, top=0.9),
    'waterfall': dict(left=0.1, right=0.97, bottom=0.09, top=0.9),
    'full-spectrum': dict(left=0.1, right=0.97, bottom=0.12, top=0.86),
    'centerline': dict(left=0.14, right=0.98, bottom=0.08, top=0.9),
    'orbit': dict(left=0.07, right=0.98, bottom=0.1, top=0.9, wspace=0.25, hspace=0.2),
    'trend': dict(left=0.09, right=0.98, bottom=0.07, top=0.94, hspace=0.12),
}


def render(rec: D.ShaftRecord, kind: str, station: str, out_dir, csv: bool = False,
           opt: Options | None = None) -> list[Path]:
    """Draw display ``kind`` of ``station`` into ``out_dir`` (PNG, plus CSV if ``csv``); return
    the files written.
    """
    opt = opt or Options()
    if kind not in KINDS:
        raise DisplayError(f'unknown display {kind!r} (one of {", ".join(KINDS)})')
    streamed = hasattr(rec, 'segments')     # a long recording read segment by segment
    if streamed and kind not in STREAMED_KINDS:
        raise DisplayError(f'{kind}: a streamed record gives {", ".join(STREAMED_KINDS)} only')
    if not streamed and len(rec.keyphasor) < 3:
        raise DisplayError(f'{rec.source}: fewer than 3 keyphasor pulses (need 2 revolutions)')
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = out / f'{kind}_{station}'
    label = D.amplitude_label(opt.unit, opt.amp)
    ulab = 'um' if opt.unit == 'um' else 'mil'
    akind = 'pp' if opt.amp == 'pp' else '0pk'
    scale = D.UNIT_SCALE[opt.unit]
    written = []
    fn = globals()['_' + kind.replace('-', '_')]
    fig, table = fn(rec, station, opt, label, scale, ulab, akind)
    fig.subplots_adjust(**MARGINS[kind])
    # zlib level 3, not 6: 8 % larger PNGs, half the encoding time
    fig.savefig(stem.with_suffix('.png'), dpi=110, pil_kwargs={'compress_level': 3})
    written.append(stem.with_suffix('.png'))
    if csv:
        header, cols, comments = table
        comments = [f'{kind} of {station} from {rec.source}'] + comments
        written.append(_write_csv(stem.with_suffix('.csv'), header, cols, comments))
    return written


# ---------------------------------------------------------------------------------- displays

def _bode_table(rec, station, opt, scale, ulab, akind):
    cols, header = None, ['rpm', 'revolutions']
    data = []
    for name, rv in trend_vectors(rec, station, opt.filter_revs):     # streamed too
        b = D.bin_by_speed(rv, opt.rpm_bin)
        if cols is None:
            cols = [b.rpm, b.count]
        amp = np.abs(b.vec) * scale * D.AMP_FACTOR[opt.amp]
        lag = D.lag_deg(b.vec)
        direct = b.direct_pp * scale * (1.0 if opt.amp == 'pp' else 0.5)
        tag = name.split(' ')[0]
        header += [f'{tag}_1X_{ulab}_{akind}', f'{tag}_1X_lag_deg', f'{tag}_direct_{ulab}_{akind}']
        cols += [amp, lag, direct]
        data.append((name, b.rpm, amp, lag, b.vec * scale * D.AMP_FACTOR[opt.amp]))
    comments = [f'1X vector per revolution from the keyphasor ({opt.filter_revs}-revolution '
                f'filter), averaged in {opt.rpm_bin:g} rpm bins; lag = phase lag behind the key '
                'pulse (x = A cos(theta - lag))']
    return data, (header, cols, comments)


def _bode(rec, station, opt, label, scale, ulab, akind):
    data, table = _bode_table(rec, station, opt, scale, ulab, akind)
    fig = _fig(f'Bode plot, 1X, {station}', rec, figsize=(8, 6))
    a1 = fig.add_subplot(2, 1, 1)
    a2 = fig.add_subplot(2, 1, 2, sharex=a1)
    for name, rpm, amp, lag, _ in data:
        a2.plot(rpm, lag, '.-', ms=3, lw=0.8, label=name)
        a1.plot(rpm, amp, '.-', ms=3, lw=0.8, label=name)
    a2.set_ylim(360, 0)         # Bently convention: lag increasing downward
    a2.set_ylabel('1X phase lag [deg]')
    a2.set_xlabel('speed [rpm]')
    a1.set_ylabel(f'1X amplitude [{label}]')
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a2.grid(alpha=0.3)
    return fig, table


def _polar(rec, station, opt, label, scale, ulab, akind):
    data, table = _bode_table(rec, station, opt, scale, ulab, akind)
    fig = _fig(f'Polar plot, 1X, {station}', rec, figsize=(6.5, 6.5))
    ax = fig.add_subplot(1, 1, 1, projection='polar')
    ax.set_theta_zero_location('N')     # 0 deg at the probe
    ax.set_theta_direction(-1)          # lag grows against rotation
    for name, rpm, amp, lag, _ in data:
        ax.plot(np.radians(lag), amp, '.-', ms=3, lw=0.8, label=name)
        if len(rpm):
            for i in np.linspace(0, len(rpm) - 1, min(len(rpm), 6)).astype(int):
                ax.annotate(f'{rpm[i]:.0f}', (math.radians(lag[i]), amp[i]), fontsize=6)
    ax.set_title(f'1X [{label}] vs phase lag (labels: rpm)', fontsize=9)
    ax.legend(fontsize=8, loc='lower right')
    return fig, table


#: at most this many spectra in a cascade/waterfall (the windows are spread over the record)
MAX_ROWS = 60


def _spectra(rec, station, opt):
    revs = opt.revs or 8
    n_revs = len(rec.keyphasor) - 1
    step = max(revs, int(math.ceil(n_revs / MAX_ROWS)))
    name, sig = _probes(rec, station)[0]
    return D.spectrum_windows(rec.t, rec.keyphasor, sig, revs=revs, step_revs=step)


def _cascade_like(rec, station, opt, label, scale, ulab, akind, by):
    wins = _spectra(rec, station, opt)
    if not wins:
        raise DisplayError(f'{rec.source}: shorter than one spectrum window '
                           f'({opt.revs or 8} revolutions)')
    probe = _probes(rec, station)[0][0]
    fig = _fig(f'{"Cascade" if by == "rpm" else "Waterfall"}, {station} {probe}', rec,
               figsize=(8, 6))
    ax = fig.add_subplot(1, 1, 1)
    fac = scale * D.AMP_FACTOR[opt.amp]
    top = max(float(np.max(w.amp)) for w in wins) * fac or 1.0
    levels = np.array([w.rpm if by == 'rpm' else w.t for w in wins])
    span = (levels.max() - levels.min()) or 1.0
    gain = 4.0 * span / max(len(wins) - 1, 1) / top     # tallest line = 4 row spacings
    rows = []
    fmax = 0.0
    for w, lev in zip(wins, levels):
        hz = w.rpm / 60.0
        sel = w.freq_hz <= opt.max_order * hz
        fmax = max(fmax, float(w.freq_hz[sel].max()))
        ax.plot(w.freq_hz[sel], lev + gain * w.amp[sel] * fac, lw=0.6, color='k')
        rows.append((np.full(sel.sum(), w.t), np.full(sel.sum(), w.rpm), w.freq_hz[sel],
                     w.freq_hz[sel] / hz, w.amp[sel] * fac))
    lv = np.linspace(levels.min(), levels.max() + 1e-9, 50)
    if by == 'rpm':
        for order, style in ((0.5, ':'), (1.0, '--'), (2.0, '--')):
            ax.plot(order * lv / 60.0, lv, style, lw=0.7, color='tab:red', alpha=0.6)
        ax.set_ylabel('speed [rpm] (spectrum amplitude offset above)')
    else:
        ax.set_ylabel('time [s] (spectrum amplitude offset above)')
    ax.set_xlim(0, fmax)
    ax.set_xlabel('frequency [Hz]')
    ax.set_title(f'{opt.revs or 8}-revolution Hann windows; vertical scale: {top:.3g} {label} '
                 f'= {gain * top:.3g} {"rpm" if by == "rpm" else "s"}', fontsize=8)
    cols = [np.concatenate(c) for c in zip(*rows)]
    header = ['t_s', 'rpm', 'freq_hz', 'order', f'amp_{ulab}_{akind}']
    return fig, (header, cols, [f'half spectrum of the {probe} probe, one block per window'])


def _cascade(rec, station, opt, label, scale, ulab, akind):
    return _cascade_like(rec, station, opt, label, scale, ulab, akind, 'rpm')


def _waterfall(rec, station, opt, label, scale, ulab, akind):
    return _cascade_like(rec, station, opt, label, scale, ulab, akind, 't')


def _full_spectrum(rec, station, opt, label, scale, ulab, akind):
    revs = opt.revs or 16
    _probes(rec, station)             # checks the station
    x, y = rec.stations[station]
    k = rec.keyphasor[(rec.keyphasor >= rec.t[0]) & (rec.keyphasor <= rec.t[-1])]
    if len(k) < revs + 1:
        revs = len(k) - 1
    a, b = k[-revs - 1], k[-1]
    m = (rec.t >= a) & (rec.t < b)
    tu, xu, yu = D._uniform(rec.t[m], x[m], y[m])
    sp = D.full_spectrum(xu, yu, (tu.size - 1) / (tu[-1] - tu[0]))
    hz = revs / (b - a)
    fac = scale * D.AMP_FACTOR[opt.amp]
    fwd, rev = D.forward_reverse(x, y, k, rec.t, revs=revs)
    sel = np.abs(sp.freq_hz) <= opt.max_order * hz
    fig = _fig(f'Full spectrum, {station}, last {revs} revolutions', rec, figsize=(8, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    ax.vlines(sp.freq_hz[sel], 0, sp.amp[sel] * fac, lw=1.0)
    ax.axvline(0, color='0.5', lw=0.5)
    ax.set_xlabel('frequency [Hz]  (negative: reverse whirl, positive: forward)')
    ax.set_ylabel(f'whirl radius [{label}]')
    ax.set_title(f'{hz * 60:.0f} rpm: 1X forward {fwd * fac:.4g}, reverse {rev * fac:.4g} '
                 f'{label}', fontsize=9)
    header = ['freq_hz', 'order', f'radius_{ulab}_{akind}']
    return fig, (header, [sp.freq_hz[sel], sp.freq_hz[sel] / hz, sp.amp[sel] * fac],
                 [f'full spectrum of z = y + i x (forward = direction of rotation), Hann; '
                  f'1X forward {fwd * fac:.6g} reverse {rev * fac:.6g} {ulab} {akind}'])


def _centerline(rec, station, opt, label, scale, ulab, akind):
    if station not in BEARING_STATIONS:
        raise DisplayError('centerline is for the journal bearings '
                           f'({", ".join(BEARING_STATIONS)}), '
                           f'not {station!r}')
    c = rec.clearance
    if station in rec.gap:
        tg, vx, vy, v0 = rec.gap[station]
        x, y = D.gap_to_position(vx, vy, v0, rec.sensitivity, rec.probe_angles_deg)
        t, how = tg, 'from the gap voltages'
    else:
        (x, y), t, how = rec.stations[station], rec.t, 'from the displacement (no probe topic)'
    cl = D.centerline(t, x, y, rec.keyphasor, c)
    fig = _fig(f'Shaft centerline, {station}', rec, figsize=(6.5, 6.5))
    ax = fig.add_subplot(1, 1, 1)
    u = scale
    th = np.linspace(0, 2 * np.pi, 361)
    ax.plot(c * u * np.cos(th), c * u * np.sin(th), color='0.4', lw=1.0, label='clearance')
    sc = ax.scatter(cl.x * u, cl.y * u, c=cl.rpm, s=6, cmap='viridis')
    fig.colorbar(sc, ax=ax, label='speed [rpm]')
    ax.set_aspect('equal')
    ax.invert_yaxis()
    ax.set_xlabel(f'x [{ulab}] (horizontal)')
    ax.set_ylabel(f'y [{ulab}] (down)')
    ax.set_title(f'average position per revolution {how}; c = {c * u:.4g} {ulab}', fontsize=8)
    header = ['t_s', 'rpm', f'x_{ulab}', f'y_{ulab}', 'eccentricity', 'attitude_deg']
    return fig, (header, [cl.t, cl.rpm, cl.x * u, cl.y * u, cl.eccentricity, cl.attitude_deg],
                 [f'{how}; x horizontal, y down; eccentricity = |e|/c with c = '
                  f'{c:.6g} m; attitude from the load direction (+y) toward rotation'])


def _orbit(rec, station, opt, label, scale, ulab, akind):
    (nx, _), (ny, _) = _probes(rec, station)
    x, y = rec.stations[station]
    ow = D.orbit_window(rec.t, x, y, rec.keyphasor, revs=opt.revs or 2)
    ax_deg, ay_deg = rec.probe_angles_deg
    u = scale
    fig = _fig(f'Orbit and timebase, {station}', rec, figsize=(11, 5))
    a = fig.add_subplot(1, 2, 1)
    a.plot(ow.x * u, ow.y * u, lw=0.8, label='direct')
    a.plot(ow.x1 * u, ow.y1 * u, '--', lw=0.8, label='1X filtered')
    a.plot(ow.kx * u, ow.ky * u, 'o', ms=6, mfc='w', mec='k', label='keyphasor')
    a.set_aspect('equal', adjustable='datalim')
    a.invert_yaxis()
    a.set_xlabel(f'x [{ulab}] (horizontal)')
    a.set_ylabel(f'y [{ulab}] (down)')
    a.legend(fontsize=7)
    px, py = D.probe_signal(ow.x, ow.y, ax_deg) * u, D.probe_signal(ow.x, ow.y, ay_deg) * u
    for i, (nm, sig) in enumerate(((nx, px), (ny, py))):
        b = fig.add_subplot(2, 2, 2 * (i + 1))
        b.plot(ow.t, sig, lw=0.8)
        ks = np.interp(ow.keys, ow.t, sig)
        b.plot(ow.keys, ks, 'o', ms=5, mfc='w', mec='k')
        b.set_ylabel(f'{nm} [{ulab}]')
        if i:
            b.set_xlabel('time [s]')
    header = ['t_s', f'x_{ulab}', f'y_{ulab}', f'x1X_{ulab}', f'y1X_{ulab}',
              f'probeX_{ulab}', f'probeY_{ulab}']
    return fig, (header, [ow.t, ow.x * u, ow.y * u, ow.x1 * u, ow.y1 * u, px, py],
                 [f'key pulses at t = {", ".join(f"{k:.6f}" for k in ow.keys)} s; '
                  f'probes X at {ax_deg:g} deg, Y at {ay_deg:g} deg from top dead centre'])


#: key pulses at a segment's ends whose windows a streamed trend leaves to the neighbouring
#: segment (the key-time spline's end effects decay well inside this)
_EDGE_KEYS = 10


def trend_vectors(rec, station: str, window_revs: int) -> list:
    """``[(probe label, RevolutionVectors)]`` of the X and Y probes at ``station``.

    ``rec`` is a ShaftRecord, or a streamed record (``segments(overlap_keys)`` yielding
    ``(ShaftRecord, last)``): each segment's windows are computed on that segment, keeping
    those that start after the last one kept and end at least :data:`_EDGE_KEYS` pulses before
    its end (all of them in the last segment), so the result equals the whole record's
    computation (to the spline's end effects, ~1e-9 relative) with one segment in memory.
    """
    w = int(window_revs)
    if not hasattr(rec, 'segments'):
        return _probe_vectors(rec, station, w)
    pieces, names, last_t0 = [], None, -math.inf
    for seg, last in rec.segments(overlap_keys=w + 2 * _EDGE_KEYS + 2):
        if len(seg.keyphasor) < w + 1:
            continue
        pv = _probe_vectors(seg, station, w)
        names, rvs = [n for n, _ in pv], [rv for _, rv in pv]
        keys = seg.keyphasor[(seg.keyphasor >= seg.t[0]) & (seg.keyphasor <= seg.t[-1])]
        end = keys[-1 - _EDGE_KEYS] if not last and len(keys) > _EDGE_KEYS else math.inf
        t0 = rvs[0].t0
        k = (t0 > last_t0 + 1e-9) & (rvs[0].t1 <= end + 1e-9)
        if k.any():
            pieces.append([_take(rv, k) for rv in rvs])
            last_t0 = float(t0[k][-1])
    if not pieces:
        raise DisplayError(f'{rec.source}: fewer than {w + 1} keyphasor pulses (need '
                           f'{w} revolutions)')
    return [(name, _join([p[i] for p in pieces])) for i, name in enumerate(names)]


def _probe_vectors(rec, station, w):
    """``[(probe label, RevolutionVectors)]`` of both probes, in one pass over the
    revolutions (revolution_vectors of a 2-D signal: 0.6x the time of two passes).
    """
    probes = _probe_labels(rec, station)
    x, y = rec.stations[station]
    sig = np.empty((len(rec.t), 2))         # both probes written straight into one array
    for j, ang in enumerate(rec.probe_angles_deg):      # (D.probe_signal's projection)
        a = math.radians(ang)
        np.multiply(x, math.sin(a), out=sig[:, j])
        sig[:, j] -= np.multiply(y, math.cos(a))
    rv = D.revolution_vectors(rec.t, sig, rec.keyphasor, window_revs=w)
    return [(name, D.RevolutionVectors(
        rv.t0, rv.t1, rv.rpm, *(getattr(rv, f)[:, i] for f in _RV_FIELDS[3:])))
        for i, name in enumerate(probes)]


def _take(rv, k):
    return D.RevolutionVectors(*(getattr(rv, f)[k] for f in _RV_FIELDS))


def _join(rvs):
    return D.RevolutionVectors(*(np.concatenate([getattr(rv, f) for rv in rvs])
                                 for f in _RV_FIELDS))


_RV_FIELDS = ('t0', 't1', 'rpm', 'direct_pp', 'mean', 'x1', 'x2', 'x05')


#: a trend draws at most this many points per series (the figure is ~900 px wide)
ENVELOPE_POINTS = 2000


def envelope(t, y, points: int = ENVELOPE_POINTS):
    """``(t, y)`` to draw: as given up to ``points`` samples, else the minimum and the
    maximum of each of ``points // 2`` consecutive groups, in time order (what the pixels
    show of a 1-hour trend's 128,000 revolutions: every excursion kept, 1/60 of the
    points).  NaN samples are skipped; groups of only NaN are left out.  The CSV table
    keeps every revolution.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    n = len(y)
    if n <= points:
        return t, y
    k = -(-n // (points // 2))                      # samples per group
    g = -(-n // k)
    pad = g * k - n
    yy = np.concatenate((y, np.full(pad, np.nan))).reshape(g, k)
    nan = np.isnan(yy)
    lo = np.where(nan, np.inf, yy).argmin(axis=1)
    hi = np.where(nan, -np.inf, yy).argmax(axis=1)
    ok = ~nan.all(axis=1)
    base = np.arange(g) * k
    i = np.sort(np.stack((base + lo, base + hi), axis=1)[ok], axis=1).ravel()
    return t[i], y[i]


def _trend(rec, station, opt, label, scale, ulab, akind):
    fac = scale * D.AMP_FACTOR[opt.amp]
    vectors = trend_vectors(rec, station, opt.filter_revs)    # before the title: a streamed
    fig = _fig(f'Trends, {station}', rec, figsize=(9, 7))  # record learns its source
    axes = [fig.add_subplot(4, 1, 1)]
    axes += [fig.add_subplot(4, 1, i + 1, sharex=axes[0]) for i in range(1, 4)]
    for a in axes[:3]:          # one time axis: its tick labels drawn once (text is the cost)
        a.tick_params(labelbottom=False)
    header, cols = ['t_s', 'rpm'], None
    for j, (name, rv) in enumerate(vectors):
        if cols is None:
            cols = [rv.t_mid, rv.rpm]
        tag = name.split(' ')[0]
        direct = rv.direct_pp * scale * (1.0 if opt.amp == 'pp' else 0.5)
        a1, a05, a2 = (np.abs(v) * fac for v in (rv.x1, rv.x05, rv.x2))
        c = f'C{j}'                         # one colour per probe on every panel
        tm = rv.t_mid
        axes[0].plot(*envelope(tm, direct), lw=0.8, color=c, label=name)
        axes[1].plot(*envelope(tm, a1), lw=0.8, color=c, label=f'{name} 1X')
        axes[1].plot(*envelope(tm, a05), lw=0.8, ls='--', color=c, label=f'{name} 0.5X')
        axes[2].plot(*envelope(tm, D.lag_deg(rv.x1)), '.', ms=2, color=c)
        axes[3].plot(*envelope(tm, rv.mean * scale), lw=0.8, color=c)
        header += [f'{tag}_direct_{ulab}_{akind}', f'{tag}_1X_{ulab}_{akind}', f'{tag}_1X_lag_deg',
                   f'{tag}_0.5X_{ulab}_{akind}', f'{tag}_2X_{ulab}_{akind}', f'{tag}_dc_{ulab}']
        cols += [direct, a1, D.lag_deg(rv.x1), a05, a2, rv.mean * scale]
    axes[0].set_ylabel(f'direct [{label}]')
    axes[1].set_ylabel(f'filtered [{label}]')
    axes[2].set_ylabel('1X lag [deg]')
    axes[3].set_ylabel(f'DC toward probe [{ulab}]')
    axes[3].set_xlabel('time [s]')
    axes[0].legend(fontsize=6, loc='upper left')    # the probes' colours, same on every panel
    axes[1].legend(fontsize=6, loc='upper left')    # (a legend costs a fifth of the drawing)
    for a in axes:
        a.grid(alpha=0.3)
    return fig, (header, cols, ['per revolution (0.5X: revolutions k, k+1); DC = average motion '
                                'toward the probe (gap change)'])
