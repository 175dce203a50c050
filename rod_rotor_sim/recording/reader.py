"""A tolerant MCAP reader: every readable message of a complete, truncated or damaged log, and
the problems found (byte offset and kind) in words a user can act on (:func:`explain`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk



# --------------------------------------------------------------------------------------------
# Tolerant reader

class LogError(Exception):
    """A log that cannot be read (completely): the message says why, for a user."""


@dataclass
class Problem:
    """Something wrong in a log: where (byte offset) and what."""
    offset: int
    kind: str                  # 'truncated', 'corrupt-chunk', 'corrupt-record', 'no-footer'
    detail: str

    def __str__(self):
        return f'{self.kind} at byte {self.offset}: {self.detail}'


@dataclass
class LogScan:
    """What a pass over a log found (filled in while :meth:`McapLog.messages` runs)."""
    complete: bool = False                     # footer reached: the writer finished the file
    chunks_ok: int = 0
    chunks_bad: int = 0
    messages: int = 0
    problems: list[Problem] = field(default_factory=list)


class McapLog:
    """Sequential, tolerant reader of an MCAP file (this project's or any rosbag2 MCAP).

    :meth:`messages` yields ``(channel, schema, message)`` in file order, messages of a chunk
    sorted by log time.  Strict mode raises :class:`LogError` at the first problem (truncation,
    CRC mismatch, undecodable record); ``partial=True`` skips damaged chunks and stops at a
    truncation, recording each problem in ``self.scan.problems``.  Opening a missing or
    non-MCAP file raises :class:`LogError` at once.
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
        self.size = self.path.stat().st_size
        with open(self.path, 'rb') as fh:
            magic = fh.read(8)
        if len(magic) < 8 or magic != b'\x89MCAP0\r\n':
            raise LogError(f'{self.path}: not an MCAP file (bad or missing magic bytes)')
        self.header: Header | None = None
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.scan = LogScan()

    def messages(self, partial: bool = False) -> Iterator[tuple[Channel, Schema | None, Message]]:
        self.scan = scan = LogScan()
        with open(self.path, 'rb') as fh:
            reader = StreamReader(fh, emit_chunks=True, record_size_limit=self.size)
            records = reader.records
            while True:
                offset = fh.tell()
                try:
                    record = next(records)
                except StopIteration:
                    break
                except (McapError, ValueError, KeyError, UnicodeDecodeError, OSError,
                        MemoryError, OverflowError) as exc:
                    kind = 'truncated' if _is_eof(exc, fh, self.size) else 'corrupt-record'
                    self._problem(Problem(offset, kind, _describe(exc, self.size - offset)),
                                  partial)
                    break
                if isinstance(record, Chunk):
                    try:
                        inner = breakup_chunk(record, validate_crc=True)
                    except Exception as exc:     # zstd/lz4 errors have no common base class
                        scan.chunks_bad += 1
                        self._problem(Problem(offset, 'corrupt-chunk',
                                              f'{type(exc).__name__}: {exc}'), partial)
                        continue
                    scan.chunks_ok += 1
                    msgs = []
                    for rec in inner:
                        if isinstance(rec, Message):
                            msgs.append(rec)
                        else:
                            self._note(rec)
                    msgs.sort(key=lambda m: m.log_time)
                    for msg in msgs:
                        out = self._resolve(msg, offset, partial)
                        if out is not None:
                            scan.messages += 1
                            yield out
                elif isinstance(record, Message):
                    out = self._resolve(record, offset, partial)
                    if out is not None:
                        scan.messages += 1
                        yield out
                elif isinstance(record, Footer):
                    scan.complete = True
                else:
                    self._note(record)
        if not scan.complete and not any(p.kind == 'truncated' for p in scan.problems):
            self._problem(Problem(self.size, 'no-footer', 'file ends without a footer'),
                          partial)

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
        return channel, self.schemas.get(channel.schema_id), msg

    def _problem(self, problem: Problem, partial: bool):
        self.scan.problems.append(problem)
        if not partial:
            raise LogError(explain(self.path, problem))

    def rosbag2_metadata(self) -> dict | None:
        """The parsed ``rosbag2`` metadata record (after a full pass), or None."""
        text = self.metadata.get('rosbag2', {}).get('serialized_metadata')
        if not text:
            return None
        try:
            return yaml.safe_load(text)
        except yaml.YAMLError:
            return None


def _is_eof(exc, fh, size) -> bool:
    from mcap.exceptions import EndOfFile
    return isinstance(exc, EndOfFile) or fh.tell() >= size


def _describe(exc, remaining) -> str:
    name = type(exc).__name__
    text = str(exc)
    return f'{name}{": " + text if text else ""} ({remaining} bytes left unread)'


def explain(path, problem: Problem) -> str:
    """A user-facing sentence about a problem and what to do about it."""
    if problem.kind in ('truncated', 'no-footer'):
        what = ('is truncated or unfinished (the writer did not finish it, e.g. it was '
                f'killed): {problem}')
    elif problem.kind == 'corrupt-chunk':
        what = f'has a corrupt chunk (checksum or decompression failure): {problem}'
    else:
        what = f'is corrupt: {problem}'
    return (f'{path} {what}. Use `rod-rotor-sim mcap recover {path} OUT.mcap` to salvage the '
            'complete chunks, or replay with allow_partial:=true to play what is readable.')
