"""The operating envelope (issue 13): no divergence for any film with a compiled kernel, either
force treatment, both shipped configs, at rest, slow roll, the critical region, 2.5x the whip
threshold and steps/ramps between them; model-validity warnings; the seal option; the paper
film's force continuous where its zone solver finds no Reynolds end.

The default suite runs a sampled profile per case (~1 minute in all); the full grid (every
ordered pair of speeds as a step, longer holds, ramps) runs with ``--run-slow``.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from rod_rotor_sim.bearing import _kernels as BK
from rod_rotor_sim.bearing.models import paper_args
from rod_rotor_sim.params import load_config
from rod_rotor_sim.rotor import Simulation, SimulationDiverged
from rod_rotor_sim.rotor.simulation import DEFLECTION_SPAN_MAX, WALL_FAR

FILMS = ('paper', 'short', 'long', 'fast')           # every film with a compiled kernel
TREATMENTS = ('tangent', 'explicit')
CONFIGS = ('paper_rotor.yaml', 'paper_rotor_k44e6.yaml')
WHIP_RPM = 3235.0                                     # linear whip threshold (wbar = 1.51)
#: rest, slow roll, first critical region, operating point, 2.5x the whip threshold
SPEEDS = (0.0, 150.0, 1800.0, 2000.0, 2141.8, 2.5 * WHIP_RPM)
#: the sampled profile of the default suite: up and down steps through the whole range
QUICK_PROFILE = ((0.0, 0), (1800.0, 0), (2.5 * WHIP_RPM, 0), (150.0, 0), (2000.0, 0),
                 (0.0, 0), (2.5 * WHIP_RPM, 20000.0))


def run_profile(config, film, treatment, profile, hold_revs, hold_min_s=0.05, hold_max_s=0.5):
    """Run ``profile`` = [(rpm, ramp rpm/s), ...] from the static equilibrium at the first
    speed, holding each for ``hold_revs`` revolutions, at least ``hold_min_s`` and at most
    ``hold_max_s`` (rest and slow roll: the step is bounded in time there).  Returns
    (peak journal eps, peak disk deflection / span, step-control counters, validity warnings);
    raises SimulationDiverged.
    """
    p = load_config(config).with_updates({'speed_rpm': profile[0][0],
                                          'integration.force_treatment': treatment})
    sim = Simulation(p, bearing=film, initial_state='static')
    eps_peak = 0.0
    warnings = set()
    for rpm, ramp in profile:
        sim.set_speed_rpm(rpm, ramp_rpm_per_s=ramp)
        hold = min(hold_max_s, hold_revs * 60.0 / rpm) if rpm > 0.0 else hold_max_s
        t_end = sim.time + max(hold_min_s, hold) \
            + (abs(rpm - sim.speed_rpm) / ramp if ramp else 0.0)
        while sim.time < t_end:
            b = sim.advance(min(4096, max(1, math.ceil((t_end - sim.time) / sim.dt))))
            assert np.all(np.isfinite(b.q_dimless))
            warnings.update(b.warnings)
            eps_peak = max(eps_peak, float(np.hypot(b.q_dimless[:, [0, 10]],
                                                    b.q_dimless[:, [1, 11]]).max()))
        assert sim.speed_rpm == pytest.approx(rpm)
    return eps_peak, sim.validity_peak['deflection_span_ratio'], sim.step_control, warnings


def _check(config, film, treatment, profile, hold_revs):
    try:
        eps, defl, sc, warnings = run_profile(config, film, treatment, profile, hold_revs)
    except SimulationDiverged as exc:         # report the case, not only the state
        pytest.fail(f'{config} {film} {treatment}: {exc}')
    # finite is not all: the journal stays near the bearing (soft wall: a few % into it) ...
    # except with the paper film, whose zone gives almost no restoring force to a forward
    # whirl faster than half speed (A < 0): in whip it rubs up to ~1.3 c into the wall, and
    # then the run must say that it left the model
    assert eps < (3.0 if film == 'paper' else 1.5), (film, treatment, eps, sc)
    past = [w for w in warnings if 'past the bearing wall' in w]
    assert bool(past) == (eps > 1.0 + WALL_FAR), (eps, past[:1])
    assert sc['above_tolerance'] == 0, sc
    print(f'{config} {film} {treatment}: eps_max {eps:.3f}, deflection/span {defl:.2e}, {sc}')


@pytest.mark.parametrize('config', CONFIGS)
@pytest.mark.parametrize('treatment', TREATMENTS)
@pytest.mark.parametrize('film', FILMS)
def test_sampled_envelope_has_no_divergence(film, treatment, config):
    hold = 3 if film == 'paper' else 10       # the paper film costs ~10x per step
    _check(config, film, treatment, QUICK_PROFILE, hold)


@pytest.mark.slow
@pytest.mark.parametrize('config', CONFIGS)
@pytest.mark.parametrize('treatment', TREATMENTS)
@pytest.mark.parametrize('film', FILMS)
def test_full_envelope_every_step_between_every_pair_of_speeds(film, treatment, config):
    # every ordered pair (a, b) of SPEEDS once as a step a -> b, then ramps up and down
    pairs = list(itertools.permutations(SPEEDS, 2))
    seq = [pairs[0][0]]
    for a, b in pairs:
        if seq[-1] != a:
            seq.append(a)
        seq.append(b)
    profile = [(s, 0.0) for s in seq] + [(0.0, 0.0), (2.5 * WHIP_RPM, 2000.0),
                                         (0.0, 5000.0), (1900.0, 500.0)]
    _check(config, film, treatment, profile, 20)


def test_rotor_rests_on_the_wall_at_standstill_and_lifts_off():
    # a real rotor rests on its bearings: through the rub model, not the film singularity
    p = load_config('paper_rotor.yaml')
    sim = Simulation(p, initial_state='static')         # default film: fast
    rub = p['rub.clearance_ratio']
    sim.set_speed_rpm(0.0)
    sim.advance(30000)                                  # ~5 s at the time-bounded step
    assert sim.dt > 0 and sim.time > 4.0, 'a rig at rest keeps stepping'
    q, v, _ = sim.state_T
    eps = math.hypot(q[0], q[1])
    # settled on the wall: penetration = journal load / wall stiffness, a small fraction of c
    assert rub < eps < rub + 0.05 and abs(q[0]) < 0.3 * q[1], (eps, q[:2])
    b = sim.advance(2000)
    e = np.hypot(b.q_dimless[:, 0], b.q_dimless[:, 1])
    assert np.ptp(e) < 2e-3, 'at rest, not chattering'
    sim.set_speed_rpm(2141.8)
    b = sim.advance(40 * sim.steps_per_rev)
    last = slice(-sim.steps_per_rev, None)                  # the last revolution
    e = np.hypot(b.q_dimless[last, 0], b.q_dimless[last, 1])
    assert e.max() < 0.6, 'lifted off the wall at the operating speed'


def test_leaving_the_model_is_reported_with_the_value():
    # k44 = 2.0847e6 at 2400 rpm: finite, but the disks whirl at tens of mm on a linear shaft
    p = load_config('paper_rotor_k44e6.yaml').with_updates({'speed_rpm': 2400.0})
    sim = Simulation(p, initial_state='static')
    warnings = []
    for _ in range(40):
        warnings += sim.advance(1024).warnings
    assert sim.validity_peak['deflection_span_ratio'] > DEFLECTION_SPAN_MAX
    assert any('mm from the bearing chord' in w and '% of the span' in w for w in warnings)
    # ... and the paper operating point is inside it
    ok = Simulation(load_config('paper_rotor.yaml'), initial_state='static')
    assert not ok.advance(20 * ok.steps_per_rev).warnings


def test_seal_clearance_at_the_disks_limits_the_whirl():
    base = load_config('paper_rotor_k44e6.yaml').with_updates({'speed_rpm': 2400.0})
    seal = 1.0e-3                                       # m radial, ~5 c
    runs = {}
    for s in (0.0, seal):
        sim = Simulation(base.with_updates({'rub.seal_clearance': s}), initial_state='static')
        r = 0.0
        for _ in range(40):
            b = sim.advance(1024)
            r = max(r, float(np.hypot(b.q[:, 2], b.q[:, 3]).max()))
        runs[s] = r
    assert runs[0.0] > 3 * seal                         # free: several mm
    assert seal < runs[seal] < 1.1 * seal, runs         # seal rub: held at its clearance


@pytest.mark.parametrize('eps', [0.05, 0.3, 0.6, 0.9, 0.97])
def test_paper_force_is_continuous_in_the_source_phase(eps):
    # The paper zone (pa = 0) has no Reynolds end for phi0 > pi/2; the old full-period
    # fallback made |F| jump by ~100 at phi0 = +-pi and diverged the rotor at 1800 rpm.  On a
    # fine grid of phi0 at fixed |(A, B)| the largest step of F must shrink with the grid
    # (continuous), and F must wrap around at +-pi.
    args = [np.asarray(a) for a in paper_args(1.0)[2:]]

    def forces(ph):
        out = []
        for p0 in ph:
            A, B = 3.0 * math.cos(p0), 3.0 * math.sin(p0)
            out.append(BK.paper_rt(eps, B / 6.0, (eps - A / 3.0) / 2.0, 1.0, BK.ZONE_PAPER,
                                   *args))
        return np.array(out)

    coarse = forces(np.linspace(-math.pi, math.pi, 2001))
    fine = forces(np.linspace(-math.pi, math.pi, 8001))
    jump_c = np.abs(np.diff(coarse, axis=0)).max()
    jump_f = np.abs(np.diff(fine, axis=0)).max()
    assert jump_f < 0.4 * jump_c            # ~ 1/4 for a continuous function, 1 for a jump
    assert np.abs(coarse[0] - coarse[-1]).max() < 1e-9 * (1 + np.abs(coarse).max())


def test_step_control_leaves_smooth_runs_untouched_and_refines_where_needed():
    # the default operating point: no sub-steps (bit-identical to the plain loop)
    sim = Simulation(load_config('paper_rotor.yaml'), initial_state='static')
    sim.advance(50 * sim.steps_per_rev)
    assert sim.step_control['refined_steps'] == 0
    # the paper's explicit scheme at rest (the light journal on the stiff squeeze film)
    # diverged before; now it is sub-stepped and says so
    p = load_config('paper_rotor.yaml').with_updates({'integration.force_treatment':
                                                      'explicit', 'speed_rpm': 0.0})
    sim = Simulation(p, bearing='fast')
    sim.advance(5000)
    sc = sim.step_control
    assert sc['refined_steps'] > 0 and sc['peak_substeps'] >= 2 and sc['above_tolerance'] == 0


def test_fixed_step_control_is_the_papers_literal_scheme():
    """``integration.step_control = fixed``: no sub-step ever, so the paper's explicit scheme at
    rest on the long film (which the adaptive control rescues: 16 sub-steps) diverges, with the
    core's clear error; where
    the adaptive control never refines, both give the same numbers to the last bit.
    """
    base = load_config('paper_rotor.yaml')
    runs = {}
    for mode in ('adaptive', 'fixed'):
        sim = Simulation(base.with_updates({'integration.step_control': mode}),
                         initial_state='static')
        sim.advance(20 * sim.steps_per_rev)
        assert sim.step_control['refined_steps'] == 0
        runs[mode] = sim.state_T[0]
    np.testing.assert_array_equal(runs['adaptive'], runs['fixed'])
    p = base.with_updates({'integration.force_treatment': 'explicit', 'speed_rpm': 0.0,
                           'integration.step_control': 'fixed'})
    sim = Simulation(p, bearing='long')
    with pytest.raises(SimulationDiverged, match='diverged'):
        sim.advance(5000)
    sc = sim.step_control
    assert sc['refined_steps'] == 0 and sc['rejected'] == 0 and sc['tangent_fallback_steps'] == 0
    with pytest.raises(Exception, match='step_control'):
        base.with_updates({'integration.step_control': 'off'})
