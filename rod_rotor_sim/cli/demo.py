"""``rod-rotor-sim demo``: the main job (``make run``): simulator + analyzer + recorder in an
isolated ROS domain, a scripted session, an MCAP log and a summary read back from it
(:mod:`rod_rotor_sim.launch.demo`).
"""
from __future__ import annotations

from rod_rotor_sim.launch.demo import DEFAULT_BEARING, DEFAULT_SPEEDS, run_demo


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
                        help='bearing.model of the live simulator (default fast; paper runs '
                             'below real time on a small machine)')
    parser.add_argument('--config', default=None,
                        help='rotor params file (default: the paper rotor, '
                             'config/paper_rotor.yaml)')
    parser.add_argument('--startup-timeout', type=float, default=240.0,
                        help='how long to wait for the nodes to come up [s]')
    parser.add_argument('--sim-arg', action='append', default=[],
                        help='extra -p NAME:=VALUE for the simulator (repeatable), e.g. '
                             'real_time_factor:=4')
    parser.add_argument('--no-plots', action='store_true', help='skip the PNG plots')


def run(args) -> int:
    keep_earlier_recording(args.out)
    return run_demo(args)


def keep_earlier_recording(out_dir) -> None:
    """Never lose an earlier session: an existing ``<out>/demo.mcap`` is renamed
    ``demo-<its modification time>.mcap`` (printed) before the new session records.
    """
    import datetime as dt
    from pathlib import Path

    from . import check_output
    out = check_output(out_dir, flag='--out', folder=True)
    old = Path(out) / 'demo.mcap'
    if not old.exists():
        return
    stamp = dt.datetime.fromtimestamp(old.stat().st_mtime).strftime('%Y%m%d_%H%M%S')
    new = old.with_name(f'demo-{stamp}.mcap')
    k = 1
    while new.exists():
        new = old.with_name(f'demo-{stamp}-{k}.mcap')
        k += 1
    old.rename(new)
    print(f'demo: kept the earlier recording as {new}')
