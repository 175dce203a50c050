"""FDM reference against Raimondi & Boyd, the short/long limits and exact LCP properties."""
import math
from pathlib import Path

import numpy as np
import pytest

from rod_rotor_sim.bearing import film_force
from rod_rotor_sim.bearing.fdm import FDMGrid, fdm_rt

#: Raimondi & Boyd (1958), L/D = 1, Swift-Stieber film from h_max (source in the file's header)
RB = Path(__file__).with_name('data') / 'raimondi_boyd_LD1.csv'


def _rb_rows():
    return np.genfromtxt(RB, delimiter=',', comments='#', skip_header=4)


@pytest.mark.parametrize('row', list(_rb_rows()), ids=lambda r: f'eps={r[1]}')
def test_fdm_matches_raimondi_boyd(row):
    ld, eps, S, att = row
    fr, ft = fdm_rt(eps, 0.0, 0.0, ld, film='inlet')
    s = 1.0 / (math.pi * math.hypot(fr, ft))
    assert s == pytest.approx(S, rel=0.02)
    assert math.degrees(math.atan2(-ft, fr)) == pytest.approx(att, abs=1.0)


@pytest.mark.parametrize('state', [(0.5, 0.0, 0.0), (0.7, 0.2, -0.1), (0.3, -0.15, 0.2)])
def test_short_bearing_limit(state):
    # L/D -> 0: Reynolds and half-Sommerfeld FDM both tend to Ocvirk's pi-film solution
    eps, vr, vt = state
    th = 0.3
    X, Y = eps * math.sin(th), eps * math.cos(th)
    Xd = vr * math.sin(th) + vt * math.cos(th)
    Yd = vr * math.cos(th) - vt * math.sin(th)
    ref = np.array(film_force('short', X, Y, Xd, Yd, 0.05))
    for model in ('fdm', 'fdm-gumbel'):
        got = np.array(film_force(model, X, Y, Xd, Yd, 0.05, n_lam=16))
        assert np.linalg.norm(got - ref) < 0.012 * np.linalg.norm(ref)   # measured <= 0.65 %


def test_long_bearing_limit_converges():
    # L/D -> infinity: with the film starting at h_max (inlet) the static FDM force tends to
    # the long bearing with Reynolds end condition (zone 'paper': phi_a = 0); the error of a
    # finite bearing decays like D/L.
    eps = 0.6
    ref = np.array(film_force('long', 0.0, eps, 0.0, 0.0, 1.0, zone='paper'))
    errs = []
    for ld in (8.0, 32.0):
        got = np.array(film_force('fdm', 0.0, eps, 0.0, 0.0, ld, film='inlet', n_phi=120,
                                  n_lam=48))
        errs.append(np.linalg.norm(got - ref) / np.linalg.norm(ref))
    assert errs[1] < 0.035 and errs[1] < 0.35 * errs[0]   # measured 0.104 -> 0.028


def test_pressure_symmetric_in_lambda_without_assuming_it():
    g = FDMGrid(0.6, 0.8, n_phi=90, n_lam=21, full_lambda=True)
    P, _ = g.pressure(0.7)
    P = P.reshape(g.n, g.m)
    assert P.max() > 0
    assert np.allclose(P, P[:, ::-1], atol=1e-10 * P.max())
    # and agrees with the half-domain solution using the symmetry
    half = FDMGrid(0.6, 0.8, n_phi=90, n_lam=11)
    assert np.allclose(g.solve(0.7)[:2], half.solve(0.7)[:2], rtol=0.02)


def test_lcp_complementarity_and_positive_homogeneity():
    eps, vr, vt = 0.55, 0.12, 0.05
    g = FDMGrid(eps, 1.0, n_phi=120, n_lam=16)
    P, _ = g.pressure(0.4)
    f = math.cos(0.4) * g.fs - math.sin(0.4) * g.fc
    w = g.A @ P - f
    scale = np.abs(f).max()
    assert P.min() >= 0 and w.min() > -1e-9 * scale and abs(P @ w) < 1e-9 * scale * P.sum()
    # doubling rho at fixed phi0 doubles the force: vr -> 2 vr, vt -> 2 vt - eps/2
    f1 = np.array(fdm_rt(eps, vr, vt, 1.0, n_phi=120, n_lam=16))
    f2 = np.array(fdm_rt(eps, 2 * vr, 2 * vt - eps / 2, 1.0, n_phi=120, n_lam=16))
    assert np.allclose(f2, 2 * f1, rtol=1e-9)


@pytest.mark.parametrize('model', ['fdm', 'fdm-gumbel'])
def test_fdm_rotation_equivariance_and_squeeze_dissipation(model):
    kw = dict(n_phi=90, n_lam=12)
    state = np.array([0.3, 0.45, 0.12, -0.2])
    f0 = np.array(film_force(model, *state, 0.8, **kw))
    c, s = math.cos(1.1), math.sin(1.1)
    rot = np.array([[c, s], [-s, c]])
    f1 = np.array(film_force(model, *(rot @ state[:2]), *(rot @ state[2:]), 0.8, **kw))
    assert np.allclose(f1, rot @ f0, rtol=1e-8, atol=1e-12)
    er = np.array([math.sin(0.4), math.cos(0.4)])
    et = np.array([math.cos(0.4), -math.sin(0.4)])
    for v in (0.3, -0.3):
        f = np.array(film_force(model, *(0.5 * er), *(v * er + 0.25 * et), 0.8, **kw))
        assert -f @ (v * er) < 0.0
