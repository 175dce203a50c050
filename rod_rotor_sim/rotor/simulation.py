"""``Simulation``: the one stepping interface of the rotor (offline tools and the live node).

Formulation (docs/ROTOR.md): the state is integrated in ``T = omega_ref t`` with the constant
``omega_ref = sqrt(g/c)``; the speed ``wbar(T)`` is piecewise linear (steps and ramps) and the
shaft angle ``phi`` is integrated exactly from it, so it stays continuous through every speed
change and revolutions are counted from it.  The step is ``dT = 2 pi/(S wbar)`` at the speed at
the start of each step, so there are always about ``S`` steps per revolution.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..params import SCHEMA, ConfigError, RotorParams, to_dimensionless
from ..params.vocabulary import BEARING_LETTERS
from . import _kernels as K
from . import _kernels_ped as KP
from . import faults
from .model import DOF_NAMES, HOUSING_DOF_NAMES, JOURNALS, N_DOF, build_linear, \
    full_stiffness, housing_rest, loose_stiffness, n_dof, pedestals, radius_over_clearance, \
    si_scale

#: dimensionless step size never grows beyond that of this speed (slow-roll / stand-still)
WBAR_DT_MIN = 0.5
#: film squeeze velocity X' = X./wbar uses at least this speed (sigma F stays finite as wbar -> 0)
WBAR_FILM_MIN = 1e-3
#: |X| in clearances beyond which the state counts as diverged (bearing wall is at ~1)
DIVERGE_LIMIT = 1.0e3
#: friction regularisation: slip speed (clearances per T) below which friction fades linearly
V_SLIP = 1.0e-2
#: damping ratio of a journal on the wall spring (impact restitution < 1; Hertz-type rub models
#: use 0.05-0.3); a constant, not a SCHEMA parameter (yet)
RUB_DAMPING_RATIO = 0.2
#: step control (``_kernels.run_block``): error estimate [clearances] per sub-step above which
#: an output step is refined, and the most sub-steps per output step
SUB_TOL = 1.0e-3
SUB_MAX = 1024
#: model validity (warnings, not errors): a journal more than this many clearances past the
#: bearing wall (the penalty wall is a model of a stiff wall, not of a journal inside it) ...
WALL_FAR = 0.1
#: ... or a disk deflected from the bearing chord by more than this fraction of the span (the
#: shaft model is linear; 1e-3 span is a common design limit)
DEFLECTION_SPAN_MAX = 1.0e-3
INTEGRATOR_NCORR = {'improved-newmark': None, 'newmark': 0}


class SimulationDiverged(RuntimeError):
    """The integration left the physical range (non-finite or > DIVERGE_LIMIT clearances).

    ``time`` [s] and ``state`` (dimensionless q at the failed step) are attributes; the
    simulation stays at the last good step.
    """

    def __init__(self, message: str, time: float, state: np.ndarray):
        super().__init__(message)
        self.time = time
        self.state = state


@dataclass(frozen=True)
class ContactEvent:
    """Journal-bearing wall contact.  ``start``: values at the first step in contact; ``end``:
    the peak values of the contact that just ended.  ``station`` is 'A' or 'B'.
    """

    time: float               # s
    station: str
    eps: float                # journal eccentricity ratio
    penetration_m: float      # m beyond the wall (eps - rub.clearance_ratio) c
    normal_force_n: float     # N, wall penalty force
    kind: str = 'start'


@dataclass
class Block:
    """One ``advance()`` result.  Arrays are views into preallocated buffers: valid until the
    next ``advance()`` call (copy to keep).
    """

    t: np.ndarray             # s, (n,)
    angle: np.ndarray         # rad, continuous, (n,)
    q: np.ndarray             # m / rad, (n, 12); journals relative to their housings
    q_dimless: np.ndarray     # clearances / rad, (n, 12); likewise
    speed_rpm: np.ndarray     # rpm, (n,)
    contact: np.ndarray       # bool (n,): any journal beyond the wall
    events: list = field(default_factory=list)
    warnings: list = field(default_factory=list)   # model-validity warnings of this block
    # support.model = pedestal only (else None): the bearing housings' absolute displacement
    # [m] and velocity [m/s], columns xHA, yHA, xHB, yHB (docs/MODEL.md section 14)
    housing: np.ndarray | None = None
    housing_velocity: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.t)


def _bearing_pack(name: str, dm):
    """(model id, pack) of the bearing model for the compiled loop (``bearing.make_packed``)."""
    from ..bearing import make_packed
    opts = {}
    if name == 'paper':
        opts = {'zone': dm.paper_zone, 'n_terms': dm.n_terms}
    elif name == 'fast':
        opts = {'film': dm.film}
    try:
        return make_packed(name, dm.ld, **opts)
    except ValueError as exc:
        raise ConfigError(f'bearing model {name!r}: {exc}') from exc


class Simulation:
    """Streaming simulation of the 12-DOF rotor (16 DOFs with ``support.model = pedestal``:
    the bearing housings' x, y follow the rotor's DOFs in the state, docs/MODEL.md 14).

    ``bearing``: a model of :data:`params.BEARING_MODELS` with a compiled kernel, or ``'none'``
    (no film: conservation tests).  ``integrator``: 'improved-newmark' | 'newmark' | 'rk'.
    ``initial_state``: None (all zero: journals centred, at rest), ``'static'`` (gravity
    equilibrium at the initial speed) or ``(q, q')`` dimensionless with ``' = d/dtau``.
    ``rk_method``, ``rtol``, ``atol``: the SciPy reference (solve_ivp) settings.
    """

    def __init__(self, params: RotorParams, *, bearing: str | None = None,
                 integrator: str | None = None, steps_per_rev: int | None = None,
                 initial_state=None, rk_method: str = 'DOP853', rtol: float = 1e-10,
                 atol: float = 1e-12, event_capacity: int = 4096):
        self.params = params
        dm = to_dimensionless(params)
        self.dm = dm
        self.scales = dm.scales
        self.bearing = bearing or dm.bearing_model
        self.integrator = integrator or dm.integrator
        if self.integrator not in ('improved-newmark', 'newmark', 'rk'):
            raise ConfigError(f'integrator {self.integrator!r} is not one of '
                              "['improved-newmark', 'newmark', 'rk']")
        self.steps_per_rev = int(steps_per_rev or dm.steps_per_rev)
        SCHEMA['integration.steps_per_rev'].validate(self.steps_per_rev)
        self.rk_method, self.rtol, self.atol = rk_method, rtol, atol
        self.rk_nfev = 0      # right-hand-side evaluations of the 'rk' integrator so far
        self._mid, self._pack = _bearing_pack(self.bearing, dm)
        lin = build_linear(dm)
        self.n_dof = n_dof(dm)            # 12, or 16 on pedestals
        self.pedestal = self.n_dof > N_DOF
        self.linear = lin
        self._M, self._G, self._K, self._W = lin.M, lin.G, lin.K.copy(), lin.W
        self._minv = 1.0 / np.diag(lin.M)
        self._scale = si_scale(dm)
        par = np.zeros(K.N_PAR)
        par[K.P_SIGMA1] = dm.sigma1
        par[K.P_SIGMA_FIX] = dm.sigma(0.0) if dm.sigma_mode == 'fixed' else -1.0
        par[K.P_MO1], par[K.P_MO2] = dm.m_disk
        par[K.P_EPS_FILM] = dm.eps_film_max
        par[K.P_RUB_EPS] = dm.rub_eps
        par[K.P_KRUB] = dm.rub_stiffness
        par[K.P_MU] = dm.rub_friction
        par[K.P_RUB_C] = 2.0 * RUB_DAMPING_RATIO * math.sqrt(dm.rub_stiffness
                                                             * min(dm.m_a, dm.m_b))
        par[K.P_R_C] = radius_over_clearance(params)
        par[K.P_W_FILM_MIN] = WBAR_FILM_MIN
        par[K.P_SPR] = self.steps_per_rev
        par[K.P_GAMMA] = dm.gamma
        par[K.P_ALPHA] = dm.alpha
        ncorr = INTEGRATOR_NCORR.get(self.integrator)
        par[K.P_NCORR] = dm.corrections if ncorr is None else ncorr
        par[K.P_W_DT_MIN] = WBAR_DT_MIN
        par[K.P_DIVERGE] = DIVERGE_LIMIT
        par[K.P_VSLIP] = V_SLIP
        par[K.P_GRAV] = 1.0
        par[K.P_FILM_ON] = 0.0 if self.bearing == 'none' else 1.0
        self.force_treatment = params.values.get('integration.force_treatment', 'tangent')
        par[K.P_TANGENT] = 1.0 if self.force_treatment == 'tangent' else 0.0
        self.step_control_mode = params.values.get('integration.step_control', 'adaptive')
        par[K.P_SUB_TOL] = SUB_TOL
        # fixed: the kernel's "off" (level 0 only; above_tolerance still counts the steps)
        par[K.P_SUB_MAX] = 0.0 if self.step_control_mode == 'fixed' else SUB_MAX
        seal = params.values.get('rub.seal_clearance', 0.0)
        par[K.P_SEAL_EPS] = seal / dm.scales.clearance if seal > 0.0 else 0.0
        par[K.P_SEAL_C] = 2.0 * RUB_DAMPING_RATIO * math.sqrt(dm.rub_stiffness * min(dm.m_disk))
        par[K.P_BETA] = dm.shaft_beta
        par[K.P_JZ1], par[K.P_JZ2] = dm.j_polar
        self._par = par
        self._set_unbalance_par(dm)
        par[K.P_KR] = dm.kr
        faults.fill(par, dm, self._K[:N_DOF, :N_DOF])
        if self.pedestal:
            self._fill_support(dm)
        clock = np.zeros(K.N_CLOCK)
        clock[K.C_W] = clock[K.C_WT] = dm.wbar
        clock[K.C_DT_LAST] = -1.0
        clock[K.C_DIRTY] = 1.0
        self._clock = clock
        nd = self.n_dof
        self._q = np.zeros(nd)
        self._v = np.zeros(nd)
        self._a = np.zeros(nd)
        self._ws, self._piv, self._jac = K.workspace(nd)     # kept between blocks
        self._ev = np.zeros((event_capacity, 5))
        self._ev_kind = np.zeros(event_capacity, dtype=np.int64)
        self._ev_n = np.zeros(1, dtype=np.int64)
        self._cstate = np.zeros(2, dtype=np.int64)
        self._cpeak = np.zeros((2, 3))
        self._f = np.zeros(nd)
        self._cap = 0
        self._alloc(1)
        self.validity: dict = {}          # maxima of the last advance() (see _check_validity)
        self.validity_peak: dict = {}     # maxima since construction
        if isinstance(initial_state, str):
            if initial_state != 'static':
                raise ConfigError(f"initial_state: expected None, 'static' or (q, q'), "
                                  f'got {initial_state!r}')
            self.set_state(self.static_equilibrium(), np.zeros(nd))
        elif initial_state is not None:
            q0, qp0 = initial_state
            self.set_state(q0, qp0)

    # ------------------------------------------------------------------ buffers
    def _alloc(self, n: int) -> None:
        if n <= self._cap:
            return
        self._cap = n
        self._T = np.zeros(n)
        self._t = np.zeros(n)
        self._phi = np.zeros(n)
        self._w = np.zeros(n)
        self._rpm = np.zeros(n)
        # pedestals: _qd gets the probes' view of the 12 rotor DOFs (journals relative to
        # their housings), _hd the housings' q [m] (4) and velocity [m/s] (4), written so by
        # the kernel (Block.housing*: views), and the journals' absolute q (dimensionless)
        self._qd = np.zeros((n, N_DOF))
        self._qs = np.zeros((n, N_DOF))
        if self.pedestal:
            self._hd = np.zeros((n, 12))
        self._contact = np.zeros(n, dtype=bool)
        self._eps_work = np.zeros(n)

    # ------------------------------------------------------------------ stepping
    def advance(self, n_steps: int) -> Block:
        """Integrate ``n_steps`` steps and return them as a :class:`Block` (SI and
        dimensionless).  Raises :class:`SimulationDiverged` if the state leaves the physical
        range; the steps before it are kept in the state (not returned).
        """
        n = int(n_steps)
        if n < 0:
            raise ValueError('n_steps must be >= 0')
        self._alloc(max(n, 1))
        events: list[ContactEvent] = []
        if self.integrator == 'rk':
            self._advance_rk(n, events)
        else:
            done = 0
            while done < n:
                k, status = self._run(n - done, done, n)
                done += k
                self._collect_events(events)
                if status == K.ST_DIVERGED:
                    self._diverged(self._a.copy())
        return self._finish(n, events)

    def _run(self, m: int, lo: int, hi: int):
        """One compiled loop of ``m`` steps into the buffers' rows ``lo:hi``: (steps, status).
        One loop per support model (the rigid one is the code before the pedestals).
        """
        args = (m, self._mid, self._pack, self._M, self._minv, self._G, self._K, self._W,
                self._par, self._clock, self._q, self._v, self._a, self._ws, self._piv,
                self._jac, self._T[lo:hi], self._phi[lo:hi], self._w[lo:hi], self._qd[lo:hi])
        tail = (self._ev, self._ev_kind, self._ev_n, self._cstate, self._cpeak,
                faults.active(self._par))
        if self.pedestal:
            c = self.scales.clearance
            return KP.run_block_ped(*args, self._hd[lo:hi], c, c * self.scales.omega_ref,
                                    *tail)
        return K.run_block(*args, *tail)

    def _finish(self, n: int, events) -> Block:
        sc = self.scales
        np.multiply(self._T[:n], 1.0 / sc.omega_ref, out=self._t[:n])
        qv = self._qd[:n]                    # what the probes see (dimensionless)
        np.multiply(qv, self._scale, out=self._qs[:n])
        np.multiply(self._w[:n], sc.rpm_from_wbar(1.0), out=self._rpm[:n])
        rub = self._par[K.P_RUB_EPS]
        c = self._contact[:n]
        c[:] = False
        e = self._eps_work[:n]
        eps_max = [0.0, 0.0]
        for k, ix in enumerate((0, 10)):
            np.hypot(qv[:, ix], qv[:, ix + 1], out=e)
            c |= e > rub
            if n:
                eps_max[k] = float(e.max())
        block = Block(self._t[:n], self._phi[:n], self._qs[:n], qv, self._rpm[:n],
                      c, events, self._check_validity(n, eps_max))
        if self.pedestal:
            block.housing, block.housing_velocity = self._hd[:n, :4], self._hd[:n, 4:8]
        return block

    def _check_validity(self, n: int, eps_max) -> list:
        """Model-validity check of the last ``n`` samples: journal far past the wall, disk
        deflection beyond ``DEFLECTION_SPAN_MAX`` of the span.  Updates :attr:`validity` and
        :attr:`validity_peak`; returns the warnings (strings with the values).
        """
        if not n:
            return []
        qd = self._qd[:n]
        dm = self.dm
        c_m = self.scales.clearance
        defl = [0.0, 0.0]
        jxa, jya, jxb, jyb = qd[:, 0], qd[:, 1], qd[:, 10], qd[:, 11]
        if self.pedestal:        # the chord through the journals where they are (absolute)
            jxa, jya, jxb, jyb = (self._hd[:n, k] for k in range(8, 12))
        for j, (xo, yo) in enumerate(((2, 3), (6, 7))):
            a = dm.disk_pos[j] / dm.span
            ux = qd[:, xo] - (1.0 - a) * jxa - a * jxb
            uy = qd[:, yo] - (1.0 - a) * jya - a * jyb
            defl[j] = float(np.sqrt(np.max(ux * ux + uy * uy))) * c_m
        rub = self._par[K.P_RUB_EPS]
        v = {'journal_eps_max': max(eps_max), 'disk_deflection_max_m': max(defl),
             'deflection_span_ratio': max(defl) / dm.span}
        self.validity = v
        pk = self.validity_peak
        for k in v:
            pk[k] = max(pk.get(k, 0.0), v[k])
        out = []
        for st, e in zip(BEARING_LETTERS, eps_max):
            if e > rub + WALL_FAR:
                out.append(f'journal {st} at eps = {e:.3f}, {e - rub:.3f} c past the bearing '
                           f'wall (the rub model holds to ~{WALL_FAR:g} c): outside the model')
        if v['deflection_span_ratio'] > DEFLECTION_SPAN_MAX:
            j = int(defl[1] > defl[0])
            out.append(f'disk {j + 1} deflected {defl[j] * 1e3:.3g} mm from the bearing chord = '
                       f'{100 * defl[j] / dm.span:.3g} % of the span (linear shaft model valid '
                       f'to ~{100 * DEFLECTION_SPAN_MAX:g} %): outside the model')
        return out

    def _collect_events(self, events: list) -> None:
        sc = self.scales
        for k in range(int(self._ev_n[0])):
            T, s, eps, pen, fn = self._ev[k]
            events.append(ContactEvent(float(T) / sc.omega_ref, BEARING_LETTERS[int(s)],
                                       float(eps),
                                       float(pen) * sc.clearance, float(fn) * sc.force,
                                       'start' if self._ev_kind[k] == 0 else 'end'))
        self._ev_n[0] = 0

    def _diverged(self, q_bad: np.ndarray):
        t = self._clock[K.C_T] / self.scales.omega_ref
        labels = DOF_NAMES + HOUSING_DOF_NAMES
        names = ', '.join(f'{nm}={val:.4g}' for nm, val in zip(labels, q_bad))
        raise SimulationDiverged(
            f'simulation diverged at t = {t:.6g} s (revolution {self.revolutions:.2f}, '
            f'{self.speed_rpm:.1f} rpm, {self.integrator}, {self.bearing}): dimensionless '
            f'state [{names}] is non-finite or beyond {DIVERGE_LIMIT:g} clearances', t, q_bad)

    def _advance_rk(self, n: int, events: list) -> None:
        from scipy.integrate import solve_ivp
        clock, par = self._clock, self._par
        nd = self.n_dof
        # the step grid and the speed/angle profile follow the same rules as the Newmark loop
        T0, phi0, w0 = clock[K.C_T], clock[K.C_PHI], clock[K.C_W]
        wt, rate = clock[K.C_WT], clock[K.C_RATE]
        Tg, phig, wg = self._T[:n], self._phi[:n], self._w[:n]
        T, phi, w = T0, phi0, w0
        for i in range(n):
            dt = K.step_size(w, par)
            w, dphi, _ = K.speed_profile(w, wt, rate, dt)
            T += dt
            phi += dphi
            Tg[i], phig[i], wg[i] = T, phi, w
        sg = 0.0 if (rate == 0.0 or w0 == wt) else math.copysign(1.0, wt - w0)
        t_reach = abs(wt - w0) / rate if sg else 0.0

        def profile(Tq):
            s = Tq - T0
            if sg and s < t_reach:
                return w0 + sg * rate * s, sg * rate, phi0 + w0 * s + 0.5 * sg * rate * s * s
            if sg:
                return wt, 0.0, (phi0 + w0 * t_reach + 0.5 * sg * rate * t_reach ** 2
                                 + wt * (s - t_reach))
            return wt, 0.0, phi0 + wt * s

        f, dy = self._f, np.zeros(2 * nd)
        mid, pack = self._mid, self._pack
        minv, G, Km, W = self._minv, self._G, self._K, self._W

        def fun(Tq, y):
            wq, wd, ph = profile(Tq)
            out = np.empty(2 * nd)
            KP.rhs(y, wq, wd, ph, mid, pack, minv, G, Km, W, par, f, out)
            return out

        if n == 0:
            return
        y0 = np.concatenate([self._q, self._v])
        sol = solve_ivp(fun, (T0, Tg[-1]), y0, method=self.rk_method, t_eval=Tg,
                        rtol=self.rtol, atol=self.atol)
        self.rk_nfev += int(sol.nfev)
        ok = sol.status == 0 and sol.y.shape[1] == n and np.all(np.isfinite(sol.y))
        if ok:
            ok = np.max(np.abs(sol.y[:nd])) < DIVERGE_LIMIT
        if not ok:
            bad = sol.y[:nd, -1] if sol.y.size else self._q
            self._diverged(np.array(bad))
        self._qd[:n] = sol.y[:N_DOF].T
        if self.pedestal:                     # as run_block_ped writes them (see _alloc)
            self._hd[:n, :4] = sol.y[N_DOF:nd].T
            self._hd[:n, 4:8] = sol.y[nd + N_DOF:].T
            self._hd[:n, 8:] = sol.y[[0, 1, 10, 11]].T
            for k, (jx, jy) in enumerate(JOURNALS):
                self._qd[:n, jx] -= self._hd[:n, 2 * k]
                self._qd[:n, jy] -= self._hd[:n, 2 * k + 1]
            c = self.scales.clearance              # in SI, as the kernel writes them
            self._hd[:n, :4] *= c
            self._hd[:n, 4:8] *= c * self.scales.omega_ref
        self._q[:] = sol.y[:nd, -1]
        self._v[:] = sol.y[nd:, -1]
        clock[K.C_T], clock[K.C_PHI], clock[K.C_W] = Tg[-1], phig[-1], wg[-1]
        clock[K.C_WDOT] = profile(Tg[-1])[1]
        KP.rhs(np.ascontiguousarray(sol.y[:, -1]), wg[-1], clock[K.C_WDOT], phig[-1], mid,
               pack, minv, G, Km, W, par, f, dy)
        self._a[:] = dy[nd:]
        # contact events from the samples (the adaptive steps in between are not inspected)
        for i in range(n):
            K._track_contacts(np.ascontiguousarray(sol.y[:nd, i]), Tg[i], par, self._ev,
                              self._ev_kind, self._ev_n, self._cstate, self._cpeak)
            if self._ev_n[0] >= self._ev.shape[0] - 2:
                self._collect_events(events)
        self._collect_events(events)

    # ------------------------------------------------------------------ runtime changes
    def set_speed_rpm(self, rpm: float, ramp_rpm_per_s: float = 0.0) -> None:
        """Step (``ramp_rpm_per_s = 0``) or linear ramp to ``rpm``; state and angle continuous."""
        rpm = SCHEMA['speed_rpm'].validate(rpm)
        ramp = SCHEMA['speed_ramp_rpm_per_s'].validate(ramp_rpm_per_s)
        sc = self.scales
        wt = sc.wbar_from_rpm(rpm)
        c = self._clock
        c[K.C_WT] = wt
        if ramp == 0.0:
            c[K.C_W] = wt
            c[K.C_RATE] = 0.0
            c[K.C_WDOT] = 0.0
            c[K.C_DIRTY] = 1.0        # unbalance force jumps: q.. from the equation
        else:
            c[K.C_RATE] = sc.wbar_from_rpm(ramp) / sc.omega_ref    # d wbar/dT
        self.params = self.params.with_updates({'speed_rpm': rpm})

    def set_contact(self, kb_si: float | None = None, kr_si: float | None = None) -> None:
        """Change the joint's kb [N/m] and/or kr [N/m^3] from the next step on."""
        upd = {}
        if kb_si is not None:
            upd['contact.kb'] = kb_si
        if kr_si is not None:
            upd['contact.kr'] = kr_si
        if not upd:
            return
        self.params = self.params.with_updates(upd)
        dm = to_dimensionless(self.params)     # honours rotor_type / integral_reading
        self._K[:] = full_stiffness(dm, kb=dm.kb)
        self._par[K.P_KR] = dm.kr
        faults.fill_bow(self._par, dm, self._K[:N_DOF, :N_DOF])      # both act through K
        faults.fill_breathing(self._par, dm, self._K[:N_DOF, :N_DOF])
        self._clock[K.C_DIRTY] = 1.0

    def set_unbalance(self, disk: int, eccentricity_m: float | None = None,
                      phase_deg: float | None = None) -> None:
        """Change disk ``disk`` (1 or 2) unbalance: eccentricity [m], phase [deg]."""
        if disk not in (1, 2):
            raise ConfigError(f'disk must be 1 or 2, got {disk!r}')
        upd = {}
        if eccentricity_m is not None:
            upd[f'unbalance.disk_{disk}.eccentricity'] = eccentricity_m
        if phase_deg is not None:
            upd[f'unbalance.disk_{disk}.phase_deg'] = phase_deg
        if not upd:
            return
        self.params = self.params.with_updates(upd)
        self._set_unbalance_par(to_dimensionless(self.params))
        self._clock[K.C_DIRTY] = 1.0

    def _update(self, prefix: str, values: dict) -> object:
        """Validated ``prefix.name = value`` updates (None values skipped); the new model."""
        upd = {f'{prefix}.{k}': v for k, v in values.items() if v is not None}
        if not upd:
            return None
        self.params = self.params.with_updates(upd)
        self._clock[K.C_DIRTY] = 1.0
        return to_dimensionless(self.params)

    def set_bow(self, disk: int, magnitude_m: float | None = None,
                angle_deg: float | None = None) -> None:
        """Change the shaft bow at disk ``disk`` (1 or 2): magnitude [m] off the bearing
        centre line, angle [deg] from the notch (docs/MODEL.md 13.1); 0 m = straight.
        """
        if disk not in (1, 2):
            raise ConfigError(f'disk must be 1 or 2, got {disk!r}')
        dm = self._update(f'bow.disk_{disk}', {'magnitude': magnitude_m, 'angle_deg': angle_deg})
        if dm is not None:
            faults.fill_bow(self._par, dm, self._K[:N_DOF, :N_DOF])

    def set_misalignment(self, offset_x: float | None = None, offset_y: float | None = None,
                         angle_x: float | None = None, angle_y: float | None = None,
                         coupling_stiffness: float | None = None,
                         coupling_bending_stiffness: float | None = None,
                         stiffness_ratio: float | None = None,
                         coupling_angle_deg: float | None = None) -> None:
        """Change the drive-end coupling (docs/MODEL.md 13.2): driver offsets [m], slopes
        [rad], radial [N/m] and bending [N m/rad] stiffness, anisotropy [-], stiff-axis angle
        [deg].  Arguments left None keep their value.
        """
        dm = self._update('misalignment', {
            'offset_x': offset_x, 'offset_y': offset_y, 'angle_x': angle_x, 'angle_y': angle_y,
            'coupling_stiffness': coupling_stiffness,
            'coupling_bending_stiffness': coupling_bending_stiffness,
            'stiffness_ratio': stiffness_ratio, 'coupling_angle_deg': coupling_angle_deg})
        if dm is not None:
            faults.fill_misalignment(self._par, dm)

    def set_breathing(self, model: str | None = None, stiffness_loss: float | None = None,
                      angle_deg: float | None = None) -> None:
        """Change the breathing joint / crack (docs/MODEL.md 13.3): model none | open |
        cosine | switching, stiffness loss in the weak direction [-], its angle [deg].
        """
        dm = self._update('breathing', {'model': model, 'stiffness_loss': stiffness_loss,
                                        'angle_deg': angle_deg})
        if dm is not None:
            faults.fill_breathing(self._par, dm, self._K[:N_DOF, :N_DOF])

    def set_looseness(self, gap_m: float | None = None,
                      stiffness_n_per_m: float | None = None) -> None:
        """Change the loose hold-down (docs/MODEL.md 14.2): free play [m] about the housing's
        rest position, hold-down contact stiffness [N/m].  The values are kept on rigid
        supports too, where they act only once ``support.model = pedestal``.
        """
        dm = self._update('support', {'looseness_gap': gap_m,
                                      'looseness_stiffness': stiffness_n_per_m})
        if dm is not None and self.pedestal:
            self._fill_support(dm)

    def _fill_support(self, dm) -> None:
        """The pedestal slots of the compiled parameter vector (docs/MODEL.md 14)."""
        par = self._par
        (_, _, ca), (_, _, cb) = pedestals(dm)
        par[K.P_PED_C:K.P_PED_C + 4] = (*ca, *cb)
        kc = loose_stiffness(dm)
        par[K.P_LOOSE_ON] = 1.0 if max(kc) > 0.0 else 0.0
        par[K.P_LOOSE_GAP] = dm.loose_gap
        par[K.P_LOOSE_K], par[K.P_LOOSE_K + 1] = kc
        par[K.P_PED_REST:K.P_PED_REST + 4] = housing_rest(dm)

    def set_fault_parameter(self, name: str, value) -> bool:
        """Route one runtime fault parameter (a ``bow.*``, ``misalignment.*``,
        ``breathing.*`` or ``support.looseness_*`` SCHEMA name, SI) to its setter; False if
        ``name`` is not one.
        """
        if name in ('support.looseness_gap', 'support.looseness_stiffness'):
            self.set_looseness(**{('gap_m' if name.endswith('gap')
                                   else 'stiffness_n_per_m'): value})
            return True
        head, _, rest = name.partition('.')
        if head == 'bow':
            disk, _, key = rest.partition('.')
            if disk in ('disk_1', 'disk_2') and key in ('magnitude', 'angle_deg'):
                self.set_bow(int(disk[-1]), **{('magnitude_m' if key == 'magnitude'
                                                else key): value})
                return True
        elif head in ('misalignment', 'breathing') and name in SCHEMA:
            (self.set_misalignment if head == 'misalignment' else self.set_breathing)(
                **{rest: value})
            return True
        return False

    def _set_unbalance_par(self, dm) -> None:
        self._par[K.P_ECC1], self._par[K.P_ECC2] = dm.ecc
        self._par[K.P_PH1], self._par[K.P_PH2] = dm.phase

    def set_state(self, q, q_prime) -> None:
        """Set the dimensionless state: q [clearances / rad] and q' = dq/dtau."""
        q = np.asarray(q, dtype=float).reshape(self.n_dof)
        qp = np.asarray(q_prime, dtype=float).reshape(self.n_dof)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qp))):
            raise ValueError('state must be finite')
        self._q[:] = q
        self._v[:] = qp * self._wbar_eff()
        self._clock[K.C_DIRTY] = 1.0

    def set_state_T(self, q, q_dot) -> None:
        """Set the state in the integrator's own variables: q and dq/dT (T = omega_ref t), so
        that the physical velocity does not depend on the speed (``state_T``).
        """
        q = np.asarray(q, dtype=float).reshape(self.n_dof)
        qt = np.asarray(q_dot, dtype=float).reshape(self.n_dof)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qt))):
            raise ValueError('state must be finite')
        self._q[:] = q
        self._v[:] = qt
        self._clock[K.C_DIRTY] = 1.0

    def static_equilibrium(self) -> np.ndarray:
        """Gravity equilibrium q (no unbalance, q' = 0) at the current speed, by Newton on the
        compiled force; raises ``RuntimeError`` if it does not converge.
        """
        from scipy.optimize import root
        par = faults.static_off(self._par)
        par[K.P_ECC1] = par[K.P_ECC2] = 0.0
        w = self._clock[K.C_W]
        nd = self.n_dof
        zero = np.zeros(nd)
        f = np.zeros(nd)
        # the support model's own force (what KP.force dispatches to): the generic one would also
        # compile the other model's (a cold start's serial chain, docs/ROTOR.md "Cold start")
        force = KP._force_ped if self.pedestal else K._force_rigid

        def res(q):
            force(q, zero, w, 0.0, 0.0, self._mid, self._pack, self._W, par, f,
                  faults.active(par))
            return f - self._K @ q

        # start: journals at eps = 0.3 below centre, disks sagging on the pinned shaft
        q0 = np.zeros(nd)
        q0[1] = q0[11] = 0.3
        jr = [0, 1, 10, 11]
        if self.pedestal:      # housings at their rest, the journals 0.3 c below their centre
            q0[N_DOF:] = par[K.P_PED_REST:K.P_PED_REST + 4]
            q0[1] += q0[N_DOF + 1]
            q0[11] += q0[N_DOF + 3]
            jr += list(range(N_DOF, nd))
        dr = [i for i in range(nd) if i not in jr]
        kdd = self._K[np.ix_(dr, dr)]
        q0[dr] = np.linalg.solve(kdd, self._W[dr] - self._K[np.ix_(dr, jr)] @ q0[jr])

        def bad(sol):
            return not sol.success or np.max(np.abs(res(sol.x))) > 1e-8

        def solve(q0):
            sol = root(res, q0, method='hybr', tol=1e-13)
            if bad(sol) and par[K.P_MIS_ON]:
                # a large coupling preload: continuation from the aligned rotor, offsets in
                # steps
                mis = par[K.P_MIS_DX:K.P_MIS_AY + 1].copy()
                q = q0
                for lam in (0.0, 0.25, 0.5, 0.75, 1.0):
                    par[K.P_MIS_DX:K.P_MIS_AY + 1] = lam * mis
                    sol = root(res, q, method='hybr', tol=1e-13)
                    q = sol.x
            return sol

        sol = solve(q0)
        if bad(sol) and par[K.P_LOOSE_ON] and par[K.P_LOOSE_GAP] > 0.0:
            # the loose hold-down's dead band has kinks at +-gap that can stall the solver:
            # from the tight hold-down's equilibrium (gap 0: a linear spring), the free play
            # opened in steps (a housing the coupling or the load pushes off its rest meets
            # the hold-down, MODEL.md 14.2)
            gap = par[K.P_LOOSE_GAP]
            q = q0
            for lam in (0.0, 0.25, 0.5, 0.75, 1.0):
                par[K.P_LOOSE_GAP] = lam * gap
                sol = solve(q)
                q = sol.x
        if bad(sol):
            raise RuntimeError(f'static equilibrium not found: {sol.message}')
        return sol.x

    # ------------------------------------------------------------------ properties
    def _wbar_eff(self) -> float:
        return max(self._clock[K.C_W], WBAR_FILM_MIN)

    @property
    def time(self) -> float:
        """Simulation time [s]."""
        return self._clock[K.C_T] / self.scales.omega_ref

    @property
    def angle(self) -> float:
        """Shaft angle [rad], continuous (unwrapped)."""
        return float(self._clock[K.C_PHI])

    @property
    def revolutions(self) -> float:
        """Revolutions turned, from the angle."""
        return self.angle / (2.0 * math.pi)

    @property
    def speed_rpm(self) -> float:
        return self.scales.rpm_from_wbar(self._clock[K.C_W])

    @property
    def wbar(self) -> float:
        """Current dimensionless speed omega sqrt(c/g)."""
        return float(self._clock[K.C_W])

    @property
    def state(self):
        """(q, q') dimensionless copies, q' = dq/dtau at the current speed."""
        return self._q.copy(), self._v / self._wbar_eff()

    @property
    def state_T(self):
        """(q, dq/dT, d2q/dT2) copies, T = omega_ref t (the integrator's own variables)."""
        return self._q.copy(), self._v.copy(), self._a.copy()

    @property
    def dt(self) -> float:
        """Physical length [s] of the next step."""
        return K.step_size(self._clock[K.C_W], self._par) / self.scales.omega_ref

    @property
    def step_control(self) -> dict:
        """What the step control did so far (``_kernels.run_block``): ``level`` (0 = plain
        steps now), ``refined_steps`` (output steps split into sub-steps), ``rejected``
        (attempts thrown away and retried finer), ``peak_substeps`` (most sub-steps of one
        output step), ``tangent_fallback_steps`` (explicit treatment: steps that needed the
        tangent one), ``above_tolerance`` (accepted above the tolerance at the finest level).
        """
        c = self._clock
        return {'level': int(c[K.C_SUB_M]), 'refined_steps': int(c[K.C_SUB_STEPS]),
                'rejected': int(c[K.C_SUB_REJ]), 'peak_substeps': int(max(c[K.C_SUB_PEAK], 1)),
                'tangent_fallback_steps': int(c[K.C_SUB_TANGENT]),
                'above_tolerance': int(c[K.C_SUB_MISS])}

    @property
    def in_contact(self) -> tuple[bool, bool]:
        return bool(self._cstate[0]), bool(self._cstate[1])

    def set_gravity_enabled(self, on: bool) -> None:
        """Test hook: switch the weight off/on (conservation tests)."""
        self._par[K.P_GRAV] = 1.0 if on else 0.0
        self._clock[K.C_DIRTY] = 1.0
