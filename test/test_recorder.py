"""Recorder node against real publishers in other processes (isolated DDS domain).

The traffic publisher is ``python -m benchmarks.bench_recorder --publish``: real message types
(Vector3Stamped probes, PointCloud2 waveform blocks, TimeReference, DiagnosticArray, Clock),
each message carrying its index, and it waits until the recorder has subscribed before sending,
so every published message must be in the file.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest

from conftest import REPO, console_script, wait_for
from rod_rotor_sim import recording
from rod_rotor_sim.recording import LogError, McapLog

pytestmark = pytest.mark.ros


def _publisher(spawn, *extra):
    return spawn(sys.executable, '-m', 'benchmarks.bench_recorder', '--publish', *extra,
                 cwd=REPO)


def _json_lines(out):
    return [json.loads(line) for line in out.splitlines() if line.startswith('{')]


def _read_with_rosbags(path: Path):
    """Independent reader: rosbags' own MCAP parser and CDR deserializer."""
    from rosbags.rosbag2.storage_mcap import McapReader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    reader = McapReader(path)
    reader.open()
    try:
        out = {}
        for conn, _, raw in reader.messages(reader.connections):
            out.setdefault(conn.topic, []).append(store.deserialize_cdr(raw, conn.msgtype))
        return out
    finally:
        reader.close()


def _index(topic, msg):
    """The publisher's message index carried in each type."""
    name = type(msg).__name__
    if 'Vector3Stamped' in name:
        return int(msg.vector.x)
    if 'PointCloud2' in name:
        import numpy as np
        return int(np.frombuffer(bytes(msg.data), dtype=np.float64)[0])
    if 'TimeReference' in name:
        return int(msg.source)
    if 'DiagnosticArray' in name:
        return int(msg.status[0].message)
    if 'Clock' in name:
        return None
    raise AssertionError(f'unexpected {topic} {name}')


def test_everything_published_is_recorded_and_reads_back_independently(spawn, tmp_path):
    out = tmp_path / 'run.mcap'
    rec = spawn(console_script('recorder'), '-o', out, '--ros-args', '-r', '__ns:=/rotor')
    pub = _publisher(spawn, '--duration', '3', '--probe-rate', '500', '--block-rate', '50',
                     '--clock-rate', '100', '--late-after', '1.0')
    pub_out, _ = pub.proc.communicate(timeout=90)       # it ends by itself after 3 s
    assert pub.proc.returncode == 0, pub_out
    sent = _json_lines(pub_out)[-1]['topics']
    rc, rec_out = rec.stop(signal.SIGINT)
    assert rc == 0, rec_out
    assert 'wrote' in rec_out

    log = McapLog(out)
    strict = Counter(ch.topic for ch, _, _ in log.messages())      # strict: file is finished
    assert log.scan.complete and not log.scan.problems
    got = _read_with_rosbags(out)
    # the recorder's own status on /diagnostics (one per graph poll) is in the file too: the
    # readers' matches and messages written per topic, as the recorder saw them
    own = [m for m in got['/diagnostics']
           if m.status[0].name == '/rotor/rotor_recorder: recording']
    got['/diagnostics'] = [m for m in got['/diagnostics'] if m not in own]
    strict['/diagnostics'] -= len(own)
    assert len(own) >= 4                                # >= 3 s at a 0.5 s poll
    seen = [{kv.key: kv.value for kv in m.status[0].values} for m in own]
    seen = [v for v in seen if '/rotor/probe matched' in v]
    assert max(int(v['/rotor/probe matched']) for v in seen) == 1     # the one publisher
    written = [int(v['/rotor/probe messages']) for v in seen]
    assert written == sorted(written) and 0 < written[-1] <= sent['/rotor/probe']['count']
    assert {t: v['count'] for t, v in sent.items()} == {t: strict[t] for t in sent}
    assert sent['/rotor/late']['count'] > 0            # the topic that appeared later

    for topic, v in sent.items():
        idx = [_index(topic, m) for m in got[topic]]
        if idx and idx[0] is not None:
            assert idx == list(range(v['count'])), topic          # same messages, in order
        assert len(got[topic]) == v['count']
    # rosbag2 layout details
    assert log.header.profile == 'ros2'
    for ch in log.channels.values():
        schema = log.schemas[ch.schema_id]
        assert schema.encoding == 'ros2msg' and ch.message_encoding == 'cdr'
        assert ch.metadata['topic_type_hash'] == recording.type_hash(schema.name)
        assert 'reliability: reliable' in ch.metadata['offered_qos_profiles']
    meta = log.rosbag2_metadata()['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    counts['/diagnostics'] -= len(own)
    assert all(counts[t] == v['count'] for t, v in sent.items())
    assert '/rosout' not in strict and '/parameter_events' in counts


def test_sigkill_loses_at_most_one_second_and_recover_gives_back_the_rest(spawn, tmp_path):
    out = tmp_path / 'killed.mcap'
    rec = spawn(console_script('recorder'), '-o', out, '--ros-args', '-r', '__ns:=/rotor')
    pub = _publisher(spawn, '--duration', '6', '--probe-rate', '400', '--block-rate', '35',
                     '--diag-rate', '0', '--keyphasor-rate', '0')
    line = pub.proc.stdout.readline()
    while line and '"ready"' not in line:
        line = pub.proc.stdout.readline()
    assert '"ready"' in line
    # let it record a while, then kill it while messages keep flowing
    wait_for(lambda: out.exists() and out.stat().st_size > 60_000, timeout=30,
             what='recorder to write data')
    kill_ns = time.time_ns()
    rec.proc.send_signal(signal.SIGKILL)
    rec.proc.wait(timeout=10)
    pub_out, _ = pub.proc.communicate(timeout=60)
    assert pub.proc.returncode == 0, pub_out

    with pytest.raises(LogError, match='truncated|unfinished'):
        list(McapLog(out).messages())
    fixed = tmp_path / 'fixed.mcap'
    res = subprocess.run([console_script('rod-rotor-sim'), 'mcap', 'recover', str(out),
                          str(fixed)], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    log = McapLog(fixed)
    last = {}
    n = Counter()
    for ch, _, msg in log.messages():           # strict: the recovered file is intact
        n[ch.topic] += 1
        last[ch.topic] = msg.log_time
    assert log.scan.complete
    lost_s = (kill_ns - last['/rotor/probe']) / 1e9
    assert lost_s <= 1.0, f'lost the last {lost_s:.2f} s'
    # what survived is the uninterrupted beginning of the stream (no holes)
    got = _read_with_rosbags(fixed)['/rotor/probe']
    assert [int(m.vector.x) for m in got] == list(range(len(got)))
    assert n['/rotor/probe'] == len(got) > 0
    print(f'SIGKILL: recovered {len(got)} probe messages, last one {lost_s:.3f} s before kill')


def test_parameter_changes_are_recorded_and_sigterm_finishes_the_file(spawn, rclpy_context,
                                                                      tmp_path):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    out = tmp_path / 'params.mcap'
    node = rclpy.create_node('rotor_simulator', namespace='/rotor', context=rclpy_context)
    node.declare_parameter('speed_rpm', 2000.0)
    node.declare_parameter('contact.kb', 1.686e7)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    try:
        rec = spawn(console_script('recorder'), '--ros-args', '-r', '__ns:=/rotor',
                    '-p', f'output:={out}')
        # the recorder is listening once it is a subscriber of our /parameter_events
        wait_for(lambda: node.count_subscribers('/parameter_events') >= 1, timeout=30,
                 spin=lambda: ex.spin_once(timeout_sec=0.05), what='recorder subscription')
        size0 = out.stat().st_size
        node.set_parameters([Parameter('speed_rpm', value=3500.0)])
        node.set_parameters([Parameter('contact.kb', value=3.0e7)])
        # stop only once the recorder has the events: it writes a chunk within 0.5 s
        wait_for(lambda: out.stat().st_size > size0, timeout=20,
                 spin=lambda: ex.spin_once(timeout_sec=0.05), what='events in the file')
        rc, rec_out = rec.stop(signal.SIGTERM)
    finally:
        ex.remove_node(node)
        node.destroy_node()
    assert rc == 0, rec_out
    from rod_rotor_sim.recording.logs import parameter_changes
    log = McapLog(out)
    list(log.messages())
    assert log.scan.complete and 'rosbag2' in log.metadata     # SIGTERM finished the file
    changes = [(c.node, c.name, c.value) for c in parameter_changes(out)]
    assert ('/rotor/rotor_simulator', 'speed_rpm', 3500.0) in changes
    assert ('/rotor/rotor_simulator', 'contact.kb', 3.0e7) in changes
    res = subprocess.run([console_script('rod-rotor-sim'), 'mcap', 'info', str(out)],
                         capture_output=True, text=True, timeout=60)
    assert 'speed_rpm = 3500' in res.stdout, res.stdout


def test_topic_selection(rclpy_context, tmp_path):
    from rclpy.parameter import Parameter
    from rod_rotor_sim.nodes.recorder import Recorder
    default = Recorder(context=rclpy_context, namespace='/rig2', parameter_overrides=[
        Parameter('output', value=str(tmp_path / 'a.mcap'))])
    try:
        assert default.wanted('/rig2/bearing_a/displacement')
        assert default.wanted('/clock') and default.wanted('/diagnostics')
        assert default.wanted('/parameter_events')
        assert not default.wanted('/rotor/bearing_a/displacement')
        assert not default.wanted('/rosout') and not default.wanted('/rig2/_hidden')
    finally:
        default.close()
        default.destroy_node()
    chosen = Recorder(context=rclpy_context, namespace='/rig2', parameter_overrides=[
        Parameter('output', value=str(tmp_path / 'b.mcap')),
        Parameter('topics', value=['speed', '/rotor/.*/displacement'])])
    try:
        assert chosen.wanted('/rig2/speed') and not chosen.wanted('/rig2/speedx')
        assert chosen.wanted('/rotor/disk_1/displacement')
        assert not chosen.wanted('/clock')
    finally:
        chosen.close()
        chosen.destroy_node()
    # close() finished both files (footer written); nothing was spun, so they hold no message
    for name in ('a.mcap', 'b.mcap'):
        log = McapLog(tmp_path / name)
        topics = {ch.topic for ch, _, _ in log.messages()}
        assert log.scan.complete, (name, log.scan.intact())
        assert not topics, (name, topics)
