"""Every reader of an MCAP log survives any truncation and any flipped byte (issue 10, case 1).

A small recording (three topics, small chunks, zstd and uncompressed) is cut at every top-level
record boundary -1/0/+1 byte and at random offsets, and gets single bytes flipped at random
offsets.  For each damaged copy the readers behind ``mcap info``, ``mcap plot``, ``mcap
recover``, ``replay`` and the demo summary must end with a result or a clear message (byte
offset, what is intact), never a traceback or a hang; ``recover`` must always leave a finished
file that a strict read and the independent ``rosbags`` reader accept.
"""
from __future__ import annotations

import io
import random
import struct
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout

import pytest
import yaml

from rod_rotor_sim import recording
from rod_rotor_sim.recording import LogError, McapLog, Rosbag2McapWriter

from conftest import console_script

T0 = 1_700_000_000_000_000_000


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def make_log(path, compression='zstd', n=120, per_chunk=20):
    """Displacement at 1 kHz, speed every 10th sample, a parameter event and diagnostics."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import Vector3Stamped
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterValue
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    clock = _Clock()
    w = Rosbag2McapWriter(path, chunk_interval=0.049, monotonic=clock, compression=compression)
    w.add_topic('/rotor/bearing_a/displacement', 'geometry_msgs/msg/Vector3Stamped',
                [recording.qos_dict(depth=1000)])
    w.add_topic('/rotor/speed', 'sensor_msgs/msg/JointState', [recording.qos_dict()])
    w.add_topic('/parameter_events', 'rcl_interfaces/msg/ParameterEvent', [recording.qos_dict()])
    w.add_topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', [recording.qos_dict()])
    for i in range(n):
        clock.t = (i // per_chunk) * 0.05
        t = T0 + i * 1_000_000
        m = Vector3Stamped()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(i * 1_000_000, 1_000_000_000)
        m.header.frame_id = 'bearing_a'
        m.vector.x, m.vector.y = 1e-6 * (i % 7), -1e-6 * (i % 5)
        w.write('/rotor/bearing_a/displacement', serialize_message(m), t)
        if i % 10 == 0:
            js = JointState(name=['shaft'], position=[0.1 * i], velocity=[314.0])
            js.header.stamp = m.header.stamp
            w.write('/rotor/speed', serialize_message(js), t)
        if i == n // 2:
            ev = ParameterEvent(node='/rotor/rotor_simulator', changed_parameters=[
                Parameter(name='speed_rpm', value=ParameterValue(type=3, double_value=2000.0))])
            w.write('/parameter_events', serialize_message(ev), t)
    d = DiagnosticArray(status=[DiagnosticStatus(name='x: motion', message='period-1')])
    w.write('/diagnostics', serialize_message(d), T0 + n * 1_000_000)
    w.finish()


def record_boundaries(data: bytes) -> list[int]:
    """Start offsets of every top-level record of a (good) file, and its end."""
    pos, out = 8, [8]
    while pos + 9 <= len(data):
        op, length = struct.unpack_from('<BQ', data, pos)
        pos += 9 + length
        out.append(pos)
        if op == 0x02:
            break
    out.append(len(data))
    return out


def rosbags_count(path, tmp) -> int:
    """Messages the independent rosbags reader finds in a finished file."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    log = McapLog(path)
    n = sum(1 for _ in log.messages())              # strict: a finished, intact file
    bag = tmp / 'bag'
    if bag.exists():
        for f in bag.iterdir():
            f.unlink()
    else:
        bag.mkdir()
    (bag / path.name).write_bytes(path.read_bytes())
    meta = log.metadata['rosbag2']['serialized_metadata']
    assert yaml.safe_load(meta)['rosbag2_bagfile_information']['message_count'] == n
    (bag / 'metadata.yaml').write_text(meta)
    store = get_typestore(Stores.ROS2_JAZZY)
    got = 0
    with Reader(bag) as r:
        for c, _, raw in r.messages():
            if c.msgtype == 'geometry_msgs/msg/Vector3Stamped':
                assert store.deserialize_cdr(raw, c.msgtype).header.frame_id == 'bearing_a'
            got += 1
    assert got == n
    return got


def check_every_reader(bad, tmp, full_count, plot=False):
    """Run every in-process reader on ``bad``; returns the number of recovered messages."""
    from rod_rotor_sim.recording.summary import print_summary
    from rod_rotor_sim.recording import logs as log_info
    # strict read (replay without allow_partial): all messages or a LogError naming an offset
    try:
        n = sum(1 for _ in McapLog(bad).messages())
        strict_ok = True
    except LogError as exc:
        text = str(exc)
        assert 'at byte ' in text and 'intact' in text, text
        assert '\n' not in text
        strict_ok = False
    sink = io.StringIO()
    with redirect_stdout(sink), redirect_stderr(sink):
        s = log_info.summarize(bad, verify=True)     # mcap info --verify
        quick = log_info.summarize(bad)              # mcap info (the summary section)
        assert quick.complete or quick.problems
        log_info.parameter_changes(bad)
        log_info.collect(bad)                        # mcap plot's data pass
        if plot:
            log_info.plot_log(bad, tmp / 'plots')
        print_summary(bad, None)                    # the demo summary
    if strict_ok:
        assert n == s.messages
    else:
        assert s.problems and all('at byte' in str(p) for p in s.problems)
    out = tmp / 'rec.mcap'
    if out.exists():
        out.unlink()
    r = recording.recover(bad, out)
    assert out.exists() and not list(tmp.glob('.rec.mcap.*'))      # no half-written leftovers
    assert r.messages == s.messages <= full_count
    assert rosbags_count(out, tmp) == r.messages
    return r.messages


@pytest.fixture(scope='module')
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp('logs')
    out = {}
    for comp in ('zstd', 'none'):
        p = d / f'{comp}.mcap'
        make_log(p, compression=comp)
        out[comp] = p
    return out


@pytest.mark.timeout(300)
@pytest.mark.parametrize('comp', ['zstd', 'none'])
def test_truncation_at_every_record_boundary_and_random_offsets(logs, comp, tmp_path):
    good = logs[comp]
    data = good.read_bytes()
    full = sum(1 for _ in McapLog(good).messages())
    cuts = sorted({max(0, min(len(data), b + d)) for b in record_boundaries(data)
                   for d in (-1, 0, 1)} | set(random.Random(1).sample(range(len(data)), 30)))
    bad = tmp_path / 'cut.mcap'
    recovered = {}
    for cut in cuts:
        bad.write_bytes(data[:cut])
        if cut < 8:
            with pytest.raises(LogError, match='not an MCAP file'):
                McapLog(bad)
            with pytest.raises(LogError):
                recording.recover(bad, tmp_path / 'never.mcap')
            assert not (tmp_path / 'never.mcap').exists()
            continue
        recovered[cut] = check_every_reader(bad, tmp_path, full, plot=(cut % 29 == 0))
    # more of the file never gives fewer messages back; the whole file gives all of them
    counts = [recovered[c] for c in sorted(recovered)]
    assert counts == sorted(counts) and counts[-1] == full
    if comp == 'none':
        # an uncompressed chunk cut in the middle still gives its complete messages back
        starts = record_boundaries(data)
        second = [b for b in starts[:-1] if data[b] == 0x06][1]
        mid = (second + starts[starts.index(second) + 1]) // 2
        bad.write_bytes(data[:mid])
        log = McapLog(bad)
        list(log.messages(partial=True))
        assert log.scan.partial_messages > 0
    print(f'{comp}: {len(cuts)} cut points, recovered 0..{full} messages')


@pytest.mark.timeout(300)
@pytest.mark.parametrize('comp', ['zstd', 'none'])
def test_flipped_bytes_anywhere(logs, comp, tmp_path):
    good = logs[comp]
    data = good.read_bytes()
    full = sum(1 for _ in McapLog(good).messages())
    rng = random.Random(7)
    bad = tmp_path / 'flip.mcap'
    for k in range(60):
        flipped = bytearray(data)
        at = rng.randrange(8, len(data))
        flipped[at] ^= 1 << rng.randrange(8)
        bad.write_bytes(bytes(flipped))
        check_every_reader(bad, tmp_path, full, plot=(k % 20 == 0))


@pytest.mark.timeout(300)
def test_command_line_readers_on_damaged_files(logs, tmp_path, ros_env):
    """info, plot, recover and replay as a user runs them: a clear line, never a traceback."""
    data = logs['zstd'].read_bytes()
    bounds = record_boundaries(data)
    # inside a MessageIndex record (what the issue found), and inside the summary
    cuts = [bounds[2] + 5, bounds[-3] + 3, len(data) - 4]
    exe = console_script('rod-rotor-sim')
    for i, cut in enumerate(cuts):
        bad = tmp_path / f'cut{i}.mcap'
        bad.write_bytes(data[:cut])
        res = subprocess.run([exe, 'mcap', 'info', str(bad)], capture_output=True, text=True,
                             timeout=120)
        assert res.returncode == 3 and 'Traceback' not in res.stderr + res.stdout
        assert 'at byte' in res.stdout
        res = subprocess.run([exe, 'mcap', 'plot', str(bad), '--out', str(tmp_path / 'p')],
                             capture_output=True, text=True, timeout=120)
        assert res.returncode in (0, 1) and 'Traceback' not in res.stderr + res.stdout
        out = tmp_path / f'rec{i}.mcap'
        res = subprocess.run([exe, 'mcap', 'recover', str(bad), str(out)], capture_output=True,
                             text=True, timeout=120)
        assert res.returncode == 0 and 'Traceback' not in res.stderr + res.stdout, res.stderr
        assert sum(1 for _ in McapLog(out).messages()) > 0
        # recover never overwrites: the same command again is refused with exit code 2
        res = subprocess.run([exe, 'mcap', 'recover', str(bad), str(out)], capture_output=True,
                             text=True, timeout=120)
        assert res.returncode == 2 and 'exists' in res.stderr and 'Traceback' not in res.stderr
        res = subprocess.run([console_script('replay'), str(bad)], capture_output=True,
                             text=True, timeout=120)
        assert res.returncode == 1 and 'Traceback' not in res.stderr, res.stderr
        assert 'at byte' in res.stderr and 'intact' in res.stderr
    print(f'cut points {cuts} of {len(data)} bytes: info/plot/recover/replay clear')


def test_recover_is_atomic_when_the_output_cannot_be_written(logs, tmp_path, monkeypatch):
    """A failure while writing leaves no output and no temporary file behind."""
    from rod_rotor_sim.recording import writer as W
    real = W.Rosbag2McapWriter.write
    calls = {'n': 0}

    def failing(self, *a, **k):
        calls['n'] += 1
        if calls['n'] > 30:
            raise OSError(28, 'No space left on device')
        return real(self, *a, **k)
    monkeypatch.setattr(W.Rosbag2McapWriter, 'write', failing)
    out = tmp_path / 'out.mcap'
    with pytest.raises(LogError, match='No space left'):
        recording.recover(logs['zstd'], out)
    assert list(tmp_path.iterdir()) == []


if __name__ == '__main__':
    sys.exit(pytest.main([__file__, '-q']))
