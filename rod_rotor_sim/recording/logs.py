"""What is in a log: topic statistics, recorded parameter changes, the simulator's series and
the standard plots (orbits, Poincaré maps, spectra, speed profile).  The logic behind
``rod-rotor-sim mcap info|plot`` and the demo summary; no ROS needed (mcap_ros2 decodes CDR).
"""
from __future__ import annotations

import math
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from .arrays import parameter_value
from .reader import Block, McapLog, merged_messages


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
    verified: bool = True           # every chunk read (False: from the summary section)

    @property
    def messages(self) -> int:
        return sum(t.count for t in self.topics.values())

    @property
    def duration_s(self) -> float:
        return ((self.end_ns - self.start_ns) / 1e9) if self.start_ns is not None else 0.0


def summarize(path, verify: bool = False) -> LogSummary:
    """Counts, rates and span of every topic (reads what is readable, notes problems).

    A finished file is summarised from its summary section and MessageIndex records (no
    message is read: seconds for an hour-long log); an unfinished or damaged one, or any file
    with ``verify``, by a tolerant pass over every chunk (CRC-checked: damage inside the data
    section, which the summary cannot show, is found and located).
    """
    log = McapLog(path)
    stats = None if verify else log.channel_stats()
    if stats is not None:
        topics = {}
        for cid, ch in sorted(log.channels.items()):
            schema = log.schemas.get(ch.schema_id)
            n, lo, hi, nb = stats.get(cid, (0, 0, 0, 0))
            st = topics.get(ch.topic)
            if st is None:
                topics[ch.topic] = TopicStats(ch.topic, schema.name if schema else '?', n, lo,
                                              hi, nb)
            elif n:                         # one topic on two channels: merged
                st.first_ns = min(st.first_ns, lo) if st.count else lo
                st.last_ns = max(st.last_ns, hi)
                st.count += n
                st.bytes += nb
        spans = [(t.first_ns, t.last_ns) for t in topics.values() if t.count]
        return LogSummary(log.path, log.size, True, [], topics,
                          min(a for a, _ in spans) if spans else None,
                          max(b for _, b in spans) if spans else None,
                          log.header.library if log.header else '',
                          log.header.profile if log.header else '', 'rosbag2' in log.metadata,
                          verified=False)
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


def decoded_messages(path, wanted, report_damage: bool = True, blocks=None):
    """Yield ``(channel, schema, message, decoded)`` for channels where ``wanted(topic, type)``.

    Only those channels are read (through the index of a finished file).  Channels where
    ``blocks(topic, type)`` come as ``(channel, schema, Block, None)`` instead, one
    :class:`~.reader.Block` per chunk, for a caller that decodes them as arrays
    (:mod:`.arrays`).  A truncated or damaged log yields what is intact; with
    ``report_damage`` the problems found (byte offset and kind) are said once on stderr at the
    end, so a display drawn from such a log never passes for a complete one.
    """
    from mcap_ros2.decoder import DecoderFactory
    factory = DecoderFactory()
    log = McapLog(path)
    decoders = {}
    bad = set()
    for ch, schema, msg in _wanted_items(log, wanted, blocks):
        if isinstance(msg, Block):
            yield ch, schema, msg, None
            continue
        if ch.id not in decoders:
            try:
                decoders[ch.id] = factory.decoder_for(ch.message_encoding, schema)
            except Exception as exc:        # a damaged schema text: skip the topic, say so
                decoders[ch.id] = None
                _report(path, f'{ch.topic}: schema {schema.name} unusable ({exc}); topic '
                              'skipped')
        dec = decoders[ch.id]
        if dec is None:
            continue
        try:
            m = dec(msg.data)
        except Exception as exc:            # damaged payload (salvaged data): skip it
            if ch.id not in bad:            # once per topic: a damaged log is not a flood
                bad.add(ch.id)
                _report(path, f'{ch.topic}: a message at log time {msg.log_time} does not '
                              f'decode ({type(exc).__name__}); such messages are skipped')
            continue
        yield ch, schema, msg, m
    if report_damage and log.scan.problems:
        for problem in log.scan.problems:
            _report(path, f'{problem}; read what is intact before it (salvage: rod-rotor-sim '
                          f'mcap recover {path} OUT.mcap)')


def _wanted_items(log, wanted, blocks):
    """``(channel, schema, Message or Block)`` of the wanted channels (see decoded_messages)."""
    def want(c, sc):
        return bool(sc) and bool(wanted(c.topic, sc.name))
    if blocks is None:
        yield from log.messages(partial=True, wanted=want)
        return
    for group in log.chunk_groups(want, partial=True):
        rest = []
        for b in group:
            if blocks(b.channel.topic, b.schema.name):
                yield b.channel, b.schema, b
            else:
                rest.append(b)
        yield from merged_messages(rest)


def _report(path, text):
    print(f'{path}: {text}', file=sys.stderr)


def parameter_changes(path, include_new=False) -> list[ParamChange]:
    """Parameter changes recorded on ``/parameter_events`` (declarations only if asked)."""
    out = []
    for _, _, msg, ev in decoded_messages(
            path, lambda t, ty: t == '/parameter_events'
            and ty == 'rcl_interfaces/msg/ParameterEvent', report_damage=False):
        stamp = ev.stamp.sec + ev.stamp.nanosec * 1e-9
        groups = [('changed', ev.changed_parameters), ('deleted', ev.deleted_parameters)]
        if include_new:
            groups.insert(0, ('new', ev.new_parameters))
        for kind, params in groups:
            for p in params:
                out.append(ParamChange(msg.log_time, stamp, ev.node, p.name,
                                       parameter_value(p.value), kind))
    return out


def format_value(v) -> str:
    """A parameter value as the logs and summaries print it (6 significant digits)."""
    if isinstance(v, float):
        return f'{v:.6g}'
    return repr(v) if isinstance(v, str) else str(v)


# --------------------------------------------------------------------------------------------
# Plots

@dataclass
class Series:
    t: list = field(default_factory=list)
    x: list = field(default_factory=list)
    y: list = field(default_factory=list)


def collect(path, window_s: float | None = None):
    """Displacement, speed, keyphasor, analyzer Poincaré, parameter changes of a log.

    Only these channels are read (through the index of a finished file), every high-rate
    one decoded a chunk at a time as arrays (:mod:`.arrays`; ``Series`` of the displacement
    and Poincaré topics hold numpy arrays).  With ``window_s`` (what :func:`plot_log` draws
    from the displacement: the last ``window_s`` of each speed plateau) a finished file is
    read in two passes: everything but the displacement, then the displacement of those
    windows only (their chunks), so memory does not grow with the log's length.  A log
    with a keyphasor but no analyzer Poincaré topic has its maps sampled from the
    displacement (:func:`plot_log`): then the first pass also reads the displacement, kept
    only where the sampling at the key pulses needs it (:class:`_KeySampler`), and the
    Poincaré series returned are those samples (equal to sampling the whole displacement).
    """
    import numpy as np
    log = McapLog(path)
    got = _Collected()
    two_pass = window_s is not None and log.indexed()
    log_ranges, sampled = None, {}
    if two_pass:
        got.sampler = _KeySampler() if _samples_poincare(log) else None
        got.read(log, path,
                 lambda topic, ty: not _is_disp(topic, ty) or got.sampler is not None)
        if got.sampler is not None:
            sampled = got.sampler.poincare(got.keys)
            got.sampler = None
        if sampled is not None:     # (None: key pulses out of order: the displacement whole)
            log_ranges = _plateau_ranges(got, window_s, sampled=bool(sampled))
        sampled = sampled or {}
    # after a first pass only the displacement is left to read (of the windows, or whole:
    # the rest read again doubled the key pulses and the speed profile)
    got.read(log, path, (lambda topic, ty: _is_disp(topic, ty)) if two_pass else None,
             log_ranges)

    def joined(parts):
        out = {}
        for name, ps in parts.items():
            t, x, y = (np.concatenate(c) for c in zip(*ps))
            o = np.argsort(t, kind='stable')
            out[name] = Series(t[o], x[o], y[o])
        return out
    disp = defaultdict(Series, joined(got.disp))
    poincare = defaultdict(Series, joined(got.poin))
    poincare.update(sampled)
    return disp, poincare, got.speed, got.speed_log, got.keys, got.changes


def _samples_poincare(log) -> bool:
    """True if :func:`plot_log` samples the Poincaré maps from the displacement: a finished
    log with a keyphasor topic and no analyzer Poincaré topic (from its summary section).
    """
    types = {cid: (log.schemas[ch.schema_id].name if ch.schema_id in log.schemas else '')
             for cid, ch in log.channels.items()}
    tops = [(ch.topic, types[cid]) for cid, ch in log.channels.items()]
    return any(ty == 'sensor_msgs/msg/TimeReference' and t.endswith('/keyphasor')
               for t, ty in tops) and not any(
        ty == 'geometry_msgs/msg/PointStamped' and t.endswith('/analysis/poincare')
        for t, ty in tops)


class _KeySampler:
    """The displacement reduced, block by block as it is read, to the samples that
    ``numpy.interp`` at the key pulses needs: for every pulse, the last sample at or before
    it and the first after it (all samples at those instants), plus each block's first and
    last instants (a pulse's neighbours may lie in other blocks).  Sampling these equals
    sampling the whole displacement, which is never held (an hour of four 160-Hz stations:
    ~0.5 GB before).

    A block is reduced once a pulse later than its last sample has arrived: the pulses come
    in time order in the file (the keyphasor topic is one publisher's), so every pulse inside
    the block is known by then; the rest at the end.  A pulse that arrives inside data already
    reduced (out of order) makes :meth:`poincare` return None (the caller reads whole).
    """

    def __init__(self):
        self.pending = defaultdict(list)    # name -> [(seq, t, x, y)] not reduced yet
        self.kept = defaultdict(list)       # name -> [(seq, t, x, y)] reduced
        self.span = {}                      # name -> [first, last] instant [s]
        self.keys = []                      # pulse instants [s], arrays in file order
        self.latest = -math.inf             # latest pulse so far [s]
        self.reduced_to = -math.inf         # latest instant of a reduced block [s]
        self.in_order = True
        self._seq = 0

    def add_keys(self, k) -> None:
        """Key pulse instants [s] of one block, in file order."""
        import numpy as np
        if not len(k):
            return
        if k[0] < self.latest or np.any(np.diff(k) < 0) or k.min() <= self.reduced_to:
            self.in_order = False
        self.keys.append(np.asarray(k, float))
        self.latest = max(self.latest, float(k.max()))
        self._flush(final=False)

    def add(self, name: str, t, x, y) -> None:
        """One block of a station's displacement (stamps [s], x, y [m])."""
        if not len(t):
            return
        self.pending[name].append((self._seq, t, x, y))
        self._seq += 1
        lo, hi = float(t.min()), float(t.max())
        sp = self.span.setdefault(name, [lo, hi])
        sp[0], sp[1] = min(sp[0], lo), max(sp[1], hi)
        self._flush(final=False)

    def _flush(self, final: bool) -> None:
        for name, blocks in self.pending.items():
            if not blocks:
                continue
            ready = [final or float(b[1].max()) < self.latest for b in blocks]
            if not any(ready):
                continue
            for b in (b for b, r in zip(blocks, ready) if r):
                self.kept[name].append(self._reduce(b))
                self.reduced_to = max(self.reduced_to, float(b[1].max()))
            self.pending[name] = [b for b, r in zip(blocks, ready) if not r]

    def _keys_in(self, lo: float, hi: float):
        """The pulses in ``[lo, hi]`` (sorted, as they came in order): from the latest
        arrays back to the first one that ends before ``lo``.
        """
        import numpy as np
        parts = []
        for piece in reversed(self.keys):
            if piece[-1] < lo:
                break
            parts.append(piece)
        k = np.concatenate(parts[::-1]) if parts else np.zeros(0)
        return np.sort(k[(k >= lo) & (k <= hi)])

    def _reduce(self, block):
        import numpy as np
        seq, t, x, y = block
        o = np.argsort(t, kind='stable')
        ts = t[o]
        k = self._keys_in(float(ts[0]), float(ts[-1]))
        i = np.searchsorted(ts, k, 'right')             # ts[i - 1] <= k < ts[i]
        want = np.concatenate((ts[[0, -1]], ts[i - 1], ts[np.minimum(i, len(ts) - 1)]))
        m = np.isin(ts, want)
        keep = np.sort(o[m])                            # file order, as read
        return seq, t[keep], x[keep], y[keep]

    def poincare(self, keys) -> dict | None:
        """``{station: Series}`` of the displacement at the pulses ``keys`` (in the order
        given) inside each station's span, as :func:`plot_log` samples the whole series;
        None if the pulses were out of order.
        """
        import numpy as np
        self._flush(final=True)
        if not self.in_order:
            return None
        out = {}
        for name, parts in self.kept.items():
            parts.sort(key=lambda p: p[0])              # file order (blocks reduce late)
            t, x, y = (np.concatenate([p[j] for p in parts]) for j in (1, 2, 3))
            o = np.argsort(t, kind='stable')
            t, x, y = t[o], x[o], y[o]
            lo, hi = self.span[name]
            kk = [k for k in keys if lo <= k <= hi]
            if kk:
                out[name] = Series(list(kk), list(np.interp(kk, t, x)),
                                   list(np.interp(kk, t, y)))
        return out


_VEC = {'geometry_msgs/msg/Vector3Stamped': '/displacement',
        'geometry_msgs/msg/PointStamped': '/analysis/poincare'}


def _is_disp(topic, ty) -> bool:
    return ty == 'geometry_msgs/msg/Vector3Stamped' and topic.endswith('/displacement')


def _plot_topic(topic, ty) -> bool:
    return (ty in _VEC and topic.endswith(_VEC[ty])) \
        or (ty == 'sensor_msgs/msg/JointState' and topic.endswith('/speed')) \
        or (ty == 'sensor_msgs/msg/TimeReference' and topic.endswith('/keyphasor')) \
        or ty == 'rcl_interfaces/msg/ParameterEvent'


def _plateau_ranges(got, window_s, sampled: bool = False):
    """Log-time ranges [ns] of the displacement :func:`plot_log` draws (the last ``window_s``
    of each plateau), or None if they cannot be told before reading it (no speed topic) or
    it is needed whole (no analyzer Poincaré topic and the maps not ``sampled`` already).
    """
    import numpy as np
    if not got.speed.t or (not got.poin and not sampled and got.keys):
        return None
    plats = plateaus(got.speed.t, got.speed.x) or [
        (got.speed.t[0], got.speed.t[-1], float(np.mean(got.speed.x)))]
    lg = np.array([p[0] for p in got.speed_log], dtype=float)
    st = np.array([p[1] for p in got.speed_log])
    margin = 0.5e9                                  # log vs stamp times of the topics [ns]
    return [(float(np.interp(max(a, b - window_s), st, lg)) - margin,
             float(np.interp(b, st, lg)) + margin) for a, b, _ in plats]


class _Collected:
    """What :func:`collect` gathers, pass by pass."""

    def __init__(self):
        self.disp: dict[str, list] = defaultdict(list)
        self.poin: dict[str, list] = defaultdict(list)
        self.speed = Series()
        self.speed_log = []     # (log_ns, sim_s) pairs, to put parameter changes on the sim axis
        self.keys = []
        self.changes = []
        self._decoders = {}
        self._said = set()
        self.sampler = None         # a _KeySampler: the displacement goes there instead

    def read(self, log, path, only=None, log_ranges=None):
        """One pass over the plot's channels (those where ``only(topic, type)`` if given)."""
        def want(ch, sc):
            return bool(sc) and _plot_topic(ch.topic, sc.name) and (
                only is None or only(ch.topic, sc.name))
        for b in log.blocks(want, log_ranges=log_ranges):
            if log_ranges is not None:
                b = b.within(log_ranges)
            if len(b):
                self._block(b, path)
        for problem in log.scan.problems:
            text = (f'{problem}; read what is intact before it (salvage: rod-rotor-sim mcap '
                    f'recover {path} OUT.mcap)')
            if text not in self._said:              # once, not once per pass
                self._said.add(text)
                _report(path, text)

    def _block(self, b, path):
        import numpy as np
        from . import arrays
        ty, topic = b.schema.name, b.channel.topic
        if ty in _VEC:
            got = self._vectors(b, path)
            if got is None:
                return
            t, xyz, frames = got
            if ty == 'geometry_msgs/msg/Vector3Stamped':
                name = topic.rsplit('/displacement', 1)[0].lstrip('/')
                if self.sampler is not None:
                    self.sampler.add(name, t, xyz[:, 0], xyz[:, 1])
                else:
                    self.disp[name].append((t, xyz[:, 0], xyz[:, 1]))
                return
            ns = topic.rsplit('/analysis/poincare', 1)[0].lstrip('/')
            for f in sorted(set(frames.tolist())):
                m = frames == f
                self.poin[f'{ns}/{f}' if ns else f].append((t[m], xyz[m, 0], xyz[m, 1]))
            return
        try:
            if ty == 'sensor_msgs/msg/JointState':
                t, _pos, vel = arrays.joint_states(b.payloads)
                k = np.isfinite(vel)
                self.speed.t += t[k].tolist()
                self.speed.x += (vel[k] * 60.0 / (2 * math.pi)).tolist()
                self.speed_log += list(zip(b.log_times[k].tolist(), t[k].tolist()))
                return
            if ty == 'sensor_msgs/msg/TimeReference':
                ref = arrays.time_references(b.payloads)[1]
                self.keys += ref.tolist()
                if self.sampler is not None:
                    self.sampler.add_keys(ref)
                return
        except arrays.NotThisLayout:
            return
        dec = _decoder(self._decoders, b, path)
        if dec is None:
            return
        for log_ns, data in zip(b.log_times.tolist(), b.rows()):
            try:
                m = dec(bytes(data))
            except Exception:               # damaged payload (salvaged data): skip it
                continue
            for p in m.changed_parameters:
                self.changes.append((log_ns, m.node, p.name, parameter_value(p.value)))

    def _vectors(self, b, path):
        """(stamps [s], xyz (n, 3), frame ids (object array)) of a vector block."""
        import numpy as np
        from . import arrays
        rows = b.payloads if isinstance(b.payloads, np.ndarray) else None
        try:
            if rows is None:
                raise arrays.NotThisLayout('rows of different sizes')
            t, xyz = arrays.vector3_stamped(rows)
            return t, xyz, np.asarray(arrays.frame_ids(rows), object)
        except arrays.NotThisLayout:
            dec = _decoder(self._decoders, b, path)
            if dec is None:
                return None
            ms = [dec(bytes(d)) for d in b.rows()]
            t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in ms])
            xyz = np.array([[_xyz(m)[0], _xyz(m)[1], 0.0] for m in ms]).reshape(-1, 3)
            return t, xyz, np.asarray([m.header.frame_id for m in ms], object)


def _xyz(m):
    v = getattr(m, 'vector', None) or getattr(m, 'point')
    return v.x, v.y


def _decoder(decoders, block, path):
    """The cached mcap_ros2 decoder of a block's channel (None, said once, if unusable)."""
    cid = block.channel.id
    if cid not in decoders:
        from .arrays import generic_decoder
        try:
            decoders[cid] = generic_decoder(block.schema, block.channel.message_encoding)
        except Exception as exc:            # a damaged schema text: skip the topic, say so
            decoders[cid] = None
            _report(path, f'{block.channel.topic}: schema {block.schema.name} unusable '
                          f'({exc}); topic skipped')
    return decoders[cid]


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
    """Write orbits.png, poincare.png, spectra.png, speed.png (those with data); return paths.

    Drawn on matplotlib Figures with fixed margins (:func:`_figure`, :func:`_margins`): no
    pyplot, no tight_layout (which measured every tick label of the 13 axes: 2/3 of the
    drawing time); matplotlib is imported on a thread while the log is read.
    """
    from rod_rotor_sim._threads import DrawingPreload
    preload = DrawingPreload()
    try:
        return _plot_log(path, out_dir, window_s, preload)
    finally:
        preload.close()


def _plot_log(path, out_dir, window_s, preload) -> list[Path]:
    import numpy as np
    disp, poin, speed, speed_log, keys, changes = collect(path, window_s)
    preload.wait()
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

    from matplotlib.ticker import NullLocator
    if names:
        wins = windows()
        fig, axes = _figure(len(names), 4.0)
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
        written.append(_save(fig, out / 'orbits.png'))

        fig, axes = _figure(len(names), 3.5)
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
            # no minor ticks: the log axis spans ~10 decades (the 1e-9 floor), 8 minor ticks
            # per decade were 320 tick artists, 2/3 of the figures' drawing time
            ax.yaxis.set_minor_locator(NullLocator())
            ax.set_title(f'{name} x')
            ax.set_xlabel('frequency [Hz]')
            ax.set_ylabel('amplitude [µm]')
            ax.set_xlim(0, 200)
        axes[0][0].legend(fontsize=7)
        fig.suptitle('Amplitude spectra (Hann window, x direction)')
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
        fig, axes = _figure(len(pnames), 4.0)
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
        written.append(_save(fig, out / 'poincare.png'))

    if speed.t:
        fig, axes = _figure(1, 3.5, width=8.0, suptitle=False)
        ax = axes[0][0]
        from ..analysis.display_figures import envelope
        ax.plot(*envelope(speed.t, speed.x), lw=1.0)  # an hour at 80 Hz: 2000 points drawn
        if speed_log:
            lg = np.array([p[0] for p in speed_log], dtype=float)
            st = np.array([p[1] for p in speed_log])
            for log_ns, node, name, value in changes:
                ts = float(np.interp(float(log_ns), lg, st))
                ax.axvline(ts, color='0.6', ls='--', lw=0.8)
                ax.annotate(f'{name}={format_value(value)}', (ts, ax.get_ylim()[1]),
                            rotation=90, va='top', ha='right', fontsize=7)
        ax.set_xlabel('simulation time [s]')
        ax.set_ylabel('speed [rpm]')
        ax.set_title('Speed profile and parameter changes')
        written.append(_save(fig, out / 'speed.png'))
    if not written:
        print(f'{path}: no simulator topics to plot (displacement, speed, keyphasor, '
              'analysis/poincare)', file=sys.stderr)
    return written


def _figure(n: int, height: float, width: float | None = None, suptitle: bool = True):
    """(Figure on an Agg canvas, axes ``[[ax] * n]``): ``n`` panels side by side, each 4 in
    wide (or the figure ``width`` [in]) and ``height`` [in] tall, with fixed margins in
    inches (tick labels, axis labels, panel titles and the figure title fit).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    w = width or 4.0 * n
    fig = Figure(figsize=(w, height))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, n, squeeze=False)
    fig.subplots_adjust(**_margins(w, height, suptitle))
    return fig, axes


def _margins(w: float, h: float, suptitle: bool) -> dict:
    """subplots_adjust fractions for a ``w`` x ``h`` [in] figure: 0.75 in left (tick and axis
    labels), 0.2 in right, 0.55 in bottom, 0.75 in top with a figure title (0.4 without),
    0.7 in between panels.
    """
    return dict(left=0.75 / w, right=1.0 - 0.2 / w, bottom=0.55 / h,
                top=1.0 - (0.75 if suptitle else 0.4) / h, wspace=0.7 / 3.05)


def _save(fig, path):
    # zlib level 3, not 6: 8 % larger PNGs, half the encoding time
    fig.savefig(path, dpi=110, pil_kwargs={'compress_level': 3})
    return path
