"""The nodes' behaviour in bad situations, driven in-process (callbacks called directly):
a diverging core pauses the simulator and ``reset`` resumes it with continuous stamps; the
analyzer copes with dropped, late and speed-changed waveform blocks and reproduces the offline
Poincaré section.
"""
from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.ros


@pytest.fixture
def nodes(rclpy_context):
    from rod_rotor_sim.nodes.analyzer import AnalyzerNode
    from rod_rotor_sim.nodes.simulator import SimulatorNode
    from rclpy.parameter import Parameter
    sim = SimulatorNode(context=rclpy_context,
                        parameter_overrides=[Parameter('bearing.model', value='short')])
    ana = AnalyzerNode(context=rclpy_context)
    sim.pacer.set_rtf(0.0, 0.0, 0.0)          # as fast as possible: every tick integrates
    yield sim, ana
    ana.destroy_node()
    sim.destroy_node()


def capture(pub, sink, stamp_only=False):
    def publish(msg):
        if isinstance(msg, bytes):          # pre-serialised CDR (nodes/fast_publish.py)
            from rclpy.serialization import deserialize_message
            msg = deserialize_message(msg, pub.msg_type)
        if stamp_only:
            sink.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
        else:
            sink.append(msg)
    pub.publish = publish


def test_divergence_retries_then_pauses_reports_error_and_reset_resumes_continuously(
        nodes, monkeypatch):
    from std_srvs.srv import Trigger
    from rod_rotor_sim.rotor import SimulationDiverged
    sim, _ = nodes
    diags, stamps = [], []
    capture(sim.pub_diag, diags)
    capture(sim.pub_disp['bearing_a'], stamps, stamp_only=True)
    for _ in range(3):
        sim._tick()
    assert stamps and not sim.paused_reason

    def explode(*_):
        raise SimulationDiverged('diverged at t = 1 s (test)', 1.0, np.zeros(12))

    # a divergence of this core only: retried by itself with finer steps, no pause
    sim.sim.advance = explode
    n = len(stamps)
    sim._tick()
    assert not sim.paused_reason and sim.core.retries == 1 and sim.core.spr_factor == 2
    assert len(stamps) > n, 'the retried span is published'

    # a divergence that every retry meets: paused with an ERROR
    t_good = sim.sim_time
    monkeypatch.setattr(sim.core._Simulation, 'advance', explode)
    sim._tick()
    assert 'test' in sim.paused_reason
    err = [st for arr in diags for st in arr.status if st.name.endswith(': integration')]
    assert err[-1].level == err[-1].ERROR and 'test' in err[-1].values[0].value
    n = len(stamps)
    sim._tick()
    assert len(stamps) == n, 'paused: no new samples'

    # reset while the state still fails its trial: static equilibrium, and it says so
    res = sim._on_reset(Trigger.Request(), Trigger.Response())
    assert res.success and 'static equilibrium' in res.message, res.message
    monkeypatch.undo()
    sim.paused_reason = 'diverged (test, again)'
    res = sim._on_reset(Trigger.Request(), Trigger.Response())
    assert res.success and 'last good state' in res.message, res.message
    assert sim.sim_time == pytest.approx(t_good)
    for _ in range(3):
        sim._tick()
    assert len(stamps) > n and not sim.paused_reason
    assert all(b - a == pytest.approx(1e-3, abs=1e-9) for a, b in zip(stamps, stamps[1:]))


def waveform_blocks(sim, n_blocks):
    """The next ``n_blocks`` waveform messages (a tick may publish several: keep the rest)."""
    if not hasattr(sim, 'test_waveforms'):
        sim.test_waveforms = []
        capture(sim.pub_wave, sim.test_waveforms)
    while len(sim.test_waveforms) < n_blocks:
        sim._tick()
    out = sim.test_waveforms[:n_blocks]
    del sim.test_waveforms[:n_blocks]
    return out


def test_analyzer_handles_dropped_late_and_speed_changed_blocks(nodes):
    from rod_rotor_sim.analysis import poincare
    from rod_rotor_sim.nodes.analyzer import parse_waveform
    sim, ana = nodes
    points, diags = [], []
    capture(ana.pub_poincare, points)
    capture(ana.pub_diag, diags)
    blocks = waveform_blocks(sim, 60)
    for b in blocks[:20]:
        ana._on_waveform(b)
    assert ana.stats['restarts'] == 0 and ana.stats['revolutions'] == 20

    # the live section equals the offline one on the same samples
    cols = [parse_waveform(b) for b in blocks[:20]]
    angle = np.concatenate([c['angle'] for c in cols])
    x = np.concatenate([c['xO1'] for c in cols])
    offline = poincare.from_angle(angle, x)
    live = [p.point.x for p in points if p.header.frame_id == 'disk_1']
    np.testing.assert_allclose(live, offline[-len(live):], rtol=0, atol=1e-12)

    ana._on_waveform(blocks[10])                # late / duplicate: dropped
    assert ana.stats['late_blocks'] == 1
    ana._on_waveform(blocks[22])                # 20, 21 lost: gap -> windows restart
    assert ana.stats['gaps'] == 1 and ana.stats['restarts'] == 1
    for b in blocks[23:60]:
        ana._on_waveform(b)
    motion = [st for arr in diags for st in arr.status if st.name.endswith('disk_1 motion')]
    assert motion, 'motion class published after the restart'

    sim.sim.set_speed_rpm(2600.0)
    for b in waveform_blocks(sim, 30):
        ana._on_waveform(b)
    assert ana.stats['restart: speed change'] == 1
    assert ana.window.ref_rpm == pytest.approx(2600.0)
    inp = [st for arr in diags for st in arr.status if st.name.endswith(': input')][-1]
    values = {v.key: v.value for v in inp.values}
    assert values['gaps'] == '1' and values['late_blocks'] == '1'


def test_analyzer_works_a_waveform_backlog_off_in_batches_with_the_same_results(
        nodes, rclpy_context):
    """Blocks that wait in the subscription's queue (a starved analyzer) are taken and
    analysed together (push_waveforms); the Poincaré points are those of one-by-one feeding.
    """
    import time
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import PointCloud2
    from rod_rotor_sim.nodes.analyzer import AnalyzerNode
    sim, ana = nodes
    blocks = waveform_blocks(sim, 40)
    ref = AnalyzerNode(context=rclpy_context, namespace='/one_by_one')
    ref_points, points, batches = [], [], []
    capture(ref.pub_poincare, ref_points)
    capture(ana.pub_poincare, points)
    for b in blocks:
        ref._on_waveform(b)
    push = ana.sa.push_waveforms
    ana.sa.push_waveforms = lambda bl: (batches.append(len(bl)), push(bl))[1]

    pub = sim.create_publisher(PointCloud2, '/rotor/waveform_backlog', QoSProfile(
        depth=100, reliability=ReliabilityPolicy.RELIABLE))
    ana.destroy_subscription(ana.wave_sub)
    ana.wave_sub = ana.create_subscription(PointCloud2, '/rotor/waveform_backlog',
                                           ana._on_waveform, QoSProfile(
                                               depth=100,
                                               reliability=ReliabilityPolicy.RELIABLE))
    deadline = time.monotonic() + 10
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    for b in blocks:
        pub.publish(b)
    time.sleep(0.5)                           # all 40 delivered, none taken yet
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(ana)
    deadline = time.monotonic() + 10
    while sum(batches) < 40 and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.1)
    ex.remove_node(ana)
    assert sum(batches) == 40 and max(batches) > 1, batches
    assert ana.stats['revolutions'] == 40 and ana.stats['gaps'] == 0
    key = [(p.header.frame_id, p.header.stamp.sec, p.header.stamp.nanosec, p.point.x,
            p.point.y) for p in points]
    assert key == [(p.header.frame_id, p.header.stamp.sec, p.header.stamp.nanosec, p.point.x,
                    p.point.y) for p in ref_points]
    ref.destroy_node()


def test_bearing_wall_contact_is_reported_on_diagnostics(rclpy_context):
    """A wall moved in to eps = 0.5 (rub.clearance_ratio) and a large unbalance: the core's
    contact events become a WARN contact status and the waveform's contact channel.
    """
    from rclpy.parameter import Parameter
    from rod_rotor_sim.nodes.analyzer import parse_waveform
    from rod_rotor_sim.nodes.simulator import SimulatorNode
    sim = SimulatorNode(context=rclpy_context, parameter_overrides=[
        Parameter('bearing.model', value='short'), Parameter('rub.clearance_ratio', value=0.5),
        Parameter('unbalance.disk_1.eccentricity', value=2e-3),
        Parameter('unbalance.disk_2.eccentricity', value=2e-3)])
    try:
        sim.pacer.set_rtf(0.0, 0.0, 0.0)
        diags, waves = [], []
        capture(sim.pub_diag, diags)
        capture(sim.pub_wave, waves)
        while sim.core.contact_events == 0 and sim.sim_time < 2.0:
            sim._tick()
        assert sim.core.contact_events > 0, 'no contact event from the core'
        sim._publish_diagnostics()
        st = [s for arr in diags for s in arr.status if s.name.endswith(': contact')]
        values = {v.key: v.value for v in st[-1].values}
        assert int(values['events']) > 0
        assert values['last_station'] in ('bearing_a', 'bearing_b')
        assert float(values['last_eps']) > 0.5
        assert any(s.level == s.WARN for s in st)
        assert any(parse_waveform(w)['contact'].max() == 1.0 for w in waves)
    finally:
        sim.destroy_node()


def test_every_data_publisher_holds_about_two_seconds_of_its_stream(nodes):
    """A reliable writer repairs a lost sample only while its history still holds it: the CI
    demo lost 8 % of the Poincaré points (history 100) to a loaded recorder. Every data topic of
    both nodes keeps at least 2000 messages; the Poincaré points (4 per revolution) 8000.
    """
    sim, ana = nodes
    depth = {}
    for node in (sim, ana):
        for pub in node.publishers:
            depth[pub.topic_name] = pub.qos_profile.depth
    data = [t for t in depth if t not in ('/diagnostics', '/clock', '/parameter_events',
                                          '/rosout')]
    assert len(data) > 20, data
    for topic in data:
        assert depth[topic] >= 2000, (topic, depth[topic])
    assert depth['/rotor/analysis/poincare'] >= 8000
    # the topics a rig waits for (params/vocabulary.py) are the ones the nodes publish
    from rod_rotor_sim.params.vocabulary import ANALYZER_OUTPUT_TOPICS, SIMULATOR_DATA_TOPICS
    assert {p.topic_name for p in sim._data_publishers()} == {
        f'/rotor/{t}' for t in SIMULATOR_DATA_TOPICS}
    assert {f'/rotor/{t}' for t in ANALYZER_OUTPUT_TOPICS} <= set(depth)


def test_wait_for_subscribers_holds_simulation_time_until_every_data_topic_is_matched(
        rclpy_context):
    """``wait_for_subscribers``: no simulation time passes (nothing is published) until every
    data topic has the matched subscribers; one topic short keeps it waiting; at
    ``wait_timeout`` it starts anyway.
    """
    import time
    import rclpy
    from rclpy.parameter import Parameter
    from rod_rotor_sim.nodes.simulator import SimulatorNode

    def make(**over):
        # a namespace of its own: a subscriber of an earlier test in this context (the
        # analyzer of the fixture above) may still be matched for a moment after it is gone
        over = {'bearing.model': 'short', 'start_delay': 0.0, **over}
        node = SimulatorNode(context=rclpy_context, namespace=f'/wait_{len(made)}',
                             parameter_overrides=[Parameter(k, value=v)
                                                  for k, v in over.items()])
        node.pacer.set_rtf(0.0, 0.0, 0.0)
        made.append(node)
        return node

    made = []

    def matched(pubs):
        end = time.monotonic() + 20.0
        while time.monotonic() < end and any(p.get_subscription_count() < 1 for p in pubs):
            time.sleep(0.02)
        assert all(p.get_subscription_count() >= 1 for p in pubs)

    sim = make(wait_for_subscribers=1, wait_timeout=600.0)
    listener = rclpy.create_node('wait_listener', context=rclpy_context)
    try:
        for _ in range(3):
            sim._tick()
        assert sim._waiting and sim.sim_time == 0.0 and sim.published == 0
        pubs = sim._data_publishers()
        for p in pubs[:-1]:                       # every topic but the waveform
            listener.create_subscription(p.msg_type, p.topic_name, lambda m: None, 10)
        matched(pubs[:-1])
        for _ in range(3):
            sim._tick()
        assert sim._waiting and sim.sim_time == 0.0
        listener.create_subscription(pubs[-1].msg_type, pubs[-1].topic_name, lambda m: None, 10)
        matched(pubs)
        for _ in range(3):
            sim._tick()
        assert not sim._waiting and sim.sim_time > 0.0 and sim.published > 0
    finally:
        listener.destroy_node()
        sim.destroy_node()
    late = make(wait_for_subscribers=5, wait_timeout=0.0)       # nobody comes: starts anyway
    try:
        for _ in range(3):
            late._tick()
        assert not late._waiting and late.sim_time > 0.0
    finally:
        late.destroy_node()
