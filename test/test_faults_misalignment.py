"""Coupling misalignment at the drive end (docs/MODEL.md 13.2).

References: the coupling force's closed form (complex notation, a different algebra from the
kernel's); the static preload against the two bearings' own equilibrium under the same loads
(SI film force of ``bearing.models.film_force_si`` and the two-support statics, no rotor
matrices); the signature on the paper rotor (centerline shift, 2X up).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import root

from rod_rotor_sim.bearing.models import film_force_si
from rod_rotor_sim.params import ConfigError, RotorParams
from rod_rotor_sim.rotor import _kernels_ped as KP
from rod_rotor_sim.rotor.simulation import Simulation

C = 195e-6
MIS = {'misalignment.coupling_stiffness': 2e7, 'misalignment.stiffness_ratio': 0.5,
       'misalignment.coupling_angle_deg': 25.0, 'misalignment.offset_x': 1e-4,
       'misalignment.offset_y': -3e-4}


def test_coupling_force_is_the_closed_form_static_plus_2x():
    p = RotorParams().with_updates(dict(MIS, **{'unbalance.disk_1.eccentricity': 0.0,
                                                'unbalance.disk_2.eccentricity': 0.0}))
    on = Simulation(p)
    off = Simulation(p.with_updates({'misalignment.coupling_stiffness': 0.0}))
    rng = np.random.default_rng(3)
    q = rng.normal(0.0, 0.2, 12)
    v = np.zeros(12)
    phis = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
    fz = []
    for phi in phis:
        f1, f0 = np.zeros(12), np.zeros(12)
        KP.force(q, v, 1.0, 0.0, phi, on._mid, on._pack, on._W, on._par, f1)
        KP.force(q, v, 1.0, 0.0, phi, off._mid, off._pack, off._W, off._par, f0)
        df = (f1 - f0) * on.scales.force                 # N
        assert np.allclose(df[2:10], 0.0) and np.allclose(df[10:], 0.0)   # at journal A only
        fz.append(df[1] + 1j * df[0])                    # z = y + i x
    fz = np.array(fz)
    # closed form: f_z = k (delta + kappa e^{2 i psi} conj(delta)), delta = d - w_A, z = y + ix
    k, kap, ang = 2e7, 0.5, math.radians(25.0)
    delta = (-3e-4 - q[1] * C) + 1j * (1e-4 - q[0] * C)
    ref = k * (delta + kap * np.exp(2j * (phis + ang)) * np.conj(delta))
    assert np.allclose(fz, ref, rtol=0, atol=1e-9 * abs(k * delta))
    spec = np.fft.fft(fz) / len(phis)
    assert abs(spec[0] - k * delta) < 1e-9 * abs(k * delta)                  # static preload
    assert abs(abs(spec[2]) - k * kap * abs(delta)) < 1e-9 * abs(k * delta)  # 2X, forward
    others = np.delete(np.abs(spec), [0, 2])
    assert others.max() < 1e-9 * abs(k * delta)


def test_angular_coupling_is_a_couple_on_the_chord():
    kt, ax, ay, kap, ang, span = 4e6, 3e-4, -2e-4, 0.5, math.radians(25.0), 3.0
    p = RotorParams().with_updates({
        'misalignment.coupling_bending_stiffness': kt, 'misalignment.angle_x': ax,
        'misalignment.angle_y': ay, 'misalignment.stiffness_ratio': kap,
        'misalignment.coupling_angle_deg': 25.0})
    on = Simulation(p)
    off = Simulation(p.with_updates({'misalignment.coupling_bending_stiffness': 0.0}))
    q = np.random.default_rng(5).normal(0.0, 0.2, 12)
    v = np.zeros(12)
    for phi in np.linspace(0.0, 2 * np.pi, 16, endpoint=False):
        f1, f0 = np.zeros(12), np.zeros(12)
        KP.force(q, v, 1.0, 0.0, phi, on._mid, on._pack, on._W, on._par, f1)
        KP.force(q, v, 1.0, 0.0, phi, off._mid, off._pack, off._W, off._par, f0)
        df = (f1 - f0) * on.scales.force
        assert np.allclose(df[2:10], 0.0, atol=1e-9)
        # slope mismatch alpha = a - (w_B - w_A)/l (z = y + i x), moment M = kt (alpha +
        # kappa e^{2 i psi} conj alpha): the couple -M/l on A, +M/l on B
        alpha = (ay - (q[11] - q[1]) * C / span) + 1j * (ax - (q[10] - q[0]) * C / span)
        m = kt * (alpha + kap * np.exp(2j * (phi + ang)) * np.conj(alpha))
        fb = df[11] + 1j * df[10]
        fa = df[1] + 1j * df[0]
        assert abs(fb - m / span) < 1e-9 * abs(m / span) and abs(fa + m / span) < 1e-9 * abs(m)


def test_static_preload_matches_the_bearings_own_equilibrium():
    kt, ax = 4e6, 2e-4           # angular part too: a couple -M/l, +M/l on the journals
    # contact.kb = kr = 0: the paper's joint spring acts on XO2 - XO1 and so resists a rigid
    # tilt of the whole rotor (docs/MODEL.md 1.3: 2 zero modes, not 4): a tilting preload would
    # be carried partly by it, and the two-support statics below would be off by ~1e-3
    p = RotorParams().with_updates(dict(MIS, **{'misalignment.coupling_bending_stiffness': kt,
                                                'misalignment.angle_y': ax, 'contact.kb': 0.0,
                                                'contact.kr': 0.0}))
    sim = Simulation(p)
    q = sim.static_equilibrium()
    # reference: two journals on their films, loads from two-support statics (the coupling's
    # force goes wholly to bearing A, its couple into both), weight per bearing = half the
    # rotor's (symmetric rotor)
    v = p.values
    g = v['gravity']
    w_half = 0.5 * g * (v['journal_a.mass'] + v['journal_b.mass'] + v['disk_1.mass']
                        + v['disk_2.mass'])
    omega = v['speed_rpm'] * math.pi / 30.0
    span = v['shaft.length']
    geo = (omega, v['bearing.radius'], v['bearing.length'], v['bearing.clearance'],
           v['bearing.viscosity'])

    def res(u):
        xa, ya, xb, yb = u * C
        fa = film_force_si('fast', xa, ya, 0.0, 0.0, *geo, film='periodic')
        fb = film_force_si('fast', xb, yb, 0.0, 0.0, *geo, film='periodic')
        mx = kt * (0.0 - (xb - xa) / span) / span          # k_theta (a - s)/l, N
        my = kt * (ax - (yb - ya) / span) / span
        ra = (fa[0] + 2e7 * (1e-4 - xa) - mx, fa[1] + w_half + 2e7 * (-3e-4 - ya) - my)
        rb = (fb[0] + mx, fb[1] + w_half + my)
        return np.array(ra + rb) / w_half

    sol = root(res, np.array([0.2, 0.1, 0.2, 0.1]), tol=1e-13)
    assert sol.success and np.max(np.abs(res(sol.x))) < 1e-10
    assert np.allclose(q[[0, 1, 10, 11]], sol.x, atol=1e-6), (q[[0, 1, 10, 11]], sol.x)
    # and it is a real preload: journal A moved by more than 10 % of the clearance
    q0 = Simulation(RotorParams()).static_equilibrium()
    assert math.hypot(q[0] - q0[0], q[1] - q0[1]) > 0.1


def _orders(b, ix, iy):
    """(DC x, DC y) [c] and the 1X and 2X amplitudes (max of x, y) [m] of one station."""
    e1 = np.exp(-1j * b.angle)
    x, y = b.q[:, ix], b.q[:, iy]
    a1 = max(abs(2 * np.mean(x * e1)), abs(2 * np.mean(y * e1)))
    a2 = max(abs(2 * np.mean(x * e1 * e1)), abs(2 * np.mean(y * e1 * e1)))
    return x.mean() / C, y.mean() / C, a1, a2


def _inner_loop(b) -> bool:
    """Whether journal A's orbit, forward 1X A e^{i phi} + forward 2X B e^{2 i phi}, loops."""
    e = np.exp(-1j * b.angle)
    z = b.q[:, 1] + 1j * b.q[:, 0]
    return 2 * abs(np.mean(z * e * e)) > abs(np.mean(z * e))


def test_misalignment_signature_centerline_shift_and_2x_set_at_runtime():
    # the coupling is part of the machine from the start; the driver moves at run time
    p = RotorParams().with_updates({'shaft.damping_beta': 6e-5,
                                    'misalignment.coupling_stiffness': 2e7,
                                    'misalignment.stiffness_ratio': 0.5})
    sim = Simulation(p, initial_state='static')
    sim.advance(120 * 100)
    base = sim.advance(120 * 20)
    before = {st: _orders(base, ix, iy) for st, ix, iy in (('A', 0, 1), ('O1', 2, 3))}
    loop_before = _inner_loop(base)            # (a Block is a view: read it before advancing)
    sim.set_misalignment(offset_y=-4e-4)        # driver 0.4 mm high
    sim.advance(120 * 100)
    b = sim.advance(120 * 20)
    after = {st: _orders(b, ix, iy) for st, ix, iy in (('A', 0, 1), ('O1', 2, 3))}
    xa0, ya0, _, a2_0 = before['A']
    xa1, ya1, _, a2_1 = after['A']
    shift = math.hypot(xa1 - xa0, ya1 - ya0)
    assert shift >= 0.1, shift                  # >= 10 % of the clearance
    assert ya1 < ya0                            # pulled up toward the driver
    assert a2_1 >= 1.5 * a2_0 and after['O1'][3] >= 1.5 * before['O1'][3]
    # the orbit at A: 1X + 2X forward circles, z = A e^{i phi} + B e^{2 i phi}, has an inner
    # loop once 2|B| > |A| (its velocity reverses): none aligned, one at 0.4 mm
    assert not loop_before and _inner_loop(b)
    with pytest.raises(ConfigError):
        sim.set_misalignment(offset_y=2e-3)     # SCHEMA range +-1 mm
