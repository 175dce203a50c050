r"""``rod-rotor-sim bifurcation``: one-parameter sweep -> Poincaré CSV + bifurcation diagram.

Example (the paper's Fig. 9 route on the `fast` bearing)::

    rod-rotor-sim bifurcation --param speed --start 0.9 --stop 1.35 --num 200 \
        --station bearing_a --station disk_1 --set bearing.model=fast --out bif.csv --plot bif.png

Values of ``--start/--stop`` are in the parameter's unit (docs/ANALYSIS.md): ``speed`` is the
paper's wbar, ``speed-rpm`` rpm, ``shaft-stiffness`` K11, ``eccentricity`` e/c,
``contact-stiffness`` Kb = KR (dimensionless); any other name is a params.SCHEMA key in SI.
"""
from __future__ import annotations

import json
import sys
import time

import numpy as np

from rod_rotor_sim.analysis import sweep
from rod_rotor_sim.params import ConfigError, load_config, parse_set_options


def add_arguments(parser) -> None:
    parser.add_argument('--param', required=True,
                        help=f'swept parameter: {", ".join(sweep.SWEEP_PARAMS)} or a SCHEMA key')
    parser.add_argument('--start', type=float, required=True)
    parser.add_argument('--stop', type=float, required=True)
    parser.add_argument('--num', type=int, required=True, help='number of points')
    parser.add_argument('--station', action='append', choices=sorted(sweep.STATIONS),
                        help='station(s) to record (repeat; default bearing_a and disk_1)')
    parser.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                        help='parameter override (SI, params.SCHEMA name); repeatable')
    parser.add_argument('--config', default='paper_rotor.yaml', help='rotor config file')
    parser.add_argument('--out', default='bif.csv', help='Poincaré points CSV (long format)')
    parser.add_argument('--plot', default=None, help='bifurcation diagram PNG')
    parser.add_argument('--scheduler', default=None,
                        help='Dask scheduler address tcp://host:port (default: LocalCluster)')
    parser.add_argument('--workers', type=int, default=None,
                        help='local worker processes (default: all cores; 1 = in-process)')
    parser.add_argument('--transient', type=int, default=300,
                        help='discarded revolutions per point (default 300)')
    parser.add_argument('--samples', type=int, default=100,
                        help='analysed revolutions per point (default 100)')
    parser.add_argument('--steps-per-rev', type=int, default=None)
    parser.add_argument('--bearing', default=None, help='bearing model (default: config)')
    parser.add_argument('--mode', choices=('continuation', 'restart'), default='continuation',
                        help='continue from the previous point (paper) or restart every point')
    parser.add_argument('--chunks', type=int, default=None,
                        help='continuation chunks run in parallel (1 = exact serial '
                             'continuation; default min(8, num/10))')
    parser.add_argument('--lead-in', type=int, default=2,
                        help='points computed and dropped before each chunk > 0')
    parser.add_argument('--seed', type=int, default=0, help='seed of the initial perturbation')
    parser.add_argument('--perturb', type=float, default=1e-3,
                        help='antisymmetric initial disk perturbation [clearances]')
    parser.add_argument('--no-progress', action='store_true')
    parser.add_argument('--force', action='store_true',
                        help='replace existing --out / --plot files (refused otherwise)')


def spec_from_args(args) -> sweep.SweepSpec:
    overrides = parse_set_options(args.set)
    params = load_config(args.config, overrides or None)     # validated before any worker
    from . import warn_unknown_config_names
    warn_unknown_config_names(params, args.config, 'bifurcation')
    return sweep.SweepSpec(
        param=args.param, values=np.linspace(args.start, args.stop, args.num).tolist(),
        config=args.config, overrides=overrides,
        stations=tuple(args.station or ('bearing_a', 'disk_1')),
        transient_revs=args.transient, sample_revs=args.samples,
        steps_per_rev=args.steps_per_rev, bearing=args.bearing, mode=args.mode,
        chunks=args.chunks, lead_in=args.lead_in, seed=args.seed, perturb=args.perturb)


#: Poincaré sections needed per point for a motion class (classify needs >= 3; margin for the
#: section phase)
MIN_SECTIONS = 4


def _check_speeds(spec, args) -> None:
    """Refuse speeds whose sample window holds too few shaft revolutions for a Poincaré map.

    The rotor core floors the time step at ``WBAR_DT_MIN`` (dt = 2 pi / (steps_per_rev
    max(wbar, WBAR_DT_MIN)) in T = omega_ref t), so below that speed ``--samples``
    "revolutions" of steps cover only ``samples * wbar / WBAR_DT_MIN`` real revolutions.
    """
    if spec.param not in ('speed', 'speed-rpm'):
        return
    from rod_rotor_sim.params import load_config, to_dimensionless
    from rod_rotor_sim.rotor.simulation import WBAR_DT_MIN
    base = load_config(spec.config, spec.overrides or None)
    for v in spec.values:
        p = base.with_updates(sweep.si_updates(spec.param, v, base))
        wbar = to_dimensionless(p).wbar
        revs = spec.sample_revs * min(1.0, wbar / WBAR_DT_MIN)
        if not revs >= MIN_SECTIONS:
            need = MIN_SECTIONS * WBAR_DT_MIN / spec.sample_revs
            raise ConfigError(
                f'--param {spec.param}: at {v:g} (wbar {wbar:.3g}) the {spec.sample_revs} '
                f'sampled revolutions of time steps cover only {revs:.2g} shaft revolutions '
                f'(the time step is sized for wbar >= {WBAR_DT_MIN:g}); a Poincaré map needs '
                f'>= {MIN_SECTIONS}: start at wbar >= {need:.3g} or raise --samples')


def run(args) -> int:
    if args.num < 1:
        print('rod-rotor-sim bifurcation: --num must be >= 1', file=sys.stderr)
        return 2
    if args.param not in sweep.SWEEP_PARAMS:
        from rod_rotor_sim.params import SCHEMA
        if args.param not in SCHEMA:
            print(f'rod-rotor-sim bifurcation: unknown --param {args.param!r}', file=sys.stderr)
            return 2
    # every output path is checked before a single point is computed
    from . import check_output
    check_output(args.out, force=args.force, flag='--out')
    if args.plot:
        check_output(args.plot, force=args.force, flag='--plot')
    for flag in ('transient', 'samples'):
        if getattr(args, flag) < 1:
            raise ConfigError(f'--{flag} must be >= 1 (got {getattr(args, flag)})')
    if not all(np.isfinite([args.start, args.stop])):
        raise ConfigError('--start and --stop must be finite numbers')
    spec = spec_from_args(args)
    _check_speeds(spec, args)
    t0 = time.perf_counter()
    try:
        records = sweep.run_sweep(spec, workers=args.workers, scheduler=args.scheduler,
                                  progress=not args.no_progress)
    except ValueError as exc:       # an analysis that cannot run on these points: say why
        raise ConfigError(f'the sweep could not be analysed: {exc}') from None
    wall = time.perf_counter() - t0
    base = load_config(args.config, spec.overrides or None)
    sweep.write_csv(records, args.out, args.param, base['bearing.clearance'])
    if args.plot:
        sweep.plot_diagram(records, args.plot, args.param, list(spec.stations),
                           title=f'{args.param} sweep ({spec.mode})')
    counts: dict[str, int] = {}
    for r in records:
        for st, s in r['stations'].items():
            counts[f'{st}:{s["motion"]}'] = counts.get(f'{st}:{s["motion"]}', 0) + 1
        if r['status'] != 'ok':
            counts['diverged'] = counts.get('diverged', 0) + 1
    print(json.dumps({'points': len(records), 'wall_s': round(wall, 2), 'motions': counts}))
    return 0
