"""The displays that show a window of a recording, read through the file's index: only the
chunks of that window are decompressed, so the cost and memory do not grow with the log.

Which revolutions a display shows is decided from the key pulses, and the key pulses' messages
(``<ns>/keyphasor``, one per revolution) are listed with their log times in the MessageIndex
records of a finished file: the windows are chosen before any chunk is read.  Then the chunks
of those log-time windows are read (:meth:`McapLog.blocks` with ``log_ranges``): the
``waveform`` blocks (the five fields a display of one station uses) and the key pulses
(their exact instants).  The record handed to the display (:class:`ShaftRecord`) holds the
samples of those windows only and the instants of all key pulses (exact ones inside the
windows, the others from their log times), so the display computes the same windows as on
the whole record:

* ``orbit``, ``full-spectrum``: the last revolutions (``--revs``, 2 and 16) up to the end of
  the log;
* ``cascade``, ``waterfall``: the spectrum windows spread over the log (at most
  :data:`~rod_rotor_sim.analysis.display_figures.MAX_ROWS` of them), plus the log's first and
  last chunk (its time span);
* ``centerline``: every revolution's average gap -- the station's ``probes`` topic and the key
  pulses only (no waveform block is decoded).

A file without the index (unfinished, damaged summary) is walked instead, twice: the key
pulses and declarations, then the windows' rows (:func:`_walked_record`).  A file without a
keyphasor or waveform topic gives None: the caller reads the whole record
(:func:`.series.load_record`).
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from ..analysis.displays import DEFAULT_PROBE_ANGLES_DEG, ShaftRecord
from ..params.vocabulary import DISPLACEMENT_STATIONS, DOF_NAMES
from . import arrays
from .reader import LogError, McapLog
from .series import SeriesError, _declarations

#: the displays read here (the others stream or read the whole record)
WINDOW_KINDS = ('orbit', 'full-spectrum', 'cascade', 'waterfall', 'centerline')
#: log time added before and after each window [ns]: a waveform block is logged after its
#: samples (up to one block, ~12 ms, plus the recorder's latency)
MARGIN_NS = 500_000_000
_WAVE = 'sensor_msgs/msg/PointCloud2'
_KEY = 'sensor_msgs/msg/TimeReference'
_PARAMS = 'rcl_interfaces/msg/ParameterEvent'
_VEC = 'geometry_msgs/msg/Vector3Stamped'


def display_record(path, kind: str, station: str, namespace: str | None = None,
                   revs: int | None = None, max_rows: int = 60):
    """The :class:`ShaftRecord` display ``kind`` of ``station`` needs, read window by window
    (see the module); None if the log must be read whole instead.
    """
    if kind not in WINDOW_KINDS or station not in DISPLACEMENT_STATIONS:
        return None
    if kind == 'centerline' and station not in ('bearing_a', 'bearing_b'):
        kind = 'orbit'          # the display refuses the station: a small record will do
    try:
        log = McapLog(path)
        rec = _record(log, kind, station, namespace, revs, max_rows) if log.indexed() else \
            _walked_record(log, kind, station, namespace, revs, max_rows)
    except LogError as exc:
        raise SeriesError(str(exc)) from exc
    for problem in log.scan.problems:
        print(f'{path}: {problem}; read what is intact before it (salvage: rod-rotor-sim '
              f'mcap recover {Path(path)} OUT.mcap)', file=sys.stderr)
    return rec


def _record(log, kind, station, namespace, revs, max_rows):
    """display_record's work on an indexed log."""
    chans = _channels(log)
    ns = _namespace(log, chans, namespace)
    if ns is None:
        return None
    wave, key = chans['waveform'].get(ns), chans['keyphasor'].get(ns)
    if key is None:
        return None
    key_log = log.message_times(key.id)
    if key_log is None or len(key_log) < 3:
        return None
    if kind == 'centerline':
        probe = chans['probes'].get((ns, station))
        if probe is None:
            return None
        return _centerline_record(log, ns, station, probe, key, chans)
    if wave is None:
        return None
    return _window_record(log, kind, ns, station, wave, key, key_log, chans, revs,
                          max_rows)


def _walked_record(log, kind, station, namespace, revs, max_rows):
    """display_record's work on a file without an index (unfinished, damaged summary), by
    the tolerant walk: a first pass for the key pulses and the parameter declarations (it
    also meets every channel), then one for the windows' waveform rows (the centerline: the
    probes) -- every chunk decompressed twice, but only the windows held, as on a finished
    file.  None where the indexed reading would give None too.
    """
    keys, params, decoders = {}, {}, {}
    for b in log.blocks(lambda ch, sc: bool(sc) and (
            sc.name == _KEY and ch.topic.endswith('/keyphasor') or sc.name == _PARAMS)):
        if b.schema.name == _PARAMS:
            _declarations(b, params, decoders)
            continue
        ref = _key_pulses(b)
        if len(ref) != len(b):
            return None                 # a layout the array reader does not know
        keys.setdefault(b.channel.id, []).append((b.log_times, ref))
    chans = _channels(log)
    ns = _namespace(log, chans, namespace)
    if ns is None:
        return None
    wave, key = chans['waveform'].get(ns), chans['keyphasor'].get(ns)
    if key is None or key.id not in keys:
        return None
    key_log = np.concatenate([t for t, _ in keys[key.id]])
    if len(key_log) < 3:
        return None
    if kind == 'centerline':
        probe = chans['probes'].get((ns, station))
        if probe is None:
            return None
        return _centerline_record(log, ns, station, probe, key, chans, params)
    if wave is None:
        return None
    return _window_record(log, kind, ns, station, wave, key, [(-1, key_log)], chans, revs,
                          max_rows, exact=np.concatenate([r for _, r in keys[key.id]]),
                          params=params)


def check_namespace(path, namespace: str | None) -> None:
    """Raise SeriesError (one line) if a finished log has no rotor under ``namespace``
    (from its index: no chunk read); nothing to say otherwise.
    """
    if namespace is None:
        return
    try:
        log = McapLog(path)
        if log.indexed():
            _namespace(log, _channels(log), namespace)
    except LogError as exc:
        raise SeriesError(str(exc)) from exc


# ------------------------------------------------------------------------------------ parts

def _channels(log):
    """The rig's channels by role: waveform/keyphasor by namespace, probes by (ns, station)."""
    out = {'waveform': {}, 'keyphasor': {}, 'probes': {}, 'params': []}
    for ch in log.channels.values():
        sc = log.schemas.get(ch.schema_id)
        ty = sc.name if sc else ''
        topic = ch.topic
        if ty == _WAVE and topic.endswith('/waveform'):
            out['waveform'].setdefault(_ns(topic, 'waveform'), ch)
        elif ty == _KEY and topic.endswith('/keyphasor'):
            out['keyphasor'].setdefault(_ns(topic, 'keyphasor'), ch)
        elif ty == _VEC and topic.endswith('/probes'):
            ns, st = topic[:-len('/probes')].rpartition('/')[::2]
            out['probes'].setdefault((ns, st), ch)
        elif ty == _PARAMS:
            out['params'].append(ch)
    return out


def _ns(topic: str, suffix: str) -> str:
    return topic[:-len(suffix)].rstrip('/')


def _namespace(log, chans, namespace):
    """The rotor namespace to read ('' for none), as load_record picks it; None if the log
    has none; SeriesError if ``namespace`` is not one of them.
    """
    spaces = sorted(set(chans['waveform']) | {      # <ns>/<station>/displacement
        ch.topic[:-len('/displacement')].rpartition('/')[0] for ch in log.channels.values()
        if ch.topic.endswith('/displacement')})
    if not spaces:
        return None
    if namespace is None:
        return spaces[0]
    ns = namespace.strip('/')
    ns = '/' + ns if ns else ''
    if ns not in spaces:                        # as load_record says it, without a pass
        raise SeriesError(f'{log.path}: no rotor under namespace {namespace!r} '
                          f'(found {", ".join(s or "/" for s in spaces)})')
    return ns


def _params(log, chans):
    """Parameter declarations (first seen): only the chunks holding parameter events are
    read (the declarations at the start, the rare changes).
    """
    params, decoders = {}, {}
    ids = {c.id for c in chans['params']}
    if ids:
        for b in log.blocks(lambda ch, _sc: ch.id in ids):
            _declarations(b, params, decoders)
    return params


def _settings(params, ns):
    """(probe angles [deg], clearance [m], sensitivity [V/m]) of namespace ``ns``."""
    from ..params import SCHEMA
    got = {}
    for (node, name), v in params.items():
        if not ns or node.startswith(ns + '/'):
            got.setdefault(name, v)
    return ((float(got.get('probes.x_angle_deg', DEFAULT_PROBE_ANGLES_DEG[0])),
             float(got.get('probes.y_angle_deg', DEFAULT_PROBE_ANGLES_DEG[1]))),
            float(got.get('bearing.clearance', SCHEMA['bearing.clearance'].default)),
            float(got.get('probes.sensitivity_v_per_mm', 7.87)) * 1e3)


def _key_pulses(b) -> np.ndarray:
    """Pulse instants [s] (``time_ref``) of a keyphasor block (no message objects)."""
    try:
        return arrays.time_references(b.payloads)[1]
    except arrays.NotThisLayout:
        return np.zeros(0)


def _index_windows(kind, n, revs, max_rows, lo=0, hi=0):
    """Key-pulse index windows ``[(first, last)]`` of display ``kind`` over ``n`` pulses, of
    which the first ``lo`` and the last ``hi`` lie outside the waveform (the display drops
    them), as display_figures computes them; and whether the log's first/last chunks are
    needed (its span: where the display's own pulse filter cuts).
    """
    if kind in ('orbit', 'full-spectrum'):
        r = int(revs or (2 if kind == 'orbit' else 16))
        return [(max(n - hi - 1 - r - 2, 0), max(n - hi - 1, 0))], False, True
    r = int(revs or 8)
    step = max(r, int(math.ceil((n - 1) / max_rows)))
    return [(lo + i, lo + i + r) for i in range(0, n - lo - hi - r, step)], True, True


def _window_record(log, kind, ns, station, wave, key, per_chunk, chans, revs, max_rows,
                   exact=None, params=None):
    # the n-th key pulse is the n-th keyphasor message (chunks in file order, log-time order
    # within a chunk); its log time says which chunks hold its revolution.  ``exact``: every
    # pulse's instant, known already (a walked file); ``params``: the declarations, if read
    key_log = np.concatenate([t for _, t in per_chunk]).astype(np.float64)
    first = dict(zip((c for c, _ in per_chunk),
                     np.cumsum([0] + [len(t) for _, t in per_chunk[:-1]]).tolist()))
    n = len(key_log)
    ix, iy = DISPLACEMENT_STATIONS[station]
    cols = ('t', 'angle', 'speed_rpm', DOF_NAMES[ix], DOF_NAMES[iy])
    wins, head, tail = _index_windows(kind, n, revs, max_rows)
    # the declarations from the windows' own chunks when those hold every chunk with a
    # parameter event (the cascade's do: 3 chunks not decompressed again)
    pids = set() if params is not None else {c.id for c in chans['params']}
    for _attempt in range(2):
        got = _read_windows(log, wave, key, key_log, first, cols, wins, head, tail,
                            given=exact, params_ids=pids)
        if got is None:
            return None
        data, pulses, declared = got
        # pulses before the waveform's first sample or after its last: the display drops
        # them, so its windows are those of the pulses that remain (read again if they move)
        lo = int(np.sum(pulses < data[0, 0]))
        hi = int(np.sum(pulses > data[-1, 0]))
        moved, head, tail = _index_windows(kind, n, revs, max_rows, lo, hi)
        if moved == wins:
            break
        wins = moved
    data = data[_rows_near(data[:, 0], pulses, wins, head, tail)]
    c = [np.ascontiguousarray(data[:, j]) for j in range(5)]
    if params is None:
        params = _params(log, chans) if declared is None else declared
    angles, clearance, sens = _settings(params, ns)
    return ShaftRecord(t=c[0], stations={station: (c[3], c[4])}, keyphasor=pulses,
                       angle=c[1], speed_rpm=c[2] if np.isfinite(c[2]).all() else None,
                       clearance=clearance, probe_angles_deg=angles, sensitivity=sens,
                       source=f'{log.path}{" " + ns if ns else ""}')


def _read_windows(log, wave, key, key_log, first, cols, wins, head, tail, given=None,
                  params_ids=frozenset()):
    """(waveform rows (time-sorted, ``cols``), every pulse instant [s], declarations) of
    the chunks of the pulse windows ``wins`` (and of the log's ends), or None if they hold
    none; with ``given`` (every pulse instant) the key pulses are not read again.  The
    declarations are those of the channels ``params_ids`` (an indexed log's) as
    :func:`_params` gives them, if every chunk holding them was among those read; else
    None.
    """
    n = len(key_log)
    ranges = [(key_log[max(a - 1, 0)] - MARGIN_NS, key_log[min(b + 1, n - 1)] + MARGIN_NS)
              for a, b in wins]
    if head:
        ranges.append((-math.inf, key_log[0] + MARGIN_NS))
    if tail:
        ranges.append((key_log[-1] - MARGIN_NS, math.inf))
    parts, known, exact, cache = [], [], [], {}
    declared, decoders, declared_in = {}, {}, set()
    ids = {wave.id, *params_ids} if given is not None else {wave.id, key.id, *params_ids}
    for b in log.blocks(lambda ch, _sc: ch.id in ids, log_ranges=ranges):
        if b.channel.id in params_ids:      # whole blocks: the index reads chunks whole
            _declarations(b, declared, decoders)
            declared_in.add(b.chunk_offset)
            continue
        if b.channel.id == key.id:
            ref = _key_pulses(b)
            if len(ref) == len(b) and b.chunk_offset in first:
                known.append(first[b.chunk_offset] + np.arange(len(b)))
                exact.append(ref)
            continue
        b = b.within(ranges)                # the chunk's messages in the windows only
        if not len(b):
            continue
        names, sel, _ = arrays.waveform_columns(b.payloads, cols, cache)
        if len(sel) and all(c in names for c in (cols[1], cols[3], cols[4])):
            parts.append(sel)
    if not parts or not known and given is None:
        return None
    if not params_ids or not _chunks_with(log, params_ids) <= declared_in:
        declared = None
    data = np.concatenate(parts)
    if np.any(np.diff(data[:, 0]) <= 0):        # blocks out of order or duplicated
        data = data[np.argsort(data[:, 0], kind='stable')]
        data = data[np.concatenate(([True], np.diff(data[:, 0]) > 0))]
    if given is not None:
        return data, given, declared
    known, exact = np.concatenate(known), np.concatenate(exact)
    # every pulse: exact where its message was read (the windows' ends), the others
    # interpolated between those by their number (beyond them: by their log time)
    pulses = np.interp(np.arange(n), known, exact)
    off = float(np.median(key_log[known] - exact * 1e9))
    out = (np.arange(n) < known[0]) | (np.arange(n) > known[-1])
    pulses[out] = (key_log[out] - off) / 1e9
    pulses[known] = exact
    return data, pulses, declared


def _chunks_with(log, channel_ids) -> set:
    """Offsets of an indexed log's chunks that hold a message of ``channel_ids``."""
    return {ci.chunk_start_offset for ci in log.index().chunks
            if not channel_ids.isdisjoint(ci.message_index_offsets)}


def _rows_near(t, pulses, wins, head, tail):
    """Samples (``t`` sorted) within one revolution of a window, and the first and last
    samples of the log when the display needs its span.
    """
    keep = np.zeros(len(t), bool)
    n = len(pulses)
    for a, b in wins:
        lo = pulses[max(min(a, n - 1) - 1, 0)]
        hi = pulses[min(b + 1, n - 1)] if b + 1 < n else math.inf
        # lo <= t <= hi as one slice of the sorted times (not 3 passes over all of them
        # per window: 0.13 CPU-s of the demo's 60-window cascade)
        keep[np.searchsorted(t, lo, 'left'):np.searchsorted(t, hi, 'right')] = True
    if head:
        keep[:256] = True                       # the log's start: where the record begins
    if tail:
        keep[-256:] = True
    return keep


def _centerline_record(log, ns, station, probe, key, chans, params=None):
    """The centerline's record: the station's gap voltages and the key pulses, whole log
    (``params``: the declarations, if read already).
    """
    parts, keys = [], []
    # the declarations in the same pass (the chunks holding them are read as by _params)
    pids = {c.id for c in chans['params']} if params is None else set()
    declared, decoders = {}, {}
    for b in log.blocks(lambda ch, _sc: ch.id in (probe.id, key.id) or ch.id in pids):
        if b.channel.id in pids:
            _declarations(b, declared, decoders)
            continue
        if b.channel.id == key.id:
            keys.append(_key_pulses(b))
            continue
        try:
            t, v = arrays.vector3_stamped(b.payloads)
        except (arrays.NotThisLayout, ValueError):
            return None
        parts.append(np.column_stack([t, v]))
    if not parts or not keys:
        return None
    a = np.concatenate(parts)
    a = a[np.lexsort(a.T[::-1])]
    # contiguous columns: numpy.interp copies a strided one at every call (the centerline
    # reads the signals once per revolution: 128,000 copies of the hour's time column)
    t, vx, vy, vc = (np.ascontiguousarray(a[:, j]) for j in range(4))
    del a
    angles, clearance, sens = _settings(declared if params is None else params, ns)
    from ..analysis.displays import gap_to_position
    v0 = float(np.median(vc))
    x, y = gap_to_position(vx, vy, v0, sens, angles)
    return ShaftRecord(t=t, stations={station: (x, y)},
                       keyphasor=np.unique(np.concatenate(keys)),
                       clearance=clearance, gap={station: (t, vx, vy, v0)},
                       probe_angles_deg=angles, sensitivity=sens,
                       source=f'{log.path}{" " + ns if ns else ""}')
