"""The rotor faults off (docs/MODEL.md section 13): a run with every fault parameter at a value
that means "off" (zero bow with an angle, misalignment offsets without a coupling, a breathing
model with no stiffness loss) is bit-identical to a run without them, on both shaft models,
through a speed ramp, and switching a fault on and off again at run time restores the path.
"""
from __future__ import annotations

import numpy as np
import pytest

from rod_rotor_sim.params.files import load_config
from rod_rotor_sim.rotor.simulation import Simulation

OFF = {'bow.disk_1.magnitude': 0.0, 'bow.disk_1.angle_deg': 45.0, 'bow.disk_2.angle_deg': -30.0,
       'misalignment.coupling_stiffness': 0.0, 'misalignment.offset_y': 1e-4,
       'misalignment.angle_x': 1e-3, 'misalignment.stiffness_ratio': 0.5,
       'breathing.model': 'switching', 'breathing.stiffness_loss': 0.0,
       'breathing.angle_deg': 90.0}


def _run(params, toggle=False):
    sim = Simulation(params, initial_state='static')
    out = [sim.advance(600).q_dimless.copy()]
    # every runtime change re-derives the acceleration from the equation (C_DIRTY): do one in
    # both runs, so the toggled run is compared with a run that changed nothing
    sim.set_unbalance(1, sim.params['unbalance.disk_1.eccentricity'])
    if toggle:      # switched on and off again before the next step
        sim.set_bow(1, 1e-5)
        sim.set_breathing('open', 0.1)
        sim.set_misalignment(coupling_stiffness=1e6)
        sim.set_bow(1, 0.0)
        sim.set_breathing(stiffness_loss=0.0)
        sim.set_misalignment(coupling_stiffness=0.0)
    sim.set_speed_rpm(3000.0, 5000.0)
    out.append(sim.advance(900).q_dimless.copy())
    return np.concatenate(out), sim._par.copy()


@pytest.mark.parametrize('config', ['paper_rotor.yaml', 'rig.yaml'])
def test_faults_off_are_bit_identical(config):
    base = load_config(config).with_updates({'unbalance.disk_2.phase_deg': 90.0})
    q0, par0 = _run(base)
    q1, par1 = _run(base.with_updates(OFF))
    assert np.array_equal(q0, q1)
    q2, par2 = _run(base, toggle=True)
    assert np.array_equal(q0, q2)
    # the flags are what the kernel branches on: all zero
    from rod_rotor_sim.rotor import _kernels as K
    for p in (par0, par1, par2):
        assert p[K.P_BOW_ON] == p[K.P_MIS_ON] == p[K.P_CR_MODEL] == 0.0
