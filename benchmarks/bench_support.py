"""Cost per step of the bearing pedestals (``support.model: pedestal``, docs/MODEL.md 14)
against the rigid supports, measured in the same run.

Run: ``python -m benchmarks.bench_support [--quick]``.  Each round runs the rigid rotor right
before each pedestal variant (pairs, so that load changes between pairs cancel); the ratio is
the median over the rounds of (CPU time per step, pedestal)/(CPU time per step, rigid) with the
quartiles beside it, for ``Simulation.advance`` (what a caller pays: the compiled loop and the
block's arrays) and for the compiled loop alone (``_kernels.run_block`` and
``_kernels_ped.run_block_ped``).  Settings: the shipped defaults (fast film, tangent, 120
steps/rev), wbar 1.18, kernels loaded first.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from rod_rotor_sim.params import load_config
from rod_rotor_sim.rotor import Simulation

CFG = 'config/paper_rotor.yaml'
#: the support variants benchmarked against rigid supports
VARIANTS = {
    'pedestal (defaults: 100 kg, 1e8 N/m)': {'support.model': 'pedestal'},
    'pedestal, hold-down tight (k_c 2e8, gap 0)': {
        'support.model': 'pedestal', 'support.looseness_stiffness': 2e8},
    'looseness scenario, 60 um free play (1800 rpm)': {
        'support.model': 'pedestal', 'support.stiffness_x': 5e6, 'support.stiffness_y': 5e6,
        'support.damping_x': 1e3, 'support.damping_y': 1e3, 'support.looseness_stiffness': 2e8,
        'support.looseness_gap': 6e-5, 'speed_rpm': 1800.0},
}


def _sim(params, warm_revs=50):
    sim = Simulation(params, initial_state='static')
    sim.advance(warm_revs * sim.steps_per_rev)         # past the start transient
    return sim


def _advance_cost(sim, n):
    t0 = time.process_time()
    sim.advance(n)
    return (time.process_time() - t0) / n


def _kernel_cost(sim, n):
    sim._alloc(n)
    t0 = time.process_time()
    sim._run(n, 0, n)
    return (time.process_time() - t0) / n


def support(quick=False, rounds=9):
    """Print and return {variant: (advance ratio, kernel ratio)} (medians over the rounds)."""
    revs = 100 if quick else 300
    base = load_config(CFG)
    rpm = Simulation(base).scales.rpm_from_wbar(1.18)
    rows = []
    for name, upd in VARIANTS.items():
        p = base.with_updates({'speed_rpm': rpm, **upd})
        rigid = _sim(p.with_updates({'support.model': 'rigid'}))
        rows.append((name, rigid, _sim(p)))
    n = revs * rows[0][1].steps_per_rev
    res = {name: ([], [], []) for name, _, _ in rows}
    for _ in range(rounds):
        for name, rigid, ped in rows:
            adv, ker, us = res[name]
            a_r, a_p = _advance_cost(rigid, n), _advance_cost(ped, n)
            k_r, k_p = _kernel_cost(rigid, n), _kernel_cost(ped, n)
            adv.append(a_p / a_r)
            ker.append(k_p / k_r)
            us.append((a_r * 1e6, a_p * 1e6))
    print(f'\n== bearing supports: cost per step vs rigid supports, {n} steps per run, '
          f'{rounds} rounds of (rigid, pedestal) pairs, CPU time (process_time)')
    print('| variant | us/step rigid, pedestal (median) | advance: ratio (quartiles) | '
          'compiled loop: ratio (quartiles) | step control |')
    print('|---|---|---|---|---|')
    out = {}
    for name, rigid, ped in rows:
        adv, ker, us = (np.array(x) for x in res[name])
        qa = np.percentile(adv, [25, 50, 75])
        qk = np.percentile(ker, [25, 50, 75])
        sc = ped.step_control
        out[name] = (qa[1], qk[1])
        print(f'| {name} | {np.median(us[:, 0]):.2f}, {np.median(us[:, 1]):.2f} | '
              f'{qa[1]:.3f} ({qa[0]:.3f}-{qa[2]:.3f}) | {qk[1]:.3f} ({qk[0]:.3f}-{qk[2]:.3f}) '
              f'| {sc["refined_steps"]} refined, peak {sc["peak_substeps"]} |', flush=True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='shorter runs')
    args = ap.parse_args(argv)
    support(args.quick)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
