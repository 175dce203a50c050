"""The scenario engine: one timeline player, two back-ends.

A scenario (:mod:`.timeline`: phases of parameter changes and holds in simulation time, each
with its ground-truth label) is played by :func:`play` on a :class:`Backend`:

* ``live`` (:class:`.live.LiveBackend`): simulator, analyzer and recorder as processes in a
  private ROS 2 domain, the changes through the simulator's parameter services, the holds
  counted on the ``speed`` topic's stamps;
* ``offline`` (:class:`.offline.OfflineBackend`): the same simulator core, probe model and
  analyzer computations stepped in simulation time in this process, no DDS, the recording
  written directly with the same topics, types, frame ids and stamps.

:func:`run_scenario` is ``rod-rotor-sim scenario run FILE --out DIR [--offline]`` (and, through
:func:`demo_scenario`, ``rod-rotor-sim demo``): validate, keep an earlier recording, play,
write ``phases.json``, and summarise from the finished file alone
(:mod:`rod_rotor_sim.recording.summary`).  Exit codes: 0 done and the file intact, 1 the run
failed or the file is damaged, 2 a bad scenario (raised as :class:`ScenarioError` before
anything starts).
"""
from __future__ import annotations

import datetime as dt
import json
import math
import sys
import time
from pathlib import Path
from typing import Callable, Protocol

from rod_rotor_sim._gc import collect_frozen_again, collector_paused
from rod_rotor_sim.scenario.timeline import Phase, Scenario, ScenarioError, load_scenario

BACKENDS = ('live', 'offline')
LABEL_PERIOD_S = 1.0           # the label is repeated this often (a late subscriber sees it)


class Backend(Protocol):
    """What :func:`play` needs of a rig (times are simulation time [s])."""

    sim_t: float                            # simulation time reached
    rpm: float | None                       # the shaft speed now [rpm]

    def get(self, name: str): ...           # a simulator parameter's value
    def set(self, changes: dict) -> None: ...   # runtime changes; RuntimeError if refused
    def label(self, values: dict) -> None: ...  # publish / record the ground truth now
    def wait_speed(self, target_rpm: float, timeout_s: float, what: str) -> None: ...
    def hold(self, seconds: float, what: str) -> None: ...


def label_values(scenario: Scenario, index, phase: Phase | None, changes: dict,
                 t_start: float) -> dict:
    """The key/values of the ground-truth status (docs/SCENARIOS.md, "Ground truth")."""
    if phase is None:
        return {'scenario': scenario.name, 'phase': 'end', 'label': 'end of scenario',
                'fault': 'none', 'changes': '{}', 'start_sim_s': f'{t_start:.6f}'}
    return {'scenario': scenario.name, 'phase': str(index), 'label': phase.label,
            'fault': phase.fault, 'changes': json.dumps(changes, sort_keys=True),
            'start_sim_s': f'{t_start:.6f}'}


def speed_wait_timeout(target: float, now: float | None, ramp: float) -> float:
    """Simulation seconds a speed change may take: 5x the ramp time, + 60 s."""
    dist = abs(target - (now if now is not None else target))
    return 5.0 * dist / max(ramp, 1.0) + 60.0 if ramp > 0 else 60.0


def play(backend: Backend, scenario: Scenario, log=print) -> list[dict]:
    """Play the phases on a started back-end; return one record per phase (label, fault,
    changes, simulation start and end).  The label of a phase is published before its
    change, so a label's stamp is never after the change it names.
    """
    t0 = backend.sim_t
    records = []
    for i, ph in enumerate(scenario.phases, 1):
        changes = dict(ph.set)
        for name, factor in ph.scale.items():
            changes[name] = float(backend.get(name)) * float(factor)
        t_start = backend.sim_t
        backend.label(label_values(scenario, i, ph, changes, t_start))
        if changes:
            backend.set(changes)
        text = ', '.join(f'{k} = {v:.6g}' if isinstance(v, float) else f'{k} = {v}'
                         for k, v in changes.items())
        log(f'scenario: sim {backend.sim_t - t0:7.1f} s  [{i}] {ph.label} ({ph.fault})'
            + (f': {text}' if text else ''))
        if ph.waits_for_speed and 'speed_rpm' in changes:
            target = float(changes['speed_rpm'])
            ramp = float(backend.get('speed_ramp_rpm_per_s'))
            backend.wait_speed(target, speed_wait_timeout(target, backend.rpm, ramp),
                               f'the speed to reach {target:g} rpm')
        if ph.hold_s > 0:
            backend.hold(ph.hold_s, f'{ph.hold_s:g} s of phase {i} ({ph.label})')
        records.append({'phase': i, 'label': ph.label, 'fault': ph.fault, 'changes': changes,
                        'start_sim_s': t_start, 'end_sim_s': backend.sim_t})
    backend.label(label_values(scenario, 'end', None, {}, backend.sim_t))
    return records


def keep_earlier_recording(mcap_path: Path, log=print) -> None:
    """Never lose or overwrite an earlier session: an existing recording is renamed
    ``<name>-<its modification time>.mcap`` (said) before the new one is written.
    """
    if not mcap_path.exists():
        return
    stamp = dt.datetime.fromtimestamp(mcap_path.stat().st_mtime).strftime('%Y%m%d_%H%M%S')
    new = mcap_path.with_name(f'{mcap_path.stem}-{stamp}.mcap')
    k = 1
    while new.exists():
        new = mcap_path.with_name(f'{mcap_path.stem}-{stamp}-{k}.mcap')
        k += 1
    mcap_path.rename(new)
    log(f'scenario: kept the earlier recording as {new}')


def make_backend(kind: str, scenario: Scenario, out: Path, mcap_path: Path, *,
                 startup_timeout: float, log) -> 'Backend':
    if kind == 'offline':
        from rod_rotor_sim.scenario.offline import OfflineBackend
        return OfflineBackend(scenario, mcap_path, log=log)
    if kind == 'live':
        from rod_rotor_sim.scenario.live import LiveBackend
        return LiveBackend(scenario, out, mcap_path, startup_timeout=startup_timeout, log=log)
    raise ScenarioError(f'backend {kind!r} is not one of {", ".join(BACKENDS)}')


def run_scenario(path_or_scenario, out, *, backend: str = 'live',
                 startup_timeout: float = 240.0, plots: bool = True,
                 log: Callable[[str], None] = print) -> int:
    """Validate, play on ``backend``, stop, and summarise from the recording alone.  Returns
    the exit code (module docstring); a bad file raises :class:`ScenarioError`.
    """
    try:
        return _run_scenario(path_or_scenario, out, backend=backend,
                             startup_timeout=startup_timeout, plots=plots, log=log)
    finally:
        collect_frozen_again()          # what the start-up and the summary froze (_gc)


def _run_scenario(path_or_scenario, out, *, backend: str, startup_timeout: float,
                  plots: bool, log: Callable[[str], None]) -> int:
    scenario = (path_or_scenario if isinstance(path_or_scenario, Scenario)
                else load_scenario(path_or_scenario))
    if backend not in BACKENDS:
        raise ScenarioError(f'backend {backend!r} is not one of {", ".join(BACKENDS)}')
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ScenarioError(f'--out {out}: exists and is not a folder')
    out.mkdir(parents=True, exist_ok=True)
    mcap_path = out / f'{scenario.name}.mcap'
    keep_earlier_recording(mcap_path, log)
    wall0 = time.monotonic()
    log(f'scenario {scenario.name}: {len(scenario.phases)} phases, '
        f'{scenario.duration_s:g} s of holds (simulation time), {backend} back-end')
    rig = make_backend(backend, scenario, out, mcap_path, startup_timeout=startup_timeout,
                       log=log)
    code, records = 0, []
    interrupted = False
    wall_up = wall0
    try:
        # the start-up's imports and kernels (~150,000 objects alive for the whole run): no
        # collections walking them now or later (rod_rotor_sim/_gc.py)
        with collector_paused():
            rig.start()
        wall_up = time.monotonic()
        log(f'scenario: rig up after {wall_up - wall0:.1f} s')
        records = play(rig, scenario, log=log)
    except (RuntimeError, OSError) as exc:
        print(f'scenario: error: {exc}', file=sys.stderr)
        code = 1
    except KeyboardInterrupt:
        interrupted = True
    finally:
        code = rig.stop() or code
    if interrupted:
        print(f'scenario: interrupted; the recording {mcap_path} is finished up to where it '
              'stopped (no summary)' if mcap_path.exists() else
              'scenario: interrupted before the recording started', file=sys.stderr)
        # 128 + the signal's number, as a shell reports it (SIGTERM: 143; Ctrl-C: 130)
        return 128 + (getattr(rig, 'stopped_by', None) or 2)
    wall_play = time.monotonic() - wall0
    if not mcap_path.exists():
        print(f'scenario: no recording at {mcap_path}', file=sys.stderr)
        return 1
    sim_s = records[-1]['end_sim_s'] - records[0]['start_sim_s'] if records else 0.0
    (out / 'phases.json').write_text(json.dumps(
        {'scenario': scenario.name, 'backend': backend, 'file': mcap_path.name,
         'exit_code_of_the_run': code, 'wall_s': round(wall_play, 3), 'sim_s': sim_s,
         'phases': records}, indent=1))
    # the play's own rate (the rig's start-up, compiles included, is reported above)
    wall_run = wall_play - (wall_up - wall0)
    log(f'scenario: played {sim_s:.1f} s of simulation in {wall_run:.1f} s wall after the rig '
        f'was up ({sim_s / wall_run if wall_run > 0 else math.inf:.1f}x real time; '
        f'{wall_play:.1f} s since the start); recording {mcap_path}')
    from rod_rotor_sim.recording import summary
    cuts = [(p.sim_s, f'[{p.values.get("phase")}] {p.values.get("label")}')
            for p in summary.phase_changes(summary.read_labels(mcap_path))
            if p.values.get('phase') != 'end']
    intact = summary.print_summary(mcap_path, out / 'plots' if plots else None,
                                   bearing=scenario.bearing, phases=cuts)
    summary.print_ground_truth(mcap_path)
    from rod_rotor_sim.recording import detection
    detection.print_detection(mcap_path)
    log(f'scenario: total wall time {time.monotonic() - wall0:.1f} s')
    return code or (0 if intact else 1)


def demo_scenario(speeds, duration: float, ramp: float, kb_factor: float, *,
                  bearing: str | None, config: str | None, sim_params: dict) -> Scenario:
    """The ``demo`` command's session as a scenario: the first speed, later speed plateaus
    (ramps at ``ramp`` rpm/s), then ``contact.kb`` scaled by ``kb_factor``; the holds share
    ``duration`` [s] in the weights 10 : 18 (each later plateau) : 14 (the stiffness change).
    """
    if not speeds or not all(math.isfinite(s) and s >= 0 for s in speeds):
        raise ScenarioError('--speeds must list at least one speed >= 0 [rpm]')
    if not (math.isfinite(duration) and duration > 0):
        raise ScenarioError('--duration must be > 0 s')
    if not (math.isfinite(kb_factor) and kb_factor >= 0):
        raise ScenarioError('--kb-factor must be >= 0')
    weights = [10.0] + [18.0] * (len(speeds) - 1) + ([14.0] if kb_factor != 1.0 else [])
    holds = [duration * w / sum(weights) for w in weights]
    phases = [{'label': f'{speeds[0]:g} rpm', 'set': {'speed_ramp_rpm_per_s': float(ramp)},
               'hold_s': holds[0]}]
    phases += [{'label': f'{s:g} rpm', 'set': {'speed_rpm': float(s)}, 'hold_s': h}
               for s, h in zip(speeds[1:], holds[1:])]
    if kb_factor != 1.0:
        phases.append({'label': f'contact.kb x{kb_factor:g}', 'fault': 'joint_loosening',
                       'scale': {'contact.kb': float(kb_factor)}, 'hold_s': holds[-1]})
    body = {'name': 'demo', 'description': "the demo command's session", 'phases': phases,
            'simulator': {'speed_rpm': float(speeds[0]), **sim_params}}
    if config:
        body['config'] = config
    if bearing:
        body['bearing'] = bearing
    from rod_rotor_sim.scenario.timeline import scenario_from_doc
    return scenario_from_doc({'scenario': body}, Path('demo'))
