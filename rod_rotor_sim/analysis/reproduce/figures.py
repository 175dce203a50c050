"""Figures of the reproduction report: per-point detail panels and bifurcation panels."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import spectra, sweep
from .claims import crosscheck, motion_of, short_label


def pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def detail_figure(recs: list[dict], path: Path, title: str, param_name: str) -> None:
    """One column per kept point: bearing-A orbit with its Poincaré points, disk-1 orbit with its
    Poincaré points, and the Y spectra (bearing A, disk 1) in orders of the running speed.
    """
    plt = pyplot()
    recs = [r for r in recs if r.get('series') is not None or r['status'] != 'ok']
    n = max(1, len(recs))
    fig, ax = plt.subplots(3, n, figsize=(2.3 * n + 0.6, 6.4), squeeze=False)
    for j, r in enumerate(recs):
        a0, a1, a2 = ax[0, j], ax[1, j], ax[2, j]
        head = r.get('label') or f'{param_name} = {r["value"]:g}'
        if r['status'] != 'ok':
            a0.set_title(head + '\ndiverged', fontsize=7)
            continue
        qd = r['series']['qd']
        cc = crosscheck(r)
        for a, st, (ix, iy) in ((a0, 'bearing_a', (0, 1)), (a1, 'disk_1', (2, 3))):
            s = r['stations'][st]
            a.plot(qd[:, ix], qd[:, iy], lw=0.4, color='C0')
            a.plot(s['px'], s['py'], '.', ms=3, color='C3')
            a.invert_yaxis()
            a.tick_params(labelsize=6)
        for iy, lab, c in ((1, 'A', 'C0'), (3, 'disk 1', 'C1')):
            sp = spectra.amplitude_spectrum(qd[:, iy], r['series']['spr'], running_hz=1.0)
            sel = (sp.orders > 0.05) & (sp.orders <= 2.6)
            a2.semilogy(sp.orders[sel], np.maximum(sp.amp[sel], 1e-7), lw=0.7, color=c,
                        label=lab)
        a2.set_ylim(1e-6, None)
        a2.tick_params(labelsize=6)
        ncl = cc['clusters'] if cc['clusters'] <= 20 else '>20'
        a0.set_title(f'{head}\nA: {short_label(motion_of(r))}, {ncl} clusters, '
                     f'eps_max {r["eps_max"]:.2f}', fontsize=6.5)
        a1.set_title(f'disk 1: {short_label(motion_of(r, "disk_1"))}, |O2-O1| {r["asym"]:.1e}',
                     fontsize=6.5)
        a2.set_title(f'A: 0.5X/1X = {cc["half_ratio"]:.2g}', fontsize=6.5)
        if j == 0:
            a0.set_ylabel('bearing A: Y (/c, down)', fontsize=7)
            a1.set_ylabel('disk 1: Y (/c, down)', fontsize=7)
            a2.set_ylabel('Y spectrum (/c)', fontsize=7)
            a2.legend(fontsize=6)
        a0.set_xlabel('X (/c); red: Poincaré', fontsize=6)
        a2.set_xlabel('order (x running speed)', fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)


def bifurcation_panels(rows: dict[str, list[dict]], path: Path, param: str, title: str,
                       marks=(), ncol: int = 3) -> None:
    """Bifurcation diagrams (bearing-A Poincaré Y versus the parameter), one panel per row."""
    plt = pyplot()
    n = len(rows)
    ncol = min(ncol, n)
    nrow = math.ceil(n / ncol)
    fig, axs = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 2.6 * nrow), squeeze=False)
    for ax in axs.flat[n:]:
        ax.axis('off')
    for ax, (label, recs) in zip(axs.flat, rows.items()):
        seen = set()
        for r in recs:
            if r['status'] != 'ok':
                ax.plot([r['value']], [0], 'x', color='grey', ms=3)
                continue
            s = r['stations']['bearing_a']
            col = sweep.MOTION_COLOURS.get(s['motion'], 'tab:purple')
            lab = s['motion'] if s['motion'] not in seen else None
            seen.add(s['motion'])
            ax.plot(np.full(len(s['py']), r['value']), s['py'], '.', ms=1.2, color=col,
                    label=lab)
        for m in marks:
            ax.axvline(m, color='grey', lw=0.4, ls=':')
        ax.set_title(label, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=5, markerscale=5, loc='best')
        ax.set_xlabel(param, fontsize=7)
        ax.set_ylabel('bearing A Poincaré Y (/c)', fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)
