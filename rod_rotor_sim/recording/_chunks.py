"""The MCAP file itself, written in chunks: message records appended one at a time or built in
bulk with numpy, and closed chunks compressed and written by a worker thread.

Why not ``mcap.writer.Writer``: it builds every record in Python (``struct.pack`` into a
``BytesIO``, a ``Message`` dataclass and an index tuple per message, ~10 us each) and compresses
in the calling thread.  Here a chunk's records live in one ``bytearray``; a block of messages
is one structured numpy array (record header + payload) copied into it, and its message index
entries are arrays.  A full chunk goes to a worker thread that computes its CRC, compresses it
(zstandard, lz4 and zlib's CRC release the GIL, so this runs on the second core while the
caller goes on), writes it with its MessageIndex records and keeps its ChunkIndex for the
summary.  The non-message records (header, schema, channel, metadata, statistics, indexes,
summary offsets, footer) are written with :mod:`mcap.records`, so their layout is the
library's.

Layout (MCAP spec; integers little endian): a Message record is opcode ``0x05``, uint64 content
length, uint16 channel id, uint32 sequence, uint64 log time, uint64 publish time, then the data
(31 bytes before the payload).  A Chunk record is ``0x06``, length, uint64 message start and end
time, uint64 uncompressed size, uint32 CRC-32 of the uncompressed records, the compression name
(uint32 length + bytes), uint64 records length, records.  Each chunk is followed by one
MessageIndex record (``0x07``: uint16 channel, uint32 byte length, then (uint64 log time,
uint64 offset into the uncompressed records) pairs) per channel in it, in the order the channel
first appears.  Schema and Channel records are written into the open chunk (as the ``mcap``
library does), so an unfinished file's chunks carry what decodes them.

Ordering: the file holds records in the order they were added; only the worker writes to the
file while it runs, and every direct write first waits for the queue to drain.
"""
from __future__ import annotations

import functools
import queue
import struct
import threading
import zlib

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Channel, ChunkIndex, DataEnd, Footer, Header, Metadata,
                          MetadataIndex, Schema, Statistics, SummaryOffset)

MAGIC = b'\x89MCAP0\r\n'
#: opcode, content length, channel id, sequence, log time, publish time (then the payload)
MESSAGE_HEAD = struct.Struct('<BQHIQQ')
HEAD_SIZE = MESSAGE_HEAD.size               # 31 bytes
_MESSAGE_FIXED = HEAD_SIZE - 9              # content bytes before the payload (22)
HEAD_FIELDS = [('opcode', 'u1'), ('length', '<u8'), ('channel', '<u2'), ('sequence', '<u4'),
               ('log_time', '<u8'), ('publish_time', '<u8')]
HEAD_DTYPE = np.dtype(HEAD_FIELDS)          # packed: 31 bytes, the record header as is
_CHUNK_HEAD = struct.Struct('<BQQQQI')      # opcode, length, start, end, uncompressed size, CRC
_INDEX_HEAD = struct.Struct('<BQHI')        # opcode, length, channel id, entries byte length
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
COMPRESSIONS = ('', 'zstd', 'lz4')
#: zstd level: on the rig's probe records level 1 was 1.6-2.5x faster than level 3 (the
#: zstandard/mcap default) and compressed as well (2.97 vs 2.86 on a 4 MiB chunk); the fast
#: level -1 (standard zstd frames: every reader decodes them) takes 0.70x level 1's CPU to
#: compress the demo's 110.6 MB of records and 0.66x to decompress them, for a file 4 % larger
#: (63.7 vs 61.4 MB of chunks; -2: 0.60x / 0.69x, +6 %; lz4: 0.47x / 0.57x, +23 %), 2026-12-21
ZSTD_LEVEL = -1
#: Rosbag2McapWriter.write_batch sends blocks up to this many messages through add_message:
#: numpy's fixed cost per block (~40 us) is more than a short Python loop (~1.5 us a message)
SMALL_BLOCK = 24
_QUEUE_CHUNKS = 4                           # closed chunks waiting for the worker (memory bound)
_IDLE_POLL_S = 0.25                         # worker: how often an idle queue checks for exit


@functools.lru_cache(maxsize=16)
def _interleaved_dtype(sizes: tuple) -> np.dtype:
    """Packed dtype of k Message records side by side (payload sizes ``sizes``): fields
    ``o<i>`` opcode, ``n<i>`` length, ``c<i>`` channel, ``s<i>`` sequence, ``l<i>``/``p<i>``
    log/publish time, ``d<i>`` payload, for i = 0 .. k-1.
    """
    names, formats, offsets, off = [], [], [], 0
    for i, z in enumerate(sizes):
        for (f, fmt), w in zip(HEAD_FIELDS, (1, 8, 2, 4, 8, 8)):
            names.append(f'{_SHORT[f]}{i}')
            formats.append(fmt)
            offsets.append(off)
            off += w
        names.append(f'd{i}')
        formats.append(('u1', (z,)))
        offsets.append(off)
        off += z
    return np.dtype({'names': names, 'formats': formats, 'offsets': offsets, 'itemsize': off})


@functools.lru_cache(maxsize=16)
def _interleaved_template(sizes: tuple, channels: tuple) -> np.ndarray:
    """One row of :func:`_interleaved_dtype` with the constant header fields set (opcode 5,
    length, channel id, sequence 0), times and payloads zero.
    """
    row = np.zeros(1, _interleaved_dtype(sizes))
    for i, (z, cid) in enumerate(zip(sizes, channels)):
        row[f'o{i}'] = 5
        row[f'n{i}'] = _MESSAGE_FIXED + z
        row[f'c{i}'] = cid
    row.flags.writeable = False
    return row


_SHORT = {'opcode': 'o', 'length': 'n', 'channel': 'c', 'sequence': 's', 'log_time': 'l',
          'publish_time': 'p'}


@functools.lru_cache(maxsize=64)
def record_dtype(payload_size: int) -> np.dtype:
    """Packed numpy dtype of one Message record whose payload is ``payload_size`` bytes."""
    return np.dtype(HEAD_FIELDS + [('data', 'u1', (int(payload_size),))])


class McapChunkWriter:
    """Chunked MCAP writing onto a binary file object (never closed here).

    ``compression`` is ``''``, ``'zstd'`` or ``'lz4'``.  A chunk is closed when its records
    exceed ``chunk_size`` bytes after a message (the rule of ``mcap.writer.Writer``), or by
    :meth:`close_chunk`.  Not thread-safe: one thread adds records (the worker is internal).
    """

    def __init__(self, fileobj, *, chunk_size: int = 4 << 20, compression: str = 'zstd',
                 profile: str = '', library: str = ''):
        if compression not in COMPRESSIONS:
            raise ValueError(f'compression must be one of zstd, lz4 or empty (got '
                             f'{compression!r})')
        self._compress = _compressor(compression)
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self._file = fileobj
        self._pos = 0                       # bytes written to the file (offsets of records)
        self._put_direct(MAGIC + _record(Header(profile=profile, library=library)))
        self._file.flush()                  # a reader sees a valid (empty) file at once
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._counts: dict[int, int] = {}   # messages per channel id (statistics)
        self.message_count = 0              # messages in closed chunks
        self._start_time: int | None = None
        self._end_time = 0
        self._chunk_indexes: list[ChunkIndex] = []      # appended by the worker only
        self._metadata_indexes: list[MetadataIndex] = []
        self._error: BaseException | None = None        # first failure of the worker
        self._new_chunk()
        self._queue: queue.Queue = queue.Queue(maxsize=_QUEUE_CHUNKS)
        # not a daemon: at interpreter exit it still writes what was queued, then ends
        self._thread = threading.Thread(target=self._run, name='mcap-chunk-writer')
        self._thread.start()
        self.closed = False

    # records ------------------------------------------------------------------------------
    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Add a Schema record (into the open chunk); returns its id (1, 2, ...)."""
        sid = len(self._schemas) + 1
        schema = Schema(id=sid, name=name, encoding=encoding, data=data)
        self._schemas[sid] = schema
        self._buf += _record(schema)
        self._maybe_close()
        return sid

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str]) -> int:
        """Add a Channel record (into the open chunk); returns its id (1, 2, ...)."""
        cid = len(self._channels) + 1
        channel = Channel(id=cid, topic=topic, message_encoding=message_encoding,
                          schema_id=schema_id, metadata=dict(metadata))
        self._channels[cid] = channel
        self._buf += _record(channel)
        self._maybe_close()
        return cid

    def add_message(self, channel_id: int, log_time: int, data, publish_time: int,
                    sequence: int = 0) -> None:
        """Append one Message record to the open chunk (times: uint64 ns)."""
        buf = self._buf
        # a bad value or payload raises here, before anything changes
        try:
            rec = MESSAGE_HEAD.pack(5, _MESSAGE_FIXED + len(data), channel_id, sequence,
                                    log_time, publish_time) + data
        except struct.error:
            raise ValueError(f'message times must be integer ns in 0 .. 2**64-1 and the sequence '
                             f'in 0 .. 2**32-1 (got log time {log_time!r}, publish time '
                             f'{publish_time!r}, sequence {sequence!r})') from None
        self._ch.append(channel_id)
        self._lt.append(log_time)
        self._off.append(len(buf))
        buf += rec
        self._n += 1
        if len(buf) > self.chunk_size:
            self.close_chunk()

    def add_messages(self, channels: np.ndarray, log_times: np.ndarray,
                     publish_times: np.ndarray, sequences: np.ndarray, payloads) -> int:
        """Append a block of Message records in the given order, closing chunks by size as
        :meth:`add_message` would after each of them.

        ``channels`` uint16, ``log_times``/``publish_times`` uint64 [ns], ``sequences`` uint32
        (arrays of one length n, checked by the caller); ``payloads``: an (n, size) uint8
        array of fixed-size messages, or a list of n bytes-like objects.  Returns the payload
        bytes added.
        """
        n = len(log_times)
        if n == 0:
            return 0
        fixed = isinstance(payloads, np.ndarray)
        if not fixed:
            try:
                lens = np.fromiter(map(len, payloads), np.int64, n)
            except TypeError:
                raise TypeError('every payload must be bytes-like (serialized CDR)') from None
            if lens[0] == lens.min() == lens.max():     # one size: take the fixed-size path
                try:                        # before anything changes: a bad payload raises here
                    blob = b''.join(payloads)
                except TypeError:
                    raise TypeError('every payload must be bytes-like (serialized CDR)') from None
                if len(blob) == lens.sum():         # else a buffer of wider items (below)
                    payloads = np.frombuffer(blob, np.uint8).reshape(n, int(lens[0]))
                    fixed = True
        if fixed:                           # one structured array: headers and payloads
            size = payloads.shape[1]
            head = np.empty(n, record_dtype(size))
            head['data'] = payloads
            head['length'] = _MESSAGE_FIXED + size
            item = head.dtype.itemsize
            flat = head.view(np.uint8)
            ends = np.arange(item, item * (n + 1), item, dtype=np.int64)
        else:                               # headers in an array, joined with the payloads
            head = np.empty(n, HEAD_DTYPE)
            head['length'] = lens + _MESSAGE_FIXED
            ends = np.cumsum(lens + HEAD_SIZE)
        head['opcode'] = 5
        head['channel'] = channels
        head['sequence'] = sequences
        head['log_time'] = log_times
        head['publish_time'] = publish_times
        if not fixed:
            hb = head.tobytes()
            parts = [b''] * (2 * n)
            parts[0::2] = [hb[i:i + HEAD_SIZE] for i in range(0, n * HEAD_SIZE, HEAD_SIZE)]
            parts[1::2] = payloads
            try:                            # before anything changes: a bad payload raises here
                flat = np.frombuffer(b''.join(parts), np.uint8)
            except TypeError:
                raise TypeError('every payload must be bytes-like (serialized CDR)') from None
            if len(flat) != ends[-1]:       # a buffer of wider items: len() is not its bytes
                payloads = [as_bytes(p) for p in payloads]
                return self.add_messages(channels, log_times, publish_times, sequences,
                                         payloads)
            del parts
        return self._append_records(channels, log_times, flat, ends, n)

    def add_interleaved(self, channels, log_times: np.ndarray, rows, others=()) -> int:
        """Append k streams of fixed-size messages that share the n log times ``log_times``
        (uint64 [ns], ascending), and then ``others``, in exactly the record order (and chunk
        closes) :meth:`add_messages` gives their concatenation -- stream 1's n messages, ...,
        stream k's, then ``others`` -- stably sorted by log time: at each time the k streams'
        records in stream order, an other message after the streams' records of its time.

        ``channels``: k channel ids; ``rows``: k (n, size_i) uint8 arrays (the payloads);
        ``others``: (channel id, log time, payload bytes) triples (few: a chunk's speed
        samples and derived messages).  Publish time = log time, sequence 0.  Why: the k
        streams' records are built as one numpy row per time (k records side by side), so no
        per-message ``bytes`` object is made, joined or sorted (the offline engine's 8 sample
        topics: ~2,000 messages per 0.25 s chunk).  Returns the payload bytes added.
        """
        k, n = len(channels), len(log_times)
        sizes = tuple(int(r.shape[1]) for r in rows)
        dt = _interleaved_dtype(sizes)
        lt = np.asarray(log_times, np.uint64)
        # the constant header fields (opcode, length, channel, sequence) from a template row
        arr = np.repeat(_interleaved_template(sizes, tuple(int(c) for c in channels)), n)
        for i, r in enumerate(rows):
            arr[f'l{i}'] = lt
            arr[f'p{i}'] = lt
            arr[f'd{i}'] = r
        item = dt.itemsize
        flat_rows = arr.view(np.uint8)
        # the others' records, stably by log time, each before the first row after its time
        oth = sorted(((int(t), j, cid, data) for j, (cid, t, data) in enumerate(others)),
                     key=lambda o: o[0])
        recs = [MESSAGE_HEAD.pack(5, _MESSAGE_FIXED + len(d), cid, 0, t, t) + d
                for t, _j, cid, d in oth]
        at = np.searchsorted(lt, np.array([o[0] for o in oth], np.uint64), side='right') \
            if oth else np.zeros(0, np.int64)
        # offsets: rows shift by the bytes of the others inserted before them
        olen = np.array([len(r) for r in recs], np.int64)
        shift = np.zeros(n, np.int64)
        if len(recs):
            before = np.cumsum(olen)
            # others at index <= r precede row r
            cnt = np.searchsorted(at, np.arange(n), side='right')
            nz = cnt > 0
            shift[nz] = before[cnt[nz] - 1]
        lead = np.cumsum((0,) + tuple(HEAD_SIZE + z for z in sizes[:-1]))
        r_start = (np.arange(n, dtype=np.int64) * item + shift)[:, None] + lead[None, :]
        r_len = np.array([HEAD_SIZE + z for z in sizes], np.int64)
        o_start = at.astype(np.int64) * item + np.concatenate(([0], np.cumsum(olen)[:-1])) \
            if len(recs) else np.zeros(0, np.int64)
        starts = np.concatenate((r_start.ravel(), o_start))
        lens = np.concatenate((np.broadcast_to(r_len, (n, k)).ravel(), olen))
        chans = np.concatenate((np.broadcast_to(np.asarray(channels, np.uint16), (n, k)).ravel(),
                                np.array([o[2] for o in oth], np.uint16)))
        times = np.concatenate((np.repeat(lt, k), np.array([o[0] for o in oth], np.uint64)))
        order = np.argsort(starts, kind='stable')
        if len(recs):
            pieces, prev = [], 0
            for a, rec in zip(at.tolist(), recs):
                if a > prev:
                    pieces.append(flat_rows[prev * item:a * item])
                    prev = a
                pieces.append(rec)
            pieces.append(flat_rows[prev * item:])
            flat = np.frombuffer(b''.join(pieces), np.uint8)
        else:
            flat = flat_rows
        ends = (starts + lens)[order]
        total = k * n + len(recs)
        if total == 0:
            return 0
        return self._append_records(chans[order], times[order], flat, ends, total)

    def _append_records(self, channels, log_times, flat, ends, n: int) -> int:
        """Add n complete Message records (``flat``, record i ending at ``ends[i]``) to the
        open chunk, closing chunks by size as :meth:`add_message` would after each record;
        the payload bytes added.
        """
        starts = np.concatenate(([0], ends[:-1]))      # of each record, from the block start
        s = 0
        while s < n:
            base = int(starts[s])
            # close after the first record whose end passes chunk_size (as add_message does)
            limit = self.chunk_size - len(self._buf) + base
            i = max(int(np.searchsorted(ends, limit, side='right')), s)
            e = min(i + 1, n)
            offsets = (starts[s:e] + (len(self._buf) - base)).astype(np.uint64)
            seg = (channels[s:e], log_times[s:e], offsets)
            self._flush_lists()
            self._buf += memoryview(flat[base:int(ends[e - 1])])
            self._segs.append(seg)
            self._n += e - s
            if i < n:
                self.close_chunk()
            s = e
        return int(ends[-1]) - n * HEAD_SIZE

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write a Metadata record now (after every closed chunk; the open one stays open)."""
        self.drain()
        offset = self._pos
        rec = _record(Metadata(name=name, metadata=dict(data)))
        self._put_direct(rec)
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=len(rec), name=name))

    # chunks -------------------------------------------------------------------------------
    def close_chunk(self, flush_file: bool = False) -> None:
        """Hand the open chunk (if it has messages) to the worker; with ``flush_file`` the
        worker also flushes the file object after writing it.  Returns at once (unless the
        worker is :data:`_QUEUE_CHUNKS` chunks behind); raises the worker's error if it had one.
        """
        self._raise_worker_error()
        if self._n == 0:
            if flush_file:
                self._queue.put(('flush',))
            return
        self._flush_lists()
        segs = self._segs
        ch = np.concatenate([s[0] for s in segs]) if len(segs) > 1 else segs[0][0]
        lt = np.concatenate([s[1] for s in segs]) if len(segs) > 1 else segs[0][1]
        off = np.concatenate([s[2] for s in segs]) if len(segs) > 1 else segs[0][2]
        start, end = int(lt.min()), int(lt.max())
        ids, counts = np.unique(ch, return_counts=True)
        for cid, k in zip(ids.tolist(), counts.tolist()):
            self._counts[cid] = self._counts.get(cid, 0) + k
        self.message_count += self._n
        self._start_time = start if self._start_time is None else min(self._start_time, start)
        self._end_time = max(self._end_time, end)
        job = ('chunk', self._buf, start, end, ch, lt, off, flush_file)
        self._new_chunk()
        self._queue.put(job)

    def drain(self) -> None:
        """Wait until the worker has written everything handed to it (not the open chunk)."""
        self._queue.join()
        self._raise_worker_error()

    def flush(self) -> None:
        """Close the open chunk, wait for it to be written and flush the file object."""
        self.close_chunk(flush_file=True)
        self.drain()

    def finish(self) -> None:
        """Close the open chunk, wait for the worker, write DataEnd, the summary (schemas,
        channels, statistics, chunk and metadata indexes), summary offsets, footer and magic.
        """
        try:
            self.close_chunk()
            self.drain()
        finally:
            self.stop()
        self._raise_worker_error()
        self._put_direct(_record(DataEnd(data_section_crc=0)))
        self._put_direct(self._summary())
        self._file.flush()

    def abort(self) -> None:
        """Stop after an error: write the open chunk and whatever is queued as complete chunks
        (a file that a tolerant reader or ``recover`` restores), no summary.  Raises the
        worker's error, if any, after the worker has stopped.
        """
        if self.closed:
            return
        try:
            if self._error is None:
                self.close_chunk(flush_file=True)
        finally:
            self.stop()
        self._raise_worker_error()

    # internals ----------------------------------------------------------------------------
    def _new_chunk(self):
        self._buf = bytearray()
        self._n = 0
        self._segs: list[tuple] = []        # (channels, log times, offsets) arrays, in order
        self._ch: list[int] = []            # one-by-one messages not yet in _segs
        self._lt: list[int] = []
        self._off: list[int] = []

    def _flush_lists(self):
        if self._ch:
            self._segs.append((np.array(self._ch, np.uint16), np.array(self._lt, np.uint64),
                               np.array(self._off, np.uint64)))
            self._ch, self._lt, self._off = [], [], []

    def _maybe_close(self):
        if self._n and len(self._buf) > self.chunk_size:
            self.close_chunk()

    def _put_direct(self, data: bytes) -> None:
        """Write bytes in this thread (only while the worker is idle: see :meth:`drain`)."""
        self._file.write(data)
        self._pos += len(data)

    def _raise_worker_error(self):
        if self._error is not None:
            raise self._error

    def stop(self) -> None:
        """End the worker after what is queued (no more chunks are written; idempotent)."""
        if not self.closed:
            self.closed = True
            self._queue.put(None)
            self._thread.join()

    def _run(self):
        """Worker: write queued chunks in order until told to stop (or the interpreter exits
        with nothing queued); after a failure the rest is dropped, the error kept.
        """
        while True:
            try:
                job = self._queue.get(timeout=_IDLE_POLL_S)
            except queue.Empty:
                if not threading.main_thread().is_alive():
                    return
                continue
            try:
                if job is None:
                    return
                if self._error is None:
                    if job[0] == 'chunk':
                        self._write_chunk(*job[1:])
                    else:
                        self._file.flush()
            except BaseException as exc:        # kept and raised in the caller's thread
                self._error = exc
            finally:
                self._queue.task_done()

    def _write_chunk(self, data, start, end, ch, lt, off, flush_file):
        crc = zlib.crc32(data)
        packed = self._compress(data) if self._compress is not None else data
        name = self.compression.encode()
        length = 8 + 8 + 8 + 4 + 4 + len(name) + 8 + len(packed)
        chunk_start = self._pos
        self._put_direct(_CHUNK_HEAD.pack(Opcode.CHUNK, length, start, end, len(data), crc)
                         + _U32.pack(len(name)) + name + _U64.pack(len(packed)))
        self._put_direct(packed)
        index_start = self._pos
        index, offsets = _message_indexes(ch, lt, off, index_start)
        self._put_direct(index)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_start,
            chunk_length=9 + length, message_index_offsets=offsets,
            message_index_length=len(index), compression=self.compression,
            compressed_size=len(packed), uncompressed_size=len(data)))
        if flush_file:
            self._file.flush()

    def _summary(self) -> bytes:
        """Summary section, summary offsets and footer (what ``mcap.writer.Writer`` writes)."""
        start = self._pos
        b = RecordBuilder()
        groups = []

        def group(opcode, records):
            g = b.count
            for r in records:
                r.write(b)
            groups.append(SummaryOffset(group_opcode=opcode, group_start=start + g,
                                        group_length=b.count - g))
        stats = Statistics(
            message_count=self.message_count, schema_count=len(self._schemas),
            channel_count=len(self._channels), attachment_count=0,
            metadata_count=len(self._metadata_indexes), chunk_count=len(self._chunk_indexes),
            message_start_time=self._start_time or 0, message_end_time=self._end_time,
            channel_message_counts=dict(sorted(self._counts.items())))
        group(Opcode.SCHEMA, self._schemas.values())
        group(Opcode.CHANNEL, self._channels.values())
        group(Opcode.STATISTICS, [stats])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, [])
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        offsets_start = start + b.count
        for g in groups:
            g.write(b)
        summary = b.end()
        footer_head = struct.pack('<BQQQ', Opcode.FOOTER, 8 + 8 + 4, start, offsets_start)
        crc = zlib.crc32(footer_head, zlib.crc32(summary))
        footer = _record(Footer(summary_start=start, summary_offset_start=offsets_start,
                                summary_crc=crc))
        return summary + footer + MAGIC


def as_bytes(data) -> bytes:
    """``bytes`` of a bytes-like payload (TypeError for anything else, e.g. str or int)."""
    try:
        return memoryview(data).tobytes()
    except TypeError:
        raise TypeError(f'every payload must be bytes-like (serialized CDR), got '
                        f'{type(data).__name__}') from None


def _record(rec) -> bytes:
    b = RecordBuilder()
    rec.write(b)
    return b.end()


def _compressor(name: str):
    """A function bytes -> compressed bytes (None for no compression); used by the worker."""
    if name == 'zstd':
        import zstandard
        return zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress
    if name == 'lz4':
        import lz4.frame
        return lz4.frame.compress
    return None


def _message_indexes(ch, lt, off, at: int) -> tuple[bytes, dict[int, int]]:
    """The MessageIndex records of one chunk (channels in order of first appearance) and
    their file offsets (written at byte ``at``).
    """
    ids, first = np.unique(ch, return_index=True)
    out, offsets = [], {}
    for cid in ids[np.argsort(first)].tolist():
        if len(ids) == 1:
            t, o = lt, off
        else:
            m = ch == cid
            t, o = lt[m], off[m]
        entries = np.empty((len(t), 2), '<u8')
        entries[:, 0] = t
        entries[:, 1] = o
        raw = entries.tobytes()
        offsets[cid] = at
        rec = _INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 2 + 4 + len(raw), cid, len(raw)) + raw
        out.append(rec)
        at += len(rec)
    return b''.join(out), offsets
