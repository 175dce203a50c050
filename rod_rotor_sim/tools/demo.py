"""The main job: simulator + analyzer + recorder on the paper's rotor, a scripted session, and a
summary read back from the MCAP log.

``rod-rotor-sim demo --out runs/demo`` (what ``make run`` calls):

1. starts ``simulator``, ``analyzer`` and ``recorder`` as separate processes in namespace
   ``/rotor``, in an isolated ROS 2 environment of its own (a free ``ROS_DOMAIN_ID`` it locks,
   localhost-only discovery, ``ROS_HOME`` under the output folder), so it never sees or disturbs
   other ROS processes or tests;
2. runs a scripted session of ``--duration`` s wall time through parameter service calls: speed
   plateaus (``--speeds``, ramped at ``--ramp`` rpm/s; defaults step through the onset of oil
   whirl) and, on the last plateau, one change of the joint's contact stiffness
   ``contact.kb`` (× ``--kb-factor``);
3. stops every node with SIGINT (recorder last, so it finishes the file);
4. reads ``<out>/demo.mcap`` back and prints, from the file only: messages per topic and achieved
   rates, the motion class the analyzer reported on each plateau, the parameter changes seen,
   and the plots it wrote (``rod-rotor-sim mcap plot``).
"""
from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path

from rod_rotor_sim.tools import mcap_cli, mcap_io

NAMESPACE = '/rotor'
SIM_NODE = f'{NAMESPACE}/rotor_simulator'
# Paper rotor: 2141.8 rpm is wbar = 1; the film loses stability between wbar 2 and 3 for it, so
# these plateaus go from synchronous motion into the oil-whirl region.
DEFAULT_SPEEDS = (2141.8, 4283.6, 6425.4)


def add_arguments(parser):
    parser.add_argument('--out', default='runs/demo', help='output folder (MCAP, plots, logs)')
    parser.add_argument('--duration', type=float, default=60.0,
                        help='scripted session length [s wall time] (default 60)')
    parser.add_argument('--speeds', default=','.join(f'{s:g}' for s in DEFAULT_SPEEDS),
                        help='comma-separated speed plateaus [rpm]')
    parser.add_argument('--ramp', type=float, default=3000.0,
                        help='speed ramp between plateaus [rpm/s] (0: steps)')
    parser.add_argument('--kb-factor', type=float, default=0.5,
                        help='contact.kb multiplier applied on the last plateau (1: no change)')
    parser.add_argument('--config', default=None,
                        help='rotor params file (default: the paper rotor, config/paper_rotor.yaml)')
    parser.add_argument('--startup-timeout', type=float, default=240.0,
                        help='how long to wait for the nodes to come up [s]')
    parser.add_argument('--sim-arg', action='append', default=[],
                        help='extra -p NAME:=VALUE for the simulator (repeatable)')


# --------------------------------------------------------------------------------------------
# isolated environment

_LOCK_DIR = Path(tempfile.gettempdir()) / 'rod_rotor_sim_domains'


def claim_domain():
    """Lock a free ROS_DOMAIN_ID in 101..200 (tests use 1..100 with the same lock folder)."""
    _LOCK_DIR.mkdir(exist_ok=True)
    for domain in range(101 + os.getpid() % 100, 201):
        fh = open(_LOCK_DIR / f'{domain}.lock', 'w')
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return domain, fh
        except OSError:
            fh.close()
    for domain in range(101, 201):
        fh = open(_LOCK_DIR / f'{domain}.lock', 'w')
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return domain, fh
        except OSError:
            fh.close()
    raise RuntimeError('no free ROS_DOMAIN_ID in 101..200')


def isolated_env(out: Path, domain: int) -> dict:
    env = dict(os.environ)
    env.update({'ROS_DOMAIN_ID': str(domain), 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                'ROS_HOME': str(out / 'ros_home'), 'ROS_LOG_DIR': str(out / 'ros_home' / 'log'),
                'PYTHONUNBUFFERED': '1', 'RCUTILS_LOGGING_BUFFERED_STREAM': '0'})
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env.pop('ROS_LOCALHOST_ONLY', None)
    return env


def _exe(name):
    path = Path(sys.executable).parent / name
    return [str(path)] if path.exists() else [sys.executable, '-m', 'rod_rotor_sim.cli', name]


def _config_path(arg):
    if arg:
        return Path(arg)
    repo = Path(__file__).resolve().parents[2] / 'config' / 'paper_rotor.yaml'
    if repo.exists():
        return repo
    share = Path(sys.prefix) / 'share' / 'rod_rotor_sim' / 'config' / 'paper_rotor.yaml'
    return share if share.exists() else None


# --------------------------------------------------------------------------------------------
# session

class Session:
    """The demo's own rclpy node: waits for the rig, sets parameters, watches the speed."""

    def __init__(self, env):
        for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_HOME', 'ROS_LOG_DIR'):
            os.environ[k] = env[k]          # our own participant joins the same isolated domain
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter_client import AsyncParameterClient
        from sensor_msgs.msg import JointState
        self.rclpy = rclpy
        self.ctx = Context()
        rclpy.init(context=self.ctx, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node('demo_script', namespace=NAMESPACE, context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.client = AsyncParameterClient(self.node, SIM_NODE)
        self.rpm = None
        self.node.create_subscription(JointState, f'{NAMESPACE}/speed', self._on_speed, 10)

    def _on_speed(self, msg):
        if msg.velocity:
            self.rpm = msg.velocity[0] * 30.0 / 3.141592653589793

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def wait(self, predicate, timeout, what, procs):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.05)
            if predicate():
                return
            for name, p in procs.items():
                if p.poll() is not None:
                    raise RuntimeError(f'{name} exited with code {p.returncode} while waiting '
                                       f'for {what}')
        raise RuntimeError(f'timed out after {timeout:.0f} s waiting for {what}')

    def set(self, **values):
        from rclpy.parameter import Parameter
        params = [Parameter(k.replace('__', '.'), value=v) for k, v in values.items()]
        fut = self.client.set_parameters(params)
        end = time.monotonic() + 20.0
        while not fut.done() and time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.05)
        if not fut.done():
            raise RuntimeError(f'no answer from {SIM_NODE}/set_parameters')
        for p, r in zip(params, fut.result().results):
            if not r.successful:
                raise RuntimeError(f'{SIM_NODE} rejected {p.name}={p.value}: {r.reason}')

    def close(self):
        self.ex.remove_node(self.node)
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)


def _stop(name, proc, timeout=20.0):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        print(f'demo: {name} did not stop on SIGINT within {timeout:.0f} s; killed',
              file=sys.stderr)
        return None


def run(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'logs').mkdir(exist_ok=True)
    mcap_path = out / 'demo.mcap'
    if mcap_path.exists():
        mcap_path.unlink()
    speeds = [float(s) for s in str(args.speeds).split(',') if s.strip()]
    if not speeds:
        print('demo: error: --speeds is empty', file=sys.stderr)
        return 2
    domain, lock = claim_domain()
    env = isolated_env(out.resolve(), domain)
    cfg = _config_path(args.config)
    sim_cmd = _exe('simulator') + ['--ros-args', '-r', f'__ns:={NAMESPACE}']
    if cfg is not None:
        sim_cmd += ['--params-file', str(cfg)]
    for extra in args.sim_arg:
        sim_cmd += ['-p', extra]
    cmds = {
        'recorder': _exe('recorder') + ['--ros-args', '-r', f'__ns:={NAMESPACE}',
                                        '-p', f'output:={mcap_path.resolve()}'],
        'simulator': sim_cmd,
        'analyzer': _exe('analyzer') + ['--ros-args', '-r', f'__ns:={NAMESPACE}'],
    }
    print(f'demo: ROS_DOMAIN_ID={domain} (localhost only), logs in {out / "logs"}', flush=True)
    procs = {}
    session = None
    code = 0
    try:
        for name, cmd in cmds.items():       # recorder first: it sees every topic appear
            log = open(out / 'logs' / f'{name}.log', 'w')
            procs[name] = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                                           cwd=out)
        session = Session(env)
        session.wait(lambda: session.client.services_are_ready(), args.startup_timeout,
                     'the simulator parameter services', procs)
        node = session.node
        session.wait(lambda: node.count_subscribers(f'{NAMESPACE}/waveform') >= 2
                     and node.count_subscribers(f'{NAMESPACE}/speed') >= 2,
                     args.startup_timeout, 'recorder and analyzer subscriptions', procs)
        session.wait(lambda: session.rpm is not None, args.startup_timeout,
                     'the first simulator output', procs)
        print(f'demo: rig up; session of {args.duration:g} s: plateaus {speeds} rpm, '
              f'contact.kb x{args.kb_factor:g} on the last', flush=True)
        phases = [('speed_rpm', s) for s in speeds]
        if args.kb_factor != 1.0:
            phases.append(('contact.kb', args.kb_factor))
        phase_s = args.duration / len(phases)
        session.set(speed_ramp_rpm_per_s=float(args.ramp))
        kb0 = None
        t_start = time.monotonic()
        for what, value in phases:
            if what == 'speed_rpm':
                session.set(speed_rpm=float(value))
                print(f'demo: +{time.monotonic() - t_start:5.1f} s  speed_rpm -> {value:g}',
                      flush=True)
            else:
                if kb0 is None:
                    kb0 = _get_param(session, 'contact.kb')
                session.set(contact__kb=float(kb0 * value))
                print(f'demo: +{time.monotonic() - t_start:5.1f} s  contact.kb -> '
                      f'{kb0 * value:.4g} N/m', flush=True)
            session.spin_for(phase_s)
    except (RuntimeError, OSError) as exc:
        print(f'demo: error: {exc}', file=sys.stderr)
        code = 1
    finally:
        if session is not None:
            session.close()
        for name in ('analyzer', 'simulator', 'recorder'):     # recorder last
            if name in procs:
                rc = _stop(name, procs[name])
                if rc not in (0, None, -signal.SIGINT):
                    print(f'demo: {name} exited with code {rc} (see {out}/logs/{name}.log)',
                          file=sys.stderr)
        lock.close()
    if not mcap_path.exists():
        print(f'demo: no recording at {mcap_path}', file=sys.stderr)
        return 1
    print_summary(mcap_path, out / 'plots')
    return code


def _get_param(session, name):
    fut = session.client.get_parameters([name])
    end = time.monotonic() + 20.0
    while not fut.done() and time.monotonic() < end:
        session.ex.spin_once(timeout_sec=0.05)
    from rclpy.parameter import parameter_value_to_python
    return float(parameter_value_to_python(fut.result().values[0]))


# --------------------------------------------------------------------------------------------
# summary from the file

def motion_reports(path):
    """(log_ns, station, motion) from the analyzer's ``/diagnostics`` in the log."""
    out = []
    for _, _, msg, arr in mcap_cli.decoded_messages(
            path, lambda t, ty: t == '/diagnostics'
            and ty == 'diagnostic_msgs/msg/DiagnosticArray'):
        for st in arr.status:
            if not st.name.endswith(' motion'):
                continue
            values = {kv.key: kv.value for kv in st.values}
            station = st.name.rsplit(':', 1)[-1].strip()[: -len(' motion')]
            out.append((msg.log_time, station, values.get('motion', st.message)))
    return out


def print_summary(path, plot_dir):
    s = mcap_cli.summarize(path)
    print()
    print(f'=== summary read back from {path} ===')
    state = 'finished, intact' if s.complete and not s.problems else \
        f'DAMAGED: {"; ".join(map(str, s.problems))}'
    print(f'file: {s.size / 1e6:.2f} MB, {state}; {s.messages} messages on {len(s.topics)} '
          f'topics over {s.duration_s:.1f} s')
    print(f'  {"topic":34s} {"type":36s} {"messages":>9s} {"rate Hz":>9s}')
    for t in sorted(s.topics.values(), key=lambda x: x.topic):
        print(f'  {t.topic:34s} {t.type_name:36s} {t.count:9d} {t.rate_hz:9.1f}')

    changes = mcap_cli.parameter_changes(path)
    print(f'parameter changes seen ({len(changes)}):')
    for c in changes:
        print(f'  +{(c.log_ns - s.start_ns) / 1e9:7.2f} s  {c.node}  {c.name} = '
              f'{mcap_cli._fmt_value(c.value)}')

    # plateaus = the intervals between the recorded speed / stiffness changes of the simulator
    marks = [c for c in changes if c.node.endswith('rotor_simulator')
             and c.name in ('speed_rpm', 'contact.kb')]
    reports = motion_reports(path)
    print('motion class per plateau (analyzer /diagnostics, second half of each plateau):')
    if not marks:
        print('  (no speed or stiffness change in the log)')
    state = {}
    for i, c in enumerate(marks):
        state[c.name] = c.value
        t0 = c.log_ns
        t1 = marks[i + 1].log_ns if i + 1 < len(marks) else s.end_ns
        mid = t0 + (t1 - t0) // 2
        per = defaultdict(Counter)
        for t, station, motion in reports:
            if mid <= t <= t1:
                per[station][motion] += 1
        label = ', '.join(f'{k}={mcap_cli._fmt_value(v)}' for k, v in state.items())
        found = '; '.join(f'{st}: {cnt.most_common(1)[0][0]}' for st, cnt in sorted(per.items()))
        print(f'  [{(t0 - s.start_ns) / 1e9:6.1f} .. {(t1 - s.start_ns) / 1e9:6.1f} s] {label}: '
              f'{found or "no analyzer report yet"}')
    try:
        paths = mcap_cli.plot_log(path, plot_dir)
    except mcap_io.LogError as exc:
        print(f'plots: not written ({exc})')
        paths = []
    print('plots:')
    for p in paths:
        print(f'  {p}')
    print(f'recording: {path}   (inspect: rod-rotor-sim mcap info {path}; '
          f'replay: replay {path})')
