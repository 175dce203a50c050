"""CPU cost of the analyzer, live (a simulator and an analyzer process over DDS) or offline
(its computations, :class:`rod_rotor_sim.analysis.stream.StreamAnalyzer`, in this process).

Live: ``python -m benchmarks.bench_analyzer [SECONDS] [REPEATS] [ANALYZER.py ...]``

Each ANALYZER.py is run as the analyzer (default: the installed ``rod_rotor_sim.nodes.analyzer``;
``-`` stands for it); with several, the runs alternate (A B A B ...) so a changing machine load
hits all alike.  Example, the analyzer before and after a change::

    git show HEAD:rod_rotor_sim/nodes/analyzer.py > /tmp/analyzer_head.py
    python -m benchmarks.bench_analyzer 20 3 /tmp/analyzer_head.py -

Printed per run: simulated seconds, achieved real-time factor, analyzer CPU [s per sim s = share
of a core at 1x], simulator CPU, load; then the median per analyzer.  A ratio, not a wall-clock
figure, is what to compare across machines.

Offline: ``python -m benchmarks.bench_analyzer offline [SECONDS] [OLD_ANALYZER.py] [profile]``

The demo scenario's timeline compressed to SECONDS of simulation (default 15: a third at wbar 1,
a fifth with the joint loosened, the rest the 300 rpm/s run-up to 3427 rpm into oil whip) is
simulated once by the simulator's core (waveform blocks, 1 kHz probe voltages); then the same
data goes through the analyzer several ways, CPU time [s per simulated second] each, in one run:
``block`` one push per waveform block (as the live node), ``engine`` one push per 0.05 s chunk
(the offline engine's simulation chunk), ``batch`` one push per 1 s of simulation, and with
OLD_ANALYZER.py an analyzer node file of before the move (e.g. ``git show
9a72dd1:rod_rotor_sim/nodes/analyzer.py``) driven in-process through its callbacks.  Printed:
the costs, the classifier's share of each, message building (``to_messages``), the wall time of
simulating and analysing together (one push per second) in one process and with the analyzer
in a second process (:class:`~rod_rotor_sim.analysis.stream.AnalyzerProcess`: it gains only
with a free core), and the ratios against the block path (and the old node); ``profile`` adds
the batch path's cProfile top 25.
"""
from __future__ import annotations

# one native (BLAS) thread, before numpy, as the nodes and the CLI run: a BLAS pool spinning
# against the other processes multiplies the cost of small fits (rod_rotor_sim/_threads.py)
import rod_rotor_sim._threads  # noqa: F401,I100

import os  # noqa: I100
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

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
    if 'offline' in argv:
        return offline(argv)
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


# ---------------------------------------------------------------------------- offline
CHUNK_S = 0.05                  # the offline engine's simulation chunk
BATCH_S = 1.0                   # the batch path's push


def demo_timeline(seconds: float):
    """Simulate the demo's phases compressed to ``seconds``: a list of chunks (t_end, probe
    samples {bearing: (t, v (m, 3))}, waveform blocks [(t, angle, rpm, q, contact)]).
    """
    return list(demo_chunks(seconds))


def demo_chunks(seconds: float):
    """:func:`demo_timeline` as a generator (simulated as it is consumed)."""
    from rod_rotor_sim.nodes import ros_params as RP
    from rod_rotor_sim.nodes.sim_core import SimulatorCore
    from rod_rotor_sim.params import load_config
    specs = RP.simulator_specs()
    values = {n: s.default for n, s in specs.items()}
    values.update({k: v for k, v in load_config('paper_rotor.yaml').values.items()
                   if k in specs})
    values.update({'bearing.model': 'fast', 'speed_rpm': 2141.8,
                   'unbalance.disk_2.phase_deg': 180.0, 'shaft.damping_beta': 6.0e-5})
    values = {n: specs[n].validate(v) for n, v in values.items()}
    core = SimulatorCore(values)
    phases = [(0.0, {'speed_ramp_rpm_per_s': 300.0}),
              (seconds / 3, {'contact.kb': 0.5 * values['contact.kb']}),
              (seconds * 8 / 15, {'speed_rpm': 3427.0})]
    t = 0.0
    while t < seconds - 1e-9:
        while phases and phases[0][0] <= t + 1e-9:
            core.apply(phases.pop(0)[1])
        t = round(t + CHUNK_S, 9)
        out = core.advance(core.steps_until(t))
        if out is None:
            raise RuntimeError('the simulator core paused')
        probes = {s: (out.t_grid, np.column_stack((vx, vy, np.full(len(vx),
                                                                   core.probes[s].zero_voltage))))
                  for s, (vx, vy) in out.volts.items()}
        blocks = [(r[:, 0], r[:, 1], r[:, 2], r[:, 3:15], r[:, 15]) for r in out.waveform]
        yield out.t_end, probes, blocks


class _ClassifyTimer:
    """Wraps classify.classify_motion to time it (the classifier is not the stream's code)."""

    def __init__(self):
        from rod_rotor_sim.analysis import classify
        self.mod, self.orig, self.cpu, self.calls = classify, classify.classify_motion, 0.0, 0

    def __enter__(self):
        def timed(*a, **k):
            c0 = time.process_time()
            try:
                return self.orig(*a, **k)
            finally:
                self.cpu += time.process_time() - c0
                self.calls += 1
        self.mod.classify_motion = timed
        return self

    def __exit__(self, *exc):
        self.mod.classify_motion = self.orig


def _values():
    from rod_rotor_sim.nodes import ros_params as RP
    return {n: s.default for n, s in RP.ANALYZER_SCHEMA.items()}


def run_stream(chunks, mode: str):
    """Feed the timeline to a StreamAnalyzer: ``mode`` block | engine | batch.  Returns
    (results, analyzer CPU [s], classifier CPU [s]).
    """
    from rod_rotor_sim.analysis.stream import StreamAnalyzer
    sa = StreamAnalyzer(_values(), timing=False)
    results = []
    per = max(1, round(BATCH_S / CHUNK_S)) if mode == 'batch' else 1
    with _ClassifyTimer() as ct:
        c0 = time.process_time()
        for i in range(0, len(chunks), per):
            part = chunks[i:i + per]
            for b in part[0][1]:
                t = np.concatenate([c[1][b][0] for c in part])
                v = np.concatenate([c[1][b][1] for c in part])
                results += sa.push_probes(b, t, v)
            blocks = [blk for c in part for blk in c[2]]
            if mode == 'block':
                for blk in blocks:
                    results += sa.push_waveform(*blk)
            else:
                results += sa.push_waveforms(blocks)
        cpu = time.process_time() - c0
    return results, cpu, ct.cpu


def _batches(chunks, per: int):
    """Group ``per`` chunks: (probes {bearing: (t, v)}, blocks) per group."""
    part = []
    for c in chunks:
        part.append(c)
        if len(part) == per:
            yield _merge(part)
            part = []
    if part:
        yield _merge(part)


def _merge(part):
    probes = {b: (np.concatenate([c[1][b][0] for c in part]),
                  np.concatenate([c[1][b][1] for c in part])) for b in part[0][1]}
    return probes, [blk for c in part for blk in c[2]]


def run_pipeline(seconds: float, process: bool) -> tuple[float, int]:
    """Simulate and analyse the timeline together, one analyzer push per BATCH_S: in this
    process after each batch, or (``process``) in an AnalyzerProcess that analyses batch k
    while this process simulates batch k + 1.  Returns (wall time [s], results).
    """
    from rod_rotor_sim.analysis.stream import AnalyzerProcess, StreamAnalyzer
    per = max(1, round(BATCH_S / CHUNK_S))
    n = 0
    w0 = time.perf_counter()
    if process:
        with AnalyzerProcess(_values()) as ap:
            for probes, blocks in _batches(demo_chunks(seconds), per):
                ap.push(probes, blocks)
                if ap.outstanding > 1:          # one batch in flight
                    n += len(ap.results())
            n += len(ap.close())
    else:
        sa = StreamAnalyzer(_values(), timing=False)
        for probes, blocks in _batches(demo_chunks(seconds), per):
            for b, (t, v) in probes.items():
                n += len(sa.push_probes(b, t, v))
            n += len(sa.push_waveforms(blocks))
    return time.perf_counter() - w0, n


def run_old_node(chunks, path: str):
    """An analyzer node file of before the move, in-process: its waveform and probe
    callbacks fed the timeline as messages (built before the clock starts), publishing
    disabled.  Returns (analyzer CPU [s], classifier CPU [s]).
    """
    import array
    import importlib.util
    import rclpy
    from sensor_msgs.msg import PointCloud2, PointField
    from rod_rotor_sim.nodes.fast_publish import Vector3StampedEncoder, split_stamps
    from rod_rotor_sim.nodes.sim_core import WAVEFORM_FIELDS
    spec = importlib.util.spec_from_file_location('bench_old_analyzer', path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    fields = [PointField(name=n, offset=8 * i, datatype=PointField.FLOAT64, count=1)
              for i, n in enumerate(WAVEFORM_FIELDS)]
    enc = {b: Vector3StampedEncoder(f'{b}/probes') for b in chunks[0][1]}
    feed = []
    for _, probes, blocks in chunks:
        for blk in blocks:
            m = PointCloud2()
            m.height, m.width = 1, len(blk[0])
            m.fields, m.point_step = fields, 8 * len(fields)
            m.data = array.array('B', np.column_stack(
                (blk[0], blk[1], blk[2], blk[3], blk[4])).tobytes())
            feed.append(('w', m))
        for b, (t, v) in probes.items():
            sec, nsec = split_stamps(t)
            feed += [('p', b, r) for r in enc[b].encode(sec, nsec, v[:, 0], v[:, 1], v[:, 2])]
    rclpy.init()
    try:
        node = mod.AnalyzerNode()
        for pub in node.publishers:
            pub.publish = lambda m: None
        node._poll_probes = lambda: None
        with _ClassifyTimer() as ct:
            c0 = time.process_time()
            for item in feed:
                if item[0] == 'w':
                    node._on_waveform(item[1])
                else:
                    node._on_probe(item[1], item[2])
            cpu = time.process_time() - c0
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return cpu, ct.cpu


def offline(argv) -> int:
    nums = [a for a in argv if a.replace('.', '', 1).isdigit()]
    seconds = float(nums[0]) if nums else 15.0
    old = [a for a in argv if a.endswith('.py')]
    c0 = time.process_time()
    chunks = demo_timeline(seconds)
    n_blocks = sum(len(c[2]) for c in chunks)
    print(f'timeline: {seconds:g} s of the demo, {n_blocks} waveform blocks, simulated in '
          f'{time.process_time() - c0:.2f} CPU s', flush=True)
    costs = {}
    for mode in ('block', 'engine', 'batch'):
        results, cpu, ccpu = run_stream(chunks, mode)
        costs[mode] = cpu
        print(f'{mode:>6}: {cpu / seconds:.4f} CPU s per sim s (classifier {ccpu / seconds:.4f}'
              f', the rest {(cpu - ccpu) / seconds:.4f}), {len(results)} results', flush=True)
    from rod_rotor_sim.nodes.analyzer_messages import to_messages
    c0 = time.process_time()
    to_messages(results, '/rotor/rotor_analyzer')
    print(f'to_messages (batch results): {(time.process_time() - c0) / seconds:.4f} CPU s per '
          f'sim s')
    for path in old:
        cpu, ccpu = run_old_node(chunks, path)
        costs[path] = cpu
        print(f'old node {path}: {cpu / seconds:.4f} CPU s per sim s (classifier '
              f'{ccpu / seconds:.4f})', flush=True)
    seq, n_seq = run_pipeline(seconds, process=False)
    par, n_par = run_pipeline(seconds, process=True)
    print(f'simulation + analysis, wall: one process {seq:.2f} s, analyzer in a second process '
          f'{par:.2f} s (ratio {par / seq:.2f}; {n_seq} = {n_par} results)', flush=True)
    base = costs['block']
    print('ratios (block path = 1): ' + ', '.join(
        f'{k} {v / base:.3f}' for k, v in costs.items()))
    for path in old:
        print(f'speed-up against {path}: block {costs[path] / costs["block"]:.1f}x, engine '
              f'{costs[path] / costs["engine"]:.1f}x, batch {costs[path] / costs["batch"]:.1f}x')
    if 'profile' in argv:
        import cProfile
        import pstats
        prof = cProfile.Profile()
        prof.enable()
        run_stream(chunks, 'batch')
        prof.disable()
        pstats.Stats(prof).sort_stats('tottime').print_stats(25)
    return 0


if __name__ == '__main__':
    sys.exit(main())
