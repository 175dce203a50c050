"""The live analyzer: ``rotor_analyzer`` (executable ``analyzer``).

A thin adapter over :class:`rod_rotor_sim.analysis.stream.StreamAnalyzer`, which computes
everything (the offline scenario engine calls the same code): this node decodes the
simulator's ``waveform`` blocks (all channels at the integration rate, with the continuous
shaft angle) and the ``<bearing>/probes`` messages, hands them to the stream analyzer and
publishes its results as :mod:`rod_rotor_sim.nodes.analyzer_messages` builds them: Poincaré
points per revolution (the once-per-revolution reference is derived from the angle at
``keyphasor.mark_deg`` -- the instants of the simulator's ``keyphasor`` topic -- so a dropped or
late keyphasor message cannot misalign the sequence), sliding-window spectra, 0.5X/1X/2X
amplitude and phase, the motion class on ``/diagnostics`` and the condition-monitoring trends
(``analysis/<station>/trend``), docs/NODES.md.

The probe messages (2 x 1000/s) are taken as serialised bytes in batches and decoded with one
``numpy.frombuffer`` (:class:`ProbeStream`); an executor callback per message would cost ~5x
the rest of the analyzer.
"""
from __future__ import annotations

import rod_rotor_sim._threads  # noqa: F401,I100  one native thread, before numpy is imported

import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, Vector3Stamped
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, PointCloud2

from rod_rotor_sim.analysis import stream
from rod_rotor_sim.analysis.stream import (DISPLACEMENT, PROBED, TREND_PENDING_MAX,  # noqa: F401
                                           StreamAnalyzer, trend_names)
from rod_rotor_sim.nodes import analyzer_messages as AM
from rod_rotor_sim.nodes import ros_params as RP
from rod_rotor_sim.nodes.common import DEFAULT_NAMESPACE, PolledGroup, run_node
from rod_rotor_sim.nodes.fast_publish import ENCAPSULATION_LE, Vector3StampedEncoder
from rod_rotor_sim.params.vocabulary import DOF_NAMES

NODE_NAME = 'rotor_analyzer'
# waveform blocks the subscription queues while the analyzer is busy
WAVEFORM_QUEUE = 1000
# at most this many waveform blocks waiting in the subscription's queue are analysed together
# (StreamAnalyzer.push_waveforms, the offline engine's batch path: the same results as one by
# one, at a fraction of the cost per block).  An analyzer that keeps up sees one block per
# callback as before; one starved by a loaded machine works its backlog off in batches
# instead of falling further behind until the queue overflows (a CI run at 2x real time
# lost 973 of 2572 blocks one at a time, 2026-12-21)
WAVEFORM_BATCH = 64
# history of the result publishers (Poincare points, spectra, orders, trends), messages
OUTPUT_DEPTH = 8000
PROBE_QUEUE_DRAIN = 4096         # probe messages queued before they are decoded anyway


def parse_waveform(msg: PointCloud2) -> dict[str, np.ndarray]:
    """Columns of a waveform block by field name (float64 views into the message data)."""
    n = msg.width * msg.height
    nf = msg.point_step // 8
    data = np.frombuffer(bytes(msg.data), dtype='>f8' if msg.is_bigendian else '<f8')
    data = data.reshape(n, nf)
    return {f.name: data[:, f.offset // 8] for f in msg.fields}


class ProbeStream:
    """The messages of one bearing's ``probes`` topic: serialised messages are queued as they
    arrive (``raw`` subscription: no per-message deserialisation) and decoded a batch at a time
    with one ``numpy.frombuffer`` (the layout of the simulator's encoder,
    :class:`~rod_rotor_sim.nodes.fast_publish.Vector3StampedEncoder`); messages of another
    layout (frame_id, byte order) take the ordinary deserialiser (counted in ``slow``).
    """

    def __init__(self, frame_id: str):
        enc = Vector3StampedEncoder(frame_id)
        self.dtype, self.size = enc.dtype, enc.size
        self.queue: list = []
        self.slow = 0

    def push(self, raw) -> float | None:
        """Queue one message (bytes or a Vector3Stamped); returns its stamp [s] (None if the
        stamp cannot be read without deserialising).
        """
        self.queue.append(raw)
        if isinstance(raw, bytes) and len(raw) == self.size and raw[:4] == ENCAPSULATION_LE:
            sec, nsec = int.from_bytes(raw[4:8], 'little', signed=True), \
                int.from_bytes(raw[8:12], 'little')
            return sec + 1e-9 * nsec
        return None

    def drain(self) -> tuple[np.ndarray, np.ndarray]:
        """The queued samples: ``t`` [s] (n,), ``v`` (n, 3) X, Y, centred output [V]."""
        queue, self.queue = self.queue, []
        if all(isinstance(r, bytes) and len(r) == self.size and r[:4] == ENCAPSULATION_LE
               for r in queue):
            a = np.frombuffer(b''.join(queue), dtype=self.dtype)
            return a['sec'] + 1e-9 * a['nanosec'], np.column_stack((a['x'], a['y'], a['z']))
        from rclpy.serialization import deserialize_message
        rows = []
        for r in queue:
            m = deserialize_message(r, Vector3Stamped) if isinstance(r, bytes) else r
            rows.append((m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec,
                         m.vector.x, m.vector.y, m.vector.z))
        self.slow += len(rows)
        a = np.array(rows, dtype=float).reshape(-1, 4)
        return a[:, 0], a[:, 1:]


class AnalyzerNode(Node):
    def __init__(self, **kwargs):
        kwargs.setdefault('namespace', DEFAULT_NAMESPACE)
        super().__init__(NODE_NAME, **kwargs)
        self.specs = RP.ANALYZER_SCHEMA
        self.values = RP.declare_all(self, self.specs)
        self.sa = StreamAnalyzer(self.values)
        self.fqn = self.get_fully_qualified_name()

        # a loaded machine starves the analyzer for seconds: it works the queue off later
        # (results carry simulation-time stamps) instead of dropping blocks, each of which
        # restarts the windows (CI: 124 gaps at 3x real time left a plateau without a class).
        # 1000 blocks: 28 s at 2141.8 rpm, 6 s at 3x that; at most ~32 MB queued
        qos = QoSProfile(depth=WAVEFORM_QUEUE, reliability=ReliabilityPolicy.RELIABLE)
        self.wave_sub = self.create_subscription(PointCloud2, 'waveform', self._on_waveform,
                                                 qos)
        # like the simulator's: a recorder stalled ~2 s loses nothing. Reliable KEEP_LAST
        # overwrites what a slow reader has not acknowledged once the history is full; 4
        # Poincare points per revolution at 20000 rpm x 3 real time is ~4,000 messages/s
        # (a 100-deep history lost 8 % of the points to a loaded recorder in CI)
        out = QoSProfile(depth=OUTPUT_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        stations = [s for s, _, _ in DISPLACEMENT]
        self.pub_poincare = self.create_publisher(PointStamped, AM.POINCARE_TOPIC, out)
        self.pub_spec = {s: self.create_publisher(JointState, AM.spectrum_topic(s), out)
                         for s in stations}
        self.pub_orders = {s: self.create_publisher(JointState, AM.orders_topic(s), out)
                           for s in stations}
        self.pub_diag = self.create_publisher(DiagnosticArray, AM.DIAGNOSTICS_TOPIC, 50)
        self.pub_trend = {s: self.create_publisher(JointState, AM.trend_topic(s), out)
                          for s in stations}
        # result topic -> publisher (to_messages names the topic of every result)
        self._pubs = {AM.POINCARE_TOPIC: self.pub_poincare, AM.DIAGNOSTICS_TOPIC: self.pub_diag}
        for s in stations:
            self._pubs[AM.spectrum_topic(s)] = self.pub_spec[s]
            self._pubs[AM.orders_topic(s)] = self.pub_orders[s]
            self._pubs[AM.trend_topic(s)] = self.pub_trend[s]

        # 2 x 1000 probe messages/s: an executor callback each would cost ~5x the rest of
        # the analyzer (measured), so the executor never sees these subscriptions (PolledGroup);
        # their queues (10 s deep) are emptied as serialised bytes at every waveform block and
        # by a 10 Hz steady timer (slow roll: a block can take seconds), decoded in batches
        self.probe_streams = {b: ProbeStream(f'{b}/probes') for b in PROBED}
        pq = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        group = PolledGroup()
        self.probe_subs = {b: self.create_subscription(
            Vector3Stamped, f'{b}/probes', lambda raw, b=b: self._on_probe(b, raw), pq,
            callback_group=group, raw=True) for b in PROBED}
        self.create_timer(0.1, self._on_poll_timer,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(f'{self.fqn}: analysing {self.resolve_topic_name("waveform")}')

    # the stream analyzer's state, as the node's (tests and tools read these)
    @property
    def stats(self):
        return self.sa.stats

    @property
    def window(self):
        return self.sa.window

    @property
    def trend_pending(self):
        return self.sa.pending

    @property
    def last_class(self):
        return self.sa.last_class

    @property
    def compute_s(self) -> float:
        return self.sa.compute_s

    # ------------------------------------------------------------------ output
    def _publish(self, results) -> None:
        for topic, msg in AM.to_messages(results, self.fqn):
            self._pubs[topic].publish(msg)

    # ------------------------------------------------------------------ input
    def _on_waveform(self, msg: PointCloud2) -> None:
        """A waveform block, and those waiting behind it (up to :data:`WAVEFORM_BATCH`),
        analysed in one :meth:`StreamAnalyzer.push_waveforms`.
        """
        t0 = time.perf_counter()
        msgs = [msg] + self._take_waiting_waveforms(WAVEFORM_BATCH - 1)
        blocks = []
        for m in msgs:
            try:
                cols = parse_waveform(m)
                t, angle, rpm = cols['t'], cols['angle'], cols['speed_rpm']
                q = np.column_stack([cols[n] for n in DOF_NAMES])
                contact = cols.get('contact', np.zeros(len(t)))
                blocks.append(stream.check_block(t, angle, rpm, q, contact))
            except (KeyError, ValueError) as exc:
                self.sa.stats['malformed'] += 1
                self.get_logger().warning(f'malformed waveform block: {exc}',
                                          throttle_duration_sec=5)
        self.sa.compute_s += time.perf_counter() - t0
        if blocks:
            self._publish(self.sa.push_waveforms(blocks))
        # then the probe samples that came in meanwhile: windows the block closed may be
        # complete now
        self._poll_probes()
        for b in PROBED:
            self._trend_probes(b)

    def _on_probe(self, bearing: str, raw) -> None:
        """One probe message (serialised bytes or a Vector3Stamped): queued; a waiting window
        is evaluated once a sample reaches its end.  (The live node takes its probe messages
        in batches, :meth:`_poll_probes`; this is the one-message entry.)
        """
        ps = self.probe_streams[bearing]
        stamp = ps.push(raw)
        end = self.sa.pending_end(bearing)
        due = end is not None and (stamp is None or stamp >= end)
        if due or len(ps.queue) >= PROBE_QUEUE_DRAIN:
            self._trend_probes(bearing)

    def _take_waiting_waveforms(self, at_most: int) -> list:
        """Up to ``at_most`` waveform messages already waiting in the middleware (taken in
        order, deserialised, without a trip through the executor).
        """
        got = []
        try:
            with self.wave_sub.handle:
                take = self.wave_sub.handle.take_message
                while len(got) < at_most and (m := take(PointCloud2, False)) is not None:
                    got.append(m[0])
        except InvalidHandle:               # shutting down
            pass
        return got

    def _poll_probes(self) -> None:
        """Move every probe message waiting in the middleware into the streams' queues."""
        for b, sub in self.probe_subs.items():
            queue = self.probe_streams[b].queue
            try:
                with sub.handle:
                    take = sub.handle.take_message
                    while (got := take(Vector3Stamped, True)) is not None:
                        queue.append(got[0])
            except InvalidHandle:           # shutting down
                return

    def _on_poll_timer(self) -> None:
        self._poll_probes()
        for b in PROBED:
            self._trend_probes(b)

    def _trend_probes(self, bearing: str) -> None:
        """Decode the queued probe messages of ``bearing`` and publish the trends of the
        windows they complete.
        """
        t0 = time.perf_counter()
        t, v = self.probe_streams[bearing].drain()
        self.sa.probe_slow_decode = sum(p.slow for p in self.probe_streams.values())
        self.sa.compute_s += time.perf_counter() - t0
        self._publish(self.sa.push_probes(bearing, t, v))

    def _on_set_parameters(self, params):
        from rcl_interfaces.msg import SetParametersResult
        coerced, reason = RP.validate_changes(self.specs, self.values,
                                              {p.name: p.value for p in params})
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        self.values.update(coerced)
        self.sa.set_values({k: v for k, v in coerced.items() if k in stream.RUNTIME})
        return SetParametersResult(successful=True)


def main(args=None) -> int:
    """Entry point of ``analyzer`` / ``ros2 run rod_rotor_sim analyzer`` (argv incl. name)."""
    return run_node(AnalyzerNode, args)


if __name__ == '__main__':
    sys.exit(main())
