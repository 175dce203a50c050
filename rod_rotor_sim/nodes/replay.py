"""Replay node ``rotor_replay`` (executable ``replay``): republish an MCAP log with its timing.

Reads this project's recordings or any rosbag2 MCAP with CDR messages of installed types and
publishes every message, as the recorded serialized bytes, on its original topic, spaced by the
recorded log times divided by ``rate``.

Node parameters:
- ``input`` (string): the MCAP file (or the first positional command-line argument).
- ``rate`` (>0, default 1.0): playback speed factor; may be changed while playing.
- ``loop`` (bool, default false): start again at the end until stopped.
- ``clock`` (bool, default true): publish ``/clock``.  A log that contains ``/clock`` (the
  simulator's simulation time) has it republished as recorded; otherwise ``/clock`` is
  synthesized at ``clock_rate`` Hz (wall) from the recorded log time, like ``ros2 bag play
  --clock``, also when a ``topics`` filter leaves the recorded ``/clock`` out.  The clock
  timer runs on the steady (wall) clock, so ``use_sim_time:=true`` on the replay node works
  (a ROS-time timer would wait for the very ``/clock`` it publishes).  false: no ``/clock``.
- ``clock_rate`` (Hz, default 100).
- ``topics`` (string array): regexes of topics to play (whole-name match); empty: all.
- ``allow_partial`` (bool, default false): play what is readable of a truncated or damaged file
  (and skip topics of unknown types) instead of refusing it.
- ``wait_for_subscribers`` (int, default 0): before playing, wait until every publisher has at
  least this many subscribers (up to ``wait_timeout`` s, default 30), then ``start_delay`` s
  more (default 0.5): the publisher sees a match before the subscriber's side of the DDS match
  is complete, and a reader that has not matched the writer yet drops the first samples.

A missing, truncated or corrupt file, or a message type that is not installed, ends the node
with a one-paragraph error on stderr and exit code 1 (never a traceback).
Command line: ``replay FILE [--rate R] [--loop] [--allow-partial] [--ros-args ...]``.
"""
from __future__ import annotations

import argparse
import importlib
import re
import signal
import sys
import threading
import time

import rclpy
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rcl_interfaces.msg import SetParametersResult

from rod_rotor_sim import recording
from rod_rotor_sim.nodes.common import StartupError, check_ros_args, init_ros, warn_startup


class ReplayError(Exception):
    """A log that cannot be played; the message is for the user."""


def _message_class(type_name: str):
    pkg, name = recording.split_type(type_name)
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def _qos_from_channel(channel) -> QoSProfile:
    profiles = recording.parse_qos_yaml(channel.metadata.get('offered_qos_profiles', ''))
    reliable, latched = True, False
    if profiles:
        rel = str(profiles[0].get('reliability', 'reliable')).lower()
        dur = str(profiles[0].get('durability', 'volatile')).lower()
        # rosbag2 before v9 wrote enum integers: 2 = best effort, 1 = transient local
        reliable = rel not in ('best_effort', '2')
        latched = dur in ('transient_local', '1')
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


class Replay(Node):
    """See the module docstring."""

    def __init__(self, **kwargs):
        super().__init__('rotor_replay', **kwargs)
        self.declare_parameter('input', '')
        self.declare_parameter('rate', 1.0)
        self.declare_parameter('loop', False)
        self.declare_parameter('clock', True)
        self.declare_parameter('clock_rate', 100.0)
        self.declare_parameter('topics', [''])
        self.declare_parameter('allow_partial', False)
        self.declare_parameter('wait_for_subscribers', 0)
        self.declare_parameter('start_delay', 0.5)
        self.declare_parameter('wait_timeout', 30.0)
        self.rate = float(self.get_parameter('rate').value)
        if self.rate <= 0:
            raise ReplayError(f'rate must be > 0 (got {self.rate})')
        self.add_on_set_parameters_callback(self._on_params)
        self._lock = threading.Lock()
        self._wall_ref = time.monotonic()
        self._log_ref = 0
        self._log_end = 0
        self._clock_pub = None
        self.published = 0
        self.passes = 0

    def _on_params(self, params):
        for p in params:
            if p.name == 'rate':
                if p.type_ not in (Parameter.Type.DOUBLE, Parameter.Type.INTEGER) or p.value <= 0:
                    return SetParametersResult(successful=False, reason='rate must be > 0')
                with self._lock:
                    # re-anchor so the change applies from now on without a jump
                    now = time.monotonic()
                    self._log_ref = self._log_now(now)
                    self._wall_ref = now
                    self.rate = float(p.value)
            elif p.name in ('input', 'allow_partial', 'topics'):
                return SetParametersResult(successful=False,
                                           reason=f'{p.name} is read at start only')
        return SetParametersResult(successful=True)

    def _log_now(self, now):
        return self._log_ref + int((now - self._wall_ref) * self.rate * 1e9)

    # preparation ----------------------------------------------------------------------------
    def prepare(self):
        """Check the file and create publishers; raises ReplayError with the reason.

        A finished file (summary and indexes intact) is prepared from its index alone:
        message counts and span per channel from the MessageIndex records, no chunk read
        (seconds for an hour-long log); its chunks' CRCs are checked as playback reaches
        them (a damaged one stops a strict replay there, exit 1, or is skipped with
        ``allow_partial``).  Any other file is read whole first, so a truncated or damaged
        one is refused (or its readable part measured) before anything is published.
        """
        path = self.get_parameter('input').value
        if not path:
            raise ReplayError('no input file: give FILE or -p input:=FILE')
        self.partial = bool(self.get_parameter('allow_partial').value)
        pats = [re.compile(t) for t in self.get_parameter('topics').value if t]
        try:
            self.log = recording.McapLog(path)
            counts, first, last = self._spans()
        except recording.LogError as exc:
            raise ReplayError(str(exc)) from None
        for problem in self.log.scan.problems:
            self.get_logger().warning(f'{self.log.path}: {problem} (playing what is readable)')
        if not counts:
            raise ReplayError(f'{self.log.path}: no readable messages')
        self.use_clock = bool(self.get_parameter('clock').value)
        self.pubs = {}
        unknown = []
        for cid in sorted(counts):
            channel = self.log.channels[cid]
            if pats and not any(p.fullmatch(channel.topic) for p in pats):
                continue
            if channel.topic == '/clock' and not self.use_clock:
                continue
            schema = self.log.schemas.get(channel.schema_id)
            type_name = schema.name if schema is not None else ''
            try:
                if channel.message_encoding != 'cdr':
                    raise ValueError(f'message encoding {channel.message_encoding!r}')
                cls = _message_class(type_name)
            except (ImportError, AttributeError, ValueError, recording.SchemaNotFound) as exc:
                unknown.append(f'{channel.topic} [{type_name or "no schema"}]: {exc}')
                continue
            self.pubs[cid] = self.create_publisher(cls, channel.topic, _qos_from_channel(channel))
        if unknown:
            text = '; '.join(unknown)
            if not self.partial:
                raise ReplayError(f'{self.log.path}: unknown message type(s), not installed '
                                  f'here: {text}. Install the message package, or replay the '
                                  'rest with allow_partial:=true.')
            self.get_logger().warning(f'skipping topics of unknown type: {text}')
        if not self.pubs:
            raise ReplayError(f'{self.log.path}: nothing to play (no selected topic of a '
                              'known type)')
        # a recorded /clock counts only if it is played (a topics filter may leave it out)
        has_clock = any(self.log.channels[c].topic == '/clock' for c in self.pubs)
        if self.use_clock and not has_clock:
            from rosgraph_msgs.msg import Clock
            self._clock_msg = Clock()
            self._clock_pub = self.create_publisher(Clock, '/clock', 10)
            # a steady (wall) timer: with use_sim_time:=true a ROS-time timer would wait for
            # the very /clock it is meant to publish
            self.create_timer(1.0 / float(self.get_parameter('clock_rate').value),
                              self._tick_clock,
                              clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self._log_first, self._log_end = first, last
        self.get_logger().info(f'{self.log.path}: {sum(counts.values())} messages on '
                               f'{len(self.pubs)} topics over {(last - first) / 1e9:.2f} s')

    def _spans(self):
        """({channel id: messages}, first, last log time [ns]) of the readable messages."""
        stats = self.log.channel_stats()
        if stats is not None:
            stats = {cid: v for cid, v in stats.items() if v[0]}
            if not stats:
                return {}, None, None
            return ({cid: v[0] for cid, v in stats.items()},
                    min(v[1] for v in stats.values()), max(v[2] for v in stats.values()))
        counts, first, last = {}, None, None
        for channel, _schema, msg in self.log.messages(partial=self.partial):
            counts[channel.id] = counts.get(channel.id, 0) + 1
            first = msg.log_time if first is None else min(first, msg.log_time)
            last = msg.log_time if last is None else max(last, msg.log_time)
        return counts, first, last

    def _tick_clock(self):
        if not self.playing:
            return
        with self._lock:
            t = min(self._log_now(time.monotonic()), self._pass_end)
        self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = divmod(t, 1_000_000_000)
        self._clock_pub.publish(self._clock_msg)

    playing = False
    _pass_end = 0

    def wait_for_subscribers(self, stop: threading.Event):
        want = int(self.get_parameter('wait_for_subscribers').value)
        if want <= 0:
            return
        deadline = time.monotonic() + float(self.get_parameter('wait_timeout').value)
        while not stop.is_set() and time.monotonic() < deadline:
            if all(p.get_subscription_count() >= want for p in self.pubs.values()):
                stop.wait(max(0.0, float(self.get_parameter('start_delay').value)))
                return
            time.sleep(0.02)
        if not stop.is_set():
            self.get_logger().warning('not every topic has a subscriber; playing anyway')

    # playback -------------------------------------------------------------------------------
    def play(self, stop: threading.Event):
        loop = bool(self.get_parameter('loop').value)
        while not stop.is_set():
            self._play_once(stop)
            self.passes += 1
            if not loop:
                break

    def _play_once(self, stop):
        with self._lock:
            self._wall_ref, self._log_ref = time.monotonic(), self._log_first
            self._pass_end = self._log_end
        self.playing = True
        try:
            # only the played channels, through the index of a finished file
            for channel, _, msg in self.log.messages(
                    partial=self.partial, wanted=lambda ch, _sc: ch.id in self.pubs):
                pub = self.pubs.get(channel.id)
                if pub is None:
                    continue
                while True:
                    with self._lock:
                        wait = (msg.log_time - self._log_ref) / 1e9 / self.rate - \
                            (time.monotonic() - self._wall_ref)
                    if wait <= 0 or stop.is_set():
                        break
                    time.sleep(min(wait, 0.05))     # short naps: stop and rate changes apply
                if stop.is_set():
                    return
                pub.publish(msg.data)
                self.published += 1
        except recording.LogError as exc:       # the file changed under us since prepare()
            raise ReplayError(str(exc)) from None
        finally:
            self.playing = False


def _parse_cli(argv):
    from rclpy.utilities import remove_ros_args
    rest = remove_ros_args(args=argv)
    parser = argparse.ArgumentParser(prog=rest[0] if rest else 'replay',
                                     description='Replay an MCAP log on its original topics.')
    parser.add_argument('input', nargs='?', help='MCAP file (parameter input)')
    parser.add_argument('--rate', type=float, help='playback speed factor (parameter rate)')
    parser.add_argument('--loop', action='store_true', help='loop until stopped')
    parser.add_argument('--allow-partial', action='store_true',
                        help='play the readable part of a damaged file')
    ns = parser.parse_args(rest[1:])
    out = []
    if ns.input:
        out.append(Parameter('input', Parameter.Type.STRING, ns.input))
    if ns.rate is not None:
        out.append(Parameter('rate', Parameter.Type.DOUBLE, ns.rate))
    if ns.loop:
        out.append(Parameter('loop', Parameter.Type.BOOL, True))
    if ns.allow_partial:
        out.append(Parameter('allow_partial', Parameter.Type.BOOL, True))
    return out


def main(args=None):
    argv = list(sys.argv if args is None else args)
    try:
        check_ros_args(argv)            # before rclpy parses them: one line, exit code 2
        overrides = _parse_cli(argv)
    except (StartupError, RuntimeError) as exc:   # RuntimeError: rcl's RCLError
        print(f'replay: error: {exc}', file=sys.stderr, flush=True)
        return 2
    stop = threading.Event()

    def on_signal(signum, frame):
        stop.set()
    # our own handlers: a stop flag that the playback loop and the spin thread both watch
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        init_ros(argv, signal_handler_options=SignalHandlerOptions.NO)
    except StartupError as exc:
        print(f'replay: error: {exc}', file=sys.stderr, flush=True)
        return 2
    node = None
    executor = SingleThreadedExecutor()
    spinner = None
    code = 0
    try:
        node = Replay(parameter_overrides=overrides)
        warn_startup(node)
        node.prepare()
        executor.add_node(node)

        def spin():
            while not stop.is_set() and rclpy.ok():
                executor.spin_once(timeout_sec=0.05)
        spinner = threading.Thread(target=spin, daemon=True)
        spinner.start()
        node.wait_for_subscribers(stop)
        node.play(stop)
        print(f'[rotor_replay] published {node.published} messages in {node.passes} '
              f'pass(es)', file=sys.stderr, flush=True)
    except (ReplayError, recording.LogError) as exc:
        print(f'replay: error: {exc}', file=sys.stderr, flush=True)
        code = 1
    except re.error as exc:
        print(f'replay: error: bad topics regex: {exc}', file=sys.stderr, flush=True)
        code = 2
    except (ParameterException, NameValidationException, StartupError) as exc:
        print(f'replay: error: {exc}', file=sys.stderr, flush=True)
        code = 2
    finally:
        stop.set()
        if spinner is not None:
            spinner.join(timeout=2.0)
        if node is not None:
            executor.remove_node(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
