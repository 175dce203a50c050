"""The analyzer's live trends (``analysis/<station>/trend``): direct, gap voltage, DC position,
0.5X/1X/2X vectors and the centerline, per X/Y probe.

In-process tests feed the analyzer's callbacks synthetic waveform blocks and probe messages
with a known 1X/2X amplitude and phase lag and a known DC gap, and compare the published values
with those numbers; the DDS test compares the live trend of the real rig with an independent
least-squares order fit of the probe and displacement samples the test itself receives.
"""
from __future__ import annotations

import array
import math
import signal

import numpy as np
import pytest
from conftest import console_script

pytestmark = pytest.mark.ros

RPM = 2400.0
F = RPM / 60.0                      # 40 Hz
S = 7.87e3                          # V/m (API 670)
V0 = -S * 1.27e-3                   # probe output with the journal centred [V]
FS_PROBE = 1000.0                   # 25 probe samples per revolution
SPR = 256                           # waveform samples per revolution
# what the X and Y probes see (motion toward the probe [m]): DC, 1X and 2X (0-pk, lag deg)
TRUE = {'X': dict(dc=12e-6, a1=20e-6, lag1=40.0, a2=4e-6, lag2=250.0),
        'Y': dict(dc=-30e-6, a1=15e-6, lag1=130.0, a2=2e-6, lag2=10.0)}
DISK = {'X': dict(dc=-5e-6, a1=150e-6, lag1=300.0, a2=1e-6, lag2=90.0),
        'Y': dict(dc=40e-6, a1=120e-6, lag1=30.0, a2=3e-6, lag2=200.0)}
PROBE_DEG = {'X': 45.0, 'Y': -45.0}


def probe_motion(theta, c):
    return (c['dc'] + c['a1'] * np.cos(theta - math.radians(c['lag1']))
            + c['a2'] * np.cos(2.0 * theta - math.radians(c['lag2'])))


def xy_from_probes(px, py):
    """Model x, y (y down) from the motion toward the X and Y probes (orthogonal pair)."""
    (ax, ay), (bx, by) = ((math.sin(math.radians(PROBE_DEG[p])),
                           -math.cos(math.radians(PROBE_DEG[p]))) for p in 'XY')
    return px * ax + py * bx, px * ay + py * by


def angle_of(t, rpm0=RPM, accel_rpm_s=0.0):
    """Continuous shaft angle [rad] at t [s]: constant acceleration from rpm0 at t = 0."""
    w0, a = rpm0 * math.pi / 30.0, accel_rpm_s * math.pi / 30.0
    return w0 * t + 0.5 * a * t * t


def waveform_block(t, angle, rpm, stations):
    """A simulator-style waveform PointCloud2: stations maps a DOF-pair name to (x, y)."""
    from sensor_msgs.msg import PointCloud2, PointField
    from rod_rotor_sim.nodes.common import to_stamp
    from rod_rotor_sim.params.vocabulary import DISPLACEMENT_STATIONS, DOF_NAMES
    cols = {'t': t, 'angle': angle, 'speed_rpm': rpm}
    for name in DOF_NAMES:
        cols[name] = np.zeros_like(t)
    for s, (x, y) in stations.items():
        ix, iy = DISPLACEMENT_STATIONS[s]
        cols[DOF_NAMES[ix]], cols[DOF_NAMES[iy]] = x, y
    cols['contact'] = np.zeros_like(t)
    names = list(cols)
    msg = PointCloud2()
    msg.header.stamp = to_stamp(float(t[0]))
    msg.header.frame_id = 'rotor'
    msg.height, msg.width = 1, len(t)
    msg.fields = [PointField(name=n, offset=8 * i, datatype=PointField.FLOAT64, count=1)
                  for i, n in enumerate(names)]
    msg.point_step = 8 * len(names)
    msg.row_step = msg.point_step * len(t)
    msg.is_dense = True
    msg.data = array.array('B', np.column_stack([cols[n] for n in names]).tobytes())
    return msg


class Rig:
    """Synthetic rig: one waveform block per revolution and the probe messages of bearing_a
    (1 kHz, serialised as the simulator does) with the TRUE probe motion; disk_1 moves with
    DISK.  ``feed(n)`` hands the next n revolutions to the analyzer (probes of a revolution
    after its block unless ``probes_first``).
    """

    def __init__(self, ana, accel_rpm_s=0.0, probes_first=False, drop=None, objects=False,
                 fs=FS_PROBE):
        from rod_rotor_sim.nodes.fast_publish import Vector3StampedEncoder, split_stamps
        self.ana, self.accel, self.first, self.drop = ana, accel_rpm_s, probes_first, drop
        self.enc, self.split = Vector3StampedEncoder('bearing_a/probes'), split_stamps
        self.objects, self.fs = objects, fs
        self.rev = 0
        self.t_probe = 0.0007            # probe grid not aligned with the key pulses
        self.t_wave = 1e-4

    def t_at_rev(self, n):
        """Time [s] of shaft angle 2 pi n (the key pulse n)."""
        w0, a = RPM * math.pi / 30.0, self.accel * math.pi / 30.0
        th = 2.0 * math.pi * n
        return th / w0 if a == 0 else (-w0 + math.sqrt(w0 * w0 + 2 * a * th)) / a

    def probes(self, t):
        th = angle_of(t, accel_rpm_s=self.accel)
        vx = V0 + S * probe_motion(th, TRUE['X'])
        vy = V0 + S * probe_motion(th, TRUE['Y'])
        return vx, vy

    def feed(self, n_revs):
        from geometry_msgs.msg import Vector3Stamped
        from rod_rotor_sim.nodes.common import to_stamp
        for _ in range(n_revs):
            t_end = self.t_at_rev(self.rev + 1) + 1.5 / self.fs   # a probe sample past it
            tw = np.linspace(self.t_wave, t_end, SPR, endpoint=False)
            self.t_wave = t_end
            th = angle_of(tw, accel_rpm_s=self.accel)
            rpm = RPM + self.accel * tw
            bx, by = xy_from_probes(probe_motion(th, TRUE['X']), probe_motion(th, TRUE['Y']))
            dx, dy = xy_from_probes(probe_motion(th, DISK['X']), probe_motion(th, DISK['Y']))
            block = waveform_block(tw, th, rpm, {'bearing_a': (bx, by), 'disk_1': (dx, dy)})
            k = np.arange(math.ceil(self.t_probe * self.fs - 1e-9), t_end * self.fs)
            tp = k / self.fs
            self.t_probe = tp[-1] + 1.0 / self.fs if len(tp) else self.t_probe
            if self.drop is not None:
                keep = ~self.drop(tp)
                tp = tp[keep]
            vx, vy = self.probes(tp)
            if self.objects:
                msgs = []
                for ti, x, y in zip(tp, vx, vy):
                    m = Vector3Stamped()
                    m.header.stamp, m.header.frame_id = to_stamp(float(ti)), 'bearing_a/probes'
                    m.vector.x, m.vector.y, m.vector.z = float(x), float(y), V0
                    msgs.append(m)
            else:
                sec, nsec = self.split(tp)
                msgs = self.enc.encode(sec, nsec, vx, vy, V0)
            if not self.first:
                self.ana._on_waveform(block)
            for m in msgs:
                self.ana._on_probe('bearing_a', m)
            if self.first:
                self.ana._on_waveform(block)
            self.rev += 1


@pytest.fixture
def analyzer(rclpy_context):
    from rod_rotor_sim.nodes.analyzer import AnalyzerNode
    made = []

    def make(**params):
        from rclpy.parameter import Parameter
        ana = AnalyzerNode(context=rclpy_context, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        ana.trend_msgs = {s: [] for s in ana.pub_trend}
        for s, pub in ana.pub_trend.items():
            pub.publish = ana.trend_msgs[s].append
        made.append(ana)
        return ana
    yield make
    for ana in made:
        ana.destroy_node()


def values(msg):
    """Map name -> (position, velocity, effort) of a trend message."""
    return {n: row for n, *row in zip(msg.name, msg.position, msg.velocity, msg.effort)}


def stamp_s(stamp):
    return stamp.sec + 1e-9 * stamp.nanosec


def lag_err(a, b):
    return abs((a - b + 180.0) % 360.0 - 180.0)


def assert_vectors(v, truth, rel=1e-3, deg=0.1, two_x_rel=3e-3):
    for p, c in truth.items():
        assert v[f'{p}_1X'][0] == pytest.approx(c['a1'], rel=rel), p
        assert lag_err(v[f'{p}_1X'][1], c['lag1']) < deg, (p, v[f'{p}_1X'])
        assert v[f'{p}_2X'][0] == pytest.approx(c['a2'], rel=two_x_rel), p
        assert lag_err(v[f'{p}_2X'][1], c['lag2']) < 10 * deg, (p, v[f'{p}_2X'])
        assert v[f'{p}_0.5X'][0] < 1e-3 * c['a1'], p
        assert v[f'{p}_1X'][2] == 1.0 and v[f'{p}_2X'][2] == 2.0 and v[f'{p}_0.5X'][2] == 0.5
        assert math.isnan(v[f'{p}_direct_pp'][1]) and math.isnan(v[f'{p}_direct_pp'][2])


def test_bearing_trend_from_probe_voltages_recovers_known_vectors_gap_and_centerline(analyzer):
    ana = analyzer()
    rig = Rig(ana)
    rig.feed(12)
    msgs = ana.trend_msgs['bearing_a']
    # block n holds key pulse n + 1: one message per pulse from the third (2-revolution window)
    assert len(msgs) == 12 - 2
    m = msgs[-1]
    assert m.header.frame_id == 'bearing_a'
    assert m.name == ['speed_rpm', 'X_direct_pp', 'X_gap_v', 'X_dc', 'X_0.5X', 'X_1X', 'X_2X',
                      'Y_direct_pp', 'Y_gap_v', 'Y_dc', 'Y_0.5X', 'Y_1X', 'Y_2X',
                      'centerline_x', 'centerline_y']
    v = values(m)
    assert v['speed_rpm'][0] == pytest.approx(RPM, rel=1e-9)
    # 25 probe samples per revolution, cubic reading: 1X within 0.1 %, 2X within 0.3 %
    assert_vectors(v, TRUE)
    theta = np.linspace(0, 2 * math.pi, 20001)
    for p, c in TRUE.items():
        assert v[f'{p}_gap_v'][0] == pytest.approx(V0 + S * c['dc'], abs=1e-6)
        assert v[f'{p}_dc'][0] == pytest.approx(c['dc'], abs=1e-9)
        # direct pk-pk of the samples: at most the continuous signal's, within the sampling
        pp = np.ptp(probe_motion(theta, c))
        assert 0.98 * pp < v[f'{p}_direct_pp'][0] <= pp * (1 + 1e-9)
    x, y = xy_from_probes(TRUE['X']['dc'], TRUE['Y']['dc'])
    assert v['centerline_x'][0] == pytest.approx(x, abs=1e-10)
    assert v['centerline_y'][0] == pytest.approx(y, abs=1e-10)
    # stamped at the window's end key pulse, one revolution apart
    st = [stamp_s(m.header.stamp) for m in msgs]
    assert np.allclose(np.diff(st), 60.0 / RPM, atol=2e-9)
    assert min(abs(st[-1] - rig.t_at_rev(n)) for n in range(20)) < 2e-9


def test_disk_trend_from_virtual_probes_on_the_waveform(analyzer):
    ana = analyzer()
    Rig(ana).feed(8)
    m = ana.trend_msgs['disk_1'][-1]
    assert m.name == ['speed_rpm', 'X_direct_pp', 'X_dc', 'X_0.5X', 'X_1X', 'X_2X',
                      'Y_direct_pp', 'Y_dc', 'Y_0.5X', 'Y_1X', 'Y_2X']
    v = values(m)
    assert_vectors(v, DISK, rel=1e-4, deg=0.02, two_x_rel=2e-3)
    for p, c in DISK.items():
        assert v[f'{p}_dc'][0] == pytest.approx(c['dc'], abs=1e-9)
    # published as its block comes in: one per revolution from the third pulse
    assert len(ana.trend_msgs['disk_1']) == 8 - 2


def test_trend_every_n_revolutions_window_length_and_probe_order(analyzer):
    ana = analyzer(trend_every_revs=4, trend_window_revs=4)
    rig = Rig(ana, probes_first=True)       # probes of a revolution before its block
    rig.feed(22)
    # pulses 1..22; windows of 5 pulses: the first once full, then every 4th pulse
    st = [stamp_s(m.header.stamp) for m in ana.trend_msgs['bearing_a']]
    assert np.allclose(st, [rig.t_at_rev(n) for n in (5, 9, 13, 17, 21)], atol=2e-9)
    assert len(ana.trend_msgs['disk_1']) == 5
    assert_vectors(values(ana.trend_msgs['bearing_a'][-1]), TRUE)   # Hann, 4 rev: exact too
    # a runtime change takes effect at the next pulse
    from rclpy.parameter import Parameter
    assert ana.set_parameters([Parameter('trend_every_revs', value=1)])[0].successful
    rig.feed(5)
    st = [stamp_s(m.header.stamp) for m in ana.trend_msgs['disk_1']]
    assert np.allclose(st[5:], [rig.t_at_rev(n) for n in range(23, 28)], atol=2e-9)


def test_trend_rides_through_a_run_up_and_skips_windows_with_lost_probe_samples(analyzer):
    # 2400 -> ~2640 rpm in 0.4 s: the spectrum windows restart, the trend goes on
    period = 60.0 / RPM
    lost = (10.3 * period, 10.4 * period)        # a few probe samples lost
    ana = analyzer()
    rig = Rig(ana, accel_rpm_s=600.0, drop=lambda t: (t > lost[0]) & (t < lost[1]))
    rig.feed(16)
    assert ana.stats['restart: speed change'] >= 3
    msgs = ana.trend_msgs['bearing_a']
    st = [stamp_s(m.header.stamp) for m in msgs]
    # the two windows containing the loss are skipped and counted, every other one published
    keys = [rig.t_at_rev(n) for n in range(17)]
    clean = [keys[n] for n in range(3, 17) if keys[n] < lost[0] or keys[n - 2] > lost[1]]
    assert ana.stats['trend: probe gap'] == 2 and len(clean) == 14 - 2
    assert np.allclose(st, clean, atol=2e-9)
    rpm = [values(m)['speed_rpm'][0] for m in msgs]
    assert rpm == sorted(rpm) and rpm[-1] > rpm[0] + 150
    # speed = 2 revolutions over the window's duration: the mean speed of the window
    mid = (st[-1] + keys[keys.index(min(keys, key=lambda k: abs(k - st[-1]))) - 2]) / 2
    assert rpm[-1] == pytest.approx(RPM + 600.0 * mid, rel=1e-3)
    for m in msgs:
        v = values(m)
        # vectors of the shaft-angle-locked signal stay put under the acceleration
        assert v['X_1X'][0] == pytest.approx(TRUE['X']['a1'], rel=3e-3)
        assert lag_err(v['X_1X'][1], TRUE['X']['lag1']) < 0.5
    assert len(ana.trend_msgs['disk_1']) >= 14


def test_probe_messages_as_objects_and_no_probe_publisher(analyzer):
    """Messages of another layout take the ordinary deserialiser; without probe messages the
    disks still trend and the waiting bearing windows stay bounded.
    """
    from rod_rotor_sim.nodes import analyzer as A
    ana = analyzer()
    Rig(ana, objects=True).feed(6)
    assert ana.probe_streams['bearing_a'].slow > 0
    assert_vectors(values(ana.trend_msgs['bearing_a'][-1]), TRUE)
    assert not ana.trend_msgs['bearing_b']          # no probe messages for bearing_b
    ana2 = analyzer()

    class NoProbes(Rig):
        def feed(self, n):
            self.ana._on_probe = lambda *a: None
            super().feed(n)
    NoProbes(ana2).feed(A.TREND_PENDING_MAX + 10)
    assert not ana2.trend_msgs['bearing_a']
    assert len(ana2.trend_pending['bearing_a']) == A.TREND_PENDING_MAX
    assert ana2.stats['trend: no probe samples'] > 0
    assert len(ana2.trend_msgs['disk_1']) >= A.TREND_PENDING_MAX


def test_live_trend_matches_an_independent_order_fit_over_dds(spawn, rclpy_context):
    """The real rig: the bearing trend (from the probe voltages) against a least-squares order
    fit of the probe samples this test receives, and the disk trend against a fit of the
    disk's displacement topic (independent numerics: spectra.order_amplitude_phase).
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Vector3Stamped
    from sensor_msgs.msg import JointState, TimeReference
    from test_nodes import Collector, simulator
    from rod_rotor_sim.analysis import displays, spectra

    sim = simulator(spawn, 'real_time_factor:=0.25')
    ana = spawn(console_script('analyzer'), '--ros-args', '-p', 'trend_every_revs:=2')
    col = Collector(rclpy_context, sim, ana)
    for t in ('bearing_a/probes', 'disk_1/displacement'):
        col.sub(Vector3Stamped, f'/rotor/{t}')
    col.sub(TimeReference, '/rotor/keyphasor')
    col.sub(DiagnosticArray, '/diagnostics')
    for s in ('bearing_a', 'disk_1'):
        col.sub(JointState, f'/rotor/analysis/{s}/trend')
    col.wait(lambda: len(col.msgs['/rotor/analysis/bearing_a/trend']) >= 30
             and len(col.msgs['/rotor/analysis/disk_1/trend']) >= 30, 150.0,
             '30 trend messages per station')
    keys = np.array([stamp_s(m.time_ref) for m in col.msgs['/rotor/keyphasor']])
    probes = col.msgs['/rotor/bearing_a/probes']
    tp = np.array([stamp_s(m.header.stamp) for m in probes])
    vx = np.array([m.vector.x for m in probes])
    disp = col.msgs['/rotor/disk_1/displacement']
    td = np.array([stamp_s(m.header.stamp) for m in disp])
    px = displays.probe_signal([m.vector.x for m in disp], [m.vector.y for m in disp], 45.0)
    checked = 0
    for station, t, sig, scale in (('bearing_a', tp, vx, S), ('disk_1', td, px, 1.0)):
        for m in col.msgs[f'/rotor/analysis/{station}/trend'][-10:]:
            end = stamp_s(m.header.stamp)
            k = np.argmin(np.abs(keys - end))
            assert abs(keys[k] - end) < 1e-6, 'stamped at a key pulse'
            if k < 2 or t[0] > keys[k - 2] or t[-1] < end:
                continue
            fit = spectra.order_amplitude_phase(t, sig, keys[k - 2:k + 1], (0.5, 1.0, 2.0))
            v = values(m)
            assert v['speed_rpm'][0] == pytest.approx(2141.8, rel=1e-6)
            assert v['X_1X'][0] == pytest.approx(fit.amp[1] / scale, rel=5e-3)
            assert lag_err(v['X_1X'][1], fit.phase_deg[1]) < 0.5
            if station == 'bearing_a':
                assert v['X_gap_v'][0] == pytest.approx(fit.mean, abs=2e-3)
                assert -10.5 < v['X_gap_v'][0] < -9.5
                v0 = probes[-1].vector.z
                assert v['X_dc'][0] == pytest.approx((fit.mean - v0) / S, abs=3e-7)
            sel = (t >= keys[k - 2]) & (t <= end)
            assert v['X_direct_pp'][0] == pytest.approx(np.ptp(sig[sel]) / scale, rel=0.02)
            checked += 1
    assert checked >= 10
    # the probe messages came in as raw CDR of the simulator's layout: the batch decoder
    inp = [{v.key: v.value for v in st.values} for arr in col.msgs['/diagnostics']
           for st in arr.status if st.name == '/rotor/rotor_analyzer: input']
    assert inp and inp[-1]['probe_slow_decode'] == '0' and int(inp[-1]['trend_points']) > 0
    for p in (sim, ana):
        rc, out = p.stop(signal.SIGINT, timeout=20)
        assert rc == 0 and 'Traceback' not in out, out


def test_vectors_the_probe_rate_cannot_resolve_are_nan(analyzer):
    """400 Hz probes at 2400 rpm: 10 samples per revolution read 1X (>= 7 per order), not 2X;
    direct, gap and DC stay.
    """
    ana = analyzer()
    Rig(ana, fs=400.0).feed(6)
    v = values(ana.trend_msgs['bearing_a'][-1])
    for p, c in TRUE.items():
        assert v[f'{p}_1X'][0] == pytest.approx(c['a1'], rel=5e-3)
        assert math.isnan(v[f'{p}_2X'][0]) and math.isnan(v[f'{p}_2X'][1])
        assert v[f'{p}_gap_v'][0] == pytest.approx(V0 + S * c['dc'], abs=1e-3)
        assert v[f'{p}_direct_pp'][0] > 0.8 * 2 * c['a1']


def test_probe_faults_show_in_the_bearing_trend_not_in_the_true_motion(rclpy_context, analyzer):
    """The real simulator in-process: runout and glitches exist in the probe voltages only, so
    they move the bearings' trend (read from the probes) and leave the disks' (true motion).
    """
    from rclpy.parameter import Parameter
    from rod_rotor_sim.nodes.simulator import SimulatorNode
    sim = SimulatorNode(context=rclpy_context,
                        parameter_overrides=[Parameter('bearing.model', value='short')])
    try:
        sim.pacer.set_rtf(0.0, 0.0, 0.0)
        ana = analyzer()
        sim.pub_wave.publish = ana._on_waveform
        for b, pub in sim.pub_probe.items():
            pub.publish = (lambda raw, b=b: ana._on_probe(b, raw))

        def run(revs, **probe_params):
            if probe_params:
                res = sim.set_parameters([Parameter(f'probes.{k}', value=v)
                                          for k, v in probe_params.items()])
                assert all(r.successful for r in res)
            n0 = {s: len(m) for s, m in ana.trend_msgs.items()}
            while len(ana.trend_msgs['disk_1']) - n0['disk_1'] < revs:
                sim._tick()
            # the last 10 windows of the phase (the first ones may straddle the change)
            return {s: [values(m) for m in ana.trend_msgs[s][-10:]]
                    for s in ('bearing_a', 'disk_1')}

        run(150)                                 # start-up transient
        clean = run(20)
        runout = run(20, runout_um=25.0)
        glitch = run(60, runout_um=0.0, glitch_rate_hz=20.0, glitch_v=2.0)
    finally:
        sim.destroy_node()

    def med(rows, name):
        return float(np.median([r[name][0] for r in rows]))
    # disks: the true motion, untouched by probe faults
    for phase in (runout, glitch):
        assert med(phase['disk_1'], 'X_1X') == pytest.approx(med(clean['disk_1'], 'X_1X'),
                                                             rel=1e-3)
    # runout (25 um pk-pk of a 1X + 2X surface pattern) moves the bearing's 1X and direct
    d1 = abs(med(runout['bearing_a'], 'X_1X') - med(clean['bearing_a'], 'X_1X'))
    assert d1 > 3e-6
    assert med(runout['bearing_a'], 'X_2X') > med(clean['bearing_a'], 'X_2X') + 1e-6
    # a 2 V glitch reads as a ~254 um jump of direct in the windows it hits (20/s: most;
    # two of opposite sign in one window: twice that)
    g = 2.0 / S
    jumps = [r[f'{p}_direct_pp'][0] - med(clean['bearing_a'], f'{p}_direct_pp')
             for r in glitch['bearing_a'] for p in 'XY']
    assert any(0.8 * g < j < 1.2 * g for j in jumps) and max(jumps) < 2.2 * g
    # the gap voltage of the clean phase: about -S x 1.27 mm
    assert -10.5 < med(clean['bearing_a'], 'X_gap_v') < -9.5
