"""Sweep throughput: the issue's 200-point default speed sweep (wbar 0.9-1.35, 300 transient +
100 sampled revolutions per point, the config's default integrator settings and bearing) on all
local cores, against a one-worker in-process baseline measured in the same run.

    python -m benchmarks.bench_sweep [--points 200] [--baseline-points 16] [--workers N]
        [--steps-per-rev S] [--dask] [--cli]

Prints, for each executor: wall time, integrated steps, steps/s, and the worker CPU seconds per
10^6 steps (the per-worker rate, which machine load does not hide the way wall time does;
pool workers are measured with psutil as children of this process).  Rows:

* ``baseline``: ``workers=1`` in this process (kernels loaded beforehand);
* ``pool cold``: the local warm pool's first sweep (includes forking its workers);
* ``pool warm``: the same sweep again on the kept workers (what a second sweep costs);
* ``--dask``: a ``LocalCluster`` driven through ``--scheduler``'s code path (the former
  local executor), start/stop included;
* ``--cli``: the whole ``rod-rotor-sim bifurcation`` process (import, sweep, CSV) as a user
  runs it.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np


def _steps(records, spec, spr) -> int:
    from rod_rotor_sim.analysis.sweep import chunk_layout, default_chunks
    n = sum((r['transient_revs'] + spec.sample_revs) * spr for r in records)
    chunks = spec.chunks or default_chunks(len(spec.values), spec.mode)
    lay = chunk_layout(len(spec.values), chunks, spec.lead_in)
    lead = sum(r - a for a, r, _ in lay)      # lead-in points: computed, not reported
    return n + lead * (spec.transient_revs + spec.sample_revs) * spr


def _children_cpu() -> float:
    import psutil
    tot = 0.0
    for c in psutil.Process().children(recursive=True):
        try:
            t = c.cpu_times()
            tot += t.user + t.system
        except psutil.Error:
            pass
    return tot


def main(argv=None) -> None:
    from rod_rotor_sim.analysis import sweep
    from rod_rotor_sim.analysis.sweep import SweepSpec, run_sweep
    from rod_rotor_sim.params import load_config
    ap = argparse.ArgumentParser(prog='bench_sweep')
    ap.add_argument('--points', type=int, default=200)
    ap.add_argument('--baseline-points', type=int, default=16)
    ap.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    ap.add_argument('--steps-per-rev', type=int, default=None,
                    help='default: integration.steps_per_rev of the config')
    ap.add_argument('--dask', action='store_true', help='also a Dask LocalCluster row')
    ap.add_argument('--cli', action='store_true', help='also the whole bifurcation process')
    args = ap.parse_args(argv if argv is not None else [])
    base_cfg = load_config('paper_rotor.yaml')
    spr = args.steps_per_rev or int(base_cfg['integration.steps_per_rev'])
    bearing = base_cfg['bearing.model']
    common = dict(param='speed', transient_revs=300, sample_revs=100,
                  steps_per_rev=args.steps_per_rev)
    full = SweepSpec(values=np.linspace(0.9, 1.35, args.points).tolist(), **common)
    base = SweepSpec(values=full.values[:args.baseline_points], chunks=1, **common)
    print(f'bearing={bearing}  steps/rev={spr}  cores={os.cpu_count()}  '
          f'workers={args.workers}  load={os.getloadavg()[0]:.2f}')
    rows = []

    def row(name, t, steps, cpu):
        rows.append((name, t, steps, cpu))
        cps = f'{1e6 * cpu / steps:6.2f}' if cpu == cpu else '     -'
        print(f'{name:22s} {t:7.2f} s  {steps:>11,d} steps  {steps / t:>10,.0f} steps/s  '
              f'worker CPU {cps} s/10^6 steps', flush=True)

    run_sweep(SweepSpec(values=base.values[:1], chunks=1, **dict(common, transient_revs=1,
                                                                 sample_revs=4)), workers=1)
    t0, c0 = time.perf_counter(), time.process_time()
    rb = run_sweep(base, workers=1)
    row('baseline 1 worker', time.perf_counter() - t0, _steps(rb, base, spr),
        time.process_time() - c0)
    for label in ('pool cold', 'pool warm'):
        cc = _children_cpu() if label == 'pool warm' else 0.0
        t0 = time.perf_counter()
        rf = run_sweep(full, workers=args.workers)
        tf = time.perf_counter() - t0
        row(f'{label} {args.workers} workers', tf, _steps(rf, full, spr), _children_cpu() - cc)
    sweep.shutdown_pool()
    if args.dask:
        import logging

        from dask.distributed import Client, LocalCluster
        t0 = time.perf_counter()
        cl = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                          dashboard_address=None, worker_dashboard_address=None,
                          silence_logs=logging.ERROR)
        rd = run_sweep(full, scheduler=cl.scheduler_address)
        c2 = Client(cl)
        cpu = sum(c2.run(time.process_time).values())
        c2.close()
        for c in list(sweep._CLIENTS.values()):
            c.close()
        sweep._CLIENTS.clear()
        cl.close()
        row(f'dask LocalCluster {args.workers}w', time.perf_counter() - t0,
            _steps(rd, full, spr), cpu)
        assert rd == rf, 'dask and pool records differ'
    if args.cli:
        import tempfile
        with tempfile.TemporaryDirectory() as d:
            cmd = [sys.executable, '-m', 'rod_rotor_sim.cli', 'bifurcation', '--param', 'speed',
                   '--start', '0.9', '--stop', '1.35', '--num', str(args.points),
                   '--no-progress', '--out', os.path.join(d, 'bif.csv')]
            if args.steps_per_rev:
                cmd += ['--steps-per-rev', str(args.steps_per_rev)]
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            row('whole bifurcation CLI', time.perf_counter() - t0, _steps(rf, full, spr),
                float('nan'))
    (_, tb, sb, cb), (_, tc, sc, cpc), (_, tw, sw, cw) = rows[:3]
    print(f'per-worker CPU per step, pool warm / in-process baseline: '
          f'{(cw / sw) / (cb / sb):.2f};  steps/s pool warm / baseline: '
          f'{(sw / tw) / (sb / tb):.2f};  cold - warm (pool start + first-sweep extras): '
          f'{tc - tw:+.2f} s')
    print(f'{args.points}-point sweep: cold {tc:.1f} s, warm {tw:.1f} s; target <= 20 s: '
          f'{"met" if tc <= 20 else "NOT met"} (cold)')
    motions = {}
    for r in rf:
        m = r['stations'].get('bearing_a', {}).get('motion', r['status'][:8])
        motions[m] = motions.get(m, 0) + 1
    print('bearing_a motions:', motions)


if __name__ == '__main__':
    main(sys.argv[1:])
