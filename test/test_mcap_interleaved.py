"""``Rosbag2McapWriter.write_interleaved`` (issue 18, the offline engine's sample topics): a
file written with it is byte for byte the file ``write_batch`` makes from the concatenation of
the same messages (several fixed-size topics at shared times, then other messages, ties and
times before, between and after the shared ones, small chunks so rows split across chunks), and
the ``mcap`` library reads it back with valid CRCs.
"""
from __future__ import annotations

import numpy as np
import pytest

from test_mcap_batch import (T0, TOPICS, V3, check_structure, encoder, mcap_reader_messages,
                             new_writer)

OTHER = '/rotor/other'


def _streams(rng, n, k0):
    """Three topics' Vector3Stamped rows (different frame ids: sizes 40, 48, 56) at n shared
    1 kHz times from sample k0, and a few variable-size other messages.
    """
    k = np.arange(k0, k0 + n)
    times = T0 + k * 1_000_000
    sec, nsec = np.divmod(times, 1_000_000_000)
    rows = [encoder(f).encode_array(sec, nsec, rng.normal(size=n), rng.normal(size=n), 0.5)
            for f in ('a', 'frame_b_123', 'frame_c_1234567890')]
    m = int(rng.integers(0, 12))
    pick = rng.choice(['tie', 'between', 'before', 'after'], size=m)
    other = []
    for what in pick:
        j = int(rng.integers(0, n)) if n else 0
        t = {'tie': T0 + (k0 + j) * 1_000_000, 'between': T0 + (k0 + j) * 1_000_000 + 400,
             'before': T0 + (k0 - 3) * 1_000_000, 'after': T0 + (k0 + n + 2) * 1_000_000}[what]
        other.append((OTHER if rng.random() < 0.5 else TOPICS[0], int(t),
                      bytes(rng.integers(0, 256, size=int(rng.integers(8, 90)), dtype=np.uint8))))
    return times, rows, other


@pytest.mark.parametrize('compression', ['none', 'zstd'])
def test_interleaved_file_equals_the_write_batch_file(tmp_path, compression):
    rng = np.random.default_rng(7)
    calls, k0 = [], 10
    for n in (250, 1, 0, 37, 250, 300):
        calls.append(_streams(rng, n, k0))
        k0 += n + 5
    paths = []
    for how in ('batch', 'interleaved'):
        path = tmp_path / f'{how}.mcap'
        w = new_writer(path, compression=compression, chunk_size=9000)
        w.add_topic(OTHER, V3)
        for times, rows, other in calls:
            if how == 'batch':
                topics = [t for t in TOPICS for _ in range(len(times))] + [o[0] for o in other]
                lt = np.concatenate([times] * 3 + [np.array([o[1] for o in other], np.int64)])
                data = [bytes(r) for rr in rows for r in rr] + [o[2] for o in other]
                if topics:
                    w.write_batch(topics, lt, data)
            else:
                w.write_interleaved(TOPICS, times, rows, other)
        w.finish()
        paths.append(path)
    a, b = (p.read_bytes() for p in paths)
    assert len(a) > 50_000 and a == b
    msgs, summary = mcap_reader_messages(paths[1])
    assert len(msgs) == sum(3 * len(t) + len(o) for t, _, o in calls)
    assert len(summary.chunk_indexes) > 5           # rows were split across chunks
    counts = check_structure(paths[1])
    assert sum(counts.values()) == len(msgs)


def test_interleaved_checks_before_writing(tmp_path):
    w = new_writer(tmp_path / 'x.mcap')
    times, rows, _ = _streams(np.random.default_rng(1), 5, 0)
    with pytest.raises(KeyError, match='not registered'):
        w.write_interleaved(['/nope'] + list(TOPICS[1:]), times, rows)
    with pytest.raises(ValueError, match='uint8'):
        w.write_interleaved(TOPICS, times, [rows[0][:3]] + rows[1:])
    with pytest.raises(ValueError, match='row arrays'):
        w.write_interleaved(TOPICS, times, rows[:2])
    assert w.message_count == 0
    # equal shared times: written as write_batch orders them (topic by topic at a tie)
    w.write_interleaved(TOPICS, np.full(5, T0), rows)
    w.finish()
    msgs, _ = mcap_reader_messages(tmp_path / 'x.mcap')
    assert [m[0] for m in msgs] == [t for t in TOPICS for _ in range(5)]
