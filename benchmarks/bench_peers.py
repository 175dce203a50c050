"""Peers side by side in one run: revolutions per CPU-second at <= 1 % orbit error.

Run: ``python -m benchmarks.bench_peers [--wbar 0.95] [--ross-python PATH] [--quick]``
(never in the tests).  ROSS is optional: it is looked for in this interpreter, then in
``--ross-python`` / ``$ROSS_PYTHON`` (a venv made from ``requirements-bench.txt``); without it
its row says so.

Accuracy: journal A's orbit over revolutions 20-30 of a run from the static equilibrium with the
unbalance switched on (8 samples per revolution), max deviation / peak-to-peak against SciPy
DOP853 at rtol 1e-10 with the compiled right-hand side (the same metric as ``bench_rotor``).
For each method the cheapest setting (steps/rev or rtol) with error <= 1 % is found, then its
stepping cost is measured as CPU time (``time.process_time``) over a longer run, in this process,
kernels loaded beforehand.  Every rate is also printed as a ratio to SciPy RK45 measured in the
same run, and the Newmark rows against the estimated limit (~1.5 us per step: two table
look-ups and a 12x12 solve).

ROSS (``ross-rotordynamics``): a finite-element model of the same rotor (Timoshenko beam
elements at ~0.1 m, nearly massless shaft whose simply supported stiffness under a disk is k11,
the same lumped journal masses and disks with their inertias, both bearings *linearised* at the
static equilibrium at the same speed: 8 stiffness/damping coefficients each from the same fast
film) under the same unbalance forces, integrated by ROSS's own Newmark
(``Rotor.run_time_response(method='newmark')``).  Not the same work: a linear model (no film
nonlinearity, no joint cubic, no gravity offset, no wall contact), ~6 DOF per node instead of
12 DOF in total; its error is measured against its own fine-step solution.  It does show what a
general FE rotor code costs per revolution for the time response of this rotor.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from rod_rotor_sim.params import load_config, to_dimensionless
from rod_rotor_sim.rotor import Simulation
from rod_rotor_sim.rotor import _kernels as RK
from rod_rotor_sim.rotor import _kernels_ped as RKP

CFG = 'config/paper_rotor.yaml'
REVS = 30
TAIL = 10
OUT_PER_REV = 8
LIMIT_US_PER_STEP = 1.5
SPRS = (16, 24, 32, 40, 48, 64, 96, 128, 192, 256, 384, 512, 1024)
RTOLS = (1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 1e-6)


def _params(wbar, **upd):
    p = load_config(CFG, upd)
    rpm = to_dimensionless(p).scales.rpm_from_wbar(wbar)
    return p.with_updates({'speed_rpm': rpm})


def _orbit(p, bearing, integrator, spr, revs, **kw):
    sim = Simulation(p, bearing=bearing, integrator=integrator, steps_per_rev=spr,
                     initial_state='static', **kw)
    t0 = time.process_time()
    b = sim.advance(spr * revs)
    cpu = time.process_time() - t0
    stride = spr // OUT_PER_REV
    return b.q_dimless[stride - 1::stride, :2].copy(), cpu, sim


def _err(q, ref):
    tail = slice(-TAIL * OUT_PER_REV, None)
    return max(np.max(np.abs(q[tail, k] - ref[tail, k])) / np.ptp(ref[tail, k]) for k in (0, 1))


def _rate(p, bearing, integrator, spr, revs, **kw):
    """Revolutions per CPU-second of the stepping (kernels loaded by a first short run)."""
    sim = Simulation(p, bearing=bearing, integrator=integrator, steps_per_rev=spr,
                     initial_state='static', **kw)
    sim.advance(spr)
    t0 = time.process_time()
    done = 0
    while done < spr * revs:                 # blocks: memory flat, as simulate does
        k = min(65536, spr * revs - done)
        sim.advance(k)
        done += k
    return revs / (time.process_time() - t0)


def newmark_row(p, bearing, ref, name, integrator, treatment, ncorr, spr_fixed=None):
    pv = p.with_updates({'integration.force_treatment': treatment,
                         'integration.corrections': ncorr})
    trail = []
    found = None
    for spr in ((spr_fixed,) if spr_fixed else SPRS):
        try:
            q, _, _ = _orbit(pv, bearing, integrator, spr, REVS)
            e = _err(q, ref)
        except Exception:                    # diverged at this step: unstable
            e = math.inf
        trail.append(f'{spr}:{e:.2g}')
        if e <= 0.01 or spr_fixed:
            found = (spr, e)
            break
    if not found:
        return dict(name=name, note='1 % not reached ' + ' '.join(trail))
    spr, e = found
    revs = max(50, min(2000, 400000 // spr))
    rate = _rate(pv, bearing, integrator, spr, revs)
    return dict(name=name, setting=f'{spr} steps/rev', err=e, revs_per_s=rate,
                us_per_step=1e6 / (rate * spr), spr=spr, trail=' '.join(trail))


def rk_row(p, bearing, ref, method):
    trail = []
    for rtol in RTOLS:
        q, cpu, sim = _orbit(p, bearing, 'rk', OUT_PER_REV, REVS, rk_method=method, rtol=rtol,
                             atol=rtol * 1e-3)
        e = _err(q, ref)
        trail.append(f'{rtol:g}:{e:.2g}')
        if e <= 0.01:
            nfev = sim.rk_nfev / REVS
            return dict(name=f'SciPy {method}, compiled RHS', setting=f'rtol {rtol:g}',
                        err=e, revs_per_s=REVS / cpu, trail=' '.join(trail),
                        extra=f'{nfev:.0f} RHS evals/rev')
    return dict(name=f'SciPy {method}', note='1 % not reached ' + ' '.join(trail))


def resolve_python(path) -> str:
    """``path`` (an interpreter, as given) made absolute against the folder the benchmark was
    started in: the ROSS run happens in another folder, where a relative path such as the
    README's ``.venv-bench/bin/python`` would not exist.  Not resolved further (a venv's
    ``python`` is a symlink whose target lacks the venv).  SystemExit if it does not exist.
    """
    p = Path(path).expanduser()
    if not p.exists():
        raise SystemExit(f'bench_peers: error: --ross-python {path}: no such file')
    return os.path.abspath(p)


def _find_ross_python(arg):
    try:
        import ross  # noqa: F401
        return sys.executable
    except Exception:
        pass
    if arg:
        return resolve_python(arg)
    cand = os.environ.get('ROSS_PYTHON')
    return os.path.abspath(cand) if cand and Path(cand).exists() else None


def _linearised_bearings(p, bearing):
    """8 coefficients per bearing [N/m, N s/m] at the static equilibrium (central differences
    of the compiled journal force; the film's own Jacobian would do the same).
    """
    sim = Simulation(p, bearing=bearing, initial_state='static')
    dm = to_dimensionless(p)
    sc = dm.scales
    q0, _ = sim.state
    w = sim.wbar
    f0 = np.zeros(12)
    out = []
    for o in (0, 10):
        J = np.zeros((2, 4))
        for j in range(4):
            h = 1e-6
            fs = []
            for sgn in (1, -1):
                q = q0.copy()
                v = np.zeros(12)
                (q if j < 2 else v)[o + j % 2] += sgn * h
                RKP.force(q, v, w, 0.0, 0.0, sim._mid, sim._pack, sim._W, sim._par, f0)
                fs.append(f0[o:o + 2].copy())
            J[:, j] = (fs[0] - fs[1]) / (2 * h)
        k = -J[:, :2] * sc.force / sc.clearance
        c = -J[:, 2:] * sc.force / (sc.clearance * sc.omega_ref)
        out.append(dict(kxx=k[0, 0], kxy=k[0, 1], kyx=k[1, 0], kyy=k[1, 1],
                        cxx=c[0, 0], cxy=c[0, 1], cyx=c[1, 0], cyy=c[1, 1]))
    return out, sc


def ross_row(p, bearing, py, quick):
    if py is None:
        return dict(name='ROSS Newmark (FE, linearised bearings)',
                    note='not run: ross-rotordynamics not importable (pip install -r '
                         'requirements-bench.txt, or --ross-python PATH)')
    brg, sc = _linearised_bearings(p, bearing)
    omega = sc.omega_ref * to_dimensionless(p).wbar
    prob = dict(span=p['shaft.length'],
                disk_pos=[p['shaft.disk_1.position'], p['shaft.disk_2.position']],
                k11=p['shaft.k11'], m_disk=[p['disk_1.mass'], p['disk_2.mass']],
                j_diam=[p['disk_1.diametral_inertia'], p['disk_2.diametral_inertia']],
                j_polar=[p['disk_1.polar_inertia'], p['disk_2.polar_inertia']],
                m_journal=[p['journal_a.mass'], p['journal_b.mass']], brg=brg,
                me=[p['disk_1.mass'] * p['unbalance.disk_1.eccentricity'],
                    p['disk_2.mass'] * p['unbalance.disk_2.eccentricity']],
                phase=[math.radians(p['unbalance.disk_1.phase_deg']),
                       math.radians(p['unbalance.disk_2.phase_deg'])],
                omega=omega, revs=REVS,
                sprs=[256] + ([16, 32, 64, 128] if quick else [16, 24, 32, 48, 64, 96, 128]))
    here = Path(__file__).with_name('_ross_peer.py')
    r = subprocess.run([py, str(here)], input=json.dumps(prob), capture_output=True, text=True,
                       timeout=900, cwd=tempfile.gettempdir())
    runs = [json.loads(ln) for ln in r.stdout.splitlines() if ln.startswith('{')]
    if not runs:
        return dict(name='ROSS Newmark', note='failed: ' + r.stderr.strip()[-300:])
    ref = np.column_stack([runs[0]['x'], runs[0]['y']])
    trail = []
    for run in runs[1:]:
        q = np.column_stack([run['x'], run['y']])
        e = _err(q, ref)
        trail.append(f"{run['spr']}:{e:.2g}")
        if e <= 0.01:
            rate = REVS / run['cpu']
            return dict(name='ROSS Newmark (FE, linearised bearings)',
                        setting=f"{run['spr']} steps/rev", err=e, revs_per_s=rate,
                        us_per_step=1e6 / (rate * run['spr']), trail=' '.join(trail),
                        extra=f"{run['ndof']} DOF; error vs its own 256 steps/rev")
    return dict(name='ROSS Newmark', note='1 % not reached ' + ' '.join(trail))


def main(argv=None):
    ap = argparse.ArgumentParser(prog='python -m benchmarks.bench_peers')
    ap.add_argument('--wbar', type=float, default=0.95)
    ap.add_argument('--bearing', default='fast')
    ap.add_argument('--ross-python', default=None,
                    help='interpreter with ross-rotordynamics (default: $ROSS_PYTHON)')
    ap.add_argument('--no-ross', action='store_true')
    ap.add_argument('--quick', action='store_true')
    a = ap.parse_args(argv)
    p = _params(a.wbar)
    ref, cpu_ref, _ = _orbit(p, a.bearing, 'rk', OUT_PER_REV, REVS, rk_method='DOP853',
                             rtol=1e-10, atol=1e-12)
    dflt = Simulation(p, bearing=a.bearing)
    print(f'== peers at wbar = {a.wbar} ({p["speed_rpm"]:.1f} rpm), {a.bearing} film; '
          f'journal A orbit revs {REVS - TAIL}-{REVS} vs DOP853 rtol 1e-10 ({cpu_ref:.1f} s '
          f'CPU); rates = revolutions per CPU-second of stepping, this process')
    rows = [newmark_row(p, a.bearing, ref, f'project default ({dflt.integrator}/'
                        f'{dflt.force_treatment}, as shipped)', dflt.integrator,
                        dflt.force_treatment, int(dflt._par[RK.P_NCORR]),
                        spr_fixed=dflt.steps_per_rev),
            newmark_row(p, a.bearing, ref, 'project default treatment, cheapest 1 % steps',
                        dflt.integrator, dflt.force_treatment, int(dflt._par[RK.P_NCORR])),
            newmark_row(p, a.bearing, ref, 'improved Newmark, explicit (paper)',
                        'improved-newmark', 'explicit', 1),
            rk_row(p, a.bearing, ref, 'RK45'), rk_row(p, a.bearing, ref, 'DOP853')]
    if not a.no_ross:
        rows.append(ross_row(p, a.bearing, _find_ross_python(a.ross_python), a.quick))
    base = next((r['revs_per_s'] for r in rows if r['name'].startswith('SciPy RK45')
                 and 'revs_per_s' in r), None)
    print(f'  {"method":52s} {"setting":>16s} {"err":>7s} {"rev/CPU-s":>10s} {"us/step":>8s}'
          f' {"x RK45":>7s} {"/limit":>7s}')
    for r in rows:
        if 'revs_per_s' not in r:
            print(f'  {r["name"]:52s} {r["note"]}')
            continue
        us = r.get('us_per_step')
        lim = f'{LIMIT_US_PER_STEP / us:7.2f}' if us and 'ROSS' not in r['name'] else '      -'
        rel = f'{r["revs_per_s"] / base:7.2f}' if base else '      -'
        print(f'  {r["name"]:52s} {r["setting"]:>16s} {100 * r["err"]:6.3f}% '
              f'{r["revs_per_s"]:10.1f} {us if us else float("nan"):8.2f} {rel} {lim}  '
              f'{r.get("extra", "")}')
    best = min((r for r in rows if r.get('spr') and 'ROSS' not in r['name']),
               key=lambda r: r['spr'] * r['us_per_step'], default=None)
    if best:
        lim = 1e6 / (best['spr'] * LIMIT_US_PER_STEP)
        print(f'  estimated limit at {best["spr"]} steps/rev ({LIMIT_US_PER_STEP} us/step): '
              f'{lim:.0f} rev/s; best measured {best["revs_per_s"]:.0f} rev/s = '
              f'{best["revs_per_s"] / lim:.2f} of it')
    print('  step trails (steps/rev or rtol : error): ' + ' | '.join(
        f'{r["name"].split(" (")[0]}: {r.get("trail", "")}' for r in rows))


if __name__ == '__main__':
    main()
