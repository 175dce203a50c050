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
    # pushes while the child is busy go through the pipe (the memory may still be read)
    used.clear()
    with S.AnalyzerProcess(values()) as ap:
        for probes, blocks in pieces:
            ap.push(probes, blocks)
        rest = ap.close()
    assert used == [via_shared]             # only the first push, to an idle child
    assert repr(rest) == repr([r for group in ref for r in group])
