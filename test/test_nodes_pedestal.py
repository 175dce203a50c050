"""The simulator node on bearing pedestals over real DDS (``support.model:=pedestal``,
docs/MODEL.md section 14): ``bearing_a|b/housing_velocity`` (geometry_msgs/Vector3Stamped, the
housing's absolute velocity in m/s, x and y) at the publish rate with simulation-time stamps on
the grid of the other sample topics; the values are those of the same simulator core run
offline in this process (so: the housing DOFs' velocity, in m/s, not mm/s).  Rigid supports
publish no such topic.  Isolated like the other DDS tests (conftest ``spawn``: its own
ROS_DOMAIN_ID, localhost discovery).
"""
from __future__ import annotations

import collections
import signal

import numpy as np
import pytest
from conftest import console_script, wait_for

pytestmark = pytest.mark.ros

STARTUP_S = 90.0            # first sample: process start + numba compile + DDS discovery
RATE = 1000.0
PARAMS = {'bearing.model': 'short', 'support.model': 'pedestal',
          'publish_rate_hz': RATE, 'real_time_factor': 0.25}


def _stamp(m) -> float:
    return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec


def _offline_housing_velocity(t_end: float):
    """(t_grid, (m, 4) housing velocities [m/s]) of the node's core run here to ``t_end``."""
    from rod_rotor_sim.nodes.ros_params import simulator_specs
    from rod_rotor_sim.nodes.sim_core import GRID_HOUSING, SimulatorCore
    from rod_rotor_sim.params import load_config
    specs = simulator_specs()
    values = {n: s.default for n, s in specs.items()}
    values.update({k: v for k, v in load_config('paper_rotor.yaml').values.items()
                   if k in specs})
    values.update({k: specs[k].validate(v) for k, v in PARAMS.items()})
    core = SimulatorCore(values)
    ts, hv = [], []
    spr = int(values['integration.steps_per_rev'])
    while not ts or ts[-1][-1] < t_end:
        out = core.advance(spr)
        ts.append(out.t_grid)
        hv.append(out.grid[:, GRID_HOUSING:GRID_HOUSING + 4])
    return np.concatenate(ts), np.vstack(hv)


def test_pedestal_simulator_publishes_the_housing_velocities(spawn, rclpy_context):
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    args = [console_script('simulator'), '--ros-args', '-r', '__ns:=/rotor']
    for k, v in PARAMS.items():
        args += ['-p', f'{k}:={v}']
    sim = spawn(*args)
    node = Node('housing_collector', context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    msgs = collections.defaultdict(list)
    topics = ('bearing_a/housing_velocity', 'bearing_b/housing_velocity',
              'bearing_a/displacement')
    for t in topics:
        node.create_subscription(Vector3Stamped, f'/rotor/{t}',
                                 lambda m, t=t: msgs[t].append(m), 2000)

    def spin():
        ex.spin_once(timeout_sec=0.05)

    try:
        wait_for(lambda: all(len(msgs[t]) >= 600 for t in topics), timeout=STARTUP_S + 60,
                 spin=spin, what='0.6 s of housing velocities and displacements')
    except AssertionError as exc:
        rc, out = sim.stop(signal.SIGINT, timeout=15)
        raise AssertionError(f'{exc}; seen {dict((t, len(v)) for t, v in msgs.items())}; '
                             f'simulator (rc {rc}):\n{out}') from None
    for s in ('bearing_a', 'bearing_b'):
        assert node.count_publishers(f'/rotor/{s}/housing_velocity') == 1
    rc, out = sim.stop(signal.SIGINT, timeout=20)
    assert rc == 0 and 'Traceback' not in out, out

    disp = np.array([_stamp(m) for m in msgs['bearing_a/displacement']])
    ref_t, ref_v = None, None
    for k, s in enumerate(('bearing_a', 'bearing_b')):
        ms = msgs[f'{s}/housing_velocity']
        st = np.array([_stamp(m) for m in ms])
        # simulation time on the publish grid, none lost, the displacement topic's samples
        assert np.all(np.abs(np.diff(st) - 1.0 / RATE) < 1e-6)
        inside = st[(st >= disp[0]) & (st <= disp[-1])]     # the displacement's own grid
        assert len(inside) > 100
        assert np.abs(disp[np.searchsorted(disp, inside - 1e-7)] - inside).max() < 1e-9
        assert {m.header.frame_id for m in ms} == {f'{s}_housing'}
        v = np.array([(m.vector.x, m.vector.y, m.vector.z) for m in ms])
        assert not v[:, 2].any()
        if ref_t is None:
            ref_t, ref_v = _offline_housing_velocity(st[-1])
        idx = np.searchsorted(ref_t, st - 1e-7)
        assert np.allclose(ref_t[idx], st, atol=1e-9)
        want = ref_v[idx, 2 * k:2 * k + 2]
        # m/s: the start's transient on the default pedestal (1e8 N/m) peaks at mm/s, i.e.
        # ~1e-3 (in mm/s the numbers would be ~1000 times larger)
        assert 1e-5 < np.abs(want).max() < 5e-2
        # the same values (the publish grid's interpolation across the live node's chunks,
        # which pacing decides, differs in the last digits from one run's)
        np.testing.assert_allclose(v[:, :2], want, rtol=0, atol=1e-5 * np.abs(want).max())


def test_rigid_supports_publish_no_housing_topic(spawn, rclpy_context):
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    sim = spawn(console_script('simulator'), '--ros-args', '-r', '__ns:=/rotor', '-p',
                'bearing.model:=short', '-p', 'real_time_factor:=0.25')
    node = Node('rigid_collector', context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    seen = collections.defaultdict(list)
    for t in ('bearing_a/displacement', 'bearing_a/housing_velocity',
              'bearing_b/housing_velocity'):
        node.create_subscription(Vector3Stamped, f'/rotor/{t}',
                                 lambda m, t=t: seen[t].append(m), 100)
    try:
        wait_for(lambda: len(seen['bearing_a/displacement']) >= 200, timeout=STARTUP_S,
                 what='displacement samples', spin=lambda: ex.spin_once(timeout_sec=0.05))
    except AssertionError as exc:             # say why: the simulator's own words
        rc, out = sim.stop(signal.SIGINT, timeout=20)
        raise AssertionError(f'{exc}; simulator (rc {rc}):\n{out}') from None
    # the node's publishers are discovered (its displacements arrive): none for the housings
    assert node.count_publishers('/rotor/bearing_a/displacement') == 1
    assert node.count_publishers('/rotor/bearing_a/housing_velocity') == 0
    assert node.count_publishers('/rotor/bearing_b/housing_velocity') == 0
    assert not seen['bearing_a/housing_velocity'] and not seen['bearing_b/housing_velocity']
    rc, out = sim.stop(signal.SIGINT, timeout=20)
    assert rc == 0, out
