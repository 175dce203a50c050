"""The live analyzer: ``rotor_analyzer`` (executable ``analyzer``).

A thin adapter over :mod:`rod_rotor_sim.analysis`.  It subscribes to the simulator's
``waveform`` blocks (all channels at the integration rate, with the continuous shaft angle) and
derives the once-per-revolution reference from the angle at ``keyphasor.mark_deg`` -- the same
instants the simulator's ``keyphasor`` topic carries -- so a dropped or late keyphasor message
cannot misalign the Poincaré sequence.  Published: Poincaré points per revolution, sliding-window
spectra, 0.5X/1X/2X amplitude and phase, and the motion class on ``/diagnostics``
(docs/NODES.md).

Robustness: a block older than the newest one seen (late, duplicated) is dropped; a gap in the
sample times (a dropped block) or a speed change beyond ``speed_change_tolerance`` restarts every
window, so no spectrum or class mixes two operating points or straddles missing data.
"""
from __future__ import annotations

from rod_rotor_sim._threads import limit_native_threads

limit_native_threads()          # before numpy is imported (see rod_rotor_sim._threads)

import collections
import math
import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, PointCloud2

from rod_rotor_sim.analysis import classify, poincare, spectra
from rod_rotor_sim.nodes import ros_params as RP
from rod_rotor_sim.nodes.common import DEFAULT_NAMESPACE, kv, run_node, to_stamp
from rod_rotor_sim.params.vocabulary import DISPLACEMENT_STATIONS, DOF_NAMES

DISPLACEMENT = [(s, ix, iy) for s, (ix, iy) in DISPLACEMENT_STATIONS.items()]

NODE_NAME = 'rotor_analyzer'
ORDERS = (0.5, 1.0, 2.0)
ORDER_NAMES = [f'{axis}_{o:g}X' for axis in 'xy' for o in ORDERS]
MIN_WINDOW_REVS = 4
MAX_PERIOD = 8
# Order fits and the classifier's spectral test need only low orders: feed them every d-th
# sample, keeping at least this many samples per revolution (cost grows with the record).
ANALYSIS_SAMPLES_PER_REV = 64


def parse_waveform(msg: PointCloud2) -> dict[str, np.ndarray]:
    """Columns of a waveform block by field name (float64 views into the message data)."""
    n = msg.width * msg.height
    nf = msg.point_step // 8
    data = np.frombuffer(bytes(msg.data), dtype='>f8' if msg.is_bigendian else '<f8')
    data = data.reshape(n, nf)
    return {f.name: data[:, f.offset // 8] for f in msg.fields}


class Window:
    """Sliding window of waveform samples plus the per-revolution history of one operating
    point.  ``reset()`` starts a new operating point."""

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

        qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(PointCloud2, 'waveform', self._on_waveform, qos)
        self.pub_poincare = self.create_publisher(PointStamped, 'analysis/poincare', 100)
        self.pub_spec = {s: self.create_publisher(JointState, f'analysis/{s}/spectrum', 10)
                         for s, _, _ in DISPLACEMENT}
        self.pub_orders = {s: self.create_publisher(JointState, f'analysis/{s}/orders', 10)
                           for s, _, _ in DISPLACEMENT}
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 50)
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
        if self.last_t is not None:
            if t[0] <= self.last_t:
                self.stats['late_blocks'] += 1        # already superseded by newer samples
                return
            if t[0] - self.last_t > 1.5 * max(dt, self.dt or dt):
                self.stats['gaps'] += 1
                self._restart('gap in the samples (dropped block)')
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
        self._sections(prev, t, angle, q, bool(np.any(contact > 0.5)))
        if self.revs_since >= self.values['spectrum_every_revs']:
            self.revs_since = 0
            self._analyse()
        self.compute_s += time.perf_counter() - t0

    def _sections(self, prev, t, angle, q, contact: bool) -> None:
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
            return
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
