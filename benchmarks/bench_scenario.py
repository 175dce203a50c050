"""The scenario engine's two back-ends on the demo scenario (scenarios/demo.yaml, ~45 s of
simulation, everything written), measured in one run.

    python -m benchmarks.bench_scenario [--scenario demo] [--no-live] [--cold] [--repeat N]

Rows (wall and CPU seconds; "x real time" = simulated seconds per wall second):

* ``offline play``: :class:`~rod_rotor_sim.scenario.offline.OfflineBackend` started (kernels
  loaded beforehand), the timeline played and the file finished, in this process -- the
  engine's own cost; the MCAP compression thread's CPU is in the process CPU column, the
  forked analyzer child's (analysis, alarms, encoding) in the ``child CPU s`` column: the
  play's wall time is at least the larger of the two (its critical path on 2 cores); and how
  well the two overlap, whatever the load: the wall time the engine waited for the child's
  results and the child for the engine's next batch (``AnalyzerProcess.waited_s``,
  ``child_idle_s``; NaN for a ``--before`` package without them);
* ``offline command``: the whole ``rod-rotor-sim scenario run demo --offline`` process (import,
  kernel load, play, the summary read back from the file, no plots), warm cache;
* ``live command``: the same scenario on the live rig (three node processes over DDS),
  including its start-up; its time to the first sample is read from the rig's progress lines;
* ``--cold``: the kernels compiled into an empty numba cache (``rod-rotor-sim warmup`` with a
  fresh NUMBA_CACHE_DIR): what the first run after an install costs before the first sample;
* ``--before DIR``: the offline rows also run with an earlier ``rod_rotor_sim`` package
  (``git archive COMMIT rod_rotor_sim | tar -x -C DIR``; ``PYTHONPATH=DIR``, its kernels warmed
  up first), alternating with the current code, and the new/before ratios of the same minutes
  are printed.  The command rows also show the command's own split (start to "rig up", the
  play, the summary after it, and the exit after the summary's last line).

The ratios (offline vs live, in the same run) are what the numbers are for: the machine's load
moves absolute times (the CPU columns move less).
"""
from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

try:
    from benchmarks._host import host_line
except ImportError:            # run as a file: python benchmarks/bench_scenario.py
    from _host import host_line


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


# the package's CLI through the interpreter (not the console script), so that --before's
# PYTHONPATH decides which rod_rotor_sim runs, the same way for both (run outside the checkout:
# `python -c` puts the current folder first on sys.path)
_CLI = [sys.executable, '-c', 'import sys; from rod_rotor_sim.cli import main; sys.exit(main())']


def _command(args, env=None, cwd=None) -> tuple[float, float, str]:
    cpu0, t0 = _children_cpu(), time.monotonic()
    res = subprocess.run(_CLI + args, capture_output=True, text=True, env=env, cwd=cwd)
    wall, cpu = time.monotonic() - t0, _children_cpu() - cpu0
    if res.returncode != 0:
        print(res.stdout[-2000:], res.stderr[-2000:], file=sys.stderr)
        raise SystemExit(f'{" ".join(args)}: exit {res.returncode}')
    return wall, cpu, res.stdout


def _split(text: str, wall: float) -> str:
    """The command's own split from its lines: rig up, play, summary, exit [s wall]."""
    up = re.search(r'rig up after ([\d.]+) s', text)
    # 'in X s wall after the rig was up (...; Y s since the start)' (an older package:
    # 'in Y s wall (...)', Y since the start)
    played = re.search(r'played [\d.]+ s of simulation in ([\d.]+) s wall(?: after the rig was '
                       r'up \([\d.]+x real time; ([\d.]+) s since the start\))?', text)
    total = re.search(r'total wall time ([\d.]+) s', text)
    if not (up and played and total):
        return ''
    up, total = float(up.group(1)), float(total.group(1))
    played = float(played.group(2) or played.group(1))
    return (f'rig up {up:.2f}, play {played - up:.2f}, summary {total - played:.2f}, '
            f'start + exit {wall - total:.2f} s')


def _play(name: str, out: Path, env=None) -> tuple[float, ...]:
    """:func:`offline_play` in a process of its own (with ``env``: --before's package)."""
    res = subprocess.run([sys.executable, str(Path(__file__).resolve()), '--play-once', name,
                          str(out)], capture_output=True, text=True, env=env, cwd=out.parent)
    if res.returncode != 0:
        print(res.stdout[-2000:], res.stderr[-2000:], file=sys.stderr)
        raise SystemExit(f'offline play: exit {res.returncode}')
    return tuple(float(x) for x in res.stdout.split()[-6:])


def offline_play(name: str, out: Path) -> tuple[float, ...]:
    """(wall s, process CPU s, analyzer child CPU s, simulated s, engine's waits for the
    child s, child's waits for the engine s) of the offline back-end alone.
    """
    from rod_rotor_sim.scenario import engine
    from rod_rotor_sim.scenario.live import warm_up
    from rod_rotor_sim.scenario.offline import OfflineBackend
    from rod_rotor_sim.scenario.timeline import load_scenario
    sc = load_scenario(name)
    warm_up(sc.config, sc.bearing)                 # the kernels: loaded, not measured
    path = out / f'{sc.name}.mcap'
    backend = OfflineBackend(sc, path, log=lambda m: None)
    cpu0, child0, t0 = time.process_time(), _children_cpu(), time.monotonic()
    backend.start()
    engine.play(backend, sc, log=lambda m: None)
    backend.stop()                  # (the child has ended: its CPU is in RUSAGE_CHILDREN)
    nan = float('nan')
    waited = getattr(backend.analyzer, 'waited_s', nan)
    idle = getattr(backend.analyzer, 'child_idle_s', nan)
    return (time.monotonic() - t0, time.process_time() - cpu0, _children_cpu() - child0,
            backend.sim_t, waited, nan if idle is None else idle)


def _overlap(runs) -> str:
    """The plays' pipeline waits (least of the runs; a load slows both processes alike)."""
    waited, idle = min(r[4] for r in runs), min(r[5] for r in runs)
    return (f'pipeline: the engine waited {waited:.2f} s for the child\'s results, the child '
            f'{idle:.2f} s for the next batch')


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--scenario', default='demo')
    ap.add_argument('--no-live', action='store_true', help='skip the live rig (~2 minutes)')
    ap.add_argument('--cold', action='store_true', help='also compile into an empty cache')
    ap.add_argument('--repeat', type=int, default=3, help='offline runs (best is kept)')
    ap.add_argument('--before', default=None, metavar='DIR',
                    help='also run the offline rows with PYTHONPATH=DIR (an earlier '
                         'rod_rotor_sim package), alternating, and print new/before ratios')
    ap.add_argument('--play-once', nargs=2, metavar=('SCENARIO', 'OUT'), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.play_once:                  # (the child process of _play)
        out = Path(args.play_once[1])
        out.mkdir(parents=True, exist_ok=True)
        print(*(f'{x:.4f}' for x in offline_play(args.play_once[0], out)))
        return
    print(f'machine: {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}; {host_line()}')
    try:
        _rows(args)
    finally:    # (the memory probe after the runs: it frees what it touched, see _host)
        print(f'after the runs: {host_line(memory=True)}')


def _rows(args) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        if args.before:
            before_rows(args, tmp)
            return
        runs = [offline_play(args.scenario, tmp / f'play{k}') for k in range(args.repeat)]
        wall, cpu, child, sim = min(runs)[:4]
        # the CPU columns: each one's least over the runs (the load moves them less)
        cpu_min, child_min = min(r[1] for r in runs), min(r[2] for r in runs)
        print(f'{"row":18s} {"wall s":>8s} {"CPU s":>8s} {"child CPU s":>12s} {"sim s":>7s} '
              f'{"x real time":>12s}')
        print(f'{"offline play":18s} {wall:8.2f} {cpu:8.2f} {child:12.2f} {sim:7.1f} '
              f'{sim / wall:12.1f}')
        crit = max(cpu_min, child_min)
        print(f'offline play critical path: {crit:.2f} CPU s (least of {args.repeat} runs: '
              f'process {cpu_min:.2f}, analyzer child {child_min:.2f}); {sim / crit:.1f}x real '
              f'time if each had a core to itself; load now {os.getloadavg()[0]:.1f}')
        print(_overlap(runs))
        cmd = ['scenario', 'run', args.scenario, '--no-plots', '--offline']
        best = min(_command(cmd + ['--out', str(tmp / f'cmd{k}')], cwd=tmp)
                   for k in range(args.repeat))
        print(f'{"offline command":18s} {best[0]:8.2f} {best[1]:8.2f} {"":>12s} {sim:7.1f} '
              f'{sim / best[0]:12.1f}')
        print(f'offline command split (best run): {_split(best[2], best[0])}')
        if not args.no_live:
            lwall, lcpu, text = _command(['scenario', 'run', args.scenario, '--no-plots',
                                          '--out', str(tmp / 'live')])
            first = re.search(r'^scenario:\s+([\d.]+) s  first sample$', text, re.M)
            lsim = re.search(r'played ([\d.]+) s of simulation', text)
            lsim = float(lsim.group(1)) if lsim else sim
            print(f'{"live command":18s} {lwall:8.2f} {lcpu:8.2f} {"":>12s} {lsim:7.1f} '
                  f'{lsim / lwall:12.1f}')
            if first:
                print(f'live rig: first sample {float(first.group(1)):.1f} s after the start '
                      '(warm kernel cache)')
            print(f'ratio: offline play {lwall / wall:.1f}x, offline command '
                  f'{lwall / best[0]:.1f}x faster than the live command')
        if args.cold:
            env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp / 'numba_cache'))
            cwall, ccpu, _ = _command(['warmup'], env=env)
            wwall, wcpu, _ = _command(['warmup'], env=env)
            print(f'kernels, empty cache: {cwall:.1f} s wall, {ccpu:.1f} CPU s; then loaded '
                  f'in {wwall:.1f} s ({cwall / wwall:.0f}x)')


def before_rows(args, tmp: Path) -> None:
    """The offline rows, each run with the current package and with --before's, alternating;
    the least of ``--repeat`` runs of each, and new/before ratios.
    """
    root = Path(args.before).resolve()
    if not (root / 'rod_rotor_sim' / '__init__.py').is_file():
        raise SystemExit(f'--before: no rod_rotor_sim package in {root}')
    here = str(Path(__file__).resolve().parents[1])
    envs = {'new': dict(os.environ, PYTHONPATH=here),
            'before': dict(os.environ, PYTHONPATH=str(root))}
    for name, env in envs.items():                  # the kernels: loaded, not measured
        w, _, _ = _command(['warmup'], env=env, cwd=tmp)
        print(f'{name}: kernels ready in {w:.1f} s')
    plays: dict = {k: [] for k in envs}
    cmds: dict = {k: [] for k in envs}
    cmd = ['scenario', 'run', args.scenario, '--no-plots', '--offline']
    for k in range(args.repeat):
        for name, env in envs.items():
            plays[name].append(_play(args.scenario, tmp / f'{name}-play{k}', env))
            cmds[name].append(_command(cmd + ['--out', str(tmp / f'{name}-cmd{k}')], env=env,
                                       cwd=tmp))
    print(f'load now {os.getloadavg()[0]:.1f}; least of {args.repeat} runs each:')
    print(f'{"row":24s} {"wall s":>8s} {"CPU s":>8s} {"child CPU s":>12s} {"x real time":>12s}')
    best = {}
    for name in envs:
        p = plays[name]
        wall, cpu, child, sim = min(r[0] for r in p), min(r[1] for r in p), \
            min(r[2] for r in p), p[0][3]
        c = min(cmds[name])
        best[name] = (wall, cpu, child, c[0], c[1])
        print(f'{"offline play, " + name:24s} {wall:8.2f} {cpu:8.2f} {child:12.2f} '
              f'{sim / wall:12.1f}   {_overlap(p)}')
        print(f'{"offline command, " + name:24s} {c[0]:8.2f} {c[1]:8.2f} {"":>12s} '
              f'{sim / c[0]:12.1f}   {_split(c[2], c[0])}')
    n, b = best['new'], best['before']
    print(f'new / before: play wall {n[0] / b[0]:.2f}x, play process CPU {n[1] / b[1]:.2f}x, '
          f'child CPU {n[2] / b[2]:.2f}x; command wall {n[3] / b[3]:.2f}x, command CPU '
          f'{n[4] / b[4]:.2f}x')


if __name__ == '__main__':
    main()
