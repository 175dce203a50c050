"""Time to detection: which alarms a recording's monitor raised in each ground-truth phase, and
how long after the phase started (ROS-free: read from a finished MCAP file alone).

Inputs, both as recorded: the monitor's states (``<ns>/analysis/alarms``,
``diagnostic_msgs/DiagnosticArray``, one status per channel X/Y and one per station's vote, keys
as :func:`rod_rotor_sim.nodes.monitor_messages.to_status` writes them) and the scenario's ground
truth (``/rotor/scenario/label``, :func:`rod_rotor_sim.recording.summary.read_labels`).  The
revolutions of a delay are counted from the keyphasor (``<ns>/keyphasor``: one message per
revolution, stamped at the key pulse) when it was recorded, else integrated from the speed the
alarm states carry.

An alarm *fires* in a phase when the station's vote reaches that level there (an alarm already
asserted, e.g. latched, when the phase starts is listed as ``active_at_start`` instead); a
channel's *not OK* fires when the channel turns not OK.  Alerts and dangers that fire in a
``fault: none`` phase are false alarms.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

from rod_rotor_sim.recording.summary import contents, phase_changes, read_labels

ALARM_SUFFIX = '/analysis/alarms'
KEYPHASOR_SUFFIX = '/keyphasor'
MEASUREMENTS = ('direct', 'x05', 'x1', 'x2', 'vector')
_RANK = {'ok': 0, 'alert': 1, 'danger': 2}


@dataclass
class StateRecord:
    """One recorded status: simulation time [s], station, channel (X, Y, voted), level and the
    state of each measurement (ok | alert | danger), speed [rpm].
    """

    t: float
    station: str
    channel: str
    level: str
    states: dict
    speed_rpm: float


@dataclass
class Detection:
    """An alarm that fired: ``alarm`` e.g. 'x05 danger', 'vector alert' or 'not OK'; at ``t_s``
    [sim s], ``delay_s`` and ``delay_revs`` after its phase started.
    """

    station: str
    channel: str
    alarm: str
    t_s: float
    delay_s: float
    delay_revs: float


@dataclass
class PhaseDetections:
    """One ground-truth phase: its label, fault class, simulation-time span [s], the alarms
    that fired in it (first onset of each), those already asserted at its start, and the count
    of false alarms (alert/danger onsets in a ``fault: none`` phase; not-OK onsets there are
    ``false_not_ok``).
    """

    phase: str
    label: str
    fault: str
    start_s: float
    end_s: float
    fired: list = field(default_factory=list)
    active_at_start: list = field(default_factory=list)
    false_alarms: int = 0
    false_not_ok: int = 0


def _float(text, default=math.nan) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return default


def read_states(path) -> list[StateRecord]:
    """Every alarm status of the recording, in simulation-time order."""
    c = contents(path)
    out = []
    for topic in c.topics():
        if not (topic.endswith(ALARM_SUFFIX) and c.types[topic].endswith('DiagnosticArray')):
            continue
        for _log_ns, (sec, nsec, statuses) in c.messages[topic]:
            t = sec + 1e-9 * nsec
            for _name, _message, kvs in statuses:
                kv = dict(kvs)
                if 'station' not in kv or 'channel' not in kv:
                    continue
                out.append(StateRecord(_float(kv.get('t_sim_s'), t), kv['station'],
                                       kv['channel'], kv.get('level', 'ok'),
                                       {m_: kv.get(f'{m_}.state', 'ok') for m_ in MEASUREMENTS},
                                       _float(kv.get('speed_rpm'))))
    out.sort(key=lambda r: r.t)
    return out


def _key_pulses(path) -> list[float]:
    keys = []
    for _log_ns, m in contents(path).topic_messages(lambda t: t.endswith(KEYPHASOR_SUFFIX)):
        sec, nsec = m[:2] if isinstance(m, tuple) else (m.header.stamp.sec,
                                                        m.header.stamp.nanosec)
        keys.append(sec + 1e-9 * nsec)
    return sorted(keys)


class _Revolutions:
    """Revolutions between two simulation times: key pulses counted, else speed integrated."""

    def __init__(self, keys: list[float], states: list[StateRecord]):
        self.keys = keys
        self.speed = sorted((r.t, r.speed_rpm) for r in states
                            if r.channel == 'voted' and math.isfinite(r.speed_rpm))

    def between(self, t0: float, t1: float) -> float:
        if len(self.keys) >= 2 and self.keys[0] <= t0 and self.keys[-1] >= t1:
            return float(bisect.bisect_right(self.keys, t1) - bisect.bisect_right(self.keys, t0))
        if not self.speed:
            return math.nan
        # piecewise-constant speed from the alarm states (heartbeat resolution)
        revs, t, i = 0.0, t0, max(bisect.bisect_right(self.speed, (t0, math.inf)) - 1, 0)
        while t < t1:
            nxt = self.speed[i + 1][0] if i + 1 < len(self.speed) else math.inf
            seg = min(nxt, t1) - t
            revs += max(seg, 0.0) * self.speed[i][1] / 60.0
            t = min(nxt, t1)
            i = min(i + 1, len(self.speed) - 1)
            if nxt == math.inf:
                break
        return revs


def detection_table(path) -> list[PhaseDetections]:
    """Per ground-truth phase of the recording: the alarms that fired, their delays after the
    phase start (simulation seconds and revolutions), and the false alarms (module doc).
    Empty if the file has no labels.
    """
    phases = [p for p in phase_changes(read_labels(path))]
    states = read_states(path)
    revs = _Revolutions(_key_pulses(path), states)
    t_last = states[-1].t if states else (phases[-1].sim_s if phases else 0.0)
    out: list[PhaseDetections] = []
    # the alarm state just before each record: (station, measurement) -> rank, channel not-OK
    voted: dict = {}
    not_ok: dict = {}
    i = 0
    for a, b in zip(phases, phases[1:] + [None]):
        t0 = a.sim_s
        t1 = b.sim_s if b is not None else max(t_last, t0)
        # advance the states to the phase start
        while i < len(states) and states[i].t < t0:
            _apply(states[i], voted, not_ok)
            i += 1
        if a.values.get('phase') == 'end':
            continue
        row = PhaseDetections(a.values.get('phase', '?'), a.values.get('label', ''),
                              a.values.get('fault', ''), t0, t1)
        for (station, m), rank in sorted(voted.items()):
            if rank:
                row.active_at_start.append(f'{station} {m} {_level(rank)}')
        seen = set()
        while i < len(states) and states[i].t < t1:
            r = states[i]
            before_v = {k: v for k, v in voted.items() if k[0] == r.station}
            before_n = not_ok.get((r.station, r.channel), False)
            _apply(r, voted, not_ok)
            if r.channel == 'voted':
                for m in MEASUREMENTS:
                    old, new = before_v.get((r.station, m), 0), voted.get((r.station, m), 0)
                    for rank in range(old + 1, new + 1):       # danger at once: alert too
                        alarm = f'{m} {_level(rank)}'
                        if (r.station, alarm) not in seen:
                            seen.add((r.station, alarm))
                            row.fired.append(Detection(r.station, 'voted', alarm, r.t,
                                                       r.t - t0, revs.between(t0, r.t)))
                        if row.fault == 'none':
                            row.false_alarms += 1
            elif not before_n and not_ok.get((r.station, r.channel)):
                key = (r.station, f'not OK {r.channel}')
                if key not in seen:
                    seen.add(key)
                    row.fired.append(Detection(r.station, r.channel, 'not OK', r.t, r.t - t0,
                                               revs.between(t0, r.t)))
                if row.fault == 'none':
                    row.false_not_ok += 1
            i += 1
        out.append(row)
    return out


def _level(rank: int) -> str:
    return {1: 'alert', 2: 'danger'}[rank]


def _apply(r: StateRecord, voted: dict, not_ok: dict) -> None:
    if r.channel == 'voted':
        for m in MEASUREMENTS:
            voted[(r.station, m)] = _RANK.get(r.states.get(m, 'ok'), 0)
    else:
        not_ok[(r.station, r.channel)] = r.level == 'not_ok'


def print_detection(path, file=None) -> list[PhaseDetections]:
    """Print the detection table of a recording (what the scenario summary shows); returns it."""
    import sys
    file = file or sys.stdout
    rows = detection_table(path)
    if not rows:
        print('time to detection: no ground-truth labels in the file', file=file)
        return rows
    print('time to detection (alarms of the monitor per ground-truth phase; delay after the '
          'phase start):', file=file)
    for row in rows:
        false = (f'; false alarms: {row.false_alarms}' if row.fault == 'none' else '')
        false += (f', not-OK: {row.false_not_ok}' if row.fault == 'none' and row.false_not_ok
                  else '')
        print(f'  [{row.phase}] {row.label} (fault: {row.fault}), sim {row.start_s:.1f} .. '
              f'{row.end_s:.1f} s{false}', file=file)
        if row.active_at_start:
            print(f'      already asserted: {", ".join(row.active_at_start)}', file=file)
        if not row.fired:
            print('      no alarm fired', file=file)
        for d in row.fired:
            who = d.station if d.channel == 'voted' else f'{d.station} {d.channel}'
            print(f'      {who:12s} {d.alarm:14s} at sim {d.t_s:7.2f} s: +{d.delay_s:.2f} s, '
                  f'{d.delay_revs:.0f} rev', file=file)
    return rows
