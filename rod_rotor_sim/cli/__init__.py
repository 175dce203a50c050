"""The one front end: ``rod-rotor-sim <subcommand> ...``.

Offline tools are ``argparse`` subcommands implemented in ``rod_rotor_sim.cli.*`` modules,
each exposing ``add_arguments(parser)`` and ``run(args) -> int``.  The ROS nodes are reachable
as ``rod-rotor-sim simulator|analyzer|recorder|replay [--ros-args ...]`` and, identically, as the
executables ``simulator`` ... that ``ros2 run rod_rotor_sim <node>`` starts.
"""
from __future__ import annotations

import rod_rotor_sim._threads  # noqa: F401,I100  one native thread, before numpy is imported

import argparse
import importlib
import sys

# subcommand -> (module, one-line help).  Modules are imported only when their command runs.
TOOLS = {
    'bearing': ('rod_rotor_sim.cli.bearing', 'oil-film force of one bearing state'),
    'bearing-figures': ('rod_rotor_sim.cli.bearing_figures',
                        "the paper's Fig. 4/5 oil-film comparison and timing"),
    'simulate': ('rod_rotor_sim.cli.simulate', 'offline run of the 12-DOF rotor'),
    'bifurcation': ('rod_rotor_sim.cli.bifurcation', 'parameter sweep / bifurcation diagram'),
    'reproduce': ('rod_rotor_sim.cli.reproduce', "regenerate the paper's figure set"),
    'mcap': ('rod_rotor_sim.cli.mcap', 'inspect, plot and recover MCAP logs'),
    'plot': ('rod_rotor_sim.cli.plot', 'standard CM displays (Bode, polar, cascade, ...) of a '
                                       'run or log'),
    'demo': ('rod_rotor_sim.cli.demo', 'a speed/stiffness session built from flags, played as a '
                                       'scenario'),
    'warmup': ('rod_rotor_sim.cli.warmup',
               'compile the simulator kernels into the disk cache (once after an install)'),
    'scenario': ('rod_rotor_sim.cli.scenario',
                 'play a scenario (live rig or --offline) and record it with ground truth'),
    'dataset': ('rod_rotor_sim.cli.dataset',
                'labelled fault data sets (Parquet) on Dask, and their baseline classifier'),
}
NODES = {
    'simulator': 'rod_rotor_sim.nodes.simulator',
    'analyzer': 'rod_rotor_sim.nodes.analyzer',
    'recorder': 'rod_rotor_sim.nodes.recorder',
    'replay': 'rod_rotor_sim.nodes.replay',
    'monitor': 'rod_rotor_sim.nodes.monitor',
    'dashboard': 'rod_rotor_sim.nodes.dashboard',
}


def _import(module: str):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.startswith('rod_rotor_sim'):
            raise SystemExit(f'rod-rotor-sim: {module} is not available in this build') from exc
        raise


def main(argv: list[str] | None = None) -> int:
    own_process = argv is None          # the console script / python -m: the process is ours
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in NODES:
        # Nodes parse their own ROS arguments; hand them everything after the name.
        return _import(NODES[argv[0]]).main([f'rod-rotor-sim {argv[0]}'] + argv[1:]) or 0
    parser = argparse.ArgumentParser(prog='rod-rotor-sim', description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='command', metavar='<command>')
    for name, module in NODES.items():
        sub.add_parser(name, help=f'run the {name} ROS 2 node (same as `ros2 run rod_rotor_sim '
                                  f'{name}`)', add_help=False)
    for name, (module, help_text) in TOOLS.items():
        sub.add_parser(name, help=help_text, add_help=False)
    if not argv or argv[0] in ('-h', '--help'):
        parser.print_help()
        return 0 if argv else 2
    name = argv[0]
    if name not in TOOLS:
        parser.error(f'unknown command {name!r}')
    module = _import(TOOLS[name][0])
    tool_parser = argparse.ArgumentParser(prog=f'rod-rotor-sim {name}',
                                          description=TOOLS[name][1])
    module.add_arguments(tool_parser)
    args = tool_parser.parse_args(argv[1:])
    from rod_rotor_sim.params import ConfigError
    try:
        code = int(module.run(args) or 0)
        if own_process and getattr(module, 'exit_at_once', lambda a: False)(args):
            _exit_at_once(code)
        return code
    except ConfigError as exc:
        print(f'rod-rotor-sim {name}: error: {exc}', file=sys.stderr)
        return 2
    except BrokenPipeError:         # `... | head`: the reader left; not an error of ours
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:          # a file the user named: unreadable, unwritable, disk full
        where = f' ({exc.filename})' if getattr(exc, 'filename', None) else ''
        print(f'rod-rotor-sim {name}: error: {exc.strerror or exc}{where}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'rod-rotor-sim {name}: interrupted', file=sys.stderr)
        return 130


def _exit_at_once(code: int) -> None:
    """End the process now with ``code``, without the interpreter's teardown: after an offline
    scenario (numba, SciPy, ~1300 modules and the summary's data loaded) freeing it all took
    0.3-0.7 s of the command's wall time, with nothing left to do.  Only when nothing else
    could still need the exit: no other thread alive, no child process; logging and the
    standard streams are flushed first.  Else it returns and the process exits as usual.
    """
    import logging
    import multiprocessing
    import os
    import threading
    if (multiprocessing.active_children()
            or any(t is not threading.main_thread() for t in threading.enumerate())):
        return
    logging.shutdown()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):       # a closed or broken stream: exit as usual
        return
    os._exit(code)


def warn_unknown_config_names(params, config, command: str) -> None:
    """A warning on stderr for each name of a config file that no node or tool knows (it is
    ignored): a misspelt ``disk.mass`` would otherwise leave the default in force silently.
    """
    from rod_rotor_sim.nodes.ros_params import config_name_warnings
    for text in config_name_warnings(config, params.extra):
        print(f'rod-rotor-sim {command}: warning: {text}', file=sys.stderr)


def check_output(path, force: bool = False, flag: str = '--out', folder: bool = False):
    """Check an output path before any computation; raise ConfigError with one clear line.

    A file output must not exist (unless ``force``: the documented ``--force``), its folder
    must exist and be writable.  ``folder=True``: the path is a folder that may exist (it is
    created with its parents by the tool).  Returns the path as a :class:`pathlib.Path`.
    """
    import os
    from pathlib import Path

    from rod_rotor_sim.params import ConfigError
    p = Path(path)
    parent = p.parent if str(p.parent) else Path('.')
    if folder:
        # the folder and missing parents are created by the tool; the first existing ancestor
        # must be a writable folder
        target = p
        while not target.exists() and target != target.parent:
            target = target.parent
        if not target.is_dir():
            raise ConfigError(f'{flag} {p}: {target} exists and is not a folder')
        if not os.access(target, os.W_OK | os.X_OK):
            raise ConfigError(f'{flag} {p}: folder {target} is not writable')
        return p
    if p.is_dir():
        raise ConfigError(f'{flag} {p}: is a folder, give a file name')
    if not parent.is_dir():
        raise ConfigError(f'{flag} {p}: folder {parent} does not exist (create it first)')
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(f'{flag} {p}: folder {parent} is not writable')
    if p.exists() and not force:
        raise ConfigError(f'{flag} {p}: file exists; choose another name or pass --force to '
                          'replace it')
    return p


if __name__ == '__main__':
    sys.exit(main())
