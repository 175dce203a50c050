"""Benchmark of the live rig: simulator + analyzer together, against a plain rclpy baseline.

``python -m benchmarks.bench_nodes [seconds] [--publishing] [--tick] [--rig] [--before TREE]``
(default 10 s per measurement; ``--publishing``: only section 4; ``--tick``: only section 5 and
then section 6; ``--rig``: only section 6; ``--before TREE``: section 6 against the code in
TREE, e.g. ``mkdir /tmp/old && git archive COMMIT rod_rotor_sim config | tar -x -C /tmp/old``).

1. Baseline: a bare rclpy process publishing ``Vector3Stamped`` from a 1 kHz timer (the best a
   Python node can do here).
2. The rig: ``simulator`` alone, then ``simulator`` + ``analyzer`` (``short`` bearings,
   real_time_factor 1, 1 kHz), each in its own process; this process subscribes to
   ``bearing_a/displacement``, ``keyphasor``, ``analysis/poincare`` and ``/diagnostics`` like a
   monitoring tool.
3. The achievable real-time factor of each bearing model (``real_time_factor:=0``).
4. Publishing cost: the simulator alone with its defaults, CPU share at 1x real time and the
   achievable real-time factor, with the former typed publishing of the sample topics (patched
   in, same run) against the pre-serialised CDR publishing (nodes/fast_publish.py).
5. Tick cost: the simulator alone with its defaults at several integration-timer periods
   (``TICK_S`` patched in) with and without the publishers' default QoS-event handlers: CPU
   share at 1x, latency of ``bearing_a/displacement``, achievable real-time factor; ratios
   against the former 2 ms tick with the handlers, same run.  The simulator publishes only
   the sample topics somebody subscribes to, so a last row runs the 10 ms tick with the
   recorder (another process) subscribed to every topic.
6. The rig at 1x real time: CPU per process -- simulator, analyzer, monitor (the alarms),
   recorder on every topic, dashboard with its page open in headless Chromium when installed
   (the browser's drawing is printed apart: not the rig's) -- and the rig's total; the
   simulator alone (CPU at 1x, achievable real-time factor with the probe as its one
   subscriber) with its former run and publish paths patched back in (an executor timer for
   the tick, typed speed/keyphasor/waveform//clock messages) against today's, same run; every
   CPU figure also as a ratio to a bare rclpy process publishing Vector3Stamped at 1 kHz (the
   least a Python publisher pays here), measured in the same run.  The simulator-alone
   variants run ``SIM_PASSES`` times, alternating, and (with ``perf``) print the simulator's
   instructions per simulated second beside its CPU seconds: on this shared machine a pass's
   CPU and wall figures move with the others' load by a factor of 2 and more.

Metrics: delivered rate [msg/s wall]; loss (missing stamps on the 1 ms grid / missing sequence
numbers); latency = receive wall time (for ``bearing_a/displacement`` the middleware's reception
time: the probe takes that topic in batches) minus the sample's due time, the due time being the
smallest receive-minus-stamp offset within each second (so latency includes the batching of the
2 ms pacing tick and scheduling stalls, while a pacing slip shows in the real-time factor),
p50/p99; achieved real-time factor = simulation seconds per wall second at the subscriber;
analyzer lag = arrival of the Poincaré point minus arrival of the same revolution's keyphasor.
The rig's figures are printed as ratios against the baseline of the same run.
"""
from __future__ import annotations

import math
import os
import select
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BIN = Path(sys.executable).parent
BASELINE = r'''
import sys, time, rclpy
from geometry_msgs.msg import Vector3Stamped
from rclpy.executors import ExternalShutdownException
rclpy.init()
node = rclpy.create_node('bench_baseline')
pub = node.create_publisher(Vector3Stamped, '/bench/baseline', 500)
msg = Vector3Stamped()
seq = [0]
def tick():
    ns = time.time_ns()
    msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 10**9, ns % 10**9
    msg.vector.x = float(seq[0]); seq[0] += 1
    pub.publish(msg)
node.create_timer(0.001, tick)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
rclpy.try_shutdown()
'''

# the former typed publishing of the sample topics (before nodes/fast_publish.py), patched
# into the same simulator for a same-run baseline of the publishing cost
LEGACY_SIM = r'''
import math, sys
from sensor_msgs.msg import JointState
from rod_rotor_sim.nodes import simulator as S


def _publish_samples(self, out):
    from geometry_msgs.msg import Vector3Stamped
    tg, yg, volts = out.t_grid, out.grid, out.volts
    msgs = self.__dict__.setdefault('_legacy_msgs', {})
    rows = yg.tolist()
    vrows = {s: (v[0].tolist(), v[1].tolist()) for s, v in volts.items()}
    speed = set(out.speed_rows.tolist())
    for k, tk in enumerate(tg.tolist()):
        row = rows[k]
        ns = int(round(tk * 1e9))
        sec, nsec = ns // 1_000_000_000, ns % 1_000_000_000
        for pubs, layout in ((self.pub_disp, S.DISPLACEMENT), (self.pub_swing, S.SWING)):
            for s, ix, iy in layout:
                m = msgs.setdefault((id(pubs), s), Vector3Stamped())
                m.header.frame_id = s
                m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
                m.vector.x, m.vector.y = row[ix], row[iy]
                pubs[s].publish(m)
        for s, _, _ in S.BEARINGS:
            m = msgs.setdefault(('probe', s), Vector3Stamped())
            m.header.frame_id = f'{s}/probes'
            m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
            m.vector.x, m.vector.y = vrows[s][0][k], vrows[s][1][k]
            m.vector.z = self.probes[s].zero_voltage
            self.pub_probe[s].publish(m)
        if k in speed:
            js = JointState(name=['shaft'], position=[row[12]],
                            velocity=[row[13] * math.pi / 30.0])
            js.header.stamp.sec, js.header.stamp.nanosec = sec, nsec
            js.header.frame_id = 'shaft'
            self.pub_speed.publish(js)


S.SimulatorNode._publish_samples = _publish_samples
sys.exit(S.main(['simulator'] + sys.argv[1:]))
'''


# the simulator with its integration tick (and the former default QoS-event handlers) patched
TICK_SIM = r'''
import os, sys
from rod_rotor_sim.nodes import simulator as S
S.TICK_S = float(os.environ['BENCH_TICK_S'])
if os.environ.get('BENCH_EVENT_HANDLERS') == '1':      # the former default: rclpy's handlers
    S.PublisherEventCallbacks = lambda **kw: None
sys.exit(S.main(['simulator'] + sys.argv[1:]))
'''


def _measure_sim(probe, env, cmd, seconds):
    """(CPU share at 1x, stream stats at 1x, achieved real-time factor at RTF 0)."""
    out = []
    for rtf in ('1.0', '0.0'):
        p = _start(cmd + ['--ros-args', '-p', f'real_time_factor:={rtf}'], env)
        probe.diag.clear()
        name = '/rotor/rotor_simulator: pacing'
        probe.spin_for(120.0, until=lambda: float(
            probe.diag.get(name, {}).get('sim_time_s', 0)) > 1.0)
        probe.spin_for(1.0)
        c0, w0 = _cpu_seconds(p.pid), time.monotonic()
        probe.record(seconds)
        c1, w1 = _cpu_seconds(p.pid), time.monotonic()
        ach = probe.diag.get(name, {}).get('achieved_rtf', 'n/a')
        st = stream_stats(probe.rx['disp'], seconds, grid=1e-3)
        _stop(p)
        out.append(((c1 - c0) / (w1 - w0), st, ach))
    return out[0][0], out[0][1], out[1][2]


def tick_cost(probe, env, seconds) -> None:
    """The simulator alone with its defaults at several ticks, with/without event handlers."""
    print('\n| simulator alone, defaults | CPU at 1x, % of a core | ratio | delivered '
          'bearing_a/displacement, msg/s | loss | latency p50 / p99, ms | '
          'achievable real-time factor (RTF 0) |')
    print('|---|---|---|---|---|---|---|')
    base = None
    for tick, handlers in ((0.002, '1'), (0.002, '0'), (0.005, '0'), (0.010, '0'),
                           (0.020, '0')):
        e = dict(env, BENCH_TICK_S=str(tick), BENCH_EVENT_HANDLERS=handlers)
        cpu, st, ach = _measure_sim(probe, e, [sys.executable, '-c', TICK_SIM], seconds)
        base = base or cpu
        label = (f'tick {tick * 1e3:g} ms, '
                 + ('default QoS-event handlers' if handlers == '1' else 'no event handlers'))
        print(f"| {label} | {cpu:.0%} | {cpu / base:.2f} | {st['rate']:.0f} | "
              f"{st['loss']:.2%} | {st['p50_ms']:.1f} / {st['p99_ms']:.1f} | {ach} |",
              flush=True)
    # the simulator publishes only the sample topics somebody subscribes to: the rows above
    # pay for bearing_a/displacement only; with the recorder every topic is matched
    with tempfile.TemporaryDirectory() as tmp:
        rec = _start([BIN / 'recorder', '--ros-args', '-p',
                      f'output:={Path(tmp) / "bench.mcap"}'], env)
        try:
            e = dict(env, BENCH_TICK_S='0.01', BENCH_EVENT_HANDLERS='0')
            cpu, st, ach = _measure_sim(probe, e, [sys.executable, '-c', TICK_SIM], seconds)
        finally:
            _stop(rec)
    print(f"| tick 10 ms, no event handlers, recorder subscribed to every topic | {cpu:.0%} | "
          f"{cpu / base:.2f} | {st['rate']:.0f} | {st['loss']:.2%} | "
          f"{st['p50_ms']:.1f} / {st['p99_ms']:.1f} | {ach} |", flush=True)


def publishing_cost(probe, env, seconds) -> None:
    """The simulator alone with its defaults: CPU share at real_time_factor 1 and the
    achievable factor at real_time_factor 0, for the former typed publishing (every sample
    topic, patched in) and today's pre-serialised CDR publishing (only the sample topics the
    probe subscribes to), in the same run.
    """
    print('\n| simulator alone, defaults | CPU at 1x real time, % of a core | '
          'delivered bearing_a/displacement, msg/s | achievable real-time factor (RTF 0) |')
    print('|---|---|---|---|')
    res = {}
    for label, cmd in (('typed messages (before)', [sys.executable, '-c', LEGACY_SIM]),
                       ('pre-serialised CDR (now)', [BIN / 'simulator'])):
        cpu, st, ach = _measure_sim(probe, env, cmd, seconds)
        res[label] = cpu
        print(f"| {label} | {cpu:.0%} | {st['rate']:.0f} | {ach} |", flush=True)
    a, b = res.values()
    print(f'CPU ratio at 1x (pre-serialised / typed, same run): {b / a:.2f}')


# the simulator with its run loop and derived-topic publishing switched (the former ones: an
# executor timer for the tick, typed speed/keyphasor/waveform//clock messages)
RIG_SIM = r"""
import os, sys
from rod_rotor_sim.nodes import simulator as S
S.TICK_THREAD = os.environ.get('BENCH_TICK_THREAD', '1') == '1'
S.RAW_DERIVED = os.environ.get('BENCH_RAW_DERIVED', '1') == '1'
sys.exit(S.main(['simulator'] + sys.argv[1:]))
"""


def _baseline_cpu(probe, env, seconds) -> float:
    """CPU share [cores] of the bare rclpy 1 kHz Vector3Stamped publisher (BASELINE)."""
    p = _start([sys.executable, '-c', BASELINE], env)
    try:
        probe.spin_for(30.0, until=lambda: probe.node.count_publishers('/bench/baseline') > 0)
        probe.spin_for(1.0)
        c0, w0 = _cpu_seconds(p.pid), time.monotonic()
        probe.spin_for(seconds)
        return (_cpu_seconds(p.pid) - c0) / (time.monotonic() - w0)
    finally:
        _stop(p)


PACING = '/rotor/rotor_simulator: pacing'
SIM_PASSES = 2          # section 6: the simulator-alone variants measured this often, alternating


def _pacing_mark(probe, pids) -> tuple[float, float, dict]:
    """(simulation time [s], wall time, CPU seconds per pid) at the arrival of the next
    pacing status of the simulator (1 Hz): simulation-time progress and CPU over the same span.
    The simulation time is NaN if no new status came within 5 s (a stale one would pair an old
    simulation time with today's CPU and wall time).
    """
    n = probe.diag_seen.get(PACING, 0)
    probe.spin_for(5.0, until=lambda: probe.diag_seen.get(PACING, 0) > n)
    wall = time.monotonic()
    cpu = {k: _cpu_seconds(pid) for k, pid in pids.items()}
    fresh = probe.diag_seen.get(PACING, 0) > n
    sim = float(probe.diag.get(PACING, {}).get('sim_time_s', 'nan')) if fresh else math.nan
    return sim, wall, cpu


class InstructionCounter:
    """Instructions retired by one child process (all its threads) over chosen spans:
    ``perf stat`` runs it with counting off and switches counting on and off through its
    control FIFO (CPU seconds on this shared 2-core machine vary with the others' load, the
    instruction count much less).  ``available`` is False without ``perf``.
    """

    def __init__(self):
        self.available = shutil.which('perf') is not None
        self._dir = tempfile.mkdtemp(prefix='bench_perf_')
        self._ctl = self._ack = None
        self.count = 0

    def command(self, cmd) -> list:
        if not self.available:
            return list(cmd)
        ctl, ack = (os.path.join(self._dir, n) for n in ('ctl', 'ack'))
        for f in (ctl, ack):
            if os.path.exists(f):
                os.unlink(f)
            os.mkfifo(f)
        self.out = os.path.join(self._dir, 'stat.csv')
        return ['perf', 'stat', '-e', 'instructions', '-x,', '-D', '-1', '--control',
                f'fifo:{ctl},{ack}', '-o', self.out, '--'] + list(cmd)

    def _send(self, word: str) -> None:
        if self._ctl is None:
            deadline = time.monotonic() + 10.0
            while self._ctl is None:        # perf opens the FIFO's read end at its start
                try:
                    self._ctl = os.open(os.path.join(self._dir, 'ctl'),
                                        os.O_WRONLY | os.O_NONBLOCK)
                except OSError:
                    if time.monotonic() > deadline:
                        raise RuntimeError('perf stat did not open its control FIFO')
                    time.sleep(0.05)
            self._ack = os.open(os.path.join(self._dir, 'ack'), os.O_RDONLY | os.O_NONBLOCK)
        os.write(self._ctl, word.encode() + b'\n')
        select.select([self._ack], [], [], 2.0)
        os.read(self._ack, 64)

    def enable(self) -> None:
        if self.available:
            self._send('enable')

    def disable(self) -> None:
        if self.available:
            self._send('disable')

    def finish(self) -> float:
        """Instructions counted (the process has ended); NaN without perf or a count."""
        for fd in (self._ctl, self._ack):
            if fd is not None:
                os.close(fd)
        self._ctl = self._ack = None
        if not self.available:
            return math.nan
        for line in Path(self.out).read_text().splitlines():
            cells = line.split(',')
            if len(cells) > 2 and cells[2].startswith('instructions'):
                return float(cells[0]) if cells[0].isdigit() else math.nan
        return math.nan


def _workload_pid(perf_pid: int) -> int:
    """The pid of the command ``perf stat`` runs (its one child)."""
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        kids = Path(f'/proc/{perf_pid}/task/{perf_pid}/children').read_text().split()
        if kids:
            return int(kids[0])
        time.sleep(0.02)
    raise RuntimeError('perf stat started no command')


def _measure_sim_per_sim_s(probe, env, cmd, seconds) -> dict:
    """The simulator alone: at real_time_factor 1 its CPU share and CPU seconds per simulated
    second, the latency of bearing_a/displacement; at 0 the achieved factor, the simulated
    seconds per CPU second (what it would reach on a core of its own) and the messages the
    probe, its one subscriber, got.  With ``perf``, the simulator's instructions (every
    thread) per simulated second over the same spans too.
    """
    res = {}
    for rtf in ('1.0', '0.0'):
        # the previous simulator gone and its last statuses taken first: they arrived while
        # this process waited for it to end, and the first pacing mark of the next pass paired
        # one of them with the new simulator's (a negative simulated span, twice under load)
        probe.spin_for(30.0, until=lambda: probe.node.count_publishers('/rotor/keyphasor') == 0)
        probe.spin_for(0.5)
        counter = InstructionCounter()
        p = _start(counter.command(cmd + ['--ros-args', '-p', f'real_time_factor:={rtf}']),
                   env)
        sim_pid = _workload_pid(p.pid) if counter.available else p.pid
        try:
            probe.diag.clear()
            probe.spin_for(120.0, until=lambda: float(
                probe.diag.get(PACING, {}).get('sim_time_s', 0)) > 1.0)
            s0, w0, c0 = _pacing_mark(probe, {'sim': sim_pid})
            counter.enable()
            probe.record(seconds)
            s1, w1, c1 = _pacing_mark(probe, {'sim': sim_pid})
            counter.disable()
        finally:
            if counter.available and p.poll() is None:
                os.kill(sim_pid, signal.SIGINT)     # perf stat ends with its command
                try:
                    p.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    pass
            _stop(p)
        cpu, sim, wall = c1['sim'] - c0['sim'], s1 - s0, w1 - w0
        if not sim > 0.0:              # marks of two processes: no figure rather than a wrong one
            sim = math.nan
        instructions = counter.finish()
        st = stream_stats(probe.rx['disp'], seconds, grid=1e-3)
        if rtf == '1.0':
            res.update(cpu=cpu / wall, cpu_per_sim=cpu / sim, rtf1=sim / wall,
                       p50=st['p50_ms'], p99=st['p99_ms'], rate=st['rate'],
                       ginstr1=instructions * 1e-9 / sim)
        else:
            res.update(rtf0=sim / wall, rtf0_per_cpu=sim / cpu, rate0=st['rate'],
                       loss0=st['loss'], ginstr0=instructions * 1e-9 / sim)
    return res


def rig_cost(probe, env, seconds, before: str | None = None) -> None:
    """Section 6: the simulator alone and the whole rig at 1x, now against the former run and
    publish paths (switched back in the same code) or, with ``before`` (a source tree of an
    earlier commit, e.g. ``git archive``), against that code; see the module docstring.
    """
    base = _baseline_cpu(probe, env, seconds)
    print(f'\nbaseline: bare rclpy 1 kHz Vector3Stamped publisher {base:.1%} of a core '
          f'(load {os.getloadavg()[0]:.2f})')
    print('\n| simulator alone, defaults | CPU at 1x, % of a core | CPU s per simulated s '
          '| / baseline | G instructions per simulated s at 1x | latency p50 / p99, ms | '
          'real-time factor at RTF 0: achieved / per CPU s (own core) | RTF 0: G instructions '
          'per simulated s | RTF 0: the probe got, msg/s (loss) |')
    print('|---|---|---|---|---|---|---|---|---|')
    rig_sim = [sys.executable, '-c', RIG_SIM]
    if before:
        old_env = dict(env, PYTHONPATH=os.pathsep.join(
            [before] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p]))
        variants = ((f'before ({before})', old_env, [BIN / 'simulator']),
                    ('now', env, rig_sim))
    else:
        variants = (('former: executor timer, typed derived topics',
                     dict(env, BENCH_TICK_THREAD='0', BENCH_RAW_DERIVED='0'), rig_sim),
                    ('now: own tick loop, CDR derived topics', env, rig_sim))
    # alternating passes: on this shared machine one pass's wall and CPU figures move with the
    # others' load by a factor of 2 and more; the instruction counts much less
    for rep in range(SIM_PASSES):
        former = None
        for label, e, cmd in variants:
            r = _measure_sim_per_sim_s(probe, e, cmd, seconds)
            ratio = '' if former is None else (
                f" (CPU s {r['cpu_per_sim'] / former['cpu_per_sim']:.2f} / instructions "
                f"{r['ginstr1'] / former['ginstr1']:.2f} per simulated s at 1x, "
                f"{r['ginstr0'] / former['ginstr0']:.2f} at RTF 0, of the former)")
            former = former or r
            print(f"| {label}, pass {rep + 1}{ratio} | {r['cpu']:.0%} (achieved "
                  f"{r['rtf1']:.2f}x) | {r['cpu_per_sim']:.3f} | {r['cpu_per_sim'] / base:.2f} "
                  f"| {r['ginstr1']:.3f} | {r['p50']:.1f} / {r['p99']:.1f} | {r['rtf0']:.1f} / "
                  f"{r['rtf0_per_cpu']:.1f} | {r['ginstr0']:.3f} | {r['rate0']:.0f} "
                  f"({r['loss0']:.2%}) |", flush=True)
    print(f'(load {os.getloadavg()[0]:.2f})')
    rigs = [(label, _rig_at_1x(probe, e, seconds)) for label, e, _ in
            (variants if before else variants[1:])]
    _print_rigs(rigs, base)
    _print_issue_figures(r, rigs[-1][1])


def _print_issue_figures(sim: dict, rig: dict) -> None:
    """The figures issue 22 names, of today's code: the simulator alone (defaults, the probe
    its one subscriber) and the rig at 1x.
    """
    p50 = rig.get('lat_p50')
    print(f"\nissue 22 figures (load {os.getloadavg()[0]:.2f}; CPU shares are CPU seconds per "
          f"wall second of each process): simulator alone at 1x {sim['cpu']:.0%} of a core, "
          f"{sim['ginstr1']:.3f} G instructions per simulated s (target <= 25 %); achievable "
          f"real-time factor with one subscriber {sim['rtf0']:.1f} achieved, "
          f"{sim['rtf0_per_cpu']:.1f} simulated s per CPU s of the simulator, "
          f"{sim['ginstr0']:.3f} G instructions per simulated s (target >= 30); the rig at 1x "
          f"(simulator + analyzer + monitor + recorder + dashboard) "
          f"{rig['share']['**rig total**']:.0%} of a core; dashboard "
          f"{rig['share']['dashboard']:.0%} of a core (target <= 25 %); dashboard latency "
          f"sample -> screen p50 {'n/a' if p50 is None else f'{p50:.0f} ms'} (target <= "
          f"250 ms)", flush=True)


RIG = ('simulator', 'analyzer', 'monitor', 'recorder', 'dashboard')


def _print_rigs(rigs, base) -> None:
    for label, r in rigs:
        print(f"\nthe rig at 1x real time, {label}: {r['wall']:.1f} s wall, {r['sim']:.1f} s "
              f"simulated (achieved real-time factor {r['sim'] / r['wall']:.2f}), load "
              f"{r['load']:.2f}; {r['latency']}")
    print('\n| process | ' + ' | '.join(
        f'{label}: CPU % of a core / CPU s per simulated s / per baseline' for label, _ in rigs)
        + (' | ratio (last / first, per simulated s) |' if len(rigs) > 1 else ' |'))
    print('|---|' + '---|' * (len(rigs) + (len(rigs) > 1)))
    for n in RIG + ('**rig total**', '(chromium, not the rig)'):
        cells = []
        for _, r in rigs:
            share, per_sim = r['share'].get(n), r['per_sim'].get(n)
            cells.append('–' if share is None else
                         f"{share:.0%} / {per_sim:.3f} / {per_sim / base:.2f}"
                         + ('' if r['rc'].get(n) is None else f" (exited {r['rc'][n]})"))
        if len(rigs) > 1:
            a, b = rigs[0][1]['per_sim'].get(n), rigs[-1][1]['per_sim'].get(n)
            cells.append(f'{b / a:.2f}' if a and b else '–')
        print(f'| {n} | ' + ' | '.join(cells) + ' |', flush=True)


def _rig_at_1x(probe, env, seconds) -> dict:
    """The rig's processes at 1x (the page open in Chromium when installed): CPU share and
    CPU seconds per simulated second of each, their total, and the page's latency.
    """
    from benchmarks.bench_dashboard import chromium_path, free_port, open_page
    port = free_port()
    tmp = tempfile.mkdtemp(prefix='bench_rig_')
    procs = {}
    browser = None
    try:
        for name, args in (('analyzer', []), ('monitor', []),
                           ('recorder', ['--ros-args', '-p',
                                         f'output:={Path(tmp) / "rig.mcap"}']),
                           ('dashboard', ['--port', str(port)]), ('simulator', [])):
            procs[name] = _start([BIN / name] + args, env)
        probe.diag.clear()
        probe.spin_for(120.0, until=lambda: float(
            probe.diag.get(PACING, {}).get('sim_time_s', 0)) > 1.0)
        latency = 'no browser (chromium not installed): the dashboard serves no page'
        lat_p50 = None
        browser_cpu = None
        if chromium_path() is not None:
            browser, browser_cpu = open_page(port, probe.spin_for)
        probe.spin_for(1.0)
        browser_cpu = browser_cpu or (lambda: 0.0)
        pids = {n: q.pid for n, q in procs.items()}
        b0 = browser_cpu()
        s0, w0, c0 = _pacing_mark(probe, pids)
        probe.record(seconds)
        s1, w1, c1 = _pacing_mark(probe, pids)
        b1 = browser_cpu()
        if browser is not None:
            from benchmarks.bench_dashboard import latency_parts
            lat = np.array(browser.evaluate('window.rrs_latency_ms || []') or [], dtype=float)
            lat_p50 = float(np.percentile(lat, 50)) if lat.size else None
            latency = (f'dashboard sample-to-screen latency p50 {lat_p50:.0f} '
                       f'ms, p90 {np.percentile(lat, 90):.0f} ms over {lat.size} refreshes; '
                       + latency_parts(browser) if lat.size else 'no dashboard refresh drawn')
        rc = {n: q.poll() for n, q in procs.items()}
    finally:
        if browser is not None:
            browser.close()
        _stop(*procs.values())
    wall, sim = w1 - w0, s1 - s0
    share = {n: (c1[n] - c0[n]) / wall for n in procs}
    per_sim = {n: (c1[n] - c0[n]) / sim for n in procs}
    share['**rig total**'], per_sim['**rig total**'] = sum(share.values()), sum(per_sim.values())
    if browser is not None:
        share['(chromium, not the rig)'] = (b1 - b0) / wall
        per_sim['(chromium, not the rig)'] = (b1 - b0) / sim
    return {'wall': wall, 'sim': sim, 'share': share, 'per_sim': per_sim, 'rc': rc,
            'latency': latency, 'lat_p50': lat_p50, 'load': os.getloadavg()[0]}


_DOMAIN_LOCK = []     # the claimed ROS_DOMAIN_ID's lock file, held while this process runs


def _env() -> dict:
    env = dict(os.environ)
    if 'ROS_DOMAIN_ID' not in env:
        # claimed like the live rig's (101..200: never the tests' 1..100), so that no other run
        # on this machine publishes a pacing status into this benchmark's domain
        from rod_rotor_sim.nodes.isolation import claim_domain_id
        domain, lock = claim_domain_id(101, 200)
        _DOMAIN_LOCK.append(lock)
        env['ROS_DOMAIN_ID'] = str(domain)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='bench_nodes_log_'))
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    return env


def _stamp(s) -> float:
    return s.sec + 1e-9 * s.nanosec


CDR_STAMP = struct.Struct('<iI')    # header.stamp after the 4-byte CDR encapsulation


class Probe:
    """The monitoring side: one node in this process, arrival times per topic."""

    def __init__(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PointStamped, Vector3Stamped
        from sensor_msgs.msg import TimeReference
        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node('bench_probe')
        self.rx = {k: [] for k in ('baseline', 'disp', 'key', 'poincare')}
        self.diag = {}
        self.recording = False

        def rec(key, value_of):
            def cb(msg):
                if self.recording:
                    self.rx[key].append((time.time(), *value_of(msg)))
            return cb
        self.node.create_subscription(Vector3Stamped, '/bench/baseline', rec(
            'baseline', lambda m: (_stamp(m.header.stamp), m.vector.x)), 2000)
        # bearing_a/displacement taken in batches as serialised bytes (its stamp read from the
        # CDR, its arrival the middleware's reception time): with one executor callback per
        # message the probe fell behind at real_time_factor 0 (~300 of ~8000 msg/s under load)
        # and its own scheduling delay was counted as the simulator's latency
        from rod_rotor_sim.nodes.common import PolledGroup
        self._disp = self.node.create_subscription(
            Vector3Stamped, '/rotor/bearing_a/displacement', lambda raw: None, 2000, raw=True,
            callback_group=PolledGroup())
        self.node.create_subscription(TimeReference, '/rotor/keyphasor', rec(
            'key', lambda m: (_stamp(m.time_ref), float(m.source))), 200)
        self.node.create_subscription(PointStamped, '/rotor/analysis/poincare', rec(
            'poincare', lambda m: (_stamp(m.header.stamp), 0.0) if m.header.frame_id ==
            'disk_1' else (None, None)), 500)

        self.diag_seen: dict[str, int] = {}     # status name -> messages received

        def diag(msg):
            for st in msg.status:
                self.diag[st.name] = {v.key: v.value for v in st.values}
                self.diag_seen[st.name] = self.diag_seen.get(st.name, 0) + 1
        self.node.create_subscription(DiagnosticArray, '/diagnostics', diag, 50)

    def spin_for(self, seconds: float, until=None) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.rclpy.spin_once(self.node, timeout_sec=0.01)
            self._take_displacements()
            if until is not None and until():
                return

    def _take_displacements(self) -> None:
        """Every waiting bearing_a/displacement message as (reception wall time, stamp, 0)."""
        from geometry_msgs.msg import Vector3Stamped
        rows = self.rx['disp']
        with self._disp.handle:
            take = self._disp.handle.take_message
            while (got := take(Vector3Stamped, True)) is not None:
                if self.recording:
                    raw, info = got
                    sec, nsec = CDR_STAMP.unpack_from(raw, 4)
                    ns = info.get('received_timestamp') if isinstance(info, dict) else 0
                    rows.append((ns * 1e-9 if ns else time.time(), sec + 1e-9 * nsec, 0.0))

    def record(self, seconds: float) -> None:
        for v in self.rx.values():
            v.clear()
        self.recording = True
        self.spin_for(seconds)
        self.recording = False

    def close(self):
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def stream_stats(rows, seconds, grid=None, seq=False) -> dict:
    """Rate, loss and latency of (recv_wall, stamp, seq) rows; ``grid`` [s] = sample spacing."""
    a = np.array([r[:3] for r in rows if r[1] is not None], dtype=float)
    if len(a) < 3:
        return {'rate': 0.0, 'loss': 1.0, 'p50_ms': float('nan'), 'p99_ms': float('nan'),
                'rtf': float('nan'), 'n': len(a)}
    recv, stamp = a[:, 0], a[:, 1]
    if seq:
        expected = a[-1, 2] - a[0, 2] + 1
    else:
        expected = round((stamp[-1] - stamp[0]) / grid) + 1
    offset = recv - stamp
    # due time = the best offset within each 1 s of wall time: a pacing slip shifts the offset
    # for good (it shows in the real-time factor), it is not latency
    lat = np.empty_like(offset)
    win = np.floor((recv - recv[0]) / 1.0)
    for w in np.unique(win):
        sel = win == w
        lat[sel] = offset[sel] - offset[sel].min()
    return {'rate': len(a) / seconds, 'loss': 1.0 - len(a) / expected,
            'p50_ms': 1e3 * float(np.percentile(lat, 50)),
            'p99_ms': 1e3 * float(np.percentile(lat, 99)),
            'rtf': (stamp[-1] - stamp[0]) / (recv[-1] - recv[0]), 'n': len(a)}


def _start(args, env):
    return subprocess.Popen([str(a) for a in args], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.STDOUT)


def _stop(*procs):
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process [s] (Linux /proc)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    only_pub = '--publishing' in argv
    only_tick = '--tick' in argv
    only_rig = '--rig' in argv
    before = None
    if '--before' in argv:
        i = argv.index('--before')
        if i + 1 >= len(argv) or not Path(argv[i + 1], 'rod_rotor_sim').is_dir():
            print('bench_nodes: --before needs a source tree with rod_rotor_sim/ in it',
                  file=sys.stderr)
            return 2
        before = str(Path(argv[i + 1]).resolve())
        del argv[i:i + 2]
    argv = [a for a in argv if a not in ('--publishing', '--tick', '--rig')]
    seconds = float(argv[0]) if argv and argv[0].replace('.', '').isdigit() else 10.0
    env = _env()
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE',
                                           'ROS_LOG_DIR')})
    probe = Probe()
    print(f'bench_nodes: {seconds:g} s per measurement, ROS_DOMAIN_ID {env["ROS_DOMAIN_ID"]}, '
          f'{os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f}', flush=True)
    try:
        if only_pub:
            publishing_cost(probe, env, seconds)
            return 0
        if only_tick:
            tick_cost(probe, env, seconds)
            rig_cost(probe, env, seconds, before)
            return 0
        if only_rig:
            rig_cost(probe, env, seconds, before)
            return 0
        # 1. baseline
        base = _start([sys.executable, '-c', BASELINE], env)
        probe.spin_for(30.0, until=lambda: probe.node.count_publishers('/bench/baseline') > 0)
        probe.spin_for(1.0)
        probe.record(seconds)
        _stop(base)
        b = stream_stats(probe.rx['baseline'], seconds, seq=True)

        # 2a. simulator alone (separates the analyzer's share of the latency)
        sim = _start([BIN / 'simulator', '--ros-args', '-p', 'bearing.model:=short'], env)
        probe.spin_for(120.0, until=lambda: len(probe.diag) > 0)
        probe.spin_for(1.0)
        probe.record(seconds)
        _stop(sim)
        alone = stream_stats(probe.rx['disp'], seconds, grid=1e-3)
        probe.diag.clear()

        # 2b. simulator + analyzer
        sim = _start([BIN / 'simulator', '--ros-args', '-p', 'bearing.model:=short'], env)
        ana = _start([BIN / 'analyzer'], env)
        probe.spin_for(120.0, until=lambda: len(probe.diag) > 0 and any(
            k.endswith('motion') for k in probe.diag))
        probe.spin_for(1.0)
        cpu0 = (_cpu_seconds(sim.pid), _cpu_seconds(ana.pid))
        probe.record(seconds)
        cpu1 = (_cpu_seconds(sim.pid), _cpu_seconds(ana.pid))
        diag = dict(probe.diag)
        _stop(sim, ana)
        s = stream_stats(probe.rx['disp'], seconds, grid=1e-3)
        probe.rx['poincare'] = [r for r in probe.rx['poincare'] if r[1] is not None]
        keys = {round(r[1], 6): r[0] for r in probe.rx['key']}
        lags = [r[0] - keys[round(r[1], 6)] for r in probe.rx['poincare']
                if round(r[1], 6) in keys]
        revs = [r[2] for r in probe.rx['key']]
        key_loss = 1.0 - len(revs) / (revs[-1] - revs[0] + 1) if len(revs) > 1 else 1.0
        pts_per_key = len(probe.rx['poincare']) / max(len(revs), 1)

        print('\n| metric | baseline (bare 1 kHz timer) | simulator alone | ratio | '
              'simulator + analyzer | ratio |')
        print('|---|---|---|---|---|---|')

        def row(label, key, fmt, ratio=True):
            cells = [label, format(b[key], fmt)]
            for x in (alone, s):
                cells += [format(x[key], fmt),
                          f'{x[key] / b[key]:.3f}' if ratio and b[key] else '–']
            print('| ' + ' | '.join(cells) + ' |')
        row('delivered rate, msg/s (bearing_a/displacement)', 'rate', '.1f')
        row('loss', 'loss', '.2%', ratio=False)
        row('latency p50, ms', 'p50_ms', '.2f')
        row('latency p99, ms', 'p99_ms', '.2f')
        row('real-time factor (stamps / wall)', 'rtf', '.4f')
        pace = diag.get('/rotor/rotor_simulator: pacing', {})
        inp = diag.get('/rotor/rotor_analyzer: input', {})
        print(f"\nsimulator: achieved_rtf {pace.get('achieved_rtf')} (own report), slips "
              f"{pace.get('slips')}, CPU {(cpu1[0] - cpu0[0]) / seconds:.0%} of a core")
        print(f"analyzer: keyphasor loss {key_loss:.2%}, Poincaré points per revolution "
              f"(disk_1) {pts_per_key:.3f}, lag behind the keyphasor p50 "
              f"{1e3 * np.median(lags) if lags else float('nan'):.1f} ms, p99 "
              f"{1e3 * np.percentile(lags, 99) if lags else float('nan'):.1f} ms, gaps "
              f"{inp.get('gaps', '0')}, late {inp.get('late_blocks', '0')}, CPU "
              f"{(cpu1[1] - cpu0[1]) / seconds:.0%} of a core")

        # 3. achievable real-time factor per bearing model (as fast as possible)
        print('\n| bearing.model | achievable real-time factor (real_time_factor:=0) |')
        print('|---|---|')
        for model in ('short', 'fast', 'paper'):
            p = _start([BIN / 'simulator', '--ros-args', '-p', f'bearing.model:={model}',
                        '-p', 'real_time_factor:=0.0', '-p', 'publish_rate_hz:=100.0'], env)
            probe.diag.clear()
            name = '/rotor/rotor_simulator: pacing'
            probe.spin_for(120.0, until=lambda: float(
                probe.diag.get(name, {}).get('sim_time_s', 0)) > 0.5)
            probe.spin_for(min(seconds, 5.0))
            rtf = probe.diag.get(name, {}).get('achieved_rtf', 'n/a')
            rc = p.poll()
            _stop(p)
            print(f'| {model} | {rtf if rc is None else f"exited ({rc})"} |', flush=True)
        # 4. the cost of publishing the sample topics
        publishing_cost(probe, env, seconds)
        # 5. the cost of the integration tick
        tick_cost(probe, env, seconds)
        # 6. the rig at 1x, and the simulator's run/publish paths before and after
        rig_cost(probe, env, seconds, before)
    finally:
        probe.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
