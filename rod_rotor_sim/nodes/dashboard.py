r"""The live dashboard: ``rotor_dashboard`` (executable ``dashboard``), a Bokeh server page with
the standard condition-monitoring displays updated from the rig's topics while it runs.

``dashboard [--port P] [--address A [--token T]] [--read-only] [--mcap FILE [--rate R]]
[--ros-args ...]`` (also ``rod-rotor-sim dashboard ...``).  The page (``http://127.0.0.1:P/``)
shows, for the station chosen on it: the orbit with the keyphasor mark and the clearance circle,
the X/Y timebase, the half and the full spectrum, a waterfall, Bode and polar of the 1X vector
(binned by speed), the trends (direct, 1X, 0.5X), the shaft centerline, the Poincare points,
the analyzer's motion class, the monitor's alarm states and the scenario's ground-truth label;
and controls that set ``speed_rpm`` and ``contact.kb`` through the simulator's parameter
service (a rejected value is shown with the simulator's reason).

The numbers are those of ``plot`` (:mod:`rod_rotor_sim.analysis.displays`: orbit window, probe
signals, spectrum windows, speed bins); this module only moves messages into them and their
results into Bokeh's streaming ``ColumnDataSource``\\ s.  Input: the ``waveform`` blocks (all
channels at 256 samples/rev: cheaper than the 1 kHz per-station topics), ``analysis/<station>/
trend``, ``/diagnostics`` (motion class), ``analysis/alarms``, the label
topic and ``/parameter_events`` (the simulator's clearance, speed and kb).  ``--mcap FILE``
plays a recording into the same page instead (no ROS; controls off), at ``--rate`` times its
recorded pace.

``GET /ready`` answers ``ok`` without building a page (a readiness probe); ``GET /ack?page=ID&
seq=N`` is the page's acknowledgement of a drawn refresh (flow control).

Security: the server binds 127.0.0.1 unless ``--address`` names another address; then it warns,
and the controls are off unless ``--token T`` was given at start and the page is opened as
``http://HOST:P/?token=T``.  ``--read-only`` turns the controls off everywhere.  BokehJS is served
by this server itself (no CDN).
"""
from __future__ import annotations

import rod_rotor_sim._threads  # noqa: F401,I100  one native thread, before numpy is imported

import argparse
import collections
import html
import math
import os
import secrets
import sys
import threading
import time
import weakref

import numpy as np

from rod_rotor_sim.analysis import displays
from rod_rotor_sim.params.vocabulary import (BEARING_STATIONS, DISPLACEMENT_STATIONS, DOF_NAMES,
                                             LABEL_STATUS, LABEL_TOPIC, STATIONS)

NODE_NAME = 'rotor_dashboard'
NAMESPACE = '/rotor'
SIMULATOR = 'rotor_simulator'
DEFAULT_PORT = 5006
DRAW_EVERY = 2                  # orbit and timebase: every 2nd waveform sample drawn
ACK_WAIT_S = 2.0                # wait for the browser's acknowledgement of a refresh, doubled
ACK_WAIT_MAX_S = 32.0           # for each one still unacknowledged, up to this
READY_WAIT_S = 30.0             # longest wait for the page's first drawing (document_ready)
UPDATE_MS = 200                 # page refresh period: orbit and timebase at every refresh
SLOW_S = 1.0                    # the slower displays' period [s wall], one group per refresh
SLOW_GROUPS = ('spectra', 'bode', 'trend', 'poincare')
WAVE_REVS = 24                  # revolutions of waveform kept (spectrum: 8, orbit: 2)
SPECTRUM_REVS = 8
WATERFALL_LINES = 24
TREND_POINTS = 6000
POINCARE_POINTS = 400
POINCARE_BATCH = 16             # waveform blocks whose Poincare points are computed together
UM = 1e6
LOOPBACK = ('127.0.0.1', 'localhost', '::1')
LEVEL_COLOUR = {'ok': '#2e7d32', 'alert': '#f9a825', 'danger': '#c62828', 'not_ok': '#757575'}
_LEVEL_NUM = {0: 'ok', 1: 'alert', 2: 'danger', 3: 'not_ok'}
PAGES: weakref.WeakValueDictionary = weakref.WeakValueDictionary()   # page id -> open Page


def _stamp(h) -> float:
    return h.stamp.sec + 1e-9 * h.stamp.nanosec


def _level(value) -> str:
    if isinstance(value, (bytes, bytearray)):
        value = int.from_bytes(value, 'little')
    return _LEVEL_NUM.get(int(value), 'ok')


def _param_value(pv):
    return {1: pv.bool_value, 2: pv.integer_value, 3: pv.double_value,
            4: pv.string_value}.get(pv.type)


class Store:
    """What the page shows, fed from ROS callbacks or an MCAP player (any thread); the page's
    periodic callback reads it.  Times are simulation seconds; ``recv`` wall-clock seconds of
    reception (sample-to-screen latency).
    """

    def __init__(self, mark_deg: float = 0.0):
        self.lock = threading.Lock()
        self.mark_deg = mark_deg
        self.blocks: collections.deque = collections.deque()
        self.wave_version = 0
        self.trend = {s: collections.deque(maxlen=TREND_POINTS) for s in STATIONS}
        self.trend_names: dict[str, dict] = {}
        self.trend_count = {s: 0 for s in STATIONS}
        self.poincare = {s: collections.deque(maxlen=POINCARE_POINTS) for s in STATIONS}
        self.tail = None                # the previous waveform block's end (key crossings)
        self._poinc_pending: list = []  # blocks whose Poincare points are not computed yet
        self.motion: dict[str, str] = {}
        self.alarms: dict[tuple[str, str], tuple[str, str]] = {}
        self.alarms_raw: dict[str, bytes] = {}
        self.label: dict = {}
        self.params = {'bearing.clearance': 1.95e-4}
        self.control: collections.deque = collections.deque(maxlen=8)
        self.pull = None                # the feed's: take what has arrived (a page's refresh)

    # ------------------------------------------------------------------ input
    def on_waveform(self, msg, recv: float | None = None) -> None:
        n = msg.width * msg.height
        nf = msg.point_step // 8
        if n < 2 or nf < 1:
            return
        data = np.frombuffer(bytes(msg.data), dtype='>f8' if msg.is_bigendian else '<f8')
        data = data[:n * nf].reshape(n, nf)
        cols = {f.name: data[:, f.offset // 8] for f in msg.fields}
        try:
            q = np.column_stack([cols[name] for name in DOF_NAMES])
            block = (cols['t'].copy(), cols['angle'].copy(), cols['speed_rpm'].copy(), q,
                     time.time() if recv is None else recv)
        except KeyError:
            return
        with self.lock:
            if self.blocks and block[0][0] <= self.blocks[-1][0][-1]:
                if block[0][0] < self.blocks[0][0][0]:
                    self.blocks.clear()             # time went back: a new session
                    self.tail = None
                    self._poinc_pending = []
                else:
                    return                          # late or duplicated
            self.blocks.append(block)
            # the Poincare points of several blocks at once (one key-time spline per batch:
            # per block it was a quarter of the dashboard's CPU)
            self._poinc_pending.append(block)
            if len(self._poinc_pending) >= POINCARE_BATCH:
                self._flush_poincare()
            while len(self.blocks) > WAVE_REVS + 1:
                self.blocks.popleft()
            self.wave_version += 1

    def on_trend(self, station: str, msg) -> None:
        """A trend message, or its serialised bytes (decoded only when a page shows that
        station: 4 x 36 messages/s at 2142 rpm would cost more to decode than the page).
        """
        with self.lock:
            self.trend[station].append(msg)
            self.trend_count[station] += 1

    def poincare_points(self, station: str) -> list:
        """The Poincare points kept of ``station`` ((x, y) [m], oldest first)."""
        with self.lock:
            self._flush_poincare()
            return list(self.poincare[station])

    def _flush_poincare(self) -> None:
        """The points of the blocks received since the last call (the store's lock held)."""
        if self._poinc_pending:
            pending, self._poinc_pending = self._poinc_pending, []
            self._poincare_points(np.concatenate([b[0] for b in pending]),
                                  np.concatenate([b[1] for b in pending]),
                                  np.vstack([b[3] for b in pending]))

    def _poincare_points(self, t, angle, q) -> None:
        """Positions of every station at the block's key pulses (the crossing from the previous
        block included): the Poincare points, as the analyzer samples them.
        """
        if self.tail is not None:
            ta, aa = np.concatenate((self.tail[0], t)), np.concatenate((self.tail[1], angle))
            qa = np.vstack((self.tail[2], q))
        else:
            ta, aa, qa = t, angle, q
        keys = displays.keyphasor_from_angle(ta, aa, self.mark_deg)
        keys = keys[keys > (self.tail[0][-1] if self.tail is not None else -np.inf)]
        self.tail = (t[-2:], angle[-2:], q[-2:])
        for s, (ix, iy) in DISPLACEMENT_STATIONS.items():
            for x, y in zip(np.interp(keys, ta, qa[:, ix]), np.interp(keys, ta, qa[:, iy])):
                self.poincare[s].append((float(x), float(y)))

    def on_diagnostics(self, msg) -> None:
        if isinstance(msg, bytes):          # serialised: only the analyzer's motion statuses
            if b' motion' not in msg:
                return
            from diagnostic_msgs.msg import DiagnosticArray
            from rclpy.serialization import deserialize_message
            msg = deserialize_message(msg, DiagnosticArray)
        for st in msg.status:
            if st.name.endswith(' motion') and ': ' in st.name:
                station = st.name.rsplit(': ', 1)[1][:-len(' motion')]
                with self.lock:
                    self.motion[station] = st.message

    def on_alarms(self, msg) -> None:
        """The monitor's states of one station: a message, or its serialised bytes (only the
        latest per station is decoded, when a page reads them).
        """
        if isinstance(msg, bytes):
            for s in STATIONS:
                if s.encode() in msg:
                    with self.lock:
                        self.alarms_raw[s] = msg
                    return
            return
        self._alarm_states(msg)

    def alarm_states(self) -> dict:
        """(station, channel) -> (level, message), decoding what arrived since the last call."""
        with self.lock:
            raw, self.alarms_raw = self.alarms_raw, {}
        if raw:
            from diagnostic_msgs.msg import DiagnosticArray
            from rclpy.serialization import deserialize_message
            for data in raw.values():
                self._alarm_states(deserialize_message(data, DiagnosticArray))
        with self.lock:
            return dict(self.alarms)

    def _alarm_states(self, msg) -> None:
        with self.lock:
            for st in msg.status:
                kv = {k.key: k.value for k in st.values}
                if 'station' in kv and 'channel' in kv:
                    self.alarms[(kv['station'], kv['channel'])] = (_level(st.level), st.message)

    def on_label(self, msg) -> None:
        for st in msg.status:
            if st.name == LABEL_STATUS:
                with self.lock:
                    self.label = {k.key: k.value for k in st.values}

    def on_parameter_event(self, msg) -> None:
        if not msg.node.endswith('/' + SIMULATOR):
            return
        with self.lock:
            for p in list(msg.new_parameters) + list(msg.changed_parameters):
                v = _param_value(p.value)
                if v is not None:
                    self.params[p.name] = v

    def say(self, text: str, ok: bool) -> None:
        with self.lock:
            self.control.append((time.time(), text, ok))

    # ------------------------------------------------------------------ output
    def wave(self):
        """(version, t, angle, rpm, q, newest reception) of the waveform kept, or None."""
        with self.lock:
            if len(self.blocks) < 2:
                return None
            blocks = list(self.blocks)
            version = self.wave_version
        t = np.concatenate([b[0] for b in blocks])
        return (version, t, np.concatenate([b[1] for b in blocks]),
                np.concatenate([b[2] for b in blocks]), np.vstack([b[3] for b in blocks]),
                blocks[-1][4])

    def trend_since(self, station: str, count: int):
        """(new count, rows (t, names, position, velocity) after the count-th, name index) of a
        station's trend.
        """
        with self.lock:
            total = self.trend_count[station]
            msgs = list(self.trend[station])
        new = min(total - count, len(msgs))
        rows = []
        for m in (msgs[len(msgs) - new:] if new > 0 else []):
            if isinstance(m, bytes):
                from rclpy.serialization import deserialize_message
                from sensor_msgs.msg import JointState
                m = deserialize_message(m, JointState)
            names = tuple(m.name)
            if names not in self.trend_names:
                self.trend_names[names] = {n: i for i, n in enumerate(names)}
            rows.append((_stamp(m.header), names, list(m.position), list(m.velocity)))
        return total, rows, dict(self.trend_names)


# ----------------------------------------------------------------------------------------------
# the page

def _fig(title, **kw):
    from bokeh.plotting import figure
    kw.setdefault('width', 420)
    kw.setdefault('height', 300)
    f = figure(title=title, tools='pan,wheel_zoom,box_zoom,reset,save', **kw)
    f.toolbar.logo = None
    return f


class Page:
    """One browser session's document: figures, sources and the periodic update."""

    def __init__(self, doc, store: Store, controller=None, controls: bool = False,
                 why_off: str = ''):
        from bokeh.layouts import column, row
        from bokeh.models import ColumnDataSource, Div, NumericInput, Select

        self.doc, self.store, self.controller = doc, store, controller
        self.station = 'bearing_a'
        self.angles = displays.DEFAULT_PROBE_ANGLES_DEG
        self.trend_count = 0
        self.last_wave = -1
        self.last_spectrum_t = -math.inf
        self.shown_control = 0.0
        self.bode_rows: list = []
        self.bode_last = -math.inf
        self.last_point = None
        self.quiet = False
        self.shown_params: set = set()
        self.skipped = 0

        def src(name, **cols):
            return ColumnDataSource({k: [] for k in cols}, name=name)

        self.s_orbit = src('orbit_src', x=0, y=0)
        self.s_orbit1 = src('orbit1_src', x=0, y=0)
        self.s_key = src('key_src', x=0, y=0)
        self.s_circle = src('clearance_src', x=0, y=0)
        self.s_tb = src('timebase_src', t=0, x=0, y=0)
        self.s_tbk = src('timebase_key_src', t=0, v=0)
        self.s_spec = src('spectrum_src', f=0, a=0)
        self.s_full = src('full_spectrum_src', f=0, a=0)
        self.s_fall = src('waterfall_src', xs=0, ys=0, t=0)
        self.s_bode = src('bode_src', rpm=0, amp=0, lag=0)
        self.s_polar = src('polar_src', x=0, y=0, rpm=0)
        self.s_polar_now = src('polar_now_src', x=0, y=0)           # the latest vector
        self.s_trend = src('trend_src', t=0, direct=0, x1=0, x05=0)
        self.s_center = src('centerline_src', x=0, y=0, t=0)
        self.s_center_circle = src('centerline_circle_src', x=0, y=0)
        self.s_poinc = src('poincare_src', x=0, y=0)
        self.s_meta = src('meta_src', recv=0, sent=0, t=0, seq=0)

        # orbit: model coordinates, y down (as `plot`), clearance circle, keyphasor dot
        f_orbit = _fig('orbit (last 2 rev), um; keyphasor: dot', match_aspect=True)
        f_orbit.y_range.flipped = True
        f_orbit.line('x', 'y', source=self.s_circle, color='#bbbbbb', line_dash='dashed',
                     legend_label='clearance')
        f_orbit.line('x', 'y', source=self.s_orbit, color='#1565c0', legend_label='direct')
        f_orbit.line('x', 'y', source=self.s_orbit1, color='#ef6c00', legend_label='1X')
        f_orbit.scatter('x', 'y', source=self.s_key, size=9, color='black')
        f_orbit.xaxis.axis_label, f_orbit.yaxis.axis_label = 'x [um]', 'y [um] (down)'
        f_orbit.legend.location = 'top_right'
        f_orbit.legend.label_text_font_size = '8pt'

        f_tb = _fig('timebase (X, Y probes), um')
        f_tb.line('t', 'x', source=self.s_tb, color='#1565c0', legend_label='X')
        f_tb.line('t', 'y', source=self.s_tb, color='#ad1457', legend_label='Y')
        f_tb.scatter('t', 'v', source=self.s_tbk, size=8, color='black', marker='triangle')
        f_tb.xaxis.axis_label = 'time before now [s]'
        f_tb.legend.label_text_font_size = '8pt'

        f_spec = _fig(f'spectrum (X probe, {SPECTRUM_REVS} rev), um 0-pk')
        f_spec.line('f', 'a', source=self.s_spec, color='#1565c0')
        f_spec.xaxis.axis_label = 'frequency [Hz]'
        f_full = _fig('full spectrum (orbit), um; <0: reverse whirl')
        f_full.vbar(x='f', top='a', width=0.6, source=self.s_full, color='#6a1b9a')
        f_full.xaxis.axis_label = 'frequency [Hz]'
        f_fall = _fig('waterfall (X probe): spectra against time')
        f_fall.multi_line('xs', 'ys', source=self.s_fall, color='#1565c0', line_width=1)
        f_fall.xaxis.axis_label, f_fall.yaxis.axis_label = 'frequency [Hz]', 'sim time [s]'

        f_bode = _fig('Bode: 1X (X probe), um 0-pk / lag deg', height=300)
        amp_r = f_bode.scatter('rpm', 'amp', source=self.s_bode, color='#1565c0',
                               legend_label='amp')
        from bokeh.models import DataRange1d, LinearAxis, Range1d
        f_bode.y_range = DataRange1d(renderers=[amp_r])      # the lags have their own axis
        f_bode.extra_y_ranges = {'lag': Range1d(360, 0)}
        f_bode.add_layout(LinearAxis(y_range_name='lag', axis_label='lag [deg]'), 'right')
        f_bode.scatter('rpm', 'lag', source=self.s_bode, y_range_name='lag', color='#ef6c00',
                       marker='square', legend_label='lag')
        f_bode.xaxis.axis_label = 'speed [rpm]'
        f_bode.legend.label_text_font_size = '8pt'
        f_polar = _fig('polar: 1X vector (X probe), um', match_aspect=True)
        f_polar.segment(0, 0, 'x', 'y', source=self.s_polar_now, color='#ef6c00', line_width=2)
        f_polar.scatter('x', 'y', source=self.s_polar, color='#1565c0')
        f_polar.line('x', 'y', source=self.s_polar, color='#1565c0')
        f_polar.scatter([0], [0], marker='cross', size=10, color='black')

        f_trend = _fig('trends (X probe), um (direct pk-pk, 1X/0.5X 0-pk)')
        f_trend.line('t', 'direct', source=self.s_trend, color='black', legend_label='direct')
        f_trend.line('t', 'x1', source=self.s_trend, color='#1565c0', legend_label='1X')
        f_trend.line('t', 'x05', source=self.s_trend, color='#c62828', legend_label='0.5X')
        f_trend.xaxis.axis_label = 'sim time [s]'
        f_trend.legend.label_text_font_size = '8pt'
        f_trend.legend.location = 'top_left'

        f_center = _fig('shaft centerline (bearings: from the gap), um', match_aspect=True)
        f_center.y_range.flipped = True
        f_center.line('x', 'y', source=self.s_center_circle, color='#bbbbbb', line_dash='dashed')
        f_center.scatter('x', 'y', source=self.s_center, size=4, color='#2e7d32')
        f_poinc = _fig('Poincare points (once per rev), um', match_aspect=True)
        f_poinc.y_range.flipped = True
        f_poinc.scatter('x', 'y', source=self.s_poinc, size=4, color='#d84315')

        self.d_motion = Div(text='motion class: waiting for the analyzer', name='motion_div',
                            width=420)
        self.d_alarms = Div(text='alarms: waiting for the monitor', name='alarms_div',
                            width=420)
        self.d_label = Div(text='ground truth: no scenario label', name='label_div', width=860)
        self.d_status = Div(text='', name='status_div', width=860)
        self.d_control = Div(text=why_off or '', name='control_div', width=420)

        sel = Select(title='station', value=self.station, options=list(STATIONS),
                     name='station_select', width=160)
        sel.on_change('value', lambda attr, old, new: self._select(new))
        p = store.params
        self.speed = NumericInput(title='speed_rpm [rpm] (Enter sets it)', mode='float',
                                  value=float(p.get('speed_rpm', 0.0) or 0.0),
                                  name='speed_input', width=200, disabled=not controls)
        self.kb = NumericInput(title='contact.kb [N/m] (Enter sets it)', mode='float',
                               value=float(p.get('contact.kb', 0.0) or 0.0), name='kb_input',
                               width=200, disabled=not controls)
        if controls and controller is not None:
            self.speed.on_change('value', lambda a, o, n: self._set('speed_rpm', n))
            self.kb.on_change('value', lambda a, o, n: self._set('contact.kb', n))

        grid = [row(f_orbit, f_tb, f_spec, f_full), row(f_fall, f_bode, f_polar, f_trend),
                row(f_center, f_poinc, column(self.d_motion, self.d_alarms),
                    column(sel, row(self.speed, self.kb), self.d_control))]
        doc.add_root(column(row(self.d_label), row(self.d_status), *grid, name='dashboard'))
        doc.title = 'rod_rotor_sim dashboard'
        doc.add_root(self.s_meta)           # no glyph draws it: a root of its own
        # flow control: the browser acknowledges every drawn refresh (seq 0: the document
        # itself drawn, document_ready); the server sends nothing before that, and a new
        # refresh only once the last one is acknowledged, so a slow browser or a loaded machine
        # sees fewer refreshes, never a backlog of old ones (measured: refreshes sent while
        # Chromium was still drawing the new page queued up and arrived 8-40 s old)
        self.sent = 0
        self.sent_at = 0.0
        self.acked = -1
        self.created = time.monotonic()
        self._meta = None               # (newest reception, its simulation time) to announce
        # the slower displays (spectra and waterfall, Bode and polar, trends and centerline,
        # Poincare points) are sent once a second each, one group per refresh at most: a
        # refresh that redrew all twelve figures took the browser 2-4x as long as the orbit's
        # and timebase's, and its latency is the orbit's
        self.slow_at = {g: -math.inf for g in SLOW_GROUPS}
        self._slow: set = set(SLOW_GROUPS)
        # the acknowledgement is a plain GET /ack (AckHandler), not a model change: a change
        # made in the browser comes back as a document patch that Bokeh validates, applies and
        # dispatches (~1/3 of the server's work per refresh)
        self.page_id = secrets.token_hex(8)
        PAGES[self.page_id] = self
        page_id = self.page_id

        def forget(session_context):
            PAGES.pop(page_id, None)
        doc.on_session_destroyed(forget)
        self._latency_js(doc)
        self._circles()
        doc.add_periodic_callback(self.update, UPDATE_MS)

    def _latency_js(self, doc) -> None:
        """Browser side: at every orbit refresh, the time from the newest sample's reception to
        the next animation frame is appended to ``window.rrs_latency_ms`` [ms] (the benchmark
        reads it through the DevTools protocol), and its parts to ``window.rrs_latency_parts``:
        [reception to the server's send (waiting for the refresh, computing it), send to the
        change applied in the browser (transfer, parsing), applied to the next frame].
        """
        from bokeh.models import CustomJS
        args = {'src': self.s_meta, 'page': self.page_id}
        doc.js_on_event('document_ready', CustomJS(args={'page': self.page_id}, code="""
            fetch(`ack?page=${page}&seq=0`, {cache: 'no-store'}).catch(() => {});"""))
        self.s_meta.js_on_change('streaming', CustomJS(args=args, code="""
            const n = src.data.recv.length - 1;
            const recv = src.data.recv[n], sent = src.data.sent[n], seq = src.data.seq[n];
            const applied = Date.now();
            requestAnimationFrame(() => {
                const drawn = Date.now();
                window.rrs_latency_ms = window.rrs_latency_ms || [];
                window.rrs_latency_ms.push(drawn - recv);
                window.rrs_latency_parts = window.rrs_latency_parts || [];
                window.rrs_latency_parts.push([sent - recv, applied - sent, drawn - applied]);
                window.rrs_frames = (window.rrs_frames || 0) + 1;
                fetch(`ack?page=${page}&seq=${seq}`, {cache: 'no-store'}).catch(() => {});
            });"""))

    def _on_ack(self, text) -> None:
        try:
            self.acked = max(self.acked, min(int(text), self.sent))
        except (TypeError, ValueError):
            pass

    # ------------------------------------------------------------------ controls
    def _set(self, name: str, value) -> None:
        if value is None or self.quiet:
            return
        self.controller.set(name, value)

    def _show_current(self, params) -> None:
        """Put the simulator's current values into the inputs the user has not typed in yet
        (known only once the simulator answered); not a set.
        """
        self.quiet = True
        try:
            for widget, name in ((self.speed, 'speed_rpm'), (self.kb, 'contact.kb')):
                v = params.get(name)
                if v is not None and name not in self.shown_params and not widget.value:
                    widget.value = float(v)
                    self.shown_params.add(name)
        finally:
            self.quiet = False

    def _select(self, station: str) -> None:
        self.station = station
        self.trend_count = 0
        self.last_wave = -1
        self.last_spectrum_t = -math.inf
        self.bode_rows = []
        self.bode_last = -math.inf
        self.last_point = None
        self.slow_at = {g: -math.inf for g in SLOW_GROUPS}     # the next refresh: all of them
        for s in (self.s_trend, self.s_center, self.s_fall, self.s_bode, self.s_polar,
                  self.s_polar_now, self.s_poinc):
            s.data = {k: [] for k in s.data}
        self._circles()

    def _circles(self) -> None:
        c = float(self.store.params.get('bearing.clearance') or 0.0) * UM
        th = np.linspace(0, 2 * np.pi, 121)
        circle = {'x': (c * np.cos(th)).tolist(), 'y': (c * np.sin(th)).tolist()}
        self.s_circle.data = circle if self.station in BEARING_STATIONS else {'x': [], 'y': []}
        self.s_center_circle.data = circle

    # ------------------------------------------------------------------ update
    def update(self) -> None:
        """The periodic refresh: nothing until the browser has drawn the page, then one
        refresh at a time (see the flow control in ``__init__``).  The page's first drawing is
        waited for ``READY_WAIT_S`` at most and an acknowledgement ``ACK_WAIT_S``, so that a
        lost one cannot freeze the page; that wait doubles for every refresh still
        unacknowledged (up to ``ACK_WAIT_MAX_S``): a browser slower than ``ACK_WAIT_S`` per
        refresh -- Chromium starved on a loaded machine -- got one more every 2 s and fell
        behind by tens of seconds (measured: refreshes applied 43 s after they were sent).
        """
        now = time.monotonic()
        unacked = self.sent - self.acked
        if (self.acked < 0 and now - self.created < READY_WAIT_S) or (
                self.acked >= 0 and unacked > 0 and now - self.sent_at
                < min(ACK_WAIT_S * 2.0 ** (unacked - 1), ACK_WAIT_MAX_S)):
            self.skipped += 1
            return
        if self.store.pull is not None:
            self.store.pull()           # the newest waveform blocks, not the last poll's
        due = [g for g in SLOW_GROUPS if now - self.slow_at[g] >= SLOW_S]
        if all(math.isinf(v) for v in self.slow_at.values()):
            self._slow = set(SLOW_GROUPS)           # the first refresh: everything
        else:
            self._slow = {min(due, key=self.slow_at.get)} if due else set()
        errors = []
        for part in (self._update_text, self._update_wave, self._update_trend):
            try:
                part()
            except Exception as exc:    # one display's error must not stop the others
                errors.append(f'{part.__name__}: {exc!r}')
        if errors:
            self.d_status.text = '<b>display error:</b> ' + html.escape('; '.join(errors))
        if self._meta is not None:
            # last: the browser's latency and acknowledgement hook fires once every other
            # change of this refresh is applied
            (recv, t_last), self._meta = self._meta, None
            self.sent += 1
            self.sent_at = time.monotonic()
            self.s_meta.stream({'recv': [recv * 1e3], 'sent': [time.time() * 1e3],
                                't': [t_last], 'seq': [self.sent]}, rollover=1)

    def _sending(self, group: str) -> bool:
        """True if this refresh sends the slow display ``group`` (and notes it as sent)."""
        if group not in self._slow:
            return False
        self.slow_at[group] = time.monotonic()
        return True

    def _update_wave(self) -> None:
        w = self.store.wave()
        if w is None or w[0] == self.last_wave:
            return
        self.last_wave, t, angle, rpm, q, recv = w
        keys = displays.keyphasor_from_angle(t, angle, self.store.mark_deg)
        if len(keys) < 3:
            return
        ix, iy = DISPLACEMENT_STATIONS[self.station]
        x, y = q[:, ix], q[:, iy]
        ow = displays.orbit_window(t, x, y, keys, revs=2)
        # every DRAW_EVERY-th sample drawn (128 per revolution: smooth on screen, half the
        # bytes to the browser at every refresh)
        dec = slice(None, None, DRAW_EVERY)
        self.s_orbit.data = {'x': ow.x[dec] * UM, 'y': ow.y[dec] * UM}
        self.s_orbit1.data = {'x': ow.x1[dec] * UM, 'y': ow.y1[dec] * UM}
        self.s_key.data = {'x': ow.kx * UM, 'y': ow.ky * UM}
        px = displays.probe_signal(ow.x, ow.y, self.angles[0]) * UM
        py = displays.probe_signal(ow.x, ow.y, self.angles[1]) * UM
        self.s_tb.data = {'t': (ow.t - ow.t[-1])[dec], 'x': px[dec], 'y': py[dec]}
        kv = np.interp(ow.keys, ow.t, px)
        self.s_tbk.data = {'t': ow.keys - ow.t[-1], 'v': kv}
        self._meta = (recv, float(t[-1]))
        # spectra every SPECTRUM_REVS revolutions of simulation time (a new window)
        period = 60.0 / max(float(rpm[-1]), 1e-6)
        if t[-1] - self.last_spectrum_t >= SPECTRUM_REVS * period and \
                len(keys) > SPECTRUM_REVS and self._sending('spectra'):
            self.last_spectrum_t = float(t[-1])
            k = keys[-(SPECTRUM_REVS + 1):]
            sx = displays.probe_signal(x, y, self.angles[0])
            half = displays.spectrum_windows(t, k, sx, revs=SPECTRUM_REVS)
            full = displays.spectrum_windows(t, k, x, y, revs=SPECTRUM_REVS, full=True)
            if half:
                sw = half[-1]
                keep = sw.freq_hz <= 8.5 * sw.rpm / 60.0
                self.s_spec.data = {'f': sw.freq_hz[keep], 'a': sw.amp[keep] * UM}
                # waterfall: the line drawn at its time, amplitude scaled to ~1 s per 100 um
                ys = sw.t + sw.amp[keep] * UM / 100.0
                self.s_fall.stream({'xs': [sw.freq_hz[keep].tolist()], 'ys': [ys.tolist()],
                                    't': [sw.t]}, rollover=WATERFALL_LINES)
            if full:
                fw = full[-1]
                lim = 8.5 * fw.rpm / 60.0
                keep = (np.abs(fw.freq_hz) <= lim) & (fw.amp * UM >= 0.01)
                self.s_full.data = {'f': fw.freq_hz[keep], 'a': fw.amp[keep] * UM}
        self._update_bode(t, x, y, keys)
        pts = self.store.poincare_points(self.station) if 'poincare' in self._slow else []
        if pts and pts[-1] != self.last_point and self._sending('poincare'):
            # stream only the points after the last one shown (all of them the first time)
            new = pts
            if self.last_point is not None and self.last_point in pts:
                new = pts[len(pts) - pts[::-1].index(self.last_point):]
            self.last_point = pts[-1]
            a = np.array(new) * UM
            self.s_poinc.stream({'x': a[:, 0], 'y': a[:, 1]}, rollover=POINCARE_POINTS)

    def _update_bode(self, t, x, y, keys) -> None:
        """Bode / polar: the X probe's 1X vector of every new revolution
        (:func:`displays.revolution_vectors`, two-revolution windows as ``plot``), averaged in
        10 rpm bins (:func:`displays.bin_by_speed`).
        """
        new = keys[keys > self.bode_last] if self.bode_rows else keys
        if len(new) < 1:
            return
        i0 = max(int(np.searchsorted(keys, new[0])) - 2, 0)     # the windows ending in new
        k = keys[i0:]
        if len(k) < 3:
            return
        rv = displays.revolution_vectors(t, displays.probe_signal(x, y, self.angles[0]), k)
        for j in range(len(rv)):
            if rv.t1[j] > self.bode_last:
                self.bode_rows.append((rv.rpm[j], rv.x1[j]))
        self.bode_last = float(keys[-1])
        self.bode_rows = self.bode_rows[-TREND_POINTS:]
        # the vectors of every revolution are kept above (the waveform store holds only
        # WAVE_REVS); the bins go to the page at the slow displays' pace
        if not self._sending('bode'):
            return
        b = np.array(self.bode_rows)
        rpm, vec = b[:, 0].real, b[:, 1]
        nan = np.full(len(b), np.nan)
        rv_all = displays.RevolutionVectors(nan, nan, rpm, nan, nan, vec, vec * np.nan,
                                            vec * np.nan)
        bins = displays.bin_by_speed(rv_all, width_rpm=10.0)
        if len(bins.rpm):
            amp, lag = np.abs(bins.vec) * UM, displays.lag_deg(bins.vec)
            self.s_bode.data = {'rpm': bins.rpm, 'amp': amp, 'lag': lag}
            # polar: amplitude as radius, lag clockwise from the top (as the polar plot)
            r = np.radians(lag)
            self.s_polar.data = {'x': amp * np.sin(r), 'y': amp * np.cos(r), 'rpm': bins.rpm}
            self.s_polar_now.data = {'x': [amp[-1] * np.sin(r[-1])],
                                     'y': [amp[-1] * np.cos(r[-1])]}

    def _update_trend(self) -> None:
        if not self._sending('trend'):
            return
        count, rows, index = self.store.trend_since(self.station, self.trend_count)
        if count < self.trend_count:                # the store restarted
            self._select(self.station)
            return
        self.trend_count = count
        if not rows:
            return
        new = {'t': [], 'direct': [], 'x1': [], 'x05': []}
        cen = {'x': [], 'y': [], 't': []}
        for t, names, pos, _vel in rows:
            ix = index[names]

            def get(n, arr=pos):
                i = ix.get(n)
                return float(arr[i]) if i is not None and i < len(arr) else math.nan
            new['t'].append(t)
            new['direct'].append(get('X_direct_pp') * UM)
            new['x1'].append(get('X_1X') * UM)
            new['x05'].append(get('X_0.5X') * UM)
            if 'centerline_x' in ix:
                cen['x'].append(get('centerline_x') * UM)
                cen['y'].append(get('centerline_y') * UM)
                cen['t'].append(t)
        self.s_trend.stream(new, rollover=TREND_POINTS)
        if cen['t']:
            self.s_center.stream(cen, rollover=TREND_POINTS)

    def _update_text(self) -> None:
        st = self.store
        with st.lock:
            motion = dict(st.motion)
            label = dict(st.label)
            control = list(st.control)
            params = dict(st.params)
            blocks = len(st.blocks)
        alarms = st.alarm_states()
        m = motion.get(self.station)
        self.d_motion.text = ('<b>motion class</b> (analyzer): '
                              + ('; '.join(f'{s}: {html.escape(motion[s])}' for s in STATIONS
                                           if s in motion) if motion else 'waiting')
                              + (f'<br><b>{self.station}</b>: {html.escape(m)}' if m else ''))
        if alarms:
            cells = []
            for s in STATIONS:
                row = []
                for ch in ('X', 'Y', 'voted'):
                    lvl, msg = alarms.get((s, ch), ('ok', '-'))
                    row.append(f'<td style="background:{LEVEL_COLOUR[lvl]};color:white;'
                               f'padding:2px 6px" title="{html.escape(msg)}">{ch} '
                               f'{lvl.replace("_", " ")}</td>')
                cells.append(f'<tr><td>{s}</td>{"".join(row)}</tr>')
            self.d_alarms.text = ('<b>alarm states</b> (monitor)<table style="font-size:9pt">'
                                  + ''.join(cells) + '</table>')
        if label:
            phase = html.escape(label.get('phase', '?'))
            self.d_label.text = (f"<b>ground truth</b>: phase {phase}"
                                 f": {html.escape(label.get('label', ''))} "
                                 f"(fault: <b>{html.escape(label.get('fault', ''))}</b>)")
        self._show_current(params)
        rpm = params.get('speed_rpm')
        kb = params.get('contact.kb')
        self.d_status.text = (f'simulator: speed_rpm {rpm if rpm is not None else "?"}, '
                              f'contact.kb {kb if kb is not None else "?"}, '
                              f'bearing.clearance {params.get("bearing.clearance")} m; '
                              f'{blocks} waveform blocks kept; station {self.station}')
        if control and control[-1][0] > self.shown_control:
            self.shown_control, text, ok = control[-1]
            colour = '#2e7d32' if ok else '#c62828'
            self.d_control.text = f'<span style="color:{colour}">{html.escape(text)}</span>'
        if self.s_circle.data.get('x') == [] and self.station in BEARING_STATIONS:
            self._circles()


# ----------------------------------------------------------------------------------------------
# ROS side and MCAP player

class RosFeed:
    """The node: subscriptions into the store, the simulator's parameter client for controls."""

    def __init__(self, store: Store, args):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from rclpy.signals import SignalHandlerOptions

        from rod_rotor_sim.nodes.common import init_ros
        # Python's own SIGINT handling: Ctrl-C stops the web server's loop in the main thread
        init_ros(args, signal_handler_options=SignalHandlerOptions.NO)
        self.rclpy = rclpy
        self.node = rclpy.create_node(NODE_NAME, namespace=NAMESPACE)
        node = self.node
        from rcl_interfaces.msg import ParameterDescriptor
        self.port = node.declare_parameter(
            'port', DEFAULT_PORT, ParameterDescriptor(description='HTTP port of the page',
                                                      read_only=True)).value
        self.store = store
        from diagnostic_msgs.msg import DiagnosticArray
        from rcl_interfaces.msg import ParameterEvent
        from rclpy.qos import qos_profile_parameter_events
        from sensor_msgs.msg import JointState, PointCloud2
        qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
        from rclpy.event_handler import SubscriptionEventCallbacks

        def subscribe(*args, **kw):
            # no QoS-event handlers: each is an entry of the wait set that rclpy's executor
            # rebuilds in Python at every wake-up (~50 a second here)
            return node.create_subscription(*args, **kw, event_callbacks=(
                SubscriptionEventCallbacks(use_default_callbacks=False)))
        # the waveform (36 blocks/s at 2142 rpm), the trends (4 x 36 messages/s), /diagnostics
        # and the alarms are taken in batches (:meth:`pull`) by a 10 Hz timer and by every
        # page refresh just before it draws, not by an executor callback per message: each
        # wake-up of rclpy's executor rebuilds its wait set in Python, and those wake-ups were
        # half of the dashboard's CPU; a block's reception time is the middleware's
        from rod_rotor_sim.nodes.common import PolledGroup
        group = PolledGroup()
        self._pull_lock = threading.Lock()
        self.wave_sub = subscribe(PointCloud2, 'waveform', store.on_waveform, qos,
                                  callback_group=group)
        self.trend_subs = {s: subscribe(
            JointState, f'analysis/{s}/trend', lambda m, s=s: store.on_trend(s, m), qos,
            raw=True, callback_group=group) for s in STATIONS}
        # (the Poincare points are the waveform's positions at the key pulses: no subscription)
        self.raw_subs = [(subscribe(DiagnosticArray, topic, on, 50, raw=True,
                                    callback_group=group), on)
                         for topic, on in (('/diagnostics', store.on_diagnostics),
                                           ('analysis/alarms', store.on_alarms))]
        from rclpy.clock import Clock, ClockType
        node.create_timer(0.1, self.pull, clock=Clock(clock_type=ClockType.STEADY_TIME))
        store.pull = self.pull
        subscribe(DiagnosticArray, LABEL_TOPIC, store.on_label, 10)
        subscribe(ParameterEvent, '/parameter_events', store.on_parameter_event,
                  qos_profile_parameter_events)
        from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
        from rclpy.parameter_client import AsyncParameterClient
        # the parameter client's answers in a group of their own, on a second executor thread:
        # a backlog of data messages (a loaded machine) does not delay what the page shows
        self.params = AsyncParameterClient(node, SIMULATOR,
                                           callback_group=MutuallyExclusiveCallbackGroup())
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()
        self._initial()

    def pull(self) -> None:
        """Hand everything that arrived to the store (the 10 Hz timer's thread or a page's):
        waveform blocks with their reception times, trends and statuses as serialised bytes.
        """
        from rclpy.exceptions import InvalidHandle
        from sensor_msgs.msg import JointState, PointCloud2

        from rod_rotor_sim.nodes.common import take_all
        store = self.store
        with self._pull_lock:
            try:
                with self.wave_sub.handle:
                    while (got := self.wave_sub.handle.take_message(PointCloud2, False)):
                        msg, info = got
                        ns = info.get('received_timestamp') if isinstance(info, dict) else None
                        store.on_waveform(msg, recv=ns * 1e-9 if ns else None)
            except InvalidHandle:           # shutting down
                return
            for s, sub in self.trend_subs.items():
                for raw in take_all(sub, JointState, raw=True):
                    store.on_trend(s, raw)
            for sub, on in self.raw_subs:
                for raw in take_all(sub, sub.msg_type, raw=True):
                    on(raw)

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:               # shutdown while spinning
            pass

    def _initial(self) -> None:
        """Ask the simulator for its current values once it answers (in the background)."""
        names = ['speed_rpm', 'contact.kb', 'bearing.clearance']

        def ask():
            if not self.params.wait_for_services(timeout_sec=30.0):
                return
            fut = self.params.get_parameters(names)

            def done(f):
                try:
                    values = f.result().values
                except Exception:
                    return
                with self.store.lock:
                    for n, v in zip(names, values):
                        val = _param_value(v)
                        if val is not None:
                            self.store.params[n] = val
            fut.add_done_callback(done)
        threading.Thread(target=ask, daemon=True).start()

    def set(self, name: str, value) -> None:
        """Set one simulator parameter; the result (or the rejection's reason) goes to the
        store's control messages.
        """
        from rclpy.parameter import Parameter
        try:
            value = float(value)
        except (TypeError, ValueError):
            self.store.say(f'{name}: {value!r} is not a number', False)
            return
        if not self.params.services_are_ready():
            self.store.say(f'{name}: the simulator {NAMESPACE}/{SIMULATOR} does not answer',
                           False)
            return
        fut = self.params.set_parameters([Parameter(name, Parameter.Type.DOUBLE, value)])

        def done(f):
            try:
                res = f.result().results[0]
            except Exception as exc:
                self.store.say(f'{name} = {value:g}: no answer ({exc})', False)
                return
            if res.successful:
                self.store.say(f'{name} = {value:g} accepted by the simulator', True)
            else:
                self.store.say(f'{name} = {value:g} rejected: {res.reason}', False)
        fut.add_done_callback(done)

    def close(self) -> None:
        # the spinning thread ends before the node and the context go (a thread still inside
        # rcl's wait at exit aborts the process)
        try:
            self.executor.shutdown(timeout_sec=2.0)
            self.thread.join(timeout=5.0)
            self.node.destroy_node()
        finally:
            self.rclpy.try_shutdown()


class McapFeed:
    """Plays a recording into the store at ``rate`` times its recorded pace (log time)."""

    def __init__(self, store: Store, path, rate: float = 1.0, loop: bool = False):
        from rod_rotor_sim.recording import McapLog
        McapLog(path)                               # a missing or unreadable file fails here
        self.store, self.path, self.rate, self.loop = store, path, float(rate), loop
        self.stop = threading.Event()
        self.done = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _dispatch(self, topic: str, m) -> None:
        s = self.store
        if topic.endswith('/waveform'):
            s.on_waveform(m)
        elif topic.endswith('/trend'):
            s.on_trend(topic.split('/')[-2], m)
        elif topic == '/diagnostics':
            s.on_diagnostics(m)
        elif topic.endswith('/analysis/alarms'):
            s.on_alarms(m)
        elif topic == LABEL_TOPIC:
            s.on_label(m)
        elif topic == '/parameter_events':
            s.on_parameter_event(m)

    def _run(self) -> None:
        from rod_rotor_sim.recording.logs import decoded_messages
        wanted_end = ('/waveform', '/trend', '/analysis/alarms')

        def wanted(topic, _type):
            return topic.endswith(wanted_end) or topic in ('/diagnostics', LABEL_TOPIC,
                                                           '/parameter_events')
        while not self.stop.is_set():
            start_wall = time.monotonic()
            first = None
            for ch, _schema, msg, m in decoded_messages(self.path, wanted):
                if self.stop.is_set():
                    break
                # paced from the first waveform block on (a recording starts with seconds of
                # configuration before the simulation time runs)
                if first is None:
                    if not ch.topic.endswith('/waveform'):
                        self._dispatch(ch.topic, m)
                        continue
                    first = msg.log_time
                due = start_wall + (msg.log_time - first) * 1e-9 / self.rate
                delay = due - time.monotonic()
                if delay > 0:
                    self.stop.wait(delay)
                self._dispatch(ch.topic, m)
            if not self.loop:
                break
        self.done.set()

    def close(self) -> None:
        self.stop.set()


# ----------------------------------------------------------------------------------------------
# the server

def parse_args(argv):
    from rclpy.utilities import remove_ros_args
    p = argparse.ArgumentParser(prog=argv[0] if argv else 'dashboard',
                                description='live condition-monitoring page of the rig')
    p.add_argument('--port', type=int, default=None,
                   help=f'HTTP port (default: the ROS parameter port, {DEFAULT_PORT})')
    p.add_argument('--address', default='127.0.0.1',
                   help='address to bind (default 127.0.0.1: this machine only)')
    p.add_argument('--token', default='',
                   help='with a non-loopback --address: the controls work only on a page '
                        'opened with ?token=TOKEN')
    p.add_argument('--read-only', action='store_true', help='no controls')
    p.add_argument('--mcap', default=None, help='play this recording instead of the live topics')
    p.add_argument('--rate', type=float, default=1.0, help='--mcap playback speed (default 1)')
    p.add_argument('--loop', action='store_true', help='--mcap: start again at the end')
    args = p.parse_args(remove_ros_args(args=argv)[1:])
    if args.port is not None and not 0 < args.port < 65536:
        p.error(f'--port {args.port}: not a TCP port (1..65535)')
    if not (args.rate > 0 and math.isfinite(args.rate)):
        p.error(f'--rate {args.rate}: must be a positive number')
    return args


def serve(store: Store, port: int, address: str, controller, read_only: bool, token: str,
          log=print, ready=None):
    """Run the Bokeh server until interrupted (blocks)."""
    os.environ['BOKEH_RESOURCES'] = 'server'        # BokehJS from this server, never a CDN
    from bokeh.application import Application
    from bokeh.application.handlers.function import FunctionHandler
    from bokeh.server.server import Server
    loopback = address in LOOPBACK

    def make_doc(doc):
        why = ''
        controls = controller is not None and not read_only
        if controller is None:
            why = 'controls off: playing a recording'
        elif read_only:
            why = 'controls off: --read-only'
        elif not loopback:
            given = ''
            ctx = getattr(doc, 'session_context', None)
            if ctx is not None and ctx.request is not None:
                given = (ctx.request.arguments.get('token') or [b''])[0]
                given = given.decode() if isinstance(given, bytes) else str(given)
            if not token or given != token:
                controls = False
                why = ('controls off: served on a network address; open the page with the '
                       '?token= given at start' if token else
                       'controls off: served on a network address without --token')
        Page(doc, store, controller, controls, why)

    from tornado.web import RequestHandler

    class Ready(RequestHandler):
        # a readiness probe that builds no page (every GET / builds a whole session)
        def get(self):
            self.write('ok')

    class Ack(RequestHandler):
        # the browser drew refresh ``seq`` of page ``page`` (Page flow control); runs on the
        # server's loop, as the pages' callbacks do
        def get(self):
            page = PAGES.get(self.get_argument('page', ''))
            if page is not None:
                page._on_ack(self.get_argument('seq', ''))
            self.set_status(204)

    origins = [f'{h}:{port}' for h in ('localhost', '127.0.0.1', address)]
    server = Server({'/': Application(FunctionHandler(make_doc))}, port=port, address=address,
                    allow_websocket_origin=origins, num_procs=1,
                    extra_patterns=[(r'/ready', Ready), (r'/ack', Ack)])
    server.start()
    warn = '' if loopback else '  (WARNING: reachable from the network)'
    log(f'dashboard: http://{address}:{port}/{warn}')
    if ready is not None:
        ready(server)
    try:
        server.io_loop.start()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()


def main(argv=None) -> int:
    """Entry point of ``dashboard`` / ``ros2 run rod_rotor_sim dashboard`` (argv incl. name)."""
    import faulthandler
    import signal
    faulthandler.register(signal.SIGUSR1)       # `kill -USR1 <pid>`: where every thread is
    argv = list(sys.argv if argv is None else argv)
    args = parse_args(argv)
    if args.address not in LOOPBACK:
        print(f'dashboard: WARNING: binding {args.address}: the page is reachable from the '
              'network' + ('; controls need ?token=...' if args.token else
                           '; controls are off (no --token)'), file=sys.stderr)
    store = Store()
    feed = None
    try:
        if args.mcap:
            try:
                feed = McapFeed(store, args.mcap, args.rate, args.loop)
            except Exception as exc:
                print(f'dashboard: error: --mcap {args.mcap}: {exc}', file=sys.stderr)
                return 2
            port = args.port or DEFAULT_PORT
            controller = None
        else:
            from rod_rotor_sim.nodes.common import StartupError
            try:
                feed = RosFeed(store, argv)
            except StartupError as exc:
                print(f'dashboard: error: {exc}', file=sys.stderr)
                return 2
            port = args.port or int(feed.port)
            controller = feed

        def _term(*_a):
            raise KeyboardInterrupt
        signal.signal(signal.SIGTERM, _term)
        try:
            serve(store, port, args.address, controller, args.read_only, args.token)
        except OSError as exc:
            print(f'dashboard: error: cannot serve on {args.address}:{port}: '
                  f'{exc.strerror or exc}', file=sys.stderr)
            return 2
    except KeyboardInterrupt:
        pass
    finally:
        if feed is not None:
            feed.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
