"""Recorder throughput: messages/s and MB/s written against the publisher's output, same run.

``python -m benchmarks.bench_recorder`` starts, in an isolated ROS domain, a recorder process and
a publisher process, runs for a fixed time, stops the recorder with SIGINT and reads the MCAP
back.  It prints what the publisher sent (messages/s, MB/s of serialized payload), what the file
holds, and the loss.  Two sources are measured when available:

- ``traffic``: this module's test publisher (``--publish``), real message types at configurable
  rates: probes (Vector3Stamped), waveform blocks (PointCloud2), keyphasor (TimeReference),
  /diagnostics, /clock.  Pushed up to a rate the recorder must sustain.
- ``simulator``: the project's ``simulator`` node at its default output, if it is installed.

The publisher half (``python -m benchmarks.bench_recorder --publish ...``) is also the test
traffic source of ``test/test_recorder*.py``: every message carries its index so a test can
check that exactly what was published is in the file.

``--loads writer`` (no DDS) measures the MCAP writer alone: 400,000 serialized Vector3Stamped
on 8 topics (the rig's 1 kHz probe topics) through ``mcap.writer.Writer`` one at a time (the
writer's previous data path), ``Rosbag2McapWriter.write`` one at a time and
``Rosbag2McapWriter.write_batch`` (per-topic blocks of fixed-size rows, as the offline engine
writes them, and one call with a list of bytes), uncompressed and zstd, from the first call to
``finish()`` returning; printed as messages/s and as ratios against ``write()`` in the same run.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


# --------------------------------------------------------------------------------------------
# Traffic publisher (separate process)

def publish_main(argv=None) -> int:
    """Publish indexed test traffic; print one JSON line with counts and payload bytes."""
    p = argparse.ArgumentParser(prog='bench_recorder --publish')
    p.add_argument('--ns', default='/rotor')
    p.add_argument('--duration', type=float, default=3.0, help='publishing time [s]')
    p.add_argument('--probe-rate', type=float, default=1000.0, help='Vector3Stamped [Hz]')
    p.add_argument('--probes', type=int, default=1, help='number of probe topics')
    p.add_argument('--block-rate', type=float, default=50.0, help='PointCloud2 blocks [Hz]')
    p.add_argument('--block-samples', type=int, default=256, help='points per block')
    p.add_argument('--keyphasor-rate', type=float, default=35.0, help='TimeReference [Hz]')
    p.add_argument('--diag-rate', type=float, default=1.0, help='/diagnostics [Hz]')
    p.add_argument('--clock-rate', type=float, default=0.0, help='/clock [Hz] (0: none)')
    p.add_argument('--late-after', type=float, default=-1.0,
                   help='start topic `late` (Vector3Stamped, 20 Hz) this many s in (<0: never)')
    p.add_argument('--wait-subscribers', type=int, default=1,
                   help='wait until every publisher has this many subscribers before sending')
    p.add_argument('--hold', action='store_true',
                   help='after publishing keep running until SIGINT (for kill tests)')
    a = p.parse_args(argv)

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import PointCloud2, PointField, TimeReference

    rclpy.init()
    node = rclpy.create_node('traffic_pub', namespace=a.ns)
    rel = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)

    def stamp(msg_header_or_time, t):
        sec = int(t)
        msg_header_or_time.sec, msg_header_or_time.nanosec = sec, int(round((t - sec) * 1e9))

    def make_probe(i, t):
        m = Vector3Stamped()
        stamp(m.header.stamp, t)
        m.header.frame_id = 'probe'
        m.vector.x, m.vector.y, m.vector.z = float(i), 1e-6 * i, 0.0
        return m

    fields = [PointField(name=n, offset=8 * k, datatype=PointField.FLOAT64, count=1)
              for k, n in enumerate(('t', 'angle', 'xA', 'yA'))]

    def make_block(i, t):
        import numpy as np
        n = a.block_samples
        m = PointCloud2()
        stamp(m.header.stamp, t)
        m.header.frame_id = 'rotor'
        m.height, m.width, m.fields = 1, n, fields
        m.point_step, m.row_step, m.is_dense = 32, 32 * n, True
        arr = np.empty((n, 4))
        arr[:, 0] = i
        arr[:, 1] = np.arange(n)
        arr[:, 2:] = 1e-6
        m.data = arr.tobytes()
        return m

    def make_key(i, t):
        m = TimeReference()
        stamp(m.header.stamp, t)
        stamp(m.time_ref, t)
        m.source = str(i)
        return m

    def make_diag(i, t):
        m = DiagnosticArray()
        stamp(m.header.stamp, t)
        m.status = [DiagnosticStatus(level=DiagnosticStatus.OK, name='traffic_pub: seq',
                                     message=str(i), hardware_id='bench',
                                     values=[KeyValue(key='index', value=str(i))])]
        return m

    def make_clock(i, t):
        m = Clock()
        stamp(m.clock, t)
        return m

    streams = []   # [topic, publisher, factory, period, next_due, count, bytes, start_at]
    for k in range(a.probes):
        name = 'probe' if a.probes == 1 else f'probe_{k}'
        streams.append([name, node.create_publisher(Vector3Stamped, name, rel), make_probe,
                        a.probe_rate, 0.0])
    specs = [('waveform', PointCloud2, make_block, a.block_rate, 0.0),
             ('keyphasor', TimeReference, make_key, a.keyphasor_rate, 0.0),
             ('/diagnostics', DiagnosticArray, make_diag, a.diag_rate, 0.0),
             ('/clock', Clock, make_clock, a.clock_rate, 0.0),
             ('late', Vector3Stamped, make_probe, 20.0 if a.late_after >= 0 else 0.0,
              max(a.late_after, 0.0))]
    for name, typ, factory, rate, start in specs:
        if rate > 0:
            # a late topic gets its publisher only when it starts, so it is new to the graph
            pub = None if start > 0 else node.create_publisher(typ, name, rel)
            streams.append([name, pub, factory, rate, start, typ])
    state = {node.resolve_topic_name(s[0]): {'count': 0, 'bytes': 0} for s in streams}

    deadline = time.monotonic() + 60.0
    for s in streams:
        if s[1] is None:
            continue        # late topics are discovered after they start
        while s[1].get_subscription_count() < a.wait_subscribers:
            if time.monotonic() > deadline:
                print(json.dumps({'error': f'no subscriber on {s[1].topic_name}'}), flush=True)
                return 1
            time.sleep(0.01)
    print(json.dumps({'ready': True}), flush=True)

    t0 = time.monotonic()
    due = [s[4] for s in streams]
    while True:
        now = time.monotonic() - t0
        if now >= a.duration:
            break
        k = min(range(len(streams)), key=lambda j: due[j])
        if due[k] > now:
            time.sleep(min(due[k] - now, 0.01))
            continue
        topic, pub, factory, rate = streams[k][:4]
        if pub is None:
            # a late topic only starts counting once a recorder has found it
            pub = streams[k][1] = node.create_publisher(streams[k][5], topic, rel)
            dl = time.monotonic() + 30.0
            while pub.get_subscription_count() < a.wait_subscribers and time.monotonic() < dl:
                time.sleep(0.01)
        st = state[pub.topic_name]
        msg = factory(st['count'], now)
        data = serialize_message(msg)
        pub.publish(data)
        st['count'] += 1
        st['bytes'] += len(data)
        due[k] += 1.0 / rate
        if due[k] < now - 0.5:
            due[k] = now     # fell behind by a lot: do not burst to catch up
    for s in streams:
        if s[1] is not None:
            s[1].wait_for_all_acked(Duration(seconds=5.0))
    elapsed = time.monotonic() - t0
    print(json.dumps({'elapsed': elapsed, 'topics': state}), flush=True)
    if a.hold:
        try:
            signal.sigwait([signal.SIGINT, signal.SIGTERM])
        except KeyboardInterrupt:
            pass
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


# --------------------------------------------------------------------------------------------
# Baseline: the recorder's previous data path (one rclpy executor callback per message)

def baseline_recorder_main(argv=None) -> int:
    """``recorder`` as it was before the wait-set data path: same file side, same selection,
    but every message goes through ``rclpy.spin`` and a subscription callback.  Only here so
    the benchmark can print after/before ratios measured in the same run.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rod_rotor_sim.nodes import recorder as R

    class ExecutorRecorder(R.Recorder):
        def __init__(self, **kw):
            self._rclpy_subs = []
            super().__init__(**kw)
            self.create_timer(self._poll_period, self._poll)
            self.create_timer(0.1, self.writer.poll)

        def _subscribe(self, topic, cls, mcap_topic, qos):
            write = self.writer.write

            def on_message(data, info):
                recv = info.get('received_timestamp') or time.time_ns()
                write(mcap_topic, data, recv, info.get('source_timestamp') or recv)
            self._subs[topic] = None
            self._rclpy_subs.append(self.create_subscription(cls, topic, on_message, qos,
                                                             raw=True))

        def destroy_node(self):
            self._subs.clear()
            return super().destroy_node()

    argv = ['baseline_recorder'] + list(argv or [])
    overrides = R._parse_cli(argv)
    rclpy.init(args=argv)
    node = None
    try:
        node = ExecutorRecorder(parameter_overrides=overrides)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def waitset_recorder_main(argv=None) -> int:
    """``recorder`` with its previous data path: bare rcl subscriptions (private
    ``rclpy.impl.implementation_singleton`` API) on a private rcl wait set, drained in the
    node's own loop.  The recorder now uses public rclpy only (one executor dispatch per ready
    topic, then ``take_message`` until its queue is empty); this baseline stays so the
    benchmark prints new/previous ratios measured in the same run.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rod_rotor_sim.nodes import recorder as R

    class WaitSetRecorder(R.Recorder):
        def _subscribe(self, topic, cls, mcap_topic, qos):
            with self.handle:
                handle = _rclpy.Subscription(self.handle, cls, topic, qos.get_c_qos_profile())
            self._subs[topic] = None
            self._bare = getattr(self, '_bare', []) + [(mcap_topic, cls, handle)]
            self._ws = None

        def _take(self, timeout_sec):
            bare = getattr(self, '_bare', [])
            if not bare:
                time.sleep(timeout_sec)
                return 0
            if self._ws is None:
                self._ws = _rclpy.WaitSet(len(bare), 0, 0, 0, 0, 0, self.context.handle)
            ws = self._ws
            ws.clear_entities()
            for _, _, h in bare:
                ws.add_subscription(h)
            ws.wait(int(timeout_sec * 1e9))
            ready = set(ws.get_ready_entities('subscription'))
            n = 0
            for topic, cls, h in bare:
                if h.pointer not in ready:
                    continue
                while n < self.BATCH and (got := h.take_message(cls, True)) is not None:
                    data, info = got
                    recv = info.get('received_timestamp') or time.time_ns()
                    self.writer.write(topic, data, recv, info.get('source_timestamp') or recv)
                    n += 1
            return n

        def run(self, executor=None):
            executor = SingleThreadedExecutor(context=self.context)
            executor.add_node(self)
            next_poll = time.monotonic() + self._poll_period
            next_exec = 0.0
            while not self._stop and self.context.ok():
                self._take(0.05)
                now = time.monotonic()
                if now >= next_poll:
                    self._poll()
                    next_poll = now + self._poll_period
                if now >= next_exec:
                    executor.spin_once(timeout_sec=0.0)
                    next_exec = now + 0.05
                self.writer.poll()
            deadline = time.monotonic() + 2.0
            while time.monotonic() < deadline and self._take(0.02):
                pass
            executor.remove_node(self)

        def destroy_node(self):
            for _, _, h in getattr(self, '_bare', []):
                h.destroy_when_not_in_use()
            self._bare = []
            self._subs.clear()
            return super().destroy_node()

    argv = ['waitset_recorder'] + list(argv or [])
    overrides = R._parse_cli(argv)
    rclpy.init(args=argv, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = None
    signal.signal(signal.SIGINT, lambda *_: node is not None and node.request_stop())
    try:
        node = WaitSetRecorder(parameter_overrides=overrides)
        node.run()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


# --------------------------------------------------------------------------------------------
# Benchmark driver

# before: executor callbacks (baseline); waitset: the previous data path (private rcl wait
# set, --recorders before,waitset,after); after: the recorder as installed
RECORDERS = ('before', 'after')


def _isolated_env(tmp: Path) -> dict:
    env = dict(os.environ)
    env.update({'ROS_DOMAIN_ID': str(150 + os.getpid() % 60),
                'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                'ROS_HOME': str(tmp / 'ros_home'), 'ROS_LOG_DIR': str(tmp / 'ros_home' / 'log'),
                'AMENT_PREFIX_PATH': env.get('AMENT_PREFIX_PATH', sys.prefix),
                'PYTHONUNBUFFERED': '1'})
    return env


def _bin(name):
    return str(Path(sys.executable).parent / name)


def _recorder_cmd(which, out):
    ros = ['--ros-args', '-r', '__ns:=/rotor', '-p', f'output:={out}']
    if which == 'before':
        # the previous defaults: executor path, history depth 1000
        return [sys.executable, '-m', 'benchmarks.bench_recorder', '--baseline-recorder',
                *ros, '-p', 'queue_depth:=1000']
    if which == 'waitset':
        return [sys.executable, '-m', 'benchmarks.bench_recorder', '--waitset-recorder', *ros]
    return [_bin('recorder'), *ros]


def _read_back(path):
    from rod_rotor_sim.recording import McapLog
    log = McapLog(path)
    counts, sizes = {}, {}
    for ch, _, msg in log.messages():
        counts[ch.topic] = counts.get(ch.topic, 0) + 1
        sizes[ch.topic] = sizes.get(ch.topic, 0) + len(msg.data)
    return counts, sizes


def _report(label, sent, elapsed, counts, sizes, wall, verbose=True):
    sent_msgs = sum(v['count'] for v in sent.values())
    sent_bytes = sum(v['bytes'] for v in sent.values())
    got = {t: counts.get(t, 0) for t in sent}
    got_msgs = sum(got.values())
    got_bytes = sum(sizes.get(t, 0) for t in sent)
    print(f'[{label}] publisher: {sent_msgs} msgs in {elapsed:.2f} s = '
          f'{sent_msgs / elapsed:,.0f} msg/s, {sent_bytes / elapsed / 1e6:.2f} MB/s payload')
    print(f'[{label}] recorder : {got_msgs} msgs in file = {got_msgs / elapsed:,.0f} msg/s, '
          f'{got_bytes / elapsed / 1e6:.2f} MB/s payload (file {wall["file_mb"]:.2f} MB)')
    if verbose:
        for t, v in sorted(sent.items()):
            print(f'    {t:28s} sent {v["count"]:7d}  recorded {got[t]:7d}  '
                  f'lost {v["count"] - got[t]}')
    print(f'[{label}] loss: {sent_msgs - got_msgs} of {sent_msgs} messages')
    return {'sent': sent_msgs, 'got': got_msgs, 'rate': got_msgs / elapsed,
            'mb_s': got_bytes / elapsed / 1e6, 'offered': sent_msgs / elapsed}


def run_traffic(duration, probe_rate, block_rate, probes, tmp: Path, label, which='after'):
    env = _isolated_env(tmp)
    out = tmp / f'{label}_{which}.mcap'
    rec = subprocess.Popen(_recorder_cmd(which, out), env=env, cwd=REPO,
                           stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    pub = subprocess.run([sys.executable, '-m', 'benchmarks.bench_recorder', '--publish',
                          '--duration', str(duration), '--probe-rate', str(probe_rate),
                          '--probes', str(probes), '--block-rate', str(block_rate),
                          '--clock-rate', '200'],
                         env=env, cwd=REPO, capture_output=True, text=True, timeout=duration + 90)
    rec.send_signal(signal.SIGINT)
    cpu = _wait_cpu(rec, 30.0)
    last = [json.loads(line) for line in pub.stdout.splitlines() if line.startswith('{')][-1]
    if 'topics' not in last:
        print(f'[{label}/{which}] publisher failed: {pub.stdout} {pub.stderr}')
        return None
    counts, sizes = _read_back(out)
    res = _report(f'{label}/{which}', last['topics'], last['elapsed'], counts, sizes,
                  {'file_mb': out.stat().st_size / 1e6}, verbose=(which == 'after'))
    res['cpu_us'] = 1e6 * cpu / max(res['got'], 1)
    print(f'[{label}/{which}] recorder CPU: {cpu:.2f} s (user + system, start-up included) = '
          f'{res["cpu_us"]:.0f} us per recorded message')
    out.unlink()
    return res


def _wait_cpu(proc, timeout: float) -> float:
    """Reap ``proc``; its CPU time (user + system) [s], -1 if it had to be killed."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            proc.returncode = os.waitstatus_to_exitcode(status)
            return usage.ru_utime + usage.ru_stime
        time.sleep(0.02)
    proc.kill()
    proc.wait()
    return -1.0


def _ratios(label, res):
    for base in ('before', 'waitset'):
        if base in res and 'after' in res:
            _ratio_line(f'{label} vs {base}', res[base], res['after'])


def _ratio_line(label, before, after):
    if not before or not after:
        return
    lost_b, lost_a = before['sent'] - before['got'], after['sent'] - after['got']
    print(f'[{label}] after/before: recorded msg/s {after["rate"]:,.0f} / {before["rate"]:,.0f}'
          f' = {after["rate"] / max(before["rate"], 1e-9):.2f}x; offered '
          f'{after["offered"]:,.0f} / {before["offered"]:,.0f} msg/s; lost {lost_a} '
          f'({100 * lost_a / max(after["sent"], 1):.2f} %) vs {lost_b} '
          f'({100 * lost_b / max(before["sent"], 1):.2f} %)')


# (label, probe rate [Hz], probe topics, block rate [Hz]) plus /clock 200 Hz, keyphasor 35 Hz,
# /diagnostics 1 Hz.  'simulator' is about the simulator's real-time output (8 per-sample
# topics at 1 kHz); 'overload' is more than that, as when it runs faster than real time.
LOADS = (('light', 500, 2, 35), ('nominal', 1000, 2, 50), ('heavy', 1000, 4, 100),
         ('sim-mix', 1000, 8, 100), ('overload', 1000, 12, 200))


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == '--publish':
        sys.exit(publish_main(argv[1:]))
    if argv and argv[0] == '--baseline-recorder':
        sys.exit(baseline_recorder_main(argv[1:]))
    if argv and argv[0] == '--waitset-recorder':
        sys.exit(waitset_recorder_main(argv[1:]))
    p = argparse.ArgumentParser(prog='python -m benchmarks.bench_recorder')
    p.add_argument('--duration', type=float, default=10.0)
    p.add_argument('--loads', default=','.join(x[0] for x in LOADS) + ',simulator,writer',
                   help='comma-separated subset of ' + ', '.join(x[0] for x in LOADS)
                   + ', simulator, writer (the MCAP writer alone, no DDS)')
    p.add_argument('--writer-messages', type=int, default=400_000,
                   help='messages per writer case (--loads writer)')
    p.add_argument('--recorders', default=','.join(RECORDERS),
                   help='recorders to compare: before (executor callbacks), waitset (the '
                        'previous private wait-set path), after (the installed recorder)')
    a, _ = p.parse_known_args(argv)
    recorders = a.recorders.split(',')
    chosen = a.loads.split(',')
    if 'writer' in chosen and a.writer_messages < 8:
        p.error(f'--writer-messages must be at least 8 (one per topic), got {a.writer_messages}')
    with tempfile.TemporaryDirectory(prefix='bench_recorder_') as d:
        tmp = Path(d)
        if 'writer' in chosen:
            bench_writer(tmp, a.writer_messages)
            if chosen == ['writer']:
                return
        summary = []
        for label, probe_rate, probes, block_rate in LOADS:
            if label not in chosen:
                continue
            res = {w: run_traffic(a.duration, probe_rate, block_rate, probes, tmp, label, w)
                   for w in recorders}
            _ratios(label, res)
            summary.append((label, res))
        if 'simulator' in chosen:
            res = {w: run_simulator(a.duration, tmp, w) for w in recorders}
            _ratios('simulator', res)
            summary.append(('simulator', res))
        print('\nsummary (same run): recorder after/before')
        for label, res in summary:
            f = res.get('after')
            for base in ('before', 'waitset'):
                b = res.get(base)
                if not (b and f):
                    continue
                print(f'  {label:10s} offered {f["offered"]:8,.0f} msg/s  recorded '
                      f'{f["rate"]:8,.0f} vs {base} {b["rate"]:8,.0f} msg/s  ratio '
                      f'{f["rate"] / max(b["rate"], 1e-9):5.2f}x  lost '
                      f'{f["sent"] - f["got"]} vs {b["sent"] - b["got"]}; CPU '
                      f'{f.get("cpu_us", 0):.0f} vs {b.get("cpu_us", 0):.0f} us/msg')


# --------------------------------------------------------------------------------------------
# The MCAP writer alone: one message at a time vs blocks (no DDS)

def _writer_case(label, path, compression, run):
    """Time ``run(path, compression)`` (which writes and finishes a file): wall seconds, this
    thread's CPU seconds and the process's (this thread + the compression worker).
    """
    import gc
    gc.collect()
    t0, c0, p0 = time.perf_counter(), time.thread_time(), time.process_time()
    n = run(path, compression)
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    total = time.process_time() - p0
    size = path.stat().st_size
    path.unlink()
    return {'label': label, 'compression': compression, 'n': n, 'wall': wall, 'cpu': cpu,
            'total': total, 'rate': n / wall, 'mb': size / 1e6}


def bench_writer(tmp: Path, n: int = 400_000, topics: int = 8, block: int = 1000):
    """Print messages/s of the writer paths for ``n`` Vector3Stamped on ``topics`` topics."""
    import numpy as np
    from mcap.writer import CompressionType, Writer
    from rod_rotor_sim.nodes.fast_publish import Vector3StampedEncoder
    from rod_rotor_sim.recording import Rosbag2McapWriter, qos_dict, ros2msg_schema
    from rod_rotor_sim.recording.schemas import LIBRARY, qos_yaml, type_hash
    v3 = 'geometry_msgs/msg/Vector3Stamped'
    names = [f'/rotor/probe_{j}/displacement' for j in range(topics)]
    per = n // topics
    n = per * topics
    k = np.arange(per)
    t_ns = 1_700_000_000_000_000_000 + k * 1_000_000         # 1 kHz, all topics on one grid
    sec, nsec = np.divmod(k * 1_000_000, 1_000_000_000)
    rows = [Vector3StampedEncoder(f'probe_{j}').encode_array(sec, nsec, 1e-6 * k, -1e-6 * k)
            for j in range(topics)]
    # the one-by-one order: time major, topics interleaved, as the rig publishes them
    one = [(names[j], bytes(rows[j][i]), int(t_ns[i])) for i in range(per)
           for j in range(topics)]
    qos = [qos_dict(depth=1000)]

    def new(path, compression):
        w = Rosbag2McapWriter(path, compression=compression)
        for name in names:
            w.add_topic(name, v3, qos)
        return w

    def mcap_writer(path, compression):
        comp = {'none': CompressionType.NONE, 'zstd': CompressionType.ZSTD}[compression]
        with open(path, 'wb') as fh:
            w = Writer(fh, chunk_size=4 << 20, compression=comp)
            w.start(profile='ros2', library=LIBRARY)
            sid = w.register_schema(v3, 'ros2msg', ros2msg_schema(v3).encode())
            meta = {'offered_qos_profiles': qos_yaml(qos), 'topic_type_hash': type_hash(v3)}
            ids = {name: w.register_channel(name, 'cdr', sid, meta) for name in names}
            for name, data, t in one:
                w.add_message(channel_id=ids[name], log_time=t, data=data, publish_time=t)
            w.finish()
        return len(one)

    def write_one(path, compression):
        w = new(path, compression)
        write = w.write
        for name, data, t in one:
            write(name, data, t)
        w.finish()
        return w.message_count

    def batch_blocks(path, compression):
        w = new(path, compression)
        for lo in range(0, per, block):
            for j, name in enumerate(names):
                w.write_batch(name, t_ns[lo:lo + block], rows[j][lo:lo + block])
        w.finish()
        return w.message_count

    one_topics, one_times, one_data = ([m[k] for m in one] for k in (0, 2, 1))

    def batch_list(path, compression):
        w = new(path, compression)
        w.write_batch(one_topics, one_times, one_data)
        w.finish()
        return w.message_count

    cases = (('mcap.Writer, one at a time (before)', mcap_writer),
             ('write(), one at a time', write_one),
             (f'write_batch, {block}-sample blocks per topic (array)', batch_blocks),
             ('write_batch, one call (list of bytes)', batch_list))
    print(f'[writer] {n:,} Vector3Stamped ({len(one[0][1])} B) on {topics} topics, '
          f'from the first call to finish()')
    results = []
    for compression in ('none', 'zstd'):
        base = None
        for label, run in cases:
            r = _writer_case(label, tmp / 'writer.mcap', compression, run)
            if run is write_one:
                base = r
            results.append(r)
            print(f'[writer/{compression}] {label:50s} {r["rate"]:10,.0f} msg/s  wall '
                  f'{r["wall"]:.3f} s  CPU main {r["cpu"]:.3f} s, all threads '
                  f'{r["total"]:.3f} s  file {r["mb"]:.1f} MB')
        for r in results:
            if r['compression'] == compression:
                print(f'[writer/{compression}]   {r["label"]:50s} vs write(): '
                      f'{r["rate"] / base["rate"]:6.2f}x')
    return results


def _wait_first(env, topic, timeout):
    """Block (in a child process) until one message arrives on ``topic``; True if it did."""
    code = ('import sys, rclpy, time\n'
            'from sensor_msgs.msg import JointState\n'
            'rclpy.init(); n = rclpy.create_node("bench_wait"); got = []\n'
            f'n.create_subscription(JointState, "{topic}", lambda m: got.append(1), 10)\n'
            f'dl = time.monotonic() + {timeout}\n'
            'while not got and time.monotonic() < dl: rclpy.spin_once(n, timeout_sec=0.1)\n'
            'sys.exit(0 if got else 1)\n')
    return subprocess.run([sys.executable, '-c', code], env=env, timeout=timeout + 30
                          ).returncode == 0


def run_simulator(duration, tmp: Path, which='after'):
    """Record the real simulator for ``duration`` s of its output (timed from its first
    sample, after the kernel compilation); loss = holes in the per-sample publish grid.
    """
    if not Path(_bin('simulator')).exists():
        print('[simulator] not installed; skipped')
        return None
    try:
        import importlib
        importlib.import_module('rod_rotor_sim.nodes.simulator')
    except ImportError:
        print('[simulator] rod_rotor_sim.nodes.simulator not in this build; skipped')
        return None
    env = _isolated_env(tmp)
    out = tmp / f'simulator_{which}.mcap'
    rec = subprocess.Popen(_recorder_cmd(which, out), env=env, cwd=REPO,
                           stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    sim = subprocess.Popen([_bin('simulator'), '--ros-args', '--params-file',
                            str(REPO / 'config' / 'paper_rotor.yaml')], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    label = f'simulator/{which}'
    if not _wait_first(env, '/rotor/speed', 180):
        print(f'[{label}] no output from the simulator within 180 s; skipped')
    time.sleep(duration)     # the benchmark window, from the first sample on
    sim.send_signal(signal.SIGINT)
    sim.wait(timeout=30)
    rec.send_signal(signal.SIGINT)
    rec.wait(timeout=30)
    from rclpy.serialization import deserialize_message
    from geometry_msgs.msg import Vector3Stamped
    from rod_rotor_sim.recording import McapLog
    counts, sizes, span, grid = {}, {}, {}, {}
    for ch, schema, msg in McapLog(out).messages():
        t = ch.topic
        counts[t] = counts.get(t, 0) + 1
        sizes[t] = sizes.get(t, 0) + len(msg.data)
        lo, hi = span.get(t, (msg.log_time, msg.log_time))
        span[t] = (min(lo, msg.log_time), max(hi, msg.log_time))
        if schema is not None and schema.name == 'geometry_msgs/msg/Vector3Stamped':
            m = deserialize_message(msg.data, Vector3Stamped)
            grid.setdefault(t, []).append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)
    total = sum(counts.values())
    secs = max((hi - lo) for lo, hi in span.values()) / 1e9 if span else 0.0
    # per-sample topics: every grid point between the first and the last recorded one
    expected = got = 0
    for t, ts in grid.items():
        ts.sort()
        if len(ts) < 3:
            continue
        step = min(b - a for a, b in zip(ts, ts[1:]) if b > a)
        expected += int(round((ts[-1] - ts[0]) / step)) + 1
        got += len(set(ts))
    print(f'[{label}] recorded {total} msgs, {sum(sizes.values()) / 1e6:.2f} MB payload over '
          f'{secs:.1f} s = {total / max(secs, 1e-9):,.0f} msg/s, '
          f'{sum(sizes.values()) / max(secs, 1e-9) / 1e6:.2f} MB/s')
    if which == 'after':
        for t in sorted(counts):
            lo, hi = span[t]
            rate = (counts[t] - 1) / ((hi - lo) / 1e9) if counts[t] > 1 and hi > lo else 0.0
            print(f'    {t:40s} {counts[t]:7d} msgs  {rate:8.1f} Hz')
    print(f'[{label}] per-sample topics: {got} of {expected} grid samples '
          f'(loss {expected - got})')
    out.unlink()
    return {'sent': expected, 'got': got, 'rate': total / max(secs, 1e-9),
            'mb_s': sum(sizes.values()) / max(secs, 1e-9) / 1e6,
            'offered': total / max(secs, 1e-9)}


if __name__ == '__main__':
    main()
