"""The one front end: ``rod-rotor-sim <subcommand> ...``.

Offline tools are ``argparse`` subcommands implemented in ``rod_rotor_sim.cli.*`` modules,
each exposing ``add_arguments(parser)`` and ``run(args) -> int``.  The ROS nodes are reachable
as ``rod-rotor-sim simulator|analyzer|recorder|replay [--ros-args ...]`` and, identically, as the
executables ``simulator`` ... that ``ros2 run rod_rotor_sim <node>`` starts.
"""
from __future__ import annotations

from rod_rotor_sim._threads import limit_native_threads

limit_native_threads()          # before numpy is imported (see rod_rotor_sim._threads)

import argparse  # noqa: E402
import importlib  # noqa: E402
import sys  # noqa: E402

# subcommand -> (module, one-line help).  Modules are imported only when their command runs.
TOOLS = {
    'bearing': ('rod_rotor_sim.cli.bearing', 'oil-film force of one bearing state'),
    'bearing-figures': ('rod_rotor_sim.cli.bearing_figures',
                        "the paper's Fig. 4/5 oil-film comparison and timing"),
    'simulate': ('rod_rotor_sim.cli.simulate', 'offline run of the 12-DOF rotor'),
    'bifurcation': ('rod_rotor_sim.cli.bifurcation', 'parameter sweep / bifurcation diagram'),
    'reproduce': ('rod_rotor_sim.cli.reproduce', "regenerate the paper's figure set"),
    'mcap': ('rod_rotor_sim.cli.mcap', 'inspect, plot and recover MCAP logs'),
    'demo': ('rod_rotor_sim.cli.demo', 'the main job: simulator + analyzer + recorder session'),
}
NODES = {
    'simulator': 'rod_rotor_sim.nodes.simulator',
    'analyzer': 'rod_rotor_sim.nodes.analyzer',
    'recorder': 'rod_rotor_sim.nodes.recorder',
    'replay': 'rod_rotor_sim.nodes.replay',
}


def _import(module: str):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.startswith('rod_rotor_sim'):
            raise SystemExit(f'rod-rotor-sim: {module} is not available in this build') from exc
        raise


def main(argv: list[str] | None = None) -> int:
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
        return int(module.run(args) or 0)
    except ConfigError as exc:
        print(f'rod-rotor-sim {name}: error: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
