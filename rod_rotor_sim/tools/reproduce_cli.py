"""``rod-rotor-sim reproduce``: regenerate the paper's figure set and ``REPRODUCTION.md``.

    rod-rotor-sim reproduce --out report/            # full run (long: many sweeps)
    rod-rotor-sim reproduce --out report/ --quick    # CI-sized run, indicative verdicts
    rod-rotor-sim reproduce --out report/ --only speed --only integral
"""
from __future__ import annotations

from rod_rotor_sim.analysis import reproduce


def add_arguments(parser) -> None:
    parser.add_argument('--out', default='report', help='output directory (PNGs, REPRODUCTION.md)')
    parser.add_argument('--quick', action='store_true',
                        help='coarse grids, short transients, two variants (CI)')
    parser.add_argument('--only', action='append', choices=reproduce.SECTIONS,
                        help='run only these sections (repeatable)')
    parser.add_argument('--workers', type=int, default=None,
                        help='sweep worker processes (default: all cores; quick: 1)')
    parser.add_argument('--bearing', default=None, help='bearing model for every run')
    parser.add_argument('--points', type=int, default=None, help='grid points per sweep')


def run(args) -> int:
    st = reproduce.Settings.quick() if args.quick else reproduce.Settings()
    if args.workers is not None:
        st.workers = args.workers
    if args.bearing:
        st.bearing = args.bearing
    if args.points:
        st.points = args.points
    path, claims = reproduce.reproduce(args.out, quick=args.quick, only=args.only, settings=st)
    for c in claims:
        print(f'{c.figure:12s} {c.verdict}')
    print(f'report: {path}')
    return 0
