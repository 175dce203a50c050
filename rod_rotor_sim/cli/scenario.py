"""``rod-rotor-sim scenario run FILE --out DIR [--offline]``: play a scenario -- on the live rig
(simulator + analyzer + recorder over DDS) or, with ``--offline``, in this process in
simulation time -- record it with its ground-truth labels and summarise it from the file;
``scenario list`` shows the shipped ones, ``scenario check FILE`` validates a file without
running it (:mod:`rod_rotor_sim.scenario`).
"""
from __future__ import annotations


def add_arguments(parser):
    sub = parser.add_subparsers(dest='scenario_command', metavar='<run|check|list>')
    sub.required = True
    p = sub.add_parser('run', help='play a scenario, record it and summarise the recording')
    p.add_argument('file', help='scenario file, or the name of a shipped one (scenario list)')
    p.add_argument('--out', required=True, help='output folder (MCAP, phases.json, plots, logs)')
    p.add_argument('--offline', action='store_true',
                   help='play in this process in simulation time (no DDS; same recording), '
                        'much faster than real time')
    p.add_argument('--no-plots', action='store_true', help='skip the PNG plots')
    p.add_argument('--startup-timeout', type=float, default=240.0,
                   help='live rig: how long to wait for the nodes to come up [s]')
    p = sub.add_parser('check', help='validate a scenario file (names, ranges) without running')
    p.add_argument('file')
    sub.add_parser('list', help='the shipped scenarios')


def exit_at_once(args) -> bool:
    """True when the process may end without the interpreter's teardown after :func:`run`
    (``cli._exit_at_once``): an offline run, whose file and summary are done by then (a
    live run's ROS context is left to shut down as usual).
    """
    return args.scenario_command == 'run' and bool(args.offline)


def run(args) -> int:
    from rod_rotor_sim.scenario import engine, timeline
    from rod_rotor_sim.scenario.timeline import printable
    if args.scenario_command == 'list':
        seen = set()
        for d in timeline.scenario_dirs():
            for f in sorted(d.glob('*.yaml')) if d.is_dir() else []:
                if f.stem not in seen:
                    seen.add(f.stem)
                    sc = timeline.load_scenario(f)
                    first = sc.description.split('. ')[0].replace('\n', ' ')
                    print(f'{f.stem:24s} {len(sc.phases):2d} phases, {sc.duration_s:5.0f} s  '
                          f'{printable(first)}')
        return 0
    if args.scenario_command == 'check':
        sc = timeline.load_scenario(args.file)
        print(f'{printable(sc.path)}: ok: {sc.name}, {len(sc.phases)} phases, '
              f'{sc.duration_s:g} s of holds')
        for i, ph in enumerate(sc.phases[:50], 1):
            print(f'  [{i}] {printable(ph.label)} (fault: {printable(ph.fault)}) set '
                  f'{ph.set or "-"} scale {ph.scale or "-"} hold {ph.hold_s:g} s')
        if len(sc.phases) > 50:
            print(f'  ... {len(sc.phases) - 50} more phases')
        return 0
    return engine.run_scenario(args.file, args.out,
                               backend='offline' if args.offline else 'live',
                               startup_timeout=args.startup_timeout, plots=not args.no_plots,
                               log=lambda m: print(m, flush=True))
