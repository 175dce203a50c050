"""A rosbag2-compatible MCAP writer over serialized CDR bytes (no rclpy).

What rosbag2's MCAP storage plugin writes in Jazzy, and so this writer: profile ``ros2``; one
schema per type named ``pkg/msg/Type`` with encoding ``ros2msg`` (:mod:`.schemas`); channels with
message encoding ``cdr`` and metadata ``offered_qos_profiles`` (YAML list) and
``topic_type_hash`` (RIHS01); and a metadata record ``rosbag2`` whose ``serialized_metadata`` is
the bag's ``metadata.yaml`` (version 9).  Small, time-bounded chunks limit what a killed writer
loses.  Times are integer nanoseconds since the Unix epoch.

Messages come one at a time (:meth:`Rosbag2McapWriter.write`, the live recorder) or in blocks
(:meth:`Rosbag2McapWriter.write_batch`, the offline engine: chunk records built with numpy);
both append to the same chunks, and closed chunks are compressed and written on a worker
thread (:mod:`._chunks`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import yaml

from ._chunks import SMALL_BLOCK, McapChunkWriter, as_bytes
from .schemas import (BAG_VERSION, LIBRARY, ROS_DISTRO, SchemaNotFound, full_type, qos_yaml,
                      ros2msg_schema, type_hash)


# --------------------------------------------------------------------------------------------
# Writer

_QOS_TEXT: dict[str, str] = {}          # repr(QoS list) -> its offered_qos_profiles YAML


@dataclass
class TopicEntry:
    topic: str
    type_name: str
    channel_id: int
    qos: list[dict]
    type_hash: str
    count: int = 0


class Rosbag2McapWriter:
    """rosbag2-compatible MCAP writer for serialized messages with time-bounded chunks.

    A chunk is closed when it exceeds ``chunk_size`` bytes or when ``chunk_interval`` seconds
    have passed since the last close, whichever comes first; a chunk closed for time is
    written and flushed to the OS by the worker thread right away (milliseconds), so a process
    killed outright loses at most about ``chunk_interval`` s of data.  Call :meth:`poll` from a
    timer so quiet periods get flushed too.
    """

    def __init__(self, path, *, chunk_interval: float = 0.5, chunk_size: int = 4 << 20,
                 compression: str = 'zstd', monotonic: Callable[[], float] = time.monotonic,
                 overwrite: bool = True):
        self.path = Path(path)
        self.file_name = self.path.name     # name in the rosbag2 metadata (recover: final name)
        comp = {'zstd': 'zstd', 'lz4': 'lz4', 'none': '', '': ''}
        if compression not in comp:
            raise ValueError(f'compression must be one of zstd, lz4, none (got {compression!r})')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # 'xb': an existing file is refused atomically (FileExistsError), never truncated
        self._file = open(self.path, 'wb' if overwrite else 'xb')
        try:
            self._mcap = McapChunkWriter(self._file, chunk_size=chunk_size,
                                         compression=comp[compression], profile='ros2',
                                         library=LIBRARY)
        except BaseException:
            self._file.close()
            raise
        self._interval = float(chunk_interval)
        self._monotonic = monotonic
        self._last_flush = monotonic()
        self._pending = 0
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, TopicEntry] = {}
        self._by_channel: dict[int, TopicEntry] = {}
        self.message_count = 0
        self.bytes_written = 0          # payload bytes (serialized messages), not file size
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self.finished = False

    def add_topic(self, topic: str, type_name: str, qos: list[dict] | None = None,
                  schema_text: str | None = None, hash_string: str | None = None) -> TopicEntry:
        """Register a topic (schema from the installed definitions unless given)."""
        if topic in self.topics:
            return self.topics[topic]
        try:
            type_name = full_type(type_name)
        except SchemaNotFound:
            if schema_text is None:
                raise           # salvaged schemaless channels keep their (odd) name
        schema_id = self._schemas.get(type_name)
        if schema_id is None:
            text = schema_text if schema_text is not None else ros2msg_schema(type_name)
            schema_id = self._mcap.register_schema(type_name, 'ros2msg', text.encode())
            self._schemas[type_name] = schema_id
        digest = type_hash(type_name) if hash_string is None else hash_string
        qos = list(qos or [])
        key = repr(qos)                 # (yaml's dump: ~1.5 ms a topic, the same few QoS)
        text = _QOS_TEXT.get(key)
        if text is None:
            text = _QOS_TEXT[key] = qos_yaml(qos)
        meta = {'offered_qos_profiles': text, 'topic_type_hash': digest}
        cid = self._mcap.register_channel(topic=topic, message_encoding='cdr',
                                          schema_id=schema_id, metadata=meta)
        entry = TopicEntry(topic, type_name, cid, qos, digest)
        self.topics[topic] = entry
        self._by_channel[cid] = entry
        return entry

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int | None = None,
              sequence: int = 0) -> None:
        """Append one serialized message to the open chunk (topic must be registered)."""
        entry = self.topics[topic]
        self._mcap.add_message(entry.channel_id, log_time, data,
                               log_time if publish_time is None else publish_time, sequence)
        entry.count += 1
        self.message_count += 1
        self.bytes_written += len(data)
        self._pending += 1
        if self.start_ns is None or log_time < self.start_ns:
            self.start_ns = log_time
        if self.end_ns is None or log_time > self.end_ns:
            self.end_ns = log_time
        if self._monotonic() - self._last_flush >= self._interval:
            self._close_for_time()

    def write_batch(self, topics: Sequence[str] | str, log_times, payloads,
                    publish_times=None, sequences=None) -> None:
        """Append a block of serialized messages, as :meth:`write` would one by one in
        log-time order (a stable sort: equal times keep their order), after what was written
        before.

        ``topics``: one registered topic for all, or one per message; ``log_times``: integer
        ns since the epoch (array-like, n); ``payloads``: a list of n ``bytes``, or an (n, size)
        ``numpy.uint8`` array of fixed-size serialized messages (fastest: no ``bytes`` objects
        are made); ``publish_times`` [ns]: default the log times; ``sequences``: uint32,
        default 0.  Everything is checked before anything is written: a bad block raises
        (``ValueError``/``TypeError``/``KeyError`` naming what is wrong) and leaves the file as
        it was.  The chunk interval is checked once per call.
        """
        if _length(log_times) <= SMALL_BLOCK:
            self._write_small(topics, log_times, payloads, publish_times, sequences)
            return
        lt = _times(log_times, 'log_times')
        n = len(lt)
        if isinstance(topics, str):
            entry = self._entry(topics)
            channels = np.full(n, entry.channel_id, np.uint16)
        else:
            if len(topics) != n:
                raise ValueError(f'write_batch: {len(topics)} topics for {n} log times')
            ids = {t: e.channel_id for t, e in self.topics.items()}
            try:
                channels = np.fromiter(map(ids.__getitem__, topics), np.uint16, n)
            except KeyError as exc:
                self._entry(exc.args[0])        # raises the clear message
                raise
        pt = lt.copy() if publish_times is None else _times(publish_times, 'publish_times', n)
        seq = _sequences(sequences, n)
        fixed = isinstance(payloads, np.ndarray)
        if fixed:
            _check_rows(payloads, n)
        else:
            payloads = _payload_list(payloads, n)
        if (lt[1:] < lt[:-1]).any():            # not in log-time order yet
            order = np.argsort(lt, kind='stable')
            lt, pt, seq, channels = lt[order], pt[order], seq[order], channels[order]
            payloads = payloads[order] if fixed else [payloads[i] for i in order.tolist()]
        try:
            nbytes = self._mcap.add_messages(channels, lt, pt, seq, payloads)
        except TypeError as exc:
            raise TypeError(f'write_batch: {exc}') from None
        if isinstance(topics, str):
            entry.count += n
        else:
            counts = np.bincount(channels)
            for cid in np.flatnonzero(counts).tolist():
                self._by_channel[cid].count += int(counts[cid])
        self._account(n, nbytes, int(lt[0]), int(lt[-1]))

    def write_interleaved(self, topics: Sequence[str], log_times, rows, others=()) -> None:
        """Append k topics' fixed-size messages at the same log times, then ``others``: the
        same records, in the same order, as :meth:`write_batch` of their concatenation
        (topic 1's n messages, ..., topic k's, then the others) -- built as one numpy row
        per time (``McapChunkWriter.add_interleaved``), ~3x cheaper for the offline engine's
        sample topics.

        ``topics``: k registered topics; ``log_times``: n strictly ascending integer ns;
        ``rows``: k (n, size_i) ``uint8`` arrays (serialized messages, row j at time j);
        ``others``: (topic, log ns, bytes) triples.  Publish times are the log times,
        sequences 0.  Checked before anything is written, as :meth:`write_batch`.
        """
        lt = _times(log_times, 'log_times')
        n = len(lt)
        entries = [self._entry(t) for t in topics]
        if len(rows) != len(entries):
            raise ValueError(f'write_interleaved: {len(rows)} row arrays for {len(entries)} '
                             'topics')
        for r in rows:
            _check_rows(r, n)
        others = [(self._entry(t), int(ns), as_bytes(d) if type(d) is not bytes else d)
                  for t, ns, d in others]
        if any(not 0 <= ns < 1 << 64 for _e, ns, _d in others):
            raise ValueError('write_interleaved: log times must be in 0 .. 2**64-1 ns')
        if n > 1 and not (lt[1:] > lt[:-1]).all():
            # equal times: write_batch's order is topic by topic there
            topics_all = [e.topic for e in entries for _ in range(n)] + \
                [e.topic for e, _ns, _d in others]
            times = np.concatenate([lt] * len(entries) + [np.array(
                [ns for _e, ns, _d in others], np.uint64)])
            payloads = [bytes(row) for r in rows for row in r] + [d for _e, _ns, d in others]
            self.write_batch(topics_all, times, payloads)
            return
        nbytes = self._mcap.add_interleaved([e.channel_id for e in entries], lt, rows,
                                            [(e.channel_id, ns, d) for e, ns, d in others])
        total = len(entries) * n + len(others)
        if total == 0:
            return
        for e in entries:
            e.count += n
        for e, _ns, _d in others:
            e.count += 1
        times = ([int(lt[0]), int(lt[-1])] if n else []) + [ns for _e, ns, _d in others]
        self._account(total, nbytes, min(times), max(times))

    def _write_small(self, topics, log_times, payloads, publish_times, sequences) -> None:
        """:meth:`write_batch` for a few messages: the same checks on Python lists, then the
        one-by-one path (numpy's cost per call is more than the messages' here).
        """
        lts = _int_list(log_times, 'log_times')
        n = len(lts)
        pts = lts if publish_times is None else _int_list(publish_times, 'publish_times', n)
        seqs = [0] * n if sequences is None else _int_list(sequences, 'sequences', n)
        for what, v in (('log_times', lts), ('publish_times', pts)):
            if v and (min(v) < 0 or max(v) >> 64):
                if min(v) < 0:
                    raise ValueError(f'write_batch: {what} must be >= 0 ns (got {min(v)})')
                raise ValueError(f'write_batch: {what} must be below 2**64 ns')
            if pts is lts:
                break
        if sequences is not None and seqs and (min(seqs) < 0 or max(seqs) > 0xFFFFFFFF):
            raise ValueError('write_batch: sequences must be uint32 (0 .. 4294967295)')
        if isinstance(topics, str):
            entries = [self._entry(topics)] * n
        else:
            if len(topics) != n:
                raise ValueError(f'write_batch: {len(topics)} topics for {n} log times')
            entries = [self._entry(t) for t in topics]
        if isinstance(payloads, np.ndarray):
            _check_rows(payloads, n)
            raw, m = payloads.tobytes(), payloads.shape[1]
            items = [raw[i:i + m] for i in range(0, n * m, m)]
        else:
            items = _payload_list(payloads, n)
            try:
                items = [p if type(p) is bytes else as_bytes(p) for p in items]
            except TypeError as exc:
                raise TypeError(f'write_batch: {exc}') from None
        if n == 0:
            return
        order = range(n)
        if n > 1 and sorted(lts) != lts:
            order = sorted(order, key=lts.__getitem__)      # stable
        add = self._mcap.add_message
        for i in order:
            e = entries[i]
            add(e.channel_id, lts[i], items[i], pts[i], seqs[i])
            e.count += 1
        self._account(n, sum(map(len, items)), min(lts), max(lts))

    def _account(self, n: int, nbytes: int, first: int, last: int) -> None:
        """Counters after a block of n messages with log times in [first, last]."""
        self.message_count += n
        self.bytes_written += nbytes
        self._pending += n
        self.start_ns = first if self.start_ns is None else min(self.start_ns, first)
        self.end_ns = last if self.end_ns is None else max(self.end_ns, last)
        if self._monotonic() - self._last_flush >= self._interval:
            self._close_for_time()

    def _entry(self, topic) -> TopicEntry:
        try:
            return self.topics[topic]
        except (KeyError, TypeError):
            raise KeyError(f'write_batch: topic {topic!r} is not registered (add_topic '
                           'first)') from None

    def _close_for_time(self) -> None:
        """Close the open chunk for its age: written and flushed by the worker, no waiting."""
        self._mcap.close_chunk(flush_file=True)
        self._last_flush = self._monotonic()
        self._pending = 0

    def poll(self) -> None:
        """Close the open chunk if it is older than ``chunk_interval``."""
        if self._pending and self._monotonic() - self._last_flush >= self._interval:
            self._close_for_time()

    def flush(self) -> None:
        """Close the open chunk and hand everything to the OS (survives a SIGKILL); waits for
        the worker.
        """
        self._mcap.flush()
        self._last_flush = self._monotonic()
        self._pending = 0

    def bag_metadata(self, custom_data: dict | None = None) -> str:
        """The rosbag2 ``metadata.yaml`` text describing what was written so far."""
        return bag_metadata_yaml(self.file_name, list(self.topics.values()), self.start_ns,
                                 self.end_ns, custom_data)

    def finish(self, custom_data: dict | None = None) -> None:
        """Write the last chunk, the ``rosbag2`` metadata record, summary and footer (waits
        for the compression worker), and close the file.
        """
        if self.finished:
            return
        self.finished = True
        try:
            self._mcap.close_chunk()
            self._mcap.add_metadata('rosbag2', {'serialized_metadata':
                                                self.bag_metadata(custom_data)})
            self._mcap.finish()
        except BaseException:
            self._mcap.stop()
            raise
        finally:
            self._file.close()

    def close(self) -> None:
        """Close the file without finishing it (after an error; :meth:`finish` is the normal
        end).  The open chunk and those still queued are written as complete chunks, so
        ``mcap recover`` restores every message written so far; no summary.
        """
        if not self.finished:
            self.finished = True
            try:
                self._mcap.abort()
            finally:
                self._file.close()


def _times(values, what: str, n: int | None = None) -> np.ndarray:
    """Integer nanosecond times as uint64 (a copy), checked: 1-D, integer, >= 0, length n."""
    a = np.asarray(values)
    if a.ndim != 1:
        raise ValueError(f'write_batch: {what} must be a 1-D array (got shape {a.shape})')
    if a.dtype.kind not in 'iu' and not (a.size == 0 and a.dtype.kind == 'f'):
        raise TypeError(f'write_batch: {what} must be integer nanoseconds (got {a.dtype})')
    if n is not None and len(a) != n:
        raise ValueError(f'write_batch: {len(a)} {what} for {n} log times')
    if a.dtype.kind == 'i' and a.size and a.min() < 0:
        raise ValueError(f'write_batch: {what} must be >= 0 ns (got {int(a.min())})')
    return a.astype(np.uint64)


def _length(values) -> int:
    try:
        return len(values)
    except TypeError:
        raise TypeError(f'write_batch: log_times must be a 1-D array of integer ns (got '
                        f'{type(values).__name__})') from None


def _int_list(values, what: str, n: int | None = None) -> list[int]:
    """Python ints of a short 1-D integer sequence (the small-block checks of :func:`_times`)."""
    unit = 'values' if what == 'sequences' else 'nanoseconds'
    if isinstance(values, np.ndarray):
        if values.ndim != 1:
            raise ValueError(f'write_batch: {what} must be a 1-D array (got shape '
                             f'{values.shape})')
        if values.dtype.kind not in 'iu' and values.size:
            raise TypeError(f'write_batch: {what} must be integer {unit} (got {values.dtype})')
        out = values.tolist()
    else:
        out = list(values)
        for v in out:
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool):
                raise TypeError(f'write_batch: {what} must be integer {unit} (got '
                                f'{type(v).__name__})')
        out = [int(v) for v in out]
    if n is not None and len(out) != n:
        raise ValueError(f'write_batch: {len(out)} {what} for {n} log times')
    return out


def _check_rows(payloads: np.ndarray, n: int) -> None:
    if payloads.dtype != np.uint8 or payloads.ndim != 2 or len(payloads) != n:
        raise ValueError(f'write_batch: payloads must be a list of bytes or an (n, size) uint8 '
                         f'array with n = {n} (got {payloads.dtype} array of shape '
                         f'{payloads.shape})')


def _payload_list(payloads, n: int) -> list:
    if isinstance(payloads, (bytes, bytearray, memoryview, str)):
        raise TypeError('write_batch: payloads must be a list of bytes (one per message), not '
                        'one bytes object')
    payloads = list(payloads)
    if len(payloads) != n:
        raise ValueError(f'write_batch: {len(payloads)} payloads for {n} log times')
    return payloads


def _sequences(values, n: int) -> np.ndarray:
    if values is None:
        return np.zeros(n, np.uint32)
    a = np.asarray(values)
    if a.shape != (n,) or a.dtype.kind not in 'iu':
        raise ValueError(f'write_batch: sequences must be {n} integers (got {a.dtype} array of '
                         f'shape {a.shape})')
    if a.size and (a.min() < 0 or a.max() > 0xFFFFFFFF):
        raise ValueError('write_batch: sequences must be uint32 (0 .. 4294967295)')
    return a.astype(np.uint32)


def bag_metadata_yaml(file_name: str, topics: list[TopicEntry], start_ns, end_ns,
                      custom_data: dict | None = None) -> str:
    """rosbag2 version-9 metadata (what ``metadata.yaml`` of a one-file MCAP bag holds)."""
    count = sum(t.count for t in topics)
    start = int(start_ns or 0)
    duration = int((end_ns or start) - start)
    info = {
        'version': BAG_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.topic, 'type': t.type_name,
                                'serialization_format': 'cdr',
                                'offered_qos_profiles': t.qos,
                                'type_description_hash': t.type_hash},
             'message_count': t.count}
            for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{'path': file_name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': count}],
        'custom_data': {str(k): str(v) for k, v in (custom_data or {}).items()},
        'ros_distro': ROS_DISTRO,
    }
    return yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False)
