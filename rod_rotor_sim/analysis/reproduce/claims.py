"""The paper's claims and what the computed motion says about them: expectations at the
paper's sample values, motion labels, verdicts, route summaries and an independent cross-check
of the classifier.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import spectra

ABBREV = {'P1': 'period-1', 'P2': 'period-2', 'P4': 'period-4', 'P6': 'period-6',
          'QP': 'quasi-periodic', 'chaos': 'chaotic'}

SPEED_EXPECTED = {0.9: 'P1', 1.1: 'P2', 1.18: 'P4', 1.26: 'chaos'}
STIFF_EXPECTED = {3.0: 'P4', 3.5: 'P2', 3.8: 'P1', 4.3: 'QP', 4.5: 'P6', 4.7: 'QP', 6.0: 'P1'}
ECC_EXPECTED = {0.01: 'QP', 0.08: 'P1', 0.15: 'P2', 0.30: 'P4', 0.42: 'P2', 0.46: 'P1'}
FAST_SPEED_VARS = ('shipped', 'k44=2.0847e6', 'K11=3.0', 'K11=4.3', 'sigma fixed',
                   'k44=e6+sigma fixed')
PAPER_SPEED_VARS = ('shipped', 'k44=2.0847e6', 'k44=e6+dynamic zone')


@dataclass
class Claim:
    """One paper claim and what was computed for it."""

    key: str
    figure: str
    statement: str
    expected: dict = field(default_factory=dict)        # sample value -> expected motion
    computed: dict = field(default_factory=dict)        # row label -> {value: motion}
    notes: list = field(default_factory=list)
    verdict: str = 'not evaluated'
    figures: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)     # paper / fast / option cells (no samples)


def motion_of(rec: dict, station: str = 'bearing_a') -> str:
    if rec['status'] != 'ok':
        return 'diverged'
    s = rec['stations'][station]
    # '?': confidence < 0.6 -- the return test passed while the clusters drift (settling) or
    # the spectrum has lines off the k/n grid; read the label as uncertain
    unsure = '?' if s.get('period', 0) and s.get('confidence', 1.0) < 0.6 else ''
    return s['motion'] + (f"({s['underlying']})" if s.get('underlying') else '') + unsure


def short_label(m: str) -> str:
    inv = {v: k for k, v in ABBREV.items()}
    for full, ab in inv.items():
        m = m.replace(full, ab)
    return m.replace('period-', 'P')


def slug(s: str) -> str:
    return ''.join(c if c.isalnum() else '_' for c in s).strip('_')


def grid(start, stop, n, samples=()):
    vals = set(np.round(np.linspace(start, stop, n), 6).tolist())
    vals |= {round(float(v), 6) for v in samples}
    return sorted(vals)


def verdict(expected: dict, computed: dict) -> tuple[str, list[str]]:
    """Per row: number of sample values whose classified motion matches the paper."""
    lines, best = [], (0, None)
    for var, got in computed.items():
        hits = sum(1 for v, m in expected.items() if got.get(v, '').startswith(ABBREV.get(m, m)))
        lines.append(f'{var}: {hits}/{len(expected)} sample values match')
        if hits > best[0]:
            best = (hits, var)
    n = len(expected)
    if best[1] is None:
        return 'not reproduced (no variant matches any sample value)', lines
    if best[0] == n:
        return f'reproduced with variant `{best[1]}`', lines
    return f'not reproduced; best partial match `{best[1]}` ({best[0]}/{n})', lines


def route_summary(recs: list[dict], station: str = 'bearing_a') -> str:
    """Runs of equal motion along a sweep: ``a-b: P1; c-d: QP ...``."""
    runs = []
    for r in recs:
        m = short_label(motion_of(r, station))
        if runs and runs[-1][0] == m:
            runs[-1][2] = r['value']
        else:
            runs.append([m, r['value'], r['value']])
    return '; '.join(f'{a:.4g}' + (f'-{b:.4g}' if b != a else '') + f': {m}'
                     for m, a, b in runs)


def crosscheck(rec: dict, station: str = 'bearing_a') -> dict:
    """Independent evidence for the classifier's label: Poincaré clusters counted by
    single-linkage at 2 % of the orbit size and the 0.5X / 1X amplitude ratio of Y.
    """
    s = rec['stations'][station]
    pts = np.c_[s['px'], s['py']]
    size = max(2 * s['amp_x'], 2 * s['amp_y'], 1e-12)
    n_cl = count_clusters(pts, 0.02 * size)
    out = {'clusters': n_cl, 'half_ratio': float('nan')}
    ser = rec.get('series')
    if ser is not None:
        iy = {'bearing_a': 1, 'disk_1': 3}[station]
        sp = spectra.amplitude_spectrum(ser['qd'][:, iy], ser['spr'], running_hz=1.0)
        a1 = sp.at_order(1.0)
        out['half_ratio'] = float(sp.at_order(0.5) / a1) if a1 > 0 else float('nan')
    return out


def count_clusters(pts: np.ndarray, tol: float, cap: int = 20) -> int:
    """Single-linkage clusters of ``pts`` at distance ``tol``; ``cap + 1`` means 'many'."""
    n = len(pts)
    label = -np.ones(n, dtype=int)
    k = 0
    for i in range(n):
        if label[i] >= 0:
            continue
        stack = [i]
        label[i] = k
        while stack:
            j = stack.pop()
            near = np.nonzero((label < 0) & (np.hypot(*(pts - pts[j]).T) <= tol))[0]
            label[near] = k
            stack.extend(near.tolist())
        k += 1
        if k > cap:
            return cap + 1
    return k


def disagreement(motion, underlying, cc) -> str:
    m = underlying or motion
    n = cc['clusters']
    if m.startswith('period-'):
        p = int(m.split('-')[1])
        if n != p:
            return f'cluster count {n} differs from the period {p}'
        if p == 2 and not cc['half_ratio'] > 1e-3:
            return 'period-2 without a 0.5X line'
    elif n <= 8:
        return f'non-periodic label but only {n} tight clusters'
    return ''
