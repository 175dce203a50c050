"""The bearing model registry (:data:`REGISTRY`): :func:`make_kernel` (numba kernels for the
compiled rotor stepper), :func:`make_packed` (the same as one integer id + fixed-type pack) and
:func:`film_force` (Python API), dimensionless, paper sign convention (see ``_kernels``).

Model names and compiled ids are the vocabulary's (``params.vocabulary.BEARING_MODELS``,
``BEARING_MODEL_IDS``): ``paper`` (the paper's analytical solution), ``fdm`` / ``fdm-gumbel``
(finite-difference reference, Python/scipy only), ``short`` (Ocvirk), ``long``
(Sommerfeld/Guembel), ``fast`` (interpolated FDM table).
"""
from __future__ import annotations

import math

import numpy as np

from dataclasses import dataclass

from ..params.vocabulary import BEARING_FILMS, BEARING_MODEL_IDS, BEARING_MODELS, PAPER_ZONES
from . import _kernels as K


@dataclass(frozen=True)
class BearingModel:
    """One oil-film model: its name, compiled-kernel id (None: no kernel), accepted options."""

    name: str
    model_id: int | None
    options: tuple[str, ...]
    description: str


REGISTRY: dict[str, BearingModel] = {m.name: m for m in (
    BearingModel('paper', BEARING_MODEL_IDS['paper'], ('zone', 'n_terms', 'n_q'),
                 "the paper's analytic solution (separation of variables + Sturm-Liouville)"),
    BearingModel('fdm', None, ('film', 'n_phi', 'n_lam'),
                 'finite-volume Reynolds solver, Swift-Stieber cavitation (reference)'),
    BearingModel('fdm-gumbel', None, ('film', 'n_phi', 'n_lam'),
                 'finite-volume Reynolds solver, Guembel (half-film) cavitation'),
    BearingModel('short', BEARING_MODEL_IDS['short'], (), 'Ocvirk short bearing'),
    BearingModel('long', BEARING_MODEL_IDS['long'], ('zone',), 'Sommerfeld/Guembel long bearing'),
    BearingModel('fast', BEARING_MODEL_IDS['fast'], ('film',),
                 'tabulated FDM (Swift-Stieber), bicubic in (eps, phi0), exact in the rest'),
)}
assert tuple(REGISTRY) == BEARING_MODELS, 'the registry must list exactly the vocabulary'
MODELS = BEARING_MODELS
ZONES = dict(zip(PAPER_ZONES, (K.ZONE_PAPER, K.ZONE_DYNAMIC, K.ZONE_GUMBEL)))
FILMS = BEARING_FILMS


def _check_ld(ld):
    ld = float(ld)
    if not math.isfinite(ld) or ld <= 0.0:
        raise ValueError(f'L/D must be a positive finite number, got {ld!r}')
    return ld


def paper_args(ld, zone='paper', n_terms=30, n_q=64):
    """Argument tuple of :func:`_kernels.paper_kernel` (Gauss nodes, transposed sine table
    ST[j, i], i pi, scratch).
    """
    if zone not in ZONES:
        raise ValueError(f'zone must be one of {list(ZONES)}, got {zone!r}')
    n_terms = int(n_terms)
    n_q = int(n_q)
    if n_terms < 1 or n_q < 2:
        raise ValueError('n_terms >= 1 and n_q >= 2 required')
    xi, w = np.polynomial.legendre.leggauss(n_q)
    xi = 0.5 * (xi - xi[::-1])              # exactly symmetric (paper_rt pairs the nodes)
    w = 0.5 * (w + w[::-1])
    ipi = np.pi * np.arange(1, n_terms + 1, dtype=float)
    ST = np.ascontiguousarray(np.sin(np.outer(ipi, (xi + 1.0) / 2.0)).T)   # (n_q, n_terms)
    work = np.zeros((7, max(n_q, n_terms)))
    return (float(ld), float(ZONES[zone]), xi, w, ST, ipi, work)


def make_kernel(model, ld, **options):
    """Return ``(func, args)``: ``func(X, Y, Xd, Yd, args) -> (Fx, Fy)`` is a numba @njit kernel
    callable from other njit code.  Options: ``zone`` (paper/long), ``n_terms``, ``n_q`` (paper),
    ``film`` (fast).  ``fdm``/``fdm-gumbel`` have no kernel (sparse LCP solves per call, ~10 ms):
    use ``fast``, which is the tabulated FDM.
    """
    ld = _check_ld(ld)
    if model == 'short':
        return K.short_kernel, (ld,)
    if model == 'long':
        zone = options.get('zone', 'gumbel')
        if zone not in ZONES:
            raise ValueError(f'zone must be one of {list(ZONES)}, got {zone!r}')
        return K.long_kernel, (float(ZONES[zone]),)
    if model == 'paper':
        return K.paper_kernel, paper_args(ld, options.get('zone', 'paper'),
                                          options.get('n_terms', 30), options.get('n_q', 64))
    if model == 'fast':
        from . import fast
        return fast.make_fast_kernel(ld, film=options.get('film', 'periodic'))
    if model in ('fdm', 'fdm-gumbel'):
        raise ValueError(f"model {model!r} has no compiled kernel (it is a sparse LCP solve); "
                         "use 'fast', the tabulated FDM, inside the integrator")
    raise ValueError(f'unknown bearing model {model!r}; choose one of {list(MODELS)}')


def _f64c(a):
    """C-contiguous, writable float64 copy-if-needed (the fixed array types of a pack)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    return a if a.flags.writeable else a.copy()


def make_packed(model, ld, **options):
    """Return ``(model_id, pack)`` for :func:`._dispatch.packed_force`, the compiled entry
    point of every kernel model (``'none'`` too: no film).  Same options and errors as
    :func:`make_kernel`; ``packed_force(model_id, X, Y, Xd, Yd, pack)`` is bit-identical to
    ``func(X, Y, Xd, Yd, args)``.  The pack's types are those of its family (the table:
    ``fast`` and ``none``; the analytic films: ``short``, ``long``, ``paper``;
    ``_dispatch``), so compiled callers are compiled once per family and can be cached on disk.
    """
    from . import _dispatch as D
    fp = np.zeros(D.N_FP)
    one = np.zeros(1)
    xi = w = ipi = one
    S = work = np.zeros((1, 1))
    if model in ('none', 'fast'):
        coef = np.zeros((1, 1, 2, 4, 4))
        if model == 'fast':
            args = make_kernel(model, ld, **options)[1]
            coef = _f64c(args[0])
            fp[2], fp[3], fp[4] = args[1], args[2], args[3]
        return BEARING_MODEL_IDS[model], (fp, xi, w, S, ipi, work, coef)
    func, args = make_kernel(model, ld, **options)
    if model == 'short':
        fp[0] = args[0]
    elif model == 'long':
        fp[1] = args[0]
    elif model == 'paper':
        fp[0], fp[1] = args[0], args[1]
        xi, w, S, ipi, work = (_f64c(a) for a in args[2:7])
    return REGISTRY[model].model_id, (fp, xi, w, S, ipi, work)


def pack_family_example(model):
    """A pack of ``model``'s family (its types, not its values; cheap to build): what a
    warm-up compiles with for that model.
    """
    return make_packed('none' if model in ('none', 'fast') else 'short', 1.0)


def _check_state(X, Y, Xd, Yd):
    vals = [float(v) for v in (X, Y, Xd, Yd)]
    if not all(math.isfinite(v) for v in vals):
        raise ValueError(f'bearing state must be finite, got {vals}')
    eps = math.hypot(vals[0], vals[1])
    if eps >= 1.0:
        raise ValueError(f'eccentricity ratio eps = {eps:.6g} >= 1: journal touches the bearing')
    return vals, eps


def film_force(model, X, Y, Xd, Yd, ld, **options):
    """Dimensionless film force ``(Fx, Fy)`` (positive in -x / -y) for one state.

    Raises ``ValueError`` for eps >= 1, non-finite input, L/D <= 0, unknown model/options.
    For ``fdm``/``fdm-gumbel`` extra options ``film``, ``n_phi``, ``n_lam`` are accepted.
    """
    ld = _check_ld(ld)
    (X, Y, Xd, Yd), eps = _check_state(X, Y, Xd, Yd)
    if model in ('fdm', 'fdm-gumbel'):
        from . import fdm
        return fdm.fdm_force(X, Y, Xd, Yd, ld, cavitation='reynolds' if model == 'fdm'
                             else 'gumbel', **options)
    if eps > K.EPS_MAX:
        raise ValueError(f'eps = {eps:.6g} is beyond the film models\' range {K.EPS_MAX}')
    func, args = make_kernel(model, ld, **options)
    fx, fy = func(X, Y, Xd, Yd, args)
    return float(fx), float(fy)


def film_force_si(model, x, y, xd, yd, omega, radius, length, clearance, viscosity, **options):
    """Film force **on the journal** in N, +x/+y (y down), from SI journal position [m] and
    velocity [m/s], shaft speed omega [rad/s], radius R, length B, clearance c [m], viscosity
    mu [Pa s].  Raises ``ValueError`` for eps >= 1, NaN, L/D <= 0, non-positive geometry.
    """
    vals = [float(v) for v in (x, y, xd, yd, omega, radius, length, clearance, viscosity)]
    if not all(math.isfinite(v) for v in vals):
        raise ValueError(f'non-finite bearing input {vals}')
    x, y, xd, yd, omega, radius, length, clearance, viscosity = vals
    for name, v in (('omega', omega), ('radius', radius), ('length', length),
                    ('clearance', clearance), ('viscosity', viscosity)):
        if v <= 0.0:
            raise ValueError(f'{name} must be > 0, got {v}')
    ld = length / (2.0 * radius)
    Fx, Fy = film_force(model, x / clearance, y / clearance, xd / (clearance * omega),
                        yd / (clearance * omega), ld, **options)
    scale = viscosity * omega * radius ** 3 * length / clearance ** 2
    return -scale * Fx, -scale * Fy


def sommerfeld_attitude(Fx, Fy, eps_theta=0.0):
    """Static post-processing: S = 1/(pi |F|) and the attitude angle [deg] between the load line
    (the direction of the force on the journal, reversed) and the journal displacement.
    ``eps_theta`` is the journal's angle th (from +y towards +x).
    """
    f = math.hypot(Fx, Fy)
    if f == 0.0:
        return math.inf, float('nan')
    # load direction = -(force on journal) = +(Fx, Fy); its angle from +y towards +x:
    load = math.atan2(Fx, Fy)
    att = math.degrees((eps_theta - load + math.pi) % (2 * math.pi) - math.pi)
    return 1.0 / (math.pi * f), att
