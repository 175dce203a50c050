"""A rig of node processes: simulator, analyzer and recorder started as separate processes in an
isolated ROS 2 environment of their own (a free ``ROS_DOMAIN_ID`` locked for the session,
localhost-only discovery, ``ROS_HOME`` under the output folder), and :class:`Session`, the
script's own rclpy node that waits for the rig, sets parameters through the simulator's
parameter services and counts holds in *simulation* time.  Used by the demo and the scenarios.
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from rod_rotor_sim.nodes.isolation import claim_domain_id
from rod_rotor_sim.params.vocabulary import ANALYZER_OUTPUT_TOPICS, SIMULATOR_DATA_TOPICS

NAMESPACE = '/rotor'
SIM_NODE = f'{NAMESPACE}/rotor_simulator'
ANALYZER_NODE = f'{NAMESPACE}/rotor_analyzer'
RECORDER_NODE = f'{NAMESPACE}/rotor_recorder'
WBAR1_RPM = 2141.8            # wbar = 1 of the paper rotor (config/paper_rotor.yaml)
SESSION_STATUS = f'{NAMESPACE}/demo_script: session'


def simulator_topics() -> list[str]:
    """The simulator's data topics in the rig's namespace (each must be recorded)."""
    return [f'{NAMESPACE}/{t}' for t in SIMULATOR_DATA_TOPICS]


def analyzer_outputs() -> list[str]:
    """The analyzer's result topics in the rig's namespace (each must be recorded)."""
    return [f'{NAMESPACE}/{t}' for t in ANALYZER_OUTPUT_TOPICS]


# --------------------------------------------------------------------------------------------
# isolated environment

def claim_domain():
    """Lock a free ROS_DOMAIN_ID in 101..200 (tests use 1..100 with the same lock folder)."""
    return claim_domain_id(101, 200)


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


def _config_path(arg) -> Path:
    """The rotor params file as an absolute path (the nodes run in the output folder): a path,
    or a shipped config by name (``rig.yaml``); default the paper rotor.  Raises
    :class:`~rod_rotor_sim.params.ConfigError` if there is none.
    """
    from rod_rotor_sim.params import find_config
    return find_config(str(arg) if arg else 'paper_rotor.yaml').resolve()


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
        self.sim_t = None                   # simulation time of the newest speed sample [s]
        self.procs = {}
        self.node.create_subscription(JointState, f'{NAMESPACE}/speed', self._on_speed, 10)
        from diagnostic_msgs.msg import DiagnosticArray
        self.pub_diag = self.node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        # the recorder's status: per recorded topic the publishers its reader is matched with
        self.recorder_matched: dict[str, int] = {}
        self.analyzer_seen = 0.0            # monotonic time of the analyzer's last status
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 50)

    def publish_status(self, values: dict, message: str):
        """A ``demo_script: session`` status on /diagnostics, so the log itself says what ran
        (the simulator's read-only settings are fetched from it, not assumed).
        """
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name=f'{SESSION_STATUS}',
                              hardware_id=self.node.get_fully_qualified_name(), message=message,
                              values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
        arr = DiagnosticArray(status=[st])
        if self.sim_t is not None:
            arr.header.stamp.sec = int(self.sim_t)
            arr.header.stamp.nanosec = int(round((self.sim_t % 1.0) * 1e9)) % 1_000_000_000
        self.pub_diag.publish(arr)

    def _on_speed(self, msg):
        if msg.velocity:
            self.rpm = msg.velocity[0] * 30.0 / math.pi
            self.sim_t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

    def _on_diagnostics(self, msg):
        for st in msg.status:
            if st.name.startswith(f'{ANALYZER_NODE}:'):
                self.analyzer_seen = time.monotonic()
            if st.name == f'{RECORDER_NODE}: recording':
                self.recorder_matched = {kv.key[:-len(' matched')]: int(kv.value)
                                         for kv in st.values if kv.key.endswith(' matched')}

    def recording(self, topics) -> bool:
        """True once the recorder's reader of every one of ``topics`` is matched with every
        publisher of it this node sees (and at least one): nothing published from now on is
        missing from the file for want of a DDS match.
        """
        return all(self.recorder_matched.get(t, 0) >= max(1, self.node.count_publishers(t))
                   for t in topics)

    def wait(self, predicate, timeout, what):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.05)
            if predicate():
                return
            for name, p in self.procs.items():
                if p.poll() is not None:
                    raise RuntimeError(f'{name} exited with code {p.returncode} while waiting '
                                       f'for {what}')
        raise RuntimeError(f'timed out after {timeout:.0f} s waiting for {what}')

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.05)

    def hold(self, sim_seconds, what):
        """Spin until the simulation has advanced ``sim_seconds`` (speed topic stamps)."""
        t_end = self.sim_t + sim_seconds
        # generous wall limit: a simulator 5x slower than real time still finishes
        self.wait(lambda: self.sim_t >= t_end, 5.0 * sim_seconds + 60.0, what)

    def _call(self, fut, what):
        end = time.monotonic() + 20.0
        while not fut.done() and time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.05)
        if not fut.done():
            raise RuntimeError(f'no answer from {SIM_NODE} ({what})')
        return fut.result()

    def set(self, **values):
        from rclpy.parameter import Parameter
        params = [Parameter(k.replace('__', '.'), value=v) for k, v in values.items()]
        res = self._call(self.client.set_parameters(params), 'set_parameters')
        for p, r in zip(params, res.results):
            if not r.successful:
                raise RuntimeError(f'{SIM_NODE} rejected {p.name}={p.value}: {r.reason}')

    def get(self, name):
        from rclpy.parameter import parameter_value_to_python
        res = self._call(self.client.get_parameters([name]), 'get_parameters')
        return parameter_value_to_python(res.values[0])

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


class Rig:
    """recorder + simulator + analyzer as processes, and the script's :class:`Session`.

    ``sim_params`` are extra ``NAME:=VALUE`` settings of the simulator (``-p``).  :meth:`start`
    starts the recorder, then the analyzer, then (once the recorder subscribed to every analyzer
    output) the simulator, and returns the session once the simulator's parameter services
    answer, the recorder's readers are matched with every publisher, the analyzer subscribes and
    the first output arrived; :meth:`stop` stops the source first, gives the analyzer a moment to
    work off its queue and stops the recorder last (so it finishes the file) and returns 0, or 1
    if a node exited abnormally.
    """

    def __init__(self, out: Path, mcap_path: Path, *, config=None, bearing: str | None = None,
                 sim_params=(), startup_timeout: float = 240.0, tag: str = 'demo'):
        self.out = Path(out)
        self.mcap_path = Path(mcap_path)
        self.config = config
        self.bearing = bearing
        self.sim_params = list(sim_params)
        self.startup_timeout = startup_timeout
        self.tag = tag
        self.procs: dict[str, subprocess.Popen] = {}
        self.session: Session | None = None
        self.lock = None
        self.domain = None

    def commands(self) -> dict[str, list[str]]:
        # simulation time starts once the recorder (the one subscriber of every data topic)
        # is matched: the file then holds the run from revolution 1 on
        sim = _exe('simulator') + ['--ros-args', '-r', f'__ns:={NAMESPACE}',
                                   '--params-file', str(_config_path(self.config)),
                                   '-p', 'wait_for_subscribers:=1']
        if self.bearing:
            sim += ['-p', f'bearing.model:={self.bearing}']
        for extra in self.sim_params:
            sim += ['-p', extra]
        return {   # recorder first: it sees every topic appear
            'recorder': _exe('recorder') + ['--ros-args', '-r', f'__ns:={NAMESPACE}',
                                            '-p', f'output:={self.mcap_path.resolve()}'],
            'simulator': sim,
            'analyzer': _exe('analyzer') + ['--ros-args', '-r', f'__ns:={NAMESPACE}'],
        }

    def start(self) -> Session:
        (self.out / 'logs').mkdir(parents=True, exist_ok=True)
        self.domain, self.lock = claim_domain()
        env = isolated_env(self.out.resolve(), self.domain)
        cmds = self.commands()

        def launch(name):
            log = open(self.out / 'logs' / f'{name}.log', 'w')
            self.procs[name] = subprocess.Popen(cmds[name], env=env, stdout=log,
                                                stderr=subprocess.STDOUT, cwd=self.out)

        # the recorder first, and the others only once it listens on /parameter_events: the
        # nodes declare their parameters (recorded as 'new' events) as they start
        launch('recorder')
        s = self.session = Session(env)
        s.procs = self.procs
        s.wait(lambda: s.recording(['/parameter_events', '/diagnostics']), self.startup_timeout,
               'the recorder to record /parameter_events')
        # then the analyzer, and the simulator only once the recorder records every analyzer
        # output: a result the analyzer published before the recorder found its topic (it polls
        # the graph) would be missing from the file (CI: the first ~200 revolutions' Poincare
        # points, on a loaded machine)
        launch('analyzer')
        s.wait(lambda: s.recording(analyzer_outputs() + ['/parameter_events']),
               self.startup_timeout, 'the recorder to record the analyzer outputs')
        launch('simulator')
        s.wait(lambda: s.client.services_are_ready(), self.startup_timeout,
               'the simulator parameter services')
        # parameter changes of the session are recorded only once the recorder's reader of
        # /parameter_events is matched with the simulator's writer (CI, loaded: the first
        # speed_ramp_rpm_per_s change was missing from the file)
        s.wait(lambda: s.node.count_subscribers(f'{NAMESPACE}/waveform') >= 2
               and s.recording(simulator_topics() + ['/parameter_events', '/diagnostics']),
               self.startup_timeout, 'recorder and analyzer subscriptions')
        s.wait(lambda: s.sim_t is not None, self.startup_timeout, 'the first simulator output')
        return s

    def _drain_analyzer(self, quiet_s: float = 1.5, limit_s: float = 30.0) -> None:
        """After the source stopped: let the analyzer work off its queue (a loaded machine
        leaves it seconds behind) until its /diagnostics have been quiet for ``quiet_s``
        (it reports every ``spectrum_every_revs`` blocks), at most ``limit_s``.
        """
        s = self.session
        if s is None:
            time.sleep(quiet_s)
            return
        end = time.monotonic() + limit_s
        s.analyzer_seen = time.monotonic()
        while time.monotonic() < end and time.monotonic() - s.analyzer_seen < quiet_s:
            s.ex.spin_once(timeout_sec=0.05)

    def run(self, body):
        """Start the rig, call ``body(session)``, stop the rig (always).  Returns ``(code,
        result)``: code 0, or 1 when the session failed (said on stderr), a node exited
        abnormally or no recording was written; ``result`` is what ``body`` returned.
        """
        code, result = 0, None
        try:
            result = body(self.start())
        except (RuntimeError, OSError) as exc:
            print(f'{self.tag}: error: {exc}', file=sys.stderr)
            code = 1
        finally:
            code = self.stop() or code
        if not self.mcap_path.exists():
            print(f'{self.tag}: no recording at {self.mcap_path}', file=sys.stderr)
            code = 1
        return code, result

    def stop(self) -> int:
        code = 0
        for name in ('simulator', 'analyzer', 'recorder'):
            if name == 'analyzer' and 'simulator' in self.procs:
                self._drain_analyzer()
            if name == 'analyzer' and self.session is not None:
                self.session.close()
                self.session = None
            if name in self.procs:
                rc = _stop(name, self.procs[name])
                if rc not in (0, None, -signal.SIGINT):
                    print(f'{self.tag}: {name} exited with code {rc} (see '
                          f'{self.out}/logs/{name}.log)', file=sys.stderr)
                    code = 1
        self.procs = {}
        if self.lock is not None:
            self.lock.close()
            self.lock = None
        return code
