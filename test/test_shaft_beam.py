"""``shaft.model: beam`` (continuous Euler-Bernoulli shaft condensed onto the 12 DOFs) and the rig
config: the paper path unchanged, flexibility against closed-form beam influence coefficients,
critical speeds against an independent FE (itself checked against the closed-form pinned-pinned
beam), and the joint stiffness kb acting on config/rig.yaml but not on config/paper_rotor.yaml.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sl

from rod_rotor_sim.params import ConfigError, load_config, to_dimensionless
from rod_rotor_sim.params.vocabulary import (N_DOF, TX1, TX2, TY1, TY2, XA, XB, XO1, XO2, YA, YB,
                                             YO1, YO2)
from rod_rotor_sim.rotor.model import build_linear, stiffness_matrix

E, D_SHAFT, L, RHO = 2.06e11, 0.15, 3.0, 7800.0
EI = E * math.pi * D_SHAFT ** 4 / 64
AREA = math.pi * D_SHAFT ** 2 / 4
KB = 5.0 / 3.0 * 1.0116e7


def _beam(**upd):
    return load_config('config/paper_rotor.yaml', {'shaft.model': 'beam', **upd})


def _paper_reference(dm, kb):
    """The paper's stiffness matrix as the project built it before the beam option (copy)."""
    c_over_l = dm.scales.clearance / dm.span
    s = float(dm.k_sign)
    k = np.zeros((N_DOF, N_DOF))
    for j, (xo, yo, tx, ty) in enumerate(((XO1, YO1, TX1, TY1), (XO2, YO2, TX2, TY2))):
        a = dm.disk_pos[j] / dm.span
        b = 1.0 - a
        kj = np.array([[dm.k11, dm.k14[j]], [dm.k14[j], dm.k44]])
        tr = np.zeros((2, N_DOF))
        tr[0, xo], tr[0, XA], tr[0, XB] = 1.0, -b, -a
        tr[1, ty], tr[1, XA], tr[1, XB] = 1.0, c_over_l, -c_over_l
        k += tr.T @ kj @ tr
        tr = np.zeros((2, N_DOF))
        tr[0, yo], tr[0, YA], tr[0, YB] = 1.0, -b, -a
        tr[1, tx], tr[1, YA], tr[1, YB] = s, c_over_l, -c_over_l
        k += tr.T @ kj @ tr
    for p, q in ((XO1, XO2), (YO1, YO2)):
        k[p, p] += kb
        k[q, q] += kb
        k[p, q] -= kb
        k[q, p] -= kb
    return 0.5 * (k + k.T)


def test_paper_shaft_is_bit_identical_and_default():
    p = load_config('config/paper_rotor.yaml')
    assert p['shaft.model'] == 'paper'
    dm = to_dimensionless(p)
    for kb in (dm.kb, 0.5 * dm.kb, 0.0):
        assert np.array_equal(stiffness_matrix(dm, kb=kb), _paper_reference(dm, kb))


def _si_disk_flexibility(params, plane='x'):
    """SI flexibility of the disk DOFs (w1, w1', w2, w2') with the journals pinned."""
    dm = to_dimensionless(params)
    k = stiffness_matrix(dm)
    c, mgc = dm.scales.clearance, dm.scales.force * dm.scales.clearance
    dofs = (XO1, TY1, XO2, TY2) if plane == 'x' else (YO1, TX1, YO2, TX2)
    sgn = np.array([1.0, 1.0, 1.0, 1.0]) if plane == 'x' else np.array([1.0, -1.0, 1.0, -1.0])
    s = np.array([c, 1.0, c, 1.0])
    ksi = k[np.ix_(dofs, dofs)] * mgc / np.outer(s, s) * np.outer(sgn, sgn)
    return np.linalg.inv(ksi)


def _deflection(a, x):
    """Closed form: deflection at x of a pinned-pinned beam under a unit load at a [m/N]."""
    if x > a:
        a, x = L - a, L - x                       # mirror
    b = L - a
    return b * x * (L ** 2 - b ** 2 - x ** 2) / (6 * EI * L)


def test_beam_flexibility_matches_closed_form_influence_coefficients():
    """Rigid joint, journals pinned: the condensed shaft is the pinned-pinned beam.  Deflections
    from Maxwell's closed form, and each disk's 2x2 block equal to the inverse of the paper's own
    [[k11, k14], [k14, k44]] (the paper's springs are this beam's single-station stiffness).
    """
    p = _beam(**{'contact.kb': 1e12})
    for plane in ('x', 'y'):
        f = _si_disk_flexibility(p, plane)
        a1, a2 = 1.3, 1.7
        assert f[0, 0] == pytest.approx(_deflection(a1, a1), rel=1e-4)
        assert f[2, 2] == pytest.approx(_deflection(a2, a2), rel=1e-4)
        assert f[0, 2] == pytest.approx(_deflection(a1, a2), rel=1e-4)
        assert f[0, 2] == pytest.approx(f[2, 0], rel=1e-12)
        for j, k14 in ((0, -3.7733e6), (2, 3.7733e6)):
            paper = np.linalg.inv([[1.0116e7, k14], [k14, 2.0847e7]])
            assert np.allclose(f[j:j + 2, j:j + 2], paper, rtol=2e-4)


def test_beam_rigid_body_modes_do_not_load_the_joint():
    """Four zero-energy rigid-body modes (translation and rotation, two planes): the joint acts
    on the jump across it, not on XO2 - XO1 as the paper's spring does under a rigid tilt.
    """
    dm = to_dimensionless(_beam())
    k = stiffness_matrix(dm)
    c = dm.scales.clearance
    z = {XA: 0.0, XO1: 1.3, XO2: 1.7, XB: L}
    for trans, tilt in ((1.0, 0.0), (0.0, 1e-4)):
        q = np.zeros(N_DOF)
        for dof, zz in z.items():
            q[dof] = (trans * c + tilt * zz) / c        # clearances
        q[TY1] = q[TY2] = tilt                          # thy = dx/dz
        assert np.max(np.abs(k @ q)) < 1e-9 * np.max(np.abs(k)) * max(1.0, np.max(np.abs(q)))
    assert np.sum(np.abs(np.linalg.eigvalsh(k)) < 1e-9 * np.abs(k).max()) == 4


def _fe_pinned(n_el, disks, kb=None, zj=1.5, shaft_mass=True):
    """Independent FE of the pinned-pinned shaft: cubic elements, consistent mass (or massless),
    point masses (m, Jd) at the disks, optional shear-spring joint; critical speeds [rpm] at
    zero speed (no gyroscopics).
    """
    z = np.unique(np.round(np.concatenate([np.linspace(0, L, n_el + 1),
                                           [d[0] for d in disks], [zj]]), 9))
    nn = len(z)
    jn = int(np.argmin(np.abs(z - zj)))
    ndof = 2 * nn + 1
    K = np.zeros((ndof, ndof))
    M = np.zeros((ndof, ndof))
    for e in range(nn - 1):
        le = z[e + 1] - z[e]
        ke = EI / le ** 3 * np.array([[12, 6 * le, -12, 6 * le], [6 * le, 4 * le * le, -6 * le,
                                      2 * le * le], [-12, -6 * le, 12, -6 * le],
                                      [6 * le, 2 * le * le, -6 * le, 4 * le * le]])
        me = RHO * AREA * le / 420 * np.array([[156, 22 * le, 54, -13 * le],
                                               [22 * le, 4 * le * le, 13 * le, -3 * le * le],
                                               [54, 13 * le, 156, -22 * le],
                                               [-13 * le, -3 * le * le, -22 * le, 4 * le * le]])
        left = 2 * nn if (e == jn and kb is not None) else 2 * e      # right face of the joint
        dofs = [left, 2 * e + 1, 2 * e + 2, 2 * e + 3]
        K[np.ix_(dofs, dofs)] += ke
        if shaft_mass:
            M[np.ix_(dofs, dofs)] += me
    if kb is not None:
        K[np.ix_([2 * jn, 2 * nn], [2 * jn, 2 * nn])] += kb * np.array([[1, -1], [-1, 1]])
    else:
        K[2 * nn, 2 * nn] = 1.0             # unused DOF
    for zd, md, jd in disks:
        i = int(np.argmin(np.abs(z - zd)))
        M[2 * i, 2 * i] += md
        M[2 * i + 1, 2 * i + 1] += jd
    keep = [i for i in range(ndof) if i not in (0, 2 * (nn - 1))]
    if kb is None:
        keep.remove(2 * nn)
    K, M = K[np.ix_(keep, keep)], M[np.ix_(keep, keep)]
    massive = np.abs(M).sum(axis=1) > 0
    a, b = np.flatnonzero(massive), np.flatnonzero(~massive)
    if len(b):                                       # massless DOFs: static condensation
        K = K[np.ix_(a, a)] - K[np.ix_(a, b)] @ np.linalg.solve(K[np.ix_(b, b)], K[np.ix_(b, a)])
        M = M[np.ix_(a, a)]
    return np.sqrt(np.abs(sl.eigh(K, M, eigvals_only=True))) * 30 / math.pi


def _model_pinned_rpm(params, n=3):
    dm = to_dimensionless(params)
    w = build_linear(dm).eigenfrequencies(0.0, pinned_journals=True)
    return np.array([dm.scales.rpm_from_wbar(x) for x in w[0:2 * n:2]])


def test_independent_fe_reproduces_the_closed_form_pinned_beam():
    closed = [(k * math.pi / L) ** 2 * math.sqrt(EI / (RHO * AREA)) * 30 / math.pi
              for k in (1, 2, 3)]
    assert np.allclose(_fe_pinned(60, [])[:3], closed, rtol=1e-5)


@pytest.mark.parametrize('kb', [KB, 0.5 * KB, 1e12])
def test_beam_critical_speeds_match_the_fe_with_the_same_masses(kb):
    """Massless shaft, the paper's disks (mass and diametral inertia): the 12-DOF beam model's
    pinned critical speeds equal the independent FE's (condensation is exact).
    """
    disks = [(1.3, 250.93, 1.6059), (1.7, 250.93, 1.6059)]
    fe = _fe_pinned(6, disks, kb=kb, shaft_mass=False)[:3]
    got = _model_pinned_rpm(_beam(**{'contact.kb': kb}))
    assert np.allclose(got, fe, rtol=1e-6)


def test_rig_critical_speeds_against_the_distributed_mass_shaft():
    """config/rig.yaml (beam, shaft mass lumped by tributary length) against the continuous
    shaft with distributed mass (independent FE): first (symmetric) and second (antisymmetric,
    joint) critical within 3 %; the paper's springs put the first at ~1850 rpm.
    """
    disks = [(1.3, 250.93, 1.6059), (1.7, 250.93, 1.6059)]
    rig = load_config('config/rig.yaml')
    paper = _model_pinned_rpm(load_config('config/paper_rotor.yaml'))
    assert paper[0] == pytest.approx(1851, abs=5)
    for kb in (KB, 0.5 * KB):
        fe = _fe_pinned(60, disks, kb=kb)[:2]
        got = _model_pinned_rpm(rig.with_updates({'contact.kb': kb}), 2)
        assert np.allclose(got, fe, rtol=0.03), (kb, got, fe)
    fe = _fe_pinned(60, disks, kb=KB)
    assert fe[0] == pytest.approx(1105, abs=5)          # ROSS: ~1100 rpm for this shaft
    # halving kb moves the antisymmetric critical by > 10 %, the symmetric one not at all
    r1 = _model_pinned_rpm(rig, 2)
    r2 = _model_pinned_rpm(rig.with_updates({'contact.kb': 0.5 * KB}), 2)
    assert abs(r2[0] / r1[0] - 1) < 1e-6 and r2[1] / r1[1] < 0.9


def test_beam_config_errors():
    with pytest.raises(ConfigError, match='between the disks'):
        _beam(**{'shaft.joint_position': 1.0})
    with pytest.raises(ConfigError, match='youngs_modulus'):
        _beam(**{'model.shaft_stiffness_k11': 4.0})
    with pytest.raises(ConfigError, match='not one of'):
        _beam(**{'shaft.model': 'timoshenko'})


def _one_x(cfg, kb_factor, speeds, spr=64, settle=150, measure=40):
    """1X vectors [m, complex 0-pk] at the four stations (x and y) after settling at each speed
    of a stepped sweep, fast bearing, joint stiffness kb_factor x the config's.
    """
    from rod_rotor_sim.analysis import displays as D
    from rod_rotor_sim.params.vocabulary import DISPLACEMENT_STATIONS
    from rod_rotor_sim.rotor import Simulation
    p = load_config(cfg, {'bearing.model': 'fast', 'speed_rpm': speeds[0]})
    sim = Simulation(p, steps_per_rev=spr, initial_state='static')
    sim.set_contact(kb_si=p['contact.kb'] * kb_factor)
    out = []
    for rpm in speeds:
        sim.set_speed_rpm(rpm)
        sim.advance(spr * settle)
        b = sim.advance(spr * measure)
        keys = D.keyphasor_from_angle(b.t, b.angle)
        out.append({f'{st}.{c}': D.revolution_vectors(b.t, b.q[:, i], keys).x1.mean()
                    for st, ij in DISPLACEMENT_STATIONS.items() for c, i in zip('xy', ij)})
    return out


def test_kb_acts_on_the_rig_not_on_the_paper_rotor():
    """Halving contact.kb: on config/rig.yaml the 1X at the disks changes by far more than 10 %
    (and at the journals by > 10 %) below the whip onset (rig: ~2025 rpm); on
    config/paper_rotor.yaml (equal in-phase unbalance, mirror-symmetric rotor) nothing changes.
    """
    speeds = [500.0, 1500.0]
    rel = {}
    for cfg in ('config/paper_rotor.yaml', 'config/rig.yaml'):
        a, b = _one_x(cfg, 1.0, speeds), _one_x(cfg, 0.5, speeds)
        rel[cfg] = {k: max(abs(abs(rb[k]) - abs(ra[k])) / abs(ra[k]) for ra, rb in zip(a, b))
                    for k in a[0]}
    paper, rig = rel['config/paper_rotor.yaml'], rel['config/rig.yaml']
    assert max(paper.values()) < 1e-3, paper
    assert min(rig['disk_1.x'], rig['disk_1.y'], rig['disk_2.x'], rig['disk_2.y']) > 0.3, rig
    assert max(rig['bearing_a.x'], rig['bearing_a.y'], rig['bearing_b.x'],
               rig['bearing_b.y']) > 0.1, rig


if __name__ == '__main__':        # the table of docs/MODEL.md section 12.3
    sp = [500.0, 1000.0, 1500.0, 2000.0, 2500.0, 3000.0, 3250.0]
    res = {cfg: (_one_x(cfg, 1.0, sp), _one_x(cfg, 0.5, sp))
           for cfg in ('config/paper_rotor.yaml', 'config/rig.yaml')}
    print('1X pk-pk [um], kb -> kb/2 (relative change, phase change)')
    for i, rpm in enumerate(sp):
        cells = []
        for cfg, (a, b) in res.items():
            for key in ('disk_1.x', 'bearing_a.x'):
                va, vb = a[i][key], b[i][key]
                dph = abs((np.degrees(np.angle(va / vb)) + 180) % 360 - 180)
                cells.append(f'{cfg[7:-5]} {key} {2e6 * abs(va):8.2f} -> '
                             f'{2e6 * abs(vb):8.2f} ({100 * (abs(vb) / abs(va) - 1):+6.1f} %, '
                             f'{dph:5.1f} deg)')
        print(f'{rpm:6.0f} ' + ' | '.join(cells))
