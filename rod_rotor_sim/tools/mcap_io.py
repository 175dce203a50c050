"""ROS-free MCAP helpers: rosbag2-compatible writing, tolerant reading and recovery.

Everything here works on serialized CDR bytes and plain Python data, so the offline tools
(``rod-rotor-sim mcap ...``) and the tests can use it without rclpy.  The recorder and replay
nodes use it for the file side.

What "rosbag2-compatible" means here (what rosbag2's MCAP storage plugin writes in Jazzy):
profile ``ros2``; one schema per type named ``pkg/msg/Type`` with encoding ``ros2msg`` whose text
is the type's ``.msg`` followed by every dependency (depth first, each once) behind a line of 80
``=`` and ``MSG: pkg/Type``; channels with message encoding ``cdr`` and metadata
``offered_qos_profiles`` (YAML list) and ``topic_type_hash`` (RIHS01); and a metadata record
``rosbag2`` whose ``serialized_metadata`` is the bag's ``metadata.yaml`` (version 9).

Times are integer nanoseconds since the Unix epoch unless stated otherwise.
"""
from __future__ import annotations

import json
import os
import re
import sys
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

ROS_DISTRO = 'jazzy'
BAG_VERSION = 9
LIBRARY = 'rod_rotor_sim recorder'
DELIMITER = '=' * 80

# Field types that are not messages (ROS 2 .msg primitives).
PRIMITIVES = {
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string', 'wstring',
}


class SchemaNotFound(LookupError):
    """No installed definition for a message type (name it and where we looked)."""


class LogError(Exception):
    """A log that cannot be read (completely): the message says why, for a user."""


# --------------------------------------------------------------------------------------------
# Message definitions from the installed share/<pkg>/msg files

def share_dirs() -> list[Path]:
    """Directories holding ``<pkg>/msg/*.msg``: ``$AMENT_PREFIX_PATH`` entries, then the venv."""
    roots = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    roots.append(sys.prefix)
    seen, out = set(), []
    for root in roots:
        d = Path(root) / 'share'
        if d.is_dir() and d not in seen:
            seen.add(d)
            out.append(d)
    return out


def split_type(type_name: str) -> tuple[str, str]:
    """``'pkg/msg/Type'`` or ``'pkg/Type'`` -> ``('pkg', 'Type')``."""
    parts = type_name.strip().split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise SchemaNotFound(f'not a message type name: {type_name!r} (expected pkg/msg/Type)')


def full_type(type_name: str) -> str:
    pkg, name = split_type(type_name)
    return f'{pkg}/msg/{name}'


def _find(pkg: str, name: str, suffix: str) -> Path:
    for share in share_dirs():
        path = share / pkg / 'msg' / f'{name}{suffix}'
        if path.is_file():
            return path
    where = ', '.join(str(s) for s in share_dirs()) or '(no share directories)'
    raise SchemaNotFound(f'no installed definition of {pkg}/msg/{name} ({name}{suffix} not '
                         f'found under {where})')


def _field_types(text: str, pkg: str) -> list[tuple[str, str]]:
    """Message-typed fields of a .msg text as (pkg, Type), in order of appearance."""
    out = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        if len(tokens) < 2:
            continue
        # constants and default values only exist for primitive types, so the type token
        # alone decides whether there is a nested message
        base = re.sub(r'\[.*\]$', '', tokens[0])          # drop [], [N], [<=N]
        base = re.sub(r'<=\d+$', '', base)                # bounded strings
        if base in PRIMITIVES:
            continue
        if base == 'Header':                              # ROS 1 habit, still accepted
            out.append(('std_msgs', 'Header'))
        elif '/' in base:
            p, t = split_type(base)
            out.append((p, t))
        else:
            out.append((pkg, base))
    return out


def ros2msg_schema(type_name: str) -> str:
    """The ``ros2msg`` schema text of a type with all its dependencies (depth first, once)."""
    pkg, name = split_type(type_name)
    root = _find(pkg, name, '.msg').read_text()
    parts = [root.rstrip('\n')]
    seen = {(pkg, name)}

    def visit(text: str, p: str):
        for dep in _field_types(text, p):
            if dep in seen:
                continue
            seen.add(dep)
            dep_text = _find(dep[0], dep[1], '.msg').read_text()
            parts.append(f'{DELIMITER}\nMSG: {dep[0]}/{dep[1]}\n{dep_text.rstrip(chr(10))}')
            visit(dep_text, dep[0])

    visit(root, pkg)
    return '\n'.join(parts) + '\n'


def type_hash(type_name: str) -> str:
    """The type's RIHS01 hash from its installed ``.json`` type description ('' if absent)."""
    pkg, name = split_type(type_name)
    try:
        data = json.loads(_find(pkg, name, '.json').read_text())
    except (SchemaNotFound, ValueError, OSError):
        return ''
    for entry in data.get('type_hashes', []):
        if entry.get('type_name') == f'{pkg}/msg/{name}':
            return entry.get('hash_string', '')
    return ''


# --------------------------------------------------------------------------------------------
# QoS as rosbag2 serializes it (metadata version 9: enum names, durations as sec/nsec)

INFINITE_NS = 0x7FFFFFFFFFFFFFFF


def qos_dict(history='keep_last', depth=10, reliability='reliable', durability='volatile',
             deadline_ns=INFINITE_NS, lifespan_ns=INFINITE_NS, liveliness='automatic',
             lease_ns=INFINITE_NS, avoid_ros_namespace_conventions=False) -> dict:
    """One offered QoS profile as a plain dict in rosbag2's key order."""
    def dur(ns):
        sec, nsec = divmod(int(ns), 1_000_000_000)
        return {'sec': sec, 'nsec': nsec}
    return {
        'history': history, 'depth': int(depth), 'reliability': reliability,
        'durability': durability, 'deadline': dur(deadline_ns), 'lifespan': dur(lifespan_ns),
        'liveliness': liveliness, 'liveliness_lease_duration': dur(lease_ns),
        'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions),
    }


def qos_yaml(profiles: list[dict]) -> str:
    """YAML text of a list of QoS dicts (the channel's ``offered_qos_profiles``)."""
    if not profiles:
        return ''
    return yaml.safe_dump(list(profiles), sort_keys=False, default_flow_style=False).strip()


def parse_qos_yaml(text: str) -> list[dict]:
    """Inverse of :func:`qos_yaml`; tolerant of rosbag2's older integer enums ([] if unusable)."""
    if not text:
        return []
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return [d for d in data if isinstance(d, dict)] if isinstance(data, list) else []


# --------------------------------------------------------------------------------------------
# Writer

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

    A chunk is closed (and written to the OS) when it exceeds ``chunk_size`` bytes or when
    ``chunk_interval`` seconds have passed since the last close, whichever comes first, so a
    process killed outright loses at most about ``chunk_interval`` s of data.  Call
    :meth:`poll` from a timer so quiet periods get flushed too.
    """

    def __init__(self, path, *, chunk_interval: float = 0.5, chunk_size: int = 4 << 20,
                 compression: str = 'zstd', monotonic: Callable[[], float] = time.monotonic):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        comp = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE, '': CompressionType.NONE}
        if compression not in comp:
            raise ValueError(f'compression must be one of zstd, lz4, none (got {compression!r})')
        self._file = open(self.path, 'wb')
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=comp[compression])
        self._writer.start(profile='ros2', library=LIBRARY)
        self._interval = float(chunk_interval)
        self._monotonic = monotonic
        self._last_flush = monotonic()
        self._pending = 0
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, TopicEntry] = {}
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
            schema_id = self._writer.register_schema(type_name, 'ros2msg', text.encode())
            self._schemas[type_name] = schema_id
        digest = type_hash(type_name) if hash_string is None else hash_string
        qos = list(qos or [])
        meta = {'offered_qos_profiles': qos_yaml(qos), 'topic_type_hash': digest}
        cid = self._writer.register_channel(topic=topic, message_encoding='cdr',
                                            schema_id=schema_id, metadata=meta)
        entry = TopicEntry(topic, type_name, cid, qos, digest)
        self.topics[topic] = entry
        return entry

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int | None = None,
              sequence: int = 0) -> None:
        """Append one serialized message to the open chunk (topic must be registered)."""
        entry = self.topics[topic]
        self._writer.add_message(channel_id=entry.channel_id, log_time=log_time, data=data,
                                 publish_time=log_time if publish_time is None else publish_time,
                                 sequence=sequence)
        entry.count += 1
        self.message_count += 1
        self.bytes_written += len(data)
        self._pending += 1
        if self.start_ns is None or log_time < self.start_ns:
            self.start_ns = log_time
        if self.end_ns is None or log_time > self.end_ns:
            self.end_ns = log_time
        if self._monotonic() - self._last_flush >= self._interval:
            self.flush()

    def poll(self) -> None:
        """Close the open chunk if it is older than ``chunk_interval``."""
        if self._pending and self._monotonic() - self._last_flush >= self._interval:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk and hand everything to the OS (survives a SIGKILL)."""
        self._writer.flush()
        self._last_flush = self._monotonic()
        self._pending = 0

    def bag_metadata(self, custom_data: dict | None = None) -> str:
        """The rosbag2 ``metadata.yaml`` text describing what was written so far."""
        return bag_metadata_yaml(self.path.name, list(self.topics.values()), self.start_ns,
                                 self.end_ns, custom_data)

    def finish(self, custom_data: dict | None = None) -> None:
        """Write the ``rosbag2`` metadata record, summary and footer, and close the file."""
        if self.finished:
            return
        self.finished = True
        self._writer.add_metadata('rosbag2', {'serialized_metadata':
                                              self.bag_metadata(custom_data)})
        self._writer.finish()
        self._file.close()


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


# --------------------------------------------------------------------------------------------
# Tolerant reader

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


# --------------------------------------------------------------------------------------------
# Recover

@dataclass
class RecoverResult:
    messages: int
    chunks_ok: int
    chunks_bad: int
    complete: bool
    problems: list[Problem]
    start_ns: int | None
    end_ns: int | None
    per_topic: dict[str, int]


def recover(src, dst, *, compression: str = 'zstd') -> RecoverResult:
    """Copy every readable message of ``src`` (complete chunks) into a finished file ``dst``.

    Schemas, channel metadata and the ``rosbag2`` metadata record are carried over; the record
    is rebuilt from the salvaged messages (an unfinished file has none).
    """
    log = McapLog(src)
    if Path(dst).resolve() == log.path.resolve():
        raise LogError('recover: output must differ from the input')
    out = Rosbag2McapWriter(dst, chunk_interval=1e9, compression=compression)
    per_topic: dict[str, int] = defaultdict(int)
    for channel, schema, msg in log.messages(partial=True):
        if channel.topic not in out.topics:
            qos = parse_qos_yaml(channel.metadata.get('offered_qos_profiles', ''))
            name = schema.name if schema is not None else ''
            text = schema.data.decode(errors='replace') if schema is not None else ''
            out.add_topic(channel.topic, name, qos, schema_text=text,
                          hash_string=channel.metadata.get('topic_type_hash', ''))
        out.write(channel.topic, msg.data, msg.log_time, msg.publish_time, msg.sequence)
        per_topic[channel.topic] += 1
    old = log.rosbag2_metadata() or {}
    custom = (old.get('rosbag2_bagfile_information') or {}).get('custom_data') or {}
    custom = dict(custom)
    custom['recovered_from'] = str(log.path)
    out.finish(custom)
    s = log.scan
    return RecoverResult(out.message_count, s.chunks_ok, s.chunks_bad, s.complete, s.problems,
                         out.start_ns, out.end_ns, dict(per_topic))
