"""MCAP file side without DDS: schemas, rosbag2 layout, truncation, bit flips, recover, CLI."""
from __future__ import annotations

import subprocess

import numpy as np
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


# --------------------------------------------------------------------------------------------
# Issue 21, item 12: reading through the index, blocks decoded as arrays, streamed trends

def _mixed_log(path, frames=('a', 'bc', 'def')):
    """Three topics in chunks of their own and shared ones: probes (frame ids of three
    lengths, padded to one message size), waveform blocks (float64 rows, two widths), a
    keyphasor; returns what was written per topic: [(log time, serialized bytes)].
    """
    import numpy as np
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import PointCloud2, PointField, TimeReference
    clock = FakeClock()
    w = Rosbag2McapWriter(path, chunk_interval=0.049, monotonic=clock)
    topics = {'/r/bearing_a/displacement': 'geometry_msgs/msg/Vector3Stamped',
              '/r/waveform': 'sensor_msgs/msg/PointCloud2',
              '/r/keyphasor': 'sensor_msgs/msg/TimeReference'}
    for t, ty in topics.items():
        w.add_topic(t, ty, [recording.qos_dict(depth=10)])
    names = ['t', 'angle', 'xA', 'yA']
    fields = [PointField(name=n, offset=8 * k, datatype=PointField.FLOAT64, count=1)
              for k, n in enumerate(names)]
    written = {t: [] for t in topics}
    done = {t: [] for t in topics}
    t0 = 1_700_000_000_000_000_000
    rng = np.random.default_rng(3)
    for i in range(600):
        clock.t = (i // 40) * 0.05
        phase = (i // 40) % 3            # 0: probes only, 1: waveform only, 2: all
        stamp = divmod(i * 1_000_000, 1_000_000_000)
        if phase in (0, 2):
            m = Vector3Stamped()
            m.header.stamp.sec, m.header.stamp.nanosec = stamp
            m.header.frame_id = frames[i % len(frames)]
            m.vector.x, m.vector.y, m.vector.z = rng.normal(size=3)
            written['/r/bearing_a/displacement'].append((t0 + i * 1_000_000,
                                                         serialize_message(m)))
        if phase in (1, 2) and i % 4 == 0:
            n = 8 if i % 8 else 5
            rows = rng.normal(size=(n, 4))
            rows[:, 0] = i * 1e-3 + np.arange(n) * 1e-5
            m = PointCloud2(height=1, width=n, fields=fields, point_step=32, row_step=32 * n,
                            data=rows.tobytes(), is_dense=True)
            m.header.stamp.sec, m.header.stamp.nanosec = stamp
            m.header.frame_id = 'rotor'
            written['/r/waveform'].append((t0 + i * 1_000_000 + 1, serialize_message(m)))
        if phase == 2 and i % 10 == 0:
            m = TimeReference(source=str(i))
            m.header.stamp.sec, m.header.stamp.nanosec = stamp
            written['/r/keyphasor'].append((t0 + i * 1_000_000 + 2, serialize_message(m)))
        for t in topics:
            while len(done[t]) < len(written[t]):
                log_ns, data = written[t][len(done[t])]
                w.write(t, data, log_ns)
                done[t].append(log_ns)
    w.finish()
    return written


def test_indexed_reading_equals_the_tolerant_walk_and_skips_other_chunks(
        tmp_path, monkeypatch):
    from rod_rotor_sim.recording import reader
    path = tmp_path / 'mixed.mcap'
    written = _mixed_log(path)
    log = McapLog(path)
    idx = log.index()
    assert idx is not None and idx.statistics.message_count == sum(map(len, written.values()))
    for topic in written:
        def wanted(ch, _sc, topic=topic):
            return ch.topic == topic
        got = [(m.log_time, m.data) for _, _, m in McapLog(path).messages(wanted=wanted)]
        walk = [(m.log_time, m.data) for ch, _, m in McapLog(path).messages()
                if ch.topic == topic]
        assert got == walk == sorted(written[topic])
    # chunks that hold no wanted channel are not even decompressed
    calls = []
    real = reader._decompress
    monkeypatch.setattr(reader, '_decompress', lambda *a, **k: calls.append(1) or real(*a, **k))
    n = sum(len(b) for b in McapLog(path).blocks(lambda ch, _sc: ch.topic == '/r/keyphasor'))
    with_key = sum(1 for c in idx.chunks if any(
        idx.channels[cid].topic == '/r/keyphasor' for cid in c.message_index_offsets))
    assert n == len(written['/r/keyphasor']) and len(calls) == with_key < len(idx.chunks)
    # every channel, interleaved by log time within a chunk: the walk's order
    allm = [(ch.topic, m.log_time) for ch, _, m in McapLog(path).messages(wanted=lambda *_: 1)]
    assert allm == [(ch.topic, m.log_time) for ch, _, m in McapLog(path).messages()]


def test_index_is_not_trusted_when_the_summary_is_damaged_or_missing(tmp_path):
    path = tmp_path / 'mixed.mcap'
    written = _mixed_log(path)
    data = bytearray(path.read_bytes())
    log = McapLog(path)
    start = log.index().summary_start
    data[start + 20] ^= 0xFF                    # inside the summary: its CRC fails
    bad = tmp_path / 'bad_summary.mcap'
    bad.write_bytes(bytes(data))
    assert McapLog(bad).index() is None
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(path.read_bytes()[:start - 5])
    assert McapLog(cut).index() is None
    for p in (bad, cut):                        # the tolerant walk answers instead
        got = [m.data for _, _, m in McapLog(p).messages(
            partial=True, wanted=lambda ch, _sc: ch.topic == '/r/waveform')]
        assert got == [d for _, d in sorted(written['/r/waveform'])][:len(got)] and got


def test_summary_from_the_index_equals_the_full_pass(tmp_path):
    from rod_rotor_sim.recording import logs
    path = tmp_path / 'mixed.mcap'
    _mixed_log(path)
    quick, full = logs.summarize(path), logs.summarize(path, verify=True)
    assert not quick.verified and full.verified and quick.complete and full.complete
    assert (quick.start_ns, quick.end_ns, quick.messages) == \
        (full.start_ns, full.end_ns, full.messages)
    for t, a in full.topics.items():
        b = quick.topics[t]
        assert (b.type_name, b.count, b.first_ns, b.last_ns, b.bytes) == \
            (a.type_name, a.count, a.first_ns, a.last_ns, a.bytes), t


def test_array_decoders_equal_the_generic_decoder(tmp_path):
    import numpy as np
    from rod_rotor_sim.recording import arrays
    from rod_rotor_sim.recording.logs import decoded_messages
    path = tmp_path / 'mixed.mcap'
    _mixed_log(path)
    ref = [(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.vector.x, m.vector.y,
            m.vector.z, m.header.frame_id) for _, _, _, m in decoded_messages(
                path, lambda t, _ty: t.endswith('/displacement'))]
    got = []
    for b in McapLog(path).blocks(lambda ch, _sc: ch.topic.endswith('/displacement')):
        assert isinstance(b.payloads, np.ndarray)      # fixed size: one uint8 array
        t, xyz = arrays.vector3_stamped(b.payloads)
        rows = np.column_stack([t, xyz]).tolist()
        got += [(*row, f) for row, f in zip(rows, arrays.frame_ids(b.payloads))]
    assert len({r[4] for r in ref}) == 3 and got == ref
    # waveform blocks: float64 rows, blocks of two widths (the list path and the array path)
    ref = np.vstack([np.frombuffer(bytes(m.data), '<f8').reshape(m.width, -1)
                     for _, _, _, m in decoded_messages(path, lambda t, _ty: 'waveform' in t)])
    cache, parts = {}, []
    for b in McapLog(path).blocks(lambda ch, _sc: 'waveform' in ch.topic):
        names, rows, stamps = arrays.waveform_rows(b.payloads, cache)
        assert names == ['t', 'angle', 'xA', 'yA'] and len(stamps) and len(rows)
        parts.append(rows)
    assert np.array_equal(np.vstack(parts), ref)
    with pytest.raises(arrays.NotThisLayout):
        arrays.vector3_stamped(np.zeros((2, 64), np.uint8))      # not little-endian CDR


def _rotor_log(path, revs=160, spr=50, rpm=1800.0):
    """A waveform of ``revs`` revolutions (1X + 0.5X at bearing_a, a slow run-up)."""
    import numpy as np
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import PointCloud2, PointField
    from rod_rotor_sim.params.vocabulary import DOF_NAMES
    names = ['t', 'angle', 'speed_rpm', *DOF_NAMES]
    fields = [PointField(name=nm, offset=8 * k, datatype=PointField.FLOAT64, count=1)
              for k, nm in enumerate(names)]
    w = Rosbag2McapWriter(path, chunk_size=1 << 16)
    w.add_topic('/rotor/waveform', 'sensor_msgs/msg/PointCloud2', [recording.qos_dict()])
    n = revs * spr
    t = np.arange(n) * (60.0 / rpm / spr)
    w0 = rpm * np.pi / 30
    ang = w0 * t + 0.02 * t ** 2
    q = np.zeros((n, len(DOF_NAMES)))
    q[:, 0] = 3e-6 * np.cos(ang - 0.4) + 1e-6 * np.cos(0.5 * ang)
    q[:, 1] = 2e-6 * np.sin(ang - 0.4) + 5e-7
    rows = np.column_stack([t, ang, np.gradient(ang, t) * 30 / np.pi, q])
    t0 = 1_700_000_000_000_000_000
    for k in range(0, n, spr):
        blk = rows[k:k + spr]
        m = PointCloud2(height=1, width=len(blk), fields=fields, point_step=8 * len(names),
                        row_step=8 * len(names) * len(blk), data=blk.tobytes(), is_dense=True)
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(round(blk[0, 0] * 1e9)),
                                                            1_000_000_000)
        w.write('/rotor/waveform', serialize_message(m), t0 + int(blk[0, 0] * 1e9))
    w.finish()


def test_streamed_trend_equals_the_whole_record_trend(tmp_path):
    import numpy as np
    from rod_rotor_sim.analysis.display_figures import trend_vectors
    from rod_rotor_sim.analysis.displays import keyphasor_from_angle
    from rod_rotor_sim.recording.series import StreamedRecord, load_record
    path = tmp_path / 'rotor.mcap'
    _rotor_log(path)
    whole = load_record(path)
    whole.keyphasor = keyphasor_from_angle(whole.t, whole.angle)    # as the streamed one
    for w in (2, 4):
        ref = trend_vectors(whole, 'bearing_a', w)
        rec = StreamedRecord(path, 'bearing_a', segment_samples=1500)   # ~30 revolutions
        got = trend_vectors(rec, 'bearing_a', w)
        assert rec.samples >= len(whole.t) and len(ref[0][1]) > 100
        for (na, a), (nb, b) in zip(ref, got):
            assert na == nb and len(a) == len(b)
            for f in ('t0', 't1', 'rpm', 'direct_pp', 'mean', 'x1', 'x2', 'x05'):
                x, y = getattr(a, f), getattr(b, f)
                assert np.allclose(x, y, rtol=1e-8, atol=1e-14, equal_nan=True), (w, na, f)


def test_streamed_reading_holds_memory_independent_of_the_log_length(tmp_path):
    """Peak Python/numpy allocation (tracemalloc) of a streamed trend and of reading every
    waveform block: a log 4x longer must not need more than a little extra memory.
    """
    import tracemalloc
    from rod_rotor_sim.analysis.display_figures import trend_vectors
    from rod_rotor_sim.recording import arrays
    from rod_rotor_sim.recording.series import StreamedRecord
    peaks = {}
    for revs in (200, 200, 800):        # the first pass warms up (imports, caches)
        path = tmp_path / f'r{revs}.mcap'
        if not path.exists():
            _rotor_log(path, revs=revs)
        tracemalloc.start()
        trend_vectors(StreamedRecord(path, 'bearing_a', segment_samples=2000), 'bearing_a', 2)
        cache = {}
        for b in McapLog(path).blocks(lambda ch, _sc: 'waveform' in ch.topic):
            arrays.waveform_rows(b.payloads, cache)
        peaks[revs] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    # the per-revolution results (8 fields x revolutions) grow; the samples held do not
    # (the whole record: 2.4 MB -> 9.6 MB here)
    assert peaks[800] < 1.3 * peaks[200], peaks


def test_streamed_record_draws_the_per_revolution_displays_only(tmp_path):
    import numpy as np
    from rod_rotor_sim.analysis import displays as D
    from rod_rotor_sim.analysis.display_figures import DisplayError, render, trend_vectors
    from rod_rotor_sim.analysis.displays import keyphasor_from_angle
    from rod_rotor_sim.recording.series import StreamedRecord, load_record
    path = tmp_path / 'rotor.mcap'
    _rotor_log(path)
    whole = load_record(path)
    whole.keyphasor = keyphasor_from_angle(whole.t, whole.angle)
    rec = StreamedRecord(path, 'bearing_a', segment_samples=1500)
    for (_, a), (_, b) in zip(trend_vectors(whole, 'bearing_a', 2),
                              trend_vectors(rec, 'bearing_a', 2)):
        ba, bb = D.bin_by_speed(a, 10.0), D.bin_by_speed(b, 10.0)       # the Bode table
        assert np.allclose(ba.rpm, bb.rpm) and np.allclose(ba.vec, bb.vec, rtol=1e-8)
    for kind in ('trend', 'bode', 'polar'):
        files = render(rec, kind, 'bearing_a', tmp_path / 'out', csv=True)
        assert [f.suffix for f in files] == ['.png', '.csv'] and files[0].stat().st_size
    with pytest.raises(DisplayError, match='streamed record gives trend, bode, polar only'):
        render(rec, 'orbit', 'bearing_a', tmp_path / 'out')


def test_row_gather_equals_slicing_each_row_and_refuses_a_row_past_the_end():
    from rod_rotor_sim.recording.reader import _rows_at
    raw = np.random.default_rng(3).integers(0, 256, 1000, dtype=np.uint8)
    starts = np.array([0, 7, 500, 938], np.int64)             # the last row ends at the end
    got = _rows_at(raw, starts, 62)
    assert got.shape == (4, 62) and got.flags.writeable
    for row, s in zip(got, starts):
        assert np.array_equal(row, raw[s:s + 62])
    assert _rows_at(raw, starts[:0], 62).shape == (0, 62)
    assert _rows_at(raw, starts, 0).shape == (4, 0)
    with pytest.raises(IndexError):
        _rows_at(raw, np.array([939]), 62)
    with pytest.raises(IndexError):
        _rows_at(raw[:10], np.array([0]), 62)
