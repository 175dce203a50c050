"""Reproduction report: a small section in the default run, the full --quick set opt-in."""
import pytest

from rod_rotor_sim.analysis import reproduce


def _tiny():
    return reproduce.Settings(transient=30, samples=24, spr=64, points=3, workers=1,
                              bearing='short', variants=('paper',))


def test_report_for_the_rod_versus_integral_claim(tmp_path):
    path, claims = reproduce.reproduce(tmp_path, quick=True, only=['integral'],
                                       settings=_tiny(), log=lambda *_: None)
    assert [c.key for c in claims] == ['integral']
    text = path.read_text()
    assert 'Fig. 8' in text and '**Verdict:' in text
    # one row of evidence per speed and rotor reading, with a motion and an amplitude
    assert sum('disk 1' in n for n in claims[0].notes) == 6
    assert claims[0].verdict.startswith(('reproduced', 'not reproduced'))
    for name in claims[0].figures:
        assert (tmp_path / name).stat().st_size > 1000


def test_sample_value_verdicts():
    expected = {0.9: 'P1', 1.1: 'P2'}
    v, lines = reproduce._verdict(expected, {'a': {0.9: 'period-1', 1.1: 'period-2'},
                                             'b': {0.9: 'period-1', 1.1: 'chaotic'}})
    assert v == 'reproduced with variant `a`'
    v, _ = reproduce._verdict(expected, {'b': {0.9: 'quasi-periodic', 1.1: 'chaotic'}})
    assert v.startswith('not reproduced')
    v, _ = reproduce._verdict(expected, {'b': {0.9: 'period-1', 1.1: 'rub(period-2)'}})
    assert 'partial' in v


@pytest.mark.slow
def test_quick_reproduction_runs_every_section(tmp_path):
    from rod_rotor_sim.cli import main
    assert main(['reproduce', '--out', str(tmp_path), '--quick']) == 0
    text = (tmp_path / 'REPRODUCTION.md').read_text()
    for fig in ('Figs. 9-17', 'Figs. 18-26', 'Figs. 27-32', 'Fig. 33', 'Fig. 34', 'Fig. 8',
                'Figs. 6-7'):
        assert fig in text
    assert len(list(tmp_path.glob('*.png'))) >= 10
