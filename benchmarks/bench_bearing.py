"""Bearing benchmark: FDM vs Raimondi & Boyd, FDM grid convergence, fast vs converged FDM,
paper vs FDM, and time per evaluation relative to the ``short`` closed form (same run).

    nice python -m benchmarks.bench_bearing [--quick]
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

RB = Path(__file__).resolve().parents[1] / 'test' / 'data' / 'raimondi_boyd_LD1.csv'


def _state(eps, th, vr, vt):
    er = np.array([math.sin(th), math.cos(th)])
    et = np.array([math.cos(th), -math.sin(th)])
    return (*(eps * er), *(vr * er + vt * et))


def _cmp(ref, got):
    ref, got = np.asarray(ref), np.asarray(got)
    mag = np.hypot(*ref)
    dang = math.degrees(math.remainder(math.atan2(got[0], got[1]) - math.atan2(ref[0], ref[1]),
                                       2 * math.pi))
    return np.hypot(*got) / mag - 1.0, dang


def raimondi_boyd():
    from rod_rotor_sim.bearing.fdm import fdm_rt
    print('\n-- FDM (default grid 180x24) vs Raimondi & Boyd, L/D = 1 --')
    rows = np.genfromtxt(RB, delimiter=',', comments='#', skip_header=4)
    print(f"{'eps':>5} {'S_ref':>8} | {'inlet dS%':>9} {'datt':>6} | "
          f"{'periodic dS%':>12} {'datt':>6}")
    worst = {'inlet': [0, 0], 'periodic': [0, 0]}
    for ld, e, S, att in rows:
        line = f'{e:5.2f} {S:8.5f} |'
        for film in ('inlet', 'periodic'):
            fr, ft = fdm_rt(e, 0.0, 0.0, ld, film=film)
            ds = 100 * (1 / (math.pi * math.hypot(fr, ft)) / S - 1)
            da = math.degrees(math.atan2(-ft, fr)) - att
            worst[film] = [max(worst[film][0], abs(ds)), max(worst[film][1], abs(da))]
            line += f' {ds:+9.2f} {da:+6.2f} |' if film == 'inlet' else f' {ds:+12.2f} {da:+6.2f}'
        print(line)
    for film, (ds, da) in worst.items():
        print(f'worst {film}: |dS| {ds:.2f} %, |datt| {da:.2f} deg')


def convergence(quick):
    from rod_rotor_sim.bearing.fdm import fdm_rt
    print('\n-- FDM grid convergence (periodic film): |F| and angle vs the finest grid --')
    grids = [(90, 12), (180, 24), (360, 48)] + ([] if quick else [(720, 96)])
    states = [(0.1, 0.0, 0.0, 1.0), (0.5, 0.0, 0.0, 1.0), (0.9, 0.0, 0.0, 1.0),
              (0.5, 0.2, 0.1, 1.0), (0.8, -0.3, 0.3, 0.25), (0.95, 0.4, -0.2, 1.5)]
    for e, vr, vt, ld in states:
        res = [fdm_rt(e, vr, vt, ld, n_phi=n, n_lam=m) for n, m in grids]
        ref = res[-1]
        parts = []
        for (n, m), r in zip(grids[:-1], res[:-1]):
            dm = math.hypot(*r) / math.hypot(*ref) - 1
            da = math.degrees(math.remainder(math.atan2(*r) - math.atan2(*ref), 2 * math.pi))
            parts.append(f'{n}x{m}: {100 * dm:+.3f}% {da:+.3f}deg')
        print(f"eps {e:.2f} eps' {vr:+.2f} eps th' {vt:+.2f} L/D {ld:4.2f} | " + ' | '.join(parts))


def random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(0.05, 0.95), rng.uniform(-math.pi, math.pi), rng.uniform(-0.5, 0.5),
             rng.uniform(-0.5, 0.5), rng.uniform(0.25, 1.5)) for _ in range(n)]


def fast_vs_fdm(n):
    from rod_rotor_sim.bearing import film_force
    print(f'\n-- fast vs converged FDM (default grid) on {n} random states: eps 0.05-0.95, '
          "L/D 0.25-1.5, |eps'|, |eps th'| <= 0.5 --")
    for film in ('periodic', 'inlet'):
        dm, da = [], []
        for e, th, vr, vt, ld in random_states(n, seed=1 if film == 'periodic' else 2):
            s = _state(e, th, vr, vt)
            a, b = _cmp(film_force('fdm', *s, ld, film=film), film_force('fast', *s, ld,
                                                                         film=film))
            dm.append(abs(a))
            da.append(abs(b))
        print(f'{film:>8}: |F| error max {100 * max(dm):.3f} %, p95 '
              f'{100 * np.percentile(dm, 95):.3f} %; angle error max {max(da):.3f} deg')


def paper_vs_fdm(n):
    from rod_rotor_sim.bearing import film_force
    print('\n-- paper (i = 30) vs FDM (periodic) --')
    for film in ('periodic', 'inlet'):
        for ld in (1.0, 0.5):
            line = f'static L/D {ld} vs fdm {film}: '
            for e in (0.1, 0.3, 0.5, 0.7, 0.9):
                a, b = _cmp(film_force('fdm', 0, e, 0, 0, ld, film=film),
                            film_force('paper', 0, e, 0, 0, ld))
                line += f'eps {e}: {100 * a:+.1f}% {b:+.1f}deg; '
            print(line)
    for zone in ('paper', 'dynamic', 'gumbel'):
        dm, da = [], []
        for e, th, vr, vt, ld in random_states(n, seed=3):
            s = _state(e, th, vr, vt)
            a, b = _cmp(film_force('fdm', *s, ld), film_force('paper', *s, ld, zone=zone))
            dm.append(a)
            da.append(b)
        dm, da = np.array(dm), np.array(da)
        print(f'random squeeze states, zone {zone:>7}: |F| error median {100 * np.median(dm):+.1f}'
              f' %, range [{100 * dm.min():+.1f}, {100 * dm.max():+.1f}] %; angle error median '
              f'{np.median(da):+.1f}, range [{da.min():+.1f}, {da.max():+.1f}] deg')
    e, ld = 0.5, 1.0
    print('Fig. 4 state (eps 0.5, X\' 0.1, Y\' 0.2, L/D 1), theta sweep:')
    from rod_rotor_sim.analysis.bearing_figures import _errors, fig4_data
    th, data = fig4_data(37)
    for k, got in data.items():
        if k == 'fdm':
            continue
        v = _errors(data['fdm'], got)
        print(f'  {k:>22}: |F| err [{100 * v["min_mag_err"]:+.1f}, {100 * v["max_mag_err"]:+.1f}]'
              f' %, max angle err {v["max_angle_err_deg"]:.1f} deg')


def timing(quick):
    from rod_rotor_sim.bearing.timing import us_per_eval
    print('\n-- time per evaluation (kernels in a compiled loop, fdm per Python call) --')
    n = 20_000 if quick else 200_000
    base = us_per_eval('short', 1.0, n=n)
    print(f'baseline short: {base:.3f} us')
    for m in ('long', 'paper', 'fast', 'fdm'):
        t = us_per_eval(m, 1.0, n=n)
        print(f'{m:>6}: {t:10.3f} us = {t / base:9.1f} x short')


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    quick = '--quick' in argv
    timing(quick)
    raimondi_boyd()
    convergence(quick)
    fast_vs_fdm(40 if quick else 300)
    paper_vs_fdm(20 if quick else 100)


if __name__ == '__main__':
    main()
