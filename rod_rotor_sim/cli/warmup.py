"""``rod-rotor-sim warmup [--config FILE] [--bearing MODEL ...] [--group all|film]
[--faults off|start|later]``: compile the numba kernels of the rig's simulator into the on-disk
cache, once after an install.

The first run after an install compiles the rotor and film kernels (about 20 CPU seconds);
every later process loads them from the cache in about a second.  ``make venv`` runs this once.
The live rig runs two of them beside the recorder's and analyzer's start-up, one per core:
``--group film`` (the film force, the journal force and its Jacobian, the rotor's force terms,
more than half of the step's leaf kernels, then the analyzer's 0-1 test at a low priority) and
the default ``--group all`` (the step's other leaf kernels and the simulator's step, which
loads the film group's results when it gets to them: ``rod_rotor_sim._jit``), both for the
scenario's ``--support`` model and ``--bearing`` (its pack family's kernels) and with or
without the rotor faults' terms (``--faults``: a rotor without faults compiles none of them;
``later``, the default, e.g. ``make venv``'s: those too, after the step, for a phase that turns
a fault on); the simulator
process itself only loads.  Prints one line per stage, group and model with its time.
"""
from __future__ import annotations

#: nice increment of a warm-up for its last part, the analyzer's 0-1 test (the live rig's
#: simulator starts meanwhile and needs the CPU more)
NICE_TAIL = 10


def add_arguments(parser):
    parser.add_argument('--config', default=None,
                        help='rotor params file (default: the paper rotor)')
    parser.add_argument('--bearing', action='append', default=None,
                        help='bearing.model to compile (repeatable; default: the config\'s)')
    parser.add_argument('--support', choices=('rigid', 'pedestal'), default=None,
                        help="support.model to compile the step for (default: the config's)")
    parser.add_argument('--faults', choices=('off', 'start', 'later'), default='later',
                        help="the rotor faults' terms: off (a rotor without faults: none), "
                             'start (one is on from the start: with them), later (the default: '
                             'without them, then with them after the step at a low priority, '
                             'for a phase that turns one on)')
    parser.add_argument('--group', choices=('all', 'film'), default='all',
                        help='all: everything the simulator runs (default); film: only the '
                             'film-force and leaf kernels (a second process beside '
                             'an "all" one)')
    parser.add_argument('--quiet', action='store_true', help='print nothing')


def run(args) -> int:
    import time

    from rod_rotor_sim.scenario.live import warm_up, warm_up_film
    models = args.bearing or [None]
    tag = 'warmup-film' if args.group == 'film' else 'warmup'
    for model in models:
        t0 = time.monotonic()

        def progress(text):     # one line per stage (the live rig shows them as they come)
            if not args.quiet:
                print(f'{tag}: {text} compiled or loaded ({time.monotonic() - t0:.1f} s)',
                      flush=True)
        if args.group == 'film':
            name = warm_up_film(args.config, model, args.support, faults=args.faults,
                                nice_tail=NICE_TAIL, progress=progress)
        else:
            name = warm_up(args.config, model, args.support, faults=args.faults,
                           nice_tail=NICE_TAIL, progress=progress)
        if not args.quiet:
            what = 'film and leaf kernels' if args.group == 'film' else 'kernels'
            print(f'warmup: {name} {what} ready in {time.monotonic() - t0:.1f} s', flush=True)
    return 0
