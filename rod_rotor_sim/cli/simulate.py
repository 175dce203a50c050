"""``rod-rotor-sim simulate``: offline run of the 12-DOF rotor, written to .npz or .csv.

Example::

    rod-rotor-sim simulate --config config/paper_rotor.yaml --speed 1.18 --revs 200 \\
        --steps-per-rev 256 --integrator improved-newmark --bearing short --out run.npz
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from ..params.vocabulary import DISPLACEMENT_STATIONS
from ..params import BEARING_MODELS, INTEGRATORS, ConfigError, load_config, parse_set_options, \
    to_dimensionless


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--config', default='config/paper_rotor.yaml',
                        help='rotor config (ROS 2 params file)')
    speed = parser.add_mutually_exclusive_group()
    speed.add_argument('--speed', type=float, default=None,
                       help='dimensionless speed wbar = omega sqrt(c/g) (default: config speed_rpm)')
    speed.add_argument('--speed-rpm', type=float, default=None, help='shaft speed [rpm]')
    parser.add_argument('--revs', type=float, default=100.0, help='revolutions to simulate')
    parser.add_argument('--steps-per-rev', type=int, default=None,
                        help='time steps per revolution (default: integration.steps_per_rev)')
    parser.add_argument('--integrator', choices=INTEGRATORS, default=None,
                        help='default: integration.integrator')
    parser.add_argument('--bearing', choices=tuple(BEARING_MODELS) + ('none',), default=None,
                        help='oil-film model (default: bearing.model)')
    parser.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                        help='override a parameter (repeatable), e.g. --set shaft.k44=2.0847e6')
    parser.add_argument('--initial', choices=('zero', 'static'), default='zero',
                        help='initial state: journals centred at rest, or gravity equilibrium')
    parser.add_argument('--out', default=None, help='output file run.npz or run.csv')


def _write(path: Path, data: dict, events: list) -> None:
    if path.suffix == '.npz':
        ev = np.array([(e.time, e.station, e.kind, e.eps, e.penetration_m, e.normal_force_n)
                       for e in events],
                      dtype=[('time', 'f8'), ('station', 'U1'), ('kind', 'U5'), ('eps', 'f8'),
                             ('penetration_m', 'f8'), ('normal_force_n', 'f8')])
        np.savez_compressed(path, events=ev, **data)
    elif path.suffix == '.csv':
        cols = list(data)
        table = np.column_stack([data[c] for c in cols])
        with open(path, 'w') as fh:
            for e in events:      # contact events as comment lines: the table stays numeric
                fh.write(f'# event time={e.time:.9g} station={e.station} kind={e.kind} '
                         f'eps={e.eps:.6g} penetration_m={e.penetration_m:.6g} '
                         f'normal_force_n={e.normal_force_n:.6g}\n')
            np.savetxt(fh, table, delimiter=',', header=','.join(cols), comments='',
                       fmt='%.10g')
    else:
        raise ConfigError(f'--out {path}: use a .npz or .csv file name')


def run(args: argparse.Namespace) -> int:
    from ..rotor import DOF_NAMES, Simulation, SimulationDiverged
    overrides = parse_set_options(args.set)
    params = load_config(args.config, overrides)
    scales = to_dimensionless(params).scales
    if args.speed is not None:
        params = params.with_updates({'speed_rpm': scales.rpm_from_wbar(args.speed)})
    elif args.speed_rpm is not None:
        params = params.with_updates({'speed_rpm': args.speed_rpm})
    if args.out is not None and Path(args.out).suffix not in ('.npz', '.csv'):
        raise ConfigError(f'--out {args.out}: use a .npz or .csv file name')
    if args.revs <= 0:
        raise ConfigError('--revs must be > 0')
    sim = Simulation(params, bearing=args.bearing, integrator=args.integrator,
                     steps_per_rev=args.steps_per_rev,
                     initial_state='static' if args.initial == 'static' else None)
    n = int(round(args.revs * sim.steps_per_rev))
    block = 65536
    t = np.empty(n)
    ang = np.empty(n)
    rpm = np.empty(n)
    q = np.empty((n, 12))
    qd = np.empty((n, 12))
    events = []
    t0 = time.perf_counter()
    done = 0
    status = 0
    try:
        while done < n:
            k = min(block, n - done)
            b = sim.advance(k)
            sl = slice(done, done + k)
            t[sl], ang[sl], rpm[sl], q[sl], qd[sl] = b.t, b.angle, b.speed_rpm, b.q, b.q_dimless
            events += b.events
            done += k
    except SimulationDiverged as exc:
        print(f'rod-rotor-sim simulate: {exc}', file=sys.stderr)
        status = 1
    cpu = time.perf_counter() - t0
    t, ang, rpm, q, qd = t[:done], ang[:done], rpm[:done], q[:done], qd[:done]
    if args.out:
        data = {'t': t, 'angle': ang, 'speed_rpm': rpm}
        for i, name in enumerate(DOF_NAMES):
            data[name] = q[:, i]
        for i, name in enumerate(DOF_NAMES):
            data[name + '_dimless'] = qd[:, i]
        _write(Path(args.out), data, events)
    # summary over the last half of the run (transient excluded)
    tail = slice(done // 2, done)
    pp = {}
    for st, (ix, iy) in zip(('A', 'O1', 'O2', 'B'), DISPLACEMENT_STATIONS.values()):
        if done:
            pp[st] = (np.ptp(q[tail, ix]) * 1e6, np.ptp(q[tail, iy]) * 1e6)
    eps = np.hypot(qd[:, [0, 10]], qd[:, [1, 11]]) if done else np.zeros((1, 2))
    starts = sum(1 for e in events if e.kind == 'start')
    print(f'{sim.revolutions:.1f} rev at {sim.speed_rpm:.1f} rpm (wbar {sim.wbar:.4f}), '
          f'{sim.integrator}/{sim.bearing}, {done} steps in {cpu:.2f} s | p-p x/y [um] (last '
          f'half): ' + ' '.join(f'{k} {v[0]:.2f}/{v[1]:.2f}' for k, v in pp.items())
          + f' | max eps A {eps[:, 0].max():.4f} B {eps[:, 1].max():.4f} | contacts {starts}'
          + (f' | wrote {args.out}' if args.out else ''))
    return status


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='rod-rotor-sim simulate', description=__doc__)
    add_arguments(parser)
    try:
        return run(parser.parse_args(argv))
    except ConfigError as exc:
        print(f'rod-rotor-sim simulate: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())

