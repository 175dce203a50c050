"""Pre-serialised CDR publishing of the simulator's sample topics (nodes/fast_publish.py):
subscribers decode exactly the messages the typed path published.
"""
from __future__ import annotations

import copy
import math
import time

import numpy as np
import pytest

from conftest import wait_for
from rod_rotor_sim.nodes.fast_publish import Vector3StampedEncoder, split_stamps

pytestmark = pytest.mark.ros


def _typed(fid, t, x, y, z):
    from geometry_msgs.msg import Vector3Stamped
    m = Vector3Stamped()
    m.header.frame_id = fid
    ns = int(round(t * 1e9))
    m.header.stamp.sec, m.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
    m.vector.x, m.vector.y, m.vector.z = x, y, z
    return m


@pytest.mark.parametrize('fid', ['bearing_a', 'disk_1', 'bearing_b/probes', '', 'a', 'abcdefgh'])
def test_encoder_bytes_decode_to_the_typed_message_and_match_the_serialiser(fid):
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.serialization import deserialize_message, serialize_message
    rng = np.random.default_rng(len(fid))
    t = np.concatenate([[0.0, 0.0005, 1.0 - 1e-10, 2.5e-10], rng.uniform(0, 4e4, 50)])
    x, y = rng.normal(size=(2, len(t))) * 1e-4
    enc = Vector3StampedEncoder(fid)
    sec, nsec = split_stamps(t)
    raws = enc.encode(sec, nsec, x, y, 4.0)
    assert len(raws) == len(t) and all(type(r) is bytes and len(r) == enc.size for r in raws)
    body = 12 + len(fid) + 1
    pad = slice(4 + body, 4 + body + (-body) % 8)     # alignment bytes: unspecified content
    for k, raw in enumerate(raws):
        ref = _typed(fid, float(t[k]), float(x[k]), float(y[k]), 4.0)
        assert deserialize_message(raw, Vector3Stamped) == ref
        sr = bytearray(serialize_message(ref))
        ours = bytearray(raw)
        sr[pad] = ours[pad] = b'\0' * (pad.stop - pad.start)
        assert ours == sr


def test_split_stamps_rounds_like_the_per_sample_code():
    t = np.array([0.0, 1.4999999995, 2.0000000005, 123.456789012345, 7.5e-10, 1e5 / 3])
    sec, nsec = split_stamps(t)
    for k, tk in enumerate(t.tolist()):
        ns = int(round(tk * 1e9))
        assert (int(sec[k]), int(nsec[k])) == (ns // 10**9, ns % 10**9)


def test_simulator_publishes_the_same_messages_as_the_typed_path(rclpy_context):
    # the node's _publish_samples on a known grid block: every sample topic receives, in order,
    # the Vector3Stamped the former typed code built from the same (t, y) and probe voltages
    from rclpy.parameter import Parameter
    from rclpy.serialization import deserialize_message
    from rod_rotor_sim.nodes.simulator import BEARINGS, DISPLACEMENT, SWING, SimulatorNode
    sim = SimulatorNode(context=rclpy_context,
                        parameter_overrides=[Parameter('bearing.model', value='short')])
    try:
        got = {}
        for group in (sim.pub_disp, sim.pub_swing, sim.pub_probe):
            for s, pub in group.items():
                sink = got.setdefault(pub.topic_name, [])
                pub.publish = (lambda sink, typ: lambda m: sink.append(
                    deserialize_message(m, typ)))(sink, pub.msg_type)
        speed = []
        sim.pub_speed.publish = speed.append
        rng = np.random.default_rng(1)
        n = 37
        tg = 12.0 + 1e-3 * np.arange(n)
        yg = rng.normal(size=(n, 16)) * 1e-5
        yg[:, 12] = np.linspace(0, 3, n)
        yg[:, 13] = 2141.8
        probes = copy.deepcopy(sim.probes)
        dt = 1.0 / sim.values['publish_rate_hz']
        volts = {s: probes[s].voltages(yg[:, ix], yg[:, iy], yg[:, 12], dt)
                 for s, ix, iy in BEARINGS}
        from rod_rotor_sim.nodes.sim_core import Output
        count0 = sim.core._grid_count
        every = sim.core._speed_every
        rows = np.flatnonzero((count0 + np.arange(n)) % every == 0)
        sim._publish_samples(Output(tg, yg, volts, rows, [], [], float(tg[-1])))
        for pubs, layout in ((sim.pub_disp, DISPLACEMENT), (sim.pub_swing, SWING)):
            for s, ix, iy in layout:
                exp = [_typed(s, tg[k], yg[k, ix], yg[k, iy], 0.0) for k in range(n)]
                assert got[pubs[s].topic_name] == exp, s
        for s, _, _ in BEARINGS:
            exp = [_typed(f'{s}/probes', tg[k], volts[s][0][k], volts[s][1][k],
                          sim.probes[s].zero_voltage) for k in range(n)]
            assert got[sim.pub_probe[s].topic_name] == exp, s
        ks = [k for k in range(n) if (count0 + k) % every == 0]
        assert [m.position[0] for m in speed] == [yg[k, 12] for k in ks]
        assert [m.velocity[0] for m in speed] == [yg[k, 13] * math.pi / 30 for k in ks]
    finally:
        sim.destroy_node()


def test_only_subscribed_sample_topics_are_encoded_and_published(rclpy_context):
    """A sample topic nobody subscribes to costs nothing; one a subscriber matches is published
    in full from the next block on (the probes' noise does not depend on who listens).
    """
    import rclpy
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rod_rotor_sim.nodes.simulator import SimulatorNode
    sim = SimulatorNode(context=rclpy_context,
                        parameter_overrides=[Parameter('bearing.model', value='short')])
    listener = rclpy.create_node('listener', context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(sim)
    ex.add_node(listener)
    try:
        for _ in range(20):                       # nobody listens: nothing is encoded
            time.sleep(0.002)                     # (a tick without subscribers is ~free:
            sim._tick()                           # at 1x the grid needs wall time to pass)
        assert sim.published > 0 and not sim._encoders
        got = []
        listener.create_subscription(Vector3Stamped, '/rotor/bearing_b/probes',
                                     lambda m: got.append(m.header.stamp), 1000)
        pub = sim.pub_probe['bearing_b']
        wait_for(lambda: pub.get_subscription_count() > 0, spin=lambda: ex.spin_once(0.05),
                 what='the subscription to match')
        n0 = sim.published
        wait_for(lambda: len(got) >= 50, spin=lambda: ex.spin_once(0.01),
                 what='probe messages')
        # exactly that topic was encoded; its samples arrive at the grid spacing
        assert set(sim._encoders) == {'bearing_b/probes'}
        assert sim.published > n0
        t = np.array([s.sec + 1e-9 * s.nanosec for s in got])
        assert np.allclose(np.diff(t), 1.0 / sim.values['publish_rate_hz'], atol=1e-9)
    finally:
        ex.shutdown()
        listener.destroy_node()
        sim.destroy_node()


def test_derived_topics_go_out_as_the_bytes_of_the_typed_messages(rclpy_context, monkeypatch):
    """speed, keyphasor, waveform and /clock leave the node as pre-serialised CDR
    (RAW_DERIVED) that decodes to exactly the typed messages built from the same core output,
    byte for byte what rclpy serialises (alignment bytes aside); speed, keyphasor and waveform
    only while subscribed, /clock always.
    """
    from rclpy.parameter import Parameter
    from rclpy.publisher import Publisher
    from rclpy.serialization import deserialize_message, serialize_message
    from rod_rotor_sim.nodes import simulator_messages as M
    from rod_rotor_sim.nodes.simulator import RAW_DERIVED, SimulatorNode
    assert RAW_DERIVED
    sim = SimulatorNode(context=rclpy_context,
                        parameter_overrides=[Parameter('bearing.model', value='short')])
    try:
        sim.pacer.set_rtf(0.0, 0.0, 0.0)
        sent = {}
        # the class's publish (the node's own path: nothing replaced on the instances)
        monkeypatch.setattr(Publisher, 'publish',
                            lambda self, m: sent.setdefault(self.topic_name, []).append(m))
        for _ in range(40):                       # nobody subscribes: only /clock goes out
            sim._tick()
        assert set(sent) == {'/clock'} and sim.core.keyphasor._prev is not None
        sent.clear()
        monkeypatch.setattr(Publisher, 'get_subscription_count', lambda self: 1)
        sim._matched_at = -math.inf               # the counts read again at the next tick
        outs = []
        advance = sim.core.advance
        sim.core.advance = lambda n, **kw: outs.append(advance(n, **kw)) or outs[-1]
        while len(sent.get('/rotor/waveform', [])) < 3:
            sim._tick()
        expected = {'/rotor/speed': [m for o in outs for _, m in M.speed_samples(o)],
                    '/rotor/keyphasor': [M.keyphasor_msg(t, n) for o in outs
                                         for t, n in o.keyphasors],
                    '/rotor/waveform': [M.waveform_msg(r) for o in outs for r in o.waveform],
                    '/clock': [M.clock_msg(o.t_end) for o in outs]}
        for topic, msgs in expected.items():
            got = sent.get(topic, [])
            assert len(got) == len(msgs) > 0, topic
            for raw, msg in zip(got, msgs):
                assert type(raw) is bytes, topic
                assert deserialize_message(raw, type(msg)) == msg, topic
                ref = serialize_message(msg)
                assert len(raw) == len(ref) and all(
                    a == b or a == 0 for a, b in zip(raw, ref)), topic
    finally:
        sim.destroy_node()


def test_a_long_advance_splits_its_waveform_rows_into_whole_blocks_in_order():
    """One advance of many revolutions (a tick at real_time_factor 0) hands out every waveform
    row the resampler produced, in order, as blocks of ``block_samples`` rows, and carries the
    rest into the next advance (the blocks are cut from one concatenation per advance).
    """
    from rod_rotor_sim.nodes import ros_params as RP
    from rod_rotor_sim.nodes.sim_core import SimulatorCore
    values = {k: s.default for k, s in RP.simulator_specs().items()}
    core = SimulatorCore({**values, 'bearing.model': 'short'})
    rows = []
    push = core.wave.push

    def recording_push(t, y):
        tw, yw = push(t, y)
        rows.append(np.column_stack((tw, yw)))
        return tw, yw
    core.wave.push = recording_push
    spr, m = core.sim.steps_per_rev, core.block_samples
    blocks = []
    for revs in (0.3, 9.7, 0.4, 12.0):
        out = core.advance(int(revs * spr))
        blocks += out.waveform
    assert len(blocks) >= 20
    assert all(b.shape == (m, 16) and b.flags.c_contiguous for b in blocks)
    produced = np.vstack(rows)
    got = np.vstack(blocks)
    # every row produced so far is in a block or in the carried rest, in order, unchanged
    n = len(got)
    assert len(produced) - n == core._wave_n < m
    assert np.array_equal(got[:, :-1], produced[:n])
    assert np.all(np.diff(got[:, 0]) > 0)


def test_waveform_counted_only_while_unwanted_resumes_with_the_same_blocks():
    """advance(waveform=False) (the live node while nobody subscribes to the waveform) counts
    the waveform samples without computing them: afterwards the blocks are those of a core that
    computed them throughout (same rows, boundaries and stamps), the one in progress while
    unwanted is not handed out, and nothing else of the output changes.
    """
    from rod_rotor_sim.nodes import ros_params as RP
    from rod_rotor_sim.nodes.sim_core import SimulatorCore
    values = {k: s.default for k, s in RP.simulator_specs().items()}
    values['bearing.model'] = 'short'
    always, sometimes = SimulatorCore(values), SimulatorCore(values)
    spr = always.sim.steps_per_rev
    plan = [(0.6, True), (1.3, False), (0.2, False), (3.1, False), (0.45, True), (2.7, True),
            (0.3, False), (0.9, True), (4.0, True)]
    ref, got, unwanted = {}, {}, []
    for revs, wanted in plan:
        t_before = sometimes.sim_time
        a = always.advance(int(revs * spr))
        b = sometimes.advance(int(revs * spr), waveform=wanted)
        if not wanted:
            unwanted.append((t_before, b.t_end))
        assert np.array_equal(a.grid, b.grid) and a.keyphasors == b.keyphasors
        ref.update({blk[0, 0]: blk for blk in a.waveform})
        if not wanted:
            assert b.waveform == []
        got.update({blk[0, 0]: blk for blk in b.waveform})
    assert len(got) >= 5 and set(got) < set(ref)
    assert all(np.array_equal(blk, ref[t0]) for t0, blk in got.items())
    # missing: exactly the blocks with a sample in an advance that did not want them
    for t0, blk in ref.items():
        hit = any(blk[0, 0] <= te and blk[-1, 0] > ts for ts, te in unwanted)
        assert (t0 not in got) == hit, t0


def _cubic_interp_gathered(x, y, xq):
    """The former cubic_interp (stencils gathered into (m, p, p - 1) arrays): the reference."""
    y = np.asarray(y, dtype=float).reshape(len(x), -1)
    n = len(x)
    p = min(4, n)
    if p == 1:
        return np.repeat(y[:1], len(xq), axis=0)
    i = np.clip(np.searchsorted(x, xq, side='right') - 1, 0, n - 2)
    lo = np.clip(i - 1, 0, n - p)
    idx = lo[:, None] + np.arange(p)
    xs = x[idx]
    d = xq[:, None] - xs
    others = np.array([[m for m in range(p) if m != j] for j in range(p)], dtype=np.intp)
    q = d[:, others] / (xs[:, :, None] - xs[:, others])
    w = q[:, :, 0]
    for k in range(1, p - 1):
        w = w * q[:, :, k]
    return np.einsum('mp,mpk->mk', w, y[idx])


def test_cubic_interp_gives_the_bits_of_the_former_gathered_stencils():
    """cubic_interp (the waveform's and the publish grid's resampling; a compiled kernel
    since 2026-12-21) gives the bits of the former NumPy code for every stencil size (1 to 4
    samples), query placement and two or more columns (the published topics: the resampler's
    states, the waveform's channels); a single column, which np.einsum sums in another order,
    to the last bit.
    """
    from rod_rotor_sim.nodes.timing import cubic_interp
    rng = np.random.default_rng(22)
    for _ in range(400):
        n = int(rng.integers(1, 40))
        x = np.cumsum(rng.uniform(1e-3, 2.0, n))
        y = rng.normal(size=(n, int(rng.integers(1, 17))))
        xq = np.sort(rng.uniform(x[0], x[-1], int(rng.integers(0, 300))))
        xq[:min(2, len(xq))] = x[0]                 # queries on the nodes and the ends
        got, ref = cubic_interp(x, y, xq), _cubic_interp_gathered(x, y, xq)
        assert got.shape == ref.shape == (len(xq), y.shape[1])
        if y.shape[1] > 1:
            assert np.array_equal(got, ref)
        else:
            # the four products summed in another order: rounding of the samples' size
            assert np.allclose(got, ref, rtol=0, atol=1e-14 * np.abs(y).max())
    # queries in any order (the kernel walks on from the last query while they increase)
    for _ in range(100):
        n = int(rng.integers(2, 40))
        x = np.cumsum(rng.uniform(1e-3, 2.0, n))
        y = rng.normal(size=(n, 3))
        xq = rng.permutation(np.concatenate((x, rng.uniform(x[0], x[-1], 20))))
        assert np.array_equal(cubic_interp(x, y, xq), _cubic_interp_gathered(x, y, xq))
    # and a cubic is reproduced (the interpolation itself, not only its bits)
    x = np.cumsum(rng.uniform(0.1, 1.0, 30))
    xq = np.linspace(x[0], x[-1], 97)
    assert np.allclose(cubic_interp(x, x ** 3 - 2 * x, xq)[:, 0], xq ** 3 - 2 * xq,
                       rtol=1e-12, atol=1e-9)


def test_the_probe_pair_computes_both_probes_as_each_alone():
    """ProbePair.voltages (both probes in one array operation) gives, to the bit, each
    probe's own arithmetic: gap - (x ux + y uy), the runout at the body angle under it,
    -sensitivity x gap; noise and glitches from their streams in (sample, probe) order.
    """
    from rod_rotor_sim.nodes.probes import ProbePair, runout_pattern
    rng = np.random.default_rng(5)
    x, y = rng.normal(0, 1e-5, 37), rng.normal(0, 1e-5, 37)
    phi = np.cumsum(rng.uniform(0, 0.3, 37))
    pair = ProbePair(runout_pp=4e-6, seed=3)
    got = pair.voltages(x, y, phi)
    for v, a in zip(got, (pair.x_angle, pair.y_angle)):
        ux, uy = ProbePair.direction(a)
        gap = pair.gap - (x * ux + y * uy) + pair.runout_pp * runout_pattern(phi - a)
        assert np.array_equal(v, -pair.sensitivity * gap)
    noisy = ProbePair(noise_v=0.02, glitch_rate=200.0, seed=3)
    vx, vy = noisy.voltages(x, y, phi, dt=1e-3)
    quiet = ProbePair(seed=3).voltages(x, y, phi)
    noise = np.random.default_rng([3, 0]).normal(0.0, 0.02, (37, 2))
    u = np.random.default_rng([3, 1]).random((37, 2, 2))
    spikes = np.where(u[..., 0] < 0.2, np.where(u[..., 1] < 0.5, -2.0, 2.0), 0.0)
    assert np.count_nonzero(spikes) > 5
    assert np.array_equal(vx, quiet[0] + noise[:, 0] + spikes[:, 0])
    assert np.array_equal(vy, quiet[1] + noise[:, 1] + spikes[:, 1])
    one = ProbePair(noise_v=0.02, seed=3).voltages(1e-5, -2e-5, 0.1)
    assert np.ndim(one[0]) == 0 and one[0] != one[1]
