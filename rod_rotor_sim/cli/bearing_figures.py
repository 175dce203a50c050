"""``rod-rotor-sim bearing-figures --out DIR``: the paper's Fig. 4 (film force along the attitude
angle) and Fig. 5 (time per evaluation of each model) as PNG, with the numbers printed
(:func:`rod_rotor_sim.analysis.bearing_figures.write_figures`).
"""
from __future__ import annotations

import json
from pathlib import Path


def add_arguments(parser):
    parser.add_argument('--out', type=Path, required=True, help='output directory')
    parser.add_argument('--quick', action='store_true', help='coarser curves and timing')


def run(args) -> int:
    from rod_rotor_sim.analysis.bearing_figures import write_figures

    from . import check_output
    check_output(args.out, flag='--out', folder=True)     # before the (long) timing runs
    paths, numbers = write_figures(args.out, quick=args.quick)
    print(json.dumps(numbers, indent=1, default=float))
    for p in paths:
        print(f'wrote {p}')
    return 0
