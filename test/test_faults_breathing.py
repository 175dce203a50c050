"""Breathing joint / crack (docs/MODEL.md 13.3): open (asymmetric shaft), Mayes-Davies cosine
and Gasch switching breathing.

References, on the rotor reduced to a Jeffcott rotor (test_faults_bow.jeffcott_params):
* the closed-form steady response of the open-crack (asymmetric) Jeffcott rotor under gravity,
  ``z = z0 + z2 e^{2i phi}`` exactly (derived in docs/MODEL.md 13.3);
* the quasi-static limit at slow roll of every breathing model: the static deflection of the
  shaft whose stiffness in the weak direction is lost while the joint is open (Sherman-Morrison
  inverse of ``k (I - g a n n^T)``), i.e. gravity-driven breathing.
On the paper rotor: a run-up shows 2X resonating at half and 3X at a third of the 1X critical.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rod_rotor_sim.params import ConfigError, RotorParams
from rod_rotor_sim.rotor.simulation import Simulation
from test_faults_bow import K11, M_DISK, W_N, jeffcott_params, steps_per_rev

G = 9.81


def disk_deflection(b, station=0):
    """Complex deflection z = y + i x [m] of disk ``station`` from the bearing chord."""
    a = (1.3, 1.7)[station] / 3.0
    ix, iy = (2, 3) if station == 0 else (6, 7)
    q = b.q
    x = q[:, ix] - (1 - a) * q[:, 0] - a * q[:, 10]
    y = q[:, iy] - (1 - a) * q[:, 1] - a * q[:, 11]
    return y + 1j * x


def harmonics(z, phi, kmax=4):
    """Least-squares Z_k of ``z = sum_k Z_k e^{i k phi}``, k = -kmax ... kmax (dict)."""
    ks = np.arange(-kmax, kmax + 1)
    basis = np.exp(1j * np.outer(phi, ks))
    coef = np.linalg.lstsq(basis, z, rcond=None)[0]
    return dict(zip(ks.tolist(), coef))


def run(model, ratio, loss, angle_deg, zeta=0.05, settle_s=1.0, revs=20):
    rpm = ratio * W_N * 30.0 / math.pi
    p = jeffcott_params(zeta, speed_rpm=rpm, **{
        'breathing.model': model, 'breathing.stiffness_loss': loss,
        'breathing.angle_deg': angle_deg})
    sim = Simulation(p, initial_state='static')
    sim.advance(int(settle_s / sim.dt))
    return sim.advance(steps_per_rev(sim, rpm) * revs)


@pytest.mark.parametrize('ratio', [0.3, 0.474, 0.7])
def test_open_crack_matches_the_asymmetric_jeffcott_closed_form(ratio):
    zeta, loss, gam = 0.05, 0.2, 40.0
    b = run('open', ratio, loss, gam, zeta)
    h = harmonics(disk_deflection(b), b.angle)
    # m z'' + c z' + k (1 - a/2) z - (k a/2) e^{2i(phi + gam)} conj(z) = m g  (z = y + i x)
    # => z = z0 + z2 e^{2 i phi} exactly, with D2 = k (1 - a/2) - 4 m w^2 + 2 i c w:
    w, k, m = ratio * W_N, K11, M_DISK
    c = 2.0 * zeta / W_N * k                       # C = beta K
    d2 = k * (1 - loss / 2) - 4 * m * w * w + 2j * c * w
    z0 = m * G / (k * (1 - loss / 2) - (k * loss / 2) ** 2 / np.conj(d2))
    z2 = (k * loss / 2) * np.exp(2j * math.radians(gam)) * np.conj(z0) / d2
    assert abs(h[0] - z0) < 3e-3 * abs(z0), (h[0], z0)
    assert abs(h[2] - z2) < 0.015 * abs(z2), (h[2], z2)
    for kk in (-2, -1, 1, 3):                      # nothing else at steady state
        assert abs(h[kk]) < 0.02 * abs(z2), (kk, h[kk])


def quasi_static(model, phi, loss, gam):
    """Slow-roll deflection z(phi) [m] of the Jeffcott disk: k (I - g a n n^T) u = m g e_y,
    u = (m g/k)(e_y + g a/(1 - g a) (n . e_y) n) (Sherman-Morrison), g by the model (cosine:
    solved for the angle between n and u by fixed-point iteration).
    """
    psi = phi + math.radians(gam)
    nx, ny = np.sin(psi), np.cos(psi)
    u0 = M_DISK * G / K11
    if model == 'open':
        g = np.ones_like(phi)
    elif model == 'switching':
        g = (ny > 0).astype(float)                 # u . n has the sign of n . e_y
    else:
        g = 0.5 * (1 + ny)
        for _ in range(50):
            f = g * loss / (1 - g * loss)
            ux, uy = f * ny * nx, 1 + f * ny * ny
            g = 0.5 * (1 + (ux * nx + uy * ny) / np.hypot(ux, uy))
    f = g * loss / (1 - g * loss)
    return u0 * ((1 + f * ny * ny) + 1j * (f * ny * nx))


@pytest.mark.parametrize('model', ['open', 'cosine', 'switching'])
def test_gravity_driven_breathing_at_slow_roll_is_the_quasi_static_closed_form(model):
    loss, gam, ratio = 0.3, 20.0, 0.04
    b = run(model, ratio, loss, gam, settle_s=1.0, revs=2)
    z = disk_deflection(b)
    ref = quasi_static(model, b.angle, loss, gam)
    span = np.ptp(np.abs(ref)) + np.ptp(ref.real) + np.ptp(ref.imag)
    assert np.max(np.abs(z - ref)) < 0.03 * span, (model, np.max(np.abs(z - ref)), span)
    if model == 'switching':       # the closed joint is the intact shaft: sag = m g / k
        closed = np.cos(b.angle + math.radians(gam)) < -0.3
        assert np.allclose(z[closed], M_DISK * G / K11, rtol=0.01, atol=0.01 * span)


def _order(t, phi, y, order, revs=4):
    """Per window of ``revs`` revolutions: (mean rpm, |order-X amplitude| [m]) of y."""
    n_rev = int((phi[-1] - phi[0]) / (2 * np.pi)) // revs
    out = []
    for i in range(n_rev):
        m = (phi >= phi[0] + 2 * np.pi * revs * i) & (phi < phi[0] + 2 * np.pi * revs * (i + 1))
        e = np.exp(-1j * order * phi[m])
        basis = np.column_stack([np.ones(m.sum()), e, np.conj(e)])
        c = np.linalg.lstsq(basis, y[m] + 0j, rcond=None)[0]
        rpm = 60.0 * revs / (t[m][-1] - t[m][0]) * (m.sum() - 1) / m.sum()
        out.append((rpm, 2 * abs(c[1])))
    return np.array(out)


def test_switching_run_up_2x_at_half_and_3x_at_a_third_of_the_critical():
    p = RotorParams().with_updates({'speed_rpm': 300.0, 'shaft.damping_beta': 6e-5})
    sim = Simulation(p, initial_state='static')
    sim.set_breathing('switching', 0.1, 0.0)      # at run time, as the parameter service
    sim.advance(int(1.0 / sim.dt))
    sim.set_speed_rpm(2300.0, 80.0)
    parts = []
    while sim.speed_rpm < 2299.0:
        b = sim.advance(20000)
        parts.append((b.t.copy(), b.angle.copy(), b.q[:, 3].copy()))
    t, phi, y = (np.concatenate([p_[i] for p_ in parts]) for i in range(3))
    x1, x2, x3 = (_order(t, phi, y, k) for k in (1, 2, 3))
    n1 = x1[np.argmax(x1[:, 1]), 0]               # the first critical (1X peak, unbalance)
    n2 = x2[np.argmax(x2[:, 1]), 0]
    low = x3[:, 0] < 0.8 * n1                     # 3X: its own peak, below the critical
    n3 = x3[low][np.argmax(x3[low, 1]), 0]
    assert 1650.0 < n1 < 1950.0, n1
    assert abs(n2 / n1 - 0.5) < 0.03, (n1, n2)
    assert abs(n3 / n1 - 1.0 / 3.0) < 0.03, (n1, n3)
    print(f'1X peak {n1:.0f} rpm, 2X peak {n2:.0f} rpm ({x2[:, 1].max() * 1e6:.1f} um), '
          f'3X peak {n3:.0f} rpm ({x3[low, 1].max() * 1e6:.1f} um)')
    # the 2X resonance: 2X there several times its level at 300 rpm and well above the intact
    # rotor's 2X (film nonlinearity only) at the same speed
    assert x2[:, 1].max() > 5 * x2[0, 1]
    intact = Simulation(p.with_updates({'speed_rpm': float(n2)}), initial_state='static')
    intact.advance(int(1.5 / intact.dt))
    bi = intact.advance(steps_per_rev(intact, n2) * 9)
    a2 = _order(bi.t, bi.angle, bi.q[:, 3], 2, revs=8)[0, 1]
    print(f'intact rotor at {n2:.0f} rpm: 2X {a2 * 1e6:.2f} um')
    assert x2[:, 1].max() > 3.0 * a2, (x2[:, 1].max(), a2)
    with pytest.raises(ConfigError):
        sim.set_breathing('gasch')
    with pytest.raises(ConfigError):
        sim.set_breathing(stiffness_loss=0.9)
