"""The tangent treatment's journal Jacobian: analytic for the `fast` film (rotor/_kernels.py
_film_jacobian via bearing packed_force_jac) against central differences of the compiled force
vector, inside the film, in the frozen band beyond eps_film_max and at the wall (rub); and the
journal forces returned with it (`_journal_forces_jac`) against the force vector's journal rows.
"""
import numpy as np
import pytest

from rod_rotor_sim.params import load_config
from rod_rotor_sim.rotor import Simulation
from rod_rotor_sim.rotor import _kernels as K
from rod_rotor_sim.rotor import _kernels_ped as KP


def _journal_jacobian(sim, q, v, w, jac, f):
    """Jacobian of both journals into jac; checks the forces computed with it against f."""
    fj = np.zeros(12)
    K._journal_forces_jac(q, v, w, sim._mid, sim._pack, sim._par, fj, jac)
    for o in (0, 10):
        ref = f[o:o + 2] - sim._par[K.P_GRAV] * sim._W[o:o + 2]
        assert np.abs(fj[o:o + 2] - ref).max() <= 1e-12 * (1.0 + np.abs(ref).max())


def _central(sim, q, v, w, o, h=1e-6):
    f = np.zeros(12)
    J = np.zeros((2, 4))
    for j in range(4):
        fs = []
        for sg in (1.0, -1.0):
            qq, vv = q.copy(), v.copy()
            (qq if j < 2 else vv)[o + j % 2] += sg * h
            KP.force(qq, vv, w, 0.0, 0.0, sim._mid, sim._pack, sim._W, sim._par, f)
            fs.append(f[o:o + 2].copy())
        J[:, j] = (fs[0] - fs[1]) / (2 * h)
    return J


@pytest.mark.parametrize('bearing', ['fast', 'short'])
def test_journal_jacobian_matches_central_differences(bearing):
    sim = Simulation(load_config('config/paper_rotor.yaml'), bearing=bearing)
    rng = np.random.default_rng(5)
    w = 1.3
    f = np.zeros(12)
    jac = np.zeros((2, 2, 4))
    worst = 0.0
    for eps in [0.05, 0.3, 0.6, 0.9, 0.97, 0.985, 0.995]:      # > 0.98: frozen band
        for _ in range(4):
            q = rng.normal(size=12) * 0.1
            v = rng.normal(size=12) * 0.3
            for o in (0, 10):
                th = rng.uniform(-np.pi, np.pi)
                q[o], q[o + 1] = eps * np.sin(th), eps * np.cos(th)
            KP.force(q, v, w, 0.0, 0.0, sim._mid, sim._pack, sim._W, sim._par, f)
            _journal_jacobian(sim, q, v, w, jac, f)
            for s, o in ((0, 0), (1, 10)):
                ref = _central(sim, q, v, w, o)
                err = np.abs(jac[s] - ref).max() / np.abs(ref).max()
                worst = max(worst, err)
    # analytic (fast) is exact up to the reference's own error; forward differences ~1e-6
    assert worst < (1e-5 if bearing == 'fast' else 1e-4), worst


def test_journal_jacobian_at_the_wall_includes_the_rub():
    sim = Simulation(load_config('config/paper_rotor.yaml'), bearing='fast')
    q = np.zeros(12)
    v = np.zeros(12)
    q[1] = 1.002                         # journal A pressed 0.002 c into the wall
    v[0] = 0.05
    f = np.zeros(12)
    jac = np.zeros((2, 2, 4))
    KP.force(q, v, 1.0, 0.0, 0.0, sim._mid, sim._pack, sim._W, sim._par, f)
    _journal_jacobian(sim, q, v, 1.0, jac, f)
    ref = _central(sim, q, v, 1.0, 0, h=1e-8)
    # the radial wall stiffness dominates dFy/dY (~ -k_rub)
    assert jac[0, 1, 1] < -0.5 * sim._par[K.P_KRUB]
    assert np.abs(jac[0] - ref).max() < 1e-3 * np.abs(ref).max()
