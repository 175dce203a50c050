"""Run-up and coast-down from the command line (``simulate --run-up START:STOP:RATE``): the rotor
starts at rest on its bearings, lifts off, and the Bode of the run shows the first critical where
the linear model (an independent eigenvalue solution) puts it.
"""
import math
import subprocess

import numpy as np
import pytest
from scipy.linalg import eigh

from conftest import console_script
from rod_rotor_sim.analysis import displays
from rod_rotor_sim.params import load_config, to_dimensionless
from rod_rotor_sim.params.vocabulary import XA, XB, YA, YB
from rod_rotor_sim.recording.series import load_record
from rod_rotor_sim.rotor.model import build_linear


def _run(tmp_path, spec, *extra):
    out = tmp_path / f'run_{spec.replace(":", "_")}.npz'
    res = subprocess.run([console_script('rod-rotor-sim'), 'simulate', '--run-up', spec,
                          '--out', str(out), *extra], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    return np.load(out), out


def _pinned_first_critical_rpm():
    """First bending critical with the journals pinned (stiff film): the undamped eigenvalue
    of (K, M) without the journal DOFs, independent of the time integration.
    """
    p = load_config('paper_rotor.yaml')
    dm = to_dimensionless(p)
    lin = build_linear(dm)
    keep = [i for i in range(12) if i not in (XA, YA, XB, YB)]
    w2 = eigh(lin.K[np.ix_(keep, keep)], lin.M[np.ix_(keep, keep)], eigvals_only=True)
    wbar = math.sqrt(min(w for w in w2 if w > 1e-9))
    return dm.scales.rpm_from_wbar(wbar)


def test_run_up_from_rest_lifts_off_and_shows_the_first_critical(tmp_path):
    d, path = _run(tmp_path, '0:2600:200')
    t, rpm = d['t'], d['speed_rpm']
    c = load_config('paper_rotor.yaml')['bearing.clearance']
    eps = np.hypot(d['xA'], d['yA']) / c
    settle = t < 0.45
    # at rest the journal sits on the bearing wall (rub model), below the centre (y down)
    assert rpm[settle].max() == 0.0
    assert eps[settle][-100:].min() > 0.95 and d['yA'][settle][-1] > 0
    # then a linear ramp at 200 rpm/s from 0.5 s ...
    ramp = (t > 0.6) & (rpm < 2590)
    slope = np.polyfit(t[ramp], rpm[ramp], 1)[0]
    assert slope == pytest.approx(200.0, rel=1e-3)
    # ... and the film lifts the journal off the wall
    assert eps[rpm > 2500].max() < 0.7
    # Bode: the 1X peak of disk 1 at the first critical of the linear model (pinned journals:
    # the film is much stiffer than the shaft here), and the phase lag turns through it
    rec = load_record(path)
    x, y = rec.stations['disk_1']
    s = displays.probe_signal(x, y, 45.0)
    rv = displays.revolution_vectors(rec.t, s, rec.keyphasor, window_revs=2)
    bins = displays.bin_by_speed(rv, 25.0)
    amp = np.abs(bins.vec)
    k = int(np.argmax(amp))
    ref = _pinned_first_critical_rpm()
    assert bins.rpm[k] == pytest.approx(ref, rel=0.06), (bins.rpm[k], ref)
    lag = np.unwrap(np.angle(bins.vec[bins.rpm > 500]))
    assert abs(lag[-1] - lag[0]) > math.radians(90)


def test_coast_down_runs_and_ends_at_the_stop_speed(tmp_path):
    d, _ = _run(tmp_path, '2600:800:400', '--revs', '5')
    rpm = d['speed_rpm']
    assert rpm[0] == pytest.approx(2600.0) and rpm[-1] == pytest.approx(800.0)
    assert np.all(np.diff(rpm) <= 1e-9)                 # monotonic down


@pytest.mark.parametrize('spec, message', [
    ('0:4000', 'START:STOP:RATE'),
    ('0:4000:0', 'RATE'),
    ('0:40000:100', 'outside'),
    ('1000:1000:10', 'equal'),
])
def test_bad_run_up_is_one_line_exit_2(tmp_path, spec, message):
    res = subprocess.run([console_script('rod-rotor-sim'), 'simulate', '--run-up', spec],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and message in res.stderr and 'Traceback' not in res.stderr
