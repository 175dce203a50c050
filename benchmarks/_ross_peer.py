"""ROSS side of ``bench_peers`` (run in the interpreter that has ``ross-rotordynamics``).

Reads a JSON problem from stdin (SI: the rotor's lumped masses and inertias, span, disk
positions, k11, the bearings' linearised coefficients at the operating point, the unbalances,
the speed), builds a ROSS finite-element model and times ``Rotor.run_time_response(...,
method='newmark')``.  Prints one JSON line per run: steps/rev, CPU seconds, the node-0 (journal A)
x/y samples at 8 per revolution.  Never imported by the package or the tests.
"""
import json
import math
import sys
import time
import warnings

import numpy as np


def build(p):
    import ross as rs
    L = p['span']
    a1, a2 = p['disk_pos']
    # nodes at ~0.1 m, exactly at the disks; a light shaft (1 % density: M stays regular) whose
    # simply supported stiffness under a disk equals k11 (k = 3 E I l/(a^2 b^2)); the masses are
    # lumped as in the 12-DOF model (journal masses, disk elements)
    E = 211e9
    EI = p['k11'] * a1 ** 2 * (L - a1) ** 2 / (3.0 * L)
    d = (64.0 * EI / (math.pi * E)) ** 0.25
    mat = rs.Material(name='light_steel', rho=78.5, E=E, G_s=81.2e9)    # 1 % of steel
    edges = [0.0, a1, a2, L]
    lens = []
    for x0, x1 in zip(edges[:-1], edges[1:]):
        n = max(1, round((x1 - x0) / 0.1))
        lens += [(x1 - x0) / n] * n
    shaft = [rs.ShaftElement(le, idl=0.0, odl=d, material=mat, shear_effects=True,
                             rotary_inertia=True, gyroscopic=True) for le in lens]
    nodes = np.concatenate([[0.0], np.cumsum(lens)])
    n_d1 = int(np.argmin(abs(nodes - a1)))
    n_d2 = int(np.argmin(abs(nodes - a2)))
    n_b = len(lens)
    disks = [rs.DiskElement(n=n_d1, m=p['m_disk'][0], Id=p['j_diam'][0], Ip=p['j_polar'][0]),
             rs.DiskElement(n=n_d2, m=p['m_disk'][1], Id=p['j_diam'][1], Ip=p['j_polar'][1])]
    # journal masses as disk elements without inertia (a PointMass gets a node of its own)
    disks += [rs.DiskElement(n=0, m=p['m_journal'][0], Id=0.0, Ip=0.0),
              rs.DiskElement(n=n_b, m=p['m_journal'][1], Id=0.0, Ip=0.0)]
    brg = []
    for n, c in ((0, p['brg'][0]), (n_b, p['brg'][1])):
        brg.append(rs.BearingElement(n=n, kxx=c['kxx'], kxy=c['kxy'], kyx=c['kyx'],
                                     kyy=c['kyy'], cxx=c['cxx'], cxy=c['cxy'], cyx=c['cyx'],
                                     cyy=c['cyy']))
    rotor = rs.Rotor(shaft, disks, brg)
    return rotor, (n_d1, n_d2)


def main():
    p = json.load(sys.stdin)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        rotor, (n1, n2) = build(p)
    w = p['omega']
    nd = rotor.number_dof
    with warnings.catch_warnings():           # warm-up: ROSS compiles its Newmark step (numba)
        warnings.simplefilter('ignore')
        tw = np.arange(5) * 1e-4
        rotor.run_time_response(w, np.zeros((5, rotor.ndof)), tw, method='newmark')
    for spr in p['sprs']:
        revs = p['revs']
        dt = 2 * math.pi / (w * spr)
        t = np.arange(spr * revs + 1) * dt
        F = np.zeros((len(t), rotor.ndof))
        for n, me, ph in ((n1, p['me'][0], p['phase'][0]), (n2, p['me'][1], p['phase'][1])):
            F[:, nd * n + 0] = me * w * w * np.sin(w * t + ph)
            F[:, nd * n + 1] = me * w * w * np.cos(w * t + ph)
        c0 = time.process_time()
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            res = rotor.run_time_response(w, F, t, method='newmark')
        cpu = time.process_time() - c0
        y = np.asarray(res.yout)
        stride = spr // 8
        xa = y[stride::stride, 0]
        ya = y[stride::stride, 1]
        print(json.dumps({'spr': spr, 'cpu': cpu, 'steps': len(t) - 1, 'ndof': rotor.ndof,
                          'x': xa.tolist(), 'y': ya.tolist()}), flush=True)


if __name__ == '__main__':
    main()
