"""Bearing film models against independent facts (textbook closed forms, quadrature, symmetry)."""
import math

import numpy as np
import pytest
from numba import njit
from scipy.integrate import quad

from rod_rotor_sim.bearing import _kernels as K
from rod_rotor_sim.bearing import film_force, film_force_si, make_kernel

KERNEL_MODELS = ('short', 'long', 'paper')


@pytest.mark.parametrize('eps', [0.05, 0.3, 0.7, 0.95])
def test_short_matches_ocvirk_textbook(eps):
    # Ocvirk: W c^2/(mu omega R L^3) = eps sqrt(pi^2 (1-eps^2) + 16 eps^2)/(4 (1-eps^2)^2),
    # tan(attitude) = pi sqrt(1-eps^2)/(4 eps)
    ld = 0.5
    fx, fy = film_force('short', 0.0, eps, 0.0, 0.0, ld)
    w = 4 * ld ** 2 * eps * math.sqrt(math.pi ** 2 * (1 - eps ** 2) + 16 * eps ** 2) / (
        4 * (1 - eps ** 2) ** 2)
    assert math.hypot(fx, fy) == pytest.approx(w, rel=1e-10)
    att = math.atan2(-fx, fy)  # journal below the centre: angle of the load line from it
    assert att == pytest.approx(math.atan(math.pi * math.sqrt(1 - eps ** 2) / (4 * eps)),
                                rel=1e-10)


@pytest.mark.parametrize('eps', [0.1, 0.5, 0.9])
def test_long_matches_half_sommerfeld_textbook(eps):
    # half-Sommerfeld long bearing (lambda in [-1, 1], P = p c^2/(2 mu omega R^2)):
    # Fr = 12 eps^2/((2+eps^2)(1-eps^2)), Ft = -6 pi eps/((2+eps^2) sqrt(1-eps^2))
    fx, fy = film_force('long', 0.0, eps, 0.0, 0.0, 1.0)
    assert fy == pytest.approx(12 * eps ** 2 / ((2 + eps ** 2) * (1 - eps ** 2)), rel=1e-10)
    assert fx == pytest.approx(-6 * math.pi * eps / ((2 + eps ** 2) * math.sqrt(1 - eps ** 2)),
                               rel=1e-10)


@pytest.mark.parametrize('eps', [0.0, 0.2, 0.8, 0.99])
@pytest.mark.parametrize('pa,pb', [(0.3, 2.9), (-2.0, 4.0), (1.0, 7.5)])
def test_closed_form_integrals_vs_quadrature(eps, pa, pb):
    def h(p):
        return 1 + eps * math.cos(p)
    funcs = [lambda p: 1 / h(p) ** 3, lambda p: math.cos(p) / h(p) ** 3,
             lambda p: math.sin(p) / h(p) ** 3, lambda p: math.cos(p) ** 2 / h(p) ** 3,
             lambda p: math.sin(p) * math.cos(p) / h(p) ** 3,
             lambda p: math.sin(p) ** 2 / h(p) ** 3]
    got = K.moments(eps, pa, pb)
    for f, g in zip(funcs, got):
        ref = quad(f, pa, pb, limit=400, epsabs=1e-12, epsrel=1e-12)[0]
        assert g == pytest.approx(ref, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize('model', KERNEL_MODELS)
def test_rotation_equivariance(model):
    # rotating the state by beta rotates the force by beta (isotropic bearing)
    state = np.array([0.3, 0.45, 0.12, -0.2])
    f0 = np.array(film_force(model, *state, 0.8))
    for beta in (0.7, 2.5, -1.9):
        c, s = math.cos(beta), math.sin(beta)
        rot = np.array([[c, s], [-s, c]])
        st = np.concatenate([rot @ state[:2], rot @ state[2:]])
        f1 = np.array(film_force(model, *st, 0.8))
        assert np.allclose(f1, rot @ f0, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize('model', KERNEL_MODELS)
@pytest.mark.parametrize('eps', [0.0, 0.3, 0.8])
def test_pure_radial_squeeze_dissipates(model, eps):
    # journal moving along the line of centres without rotation-induced wedge: the film
    # force on the journal, -(Fx, Fy), must oppose the velocity.  Remove the wedge term by
    # th' = 1/2 (A = 0): Xd, Yd = radial v + eps/2 tangential.
    th = 0.4
    er = np.array([math.sin(th), math.cos(th)])
    et = np.array([math.cos(th), -math.sin(th)])
    for v in (0.3, -0.3):
        vel = v * er + 0.5 * eps * et
        f = np.array(film_force(model, *(eps * er), *vel, 1.0))
        assert -f @ (v * er) < 0.0


def test_kernel_callable_from_njit_loop():
    @njit
    def loop(func, args, n):
        sx = 0.0
        for k in range(n):
            fx, fy = func(0.3 * math.sin(k * 0.01), 0.3 * math.cos(k * 0.01), 0.01, 0.02, args)
            sx += fx
        return sx

    for model in KERNEL_MODELS:
        func, args = make_kernel(model, 1.0)
        ref = sum(film_force(model, 0.3 * math.sin(k * 0.01), 0.3 * math.cos(k * 0.01),
                             0.01, 0.02, 1.0)[0] for k in range(20))
        assert loop(func, args, 20) == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize('model,opts', [('short', {}), ('long', {}), ('long', {'zone': 'paper'}),
                                        ('paper', {}), ('paper', {'zone': 'dynamic'}),
                                        ('paper', {'zone': 'gumbel', 'n_terms': 7}),
                                        ('fast', {}), ('fast', {'film': 'inlet'})])
def test_packed_force_is_bit_identical_to_the_model_kernel(model, opts):
    # the rotor's one compiled entry point (integer model id, fixed argument types)
    from rod_rotor_sim.bearing import make_packed
    from rod_rotor_sim.bearing._dispatch import packed_force
    func, args = make_kernel(model, 0.8, **opts)
    mid, pack = make_packed(model, 0.8, **opts)
    rng = np.random.default_rng(3)
    states = [(0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.1, -0.2), (0.0, 1.2, 0.0, 0.0)]
    states += [tuple(v) for v in rng.uniform(-0.7, 0.7, (40, 4))]
    for st in states:
        assert packed_force(mid, *st, pack) == func(*st, args)
    mid0, pack0 = make_packed('none', 0.8)
    assert packed_force(mid0, 0.3, 0.2, 0.1, 0.0, pack0) == (0.0, 0.0)


def test_kernel_saturates_beyond_eps_max():
    func, args = make_kernel('short', 1.0)
    f_in = func(0.0, K.EPS_MAX, 0.0, 0.0, args)
    f_out = func(0.0, 1.2, 0.0, 0.0, args)
    assert np.all(np.isfinite(f_out)) and np.allclose(f_in, f_out)


@pytest.mark.parametrize('bad', [dict(y=1.0e-3), dict(y=float('nan')), dict(length=0.0)])
def test_si_boundary_rejects_bad_input(bad):
    kw = dict(x=0.0, y=0.5e-4, xd=0.0, yd=0.0, omega=200.0, radius=0.075, length=0.15,
              clearance=1e-4, viscosity=0.02)
    kw.update(bad)
    with pytest.raises(ValueError):
        film_force_si('short', **kw)


def test_si_wrapper_scaling_and_direction():
    # journal below the centre, static: film force on the journal points up (-y)
    fx, fy = film_force_si('long', 0.0, 0.5e-4, 0.0, 0.0, 200.0, 0.075, 0.15, 1e-4, 0.02)
    Fx, Fy = film_force('long', 0.0, 0.5, 0.0, 0.0, 1.0)
    scale = 0.02 * 200.0 * 0.075 ** 3 * 0.15 / 1e-8
    assert fy == pytest.approx(-scale * Fy) and fy < 0
    assert fx == pytest.approx(-scale * Fx)


@pytest.mark.parametrize('eps', [0.05, 0.2, 0.4, 0.6, 0.9])
@pytest.mark.parametrize('vr,vt', [(0.0, 0.0), (0.2, 0.1), (-0.3, 0.4)])
def test_reynolds_zone_end_matches_quadrature_root(eps, vr, vt):
    # phi_c of the Reynolds zone: root of int_pa^pc (g - g(pc))/H^3 = 0, by brentq + quad
    from scipy.optimize import brentq
    A, B = 3 * (eps - 2 * vt), 6 * vr
    phi0 = math.atan2(B, A)

    def g(s):
        return A * math.cos(s) + B * math.sin(s)

    # paper zone: pa = 0, moved on to 4 phi0 - 2 pi where no Reynolds end exists from 0
    # (phi0 > pi/2, the force jump of issue 13)
    pa_paper = 0.0 if phi0 <= math.pi / 2 else 4 * phi0 - 2 * math.pi
    for mode, pa in ((K.ZONE_DYNAMIC, phi0), (K.ZONE_PAPER, pa_paper)):
        assert K.zone(eps, A, B, mode)[0] == pytest.approx(pa)

        def F(pc, pa=pa):
            return quad(lambda s: (g(s) - g(pc)) / (1 + eps * math.cos(s)) ** 3, pa, pc,
                        limit=200)[0]
        hi = min(phi0 + 2 * math.pi, pa + 2 * math.pi)
        got = K.zone(eps, A, B, mode)[1]
        if F(hi) >= 0:
            assert got == pytest.approx(hi)
        else:
            assert got == pytest.approx(brentq(F, phi0 + math.pi, hi, xtol=1e-13), abs=1e-9)


@pytest.mark.parametrize('argv', [['--eps', '1.0'], ['--eps', 'nan'],
                                  ['--eps', '0.3', '--ld', '0'],
                                  ['--eps', '-0.1']])
def test_cli_bad_input_is_one_line_error_exit_2(argv, capsys):
    import argparse
    from rod_rotor_sim.cli import bearing as bearing_cli
    p = argparse.ArgumentParser()
    bearing_cli.add_arguments(p)
    base = ['--model', 'short', '--ld', '1']
    args = p.parse_args(base + argv)
    assert bearing_cli.run(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('rod-rotor-sim bearing: error:') and '\n' not in err


def test_cli_json_static_sommerfeld(capsys):
    import argparse
    import json
    from rod_rotor_sim.cli import bearing as bearing_cli
    p = argparse.ArgumentParser()
    bearing_cli.add_arguments(p)
    assert bearing_cli.run(p.parse_args(['--model', 'short', '--ld', '0.5', '--eps', '0.3',
                                         '--json'])) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['sommerfeld'] == pytest.approx(1 / (math.pi * out['F']))
    assert out['attitude_deg'] == pytest.approx(
        math.degrees(math.atan(math.pi * math.sqrt(1 - 0.09) / 1.2)))
