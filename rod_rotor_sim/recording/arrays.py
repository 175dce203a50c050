"""Blocks of serialized messages decoded as numpy arrays (no ROS, no per-message objects).

The readers of long logs (``plot``, ``mcap plot``, the summaries) take the rig's high-rate topics
a chunk at a time from :meth:`McapLog.blocks`: fixed-size ``geometry_msgs/Vector3Stamped`` (and
``PointStamped``, the same layout) rows as one ``(n, size)`` uint8 array, the simulator's
``waveform`` ``sensor_msgs/PointCloud2`` blocks of float64 rows.  Decoding them here costs a few
numpy operations per chunk instead of a Python object per message (mcap_ros2: ~20 us per
Vector3Stamped, ~150 us per waveform block); every other type goes through
:func:`generic_decoder`.

CDR (ROS 2, little endian, the only encoding ROS 2 writes on x86/ARM): a 4-byte encapsulation
header ``00 01 00 00``, then the fields in order, each aligned to its size counted from the
end of that header; a string is a uint32 length (with the NUL) and its bytes; a sequence a
uint32 count and its elements.  Anything else (big-endian CDR, another layout) is left to the
generic decoder, so a foreign log still reads, only slower.
"""
from __future__ import annotations

import struct

import numpy as np

ENCAPSULATION_LE = b'\x00\x01\x00\x00'
FLOAT64 = 8                     # sensor_msgs/PointField datatype
_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')


class NotThisLayout(ValueError):
    """The bytes are not the layout a fast decoder handles (use :func:`generic_decoder`)."""


def _align(pos: int, n: int) -> int:
    """``pos`` (counted from the end of the encapsulation header) rounded up to ``n``."""
    return pos + (-pos) % n


def stamps(rows: np.ndarray) -> np.ndarray:
    """``header.stamp`` [s] of serialized messages that start with a std_msgs/Header, from an
    ``(n, size)`` uint8 array: float64 seconds (sec + nanosec 1e-9).
    """
    sec = rows[:, 4:8].copy().view('<i4')[:, 0].astype(np.float64)
    nsec = rows[:, 8:12].copy().view('<u4')[:, 0].astype(np.float64)
    return sec + nsec * 1e-9


def stamps_ns(rows: np.ndarray) -> np.ndarray:
    """``header.stamp`` as int64 nanoseconds (exact) of rows as for :func:`stamps`."""
    sec = rows[:, 4:8].copy().view('<i4')[:, 0].astype(np.int64)
    nsec = rows[:, 8:12].copy().view('<u4')[:, 0].astype(np.int64)
    return sec * 1_000_000_000 + nsec


def frame_ids(rows: np.ndarray) -> np.ndarray:
    """``header.frame_id`` of serialized messages that start with a std_msgs/Header, from an
    ``(n, size)`` uint8 array: an object array of str.
    """
    n = len(rows)
    out = np.empty(n, object)
    strlen = rows[:, 12:16].copy().view('<u4')[:, 0].astype(np.int64)
    for ln in np.unique(strlen).tolist():
        m = strlen == ln
        k = max(ln - 1, 0)                  # without the NUL
        if k == 0 or 16 + k > rows.shape[1]:
            out[m] = ''
            continue
        raw = np.ascontiguousarray(rows[m, 16:16 + k]).view(f'S{k}')[:, 0]
        uniq, inv = np.unique(raw, return_inverse=True)
        names = np.array([u.decode('utf-8', 'replace') for u in uniq.tolist()], object)
        out[m] = names[inv]
    return out


def vector3_stamped(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(stamp [s] (n,), xyz (n, 3))`` of serialized Vector3Stamped / PointStamped rows.

    ``rows``: an ``(n, size)`` uint8 array (one serialized message per row, as
    :class:`~rod_rotor_sim.recording.reader.Block` gives fixed-size messages).  The frame id
    may differ in length from row to row (the padding before the doubles absorbs it): each
    distinct layout is read with one slice.  Raises :class:`NotThisLayout` for big-endian CDR.
    """
    rows = np.asarray(rows, np.uint8)
    n, size = rows.shape
    if n == 0:
        return np.zeros(0), np.zeros((0, 3))
    if np.any(rows[:, :4] != np.frombuffer(ENCAPSULATION_LE, np.uint8)):
        raise NotThisLayout('not little-endian CDR')
    strlen = rows[:, 12:16].copy().view('<u4')[:, 0].astype(np.int64)
    # the doubles start at the frame id's end, aligned to 8 from the encapsulation's end
    start = 4 + (12 + strlen + 7) // 8 * 8
    if np.any(start + 24 > size):
        raise NotThisLayout('rows too short for a Vector3Stamped')
    xyz = np.empty((n, 3))
    for s0 in np.unique(start).tolist():
        m = start == s0
        xyz[m] = rows[m, s0:s0 + 24].copy().view('<f8')
    return stamps(rows), xyz


def _string_end(b: bytes, p: int) -> int:
    """Offset after the CDR string whose uint32 length is at ``p`` (aligned already)."""
    (ln,) = _U32.unpack_from(b, p)
    if ln > len(b) - p - 4:
        raise struct.error('string past the end')
    return p + 4 + ln


def _joint_state_offsets(b: bytes):
    """``[(offset, count) of position, of velocity], structure regions`` of one serialized
    JointState (header, name[], position[], velocity[], ...): the regions are the byte ranges
    that do not hold values (frame id, names, counts and padding), which rows of one layout
    share.
    """
    p = _string_end(b, 12)                              # after stamp, frame id
    p = 4 + _align(p - 4, 4)
    (n_names,) = _U32.unpack_from(b, p)
    p += 4
    for _ in range(n_names):
        p = _string_end(b, 4 + _align(p - 4, 4))
    seqs, regions, start = [], [], 12
    for _ in range(2):                                  # position, velocity
        p = 4 + _align(p - 4, 4)
        (n,) = _U32.unpack_from(b, p)
        p += 4
        if n:
            p = 4 + _align(p - 4, 8)
        if p + 8 * n > len(b):
            raise struct.error('sequence past the end')
        seqs.append((p, n))
        regions.append((start, p))
        p += 8 * n
        start = p
    return seqs, regions


def joint_states(payloads) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(header stamp [s], position[0], velocity[0])`` of serialized sensor_msgs/JointState
    messages (NaN where a sequence is empty): the simulator's ``speed`` topic (shaft angle
    [rad], speed [rad/s]).  ``payloads`` as a Block's; rows of one layout are read with one
    slice each, others one by one with :mod:`struct` (no message objects either way).
    Raises :class:`NotThisLayout` for big-endian CDR or a message that does not parse.
    """
    rows = _rows(payloads)
    if not len(rows):
        return np.zeros(0), np.zeros(0), np.zeros(0)
    try:
        if isinstance(payloads, np.ndarray):
            b0 = payloads[0].tobytes()
            if b0[:4] != ENCAPSULATION_LE:
                raise NotThisLayout('not little-endian CDR')
            seqs, regions = _joint_state_offsets(b0)
            same = np.ones(len(payloads), bool)
            for lo, hi in regions:
                same &= np.all(payloads[:, lo:hi] == payloads[0, lo:hi], axis=1)
            if same.all():
                def col(at, n):
                    if not n:
                        return np.full(len(payloads), np.nan)
                    return payloads[:, at:at + 8].copy().view('<f8')[:, 0]
                return (stamps(payloads),) + tuple(col(at, n) for at, n in seqs)
        out = np.empty((len(rows), 3))
        for i, r in enumerate(rows):
            b = bytes(r)
            if b[:4] != ENCAPSULATION_LE:
                raise NotThisLayout('not little-endian CDR')
            seqs, _ = _joint_state_offsets(b)
            sec, nsec = struct.unpack_from('<iI', b, 4)
            out[i, 0] = sec + nsec * 1e-9
            for j, (at, n) in enumerate(seqs):
                out[i, j + 1] = struct.unpack_from('<d', b, at)[0] if n else np.nan
        return out[:, 0], out[:, 1], out[:, 2]
    except (struct.error, IndexError) as exc:
        raise NotThisLayout(f'not a JointState ({exc})') from None


def time_references(payloads) -> tuple[np.ndarray, np.ndarray]:
    """``(header stamp [s], time_ref [s])`` of serialized sensor_msgs/TimeReference messages
    (the simulator's ``keyphasor``: time_ref is the key pulse's instant).  The ``source``
    string after them may differ in length from message to message (a list of payloads):
    read one by one with :mod:`struct`.  Raises :class:`NotThisLayout` for big-endian CDR.
    """
    rows = _rows(payloads)
    out = np.empty((len(rows), 2))
    try:
        for i, r in enumerate(rows):
            b = bytes(r[:512]) if len(r) > 512 else bytes(r)
            if b[:4] != ENCAPSULATION_LE:
                raise NotThisLayout('not little-endian CDR')
            sec, nsec, ln = struct.unpack_from('<iII', b, 4)
            p = 4 + _align(12 + ln - 4 + 4, 4)           # after the frame id, aligned to 4
            rs, rn = struct.unpack_from('<iI', b, p)
            out[i] = (sec + nsec * 1e-9, rs + rn * 1e-9)
    except struct.error as exc:
        raise NotThisLayout(f'not a TimeReference ({exc})') from None
    return out[:, 0], out[:, 1]


def _rows(payloads) -> list:
    """A Block's payloads as a sequence of rows (the array's rows are views)."""
    return payloads if not isinstance(payloads, np.ndarray) else list(payloads)


class PointCloudLayout:
    """The part of a PointCloud2 that stays the same from block to block of a topic: field
    names and layout, and where the data start (for a given frame id length).
    """

    __slots__ = ('names', 'fields_bytes', 'fields_at', 'data_at', 'float64_rows')

    def __init__(self, names, fields_bytes, fields_at, data_at, float64_rows):
        self.names = names
        self.fields_bytes = fields_bytes      # bytes from the field count to the data length
        self.fields_at = fields_at            # their offset in the message
        self.data_at = data_at                # offset of the data sequence's length
        self.float64_rows = float64_rows      # this project's layout: float64 fields, packed


def point_cloud_layout(msg) -> tuple[PointCloudLayout, int, int]:
    """Parse one serialized PointCloud2 (bytes-like): ``(layout, height * width, point_step)``.

    Raises :class:`NotThisLayout` for big-endian CDR or a message that does not parse.
    """
    b = bytes(msg[:4096]) if len(msg) > 4096 else bytes(msg)
    try:
        if b[:4] != ENCAPSULATION_LE:
            raise NotThisLayout('not little-endian CDR')
        p = 12                                          # after stamp sec, nanosec
        (slen,) = _U32.unpack_from(b, p)
        p = 4 + _align(p - 4 + 4 + slen, 4)
        height, width = struct.unpack_from('<II', b, p)
        p += 8
        fields_at = p
        (nf,) = _U32.unpack_from(b, p)
        p += 4
        names, offsets, types, counts = [], [], [], []
        for _ in range(nf):
            (ln,) = _U32.unpack_from(b, p)
            names.append(b[p + 4:p + 4 + ln - 1].decode('utf-8', 'replace'))
            p = 4 + _align(p - 4 + 4 + ln, 4)
            off, dtype = struct.unpack_from('<IB', b, p)
            p = 4 + _align(p - 4 + 5, 4)
            (cnt,) = _U32.unpack_from(b, p)
            p += 4
            offsets.append(off)
            types.append(dtype)
            counts.append(cnt)
        big = b[p]
        p = 4 + _align(p - 4 + 1, 4)
        point_step, _row_step = struct.unpack_from('<II', b, p)
        p += 8
        data_at = p
    except (struct.error, IndexError) as exc:
        raise NotThisLayout(f'not a PointCloud2 ({exc})') from None
    rows_ok = (not big and point_step == 8 * nf and offsets == [8 * i for i in range(nf)]
               and all(t == FLOAT64 for t in types) and all(c == 1 for c in counts))
    layout = PointCloudLayout(names, b[fields_at:data_at - 8], fields_at, data_at, rows_ok)
    return layout, height * width, point_step


def waveform_rows(payloads, cache: dict | None = None):
    """Float64 rows of the rig's waveform blocks (PointCloud2, one float64 per field).

    ``payloads``: a Block's payloads (an ``(n, size)`` uint8 array or a list of bytes-like).
    Returns ``(names, data (rows, fields), header stamps [s] of the blocks)``; blocks whose
    layout differs from the first one (other fields) are skipped, as are blocks not in this
    project's layout.  ``cache`` (a dict kept by the caller per topic) keeps the parsed layout,
    so most blocks are read with one comparison of their field description.
    """
    cache = {} if cache is None else cache
    blocks, stamp_list = [], []
    names = cache.get('names')
    items = payloads if not isinstance(payloads, np.ndarray) else None
    if isinstance(payloads, np.ndarray) and len(payloads):
        # one size: one layout for all if their field descriptions match the first's
        lay, count, step = _layout(payloads[0], cache)
        if lay is not None and lay.float64_rows and (names is None or lay.names == names):
            a, b = lay.fields_at, lay.fields_at + len(lay.fields_bytes)
            same = np.all(payloads[:, a:b] == payloads[0, a:b], axis=1)
            if same.all():
                nf = len(lay.names)
                d0 = lay.data_at + 4
                data = payloads[:, d0:d0 + count * step].copy().view('<f8')
                cache['names'] = lay.names
                return lay.names, data.reshape(-1, nf), stamps(payloads)
        items = [payloads[i] for i in range(len(payloads))]
    for msg in items or []:
        lay, count, step = _layout(msg, cache)
        if lay is None or not lay.float64_rows:
            continue
        if names is None:
            names = cache['names'] = lay.names
        if lay.names != names:
            continue
        d0 = lay.data_at + 4
        (dlen,) = _U32.unpack_from(bytes(msg[lay.data_at:d0]), 0)
        if dlen < count * step or d0 + count * step > len(msg):
            continue
        blocks.append(np.frombuffer(bytes(msg[d0:d0 + count * step]), '<f8').reshape(
            count, len(names)))
        raw = np.frombuffer(bytes(msg[:12]), np.uint8)[None, :]
        stamp_list.append(stamps(raw)[0])
    if not blocks:
        return names or [], np.zeros((0, len(names or []))), np.zeros(0)
    return names, np.vstack(blocks), np.asarray(stamp_list)


def waveform_columns(payloads, wanted, cache: dict | None = None):
    """Only the fields ``wanted`` (names) of the rig's waveform blocks: ``(names of the
    blocks, data (rows, len(wanted)) float64, NaN for a field the blocks lack, header stamps
    [s] of the blocks)``, as :func:`waveform_rows` would give them selected afterwards.

    Blocks of one size and layout (the rig's) are read through a strided view of the
    payloads: only the wanted columns' bytes are copied (5 of 16 fields for a display: a
    third of the copying of :func:`waveform_rows`).
    """
    cache = {} if cache is None else cache
    if isinstance(payloads, np.ndarray) and len(payloads) and payloads.flags.c_contiguous:
        names = cache.get('names')
        lay, count, step = _layout(payloads[0], cache)
        if lay is not None and lay.float64_rows and (names is None or lay.names == names):
            a, b = lay.fields_at, lay.fields_at + len(lay.fields_bytes)
            counts = payloads[:, a - 8:a].copy().view('<u4')      # height, width per block
            if (np.all(payloads[:, a:b] == payloads[0, a:b], axis=1).all()
                    and np.all(counts == counts[0])):
                nf = len(lay.names)
                n, size = payloads.shape
                view = np.ndarray((n, count, nf), '<f8', payloads, lay.data_at + 4,
                                  (size, 8 * nf, 8))
                out = np.empty((n, count, len(wanted)))
                have = [j for j, w in enumerate(wanted) if w in lay.names]
                src = [lay.names.index(wanted[j]) for j in have]
                if have == list(range(len(wanted))) and src == list(range(src[0],
                                                                          src[0] + len(src))):
                    out[...] = view[:, :, src[0]:src[0] + len(src)]     # one strided copy
                else:
                    out[...] = np.nan
                    for j, k in zip(have, src):
                        out[:, :, j] = view[:, :, k]
                out = out.reshape(n * count, len(wanted))
                cache['names'] = lay.names
                return lay.names, out, stamps(payloads)
    names, rows, st = waveform_rows(payloads, cache)
    out = np.full((len(rows), len(wanted)), np.nan)
    for j, w in enumerate(wanted):
        if w in names:
            out[:, j] = rows[:, names.index(w)]
    return names, out, st


def _layout(msg, cache):
    """(layout, rows, point_step) of one block, reusing the cached layout when its field
    description bytes are the same at the same place; (None, 0, 0) if it does not parse.
    """
    lay = cache.get('layout')
    if lay is not None:
        a = lay.fields_at
        if bytes(msg[a:a + len(lay.fields_bytes)]) == lay.fields_bytes:
            height, width = struct.unpack_from('<II', bytes(msg[a - 8:a]), 0)
            step = 8 * len(lay.names)
            return lay, height * width, step
    try:
        lay, count, step = point_cloud_layout(msg)
    except NotThisLayout:
        return None, 0, 0
    cache['layout'] = lay
    return lay, count, step


def parameter_value(pv):
    """Plain Python value of an rcl_interfaces/ParameterValue (decoded object).

    Here rather than in :mod:`.logs` (which gives it too), so that the displays' readers of
    the parameter declarations do not import that module.
    """
    t = pv.type
    return {1: pv.bool_value, 2: pv.integer_value, 3: pv.double_value, 4: pv.string_value,
            5: bytes(pv.byte_array_value), 6: list(pv.bool_array_value),
            7: list(pv.integer_array_value), 8: list(pv.double_array_value),
            9: list(pv.string_array_value)}.get(t)


def generic_decoder(schema, encoding: str = 'cdr'):
    """A ``bytes -> message object`` function for any ros2msg schema (mcap_ros2)."""
    from mcap_ros2.decoder import DecoderFactory
    return DecoderFactory().decoder_for(encoding, schema)


# ---------------------------------------------------------------- one message, no message object
# The scenario summary's readers of the few message types it decodes by the thousand
# (DiagnosticArray, JointState, TimeReference): plain tuples, ValueError on a message that does
# not parse (the caller falls back to mcap_ros2's decoder).


def _string(b: bytes, p: int) -> tuple[str, int]:
    """A CDR string at ``p`` (4-aligned from the encapsulation's end): (text, next offset)."""
    p += -(p - 4) & 3
    (n,) = _U32.unpack_from(b, p)
    if n <= 1:                          # serializers differ: '' is length 0 or 1
        return '', p + 4 + n
    end = p + 4 + n
    if end > len(b):
        raise ValueError('string past the end')
    return b[p + 4:end - 1].decode('utf-8'), end


def _header(b: bytes) -> tuple[int, int, int]:
    """(sec, nanosec, offset after the frame id) of a CDR LE message starting with a Header."""
    if b[:2] != b'\x00\x01':
        raise ValueError('not little-endian CDR')
    sec, nsec = _STAMP.unpack_from(b, 4)
    _frame, p = _string(b, 12)
    return sec, nsec, p


def diagnostic_array(b: bytes, keep=None):
    """(sec, nanosec, [(name, message, [(key, value)])]) of a DiagnosticArray (CDR LE); with
    ``keep(name)``, only those statuses (the others' values are stepped over, not decoded).
    """
    sec, nsec, p = _header(b)
    p += -(p - 4) & 3
    (n,) = _U32.unpack_from(b, p)
    p += 4
    out = []
    string = _string
    u32 = _U32.unpack_from
    size = len(b)
    for _ in range(n):
        p += 1                          # level (byte)
        name, p = string(b, p)
        message, p = string(b, p)
        _hw, p = string(b, p)
        p += -(p - 4) & 3
        (nv,) = u32(b, p)
        p += 4
        if keep is not None and not keep(name):
            for _ in range(2 * nv):
                p += -(p - 4) & 3
                p += 4 + u32(b, p)[0]
            if p > size:
                raise ValueError('string past the end')
            continue
        kvs = []
        for _ in range(nv):             # _string inlined: most of a summary's strings
            p += -(p - 4) & 3
            (k,) = u32(b, p)
            key = b[p + 4:p + 3 + k].decode('utf-8') if k > 1 else ''
            p += 4 + k
            p += -(p - 4) & 3
            (k,) = u32(b, p)
            value = b[p + 4:p + 3 + k].decode('utf-8') if k > 1 else ''
            p += 4 + k
            kvs.append((key, value))
        if p > size:
            raise ValueError('string past the end')
        out.append((name, message, kvs))
    return sec, nsec, out


def _f64s(b: bytes, p: int) -> tuple[list, int]:
    p += -(p - 4) & 3
    (n,) = _U32.unpack_from(b, p)
    p += 4
    if not n:
        return [], p
    p += -(p - 4) & 7                   # (aligned only when there is an element: mcap_ros2)
    if p + 8 * n > len(b):
        raise ValueError('sequence past the end')
    return np.frombuffer(b, '<f8', n, p).tolist(), p + 8 * n


def joint_state(b: bytes):
    """(sec, nanosec, names, position, velocity) of a JointState (CDR LE)."""
    sec, nsec, p = _header(b)
    p += -(p - 4) & 3
    (n,) = _U32.unpack_from(b, p)
    p += 4
    names = []
    for _ in range(n):
        s, p = _string(b, p)
        names.append(s)
    pos, p = _f64s(b, p)
    vel, p = _f64s(b, p)
    _f64s(b, p)                         # effort: checked, not kept
    return sec, nsec, names, pos, vel


def time_reference(b: bytes):
    """(sec, nanosec, source) of a TimeReference (CDR LE)."""
    sec, nsec, p = _header(b)
    p += -(p - 4) & 3
    p += 8                              # time_ref
    source, _ = _string(b, p)
    return sec, nsec, source
