"""A subscriber of /parameter_events that matches after a node declared its parameters still
gets the declarations (nodes/common.py DeclarationAnnouncer): rclpy publishes them once on a
volatile topic, so a recorder whose subscription DDS matched late lost the node's
configuration (test_demo saw 4 of ~75 declarations under load).
"""
from __future__ import annotations

import pytest

from conftest import wait_for

pytestmark = pytest.mark.ros


def test_a_late_subscriber_gets_every_declaration_with_its_value(rclpy_context):
    import rclpy
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_parameter_events
    from rod_rotor_sim.nodes.common import DeclarationAnnouncer
    node = rclpy.create_node('announcing', namespace='/rotor', context=rclpy_context)
    node.declare_parameter('speed_rpm', 2141.8)
    node.declare_parameter('bearing.model', 'fast')
    ann = DeclarationAnnouncer(node)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    listeners = []
    try:
        for _ in range(8):                   # the declarations are long published: nobody heard
            ex.spin_once(0.05)
        got = {}

        def on_event(m):
            for p in m.new_parameters:
                got.setdefault(m.node, {})[p.name] = p.value

        late = rclpy.create_node('late_listener', context=rclpy_context)
        listeners.append(late)
        late.create_subscription(ParameterEvent, '/parameter_events', on_event,
                                 qos_profile_parameter_events)
        ex.add_node(late)
        want = {'speed_rpm', 'bearing.model', 'use_sim_time'}
        wait_for(lambda: want <= set(got.get('/rotor/announcing', ())),
                 spin=lambda: ex.spin_once(0.05), what='the declarations')
        mine = got['/rotor/announcing']
        assert mine['speed_rpm'].double_value == 2141.8
        assert mine['bearing.model'].string_value == 'fast'
        assert ann.announced == 1
        # one more subscriber matching: announced again, for it
        second = rclpy.create_node('second_listener', context=rclpy_context)
        listeners.append(second)
        second.create_subscription(ParameterEvent, '/parameter_events', lambda m: None,
                                   qos_profile_parameter_events)
        ex.add_node(second)
        wait_for(lambda: ann.announced == 2, spin=lambda: ex.spin_once(0.05),
                 what='a second announcement')
    finally:
        ex.shutdown()
        for n in listeners:
            n.destroy_node()
        node.destroy_node()
