"""``recover``: copy every readable message of a damaged log into a finished, valid file."""
from __future__ import annotations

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
