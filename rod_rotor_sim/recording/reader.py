"""A tolerant MCAP reader: every readable message of a complete, truncated or damaged log, and
the problems found (byte offset and kind) in words a user can act on (:func:`explain`).

The reader frames records itself (opcode, length) over a memory map of the file instead of
trusting a stream parser: every length is checked against the bytes that are really there
before anything is parsed, so a truncation anywhere (inside a chunk, a MessageIndex, the
summary, the footer or the closing magic) or a flipped byte ends in a :class:`Problem` naming
the byte offset, never in a ``struct.error`` or a hang.  What is kept:

* every complete chunk whose CRC (and decompression) checks out;
* of a trailing chunk cut short by the end of the file, the inner records that are complete
  in the decompressible prefix and lie inside the chunk's own time range (a truncation does
  not alter the bytes before it);
* after an unreadable top-level record, the reader looks for the next plausible chunk
  (CRC-checked) and carries on, so a damaged region costs only the chunks it covers.

Reading through the index (:meth:`McapLog.index`, :meth:`McapLog.blocks`): a finished file
(footer, summary CRC intact) is read from its summary section -- schemas, channels,
statistics, chunk indexes -- and a reader asking for some channels decompresses only the chunks
that hold them and takes their messages at the offsets of the chunks' MessageIndex records, a
block of arrays per chunk and channel (memory: one chunk at a time, whatever the log's length).
An unfinished or damaged file is read by the tolerant walk above instead, with the same output.
"""
from __future__ import annotations

import mmap
import os
import struct
import zlib
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Iterator

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.records import (Channel, ChunkIndex, DataEnd, Footer, Header, Message, Metadata,
                          MetadataIndex, Schema, Statistics)

MAGIC = b'\x89MCAP0\r\n'
_REC_HEAD = struct.Struct('<BQ')            # opcode, content length
_CHUNK_HEAD = struct.Struct('<QQQII')       # start, end, uncompressed size, crc, len(compr.)
OP = {0x01: 'Header', 0x02: 'Footer', 0x03: 'Schema', 0x04: 'Channel', 0x05: 'Message',
      0x06: 'Chunk', 0x07: 'MessageIndex', 0x08: 'ChunkIndex', 0x09: 'Attachment',
      0x0A: 'AttachmentIndex', 0x0B: 'Statistics', 0x0C: 'Metadata', 0x0D: 'MetadataIndex',
      0x0E: 'SummaryOffset', 0x0F: 'DataEnd'}
_COMPRESSIONS = ('', 'zstd', 'lz4')
_MAX_INFLATE = 1 << 31                      # refuse a chunk claiming > 2 GiB uncompressed
_READ_THREADS = 2                           # chunks decompressed at once (indexed reading)
_READ_AHEAD = 4                             # chunks unpacked ahead of the one handed out


# --------------------------------------------------------------------------------------------
# Tolerant reader

class LogError(Exception):
    """A log that cannot be read (completely): the message says why, for a user."""


@dataclass
class Problem:
    """Something wrong in a log: where (byte offset) and what."""

    offset: int
    kind: str        # 'truncated', 'corrupt-chunk', 'corrupt-record', 'no-footer', 'undecodable'
    detail: str

    def __str__(self):
        return f'{self.kind} at byte {self.offset}: {self.detail}'


@dataclass
class LogScan:
    """What a pass over a log found (filled in while :meth:`McapLog.messages` runs)."""

    complete: bool = False                     # footer reached: the writer finished the file
    chunks_ok: int = 0
    chunks_bad: int = 0
    chunks_partial: int = 0                    # trailing chunk cut short, intact part kept
    partial_messages: int = 0                  # messages salvaged from such a chunk
    messages: int = 0
    intact_until: int = 8                      # end offset of the last good record [byte]
    last_log_ns: int | None = None             # log time of the last message yielded
    problems: list[Problem] = field(default_factory=list)

    def intact(self) -> str:
        """One phrase: what of the file is readable (for messages to the user)."""
        text = (f'{self.messages} messages in {self.chunks_ok} complete chunk(s) up to byte '
                f'{self.intact_until} are intact')
        if self.chunks_partial:
            text += (f' (plus {self.partial_messages} message(s) from the intact part of an '
                     'incomplete chunk)')
        if self.chunks_bad:
            text += f'; {self.chunks_bad} damaged chunk(s) skipped'
        return text


@dataclass
class LogIndex:
    """The summary section of a finished file: what a reader needs without a scan."""

    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    statistics: Statistics | None
    chunks: list[ChunkIndex]
    metadata: list[MetadataIndex]
    summary_start: int


@dataclass
class Block:
    """Messages of one channel from one chunk, in log-time order (:meth:`McapLog.blocks`).

    ``log_times`` uint64 [ns]; ``payloads`` an (n, size) uint8 array when every message of the
    block has the same size (fixed-size types such as Vector3Stamped), else a list of n
    ``bytes``-like objects.
    """

    channel: Channel
    schema: Schema | None
    log_times: np.ndarray
    payloads: object
    chunk_offset: int = -1          # file offset of the chunk (-1: from the tolerant walk)

    def __len__(self):
        return len(self.log_times)

    def rows(self):
        """The payloads one by one (bytes-like)."""
        p = self.payloads
        return [p[i] for i in range(len(p))] if isinstance(p, np.ndarray) else p

    def within(self, log_ranges) -> Block:
        """The messages whose log time lies in one of ``log_ranges`` ([(lo, hi)] [ns])."""
        return _in_ranges(self, np.asarray(log_ranges, np.float64).reshape(-1, 2))


class _Bad(Exception):
    """Internal: a record that cannot be parsed (detail text)."""


def _parse(cls, content: bytes, length: int | None = None):
    """Parse one record's content with the mcap record class; _Bad on any failure."""
    try:
        stream = ReadDataStream(BytesIO(content))
        rec = cls.read(stream, length) if length is not None else cls.read(stream)
    except Exception as exc:          # struct.error, EndOfFile, UnicodeDecodeError, ...
        raise _Bad(f'unreadable {cls.__name__} record ({type(exc).__name__})') from None
    return rec


def _frames(data):
    """``(opcode, content start, content length)`` of the records framed in ``data`` (a
    chunk's records, bytes-like), in order; stops at the first record that does not fit
    completely.  Returns ``(consumed_bytes, error_text or '')`` through StopIteration.value.
    The one walk over a chunk's records (:func:`_inner_records`, :func:`_scan_chunk`).
    """
    pos, n = 0, len(data)
    unpack = _REC_HEAD.unpack_from
    while pos < n:
        if n - pos < 9:
            return pos, f'{n - pos} byte(s) of a record header'
        op, length = unpack(data, pos)
        if length > n - pos - 9:
            return pos, f'{OP.get(op, hex(op))} record needs {length} bytes, {n - pos - 9} left'
        yield op, pos + 9, length
        pos += 9 + length
    return pos, ''


def _inner_records(data):
    """Records inside (the decompressed prefix of) a chunk.

    Yields ``(opcode, record)`` of its Message, Channel and Schema records; stops at the
    first record that does not fit completely.  Returns ``(consumed_bytes, error_text or '')``
    through StopIteration.value.
    """
    frames = _frames(data)
    while True:
        try:
            op, a, length = next(frames)
        except StopIteration as stop:
            return stop.value
        if op not in _INNER:
            continue                                    # unknown inner record: skip
        content = bytes(data[a:a + length])
        yield op, (_parse(Message, content, length) if op == 0x05
                   else _parse(_INNER[op], content))


_INNER = {0x05: Message, 0x04: Channel, 0x03: Schema}


class McapLog:
    """Sequential, tolerant reader of an MCAP file (this project's or any rosbag2 MCAP).

    :meth:`messages` yields ``(channel, schema, message)`` in file order, messages of a chunk
    sorted by log time.  Strict mode raises :class:`LogError` at the first problem (truncation,
    CRC mismatch, undecodable record); ``partial=True`` skips damaged chunks, keeps the intact
    part of a trailing incomplete chunk and stops at a truncation, recording each problem in
    ``self.scan.problems``.  Opening a missing or non-MCAP file raises :class:`LogError` at once.
    """

    def __init__(self, path):
        self.path = Path(path)
        if not self.path.exists():
            raise LogError(f'{self.path}: no such file')
        if self.path.is_dir():
            mcaps = sorted(self.path.glob('*.mcap'))
            if len(mcaps) != 1:
                raise LogError(f'{self.path} is a directory with {len(mcaps)} .mcap files; '
                               'name the file')
            self.path = mcaps[0]
        try:
            self.size = self.path.stat().st_size
            with open(self.path, 'rb') as fh:
                magic = fh.read(8)
        except OSError as exc:
            raise LogError(f'{self.path}: cannot read ({exc.strerror or exc})') from None
        if len(magic) < 8 or magic != MAGIC:
            raise LogError(f'{self.path}: not an MCAP file (bad or missing magic bytes)')
        self.header: Header | None = None
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.scan = LogScan()
        #: chunks decompressed so far (all reading paths): what a reader cost
        self.chunks_unpacked = 0

    # ---------------------------------------------------------------------------- the index
    def index(self) -> LogIndex | None:
        """The summary section if the file is finished and its summary intact, else None.

        Also fills :attr:`schemas`, :attr:`channels`, :attr:`header` and :attr:`metadata`
        (metadata records are read at the offsets of their index).  Read once, then cached.
        """
        if hasattr(self, '_index'):
            return self._index
        self._index = None
        try:
            with open(self.path, 'rb') as fh:
                size = min(self.size, os.fstat(fh.fileno()).st_size)
                if size < 8 + 9 + 29 + 8:
                    return None
                with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
                    self._index = self._read_index(mm, min(size, len(mm)))
        except (OSError, ValueError):
            self._index = None
        return self._index

    def _read_index(self, mm, size: int) -> LogIndex | None:
        if mm[size - 8:size] != MAGIC:
            return None
        foot = size - 8 - 29
        op, length = _REC_HEAD.unpack_from(mm, foot)
        if op != 0x02 or length != 20:
            return None
        start, offsets_start, crc = struct.unpack_from('<QQI', mm, foot + 9)
        if not 8 < start <= foot:
            return None
        if crc and zlib.crc32(mm[foot:foot + 9 + 16], zlib.crc32(mm[start:foot])) != crc:
            return None                     # a damaged summary: the tolerant walk instead
        end = offsets_start if start < offsets_start <= foot else foot
        schemas, channels, chunks, metas, stats = {}, {}, [], [], None
        pos = start
        try:
            while pos < end:
                op, length = _REC_HEAD.unpack_from(mm, pos)
                content = mm[pos + 9:pos + 9 + length]
                if op == 0x03:
                    rec = _parse(Schema, content)
                    schemas[rec.id] = rec
                elif op == 0x04:
                    rec = _parse(Channel, content)
                    channels[rec.id] = rec
                elif op == 0x08:
                    chunks.append(_parse(ChunkIndex, content))
                elif op == 0x0B:
                    stats = _parse(Statistics, content)
                elif op == 0x0D:
                    metas.append(_parse(MetadataIndex, content))
                pos += 9 + length
            head_op, head_len = _REC_HEAD.unpack_from(mm, 8)
            header = _parse(Header, mm[17:17 + head_len]) if head_op == 0x01 else None
            metadata = {}
            for m in metas:
                op, length = _REC_HEAD.unpack_from(mm, m.offset)
                if op == 0x0C:
                    rec = _parse(Metadata, mm[m.offset + 9:m.offset + 9 + length])
                    metadata[rec.name] = dict(rec.metadata)
        except (_Bad, struct.error):
            return None
        chunks.sort(key=lambda c: c.chunk_start_offset)
        self.schemas.update(schemas)
        self.channels.update(channels)
        self.header = header
        self.metadata.update(metadata)
        return LogIndex(schemas, channels, stats, chunks, metas, start)

    def blocks(self, wanted=None, partial: bool = True, *,
               log_ranges=None) -> Iterator[Block]:
        """:class:`Block` s of the channels where ``wanted(channel, schema)`` (all if None), in
        file order: per chunk, one block per wanted channel in it.

        A finished file is read through its index: chunks without a wanted channel are not
        even decompressed, and each message is taken at its MessageIndex offset.  Otherwise
        (unfinished, damaged) the tolerant walk of :meth:`messages` feeds the same blocks.
        ``self.scan`` is filled as by :meth:`messages`.

        ``log_ranges``: ``[(lo, hi), ...]`` log times [ns]: through the index only the chunks
        whose time range meets one of them are read (a time window of an hour-long log costs
        its own chunks), each whole (:meth:`Block.within` trims a block); the walk hands out
        only the messages inside them.
        """
        for group in self._chunk_blocks(wanted, partial, log_ranges):
            yield from group

    def chunk_groups(self, wanted=None, partial: bool = True, *,
                     log_ranges=None) -> Iterator[list[Block]]:
        """The blocks of :meth:`blocks` grouped per chunk (one list per chunk)."""
        return self._chunk_blocks(wanted, partial, log_ranges)

    def indexed(self) -> bool:
        """True if the file is read through its index (finished, summary intact)."""
        idx = self.index()
        return not (idx is None or not idx.chunks
                    and (idx.statistics and idx.statistics.message_count))

    def _chunk_blocks(self, wanted, partial: bool,
                      log_ranges=None) -> Iterator[list[Block]]:
        """Lists of blocks, one list per chunk (see :meth:`blocks`)."""
        # float ns (+-inf for open ends): 0.3 us resolution at today's Unix times
        ranges = None if log_ranges is None else np.asarray(
            [(float(a), float(b)) for a, b in log_ranges], np.float64).reshape(-1, 2)
        if not self.indexed():
            for group in self._walk_blocks(wanted, partial):
                if ranges is not None:
                    group = [_in_ranges(b, ranges) for b in group]
                group = [b for b in group if len(b)]
                if group:
                    yield group
            return
        idx = self.index()
        self.scan = LogScan(complete=True, intact_until=self.size)
        keep = {cid for cid, ch in idx.channels.items()
                if wanted is None or wanted(ch, idx.schemas.get(ch.schema_id))}
        if not keep:
            return
        try:
            fh = open(self.path, 'rb')
        except OSError as exc:
            raise LogError(f'{self.path}: cannot read ({exc.strerror or exc})') from None
        todo = [(ci, [cid for cid in ci.message_index_offsets if cid in keep])
                for ci in idx.chunks
                if ranges is None or _meets(ci.message_start_time, ci.message_end_time,
                                            ranges)]
        todo = [(ci, ids) for ci, ids in todo if ids]
        # pread, not a memory map: pages of a mapped file count in the process's resident
        # memory (and ru_maxrss) once touched, so a long log's would grow with its length
        with fh, ThreadPoolExecutor(max_workers=_READ_THREADS) as pool:
            mm = _PRead(fh)

            def unpack(ci, ids):
                try:
                    raw = self._chunk_data(mm, ci)
                    return [self._indexed_block(mm, raw, ci, cid, idx) for cid in ids]
                except _Bad as exc:
                    return exc
            # decompression, CRC and the payloads' copies release the GIL: the next chunks
            # are unpacked into blocks on other cores while this one is handed out (at most
            # _READ_AHEAD chunks in memory)
            ahead = deque()
            it = iter(todo)
            for ci, ids in it:
                ahead.append((ci, pool.submit(unpack, ci, ids)))
                if len(ahead) >= _READ_AHEAD:
                    break
            while ahead:
                ci, fut = ahead.popleft()
                for nxt in it:
                    ahead.append((nxt[0], pool.submit(unpack, *nxt)))
                    break
                out = fut.result()
                self.chunks_unpacked += 1
                if isinstance(out, _Bad):
                    self.scan.chunks_bad += 1
                    self._problem(Problem(ci.chunk_start_offset, 'corrupt-chunk', str(out)),
                                  partial)
                    continue
                self.scan.chunks_ok += 1
                out = [b for b in out if len(b)]
                for b in out:
                    self.scan.messages += len(b)
                    self.scan.last_log_ns = int(b.log_times[-1])
                if out:
                    yield out

    def channel_stats(self) -> dict[int, tuple[int, int, int, int]] | None:
        """Per channel id ``(messages, first log time, last log time [ns], payload bytes)``
        of a finished file from its MessageIndex records alone (no chunk is decompressed);
        None without a usable index.

        Payload bytes are the distances between consecutive records of a chunk less the
        record header; in the chunks where a channel first appears (which may also hold the
        Schema and Channel records written with it) the records' own lengths are read
        instead (those few chunks are decompressed).
        """
        if not self.indexed():
            return None
        idx = self.index()
        acc: dict[int, list] = {}
        seen: set[int] = set()
        with open(self.path, 'rb') as fh:
            mm = _PRead(fh)
            for ci in idx.chunks:
                first = not seen.issuperset(ci.message_index_offsets)
                seen.update(ci.message_index_offsets)
                ids, offs, times = [], [], []
                for cid, pos in ci.message_index_offsets.items():
                    e = _message_index(mm, pos, cid, ci.uncompressed_size)
                    if e is None:
                        return None         # a damaged index: the caller reads the chunks
                    if not len(e):
                        continue
                    ids.append(np.full(len(e), cid))
                    times.append(e[:, 0])
                    offs.append(e[:, 1].astype(np.int64))
                if not ids:
                    continue
                ch, t, off = (np.concatenate(a) for a in (ids, times, offs))
                order = np.argsort(off, kind='stable')
                ch, t, off = ch[order], t[order], off[order]
                if first:                   # Schema/Channel records may sit in between
                    try:
                        raw = self._chunk_data(mm, ci)
                    except _Bad:
                        return None
                    self.chunks_unpacked += 1
                    lens = _rows_at(raw, off + 1, 8).view('<u8')[:, 0]
                    size = lens.astype(np.int64) - (HEAD_SIZE - 9)
                    del raw
                else:
                    size = np.diff(np.append(off, ci.uncompressed_size)) - HEAD_SIZE
                # per channel of the chunk at once: grouped by a stable sort on the id
                cids, counts = np.unique(ch, return_counts=True)
                by = np.argsort(ch, kind='stable')
                starts = np.cumsum(counts) - counts
                t, size = t[by], size[by].astype(np.int64)
                for cid, n, lo, hi, nb in zip(
                        cids.tolist(), counts.tolist(), np.minimum.reduceat(t, starts).tolist(),
                        np.maximum.reduceat(t, starts).tolist(),
                        np.add.reduceat(size, starts).tolist()):
                    a = acc.get(cid)
                    acc[cid] = [n, lo, hi, nb] if a is None else \
                        [a[0] + n, min(a[1], lo), max(a[2], hi), a[3] + nb]
        return {cid: tuple(v) for cid, v in acc.items()}

    def message_times(self, channel_id: int) -> list[tuple[int, np.ndarray]] | None:
        """``[(chunk offset, log times [ns])]`` of one channel's messages per chunk, in file
        order (a chunk's times sorted, as :meth:`blocks` hands them out), of a finished file,
        from its MessageIndex records alone (no chunk decompressed); None without a usable
        index.  A display picks its windows from them (e.g. the key pulses' messages): the
        n-th message of the channel is the n-th of this list's concatenation.
        """
        if not self.indexed():
            return None
        out = []
        with open(self.path, 'rb') as fh:
            mm = _PRead(fh)
            for ci in self.index().chunks:
                pos = ci.message_index_offsets.get(channel_id)
                if pos is None:
                    continue
                e = _message_index(mm, pos, channel_id, ci.uncompressed_size)
                if e is None:
                    return None             # a damaged index: the caller reads the chunks
                order = np.lexsort((e[:, 1], e[:, 0]))      # log time, file order
                out.append((ci.chunk_start_offset, e[order, 0].copy()))
        return out

    def _chunk_data(self, mm, ci: ChunkIndex) -> np.ndarray:
        """The decompressed, CRC-checked records of the chunk at ``ci`` (uint8 array)."""
        pos = ci.chunk_start_offset
        op, length = _REC_HEAD.unpack(mm[pos:pos + 9])
        if op != 0x06 or pos + 9 + length > len(mm):
            raise _Bad('chunk index points at no chunk')
        return np.frombuffer(_unpack_chunk(mm[pos + 9:pos + 9 + length])[1], np.uint8)

    def _indexed_block(self, mm, raw: np.ndarray, ci: ChunkIndex, cid: int, idx) -> Block:
        entries = _message_index(mm, ci.message_index_offsets[cid], cid, len(raw))
        ok = entries is not None
        if ok:
            order = np.lexsort((entries[:, 1], entries[:, 0]))     # log time, file order
            times, offs = entries[order, 0].copy(), entries[order, 1].astype(np.int64)
            heads = _rows_at(raw, offs, HEAD_SIZE).view(_HEAD_DTYPE)[:, 0]
            sizes = heads['length'].astype(np.int64) - (HEAD_SIZE - 9)
            starts = offs + HEAD_SIZE
            ok = not len(offs) or not (
                np.any(heads['opcode'] != 0x05) or np.any(heads['channel'] != cid)
                or np.any(heads['log_time'] != times) or np.any(sizes < 0)
                or (starts + sizes).max() > len(raw))
        if not ok:
            # the MessageIndex record (outside every CRC) is damaged: find the channel's
            # records in the (CRC-checked) chunk itself
            times, starts, sizes = _scan_chunk(raw, cid)
        if len(sizes) and np.all(sizes == sizes[0]):
            size = int(sizes[0])
            if size <= 512:             # small rows: one gather
                payloads = _rows_at(raw, starts, size)
            else:                       # large rows (waveform blocks): row copies
                payloads = np.empty((len(starts), size), np.uint8)
                for i, a in enumerate(starts.tolist()):
                    payloads[i] = raw[a:a + size]
        else:
            payloads = [raw[a:a + n] for a, n in zip(starts.tolist(), sizes.tolist())]
        ch = idx.channels[cid]
        return Block(ch, idx.schemas.get(ch.schema_id), times, payloads, ci.chunk_start_offset)

    def _walk_blocks(self, wanted, partial):
        """Lists of blocks from the tolerant walk (a file without a usable index), grouped
        as the index groups them: per chunk, one block per wanted channel in it (messages
        outside chunks: groups of up to 1024).  Before, a block ended wherever the channel
        changed: in the rig's chunks, where topics interleave, blocks of one message, and a
        reader's per-block work per message (an unfinished demo's `mcap plot`: 8.7 CPU-s).
        """
        cache = {}
        bufs = {}                   # channel id -> (channel, schema, log times, payloads)
        chunk, n = None, 0
        for ch, schema, msg in self.messages(partial=partial):
            here = self._walk_chunk
            if bufs and (here != chunk or here is None and n >= 1024):
                yield [_block(*buf) for buf in bufs.values()]
                bufs, n = {}, 0
            chunk = here
            ok = cache.get(ch.id)
            if ok is None:
                ok = cache[ch.id] = wanted is None or bool(wanted(ch, schema))
            if not ok:
                continue
            buf = bufs.get(ch.id)
            if buf is None:
                buf = bufs[ch.id] = (ch, schema, [], [])
            buf[2].append(msg.log_time)
            buf[3].append(msg.data)
            n += 1
        if bufs:
            yield [_block(*buf) for buf in bufs.values()]

    # ---------------------------------------------------------------------------- iteration
    def messages(self, partial: bool = False, wanted=None
                 ) -> Iterator[tuple[Channel, Schema | None, Message]]:
        """``(channel, schema, message)`` of every readable message (see the class).

        With ``wanted(channel, schema)`` only those channels, through the index when the file
        is finished (:meth:`blocks`); messages of a chunk in log-time order either way.
        """
        if wanted is not None:
            for group in self._chunk_blocks(wanted, partial):
                yield from merged_messages(group)
            return
        yield from self._messages(partial)

    def _messages(self, partial: bool) -> Iterator[tuple[Channel, Schema | None, Message]]:
        self.scan = LogScan()
        self._walk_chunk = None     # offset of the chunk whose messages are handed out
        try:
            fh = open(self.path, 'rb')
        except OSError as exc:
            raise LogError(f'{self.path}: cannot read ({exc.strerror or exc})') from None
        with fh:
            size = min(self.size, self.path.stat().st_size)    # a file shrinking under us
            if size < 8:
                self._problem(Problem(size, 'truncated', 'the file lost its magic bytes'),
                              partial)
                return
            with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
                size = min(size, len(mm))
                yield from self._walk(mm, size, partial)

    def _walk(self, mm, size: int, partial: bool):
        scan = self.scan
        pos = 8
        data_end = False
        while True:
            if pos >= size:
                if not scan.complete:
                    self._problem(Problem(size, 'truncated' if pos == size else 'corrupt-record',
                                          f'file ends after {pos} bytes without a footer '
                                          '(the writer did not finish it)'), partial)
                return
            if size - pos < 9:
                self._problem(Problem(pos, 'truncated',
                                      f'only {size - pos} byte(s) of a record header left'),
                              partial)
                return
            op, length = _REC_HEAD.unpack_from(mm, pos)
            name = OP.get(op)
            if name is None and op < 0x80:
                # not a record at all: the framing is broken here
                nxt = self._resync(mm, pos + 1, size)
                self._problem(Problem(pos, 'corrupt-record', (
                    f'invalid record opcode 0x{op:02x}: '
                    + (f'bytes {pos}..{nxt} skipped, reading resumes at an intact chunk'
                       if nxt is not None else 'nothing readable after it'))), partial)
                if nxt is None:
                    return
                pos = nxt
                continue
            end = pos + 9 + length
            if end > size:
                nxt = self._resync(mm, pos + 1, size)
                if nxt is not None:         # more intact data follows: a damaged length field
                    self._problem(Problem(pos, 'corrupt-record', (
                        f'{name or "record"} record claims {length} bytes, past the end of the '
                        f'file; bytes {pos}..{nxt} skipped, reading resumes at an intact chunk')),
                        partial)
                    pos = nxt
                    continue
                if name == 'Chunk':
                    yield from self._partial_chunk(mm, pos, size, partial)
                self._problem(Problem(pos, 'truncated',
                                      f'{name or "record"} record needs {length} bytes, only '
                                      f'{size - pos - 9} left'), partial)
                return
            content = mm[pos + 9:end]
            try:
                if name == 'Chunk':
                    msgs = self._chunk(content, pos)
                    scan.chunks_ok += 1
                    scan.intact_until = end
                    self._walk_chunk = pos
                    for msg in msgs:
                        out = self._resolve(msg, pos, partial)
                        if out is not None:
                            yield out
                    pos = end
                    continue
                if name == 'Message':
                    self._walk_chunk = None
                    out = self._resolve(_parse(Message, content, length), pos, partial)
                    if out is not None:
                        yield out
                elif name == 'Footer':
                    _parse(Footer, content)
                    scan.complete = True
                    scan.intact_until = end
                    tail = mm[end:size]
                    if tail != MAGIC:
                        kind = 'truncated' if MAGIC.startswith(tail) else 'corrupt-record'
                        self._problem(Problem(end, kind, f'closing magic bytes missing or '
                                                         f'damaged ({len(tail)} of 8 present)'),
                                      partial)
                    return
                elif name == 'DataEnd':
                    _parse(DataEnd, content)
                    data_end = True
                elif name in ('Schema', 'Channel', 'Header', 'Metadata') and not (
                        data_end and name in ('Schema', 'Channel')
                        and self._known(name, content)):
                    self._note(_parse({'Schema': Schema, 'Channel': Channel, 'Header': Header,
                                       'Metadata': Metadata}[name], content))
                # index, statistics, attachments, summary offsets: not needed to read
            except _Bad as exc:
                self._problem(Problem(pos, 'corrupt-chunk' if name == 'Chunk'
                                      else 'corrupt-record', str(exc)), partial)
                if name == 'Chunk':
                    scan.chunks_bad += 1
                pos = end                   # framing intact: carry on with the next record
                continue
            scan.intact_until = end
            pos = end

    def _known(self, name, content) -> bool:
        # summary-section copies of schemas and channels: keep the data-section ones
        try:
            rid = struct.unpack_from('<H', content, 0)[0]
        except struct.error:
            return False
        return rid in (self.schemas if name == 'Schema' else self.channels)

    def _chunk(self, content: bytes, offset: int) -> list[Message]:
        """Messages of a complete chunk (sorted by log time); _Bad if it fails any check."""
        self.chunks_unpacked += 1
        return self._chunk_messages(_unpack_chunk(content)[1], complete=True)

    def _chunk_messages(self, raw, complete: bool, span=None) -> list[Message]:
        """The Message records of a chunk's records sorted by log time (its Schema and
        Channel records noted).  ``complete``: a damaged record raises _Bad; otherwise (the
        decompressible prefix of a truncated chunk) reading stops there, and only messages
        inside ``span`` (the chunk's own time range) are kept.
        """
        gen = _inner_records(raw)
        msgs = []
        while True:
            try:
                op, rec = next(gen)
            except StopIteration as stop_:
                used, err = stop_.value
                if err and complete:
                    raise _Bad(f'chunk content damaged at inner byte {used}: {err}') from None
                break
            except _Bad:
                if complete:
                    raise
                break
            if op != 0x05:
                self._note(rec)
            elif span is None or span[0] <= rec.log_time <= span[1]:
                msgs.append(rec)                # outside its chunk's range: damaged
        msgs.sort(key=lambda m: m.log_time)
        return msgs

    def _partial_chunk(self, mm, pos: int, size: int, partial: bool):
        """The intact messages of a trailing chunk cut short by the end of the file."""
        if not partial:
            return
        try:
            head, data = _chunk_parts(mm[pos + 9:size])
            start, stop, usize, _crc, compression = head
            raw = _decompress(compression, data, usize, complete=False)
        except _Bad:
            return
        kept = 0
        self._walk_chunk = pos
        for msg in self._chunk_messages(raw, complete=False, span=(start, stop)):
            out = self._resolve(msg, pos, True)
            if out is not None:
                kept += 1
                self.scan.partial_messages += 1
                yield out
        if kept:
            self.scan.chunks_partial += 1

    def _resync(self, mm, start: int, size: int) -> int | None:
        """Offset of the next plausible, CRC-checked chunk record at or after ``start``."""
        pos = start
        while True:
            pos = mm.find(b'\x06', pos, size)
            if pos < 0 or size - pos < 9 + _CHUNK_HEAD.size + 8:
                return None
            if self._chunk_at(mm, pos, size):
                return pos
            pos += 1

    def _chunk_at(self, mm, pos: int, size: int) -> bool:
        """True if a complete chunk with a valid CRC starts at ``pos`` (cheap checks first)."""
        _, length = _REC_HEAD.unpack_from(mm, pos)
        if pos + 9 + length > size:
            return False
        _, _, usize, crc, clen = _CHUNK_HEAD.unpack_from(mm, pos + 9)
        if clen not in (0, 3, 4) or crc == 0 or usize > _MAX_INFLATE:
            return False
        p = pos + 9 + _CHUNK_HEAD.size
        if bytes(mm[p:p + clen]) not in (b'', b'lz4', b'zstd'):
            return False
        (dlen,) = struct.unpack_from('<Q', mm, p + clen)
        if _CHUNK_HEAD.size + clen + 8 + dlen != length:
            return False
        try:
            _unpack_chunk(mm[pos + 9:pos + 9 + length])
        except _Bad:
            return False
        return True

    # ------------------------------------------------------------------------------ records
    def _note(self, rec):
        if isinstance(rec, Schema):
            self.schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            self.channels[rec.id] = rec
        elif isinstance(rec, Header):
            self.header = rec
        elif isinstance(rec, Metadata):
            self.metadata[rec.name] = dict(rec.metadata)

    def _resolve(self, msg: Message, offset: int, partial: bool):
        channel = self.channels.get(msg.channel_id)
        if channel is None:
            self._problem(Problem(offset, 'corrupt-record',
                                  f'message on unknown channel {msg.channel_id}'), partial)
            return None
        self.scan.messages += 1
        self.scan.last_log_ns = msg.log_time
        return channel, self.schemas.get(channel.schema_id), msg

    def _problem(self, problem: Problem, partial: bool):
        self.scan.problems.append(problem)
        if not partial:
            raise LogError(explain(self.path, problem, self.scan))

    def rosbag2_metadata(self) -> dict | None:
        """The parsed ``rosbag2`` metadata record (after a full pass), or None."""
        text = self.metadata.get('rosbag2', {}).get('serialized_metadata')
        if not text:
            return None
        import yaml                 # here: a reader that does not ask needs no YAML
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError:
            return None
        return data if isinstance(data, dict) else None


_INDEX_HEAD = struct.Struct('<BQHI')        # MessageIndex: opcode, length, channel, bytes


class _PRead:
    """Slices of an open file read with ``os.pread`` (``obj[a:b]`` -> bytes, ``len(obj)``)."""

    def __init__(self, fh):
        self._fd = fh.fileno()
        self._size = os.fstat(self._fd).st_size

    def __len__(self):
        return self._size

    def __getitem__(self, sl: slice) -> bytes:
        a = max(sl.start or 0, 0)
        b = min(self._size if sl.stop is None else sl.stop, self._size)
        return os.pread(self._fd, b - a, a) if b > a else b''


def _rows_at(raw: np.ndarray, starts: np.ndarray, width: int) -> np.ndarray:
    """``raw[s:s + width]`` for each ``s`` of ``starts``: one (n, width) uint8 array.  Whole
    rows are gathered from a sliding-window view (a copy per row), not byte by byte through a
    2-D index (7x the time for the rig's 62-byte probe messages; a summary's read-back of the
    demo spent 11 % of its instructions there).  IndexError as indexing for a row past the end.
    """
    if width <= 0 or not len(starts):
        return np.empty((len(starts), max(width, 0)), np.uint8)
    if width > len(raw):
        raise IndexError(f'rows of {width} bytes in a buffer of {len(raw)}')
    return np.lib.stride_tricks.sliding_window_view(raw, width)[starts]


def _message_index(mm, pos: int, cid: int, limit: int) -> np.ndarray | None:
    """(log time, offset) pairs of the MessageIndex record of channel ``cid`` at ``pos``, or
    None if the record is not one (a damaged index: nothing covers it with a CRC).
    """
    try:
        op, length, ch, nbytes = _INDEX_HEAD.unpack(mm[pos:pos + 15])
    except struct.error:
        return None
    if op != 0x07 or ch != cid or nbytes % 16 or length != 6 + nbytes \
            or pos + 15 + nbytes > len(mm):
        return None
    e = np.frombuffer(mm[pos + 15:pos + 15 + nbytes], '<u8').reshape(-1, 2)
    if len(e) and e[:, 1].max() + HEAD_SIZE > limit:
        return None
    return e


def _scan_chunk(raw: np.ndarray, cid: int):
    """(log times, payload starts, sizes) of channel ``cid``'s Message records in a chunk's
    records, found by walking them (log-time order, as the index would give them).
    """
    buf = raw.tobytes()
    times, starts, sizes = [], [], []
    for op, a, length in _frames(buf):
        if op == 0x05 and length >= HEAD_SIZE - 9:
            ch, _seq, log_time = struct.unpack_from('<HIQ', buf, a)
            if ch == cid:
                times.append(log_time)
                starts.append(a - 9 + HEAD_SIZE)
                sizes.append(length - (HEAD_SIZE - 9))
    order = np.argsort(np.asarray(times, np.uint64), kind='stable')
    return (np.asarray(times, np.uint64)[order], np.asarray(starts, np.int64)[order],
            np.asarray(sizes, np.int64)[order])


HEAD_SIZE = 31                  # Message record: opcode, length, channel, sequence, times
_HEAD_DTYPE = np.dtype([('opcode', 'u1'), ('length', '<u8'), ('channel', '<u2'),
                        ('sequence', '<u4'), ('log_time', '<u8'), ('publish_time', '<u8')])


def merged_messages(group: list[Block]):
    """``(channel, schema, Message)`` of one chunk's blocks, interleaved by log time (ties in
    block order), as the tolerant walk yields a chunk's messages.
    """
    rows = [(int(t), k, i) for k, b in enumerate(group)
            for i, t in enumerate(b.log_times.tolist())]
    if len(group) > 1:
        rows.sort()
    data = [b.rows() for b in group]
    for t, k, i in rows:
        b = group[k]
        yield b.channel, b.schema, Message(channel_id=b.channel.id, sequence=0, log_time=t,
                                           publish_time=t, data=bytes(data[k][i]))


def _meets(lo: int, hi: int, ranges: np.ndarray) -> bool:
    """True if the log-time span [lo, hi] meets one of ``ranges`` ((k, 2) array) [ns]."""
    return bool(np.any((ranges[:, 0] <= hi) & (ranges[:, 1] >= lo)))


def _in_ranges(b: Block, ranges: np.ndarray) -> Block:
    """The messages of ``b`` whose log time lies in one of ``ranges`` [ns]."""
    t = b.log_times.astype(np.float64)
    k = np.zeros(len(t), bool)
    for lo, hi in ranges:
        k |= (t >= lo) & (t <= hi)
    if k.all():
        return b
    p = b.payloads
    rows = p[k] if isinstance(p, np.ndarray) else [d for d, keep in zip(p, k) if keep]
    return Block(b.channel, b.schema, b.log_times[k], rows, b.chunk_offset)


def _block(channel, schema, times, datas) -> Block:
    sizes = {len(d) for d in datas}
    if len(sizes) == 1:
        payloads = np.frombuffer(b''.join(datas), np.uint8).reshape(len(datas), -1)
    else:
        payloads = list(datas)
    return Block(channel, schema, np.asarray(times, np.uint64), payloads)


def _chunk_parts(content):
    """((start, end, usize, crc, compression), compressed data) of a chunk's content (the
    data a view into ``content``, not a copy); _Bad if the header does not parse.
    """
    try:
        start, stop, usize, crc, clen = _CHUNK_HEAD.unpack_from(content, 0)
        p = _CHUNK_HEAD.size
        compression = bytes(content[p:p + clen]).decode()
        p += clen
        (dlen,) = struct.unpack_from('<Q', content, p)
        p += 8
    except (struct.error, UnicodeDecodeError):
        raise _Bad('unreadable chunk header') from None
    if compression not in _COMPRESSIONS:
        raise _Bad(f'unknown chunk compression {compression[:20]!r}')
    if usize > _MAX_INFLATE:
        raise _Bad(f'chunk claims {usize} bytes uncompressed')
    data = memoryview(content)[p:p + dlen]
    return (start, stop, usize, crc, compression), data


def _unpack_chunk(content) -> tuple[tuple, bytes]:
    """``(header, records)`` of a complete Chunk record's content: decompressed, its size and
    CRC checked (_Bad naming the failed check).  The one place a whole chunk is unpacked (the
    indexed reading, the tolerant walk, the resync).
    """
    head, data = _chunk_parts(content)
    _start, _stop, usize, crc, compression = head
    raw = _decompress(compression, data, usize, complete=True)
    if len(raw) != usize:
        raise _Bad(f'chunk inflates to {len(raw)} bytes, header says {usize}')
    if crc and zlib.crc32(raw) != crc:
        raise _Bad(f'CRC mismatch (stored {crc:#010x}, computed {zlib.crc32(raw):#010x})')
    return head, raw


def _decompress(compression: str, data, usize: int, complete: bool) -> bytes:
    """Chunk content; with ``complete=False`` the decodable prefix of a truncated chunk."""
    try:
        if compression == '':
            return bytes(data)
        if compression == 'zstd':
            import zstandard
            if complete:
                return zstandard.ZstdDecompressor().decompress(data, max_output_size=usize)
            return zstandard.ZstdDecompressor().decompressobj().decompress(data)
        import lz4.frame
        if complete:
            return lz4.frame.decompress(data)
        return lz4.frame.LZ4FrameDecompressor().decompress(data)
    except Exception as exc:           # zstd/lz4 errors have no common base class
        raise _Bad(f'{compression} decompression failed ({type(exc).__name__}: {exc})') from None


def explain(path, problem: Problem, scan: LogScan | None = None) -> str:
    """A user-facing paragraph about a problem: where, what is intact, what to do."""
    if problem.kind in ('truncated', 'no-footer'):
        what = ('is truncated or unfinished (the writer did not finish it, e.g. it was '
                f'killed): {problem}')
    elif problem.kind == 'corrupt-chunk':
        what = f'has a corrupt chunk (checksum or decompression failure): {problem}'
    else:
        what = f'is corrupt: {problem}'
    intact = f' Before that, {scan.intact()}.' if scan is not None else ''
    return (f'{path} {what}.{intact} Use `rod-rotor-sim mcap recover {path} OUT.mcap` to '
            'salvage the complete chunks, or replay with allow_partial:=true to play what is '
            'readable.')
