"""The paper's Fig. 4 (film force along the attitude
angle, B/d = 1, eps = 0.5, X' = 0.1, Y' = 0.2, i = 30) for paper / fdm / long / fast, and Fig. 5
(time per evaluation of each model), as PNG, with the numbers printed.

:func:`write_figures` returns the PNG paths and the measured numbers; ``rod-rotor-sim
bearing-figures`` and the reproduction report call it.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

FIG4 = dict(ld=1.0, eps=0.5, Xd=0.1, Yd=0.2, n_terms=30)


def fig4_data(n_theta=73, fdm_grid=None):
    """Fx, Fy over theta in [0, 2 pi] for the Fig. 4 state; dict model -> (n, 2) array."""
    from rod_rotor_sim.bearing import film_force
    th = np.linspace(0.0, 2 * np.pi, n_theta)
    e, ld = FIG4['eps'], FIG4['ld']
    runs = {'paper': ('paper', dict(zone='paper', n_terms=FIG4['n_terms'])),
            'paper (dynamic zone)': ('paper', dict(zone='dynamic', n_terms=FIG4['n_terms'])),
            'fdm': ('fdm', dict(film='periodic', **(fdm_grid or {}))),
            'long': ('long', dict(zone='gumbel')),
            'fast': ('fast', dict(film='periodic'))}
    out = {}
    for label, (model, opts) in runs.items():
        out[label] = np.array([film_force(model, e * math.sin(t), e * math.cos(t), FIG4['Xd'],
                                          FIG4['Yd'], ld, **opts) for t in th])
    return th, out


def _errors(ref, got):
    mag = np.hypot(ref[:, 0], ref[:, 1])
    err = np.hypot(*(got - ref).T) / mag
    dang = np.degrees(np.angle(np.exp(1j * (np.arctan2(got[:, 0], got[:, 1])
                                            - np.arctan2(ref[:, 0], ref[:, 1])))))
    rel = np.hypot(got[:, 0], got[:, 1]) / mag - 1.0
    return dict(max_vec_err=float(err.max()), mean_mag_err=float(rel.mean()),
                min_mag_err=float(rel.min()), max_mag_err=float(rel.max()),
                max_angle_err_deg=float(np.abs(dang).max()))


def write_figures(out_dir, quick=False) -> tuple[list[Path], dict]:
    """Write fig4_film_force.png and fig5_timing.png into ``out_dir``; return their paths and
    the numbers behind them (errors against the FDM, microseconds per evaluation).
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from rod_rotor_sim.bearing.timing import us_per_eval

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    th, data = fig4_data(25 if quick else 73, dict(n_phi=120, n_lam=16) if quick else None)
    nums = {'fig4_state': FIG4, 'errors_vs_fdm': {k: _errors(data['fdm'], v)
                                                  for k, v in data.items() if k != 'fdm'}}
    fig, axs = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    styles = {'paper': 'C0-', 'paper (dynamic zone)': 'C0--', 'fdm': 'k-', 'long': 'C3:',
              'fast': 'C2o'}
    for k, v in data.items():
        for c, ax in enumerate(axs):
            ax.plot(np.degrees(th), v[:, c], styles[k], label=k, ms=3)
    for c, ax in enumerate(axs):
        ax.set_xlabel('attitude angle θ [deg]')
        ax.set_ylabel(['Fx', 'Fy'][c] + ' [μωR³B/c²]')
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=8)
    fig.suptitle("Fig. 4 reproduction: B/d = 1, ε = 0.5, X' = 0.1, Y' = 0.2, i = 30")
    p4 = out / 'fig4_film_force.png'
    fig.savefig(p4, dpi=120)
    plt.close(fig)

    n = 20_000 if quick else 200_000
    models = ['short', 'long', 'paper', 'fast', 'fdm']
    times = {m: us_per_eval(m, 1.0, n=n, repeat=1 if quick else 3) for m in models}
    nums['us_per_eval'] = times
    nums['ratio_to_short'] = {m: times[m] / times['short'] for m in models}
    fig, ax = plt.subplots(figsize=(6, 3.5), constrained_layout=True)
    ax.bar(models, [times[m] for m in models], color=['C7', 'C3', 'C0', 'C2', 'k'])
    ax.set_yscale('log')
    ax.set_ylabel('time per evaluation [µs]')
    ax.set_title('Fig. 5 reproduction (kernels in a compiled loop; fdm per Python call)',
                 fontsize=9)
    for i, m in enumerate(models):
        ax.text(i, times[m], f'{times[m]:.3g}', ha='center', va='bottom', fontsize=8)
    p5 = out / 'fig5_timing.png'
    fig.savefig(p5, dpi=120)
    plt.close(fig)
    return [p4, p5], nums
