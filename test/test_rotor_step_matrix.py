"""The condensed step matrix of the Newmark loop (rotor/_kernels.py `_condense`,
`_factor_journals`, `_solve_step`) against a dense solve of the full 12x12 K~ by numpy: the
block elimination of the rotor DOFs is exact algebra, so the two agree to round-off, for the
explicit (J = 0) and the tangent treatment, with and without shaft damping.
"""
import numpy as np
import pytest

from rod_rotor_sim.params import load_config
from rod_rotor_sim.rotor import Simulation
from rod_rotor_sim.rotor import _kernels as K

JOURNAL = [0, 1, 10, 11]


def _dense_kt(sim, dt, w, beta, jac, c1, a0):
    """K~ written out as the former per-step code built it (before the LU)."""
    kt = sim._K * (1.0 + c1 * beta) + a0 * sim._M + c1 * w * sim._G
    for s, o in ((0, 0), (1, 10)):
        kt[o:o + 2, o:o + 2] -= jac[s, :, :2] + c1 * jac[s, :, 2:]
    return kt


@pytest.mark.parametrize('config, tangent', [('config/paper_rotor.yaml', False),
                                             ('config/paper_rotor.yaml', True),
                                             ('config/rig.yaml', True)])
def test_condensed_solve_matches_a_dense_solve(config, tangent):
    sim = Simulation(load_config(config))
    beta = sim._par[K.P_BETA]
    rng = np.random.default_rng(3)
    ws, piv, _ = K.workspace()
    worst = 0.0
    for w in (0.3, 1.0, 1.7):
        dt = 2 * np.pi / (120 * w)
        gam, alp = sim._par[K.P_GAMMA], sim._par[K.P_ALPHA]
        a0, c1 = 1.0 / (alp * dt * dt), gam / (alp * dt)
        K._condense(c1, a0, w, beta, sim._M, sim._G, sim._K, sim._par, ws, piv)
        # the velocity matrix the step uses
        assert np.allclose(ws[K.WS_D], w * sim._G + beta * sim._K, rtol=0, atol=1e-15)
        for _ in range(5):
            # film stiffness/damping of realistic size and sign mix (large at the wall)
            jac = rng.normal(size=(2, 2, 4)) * 10.0 ** rng.uniform(0, 4)
            K._factor_journals(ws, piv, jac, c1, tangent)
            b = rng.normal(size=12)
            x = b.copy()
            K._solve_step(x, ws, piv)
            kt = _dense_kt(sim, dt, w, beta, jac if tangent else np.zeros((2, 2, 4)), c1, a0)
            ref = np.linalg.solve(kt, b)
            worst = max(worst, np.abs(x - ref).max() / np.abs(ref).max())
    assert worst < 1e-11, worst
