"""Time to detection on the shipped scenarios, played offline: the alarm monitor's states in
the recording against the ground-truth phases (issue 22, item 2).
"""
from __future__ import annotations

import subprocess

import pytest

from conftest import console_script
from rod_rotor_sim.recording.detection import detection_table


@pytest.fixture(scope='module')
def detections(tmp_path_factory):
    base = tmp_path_factory.mktemp('detect')
    out = {}
    for name in ('lost_balance_weight', 'probe_faults', 'demo'):
        res = subprocess.run([console_script('rod-rotor-sim'), 'scenario', 'run', name,
                              '--offline', '--no-plots', '--out', str(base / name)],
                             capture_output=True, text=True, timeout=600)
        assert res.returncode == 0 and 'Traceback' not in res.stderr, res.stderr
        assert 'time to detection' in res.stdout
        out[name] = detection_table(base / name / f'{name}.mcap')
    return out


def _alarms(phase):
    return {(d.station, d.alarm) for d in phase.fired}


def test_baseline_phases_raise_nothing(detections):
    healthy = [p for table in detections.values() for p in table if p.fault == 'none']
    assert healthy
    for p in healthy:
        assert p.false_alarms == 0 and not [d for d in p.fired if d.alarm != 'not OK'], p


def test_the_lost_balance_weight_raises_a_1x_vector_alert_within_bounded_revolutions(
        detections):
    phase = next(p for p in detections['lost_balance_weight'] if p.fault == 'unbalance')
    vector = [d for d in phase.fired if d.alarm.startswith('vector')]
    assert {d.station for d in vector} >= {'disk_1', 'bearing_a'}
    assert all(0 < d.delay_revs <= 60 for d in vector), vector


def test_oil_whip_reaches_danger(detections):
    phase = next(p for p in detections['demo'] if p.fault == 'oil_whip')
    assert any(d.alarm.endswith('danger') for d in phase.fired), phase.fired


def test_a_probe_fault_gives_not_ok_and_no_danger(detections):
    probe = [p for p in detections['probe_faults'] if p.fault.startswith('probe')]
    assert probe
    assert any(d.alarm == 'not OK' for p in probe for d in p.fired)
    assert not any(d.alarm.endswith('danger') for p in probe for d in p.fired)
