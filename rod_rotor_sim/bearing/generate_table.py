"""Regenerate ``data/fast_table.npz``, the data of the ``fast`` model (see :mod:`.fast`).

    nice python -m rod_rotor_sim.bearing.generate_table [--quick] [--out PATH]

For every L/D node, film condition and eccentricity node it assembles the FDM operator once
(:class:`.fdm.FDMGrid`, default converged grid) and sweeps the source phase phi0 over one period
with warm-started active sets, storing the unit-rho forces (Fr, Ft)(eps, phi0) per L/D.
Runtime ~10 min on one core for the shipped grid.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from . import _kernels as K
from .fdm import DEFAULT_N_LAM, DEFAULT_N_PHI, DEFAULT_STRETCH, FDMGrid

DATA = Path(__file__).with_name('data') / 'fast_table.npz'
LD_NODES = np.geomspace(0.2, 1.8, 10)
N_U = 40          # eccentricity nodes, eps = EPS_MAX (1 - (1 - u)^2), u uniform on [0, 1]
N_PHI0 = 72       # source-phase nodes over one period
FILMS = ('periodic', 'inlet')


def eps_of_u(u):
    return K.EPS_MAX * (1.0 - (1.0 - u) ** 2)


def compute(ld_nodes, n_u, n_phi0, films=FILMS, n_phi=DEFAULT_N_PHI, n_lam=DEFAULT_N_LAM,
            verbose=True):
    u = np.linspace(0.0, 1.0, n_u)
    eps = eps_of_u(u)
    phi0 = 2 * np.pi * np.arange(n_phi0) / n_phi0 - np.pi
    out = {}
    t0 = time.time()
    for film in films:
        tab = np.zeros((len(ld_nodes), n_u, n_phi0, 2))
        for a, ld in enumerate(ld_nodes):
            for b, e in enumerate(eps):
                g = FDMGrid(e, ld, n_phi, n_lam, film, 'reynolds', DEFAULT_STRETCH)
                tab[a, b] = g.sweep(phi0)
            if verbose:
                print(f'{film} L/D={ld:.3f} done, {time.time() - t0:.0f} s', flush=True)
        out[film] = tab
    return u, eps, phi0, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--out', type=Path, default=DATA)
    ap.add_argument('--quick', action='store_true', help='coarse grid for a smoke test')
    a = ap.parse_args(argv)
    ld_nodes = LD_NODES[[0, 4, 9]] if a.quick else LD_NODES
    n_u, n_phi0 = (10, 24) if a.quick else (N_U, N_PHI0)
    u, eps, phi0, tabs = compute(ld_nodes, n_u, n_phi0)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(a.out, ld=ld_nodes, u=u, eps=eps, phi0=phi0, eps_max=K.EPS_MAX,
                        n_phi=DEFAULT_N_PHI, n_lam=DEFAULT_N_LAM, stretch=DEFAULT_STRETCH,
                        **{f'F_{k}': v.astype(np.float32) for k, v in tabs.items()})
    print(f'wrote {a.out} ({a.out.stat().st_size / 1e6:.2f} MB)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
