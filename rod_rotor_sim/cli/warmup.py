"""``rod-rotor-sim warmup [--config FILE] [--bearing MODEL ...]``: compile the numba kernels
of the rig's simulator into the on-disk cache, once after an install.

The first run after an install compiles the rotor and film kernels (about a minute on a small
machine); every later process loads them from the cache in about a second.  ``make venv`` runs
this once; the live rig runs it beside the recorder and analyzer start-up, so the simulator
process itself only loads.  Prints one line per model with its time.
"""
from __future__ import annotations


def add_arguments(parser):
    parser.add_argument('--config', default=None,
                        help='rotor params file (default: the paper rotor)')
    parser.add_argument('--bearing', action='append', default=None,
                        help='bearing.model to compile (repeatable; default: the config\'s)')
    parser.add_argument('--quiet', action='store_true', help='print nothing')


def run(args) -> int:
    import time

    from rod_rotor_sim.scenario.live import warm_up
    models = args.bearing or [None]
    for model in models:
        t0 = time.monotonic()
        name = warm_up(args.config, model)
        if not args.quiet:
            print(f'warmup: {name} kernels ready in {time.monotonic() - t0:.1f} s', flush=True)
    return 0
