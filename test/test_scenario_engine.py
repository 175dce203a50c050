"""One scenario engine, two back-ends: the same scenario played on the live rig (processes over
DDS) and offline (one process, simulation time) gives the same physics, and the offline file is
deterministic.  The files are read with the ``mcap`` library's own reader and decoder, not the
project's.
"""
from __future__ import annotations

import subprocess
import textwrap
from collections import Counter

import numpy as np
import pytest

from conftest import console_script

SCENARIO = """\
    scenario:
      name: equiv
      description: a settled 1X response, then a lost balance weight (noisy probes)
      bearing: fast
      simulator:
        speed_rpm: 3000.0
        publish_rate_hz: 100.0
        real_time_factor: 2.0
        probes.noise_v: 0.02
        shaft.damping_beta: 6.0e-5
        unbalance.disk_2.phase_deg: 180.0
      phases:
        - label: baseline
          hold_s: 5
        - label: lost balance weight
          fault: unbalance
          set: {unbalance.disk_1.eccentricity: 1.17e-4}
          hold_s: 5
    """
SAMPLE_TOPICS = ('/rotor/bearing_a/displacement', '/rotor/disk_1/displacement',
                 '/rotor/disk_2/swing', '/rotor/bearing_b/probes')


def _run(path, out, *extra, timeout=600):
    res = subprocess.run([console_script('rod-rotor-sim'), 'scenario', 'run', str(path),
                          '--out', str(out), '--no-plots', *extra],
                         capture_output=True, text=True, timeout=timeout)
    assert 'Traceback' not in res.stderr, res.stderr
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr
    return out / 'equiv.mcap', res.stdout


def _messages(path, topics=None):
    """(topic, log_time, decoded message, raw bytes, type name) in file order, by the mcap
    library.
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(
                topics=list(topics) if topics else None, log_time_order=False):
            yield channel.topic, message.log_time, decoded, message.data, schema.name


_TYPES: dict = {}


def _rclpy_repr(type_name, raw):
    from rclpy.serialization import deserialize_message

    from rod_rotor_sim.nodes.recorder import import_message_type
    if type_name not in _TYPES:
        _TYPES[type_name] = import_message_type(type_name)
    return repr(deserialize_message(raw, _TYPES[type_name]))


def _reserialized(type_name, raw):
    from rclpy.serialization import deserialize_message, serialize_message

    from rod_rotor_sim.nodes.recorder import import_message_type
    return serialize_message(deserialize_message(raw, import_message_type(type_name)))


def _stamp(h):
    return h.stamp.sec * 1_000_000_000 + h.stamp.nanosec


def _samples(path):
    out = {t: {} for t in SAMPLE_TOPICS}
    for topic, _, m, _, _ in _messages(path, SAMPLE_TOPICS):
        out[topic][_stamp(m.header)] = (m.vector.x, m.vector.y, m.vector.z)
    return out


def _labels(path):
    """[(phase, label, start stamp [s])] at each phase change."""
    out = []
    for _, _, m, _, _ in _messages(path, ['/rotor/scenario/label']):
        v = {kv.key: kv.value for kv in m.status[0].values}
        if not out or out[-1][0] != v['phase']:
            out.append((v['phase'], v['label'], _stamp(m.header) * 1e-9))
    return out


def _settled(path, labels):
    """Per phase (second half): the analyzer's majority motion class per station and the last
    1X vector (y probe direction: amplitude [m], phase lag [deg]) per station.
    """
    edges = [(a[2] + 0.5 * (b[2] - a[2]), b[2]) for a, b in zip(labels, labels[1:])]
    classes = [dict() for _ in edges]
    vectors = [dict() for _ in edges]
    for topic, _, m, _, _ in _messages(path, ['/diagnostics'] + [
            f'/rotor/analysis/{s}/orders' for s in ('bearing_a', 'disk_1', 'disk_2')]):
        t = _stamp(m.header) * 1e-9
        for k, (t0, t1) in enumerate(edges):
            if not t0 <= t <= t1:
                continue
            if topic == '/diagnostics':
                for st in m.status:
                    if st.name.endswith(' motion'):
                        station = st.name.rsplit(':', 1)[1].split()[0]
                        motion = {kv.key: kv.value for kv in st.values}['motion']
                        classes[k].setdefault(station, Counter())[motion] += 1
            else:
                v = dict(zip(m.name, zip(m.position, m.velocity)))
                vectors[k][topic.split('/')[-2]] = v['y_1X']
    return [{s: c.most_common(1)[0][0] for s, c in cl.items()} for cl in classes], vectors


@pytest.fixture(scope='module')
def scenario_file(tmp_path_factory):
    p = tmp_path_factory.mktemp('engine') / 'equiv.yaml'
    p.write_text(textwrap.dedent(SCENARIO))
    return p


@pytest.fixture(scope='module')
def offline_runs(scenario_file, tmp_path_factory):
    base = tmp_path_factory.mktemp('offline')
    return [_run(scenario_file, base / f'run{k}', '--offline') for k in (1, 2)]


def test_offline_recordings_are_deterministic(offline_runs):
    (a, text), (b, _) = offline_runs
    # message data: what rclpy decodes (the CDR alignment bytes are unspecified), compared as
    # text so that NaN fields compare equal
    ma = [(t, lt, _rclpy_repr(ty, raw)) for t, lt, _, raw, ty in _messages(a)]
    mb = [(t, lt, _rclpy_repr(ty, raw)) for t, lt, _, raw, ty in _messages(b)]
    assert len(ma) == len(mb) > 10_000
    diff = [(x[:2], y[:2]) for x, y in zip(ma, mb) if x != y]
    assert not diff, f'two offline runs differ in {len(diff)} messages, first {diff[0]}'
    assert 'finished, intact' in text and 'offline back-end' in text


def test_offline_recording_has_every_topic_of_the_live_rig(offline_runs):
    from rod_rotor_sim.params.vocabulary import (ANALYZER_OUTPUT_TOPICS, LABEL_TOPIC,
                                                 SIMULATOR_DATA_TOPICS)
    path, _ = offline_runs[0]
    counts = Counter(t for t, _, _, _, _ in _messages(path))
    want = ([f'/rotor/{t}' for t in SIMULATOR_DATA_TOPICS + ANALYZER_OUTPUT_TOPICS]
            + ['/clock', '/diagnostics', '/parameter_events', LABEL_TOPIC])
    assert {t: counts[t] for t in want if counts[t] == 0} == {}
    # 100 Hz publish grid over 10 s of holds; 50 Hz speed; 4 Poincare points per revolution
    assert counts['/rotor/bearing_a/displacement'] == pytest.approx(1000, abs=3)
    assert counts['/rotor/speed'] == pytest.approx(500, abs=3)
    assert counts['/rotor/analysis/poincare'] == pytest.approx(4 * counts['/rotor/keyphasor'],
                                                               abs=8)


@pytest.mark.ros
def test_live_and_offline_give_the_same_physics(ros_env, scenario_file, offline_runs,
                                                tmp_path):
    live, _ = _run(scenario_file, tmp_path / 'live', timeout=400)
    off, _ = offline_runs[0]
    lab_live, lab_off = _labels(live), _labels(off)
    assert [p[:2] for p in lab_live] == [p[:2] for p in lab_off]
    # phase boundaries: the same holds; live ones end late by the engine's reaction time in
    # simulation time (a tick, a speed sample, the DDS round trip: up to ~0.1 s at real-time
    # factor 2 on a loaded 2-core machine)
    d_live = np.diff([p[2] for p in lab_live])
    d_off = np.diff([p[2] for p in lab_off])
    assert d_off == pytest.approx([5.0, 5.0], abs=1e-3)      # to the integration step
    assert d_live == pytest.approx(d_off, abs=0.3)
    # before the first change both ran the same core from the same state: every sample at an
    # equal stamp agrees to 1e-9 (the noisy probe voltages included: same seeds)
    t_change = min(lab_live[1][2], lab_off[1][2])
    s_live, s_off = _samples(live), _samples(off)
    for topic in SAMPLE_TOPICS:
        common = sorted(k for k in s_live[topic].keys() & s_off[topic].keys()
                        if k < t_change * 1e9)
        assert len(common) > 0.8 * 100 * t_change, topic
        a = np.array([s_live[topic][k] for k in common])
        b = np.array([s_off[topic][k] for k in common])
        scale = np.abs(b).max()
        assert np.abs(a - b).max() <= 1e-9 * scale, topic
    # the analyzer's settled classes and 1X vectors per phase
    cls_live, vec_live = _settled(live, lab_live)
    cls_off, vec_off = _settled(off, lab_off)
    assert cls_off[0] and cls_live == cls_off
    for vl, vo in zip(vec_live, vec_off):
        assert vo and set(vl) == set(vo)
        for station in vo:
            (al, pl), (ao, po) = vl[station], vo[station]
            assert al == pytest.approx(ao, rel=0.01), station
            assert abs((pl - po + 180.0) % 360.0 - 180.0) < 1.0, station
    # and the changed unbalance shows (here the larger disk-1 weight partly cancels the couple)
    assert abs(vec_off[1]['disk_1'][0] / vec_off[0]['disk_1'][0] - 1.0) > 0.2


def test_offline_recording_reads_in_rosbags_and_every_project_reader(offline_runs, tmp_path):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from rod_rotor_sim.recording import McapLog
    path, _ = offline_runs[0]
    log = McapLog(path)
    n = sum(1 for _ in log.messages())                 # strict read: finished and intact
    assert log.scan.complete and not log.scan.problems
    # rosbags, an independent reader, as a rosbag2 folder with the file's own metadata.yaml
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / path.name).symlink_to(path)
    (bag / 'metadata.yaml').write_text(log.metadata['rosbag2']['serialized_metadata'])
    from rosbags.serde import SerdeError
    store = get_typestore(Stores.ROS2_JAZZY)
    seen, refused = Counter(), set()
    with Reader(bag) as reader:
        assert reader.message_count == n
        for conn, _, raw in reader.messages():
            if seen[conn.topic] < 3:                   # a few of every topic decode
                try:
                    store.deserialize_cdr(raw, conn.msgtype)
                except SerdeError:
                    # rosbags' strict size check refuses what Fast CDR (rclpy, every live
                    # recording) writes after an empty float64 sequence: its 8-byte
                    # alignment. The bytes are rclpy's own: it round-trips them exactly
                    refused.add(conn.msgtype)
                    assert len(_reserialized(conn.msgtype, raw)) == len(raw)
            seen[conn.topic] += 1
    assert sum(seen.values()) == n and len(seen) >= 28
    assert refused <= {'rcl_interfaces/msg/ParameterEvent', 'sensor_msgs/msg/JointState'}
    # the project's command-line readers
    for args in (['mcap', 'info', str(path)],
                 ['plot', str(path), '--kind', 'trend', '--station', 'disk_1', '--out',
                  str(tmp_path / 'plots')],
                 ['plot', str(path), '--kind', 'orbit', '--station', 'bearing_a', '--out',
                  str(tmp_path / 'plots')]):
        res = subprocess.run([console_script('rod-rotor-sim')] + args, capture_output=True,
                             text=True, timeout=300)
        assert res.returncode == 0 and 'Traceback' not in res.stderr, (args, res.stderr)
    assert len(list((tmp_path / 'plots').glob('*.png'))) >= 2


@pytest.mark.parametrize('sig', ['SIGINT', 'SIGTERM'])
def test_an_interrupted_offline_run_finishes_its_file_and_leaves_no_child(tmp_path, sig):
    # Ctrl-C (or a SIGTERM, a service manager's stop) reaches the whole process group (the
    # engine and its analyzer child): the engine finishes the recording, says so in one line,
    # exits 128 + the signal; the child does not outlive it
    import os
    import signal
    import time
    sig = getattr(signal, sig)
    out = tmp_path / 'out'
    proc = subprocess.Popen([console_script('rod-rotor-sim'), 'scenario', 'run', 'demo',
                             '--offline', '--no-plots', '--out', str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    mcap = out / 'demo.mcap'
    t_end = time.monotonic() + 120
    while time.monotonic() < t_end and (not mcap.exists() or mcap.stat().st_size < 2e6):
        time.sleep(0.05)
    os.killpg(proc.pid, sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + sig, err
    assert 'Traceback' not in err and 'interrupted' in err and err.count('\n') == 1, err
    from rod_rotor_sim.recording import McapLog
    log = McapLog(mcap)
    assert sum(1 for _ in log.messages()) > 1000 and log.scan.complete
    time.sleep(1.0)
    children = subprocess.run(['pgrep', '-g', str(proc.pid)], capture_output=True, text=True)
    assert not children.stdout.strip(), 'a process of the run outlived it'
