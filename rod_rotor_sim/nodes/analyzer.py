"""The live analyzer: ``rotor_analyzer`` (executable ``analyzer``).

A thin adapter over :mod:`rod_rotor_sim.analysis`.  It subscribes to the simulator's
``waveform`` blocks (all channels at the integration rate, with the continuous shaft angle) and
derives the once-per-revolution reference from the angle at ``keyphasor.mark_deg`` -- the same
instants the simulator's ``keyphasor`` topic carries -- so a dropped or late keyphasor message
cannot misalign the Poincaré sequence.  Published: Poincaré points per revolution, sliding-window
spectra, 0.5X/1X/2X amplitude and phase, and the motion class on ``/diagnostics``
(docs/NODES.md).

Trends (``analysis/<station>/trend``): what a condition-monitoring trend display plots, per
X/Y probe of each station every ``trend_every_revs`` revolutions: direct pk-pk, gap voltage and
DC position, and the 0.5X/1X/2X vectors against the keyphasor, from the ``<bearing>/probes``
voltages as an API 670 monitor reads them (runout, noise and glitches included) and from the
waveform's true motion through virtual probes on the disks.  The numerics are those of the
offline displays (:func:`rod_rotor_sim.analysis.displays.revolution_vectors`).

Robustness: a block older than the newest one seen (late, duplicated) is dropped; a gap in the
sample times (a dropped block) or a speed change beyond ``speed_change_tolerance`` restarts every
window, so no spectrum or class mixes two operating points or straddles missing data.
"""
from __future__ import annotations

import rod_rotor_sim._threads  # noqa: F401,I100  one native thread, before numpy is imported

import collections
import math
import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped, Vector3Stamped
from rclpy.callback_groups import CallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, PointCloud2

from rod_rotor_sim.analysis import classify, displays, poincare, spectra
from rod_rotor_sim.nodes import ros_params as RP
from rod_rotor_sim.nodes.common import DEFAULT_NAMESPACE, kv, run_node, to_stamp
from rod_rotor_sim.nodes.fast_publish import ENCAPSULATION_LE, Vector3StampedEncoder
from rod_rotor_sim.params.vocabulary import (BEARING_STATIONS, DISPLACEMENT_STATIONS,
                                             DOF_NAMES)

DISPLACEMENT = [(s, ix, iy) for s, (ix, iy) in DISPLACEMENT_STATIONS.items()]
# trend sources: bearings read through their probe topic, the other stations (disks) through
# virtual probes on the waveform's true motion
PROBED = list(BEARING_STATIONS)
VIRTUAL = [(s, ix, iy) for s, ix, iy in DISPLACEMENT if s not in BEARING_STATIONS]
VIRTUAL_COLS = [c for _, ix, iy in VIRTUAL for c in (ix, iy)]

NODE_NAME = 'rotor_analyzer'
ORDERS = (0.5, 1.0, 2.0)
ORDER_NAMES = [f'{axis}_{o:g}X' for axis in 'xy' for o in ORDERS]
MIN_WINDOW_REVS = 4
MAX_PERIOD = 8
# waveform blocks the subscription queues while the analyzer is busy
WAVEFORM_QUEUE = 1000
# history of the result publishers (Poincare points, spectra, orders, trends), messages
OUTPUT_DEPTH = 8000
# Order fits and the classifier's spectral test need only low orders: feed them every d-th
# sample, keeping at least this many samples per revolution (cost grows with the record).
ANALYSIS_SAMPLES_PER_REV = 64

# trend layout (docs/NODES.md): per probe P in X, Y
TREND_VECTORS = (('0.5X', 'x05', 0.5), ('1X', 'x1', 1.0), ('2X', 'x2', 2.0))
PROBE_SAMPLES_MAX = 1 << 18      # per bearing: ~4 min at 1 kHz with the shaft (nearly) stopped
TREND_PENDING_MAX = 64           # windows waiting for probe samples (no probe publisher)
MIN_SAMPLES_PER_ORDER = 7        # probe samples per revolution and order for a trend vector


def parse_waveform(msg: PointCloud2) -> dict[str, np.ndarray]:
    """Columns of a waveform block by field name (float64 views into the message data)."""
    n = msg.width * msg.height
    nf = msg.point_step // 8
    data = np.frombuffer(bytes(msg.data), dtype='>f8' if msg.is_bigendian else '<f8')
    data = data.reshape(n, nf)
    return {f.name: data[:, f.offset // 8] for f in msg.fields}


class Window:
    """Sliding window of waveform samples plus the per-revolution history of one operating
    point.  ``reset()`` starts a new operating point.
    """

    def __init__(self, max_samples: int, max_points: int):
        self.max_samples = max_samples
        self.max_points = max_points
        self.reset()

    def reset(self) -> None:
        self.blocks: collections.deque = collections.deque()
        self.n = 0
        self.keys: collections.deque = collections.deque(maxlen=self.max_points)
        self.points: collections.deque = collections.deque(maxlen=self.max_points)
        self.contact: collections.deque = collections.deque(maxlen=self.max_points)
        self.ref_rpm: float | None = None

    def append(self, t, angle, rpm, q, contact) -> None:
        self.blocks.append((t, angle, rpm, q, contact))
        self.n += len(t)
        while self.n - len(self.blocks[0][0]) >= self.max_samples:
            self.n -= len(self.blocks.popleft()[0])

    def tail(self, k: int):
        """The last ``k`` samples (t, angle, q) of the window (fewer if it is shorter)."""
        parts = []
        need = k
        for blk in reversed(self.blocks):
            parts.append(tuple(a[-need:] for a in (blk[0], blk[1], blk[3])))
            need -= len(parts[-1][0])
            if need <= 0:
                break
        parts.reverse()
        return tuple(np.concatenate([p[i] for p in parts]) for i in range(3))

    def arrays(self):
        t = np.concatenate([b[0] for b in self.blocks])
        rpm = np.concatenate([b[2] for b in self.blocks])
        q = np.concatenate([b[3] for b in self.blocks])
        return t[-self.max_samples:], rpm[-self.max_samples:], q[-self.max_samples:]


class Polled(CallbackGroup):
    """A callback group no executor runs: its subscriptions are read by the node itself
    (``take_message`` in batches) instead of one executor callback per message.
    """

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


def trend_names(probed: bool) -> list[str]:
    """Names of a station's ``trend`` message: probe-read stations carry the gap voltage and
    the centerline position, virtual probes do not.
    """
    names = ['speed_rpm']
    for p in 'XY':
        names += [f'{p}_direct_pp'] + ([f'{p}_gap_v'] if probed else []) + [f'{p}_dc']
        names += [f'{p}_{o}' for o, _, _ in TREND_VECTORS]
    return names + (['centerline_x', 'centerline_y'] if probed else [])


class ProbeStream:
    """The samples of one bearing's ``probes`` topic: serialised messages are queued as they
    arrive (``raw`` subscription: no per-message deserialisation) and decoded a batch at a time
    with one ``numpy.frombuffer`` (the layout of the simulator's encoder,
    :class:`~rod_rotor_sim.nodes.fast_publish.Vector3StampedEncoder`); messages of another
    layout (frame_id, byte order) take the ordinary deserialiser.  ``t`` [s], ``v`` (n, 3)
    X, Y probe and centred output [V]; samples not newer than the newest kept are dropped.
    """

    def __init__(self, frame_id: str, max_samples: int = PROBE_SAMPLES_MAX):
        enc = Vector3StampedEncoder(frame_id)
        self.dtype, self.size = enc.dtype, enc.size
        self.max_samples = max_samples
        self.queue: list = []
        self.t = np.empty(0)
        self.v = np.empty((0, 3))
        self.late = 0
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

    def drain(self) -> None:
        if not self.queue:
            return
        queue, self.queue = self.queue, []
        if all(isinstance(r, bytes) and len(r) == self.size and r[:4] == ENCAPSULATION_LE
               for r in queue):
            a = np.frombuffer(b''.join(queue), dtype=self.dtype)
            t = a['sec'] + 1e-9 * a['nanosec']
            v = np.column_stack((a['x'], a['y'], a['z']))
        else:
            from rclpy.serialization import deserialize_message
            rows = []
            for r in queue:
                m = deserialize_message(r, Vector3Stamped) if isinstance(r, bytes) else r
                rows.append((m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec,
                             m.vector.x, m.vector.y, m.vector.z))
            self.slow += len(rows)
            a = np.array(rows, dtype=float).reshape(-1, 4)
            t, v = a[:, 0], a[:, 1:]
        last = self.t[-1] if self.t.size else -math.inf
        newest = np.maximum.accumulate(np.concatenate(([last], t)))[:-1]
        keep = t > newest                  # late or duplicated samples are dropped
        self.late += int(np.count_nonzero(~keep))
        self.t = np.concatenate((self.t, t[keep]))[-self.max_samples:]
        self.v = np.concatenate((self.v, v[keep]))[-self.max_samples:]

    def trim(self, t_from: float) -> None:
        """Forget samples before the one at or before ``t_from`` (minus two for the cubic)."""
        i = max(int(np.searchsorted(self.t, t_from, 'right')) - 3, 0)
        if i:
            self.t, self.v = self.t[i:], self.v[i:]


def trend_values(rv, col: int, scale: float = 1.0, v0: float | None = None,
                 max_order: float = math.inf):
    """(position, velocity) lists of a trend message in :func:`trend_names` order (without the
    centerline) from one window's :class:`~rod_rotor_sim.analysis.displays.RevolutionVectors`
    ``rv`` (2-D: columns X, Y of one station starting at ``col``): signal values divided by
    ``scale`` (the probe sensitivity [V/m] for voltages, 1 for metres); ``v0`` the probe output
    with the journal centred [V] (probe-read: adds the gap voltage [V] and DC = (gap - v0)/S)
    or None (virtual probes: DC = mean).  Vectors of orders above ``max_order`` are NaN
    (too few samples per revolution to read them).
    """
    cols = slice(col, col + 2)
    vec = np.stack([getattr(rv, attr)[0, cols] if order <= max_order else np.full(2, np.nan)
                    for _, attr, order in TREND_VECTORS]) / scale
    amp, lag = np.abs(vec).tolist(), displays.lag_deg(vec).tolist()      # (order, probe)
    direct, mean = (rv.direct_pp[0, cols] / scale).tolist(), rv.mean[0, cols].tolist()
    pos, vel = [float(rv.rpm[0])], [math.nan]
    for c in (0, 1):
        dc = [mean[c], (mean[c] - v0) / scale] if v0 is not None else [mean[c] / scale]
        pos += [direct[c]] + dc + [a[c] for a in amp]
        vel += [math.nan] * (1 + len(dc)) + [g[c] for g in lag]
    return pos, vel


class AnalyzerNode(Node):
    def __init__(self, **kwargs):
        kwargs.setdefault('namespace', DEFAULT_NAMESPACE)
        super().__init__(NODE_NAME, **kwargs)
        self.specs = RP.ANALYZER_SCHEMA
        self.values = RP.declare_all(self, self.specs)
        self.mark = math.radians(self.values['keyphasor.mark_deg'])
        self.window: Window | None = None        # sized from the first block
        self.revs_since = 0
        self.last_t: float | None = None
        self.dt: float | None = None
        self.stats = collections.Counter()
        self.compute_s = 0.0
        self.last_class: dict[str, classify.Classification] = {}

        # a loaded machine starves the analyzer for seconds: it works the queue off later
        # (results carry simulation-time stamps) instead of dropping blocks, each of which
        # restarts the windows (CI: 124 gaps at 3x real time left a plateau without a class).
        # 1000 blocks: 28 s at 2141.8 rpm, 6 s at 3x that; at most ~32 MB queued
        qos = QoSProfile(depth=WAVEFORM_QUEUE, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(PointCloud2, 'waveform', self._on_waveform, qos)
        # like the simulator's: a recorder stalled ~2 s loses nothing. Reliable KEEP_LAST
        # overwrites what a slow reader has not acknowledged once the history is full; 4
        # Poincare points per revolution at 20000 rpm x 3 real time is ~4,000 messages/s
        # (a 100-deep history lost 8 % of the points to a loaded recorder in CI)
        out = self._output_qos()
        self.pub_poincare = self.create_publisher(PointStamped, 'analysis/poincare', out)
        self.pub_spec = {s: self.create_publisher(JointState, f'analysis/{s}/spectrum', out)
                         for s, _, _ in DISPLACEMENT}
        self.pub_orders = {s: self.create_publisher(JointState, f'analysis/{s}/orders', out)
                           for s, _, _ in DISPLACEMENT}
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 50)
        self._init_trend()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(f'{self.get_fully_qualified_name()}: analysing '
                               f'{self.resolve_topic_name("waveform")}')

    # ------------------------------------------------------------------ input
    def _restart(self, why: str) -> None:
        if self.window is not None:
            self.window.reset()
        self.revs_since = 0
        self.stats['restarts'] += 1
        self.stats[f'restart: {why}'] += 1

    def _on_waveform(self, msg: PointCloud2) -> None:
        t0 = time.perf_counter()
        try:
            cols = parse_waveform(msg)
            t, angle, rpm = cols['t'], cols['angle'], cols['speed_rpm']
            q = np.column_stack([cols[n] for n in DOF_NAMES])
            contact = cols.get('contact', np.zeros(len(t)))
        except (KeyError, ValueError) as exc:
            self.stats['malformed'] += 1
            self.get_logger().warning(f'malformed waveform block: {exc}', throttle_duration_sec=5)
            return
        if len(t) < 2:
            return
        self.stats['blocks'] += 1
        if self.window is None:
            spr = max(8, int(round(len(t) / max((angle[-1] - angle[0]) / (2 * math.pi), 1e-9))))
            self.window = Window(self.values['window_revs'] * spr,
                                 max(self.values['poincare_points'], 2 * MAX_PERIOD + 1))
        w = self.window
        dt = float(np.median(np.diff(t)))
        gap = False
        if self.last_t is not None:
            if t[0] <= self.last_t:
                self.stats['late_blocks'] += 1        # already superseded by newer samples
                return
            if t[0] - self.last_t > 1.5 * max(dt, self.dt or dt):
                self.stats['gaps'] += 1
                self._restart('gap in the samples (dropped block)')
                gap = True
        # the window's operating point is the speed when it (re)started; any sample off it by
        # more than the tolerance restarts the window at the speed of the block's end
        if w.ref_rpm is not None and float(np.max(np.abs(rpm - w.ref_rpm))) > \
                self.values['speed_change_tolerance'] * max(w.ref_rpm, 1.0):
            self._restart('speed change')
        if w.ref_rpm is None:
            w.ref_rpm = float(rpm[-1])
        # keep 3 earlier samples so the crossing between two blocks is interpolated too
        prev = w.tail(3) if w.blocks else None
        w.append(t.copy(), angle.copy(), rpm.copy(), q.copy(), contact.copy())
        self.last_t, self.dt = float(t[-1]), dt
        keys = self._sections(prev, t, angle, q, bool(np.any(contact > 0.5)))
        if self.revs_since >= self.values['spectrum_every_revs']:
            self.revs_since = 0
            self._analyse()
        # the sections' pulses are the trend's unless the spectrum window just restarted
        self._trend_block(t, angle, q, gap, keys if prev is not None else None)
        self.compute_s += time.perf_counter() - t0

    def _sections(self, prev, t, angle, q, contact: bool) -> np.ndarray:
        """Poincaré points of the block's key pulses (returned, [s])."""
        if prev is not None:
            t_all = np.concatenate((prev[0], t))
            a_all = np.concatenate((prev[1], angle))
            q_all = np.vstack((prev[2], q))
            t_after = prev[0][-1]
        else:
            t_all, a_all, q_all, t_after = t, angle, q, -math.inf
        keys = poincare.keyphasor_times(t_all, a_all, phase=self.mark)
        keys = keys[keys > t_after]
        if not len(keys):
            return keys
        pts = poincare.from_keyphasor(t_all, q_all, keys)
        w = self.window
        for k, t_key in enumerate(keys):
            stamp = to_stamp(float(t_key))
            for s, ix, iy in DISPLACEMENT:
                msg = PointStamped()
                msg.header.stamp = stamp
                msg.header.frame_id = s
                msg.point.x, msg.point.y = float(pts[k, ix]), float(pts[k, iy])
                self.pub_poincare.publish(msg)
            w.keys.append(float(t_key))
            w.points.append(pts[k])
            w.contact.append(contact)
        self.revs_since += len(keys)
        self.stats['revolutions'] += len(keys)
        return keys

    # ------------------------------------------------------------------ analysis
    def _analyse(self) -> None:
        w = self.window
        t, rpm, q = w.arrays()
        keys = np.array([k for k in w.keys if t[0] <= k <= t[-1]])
        if len(keys) < MIN_WINDOW_REVS + 1:
            return
        if len(keys) % 2 == 0:              # even number of revolutions: 0.5X phase defined
            keys = keys[1:]
        fs = 1.0 / float(np.median(np.diff(t)))
        running_hz = float(np.mean(rpm)) / 60.0
        if running_hz <= 0.0:
            return
        stamp = to_stamp(float(t[-1]))
        contact = any(w.contact)
        spr = len(t) / max(len(keys) - 1, 1) if len(keys) > 1 else ANALYSIS_SAMPLES_PER_REV
        d = max(1, int(spr // ANALYSIS_SAMPLES_PER_REV))
        td, qd = t[::d], q[::d]
        statuses = []
        pts_all = np.array(w.points)
        for s, ix, iy in DISPLACEMENT:
            sx = spectra.amplitude_spectrum(q[:, ix], fs, running_hz)
            sy = spectra.amplitude_spectrum(q[:, iy], fs, running_hz)
            keep = sx.orders <= self.values['spectrum_max_order']
            js = JointState()
            js.header.stamp, js.header.frame_id = stamp, s
            js.position = sx.freq_hz[keep].tolist()
            js.velocity = sx.orders[keep].tolist()
            js.effort = np.hypot(sx.amp[keep], sy.amp[keep]).tolist()
            self.pub_spec[s].publish(js)

            ox = spectra.order_amplitude_phase(td, qd[:, ix], keys, ORDERS)
            oy = spectra.order_amplitude_phase(td, qd[:, iy], keys, ORDERS)
            jo = JointState(name=ORDER_NAMES)
            jo.header.stamp, jo.header.frame_id = stamp, s
            jo.position = np.concatenate((ox.amp, oy.amp)).tolist()
            jo.velocity = np.concatenate((ox.phase_deg, oy.phase_deg)).tolist()
            jo.effort = [float(o) for o in ORDERS * 2]
            self.pub_orders[s].publish(jo)

            if len(pts_all) >= 2 * MAX_PERIOD + 1:
                c = classify.classify_motion(pts_all[:, [ix, iy]], x=qd[:, ix], fs=fs / d,
                                             running_hz=running_hz, contact=contact,
                                             max_period=MAX_PERIOD)
                self.last_class[s] = c
                statuses.append(self._motion_status(s, c, running_hz, len(pts_all)))
        statuses.append(self._input_status(running_hz))
        arr = DiagnosticArray(status=statuses)
        arr.header.stamp = stamp
        self.pub_diag.publish(arr)

    # ------------------------------------------------------------------ trends
    @staticmethod
    def _output_qos() -> QoSProfile:
        return QoSProfile(depth=OUTPUT_DEPTH, reliability=ReliabilityPolicy.RELIABLE)

    def _init_trend(self) -> None:
        """Trend state: its own key-pulse history (continuous across the spectrum windows'
        speed-change restarts, so run-ups and coast-downs trend; cleared on a gap), the recent
        waveform samples of the virtually probed stations, the probe streams and, per bearing,
        the windows that wait for their probe samples.
        """
        v = self.values
        self.trend_w = int(v['trend_window_revs'])
        self.sens = v['probes.sensitivity_v_per_mm'] * 1e3             # V/m
        self.probe_deg = (v['probes.x_angle_deg'], v['probes.y_angle_deg'])
        self.trend_keys: collections.deque = collections.deque(maxlen=self.trend_w + 1)
        self.trend_count = 0
        self.trend_tail = None                     # (t, angle) of the previous block's end
        self.trend_wave: collections.deque = collections.deque()
        self.trend_pending = {b: collections.deque() for b in PROBED}
        self.probe_streams = {b: ProbeStream(f'{b}/probes') for b in PROBED}
        self.trend_names = {s: trend_names(s in BEARING_STATIONS) for s, _, _ in DISPLACEMENT}
        order = {f'{p}_{o}': x for p in 'XY' for o, _, x in TREND_VECTORS}
        self.trend_effort = {s: [order.get(n, math.nan) for n in names]
                             for s, names in self.trend_names.items()}
        self.pub_trend = {s: self.create_publisher(JointState, f'analysis/{s}/trend',
                                                   self._output_qos())
                          for s, _, _ in DISPLACEMENT}
        # 2 x 1000 probe messages/s: an executor callback each would cost ~5x the rest of
        # the analyzer (measured), so the executor never sees these subscriptions (Polled);
        # their queues (10 s deep) are emptied as serialised bytes at every waveform block and
        # by a 10 Hz steady timer (slow roll: a block can take seconds), decoded in batches
        pq = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        group = Polled()
        self.probe_subs = {b: self.create_subscription(
            Vector3Stamped, f'{b}/probes', lambda raw, b=b: self._on_probe(b, raw), pq,
            callback_group=group, raw=True) for b in PROBED}
        self.create_timer(0.1, self._on_poll_timer,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_probe(self, bearing: str, raw) -> None:
        """One probe message (serialised bytes or a Vector3Stamped): queued; a waiting window
        is evaluated once a sample reaches its end.  (The live node takes its probe messages
        in batches, :meth:`_poll_probes`; this is the one-message entry.)
        """
        ps = self.probe_streams[bearing]
        stamp = ps.push(raw)
        pend = self.trend_pending[bearing]
        if len(ps.queue) >= 4096 or pend and (stamp is None or stamp >= pend[0][-1]):
            t0 = time.perf_counter()
            self._trend_probes(bearing)
            self.compute_s += time.perf_counter() - t0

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
        t0 = time.perf_counter()
        self._poll_probes()
        for b in PROBED:
            self._trend_probes(b)
        self.compute_s += time.perf_counter() - t0

    def _trend_block(self, t, angle, q, gap: bool, keys=None) -> None:
        """Key pulses of a waveform block for the trends (``keys``, or found here with the
        trend's own tail of the previous block); every ``trend_every_revs``-th pulse closes a
        window: virtual probes at once, probe-read bearings when their samples are in.
        """
        if gap:
            self.trend_keys.clear()
            self.trend_wave.clear()
            self.trend_tail = None
            self.trend_count = 0
        if keys is None or gap:
            if self.trend_tail is not None:         # the crossing between two blocks too
                ta, aa = (np.concatenate(p) for p in zip(self.trend_tail, (t, angle)))
                keys = poincare.keyphasor_times(ta, aa, phase=self.mark)
                keys = keys[keys > self.trend_tail[0][-1]]
            else:
                keys = poincare.keyphasor_times(t, angle, phase=self.mark)
        self.trend_tail = (t[-3:].copy(), angle[-3:].copy())
        self.trend_wave.append((t.copy(), q[:, VIRTUAL_COLS]))      # fancy index: a copy
        every = int(self.values['trend_every_revs'])
        for k in keys:
            self.trend_keys.append(float(k))
            self.trend_count += 1
            if len(self.trend_keys) > self.trend_w and self.trend_count >= every:
                self.trend_count = 0
                kk = np.array(self.trend_keys)
                self._trend_virtual(kk)
                for b in PROBED:
                    pend = self.trend_pending[b]
                    if len(pend) >= TREND_PENDING_MAX:
                        pend.popleft()
                        self.stats['trend: no probe samples'] += 1
                    pend.append(kk)
        # keep the blocks that reach the oldest key still needed
        if self.trend_keys:
            while len(self.trend_wave) > 1 and self.trend_wave[1][0][0] <= self.trend_keys[0]:
                self.trend_wave.popleft()
        else:
            while len(self.trend_wave) > 2:
                self.trend_wave.popleft()
        self._poll_probes()
        for b in PROBED:
            self._trend_probes(b)

    def _trend_virtual(self, kk) -> None:
        t = np.concatenate([b[0] for b in self.trend_wave])
        q = np.vstack([b[1] for b in self.trend_wave])
        if t[0] > kk[0]:
            return
        # X, Y virtual probe of every station as columns: one pass of the tracking filter
        sig = np.column_stack([displays.probe_signal(q[:, 2 * j], q[:, 2 * j + 1], a)
                               for j in range(len(VIRTUAL)) for a in self.probe_deg])
        rv = displays.revolution_vectors(t, sig, kk, window_revs=self.trend_w)
        for j, (s, _, _) in enumerate(VIRTUAL):
            self._publish_trend(s, kk[-1], *trend_values(rv, 2 * j))

    def _trend_probes(self, bearing: str) -> None:
        """Evaluate the waiting windows of ``bearing`` that its probe samples cover."""
        ps = self.probe_streams[bearing]
        ps.drain()
        pend = self.trend_pending[bearing]
        while pend:
            kk = pend[0]
            if not ps.t.size or ps.t[-1] < kk[-1]:
                break                                   # samples not in yet
            pend.popleft()
            i0 = int(np.searchsorted(ps.t, kk[0], 'right')) - 1
            i1 = int(np.searchsorted(ps.t, kk[-1], 'left'))
            if i0 < 0:
                self.stats['trend: probe samples missing'] += 1
                continue
            step = np.diff(ps.t[i0:i1 + 1])            # the probes' grid is uniform
            if step.size and step.max() > 1.5 * step.min():
                self.stats['trend: probe gap'] += 1      # lost samples inside the window
                continue
            a, b = max(i0 - 2, 0), i1 + 3                 # neighbours for the cubic
            # a 1 kHz probe stream is sparse (28 samples/rev at 2142 rpm): cubic reading
            rv = displays.revolution_vectors(ps.t[a:b], ps.v[a:b, :2], kk,
                                             window_revs=self.trend_w, interp='cubic')
            v0 = float(np.mean(ps.v[i0:i1 + 1, 2]))
            # order k needs >= 7k samples per revolution (cubic reading within ~1 %)
            spr = (i1 - i0) / self.trend_w
            pos, vel = trend_values(rv, 0, self.sens, v0, max_order=spr / MIN_SAMPLES_PER_ORDER)
            cx, cy = displays.gap_to_position(rv.mean[0, 0], rv.mean[0, 1], v0, self.sens,
                                              self.probe_deg)
            self._publish_trend(bearing, kk[-1], pos + [float(cx), float(cy)],
                                vel + [math.nan, math.nan])
        # keep what the next windows need: from the oldest key still in use
        start = [self.trend_keys[0]] if self.trend_keys else []
        start += [pend[0][0]] if pend else []
        if start or self.last_t is not None:
            ps.trim(min(start) if start else self.last_t)
        self.stats['probe_late'] = sum(p.late for p in self.probe_streams.values())
        self.stats['probe_slow_decode'] = sum(p.slow for p in self.probe_streams.values())

    def _publish_trend(self, station, t_end, values, lags) -> None:
        js = JointState(name=self.trend_names[station])
        js.header.stamp, js.header.frame_id = to_stamp(float(t_end)), station
        js.position = values
        js.velocity = lags
        js.effort = self.trend_effort[station]
        self.pub_trend[station].publish(js)
        self.stats['trend_points'] += 1

    def _motion_status(self, station, c, running_hz, n_points) -> DiagnosticStatus:
        level = DiagnosticStatus.WARN if c.motion == 'rub' else DiagnosticStatus.OK
        dom = '' if c.dominant_order is None else f'{c.dominant_order:.3g}'
        values = [kv('motion', c.motion), kv('period', c.period),
                  kv('dominant_order', dom), kv('confidence', float(c.confidence)),
                  kv('running_hz', running_hz), kv('poincare_points', n_points)]
        if 'underlying' in c.details:
            values.append(kv('underlying', c.details['underlying']))
        return DiagnosticStatus(level=level,
                                name=f'{self.get_fully_qualified_name()}: {station} motion',
                                hardware_id=self.get_fully_qualified_name(),
                                message=f'{c.motion}, dominant order {dom or "-"}',
                                values=values)

    def _input_status(self, running_hz) -> DiagnosticStatus:
        values = [kv(k, v) for k, v in sorted(self.stats.items())]
        values.append(kv('compute_s_total', self.compute_s))
        level = DiagnosticStatus.WARN if (self.stats['gaps'] or self.stats['late_blocks']) \
            else DiagnosticStatus.OK
        return DiagnosticStatus(level=level, name=f'{self.get_fully_qualified_name()}: input',
                                hardware_id=self.get_fully_qualified_name(),
                                message=f'{self.stats["blocks"]} blocks, '
                                        f'{self.stats["gaps"]} gaps, '
                                        f'{self.stats["late_blocks"]} late',
                                values=values)

    def _on_set_parameters(self, params):
        from rcl_interfaces.msg import SetParametersResult
        coerced, reason = RP.validate_changes(self.specs, self.values,
                                              {p.name: p.value for p in params})
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        self.values.update(coerced)
        return SetParametersResult(successful=True)


def main(args=None) -> int:
    """Entry point of ``analyzer`` / ``ros2 run rod_rotor_sim analyzer`` (argv incl. name)."""
    return run_node(AnalyzerNode, args)


if __name__ == '__main__':
    sys.exit(main())
