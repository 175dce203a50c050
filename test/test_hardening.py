"""Issue 10: hostile files, clashing nodes and user mistakes get clear answers and lose nothing.

One test per case of the issue (case 1, damaged logs, is test/test_mcap_damage.py); the
parameter fuzz test is test/test_fuzz_params.py.
"""
from __future__ import annotations

import json
import pickle
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import console_script, wait_for
from test_nodes import STARTUP_S, Collector, assert_clean_exit, simulator


def run(*args, timeout=120, cwd=None):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd)


def one_clear_line(res, *words):
    """Exit code 2, no traceback, one ``error`` line on stderr naming ``words``."""
    err = res.stderr
    assert res.returncode == 2, f'rc {res.returncode}\n{res.stdout}\n{err}'
    assert 'Traceback' not in err + res.stdout, err
    lines = [ln for ln in err.splitlines() if 'error' in ln.lower()]
    assert len(lines) == 1, err
    for w in words:
        assert w in lines[0], (w, lines[0])


# --------------------------------------------------------------------------------------------
# case 2: --from-runs never unpickles; a versioned JSON format, anything else refused

class _Evil:
    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (open, (self.path, 'w'))          # would create a file on unpickling


def test_from_runs_refuses_pickles_and_foreign_files_before_any_work(tmp_path):
    exe = console_script('rod-rotor-sim')
    marker = tmp_path / 'pwned'
    evil = tmp_path / 'runs.pkl'
    evil.write_bytes(pickle.dumps({'runs': _Evil(str(marker)), 'meta': {}}))
    res = run(exe, 'reproduce', '--out', tmp_path / 'r', '--from-runs', evil, '--only',
              'integral')
    one_clear_line(res, 'pickle')
    assert not marker.exists(), 'the pickle was executed'
    for text, why in (('{"format": "other", "version": 1}', 'not a saved-runs file'),
                      ('{"format": "rod_rotor_sim.reproduce.runs", "version": 99, "runs": {}}',
                       'version 99'),
                      ('not json', 'not a saved-runs JSON'),
                      ('{"format": "rod_rotor_sim.reproduce.runs", "version": 1, '
                       '"runs": {"a": [{"series": {"__ndarray__": "object", "shape": [1], '
                       '"data": [1]}}]}}', 'unsupported array')):
        bad = tmp_path / 'bad.json'
        bad.write_text(text)
        res = run(exe, 'reproduce', '--out', tmp_path / 'r', '--from-runs', bad)
        one_clear_line(res, why)


def test_runs_file_round_trips_records_with_arrays_and_nan(tmp_path):
    from rod_rotor_sim.analysis.reproduce.report import load_runs, save_runs
    rec = {'index': 0, 'value': 0.9, 'status': 'ok', 'eps_max': float('nan'), 'contact': False,
           'stations': {'bearing_a': {'px': [0.1, 0.2], 'motion': 'period-1', 'period': 1,
                                      'zero_one_K': None}},
           'series': {'angle': np.linspace(0, 1, 5), 'qd': np.arange(12.0).reshape(4, 3),
                      'spr': 64}}
    path = save_runs(tmp_path / 'runs.json', {'job': [rec]}, {'command': 'x', 'wall': 1.5})
    doc = json.loads(path.read_text())
    assert doc['version'] == 1 and doc['format'] == 'rod_rotor_sim.reproduce.runs'
    back = load_runs(path)
    got = back['runs']['job'][0]
    assert np.isnan(got['eps_max']) and got['stations'] == rec['stations']
    assert np.array_equal(got['series']['qd'], rec['series']['qd'])
    assert got['series']['qd'].dtype == np.float64 and got['series']['spr'] == 64
    assert back['meta'] == {'command': 'x', 'wall': 1.5}


def test_reproduce_saves_json_and_rerenders_from_it(tmp_path):
    from rod_rotor_sim.analysis import reproduce
    st = reproduce.Settings(transient=30, samples=24, spr=64, points=3, workers=1,
                            bearing='short', paper_points=False, quick=True,
                            variants=('shipped',))
    _, claims = reproduce.reproduce(tmp_path, only=['integral'], settings=st,
                                    log=lambda *_: None)
    assert (tmp_path / 'runs.json').exists() and not (tmp_path / 'runs.pkl').exists()
    out2 = tmp_path / 'again'
    _, again = reproduce.reproduce(out2, only=['integral'], settings=st, log=lambda *_: None,
                                   runs=tmp_path / 'runs.json')
    assert [c.verdict for c in again] == [c.verdict for c in claims]
    assert [c.notes for c in again] == [c.notes for c in claims]
    # a second computing run into the same folder would replace the saved runs: refused
    res = run(console_script('rod-rotor-sim'), 'reproduce', '--out', tmp_path, '--only',
              'integral', '--quick')
    one_clear_line(res, 'runs.json', '--force')


# --------------------------------------------------------------------------------------------
# case 3: the recorder never destroys data

@pytest.mark.ros
def test_recorder_refuses_an_existing_output_unless_overwrite_is_set(spawn, tmp_path):
    from rod_rotor_sim.recording import McapLog
    out = tmp_path / 'keep.mcap'
    out.write_bytes(b'precious data')
    res = run(console_script('recorder'), '-o', out, timeout=60)
    one_clear_line(res, str(out), 'overwrite')
    assert out.read_bytes() == b'precious data'
    res = run(console_script('recorder'), '--ros-args', '-p', f'output:={out}', timeout=60)
    one_clear_line(res, 'exists')
    assert out.read_bytes() == b'precious data'
    # asked explicitly, it replaces the file with a finished recording
    rec = spawn(console_script('recorder'), '-o', out, '--ros-args', '-p', 'overwrite:=true')
    wait_for(lambda: out.stat().st_size != len(b'precious data'), 30, what='new file')
    assert_clean_exit(rec, signal.SIGINT)
    log = McapLog(out)
    list(log.messages())
    assert log.scan.complete


# --------------------------------------------------------------------------------------------
# cases 4 and 5: use_sim_time on the clock source; a second simulator in a namespace

@pytest.mark.ros
def test_simulator_refuses_use_sim_time_at_start_and_at_run_time(spawn, rclpy_context,
                                                                 ros_env):
    from sensor_msgs.msg import TimeReference
    res = run(console_script('simulator'), '--ros-args', '-p', 'use_sim_time:=true',
              '-r', '__ns:=/simtime', timeout=90)
    one_clear_line(res, 'use_sim_time', 'clock source')
    sim = simulator(spawn, 'publish_rate_hz:=200.0', ns='rig_t')
    col = Collector(rclpy_context, sim)
    col.sub(TimeReference, '/rig_t/keyphasor')
    keys = col.msgs['/rig_t/keyphasor']
    col.wait(lambda: len(keys) >= 3, STARTUP_S, 'keyphasor')
    res = col.set_params('/rig_t/rotor_simulator', use_sim_time=True)
    assert not res.successful and 'clock source' in res.reason
    n = len(keys)
    col.wait(lambda: len(keys) >= n + 5, 60.0, 'keyphasor after the refused change')
    assert col.get_param('/rig_t/rotor_simulator', 'use_sim_time') is False
    assert_clean_exit(sim, signal.SIGINT)


@pytest.mark.ros
def test_second_simulator_in_the_same_namespace_refuses_to_start(spawn, rclpy_context):
    from sensor_msgs.msg import TimeReference
    first = simulator(spawn, 'publish_rate_hz:=200.0', ns='dup')
    col = Collector(rclpy_context, first)
    col.sub(TimeReference, '/dup/keyphasor')
    keys = col.msgs['/dup/keyphasor']
    col.wait(lambda: len(keys) >= 3, STARTUP_S, 'first simulator')
    second = simulator(spawn, 'publish_rate_hz:=200.0', ns='dup')
    # read its output while waiting: a process writing into a full, unread pipe never exits
    try:
        out, _ = second.proc.communicate(timeout=STARTUP_S)
    except subprocess.TimeoutExpired:
        second.proc.kill()
        out, _ = second.proc.communicate()
        raise AssertionError(f'the second simulator did not refuse within {STARTUP_S} s; its '
                             f'output (end):\n{out[-4000:]}') from None
    rc = second.proc.returncode
    assert rc == 2 and 'another simulator already runs in namespace /dup' in out, out
    assert '/dup/rotor_simulator' in out and 'Traceback' not in out
    n = len(keys)
    col.wait(lambda: len(keys) >= n + 3, 60.0, 'the first simulator keeps running')
    assert_clean_exit(first, signal.SIGINT)


@pytest.mark.ros
def test_analyzer_recorder_and_replay_work_on_sim_time(spawn, rclpy_context, tmp_path):
    """Live /clock from the simulator, then /clock synthesized by replay from a log."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from rod_rotor_sim.recording import McapLog
    out = tmp_path / 'st.mcap'
    rec = spawn(console_script('recorder'), '-o', out, '--ros-args', '-r', '__ns:=/st',
                '-p', 'use_sim_time:=true')
    ana = spawn(console_script('analyzer'), '--ros-args', '-r', '__ns:=/st', '-p',
                'use_sim_time:=true', '-p', 'spectrum_every_revs:=4', '-p', 'window_revs:=8')
    sim = simulator(spawn, 'publish_rate_hz:=200.0', ns='st')
    col = Collector(rclpy_context, rec, ana, sim)
    col.sub(JointState, '/st/speed', keep=False)
    col.sub(JointState, '/st/analysis/bearing_a/orders')
    col.sub(DiagnosticArray, '/diagnostics')
    col.wait(lambda: len(col.msgs['/st/speed']) >= 2, STARTUP_S, 'simulator output')
    col.wait(lambda: len(col.msgs['/st/analysis/bearing_a/orders']) >= 3, 60.0,
             'analyzer output on sim time')
    # the recorder subscribes when its graph poll finds a topic, so this client can see
    # messages before the recorder does: wait until its status says it has written them

    def written(topic):
        vals = [int(kv.value) for arr in col.msgs['/diagnostics'] for st in arr.status
                if st.name == '/st/rotor_recorder: recording' for kv in st.values
                if kv.key == f'{topic} messages']
        return max(vals, default=0)
    col.wait(lambda: min(written(t) for t in ('/clock', '/st/speed',
                                              '/st/analysis/bearing_a/orders')) >= 1,
             60.0, 'the recorder to write the topics (its /diagnostics status)')
    assert_clean_exit(sim, signal.SIGINT)
    assert_clean_exit(ana, signal.SIGINT)
    assert_clean_exit(rec, signal.SIGINT)
    log = McapLog(out)
    topics = {ch.topic for ch, _, _ in log.messages()}
    assert {'/clock', '/st/speed', '/st/analysis/bearing_a/orders'} <= topics
    # replay with use_sim_time of a log without /clock: it synthesizes /clock and plays
    plain = tmp_path / 'plain.mcap'
    res = run(console_script('rod-rotor-sim'), 'mcap', 'recover', out, plain)
    assert res.returncode == 0, res.stderr
    col.sub(Clock, '/clock')
    col.msgs['/diagnostics'].clear()
    rep = spawn(console_script('replay'), plain, '--rate', '5', '--loop', '--ros-args',
                '-p', 'use_sim_time:=true', '-p', 'topics:=[/diagnostics]',
                '-p', 'wait_for_subscribers:=1')
    col.wait(lambda: len(col.msgs['/diagnostics']) >= 2 and len(col.msgs['/clock']) >= 2,
             60.0, 'replayed diagnostics and synthesized /clock')
    assert_clean_exit(rep, signal.SIGINT)


# --------------------------------------------------------------------------------------------
# case 6: start-up errors are one line and exit code 2

@pytest.mark.ros
@pytest.mark.parametrize('case', ['missing-params', 'malformed-params', 'binary-config',
                                  'bad-namespace', 'empty-output', 'boolean-for-a-name'])
def test_start_up_errors_are_one_line_with_exit_code_2(case, tmp_path, ros_env):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('garbage: [unclosed\n')
    binary = tmp_path / 'bin.yaml'
    binary.write_bytes(bytes(range(256)) * 4)
    node, args, words = {
        'missing-params': ('analyzer', ['--params-file', str(tmp_path / 'nope.yaml')],
                           ['no such file']),
        'malformed-params': ('simulator', ['--params-file', str(bad)], ['malformed YAML']),
        'binary-config': ('simulator', ['-p', f'config_file:={binary}'],
                          ['not a text (UTF-8) YAML file']),
        'bad-namespace': ('simulator', ['-r', '__ns:=bad//ns'], ['bad//ns']),
        'empty-output': ('recorder', ['-p', "output:=''"], ['empty']),
        'boolean-for-a-name': ('simulator', ['-p', 'integration.step_control:=off'],
                               ['integration.step_control', 'ROS read a boolean']),
    }[case]
    res = run(console_script(node), '--ros-args', *args, timeout=90, cwd=tmp_path)
    one_clear_line(res, *words)
    assert not list(tmp_path.glob('*.mcap'))


# --------------------------------------------------------------------------------------------
# case 7: CLI output paths checked before any computation; low speeds; no silent overwrite

def test_cli_output_paths_are_checked_before_computing(tmp_path):
    exe = console_script('rod-rotor-sim')
    res = run(exe, 'simulate', '--revs', '50', '--out', '/nonexistent/x.npz')
    one_clear_line(res, '/nonexistent')
    assert 'rev at' not in res.stdout                       # nothing was simulated
    res = run(exe, 'bifurcation', '--param', 'speed', '--start', '0.9', '--stop', '1.0',
              '--num', '2', '--workers', '1', '--out', 'missing/dir/b.csv', cwd=tmp_path)
    one_clear_line(res, 'missing/dir')
    res = run(exe, 'bifurcation', '--param', 'speed-rpm', '--start', '1', '--stop', '10',
              '--num', '3', '--workers', '1', '--out', tmp_path / 'b.csv')
    one_clear_line(res, 'Poincaré', '--samples')
    assert 'reshape' not in res.stderr
    keep = tmp_path / 'keep.npz'
    keep.write_bytes(b'old')
    res = run(exe, 'simulate', '--revs', '1', '--out', keep)
    one_clear_line(res, 'exists', '--force')
    assert keep.read_bytes() == b'old'
    res = run(exe, 'simulate', '--revs', '1', '--steps-per-rev', '64', '--bearing', 'short',
              '--out', keep, '--force')
    assert res.returncode == 0 and np.load(keep)['t'].size == 64, res.stderr
    res = run(exe, 'bifurcation', '--param', 'speed', '--start', '0.9', '--stop', '1.0',
              '--num', '2', '--workers', '1', '--out', keep)
    one_clear_line(res, 'exists')


@pytest.mark.parametrize('command', [['demo'], ['scenario', 'run', 'demo']])
def test_demo_keeps_an_earlier_recording(tmp_path, monkeypatch, command):
    # one policy for every session the engine plays: an earlier <name>.mcap is kept under
    # another name before the new one records, never deleted or overwritten
    from rod_rotor_sim.cli import main
    from rod_rotor_sim.scenario import engine
    out = tmp_path / 'demo'
    out.mkdir()
    (out / 'demo.mcap').write_bytes(b'earlier run')
    seen = {}

    def no_rig(kind, scenario, out_dir, mcap_path, **_):
        seen['files'] = sorted(p.name for p in out.iterdir())
        raise SystemExit(0)                 # stop before any rig starts
    monkeypatch.setattr(engine, 'make_backend', no_rig)
    with pytest.raises(SystemExit):
        main(command + ['--out', str(out)])
    kept = [n for n in seen['files'] if n.startswith('demo-') and n.endswith('.mcap')]
    assert kept and 'demo.mcap' not in seen['files']
    assert (out / kept[0]).read_bytes() == b'earlier run'


# --------------------------------------------------------------------------------------------
# case 8: unknown parameter names and a bare-scalar params file are warned about

def test_unknown_names_get_the_closest_known_name():
    from rod_rotor_sim.nodes.ros_params import simulator_specs, unknown_names
    got = dict(unknown_names(['speed_rpn', 'speed_rpm', 'totally_unknown'], simulator_specs()))
    assert got['speed_rpn'] == 'speed_rpm' and 'speed_rpm' not in got
    assert got['totally_unknown']                           # some hint, never silence


@pytest.mark.ros
def test_unknown_parameter_and_scalar_params_file_are_warned_at_start(spawn, tmp_path):
    scalar = tmp_path / 'scalar.yaml'
    scalar.write_text('3.5\n')
    ana = spawn(console_script('analyzer'), '--ros-args', '-r', '__ns:=/warn', '-p',
                'totally_unknown:=1.0', '-p', 'window_rev:=16', '--params-file', str(scalar))
    lines = []
    import threading
    threading.Thread(target=lambda: lines.extend(iter(ana.proc.stdout.readline, '')),
                     daemon=True).start()

    def said(*texts):
        text = ''.join(lines)
        return all(t in text for t in texts)
    wait_for(lambda: said("'window_rev'", "'totally_unknown'", 'scalar.yaml'), 60,
             what='start-up warnings')
    text = ''.join(lines)
    assert "closest known name: 'window_revs'" in text
    assert 'nothing in it is applied' in text
    ana.proc.send_signal(signal.SIGINT)
    assert ana.proc.wait(timeout=20) == 0
    assert 'Traceback' not in ''.join(lines)


# --------------------------------------------------------------------------------------------
# issue 21, items 1-8: hostile scenario files.  `scenario check` answers each with one line
# (exit 2) well inside the subprocess timeout (the billion laughs hung > 60 s, 330,000 phases
# took 96 s), never a traceback; what it accepts it prints escaped.

_OK_PHASE = '    - label: a\n      hold_s: 1\n'


def _scenario_check(path):
    return run(console_script('rod-rotor-sim'), 'scenario', 'check', path, timeout=60)


def _hostile(tmp_path, text, name='hostile.yaml'):
    path = tmp_path / name
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    return path


def _billion_laughs():
    lines = ['lol:', '  a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]']
    for k in range(1, 9):
        lines.append(f'  a{k}: &a{k} [' + ', '.join([f'*a{k - 1}'] * 9) + ']')
    return '\n'.join(lines) + '\nscenario:\n  name: lol\n  phases:\n    - label: *a8\n' \
        '      hold_s: 1\n'


@pytest.mark.parametrize('case, text, words', [
    ('billion-laughs', _billion_laughs(), ['aliases']),
    ('hold-1e12', 'scenario:\n  name: x\n  phases:\n    - label: a\n      hold_s: 1e12\n',
     ['more than 86400 s']),
    ('name-is-a-path', 'scenario:\n  name: "../../../x/escaped"\n  phases:\n' + _OK_PHASE,
     ['must be a file name']),
    ('newline-in-name', 'scenario:\n  name: "a\\nb"\n  phases:\n' + _OK_PHASE,
     ['a', 'nb', 'must be a file name']),
    ('trailing-newline-in-name', 'scenario:\n  name: "escaped\\n"\n  phases:\n' + _OK_PHASE,
     ['escaped', 'must be a file name']),
    ('control-chars-in-name', 'scenario:\n  name: "a\\rb\\u202ec\\0d"\n  phases:\n' + _OK_PHASE,
     ['u202e', 'x00', 'must be a file name']),
    ('set-is-a-list', 'scenario:\n  name: x\n  phases:\n    - label: a\n      set: [1, 2]\n'
     '      hold_s: 1\n', ['set: expected a mapping', 'list']),
    ('scale-is-a-list', 'scenario:\n  name: x\n  phases:\n    - label: a\n      scale: [1]\n'
     '      hold_s: 1\n', ['scale: expected a mapping']),
    ('label-20000-lists-deep', 'scenario:\n  name: x\n  phases:\n    - label: '
     + '[' * 20000 + ']' * 20000 + '\n      hold_s: 1\n', ['nested more than 20 levels']),
    ('label-is-a-mapping', 'scenario:\n  name: x\n  phases:\n    - label: {a: 1}\n'
     '      hold_s: 1\n', ['label must be text']),
    ('bearing-bogus', 'scenario:\n  name: x\n  bearing: bogus\n  phases:\n' + _OK_PHASE,
     ["bearing 'bogus'"]),
    ('config-etc-passwd', 'scenario:\n  name: x\n  config: /etc/passwd\n  phases:\n' + _OK_PHASE,
     ['config', '/etc/passwd']),
    ('330000-phases', 'scenario:\n  name: x\n  phases:\n' + '    - {label: a, hold_s: 0.1}\n'
     * 330_000, ['bytes', 'at most 1048576']),
    ('1001-phases', 'scenario:\n  name: x\n  phases:\n' + '    - {label: a, hold_s: 0.1}\n'
     * 1001, ['1001 phases', 'at most 1000']),
], ids=lambda v: v if isinstance(v, str) and len(v) < 30 else '')
def test_hostile_scenario_files_get_one_line_from_check(case, text, words, tmp_path):
    res = _scenario_check(_hostile(tmp_path, text))
    one_clear_line(res, *words)
    assert res.stdout == ''
    assert res.stderr.count('\n') == 1, res.stderr
    # nothing raw reaches the terminal: no control or bidi characters in the error line
    assert not any(c in res.stderr.rstrip('\n') for c in '\r\x00\u202e\n'), repr(res.stderr)


def test_check_prints_hostile_labels_escaped(tmp_path):
    path = _hostile(tmp_path, 'scenario:\n  name: ok\n  phases:\n'
                    '    - label: "line\\nbreak\\rreturn \\u202eevil\\0nul"\n'
                    '      fault: "f\\nf"\n      hold_s: 1\n')
    res = _scenario_check(path)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert len(lines) == 2, res.stdout                     # the verdict and one phase
    assert 'line\\nbreak\\rreturn \\u202eevil\\x00nul' in lines[1], lines[1]
    assert '(fault: f\\nf)' in lines[1]
    assert not any(c in res.stdout for c in '\r\x00\u202e')


def test_what_check_accepts_is_the_name_run_uses(tmp_path):
    """A name check accepts is the recording's file name under --out (no path, no escape)."""
    from rod_rotor_sim.scenario import timeline
    sc = timeline.load_scenario(_hostile(tmp_path, 'scenario:\n  name: a.b-c_1\n  phases:\n'
                                         + _OK_PHASE))
    assert sc.name == 'a.b-c_1' and Path(f'{sc.name}.mcap').name == f'{sc.name}.mcap'
    # no name: the file's stem made a file name
    sc = timeline.load_scenario(_hostile(tmp_path, 'scenario:\n  phases:\n' + _OK_PHASE,
                                         name='my scenario (2).yaml'))
    assert timeline.NAME_RE.fullmatch(sc.name) and '/' not in sc.name and ' ' not in sc.name


# --------------------------------------------------------------------------------------------
# issue 21, item 9: the recorder on a full disk

def _blast(rclpy_context, topic, until, rate_hz=400.0, size=32 << 10):
    """Publish incompressible PointCloud2 blocks (``size`` bytes) on ``topic`` until
    ``until()`` or 90 s; returns how many were sent.
    """
    import os
    import time
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import PointCloud2
    node = rclpy.create_node('blast', context=rclpy_context)
    pub = node.create_publisher(PointCloud2, topic,
                                QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    msg = PointCloud2(height=1, width=size // 8, point_step=8, row_step=size)
    n, deadline = 0, time.monotonic() + 90.0
    try:
        while not until() and time.monotonic() < deadline:
            if pub.get_subscription_count():
                msg.data = os.urandom(size)
                pub.publish(msg)
                n += 1
            time.sleep(1.0 / rate_hz)
    finally:
        node.destroy_node()
    return n


def _small_disk(folder, size):
    """Mount a ``size``-byte tmpfs on ``folder`` (root); False if this machine cannot."""
    import shutil
    if not shutil.which('mount'):
        return False
    res = subprocess.run(['mount', '-t', 'tmpfs', '-o', f'size={size}', 'tmpfs', str(folder)],
                         capture_output=True)
    return res.returncode == 0


@pytest.mark.ros
def test_recorder_on_a_full_disk_says_so_in_one_line_and_the_file_recovers(rclpy_context,
                                                                           tmp_path):
    """A disk that fills up while recording (a 2 MiB tmpfs, else a 2 MiB file-size limit,
    the same failed write): one error line naming the file, the reason and `mcap recover`;
    exit 1, no traceback; the file left behind recovers.
    """
    import os
    import resource
    import shutil
    from rod_rotor_sim.recording import McapLog
    limit = 2 << 20
    small = tmp_path / 'small'
    small.mkdir()
    mounted = _small_disk(small, limit)

    def fsize_limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    out = small / 'full.mcap'
    try:
        rec = subprocess.Popen([console_script('recorder'), '-o', str(out), '--ros-args',
                                '-r', '__ns:=/full', '-p', 'chunk_interval:=0.1'],
                               env=dict(os.environ), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True,
                               preexec_fn=None if mounted else fsize_limit)
        sent = _blast(rclpy_context, '/full/waveform', lambda: rec.poll() is not None)
        try:
            rc = rec.wait(timeout=60)
        finally:
            if rec.poll() is None:
                rec.kill()
        stdout, stderr = rec.communicate()
        cut = tmp_path / 'cut.mcap'
        shutil.copyfile(out, cut)
    finally:
        if mounted:
            subprocess.run(['umount', '-l', str(small)], check=False)
    assert sent > 0
    assert rc == 1, f'rc {rc}\n{stderr}'
    assert 'Traceback' not in stdout + stderr, stderr
    lines = [ln for ln in stderr.splitlines() if 'error' in ln.lower()]
    assert len(lines) == 1, stderr
    reason = 'No space left on device' if mounted else 'File too large'
    for word in (str(out), reason, 'mcap recover', 'unfinished'):
        assert word in lines[0], (word, lines[0])
    assert cut.stat().st_size <= limit
    # what reached the disk is readable (tolerantly) and `mcap recover` restores it
    fixed = tmp_path / 'fixed.mcap'
    res = run(console_script('rod-rotor-sim'), 'mcap', 'recover', cut, fixed)
    assert res.returncode == 0, res.stderr
    log = McapLog(fixed)
    n = sum(1 for ch, _, _ in log.messages() if ch.topic == '/full/waveform')
    assert log.scan.complete and n >= 10, (n, res.stdout)


# --------------------------------------------------------------------------------------------
# issue 21, item 11: racing recorders, SIGINT at start-up, the clash message, bench_peers

@pytest.mark.ros
def test_two_recorders_never_share_one_output_even_with_overwrite(spawn, tmp_path):
    from rod_rotor_sim.recording import McapLog
    out = tmp_path / 'shared.mcap'
    first = spawn(console_script('recorder'), '-o', out, '--ros-args', '-r', '__ns:=/race',
                  '-p', 'overwrite:=true', '-p', 'poll_period:=0.1')
    lock = tmp_path / '.shared.mcap.lock'
    wait_for(lambda: out.exists() and lock.exists(), 60, what='the first recorder')
    size = out.stat().st_size
    for args in (['-o', out, '--ros-args', '-p', 'overwrite:=true'],      # the case
                 ['-o', out],                                              # without overwrite
                 ['--ros-args', '-p', f'output:={tmp_path}/./shared.mcap', '-p',
                  'overwrite:=true']):                                     # another spelling
        res = run(console_script('recorder'), *args, timeout=60, cwd=tmp_path)
        one_clear_line(res, 'being written by another recorder', 'shared.mcap')
        assert out.stat().st_size >= size                                 # not truncated
    wait_for(lambda: out.stat().st_size > size, 30, what='the first recorder writing on')
    rc, text = first.stop(signal.SIGINT, timeout=30)
    assert rc == 0 and 'Traceback' not in text, text
    log = McapLog(out)
    n = sum(1 for _ in log.messages())
    assert log.scan.complete and not log.scan.problems and n > 0
    assert not lock.exists()                    # released at the end
    # the output is free again: a new recorder may replace it when asked to
    again = spawn(console_script('recorder'), '-o', out, '--ros-args', '-p', 'overwrite:=true')
    wait_for(lambda: lock.exists(), 60, what='the second recorder')
    rc, text = again.stop(signal.SIGINT, timeout=30)
    assert rc == 0, text


def _loaded(pid, library):
    try:
        with open(f'/proc/{pid}/maps') as fh:
            return library in fh.read()
    except OSError:
        return False


@pytest.mark.ros
@pytest.mark.parametrize('delay_s', [0.0, 0.3, 1.0])
def test_sigint_during_recorder_start_up_is_no_traceback(delay_s, ros_env, tmp_path):
    """SIGINT while the recorder imports rclpy (0 s after its native library is mapped), while
    it initialises and creates its node (0.3 s), and during discovery (1 s): exit 0, no
    traceback.  (Before the recorder's module runs at all, the interpreter's own start-up is
    as interruptible as any Python program's.)
    """
    import os
    import time
    out = tmp_path / 'early.mcap'
    proc = subprocess.Popen([console_script('recorder'), '-o', str(out)], env=dict(os.environ),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wait_for(lambda: _loaded(proc.pid, '_rclpy_pybind11') or proc.poll() is not None, 60,
             interval=0.002, what='the recorder importing rclpy')
    time.sleep(delay_s)
    proc.send_signal(signal.SIGINT)
    text, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0, text
    assert 'Traceback' not in text and 'KeyboardInterrupt' not in text, text
    assert not (tmp_path / '.early.mcap.lock').exists()
    if out.exists():                # stopped after it opened the file: a finished file
        from rod_rotor_sim.recording import McapLog
        log = McapLog(out)
        list(log.messages())
        assert log.scan.complete


def test_clash_message_waits_for_the_other_nodes_name():
    """The rmw reports a publisher before its node's name (`_NODE_NAME_UNKNOWN_`): the refusal
    waits for the name, and says so in words if it never comes.
    """
    from types import SimpleNamespace
    from rod_rotor_sim.nodes import common

    class Graph:
        def __init__(self, names):
            self.names = list(names)
            self.publishers = []

        def get_fully_qualified_name(self):
            return '/dup/rotor_simulator'

        def get_publishers_info_by_topic(self, topic):
            ns, name = self.names.pop(0) if len(self.names) > 1 else self.names[0]
            return [SimpleNamespace(node_namespace=ns, node_name=name)]

    unknown = ('_NODE_NAMESPACE_UNKNOWN_', '_NODE_NAME_UNKNOWN_')
    later = Graph([unknown, unknown, ('/dup', 'rotor_simulator')])
    others = common._clash(later, '/dup/speed')
    assert common._named_clash(later, '/dup/speed', others, wait_s=5.0) == \
        ['/dup/rotor_simulator']
    never = Graph([unknown])
    named = common._named_clash(never, '/dup/speed', common._clash(never, '/dup/speed'),
                                wait_s=0.2)
    assert named == ['a node whose name discovery has not reported yet']
    assert not any('UNKNOWN' in n for n in named)


class _GuardedNode:
    """What :func:`guard_clock_source` uses of a node, with a graph the test sets."""

    def __init__(self):
        from types import SimpleNamespace
        self.graph = []             # other publishers of /dup/speed: (namespace, name)
        self.publishers = []
        self.errors = []
        self.check = None
        self._ns = SimpleNamespace

    def get_parameter(self, name):
        return self._ns(value=False)

    def add_on_set_parameters_callback(self, cb):
        pass

    def resolve_topic_name(self, topic):
        return f'/dup/{topic}'

    def get_namespace(self):
        return '/dup'

    def get_fully_qualified_name(self):
        return '/dup/rotor_simulator'

    def get_publishers_info_by_topic(self, topic):
        return [self._ns(node_namespace=ns, node_name=n) for ns, n in self.graph]

    def get_logger(self):
        return self._ns(error=self.errors.append)

    def create_timer(self, period, callback, clock=None):
        self.check = callback


def test_an_older_simulator_keeps_running_when_a_newcomer_shows_up_late(monkeypatch):
    """The young-node refusal is the newcomer's alone: a node that has had a check free of
    the other keeps running when the other appears (or its endpoint lingers) within its first
    seconds, and only logs the clash; a node that saw the other from its first check refuses.
    """
    from rod_rotor_sim.nodes import common
    monkeypatch.setattr(common, 'CLASH_WAIT_S', 0.0)
    older = _GuardedNode()
    common.guard_clock_source(older)
    older.check()                                   # alone: no other publisher yet
    older.graph = [('/dup', 'rotor_simulator')]     # a newcomer (or its lingering endpoint)
    older.check()                                   # no StartupError: the older one stays
    assert older.errors and 'CLASH' in older.errors[0]
    newcomer = _GuardedNode()
    common.guard_clock_source(newcomer)             # discovery slower than CLASH_WAIT_S
    newcomer.graph = [('/dup', 'rotor_simulator')]
    with pytest.raises(common.StartupError, match='another simulator already runs'):
        newcomer.check()


def test_bench_peers_resolves_a_relative_ross_python_before_changing_folder(tmp_path):
    from benchmarks import bench_peers
    link = tmp_path / 'venv' / 'bin'
    link.mkdir(parents=True)
    (link / 'python').symlink_to(sys.executable)
    res = run(sys.executable, '-c', 'import sys; sys.path.insert(0, sys.argv[1]); '
              'from benchmarks import bench_peers as b; print(b.resolve_python(sys.argv[2]))',
              Path(bench_peers.__file__).resolve().parents[1], 'venv/bin/python', cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == str(link / 'python')
    res = run(sys.executable, '-c', 'import sys; sys.path.insert(0, sys.argv[1]); '
              'from benchmarks import bench_peers as b; b.resolve_python(sys.argv[2])',
              Path(bench_peers.__file__).resolve().parents[1], 'nope/bin/python', cwd=tmp_path)
    assert res.returncode != 0 and 'nope/bin/python' in res.stderr


# --------------------------------------------------------------------------------------------
# issue 21, item 10: `plot` on files that are not simulate outputs

def _columns(n=64, **over):
    t = np.linspace(0.0, 0.1, n)
    cols = {'t': t, 'angle': 2 * np.pi * 30 * t, 'speed_rpm': np.full(n, 1800.0)}
    for name in ('xA', 'yA', 'xO1', 'yO1', 'thx1', 'thy1', 'xO2', 'yO2', 'thx2', 'thy2', 'xB',
                 'yB'):
        cols[name] = 1e-6 * np.sin(2 * np.pi * 30 * t)
    cols.update(over)
    return cols


@pytest.mark.parametrize('case, make, words', [
    ('0-byte', lambda p: p.write_bytes(b''), ['empty file (0 bytes)']),
    ('not-a-zip', lambda p: p.write_bytes(b'PK\x03\x04garbage'), ['not a readable .npz']),
    ('string-time', lambda p: np.savez(p, **_columns(t=np.array(['a'] * 64))),
     ["column 't' is not numeric"]),
    ('unequal-lengths', lambda p: np.savez(p, **_columns(xA=np.zeros(10))),
     ["column 'xA' has 10 values, t has 64"]),
    ('2-D-time', lambda p: np.savez(p, **_columns(t=np.zeros((8, 8)))),
     ["column 't' has shape (8, 8)"]),
    ('2-D-signal', lambda p: np.savez(p, **_columns(yB=np.zeros((64, 2)))),
     ["column 'yB' has shape (64, 2)"]),
    ('time-not-increasing', lambda p: np.savez(p, **_columns(t=np.zeros(64))),
     ['t must be finite and increasing']),
    ('single-npy', lambda p: np.save(open(p, 'wb'), np.zeros(3)), ['single .npy array']),
], ids=lambda v: v if isinstance(v, str) else '')
def test_plot_refuses_files_that_are_not_simulate_outputs_in_one_line(case, make, words,
                                                                      tmp_path, capsys):
    """In process (the command's own ``main``: exit code, stderr, no exception escapes)."""
    from rod_rotor_sim.cli import plot
    path = tmp_path / 'bad.npz'
    make(path)
    rc = plot.main([str(path), '--kind', 'trend', '--out', str(tmp_path / 'out')])
    err = capsys.readouterr().err
    one_clear_line(subprocess.CompletedProcess([], rc, '', err), str(path), *words)
    assert not list(tmp_path.glob('out/*.png'))


def test_plot_of_a_0_byte_npz_and_bad_csv_tables_through_the_cli(tmp_path):
    exe = console_script('rod-rotor-sim')
    empty = tmp_path / 'empty.npz'
    empty.write_bytes(b'')
    one_clear_line(run(exe, 'plot', empty, '--kind', 'trend', '--out', tmp_path),
                   str(empty), 'empty file')
    for text in ('', 't,xA\n', 't,xA\n1,2\nx,y\n'):
        path = tmp_path / 'bad.csv'
        path.write_text(text)
        res = run(exe, 'plot', path, '--kind', 'orbit', '--out', tmp_path, timeout=120)
        one_clear_line(res, str(path))


if __name__ == '__main__':
    sys.exit(pytest.main([__file__, '-q', *sys.argv[1:]]))
