"""The simulator's messages, built from :mod:`rod_rotor_sim.nodes.sim_core` output.

Message types only (no rclpy node): the live ``rotor_simulator`` publishes these and the offline
scenario back-end serialises the same objects into its MCAP, so both carry identical topics,
types, frame ids, stamps and values.  The 1 kHz Vector3Stamped topics are encoded in bulk by
:class:`~rod_rotor_sim.nodes.fast_publish.Vector3StampedEncoder` (tested byte for byte against
rclpy's serializer) from :func:`grid_streams`.
"""
from __future__ import annotations

import array
import math
import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, PointCloud2, PointField, TimeReference

from rod_rotor_sim._stamps import stamp_parts
from rod_rotor_sim.nodes.common import kv, to_stamp
from rod_rotor_sim.nodes.sim_core import (BEARINGS, DISPLACEMENT, GRID_ANGLE, GRID_HOUSING,
                                          GRID_RPM, SWING, WAVEFORM_FIELDS)


def waveform_fields() -> list[PointField]:
    return [PointField(name=n, offset=8 * i, datatype=PointField.FLOAT64, count=1)
            for i, n in enumerate(WAVEFORM_FIELDS)]


def waveform_msg(rows: np.ndarray) -> PointCloud2:
    """One ``waveform`` block: rows (n, 16) in WAVEFORM_FIELDS order; stamp = first sample."""
    msg = PointCloud2()
    msg.header.stamp = to_stamp(float(rows[0, 0]))
    msg.header.frame_id = 'rotor'
    msg.height, msg.width = 1, len(rows)
    msg.fields = waveform_fields()
    msg.is_bigendian = sys.byteorder == 'big'
    msg.point_step = 8 * len(WAVEFORM_FIELDS)
    msg.row_step = msg.point_step * len(rows)
    msg.is_dense = True
    msg.data = array.array('B', np.ascontiguousarray(rows, dtype=np.float64).tobytes())
    return msg


def keyphasor_msg(t_key: float, rev: int) -> TimeReference:
    """The once-per-revolution mark crossing at ``t_key`` [s]; ``source`` = revolution."""
    msg = TimeReference()
    msg.header.stamp = to_stamp(t_key)
    msg.header.frame_id = 'shaft'
    msg.time_ref = to_stamp(t_key)
    msg.source = str(rev)
    return msg


def speed_msg(t: float, angle_rad: float, rpm: float) -> JointState:
    """``speed``: position = continuous shaft angle [rad], velocity = speed [rad/s]."""
    js = JointState(name=['shaft'], position=[angle_rad], velocity=[rpm * math.pi / 30.0])
    js.header.stamp.sec, js.header.stamp.nanosec = stamp_parts(t)
    js.header.frame_id = 'shaft'
    return js


def clock_msg(t: float) -> Clock:
    return Clock(clock=to_stamp(t))


def diagnostic_array(t: float, statuses, node_fqn: str) -> DiagnosticArray:
    """A /diagnostics array of :class:`~rod_rotor_sim.nodes.sim_core.Status` records, the
    status names ``<node_fqn>: <name>``.
    """
    arr = DiagnosticArray()
    arr.header.stamp = to_stamp(t)
    arr.status = [DiagnosticStatus(level=bytes([s.level]), name=f'{node_fqn}: {s.name}',
                                   hardware_id=node_fqn, message=s.message,
                                   values=[kv(k, v) for k, v in s.values.items()])
                  for s in statuses]
    return arr


def grid_streams(out, encoders: dict, wanted=lambda topic: True, zero_voltage=None,
                 arrays: bool = False):
    """The 1 kHz topics of one core output as (relative topic, encoded CDR) pairs in publish
    order: displacements, swings, probes (and, with pedestals, the housings' velocities [m/s]).
    ``encoders`` caches one encoder per frame id;
    ``wanted(topic)`` skips topics nobody listens to; ``zero_voltage`` per bearing [V];
    ``arrays``: each topic's messages as one (n, size) uint8 array (``encode_array``, the
    offline writer's ``write_interleaved``) instead of a list of bytes.
    """
    from rod_rotor_sim.nodes.fast_publish import Vector3StampedEncoder, split_stamps

    def enc(frame_id):
        if frame_id not in encoders:
            encoders[frame_id] = Vector3StampedEncoder(frame_id)
        e = encoders[frame_id]
        return _ArrayEncode(e) if arrays else e
    sec, nsec = split_stamps(out.t_grid)
    yg = out.grid
    streams = []
    for kind, layout in (('displacement', DISPLACEMENT), ('swing', SWING)):
        for s, ix, iy in layout:
            topic = f'{s}/{kind}'
            if wanted(topic):
                streams.append((topic, enc(s).encode(sec, nsec, yg[:, ix], yg[:, iy])))
    for s, _, _ in BEARINGS:
        topic = f'{s}/probes'
        if wanted(topic):
            vx, vy = out.volts[s]
            data = enc(topic).encode(sec, nsec, vx, vy, zero_voltage[s])
            streams.append((topic, data))
    for k, (s, _, _) in enumerate(BEARINGS if yg.shape[1] > GRID_HOUSING else ()):
        topic = f'{s}/housing_velocity'          # support.model = pedestal only
        if wanted(topic):
            c = GRID_HOUSING + 2 * k
            data = enc(f'{s}_housing').encode(sec, nsec, yg[:, c], yg[:, c + 1])
            streams.append((topic, data))
    return streams


class _ArrayEncode:
    """An encoder whose ``encode`` is its ``encode_array`` (grid_streams' ``arrays``)."""

    def __init__(self, encoder):
        self.encode = encoder.encode_array


def speed_samples(out) -> list[tuple[int, JointState]]:
    """(grid index, ``speed`` message) of the samples due in one core output."""
    return [(int(k), speed_msg(float(out.t_grid[k]), float(out.grid[k, GRID_ANGLE]),
                               float(out.grid[k, GRID_RPM]))) for k in out.speed_rows]


# -- the same messages as pre-serialised CDR (nodes/cdr.py: byte for byte what rclpy's
# serialiser writes for the typed builders above, test/test_cdr.py), for
# ``Publisher.publish(bytes)``: building and converting a typed message costs 15-140 us per
# message from Python, which at real_time_factor 30 is most of the live node's time

def keyphasor_cdr(t_key: float, rev: int) -> bytes:
    """:func:`keyphasor_msg`, serialised."""
    from rod_rotor_sim.nodes import cdr
    sec, nsec = stamp_parts(t_key)
    return cdr.time_reference(sec, nsec, 'shaft', sec, nsec, str(rev))


def clock_cdr(t: float) -> bytes:
    """:func:`clock_msg`, serialised."""
    from rod_rotor_sim.nodes import cdr
    return cdr.clock(*stamp_parts(t))


def speed_samples_cdr(out) -> list[tuple[int, bytes]]:
    """:func:`speed_samples`, serialised: (grid index, ``speed`` CDR)."""
    rows = out.speed_rows.tolist()
    t = out.t_grid[out.speed_rows].tolist()
    angle = out.grid[out.speed_rows, GRID_ANGLE].tolist()
    rpm = out.grid[out.speed_rows, GRID_RPM].tolist()
    return [(k, _speed_cdr(tk, a, r)) for k, tk, a, r in zip(rows, t, angle, rpm)]


def _speed_template():
    """The ``speed`` message's CDR with the stamp and the two values as holes: (template,
    offset of position[0], offset of velocity[0]); ``cdr.joint_state`` writes it, sentinel
    values locate the holes (the layout is fixed: one name, one position, one velocity).
    """
    import struct

    from rod_rotor_sim.nodes import cdr
    a, b = struct.pack('<d', 1.0 / 3.0), struct.pack('<d', -2.0 / 7.0)
    tpl = cdr.joint_state(0, 0, 'shaft', _SHAFT, [1.0 / 3.0], [-2.0 / 7.0], ())
    return tpl, tpl.index(a), tpl.index(b)


_SHAFT = ('shaft',)
_SPEED: list = []


def _speed_cdr(t: float, angle_rad: float, rpm: float) -> bytes:
    """:func:`speed_msg`, serialised (the template of :func:`_speed_template`)."""
    import struct
    if not _SPEED:
        _SPEED.extend(_speed_template())
    tpl, i_pos, i_vel = _SPEED
    buf = bytearray(tpl)
    struct.pack_into('<iI', buf, 4, *stamp_parts(t))
    struct.pack_into('<d', buf, i_pos, angle_rad)
    struct.pack_into('<d', buf, i_vel, rpm * math.pi / 30.0)
    return bytes(buf)


class WaveformCdr:
    """:func:`waveform_msg`, serialised (one :class:`~rod_rotor_sim.nodes.cdr.WaveformEncoder`
    header template per block width).
    """

    def __init__(self):
        from rod_rotor_sim.nodes.cdr import WaveformEncoder
        self._enc = WaveformEncoder(WAVEFORM_FIELDS)

    def __call__(self, rows: np.ndarray) -> bytes:
        return self._enc.encode(*stamp_parts(float(rows[0, 0])), rows)
