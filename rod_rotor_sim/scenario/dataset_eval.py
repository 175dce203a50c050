"""``rod-rotor-sim dataset evaluate DIR``: a reference classifier that shows the labels are
learnable and the splits honest.

Features per revolution (:func:`order_features`), on the window of that revolution and the one
before it (two revolutions, so that 0.5X is a bin of the DFT): per channel the 0.5X, 1X, 2X and
3X amplitude [um, 0-peak] and phase (as cos, sin against the keyphasor), the DC position [um],
and -- beside the issue's order features, because probe noise and glitches are not orders -- the
rms and the peak of what the orders and DC leave [um].  A window is used when both revolutions
are in the same phase, past ``settle_s`` of it, and neither straddles a change.

A random forest (scikit-learn, fixed ``random_state``) is trained on the ``train`` cases and
scored per class (precision, recall, support) with the confusion matrix on ``test`` and on
``unseen`` (held-out speeds and severities).  For a data set made with ``--mcap``, also the
analyzer's own motion classes (its ``/diagnostics`` reports in the recordings) against the
ground truth (:func:`motion_table`).  Splits are by case: no case contributes windows to
two splits (checked here, and in the tests).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from rod_rotor_sim.scenario.dataset import CHANNELS
from rod_rotor_sim.scenario.timeline import ScenarioError

ORDERS = (0.5, 1.0, 2.0, 3.0)


def feature_names() -> list[str]:
    names = []
    for ch in CHANNELS:
        for o in ORDERS:
            names += [f'{ch}_{o:g}x_amp', f'{ch}_{o:g}x_cos', f'{ch}_{o:g}x_sin']
        names += [f'{ch}_dc', f'{ch}_resid_rms', f'{ch}_resid_peak']
    return names


def order_features(waves: dict, ok: np.ndarray) -> np.ndarray:
    """Features of the two-revolution windows ending at each revolution ``i`` where ``ok[i]``.

    ``waves``: channel -> (n_rev, S) array [um]; returns (ok.sum(), len(feature_names())).
    """
    idx = np.flatnonzero(ok)
    cols = []
    for ch in CHANNELS:
        w = waves[ch]
        win = np.concatenate((w[idx - 1], w[idx]), axis=1).astype(float)   # (m, 2 S)
        n = win.shape[1]
        spec = np.fft.rfft(win, axis=1) / n
        recon = np.zeros_like(win)
        k = np.arange(n)
        for o in ORDERS:
            b = int(round(2 * o))                   # bin of order o in a 2-revolution window
            c = spec[:, b]
            amp = 2.0 * np.abs(c)
            ph = np.angle(c)
            cols += [amp, np.cos(ph), np.sin(ph)]
            recon += 2.0 * (c.real[:, None] * np.cos(2 * np.pi * b * k / n)
                            - c.imag[:, None] * np.sin(2 * np.pi * b * k / n))
        dc = spec[:, 0].real
        resid = win - dc[:, None] - recon
        cols += [dc, np.sqrt(np.mean(resid ** 2, axis=1)), np.max(np.abs(resid), axis=1)]
    return np.column_stack(cols) if cols else np.zeros((0, 0))


def _windows(table, settle_s: float, per_case: int) -> tuple[np.ndarray, list, list]:
    """Features and labels of up to ``per_case`` windows of one case table (evenly spread)."""
    rev = table.column('rev').to_numpy()
    phase = table.column('phase').to_numpy()
    t_in = table.column('t_in_phase_s').to_numpy()
    trans = table.column('transition').to_numpy(zero_copy_only=False)
    fault = table.column('fault').to_pylist()
    ok = np.zeros(len(rev), bool)
    ok[1:] = ((rev[1:] == rev[:-1] + 1) & (phase[1:] == phase[:-1]) & ~trans[1:] & ~trans[:-1]
              & (t_in[:-1] >= settle_s))
    idx = np.flatnonzero(ok)
    if per_case and len(idx) > per_case:
        idx = idx[np.linspace(0, len(idx) - 1, per_case).round().astype(int)]
    sel = np.zeros(len(rev), bool)
    sel[idx] = True
    if not sel.any():
        return np.zeros((0, len(feature_names()))), [], []
    S = table.column(CHANNELS[0]).type.list_size
    waves = {ch: table.column(ch).combine_chunks().flatten().to_numpy().reshape(-1, S)
             for ch in CHANNELS}
    return order_features(waves, sel), [fault[i] for i in idx], [int(rev[i]) for i in idx]


def load_windows(out, settle_s: float = 0.3, per_case: int = 60):
    """Per split: features (m, F), labels (m,) and the case id of every window."""
    import pyarrow.parquet as pq
    out = Path(out)
    man_path = out / 'manifest.parquet'
    if not man_path.exists():
        raise ScenarioError(f'{out}: no manifest.parquet (not a finished data set: run '
                            '`rod-rotor-sim dataset SPEC --out DIR` to finish it)')
    man = pq.read_table(man_path).to_pylist()
    data = {s: ([], [], []) for s in ('train', 'test', 'unseen')}
    for row in man:
        if row['status'] != 'ok':
            continue
        table = pq.read_table(out / row['file'])
        X, y, _ = _windows(table, settle_s, per_case)
        d = data[row['split']]
        d[0].append(X)
        d[1].extend(y)
        d[2].extend([row['case_id']] * len(y))
    res = {}
    for s, (xs, ys, cs) in data.items():
        res[s] = (np.vstack(xs) if xs else np.zeros((0, len(feature_names()))),
                  np.array(ys, dtype=object), np.array(cs, dtype=int))
    return res


def evaluate(out, *, settle_s: float = 0.3, per_case: int = 60, trees: int = 200,
             log=print) -> dict:
    """Train on ``train``, score on ``test`` and ``unseen``; print the tables, write
    ``evaluation.json`` in ``out`` and return it.
    """
    from sklearn.ensemble import RandomForestClassifier
    from sklearn.metrics import confusion_matrix, precision_recall_fscore_support
    data = load_windows(out, settle_s, per_case)
    cases = {s: set(data[s][2].tolist()) for s in data}
    assert not (cases['train'] & cases['test'] or cases['train'] & cases['unseen']
                or cases['test'] & cases['unseen']), 'a case in two splits'
    Xtr, ytr, _ = data['train']
    if len(ytr) == 0:
        raise ScenarioError(f'{out}: no training windows (settle_s {settle_s:g} s too long?)')
    labels = sorted(set(ytr.tolist()) | set(data['test'][1].tolist())
                    | set(data['unseen'][1].tolist()))
    clf = RandomForestClassifier(n_estimators=trees, min_samples_leaf=2, random_state=0,
                                 n_jobs=1)
    clf.fit(Xtr, ytr)
    report = {'train_windows': int(len(ytr)), 'train_cases': len(cases['train']),
              'settle_s': settle_s, 'windows_per_case': per_case, 'labels': labels,
              'features': len(feature_names())}
    log(f'evaluate {out}: random forest ({trees} trees) on {len(ytr)} windows of '
        f'{len(cases["train"])} train cases, {len(feature_names())} order features')
    for split in ('test', 'unseen'):
        X, y, _ = data[split]
        if len(y) == 0:
            log(f'{split}: no windows')
            continue
        pred = clf.predict(X)
        p, r, f, sup = precision_recall_fscore_support(y, pred, labels=labels, zero_division=0)
        cm = confusion_matrix(y, pred, labels=labels)
        acc = float(np.mean(pred == y))
        report[split] = {'cases': len(cases[split]), 'windows': int(len(y)), 'accuracy': acc,
                         'per_class': {c: {'precision': float(p[i]), 'recall': float(r[i]),
                                           'f1': float(f[i]), 'support': int(sup[i])}
                                       for i, c in enumerate(labels)},
                         'confusion': cm.tolist()}
        log(f'\n{split}: {len(cases[split])} cases, {len(y)} windows, accuracy {acc:.3f}')
        log(f'  {"class":16s} {"precision":>9s} {"recall":>7s} {"support":>8s}')
        for i, c in enumerate(labels):
            if sup[i] or (pred == c).any():
                log(f'  {c:16s} {p[i]:9.3f} {r[i]:7.3f} {sup[i]:8d}')
        short = [c[:6] for c in labels]
        log('  confusion (rows: truth, columns: predicted)')
        log('  ' + ' ' * 16 + ' '.join(f'{s:>6s}' for s in short))
        for i, c in enumerate(labels):
            if cm[i].sum():
                log(f'  {c:16s}' + ' '.join(f'{v:6d}' for v in cm[i]))
    motion = motion_table(out, settle_s)
    if motion is not None:
        report['analyzer_motion'] = motion
        log_motion_table(motion, log)
    (Path(out) / 'evaluation.json').write_text(json.dumps(report, indent=1))
    return report


def analyzer_motion(mcap_path, phases: list[dict], settle_s: float) -> list[tuple[str, str]]:
    """(ground-truth fault, the analyzer's motion class) of every settled motion report in a
    case's recording (``/diagnostics`` statuses ``<station> motion``), each attributed to the
    phase in force at its stamp and kept when past ``settle_s`` of that phase.
    """
    from rod_rotor_sim.recording import logs
    out = []
    starts = [(p['start_sim_s'], p['end_sim_s'], p['fault']) for p in phases]

    def wanted(topic, ty):
        return topic == '/diagnostics'

    for _ch, _schema, _msg, m in logs.decoded_messages(mcap_path, wanted):
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        ph = [f for a, b, f in starts if a + settle_s <= t < b]
        if not ph:
            continue
        for st in m.status:
            if st.name.rsplit(':', 1)[-1].strip().endswith(' motion'):
                values = {kv.key: kv.value for kv in st.values}
                out.append((ph[0], values.get('motion', st.message)))
    return out


def motion_table(out, settle_s: float = 0.3):
    """The analyzer's motion classes against the ground truth over the test and unseen cases
    of a data set made with ``--mcap`` (None without recordings): counts of settled motion
    reports (every station) per (fault class, motion class).
    """
    import pyarrow.parquet as pq
    out = Path(out)
    man = [r for r in pq.read_table(out / 'manifest.parquet').to_pylist()
           if r['status'] == 'ok' and r['mcap_file'] and r['split'] != 'train']
    if not man:
        return None
    counts: dict = {}
    for row in man:
        meta = json.loads((out / row['file']).with_suffix('.json').read_text())
        for fault, motion in analyzer_motion(out / row['mcap_file'], meta['phases'], settle_s):
            counts.setdefault(fault, {}).setdefault(motion, 0)
            counts[fault][motion] += 1
    return {'cases': len(man), 'counts': counts}


def log_motion_table(motion: dict, log=print) -> None:
    classes = sorted({m for row in motion['counts'].values() for m in row})
    log(f'\nanalyzer motion class vs ground truth ({motion["cases"]} test + unseen cases with '
        'MCAP; settled /diagnostics motion reports, every station)')
    log('  ' + ' ' * 16 + ' '.join(f'{c[:14]:>14s}' for c in classes))
    for fault in sorted(motion['counts']):
        row = motion['counts'][fault]
        log(f'  {fault:16s}' + ' '.join(f'{row.get(c, 0):14d}' for c in classes))
