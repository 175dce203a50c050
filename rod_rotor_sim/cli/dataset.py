"""``rod-rotor-sim dataset SPEC.yaml --out DIR [--workers N | --scheduler ADDRESS] [--mcap]``:
generate (or resume) a labelled fault data set, every case a scenario played offline as a Dask
task; ``rod-rotor-sim dataset evaluate DIR``: the reference classifier on its splits
(:mod:`rod_rotor_sim.scenario.dataset`, docs/DATASETS.md).
"""
from __future__ import annotations


def add_arguments(parser):
    parser.add_argument('spec', help='a dataset spec (datasets/*.yaml, or a shipped name such '
                                     'as smoke), or "evaluate"')
    parser.add_argument('dir', nargs='?', help='evaluate: the data set folder')
    parser.add_argument('--out', help='output folder (created; rerun the same command to '
                                      'resume)')
    where = parser.add_mutually_exclusive_group()
    where.add_argument('--workers', type=int, default=None,
                       help='local Dask worker processes (default: the cores; 1 = in this '
                            'process)')
    where.add_argument('--scheduler', help='tcp://host:port of an existing Dask scheduler '
                                           '(workers started with `dask worker`)')
    parser.add_argument('--mcap', action='store_true',
                        help='also record every case as an MCAP of the whole rig (slower)')
    parser.add_argument('--report-every', type=int, default=None,
                        help='without a terminal: one progress line every N cases')
    parser.add_argument('--settle-s', type=float, default=0.3,
                        help='evaluate: skip the first seconds of every phase [s]')
    parser.add_argument('--windows-per-case', type=int, default=60,
                        help='evaluate: at most this many windows per case')


def run(args) -> int:
    from rod_rotor_sim.params import ConfigError
    if args.spec == 'evaluate':
        if not args.dir:
            raise ConfigError('evaluate needs the data set folder: rod-rotor-sim dataset '
                              'evaluate DIR')
        from rod_rotor_sim.scenario.dataset_eval import evaluate
        evaluate(args.dir, settle_s=args.settle_s, per_case=args.windows_per_case,
                 log=lambda m: print(m, flush=True))
        return 0
    if args.dir:
        raise ConfigError(f'unexpected argument {args.dir!r} (the output folder is --out DIR)')
    if not args.out:
        raise ConfigError('--out DIR is required')
    if args.workers is not None and args.workers < 1:
        raise ConfigError('--workers must be >= 1')
    from rod_rotor_sim.cli import check_output
    from rod_rotor_sim.scenario import dataset
    spec = dataset.load_spec(args.spec)
    out = check_output(args.out, folder=True)
    try:
        summary = dataset.build(spec, out, workers=args.workers, scheduler=args.scheduler,
                                mcap=args.mcap, report_every=args.report_every,
                                log=lambda m: print(m, flush=True))
    except RuntimeError as exc:
        import sys
        print(f'rod-rotor-sim dataset: error: {exc}', file=sys.stderr)
        return 1
    return 0 if summary['complete'] else 1
