"""CPU cost of the live analyzer at 1x real time: simulator (defaults: fast bearings, 1 kHz)
plus one analyzer process, CPU seconds of the analyzer per simulated second.

``python -m benchmarks.bench_analyzer [SECONDS] [REPEATS] [ANALYZER.py ...]``

Each ANALYZER.py is run as the analyzer (default: the installed ``rod_rotor_sim.nodes.analyzer``;
``-`` stands for it); with several, the runs alternate (A B A B ...) so a changing machine load
hits all alike.  Example, the analyzer before and after a change::

    git show HEAD:rod_rotor_sim/nodes/analyzer.py > /tmp/analyzer_head.py
    python -m benchmarks.bench_analyzer 20 3 /tmp/analyzer_head.py -

Printed per run: simulated seconds, achieved real-time factor, analyzer CPU [s per sim s = share
of a core at 1x], simulator CPU, load; then the median per analyzer.  A ratio, not a wall-clock
figure, is what to compare across machines.
"""
from __future__ import annotations

import os
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BIN = Path(sys.executable).parent
RUNNER = 'import runpy, sys; sys.argv = [sys.argv[1]] + sys.argv[2:]; ' \
         'runpy.run_path(sys.argv[0], run_name="__main__")'


def _cpu(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def run_once(analyzer: str, seconds: float, env: dict) -> dict:
    import rclpy
    from rosgraph_msgs.msg import Clock
    ana_cmd = [str(BIN / 'analyzer')] if analyzer == '-' else \
        [sys.executable, '-c', RUNNER, analyzer]
    sim = subprocess.Popen([str(BIN / 'simulator')], env=env, stdout=subprocess.DEVNULL,
                           stderr=subprocess.STDOUT)
    ana = subprocess.Popen(ana_cmd, env=env, stdout=subprocess.DEVNULL,
                           stderr=subprocess.STDOUT)
    rclpy.init()
    node = rclpy.create_node('bench_analyzer_clock')
    last = [None]
    node.create_subscription(Clock, '/clock', lambda m: last.__setitem__(
        0, m.clock.sec + 1e-9 * m.clock.nanosec), 10)
    try:
        deadline = time.monotonic() + 120.0
        while (last[0] is None or last[0] < 5.0) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)       # start-up, compile, discovery
        if last[0] is None:
            raise RuntimeError('no /clock from the simulator')
        c0, s0, w0, cs0 = _cpu(ana.pid), last[0], time.monotonic(), _cpu(sim.pid)
        while time.monotonic() - w0 < seconds:
            rclpy.spin_once(node, timeout_sec=0.1)
        c1, s1, w1, cs1 = _cpu(ana.pid), last[0], time.monotonic(), _cpu(sim.pid)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for p in (ana, sim):
            p.send_signal(signal.SIGINT)
        for p in (ana, sim):
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
    return {'sim_s': s1 - s0, 'rtf': (s1 - s0) / (w1 - w0), 'cpu': (c1 - c0) / (s1 - s0),
            'sim_cpu': (cs1 - cs0) / (w1 - w0), 'load': os.getloadavg()[0]}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    # numbers and analyzer files only (``python -m benchmarks bench_analyzer`` passes its filter)
    nums = [a for a in argv if a.replace('.', '', 1).isdigit()]
    seconds = float(nums[0]) if nums else 20.0
    repeats = int(float(nums[1])) if len(nums) > 1 else 1
    analyzers = [a for a in argv if a == '-' or a.endswith('.py')] or ['-']
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(random.Random(os.getpid()).randint(150, 200))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='bench_analyzer_log_'))
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE',
                                           'ROS_LOG_DIR')})
    results = {a: [] for a in analyzers}
    for _ in range(repeats):
        for a in analyzers:
            r = run_once(a, seconds, env)
            results[a].append(r['cpu'])
            name = 'installed analyzer' if a == '-' else a
            print(f"{name}: {r['sim_s']:.1f} sim s, rtf {r['rtf']:.3f}, analyzer "
                  f"{r['cpu']:.3f} CPU s per sim s, simulator {r['sim_cpu']:.0%} of a core, "
                  f"load {r['load']:.2f}", flush=True)
    for a, v in results.items():
        name = 'installed analyzer' if a == '-' else a
        print(f'median {name}: {statistics.median(v):.3f} CPU s per sim s ({len(v)} runs)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
