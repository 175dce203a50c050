"""The MCAP writer's batch path (issue 18, item 4): ``Rosbag2McapWriter.write_batch``.

What is checked, against references that are not the batch code itself:

* a file written with ``write_batch`` is byte for byte the file that ``write`` makes from the
  same messages one by one in stable log-time order (several topics, write/write_batch mixed,
  none/zstd/lz4, small chunks so blocks are split across chunks);
* its messages (topic, log time, publish time, sequence, bytes, in file order) and per-channel
  counts are those of the same messages written with the ``mcap`` library's own
  ``mcap.writer.Writer``;
* its structure, parsed here with ``struct`` from the MCAP spec: every chunk index points at a
  chunk record with the right length, CRC and time range; every message index entry points at a
  message record of its channel and log time, and together they list each message once; the
  statistics count each channel's messages; the summary offsets point at their groups;
* the readers: ``mcap.reader`` (``iter_messages``, ``get_summary``), ``rosbags``, the project's
  ``McapLog``, ``logs.summarize`` and ``rod-rotor-sim mcap info``;
* bad blocks raise a clear error and change nothing; ``close()`` after an error (also one of
  the compression worker's writes) leaves a file that ``mcap recover`` restores; time-bounded
  chunks still reach the disk without ``finish``.
"""
from __future__ import annotations

import struct
import subprocess
import sys
import time
import zlib

import numpy as np
import pytest

from rod_rotor_sim import recording
from rod_rotor_sim.recording import McapLog, Rosbag2McapWriter
from rod_rotor_sim.recording._chunks import McapChunkWriter

from conftest import console_script

T0 = 1_700_000_000_000_000_000
V3 = 'geometry_msgs/msg/Vector3Stamped'
TOPICS = ('/rotor/bearing_a/displacement', '/rotor/bearing_b/displacement', '/rotor/disk/x')


class FakeClock:
    """Monotonic clock the test sets, so time-bounded chunk closes are deterministic."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def encoder(frame_id='bearing_a'):
    from rod_rotor_sim.nodes.fast_publish import Vector3StampedEncoder
    return Vector3StampedEncoder(frame_id)


def probe_block(n, k0=0, frame_id='bearing_a'):
    """Vector3Stamped messages k0 .. k0+n-1 (1 kHz) as an (n, size) uint8 array."""
    k = np.arange(k0, k0 + n)
    sec, nsec = np.divmod(k * 1_000_000, 1_000_000_000)
    return encoder(frame_id).encode_array(sec, nsec, 1e-6 * k, -2e-6 * k, 0.5)


def new_writer(path, compression='zstd', chunk_size=6000, clock=None, name='bag.mcap'):
    w = Rosbag2McapWriter(path, compression=compression, chunk_size=chunk_size,
                          chunk_interval=0.05, monotonic=clock or FakeClock())
    w.file_name = name                  # the rosbag2 metadata names the file: same in both
    for t in TOPICS:
        w.add_topic(t, V3, [recording.qos_dict(depth=1000)])
    return w


def script(rng):
    """A mixed session: single messages and blocks (one topic or one per message, unsorted
    log times with ties, array and list payloads, sequences, publish times), a topic added
    in the middle.  Returns a list of calls.
    """
    calls = []
    arr = probe_block(400)
    blob = [bytes(r) for r in arr]
    for i in range(5):                                      # write() before any batch
        calls.append(('write', TOPICS[0], blob[i], T0 + i * 1_000_000, None, 0))
    lt = T0 + np.arange(5, 105) * 1_000_000                 # one topic, array, in order
    calls.append(('batch', TOPICS[0], lt, arr[5:105], None, None))
    lt = T0 + rng.integers(0, 300, 150) * 1_000_000         # several topics, unsorted, ties
    tops = [TOPICS[j] for j in rng.integers(0, 3, 150)]
    calls.append(('batch', tops, lt, blob[105:255], lt + 7, np.arange(150) * 3))
    calls.append(('write', TOPICS[2], blob[255], T0 + 5, T0 + 6, 9))
    calls.append(('topic', '/rotor/speed', 'sensor_msgs/msg/JointState'))
    from sensor_msgs.msg import JointState
    from rclpy.serialization import serialize_message
    js = [serialize_message(JointState(name=['shaft'], velocity=[float(i)])) for i in range(30)]
    lt = T0 + np.arange(30)[::-1] * 10_000_000               # reversed: sorted by the writer
    calls.append(('batch', ['/rotor/speed'] * 15 + [TOPICS[1]] * 15, lt,
                  js[:15] + blob[256:271], None, None))
    calls.append(('batch', TOPICS[1], T0 + np.arange(129) * 1_000_000, arr[271:400],
                  T0 + np.arange(129), np.arange(129)))
    calls.append(('batch', TOPICS[1], np.array([], np.int64), [], None, None))   # empty
    return calls


def play(w, calls, one_by_one=False):
    """Run the calls on ``w``; with ``one_by_one`` every batch becomes write() calls in stable
    log-time order (the reference).
    """
    for c in calls:
        if c[0] == 'write':
            w.write(c[1], c[2], c[3], c[4], c[5])
        elif c[0] == 'topic':
            w.add_topic(c[1], c[2])
        elif not one_by_one:
            w.write_batch(*c[1:])
        else:
            _, topics, lt, payloads, pt, seq = c
            for i in np.argsort(lt, kind='stable'):
                t = topics if isinstance(topics, str) else topics[i]
                w.write(t, bytes(payloads[i]), int(lt[i]),
                        None if pt is None else int(pt[i]), 0 if seq is None else int(seq[i]))


def expected_messages(calls):
    """(topic, log time, publish time, sequence, data) in file order, built without a writer."""
    out = []
    for c in calls:
        if c[0] == 'write':
            out.append((c[1], c[3], c[3] if c[4] is None else c[4], c[5], bytes(c[2])))
        elif c[0] == 'batch':
            _, topics, lt, payloads, pt, seq = c
            for i in np.argsort(lt, kind='stable'):
                out.append((topics if isinstance(topics, str) else topics[i], int(lt[i]),
                            int(lt[i] if pt is None else pt[i]),
                            0 if seq is None else int(seq[i]), bytes(payloads[i])))
    return out


def mcap_reader_messages(path):
    from mcap.reader import make_reader
    with open(path, 'rb') as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        msgs = [(ch.topic, m.log_time, m.publish_time, m.sequence, bytes(m.data))
                for _, ch, m in reader.iter_messages(log_time_order=False)]
    return msgs, summary


# --------------------------------------------------------------------------------------------
# Independent structure check (struct + the MCAP spec)

def check_structure(path):
    """Parse the summary and every chunk with struct; assert the indexes and statistics;
    return {channel id: message count}.
    """
    data = path.read_bytes()
    assert data[:8] == data[-8:] == b'\x89MCAP0\r\n'
    op, length, summary_start, offsets_start, crc = struct.unpack_from('<BQQQI', data,
                                                                       len(data) - 8 - 29)
    assert op == 0x02 and length == 20
    assert zlib.crc32(data[summary_start:len(data) - 8 - 4]) == crc
    groups, pos = {}, offsets_start
    while pos < len(data) - 8 - 29:                     # summary offsets -> their groups
        op, _, gop, gstart, glen = struct.unpack_from('<BQBQQ', data, pos)
        assert op == 0x0E
        groups[gop] = (gstart, glen)
        p = gstart
        while p < gstart + glen:
            rop, rlen = struct.unpack_from('<BQ', data, p)
            assert rop == gop
            p += 9 + rlen
        assert p == gstart + glen
        pos += 9 + 17
    chunk_indexes = []
    p, end = groups[0x08]
    end += p
    while p < end:
        _, rlen = struct.unpack_from('<BQ', data, p)
        c = p + 9
        start, stop, cstart, clen, olen = struct.unpack_from('<QQQQI', data, c)
        offs = dict(struct.unpack_from('<HQ', data, c + 36 + 10 * i) for i in range(olen // 10))
        q = c + 36 + olen
        mlen, nlen = struct.unpack_from('<QI', data, q)
        comp = data[q + 12:q + 12 + nlen].decode()
        csize, usize = struct.unpack_from('<QQ', data, q + 12 + nlen)
        chunk_indexes.append((start, stop, cstart, clen, offs, mlen, comp, csize, usize))
        p += 9 + rlen
    counts: dict[int, int] = {}
    previous_end = 0
    for start, stop, cstart, clen, offs, mlen, comp, csize, usize in chunk_indexes:
        assert cstart >= previous_end
        op, rlen = struct.unpack_from('<BQ', data, cstart)
        assert op == 0x06 and 9 + rlen == clen
        s, e, u, ucrc, nlen = struct.unpack_from('<QQQII', data, cstart + 9)
        assert (s, e, u) == (start, stop, usize)
        assert data[cstart + 41:cstart + 41 + nlen].decode() == comp
        (rec_len,) = struct.unpack_from('<Q', data, cstart + 41 + nlen)
        assert rec_len == csize
        raw = data[cstart + 49 + nlen:cstart + 49 + nlen + rec_len]
        if comp == 'zstd':
            import zstandard
            raw = zstandard.ZstdDecompressor().decompress(raw, max_output_size=usize)
        elif comp == 'lz4':
            import lz4.frame
            raw = lz4.frame.decompress(raw)
        assert len(raw) == usize and zlib.crc32(raw) == ucrc
        messages = {}                                   # offset -> (channel, log time)
        q = 0
        while q < len(raw):
            op, rlen = struct.unpack_from('<BQ', raw, q)
            if op == 0x05:
                ch, _, t = struct.unpack_from('<HIQ', raw, q + 9)
                messages[q] = (ch, t)
                assert start <= t <= stop
            q += 9 + rlen
        assert q == len(raw)
        assert min(t for _, t in messages.values()) == start
        assert max(t for _, t in messages.values()) == stop
        # message indexes: right after the chunk, one per channel, covering each message once
        mstart = cstart + clen
        assert sorted(offs.values())[0] == mstart if offs else mlen == 0
        seen = {}
        for ch, o in offs.items():
            op, rlen, rch, elen = struct.unpack_from('<BQHI', data, o)
            assert op == 0x07 and rch == ch and elen == rlen - 6
            for i in range(elen // 16):
                t, off = struct.unpack_from('<QQ', data, o + 15 + 16 * i)
                assert messages[off] == (ch, t)
                assert off not in seen
                seen[off] = ch
        assert sorted(seen) == sorted(messages)
        assert sum(9 + struct.unpack_from('<BQ', data, o)[1] for o in offs.values()) == mlen
        for ch, _ in messages.values():
            counts[ch] = counts.get(ch, 0) + 1
        previous_end = mstart + mlen
    # statistics: message count, chunk count, per-channel counts
    (sp, _) = groups[0x0B]
    mcount, _, _, _, _, ccount, mstart_t, mend_t, plen = struct.unpack_from(
        '<QHIIIIQQI', data, sp + 9)
    stats = dict(struct.unpack_from('<HQ', data, sp + 9 + 46 + 10 * i) for i in range(plen // 10))
    assert stats == counts and mcount == sum(counts.values())
    assert ccount == len(chunk_indexes)
    assert (mstart_t, mend_t) == (min(c[0] for c in chunk_indexes),
                                  max(c[1] for c in chunk_indexes))
    return counts


# --------------------------------------------------------------------------------------------
# Tests

@pytest.mark.parametrize('compression', ['none', 'zstd', 'lz4'])
def test_batch_file_equals_one_by_one_and_the_mcap_library(tmp_path, compression):
    calls = script(np.random.default_rng(18))
    a, b = tmp_path / 'batch.mcap', tmp_path / 'one.mcap'
    for path, one in ((a, False), (b, True)):
        w = new_writer(path, compression)
        play(w, calls, one_by_one=one)
        w.finish()
    assert a.read_bytes() == b.read_bytes()
    want = expected_messages(calls)
    got, summary = mcap_reader_messages(a)
    assert got == want
    # the same messages through the mcap library's own writer (an independent implementation)
    from mcap.writer import CompressionType, Writer
    ref = tmp_path / 'ref.mcap'
    with open(ref, 'wb') as fh:
        mw = Writer(fh, chunk_size=6000, compression={
            'none': CompressionType.NONE, 'zstd': CompressionType.ZSTD,
            'lz4': CompressionType.LZ4}[compression])
        mw.start(profile='ros2')
        sid = {}
        cid = {}
        for ch in summary.channels.values():
            s = summary.schemas[ch.schema_id]
            if s.name not in sid:
                sid[s.name] = mw.register_schema(s.name, s.encoding, s.data)
            cid[ch.topic] = mw.register_channel(ch.topic, 'cdr', sid[s.name], ch.metadata)
        for topic, lt, pt, seq, data in want:
            mw.add_message(cid[topic], lt, data, pt, seq)
        mw.finish()
    ref_msgs, ref_summary = mcap_reader_messages(ref)
    assert got == ref_msgs
    assert summary.statistics.message_count == ref_summary.statistics.message_count == len(want)
    by_topic = {summary.channels[c].topic: n
                for c, n in summary.statistics.channel_message_counts.items()}
    assert by_topic == {ref_summary.channels[c].topic: n
                        for c, n in ref_summary.statistics.channel_message_counts.items()}
    assert len(summary.chunk_indexes) > 5               # blocks were split across chunks
    counts = check_structure(a)
    assert {summary.channels[c].topic: n for c, n in counts.items()} == by_topic
    # the rosbag2 metadata agrees with the messages
    log = McapLog(a)
    assert sum(1 for _ in log.messages()) == len(want)
    meta = log.rosbag2_metadata()['rosbag2_bagfile_information']
    assert meta['message_count'] == len(want)
    assert {t['topic_metadata']['name']: t['message_count']
            for t in meta['topics_with_message_count']} == {
        t: by_topic.get(t, 0) for t in list(TOPICS) + ['/rotor/speed']}
    assert meta['starting_time']['nanoseconds_since_epoch'] == min(m[1] for m in want)


def test_large_fixed_size_blocks_cross_chunks_exactly_as_write(tmp_path):
    """Chunk boundaries inside big blocks (default 4 MiB chunks) fall where write() puts them."""
    n = 60_000
    arr = probe_block(n)
    lt = T0 + np.arange(n, dtype=np.int64) * 250_000
    a, b = tmp_path / 'a.mcap', tmp_path / 'b.mcap'
    for path in (a, b):
        w = Rosbag2McapWriter(path, chunk_size=1 << 20, monotonic=FakeClock())
        w.file_name = 'x.mcap'
        w.add_topic(TOPICS[0], V3)
        w.add_topic(TOPICS[1], V3)
        if path == a:
            for lo in range(0, n, 7000):
                w.write_batch(TOPICS[lo // 7000 % 2], lt[lo:lo + 7000], arr[lo:lo + 7000])
        else:
            rows = [bytes(r) for r in arr]
            for i in range(n):
                w.write(TOPICS[i // 7000 % 2], rows[i], int(lt[i]))
        w.finish()
    assert a.read_bytes() == b.read_bytes()
    counts = check_structure(a)
    assert sorted(counts.values()) == [28_000, 32_000]


def test_a_chunk_closes_only_once_past_chunk_size(tmp_path):
    """mcap.writer.Writer's rule: close after the message that takes the chunk past
    ``chunk_size`` (a chunk exactly full stays open), for write_batch as for write.
    """
    rec = 31 + encoder().size                   # one Message record [bytes]
    arr = probe_block(100)
    lt = T0 + np.arange(100, dtype=np.int64)
    files = []
    for batch in (True, False):
        path = tmp_path / f'{batch}.mcap'
        w = Rosbag2McapWriter(path, chunk_size=10 * rec, monotonic=FakeClock())
        w.file_name = 'x.mcap'
        w.add_topic(TOPICS[0], V3)
        w.write(TOPICS[0], bytes(arr[0]), int(lt[0]))
        w.flush()                               # the schema and channel leave with it
        if batch:
            w.write_batch(TOPICS[0], lt[1:], arr[1:])
        else:
            for i in range(1, 100):
                w.write(TOPICS[0], bytes(arr[i]), int(lt[i]))
        w.finish()
        files.append(path.read_bytes())
        _, summary = mcap_reader_messages(path)
        sizes = [c.uncompressed_size for c in summary.chunk_indexes]
        assert sizes[1:] == [11 * rec] * 9        # 99 = 9 x 11 messages
    assert files[0] == files[1]


def test_every_reader_reads_a_batch_file(tmp_path):
    from rod_rotor_sim.recording import logs
    path = tmp_path / 'bag.mcap'
    w = new_writer(path, 'zstd', chunk_size=1 << 16)
    n = 3000
    for j, t in enumerate(TOPICS):
        w.write_batch(t, T0 + np.arange(n, dtype=np.int64) * 1_000_000 + j,
                      probe_block(n, frame_id=f'f{j}'))
    w.finish()
    # rosbags (an independent reader) decodes every message
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    bag = tmp_path / 'bagdir'
    bag.mkdir()
    (bag / 'bag.mcap').write_bytes(path.read_bytes())
    log = McapLog(path)
    assert sum(1 for _ in log.messages()) == 3 * n          # strict read; fills .metadata
    (bag / 'metadata.yaml').write_text(log.metadata['rosbag2']['serialized_metadata'])
    store = get_typestore(Stores.ROS2_JAZZY)
    got = {}
    with Reader(bag) as r:
        for c, stamp, raw in r.messages():
            m = store.deserialize_cdr(raw, c.msgtype)
            k = m.header.stamp.sec * 1000 + m.header.stamp.nanosec // 1_000_000
            assert m.header.frame_id == f'f{TOPICS.index(c.topic)}'
            assert m.vector.x == pytest.approx(1e-6 * k) and m.vector.z == 0.5
            assert stamp == T0 + k * 1_000_000 + TOPICS.index(c.topic)
            got[c.topic] = got.get(c.topic, 0) + 1
    assert got == {t: n for t in TOPICS}
    # the project's readers
    s = logs.summarize(path)
    assert s.complete and not s.problems and s.messages == 3 * n and s.has_rosbag2_metadata
    assert {t: st.count for t, st in s.topics.items()} == got
    assert s.topics[TOPICS[0]].rate_hz == pytest.approx(1000.0, rel=1e-3)
    res = subprocess.run([console_script('rod-rotor-sim'), 'mcap', 'info', str(path)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert f'messages  : {3 * n} on 3 topics' in res.stdout
    assert 'status    : finished' in res.stdout


@pytest.mark.parametrize('n', [10, 100])         # the small-block path and the numpy path
def test_bad_blocks_raise_clearly_and_change_nothing(tmp_path, n):
    from rod_rotor_sim.recording._chunks import SMALL_BLOCK
    assert (n <= SMALL_BLOCK) == (n == 10)
    arr = probe_block(n)
    lt = T0 + np.arange(n, dtype=np.int64)
    bad = [
        ((TOPICS[0], lt.astype(float), arr), TypeError, 'integer nanoseconds'),
        ((TOPICS[0], lt - T0 - 5, arr), ValueError, '>= 0'),
        (('/nope', lt, arr), KeyError, 'not registered'),
        (([TOPICS[0]] * (n - 1) + ['/nope'], lt, arr), KeyError, "'/nope' is not registered"),
        (([TOPICS[0]] * (n - 1), lt, arr), ValueError, f'{n - 1} topics for {n}'),
        ((TOPICS[0], lt, arr[:-1]), ValueError, r'\(n, size\) uint8'),
        ((TOPICS[0], lt, arr.astype(np.int16)), ValueError, 'uint8'),
        ((TOPICS[0], lt, [bytes(r) for r in arr[:-1]] + ['text']), TypeError, 'bytes-like'),
        ((TOPICS[0], lt, [bytes(r) for r in arr[:-1]] + [7]), TypeError, 'bytes-like'),
        ((TOPICS[0], lt, b'all in one'), TypeError, 'list of bytes'),
        ((TOPICS[0], lt, arr, lt[:3]), ValueError, '3 publish_times'),
        ((TOPICS[0], lt, arr, lt - T0 - 1), ValueError, 'publish_times must be >= 0'),
        ((TOPICS[0], lt, arr, None, np.full(n, 1 << 33)), ValueError, 'uint32'),
        ((TOPICS[0], list(lt[:-1]) + [1.5], arr), TypeError, 'integer nanoseconds'),
    ]
    a, b = tmp_path / 'a.mcap', tmp_path / 'b.mcap'
    for path in (a, b):
        w = new_writer(path)
        w.write_batch(TOPICS[0], lt, arr)
        if path == a:
            for args, exc, text in bad:
                with pytest.raises(exc, match=text):
                    w.write_batch(*args)
            with pytest.raises(ValueError, match='integer ns'):       # one by one too
                w.write(TOPICS[0], bytes(arr[0]), -1)
            with pytest.raises(TypeError):
                w.write(TOPICS[0], 'text', T0)
        assert w.message_count == n and w.topics[TOPICS[0]].count == n
        w.write_batch(TOPICS[1], lt, [bytes(r) for r in arr])
        w.finish()
    assert a.read_bytes() == b.read_bytes()


@pytest.mark.parametrize('n', [5, 40])
def test_payloads_of_any_buffer_are_written_as_their_bytes(tmp_path, n):
    """A bytes-like payload whose items are wider than a byte (len() is not its size)."""
    vals = [np.arange(3.0) + i for i in range(n)]
    path = tmp_path / 'buf.mcap'
    w = new_writer(path)
    w.write_batch(TOPICS[0], T0 + np.arange(n), [memoryview(v) for v in vals])
    w.write_batch(TOPICS[1], T0 + np.arange(n), [bytearray(v.tobytes()) for v in vals])
    w.finish()
    got, _ = mcap_reader_messages(path)
    assert [m[4] for m in got] == [v.tobytes() for v in vals] * 2
    assert w.bytes_written == 2 * 24 * n


def test_close_after_an_error_leaves_a_recoverable_file(tmp_path):
    """close() writes the open chunk and every queued one; recover restores all messages."""
    path = tmp_path / 'broken.mcap'
    w = new_writer(path, 'zstd', chunk_size=5000)
    w.write_batch(TOPICS[0], T0 + np.arange(500, dtype=np.int64), probe_block(500))
    w.write(TOPICS[1], bytes(probe_block(1)[0]), T0 + 1000)
    with pytest.raises(KeyError):
        w.write_batch('/nope', [T0], probe_block(1))
    w.close()
    log = McapLog(path)
    assert sum(1 for _ in log.messages(partial=True)) == 501
    assert not log.scan.complete
    out = tmp_path / 'restored.mcap'
    res = subprocess.run([console_script('rod-rotor-sim'), 'mcap', 'recover', str(path),
                          str(out)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    msgs, summary = mcap_reader_messages(out)
    assert len(msgs) == 501 and summary.statistics.message_count == 501


class FailingFile:
    """A binary file that fails with ENOSPC once ``budget`` bytes are written (the worker's
    chunk writes hit it).
    """

    def __init__(self, path, budget):
        self.fh = open(path, 'wb')
        self.budget = budget

    def write(self, data):
        if len(data) > self.budget:
            raise OSError(28, 'No space left on device')
        self.budget -= len(data)
        return self.fh.write(data)

    def flush(self):
        self.fh.flush()

    def close(self):
        self.fh.close()


def test_a_failed_worker_write_is_raised_and_the_prefix_recovers(tmp_path):
    path = tmp_path / 'full.mcap'
    f = FailingFile(path, budget=40_000)
    w = McapChunkWriter(f, chunk_size=8000, compression='zstd', profile='ros2')
    sid = w.register_schema(V3, 'ros2msg', recording.ros2msg_schema(V3).encode())
    cid = w.register_channel(TOPICS[0], 'cdr', sid, {'offered_qos_profiles': '',
                                                     'topic_type_hash': ''})
    n = 20_000
    lt = np.arange(n, dtype=np.uint64) + np.uint64(T0)
    with pytest.raises(OSError, match='No space left'):
        for lo in range(0, n, 1000):          # the error surfaces at a later chunk close
            w.add_messages(np.full(1000, cid, np.uint16), lt[lo:lo + 1000], lt[lo:lo + 1000],
                           np.zeros(1000, np.uint32), probe_block(1000, lo))
        w.flush()
    with pytest.raises(OSError, match='No space left'):
        w.abort()
    assert not w._thread.is_alive()
    f.close()
    log = McapLog(path)
    kept = sum(1 for _ in log.messages(partial=True))
    assert 0 < kept < n
    out = tmp_path / 'restored.mcap'
    assert recording.recover(path, out).messages == kept
    msgs, _ = mcap_reader_messages(out)
    assert [m[1] for m in msgs] == list(range(T0, T0 + kept))


def test_time_bounded_chunks_reach_the_disk_without_finish(tmp_path):
    """A chunk closed for its age (write_batch, write and poll alike) is written and flushed by
    the worker: a reader sees it while the writer is still open.
    """
    clock = FakeClock()
    path = tmp_path / 'live.mcap'
    w = new_writer(path, 'zstd', chunk_size=1 << 22, clock=clock)

    def on_disk():
        deadline = time.monotonic() + 20.0      # a bound, not a timing assertion
        while True:
            n = sum(1 for _ in McapLog(path).messages(partial=True))
            if n == w.message_count or time.monotonic() > deadline:
                return n
            time.sleep(0.01)
    w.write_batch(TOPICS[0], T0 + np.arange(100, dtype=np.int64), probe_block(100))
    assert sum(1 for _ in McapLog(path).messages(partial=True)) == 0    # still open chunk
    clock.t = 0.06
    w.write_batch(TOPICS[0], T0 + 100 + np.arange(100, dtype=np.int64), probe_block(100))
    assert on_disk() == 200
    w.write(TOPICS[1], bytes(probe_block(1)[0]), T0 + 500)
    clock.t = 0.2
    w.poll()
    assert on_disk() == 201
    clock.t = 0.3
    w.write(TOPICS[1], bytes(probe_block(1)[0]), T0 + 501)
    assert on_disk() == 202
    w.finish()
    _, summary = mcap_reader_messages(path)
    assert len(summary.chunk_indexes) == 3
    check_structure(path)


def test_interpreter_exit_writes_queued_chunks(tmp_path):
    """A process that ends without finish() still writes the chunks it had closed."""
    path = tmp_path / 'exit.mcap'
    code = ('import numpy as np, sys\n'
            'from rod_rotor_sim.recording import Rosbag2McapWriter\n'
            f'w = Rosbag2McapWriter({str(path)!r}, chunk_size=2000)\n'
            f'w.add_topic("/a", {V3!r})\n'
            'rows = np.zeros((5000, 52), np.uint8)\n'
            'w.write_batch("/a", np.arange(5000), rows)\n'
            'sys.exit(0)\n')
    res = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    n = sum(1 for _ in McapLog(path).messages(partial=True))
    assert 4900 < n < 5000          # every closed chunk; the open one (< 2000 B) is lost


def test_encode_array_rows_are_the_encoded_messages():
    from rclpy.serialization import deserialize_message
    from geometry_msgs.msg import Vector3Stamped
    enc = encoder('bearing_b')
    k = np.arange(7)
    rows = enc.encode_array(k, k * 1000, 0.1 * k, -k, 2.0)
    assert rows.dtype == np.uint8 and rows.shape == (7, enc.size)
    assert [bytes(r) for r in rows] == enc.encode(k, k * 1000, 0.1 * k, -k, 2.0)
    m = deserialize_message(bytes(rows[3]), Vector3Stamped)
    assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id) == (3, 3000,
                                                                               'bearing_b')
    assert (m.vector.x, m.vector.y, m.vector.z) == (0.1 * 3, -3.0, 2.0)


if __name__ == '__main__':
    sys.exit(pytest.main([__file__, '-q']))
