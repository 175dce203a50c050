"""The fast (tabulated FDM) model against fresh FDM solves, and the paper model's checks."""
import math

import numpy as np
import pytest

from rod_rotor_sim.bearing import film_force, make_kernel
from rod_rotor_sim.bearing import _kernels as K
from rod_rotor_sim.bearing.fast import load_table
from rod_rotor_sim.bearing.models import paper_args


def _state(eps, th, vr, vt):
    er = np.array([math.sin(th), math.cos(th)])
    et = np.array([math.cos(th), -math.sin(th)])
    return (*(eps * er), *(vr * er + vt * et))


@pytest.mark.parametrize('film', ['periodic', 'inlet'])
def test_fast_matches_fresh_fdm_on_random_states(film):
    rng = np.random.default_rng(7 if film == 'periodic' else 8)
    for _ in range(6):
        e, th = rng.uniform(0.05, 0.95), rng.uniform(-3.1, 3.1)
        vr, vt, ld = rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(0.25, 1.5)
        s = _state(e, th, vr, vt)
        ref = np.array(film_force('fdm', *s, ld, film=film))
        got = np.array(film_force('fast', *s, ld, film=film))
        assert np.hypot(*got) == pytest.approx(np.hypot(*ref), rel=0.02)
        dang = math.remainder(math.atan2(*got) - math.atan2(*ref), 2 * math.pi)
        assert abs(math.degrees(dang)) < 1.0


def test_fast_is_exactly_homogeneous_and_zero_at_rho_zero():
    func, args = make_kernel('fast', 1.0)
    s = np.array(_state(0.4, 0.3, 0.1, 0.05))
    f1 = np.array(func(*s, args))
    # doubling rho at fixed phi0: vr -> 2 vr, vt -> 2 vt - eps/2
    f2 = np.array(func(*_state(0.4, 0.3, 0.2, 0.1 - 0.2), args))
    assert np.allclose(f2, 2 * f1, rtol=1e-12)
    # rho = 0: eps' = 0 and th' = 1/2 (the journal whirls at half speed): no load
    # (up to the round-off of building the state from polar components)
    assert np.allclose(func(*_state(0.4, 0.3, 0.0, 0.2), args), 0.0, atol=1e-12)


def test_fast_rejects_l_over_d_outside_the_table():
    lo = load_table()['ld'][0]
    with pytest.raises(ValueError, match='tabulated'):
        make_kernel('fast', 0.5 * lo)


def test_fast_table_is_small():
    from rod_rotor_sim.bearing.fast import DATA
    assert DATA.stat().st_size < 2e6


@pytest.mark.parametrize('zone', ['paper', 'dynamic', 'gumbel'])
def test_paper_zone_pressure_vanishes_at_zone_ends(zone):
    # the particular solution Pp1 is zero at both zone ends (eqs. 19-20), and for the
    # Reynolds zones also dPp1/dphi = 0 at phi_c (eq. 18)
    eps, vr, vt = 0.6, 0.1, 0.05
    A, B = 3 * (eps - 2 * vt), 6 * vr
    pa, pc, c3 = K.zone(eps, A, B, {'paper': 0, 'dynamic': 1, 'gumbel': 2}[zone])
    assert abs(K.pp1(eps, A, B, c3, pa, pc)) < 1e-10
    if zone != 'gumbel':
        assert abs(c3 + A * math.cos(pc) + B * math.sin(pc)) < 1e-12


def test_paper_series_converges_in_n_terms():
    # the eigenfunction series (i = 1..N) converges: the N = 30 force is within 0.5 % of N = 120
    s = _state(0.5, 0.0, 0.0, 0.0)
    f30 = np.array(film_force('paper', *s, 1.0, n_terms=30))
    f120 = np.array(film_force('paper', *s, 1.0, n_terms=120, n_q=256))
    assert np.linalg.norm(f30 - f120) < 0.005 * np.linalg.norm(f120)


def test_paper_tends_to_long_bearing_for_large_l_over_d():
    s = _state(0.5, 0.0, 0.1, 0.05)
    ref = np.array(film_force('long', *s, 1.0, zone='dynamic'))
    got = np.array(film_force('paper', *s, 200.0, zone='dynamic', n_terms=60, n_q=128))
    assert np.linalg.norm(got - ref) < 0.02 * np.linalg.norm(ref)


def test_paper_pressure_field_meets_edge_condition_and_is_even_in_lambda():
    from rod_rotor_sim.bearing.paper import paper_pressure
    eps, vr, vt, ld = 0.5, 0.1, 0.05, 1.0
    A, B = 3 * (eps - 2 * vt), 6 * vr
    pa, pc, _ = K.zone(eps, A, B, 0)
    phi = np.linspace(pa + 0.05, pc - 0.05, 41)
    lam = np.linspace(-1, 1, 21)
    P = paper_pressure(eps, vr, vt, ld, phi[:, None], lam[None, :], n_terms=60, n_q=128)
    assert np.allclose(P, P[:, ::-1])
    # the eigen-expansion cancels Pp1 at the bearing edges lam = +-1 (up to the series' Gibbs
    # error near the zone ends), and the field integrates to the kernel's force
    assert np.abs(P[5:-5, [0, -1]]).max() < 0.02 * P.max()
    fr_q = -np.trapezoid(np.trapezoid(P * np.cos(phi)[:, None], lam, axis=1), phi)
    fr_k, _ = K.paper_rt(eps, vr, vt, ld, 0, *paper_args(ld, 'paper', 60, 128)[2:])
    assert fr_q == pytest.approx(fr_k, rel=0.03)


def test_shipped_table_is_the_fdm_at_its_nodes():
    # the versioned data is what generate_table computes: spot-check nodes with fresh solves
    from rod_rotor_sim.bearing.fdm import FDMGrid
    t = load_table()
    rng = np.random.default_rng(3)
    for film in ('periodic', 'inlet'):
        for _ in range(3):
            a, b, c = (rng.integers(len(t['ld'])), rng.integers(1, len(t['eps'])),
                       rng.integers(len(t['phi0'])))
            g = FDMGrid(t['eps'][b], t['ld'][a], int(t['n_phi']), int(t['n_lam']), film,
                        stretch=float(t['stretch']))
            fr, ft, _ = g.solve(t['phi0'][c])
            stored = t[f'F_{film}'][a, b, c]
            scale = np.hypot(fr, ft)
            assert abs(stored[0] - fr) < 1e-5 * scale and abs(stored[1] - ft) < 1e-5 * scale


def _central_jac(func, s, h=1e-6):
    s = np.asarray(s, float)
    J = np.zeros((2, 4))
    for j in range(4):
        d = np.zeros(4)
        d[j] = h
        J[:, j] = (np.array(func(*(s + d))) - np.array(func(*(s - d)))) / (2 * h)
    return J


@pytest.mark.parametrize('film', ['periodic', 'inlet'])
def test_fast_analytic_jacobian_matches_central_differences(film):
    # the analytic derivative of the interpolant (fast_xy_jac) against central differences of
    # the force kernel itself, on random states over the whole table incl. near the wall
    from rod_rotor_sim.bearing.fast import fast_xy_jac
    rng = np.random.default_rng(11)
    for ld in (0.3, 1.0, 1.6):
        func, args = make_kernel('fast', ld, film=film)
        for _ in range(40):
            e, th = rng.uniform(0.02, 0.97), rng.uniform(-3.1, 3.1)
            vr, vt = rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6)
            s = _state(e, th, vr, vt)
            out = fast_xy_jac(*s, *args)
            f = np.array(func(*s, args))
            assert np.array(out[:2]) == pytest.approx(f, rel=1e-12, abs=1e-15)
            J = np.array(out[2:]).reshape(2, 4)
            ref = _central_jac(lambda *z: func(*z, args), s, h=1e-6 * max(1e-2, 1 - e))
            scale = np.abs(ref).max()
            assert np.abs(J - ref).max() < 1e-5 * scale, (e, th, vr, vt, J, ref)


def test_fast_jacobian_at_cell_edges_and_rho_zero_directions():
    # on a table node line (C1 patches: the derivative is continuous across it) and the
    # one-sided derivative at the cone point rho = 0 (F = 0) along +A
    from rod_rotor_sim.bearing.fast import fast_rt, fast_rt_jac, fast_xy_jac
    func, args = make_kernel('fast', 1.0)
    coef, du, dph, emax = args
    u = 5 * du
    e = emax * (1 - (1 - u) ** 2)
    s = _state(e, 0.4, 0.05, 0.1)
    J = np.array(fast_xy_jac(*s, *args)[2:]).reshape(2, 4)
    ref = _central_jac(lambda *z: func(*z, args), s, h=1e-7)
    assert np.abs(J - ref).max() < 1e-5 * np.abs(ref).max()
    e, vr, vt = 0.5, 0.0, 0.25          # A = 3 (eps - 2 vt) = 0, B = 0
    out = fast_rt_jac(e, vr, vt, *args)
    assert out[0] == out[1] == 0.0
    h = 1e-7                            # d/dvt = -6 dF/dA: one-sided along A > 0 (vt down)
    fr, ft = fast_rt(e, vr, vt - h, *args)
    assert out[6] == pytest.approx(-fr / h, rel=1e-6)
    assert out[7] == pytest.approx(-ft / h, rel=1e-6)


@pytest.mark.parametrize('model', ['fast', 'short', 'paper'])
def test_packed_force_jac_matches_packed_force(model):
    from rod_rotor_sim.bearing import make_packed
    from rod_rotor_sim.bearing._dispatch import packed_force, packed_force_jac
    mid, pack = make_packed(model, 1.0)
    s = _state(0.55, 1.2, 0.07, -0.03)
    out = packed_force_jac(mid, *s, pack)
    assert np.allclose(out[:2], packed_force(mid, *s, pack), rtol=1e-12, atol=1e-15)
    ref = _central_jac(lambda *z: packed_force(mid, *z, pack), s, h=1e-6)
    J = np.array(out[2:]).reshape(2, 4)
    assert np.abs(J - ref).max() < 1e-5 * np.abs(ref).max()
    # the origin (polar frame undefined): the fallback still gives the force
    o = packed_force_jac(mid, 0.0, 0.0, 0.01, 0.02, pack)
    assert np.allclose(o[:2], packed_force(mid, 0.0, 0.0, 0.01, 0.02, pack), rtol=1e-12)


def test_fast_coefficients_disk_cache_is_exact_and_keyed(tmp_path, monkeypatch):
    # a warm start loads the bicubic patches from disk (no SciPy import, no splining): the
    # loaded patches are the computed ones bit for bit; another L/D is another entry
    from rod_rotor_sim.bearing import fast
    monkeypatch.setenv('NUMBA_CACHE_DIR', str(tmp_path))
    compute = fast._coefficients.__wrapped__
    a = compute(0.8, 'periodic')
    files = list(tmp_path.glob('fast_coef_*.npz'))
    assert len(files) == 1
    b = compute(0.8, 'periodic')                 # from the file
    assert np.array_equal(a[0], b[0]) and a[1:] == b[1:]
    t = fast.load_table()
    ref = fast._compute_coefficients(t, 'F_periodic', 0.8)
    assert np.array_equal(ref[0], b[0]) and ref[1:] == b[1:]
    compute(1.2, 'periodic')
    assert len(list(tmp_path.glob('fast_coef_*.npz'))) == 2
    with pytest.raises(ValueError, match='tabulated'):      # validated before the cache
        compute(0.01, 'periodic')
