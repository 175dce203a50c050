"""Rotor integrator benchmark: start-up (cold vs warm numba cache), accuracy vs DOP853,
throughput per bearing model, streamed RSS.

Run: ``python -m benchmarks.bench_rotor [--quick] [--only defaults|faults|...]``.  All
numbers are measured in this process (start-up: in fresh child processes); throughputs are also
printed as ratios to a baseline run measured in the same process, so that machine load cancels
(throughput: short bearing, paper's explicit improved Newmark; defaults: the former default,
``fast`` tangent at 256 steps/rev; faults: the same rotor with every fault off).

``defaults``: the shipped default settings (config/paper_rotor.yaml as loaded: film, integrator,
force treatment, corrections, steps per revolution) next to the other treatments and film models
at the same steps per revolution: steps/s and revolutions/s (CPU time, wbar = 1.18, kernels
loaded first) and the journal-A orbit error against DOP853 at rtol 1e-10 with the same film
(the ``accuracy`` metric: revolutions 20-30 from the static state, max deviation / peak-to-peak)
at wbar = 0.95 and 1.6 (whip).
"""
from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from rod_rotor_sim.params import load_config
from rod_rotor_sim.rotor import Simulation

CFG = 'config/paper_rotor.yaml'
REVS = 30           # accuracy run: static start with unbalance, transient + orbit
TAIL = 10           # compare over the last TAIL revolutions
OUT_PER_REV = 8     # common comparison instants per revolution


def _rss_mb() -> float:
    with open('/proc/self/status') as fh:
        for line in fh:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


def _params(**upd):
    return load_config(CFG, upd)


def _run(params, bearing, integrator, spr, revs, **kw):
    sim = Simulation(params, bearing=bearing, integrator=integrator, steps_per_rev=spr,
                     initial_state='static', **kw)
    n = spr * revs
    t0 = time.process_time()
    b = sim.advance(n)
    cpu = time.process_time() - t0
    stride = spr // OUT_PER_REV
    q = b.q_dimless[stride - 1::stride, :].copy()
    _run.nfev_per_rev = sim.rk_nfev / revs
    return q, cpu


def accuracy(bearing='short', wbar=1.0, quick=False):
    """Steps/rev for 1 % of the journal orbit's peak-to-peak vs DOP853 (rtol 1e-10)."""
    p = _params()
    p = p.with_updates({'speed_rpm': Simulation(p, bearing='none').scales.rpm_from_wbar(wbar)})
    ref, cpu_ref = _run(p, bearing, 'rk', OUT_PER_REV, REVS, rk_method='DOP853', rtol=1e-10,
                        atol=1e-12)
    tail = slice(-TAIL * OUT_PER_REV, None)
    ppx = np.ptp(ref[tail, 0])
    ppy = np.ptp(ref[tail, 1])

    def err(q):
        return max(np.max(np.abs(q[tail, 0] - ref[tail, 0])) / ppx,
                   np.max(np.abs(q[tail, 1] - ref[tail, 1])) / ppy)

    print(f'\n== accuracy at wbar = {wbar}, bearing {bearing}: journal A orbit over revs '
          f'{REVS - TAIL}-{REVS}, p-p x {ppx:.4f} y {ppy:.4f} c; reference DOP853 rtol 1e-10 '
          f'({cpu_ref:.2f} s CPU)')
    sprs = [16, 24, 32, 48, 64, 96, 128, 192, 256, 384, 512, 768, 1024, 1536, 2048]
    if quick:
        sprs = [32, 64, 128, 256, 512, 1024]
    variants = [('improved-newmark', 'tangent', 1), ('improved-newmark', 'explicit', 1),
                ('newmark', 'tangent', 0), ('newmark', 'explicit', 0),
                ('improved-newmark', 'explicit', 3)]
    results = {}
    for integ, ft, nc in variants:
        pv = p.with_updates({'integration.force_treatment': ft, 'integration.corrections': nc})
        name = f'{integ}/{ft}/ncorr={nc}'
        # warm the compile for this bearing outside the timing
        try:
            _run(pv, bearing, integ, 256, 1)
        except Exception:
            pass
        row = []
        found = None
        for spr in sprs:
            try:
                q, cpu = _run(pv, bearing, integ, spr, REVS)
                e = err(q)
            except Exception:          # diverged: unstable at this step size
                e, cpu = math.inf, math.nan
            row.append(f'{spr}:{e:.2g}')
            if found is None and e <= 0.01:
                found = (spr, cpu, e)
                break
        results[name] = found
        evals = found[0] * (1 + nc) if found else 0      # force evaluations per revolution
        tag = (f'{found[0]} steps/rev = {evals} force evals/rev, {found[1]:.3f} s CPU '
               f'(err {found[2]:.3g})' if found else 'not reached')
        print(f'  {name:38s} 1 % at {tag}   [{" ".join(row)}]')
    for method in ('RK45', 'DOP853'):
        found = None
        row = []
        for rtol in (1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 1e-6):
            q, cpu = _run(p, bearing, 'rk', OUT_PER_REV, REVS, rk_method=method, rtol=rtol,
                          atol=rtol * 1e-3)
            e = err(q)
            row.append(f'{rtol:g}:{e:.2g}')
            if e <= 0.01:
                found = (rtol, cpu, e, _run.nfev_per_rev)
                break
        results[method] = found
        tag = (f'rtol {found[0]:g}, {found[1]:.3f} s CPU, {found[3]:.0f} rhs evals/rev '
               f'(err {found[2]:.3g})' if found else 'not reached')
        print(f'  {method + " (scipy, numba rhs)":38s} 1 % at {tag}   [{" ".join(row)}]')
    base = results.get('RK45')
    if base:
        print('  CPU time at 1 % relative to scipy RK45: ' + ', '.join(
            f'{k} {v[1] / base[1]:.2f}' for k, v in results.items() if v))
    return results


_START_CHILD = r"""
import time
t0 = time.perf_counter()
from rod_rotor_sim.params import load_config
from rod_rotor_sim.rotor import Simulation
t1 = time.perf_counter()
sim = Simulation(load_config('config/paper_rotor.yaml'), bearing=%r, steps_per_rev=256)
t2 = time.perf_counter()
sim.advance(256)
t3 = time.perf_counter()
print(t1 - t0, t3 - t2, t3 - t0)
"""


def startup(bearings=('fast', 'paper')):
    """Fresh processes: import, then the first ``Simulation.advance(256)`` -- with an empty numba
    cache (cold: everything compiles) and again with the cache the cold run wrote (warm).
    """
    print('\n== start-up of a fresh process (import; first Simulation.advance(256), incl. '
          'loading or compiling the kernels)')
    for bearing in bearings:
        with tempfile.TemporaryDirectory(prefix='bench_rotor_numba_') as cache:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            for label in ('cold', 'warm', 'warm'):
                out = subprocess.run([sys.executable, '-c', _START_CHILD % bearing], env=env,
                                     capture_output=True, text=True, check=True).stdout
                t_imp, t_adv, t_all = (float(x) for x in out.split())
                print(f'  {bearing:6s} {label}: import {t_imp:5.2f} s  first advance '
                      f'{t_adv:6.2f} s  total {t_all:6.2f} s')


def throughput(quick=False):
    """Steps per second at 256 steps/rev, wbar = 1.18, per bearing model; real-time factor."""
    p = _params()
    rpm = Simulation(p, bearing='none').scales.rpm_from_wbar(1.18)
    p = p.with_updates({'speed_rpm': rpm})
    steps_per_s_real = 256 * rpm / 60.0
    print(f'\n== throughput at wbar = 1.18 ({rpm:.0f} rpm, {rpm / 60:.1f} rev/s), 256 steps/rev:'
          f' real time = {steps_per_s_real:.0f} steps/s')
    cases = [('short', 'explicit'), ('short', 'tangent'), ('long', 'tangent'),
             ('fast', 'explicit'), ('fast', 'tangent'), ('paper', 'tangent'),
             ('paper', 'explicit')]
    base = None
    for bearing, ft in cases:
        pv = p.with_updates({'integration.force_treatment': ft})
        sim = Simulation(pv, bearing=bearing, steps_per_rev=256, initial_state='static')
        t0 = time.perf_counter()
        sim.advance(256)                   # first block: loads the cached kernels
        t_compile = time.perf_counter() - t0
        n = 2560 if bearing == 'paper' else (20000 if quick else 100000)
        t0 = time.perf_counter()
        sim.advance(n)
        rate = n / (time.perf_counter() - t0)
        if base is None:
            base = rate
        print(f'  {bearing:6s} {ft:9s} {rate:10.0f} steps/s  '
              f'real-time x{rate / steps_per_s_real:7.2f}'
              f'  ratio to baseline {rate / base:5.2f}  (first block {t_compile:.2f} s)')


def memory(n_total=1_000_000, block=10_000):
    """RSS over a streamed 10^6-step run with the fast bearing (blocks of 10^4 steps)."""
    sim = Simulation(_params(), bearing='fast', steps_per_rev=256, initial_state='static')
    sim.advance(block)
    rss = [_rss_mb()]
    t0 = time.perf_counter()
    for k in range(n_total // block):
        b = sim.advance(block)
        float(b.q[-1, 0])
        if k % 10 == 9:
            rss.append(_rss_mb())
    dt = time.perf_counter() - t0
    print(f'\n== memory: {n_total} steps streamed in blocks of {block} ({dt:.1f} s, '
          f'{n_total / dt:.0f} steps/s, {sim.revolutions:.0f} rev): RSS MB '
          + ' '.join(f'{r:.1f}' for r in rss)
          + f'  -> growth {rss[-1] - rss[1]:+.2f} MB after the first 10^5 steps')


def _rate(params, bearing, spr, revs):
    """(steps/s, revolutions/s) of CPU time at ``spr``, streamed in blocks as ``simulate``."""
    sim = Simulation(params, bearing=bearing, steps_per_rev=spr, initial_state='static')
    sim.advance(spr)                      # loads the cached kernels
    n = spr * revs
    t0 = time.process_time()
    done = 0
    while done < n:
        k = min(65536, n - done)
        sim.advance(k)
        done += k
    cpu = time.process_time() - t0
    return n / cpu, revs / cpu


def defaults(quick=False):
    """The default settings' throughput and accuracy next to the other treatments/models."""
    base_p = _params()
    dflt = Simulation(base_p)
    spr_d = dflt.steps_per_rev
    film_d = dflt.bearing
    ft_d = base_p['integration.force_treatment']
    sc = dflt.scales
    revs = 300 if quick else 1500
    print(f'\n== default settings ({CFG}: {film_d} film, {dflt.integrator}, {ft_d}, '
          f'{base_p["integration.corrections"]} correction(s), {spr_d} steps/rev) next to the '
          f'others; throughput at wbar 1.18 ({revs} rev, CPU s), orbit error vs DOP853 '
          f'rtol 1e-10 (same film) at wbar 0.95 / 1.6; ratios against the former default '
          f'(fast tangent 256 steps/rev) of this run')
    rows = [('former default (baseline)', 'fast', 'tangent', 256),
            ('**defaults**', film_d, ft_d, spr_d),
            ('fast explicit', 'fast', 'explicit', spr_d),
            ('short tangent', 'short', 'tangent', spr_d),
            ('short explicit', 'short', 'explicit', spr_d),
            ('long tangent', 'long', 'tangent', spr_d),
            ('paper tangent', 'paper', 'tangent', spr_d)]
    refs = {}

    def err(bearing, ft, spr, wbar):
        p = base_p.with_updates({'speed_rpm': sc.rpm_from_wbar(wbar)})
        if (bearing, wbar) not in refs:
            refs[bearing, wbar] = _run(p, bearing, 'rk', OUT_PER_REV, REVS,
                                       rk_method='DOP853', rtol=1e-10, atol=1e-12)[0]
        ref = refs[bearing, wbar]
        pv = p.with_updates({'integration.force_treatment': ft})
        try:
            q, _ = _run(pv, bearing, 'improved-newmark', spr, REVS)
        except Exception:                 # diverged
            return math.inf
        tail = slice(-TAIL * OUT_PER_REV, None)
        return max(np.max(np.abs(q[tail, k] - ref[tail, k])) / np.ptp(ref[tail, k])
                   for k in (0, 1))

    p118 = base_p.with_updates({'speed_rpm': sc.rpm_from_wbar(1.18)})
    print('| settings | film | treatment | steps/rev | steps/s | ratio | rev/s | ratio | '
          'error wbar 0.95 | error wbar 1.6 |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    base = None
    for name, bearing, ft, spr in rows:
        pv = p118.with_updates({'integration.force_treatment': ft})
        r = revs // 10 if bearing == 'paper' else revs
        steps_s, revs_s = _rate(pv, bearing, spr, r)
        if base is None:
            base = (steps_s, revs_s)
        skip_whip = bearing == 'paper' and quick
        e1 = err(bearing, ft, spr, 0.95)
        e2 = math.nan if skip_whip else err(bearing, ft, spr, 1.6)
        print(f'| {name} | {bearing} | {ft} | {spr} | {steps_s:,.0f} | {steps_s / base[0]:.2f} '
              f'| {revs_s:,.0f} | {revs_s / base[1]:.2f} | {100 * e1:.2f} % | '
              f'{100 * e2:.2f} % |', flush=True)


#: the rotor faults as benchmarked (docs/MODEL.md section 13), each on the paper rotor
FAULTS = {
    'shaft bow': {'bow.disk_1.magnitude': 2e-5, 'bow.disk_2.magnitude': 2e-5,
                  'bow.disk_1.angle_deg': 30.0, 'bow.disk_2.angle_deg': 30.0},
    'misalignment': {'misalignment.coupling_stiffness': 2e7, 'misalignment.stiffness_ratio': 0.5,
                     'misalignment.offset_y': -4e-4,
                     'misalignment.coupling_bending_stiffness': 4e6,
                     'misalignment.angle_y': 2e-4},
    'breathing open': {'breathing.model': 'open', 'breathing.stiffness_loss': 0.1},
    'breathing cosine': {'breathing.model': 'cosine', 'breathing.stiffness_loss': 0.1},
    'breathing switching': {'breathing.model': 'switching', 'breathing.stiffness_loss': 0.1},
}


def faults(quick=False, rounds=9):
    """Cost per step of each rotor fault on against the same rotor with every fault off:
    CPU steps/s at the default settings (wbar 1.18).  Each round runs the faults-off rotor
    right before each fault (pairs, so that load changes between pairs cancel); the ratio is
    the median over the rounds of (time per step on)/(time per step off), with the spread
    (quartiles) beside it.
    """
    revs = 100 if quick else 300
    base_p = _params()
    p = base_p.with_updates({'speed_rpm': Simulation(base_p).scales.rpm_from_wbar(1.18),
                             'shaft.damping_beta': 6e-5})
    rows = list(FAULTS.items())
    rows.append(('all five at once', {**FAULTS['shaft bow'], **FAULTS['misalignment'],
                                      **FAULTS['breathing switching']}))
    spr = Simulation(p).steps_per_rev
    ratios = {name: [] for name, _ in rows}
    rates = {name: [] for name, _ in rows}
    base_rates = []
    for _ in range(rounds):
        for name, upd in rows:
            off = _rate(p, None, spr, revs)[0]
            on = _rate(p.with_updates(upd), None, spr, revs)[0]
            ratios[name].append(off / on)
            rates[name].append(on)
            base_rates.append(off)
    print(f'\n== rotor faults: cost per step at wbar 1.18, {spr} steps/rev, {revs} rev per run, '
          f'{rounds} rounds of (faults off, fault on) pairs, CPU time; faults off: '
          f'{np.median(base_rates):,.0f} steps/s (median)')
    print('| fault | steps/s (median) | time per step vs off: median | quartiles |')
    print('|---|---|---|---|')
    out = {}
    for name, _ in rows:
        r = np.array(ratios[name])
        q1, med, q3 = np.percentile(r, [25, 50, 75])
        out[name] = med
        print(f'| {name} | {np.median(rates[name]):,.0f} | {med:.3f} | {q1:.3f}-{q3:.3f} |',
              flush=True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='fewer step sizes and shorter runs')
    ap.add_argument('--only', choices=('startup', 'defaults', 'accuracy', 'throughput',
                                       'memory', 'faults'),
                    default=None)
    args = ap.parse_args(argv)
    if args.only in (None, 'startup', 'throughput'):
        startup()
    if args.only in (None, 'throughput'):
        throughput(args.quick)
    if args.only in (None, 'defaults'):
        defaults(args.quick)
    if args.only in (None, 'accuracy'):
        accuracy(quick=args.quick)
    if args.only in (None, 'memory'):
        memory()
    if args.only in (None, 'faults'):
        faults(args.quick)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
