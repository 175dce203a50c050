"""The offline back-end's direct CDR encoders write what rclpy's serializer writes."""
from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from rod_rotor_sim.nodes import cdr
from rod_rotor_sim.nodes import simulator_messages as SM


def _same(ours: bytes, msg) -> None:
    """Byte for byte, with the alignment bytes (unspecified in CDR) masked: a byte of ours
    that is zero may differ only where the reference's content is padding, which decoding both
    as the same message proves.
    """
    ref = serialize_message(msg)
    assert len(ours) == len(ref)
    assert repr(deserialize_message(ours, type(msg))) == repr(msg)
    diff = [i for i, (a, b) in enumerate(zip(ours, ref)) if a != b]
    assert all(ours[i] == 0 for i in diff), diff


@pytest.mark.parametrize('names, n', [([], 0), (['speed_rpm', 'X_direct_pp'], 2),
                                      ([], 37), (['x_0.5X', 'x_1X', 'y_2X'], 3)])
def test_joint_state(names, n):
    from sensor_msgs.msg import JointState
    rng = np.random.default_rng(n)
    pos, vel, eff = rng.normal(size=(3, n)).tolist()
    if n:
        vel[0] = math.nan
    msg = JointState(name=names, position=pos, velocity=vel, effort=eff)
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345_678_901
    msg.header.frame_id = 'disk_1'
    _same(cdr.joint_state(12, 345_678_901, 'disk_1', names, pos, vel, eff), msg)


def test_clock_and_time_reference():
    _same(cdr.clock(7, 999_999_999), SM.clock_msg(7.999999999))
    msg = SM.keyphasor_msg(3.25, 81)
    _same(cdr.time_reference(3, 250_000_000, 'shaft', 3, 250_000_000, '81'), msg)


@pytest.mark.parametrize('width', [1, 256, 300])
def test_waveform(width):
    rows = np.random.default_rng(width).normal(size=(width, len(SM.WAVEFORM_FIELDS)))
    rows[:, 0] = 5.0 + 1e-4 * np.arange(width)
    msg = SM.waveform_msg(rows)
    enc = cdr.WaveformEncoder(SM.WAVEFORM_FIELDS)
    _same(enc.encode(msg.header.stamp.sec, msg.header.stamp.nanosec, rows), msg)
    with pytest.raises(ValueError):
        enc.encode(0, 0, rows[:, :5])


def test_point_stamped():
    from geometry_msgs.msg import PointStamped
    msg = PointStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 4, 5
    msg.header.frame_id = 'bearing_b'
    msg.point.x, msg.point.y = 1.5e-5, -2.25e-6
    _same(cdr.point_stamped(4, 5, 'bearing_b', 1.5e-5, -2.25e-6), msg)


def test_offline_result_bytes_are_the_analyzer_nodes_messages():
    # every analyzer result kind, encoded by the offline back-end and by the node's path
    from rod_rotor_sim.analysis import stream
    from rod_rotor_sim.nodes.analyzer_messages import to_message
    from rod_rotor_sim.scenario.offline import encode_result
    results = [stream.PoincarePoint(1.25, 'disk_2', 3e-5, -1e-5),
               stream.Spectrum(2.5, 'bearing_a', [1.0, 2.0], [0.5, 1.0], [1e-6, 2e-6]),
               stream.OrderFit(2.5, 'disk_1', ['x_1X', 'y_1X'], [1e-5, 2e-5], [10.0, 20.0],
                               [1.0, 1.0]),
               stream.Trend(3.0, 'bearing_b', ['speed_rpm', 'X_1X'], [2141.8, 1e-5],
                            [math.nan, 45.0], [math.nan, 1.0]),
               stream.MotionReport(3.0, [stream.Status('disk_1 motion', stream.OK,
                                                       'period-1', [('period', 1)])])]
    for r in results:
        topic, msg = to_message(r, '/rotor/rotor_analyzer')
        t2, raw = encode_result(r)
        assert t2 == (topic if topic.startswith('/') else f'/rotor/{topic}')
        _same(raw, msg)
