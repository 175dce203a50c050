"""Readers of long recordings: ``plot``, ``mcap info`` on an hour-long log against the demo's.

``python -m benchmarks.bench_longlog [--minutes 60] [--demo FILE] [--keep DIR]`` writes, with
``Rosbag2McapWriter.write_batch`` (zstd, the recorder's default), a recording with the rig's
high-rate topics at the live rig's rates -- ``waveform`` (82 blocks/s of 256 float64 rows x 16
fields, 21 kHz), eight Vector3Stamped topics at 160 Hz (displacements, probes, swing),
``keyphasor`` (one per revolution at 2141.8 rpm), ``speed`` 80 Hz, ``/clock`` 50 Hz and the
parameter declarations -- for ``--minutes`` of simulated time, and the same for the 48 s of the
demo (or reads ``--demo FILE``, a real demo recording).  The rotor's motion is a 1X orbit
whose amplitude drifts slowly, plus a 0.5X component and sensor-like noise in the low digits
(so zstd compresses it about as much as real data).  Then, each in its own process (wall time,
CPU = user + system of the process and its threads, and peak resident memory from ``wait4``),
the rows of ``--only`` (:data:`ROWS`; default :data:`DEFAULT_ROWS`) on the demo and the long
log: ``plot --kind trend`` (streamed; target <= 60 s and <= 1 GB for the hour), ``orbit``
(the last revolutions), ``cascade`` (spectra spread over the log), ``centerline``,
``mcap plot``, ``mcap info`` (summary section and indexes; target <= 5 s) and replay's
preparation (``McapLog.channel_stats``, the index alone); the plot of the demo: target
<= 1.5 s.  The load average is printed before and after (wall times on a shared machine
are unreliable: compare the CPU column).  Printed: the long/demo ratios of the same run.
Generating an hour takes 1-3 minutes and ~9 GB of disk (in ``--keep`` or a temporary
folder, removed at the end unless kept).

``--only demo-plots`` runs the floor row (the interpreter, the command's and matplotlib's
imports, one empty figure saved) and every ``plot --kind`` of the demo, and prints each against
the floor measured in the same run (wall and CPU ratios, CPU above the floor); the hour is
written only when a ``long`` row is asked for.

``--before DIR`` runs every row a second time with ``PYTHONPATH=DIR``, alternating with the
current code: DIR holds an earlier version's ``rod_rotor_sim`` package (``git archive COMMIT
rod_rotor_sim | tar -x -C DIR``), and the new/before CPU and wall ratios of the same minutes are
printed (what a change bought, on a machine whose load moves the absolute figures by 2x).

``--compression FILE`` instead measures the recorder's chunk compression choices (zstd, lz4,
none) on the messages of a real recording: size and writer CPU per hour (docs/RECORDING.md).
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

RPM = 2141.8
BLOCK_ROWS = 256
BLOCKS_PER_S = 82
VECTOR_HZ = 160
FIELDS = ['t', 'angle', 'speed_rpm', 'xA', 'yA', 'xO1', 'yO1', 'thx1', 'thy1', 'xO2', 'yO2',
          'thx2', 'thy2', 'xB', 'yB', 'eps_max']
VECTOR_TOPICS = ['bearing_a/displacement', 'bearing_b/displacement', 'disk_1/displacement',
                 'disk_2/displacement', 'bearing_a/probes', 'bearing_b/probes', 'disk_1/swing',
                 'disk_2/swing']
T0_NS = 1_800_000_000_000_000_000


def _motion(t, drift_s: float, rng):
    """Shaft angle [rad] and (x, y) [m] at ``t`` [s]: 1X (amplitude drifting over
    ``drift_s``), 0.5X, noise.
    """
    w = RPM * math.pi / 30.0
    ang = w * t
    a1 = 20e-6 * (1.0 + 0.3 * np.sin(2 * math.pi * t / drift_s))
    x = a1 * np.cos(ang - 0.7) + 3e-6 * np.cos(0.5 * ang) + 1e-8 * rng.standard_normal(t.size)
    y = a1 * np.sin(ang - 0.7) + 2e-6 + 1e-8 * rng.standard_normal(t.size)
    return ang, x, y


def write_log(path: Path, seconds: float, compression: str = 'zstd', *,
              chunk_size: int = 4 << 20, poincare: bool = False) -> dict:
    """Write the synthetic recording (see the module docstring); returns counts.

    ``chunk_size`` [bytes] as the recorder's; ``poincare`` adds the analyzer's
    ``analysis/poincare`` points (one PointStamped per revolution and station).
    """
    from rod_rotor_sim import recording
    from rod_rotor_sim.nodes import cdr
    from rod_rotor_sim.nodes.fast_publish import Vector3StampedEncoder
    from rod_rotor_sim.params.vocabulary import RIG_NAMESPACE as NS
    w = recording.Rosbag2McapWriter(path, compression=compression, overwrite=False,
                                    chunk_size=chunk_size)
    q = [recording.qos_dict(depth=2000)]
    w.add_topic(f'{NS}/waveform', 'sensor_msgs/msg/PointCloud2', q)
    for t in VECTOR_TOPICS:
        w.add_topic(f'{NS}/{t}', 'geometry_msgs/msg/Vector3Stamped', q)
    w.add_topic(f'{NS}/keyphasor', 'sensor_msgs/msg/TimeReference', q)
    w.add_topic(f'{NS}/speed', 'sensor_msgs/msg/JointState', q)
    w.add_topic('/clock', 'rosgraph_msgs/msg/Clock', q)
    w.add_topic('/parameter_events', 'rcl_interfaces/msg/ParameterEvent', q)
    if poincare:
        w.add_topic(f'{NS}/analysis/poincare', 'geometry_msgs/msg/PointStamped', q)
    _declarations(w, T0_NS)
    enc = cdr.WaveformEncoder(FIELDS)
    vec = {t: Vector3StampedEncoder(t.split('/')[0]) for t in VECTOR_TOPICS}
    rng = np.random.default_rng(1)
    fs = BLOCKS_PER_S * BLOCK_ROWS
    rev_s = 60.0 / RPM
    counts = {'messages': 0}
    for k in range(int(math.ceil(seconds))):
        t = k + np.arange(fs) / fs
        ang, x, y = _motion(t, max(seconds / 3, 10.0), rng)
        rows = np.empty((fs, len(FIELDS)))
        rows[:, 0], rows[:, 1], rows[:, 2] = t, ang, RPM
        for c in range(3, len(FIELDS)):
            rows[:, c] = (x if c % 2 else y) * (1.0 + 0.1 * c) + 1e-9 * c
        topics, times, payloads = [], [], []
        for b in range(BLOCKS_PER_S):
            blk = rows[b * BLOCK_ROWS:(b + 1) * BLOCK_ROWS]
            sec, nsec = divmod(int(round(blk[-1, 0] * 1e9)), 1_000_000_000)
            topics.append(f'{NS}/waveform')
            times.append(T0_NS + int(round(blk[-1, 0] * 1e9)))
            payloads.append(enc.encode(sec, nsec, blk))
        w.write_batch(topics, times, payloads)
        tv = k + np.arange(VECTOR_HZ) / VECTOR_HZ
        av, xv, yv = _motion(tv, max(seconds / 3, 10.0), rng)
        ns_t = np.round(tv * 1e9).astype(np.int64)
        sec, nsec = ns_t // 1_000_000_000, ns_t % 1_000_000_000
        for i, topic in enumerate(VECTOR_TOPICS):
            w.write_batch(f'{NS}/{topic}', T0_NS + ns_t,
                          vec[topic].encode_array(sec, nsec, xv * (1 + 0.1 * i), yv))
        kt = np.arange(math.ceil(k / rev_s), math.floor((k + 1) / rev_s) + 1) * rev_s
        kt = kt[(kt >= k) & (kt < k + 1)]
        keys = [cdr.time_reference(int(s), int(round((s % 1) * 1e9)) % 1_000_000_000,
                                   'rotor', int(s), int(round((s % 1) * 1e9)) % 1_000_000_000,
                                   str(int(round(s / rev_s)))) for s in kt]
        w.write_batch(f'{NS}/keyphasor', T0_NS + np.round(kt * 1e9).astype(np.int64), keys)
        if poincare and len(kt):
            _, px, py = _motion(kt, max(seconds / 3, 10.0), rng)
            ns_k = np.round(kt * 1e9).astype(np.int64)
            for st in ('bearing_a', 'bearing_b'):      # a PointStamped is a Vector3Stamped's
                w.write_batch(f'{NS}/analysis/poincare', T0_NS + ns_k,     # bytes
                              Vector3StampedEncoder(st).encode_array(
                                  ns_k // 1_000_000_000, ns_k % 1_000_000_000, px, py))
        ts = k + np.arange(80) / 80
        w.write_batch(f'{NS}/speed', T0_NS + np.round(ts * 1e9).astype(np.int64),
                      [cdr.joint_state(int(s), int(round((s % 1) * 1e9)) % 1_000_000_000,
                                       'rotor', ['shaft'], [RPM * math.pi / 30 * s],
                                       [RPM * math.pi / 30], [0.0]) for s in ts])
        tc = k + np.arange(50) / 50
        w.write_batch('/clock', T0_NS + np.round(tc * 1e9).astype(np.int64),
                      [cdr.clock(int(s), int(round((s % 1) * 1e9)) % 1_000_000_000)
                       for s in tc])
        counts['messages'] = w.message_count
    w.finish()
    return counts


def _declarations(w, log_ns: int) -> None:
    """The simulator's parameter declarations the readers use (probe angles, mark, ...)."""
    from rclpy.serialization import serialize_message
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterValue
    from rod_rotor_sim.params.vocabulary import SIMULATOR_NODE
    values = {'probes.x_angle_deg': 45.0, 'probes.y_angle_deg': -45.0,
              'keyphasor.mark_deg': 0.0, 'bearing.clearance': 1.1e-4, 'gravity': 9.81,
              'probes.sensitivity_v_per_mm': 7.87, 'speed_rpm': RPM}
    ev = ParameterEvent(node=SIMULATOR_NODE, new_parameters=[
        Parameter(name=n, value=ParameterValue(type=3, double_value=v))
        for n, v in values.items()])
    w.write('/parameter_events', serialize_message(ev), log_ns)


#: what every ``plot`` costs whatever it shows: the interpreter, the command's imports and
#: matplotlib's (Figure, Agg: as ``plot`` imports them, through the drawing preload), one
#: empty axes saved as a PNG as ``plot`` saves it (the demo plots are printed as ratios
#: against it, same run)
FLOOR = ('import rod_rotor_sim._threads as t, rod_rotor_sim.cli.plot; '
         't.DrawingPreload().close(); '
         'from matplotlib.figure import Figure; '
         'from matplotlib.backends.backend_agg import FigureCanvasAgg; '
         'f = Figure(figsize=(8, 6)); FigureCanvasAgg(f); f.add_subplot(1, 1, 1); '
         'f.savefig("OUT/floor.png", dpi=110, pil_kwargs={"compress_level": 3})')
#: the display kinds of ``plot`` (analysis.display_figures.KINDS)
PLOT_KINDS = ('trend', 'bode', 'polar', 'orbit', 'full-spectrum', 'cascade', 'waterfall',
              'centerline')

#: the rows: which log, then the command (FILE, OUT replaced) or a Python snippet
ROWS = {
    'demo floor': ('demo', FLOOR),
    **{f'demo {k}': ('demo', f'plot FILE --kind {k} --out OUT') for k in PLOT_KINDS},
    'demo mcap-plot': ('demo', 'mcap plot FILE --out OUT'),
    'demo info': ('demo', 'mcap info FILE'),
    'demo prepare': ('demo', 'import rod_rotor_sim.recording as r; '
                             'assert r.McapLog("FILE").channel_stats()'),
    'long info': ('long', 'mcap info FILE'),
    'long prepare': ('long', 'import rod_rotor_sim.recording as r; '
                             'assert r.McapLog("FILE").channel_stats()'),
    'long orbit': ('long', 'plot FILE --kind orbit --out OUT'),
    'long cascade': ('long', 'plot FILE --kind cascade --out OUT'),
    'long trend': ('long', 'plot FILE --kind trend --out OUT'),
    'long centerline': ('long', 'plot FILE --kind centerline --out OUT'),
    'long mcap-plot': ('long', 'mcap plot FILE --out OUT'),
}
DEFAULT_ROWS = ('demo floor,demo trend,demo orbit,demo cascade,demo info,demo prepare,'
                'long info,long prepare,long orbit,long cascade,long trend')
#: ``--only demo-plots``: the floor and every kind of ``plot`` on the demo (no hour written)
DEMO_PLOTS = ','.join(['demo floor'] + [f'demo {k}' for k in PLOT_KINDS])


def _run(label: str, args: list[str], env: dict | None = None, cwd=None) -> dict:
    """Run a command (in ``cwd``); wall [s], peak RSS [MB], return code."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, cwd=cwd)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    out, err = proc.stdout.read(), proc.stderr.read()
    proc.stdout.close()
    proc.stderr.close()
    res = {'wall': wall, 'rss_mb': usage.ru_maxrss / 1024.0, 'rc': proc.returncode,
           'cpu': usage.ru_utime + usage.ru_stime}
    print(f'  {label:34s} {wall:7.2f} s wall  {res["cpu"]:7.2f} s CPU  '
          f'{res["rss_mb"]:7.0f} MB peak  rc {proc.returncode}', flush=True)
    if proc.returncode not in (0,):
        print('    ' + (err or out).strip().replace('\n', '\n    ')[-800:])
    return res


def _print_demo_plots(r: dict) -> None:
    """Each ``plot`` of the demo against the floor row of the same run (wall and CPU ratios,
    and what the display costs above the floor), if both were run.
    """
    base = r.get('demo floor')
    kinds = [k for k in PLOT_KINDS if f'demo {k}' in r]
    if base is None or not kinds:
        return
    print(f'\nsame run, each demo plot / the floor ({base["wall"]:.2f} s wall, '
          f'{base["cpu"]:.2f} s CPU: interpreter, imports, one empty figure saved):')
    for k in kinds:
        x = r[f'demo {k}']
        print(f'  {k:14s}: {x["wall"]:5.2f} s wall = {x["wall"] / base["wall"]:4.2f}x, '
              f'CPU {x["cpu"]:5.2f} s = {x["cpu"] / base["cpu"]:4.2f}x '
              f'(+{x["cpu"] - base["cpu"]:4.2f} s above the floor), peak {x["rss_mb"]:4.0f} MB')
    worst = max(kinds, key=lambda k: r[f'demo {k}']['wall'])
    print(f'  slowest: {worst}, {r[f"demo {worst}"]["wall"]:.2f} s wall (target <= 1.5 s on '
          'an idle machine; wall times grow with the load, the CPU ratios much less)')


def bench_compression(src: Path, folder: Path) -> None:
    """The recorder's ``compression`` choices on a real recording's messages (the default
    topics): every message of ``src`` written again one at a time with ``write()`` (the
    recorder's path), per choice: file size per hour of recording and the writer's CPU
    (main + compression thread, ``getrusage``) per hour, same run.
    """
    import resource
    from rod_rotor_sim import recording
    log = recording.McapLog(src)
    msgs = [(ch.topic, log.schemas[ch.schema_id].name, m.log_time, m.data)
            for ch, _, m in log.messages()]
    span_s = (msgs[-1][2] - msgs[0][2]) / 1e9 if len(msgs) > 1 else 1.0
    payload = sum(len(m[3]) for m in msgs)
    print(f'compression: {len(msgs)} messages, {payload / 1e6:.1f} MB payload over '
          f'{span_s:.1f} s of log time ({src.name}); per hour = x{3600 / span_s:.0f}')
    base = None
    for comp in ('zstd', 'lz4', 'none'):
        out = folder / f'comp_{comp}.mcap'
        if out.exists():
            out.unlink()
        r0 = resource.getrusage(resource.RUSAGE_SELF)
        t0 = time.perf_counter()
        w = recording.Rosbag2McapWriter(out, compression=comp)
        for topic, ty, t, data in msgs:
            if topic not in w.topics:
                w.add_topic(topic, ty)
            w.write(topic, data, t)
        w.finish()
        wall = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_SELF)
        cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
        size = out.stat().st_size
        per_h = 3600 / span_s
        base = base or (size, cpu)
        print(f'  {comp:5s}: {size / 1e6:7.1f} MB = {size * per_h / 1e9:5.2f} GB per hour '
              f'({size / payload:5.1%} of the payload); writer CPU {cpu:5.2f} s = '
              f'{cpu * per_h / 60:5.1f} CPU-min per hour ({cpu / span_s:6.1%} of a core), '
              f'wall {wall:.2f} s; size x{size / base[0]:.2f}, CPU x{cpu / base[1]:.2f} vs zstd')
        out.unlink()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='python -m benchmarks.bench_longlog')
    ap.add_argument('--compression', metavar='FILE', default=None,
                    help='only measure the recorder\'s compression choices on the messages of '
                         'FILE (a real recording)')
    ap.add_argument('--minutes', type=float, default=60.0, help='simulated length of the long '
                    'log [min] (default 60)')
    ap.add_argument('--demo', default=None, help='a demo recording to compare with (default: '
                    'a synthetic 48 s one)')
    ap.add_argument('--keep', default=None, help='folder for the logs (kept); default temporary')
    ap.add_argument('--only', default=DEFAULT_ROWS, help='comma-separated rows to run (default '
                    f'{DEFAULT_ROWS}; all: {",".join(ROWS)}; demo-plots: the floor and '
                    'every plot kind of the demo)')
    ap.add_argument('--before', default=None, metavar='DIR',
                    help='also run every row with PYTHONPATH=DIR (an earlier rod_rotor_sim '
                         'package), alternating, and print new/before ratios')
    a = ap.parse_args(argv)
    # the package's CLI through the interpreter (not the console script), so that --before's
    # PYTHONPATH decides which rod_rotor_sim runs, the same way for both
    exe = [sys.executable, '-c', 'import sys; from rod_rotor_sim.cli import main; '
           'sys.exit(main())']
    before_env = None
    if a.before:
        if not (Path(a.before) / 'rod_rotor_sim' / '__init__.py').is_file():
            ap.error(f'--before: no rod_rotor_sim package in {a.before}')
        before_env = dict(os.environ, PYTHONPATH=str(Path(a.before).resolve()))
    # the rows checked before anything is written
    rows = a.only.replace('demo-plots', DEMO_PLOTS).split(',')
    for name in rows:
        if name not in ROWS:
            ap.error(f'--only: no row {name!r} (rows: {", ".join(ROWS)}, demo-plots)')
    folder = Path(a.keep).resolve() if a.keep else Path(
        tempfile.mkdtemp(prefix='bench_longlog_'))
    folder.mkdir(parents=True, exist_ok=True)
    if a.compression:
        try:
            bench_compression(Path(a.compression), folder)
        finally:
            if not a.keep:
                shutil.rmtree(folder, ignore_errors=True)
        return 0
    try:
        demo = Path(a.demo).resolve() if a.demo else folder / 'demo48.mcap'
        if not demo.exists():
            t0 = time.perf_counter()
            write_log(demo, 48.0)
            print(f'wrote {demo} (48 s): {demo.stat().st_size / 1e6:.0f} MB in '
                  f'{time.perf_counter() - t0:.1f} s')
        long = folder / f'long{a.minutes:g}min.mcap'
        if any(ROWS[name][0] == 'long' for name in rows) and not long.exists():
            t0 = time.perf_counter()
            n = write_log(long, 60.0 * a.minutes)['messages']
            print(f'wrote {long} ({a.minutes:g} min): {n} messages, '
                  f'{long.stat().st_size / 1e9:.2f} GB in {time.perf_counter() - t0:.1f} s')
        out = folder / 'plots'
        size = (f', long {long.stat().st_size / 1e9:.2f} GB' if long.exists() else '')
        print(f'readers (each in its own process; demo {demo.stat().st_size / 1e6:.0f} MB'
              f'{size}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores):')
        r, rb = {}, {}
        for name in rows:
            which, args = ROWS[name]
            path = str(demo if which == 'demo' else long)
            out.mkdir(parents=True, exist_ok=True)
            cmd = [sys.executable, '-c', args.replace('FILE', path).replace('OUT', str(out))] \
                if args.startswith('import') else \
                exe + [path if x == 'FILE' else str(out) if x == 'OUT' else x
                       for x in args.split()]
            # run in the logs' folder: `python -c` puts the current folder first on sys.path,
            # which from a checkout would shadow --before's package
            if before_env is not None:
                rb[name] = _run(name + ' (before)', cmd, before_env, cwd=folder)
            r[name] = _run(name, cmd, cwd=folder)
        print(f'load average after: {os.getloadavg()[0]:.1f}')
        if rb:
            print(f'\nsame run, new / before ({a.before}):')
            for name in rb:
                n, b = r[name], rb[name]
                print(f'  {name:18s}: CPU {n["cpu"]:5.2f} vs {b["cpu"]:5.2f} s = '
                      f'{n["cpu"] / b["cpu"]:4.2f}x, wall {n["wall"]:5.2f} vs {b["wall"]:5.2f} s '
                      f'= {n["wall"] / b["wall"]:4.2f}x, peak {n["rss_mb"]:4.0f} vs '
                      f'{b["rss_mb"]:4.0f} MB')
        _print_demo_plots(r)
        if not any(name.startswith('long ') for name in r):
            return 0
        ratio = 60.0 * a.minutes / 48.0
        print(f'\nsame run, long ({a.minutes:g} min) / demo (48 s) = {ratio:.0f}x the data '
              '(wall; CPU = user + system of the process and its threads):')
        for name in r:
            if name.startswith('long ') and 'demo ' + name[5:] in r:
                lg, dm = r[name], r['demo ' + name[5:]]
                print(f'  {name[5:]:18s}: {lg["wall"]:6.1f} s vs {dm["wall"]:5.2f} s wall = '
                      f'{lg["wall"] / dm["wall"]:5.1f}x, CPU {lg["cpu"]:5.1f} vs '
                      f'{dm["cpu"]:4.2f} s, peak {lg["rss_mb"]:4.0f} vs {dm["rss_mb"]:3.0f} MB')
        print('  targets: plot of the demo <= 1.5 s; a 1-hour trend <= 60 s and <= 1 GB; '
              'mcap info of the hour <= 5 s')
    finally:
        if not a.keep:
            shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
