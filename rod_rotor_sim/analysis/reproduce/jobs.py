"""Reproduction jobs: the run settings, one continuation run per :class:`Job`, and a pool of
worker processes that runs them (the result does not depend on the worker count).
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

from ...params.vocabulary import DISPLACEMENT_STATIONS, SWING_STATIONS
from .. import sweep

SECTIONS = ('bearing', 'integrator', 'integral', 'speed', 'stiffness', 'eccentricity',
            'contact')

_E6 = {'shaft.k44': 2.0847e6}
SIGMA1 = 1.6627313222986537          # sigma at wbar = 1 (MODEL_DECISIONS #7); checked in tests

# Documented option sets (docs/MODEL_DECISIONS.md, docs/MODEL.md 7.1); 'shipped' = config as
# shipped.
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

STATIONS = ('bearing_a', 'disk_1', 'disk_2')   # stations every job analyses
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


def run_job(job: Job, st: Settings) -> list[dict]:
    """Exact serial continuation of ``job`` (:func:`.sweep.iter_points`); one record per value
    (sweep-record layout plus ``asym``, ``running_hz``, ``cpu_s`` and, for ``job.keep`` values,
    ``series``).
    """
    spec = sweep.SweepSpec(param=job.param, values=list(job.values), overrides=job.overrides,
                           stations=STATIONS, transient_revs=st.transient,
                           sample_revs=st.samples, steps_per_rev=st.spr, bearing=job.bearing,
                           start_factor=2.0, seed=job.seed, perturb=job.perturb, rel_tol=0.01)
    spr = st.spr
    keep = {round(float(v), 6) for v in job.keep}
    out = []
    points = sweep.iter_points(spec)
    while True:
        t_start = time.process_time()
        try:
            rec, blk, params = next(points)
        except StopIteration:
            break
        rec['running_hz'] = params['speed_rpm'] / 60.0
        if blk is None:
            rec.update({'status': rec['status'][:90], 'asym': float('nan')})
        else:
            d1, d2 = rec['stations']['disk_1'], rec['stations']['disk_2']
            rec['asym'] = float(np.hypot(np.subtract(d2['px'], d1['px']),
                                         np.subtract(d2['py'], d1['py'])).max())
            if round(rec['value'], 6) in keep:
                dec = max(1, spr // KEEP_SPR)
                n = KEEP_REVS * spr
                qd = np.asarray(blk.q_dimless)[-n::dec]
                q = np.asarray(blk.q)[-n::dec]
                cols = [i for s in ('bearing_a', 'disk_1', 'disk_2')
                        for i in DISPLACEMENT_STATIONS[s]]
                rec['series'] = {'angle': np.asarray(blk.angle)[-n::dec].copy(),
                                 'qd': qd[:, cols].copy(),
                                 'swing': q[:, list(SWING_STATIONS['disk_1'])].copy(),
                                 'spr': spr // dec}
        rec['cpu_s'] = time.process_time() - t_start
        out.append(rec)
    return out


def job_cost(job: Job) -> float:
    return len(job.values) * (30.0 if job.bearing == 'paper' else 1.0) * (
        3.0 if job.param == 'shaft-stiffness' else 1.0)


def run_jobs(jobs: list[Job], st: Settings, log=print) -> dict[str, list[dict]]:
    """Run every job (the largest first) on ``st.workers`` processes; ``{key: records}``."""
    jobs = sorted(jobs, key=job_cost, reverse=True)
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
                             initializer=sweep.worker_init) as ex:
        futs = {ex.submit(run_job, j, st): j.key for j in jobs}
        for k, f in enumerate(as_completed(futs), 1):
            res[futs[f]] = f.result()
            if k % 10 == 0 or k == len(jobs):
                log(f'reproduce: {k}/{len(jobs)} runs done ({time.perf_counter() - t0:.0f} s)')
    return res
