"""Scenarios: file validation (pure Python) and one short scenario on the live rig whose
ground-truth labels must line up with the parameter events in its recording.
"""
from __future__ import annotations

import json
import subprocess
import textwrap
from pathlib import Path

import pytest

from conftest import console_script
from rod_rotor_sim.recording import summary
from rod_rotor_sim.scenario import timeline as S
from rod_rotor_sim.recording import McapLog
from rod_rotor_sim.recording.logs import parameter_changes

SHIPPED = sorted((Path(__file__).resolve().parents[1] / 'scenarios').glob('*.yaml'))


def _write(tmp_path, text, name='s.yaml'):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


@pytest.mark.parametrize('path', SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_scenario_validates(path):
    sc = S.load_scenario(path)
    assert sc.phases and sc.duration_s > 0
    assert all(ph.label for ph in sc.phases)
    assert sc.description


def test_the_required_scenarios_are_shipped():
    faults = {ph.fault for p in SHIPPED for ph in S.load_scenario(p).phases}
    assert {'oil_whip', 'joint_loosening', 'unbalance', 'rub', 'probe_noise',
            'probe_glitch'} <= faults


@pytest.mark.parametrize('body, message', [
    ("scenario:\n  name: x\n  phases:\n    - label: a\n      set: {speed_rmp: 3.0}\n"
     "      hold_s: 1\n", "unknown parameter 'speed_rmp' (did you mean 'speed_rpm'?)"),
    ("scenario:\n  name: x\n  phases:\n    - label: a\n      set: {bearing.model: short}\n"
     "      hold_s: 1\n", 'cannot change while the rig runs'),
    ("scenario:\n  name: x\n  phases:\n    - label: a\n      set: {speed_rpm: -5.0}\n"
     "      hold_s: 1\n", 'below the minimum'),
    ("scenario:\n  name: x\n  phases:\n    - label: a\n      hold_s: -1\n", 'hold_s must be'),
    ("scenario:\n  name: x\n  phases:\n    - label: a\n      hold: 1\n",
     "unknown key 'hold' (did you mean 'hold_s'?)"),
    ("scenario:\n  name: x\n  phases:\n    - label: a\n      scale: {contact.kb: -1}\n"
     "      hold_s: 1\n", 'scale factor must be a number >= 0'),
    ("scenario:\n  name: x\n  phases: []\n", 'non-empty list'),
    ("scenario:\n  name: x\n  simulator: {real_time_factr: 2}\n  phases:\n    - label: a\n"
     "      hold_s: 1\n", "did you mean 'real_time_factor'"),
    ("just a string\n", 'expected a mapping "scenario:"'),
    ("scenario: [unclosed\n", 'not a YAML scenario file'),
    # PyYAML's several lines (the source quoted, escaped as '\\n' on one line): what and where
    ("scenario: [unclosed\n", "expected ',' or ']', but got '<stream end>' (line 2, column 1)"),
])
def test_bad_scenario_files_are_refused_with_the_reason(tmp_path, body, message):
    with pytest.raises(S.ScenarioError, match=None) as exc:
        S.load_scenario(_write(tmp_path, body))
    assert message in str(exc.value)


def test_cli_check_exits_2_with_one_line_for_a_bad_file(tmp_path):
    bad = _write(tmp_path, "scenario:\n  phases:\n    - label: a\n      set: {kb: 1}\n"
                           "      hold_s: 1\n")
    for args in (['scenario', 'check', str(bad)], ['scenario', 'check', 'no_such_scenario'],
                 ['scenario', 'run', str(bad), '--out', str(tmp_path / 'out')]):
        res = subprocess.run([console_script('rod-rotor-sim')] + args, capture_output=True,
                             text=True, timeout=60)
        assert res.returncode == 2, res.stderr
        assert 'Traceback' not in res.stderr and res.stderr.count('\n') == 1
    assert not (tmp_path / 'out').exists() or not any((tmp_path / 'out').glob('*.mcap'))


@pytest.mark.ros
def test_labels_line_up_with_the_parameter_events(ros_env, tmp_path):
    path = _write(tmp_path, """\
        scenario:
          name: short
          description: three phases, two changes
          bearing: fast
          simulator: {speed_rpm: 1500.0, real_time_factor: 2.0, publish_rate_hz: 100.0}
          phases:
            - label: baseline
              hold_s: 2
            - label: lost weight
              fault: unbalance
              set: {unbalance.disk_1.eccentricity: 1.17e-4}
              hold_s: 2
            - label: loose joint
              fault: joint_loosening
              scale: {contact.kb: 0.5}
              hold_s: 2
        """)
    out = tmp_path / 'out'
    res = subprocess.run([console_script('rod-rotor-sim'), 'scenario', 'run', str(path),
                          '--out', str(out), '--no-plots'], capture_output=True, text=True,
                         timeout=400)
    assert res.returncode in (0, 1), res.stderr       # 1: a plateau too short to classify
    assert 'Traceback' not in res.stderr, res.stderr
    mcap = out / 'short.mcap'
    log = McapLog(mcap)
    list(log.messages())
    assert log.scan.complete and not log.scan.problems
    phases = summary.phase_changes(summary.read_labels(mcap))
    assert [p.values['phase'] for p in phases] == ['1', '2', '3', 'end']
    assert [p.values['label'] for p in phases[:3]] == ['baseline', 'lost weight', 'loose joint']
    assert phases[1].values['fault'] == 'unbalance'
    changes = [c for c in parameter_changes(mcap) if c.node.endswith('rotor_simulator')]
    by_name = {c.name: c for c in changes}
    # each change is recorded after its phase's label and before the next phase's label
    for k, name in ((1, 'unbalance.disk_1.eccentricity'), (2, 'contact.kb')):
        c = by_name[name]
        assert phases[k].log_ns <= c.log_ns <= phases[k + 1].log_ns, (name, k)
        assert json.loads(phases[k].values['changes'])[name] == pytest.approx(c.value)
    # the label stamps (simulation time) advance by the holds
    t = [p.sim_s for p in phases]
    assert all(b - a >= 2.0 - 0.05 for a, b in zip(t, t[1:]))
    table = summary.phase_table(mcap)
    assert [r['label'] for r in table] == ['baseline', 'lost weight', 'loose joint']
    # the lost weight shows as a larger 1X at disk 1 (0.3 c -> 0.6 c of one of two disks)
    one = [r['stations']['disk_1']['y_1X_m'] for r in table]
    assert one[1] > 1.2 * one[0]
    saved = json.loads((out / 'phases.json').read_text())
    assert [p['label'] for p in saved['phases']] == ['baseline', 'lost weight', 'loose joint']
