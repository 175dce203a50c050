"""Replay node: timing, /clock, looping, and clear errors for damaged or foreign files."""
from __future__ import annotations

import signal
import subprocess

import pytest

from conftest import console_script, wait_for
from rod_rotor_sim import recording
from test_mcap_io import write_log

pytestmark = pytest.mark.ros
TOPIC = '/rotor/bearing_a/displacement'


def _subscribe(rclpy_context, topics):
    import rclpy
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock
    node = rclpy.create_node('replay_listener', context=rclpy_context)
    got = {t: [] for t in topics}
    qos = rclpy.qos.QoSProfile(depth=1000, reliability=rclpy.qos.ReliabilityPolicy.RELIABLE)
    for t in topics:
        typ = Clock if t == '/clock' else Vector3Stamped
        # the publisher's own send time (DDS source timestamp, ns), not when this process got
        # round to the message: a test process starved for a moment on a loaded machine takes
        # the first messages late and the rest in a burst, which shortened the span it saw
        node.create_subscription(
            typ, t, lambda m, info, t=t: got[t].append((1e-9 * info['source_timestamp'], m)),
            qos)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    return node, ex, got


def test_replay_keeps_scaled_timing_and_publishes_clock(spawn, rclpy_context, tmp_path):
    path = tmp_path / 'log.mcap'
    t0 = write_log(path, n=200, per_chunk=50, extra=False)       # 200 msgs over 0.199 s
    node, ex, got = _subscribe(rclpy_context, [TOPIC, '/clock'])
    try:
        # 2 s after the match, not 0.5: on a loaded CI machine the subscriber's side of the
        # match (of the data topic and /clock) can take longer, and the log lasts only 0.4 s
        # (one rerun in a fresh-clone CI, cause not seen: rerunfailures keeps no trace)
        rep = spawn(console_script('replay'), path, '--rate', '0.5', '--ros-args',
                    '-p', 'wait_for_subscribers:=1', '-p', 'start_delay:=2.0')
        wait_for(lambda: len(got[TOPIC]) >= 200, timeout=60,
                 spin=lambda: ex.spin_once(timeout_sec=0.05), what='200 replayed messages')
        rc, out = rep.stop(signal.SIGINT, timeout=20)
    finally:
        ex.remove_node(node)
        node.destroy_node()
    assert rc == 0, out
    xs = [m.vector.x for _, m in got[TOPIC]]
    assert xs == [float(i) for i in range(200)]
    # rate 0.5 stretches 0.199 s of log to >= 0.398 s of wall time (lower bound only), as
    # the replay sent them
    span = got[TOPIC][-1][0] - got[TOPIC][0][0]
    assert span >= 0.9 * 0.398, span
    clocks = [m.clock.sec * 1_000_000_000 + m.clock.nanosec for _, m in got['/clock']]
    assert clocks and all(t0 <= c <= t0 + 199_000_000 for c in clocks)
    assert clocks == sorted(clocks)


def test_replay_loops_until_stopped(spawn, rclpy_context, tmp_path):
    path = tmp_path / 'log.mcap'
    write_log(path, n=50, per_chunk=50, extra=False)
    node, ex, got = _subscribe(rclpy_context, [TOPIC])
    try:
        rep = spawn(console_script('replay'), path, '--rate', '5', '--loop', '--ros-args',
                    '-p', 'wait_for_subscribers:=1', '-p', 'clock:=false')
        wait_for(lambda: len(got[TOPIC]) >= 120, timeout=60,
                 spin=lambda: ex.spin_once(timeout_sec=0.05), what='several passes')
        rc, out = rep.stop(signal.SIGINT, timeout=20)
    finally:
        ex.remove_node(node)
        node.destroy_node()
    assert rc == 0, out
    xs = [m.vector.x for _, m in got[TOPIC]]
    # contiguous and wrapping 49 -> 0: the loop replays the whole log again and again
    first = int(xs[0])
    assert xs[:100] == [float((first + i) % 50) for i in range(100)]


def _run_replay(*args, timeout=60):
    res = subprocess.run([console_script('replay'), *map(str, args)], capture_output=True,
                         text=True, timeout=timeout)
    assert 'Traceback' not in res.stderr, res.stderr
    return res


def test_damaged_missing_and_foreign_files_give_clear_errors(ros_env, tmp_path):
    good = tmp_path / 'good.mcap'
    write_log(good, n=400, per_chunk=50)
    data = good.read_bytes()

    res = _run_replay(tmp_path / 'missing.mcap')
    assert res.returncode == 1 and 'no such file' in res.stderr

    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[: len(data) // 2])
    res = _run_replay(cut)
    assert res.returncode == 1 and 'truncated or unfinished' in res.stderr
    assert 'mcap recover' in res.stderr

    from mcap.reader import make_reader
    with open(good, 'rb') as fh:
        ci = make_reader(fh).get_summary().chunk_indexes[1]
    flipped = bytearray(data)
    flipped[ci.chunk_start_offset + ci.chunk_length - 20] ^= 0x04
    bad = tmp_path / 'flip.mcap'
    bad.write_bytes(bytes(flipped))
    res = _run_replay(bad)
    assert res.returncode == 1 and 'corrupt chunk' in res.stderr
    # asked to, it plays what is readable (the other chunks) at high speed
    res = _run_replay(bad, '--allow-partial', '--rate', '50')
    in_chunk = (ci.message_end_time - ci.message_start_time) // 1_000_000 + 1
    assert res.returncode == 0, res.stderr
    assert f'published {401 - in_chunk} messages' in res.stderr

    foreign = tmp_path / 'foreign.mcap'
    w = recording.Rosbag2McapWriter(foreign)
    w.add_topic('/thing', 'no_such_msgs/msg/Thing', [recording.qos_dict()],
                schema_text='float64 x\n', hash_string='')
    w.write('/thing', b'\x00\x01\x00\x00' + b'\x00' * 8, 1_000_000_000)
    w.finish()
    res = _run_replay(foreign)
    assert res.returncode == 1 and 'unknown message type' in res.stderr
    assert 'no_such_msgs/msg/Thing' in res.stderr

    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'\x00' * 100)
    res = _run_replay(junk)
    assert res.returncode == 1 and 'not an MCAP file' in res.stderr
