"""The dashboard (rod_rotor_sim.nodes.dashboard): its page logic on known signals, and the page in
a real browser (headless Chromium, DevTools protocol) against a running simulator + analyzer +
monitor: every panel gets data, the orbit changes between frames, a speed set on the page
reaches the simulator, and the controls are off where they must be.
"""
import math
import time
import urllib.request

import numpy as np
import pytest

from benchmarks.bench_dashboard import (DIVS, SOURCES, Chromium, chromium_path, free_port,
                                        js_div_texts, js_model, js_source_rows)
from conftest import console_script, wait_for

STARTUP_S = 240.0           # numba loading + discovery on a loaded 2-core machine

needs_chromium = pytest.mark.skipif(chromium_path() is None,
                                    reason='chromium not installed (.ci/run installs it)')


# ----------------------------------------------------------------------------------------------
# page logic without a browser: a known orbit in, the displays' numbers out

def _waveform(t, theta, rpm, r_x, r_y):
    """A PointCloud2 waveform block as the simulator builds it: every DOF column, the disk and
    journal orbits circles x = r cos(theta), y = r sin(theta) (forward whirl, y down).
    """
    from sensor_msgs.msg import PointCloud2, PointField

    from rod_rotor_sim.params.vocabulary import DOF_NAMES
    cols = {'t': t, 'angle': theta, 'speed_rpm': np.full_like(t, rpm)}
    for name in DOF_NAMES:
        if name.startswith('x'):
            cols[name] = r_x * np.sin(theta)
        elif name.startswith('y'):
            cols[name] = r_y * np.cos(theta)
        else:
            cols[name] = np.zeros_like(t)
    names = list(cols)
    data = np.column_stack([cols[n] for n in names]).astype('<f8')
    fields = [PointField(name=n, offset=8 * i, datatype=PointField.FLOAT64, count=1)
              for i, n in enumerate(names)]
    return PointCloud2(height=1, width=len(t), fields=fields, is_bigendian=False,
                       point_step=8 * len(names), row_step=8 * len(names) * len(t),
                       data=data.tobytes(), is_dense=True)


def test_page_computes_orbit_spectrum_and_bode_of_a_known_orbit():
    from bokeh.document import Document

    from rod_rotor_sim.nodes.dashboard import Page, Store
    rpm, r = 1805.0, 50e-6                      # 30.08 Hz, a 50 um circular orbit
    store = Store()
    f = rpm / 60.0
    for k in range(20):                         # 20 blocks of one revolution, 256 samples
        t = (k + np.arange(256) / 256.0) / f
        store.on_waveform(_waveform(t, 2 * np.pi * f * t + 1e-9, rpm, r, r), recv=time.time())
    page = Page(Document(), store)
    page.update()               # the browser has not drawn the page yet: nothing is sent
    assert page.s_orbit.data['x'] == [] and page.sent == 0
    page._on_ack('0')           # its document_ready
    page.update()
    assert 'display error' not in page.d_status.text
    assert page.sent == 1 and len(page.s_meta.data['seq']) == 1
    ox, oy = np.asarray(page.s_orbit.data['x']), np.asarray(page.s_orbit.data['y'])
    assert np.hypot(ox, oy) == pytest.approx(np.full(ox.size, 50.0), rel=1e-6)     # um
    assert len(page.s_key.data['x']) == 3                                            # 2 rev
    # X probe at 45 deg sees the 50 um circle as a 50 um 0-pk sine at 30 Hz
    f_hz, amp = np.asarray(page.s_spec.data['f']), np.asarray(page.s_spec.data['a'])
    assert f_hz[np.argmax(amp)] == pytest.approx(rpm / 60.0, abs=0.5)
    assert amp.max() == pytest.approx(50.0, rel=0.02)
    # full spectrum: all forward (+30 Hz), no reverse line
    ff, fa = np.asarray(page.s_full.data['f']), np.asarray(page.s_full.data['a'])
    assert ff[np.argmax(fa)] == pytest.approx(rpm / 60.0, abs=0.5)
    assert fa[ff < 0].max(initial=0.0) < 0.01 * fa.max()
    # Bode: one 10 rpm bin at 1805 rpm with the 50 um 1X
    assert page.s_bode.data["rpm"] == pytest.approx([1805.0], rel=1e-6)
    assert page.s_bode.data['amp'] == pytest.approx([50.0], rel=1e-3)
    # a late (older) block is ignored, a block from before the first one restarts the store
    v = store.wave_version
    store.on_waveform(_waveform(t - 1.0 / f, 2 * np.pi * f * (t - 1 / f), rpm, r, r))
    assert store.wave_version == v
    store.on_waveform(_waveform(t - 100.0, 2 * np.pi * f * t, rpm, r, r))
    assert len(store.blocks) == 1


def test_bad_arguments_exit_2_with_one_line(tmp_path):
    import subprocess
    import sys
    exe = [sys.executable, '-m', 'rod_rotor_sim.nodes.dashboard']
    for args, text in ((['--rate', '0'], '--rate 0'), (['--port', '70000'], 'not a TCP port'),
                       (['--mcap', str(tmp_path / 'no.mcap')], 'no.mcap')):
        p = subprocess.run(exe + args, capture_output=True, text=True, timeout=120)
        assert p.returncode == 2, p.stderr
        assert text in p.stderr
        assert 'Traceback' not in p.stderr


# ----------------------------------------------------------------------------------------------
# in a real browser against the running rig

@pytest.fixture(scope='module')
def browser():
    if chromium_path() is None:
        pytest.skip('chromium not installed (.ci/run installs it)')
    b = Chromium()
    yield b
    b.close()


def _served(port, proc, timeout=STARTUP_S):
    def up():
        assert proc.proc.poll() is None, proc.stop()[1]
        try:
            urllib.request.urlopen(f'http://127.0.0.1:{port}/ready', timeout=2).close()
            return True
        except OSError:
            return False
    try:
        wait_for(up, timeout=timeout, interval=0.5, what='the dashboard page')
    except AssertionError as exc:
        raise AssertionError(f'{exc}; dashboard output: {proc.stop()[1][-3000:]}') from None


def _get_param(ctx, node_name, name):
    from rclpy.node import Node
    from rclpy.parameter_client import AsyncParameterClient
    node = Node('dash_test_reader', context=ctx)
    try:
        client = AsyncParameterClient(node, node_name)
        from rclpy.executors import SingleThreadedExecutor
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        assert client.wait_for_services(timeout_sec=30.0)
        fut = client.get_parameters([name])
        ex.spin_until_future_complete(fut, timeout_sec=30.0)
        v = fut.result().values[0]
        return {2: v.integer_value, 3: v.double_value}.get(v.type)
    finally:
        node.destroy_node()


@pytest.mark.ros
@needs_chromium
def test_the_page_shows_every_panel_live_and_sets_the_speed(spawn, rclpy_context, browser,
                                                            tmp_path):
    port = free_port()
    spawn(console_script('analyzer'))
    spawn(console_script('monitor'))
    dash = spawn(console_script('dashboard'), '--port', str(port))
    spawn(console_script('simulator'), '--ros-args', '-p', 'bearing.model:=short')
    _served(port, dash)
    browser.open(f'http://127.0.0.1:{port}/')
    # every panel has data: the sources and the text panels
    rows = browser.wait_for(
        js_source_rows() + ' && (() => { const r = ' + js_source_rows()
        + '; return Object.values(r).every(n => n > 0) ? r : null; })()',
        STARTUP_S, 'every data source of the page filled')
    assert set(rows) == set(SOURCES) and min(rows.values()) > 0, rows
    texts = browser.wait_for(
        '(() => { const t = ' + js_div_texts() + '; return t && t.alarms_div.includes("voted")'
        ' && t.motion_div.includes("bearing_a:") ? t : null; })()', 120.0,
        'motion class and alarm states on the page')
    assert set(texts) == set(DIVS) and all(texts.values())
    # the orbit's data changes between two frames (new revolutions)
    frame = ('[' + js_model('meta_src', 'data.t[0]') + ', '
             + js_model('orbit_src', 'data.x.slice(0, 8)') + ']')
    t1, x1 = browser.evaluate(frame)
    t2, x2 = browser.wait_for(
        f'(() => {{ const f = {frame}; return f[0] > {t1} ? f : null; }})()', 30.0,
        'a later orbit frame')
    assert t2 > t1 and x2 != x1
    shot = browser.screenshot(tmp_path / 'dashboard.png')
    import os
    import shutil
    if os.environ.get('RRS_DASHBOARD_SHOT'):          # docs/dashboard.png is made this way
        shutil.copy(shot, os.environ['RRS_DASHBOARD_SHOT'])
    from PIL import Image
    img = np.asarray(Image.open(shot).convert('RGB'), dtype=int)
    assert img.shape[0] > 700 and img.shape[1] > 1500
    # each of the 10 plots (figures 420 x 300 px in a 4-column grid under two text lines) has
    # drawn data: coloured pixels (every glyph has a saturated colour; text, axes, grid lines
    # and the clearance circle are grey) inside its frame, away from the toolbar
    sat = img.max(axis=2) - img.min(axis=2)
    top = 60
    for i, j in [(i, j) for i in range(3) for j in range(4) if i < 2 or j < 2]:
        y0, x0 = top + i * 300, j * 420
        cell = sat[y0 + 25: y0 + 265, x0 + 40: x0 + 385]
        assert (cell > 60).sum() >= 20, f'plot in row {i}, column {j} looks empty'
    # a speed set on the page reaches the simulator; a bad one is refused with the reason
    browser.evaluate('Bokeh.documents[0].get_model_by_name("speed_input").value = 2500.5; 0')
    try:
        browser.wait_for(js_model('control_div', 'text') + '.includes("accepted")', 120.0,
                         'the simulator accepting the speed')
    except AssertionError as exc:
        control = browser.evaluate(js_model('control_div', 'text'))
        raise AssertionError(f'{exc}; control: {control!r}, input '
                             f'{browser.evaluate(js_model("speed_input", "value"))!r}, '
                             f'dashboard: {dash.stop()[1][-2000:]}') from None
    wait_for(lambda: _get_param(rclpy_context, '/rotor/rotor_simulator', 'speed_rpm') == 2500.5,
             timeout=30.0, what='speed_rpm 2500.5 read back from the simulator')
    browser.evaluate('Bokeh.documents[0].get_model_by_name("speed_input").value = 99999; 0')
    text = browser.wait_for(
        '(() => { const t = ' + js_model('control_div', 'text')
        + '; return t.includes("rejected") ? t : null; })()', 120.0, 'the rejection')
    # the simulator's reason, as its parameter service gives it (rclpy's range check)
    assert '20000' in text and ('out of range' in text or 'above the maximum' in text)
    assert _get_param(rclpy_context, '/rotor/rotor_simulator', 'speed_rpm') == 2500.5


@pytest.mark.ros
@needs_chromium
def test_controls_are_off_on_a_network_address_without_the_token_and_read_only(
        spawn, ros_env, browser):
    port = free_port()
    # 127.0.0.2 is loopback too but not "127.0.0.1": the dashboard treats it as a network
    # address (no traffic leaves the machine)
    dash = spawn(console_script('dashboard'), '--port', str(port), '--address', '127.0.0.2',
                 '--token', 's3cret')

    def page(url):
        browser.open(url)
        return browser.wait_for(
            '(() => { const d = window.Bokeh && Bokeh.documents[0]; if (!d) return null; '
            'const m = d.get_model_by_name("speed_input"); const c = '
            'd.get_model_by_name("control_div"); return m ? [m.disabled, c.text] : null; })()',
            60.0, 'the controls')

    def up():
        assert dash.proc.poll() is None, dash.stop()[1]
        try:
            urllib.request.urlopen(f'http://127.0.0.2:{port}/ready', timeout=2).close()
            return True
        except OSError:
            return False
    wait_for(up, timeout=STARTUP_S, interval=0.5, what='the dashboard on 127.0.0.2')
    disabled, why = page(f'http://127.0.0.2:{port}/')
    assert disabled and 'token' in why
    disabled, why = page(f'http://127.0.0.2:{port}/?token=wrong')
    assert disabled
    disabled, why = page(f'http://127.0.0.2:{port}/?token=s3cret')
    assert not disabled and why == ''
    code, out = dash.stop()
    assert 'WARNING' in out and '127.0.0.2' in out
    port = free_port()
    ro = spawn(console_script('dashboard'), '--port', str(port), '--read-only')
    _served(port, ro)
    disabled, why = page(f'http://127.0.0.1:{port}/')
    assert disabled and '--read-only' in why
    assert math.isfinite(port)


def test_the_foxglove_layout_names_recorded_topics_and_trend_fields():
    """docs/foxglove_layout.json: every topic it plots is one the rig records, and every trend
    index it plots is the field its label says (nodes/analyzer.py trend_names).
    """
    import json
    import re
    from pathlib import Path

    from rod_rotor_sim.nodes.analyzer import trend_names
    from rod_rotor_sim.params.vocabulary import (ANALYZER_OUTPUT_TOPICS, BEARING_STATIONS,
                                                 LABEL_TOPIC, MONITOR_OUTPUT_TOPICS,
                                                 SIMULATOR_DATA_TOPICS)
    doc = json.loads((Path(__file__).parents[1] / 'docs' / 'foxglove_layout.json').read_text())
    known = {f'/rotor/{t}' for t in SIMULATOR_DATA_TOPICS + ANALYZER_OUTPUT_TOPICS
             + MONITOR_OUTPUT_TOPICS} | {LABEL_TOPIC, '/diagnostics'}
    paths = []
    for pid, cfg in doc['configById'].items():
        paths += [(p['value'], p.get('label', '')) for p in cfg.get('paths', [])]
        paths += [(cfg[k]['value'], '') for k in ('xAxisPath',) if k in cfg]
        paths += [(cfg[k], '') for k in ('topicPath', 'topicToRender') if k in cfg]
    assert len(paths) >= 15
    for value, label in paths:
        topic = re.match(r'(/[\w/]+)', value).group(1)
        assert topic in known, f'{value}: {topic} is not a recorded topic'
        m = re.match(r'/rotor/analysis/(\w+)/trend\.position\[(\d+)\]', value)
        if m:
            name = trend_names(m.group(1) in BEARING_STATIONS)[int(m.group(2))]
            assert label.split()[0] == name, f'{value} is {name}, labelled {label}'

    # every panel of the layout tree has a configuration
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node['first']) + leaves(node['second'])
    assert set(leaves(doc['layout'])) == set(doc['configById'])


def _store_fed_by_blocks(D, rpm=1805.0, r=50e-6):
    """A dashboard Store and a function that hands it the next 256-sample waveform block of a
    circular orbit of radius r [m] at rpm (one revolution per block).
    """
    store = D.Store()
    f = rpm / 60.0
    k = [0]

    def block():
        t = (k[0] + np.arange(256) / 256.0) / f
        k[0] += 1
        store.on_waveform(_waveform(t, 2 * np.pi * f * t + 1e-9, rpm, r, r), recv=time.time())
    return store, block


def test_the_page_sends_one_refresh_at_a_time_and_only_once_drawn():
    """Flow control: no refresh before the browser drew the page (document_ready, seq 0), then
    a new one only after the last one's acknowledgement (or ACK_WAIT_S without one, twice that
    with two unacknowledged, ...: a starved browser does not fall behind by a refresh every
    ACK_WAIT_S).
    """
    from bokeh.document import Document

    from rod_rotor_sim.nodes import dashboard as D
    store, block = _store_fed_by_blocks(D)
    for _ in range(4):
        block()
    page = D.Page(Document(), store)
    for _ in range(3):
        page.update()
        block()
    assert page.sent == 0 and page.skipped == 3
    page._on_ack('0')
    page.update()
    assert page.sent == 1
    block()
    page.update()                       # refresh 1 not acknowledged: held back
    assert page.sent == 1
    page._on_ack('7')                   # an acknowledgement beyond what was sent counts as 1
    assert page.acked == 1
    page.update()
    assert page.sent == 2
    block()
    page.sent_at -= D.ACK_WAIT_S        # no acknowledgement for ACK_WAIT_S: sent anyway
    page.update()
    assert page.sent == 3
    block()
    page.sent_at -= D.ACK_WAIT_S        # two unacknowledged: twice as long
    page.update()
    assert page.sent == 3
    page.sent_at -= D.ACK_WAIT_S
    page.update()
    assert page.sent == 4
    page._on_ack('4')                   # all drawn: the next refresh at once
    block()
    page.update()
    assert page.sent == 5


def test_the_slower_displays_go_out_once_a_second_one_group_per_refresh():
    """Orbit and timebase at every refresh; spectra, Bode/polar, trends and Poincare points
    all at the first refresh, then each at most once per SLOW_S, one group per refresh.
    """
    from bokeh.document import Document

    from rod_rotor_sim.nodes import dashboard as D
    store, block = _store_fed_by_blocks(D)
    for _ in range(12):
        block()
    page = D.Page(Document(), store)
    page._on_ack('0')

    def refresh():
        for _ in range(9):                  # > SPECTRUM_REVS: a new spectrum window is due
            block()
        before = {g: page.slow_at[g] for g in D.SLOW_GROUPS}
        orbit = page.s_orbit.data['x']
        page.update()
        page._on_ack(str(page.sent))
        assert page.s_orbit.data['x'] is not orbit          # the orbit at every refresh
        return {g for g in D.SLOW_GROUPS if page.slow_at[g] != before[g]}
    assert refresh() == set(D.SLOW_GROUPS)
    assert len(page.s_bode.data['rpm']) == 1 and len(page.s_poinc.data['x']) > 0
    assert refresh() == set()
    bode = page.s_bode.data
    sent = []
    for g in D.SLOW_GROUPS:                 # all due again: the most overdue first, one each
        page.slow_at[g] -= D.SLOW_S + D.SLOW_GROUPS.index(g)
    for _ in D.SLOW_GROUPS:
        sent += sorted(refresh())
    assert sent == list(reversed(D.SLOW_GROUPS))
    assert page.s_bode.data is not bode


@pytest.mark.parametrize('batch', [1, 5, 16])
def test_poincare_points_are_the_positions_at_the_key_pulses_whatever_the_batch(
        batch, monkeypatch):
    """The store computes the Poincare points of several waveform blocks at once; they are the
    orbit's positions at the key pulses (mark 0: x = r sin 0, y = r cos 0), one per revolution,
    the same for any batch.
    """
    from rod_rotor_sim.nodes import dashboard as D
    monkeypatch.setattr(D, 'POINCARE_BATCH', batch)
    rpm, r = 1805.0, 50e-6
    f = rpm / 60.0
    store = D.Store()
    for k in range(21):
        t = (k + np.arange(256) / 256.0) / f
        store.on_waveform(_waveform(t, 2 * np.pi * f * t + 1e-9, rpm, r, r))
    pts = np.array(store.poincare_points('disk_1'))
    assert len(pts) == 21                   # the mark at revolutions 0..20
    assert np.allclose(pts[:, 0], 0.0, atol=1e-9 * r) and np.allclose(pts[:, 1], r, rtol=1e-9)
    assert len(store.poincare_points('bearing_a')) == 21
