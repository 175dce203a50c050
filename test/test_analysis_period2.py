"""Issue 5's classifier checks on systems with a known answer.

"A run classified period-2 really has two clusters and a 0.5X line; a linear, lightly forced run
is period-1."  The rotor model gives no clean period-2, so the reference is the forced Duffing
oscillator x'' + 0.3 x' - x + x^3 = g cos(1.2 t), whose period-doubling route is textbook
(Guckenheimer & Holmes; the standard parameter set): g = 0.20 period-1, 0.28 period-2,
0.29 period-4, 0.50 chaotic.  One forcing period plays the part of one revolution.
"""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rod_rotor_sim.analysis import classify, spectra

SPP = 64            # samples per forcing period
W = 1.2


def _duffing(g, n_keep=100, n_trans=200, x0=(1.0, 0.0)):
    T = 2 * math.pi / W
    t = np.arange(n_trans * SPP, (n_trans + n_keep) * SPP) * T / SPP
    sol = solve_ivp(lambda tt, s: [s[1], -0.3 * s[1] + s[0] - s[0] ** 3 + g * math.cos(W * tt)],
                    (0.0, t[-1]), list(x0), t_eval=t, rtol=1e-9, atol=1e-11, method='DOP853')
    x, v = sol.y
    return x, v


def _classify(x, v):
    pts = np.c_[x[::SPP], v[::SPP]]                 # once per forcing period
    return classify.classify_motion(pts, x=x, fs=SPP, running_hz=1.0), pts


def _order_ratio(x, order):
    s = spectra.amplitude_spectrum(x, SPP, running_hz=1.0)
    return s.at_order(order) / s.at_order(1.0)


@pytest.fixture(scope='module')
def duffing():
    return {g: _duffing(g) for g in (0.20, 0.28, 0.29, 0.50)}


def test_period_2_has_two_clusters_and_a_half_order_line(duffing):
    x, v = duffing[0.28]
    c, pts = _classify(x, v)
    assert c.motion == 'period-2' and c.period == 2 and c.confidence > 0.9
    # two clusters: every Poincaré point is within the tolerance of one of the two centres,
    # and the centres are far apart compared with it
    assert c.points.shape == (2, 2)
    d = np.linalg.norm(pts[:, None, :] - c.points[None, :, :], axis=2)
    assert d.min(axis=1).max() < c.details['tol']
    assert c.details['cluster_separation'] > 20 * c.details['tol']
    assert np.bincount(d.argmin(axis=1)).tolist() == [50, 50]
    # a 0.5X line that is no window leakage, and the classifier's spectrum agrees
    assert _order_ratio(x, 0.5) > 0.05
    assert c.details['spectrum_harmonic']


def test_period_1_has_one_cluster_and_no_half_order_line(duffing):
    x, v = duffing[0.20]
    c, pts = _classify(x, v)
    assert c.motion == 'period-1' and c.points.shape == (1, 2)
    assert np.linalg.norm(pts - c.points[0], axis=1).max() < c.details['tol']
    assert _order_ratio(x, 0.5) < 1e-4


def test_period_doubling_continues_to_period_4_and_chaos(duffing):
    c4, _ = _classify(*duffing[0.29])
    assert c4.motion == 'period-4'
    assert _order_ratio(duffing[0.29][0], 0.25) > 1e-3
    cc, _ = _classify(*duffing[0.50])
    # the 0-1 test is decisive here (K ~ 0.95); the spectral line fraction of a
    # 100-period record alone would call it quasi-periodic
    assert cc.details['zero_one_K'] > 0.8
    assert cc.motion == 'chaotic'


def test_linear_lightly_forced_oscillator_is_period_1():
    # x'' + 0.1 x' + x = 0.01 cos(1.3 t): one harmonic response, one Poincaré cluster
    w = 1.3
    T = 2 * math.pi / w
    t = np.arange(300 * SPP, 400 * SPP) * T / SPP
    sol = solve_ivp(lambda tt, s: [s[1], -0.1 * s[1] - s[0] + 0.01 * math.cos(w * tt)],
                    (0.0, t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-13)
    x, v = sol.y
    c = classify.classify_motion(np.c_[x[::SPP], v[::SPP]], x=x, fs=SPP, running_hz=1.0)
    assert c.motion == 'period-1' and c.confidence > 0.9
    assert c.dominant_order == pytest.approx(1.0, abs=0.01)
    assert _order_ratio(x, 0.5) < 1e-4


def test_rotor_lightly_forced_is_period_1():
    # the rotor itself, lightly forced (e = 0.01 c) below the whirl onset, short film
    from rod_rotor_sim.analysis import sweep
    from rod_rotor_sim.analysis.reproduce import Job, Settings, run_job
    st = Settings(transient=100, samples=40, spr=64, workers=1)
    recs = run_job(Job('t', 'eccentricity', [0.01], sweep.si_updates(
        'speed', 0.9, __import__('rod_rotor_sim.params', fromlist=['x']).load_config(
            'paper_rotor.yaml')), 'short', keep=(0.01,)), st)
    r = recs[0]
    assert r['status'] == 'ok'
    assert r['stations']['bearing_a']['motion'] == 'period-1'
    from rod_rotor_sim.analysis.reproduce import crosscheck
    cc = crosscheck(r)
    assert cc['clusters'] == 1 and cc['half_ratio'] < 1e-3
