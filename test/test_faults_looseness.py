"""Bearing pedestals (``support.model: pedestal``) and the loose hold-down (fault
``looseness``), docs/MODEL.md section 14.

(a) the pedestal's natural frequency and damping against the single-DOF closed form, from the
linear model and from a free decay integrated by the Newmark loop; the static housing sag
against the lever rule; the condensed step (housings eliminated per step) against a dense
solve of the 16 x 16 step matrix; (b) very stiff pedestals reproduce the rigid-support orbit
within 0.1 %; (c) the rigid default is bit-identical to the runs the code made before the
pedestals existed (test/data/rigid_reference.npz); (d) scenarios/looseness.yaml played
offline shows the looseness signature in the recording (1/2X, harmonics of the housing
velocity), the tight baseline does not.
"""
from __future__ import annotations

import json
import math
import platform
from pathlib import Path

import numpy as np
import pytest

from rod_rotor_sim.params.files import load_config
from rod_rotor_sim.rotor import _kernels as K
from rod_rotor_sim.rotor import _kernels_ped as KP
from rod_rotor_sim.rotor.model import (HOUSINGS, JOURNALS, N_DOF, N_DOF_PEDESTAL,
                                       static_bearing_loads)
from rod_rotor_sim.rotor.simulation import Simulation

C = 195e-6                               # the paper rotor's clearance [m]
DATA = Path(__file__).resolve().parent / 'data'
SCENARIOS = Path(__file__).resolve().parents[1] / 'scenarios'
PED = {'support.model': 'pedestal', 'support.mass': 80.0, 'support.stiffness_x': 3.0e7,
       'support.stiffness_y': 6.0e7, 'support.damping_x': 4.0e3, 'support.damping_y': 1.0e4}


NO_UNBALANCE = {'unbalance.disk_1.eccentricity': 0.0, 'unbalance.disk_2.eccentricity': 0.0}


def _params(**upd):
    return load_config('paper_rotor.yaml').with_updates({**PED, **upd})


# --- (a) the pedestal against closed forms ---------------------------------------------------
def test_pedestal_modes_are_the_closed_form_single_dof_oscillator():
    p = _params()
    sim = Simulation(p, bearing='none')
    assert sim.n_dof == N_DOF_PEDESTAL and sim._M.shape == (16, 16)
    # with the film (the only journal-housing coupling) off, each housing is k_p on m_p:
    # omega = sqrt(k/m) straight from the SI values, in units of omega_ref = sqrt(g/c)
    w_ref = math.sqrt(9.81 / C)
    expect = sorted([math.sqrt(p[f'support.stiffness_{d}'] / p['support.mass']) / w_ref
                     for d in 'xy' for _ in 'AB'])
    lin = sim.linear
    keep = [h for pair in HOUSINGS for h in pair]
    m, k = lin.M[np.ix_(keep, keep)], lin.K[np.ix_(keep, keep)]
    got = np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(m, k)).real))
    np.testing.assert_allclose(got, expect, rtol=1e-12)
    # the housings couple to nothing in M, G, K (only through the film)
    for mat in (lin.M, lin.G, lin.K):
        off = mat[np.ix_(keep, range(N_DOF))]
        assert not off.any()


def test_pedestal_free_decay_integrated_matches_the_damped_oscillator():
    """Newmark (average acceleration) on a free housing: its frequency error is the method's
    known period elongation, (omega dt)^2/12 at small steps; the decay the damping ratio.
    """
    p = _params(**NO_UNBALANCE)
    sim = Simulation(p, bearing='none', steps_per_rev=2000)
    sim.set_gravity_enabled(False)
    q0 = np.zeros(16)
    q0[HOUSINGS[1][1]] = 0.2                 # housing B, y: 0.2 c off its rest, let go
    sim.set_state_T(q0, np.zeros(16))
    blk = sim.advance(6000)
    y = blk.housing[:, 3]
    t = blk.t
    k, m, c = p['support.stiffness_y'], p['support.mass'], p['support.damping_y']
    wn = math.sqrt(k / m)
    zeta = c / (2.0 * math.sqrt(k * m))
    wd = wn * math.sqrt(1.0 - zeta ** 2)
    # zero up-crossings -> damped period; successive peaks -> logarithmic decrement
    up = np.flatnonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))
    tc = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    period = np.mean(np.diff(tc))
    dt = t[1] - t[0]
    elong = 1.0 + (wd * dt) ** 2 / 12.0      # trapezoidal rule's period elongation
    assert abs(2 * math.pi / period / (wd / elong) - 1.0) < 2e-4
    pk = [y[i:j].max() for i, j in zip(up[:-1], up[1:])]
    delta = np.mean(np.log(np.array(pk[:-1]) / np.array(pk[1:])))
    zeta_meas = delta / math.sqrt(4 * math.pi ** 2 + delta ** 2)
    assert abs(zeta_meas / zeta - 1.0) < 0.01, (zeta_meas, zeta)
    # nothing else moved (the film is off); the journal probes, on the housing, see it move
    assert not sim.state_T[0][:N_DOF].any()
    np.testing.assert_allclose(blk.q_dimless[:, 11], -blk.housing[:, 3] / C, rtol=1e-14)
    assert blk.housing_velocity.shape == (6000, 4)
    v_fd = np.gradient(y, t)
    assert np.abs(blk.housing_velocity[50:-50, 3] - v_fd[50:-50]).max() < 2e-3 * np.abs(v_fd).max()


def test_static_housing_sag_is_the_lever_rule_through_the_film():
    """At the gravity equilibrium the film hands each journal's load to its housing: the housing
    sags (journal load + housing weight)/k_p, the loads from the lever rule of the shaft.
    """
    p = _params()
    sim = Simulation(p, initial_state='static')
    q, _ = sim.state
    dm = sim.dm
    loads = static_bearing_loads(dm)
    for (hx, hy), load in zip(HOUSINGS, loads):
        sag = (load + dm.ped_mass) * dm.scales.force / p['support.stiffness_y']    # [m]
        assert q[hy] * C == pytest.approx(sag, rel=1e-8)
        assert abs(q[hx]) < 1e-9
    # lever rule independently, from the SI masses and positions
    m = p['journal_b.mass'] + sum(p[f'disk_{j}.mass'] * p[f'shaft.disk_{j}.position']
                                  / p['shaft.length'] for j in (1, 2))
    assert loads[1] * dm.scales.mass == pytest.approx(m, rel=1e-12)
    # the journal sits in its housing where the rigid-support journal sits in its bearing
    rigid = Simulation(load_config('paper_rotor.yaml'), initial_state='static').state[0]
    for (jx, jy), (hx, hy) in zip(JOURNALS, HOUSINGS):
        assert q[jx] - q[hx] == pytest.approx(rigid[jx], abs=1e-8)
        assert q[jy] - q[hy] == pytest.approx(rigid[jy], abs=1e-8)


@pytest.mark.parametrize('tangent', [False, True])
def test_condensed_step_with_housings_matches_a_dense_solve(tangent):
    """The housings eliminated per step (Q = (D_h - J)^-1 per bearing) against numpy's solve
    of the full 16 x 16 K~ = K0 - E J E^T, E = +1 on the journal, -1 on its housing.
    """
    sim = Simulation(_params(**{'shaft.damping_beta': 5e-5}))
    par, beta = sim._par, sim._par[K.P_BETA]
    rng = np.random.default_rng(7)
    ws, piv, _ = K.workspace(16)
    worst = 0.0
    for w in (0.4, 1.0, 1.6):
        dt = 2 * np.pi / (120 * w)
        a0, c1 = 1.0 / (par[K.P_ALPHA] * dt * dt), par[K.P_GAMMA] / (par[K.P_ALPHA] * dt)
        K._condense(c1, a0, w, beta, sim._M, sim._G, sim._K, par, ws, piv)
        ch = np.r_[np.zeros(12), par[K.P_PED_C:K.P_PED_C + 4]]
        bk = np.zeros((16, 16))
        bk[:12, :12] = beta * sim._K[:12, :12]       # beta: the shaft's, not the pedestals'
        dmat = w * sim._G + bk + np.diag(ch)
        np.testing.assert_allclose(ws[K.WS_D], dmat, rtol=0, atol=1e-12)
        for _ in range(5):
            jac = rng.normal(size=(2, 2, 4)) * 10.0 ** rng.uniform(0, 4)
            KP._factor_journals_ped(ws, piv, jac, c1, tangent)
            b = rng.normal(size=16)
            x = b.copy()
            KP._solve_step_ped(x, ws, piv)
            kt = sim._K + a0 * sim._M + c1 * dmat
            if tangent:
                for s, ((jx, jy), (hx, hy)) in enumerate(zip(JOURNALS, HOUSINGS)):
                    e = np.zeros((16, 2))
                    e[[jx, jy], [0, 1]] = 1.0
                    e[[hx, hy], [0, 1]] = -1.0
                    kt -= e @ (jac[s, :, :2] + c1 * jac[s, :, 2:]) @ e.T
            ref = np.linalg.solve(kt, b)
            worst = max(worst, np.abs(x - ref).max() / np.abs(ref).max())
    assert worst < 1e-10, worst


def test_pedestal_newmark_matches_dop853():
    """The compiled step with the housings eliminated per step against SciPy's DOP853 on the
    16-DOF right-hand side (another code path: ``rhs`` -> ``force``): the first 6 revolutions
    from the static state, 8 instants per revolution, journals (relative), disk 1, housings.
    """
    p = _params(**{'unbalance.disk_2.phase_deg': 60.0})
    out = {}
    for integ, spr in (('improved-newmark', 512), ('rk', 64)):
        sim = Simulation(p, integrator=integ, steps_per_rev=spr, initial_state='static',
                         rtol=1e-9, atol=1e-11)
        b = sim.advance(6 * spr)
        out[integ] = (b.q_dimless[spr - 1::spr // 8].copy(), b.housing[spr - 1::spr // 8].copy())
    (qn, hn), (qr, hr) = out['improved-newmark'], out['rk']
    for a, r in ((qn[:, [0, 1]], qr[:, [0, 1]]), (qn[:, [2, 3]], qr[:, [2, 3]]),
                 (qn[:, [10, 11]], qr[:, [10, 11]]), (hn, hr)):
        assert np.abs(a - r).max() < 1e-3 * np.ptp(r, axis=0).max()


# --- (b) stiff pedestals: the rigid-support limit ----------------------------------------------
# explicit: at a step where the paper's explicit film is accurate (at 120 steps/rev its step
# control refines a few steps, differently with another DOF count)
@pytest.mark.parametrize('treatment, spr', [('tangent', 120), ('explicit', 480)])
def test_very_stiff_pedestals_reproduce_the_rigid_supports(treatment, spr):
    base = load_config('paper_rotor.yaml').with_updates({
        'integration.force_treatment': treatment, 'unbalance.disk_2.phase_deg': 60.0,
        'integration.steps_per_rev': spr})
    stiff = base.with_updates({'support.model': 'pedestal', 'support.mass': 5.0,
                               'support.stiffness_x': 1e12, 'support.stiffness_y': 1e12,
                               'support.damping_x': 2e5, 'support.damping_y': 2e5})
    out = []
    for p in (base, stiff):
        sim = Simulation(p, initial_state='static')
        sim.advance(10 * spr)
        out.append(sim.advance(10 * spr).q_dimless.copy())
    rigid, ped = out
    for cols in ((0, 1), (2, 3), (6, 7), (10, 11)):
        r = rigid[:, cols]
        amp = np.abs(r - r.mean(axis=0)).max()          # orbit size of the station
        err = np.abs(ped[:, cols] - r).max()
        assert err < 1e-3 * amp, (cols, err / amp)


# --- (c) rigid default: bit-identical to the code before the pedestals -----------------------
REF_CASES = {
    'paper_tangent': ('paper_rotor.yaml', {'unbalance.disk_2.phase_deg': 90.0}),
    'paper_explicit': ('paper_rotor.yaml', {'integration.force_treatment': 'explicit'}),
    'rig': ('rig.yaml', {}),
    'faults_on': ('paper_rotor.yaml', {'bow.disk_1.magnitude': 2e-5,
                                       'misalignment.coupling_stiffness': 1e6,
                                       'misalignment.offset_y': 5e-5,
                                       'breathing.model': 'cosine',
                                       'breathing.stiffness_loss': 0.2,
                                       'shaft.damping_beta': 6e-5}),
    'rub': ('paper_rotor.yaml', {'unbalance.disk_1.eccentricity': 4.0 * C,
                                 'unbalance.disk_2.eccentricity': 4.0 * C,
                                 'rub.clearance_ratio': 0.6, 'speed_rpm': 3000.0}),
    'paper_film_newmark': ('paper_rotor.yaml', {'bearing.model': 'short',
                                                'integration.integrator': 'newmark'}),
    'rk': ('paper_rotor.yaml', {'integration.integrator': 'rk'}),
}


def reference_run(name):
    """The stored reference's run: static start, a block, a speed ramp of +600 rpm at 4000
    rpm/s, a block; every 10th row and the last, and the step-control counters + events.
    """
    cfg, upd = REF_CASES[name]
    sim = Simulation(load_config(cfg).with_updates(upd), initial_state='static')
    n = 40 if name == 'rk' else 500
    out = [sim.advance(n).q_dimless.copy()]
    sim.set_speed_rpm(sim.speed_rpm + 600.0, 4000.0)
    b = sim.advance(n)
    out.append(b.q_dimless.copy())
    q = np.concatenate(out)
    keep = np.r_[np.arange(0, len(q), 10), len(q) - 1]
    return q[keep], np.array(list(sim.step_control.values()) + [len(b.events)], dtype=float)


@pytest.mark.parametrize('name', list(REF_CASES))
def test_rigid_supports_are_bit_identical_to_before_the_pedestals(name):
    import numba
    ref = np.load(DATA / 'rigid_reference.npz')
    q, counters = reference_run(name)
    assert np.array_equal(counters, ref[name + '__step_control'])
    same_build = (str(ref['numba']) == numba.__version__ and str(ref['numpy']) == np.__version__
                  and str(ref['machine']) == platform.machine())
    if same_build:
        assert np.array_equal(q, ref[name]), np.abs(q - ref[name]).max()
    else:      # another numba/numpy/CPU may round its libm differently: then round-off only
        np.testing.assert_allclose(q, ref[name], rtol=0, atol=1e-9)


def test_rigid_is_the_default_and_has_no_housings():
    sim = Simulation(load_config('paper_rotor.yaml'))
    assert sim.n_dof == N_DOF and not sim.pedestal and sim.params['support.model'] == 'rigid'
    blk = sim.advance(10)
    assert blk.housing is None and blk.housing_velocity is None
    assert sim._par[K.P_LOOSE_ON] == 0.0


# --- the loose hold-down ----------------------------------------------------------------------
def test_loose_hold_down_is_the_bilinear_dead_band_force():
    """The compiled force on a housing moved d from its rest: -k_p d within the free play,
    -k_p d - k_c (|d| - g) sign(d) beyond (k_p from K, k_c here), at the loose bearing only.
    """
    p = _params(**{'support.looseness_stiffness': 2e8, 'support.looseness_gap': 5e-5,
                   'support.looseness_bearing': 'b', **NO_UNBALANCE})
    sim = Simulation(p, bearing='none')
    sim.set_gravity_enabled(False)
    dm = sim.dm
    rest = sim._par[K.P_PED_REST:K.P_PED_REST + 4]
    g, kc = 5e-5 / C, 2e8 * C / dm.scales.force
    f = np.zeros(16)
    for d in (-3.0, -0.2, 0.1, 0.25, 0.2564, 1.7):
        for i, hdof in enumerate((12, 13, 14, 15)):
            q = np.zeros(16)
            q[12:] = rest                        # every housing at rest, one moved by d
            q[hdof] = rest[i] + d
            q[[0, 1, 10, 11]] = q[12:]           # journals centred in their housings: no wall
            KP.force(q, np.zeros(16), 1.0, 0.0, 0.0, sim._mid, sim._pack, sim._W, sim._par, f)
            loose = hdof >= 14
            want = -kc * (abs(d) - g) * math.copysign(1.0, d) if loose and abs(d) > g else 0.0
            assert f[hdof] == pytest.approx(want, rel=1e-12, abs=1e-15)
            assert not np.delete(f, hdof).any()


def test_looseness_changes_at_run_time_and_is_validated():
    from rod_rotor_sim.params import ConfigError
    sim = Simulation(_params(**{'support.looseness_stiffness': 1e8}), initial_state='static')
    assert sim._par[K.P_LOOSE_ON] == 1.0 and sim._par[K.P_LOOSE_GAP] == 0.0
    assert sim.set_fault_parameter('support.looseness_gap', 4e-5)
    assert sim._par[K.P_LOOSE_GAP] == pytest.approx(4e-5 / C)
    sim.advance(50)
    with pytest.raises(ConfigError, match='looseness_gap'):
        sim.set_looseness(gap_m=-1e-6)
    assert sim._par[K.P_LOOSE_GAP] == pytest.approx(4e-5 / C)     # unchanged after a rejection
    sim.set_looseness(stiffness_n_per_m=0.0)
    assert sim._par[K.P_LOOSE_ON] == 0.0


# --- (d) the shipped scenario, played offline ---------------------------------------------------
def _order_amp(t, x, f_rot, orders):
    """0-peak amplitudes of ``orders`` of f_rot [Hz] in x(t): Hann-windowed DFT at each."""
    w = np.hanning(len(x))
    xw = (x - x.mean()) * w
    return {o: 2.0 * abs(np.sum(xw * np.exp(-2j * np.pi * o * f_rot * (t - t[0])))) / w.sum()
            for o in orders}


def looseness_signature(out):
    """Per phase (second half): bearing B's trend 0.5X/1X/2X [m] and its housing velocity's
    1/3X, 1/2X, 1X, 2X, 3X [m/s] from the recorded 1 kHz topic.
    """
    from rod_rotor_sim.recording.logs import decoded_messages
    mcap = Path(out) / 'looseness.mcap'
    phases = json.loads((Path(out) / 'phases.json').read_text())['phases']
    trend, vel = [], []

    def want(topic, _ty):
        return topic.endswith('bearing_b/trend') or topic.endswith('bearing_b/housing_velocity')
    for ch, _s, _m, m in decoded_messages(mcap, want):
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        if ch.topic.endswith('/trend'):
            trend.append((t, dict(zip(m.name, m.position))))
        else:
            vel.append((t, m.vector.x, m.vector.y))
    vel = np.array(vel)
    rows = []
    for ph in phases:
        lo, hi = 0.5 * (ph['start_sim_s'] + ph['end_sim_s']), ph['end_sim_s']
        tr = [v for t, v in trend if lo <= t <= hi]
        row = {'fault': ph['fault']}
        for k in ('0.5X', '1X', '2X'):
            row[k] = float(np.median([max(v[f'X_{k}'], v[f'Y_{k}']) for v in tr]))
        sel = (vel[:, 0] >= lo) & (vel[:, 0] <= hi)
        f_rot = 1800.0 / 60.0
        amps = [_order_amp(vel[sel, 0], vel[sel, c], f_rot, (1 / 3, 0.5, 1.0, 2.0, 3.0))
                for c in (1, 2)]
        row['v'] = {o: max(a[o] for a in amps) for o in amps[0]}
        rows.append(row)
    return rows


@pytest.fixture(scope='module')
def looseness_rows(tmp_path_factory):
    from rod_rotor_sim.recording.logs import summarize
    from rod_rotor_sim.scenario.engine import run_scenario
    out = tmp_path_factory.mktemp('looseness')
    code = run_scenario(SCENARIOS / 'looseness.yaml', out, backend='offline', plots=False,
                        log=lambda *_: None)
    s = summarize(out / 'looseness.mcap')
    assert s.complete and not s.problems, s.problems
    assert code in (0, 1)
    return looseness_signature(out)


def test_looseness_scenario_shows_subharmonics_and_harmonics(looseness_rows):
    rows = looseness_rows
    assert [r['fault'] for r in rows] == ['none', 'looseness', 'looseness']
    tight, *loose = rows
    # tight: period 1, nearly harmonic-free
    assert tight['0.5X'] < 0.01 * tight['1X']
    assert tight['v'][0.5] < 0.01 * tight['v'][1.0]
    assert tight['v'][2.0] < 0.1 * tight['v'][1.0]
    for r in loose:
        # a 1/2X sub-harmonic at journal B (relative probes) and on its housing velocity
        assert r['0.5X'] > 0.05 * r['1X'], r
        assert r['v'][0.5] > 0.05 * r['v'][1.0], r
        # many harmonics: 2X up tenfold at the probes, and of the order of 1X in velocity
        assert r['2X'] > 10 * tight['2X'], r
        assert r['v'][2.0] > 0.3 * r['v'][1.0], r
        assert r['v'][3.0] > 3 * tight['v'][3.0], r


def test_simulator_core_publishes_the_housing_velocity_topics():
    """The simulator's core and message layer (live node and offline engine share them): with
    pedestals the publish grid carries the housings' velocities and grid_streams encodes
    ``bearing_a|b/housing_velocity`` from them (m/s); on rigid supports neither exists.
    """
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.serialization import deserialize_message

    from rod_rotor_sim.nodes import ros_params as RP
    from rod_rotor_sim.nodes import simulator_messages as SM
    from rod_rotor_sim.nodes.sim_core import GRID_HOUSING, SimulatorCore
    from rod_rotor_sim.params.vocabulary import HOUSING_TOPICS
    base = {k: s.default for k, s in RP.simulator_specs().items()}
    for model in ('rigid', 'pedestal'):
        core = SimulatorCore({**base, **PED, 'support.model': model})
        core.advance(600)
        out = core.advance(600)
        zero = {s: p.zero_voltage for s, p in core.probes.items()}
        streams = dict(SM.grid_streams(out, {}, zero_voltage=zero))
        if model == 'rigid':
            assert out.grid.shape[1] == GRID_HOUSING
            assert not set(HOUSING_TOPICS) & set(streams)
            continue
        assert out.grid.shape[1] == GRID_HOUSING + 4 and set(HOUSING_TOPICS) <= set(streams)
        msgs = [deserialize_message(b, Vector3Stamped)
                for b in streams['bearing_b/housing_velocity']]
        assert len(msgs) == len(out.t_grid) and msgs[0].header.frame_id == 'bearing_b_housing'
        vy = np.array([m.vector.y for m in msgs])
        np.testing.assert_array_equal(vy, out.grid[:, GRID_HOUSING + 3])
        assert 1e-5 < np.abs(vy).max() < 1.0          # m/s: tens of um at 36 rev/s


def test_static_equilibrium_with_a_housing_pushed_into_its_hold_down():
    """The coupling lifts journal A, so housing A rests off the centre of its free play and
    meets the hold-down (the dead band's kink stalled the solver before: "static equilibrium
    not found"): the state returned balances the compiled force against K q (evaluated here),
    housing A is past the free play, and a free play -> 0 gives the tight hold-down's state.
    """
    upd = {'support.stiffness_x': 5e6, 'support.stiffness_y': 5e6,
           'support.looseness_stiffness': 2e8, 'support.looseness_bearing': 'both',
           'misalignment.coupling_stiffness': 2e7, 'speed_rpm': 1400.0}
    sim = Simulation(_params(**upd))
    tight = sim.static_equilibrium()
    sim.set_looseness(gap_m=3e-5)
    q = sim.static_equilibrium()
    f = np.zeros(16)
    from rod_rotor_sim.rotor import faults
    par = faults.static_off(sim._par)           # without the time-varying terms (the
    par[K.P_ECC1] = par[K.P_ECC2] = 0.0          # coupling's anisotropy) and the unbalance
    KP.force(q, np.zeros(16), sim.wbar, 0.0, 0.0, sim._mid, sim._pack, sim._W, par, f)
    assert np.max(np.abs(f - sim._K @ q)) < 1e-8
    rest = par[K.P_PED_REST:K.P_PED_REST + 4]
    assert abs(q[13] - rest[1]) > 3e-5 / C        # housing A (y) beyond its free play
    sim.set_looseness(gap_m=1e-9)
    np.testing.assert_allclose(sim.static_equilibrium(), tight, atol=1e-4)


OWN_B = {'support.bearing_b.pedestal': 'own', 'support.bearing_b.mass': 40.0,
         'support.bearing_b.stiffness_x': 2.0e7, 'support.bearing_b.stiffness_y': 9.0e7,
         'support.bearing_b.damping_x': 1.5e3, 'support.bearing_b.damping_y': 6.0e3}


def test_pedestal_b_with_its_own_values_is_its_own_oscillator_and_sags_on_its_own_spring():
    """support.bearing_b.pedestal = own: pedestal B is k_B on m_B (closed form sqrt(k/m) per
    direction, and its damping in the kernel's slots), pedestal A keeps support.*; the static
    sag of B is (journal B's load + m_B g)/k_By.  With 'same' (the default) B's own values are
    ignored: the model is the one of support.* alone, bit for bit.
    """
    p = _params(**OWN_B)
    sim = Simulation(p, bearing='none')
    w_ref = math.sqrt(9.81 / C)
    lin = sim.linear
    for (hx, hy), pre in zip(HOUSINGS, ('support.', 'support.bearing_b.')):
        for h, d in ((hx, 'x'), (hy, 'y')):
            w = math.sqrt(lin.K[h, h] / lin.M[h, h])
            assert w == pytest.approx(math.sqrt(p[f'{pre}stiffness_{d}'] / p[f'{pre}mass'])
                                      / w_ref, rel=1e-12)
    sc = sim.dm.scales
    want_c = [p[f'{pre}damping_{d}'] * C * sc.omega_ref / sc.force
              for pre in ('support.', 'support.bearing_b.') for d in 'xy']
    np.testing.assert_allclose(sim._par[K.P_PED_C:K.P_PED_C + 4], want_c, rtol=1e-12)
    # the sag through the film, B on its own spring: the lever rule to 1e-3 here (the
    # housings sag unequally, so the rotor tilts, and the 12-DOF shaft stiffness resists a
    # rigid tilt slightly -- eigenvalue 5.7e-3 against 2.4e7 -- which moves 0.04 % of the
    # load; with equal sags the rule holds to 1e-8, test_static_housing_sag_...)
    st = Simulation(p, initial_state='static')
    q, _ = st.state
    loads = static_bearing_loads(st.dm)
    mg_b = p['support.bearing_b.mass'] * 9.81
    assert q[HOUSINGS[1][1]] * C == pytest.approx(
        (loads[1] * sc.force + mg_b) / p['support.bearing_b.stiffness_y'], rel=1e-3)
    assert q[HOUSINGS[0][1]] * C == pytest.approx(
        (loads[0] * sc.force + p['support.mass'] * 9.81) / p['support.stiffness_y'], rel=1e-3)
    # 'same': B's own values change nothing
    same = Simulation(_params(**{**OWN_B, 'support.bearing_b.pedestal': 'same'}), bearing='none')
    plain = Simulation(_params(), bearing='none')
    for a, b in ((same._M, plain._M), (same._K, plain._K), (same._par, plain._par)):
        assert np.array_equal(a, b)
