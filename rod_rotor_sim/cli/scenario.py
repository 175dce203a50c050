"""``rod-rotor-sim scenario run FILE --out DIR``: play a scenario on the live rig (simulator +
analyzer + recorder), record it with its ground-truth labels and summarise it from the file;
``scenario list`` shows the shipped ones, ``scenario check FILE`` validates a file without
running it (:mod:`rod_rotor_sim.launch.scenario`).
"""
from __future__ import annotations


def add_arguments(parser):
    sub = parser.add_subparsers(dest='scenario_command', metavar='<run|check|list>')
    sub.required = True
    p = sub.add_parser('run', help='play a scenario, record it and summarise the recording')
    p.add_argument('file', help='scenario file, or the name of a shipped one (scenario list)')
    p.add_argument('--out', required=True, help='output folder (MCAP, phases.json, plots, logs)')
    p.add_argument('--no-plots', action='store_true', help='skip the PNG plots')
    p.add_argument('--startup-timeout', type=float, default=240.0,
                   help='how long to wait for the nodes to come up [s]')
    p = sub.add_parser('check', help='validate a scenario file (names, ranges) without running')
    p.add_argument('file')
    sub.add_parser('list', help='the shipped scenarios')


def run(args) -> int:
    from rod_rotor_sim.launch import scenario as S
    if args.scenario_command == 'list':
        seen = set()
        for d in S.scenario_dirs():
            for f in sorted(d.glob('*.yaml')) if d.is_dir() else []:
                if f.stem not in seen:
                    seen.add(f.stem)
                    sc = S.load_scenario(f)
                    first = sc.description.split('. ')[0].replace('\n', ' ')
                    print(f'{f.stem:24s} {len(sc.phases):2d} phases, {sc.duration_s:5.0f} s  '
                          f'{first}')
        return 0
    if args.scenario_command == 'check':
        sc = S.load_scenario(args.file)
        print(f'{sc.path}: ok: {sc.name}, {len(sc.phases)} phases, {sc.duration_s:g} s of holds')
        for i, ph in enumerate(sc.phases, 1):
            print(f'  [{i}] {ph.label} (fault: {ph.fault}) set {ph.set or "-"} scale '
                  f'{ph.scale or "-"} hold {ph.hold_s:g} s')
        return 0
    return S.run_scenario(args.file, args.out, startup_timeout=args.startup_timeout,
                          plots=not args.no_plots, log=lambda m: print(m, flush=True))
