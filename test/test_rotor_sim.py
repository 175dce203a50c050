"""Time integration of the rotor against independent references."""
import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from rod_rotor_sim.bearing import film_force
from rod_rotor_sim.params import load_config
from rod_rotor_sim.rotor import ContactEvent, Simulation, SimulationDiverged, mechanical_energy

CFG = 'config/paper_rotor.yaml'


def _params(**upd):
    return load_config(CFG, {k.replace('__', '.'): v for k, v in upd.items()})


def _free(params, integrator='improved-newmark', spr=64):
    """No film, no gravity, no wall: the conservative linear(+cubic) rotor with gyroscopics."""
    params = params.with_updates({'rub.stiffness': 0.0})
    sim = Simulation(params, bearing='none', integrator=integrator, steps_per_rev=spr)
    sim.set_gravity_enabled(False)
    return sim


def _harmonic(sim, T):
    """Exact steady unbalance response of the free linear rotor: Re(Z e^{i wbar T})."""
    lin, w = sim.linear, sim.wbar
    dm = sim.dm
    F = np.zeros(12, dtype=complex)
    for j, ix in enumerate((2, 6)):
        me = dm.m_disk[j] * dm.ecc[j] * w * w * np.exp(1j * dm.phase[j])
        F[ix] = -1j * me               # sin(phi) = Re(-i e^{i phi})
        F[ix + 1] = me                 # cos(phi)
    Z = np.linalg.solve(lin.K - w * w * lin.M + 1j * w * w * lin.G, F)
    e = np.exp(1j * w * np.asarray(T))[..., None]
    return (Z * e).real, (1j * w * Z * e).real


@pytest.mark.parametrize('integrator', ['improved-newmark', 'newmark'])
def test_convergence_order_on_exact_linear_solution(integrator):
    p = _params(contact__kr=0.0, unbalance__disk_2__phase_deg=90.0)
    errs = []
    for spr in (32, 64, 128):
        sim = _free(p, integrator, spr)
        q0, v0 = _harmonic(sim, 0.0)
        sim.set_state(q0, v0 / sim.wbar)
        b = sim.advance(spr * 4)
        T = b.t * sim.scales.omega_ref
        qx, _ = _harmonic(sim, T)
        errs.append(np.max(np.abs(b.q_dimless - qx)) / np.max(np.abs(qx)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 1.8) and np.all(orders < 2.3), (errs, orders)


def test_rk_reference_matches_exact_linear_solution():
    p = _params(contact__kr=0.0)
    sim = _free(p, 'rk', 32)
    q0, v0 = _harmonic(sim, 0.0)
    sim.set_state(q0, v0 / sim.wbar)
    b = sim.advance(64)
    qx, _ = _harmonic(sim, b.t * sim.scales.omega_ref)
    assert np.max(np.abs(b.q_dimless - qx)) < 1e-7 * np.max(np.abs(qx))


def _free_vibration_state(sim):
    q0 = np.zeros(12)
    q0[[2, 3]] = 0.5, -0.3                 # disk 1 displaced, disk 2 tilted: joint and G act
    q0[8] = 2e-4
    v0 = np.zeros(12)
    v0[6] = 0.4
    sim.set_state(q0, v0 / sim.wbar)
    sim.set_unbalance(1, eccentricity_m=0.0)
    sim.set_unbalance(2, eccentricity_m=0.0)


def test_energy_exactly_conserved_linear_with_gyroscopics():
    sim = _free(_params(contact__kr=0.0, speed_rpm=3000.0), spr=64)
    _free_vibration_state(sim)
    q, v, _ = sim.state_T
    e0 = mechanical_energy(sim.linear, 0.0, q, v)[0]
    sim.advance(64 * 20)
    q, v, _ = sim.state_T
    # average-acceleration Newmark conserves the quadratic energy of a linear system with a
    # skew (gyroscopic) velocity term to round-off
    assert abs(mechanical_energy(sim.linear, 0.0, q, v)[0] - e0) < 1e-10 * e0


def test_energy_with_cubic_joint_conserved_to_second_order():
    p = _params(contact__kr=20.0 * 4.434e14)        # strong cubic joint
    drift = []
    for spr in (128, 256):
        sim = _free(p, spr=spr)
        _free_vibration_state(sim)
        kr = sim.dm.kr
        q, v, _ = sim.state_T
        e0 = mechanical_energy(sim.linear, kr, q, v)[0]
        b = sim.advance(spr * 5)
        vd = np.gradient(b.q_dimless, b.t * sim.scales.omega_ref, axis=0)
        q, v, _ = sim.state_T
        drift.append(abs(mechanical_energy(sim.linear, kr, q, v)[0] - e0) / e0)
        assert np.isfinite(vd).all()
    assert drift[0] > 1e-9                      # the cubic term is really active
    assert drift[0] / drift[1] > 3.0, drift     # O(dt^2)


def test_static_equilibrium_against_bearing_static_solution():
    """Gravity only: time-march from the centred state and compare with the journal position
    that carries its share of the weight per bearing.film_force, and with the disk sag.
    """
    p = _params(unbalance__disk_1__eccentricity=0.0, unbalance__disk_2__eccentricity=0.0,
                speed_rpm=1800.0)
    sim = Simulation(p, bearing='short', steps_per_rev=64)
    sim.advance(64 * 300)
    q, v, _ = sim.state_T
    dm = sim.dm
    sigma = dm.sigma(sim.wbar)
    load = dm.m_a + dm.m_disk[0]          # each bearing carries one journal and one disk

    def res(xy):
        fx, fy = film_force('short', xy[0], xy[1], 0.0, 0.0, dm.ld)
        return [-sigma * fx, load - sigma * fy]

    xy = fsolve(res, [0.1, 0.3], xtol=1e-13)
    np.testing.assert_allclose(q[[0, 1]], xy, atol=2e-5)
    np.testing.assert_allclose(q[[10, 11]], xy, atol=2e-5)
    assert np.max(np.abs(v)) < 1e-5
    # disk sag relative to the chord: station stiffness carries the disk weight, no moment
    kk = np.array([[dm.k11, dm.k14[0]], [dm.k14[0], dm.k44]])
    sag = np.linalg.solve(kk, [dm.m_disk[0], 0.0])[0]
    assert q[3] - q[1] == pytest.approx(sag, rel=1e-4)
    # and the Newton solver used for initial_state='static' agrees
    np.testing.assert_allclose(sim.static_equilibrium(), q, atol=5e-5)


def test_mirror_symmetry_and_antisymmetric_perturbation():
    p = _params()
    sim = Simulation(p, bearing='short', steps_per_rev=128)
    b = sim.advance(128 * 10).q_dimless.copy()
    scale = np.max(np.abs(b[:, :4]))
    assert np.max(np.abs(b[:, 0:2] - b[:, 10:12])) < 1e-10 * scale        # A == B
    assert np.max(np.abs(b[:, 2:4] - b[:, 6:8])) < 1e-10 * scale          # O1 == O2
    assert np.max(np.abs(b[:, 4:6] + b[:, 8:10])) < 1e-10                 # tilts mirrored
    # antisymmetric perturbation of the disks: the symmetric orbit at wbar = 1 is stable to it
    q, qp = sim.state
    d0 = 0.05
    q[2] += d0
    q[6] -= d0
    sim.set_state(q, qp)
    b = sim.advance(128 * 60).q_dimless
    anti = np.abs(b[:, 2] - b[:, 6]) / 2
    # the anti-phase mode barely moves the journals, so the film hardly damps it: it decays,
    # but only by ~1 % per 20 revolutions (docs/ROTOR.md)
    first, last = anti[:128 * 20].max(), anti[-128 * 20:].max()
    assert last < first * 0.995
    assert last > 0.9 * d0


def test_unequal_unbalance_phase_breaks_symmetry_at_runtime():
    sim = Simulation(_params(), bearing='short', steps_per_rev=64)
    sim.advance(64 * 5)
    sim.set_unbalance(2, phase_deg=180.0)
    b = sim.advance(64 * 20).q_dimless
    assert np.max(np.abs(b[-64:, 2] - b[-64:, 6])) > 0.05


def test_speed_ramp_angle_continuous_and_revolutions_by_angle():
    p = _params(speed_rpm=2000.0)
    sim = Simulation(p, bearing='short', steps_per_rev=64, initial_state='static')
    b0 = sim.advance(64)
    phi0, t0 = sim.angle, sim.time
    assert phi0 == pytest.approx(2 * math.pi, rel=1e-12)
    sim.set_speed_rpm(1200.0, ramp_rpm_per_s=3200.0)         # 0.25 s ramp, then constant
    blocks = [sim.advance(500) for _ in range(4)]
    assert np.shares_memory(blocks[0].t, blocks[1].t)       # views: copy what you keep
    blocks = []
    for _ in range(4):
        b = sim.advance(500)
        blocks.append((b.t.copy(), b.angle.copy(), b.speed_rpm.copy()))
    t, ang, rpm = (np.concatenate(x) for x in zip(*blocks))
    t0 += 0.0
    w = 2 * math.pi / 60
    tr = 0.25
    s = t - t0
    exact = np.where(s < tr, 2000 * w * s - 0.5 * 3200 * w * s * s,
                     2000 * w * tr - 0.5 * 3200 * w * tr * tr + 1200 * w * (s - tr)) + phi0
    np.testing.assert_allclose(ang, exact, rtol=1e-10)
    assert np.all(np.diff(ang) > 0)
    assert rpm[-1] == pytest.approx(1200.0) and rpm[0] < 2000.0
    assert sim.revolutions == pytest.approx(ang[-1] / (2 * math.pi))
    # about 64 steps per revolution at every speed
    dphi = np.diff(ang)
    assert np.all(np.abs(dphi - 2 * math.pi / 64) < 0.02 * 2 * math.pi / 64)
    assert b0.t[0] > 0


def test_speed_step_keeps_state_and_angle():
    sim = Simulation(_params(), bearing='short', steps_per_rev=64, initial_state='static')
    b = sim.advance(64 * 3)
    typical = np.max(np.abs(np.diff(b.q_dimless, axis=0)))
    q_before, _ = sim.state
    phi = sim.angle
    sim.set_speed_rpm(2500.0)
    b = sim.advance(1)
    assert b.speed_rpm[0] == pytest.approx(2500.0)
    assert abs(b.angle[0] - phi - 2 * math.pi / 64) < 1e-12
    assert np.max(np.abs(b.q_dimless[0] - q_before)) < 1.5 * typical


def test_wall_contact_events_and_bounded_motion():
    # standing shaft without film: the journals drop onto the wall and come to rest there
    sim = Simulation(_params(speed_rpm=0.0), bearing='none', steps_per_rev=256)
    b = sim.advance(6000)
    starts = [e for e in b.events if e.kind == 'start']
    assert {e.station for e in starts} == {'A', 'B'}
    assert all(isinstance(e, ContactEvent) and e.normal_force_n > 0 for e in b.events)
    eps = np.hypot(b.q_dimless[:, 0], b.q_dimless[:, 1])
    assert eps.max() < 1.5 and np.isfinite(b.q).all()
    assert b.contact[-1]
    assert sim.in_contact == (True, True)
    # resting penetration = load per bearing / wall stiffness
    dm = sim.dm
    load = (dm.m_a + dm.m_disk[0]) / dm.rub_stiffness
    assert eps[-1000:].mean() - dm.rub_eps == pytest.approx(load, rel=0.05)


def test_large_unbalance_rubs_and_stays_bounded():
    # wall inside the film's range: the film (squeeze term ~ (1 - eps^2)^-1.5) cannot stop it
    p = _params(unbalance__disk_1__eccentricity=1e-3, unbalance__disk_2__eccentricity=1e-3,
                rub__clearance_ratio=0.6)
    sim = Simulation(p, bearing='short', steps_per_rev=128)
    b = sim.advance(128 * 20)
    assert len(b.events) >= 2
    assert any(e.kind == 'end' for e in b.events)
    assert np.hypot(b.q_dimless[:, 0], b.q_dimless[:, 1]).max() < 2.0


def test_diverging_state_raises_with_time_and_state():
    # no film and no wall: the rotor falls freely until it leaves the physical range
    sim = Simulation(_params(rub__stiffness=0.0), bearing='none', steps_per_rev=64)
    with pytest.raises(SimulationDiverged) as info:
        for _ in range(100):
            sim.advance(1000)
    err = info.value
    assert 't = ' in str(err) and 'yA=' in str(err)
    assert err.time > 0 and err.state.shape == (12,)
    q, qp = sim.state
    assert np.isfinite(q).all() and np.isfinite(qp).all()      # left at the last good step
    assert np.max(np.abs(q)) < 1e3


def test_streaming_blocks_continue_and_are_views():
    sim = Simulation(_params(), bearing='short', steps_per_rev=64)
    b1 = sim.advance(100)
    t_end = b1.t[-1]
    b2 = sim.advance(100)
    assert b2.t[0] > t_end
    assert np.shares_memory(b1.q, b2.q)          # preallocated buffer reused
    np.testing.assert_allclose(b2.q[:, :4], b2.q_dimless[:, :4] * sim.scales.clearance)


def test_one_compiled_loop_signature_per_bearing_pack_family():
    # the loop is cacheable on disk because its argument types do not depend on the model,
    # only on its pack's family (bearing._dispatch: the table, the analytic films)
    import numba

    from rod_rotor_sim.rotor import _kernels as RK
    sigs, family = set(), {}
    for bearing in ('short', 'long', 'paper', 'fast', 'none'):
        sim = Simulation(_params(), bearing=bearing, steps_per_rev=64)
        sim.advance(2)
        sigs |= set(RK.run_block.signatures)
        family[bearing] = numba.typeof(sim._pack)
    # the fault terms' argument (the last) is None for a rotor without faults or the parameters
    # (rotor.faults.active): which variant this worker's other tests compiled first varies
    assert len({sig[:-1] for sig in sigs}) == 2
    assert len({sig[-1] for sig in sigs}) <= 2
    assert family['fast'] == family['none'] != family['short']
    assert family['short'] == family['long'] == family['paper']
    assert RK.run_block._cache.__class__.__name__ == '_DepsFunctionCache'


def test_improved_newmark_orbit_matches_dop853_within_one_percent():
    p = _params()
    ref = Simulation(p, bearing='short', integrator='rk', steps_per_rev=64,
                     initial_state='static').advance(64 * 12).q_dimless[-64 * 4:].copy()
    sim = Simulation(p, bearing='short', steps_per_rev=256, initial_state='static')
    q = sim.advance(256 * 12).q_dimless[3::4][-64 * 4:]      # same instants as the reference
    for ix in (0, 1, 2, 3):
        pp = np.ptp(ref[:, ix])
        assert np.max(np.abs(q[:, ix] - ref[:, ix])) < 0.01 * pp


def test_sigma_fixed_equals_speed_mode_until_the_speed_changes():
    runs = []
    for mode in ('speed', 'fixed'):
        sim = Simulation(_params(model__sigma_mode=mode), bearing='short', steps_per_rev=64)
        a = sim.advance(200).q_dimless.copy()
        sim.set_speed_rpm(2400.0)
        b = sim.advance(200).q_dimless.copy()
        runs.append((a, b))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert np.max(np.abs(runs[0][1] - runs[1][1])) > 1e-4
