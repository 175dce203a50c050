"""The analyzer's stream computations without ROS (rod_rotor_sim.analysis.stream).

The batch path (many blocks per call) against the block path on real rotor blocks with a gap,
a late block and a speed change; the vectorised pieces against the one-record functions they
replace (poincare, displays.revolution_vectors, spectra); known orders, trend values and
spectrum lines of a synthetic 1X + 0.5X + 2X motion against closed form; restarts.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rod_rotor_sim.analysis import displays, poincare, spectra
from rod_rotor_sim.analysis import stream as S
from rod_rotor_sim.params.vocabulary import DISPLACEMENT_STATIONS

SPR = 256                       # waveform samples per revolution (the simulator's)
SENS = 7.87e3                   # V/m
V0 = -SENS * 1.27e-3            # probe output with the journal centred [V]


def values(**over):
    from rod_rotor_sim.nodes import ros_params as RP
    v = {n: s.default for n, s in RP.ANALYZER_SCHEMA.items()}
    v.update(over)
    return v


def probe_volts(t_wave, q, station, fs=1000.0, t0=0.0004):
    """1 kHz probe samples of a bearing: the X/Y probes (45 deg either side of top dead centre)
    reading the waveform's motion (linear between its samples), API 670 sign.
    """
    ix, iy = DISPLACEMENT_STATIONS[station]
    tp = np.arange(t0, t_wave[-1], 1.0 / fs)
    tp = tp[tp >= t_wave[0]]
    x, y = np.interp(tp, t_wave, q[:, ix]), np.interp(tp, t_wave, q[:, iy])
    v = [V0 + SENS * displays.probe_signal(x, y, a) for a in (45.0, -45.0)]
    return tp, np.column_stack((v[0], v[1], np.full(tp.size, V0)))


@pytest.fixture(scope='module')
def rotor_blocks():
    """~130 revolutions of the paper rotor (fast film) at 2141.8 rpm, then a 300 rpm/s ramp,
    one block per revolution: (blocks, probe samples per bearing).
    """
    from rod_rotor_sim.params import load_config
    from rod_rotor_sim.rotor import Simulation
    p = load_config('paper_rotor.yaml', {'bearing.model': 'fast', 'shaft.damping_beta': 6e-5,
                                         'unbalance.disk_2.phase_deg': 180.0})
    sim = Simulation(p, steps_per_rev=SPR, initial_state='static')
    sim.advance(SPR * 20)                        # start-up
    blocks = []
    for rev in range(130):
        if rev == 80:
            sim.set_speed_rpm(2400.0, ramp_rpm_per_s=300.0)
        b = sim.advance(SPR)
        blocks.append((b.t.copy(), b.angle.copy(), b.speed_rpm.copy(), b.q.copy(),
                       b.contact.astype(float)))
    t = np.concatenate([b[0] for b in blocks])
    q = np.vstack([b[3] for b in blocks])
    return blocks, {s: probe_volts(t, q, s) for s in S.PROBED}


def _vectors(names, amp, lag):
    """Complex vectors A exp(-i lag) of the entries that carry a phase, else None."""
    lag = np.asarray(lag, dtype=float)
    amp = np.asarray(amp, dtype=float)
    has = np.isfinite(lag)
    return has, np.where(has, amp * np.exp(-1j * np.radians(np.where(has, lag, 0.0))), amp)


def assert_close(ra, rb, rel=1e-12):
    """Two results equal to rounding: values within ``rel`` of the result's scale (the largest
    displacement or voltage it holds), vectors compared as complex numbers (a phase of a
    vector of nearly zero length is as uncertain as the vector), everything else exact.
    """
    assert type(ra) is type(rb)
    if isinstance(ra, S.MotionReport):
        assert ra.t == rb.t
        assert [(s.suffix, s.level, s.message, s.values) for s in ra.statuses] == \
            [(s.suffix, s.level, s.message, s.values) for s in rb.statuses]
        return
    if isinstance(ra, S.PoincarePoint):
        assert (ra.t, ra.station) == (rb.t, rb.station)
        assert abs(ra.x - rb.x) <= rel * 1e-3 and abs(ra.y - rb.y) <= rel * 1e-3
        return
    assert (ra.t, ra.station) == (rb.t, rb.station)
    if isinstance(ra, S.Spectrum):
        assert ra.freq_hz == rb.freq_hz and ra.orders == rb.orders
        np.testing.assert_allclose(ra.amp, rb.amp, rtol=0, atol=rel * max(ra.amp))
        return
    if isinstance(ra, S.OrderFit):
        names, a, b = ra.names, (ra.amp, ra.phase_deg), (rb.amp, rb.phase_deg)
        assert ra.order == rb.order
    else:
        names, a, b = ra.names, (ra.position, ra.velocity), (rb.position, rb.velocity)
        np.testing.assert_array_equal(ra.effort, rb.effort)        # NaN where no vector
    assert names == (rb.names)
    ha, za = _vectors(names, *a)
    hb, zb = _vectors(names, *b)
    np.testing.assert_array_equal(ha, hb)
    np.testing.assert_array_equal(np.isnan(np.abs(za)), np.isnan(np.abs(zb)))
    ok = ~np.isnan(np.abs(za))
    scale = np.abs(za[ok & ha]).max() if (ok & ha).any() else 1.0
    rpm = [i for i, n in enumerate(names) if n == 'speed_rpm']
    for i in np.flatnonzero(ok):
        if i in rpm:
            assert za[i] == zb[i]
        else:
            tol = rel * max(scale, abs(za[i]) if not ha[i] else 0.0)
            assert abs(za[i] - zb[i]) <= tol, (names[i], za[i], zb[i])


def assert_same(a, b, rel=1e-12):
    assert len(a) == len(b)
    for ra, rb in zip(a, b):
        assert_close(ra, rb, rel)


def feed(sa, blocks, chunk):
    out = []
    for i in range(0, len(blocks), chunk):
        out += sa.push_waveforms(blocks[i:i + chunk]) if chunk > 1 else \
            sa.push_waveform(*blocks[i])
    return out


@pytest.mark.parametrize('params', [
    {},
    # other window lengths (a cubic pulse interpolation from 4 revolutions), off-sample marks
    {'trend_window_revs': 4, 'trend_every_revs': 3, 'spectrum_every_revs': 5,
     'window_revs': 8, 'poincare_points': 20, 'keyphasor.mark_deg': 37.0}])
def test_batch_path_equals_block_path_on_rotor_blocks_with_gap_late_block_and_ramp(
        rotor_blocks, params):
    blocks, probes = rotor_blocks
    # block 40 lost (a gap), block 30 arrives again after 31 (late), the ramp from block 80
    stream = blocks[:32] + [blocks[30]] + blocks[32:40] + blocks[41:]
    runs = {}
    for chunk in (1, 7, 1000):
        sa = S.StreamAnalyzer(values(**params), timing=False)
        out = []
        for b, (t, v) in probes.items():
            out += sa.push_probes(b, t, v)
        out += feed(sa, stream, chunk)
        runs[chunk] = (out, dict(sa.stats))
    ref, stats = runs[1]
    assert stats['gaps'] == 1 and stats['late_blocks'] == 1
    assert stats['restart: speed change'] >= 2
    kinds = {type(r).__name__ for r in ref}
    assert kinds == {'PoincarePoint', 'Spectrum', 'OrderFit', 'Trend', 'MotionReport'}
    for chunk in (7, 1000):
        out, st = runs[chunk]
        assert st == stats
        assert_same(out, ref)
    # the input status counts what happened up to its block
    inputs = [r.statuses[-1] for r in ref if isinstance(r, S.MotionReport)]
    assert all(s.suffix == 'input' for s in inputs)
    last = dict(inputs[-1].values)
    assert last['gaps'] == 1 and last['late_blocks'] == 1 and inputs[-1].level == S.WARN
    assert last['compute_s_total'] == 0.0          # timing off: reproducible


def test_trend_values_do_not_depend_on_when_the_probe_samples_arrive(rotor_blocks):
    """All probe samples first, or trickling in after the blocks: one at a time (a window is
    evaluated with just one sample past its end) or in pieces of random size.
    """
    blocks, probes = rotor_blocks
    n = 40
    runs = []
    for how in ('first', 'one by one', 'pieces'):
        sa = S.StreamAnalyzer(values(), timing=False)
        out = []
        if how == 'first':
            for b, (t, v) in probes.items():
                out += sa.push_probes(b, t, v)
            out += feed(sa, blocks[:n], 5)
        else:
            rng = np.random.default_rng(3)
            sent = {b: 0 for b in probes}
            for i in range(n):
                out += sa.push_waveform(*blocks[i])
                for b, (t, v) in probes.items():          # lagging the blocks
                    end = np.searchsorted(t, blocks[max(i - 1, 0)][0][-1])
                    while sent[b] < end:
                        k = 1 if how == 'one by one' else int(rng.integers(1, 60))
                        k = min(k, end - sent[b])
                        out += sa.push_probes(b, t[sent[b]:sent[b] + k], v[sent[b]:sent[b] + k])
                        sent[b] += k
            for b, (t, v) in probes.items():
                out += sa.push_probes(b, t[sent[b]:], v[sent[b]:])
        runs.append({(r.station, r.t): r for r in out if isinstance(r, S.Trend)})
    ref = runs[0]
    assert len(ref) > 100
    for other in runs[1:]:
        assert set(other) == set(ref)
        for k in ref:
            np.testing.assert_allclose(other[k].position, ref[k].position, rtol=1e-13,
                                       equal_nan=True)


def test_key_pulses_and_points_of_many_records_equal_the_one_record_functions(rotor_blocks):
    blocks, _ = rotor_blocks
    t = np.concatenate([b[0] for b in blocks[:20]])
    a = np.concatenate([b[1] for b in blocks[:20]])
    q = np.vstack([b[3] for b in blocks[:20]])
    rng = np.random.default_rng(0)
    for phase in (0.0, math.radians(37.0)):
        lo = np.sort(rng.integers(0, len(t) - 300, 25))
        hi = lo + rng.integers(2, 300, 25)
        lo[:3], hi[:3] = [0, 100, 256 * 5 - 3], [3, 103, 256 * 6]     # short, tail + block
        after = np.where(rng.random(25) < 0.5, -np.inf, t[lo + 1])
        keys, rec, _ = S.keys_of_records(t, a, lo, hi, after, phase)
        pts = S.points_of_records(t, q, lo, hi, keys, rec)
        for r in range(25):
            ref = poincare.keyphasor_times(t[lo[r]:hi[r]], a[lo[r]:hi[r]], phase)
            ref = ref[ref > after[r]]
            np.testing.assert_array_equal(keys[rec == r], ref)
            if ref.size:
                np.testing.assert_array_equal(
                    pts[rec == r], poincare.from_keyphasor(t[lo[r]:hi[r]], q[lo[r]:hi[r]], ref))


@pytest.mark.parametrize('w,interp', [(2, 'linear'), (2, 'cubic'), (3, 'cubic'), (4, 'linear')])
def test_window_vectors_equal_revolution_vectors_window_by_window(rotor_blocks, w, interp):
    blocks, probes = rotor_blocks
    if interp == 'cubic':
        t, v = probes['bearing_a']
        s = v[:, :2]
    else:
        t = np.concatenate([b[0] for b in blocks[60:110]])
        s = np.vstack([b[3] for b in blocks[60:110]])[:, 4:8]
    keys = poincare.keyphasor_times(np.concatenate([b[0] for b in blocks[60:110]]),
                                    np.concatenate([b[1] for b in blocks[60:110]]))
    keys = keys[(keys >= t[0]) & (keys <= t[-1])]
    kk = np.stack([keys[i:i + w + 1] for i in range(len(keys) - w)])
    rv = S.window_vectors(t, s, kk, interp=interp)
    for i in range(0, len(kk), 5):
        a, b = np.searchsorted(t, kk[i, 0]) - 3, np.searchsorted(t, kk[i, -1]) + 3
        ref = displays.revolution_vectors(t[max(a, 0):b], s[max(a, 0):b], kk[i],
                                          window_revs=w, interp=interp)
        assert rv['rpm'][i] == ref.rpm[0]
        np.testing.assert_array_equal(rv['direct_pp'][i], ref.direct_pp[0])
        scale = np.abs(ref.x1[0]).max()
        for name in ('mean', 'x1', 'x2', 'x05'):
            np.testing.assert_allclose(rv[name][i], getattr(ref, name)[0], rtol=0,
                                       atol=1e-12 * scale, equal_nan=True)


def test_batched_spectra_and_order_fits_equal_the_one_signal_functions(rotor_blocks):
    blocks, _ = rotor_blocks
    t = np.concatenate([b[0] for b in blocks[40:72]])
    q = np.vstack([b[3] for b in blocks[40:72]])
    keys = poincare.keyphasor_times(t, np.concatenate([b[1] for b in blocks[40:72]]))
    fs, hz = 1.0 / np.median(np.diff(t)), 2141.8 / 60.0
    amp = S.amplitude_spectra(q.T[:8], 300)
    fit_amp, fit_ph = S.order_fits(t[::4], q[::4, :8], keys)
    for c in range(8):
        ref = spectra.amplitude_spectrum(q[:, c], fs, hz)
        np.testing.assert_allclose(amp[c], ref.amp[:300], rtol=0, atol=1e-12 * ref.amp.max())
        fit = spectra.order_amplitude_phase(t[::4], q[::4, c], keys, S.ORDERS)
        np.testing.assert_allclose(fit_amp[c], fit.amp, rtol=1e-9, atol=1e-12 * fit.amp.max())
        big = fit.amp > 1e-3 * fit.amp.max()
        np.testing.assert_allclose(fit_ph[c][big], fit.phase_deg[big], atol=1e-7)


# a synthetic rig: constant speed, every station's x, y made of DC, 0.5X, 1X and 2X
RPM = 3000.0
MOTION = {s: {'dc': (1e-6 * (k + 1), -2e-6 * (k + 1)),
              0.5: (3e-6 * (k + 1), 40.0 + 10 * k, 1e-6, 200.0 - 5 * k),
              1.0: (20e-6 * (k + 1), 30.0 + 20 * k, 15e-6, 100.0 + 7 * k),
              2.0: (2e-6, 300.0 - 11 * k, 4e-6, 10.0 * k)}
          for k, s in enumerate(DISPLACEMENT_STATIONS)}


def synthetic(theta, station, axis):
    """The x (axis 0) or y (1) motion of a station at shaft angle theta [rad] (0: key pulse)."""
    m = MOTION[station]
    out = m['dc'][axis] + 0.0 * theta
    for o in (0.5, 1.0, 2.0):
        a, lag = m[o][2 * axis], m[o][2 * axis + 1]
        out = out + a * np.cos(o * theta - math.radians(lag))
    return out


def synthetic_blocks(n_rev, spr=SPR, t0=0.0):
    w = RPM * math.pi / 30.0
    blocks = []
    for r in range(n_rev):
        theta = 2 * math.pi * (r + (np.arange(spr) + 0.5) / spr)        # marks between samples
        t = t0 + theta / w
        q = np.zeros((spr, 12))
        for s, (ix, iy) in DISPLACEMENT_STATIONS.items():
            q[:, ix], q[:, iy] = synthetic(theta, s, 0), synthetic(theta, s, 1)
        blocks.append((t, theta, np.full(spr, RPM), q, np.zeros(spr)))
    return blocks


def lag_err(a, b, period=360.0):
    return abs((a - b + period / 2) % period - period / 2)


def test_known_orders_trend_values_and_spectrum_lines_against_closed_form():
    blocks = synthetic_blocks(48)
    sa = S.StreamAnalyzer(values(), timing=False)
    t_all = np.concatenate([b[0] for b in blocks])
    q_all = np.vstack([b[3] for b in blocks])
    for s in S.PROBED:                          # the probes see the same motion, 2 kHz
        out = sa.push_probes(s, *probe_volts(t_all, q_all, s, fs=2000.0))
    out = sa.push_waveforms(blocks)
    period = 60.0 / RPM
    fits = [r for r in out if isinstance(r, S.OrderFit)]
    specs = [r for r in out if isinstance(r, S.Spectrum)]
    assert fits and specs
    for r in fits[-4:]:
        m = MOTION[r.station]
        assert r.names == S.ORDER_NAMES and r.order == [0.5, 1.0, 2.0] * 2
        for axis in (0, 1):
            for j, o in enumerate(S.ORDERS):
                a, lag = m[o][2 * axis], m[o][2 * axis + 1]
                assert r.amp[3 * axis + j] == pytest.approx(a, rel=1e-9)
                # 0.5X: referred to the record's first key pulse, either parity
                assert lag_err(r.phase_deg[3 * axis + j] % 360.0, lag,
                               180.0 if o == 0.5 else 360.0) < 1e-6
    for r in specs[-4:]:
        m = MOTION[r.station]
        # a window of exactly window_revs revolutions: every order on a Hann bin, exact
        for o in (0.5, 1.0, 2.0):
            k = int(np.argmin(np.abs(np.array(r.orders) - o)))
            assert r.orders[k] == pytest.approx(o, abs=1e-9)
            assert r.amp[k] == pytest.approx(math.hypot(m[o][0], m[o][2]), rel=1e-9)
        assert r.freq_hz[k] == pytest.approx(2 * RPM / 60.0, rel=1e-12)
        assert max(r.orders) <= values()['spectrum_max_order']
    trends = {}
    for r in out:
        if isinstance(r, S.Trend):
            trends.setdefault(r.station, []).append(r)
    theta = np.linspace(0.0, 4 * math.pi, 200001)
    for s, rows in trends.items():
        r = rows[-1]
        assert r.names == S.trend_names(s in S.PROBED)
        v = dict(zip(r.names, zip(r.position, r.velocity, r.effort)))
        assert v['speed_rpm'][0] == pytest.approx(RPM, rel=1e-12)
        assert r.t == pytest.approx(round(r.t / period) * period, abs=1e-12)   # a key pulse
        for p, a in (('X', 45.0), ('Y', -45.0)):
            # the motion toward the probe: the same orders, mixed by the probe direction
            u = (math.sin(math.radians(a)), -math.cos(math.radians(a)))
            sig = u[0] * synthetic(theta, s, 0) + u[1] * synthetic(theta, s, 1)
            assert v[f'{p}_dc'][0] == pytest.approx(np.mean(sig[:-1]), rel=1e-9)
            # direct: the samples' pk-pk, at most the continuous signal's
            assert np.ptp(sig) * (1 - 3e-3) < v[f'{p}_direct_pp'][0] <= np.ptp(sig) * (1 + 1e-9)
            for o, name in ((0.5, '0.5X'), (1.0, '1X'), (2.0, '2X')):
                zx = MOTION[s][o][0] * np.exp(-1j * math.radians(MOTION[s][o][1]))
                zy = MOTION[s][o][2] * np.exp(-1j * math.radians(MOTION[s][o][3]))
                z = u[0] * zx + u[1] * zy             # the probe's vector, A exp(-i lag)
                amp, lag = v[f'{p}_{name}'][:2]
                # disks: the waveform read linearly between its samples (displays); here
                # every reading falls midway, which attenuates order k by cos(pi k / 256);
                # bearings: 2 kHz probes, cubic
                rel = 1.05 * (1 - math.cos(math.pi * o / SPR)) if s not in S.PROBED else 2e-3
                assert amp == pytest.approx(abs(z), rel=rel), (s, p, name)
                assert amp < abs(z) or s in S.PROBED
                assert lag_err(lag, math.degrees(-np.angle(z)) % 360.0,
                               180.0 if o == 0.5 else 360.0) < (1e-6 if rel < 1e-3 else 0.2)
                assert v[f'{p}_{name}'][2] == o
            if s in S.PROBED:
                assert v[f'{p}_gap_v'][0] == pytest.approx(V0 + SENS * np.mean(sig[:-1]),
                                                           abs=1e-9)
        if s in S.PROBED:
            ix, iy = DISPLACEMENT_STATIONS[s]
            assert v['centerline_x'][0] == pytest.approx(MOTION[s]['dc'][0], abs=1e-12)
            assert v['centerline_y'][0] == pytest.approx(MOTION[s]['dc'][1], abs=1e-12)
    motion = [r for r in out if isinstance(r, S.MotionReport)][-1]
    classes = {st.suffix: dict(st.values) for st in motion.statuses}
    assert classes['disk_1 motion']['motion'] == 'period-2'         # the 0.5X line


def test_gap_and_speed_change_restart_the_windows_the_trend_rides_through_the_ramp():
    blocks = synthetic_blocks(40)
    sa = S.StreamAnalyzer(values(), timing=False)
    out = sa.push_waveforms(blocks[:20])
    assert sa.stats['restarts'] == 0 and sa.window.ref_rpm == RPM
    out += sa.push_waveforms(blocks[21:30])               # block 20 lost
    assert sa.stats['gaps'] == 1 and sa.stats['restart: gap in the samples (dropped block)'] == 1
    gap = (blocks[19][0][-1], blocks[21][0][0])
    trends = [r for r in out if isinstance(r, S.Trend) and r.station == 'disk_1']
    # no trend window straddles the gap: after it, the first closes 2 revolutions in
    assert all(r.t < gap[0] or r.t - 2 * 60.0 / RPM > gap[1] - 1e-9 for r in trends)
    specs = [r for r in out if isinstance(r, S.Spectrum) and r.t > gap[1]]
    assert specs, 'spectra again after the restart'
    # a speed change beyond the tolerance (the speed channel): the spectrum windows restart
    faster = [(t, a, r * 1.05, q, c) for t, a, r, q, c in blocks[30:40]]
    more = sa.push_waveforms(faster)
    assert sa.stats['restart: speed change'] == 1 and sa.stats['gaps'] == 1
    assert sa.window.ref_rpm == pytest.approx(1.05 * RPM)
    # the trend goes on across it: a window per revolution (its own key pulses, the crossing
    # between the blocks too), the spectra only once the window has 5 pulses again
    trend = [r.t for r in more if isinstance(r, S.Trend) and r.station == 'disk_1']
    np.testing.assert_allclose(np.diff(trend), 60.0 / RPM, rtol=1e-9)
    assert len(trend) == 10
    first_spec = min(r.t for r in more if isinstance(r, S.Spectrum))
    assert first_spec > blocks[30][0][0] + 4 * 60.0 / RPM
    assert sa.push_waveforms(faster[:3]) == []                    # late: dropped
    assert sa.stats['late_blocks'] == 3


def test_parameters_inputs_and_errors():
    from rod_rotor_sim.nodes import ros_params as RP
    runtime = {n for n, s in RP.ANALYZER_SCHEMA.items() if s.runtime}
    assert runtime == set(S.RUNTIME), 'the stream applies every runtime parameter'
    with pytest.raises(ValueError, match='missing parameter'):
        S.StreamAnalyzer({'window_revs': 32})
    sa = S.StreamAnalyzer(values())
    with pytest.raises(ValueError, match='not changeable'):
        sa.set_values({'window_revs': 8})
    sa.set_values({'trend_every_revs': 3})
    assert sa.values['trend_every_revs'] == 3
    with pytest.raises(ValueError, match=r'q \(5, 11\)'):
        sa.push_waveform(np.arange(5.0), np.arange(5.0), np.ones(5), np.zeros((5, 11)),
                         np.zeros(5))
    with pytest.raises(ValueError, match='no probe stream'):
        sa.push_probes('disk_1', [0.0], [[0.0, 0.0, 0.0]])
    assert sa.push_waveform([0.0], [0.0], [1.0], np.zeros((1, 12)), [0.0]) == []
    assert sa.stats['blocks'] == 0                   # a block of one sample is not counted
    # probe samples not newer than the newest kept are dropped
    sa.push_probes('bearing_a', [1.0, 2.0, 2.0, 1.5, 3.0], np.zeros((5, 3)))
    assert sa.probes['bearing_a'].t.tolist() == [1.0, 2.0, 3.0]
    assert sa.stats['probe_late'] == 2


def test_analyzer_process_gives_the_in_process_results_in_push_order(rotor_blocks):
    blocks, probes = rotor_blocks
    pieces = [(i, i + 13) for i in range(0, 60, 13)]

    def probes_of(i, j):
        t0, t1 = blocks[i][0][0], blocks[j - 1][0][-1]
        return {b: (t[(t >= t0) & (t <= t1)], v[(t >= t0) & (t <= t1)])
                for b, (t, v) in probes.items()}
    sa = S.StreamAnalyzer(values(), timing=False)
    ref = []
    for n, (i, j) in enumerate(pieces):
        if n == 2:
            sa.set_values({'trend_every_revs': 2})
        for b, (t, v) in probes_of(i, j).items():
            ref.append(sa.push_probes(b, t, v))
        ref[-1] = ref[-1] + sa.push_waveforms(blocks[i:j])
    got = []
    with S.AnalyzerProcess(values()) as ap:
        for n, (i, j) in enumerate(pieces):
            if n == 2:
                ap.set_values({'trend_every_revs': 2})
            ap.push(probes_of(i, j), blocks[i:j])
        got.append(ap.results())                       # the first, while the rest runs
        rest = ap.close()
    assert ap.stats == dict(sa.stats)
    flat_ref = [r for group in ref for r in group]
    assert_same(got[0] + rest, flat_ref, rel=0)
    # encoded in the child (what the offline engine would write)
    with S.AnalyzerProcess(values(), encode=_kind_and_time) as ap:
        for i, j in pieces[:2]:
            ap.push(probes_of(i, j), blocks[i:j])
        enc = ap.close()
    assert enc == [_kind_and_time(r) for r in flat_ref[:len(enc)]] and len(enc) > 100
    ap = S.AnalyzerProcess(values())
    with pytest.raises(ValueError, match='not changeable'):
        ap.set_values({'window_revs': 8})
    ap.push({'disk_1': ([0.0], [[0.0, 0.0, 0.0]])})
    with pytest.raises(RuntimeError, match='no probe stream'):
        ap.results()
    ap.close()


def _kind_and_time(r):
    return type(r).__name__, r.t
