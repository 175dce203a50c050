"""Data set throughput: cases of a shipped spec on one worker and on two, in one run.

    python -m benchmarks.bench_dataset [--spec cm_faults] [--per-class 3] [--mcap-spec smoke]
        [--full]

Runs the first ``--per-class`` cases of every class of ``--spec`` (the same cases each time,
arrays only) three ways: ``workers=1`` in this process (the baseline), a Dask LocalCluster of
one worker and one of two workers (start and stop included: what ``--workers N`` costs a
user), and prints per row: cases/s, simulated seconds per wall second, the worker CPU seconds
per case (what machine load does not hide the way wall time does), and the resident memory of
every worker process after its first and its last case (flat = no growth over the run; the
first case of a Dask run runs in this process, whose kernels the forked workers inherit).  Then
the ratio 2 workers vs 1 (cases/s), the cores the cases actually got (their CPU seconds per wall
second: on a shared machine other jobs take the rest), and the projection of the whole spec at
the 2-worker rate and at the in-process CPU per case on two idle cores.
``--full`` runs the whole ``--spec`` on two workers instead (cm_faults: ~10 CPU minutes).
``--mcap-spec`` also times that spec with ``--mcap`` on two workers (0 cases: skip).
"""
from __future__ import annotations

import rod_rotor_sim._threads  # noqa: F401,I100  one native thread, before numpy

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np


def _subset(spec_name: str, per_class: int | None, tmp: Path):
    import yaml

    from rod_rotor_sim.scenario import dataset as D
    path = D.find_spec(spec_name)
    doc = yaml.safe_load(path.read_text())
    if per_class:
        for c in doc['dataset']['classes'].values():
            c['cases'] = min(c.get('cases', 1), per_class)
        doc['dataset']['name'] = f'{doc["dataset"]["name"]}-sub{per_class}'
    sub = tmp / f'{doc["dataset"]["name"]}.yaml'
    sub.write_text(yaml.safe_dump(doc))
    return D.load_spec(sub)


def _row(name, spec, out, summary) -> dict:
    metas = [json.loads(p.read_text()) for p in sorted((out / 'cases').glob('case_*.json'))]
    cpu = [m.get('cpu_s', np.nan) for m in metas if m.get('status') == 'ok']
    per_pid: dict = {}
    for pid, rss in summary['rss_mb']:
        per_pid.setdefault(pid, []).append(rss)
    wall = summary['wall_s']
    r = {'name': name, 'cases': summary['ran'], 'wall_s': wall,
         'cases_per_s': summary['ran'] / wall, 'sim_per_wall': summary['sim_s'] / wall,
         'cpu_per_case': float(np.nanmean(cpu)) if cpu else np.nan,
         'cores': float(np.nansum(cpu)) / wall if cpu else np.nan,
         'mem': {pid: (v[0], v[-1], max(v)) for pid, v in per_pid.items()},
         'failed': len(summary.get('failed', []))}
    import os
    mem = '; '.join(f'{"this process " if pid == os.getpid() else ""}{a:.0f} -> {b:.0f} MB '
                    f'(max {c:.0f})' for pid, (a, b, c) in r['mem'].items())
    print(f'{name:22s} {r["cases"]:5d} cases {wall:7.1f} s wall {r["cases_per_s"]:6.2f} cases/s '
          f'{r["sim_per_wall"]:6.1f} sim s/wall s {r["cpu_per_case"]:6.3f} CPU s/case '
          f'{r["cores"]:4.2f} cores used  '
          f'memory per worker: {mem}' + (f'  ({r["failed"]} failed)' if r['failed'] else ''),
          flush=True)
    return r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--spec', default='cm_faults')
    ap.add_argument('--per-class', type=int, default=3)
    ap.add_argument('--full', action='store_true')
    ap.add_argument('--mcap-spec', default='')
    args = ap.parse_args(argv)
    from rod_rotor_sim.scenario import dataset as D
    quiet = dict(log=lambda m: None, tty=False, report_every=10**6)
    with tempfile.TemporaryDirectory(prefix='bench-dataset-') as tmp:
        tmp = Path(tmp)
        full = D.load_spec(args.spec)
        import os
        print(f'spec {args.spec}: {full.n_cases} cases of {full.duration_s:g} s simulated '
              f'(+ {full.warmup_s:g} s warm-up); load average {os.getloadavg()[0]:.1f} on '
              f'{os.cpu_count()} cores', flush=True)
        if args.full:
            out = tmp / 'full'
            _row('2 Dask workers (full)', full, out,
                 D.build(full, out, workers=2, **quiet))
            return 0
        spec = _subset(args.spec, args.per_class, tmp)
        # load the kernels here first: the in-process baseline is not charged for it
        D.run_case(spec.doc, D.sample_cases(spec)[0])
        rows = []
        for name, workers in (('1 worker, in-process', 1), ('1 Dask worker', 1),
                              ('2 Dask workers', 2)):
            out = tmp / name.replace(' ', '_').replace(',', '')
            if name.startswith('1 Dask'):
                client, cluster = D._client(1, None)     # a cluster of exactly one worker
                client.close()
                cluster.close()
                t0 = time.monotonic()
                summary = _dask_one(D, spec, out)
                summary['wall_s'] = time.monotonic() - t0
            else:
                summary = D.build(spec, out, workers=workers, **quiet)
            rows.append(_row(name, spec, out, summary))
        base, one, two = rows
        print(f'2 Dask workers vs 1 Dask worker: {two["cases_per_s"] / one["cases_per_s"]:.2f}x '
              f'cases/s; vs 1 in-process: {two["cases_per_s"] / base["cases_per_s"]:.2f}x; '
              f'CPU per case 2 workers / in-process: '
              f'{two["cpu_per_case"] / base["cpu_per_case"]:.2f}; cores the cases got: '
              f'{two["cores"]:.2f} vs {one["cores"]:.2f} (other jobs take the rest: the wall '
              'ratio is the cores ratio over the CPU-per-case ratio)')
        proj = full.n_cases / two['cases_per_s']
        print(f'projection: the whole {args.spec} ({full.n_cases} cases) at the 2-worker rate: '
              f'{proj / 60:.1f} min ({full.n_cases * (full.duration_s + full.warmup_s) / proj:.1f}'
              ' sim s per wall s); on an idle machine at the in-process CPU per case: '
              f'{full.n_cases * base["cpu_per_case"] / 2 / 60:.1f} min')
        if args.mcap_spec:
            ms = D.load_spec(args.mcap_spec)
            out = tmp / 'mcap'
            _row(f'{args.mcap_spec} --mcap, 2 w', ms, out,
                 D.build(ms, out, workers=2, mcap=True, **quiet))
    return 0


def _dask_one(D, spec, out):
    """``build`` on a LocalCluster of one worker (``--workers 1`` runs in-process)."""
    orig = D._client
    try:
        D._client = lambda workers, scheduler: orig(1, None)
        return D.build(spec, out, workers=2, log=lambda m: None, tty=False, report_every=10**6)
    finally:
        D._client = orig


if __name__ == '__main__':
    raise SystemExit(main())
