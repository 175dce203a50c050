"""``rod-rotor-sim bearing``: dimensionless oil-film force of one bearing state.

The journal sits at attitude th = 0 (straight below the centre, on the load line of a vertical
load), so ``X = 0, Y = eps, X' = eps th', Y' = eps'``.  Prints (Fx, Fy) (paper signs: positive
in -x / -y, units mu omega R^3 B / c^2), |F|, for static states the Sommerfeld number
S = (R/c)^2 mu N / P = 1/(pi |F|), the attitude angle between load line and line of centres
[deg], and the time per evaluation.
"""
from __future__ import annotations

import json
import math
import sys
import time

from rod_rotor_sim.params.vocabulary import BEARING_MODELS as MODELS


def add_arguments(parser):
    parser.add_argument('--model', choices=MODELS, required=True)
    parser.add_argument('--ld', type=float, required=True, help='L/D = B/(2R)')
    parser.add_argument('--eps', type=float, help='eccentricity ratio e/c, 0 <= eps < 1')
    parser.add_argument('--eps-dot', type=float, default=0.0, help="eps' = d eps / d(omega t)")
    parser.add_argument('--theta-dot', type=float, default=0.0,
                        help="th' = d th / d(omega t) (0.5 = half-frequency whirl)")
    parser.add_argument('--film', choices=('inlet', 'periodic'), default='periodic',
                        help='film condition of fdm/fdm-gumbel/fast (default periodic)')
    parser.add_argument('--zone', choices=('paper', 'dynamic', 'gumbel'), default=None,
                        help="pressure zone of 'paper' (default paper) / 'long' (default gumbel)")
    parser.add_argument('--n-terms', type=int, default=30, help="eigenfunctions of 'paper'")
    parser.add_argument('--sweep', action='store_true',
                        help='tabulate eps = 0.1 0.2 0.4 0.6 0.8 0.9 0.97 (Raimondi-Boyd points)')
    parser.add_argument('--json', action='store_true', help='machine-readable output')


def _options(args):
    opts = {}
    if args.model == 'paper':
        opts.update(zone=args.zone or 'paper', n_terms=args.n_terms)
    elif args.model == 'long':
        opts.update(zone=args.zone or 'gumbel')
    elif args.model in ('fdm', 'fdm-gumbel', 'fast'):
        opts.update(film=args.film)
    return opts


def evaluate(model, ld, eps, eps_dot=0.0, theta_dot=0.0, **opts):
    """One state -> dict of results (raises ValueError on bad input)."""
    from rod_rotor_sim.bearing import film_force, make_kernel
    for name, v in (('ld', ld), ('eps', eps), ('eps-dot', eps_dot), ('theta-dot', theta_dot)):
        if not math.isfinite(v):
            raise ValueError(f'--{name} must be finite, got {v}')
    if ld <= 0:
        raise ValueError(f'--ld must be > 0, got {ld}')
    if not 0.0 <= eps < 1.0:
        raise ValueError(f'--eps must satisfy 0 <= eps < 1, got {eps}')
    state = (0.0, eps, eps * theta_dot, eps_dot)
    fx, fy = film_force(model, *state, ld, **opts)
    if model in ('fdm', 'fdm-gumbel'):
        n, t0 = 0, time.perf_counter()
        while n < 3 or time.perf_counter() - t0 < 0.2:
            film_force(model, *state, ld, **opts)
            n += 1
    else:
        func, kargs = make_kernel(model, ld, **opts)
        func(*state, kargs)
        n, t0 = 0, time.perf_counter()
        while n < 1000 or time.perf_counter() - t0 < 0.1:
            func(*state, kargs)
            n += 1
    us = (time.perf_counter() - t0) / n * 1e6
    f = math.hypot(fx, fy)
    static = eps_dot == 0.0 and theta_dot == 0.0
    # journal at th = 0: Fr = Fy, Ft = -Fx; load line is along (Fx, Fy)
    att = math.degrees(math.atan2(-fx, fy)) if f > 0 else float('nan')
    return dict(model=model, ld=ld, eps=eps, eps_dot=eps_dot, theta_dot=theta_dot,
                options=opts, Fx=fx, Fy=fy, F=f,
                sommerfeld=(1.0 / (math.pi * f) if f > 0 else math.inf) if static else None,
                attitude_deg=att, us_per_eval=us,
                timing_note='python call per evaluation' if model.startswith('fdm')
                else 'kernel called from Python (includes call overhead)')


def run(args) -> int:
    opts = _options(args)
    if args.eps is None and not args.sweep:
        print('rod-rotor-sim bearing: error: give --eps or --sweep', file=sys.stderr)
        return 2
    eps_list = [0.1, 0.2, 0.4, 0.6, 0.8, 0.9, 0.97] if args.sweep else [args.eps]
    try:
        rows = [evaluate(args.model, args.ld, e, args.eps_dot, args.theta_dot, **opts)
                for e in eps_list]
    except (ValueError, FileNotFoundError) as exc:
        print(f'rod-rotor-sim bearing: error: {exc}', file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(rows if args.sweep else rows[0], indent=1))
        return 0
    print(f'model {args.model}  L/D {args.ld:g}  eps\' {args.eps_dot:g}  th\' {args.theta_dot:g}'
          f'  {opts}')
    print(f"{'eps':>6} {'Fx':>12} {'Fy':>12} {'|F|':>12} {'S':>10} {'att[deg]':>9} {'us/eval':>9}")
    for r in rows:
        s = f"{r['sommerfeld']:10.5g}" if r['sommerfeld'] is not None else f"{'-':>10}"
        print(f"{r['eps']:6.3f} {r['Fx']:12.6g} {r['Fy']:12.6g} {r['F']:12.6g} {s} "
              f"{r['attitude_deg']:9.3f} {r['us_per_eval']:9.3g}")
    return 0
