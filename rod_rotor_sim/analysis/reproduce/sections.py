"""The report's sections: for each, the jobs it needs (``plan_*``) and how its claims are built
from their records (``build_*``), plus the sections computed directly (bearing, integrator).
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .. import sweep
from ..bearing_figures import write_figures as write_bearing_figures
from .claims import (ECC_EXPECTED, FAST_SPEED_VARS, PAPER_SPEED_VARS, SPEED_EXPECTED,
                     STIFF_EXPECTED, Claim, crosscheck, disagreement, grid, motion_of,
                     route_summary, short_label, slug, verdict)
from .figures import bifurcation_panels, detail_figure, pyplot
from .jobs import Job, VARIANTS


def _plan_sweep(tag, param, start, stop, fixed, samples, fast_vars, paper_vars, st,
                keep_fast=('shipped', 'k44=2.0847e6'), section=''):
    jobs = []
    values = grid(start, stop, st.points, samples)
    for var in fast_vars:
        if st.variants and var not in st.variants:
            continue
        jobs.append(Job(f'{tag}|fast|{var}', param, values, {**VARIANTS[var], **fixed},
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
        got = {round(r['value'], 6): motion_of(r) for r in recs}
        claim.computed[label] = {v: got.get(round(v, 6), '?') for v in claim.expected}
        if label.startswith('fast'):
            claim.notes.append(f'`{label}` route ({len(recs)} points): {route_summary(recs)}')
        for r in recs:
            if r.get('series') is not None and r['status'] == 'ok':
                cc = crosscheck(r)
                m = r['stations']['bearing_a']
                flag = disagreement(m['motion'], m.get('underlying'), cc)
                if flag:
                    claim.notes.append(f'classifier cross-check, `{label}` at {symbol} = '
                                       f'{r["value"]:g}: label {short_label(motion_of(r))}, '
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
            png = out / f'{tag}_samples_{slug(label)}.png'
            detail_figure(recs, png, f'{claim.figure} at the paper\'s sample values, {label}',
                          symbol)
            claim.figures.append(png.name)
    claim.verdict, lines = verdict(claim.expected, claim.computed)
    claim.notes[:0] = lines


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
        seq = [short_label(motion_of(r)) for r in recs]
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
    values = grid(1.15, 1.30, max(4, int(st.points * 0.7)), (1.195, 1.24))
    for var in ('shipped', 'k44=2.0847e6'):
        if st.variants and var not in st.variants:
            continue
        for case, cov in CONTACT_CASES.items():
            for k in _contact_k(st):
                ov = {**VARIANTS[var], **cov,
                      **sweep.si_updates('contact-stiffness', k, base)}
                keep = (1.24,) if k in (min(_contact_k(st)), max(_contact_k(st))) else ()
                jobs.append(Job(f'contact|{var}|{case}|{k:g}', 'speed', values, ov, st.bearing,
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
    c3 = Claim('symmetry', 'docs/MODEL.md 7.2', 'does an antisymmetric perturbation make the '
               'joint '
               'terms kb/kR act, and does the Kb = KR sweep then change anything?', {})
    groups: dict[tuple, dict[float, list[dict]]] = {}
    for key, recs in res.items():
        parts = key.split('|')
        if parts[0] != 'contact' or len(parts) != 4:
            continue
        groups.setdefault((parts[1], parts[2]), {})[float(parts[3])] = recs
    changed = {}
    rub_any = {}
    plt = pyplot()
    fig, axs = plt.subplots(1, max(1, len(groups)), figsize=(3.4 * max(1, len(groups)), 3),
                            squeeze=False)
    for ax, ((var, case), byk) in zip(axs[0], sorted(groups.items())):
        routes = {k: route_summary(r) for k, r in sorted(byk.items())}
        for k, rt in routes.items():
            c.notes.append(f'`{var}`, unbalance {case}, K = {k:g}: {rt}')
        changed[(var, case)] = len(set(routes.values())) > 1
        ks = sorted(byk)
        ref = [motion_of(r) for r in byk[ks[0]]]
        ndiff = {k: sum(a != motion_of(r) for a, r in zip(ref, byk[k])) for k in ks[1:]}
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
                                grid(0.9, 1.35, st.points, ()), o, st.bearing))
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
                    m = motion_of(r, 'disk_1')
                    amp = r['stations']['disk_1']['amp_y'] if r['status'] == 'ok' else np.nan
                    got[(r['value'], lab)] = (m, amp)
                    c.notes.append(f'`{model}, {var}`, wbar {r["value"]:g}, {lab}: disk 1 '
                                   f'{short_label(m)}, Y amplitude {amp:.4g} c, max |O2-O1| '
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
                                 f'({short_label(r2[0])} vs {short_label(i2[0])})'))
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
    (explicit, 0 corrections), and the project's tangent default; CPU time per revolution.
    """
    c = Claim('integrator', 'Figs. 6-7', 'the improved Newmark method is close to Runge-Kutta '
              'where plain Newmark is not, and faster than Runge-Kutta', {})
    from rod_rotor_sim.params import load_config
    from rod_rotor_sim.rotor import Simulation
    revs, show = (12, 2) if st.quick else (40, 4)
    spr_list = (64, 256) if st.quick else (64, 128, 256, 512, 1024)
    bearing = st.bearing or 'fast'
    # the paper's two schemes literally: fixed steps (integration.step_control = fixed, D25);
    # the same explicit scheme with the project's step control beside them
    paper = {'integration.force_treatment': 'explicit', 'integration.step_control': 'fixed'}
    schemes = {'improved Newmark (paper: explicit, 1 corr., fixed step)':
               ('improved-newmark', paper),
               'plain Newmark (explicit, 0 corr., fixed step)': ('newmark', paper),
               'improved Newmark (explicit, 1 corr.), adaptive step control':
               ('improved-newmark', {'integration.force_treatment': 'explicit'}),
               'improved Newmark, tangent (project default)': ('improved-newmark', {})}
    plt = pyplot()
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
        orbit.step_control = sim.step_control if integ != 'rk' else None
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
            sc = orbit.step_control
            # the step control sub-steps hard steps (docs/ROTOR.md): then a row is not the
            # literal fixed-step scheme, and the report says how far it is not
            sub = (f'; step control: {sc["refined_steps"]} of {revs * spr} steps sub-stepped '
                   f'(up to {sc["peak_substeps"]}x, {sc["tangent_fallback_steps"]} with the '
                   'tangent treatment)' if sc and sc['refined_steps'] else
                   '; no step sub-stepped')
            c.notes.append(f'{name} at {spr} steps/rev: max orbit deviation from RK '
                           f'{100 * err:.3g} % of the orbit size, {t_rev * 1e3:.2f} ms CPU per '
                           'revolution' + sub)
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
    paths, nums = write_bearing_figures(out, quick=st.quick)
    c.figures += [Path(p).name for p in paths]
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


PLANS = {'integral': plan_integral, 'speed': plan_speed, 'stiffness': plan_stiffness,
         'eccentricity': plan_eccentricity, 'contact': plan_contact}
BUILDS = {'integral': build_integral, 'speed': build_speed, 'stiffness': build_stiffness,
          'eccentricity': build_eccentricity, 'contact': build_contact}
DIRECT = {'bearing': section_bearing, 'integrator': section_integrator}
