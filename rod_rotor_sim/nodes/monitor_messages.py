"""Alarm records -> ROS messages (message packages only, no rclpy node): what the ``monitor``
node publishes and what the offline scenario engine writes into its MCAP files.

:func:`to_messages` turns the :class:`~rod_rotor_sim.analysis.alarms.AlarmRecord` of one trend
point into ``(topic, DiagnosticArray)`` pairs: ``analysis/alarms`` (relative to the rig's
namespace; ``/rotor/analysis/alarms`` by default) and the mirror on ``/diagnostics``.  One status
per channel and one per station's vote: level OK, WARN (alert), ERROR (danger) or STALE (not
OK), stamped with the trend point's simulation time.
"""
from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from rod_rotor_sim.analysis.alarms import MEASUREMENTS, AlarmRecord
from rod_rotor_sim.nodes.common import to_stamp

ALARMS_TOPIC = 'analysis/alarms'
DIAGNOSTICS_TOPIC = '/diagnostics'
LEVEL = {'ok': DiagnosticStatus.OK, 'alert': DiagnosticStatus.WARN,
         'danger': DiagnosticStatus.ERROR, 'not_ok': DiagnosticStatus.STALE}
#: DiagnosticStatus level (bytes, as rosidl reads them back) -> record level
LEVEL_NAME = {int.from_bytes(v, 'little') if isinstance(v, bytes) else int(v): k
              for k, v in LEVEL.items()}


def status_name(node_fqn: str, station: str, channel: str) -> str:
    """``<node>: <station> <channel>`` (channel X, Y or voted): the status names readers key on."""
    return f'{node_fqn}: {station} {channel}'


def _kv(key, value) -> KeyValue:
    if isinstance(value, float):
        value = 'nan' if math.isnan(value) else f'{value:.6g}'
    return KeyValue(key=key, value=str(value))


def to_status(rec: AlarmRecord, node_fqn: str) -> DiagnosticStatus:
    """One record as a DiagnosticStatus: the level, a one-line message and key/values
    (``level``, ``station``, ``channel``, ``t_sim_s``, ``speed_rpm``, per measurement its state,
    value and setpoints in um, or the vector ratio, ``not_ok``, ``latched``).
    """
    values = [_kv('level', rec.level), _kv('station', rec.station), _kv('channel', rec.channel),
              _kv('t_sim_s', rec.t), _kv('speed_rpm', rec.speed_rpm)]
    for m in MEASUREMENTS:
        values.append(_kv(f'{m}.state', rec.asserted.get(m, 'ok')))
        v = rec.values.get(m)
        if v is not None:
            scale = 1.0 if m == 'vector' else 1e6
            unit = '' if m == 'vector' else '_um'
            values.append(_kv(f'{m}.value{unit}', v * scale))
            a, d = rec.setpoints[m]
            values.append(_kv(f'{m}.alert{unit}', a * scale))
            values.append(_kv(f'{m}.danger{unit}', d * scale))
    values += [_kv('not_ok', rec.not_ok), _kv('latched', str(rec.latched).lower())]
    name = status_name(node_fqn, rec.station, rec.channel)
    return DiagnosticStatus(level=LEVEL[rec.level], name=name,
                            message=rec.message, hardware_id=rec.station, values=values)


def to_messages(records: list[AlarmRecord], node_fqn: str) -> list[tuple[str, DiagnosticArray]]:
    """``[(topic, msg)]`` for the records of one trend point (one station): the alarm topic
    (relative ``analysis/alarms``) and ``/diagnostics``, both stamped with the records'
    simulation time.  Empty records: nothing.
    """
    if not records:
        return []
    out = []
    for topic in (ALARMS_TOPIC, DIAGNOSTICS_TOPIC):
        arr = DiagnosticArray(status=[to_status(r, node_fqn) for r in records])
        arr.header.stamp = to_stamp(max(r.t for r in records))
        out.append((topic, arr))
    return out


class ChangeGate:
    """Which trend points' records to publish: every change of a station's states (level or
    asserted alarms of any channel), else one heartbeat per ``heartbeat_s`` of simulation time
    per station (a trend point per revolution and station would put ~140 status arrays a second
    on /diagnostics at 2142 rpm).  A change is published at the trend point where it happens, so
    detection delays read from the file keep the trend's resolution.
    """

    def __init__(self, heartbeat_s: float = 0.5):
        self.heartbeat_s = float(heartbeat_s)
        self.last: dict[str, tuple] = {}      # station -> (t, state key)

    def __call__(self, records: list[AlarmRecord]) -> bool:
        if not records:
            return False
        station, t = records[0].station, records[0].t
        key = tuple((r.channel, r.level, tuple(sorted(r.asserted.items()))) for r in records)
        prev = self.last.get(station)
        if prev is not None and prev[1] == key and prev[0] <= t < prev[0] + self.heartbeat_s:
            return False
        self.last[station] = (t, key)
        return True


_LEVEL_BYTE = {k: int.from_bytes(v, 'little') if isinstance(v, bytes) else int(v)
               for k, v in LEVEL.items()}


def _text(value) -> str:
    """A key/value's value as :func:`_kv` writes it."""
    if isinstance(value, float):
        return 'nan' if math.isnan(value) else f'{value:.6g}'
    return str(value)


def status_values(rec: AlarmRecord, node_fqn: str) -> tuple:
    """(level, name, message, hardware_id, [(key, value)]) of :func:`to_status`, as text."""
    values = [('level', rec.level), ('station', rec.station), ('channel', rec.channel),
              ('t_sim_s', _text(rec.t)), ('speed_rpm', _text(rec.speed_rpm))]
    for m in MEASUREMENTS:
        values.append((f'{m}.state', str(rec.asserted.get(m, 'ok'))))
        v = rec.values.get(m)
        if v is not None:
            if m == 'vector':
                a, d = rec.setpoints[m]
                values += [('vector.value', _text(v * 1.0)), ('vector.alert', _text(a * 1.0)),
                           ('vector.danger', _text(d * 1.0))]
            else:
                a, d = rec.setpoints[m]
                values += [(f'{m}.value_um', _text(v * 1e6)), (f'{m}.alert_um', _text(a * 1e6)),
                           (f'{m}.danger_um', _text(d * 1e6))]
    values += [('not_ok', _text(rec.not_ok)), ('latched', str(rec.latched).lower())]
    return (_LEVEL_BYTE[rec.level], status_name(node_fqn, rec.station, rec.channel),
            rec.message, str(rec.station), values)


def to_cdr(records: list[AlarmRecord], node_fqn: str) -> list[tuple[str, bytes]]:
    """:func:`to_messages` serialised (the same bytes as rclpy's serializer; test_cdr): both
    topics carry one message, encoded once (``nodes/cdr.diagnostic_array``).
    """
    if not records:
        return []
    from rod_rotor_sim._stamps import stamp_parts
    from rod_rotor_sim.nodes import cdr
    sec, nsec = stamp_parts(max(r.t for r in records))
    raw = cdr.diagnostic_array(sec, nsec, [status_values(r, node_fqn) for r in records])
    return [(ALARMS_TOPIC, raw), (DIAGNOSTICS_TOPIC, raw)]
