"""ROS plumbing of the nodes as pure functions: descriptors from SCHEMA, validation,
resampling, keyphasor interpolation, pacing.
"""
import math

import numpy as np
import pytest

from rod_rotor_sim.nodes import ros_params as RP
from rod_rotor_sim.nodes.timing import KeyphasorDetector, Pacer, Resampler, WaveformResampler
from rod_rotor_sim.params import SCHEMA, load_config


def test_descriptors_carry_range_unit_and_read_only():
    from rcl_interfaces.msg import ParameterType
    d = RP.descriptor(SCHEMA['contact.kb'])
    assert d.type == ParameterType.PARAMETER_DOUBLE and not d.read_only
    assert d.floating_point_range[0].from_value == 0.0
    assert d.floating_point_range[0].to_value == 1e12
    assert '[N/m]' in d.description
    d = RP.descriptor(SCHEMA['integration.steps_per_rev'])
    assert d.type == ParameterType.PARAMETER_INTEGER and d.read_only
    assert (d.integer_range[0].from_value, d.integer_range[0].to_value) == (8, 100000)
    d = RP.descriptor(SCHEMA['bearing.model'])
    assert d.type == ParameterType.PARAMETER_STRING and 'fdm' in d.additional_constraints
    assert RP.descriptor(RP.SIMULATOR_SCHEMA['publish_clock']).type == ParameterType.PARAMETER_BOOL


def test_every_runtime_parameter_of_the_issue_is_runtime_and_fixed_ones_are_not():
    specs = RP.simulator_specs()
    for name in ['speed_rpm', 'speed_ramp_rpm_per_s', 'contact.kb', 'contact.kr',
                 'unbalance.disk_1.eccentricity', 'unbalance.disk_2.phase_deg',
                 'probes.noise_v', 'real_time_factor', 'publish_rate_hz']:
        assert specs[name].runtime, name
    for name in ['config_file', 'bearing.model', 'integration.integrator',
                 'integration.steps_per_rev']:
        assert not specs[name].runtime, name


@pytest.mark.parametrize('changes, reason', [
    ({'speed_rpm': -5.0}, 'below the minimum'),
    ({'speed_rpm': float('nan')}, 'not finite'),
    ({'contact.kr': float('inf')}, 'not finite'),
    ({'contact.kb': 'stiff'}, 'expected a number'),
    ({'speed_rpm': 1e9}, 'above the maximum'),
    ({'integration.steps_per_rev': 512}, 'fixed at start'),
    ({'bearing.model': 'fdm'}, 'fixed at start'),
    ({'no.such': 1.0}, 'unknown parameter'),
])
def test_invalid_changes_are_rejected_with_a_reason(changes, reason):
    current = {**{k: s.default for k, s in RP.SIMULATOR_SCHEMA.items()},
               **load_config().values}
    coerced, why = RP.validate_changes(RP.simulator_specs(), current, changes)
    assert coerced == {} and reason in why


def test_valid_changes_are_coerced():
    current = {**{k: s.default for k, s in RP.SIMULATOR_SCHEMA.items()},
               **load_config().values}
    coerced, why = RP.validate_changes(RP.simulator_specs(), current,
                                       {'speed_rpm': 3000, 'contact.kr': 1e14,
                                        'use_sim_time': False})
    assert why == '' and coerced == {'speed_rpm': 3000.0, 'contact.kr': 1e14}
    assert isinstance(coerced['speed_rpm'], float)


def test_parameter_table_is_generated_for_every_parameter():
    text = RP.parameter_tables()
    for name in list(SCHEMA) + list(RP.SIMULATOR_SCHEMA) + list(RP.ANALYZER_SCHEMA):
        assert f'`{name}`' in text, name
    assert 'Kb = kb c/(m g) = 0.73' in text


def test_resampler_interpolates_across_blocks_onto_a_fixed_grid():
    rs = Resampler(1000.0)
    t = np.cumsum(np.full(3000, 1 / 9137.0))      # irregular w.r.t. the grid
    t = np.concatenate(([0.0], t))
    y = np.column_stack((np.sin(40 * t), t))
    got_t, got_y = [], []
    for lo in range(0, len(t), 257):               # blocks of arbitrary size
        gt, gy = rs.push(t[lo:lo + 257], y[lo:lo + 257])
        got_t.append(gt)
        got_y.append(gy)
    gt, gy = np.concatenate(got_t), np.vstack(got_y)
    assert np.allclose(np.diff(gt), 1e-3) and gt[0] == 0.0
    assert len(gt) == math.floor(t[-1] * 1000) + 1          # none missing, none duplicated
    np.testing.assert_allclose(gy[:, 1], gt, atol=1e-12)     # linear channel exact
    np.testing.assert_allclose(gy[:, 0], np.sin(40 * gt), atol=1e-4)


def test_resampler_rate_change_continues_from_the_next_grid_time():
    rs = Resampler(1000.0)
    t = np.linspace(0, 0.01, 101)
    gt, _ = rs.push(t, t[:, None])
    rs.set_rate(250.0)
    gt2, _ = rs.push(t + 0.01 + 1e-4, (t + 0.01)[:, None])
    assert gt2[0] == pytest.approx(gt[-1] + 1e-3) and np.allclose(np.diff(gt2), 4e-3)


def test_keyphasor_crossings_are_interpolated_and_numbered():
    kp = KeyphasorDetector(mark_rad=math.radians(90))
    omega = 2 * math.pi * 37.0                       # 37 rev/s
    t = np.arange(0, 0.5, 1 / 9472.0)
    out = []
    for lo in range(0, len(t), 100):
        out += kp.push(t[lo:lo + 100], omega * t[lo:lo + 100])
    times = np.array([o[0] for o in out])
    revs = [o[1] for o in out]
    expected = (math.radians(90) + 2 * math.pi * np.arange(len(times))) / omega
    np.testing.assert_allclose(times, expected, atol=1e-12)
    assert revs == list(range(len(times))) and len(times) == 19


def test_keyphasor_gives_the_same_crossings_however_the_samples_are_split():
    """The crossings (times to the bit, numbers) of one push of every sample are those of the
    same samples pushed in pieces of any size (one sample, a crossing at a seam) and with
    steps longer than a revolution (several crossings per step).
    """
    t = np.linspace(0.0, 1.0, 2001)
    for angle in (2 * math.pi * 37.3 * t ** 1.1 + 0.3,         # ~20 samples per revolution
                  2 * math.pi * 2300.0 * t):                   # > 1 revolution per sample
        whole = KeyphasorDetector(0.5).push(t, angle)
        kp, parts = KeyphasorDetector(0.5), []
        for piece in np.split(np.arange(len(t)), [1, 2, 3, 50, 51, 900, 1500]):
            parts += kp.push(t[piece], angle[piece])
        revs = [n for _, n in whole]
        assert parts == whole and revs == list(range(revs[0], revs[0] + len(revs)))
        assert len(whole) > 30


def test_keyphasor_through_a_speed_step_keeps_angle_continuity():
    kp = KeyphasorDetector()
    t1 = np.linspace(0, 1, 1001)
    a1 = 2 * math.pi * 10 * t1
    t2 = 1 + np.linspace(0.001, 1, 1000)
    a2 = a1[-1] + 2 * math.pi * 20 * (t2 - 1)
    out = kp.push(t1, a1) + kp.push(t2, a2)
    dt = np.diff([o[0] for o in out])
    assert dt[:9] == pytest.approx(0.1) and dt[-5:] == pytest.approx(0.05)


def test_pacer_targets_wall_time_times_factor_and_reports_slips():
    p = Pacer(2.0, wall=100.0, sim=5.0, max_lag_wall=0.5)
    assert p.target(101.0) == pytest.approx(7.0)
    s = p.update(101.0, 7.0)
    assert not s.behind and s.achieved == pytest.approx(2.0)
    s = p.update(102.0, 7.5)                   # fell 1.5 s sim (0.75 s wall) behind: slip
    assert s.slips == 1 and s.slipped_s == pytest.approx(1.5)
    assert p.target(102.0) == pytest.approx(7.5)
    s = p.update(103.0, 8.0)
    assert s.behind and s.achieved < 1.9
    p.set_rtf(0.0, 103.0, 8.0)
    assert p.target(104.0) == math.inf
    with pytest.raises(ValueError):
        p.set_rtf(float('nan'), 0, 0)


@pytest.mark.parametrize('doc_name', ['docs/NODES.md', 'README.md'])
def test_docs_have_the_current_generated_tables(doc_name):
    from pathlib import Path
    doc = (Path(__file__).resolve().parent.parent / doc_name).read_text()
    assert RP.parameter_tables() in doc, \
        f'{doc_name} is stale: python -m rod_rotor_sim.nodes.ros_params --write'


def test_resampler_is_cubic_at_the_coarse_default_step():
    # 64 steps/rev at 35.7 rev/s: ~2.3 integration samples per 1 kHz grid interval, where a
    # linear interpolant is off by 1.2e-3 of the amplitude; the 4-point cubic by ~4e-6
    f = 35.7
    t = np.cumsum(np.full(2000, 1 / (64 * f)))
    y = np.sin(2 * math.pi * f * t)[:, None]
    rs = Resampler(1000.0, t[0])
    got = [rs.push(t[lo:lo + 23], y[lo:lo + 23]) for lo in range(0, len(t), 23)]
    gt = np.concatenate([g[0] for g in got])
    gy = np.vstack([g[1] for g in got])[:, 0]
    exact = np.sin(2 * math.pi * f * gt)
    assert np.abs(np.interp(gt, t, y[:, 0]) - exact).max() > 1e-3      # linear would be
    assert np.abs(gy - exact).max() < 1e-5


def test_waveform_resampler_keeps_256_samples_per_revolution_at_any_step():
    f = 37.0                                           # rev/s
    for spr in (120, 64, 256):
        t = np.arange(1, 40 * spr + 1) / (spr * f)     # 40 revolutions of steps
        y = np.column_stack((np.sin(2 * math.pi * f * t), 2 * math.pi * f * t))
        wr = WaveformResampler(256, spr)
        got = [wr.push(t[lo:lo + 37], y[lo:lo + 37]) for lo in range(0, len(t), 37)]
        tw = np.concatenate([g[0] for g in got])
        yw = np.vstack([g[1] for g in got])
        # 256 per revolution, equally spaced, from the first step on, none missing
        np.testing.assert_allclose(np.diff(tw), 1 / (256 * f), rtol=1e-9)
        assert tw[0] == t[0] and len(tw) == math.floor(256 * (40 * spr - 1) / spr + 1e-9) + 1
        np.testing.assert_allclose(yw[:, 1], 2 * math.pi * f * tw, atol=1e-9)    # exact
        assert np.abs(yw[:, 0] - np.sin(2 * math.pi * f * tw)).max() < 5e-5 * (256 / spr) ** 4
    # a retry's finer step: the grid continues without a seam
    wr = WaveformResampler(256, 120)
    t1 = np.arange(1, 121) / (120 * f)
    a, _ = wr.push(t1, t1[:, None])
    wr.set_steps_per_rev(240)
    t2 = t1[-1] + np.arange(1, 241) / (240 * f)
    b, _ = wr.push(t2, t2[:, None])
    np.testing.assert_allclose(np.diff(np.concatenate((a, b))), 1 / (256 * f), rtol=1e-9)


def test_the_simulator_names_its_writer_profile_unless_the_user_names_one(monkeypatch, tmp_path):
    """The simulator's main gives Fast DDS a default writer profile with the 20 ms heartbeat
    (written once, whole) unless a profiles file is named already; none where nothing is
    writable.
    """
    import os
    import tempfile
    import xml.etree.ElementTree as ET

    from rod_rotor_sim.nodes import simulator as S
    for name in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE'):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path))
    path = S.use_writer_profile()
    assert path and os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] == path
    period = ET.parse(path).getroot().find('.//{*}heartbeatPeriod')
    sec, nsec = (int(period.find(f'{{*}}{k}').text) for k in ('sec', 'nanosec'))
    assert sec + 1e-9 * nsec == S.WRITER_HEARTBEAT_S == 0.02
    assert S.use_writer_profile() is None                     # now named: left alone
    monkeypatch.delenv('FASTRTPS_DEFAULT_PROFILES_FILE')
    assert S.use_writer_profile() == path and len(list(tmp_path.rglob('*'))) == 2
    monkeypatch.delenv('FASTRTPS_DEFAULT_PROFILES_FILE')
    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path / 'missing' / 'deeper'))
    assert S.use_writer_profile() is None and 'FASTRTPS_DEFAULT_PROFILES_FILE' not in os.environ


def test_resamplers_take_a_first_block_of_one_sample():
    """The node's first tick integrates one step: a block of one sample gives that sample on
    a grid point (the compiled stencil needs two: the one-sample case is its own).
    """
    tj, yw = WaveformResampler(256, 120).push(np.array([0.0]), np.array([[1.0, 2.0, 3.0]]))
    assert tj.tolist() == [0.0] and yw.tolist() == [[1.0, 2.0, 3.0]]
    tg, yg = Resampler(1000.0).push(np.array([0.0]), np.array([[5.0, -6.0]]))
    assert tg.tolist() == [0.0] and yg.tolist() == [[5.0, -6.0]]


def test_the_namespace_lock_names_its_holder_and_dies_with_it(monkeypatch, tmp_path):
    """One simulator per namespace and domain on this host, decided by a lock file: another
    process sees the holder's pid; a killed holder frees it; other domains and namespaces and
    the holder's own process are not refused.
    """
    import os
    import signal
    import subprocess
    import sys
    import tempfile

    from rod_rotor_sim.nodes import isolation
    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path))
    holder = subprocess.Popen([sys.executable, '-c', (
        'import sys, tempfile, time; tempfile.tempdir = sys.argv[1]\n'
        'from rod_rotor_sim.nodes.isolation import claim_simulator_namespace as c\n'
        'fh, who = c(7, "/rig"); print("held" if fh else who, flush=True); time.sleep(60)'),
        str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == 'held'
        assert isolation.claim_simulator_namespace(7, '/rig') == (None, holder.pid)
        fh, who = isolation.claim_simulator_namespace(8, '/rig')          # another domain
        assert fh is not None and who is None
        fh2, who2 = isolation.claim_simulator_namespace(7, '/rig/b')      # another namespace
        assert fh2 is not None and who2 is None
        assert isolation.claim_simulator_namespace(7, '/rig/b') == (None, None)   # this process's
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    fh3, who3 = isolation.claim_simulator_namespace(7, '/rig')
    assert fh3 is not None and who3 is None and os.path.exists(fh3.name)
    for f in (fh, fh2, fh3):
        f.close()


def test_a_signal_during_the_tick_loop_only_sets_its_stop_event():
    """SIGINT/SIGTERM while the simulator's tick loop runs: the stop event, no
    KeyboardInterrupt wherever the main thread is (one inside Event.wait broke its lock:
    a traceback and exit code 1); the former handlers come back afterwards.
    """
    import os
    import signal
    import threading
    import time

    from rod_rotor_sim.nodes.simulator import _stop_on_signals
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for sig in (signal.SIGINT, signal.SIGTERM):
        stop = threading.Event()
        restore = _stop_on_signals(stop)
        try:
            os.kill(os.getpid(), sig)
            deadline = time.monotonic() + 5
            while not stop.is_set() and time.monotonic() < deadline:
                stop.wait(0.01)           # where the loop sleeps between its ticks
        finally:
            restore()
        assert stop.is_set()
    assert {s: signal.getsignal(s) for s in before} == before
