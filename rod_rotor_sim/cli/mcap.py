"""``rod-rotor-sim mcap info|plot|recover``: look into, plot and salvage MCAP logs.

- ``info FILE [--verify]``: topics, types, message counts, rates (from the log times) and the
  time span; whether the file was finished; the parameter changes recorded on
  ``/parameter_events``.  A finished file is read from its summary section and indexes
  (seconds for an hour-long log); ``--verify`` reads and CRC-checks every chunk.
- ``plot FILE --out DIR``: orbits, Poincaré maps, amplitude spectra and the speed profile of the
  simulator's topics (docs/NODES.md) found in the log; PNG files, paths printed.
- ``recover IN OUT``: copy every complete, intact chunk of an unfinished or damaged file into a
  finished, indexed file.

The logic is in :mod:`rod_rotor_sim.recording` (no ROS needed); this is its command shell.
"""
from __future__ import annotations

import sys
from pathlib import Path

from rod_rotor_sim import recording
from rod_rotor_sim.recording.logs import format_value, parameter_changes, plot_log, summarize


def add_arguments(parser):
    sub = parser.add_subparsers(dest='mcap_command', metavar='<info|plot|recover>')
    sub.required = True
    p = sub.add_parser('info', help='topics, types, counts, rates and time span of a log')
    p.add_argument('file')
    p.add_argument('--params', action=argparse_bool(), default=True,
                   help='list parameter changes (default on; --no-params to skip)')
    p.add_argument('--verify', action='store_true',
                   help='read and CRC-check every chunk (a finished file is otherwise '
                        'summarised from its summary section and indexes alone)')
    p = sub.add_parser('plot', help='orbits, Poincaré maps, spectra and speed profile')
    p.add_argument('file')
    p.add_argument('--out', required=True, help='folder for the PNG files')
    p.add_argument('--window', type=float, default=2.0,
                   help='orbit / spectrum window at the end of each speed plateau [s sim time]')
    p = sub.add_parser('recover', help='salvage the complete chunks of an unfinished file')
    p.add_argument('input')
    p.add_argument('output', help='finished file to write (refused if it exists, unless --force)')
    p.add_argument('--force', action='store_true', help='replace an existing output file')


def argparse_bool():
    import argparse
    return argparse.BooleanOptionalAction


def run(args) -> int:
    try:
        if args.mcap_command == 'info':
            return cmd_info(args.file, params=args.params, verify=args.verify)
        if args.mcap_command == 'plot':
            from . import check_output
            check_output(args.out, flag='--out', folder=True)
            recording.McapLog(args.file)            # a missing / non-MCAP file: say so first
            paths = plot_log(args.file, args.out, window_s=args.window)
            for p in paths:
                print(p)
            return 0 if paths else 1
        if args.mcap_command == 'recover':
            return cmd_recover(args.input, args.output, force=args.force)
    except recording.LogError as exc:
        print(f'rod-rotor-sim mcap {args.mcap_command}: error: {exc}', file=sys.stderr)
        return 1
    return 2


def cmd_info(path, params=True, verify=False) -> int:
    s = summarize(path, verify=verify)
    print(f'file      : {s.path} ({s.size / 1e6:.2f} MB)')
    print(f'profile   : {s.profile or "?"}   library: {s.library or "?"}   '
          f'rosbag2 metadata: {"yes" if s.has_rosbag2_metadata else "no"}')
    state = 'finished' if s.complete and not s.problems else 'NOT finished / damaged'
    if state == 'finished' and not s.verified:
        state += ' (from the summary section; --verify reads and checks every chunk)'
    print(f'status    : {state}')
    for p in s.problems:
        print(f'  problem : {p}')
    if s.problems:
        print(f'  (salvage with: rod-rotor-sim mcap recover {s.path} recovered.mcap)')
    if s.start_ns is not None:
        print(f'time span : {_utc(s.start_ns)} .. {_utc(s.end_ns)}  ({s.duration_s:.3f} s)')
    print(f'messages  : {s.messages} on {len(s.topics)} topics')
    width = max([len(t) for t in s.topics] + [5])
    print(f'  {"topic":{width}s}  {"type":36s} {"count":>8s} {"rate Hz":>9s} {"MB":>8s}')
    for t in sorted(s.topics.values(), key=lambda x: x.topic):
        print(f'  {t.topic:{width}s}  {t.type_name:36s} {t.count:8d} {t.rate_hz:9.1f} '
              f'{t.bytes / 1e6:8.3f}')
    if params:
        changes = parameter_changes(path)
        if changes:
            print(f'parameter changes ({len(changes)}):')
            for c in changes:
                print(f'  {(c.log_ns - s.start_ns) / 1e9:8.3f} s  {c.node}  {c.name} = '
                      f'{format_value(c.value)}' + ('' if c.kind == 'changed' else f' ({c.kind})'))
    return 0 if not s.problems else 3


def _utc(ns):
    from datetime import datetime, timezone
    return datetime.fromtimestamp(ns / 1e9, tz=timezone.utc).strftime('%Y-%m-%d %H:%M:%S.%f')[:-3]


def cmd_recover(src, dst, force=False) -> int:
    from rod_rotor_sim.params import ConfigError
    if Path(dst).exists() and not force:
        raise ConfigError(f'{dst}: file exists; choose another output name or pass --force to '
                          'replace it')
    r = recording.recover(src, dst, overwrite=force)
    print(f'recovered {r.messages} messages from {r.chunks_ok} complete chunk(s) of {src}'
          f' -> {dst}')
    if r.chunks_partial:
        print(f'  plus {r.partial_messages} intact message(s) of the incomplete last chunk')
    if r.start_ns is not None:
        print(f'  time span {(r.end_ns - r.start_ns) / 1e9:.3f} s '
              f'({_utc(r.start_ns)} .. {_utc(r.end_ns)})')
    for topic, n in sorted(r.per_topic.items()):
        print(f'  {topic}: {n}')
    if r.chunks_bad:
        print(f'  skipped {r.chunks_bad} damaged chunk(s)')
    for p in r.problems:
        print(f'  {p}')
    if r.complete and not r.problems:
        print('  (the input was already a finished, intact file)')
    return 0
