"""``rod-rotor-sim reproduce``: regenerate the paper's figure set and ``REPRODUCTION.md``.

Examples::

    rod-rotor-sim reproduce --out report/            # full run (~30 min on 2 shared cores)
    rod-rotor-sim reproduce --out report/ --quick    # CI-sized run, indicative verdicts
    rod-rotor-sim reproduce --out report/ --only speed --only integral
"""
from __future__ import annotations

import shlex
import sys

from rod_rotor_sim.analysis import reproduce


def add_arguments(parser) -> None:
    parser.add_argument('--out', default='report', help='output directory (PNGs, REPRODUCTION.md)')
    parser.add_argument('--quick', action='store_true',
                        help='coarse grids, short transients, two variants (CI)')
    parser.add_argument('--only', action='append', choices=reproduce.SECTIONS,
                        help='run only these sections (repeatable)')
    parser.add_argument('--workers', type=int, default=None,
                        help='worker processes for the runs (default 2)')
    parser.add_argument('--bearing', default=None,
                        help="bearing model of the dense sweeps (default 'fast')")
    parser.add_argument('--points', type=int, default=None, help='grid points per sweep')
    parser.add_argument('--from-runs', default=None,
                        help='re-render the report from a saved runs.json (no computation; '
                             'only this versioned JSON format is read, never a pickle)')
    parser.add_argument('--force', action='store_true',
                        help='replace an existing OUT/runs.json (refused otherwise)')
    parser.add_argument('--no-paper-points', action='store_true',
                        help="skip the 'paper' bearing model runs at the sample values")


def run(args) -> int:
    from rod_rotor_sim.analysis.reproduce.report import RUNS_FILE, RunsFileError, load_runs
    from rod_rotor_sim.params import ConfigError

    from . import check_output
    out = check_output(args.out, flag='--out', folder=True)
    if args.from_runs is not None:
        try:                            # before anything is computed: a bad file costs nothing
            load_runs(args.from_runs)
        except RunsFileError as exc:
            raise ConfigError(f'--from-runs {exc}') from None
    elif (out / RUNS_FILE).exists() and not args.force:
        raise ConfigError(f'--out {out}: {out / RUNS_FILE} exists (saved runs of an earlier '
                          'run); re-render it with --from-runs, choose another --out, or pass '
                          '--force to replace it')
    st = reproduce.Settings.quick_settings() if args.quick else reproduce.Settings()
    if args.workers is not None:
        st.workers = args.workers
    if args.bearing:
        st.bearing = args.bearing
    if args.points:
        st.points = args.points
    if args.no_paper_points:
        st.paper_points = False
    argv = sys.argv[1:] if sys.argv and 'reproduce' in sys.argv[1:] else None
    cmd = ('rod-rotor-sim ' + shlex.join(argv)) if argv else None
    try:
        path, claims = reproduce.reproduce(args.out, quick=args.quick, only=args.only,
                                           settings=st, command=cmd, runs=args.from_runs)
    except RunsFileError as exc:
        raise ConfigError(f'--from-runs {exc}') from None
    for c in claims:
        print(f'{c.figure:12s} {c.verdict}')
    print(f'report: {path}')
    return 0
