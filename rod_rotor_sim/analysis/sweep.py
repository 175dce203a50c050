"""Bifurcation sweeps of the rotor over one parameter, serial or on a Dask cluster.

Swept parameters (``--param``), in the paper's dimensionless units unless named otherwise:

=====================  ==========================================  ===========================
name                   meaning, unit                                applied how
=====================  ==========================================  ===========================
``speed``              wbar = omega sqrt(c/g) (paper's speed axis)  ``set_speed_rpm`` (step)
``speed-rpm``          shaft speed, rpm                             ``set_speed_rpm`` (step)
``eccentricity``       ebar = e/c of both disks                     ``set_unbalance``
``contact-stiffness``  Kb = KR (dimensionless, paper Fig. 33)       ``set_contact``
``shaft-stiffness``    K11 (``model.shaft_stiffness_k11``)          new ``Simulation`` from
                                                                    the previous state
any SCHEMA key         SI value of that parameter                   new ``Simulation``
=====================  ==========================================  ===========================

**Transient rule.**  Each point integrates ``transient_revs`` revolutions that are discarded, then
``sample_revs`` revolutions that are analysed.  A point started from the initial state (the first
point of a chunk, every point in ``restart`` mode, a point after a divergence) integrates
``start_factor * transient_revs`` revolutions first, because it starts farther from the attractor
than a continued point, whose previous state is already on a neighbouring attractor.

**Continuation and parallelism.**  ``mode='continuation'`` (the paper's sweeps: each point starts
from the final state of the previous point, so the diagram follows one branch and shows
hysteresis) is sequential by nature.  The sweep is therefore cut into ``chunks`` contiguous
pieces that run in parallel; inside a chunk the continuation is exact.  Chunk k > 0 starts
``lead_in`` points before its first value (those points are computed and dropped) so that its
first reported point is already continued along the branch.  ``chunks=1`` is the exact serial
continuation.  ``mode='restart'`` runs every point from the same initial state (no hysteresis;
shows coexisting attractors only by their basins).  The chunk layout depends only on the number of
points, ``chunks`` and ``lead_in`` -- never on the number of workers -- and the initial state
(including the symmetry-breaking perturbation drawn from ``seed``) is the same for every chunk, so
results are bit-identical for any worker count or scheduler.

**Initial state.**  The ``Simulation``'s default start for the point's parameters plus an
antisymmetric perturbation of the disks, ``perturb`` clearances in size with a direction from
``numpy.random.default_rng(seed)``: the model is mirror symmetric and both unbalances are in
phase, so without it the contact terms (which act on x_O2 - x_O1) never act (docs/MODEL.md 7.2).
"""
from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from .._threads import limit_native_threads
from ..params.vocabulary import (BEARING_STATIONS, DISPLACEMENT_STATIONS, SWING_STATIONS, XO1,
                                 XO2, YO1, YO2)
from . import classify, poincare

STATIONS = DISPLACEMENT_STATIONS
SWING = SWING_STATIONS
SWEEP_PARAMS = ('speed', 'speed-rpm', 'shaft-stiffness', 'eccentricity', 'contact-stiffness')
SPEC_SAMPLES_PER_REV = 32      # samples/rev of the continuous signal for the spectral evidence


@dataclass
class SweepSpec:
    """Everything that defines a sweep's result (the executor does not)."""

    param: str
    values: Sequence[float]
    config: str = 'paper_rotor.yaml'
    overrides: dict = field(default_factory=dict)      # --set key=value (SI, SCHEMA names)
    stations: tuple = ('bearing_a', 'disk_1')
    transient_revs: int = 300
    sample_revs: int = 100
    steps_per_rev: int | None = None                   # None: integration.steps_per_rev
    bearing: str | None = None                         # None: bearing.model
    mode: str = 'continuation'                         # or 'restart'
    chunks: int | None = None                          # None: default_chunks(...)
    lead_in: int = 2
    start_factor: float = 2.0
    seed: int = 0
    perturb: float = 1e-3                              # clearances
    rel_tol: float = 0.01


def default_chunks(n_points: int, mode: str) -> int:
    """Chunk count from the sweep alone (never from the worker count: determinism)."""
    if mode == 'restart':
        return max(1, min(n_points, math.ceil(n_points / 4)))
    return max(1, min(8, n_points // 10 or 1))


def chunk_layout(n_points: int, chunks: int, lead_in: int) -> list[tuple[int, int, int]]:
    """``[(first_computed, first_reported, stop), ...]`` for contiguous chunks."""
    chunks = max(1, min(chunks, n_points))
    edges = np.linspace(0, n_points, chunks + 1).round().astype(int)
    out = []
    for k in range(chunks):
        a, b = int(edges[k]), int(edges[k + 1])
        out.append((max(0, a - lead_in) if k else a, a, b))
    return out


# ------------------------------------------------------------------------ applying a parameter
def si_updates(param: str, value: float, params) -> dict[str, Any]:
    """SI parameter updates (SCHEMA names) that set ``param`` to ``value``."""
    from rod_rotor_sim.params import SCHEMA, to_dimensionless
    if param == 'speed':
        return {'speed_rpm': to_dimensionless(params).scales.rpm_from_wbar(value)}
    if param == 'speed-rpm':
        return {'speed_rpm': float(value)}
    if param == 'shaft-stiffness':
        return {'model.shaft_stiffness_k11': float(value)}
    if param == 'eccentricity':
        c = params['bearing.clearance']
        return {'unbalance.disk_1.eccentricity': value * c,
                'unbalance.disk_2.eccentricity': value * c}
    if param == 'contact-stiffness':
        sc = to_dimensionless(params).scales
        return {'contact.kb': value * sc.force / sc.clearance,
                'contact.kr': value * sc.force / sc.clearance ** 3}
    if param in SCHEMA:
        return {param: value}
    raise ValueError(f'unknown sweep parameter {param!r}: use one of {SWEEP_PARAMS} '
                     'or a parameter name from params.SCHEMA')


def _apply_runtime(sim, param: str, upd: dict) -> bool:
    """Apply the update to a running Simulation if the API allows it; False otherwise."""
    if param in ('speed', 'speed-rpm'):
        sim.set_speed_rpm(upd['speed_rpm'], 0.0)
        return True
    if param == 'eccentricity':
        for j in (1, 2):
            sim.set_unbalance(j, eccentricity_m=upd[f'unbalance.disk_{j}.eccentricity'])
        return True
    if param == 'contact-stiffness':
        sim.set_contact(kb_si=upd['contact.kb'], kr_si=upd['contact.kr'])
        return True
    return False


# ------------------------------------------------------------------------ one chunk
def _initial_state(sim, perturb: float, seed: int):
    q, qd = (np.array(a, dtype=float, copy=True) for a in sim.state)
    if perturb > 0:
        d = np.random.default_rng(seed).standard_normal(2)
        d *= perturb / max(np.linalg.norm(d), 1e-300)
        # antisymmetric disk displacement: O1 moves by +d, O2 by -d (dimensionless X/c)
        q[[XO1, YO1]] += d
        q[[XO2, YO2]] -= d
    return q, qd


def _probe(Simulation, params, bearing, spr):
    # gravity equilibrium at the point's speed; the centred start if that does not converge
    try:
        return Simulation(params, bearing=bearing, steps_per_rev=spr, initial_state='static')
    except RuntimeError:
        return Simulation(params, bearing=bearing, steps_per_rev=spr)


def analyse_block(blk, stations, spr: int, rel_tol: float, rub_eps: float, clearance: float):
    """Poincaré points, classification and amplitudes of one sampled block, per station."""
    angle = np.asarray(blk.angle)
    qd = np.asarray(blk.q_dimless)
    q = np.asarray(blk.q)
    contact = bool([e for e in getattr(blk, 'events', []) or []])
    eps = np.max([np.hypot(qd[:, ix], qd[:, iy]) for ix, iy in BEARING_STATIONS.values()], axis=0)
    eps_max = float(eps.max())
    contact = contact or eps_max >= rub_eps
    dec = max(1, spr // SPEC_SAMPLES_PER_REV)
    out = {}
    for st in stations:
        ix, iy = STATIONS[st]
        px, py = poincare.from_angle(angle, qd[:, ix], qd[:, iy])
        ys = qd[::dec, iy]
        cls = classify.classify_motion(np.c_[px, py], x=ys, fs=spr / dec, running_hz=1.0,
                                       contact=contact, rel_tol=rel_tol,
                                       orbit_size=float(max(np.ptp(qd[:, ix]),
                                                            np.ptp(qd[:, iy]))))
        rec = {'px': px.tolist(), 'py': py.tolist(), 'motion': cls.motion,
               'period': cls.period, 'confidence': cls.confidence,
               'dominant_order': cls.dominant_order,
               'zero_one_K': cls.details.get('zero_one_K'),
               'underlying': cls.details.get('underlying'),
               'amp_x': 0.5 * float(np.ptp(qd[:, ix])), 'amp_y': 0.5 * float(np.ptp(qd[:, iy]))}
        if st in SWING:
            jx, jy = SWING[st]
            rec['swing_max_rad'] = float(np.sqrt(q[:, jx] ** 2 + q[:, jy] ** 2).max())
        out[st] = rec
    return out, eps_max, contact


def iter_points(spec: SweepSpec, first: int = 0, stop: int | None = None):
    """Run points ``first .. stop-1`` of ``spec`` (continuing from point to point unless
    ``spec.mode == 'restart'``) and yield ``(record, block, params)`` per point: the sweep
    record, the sampled :class:`~rod_rotor_sim.rotor.Block` (None if the point diverged) and the
    point's :class:`~rod_rotor_sim.params.RotorParams`.  Deterministic: a pure function of
    its arguments.  :func:`run_chunk` and the reproduction's jobs are built on it.
    """
    from rod_rotor_sim.params import load_config, to_dimensionless
    from rod_rotor_sim.rotor import Simulation, SimulationDiverged

    base = load_config(spec.config, spec.overrides or None)
    spr = int(spec.steps_per_rev or base['integration.steps_per_rev'])
    rub_eps = base['rub.clearance_ratio']
    c = base['bearing.clearance']
    values = list(spec.values)
    stop = len(values) if stop is None else stop
    sim = None
    for i in range(first, stop):
        v = float(values[i])
        upd = si_updates(spec.param, v, base)
        params_i = base.with_updates(upd)
        fresh = sim is None or spec.mode == 'restart'
        if not fresh and not _apply_runtime(sim, spec.param, upd):
            sim = Simulation(params_i, bearing=spec.bearing, steps_per_rev=spr,
                             initial_state=sim.state)
        if fresh:
            # the Simulation's own start for this point's parameters, plus the seeded
            # antisymmetric perturbation: the same rule for every fresh point
            probe = _probe(Simulation, params_i, spec.bearing, spr)
            sim = Simulation(params_i, bearing=spec.bearing, steps_per_rev=spr,
                             initial_state=_initial_state(probe, spec.perturb, spec.seed))
        trans = int(round(spec.transient_revs * (spec.start_factor if fresh else 1.0)))
        rec = {'index': i, 'value': v, 'speed_rpm': params_i['speed_rpm'],
               'wbar': to_dimensionless(params_i).wbar, 'status': 'ok',
               'transient_revs': trans}
        blk = None
        try:
            sim.advance(trans * spr)
            blk = sim.advance(spec.sample_revs * spr)
            st, eps_max, contact = analyse_block(blk, spec.stations, spr, spec.rel_tol,
                                                 rub_eps, c)
            rec.update({'stations': st, 'eps_max': eps_max, 'contact': contact})
        except SimulationDiverged as exc:
            rec.update({'status': f'diverged: {exc}', 'stations': {}, 'eps_max': float('nan'),
                        'contact': True})
            blk = None
            sim = None                                # next point restarts from the start
        yield rec, blk, params_i


def run_chunk(spec: SweepSpec, first: int, report: int, stop: int,
              progress: Callable[[int], None] | None = None) -> list[dict]:
    """Run points ``first .. stop-1`` of ``spec`` (continuing inside the chunk); return the
    records of ``report .. stop-1``.  Pure function of its arguments (deterministic).
    """
    records = []
    for rec, _blk, _params in iter_points(spec, first, stop):
        if rec['index'] >= report:
            records.append(rec)
        if progress is not None:
            progress(1 if rec['index'] >= report else 0)
    return records


def worker_init() -> None:
    """Initializer of a sweep worker process: one native thread (parallelism is across points);
    on Linux the worker also ends with its parent (a kept pool must not outlive a killed
    sweep).
    """
    limit_native_threads()
    if sys.platform.startswith('linux'):
        try:
            import ctypes
            import signal
            ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, int(signal.SIGTERM))  # PDEATHSIG
        except (OSError, AttributeError):
            pass


def _run_chunk_in_worker(spec, first, report, stop):
    """``run_chunk`` in a worker process (a forked pool worker already has the kernels
    loaded; a Dask worker loads them from numba's disk cache on its first chunk).
    """
    return run_chunk(spec, first, report, stop)


#: the warm local worker pool, reused by every ``run_sweep`` of this process
_POOL: dict = {'ex': None, 'n': 0, 'method': None}
#: Dask clients by scheduler address, reused (their workers stay warm between sweeps)
_CLIENTS: dict = {}


def _warm_kernels(spec: SweepSpec) -> None:
    """Load the compiled rotor kernels (and the analysis imports) in this process, so that
    forked workers inherit them instead of each loading them from the disk cache.
    """
    from rod_rotor_sim.params import load_config
    from rod_rotor_sim.rotor import Simulation
    try:
        Simulation(load_config(spec.config, spec.overrides or None),
                   bearing=spec.bearing).advance(2)
    except Exception:       # a bad spec fails in the worker with its own message
        pass


def local_pool(workers: int, spec: SweepSpec | None = None):
    """The process pool of ``workers`` local sweep workers, created on first use and kept
    warm (see docs/ANALYSIS.md "Executors").  Forked (Linux) after the kernels are loaded
    here: a worker costs ~10 ms to start and steps at the speed of a plain process.
    """
    import atexit
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor
    ex = _POOL['ex']
    if ex is not None and _POOL['n'] == workers:
        return ex
    shutdown_pool()
    method = 'fork' if 'fork' in mp.get_all_start_methods() else 'spawn'
    limit_native_threads()          # inherited by the workers (spawn: before numpy there)
    if method == 'fork' and spec is not None:
        _warm_kernels(spec)
    ex = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context(method),
                             initializer=worker_init)
    if _POOL['method'] is None:
        atexit.register(shutdown_pool)
    _POOL.update(ex=ex, n=workers, method=method)
    return ex


def shutdown_pool() -> None:
    """Stop the warm local pool (at exit, or to free its processes earlier)."""
    ex = _POOL['ex']
    if ex is not None:
        ex.shutdown(wait=True, cancel_futures=True)
    _POOL.update(ex=None, n=0)


def _dask_client(scheduler: str):
    from dask.distributed import Client
    c = _CLIENTS.get(scheduler)
    if c is None or c.status not in ('running', 'connecting'):
        c = _CLIENTS[scheduler] = Client(scheduler)
    return c


def _collect(submit, as_completed, spec, layout, results, bar) -> None:
    """Submit every chunk of ``layout``; store each chunk's records in ``results[k]``."""
    futs = {submit(spec, a, r, b): k for k, (a, r, b) in enumerate(layout)}
    for fut in as_completed(futs):
        k = futs[fut]
        results[k] = fut.result()
        if bar:
            bar.update(layout[k][2] - layout[k][1])


def run_sweep(spec: SweepSpec, workers: int | None = None, scheduler: str | None = None,
              progress: bool = False) -> list[dict]:
    """Run the sweep; return one record per value, in order.

    ``scheduler``: a ``tcp://host:port`` Dask scheduler address (a real cluster; the client
    is kept for later sweeps), or None for this machine: ``workers`` local processes (default:
    all local cores) from a warm process pool kept for the next sweep (:func:`local_pool`);
    ``workers=1`` without a scheduler runs in this process.  The result depends on neither.
    """
    n = len(spec.values)
    chunks = spec.chunks or default_chunks(n, spec.mode)
    layout = chunk_layout(n, chunks, spec.lead_in if spec.mode == 'continuation' else 0)
    results: dict[int, list[dict]] = {}
    if workers is None:
        workers = os.cpu_count() or 1
    serial = scheduler is None and (workers <= 1 or len(layout) == 1)
    ex = None
    if not serial and scheduler is None:
        ex = local_pool(min(workers, len(layout)), spec)   # before any thread (tqdm) starts
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=n, unit='pt', desc=f'{spec.param} sweep')
    if serial:
        for k, (a, r, b) in enumerate(layout):
            results[k] = run_chunk(spec, a, r, b, progress=bar.update if bar else None)
    elif ex is not None:                    # the local warm pool
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool
        try:
            _collect(lambda *c: ex.submit(_run_chunk_in_worker, *c), as_completed, spec,
                     layout, results, bar)
        except BrokenProcessPool:
            # A worker of the kept pool died (killed while idle between sweeps, or during
            # this one): the pool is unusable.  One more try on a fresh pool; a second death
            # (a chunk that kills its worker) is raised.
            shutdown_pool()
            ex = local_pool(min(workers, len(layout)), spec)
            if bar:
                bar.reset()
            _collect(lambda *c: ex.submit(_run_chunk_in_worker, *c), as_completed, spec,
                     layout, results, bar)
    else:                                   # a Dask scheduler (--scheduler)
        from dask.distributed import as_completed
        client = _dask_client(scheduler)
        _collect(lambda *c: client.submit(_run_chunk_in_worker, *c, pure=False), as_completed,
                 spec, layout, results, bar)
    if bar:
        bar.close()
    out = [rec for k in range(len(layout)) for rec in results[k]]
    assert [r['index'] for r in out] == list(range(n))
    return out


# ------------------------------------------------------------------------ output
SUMMARY_FIELDS = ('index', 'value', 'wbar', 'speed_rpm', 'status', 'eps_max', 'contact')
STATION_FIELDS = ('motion', 'period', 'confidence', 'dominant_order', 'zero_one_K', 'amp_x',
                  'amp_y', 'swing_max_rad')


def write_csv(records: list[dict], path, param: str, clearance: float) -> None:
    """Long-format CSV, one row per Poincaré point: ``index, <param>, wbar, station, rev,
    X (x/c), Y (y/c), x_m, y_m, motion, period, confidence, dominant_order, zero_one_K,
    eps_max, contact``; plus ``<stem>.summary.csv`` with one row per point and station.
    """
    import csv
    from pathlib import Path
    path = Path(path)
    with open(path, 'w', newline='') as fh:
        w = csv.writer(fh)
        w.writerow(['index', param, 'wbar', 'station', 'rev', 'X', 'Y', 'x_m', 'y_m', 'motion',
                    'period', 'confidence', 'dominant_order', 'zero_one_K', 'eps_max',
                    'contact'])
        for r in records:
            for st, s in r['stations'].items():
                for k, (x, y) in enumerate(zip(s['px'], s['py'])):
                    w.writerow([r['index'], r['value'], r['wbar'], st, k, x, y, x * clearance,
                                y * clearance, s['motion'], s['period'],
                                f"{s['confidence']:.3f}", s['dominant_order'], s['zero_one_K'],
                                r['eps_max'], int(r['contact'])])
    with open(path.with_suffix('.summary.csv'), 'w', newline='') as fh:
        w = csv.writer(fh)
        w.writerow(list(SUMMARY_FIELDS) + ['station'] + list(STATION_FIELDS))
        for r in records:
            for st, s in (r['stations'] or {'-': {}}).items():
                w.writerow([r.get(k) for k in SUMMARY_FIELDS] + [st]
                           + [s.get(k) for k in STATION_FIELDS])


MOTION_COLOURS = {'period-1': 'tab:blue', 'period-2': 'tab:green', 'period-4': 'tab:olive',
                  'quasi-periodic': 'tab:orange', 'chaotic': 'tab:red', 'rub': 'black'}


def plot_diagram(records: list[dict], path, param: str, stations=None, coord: str = 'py',
                 title: str | None = None) -> None:
    """Bifurcation diagram: Poincaré Y (y/c) of each station versus the parameter, coloured by
    the classified motion; PNG at ``path``.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    stations = stations or sorted({s for r in records for s in r['stations']})
    fig, axes = plt.subplots(len(stations), 1, figsize=(7, 2.6 * len(stations)), sharex=True,
                             squeeze=False)
    for ax, st in zip(axes[:, 0], stations):
        seen = set()
        for r in records:
            s = r['stations'].get(st)
            if not s:
                continue
            col = MOTION_COLOURS.get(s['motion'], 'tab:purple')
            lab = s['motion'] if s['motion'] not in seen else None
            seen.add(s['motion'])
            ax.plot(np.full(len(s[coord]), r['value']), s[coord], '.', ms=1.5, color=col,
                    label=lab)
        ax.set_ylabel(f'{st} {"Y" if coord == "py" else "X"} (/c)')
        ax.legend(fontsize=6, markerscale=6, loc='best')
    axes[-1, 0].set_xlabel(param)
    if title:
        axes[0, 0].set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
