"""The offline engine's start-up split over two cores and its fast exit (issue 18): the static
equilibrium computed in the analyzer child gives the core the very state it computes itself;
the child's ``first()`` answer comes before its results and an error in it is the caller's
RuntimeError; ``rod-rotor-sim scenario run --offline`` skips the interpreter's teardown only
when nothing else could need it.
"""
from __future__ import annotations

import argparse
import multiprocessing as mp
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from rod_rotor_sim.analysis import stream as S

from test_analysis_stream import rotor_blocks, values  # noqa: F401  (the module's fixture)

fork_only = pytest.mark.skipif('fork' not in mp.get_all_start_methods(),
                               reason='the offline engine forks its analyzer child')


def _demo_values(**over):
    from rod_rotor_sim.scenario.offline import OfflineBackend
    from rod_rotor_sim.scenario.timeline import load_scenario
    _specs, vals = OfflineBackend(load_scenario('demo'), 'unused.mcap')._values()
    vals.update(over)
    return vals


def test_a_core_given_the_static_equilibrium_runs_exactly_as_one_that_computes_it():
    from rod_rotor_sim.nodes.sim_core import SimulatorCore
    vals = _demo_values()
    own = SimulatorCore(vals)
    q = SimulatorCore.static_equilibrium(vals)
    given = SimulatorCore(vals, static_q=q)
    # at rest at the equilibrium (a journal below its centre: y > 0 is down), not centred
    assert np.abs(q).max() > 0.05 and np.all(given.sim.state[1] == 0.0)
    for a, b in zip(own.sim.state_T, given.sim.state_T):
        np.testing.assert_array_equal(a, b)
    n = 2 * int(vals['integration.steps_per_rev'])
    oa, ob = own.advance(n), given.advance(n)
    np.testing.assert_array_equal(oa.grid, ob.grid)
    for s in oa.volts:
        np.testing.assert_array_equal(oa.volts[s], ob.volts[s])
    # None (no equilibrium found elsewhere): the core's own fallback, the centred journals
    centred = SimulatorCore(vals, static_q=None)
    assert not np.any(centred.sim.state_T[0])


@fork_only
def test_the_childs_first_answer_comes_first_and_its_results_are_unchanged(
        rotor_blocks):                                          # noqa: F811
    probes, blocks = rotor_blocks[1], rotor_blocks[0][:12]
    ref = S.StreamAnalyzer(values(), timing=False)
    want = [r for b, (t, v) in probes.items() for r in ref.push_probes(b, t, v)]
    want += ref.push_waveforms(blocks)
    with S.AnalyzerProcess(values(), start='fork', first=lambda: np.arange(3.0)) as ap:
        ap.push(probes, blocks)         # sent before the first answer is read
        np.testing.assert_array_equal(ap.first_result(), [0.0, 1.0, 2.0])
        with pytest.raises(RuntimeError, match='no first'):
            ap.first_result()
        got = ap.results()
    assert [type(r) for r in got] == [type(r) for r in want] and len(want) > 10
    assert repr(got) == repr(want)


@fork_only
def test_an_error_in_the_childs_first_is_raised_and_the_child_still_analyses(
        rotor_blocks):                                          # noqa: F811
    probes, blocks = rotor_blocks[1], rotor_blocks[0][:12]

    def fails():
        raise ValueError('no equilibrium here')
    with S.AnalyzerProcess(values(), start='fork', first=fails) as ap:
        with pytest.raises(RuntimeError, match='ValueError: no equilibrium here'):
            ap.first_result()
        ap.push(probes, blocks)
        assert ap.results()
    # an answer never read is skipped by results() and close()
    ap = S.AnalyzerProcess(values(), start='fork', first=lambda: 'unread')
    ap.push(probes, blocks)
    assert ap.results() and ap.close() == []


def test_only_an_offline_scenario_run_exits_without_the_teardown():
    from rod_rotor_sim.cli import scenario
    ns = argparse.Namespace
    assert scenario.exit_at_once(ns(scenario_command='run', offline=True))
    assert not scenario.exit_at_once(ns(scenario_command='run', offline=False))
    assert not scenario.exit_at_once(ns(scenario_command='list'))


@pytest.mark.parametrize('thread, code', [(False, 3), (True, 0)])
def test_the_fast_exit_flushes_and_waits_for_nothing_else(thread, code):
    # a thread still alive (here a non-daemon one that ends soon): the usual exit, which
    # joins it -- its line is printed; else os._exit(3) with the buffered output flushed
    script = textwrap.dedent(f"""
        import sys, threading, time
        from rod_rotor_sim.cli import _exit_at_once
        if {thread}:
            threading.Thread(target=lambda: (time.sleep(0.3), print('thread done'))).start()
        print('buffered', end='')
        sys.stderr.write('err')
        _exit_at_once(3)
        print(' returned')
    """)
    res = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == code, res.stderr
    assert res.stderr == 'err'
    assert res.stdout == ('buffered returned\nthread done\n' if thread else 'buffered')


@fork_only
def test_analyzer_child_and_one_process_write_the_same_recording(tmp_path):
    # the child analyses and encodes, this process runs the alarm monitor on the trend
    # points it hands back: every topic has the one-process run's messages (decoded: rclpy's
    # serializer leaves CDR padding unset) in the same order, alarms included (their log
    # times differ by design: the child's results are collected one batch later)
    from rod_rotor_sim.scenario import engine
    from rod_rotor_sim.scenario.offline import OfflineBackend
    from rod_rotor_sim.scenario.timeline import load_scenario

    from test_scenario_engine import SCENARIO, _messages, _rclpy_repr
    path = tmp_path / 'equiv.yaml'
    path.write_text(textwrap.dedent(SCENARIO).replace('hold_s: 5', 'hold_s: 2'))
    sc = load_scenario(path)
    got = {}
    for parallel in (True, False):
        mcap = tmp_path / f'{parallel}.mcap'
        b = OfflineBackend(sc, mcap, log=lambda m: None, parallel=parallel)
        b.start()
        engine.play(b, sc, log=lambda m: None)
        b.stop()
        per_topic: dict = {}
        for t, _lt, m, raw, ty in _messages(mcap):
            # (/diagnostics: the simulator's, the analyzer's and the monitor's, each in order)
            key = (t, m.status[0].name.split(':')[0]) if t == '/diagnostics' else t
            per_topic.setdefault(key, []).append(_rclpy_repr(ty, raw))
        got[parallel] = per_topic
    a, b = got[True], got[False]
    assert len(a['/rotor/analysis/alarms']) > 10 and len(a['/rotor/analysis/bearing_a/trend'])
    assert sum(map(len, a.values())) > 2000
    assert a.keys() == b.keys()
    for topic in a:
        assert a[topic] == b[topic], topic


def test_the_collector_is_paused_inside_and_what_was_frozen_comes_back():
    import gc
    from rod_rotor_sim._gc import collect_frozen_again, collector_paused
    collect_frozen_again()
    assert gc.isenabled()
    with collector_paused():
        assert not gc.isenabled()
        kept = [[] for _ in range(1000)]        # noqa: F841  alive at the block's end
    assert gc.isenabled() and gc.get_freeze_count() >= 1000
    collect_frozen_again()
    assert gc.get_freeze_count() == 0
    gc.disable()
    try:
        with collector_paused(freeze=False):
            pass
        assert not gc.isenabled() and gc.get_freeze_count() == 0     # the former state
    finally:
        gc.enable()


def test_the_engine_starts_its_rig_with_the_collector_paused_and_unfreezes_after(
        tmp_path, monkeypatch):
    import gc
    from rod_rotor_sim.scenario import engine
    seen = {}

    class Rig:
        def start(self):
            seen['collecting'] = gc.isenabled()
            raise RuntimeError('no rig here')

        def stop(self):
            seen['frozen at stop'] = gc.get_freeze_count()
            return 0

    monkeypatch.setattr(engine, 'make_backend', lambda *a, **k: Rig())
    code = engine.run_scenario('demo', tmp_path / 'out', backend='offline', log=lambda m: None)
    assert code == 1 and seen['collecting'] is False
    assert seen['frozen at stop'] > 0               # the start-up's objects, frozen
    assert gc.isenabled() and gc.get_freeze_count() == 0


def test_a_first_offline_run_says_it_compiles_before_the_silent_wait(tmp_path, monkeypatch):
    from rod_rotor_sim.scenario import live
    from rod_rotor_sim.scenario.offline import OfflineBackend
    from rod_rotor_sim.scenario.timeline import load_scenario

    class Said(Exception):
        pass

    def log(text):
        if 'compiling the simulator kernels' in text:
            raise Said(text)            # (the start goes no further: nothing to compile here)
    monkeypatch.setattr(live, 'kernels_cached', lambda *a, **k: False)
    backend = OfflineBackend(load_scenario('demo'), tmp_path / 'demo.mcap', log=log)
    with pytest.raises(Said, match='rod-rotor-sim warmup'):
        backend.start()


def test_offline_applies_the_node_settings_of_a_config_as_the_live_node_and_names_the_unknown(
        tmp_path):
    from rod_rotor_sim.scenario.offline import OfflineBackend
    from rod_rotor_sim.scenario.timeline import scenario_from_doc
    cfg = tmp_path / 'node.yaml'
    cfg.write_text('/**/rotor_simulator:\n  ros__parameters:\n    publish_rate_hz: 500.0\n'
                   '    disk_1.mass: 20.0\n    disk.mass: 3.0\n')
    sc = scenario_from_doc({'scenario': {'name': 'rate', 'config': str(cfg),
                                         'phases': [{'label': 'x', 'hold_s': 1.0}]}},
                           tmp_path / 'rate.yaml')
    said = []
    _specs, vals = OfflineBackend(sc, tmp_path / 'x.mcap', log=said.append)._values()
    assert vals['publish_rate_hz'] == 500.0 and vals['disk_1.mass'] == 20.0
    assert 'disk.mass' not in vals
    assert any("'disk.mass' is not a parameter" in s and 'disk_' in s for s in said), said


def test_the_rotor_commands_warn_of_a_config_name_nothing_knows(tmp_path, capsys):
    from rod_rotor_sim.cli import warn_unknown_config_names
    from rod_rotor_sim.params import load_config
    cfg = tmp_path / 'typo.yaml'
    cfg.write_text('/**/rotor_simulator:\n  ros__parameters:\n    contact.kbb: 1.0e7\n'
                   '    publish_rate_hz: 500.0\n')
    warn_unknown_config_names(load_config(cfg), cfg, 'simulate')
    err = capsys.readouterr().err
    assert "'contact.kbb' is not a parameter, ignored; closest known name: 'contact.kb'" in err
    assert 'publish_rate_hz' not in err         # a node setting: known, no warning


def test_a_cold_offline_start_compiles_beside_a_film_warm_up_with_the_scenarios_kernels(
        tmp_path, monkeypatch):
    import subprocess as sp
    from rod_rotor_sim.scenario import live
    from rod_rotor_sim.scenario.offline import OfflineBackend
    from rod_rotor_sim.scenario.timeline import load_scenario
    calls = {}

    class Film:
        returncode = 0

        def __init__(self, cmd, **kw):
            calls['film'] = cmd

        def wait(self):
            return 0

    def warm_up(config, bearing, support, *, faults, progress):
        calls['warm_up'] = (config, bearing, support, faults)
        progress('the step')
        raise RuntimeError('stop here')     # (nothing to compile in this test)
    monkeypatch.setattr(sp, 'Popen', Film)
    monkeypatch.setattr(live, 'warm_up', warm_up)
    monkeypatch.setattr(live, 'kernels_cached', lambda *a, **k: False)
    said = []
    sc = load_scenario('demo')
    backend = OfflineBackend(sc, tmp_path / 'demo.mcap', log=said.append, parallel=True)
    with pytest.raises(RuntimeError, match='stop here'):
        backend.start()
    film = calls['film']
    assert film[film.index('warmup') + 1:film.index('warmup') + 3] == ['--group', 'film']
    plan = live.fault_plan(sc)
    assert film[film.index('--faults') + 1] == plan
    config, bearing, _support, faults = calls['warm_up']
    assert film[film.index('--bearing') + 1] == bearing == 'fast' and faults == plan
    assert film[film.index('--config') + 1] == config
    assert 'scenario: compiled or loaded: the step' in said


@pytest.mark.slow
def test_the_first_offline_run_after_an_install_compiles_and_says_each_stage(tmp_path):
    body = ("scenario:\n  name: cold\n  bearing: fast\n  phases:\n    - label: a\n"
            "      hold_s: 1.0\n")
    (tmp_path / 'cold.yaml').write_text(body)
    env = dict(__import__('os').environ, NUMBA_CACHE_DIR=str(tmp_path / 'numba_cache'))
    res = subprocess.run([sys.executable, '-c', 'import sys; from rod_rotor_sim.cli import '
                          'main; sys.exit(main())', 'scenario', 'run', 'cold.yaml', '--offline',
                          '--no-plots', '--out', 'out'], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    lines = res.stdout.splitlines()
    first = next(i for i, line in enumerate(lines) if 'compiling the simulator kernels' in line)
    up = next(i for i, line in enumerate(lines) if 'rig up after' in line)
    stages = [line for line in lines[first:up] if 'compiled or loaded:' in line]
    assert first < up and len(stages) >= 2, res.stdout[:3000]
    assert 'film warm-up process failed' not in res.stdout
