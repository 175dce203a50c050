"""AnalyzerProcess hands its forked child the pushed arrays through shared memory (issue 18):
the results equal the in-process analyzer's, exactly, whether a push goes through the shared
memory or (too large, or while the child still works) through the pipe.
"""
from __future__ import annotations

import multiprocessing as mp

import pytest

from rod_rotor_sim.analysis import stream as S

from test_analysis_stream import rotor_blocks, values  # noqa: F401  (the module's fixture)

pytestmark = pytest.mark.skipif('fork' not in mp.get_all_start_methods(),
                                reason='shared memory needs a forked child')


def _pieces(blocks, probes):
    out = []
    for i in range(0, 60, 12):
        t0, t1 = blocks[i][0][0], blocks[i + 11][0][-1]
        out.append(({b: (t[(t >= t0) & (t <= t1)], v[(t >= t0) & (t <= t1)])
                     for b, (t, v) in probes.items()}, blocks[i:i + 12]))
    return out


def _reference(pieces):
    sa = S.StreamAnalyzer(values(), timing=False)
    ref = []
    for probes, blocks in pieces:
        out = []
        for b, (t, v) in probes.items():
            out += sa.push_probes(b, t, v)
        ref.append(out + sa.push_waveforms(blocks))
    return ref


@pytest.mark.parametrize('shared_bytes, via_shared', [(S.SHARED_PUSH_BYTES, True),
                                                      (1024, False)])
def test_pushes_through_shared_memory_or_pipe_give_the_in_process_results(
        rotor_blocks, monkeypatch, shared_bytes, via_shared):        # noqa: F811
    pieces = _pieces(*rotor_blocks)
    ref = _reference(pieces)
    monkeypatch.setattr(S, 'SHARED_PUSH_BYTES', shared_bytes)
    used = []
    to_shared = S._to_shared

    def spy(*a):
        layout = to_shared(*a)
        used.append(layout is not None)
        return layout
    monkeypatch.setattr(S, '_to_shared', spy)
    got = []
    with S.AnalyzerProcess(values()) as ap:
        for probes, blocks in pieces:           # each push after the last one's results
            ap.push(probes, blocks)
            got.append(ap.results())
    assert used == [via_shared] * len(pieces)
    assert [repr(g) for g in got] == [repr(r) for r in ref] and sum(map(len, ref)) > 100
    # pushes before the last ones' results: each through a memory no unanswered push uses,
    # then (none free) through the pipe, after reading every answer due (the child may be
    # blocked sending them); results in push order, as in one process
    used.clear()
    with S.AnalyzerProcess(values()) as ap:
        for probes, blocks in pieces:
            ap.push(probes, blocks)
        rest = ap.close()
    k = S.SHARED_PUSH_BUFFERS
    assert len(pieces) > k
    # (with every memory in use, the push goes to the pipe without trying one)
    assert used == ([True] * k if via_shared else [False] * len(pieces))
    assert repr(rest) == repr([r for group in ref for r in group])


def test_a_memory_is_reused_once_its_push_is_answered(rotor_blocks, monkeypatch):  # noqa: F811
    pieces = _pieces(*rotor_blocks)
    ref = _reference(pieces)
    monkeypatch.setattr(S, 'SHARED_PUSH_BUFFERS', 2)
    memories = []
    with S.AnalyzerProcess(values()) as ap:
        send = ap._conn.send

        def spy(msg):
            if msg[0].startswith('push'):
                memories.append(msg[1] if msg[0] == 'push_shared' else None)
            send(msg)
        monkeypatch.setattr(ap._conn, 'send', spy, raising=False)
        got = []
        for probes, blocks in pieces:           # two outstanding at a time, alternating
            ap.push(probes, blocks)
            if ap.outstanding == 2:
                got.append(ap.results())
        got += [ap.results() for _ in range(ap.outstanding)]
        assert ap.ready() and ap.results() == []
    assert memories == [0, 1, 0, 1, 0]
    assert [repr(g) for g in got] == [repr(r) for r in ref]


def test_the_overlap_figures_count_the_waits_of_each_side(rotor_blocks):  # noqa: F811
    import time
    pieces = _pieces(*rotor_blocks)
    with S.AnalyzerProcess(values()) as ap:
        for probes, blocks in pieces[:3]:
            ap.push(probes, blocks)
            ap.results()                    # at once: the caller waits for the analysis
            time.sleep(0.2)                 # the child waits for the next push
        ap.close()
    assert ap.waited_s > 0.0
    # idle from the first push on: the two pauses before the 2nd and 3rd pushes and the one
    # before close(), not the wait for the first push
    assert 3 * 0.2 <= ap.child_idle_s < 3 * 0.2 + 0.5


def test_a_push_to_a_child_that_ended_raises_runtime_error(rotor_blocks):  # noqa: F811
    probes, blocks = _pieces(*rotor_blocks)[0]
    ap = S.AnalyzerProcess(values())
    ap._proc.kill()
    ap._proc.join(timeout=10)
    with pytest.raises(RuntimeError, match='ended unexpectedly'):
        ap.push(probes, blocks)
        ap.results()                        # (the push may still fit in the pipe's buffer)
    ap.__exit__(RuntimeError, None, None)
