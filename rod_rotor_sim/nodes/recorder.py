"""Recorder node ``rotor_recorder`` (executable ``recorder``): topics -> rosbag2-style MCAP.

Subscribes with ``raw=True`` and writes the serialized CDR bytes as received (no
deserialize/re-serialize) through :class:`rod_rotor_sim.recording.Rosbag2McapWriter`.

Parameters (read at start):
- ``output`` (string): MCAP file to write; default (parameter not given)
  ``rotor_<YYYYmmdd_HHMMSS>.mcap`` in the working folder.  Parent folders are created.  An
  explicitly empty ``output:=''`` is a start-up error (exit code 2).
- ``overwrite`` (bool, default false): an existing ``output`` file is refused (start-up error,
  exit code 2, the file untouched) unless this is true.  The recorder never destroys data.
- ``topics`` (string array): what to record.  Each entry is a regular expression matched against
  the whole fully-qualified topic name; entries not starting with ``/`` or ``^`` are taken
  relative to the node's namespace.  Plain names are therefore exact matches.  Empty (default):
  everything under the node's namespace plus ``/clock``, ``/diagnostics`` and
  ``/parameter_events`` (hidden topics and ``/rosout`` excluded).
- ``poll_period`` (s, default 0.5): how often the graph is polled for new topics.
- ``chunk_interval`` (s, default 0.5): a chunk is closed and written at least this often, so a
  SIGKILL loses at most about this much data.
- ``compression`` (``zstd`` | ``lz4`` | ``none``, default ``zstd``).
- ``queue_depth`` (default 5000): subscription history depth (KEEP_LAST; at least the deepest
  publisher's), absorbs bursts while the recorder is busy.

Command line shortcut: ``recorder [-o FILE] [TOPIC ...] [--ros-args ...]`` sets ``output`` and
``topics``.  SIGINT / SIGTERM finish the file (summary, index, ``rosbag2`` metadata record).
"""
from __future__ import annotations

import argparse
import importlib
import re
import signal
import sys
import time
from datetime import datetime
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy._rclpy_pybind11 import RCLError
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
from rclpy.signals import SignalHandlerOptions
from rclpy.type_support import check_is_valid_msg_type

from rod_rotor_sim import recording
from rod_rotor_sim.nodes.common import StartupError, check_ros_args, init_ros, warn_startup

DEFAULT_EXTRA = ('/clock', '/diagnostics', '/parameter_events')


def import_message_type(type_name: str):
    """The Python class of ``pkg/msg/Type`` (raises ImportError/AttributeError if unknown)."""
    pkg, name = recording.split_type(type_name)
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def qos_to_dict(qos) -> dict:
    """An rclpy QoSProfile -> rosbag2's serialized form (see :func:`recording.qos_dict`)."""
    def enum_name(value, default):
        try:
            return value.name.lower()
        except AttributeError:
            return default

    def ns(d):
        try:
            return int(d.nanoseconds)
        except AttributeError:
            return recording.INFINITE_NS
    return recording.qos_dict(
        history=enum_name(qos.history, 'unknown'), depth=qos.depth,
        reliability=enum_name(qos.reliability, 'unknown'),
        durability=enum_name(qos.durability, 'unknown'),
        deadline_ns=ns(qos.deadline), lifespan_ns=ns(qos.lifespan),
        liveliness=enum_name(qos.liveliness, 'unknown'),
        lease_ns=ns(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions)


class _Sub:
    """One recorded topic: the bare rcl subscription, its message class and MCAP topic."""

    __slots__ = ('topic', 'cls', 'handle')

    def __init__(self, topic, cls, handle):
        self.topic, self.cls, self.handle = topic, cls, handle


class Recorder(Node):
    """Records selected topics to one MCAP file; see the module docstring for parameters.

    The data path bypasses the rclpy executor (whose per-callback overhead limits a Python
    subscriber to ~3k messages/s): every recorded topic is a bare ``rcl`` subscription that the
    node does not register with itself, so no executor sees it.  :meth:`run` waits on them with
    an rclpy ``WaitSet`` and, for every ready one, takes raw (serialized) messages with
    ``take_message(cls, raw=True)`` until its queue is empty, writing each straight into the
    MCAP writer.  The node's own entities (parameter services) are served by an executor with
    ``spin_once(0)`` in the same loop; the graph is polled there too.
    """

    #: at most this many messages are taken from one topic before the others get a turn
    BATCH = 2000

    def __init__(self, **kwargs):
        super().__init__('rotor_recorder', **kwargs)
        ro = ParameterDescriptor(read_only=True)
        self.declare_parameter('output', '', ro)
        self.declare_parameter('topics', [''], ro)
        self.declare_parameter('poll_period', 0.5, ro)
        self.declare_parameter('chunk_interval', 0.5, ro)
        self.declare_parameter('compression', 'zstd', ro)
        self.declare_parameter('queue_depth', 5000, ro)
        self.declare_parameter('overwrite', False, ro)
        output = self.get_parameter('output').value
        if not output:
            if 'output' in (getattr(self, '_parameter_overrides', None) or {}):
                raise StartupError("output:='' is empty: give a file name, or leave the "
                                   'parameter out for the default rotor_<date_time>.mcap')
            output = datetime.now().strftime('rotor_%Y%m%d_%H%M%S.mcap')
        overwrite = bool(self.get_parameter('overwrite').value)
        if Path(output).is_dir():
            raise StartupError(f'output {output} is a folder; give a file name')
        if Path(output).exists() and not overwrite:
            raise StartupError(f'output {output} exists; the recorder does not overwrite data: '
                               'choose another name or set -p overwrite:=true')
        self._patterns = self._compile([t for t in self.get_parameter('topics').value if t])
        self._depth = int(self.get_parameter('queue_depth').value)
        self._poll_period = float(self.get_parameter('poll_period').value)
        self.writer = recording.Rosbag2McapWriter(
            output, chunk_interval=float(self.get_parameter('chunk_interval').value),
            compression=str(self.get_parameter('compression').value), overwrite=overwrite)
        self._subs: dict[str, _Sub] = {}
        self._skipped: set[str] = set()
        self._started_ns = time.time_ns()
        self._stop = False
        self._wait_set = None
        self.get_logger().info(f'recording to {self.writer.path}')
        # status with every graph poll: what each recorded topic's reader is matched with (a
        # script waits on it before it starts a source; docs/RECORDING.md)
        self._pub_status = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._poll()

    # topic selection ------------------------------------------------------------------------
    def _compile(self, entries):
        ns = self.get_namespace().rstrip('/')
        pats = []
        for entry in entries:
            if not entry.startswith(('/', '^')):
                entry = f'{ns}/{entry}'
            try:
                pats.append(re.compile(entry))
            except re.error as exc:
                raise ValueError(f'topics entry {entry!r} is not a valid regex: {exc}') from None
        return pats

    def wanted(self, topic: str) -> bool:
        if self._patterns:
            return any(p.fullmatch(topic) for p in self._patterns)
        if topic in DEFAULT_EXTRA:
            return True
        if topic == '/rosout' or any(part.startswith('_') for part in topic.split('/')):
            return False
        ns = self.get_namespace().rstrip('/')
        return topic.startswith(ns + '/')

    # discovery ------------------------------------------------------------------------------
    def _poll(self):
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._skipped or not self.wanted(topic):
                continue
            pubs = self.get_publishers_info_by_topic(topic)
            if not pubs:
                continue        # QoS unknown until a publisher shows up; try again next poll
            type_name = types[0]
            if len(types) > 1:
                self.get_logger().warning(f'{topic} has several types {types}; recording '
                                          f'{type_name}')
            try:
                cls = import_message_type(type_name)
                check_is_valid_msg_type(cls)
                entry = self.writer.add_topic(topic, type_name, [qos_to_dict(p.qos_profile)
                                                                 for p in pubs])
            except (ImportError, AttributeError, RuntimeError, recording.SchemaNotFound) as exc:
                self.get_logger().error(f'not recording {topic}: unknown type {type_name} '
                                        f'({exc})')
                self._skipped.add(topic)
                continue
            self._subscribe(topic, cls, entry.topic, self._subscription_qos(pubs))
            self.get_logger().info(f'recording {topic} [{type_name}]')

    def status(self) -> DiagnosticStatus:
        """``<node>: recording``: the file, messages written, and per recorded topic
        ``<topic> matched`` (publishers its reader is matched with) and ``<topic> messages``.
        """
        values = [KeyValue(key='file', value=str(self.writer.path)),
                  KeyValue(key='messages', value=str(self.writer.message_count)),
                  KeyValue(key='topics', value=str(len(self._subs)))]
        for topic, sub in sorted(self._subs.items()):
            entry = self.writer.topics.get(sub.topic)
            matched = sub.handle.get_publisher_count()
            values += [KeyValue(key=f'{topic} matched', value=str(matched)),
                       KeyValue(key=f'{topic} messages', value=str(entry.count if entry else 0))]
        name = self.get_fully_qualified_name()
        return DiagnosticStatus(level=DiagnosticStatus.OK, name=f'{name}: recording',
                                hardware_id=name, values=values,
                                message=f'{len(self._subs)} topics, '
                                        f'{self.writer.message_count} messages')

    def _publish_status(self) -> None:
        msg = DiagnosticArray(status=[self.status()])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._pub_status.publish(msg)

    def _subscribe(self, topic, cls, mcap_topic, qos) -> None:
        """A bare rcl subscription (not registered with the node: no executor takes from it)."""
        with self.handle:
            handle = _rclpy.Subscription(self.handle, cls, topic, qos.get_c_qos_profile())
        self._subs[topic] = _Sub(mcap_topic, cls, handle)
        self._wait_set = None           # rebuilt with the new subscription

    def _subscription_qos(self, pubs) -> QoSProfile:
        # Same rule as rosbag2: request the strongest policy every publisher offers.  The
        # history is at least as deep as every publisher's, so a burst a publisher could hold
        # also fits in the recorder's queue while it is busy.
        reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in pubs)
        latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
        depth = max([self._depth] + [int(p.qos_profile.depth) for p in pubs
                                     if p.qos_profile.history == HistoryPolicy.KEEP_LAST])
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=depth,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)

    @property
    def recorded_topics(self):
        return sorted(self._subs)

    # data path ------------------------------------------------------------------------------
    def drain(self, sub: _Sub, limit: int | None = None) -> int:
        """Take up to ``limit`` queued messages of one topic into the file; returns the count."""
        take = sub.handle.take_message
        write = self.writer.write
        cls, topic = sub.cls, sub.topic
        n = 0
        limit = self.BATCH if limit is None else limit
        while n < limit:
            got = take(cls, True)
            if got is None:
                break
            data, info = got
            # log time = reception (system clock, ns); publish time = the sender's stamp
            recv = info.get('received_timestamp') or time.time_ns()
            write(topic, data, recv, info.get('source_timestamp') or recv)
            n += 1
        return n

    def spin_data_once(self, timeout_sec: float) -> int:
        """Wait up to ``timeout_sec`` for data; drain every ready topic; returns messages taken."""
        subs = list(self._subs.values())
        if not subs:
            time.sleep(timeout_sec)
            return 0
        ws = self._wait_set
        if ws is None:
            ws = self._wait_set = _rclpy.WaitSet(len(subs), 0, 0, 0, 0, 0, self.context.handle)
        ws.clear_entities()
        for s in subs:
            ws.add_subscription(s.handle)
        ws.wait(int(timeout_sec * 1e9))
        ready = set(ws.get_ready_entities('subscription'))
        n = 0
        for s in subs:
            if s.handle.pointer in ready:
                n += self.drain(s)
        return n

    def request_stop(self, *_):
        """Ask :meth:`run` to drain what is queued, finish the file and return."""
        self._stop = True

    def run(self, executor=None) -> None:
        """Record until :meth:`request_stop` (signal) or context shutdown, then drain."""
        from rclpy.executors import SingleThreadedExecutor
        if executor is None:
            executor = SingleThreadedExecutor(context=self.context)
            executor.add_node(self)
        next_poll = time.monotonic() + self._poll_period
        next_exec = 0.0
        try:
            while not self._stop and self.context.ok():
                self.spin_data_once(0.05)
                now = time.monotonic()
                if now >= next_poll:
                    self._poll()
                    self._publish_status()
                    next_poll = now + self._poll_period
                if now >= next_exec:            # parameter services of this node
                    executor.spin_once(timeout_sec=0.0)
                    next_exec = now + 0.05
                self.writer.poll()
            if self.context.ok():
                # stop requested: take what DDS has already delivered (bounded)
                deadline = time.monotonic() + 2.0
                while time.monotonic() < deadline and self.spin_data_once(0.02):
                    pass
        finally:
            executor.remove_node(self)

    def close(self):
        """Finish the MCAP file (idempotent)."""
        if not self.writer.finished:
            self.writer.finish({'recorder_node': self.get_fully_qualified_name(),
                                'recorder_started_ns': self._started_ns})
            # print, not the logger: after SIGINT the context (and /rosout) is already gone
            print(f'[rotor_recorder] wrote {self.writer.message_count} messages on '
                  f'{len(self.writer.topics)} topics to {self.writer.path}', file=sys.stderr,
                  flush=True)

    def destroy_node(self):
        for s in self._subs.values():
            try:
                s.handle.destroy_when_not_in_use()
            except Exception:       # already gone with the context
                pass
        self._subs.clear()
        self._wait_set = None
        return super().destroy_node()


def _parse_cli(argv):
    from rclpy.utilities import remove_ros_args
    rest = remove_ros_args(args=argv)
    parser = argparse.ArgumentParser(prog=rest[0] if rest else 'recorder',
                                     description='Record topics to a rosbag2-style MCAP file.')
    parser.add_argument('-o', '--output', help='MCAP file (parameter output)')
    parser.add_argument('topics', nargs='*', help='topic names or regexes (parameter topics)')
    ns = parser.parse_args(rest[1:])
    from rclpy.parameter import Parameter
    overrides = []
    if ns.output:
        overrides.append(Parameter('output', Parameter.Type.STRING, ns.output))
    if ns.topics:
        overrides.append(Parameter('topics', Parameter.Type.STRING_ARRAY, ns.topics))
    return overrides


def main(args=None):
    argv = list(sys.argv if args is None else args)
    try:
        check_ros_args(argv)            # before rclpy parses them: one line, exit code 2
        overrides = _parse_cli(argv)
    except (StartupError, RCLError) as exc:
        print(f'recorder: error: {exc}', file=sys.stderr, flush=True)
        return 2
    # Own signal handlers: SIGINT/SIGTERM only ask the loop to stop, so the messages DDS has
    # already delivered are still taken (the context stays valid) before the file is finished.
    try:
        init_ros(argv, signal_handler_options=SignalHandlerOptions.NO)
    except StartupError as exc:
        print(f'recorder: error: {exc}', file=sys.stderr)
        return 2
    node = None
    stop = {'requested': False}

    def on_signal(signum, frame):
        stop['requested'] = True
        if node is not None:
            node.request_stop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    try:
        node = Recorder(parameter_overrides=overrides)
        warn_startup(node)
        if stop['requested']:
            node.request_stop()
        node.run()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except FileExistsError as exc:          # created between the check and the open
        print(f'recorder: error: output {exc.filename} exists; the recorder does not '
              'overwrite data (-p overwrite:=true to replace it)', file=sys.stderr)
        return 2
    except (ValueError, OSError, StartupError, ParameterException, NameValidationException) \
            as exc:
        print(f'recorder: error: {exc}', file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
