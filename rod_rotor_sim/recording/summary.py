"""Summaries of a finished rig recording, read from the file alone (no ROS): what the scenario
engine prints after a session, live or offline, and what tests check.

* :func:`print_summary` -- the file's state, the simulator's settings and achieved real-time
  factor, messages per topic, completeness (publish grid, keyphasor revolutions, waveform
  blocks), parameter changes, per plateau the analyzer's settled class and 1X/0.5X, the whirl
  onset, the plots;
* :func:`read_labels`, :func:`phase_changes`, :func:`phase_table`, :func:`print_ground_truth`
  -- the scenario's ground truth (``/rotor/scenario/label``) and what the recording shows per
  phase.
"""
from __future__ import annotations

import functools
import json
import math
import sys
from collections import Counter, defaultdict
from dataclasses import dataclass, field

from rod_rotor_sim._gc import collector_paused
from rod_rotor_sim.params.vocabulary import (ANALYZER_NODE, LABEL_STATUS, LABEL_TOPIC,
                                             RIG_NAMESPACE as NAMESPACE, SESSION_STATUS,
                                             SIMULATOR_NODE as SIM_NODE)
from rod_rotor_sim.recording import arrays
from rod_rotor_sim.recording import logs as log_info
from rod_rotor_sim.recording.reader import LogError

MIN_PLATEAU_S = 0.5           # shorter pieces of a plateau are no plateau of their own
SETTLE_REVS = 160             # transient (~90 rev) + most of the analyzer's 64-point window


def wbar1_rpm(declared: dict) -> float | None:
    """The speed [rpm] of wbar = omega sqrt(c/g) = 1 from the simulator's declared
    ``bearing.clearance`` and ``gravity`` in the recording (None if they are not there).
    """
    try:
        c = float(declared[(SIM_NODE, 'bearing.clearance')])
        g = float(declared[(SIM_NODE, 'gravity')])
    except (KeyError, TypeError, ValueError):
        return None
    return 30.0 / math.pi * math.sqrt(g / c) if c > 0 and g > 0 else None


def declared_parameters(path) -> dict:
    """(node, name) -> value of every parameter declaration ('new' event) in the recording."""
    out = {}
    for _log_ns, m in contents(path).topic_messages(lambda t: t == '/parameter_events'):
        for p in m.new_parameters:
            out[(m.node, p.name)] = log_info.parameter_value(p.value)
    return out


def _wbar_text(rpm: float, w1: float | None, digits: int = 3) -> str:
    return f' (wbar {rpm / w1:.{digits}f})' if w1 else ''


def _stamp(h):
    return h.stamp.sec + h.stamp.nanosec * 1e-9


@dataclass
class Recorded:
    """What the summary needs, from one decoding pass over the log."""

    speed: list = field(default_factory=list)          # (sim_s, rpm, log_ns)
    motion: list = field(default_factory=list)         # (sim_s, station, motion, order)
    orders: dict = field(default_factory=lambda: defaultdict(list))   # station: (sim_s, {n: a})
    pacing: dict = field(default_factory=dict)         # last simulator pacing values
    contact: dict = field(default_factory=dict)        # last simulator contact values
    grid: dict = field(default_factory=lambda: defaultdict(list))     # topic: stamps [ns]
    revs: list = field(default_factory=list)           # keyphasor revolution numbers
    wave: list = field(default_factory=list)           # (first stamp, width, last t) per block
    declared: dict = field(default_factory=dict)       # (node, name): value, from 'new' events
    session: dict = field(default_factory=dict)        # the demo's own session status
    analyzer_input: dict = field(default_factory=dict)  # last analyzer input status


def read_back(path) -> Recorded:
    """What :func:`print_summary` needs from the recording (its one pass: :func:`contents`)."""
    c = contents(path)
    r = Recorded()
    ns = NAMESPACE
    for topic in c.topics():
        if topic == f'{ns}/speed':
            for log_ns, (sec, nsec, _names, _pos, vel) in c.messages[topic]:
                if vel:
                    r.speed.append((sec + nsec * 1e-9, vel[0] * 30.0 / math.pi, log_ns))
        elif topic.startswith(f'{ns}/') and topic.endswith('/displacement'):
            r.grid[topic] = [x for part in c.grid.get(topic, ()) for x in part.tolist()]
        elif topic == f'{ns}/keyphasor':
            for _log_ns, (_sec, _nsec, source) in c.messages[topic]:
                try:
                    r.revs.append(int(source))
                except ValueError:
                    pass
        elif topic == f'{ns}/waveform':
            r.wave = list(c.wave)
        elif topic.startswith(f'{ns}/analysis/') and topic.endswith('/orders'):
            station = topic.split('/')[-2]
            r.orders[station] += [(sec + nsec * 1e-9, dict(zip(names, pos)))
                                  for _log_ns, (sec, nsec, names, pos, _vel)
                                  in c.messages[topic]]
        elif topic == '/diagnostics':
            _read_diagnostics(r, c.messages[topic])
        elif topic == '/parameter_events':
            for _log_ns, m in c.messages[topic]:
                for p in m.new_parameters:
                    r.declared[(m.node, p.name)] = log_info.parameter_value(p.value)
    return r


def _read_diagnostics(r: Recorded, items) -> None:
    for _log_ns, (sec, nsec, statuses) in items:
        stamp = sec + nsec * 1e-9
        for st_name, st_message, kvs in statuses:
            name = st_name.rsplit(':', 1)[-1].strip()
            if name.endswith(' motion'):
                values = dict(kvs)
                order = values.get('dominant_order') or ''
                r.motion.append((stamp, name[: -len(' motion')],
                                 values.get('motion', st_message),
                                 float(order) if order else None))
            elif st_name == f'{ANALYZER_NODE}: input':
                r.analyzer_input = dict(kvs)
            elif st_name == SESSION_STATUS:
                r.session = dict(kvs)
            elif st_name.startswith(f'{SIM_NODE}:') and name == 'pacing':
                r.pacing = dict(kvs)
            elif st_name.startswith(f'{SIM_NODE}:') and name == 'contact':
                r.contact = dict(kvs)


# --------------------------------------------------------------------------------------------
# one pass over the file for every summary (print_summary, print_ground_truth, detection)

_DIAG = 'diagnostic_msgs/msg/DiagnosticArray'
_JOINT = 'sensor_msgs/msg/JointState'
_TIMEREF = 'sensor_msgs/msg/TimeReference'


def _summary_topic(topic: str, type_name: str) -> bool:
    """The channels a summary reads (the union of what each of them needs)."""
    return (topic in ('/diagnostics', '/parameter_events', LABEL_TOPIC)
            or topic == f'{NAMESPACE}/speed' or topic == f'{NAMESPACE}/waveform'
            or topic.endswith('/keyphasor') or topic.endswith('/orders')
            or topic.endswith('/probes') or topic.endswith('/displacement')
            or (topic.endswith('/analysis/alarms') and type_name.endswith('DiagnosticArray')))


class Contents:
    """The channels the summaries read, decoded in one pass over the file (:func:`contents`).

    ``messages[topic]``: ``[(log ns, decoded)]`` in the order of the file (a chunk's messages
    by log time), decoded as ``(sec, nanosec, [(name, message, [(key, value)])])`` for a
    DiagnosticArray (on ``/diagnostics`` only the statuses :func:`read_back` reads),
    ``(sec, nanosec, names, position, velocity)`` for a JointState,
    ``(sec, nanosec, source)`` for a TimeReference, else the mcap_ros2 message object;
    ``grid[topic]``: the stamps [ns] (int64 arrays) of the displacement topics; ``wave``:
    (first time [s], rows, last time [s]) per waveform block; ``probes[station]``: (stamps
    [s], X voltage [V]) arrays per chunk; ``types[topic]``: the schema name.
    """

    def __init__(self):
        self.messages: dict[str, list] = defaultdict(list)
        self.grid: dict[str, list] = defaultdict(list)
        self.wave: list = []
        self.probes: dict[str, list] = defaultdict(list)
        self.types: dict[str, str] = {}

    def topics(self) -> list[str]:
        """The topics read, in order of first appearance."""
        return list(self.types)

    def topic_messages(self, want) -> list:
        """``[(log ns, decoded)]`` of the topics where ``want(topic)``, topic by topic."""
        return [m for t in self.topics() if want(t) for m in self.messages.get(t, ())]


def contents(path) -> Contents:
    """The summaries' channels of the recording at ``path``, read once (cached per file:
    path, size and modification time); what is damaged is skipped and said on stderr once.
    """
    return _contents(_file_key(path))


@functools.lru_cache(maxsize=2)
def _contents(key) -> Contents:
    # the decoded messages are kept: collections while they are built find no garbage (full
    # ones walked them all, ~0.1 s each on the demo), nor later ones (rod_rotor_sim/_gc.py)
    with collector_paused():
        return _read_contents(key)


def _read_contents(key) -> Contents:
    import numpy as np
    path = key[0]
    c = Contents()
    bad: set = set()
    decoders: dict = {}
    from rod_rotor_sim.recording.reader import McapLog
    log = McapLog(path)
    for chunk in log.chunk_groups(lambda ch, sc: bool(sc) and _summary_topic(ch.topic, sc.name),
                                  partial=True):
        group: dict = {}                # a chunk's blocks by topic (a topic may have channels)
        for b in chunk:
            group.setdefault(b.channel.topic, []).append(b)
        for topic, blocks in group.items():
            schema = blocks[0].schema
            c.types.setdefault(topic, schema.name if schema else '?')
            name = schema.name if schema else ''
            if topic.endswith('/displacement') and topic.startswith(f'{NAMESPACE}/'):
                for b in blocks:
                    c.grid[topic].append(_grid_stamps(b, decoders))
            elif topic == f'{NAMESPACE}/waveform':
                for b in blocks:
                    _read_waveforms(c.wave, b)
            elif topic.endswith('/probes'):
                station = topic.split('/')[-2]
                for b in blocks:
                    t, x = _probe_samples(b, decoders)
                    if len(t):
                        c.probes[station].append((t, x))
            else:
                fast = {_DIAG: arrays.diagnostic_array, _JOINT: arrays.joint_state,
                        _TIMEREF: arrays.time_reference}.get(name)
                if topic == '/diagnostics' and fast is arrays.diagnostic_array:
                    fast = _summary_diagnostics
                out = c.messages[topic]
                for log_ns, data in _merged_rows(blocks):
                    try:
                        if fast is None:
                            raise ValueError('no fast decoder')
                        m = fast(data)
                    except Exception:       # another layout (big endian ...): mcap_ros2
                        try:
                            m = _generic(decoders, blocks[0], data, name)
                        except Exception as exc:    # damaged payload: skipped, said once
                            if topic not in bad:
                                bad.add(topic)
                                print(f'{path}: {topic}: a message at log time {log_ns} does '
                                      f'not decode ({type(exc).__name__}); such messages are '
                                      'skipped', file=sys.stderr)
                            continue
                    out.append((log_ns, m))
    for problem in log.scan.problems:
        print(f'{path}: {problem}; read what is intact before it (salvage: rod-rotor-sim mcap '
              f'recover {path} OUT.mcap)', file=sys.stderr)
    for st, parts in c.probes.items():
        c.probes[st] = [(np.concatenate([p[0] for p in parts]),
                         np.concatenate([p[1] for p in parts]))]
    return c


def _summary_status(name: str) -> bool:
    """The ``/diagnostics`` statuses :func:`read_back` reads (``_read_diagnostics``)."""
    short = name.rsplit(':', 1)[-1].strip()
    return (short.endswith(' motion') or name == f'{ANALYZER_NODE}: input'
            or name == SESSION_STATUS
            or (name.startswith(f'{SIM_NODE}:') and short in ('pacing', 'contact')))


def _summary_diagnostics(b: bytes):
    """:func:`arrays.diagnostic_array` of the statuses a summary reads (the alarm monitor's
    mirror on ``/diagnostics``, most of the topic, is stepped over).
    """
    return arrays.diagnostic_array(b, _summary_status)


def _merged_rows(blocks):
    """(log ns, payload bytes) of a topic's blocks in one chunk, by log time (ties in block
    order), as the message-by-message reader yields them.
    """
    rows = [(int(t), k, i) for k, b in enumerate(blocks) for i, t in
            enumerate(b.log_times.tolist())]
    if len(blocks) > 1:
        rows.sort()
    data = [b.rows() for b in blocks]
    return [(t, bytes(data[k][i])) for t, k, i in rows]


def _generic(decoders, block, data, type_name):
    """A payload decoded by mcap_ros2, in the fast decoders' shapes for their types."""
    cid = block.channel.id
    dec = decoders.get(cid)
    if dec is None:
        dec = decoders[cid] = arrays.generic_decoder(block.schema,
                                                     block.channel.message_encoding)
    m = dec(data)
    if type_name == _DIAG:
        return (m.header.stamp.sec, m.header.stamp.nanosec,
                [(st.name, st.message, [(kv.key, kv.value) for kv in st.values])
                 for st in m.status])
    if type_name == _JOINT:
        return (m.header.stamp.sec, m.header.stamp.nanosec, list(m.name), list(m.position),
                list(m.velocity))
    if type_name == _TIMEREF:
        return m.header.stamp.sec, m.header.stamp.nanosec, m.source
    return m


def _grid_stamps(block, decoders):
    """Header stamps [ns] (int64 array) of a chunk's displacement messages."""
    import numpy as np
    rows = block.payloads if isinstance(block.payloads, np.ndarray) else None
    if rows is not None and len(rows) and bytes(rows[0, :4]) == arrays.ENCAPSULATION_LE:
        return arrays.stamps_ns(rows)
    out = []
    for data in block.rows():
        try:
            h = _generic(decoders, block, bytes(data), '').header
        except Exception:               # damaged payload (salvaged data): skip it
            continue
        out.append(h.stamp.sec * 1_000_000_000 + h.stamp.nanosec)
    return np.asarray(out, np.int64)


def _read_waveforms(wave: list, block) -> None:
    """(first time, rows, last time) of a chunk's waveform blocks: read from the first and
    last rows alone when every block has this project's layout, else decoded one by one.
    """
    import numpy as np
    from rod_rotor_sim.recording import arrays
    rows = block.payloads if isinstance(block.payloads, np.ndarray) else None
    if rows is not None and len(rows):
        try:
            lay, count, step = arrays.point_cloud_layout(rows[0])
        except arrays.NotThisLayout:
            lay = None
        if lay is not None and lay.float64_rows and count:
            a, z = lay.fields_at, lay.fields_at + len(lay.fields_bytes)
            d0 = lay.data_at + 4
            if np.all(rows[:, a:z] == rows[0, a:z]) and d0 + count * step <= rows.shape[1]:
                first = rows[:, d0:d0 + 8].copy().view('<f8')[:, 0]
                e = d0 + (count - 1) * step
                last = rows[:, e:e + 8].copy().view('<f8')[:, 0]
                wave += [(f, count, g) for f, g in zip(first.tolist(), last.tolist())]
                return
    cache: dict = {}
    for data in block.rows():
        _names, vals, _ = arrays.waveform_rows([data], cache)
        if len(vals):
            wave.append((float(vals[0, 0]), len(vals), float(vals[-1, 0])))


def _probe_samples(block, decoders):
    """(stamps [s], X voltage [V]) of a chunk's probe messages (Vector3Stamped)."""
    import numpy as np
    from rod_rotor_sim.recording import arrays
    rows = block.payloads if isinstance(block.payloads, np.ndarray) else None
    try:
        if rows is None:
            raise arrays.NotThisLayout('variable-size rows')
        t, xyz = arrays.vector3_stamped(rows)
        return t, xyz[:, 0]
    except arrays.NotThisLayout:
        got = []
        for data in block.rows():
            try:
                v = _generic(decoders, block, bytes(data), '')
            except Exception:       # damaged payload (salvaged data): skip it
                continue
            got.append((_stamp(v.header), v.vector.x))
        a = np.array(got, float).reshape(-1, 2)
        return a[:, 0], a[:, 1]


@dataclass
class Plateau:
    t0: float
    t1: float
    rpm: float
    label: str


def split_plateaus(rec: Recorded, changes, phases=()) -> list[Plateau]:
    """Constant-speed intervals (sim time) of the speed topic, split at recorded changes of the
    simulator's contact stiffness (log time mapped to sim time through the speed samples) and at
    ``phases``, a scenario's ``(sim_s, label)`` phase changes.
    """
    import bisect
    if not rec.speed:
        return []
    t = [s[0] for s in rec.speed]
    rpm = [s[1] for s in rec.speed]
    logs = [s[2] for s in rec.speed]
    cuts = list(phases)                 # (sim_s, label) of a scenario's phase changes
    phase_t = [tc for tc, _ in phases]
    for c in changes:
        if c.node == SIM_NODE and c.name in ('contact.kb', 'contact.kr'):
            i = min(bisect.bisect_left(logs, c.log_ns), len(t) - 1)
            if any(0.0 <= t[i] - tp < 1.0 for tp in phase_t):
                continue            # the change a scenario phase made: that phase's cut
            cuts.append((t[i], f'{c.name} {log_info.format_value(c.value)}'))
    out = []
    for a, b, mean_rpm in log_info.plateaus(t, rpm, tol_rpm=max(1.0, 1e-4 * max(rpm)),
                                            min_len_s=0.5):
        edges = [a] + [tc for tc, _ in cuts if a < tc < b] + [b]
        for k, (x0, x1) in enumerate(zip(edges, edges[1:])):
            before = [(tc, lbl) for tc, lbl in cuts if tc <= x0]
            if phases:              # a scenario: the phase label (and a later kb change)
                label = max(before)[1] if before else 'before the first phase'
            else:
                label = ', '.join(lbl for _, lbl in before) or 'initial contact stiffness'
            if phases and not before:
                continue            # the rig settling before the scenario's first phase
            if x1 - x0 < MIN_PLATEAU_S:
                continue            # a phase change a moment before the speed moves
            out.append(Plateau(x0, x1, mean_rpm, label))
    return out


def plateau_report(p: Plateau, rec: Recorded):
    """Settled analyzer classes of one plateau: (settle_from_s, {station: Counter}, orders)."""
    f = p.rpm / 60.0
    # at rest (0 rpm) there are no revolutions to wait for: the second half of the plateau
    settle = p.t0 + max(0.5 * (p.t1 - p.t0), SETTLE_REVS / f if f > 0.0 else 0.0)
    per = defaultdict(Counter)
    dom = defaultdict(list)
    for ts, station, motion, order in rec.motion:
        if settle <= ts <= p.t1 + 1e-6:
            per[station][motion] += 1
            if order is not None:
                dom[station].append(order)
    last = {}
    for station, series in rec.orders.items():
        inside = [v for ts, v in series if settle <= ts <= p.t1 + 1e-6]
        if inside:
            last[station] = inside[-1]
    return settle, per, dom, last


def whirl_onset(rec: Recorded, station='bearing_a'):
    """First analyzer order fit where the 0.5X amplitude exceeds 1X (radial, x and y)."""
    for ts, v in rec.orders.get(station, []):
        half = math.hypot(v.get('x_0.5X', 0.0), v.get('y_0.5X', 0.0))
        one = math.hypot(v.get('x_1X', 0.0), v.get('y_1X', 0.0))
        if half > one:
            return ts, half, one
    return None


def _rpm_at(rec, ts):
    best = min(rec.speed, key=lambda s: abs(s[0] - ts)) if rec.speed else (ts, float('nan'), 0)
    return best[1]


def print_summary(path, plot_dir, bearing=None, phases=()) -> bool:
    """Print the summary from the file; True if the file is finished and intact (a plateau
    without a settled class is said, not an error: a ramp or a short phase has none).
    """
    s = log_info.summarize(path)
    rec = read_back(path)
    w1 = wbar1_rpm(rec.declared)
    changes = log_info.parameter_changes(path)
    intact = s.complete and not s.problems
    print()
    print(f'=== summary read back from {path} ===')
    state = 'finished, intact' if intact else f'DAMAGED: {"; ".join(map(str, s.problems))}'
    print(f'file: {s.size / 1e6:.2f} MB, {state} (profile {s.profile or "?"}, rosbag2 metadata '
          f'{"yes" if s.has_rosbag2_metadata else "no"}); {s.messages} messages on '
          f'{len(s.topics)} topics over {s.duration_s:.1f} s')
    model = rec.session.get('bearing.model') or rec.declared.get((SIM_NODE, 'bearing.model'))
    if model is None:
        model = f'{bearing or "?"} (as started; not in the log)'
    extra = ''
    if rec.session:
        extra = (f', {rec.session.get("integration.integrator", "?")} '
                 f'{rec.session.get("integration.steps_per_rev", "?")} steps/rev, publishing at '
                 f'{rec.session.get("publish_rate_hz", "?")} Hz')
    pace = rec.pacing
    if pace and rec.session.get('backend') == 'offline':
        print(f'simulator: bearing.model = {model}{extra}; offline (simulation time only, no '
              f'DDS), {float(pace.get("revolutions", "nan")):.0f} revolutions, sim time '
              f'{float(pace.get("sim_time_s", "nan")):.1f} s')
    elif pace:
        print(f'simulator: bearing.model = {model}{extra}; achieved real-time factor '
              f'{float(pace.get("achieved_rtf", "nan")):.2f} of '
              f'{float(pace.get("requested_rtf", "nan")):g} '
              f'requested, {pace.get("slips", "?")} slips, '
              f'{float(pace.get("revolutions", "nan")):.0f} revolutions, sim time '
              f'{float(pace.get("sim_time_s", "nan")):.1f} s')
    else:
        print(f'simulator: bearing.model = {model}{extra}; no pacing status in the log')
    if rec.contact:
        print(f'bearing-wall contact: {rec.contact.get("events", "?")} events '
              f'(in contact at the end: {rec.contact.get("in_contact", "?")})')
    print(f'  {"topic":34s} {"type":36s} {"messages":>9s} {"rate Hz":>9s}')
    for t in sorted(s.topics.values(), key=lambda x: x.topic):
        print(f'  {t.topic:34s} {t.type_name:36s} {t.count:9d} {t.rate_hz:9.1f}')

    # completeness: the sample grid, revolution numbers and waveform blocks have no holes
    print('completeness (from the first recorded sample on):')
    import numpy as np
    for topic, st in sorted(rec.grid.items()):
        st = np.sort(np.asarray(st, np.int64))
        d = np.diff(st)
        step = int(np.sort(d)[len(d) // 2]) if len(d) else 0
        missing = sum(round(b / step) - 1 for b in d[d > 1.5 * step].tolist()) if step else 0
        print(f'  {topic}: {len(st)} samples, grid {1e9 / step if step else 0:.0f} Hz, '
              f'{missing} missing')
    if rec.revs:
        gaps = sum(1 for a, b in zip(rec.revs, rec.revs[1:]) if b != a + 1)
        print(f'  {NAMESPACE}/keyphasor: revolutions {rec.revs[0]}..{rec.revs[-1]}, '
              f'{gaps} gaps')
    if rec.wave:
        gaps = 0
        for (a0, n0, e0), (a1, n1, e1) in zip(rec.wave, rec.wave[1:]):
            dt = (e1 - a1) / max(n1 - 1, 1)
            gaps += a1 - e0 > 1.5 * dt
        print(f'  {NAMESPACE}/waveform: {len(rec.wave)} blocks, '
              f'{sum(n for _, n, _ in rec.wave)} samples, {gaps} gaps between blocks')

    a = rec.analyzer_input
    if a:
        # the analyzer listens before the simulator starts, the recorder subscribes once it
        # sees the topic: the first blocks may be analysed (their results are in the file) but
        # not recorded; the keyphasor's revolution numbers say where the file starts
        first = f', the file from revolution {rec.revs[0]} on' if rec.revs else ''
        print(f'  analyzer input: {a.get("blocks", "?")} waveform blocks analysed '
              f'({len(rec.wave)} recorded{first}), {a.get("gaps", 0)} gaps (blocks it missed), '
              f'{a.get("late_blocks", 0)} late, {a.get("restarts", 0)} window restarts '
              f'({a.get("restart: speed change", 0)} for speed changes), compute '
              f'{float(a.get("compute_s_total", "nan")):.1f} s')
    print(f'parameter changes seen ({len(changes)}):')
    for c in changes:
        print(f'  +{(c.log_ns - s.start_ns) / 1e9:7.2f} s  {c.node}  {c.name} = '
              f'{log_info.format_value(c.value)}')

    plats = split_plateaus(rec, changes, phases)
    print(f'plateaus (sim time; motion = analyzer /diagnostics reports after the plateau '
          f'settled: second half, >= {SETTLE_REVS} rev in):')
    prev = None
    for i, p in enumerate(plats, 1):
        f = p.rpm / 60.0
        settle, per, dom, last = plateau_report(p, rec)
        if prev is not None and abs(prev[0].rpm - p.rpm) > 1.0:
            q = prev[0]
            print(f'  --> ramp {q.rpm:.1f} -> {p.rpm:.1f} rpm, sim {q.t1:.1f}-{p.t0:.1f} s '
                  f'(every analyzer window restarts while the speed moves: no class)')
        print(f'  [{i}] {p.rpm:.1f} rpm{_wbar_text(p.rpm, w1)}, {p.label}: sim '
              f'{p.t0:.1f}-{p.t1:.1f} s, {(p.t1 - p.t0) * f:.0f} rev')
        if not per:
            why = (f'it ends at {p.t1:.1f} s, before it settles at {settle:.1f} s: the second '
                   f'half and >= {SETTLE_REVS} rev in' if settle > p.t1 + 1e-6 else
                   f'none after it settled at {settle:.1f} s')
            print(f'      motion: no settled report ({why})')
        else:
            n_rep = max(sum(c.values()) for c in per.values())
            cls = {st: c.most_common(1)[0] for st, c in per.items()}
            orders = {st: sorted(v)[len(v) // 2] for st, v in dom.items() if v}
            names = {m for m, _ in cls.values()}
            if len(names) == 1 and all(n == sum(per[st].values()) for st, (_, n) in cls.items()):
                o = sorted(orders.values())
                o_txt = f', dominant order {o[len(o) // 2]:.2f}' if o else ''
                print(f'      motion: {names.pop()} at all {len(cls)} stations{o_txt} '
                      f'({n_rep} settled reports each)')
            else:
                txt = '; '.join(
                    f'{st} {m} {n}/{sum(per[st].values())}'
                    + (f' ({orders[st]:.2f}X)' if st in orders else '')
                    for st, (m, n) in sorted(cls.items()))
                print(f'      motion: {txt}')
        for st in ('bearing_a', 'disk_1'):
            v = last.get(st)
            if v:
                one = math.hypot(v.get('x_1X', 0.0), v.get('y_1X', 0.0)) * 1e6
                half = math.hypot(v.get('x_0.5X', 0.0), v.get('y_0.5X', 0.0)) * 1e6
                rel = ''
                pv = prev[3].get(st) if prev is not None and abs(prev[0].rpm - p.rpm) <= 1.0 \
                    else None
                if pv:
                    one0 = math.hypot(pv.get('x_1X', 0.0), pv.get('y_1X', 0.0)) * 1e6
                    half0 = math.hypot(pv.get('x_0.5X', 0.0), pv.get('y_0.5X', 0.0)) * 1e6
                    # a relative change of a component below 0.5 um is noise, not a change
                    rel = (f'; vs [{i - 1}]: 1X {100 * (one / one0 - 1) if one0 else 0:+.2f} %'
                           + (f', 0.5X {100 * (half / half0 - 1):+.2f} %' if half0 > 0.5
                              else ''))
                print(f'      {st}: 1X {one:.1f} um, 0.5X {half:.1f} um (0-peak, radial){rel}')
        prev = (p, settle, per, last)
    onset = whirl_onset(rec)
    if onset:
        ts, half, one = onset
        rpm = _rpm_at(rec, ts)
        arrived = [p for p in plats if p.t0 <= ts and abs(p.rpm - rpm) <= 1.0]
        after = (f', {(ts - arrived[0].t0) * rpm / 60:.0f} rev after reaching that speed'
                 if arrived else '')
        print(f'sub-synchronous whirl: bearing_a 0.5X ({half * 1e6:.1f} um) first exceeded 1X '
              f'({one * 1e6:.1f} um) at sim {ts:.1f} s, {rpm:.0f} rpm'
              f'{_wbar_text(rpm, w1, 2)}{after}')
    else:
        print('sub-synchronous whirl: 0.5X never exceeded 1X at bearing_a')
    paths = []
    if plot_dir is not None:
        try:
            paths = log_info.plot_log(path, plot_dir)
        except LogError as exc:
            print(f'plots: not written ({exc})')
        print('plots:')
        for p in paths:
            print(f'  {p}')
    print(f'recording: {path}   (inspect: rod-rotor-sim mcap info {path}; '
          f'replay: replay {path})')
    return intact


# --------------------------------------------------------------------------------------------
# ground truth read back from the recording

@dataclass
class LabelRecord:
    log_ns: int
    sim_s: float
    values: dict


def _file_key(path) -> tuple:
    """(path, size, mtime): a finished recording read twice gives the same answer."""
    import os
    st = os.stat(path)
    return (os.path.realpath(path), st.st_size, st.st_mtime_ns)


def read_labels(path) -> list[LabelRecord]:
    """Every ground-truth label message of a recording, in log order (repeats included)."""
    return list(_read_labels(_file_key(path)))


@functools.lru_cache(maxsize=4)
def _read_labels(key) -> tuple:
    # the summary asks three times (read once with the rest: _contents)
    out = []
    for log_ns, (sec, nsec, statuses) in _contents(key).topic_messages(
            lambda t: t == LABEL_TOPIC):
        for name, _message, kvs in statuses:
            if name == LABEL_STATUS:
                out.append(LabelRecord(log_ns, sec + nsec * 1e-9, dict(kvs)))
    return tuple(out)


def phase_changes(labels: list[LabelRecord]) -> list[LabelRecord]:
    """The first message of each phase (the heartbeat repeats dropped)."""
    out = []
    for rec in labels:
        if not out or rec.values.get('phase') != out[-1].values.get('phase'):
            out.append(rec)
    return out


def _phase_windows(phases: list[LabelRecord], t_last: float):
    """(label record, settled start, end) per phase: the second half of each phase."""
    out = []
    for a, b in zip(phases, phases[1:] + [None]):
        if a.values.get('phase') == 'end':
            continue
        t1 = b.sim_s if b is not None else t_last
        out.append((a, a.sim_s + 0.5 * (t1 - a.sim_s), t1))
    return out


def phase_table(path) -> list[dict]:
    """Per phase of the recording's ground truth, from the file alone: the settled 1X vectors
    (y probe direction, amplitude 0-peak [m] and phase lag [deg]) and 0.5X amplitude per station
    from the analyzer's ``orders``, and the probe voltages' mean (gap) and peak-to-peak
    (direct) per bearing -- the numbers a CM engineer compares between phases.
    """
    import numpy as np

    labels = phase_changes(read_labels(path))
    c = contents(path)
    orders: dict[str, list] = {}
    t_last = 0.0
    for topic in c.topics():
        if not topic.endswith('/orders'):
            continue
        station = topic.split('/')[-2]
        for _log_ns, (sec, nsec, names, pos, vel) in c.messages[topic]:
            t = sec + nsec * 1e-9
            t_last = max(t_last, t)
            orders.setdefault(station, []).append((t, dict(zip(names, zip(pos, vel)))))
    probes = {st: parts[0] for st, parts in c.probes.items()}
    for tp, _xp in probes.values():
        t_last = max(t_last, float(tp.max()))
    rows = []
    for lab, t0, t1 in _phase_windows(labels, t_last):
        row = {'phase': lab.values.get('phase'), 'label': lab.values.get('label'),
               'fault': lab.values.get('fault'), 'start_sim_s': lab.sim_s, 'settled_from_s': t0,
               'end_sim_s': t1, 'stations': {}, 'probes': {}}
        for station, series in orders.items():
            inside = [v for t, v in series if t0 <= t <= t1]
            if inside:
                v = inside[-1]
                a1, ph1 = v.get('y_1X', (float('nan'), float('nan')))
                row['stations'][station] = {
                    'y_1X_m': a1, 'y_1X_phase_deg': ph1,
                    'half_X_m': float(np.hypot(v.get('x_0.5X', (0.0,))[0],
                                               v.get('y_0.5X', (0.0,))[0]))}
        for station, (tp, xp) in probes.items():
            vx = xp[(tp >= t0) & (tp <= t1)]
            if len(vx):
                row['probes'][station] = {'x_gap_v': float(vx.mean()),
                                          'x_direct_pp_v': float(np.ptp(vx))}
        rows.append(row)
    return rows


def print_ground_truth(path, w1: float | None = None) -> None:
    """The ground-truth phases and, per phase, what the recording shows (settled second half):
    1X amplitude/phase and 0.5X at each station, probe gap voltage and direct pk-pk.  ``w1``:
    the speed [rpm] of wbar = 1 (:func:`wbar1_rpm`; default: from the recording).
    """
    phases = phase_changes(read_labels(path))
    if w1 is None and phases:
        w1 = wbar1_rpm(declared_parameters(path))
    print(f'ground truth ({LABEL_TOPIC}, {len(phases)} phase changes):')
    for a, b in zip(phases, phases[1:] + [None]):
        end = f'{b.sim_s:7.1f}' if b is not None else '    end'
        v = a.values
        rpm = json.loads(v.get('changes', '{}')).get('speed_rpm')
        speed = f', speed_rpm -> {rpm:g}{_wbar_text(rpm, w1, 2)}' if rpm else ''
        print(f'  sim {a.sim_s:7.1f} ..{end} s  [{v.get("phase")}] {v.get("label")} '
              f'(fault: {v.get("fault")}){speed}')
    rows = phase_table(path)
    if not rows:
        return
    print('what the recording shows per phase (second half; 1X of the y direction: 0-peak um '
          '/ phase lag deg; change vs the previous phase):')
    prev = None
    for r in rows:
        print(f'  [{r["phase"]}] {r["label"]}')
        cells = []
        for st in sorted(r['stations']):
            s = r['stations'][st]
            txt = f'{st} 1X {s["y_1X_m"] * 1e6:.1f} um/{s["y_1X_phase_deg"]:.0f} deg'
            p = prev['stations'].get(st) if prev else None
            if p and p['y_1X_m'] > 0:
                dphi = (s['y_1X_phase_deg'] - p['y_1X_phase_deg'] + 180.0) % 360.0 - 180.0
                txt += f' ({100 * (s["y_1X_m"] / p["y_1X_m"] - 1):+.0f} %, {dphi:+.0f} deg)'
            txt += f', 0.5X {s["half_X_m"] * 1e6:.1f} um'
            cells.append(txt)
        for c in cells:
            print(f'      {c}')
        for st in sorted(r['probes']):
            pr = r['probes'][st]
            print(f'      {st} probe X: gap {pr["x_gap_v"]:.3f} V, direct '
                  f'{pr["x_direct_pp_v"]:.3f} V pk-pk')
        prev = r
