"""The main job, accelerated: simulator + analyzer + recorder, the default scripted session (wbar
1.0 -> ramp -> wbar 1.6, contact.kb halved) at real-time factor 3, summary from the file.
"""
from __future__ import annotations

import re
import subprocess

import pytest

from conftest import console_script
from rod_rotor_sim.recording import McapLog

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module')
def demo_run(ros_env, tmp_path_factory):
    out = tmp_path_factory.mktemp('demo') / 'demo'
    # the default schedule in simulation time (holds are measured on the speed topic's stamps),
    # run 2x faster than real time with a 100 Hz sample grid so the recorder stays light (at 3x
    # the analyzer needed ~100 % of a core: in a CI run on the VM's slow minutes, beside the
    # other xdist worker, it missed 973 of 2572 blocks and the first plateau had no settled
    # report, 2026-12-21)
    res = subprocess.run([console_script('rod-rotor-sim'), 'demo', '--out', str(out),
                          '--sim-arg', 'real_time_factor:=2', '--sim-arg', 'publish_rate_hz:=100'],
                         capture_output=True, text=True, timeout=600)
    return out, res


def test_demo_finishes_and_the_printed_counts_are_the_files(demo_run):
    out, res = demo_run
    text = res.stdout
    assert res.returncode == 0, text + res.stderr
    assert 'Traceback' not in res.stderr
    assert 'finished, intact' in text and 'rosbag2 metadata yes' in text
    log = McapLog(out / 'demo.mcap')
    counts = {}
    for ch, _, _ in log.messages():
        counts[ch.topic] = counts.get(ch.topic, 0) + 1
    assert log.scan.complete and not log.scan.problems
    rows = {m.group(1): (int(m.group(2)), float(m.group(3))) for m in re.finditer(
        r'^\s+(/\S+)\s+\S+/msg/\S+\s+(\d+)\s+([\d.]+)$', text, re.M)}
    assert rows and {t: n for t, (n, _) in rows.items()} == counts
    expected = ['/clock', '/diagnostics', '/parameter_events', '/rotor/speed',
                '/rotor/keyphasor', '/rotor/waveform', '/rotor/analysis/poincare']
    expected += [f'/rotor/{s}/displacement' for s in ('bearing_a', 'bearing_b', 'disk_1',
                                                      'disk_2')]
    expected += ['/rotor/bearing_a/probes', '/rotor/bearing_b/probes', '/rotor/disk_1/swing',
                 '/rotor/disk_2/swing']
    expected += [f'/rotor/analysis/{s}/{k}' for s in ('bearing_a', 'bearing_b', 'disk_1',
                                                      'disk_2') for k in ('spectrum', 'orders')]
    for topic in expected:
        assert counts.get(topic, 0) > 10, topic
    # rates (log time) are plausible relative to each other: 100 Hz grid vs 50 Hz speed, one
    # keyphasor and one waveform block per revolution, 4 Poincare points per revolution
    r = {t: hz for t, (_, hz) in rows.items()}
    for topic in expected[7:15]:
        assert r[topic] / r['/rotor/speed'] == pytest.approx(2.0, rel=0.1), topic
    assert r['/rotor/keyphasor'] == pytest.approx(r['/rotor/waveform'], rel=0.05)
    # 4 Poincare points per revolution the analyzer processed (at 2x real time on a shared
    # 2-core machine it may miss blocks; it counts them as gaps and the summary prints them)
    m = re.search(r'analyzer input: (\d+) waveform blocks analysed \((\d+) recorded, the file '
                  r'from revolution (\d+) on\), (\d+) gaps', text)
    assert m and int(m.group(2)) == counts['/rotor/waveform']
    analysed, first_rev = int(m.group(1)), int(m.group(3))
    # the simulator waits for the recorder's match (wait_for_subscribers:=1), so the file starts
    # at revolution 1; a block analysed but not recorded (a topic matched a moment later than
    # the others) is allowed for, one
    assert first_rev <= 2
    assert 0.5 * counts['/rotor/waveform'] < analysed <= counts['/rotor/waveform'] + first_rev
    assert counts['/rotor/analysis/poincare'] == pytest.approx(4 * analysed, rel=0.05)
    assert r['/rotor/speed'] > 60.0          # 50 Hz of simulation time at a factor > 1.2


def test_demo_summary_shows_the_session(demo_run):
    out, res = demo_run
    text = res.stdout
    assert 'bearing.model = fast' in text
    # nothing lost: publish grid, revolution numbers and waveform blocks are gap-free
    assert len(re.findall(r'displacement: \d+ samples, grid 100 Hz, 0 missing', text)) == 4
    assert re.search(r'/rotor/keyphasor: revolutions \d+\.\.\d+, 0 gaps', text)
    assert re.search(r'/rotor/waveform: \d+ blocks, \d+ samples, 0 gaps', text)
    changes = text.split('parameter changes seen')[1].split('plateaus')[0]
    assert 'speed_ramp_rpm_per_s = 300' in changes
    assert 'speed_rpm = 3427' in changes
    assert 'contact.kb = 8.43e+06' in changes
    plats = re.findall(r'^\s+\[(\d)\] ([\d.]+) rpm .*?\n\s+motion: (.*)$', text, re.M)
    assert [(n, rpm) for n, rpm, _ in plats] == [('1', '2141.8'), ('2', '3427.0'),
                                                 ('3', '3427.0')], text
    assert 'no settled report' not in text
    # the physics of the schedule: synchronous below the threshold, half-frequency whip above
    assert plats[0][2].startswith('period-1 at all 4 stations, dominant order 1.00')
    for _, _, motion in plats[1:]:
        assert 'dominant order 0.50' in motion or '(0.50X)' in motion, motion
    assert re.search(r'sub-synchronous whirl: bearing_a 0\.5X .* at sim [\d.]+ s, 3427 rpm',
                     text)
    pngs = re.findall(r'^\s+(\S+\.png)$', text, re.M)
    assert len(pngs) == 4 and all((out / 'plots').joinpath(p.rsplit('/', 1)[-1]).stat().st_size
                                  > 10_000 for p in pngs)
