"""Rotor matrices against independent references (no time integration)."""
import numpy as np
import pytest

from rod_rotor_sim.params import load_config, to_dimensionless
from rod_rotor_sim.rotor.model import (N_DOF, TX1, TY1, XO1, XO2, build_linear, gyro_matrix,
                                       stiffness_matrix)


@pytest.fixture(scope='module')
def dm():
    return to_dimensionless(load_config('config/paper_rotor.yaml'))


def _rigid_modes(dm, k_sign):
    """Rigid translation and tilt (about bearing A) of the whole rotor in each plane."""
    c = dm.scales.clearance
    z = [0.0, dm.disk_pos[0], dm.disk_pos[1], dm.span]
    modes = []
    for xs, rot, sgn in (([0, 2, 6, 10], [5, 9], 1.0), ([1, 3, 7, 11], [4, 8], k_sign)):
        trans = np.zeros(N_DOF)
        trans[xs] = 1.0
        tilt = np.zeros(N_DOF)
        tilt[xs] = z                  # X = z [clearances]: slope dx/dz = c
        tilt[rot] = sgn * c           # dx/dz = thy, dy/dz = s thx
        modes += [trans, tilt]
    return modes


@pytest.mark.parametrize('k_sign', [-1, 1])
def test_stiffness_symmetric_psd_four_rigid_modes_without_joint(k_sign):
    dm = to_dimensionless(load_config('config/paper_rotor.yaml', {'model.k_sign': k_sign}))
    k = stiffness_matrix(dm, kb=0.0)
    assert np.array_equal(k, k.T)
    for mode in _rigid_modes(dm, k_sign):
        assert np.max(np.abs(k @ mode)) < 1e-9
    ev = np.linalg.eigvalsh(k)
    scale = np.max(ev)
    assert np.sum(np.abs(ev) < 1e-12 * scale) == 4
    assert np.all(ev > -1e-12 * scale)
    assert np.sort(ev)[4] > 1e-2


def test_joint_spring_restrains_rigid_tilt():
    """The paper's kb acts on xO2 - xO1 (not on the deviation from the chord), so with kb > 0
    only the two rigid translations are free; a rigid tilt stretches kb by (a2 - a1)/c.
    """
    dm = to_dimensionless(load_config('config/paper_rotor.yaml'))
    k = stiffness_matrix(dm)
    assert np.array_equal(k, k.T)
    trans_x, tilt_x, trans_y, tilt_y = _rigid_modes(dm, dm.k_sign)
    assert np.max(np.abs(k @ trans_x)) < 1e-9 and np.max(np.abs(k @ trans_y)) < 1e-9
    d = dm.disk_pos[1] - dm.disk_pos[0]
    assert tilt_x @ k @ tilt_x == pytest.approx(dm.kb * d * d, rel=1e-6)
    ev = np.linalg.eigvalsh(k)
    assert np.sum(np.abs(ev) < 1e-12 * ev.max()) == 2
    assert np.all(ev > -1e-12 * ev.max())


def test_gyro_skew_and_inertia_assignment(dm):
    g = gyro_matrix(dm)
    assert np.array_equal(g, -g.T)
    assert g[TX1, TY1] == pytest.approx(-dm.j_polar[0])
    lin = build_linear(dm)
    assert lin.M[TX1, TX1] == pytest.approx(dm.j_diam[0])
    assert lin.W.sum() == pytest.approx(2.0, rel=1e-4)        # masses per bearing sum to 2


def _station_modes(dm, kb_extra):
    """Independent 2x2 eigen-solution of one disk on the pinned shaft (mirror modes)."""
    kk = np.array([[dm.k11 + kb_extra, dm.k14[0]], [dm.k14[0], dm.k44]])
    mm = np.diag([dm.m_disk[0], dm.j_diam[0]])
    return np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(mm, kk)).real))


@pytest.mark.parametrize('config,first', [('config/paper_rotor_k44e6.yaml', 0.505),
                                          ('config/paper_rotor.yaml', 0.864)])
def test_pinned_criticals_against_station_eigenproblem(config, first):
    dm = to_dimensionless(load_config(config))
    lin = build_linear(dm)
    w = lin.eigenfrequencies(wbar=0.0, pinned_journals=True)
    # in-phase (kb inactive) and anti-phase (kb acts twice on each disk) families, x and y
    ref = np.sort(np.concatenate([_station_modes(dm, 0.0), _station_modes(dm, 2.0 * dm.kb)] * 2))
    np.testing.assert_allclose(w, ref, rtol=1e-8)
    assert w[0] == pytest.approx(first, abs=0.005)


def test_gyroscopic_splitting_of_tilt_modes(dm):
    lin = build_linear(dm)
    w0 = lin.eigenfrequencies(0.0, pinned_journals=True)
    w1 = lin.eigenfrequencies(1.2, pinned_journals=True)
    # the four tilt modes split into backward/forward whirl pairs when spinning
    assert w0[-1] - w0[-4] < 1e-5 * w0[-1]
    assert w1[-1] - w1[-4] > 0.1 * w1[-1]
    assert w1[-4] < w0[-4] < w0[-1] < w1[-1]


def test_joint_stiffness_only_couples_disks(dm):
    k0 = stiffness_matrix(dm, kb=0.0)
    k1 = stiffness_matrix(dm, kb=1.0)
    d = k1 - k0
    assert d[XO1, XO1] == pytest.approx(1.0) and d[XO1, XO2] == pytest.approx(-1.0)
    assert np.count_nonzero(np.abs(d) > 1e-12) == 8
