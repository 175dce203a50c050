"""The standard CM displays (analysis/displays.py, recording/series.py, ``rod-rotor-sim plot``):
each display's numbers on synthetic signals with known 1X/2X/0.5X amplitude and phase lag and
known forward/reverse whirl content, the loaders (npz compressed or not, csv, MCAP) and the CLI.
"""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from rod_rotor_sim.analysis import displays as D
from rod_rotor_sim.params.vocabulary import DOF_NAMES

C = 195e-6


def _ramp(t, rpm0, rpm1, t_end):
    """Angle [rad] and speed [rpm] of a linear speed ramp from rpm0 to rpm1 over t_end."""
    w0, w1 = rpm0 * math.pi / 30, rpm1 * math.pi / 30
    rate = (w1 - w0) / t_end
    return w0 * t + 0.5 * rate * t * t, (w0 + rate * t) * 30 / math.pi


def _columns(t, angle, rpm, dofs):
    """A record in the layout of ``simulate --out x.npz`` (q [m], q/c, t, angle, speed_rpm)."""
    d = {'t': t, 'angle': angle, 'speed_rpm': rpm}
    for n in DOF_NAMES:
        d[n] = dofs.get(n, np.zeros_like(t))
    for n in DOF_NAMES:
        d[n + '_dimless'] = d[n] / (C if not n.startswith('th') else 1.0)
    return d


def test_revolution_vectors_recover_known_orders_and_lag():
    rpm = 1800.0
    t = np.arange(0, 2.0, 1 / 20000)
    theta = rpm * math.pi / 30 * t
    a1, p1, a2, p2, a05, p05 = 40e-6, 70.0, 7e-6, 200.0, 11e-6, 30.0
    s = (5e-6 + a1 * np.cos(theta - math.radians(p1)) + a2 * np.cos(2 * theta - math.radians(p2))
         + a05 * np.cos(0.5 * theta - math.radians(p05)))
    keys = D.keyphasor_from_angle(t, theta)
    assert np.allclose(np.diff(keys), 60 / rpm, rtol=1e-9)
    rv = D.revolution_vectors(t, s, keys)
    assert len(rv) == len(keys) - 2 >= 50
    assert np.allclose(np.abs(rv.x1), a1, rtol=1e-6)
    assert np.allclose(D.lag_deg(rv.x1), p1, atol=1e-4)
    assert np.allclose(np.abs(rv.x2), a2, rtol=1e-5)
    assert np.allclose(D.lag_deg(rv.x2), p2, atol=1e-3)
    ok = np.isfinite(rv.x05)
    assert ok.all()
    assert np.allclose(np.abs(rv.x05[ok]), a05, rtol=1e-5)
    # 0.5X phase is defined from the first key of the pair: it alternates by 180 deg
    assert np.allclose(D.lag_deg(rv.x05[0::2][:5]), p05, atol=1e-3)
    assert np.allclose(D.lag_deg(rv.x05[1::2][:5]), p05 + 180.0, atol=1e-3)
    assert np.allclose(rv.mean, 5e-6, atol=1e-9)
    assert np.allclose(rv.rpm, rpm, rtol=1e-9)
    # direct pk-pk of the unfiltered signal: between the sum of amplitudes and 2 (a1 + a2 + a05)
    assert np.all(rv.direct_pp <= 2 * (a1 + a2 + a05) * 1.0001)
    assert np.all(rv.direct_pp > 2 * a1)


def test_revolution_means_and_window_means_equal_the_window_by_window_means():
    # the centerline's DC per revolution without the order vectors, and every window's mean
    # in one reduction: the same sums as numpy's mean of each window, bit for bit
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.5, 1.5, 100000)) * 2e-5         # uneven sampling
    theta = 2 * math.pi * (25.0 * t + 4.0 * t ** 2)             # a run-up
    x = 2e-5 * np.cos(theta) + 3e-6 + 1e-7 * rng.standard_normal(t.size)
    y = 2e-5 * np.sin(theta) - 1e-6
    keys = D.keyphasor_from_angle(t, theta)
    for w in (1, 2, 8):
        rx, ry = (D.revolution_vectors(t, s, keys, window_revs=w) for s in (x, y))
        t0, t1, rpm, (mx, my) = D.revolution_means(t, (x, y), keys, window_revs=w)
        assert len(mx) == len(rx) > 20
        for a, b in ((t0, rx.t0), (t1, rx.t1), (rpm, rx.rpm), (mx, rx.mean), (my, ry.mean)):
            assert np.array_equal(a, b)
        v = np.column_stack((x, y))[:len(x) // 64 * 64]
        ref = np.array([v[i * 64:(i + w) * 64].mean(axis=0) for i in range(len(v) // 64 - w + 1)])
        assert np.array_equal(D._window_means(v, 64, w), ref)
    assert np.allclose(D.revolution_means(t, (x,), keys)[3][0], 3e-6, atol=3e-7)


def test_uniform_spline_equals_scipys_not_a_knot_cubic_spline():
    # the key-time interpolation of revolution_vectors: NumPy, checked against SciPy
    from scipy.interpolate import CubicSpline
    rng = np.random.default_rng(7)
    for n in (4, 5, 6, 37, 2000):
        x = np.arange(n, dtype=float)
        y = np.column_stack([np.cumsum(0.028 + 1e-3 * rng.standard_normal(n)),
                             np.sin(0.7 * x) + rng.standard_normal(n)])
        xq = np.concatenate([np.linspace(-1.5, n + 0.5, 3001), x, rng.uniform(0, n - 1, 500)])
        ref = CubicSpline(x, y)(xq)
        got = D.uniform_spline(y, xq)
        assert got.shape == ref.shape
        assert np.max(np.abs(got - ref)) <= 1e-13 * np.max(np.abs(y)), n
        np.testing.assert_allclose(D.uniform_spline(y[:, 1], xq), ref[:, 1], rtol=0,
                                   atol=1e-13 * np.max(np.abs(y[:, 1])))
    # n = 4 with not-a-knot at both ends is the one cubic through the four points
    c = np.array([0.3, -1.0, 0.25, 0.125])
    xq = np.linspace(-1, 4, 11)
    np.testing.assert_allclose(D.uniform_spline(np.polyval(c, np.arange(4.0)), xq),
                               np.polyval(c, xq), rtol=1e-13, atol=1e-13)
    with pytest.raises(ValueError):
        D.uniform_spline(np.arange(3.0), [0.5])


def test_hann_tracking_filter_rejects_whip_and_stays_exact_on_orders():
    t = np.arange(0, 3.0, 1 / 20000)
    theta = 2 * math.pi * 30.0 * t
    a1, p1 = 10e-6, 40.0
    clean = a1 * np.cos(theta - math.radians(p1)) + 4e-6 * np.cos(0.5 * theta)
    whip = 200e-6 * np.cos(0.437 * theta + 0.3)          # 20x the 1X, non-synchronous
    keys = D.keyphasor_from_angle(t, theta)
    rv = D.revolution_vectors(t, clean, keys, window_revs=8)
    assert np.allclose(np.abs(rv.x1), a1, rtol=1e-6)
    assert np.allclose(D.lag_deg(rv.x1), p1, atol=1e-4)
    assert np.allclose(np.abs(rv.x05), 4e-6, rtol=1e-5)
    ref = a1 * np.exp(-1j * math.radians(p1))
    err2 = np.max(np.abs(D.revolution_vectors(t, clean + whip, keys).x1 - ref))
    err8 = np.max(np.abs(D.revolution_vectors(t, clean + whip, keys, window_revs=8).x1 - ref))
    # Hann sidelobe 4.5 bins off: ~0.4 % of the whip line, against ~9 % for 2 revolutions
    assert err8 < 0.1 * a1 and err2 > 10 * err8


def test_lag_convention_matches_the_analyzer_order_fit():
    """Same definition as analysis.spectra.order_amplitude_phase (the analyzer's orders topic)."""
    from rod_rotor_sim.analysis.spectra import order_amplitude_phase
    t = np.linspace(0, 1.0, 40001)
    theta = 2 * math.pi * 31.0 * t + 0.4
    s = 3.0 * np.cos(theta - math.radians(123.0))
    keys = D.keyphasor_from_angle(t, theta)
    ref = order_amplitude_phase(t, s, keys, orders=(1.0,)).as_dict()[1.0]
    rv = D.revolution_vectors(t, s, keys)
    assert abs(np.mean(np.abs(rv.x1)) - ref[0]) < 1e-5 * ref[0]   # linear resampling error
    assert abs(D.lag_deg(np.mean(rv.x1)) - np.mod(ref[1], 360)) < 1e-3


def test_bode_on_a_ramp_tracks_a_known_resonance():
    """1X vector of a single-degree resonance driven through its critical on a run-up: the Bode
    data (amplitude and lag per speed bin) follow the closed-form response.
    """
    t = np.arange(0, 12.0, 1 / 8000)
    theta, rpm = _ramp(t, 300.0, 3300.0, 12.0)
    wn, zeta, e = 1800.0, 0.05, 10e-6
    r = rpm / wn
    h = r ** 2 / (1 - r ** 2 + 2j * zeta * r)          # unbalance response / e
    # quasi-steady response: x = Re(e h e^{i theta}); lag = -arg(h)
    x = (e * h * np.exp(1j * theta)).real
    rv = D.revolution_vectors(t, x, D.keyphasor_from_angle(t, theta))
    b = D.bin_by_speed(rv, 50.0)
    rr = b.rpm / wn
    hb = rr ** 2 / (1 - rr ** 2 + 2j * zeta * rr)
    assert np.max(np.abs(np.abs(b.vec) - e * np.abs(hb))) < 0.02 * e * np.abs(hb).max()
    lag_ref = np.mod(-np.degrees(np.angle(hb)), 360)
    near = np.abs(rr - 1) > 0.05                       # the phase moves fastest at the critical
    assert np.max(np.abs(D.lag_deg(b.vec)[near] - lag_ref[near])) < 3.0
    assert abs(b.rpm[np.argmax(np.abs(b.vec))] - wn) < 60.0
    # lag passes 90 deg at the critical, 180 above it
    assert abs(np.interp(90.0, D.lag_deg(b.vec)[b.rpm < 3000], b.rpm[b.rpm < 3000]) - wn) < 30


def test_amplitude_units_and_conventions():
    assert D.scale_amplitude(25.4e-6, 'mil', '0-pk') == pytest.approx(1.0)
    assert D.scale_amplitude(25.4e-6, 'mil', 'pp') == pytest.approx(2.0)
    assert D.scale_amplitude(10e-6, 'um', 'pp') == pytest.approx(20.0)
    assert D.amplitude_label('mil', '0-pk') == 'mil 0-pk'
    assert D.amplitude_label('um', 'pp') == 'µm pk-pk'


def test_probe_signal_and_gap_voltages_invert_the_rigs_probe_model():
    from rod_rotor_sim.nodes.probes import ProbePair
    # shaft moving straight up (toward top dead centre) approaches both 45-deg probes
    assert D.probe_signal(0.0, -1.0, 45.0) == pytest.approx(math.cos(math.radians(45)))
    assert D.probe_signal(0.0, -1.0, -45.0) == pytest.approx(math.cos(math.radians(45)))
    assert D.probe_signal(1.0, 0.0, 45.0) == pytest.approx(math.sin(math.radians(45)))
    pair = ProbePair(x_angle=math.radians(40.0), y_angle=math.radians(-50.0))
    x = np.array([12e-6, -30e-6, 0.0])
    y = np.array([80e-6, 5e-6, -100e-6])
    vx, vy = pair.voltages(x, y, np.zeros(3))
    gx, gy = D.gap_to_position(vx, vy, pair.zero_voltage, pair.sensitivity, (40.0, -50.0))
    assert np.allclose(gx, x, atol=1e-12) and np.allclose(gy, y, atol=1e-12)
    # probe signal = motion toward the probe = gap decrease
    gxp, _ = pair.gaps(x, y, np.zeros(3))
    assert np.allclose(D.probe_signal(x, y, 40.0), pair.gap - gxp, atol=1e-15)


def _orbit(t, theta, rf, rb, beta=0.3, phase=0.0):
    """Orbit with forward radius rf and reverse radius rb in z = y + i x (forward = rotation)."""
    z = rf * np.exp(1j * (theta + phase)) + rb * np.exp(-1j * (theta + beta))
    return z.imag, z.real          # x, y


def test_full_spectrum_forward_and_reverse_lines():
    t = np.arange(0, 1.0, 1 / 10000)
    rpm = 2400.0
    theta = rpm * math.pi / 30 * t
    rf, rb = 30e-6, 12e-6
    x, y = _orbit(t, theta, rf, rb)
    # plus a forward subsynchronous whirl at 0.45X (oil whip/whirl signature)
    zw = 8e-6 * np.exp(1j * 0.45 * theta)
    x, y = x + zw.imag, y + zw.real
    keys = D.keyphasor_from_angle(t, theta)
    fwd, rev = D.forward_reverse(x, y, keys, t)
    assert fwd == pytest.approx(rf, rel=2e-3) and rev == pytest.approx(rb, rel=5e-3)
    wins = D.spectrum_windows(t, keys, x, y, revs=20, full=True)
    assert len(wins) >= 1
    w = wins[0]
    f1 = rpm / 60
    k_f = np.argmin(np.abs(w.freq_hz - f1))
    k_r = np.argmin(np.abs(w.freq_hz + f1))
    k_w = np.argmin(np.abs(w.freq_hz - 0.45 * f1))
    assert w.amp[k_f] == pytest.approx(rf, rel=0.02)
    assert w.amp[k_r] == pytest.approx(rb, rel=0.02)
    assert w.amp[np.argmin(np.abs(w.freq_hz + 0.45 * f1))] < 0.1 * 8e-6   # no reverse whip
    assert w.amp[k_w] > 0.5 * 8e-6
    # a straight-line (x only) vibration is half forward, half reverse
    fl, rl = D.forward_reverse(10e-6 * np.cos(theta), 0 * t, keys, t)
    assert fl == pytest.approx(5e-6, rel=1e-4) and rl == pytest.approx(5e-6, rel=1e-4)


def test_half_spectrum_cascade_windows():
    t = np.arange(0, 20.0, 1 / 4000)
    theta, rpm = _ramp(t, 1200.0, 3600.0, 20.0)
    s = 20e-6 * np.cos(theta) + 6e-6 * np.cos(2 * math.pi * 25.0 * t)   # fixed 25 Hz line
    keys = D.keyphasor_from_angle(t, theta)
    wins = D.spectrum_windows(t, keys, s, revs=8)
    assert len(wins) > 10
    resolved = 0
    for w in wins:
        f1 = w.rpm / 60
        if abs(25.0 - f1) < 3 * f1 / 8:         # 8 revolutions resolve 1/8 order (Hann: 2 bins)
            continue
        resolved += 1
        assert w.amp[np.argmin(np.abs(w.freq_hz - f1))] == pytest.approx(20e-6, rel=0.05)
        assert w.amp[np.argmin(np.abs(w.freq_hz - 25.0))] == pytest.approx(6e-6, rel=0.3)
    assert resolved > 10
    assert wins[-1].rpm > wins[0].rpm + 1500


def test_centerline_from_dc_position_and_gap_voltages():
    from rod_rotor_sim.nodes.probes import ProbePair
    t = np.arange(0, 1.0, 1 / 10000)
    theta = 2 * math.pi * 30 * t
    x0, y0 = 40e-6, 90e-6                           # journal below and toward +x (attitude)
    x = x0 + 15e-6 * np.cos(theta)
    y = y0 + 15e-6 * np.sin(theta)
    keys = D.keyphasor_from_angle(t, theta)
    cl = D.centerline(t, x, y, keys, C)
    assert np.allclose(cl.x, x0, atol=1e-10) and np.allclose(cl.y, y0, atol=1e-10)
    assert np.allclose(cl.eccentricity, math.hypot(x0, y0) / C)
    assert np.allclose(cl.attitude_deg, math.degrees(math.atan2(x0, y0)))
    pair = ProbePair()
    vx, vy = pair.voltages(x, y, theta)
    gx, gy = D.gap_to_position(vx, vy, pair.zero_voltage, pair.sensitivity)
    cl2 = D.centerline(t, gx, gy, keys, C)
    assert np.allclose(cl2.x, x0, atol=1e-10) and np.allclose(cl2.y, y0, atol=1e-10)


def test_orbit_window_keyphasor_marks_and_1x_filter():
    t = np.arange(0, 0.5, 1 / 20000)
    theta = 2 * math.pi * 35 * t
    x, y = _orbit(t, theta, 20e-6, 5e-6, phase=0.7)
    keys = D.keyphasor_from_angle(t, theta)
    ow = D.orbit_window(t, x, y, keys, revs=3)
    assert len(ow.keys) == 4 and np.allclose(ow.keys, keys[-4:])
    assert np.allclose(ow.x1, ow.x, atol=1e-9) and np.allclose(ow.y1, ow.y, atol=1e-9)
    z = 20e-6 * np.exp(1j * 0.7) + 5e-6 * np.exp(-1j * 0.3)      # position at theta = 2 pi n
    assert np.allclose(ow.kx, z.imag, atol=1e-9) and np.allclose(ow.ky, z.real, atol=1e-9)


def test_bin_by_speed_averages_vectors():
    rv = D.RevolutionVectors(np.arange(4.0), np.arange(1.0, 5.0),
                             np.array([1001, 1004, 1012, 1018.]),
                             np.ones(4), np.zeros(4), np.array([1, 1j, 2, 2j]), np.zeros(4),
                             np.zeros(4))
    b = D.bin_by_speed(rv, 10.0)
    assert np.allclose(b.rpm, [1002.5, 1015.0]) and list(b.count) == [2, 2]
    assert np.allclose(b.vec, [(1 + 1j) / 2, (2 + 2j) / 2])
    assert len(D.bin_by_speed(rv, 0.0).vec) == 4


def test_unbalance_response_of_the_rotor_is_forward_whirl():
    """Direction convention against the physics: the disks' 1X response to unbalance is forward
    (and the journals' too, below the first critical).
    """
    from rod_rotor_sim.params import load_config
    from rod_rotor_sim.rotor import Simulation
    p = load_config('config/paper_rotor.yaml', {'bearing.model': 'fast', 'speed_rpm': 1200.0})
    sim = Simulation(p, steps_per_rev=64, initial_state='static')
    sim.advance(64 * 150)
    b = sim.advance(64 * 40)
    keys = D.keyphasor_from_angle(b.t, b.angle)
    for ix, iy in ((2, 3), (0, 1)):
        fwd, rev = D.forward_reverse(b.q[:, ix], b.q[:, iy], keys, b.t)
        assert fwd > 3 * rev


# ------------------------------------------------------------------------------ loaders and CLI

def _synthetic_run(path, compressed=True):
    t = np.arange(0, 3.0, 1 / 6000)
    theta, rpm = _ramp(t, 900.0, 2100.0, 3.0)
    xa, ya = _orbit(t, theta, 30e-6, 10e-6)
    x1, y1 = _orbit(t, theta, 100e-6, 0.0)
    d = _columns(t, theta, rpm, {'xA': xa + 20e-6, 'yA': ya + 60e-6, 'xB': xa, 'yB': ya,
                                 'xO1': x1, 'yO1': y1, 'xO2': -x1, 'yO2': -y1})
    (np.savez_compressed if compressed else np.savez)(path, events=np.zeros(0), **d)
    return d


def test_loader_reads_npz_compressed_uncompressed_and_csv(tmp_path):
    from rod_rotor_sim.recording.series import SeriesError, load_record
    d = _synthetic_run(tmp_path / 'a.npz', True)
    _synthetic_run(tmp_path / 'b.npz', False)
    cols = list(d)
    np.savetxt(tmp_path / 'c.csv', np.column_stack([d[c] for c in cols]), delimiter=',',
               header=','.join(cols), comments='', fmt='%.12g')
    recs = [load_record(tmp_path / n) for n in ('a.npz', 'b.npz', 'c.csv')]
    for r in recs:
        assert r.clearance == pytest.approx(C, rel=1e-6)
        assert np.allclose(r.stations['bearing_a'][1], d['yA'], atol=1e-15)
        assert np.allclose(r.keyphasor, recs[0].keyphasor, atol=1e-9)
        assert len(r.keyphasor) > 50
    with pytest.raises(SeriesError, match='no such file'):
        load_record(tmp_path / 'missing.npz')
    np.savez(tmp_path / 'bad.npz', foo=np.zeros(3))
    with pytest.raises(SeriesError, match='not a simulate output'):
        load_record(tmp_path / 'bad.npz')


def _write_mcap(path, d, probes=True):
    """A log as the rig records it: waveform blocks, probe voltages, keyphasor, parameters."""
    from rclpy.serialization import serialize_message
    from geometry_msgs.msg import Vector3Stamped
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterValue
    from sensor_msgs.msg import PointCloud2, PointField, TimeReference

    from rod_rotor_sim import recording
    from rod_rotor_sim.nodes.probes import ProbePair
    w = recording.Rosbag2McapWriter(path)
    for topic, ty in (('/rotor/waveform', 'sensor_msgs/msg/PointCloud2'),
                      ('/rotor/keyphasor', 'sensor_msgs/msg/TimeReference'),
                      ('/rotor/bearing_a/probes', 'geometry_msgs/msg/Vector3Stamped'),
                      ('/parameter_events', 'rcl_interfaces/msg/ParameterEvent')):
        w.add_topic(topic, ty, [recording.qos_dict()])
    t0 = 1_700_000_000_000_000_000
    ev = ParameterEvent(node='/rotor/rotor_simulator')
    for name, val in (('bearing.clearance', 2.0 * C), ('probes.x_angle_deg', 45.0),
                      ('probes.y_angle_deg', -45.0)):
        pv = ParameterValue(type=3, double_value=val)
        ev.new_parameters.append(Parameter(name=name, value=pv))
    w.write('/parameter_events', serialize_message(ev), t0)
    fields = ['t', 'angle', 'speed_rpm'] + list(DOF_NAMES) + ['contact']
    table = np.column_stack([d[f] if f in d else np.zeros_like(d['t']) for f in fields])
    n = len(table)
    for i in range(0, n, 256):
        blk = table[i:i + 256]
        m = PointCloud2()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(blk[0, 0] * 1e9), 10 ** 9)
        m.height, m.width = 1, len(blk)
        m.fields = [PointField(name=f, offset=8 * j, datatype=PointField.FLOAT64, count=1)
                    for j, f in enumerate(fields)]
        m.point_step, m.row_step = 8 * len(fields), 8 * len(fields) * len(blk)
        m.data = np.ascontiguousarray(blk).tobytes()
        w.write('/rotor/waveform', serialize_message(m), t0 + int(blk[-1, 0] * 1e9))
    for k in D.keyphasor_from_angle(d['t'], d['angle']):
        m = TimeReference()
        m.time_ref.sec, m.time_ref.nanosec = divmod(int(round(k * 1e9)), 10 ** 9)
        w.write('/rotor/keyphasor', serialize_message(m), t0 + int(k * 1e9))
    if probes:
        pair = ProbePair()
        vx, vy = pair.voltages(d['xA'], d['yA'], d['angle'])
        for i in range(0, n, 6):         # 1 kHz
            m = Vector3Stamped()
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(round(d['t'][i] * 1e9)),
                                                                10 ** 9)
            m.vector.x, m.vector.y, m.vector.z = float(vx[i]), float(vy[i]), pair.zero_voltage
            w.write('/rotor/bearing_a/probes', serialize_message(m), t0 + int(d['t'][i] * 1e9))
    w.finish()


def test_loader_reads_the_rigs_mcap_like_the_npz(tmp_path):
    from rod_rotor_sim.recording.series import load_record
    d = _synthetic_run(tmp_path / 'a.npz')
    _write_mcap(tmp_path / 'a.mcap', d)
    rn, rm = load_record(tmp_path / 'a.npz'), load_record(tmp_path / 'a.mcap')
    assert rm.clearance == pytest.approx(2 * C)          # from the parameter declaration
    assert np.allclose(rm.t, rn.t) and np.allclose(rm.keyphasor, rn.keyphasor, atol=2e-9)
    for s in ('bearing_a', 'disk_1'):
        assert np.allclose(rm.stations[s][0], rn.stations[s][0], atol=1e-15)
    tg, vx, vy, v0 = rm.gap['bearing_a']
    gx, gy = D.gap_to_position(vx, vy, v0, rm.sensitivity, rm.probe_angles_deg)
    cl = D.centerline(tg, gx, gy, rm.keyphasor, rm.clearance)
    assert np.allclose(cl.x, 20e-6, atol=0.3e-6) and np.allclose(cl.y, 60e-6, atol=0.3e-6)


def _csv(path):
    from rod_rotor_sim.recording.series import read_csv_table
    return read_csv_table(path)


class _Result:
    def __init__(self, returncode, stderr):
        self.returncode, self.stderr = returncode, stderr


def _plot(*args, subprocess_run=False):
    """``rod-rotor-sim plot ARGS``: in process (fast), or as the real command line."""
    argv = ['plot', *map(str, args)]
    if subprocess_run:
        return subprocess.run([sys.executable, '-m', 'rod_rotor_sim.cli', *argv],
                              capture_output=True, text=True, timeout=120)
    import contextlib
    import io

    from rod_rotor_sim.cli import main
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:          # argparse errors
            code = exc.code
    return _Result(code, err.getvalue())


def test_plot_cli_every_kind_writes_png_and_csv(tmp_path):
    _synthetic_run(tmp_path / 'run.npz')
    for kind in ('bode', 'polar', 'cascade', 'waterfall', 'full-spectrum', 'centerline', 'orbit',
                 'trend'):
        st = 'bearing_a'
        r = _plot(tmp_path / 'run.npz', '--kind', kind, '--station', st, '--out', tmp_path / 'o',
                  '--csv')
        assert r.returncode == 0, r.stderr
        assert (tmp_path / 'o' / f'{kind}_{st}.png').stat().st_size > 1000
        assert (tmp_path / 'o' / f'{kind}_{st}.csv').exists()
    # Bode numbers: X probe at +45 deg sees the forward 30 um + reverse 10 um orbit
    a = _csv(tmp_path / 'o' / 'bode_bearing_a.csv')
    theta = np.linspace(0, 2 * np.pi, 721)
    xa, ya = _orbit(theta, theta, 30e-6, 10e-6)
    sx = D.probe_signal(xa, ya, 45.0)
    vec = 2 / 720 * np.sum(sx[:-1] * np.exp(-1j * theta[:-1]))
    assert np.allclose(a['X_1X_um_pp'], 2e6 * abs(vec), rtol=1e-3)
    assert np.allclose(a['X_1X_lag_deg'], D.lag_deg(vec), atol=0.2)
    assert a['rpm'].min() < 1000 and a['rpm'].max() > 2000
    cl = _csv(tmp_path / 'o' / 'centerline_bearing_a.csv')
    assert np.allclose(cl['x_um'], 20.0, atol=1e-3) and np.allclose(cl['y_um'], 60.0, atol=1e-3)
    r = _plot(tmp_path / 'run.npz', '--kind', 'bode', '--station', 'disk_1', '--units', 'mil',
              '--amplitude', '0-pk', '--out', tmp_path / 'o', '--csv')
    assert r.returncode == 0, r.stderr
    b = _csv(tmp_path / 'o' / 'bode_disk_1.csv')
    # disk 1: pure forward circle of radius 100 um -> each probe sees 100 um 0-pk
    assert np.allclose(b['X_1X_mil_0pk'], 100 / 25.4, rtol=1e-3)
    r = _plot(tmp_path / 'run.npz', '--kind', 'bode', '--station', 'disk_1', '--filter-revs', 8,
              '--out', tmp_path / 'h', '--csv')
    assert r.returncode == 0, r.stderr
    h = _csv(tmp_path / 'h' / 'bode_disk_1.csv')
    assert np.allclose(h['X_1X_um_pp'], 200.0, rtol=2e-3)       # Hann filter: same 1X


def test_plot_cli_mcap_and_bad_input(tmp_path):
    d = _synthetic_run(tmp_path / 'run.npz')
    _write_mcap(tmp_path / 'run.mcap', d)
    r = _plot(tmp_path / 'run.mcap', '--kind', 'centerline', '--out', tmp_path / 'm', '--csv',
              subprocess_run=True)
    assert r.returncode == 0, r.stderr
    cl = _csv(tmp_path / 'm' / 'centerline_bearing_a.csv')
    assert np.allclose(cl['eccentricity'], math.hypot(20e-6, 60e-6) / (2 * C), atol=2e-3)
    for args, what in (((tmp_path / 'nope.npz', '--kind', 'bode'), 'no such file'),
                       ((tmp_path / 'run.npz', '--kind', 'centerline', '--station', 'disk_1'),
                        'journal bearings'),
                       ((tmp_path / 'run.npz', '--kind', 'bode', '--filter-revs', '0'),
                        'must be >= 1')):
        r = _plot(*args, '--out', tmp_path / 'm', subprocess_run=True)
        assert r.returncode == 2
        assert what in r.stderr and 'Traceback' not in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1


def test_trend_envelope_keeps_every_excursion_in_time_order():
    from rod_rotor_sim.analysis.display_figures import envelope
    rng = np.random.default_rng(2)
    t = np.arange(128_500) * 0.028                   # an hour's revolutions
    y = rng.standard_normal(t.size)
    y[5000:5500] = np.nan                            # whole groups of NaN: left out
    y[77_777], y[3] = 9.0, -9.0                      # single-revolution excursions
    tt, yy = envelope(t, y, points=2000)
    assert len(tt) <= 2000 and np.all(np.diff(tt) > 0)
    assert yy.max() == 9.0 and yy.min() == -9.0 and not np.isnan(yy).any()
    assert np.array_equal(yy, y[np.searchsorted(t, tt)])          # samples, not averages
    # every group's extremes are drawn: the envelope of the drawn points is the signal's
    k = -(-t.size // 1000)                          # samples per group
    for g in (0, 17, -(-t.size // k) - 1):
        seg = y[g * k:(g + 1) * k]
        inside = yy[(tt >= t[g * k]) & (tt <= t[min((g + 1) * k, t.size) - 1])]
        assert inside.max() == np.nanmax(seg) and inside.min() == np.nanmin(seg)
    t9, y9 = envelope(t[:10], y[:10])
    assert np.array_equal(t9, t[:10]) and np.array_equal(y9, y[:10])


def test_plot_imports_neither_scipy_nor_pyplot(tmp_path):
    # 0.5 + 0.03 CPU-s of a 1.5-s target (issue 21): the displays' spline is NumPy's, the
    # figures matplotlib.figure's; a module that brings either back fails here
    _synthetic_run(tmp_path / 'run.npz')
    code = ('import sys; from rod_rotor_sim.cli import plot\n'
            f'for k in ("trend", "bode", "centerline", "orbit"):\n'
            f'    assert plot.main([{str(tmp_path / "run.npz")!r}, "--kind", k, "--out", '
            f'{str(tmp_path / "o")!r}]) == 0\n'
            'bad = sorted(m for m in sys.modules if m.split(".")[0] == "scipy"\n'
            '             or m == "matplotlib.pyplot")\n'
            'assert not bad, bad\n')
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert (tmp_path / 'o' / 'trend_bearing_a.png').stat().st_size > 1000
