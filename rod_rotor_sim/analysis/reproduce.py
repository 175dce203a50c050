"""The paper's figure set and a claim-by-claim reproduction report.

:func:`reproduce` writes PNGs and ``REPRODUCTION.md`` into ``out_dir``.  Every claim of
docs/MODEL.md section 5 is computed with the paper's reading (the config ``paper_rotor.yaml``)
and with the documented variants of MODEL.md section 7.1 (:data:`VARIANTS`); the report says for
each claim which variant, if any, reproduces it, and shows the evidence (the motion classified
at every sample value).  The ``quick`` settings are for CI: coarse sweeps, short transients,
128 steps/rev; their verdicts are indicative only and the report says so.

Sections (``only=`` selects some): ``bearing`` (Figs. 4-5, delegated to
``rod_rotor_sim.tools.bearing_figures.write_figures`` when that module exists), ``integrator``
(Figs. 6-7), ``integral`` (Fig. 8), ``speed`` (Figs. 9-17), ``stiffness`` (Figs. 18-26),
``eccentricity`` (Figs. 27-32), ``contact`` (Figs. 33-34).
"""
from __future__ import annotations

import importlib
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import classify, poincare, spectra, sweep

SECTIONS = ('bearing', 'integrator', 'integral', 'speed', 'stiffness', 'eccentricity',
            'contact')

# Documented option sets (docs/MODEL.md 2.5 and 7.1); 'paper' is the config as shipped.
VARIANTS = {
    'paper': {},
    'k44=2.0847e6': {'shaft.k44': 2.0847e6},
    'K11=3.0': {'model.shaft_stiffness_k11': 3.0},
    'k44=e6,dynamic zone': {'shaft.k44': 2.0847e6, 'bearing.paper_zone': 'dynamic'},
    'k44=e6,sigma fixed': {'shaft.k44': 2.0847e6, 'model.sigma_mode': 'fixed'},
}
QUICK_VARIANTS = ('paper', 'k44=2.0847e6')

ABBREV = {'P1': 'period-1', 'P2': 'period-2', 'P4': 'period-4', 'P6': 'period-6',
          'QP': 'quasi-periodic', 'chaos': 'chaotic'}


@dataclass
class Settings:
    """Run lengths of one reproduction (revolutions, points per sweep, steps/rev)."""

    transient: int = 300
    samples: int = 100
    spr: int = 256
    points: int = 46
    workers: int | None = None
    bearing: str | None = None          # None: the config's bearing.model
    variants: tuple = tuple(VARIANTS)

    @classmethod
    def quick(cls) -> 'Settings':
        return cls(transient=80, samples=40, spr=128, points=8, workers=1,
                   variants=QUICK_VARIANTS)


@dataclass
class Claim:
    """One paper claim and what was computed for it."""

    key: str
    figure: str
    statement: str
    expected: dict = field(default_factory=dict)        # sample value -> expected motion
    computed: dict = field(default_factory=dict)        # variant -> {value: motion}
    notes: list = field(default_factory=list)
    verdict: str = 'not evaluated'
    figures: list = field(default_factory=list)


# ------------------------------------------------------------------ helpers
def _motion_of(rec: dict, station: str = 'bearing_a') -> str:
    if rec['status'] != 'ok':
        return 'diverged'
    s = rec['stations'][station]
    return s['motion'] + (f"({s['underlying']})" if s.get('underlying') else '')


def _sweep(param, values, overrides, st: Settings, stations=('bearing_a', 'disk_1')):
    spec = sweep.SweepSpec(param=param, values=[float(v) for v in values],
                           overrides=dict(overrides), stations=tuple(stations),
                           transient_revs=st.transient, sample_revs=st.samples,
                           steps_per_rev=st.spr, bearing=st.bearing)
    return sweep.run_sweep(spec, workers=st.workers)


def _grid(start, stop, st: Settings, samples=()):
    vals = set(np.round(np.linspace(start, stop, st.points), 6).tolist())
    vals |= {float(v) for v in samples}
    return sorted(vals)


def _verdict(expected: dict, computed: dict) -> tuple[str, list[str]]:
    """Per variant: number of sample values whose classified motion matches the paper."""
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


def run_point(overrides, st: Settings, revs_keep: int | None = None):
    """One settled point from the static start: returns a dict of copied arrays (last
    ``revs_keep`` sampled revolutions) and its classification at bearing A and disk 1."""
    from rod_rotor_sim.params import load_config
    from rod_rotor_sim.rotor import Simulation, SimulationDiverged
    p = load_config('paper_rotor.yaml', overrides)
    sim = sweep._probe(Simulation, p, st.bearing, st.spr)
    try:
        sim.advance(2 * st.transient * st.spr)
        blk = sim.advance(st.samples * st.spr)
    except SimulationDiverged as exc:
        return {'status': f'diverged: {exc}'}
    out = {'status': 'ok', 't': blk.t.copy(), 'angle': blk.angle.copy(), 'q': blk.q.copy(),
           'qd': blk.q_dimless.copy(), 'events': list(blk.events)}
    st_res, eps_max, contact = sweep.analyse_block(blk, ('bearing_a', 'disk_1'), st.spr, 0.01,
                                                   p['rub.clearance_ratio'],
                                                   p['bearing.clearance'])
    out.update({'stations': st_res, 'eps_max': eps_max, 'contact': contact,
                'running_hz': p['speed_rpm'] / 60.0})
    return out


# ------------------------------------------------------------------ figures
def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def detail_figure(pt: dict, path: Path, title: str, spr: int) -> None:
    """Time series, orbit, Poincaré map, spectrum (orders) and disk-1 swing angle of one point."""
    plt = _plt()
    fig, ax = plt.subplots(2, 3, figsize=(11, 6))
    if pt['status'] != 'ok':
        fig.text(0.5, 0.5, pt['status'][:120], ha='center')
        fig.savefig(path, dpi=100)
        plt.close(fig)
        return
    qd, ang = pt['qd'], pt['angle']
    n_show = min(len(ang), 20 * spr)
    rev = ang[-n_show:] / (2 * math.pi)
    for name, (ix, iy) in (('bearing A', (0, 1)), ('disk 1', (2, 3))):
        ax[0, 0].plot(rev, qd[-n_show:, iy], lw=0.7, label=name)
        ax[0, 1].plot(qd[:, ix], qd[:, iy], lw=0.4, label=name)
        px, py = poincare.from_angle(ang, qd[:, ix], qd[:, iy])
        ax[0, 2].plot(px, py, '.', ms=3, label=name)
    ax[0, 0].set(xlabel='revolutions', ylabel='Y (y/c)', title='time series')
    ax[0, 1].set(xlabel='X', ylabel='Y', title='orbit')
    ax[0, 2].set(xlabel='X', ylabel='Y', title='Poincaré map')
    ax[0, 0].legend(fontsize=7)
    fs = spr * pt['running_hz']
    for name, iy in (('bearing A', 1), ('disk 1', 3)):
        s = spectra.amplitude_spectrum(qd[:, iy], fs, running_hz=pt['running_hz'])
        sel = s.orders <= 3
        ax[1, 0].plot(s.orders[sel], s.amp[sel], lw=0.8, label=name)
    ax[1, 0].set(xlabel='order (x running speed)', ylabel='amplitude Y (/c)', title='spectrum')
    fsp = spectra.full_spectrum(qd[:, 0], qd[:, 1], fs, running_hz=pt['running_hz'])
    sel = np.abs(fsp.orders) <= 3
    ax[1, 1].plot(fsp.orders[sel], fsp.amp[sel], lw=0.8)
    ax[1, 1].set(xlabel='order (<0 reverse, >0 forward)', ylabel='radius (/c)',
                 title='full spectrum, bearing A')
    q = pt['q']
    ax[1, 2].plot(rev, q[-n_show:, 4] * 1e3, lw=0.7, label='theta_x')
    ax[1, 2].plot(rev, q[-n_show:, 5] * 1e3, lw=0.7, label='theta_y')
    ax[1, 2].set(xlabel='revolutions', ylabel='mrad', title='disk 1 swing angle')
    ax[1, 2].legend(fontsize=7)
    m = pt['stations']['bearing_a']
    fig.suptitle(f"{title}: bearing A {m['motion']} (conf {m['confidence']:.2f}), "
                 f"eps_max {pt['eps_max']:.2f}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


# ------------------------------------------------------------------ sections
def _sweep_claim(claim: Claim, param, start, stop, fixed, st: Settings, out: Path, stem: str,
                 detail_values=()):
    vals = _grid(start, stop, st, claim.expected)
    for var in st.variants:
        ov = dict(VARIANTS[var])
        ov.update(fixed)
        t0 = time.perf_counter()
        recs = _sweep(param, vals, ov, st)
        dt = time.perf_counter() - t0
        got = {}
        for r in recs:
            got[round(r['value'], 6)] = _motion_of(r)
        claim.computed[var] = {v: got.get(round(v, 6), '?') for v in claim.expected}
        route = ', '.join(f'{r["value"]:.3g}:{_short(_motion_of(r))}' for r in recs)
        claim.notes.append(f'`{var}` route ({len(recs)} points, {dt:.0f} s): {route}')
        png = out / f'{stem}_{_slug(var)}.png'
        sweep.plot_diagram(recs, png, param, ['bearing_a', 'disk_1'],
                           title=f'{claim.figure} {param} sweep, variant {var}')
        claim.figures.append(png.name)
    for v in detail_values:
        ov = dict(VARIANTS['paper'])
        ov.update(fixed)
        from rod_rotor_sim.params import load_config
        ov.update(sweep.si_updates(param, v, load_config('paper_rotor.yaml', ov)))
        pt = run_point(ov, st)
        png = out / f'{stem}_detail_{v:g}.png'
        detail_figure(pt, png, f'{claim.figure} {param} = {v:g} (paper variant)', st.spr)
        claim.figures.append(png.name)
    claim.verdict, lines = _verdict(claim.expected, claim.computed)
    claim.notes[:0] = lines


def _short(m: str) -> str:
    inv = {v: k for k, v in ABBREV.items()}
    for full, ab in inv.items():
        m = m.replace(full, ab)
    return m.replace('period-', 'P')


def _slug(s: str) -> str:
    return ''.join(c if c.isalnum() else '_' for c in s).strip('_')


def section_speed(st, out):
    c = Claim('speed', 'Figs. 9-17', 'speed sweep wbar 0.9 -> 1.35: P1 at 0.9, P2 (half-frequency '
              'whirl) at 1.1, P4 at 1.18, chaos at 1.26',
              {0.9: 'P1', 1.1: 'P2', 1.18: 'P4', 1.26: 'chaos'})
    _sweep_claim(c, 'speed', 0.9, 1.35, {}, st, out, 'fig09_speed',
                 detail_values=(0.9, 1.1, 1.18, 1.26))
    return [c]


def section_stiffness(st, out):
    c = Claim('stiffness', 'Figs. 18-26', 'shaft stiffness K 3.0 -> 6.0 at wbar = 1.18: 3.0 P4, '
              '3.5 P2, 3.8 P1, 4.3 QP, 4.5 P6, 4.7 QP, 6.0 P1',
              {3.0: 'P4', 3.5: 'P2', 3.8: 'P1', 4.3: 'QP', 4.5: 'P6', 4.7: 'QP', 6.0: 'P1'})
    st2 = replace(st, variants=tuple(v for v in st.variants if v != 'K11=3.0'))
    _sweep_claim(c, 'shaft-stiffness', 3.0, 6.0, _speed_ov(1.18), st2, out, 'fig18_stiffness',
                 detail_values=(3.0, 4.3) if st.points <= 10 else (3.0, 3.5, 3.8, 4.3, 4.5,
                                                                    4.7, 6.0))
    return [c]


def section_eccentricity(st, out):
    c = Claim('eccentricity', 'Figs. 27-32', 'eccentricity e/c 0.01 -> 0.47 at wbar = 1.18: 0.01 '
              'QP, 0.08 P1, 0.15 P2, 0.30 P4, 0.42 P2, 0.46 P1',
              {0.01: 'QP', 0.08: 'P1', 0.15: 'P2', 0.30: 'P4', 0.42: 'P2', 0.46: 'P1'})
    _sweep_claim(c, 'eccentricity', 0.01, 0.47, _speed_ov(1.18), st, out, 'fig27_eccentricity',
                 detail_values=(0.15, 0.30) if st.points <= 10 else (0.01, 0.08, 0.15, 0.30,
                                                                      0.42, 0.46))
    return [c]


def _speed_ov(wbar):
    from rod_rotor_sim.params import load_config
    return sweep.si_updates('speed', wbar, load_config('paper_rotor.yaml'))


def section_contact(st, out):
    claims = []
    kvals = (0.1, 0.7, 2.0, 20.0) if st.points > 10 else (0.1, 20.0)
    c = Claim('contact', 'Fig. 33', 'Kb = KR in {0.1, 0.7, 2, 20}: similar P1/P2/P4 below '
              'wbar 1.195, chaos from 1.195; the chaos window 1.25-1.29 shrinks as K grows',
              {})
    c2 = Claim('rub', 'Fig. 34', 'for Kb = KR = 0.1 the journal hits the bearing wall for wbar '
               '1.21-1.245 (sudden growth of the disk-1 swing angle at 1.24); the rub range '
               'shrinks as K grows and is gone at K = 20', {})
    from rod_rotor_sim.params import load_config
    base = load_config('paper_rotor.yaml')
    vals = _grid(1.15, 1.3, st, (1.24,))
    swing = {}
    for k in kvals:
        ov = sweep.si_updates('contact-stiffness', k, base)
        recs = _sweep('speed', vals, ov, st)
        route = ', '.join(f'{r["value"]:.3g}:{_short(_motion_of(r))}' for r in recs)
        c.notes.append(f'K = {k:g} (paper variant): {route}')
        rub = [r['value'] for r in recs if r['contact']]
        c2.notes.append(f'K = {k:g}: wall contact at wbar = '
                        f'{", ".join(f"{v:.3g}" for v in rub) or "none"}')
        swing[k] = [(r['value'], r['stations'].get('disk_1', {}).get('swing_max_rad', np.nan))
                    for r in recs]
        png = out / f'fig33_contact_K{k:g}.png'
        sweep.plot_diagram(recs, png, 'speed', ['bearing_a', 'disk_1'],
                           title=f'Fig. 33 speed sweep, Kb = KR = {k:g}')
        c.figures.append(png.name)
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for k, pts in swing.items():
        a = np.array(pts, dtype=float)
        ax.plot(a[:, 0], a[:, 1] * 1e3, 'o-', ms=3, label=f'K = {k:g}')
    ax.set(xlabel='wbar', ylabel='max disk-1 swing angle [mrad]', title='Fig. 34: swing angle')
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / 'fig34_swing.png', dpi=110)
    plt.close(fig)
    c2.figures.append('fig34_swing.png')
    # the claims are about differences between the K values: does K change anything at all?
    routes = [n.split(': ', 1)[1] for n in c.notes]
    same = all(r == routes[0] for r in routes)
    c.verdict = ('not reproduced: the route is identical for every K (the joint terms do not '
                 'act)' if same else 'K changes the route; compare the routes below with the paper')
    rubs = [n for n in c2.notes if not n.endswith('none')]
    c2.verdict = ('not reproduced: no wall contact near wbar 1.21-1.245' if not rubs else
                  'wall contact found; see which K below')
    claims += [c, c2]
    return claims


def section_integral(st, out):
    c = Claim('integral', 'Fig. 8', 'at wbar 1.0 both rod and integral rotor are periodic and the '
              'rod rotor amplitude is smaller; at 1.1 the rod rotor is periodic and the integral '
              'rotor is not ("rod fastening is more stable")', {})
    rows = []
    from rod_rotor_sim.params import load_config
    base = load_config('paper_rotor.yaml')
    res = {}
    for w in (1.0, 1.1):
        for label, ov in (('rod', {}),
                          ('integral kr_zero', {'model.rotor_type': 'integral'}),
                          ('integral rigid_joint', {'model.rotor_type': 'integral',
                                                    'model.integral_reading': 'rigid_joint'})):
            o = dict(ov)
            o.update(sweep.si_updates('speed', w, base))
            pt = run_point(o, st)
            if pt['status'] != 'ok':
                rows.append((w, label, 'diverged', float('nan')))
                continue
            m = pt['stations']['disk_1']
            amp = 0.5 * float(np.ptp(pt['qd'][:, 3]))
            rows.append((w, label, m['motion'], amp))
            res[(w, label)] = (m['motion'], amp)
            if label != 'integral rigid_joint':
                png = out / f'fig08_{_slug(label)}_{w:g}.png'
                detail_figure(pt, png, f'Fig. 8 {label}, wbar = {w:g}', st.spr)
                c.figures.append(png.name)
    for w, label, m, amp in rows:
        c.notes.append(f'wbar {w:g}, {label}: disk 1 {m}, Y amplitude {amp:.4g} c')
    ok = []
    try:
        rod1, int1 = res[(1.0, 'rod')], res[(1.0, 'integral kr_zero')]
        rod2, int2 = res[(1.1, 'rod')], res[(1.1, 'integral kr_zero')]
        ok.append(rod1[1] < int1[1])
        ok.append(rod2[0].startswith('period') and not int2[0].startswith('period'))
    except KeyError:
        pass
    c.verdict = ('reproduced (kr_zero reading)' if ok and all(ok) else
                 'not reproduced with the kr_zero reading' + (
                     f': amplitude smaller for rod = {ok[0]}, rod periodic & integral not at '
                     f'1.1 = {ok[1]}' if len(ok) == 2 else ''))
    return [c]


def section_integrator(st, out):
    c = Claim('integrator', 'Figs. 6-7', 'the improved Newmark method is close to Runge-Kutta '
              'where plain Newmark is not, and faster than Runge-Kutta', {})
    from rod_rotor_sim.params import load_config
    from rod_rotor_sim.rotor import Simulation
    p = load_config('paper_rotor.yaml')
    revs, show = (20, 3) if st.points <= 10 else (60, 5)
    spr_list = (64, 256) if st.points <= 10 else (64, 128, 256, 512)
    ref_spr = 256
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))

    def orbit(integ, spr):
        sim = Simulation(p, bearing=st.bearing, integrator=integ, steps_per_rev=spr,
                         initial_state='static')
        t0 = time.perf_counter()
        sim.advance(1)
        t1 = time.perf_counter()
        blk = sim.advance(revs * spr - 1)
        t2 = time.perf_counter()
        a = blk.q_dimless[-show * spr:, :2].copy()
        return a[::max(1, spr // 64)], (t2 - t1) / (revs * spr) * spr, t1 - t0

    ref, t_rk, _ = orbit('rk', ref_spr)
    ax[0].plot(ref[:, 0], ref[:, 1], 'k-', lw=1.5, label='RK (DOP853)')
    errs = {}
    for integ in ('improved-newmark', 'newmark'):
        for spr in spr_list:
            try:
                a, t_rev, _ = orbit(integ, spr)
            except Exception as exc:                     # divergence is a result here
                c.notes.append(f'{integ} at {spr} steps/rev: {exc.__class__.__name__}')
                continue
            # resample the orbit to the reference grid (64 points per revolution)
            err = float(np.sqrt(((a[-len(ref):] - ref[-len(a):]) ** 2).sum(-1)).max())
            errs[(integ, spr)] = (err, t_rev)
            c.notes.append(f'{integ} at {spr} steps/rev: max orbit deviation from RK '
                           f'{err:.3g} c, {t_rev * 1e3:.2f} ms per revolution')
            if spr == 256 or spr == spr_list[0]:
                ax[0].plot(a[:, 0], a[:, 1], lw=0.8, label=f'{integ} {spr}')
    c.notes.append(f'RK (SciPy DOP853, rtol 1e-10): {t_rk * 1e3:.2f} ms per revolution')
    ax[0].set(xlabel='X', ylabel='Y', title='bearing A orbit, wbar = 1 (paper config)')
    ax[0].legend(fontsize=7)
    for integ in ('improved-newmark', 'newmark'):
        xs = [s for (i, s) in errs if i == integ]
        ax[1].loglog(xs, [errs[(integ, s)][0] for s in xs], 'o-', label=integ)
    ax[1].set(xlabel='steps per revolution', ylabel='max deviation from RK (/c)')
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / 'fig06_07_integrators.png', dpi=110)
    plt.close(fig)
    c.figures.append('fig06_07_integrators.png')
    lo = spr_list[0]
    imp, pl = errs.get(('improved-newmark', lo)), errs.get(('newmark', lo))
    parts = []
    if imp and pl:
        parts.append(f'at {lo} steps/rev improved Newmark is '
                     f'{"closer to" if imp[0] < pl[0] else "not closer to"} RK than plain Newmark '
                     f'({imp[0]:.3g} vs {pl[0]:.3g} c)')
        fastest = min(v[1] for v in errs.values())
        parts.append(f'{"faster" if errs[("improved-newmark", 256)][1] < t_rk else "slower"} '
                     f'than RK at 256 steps/rev' if ('improved-newmark', 256) in errs else '')
    c.verdict = '; '.join(p for p in parts if p) or 'not evaluated'
    c.notes.append('The paper\'s own verification rotor (sigma = 0.2662) is not in this '
                   'project\'s configs; this comparison uses the paper rotor at wbar = 1.')
    return [c]


def section_bearing(st, out):
    c = Claim('bearing', 'Figs. 4-5', 'analytic oil-film force agrees well with the FDM, the '
              'infinitely long bearing is far off; the analytic method is faster than the FDM', {})
    try:
        mod = importlib.import_module('rod_rotor_sim.tools.bearing_figures')
    except ModuleNotFoundError:
        c.verdict = 'not evaluated: rod_rotor_sim.tools.bearing_figures is not in this build'
        return [c]
    before = set(out.iterdir())
    res = mod.write_figures(out, quick=st.points <= 10)
    c.figures += sorted(p.name for p in set(out.iterdir()) - before if p.suffix == '.png')
    if isinstance(res, dict):
        for k, v in res.items():
            c.notes.append(f'{k}: {v}')
    c.verdict = 'see the bearing figures and numbers (computed by the bearing module)'
    return [c]


# ------------------------------------------------------------------ report
def write_report(claims, out: Path, st: Settings, quick: bool, wall: float) -> Path:
    lines = ['# Reproduction of Hei & Zheng (2021) with rod_rotor_sim', '',
             f'Generated by `rod-rotor-sim reproduce{" --quick" if quick else ""}` in '
             f'{wall:.0f} s: {st.transient} transient + {st.samples} sampled revolutions per '
             f'point, {st.spr} steps/rev, {st.points} grid points per sweep (plus the paper\'s '
             f'sample values), bearing `{st.bearing or "config"}`, continuation sweeps.', '']
    if quick:
        lines += ['**Quick mode**: coarse grids and short transients for CI. Verdicts are '
                  'indicative; run without `--quick` for the evidence.', '']
    lines += ['Variants (docs/MODEL.md 2.5, 7.1): ' + '; '.join(
        f'`{k}` = {v or "config as shipped"}' for k, v in VARIANTS.items()
        if k in st.variants), '',
        'Classification: Poincaré return test with 1 % of the orbit size, spectrum, 0-1 test '
        '(docs/ANALYSIS.md); motion shown is bearing A.', '',
        '| claim | paper | verdict |', '|---|---|---|']
    for c in claims:
        lines.append(f'| {c.figure} | {c.statement} | {c.verdict} |')
    lines.append('')
    for c in claims:
        lines += [f'## {c.figure}: {c.key}', '', f'Paper: {c.statement}.', '',
                  f'**Verdict: {c.verdict}.**', '']
        if c.expected and c.computed:
            vals = list(c.expected)
            lines.append('| variant | ' + ' | '.join(f'{v:g} (paper {c.expected[v]})'
                                                     for v in vals) + ' |')
            lines.append('|---' * (len(vals) + 1) + '|')
            for var, got in c.computed.items():
                lines.append(f'| {var} | ' + ' | '.join(_short(got.get(v, '?'))
                                                       for v in vals) + ' |')
            lines.append('')
        lines += [f'- {n}' for n in c.notes]
        if c.figures:
            lines += ['', 'Figures: ' + ', '.join(f'[{f}]({f})' for f in c.figures)]
        lines.append('')
    path = out / 'REPRODUCTION.md'
    path.write_text('\n'.join(lines))
    return path


def reproduce(out_dir, quick: bool = False, only=None, settings: Settings | None = None,
              log=print) -> tuple[Path, list[Claim]]:
    """Run the sections (all by default) and write the PNGs and ``REPRODUCTION.md``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    st = settings or (Settings.quick() if quick else Settings())
    only = tuple(only or SECTIONS)
    unknown = set(only) - set(SECTIONS)
    if unknown:
        raise ValueError(f'unknown sections {sorted(unknown)}; choose from {SECTIONS}')
    claims: list[Claim] = []
    t0 = time.perf_counter()
    for name in SECTIONS:
        if name not in only:
            continue
        t1 = time.perf_counter()
        claims += globals()[f'section_{name}'](st, out)
        log(f'reproduce: {name} done in {time.perf_counter() - t1:.0f} s')
    path = write_report(claims, out, st, quick, time.perf_counter() - t0)
    return path, claims
