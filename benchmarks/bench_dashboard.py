"""Dashboard cost and latency in a real browser: ``python -m benchmarks.bench_dashboard [S]
[--before TREE]``.

Starts simulator + analyzer + monitor + dashboard in a private ROS domain, opens the page in
headless Chromium (Debian package ``chromium``) and measures over ``S`` seconds (default 20):

* the dashboard process's CPU share at 1x real time (percent of one core), printed beside the
  simulator's in the same run (the baseline: the ratio is what carries to another machine);
* the sample-to-screen latency: from the wall time the newest waveform block of an orbit
  refresh reached the dashboard to the browser's next animation frame after the refresh
  (``window.rrs_latency_ms``, read through the DevTools protocol), p50 and p90.

:class:`Chromium` is the small DevTools-protocol client test/test_dashboard.py uses too.
"""
from __future__ import annotations

import asyncio
import base64
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def chromium_path() -> str | None:
    for name in ('chromium', 'chromium-browser', 'google-chrome'):
        path = shutil.which(name)
        if path:
            return path
    return None


class Chromium:
    """Headless Chromium driven through the DevTools protocol (one page).

    ``evaluate(js)`` returns the value of a JavaScript expression (awaiting promises),
    ``screenshot(path)`` writes a PNG of the whole page.  The browser's profile lives in a
    temporary folder; :meth:`close` ends the process.
    """

    def __init__(self, width: int = 1760, height: int = 1100):
        exe = chromium_path()
        if exe is None:
            raise RuntimeError('chromium is not installed (apt-get install chromium)')
        self.profile = tempfile.mkdtemp(prefix='rrs-chromium-')
        self.port = free_port()
        self.proc = subprocess.Popen(
            [exe, '--headless=new', '--no-sandbox', '--disable-gpu', '--no-first-run',
             '--disable-extensions', '--disable-dev-shm-usage', '--mute-audio',
             f'--remote-debugging-port={self.port}', '--remote-allow-origins=*',
             f'--user-data-dir={self.profile}', f'--window-size={width},{height}',
             'about:blank'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.loop = asyncio.new_event_loop()
        self.ws = None
        self.next_id = 0
        deadline = time.monotonic() + 30.0
        url = None
        while time.monotonic() < deadline:
            try:
                with urllib.request.urlopen(f'http://127.0.0.1:{self.port}/json/list',
                                            timeout=2) as r:
                    pages = [p for p in json.load(r) if p.get('type') == 'page']
                if pages:
                    url = pages[0]['webSocketDebuggerUrl']
                    break
            except OSError:
                pass
            if self.proc.poll() is not None:
                break
            time.sleep(0.2)
        if url is None:
            self.close()
            raise RuntimeError('chromium did not start its DevTools endpoint')
        from tornado.websocket import websocket_connect

        async def connect():
            return await websocket_connect(url, max_message_size=256 << 20)
        self.ws = self.loop.run_until_complete(connect())
        self.call('Page.enable')
        self.call('Runtime.enable')

    def call(self, method: str, params: dict | None = None, timeout: float = 30.0) -> dict:
        self.next_id += 1
        mid = self.next_id

        async def go():
            await self.ws.write_message(json.dumps({'id': mid, 'method': method,
                                                    'params': params or {}}))
            while True:
                raw = await self.ws.read_message()
                if raw is None:
                    raise RuntimeError('DevTools connection closed')
                msg = json.loads(raw)
                if msg.get('id') == mid:
                    if 'error' in msg:
                        raise RuntimeError(f'{method}: {msg["error"]}')
                    return msg.get('result', {})
        return self.loop.run_until_complete(asyncio.wait_for(go(), timeout))

    def open(self, url: str, timeout: float = 180.0) -> None:
        self.call('Page.navigate', {'url': url}, timeout)

    def evaluate(self, expression: str, timeout: float = 30.0):
        res = self.call('Runtime.evaluate', {'expression': expression, 'returnByValue': True,
                                             'awaitPromise': True}, timeout)
        if 'exceptionDetails' in res:
            det = res['exceptionDetails']
            raise RuntimeError(f'JavaScript error: {det.get("text")} '
                               f'{det.get("exception", {}).get("description", "")}')
        return res.get('result', {}).get('value')

    def wait_for(self, expression: str, timeout: float = 60.0, what: str = ''):
        deadline = time.monotonic() + timeout
        value = None
        while time.monotonic() < deadline:
            try:
                value = self.evaluate(expression)
            except RuntimeError:
                value = None
            if value:
                return value
            time.sleep(0.25)
        raise AssertionError(f'timed out after {timeout:.0f} s waiting for {what or expression}'
                             f' (last value {value!r})')

    def screenshot(self, path) -> Path:
        metrics = self.call('Page.getLayoutMetrics')
        size = metrics.get('cssContentSize') or metrics.get('contentSize')
        res = self.call('Page.captureScreenshot', {
            'format': 'png', 'captureBeyondViewport': True,
            'clip': {'x': 0, 'y': 0, 'width': size['width'], 'height': size['height'],
                     'scale': 1}})
        path = Path(path)
        path.write_bytes(base64.b64decode(res['data']))
        return path

    def close(self) -> None:
        if self.ws is not None:
            self.ws.close()
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        self.loop.close()
        shutil.rmtree(self.profile, ignore_errors=True)


#: JavaScript: rows of every named data source of the page (-1 if absent)
SOURCES = ('orbit_src', 'orbit1_src', 'key_src', 'timebase_src', 'spectrum_src',
           'full_spectrum_src', 'waterfall_src', 'bode_src', 'polar_src', 'trend_src',
           'centerline_src', 'poincare_src')
DIVS = ('motion_div', 'alarms_div', 'label_div', 'status_div')


def js_source_rows(names=SOURCES) -> str:
    return ('(() => { const d = window.Bokeh && Bokeh.documents[0]; if (!d) return null; '
            'const out = {}; for (const n of %s) { const m = d.get_model_by_name(n); '
            'out[n] = m ? m.data[Object.keys(m.data)[0]].length : -1; } return out; })()'
            % json.dumps(list(names)))


def js_div_texts(names=DIVS) -> str:
    return ('(() => { const d = window.Bokeh && Bokeh.documents[0]; if (!d) return null; '
            'const out = {}; for (const n of %s) { const m = d.get_model_by_name(n); '
            'out[n] = m ? m.text : null; } return out; })()' % json.dumps(list(names)))


def js_model(name: str, attr: str) -> str:
    return (f'(() => {{ const d = window.Bokeh && Bokeh.documents[0]; if (!d) return null; '
            f'const m = d.get_model_by_name({json.dumps(name)}); '
            f'return m ? m.{attr} : null; }})()')


def _cpu_s(pid: int) -> float:
    import psutil
    t = psutil.Process(pid).cpu_times()
    return t.user + t.system


def open_page(port: int, wait) -> tuple:
    """Headless Chromium on the dashboard at ``port`` once it answers ``/ready`` (``wait(s)``
    between tries: a sleep, or a ROS spin) and the orbit has data, the page's latency log
    reset: ``(browser, cpu)``, ``cpu()`` the CPU seconds of Chromium's process tree so far.
    """
    import psutil
    browser = Chromium()
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            urllib.request.urlopen(f'http://127.0.0.1:{port}/ready', timeout=2).close()
            break
        except OSError:
            wait(0.5)
    browser.open(f'http://127.0.0.1:{port}/')
    browser.wait_for(js_model('orbit_src', 'data.x.length'), 180, 'orbit data')
    browser.evaluate('window.rrs_latency_ms = []; window.rrs_latency_parts = []; 0')
    tree = [psutil.Process(browser.proc.pid)]
    tree += tree[0].children(recursive=True)

    def cpu() -> float:
        total = 0.0
        for q in tree:
            try:
                t = q.cpu_times()
                total += t.user + t.system
            except psutil.Error:            # a renderer that ended
                pass
        return total
    return browser, cpu


def latency_parts(browser) -> str:
    """The latency's parts (``window.rrs_latency_parts``), p50 / p90 of each, as one line."""
    import numpy as np
    parts = np.array(browser.evaluate('window.rrs_latency_parts || []') or [], dtype=float)
    if parts.ndim != 2 or not len(parts):
        return 'latency parts: none recorded'
    names = ('reception -> sent (refresh wait + compute)', 'sent -> applied in the browser',
             'applied -> next frame')
    return 'latency parts, p50 / p90 ms: ' + '; '.join(
        f'{n} {np.percentile(parts[:, i], 50):.0f} / {np.percentile(parts[:, i], 90):.0f}'
        for i, n in enumerate(names))


def _run(env: dict, seconds: float, dashboard_env: dict | None = None) -> dict:
    """One measurement: the rig (the dashboard with ``dashboard_env`` if given), the page open,
    CPU shares [% of a core] and the page's latencies [ms] over ``seconds``.
    """
    import numpy as np
    bindir = Path(sys.executable).parent
    port = free_port()
    procs = {}
    browser = None
    try:
        for name, extra in (('analyzer', []), ('monitor', []),
                            ('dashboard', ['--port', str(port)]), ('simulator', [])):
            procs[name] = subprocess.Popen(
                [str(bindir / name)] + extra,
                env=dashboard_env if name == 'dashboard' and dashboard_env else env,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        browser, browser_cpu = open_page(port, time.sleep)
        b0 = browser_cpu()
        c0 = {n: _cpu_s(p.pid) for n, p in procs.items()}
        w0 = time.monotonic()
        time.sleep(seconds)
        wall = time.monotonic() - w0
        c1 = {n: _cpu_s(p.pid) for n, p in procs.items()}
        b1 = browser_cpu()
        lat = np.array(browser.evaluate('window.rrs_latency_ms || []') or [], dtype=float)
        parts = latency_parts(browser)
    finally:
        if browser is not None:
            browser.close()
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(15)
            except subprocess.TimeoutExpired:
                p.kill()
    share = {n: 100.0 * (c1[n] - c0[n]) / wall for n in procs}
    share['chromium'] = 100.0 * (b1 - b0) / wall
    return {'wall': wall, 'share': share, 'lat': lat, 'parts': parts,
            'per_refresh': 1e3 * (c1['dashboard'] - c0['dashboard']) / max(lat.size, 1),
            'load': os.getloadavg()[0]}


def _report(label: str, r: dict) -> None:
    import numpy as np

    from rod_rotor_sim.nodes.dashboard import UPDATE_MS
    share, lat = r['share'], r['lat']
    print(f"bench_dashboard, {label}: {r['wall']:.1f} s at 1x real time, page open in headless "
          f"Chromium, load {r['load']:.2f}")
    for n in ('simulator', 'analyzer', 'monitor', 'dashboard'):
        print(f'  {n:10s} CPU {share[n]:6.1f} % of a core')
    print(f'  {"chromium":10s} CPU {share["chromium"]:6.1f} % of a core (the page drawing; '
          'not the dashboard)')
    print(f"  dashboard / simulator CPU ratio: "
          f"{share['dashboard'] / max(share['simulator'], 1e-9):.2f}")
    if lat.size:
        print(f'  sample-to-screen latency over {lat.size} refreshes: p50 '
              f'{np.percentile(lat, 50):.0f} ms, p90 {np.percentile(lat, 90):.0f} ms (page '
              f'refresh every {UPDATE_MS} ms, one in flight)')
        print('  ' + r['parts'])
        # a loaded machine draws fewer refreshes (flow control): the dashboard's CPU per
        # drawn refresh is what compares across loads (the ROS side included)
        print(f"  dashboard CPU per drawn refresh: {r['per_refresh']:.1f} ms "
              f"({lat.size / r['wall']:.2f} refreshes/s; {1e3 / UPDATE_MS:g}/s when the "
              'browser keeps up)')
    else:
        print('  no latency samples (the page did not refresh)')
    p50 = f'{np.percentile(lat, 50):.0f} ms' if lat.size else 'n/a'
    print(f"issue 22 figures ({label}): dashboard CPU at 1x {share['dashboard']:.1f} % of a "
          f"core (target <= 25 %); update latency sample -> screen p50 {p50} (target <= "
          f"250 ms); load {r['load']:.2f}", flush=True)


def main(argv=None) -> int:
    """``python -m benchmarks.bench_dashboard [S] [--before TREE]``: with ``--before``, the
    same measurement first with the dashboard of the source tree TREE (``git archive COMMIT
    rod_rotor_sim config | tar -x -C TREE``; the other nodes are today's), then today's, and
    their ratios.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    before = None
    if '--before' in argv:
        i = argv.index('--before')
        if i + 1 >= len(argv) or not Path(argv[i + 1], 'rod_rotor_sim').is_dir():
            print('bench_dashboard: --before needs a source tree with rod_rotor_sim/ in it',
                  file=sys.stderr)
            return 2
        before = str(Path(argv[i + 1]).resolve())
        del argv[i:i + 2]
    try:
        seconds = float(argv[0]) if argv else 20.0
    except ValueError:
        print(f'bench_dashboard: {argv[0]!r}: not a number of seconds', file=sys.stderr)
        return 2
    if chromium_path() is None:
        print('bench_dashboard: chromium is not installed (apt-get install chromium)')
        return 2
    from rod_rotor_sim.nodes.isolation import claim_domain_id
    domain, lock = claim_domain_id(1, 100)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    home = tempfile.mkdtemp(prefix='rrs-bench-dash-')
    env['ROS_HOME'] = home
    env['ROS_LOG_DIR'] = os.path.join(home, 'log')
    try:
        runs = []
        if before:
            old = dict(env, PYTHONPATH=os.pathsep.join(
                [before] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p]))
            runs.append((f'dashboard before ({before})', _run(env, seconds, old)))
            _report(*runs[-1])
        runs.append(('now', _run(env, seconds)))
        _report(*runs[-1])
        if len(runs) == 2:
            import numpy as np
            (_, a), (_, b) = runs
            med = [np.percentile(x['lat'], 50) if x['lat'].size else np.nan for x in (a, b)]
            print(f"now / before, same run: dashboard CPU share "
                  f"{b['share']['dashboard'] / a['share']['dashboard']:.2f}, CPU per drawn "
                  f"refresh {b['per_refresh'] / a['per_refresh']:.2f}, latency p50 "
                  f"{med[1] / med[0]:.2f}, chromium CPU "
                  f"{b['share']['chromium'] / a['share']['chromium']:.2f}")
    finally:
        lock.close()
        shutil.rmtree(home, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
