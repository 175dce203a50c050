"""Analysis core on signals with known answers (no rotor, no ROS)."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rod_rotor_sim.analysis import chaos, classify, poincare, spectra

TWO_PI = 2 * math.pi


# ------------------------------------------------------------------ Poincaré sections
def test_from_angle_on_grid_returns_samples_exactly():
    spr = 32
    angle = TWO_PI * np.arange(10 * spr) / spr
    x = np.sin(angle / 2) + 0.1 * np.arange(angle.size)
    px = poincare.from_angle(angle, x)
    assert px.shape == (10,)
    np.testing.assert_array_equal(px, x[::spr])


def test_from_angle_between_samples_and_two_signals():
    # a slightly irrational step: section instants fall between samples
    angle = np.arange(0, 20 * TWO_PI, 0.0731) + 0.01
    x, y = np.cos(1.5 * angle), np.sin(1.5 * angle)
    px, py = poincare.from_angle(angle, x, y)
    k = np.arange(1, px.size + 1)
    np.testing.assert_allclose(px, np.cos(1.5 * TWO_PI * k), atol=2e-5)
    np.testing.assert_allclose(py, np.sin(1.5 * TWO_PI * k), atol=2e-5)
    # a (n, k) signal comes out as (m, k)
    both = poincare.from_angle(angle, np.c_[x, y])
    np.testing.assert_allclose(both, np.c_[px, py])


def test_keyphasor_interpolation_recovers_analytic_section():
    fs, f_run = 2000.0, 37.3                    # 53.6 samples per revolution, keys off-grid
    t = np.arange(0, 1.0, 1 / fs)
    x = 3e-5 * np.cos(TWO_PI * 0.47 * f_run * t + 0.3) + 1e-5 * np.sin(TWO_PI * f_run * t)
    keys = (np.arange(40) + 0.25) / f_run
    sec = poincare.from_keyphasor(t, x, keys)
    exact = (3e-5 * np.cos(TWO_PI * 0.47 * f_run * keys + 0.3)
             + 1e-5 * np.sin(TWO_PI * f_run * keys))
    inside = keys <= t[-1]
    assert sec.shape == (inside.sum(),)
    # cubic interpolation: far below linear interpolation's error (~1e-7 here)
    assert np.max(np.abs(sec - exact[inside])) < 2e-9
    lin = np.interp(keys[inside], t, x)
    assert np.max(np.abs(lin - exact[inside])) > 10 * np.max(np.abs(sec - exact[inside]))
    # key instants from an angle stream
    angle = TWO_PI * f_run * t
    kt = poincare.keyphasor_times(t, angle)
    np.testing.assert_allclose(kt, np.arange(kt.size) / f_run, atol=1e-9)


# ------------------------------------------------------------------ spectra
def test_amplitude_spectrum_known_sinusoid_hz_and_orders():
    fs, f_run = 1024.0, 16.0
    t = np.arange(4096) / fs                     # 64 revolutions: every order on a bin
    x = 2.5e-5 * np.sin(TWO_PI * f_run * t + 0.4) + 0.8e-5 * np.cos(TWO_PI * 0.5 * f_run * t)
    s = spectra.amplitude_spectrum(x + 1e-3, fs, running_hz=f_run)
    k = np.argmax(s.amp)
    assert s.freq_hz[k] == pytest.approx(16.0)
    assert s.orders[k] == pytest.approx(1.0)
    assert s.amp[k] == pytest.approx(2.5e-5, rel=1e-3)
    assert s.at_order(0.5) == pytest.approx(0.8e-5, rel=1e-3)
    assert s.at_order(2.0) < 1e-9
    # off-bin tone: the flat-top window keeps the amplitude within a fraction of a percent
    x2 = 1.0 * np.sin(TWO_PI * 16.37 * t)
    s2 = spectra.amplitude_spectrum(x2, fs, window='flattop')
    assert s2.amp.max() == pytest.approx(1.0, rel=5e-3)
    # Welch averaging gives the same line amplitude for an on-bin tone
    s3 = spectra.amplitude_spectrum(x, fs, running_hz=f_run, method='welch', nperseg=1024)
    assert s3.at_order(1.0) == pytest.approx(2.5e-5, rel=1e-3)


@pytest.mark.parametrize('direction', [+1, -1])
def test_full_spectrum_circular_orbit_forward_and_reverse(direction):
    fs, f_run, r = 512.0, 8.0, 4e-5
    t = np.arange(2048) / fs
    ph = TWO_PI * f_run * t
    # rotation of this rotor: from +y towards +x  ->  forward orbit y = r cos, x = r sin
    y = r * np.cos(ph)
    x = direction * r * np.sin(ph)
    s = spectra.full_spectrum(x, y, fs, running_hz=f_run)
    fwd = s.amp[np.argmin(np.abs(s.orders - 1.0))]
    rev = s.amp[np.argmin(np.abs(s.orders + 1.0))]
    big, small = (fwd, rev) if direction > 0 else (rev, fwd)
    assert big == pytest.approx(r, rel=1e-6)
    assert small < 1e-6 * r


def test_full_spectrum_ellipse_splits_into_forward_and_reverse():
    fs, f_run = 256.0, 4.0
    t = np.arange(1024) / fs
    ph = TWO_PI * f_run * t
    a, b = 3.0, 1.0
    s = spectra.full_spectrum(b * np.sin(ph), a * np.cos(ph), fs, running_hz=f_run)
    assert s.amp[np.argmin(np.abs(s.orders - 1))] == pytest.approx((a + b) / 2, rel=1e-9)
    assert s.amp[np.argmin(np.abs(s.orders + 1))] == pytest.approx((a - b) / 2, rel=1e-9)


def test_order_amplitude_phase_relative_to_keyphasor():
    fs, f_run = 3000.0, 25.0
    t = np.arange(0, 0.8, 1 / fs)
    keys = np.arange(0, 0.8, 1 / f_run) + 0.004     # key pulse 0.1 rev after t = 0
    th = TWO_PI * f_run * (t - 0.004)
    x = 2.0 * np.cos(th - math.radians(30)) + 0.5 * np.cos(0.5 * th - math.radians(-60)) \
        + 0.2 * np.cos(2 * th - math.radians(100)) + 7.0
    oc = spectra.order_amplitude_phase(t, x, keys).as_dict()
    assert oc[1.0][0] == pytest.approx(2.0, rel=1e-6)
    assert oc[1.0][1] == pytest.approx(30.0, abs=1e-4)
    assert oc[0.5][0] == pytest.approx(0.5, rel=1e-6)
    assert oc[0.5][1] == pytest.approx(-60.0, abs=1e-4)
    assert oc[2.0] == pytest.approx((0.2, 100.0), rel=1e-5)


# ------------------------------------------------------------------ 0-1 test
def _logistic(r, n, x0=0.3, skip=200):
    x = np.empty(n + skip)
    x[0] = x0
    for i in range(n + skip - 1):
        x[i + 1] = r * x[i] * (1 - x[i])
    return x[skip:]


def test_zero_one_test_regular_vs_chaotic():
    assert chaos.zero_one_test(_logistic(4.0, 1000)) > 0.9
    assert chaos.zero_one_test(_logistic(3.5, 1000)) < 0.1          # period-4
    j = np.arange(1000)
    qp = np.cos(TWO_PI * 0.618034 * j) + 0.4 * np.cos(TWO_PI * 0.41421 * j)
    assert chaos.zero_one_test(qp) < 0.1
    assert chaos.zero_one_test(np.ones(100)) == 0.0


def _lorenz_poincare(n=600):
    def f(t, s):
        x, y, z = s
        return [10 * (y - x), x * (28 - z) - y, x * y - 8 / 3 * z]
    t = np.arange(0, n * 0.5 + 20, 0.5)
    sol = solve_ivp(f, (0, t[-1]), [1, 1, 1], t_eval=t, rtol=1e-9, atol=1e-9)
    return sol.y[0][40:]                               # coarse sampling (0.5 time units)


def test_zero_one_test_lorenz():
    assert chaos.zero_one_test(_lorenz_poincare()) > 0.8


# ------------------------------------------------------------------ classification
def _cycle(points, reps, noise=0.0, seed=0):
    pts = np.tile(np.asarray(points, float), (reps, 1))
    return pts + noise * np.random.default_rng(seed).standard_normal(pts.shape)


@pytest.mark.parametrize('n', [1, 2, 4, 8])
def test_period_n_poincare_sets(n):
    ang = TWO_PI * np.arange(n) / n
    cyc = np.c_[np.cos(ang), np.sin(ang)] * (1 + 0.1 * np.arange(n))[:, None]
    pts = _cycle(cyc, 120 // n, noise=1e-4)
    c = classify.classify_motion(pts, orbit_size=2.0)
    assert c.motion == f'period-{n}'
    assert c.period == n
    assert c.points.shape == (n, 2)
    assert c.confidence > 0.9
    # the returned points are the cycle (in cyclic order, up to a shift)
    shift = int(np.argmin(np.linalg.norm(cyc - c.points[0], axis=1)))
    np.testing.assert_allclose(np.roll(cyc, -shift, axis=0), c.points, atol=1e-3)


def test_period_tolerance_is_relative_to_orbit_size():
    pts = _cycle([[0.0, 0.0], [1.0, 0.0]], 40) * 1e-6            # metres, 1 um apart
    assert classify.classify_motion(pts, orbit_size=3e-6).motion == 'period-2'
    # same points seen on an orbit 1000x larger: the split is within tolerance -> period-1
    assert classify.classify_motion(pts, orbit_size=3e-3).motion == 'period-1'


def test_drifting_points_are_flagged_as_settling():
    # each return is within 1 % of the orbit but the point drifts by 20 % over the record
    pts = np.c_[np.linspace(0.0, 0.2, 60), np.zeros(60)]
    c = classify.classify_motion(pts, orbit_size=1.0)
    assert c.motion == 'period-1' and c.details['settling'] and c.confidence < 0.6
    assert not classify.classify_motion(pts[:1] * np.ones((60, 1)), orbit_size=1.0
                                        ).details['settling']


def test_multitone_period_4_with_spectrum():
    spr = 64
    th = TWO_PI * np.arange(200 * spr) / spr
    x = np.cos(th) + 0.3 * np.cos(th / 2) + 0.1 * np.cos(th / 4 + 0.2)
    y = np.sin(th) + 0.3 * np.sin(th / 2)
    px, py = poincare.from_angle(th, x, y)
    c = classify.classify_motion(np.c_[px, py], x=x, fs=spr, running_hz=1.0)
    assert c.motion == 'period-4'
    assert c.dominant_order == pytest.approx(1.0, abs=1e-3)
    assert c.details['spectrum_harmonic']


def test_quasi_periodic_two_incommensurate_tones():
    spr = 64
    th = TWO_PI * np.arange(300 * spr) / spr
    w2 = 0.5 * (math.sqrt(5) - 1)
    x = np.cos(th) + 0.3 * np.cos(w2 * th)
    y = np.sin(th) + 0.3 * np.sin(w2 * th)
    px, py = poincare.from_angle(th, x, y)
    c = classify.classify_motion(np.c_[px, py], x=x, fs=spr, running_hz=1.0)
    assert c.motion == 'quasi-periodic'
    assert c.period == 0
    assert c.details['zero_one_K'] < 0.2
    assert any(abs(o - w2) < 0.005 for o in c.details['incommensurate'])
    assert c.confidence > 0.8
    assert not c.details['settling'] and 0.8 < c.details['return_trend'] < 1.25


def test_chaotic_duffing_ueda():
    # Ueda's oscillator x'' + 0.05 x' + x^3 = 7.5 cos t: a classic chaotic attractor
    spr, trans, n = 64, 50, 300
    t = np.arange((trans + n) * spr) * TWO_PI / spr
    sol = solve_ivp(lambda tt, s: [s[1], -0.05 * s[1] - s[0] ** 3 + 7.5 * math.cos(tt)],
                    (0, t[-1]), [1.0, 0.0], t_eval=t, rtol=1e-9, atol=1e-11, method='DOP853')
    x, v = sol.y[:, trans * spr:]
    px, pv = poincare.from_angle(t[trans * spr:], x, v)
    c = classify.classify_motion(np.c_[px, pv], x=x, fs=spr / TWO_PI, running_hz=1 / TWO_PI)
    assert c.motion == 'chaotic'
    assert c.details['zero_one_K'] > 0.8
    assert c.confidence > 0.8 and not c.details['settling']
    # a small, well-damped forcing is a period-1 response
    sol = solve_ivp(lambda tt, s: [s[1], -0.3 * s[1] - s[0] ** 3 + 0.3 * math.cos(tt)],
                    (0, t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-12, method='DOP853')
    x, v = sol.y[:, trans * spr:]
    px, pv = poincare.from_angle(t[trans * spr:], x, v)
    c = classify.classify_motion(np.c_[px, pv], x=x, fs=spr / TWO_PI, running_hz=1 / TWO_PI)
    assert c.motion == 'period-1'


def test_logistic_chaos_without_spectrum_and_rub_flag():
    x = _logistic(4.0, 300)
    c = classify.classify_motion(x)
    assert c.motion == 'chaotic'
    c = classify.classify_motion(_cycle([[0.0], [1.0]], 30), contact=True)
    assert c.motion == 'rub'
    assert c.period == 2 and c.details['underlying'] == 'period-2'


def test_a_whip_still_building_up_is_not_a_confident_quasi_periodic_label():
    """The paper rotor at wbar 1.6 (above the whip threshold 1.51) from its static equilibrium:
    the half-frequency whirl grows out of the 1X orbit and locks in period-2 within ~100
    revolutions.  Revolutions 20..84 fail every return test (the points still move), yet they
    are no quasi-periodic torus: the return distance shrinks ~30x from the first half to the
    second.  The label is flagged as settling at confidence 0.55, not 1.0.
    """
    from rod_rotor_sim.params import load_config
    from rod_rotor_sim.rotor import Simulation
    sim = Simulation(load_config('paper_rotor.yaml', {'speed_rpm': 1.6 * 2141.8}),
                     initial_state='static')
    spr = sim.steps_per_rev
    q = np.asarray(sim.advance(100 * spr).q_dimless)
    pts = q[spr - 1::spr, :2]                       # bearing A, once per revolution
    c = classify.classify_motion(pts[20:84])
    assert c.period == 0 and c.details['settling']
    assert c.details['return_trend'] < classify.STATIONARY_RATIO[0]
    assert c.confidence <= 0.55
