"""Shaft bow (docs/MODEL.md 13.1) and slow-roll compensation (analysis/displays.py,
``plot --slow-roll LO:HI``).

References: the Jeffcott bow response ``z = r_b w_n^2/(w_n^2 - w^2 + 2 i zeta w w_n)``
(Nicholas, Gunter & Allaire 1976) on a configuration of the 12-DOF rotor that reduces to a
Jeffcott rotor; the slow-roll limit (1X = the bow) on the paper rotor.
"""
from __future__ import annotations

import contextlib
import io
import math

import numpy as np
import pytest

from rod_rotor_sim.analysis import displays as D
from rod_rotor_sim.params import ConfigError, RotorParams
from rod_rotor_sim.params.vocabulary import DOF_NAMES
from rod_rotor_sim.rotor.simulation import Simulation

K11, M_DISK = 1.0116e7, 250.93
W_N = math.sqrt(K11 / M_DISK)            # disk on its shaft spring, pinned journals [rad/s]


def jeffcott_params(zeta: float, **extra) -> RotorParams:
    """The rotor reduced to two identical Jeffcott rotors: k14 = 0 (disk translation and tilt
    decouple), oil 500x as viscous (the film holds the journals ~1e-3 of the disk motion) and
    shaft damping C = beta K with beta = 2 zeta / w_n (the Jeffcott damping ratio zeta).
    """
    v = {'shaft.disk_1.k14': 0.0, 'shaft.disk_2.k14': 0.0, 'bearing.viscosity': 10.0,
         'shaft.damping_beta': 2.0 * zeta / W_N, 'unbalance.disk_1.eccentricity': 0.0,
         'unbalance.disk_2.eccentricity': 0.0}
    v.update(extra)
    return RotorParams().with_updates(v)


def steps_per_rev(sim: Simulation, rpm: float) -> int:
    return int(round(60.0 / rpm / sim.dt))


def whirl_vector(block, station: int, relative: bool = True) -> complex:
    """1X forward vector Z of disk ``station`` (0, 1), ``z = y + i x = Z exp(i phi)``, over the
    block's whole revolutions; relative to the bearing chord or absolute.
    """
    a = (1.3, 1.7)[station] / 3.0
    ix, iy = (2, 3) if station == 0 else (6, 7)
    q = block.q
    x, y = q[:, ix], q[:, iy]
    if relative:
        x = x - (1 - a) * q[:, 0] - a * q[:, 10]
        y = y - (1 - a) * q[:, 1] - a * q[:, 11]
    e = np.exp(-1j * block.angle)
    return complex(np.mean(y * e) + 1j * np.mean(x * e))


@pytest.mark.parametrize('ratio', [0.1, 0.5, 1.0, 1.5])
def test_bow_response_follows_the_jeffcott_bow_formula(ratio):
    zeta, r, ang = 0.05, 20e-6, 30.0
    rpm = ratio * W_N * 30.0 / math.pi
    p = jeffcott_params(zeta, speed_rpm=rpm, **{
        'bow.disk_1.magnitude': r, 'bow.disk_2.magnitude': r,
        'bow.disk_1.angle_deg': ang, 'bow.disk_2.angle_deg': ang})
    sim = Simulation(p, initial_state='static')
    n = steps_per_rev(sim, rpm)
    sim.advance(n * max(10, int(8.0 / (2.0 * math.pi * zeta * ratio))))   # transient e^-8
    b = sim.advance(n * 20)
    w = ratio * W_N
    h = W_N ** 2 / (W_N ** 2 - w * w + 2j * zeta * w * W_N)
    ref = r * np.exp(1j * math.radians(ang)) * h
    for st in (0, 1):
        z = whirl_vector(b, st)
        assert abs(z - ref) < 0.012 * abs(ref), (ratio, z, ref)
    # the bow's signature: amplitude -> bow at low speed, bow/(2 zeta) at the critical,
    # -> 0 above it; phase from the bow's angle, 90 deg behind it at the critical
    if ratio == 1.0:
        assert abs(np.degrees(np.angle(z)) - (ang - 90.0)) < 1.0


def test_slow_roll_1x_equals_the_bow_on_the_paper_rotor_and_set_bow_at_runtime():
    rpm = 75.0
    sim = Simulation(RotorParams().with_updates({'speed_rpm': rpm, 'shaft.damping_beta': 6e-5}),
                     initial_state='static')
    n = steps_per_rev(sim, rpm)
    sim.advance(n * 3)
    before = sim.advance(n * 3)
    assert abs(whirl_vector(before, 0, relative=False)) < 0.5e-6    # unbalance only at 75 rpm
    sim.set_bow(1, 25e-6, 60.0)         # runtime change, as the simulator's parameter service
    sim.set_bow(2, 25e-6, 60.0)
    sim.advance(n * 30)
    b = sim.advance(n * 6)
    bow = 25e-6 * np.exp(1j * math.radians(60.0))
    for st in (0, 1):
        z = whirl_vector(b, st, relative=False)      # what a probe at the disk sees
        assert abs(z - bow) < 0.005 * abs(bow), z
    assert sim.params['bow.disk_1.magnitude'] == 25e-6
    with pytest.raises(ConfigError):
        sim.set_bow(1, magnitude_m=2e-3)               # SCHEMA range 0 ... 1 mm
    with pytest.raises(ConfigError):
        sim.set_bow(3, 1e-6)


def _bowed_run():
    """A bowed, unbalanced paper rotor: 6 revolutions at 75 rpm, a ramp to 1500 rpm and 20
    revolutions there, as (t, angle, rpm, q [m]) arrays.
    """
    p = RotorParams().with_updates({'speed_rpm': 75.0, 'shaft.damping_beta': 6e-5,
                                    'bow.disk_1.magnitude': 25e-6, 'bow.disk_2.magnitude': 25e-6,
                                    'bow.disk_1.angle_deg': 120.0,
                                    'bow.disk_2.angle_deg': 120.0})
    sim = Simulation(p, initial_state='static')
    n = steps_per_rev(sim, 75.0)
    sim.advance(n * 25)
    parts = []

    def keep(b):
        parts.append((b.t.copy(), b.angle.copy(), b.speed_rpm.copy(), b.q.copy()))

    keep(sim.advance(n * 6))
    sim.set_speed_rpm(1500.0, 1000.0)
    keep(sim.advance(int(1.6 / sim.dt)))
    keep(sim.advance(120 * 20))
    return tuple(np.concatenate([p[i] for p in parts]) for i in range(4))


@pytest.fixture(scope='module')
def bowed_run():
    return _bowed_run()


def test_slow_roll_compensation_removes_the_bow_vector(bowed_run):
    t, angle, rpm, q = bowed_run
    st = {'disk_1': (q[:, 2], q[:, 3]), 'bearing_a': (q[:, 0], q[:, 1])}
    rec = D.ShaftRecord(t, st, D.keyphasor_from_angle(t, angle), angle=angle, speed_rpm=rpm)
    comp, vec = D.slow_roll_compensate(rec, 60.0, 90.0)
    bow = 25e-6 * np.exp(1j * math.radians(120.0))
    vx, vy = vec['disk_1']
    # z = y + i x = bow e^{i phi}: the y vector (A e^{-i lag}) is bow's, x lags 90 deg more
    assert abs(vy - bow) < 0.01 * abs(bow) and abs(vx + 1j * bow) < 0.01 * abs(bow)
    for s in (0, 1):
        raw = D.revolution_vectors(t, rec.stations['disk_1'][s], rec.keyphasor)
        cmp_ = D.revolution_vectors(t, comp.stations['disk_1'][s], comp.keyphasor)
        slow = raw.t1 <= t[rpm > 75.01][0]       # windows before the ramp starts
        fast = raw.rpm > 1490.0
        assert slow.sum() >= 3 and fast.sum() >= 10
        # at slow roll what is left is the revolution-to-revolution scatter about the mean
        # (a transient still decaying: ~2 %); at speed, exactly raw - slow-roll vector
        assert np.all(np.abs(cmp_.x1[slow]) < 0.05 * abs(bow))
        assert np.allclose(cmp_.x1[fast], raw.x1[fast] - vec['disk_1'][s],
                           atol=1e-3 * abs(bow))
        assert np.allclose(cmp_.mean, raw.mean, atol=1e-3 * abs(bow))   # gap unchanged
    with pytest.raises(ValueError, match='no complete revolution'):
        D.slow_roll_compensate(rec, 3000.0, 4000.0)


def test_plot_cli_slow_roll(tmp_path, bowed_run):
    from rod_rotor_sim.cli import main
    from rod_rotor_sim.recording.series import read_csv_table
    t, angle, rpm, q = bowed_run
    d = {'t': t, 'angle': angle, 'speed_rpm': rpm}
    for i, n in enumerate(DOF_NAMES):
        d[n] = q[:, i]
        d[n + '_dimless'] = q[:, i] / (195e-6 if not n.startswith('th') else 1.0)
    np.savez(tmp_path / 'run.npz', events=np.zeros(0), **d)

    def plot(*args):
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = main(['plot', str(tmp_path / 'run.npz'), '--station', 'disk_1', '--csv',
                             *map(str, args)])
            except SystemExit as exc:
                code = exc.code
        return code, err.getvalue()

    for kind in ('bode', 'polar', 'trend'):
        code, err = plot('--kind', kind, '--out', tmp_path / 'c', '--slow-roll', '60:90')
        assert code == 0, err
    code, err = plot('--kind', 'bode', '--out', tmp_path / 'r')
    assert code == 0, err
    raw = read_csv_table(tmp_path / 'r' / 'bode_disk_1.csv')
    cmp_ = read_csv_table(tmp_path / 'c' / 'bode_disk_1.csv')
    slow = raw['rpm'] < 76.0                 # the 10 rpm bin of the constant slow roll
    assert slow.any() and np.all(raw['X_1X_um_pp'][slow] > 45.0)   # 2 x 25 um bow, pk-pk
    assert np.all(cmp_['X_1X_um_pp'][slow] < 0.5)
    tr = read_csv_table(tmp_path / 'c' / 'trend_disk_1.csv')
    assert np.all(tr['X_1X_um_pp'][tr['rpm'] < 75.005] < 2.5)      # per revolution: scatter
    for bad in ('3000:4000', 'abc', '90:60'):
        code, err = plot('--kind', 'bode', '--out', tmp_path / 'x', '--slow-roll', bad)
        assert code == 2 and err.count('\n') == 1 and '--slow-roll' in err, (bad, err)
