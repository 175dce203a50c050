"""Cross-process: the simulator started with no arguments survives the whole speed range, and
a divergence (forced) followed by ``reset`` resumes publishing quickly (issue 13).

Rates are checked in simulation time (stamps); the one wall-clock number (time from the reset
answer to the next probe sample) is the issue's contract of 1 s and is printed.
"""
from __future__ import annotations

import signal
import sys
import textwrap
import time

import pytest
from conftest import console_script
from test_nodes import STARTUP_S, Collector, assert_clean_exit, key_intervals, stamp_s

pytestmark = pytest.mark.ros

TARGET = '/rotor/rotor_simulator'
PROBES = '/rotor/bearing_a/probes'


def probe_gaps(msgs):
    st = [stamp_s(m.header.stamp) for m in msgs]
    return st, [b - a for a, b in zip(st, st[1:])]


def integration_levels(col):
    return [(st.level, st.message) for arr in col.msgs['/diagnostics'] for st in arr.status
            if st.name == f'{TARGET}: integration']


def test_simulator_with_no_arguments_survives_0_to_20000_to_2141_rpm(spawn, rclpy_context):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import Vector3Stamped
    from sensor_msgs.msg import TimeReference

    sim = spawn(console_script('simulator'))          # no arguments at all: shipped defaults
    col = Collector(rclpy_context, sim)
    col.sub(Vector3Stamped, PROBES)
    col.sub(TimeReference, '/rotor/keyphasor')
    col.sub(DiagnosticArray, '/diagnostics')
    probes, keys = col.msgs[PROBES], col.msgs['/rotor/keyphasor']
    col.wait(lambda: len(probes) > 50, STARTUP_S, 'first probe samples')
    assert col.get_param(TARGET, 'bearing.model') == 'fast', 'the accurate film by default'

    phases = {}
    for rpm, hold_s in ((0.0, 0.6), (20000.0, 0.6), (2141.8, 0.6)):
        res = col.set_params(TARGET, speed_rpm=rpm)
        assert res.successful, res.reason
        t_set = stamp_s(probes[-1].header.stamp)
        n_keys = len(keys)
        col.wait(lambda: stamp_s(probes[-1].header.stamp) > t_set + hold_s, 120.0,
                 f'{hold_s} s of simulation at {rpm:g} rpm')
        phases[rpm] = (t_set, len(keys) - n_keys)
    st, gaps = probe_gaps(probes)
    assert all(abs(g - 1e-3) < 1e-6 for g in gaps), \
        f'probe stream at 1 kHz throughout, none lost ({min(gaps)}..{max(gaps)} s)'
    # the shaft really turned at 20000 rpm and 2141.8 rpm (one keyphasor per revolution)
    assert phases[20000.0][1] >= 0.5 * 0.6 * 20000 / 60
    assert phases[2141.8][1] >= 10
    t, revs = key_intervals(keys)
    assert revs == list(range(revs[0], revs[0] + len(revs))), 'no revolution lost'
    assert abs((t[-1] - t[-2]) - 60.0 / 2141.8) < 1e-6
    levels = integration_levels(col)
    assert levels and all(lv != DiagnosticStatus.ERROR for lv, _ in levels), levels
    assert sim.proc.poll() is None
    print(f'probe samples {len(st)} over {st[-1] - st[0]:.2f} s of simulation, '
          f'keyphasors at 20000 rpm: {phases[20000.0][1]}')
    assert_clean_exit(sim, signal.SIGINT)


WRAPPER = textwrap.dedent('''
    import os, sys
    from rod_rotor_sim.rotor import simulation as S
    flag = sys.argv[1]
    advance = S.Simulation.advance

    def forced(self, n):
        # a fault injected from outside: every core diverges while the flag file exists
        if os.path.exists(flag):
            raise S.SimulationDiverged('forced divergence (test)', self.time, self.state[0])
        return advance(self, n)

    S.Simulation.advance = forced
    from rod_rotor_sim.nodes.simulator import main
    sys.exit(main(['simulator'] + sys.argv[2:]))
''')


def test_forced_divergence_pauses_with_error_and_reset_resumes_within_1_s(
        spawn, rclpy_context, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import Vector3Stamped
    from std_srvs.srv import Trigger

    flag = tmp_path / 'diverge'
    script = tmp_path / 'forced_simulator.py'
    script.write_text(WRAPPER)
    sim = spawn(sys.executable, str(script), str(flag), '--ros-args', '-p',
                'diagnostics_period_s:=0.2')
    col = Collector(rclpy_context, sim)
    col.sub(Vector3Stamped, PROBES)
    col.sub(DiagnosticArray, '/diagnostics')
    probes = col.msgs[PROBES]
    col.wait(lambda: len(probes) > 200, STARTUP_S, 'first probe samples')

    flag.write_text('')
    col.wait(lambda: any(lv == DiagnosticStatus.ERROR for lv, _ in integration_levels(col)),
             30.0, 'ERROR on /diagnostics after the forced divergence')
    n_paused = len(probes)
    t_paused = stamp_s(probes[-1].header.stamp)
    flag.unlink()

    client = col.node.create_client(Trigger, f'{TARGET}/reset')
    assert client.wait_for_service(timeout_sec=30.0)
    future = client.call_async(Trigger.Request())
    col.wait(future.done, 30.0, 'reset response')
    t_answer = time.monotonic()
    res = future.result()
    assert res.success and 'last good state' in res.message, res.message
    col.wait(lambda: len(probes) > n_paused + 10, 10.0, 'publishing after the reset')
    resumed_s = time.monotonic() - t_answer
    print(f'publishing resumed {resumed_s:.3f} s after the reset answer: {res.message}')
    assert resumed_s < 1.0
    st, gaps = probe_gaps(probes)
    assert all(abs(g - 1e-3) < 1e-6 for g in gaps), 'stamps continuous across the reset'
    assert st[n_paused] == pytest.approx(t_paused + 1e-3, abs=1e-6)
    assert_clean_exit(sim, signal.SIGINT)
