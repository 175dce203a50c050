"""The classifier's compiled 0-1 test (analysis/classify.zero_one_k) is chaos.zero_one_test
bit for bit, so the motion reports do not depend on which one ran (issue 18: the offline
engine's analyzer child).
"""
import math

import numpy as np
import pytest

from rod_rotor_sim.analysis import chaos, classify


def _sequences():
    rng = np.random.default_rng(18)
    out = [rng.normal(size=n) for n in (20, 21, 27, 33, 40, 63, 64, 65, 96, 128, 129)]
    out += [np.cumsum(rng.normal(size=n)) for n in (24, 64, 100)]           # a random walk
    x, logistic = 0.3, []
    for _ in range(64):                                                      # chaotic
        x = 3.99 * x * (1.0 - x)
        logistic.append(x)
    out.append(np.array(logistic))
    j = np.arange(64)
    out.append(np.cos(2 * math.pi * (math.sqrt(5) - 1) / 2 * j) * 1e-5)    # quasi-periodic
    out.append(np.sin(0.5 * math.pi * j) + 3.0)                            # period 4
    return out


@pytest.mark.parametrize('phi', _sequences(), ids=lambda p: str(len(p)))
def test_compiled_zero_one_test_equals_chaos_bit_for_bit(phi):
    assert classify.zero_one_k(phi) == chaos.zero_one_test(phi)


def test_constant_short_and_long_records():
    assert classify.zero_one_k(np.full(40, 2.5)) == 0.0
    long = np.random.default_rng(1).normal(size=300)        # beyond 8-accumulator sums
    assert classify.zero_one_k(long) == chaos.zero_one_test(long)
    with pytest.raises(ValueError):
        classify.zero_one_k(np.arange(10.0))               # too short, as chaos says
    # the regimes are told apart (Gottwald & Melbourne: K -> 1 chaotic, -> 0 regular)
    seqs = _sequences()
    assert classify.zero_one_k(seqs[-3]) > 0.8              # logistic map at r = 3.99
    assert classify.zero_one_k(seqs[-2]) < 0.2              # quasi-periodic


def test_return_distances_of_all_periods_at_once_equal_one_period_at_a_time():
    rng = np.random.default_rng(7)
    for m in range(1, 40):
        for dim in (1, 2, 3):
            pts = rng.normal(size=(m, dim))
            want = np.full(8, np.inf)
            for n in range(1, 9):
                if m >= 2 * n + 1:
                    want[n - 1] = np.sqrt(((pts[n:] - pts[:-n]) ** 2).sum(axis=1)).max()
            np.testing.assert_array_equal(classify.return_distances(pts, 8), want)
    # a period-3 orbit returns exactly after 3 revolutions
    orbit = np.tile(rng.normal(size=(3, 2)), (7, 1))
    assert classify.return_distances(orbit, 8)[2] == 0.0
