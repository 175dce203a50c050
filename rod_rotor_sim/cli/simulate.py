r"""``rod-rotor-sim simulate``: offline run of the 12-DOF rotor, written to .npz or .csv.

Example::

    rod-rotor-sim simulate --config config/paper_rotor.yaml --speed 1.18 --revs 200 \
        --steps-per-rev 256 --integrator improved-newmark --bearing short --out run.npz
    rod-rotor-sim simulate --run-up 0:4000:100 --out runup.npz      # from rest, 100 rpm/s
    rod-rotor-sim simulate --run-up 4000:500:100 --out coastdown.npz

``--run-up START:STOP:RATE`` (rpm, rpm, rpm/s; STOP below START is a coast-down) holds START
for :data:`SETTLE_S` (at 0 rpm the journals come to rest on the bearing wall through the rub
model), ramps to STOP at RATE with the speed-change terms (unbalance and disk spin momentum)
included, then runs ``--revs`` more revolutions at STOP (default 0 with ``--run-up``).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from ..params import BEARING_MODELS, INTEGRATORS, ConfigError, load_config, parse_set_options, \
    to_dimensionless
from ..params.vocabulary import DISPLACEMENT_STATIONS

SETTLE_S = 0.5          # --run-up: seconds at START before the ramp


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--config', default='config/paper_rotor.yaml',
                        help='rotor config (ROS 2 params file)')
    speed = parser.add_mutually_exclusive_group()
    speed.add_argument('--speed', type=float, default=None,
                       help='dimensionless speed wbar = omega sqrt(c/g) (default: config '
                       'speed_rpm)')
    speed.add_argument('--speed-rpm', type=float, default=None, help='shaft speed [rpm]')
    parser.add_argument('--revs', type=float, default=None,
                        help='revolutions to simulate (default 100; with --run-up: revolutions '
                        'at STOP after the ramp, default 0)')
    parser.add_argument('--run-up', default=None, metavar='START:STOP:RATE',
                        help='speed ramp from START to STOP rpm at RATE rpm/s (STOP < START: '
                        'coast-down); starts settled at START, at rest on the bearings for 0')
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
    parser.add_argument('--out', default=None, help='output file run.npz or run.csv (an '
                        'existing file is refused unless --force)')
    parser.add_argument('--force', action='store_true', help='replace an existing --out file')
    parser.add_argument('--compress', action='store_true',
                        help='deflate the .npz (smaller, ~10x slower to write; default: stored)')
    parser.add_argument('--float32', action='store_true',
                        help='.npz displacement/speed columns as float32 (t, angle stay float64)')


def run(args: argparse.Namespace) -> int:
    from ..rotor import DOF_NAMES, Simulation, SimulationDiverged
    if args.out is not None:        # before any computation: a bad path must not cost a run
        if Path(args.out).suffix not in ('.npz', '.csv'):
            raise ConfigError(f'--out {args.out}: use a .npz or .csv file name')
        from . import check_output
        check_output(args.out, force=getattr(args, 'force', False))
    ramp = _parse_run_up(args.run_up) if getattr(args, 'run_up', None) else None
    if ramp is not None and (args.speed is not None or args.speed_rpm is not None):
        raise ConfigError('--run-up START:STOP:RATE sets the speed; drop --speed/--speed-rpm')
    revs = args.revs if args.revs is not None else (0.0 if ramp is not None else 100.0)
    overrides = parse_set_options(args.set)
    params = load_config(args.config, overrides)
    from . import warn_unknown_config_names
    warn_unknown_config_names(params, args.config, 'simulate')
    scales = to_dimensionless(params).scales
    if args.speed is not None:
        params = params.with_updates({'speed_rpm': scales.rpm_from_wbar(args.speed)})
    elif args.speed_rpm is not None:
        params = params.with_updates({'speed_rpm': args.speed_rpm})
    elif ramp is not None:
        params = params.with_updates({'speed_rpm': ramp[0], 'speed_ramp_rpm_per_s': ramp[2]})
    if args.out is not None and Path(args.out).suffix not in ('.npz', '.csv'):
        raise ConfigError(f'--out {args.out}: use a .npz or .csv file name')
    if revs < 0 or (revs == 0 and ramp is None):
        raise ConfigError('--revs must be > 0')
    initial = 'static' if args.initial == 'static' else None
    if ramp is not None and args.initial == 'zero':
        # a run-up starts settled at START: the gravity equilibrium (at 0 rpm the journals
        # resting on the bearing wall, held by the rub model)
        initial = 'static'
    sim = Simulation(params, bearing=args.bearing, integrator=args.integrator,
                     steps_per_rev=args.steps_per_rev, initial_state=initial)
    n = int(round(revs * sim.steps_per_rev))
    if ramp is not None:
        # the settle and the ramp are bounded in time, the hold at STOP in revolutions
        n = None
        t_ramp = SETTLE_S
        t_end_ramp = SETTLE_S + abs(ramp[1] - ramp[0]) / ramp[2]
        hold_steps = int(round(revs * sim.steps_per_rev))
    block = 65536
    # history streamed to disk block by block (memory flat); summary accumulated on the fly
    from .run_output import RunSummary, RunWriter
    if ramp is not None:    # for the summary's "last half": the expected number of steps
        est_revs = (SETTLE_S * ramp[0] + (t_end_ramp - SETTLE_S) * 0.5 * (ramp[0] + ramp[1])) / 60
        n_est = int(est_revs * sim.steps_per_rev) + hold_steps
    stations = dict(zip(('A', 'O1', 'O2', 'B'), DISPLACEMENT_STATIONS.values()))
    summary = RunSummary(n if ramp is None else n_est, stations,
                         ((0, 1), (10, 11)))
    writer = (RunWriter(args.out, DOF_NAMES, compress=getattr(args, 'compress', False),
                        float32=getattr(args, 'float32', False)) if args.out else None)
    events = []
    t0 = time.perf_counter()
    done = 0
    status = 0
    warned: set = set()
    ramp_started = False
    try:
        while True:
            if ramp is None:
                if done >= n:
                    break
                k = min(block, n - done)
            else:
                if not ramp_started and sim.time >= t_ramp:
                    sim.set_speed_rpm(ramp[1], ramp[2])
                    ramp_started = True
                if ramp_started and sim.time >= t_end_ramp and \
                        abs(sim.speed_rpm - ramp[1]) < 1e-9 * max(1.0, ramp[1]):
                    if hold_steps <= 0:
                        break
                    k = min(block, hold_steps)
                    hold_steps -= k
                else:
                    # up to the next event (ramp start or end) in steps of the current size
                    t_next = t_ramp if not ramp_started else t_end_ramp
                    k = int(min(block, max(1, math.ceil((t_next - sim.time) / sim.dt))))
            b = sim.advance(k)
            if writer is not None:
                writer.append(b.t, b.angle, b.speed_rpm, b.q, b.q_dimless)
            summary.add(b.q, b.q_dimless)
            events += b.events
            for w in b.warnings:          # model validity: say so once per kind, with the value
                kind = w.split(' ', 2)[:2]
                if tuple(kind) not in warned:
                    warned.add(tuple(kind))
                    print(f'rod-rotor-sim simulate: warning (by t = {b.t[-1]:.4g} s): {w}',
                          file=sys.stderr)
            done += k
    except SimulationDiverged as exc:
        print(f'rod-rotor-sim simulate: {exc}', file=sys.stderr)
        status = 1
    except BaseException:
        if writer is not None:
            writer.discard()
        raise
    cpu = time.perf_counter() - t0
    if writer is not None:
        writer.close(events)
    # summary over the last half of the run (transient excluded)
    pp = {st: (x * 1e6, y * 1e6) for st, (x, y) in summary.peak_to_peak().items()}
    eps = summary.eps_max[None, :]
    starts = sum(1 for e in events if e.kind == 'start')
    print(f'{sim.revolutions:.1f} rev at {sim.speed_rpm:.1f} rpm (wbar {sim.wbar:.4f}), '
          f'{sim.integrator}/{sim.bearing}, {done} steps in {cpu:.2f} s | p-p x/y [um] (last '
          f'half): ' + ' '.join(f'{k} {v[0]:.2f}/{v[1]:.2f}' for k, v in pp.items())
          + f' | max eps A {eps[:, 0].max():.4f} B {eps[:, 1].max():.4f} | contacts {starts}'
          + _step_control_note(sim)
          + (f' | wrote {args.out}' if args.out else ''))
    return status


def _parse_run_up(text: str) -> tuple[float, float, float]:
    """``START:STOP:RATE`` -> (start rpm, stop rpm, rate rpm/s), checked against the speed
    range of the schema.
    """
    from ..params import SCHEMA
    parts = str(text).split(':')
    try:
        start, stop, rate = (float(x) for x in parts)
    except ValueError:
        raise ConfigError(f'--run-up {text!r}: expected START:STOP:RATE in rpm, rpm, rpm/s, '
                          'e.g. 0:4000:100') from None
    for name, v in (('START', start), ('STOP', stop)):
        spec = SCHEMA['speed_rpm']
        if not (math.isfinite(v) and spec.low <= v <= spec.high):
            raise ConfigError(f'--run-up {name} = {v:g} rpm is outside {spec.low:g} .. '
                              f'{spec.high:g} rpm')
    if not (math.isfinite(rate) and 0.0 < rate <= SCHEMA['speed_ramp_rpm_per_s'].high):
        raise ConfigError(f'--run-up RATE = {rate:g} rpm/s must be > 0 and <= '
                          f"{SCHEMA['speed_ramp_rpm_per_s'].high:g}")
    if start == stop:
        raise ConfigError('--run-up START and STOP are equal: nothing to ramp')
    return start, stop, rate


def _step_control_note(sim) -> str:
    sc = sim.step_control
    if not sc['refined_steps']:
        return ''
    return (f" | step control: {sc['refined_steps']} steps sub-stepped (up to "
            f"{sc['peak_substeps']}x, {sc['rejected']} retries"
            + (f", {sc['tangent_fallback_steps']} with the tangent treatment (stiff)"
               if sc['tangent_fallback_steps'] else '')
            + (f", {sc['above_tolerance']} above tolerance" if sc['above_tolerance'] else '')
            + ')')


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
