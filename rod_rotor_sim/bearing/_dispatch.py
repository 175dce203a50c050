"""The compiled entry points of every kernel model, the model selected by an integer id.

``packed_force(model_id, X, Y, Xd, Yd, pack) -> (Fx, Fy)`` computes exactly what the model's
own kernel (:func:`.models.make_kernel`) computes, with the same operations in the same order
(bit-identical).  Its argument types depend only on the pack's family, not on the model, so
compiled callers (the rotor's Newmark loop) are compiled once per family and cached on disk,
which is impossible when the kernel itself is passed as a first-class function argument (see
``rod_rotor_sim._jit``).  Two families (:func:`.models.make_packed` builds the packs, all
C-contiguous writable float64 arrays; unused entries are small dummies):

* the analytic films, ``short``, ``long``, ``paper``, ``(fp, xi, w, ST, ipi, work)``: the paper
  model's Gauss nodes/weights, transposed sine table, i pi, scratch;
* the table, ``fast`` (and ``none``: no film), the same with ``coef`` (n_u - 1, n_phi0, 2, 4, 4)
  the bicubic patches last (seven: its dummies kept, a step compiled for a pack of two
  arrays took 4 % more instructions);

``fp`` (8,): ``[ld, zone_mode, du, dphi, eps_max, 0, 0, 0]`` (short: ld; long: zone_mode;
paper: ld, zone_mode; fast: du, dphi, eps_max of its table).  The family is known when a caller
is compiled (the pack's length: numba folds ``len`` of a tuple argument and prunes the other
branch before typing), so the default ``fast`` step does not compile the analytic films (a
third of a cold start's compile, docs/ROTOR.md "Cold start") and they do not compile the table.

``packed_force_jac(model_id, X, Y, Xd, Yd, pack) -> (Fx, Fy, dFx/dX, dFx/dY, dFx/dX', dFx/dY',
dFy/dX, ..., dFy/dY')``: the force and its Jacobian in one call; analytic for ``fast``
(:func:`.fast.fast_xy_jac`, the exact derivative of its interpolant) off the polar origin,
central differences of :func:`packed_force` for the others and there.
"""
from __future__ import annotations

from pathlib import Path

from .._jit import HOT, njit_cached
from ..params.vocabulary import MODEL_FAST, MODEL_LONG, MODEL_PAPER, MODEL_SHORT
from . import _kernels as K
from .fast import fast_rt, fast_xy_jac
N_FP = 8
#: length of a table-family pack (an analytic one has no ``coef``)
TABLE_PACK = 7

_HERE = Path(__file__).parent
#: source files whose compiled code ``packed_force`` (and its compiled callers) contain
SOURCES = (str(_HERE / '_dispatch.py'), str(_HERE / '_kernels.py'), str(_HERE / 'fast.py'),
           str(_HERE.parent / 'params' / 'vocabulary.py'))


@njit_cached(*SOURCES[1:], **HOT)
def packed_force(mid, X, Y, Xd, Yd, pack):
    """Film force of model ``mid`` (``MODEL_*``); ``(0, 0)`` for ``MODEL_NONE``/unknown ids or
    a model of the other family.
    """
    fp = pack[0]
    if len(pack) == TABLE_PACK:     # a constant when compiled: one family's code only
        if mid == MODEL_FAST:
            eps, sn, cs, vr, vt = K.polar_state(X, Y, Xd, Yd)
            Fr, Ft = fast_rt(eps, vr, vt, pack[6], fp[2], fp[3], fp[4])
            return K.to_xy(Fr, Ft, sn, cs)
        return 0.0, 0.0
    if mid == MODEL_SHORT:
        eps, sn, cs, vr, vt = K.polar_state(X, Y, Xd, Yd)
        Fr, Ft = K.short_rt(eps, vr, vt, fp[0])
        return K.to_xy(Fr, Ft, sn, cs)
    if mid == MODEL_LONG:
        eps, sn, cs, vr, vt = K.polar_state(X, Y, Xd, Yd)
        Fr, Ft = K.long_rt(eps, vr, vt, int(fp[1]))
        return K.to_xy(Fr, Ft, sn, cs)
    if mid == MODEL_PAPER:
        eps, sn, cs, vr, vt = K.polar_state(X, Y, Xd, Yd)
        Fr, Ft = K.paper_rt(eps, vr, vt, fp[0], int(fp[1]), pack[1], pack[2], pack[3],
                            pack[4], pack[5])
        return K.to_xy(Fr, Ft, sn, cs)
    return 0.0, 0.0


@njit_cached(*SOURCES[1:], **HOT)
def packed_force_jac(mid, X, Y, Xd, Yd, pack):
    """(Fx, Fy, J) of model ``mid`` as 10 floats (see the module docstring)."""
    if len(pack) == TABLE_PACK:     # (as in packed_force)
        if mid == MODEL_FAST and X * X + Y * Y > 1e-24:
            fp = pack[0]
            return fast_xy_jac(X, Y, Xd, Yd, pack[6], fp[2], fp[3], fp[4])
    Fx, Fy = packed_force(mid, X, Y, Xd, Yd, pack)
    # central differences (every other model; fast at the polar origin, where its polar frame
    # is undefined), one state variable k at a time (no arrays: compiled without NRT)
    jx0, jx1, jx2, jx3, jy0, jy1, jy2, jy3 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    for k in range(4):
        st = X if k == 0 else (Y if k == 1 else (Xd if k == 2 else Yd))
        h = 1e-6 * (1.0 + abs(st))
        ex = h if k == 0 else 0.0
        ey = h if k == 1 else 0.0
        eu = h if k == 2 else 0.0
        ew = h if k == 3 else 0.0
        xp, yp = packed_force(mid, X + ex, Y + ey, Xd + eu, Yd + ew, pack)
        xm, ym = packed_force(mid, X - ex, Y - ey, Xd - eu, Yd - ew, pack)
        dx = (xp - xm) / (2.0 * h)
        dy = (yp - ym) / (2.0 * h)
        if k == 0:
            jx0, jy0 = dx, dy
        elif k == 1:
            jx1, jy1 = dx, dy
        elif k == 2:
            jx2, jy2 = dx, dy
        else:
            jx3, jy3 = dx, dy
    return (Fx, Fy, jx0, jx1, jx2, jx3, jy0, jy1, jy2, jy3)
