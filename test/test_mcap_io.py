"""MCAP file side without DDS: schemas, rosbag2 layout, truncation, bit flips, recover, CLI."""
from __future__ import annotations

import subprocess

import pytest
import yaml

from rod_rotor_sim import recording
from rod_rotor_sim.recording import LogError, McapLog, Rosbag2McapWriter

from conftest import console_script


class FakeClock:
    """Monotonic clock the test advances, so chunk boundaries are deterministic."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def _probe(i):
    from geometry_msgs.msg import Vector3Stamped
    m = Vector3Stamped()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(i * 1_000_000, 1_000_000_000)
    m.header.frame_id = 'bearing_a'
    m.vector.x, m.vector.y = float(i), -1e-6 * i
    return m


def write_log(path, n=400, per_chunk=50, extra=True):
    """Write n probe messages at 1 kHz (log time), one chunk per ``per_chunk`` messages."""
    from rclpy.serialization import serialize_message
    clock = FakeClock()
    w = Rosbag2McapWriter(path, chunk_interval=0.049, monotonic=clock)
    w.add_topic('/rotor/bearing_a/displacement', 'geometry_msgs/msg/Vector3Stamped',
                [recording.qos_dict(depth=1000)])
    t0 = 1_700_000_000_000_000_000
    for i in range(n):
        clock.t = (i // per_chunk) * 0.05
        w.write('/rotor/bearing_a/displacement', serialize_message(_probe(i)), t0 + i * 1_000_000)
    if extra:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        w.add_topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', [recording.qos_dict()])
        d = DiagnosticArray(status=[DiagnosticStatus(name='x: motion', message='period-1')])
        w.write('/diagnostics', serialize_message(d), t0 + n * 1_000_000)
    w.finish()
    return t0


def test_schema_text_has_dependencies_depth_first_once():
    text = recording.ros2msg_schema('sensor_msgs/msg/PointCloud2')
    deps = [line[5:] for line in text.splitlines() if line.startswith('MSG: ')]
    assert deps == ['std_msgs/Header', 'builtin_interfaces/Time', 'sensor_msgs/PointField']
    assert text.count('=' * 80) == 3
    assert recording.type_hash('sensor_msgs/msg/PointCloud2').startswith('RIHS01_')
    with pytest.raises(recording.SchemaNotFound, match='no_such_msgs/msg/Nope'):
        recording.ros2msg_schema('no_such_msgs/msg/Nope')


def test_written_file_is_rosbag2_layout_and_decodes_with_two_readers(tmp_path):
    path = tmp_path / 'a.mcap'
    write_log(path, n=120)
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(path, 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()], validate_crcs=True)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        for schema in summary.schemas.values():
            assert schema.encoding == 'ros2msg'
        for ch in summary.channels.values():
            assert ch.message_encoding == 'cdr'
            qos = yaml.safe_load(ch.metadata['offered_qos_profiles'])
            assert qos[0]['reliability'] == 'reliable'
            assert ch.metadata['topic_type_hash'] == recording.type_hash(
                summary.schemas[ch.schema_id].name)
        xs = [m.vector.x for _, _, _, m in reader.iter_decoded_messages(
            topics=['/rotor/bearing_a/displacement'])]
        assert xs == [float(i) for i in range(120)]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    info = yaml.safe_load(meta['rosbag2']['serialized_metadata'])['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['message_count'] == 121

    # rosbags (independent implementation) reads the file as a rosbag2 bag: the embedded
    # metadata is exactly a metadata.yaml
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'a.mcap').write_bytes(path.read_bytes())
    (bag / 'metadata.yaml').write_text(meta['rosbag2']['serialized_metadata'])
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as r:
        got = [store.deserialize_cdr(raw, c.msgtype).vector.x
               for c, _, raw in r.messages() if c.topic.endswith('displacement')]
    assert got == xs


def test_truncated_file_clear_error_and_recover_keeps_complete_chunks(tmp_path):
    path = tmp_path / 'full.mcap'
    write_log(path, n=400, per_chunk=50)
    log = McapLog(path)
    list(log.messages())
    chunk_offsets = []
    ends = []
    from mcap.reader import make_reader
    with open(path, 'rb') as fh:
        indexes = make_reader(fh).get_summary().chunk_indexes
    for ci in indexes:
        chunk_offsets.append(ci.chunk_start_offset)
        ends.append(ci.chunk_start_offset + ci.chunk_length)
    # messages are 1 ms apart starting at t0, so the first 4 chunks hold this many
    survivors = (indexes[3].message_end_time - indexes[0].message_start_time) // 1_000_000 + 1
    assert len(chunk_offsets) >= 8
    # cut in the middle of the 5th chunk: 4 complete chunks survive
    cut = (chunk_offsets[4] + ends[4]) // 2
    bad = tmp_path / 'cut.mcap'
    bad.write_bytes(path.read_bytes()[:cut])
    with pytest.raises(LogError, match='truncated'):
        list(McapLog(bad).messages())
    out = tmp_path / 'rec.mcap'
    r = recording.recover(bad, out)
    assert r.messages == survivors and r.chunks_ok == 4 and not r.complete
    assert 195 <= survivors <= 205
    assert len(list(McapLog(out).messages())) == survivors   # strict read: output intact
    from rod_rotor_sim.recording.logs import decoded_messages
    xs = [m.vector.x for *_, m in decoded_messages(out, lambda t, ty: True)]
    assert xs == [float(i) for i in range(survivors)]
    assert log.scan.complete                            # the source of the cut was finished


def test_bit_flip_is_reported_and_partial_read_skips_the_chunk(tmp_path):
    path = tmp_path / 'full.mcap'
    write_log(path, n=400, per_chunk=50)
    from mcap.reader import make_reader
    with open(path, 'rb') as fh:
        ci = make_reader(fh).get_summary().chunk_indexes[2]
    data = bytearray(path.read_bytes())
    data[ci.chunk_start_offset + ci.chunk_length - 20] ^= 0x10     # inside compressed data
    bad = tmp_path / 'flip.mcap'
    bad.write_bytes(bytes(data))
    with pytest.raises(LogError, match='corrupt chunk'):
        list(McapLog(bad).messages())
    log = McapLog(bad)
    n = sum(1 for _ in log.messages(partial=True))
    in_chunk = (ci.message_end_time - ci.message_start_time) // 1_000_000 + 1
    assert n == 400 + 1 - in_chunk and log.scan.chunks_bad == 1


def test_missing_and_non_mcap_files(tmp_path):
    with pytest.raises(LogError, match='no such file'):
        McapLog(tmp_path / 'nope.mcap')
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'hello world, not mcap')
    with pytest.raises(LogError, match='not an MCAP file'):
        McapLog(junk)


def test_cli_info_and_recover(tmp_path, ros_env):
    path = tmp_path / 'a.mcap'
    write_log(path, n=300)
    exe = console_script('rod-rotor-sim')
    res = subprocess.run([exe, 'mcap', 'info', str(path)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert '/rotor/bearing_a/displacement' in res.stdout and ' 300 ' in res.stdout
    assert 'geometry_msgs/msg/Vector3Stamped' in res.stdout and 'finished' in res.stdout
    assert '1000.0' in res.stdout          # 1 kHz from the log times
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(path.read_bytes()[: path.stat().st_size * 2 // 3])
    res = subprocess.run([exe, 'mcap', 'info', str(cut)], capture_output=True, text=True)
    assert res.returncode == 3 and 'NOT finished' in res.stdout and 'Traceback' not in res.stderr
    res = subprocess.run([exe, 'mcap', 'recover', str(cut), str(tmp_path / 'r.mcap')],
                         capture_output=True, text=True)
    assert res.returncode == 0 and 'recovered' in res.stdout, res.stderr
    res = subprocess.run([exe, 'mcap', 'info', str(tmp_path / 'missing.mcap')],
                         capture_output=True, text=True)
    assert res.returncode == 1 and 'no such file' in res.stderr and 'Traceback' not in res.stderr
