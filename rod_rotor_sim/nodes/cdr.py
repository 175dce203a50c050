"""Direct CDR encoders for the messages the offline scenario back-end writes most often.

Building an rclpy message object and serialising it costs 15-140 us per message from Python
(measured: ``waveform`` PointCloud2 140 us, JointState 27 us, Clock 9 us); the offline rig
writes ~30,000 of them per 45 s of demo.  These functions write the same bytes straight from the
numbers: ``sensor_msgs/JointState``, ``rosgraph_msgs/Clock``, ``sensor_msgs/TimeReference`` and
the rig's ``waveform`` PointCloud2 (``geometry_msgs/PointStamped`` has the layout of
Vector3Stamped: :class:`~rod_rotor_sim.nodes.fast_publish.Vector3StampedEncoder`).
test/test_cdr.py checks each against ``rclpy.serialization.serialize_message`` byte for byte
(alignment bytes, whose content CDR leaves unspecified, are zero here).

CDR (ROS 2, little endian): a 4-byte encapsulation header ``00 01 00 00``, then the fields in
order, each aligned to its size counted from the end of that header; strings are a uint32
length (with the NUL), the bytes and a NUL; sequences a uint32 count and the elements.  No ROS
import here.
"""
from __future__ import annotations

import struct

import numpy as np

from rod_rotor_sim.nodes.fast_publish import ENCAPSULATION_LE

_U32 = struct.Struct('<I')
_STRINGS: dict[tuple, bytes] = {}
_STAMP = struct.Struct('<iI')


class CdrWriter:
    """An append-only CDR_LE buffer (alignment from the end of the encapsulation header)."""

    __slots__ = ('buf',)

    def __init__(self):
        self.buf = bytearray(ENCAPSULATION_LE)

    def align(self, n: int) -> None:
        pad = (-(len(self.buf) - 4)) % n
        if pad:
            self.buf += bytes(pad)

    def u32(self, v: int) -> None:
        self.align(4)
        self.buf += _U32.pack(v)

    def stamp(self, sec: int, nanosec: int) -> None:
        self.align(4)
        self.buf += _STAMP.pack(sec, nanosec)

    def string(self, s: str) -> None:
        b = s.encode('utf-8')
        self.u32(len(b) + 1)
        self.buf += b
        self.buf += b'\x00'

    def strings(self, items) -> None:
        # a sequence of strings starts 4-aligned and its bytes do not depend on where: the
        # rig's few name lists (trend, orders) are encoded once
        key = tuple(items)
        raw = _STRINGS.get(key)
        if raw is None:
            w = CdrWriter()
            w.u32(len(key))
            for s in key:
                w.string(s)
            raw = _STRINGS[key] = bytes(w.buf[4:]) if len(_STRINGS) < 256 else None
            if raw is None:
                raw = bytes(w.buf[4:])
        self.align(4)
        self.buf += raw

    def f64s(self, values) -> None:
        a = np.asarray(values, dtype='<f8')
        self.u32(a.size)
        self.align(8)                  # as Fast CDR does: even for an empty sequence
        self.buf += a.tobytes()

    def header(self, sec: int, nanosec: int, frame_id: str) -> None:
        self.stamp(sec, nanosec)
        self.string(frame_id)

    def bytes(self) -> bytes:
        return bytes(self.buf)


def joint_state(sec: int, nanosec: int, frame_id: str, name, position, velocity,
                effort) -> bytes:
    """``sensor_msgs/JointState``."""
    w = CdrWriter()
    w.header(sec, nanosec, frame_id)
    w.strings(name)
    w.f64s(position)
    w.f64s(velocity)
    w.f64s(effort)
    return w.bytes()


def clock(sec: int, nanosec: int) -> bytes:
    """``rosgraph_msgs/Clock``."""
    return ENCAPSULATION_LE + _STAMP.pack(sec, nanosec)


def time_reference(sec: int, nanosec: int, frame_id: str, ref_sec: int, ref_nanosec: int,
                   source: str) -> bytes:
    """``sensor_msgs/TimeReference``."""
    w = CdrWriter()
    w.header(sec, nanosec, frame_id)
    w.stamp(ref_sec, ref_nanosec)
    w.string(source)
    return w.bytes()


class WaveformEncoder:
    """The rig's ``waveform`` PointCloud2 (frame ``rotor``, height 1, float64 fields
    ``fields``, little endian, dense): everything but the stamp, the width and the data is the
    same for every block, so it is written once per width.
    """

    def __init__(self, fields):
        self.fields = list(fields)
        self._prefix: dict[int, tuple[bytes, int]] = {}

    def _template(self, width: int):
        tpl = self._prefix.get(width)
        if tpl is None:
            w = CdrWriter()
            w.header(0, 0, 'rotor')
            w.u32(1)                                  # height
            w.u32(width)
            w.u32(len(self.fields))
            for i, name in enumerate(self.fields):
                w.string(name)
                w.u32(8 * i)                          # offset
                w.buf += b'\x08'                      # datatype FLOAT64
                w.u32(1)                              # count
            w.buf += b'\x00'                          # is_bigendian
            point_step = 8 * len(self.fields)
            w.u32(point_step)
            w.u32(point_step * width)
            w.u32(point_step * width)                 # len(data)
            tpl = self._prefix[width] = (bytes(w.buf), point_step)
        return tpl

    def encode(self, sec: int, nanosec: int, rows: np.ndarray) -> bytes:
        """One block: ``rows`` (width, len(fields)) float64."""
        rows = np.ascontiguousarray(rows, dtype='<f8')
        prefix, step = self._template(len(rows))
        if rows.shape[1] * 8 != step:
            raise ValueError(f'waveform rows have {rows.shape[1]} fields, want {step // 8}')
        head = bytearray(prefix)
        _STAMP.pack_into(head, 4, sec, nanosec)
        return bytes(head) + rows.tobytes() + b'\x01'       # is_dense


_POINT_PREFIX: dict[str, bytes] = {}
_XYZ = struct.Struct('<ddd')


def point_stamped(sec: int, nanosec: int, frame_id: str, x: float, y: float,
                  z: float = 0.0) -> bytes:
    """``geometry_msgs/PointStamped`` (and Vector3Stamped: the same layout)."""
    prefix = _POINT_PREFIX.get(frame_id)
    if prefix is None:
        w = CdrWriter()
        w.header(0, 0, frame_id)
        w.align(8)
        prefix = _POINT_PREFIX[frame_id] = bytes(w.buf)
    head = bytearray(prefix)
    _STAMP.pack_into(head, 4, sec, nanosec)
    return bytes(head) + _XYZ.pack(x, y, z)
