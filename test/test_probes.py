"""The API 670 probe model (pure numerics)."""
import math

import numpy as np
import pytest

from rod_rotor_sim.nodes.probes import ProbePair, runout_pattern


def test_centred_journal_reads_the_gap_voltage():
    p = ProbePair()
    vx, vy = p.voltages(0.0, 0.0, 0.0)
    assert vx == pytest.approx(-7.87 * 1.27)
    assert vy == pytest.approx(-7.87 * 1.27)
    assert p.zero_voltage == pytest.approx(-9.9949)


def test_probes_are_90_degrees_apart_45_from_vertical():
    p = ProbePair()
    ux = np.array(p.direction(p.x_angle))
    uy = np.array(p.direction(p.y_angle))
    assert ux @ uy == pytest.approx(0.0, abs=1e-12)
    top = np.array([0.0, -1.0])            # y is down: top dead centre is -y
    assert math.degrees(math.acos(ux @ top)) == pytest.approx(45.0)
    assert math.degrees(math.acos(uy @ top)) == pytest.approx(45.0)
    assert ux[0] > 0 > uy[0]               # X probe on the +x side


def test_motion_toward_a_probe_makes_its_voltage_less_negative():
    p = ProbePair()
    d = 10e-6
    ux, uy = p.direction(p.x_angle)
    vx, vy = p.voltages(d * ux, d * uy, 0.0)
    assert vx - p.zero_voltage == pytest.approx(7.87e3 * d)     # 7.87 V/mm
    assert vy == pytest.approx(p.zero_voltage)                  # orthogonal probe unmoved


def test_voltages_invert_to_the_displacement():
    p = ProbePair(x_angle=math.radians(30), y_angle=math.radians(-60))
    rng = np.random.default_rng(1)
    x, y = rng.normal(0, 50e-6, 100), rng.normal(0, 50e-6, 100)
    xr, yr = p.displacement(*p.voltages(x, y, 0.0))
    np.testing.assert_allclose(xr, x, atol=1e-15)
    np.testing.assert_allclose(yr, y, atol=1e-15)


def test_runout_is_once_per_rev_with_the_requested_peak_to_peak_and_90_deg_apart():
    p = ProbePair(runout_pp=5e-6)
    angle = np.linspace(0, 4 * math.pi, 2001)
    vx, vy = p.voltages(np.zeros_like(angle), np.zeros_like(angle), angle)
    assert np.ptp(vx) == pytest.approx(7.87e3 * 5e-6, rel=1e-3)
    # the Y probe sees the same surface a quarter turn later
    shift = np.interp(angle + p.x_angle - p.y_angle, angle, vx)
    ok = angle + p.x_angle - p.y_angle <= angle[-1]
    np.testing.assert_allclose(vy[ok], shift[ok], atol=1e-6)
    assert np.ptp(runout_pattern(angle)) == pytest.approx(1.0, rel=1e-4)


def test_noise_has_the_requested_rms_and_is_reproducible():
    a = ProbePair(noise_v=0.05, seed=3).voltages(np.zeros(20000), np.zeros(20000), 0.0)[0]
    b = ProbePair(noise_v=0.05, seed=3).voltages(np.zeros(20000), np.zeros(20000), 0.0)[0]
    assert np.std(a) == pytest.approx(0.05, rel=0.03)
    np.testing.assert_array_equal(a, b)


def test_from_params_units():
    vals = {'probes.sensitivity_v_per_mm': 7.87, 'probes.gap_mm': 1.0, 'probes.x_angle_deg': 45.0,
            'probes.y_angle_deg': -45.0, 'probes.noise_v': 0.0, 'probes.runout_um': 2.0,
            'probes.seed': 0}
    p = ProbePair.from_params(vals)
    assert p.sensitivity == 7870.0 and p.gap == 1e-3 and p.runout_pp == pytest.approx(2e-6)


def test_glitches_are_single_sample_spikes_at_the_requested_rate():
    p = ProbePair(glitch_rate=50.0, glitch_v=2.0, seed=3)
    n, dt = 200_000, 1e-3                     # 200 s at 1 kHz -> ~10,000 spikes per probe
    vx, vy = p.voltages(np.zeros(n), np.zeros(n), np.zeros(n), dt)
    for v in (vx, vy):
        dev = v - p.zero_voltage
        hits = np.abs(dev) > 1.0
        assert np.allclose(np.abs(dev[hits]), 2.0)              # the spike size, both signs
        assert 0.3 < np.mean(dev[hits] > 0) < 0.7
        assert hits.sum() == pytest.approx(50.0 * n * dt, rel=0.05)
        assert np.allclose(dev[~hits], 0.0)                     # nothing else changes
    # no sample spacing given (a single reading): no glitches
    assert ProbePair(glitch_rate=1e3).voltages(0.0, 0.0, 0.0)[0] == pytest.approx(-9.9949)


def test_noise_and_glitches_do_not_depend_on_how_the_samples_are_split_into_blocks():
    # the live rig advances in wall-clock ticks, the offline engine in chunks: the same
    # samples must get the same noise and glitches, whatever the blocks
    rng = np.random.default_rng(7)
    x, y = rng.normal(size=(2, 300)) * 1e-5
    angle = np.linspace(0.0, 60.0, 300)

    def run(cuts):
        p = ProbePair(noise_v=0.05, glitch_rate=200.0, glitch_v=2.0, seed=11)
        parts = [p.voltages(x[a:b], y[a:b], angle[a:b], 1e-3)
                 for a, b in zip([0] + cuts, cuts + [300])]
        return np.concatenate([v[0] for v in parts]), np.concatenate([v[1] for v in parts])
    whole = run([])
    split = run([17, 18, 150, 299])
    assert np.array_equal(whole[0], split[0]) and np.array_equal(whole[1], split[1])
    # and they are there: noise at its rms, some glitches of the set size
    clean = ProbePair(seed=11).voltages(x, y, angle, 1e-3)
    d = whole[0] - clean[0]
    assert 0.03 < np.std(d[np.abs(d) < 1.0]) < 0.07
    assert 10 < np.count_nonzero(np.abs(d) > 1.0) < 150
