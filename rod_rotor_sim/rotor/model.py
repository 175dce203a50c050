"""The 12-DOF rod fastening rotor in dimensionless form (docs/MODEL.md sections 1-2).

Everything here is dimensionless and comes from :class:`rod_rotor_sim.params.DimensionlessModel`
(the only SI -> dimensionless conversion).  Lengths are in clearances ``c``, tilts in rad, forces
in ``m g`` (moments in ``m g c``), and time is ``T = omega_ref t`` with the *constant*
``omega_ref = sqrt(g/c)`` so that the speed ``wbar = omega/omega_ref`` may vary during a run::

    Mbar q.. + wbar Gbar q. + Kbar q = -sigma(wbar) F(X, Y, X./wbar, Y./wbar)@A,B + Wbar
                                       + mbar ebar (wbar^2 sin phi - wbar. cos phi,
                                                    wbar^2 cos phi + wbar. sin phi)@O1,O2
                                       + KR (XO2 - XO1)^3 terms + rub forces@A,B

with ``. = d/dT`` and ``phi`` the shaft angle (d phi/dT = wbar).  At constant speed this is the
paper's equation in ``tau = wbar T`` (``q' = q./wbar``) multiplied through by ``wbar^2``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import DimensionlessModel
from ..params.vocabulary import (DOF_NAMES, IS_TRANSLATION, N_DOF, TX1, TX2,  # noqa: F401
                                 TY1, TY2, XA, XB, XO1, XO2, YA, YB, YO1, YO2)

#: DOFs that are lengths (scaled by c); the others are tilts in rad.
TRANSLATION = np.array(IS_TRANSLATION, dtype=bool)
#: support.model = pedestal (docs/MODEL.md section 14): the four housing DOFs after the 12
#: rotor DOFs, absolute displacements [c] of the bearing housings A and B
HOUSING_DOF_NAMES = ('xHA', 'yHA', 'xHB', 'yHB')
XHA, YHA, XHB, YHB = range(N_DOF, N_DOF + 4)
N_DOF_PEDESTAL = N_DOF + 4
#: journal DOFs (x, y) of bearings A, B and their housings' DOFs
JOURNALS = ((XA, YA), (XB, YB))
HOUSINGS = ((XHA, YHA), (XHB, YHB))


def n_dof(dm: DimensionlessModel) -> int:
    """Number of DOFs of the model: 12 on rigid supports, 16 on pedestals."""
    return N_DOF_PEDESTAL if dm.support_model == 'pedestal' else N_DOF


def mass_matrix(dm: DimensionlessModel) -> np.ndarray:
    """Mbar = S M S/(m c^2): masses / m and diametral inertias / (m c^2)."""
    return np.diag([dm.m_a, dm.m_a, dm.m_disk[0], dm.m_disk[0], dm.j_diam[0], dm.j_diam[0],
                    dm.m_disk[1], dm.m_disk[1], dm.j_diam[1], dm.j_diam[1], dm.m_b, dm.m_b])


def gyro_matrix(dm: DimensionlessModel) -> np.ndarray:
    """Gbar per unit wbar (the velocity term is wbar Gbar q.): skew, polar inertias / (m c^2)."""
    g = np.zeros((N_DOF, N_DOF))
    for (tx, ty), jz in zip(((TX1, TY1), (TX2, TY2)), dm.j_polar):
        g[tx, ty] = -jz
        g[ty, tx] = +jz
    return g


def stiffness_matrix(dm: DimensionlessModel, kb: float | None = None) -> np.ndarray:
    """Kbar = d^2 U/dq^2 of the energy form of docs/MODEL.md 1.3 (linear part; KR is separate).

    Each disk is tied to the chord through the journals by [[K11, K14_j], [K14_j, K44]]; the
    chord slope in clearance units is c/l (XB - XA), hence the ratio ``c/l`` below.  ``kb``
    overrides the rod's linear bending stiffness Kb (dimensionless) for runtime changes.
    """
    kb = dm.kb if kb is None else kb
    if dm.shaft_model == 'beam':
        return beam_stiffness_matrix(dm, kb)
    c_over_l = dm.scales.clearance / dm.span     # chord slope per clearance of journal offset
    s = float(dm.k_sign)
    k = np.zeros((N_DOF, N_DOF))
    stations = ((XO1, YO1, TX1, TY1), (XO2, YO2, TX2, TY2))
    for j, (xo, yo, tx, ty) in enumerate(stations):
        a = dm.disk_pos[j] / dm.span
        b = 1.0 - a
        kj = np.array([[dm.k11, dm.k14[j]], [dm.k14[j], dm.k44]])
        # x plane: u = XO - b XA - a XB,  phi = thy + c/l XA - c/l XB
        tr = np.zeros((2, N_DOF))
        tr[0, xo], tr[0, XA], tr[0, XB] = 1.0, -b, -a
        tr[1, ty], tr[1, XA], tr[1, XB] = 1.0, c_over_l, -c_over_l
        k += tr.T @ kj @ tr
        # y plane: v = YO - b YA - a YB,  psi = s thx + c/l YA - c/l YB
        tr = np.zeros((2, N_DOF))
        tr[0, yo], tr[0, YA], tr[0, YB] = 1.0, -b, -a
        tr[1, tx], tr[1, YA], tr[1, YB] = s, c_over_l, -c_over_l
        k += tr.T @ kj @ tr
    for p, q in ((XO1, XO2), (YO1, YO2)):
        k[p, p] += kb
        k[q, q] += kb
        k[p, q] -= kb
        k[q, p] -= kb
    return 0.5 * (k + k.T)      # exact symmetry (round-off of the products)


def beam_element(ei: float, le: float) -> np.ndarray:
    """Euler-Bernoulli beam element stiffness [SI] on (w1, w1', w2, w2'): exact for end loads."""
    k = np.array([[12.0, 6 * le, -12.0, 6 * le],
                  [6 * le, 4 * le * le, -6 * le, 2 * le * le],
                  [-12.0, -6 * le, 12.0, -6 * le],
                  [6 * le, 2 * le * le, -6 * le, 4 * le * le]])
    return ei / le ** 3 * k


def beam_plane_stiffness(ei: float, span: float, disk_pos, joint_pos: float,
                         kb_si: float) -> np.ndarray:
    """Condensed stiffness [SI] of the continuous shaft in one plane on (wA, w1, w1', w2, w2',
    wB): w [m] lateral deflection, w' = dw/dz [rad] at the disks.

    A uniform Euler-Bernoulli beam (``ei`` [N m^2]) from journal A (z = 0) to journal B
    (z = ``span``) with nodes at both disks and at the joint (``joint_pos``, between the
    disks).  The joint is a local shear compliance: the two faces share their slope and bending
    moment and carry the shear force through a spring ``kb_si`` [N/m] on the jump of w.  The
    journal slopes and the joint DOFs carry no inertia and no external force, so static
    (Guyan) condensation onto the retained DOFs is exact for the massless shaft; one element
    per segment is exact for end loads.
    """
    a1, a2 = disk_pos
    nodes = sorted([(0.0, 'A'), (a1, '1'), (a2, '2'), (span, 'B'), (joint_pos, 'J')])
    idx = {}                 # (label, 'w'|'w-'|'w+'|'t') -> local DOF
    for _, lab in nodes:
        for d in (('w-', 'w+', 't') if lab == 'J' else ('w', 't')):
            idx[(lab, d)] = len(idx)
    n = len(idx)
    k = np.zeros((n, n))
    for (za, la), (zb, lb) in zip(nodes[:-1], nodes[1:]):
        dofs = [idx[(la, 'w+' if la == 'J' else 'w')], idx[(la, 't')],
                idx[(lb, 'w-' if lb == 'J' else 'w')], idx[(lb, 't')]]
        k[np.ix_(dofs, dofs)] += beam_element(ei, zb - za)
    jm, jp = idx[('J', 'w-')], idx[('J', 'w+')]
    k[np.ix_([jm, jp], [jm, jp])] += kb_si * np.array([[1.0, -1.0], [-1.0, 1.0]])
    keep = [idx[('A', 'w')], idx[('1', 'w')], idx[('1', 't')], idx[('2', 'w')], idx[('2', 't')],
            idx[('B', 'w')]]
    drop = [i for i in range(n) if i not in keep]
    krr = k[np.ix_(keep, keep)]
    krc = k[np.ix_(keep, drop)]
    kcc = k[np.ix_(drop, drop)]
    return krr - krc @ np.linalg.solve(kcc, krc.T)


def beam_stiffness_matrix(dm: DimensionlessModel, kb: float) -> np.ndarray:
    """Kbar of ``shaft.model = beam`` (docs/MODEL.md section 12.2), dimensionless like
    :func:`stiffness_matrix`; ``kb`` is the dimensionless joint stiffness Kb.

    The x-z plane uses w = x, w' = thy (thy = dx/dz, as the paper's x-plane relative tilt
    thy - (XB - XA)/l); the y-z plane w = y, w' = s thx with s = ``model.k_sign`` (the
    paper's y-plane tilt s thx - (YB - YA)/l).  Scaling: Kbar = S K S/(m g c) with S = c for
    translations and 1 for tilts (K11 = k c/(m g), K14 = k/(m g), K44 = k/(m g c)).
    """
    sc = dm.scales
    kp = beam_plane_stiffness(dm.beam_ei, dm.span, dm.disk_pos, dm.joint_pos,
                              kb * sc.force / sc.clearance)
    s = float(dm.k_sign)
    k = np.zeros((N_DOF, N_DOF))
    for dofs, sign in (((XA, XO1, TY1, XO2, TY2, XB), (1, 1, 1, 1, 1, 1)),
                       ((YA, YO1, TX1, YO2, TX2, YB), (1, 1, s, 1, s, 1))):
        t = np.zeros((6, N_DOF))
        for r, (dof, sg) in enumerate(zip(dofs, sign)):
            t[r, dof] = sg
        k += t.T @ kp @ t
    scale = si_scale(dm)
    k = scale[:, None] * k * scale[None, :] / (sc.force * sc.clearance)
    return 0.5 * (k + k.T)


def gravity_vector(dm: DimensionlessModel) -> np.ndarray:
    """Wbar: weights in units of m g, +y down."""
    w = np.zeros(N_DOF)
    w[YA], w[YO1], w[YO2], w[YB] = dm.m_a, dm.m_disk[0], dm.m_disk[1], dm.m_b
    return w


def static_bearing_loads(dm: DimensionlessModel) -> tuple[float, float]:
    """Vertical static loads [m g] the journals A and B put on their bearings under gravity:
    the journal's own weight plus its share of the disks' (lever rule; a two-bearing shaft is
    statically determinate, so this holds whatever its stiffness).
    """
    a = [p / dm.span for p in dm.disk_pos]
    ra = dm.m_a + sum(m * (1.0 - x) for m, x in zip(dm.m_disk, a))
    rb = dm.m_b + sum(m * x for m, x in zip(dm.m_disk, a))
    return ra, rb


def loose_stiffness(dm: DimensionlessModel) -> tuple[float, float]:
    """Hold-down contact stiffness k_c [m g/c] at housings A and B (the loose one(s))."""
    on = {'a': (1.0, 0.0), 'b': (0.0, 1.0), 'both': (1.0, 1.0)}[dm.loose_bearing]
    return on[0] * dm.loose_k, on[1] * dm.loose_k


def housing_rest(dm: DimensionlessModel) -> np.ndarray:
    """Rest positions [c] of the housings (xHA, yHA, xHB, yHB): the static deflection of the
    pedestal (k_p) under the bearing load and the housing's weight.  The loose hold-down's free
    play is centred on it and its contact spring is unstressed there, so the static state is
    the same loose or tight (docs/MODEL.md 14.2).
    """
    loads = static_bearing_loads(dm)
    (ma, ka, _), (mb, kb, _) = pedestals(dm)
    return np.array([0.0, (loads[0] + ma) / ka[1], 0.0, (loads[1] + mb) / kb[1]])


def pad_pedestal(dm: DimensionlessModel, M, G, K, W):
    """The 12-DOF matrices extended by the four housing DOFs (docs/MODEL.md 14.1): housing
    mass, pedestal stiffness on the diagonal, no gyroscopic term, the housings' weight.  The
    housings couple to the rotor only through the oil film (a force in the compiled loop).
    """
    n = N_DOF_PEDESTAL
    m2, g2, k2, w2 = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n)), np.zeros(n)
    m2[:N_DOF, :N_DOF], g2[:N_DOF, :N_DOF], k2[:N_DOF, :N_DOF], w2[:N_DOF] = M, G, K, W
    for (hx, hy), (mp, kp, _) in zip(HOUSINGS, pedestals(dm)):
        m2[hx, hx] = m2[hy, hy] = mp
        k2[hx, hx], k2[hy, hy] = kp
        w2[hy] = mp
    return m2, g2, k2, w2


def pedestals(dm: DimensionlessModel) -> tuple:
    """Per housing (A, B): (mass, (k_x, k_y), (c_x, c_y)), dimensionless (docs/MODEL.md
    14.1; B's own with ``support.bearing_b.pedestal = own``, else A's).
    """
    return ((dm.ped_mass, dm.ped_k, dm.ped_c), (dm.ped_mass_b, dm.ped_k_b, dm.ped_c_b))


def full_stiffness(dm: DimensionlessModel, kb: float | None = None) -> np.ndarray:
    """Kbar of the whole model: :func:`stiffness_matrix`, padded by the pedestals' diagonal
    stiffness with ``support.model = pedestal``.
    """
    k = stiffness_matrix(dm, kb)
    if n_dof(dm) == N_DOF:
        return k
    out = np.zeros((N_DOF_PEDESTAL, N_DOF_PEDESTAL))
    out[:N_DOF, :N_DOF] = k
    for (hx, hy), (_, kp, _) in zip(HOUSINGS, pedestals(dm)):
        out[hx, hx], out[hy, hy] = kp
    return out


def si_scale(dm: DimensionlessModel) -> np.ndarray:
    """Per-DOF factor dimensionless -> SI (c for translations [m], 1 for tilts [rad]) of the
    12 rotor DOFs (the housings' are translations: c).
    """
    return np.where(TRANSLATION, dm.scales.clearance, 1.0)


@dataclass
class LinearModel:
    """The linear matrices and the scalar data of the compiled force function."""

    M: np.ndarray
    G: np.ndarray          # per unit wbar
    K: np.ndarray
    W: np.ndarray

    def eigenfrequencies(self, wbar: float = 0.0, pinned_journals: bool = False) -> np.ndarray:
        """Undamped eigenfrequencies [in units of omega_ref, i.e. critical wbar] of
        ``M q.. + wbar G q. + K q = 0``, sorted, positive imaginary parts only.

        ``pinned_journals`` removes the journal DOFs (rigid bearings; and the housings of the
        pedestal model).  Without it the four rigid-body modes give zeros.
        """
        keep = np.arange(len(self.M))
        if pinned_journals:
            keep = np.array([XO1, YO1, TX1, TY1, XO2, YO2, TX2, TY2])
        m, g, k = (a[np.ix_(keep, keep)] for a in (self.M, self.G, self.K))
        n = len(keep)
        a = np.zeros((2 * n, 2 * n))
        minv = np.linalg.inv(m)
        a[:n, n:] = np.eye(n)
        a[n:, :n] = -minv @ k
        a[n:, n:] = -wbar * minv @ g
        lam = np.linalg.eigvals(a)
        w = np.sort(np.abs(lam.imag[lam.imag >= -1e-12]))
        return w


def build_linear(dm: DimensionlessModel) -> LinearModel:
    """M, G, K, W of ``dm``: 12 x 12 on rigid supports, 16 x 16 on pedestals."""
    mats = (mass_matrix(dm), gyro_matrix(dm), stiffness_matrix(dm), gravity_vector(dm))
    if n_dof(dm) != N_DOF:
        mats = pad_pedestal(dm, *mats)
    return LinearModel(*mats)


def radius_over_clearance(params) -> float:
    """R/c, a pure ratio of two SI lengths (friction slip speed omega R in clearance units)."""
    return params['bearing.radius'] / params['bearing.clearance']


def mechanical_energy(lin: LinearModel, kr: float, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """Kinetic + strain energy [m g c] incl. the cubic joint potential KR Delta^4/4.

    ``q``, ``qdot`` (..., 12) with qdot = dq/dT.  Gyroscopic forces do no work, so with the film,
    gravity, unbalance and rub removed this is conserved.
    """
    q = np.atleast_2d(q)[:, :len(lin.M)]
    qdot = np.atleast_2d(qdot)[:, :len(lin.M)]
    ke = 0.5 * np.einsum('ni,ij,nj->n', qdot, lin.M, qdot)
    pe = 0.5 * np.einsum('ni,ij,nj->n', q, lin.K, q)
    dx = q[:, XO2] - q[:, XO1]
    dy = q[:, YO2] - q[:, YO1]
    return ke + pe + 0.25 * kr * (dx ** 4 + dy ** 4)
