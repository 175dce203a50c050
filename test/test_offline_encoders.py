"""The offline engine's direct CDR encoders of DiagnosticArrays and repeating JointStates write
what rclpy's serializer writes, and the summaries' direct CDR readers read what mcap_ros2
reads (issue 18: the analyzer child and the summary without per-message ROS objects).
"""
from __future__ import annotations

import math

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from rod_rotor_sim.analysis import alarms, stream
from rod_rotor_sim.nodes import cdr

UM = 1e-6
NAMES = ['speed_rpm']
for _p in 'XY':
    NAMES += [f'{_p}_direct_pp', f'{_p}_gap_v', f'{_p}_dc', f'{_p}_0.5X', f'{_p}_1X', f'{_p}_2X']
NAMES += ['centerline_x', 'centerline_y']


def _same(ours: bytes, msg) -> None:
    """Byte for byte; where the bytes differ ours is zero and the reference's byte is padding
    (rclpy leaves it unset), which decoding both as the same message proves.
    """
    ref = serialize_message(msg)
    assert len(ours) == len(ref)
    assert repr(deserialize_message(ours, type(msg))) == repr(msg)
    diff = [i for i, (a, b) in enumerate(zip(ours, ref)) if a != b]
    assert all(ours[i] == 0 for i in diff), diff


def _diag(sec, nsec, statuses, frame_id=''):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    arr = DiagnosticArray(status=[
        DiagnosticStatus(level=bytes([lvl]), name=n, message=m, hardware_id=h,
                         values=[KeyValue(key=k, value=v) for k, v in kvs])
        for lvl, n, m, h, kvs in statuses])
    arr.header.stamp.sec, arr.header.stamp.nanosec = sec, nsec
    arr.header.frame_id = frame_id
    return arr


CASES = [
    [],
    [(0, '', '', '', [])],
    [(1, 'a', 'bc', 'def', [('k', ''), ('', 'v'), ('key', 'value')]),
     (3, 'x' * 7, 'é ü', '', [])],
    [(2, f'/rotor/rotor_monitor: disk_{i} X', 'danger: x05 danger', f'disk_{i}',
      [(f'k{j}', f'{j * 1.5:.6g}') for j in range(i + 3)]) for i in range(4)],
]


@pytest.mark.parametrize('statuses', CASES)
@pytest.mark.parametrize('frame_id', ['', 'abc'])
def test_diagnostic_array(statuses, frame_id):
    _same(cdr.diagnostic_array(7, 123_456_789, statuses, frame_id),
          _diag(7, 123_456_789, statuses, frame_id))


def _alarm_records():
    """Records of every kind: OK, alert, danger, latched, not OK (gap, spikes), NaN values."""
    mon = alarms.AlarmMonitor({'bearing.clearance': 100 * UM, 'alert_delay_s': 0.0,
                               'danger_delay_s': 0.0, 'vector.settle_s': 0.0,
                               'vector.baseline_points': 2})
    out = []
    for k in range(12):
        pos = [1500.0]
        vel = [math.nan]
        for p in 'XY':
            direct = 30.0 if k < 4 else (100.0 if k < 7 else 300.0)
            gap = -1.0 if (p == 'Y' and k == 9) else -10.0
            x1 = 14.0 if k < 5 else 60.0
            pos += [direct * UM, gap, 0.0, (0.0 if k < 6 else 30.0) * UM, x1 * UM, 0.5 * UM]
            vel += [math.nan, math.nan, math.nan, 0.0, 90.0 + 10 * k, math.nan if k == 3 else 0.0]
        pos += [0.0, 0.0]
        vel += [math.nan, math.nan]
        out.append(mon.push_trend('bearing_a', 0.1 * k, NAMES, pos, vel))
    return out


def test_alarm_messages_direct_equal_rclpys():
    from rod_rotor_sim.nodes.monitor_messages import to_cdr, to_messages
    levels = set()
    for records in _alarm_records():
        levels |= {r.level for r in records}
        ref = to_messages(records, '/rotor/rotor_monitor')
        ours = to_cdr(records, '/rotor/rotor_monitor')
        assert [t for t, _ in ours] == [t for t, _ in ref]
        for (_, raw), (_, msg) in zip(ours, ref):
            _same(raw, msg)
    assert {'ok', 'alert', 'danger', 'not_ok'} <= levels       # every kind was encoded
    assert to_cdr([], '/rotor/rotor_monitor') == []


def test_motion_report_direct_equals_rclpys():
    from rod_rotor_sim.nodes.analyzer_messages import motion_report_cdr, to_message
    rep = stream.MotionReport(12.345678901, [
        stream.Status('disk_1 motion', stream.OK, 'period-1, dominant order 1',
                      [('motion', 'period-1'), ('period', 1), ('dominant_order', '1'),
                       ('confidence', 0.987654321), ('running_hz', math.nan),
                       ('poincare_points', 64)]),
        stream.Status('bearing_a motion', stream.WARN, 'rub', [('underlying', 'chaotic')]),
        stream.Status('input', stream.ERROR, '', [('blocks', 3), ('compute_s_total', 0.0),
                                                  ('flag', True)])])
    _, msg = to_message(rep, '/rotor/rotor_analyzer')
    _same(motion_report_cdr(rep, '/rotor/rotor_analyzer'), msg)


@pytest.mark.parametrize('frame_id', ['', 'disk_1', 'abc'])
def test_joint_state_encoder_equals_joint_state(frame_id):
    enc = cdr.JointStateEncoder()
    layouts = [([], 0, 0, 0), (['a', 'bb'], 2, 2, 2), ([], 37, 37, 0), (NAMES, 16, 16, 16),
               (['x_0.5X'], 1, 0, 1)]
    for _ in range(2):                      # the second round from the cached layouts
        for names, a, b, c in layouts:
            pos = [0.5 * i for i in range(a)]
            vel = [math.nan if i == 0 else -1.0 * i for i in range(b)]
            eff = [2.0 + i for i in range(c)]
            assert enc.encode(3, 999_999_999, frame_id, names, pos, vel, eff) == \
                cdr.joint_state(3, 999_999_999, frame_id, names, pos, vel, eff)


# ------------------------------------------------------------------------- summary readers
@pytest.mark.parametrize('statuses', CASES)
def test_summary_reads_diagnostic_arrays(statuses):
    from rod_rotor_sim.recording.arrays import diagnostic_array as _diagnostic_array
    raw = serialize_message(_diag(5, 6, statuses, 'f'))
    sec, nsec, got = _diagnostic_array(raw)
    assert (sec, nsec) == (5, 6)
    assert got == [(n, m, [tuple(kv) for kv in kvs]) for _l, n, m, _h, kvs in statuses]


def test_summary_reads_joint_states_and_time_references():
    from sensor_msgs.msg import JointState, TimeReference

    from rod_rotor_sim.recording.arrays import joint_state as _joint_state
    from rod_rotor_sim.recording.arrays import time_reference as _time_reference
    for names, pos, vel, eff in [([], [], [], []), (['shaft'], [1.5], [2.5], []),
                                 (NAMES[:3], [1.0, 2.0, 3.0], [math.inf, 0.0, -1.0], [7.0])]:
        m = JointState(name=names, position=pos, velocity=vel, effort=eff)
        m.header.stamp.sec, m.header.stamp.nanosec = 9, 10
        m.header.frame_id = 'shaft'
        assert _joint_state(serialize_message(m)) == (9, 10, names, pos, vel)
        assert _joint_state(cdr.joint_state(9, 10, 'shaft', names, pos, vel, eff)) == \
            (9, 10, names, pos, vel)
    for source in ['', '7', '12345']:
        m = TimeReference(source=source)
        m.header.stamp.sec, m.header.stamp.nanosec = 1, 2
        m.time_ref.sec = 3
        assert _time_reference(serialize_message(m)) == (1, 2, source)
    with pytest.raises(ValueError):
        _joint_state(b'\x00\x00\x00\x00' + bytes(40))          # big-endian CDR: not ours
    with pytest.raises(Exception):
        _joint_state(serialize_message(JointState(name=['a', 'b']))[:30])   # truncated
