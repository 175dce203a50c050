"""The shipped fault scenarios (scenarios/shaft_bow.yaml, misalignment.yaml,
breathing_joint.yaml) played offline; each fault's signature read back from the recording alone:
the analyzer's trend topics (per-revolution 1X/2X amplitudes and DC position of the probe
directions, 0-peak [m]) in the second half of each phase of the ground truth (phases.json).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

C = 195e-6                      # the paper rotor's clearance [m]
SCENARIOS = Path(__file__).resolve().parents[1] / 'scenarios'


def play(name, out):
    """Run ``scenarios/<name>.yaml`` offline into ``out``: (exit code, per-phase signature)."""
    from rod_rotor_sim.recording.logs import summarize
    from rod_rotor_sim.scenario.engine import run_scenario
    code = run_scenario(SCENARIOS / f'{name}.yaml', out, backend='offline', plots=False,
                        log=lambda *_: None)
    s = summarize(out / f'{name}.mcap')
    assert s.complete and not s.problems, s.problems
    return code, signature(out, name)


def signature(out, name):
    """Per phase of ``out/phases.json``: fault, label and, per station, the median of the trend
    topic's X/Y 1X, 2X amplitudes and DC positions [m] over the phase's second half.
    """
    from rod_rotor_sim.recording.logs import decoded_messages
    mcap = Path(out) / f'{name}.mcap'
    phases = json.loads((Path(out) / 'phases.json').read_text())['phases']
    trend = {}
    for ch, _schema, _msg, m in decoded_messages(mcap, lambda t, _ty: t.endswith('/trend')):
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        trend.setdefault(ch.topic.split('/')[-2], []).append((t, dict(zip(m.name, m.position))))
    rows = []
    for ph in phases:
        mid, end = 0.5 * (ph['start_sim_s'] + ph['end_sim_s']), ph['end_sim_s']
        row = {'fault': ph['fault'], 'label': ph['label']}
        for st, series in trend.items():
            inside = [v for t, v in series if mid <= t <= end]
            assert len(inside) >= 3, (ph['label'], st, len(inside))
            row[st] = {k: float(np.median([v[k] for v in inside]))
                       for k in ('X_1X', 'Y_1X', 'X_2X', 'Y_2X', 'X_dc', 'Y_dc')}
        rows.append(row)
    return rows


def amp(row, station, order):
    """The larger of the two probe directions' ``order`` amplitude [m]."""
    return max(row[station][f'X_{order}'], row[station][f'Y_{order}'])


def shift(a, b, station):
    """Centerline move [m] between two phases: the probes are orthogonal (+-45 deg)."""
    return math.hypot(a[station]['X_dc'] - b[station]['X_dc'],
                      a[station]['Y_dc'] - b[station]['Y_dc'])


@pytest.fixture(scope='module')
def out_dir(tmp_path_factory):
    return tmp_path_factory.mktemp('fault_scenarios')


def test_shaft_bow_scenario_slow_roll_1x_is_the_bow(out_dir):
    code, rows = play('shaft_bow', out_dir / 'bow')
    assert code in (0, 1)         # 1: the short slow-roll plateaus are not classified
    assert [r['fault'] for r in rows] == ['none', 'shaft_bow', 'shaft_bow', 'shaft_bow']
    base, b25, b50, fast = rows
    assert amp(base, 'disk_1', '1X') < 1e-6
    for r, bow in ((b25, 25e-6), (b50, 50e-6)):
        for st in ('disk_1', 'disk_2'):
            for k in ('X_1X', 'Y_1X'):      # a forward circle: both probes see the bow
                assert abs(r[st][k] - bow) < 0.05 * bow, (st, k, r[st][k], bow)
        assert amp(r, 'bearing_a', '1X') < 0.02 * bow        # the journals hardly move
    assert amp(fast, 'disk_1', '1X') > 3 * 50e-6


def test_misalignment_scenario_centerline_shift_and_2x(out_dir):
    code, rows = play('misalignment', out_dir / 'mis')
    assert code == 0
    assert [r['fault'] for r in rows] == ['none', 'misalignment', 'misalignment']
    base, m2, m4 = rows
    s2, s4 = shift(m2, base, 'bearing_a'), shift(m4, base, 'bearing_a')
    assert s4 >= 0.1 * C and s2 < s4, (s2 / C, s4 / C)      # >= 10 % of the clearance
    assert shift(m4, base, 'bearing_b') < 0.25 * s4
    for st in ('bearing_a', 'disk_1'):
        assert amp(m4, st, '2X') >= 1.5 * amp(base, st, '2X'), st


def test_breathing_joint_scenario_2x_at_the_disks(out_dir):
    code, rows = play('breathing_joint', out_dir / 'crack')
    assert code == 0
    assert [r['fault'] for r in rows] == ['none', 'breathing_joint', 'breathing_joint']
    base, c10, c20 = rows
    for st in ('disk_1', 'disk_2'):
        assert amp(c10, st, '2X') >= 1.5 * amp(base, st, '2X')
        assert amp(c20, st, '2X') >= 1.5 * amp(c10, st, '2X')   # severity
        assert amp(c10, st, '1X') >= 1.2 * amp(base, st, '1X')   # the 1X vector changes
