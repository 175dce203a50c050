"""``recover``: copy every readable message of a damaged log into a finished, valid file."""
from __future__ import annotations

import os
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path


from .reader import LogError, McapLog, Problem
from .schemas import parse_qos_yaml
from .writer import Rosbag2McapWriter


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
    chunks_partial: int = 0            # trailing incomplete chunk whose intact part was kept
    partial_messages: int = 0          # messages taken from it


def recover(src, dst, *, compression: str = 'zstd', overwrite: bool = False) -> RecoverResult:
    """Copy every readable message of ``src`` into a finished, indexed file ``dst``.

    Kept: every complete chunk that passes its CRC, and the intact messages of a trailing chunk
    cut short by a truncation (:class:`McapLog` with ``partial=True``).  Schemas, channel
    metadata and the ``rosbag2`` metadata record are carried over; the record is rebuilt from
    the salvaged messages (an unfinished file has none).  The output is written to a temporary
    name beside ``dst`` and renamed when finished, so ``dst`` is either absent or a complete,
    valid file -- never half-written.  An existing ``dst`` is refused unless ``overwrite``.
    """
    log = McapLog(src)
    dst = Path(dst)
    if dst.resolve() == log.path.resolve():
        raise LogError('recover: output must differ from the input')
    if dst.exists() and not overwrite:
        raise LogError(f'{dst} exists; choose another output name or pass --force to replace it')
    if not dst.parent.is_dir():
        raise LogError(f'{dst}: folder {dst.parent} does not exist')
    tmp = dst.with_name(f'.{dst.name}.{os.getpid()}.partial')
    try:
        result = _copy(log, tmp, compression, dst.name)
        os.replace(tmp, dst)
    except OSError as exc:
        raise LogError(f'recover: cannot write {dst}: {exc.strerror or exc}') from None
    finally:
        if tmp.exists():
            tmp.unlink()
    return result


def _copy(log: McapLog, out_path: Path, compression: str, final_name: str) -> RecoverResult:
    out = Rosbag2McapWriter(out_path, chunk_interval=1e9, compression=compression,
                            overwrite=False)
    out.file_name = final_name
    per_topic: dict[str, int] = defaultdict(int)
    try:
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
        info = old.get('rosbag2_bagfile_information')
        custom = info.get('custom_data') if isinstance(info, dict) else None
        custom = dict(custom) if isinstance(custom, dict) else {}
        custom['recovered_from'] = str(log.path)
        out.finish(custom)
    finally:
        if not out.finished:
            out.close()
    s = log.scan
    return RecoverResult(out.message_count, s.chunks_ok, s.chunks_bad, s.complete, s.problems,
                         out.start_ns, out.end_ns, dict(per_topic), s.chunks_partial,
                         s.partial_messages)
