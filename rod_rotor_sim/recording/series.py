"""Load the signals the standard displays need (:class:`analysis.displays.ShaftRecord`) from a
``simulate`` output (.npz compressed or not, .csv) or an MCAP recording of the rig.

MCAP (topics of docs/NODES.md): the simulator's ``waveform`` blocks give every integration sample
(time, continuous shaft angle, speed, the 12 DOFs); without them the resampled
``<station>/displacement`` topics and the ``speed`` angle are used.  Key pulses come from the
``keyphasor`` topic, else from the angle.  Gap voltages come from ``bearing_a/probes`` /
``bearing_b/probes``; the clearance, probe positions, sensitivity and keyphasor mark from the
parameter declarations on ``/parameter_events`` (defaults of SCHEMA / the node otherwise).
"""
from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from ..analysis.displays import DEFAULT_PROBE_ANGLES_DEG, ShaftRecord, keyphasor_from_angle
from ..params import SCHEMA
from ..params.vocabulary import DISPLACEMENT_STATIONS, DOF_NAMES
from . import arrays
from .reader import LogError, McapLog


class SeriesError(ValueError):
    """The file cannot give the displays' signals (the message says why)."""


def load_record(path, namespace: str | None = None) -> ShaftRecord:
    """The displays' input from ``path`` (.npz, .csv or .mcap / a bag folder)."""
    p = Path(path)
    if not p.exists():
        raise SeriesError(f'{p}: no such file')
    if p.suffix == '.npz':
        return _from_columns(_npz_columns(p), str(p))
    if p.suffix == '.csv':
        return _from_columns(_csv_columns(p), str(p))
    return _from_mcap(p, namespace)


# --------------------------------------------------------------------------------------------
# simulate output

def _npz_columns(p: Path) -> dict:
    import zipfile
    if p.stat().st_size == 0:
        raise SeriesError(f'{p}: empty file (0 bytes), not a simulate output')
    try:
        z = np.load(p, allow_pickle=False)              # savez and savez_compressed alike
        if not hasattr(z, 'files'):
            raise SeriesError(f'{p}: a single .npy array, not a simulate output (.npz of '
                              'named columns)')
        with z:
            return {k: np.asarray(z[k]) for k in z.files if k != 'events'}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise SeriesError(f'{p}: not a readable .npz ({_one_line(exc)})') from exc


def _one_line(exc) -> str:
    return ' '.join(str(exc).split()) or type(exc).__name__


def _csv_columns(p: Path) -> dict:
    return read_csv_table(p)


def read_csv_table(p) -> dict:
    """Columns of a CSV with '#' comment lines (anywhere) and one header line of names."""
    try:
        with open(p) as fh:
            lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith('#')]
        names = [n.strip() for n in lines[0].split(',')]
        a = np.loadtxt(lines[1:], delimiter=',', ndmin=2)
    except (OSError, ValueError, IndexError, UnicodeDecodeError) as exc:
        raise SeriesError(f"{p}: not a readable .csv table ({_one_line(exc)})") from exc
    if a.shape[1] != len(names):
        raise SeriesError(f'{p}: {a.shape[1]} columns but {len(names)} names in the header')
    return {n: a[:, i] for i, n in enumerate(names)}


def _checked_columns(cols: dict, source: str) -> dict:
    """The columns as 1-D float arrays of one length (SeriesError naming the first bad one):
    a file that is not a simulate output says so in one line, not in a traceback later.
    """
    used = ('t', 'angle', 'speed_rpm') + DOF_NAMES + tuple(f'{d}_dimless' for d in DOF_NAMES)
    out = {}
    n = None
    for name in (k for k in used if k in cols):       # other columns are not read
        a = np.asarray(cols[name])
        if a.dtype.kind not in 'iufb':
            raise SeriesError(f'{source}: column {name!r} is not numeric ({a.dtype})')
        if a.ndim != 1:
            raise SeriesError(f'{source}: column {name!r} has shape {a.shape}, expected one '
                              'value per sample (1-D)')
        if n is None:
            n = len(a)
        elif len(a) != n:
            raise SeriesError(f'{source}: column {name!r} has {len(a)} values, t has {n} '
                              '(columns of unequal length)')
        out[name] = a.astype(float)
    t = out['t']
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise SeriesError(f'{source}: t must be finite and increasing')
    return out


def _from_columns(cols: dict, source: str) -> ShaftRecord:
    missing = [n for n in ('t',) + DOF_NAMES if n not in cols]
    if missing:
        raise SeriesError(f'{source}: not a simulate output (missing {", ".join(missing)})')
    cols = _checked_columns(cols, source)
    t = cols['t']
    if t.size < 8:
        raise SeriesError(f'{source}: only {t.size} samples')
    rpm = cols.get('speed_rpm')
    angle = cols.get('angle')
    if angle is None:
        if rpm is None:
            raise SeriesError(f'{source}: neither angle nor speed_rpm: no keyphasor')
        # integrate the speed (trapezoid) when the writer gave no angle
        w = np.asarray(rpm, dtype=float) * np.pi / 30.0
        angle = np.concatenate(([0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t))))
    stations = {s: (np.asarray(cols[DOF_NAMES[ix]], float), np.asarray(cols[DOF_NAMES[iy]], float))
                for s, (ix, iy) in DISPLACEMENT_STATIONS.items()}
    clearance = None
    if 'xA_dimless' in cols:      # the writer stores q [m] and q/c: their ratio is c
        for name in ('xA', 'yA', 'xB', 'yB'):
            d = np.asarray(cols[name + '_dimless'], float)
            ok = np.abs(d) > 1e-6
            if ok.any():
                clearance = float(np.median(np.asarray(cols[name], float)[ok] / d[ok]))
                break
    return ShaftRecord(t=t, stations=stations, keyphasor=keyphasor_from_angle(t, angle),
                       angle=np.asarray(angle, float),
                       speed_rpm=None if rpm is None else np.asarray(rpm, float),
                       clearance=clearance or SCHEMA['bearing.clearance'].default,
                       source=source)


# --------------------------------------------------------------------------------------------
# MCAP

def _stamp(h) -> float:
    return h.stamp.sec + h.stamp.nanosec * 1e-9


def _split(topic: str, suffix: str) -> str:
    """Namespace of ``<ns>/<suffix>`` ('' for none)."""
    return topic[:-len(suffix)].rstrip('/')


def _wanted(topic, ty) -> bool:
    return ((ty == 'sensor_msgs/msg/PointCloud2' and topic.endswith('/waveform'))
            or (ty == 'geometry_msgs/msg/Vector3Stamped'
                and topic.endswith(('/displacement', '/probes')))
            or (ty == 'sensor_msgs/msg/JointState' and topic.endswith('/speed'))
            or (ty == 'sensor_msgs/msg/TimeReference' and topic.endswith('/keyphasor'))
            or ty == 'rcl_interfaces/msg/ParameterEvent')


class _McapPass:
    """One pass over the channels the displays use (through the index of a finished file):
    the waveform blocks and the Vector3Stamped topics decoded as arrays a chunk at a time
    (:mod:`.arrays`), the few others with the generic decoder.  ``on_wave(ns, names, rows)``
    takes the waveform rows instead of keeping them (a streamed record).
    """

    def __init__(self, p: Path, on_wave=None, keep_disp: bool = True):
        self.wave = defaultdict(list)       # ns -> [array (n, fields)]
        self.wave_fields = {}
        self.disp = defaultdict(lambda: defaultdict(list))    # ns -> station -> [(t, x, y)]
        self.probes = defaultdict(lambda: defaultdict(list))  # ns -> station -> [(t,vx,vy,v0)]
        self.angle = defaultdict(list)      # ns -> [(t, angle, rpm)]
        self.keys = defaultdict(list)
        self.params = {}
        self._caches = defaultdict(dict)
        self._decoders = {}
        self._on_wave = on_wave
        self._keep_disp = keep_disp
        log = McapLog(p)
        try:
            for b in log.blocks(lambda ch, sc: bool(sc) and _wanted(ch.topic, sc.name)):
                self._block(b, p)
        except LogError as exc:
            raise SeriesError(str(exc)) from exc
        for problem in log.scan.problems:
            print(f'{p}: {problem}; read what is intact before it (salvage: rod-rotor-sim '
                  f'mcap recover {p} OUT.mcap)', file=sys.stderr)

    def _block(self, b, p):
        topic, ty = b.channel.topic, b.schema.name
        if ty == 'sensor_msgs/msg/PointCloud2':
            ns = _split(topic, 'waveform')
            names, rows, _ = arrays.waveform_rows(b.payloads, self._caches[topic])
            if not len(rows):
                return
            self.wave_fields.setdefault(ns, names)
            if names != self.wave_fields[ns]:
                return
            if self._on_wave is not None:
                self._on_wave(ns, names, rows)
            else:
                self.wave[ns].append(rows)
            return
        if ty == 'geometry_msgs/msg/Vector3Stamped':
            xyz = self._vectors(b)
            if xyz is None:
                return
            t, v = xyz
            if topic.endswith('/displacement'):
                if self._keep_disp:
                    ns, st = topic[:-len('/displacement')].rpartition('/')[::2]
                    self.disp[ns][st].append((t, v[:, 0], v[:, 1]))
            else:
                ns, st = topic[:-len('/probes')].rpartition('/')[::2]
                self.probes[ns][st].append((t, v[:, 0], v[:, 1], v[:, 2]))
            return
        dec = self._decoder(b, p)
        if dec is None:
            return
        for data in b.rows():
            try:
                m = dec(bytes(data))
            except Exception:               # damaged payload (salvaged data): skip it
                continue
            if ty == 'sensor_msgs/msg/JointState':
                if m.position and m.velocity:
                    self.angle[_split(topic, 'speed')].append(
                        (_stamp(m.header), m.position[0], m.velocity[0] * 30.0 / np.pi))
            elif ty == 'sensor_msgs/msg/TimeReference':
                self.keys[_split(topic, 'keyphasor')].append(
                    m.time_ref.sec + m.time_ref.nanosec * 1e-9)
            else:
                for group in (m.new_parameters, m.changed_parameters):
                    for pv in group:
                        self.params.setdefault((m.node, pv.name),
                                               arrays.parameter_value(pv.value))

    def _vectors(self, b):
        if isinstance(b.payloads, np.ndarray):
            try:
                return arrays.vector3_stamped(b.payloads)
            except arrays.NotThisLayout:
                pass
        dec = self._decoder(b, None)
        if dec is None:
            return None
        ms = []
        for data in b.rows():
            try:
                ms.append(dec(bytes(data)))
            except Exception:
                continue
        return (np.array([_stamp(m.header) for m in ms]),
                np.array([[m.vector.x, m.vector.y, m.vector.z] for m in ms]).reshape(-1, 3))

    def _decoder(self, b, p):
        cid = b.channel.id
        if cid not in self._decoders:
            try:
                self._decoders[cid] = arrays.generic_decoder(b.schema,
                                                             b.channel.message_encoding)
            except Exception as exc:        # a damaged schema text: skip the topic, say so
                self._decoders[cid] = None
                print(f'{p}: {b.channel.topic}: schema {b.schema.name} unusable ({exc}); '
                      'topic skipped', file=sys.stderr)
        return self._decoders[cid]

    def param(self, ns: str, name: str, default):
        for (node, pname), v in self.params.items():
            if pname == name and (not ns or node.startswith(ns + '/')):
                return v
        return default


def _from_mcap(p: Path, namespace: str | None) -> ShaftRecord:
    got = _McapPass(p)
    wave, wave_fields, disp, probes = got.wave, got.wave_fields, got.disp, got.probes
    angle, keys = got.angle, got.keys
    spaces = sorted(set(wave) | set(disp))
    if not spaces:
        raise SeriesError(f'{p}: no waveform or displacement topics (docs/NODES.md) in the log')
    if namespace is not None:
        ns = namespace.strip('/')
        ns = '/' + ns if ns else ''
        if ns not in spaces:
            raise SeriesError(f'{p}: no rotor under namespace {namespace!r} '
                              f'(found {", ".join(s or "/" for s in spaces)})')
    else:
        ns = spaces[0]

    def param(name, default):
        return got.param(ns, name, default)

    if ns in wave:
        # fields x samples, one contiguous row per field: numpy.interp copies a strided column
        # at every call (the displays read the signals window by window); transposed chunk
        # by chunk (cache-sized pieces: 5x faster than one transpose of the whole)
        parts = wave.pop(ns)
        data = np.empty((parts[0].shape[1], sum(len(w) for w in parts)))
        np.concatenate([w.T for w in parts], axis=1, out=data)
        del parts
        names = wave_fields[ns]
        t = data[names.index('t')]
        if np.any(np.diff(t) <= 0):     # blocks out of order or duplicated (rare): sort
            data = data[:, np.argsort(t, kind='stable')]
            t = data[names.index('t')]
            keep = np.concatenate(([True], np.diff(t) > 0))     # duplicated blocks
            data = np.ascontiguousarray(data[:, keep])
            t = data[names.index('t')]
        col = {n: data[i] for i, n in enumerate(names)}
        missing = [n for n in ('angle',) + DOF_NAMES if n not in col]
        if missing:
            raise SeriesError(f'{p}: waveform without fields {", ".join(missing)}')
        stations = {s: (col[DOF_NAMES[ix]], col[DOF_NAMES[iy]])
                    for s, (ix, iy) in DISPLACEMENT_STATIONS.items()}
        ang, rpm = col['angle'], col.get('speed_rpm')
    else:
        st_data = {}
        for st, parts in disp[ns].items():
            a = np.column_stack([np.concatenate(c) for c in zip(*parts)])
            st_data[st] = a[np.lexsort(a.T[::-1])]          # sorted as rows, as before
        t = st_data[min(st_data, key=lambda s: -len(st_data[s]))][:, 0]
        stations = {s: (np.interp(t, a[:, 0], a[:, 1]), np.interp(t, a[:, 0], a[:, 2]))
                    for s, a in st_data.items()}
        ang = rpm = None
        if angle.get(ns):
            a = np.array(sorted(angle[ns]))
            ang, rpm = np.interp(t, a[:, 0], a[:, 1]), np.interp(t, a[:, 0], a[:, 2])
    if t.size < 8:
        raise SeriesError(f'{p}: only {t.size} samples under {ns or "/"}')
    mark = float(param('keyphasor.mark_deg', 0.0))
    if keys.get(ns):
        kp = np.unique(np.asarray(keys[ns], dtype=float))
    elif ang is not None:
        kp = keyphasor_from_angle(t, ang, mark)
    else:
        raise SeriesError(f'{p}: no keyphasor topic and no shaft angle under {ns or "/"}')
    gap = {}
    for st, parts in probes.get(ns, {}).items():
        a = np.column_stack([np.concatenate(c) for c in zip(*parts)])
        a = np.ascontiguousarray(a[np.lexsort(a.T[::-1])].T)    # contiguous columns:
        gap[st] = (a[0], a[1], a[2], float(np.median(a[3])))    # numpy.interp copies others
    return ShaftRecord(
        t=t, stations=stations, keyphasor=kp, angle=ang, speed_rpm=rpm,
        clearance=float(param('bearing.clearance', SCHEMA['bearing.clearance'].default)),
        gap=gap,
        probe_angles_deg=(float(param('probes.x_angle_deg', DEFAULT_PROBE_ANGLES_DEG[0])),
                          float(param('probes.y_angle_deg', DEFAULT_PROBE_ANGLES_DEG[1]))),
        sensitivity=float(param('probes.sensitivity_v_per_mm', 7.87)) * 1e3,
        source=f'{p}{" " + ns if ns else ""}')


# --------------------------------------------------------------------------------------------
# A long recording, segment by segment

class StreamedRecord:
    """A recording read a segment at a time, for the displays computed per revolution (the
    trend): memory holds one segment (``segment_samples`` waveform rows of five columns, ~80 MB
    at the default), whatever the log's length.

    Only the ``waveform`` blocks of the namespace (time, angle, speed and the station's two
    DOFs) and the parameter declarations are read; key pulses come from the shaft angle (the
    simulator's own definition, at ``keyphasor.mark_deg``).  :meth:`segments` yields
    ``(ShaftRecord, last)``; consecutive segments share the samples of their last
    ``overlap_keys`` key pulses, so a per-revolution window computed near a segment's end is
    computed again, whole, in the next one.
    """

    def __init__(self, path, station: str, namespace: str | None = None,
                 segment_samples: int = 2_000_000):
        self.path = Path(path)
        if not self.path.exists():
            raise SeriesError(f'{self.path}: no such file')
        if station not in DISPLACEMENT_STATIONS:
            raise SeriesError(f'no station {station!r} (have {", ".join(DISPLACEMENT_STATIONS)})')
        self.station = station
        self.namespace = namespace
        self.segment_samples = int(segment_samples)
        self.source = str(self.path)
        self.probe_angles_deg = DEFAULT_PROBE_ANGLES_DEG
        self.clearance = SCHEMA['bearing.clearance'].default
        self.sensitivity = 7.87e3
        self.samples = 0                    # rows read by the last pass of segments()
        self.walked = False                 # the last pass was a walk (no usable index)
        self.waveform_found = False         # it met a waveform topic (any namespace)

    def segments(self, overlap_keys: int = 24):
        """Yield ``(ShaftRecord, last)`` segment by segment (see the class)."""
        want_ns = None
        if self.namespace is not None:
            ns = self.namespace.strip('/')
            want_ns = '/' + ns if ns else ''
        ix, iy = DISPLACEMENT_STATIONS[self.station]
        cols = ('t', 'angle', 'speed_rpm', DOF_NAMES[ix], DOF_NAMES[iy])
        params, cache, decoders = {}, {}, {}
        parts, n, tail = [], 0, None
        found = set()
        self.samples = 0
        log = McapLog(self.path)
        self.walked, self.waveform_found = not log.indexed(), False

        def wanted(ch, sc):
            return bool(sc) and (
                (sc.name == 'sensor_msgs/msg/PointCloud2' and ch.topic.endswith('/waveform'))
                or sc.name == 'rcl_interfaces/msg/ParameterEvent')
        try:
            blocks = log.blocks(wanted)
            pending = None
            for b in blocks:
                if b.schema.name == 'rcl_interfaces/msg/ParameterEvent':
                    _declarations(b, params, decoders)
                    continue
                ns = _split(b.channel.topic, 'waveform')
                found.add(ns)
                self.waveform_found = True
                if want_ns is None:
                    want_ns = ns
                if ns != want_ns:
                    continue
                names, sel, _ = arrays.waveform_columns(b.payloads, cols, cache)
                if not len(sel):
                    continue
                if any(c not in names for c in (cols[1], cols[3], cols[4])):
                    raise SeriesError(f'{self.path}: waveform without fields angle, '
                                      f'{cols[3]}, {cols[4]}')
                parts.append(sel)
                n += len(sel)
                self.samples += len(sel)
                if n >= self.segment_samples:
                    if pending is not None:
                        yield pending, False
                    seg, tail = self._segment(parts, tail, params, overlap_keys)
                    pending = seg
                    parts, n = [], 0
            if parts or pending is None:
                if pending is not None:
                    yield pending, False
                pending, tail = self._segment(parts, tail, params, overlap_keys)
            if pending is None:
                raise SeriesError(f'{self.path}: no waveform topic'
                                  + (f' under {want_ns or "/"} (found '
                                     f'{", ".join(s or "/" for s in sorted(found))})'
                                     if found else ' (docs/NODES.md) in the log'))
            yield pending, True
        except LogError as exc:
            raise SeriesError(str(exc)) from exc
        for problem in log.scan.problems:
            print(f'{self.path}: {problem}; read what is intact before it (salvage: '
                  f'rod-rotor-sim mcap recover {self.path} OUT.mcap)', file=sys.stderr)

    def _segment(self, parts, tail, params, overlap_keys):
        """(ShaftRecord of ``tail`` + ``parts``, the rows the next segment starts with)."""
        if not parts and tail is None:
            return None, None
        # one copy per column, straight into contiguous arrays (numpy.interp copies strided
        # ones at every call); sorted only if the blocks are out of order or duplicated
        cols = [np.concatenate(([tail[j]] if tail is not None else [])
                               + [p[:, j] for p in parts]) for j in range(5)]
        if np.any(np.diff(cols[0]) <= 0):
            order = np.argsort(cols[0], kind='stable')
            cols = [c[order] for c in cols]
            keep = np.concatenate(([True], np.diff(cols[0]) > 0))     # duplicated blocks
            cols = [c[keep] for c in cols]
        t, ang = cols[0], cols[1]
        ns_params = {name: v for (_node, name), v in params.items()}
        mark = float(ns_params.get('keyphasor.mark_deg', 0.0))
        self.probe_angles_deg = (
            float(ns_params.get('probes.x_angle_deg', DEFAULT_PROBE_ANGLES_DEG[0])),
            float(ns_params.get('probes.y_angle_deg', DEFAULT_PROBE_ANGLES_DEG[1])))
        self.clearance = float(ns_params.get('bearing.clearance', self.clearance))
        self.sensitivity = float(ns_params.get('probes.sensitivity_v_per_mm', 7.87)) * 1e3
        kp = keyphasor_from_angle(t, ang, mark) if len(t) >= 8 else np.zeros(0)
        start = max(int(np.searchsorted(t, kp[-overlap_keys])) - 4, 0) \
            if len(kp) > overlap_keys else 0
        tail = [c[start:].copy() for c in cols]     # a copy: not the whole segment kept
        rpm = cols[2] if np.isfinite(cols[2]).all() else None
        rec = ShaftRecord(t=t, stations={self.station: (cols[3], cols[4])},
                          keyphasor=kp, angle=ang, speed_rpm=rpm, clearance=self.clearance,
                          probe_angles_deg=self.probe_angles_deg,
                          sensitivity=self.sensitivity, source=self.source)
        return rec, tail


def _declarations(block, params: dict, decoders: dict) -> None:
    """Parameter values of ParameterEvent messages (new and changed, first seen kept)."""
    cid = block.channel.id
    if cid not in decoders:
        try:
            decoders[cid] = arrays.generic_decoder(block.schema, block.channel.message_encoding)
        except Exception:
            decoders[cid] = None
    dec = decoders[cid]
    if dec is None:
        return
    for data in block.rows():
        try:
            m = dec(bytes(data))
        except Exception:
            continue
        for group in (m.new_parameters, m.changed_parameters):
            for pv in group:
                params.setdefault((m.node, pv.name), arrays.parameter_value(pv.value))
