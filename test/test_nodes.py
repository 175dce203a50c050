"""Cross-process tests of the simulator and analyzer nodes over real DDS.

Every node runs in its own process (``spawn``); the test process subscribes and sets
parameters like a user's monitoring tool would.  Rates are checked in simulation time (stamps),
never against the wall clock.  The ``short`` bearing model keeps the rig in real time on a loaded
two-core machine; the ROS plumbing under test does not depend on the film model.
"""
from __future__ import annotations

import collections
import math
import signal

import pytest
from conftest import console_script, wait_for

pytestmark = pytest.mark.ros

STARTUP_S = 90.0            # first sample: process start + numba compile + DDS discovery
SAMPLE_TOPICS = ['bearing_a/displacement', 'bearing_b/displacement', 'disk_1/displacement',
                 'disk_2/displacement', 'disk_1/swing', 'disk_2/swing', 'bearing_a/probes',
                 'bearing_b/probes']
MOTIONS = {'quasi-periodic', 'chaotic', 'rub'} | {f'period-{n}' for n in range(1, 9)}


def stamp_s(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def simulator(spawn, *params, ns='rotor'):
    args = [console_script('simulator'), '--ros-args', '-r', f'__ns:=/{ns}',
            '-p', 'bearing.model:=short']
    for p in params:
        args += ['-p', p]
    return spawn(*args)


class Collector:
    """Subscriptions in the test process; records (stamp, message) per topic.

    The subscriptions belong to a node of their own that no executor spins: a thread takes
    their messages from the middleware every few milliseconds, whatever the test's own thread
    does meanwhile (waiting for a service, a parameter client's discovery, the GIL-free parts
    of a slow CI minute).  With the messages taken only inside :meth:`wait`, one message per
    executor wake-up, the reader's KEEP_LAST 2000 (2 s at 1 kHz) overflowed on a starved
    2-core machine and the test saw samples "lost" that the simulator had published.  One
    thread takes every topic's messages in order, so each topic's list keeps the publication
    order.  They reach ``self.msgs`` only in the test's thread, in :meth:`spin` (so inside
    :meth:`wait`): between two waits the lists the test reads stand still.  Services and
    parameter clients run on ``self.node``, spun by :meth:`wait`.
    """

    TAKE_PERIOD_S = 0.005

    def __init__(self, ctx, *procs, name='collector'):
        import threading
        self.procs = procs
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        self.node = Node(name, context=ctx)
        self._sub_node = Node(f'{name}_subscriptions', context=ctx)
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.node)
        self.msgs = collections.defaultdict(list)
        self._subs: list = []                  # (subscription, type, topic, keep)
        self._taken = collections.defaultdict(list)   # taken, not yet in self.msgs
        self._lock = threading.Lock()          # the taking thread against sub() and spin()
        self._ctx = ctx
        self._taker = threading.Thread(target=self._take_forever, name=f'{name} taker',
                                       daemon=True)
        self._taker.start()

    def sub(self, msg_type, topic, depth=2000, keep=True):
        sub = self._sub_node.create_subscription(msg_type, topic, lambda msg: None, depth)
        self.msgs[topic]                       # the topic's list exists from now on
        with self._lock:
            self._subs.append((sub, msg_type, topic, keep))

    def _take_forever(self):
        import time
        while self._ctx.ok():
            with self._lock:
                subs = list(self._subs)
            try:
                for sub, msg_type, topic, keep in subs:
                    got = []
                    with sub.handle:
                        take = sub.handle.take_message
                        while (m := take(msg_type, False)) is not None:
                            got.append(m[0] if keep else None)
                    if got:
                        with self._lock:
                            self._taken[topic] += got
            except Exception:                  # the context or node is going away
                if self._ctx.ok():
                    raise
                return
            time.sleep(self.TAKE_PERIOD_S)

    def spin(self):
        self.executor.spin_once(timeout_sec=0.05)
        with self._lock:
            taken, self._taken = self._taken, collections.defaultdict(list)
        for topic, got in taken.items():
            self.msgs[topic] += got

    def wait(self, predicate, timeout, what):
        try:
            wait_for(predicate, timeout=timeout, spin=self.spin, what=what)
        except AssertionError as exc:
            # show what the nodes said: a timeout alone does not tell why
            logs = []
            for proc in self.procs:
                if proc.proc.poll() is None:
                    proc.proc.send_signal(signal.SIGINT)
                try:
                    out, _ = proc.proc.communicate(timeout=10)
                except Exception:
                    out = '(no output)'
                logs.append(f'--- {proc.args[0]} (rc {proc.proc.returncode}):\n{out}')
            raise AssertionError(f'{exc}; topics seen: '
                                 f'{ {k: len(v) for k, v in self.msgs.items()} }\n'
                                 + '\n'.join(logs)) from None

    def set_params(self, target, **values):
        """Set parameters on ``target`` through its set_parameters service (atomically)."""
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient
        client = AsyncParameterClient(self.node, target)
        assert client.wait_for_services(timeout_sec=30.0), f'{target} parameter services'
        params = [Parameter(k.replace('__', '.'), value=v) for k, v in values.items()]
        future = client.set_parameters_atomically(params)
        self.wait(future.done, 30.0, 'set_parameters response')
        return future.result().result

    def get_param(self, target, name):
        from rclpy.parameter import parameter_value_to_python
        from rclpy.parameter_client import AsyncParameterClient
        client = AsyncParameterClient(self.node, target)
        assert client.wait_for_services(timeout_sec=30.0)
        future = client.get_parameters([name])
        self.wait(future.done, 30.0, 'get_parameters response')
        return parameter_value_to_python(future.result().values[0])


def key_intervals(msgs):
    times = [stamp_s(m.time_ref) for m in msgs]
    revs = [int(m.source) for m in msgs]
    return times, revs


def assert_clean_exit(proc, sig):
    rc, out = proc.stop(sig, timeout=20)
    assert rc == 0, f'exit code {rc} after {sig!r}:\n{out}'
    assert 'Traceback' not in out, out


def test_every_topic_at_the_configured_rate_with_monotonic_stamps(spawn, rclpy_context):
    """8 per-sample topics at publish_rate_hz, speed, keyphasor, waveform, /clock,
    /diagnostics and the analyzer's outputs; afterwards SIGINT/SIGTERM stop both nodes.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PointStamped, Vector3Stamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState, PointCloud2, TimeReference

    rate = 1000.0
    # real_time_factor 0.25: the test's own Python subscriber takes 8 x 250 msgs/s wall
    sim = simulator(spawn, f'publish_rate_hz:={rate}', 'real_time_factor:=0.25')
    ana = spawn(console_script('analyzer'), '--ros-args', '-p', 'spectrum_every_revs:=4')
    col = Collector(rclpy_context, sim, ana)
    for t in SAMPLE_TOPICS:
        col.sub(Vector3Stamped, f'/rotor/{t}')
    col.sub(JointState, '/rotor/speed')
    col.sub(TimeReference, '/rotor/keyphasor')
    col.sub(PointCloud2, '/rotor/waveform')
    col.sub(Clock, '/clock')
    col.sub(DiagnosticArray, '/diagnostics')
    col.sub(PointStamped, '/rotor/analysis/poincare')
    for s in ('bearing_a', 'bearing_b', 'disk_1', 'disk_2'):
        col.sub(JointState, f'/rotor/analysis/{s}/spectrum')
        col.sub(JointState, f'/rotor/analysis/{s}/orders')

    def motion_statuses():
        return {st.name: {v.key: v.value for v in st.values}
                for arr in col.msgs['/diagnostics'] for st in arr.status
                if st.name.endswith(' motion')}

    col.wait(lambda: len(col.msgs['/rotor/bearing_a/displacement']) > 0, STARTUP_S,
             'first displacement sample')
    col.wait(lambda: all(len(col.msgs[f'/rotor/{t}']) >= 1200 for t in SAMPLE_TOPICS)
             and len(motion_statuses()) == 4, 120.0, '1.2 s of samples and 4 motion classes')

    for t in SAMPLE_TOPICS:
        st = [stamp_s(m.header.stamp) for m in col.msgs[f'/rotor/{t}']]
        gaps = [b - a for a, b in zip(st, st[1:])]
        assert all(abs(g - 1.0 / rate) < 1e-6 for g in gaps), \
            f'{t}: every sample at 1/{rate:g} s, none lost ({min(gaps)}..{max(gaps)})'
        frames = {m.header.frame_id for m in col.msgs[f'/rotor/{t}']}
        assert frames == {t.replace('/displacement', '').replace('/swing', '')}, frames
    # the journal sits below the centre (gravity +y), within the clearance
    ya = [m.vector.y for m in col.msgs['/rotor/bearing_a/displacement']]
    assert 0.0 < sum(ya) / len(ya) < 195e-6
    # probe voltages: negative API 670 gap voltage near -7.87 V/mm x 1.27 mm
    pv = col.msgs['/rotor/bearing_a/probes'][-1].vector
    assert -12.0 < pv.x < -8.0 and -12.0 < pv.y < -8.0 and pv.z == pytest.approx(-9.9949)

    keys, revs = key_intervals(col.msgs['/rotor/keyphasor'])
    assert revs == list(range(revs[0], revs[0] + len(revs))), 'one keyphasor per revolution'
    period = 60.0 / 2141.8
    assert all(abs((b - a) - period) < 1e-6 * period + 1e-9 for a, b in zip(keys, keys[1:]))

    speed = col.msgs['/rotor/speed']
    assert speed[-1].velocity[0] == pytest.approx(2141.8 * math.pi / 30.0)
    st = [stamp_s(m.header.stamp) for m in speed]
    assert all(b > a for a, b in zip(st, st[1:]))

    blocks = col.msgs['/rotor/waveform']
    names = [f.name for f in blocks[0].fields]
    assert names[:3] == ['t', 'angle', 'speed_rpm'] and 'contact' in names
    assert blocks[0].width == 256 and blocks[0].point_step == 8 * len(names)
    st = [stamp_s(m.header.stamp) for m in blocks]
    assert all(b > a for a, b in zip(st, st[1:]))

    clock = [stamp_s(m.clock) for m in col.msgs['/clock']]
    assert len(clock) > 10 and all(b >= a for a, b in zip(clock, clock[1:]))

    names = {st.name for arr in col.msgs['/diagnostics'] for st in arr.status}
    assert {'/rotor/rotor_simulator: pacing', '/rotor/rotor_simulator: contact',
            '/rotor/rotor_simulator: integration', '/rotor/rotor_analyzer: input'} <= names

    pts = col.msgs['/rotor/analysis/poincare']
    assert {m.header.frame_id for m in pts} == {'bearing_a', 'bearing_b', 'disk_1', 'disk_2'}
    st = [stamp_s(m.header.stamp) for m in pts if m.header.frame_id == 'disk_1']
    assert all(abs((b - a) - period) < 1e-6 for a, b in zip(st, st[1:]))
    spec = col.msgs['/rotor/analysis/disk_1/spectrum'][-1]
    assert len(spec.position) == len(spec.velocity) == len(spec.effort) > 10
    k1 = min(range(len(spec.velocity)), key=lambda k: abs(spec.velocity[k] - 1.0))
    assert spec.position[k1] == pytest.approx(2141.8 / 60.0, rel=0.05)
    assert max(spec.effort[1:]) == pytest.approx(spec.effort[k1], rel=1e-6), '1X dominates'
    orders = col.msgs['/rotor/analysis/disk_1/orders'][-1]
    assert orders.name == ['x_0.5X', 'x_1X', 'x_2X', 'y_0.5X', 'y_1X', 'y_2X']
    assert orders.position[1] > 10 * orders.position[0]
    for name, values in motion_statuses().items():
        assert values['motion'] in MOTIONS, (name, values)
        assert values['dominant_order'] == '1', (name, values)

    assert_clean_exit(sim, signal.SIGINT)
    assert_clean_exit(ana, signal.SIGTERM)


def test_runtime_parameters_change_speed_and_contact_without_breaking_the_stream(
        spawn, rclpy_context):
    """Step and ramp of the speed change the keyphasor interval by the expected amount within
    a revolution / the ramp time; kb/kr change live; invalid values are rejected with a reason
    while the publishing goes on, continuous in time and shaft angle.
    """
    from geometry_msgs.msg import Vector3Stamped
    from sensor_msgs.msg import TimeReference

    sim = simulator(spawn, 'real_time_factor:=1.0')
    col = Collector(rclpy_context, sim)
    col.sub(TimeReference, '/rotor/keyphasor')
    col.sub(Vector3Stamped, '/rotor/bearing_a/displacement')
    keys = col.msgs['/rotor/keyphasor']
    disp = col.msgs['/rotor/bearing_a/displacement']
    col.wait(lambda: len(keys) >= 5, STARTUP_S, 'keyphasor')
    target = '/rotor/rotor_simulator'

    def after(n_keys):
        goal = len(keys) + n_keys
        col.wait(lambda: len(keys) >= goal, 60.0, f'{n_keys} more revolutions')

    # --- step 2141.8 -> 3000 rpm
    n0 = len(keys)
    res = col.set_params(target, speed_rpm=3000.0)
    assert res.successful, res.reason
    after(12)
    t, _ = key_intervals(keys[n0 - 2:])
    iv = [b - a for a, b in zip(t, t[1:])]
    old, new = 60.0 / 2141.8, 60.0 / 3000.0
    changed = next(i for i, d in enumerate(iv) if abs(d - old) > 1e-6)
    assert all(abs(d - new) < 1e-6 for d in iv[changed + 1:]), \
        f'new interval {new} s from the revolution after the change on: {iv}'
    assert new - 1e-6 <= iv[changed] <= old + 1e-6

    # --- an integer value is accepted for a double parameter (ros2 param set ... 3000)
    res = col.set_params(target, speed_ramp_rpm_per_s=4000)
    assert res.successful, res.reason

    # --- ramp 3000 -> 2000 rpm at 4000 rpm/s: 0.25 s of simulation time
    n0 = len(keys)
    res = col.set_params(target, speed_rpm=2000.0)
    assert res.successful, res.reason
    after(25)
    t, _ = key_intervals(keys[n0 - 2:])
    iv = [b - a for a, b in zip(t, t[1:])]
    start = next(i for i, d in enumerate(iv) if abs(d - new) > 1e-6)
    t_start = t[start]
    final = 60.0 / 2000.0
    ramp_end = next(i for i in range(start, len(iv)) if t[i] > t_start + 0.25 + 1e-3)
    assert all(b >= a - 1e-9 for a, b in zip(iv[start:ramp_end], iv[start + 1:ramp_end]))
    assert all(abs(d - final) < 1e-6 for d in iv[ramp_end + 1:]), iv
    assert len(iv) > ramp_end + 3

    # --- joint stiffness, unbalance and probe noise, live
    res = col.set_params(target, contact__kb=1.2e7, contact__kr=2.0e14,
                         unbalance__disk_1__eccentricity=4e-5, probes__noise_v=0.01)
    assert res.successful, res.reason
    assert col.get_param(target, 'contact.kr') == 2.0e14

    # --- invalid values: rejected with a reason, nothing changes, publishing goes on
    bad = [dict(speed_rpm=-1.0), dict(speed_rpm=float('nan')), dict(contact__kr=float('inf')),
           dict(speed_rpm='fast'), dict(contact__kb=[1.0, 2.0]), dict(bearing__model='fdm'),
           dict(integration__steps_per_rev=512), dict(speed_rpm=25000.0),
           dict(speed_rpm=2500.0, contact__kb=-5.0)]        # atomic: the good one is not set
    for values in bad:
        n_before = len(disp)
        res = col.set_params(target, **values)
        assert not res.successful and res.reason, values
        col.wait(lambda: len(disp) > n_before + 20, 30.0, 'publishing after a rejected value')
    assert col.get_param(target, 'speed_rpm') == 2000.0
    assert col.get_param(target, 'contact.kb') == 1.2e7

    after(3)
    t, revs = key_intervals(keys)
    assert revs == list(range(revs[0], revs[0] + len(revs))), 'no revolution lost or repeated'
    assert all(abs(b - a - final) < 1e-6 for a, b in zip(t[-3:], t[-2:]))
    st = [stamp_s(m.header.stamp) for m in disp]
    assert all(abs(b - a - 1e-3) < 1e-6 for a, b in zip(st, st[1:])), 'no sample lost'
    assert_clean_exit(sim, signal.SIGTERM)


def test_two_simulators_in_different_namespaces_do_not_interfere(spawn, rclpy_context):
    from sensor_msgs.msg import TimeReference

    a = simulator(spawn, 'speed_rpm:=2000.0', 'publish_rate_hz:=200.0', ns='rig_a')
    b = simulator(spawn, 'speed_rpm:=3000.0', 'publish_rate_hz:=200.0', 'publish_clock:=false',
                  ns='rig_b')
    col = Collector(rclpy_context, a, b)
    col.sub(TimeReference, '/rig_a/keyphasor')
    col.sub(TimeReference, '/rig_b/keyphasor')
    ka, kb = col.msgs['/rig_a/keyphasor'], col.msgs['/rig_b/keyphasor']
    col.wait(lambda: len(ka) >= 5 and len(kb) >= 5, STARTUP_S, 'both keyphasors')

    # node names travel on their own discovery topic and may lag the first data
    want = {('rotor_simulator', '/rig_a'), ('rotor_simulator', '/rig_b')}
    col.wait(lambda: want <= set(col.node.get_node_names_and_namespaces()), STARTUP_S,
             'both simulator nodes in the graph')
    topics = dict(col.node.get_topic_names_and_types())
    assert '/rig_a/bearing_a/displacement' in topics and '/rig_b/disk_2/swing' in topics

    res = col.set_params('/rig_a/rotor_simulator', speed_rpm=2500.0)
    assert res.successful, res.reason
    n_a, n_b = len(ka), len(kb)
    col.wait(lambda: len(ka) >= n_a + 8 and len(kb) >= n_b + 8, 60.0, 'revolutions')
    ta, _ = key_intervals(ka[-3:])
    tb, _ = key_intervals(kb)
    assert ta[-1] - ta[-2] == pytest.approx(60.0 / 2500.0, rel=1e-6)
    assert all(abs(y - x - 0.02) < 1e-6 for x, y in zip(tb, tb[1:])), 'rig_b untouched'
    assert col.get_param('/rig_b/rotor_simulator', 'speed_rpm') == 3000.0
    assert_clean_exit(a, signal.SIGINT)
    assert_clean_exit(b, signal.SIGTERM)


def test_a_bad_start_parameter_exits_with_a_reason(spawn, ros_env):
    p = simulator(spawn, 'speed_rpm:=-5.0')
    rc, out = p.exit_status(timeout=60)
    assert rc == 2 and 'out of range' in out, out
    q = spawn(console_script('simulator'), '--ros-args', '-p', 'config_file:=no_such.yaml')
    rc, out = q.exit_status(timeout=60)
    assert rc == 2 and 'not found' in out, out


def test_the_front_end_runs_the_same_node(spawn, ros_env):
    """`rod-rotor-sim simulator ...` hands its argv to the node's main (argv list)."""
    p = spawn(console_script('rod-rotor-sim'), 'simulator', '--ros-args', '-p',
              'integration.steps_per_rev:=3')
    rc, out = p.exit_status(timeout=60)
    assert rc == 2 and 'steps_per_rev' in out and 'out of range' in out, out
