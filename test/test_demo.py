"""The main job, short: simulator + analyzer + recorder, scripted changes, summary from the file."""
from __future__ import annotations

import re
import subprocess

import pytest

from conftest import console_script
from rod_rotor_sim.tools.mcap_io import McapLog

pytestmark = pytest.mark.ros


def test_demo_short_session_summary_comes_from_a_complete_log(ros_env, tmp_path):
    out = tmp_path / 'demo'
    res = subprocess.run([console_script('rod-rotor-sim'), 'demo', '--out', str(out),
                          '--duration', '6', '--speeds', '2141.8,4283.6'],
                         capture_output=True, text=True, timeout=400)
    text = res.stdout
    assert res.returncode == 0, text + res.stderr
    assert 'Traceback' not in res.stderr
    assert 'finished, intact' in text
    # every per-topic count printed is what an independent pass over the file finds
    log = McapLog(out / 'demo.mcap')
    counts = {}
    for ch, _, _ in log.messages():
        counts[ch.topic] = counts.get(ch.topic, 0) + 1
    printed = dict((m.group(1), int(m.group(2))) for m in re.finditer(
        r'^\s+(/\S+)\s+\S+/msg/\S+\s+(\d+)\s+[\d.]+$', text, re.M))
    assert printed and all(counts.get(t, 0) == n for t, n in printed.items())
    for topic in ('/rotor/bearing_a/displacement', '/rotor/waveform', '/rotor/keyphasor',
                  '/rotor/speed', '/parameter_events'):
        assert counts.get(topic, 0) > 0, topic
    assert 'speed_rpm = 4283.6' in text and 'contact.kb = ' in text
    assert 'motion class per plateau' in text
    pngs = re.findall(r'^\s+(\S+\.png)$', text, re.M)
    assert pngs and all((out / 'plots').joinpath(p.rsplit('/', 1)[-1]).exists() for p in pngs)
