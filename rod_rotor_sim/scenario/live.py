"""The scenario engine's live back-end: a rig of node processes -- recorder, analyzer and
simulator started as separate processes in an isolated ROS 2 environment of their own (a free
``ROS_DOMAIN_ID`` locked for the session, localhost-only discovery, ``ROS_HOME`` under the
output folder) -- and :class:`Session`, the engine's own rclpy node that waits for the rig, sets
parameters through the simulator's parameter services and counts holds in *simulation* time.
:class:`LiveBackend` is what :func:`rod_rotor_sim.scenario.engine.play` drives.
"""
from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from rod_rotor_sim.nodes.isolation import claim_domain_id
from rod_rotor_sim.params.vocabulary import (ANALYZER_OUTPUT_TOPICS, MONITOR_OUTPUT_TOPICS,
                                             SIMULATOR_DATA_TOPICS)

from rod_rotor_sim._stamps import stamp_parts
from rod_rotor_sim.params.vocabulary import (ANALYZER_NODE, LABEL_STATUS, LABEL_TOPIC,
                                             RECORDER_NODE, SESSION_STATUS)
from rod_rotor_sim.params.vocabulary import RIG_NAMESPACE as NAMESPACE
from rod_rotor_sim.params.vocabulary import SIMULATOR_NODE as SIM_NODE


def simulator_topics() -> list[str]:
    """The simulator's data topics in the rig's namespace (each must be recorded)."""
    return [f'{NAMESPACE}/{t}' for t in SIMULATOR_DATA_TOPICS]


def analyzer_outputs() -> list[str]:
    """The analyzer's and the alarm monitor's result topics in the rig's namespace (each must
    be recorded).
    """
    return [f'{NAMESPACE}/{t}' for t in ANALYZER_OUTPUT_TOPICS + MONITOR_OUTPUT_TOPICS]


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
    """The engine's own rclpy node: waits for the rig, sets parameters, watches the speed."""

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
        self.node = rclpy.create_node('scenario_engine', namespace=NAMESPACE, context=self.ctx)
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
        """A ``scenario_engine: session`` status on /diagnostics, so the log itself says what
        ran (the simulator's read-only settings are fetched from it, not assumed).
        """
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name=f'{SESSION_STATUS}',
                              hardware_id=self.node.get_fully_qualified_name(), message=message,
                              values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
        arr = DiagnosticArray(status=[st])
        if self.sim_t is not None:
            arr.header.stamp.sec, arr.header.stamp.nanosec = stamp_parts(self.sim_t)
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


def _stop(name, proc, timeout=20.0, tag='scenario'):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        print(f'{tag}: {name} did not stop on SIGINT within {timeout:.0f} s; killed',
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
                 sim_params=(), faults: str = 'off', startup_timeout: float = 240.0,
                 tag: str = 'scenario'):
        self.out = Path(out)
        self.faults = faults            # the rotor faults' plan (FAULT_PLANS, fault_plan)
        self.mcap_path = Path(mcap_path)
        self.config = config
        self.bearing = bearing
        self.sim_params = list(sim_params)
        self.startup_timeout = startup_timeout
        self.tag = tag
        self.procs: dict[str, subprocess.Popen] = {}
        self.warm: dict[str, subprocess.Popen] = {}    # the kernel warm-ups beside the start
        self._warm_read: dict[str, int] = {}           # bytes of each one's log reported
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
            # the alarm setpoints are fractions of the bearing clearance: the rotor's own
            'monitor': _exe('monitor') + ['--ros-args', '-r', f'__ns:={NAMESPACE}', '-p',
                                          f'bearing.clearance:={self.clearance()!r}'],
        }

    def start(self, log=print) -> Session:
        """Start the rig (docstring of the class); one progress line per stage to ``log``."""
        t0 = time.monotonic()

        def stage(text):
            log(f'{self.tag}: {time.monotonic() - t0:5.1f} s  {text}')
        (self.out / 'logs').mkdir(parents=True, exist_ok=True)
        self.domain, self.lock = claim_domain()
        env = isolated_env(self.out.resolve(), self.domain)
        cmds = self.commands()

        def launch(name, cmd=None):
            out = open(self.out / 'logs' / f'{name}.log', 'w')
            proc = subprocess.Popen(cmd or cmds[name], env=env, stdout=out,
                                    stderr=subprocess.STDOUT, cwd=self.out)
            if cmd is None:               # a node: the session fails if it exits
                self.procs[name] = proc
            return proc
        # the simulator's kernels are compiled (first run after an install) or loaded from the
        # disk cache beside the recorder's and analyzer's start-up, by two processes (the film
        # group and the step, one per core: rod_rotor_sim._jit shares the compiles), so the
        # simulator process itself only loads them
        # (cached: no warm-up at all; one that only loads would take CPU from the nodes)
        if not kernels_cached(self.support() == 'pedestal', self.bearing_model(), self.faults):
            self.warm = {'warmup-film': launch('warmup-film', self.warmup_command('film')),
                         'warmup': launch('warmup', self.warmup_command())}
        stage('starting the recorder, the analyzer and the alarm monitor' + (
            '; compiling the simulator kernels beside them on both cores (the first run after '
            'an install)' if self.warm else ''))
        # recorder and analyzer together: the analyzer publishes nothing before the simulator
        # runs, and its parameter declarations are announced again to a /parameter_events
        # reader that matches later (nodes/common.DeclarationAnnouncer)
        launch('recorder')
        launch('analyzer')
        launch('monitor')
        s = self.session = Session(env)
        s.procs = self.procs

        def with_news(predicate):       # a wait's test, and the warm-ups' lines meanwhile
            def check():
                self._warm_news(stage)
                return predicate()
            return check
        s.wait(with_news(lambda: s.recording(['/parameter_events', '/diagnostics'])),
               self.startup_timeout, 'the recorder to record /parameter_events')
        stage('recorder listening')
        # the simulator only once the recorder records every analyzer output: a result the
        # analyzer published before the recorder found its topic (it polls the graph) would be
        # missing from the file (CI: the first ~200 revolutions' Poincare points, loaded)
        s.wait(with_news(lambda: s.recording(analyzer_outputs() + ['/parameter_events'])),
               self.startup_timeout, 'the recorder to record the analyzer outputs')
        stage('analyzer up and recorded')
        # the simulator starts now, beside the warm-ups if they still run: its own start-up
        # (imports, node, discovery) overlaps their compile, and it waits for and loads what
        # they compile (rod_rotor_sim._jit) instead of compiling it a second time
        compiling = self._warm_news(stage)
        stage('starting the simulator' + (
            ' (it loads the kernels as the warm-ups finish them: the first run after an '
            'install compiles them, about 20 CPU seconds; later runs load them)'
            if compiling else ''))
        launch('simulator')

        s.wait(with_news(lambda: s.client.services_are_ready()),
               self.startup_timeout + (600.0 if compiling else 0.0),
               'the simulator parameter services')
        # parameter changes of the session are recorded only once the recorder's reader of
        # /parameter_events is matched with the simulator's writer (CI, loaded: the first
        # speed_ramp_rpm_per_s change was missing from the file)
        s.wait(with_news(lambda: s.node.count_subscribers(f'{NAMESPACE}/waveform') >= 2
                         and s.recording(simulator_topics() + ['/parameter_events',
                                                               '/diagnostics'])),
               self.startup_timeout, 'recorder and analyzer subscriptions')
        compiling = self._warm_news(stage)
        stage('simulator up, every topic recorded; waiting for the first sample' + (
            ' (its first step loads the step kernels once the warm-up has compiled them)'
            if compiling else ''))

        s.wait(with_news(lambda: s.sim_t is not None),
               self.startup_timeout + (600.0 if compiling else 0.0), 'the first simulator output')
        stage('first sample')
        return s

    def support(self) -> str | None:
        """The simulator's ``support.model`` override of the scenario, None if it has none."""
        for item in self.sim_params:
            name, _, value = item.partition(':=')
            if name == 'support.model':
                return value.strip().strip('"\'')
        return None

    def bearing_model(self) -> str:
        """The simulator's ``bearing.model``: the rig's, a simulator override, the config's."""
        for item in self.sim_params:
            name, _, value = item.partition(':=')
            if name == 'bearing.model':
                return value.strip().strip('"\'')
        if self.bearing:
            return self.bearing
        from rod_rotor_sim.params import load_config
        return str(load_config(_config_path(self.config)).values['bearing.model'])

    def clearance(self) -> float:
        """The rotor's radial bearing clearance [m] (config, then a simulator override)."""
        from rod_rotor_sim.params import load_config
        for item in self.sim_params:
            name, _, value = item.partition(':=')
            if name == 'bearing.clearance':
                return float(value)
        return float(load_config(_config_path(self.config)).values['bearing.clearance'])

    def _warm_news(self, stage) -> bool:
        """A progress line for each line a warm-up wrote to its log since the last call (one
        per compile stage: ``rod-rotor-sim warmup`` prints them as it goes), and one for a
        warm-up that failed (the simulator then compiles what it misses itself).  True while
        one still runs.
        """
        for name, proc in list(self.warm.items()):
            done = proc.poll() is not None      # before reading: no line written after it
            log = self.out / 'logs' / f'{name}.log'
            seen = self._warm_read.get(name, 0)
            try:
                with open(log, 'rb') as fh:
                    fh.seek(seen)
                    text = fh.read()
            except OSError:
                text = b''
            # whole lines only while it runs (the rest is still being written)
            end = len(text) if done else text.rfind(b'\n') + 1
            self._warm_read[name] = seen + end
            if proc.returncode in (None, 0):
                for line in text[:end].decode(errors='replace').splitlines():
                    if line.strip():
                        stage(line.strip())
            if not done:
                continue
            del self.warm[name]
            if proc.returncode != 0:
                stage(f'{name} failed (exit {proc.returncode}, see {log}); the simulator '
                      'compiles what it misses itself')
        return bool(self.warm)

    def warmup_command(self, group: str = 'all') -> list[str]:
        return warmup_command(group, self.config, self.bearing_model(), self.support(),
                              self.faults)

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
        warm, self.warm = self.warm, {}
        for proc in warm.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        for name in ('simulator', 'analyzer', 'monitor', 'recorder'):
            if name == 'analyzer' and 'simulator' in self.procs:
                self._drain_analyzer()
            if name == 'analyzer' and self.session is not None:
                self.session.close()
                self.session = None
            if name in self.procs:
                rc = _stop(name, self.procs[name], tag=self.tag)
                if rc not in (0, None, -signal.SIGINT):
                    print(f'{self.tag}: {name} exited with code {rc} (see '
                          f'{self.out}/logs/{name}.log)', file=sys.stderr)
                    code = 1
        self.procs = {}
        if self.lock is not None:
            self.lock.close()
            self.lock = None
        return code


# --------------------------------------------------------------------------------------------
# the engine's live back-end

#: ``faults`` of the warm-ups: the rotor has no fault on ('off'), one on from the start
#: ('start': compile the step with the fault terms), or a later phase turns one on ('later':
#: the step without them first, then, in the background, the one with them)
FAULT_PLANS = ('off', 'start', 'later')
#: a rotor fault for a warm-up's throwaway step with the fault terms (any one compiles all)
_WARM_FAULT = {'bow.disk_1.magnitude': 1e-7}


def warm_up(config=None, bearing: str | None = None, support: str | None = None, *,
            faults: str = 'off', nice_tail: int = 0, progress=None) -> str:
    """Compile (or load) the kernels the simulator node will run: one step of a rotor with
    the config's values (and ``bearing``, ``support`` = support.model, ``faults``: one of
    :data:`FAULT_PLANS`; :meth:`SimulatorCore.warm_step`), then with this process's nice value
    raised by ``nice_tail`` (the rig's warm-ups: not needed for the first sample) the step
    with the fault terms if a later phase needs it, and the analyzer's 0-1 test.
    ``progress(text)`` is called as each stage is done.  Returns the bearing model.
    """
    progress = progress or (lambda text: None)
    from rod_rotor_sim.nodes import ros_params as RP
    from rod_rotor_sim.nodes.sim_core import SimulatorCore
    from rod_rotor_sim.params import load_config
    specs = RP.simulator_specs()
    values = {name: spec.default for name, spec in specs.items()}
    values.update({k: v for k, v in load_config(_config_path(config)).values.items()
                   if k in specs})
    if bearing:
        values['bearing.model'] = specs['bearing.model'].validate(bearing)
    if support:
        values['support.model'] = specs['support.model'].validate(support)
    # the simulator's step is this process's to compile from now on: a simulator started
    # beside it waits and loads it (_jit.reserve) instead of compiling it too (the support's
    # force, its first callee: the film warm-up's)
    pedestal = values.get('support.model') == 'pedestal'
    model = values['bearing.model']
    faulted = faults == 'start'
    with _reserve_entry(pedestal, model, 'run_block', faulted):
        # while the film warm-up compiles the film force and its Jacobians (what the support's
        # force and the tangent predictor need): the step's other leaf kernels
        film, step = _leaf_calls(pedestal, model, faulted)
        _run_calls(step)
        _take_from_the_end(film)
        # then the step (it loads the support's force, in its type inference), from centred
        # journals: the static equilibrium (SciPy) is the simulator's own start-up
        progress("the step's leaf kernels")
        SimulatorCore.warm_step(dict(values, **_WARM_FAULT) if faulted else values)
    progress('the step')
    _nice(nice_tail)
    if faults == 'later':
        # ahead of the phase that turns a fault on (the simulator waits for and loads it if
        # it gets there first): the few kernels with a ``faults`` argument, then the step
        for part in _leaf_calls(pedestal, model, faulted=True):
            _run_calls(part)
        SimulatorCore.warm_step(dict(values, **_WARM_FAULT))
        progress("the step with the rotor faults' terms")
    # the analyzer's compiled 0-1 test (issue 18; in the rig the film warm-up compiles it)
    from rod_rotor_sim.analysis import classify
    classify.warm_up()
    progress("the analyzer's 0-1 test")
    return str(model)


def warmup_command(group: str, config, bearing: str, support: str | None,
                   faults: str) -> list[str]:
    """The ``rod-rotor-sim warmup`` command line of a warm-up process (``group``: all, film)
    for the simulator's kernels: the ``config``'s, bearing model ``bearing`` (its pack
    family's), ``support`` (support.model: its own step kernels; None: the config's) and the
    fault terms as ``faults`` (:data:`FAULT_PLANS`) needs them.
    """
    exe = Path(sys.executable).parent / 'rod-rotor-sim'
    cmd = ([str(exe)] if exe.exists() else [sys.executable, '-m', 'rod_rotor_sim.cli'])
    cmd += ['warmup', '--group', group, '--config', str(_config_path(config)),
            '--bearing', bearing]
    if support:
        cmd += ['--support', support]
    return cmd + ['--faults', faults]


def fault_plan(scenario) -> str:
    """One of :data:`FAULT_PLANS` for ``scenario``: a rotor fault (bow, misalignment,
    breathing joint) on from the start (the config with the scenario's simulator settings),
    turned on by a later phase's ``set``/``scale``, or never.
    """
    from rod_rotor_sim.params import SCHEMA, load_config, to_dimensionless
    from rod_rotor_sim.rotor import faults

    def updated(params, updates):       # (the rotor's parameters; the nodes' own are not)
        return params.with_updates({k: v for k, v in updates.items() if k in SCHEMA})
    params = updated(load_config(_config_path(scenario.config)), scenario.simulator)
    if faults.any_on(to_dimensionless(params)):
        return 'start'
    for ph in scenario.phases:
        scaled = {k: params.values[k] * f for k, f in ph.scale.items() if k in SCHEMA}
        params = updated(params, {**ph.set, **scaled})
        if faults.any_on(to_dimensionless(params)):
            return 'later'
    return 'off'


def _reserve_entry(pedestal: bool, model: str, name: str, faulted: bool = False):
    """:func:`_jit.reserve` of the simulator's entry point ``name`` (``'run_block'``, the
    step, or ``'force'``, the support's force: the static equilibrium's first compile from
    Python and the step's first callee) on ``pedestal`` (else rigid) supports for bearing
    ``model``'s pack family, with (``faulted``) or without the rotor faults' terms.
    """
    from rod_rotor_sim import _jit
    from rod_rotor_sim.rotor import _kernels as K
    from rod_rotor_sim.rotor import _kernels_ped as KP
    names = {('run_block', False): 'run_block', ('run_block', True): 'run_block_ped',
             ('force', False): '_force_rigid', ('force', True): '_force_ped'}
    entry = getattr(KP if pedestal else K, names[name, pedestal])
    return _jit.reserve(entry, matching=_family_signatures(model, faulted))


def _family_signatures(model: str, faulted: bool = False):
    """``_jit.has_index``'s ``matching`` for bearing ``model``: the signatures that take a pack
    of its family (the compiled code for it), with (``faulted``: an array) or without (None,
    the only argument of that type) the rotor faults' terms.
    """
    import numba

    from rod_rotor_sim.bearing.models import pack_family_example
    pack = numba.typeof(pack_family_example(model)[1])
    return lambda types: pack in types and (numba.types.none not in types) == faulted


def kernels_cached(pedestal: bool = False, model: str = 'fast', faults: str = 'off') -> bool:
    """True if the simulator's step (on ``pedestal`` supports, else rigid) for bearing
    ``model``'s pack family, with or without the fault terms as ``faults`` (one of
    :data:`FAULT_PLANS`) needs, has been compiled into this environment's cache before (then
    the warm-up only loads: no second process is worth its start-up).
    """
    from rod_rotor_sim import _jit
    from rod_rotor_sim.rotor import _kernels as K
    from rod_rotor_sim.rotor import _kernels_ped as KP
    step = KP.run_block_ped if pedestal else K.run_block
    variants = {'off': (False,), 'start': (True,), 'later': (False, True)}[faults]
    return all(_jit.has_index(step, _family_signatures(model, v)) for v in variants)


def warm_up_film(config=None, bearing: str | None = None, support: str | None = None, *,
                 faults: str = 'off', nice_tail: int = 0, progress=None) -> str:
    """Compile (or load) the film-force entry points the simulator's step calls and the step's
    leaf kernels (on ``support`` = support.model, default the config's): the part of
    :func:`warm_up` that a second process does beside it on the second core (that one loads
    them from the cache when it gets to them, ``rod_rotor_sim._jit``), then the analyzer's 0-1
    test (``faults``, ``nice_tail``, ``progress``: as :func:`warm_up`).  Returns the bearing
    model.
    """
    progress = progress or (lambda text: None)
    from rod_rotor_sim.params import load_config
    values = load_config(_config_path(config)).values
    model = bearing or values['bearing.model']
    pedestal = (support or values.get('support.model')) == 'pedestal'
    faulted = faults == 'start'
    film, step = _leaf_calls(pedestal, model, faulted)
    # the support's force is this process's: the step's process and a simulator started
    # beside it wait for it and load it
    with _reserve_entry(pedestal, model, 'force', faulted):
        # the journal force first: it compiles the film force as its callee
        _run_calls(film[:1])
        progress('the film force')
        # then the journal force's chain, run_block's own leaves and the support's force;
        # the step's own process compiles the rest meanwhile
        _run_calls(film[1:])
        _take_from_the_end(step)
    progress("the journal force, its Jacobian, the support's force and the step's other "
             "leaf kernels")
    # the simulator's resampling onto the publish grid and the waveform (its first tick)
    from rod_rotor_sim.nodes import _resample_kernel
    _resample_kernel.warm_up()
    progress("the resampler")
    # the analyzer's 0-1 test is not needed for the first sample: at a low priority, on the
    # core the step's compile does not use (ready about when the analyzer first needs it)
    _nice(nice_tail)
    from rod_rotor_sim.analysis import classify
    classify.warm_up()      # the analyzer's: done here the step's process only loads it
    progress("the analyzer's 0-1 test")
    return str(model)


def _nice(inc: int) -> None:
    if inc:
        with contextlib.suppress(OSError):
            os.nice(inc)


def _leaf_calls(pedestal: bool, model: str, faulted: bool = False) -> tuple[list, list]:
    """The step's compiled callees (rotor internals), each as a call with the step's argument
    types for bearing ``model`` (its pack family's) and a rotor with (``faulted``) or without
    rotor faults (``rotor.faults.active``), in two parts: ``(film, step)``.
    ``film``: the film warm-up's: the journal force (film + wall; it compiles the film force),
    the rotor's force terms, the journal force's FD Jacobian, run_block's own leaves, the
    support's force (the step's first callee) and, last, what needs the step part's film
    Jacobian (the tangent predictor's chain) and the solve; ``step``: what the step's own
    process compiles meanwhile, before the step: the film Jacobian (first: the film part's
    chain needs it; the film force it calls is the film part's first), the step matrix, the
    residual of the corrections, run_block's step size and speed (docs/ROTOR.md "Cold
    start": how the halves were balanced).  Either process loads what
    the other compiled first (``rod_rotor_sim._jit``).  The helpers inlined by LLVM
    (``_jit.INLINE``) are compiled here like the rest; numba ``inline='always'`` ones are not
    (no use standalone).
    """
    from functools import partial

    import numpy as np

    from rod_rotor_sim.bearing.models import pack_family_example
    from rod_rotor_sim.rotor import _kernels as K
    from rod_rotor_sim.rotor import _kernels_ped as KP
    mid, pack = pack_family_example(model)
    n = K.N_PED if pedestal else K.N
    par, vec, eye = np.zeros(K.N_PAR), np.zeros(n), np.eye(n)
    faults = par if faulted else None
    ws, piv, jac = K.workspace(n)
    # no film entry point (bearing._dispatch) is called from Python here: compiled so, before
    # its compiled callers, it made the step they are inlined into 7-9 % dearer per step
    # (docs/ROTOR.md "Cold start"); compiled as their callee it does not.  Each call a
    # partial of its compiled function (``.func``: _take_from_the_end claims it)
    film = [   # the journal force, the rotor's force terms, the journal force's FD Jacobian
        partial(K._station, 0.1, 0.2, 0.01, 0.02, 1.0, mid, pack, par),
        partial(K._force_rotor, vec, vec, 1.0, 0.0, 0.0, vec, par, vec.copy(), faults),
        partial(K._station_fd_jacobian, 0.1, 0.2, 0.01, 0.02, 0.0, 0.0, 1.0, mid, pack, par,
                jac, 0),
        # run_block's own
        partial(K._track_contacts, vec, 0.0, par, np.zeros((4, 5)), np.zeros(4, np.int64),
                np.zeros(1, np.int64), np.zeros(2, np.int64), np.zeros((2, 3))),
        partial(K._residual_acc, vec, vec, 1.0, vec, vec, eye, eye, 0.0, par, vec.copy())]
    step = [
        partial(K._film_jacobian, 0.1, 0.2, 0.01, 0.02, 1.0, mid, pack, par, jac, 0),
        partial(K._condense, 1.0, 1.0, 1.0, 0.0, eye, eye * 0.0, eye, par, ws, piv)]
    # run_block's step size and speed
    speed = [partial(K.step_size, 1.0, par), partial(K.speed_profile, 1.0, 1.0, 0.0, 0.01)]
    # then the support's force (its callees are above): the step's first callee, which its
    # process then loads instead of compiling it at the head of its serial chain
    if pedestal:    # the pedestal step's own helpers too (their chain compiled them itself)
        film += [partial(KP._looseness, vec, par, vec.copy()),
                 partial(KP._force_ped, vec, vec, 1.0, 0.0, 0.0, mid, pack, vec, par,
                         vec.copy(), faults),
                 partial(KP._residual_acc_ped, vec, vec, vec, vec, eye, eye, vec.copy()),
                 *speed,
                 # last: it needs the step part's film Jacobian
                 partial(KP._journal_forces_jac_ped, vec, vec, 1.0, mid, pack, par,
                         vec.copy(), jac)]
        step += [partial(KP._factor_journals_ped, ws, piv, jac, 1.0, True),
                 partial(KP._solve_step_ped, vec, ws, piv)]
    else:   # then the tangent predictor's journal forces (they need the step part's film
        # Jacobian, compiled meanwhile) and the solve
        film += [partial(K._force_rigid, vec, vec, 1.0, 0.0, 0.0, mid, pack, vec, par,
                         vec.copy(), faults),
                 partial(K._journal_forces_jac, vec, vec, 1.0, mid, pack, par, vec.copy(),
                         jac),
                 partial(K._solve_step, vec, ws, piv)]
        step += [partial(K._factor_journals, ws, piv, jac, 1.0, True),
                 partial(K._residual_acc_d, vec, vec, vec, vec, eye, eye, vec.copy()),
                 *speed]
    return film, step


def _take_from_the_end(calls) -> None:
    """Compile what the other warm-up has not started of its list ``calls`` (from
    :func:`_leaf_calls`), from its end while that one works from its start: both lists then end
    about together whichever process the machine runs faster.  Each function is compiled once
    (its compile marker, ``_jit.claim``); stops at the first one compiled or being compiled.
    """
    from rod_rotor_sim import _jit
    for call in reversed(calls):
        with _jit.claim(getattr(call, 'func', None)) as mine:
            if not mine:
                return
            _run_calls([call])


def _run_calls(calls) -> None:
    for call in calls:
        try:
            call()
        except Exception:           # noqa: BLE001 compiled (or not callable so): either way
            pass


def _ros_value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return str(value)


class LabelPublisher:
    """The ground-truth topic: the current label at every change and once per wall second."""

    def __init__(self, session: Session, period_s: float = 1.0):
        from diagnostic_msgs.msg import DiagnosticArray
        self.session = session
        self.pub = session.node.create_publisher(DiagnosticArray, LABEL_TOPIC, 10)
        self.current: dict[str, str] | None = None
        self.timer = session.node.create_timer(period_s, self.publish)

    def set(self, values: dict) -> None:
        self.current = dict(values)
        self.publish()

    def publish(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        if self.current is None:
            return
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name=LABEL_STATUS,
                              message=self.current['label'],
                              hardware_id=self.session.node.get_fully_qualified_name(),
                              values=[KeyValue(key=k, value=v) for k, v in self.current.items()])
        arr = DiagnosticArray(status=[st])
        arr.header.stamp.sec, arr.header.stamp.nanosec = stamp_parts(self.session.sim_t or 0.0)
        self.pub.publish(arr)


class LiveBackend:
    """:class:`Rig` + :class:`Session` as a scenario-engine back-end (``engine.Backend``)."""

    def __init__(self, scenario, out: Path, mcap_path: Path, *, startup_timeout: float = 240.0,
                 log=print):
        sim_params = [f'{k}:={_ros_value(v)}' for k, v in scenario.simulator.items()]
        self.rig = Rig(out, mcap_path, config=scenario.config, bearing=scenario.bearing,
                       sim_params=sim_params, faults=fault_plan(scenario),
                       startup_timeout=startup_timeout, tag='scenario')
        self.log = log
        self.session: Session | None = None
        self.labels: LabelPublisher | None = None

    def start(self) -> None:
        self.log(f'scenario: starting recorder, analyzer, simulator in a private ROS domain '
                 f'(localhost only), logs in {self.rig.out / "logs"}')
        self.session = s = self.rig.start(log=self.log)
        self.labels = LabelPublisher(s)
        # matched, not only subscribed: a label sent before the recorder's reader is matched
        # with this writer is not in the file (Session.recording)
        s.wait(lambda: s.recording([LABEL_TOPIC]), 30.0,
               'the recorder to record the label topic')
        settings = {k: s.get(k) for k in ('bearing.model', 'integration.integrator',
                                          'integration.steps_per_rev', 'contact.kb',
                                          'contact.kr', 'publish_rate_hz', 'real_time_factor')}
        s.publish_status(settings, 'session started')

    @property
    def sim_t(self) -> float:
        return self.session.sim_t

    @property
    def rpm(self):
        return self.session.rpm

    def get(self, name):
        return self.session.get(name)

    def set(self, changes: dict) -> None:
        self.session.set(**{k.replace('.', '__'): v for k, v in changes.items()})

    def label(self, values: dict) -> None:
        self.labels.set(values)

    def wait_speed(self, target_rpm: float, timeout_s: float, what: str) -> None:
        s = self.session
        tol = max(1.0, 1e-4 * target_rpm)
        # the timeout is in simulation seconds; at real-time factor 1 the wall is the same,
        # and a slow machine gets 5x on top (Session.hold's rule)
        s.wait(lambda: s.rpm is not None and abs(s.rpm - target_rpm) <= tol,
               5.0 * timeout_s + 60.0, what)

    def hold(self, seconds: float, what: str) -> None:
        self.session.hold(seconds, what)

    def stop(self) -> int:
        if self.session is not None:
            try:
                self.session.publish_status({}, 'session done')
                self.session.spin_for(0.3)
            except Exception:           # noqa: BLE001 a broken session still stops the rig
                pass
        self.session = None
        return self.rig.stop()
