"""Shaft damping (C = beta K) and the Jp wbar. term of a speed change, checked against
independent references: the damped eigenvalues of the linear system (scipy.linalg.eig) and the
angular momentum of a spinning disk.
"""
import math

import numpy as np
import pytest
from scipy.linalg import eig

from rod_rotor_sim.params import load_config, to_dimensionless
from rod_rotor_sim.params.vocabulary import TX1, TY1, XO1, XO2
from rod_rotor_sim.rotor import Simulation
from rod_rotor_sim.rotor import _kernels as K
from rod_rotor_sim.rotor import _kernels_ped as KP
from rod_rotor_sim.rotor.model import build_linear

BETA = 2e-4                       # s: a few % of critical damping, easy to measure


def _free_decay(beta_s, revs=2, spr=8192):
    """Free antisymmetric vibration of the disks (no film, no gravity, slow shaft): returns the
    dimensionless time and XO1 - XO2 of the run and the simulation.
    """
    p = load_config('paper_rotor.yaml', {'shaft.damping_beta': beta_s, 'speed_rpm': 50.0,
                                         'unbalance.disk_1.eccentricity': 0.0,
                                         'unbalance.disk_2.eccentricity': 0.0})
    sim = Simulation(p, bearing='none', steps_per_rev=spr)
    sim.set_gravity_enabled(False)
    q = np.zeros(12)
    q[XO1], q[XO2] = 0.01, -0.01
    sim.set_state(q, np.zeros(12))
    blk = sim.advance(revs * spr)
    qd = np.asarray(blk.q_dimless)
    return np.asarray(blk.t) * sim.scales.omega_ref, qd[:, XO1] - qd[:, XO2], sim


def _damped_modes(sim):
    """Eigenvalues (per unit T) of M q.. + (wbar G + beta K) q. + K q = 0: the reference."""
    lin = build_linear(sim.dm)
    n = 12
    wbar = sim.dm.wbar
    C = wbar * lin.G + sim.dm.shaft_beta * lin.K
    Minv = np.linalg.inv(lin.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ lin.K, -Minv @ C]])
    lam, vec = eig(A)
    return lam, vec


def test_shaft_damping_decays_the_joint_mode_as_the_damped_eigenvalue_says():
    T, d, sim = _free_decay(BETA)
    lam, vec = _damped_modes(sim)
    # the antisymmetric disk mode: the eigenvector with the largest XO1 - XO2 content
    score = np.abs(vec[XO1] - vec[XO2]) / (np.abs(vec[:12]).sum(axis=0) + 1e-300)
    score[np.abs(lam.imag) < 1e-9] = 0.0
    k = int(np.argmax(score))
    sigma_ref, omega_ref = -lam[k].real, abs(lam[k].imag)
    assert sigma_ref > 0.0
    # measured: decay of the envelope of XO1 - XO2 (log of successive maxima)
    peaks = [i for i in range(1, len(d) - 1) if d[i] > d[i - 1] and d[i] >= d[i + 1] and d[i] > 0]
    # skip the first peak (the fast, heavily damped modes) and stop while the mode still
    # dominates (its amplitude falls by e^-2.6 per 10 periods here)
    tp, ap = T[peaks][1:10], d[peaks][1:10]
    slope = np.polyfit(tp, np.log(ap), 1)[0]
    assert -slope == pytest.approx(sigma_ref, rel=0.03)
    period = np.median(np.diff(tp))
    assert 2 * math.pi / period == pytest.approx(omega_ref, rel=0.01)
    # the damping ratio follows the Rayleigh formula beta omega_n / 2 (omega_n in rad/s)
    zeta = sigma_ref / math.hypot(sigma_ref, omega_ref)
    omega_n = math.hypot(sigma_ref, omega_ref) * sim.scales.omega_ref
    assert zeta == pytest.approx(BETA * omega_n / 2, rel=0.02)


def test_no_damping_by_default_energy_is_kept():
    T, d, _ = _free_decay(0.0)
    half = len(d) // 2
    # without beta the free joint mode keeps its amplitude (Newmark gamma 1/2 adds none)
    assert np.abs(d[half:]).max() == pytest.approx(np.abs(d[:half]).max(), rel=1e-3)


def test_damping_matrix_follows_a_runtime_change_of_kb():
    p = load_config('paper_rotor.yaml', {'shaft.damping_beta': BETA})
    sim = Simulation(p, bearing='fast')
    k0 = sim._K.copy()
    sim.set_contact(kb_si=0.5 * p['contact.kb'])
    # C = beta K uses the current K: the joint's share of the damping halves with kb
    assert not np.allclose(sim._K, k0)
    assert sim._par[K.P_BETA] == pytest.approx(BETA * sim.scales.omega_ref)


def test_speed_change_term_is_the_rate_of_the_disk_spin_momentum():
    """A disk tilted by thy carries spin angular momentum Jz wbar along its axis; its transverse
    component (about x) is Jz wbar thy, so a speed change wbar. needs the moment Jz wbar. thy
    about x: the term next to wbar G q. (G[thx, thy] = -Jz).
    """
    p = load_config('paper_rotor.yaml', {'unbalance.disk_1.eccentricity': 0.0,
                                         'unbalance.disk_2.eccentricity': 0.0})
    sim = Simulation(p, bearing='none')
    dm = to_dimensionless(p)
    q = np.zeros(12)
    v = np.zeros(12)
    q[TY1] = 1e-3
    q[TX1] = -2e-3
    f0 = np.zeros(12)
    f1 = np.zeros(12)
    par = sim._par.copy()
    par[K.P_GRAV] = 0.0
    KP.force(q, v, 1.0, 0.0, 0.0, sim._mid, sim._pack, sim._W, par, f0)
    wdot = 0.02
    KP.force(q, v, 1.0, wdot, 0.0, sim._mid, sim._pack, sim._W, par, f1)
    jz = dm.j_polar[0]
    dG = -wdot * (build_linear(dm).G @ q)          # -(d/dT of wbar G) q on the right side
    assert f1 - f0 == pytest.approx(dG, abs=1e-15)
    assert (f1 - f0)[TX1] == pytest.approx(wdot * jz * q[TY1])
    # its size on the paper rotor during a 100 rpm/s ramp, relative to the tilt stiffness:
    # Jz wbar. / K44 ~ 1e-6 (negligible, but included)
    rate = 100.0 * 2 * math.pi / 60 / sim.scales.omega_ref ** 2      # d wbar / dT
    assert jz * rate / dm.k44 < 1e-5
