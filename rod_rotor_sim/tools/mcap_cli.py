"""``rod-rotor-sim mcap info|plot|recover``: look into, plot and salvage MCAP logs.

- ``info FILE``: topics, types, message counts, rates (from the log times) and the time span;
  whether the file was finished; the parameter changes recorded on ``/parameter_events``.
- ``plot FILE --out DIR``: orbits, Poincaré maps, amplitude spectra and the speed profile of the
  simulator's topics (docs/NODES.md) found in the log; PNG files, paths printed.
- ``recover IN OUT``: copy every complete, intact chunk of an unfinished or damaged file into a
  finished, indexed file.

All reading goes through :class:`rod_rotor_sim.tools.mcap_io.McapLog` (no ROS needed).
"""
from __future__ import annotations

import math
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from rod_rotor_sim.tools import mcap_io


def add_arguments(parser):
    sub = parser.add_subparsers(dest='mcap_command', metavar='<info|plot|recover>')
    sub.required = True
    p = sub.add_parser('info', help='topics, types, counts, rates and time span of a log')
    p.add_argument('file')
    p.add_argument('--params', action=argparse_bool(), default=True,
                   help='list parameter changes (default on; --no-params to skip)')
    p = sub.add_parser('plot', help='orbits, Poincaré maps, spectra and speed profile')
    p.add_argument('file')
    p.add_argument('--out', required=True, help='folder for the PNG files')
    p.add_argument('--window', type=float, default=2.0,
                   help='orbit / spectrum window at the end of each speed plateau [s sim time]')
    p = sub.add_parser('recover', help='salvage the complete chunks of an unfinished file')
    p.add_argument('input')
    p.add_argument('output')


def argparse_bool():
    import argparse
    return argparse.BooleanOptionalAction


def run(args) -> int:
    try:
        if args.mcap_command == 'info':
            return cmd_info(args.file, params=args.params)
        if args.mcap_command == 'plot':
            paths = plot_log(args.file, args.out, window_s=args.window)
            for p in paths:
                print(p)
            return 0 if paths else 1
        if args.mcap_command == 'recover':
            return cmd_recover(args.input, args.output)
    except mcap_io.LogError as exc:
        print(f'rod-rotor-sim mcap {args.mcap_command}: error: {exc}', file=sys.stderr)
        return 1
    return 2


# --------------------------------------------------------------------------------------------
# Statistics

@dataclass
class TopicStats:
    topic: str
    type_name: str
    count: int = 0
    first_ns: int = 0
    last_ns: int = 0
    bytes: int = 0

    @property
    def rate_hz(self) -> float:
        """Mean message rate over the topic's own span (log time) [Hz]."""
        span = (self.last_ns - self.first_ns) / 1e9
        return (self.count - 1) / span if self.count > 1 and span > 0 else 0.0


@dataclass
class LogSummary:
    path: Path
    size: int
    complete: bool
    problems: list
    topics: dict[str, TopicStats] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None
    library: str = ''
    profile: str = ''
    has_rosbag2_metadata: bool = False

    @property
    def messages(self) -> int:
        return sum(t.count for t in self.topics.values())

    @property
    def duration_s(self) -> float:
        return ((self.end_ns - self.start_ns) / 1e9) if self.start_ns is not None else 0.0


def summarize(path) -> LogSummary:
    """Counts, rates and span of every topic (reads what is readable, notes problems)."""
    log = mcap_io.McapLog(path)
    topics: dict[str, TopicStats] = {}
    lo = hi = None
    for ch, schema, msg in log.messages(partial=True):
        st = topics.get(ch.topic)
        if st is None:
            st = topics[ch.topic] = TopicStats(ch.topic, schema.name if schema else '?',
                                               first_ns=msg.log_time, last_ns=msg.log_time)
        st.count += 1
        st.bytes += len(msg.data)
        st.first_ns = min(st.first_ns, msg.log_time)
        st.last_ns = max(st.last_ns, msg.log_time)
        lo = msg.log_time if lo is None else min(lo, msg.log_time)
        hi = msg.log_time if hi is None else max(hi, msg.log_time)
    for ch in log.channels.values():        # channels without messages still show up
        if ch.topic not in topics:
            schema = log.schemas.get(ch.schema_id)
            topics[ch.topic] = TopicStats(ch.topic, schema.name if schema else '?')
    return LogSummary(log.path, log.size, log.scan.complete, list(log.scan.problems), topics,
                      lo, hi, log.header.library if log.header else '',
                      log.header.profile if log.header else '',
                      'rosbag2' in log.metadata)


@dataclass
class ParamChange:
    log_ns: int            # when the recorder received the event (Unix time)
    stamp_s: float         # the event's own stamp [s] (the node's clock)
    node: str
    name: str
    value: object
    kind: str              # 'new', 'changed', 'deleted'


def parameter_value(pv):
    """Plain Python value of an rcl_interfaces/ParameterValue (decoded object)."""
    t = pv.type
    return {1: pv.bool_value, 2: pv.integer_value, 3: pv.double_value, 4: pv.string_value,
            5: bytes(pv.byte_array_value), 6: list(pv.bool_array_value),
            7: list(pv.integer_array_value), 8: list(pv.double_array_value),
            9: list(pv.string_array_value)}.get(t)


def decoded_messages(path, wanted):
    """Yield ``(channel, schema, message, decoded)`` for channels where ``wanted(topic, type)``."""
    from mcap_ros2.decoder import DecoderFactory
    factory = DecoderFactory()
    log = mcap_io.McapLog(path)
    cache = {}
    for ch, schema, msg in log.messages(partial=True):
        ok = cache.get(ch.id)
        if ok is None:
            ok = cache[ch.id] = bool(schema) and wanted(ch.topic, schema.name)
        if not ok:
            continue
        dec = factory.decoder_for(ch.message_encoding, schema)
        if dec is None:
            continue
        yield ch, schema, msg, dec(msg.data)


def parameter_changes(path, include_new=False) -> list[ParamChange]:
    """Parameter changes recorded on ``/parameter_events`` (declarations only if asked)."""
    out = []
    for _, _, msg, ev in decoded_messages(
            path, lambda t, ty: t == '/parameter_events'
            and ty == 'rcl_interfaces/msg/ParameterEvent'):
        stamp = ev.stamp.sec + ev.stamp.nanosec * 1e-9
        groups = [('changed', ev.changed_parameters), ('deleted', ev.deleted_parameters)]
        if include_new:
            groups.insert(0, ('new', ev.new_parameters))
        for kind, params in groups:
            for p in params:
                out.append(ParamChange(msg.log_time, stamp, ev.node, p.name,
                                       parameter_value(p.value), kind))
    return out


def _fmt_value(v):
    if isinstance(v, float):
        return f'{v:.6g}'
    return repr(v) if isinstance(v, str) else str(v)


def cmd_info(path, params=True) -> int:
    s = summarize(path)
    print(f'file      : {s.path} ({s.size / 1e6:.2f} MB)')
    print(f'profile   : {s.profile or "?"}   library: {s.library or "?"}   '
          f'rosbag2 metadata: {"yes" if s.has_rosbag2_metadata else "no"}')
    state = 'finished' if s.complete and not s.problems else 'NOT finished / damaged'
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
                      f'{_fmt_value(c.value)}' + ('' if c.kind == 'changed' else f' ({c.kind})'))
    return 0 if not s.problems else 3


def _utc(ns):
    from datetime import datetime, timezone
    return datetime.fromtimestamp(ns / 1e9, tz=timezone.utc).strftime('%Y-%m-%d %H:%M:%S.%f')[:-3]


def cmd_recover(src, dst) -> int:
    r = mcap_io.recover(src, dst)
    print(f'recovered {r.messages} messages from {r.chunks_ok} complete chunk(s) of {src}'
          f' -> {dst}')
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


# --------------------------------------------------------------------------------------------
# Plots

STATIONS = ('bearing_a', 'bearing_b', 'disk_1', 'disk_2')


@dataclass
class Series:
    t: list = field(default_factory=list)
    x: list = field(default_factory=list)
    y: list = field(default_factory=list)


def collect(path):
    """One pass: displacement, speed, keyphasor, analyzer Poincaré, parameter changes."""
    disp: dict[str, Series] = defaultdict(Series)
    poincare: dict[str, Series] = defaultdict(Series)
    speed = Series()
    speed_log = []          # (log_ns, sim_s) pairs, to put parameter changes on the sim axis
    keys = []
    changes = []

    def wanted(topic, ty):
        return (ty == 'geometry_msgs/msg/Vector3Stamped' and topic.endswith('/displacement')) \
            or (ty == 'sensor_msgs/msg/JointState' and topic.endswith('/speed')) \
            or (ty == 'sensor_msgs/msg/TimeReference' and topic.endswith('/keyphasor')) \
            or (ty == 'geometry_msgs/msg/PointStamped' and topic.endswith('/analysis/poincare')) \
            or (ty == 'rcl_interfaces/msg/ParameterEvent')

    for ch, schema, msg, m in decoded_messages(path, wanted):
        ty = schema.name
        if ty == 'geometry_msgs/msg/Vector3Stamped':
            s = disp[ch.topic.rsplit('/displacement', 1)[0].lstrip('/')]
            s.t.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)
            s.x.append(m.vector.x)
            s.y.append(m.vector.y)
        elif ty == 'sensor_msgs/msg/JointState':
            t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
            if m.velocity:
                speed.t.append(t)
                speed.x.append(m.velocity[0] * 60.0 / (2 * math.pi))
                speed_log.append((msg.log_time, t))
        elif ty == 'sensor_msgs/msg/TimeReference':
            keys.append(m.time_ref.sec + m.time_ref.nanosec * 1e-9)
        elif ty == 'geometry_msgs/msg/PointStamped':
            ns = ch.topic.rsplit('/analysis/poincare', 1)[0].lstrip('/')
            s = poincare[f'{ns}/{m.header.frame_id}' if ns else m.header.frame_id]
            s.t.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)
            s.x.append(m.point.x)
            s.y.append(m.point.y)
        elif ty == 'rcl_interfaces/msg/ParameterEvent':
            for p in m.changed_parameters:
                changes.append((msg.log_time, m.node, p.name, parameter_value(p.value)))
    return disp, poincare, speed, speed_log, keys, changes


def plateaus(t, rpm, tol_rpm=2.0, min_len_s=0.5):
    """Intervals [t0, t1] [s] where the speed stays within ``tol_rpm`` of its start value."""
    out = []
    i = 0
    n = len(t)
    while i < n:
        j = i
        while j + 1 < n and abs(rpm[j + 1] - rpm[i]) <= tol_rpm:
            j += 1
        if t[j] - t[i] >= min_len_s:
            out.append((t[i], t[j], sum(rpm[i:j + 1]) / (j + 1 - i)))
        i = j + 1
    return out


def plot_log(path, out_dir, window_s=2.0) -> list[Path]:
    """Write orbits.png, poincare.png, spectra.png, speed.png (those with data); return paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    disp, poin, speed, speed_log, keys, changes = collect(path)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    plats = plateaus(speed.t, speed.x) if speed.t else []
    if not plats and speed.t:
        plats = [(speed.t[0], speed.t[-1], float(np.mean(speed.x)))]
    names = sorted(disp)

    def windows():
        # the last window_s seconds of every plateau (settled motion), or of the whole log
        if plats:
            return [(max(a, b - window_s), b, f'{rpm:.0f} rpm') for a, b, rpm in plats]
        t_end = max(s.t[-1] for s in disp.values())
        return [(t_end - window_s, t_end, 'end of log')]

    if names:
        wins = windows()
        fig, axes = plt.subplots(1, len(names), figsize=(4 * len(names), 4), squeeze=False)
        for ax, name in zip(axes[0], names):
            s = disp[name]
            t, x, y = np.asarray(s.t), np.asarray(s.x) * 1e6, np.asarray(s.y) * 1e6
            for a, b, label in wins:
                k = (t >= a) & (t <= b)
                if k.any():
                    ax.plot(x[k], y[k], lw=0.7, label=label)
            ax.set_title(name)
            ax.set_xlabel('x [µm]')
            ax.set_ylabel('y [µm] (down +)')
            ax.set_aspect('equal', adjustable='datalim')
            ax.invert_yaxis()
        axes[0][0].legend(fontsize=7)
        fig.suptitle(f'Orbits (last {window_s:g} s of each speed plateau) — {Path(path).name}')
        fig.tight_layout()
        written.append(_save(fig, out / 'orbits.png'))

        fig, axes = plt.subplots(1, len(names), figsize=(4 * len(names), 3.5), squeeze=False)
        for ax, name in zip(axes[0], names):
            s = disp[name]
            t, x = np.asarray(s.t), np.asarray(s.x)
            for a, b, label in wins:
                k = (t >= a) & (t <= b)
                if k.sum() < 16:
                    continue
                seg = x[k] - x[k].mean()
                fs = (k.sum() - 1) / (t[k][-1] - t[k][0])
                amp = 2.0 * np.abs(np.fft.rfft(seg * np.hanning(len(seg)))) / \
                    np.hanning(len(seg)).sum()
                f = np.fft.rfftfreq(len(seg), 1.0 / fs)
                ax.semilogy(f, amp * 1e6 + 1e-9, lw=0.7, label=label)
            ax.set_title(f'{name} x')
            ax.set_xlabel('frequency [Hz]')
            ax.set_ylabel('amplitude [µm]')
            ax.set_xlim(0, 200)
        axes[0][0].legend(fontsize=7)
        fig.suptitle('Amplitude spectra (Hann window, x direction)')
        fig.tight_layout()
        written.append(_save(fig, out / 'spectra.png'))

    # Poincaré: the analyzer's points if logged, else displacement sampled at keyphasor times
    if not poin and keys and names:
        for name in names:
            s = disp[name]
            t = np.asarray(s.t)
            kk = [k for k in keys if t[0] <= k <= t[-1]]
            if kk:
                poin[name] = Series(list(kk), list(np.interp(kk, t, s.x)),
                                    list(np.interp(kk, t, s.y)))
    if poin:
        pnames = sorted(poin)
        fig, axes = plt.subplots(1, len(pnames), figsize=(4 * len(pnames), 4), squeeze=False)
        for ax, name in zip(axes[0], pnames):
            s = poin[name]
            t, x, y = np.asarray(s.t), np.asarray(s.x) * 1e6, np.asarray(s.y) * 1e6
            if plats:
                for a, b, rpm in plats:
                    k = (t >= a) & (t <= b)
                    if k.any():
                        ax.plot(x[k], y[k], '.', ms=3, label=f'{rpm:.0f} rpm')
            else:
                ax.plot(x, y, '.', ms=3)
            ax.set_title(name)
            ax.set_xlabel('x [µm]')
            ax.set_ylabel('y [µm]')
            ax.invert_yaxis()
        if plats:
            axes[0][0].legend(fontsize=7)
        fig.suptitle('Poincaré maps (once per revolution)')
        fig.tight_layout()
        written.append(_save(fig, out / 'poincare.png'))

    if speed.t:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(speed.t, speed.x, lw=1.0)
        if speed_log:
            lg = np.array([p[0] for p in speed_log], dtype=float)
            st = np.array([p[1] for p in speed_log])
            for log_ns, node, name, value in changes:
                ts = float(np.interp(float(log_ns), lg, st))
                ax.axvline(ts, color='0.6', ls='--', lw=0.8)
                ax.annotate(f'{name}={_fmt_value(value)}', (ts, ax.get_ylim()[1]),
                            rotation=90, va='top', ha='right', fontsize=7)
        ax.set_xlabel('simulation time [s]')
        ax.set_ylabel('speed [rpm]')
        ax.set_title('Speed profile and parameter changes')
        fig.tight_layout()
        written.append(_save(fig, out / 'speed.png'))
    if not written:
        print(f'{path}: no simulator topics to plot (displacement, speed, keyphasor, '
              'analysis/poincare)', file=sys.stderr)
    return written


def _save(fig, path):
    import matplotlib.pyplot as plt
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
