"""The live virtual test rig: ``rotor_simulator`` (executable ``simulator``).

A thin adapter over :class:`rod_rotor_sim.rotor.Simulation`: a wall-clock timer integrates up to
the pacing target, resamples the integration samples onto the publish grid and publishes them
stamped with simulation time.  Topics, parameters and diagnostics: docs/NODES.md.

Divergence policy (self-healing): a :class:`SimulationDiverged` from the core (whose own step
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

import array
import contextlib
import math
import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, PointCloud2, PointField, TimeReference
from std_srvs.srv import Trigger

from rod_rotor_sim.nodes import ros_params as RP
from rod_rotor_sim.nodes.common import (DEFAULT_NAMESPACE, guard_clock_source, kv, run_node,
                                        to_stamp)
from rod_rotor_sim.nodes.fast_publish import Vector3StampedEncoder, split_stamps
from rod_rotor_sim.nodes.probes import ProbePair
from rod_rotor_sim.nodes.timing import (KeyphasorDetector, Pacer, Resampler,
                                        WaveformResampler)
from rod_rotor_sim.params import SCHEMA, ConfigError, RotorParams, load_config
from rod_rotor_sim.params.vocabulary import (BEARING_STATIONS, DISPLACEMENT_STATIONS, DOF_NAMES,
                                             STATION_OF_BEARING, SWING_STATIONS)

NODE_NAME = 'rotor_simulator'
# wall period of the integration timer: rclpy's executor rebuilds its wait set every tick
# (~1 ms of Python), so the tick, not the publishing, sets the CPU share at 1x (docs/NODES.md)
TICK_S = 0.010
WAVEFORM_SAMPLES_PER_REV = 256  # waveform samples per revolution, whatever the step
MAX_TICK_COMPUTE_S = 0.02      # at most this much wall time (integration + publishing) per tick,
#                                so that services and parameter changes stay live
MAX_TICK_REVS = 64             # and at most this many revolutions per tick (bounds the block)
SPEED_RATE_HZ = 50.0           # rate of the `speed` topic (simulation time)
RETRY_FACTORS = (2, 4)         # steps-per-revolution multipliers tried after a divergence
RETRY_HOLD_S = 2.0             # simulation seconds a finer retry step is kept before going back
RESET_TRIAL_REVS = 1.0         # revolutions a reset state must survive (else: static equilibrium)
# station -> (topic, column of x in q, column of y)
DISPLACEMENT = [(s, ix, iy) for s, (ix, iy) in DISPLACEMENT_STATIONS.items()]
SWING = [(s, ix, iy) for s, (ix, iy) in SWING_STATIONS.items()]
BEARINGS = [(s, ix, iy) for s, (ix, iy) in BEARING_STATIONS.items()]
WAVEFORM_FIELDS = ['t', 'angle', 'speed_rpm'] + list(DOF_NAMES) + ['contact']


def waveform_fields() -> list[PointField]:
    return [PointField(name=n, offset=8 * i, datatype=PointField.FLOAT64, count=1)
            for i, n in enumerate(WAVEFORM_FIELDS)]


class SimulatorNode(Node):
    """ROS adapter of the rotor core.  All physics is in ``Simulation``."""

    def __init__(self, **kwargs):
        kwargs.setdefault('namespace', DEFAULT_NAMESPACE)
        super().__init__(NODE_NAME, **kwargs)
        from rod_rotor_sim.rotor import Simulation, SimulationDiverged
        self._Simulation, self._Diverged = Simulation, SimulationDiverged

        self.specs = RP.simulator_specs()
        cfg_spec = RP.SIMULATOR_SCHEMA['config_file']
        cfg_name = self.declare_parameter('config_file', cfg_spec.default,
                                          RP.descriptor(cfg_spec)).value
        config = load_config(cfg_name)                 # ConfigError -> main() exits with 2
        self.values = RP.declare_all(self, self.specs, defaults=config.values)
        self.params = RotorParams.from_mapping({k: self.values[k] for k in SCHEMA})
        try:                       # start at the gravity equilibrium: no drop transient
            self.sim = self._make_sim('static')
        except RuntimeError:
            self.sim = self._make_sim(None)
        self._t_offset = 0.0          # simulation time of the core's t = 0 (moves on reset)
        self._a_offset = 0.0          # shaft angle of the core's angle = 0
        self._last_good = (self.sim.state_T[:2], 0.0, 0.0)
        self.paused_reason = ''
        self._spr_factor = 1           # > 1 while a retry's finer step is held
        self._fine_until = 0.0         # simulation time [s] until which it is held
        self._retries = 0              # successful automatic retries
        self._last_recovery = ''       # what the last retry / reset did
        self._validity: list[str] = []     # model-validity warnings of the last block
        self._validity_warned: set = set()
        self._last_validity_diag = 0.0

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
        # reusable messages: fields are overwritten before every publish
        self._msg_disp = {s: Vector3Stamped() for s in self.pub_disp}
        self._msg_swing = {s: Vector3Stamped() for s in self.pub_swing}
        self._msg_probe = {s: Vector3Stamped() for s in self.pub_probe}
        for group in (self._msg_disp, self._msg_swing):
            for s, m in group.items():
                m.header.frame_id = s
        for s, m in self._msg_probe.items():
            m.header.frame_id = f'{s}/probes'
        self.probes = {s: ProbePair.from_params(self.values, seed_offset=i)
                       for i, (s, _, _) in enumerate(BEARINGS)}

        self.resampler = Resampler(self.values['publish_rate_hz'], 0.0)
        self.keyphasor = KeyphasorDetector(math.radians(self.values['keyphasor.mark_deg']))
        self._speed_every = max(1, round(self.values['publish_rate_hz'] / SPEED_RATE_HZ))
        self._grid_count = 0
        spr = self.values['integration.steps_per_rev']
        self.block_samples = self.values['waveform.block_samples'] or WAVEFORM_SAMPLES_PER_REV
        self.wave = WaveformResampler(WAVEFORM_SAMPLES_PER_REV, self.sim.steps_per_rev)
        self._wave_rows: list[np.ndarray] = []
        self._wave_n = 0
        self._in_contact = False
        self._contact_events = 0
        self._last_contact: dict | None = None
        self._pending_contact: list = []
        self._last_contact_diag = 0.0
        self._step_cost = 2e-5                         # wall s per step, learnt as we go

        now = time.monotonic()
        self.pacer = Pacer(self.values['real_time_factor'], now, 0.0)
        self.pace = self.pacer.update(now, 0.0)
        self._warm = False            # first advance compiles the kernels (seconds): not a lag
        # wait_for_subscribers: simulation time holds at 0 until the subscribers are matched
        self._waiting = int(self.values['wait_for_subscribers']) > 0
        self._wait_started = now
        self._matched_since: float | None = None
        self._slips_reported = 0
        self.published = 0

        guard_clock_source(self)      # use_sim_time refused, one simulator per namespace
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.timer = self.create_timer(TICK_S, self._tick)
        self.diag_timer = self.create_timer(self.values['diagnostics_period_s'],
                                            self._publish_diagnostics)
        self.get_logger().info(
            f'{self.get_fully_qualified_name()}: {cfg_name}, {self.values["speed_rpm"]:g} rpm, '
            f'{self.params["bearing.model"]} bearings, {spr} steps/rev, publishing at '
            f'{self.values["publish_rate_hz"]:g} Hz, real-time factor '
            f'{self.values["real_time_factor"]:g}')

    # ------------------------------------------------------------------ core
    def _make_sim(self, initial_state, spr_factor: int = 1):
        return self._Simulation(self.params,
                                steps_per_rev=self.values['integration.steps_per_rev']
                                * spr_factor, initial_state=initial_state)

    def _sim_from(self, state_T, t_abs: float, a_abs: float, spr_factor: int = 1):
        """A new core at the current parameters, started from ``state_T`` = (q, dq/dT) at
        absolute time ``t_abs`` and angle ``a_abs``: returns (sim, t_offset, a_offset).
        """
        sim = self._make_sim(None, spr_factor)
        sim.set_state_T(*state_T)
        return sim, t_abs - sim.time, a_abs - sim.angle

    def _adopt(self, sim, t_off: float, a_off: float, spr_factor: int) -> None:
        self.sim, self._t_offset, self._a_offset = sim, t_off, a_off
        self._spr_factor = spr_factor
        self.wave.set_steps_per_rev(sim.steps_per_rev)

    @property
    def sim_time(self) -> float:
        """Simulation time [s] reached (continuous across resets)."""
        return self._t_offset + self.sim.time

    def _tick(self) -> None:
        if self.paused_reason:
            return
        now = time.monotonic()
        if self._waiting and not self._subscribers_ready(now):
            return
        max_steps = int(min(max(MAX_TICK_COMPUTE_S / self._step_cost, 8),
                            MAX_TICK_REVS * self.sim.steps_per_rev)) if self._warm else 1
        target = self.pacer.target(now)
        if math.isinf(target):
            n = max_steps
        else:
            dt = self.sim.dt
            if not dt > 0.0:           # shaft at rest: the core cannot step by revolutions
                return
            n = min(max_steps, math.ceil((target - self.sim_time) / dt - 1e-9))
        if n > 0:
            if self._spr_factor > 1 and self.sim_time >= self._fine_until:
                self._coarsen()
            good = (self.sim.state_T[:2], self.sim_time, self._a_offset + self.sim.angle)
            t0 = time.perf_counter()
            try:
                block = self.sim.advance(n)
            except self._Diverged as exc:
                block = self._retry(good, n, str(exc))
                if block is None:
                    return
            self._last_good = good
            self._publish_block(block)
            if not self._warm:
                self._warm = True
                self.pacer.set_rtf(self.pacer.rtf, time.monotonic(), self.sim_time)
            else:
                # cost per step incl. its share of the publishing (most of it at 1 kHz probes)
                self._step_cost = (0.8 * self._step_cost
                                   + 0.2 * (time.perf_counter() - t0) / n)
        self.pace = self.pacer.update(time.monotonic(), self.sim_time)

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

    def _retry(self, good, n: int, message: str):
        """Self-healing: integrate the failed span again from the last good state with finer
        steps.  Returns the block, or None after pausing with an ERROR.
        """
        state, t_abs, a_abs = good
        for k in RETRY_FACTORS:
            f = self._spr_factor * k
            try:
                sim, t_off, a_off = self._sim_from(state, t_abs, a_abs, f)
                block = sim.advance(n * k)
            except (self._Diverged, ValueError, ConfigError):
                continue
            self._adopt(sim, t_off, a_off, f)
            self._fine_until = self.sim_time + RETRY_HOLD_S
            self._retries += 1
            self._last_recovery = (f'retried from t = {t_abs:.6f} s with {f}x the steps per '
                                   f'revolution (after: {message})')
            self.get_logger().warning(f'simulation diverged; {self._last_recovery}')
            return block
        self._on_diverged(message, good)
        return None

    def _coarsen(self) -> None:
        """Back to the configured step once a retry's finer step has been held long enough."""
        try:
            sim, t_off, a_off = self._sim_from(self.sim.state_T[:2], self.sim_time,
                                               self._a_offset + self.sim.angle, 1)
        except (ValueError, ConfigError):
            return
        self._adopt(sim, t_off, a_off, 1)

    def _on_diverged(self, message: str, good) -> None:
        self._last_good = good
        self.paused_reason = message
        self.get_logger().error(f'simulation diverged, integration paused: {message} '
                                f'(fix the parameters, then call {self.get_name()}/reset)')
        self._publish_diagnostics()

    def _on_reset(self, request, response):
        """Resume: from the last good state with the current parameters if a trial revolution
        from it runs; else from the static equilibrium at the current speed (else centred).
        """
        if self.paused_reason:
            state, t_abs, a_abs = self._last_good
        else:
            state, t_abs, a_abs = (self.sim.state_T[:2], self.sim_time,
                                   self._a_offset + self.sim.angle)
        how = None
        why = ''
        try:
            sim, t_off, a_off = self._sim_from(state, t_abs, a_abs)
            trial, _, _ = self._sim_from(state, t_abs, a_abs)
            trial.advance(max(1, int(RESET_TRIAL_REVS * trial.steps_per_rev)))
            how = f'from the last good state at t = {t_abs:.6f} s with the current parameters'
        except (ConfigError, ValueError, self._Diverged) as exc:
            why = f'; the last good state does not run with them ({exc})'
        if how is None:
            try:
                try:
                    sim = self._make_sim('static')
                    how = (f'from the static equilibrium at {self.values["speed_rpm"]:g} rpm'
                           + why)
                except RuntimeError:
                    sim = self._make_sim(None)
                    how = ('from the centred journals at rest (no static equilibrium at '
                           f'{self.values["speed_rpm"]:g} rpm)' + why)
                t_off, a_off = t_abs - sim.time, a_abs - sim.angle
            except (ConfigError, ValueError) as exc:
                response.success, response.message = False, f'reset failed: {exc}'
                return response
        self._adopt(sim, t_off, a_off, 1)
        was = self.paused_reason
        self.paused_reason = ''
        self._last_recovery = 'reset ' + how
        self.pacer.set_rtf(self.values['real_time_factor'], time.monotonic(), self.sim_time)
        response.success = True
        response.message = ('restarted ' + how + (f' (was: {was})' if was else ''))
        self.get_logger().info(response.message)
        return response

    # ------------------------------------------------------------------ publishing
    def _publish_block(self, block) -> None:
        t = np.asarray(block.t, dtype=float) + self._t_offset
        angle = np.asarray(block.angle, dtype=float) + self._a_offset
        q = np.asarray(block.q, dtype=float)
        rpm = np.asarray(block.speed_rpm, dtype=float)
        self._in_contact = bool(block.contact[-1]) if len(block.t) else self._in_contact
        if block.events:
            self._note_contact(block.events)
        self._note_validity(getattr(block, 'warnings', []))

        # per-sample topics on the publish grid
        cols = np.column_stack((q, angle, rpm))
        tg, yg = self.resampler.push(t, cols)
        if len(tg):
            self._publish_samples(tg, yg)

        for t_key, rev in self.keyphasor.push(t, angle):
            msg = TimeReference()
            msg.header.stamp = to_stamp(t_key)
            msg.header.frame_id = 'shaft'
            msg.time_ref = to_stamp(t_key)
            msg.source = str(rev)
            self.pub_key.publish(msg)

        # waveform: WAVEFORM_SAMPLES_PER_REV samples per revolution (cubic from the steps);
        # contact from the interpolated journals, as the core flags its own samples
        tw, yw = self.wave.push(t, np.column_stack((angle, rpm, q)))
        if len(tw):
            c, rub = self.sim.scales.clearance, self.sim.dm.rub_eps
            flags = ((np.hypot(yw[:, 2], yw[:, 3]) > rub * c)
                     | (np.hypot(yw[:, 12], yw[:, 13]) > rub * c)).astype(float)
            self._wave_rows.append(np.column_stack((tw, yw, flags)))
            self._wave_n += len(tw)
        while self._wave_n >= self.block_samples:
            self._publish_waveform()

        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=to_stamp(float(t[-1]))))

    def _publish_samples(self, tg: np.ndarray, yg: np.ndarray) -> None:
        dt = 1.0 / self.values['publish_rate_hz']
        volts = {s: self.probes[s].voltages(yg[:, ix], yg[:, iy], yg[:, 12], dt)
                 for s, ix, iy in BEARINGS}
        # pre-serialised CDR from vectorised encoders (nodes/fast_publish.py): per message only
        # the publish call remains; same topics, types, stamps, values and order as before
        enc = self.__dict__.setdefault('_encoders', {})      # by frame_id, built once

        def encoder(m):
            fid = m.header.frame_id
            if fid not in enc:
                enc[fid] = Vector3StampedEncoder(fid)
            return enc[fid]

        sec, nsec = split_stamps(tg)
        guard = contextlib.ExitStack()

        def raw(publisher):
            """The publish call for this block, or None: a topic nobody subscribes to is
            neither encoded nor published (the usual ROS practice for costly topics; a
            subscriber that matches later gets the next block, as a volatile topic would
            give it anyway).  The rcl publisher's publish_raw is held for the block: what
            Publisher.publish(bytes) calls after its per-call type checks and context entry
            (~1/3 of its cost); a publish replaced on the instance (tests, tools) is honoured.
            """
            if 'publish' in vars(publisher):
                return publisher.publish
            if publisher.get_subscription_count() == 0:
                return None
            h = publisher.handle
            guard.enter_context(h)
            return h.publish_raw
        streams = []
        for group, pubs, layout in ((self._msg_disp, self.pub_disp, DISPLACEMENT),
                                    (self._msg_swing, self.pub_swing, SWING)):
            for s, ix, iy in layout:
                publish = raw(pubs[s])
                if publish is not None:
                    streams.append((publish, encoder(group[s]).encode(sec, nsec, yg[:, ix],
                                                                      yg[:, iy])))
        for s, _, _ in BEARINGS:
            # the voltages are computed above in any case: the probes' noise and glitch
            # sequence does not depend on who listens
            publish = raw(self.pub_probe[s])
            if publish is not None:
                streams.append((publish, encoder(self._msg_probe[s]).encode(
                    sec, nsec, volts[s][0], volts[s][1], self.probes[s].zero_voltage)))
        rows = yg[:, 12:14].tolist()
        sec, nsec = sec.tolist(), nsec.tolist()
        with guard:
            self._publish_loop(len(tg), streams, rows, sec, nsec)
        self.published += len(tg)

    def _publish_loop(self, m: int, streams, rows, sec, nsec) -> None:
        for k in range(m):
            for publish, msgs in streams:
                publish(msgs[k])
            if self._grid_count % self._speed_every == 0:
                row = rows[k]
                sec_k, nsec_k = sec[k], nsec[k]
                js = JointState(name=['shaft'], position=[row[0]],
                                velocity=[row[1] * math.pi / 30.0])
                js.header.stamp.sec, js.header.stamp.nanosec = sec_k, nsec_k
                js.header.frame_id = 'shaft'
                self.pub_speed.publish(js)
            self._grid_count += 1

    def _publish_waveform(self) -> None:
        data = np.vstack(self._wave_rows)
        out, rest = data[:self.block_samples], data[self.block_samples:]
        self._wave_rows = [rest] if len(rest) else []
        self._wave_n = len(rest)
        msg = PointCloud2()
        msg.header.stamp = to_stamp(float(out[0, 0]))
        msg.header.frame_id = 'rotor'
        msg.height, msg.width = 1, len(out)
        msg.fields = waveform_fields()
        msg.is_bigendian = sys.byteorder == 'big'
        msg.point_step = 8 * len(WAVEFORM_FIELDS)
        msg.row_step = msg.point_step * len(out)
        msg.is_dense = True
        msg.data = array.array('B', np.ascontiguousarray(out, dtype=np.float64).tobytes())
        self.pub_wave.publish(msg)

    # ------------------------------------------------------------------ diagnostics
    def _note_contact(self, events) -> None:
        starts = [e for e in events if e.kind == 'start']
        self._contact_events += len(starts)
        if starts:
            e = max(starts, key=lambda e: e.penetration_m)
            self._last_contact = {'time': self._t_offset + e.time,
                                  'station': STATION_OF_BEARING.get(e.station, e.station),
                                  'eps': e.eps, 'penetration_m': e.penetration_m,
                                  'normal_force_n': e.normal_force_n}
            now = time.monotonic()
            if now - self._last_contact_diag > 0.1:     # rate-limit event bursts to 10 Hz
                self._last_contact_diag = now
                self._publish_diagnostics(only_contact=True)

    def _note_validity(self, warnings: list) -> None:
        """Keep the block's model-validity warnings; log each kind once, and publish the
        diagnostics at once only when a kind starts or ends (the period repeats them).
        """
        kinds = {' '.join(w.split(' ', 2)[:2]) for w in warnings}
        old = {' '.join(w.split(' ', 2)[:2]) for w in self._validity}
        self._validity = list(warnings)
        if kinds == old:
            return
        for w in warnings:
            kind = ' '.join(w.split(' ', 2)[:2])
            if kind not in self._validity_warned:
                self._validity_warned.add(kind)
                self.get_logger().warning(f'model validity: {w}')
        now = time.monotonic()
        if now - self._last_validity_diag > 0.1:        # at most 10 Hz, like contact events
            self._last_validity_diag = now
            self._publish_diagnostics(only_contact=True)

    def _validity_status(self) -> DiagnosticStatus:
        v = dict(getattr(self.sim, 'validity', {}))
        if self._validity:
            return self._status('validity', DiagnosticStatus.WARN, '; '.join(self._validity),
                                v)
        return self._status('validity', DiagnosticStatus.OK, 'within the model', v)

    def _status(self, what: str, level, message: str, values: dict) -> DiagnosticStatus:
        return DiagnosticStatus(level=level, name=f'{self.get_fully_qualified_name()}: {what}',
                                hardware_id=self.get_fully_qualified_name(), message=message,
                                values=[kv(k, v) for k, v in values.items()])

    def _contact_status(self) -> DiagnosticStatus:
        if self._in_contact or (self._last_contact and self._contact_events):
            level = DiagnosticStatus.WARN if self._in_contact else DiagnosticStatus.OK
            msg = ('journal at the bearing wall' if self._in_contact
                   else 'no contact now (earlier contact events counted)')
        else:
            level, msg = DiagnosticStatus.OK, 'no bearing-wall contact'
        values = {'in_contact': self._in_contact, 'events': self._contact_events}
        if self._last_contact:
            values.update({f'last_{k}': v for k, v in self._last_contact.items()})
        return self._status('contact', level, msg, values)

    def _publish_diagnostics(self, only_contact: bool = False) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = to_stamp(self.sim_time)
        statuses = [self._contact_status(), self._validity_status()]
        if not only_contact:
            p = self.pace
            if self.paused_reason:
                level, msg = DiagnosticStatus.WARN, 'integration paused (diverged)'
            elif self._waiting:
                level = DiagnosticStatus.OK
                msg = (f'waiting for {int(self.values["wait_for_subscribers"])} matched '
                       'subscriber(s) on every data topic (wait_for_subscribers)')
            elif p.behind or p.slips > self._slips_reported:
                level = DiagnosticStatus.WARN
                msg = (f'cannot keep up: achieved real-time factor {p.achieved:.3g} of '
                       f'{p.requested:g} requested')
            else:
                level, msg = DiagnosticStatus.OK, 'keeping up'
            statuses.append(self._status('pacing', level, msg, {
                'requested_rtf': p.requested, 'achieved_rtf': p.achieved,
                'lag_s': p.lag_s, 'slips': p.slips, 'slipped_sim_s': p.slipped_s,
                'sim_time_s': self.sim_time, 'speed_rpm': self.sim.speed_rpm,
                'revolutions': (self._a_offset + self.sim.angle) / (2 * math.pi),
                'step_cost_us': self._step_cost * 1e6,
                'published_samples': self.published}))
            if self.paused_reason:
                statuses.append(self._status('integration', DiagnosticStatus.ERROR,
                                             'simulation diverged; integration paused, call '
                                             'reset', {'reason': self.paused_reason}))
            else:
                sc = getattr(self.sim, 'step_control', {})
                fine = self._spr_factor > 1
                statuses.append(self._status(
                    'integration', DiagnosticStatus.WARN if fine else DiagnosticStatus.OK,
                    (f'running with {self._spr_factor}x steps after a retry' if fine
                     else 'running'),
                    {'dt_s': self.sim.dt, 'steps_per_rev': self.sim.steps_per_rev,
                     'retries': self._retries, 'last_recovery': self._last_recovery,
                     **{f'step_control_{k}': v for k, v in sc.items()}}))
        if not only_contact:
            self._slips_reported = self.pace.slips
        arr.status = statuses
        self.pub_diag.publish(arr)

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        coerced, reason = RP.validate_changes(self.specs, self.values, changes)
        if reason:
            self.get_logger().warning(f'rejected parameter change: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params) -> None:
        changes = {p.name: self.specs[p.name].validate(p.value)
                   for p in params if p.name in self.specs}
        self.values.update(changes)
        rotor = {k: v for k, v in changes.items() if k in SCHEMA}
        if rotor:
            self.params = self.params.with_updates(rotor)
        if 'speed_rpm' in changes or 'speed_ramp_rpm_per_s' in changes:
            if 'speed_rpm' in changes:
                self.sim.set_speed_rpm(self.values['speed_rpm'],
                                       ramp_rpm_per_s=self.values['speed_ramp_rpm_per_s'])
        if 'contact.kb' in changes or 'contact.kr' in changes:
            self.sim.set_contact(kb_si=changes.get('contact.kb'), kr_si=changes.get('contact.kr'))
        for disk in (1, 2):
            e = changes.get(f'unbalance.disk_{disk}.eccentricity')
            ph = changes.get(f'unbalance.disk_{disk}.phase_deg')
            if e is not None or ph is not None:
                self.sim.set_unbalance(disk, eccentricity_m=e, phase_deg=ph)
        if any(k.startswith('probes.') for k in changes):
            for pr in self.probes.values():
                pr.noise_v = self.values['probes.noise_v']
                pr.runout_pp = self.values['probes.runout_um'] * 1e-6
                pr.glitch_rate = self.values['probes.glitch_rate_hz']
                pr.glitch_v = self.values['probes.glitch_v']
        if 'publish_rate_hz' in changes:
            self.resampler.set_rate(self.values['publish_rate_hz'])
            self._speed_every = max(1, round(self.values['publish_rate_hz'] / SPEED_RATE_HZ))
        if 'real_time_factor' in changes:
            self.pacer.set_rtf(self.values['real_time_factor'], time.monotonic(), self.sim_time)
        self.get_logger().info('parameters changed: ' + ', '.join(
            f'{k} = {v}' for k, v in changes.items()))


def main(args=None) -> int:
    """Entry point of ``simulator`` / ``ros2 run rod_rotor_sim simulator`` (argv incl. name)."""
    return run_node(SimulatorNode, args)


if __name__ == '__main__':
    sys.exit(main())
