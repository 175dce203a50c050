"""The data sets' fault class ``looseness`` (rod_rotor_sim/scenario/dataset.py, docs/DATASETS.md).

A spec whose rig has no pedestals with a hold-down is refused (one line, exit 2); on the
shipped ``cm_faults`` rig (both bearings on pedestals, bolted down by a tight hold-down) a tiny
set: a looseness case opens the free play at its fault phase and nowhere else, its revolutions
are labelled by phase, and the probes at bearing B show the loose pedestal's sub-harmonic
(0.5X, MODEL.md 14.2; Muszynska & Goldman 1995) in the loose revolutions and not in the healthy
ones.  The misalignment class's offsets count from the rig's aligned driver.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from rod_rotor_sim.scenario import dataset as D
from rod_rotor_sim.scenario.timeline import Scenario, ScenarioError


def _rig() -> dict:
    """The shipped cm_faults rig (its ``simulator:``, read as written)."""
    return dict(yaml.safe_load(D.find_spec('cm_faults').read_text())['dataset']['simulator'])


def _spec(tmp_path, simulator, **changes):
    doc = {'dataset': {
        'name': 'tiny_loose', 'seed': 3, 'config': 'paper_rotor.yaml', 'bearing': 'fast',
        'simulator': simulator, 'duration_s': 3.0, 'warmup_s': 1.0, 'samples_per_rev': 32,
        'baseline_fraction': [0.3, 0.35], 'from_start_fraction': 0.0,
        'conditions': {'steady': {'weight': 1, 'speed_rpm': [2950, 3100]}},
        'classes': {'none': {'cases': 1}, 'looseness': {'cases': 2, 'severity': [60, 100]}},
        'split': {'test_fraction': 0.0, 'unseen_fraction': 0.0}, **changes}}
    path = tmp_path / 'tiny_loose.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


def test_looseness_needs_pedestals_with_a_hold_down(tmp_path, capsys):
    from rod_rotor_sim.cli import main
    rigid = {k: v for k, v in _rig().items() if not k.startswith('support.')}
    with pytest.raises(ScenarioError, match='looseness needs bearing pedestals with a hold-down'):
        D.load_spec(_spec(tmp_path, rigid))
    no_hold_down = {**_rig(), 'support.looseness_stiffness': 0.0}
    assert main(['dataset', str(_spec(tmp_path, no_hold_down)), '--out',
                 str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'support.looseness_stiffness > 0' in err[0]
    assert not (tmp_path / 'o').exists()


def test_misalignment_offsets_count_from_the_aligned_driver():
    values = D.base_values(Scenario(name='base', description='', phases=[],
                                    config='paper_rotor.yaml', bearing='fast',
                                    simulator=_rig()))
    assert values['misalignment.offset_y'] == pytest.approx(2.7354e-4)
    case = {'fault': 'misalignment', 'severity': 100.0, 'angle_deg': 90.0}
    ch = D._fault_changes(case, values)
    assert ch['misalignment.offset_x'] == pytest.approx(0.0, abs=1e-18)
    assert ch['misalignment.offset_y'] == pytest.approx(2.7354e-4 + 1e-4)


def test_looseness_cases_show_the_subharmonic_of_the_loose_pedestal(tmp_path):
    from rod_rotor_sim.scenario.dataset_eval import _windows, feature_names
    spec = D.load_spec(_spec(tmp_path, _rig()))
    out = tmp_path / 'out'
    summary = D.build(spec, out, workers=1, log=lambda m: None, tty=False)
    assert summary['complete'] and not summary['failed']
    names = feature_names()
    half_x = names.index('bearing_b_probe_y_0.5x_amp')
    rows = pq.read_table(out / 'manifest.parquet').to_pylist()
    assert sorted(r['fault'] for r in rows) == ['looseness', 'looseness', 'none']
    for row in rows:
        meta = json.loads((out / row['file']).with_suffix('.json').read_text())
        phases = meta['scenario']['scenario']['phases']
        table = pq.read_table(out / row['file'])
        labels = table.column('fault').to_pylist()
        X, y, _ = _windows(table, 0.3, 0)
        y = np.array(y)
        if row['fault'] == 'none':
            assert set(labels) == {'none'} and len(phases) == 1
            assert np.median(X[:, half_x]) < 0.05
            continue
        # healthy baseline (the tight hold-down), then the free play opened: gap = severity
        assert [p['fault'] for p in phases] == ['none', 'looseness']
        assert phases[0]['set'] == {} and phases[1]['set'] == {
            'support.looseness_gap': pytest.approx(row['severity'] * 1e-6)}
        k = labels.index('looseness')
        assert set(labels[:k]) == {'none'} and set(labels[k:]) == {'looseness'}
        healthy = X[y == 'none', half_x]
        loose = X[y == 'looseness', half_x]
        loose = loose[len(loose) // 2:]            # once the sub-harmonic has built up
        assert np.median(loose) > 3.0                                   # um, 0-peak
        assert np.median(loose) > 100.0 * max(np.median(healthy), 1e-3)
        assert math.isfinite(float(np.max(X)))
