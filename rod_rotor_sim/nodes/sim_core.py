"""The simulator node's work without ROS: :class:`SimulatorCore`.

One class holds everything ``rotor_simulator`` computes between two publishes -- the rotor core
(:class:`rod_rotor_sim.rotor.Simulation`) with its self-healing retries and reset, the publish
grid (cubic resampling), the probe model, the keyphasor, the waveform blocks, the contact and
model-validity bookkeeping, runtime parameter changes and the diagnostic statuses -- so that the
live node (``nodes/simulator.py``, wall-clock paced, DDS) and the offline scenario back-end
(``scenario/offline.py``, simulation time only, MCAP) produce the same samples from the same
parameters.  No rclpy and no message types here: the callers encode what :meth:`advance` returns.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from rod_rotor_sim.nodes.probes import ProbePair
from rod_rotor_sim.nodes.timing import KeyphasorDetector, Resampler, WaveformResampler
from rod_rotor_sim.params import SCHEMA, ConfigError, RotorParams
from rod_rotor_sim.params.vocabulary import (BEARING_STATIONS, DISPLACEMENT_STATIONS, DOF_NAMES,
                                             STATION_OF_BEARING, SWING_STATIONS)

WAVEFORM_SAMPLES_PER_REV = 256  # waveform samples per revolution, whatever the step
SPEED_RATE_HZ = 50.0           # rate of the `speed` topic (simulation time)
RETRY_FACTORS = (2, 4)         # steps-per-revolution multipliers tried after a divergence
RETRY_HOLD_S = 2.0             # simulation seconds a finer retry step is kept before going back
RESET_TRIAL_REVS = 1.0         # revolutions a reset state must survive (else: static equilibrium)
# station -> (column of x in q, column of y), in topic order
DISPLACEMENT = [(s, ix, iy) for s, (ix, iy) in DISPLACEMENT_STATIONS.items()]
SWING = [(s, ix, iy) for s, (ix, iy) in SWING_STATIONS.items()]
BEARINGS = [(s, ix, iy) for s, (ix, iy) in BEARING_STATIONS.items()]
WAVEFORM_FIELDS = ['t', 'angle', 'speed_rpm'] + list(DOF_NAMES) + ['contact']
# diagnostic_msgs/DiagnosticStatus levels (the byte values), without importing the message
OK, WARN, ERROR, STALE = 0, 1, 2, 3
# columns of the publish-grid array ``Output.grid``: the 12 DOFs, the shaft angle, the speed;
# support.model = pedestal: then the housings' velocities (xHA, yHA, xHB, yHB) [m/s]
GRID_ANGLE, GRID_RPM, GRID_HOUSING = 12, 13, 14
# the waveform resampler's columns (angle, speed, the 12 DOFs) in the grid samples' layout
_WAVE_FROM_GRID = np.array([GRID_ANGLE, GRID_RPM, *range(GRID_ANGLE)])


@dataclass
class Status:
    """One diagnostic status without ROS: ``name`` is what follows ``<node>: `` in the
    DiagnosticStatus name, ``level`` one of OK/WARN/ERROR/STALE, ``values`` a flat mapping.
    """

    name: str
    level: int
    message: str
    values: dict = field(default_factory=dict)


@dataclass
class Output:
    """What one :meth:`SimulatorCore.advance` produced (times are simulation time [s]).

    ``t_grid`` (m,) publish-grid times; ``grid`` (m, 14) the 12 DOFs [m, rad], the shaft angle
    [rad] and the speed [rpm] at them (m, 18 with pedestals: + the housings' velocities
    [m/s]); ``volts`` per bearing the X, Y probe voltages [V] (m,);
    ``speed_rows`` indices into the grid where a ``speed`` sample is due; ``keyphasors``
    (time, revolution number); ``waveform`` complete waveform blocks, each (n, 16) in
    :data:`WAVEFORM_FIELDS` order; ``t_end`` the simulation time reached; ``new_events`` True
    when a contact or model-validity change asks for an immediate diagnostic.
    """

    t_grid: np.ndarray
    grid: np.ndarray
    volts: dict
    speed_rows: np.ndarray
    keyphasors: list
    waveform: list
    t_end: float
    new_events: bool = False


class SimulatorCore:
    """The simulator without ROS.  ``values``: every simulator parameter (the names of
    ``nodes/ros_params.simulator_specs()``: rotor SCHEMA + node settings), validated.
    ``log(level, text)`` receives what the node logs (level ``'info'``/``'warning'``/
    ``'error'``).
    """

    def __init__(self, values: dict, log: Callable[[str, str], None] | None = None, *,
                 static_q=False):
        from rod_rotor_sim.rotor import Simulation, SimulationDiverged
        self._Simulation, self._Diverged = Simulation, SimulationDiverged
        self.values = dict(values)
        self.log = log or (lambda level, text: None)
        self.params = RotorParams.from_mapping({k: self.values[k] for k in SCHEMA})
        if static_q is not False:  # computed elsewhere (static_equilibrium): the same start
            self.sim = self._make_sim(None if static_q is None
                                      else (static_q, np.zeros(len(static_q))))
        else:
            try:                   # start at the gravity equilibrium: no drop transient
                self.sim = self._make_sim('static')
            except RuntimeError:
                self.sim = self._make_sim(None)
        self._t_offset = 0.0          # simulation time of the core's t = 0 (moves on reset)
        self._a_offset = 0.0          # shaft angle of the core's angle = 0
        self._last_good = (self.sim.state_T[:2], 0.0, 0.0)
        self.paused_reason = ''
        self._spr_factor = 1           # > 1 while a retry's finer step is held
        self._fine_until = 0.0         # simulation time [s] until which it is held
        self.retries = 0               # successful automatic retries
        self.last_recovery = ''        # what the last retry / reset did
        self.validity: list[str] = []  # model-validity warnings of the last block
        self._validity_warned: set = set()
        self.probes = {s: ProbePair.from_params(self.values, seed_offset=i)
                       for i, (s, _, _) in enumerate(BEARINGS)}
        self.resampler = Resampler(self.values['publish_rate_hz'], 0.0)
        self.keyphasor = KeyphasorDetector(math.radians(self.values['keyphasor.mark_deg']))
        self._speed_every = max(1, round(self.values['publish_rate_hz'] / SPEED_RATE_HZ))
        self._grid_count = 0
        self.block_samples = self.values['waveform.block_samples'] or WAVEFORM_SAMPLES_PER_REV
        self.wave = WaveformResampler(WAVEFORM_SAMPLES_PER_REV, self.sim.steps_per_rev)
        self._wave_rows: list[np.ndarray] = []
        self._wave_n = 0               # rows of the block in progress (held or missing)
        self._wave_missing = 0         # of them, the first ones not computed (advance)
        self.in_contact = False
        self.contact_events = 0
        self.last_contact: dict | None = None
        self.published = 0             # publish-grid samples produced

    @staticmethod
    def static_equilibrium(values: dict):
        """The dimensionless gravity equilibrium q (n_dof,) a core with these ``values`` starts
        from, or None where there is none (the core then starts centred): what
        ``SimulatorCore(values)`` computes itself, for ``SimulatorCore(values, static_q=q)``
        elsewhere (the offline engine has its analyzer child compute it while it loads the
        step's kernels: SciPy's optimize and the force's kernel are that child's imports).
        """
        from rod_rotor_sim.rotor import Simulation
        params = RotorParams.from_mapping({k: values[k] for k in SCHEMA})
        sim = Simulation(params, steps_per_rev=values['integration.steps_per_rev'])
        try:
            return sim.static_equilibrium()
        except RuntimeError:
            return None

    @staticmethod
    def warm_step(values: dict) -> None:
        """Load (or compile) the step's kernels with one step of a throwaway rotor with these
        ``values`` (journals centred), so that a core's first :meth:`advance` does not wait
        for them (the offline engine, before its child is forked: numba's first load in a
        process, ~0.35 s of setting up its registries, is then the child's too).
        """
        from rod_rotor_sim.rotor import Simulation, SimulationDiverged
        params = RotorParams.from_mapping({k: values[k] for k in SCHEMA})
        try:
            Simulation(params, steps_per_rev=values['integration.steps_per_rev']).advance(1)
        except (SimulationDiverged, ValueError):
            pass

    # ------------------------------------------------------------------ core
    def _make_sim(self, initial_state, spr_factor: int = 1):
        return self._Simulation(self.params,
                                steps_per_rev=self.values['integration.steps_per_rev']
                                * spr_factor, initial_state=initial_state)

    def _sim_from(self, state_T, t_abs: float, a_abs: float, spr_factor: int = 1):
        """A new core at the current parameters, started from ``state_T`` = (q, dq/dT) at
        absolute time ``t_abs`` and angle ``a_abs``: returns (sim, t_offset, a_offset).
        """
        sim = self._make_sim(None, spr_factor)
        sim.set_state_T(*state_T)
        return sim, t_abs - sim.time, a_abs - sim.angle

    def _adopt(self, sim, t_off: float, a_off: float, spr_factor: int) -> None:
        self.sim, self._t_offset, self._a_offset = sim, t_off, a_off
        self._spr_factor = spr_factor
        self.wave.set_steps_per_rev(sim.steps_per_rev)

    @property
    def sim_time(self) -> float:
        """Simulation time [s] reached (continuous across retries and resets)."""
        return self._t_offset + self.sim.time

    @property
    def revolutions(self) -> float:
        return (self._a_offset + self.sim.angle) / (2 * math.pi)

    @property
    def spr_factor(self) -> int:
        return self._spr_factor

    def steps_until(self, t_target: float) -> int:
        """Integration steps to reach simulation time ``t_target`` [s] (0 at rest)."""
        dt = self.sim.dt
        if not dt > 0.0:           # shaft at rest: the core cannot step by revolutions
            return 0
        return max(0, math.ceil((t_target - self.sim_time) / dt - 1e-9))

    def advance(self, n: int, waveform: bool = True) -> Output | None:
        """Integrate ``n`` steps and derive every published quantity; None while paused after
        a divergence that the retries could not heal (see :meth:`reset`).  ``waveform``
        False (the live node while nobody subscribes to it): the waveform samples are only
        counted, not computed; the block in progress then is not handed out, the next ones
        are, with the rows and boundaries they have when computed throughout.
        """
        if self.paused_reason or n <= 0:
            return None
        if self._spr_factor > 1 and self.sim_time >= self._fine_until:
            self._coarsen()
        good = (self.sim.state_T[:2], self.sim_time, self._a_offset + self.sim.angle)
        try:
            block = self.sim.advance(n)
        except self._Diverged as exc:
            block = self._retry(good, n, str(exc))
            if block is None:
                return None
        self._last_good = good
        return self._derive(block, waveform)

    def _retry(self, good, n: int, message: str):
        """Self-healing: integrate the failed span again from the last good state with finer
        steps.  Returns the block, or None after pausing.
        """
        state, t_abs, a_abs = good
        for k in RETRY_FACTORS:
            f = self._spr_factor * k
            try:
                sim, t_off, a_off = self._sim_from(state, t_abs, a_abs, f)
                block = sim.advance(n * k)
            except (self._Diverged, ValueError, ConfigError):
                continue
            self._adopt(sim, t_off, a_off, f)
            self._fine_until = self.sim_time + RETRY_HOLD_S
            self.retries += 1
            self.last_recovery = (f'retried from t = {t_abs:.6f} s with {f}x the steps per '
                                  f'revolution (after: {message})')
            self.log('warning', f'simulation diverged; {self.last_recovery}')
            return block
        self._last_good = good
        self.paused_reason = message
        self.log('error', f'simulation diverged, integration paused: {message} '
                          '(fix the parameters, then call reset)')
        return None

    def _coarsen(self) -> None:
        """Back to the configured step once a retry's finer step has been held long enough."""
        try:
            sim, t_off, a_off = self._sim_from(self.sim.state_T[:2], self.sim_time,
                                               self._a_offset + self.sim.angle, 1)
        except (ValueError, ConfigError):
            return
        self._adopt(sim, t_off, a_off, 1)

    def reset(self) -> tuple[bool, str]:
        """Resume: from the last good state with the current parameters if a trial revolution
        from it runs; else from the static equilibrium at the current speed (else centred).
        Returns (success, what was done).
        """
        if self.paused_reason:
            state, t_abs, a_abs = self._last_good
        else:
            state, t_abs, a_abs = (self.sim.state_T[:2], self.sim_time,
                                   self._a_offset + self.sim.angle)
        how = None
        why = ''
        try:
            sim, t_off, a_off = self._sim_from(state, t_abs, a_abs)
            trial, _, _ = self._sim_from(state, t_abs, a_abs)
            trial.advance(max(1, int(RESET_TRIAL_REVS * trial.steps_per_rev)))
            how = f'from the last good state at t = {t_abs:.6f} s with the current parameters'
        except (ConfigError, ValueError, self._Diverged) as exc:
            why = f'; the last good state does not run with them ({exc})'
        if how is None:
            try:
                try:
                    sim = self._make_sim('static')
                    how = (f'from the static equilibrium at {self.values["speed_rpm"]:g} rpm'
                           + why)
                except RuntimeError:
                    sim = self._make_sim(None)
                    how = ('from the centred journals at rest (no static equilibrium at '
                           f'{self.values["speed_rpm"]:g} rpm)' + why)
                t_off, a_off = t_abs - sim.time, a_abs - sim.angle
            except (ConfigError, ValueError) as exc:
                return False, f'reset failed: {exc}'
        self._adopt(sim, t_off, a_off, 1)
        was = self.paused_reason
        self.paused_reason = ''
        self.last_recovery = 'reset ' + how
        return True, 'restarted ' + how + (f' (was: {was})' if was else '')

    # ------------------------------------------------------------------ derived quantities
    def _derive(self, block, waveform: bool = True) -> Output:
        t = np.asarray(block.t, dtype=float) + self._t_offset
        angle = np.asarray(block.angle, dtype=float) + self._a_offset
        q = np.asarray(block.q, dtype=float)
        rpm = np.asarray(block.speed_rpm, dtype=float)
        self.in_contact = bool(block.contact[-1]) if len(block.t) else self.in_contact
        new_events = self._note_contact(block.events) if block.events else False
        new_events = self._note_validity(getattr(block, 'warnings', [])) or new_events

        # per-sample topics on the publish grid
        hv = getattr(block, 'housing_velocity', None)     # pedestals only
        samples = np.empty((len(t), GRID_HOUSING + (0 if hv is None else hv.shape[1])))
        samples[:, :GRID_ANGLE] = q
        samples[:, GRID_ANGLE] = angle
        samples[:, GRID_RPM] = rpm
        if hv is not None:
            samples[:, GRID_HOUSING:] = hv
        tg, yg = self.resampler.push(t, samples)
        dt = 1.0 / self.values['publish_rate_hz']
        # the voltages are computed whoever listens: the probes' noise and glitch sequence
        # does not depend on subscribers
        volts = {s: self.probes[s].voltages(yg[:, ix], yg[:, iy], yg[:, GRID_ANGLE], dt)
                 for s, ix, iy in BEARINGS} if len(tg) else {}
        # the grid rows whose running index is a multiple of _speed_every
        speed_rows = np.arange(-self._grid_count % self._speed_every, len(tg), self._speed_every)
        self._grid_count += len(tg)
        self.published += len(tg)

        keys = self.keyphasor.push(t, angle)

        # waveform: WAVEFORM_SAMPLES_PER_REV samples per revolution (cubic from the steps);
        # contact from the interpolated journals, as the core flags its own samples
        blocks = []
        m = self.block_samples
        if not waveform:
            # counted only: rows of the block in progress are missing, whole blocks vanish
            skipped = self.wave.skip(t, samples[:, _WAVE_FROM_GRID])
            self._wave_n = (self._wave_n + skipped) % m
            self._wave_missing = self._wave_n
            self._wave_rows = []
            return Output(tg, yg, volts, speed_rows, keys, blocks, float(t[-1]), new_events)
        tw, yw = self.wave.push(t, samples[:, _WAVE_FROM_GRID])
        if len(tw):
            c, rub = self.sim.scales.clearance, self.sim.dm.rub_eps
            rows = np.empty((len(tw), len(WAVEFORM_FIELDS)))
            rows[:, 0] = tw
            rows[:, 1:-1] = yw
            rows[:, -1] = ((np.hypot(yw[:, 2], yw[:, 3]) > rub * c)
                           | (np.hypot(yw[:, 12], yw[:, 13]) > rub * c))
            self._wave_rows.append(rows)
            self._wave_n += len(tw)
        if self._wave_n >= m:
            # one concatenation per call, then the blocks as row slices (a vstack per block
            # copied the rest again each time: quadratic in the blocks of a long tick)
            data = np.vstack(self._wave_rows)
            if self._wave_missing:       # the first block lacks its head: not handed out
                data = data[m - self._wave_missing:]
                self._wave_n -= m
                self._wave_missing = 0
            nb = self._wave_n // m
            blocks = [np.ascontiguousarray(data[i * m:(i + 1) * m], dtype=np.float64)
                      for i in range(nb)]
            rest = data[nb * m:]
            self._wave_rows = [rest] if len(rest) else []
            self._wave_n = len(rest)
        return Output(tg, yg, volts, speed_rows, keys, blocks, float(t[-1]), new_events)

    def _note_contact(self, events) -> bool:
        starts = [e for e in events if e.kind == 'start']
        self.contact_events += len(starts)
        if starts:
            e = max(starts, key=lambda e: e.penetration_m)
            self.last_contact = {'time': self._t_offset + e.time,
                                 'station': STATION_OF_BEARING.get(e.station, e.station),
                                 'eps': e.eps, 'penetration_m': e.penetration_m,
                                 'normal_force_n': e.normal_force_n}
        return bool(starts)

    def _note_validity(self, warnings: list) -> bool:
        """Keep the block's model-validity warnings; log each kind once; True when a kind
        starts or ends (the periodic diagnostics repeat them).
        """
        def kind(w):
            return ' '.join(w.split(' ', 2)[:2])
        kinds, old = {kind(w) for w in warnings}, {kind(w) for w in self.validity}
        self.validity = list(warnings)
        if kinds == old:
            return False
        for w in warnings:
            if kind(w) not in self._validity_warned:
                self._validity_warned.add(kind(w))
                self.log('warning', f'model validity: {w}')
        return True

    # ------------------------------------------------------------------ parameters
    def apply(self, changes: dict) -> None:
        """Apply validated runtime parameter changes (names of the simulator's specs)."""
        self.values.update(changes)
        rotor = {k: v for k, v in changes.items() if k in SCHEMA}
        if rotor:
            self.params = self.params.with_updates(rotor)
        if 'speed_rpm' in changes:
            self.sim.set_speed_rpm(self.values['speed_rpm'],
                                   ramp_rpm_per_s=self.values['speed_ramp_rpm_per_s'])
        if 'contact.kb' in changes or 'contact.kr' in changes:
            self.sim.set_contact(kb_si=changes.get('contact.kb'), kr_si=changes.get('contact.kr'))
        for disk in (1, 2):
            e = changes.get(f'unbalance.disk_{disk}.eccentricity')
            ph = changes.get(f'unbalance.disk_{disk}.phase_deg')
            if e is not None or ph is not None:
                self.sim.set_unbalance(disk, eccentricity_m=e, phase_deg=ph)
        for name, value in changes.items():     # rotor faults: bow.*, misalignment.*, breathing.*
            self.sim.set_fault_parameter(name, value)
        if any(k.startswith('probes.') for k in changes):
            for pr in self.probes.values():
                pr.noise_v = self.values['probes.noise_v']
                pr.runout_pp = self.values['probes.runout_um'] * 1e-6
                pr.glitch_rate = self.values['probes.glitch_rate_hz']
                pr.glitch_v = self.values['probes.glitch_v']
        if 'publish_rate_hz' in changes:
            self.resampler.set_rate(self.values['publish_rate_hz'])
            self._speed_every = max(1, round(self.values['publish_rate_hz'] / SPEED_RATE_HZ))

    # ------------------------------------------------------------------ diagnostics
    def contact_status(self) -> Status:
        if self.in_contact or (self.last_contact and self.contact_events):
            level = WARN if self.in_contact else OK
            msg = ('journal at the bearing wall' if self.in_contact
                   else 'no contact now (earlier contact events counted)')
        else:
            level, msg = OK, 'no bearing-wall contact'
        values = {'in_contact': self.in_contact, 'events': self.contact_events}
        if self.last_contact:
            values.update({f'last_{k}': v for k, v in self.last_contact.items()})
        return Status('contact', level, msg, values)

    def validity_status(self) -> Status:
        v = dict(getattr(self.sim, 'validity', {}))
        if self.validity:
            return Status('validity', WARN, '; '.join(self.validity), v)
        return Status('validity', OK, 'within the model', v)

    def integration_status(self) -> Status:
        if self.paused_reason:
            return Status('integration', ERROR, 'simulation diverged; integration paused, '
                          'call reset', {'reason': self.paused_reason})
        sc = getattr(self.sim, 'step_control', {})
        fine = self._spr_factor > 1
        return Status('integration', WARN if fine else OK,
                      f'running with {self._spr_factor}x steps after a retry' if fine
                      else 'running',
                      {'dt_s': self.sim.dt, 'steps_per_rev': self.sim.steps_per_rev,
                       'retries': self.retries, 'last_recovery': self.last_recovery,
                       **{f'step_control_{k}': v for k, v in sc.items()}})

    def pacing_status(self, level: int, message: str, pace, step_cost_s: float) -> Status:
        """The ``pacing`` status from a :class:`~rod_rotor_sim.nodes.timing.PaceStatus`."""
        return Status('pacing', level, message, {
            'requested_rtf': pace.requested, 'achieved_rtf': pace.achieved,
            'lag_s': pace.lag_s, 'slips': pace.slips, 'slipped_sim_s': pace.slipped_s,
            'sim_time_s': self.sim_time, 'speed_rpm': self.sim.speed_rpm,
            'revolutions': self.revolutions, 'step_cost_us': step_cost_s * 1e6,
            'published_samples': self.published})
