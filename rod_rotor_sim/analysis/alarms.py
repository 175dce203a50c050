"""Machinery-protection alarms from the analyzer's trends, as a CM monitor raises them.

ROS-free: the ``monitor`` node (``rod_rotor_sim.nodes.monitor``) and the offline scenario
engine feed :meth:`AlarmMonitor.push_trend` with the values of the ``analysis/<station>/trend``
messages (``sensor_msgs/JointState``: names as :func:`rod_rotor_sim.nodes.analyzer.trend_names`,
amplitudes in ``position`` [m], phase lags in ``velocity`` [deg], the gap in [V]).

Per station and probe channel (X, Y), five measurements, each with an alert and a danger
setpoint:

* ``direct`` -- the unfiltered peak-to-peak [m pk-pk];
* ``x05``, ``x1``, ``x2`` -- the filtered 0.5X / 1X / 2X amplitudes [m 0-pk];
* ``vector`` -- the 1X vector's change from a baseline learned at the same steady speed: an
  acceptance region in amplitude and phase (an annular sector around the baseline vector, the
  shape System 1's acceptance regions have); it raises alerts, and dangers too if
  ``vector.danger_scale`` (>= 1) scales the region into a danger region.

The setpoints are fractions of the bearing's radial clearance ``c`` (direct: of the diametral
clearance ``2c``, the largest pk-pk a journal can have), so they follow the rotor's geometry; a
disk (no wall around it, and between the bearings it moves more: ~1 c 1X on the paper rotor
at wbar 1 with in-phase unbalance) uses them times ``disk.clearance_scale``.
These defaults are this rig's choices (read against the shipped scenarios' trends), not a
standard's numbers: API 670 prescribes how a monitor's alarms behave (delays, voting, not-OK
inhibit), not their levels, which belong to the machine.

* **time delays** are counted in *simulation* time (the trend stamps): a setpoint must be
  exceeded at every trend point for ``alert_delay_s`` / ``danger_delay_s`` before the alarm
  asserts (a single spike does not trip);
* **not OK**: a probe whose gap voltage leaves ``[gap.ok_min_v, gap.ok_max_v]`` (outside the
  probe's linear range: open or shorted cable, probe backed off or touching), or whose direct
  pk-pk is ``not_ok.crest_ratio`` times the pk-pk of all its filtered components (single-sample
  spikes: a loose connector), is *not OK* for at least ``not_ok.hold_s``: its alarms are
  inhibited (delay timers restart, nothing trips; a latched alarm stays latched and keeps its
  vote) and it does not vote otherwise.  Virtual probes (disks: no gap voltage) are never
  gap-not-OK;
* **voting** per station and measurement: ``1oo2`` (either channel) or ``2oo2`` (both);
* **latching**: with ``latching`` an asserted alarm stays asserted until :meth:`reset` (the
  node's ``~/reset`` service) is called while its condition has cleared.
"""
from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

from rod_rotor_sim.params import ConfigError, ParamSpec

#: a point that exceeds no setpoint while every timer of its channel is at rest skips the
#: per-timer loop (same records: test_alarms compares with this off)
QUIET_PATH = True

LEVELS = ('ok', 'alert', 'danger', 'not_ok')
MEASUREMENTS = ('direct', 'x05', 'x1', 'x2', 'vector')
PROBES = ('X', 'Y')
VOTED = 'voted'
# trend name of the amplitude each measurement reads (per probe P)
_TREND_NAME = {'direct': '{p}_direct_pp', 'x05': '{p}_0.5X', 'x1': '{p}_1X', 'x2': '{p}_2X'}
_PROBE_NAMES = {p: tuple((m, name.format(p=p)) for m, name in _TREND_NAME.items())
                for p in ('X', 'Y')}

_p = ParamSpec
#: Every alarm setting (ROS parameters of the monitor node; all changeable at run time).
ALARM_SCHEMA: dict[str, ParamSpec] = {s.name: s for s in [
    _p('bearing.clearance', 1.95e-4, 'm', "radial bearing clearance c the setpoints are "
       "fractions of (keep equal to the simulator's)", 1e-6, 0.1, runtime=True),
    _p('disk.clearance_scale', 8.0, '', 'stations without a gap voltage (the disks: virtual '
       'probes, no bearing wall around them) use setpoints this many times larger', 0.1,
       1000.0, runtime=True),
    _p('direct.alert_fraction', 0.40, '2c', 'direct pk-pk alert setpoint, fraction of the '
       'diametral clearance 2c', 0.0, 10.0, runtime=True),
    _p('direct.danger_fraction', 0.70, '2c', 'direct pk-pk danger setpoint, fraction of 2c',
       0.0, 10.0, runtime=True),
    _p('x05.alert_fraction', 0.05, 'c', '0.5X amplitude (0-pk) alert setpoint, fraction of c',
       0.0, 10.0, runtime=True),
    _p('x05.danger_fraction', 0.25, 'c', '0.5X amplitude (0-pk) danger setpoint, fraction of c',
       0.0, 10.0, runtime=True),
    _p('x1.alert_fraction', 0.25, 'c', '1X amplitude (0-pk) alert setpoint, fraction of c',
       0.0, 10.0, runtime=True),
    _p('x1.danger_fraction', 0.50, 'c', '1X amplitude (0-pk) danger setpoint, fraction of c',
       0.0, 10.0, runtime=True),
    _p('x2.alert_fraction', 0.10, 'c', '2X amplitude (0-pk) alert setpoint, fraction of c',
       0.0, 10.0, runtime=True),
    _p('x2.danger_fraction', 0.25, 'c', '2X amplitude (0-pk) danger setpoint, fraction of c',
       0.0, 10.0, runtime=True),
    _p('vector.amp_fraction', 0.25, '', '1X vector acceptance region: alert when the amplitude '
       'differs from the baseline by more than this fraction of it', 0.0, 10.0, runtime=True),
    _p('vector.phase_deg', 30.0, 'deg', '1X vector acceptance region: alert when the phase lag '
       'differs from the baseline by more than this', 0.0, 180.0, runtime=True),
    _p('vector.min_amp_fraction', 0.02, 'c', 'amplitude tolerance floor of the region and the '
       'smallest amplitude whose phase is compared, fraction of c', 0.0, 10.0, runtime=True),
    _p('vector.danger_scale', 0.0, '', 'danger region = the alert region scaled by this (>= 1); '
       '0 = the acceptance region raises alerts only', 0.0, 100.0, runtime=True),
    _p('vector.baseline_points', 32, '', 'trend points averaged into a baseline 1X vector',
       1, 100000, runtime=True),
    _p('vector.settle_s', 2.0, 's', 'simulation time at a steady speed before a baseline is '
       'learned (start-up transients settle)', 0.0, 3600.0, runtime=True),
    _p('vector.speed_tolerance', 0.02, '', 'a baseline holds within this relative speed of '
       'its own; at a new steady speed a new one is learned', 1e-4, 1.0, runtime=True),
    _p('alert_delay_s', 1.0, 's', 'time an alert setpoint must be exceeded (simulation time)',
       0.0, 3600.0, runtime=True),
    _p('danger_delay_s', 1.0, 's', 'time a danger setpoint must be exceeded (simulation time)',
       0.0, 3600.0, runtime=True),
    _p('voting', '1oo2', '', 'X/Y voting per station and measurement', runtime=True,
       choices=('1oo2', '2oo2')),
    _p('latching', True, '', 'asserted alarms stay until reset (~/reset service)',
       runtime=True),
    _p('gap.ok_min_v', -18.0, 'V', 'probe OK range, most negative gap voltage (7.87 V/mm: '
       '2.29 mm gap)', -30.0, 0.0, runtime=True),
    _p('gap.ok_max_v', -2.0, 'V', 'probe OK range, least negative gap voltage (7.87 V/mm: '
       '0.25 mm gap)', -30.0, 0.0, runtime=True),
    _p('not_ok.crest_ratio', 4.0, '', 'not OK when direct pk-pk exceeds this many times the '
       "pk-pk sum of the channel's 0.5X/1X/2X (spikes); 0 = off", 0.0, 1000.0, runtime=True),
    _p('not_ok.crest_min_fraction', 0.10, '2c', 'the spike test applies above this direct '
       'pk-pk, fraction of 2c', 0.0, 10.0, runtime=True),
    _p('not_ok.hold_s', 2.0, 's', 'a channel stays not OK this long after the last not-OK '
       'reading (intermittent faults stay flagged)', 0.0, 3600.0, runtime=True),
]}


def defaults() -> dict[str, Any]:
    """The default alarm settings, by name."""
    return {name: spec.default for name, spec in ALARM_SCHEMA.items()}


def check_consistency(values: Mapping[str, Any]) -> str:
    """'' if the settings make sense together, else the reason (alert above danger, empty OK
    range).  Range and type are the specs' job (:meth:`ParamSpec.validate`).
    """
    for m in ('direct', 'x05', 'x1', 'x2'):
        a, d = values[f'{m}.alert_fraction'], values[f'{m}.danger_fraction']
        if a > d:
            return f'{m}.alert_fraction ({a:g}) is above {m}.danger_fraction ({d:g})'
    if 0.0 < values['vector.danger_scale'] < 1.0:
        return (f"vector.danger_scale ({values['vector.danger_scale']:g}) must be 0 (off) or "
                ">= 1 (the danger region contains the alert region)")
    if values['gap.ok_min_v'] >= values['gap.ok_max_v']:
        return (f"gap.ok_min_v ({values['gap.ok_min_v']:g} V) must be below gap.ok_max_v "
                f"({values['gap.ok_max_v']:g} V)")
    return ''


def validate(values: Mapping[str, Any]) -> dict[str, Any]:
    """Complete ``values`` with the defaults, validate each and together; ConfigError if bad."""
    unknown = sorted(set(values) - set(ALARM_SCHEMA))
    if unknown:
        raise ConfigError(f'unknown alarm setting {unknown[0]!r}')
    out = defaults()
    for name, value in values.items():
        out[name] = ALARM_SCHEMA[name].validate(value)
    reason = check_consistency(out)
    if reason:
        raise ConfigError(reason)
    return out


@dataclass
class AlarmRecord:
    """The state of one channel (``channel`` X or Y) or of a station's vote (``'voted'``) after
    a trend point at simulation time ``t`` [s].

    ``level`` one of :data:`LEVELS` (the worst asserted alarm; ``not_ok`` for a not-OK channel,
    and for a vote when a channel is not OK and nothing is asserted); ``asserted``
    measurement -> 'alert' | 'danger' (latched ones included); ``values`` measurement -> the
    value compared [m] (vector: the change's largest ratio to its alert region, 1 = on the
    edge); ``setpoints`` measurement -> (alert, danger) [m] (vector: ratios 1 and
    ``danger_scale``); ``not_ok`` the reason or ''; ``latched`` an alarm is held by the latch.
    """

    t: float
    station: str
    channel: str
    level: str
    speed_rpm: float = math.nan
    asserted: dict = field(default_factory=dict)
    values: dict = field(default_factory=dict)
    setpoints: dict = field(default_factory=dict)
    not_ok: str = ''
    latched: bool = False

    @property
    def message(self) -> str:
        """One line for a display: level and what caused it."""
        if self.level == 'not_ok' and self.not_ok:
            return f'not OK: {self.not_ok}'
        if not self.asserted:
            return 'not OK' if self.level == 'not_ok' else 'OK'
        parts = [f'{m} {lvl}' for m, lvl in sorted(self.asserted.items())]
        return f'{self.level}: ' + ', '.join(parts) + (' (latched)' if self.latched else '')


class _Timer:
    """Delay and latch of one alarm (one measurement, one level, one channel)."""

    __slots__ = ('since', 'on', 'latched')

    def __init__(self):
        self.since: float | None = None
        self.on = False
        self.latched = False

    def update(self, t: float, exceeded: bool, delay: float, latching: bool) -> bool:
        if exceeded:
            if self.since is None:
                self.since = t
            if t - self.since >= delay - 1e-12:
                self.on = True
                self.latched = latching
        else:
            self.since = None
            self.on = self.latched
        return self.on

    def inhibit(self) -> None:
        """Not OK: the delay restarts, only a latched alarm stays."""
        self.since = None
        self.on = self.latched


class _Baselines:
    """1X baseline vectors of one channel: one per steady speed visited."""

    def __init__(self):
        self.known: list[tuple[float, complex]] = []   # (rpm, vector [m])
        self.pending: list[complex] = []
        self.pending_rpm = math.nan
        self.pending_t0 = math.nan

    def find(self, rpm: float, tol: float) -> complex | None:
        for r, v in self.known:
            if abs(rpm - r) <= tol * r:
                return v
        return None

    def learn(self, t: float, rpm: float, vec: complex, cfg) -> None:
        tol = cfg['vector.speed_tolerance']
        if not (math.isfinite(rpm) and rpm > 0.0) or self.find(rpm, tol) is not None:
            return
        if not math.isfinite(self.pending_rpm) or abs(rpm - self.pending_rpm) > \
                tol * self.pending_rpm:
            self.pending, self.pending_rpm, self.pending_t0 = [], rpm, t   # a new speed
            return
        if t - self.pending_t0 < cfg['vector.settle_s'] or not cmath.isfinite(vec):
            return
        self.pending.append(vec)
        if len(self.pending) >= cfg['vector.baseline_points']:
            self.known.append((self.pending_rpm, sum(self.pending) / len(self.pending)))
            self.pending = []


class _Channel:
    def __init__(self):
        self.timers = {(m, lvl): _Timer() for m in MEASUREMENTS for lvl in ('alert', 'danger')}
        # the same timers in MEASUREMENTS x (alert, danger) order, for the per-point loop
        self.timer_list = [self.timers[(m, lvl)] for m in MEASUREMENTS
                           for lvl in ('alert', 'danger')]
        self.baselines = _Baselines()
        self.not_ok_until = -math.inf
        self.not_ok_reason = ''
        # every timer at rest (no delay running, nothing on or latched): a point that exceeds
        # no setpoint leaves them so, and the per-timer loop can be skipped (most points)
        self.at_rest = True


class AlarmMonitor:
    """Alarm state of every station's X/Y channels (ROS-free).

    ``values``: alarm settings by name (:data:`ALARM_SCHEMA`; missing ones take the defaults),
    validated (ConfigError).  :meth:`push_trend` takes one trend message and returns the
    station's three :class:`AlarmRecord` (X, Y, voted).
    """

    def __init__(self, values: Mapping[str, Any] | None = None):
        self.cfg = validate(values or {})
        self.channels: dict[tuple[str, str], _Channel] = {}
        self.last_t: dict[str, float] = {}
        self._index: dict[tuple, dict] = {}
        self.latest: dict[tuple[str, str], AlarmRecord] = {}
        self._setpoints: dict[bool, tuple] = {}

    # ------------------------------------------------------------------ settings
    def configure(self, changes: Mapping[str, Any]) -> None:
        """Apply changed settings (validated together with the current ones; ConfigError)."""
        self.cfg = validate({**self.cfg, **changes})

    def reset(self, rebaseline: bool = False) -> int:
        """Release the latches (the reset service); alarms whose condition still holds stay
        asserted (their latch is set again at the next trend point).  ``rebaseline`` also
        forgets the 1X baselines.  Returns the number of latches released.
        """
        n = 0
        for ch in self.channels.values():
            for timer in ch.timers.values():
                n += timer.latched
                timer.latched = False
                timer.on = timer.on and timer.since is not None
            ch.at_rest = _at_rest(ch.timer_list)
            if rebaseline:
                ch.baselines = _Baselines()
        return n

    def setpoints(self, probed: bool = True) -> dict[str, tuple[float, float]]:
        """Setpoints, measurement -> (alert, danger) [m] (vector: ratios to the alert region),
        of a probe-read station (a bearing) or of a virtually probed one (``probed=False``: a
        disk, setpoints x ``disk.clearance_scale``).
        """
        cfg = self.cfg
        c = cfg['bearing.clearance'] * (1.0 if probed else cfg['disk.clearance_scale'])
        sp = {'direct': (2 * c * cfg['direct.alert_fraction'],
                         2 * c * cfg['direct.danger_fraction'])}
        for m in ('x05', 'x1', 'x2'):
            sp[m] = (c * cfg[f'{m}.alert_fraction'], c * cfg[f'{m}.danger_fraction'])
        # no danger region: an infinite setpoint never trips
        sp['vector'] = (1.0, cfg['vector.danger_scale'] or math.inf)
        return sp

    # ------------------------------------------------------------------ input
    def push_trend(self, station: str, t: float, names: Iterable[str], position,
                   velocity=None) -> list[AlarmRecord]:
        """One trend message of ``station`` at simulation time ``t`` [s]: ``names``,
        ``position`` (values: m, V, rpm) and ``velocity`` (phase lags [deg]) as in
        ``analysis/<station>/trend``.  Returns the records of channels X, Y and the vote.
        A stamp older than the station's last one (a restarted rig, a replay from the start)
        clears that station's state first.
        """
        names = tuple(names)
        idx = self._index.get(names)
        if idx is None:
            idx = self._index[names] = _layout(names)
        pos = _values(position, len(names))
        vel = _values(velocity if velocity is not None else (), len(names))
        t = float(t)
        if t < self.last_t.get(station, -math.inf):
            for p in PROBES:
                self.channels.pop((station, p), None)
        self.last_t[station] = t
        rpm = pos[idx['speed']]
        # the setpoints change only with the settings (configure() replaces self.cfg)
        probed = idx['probed']
        cached = self._setpoints.get(probed)
        if cached is None or cached[0] is not self.cfg:
            sp = self.setpoints(probed=probed)
            settings = _Settings(self.cfg)
            # a value above neither setpoint of its measurement trips nothing
            settings.lowest_setpoints = tuple(min(sp[m]) for m in MEASUREMENTS)
            cached = self._setpoints[probed] = (self.cfg, sp, settings)
        sp, settings = cached[1], cached[2]
        records = [self._channel(station, p, t, rpm, pos, vel, idx[p], sp, settings)
                   for p in PROBES]
        records.append(self._vote(station, t, rpm, records, sp))
        for r in records:
            self.latest[(station, r.channel)] = r
        return records

    def _channel(self, station, p, t, rpm, pos, vel, at, sp, cfg) -> AlarmRecord:
        """One channel's record; ``at``: where its values are in the message (_layout),
        ``cfg``: the settings as attributes (_Settings).
        """
        ch = self.channels.get((station, p))
        if ch is None:
            ch = self.channels[(station, p)] = _Channel()
        i0, i1, i2, i3 = at[0]
        direct, x05, x1, x2 = pos[i0], pos[i1], pos[i2], pos[i3]
        values = {'direct': direct, 'x05': x05, 'x1': x1, 'x2': x2}
        # the 1X vector change against the baseline at this speed
        isfinite = math.isfinite
        lag1 = vel[at[2]]
        vec = x1 * cmath.exp(-1j * math.radians(lag1)) if isfinite(x1) and \
            isfinite(lag1) else complex(math.nan, math.nan)
        base = ch.baselines.find(rpm, cfg.speed_tolerance) if isfinite(rpm) else None
        vector = values['vector'] = self._vector_ratio(vec, base) if base is not None \
            else math.nan
        # not OK: gap voltage outside the linear range, or spikes (direct >> filtered)
        reason = ''
        gap = pos[at[1]]
        if isfinite(gap) and not (cfg.gap_min <= gap <= cfg.gap_max):
            reason = (f"gap {gap:.2f} V outside {cfg.gap_min:g} .. "
                      f"{cfg.gap_max:g} V")
        ratio = cfg.crest_ratio
        filt = 2.0 * sum(v for v in (x05, x1, x2) if isfinite(v))
        # (only with the 1X known: a sparse probe stream has no filtered values to compare)
        if not reason and ratio > 0 and isfinite(direct) and isfinite(x1) \
                and direct > cfg.crest_min and direct > ratio * filt:
            reason = (f'direct {direct * 1e6:.0f} um pk-pk, {filt * 1e6:.0f} um of it '
                      'filtered (spikes)')
        if reason:
            ch.not_ok_until = t + cfg.hold_s
            ch.not_ok_reason = reason
        not_ok = t <= ch.not_ok_until
        if not not_ok:
            ch.not_ok_reason = ''
            if cmath.isfinite(vec):
                ch.baselines.learn(t, rpm, vec, self.cfg)
        asserted = {}
        timers = ch.timer_list
        if QUIET_PATH and not not_ok and ch.at_rest and not any(
                isfinite(v) and v > low for v, low in zip((direct, x05, x1, x2, vector),
                                                          cfg.lowest_setpoints)):
            # nothing exceeded and every timer at rest: the loop below would change nothing
            return AlarmRecord(t, station, p, 'ok', rpm, asserted, values, sp, '', False)
        if not_ok:
            for k, m in enumerate(MEASUREMENTS):
                for j, lvl in ((0, 'alert'), (1, 'danger')):
                    timer = timers[2 * k + j]
                    timer.since = None              # _Timer.inhibit
                    timer.on = timer.latched
                    if timer.on:
                        asserted[m] = lvl
        else:
            latching = cfg.latching
            delays = cfg.delays
            for k, (m, v) in enumerate(zip(MEASUREMENTS, (direct, x05, x1, x2, vector))):
                fin = isfinite(v)
                for j, lvl in ((0, 'alert'), (1, 'danger')):
                    timer = timers[2 * k + j]
                    # _Timer.update, inlined (the loop is most of a trend point's cost)
                    if fin and v > sp[m][j]:
                        if timer.since is None:
                            timer.since = t
                        if t - timer.since >= delays[j] - 1e-12:
                            timer.on = True
                            timer.latched = latching
                    else:
                        timer.since = None
                        timer.on = timer.latched
                    if timer.on:
                        asserted[m] = lvl
        latched = any(tm.latched for tm in timers)
        ch.at_rest = _at_rest(timers)
        if not_ok:
            level = 'not_ok'
        else:
            level = _worst(asserted.values())
        return AlarmRecord(t, station, p, level, rpm, asserted, values, sp,
                           ch.not_ok_reason if not_ok else '', latched)

    def _vector_ratio(self, vec: complex, base: complex) -> float:
        """The 1X change's largest ratio to the alert region (amplitude, phase); NaN if the
        vector is unknown.
        """
        if not cmath.isfinite(vec):
            return math.nan
        cfg = self.cfg
        floor = cfg['vector.min_amp_fraction'] * cfg['bearing.clearance']
        a, a0 = abs(vec), abs(base)
        tol = max(cfg['vector.amp_fraction'] * a0, floor)
        ratio = abs(a - a0) / tol if tol > 0 else (math.inf if a != a0 else 0.0)
        if min(a, a0) > floor and cfg['vector.phase_deg'] > 0:
            dphi = abs(math.degrees(cmath.phase(vec / base)))        # 0..180
            ratio = max(ratio, dphi / cfg['vector.phase_deg'])
        return ratio

    def _vote(self, station, t, rpm, records, sp) -> AlarmRecord:
        if all(r.level == 'ok' and not r.asserted for r in records):
            # (a latched alarm is asserted: nothing asserted, nothing latched)
            return AlarmRecord(t, station, VOTED, 'ok', rpm, {}, {}, sp, '', False)
        need = 1 if self.cfg['voting'] == '1oo2' else 2
        asserted = {}
        rank = _RANK
        if len(records) < need:
            need = 0                    # (no vote can pass: nothing asserted)
        for m in MEASUREMENTS:
            # a not-OK channel votes only with what it had latched before (its record
            # asserts nothing else): a failing probe neither trips nor clears a latch
            ranks = sorted((rank[r.asserted.get(m, 'ok')] for r in records), reverse=True)
            # need channels at a level or above <=> the need-th highest rank is at least it
            top = ranks[need - 1] if need else 0
            if top >= 2:
                asserted[m] = 'danger'
            elif top >= 1:
                asserted[m] = 'alert'
        bad = [r for r in records if r.level == 'not_ok']
        level = _worst(asserted.values())
        if level == 'ok' and bad:
            level = 'not_ok'
        reason = '; '.join(f'{r.channel}: {r.not_ok}' for r in bad)
        return AlarmRecord(t, station, VOTED, level, rpm, asserted, {}, sp, reason,
                           any(r.latched for r in records))


class _Settings:
    """The settings a trend point reads, as attributes (read once per settings)."""

    def __init__(self, cfg):
        self.speed_tolerance = cfg['vector.speed_tolerance']
        self.gap_min, self.gap_max = cfg['gap.ok_min_v'], cfg['gap.ok_max_v']
        self.crest_ratio = cfg['not_ok.crest_ratio']
        self.crest_min = 2 * cfg['bearing.clearance'] * cfg['not_ok.crest_min_fraction']
        self.hold_s = cfg['not_ok.hold_s']
        self.latching = cfg['latching']
        self.delays = (cfg['alert_delay_s'], cfg['danger_delay_s'])
        self.lowest_setpoints: tuple = ()          # per measurement, set by push_trend


def _layout(names: tuple) -> dict:
    """Where a trend message's values are: per probe ((direct, 0.5X, 1X, 2X), gap, 1X lag)
    indexes into position / velocity (-1, the NaN :func:`_values` appends, where the message
    has no such value), the speed's, and whether the station is probe-read (has a gap voltage).
    """
    at = {n: i for i, n in enumerate(names)}
    out = {'speed': at.get('speed_rpm', -1), 'probed': 'X_gap_v' in at}
    for p in PROBES:
        out[p] = (tuple(at.get(name, -1) for _m, name in _PROBE_NAMES[p]),
                  at.get(f'{p}_gap_v', -1), at.get(f'{p}_1X', -1))
    return out


def _values(arr, n: int) -> list:
    """``arr`` as floats (None -> NaN), NaN-padded to ``n`` (a message with fewer values than
    names), and one NaN more at the end: what a missing name's index -1 reads (_layout).
    """
    nan = math.nan
    out = [nan if v is None else float(v) for v in arr]
    if len(out) < n:
        out += [nan] * (n - len(out))
    out.append(nan)
    return out


def _at_rest(timers) -> bool:
    """No delay running, nothing on or latched (``_Channel.at_rest``)."""
    return not any(tm.since is not None or tm.on or tm.latched for tm in timers)


_RANK = {'ok': 0, 'alert': 1, 'danger': 2}


def _worst(levels) -> str:
    best = 'ok'
    for lvl in levels:
        if _RANK[lvl] > _RANK[best]:
            best = lvl
    return best
