"""Tolerance-free chaos indicator: the Gottwald-Melbourne 0-1 test (correlation method).

For an observable ``phi(j)`` sampled at discrete times (here: one Poincaré coordinate per
revolution) the test drives a 2-D "translation" ``p_c(n) = sum_j phi(j) cos(j c)``,
``q_c(n) = sum_j phi(j) sin(j c)`` and measures whether its mean-square displacement grows
linearly (diffusion: chaos, K -> 1) or stays bounded (regular: K -> 0).  ``K_c`` is the
correlation of the displacement with time for a set of frequencies c; the median over c removes
the isolated resonances of regular motion (c commensurate with a period).  No tolerance or
embedding dimension has to be chosen; the only knobs are the number of frequencies and the
lag range ``n_cut = N / 10`` recommended by the authors.

Practical notes: the observable should be sampled coarsely (Poincaré points, not a signal at
256 samples per revolution: oversampling makes chaos look regular); a few hundred points give
K within ~0.1 of its limit; constant input returns K = 0.
"""
from __future__ import annotations

import functools

import numpy as np

DEFAULT_SEED = 20200


@functools.lru_cache(maxsize=32)
def _tables(n: int, n_c: int, seed: int, c_range: tuple):
    """What depends only on the record length and the frequencies (the live analyzer tests
    the same length every few revolutions; the trigonometry was most of the test's cost): the
    frequencies c, cos and sin of c j (n_c, N), and the numerator and denominator of the
    oscillatory term; read-only.
    """
    c = np.random.default_rng(seed).uniform(c_range[0], c_range[1], n_c)
    arg = np.outer(c, np.arange(1, n + 1))                    # (n_c, N)
    lags = np.arange(1, max(n // 10, 3) + 1)
    out = (c, np.cos(arg), np.sin(arg), 1 - np.cos(np.outer(c, lags)),
           (1 - np.cos(c))[:, None])
    for a in out:
        a.setflags(write=False)
    return out


def zero_one_test(phi, n_c: int = 100, seed: int = DEFAULT_SEED, c_range=(np.pi / 5,
                  4 * np.pi / 5), return_all: bool = False):
    """0-1 test for chaos of the sequence ``phi`` (any unit; dimensionless result).

    Parameters
    ----------
    phi : (N,) array
        Observable, one value per sampling instant (N >= 20).
    n_c : int
        Number of random frequencies c drawn uniformly in ``c_range`` (deterministic ``seed``).
    return_all : bool
        Also return the per-frequency ``K_c`` array.

    Returns
    -------
    K : float in about [-0.1, 1]; ~0 for periodic/quasi-periodic, ~1 for chaotic sequences.
    """
    phi = np.asarray(phi, dtype=float).ravel()
    n = phi.size
    if n < 20:
        raise ValueError('the 0-1 test needs at least 20 samples')
    if np.ptp(phi) <= 1e-12 * max(1.0, np.abs(phi).max()):
        return (0.0, np.zeros(n_c)) if return_all else 0.0
    phi = (phi - phi.mean()) / phi.std()          # scale-free; the mean is removed below anyway
    c, cos_arg, sin_arg, osc_num, osc_den = _tables(n, n_c, seed, tuple(c_range))
    p = np.cumsum(phi * cos_arg, axis=1)
    q = np.cumsum(phi * sin_arg, axis=1)
    n_cut = max(n // 10, 3)
    lags = np.arange(1, n_cut + 1)
    m = np.empty((n_c, n_cut))
    for k, lag in enumerate(lags):
        dp = p[:, lag:] - p[:, :-lag]
        dq = q[:, lag:] - q[:, :-lag]
        m[:, k] = (dp * dp + dq * dq).mean(axis=1)
    # remove the oscillatory term that regular dynamics leave (modified mean-square displacement)
    mean2 = phi.mean() ** 2
    d = m - mean2 * osc_num / osc_den
    lc = lags - lags.mean()
    dc = d - d.mean(axis=1, keepdims=True)
    denom = np.sqrt((lc * lc).sum() * (dc * dc).sum(axis=1))
    kc = np.where(denom > 0, (dc * lc).sum(axis=1) / np.where(denom > 0, denom, 1.0), 0.0)
    k = float(np.median(kc))
    return (k, kc) if return_all else k
