"""The analyzer's messages, built from :mod:`rod_rotor_sim.analysis.stream` results.

Message types only (no rclpy node): the live ``rotor_analyzer`` publishes these and the offline
scenario back-end records the same objects, so both carry identical topics, types, frame ids,
stamps and values (docs/NODES.md).
"""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import JointState

from rod_rotor_sim.analysis import stream
from rod_rotor_sim.nodes.common import kv, to_stamp

#: topic of each result type (relative to the node's namespace, or absolute)
POINCARE_TOPIC = 'analysis/poincare'
DIAGNOSTICS_TOPIC = '/diagnostics'
_LEVEL = {stream.OK: DiagnosticStatus.OK, stream.WARN: DiagnosticStatus.WARN,
          stream.ERROR: DiagnosticStatus.ERROR}


def spectrum_topic(station: str) -> str:
    return f'analysis/{station}/spectrum'


def orders_topic(station: str) -> str:
    return f'analysis/{station}/orders'


def trend_topic(station: str) -> str:
    return f'analysis/{station}/trend'


def output_topics() -> list[tuple[str, type]]:
    """(topic, message type) of every output, in the node's publisher order."""
    stations = [s for s, _, _ in stream.DISPLACEMENT]
    return ([(POINCARE_TOPIC, PointStamped)]
            + [(spectrum_topic(s), JointState) for s in stations]
            + [(orders_topic(s), JointState) for s in stations]
            + [(DIAGNOSTICS_TOPIC, DiagnosticArray)]
            + [(trend_topic(s), JointState) for s in stations])


def _joint_state(t: float, frame_id: str, name, position, velocity, effort) -> JointState:
    js = JointState(name=name, position=position, velocity=velocity, effort=effort)
    js.header.stamp, js.header.frame_id = to_stamp(t), frame_id
    return js


def status_msg(status: stream.Status, node_fqn: str) -> DiagnosticStatus:
    """A :class:`rod_rotor_sim.analysis.stream.Status` as ``'<node>: <suffix>'``."""
    return DiagnosticStatus(level=_LEVEL[status.level], name=f'{node_fqn}: {status.suffix}',
                            hardware_id=node_fqn, message=status.message,
                            values=[kv(k, v) for k, v in status.values])


def to_message(result, node_fqn: str) -> tuple[str, object]:
    """(topic, message) of one result (see :func:`to_messages`)."""
    if isinstance(result, stream.PoincarePoint):
        msg = PointStamped()
        msg.header.stamp = to_stamp(result.t)
        msg.header.frame_id = result.station
        msg.point.x, msg.point.y = result.x, result.y
        return POINCARE_TOPIC, msg
    if isinstance(result, stream.Trend):
        return trend_topic(result.station), _joint_state(
            result.t, result.station, result.names, result.position, result.velocity,
            result.effort)
    if isinstance(result, stream.Spectrum):
        return spectrum_topic(result.station), _joint_state(
            result.t, result.station, [], result.freq_hz, result.orders, result.amp)
    if isinstance(result, stream.OrderFit):
        return orders_topic(result.station), _joint_state(
            result.t, result.station, result.names, result.amp, result.phase_deg, result.order)
    if isinstance(result, stream.MotionReport):
        arr = DiagnosticArray(status=[status_msg(s, node_fqn) for s in result.statuses])
        arr.header.stamp = to_stamp(result.t)
        return DIAGNOSTICS_TOPIC, arr
    raise TypeError(f'not an analyzer result: {type(result).__name__}')


def to_messages(results, node_fqn: str) -> list[tuple[str, object]]:
    """(topic relative to the node's namespace or absolute '/diagnostics', message) per
    result, in order -- what the node publishes and what the offline engine records.
    ``node_fqn``: the analyzer's fully qualified name (``/rotor/rotor_analyzer``), which names
    its diagnostic statuses.
    """
    return [to_message(r, node_fqn) for r in results]


_LEVEL_BYTE = {k: int.from_bytes(v, 'little') if isinstance(v, bytes) else int(v)
               for k, v in _LEVEL.items()}


def _text(value) -> str:
    """A key/value's value as ``nodes/common.kv`` writes it."""
    return f'{value:.6g}' if isinstance(value, float) else str(value)


def motion_report_cdr(result: stream.MotionReport, node_fqn: str) -> bytes:
    """The ``/diagnostics`` message of :func:`to_message` for a MotionReport, serialised
    directly (the same bytes as rclpy's serializer; test_cdr).
    """
    from rod_rotor_sim._stamps import stamp_parts
    from rod_rotor_sim.nodes import cdr
    sec, nsec = stamp_parts(result.t)
    return cdr.diagnostic_array(sec, nsec, [
        (_LEVEL_BYTE[s.level], f'{node_fqn}: {s.suffix}', str(s.message), node_fqn,
         [(str(k), _text(v)) for k, v in s.values]) for s in result.statuses])
