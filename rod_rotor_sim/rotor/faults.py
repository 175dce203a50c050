"""The rotor faults' slots of the compiled parameter vector (docs/MODEL.md section 13).

Shaft bow (13.1), coupling misalignment (13.2) and the breathing joint / crack (13.3) enter the
compiled force (``_kernels._force_rotor``) as explicit terms guarded by one flag each; every
flag 0 (the default SCHEMA values) is the unchanged code path.  This module turns the
dimensionless fault fields of :class:`rod_rotor_sim.params.DimensionlessModel` and the current
linear stiffness ``K`` into those slots.  Nothing here is SI: :func:`params.to_dimensionless`
did the conversion.
"""
from __future__ import annotations

import math

import numpy as np

from . import _kernels as K
from .model import TY1, TY2, XA, XB, XO1, XO2, YO1, YO2

#: breathing.model -> the kernel's model code
CRACK_MODELS = {'none': 0.0, 'open': 1.0, 'cosine': 2.0, 'switching': 3.0}
#: x-plane DOFs of the plane pairs the breathing term works on (the kernel's ``_PX``)
PLANE_X = (XA, XO1, TY1, XO2, TY2, XB)


def bow_vectors(dm, Kbar: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(BS, BC): ``K q_b(phi) = BS sin(phi) + BC cos(phi)`` for the rotating bow of ``dm``.

    The bow at disk j is ``r_j (sin(phi + b_j), cos(phi + b_j))`` in (x, y) [c] (the unbalance's
    convention: it turns from +y toward +x with the shaft, at b_j from the notch), tilts and
    journals straight.
    """
    bs = np.zeros(K.N)
    bc = np.zeros(K.N)
    for r, b, xo, yo in zip(dm.bow, dm.bow_angle, (XO1, XO2), (YO1, YO2)):
        if r == 0.0:
            continue
        # sin(phi + b) = sin phi cos b + cos phi sin b
        # cos(phi + b) = cos phi cos b - sin phi sin b
        bs += r * (math.cos(b) * Kbar[:, xo] - math.sin(b) * Kbar[:, yo])
        bc += r * (math.sin(b) * Kbar[:, xo] + math.cos(b) * Kbar[:, yo])
    return bs, bc


def fill(par: np.ndarray, dm, Kbar: np.ndarray) -> None:
    """Write every fault slot of ``par`` from ``dm`` and the linear stiffness ``Kbar``."""
    fill_bow(par, dm, Kbar)
    fill_misalignment(par, dm)
    fill_breathing(par, dm, Kbar)


def any_on(dm) -> bool:
    """True if ``dm`` has a rotor fault on (its compiled force needs the fault terms)."""
    return _bow_on(dm) or _misalignment_on(dm) or _breathing_on(dm)


def _bow_on(dm) -> bool:
    return any(r != 0.0 for r in dm.bow)


def _misalignment_on(dm) -> bool:
    return dm.mis_k > 0.0 or dm.mis_kt > 0.0


def _breathing_on(dm) -> bool:
    return dm.crack_model != 'none' and dm.crack_loss > 0.0


def fill_bow(par: np.ndarray, dm, Kbar: np.ndarray) -> None:
    on = _bow_on(dm)
    par[K.P_BOW_ON] = 1.0 if on else 0.0
    bs, bc = bow_vectors(dm, Kbar) if on else (np.zeros(K.N), np.zeros(K.N))
    par[K.P_BOW_S:K.P_BOW_S + K.N] = bs
    par[K.P_BOW_C:K.P_BOW_C + K.N] = bc


def fill_misalignment(par: np.ndarray, dm) -> None:
    on = _misalignment_on(dm)
    par[K.P_MIS_ON] = 1.0 if on else 0.0
    par[K.P_MIS_K] = dm.mis_k
    par[K.P_MIS_KT] = dm.mis_kt
    par[K.P_MIS_KAPPA] = dm.mis_kappa
    par[K.P_MIS_ANG] = dm.mis_angle
    par[K.P_MIS_DX], par[K.P_MIS_DY] = dm.mis_offset
    par[K.P_MIS_AX], par[K.P_MIS_AY] = dm.mis_slope


def fill_breathing(par: np.ndarray, dm, Kbar: np.ndarray) -> None:
    on = _breathing_on(dm)
    par[K.P_CR_MODEL] = CRACK_MODELS[dm.crack_model] if on else 0.0
    par[K.P_CR_LOSS] = dm.crack_loss
    par[K.P_CR_ANG] = dm.crack_angle
    par[K.P_CR_SIGN] = float(dm.k_sign)
    par[K.P_CR_A] = dm.disk_pos[0] / dm.span
    par[K.P_CR_A + 1] = dm.disk_pos[1] / dm.span
    kp = Kbar[np.ix_(PLANE_X, PLANE_X)]
    par[K.P_CR_KP:K.P_CR_KP + 36] = kp.ravel()


def active(par: np.ndarray) -> np.ndarray | None:
    """The compiled force's ``faults`` argument for ``par``: ``par`` itself when a rotor fault
    is on (the force reads its slots), else None (the code compiled without the fault
    terms: a rotor without faults, the default, compiles and runs none of them).
    """
    on = par[K.P_BOW_ON] != 0.0 or par[K.P_MIS_ON] != 0.0 or par[K.P_CR_MODEL] != 0.0
    return par if on else None


def static_off(par: np.ndarray) -> np.ndarray:
    """Copy of ``par`` with the time-varying fault terms removed for the gravity equilibrium:
    no bow (it turns with the shaft), the coupling's anisotropy and a breathing joint
    averaged out (mean stiffness: kappa = 0, the joint closed).
    """
    out = par.copy()
    out[K.P_BOW_ON] = 0.0
    out[K.P_MIS_KAPPA] = 0.0
    out[K.P_CR_MODEL] = 0.0
    return out
