"""The paper's figure set and a claim-by-claim reproduction report.

:func:`reproduce` writes a few PNGs and ``REPRODUCTION.md`` into ``out_dir``.  Every claim of
docs/MODEL.md section 5 is computed

* with the accurate ``fast`` bearing model (tabulated converged FDM) as dense continuation
  sweeps, for the config as shipped and every documented variant that applies
  (:data:`VARIANTS`: k44 = 2.0847e6, K11 = 3.0 / 4.3, sigma fixed, integral-rotor readings);
* with the paper's own oil-film solution (``paper`` model, ~30x slower) only at the paper's
  sample values (a continuation through those values alone), for the shipped config, k44 =
  2.0847e6 and the ``dynamic`` / ``gumbel`` pressure zones (which exist only in that model).

All runs of all sections are independent *jobs* (one exact serial continuation each), run on a
pool of ``workers`` processes; the result does not depend on the worker count.  Every job point
also records the mirror asymmetry ``max |O2 - O1|`` (clearances) at the Poincaré instants, so the
report shows whether the joint terms kb/kR can act at all (MODEL.md section 7.2).

Sections (``only=`` selects some): ``bearing`` (Figs. 4-5, via
``rod_rotor_sim.tools.bearing_figures.write_figures``), ``integrator`` (Figs. 6-7),
``integral`` (Fig. 8), ``speed`` (Figs. 9-17), ``stiffness`` (Figs. 18-26), ``eccentricity``
(Figs. 27-32), ``contact`` (Figs. 33-34 and the symmetry question).
"""
from __future__ import annotations

import datetime as _dt
import importlib
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import classify, spectra, sweep

SECTIONS = ('bearing', 'integrator', 'integral', 'speed', 'stiffness', 'eccentricity',
            'contact')

_E6 = {'shaft.k44': 2.0847e6}
SIGMA1 = 1.6627313222986537          # sigma at wbar = 1 (MODEL_DECISIONS #7); checked in tests

# Documented option sets (docs/MODEL_DECISIONS.md, MODEL.md 7.1); 'shipped' = config as shipped.
VARIANTS = {
    'shipped': {},
    'k44=2.0847e6': dict(_E6),
    'K11=3.0': {'model.shaft_stiffness_k11': 3.0},
    'K11=4.3': {'model.shaft_stiffness_k11': 4.3},
    'sigma fixed': {'model.sigma_mode': 'fixed', 'model.sigma_fixed': SIGMA1},
    'k44=e6+sigma fixed': {**_E6, 'model.sigma_mode': 'fixed', 'model.sigma_fixed': SIGMA1},
    'K scale_all': {'model.shaft_stiffness_mode': 'scale_all'},
    'k44=e6+K scale_all': {**_E6, 'model.shaft_stiffness_mode': 'scale_all'},
    # pressure zones of the paper's solution: only meaningful with bearing 'paper'
    'dynamic zone': {'bearing.paper_zone': 'dynamic'},
    'k44=e6+dynamic zone': {**_E6, 'bearing.paper_zone': 'dynamic'},
    'k44=e6+gumbel zone': {**_E6, 'bearing.paper_zone': 'gumbel'},
}

ABBREV = {'P1': 'period-1', 'P2': 'period-2', 'P4': 'period-4', 'P6': 'period-6',
          'QP': 'quasi-periodic', 'chaos': 'chaotic'}
STATIONS = ('bearing_a', 'disk_1', 'disk_2')
KEEP_SPR = 64            # kept time series: samples per revolution
KEEP_REVS = 40           # kept time series: last revolutions


@dataclass
class Settings:
    """Run lengths and model choices of one reproduction."""

    transient: int = 300
    samples: int = 100
    spr: int = 256
    points: int = 31
    workers: int | None = 2
    bearing: str | None = 'fast'        # model of the dense sweeps
    paper_points: bool = True           # also the 'paper' model at the paper's sample values
    quick: bool = False
    variants: tuple = ()                # restrict the fast variants (empty: all that apply)
    paper_variants: tuple = ()          # restrict the paper-model variants (empty: all)
    paper_sections: tuple = ()          # sections with paper-model runs (empty: all)

    @classmethod
    def quick_settings(cls) -> 'Settings':
        return cls(transient=60, samples=40, spr=128, points=6, workers=2, quick=True,
                   variants=('shipped', 'k44=2.0847e6'), paper_variants=('shipped',),
                   paper_sections=('speed',))

    def paper_in(self, section: str) -> bool:
        return self.paper_points and (not self.paper_sections or section in self.paper_sections)

    def describe(self) -> str:
        return (f'{self.transient} transient + {self.samples} sampled revolutions per point '
                f'(a sweep\'s first point: 2 x transient), {self.spr} steps/rev, {self.points} '
                f'grid points per sweep plus the paper\'s sample values, sweeps with bearing '
                f'`{self.bearing}`, `paper` model at the sample values: '
                f'{"yes" if self.paper_points else "no"}, {self.workers} worker(s)')


@dataclass
class Job:
    """One continuation run: ``param`` through ``values`` with fixed ``overrides``."""

    key: str
    param: str
    values: list
    overrides: dict
    bearing: str
    keep: tuple = ()                 # values whose time series are kept for figures
    perturb: float = 1e-3            # antisymmetric initial disk offset (clearances)
    seed: int = 0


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


# ------------------------------------------------------------------ running jobs
def run_job(job: Job, st: Settings) -> list[dict]:
    """Exact serial continuation of ``job``; one record per value (sweep-record layout plus
    ``asym`` and, for ``job.keep`` values, ``series``)."""
    from rod_rotor_sim.params import load_config, to_dimensionless
    from rod_rotor_sim.rotor import Simulation, SimulationDiverged
    base = load_config('paper_rotor.yaml', job.overrides or None)
    spr = st.spr
    sim = None
    out = []
    keep = {round(float(v), 6) for v in job.keep}
    for v in job.values:
        v = float(v)
        upd = sweep.si_updates(job.param, v, base)
        p = base.with_updates(upd)
        fresh = sim is None
        if not fresh and not sweep._apply_runtime(sim, job.param, upd):
            sim = Simulation(p, bearing=job.bearing, steps_per_rev=spr, initial_state=sim.state)
        if fresh:
            probe = sweep._probe(Simulation, p, job.bearing, spr)
            sim = Simulation(p, bearing=job.bearing, steps_per_rev=spr,
                             initial_state=sweep._initial_state(probe, job.perturb, job.seed))
        trans = st.transient * (2 if fresh else 1)
        t_start = time.process_time()
        rec = {'value': v, 'wbar': to_dimensionless(p).wbar, 'status': 'ok',
               'running_hz': p['speed_rpm'] / 60.0}
        try:
            sim.advance(trans * spr)
            blk = sim.advance(st.samples * spr)
            res, eps_max, contact = sweep.analyse_block(blk, STATIONS, spr, 0.01,
                                                        p['rub.clearance_ratio'],
                                                        p['bearing.clearance'])
            d1, d2 = res['disk_1'], res['disk_2']
            asym = float(np.hypot(np.subtract(d2['px'], d1['px']),
                                  np.subtract(d2['py'], d1['py'])).max())
            rec.update({'stations': res, 'eps_max': eps_max, 'contact': contact,
                        'asym': asym})
            if round(v, 6) in keep:
                dec = max(1, spr // KEEP_SPR)
                n = KEEP_REVS * spr
                qd = np.asarray(blk.q_dimless)[-n::dec]
                q = np.asarray(blk.q)[-n::dec]
                rec['series'] = {'angle': np.asarray(blk.angle)[-n::dec].copy(),
                                 'qd': qd[:, [0, 1, 2, 3, 6, 7]].copy(),
                                 'swing': q[:, [4, 5]].copy(), 'spr': spr // dec}
        except SimulationDiverged as exc:
            rec.update({'status': f'diverged: {str(exc)[:80]}', 'stations': {},
                        'eps_max': float('nan'), 'contact': True, 'asym': float('nan')})
            sim = None
        rec['cpu_s'] = time.process_time() - t_start
        out.append(rec)
    return out


def _worker_init():
    sweep._worker_env()


def _job_cost(job: Job) -> float:
    return len(job.values) * (30.0 if job.bearing == 'paper' else 1.0) * (
        3.0 if job.param == 'shaft-stiffness' else 1.0)


def run_jobs(jobs: list[Job], st: Settings, log=print) -> dict[str, list[dict]]:
    """Run every job (the largest first) on ``st.workers`` processes; ``{key: records}``."""
    jobs = sorted(jobs, key=_job_cost, reverse=True)
    keys = [j.key for j in jobs]
    assert len(set(keys)) == len(keys), 'duplicate job keys'
    res: dict[str, list[dict]] = {}
    workers = st.workers or os.cpu_count() or 1
    t0 = time.perf_counter()
    if workers <= 1 or len(jobs) <= 1:
        for j in jobs:
            res[j.key] = run_job(j, st)
        return res
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context('spawn'),
                             initializer=_worker_init) as ex:
        futs = {ex.submit(run_job, j, st): j.key for j in jobs}
        for k, f in enumerate(as_completed(futs), 1):
            res[futs[f]] = f.result()
            if k % 10 == 0 or k == len(jobs):
                log(f'reproduce: {k}/{len(jobs)} runs done ({time.perf_counter() - t0:.0f} s)')
    return res


# ------------------------------------------------------------------ helpers
def _motion_of(rec: dict, station: str = 'bearing_a') -> str:
    if rec['status'] != 'ok':
        return 'diverged'
    s = rec['stations'][station]
    # '?': confidence < 0.6 -- the return test passed while the clusters drift (settling) or
    # the spectrum has lines off the k/n grid; read the label as uncertain
    unsure = '?' if s.get('period', 0) and s.get('confidence', 1.0) < 0.6 else ''
    return s['motion'] + (f"({s['underlying']})" if s.get('underlying') else '') + unsure


def _short(m: str) -> str:
    inv = {v: k for k, v in ABBREV.items()}
    for full, ab in inv.items():
        m = m.replace(full, ab)
    return m.replace('period-', 'P')


def _slug(s: str) -> str:
    return ''.join(c if c.isalnum() else '_' for c in s).strip('_')


def _grid(start, stop, n, samples=()):
    vals = set(np.round(np.linspace(start, stop, n), 6).tolist())
    vals |= {round(float(v), 6) for v in samples}
    return sorted(vals)


def _verdict(expected: dict, computed: dict) -> tuple[str, list[str]]:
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
        m = _short(_motion_of(r, station))
        if runs and runs[-1][0] == m:
            runs[-1][2] = r['value']
        else:
            runs.append([m, r['value'], r['value']])
    return '; '.join(f'{a:.4g}' + (f'-{b:.4g}' if b != a else '') + f': {m}'
                     for m, a, b in runs)


def crosscheck(rec: dict, station: str = 'bearing_a') -> dict:
    """Independent evidence for the classifier's label: Poincaré clusters counted by
    single-linkage at 2 % of the orbit size and the 0.5X / 1X amplitude ratio of Y."""
    s = rec['stations'][station]
    pts = np.c_[s['px'], s['py']]
    size = max(2 * s['amp_x'], 2 * s['amp_y'], 1e-12)
    n_cl = _count_clusters(pts, 0.02 * size)
    out = {'clusters': n_cl, 'half_ratio': float('nan')}
    ser = rec.get('series')
    if ser is not None:
        iy = {'bearing_a': 1, 'disk_1': 3}[station]
        sp = spectra.amplitude_spectrum(ser['qd'][:, iy], ser['spr'], running_hz=1.0)
        a1 = sp.at_order(1.0)
        out['half_ratio'] = float(sp.at_order(0.5) / a1) if a1 > 0 else float('nan')
    return out


def _count_clusters(pts: np.ndarray, tol: float, cap: int = 20) -> int:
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


# ------------------------------------------------------------------ figures
def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def detail_figure(recs: list[dict], path: Path, title: str, param_name: str) -> None:
    """One column per kept point: bearing-A orbit with its Poincaré points, disk-1 orbit with its
    Poincaré points, and the Y spectra (bearing A, disk 1) in orders of the running speed."""
    plt = _plt()
    recs = [r for r in recs if r.get('series') is not None or r['status'] != 'ok']
    n = max(1, len(recs))
    fig, ax = plt.subplots(3, n, figsize=(2.3 * n + 0.6, 6.4), squeeze=False)
    for j, r in enumerate(recs):
        a0, a1, a2 = ax[0, j], ax[1, j], ax[2, j]
        head = r.get('label') or f'{param_name} = {r["value"]:g}'
        if r['status'] != 'ok':
            a0.set_title(head + '\ndiverged', fontsize=7)
            continue
        qd = r['series']['qd']
        cc = crosscheck(r)
        for a, st, (ix, iy) in ((a0, 'bearing_a', (0, 1)), (a1, 'disk_1', (2, 3))):
            s = r['stations'][st]
            a.plot(qd[:, ix], qd[:, iy], lw=0.4, color='C0')
            a.plot(s['px'], s['py'], '.', ms=3, color='C3')
            a.invert_yaxis()
            a.tick_params(labelsize=6)
        for iy, lab, c in ((1, 'A', 'C0'), (3, 'disk 1', 'C1')):
            sp = spectra.amplitude_spectrum(qd[:, iy], r['series']['spr'], running_hz=1.0)
            sel = (sp.orders > 0.05) & (sp.orders <= 2.6)
            a2.semilogy(sp.orders[sel], np.maximum(sp.amp[sel], 1e-7), lw=0.7, color=c,
                        label=lab)
        a2.set_ylim(1e-6, None)
        a2.tick_params(labelsize=6)
        ncl = cc['clusters'] if cc['clusters'] <= 20 else '>20'
        a0.set_title(f'{head}\nA: {_short(_motion_of(r))}, {ncl} clusters, '
                     f'eps_max {r["eps_max"]:.2f}', fontsize=6.5)
        a1.set_title(f'disk 1: {_short(_motion_of(r, "disk_1"))}, |O2-O1| {r["asym"]:.1e}',
                     fontsize=6.5)
        a2.set_title(f'A: 0.5X/1X = {cc["half_ratio"]:.2g}', fontsize=6.5)
        if j == 0:
            a0.set_ylabel('bearing A: Y (/c, down)', fontsize=7)
            a1.set_ylabel('disk 1: Y (/c, down)', fontsize=7)
            a2.set_ylabel('Y spectrum (/c)', fontsize=7)
            a2.legend(fontsize=6)
        a0.set_xlabel('X (/c); red: Poincaré', fontsize=6)
        a2.set_xlabel('order (x running speed)', fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)


def bifurcation_panels(rows: dict[str, list[dict]], path: Path, param: str, title: str,
                       marks=(), ncol: int = 3) -> None:
    """Bifurcation diagrams (bearing-A Poincaré Y versus the parameter), one panel per row."""
    plt = _plt()
    n = len(rows)
    ncol = min(ncol, n)
    nrow = math.ceil(n / ncol)
    fig, axs = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 2.6 * nrow), squeeze=False)
    for ax in axs.flat[n:]:
        ax.axis('off')
    for ax, (label, recs) in zip(axs.flat, rows.items()):
        seen = set()
        for r in recs:
            if r['status'] != 'ok':
                ax.plot([r['value']], [0], 'x', color='grey', ms=3)
                continue
            s = r['stations']['bearing_a']
            col = sweep.MOTION_COLOURS.get(s['motion'], 'tab:purple')
            lab = s['motion'] if s['motion'] not in seen else None
            seen.add(s['motion'])
            ax.plot(np.full(len(s['py']), r['value']), s['py'], '.', ms=1.2, color=col,
                    label=lab)
        for m in marks:
            ax.axvline(m, color='grey', lw=0.4, ls=':')
        ax.set_title(label, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=5, markerscale=5, loc='best')
        ax.set_xlabel(param, fontsize=7)
        ax.set_ylabel('bearing A Poincaré Y (/c)', fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)


# ------------------------------------------------------------------ sweep claims
def _fast_label(var):
    return f'fast, {var}'


def _paper_label(var):
    return f'paper, {var}'


def _plan_sweep(tag, param, start, stop, fixed, samples, fast_vars, paper_vars, st,
                keep_fast=('shipped', 'k44=2.0847e6'), section=''):
    jobs = []
    grid = _grid(start, stop, st.points, samples)
    for var in fast_vars:
        if st.variants and var not in st.variants:
            continue
        jobs.append(Job(f'{tag}|fast|{var}', param, grid, {**VARIANTS[var], **fixed},
                        st.bearing, keep=tuple(samples) if var in keep_fast else ()))
    if st.paper_in(section):
        for var in paper_vars:
            if st.paper_variants and var not in st.paper_variants:
                continue
            jobs.append(Job(f'{tag}|paper|{var}', param, sorted(samples),
                            {**VARIANTS[var], **fixed}, 'paper', keep=tuple(samples)))
    return jobs


def _rows(res, tag):
    """{row label: records} for every job of ``tag``, fast rows first."""
    out = {}
    for model in ('fast', 'paper'):
        for k, recs in res.items():
            parts = k.split('|', 2)
            if len(parts) == 3 and parts[0] == tag and parts[1] == model:
                var = parts[2]
                out[f'{model}, {var}'] = recs
    return out


def _build_sweep(claim, tag, param, res, out, st, marks, symbol):
    rows = _rows(res, tag)
    for label, recs in rows.items():
        got = {round(r['value'], 6): _motion_of(r) for r in recs}
        claim.computed[label] = {v: got.get(round(v, 6), '?') for v in claim.expected}
        if label.startswith('fast'):
            claim.notes.append(f'`{label}` route ({len(recs)} points): {route_summary(recs)}')
        for r in recs:
            if r.get('series') is not None and r['status'] == 'ok':
                cc = crosscheck(r)
                m = r['stations']['bearing_a']
                flag = _disagreement(m['motion'], m.get('underlying'), cc)
                if flag:
                    claim.notes.append(f'classifier cross-check, `{label}` at {symbol} = '
                                       f'{r["value"]:g}: label {_short(_motion_of(r))}, '
                                       f'{cc["clusters"]} Poincaré clusters, 0.5X/1X = '
                                       f'{cc["half_ratio"]:.2g}: {flag}')
    fast = {k: v for k, v in rows.items() if k.startswith('fast')}
    if fast:
        png = out / f'{tag}_bifurcation.png'
        bifurcation_panels({k[6:]: v for k, v in fast.items()}, png, symbol,
                           f'{claim.figure}: {param} sweep, bearing `{st.bearing}` '
                           '(continuation)', marks=marks)
        claim.figures.append(png.name)
    for label, recs in rows.items():
        if any(r.get('series') is not None for r in recs):
            png = out / f'{tag}_samples_{_slug(label)}.png'
            detail_figure(recs, png, f'{claim.figure} at the paper\'s sample values, {label}',
                          symbol)
            claim.figures.append(png.name)
    claim.verdict, lines = _verdict(claim.expected, claim.computed)
    claim.notes[:0] = lines


def _disagreement(motion, underlying, cc) -> str:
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


SPEED_EXPECTED = {0.9: 'P1', 1.1: 'P2', 1.18: 'P4', 1.26: 'chaos'}
STIFF_EXPECTED = {3.0: 'P4', 3.5: 'P2', 3.8: 'P1', 4.3: 'QP', 4.5: 'P6', 4.7: 'QP', 6.0: 'P1'}
ECC_EXPECTED = {0.01: 'QP', 0.08: 'P1', 0.15: 'P2', 0.30: 'P4', 0.42: 'P2', 0.46: 'P1'}
FAST_SPEED_VARS = ('shipped', 'k44=2.0847e6', 'K11=3.0', 'K11=4.3', 'sigma fixed',
                   'k44=e6+sigma fixed')
PAPER_SPEED_VARS = ('shipped', 'k44=2.0847e6', 'k44=e6+dynamic zone')


def _speed_ov(wbar):
    from rod_rotor_sim.params import load_config
    return sweep.si_updates('speed', wbar, load_config('paper_rotor.yaml'))


def plan_speed(st):
    return _plan_sweep('fig09_speed', 'speed', 0.9, 1.35, {}, tuple(SPEED_EXPECTED),
                       FAST_SPEED_VARS, PAPER_SPEED_VARS, st, section='speed')


def build_speed(st, res, out):
    c = Claim('speed', 'Figs. 9-17', 'speed sweep wbar 0.9 -> 1.35: P1 at 0.9, P2 (half-frequency '
              'whirl) at 1.1, P4 at 1.18, chaos at 1.26 (a period-doubling route)',
              dict(SPEED_EXPECTED))
    _build_sweep(c, 'fig09_speed', 'speed', res, out, st, tuple(SPEED_EXPECTED), 'wbar')
    # the transitions: does any row show a period-doubling P1 -> P2 -> P4 ?
    pd = []
    for label, recs in _rows(res, 'fig09_speed').items():
        if not label.startswith('fast'):
            continue
        seq = [_short(_motion_of(r)) for r in recs]
        if 'P2' in seq and 'P4' in seq and seq.index('P2') < len(seq) - 1 - seq[::-1].index('P4'):
            pd.append(label)
    c.notes.append('period-doubling P2 -> P4 along a fast sweep: '
                   + (', '.join(f'`{x}`' for x in pd) if pd else 'in no row'))
    return [c]


def plan_stiffness(st):
    return _plan_sweep('fig18_stiffness', 'shaft-stiffness', 3.0, 6.0, _speed_ov(1.18),
                       tuple(STIFF_EXPECTED),
                       ('shipped', 'k44=2.0847e6', 'K scale_all', 'k44=e6+K scale_all',
                        'sigma fixed'),
                       ('shipped',), st, section='stiffness')


def build_stiffness(st, res, out):
    c = Claim('stiffness', 'Figs. 18-26', 'shaft stiffness K 3.0 -> 6.0 at wbar = 1.18: 3.0 P4, '
              '3.5 P2, 3.8 P1, 4.3 QP, 4.5 P6, 4.7 QP, 6.0 P1', dict(STIFF_EXPECTED))
    _build_sweep(c, 'fig18_stiffness', 'shaft-stiffness', res, out, st, tuple(STIFF_EXPECTED),
                 'K11')
    return [c]


def plan_eccentricity(st):
    return _plan_sweep('fig27_eccentricity', 'eccentricity', 0.01, 0.47, _speed_ov(1.18),
                       tuple(ECC_EXPECTED),
                       ('shipped', 'k44=2.0847e6', 'K11=3.0', 'K11=4.3', 'sigma fixed'),
                       ('shipped',), st, section='eccentricity')


def build_eccentricity(st, res, out):
    c = Claim('eccentricity', 'Figs. 27-32', 'eccentricity e/c 0.01 -> 0.47 at wbar = 1.18: 0.01 '
              'QP, 0.08 P1, 0.15 P2, 0.30 P4, 0.42 P2, 0.46 P1', dict(ECC_EXPECTED))
    _build_sweep(c, 'fig27_eccentricity', 'eccentricity', res, out, st, tuple(ECC_EXPECTED),
                 'e/c')
    return [c]


# ------------------------------------------------------------------ contact and symmetry
def _contact_k(st):
    return (0.1, 20.0) if st.quick else (0.1, 0.7, 2.0, 20.0)


CONTACT_CASES = {            # label -> overrides (phase of disk 2; the paper: in phase)
    'in phase': {},
    'disk 2 at 90 deg': {'unbalance.disk_2.phase_deg': 90.0},
}


def plan_contact(st):
    from rod_rotor_sim.params import load_config
    base = load_config('paper_rotor.yaml')
    jobs = []
    grid = _grid(1.15, 1.30, max(4, int(st.points * 0.7)), (1.195, 1.24))
    for var in ('shipped', 'k44=2.0847e6'):
        if st.variants and var not in st.variants:
            continue
        for case, cov in CONTACT_CASES.items():
            for k in _contact_k(st):
                ov = {**VARIANTS[var], **cov,
                      **sweep.si_updates('contact-stiffness', k, base)}
                keep = (1.24,) if k in (min(_contact_k(st)), max(_contact_k(st))) else ()
                jobs.append(Job(f'contact|{var}|{case}|{k:g}', 'speed', grid, ov, st.bearing,
                                keep=keep))
    # the perfectly symmetric start: no perturbation at all
    jobs.append(Job('contact|symmetric start', 'speed', [1.0, 1.24],
                    {**VARIANTS['k44=2.0847e6']}, st.bearing, perturb=0.0))
    return jobs


def build_contact(st, res, out):
    c = Claim('contact', 'Fig. 33', 'Kb = KR in {0.1, 0.7, 2, 20}: similar P1/P2/P4 below '
              'wbar 1.195, chaos from 1.195; for 0.1 chaos is followed by P4 and P2 in '
              'wbar 1.25-1.29, a window that shrinks as K grows', {})
    c2 = Claim('rub', 'Fig. 34', 'for Kb = KR = 0.1 the journal hits the bearing wall for wbar '
               '1.21-1.245 with a sudden growth of the disk-1 swing angle (at 1.24); the rub '
               'range shrinks as K grows and is gone at K = 20', {})
    c3 = Claim('symmetry', 'MODEL.md 7.2', 'does an antisymmetric perturbation make the joint '
               'terms kb/kR act, and does the Kb = KR sweep then change anything?', {})
    groups: dict[tuple, dict[float, list[dict]]] = {}
    for key, recs in res.items():
        parts = key.split('|')
        if parts[0] != 'contact' or len(parts) != 4:
            continue
        groups.setdefault((parts[1], parts[2]), {})[float(parts[3])] = recs
    changed = {}
    rub_any = {}
    plt = _plt()
    fig, axs = plt.subplots(1, max(1, len(groups)), figsize=(3.4 * max(1, len(groups)), 3),
                            squeeze=False)
    for ax, ((var, case), byk) in zip(axs[0], sorted(groups.items())):
        routes = {k: route_summary(r) for k, r in sorted(byk.items())}
        for k, rt in routes.items():
            c.notes.append(f'`{var}`, unbalance {case}, K = {k:g}: {rt}')
        changed[(var, case)] = len(set(routes.values())) > 1
        ks = sorted(byk)
        ref = [_motion_of(r) for r in byk[ks[0]]]
        ndiff = {k: sum(a != _motion_of(r) for a, r in zip(ref, byk[k])) for k in ks[1:]}
        c.notes.append(f'`{var}`, unbalance {case}: points whose label differs from K = '
                       f'{ks[0]:g}: ' + ', '.join(f'K = {k:g}: {n}/{len(ref)}'
                                                  for k, n in ndiff.items()))
        ampdiff = _max_rel_diff([[_amp(r) for r in recs] for recs in byk.values()])
        asym = [np.nanmax([r['asym'] for r in recs]) for recs in byk.values()]
        c3.notes.append(f'`{var}`, unbalance {case}: max |O2 - O1| at the Poincaré instants '
                        f'{min(asym):.2e} .. {max(asym):.2e} c over the K values; routes '
                        f'{"differ" if changed[(var, case)] else "identical"} between K values; '
                        f'largest relative change of the bearing-A amplitude between K values '
                        f'{ampdiff:.2e}')
        for k, recs in sorted(byk.items()):
            rub = [r['value'] for r in recs if r['contact']]
            rub_any[(var, case, k)] = rub
            c2.notes.append(f'`{var}`, {case}, K = {k:g}: wall contact at wbar = '
                            + (f'{min(rub):.4g} .. {max(rub):.4g} ({len(rub)} points)'
                               if rub else 'none'))
            w = [r['value'] for r in recs]
            sw = [r['stations'].get('disk_1', {}).get('swing_max_rad', np.nan) * 1e3
                  if r['status'] == 'ok' else np.nan for r in recs]
            ax.plot(w, sw, 'o-', ms=2, lw=0.8, label=f'K = {k:g}')
        ax.set_title(f'{var}, {case}', fontsize=8)
        ax.set_xlabel('wbar', fontsize=7)
        ax.set_ylabel('max disk-1 swing [mrad]', fontsize=7)
        ax.tick_params(labelsize=6)
        ax.legend(fontsize=6)
    fig.suptitle('Fig. 34: disk-1 swing angle versus speed for Kb = KR', fontsize=9)
    fig.tight_layout()
    fig.savefig(out / 'fig34_swing.png', dpi=72)
    plt.close(fig)
    c2.figures.append('fig34_swing.png')
    # one bifurcation panel per (variant, case) for K = 0.1 and the largest K
    rows = {}
    for (var, case), byk in sorted(groups.items()):
        for k in (min(byk), max(byk)):
            rows[f'{var}, {case}, K = {k:g}'] = byk[k]
    if rows:
        bifurcation_panels(rows, out / 'fig33_contact_bifurcation.png', 'wbar',
                           f'Fig. 33: speed sweeps for Kb = KR, bearing `{st.bearing}`',
                           marks=(1.195, 1.24), ncol=4)
        c.figures.append('fig33_contact_bifurcation.png')
    det = []
    for (var, case), byk in sorted(groups.items()):
        for k in (min(byk), max(byk)):
            for r in byk[k]:
                if r.get('series') is not None or (r['status'] != 'ok' and
                                                   round(r['value'], 6) == 1.24):
                    det.append({**r, 'label': f'{var}, {case},\nK = {k:g}, wbar {r["value"]:g}'})
    if det:
        detail_figure(det, out / 'fig34_contact_samples.png',
                      'Fig. 34 at wbar 1.24 (fast): in-phase vs disk 2 at 90 deg, '
                      'K = 0.1 vs 20', 'wbar')
        c2.figures.append('fig34_contact_samples.png')
    sym = res.get('contact|symmetric start')
    if sym:
        c3.notes.insert(0, 'no perturbation at all (`k44=2.0847e6`): max |O2 - O1| = '
                        + ', '.join(f'{r["asym"]:.1e} c at wbar {r["value"]:g}' for r in sym
                                    if r['status'] == 'ok')
                        + ' -- the symmetric start stays symmetric and kb/kR never act')
    inph = [v for (var, case), v in changed.items() if case == 'in phase']
    asph = [v for (var, case), v in changed.items() if case != 'in phase']
    c.verdict = ('not reproduced: with in-phase unbalance the route is '
                 + ('identical for every K' if inph and not any(inph) else
                    'K-dependent in some variant (see notes)')
                 + '; with disk 2 at 90 deg the route '
                 + ('changes with K' if any(asph) else 'is still identical for every K')
                 + ' (compare with the paper below)')
    k01 = [v for (var, case, k), v in rub_any.items() if case == 'in phase' and k == min(
        _contact_k(st))]
    c2.verdict = ('wall contact with in-phase unbalance and K = 0.1 in '
                  + ', '.join(f'`{var}`' for (var, case, k), v in rub_any.items()
                              if case == 'in phase' and k == min(_contact_k(st)) and v)
                  if any(k01) else 'not reproduced: no wall contact with in-phase unbalance '
                  'and K = 0.1 in the shipped or k44=2.0847e6 variant')
    fast_in = '; '.join(f'`{var}`: routes {"differ" if v else "identical"} for K = '
                        f'{", ".join(f"{k:g}" for k in _contact_k(st))}'
                        for (var, case), v in sorted(changed.items()) if case == 'in phase')
    fast_90 = '; '.join(f'`{var}`: routes {"differ" if v else "identical"}'
                        for (var, case), v in sorted(changed.items()) if case != 'in phase')
    c.summary = {'paper': 'not run (fast model only)', 'fast': fast_in or 'not run',
                 'option': 'none of the documented options; with disk 2 at 90 deg (not the '
                 f'paper\'s in-phase unbalance): {fast_90 or "not run"}'}
    rub_cells = {}
    for (var, case, k), v in sorted(rub_any.items()):
        rub_cells.setdefault(case, []).append(
            f'{var} K={k:g}: ' + (f'{min(v):.3g}-{max(v):.3g}' if v else 'none'))
    c2.summary = {'paper': 'not run (fast model only)',
                  'fast': 'wall contact (in phase): ' + '; '.join(rub_cells.get('in phase', [])),
                  'option': 'disk 2 at 90 deg: ' + '; '.join(
                      rub_cells.get('disk 2 at 90 deg', []))}
    asy = {}
    for key, recs in res.items():
        parts = key.split('|')
        if parts[0] == 'contact' and len(parts) == 4:
            asy.setdefault(parts[2], []).extend(r['asym'] for r in recs if r['status'] == 'ok')
    inp = asy.get('in phase', [np.nan])
    a90 = asy.get('disk 2 at 90 deg', [np.nan])
    c3.verdict = (f'with in-phase unbalance and the seeded 1e-3 c antisymmetric start, '
                  f'max |O2 - O1| stays {np.nanmin(inp):.1e} .. {np.nanmax(inp):.1e} c (no '
                  f'symmetry-breaking growth); with disk 2 at 90 deg it is '
                  f'{np.nanmin(a90):.2g} .. {np.nanmax(a90):.2g} c, so kb/kR act; Kb = KR then '
                  + ('changes the route' if any(asph) else 'still leaves the route unchanged'))
    c3.summary = {'paper': 'not run (fast model only)',
                  'fast': f'in phase: |O2-O1| <= {np.nanmax(inp):.1e} c, K has '
                  + ('an effect' if any(inph) else 'no effect on the route'),
                  'option': f'disk 2 at 90 deg: |O2-O1| up to {np.nanmax(a90):.2g} c, K '
                  + ('changes the route' if any(asph) else 'does not change the route')}
    return [c, c2, c3]


def _amp(r):
    return r['stations']['bearing_a']['amp_y'] if r['status'] == 'ok' else np.nan


def _max_rel_diff(cols):
    a = np.array(cols, dtype=float)
    if a.shape[0] < 2:
        return 0.0
    ref = np.nanmax(np.abs(a), axis=0)
    d = (np.nanmax(a, axis=0) - np.nanmin(a, axis=0)) / np.where(ref > 0, ref, 1.0)
    return float(np.nanmax(d))


# ------------------------------------------------------------------ rod versus integral
INTEGRAL_READINGS = {'rod': {}, 'integral kr_zero': {'model.rotor_type': 'integral'},
                     'integral rigid_joint': {'model.rotor_type': 'integral',
                                              'model.integral_reading': 'rigid_joint'}}


def plan_integral(st):
    jobs = []
    for var in ('shipped', 'k44=2.0847e6'):
        if st.variants and var not in st.variants:
            continue
        for lab, ov in INTEGRAL_READINGS.items():
            o = {**VARIANTS[var], **ov}
            jobs.append(Job(f'integral|fast|{var}|{lab}', 'speed', [1.0, 1.1], o, st.bearing,
                            keep=(1.0, 1.1) if var == 'k44=2.0847e6' else ()))
            if not st.quick:
                jobs.append(Job(f'integral-sweep|{var}|{lab}', 'speed',
                                _grid(0.9, 1.35, st.points, ()), o, st.bearing))
            if st.paper_in('integral') and var == 'shipped':
                jobs.append(Job(f'integral|paper|{var}|{lab}', 'speed', [1.0, 1.1], o,
                                'paper'))
    return jobs


def build_integral(st, res, out):
    c = Claim('integral', 'Fig. 8', 'at wbar 1.0 both rod and integral rotor are periodic and the '
              'rod rotor amplitude is smaller; at 1.1 the rod rotor is periodic and the integral '
              'rotor is not ("rod fastening is more stable")', {})
    verdicts = []
    fig_rows = []
    for model in ('fast', 'paper'):
        for var in ('shipped', 'k44=2.0847e6'):
            got = {}
            for lab in INTEGRAL_READINGS:
                recs = res.get(f'integral|{model}|{var}|{lab}')
                if not recs:
                    continue
                for r in recs:
                    m = _motion_of(r, 'disk_1')
                    amp = r['stations']['disk_1']['amp_y'] if r['status'] == 'ok' else np.nan
                    got[(r['value'], lab)] = (m, amp)
                    c.notes.append(f'`{model}, {var}`, wbar {r["value"]:g}, {lab}: disk 1 '
                                   f'{_short(m)}, Y amplitude {amp:.4g} c, max |O2-O1| '
                                   f'{r["asym"]:.1e} c')
                if model == 'fast' and any(r.get('series') is not None for r in recs):
                    fig_rows.append((f'{var}, {lab}', recs))
            for reading in ('integral kr_zero', 'integral rigid_joint'):
                try:
                    r1, i1 = got[(1.0, 'rod')], got[(1.0, reading)]
                    r2, i2 = got[(1.1, 'rod')], got[(1.1, reading)]
                except KeyError:
                    continue
                ok1 = r1[1] < i1[1] * (1 - 1e-3)
                ok2 = r2[0].startswith('period') and not i2[0].startswith('period')
                verdicts.append((f'{model}, {var}, {reading}', ok1 and ok2,
                                 f'rod amplitude smaller at 1.0: {ok1} ({r1[1]:.4g} vs '
                                 f'{i1[1]:.4g} c); rod periodic and integral not at 1.1: {ok2} '
                                 f'({_short(r2[0])} vs {_short(i2[0])})'))
    for lab, ok, why in verdicts:
        c.notes.append(f'{lab}: {"REPRODUCED" if ok else "not reproduced"} -- {why}')
    for var in ('shipped', 'k44=2.0847e6'):
        rows = {lab: res[f'integral-sweep|{var}|{lab}'] for lab in INTEGRAL_READINGS
                if f'integral-sweep|{var}|{lab}' in res}
        if rows:
            same = len({route_summary(r) for r in rows.values()}) == 1
            for lab, r in rows.items():
                c.notes.append(f'`fast, {var}` speed route, {lab}: {route_summary(r)}')
            c.notes.append(f'`fast, {var}`: the three readings give '
                           f'{"the same" if same else "different"} speed routes; largest '
                           'relative bearing-A amplitude difference rod vs integral '
                           f'{_max_rel_diff([[_amp(x) for x in r] for r in rows.values()]):.2e}')
    if fig_rows:
        recs = [{**r, 'label': f'{lab.split(", ", 1)[1]}, wbar {r["value"]:g}'}
                for lab, rr in fig_rows for r in rr]
        detail_figure(recs, out / 'fig08_rod_vs_integral.png',
                      'Fig. 8 rod vs integral, fast, k44=2.0847e6: columns = (rod, kr_zero, '
                      'rigid_joint) x wbar (1.0, 1.1)', 'wbar')
        c.figures.append('fig08_rod_vs_integral.png')
    good = [lab for lab, ok, _ in verdicts if ok]

    def cell(prefix):
        v = [(lab, ok, why) for lab, ok, why in verdicts if lab.startswith(prefix)]
        return '; '.join(f'{lab.split(", ")[-1]}: {"yes" if ok else "no"} ({why})'
                         for lab, ok, why in v) or 'not run'
    c.summary = {'paper': cell('paper, shipped'), 'fast': cell('fast, shipped'),
                 'option': ', '.join(f'`{g}`' for g in good) if good else
                 'none (k44=2.0847e6 also tried, both readings)'}
    c.verdict = (f'reproduced in {", ".join(good)}' if good else
                 'not reproduced in any model/variant/reading' if verdicts else 'not evaluated')
    return [c]


# ------------------------------------------------------------------ integrators
def section_integrator(st, out):
    """Figs. 6-7 on the paper rotor at wbar = 1 (fast bearing): orbit deviation from DOP853
    versus steps/rev for the paper's scheme (explicit force, 1 correction) and plain Newmark
    (explicit, 0 corrections), and the project's tangent default; CPU time per revolution."""
    c = Claim('integrator', 'Figs. 6-7', 'the improved Newmark method is close to Runge-Kutta '
              'where plain Newmark is not, and faster than Runge-Kutta', {})
    from rod_rotor_sim.params import load_config
    from rod_rotor_sim.rotor import Simulation
    revs, show = (12, 2) if st.quick else (40, 4)
    spr_list = (64, 256) if st.quick else (64, 128, 256, 512, 1024)
    bearing = st.bearing or 'fast'
    schemes = {'improved Newmark (paper: explicit, 1 corr.)':
               ('improved-newmark', {'integration.force_treatment': 'explicit'}),
               'plain Newmark (explicit, 0 corr.)':
               ('newmark', {'integration.force_treatment': 'explicit'}),
               'improved Newmark, tangent (project default)': ('improved-newmark', {})}
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))

    def orbit(integ, ov, spr):
        p = load_config('paper_rotor.yaml', ov or None)
        sim = Simulation(p, bearing=bearing, integrator=integ, steps_per_rev=spr,
                         initial_state='static')
        sim.advance(1)                                # compile outside the timing
        t1 = time.process_time()
        blk = sim.advance(revs * spr - 1)
        dt = time.process_time() - t1
        a = np.asarray(blk.q_dimless)[-show * spr:, :2]
        # 64 samples per revolution, aligned on the last step (a whole revolution)
        return a[::-1][::max(1, spr // 64)][::-1].copy(), dt / revs

    ref, t_rk = orbit('rk', {}, 256)
    size = float(np.ptp(ref, axis=0).max())
    ax[0].plot(ref[:, 0], ref[:, 1], 'k-', lw=1.6, label='RK (DOP853, rtol 1e-10)')
    errs = {}
    for name, (integ, ov) in schemes.items():
        for spr in spr_list:
            try:
                a, t_rev = orbit(integ, ov, spr)
            except Exception as exc:                     # divergence is a result here
                c.notes.append(f'{name} at {spr} steps/rev: {exc.__class__.__name__}')
                continue
            m = min(len(a), len(ref))
            err = float(np.sqrt(((a[-m:] - ref[-m:]) ** 2).sum(-1)).max()) / size
            errs[(name, spr)] = (err, t_rev)
            c.notes.append(f'{name} at {spr} steps/rev: max orbit deviation from RK '
                           f'{100 * err:.3g} % of the orbit size, {t_rev * 1e3:.2f} ms CPU per '
                           'revolution')
            if spr == spr_list[0]:
                ax[0].plot(a[:, 0], a[:, 1], lw=0.8, label=f'{name[:22]} {spr}')
    c.notes.append(f'RK (SciPy DOP853, rtol 1e-10, numba right-hand side, Python driver): '
                   f'{t_rk * 1e3:.2f} ms CPU per revolution')
    ax[0].set(xlabel='X', ylabel='Y', title=f'bearing A orbit, wbar = 1, {spr_list[0]} steps/rev')
    ax[0].invert_yaxis()
    ax[0].legend(fontsize=6)
    for name in schemes:
        xs = [s for (i, s) in errs if i == name]
        if xs:
            ax[1].loglog(xs, [100 * errs[(name, s)][0] for s in xs], 'o-', label=name)
    ax[1].axhline(1.0, color='grey', lw=0.5, ls=':')
    ax[1].set(xlabel='steps per revolution', ylabel='max deviation from RK [% orbit]')
    ax[1].legend(fontsize=6)
    for a in ax:
        a.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(out / 'fig06_07_integrators.png', dpi=80)
    plt.close(fig)
    c.figures.append('fig06_07_integrators.png')
    imp_n, pl_n = list(schemes)[:2]
    parts = []
    for spr in spr_list:
        a, b = errs.get((imp_n, spr)), errs.get((pl_n, spr))
        if a and b:
            parts.append(f'{spr}: {100 * a[0]:.2g} % vs {100 * b[0]:.2g} %')
    first_1pc = {n: min([s for (i, s), (e, _) in errs.items() if i == n and e <= 0.01],
                        default=None) for n in schemes}
    c.verdict = ('accuracy: improved vs plain Newmark deviation from RK at steps/rev '
                 + '; '.join(parts) + '. Steps/rev for 1 %: '
                 + ', '.join(f'{n} {v if v else "> " + str(spr_list[-1])}'
                             for n, v in first_1pc.items())
                 + f'. Speed: RK {t_rk * 1e3:.2f} ms/rev vs improved Newmark '
                 + (f'{errs[(imp_n, 256)][1] * 1e3:.2f} ms/rev at 256 steps/rev'
                    if (imp_n, 256) in errs else 'n/a')
                 + ' (compiled loop vs Python-driven solver; see the notes)')
    ok_acc = all(errs.get((imp_n, sp), (1, 0))[0] < errs.get((pl_n, sp), (0, 0))[0]
                 for sp in spr_list if (imp_n, sp) in errs and (pl_n, sp) in errs
                 and errs[(pl_n, sp)][0] < 0.5)
    c.summary = {'paper': 'not run (RK with the paper film is too slow; fast film used)',
                 'fast': ('improved Newmark closer to RK than plain Newmark at every stable '
                          'step count: ' + ('yes' if ok_acc else 'no') + '; '
                          + '; '.join(parts) + '; diverged: '
                          + (', '.join(f'{n.split(" (")[0]} at {sp}' for n in schemes
                                       for sp in spr_list if (n, sp) not in errs) or 'none')),
                 'option': f'"faster than RK": CPU {t_rk * 1e3:.1f} ms/rev (RK, Python driver) '
                 'vs ' + (f'{errs[(imp_n, 256)][1] * 1e3:.2f}' if (imp_n, 256) in errs else '?')
                 + ' ms/rev (compiled Newmark, 256 steps/rev); equal work per revolution in '
                 'force evaluations (docs/ROTOR.md), so not an algorithmic advantage'}
    c.notes.append('The paper\'s verification rotor (sigma = 0.2662, k = 4.3) is not in this '
                   'project\'s configs; this comparison uses the paper rotor at wbar = 1 with '
                   'the fast bearing. docs/ROTOR.md compares force evaluations per revolution '
                   '(the algorithmic cost), which the CPU time here does not isolate.')
    return [c]


def section_bearing(st, out):
    c = Claim('bearing', 'Figs. 4-5', 'analytic oil-film force agrees well with the FDM, the '
              'infinitely long bearing is far off; the analytic method is faster than the FDM', {})
    try:
        mod = importlib.import_module('rod_rotor_sim.tools.bearing_figures')
    except ModuleNotFoundError:
        c.verdict = 'not evaluated: rod_rotor_sim.tools.bearing_figures is not in this build'
        return [c]
    paths = mod.write_figures(out, quick=st.quick)
    c.figures += [Path(p).name for p in paths]
    nums = getattr(mod, 'LAST_NUMBERS', {})
    errs = nums.get('errors_vs_fdm', {})
    for k, v in errs.items():
        c.notes.append(f'{k} vs FDM over theta (Fig. 4 state): |F| error '
                       f'{100 * v["min_mag_err"]:+.0f} .. {100 * v["max_mag_err"]:+.0f} %, '
                       f'direction up to {v["max_angle_err_deg"]:.0f} deg')
    t = nums.get('us_per_eval', {})
    if t:
        c.notes.append('time per evaluation [us]: ' + ', '.join(f'{k} {v:.3g}'
                                                               for k, v in t.items()))
    ok_acc = 'paper' in errs and abs(errs['paper']['min_mag_err']) < 0.05 and \
        abs(errs['paper']['max_mag_err']) < 0.05
    faster = bool(t) and t.get('paper', 1e9) < t.get('fdm', 0)
    long_off = 'long' in errs and max(abs(errs['long']['min_mag_err']),
                                      abs(errs['long']['max_mag_err'])) > 0.3
    if 'paper' in errs and t:
        c.summary = {'paper': f'|F| {100 * errs["paper"]["min_mag_err"]:+.0f} .. '
                     f'{100 * errs["paper"]["max_mag_err"]:+.0f} % vs FDM, direction up to '
                     f'{errs["paper"]["max_angle_err_deg"]:.0f} deg; {t["paper"]:.3g} us vs FDM '
                     f'{t["fdm"]:.3g} us per evaluation',
                     'fast': (f'= FDM within {100 * errs["fast"]["max_vec_err"]:.2g} %; '
                              f'{t["fast"]:.3g} us' if 'fast' in errs else 'n/a'),
                     'option': 'accuracy: none (dynamic zone '
                     + (f'{100 * errs["paper (dynamic zone)"]["min_mag_err"]:+.0f} .. '
                        f'{100 * errs["paper (dynamic zone)"]["max_mag_err"]:+.0f} %'
                        if 'paper (dynamic zone)' in errs else 'n/a')
                     + '); "faster than FDM": reproduced by the paper model as printed'}
    c.verdict = (f'accuracy "agrees well": {"reproduced" if ok_acc else "NOT reproduced"} '
                 f'(paper model vs FDM |F| {100 * errs["paper"]["min_mag_err"]:+.0f} .. '
                 f'{100 * errs["paper"]["max_mag_err"]:+.0f} %); long bearing far off: '
                 f'{"yes" if long_off else "no"}; faster than FDM: '
                 f'{"reproduced" if faster else "not reproduced"}'
                 + (f' ({t["fdm"] / t["paper"]:.0f}x), but {t["paper"] / t["fast"]:.0f}x slower '
                    'than the tabulated FDM (`fast`)' if faster and 'fast' in t else '')
                 ) if 'paper' in errs else 'see the bearing figures'
    return [c]


# ------------------------------------------------------------------ report
PLANS = {'integral': plan_integral, 'speed': plan_speed, 'stiffness': plan_stiffness,
         'eccentricity': plan_eccentricity, 'contact': plan_contact}
BUILDS = {'integral': build_integral, 'speed': build_speed, 'stiffness': build_stiffness,
          'eccentricity': build_eccentricity, 'contact': build_contact}
DIRECT = {'bearing': section_bearing, 'integrator': section_integrator}


def _esc(text: str) -> str:
    """A table cell: pipes escaped."""
    return str(text).replace('|', '\\|')


def _cells(c: Claim, label: str) -> str:
    got = c.computed.get(label)
    if not got:
        return 'not run'
    hits = sum(1 for v, m in c.expected.items()
               if got.get(v, '').startswith(ABBREV.get(m, m)))
    return (f'{hits}/{len(c.expected)}: '
            + ', '.join(f'{v:g} {_short(got.get(v, "?"))}' for v in c.expected))


def _summary_cells(c: Claim) -> tuple[str, str, str]:
    if c.expected:
        full = [lab for lab, got in c.computed.items()
                if all(got.get(v, '').startswith(ABBREV.get(m, m))
                       for v, m in c.expected.items())]
        return (_cells(c, 'paper, shipped'), _cells(c, 'fast, shipped'),
                ', '.join(f'`{x}`' for x in full) if full else
                'none (' + c.verdict.split('; ', 1)[-1] + ')')
    s = c.summary or {}
    return (s.get('paper', 'see verdict'), s.get('fast', 'see verdict'),
            s.get('option', c.verdict))


def write_report(claims, out: Path, st: Settings, meta: dict, n_runs: int = 0) -> Path:
    cmd = meta.get('command') or ('rod-rotor-sim reproduce --out ' + str(out)
                                  + (' --quick' if st.quick else ''))
    wall = meta.get('total_wall_s', 0.0)
    lines = ['# Reproduction of Hei & Zheng (2021) with rod_rotor_sim', '',
             f'Generated by `{cmd}` (started {meta.get("date", "?")} UTC) in {wall / 60:.1f} min '
             f'wall time ({n_runs} continuation runs, 2 CPU cores shared with other jobs).', '']
    if meta.get('rendered_from'):
        lines += [f'Text and figures re-rendered from the saved runs `{meta["rendered_from"]}` '
                  '(`--from-runs`); the `bearing` and `integrator` sections, which keep no '
                  'saved runs, were recomputed.', '']
    lines += [f'Settings: {st.describe()}.', '']
    if st.quick:
        lines += ['**Quick mode**: coarse grids and short transients for CI. Verdicts are '
                  'indicative only; run without `--quick` for the evidence.', '']
    lines += [
        'How to read this report:',
        '- Rows `fast, <variant>` are dense continuation sweeps with the accurate `fast` '
        'bearing (tabulated converged FDM, docs/BEARING.md); rows `paper, <variant>` use the '
        'paper\'s own oil-film solution (config as shipped) only at the paper\'s sample values, '
        'continuing through those values alone (the `paper` model is ~30x slower). The '
        '`dynamic`/`gumbel` pressure zones exist only in the `paper` model.',
        '- Variants: ' + '; '.join(f'`{k}` = {v or "config as shipped"}'
                                   for k, v in VARIANTS.items()) + '.',
        '- Every run starts from the static equilibrium of its first point plus an '
        'antisymmetric disk offset of 1e-3 c (seed 0), then continues point to point '
        '(docs/ANALYSIS.md). Motion is classified at bearing A: Poincaré return test at 1 % of '
        'the orbit size, spectrum, 0-1 test; `rub(...)` = journal-wall contact, the regime in '
        'brackets. The sample-value figures show orbit, Poincaré map and spectrum; their '
        'titles give an independent cluster count and the 0.5X/1X ratio, and disagreements with '
        'the label are listed as "classifier cross-check". A `?` after a label: confidence '
        '< 0.6 (the return test passed while the clusters drift, or lines off the k/n grid).',
        '',
        '', '## Summary', '',
        '| claim (paper) | `paper` model, shipped config | `fast` model, shipped config | '
        'documented option that reproduces it |', '|---|---|---|---|']
    for c in claims:
        pm, fm, opt = (_esc(x) for x in _summary_cells(c))
        lines.append(f'| **{c.figure}** {c.statement} | {pm} | {fm} | {opt} |')
    lines += ['', 'Verdicts per claim:', '', '| claim | verdict |', '|---|---|']
    for c in claims:
        lines.append(f'| {c.figure} | {_esc(c.verdict)} |')
    lines.append('')
    for c in claims:
        lines += [f'## {c.figure}: {c.key}', '', f'Paper: {c.statement}.', '',
                  f'**Verdict: {c.verdict}.**', '']
        if c.expected and c.computed:
            vals = list(c.expected)
            lines.append('| model, variant | ' + ' | '.join(f'{v:g} (paper {c.expected[v]})'
                                                            for v in vals) + ' |')
            lines.append('|---' * (len(vals) + 1) + '|')
            for var, got in c.computed.items():
                lines.append(f'| {var} | ' + ' | '.join(_short(got.get(v, '?'))
                                                       for v in vals) + ' |')
            lines.append('')
        lines += [f'- {n}' for n in c.notes]
        if c.figures:
            lines += ['', 'Figures: ' + ', '.join(f'[{f}]({f})' for f in c.figures)]
            lines += [''] + [f'![{f}]({f})' for f in c.figures if f.endswith('.png')]
        lines.append('')
    path = out / 'REPRODUCTION.md'
    path.write_text('\n'.join(lines))
    return path


def reproduce(out_dir, quick: bool = False, only=None, settings: Settings | None = None,
              log=print, command: str | None = None,
              runs=None) -> tuple[Path, list[Claim]]:
    """Run the sections (all by default) and write the PNGs and ``REPRODUCTION.md``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    st = settings or (Settings.quick_settings() if quick else Settings())
    only = tuple(only or SECTIONS)
    unknown = set(only) - set(SECTIONS)
    if unknown:
        raise ValueError(f'unknown sections {sorted(unknown)}; choose from {SECTIONS}')
    t0 = time.perf_counter()
    jobs = [j for name in SECTIONS if name in only and name in PLANS for j in PLANS[name](st)]
    log(f'reproduce: {len(jobs)} continuation runs on {st.workers} worker(s)')
    import pickle
    meta = {'command': command, 'date': _dt.datetime.now().isoformat(timespec='minutes')}
    if runs is not None:                               # re-render the report from saved runs
        with open(runs, 'rb') as fh:
            saved = pickle.load(fh)
        if 'runs' not in saved:                        # bare {key: records}
            saved = {'runs': saved, 'meta': {}}
        res = {j.key: saved['runs'][j.key] for j in jobs}
        meta = dict(saved['meta'], rendered_from=str(runs))
    else:
        res = run_jobs(jobs, st, log=log) if jobs else {}
        meta['runs_wall_s'] = time.perf_counter() - t0
    log(f'reproduce: runs done in {time.perf_counter() - t0:.0f} s')
    if res and runs is None:
        with open(out / 'runs.pkl', 'wb') as fh:       # every record, for inspection
            pickle.dump({'runs': res, 'meta': meta}, fh)
    claims: list[Claim] = []
    for name in SECTIONS:
        if name not in only:
            continue
        t1 = time.perf_counter()
        claims += DIRECT[name](st, out) if name in DIRECT else BUILDS[name](st, res, out)
        log(f'reproduce: {name} done in {time.perf_counter() - t1:.0f} s')
    if runs is None:
        meta['total_wall_s'] = time.perf_counter() - t0
        if res:
            with open(out / 'runs.pkl', 'wb') as fh:
                pickle.dump({'runs': res, 'meta': meta}, fh)
    path = write_report(claims, out, st, meta, len(jobs))
    return path, claims
