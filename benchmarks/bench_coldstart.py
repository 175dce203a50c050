"""The live rig's start-up to the first sample on a fresh install (an empty numba cache) against
the same start-up with the kernels cached (the baseline), measured in one run.

    python -m benchmarks.bench_coldstart [--scenario demo] [--warm-only] [--kernels]
                                         [--before DIR] [--repeat N] [--warmups]

Each row starts the live rig of the scenario (recorder, analyzer, monitor, the kernel warm-up
and the simulator, :class:`~rod_rotor_sim.scenario.live.Rig`) with ``NUMBA_CACHE_DIR`` set to a
fresh temporary folder, stops it at the first sample, then starts it again on the now filled
folder (warm).  Printed per row: the wall time of each progress line the rig printed (its
stages), the first sample, the CPU seconds each process had used by then (``/proc``; the
finished warm-ups from their exit status) and the load average.  The ratio cold / warm is the
number to read: with other work on the machine the absolute wall times move, and the CPU
columns say what the start-up itself costs.  ``--kernels``: also the kernel compile alone
(``rod-rotor-sim warmup`` into an empty cache, then loaded from it), per compile group.
``--before DIR``: every row also with an earlier checkout's package (``DIR``: a folder holding
``rod_rotor_sim/``, first on ``PYTHONPATH`` of the rig's processes, and ``config/`` and
``scenarios/``, e.g. links to this checkout's: the package finds them beside itself; ``git
archive`` of the package alone has neither), the two alternating
(``--repeat`` pairs), each row in a child process of its own, and the new / before ratios of
the first sample's wall time and of the CPU by then: the load moves both, the ratio less.
``--warmups``: instead of the rig, only its two kernel warm-ups, started together into an
empty cache as the rig starts them, each printing at every stage the user-space instructions
of its compiling thread (a perf counter; the critical path is the step's process until the
step is compiled), its CPU and wall seconds; with ``--before DIR`` also DIR's, alternating.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks._host import host_line


def _proc_cpu(pid: int) -> float:
    """User + system CPU seconds of a live process (``/proc/PID/stat``), NaN if gone."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return float('nan')
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def start_once(scenario, out: Path, cache: Path) -> dict:
    """Start the scenario's live rig with ``NUMBA_CACHE_DIR=cache``, stop it at the first
    sample.  Returns ``{'stages': [(s, text)], 'first': s, 'cpu': {proc: s}, 'load': x}``.
    """
    from rod_rotor_sim.scenario.live import LiveBackend
    os.environ['NUMBA_CACHE_DIR'] = str(cache)
    backend = LiveBackend(scenario, out, out / 'start.mcap', log=lambda m: None)
    rig = backend.rig
    stages = []
    t0 = time.monotonic()
    own0, kids0 = time.process_time(), _children_cpu()

    def log(text):
        m = re.match(r'^\w+:\s+([\d.]+) s  (.*)$', text)
        stages.append((time.monotonic() - t0, m.group(2) if m else text))
    try:
        rig.start(log=log)
        first = time.monotonic() - t0
        cpu = {name: _proc_cpu(p.pid) for name, p in rig.procs.items()}
        # the warm-ups: those still running from /proc, the finished ones (reaped by the rig)
        # in RUSAGE_CHILDREN
        running = rig.warm.values() if isinstance(rig.warm, dict) else ()  # (older rig: one)
        cpu['warm-ups'] = sum(_proc_cpu(p.pid) for p in running) + _children_cpu() - kids0
        cpu['engine (this process)'] = time.process_time() - own0
    finally:
        rig.stop()
        os.environ.pop('NUMBA_CACHE_DIR', None)
    return {'stages': stages, 'first': first, 'cpu': cpu, 'load': os.getloadavg()[0]}


def kernels_once(cache: Path) -> tuple[float, float, str]:
    """``rod-rotor-sim warmup`` with ``NUMBA_CACHE_DIR=cache``: (wall s, CPU s, its output)."""
    exe = Path(sys.executable).parent / 'rod-rotor-sim'
    cmd = [str(exe)] if exe.exists() else [sys.executable, '-m', 'rod_rotor_sim.cli']
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    cpu0, t0 = _children_cpu(), time.monotonic()
    res = subprocess.run(cmd + ['warmup'], capture_output=True, text=True, env=env)
    if res.returncode != 0:
        raise SystemExit(f'warmup: exit {res.returncode}\n{res.stdout}{res.stderr}')
    return time.monotonic() - t0, _children_cpu() - cpu0, res.stdout


#: a child of --warmups: one warm-up (argv[1]: film or all) with a line per stage
_WARMUP_STAGES = '''
import fcntl, os, struct, sys, time
from benchmarks.bench_support import InstructionCounter
from rod_rotor_sim.scenario import live
counter = InstructionCounter()          # opened disabled: reset and enable it (perf ioctls)
if counter.ok:
    fcntl.ioctl(counter.fd, 0x2403, 0)
    fcntl.ioctl(counter.fd, 0x2400, 0)
t0 = time.monotonic()
def progress(text):
    n = struct.unpack('Q', os.read(counter.fd, 8))[0] / 1e9 if counter.ok else float('nan')
    print(f'{sys.argv[1]:4s} {n:6.2f} G  CPU {time.process_time():5.1f} s  '
          f'wall {time.monotonic() - t0:5.1f} s  {text}', flush=True)
(live.warm_up_film if sys.argv[1] == 'film' else live.warm_up)(progress=progress)
'''


def warmups_once(package: Path | None, cache: Path) -> list[str]:
    """Both warm-ups of the rig (film and all) started together with ``NUMBA_CACHE_DIR=cache``
    and ``package`` (None: this checkout's) first on the path: their stage lines in the order
    they came.
    """
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=os.pathsep.join(
        str(p) for p in ([package] if package else []) + [root]))
    procs = [subprocess.Popen([sys.executable, '-c', _WARMUP_STAGES, group], env=env,
                              stdout=subprocess.PIPE, text=True) for group in ('film', 'all')]
    lines = []
    for p in procs:
        out, _ = p.communicate()
        if p.returncode != 0:
            raise SystemExit(f'warm-up: exit {p.returncode}')
        lines += out.splitlines()
    return sorted(lines, key=lambda line: float(line.split('wall')[1].split()[0]))


def _warmups(args) -> None:
    rows = [('new', None)] + ([('before', Path(args.before).resolve())] if args.before else [])
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeat):
            for name, pkg in (rows if rep % 2 == 0 else rows[::-1]):
                print(f'\n{name} #{rep + 1}: both warm-ups into an empty cache, load '
                      f'{os.getloadavg()[0]:.1f}')
                for line in warmups_once(pkg, Path(tmp) / f'cache_{name}_{rep}'):
                    print(f'  {line}')


def _print_row(name: str, r: dict, base: dict | None) -> None:
    ratio = f' ({r["first"] / base["first"]:.2f}x warm)' if base else ''
    print(f'\n{name}: first sample {r["first"]:.1f} s{ratio}, load {r["load"]:.1f}')
    for t, text in r['stages']:
        print(f'  {t:6.1f} s  {text}')
    total = sum(v for v in r['cpu'].values() if v == v)
    print('  CPU s by then: ' + ', '.join(f'{k} {v:.1f}' for k, v in r['cpu'].items())
          + f'; total {total:.1f}')


def _row_in_child(scenario: str, cache: Path, out: Path, package: Path | None) -> dict:
    """:func:`start_once` in a child process whose ``rod_rotor_sim`` is ``package``'s (None:
    this checkout's); the rig's processes inherit its ``PYTHONPATH``.
    """
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        str(p) for p in ([package] if package else []) + [root]))
    res = subprocess.run([sys.executable, str(Path(__file__).resolve()), '--row', str(out),
                          '--cache', str(cache), '--scenario', scenario],
                         capture_output=True, text=True, env=env, cwd=out.parent)
    if res.returncode != 0:
        raise SystemExit(f'row {out.name}: exit {res.returncode}\n{res.stdout}{res.stderr}')
    return json.loads(res.stdout.strip().splitlines()[-1])


def _compare(args) -> None:
    """``--before``: new and before rows alternating, each cold then warm on its own cache."""
    before = Path(args.before).resolve()
    if not (before / 'rod_rotor_sim' / '__init__.py').is_file():
        raise SystemExit(f'--before {before}: no rod_rotor_sim package there')
    for need in ('config', 'scenarios'):      # what its rows look the scenario and rotor up in
        if not (before / need).is_dir():
            raise SystemExit(f'--before {before}: no {need}/ there (link this checkout\'s)')
    ratios = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for rep in range(args.repeat):
            order = [('new', None), ('before', before)]
            if rep % 2:
                order.reverse()
            got = {}
            for name, pkg in order:
                cache = tmp / f'cache_{name}_{rep}'
                cold = _row_in_child(args.scenario, cache, tmp / f'{name}_{rep}_cold', pkg)
                warm = _row_in_child(args.scenario, cache, tmp / f'{name}_{rep}_warm', pkg)
                _print_row(f'{name} #{rep + 1} warm', warm, None)
                _print_row(f'{name} #{rep + 1} cold (empty numba cache)', cold, warm)
                got[name] = cold
            cpu = {k: sum(v for v in r['cpu'].values() if v == v) for k, r in got.items()}
            ratios.append((got['new']['first'] / got['before']['first'],
                           cpu['new'] / cpu['before']))
            print(f'\npair {rep + 1}: cold first sample new {got["new"]["first"]:.1f} s, '
                  f'before {got["before"]["first"]:.1f} s: {ratios[-1][0]:.2f}; CPU by then '
                  f'{cpu["new"]:.1f} vs {cpu["before"]:.1f} s: {ratios[-1][1]:.2f}')
    print('\nnew / before, cold first sample (wall, CPU): '
          + ', '.join(f'{w:.2f} {c:.2f}' for w, c in ratios))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--scenario', default='demo')
    ap.add_argument('--warm-only', action='store_true',
                    help='only the warm start (the cache filled first, not measured)')
    ap.add_argument('--kernels', action='store_true',
                    help='also the kernel compile alone (rod-rotor-sim warmup), cold and warm')
    ap.add_argument('--before', default=None, metavar='DIR',
                    help="also an earlier checkout's package (DIR/rod_rotor_sim), alternating")
    ap.add_argument('--repeat', type=int, default=1, help='--before: pairs (default 1)')
    ap.add_argument('--warmups', action='store_true',
                    help="only the rig's two warm-ups: instructions at each stage")
    ap.add_argument('--row', default=None, help=argparse.SUPPRESS)     # a child's one row
    ap.add_argument('--cache', default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    from rod_rotor_sim.scenario.timeline import load_scenario
    sc = load_scenario(args.scenario)
    if args.row:
        out = Path(args.row)
        print(json.dumps(start_once(sc, out, Path(args.cache))))
        return
    print(f'machine: {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}; scenario '
          f'{sc.name}, bearing {sc.bearing or "(config)"}; {host_line()}')
    if args.warmups:
        _warmups(args)
        return
    if args.before:
        _compare(args)
        return
    try:
        _rows(args, sc)
    finally:    # (the memory probe after the runs: it frees what it touched, see _host)
        print(f'after the runs: {host_line(memory=True)}')


def _rows(args, sc) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cache = tmp / 'numba_cache'
        cold = None
        if args.warm_only:
            kernels_once(cache)
        else:
            cold = start_once(sc, tmp / 'cold', cache)
        warm = start_once(sc, tmp / 'warm', cache)
        _print_row('warm (kernels cached; the baseline)', warm, None)
        if cold is not None:
            _print_row('cold (empty numba cache: a fresh install)', cold, warm)
        if args.kernels:
            kc = tmp / 'kernels_cache'
            cw, cc, text = kernels_once(kc)
            ww, wc, _ = kernels_once(kc)
            print(f'\nkernels alone (rod-rotor-sim warmup): empty cache {cw:.1f} s wall, '
                  f'{cc:.1f} CPU s; loaded {ww:.1f} s wall, {wc:.1f} CPU s ({cw / ww:.0f}x)')
            for line in text.splitlines():
                print(f'  {line}')


if __name__ == '__main__':
    main()
