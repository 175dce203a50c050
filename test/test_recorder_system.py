"""Recorder with the real simulator/analyzer nodes: several rigs at once, long accelerated runs."""
from __future__ import annotations

import signal
import time

import pytest

from conftest import console_script, wait_for
from rod_rotor_sim.recording.logs import decoded_messages
from rod_rotor_sim.recording import McapLog

pytestmark = pytest.mark.ros


def _stamps(path, topic_suffix):
    """Per topic: list of header stamps [ns] of Vector3Stamped topics ending in the suffix."""
    out = {}
    for ch, _, _, m in decoded_messages(
            path, lambda t, ty: t.endswith(topic_suffix)
            and ty == 'geometry_msgs/msg/Vector3Stamped'):
        out.setdefault(ch.topic, []).append(m.header.stamp.sec * 1_000_000_000
                                            + m.header.stamp.nanosec)
    return out


def _node_names(node):
    return {f'{ns.rstrip("/")}/{n}' for n, ns in node.get_node_names_and_namespaces()}


# Slow: four simulator start-ups compile the numba kernels at once (each ~10 s of CPU) on a
# shared 2-core machine; the whole test took ~2 min there (passes with --run-slow).
@pytest.mark.slow
@pytest.mark.timeout(1000)
def test_four_simulators_one_recorder_lose_nothing(spawn, rclpy_context, tmp_path):
    import rclpy
    out = tmp_path / 'four.mcap'
    rate = 200.0
    rec = spawn(console_script('recorder'), '-o', out, '--ros-args', '-p',
                'topics:=["/rig[0-3]/.*/displacement", "/rig[0-3]/speed", "/parameter_events"]')
    sims = [spawn(console_script('simulator'), '--ros-args', '-r', f'__ns:=/rig{k}', '-p',
                  f'publish_rate_hz:={rate}', '-p',
                  f'publish_clock:={"true" if k == 0 else "false"}')
            for k in range(4)]
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    node = rclpy.create_node('watch', context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    speed_msgs = {k: 0 for k in range(4)}
    for k in range(4):
        node.create_subscription(JointState, f'/rig{k}/speed',
                                 lambda m, k=k: speed_msgs.__setitem__(k, speed_msgs[k] + 1), 50)
    t0 = time.monotonic()
    try:
        # four start-ups compile the kernels at once on a shared machine: allow for that
        wait_for(lambda: all(node.count_publishers(f'/rig{k}/disk_1/displacement') >= 1
                             and node.count_subscribers(f'/rig{k}/disk_1/displacement') >= 1
                             for k in range(4)), timeout=400, interval=0.2,
                 what='4 rigs recorded')
        t_found = time.monotonic() - t0
        # then until every rig has output >= 3 s of simulation time (speed is 50 Hz sim time)
        base = dict(speed_msgs)
        wait_for(lambda: all(speed_msgs[k] - base[k] >= 150 for k in range(4)), timeout=400,
                 spin=lambda: ex.spin_once(timeout_sec=0.05),
                 what='3 s of output from every rig')
        print(f'four rigs: found after {t_found:.0f} s, 3 s of output each after '
              f'{time.monotonic() - t0:.0f} s')
    finally:
        ex.remove_node(node)
        node.destroy_node()
    for s in sims:
        rc, text = s.stop(signal.SIGINT, timeout=30)
        assert rc == 0, text[-2000:]
    rc, text = rec.stop(signal.SIGINT, timeout=30)
    assert rc == 0, text
    log = McapLog(out)
    list(log.messages())
    assert log.scan.complete
    stamps = _stamps(out, '/displacement')
    assert sorted({t.split('/')[1] for t in stamps}) == ['rig0', 'rig1', 'rig2', 'rig3']
    step = int(round(1e9 / rate))
    for topic, ts in stamps.items():
        assert len(ts) > 50, topic
        gaps = [(a, b) for a, b in zip(ts, ts[1:]) if abs((b - a) - step) > step // 10]
        # from the first recorded sample on, every sample of the publish grid is there
        assert not gaps, f'{topic}: {len(gaps)} gaps, first {gaps[:3]}'


# Slow: 600 s simulated took 141 s wall (150 s with start-up) on the shared 2-core machine.
@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_long_accelerated_run_keeps_memory_flat(spawn, rclpy_context, tmp_path):
    """>= 10 simulated minutes as fast as possible; RSS of every node must stop growing.

    ``bearing.model:=fast`` (the table model, well above real time) at ``real_time_factor:=0``
    and a 100 Hz sample grid, so the recorder and analyzer keep up with the simulator; the
    waveform blocks (32 KB per revolution) still carry the full integration output.
    """
    import psutil
    import rclpy
    from sensor_msgs.msg import JointState
    out = tmp_path / 'long.mcap'
    rec = spawn(console_script('recorder'), '-o', out, '--ros-args', '-r', '__ns:=/rotor')
    sim = spawn(console_script('simulator'), '--ros-args', '-r', '__ns:=/rotor',
                '-p', 'bearing.model:=fast', '-p', 'real_time_factor:=0.0',
                '-p', 'publish_rate_hz:=100.0')
    ana = spawn(console_script('analyzer'), '--ros-args', '-r', '__ns:=/rotor')
    node = rclpy.create_node('watch', context=rclpy_context)
    latest = {'t': 0.0}

    def on_speed(m):
        latest['t'] = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
    node.create_subscription(JointState, '/rotor/speed', on_speed, 10)
    from rclpy.executors import SingleThreadedExecutor
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    procs = {'recorder': psutil.Process(rec.proc.pid), 'simulator': psutil.Process(sim.proc.pid),
             'analyzer': psutil.Process(ana.proc.pid)}
    samples = {k: [] for k in procs}
    target = 600.0
    t_wall = time.monotonic()
    try:
        deadline = time.monotonic() + 1000
        progress = (0.0, time.monotonic())
        while latest['t'] < target and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.2)
            if latest['t'] > progress[0]:
                progress = (latest['t'], time.monotonic())
            # a paused (diverged) or hung simulator: fail now, not after the deadline
            assert time.monotonic() - progress[1] < 120, \
                f'simulation time stuck at {latest["t"]:.1f} s for 120 s'
            frac = latest['t'] / target
            for k, p in procs.items():
                samples[k].append((frac, p.memory_info().rss))
        assert latest['t'] >= target, f'only {latest["t"]:.0f} s simulated'
        wall = time.monotonic() - t_wall
    finally:
        ex.remove_node(node)
        node.destroy_node()
    for p in (sim, ana, rec):
        rc, text = p.stop(signal.SIGINT, timeout=60)
        assert rc == 0, text[-2000:]
    print(f'\n{latest["t"]:.0f} s simulated in {wall:.0f} s wall')
    for k, series in samples.items():
        warm = [r for f, r in series if 0.2 <= f <= 0.3]
        end = [r for f, r in series if f >= 0.9]
        assert warm and end, k
        growth = (max(end) - max(warm)) / 1e6
        print(f'{k}: RSS {series[0][1] / 1e6:.1f} MB at start, {max(warm) / 1e6:.1f} MB at '
              f'20-30 %, {max(end) / 1e6:.1f} MB at the end, growth {growth:+.1f} MB')
        assert growth < 20.0, f'{k} grew {growth:.1f} MB over the last 70 % of the run'
    log = McapLog(out)
    n = sum(1 for ch, _, _ in log.messages() if ch.topic == '/rotor/waveform')
    assert log.scan.complete and not log.scan.problems
    assert n > 0.9 * target * 2141.8 / 60, f'{n} waveform blocks recorded'
    out.unlink()            # ~400 MB: do not leave it in pytest's kept temp folders
