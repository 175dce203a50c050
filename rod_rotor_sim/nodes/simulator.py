"""The live virtual test rig: ``rotor_simulator`` (executable ``simulator``).

A thin adapter over :class:`rod_rotor_sim.nodes.sim_core.SimulatorCore` (the rotor core with its
self-healing, the publish grid, probes, keyphasor and waveform blocks, no ROS): a wall-clock
timer integrates up to the pacing target and publishes what the core derived, stamped with
simulation time.  The offline scenario back-end runs the same core in simulation time only.
Topics, parameters and diagnostics: docs/NODES.md.

Divergence policy (self-healing, in the core): a :class:`SimulationDiverged` (whose own step
control already sub-steps where a model is discontinuous) is first retried from the last good
state with 2x and then 4x the steps per revolution (WARN on ``/diagnostics``; the finer step is
kept for ``RETRY_HOLD_S`` of simulation time).  Only if that fails too does the integration
pause (no new samples, ``/clock`` stops) with an ERROR on ``/diagnostics`` every period; the
parameter services stay up.  ``~/reset`` (``std_srvs/srv/Trigger``) resumes from the last good
state with the current parameters if a trial revolution from it runs, otherwise from the static
equilibrium at the current speed, and its answer says which; stamps and the shaft angle stay
continuous across retries and resets.  Model-validity warnings of the core (journal far past
the wall, disk deflection beyond a fraction of the span) are a WARN ``<node>: validity``.
"""
from __future__ import annotations

import rod_rotor_sim._threads  # noqa: F401,I100  one native thread, before numpy is imported

import functools
import math
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, PointCloud2, TimeReference
from std_srvs.srv import Trigger

from rod_rotor_sim.nodes import ros_params as RP
from rod_rotor_sim.nodes import simulator_messages as M
from rod_rotor_sim.nodes.common import DEFAULT_NAMESPACE, guard_clock_source, run_node
from rod_rotor_sim.nodes.sim_core import (BEARINGS, DISPLACEMENT, OK, SWING, WARN,
                                          WAVEFORM_FIELDS, SimulatorCore)
from rod_rotor_sim.nodes.timing import Pacer
from rod_rotor_sim.params import load_config

NODE_NAME = 'rotor_simulator'
# wall period of the integration tick (run_until_shutdown's loop; a timer of whoever else spins
# the node): every tick has a fixed cost (~1.3 M instructions: the advance's and the
# resamplers' Python and numpy calls, the encoding), so the period sets much of the CPU share
# at 1x, and the latency: 20 ms took 0.74x the instructions per simulated second of 10 ms for
# a sample ~6 ms later on arrival (p50 12.5 vs 6.2 ms; docs/NODES.md)
TICK_S = 0.020
MAX_TICK_COMPUTE_S = 0.02      # at most this much computation (integration + publishing, CPU
#                                time of the tick's thread) per tick, so that services and
#                                parameter changes stay live; CPU, not wall, time: on a loaded
#                                machine a wall bound shrank the blocks and so raised the
#                                per-tick overhead per step
MAX_TICK_REVS = 64             # and at most this many revolutions per tick (bounds the block)
# how the node runs and publishes (benchmarks/bench_nodes.py switches them off for its same-run
# baseline of the former behaviour)
TICK_THREAD = True             # run_node: the tick in its own loop, the executor in a thread
RAW_DERIVED = True             # speed, keyphasor, waveform, /clock as pre-serialised CDR
MATCH_CHECK_S = 0.05           # the data topics' subscriber counts are read this often (wall)
# Fast DDS: period of a reliable data writer's heartbeat (its default is 3 s).  A reader
# acknowledges what a heartbeat announces, and only then does a volatile writer drop the
# acknowledged samples: with 3 s the writer's history stayed full at KEEP_LAST 2000, and
# removing each acknowledged sample searched it (27 k instructions per 1 kHz message and reader
# in Fast DDS's receive thread; 3 k with 20 ms).  The history, depth and reliability are the
# same: a stalled reader is repaired from up to 2000 unacknowledged samples as before.
WRITER_HEARTBEAT_S = 0.020
EXECUTOR_STOP_S = 10.0         # at a stop, how long the executor's thread may take to leave
__all__ = ['BEARINGS', 'DISPLACEMENT', 'SWING', 'WAVEFORM_FIELDS', 'SimulatorNode', 'main']


def _locked(method):
    """Run ``method`` under the node's lock (the executor thread's callbacks against the tick
    loop of :meth:`SimulatorNode.run_until_shutdown`).
    """
    @functools.wraps(method)
    def run(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)
    return run


class SimulatorNode(Node):
    """ROS adapter of :class:`SimulatorCore`: parameters, pacing, publishing, services."""

    # the executable (main) claims its namespace on this host with a lock file; a node built
    # inside another process (tests, tools) relies on the discovery check alone
    HOST_LOCK = False

    def __init__(self, **kwargs):
        kwargs.setdefault('namespace', DEFAULT_NAMESPACE)
        super().__init__(NODE_NAME, **kwargs)
        self.specs = RP.simulator_specs()
        cfg_spec = RP.SIMULATOR_SCHEMA['config_file']
        cfg_name = self.declare_parameter('config_file', cfg_spec.default,
                                          RP.descriptor(cfg_spec)).value
        config = load_config(cfg_name)                 # ConfigError -> main() exits with 2
        values = RP.declare_all(self, self.specs, defaults=config.values)
        # before any publisher: a second simulator that refuses is never seen by the first
        # use_sim_time refused, one simulator per namespace
        guard_clock_source(self, host_lock=self.HOST_LOCK)
        self.core = SimulatorCore(values, log=self._log)
        self._last_event_diag = 0.0

        # a subscriber stalled for up to ~2 s (loaded machine) still gets every sample
        qos = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)

        def pub(ty, topic, q):
            # no QoS-event handlers on the data publishers: each is a wait-set entry the
            # executor rebuilds every tick (28 of ~40); /diagnostics keeps the default ones
            return self.create_publisher(
                ty, topic, q, event_callbacks=PublisherEventCallbacks(
                    use_default_callbacks=False))
        self.pub_disp = {s: pub(Vector3Stamped, f'{s}/displacement', qos)
                         for s, _, _ in DISPLACEMENT}
        self.pub_swing = {s: pub(Vector3Stamped, f'{s}/swing', qos) for s, _, _ in SWING}
        self.pub_probe = {s: pub(Vector3Stamped, f'{s}/probes', qos) for s, _, _ in BEARINGS}
        # the per-revolution topics too: a sample lost on a loaded machine is repaired (NACK)
        # only while the writer still holds it, and 50 blocks are 0.3 s at 10000 rpm
        self.pub_speed = pub(JointState, 'speed', qos)
        self.pub_key = pub(TimeReference, 'keyphasor', qos)
        self.pub_wave = pub(PointCloud2, 'waveform', qos)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 50)
        self.pub_clock = (pub(Clock, '/clock', 10) if self.values['publish_clock'] else None)
        self._sample_pubs = {f'{s}/{kind}': p for kind, group in (
            ('displacement', self.pub_disp), ('swing', self.pub_swing),
            ('probes', self.pub_probe)) for s, p in group.items()}
        if self.core.sim.pedestal:     # support.model = pedestal: the housings' velocities
            self._sample_pubs.update({f'{s}/housing_velocity': pub(
                Vector3Stamped, f'{s}/housing_velocity', qos) for s, _, _ in BEARINGS})
        # speed, keyphasor and waveform are, like the sample topics, only built and published
        # while somebody subscribes (/clock and /diagnostics always); the waveform's samples
        # are then not even computed (SimulatorCore.advance(waveform=False))
        self._derived_pubs = {'speed': self.pub_speed, 'keyphasor': self.pub_key,
                              'waveform': self.pub_wave}
        self._encoders: dict = {}                      # by frame_id, built on first use
        self._wave_cdr = M.WaveformCdr()
        self._matched: dict = {}                       # data topic -> subscribers (cached)
        self._matched_at = -math.inf
        # the tick (its own loop, run_until_shutdown) and the executor's callbacks (parameter
        # changes, reset, diagnostics) share the core: one of them at a time
        self._lock = threading.RLock()
        self._step_cost = 2e-5                         # CPU s per step, learnt as we go

        now = time.monotonic()
        self.pacer = Pacer(self.values['real_time_factor'], now, 0.0)
        self.pace = self.pacer.update(now, 0.0)
        self._warm = False            # first advance compiles the kernels (seconds): not a lag
        # wait_for_subscribers: simulation time holds at 0 until the subscribers are matched
        self._waiting = int(self.values['wait_for_subscribers']) > 0
        self._wait_started = now
        self._matched_since: float | None = None
        self._slips_reported = 0

        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.timer = self.create_timer(TICK_S, self._tick)
        self.diag_timer = self.create_timer(self.values['diagnostics_period_s'],
                                            self._publish_diagnostics)
        self.get_logger().info(
            f'{self.get_fully_qualified_name()}: {cfg_name}, {self.values["speed_rpm"]:g} rpm, '
            f'{self.params["bearing.model"]} bearings, '
            f'{self.values["integration.steps_per_rev"]} steps/rev, publishing at '
            f'{self.values["publish_rate_hz"]:g} Hz, real-time factor '
            f'{self.values["real_time_factor"]:g}')

    def destroy_node(self):
        lock = getattr(self, 'namespace_lock', None)
        if lock is not None:                  # the namespace is free for the next simulator
            lock.close()
            self.namespace_lock = None
        return super().destroy_node()

    # what the core holds, under the names the node has always had
    values = property(lambda self: self.core.values)
    params = property(lambda self: self.core.params)
    probes = property(lambda self: self.core.probes)
    sim = property(lambda self: self.core.sim)
    sim_time = property(lambda self: self.core.sim_time)
    published = property(lambda self: self.core.published)

    @property
    def paused_reason(self) -> str:
        return self.core.paused_reason

    @paused_reason.setter
    def paused_reason(self, why: str) -> None:
        self.core.paused_reason = why

    def _log(self, level: str, text: str) -> None:
        # one call site per severity: rclpy's logger refuses two at the same line
        if level == 'error':
            self.get_logger().error(text)
        elif level == 'warning':
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)

    # ------------------------------------------------------------------ pacing
    def _tick(self) -> None:
        core = self.core
        if core.paused_reason:
            return
        now = time.monotonic()
        if self._waiting and not self._subscribers_ready(now):
            return
        max_steps = int(min(max(MAX_TICK_COMPUTE_S / self._step_cost, 8),
                            MAX_TICK_REVS * core.sim.steps_per_rev)) if self._warm else 1
        target = self.pacer.target(now)
        n = max_steps if math.isinf(target) else min(max_steps, core.steps_until(target))
        if n > 0:
            t0 = time.thread_time()
            was_paused = bool(core.paused_reason)
            self._read_matched(now)
            out = core.advance(n, waveform=self._wanted_derived('waveform'))
            if out is None:
                if core.paused_reason and not was_paused:
                    self._publish_diagnostics()
                return
            self._publish(out)
            if not self._warm:
                self._warm = True
                self.pacer.set_rtf(self.pacer.rtf, time.monotonic(), core.sim_time)
            else:
                # cost per step incl. its share of the publishing (most of it at 1 kHz probes)
                self._step_cost = (0.8 * self._step_cost
                                   + 0.2 * (time.thread_time() - t0) / n)
        self.pace = self.pacer.update(time.monotonic(), core.sim_time)

    def run_until_shutdown(self) -> None:
        """:func:`~rod_rotor_sim.nodes.common.run_node`'s loop: the tick in this thread every
        ``TICK_S`` (a plain sleep), the executor -- parameter services, ``reset``, the
        diagnostics and start-up timers -- in a second thread that sleeps in ``rcl_wait``
        until one of them is due.  rclpy's executor rebuilds its whole wait set in Python on
        every wake-up (~0.3 ms here); as a 100 Hz timer the tick paid that a hundred times a
        second.  Returns when the context shuts down (SIGINT/SIGTERM); an exception of a
        callback (e.g. the start-up guard's :class:`StartupError`) is raised here.
        """
        import rclpy
        from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
        if not TICK_THREAD:
            rclpy.spin(self)
            return
        self.destroy_timer(self.timer)        # an executor spinning the node ticks it itself
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        stop = threading.Event()
        failed: list[BaseException] = []

        def serve():
            try:
                executor.spin()
            except ExternalShutdownException:
                pass
            except BaseException as exc:      # noqa: B902  handed to the tick loop
                failed.append(exc)
            finally:
                stop.set()
        thread = threading.Thread(target=serve, name='rotor_simulator executor', daemon=True)
        thread.start()
        restore = _stop_on_signals(stop)
        try:
            due = time.monotonic()
            while self.context.ok() and not stop.is_set():
                due += TICK_S
                delay = due - time.monotonic()
                if delay > 0.0:
                    stop.wait(delay)
                else:                         # late: the next tick now, no catch-up burst
                    due = time.monotonic()
                with self._lock:
                    if self.context.ok():
                        self._tick()
        finally:
            restore()
            # the executor's thread out of its callbacks before run_node destroys the node
            # (a loaded machine can hold it in one for a while)
            executor.shutdown(timeout_sec=EXECUTOR_STOP_S)
            thread.join(timeout=EXECUTOR_STOP_S)
        if failed:
            raise failed[0]

    def _data_publishers(self):
        return (list(self.pub_disp.values()) + list(self.pub_swing.values())
                + list(self.pub_probe.values()) + [self.pub_speed, self.pub_key, self.pub_wave])

    def _subscribers_ready(self, now: float) -> bool:
        """``wait_for_subscribers``: True (and simulation time starts now) once every data
        topic has that many matched subscribers plus ``start_delay``, or at ``wait_timeout``.
        """
        want = int(self.values['wait_for_subscribers'])
        short = [p.topic_name for p in self._data_publishers()
                 if p.get_subscription_count() < want]
        if short:
            self._matched_since = None
            if now - self._wait_started < self.values['wait_timeout']:
                return False
            self.get_logger().warning(
                f'started after wait_timeout = {self.values["wait_timeout"]:g} s with fewer '
                f'than {want} matched subscribers on {", ".join(short)}')
        else:
            if self._matched_since is None:
                self._matched_since = now
            if now - self._matched_since < self.values['start_delay']:
                return False
            self.get_logger().info(f'{want} subscriber(s) matched on every data topic: '
                                   'simulation time starts')
        self._waiting = False
        self.pacer.set_rtf(self.pacer.rtf, now, self.sim_time)
        self.pace = self.pacer.update(now, self.sim_time)
        return True

    @_locked
    def _on_reset(self, request, response):
        response.success, response.message = self.core.reset()
        if response.success:
            self.pacer.set_rtf(self.values['real_time_factor'], time.monotonic(),
                               self.sim_time)
            self.get_logger().info(response.message)
        return response

    # ------------------------------------------------------------------ publishing
    def _publish(self, out) -> None:
        """Publish one core output: grid samples, keyphasors, waveform blocks, clock.

        Pre-serialised CDR (``Publisher.publish(bytes)``, the bytes of the typed builders:
        test/test_cdr.py); a publish replaced on the instance (tests, tools) gets the typed
        messages of :mod:`~rod_rotor_sim.nodes.simulator_messages` as before.
        """
        if len(out.t_grid):
            self._publish_samples(out)
        raw = RAW_DERIVED
        pub = self.pub_key
        if out.keyphasors and self._wanted_derived('keyphasor'):
            for t_key, rev in out.keyphasors:
                pub.publish(M.keyphasor_cdr(t_key, rev) if raw and _native(pub)
                            else M.keyphasor_msg(t_key, rev))
        pub = self.pub_wave
        if out.waveform and self._wanted_derived('waveform'):
            for rows in out.waveform:
                pub.publish(self._wave_cdr(rows) if raw and _native(pub)
                            else M.waveform_msg(rows))
        pub = self.pub_clock
        if pub is not None:
            pub.publish(M.clock_cdr(out.t_end) if raw and _native(pub)
                        else M.clock_msg(out.t_end))
        if out.new_events:
            now = time.monotonic()
            if now - self._last_event_diag > 0.1:      # rate-limit event bursts to 10 Hz
                self._last_event_diag = now
                self._publish_diagnostics(only_contact=True)

    def _read_matched(self, now: float) -> None:
        """The data topics' subscriber counts, read again when ``MATCH_CHECK_S`` old."""
        if now - self._matched_at >= MATCH_CHECK_S:
            self._matched_at = now
            self._matched = {t: p.get_subscription_count() for t, p in (
                *self._sample_pubs.items(), *self._derived_pubs.items())}

    def _wanted_derived(self, topic: str) -> bool:
        """``speed``, ``keyphasor``, ``waveform``: published while subscribed (a publish
        replaced on the instance, tests and tools, always).
        """
        return bool(self._matched.get(topic)) or not _native(self._derived_pubs[topic])

    def _publish_samples(self, out) -> None:
        """The 1 kHz sample topics (one ``Vector3Stamped`` per sample and topic, topic after
        topic) and the ``speed`` samples of one core output.
        """
        calls = {}

        def wanted(topic):
            """A topic nobody subscribes to is neither encoded nor published (the usual ROS
            practice for costly topics; a subscriber that matches later gets the blocks from
            at most MATCH_CHECK_S later on, as a volatile topic would give it anyway).  The
            rcl publisher's publish_raw is called with its handle held once for the block:
            what Publisher.publish(bytes) calls after its per-call type checks and context
            entry (~1/3 of its cost); a publish replaced on the instance (tests, tools) is
            honoured.
            """
            publisher = self._sample_pubs.get(topic)
            if publisher is None:             # not one of this node's (housings: pedestals)
                return False
            if not _native(publisher):
                calls[topic] = (None, publisher.publish)
            elif not self._matched.get(topic):
                return False
            else:
                calls[topic] = (publisher.handle, publisher.handle.publish_raw)
            return True
        zero = {s: self.probes[s].zero_voltage for s, _, _ in BEARINGS}
        for topic, msgs in M.grid_streams(out, self._encoders, wanted, zero):
            handle, publish = calls[topic]
            if handle is None:
                for m in msgs:
                    publish(m)
            else:
                with handle:
                    for m in msgs:
                        publish(m)
        pub = self.pub_speed
        if len(out.speed_rows) and self._wanted_derived('speed'):
            if RAW_DERIVED and _native(pub):
                for _, m in M.speed_samples_cdr(out):
                    pub.publish(m)
            else:
                for _, m in M.speed_samples(out):
                    pub.publish(m)

    # ------------------------------------------------------------------ diagnostics
    @_locked
    def _publish_diagnostics(self, only_contact: bool = False) -> None:
        core = self.core
        statuses = [core.contact_status(), core.validity_status()]
        if not only_contact:
            p = self.pace
            if core.paused_reason:
                level, msg = WARN, 'integration paused (diverged)'
            elif self._waiting:
                level = OK
                msg = (f'waiting for {int(self.values["wait_for_subscribers"])} matched '
                       'subscriber(s) on every data topic (wait_for_subscribers)')
            elif p.behind or p.slips > self._slips_reported:
                level = WARN
                msg = (f'cannot keep up: achieved real-time factor {p.achieved:.3g} of '
                       f'{p.requested:g} requested')
            else:
                level, msg = OK, 'keeping up'
            statuses += [core.pacing_status(level, msg, p, self._step_cost),
                         core.integration_status()]
            self._slips_reported = self.pace.slips
        self.pub_diag.publish(M.diagnostic_array(core.sim_time, statuses,
                                                 self.get_fully_qualified_name()))

    # ------------------------------------------------------------------ parameters
    @_locked
    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        coerced, reason = RP.validate_changes(self.specs, self.values, changes)
        if reason:
            self.get_logger().warning(f'rejected parameter change: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    @_locked
    def _apply_parameters(self, params) -> None:
        changes = {p.name: self.specs[p.name].validate(p.value)
                   for p in params if p.name in self.specs}
        self.core.apply(changes)
        if 'real_time_factor' in changes:
            self.pacer.set_rtf(self.values['real_time_factor'], time.monotonic(), self.sim_time)
        self.get_logger().info('parameters changed: ' + ', '.join(
            f'{k} = {v}' for k, v in changes.items()))


def _stop_on_signals(stop: threading.Event):
    """SIGINT and SIGTERM set ``stop`` while the tick loop runs (main thread only); returns
    the function that puts the former handlers back.

    rclpy's own handler chains to Python's, which raises KeyboardInterrupt wherever the main
    thread is: inside ``Event.wait`` it broke the condition's lock (``RuntimeError: release
    unlocked lock``, a traceback and exit code 1 in 1 of 15 SIGINTs on a loaded machine).  A
    handler that only sets the event lets the loop finish its tick and leave; run_node then
    destroys the node and shuts rclpy down as after any other stop.
    """
    import signal
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    former = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        former[sig] = signal.signal(sig, lambda signum, frame: stop.set())

    def restore():
        for sig, handler in former.items():
            signal.signal(sig, handler)
    return restore


def _native(publisher) -> bool:
    """False if ``publish`` was replaced on the instance (tests, tools: typed messages)."""
    return 'publish' not in vars(publisher)


def use_writer_profile() -> str | None:
    """Have Fast DDS give this process's data writers the :data:`WRITER_HEARTBEAT_S`
    heartbeat (a default writer profile, ``FASTRTPS_DEFAULT_PROFILES_FILE``, written to a
    directory of this user's): before the process's first participant, so from ``main``.  A
    profiles file the user names is left alone.  Returns the file used (None: the user's,
    or no writable directory).
    """
    import os
    from rod_rotor_sim.nodes.isolation import user_runtime_dir
    if os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE') or os.environ.get(
            'FASTDDS_DEFAULT_PROFILES_FILE'):
        return None
    ns = round(WRITER_HEARTBEAT_S * 1e9)
    xml = ('<?xml version="1.0" encoding="UTF-8" ?>\n'
           '<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">\n'
           '  <data_writer profile_name="rod_rotor_sim_writer" is_default_profile="true">\n'
           f'    <times><heartbeatPeriod><sec>{ns // 10**9}</sec>'
           f'<nanosec>{ns % 10**9}</nanosec></heartbeatPeriod></times>\n'
           '  </data_writer>\n</profiles>\n')
    base = user_runtime_dir()
    if base is None:                  # no writable temporary directory: Fast DDS's defaults
        return None
    path = base / 'fastdds_simulator_writers.xml'
    try:
        if not path.is_file() or path.read_text() != xml:
            part = path.with_name(f'{path.name}.{os.getpid()}')
            part.write_text(xml)
            os.replace(part, path)                  # whole, whoever else starts now
    except OSError:
        return None
    os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(path)
    return str(path)


def use_async_publishing() -> bool:
    """Have rmw_fastrtps send this process's samples from Fast DDS's own thread
    (``RMW_FASTRTPS_PUBLICATION_MODE=ASYNCHRONOUS``; its default since Humble is synchronous:
    the publishing thread does the sending too): before the process's first participant, so
    from ``main``; a mode the user sets is left alone.  Then the tick's thread only hands the
    samples over, and the sending runs on the second core: the achievable real-time factor
    with one subscriber of a 1 kHz topic went from 33-37x to 45-58x, at the same CPU share
    and latency at 1x (docs/NODES.md).  History, depth and reliability are unchanged.
    Returns True if this call set it.
    """
    import os
    if os.environ.get('RMW_FASTRTPS_PUBLICATION_MODE'):
        return False
    os.environ['RMW_FASTRTPS_PUBLICATION_MODE'] = 'ASYNCHRONOUS'
    return True


def main(args=None) -> int:
    """Entry point of ``simulator`` / ``ros2 run rod_rotor_sim simulator`` (argv incl. name)."""
    use_writer_profile()
    use_async_publishing()
    SimulatorNode.HOST_LOCK = True
    return run_node(SimulatorNode, args)


if __name__ == '__main__':
    sys.exit(main())
