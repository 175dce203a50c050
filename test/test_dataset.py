"""Labelled fault data sets (``rod-rotor-sim dataset``, rod_rotor_sim/scenario/dataset.py).

A tiny spec (a few cases of ~1.5 s simulated) for resume after a kill, determinism on 1 and 2
Dask workers, the arrays with and without ``--mcap``, split disjointness, labels per revolution
against the scenario timeline, and files read by pandas with this package unimportable; the
order features against a synthetic signal of known orders; the shipped smoke spec end to end.
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from rod_rotor_sim.scenario import dataset as D
from rod_rotor_sim.scenario.timeline import ScenarioError

REPO = Path(__file__).resolve().parents[1]

TINY = {'dataset': {
    'name': 'tiny', 'seed': 7, 'config': 'paper_rotor.yaml', 'bearing': 'fast',
    'simulator': {'unbalance.disk_2.phase_deg': 180.0, 'shaft.damping_beta': 6e-5},
    'duration_s': 1.5, 'warmup_s': 0.3, 'samples_per_rev': 32,
    'baseline_fraction': [0.4, 0.5], 'from_start_fraction': 0.0,
    'conditions': {'steady': {'weight': 1, 'speed_rpm': [1800, 2600]},
                   'runup': {'weight': 1, 'speed_rpm': [1800, 2600],
                             'ramp_rpm_per_s': [300, 400]}},
    'probes': {'noise_v': [0.0, 0.002]},
    'classes': {'none': {'cases': 2}, 'unbalance': {'cases': 2},
                'probe_noise': {'cases': 2}, 'oil_whip': {'cases': 2}},
    'split': {'test_fraction': 0.5, 'unseen_fraction': 0.34,
              'unseen_speed_rpm': [2400, 2600]}}}


def _tiny(tmp_path, **changes) -> Path:
    doc = json.loads(json.dumps(TINY))
    doc['dataset'].update(changes)
    path = tmp_path / 'tiny.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture(scope='module')
def reference(tmp_path_factory):
    """The tiny data set built uninterrupted in this process (the reference of the others)."""
    tmp = tmp_path_factory.mktemp('ds_ref')
    spec = D.load_spec(_tiny(tmp))
    summary = D.build(spec, tmp / 'out', workers=1, log=lambda m: None, tty=False)
    assert summary['complete'] and not summary['failed']
    return spec, tmp / 'out'


def _checksums(out: Path) -> dict:
    return {r['case_id']: r['sha256'] for r in pq.read_table(out / 'manifest.parquet')
            .to_pylist()}


def test_spec_errors_name_the_closest_key_and_exit_2(tmp_path, capsys):
    from rod_rotor_sim.cli import main
    doc = json.loads(json.dumps(TINY))
    doc['dataset']['clases'] = doc['dataset'].pop('classes')
    bad = tmp_path / 'bad.yaml'
    bad.write_text(yaml.safe_dump(doc))
    assert main(['dataset', str(bad), '--out', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did you mean 'classes'" in err[0]
    assert not (tmp_path / 'o').exists()                   # nothing ran
    for change, text in (({'classes': {'unbalnce': {'cases': 1}}}, "did you mean 'unbalance'"),
                         ({'simulator': {'speed_rmp': 3.0}}, "did you mean 'speed_rpm'"),
                         ({'classes': {'none': {'cases': 1, 'severity': [0, 1]}}},
                          'no severity'),
                         ({'duration_s': -1}, 'outside'),
                         ({'conditions': {'steady': {'speed_rpm': [3000, 1000]}}}, 'low')):
        with pytest.raises(ScenarioError, match=text):
            D.load_spec(_tiny(tmp_path, **change))


def test_split_rules_hold_on_the_shipped_large_spec():
    """Splits by case; no train/test case draws a held-out speed or severity; unseen ones do."""
    spec = D.load_spec('cm_faults')
    cases = D.sample_cases(spec)
    assert len(cases) >= 1000 and {c['fault'] for c in cases} == set(D.FAULTS)
    assert len({c['case_id'] for c in cases}) == len(cases)
    lo_band, hi_band = spec.split['unseen_speed_rpm']
    top = spec.split['unseen_severity_top']
    n_unseen = 0
    for c in cases:
        rng = spec.classes[c['fault']].get('severity')
        cut = rng[1] - top * (rng[1] - rng[0]) if rng else math.inf
        speeds = sorted((c['speed_start_rpm'], c['speed_end_rpm']))
        in_band = speeds[1] >= lo_band and speeds[0] <= hi_band
        if c['split'] == 'unseen':
            n_unseen += 1
            assert (c['unseen_by'] == 'speed' and lo_band <= speeds[1] <= hi_band) or \
                   (c['unseen_by'] == 'severity' and c['severity'] >= cut)
        else:
            assert not (in_band and not D.FAULTS[c['fault']].speed_from_severity)
            assert c['severity'] <= cut + 1e-9
    assert 0.1 * len(cases) < n_unseen < 0.3 * len(cases)
    assert D.sample_cases(spec) == cases                   # from the seed alone


def test_labels_per_revolution_follow_the_scenario_timeline(reference):
    spec, out = reference
    man = pq.read_table(out / 'manifest.parquet').to_pylist()
    assert len(man) == spec.n_cases
    two_phase = 0
    for row in man:
        meta = json.loads((out / row['file']).with_suffix('.json').read_text())
        phases = meta['scenario']['scenario']['phases']
        table = pq.read_table(out / row['file'])
        assert table.num_rows > 0
        t = table.column('t_s').to_numpy()
        period = table.column('period_s').to_numpy()
        ph = table.column('phase').to_numpy()
        fault = table.column('fault').to_pylist()
        sev = table.column('severity').to_numpy()
        trans = table.column('transition').to_numpy(zero_copy_only=False)
        rev = table.column('rev').to_numpy()
        assert np.all(np.diff(rev) == 1) and np.allclose(t[1:], t[:-1] + period[:-1])
        assert set(table.column('split').to_pylist()) == {row['split']}
        rec = meta['phases']
        assert t[0] >= rec[0]['start_sim_s'] - 1e-9        # no warm-up revolution written
        assert t[-1] + period[-1] <= rec[-1]['end_sim_s'] + 1e-9
        # the first revolution starts within one revolution of the first phase
        assert t[0] - rec[0]['start_sim_s'] <= period[0] + 1e-9
        for i in range(len(t)):
            k = ph[i] - 1
            assert rec[k]['start_sim_s'] - 1e-9 <= t[i] < rec[k]['end_sim_s'] + 1e-9
            assert fault[i] == phases[k]['fault'] == rec[k]['fault']
            assert sev[i] == pytest.approx(row['severity'] if fault[i] != 'none' else 0.0)
            assert trans[i] == (t[i] + period[i] > rec[k]['end_sim_s'] + 1e-9
                                and k + 1 < len(rec))
        if len(rec) == 2:
            two_phase += 1
            assert {fault[0], fault[-1]} == {'none', row['fault']}
            assert trans.sum() == 1
            # the change is at the baseline's end: 'baseline_s' after the first phase began
            assert rec[1]['start_sim_s'] - rec[0]['start_sim_s'] == pytest.approx(
                row['baseline_s'], abs=0.05)
        speed = table.column('speed_rpm').to_numpy()
        if row['condition'] == 'steady':
            assert np.allclose(speed, row['speed_start_rpm'], rtol=2e-3)
        assert np.allclose(speed, 60.0 / period, rtol=1e-5)
    assert two_phase >= 2


def test_determinism_one_vs_two_dask_workers(reference, tmp_path):
    """The command on a LocalCluster of 2 workers writes the in-process run's bytes.

    In a process of its own: the local workers are forked, and a fork of a pytest worker that
    has run rclpy (DDS threads) can deadlock (test_lint.py).
    """
    spec, out = reference
    res = subprocess.run([sys.executable, '-m', 'rod_rotor_sim.cli', 'dataset', str(spec.path),
                          '--out', str(tmp_path / 'two'), '--workers', '2'],
                         capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert '2 local Dask workers' in res.stdout
    # no terminal: one plain progress line per case here (8 cases, a line per 1/20th)
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith('dataset: ')]
    assert lines[-1].startswith(f'dataset: {spec.n_cases}/{spec.n_cases} cases') and \
        len(lines) == spec.n_cases
    assert _checksums(tmp_path / 'two') == _checksums(out)
    a = pq.read_table(out / 'cases' / 'case_000003.parquet')
    b = pq.read_table(tmp_path / 'two' / 'cases' / 'case_000003.parquet')
    assert a.equals(b)


def test_resume_after_a_kill_gives_the_uninterrupted_data_set(reference, tmp_path):
    spec, ref_out = reference
    out = tmp_path / 'out'
    env = {**os.environ, 'PYTHONUNBUFFERED': '1'}
    proc = subprocess.Popen([sys.executable, '-m', 'rod_rotor_sim.cli', 'dataset',
                             str(spec.path), '--out', str(out), '--workers', '1',
                             '--report-every', '1'], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, env=env, cwd=tmp_path)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list((out / 'cases').glob('case_*.json'))) >= 2:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    proc.stdout.close()
    done = sorted((out / 'cases').glob('case_*.json'))
    assert 2 <= len(done) < spec.n_cases and not (out / 'manifest.parquet').exists()
    # a finished case damaged afterwards is run again (its checksum no longer matches)
    victim = out / 'cases' / done[0].with_suffix('.parquet').name
    data = bytearray(victim.read_bytes())
    data[len(data) // 2] ^= 0xFF
    victim.write_bytes(bytes(data))
    logs = []
    summary = D.build(spec, out, workers=1, log=logs.append, tty=False)
    assert summary['complete']
    assert summary['verified'] == len(done) - 1 and summary['ran'] == spec.n_cases - len(done) + 1
    assert _checksums(out) == _checksums(ref_out)
    assert not list((out / 'cases').glob('.*'))            # no temporary file left
    again = D.build(spec, out, workers=1, log=lambda m: None, tty=False)
    assert again['ran'] == 0 and again['verified'] == spec.n_cases


def test_another_spec_in_the_same_folder_is_refused(reference, tmp_path):
    spec, out = reference
    other = D.load_spec(_tiny(tmp_path, seed=8))
    with pytest.raises(ScenarioError, match='another spec'):
        D.build(other, out, workers=1, log=lambda m: None)


def test_files_are_read_by_pandas_alone(reference):
    """A reader with only pandas/pyarrow (this package made unimportable) gets the arrays."""
    spec, out = reference
    code = (
        "import sys, json; sys.modules['rod_rotor_sim'] = None\n"
        "import pandas as pd\n"
        f"m = pd.read_parquet({str(out / 'manifest.parquet')!r})\n"
        f"d = pd.read_parquet({str(out)!r} + '/' + m.loc[0, 'file'])\n"
        "w = d['disk_1_x'].iloc[5]\n"
        "print(json.dumps({'cases': len(m), 'classes': sorted(m['fault'].unique()),\n"
        "  'rows': len(d), 'n': len(w), 'dtype': str(w.dtype), 'w': [float(v) for v in w],\n"
        "  'fault': sorted(d['fault'].astype(str).unique()), 'rev': int(d['rev'].iloc[5])}))\n")
    env = {k: v for k, v in os.environ.items() if k != 'PYTHONPATH'}
    res = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         cwd='/', env=env, timeout=120)
    assert res.returncode == 0, res.stderr
    got = json.loads(res.stdout)
    man = pq.read_table(out / 'manifest.parquet').to_pylist()
    table = pq.read_table(out / man[0]['file'])
    assert got['cases'] == spec.n_cases and got['classes'] == sorted(spec.classes)
    assert got['rows'] == table.num_rows and got['n'] == spec.samples_per_rev
    assert got['dtype'] == 'float32'
    assert got['rev'] == table.column('rev')[5].as_py()
    assert np.array_equal(np.float32(got['w']),
                          np.asarray(table.column('disk_1_x')[5].as_py(), np.float32))


def test_mcap_path_gives_the_same_arrays_and_a_recording(reference, tmp_path):
    spec, out = reference
    case = D.sample_cases(spec)[2]            # a fault after a baseline
    res = D.run_case(spec.doc, case, mcap=True)
    assert res['meta']['status'] == 'ok'
    ref = (out / 'cases' / 'case_000002.parquet').read_bytes()
    assert res['parquet'] == ref
    path = tmp_path / 'c.mcap'
    path.write_bytes(res['mcap'])
    from rod_rotor_sim.recording import summary
    labels = summary.read_labels(path)
    faults = {p.values.get('fault') for p in summary.phase_changes(labels)}
    assert {'none', case['fault']} <= faults
    # the analyzer's motion reports in the recording, attributed to the case's phases
    from rod_rotor_sim.scenario.dataset_eval import analyzer_motion
    rep = analyzer_motion(path, res['meta']['phases'], 0.0)
    assert rep and {f for f, _ in rep} <= {'none', case['fault']}
    import re
    assert all(re.fullmatch(r'period-\d+|quasi-periodic|chaotic|rub', m) for _, m in rep)


def test_waveforms_are_keyphasor_aligned_as_the_analyzer_sees_them(tmp_path):
    """The 1X vector of the per-revolution arrays (keyphasor-aligned resampling + DFT) equals
    the analyzer's own order fit (its least squares over the raw waveform between key pulses,
    in the --mcap recording of the same case) at steady state: an independent path.
    """
    from rod_rotor_sim.recording import logs
    from rod_rotor_sim.scenario.dataset_eval import feature_names, order_features
    spec = D.load_spec(_tiny(tmp_path, classes={'none': {'cases': 1}}, duration_s=2.0,
                             conditions={'steady': {'speed_rpm': 2000.0}}, probes={}))
    res = D.run_case(spec.doc, D.sample_cases(spec)[0], mcap=True)
    (tmp_path / 'c.mcap').write_bytes(res['mcap'])
    import pyarrow as pa
    table = pq.read_table(pa.BufferReader(res['parquet']))
    S = spec.samples_per_rev
    waves = {ch: table.column(ch).combine_chunks().flatten().to_numpy().reshape(-1, S)
             for ch in D.CHANNELS}
    ok = np.ones(table.num_rows, bool)
    ok[0] = False
    feats = dict(zip(feature_names(), order_features(waves, ok)[-1]))
    last = None
    for _c, _s, _m, m in logs.decoded_messages(tmp_path / 'c.mcap',
                                               lambda t, ty: t.endswith('disk_1/orders')):
        last = dict(zip(m.name, zip(m.position, m.velocity)))
    assert last is not None
    for axis in ('x', 'y'):
        amp, lag = last[f'{axis}_1X']         # [m, 0-pk], [deg] behind the key pulse
        mine = feats[f'disk_1_{axis}_1x_amp'] * 1e-6
        phase = math.degrees(math.atan2(feats[f'disk_1_{axis}_1x_sin'],
                                        feats[f'disk_1_{axis}_1x_cos']))
        assert mine == pytest.approx(amp, rel=2e-3)
        assert (phase + lag + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=0.3)


def test_order_features_recover_a_synthetic_signal():
    """Known 0.5X, 1X, 2X, 3X amplitudes and phases, DC, a spike: the closed form back."""
    from rod_rotor_sim.scenario.dataset_eval import feature_names, order_features
    S, n = 64, 6
    theta = 2 * np.pi * np.arange(n * S) / S              # keyphasor-aligned angle
    comps = {0.5: (3.0, 0.4), 1.0: (10.0, -1.1), 2.0: (2.0, 2.0), 3.0: (0.5, 0.3)}
    sig = 7.0 + sum(a * np.cos(o * theta + p) for o, (a, p) in comps.items())
    sig = sig.reshape(n, S)
    spike = sig.copy()
    spike[3, 10] += 40.0
    waves = {ch: sig for ch in D.CHANNELS}
    waves['bearing_b_probe_y'] = spike
    ok = np.zeros(n, bool)
    ok[[1, 3]] = True
    F = order_features(waves, ok)
    names = feature_names()
    assert F.shape == (2, len(names))
    row = dict(zip(names, F[0]))
    for o, (a, p) in comps.items():
        # revolution 1's window starts at revolution 0 (angle 0): phases as given; 0.5X
        # turns by pi per revolution, so the window at revolution 3 starts at 2 pi: same
        assert row[f'disk_1_x_{o:g}x_amp'] == pytest.approx(a, rel=1e-9)
        assert math.atan2(row[f'disk_1_x_{o:g}x_sin'], row[f'disk_1_x_{o:g}x_cos']) == \
            pytest.approx(p, abs=1e-9)
    assert row['disk_1_x_dc'] == pytest.approx(7.0)
    assert row['disk_1_x_resid_rms'] < 1e-9
    r3 = dict(zip(names, F[1]))
    assert r3['bearing_b_probe_y_resid_peak'] > 30.0 and r3['disk_1_x_resid_peak'] < 1e-9


def test_smoke_spec_end_to_end(tmp_path):
    """The shipped smoke spec: >= 6 classes in <= 60 cases, built and evaluated; the labels are
    learnable (test accuracy well above chance) and every split has cases of its own.
    """
    spec = D.load_spec('smoke')
    assert len(spec.classes) >= 6 and spec.n_cases <= 60
    summary = D.build(spec, tmp_path / 'smoke', workers=1, log=lambda m: None, tty=False)
    assert summary['complete']
    from rod_rotor_sim.scenario.dataset_eval import evaluate
    rep = evaluate(tmp_path / 'smoke', log=lambda m: None)
    assert rep['test']['accuracy'] > 0.7 and rep['unseen']['accuracy'] > 0.6
    assert len(rep['labels']) == len(spec.classes)
    assert (tmp_path / 'smoke' / 'DATASET_CARD.md').read_text().count(spec.spec_hash) == 1
