"""Scenarios: a declarative timeline of faults and operating changes, played on the live rig and
recorded with its ground truth.

A scenario file (``scenarios/*.yaml``) is one mapping ``scenario:`` with

* ``name``, ``description`` -- what it shows;
* ``config`` -- the rotor params file (default ``paper_rotor.yaml``; e.g. ``rig.yaml``),
  ``bearing`` -- the film (default: the config's), ``simulator`` -- start-time settings of the
  simulator node (``-p NAME:=VALUE``: rates, real-time factor, the initial speed ...);
* ``phases`` -- the timeline, in order, each a mapping with
  ``label`` (the ground truth, required), ``fault`` (a short class name: ``none``,
  ``unbalance``, ``joint_loosening``, ``rub``, ``probe_noise`` ...; default ``none``),
  ``set`` (runtime parameters to set, absolute values in SI units as in docs/NODES.md),
  ``scale`` (runtime parameters multiplied by a factor of their current value),
  ``wait_speed`` (wait until the speed reached ``speed_rpm`` before the hold starts; default
  true when the phase sets ``speed_rpm``), and ``hold_s`` (simulation seconds to stay).

Every name and value is checked against the simulator's parameter schema before anything
starts (unknown name -> the closest known one; start-only parameter in ``set``; out of range).

While it plays, the runner publishes the ground truth on ``/rotor/scenario/label``
(``diagnostic_msgs/DiagnosticArray`` stamped with simulation time, one status named
``rotor/scenario`` whose message is the phase label and whose values give ``phase``,
``fault``, ``scenario``, the changes and the phase start) at every phase change and once per
second, so the MCAP holds the labels next to the ``/parameter_events`` of the changes.
"""
from __future__ import annotations

import difflib
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from rod_rotor_sim.launch.rig import NAMESPACE, WBAR1_RPM, Rig
from rod_rotor_sim.params import ConfigError

LABEL_TOPIC = f'{NAMESPACE}/scenario/label'
LABEL_STATUS = 'rotor/scenario'
PHASE_KEYS = {'label', 'fault', 'set', 'scale', 'wait_speed', 'hold_s'}
TOP_KEYS = {'name', 'description', 'config', 'bearing', 'simulator', 'phases'}


class ScenarioError(ConfigError):
    """A scenario file that cannot be played: the message names the file, phase and key."""


@dataclass
class Phase:
    """One step of the timeline (see the module docstring)."""

    label: str
    fault: str = 'none'
    set: dict[str, Any] = field(default_factory=dict)
    scale: dict[str, float] = field(default_factory=dict)
    wait_speed: bool | None = None
    hold_s: float = 0.0

    @property
    def waits_for_speed(self) -> bool:
        return ('speed_rpm' in self.set) if self.wait_speed is None else bool(self.wait_speed)


@dataclass
class Scenario:
    name: str
    description: str
    phases: list[Phase]
    config: str | None = None
    bearing: str | None = None
    simulator: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None

    @property
    def duration_s(self) -> float:
        """Sum of the holds [s simulation time] (ramps come on top)."""
        return sum(p.hold_s for p in self.phases)


def _closest(name: str, known) -> str:
    best = difflib.get_close_matches(name, list(known), n=1, cutoff=0.5)
    return f" (did you mean '{best[0]}'?)" if best else ''


def _specs():
    from rod_rotor_sim.nodes.ros_params import simulator_specs   # pure Python, no rclpy
    return simulator_specs()


def scenario_dirs() -> list[Path]:
    """Where shipped scenarios live: the source tree, then the installed share dir."""
    return [Path(__file__).resolve().parents[2] / 'scenarios',
            Path(sys.prefix) / 'share' / 'rod_rotor_sim' / 'scenarios']


def find_scenario(name) -> Path:
    """A scenario file by path, or a shipped one by name (``joint_loosening`` or
    ``scenarios/joint_loosening.yaml``).
    """
    p = Path(name).expanduser()
    if p.is_file():
        return p
    stem = p.name if p.suffix in ('.yaml', '.yml') else p.name + '.yaml'
    for d in scenario_dirs():
        if (d / stem).is_file():
            return d / stem
    shipped = sorted({f.stem for d in scenario_dirs() if d.is_dir() for f in d.glob('*.yaml')})
    raise ScenarioError(f'scenario {str(name)!r} not found{_closest(p.stem, shipped)}; shipped: '
                        + ', '.join(shipped))


def load_scenario(path) -> Scenario:
    """Read and validate a scenario file; raises :class:`ScenarioError` with the reason."""
    path = find_scenario(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ScenarioError(f'{path}: cannot read ({exc.strerror or exc})') from exc
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise ScenarioError(f'{path}: not a YAML scenario file: {exc}') from exc
    if not isinstance(doc, dict) or not isinstance(doc.get('scenario'), dict):
        raise ScenarioError(f'{path}: expected a mapping "scenario:" with name and phases')
    body = doc['scenario']
    unknown = set(body) - TOP_KEYS
    if unknown:
        k = sorted(unknown)[0]
        raise ScenarioError(f'{path}: unknown key {k!r}{_closest(k, TOP_KEYS)}')
    specs = _specs()
    sim = body.get('simulator') or {}
    if not isinstance(sim, dict):
        raise ScenarioError(f'{path}: simulator: expected a mapping NAME: VALUE')
    for name, value in sim.items():
        if name not in specs:
            raise ScenarioError(f'{path}: simulator: unknown parameter {name!r}'
                                f'{_closest(name, specs)}')
        try:
            specs[name].validate(value)
        except ConfigError as exc:
            raise ScenarioError(f'{path}: simulator: {exc}') from exc
    raw_phases = body.get('phases')
    if not isinstance(raw_phases, list) or not raw_phases:
        raise ScenarioError(f'{path}: phases: expected a non-empty list')
    phases = []
    for i, raw in enumerate(raw_phases, 1):
        where = f'{path}: phase {i}'
        if not isinstance(raw, dict) or 'label' not in raw:
            raise ScenarioError(f'{where}: expected a mapping with a label')
        unknown = set(raw) - PHASE_KEYS
        if unknown:
            k = sorted(unknown)[0]
            raise ScenarioError(f'{where}: unknown key {k!r}{_closest(k, PHASE_KEYS)}')
        ph = Phase(label=str(raw['label']), fault=str(raw.get('fault', 'none')),
                   set=dict(raw.get('set') or {}), scale=dict(raw.get('scale') or {}),
                   wait_speed=raw.get('wait_speed'))
        try:
            ph.hold_s = float(raw.get('hold_s', 0.0))
        except (TypeError, ValueError) as exc:
            raise ScenarioError(f'{where}: hold_s must be a number of seconds') from exc
        if not math.isfinite(ph.hold_s) or ph.hold_s < 0.0:
            raise ScenarioError(f'{where}: hold_s must be >= 0 s, got {ph.hold_s}')
        for kind, mapping in (('set', ph.set), ('scale', ph.scale)):
            for name, value in mapping.items():
                if name not in specs:
                    raise ScenarioError(f'{where}: {kind}: unknown parameter {name!r}'
                                        f'{_closest(name, specs)}')
                if not specs[name].runtime:
                    raise ScenarioError(f'{where}: {kind}: {name} cannot change while the rig '
                                        'runs (set it under simulator: or in the config)')
                try:
                    if kind == 'set':
                        mapping[name] = specs[name].validate(value)
                    elif (isinstance(value, bool) or not isinstance(value, (int, float))
                          or not math.isfinite(value) or value < 0):
                        raise ConfigError(f'{name}: scale factor must be a number >= 0, '
                                          f'got {value!r}')
                except ConfigError as exc:
                    raise ScenarioError(f'{where}: {kind}: {exc}') from exc
        phases.append(ph)
    if sum(p.hold_s for p in phases) <= 0.0:
        raise ScenarioError(f'{path}: the phases hold for 0 s in total')
    return Scenario(name=str(body.get('name') or path.stem),
                    description=str(body.get('description') or '').strip(), phases=phases,
                    config=body.get('config'), bearing=body.get('bearing'), simulator=sim,
                    path=path)


# --------------------------------------------------------------------------------------------
# playing it

def _ros_value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return str(value)


class LabelPublisher:
    """The ground-truth topic: the current phase, at every change and once per wall second."""

    def __init__(self, session, scenario: Scenario):
        from diagnostic_msgs.msg import DiagnosticArray
        self.session = session
        self.scenario = scenario
        self.pub = session.node.create_publisher(DiagnosticArray, LABEL_TOPIC, 10)
        self.current: dict[str, str] | None = None
        self.timer = session.node.create_timer(1.0, self.publish)

    def set_phase(self, index: int, phase: Phase, changes: dict, t_start: float):
        self.current = {'scenario': self.scenario.name, 'phase': str(index),
                        'label': phase.label, 'fault': phase.fault,
                        'changes': json.dumps(changes, sort_keys=True),
                        'start_sim_s': f'{t_start:.6f}'}
        self.publish()

    def finish(self, t_end: float):
        if self.current is not None:
            self.current = dict(self.current, label='end of scenario', fault='none',
                                phase='end', changes='{}', start_sim_s=f'{t_end:.6f}')
            self.publish()

    def publish(self):
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        if self.current is None:
            return
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name=LABEL_STATUS,
                              message=self.current['label'],
                              hardware_id=self.session.node.get_fully_qualified_name(),
                              values=[KeyValue(key=k, value=v) for k, v in self.current.items()])
        arr = DiagnosticArray(status=[st])
        t = self.session.sim_t or 0.0
        arr.header.stamp.sec = int(t)
        arr.header.stamp.nanosec = int(round((t % 1.0) * 1e9)) % 1_000_000_000
        self.pub.publish(arr)


def play(session, scenario: Scenario, log=print) -> list[dict]:
    """Play the phases on a running rig; return one record per phase (label, fault, changes,
    sim start/end).
    """
    labels = LabelPublisher(session, scenario)
    # matched, not only subscribed: a label sent before the recorder's reader is matched with
    # this writer is not in the file (launch/rig.Session.recording)
    session.wait(lambda: session.recording([LABEL_TOPIC]), 30.0,
                 'the recorder to record the label topic')
    t0 = session.sim_t
    records = []
    for i, ph in enumerate(scenario.phases, 1):
        changes = dict(ph.set)
        for name, factor in ph.scale.items():
            changes[name] = float(session.get(name)) * float(factor)
        # labels first, then the change: the label's stamp is never after the change it names
        labels.set_phase(i, ph, changes, session.sim_t)
        t_start = session.sim_t
        if changes:
            session.set(**{k.replace('.', '__'): v for k, v in changes.items()})
        text = ', '.join(f'{k} = {v:.6g}' if isinstance(v, float) else f'{k} = {v}'
                         for k, v in changes.items())
        log(f'scenario: sim {session.sim_t - t0:7.1f} s  [{i}] {ph.label} ({ph.fault})'
            + (f': {text}' if text else ''))
        if ph.waits_for_speed and 'speed_rpm' in changes:
            target = float(changes['speed_rpm'])
            ramp = float(session.get('speed_ramp_rpm_per_s'))
            tol = max(1.0, 1e-4 * target)
            dist = abs(target - (session.rpm if session.rpm is not None else target))
            session.wait(lambda: session.rpm is not None and abs(session.rpm - target) <= tol,
                         5.0 * dist / max(ramp, 1.0) + 60.0 if ramp > 0 else 60.0,
                         f'the speed to reach {target:g} rpm')
        if ph.hold_s > 0:
            session.hold(ph.hold_s, f'{ph.hold_s:g} s of phase {i} ({ph.label})')
        records.append({'phase': i, 'label': ph.label, 'fault': ph.fault, 'changes': changes,
                        'start_sim_s': t_start, 'end_sim_s': session.sim_t})
    labels.finish(session.sim_t)
    session.spin_for(0.3)
    return records


def run_scenario(path, out, *, startup_timeout: float = 240.0, plots: bool = True,
                 log=print) -> int:
    """``rod-rotor-sim scenario run FILE --out DIR``: validate, start the rig, play, stop, and
    summarise from the recording alone.  0 on success, 1 on a failed run, 2 on a bad file.
    """
    scenario = load_scenario(path)          # raises ScenarioError before anything starts
    from rod_rotor_sim.launch.rig import _config_path
    _config_path(scenario.config)           # a missing config, too
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    mcap_path = out / f'{scenario.name}.mcap'
    if mcap_path.exists():
        raise ScenarioError(f'{mcap_path} exists: choose another --out (recordings are never '
                            'overwritten)')
    wall0 = time.monotonic()
    sim_params = [f'{k}:={_ros_value(v)}' for k, v in scenario.simulator.items()]
    rig = Rig(out, mcap_path, config=scenario.config, bearing=scenario.bearing,
              sim_params=sim_params, startup_timeout=startup_timeout, tag='scenario')
    log(f'scenario {scenario.name}: {len(scenario.phases)} phases, '
        f'{scenario.duration_s:g} s of holds (simulation time); starting the rig, logs in '
        f'{out / "logs"}')

    def body(session):
        log(f'scenario: rig up after {time.monotonic() - wall0:.0f} s')
        return play(session, scenario, log=log)

    code, records = rig.run(body)
    if not mcap_path.exists():
        return 1
    records = records or []
    (out / 'phases.json').write_text(json.dumps({'scenario': scenario.name,
                                                 'phases': records}, indent=1))
    from rod_rotor_sim.launch.demo import print_summary
    cuts = [(p.sim_s, f'[{p.values.get("phase")}] {p.values.get("label")}')
            for p in phase_changes(read_labels(mcap_path)) if p.values.get('phase') != 'end']
    print_summary(mcap_path, out / 'plots' if plots else None, bearing=scenario.bearing,
                  phases=cuts)
    print_ground_truth(mcap_path)
    from rod_rotor_sim.recording import McapLog
    log_ = McapLog(mcap_path)
    for _ in log_.messages(partial=True):
        pass
    ok = log_.scan.complete and not log_.scan.problems
    log(f'scenario: total wall time {time.monotonic() - wall0:.0f} s')
    return code or (0 if ok else 1)


# --------------------------------------------------------------------------------------------
# ground truth read back from the recording

@dataclass
class LabelRecord:
    log_ns: int
    sim_s: float
    values: dict


def read_labels(path) -> list[LabelRecord]:
    """Every ground-truth label message of a recording, in log order (repeats included)."""
    from rod_rotor_sim.recording.inspect import decoded_messages
    out = []
    for _ch, _schema, msg, m in decoded_messages(path, lambda t, ty: t == LABEL_TOPIC):
        for st in m.status:
            if st.name == LABEL_STATUS:
                out.append(LabelRecord(msg.log_time,
                                       m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
                                       {kv.key: kv.value for kv in st.values}))
    return out


def phase_changes(labels: list[LabelRecord]) -> list[LabelRecord]:
    """The first message of each phase (the heartbeat repeats dropped)."""
    out = []
    for rec in labels:
        if not out or rec.values.get('phase') != out[-1].values.get('phase'):
            out.append(rec)
    return out


def _phase_windows(phases: list[LabelRecord], t_last: float):
    """(label record, settled start, end) per phase: the second half of each phase."""
    out = []
    for a, b in zip(phases, phases[1:] + [None]):
        if a.values.get('phase') == 'end':
            continue
        t1 = b.sim_s if b is not None else t_last
        out.append((a, a.sim_s + 0.5 * (t1 - a.sim_s), t1))
    return out


def phase_table(path) -> list[dict]:
    """Per phase of the recording's ground truth, from the file alone: the settled 1X vectors
    (y probe direction, amplitude 0-peak [m] and phase lag [deg]) and 0.5X amplitude per station
    from the analyzer's ``orders``, and the probe voltages' mean (gap) and peak-to-peak
    (direct) per bearing -- the numbers a CM engineer compares between phases.
    """
    import numpy as np

    from rod_rotor_sim.recording.inspect import decoded_messages
    labels = phase_changes(read_labels(path))
    orders: dict[str, list] = {}
    probes: dict[str, list] = {}
    t_last = 0.0

    def wanted(topic, _ty):
        return topic.endswith('/orders') or topic.endswith('/probes')

    for ch, _schema, _msg, m in decoded_messages(path, wanted):
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        t_last = max(t_last, t)
        station = ch.topic.split('/')[-2]
        if ch.topic.endswith('/orders'):
            orders.setdefault(station, []).append((t, dict(zip(m.name, zip(m.position,
                                                                           m.velocity)))))
        else:
            probes.setdefault(station, []).append((t, m.vector.x, m.vector.y))
    rows = []
    for lab, t0, t1 in _phase_windows(labels, t_last):
        row = {'phase': lab.values.get('phase'), 'label': lab.values.get('label'),
               'fault': lab.values.get('fault'), 'start_sim_s': lab.sim_s, 'settled_from_s': t0,
               'end_sim_s': t1, 'stations': {}, 'probes': {}}
        for station, series in orders.items():
            inside = [v for t, v in series if t0 <= t <= t1]
            if inside:
                v = inside[-1]
                a1, ph1 = v.get('y_1X', (float('nan'), float('nan')))
                row['stations'][station] = {
                    'y_1X_m': a1, 'y_1X_phase_deg': ph1,
                    'half_X_m': float(np.hypot(v.get('x_0.5X', (0.0,))[0],
                                               v.get('y_0.5X', (0.0,))[0]))}
        for station, series in probes.items():
            vx = np.array([x for t, x, _ in series if t0 <= t <= t1])
            if len(vx):
                row['probes'][station] = {'x_gap_v': float(vx.mean()),
                                          'x_direct_pp_v': float(np.ptp(vx))}
        rows.append(row)
    return rows


def print_ground_truth(path) -> None:
    """The ground-truth phases and, per phase, what the recording shows (settled second half):
    1X amplitude/phase and 0.5X at each station, probe gap voltage and direct pk-pk.
    """
    phases = phase_changes(read_labels(path))
    print(f'ground truth ({LABEL_TOPIC}, {len(phases)} phase changes):')
    for a, b in zip(phases, phases[1:] + [None]):
        end = f'{b.sim_s:7.1f}' if b is not None else '    end'
        v = a.values
        rpm = json.loads(v.get('changes', '{}')).get('speed_rpm')
        speed = f', speed_rpm -> {rpm:g} (wbar {rpm / WBAR1_RPM:.2f})' if rpm else ''
        print(f'  sim {a.sim_s:7.1f} ..{end} s  [{v.get("phase")}] {v.get("label")} '
              f'(fault: {v.get("fault")}){speed}')
    rows = phase_table(path)
    if not rows:
        return
    print('what the recording shows per phase (second half; 1X of the y direction: 0-peak um '
          '/ phase lag deg; change vs the previous phase):')
    prev = None
    for r in rows:
        print(f'  [{r["phase"]}] {r["label"]}')
        cells = []
        for st in sorted(r['stations']):
            s = r['stations'][st]
            txt = f'{st} 1X {s["y_1X_m"] * 1e6:.1f} um/{s["y_1X_phase_deg"]:.0f} deg'
            p = prev['stations'].get(st) if prev else None
            if p and p['y_1X_m'] > 0:
                dphi = (s['y_1X_phase_deg'] - p['y_1X_phase_deg'] + 180.0) % 360.0 - 180.0
                txt += f' ({100 * (s["y_1X_m"] / p["y_1X_m"] - 1):+.0f} %, {dphi:+.0f} deg)'
            txt += f', 0.5X {s["half_X_m"] * 1e6:.1f} um'
            cells.append(txt)
        for c in cells:
            print(f'      {c}')
        for st in sorted(r['probes']):
            pr = r['probes'][st]
            print(f'      {st} probe X: gap {pr["x_gap_v"]:.3f} V, direct '
                  f'{pr["x_direct_pp_v"]:.3f} V pk-pk')
        prev = r
