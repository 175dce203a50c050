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
        # one copy of the 32 KB of rows (tobytes and two concatenations made three)
        return b''.join((head, memoryview(rows).cast('B'), b'\x01'))       # is_dense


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


# ---------------------------------------------------------------------------------------------
# Added for the offline engine's analyzer child (issue 18): the alarm monitor's and the
# analyzer's DiagnosticArrays (built as rclpy objects and serialised they cost ~0.3 CPU-s per
# demo), and JointStates whose layout repeats (the trends: one template per station).

_PAD = (b'', b'\x00', b'\x00\x00', b'\x00\x00\x00')
_CDR_STRINGS: dict[str, bytes] = {}
_CDR_STRINGS_MAX = 4096


def _cdr_string(s: str) -> bytes:
    """A CDR string without its alignment: uint32 length (with the NUL), UTF-8, NUL."""
    raw = _CDR_STRINGS.get(s)
    if raw is None:
        b = s.encode('utf-8')
        raw = _U32.pack(len(b) + 1) + b + b'\x00'
        if len(_CDR_STRINGS) < _CDR_STRINGS_MAX:     # keys and names repeat, values less
            _CDR_STRINGS[s] = raw
    return raw


def diagnostic_array(sec: int, nanosec: int, statuses, frame_id: str = '') -> bytes:
    """``diagnostic_msgs/DiagnosticArray``: ``statuses`` [(level (int 0..3), name, message,
    hardware_id, [(key, value)])], every text a str.
    """
    buf = bytearray(ENCAPSULATION_LE)
    buf += _STAMP.pack(sec, nanosec)
    buf += _cdr_string(frame_id)
    pad, string, u32 = _PAD, _cdr_string, _U32.pack
    buf += pad[-len(buf) & 3]               # (len - 4) and len have the same remainder mod 4
    buf += u32(len(statuses))
    for level, name, message, hardware_id, values in statuses:
        buf.append(level)                   # byte: no alignment
        buf += pad[-len(buf) & 3]
        buf += string(name)
        buf += pad[-len(buf) & 3]
        buf += string(message)
        buf += pad[-len(buf) & 3]
        buf += string(hardware_id)
        buf += pad[-len(buf) & 3]
        buf += u32(len(values))
        for key, value in values:
            buf += pad[-len(buf) & 3]
            buf += string(key)
            buf += pad[-len(buf) & 3]
            buf += string(value)
    return bytes(buf)


class JointStateEncoder:
    """``sensor_msgs/JointState`` messages of repeating layouts (frame id, names, sequence
    lengths): everything but the stamp and the numbers is written once per layout; the same
    bytes as :func:`joint_state`.
    """

    def __init__(self):
        self._layouts: dict[tuple, tuple] = {}

    def _layout(self, key):
        frame_id, names, n_pos, n_vel, n_eff = key
        w = CdrWriter()
        w.header(0, 0, frame_id)
        w.strings(names)
        parts = []
        for n in (n_pos, n_vel, n_eff):
            w.u32(n)
            w.align(8)
            parts.append(bytes(w.buf))
            w.buf = bytearray(len(w.buf) + 8 * n)      # (only the length matters from here)
        head = parts[0]
        # the bytes between the sequences' data: their length fields and padding
        mid = [parts[i][len(parts[i - 1]) + 8 * n:]
               for i, n in ((1, n_pos), (2, n_vel))]
        lay = (head, mid[0], mid[1], struct.Struct(f'<{n_pos}d'),
               struct.Struct(f'<{n_vel}d'), struct.Struct(f'<{n_eff}d'))
        self._layouts[key] = lay
        return lay

    def encode(self, sec: int, nanosec: int, frame_id: str, names, position, velocity,
               effort) -> bytes:
        """One message (``names`` a list or tuple of str; the numbers sequences of float)."""
        key = (frame_id, tuple(names), len(position), len(velocity), len(effort))
        lay = self._layouts.get(key)
        if lay is None:
            lay = self._layout(key)
        head, mid1, mid2, p, v, e = lay
        out = bytearray(head)
        _STAMP.pack_into(out, 4, sec, nanosec)
        out += p.pack(*position)
        out += mid1
        out += v.pack(*velocity)
        out += mid2
        out += e.pack(*effort)
        return bytes(out)
