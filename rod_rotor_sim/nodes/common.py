"""What every node of the rig shares: the default namespace, stamps, diagnostics key/values and
the node life cycle (:func:`run_node`).  Nodes import this, never each other.
"""
from __future__ import annotations

import re
import sys
import time
from pathlib import Path

import rclpy
import rclpy.callback_groups
import rclpy.clock
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import KeyValue
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException

from rod_rotor_sim._stamps import stamp_parts
from rod_rotor_sim.nodes.isolation import claim_simulator_namespace
from rod_rotor_sim.params import ConfigError
from rod_rotor_sim.params.files import yaml_problem

DEFAULT_NAMESPACE = 'rotor'


def to_stamp(t: float) -> Time:
    """Simulation time [s] -> builtin_interfaces/Time (``_stamps.stamp_parts``)."""
    sec, nanosec = stamp_parts(t)
    return Time(sec=sec, nanosec=nanosec)


def kv(key: str, value) -> KeyValue:
    if isinstance(value, float):
        value = f'{value:.6g}'
    return KeyValue(key=key, value=str(value))


class PolledGroup(rclpy.callback_groups.CallbackGroup):
    """A callback group whose subscriptions the node reads itself, in batches
    (:func:`take_all`), instead of one executor callback per message, which costs more than
    most handlers at a hundred messages a second.

    ``executed=False`` (default): no executor runs them; the node polls them, e.g. from a
    10 Hz timer (monitor, dashboard, analyzer).  ``executed=True``: the executor waits on them
    and hands a ready subscription's first message to its callback, which takes the rest of
    its queue itself (the recorder: one dispatch per wake-up, not per message).
    """

    def __init__(self, executed: bool = False):
        super().__init__()
        self.executed = bool(executed)

    def can_execute(self, entity) -> bool:
        return self.executed

    def beginning_execution(self, entity) -> bool:
        return self.executed

    def ending_execution(self, entity) -> None:
        pass


def take_all(sub, msg_type, raw: bool = False) -> list:
    """Every message waiting on ``sub`` (of a :class:`PolledGroup`), decoded or serialised
    bytes (``raw``); [] while the node shuts down.
    """
    from rclpy.exceptions import InvalidHandle
    out = []
    try:
        with sub.handle:
            while (got := sub.handle.take_message(msg_type, raw)) is not None:
                out.append(got[0])
    except InvalidHandle:
        pass
    return out


class StartupError(Exception):
    """A user error at start (arguments, params files, names): one line, exit code 2."""

    def __str__(self):
        return ' '.join(super().__str__().split())


_RCL_LOCATION = re.compile(r',? at /[^,]*?\.c:\d+')


def init_ros(args=None, **kwargs) -> None:
    """``rclpy.init`` that turns rcl's argument errors into :class:`StartupError`.

    A missing or malformed ``--params-file`` or an invalid remap (``-r __ns:=bad//ns``) fail
    inside rcl with a long message and source locations; this keeps the sentence.
    """
    check_ros_args(sys.argv if args is None else args)
    try:
        rclpy.init(args=args, **kwargs)
    except RuntimeError as exc:     # rcl's errors (RCLError, private to rclpy) are these
        text = _RCL_LOCATION.sub('', str(exc)).replace('failed to initialize rcl: ', '')
        raise StartupError(' '.join(text.split())) from None


def check_ros_args(args) -> None:
    """Check the ``--ros-args`` part of a command line before rcl sees it.

    Raises :class:`StartupError` (one line) for a missing, unreadable, binary or malformed
    ``--params-file`` and an invalid namespace or node-name remap; queues a start-up warning
    for a params file that applies nothing (a bare scalar, no ``<node>: ros__parameters:``).
    rcl would refuse the first kind with a multi-line log and silently ignore the second.
    """
    import yaml
    from rclpy.validate_namespace import validate_namespace
    from rclpy.validate_node_name import validate_node_name

    from rod_rotor_sim.params import load_params_file
    argv = [str(a) for a in args]
    ros, inside = [], False
    for a in argv:                       # only what follows --ros-args (until --)
        if a == '--ros-args':
            inside = True
        elif a == '--' and inside:
            inside = False
        elif inside:
            ros.append(a)
    for i, a in enumerate(ros):
        nxt = ros[i + 1] if i + 1 < len(ros) else None
        if a in ('-r', '--remap') and nxt is not None and ':=' in nxt:
            key, value = nxt.split(':=', 1)
            key = key.split(':', 1)[-1] if key.count(':') == 1 else key   # node:__ns
            try:
                if key == '__ns':
                    validate_namespace(value if value.startswith('/') else '/' + value)
                elif key in ('__node', '__name'):
                    validate_node_name(value)
            except NameValidationException as exc:
                raise StartupError(f'invalid remap {nxt!r}: {_first_line(exc)}') from None
        if a in ('-p', '--param') and nxt is not None and ':=' not in nxt:
            raise StartupError(f'-p {nxt!r}: expected NAME:=VALUE')
    files = [ros[i + 1] for i, a in enumerate(ros[:-1]) if a == '--params-file']
    for name in files:
        path = Path(name)
        if not path.is_file():
            raise StartupError(f'--params-file {name}: no such file')
        try:
            raw = path.read_bytes()
            raw.decode('utf-8')
        except OSError as exc:
            raise StartupError(f'--params-file {name}: cannot read ({exc.strerror})') from None
        except UnicodeDecodeError as exc:
            raise StartupError(f'--params-file {name}: not a text (UTF-8) YAML file '
                               f'(byte {exc.start})') from None
        try:
            yaml.safe_load(raw)
        except yaml.YAMLError as exc:
            raise StartupError(f'--params-file {name}: malformed YAML: '
                               f'{yaml_problem(exc)}') from None
        try:
            load_params_file(path)
        except ConfigError as exc:
            # rcl ignores a file without a node section (e.g. a bare scalar): say so at start
            _WARNINGS.append(f'{exc}; nothing in it is applied')


_WARNINGS: list[str] = []


def warn_startup(node, known=None) -> None:
    """Log the start-up warnings: params files that apply nothing, and parameter names given
    with ``-p`` / ``--params-file`` that the node does not have (with the closest known name).
    """
    from rod_rotor_sim.nodes.ros_params import unknown_names
    log = node.get_logger()
    while _WARNINGS:
        log.warning(_WARNINGS.pop(0))
    given = list(getattr(node, '_parameter_overrides', {}) or {})
    if known is None:                       # every parameter the node has declared
        known = list(getattr(node, '_parameters', {}) or {})
    for name, close in unknown_names(given, known):
        hint = f'; closest known name: {close!r}' if close else ''
        log.warning(f'unknown parameter {name!r} ignored (this node has no such '
                    f'parameter{hint})')


class DeclarationAnnouncer:
    """Gives every subscriber of ``/parameter_events`` the node's parameter declarations.

    rclpy publishes a node's declarations once, while the node starts, on a volatile topic: a
    recorder whose subscription DDS has not matched yet (discovery takes tens of milliseconds,
    more under load) misses them, and the recording loses the node's configuration.  This
    publisher, on the same topic with the same QoS, watches how many subscriptions it has
    matched; each time the number grows (the first time included) it publishes the
    declarations again, one ``new_parameters`` event per parameter as rclpy does, with the
    current values.  Readers take declarations idempotently (``recording/series.py``,
    the scenario engine's live rig), so a subscriber that had them already only sees them twice.
    """

    PERIOD_S = 0.25         # steady-clock check of the matched count (works with sim time)

    def __init__(self, node):
        from rcl_interfaces.msg import ParameterEvent
        from rclpy.event_handler import PublisherEventCallbacks
        from rclpy.qos import qos_profile_parameter_events
        self._node = node
        self._event = ParameterEvent
        self._pub = node.create_publisher(
            ParameterEvent, '/parameter_events', qos_profile_parameter_events,
            event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))
        self._matched = 0
        self.announced = 0          # declaration sets published (tests, diagnostics)
        self._timer = node.create_timer(
            self.PERIOD_S, self._check,
            clock=rclpy.clock.Clock(clock_type=rclpy.clock.ClockType.STEADY_TIME))

    def _check(self) -> None:
        n = self._pub.get_subscription_count()
        if n > self._matched:
            self.announce()
        self._matched = n

    def announce(self) -> None:
        """Publish the node's declarations (current values) now."""
        node = self._node
        names = node.list_parameters([], 0).names
        stamp = node.get_clock().now().to_msg()
        who = node.get_fully_qualified_name()
        for p in node.get_parameters(names):
            self._pub.publish(self._event(stamp=stamp, node=who,
                                          new_parameters=[p.to_parameter_msg()]))
        self.announced += 1


def run_node(node_cls, args=None) -> int:
    """init, construct, spin until SIGINT/SIGTERM, clean shutdown; 2 on a start-up error.

    ``-h``/``--help`` before ``--ros-args`` prints the usage and returns 0 without starting.
    """
    name = node_cls.__name__
    argv = [str(a) for a in (sys.argv if args is None else args)]
    if _help_asked(argv):
        print(_usage(node_cls, argv))
        return 0
    try:
        init_ros(args)
    except StartupError as exc:
        print(f'{name}: error: {exc}', file=sys.stderr)
        return 2
    node = None
    try:
        try:
            node = node_cls()
        except (ConfigError, ParameterException, StartupError, NameValidationException,
                ValueError, OSError) as exc:
            print(f'{name}: configuration error: {_one_line(exc)}', file=sys.stderr)
            return 2
        except RuntimeError as exc:     # an rcl error while creating the node (RCLError)
            print(f'{name}: error: {_one_line(exc)}', file=sys.stderr)
            return 2
        warn_startup(node)
        node.declaration_announcer = DeclarationAnnouncer(node)
        # a node with its own loop (the simulator's tick) runs it; the others spin
        run = getattr(node, 'run_until_shutdown', None)
        if run is not None:
            run()
        else:
            rclpy.spin(node)
    except StartupError as exc:     # raised from a callback early in the node's life
        print(f'{name}: error: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:            # rcl's RCLError
        # SIGTERM shuts the context down from the signal handler; a publish that was under
        # way then fails with "context is invalid": that is the shutdown, not an error.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _help_asked(argv) -> bool:
    """``-h`` or ``--help`` among the node's own arguments (not inside ``--ros-args``)."""
    own = argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]
    return '-h' in own or '--help' in own


def _usage(node_cls, argv) -> str:
    """The ``--help`` text of a node: what it is and how ROS parameters are given."""
    prog = Path(argv[0]).name if argv else node_cls.__name__
    doc = (sys.modules[node_cls.__module__].__doc__ or '').strip().split('\n\n')[0]
    return (f'usage: {prog} [-h] [--ros-args [-p NAME:=VALUE] [--params-file FILE] '
            f'[-r __ns:=/NS] ...]\n\n{" ".join(doc.replace("``", "").split())}\n\n'
            'Settings are ROS parameters (docs/NODES.md lists them);\n'
            '`ros2 param list` shows those of a running node.')


def _first_line(exc) -> str:
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__


def _one_line(exc) -> str:
    return ' '.join(_RCL_LOCATION.sub('', str(exc)).split()) or type(exc).__name__


# --------------------------------------------------------------------------------------------
# The simulator is the clock source and the only one of its namespace

CLASH_WAIT_S = 0.5             # discovery time granted at start to see an older simulator
CLASH_CHECK_PERIOD_S = 2.0     # later checks (two simulators started at the same time)
CLASH_YOUNG_S = 20.0           # a clash seen this soon after start (slow discovery): refuse


def _endpoints(node, topic: str) -> list:
    try:
        return list(node.get_publishers_info_by_topic(topic))
    except Exception:           # graph query during shutdown
        return []


def _clash(node, topic: str) -> list[str]:
    """Other publishers of ``topic`` (fully qualified) than this node's own."""
    infos = _endpoints(node, topic)
    mine = sum(1 for p in node.publishers if p.topic_name == topic)
    if len(infos) <= mine:
        return []
    me = node.get_fully_qualified_name()
    names = [f'{i.node_namespace.rstrip("/")}/{i.node_name}' for i in infos]
    others = list(names)
    for _ in range(mine):       # drop our own entries (same name if the clash is a twin)
        if me in others:
            others.remove(me)
    return others or names


UNKNOWN_NODE = '_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_'    # rmw: name not known yet


def _named_clash(node, topic: str, others: list[str], wait_s: float = 2.0) -> list[str]:
    """``others`` once discovery has told their node names (rmw reports an endpoint before
    its node's name), waiting up to ``wait_s``; a name still unknown is said in words.
    """
    deadline = time.monotonic() + wait_s
    while UNKNOWN_NODE in others and time.monotonic() < deadline:
        time.sleep(0.05)
        others = _clash(node, topic) or others
    return sorted({'a node whose name discovery has not reported yet' if o == UNKNOWN_NODE
                   else o for o in others})


def guard_clock_source(node, probe_topic: str = 'speed', host_lock: bool = False) -> None:
    """Start-up guard of the simulator: refuse ``use_sim_time`` and a second simulator.

    * ``use_sim_time:=true`` would make the simulator's timers wait for a ``/clock`` that only
      it publishes (a silent stall): refused at start (:class:`StartupError`, exit 2) and at
      run time (the parameter change is rejected with the reason).
    * ``host_lock`` (the executable's node): the namespace's lock file on this host
      (:func:`~rod_rotor_sim.nodes.isolation.claim_simulator_namespace`) held by another
      process: refused at once.  The node keeps the lock in ``namespace_lock`` (None: not
      taken); whoever destroys the node closes it.
    * Another publisher of ``<namespace>/<probe_topic>`` (a simulator already running in this
      namespace): refused at start, after up to :data:`CLASH_WAIT_S` of discovery, or at a
      later check within :data:`CLASH_YOUNG_S` of the start if no check of this node has yet
      been free of the other (discovery is slower on a loaded machine: the newcomer refuses,
      exit 2).  Call it before the node creates its own publishers, so that a newcomer that
      refuses is never seen by the older node.  A clash seen otherwise (two simulators
      started at once) is logged as an ERROR every
      :data:`CLASH_CHECK_PERIOD_S` naming the other node.
    """
    from rcl_interfaces.msg import SetParametersResult

    reason = ('the simulator is the clock source: it publishes /clock from its own simulation '
              'time and paces itself on the wall clock, so use_sim_time:=true would stall it '
              'waiting for itself; set use_sim_time only on the other nodes')
    if node.get_parameter('use_sim_time').value:
        raise StartupError(f'use_sim_time:=true refused: {reason}')

    def refuse_sim_time(params):
        for p in params:
            if p.name == 'use_sim_time' and p.value:
                node.get_logger().warning(f'rejected use_sim_time:=true: {reason}')
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)
    node.add_on_set_parameters_callback(refuse_sim_time)

    topic = node.resolve_topic_name(probe_topic)
    # this host first: a lock file decides at once, whatever discovery's latency on a loaded
    # machine (a newcomer that had not seen the older node within CLASH_WAIT_S and its first
    # check ran on; 3 of 8 runs of the test beside another in a slow minute, 2026-12-21)
    lock, holder = (claim_simulator_namespace(node.context.get_domain_id(),
                                              node.get_namespace())
                    if host_lock else (None, None))
    if holder is not None:
        who = f'process {holder}' if holder > 0 else 'another process'   # pid not written yet
        raise StartupError(
            f'another simulator already runs in namespace {node.get_namespace()} '
            f'({node.get_fully_qualified_name()}, {who} on this host); start this '
            'one in its own namespace, e.g. --ros-args -r __ns:=/rig2')
    node.namespace_lock = lock          # held until the node is destroyed (None: not taken)
    deadline = time.monotonic() + CLASH_WAIT_S
    while True:
        others = _clash(node, topic)
        if others:
            raise StartupError(
                f'another simulator already runs in namespace {node.get_namespace()} '
                f'({", ".join(_named_clash(node, topic, others))} publishes {topic}); start '
                'this one in its '
                'own namespace, e.g. --ros-args -r __ns:=/rig2')
        if time.monotonic() >= deadline:
            break
        time.sleep(0.05)

    reported = set()
    born = time.monotonic()
    alone = [False]         # a later check has seen no other publisher since this node's start

    def check():
        others = set(_clash(node, topic))
        if not others:
            alone[0] = True
        elif not alone[0] and time.monotonic() - born < CLASH_YOUNG_S:
            # discovery was slower than CLASH_WAIT_S (a loaded machine): this node saw the
            # other one from its first check on, so it is the newcomer and the one that
            # refuses.  The older node had a check without it and keeps running (a
            # newcomer's endpoint can linger in its graph for seconds after that left).
            raise StartupError(
                f'another simulator already runs in namespace {node.get_namespace()} '
                f'({", ".join(_named_clash(node, topic, sorted(others)))} publishes {topic}); '
                'start this one in its '
                'own namespace, e.g. --ros-args -r __ns:=/rig2')
        if others and others != reported:
            node.get_logger().error(
                f'CLASH: {len(others)} other publisher(s) of {topic} in this namespace '
                f'({", ".join(sorted(others))}): subscribers see two interleaved streams; '
                'stop one of them or move it with -r __ns:=/other')
        reported.clear()
        reported.update(others)
    node.create_timer(CLASH_CHECK_PERIOD_S, check,
                      clock=rclpy.clock.Clock(clock_type=rclpy.clock.ClockType.STEADY_TIME))
