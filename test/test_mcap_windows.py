"""Readers that read only what a display shows: chunks decompressed, channels decoded, and the
same tables as from the whole record (issue 21, "Readers that stream").

The log is the benchmark's synthetic rig recording (benchmarks/bench_longlog.py: waveform,
displacements, probes, keyphasor, speed, /clock, parameter declarations, the analyzer's
Poincaré points), 6 s in 512 KiB chunks (~30 chunks).
"""
from __future__ import annotations

import numpy as np
import pytest

from rod_rotor_sim.recording import McapLog, reader
from rod_rotor_sim.recording.series import load_record, read_csv_table


@pytest.fixture(scope='module')
def rig_log(tmp_path_factory):
    from benchmarks.bench_longlog import write_log
    path = tmp_path_factory.mktemp('windows') / 'rig.mcap'
    write_log(path, 6.0, chunk_size=1 << 19, poincare=True)
    return path


@pytest.fixture
def unpacked(monkeypatch):
    """A list that gets one entry per chunk decompressed (every reading path)."""
    calls = []
    real = reader._decompress
    monkeypatch.setattr(reader, '_decompress',
                        lambda *a, **k: calls.append(1) or real(*a, **k))
    return calls


def _table(rec, kind, out):
    from rod_rotor_sim.analysis.display_figures import render
    return read_csv_table(render(rec, kind, 'bearing_a', out, csv=True)[1])


def test_log_ranges_read_only_the_chunks_of_the_window(rig_log, unpacked):
    log = McapLog(rig_log)
    chunks = log.index().chunks
    assert len(chunks) > 20
    mid = chunks[len(chunks) // 2]
    lo, hi = mid.message_start_time, mid.message_end_time
    got = [b for b in log.blocks(lambda ch, _sc: ch.topic.endswith('/speed'),
                                 log_ranges=[(lo, hi)])]
    # the chunks meeting [lo, hi]: the middle one and at most its two neighbours
    assert 1 <= len(unpacked) <= 3 and log.chunks_unpacked == len(unpacked)
    inside = np.concatenate([b.within([(lo, hi)]).log_times for b in got])
    every = np.concatenate([b.log_times for b in McapLog(rig_log).blocks(
        lambda ch, _sc: ch.topic.endswith('/speed'))])
    assert np.array_equal(inside, every[(every >= lo) & (every <= hi)]) and len(inside) > 10


def test_window_displays_read_their_chunks_and_equal_the_whole_record(
        rig_log, unpacked, tmp_path, monkeypatch):
    from rod_rotor_sim.analysis import display_figures
    from rod_rotor_sim.recording.windows import display_record
    n_chunks = len(McapLog(rig_log).index().chunks)
    whole = load_record(rig_log)
    monkeypatch.setattr(display_figures, 'MAX_ROWS', 2)     # 2 spectra over 214 revolutions
    # the tail kinds: the last revolutions +- 0.5 s of margin (~3 chunks each side) and the
    # chunk of the parameter declarations; the spectra: 2 windows of 8 revolutions and the
    # log's ends
    for kind, most in (('orbit', 8), ('full-spectrum', 9), ('cascade', n_chunks * 2 // 3),
                       ('waterfall', n_chunks * 2 // 3)):
        unpacked.clear()
        rec = display_record(rig_log, kind, 'bearing_a', max_rows=2)
        assert rec is not None and 0 < len(unpacked) <= most, (kind, len(unpacked), n_chunks)
        assert len(rec.t) < len(whole.t) / 3
        ref, got = _table(whole, kind, tmp_path / 'w'), _table(rec, kind, tmp_path / 'r')
        for col in ref:
            assert np.allclose(ref[col], got[col], rtol=1e-12, atol=0, equal_nan=True), \
                (kind, col)


def test_centerline_decodes_no_waveform(rig_log, tmp_path, monkeypatch):
    from rod_rotor_sim.recording import arrays
    from rod_rotor_sim.recording.windows import display_record
    whole = load_record(rig_log)

    def refuse(*_a, **_k):
        raise AssertionError('a waveform block was decoded')
    monkeypatch.setattr(arrays, 'waveform_columns', refuse)
    monkeypatch.setattr(arrays, 'waveform_rows', refuse)
    rec = display_record(rig_log, 'centerline', 'bearing_a')
    # numpy.interp copies a strided array at every call (once per revolution: the hour's
    # centerline took 404 CPU-s with a column of the (n, 4) table)
    assert all(a.flags.c_contiguous for a in rec.gap['bearing_a'][:3] + (rec.t,))
    ref, got = _table(whole, 'centerline', tmp_path / 'w'), _table(rec, 'centerline',
                                                                   tmp_path / 'r')
    assert len(ref['t_s']) > 200
    for col in ref:
        assert np.allclose(ref[col], got[col], rtol=1e-12, equal_nan=True), col


def test_cascade_and_centerline_read_the_declarations_in_their_own_pass(rig_log, monkeypatch):
    """The cascade's windows and the centerline's probes are read from chunks that hold
    every parameter event: the declarations come from that same pass (no chunk is
    decompressed twice; the first one was, for them), with the settings a pass of their
    own gives; an orbit's last revolutions do not hold them: read apart, the same settings.
    """
    from rod_rotor_sim.recording import windows
    log = McapLog(rig_log)
    assert log.indexed()                # fills the channels
    chans = windows._channels(log)
    ns = windows._namespace(log, chans, None)
    want = windows._settings(windows._params(log, chans), ns)
    read, passes, declared = [], [], []
    real_data, real_params, real_declarations = \
        McapLog._chunk_data, windows._params, windows._declarations
    monkeypatch.setattr(McapLog, '_chunk_data', lambda self, mm, ci: read.append(
        ci.chunk_start_offset) or real_data(self, mm, ci))
    monkeypatch.setattr(windows, '_params', lambda *a: passes.append(1) or real_params(*a))
    monkeypatch.setattr(windows, '_declarations',
                        lambda *a: declared.append(1) or real_declarations(*a))
    for kind in ('cascade', 'centerline', 'orbit'):
        read.clear(), passes.clear(), declared.clear()
        rec = windows.display_record(rig_log, kind, 'bearing_a', max_rows=60)
        assert (tuple(rec.probe_angles_deg), rec.clearance, rec.sensitivity) == \
            (tuple(want[0]), want[1], want[2]), kind
        assert declared and len(passes) == (kind == 'orbit'), (kind, passes)
        if kind != 'orbit':
            assert len(read) == len(set(read)) > 3, (kind, len(read), len(set(read)))


def test_a_wrong_namespace_is_one_line_before_any_chunk_is_read(rig_log, unpacked):
    from rod_rotor_sim.recording.series import SeriesError
    from rod_rotor_sim.recording.windows import display_record
    with pytest.raises(SeriesError, match="no rotor under namespace 'other' "
                                          r'\(found /rotor\)'):
        display_record(rig_log, 'orbit', 'bearing_a', namespace='other')
    assert not unpacked
    from rod_rotor_sim.cli import plot
    rc = plot.main([str(rig_log), '--kind', 'trend', '--namespace', 'other', '--out',
                    str(rig_log.parent / 'none')])
    assert rc == 2 and not unpacked


def test_an_unfinished_file_is_walked_twice_and_holds_the_windows_only(
        rig_log, tmp_path, unpacked, monkeypatch):
    from rod_rotor_sim.analysis import display_figures
    from rod_rotor_sim.recording.windows import display_record
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(rig_log.read_bytes()[: rig_log.stat().st_size * 3 // 5])
    assert not McapLog(cut).indexed()
    whole = load_record(cut)                                     # the tolerant walk, all
    n_walk = len(unpacked)
    assert 0.5 * 6.0 < whole.t[-1] - whole.t[0] < 0.7 * 6.0 and n_walk > 10
    monkeypatch.setattr(display_figures, 'MAX_ROWS', 2)
    for kind in ('orbit', 'full-spectrum', 'cascade', 'waterfall', 'centerline'):
        unpacked.clear()
        rec = display_record(cut, kind, 'bearing_a', max_rows=2)
        # a walk for the pulses and declarations, one for the windows (or the probes)
        assert rec is not None and len(unpacked) <= 2 * n_walk + 2, (kind, len(unpacked))
        if kind != 'centerline':
            assert len(rec.t) < len(whole.t) / 2
        ref, got = _table(whole, kind, tmp_path / 'w'), _table(rec, kind, tmp_path / 'r')
        for col in ref:
            assert np.allclose(ref[col], got[col], rtol=1e-12, atol=0, equal_nan=True), \
                (kind, col)
    # the walk hands out only the messages of the ranges asked for
    t0 = McapLog(rig_log).index().chunks[0].message_start_time
    got = [b for b in McapLog(cut).blocks(lambda ch, _sc: ch.topic.endswith('/speed'),
                                          log_ranges=[(t0, t0 + 1e9)])]
    t = np.concatenate([b.log_times for b in got])
    assert len(t) == 81 and t.min() >= t0     # 80 Hz, both ends and t.max() <= t0 + 1e9


def test_speed_and_keyphasor_arrays_equal_the_generic_decoder(rig_log):
    from rod_rotor_sim.nodes import cdr
    from rod_rotor_sim.recording import arrays
    seen = set()
    for b in McapLog(rig_log).blocks(lambda ch, _sc: ch.topic.endswith(('/speed',
                                                                        '/keyphasor'))):
        dec = arrays.generic_decoder(b.schema)
        ms = [dec(bytes(d)) for d in b.rows()]
        if b.channel.topic.endswith('/speed'):
            t, pos, vel = arrays.joint_states(b.payloads)
            assert np.array_equal(pos, [m.position[0] for m in ms])
            assert np.array_equal(vel, [m.velocity[0] for m in ms])
        else:
            t, ref = arrays.time_references(b.payloads)
            assert np.array_equal(ref, [m.time_ref.sec + m.time_ref.nanosec * 1e-9
                                        for m in ms])
        assert np.array_equal(t, [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
                                  for m in ms])
        seen.add(b.channel.topic)
    assert len(seen) == 2
    # rows of different layouts (frame ids, names, empty sequences): one by one
    msgs = [cdr.joint_state(3, 7, 'r' * (i % 3), ['a', 'bcd', 'ef'][:i % 3],
                            [0.5 * i] * (i % 2), [2.0 * i, 1.0], [1.0] * i) for i in range(6)]
    t, pos, vel = arrays.joint_states(msgs)
    assert np.array_equal(np.isnan(pos), [i % 2 == 0 for i in range(6)])
    assert np.array_equal(pos[1::2], [0.5, 1.5, 2.5]) and np.array_equal(vel, 2.0 * np.arange(6))
    with pytest.raises(arrays.NotThisLayout):
        arrays.joint_states([b'\x00\x01\x00\x00' + b'\x00' * 6])


def test_mcap_plot_reads_the_displacement_of_its_windows_only(rig_log, tmp_path):
    from rod_rotor_sim.recording import logs
    full = logs.collect(rig_log)
    part = logs.collect(rig_log, 2.0)
    for name, s in full[0].items():
        p = part[0][name]
        assert 0 < len(p.t) < 0.6 * len(s.t)            # the last 2 s (+ margins) of 6 s
        k = s.t >= s.t[-1] - 2.0
        assert np.array_equal(p.t[p.t >= s.t[-1] - 2.0], s.t[k])
    assert all(np.array_equal(full[1][n].x, part[1][n].x) for n in full[1])
    assert full[2].t == part[2].t and full[4] == part[4]       # speed, key pulses
    files = logs.plot_log(rig_log, tmp_path / 'a')
    assert [f.name for f in files] == ['orbits.png', 'spectra.png', 'poincare.png',
                                       'speed.png']


def test_key_pulses_outside_the_waveform_shift_the_windows_as_the_display_does(
        tmp_path, monkeypatch):
    """Key pulses logged before the first waveform block and after the last one: the display
    drops them (its pulse filter), which moves its windows; the windowed record follows.
    """
    from benchmarks.bench_longlog import write_log
    from rod_rotor_sim import recording
    from rod_rotor_sim.recording.windows import display_record
    src, path = tmp_path / 'src.mcap', tmp_path / 'cut.mcap'
    write_log(src, 3.0, chunk_size=1 << 18)
    log = McapLog(src)
    w = recording.Rosbag2McapWriter(path, chunk_size=1 << 18)
    t0 = log.index().chunks[0].message_start_time
    for ch, sc, m in log.messages():
        if ch.topic not in w.topics:
            w.add_topic(ch.topic, sc.name)
        if ch.topic.endswith('/waveform') and not 0.2e9 < m.log_time - t0 < 2.7e9:
            continue                    # the waveform from 0.2 s to 2.7 s only
        w.write(ch.topic, m.data, m.log_time)
    w.finish()
    whole = load_record(path)
    assert whole.keyphasor[0] < whole.t[0] and whole.keyphasor[-1] > whole.t[-1]
    from rod_rotor_sim.analysis import display_figures
    monkeypatch.setattr(display_figures, 'MAX_ROWS', 2)     # windows with gaps between
    for kind in ('orbit', 'full-spectrum', 'cascade', 'waterfall'):
        rec = display_record(path, kind, 'bearing_a', max_rows=2)
        ref, got = _table(whole, kind, tmp_path / 'w'), _table(rec, kind, tmp_path / 'r')
        for col in ref:
            assert np.allclose(ref[col], got[col], rtol=1e-12, equal_nan=True), (kind, col)


def test_a_streamed_record_is_read_while_the_drawing_imports_load(
        rig_log, tmp_path, monkeypatch):
    """The trend's record is read inside render (a streamed record, read when the display
    asks for its numbers): the drawing's imports (DrawingPreload) still run beside that
    reading, and are joined before the figure's own imports; the collector is on again.
    """
    import gc
    import threading

    from rod_rotor_sim import _threads
    from rod_rotor_sim.analysis import display_figures
    from rod_rotor_sim.cli import plot
    from rod_rotor_sim.recording.series import StreamedRecord
    events, reading = [], threading.Event()

    def imports():          # the preload "imports" until the log is being read
        events.append('imports done' if reading.wait(10) else 'imports timed out')
    monkeypatch.setattr(_threads.DrawingPreload, '_work', staticmethod(imports))
    real_segments, real_fig = StreamedRecord.segments, display_figures._fig

    def segments(self, *a, **k):
        events.append('read')
        reading.set()
        yield from real_segments(self, *a, **k)

    def fig(*a, **k):
        f = real_fig(*a, **k)
        events.append(f'figure, {len(_threads.DrawingPreload._running)} preload running')
        return f
    monkeypatch.setattr(StreamedRecord, 'segments', segments)
    monkeypatch.setattr(display_figures, '_fig', fig)
    assert plot.main([str(rig_log), '--kind', 'trend', '--out', str(tmp_path)]) == 0
    assert events == ['read', 'imports done', 'figure, 0 preload running'], events
    assert gc.isenabled()


def test_the_drawing_preload_gives_the_collector_back():
    """The preload imports with the cyclic collector off and freezes what is alive then
    (the drawing's collections would walk matplotlib's objects again and again); close()
    unfreezes them, so a longer process (these tests, the scenario runner) collects as before.
    """
    import gc

    from rod_rotor_sim._threads import DrawingPreload, drawing_ready
    assert gc.isenabled() and gc.get_freeze_count() == 0
    p = DrawingPreload()
    drawing_ready()                 # joins it
    assert not DrawingPreload._running and gc.isenabled() and gc.get_freeze_count() > 1000
    p.close()
    assert gc.isenabled() and gc.get_freeze_count() == 0


def test_the_drawing_imports_build_no_set_help_text_and_change_nothing_else():
    """The preload's imports (``_threads.import_drawing``, in a fresh interpreter) give the
    Artist classes they create a plain ``set()`` (no signature or docstring listing every
    property: 0.83 G of their 2.43 G instructions) and no property lists in docstrings; it
    sets properties as before, and matplotlib's own functions are back afterwards: a class
    made later gets its generated ``set()``, a docstring made later its property list.
    """
    import subprocess
    import sys
    code = (
        'import inspect\n'
        'from rod_rotor_sim._threads import import_drawing\n'
        'import_drawing()\n'
        'from matplotlib.lines import Line2D\n'
        'assert "Supported properties" not in (Line2D.set.__doc__ or ""), Line2D.set.__doc__\n'
        'line = Line2D([0, 1], [0, 1])\n'
        'line.set(color="red", linewidth=3)\n'
        'assert line.get_color() == "red" and line.get_linewidth() == 3\n'
        'class Later(Line2D):\n'
        '    pass\n'
        'assert "linewidth" in inspect.signature(Later.set).parameters\n'
        'assert Later.set.__doc__.startswith("Set multiple properties")\n'
        'from matplotlib import _docstring\n'
        'from matplotlib.artist import kwdoc\n'
        'assert "linewidth" in kwdoc(Line2D)\n'
        'assert "Line2D:kwdoc" not in _docstring.interpd.params\n'
        'print("ok")\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == 'ok', out.stderr[-2000:]


def test_key_sampler_equals_sampling_the_whole_displacement():
    """The Poincaré maps of a log without the analyzer's topic (mcap plot): the displacement at
    the key pulses, from the few samples the sampler keeps of each block as it is read --
    equal to numpy.interp on the whole series (duplicated instants, a pulse on a sample,
    pulses outside the span, pulse blocks arriving before or after their samples).
    """
    from rod_rotor_sim.recording.logs import _KeySampler
    rng = np.random.default_rng(5)
    t = np.sort(rng.uniform(0.0, 10.0, 4000))
    t[101] = t[100]                                 # one instant twice, other values
    x, y = rng.standard_normal((2, t.size))
    keys = np.sort(np.append(rng.uniform(-0.5, 10.5, 299), t[2000]))  # one on a sample
    s = _KeySampler()
    cuts = np.sort(rng.choice(np.arange(1, t.size), 40, replace=False))
    kcuts = np.searchsorted(keys, t[cuts] - 0.05)   # pulses logged a little late
    for tb, xb, yb, kb in zip(np.split(t, cuts), np.split(x, cuts), np.split(y, cuts),
                              np.split(keys, kcuts)):
        if rng.random() < 0.5:
            s.add_keys(kb)
            s.add('a', tb, xb, yb)
        else:
            s.add('a', tb, xb, yb)
            s.add_keys(kb)
    kept = sum(len(p[1]) for p in s.kept['a'] + s.pending['a'])
    got = s.poincare(keys.tolist())['a']
    kk = [k for k in keys if t[0] <= k <= t[-1]]
    assert got.t == kk and len(kk) < len(keys)
    assert np.array_equal(got.x, np.interp(kk, t, x)) and np.array_equal(got.y,
                                                                         np.interp(kk, t, y))
    assert kept <= 2 * len(keys) + 2 * 41 + 2 < len(t) / 5     # what np.interp needs
    # pulses that come after data already reduced (out of order): no answer, read whole
    s = _KeySampler()
    s.add_keys(np.array([5.0]))
    s.add('a', t[:50], x[:50], y[:50])
    s.add_keys(np.array([6.0, t[10]]))
    assert s.poincare([5.0, 6.0, t[10]]) is None


def test_mcap_plot_without_a_poincare_topic_reads_the_displacement_it_draws(
        tmp_path, unpacked):
    """No analyzer Poincaré topic: the maps are sampled from the displacement in the first
    pass (which every chunk needs anyway: each holds speed and key pulses), the orbits' and
    spectra's windows read in the second; nothing else of the displacement is held, and
    the figures' data equal the whole read's.
    """
    from benchmarks.bench_longlog import write_log
    from rod_rotor_sim.recording import logs
    path = tmp_path / 'plain.mcap'
    write_log(path, 6.0, chunk_size=1 << 19)         # no poincare topic
    whole = logs.collect(path)                       # everything, one pass
    n_chunks = len(unpacked)                         # those holding the plot's topics
    assert 5 < n_chunks < len(McapLog(path).index().chunks) and not whole[1]
    unpacked.clear()
    disp, poin, speed, _, keys, _ = logs.collect(path, 2.0)
    # those chunks once, then the windows' (the last 2 s of the 6-s plateau + margins)
    assert n_chunks < len(unpacked) <= n_chunks * 1.7, (len(unpacked), n_chunks)
    assert keys == whole[4] and speed.t == whole[2].t          # read once, not twice
    assert sorted(poin) == sorted(whole[0])
    for name, s in whole[0].items():
        t = np.asarray(s.t)
        kk = [k for k in keys if t[0] <= k <= t[-1]]    # plot_log's sampling of the whole
        assert poin[name].t == kk and len(kk) > 150
        assert np.array_equal(poin[name].x, np.interp(kk, t, s.x))
        assert np.array_equal(poin[name].y, np.interp(kk, t, s.y))
        p = disp[name]
        assert 0 < len(p.t) < 0.6 * len(t)
        assert np.array_equal(p.t[p.t >= t[-1] - 2.0], t[t >= t[-1] - 2.0])
    files = logs.plot_log(path, tmp_path / 'png')
    assert [f.name for f in files] == ['orbits.png', 'spectra.png', 'poincare.png',
                                       'speed.png']


def test_the_trend_of_an_unfinished_file_streams_and_reads_whole_without_a_waveform(
        rig_log, tmp_path, monkeypatch):
    """trend/Bode/polar of a file without an index: streamed by the walk, as a finished
    file with a waveform is (not the whole record: 5x the CPU on an unfinished demo), the
    whole record's table on the revolutions both have (key pulses from the angle, the topic's
    rounded to the nanosecond: to 1e-6 as on a finished file; the cut left the waveform's
    last second without its keyphasor messages, which the angle still gives); a file whose
    walk meets no waveform topic is then read whole (its displacement topics), as before.
    """
    from rod_rotor_sim import recording
    from rod_rotor_sim.cli import plot
    wholes = []

    def whole(*a, **k):
        wholes.append(a[0])
        return load_record(*a, **k)
    monkeypatch.setattr(plot, 'load_record', whole)
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(rig_log.read_bytes()[: rig_log.stat().st_size * 3 // 5])
    assert plot.main([str(cut), '--kind', 'trend', '--out', str(tmp_path / 's'), '--csv']) == 0
    assert not wholes
    got = read_csv_table(tmp_path / 's' / 'trend_bearing_a.csv')
    ref = _table(load_record(cut), 'trend', tmp_path / 'w')
    n = len(ref['t_s'])
    assert n > 100 and len(got['t_s']) >= n
    big = np.abs(ref['X_direct_um_pp']).max()           # the motion's scale [um]
    for col in ref:                                     # (2X, 0.5X: noise-sized here)
        atol = 1e-6 * (360.0 if col.endswith('deg') else big)
        assert np.allclose(ref[col], got[col][:n], rtol=1e-6, atol=atol), col
    # the same log without its waveform topic, unfinished: read whole after the walk
    src, path = McapLog(rig_log), tmp_path / 'nowave.mcap'
    w = recording.Rosbag2McapWriter(path, chunk_size=1 << 16)
    for ch, sc, m in src.messages():
        if not ch.topic.endswith('/waveform'):
            if ch.topic not in w.topics:
                w.add_topic(ch.topic, sc.name)
            w.write(ch.topic, m.data, m.log_time)
    w.finish()
    cut = tmp_path / 'nowave_cut.mcap'
    cut.write_bytes(path.read_bytes()[: path.stat().st_size * 3 // 5])
    assert plot.main([str(cut), '--kind', 'bode', '--out', str(tmp_path / 'n')]) == 0
    assert wholes == [str(cut)] and (tmp_path / 'n' / 'bode_bearing_a.png').stat().st_size > 1000


def test_the_walk_groups_blocks_per_chunk_as_the_index_does(rig_log, tmp_path):
    """An unfinished file's walk hands out, per chunk, one block per wanted channel -- the
    index's grouping -- not a block wherever the channel changes (one message each where
    topics interleave, and a reader's per-block work per message).
    """
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(rig_log.read_bytes()[: rig_log.stat().st_size // 2])
    wanted = (lambda ch, _sc: not ch.topic.endswith('/clock'))
    walked = list(McapLog(cut).chunk_groups(wanted))
    indexed = list(McapLog(rig_log).chunk_groups(wanted))
    assert not McapLog(cut).indexed() and McapLog(rig_log).indexed()
    # every chunk wholly inside the cut (the last one walked may be a partial chunk)
    assert len(walked) > 5
    widest = 0
    for got, ref in zip(walked[:-1], indexed):
        got = {b.channel.topic: b for b in got}
        ref = {b.channel.topic: b for b in ref}
        assert sorted(got) == sorted(ref)
        widest = max(widest, len(got))
        for topic, r in ref.items():
            assert np.array_equal(got[topic].log_times, r.log_times)
            assert [bytes(p) for p in got[topic].rows()] == [bytes(p) for p in r.rows()]
    assert widest > 3             # chunks where several topics interleave
