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
``topics``.  SIGINT / SIGTERM finish the file (summary, index, ``rosbag2`` metadata record), also
when they come during start-up (no ``KeyboardInterrupt`` traceback).

Guarantees at the edges (README "Reliability"):

- one writer per file: while it records, the recorder holds an exclusive lock (``flock``) on
  ``.<name>.lock`` beside the output; a second recorder given the same output, with or without
  ``overwrite:=true``, is refused at start (exit 2) and the first one's file is untouched;
- a write that fails (disk full, file-size limit, I/O error) ends the recording with one line
  naming the file, the reason and how to restore it; the chunks already written stay in the
  file, the open one is closed as far as the disk allows, and ``rod-rotor-sim mcap recover``
  restores what reached the disk; exit code 1.
"""
from __future__ import annotations

import signal
import sys


def _remember_signal(signum, _frame):
    _EARLY_SIGNALS.append(signum)


# A SIGINT/SIGTERM while the (heavy) imports below run is remembered, not raised as a
# KeyboardInterrupt traceback; main() installs its own handlers and honours it.
_EARLY_SIGNALS: list[int] = []
try:
    _PREVIOUS_HANDLERS = {s: signal.signal(s, _remember_signal)
                          for s in (signal.SIGINT, signal.SIGTERM)}
except ValueError:              # imported outside the main thread: nothing to guard
    _PREVIOUS_HANDLERS = {}

import argparse  # noqa: E402
import errno  # noqa: E402
import fcntl  # noqa: E402
import importlib  # noqa: E402
import os  # noqa: E402
import re  # noqa: E402
import time  # noqa: E402
from datetime import datetime  # noqa: E402
from pathlib import Path  # noqa: E402

try:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.exceptions import NameValidationException, ParameterException
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
    from rclpy.signals import SignalHandlerOptions
    from rclpy.type_support import check_is_valid_msg_type

    from rod_rotor_sim import recording
    from rod_rotor_sim.nodes.common import (PolledGroup, StartupError, check_ros_args, init_ros,
                                            warn_startup)
finally:
    for _sig, _handler in _PREVIOUS_HANDLERS.items():
        if signal.getsignal(_sig) is _remember_signal:
            signal.signal(_sig, _handler)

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
    """One recorded topic: the rclpy subscription (raw), its message class and MCAP topic."""

    __slots__ = ('topic', 'cls', 'sub')

    def __init__(self, topic, cls, sub):
        self.topic, self.cls, self.sub = topic, cls, sub


class RecordingFailed(Exception):
    """Writing the file failed while recording (disk full, I/O error): one line, exit code 1."""


class OutputLock:
    """An exclusive advisory lock (``flock``) on ``.<name>.lock`` beside an output file, held
    while one recorder writes it; a second one is refused (:class:`StartupError`).

    The lock dies with its process (a killed recorder leaves only a stale, unlocked file that
    the next recorder takes over); :meth:`release` unlinks it while still holding it, and
    :meth:`__init__` re-checks that the file it locked is still the one on disk, so two
    recorders can never both hold the lock of one output.
    """

    def __init__(self, output: Path):
        real = Path(os.path.realpath(output))
        self.path = real.with_name(f'.{real.name}.lock')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(20):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                owner = os.pread(fd, 32, 0).decode(errors='replace').strip() or '?'
                os.close(fd)
                if exc.errno not in (errno.EAGAIN, errno.EACCES):
                    raise
                raise StartupError(
                    f'output {output} is being written by another recorder (pid {owner}, lock '
                    f'{self.path}); two recorders never share a file: choose another name')
            try:
                current = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                current = False
            if current:
                break
            os.close(fd)            # its owner unlinked it after we opened it: lock anew
        else:
            raise StartupError(f'output {output}: could not take the lock {self.path}')
        os.ftruncate(fd, 0)
        os.pwrite(fd, f'{os.getpid()}\n'.encode(), 0)
        self._fd = fd

    def release(self) -> None:
        """Unlink the lock file and drop the lock (idempotent)."""
        if self._fd is None:
            return
        try:
            os.unlink(self.path)
        except OSError:
            pass
        os.close(self._fd)
        self._fd = None


class Recorder(Node):
    """Records selected topics to one MCAP file; see the module docstring for parameters.

    Every recorded topic is a raw subscription (serialized CDR bytes) in one callback group
    (``PolledGroup(executed=True)``: an executor callback per message limits a Python
    subscriber to ~3k messages/s); the node's executor waits on them with its own entities
    (parameter services), and a ready topic's whole queue (up to :attr:`BATCH` messages) is
    written straight into the MCAP writer in one dispatch.  The graph is polled in
    :meth:`run` too.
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
        self._patterns = self._compile([t for t in self.get_parameter('topics').value if t])
        self._depth = int(self.get_parameter('queue_depth').value)
        self._poll_period = float(self.get_parameter('poll_period').value)
        self._lock = OutputLock(Path(output))       # before the file is looked at or opened
        try:
            if Path(output).exists() and not overwrite:
                raise StartupError(f'output {output} exists; the recorder does not overwrite '
                                   'data: choose another name or set -p overwrite:=true')
            self.writer = recording.Rosbag2McapWriter(
                output, chunk_interval=float(self.get_parameter('chunk_interval').value),
                compression=str(self.get_parameter('compression').value), overwrite=overwrite)
        except BaseException:
            self._lock.release()
            raise
        self._subs: dict[str, _Sub] = {}
        self._skipped: set[str] = set()
        self._group = PolledGroup(executed=True)
        self._started_ns = time.time_ns()
        self._stop = False
        self.failure: OSError | None = None     # the write error that ended the recording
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
            entry = self.writer.topics.get(sub.topic) if sub is not None else None
            matched = sub.sub.get_publisher_count() if sub is not None else 0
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
        """A raw subscription in the drained group (``PolledGroup(executed=True)``), without
        QoS-event handlers: rclpy's executor rebuilds its wait set in Python at every wake-up,
        and each handler is an entry of it (the recorder's QoS is the strongest every publisher
        offers when it subscribes: what the handler would say, rclpy's log line on an
        incompatible QoS, concerns only a publisher that appears later with a weaker one).
        """
        from rclpy.event_handler import SubscriptionEventCallbacks
        entry = _Sub(mcap_topic, cls, None)
        entry.sub = self.create_subscription(
            cls, topic, lambda data, info, e=entry: self._on_ready(e, data, info), qos,
            callback_group=self._group, raw=True,
            event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))
        self._subs[topic] = entry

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

    # data path ------------------------------------------------------------------------------
    def _on_ready(self, sub: _Sub, data, info) -> None:
        """Executor callback of a ready topic: its first message, then the rest of its queue."""
        self.drain(sub, self.BATCH, first=(data, info))

    def drain(self, sub: _Sub, limit: int | None = None, first=None) -> int:
        """Take up to ``limit`` queued messages of one topic (after ``first``, a (data, info)
        already taken) into the file, in one :meth:`Rosbag2McapWriter.write_batch`; returns
        the count.
        """
        limit = self.BATCH if limit is None else limit
        payloads, recv, sent = [], [], []
        got = first
        with sub.sub.handle:
            take, cls = sub.sub.handle.take_message, sub.cls
            while True:
                if got is not None:
                    data, info = got
                    # log time = reception (system clock, ns); publish time = the sender's
                    r = info.get('received_timestamp') or time.time_ns()
                    payloads.append(data)
                    recv.append(r)
                    sent.append(info.get('source_timestamp') or r)
                if len(payloads) >= limit:
                    break
                got = take(cls, True)
                if got is None:
                    break
        if payloads:
            self._writer_call(self.writer.write_batch, sub.topic, recv, payloads, sent)
        return len(payloads)

    def request_stop(self, *_):
        """Ask :meth:`run` to drain what is queued, finish the file and return."""
        self._stop = True

    def run(self, executor=None) -> None:
        """Record until :meth:`request_stop` (signal) or context shutdown, then drain.

        Raises :class:`RecordingFailed` when a write fails (the file is then unfinished:
        :meth:`close` closes what it can).
        """
        from rclpy.executors import SingleThreadedExecutor
        if executor is None:
            executor = SingleThreadedExecutor(context=self.context)
            executor.add_node(self)
        next_poll = time.monotonic() + self._poll_period
        try:
            while not self._stop and self.context.ok():
                executor.spin_once(timeout_sec=0.05)
                now = time.monotonic()
                if now >= next_poll:
                    self._poll()
                    self._publish_status()
                    next_poll = now + self._poll_period
                self._writer_call(self.writer.poll)
            if self.context.ok():
                # stop requested: take what DDS has already delivered (bounded)
                deadline = time.monotonic() + 2.0
                while time.monotonic() < deadline and sum(
                        self.drain(s) for s in list(self._subs.values())):
                    pass
        except RecordingFailed as exc:
            self.failure = exc.__cause__
            raise
        finally:
            executor.remove_node(self)

    def _writer_call(self, fn, *args):
        try:
            return fn(*args)
        except OSError as exc:
            raise RecordingFailed(exc) from exc

    def failure_text(self, exc: OSError) -> str:
        """One line: the write error, what is in the file and how to restore it."""
        why = exc.strerror or str(exc)
        return (f'writing {self.writer.path} failed ({why}) after '
                f'{self.writer.message_count} messages; the file is unfinished: '
                f'`rod-rotor-sim mcap recover {self.writer.path} OUT.mcap` restores what '
                'reached the disk')

    def close(self) -> bool:
        """Finish the MCAP file (idempotent); after a write error close what can be closed.

        Returns False if the file could not be finished (the reason is in :attr:`failure`).
        """
        ok = True
        if not self.writer.finished:
            if self.failure is None:
                try:
                    self.writer.finish({'recorder_node': self.get_fully_qualified_name(),
                                        'recorder_started_ns': self._started_ns})
                except OSError as exc:          # the disk filled up at the very end
                    self.failure = exc
            if self.failure is not None:
                try:
                    self.writer.close()         # the open chunk as far as the disk allows
                except OSError:
                    pass                        # the same error again: already said
                ok = False
            else:
                # print, not the logger: after SIGINT the context (and /rosout) is gone
                print(f'[rotor_recorder] wrote {self.writer.message_count} messages on '
                      f'{len(self.writer.topics)} topics to {self.writer.path}',
                      file=sys.stderr, flush=True)
        self._lock.release()
        return ok and self.failure is None

    def destroy_node(self):
        self._subs.clear()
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
    node = None
    stop = {'requested': bool(_EARLY_SIGNALS)}

    # Own signal handlers, first: SIGINT/SIGTERM only ask the loop to stop (also during
    # start-up: no KeyboardInterrupt), so the messages DDS has already delivered are still
    # taken (the context stays valid) before the file is finished.
    def on_signal(signum, frame):
        stop['requested'] = True
        if node is not None:
            node.request_stop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    try:
        check_ros_args(argv)            # before rclpy parses them: one line, exit code 2
        overrides = _parse_cli(argv)
    except (StartupError, RuntimeError) as exc:     # RuntimeError: rcl's RCLError
        print(f'recorder: error: {exc}', file=sys.stderr, flush=True)
        return 2
    if stop['requested']:
        return 0                        # stopped before anything was opened
    try:
        init_ros(argv, signal_handler_options=SignalHandlerOptions.NO)
    except StartupError as exc:
        print(f'recorder: error: {exc}', file=sys.stderr)
        return 2
    rc = 0
    try:
        node = Recorder(parameter_overrides=overrides)
        warn_startup(node)
        if stop['requested']:
            node.request_stop()
        node.run()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RecordingFailed:
        rc = 1                          # said by the close below, in one line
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
            if not node.close():
                print(f'recorder: error: {node.failure_text(node.failure)}', file=sys.stderr,
                      flush=True)
                rc = 1
            node.destroy_node()
        rclpy.try_shutdown()
    return rc


if __name__ == '__main__':
    sys.exit(main())
