"""``rod-rotor-sim demo``: a speed / joint-stiffness session built from flags (speed plateaus
with ramps, then ``contact.kb`` scaled), played through the scenario engine like any scenario
(live rig, or ``--offline``).  ``make run`` plays the shipped default scenario instead:
``rod-rotor-sim scenario run demo`` (scenarios/demo.yaml).
"""
from __future__ import annotations

DEFAULT_SPEEDS = (2141.8, 3427.0)       # wbar 1.0 (period-1) and 1.6 (oil whip) of the paper rotor
DEFAULT_BEARING = 'fast'


def add_arguments(parser):
    parser.add_argument('--out', default='runs/demo', help='output folder (MCAP, plots, logs)')
    parser.add_argument('--duration', type=float, default=42.0,
                        help='sum of the holds [s simulation time; = wall time at real-time '
                             'factor 1], ramps come on top (default 42)')
    parser.add_argument('--speeds', default=','.join(f'{s:g}' for s in DEFAULT_SPEEDS),
                        help='comma-separated speed plateaus [rpm] (default: wbar 1.0 and 1.6)')
    parser.add_argument('--ramp', type=float, default=300.0,
                        help='speed ramp between plateaus [rpm/s] (0: steps)')
    parser.add_argument('--kb-factor', type=float, default=0.5,
                        help='contact.kb multiplier applied on the last plateau (1: no change)')
    parser.add_argument('--bearing', default=DEFAULT_BEARING,
                        help='bearing.model of the simulator (default fast; paper runs below '
                             'real time on a small machine)')
    parser.add_argument('--config', default=None,
                        help='rotor params file (default: the paper rotor, '
                             'config/paper_rotor.yaml)')
    parser.add_argument('--offline', action='store_true',
                        help='play in this process in simulation time (no DDS)')
    parser.add_argument('--startup-timeout', type=float, default=240.0,
                        help='live rig: how long to wait for the nodes to come up [s]')
    parser.add_argument('--sim-arg', action='append', default=[],
                        help='extra NAME:=VALUE for the simulator (repeatable), e.g. '
                             'real_time_factor:=4')
    parser.add_argument('--no-plots', action='store_true', help='skip the PNG plots')


def run(args) -> int:
    import yaml

    from rod_rotor_sim.scenario import engine
    from rod_rotor_sim.scenario.timeline import ScenarioError

    from . import check_output
    out = check_output(args.out, flag='--out', folder=True)
    try:
        speeds = [float(s) for s in str(args.speeds).split(',') if s.strip()]
    except ValueError:
        raise ScenarioError(f'--speeds {args.speeds!r}: expected comma-separated numbers [rpm]')
    sim = {}
    for item in args.sim_arg:
        name, sep, raw = item.partition(':=')
        if not sep or not name.strip():
            raise ScenarioError(f'--sim-arg {item!r}: expected NAME:=VALUE')
        sim[name.strip()] = yaml.safe_load(raw) if raw.strip() else raw
    scenario = engine.demo_scenario(speeds, args.duration, args.ramp, args.kb_factor,
                                    bearing=args.bearing, config=args.config, sim_params=sim)
    return engine.run_scenario(scenario, out, backend='offline' if args.offline else 'live',
                               startup_timeout=args.startup_timeout, plots=not args.no_plots,
                               log=lambda m: print(m, flush=True))
