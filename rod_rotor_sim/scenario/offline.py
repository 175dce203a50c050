"""The scenario engine's offline back-end: the live rig's computations in one process, stepped
in simulation time, with no DDS, recorded straight to MCAP.

:class:`OfflineBackend` runs the simulator node's core (:class:`~rod_rotor_sim.nodes.sim_core.
SimulatorCore`: rotor, self-healing, publish grid, probes, keyphasor, waveform blocks) and the
analyzer's (:class:`~rod_rotor_sim.analysis.stream.StreamAnalyzer`) and writes what the nodes
would publish, built by the same message functions (``nodes/simulator_messages.py``,
``nodes/analyzer_messages.py``): the same topics, message types, frame ids and stamps as a
recording of the live rig, so every reader, ``plot``, ``mcap info``, ``replay`` and the summary
work on it unchanged.  What differs, by design (docs/SCENARIOS.md, "Offline"):

* the simulation advances in chunks of :data:`CHUNK_S` simulation seconds instead of wall-clock
  ticks; phase changes land exactly at the hold's end (live: within one tick of it);
* log times are simulation time [ns]: the 1 kHz samples and ``speed`` at their stamps, what is
  derived from a chunk (keyphasor, waveform, analyzer results, diagnostics) at the chunk's end
  -- a recorder's receive time in simulation time;
* ``/clock`` every :data:`CLOCK_PERIOD_S` (the live simulator's tick at real-time factor 1);
  ``/diagnostics`` every ``diagnostics_period_s`` of simulation time; the pacing status has
  requested real-time factor 0 (as fast as possible) and no wall-clock figures, so that two
  runs of one scenario give identical message data;
* the parameter declarations are written once at t = 0, each change at the simulation time it
  was made, as ``/parameter_events`` of the simulator node.
"""
from __future__ import annotations

import collections
import functools
import math
import os

import numpy as np

from rod_rotor_sim._stamps import stamp_parts, time_ns
from rod_rotor_sim.params import ConfigError, find_config, load_config
from rod_rotor_sim.params.vocabulary import (ANALYZER_NODE, LABEL_STATUS, LABEL_TOPIC,
                                             RIG_NAMESPACE, SESSION_STATUS, SIMULATOR_NODE)

MONITOR_NODE = f'{RIG_NAMESPACE}/rotor_monitor'
CHUNK_S = 0.25                # simulation seconds per core advance
CLOCK_PERIOD_S = 0.01          # /clock period [s simulation time]
LABEL_PERIOD_S = 1.0           # the label is repeated this often [s simulation time]
ANALYZER_BATCH_S = 1.0         # the analyzer is fed this much simulation time at once
#: batches the simulation may run ahead of the analyzer child's results (each outstanding
#: batch holds one of the child's shared memories: at most analysis.stream.SHARED_PUSH_BUFFERS;
#: 2 at least, in effect: the previous batch's results go with the write that ends this
#: batch, so the push of the next one cannot wait for them)
AHEAD_BATCHES = 3
# QoS the live publishers offer (docs/NODES.md "QoS"), recorded per channel as rosbag2 does
_DATA_DEPTH, _OUTPUT_DEPTH = 2000, 8000


def _qos(depth: int) -> list[dict]:
    from rod_rotor_sim.recording import qos_dict
    return [qos_dict(depth=depth)]


class OfflineBackend:
    """A scenario-engine back-end (``engine.Backend``) without DDS: see the module docstring.

    ``chunk_s`` [s]: simulation time per core advance (results do not depend on it except
    where the block boundaries show: the log times of what is derived from a chunk).
    """

    def __init__(self, scenario, mcap_path, *, log=print, chunk_s: float = CHUNK_S,
                 compression: str = 'zstd', parallel: bool | None = None):
        self.scenario = scenario
        self.mcap_path = mcap_path
        self.log = log
        self.chunk_s = float(chunk_s)
        self.parallel = parallel        # analyzer in a second process (None: if 2+ cores)
        self.compression = compression
        self.writer = None
        self.core = None
        self.analyzer = None
        self._label: dict | None = None
        self._probe_batch: dict = {}           # what the analyzer gets at the next batch
        self._wave_batch: list = []
        # writes to the file waiting, in order, for the analyzer child's results (_emit)
        self._held: collections.deque = collections.deque()
        self._unclaimed = 0                     # pushes whose results no held write awaits
        self._analyzer_failed = False
        self._interrupt = False                 # a deferred Ctrl-C (_defer_sigint)
        self._sigint_before = None
        self.stopped_by: int | None = None      # the signal that ended the run, if one did

    # ------------------------------------------------------------------ set-up
    def _values(self):
        """The simulator's parameter values as the live node would declare them: schema
        defaults, the config file, the scenario's bearing and ``simulator:`` settings.
        """
        from rod_rotor_sim.nodes import ros_params as RP
        specs = RP.simulator_specs()
        config_name = self.scenario.config or 'paper_rotor.yaml'
        config = load_config(config_name)
        values = {name: spec.default for name, spec in specs.items()}
        # the node's own settings a config may hold too (publish_rate_hz, ...: ``extra``),
        # applied as the live node applies its params file; what neither knows is said
        values.update({k: v for k, v in {**config.extra, **config.values}.items()
                       if k in specs})
        for text in RP.config_name_warnings(config_name, config.extra):
            self.log(f'scenario: warning: {text}')
        if self.scenario.bearing:
            values['bearing.model'] = self.scenario.bearing
        values.update(self.scenario.simulator)
        values = {name: specs[name].validate(v) for name, v in values.items()}
        # as the node: the whole rotor set is checked together (e.g. a shaft that is not
        # positive definite), not only each value
        from rod_rotor_sim.params import SCHEMA, RotorParams
        RotorParams.from_mapping({k: values[k] for k in SCHEMA})
        self.config_file = str(find_config(config_name))
        return specs, values

    def start(self) -> None:
        from rod_rotor_sim.analysis.stream import StreamAnalyzer
        from rod_rotor_sim.nodes import ros_params as RP
        from rod_rotor_sim.nodes.sim_core import SimulatorCore
        from rod_rotor_sim.recording import Rosbag2McapWriter
        try:
            self.specs, values = self._values()
        except ConfigError as exc:
            raise RuntimeError(f'the simulator would not start: {exc}') from exc
        from rod_rotor_sim.scenario.live import fault_plan, kernels_cached
        plan = fault_plan(self.scenario)
        cold = not kernels_cached(values.get('support.model') == 'pedestal',
                                  values['bearing.model'], plan)
        if cold:
            # else a fresh install's first run sits silent for its compile (issue 18)
            self.log('scenario: compiling the simulator kernels into the cache (the first run '
                     'after an install: ~20 s; later runs load them in about a second; '
                     '`rod-rotor-sim warmup` compiles them ahead)')
        self.analyzer_values = {name: spec.default for name, spec in RP.ANALYZER_SCHEMA.items()}
        # the probe model's settings the analyzer reads (the rig starts both from one config)
        for k in ('keyphasor.mark_deg', 'probes.sensitivity_v_per_mm', 'probes.x_angle_deg',
                  'probes.y_angle_deg'):
            if k in self.analyzer_values and k in values and k in RP.ANALYZER_SCHEMA:
                self.analyzer_values[k] = values[k]
        self.monitor_values = {name: spec.default for name, spec in RP.MONITOR_SCHEMA.items()}
        # the alarm setpoints are fractions of the bearing clearance: the rotor's own
        self.monitor_values['bearing.clearance'] = float(values['bearing.clearance'])
        # the analyzer on the second core when there is one: a forked child (before the
        # writer's compression thread exists) gets each batch while this process simulates the
        # next, and encodes the results; same results, in the same order (analysis/stream.py).
        # The alarm monitor of some stations runs here on the trend points the child hands
        # back (CHILD_ALARM_STATIONS: the split that balanced the two processes)
        if self.parallel is None:
            import multiprocessing as mp
            # (not inside a daemonic worker, which may not have children: Dask's, a pool's)
            self.parallel = ((os.cpu_count() or 1) > 1 and 'fork' in mp.get_all_start_methods()
                             and not mp.current_process().daemon)
        static_q = False                # SimulatorCore computes the equilibrium itself
        if self.parallel:
            from rod_rotor_sim.analysis.stream import AnalyzerProcess
            # the step's kernels first (numba's first load sets up its registries: ~0.35 s,
            # inherited by the child), then the child computes the core's static equilibrium
            # (SciPy's optimize and the force's kernel, ~0.15 s) while this process opens the
            # file and declares the parameters; the same q as computed here
            if cold:
                self._compile_kernels(values, plan)
            SimulatorCore.warm_step(values)
            self.encoder = ResultEncoder(self.monitor_values)     # its monitor runs here
            self.analyzer = AnalyzerProcess(
                self.analyzer_values, timing=False, start='fork',
                encode=ResultEncoder(self.monitor_values, monitor=CHILD_ALARM_STATIONS),
                first=functools.partial(SimulatorCore.static_equilibrium, values))
        else:
            self.analyzer = StreamAnalyzer(self.analyzer_values, timing=False)
            self.encoder = ResultEncoder(self.monitor_values)
        self.writer = Rosbag2McapWriter(self.mcap_path, overwrite=False,
                                        compression=self.compression, chunk_interval=math.inf)
        self._register_topics(values.get('support.model') == 'pedestal')
        self._encoders: dict = {}
        from rod_rotor_sim.nodes.cdr import JointStateEncoder, WaveformEncoder
        from rod_rotor_sim.nodes.sim_core import WAVEFORM_FIELDS
        self._waveform = WaveformEncoder(WAVEFORM_FIELDS)
        self._joint_states = JointStateEncoder()
        self._next_clock = 0.0
        self._next_diag = 0.0
        self._next_label = math.inf
        self._next_analysis = ANALYZER_BATCH_S
        self._probe_batch: dict = {}
        self._wave_batch: list = []
        self._declare(SIMULATOR_NODE, self.specs, {'config_file': self.config_file, **values})
        self._declare(ANALYZER_NODE, RP.ANALYZER_SCHEMA, self.analyzer_values)
        self._declare(MONITOR_NODE, RP.MONITOR_SCHEMA, self.monitor_values)
        if self.parallel:
            try:
                static_q = self.analyzer.first_result()
            except RuntimeError:        # then here, where its error says what is wrong
                static_q = False
        self.core = SimulatorCore(values, log=self._core_log, static_q=static_q)
        self._session_status('session started')
        self._defer_sigint()
        self._advance_to(0.0)

    def _compile_kernels(self, values: dict, plan: str) -> None:
        """The first run after an install: the simulator's kernels compiled on both cores, as
        the live rig compiles them -- the film group in a ``rod-rotor-sim warmup --group film``
        process beside this process's :func:`~rod_rotor_sim.scenario.live.warm_up` (the step
        and the rest; ``rod_rotor_sim._jit`` shares the work: each kernel is compiled once,
        the other process loads it), a line per stage.  ``plan``: the fault terms'
        (:data:`~rod_rotor_sim.scenario.live.FAULT_PLANS`).
        """
        import subprocess
        from rod_rotor_sim.scenario.live import warm_up, warmup_command
        support = values.get('support.model')
        film = subprocess.Popen(warmup_command('film', self.config_file, values['bearing.model'],
                                               support, plan) + ['--quiet'],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        try:
            warm_up(self.config_file, values['bearing.model'], support, faults=plan,
                    progress=lambda text: self.log(f'scenario: compiled or loaded: {text}'))
        finally:
            # (what it still compiles would be loaded from the cache; a failed one leaves
            # its kernels to this process: its compile markers go with it)
            if film.wait() != 0:
                self.log('scenario: the film warm-up process failed (exit '
                         f'{film.returncode}); this process compiled what it needed')

    def _defer_sigint(self) -> None:
        """Ctrl-C (SIGINT) and SIGTERM from here on end the run at the next chunk boundary
        (``_advance_to``), not wherever they land: a KeyboardInterrupt in the middle of a pipe
        message to the analyzer child left the stream half-written and ``stop`` waiting for an
        answer that could never come (a CI hang), one inside a batch write would leave the
        writer inconsistent, and SIGTERM's default action lost the file's summary section.
        A chunk is ~20 ms of wall time, so the run still stops at once.  Only in the main
        thread (the only one signals reach; a Dask worker's thread keeps its defaults).
        ``stopped_by`` is then the signal's number (the engine exits 128 + it).
        """
        import signal
        import threading
        self._interrupt = False
        self._sigint_before = None
        if threading.current_thread() is not threading.main_thread():
            return

        def request_stop(signum, frame):
            self._interrupt = True
            self.stopped_by = signum
        self._sigint_before = {sig: signal.signal(sig, request_stop)
                               for sig in (signal.SIGINT, signal.SIGTERM)}

    def _restore_sigint(self) -> None:
        import signal
        if self._sigint_before is not None:
            for sig, handler in self._sigint_before.items():
                signal.signal(sig, handler)
            self._sigint_before = None

    def _register_topics(self, pedestal: bool) -> None:
        from rod_rotor_sim.nodes import analyzer_messages as AM
        from rod_rotor_sim.params.vocabulary import SIMULATOR_DATA_TOPICS
        types = {'displacement': 'geometry_msgs/msg/Vector3Stamped',
                 'swing': 'geometry_msgs/msg/Vector3Stamped',
                 'probes': 'geometry_msgs/msg/Vector3Stamped',
                 'speed': 'sensor_msgs/msg/JointState',
                 'keyphasor': 'sensor_msgs/msg/TimeReference',
                 'waveform': 'sensor_msgs/msg/PointCloud2'}
        w = self.writer
        w.add_topic('/parameter_events', 'rcl_interfaces/msg/ParameterEvent', _qos(1000))
        w.add_topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', _qos(50))
        w.add_topic('/clock', 'rosgraph_msgs/msg/Clock', _qos(10))
        for rel in SIMULATOR_DATA_TOPICS:
            w.add_topic(f'{RIG_NAMESPACE}/{rel}', types[rel.rsplit('/', 1)[-1]],
                        _qos(_DATA_DEPTH))
        from rod_rotor_sim.params.vocabulary import HOUSING_TOPICS
        for rel in HOUSING_TOPICS if pedestal else ():      # support.model = pedestal
            w.add_topic(f'{RIG_NAMESPACE}/{rel}', types['probes'], _qos(_DATA_DEPTH))
        for rel, cls in AM.output_topics():
            if not rel.startswith('/'):
                w.add_topic(f'{RIG_NAMESPACE}/{rel}', _type_name(cls), _qos(_OUTPUT_DEPTH))
        w.add_topic(LABEL_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray', _qos(10))
        from rod_rotor_sim.nodes.monitor_messages import ALARMS_TOPIC
        w.add_topic(f'{RIG_NAMESPACE}/{ALARMS_TOPIC}', 'diagnostic_msgs/msg/DiagnosticArray',
                    _qos(_OUTPUT_DEPTH))

    def _core_log(self, level: str, text: str) -> None:
        if level in ('warning', 'error'):
            self.log(f'simulator: {level}: {text}')

    # ------------------------------------------------------------------ writing
    def _write(self, items, log_ns: int | None = None) -> None:
        """Serialise and write (absolute topic, message[, log ns]) items."""
        from rclpy.serialization import serialize_message
        if not items:
            return
        topics, times, data = [], [], []
        for item in items:
            topic, msg = item[0], item[1]
            topics.append(topic)
            times.append(item[2] if len(item) > 2 else log_ns)
            data.append(serialize_message(msg))
        times = np.asarray(times, dtype=np.int64)
        self._emit(lambda _results: self.writer.write_batch(topics, times, data))

    def _emit(self, write, results: int = 0) -> None:
        """Hand one write to the file, in the order of the calls: ``write(items)`` now, or
        once the writes held before it are done and, with ``results``, once the analyzer
        child has answered that many more pushes (``items``: their (topic, CDR bytes), the
        alarm monitor's messages in place).  Why: the results of a batch are written at the
        end of the next one (their log time, the file's record order), and the simulation
        goes on meanwhile instead of waiting for the child -- up to AHEAD_BATCHES batches
        ahead, so the phases where the analysis is the slower side average out with those
        where the simulation is.  What is written, and in what order, does not change.
        """
        if not self._held and not results:
            write([])
            return
        self._held.append((results, write))
        self._release()

    def _release(self, wait: bool = False, one: bool = False) -> None:
        """Do the held writes whose results have come (all of them with ``wait``; with
        ``one``, up to the first that took results).  A failed child raises RuntimeError
        once; its writes are then done without results.
        """
        while self._held:
            n, write = self._held[0]
            if n and not self._analyzer_failed:
                if not wait and not self.analyzer.ready():
                    return
                try:
                    items = [item for _ in range(n)
                             for item in self._monitored(self.analyzer.results())]
                except RuntimeError:
                    self._analyzer_failed = True
                    raise
            else:
                items = []
            self._held.popleft()
            write(items)
            if one and n:
                return

    def _declare(self, node: str, specs, values: dict) -> None:
        """The 'new' parameter events a starting node publishes (one per declaration)."""
        from rcl_interfaces.msg import ParameterEvent
        from rclpy.parameter import Parameter

        from rod_rotor_sim.nodes.ros_params import _ros_default
        ev = ParameterEvent(node=node)
        ev.stamp.sec, ev.stamp.nanosec = 0, 0
        for name, value in values.items():
            spec = specs.get(name)
            v = _ros_default(spec, value) if spec is not None else value
            ev.new_parameters.append(Parameter(name, value=v).to_parameter_msg())
        self._write([('/parameter_events', ev)], 0)

    def _parameter_event(self, changes: dict) -> None:
        from rcl_interfaces.msg import ParameterEvent
        from rclpy.parameter import Parameter

        from rod_rotor_sim.nodes.common import to_stamp
        from rod_rotor_sim.nodes.ros_params import _ros_default
        t = self.sim_t
        ev = ParameterEvent(node=SIMULATOR_NODE, stamp=to_stamp(t))
        ev.changed_parameters = [Parameter(k, value=_ros_default(self.specs[k], v))
                                 .to_parameter_msg() for k, v in changes.items()]
        self._write([('/parameter_events', ev)], time_ns(t))

    def _session_status(self, message: str) -> None:
        from rod_rotor_sim.nodes import simulator_messages as SM
        from rod_rotor_sim.nodes.sim_core import OK, Status
        v = self.core.values
        values = {k: v[k] for k in ('bearing.model', 'integration.integrator',
                                    'integration.steps_per_rev', 'contact.kb', 'contact.kr',
                                    'publish_rate_hz')}
        values.update({'real_time_factor': 0.0, 'backend': 'offline'})
        arr = SM.diagnostic_array(self.sim_t, [Status('session', OK, message, values)],
                                  SESSION_STATUS.rsplit(':', 1)[0])
        self._write([('/diagnostics', arr)], time_ns(self.sim_t))

    def _simulator_diagnostics(self, only_contact: bool = False) -> None:
        from rod_rotor_sim.nodes import simulator_messages as SM
        from rod_rotor_sim.nodes.sim_core import OK, WARN
        from rod_rotor_sim.nodes.timing import PaceStatus
        core = self.core
        statuses = [core.contact_status(), core.validity_status()]
        if not only_contact:
            pace = PaceStatus(requested=0.0, achieved=math.nan, lag_s=0.0, behind=False,
                              slips=0, slipped_s=0.0)
            level, text = ((WARN, 'integration paused (diverged)') if core.paused_reason
                           else (OK, 'offline: simulation time only, as fast as possible'))
            statuses += [core.pacing_status(level, text, pace, math.nan),
                         core.integration_status()]
        arr = SM.diagnostic_array(core.sim_time, statuses, SIMULATOR_NODE)
        self._write([('/diagnostics', arr)], time_ns(core.sim_time))

    def _label_msg(self):
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        from rod_rotor_sim.nodes.common import to_stamp
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name=LABEL_STATUS,
                              message=self._label['label'],
                              hardware_id=f'{RIG_NAMESPACE}/scenario_engine',
                              values=[KeyValue(key=k, value=v) for k, v in self._label.items()])
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = to_stamp(self.sim_t)
        return arr

    # ------------------------------------------------------------------ stepping
    def _advance_to(self, t_target: float) -> None:
        """Integrate to ``t_target`` [s] in chunks, writing everything the rig publishes."""
        core = self.core
        while True:
            if self._interrupt:
                raise KeyboardInterrupt     # a deferred Ctrl-C (_defer_sigint): a safe point
            t_next = min(t_target, core.sim_time + self.chunk_s)
            n = core.steps_until(t_next)
            if n <= 0:
                return
            out = core.advance(n)
            if out is None:
                self._simulator_diagnostics()
                raise RuntimeError(f'the simulation diverged at t = {core.sim_time:.3f} s and '
                                   f'could not be healed: {core.paused_reason}')
            self._record(out)

    def _record(self, out) -> None:
        from rod_rotor_sim.nodes import cdr
        from rod_rotor_sim.nodes import simulator_messages as SM
        from rod_rotor_sim.nodes.sim_core import GRID_ANGLE, GRID_RPM
        ns = RIG_NAMESPACE
        core = self.core
        end_ns = time_ns(out.t_end)
        # the sample topics (fixed-size rows at the grid's times), then the speed samples and
        # what is derived from the chunk: one write_interleaved, the records in the order
        # write_batch gives their concatenation (by log time; a tie in this order)
        streams, others = [], []
        if len(out.t_grid):
            grid_ns = np.rint(out.t_grid * 1e9).astype(np.int64)
            zero = {s: p.zero_voltage for s, p in core.probes.items()}
            streams = [(f'{ns}/{rel}', rows) for rel, rows in
                       SM.grid_streams(out, self._encoders, zero_voltage=zero, arrays=True)]
            js = self._joint_states.encode          # (cdr.joint_state's bytes, templated)
            for k in out.speed_rows.tolist():
                t_k = int(grid_ns[k])
                sec, nsec = divmod(t_k, 1_000_000_000)
                others.append((f'{ns}/speed', t_k, js(
                    sec, nsec, 'shaft', ('shaft',), (float(out.grid[k, GRID_ANGLE]),),
                    (float(out.grid[k, GRID_RPM] * math.pi / 30.0),), ())))
        derived = []
        for t_key, rev in out.keyphasors:
            sec, nsec = stamp_parts(t_key)
            derived.append((f'{ns}/keyphasor',
                            cdr.time_reference(sec, nsec, 'shaft', sec, nsec, str(rev))))
        for rows in out.waveform:
            sec, nsec = stamp_parts(rows[0, 0])
            derived.append((f'{ns}/waveform', self._waveform.encode(sec, nsec, rows)))
        while self._next_clock <= out.t_end + 1e-12:
            derived.append(('/clock', cdr.clock(*stamp_parts(self._next_clock))))
            self._next_clock = round(self._next_clock + CLOCK_PERIOD_S, 9)
        # the analyzer, in batches of ANALYZER_BATCH_S (its vectorised path): probe samples
        # first (the live node drains its probe queues at every waveform block), then blocks
        if len(out.t_grid):
            for s, (vx, vy) in out.volts.items():
                v = np.column_stack((vx, vy, np.full(len(vx), core.probes[s].zero_voltage)))
                self._probe_batch.setdefault(s, []).append((out.t_grid, v))
        self._wave_batch += out.waveform
        claim = 0                       # the analyzer child's answers written with this chunk
        if out.t_end + 1e-12 >= self._next_analysis:
            self._next_analysis = out.t_end + ANALYZER_BATCH_S
            ready, claim = self._analyse()
            derived += ready
        others += [(topic, end_ns, raw) for topic, raw in derived]

        def write(results):
            rest = others + [(topic, end_ns, raw) for topic, raw in results]
            if streams:
                self.writer.write_interleaved([t for t, _ in streams], grid_ns,
                                              [rows for _, rows in streams], rest)
            elif rest:
                self.writer.write_batch([t for t, _, _ in rest], [t for _, t, _ in rest],
                                        [raw for _, _, raw in rest])
        self._emit(write, claim)
        if out.new_events:
            self._simulator_diagnostics(only_contact=True)
        if out.t_end + 1e-12 >= self._next_diag:
            self._simulator_diagnostics()
            self._next_diag += float(core.values['diagnostics_period_s'])
        if self._label is not None and out.t_end + 1e-12 >= self._next_label:
            self._write([(LABEL_TOPIC, self._label_msg())], end_ns)
            self._next_label += LABEL_PERIOD_S

    def _analyse(self, final: bool = False) -> tuple[list, int]:
        """Feed the batched probe samples and waveform blocks to the analyzer.  Returns the
        results ready now as (absolute topic, CDR bytes) -- in this process those of this
        batch; from the analyzer child, when ``final``, all that are left (the held writes
        done before) -- and how many of the child's answers are this batch's to
        write (:meth:`_emit`): that of the batch before, computed while this one was
        simulated, whose results the file has at this batch's end.
        """
        probes = {s: (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]))
                  for s, parts in self._probe_batch.items() if parts}
        blocks = [(r[:, 0], r[:, 1], r[:, 2], r[:, 3:15], r[:, 15]) for r in self._wave_batch]
        self._probe_batch, self._wave_batch = {}, []
        if not self.parallel:
            results = []
            for s, (t, v) in probes.items():
                results += self.analyzer.push_probes(s, t, v)
            if blocks:
                results += self.analyzer.push_waveforms(blocks)
            return [item for r in results for item in self.encoder(r)], 0
        if final:
            # the last batch pushed first, so that the child goes on to it at once, then the
            # held writes with their answers, then the rest in order
            if probes or blocks:
                self.analyzer.push(probes, blocks)
            self._release(wait=True)
            out = []
            while self.analyzer.outstanding:
                out += self._monitored(self.analyzer.results())
            return out, 0
        # (only while a held write awaits an answer: the newest push's is claimed below)
        while (self.analyzer.outstanding >= AHEAD_BATCHES and not self._analyzer_failed
               and any(n for n, _write in self._held)):
            self._release(wait=True, one=True)
        # pushed before the previous batch's answer is read: the child goes on at once
        claim, self._unclaimed = self._unclaimed, 0
        if probes or blocks:
            self.analyzer.push(probes, blocks)
            self._unclaimed = 1
        return [], claim

    def _monitored(self, results) -> list:
        """The child's encoded results, each trend point replaced by the alarm monitor's
        messages after it (in order: as one process running both would give them).
        """
        out = []
        point = self.encoder.monitor_point
        for items in results:
            for item in items:
                if item[0] == TREND_POINT:
                    out += point(item)
                else:
                    out.append(item)
        return out

    # ------------------------------------------------------------------ engine.Backend
    @property
    def sim_t(self) -> float:
        return self.core.sim_time

    @property
    def rpm(self) -> float:
        return float(self.core.sim.speed_rpm)

    def get(self, name: str):
        if name not in self.core.values:
            raise RuntimeError(f'{SIMULATOR_NODE} has no parameter {name!r}')
        return self.core.values[name]

    def set(self, changes: dict) -> None:
        from rod_rotor_sim.nodes import ros_params as RP
        coerced, reason = RP.validate_changes(self.specs, self.core.values, changes)
        if reason:
            raise RuntimeError(f'{SIMULATOR_NODE} rejected {changes}: {reason}')
        applied = {k: self.specs[k].validate(v) for k, v in changes.items() if k in self.specs}
        self.core.apply(applied)
        self._parameter_event(applied)

    def label(self, values: dict) -> None:
        self._label = dict(values)
        self._write([(LABEL_TOPIC, self._label_msg())], time_ns(self.sim_t))
        self._next_label = self.sim_t + LABEL_PERIOD_S

    def wait_speed(self, target_rpm: float, timeout_s: float, what: str) -> None:
        tol = max(1.0, 1e-4 * target_rpm)
        t_limit = self.sim_t + timeout_s
        while abs(self.rpm - target_rpm) > tol:
            if self.sim_t >= t_limit:
                raise RuntimeError(f'timed out after {timeout_s:.0f} s of simulation waiting '
                                   f'for {what}')
            # to where the ramp reaches the target (a step past it), not a whole chunk on
            ramp = float(self.core.values['speed_ramp_rpm_per_s'])
            need = abs(self.rpm - target_rpm) / ramp if ramp > 0 else self.chunk_s
            step = max(min(need, self.chunk_s), self.core.sim.dt or self.chunk_s)
            self._advance_to(min(self.sim_t + step, t_limit))

    def hold(self, seconds: float, what: str) -> None:
        self._advance_to(self.sim_t + seconds)

    def stop(self) -> int:
        """Finish the recording (the engine's summary reads it back)."""
        if self.core is None and self.parallel and self.analyzer is not None:
            self.analyzer.__exit__(RuntimeError, None, None)    # start failed: end the child
            self.analyzer = None
        if self.writer is None:
            self._restore_sigint()
            return 0
        try:
            if self.core is not None and self.analyzer is not None:
                try:
                    rest, _ = self._analyse(final=True)
                    if self.parallel:
                        self.analyzer.close()
                except RuntimeError as exc:         # the analyzer child failed: say so,
                    self.log(f'scenario: {exc}; its last results are not in the file')
                    self._analyzer_failed = True
                    self._release(wait=True)        # what waited for them, without them
                    rest = []                       # and finish the file all the same
                if rest:
                    self.writer.write_batch([t for t, _ in rest],
                                            np.full(len(rest), time_ns(self.sim_t), np.int64),
                                            [raw for _, raw in rest])
                self._simulator_diagnostics()
                self._session_status('session done')
        finally:
            try:
                self.writer.finish({'backend': 'offline', 'scenario': self.scenario.name})
            finally:                        # a Ctrl-C while finishing waits for the file
                self._restore_sigint()
        return 0


#: the first element of a trend point handed over to the alarm monitor (ResultEncoder with
#: ``monitor`` not covering its station): ``(TREND_POINT, station, t, names, position,
#: velocity)``
TREND_POINT = 'trend point'
#: the stations whose alarm monitoring stays in the analyzer child; the others' trend points
#: are monitored in the engine (a station's alarm states depend on its own points alone): the
#: split that balanced the demo's two processes (measured: the child with all four, the
#: compression thread beside it, was the critical path; with none, the engine was)
CHILD_ALARM_STATIONS = ('bearing_a', 'bearing_b')


class ResultEncoder:
    """Analyzer results -> [(absolute topic, CDR bytes)]: the result itself
    (:func:`encode_result`) and, for a trend, the alarm monitor's states as the monitor node
    publishes them (at every change, else a heartbeat; ``nodes/monitor.py``).  Holds the
    monitor's state.  ``monitor``: True (every station's trend points monitored here), False
    or the stations monitored here (the analyzer child's: the others are monitored in the
    parent, :meth:`monitor_point`): a trend point not monitored here follows its bytes as a
    ``TREND_POINT`` tuple instead.  Every message is written by the direct CDR encoders
    (``nodes/cdr.py``; test_cdr and test_offline_encoders check them byte for byte against
    rclpy's serializer).
    """

    def __init__(self, monitor_values: dict, monitor=True):
        from rod_rotor_sim.analysis.alarms import ALARM_SCHEMA, AlarmMonitor
        from rod_rotor_sim.nodes.cdr import JointStateEncoder
        from rod_rotor_sim.nodes.monitor_messages import ChangeGate
        self.monitored = None if monitor is True else frozenset(monitor or ())
        self.monitor = AlarmMonitor({k: v for k, v in monitor_values.items()
                                     if k in ALARM_SCHEMA})
        self.gate = ChangeGate(monitor_values['heartbeat_s'])
        self.joint_states = JointStateEncoder()
        from rod_rotor_sim.analysis.stream import Trend
        from rod_rotor_sim.nodes.monitor_messages import to_cdr
        self._trend, self._to_cdr = Trend, to_cdr     # (an import per call cost ~5 us)

    def __call__(self, result) -> list:
        out = [encode_result(result, self.joint_states)]
        if isinstance(result, self._trend):
            point = (TREND_POINT, result.station, result.t, result.names, result.position,
                     result.velocity)
            if self.monitored is not None and result.station not in self.monitored:
                out.append(point)
            else:
                out += self.monitor_point(point)
        return out

    def monitor_point(self, point) -> list:
        """The alarm monitor's messages [(absolute topic, CDR bytes)] after one trend point
        (a ``TREND_POINT`` tuple): none, or its states when they changed or are due.
        """
        _, station, t, names, position, velocity = point
        records = self.monitor.push_trend(station, t, names, position, velocity)
        out = []
        if self.gate(records):
            for topic, raw in self._to_cdr(records, MONITOR_NODE):
                out.append((topic if topic.startswith('/') else f'{RIG_NAMESPACE}/{topic}',
                            raw))
        return out


def encode_result(result, joint_states=None) -> tuple[str, bytes]:
    """(absolute topic, CDR bytes) of one analyzer result: what the live analyzer publishes
    (``nodes/analyzer_messages.to_message``; test_cdr checks byte for byte), written directly.
    ``joint_states``: a ``nodes/cdr.JointStateEncoder`` to reuse (its layouts are cached).
    """
    stream, cdr = _encoding_modules()
    ns = RIG_NAMESPACE
    if not isinstance(result, (stream.PoincarePoint, stream.MotionReport, stream.Trend,
                               stream.Spectrum, stream.OrderFit)):
        raise TypeError(f'not an analyzer result: {type(result).__name__}')
    sec, nsec = stamp_parts(result.t)
    if isinstance(result, stream.PoincarePoint):
        return f'{ns}/analysis/poincare', cdr.point_stamped(sec, nsec, result.station,
                                                            result.x, result.y)
    if isinstance(result, stream.MotionReport):
        from rod_rotor_sim.nodes.analyzer_messages import motion_report_cdr
        return '/diagnostics', motion_report_cdr(result, ANALYZER_NODE)
    js = (joint_states or cdr.JointStateEncoder()).encode
    st = result.station
    if isinstance(result, stream.Trend):
        return f'{ns}/analysis/{st}/trend', js(
            sec, nsec, st, result.names, result.position, result.velocity, result.effort)
    if isinstance(result, stream.Spectrum):
        return f'{ns}/analysis/{st}/spectrum', js(
            sec, nsec, st, (), result.freq_hz, result.orders, result.amp)
    if isinstance(result, stream.OrderFit):
        return f'{ns}/analysis/{st}/orders', js(
            sec, nsec, st, result.names, result.amp, result.phase_deg, result.order)


@functools.lru_cache(maxsize=1)
def _encoding_modules():
    """(analysis.stream, nodes.cdr), imported once (not at this module's import: it stays
    light for the engine's start-up).
    """
    from rod_rotor_sim.analysis import stream
    from rod_rotor_sim.nodes import cdr
    return stream, cdr


def _type_name(cls) -> str:
    """``pkg/msg/Type`` of a generated message class."""
    return f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}'
