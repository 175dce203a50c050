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

from collections import defaultdict
from pathlib import Path

import numpy as np

from ..analysis.displays import DEFAULT_PROBE_ANGLES_DEG, ShaftRecord, keyphasor_from_angle
from ..params import SCHEMA
from ..params.vocabulary import DISPLACEMENT_STATIONS, DOF_NAMES
from .logs import decoded_messages, parameter_value
from .reader import LogError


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


def _from_mcap(p: Path, namespace: str | None) -> ShaftRecord:
    wave = defaultdict(list)          # ns -> [array (n, fields)]
    wave_fields = {}
    disp = defaultdict(lambda: defaultdict(list))     # ns -> station -> [(t, x, y)]
    probes = defaultdict(lambda: defaultdict(list))   # ns -> station -> [(t, vx, vy, v0)]
    angle = defaultdict(list)          # ns -> [(t, angle, rpm)]
    keys = defaultdict(list)
    params = {}

    def wanted(topic, ty):
        return ((ty == 'sensor_msgs/msg/PointCloud2' and topic.endswith('/waveform'))
                or (ty == 'geometry_msgs/msg/Vector3Stamped'
                    and topic.endswith(('/displacement', '/probes')))
                or (ty == 'sensor_msgs/msg/JointState' and topic.endswith('/speed'))
                or (ty == 'sensor_msgs/msg/TimeReference' and topic.endswith('/keyphasor'))
                or ty == 'rcl_interfaces/msg/ParameterEvent')

    try:
        for ch, schema, _, m in decoded_messages(p, wanted):
            topic, ty = ch.topic, schema.name
            if ty == 'sensor_msgs/msg/PointCloud2':
                ns = _split(topic, 'waveform')
                names = [f.name for f in m.fields]
                offs = [f.offset for f in m.fields]
                if m.width == 0 or m.point_step != 8 * len(names) or offs != \
                        [8 * i for i in range(len(names))]:
                    continue          # not this project's float64 layout
                wave_fields.setdefault(ns, names)
                if names != wave_fields[ns]:
                    continue
                dt = '>f8' if m.is_bigendian else '<f8'
                wave[ns].append(np.frombuffer(bytes(m.data), dt).reshape(m.width, len(names)))
            elif ty == 'geometry_msgs/msg/Vector3Stamped':
                if topic.endswith('/displacement'):
                    ns, st = topic[:-len('/displacement')].rpartition('/')[::2]
                    disp[ns][st].append((_stamp(m.header), m.vector.x, m.vector.y))
                else:
                    ns, st = topic[:-len('/probes')].rpartition('/')[::2]
                    probes[ns][st].append((_stamp(m.header), m.vector.x, m.vector.y,
                                           m.vector.z))
            elif ty == 'sensor_msgs/msg/JointState':
                if m.position and m.velocity:
                    angle[_split(topic, 'speed')].append(
                        (_stamp(m.header), m.position[0], m.velocity[0] * 30.0 / np.pi))
            elif ty == 'sensor_msgs/msg/TimeReference':
                keys[_split(topic, 'keyphasor')].append(
                    m.time_ref.sec + m.time_ref.nanosec * 1e-9)
            else:
                for group in (m.new_parameters, m.changed_parameters):
                    for pv in group:
                        params.setdefault((m.node, pv.name), parameter_value(pv.value))
    except LogError as exc:
        raise SeriesError(str(exc)) from exc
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
        for (node, pname), v in params.items():
            if pname == name and (not ns or node.startswith(ns + '/')):
                return v
        return default

    if ns in wave:
        data = np.vstack(wave[ns])
        names = wave_fields[ns]
        data = data[np.argsort(data[:, names.index('t')], kind='stable')]
        t = data[:, names.index('t')]
        keep = np.concatenate(([True], np.diff(t) > 0))     # duplicated blocks
        data, t = data[keep], t[keep]
        col = {n: data[:, i] for i, n in enumerate(names)}
        missing = [n for n in ('angle',) + DOF_NAMES if n not in col]
        if missing:
            raise SeriesError(f'{p}: waveform without fields {", ".join(missing)}')
        stations = {s: (col[DOF_NAMES[ix]], col[DOF_NAMES[iy]])
                    for s, (ix, iy) in DISPLACEMENT_STATIONS.items()}
        ang, rpm = col['angle'], col.get('speed_rpm')
    else:
        st_data = {s: np.array(sorted(v)) for s, v in disp[ns].items()}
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
    for st, rows in probes.get(ns, {}).items():
        a = np.array(sorted(rows))
        gap[st] = (a[:, 0], a[:, 1], a[:, 2], float(np.median(a[:, 3])))
    return ShaftRecord(
        t=t, stations=stations, keyphasor=kp, angle=ang, speed_rpm=rpm,
        clearance=float(param('bearing.clearance', SCHEMA['bearing.clearance'].default)),
        gap=gap,
        probe_angles_deg=(float(param('probes.x_angle_deg', DEFAULT_PROBE_ANGLES_DEG[0])),
                          float(param('probes.y_angle_deg', DEFAULT_PROBE_ANGLES_DEG[1]))),
        sensitivity=float(param('probes.sensitivity_v_per_mm', 7.87)) * 1e3,
        source=f'{p}{" " + ns if ns else ""}')
