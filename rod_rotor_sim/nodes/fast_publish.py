"""Vectorised CDR encoders for the simulator's high-rate sample topics.

The live simulator publishes ~8,500 ``geometry_msgs/Vector3Stamped`` messages per second at the
default 1 kHz grid.  Publishing a Python message object makes rclpy convert it field by field
into a C struct and then serialise it (tens of microseconds per message from Python).
``rclpy.publisher.Publisher.publish`` also accepts ``bytes``: an already serialised CDR
message, handed to the middleware as is (``publish_raw``).  :class:`Vector3StampedEncoder`
builds those bytes for a whole block of samples with numpy (one structured array per topic and
block), so per message only the publish call itself remains.  Subscribers receive ordinary
``Vector3Stamped`` messages: the bytes are exactly what the middleware's own serialiser writes
(test_fast_publish checks decode equality and byte equality against
``rclpy.serialization.serialize_message``).

Wire format (ROS 2 CDR, little endian, encapsulation ``00 01 00 00``; alignment counted from
the end of the 4-byte encapsulation header)::

    int32 stamp.sec | uint32 stamp.nanosec | uint32 len(frame_id)+1 | frame_id NUL | pad to 8
    | float64 vector.x | float64 vector.y | float64 vector.z

No ROS import here: the module is plain numpy (its consumers pass the publishers in).
"""
from __future__ import annotations

import struct
import sys

import numpy as np

from rod_rotor_sim._stamps import stamps_parts

#: CDR encapsulation: representation id CDR_LE (0x0001), options 0
ENCAPSULATION_LE = b'\x00\x01\x00\x00'


class Vector3StampedEncoder:
    """Serialised ``Vector3Stamped`` messages of one fixed ``frame_id``, a block at a time."""

    def __init__(self, frame_id: str):
        if sys.byteorder != 'little':          # pragma: no cover - every ROS 2 tier-1 target
            raise RuntimeError('Vector3StampedEncoder writes CDR_LE on little-endian hosts')
        fid = frame_id.encode('utf-8') + b'\x00'
        body = 12 + len(fid)                   # sec, nanosec, string length, chars + NUL
        vec = body + (-body) % 8               # float64 alignment of the vector
        self.frame_id = frame_id
        self.size = 4 + vec + 24
        tpl = bytearray(self.size)
        tpl[0:4] = ENCAPSULATION_LE
        struct.pack_into('<I', tpl, 4 + 8, len(fid))
        tpl[4 + 12:4 + 12 + len(fid)] = fid
        self._template = bytes(tpl)
        self.dtype = np.dtype({'names': ['sec', 'nanosec', 'x', 'y', 'z'],
                               'formats': ['<i4', '<u4', '<f8', '<f8', '<f8'],
                               'offsets': [4, 8, 4 + vec, 4 + vec + 8, 4 + vec + 16],
                               'itemsize': self.size})

    def encode(self, sec, nanosec, x, y, z=0.0) -> list[bytes]:
        """One ``bytes`` message per sample; arguments are equal-length arrays (or scalars
        broadcast to them): stamp seconds and nanoseconds, vector components.
        """
        n = len(sec)
        arr = np.frombuffer(bytearray(self._template * n), dtype=self.dtype)
        arr['sec'] = sec
        arr['nanosec'] = nanosec
        arr['x'] = x
        arr['y'] = y
        arr['z'] = z
        raw = arr.tobytes()
        m = self.size
        return [raw[i:i + m] for i in range(0, n * m, m)]

    def encode_array(self, sec, nanosec, x, y, z=0.0) -> np.ndarray:
        """The same messages as :meth:`encode`, as one (n, size) ``uint8`` array (row i = message
        i), without making ``bytes`` objects: what ``Rosbag2McapWriter.write_batch`` takes.
        """
        n = len(sec)
        arr = np.empty(n, dtype=self.dtype)
        rows = arr.view(np.uint8).reshape(n, self.size)
        rows[:] = np.frombuffer(self._template, np.uint8)
        arr['sec'] = sec
        arr['nanosec'] = nanosec
        arr['x'] = x
        arr['y'] = y
        arr['z'] = z
        return rows


def split_stamps(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(sec, nanosec) of times ``t`` [s], rounded to the nanosecond exactly as the scalar
    :func:`rod_rotor_sim._stamps.stamp_parts` does per sample.
    """
    return stamps_parts(t)
