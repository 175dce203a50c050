"""A rosbag2-compatible MCAP writer over serialized CDR bytes (no rclpy).

What rosbag2's MCAP storage plugin writes in Jazzy, and so this writer: profile ``ros2``; one
schema per type named ``pkg/msg/Type`` with encoding ``ros2msg`` (:mod:`.schemas`); channels with
message encoding ``cdr`` and metadata ``offered_qos_profiles`` (YAML list) and
``topic_type_hash`` (RIHS01); and a metadata record ``rosbag2`` whose ``serialized_metadata`` is
the bag's ``metadata.yaml`` (version 9).  Small, time-bounded chunks limit what a killed writer
loses.  Times are integer nanoseconds since the Unix epoch.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import yaml
from mcap.writer import CompressionType, Writer

from .schemas import (BAG_VERSION, LIBRARY, ROS_DISTRO, SchemaNotFound, full_type, qos_yaml,
                      ros2msg_schema, type_hash)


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
                 compression: str = 'zstd', monotonic: Callable[[], float] = time.monotonic,
                 overwrite: bool = True):
        self.path = Path(path)
        self.file_name = self.path.name     # name in the rosbag2 metadata (recover: final name)
        comp = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE, '': CompressionType.NONE}
        if compression not in comp:
            raise ValueError(f'compression must be one of zstd, lz4, none (got {compression!r})')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # 'xb': an existing file is refused atomically (FileExistsError), never truncated
        self._file = open(self.path, 'wb' if overwrite else 'xb')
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
        return bag_metadata_yaml(self.file_name, list(self.topics.values()), self.start_ns,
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

    def close(self) -> None:
        """Close the file without finishing it (after an error; :meth:`finish` is the normal
        end).
        """
        if not self.finished:
            self.finished = True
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
