"""The alarm monitor: ``rotor_monitor`` (executable ``monitor``).

A thin adapter over :class:`rod_rotor_sim.analysis.alarms.AlarmMonitor`: it subscribes to the
analyzer's ``analysis/<station>/trend`` topics, evaluates the alert/danger setpoints, delays,
not-OK gating, X/Y voting and latches at every trend point (simulation time), and publishes the
states (:mod:`rod_rotor_sim.nodes.monitor_messages`) on ``analysis/alarms`` and ``/diagnostics``
at every change and once per ``heartbeat_s`` otherwise.  Every alarm setting is a ROS
parameter, validated (alone and together: an alert above its danger is rejected with the reason)
and changeable at run time; ``~/reset`` (``std_srvs/srv/Trigger``) releases the latches.
"""
from __future__ import annotations

import rod_rotor_sim._threads  # noqa: F401,I100  one native thread, before numpy is imported

import sys

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from rod_rotor_sim.analysis.alarms import ALARM_SCHEMA, AlarmMonitor
from rod_rotor_sim.nodes import ros_params as RP
from rod_rotor_sim.nodes.common import DEFAULT_NAMESPACE, PolledGroup, run_node, take_all
from rod_rotor_sim.nodes.monitor_messages import (ALARMS_TOPIC, DIAGNOSTICS_TOPIC, ChangeGate,
                                                  to_messages)
from rod_rotor_sim.params import ConfigError
from rod_rotor_sim.params.vocabulary import STATIONS

NODE_NAME = 'rotor_monitor'
# like the analyzer's result publishers: a recorder stalled ~2 s loses nothing
QUEUE_DEPTH = 2000


class MonitorNode(Node):
    def __init__(self, **kwargs):
        kwargs.setdefault('namespace', DEFAULT_NAMESPACE)
        super().__init__(NODE_NAME, **kwargs)
        self.specs = RP.MONITOR_SCHEMA
        self.values = RP.declare_all(self, self.specs)
        self.alarms = AlarmMonitor({k: v for k, v in self.values.items() if k in ALARM_SCHEMA})
        self.gate = ChangeGate(self.values['heartbeat_s'])
        self.fqn = self.get_fully_qualified_name()
        qos = QoSProfile(depth=QUEUE_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.pubs = {ALARMS_TOPIC: self.create_publisher(DiagnosticArray, ALARMS_TOPIC, qos),
                     DIAGNOSTICS_TOPIC: self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                                              50)}
        # 4 x 36 trend messages/s at 2142 rpm: taken in batches by a 10 Hz steady timer (an
        # executor callback each cost ~10 % of a core); states keep the trends' own stamps
        group = PolledGroup()
        self.trend_subs = {s: self.create_subscription(
            JointState, f'analysis/{s}/trend', lambda msg, s=s: self._on_trend(s, msg), qos,
            callback_group=group) for s in STATIONS}
        self.create_timer(0.1, self._poll, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.trend_points = 0
        self.get_logger().info(f'{self.fqn}: alarms on {self.resolve_topic_name(ALARMS_TOPIC)} '
                               f'({self.values["voting"]}, latching '
                               f'{str(self.values["latching"]).lower()})')

    def _poll(self) -> None:
        for s, sub in self.trend_subs.items():
            for msg in take_all(sub, JointState):
                self._on_trend(s, msg)

    def _on_trend(self, station: str, msg: JointState) -> None:
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        records = self.alarms.push_trend(station, t, msg.name, msg.position, msg.velocity)
        self.trend_points += 1
        if self.gate(records):
            for topic, arr in to_messages(records, self.fqn):
                self.pubs[topic].publish(arr)

    def _on_reset(self, request, response):
        n = self.alarms.reset()
        self.gate.last.clear()              # the next trend point publishes the new states
        response.success = True
        response.message = f'{n} latched alarm(s) released'
        self.get_logger().info(response.message)
        return response

    def _on_set_parameters(self, params):
        from rcl_interfaces.msg import SetParametersResult
        coerced, reason = RP.validate_changes(self.specs, self.values,
                                              {p.name: p.value for p in params})
        if not reason:
            try:
                self.alarms.configure({k: v for k, v in coerced.items() if k in ALARM_SCHEMA})
            except ConfigError as exc:
                reason = str(exc)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        self.values.update(coerced)
        self.gate.heartbeat_s = self.values['heartbeat_s']
        return SetParametersResult(successful=True)


def main(args=None) -> int:
    """Entry point of ``monitor`` / ``ros2 run rod_rotor_sim monitor`` (argv incl. name)."""
    return run_node(MonitorNode, args)


if __name__ == '__main__':
    sys.exit(main())
