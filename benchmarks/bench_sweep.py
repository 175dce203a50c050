"""Sweep throughput: the issue's 200-point speed sweep (300 transient + 100 sampled revolutions
per point, 256 steps/rev, `fast` bearing) on all local cores, against a one-worker baseline
measured in the same run on the first ``BASELINE_POINTS`` points.

    python -m benchmarks.bench_sweep [--points 200] [--baseline-points 16] [--workers N]

Prints wall time, integrated steps and steps/s of both, and the ratios.  The baseline runs in
this process (no Dask); its time includes the one-off JIT compilation that every worker process
also pays, so both numbers are what a user sees.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np


def _bearing() -> str:
    try:
        from rod_rotor_sim.bearing import make_kernel
        make_kernel('fast', 1.0)
        return 'fast'
    except Exception as exc:                 # table not generated in this checkout
        print(f'note: fast bearing unavailable ({exc}); using short')
        return 'short'


def _steps(records, spec) -> int:
    from rod_rotor_sim.analysis.sweep import chunk_layout, default_chunks
    spr = spec.steps_per_rev
    n = sum((r['transient_revs'] + spec.sample_revs) * spr for r in records)
    lay = chunk_layout(len(spec.values), spec.chunks or default_chunks(len(spec.values),
                                                                        spec.mode), spec.lead_in)
    lead = sum(r - a for a, r, _ in lay)      # lead-in points: computed, not reported
    return n + lead * (spec.transient_revs + spec.sample_revs) * spr


def main(argv=None) -> None:
    from rod_rotor_sim.analysis.sweep import SweepSpec, run_sweep
    ap = argparse.ArgumentParser(prog='bench_sweep')
    ap.add_argument('--points', type=int, default=200)
    ap.add_argument('--baseline-points', type=int, default=16)
    ap.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    args = ap.parse_args(argv if argv is not None else [])
    bearing = _bearing()
    common = dict(param='speed', bearing=bearing, transient_revs=300, sample_revs=100,
                  steps_per_rev=256)
    full = SweepSpec(values=np.linspace(0.9, 1.35, args.points).tolist(), **common)
    base = SweepSpec(values=full.values[:args.baseline_points], chunks=1, **common)

    t0 = time.perf_counter()
    rb = run_sweep(base, workers=1)
    tb = time.perf_counter() - t0
    sb = _steps(rb, base)
    t0 = time.perf_counter()
    rf = run_sweep(full, workers=args.workers)
    tf = time.perf_counter() - t0
    sf = _steps(rf, full)
    print(f'bearing={bearing}  cores={os.cpu_count()}  workers={args.workers}')
    print(f'baseline 1 worker : {len(rb):4d} points  {tb:7.1f} s  {sb:>11,d} steps  '
          f'{sb / tb:>10,.0f} steps/s')
    print(f'sweep {args.workers} workers : {len(rf):4d} points  {tf:7.1f} s  {sf:>11,d} steps  '
          f'{sf / tf:>10,.0f} steps/s')
    print(f'ratio steps/s (sweep / baseline)      : {(sf / tf) / (sb / tb):.2f}')
    print(f'baseline extrapolated to {len(rf)} points : {tb * sf / sb:.1f} s  -> speed-up '
          f'{tb * sf / sb / tf:.2f}x; target <= 60 s: {"met" if tf <= 60 else "NOT met"}')
    motions = {}
    for r in rf:
        m = r['stations'].get('bearing_a', {}).get('motion', r['status'][:8])
        motions[m] = motions.get(m, 0) + 1
    print('bearing_a motions:', motions)


if __name__ == '__main__':
    import sys
    main(sys.argv[1:])
