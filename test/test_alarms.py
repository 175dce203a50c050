"""The alarm logic (rod_rotor_sim.analysis.alarms) against hand-computed cases: no ROS, no DDS.

Clearance c = 100 um throughout, so the default setpoints are round numbers: direct alert
0.4 x 2c = 80 um pk-pk, danger 0.7 x 2c = 140 um; 1X alert 25 um 0-pk, danger 50 um; 0.5X alert
5 um, danger 25 um.
"""
import math
import time

import pytest

from rod_rotor_sim.analysis import alarms
from rod_rotor_sim.params import ConfigError

UM = 1e-6
C = 100 * UM
# a bearing's trend message layout (nodes/analyzer.py trend_names(probed=True))
NAMES = ['speed_rpm']
for _p in 'XY':
    NAMES += [f'{_p}_direct_pp', f'{_p}_gap_v', f'{_p}_dc', f'{_p}_0.5X', f'{_p}_1X', f'{_p}_2X']
NAMES += ['centerline_x', 'centerline_y']


def trend(rpm=1500.0, x=None, y=None):
    """(names, position, velocity) of a trend message; x, y: dicts of direct, gap, x05, x1,
    lag1, x2 per probe (um, V, deg), defaulting to a healthy small orbit.
    """
    pos, vel = [rpm], [math.nan]
    for d in (x or {}, y or {}):
        v = {'direct': 30.0, 'gap': -10.0, 'x05': 0.0, 'x1': 14.0, 'lag1': 90.0, 'x2': 0.5, **d}
        pos += [v['direct'] * UM, v['gap'], 0.0, v['x05'] * UM, v['x1'] * UM, v['x2'] * UM]
        vel += [math.nan, math.nan, math.nan, 0.0, v['lag1'], 0.0]
    return NAMES, pos + [0.0, 0.0], vel + [math.nan, math.nan]


def monitor(**settings):
    return alarms.AlarmMonitor({'bearing.clearance': C, **settings})


def run(mon, points, station='bearing_a'):
    """Push (t, x, y) points; returns {t: (X record, Y record, voted record)}."""
    out = {}
    for t, x, y in points:
        out[t] = mon.push_trend(station, t, *trend(x=x, y=y))
    return out


def test_setpoints_are_clearance_fractions():
    sp = monitor().setpoints()
    assert sp['direct'] == pytest.approx((80 * UM, 140 * UM))
    assert sp['x1'] == pytest.approx((25 * UM, 50 * UM))
    assert sp['x05'] == pytest.approx((5 * UM, 25 * UM))
    assert sp['x2'] == pytest.approx((10 * UM, 25 * UM))


def test_alert_asserts_only_after_its_delay_in_simulation_time():
    mon = monitor(alert_delay_s=0.5, danger_delay_s=0.3, latching=False)
    high = {'direct': 100.0, 'x1': 20.0}            # above the 80 um alert, below danger
    pts = [(round(0.1 * k, 1), high if k >= 10 else {}, {}) for k in range(20)]
    rec = run(mon, pts)
    assert rec[1.4][0].level == 'ok'               # exceeded since 1.0: 0.4 s < 0.5 s
    assert rec[1.5][0].level == 'alert'            # 0.5 s
    assert rec[1.5][0].asserted == {'direct': 'alert'}
    assert rec[1.5][1].level == 'ok'               # Y was never high
    assert rec[1.5][2].level == 'alert'            # 1oo2 vote


def test_a_spike_shorter_than_the_delay_never_trips():
    mon = monitor(danger_delay_s=0.25, alert_delay_s=0.25)
    big = {'direct': 150.0, 'x1': 70.0}              # above danger for 0.2 s only
    pts = [(round(0.1 * k, 1), big if 3 <= k <= 5 else {}, big if 3 <= k <= 5 else {})
           for k in range(12)]
    rec = run(mon, pts)
    assert all(r[2].level == 'ok' for r in rec.values())
    # the same, 0.3 s long (points 3..6): danger asserts at the fourth point
    rec = run(monitor(danger_delay_s=0.25, alert_delay_s=0.25),
              [(round(0.1 * k, 1), big if 3 <= k <= 6 else {}, {}) for k in range(8)])
    assert rec[0.5][0].level == 'ok' and rec[0.6][0].level == 'danger'
    assert rec[0.6][0].asserted == {'direct': 'danger', 'x1': 'danger'}


def test_latching_holds_until_reset_and_reset_keeps_an_alarm_whose_condition_holds():
    mon = monitor(alert_delay_s=0.0, latching=True)
    high = {'direct': 100.0, 'x1': 20.0}
    rec = run(mon, [(0.0, high, {}), (0.1, {}, {}), (0.2, {}, {})])
    assert rec[0.0][0].level == 'alert'
    assert rec[0.2][0].level == 'alert' and rec[0.2][0].latched     # below, but latched
    assert mon.reset() >= 1
    rec = run(mon, [(0.3, {}, {})])
    assert rec[0.3][0].level == 'ok' and not rec[0.3][0].latched
    # reset while the condition still holds: the alarm stays
    rec = run(mon, [(0.4, high, {})])
    mon.reset()
    rec = run(mon, [(0.5, high, {})])
    assert rec[0.5][0].level == 'alert'
    # without latching the alarm clears with its condition
    mon = monitor(alert_delay_s=0.0, latching=False)
    rec = run(mon, [(0.0, high, {}), (0.1, {}, {})])
    assert rec[0.0][0].level == 'alert' and rec[0.1][0].level == 'ok'


@pytest.mark.parametrize('voting, only_x, both', [('1oo2', 'alert', 'alert'),
                                                  ('2oo2', 'ok', 'alert')])
def test_xy_voting(voting, only_x, both):
    high = {'direct': 100.0, 'x1': 20.0}
    rec = run(monitor(alert_delay_s=0.0, voting=voting), [(0.0, high, {})])
    assert rec[0.0][0].level == 'alert' and rec[0.0][2].level == only_x
    rec = run(monitor(alert_delay_s=0.0, voting=voting), [(0.0, high, high)])
    assert rec[0.0][2].level == both
    assert rec[0.0][2].channel == alarms.VOTED


def test_gap_not_ok_inhibits_instead_of_tripping_and_the_delay_restarts_after():
    mon = monitor(danger_delay_s=0.2, alert_delay_s=0.2, latching=False, **{'not_ok.hold_s': 0.3})
    # a shorted cable: gap -0.5 V (outside -18..-2 V) and a huge direct reading
    bad = {'gap': -0.5, 'direct': 500.0, 'x1': 240.0}
    high = {'direct': 150.0, 'x1': 70.0}            # above danger, gap fine
    pts = [(round(0.1 * k, 1), bad if k < 5 else high, bad if k < 5 else high)
           for k in range(12)]
    rec = run(mon, pts)
    for t in (0.0, 0.2, 0.4):
        x, y, v = rec[t]
        assert x.level == 'not_ok' and 'gap -0.50 V' in x.not_ok
        assert x.asserted == {} and v.level == 'not_ok'        # no danger while not OK
    # last not-OK reading at 0.4 s, held 0.3 s: not OK through 0.7 s
    assert rec[0.7][0].level == 'not_ok'
    # OK again at 0.8: the 0.2 s danger delay counts from there
    assert rec[0.8][0].level == 'ok' and rec[0.9][0].level == 'ok'
    assert rec[1.0][0].level == 'danger' and rec[1.0][2].level == 'danger'


def test_a_not_ok_channel_does_not_vote():
    high = {'direct': 150.0, 'x1': 70.0}
    rec = run(monitor(danger_delay_s=0.0, voting='2oo2'), [(0.0, high, {**high, 'gap': -20.0})])
    x, y, v = rec[0.0]
    assert x.level == 'danger' and y.level == 'not_ok'
    assert v.level == 'not_ok' and v.asserted == {}        # 2oo2 cannot trip on one channel
    rec = run(monitor(danger_delay_s=0.0, voting='1oo2'), [(0.0, high, {**high, 'gap': -20.0})])
    assert rec[0.0][2].level == 'danger'


def test_spikes_make_a_channel_not_ok():
    # a glitch of 254 um (2 V at 7.87 V/mm) in a 30 um orbit: direct 284 um, filtered 2 x 15 um
    glitch = {'direct': 284.0, 'x1': 14.0, 'x2': 1.0}
    rec = run(monitor(danger_delay_s=0.0), [(0.0, glitch, {})])
    assert rec[0.0][0].level == 'not_ok' and 'spikes' in rec[0.0][0].not_ok
    assert rec[0.0][2].asserted == {}
    # a whip orbit of the same size is real: direct ~ 2 x (0.5X + 1X)
    whip = {'direct': 284.0, 'x05': 130.0, 'x1': 10.0}
    rec = run(monitor(danger_delay_s=0.0), [(0.0, whip, {})])
    assert rec[0.0][0].level == 'danger'
    assert rec[0.0][0].asserted == {'direct': 'danger', 'x05': 'danger'}
    # the test switched off
    rec = run(monitor(danger_delay_s=0.0, **{'not_ok.crest_ratio': 0.0}), [(0.0, glitch, {})])
    assert rec[0.0][0].level == 'danger'


def test_1x_vector_leaves_its_acceptance_region():
    settings = {'vector.settle_s': 0.2, 'vector.baseline_points': 3, 'alert_delay_s': 0.0,
                'danger_delay_s': 0.0, 'vector.danger_scale': 2.0}
    base = {'x1': 12.0, 'lag1': 90.0}
    warm = [(round(0.1 * k, 1), base, base) for k in range(6)]   # 0.2..0.4 s: the baseline

    def after(x):
        mon = monitor(**settings)
        run(mon, warm)
        return run(mon, [(1.0, x, base)])[1.0][0]

    # amplitude +20 %: inside the +-25 % band; +30 %: alert, ratio 0.3/0.25
    assert after({'x1': 14.4, 'lag1': 90.0}).asserted == {}
    r = after({'x1': 15.6, 'lag1': 90.0})
    assert r.asserted == {'vector': 'alert'} and r.values['vector'] == pytest.approx(1.2)
    # phase +40 deg at the same amplitude: ratio 40/30
    r = after({'x1': 12.0, 'lag1': 130.0})
    assert r.asserted == {'vector': 'alert'} and r.values['vector'] == pytest.approx(4 / 3)
    # phase across 0/360: 350 -> 10 deg is a 20 deg change, inside
    mon = monitor(**settings)
    run(mon, [(round(0.1 * k, 1), {'x1': 12.0, 'lag1': 350.0}, base) for k in range(6)])
    assert run(mon, [(1.0, {'x1': 12.0, 'lag1': 10.0}, base)])[1.0][0].values['vector'] == \
        pytest.approx(20 / 30)
    # danger region = alert region x 2: amplitude +60 % (1X itself stays below 25 um)
    r = after({'x1': 19.2, 'lag1': 90.0})
    assert r.asserted == {'vector': 'danger'}
    # at another speed the baseline does not apply: no vector value until one is learned
    mon = monitor(**settings)
    run(mon, warm)
    r = mon.push_trend('bearing_a', 1.0, *trend(rpm=2000.0, x={'x1': 40.0}))[0]
    assert math.isnan(r.values['vector'])


def test_baseline_waits_for_settling_and_points():
    mon = monitor(**{'vector.settle_s': 0.5, 'vector.baseline_points': 4})
    ch = None
    for k in range(8):                  # 0.0 .. 0.7 s: points at 0.5, 0.6, 0.7 count: 3 < 4
        mon.push_trend('disk_1', 0.1 * k, *trend())
        ch = mon.channels[('disk_1', 'X')]
    assert ch.baselines.known == []
    mon.push_trend('disk_1', 0.8, *trend())
    assert len(ch.baselines.known) == 1
    rpm, vec = ch.baselines.known[0]
    assert rpm == 1500.0 and abs(vec) == pytest.approx(14 * UM)


def test_time_going_back_starts_the_station_afresh():
    mon = monitor(alert_delay_s=0.0)
    high = {'direct': 100.0, 'x1': 20.0}
    run(mon, [(5.0, high, {})])
    rec = run(mon, [(0.1, {}, {})])
    assert rec[0.1][0].level == 'ok' and not rec[0.1][0].latched


def test_nan_values_compare_as_unknown_not_as_alarms():
    names, pos, vel = trend()
    pos = [math.nan if i > 0 else v for i, v in enumerate(pos)]
    r = monitor(alert_delay_s=0.0).push_trend('disk_1', 0.0, names, pos, vel)
    assert [x.level for x in r] == ['ok', 'ok', 'ok']


def test_quiet_points_skip_the_timer_loop_with_the_same_records(monkeypatch):
    """A channel at rest (no delay running, nothing latched) that exceeds no setpoint skips the
    per-timer loop: the records are the same as the full loop's, through alerts, a latch, a
    not-OK spell, a reset, quiet points again, and a short message (missing values NaN).
    """
    quiet, high, danger = {}, {'direct': 100.0}, {'x1': 60.0, 'lag1': 150.0}
    seq = ([quiet] * 30 + [high] * 15 + [quiet] * 10 + [{'gap': -1.0}] * 5 + [quiet] * 30
           + [danger] * 15 + [quiet] * 30)
    pts = [(round(0.1 * k, 1), x, quiet if k % 3 else x) for k, x in enumerate(seq)]

    def records(mon):
        out = []
        for k, (t, x, y) in enumerate(pts):
            names, pos, vel = trend(x=x, y=y)
            if k == 50:
                pos = pos[:4]                   # a message shorter than its names
            out.append([repr(r) for r in mon.push_trend('bearing_a', t, names, pos, vel)])
            if k == 120:
                mon.reset()
        return out
    for settings in ({}, {'latching': False, 'voting': '2oo2'}):
        fast = records(monitor(**settings))
        assert any('alert' in r for recs in fast for r in recs)      # it did trip
        monkeypatch.setattr(alarms, 'QUIET_PATH', False)
        full = records(monitor(**settings))
        monkeypatch.undo()
        assert fast == full


def test_settings_validated_alone_and_together():
    with pytest.raises(ConfigError, match='direct.alert_fraction .* above'):
        monitor(**{'direct.alert_fraction': 0.9})
    with pytest.raises(ConfigError, match='unknown alarm setting'):
        monitor(bogus=1.0)
    with pytest.raises(ConfigError, match='voting'):
        monitor(voting='3oo4')
    with pytest.raises(ConfigError, match='gap.ok_min_v'):
        monitor(**{'gap.ok_min_v': -1.0, 'gap.ok_max_v': -2.0})
    mon = monitor()
    mon.configure({'voting': '2oo2'})
    assert mon.cfg['voting'] == '2oo2'
    with pytest.raises(ConfigError):
        mon.configure({'alert_delay_s': -1.0})
    assert mon.cfg['alert_delay_s'] == 1.0              # a rejected change changes nothing


def test_record_message_says_what_and_why():
    rec = run(monitor(alert_delay_s=0.0), [(0.0, {'direct': 100.0, 'x1': 20.0}, {})])
    assert rec[0.0][0].message == 'alert: direct alert (latched)'
    rec = run(monitor(), [(0.0, {'gap': 0.0}, {})])
    assert rec[0.0][0].message.startswith('not OK: gap 0.00 V')


def test_disk_stations_use_scaled_setpoints():
    mon = monitor()
    assert mon.setpoints(probed=False)['x1'] == pytest.approx((200 * UM, 400 * UM))   # x 8
    # 60 um 1X: danger at a bearing (50 um), nothing at a disk (alert 200 um)
    disk_names = [n for n in NAMES if 'gap' not in n and 'centerline' not in n]
    _, pos, vel = trend(x={'x1': 60.0, 'direct': 120.0})
    keep = [i for i, n in enumerate(NAMES) if n in disk_names]
    rec = mon.push_trend('disk_1', 5.0, disk_names, [pos[i] for i in keep],
                         [vel[i] for i in keep])
    assert rec[0].level == 'ok'
    mon = monitor(danger_delay_s=0.0)
    assert mon.push_trend('bearing_a', 5.0, *trend(x={'x1': 60.0, 'direct': 120.0}))[0].level \
        == 'danger'


# ----------------------------------------------------------------------------------------------
# messages and time to detection (message packages, no DDS): a synthetic recording

def _write_log(path, phases, trend_at, t_end, rpm=1500.0, settings=None):
    """An MCAP as the rig records it: ground-truth labels, one keyphasor per revolution, and the
    monitor's alarm states computed by AlarmMonitor from ``trend_at(t) -> (x, y)`` at every
    revolution (published through ChangeGate + to_messages, as the node does).
    ``phases``: [(t_start, fault)].
    """
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import TimeReference

    from rod_rotor_sim import recording
    from rod_rotor_sim.nodes.common import to_stamp
    from rod_rotor_sim.nodes.monitor_messages import ChangeGate, to_messages
    from rod_rotor_sim.params.vocabulary import LABEL_STATUS, LABEL_TOPIC
    w = recording.Rosbag2McapWriter(path)
    for topic, ty in ((LABEL_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray'),
                      ('/rotor/analysis/alarms', 'diagnostic_msgs/msg/DiagnosticArray'),
                      ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray'),
                      ('/rotor/keyphasor', 'sensor_msgs/msg/TimeReference')):
        w.add_topic(topic, ty, [recording.qos_dict()])
    mon = monitor(**(settings or {}))
    gate = ChangeGate(0.5)
    period = 60.0 / rpm
    labels = list(phases) + [(t_end, 'end')]
    li = 0
    n = int(t_end / period)
    for k in range(1, n + 1):
        t = k * period
        ns = int(t * 1e9) + 1_000_000_000
        while li < len(labels) and labels[li][0] <= t:
            t0, fault = labels[li]
            phase = 'end' if fault == 'end' else str(li + 1)
            st = DiagnosticStatus(name=LABEL_STATUS, message=f'phase {phase}', values=[
                KeyValue(key='phase', value=phase), KeyValue(key='label', value=f'p{phase}'),
                KeyValue(key='fault', value=fault)])
            arr = DiagnosticArray(status=[st])
            arr.header.stamp = to_stamp(t0)
            w.write(LABEL_TOPIC, serialize_message(arr), ns)
            li += 1
        w.write('/rotor/keyphasor', serialize_message(TimeReference(
            header=__import__('std_msgs.msg', fromlist=['Header']).Header(stamp=to_stamp(t)))),
            ns)
        x, y = trend_at(t)
        records = mon.push_trend('bearing_a', t, *trend(rpm=rpm, x=x, y=y))
        if gate(records):
            for topic, arr in to_messages(records, '/rotor/rotor_monitor'):
                w.write('/rotor/' + topic if not topic.startswith('/') else topic,
                        serialize_message(arr), ns)
    w.finish()


def test_detection_delays_and_false_alarms_from_a_recording(tmp_path):
    from rod_rotor_sim.recording.detection import detection_table, print_detection
    base = {'x1': 16.0, 'lag1': 90.0}
    lost = {'x1': 22.4, 'lag1': 90.0}          # +40 %: outside the +-25 % region, inside 2x
    glitch = {'x1': 22.4, 'lag1': 90.0, 'direct': 300.0}

    def trend_at(t):
        if t < 5.0:
            return base, base
        if t < 9.0:
            return lost, lost
        return glitch, lost                     # a loose connector on X

    path = tmp_path / 'det.mcap'
    # 1500 rpm: 0.04 s per revolution; alert delay 1 s
    _write_log(path, [(0.0, 'none'), (5.0, 'unbalance'), (9.0, 'probe_glitch')], trend_at, 12.0)
    rows = detection_table(path)
    assert [r.fault for r in rows] == ['none', 'unbalance', 'probe_glitch']
    p1, p2, p3 = rows
    assert p1.fired == [] and p1.false_alarms == 0 and p1.false_not_ok == 0
    # the 1X step at 5.0 s, first exceeding point at the first revolution after it (5.00 or
    # 5.04 s: float rounding of k x 0.04), asserted 1 s later: 6.0..6.04 s, 25..26 revolutions
    assert [(d.station, d.alarm) for d in p2.fired] == [('bearing_a', 'vector alert')]
    d = p2.fired[0]
    assert 1.0 - 1e-6 <= d.delay_s <= 1.04 + 1e-6 and d.delay_revs in (25.0, 26.0)
    # the glitching X probe: not OK at once, no danger; the latched vector alert carries over
    assert [(d.channel, d.alarm) for d in p3.fired] == [('X', 'not OK')]
    assert p3.fired[0].delay_s == pytest.approx(0.0, abs=0.041)
    assert 'bearing_a vector alert' in p3.active_at_start
    text = tmp_path / 'out.txt'
    with open(text, 'w') as f:
        print_detection(path, file=f)
    out = text.read_text()
    assert 'vector alert' in out and 'rev' in out and 'false alarms: 0' in out


def test_an_alarm_in_a_fault_free_phase_is_a_false_alarm(tmp_path):
    from rod_rotor_sim.recording.detection import detection_table
    high = {'x1': 30.0, 'direct': 70.0}        # 1X above its 25 um alert for 1.2 s

    def trend_at(t):
        return (high, {}) if 2.0 <= t < 3.2 else ({}, {})

    path = tmp_path / 'false.mcap'
    _write_log(path, [(0.0, 'none')], trend_at, 5.0,
               settings={'latching': False, 'vector.amp_fraction': 10.0})
    (row,) = detection_table(path)
    assert row.false_alarms == 1
    assert [d.alarm for d in row.fired] == ['x1 alert']
    assert row.fired[0].delay_s == pytest.approx(3.0, abs=0.041)


def test_to_messages_levels_and_stamps():
    from diagnostic_msgs.msg import DiagnosticStatus

    from rod_rotor_sim.nodes.monitor_messages import to_messages
    recs = monitor(danger_delay_s=0.0).push_trend(
        'bearing_a', 12.25, *trend(x={'direct': 150.0, 'x1': 70.0}, y={'gap': -1.0}))
    msgs = to_messages(recs, '/rotor/rotor_monitor')
    assert [t for t, _ in msgs] == ['analysis/alarms', '/diagnostics']
    arr = msgs[0][1]
    assert (arr.header.stamp.sec, arr.header.stamp.nanosec) == (12, 250_000_000)
    levels = [s.level for s in arr.status]
    assert levels == [DiagnosticStatus.ERROR, DiagnosticStatus.STALE, DiagnosticStatus.ERROR]
    assert arr.status[0].name == '/rotor/rotor_monitor: bearing_a X'
    kv = {k.key: k.value for k in arr.status[0].values}
    assert kv['direct.state'] == 'danger' and float(kv['direct.danger_um']) == pytest.approx(140)
    assert to_messages([], 'x') == []


def test_nodes_md_documents_every_monitor_parameter_with_its_default():
    from pathlib import Path

    from rod_rotor_sim.nodes import ros_params as RP
    text = (Path(__file__).parents[1] / 'docs' / 'NODES.md').read_text()
    section = text.split('## Monitor `rotor_monitor`', 1)[1].split('\n## ', 1)[0]
    for spec in RP.MONITOR_SCHEMA.values():
        row = (f'| `{spec.name}` | {spec.unit or "–"} | {RP._range(spec)} | '
               f'{RP._fmt(spec.default)} |')
        assert row in section, f'docs/NODES.md monitor table: {row}'


@pytest.mark.ros
def test_monitor_node_publishes_states_rejects_bad_settings_and_resets(spawn, rclpy_context):
    """The node over DDS: trend messages in, DiagnosticArray states out (stamped with the trend's
    simulation time, mirrored on /diagnostics), a bad runtime setting refused with the reason,
    the latch released by ~/reset.
    """
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rcl_interfaces.srv import SetParameters
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger

    from conftest import console_script, wait_for
    mon = spawn(console_script('monitor'), '--ros-args', '-p', f'bearing.clearance:={C}',
                '-p', 'danger_delay_s:=0.1', '-p', 'alert_delay_s:=0.1')
    node = Node('alarm_test', context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    got, mirror = [], []
    node.create_subscription(DiagnosticArray, '/rotor/analysis/alarms', got.append, 100)
    node.create_subscription(DiagnosticArray, '/diagnostics', mirror.append, 100)
    pub = node.create_publisher(JointState, '/rotor/analysis/bearing_a/trend', 100)

    def spin():
        ex.spin_once(timeout_sec=0.05)
    wait_for(lambda: pub.get_subscription_count() > 0 and mon.proc.poll() is None, 120, spin,
             what='the monitor subscribed to the trend')
    time.sleep(1.0)                  # the subscriber side of the match completes later

    def send(t, x):
        names, pos, vel = trend(x=x)
        msg = JointState(name=names, position=pos, velocity=vel)
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
        msg.header.frame_id = 'bearing_a'
        pub.publish(msg)

    high = {'direct': 150.0, 'x1': 70.0}
    for k in range(6):
        send(10.0 + 0.04 * k, high)
        spin()

    def voted(arrs):
        return [(a.header.stamp.sec + 1e-9 * a.header.stamp.nanosec, s) for a in arrs
                for s in a.status if s.name.endswith('bearing_a voted')]
    wait_for(lambda: any(s.level == DiagnosticStatus.ERROR for _, s in voted(got)), 30, spin,
             what='a danger state')
    t, st = next((t, s) for t, s in voted(got) if s.level == DiagnosticStatus.ERROR)
    assert t == pytest.approx(10.12, abs=1e-6)           # first point 0.1 s after 10.0 s
    assert 'direct danger' in st.message
    wait_for(lambda: voted(mirror), 10, spin, what='the /diagnostics mirror')
    # a bad setting is refused with the reason; a good one accepted
    cli = node.create_client(SetParameters, '/rotor/rotor_monitor/set_parameters')
    assert cli.wait_for_service(timeout_sec=30)

    def set_param(name, value):
        fut = cli.call_async(SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()]))
        ex.spin_until_future_complete(fut, timeout_sec=30)
        return fut.result().results[0]
    res = set_param('x1.alert_fraction', 0.9)
    assert not res.successful and 'above x1.danger_fraction' in res.reason
    assert set_param('voting', '2oo2').successful
    # the condition clears but the danger stays latched; ~/reset releases it
    for k in range(3):
        send(11.0 + 0.04 * k, {})
        spin()
    reset = node.create_client(Trigger, '/rotor/rotor_monitor/reset')
    assert reset.wait_for_service(timeout_sec=30)
    n_before = len(got)
    fut = reset.call_async(Trigger.Request())
    ex.spin_until_future_complete(fut, timeout_sec=30)
    assert fut.result().success and 'released' in fut.result().message
    send(11.2, {})
    wait_for(lambda: any(s.level == DiagnosticStatus.OK for _, s in voted(got[n_before:])), 30,
             spin, what='OK after the reset')
    node.destroy_node()


def test_vector_region_alerts_only_by_default_and_latches_survive_not_ok():
    # default: no danger region, however far the vector moves
    settings = {'vector.settle_s': 0.2, 'vector.baseline_points': 3, 'alert_delay_s': 0.0,
                'danger_delay_s': 0.0}
    base = {'x1': 12.0, 'lag1': 90.0}
    mon = monitor(**settings)
    run(mon, [(round(0.1 * k, 1), base, base) for k in range(6)])
    r = run(mon, [(1.0, {'x1': 12.0, 'lag1': 250.0}, base)])[1.0]
    assert r[0].asserted == {'vector': 'alert'} and r[2].level == 'alert'
    # the X probe then fails (gap out of range): its latched alert keeps its vote, nothing new
    r = run(mon, [(1.1, {'x1': 12.0, 'lag1': 250.0, 'gap': -0.5}, base)])[1.1]
    assert r[0].level == 'not_ok' and r[0].asserted == {'vector': 'alert'}
    assert r[2].asserted == {'vector': 'alert'}
    with pytest.raises(ConfigError, match='vector.danger_scale'):
        monitor(**{'vector.danger_scale': 0.5})
