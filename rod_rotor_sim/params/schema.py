"""Every physical parameter of the rig, once: SI unit, default, range, runtime flag.

:data:`SCHEMA` is the single list; the node's parameter descriptors, the config files and the
README table are generated from it.  :class:`RotorParams` is one validated parameter set (flat
dotted names, e.g. ``contact.kb``).  No file I/O here (see :mod:`.files`) and no scaling (see
:mod:`.dimensionless`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

from .vocabulary import (BEARING_FILMS, BEARING_MODELS, FORCE_TREATMENTS, INTEGRATORS,
                         PAPER_ZONES, STEP_CONTROLS)


class ConfigError(ValueError):
    """A rotor config file or parameter value is malformed or out of range."""


@dataclass(frozen=True)
class ParamSpec:
    """One physical parameter: SI unit, default, allowed closed range, runtime changeability."""

    name: str
    default: Any
    unit: str
    description: str
    low: float | None = None
    high: float | None = None
    runtime: bool = False
    choices: tuple[str, ...] | None = None

    def validate(self, value: Any) -> Any:
        """Return the value coerced to the spec's type or raise :class:`ConfigError`."""
        if self.choices is not None:
            if not isinstance(value, str) or value not in self.choices:
                # YAML reads off/on/no/yes as booleans: say so rather than print "False"
                hint = (' (YAML read a boolean: off/on/yes/no are not names here)'
                        if isinstance(value, bool) else '')
                raise ConfigError(f'{self.name}: {value!r} is not one of '
                                  f'{list(self.choices)}{hint}')
            return value
        if isinstance(self.default, bool):
            if not isinstance(value, bool):
                raise ConfigError(f'{self.name}: expected true/false, got {value!r}')
            return value
        if isinstance(self.default, int):
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f'{self.name}: expected an integer, got {value!r}')
        elif isinstance(self.default, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f'{self.name}: expected a number [{self.unit}], got {value!r}')
            value = float(value)
            if not math.isfinite(value):
                raise ConfigError(f'{self.name}: {value!r} is not finite')
        elif isinstance(self.default, str) and not isinstance(value, str):
            raise ConfigError(f'{self.name}: expected a string, got {value!r}')
        if self.low is not None and value < self.low:
            raise ConfigError(f'{self.name} = {value} {self.unit} is below the minimum {self.low}')
        if self.high is not None and value > self.high:
            raise ConfigError(f'{self.name} = {value} {self.unit} is above the maximum '
                              f'{self.high}')
        return value


def _p(name, default, unit, description, low=None, high=None, runtime=False, choices=None):
    return ParamSpec(name, default, unit, description, low, high, runtime,
                     tuple(choices) if choices else None)


# Paper's rotor, Hei & Zheng section "Numerical results" (MODEL.md 2.2), in SI.
_C = 0.000195          # radial clearance, m
_K11 = 1.0116e7        # shaft bending stiffness at the disk, N/m

SCHEMA: dict[str, ParamSpec] = {s.name: s for s in [
    # --- operating point (runtime) ---
    _p('speed_rpm', 2141.8, 'rpm', 'shaft speed (2141.8 rpm is wbar = 1 for the paper rotor)',
       0.0, 20000.0, runtime=True),
    _p('speed_ramp_rpm_per_s', 0.0, 'rpm/s',
       'ramp rate for speed changes; 0 = step change', 0.0, 1.0e5, runtime=True),
    _p('gravity', 9.81, 'm/s^2', 'gravitational acceleration, +y (down)', 0.0, 100.0),
    # --- shaft (pinned-pinned steel shaft reduced to the disk stations) ---
    _p('shaft.length', 3.0, 'm', 'bearing span l (A to B)', 1e-3, 100.0),
    _p('shaft.disk_1.position', 1.3, 'm', 'a1: distance of disk 1 from bearing A', 0.0, 100.0),
    _p('shaft.disk_2.position', 1.7, 'm', 'a2: distance of disk 2 from bearing A', 0.0, 100.0),
    _p('shaft.k11', _K11, 'N/m', 'k11 = k22: translational shaft stiffness at each disk',
       1.0, 1e12),
    _p('shaft.disk_1.k14', -3.7733e6, 'N', 'k14 = k23 coupling stiffness, segment A-O1',
       -1e12, 1e12),
    _p('shaft.disk_2.k14', 3.7733e6, 'N', "k'14 coupling stiffness, segment O2-B", -1e12, 1e12),
    _p('shaft.k44', 2.0847e7, 'N m/rad',
       'k33 = k44 tilt stiffness (paper: 2.0847 x 10^?, exponent illegible; 2.0847e7 is what '
       'beam theory gives for the shaft that yields k11 and k14; 2.0847e6 is MODEL.md\'s '
       'reading)', 1.0, 1e12),
    _p('shaft.model', 'paper', '', "shaft stiffness model: paper = each disk on its own 2x2 "
       'spring to the journal chord (k11, k14, k44; no shaft coupling between the disks); beam '
       '= continuous Euler-Bernoulli shaft (shaft.youngs_modulus, shaft.diameter) condensed '
       'onto the same 12 DOFs, the joint a local shear compliance contact.kb at '
       'shaft.joint_position (docs/MODEL.md section 12.2)', choices=('paper', 'beam')),
    _p('shaft.youngs_modulus', 2.06e11, 'Pa', "Young's modulus E of the shaft (shaft.model = "
       "beam; 2.06e11 is the value the paper's k11, k14, k44 imply for the 0.15 m shaft)",
       1e6, 1e13),
    _p('shaft.diameter', 0.15, 'm', 'shaft diameter d, I = pi d^4/64 (shaft.model = beam)',
       1e-4, 10.0),
    _p('shaft.joint_position', 1.5, 'm', 'axial position of the rod-fastening joint from '
       'bearing A, between the disks (shaft.model = beam)', 0.0, 100.0),
    _p('shaft.damping_beta', 0.0, 's', 'shaft and joint damping, stiffness-proportional '
       '(Rayleigh beta: C = beta K, modal damping ratio beta omega_n / 2, non-rotating); '
       '0 = none (the paper)', 0.0, 0.01),
    # --- masses ---
    _p('journal_a.mass', 206.75, 'kg', 'mass lumped at journal A', 1e-6, 1e6),
    _p('journal_b.mass', 206.75, 'kg', 'mass lumped at journal B', 1e-6, 1e6),
    _p('disk_1.mass', 250.93, 'kg', 'disk 1 mass', 1e-6, 1e6),
    _p('disk_2.mass', 250.93, 'kg', 'disk 2 mass', 1e-6, 1e6),
    _p('disk_1.polar_inertia', 3.2118, 'kg m^2', 'Jz1 polar moment (goes in G)', 0.0, 1e6),
    _p('disk_2.polar_inertia', 3.2118, 'kg m^2', 'Jz2 polar moment', 0.0, 1e6),
    _p('disk_1.diametral_inertia', 1.6059, 'kg m^2', 'Jd1 diametral moment (goes in M)',
       1e-9, 1e6),
    _p('disk_2.diametral_inertia', 1.6059, 'kg m^2', 'Jd2 diametral moment', 1e-9, 1e6),
    # --- unbalance (runtime) ---
    _p('unbalance.disk_1.eccentricity', 0.3 * _C, 'm', 'mass eccentricity of disk 1 (0.3 c)',
       0.0, 1e-2, runtime=True),
    _p('unbalance.disk_2.eccentricity', 0.3 * _C, 'm', 'mass eccentricity of disk 2 (0.3 c)',
       0.0, 1e-2, runtime=True),
    _p('unbalance.disk_1.phase_deg', 0.0, 'deg', 'unbalance phase of disk 1', -360.0, 360.0,
       runtime=True),
    _p('unbalance.disk_2.phase_deg', 0.0, 'deg', 'unbalance phase of disk 2 (paper: in phase)',
       -360.0, 360.0, runtime=True),
    # --- rod fastening contact interface (runtime) ---
    _p('contact.kb', 5.0 / 3.0 * _K11, 'N/m', 'linear bending stiffness kb of the joint '
       '(paper: Kb = 5 K11/3 dimensionless); acts only on antisymmetric motion (disks out of '
       "phase): no effect with the paper's equal in-phase unbalance, large with a couple "
       '(config/rig.yaml)', 0.0, 1e12, runtime=True),
    _p('contact.kr', 5.0 / 3.0 * _K11 / _C**2, 'N/m^3', 'cubic contact stiffness kR of the '
       'joint (paper: KR = 5 K11/3 dimensionless); like kb, acts only when XO2 - XO1 != 0 '
       '(antisymmetric motion)', 0.0, 1e20, runtime=True),
    # --- rotor faults (docs/MODEL.md section 13); every one off at its default (runtime) ---
    _p('bow.disk_1.magnitude', 0.0, 'm', 'shaft bow at disk 1: the stress-free shaft is bent '
       'this far off the bearing centre line at the disk and the bend turns with the shaft '
       '(slow-roll 1X = the bow); 0 = straight shaft', 0.0, 1e-3, runtime=True),
    _p('bow.disk_2.magnitude', 0.0, 'm', 'shaft bow at disk 2 (see bow.disk_1.magnitude)',
       0.0, 1e-3, runtime=True),
    _p('bow.disk_1.angle_deg', 0.0, 'deg', 'angle of the bow at disk 1 from the keyphasor '
       'notch, in the direction of rotation (as the unbalance phase)', -360.0, 360.0,
       runtime=True),
    _p('bow.disk_2.angle_deg', 0.0, 'deg', 'angle of the bow at disk 2 from the notch',
       -360.0, 360.0, runtime=True),
    _p('misalignment.coupling_stiffness', 0.0, 'N/m', 'mean radial stiffness of the flexible '
       'coupling at the drive end (journal A) that ties the rotor to the driver shaft; 0 = no '
       'coupling (the paper): the misalignment parameters then act only once it is set',
       0.0, 1e9, runtime=True),
    _p('misalignment.coupling_bending_stiffness', 0.0, 'N m/rad', 'mean angular (bending) '
       'stiffness of the coupling, acting on the slope mismatch with the driver shaft (applied '
       'as a couple on the journals)', 0.0, 1e8, runtime=True),
    _p('misalignment.stiffness_ratio', 0.3, '', 'coupling anisotropy kappa: rotor-fixed '
       'stiffnesses k (1 + kappa) and k (1 - kappa) (two-flex-plane couplings: the source of '
       'the 2X forcing)', 0.0, 0.9, runtime=True),
    _p('misalignment.coupling_angle_deg', 0.0, 'deg', "angle of the coupling's stiff axis "
       'from the keyphasor notch', -360.0, 360.0, runtime=True),
    _p('misalignment.offset_x', 0.0, 'm', 'parallel misalignment: horizontal offset of the '
       'driver shaft centre from the bearing centre line at the coupling (+x)', -1e-3, 1e-3,
       runtime=True),
    _p('misalignment.offset_y', 0.0, 'm', 'parallel misalignment: vertical offset of the '
       'driver shaft at the coupling (+y = down)', -1e-3, 1e-3, runtime=True),
    _p('misalignment.angle_x', 0.0, 'rad', 'angular misalignment: slope dx/dz of the driver '
       'shaft against the bearing centre line', -5e-3, 5e-3, runtime=True),
    _p('misalignment.angle_y', 0.0, 'rad', 'angular misalignment: slope dy/dz of the driver '
       'shaft (+y = down)', -5e-3, 5e-3, runtime=True),
    _p('breathing.model', 'none', '', 'breathing joint / transverse crack at the joint: none; '
       'open = always open (asymmetric shaft); cosine = Mayes-Davies (1 + cos)/2 breathing; '
       'switching = Gasch: open while the bending opens it', runtime=True,
       choices=('none', 'open', 'cosine', 'switching')),
    _p('breathing.stiffness_loss', 0.0, '', 'fraction of the shaft stiffness lost in the '
       'weak direction when fully open (0 = intact)', 0.0, 0.6, runtime=True),
    _p('breathing.angle_deg', 0.0, 'deg', 'angle of the weak direction (the open side of the '
       'joint) from the keyphasor notch, in the direction of rotation', -360.0, 360.0,
       runtime=True),
    # --- bearing supports (docs/MODEL.md section 14): rigid = the paper ---
    _p('support.model', 'rigid', '', 'bearing supports: rigid = the paper (bearing housings '
       'fixed; 12 DOFs); pedestal = each bearing housing a mass on springs and dampers in x '
       'and y (16 DOFs): the oil film acts between journal and housing, the bearing probes '
       'measure the journal relative to its housing', choices=('rigid', 'pedestal')),
    _p('support.mass', 100.0, 'kg', 'moving mass of each bearing housing and pedestal '
       '(support.model = pedestal)', 0.1, 1e5),
    _p('support.stiffness_x', 1.0e8, 'N/m', 'horizontal stiffness of each pedestal to the '
       'foundation (support.model = pedestal)', 1e4, 1e13),
    _p('support.stiffness_y', 1.0e8, 'N/m', 'vertical stiffness of each pedestal '
       '(support.model = pedestal)', 1e4, 1e13),
    _p('support.damping_x', 2.0e4, 'N s/m', 'horizontal viscous damping of each pedestal '
       '(support.model = pedestal)', 0.0, 1e8),
    _p('support.damping_y', 2.0e4, 'N s/m', 'vertical viscous damping of each pedestal '
       '(support.model = pedestal)', 0.0, 1e8),
    _p('support.bearing_b.pedestal', 'same', '', "pedestal B's values: same = those of "
       'support.mass/stiffness_*/damping_* (both pedestals alike), own = '
       'support.bearing_b.* (support.* are then pedestal A\'s)', choices=('same', 'own')),
    _p('support.bearing_b.mass', 100.0, 'kg', 'moving mass of bearing housing B and its '
       'pedestal (support.bearing_b.pedestal = own)', 0.1, 1e5),
    _p('support.bearing_b.stiffness_x', 1.0e8, 'N/m', 'horizontal stiffness of pedestal B '
       '(support.bearing_b.pedestal = own)', 1e4, 1e13),
    _p('support.bearing_b.stiffness_y', 1.0e8, 'N/m', 'vertical stiffness of pedestal B '
       '(support.bearing_b.pedestal = own)', 1e4, 1e13),
    _p('support.bearing_b.damping_x', 2.0e4, 'N s/m', 'horizontal viscous damping of pedestal '
       'B (support.bearing_b.pedestal = own)', 0.0, 1e8),
    _p('support.bearing_b.damping_y', 2.0e4, 'N s/m', 'vertical viscous damping of pedestal B '
       '(support.bearing_b.pedestal = own)', 0.0, 1e8),
    _p('support.looseness_stiffness', 0.0, 'N/m', "loose hold-down (fault 'looseness'): "
       'stiffness k_c of the hold-down contact that adds to the pedestal stiffness beyond '
       'the gap (a bilinear support: k within +-gap of the rest position, k + k_c beyond; '
       'gap 0 = a tight hold-down, k + k_c everywhere); 0 = no hold-down contact',
       0.0, 1e10, runtime=True),
    _p('support.looseness_gap', 0.0, 'm', 'free play of the loose hold-down: within this '
       'distance of its rest position (x and y) the housing moves on the pedestal stiffness '
       'alone; 0 = tight', 0.0, 1e-3, runtime=True),
    _p('support.looseness_bearing', 'b', '', 'which pedestal is loose: a, b or both',
       choices=('a', 'b', 'both')),
    # --- journal bearings ---
    _p('bearing.radius', 0.075, 'm', 'journal radius R', 1e-4, 10.0),
    _p('bearing.length', 0.15, 'm', 'bearing length B (paper: B/D = 1)', 1e-4, 10.0),
    _p('bearing.clearance', _C, 'm', 'radial clearance c', 1e-7, 1e-2),
    _p('bearing.viscosity', 0.02, 'Pa s', 'oil dynamic viscosity mu', 1e-5, 10.0),
    _p('bearing.model', 'fast', '', 'oil-film force model (fast: tabulated converged FDM, '
       "within 0.05 %; paper: the paper's analytic film, -18..-32 % in |F|)",
       choices=BEARING_MODELS),
    _p('bearing.paper_zone', 'paper', '', "pressure zone of the 'paper' model "
       '(paper: phi_a = 0; dynamic: phi_a = phi_0; gumbel: pi film)',
       choices=PAPER_ZONES),
    _p('bearing.n_terms', 30, '', "Sturm-Liouville terms i of the 'paper' model", 1, 200),
    _p('bearing.film', 'periodic', '', "film condition of 'fdm'/'fast' "
       '(inlet: P = 0 at h_max; periodic: no inlet)', choices=BEARING_FILMS),
    # --- open choices of the paper (MODEL.md 2.4 and 7), paper's reading as default ---
    _p('model.k_sign', -1, '', 'sign s of theta_x in the y-plane stiffness (-1: consistent '
       'with G; +1: literal k23 = k14)', -1, 1),
    _p('model.sigma_mode', 'speed', '', 'speed: sigma = sigma1 * wbar; fixed: sigma held at '
       'model.sigma_fixed', choices=('speed', 'fixed')),
    _p('model.sigma_fixed', 0.0, '', 'sigma used when sigma_mode = fixed (0: sigma at the '
       'initial speed)', 0.0, 1e6),
    _p('model.shaft_stiffness_k11', 0.0, '', 'dimensionless shaft stiffness K override (see '
       'model.shaft_stiffness_mode; '
       'together (0: physical value 0.439; the paper sweeps 3.0 to 6.0)', 0.0, 1e6),
    _p('model.shaft_stiffness_mode', 'k11_only', '', 'what the K override changes: k11_only = '
       'K11 = K22 only (paper: "K11 = K22 = K\'11 = K\'22 = K"); scale_all = k11, k14, k44 '
       'scaled together', choices=('k11_only', 'scale_all')),
    _p('model.rotor_type', 'rod', '', 'rod fastening rotor or integral rotor',
       choices=('rod', 'integral')),
    _p('model.integral_reading', 'kr_zero', '', 'meaning of "integral rotor": kr_zero = no '
       'contact nonlinearity; rigid_joint = joint as stiff as the shaft',
       choices=('kr_zero', 'rigid_joint')),
    # --- bearing-wall contact (rub) ---
    _p('rub.clearance_ratio', 1.0, '', 'journal eccentricity eps at which the journal touches '
       'the bearing wall', 0.5, 2.0),
    _p('rub.stiffness', 50.0 * _K11, 'N/m', 'radial penalty stiffness of the bearing wall',
       0.0, 1e14),
    _p('rub.friction', 0.1, '', 'Coulomb friction coefficient journal/bearing wall', 0.0, 2.0),
    _p('rub.seal_clearance', 0.0, 'm', 'radial seal/casing clearance at the disks (same rub '
       'model as the bearing wall, about the bearing centre line); 0 = no seal', 0.0, 0.1),
    _p('bearing.eps_film_max', 0.98, '', 'eccentricity beyond which the film force is frozen at '
       'its value on this circle (film models are singular at eps = 1)', 0.5, 0.999),
    # --- integration (fixed at start) ---
    _p('integration.integrator', 'improved-newmark', '', 'time integrator', choices=INTEGRATORS),
    _p('integration.steps_per_rev', 120, '', 'time steps per shaft revolution', 8, 100000),
    _p('integration.corrections', 1, '', 'improved-Newmark correction passes (0 = plain)', 0, 20),
    _p('integration.gamma', 0.5, '', 'Newmark gamma (>= 0.5)', 0.5, 1.0),
    _p('integration.alpha', 0.25, '', 'Newmark alpha (>= 0.25 (0.5 + gamma)^2)', 0.0, 1.0),
    _p('integration.force_treatment', 'tangent', '', 'Newmark bearing forces: tangent = film '
       'and rub linearised into K~ every step (robust); explicit = the paper: forces at t, '
       'constant K~', choices=FORCE_TREATMENTS),
    _p('integration.step_control', 'adaptive', '', 'adaptive = an output step whose error '
       'estimate exceeds 1e-3 clearances is redone in 2, 4, ... sub-steps (explicit: then with '
       'the tangent treatment); fixed = the paper: every step as it comes, a step that leaves '
       'the finite range is a divergence', choices=STEP_CONTROLS),
]}


@dataclass
class RotorParams:
    """The rotor's physical parameter set in SI units (flat dotted names, see :data:`SCHEMA`)."""

    values: dict[str, Any] = field(
        default_factory=lambda: {k: s.default for k, s in SCHEMA.items()})
    extra: dict[str, Any] = field(default_factory=dict)  # keys not in SCHEMA (node settings)

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def with_updates(self, updates: Mapping[str, Any]) -> 'RotorParams':
        """Return a copy with validated updates (unknown names raise :class:`ConfigError`)."""
        new = dict(self.values)
        for name, value in updates.items():
            if name not in SCHEMA:
                raise ConfigError(f'unknown parameter {name!r}')
            new[name] = SCHEMA[name].validate(value)
        out = RotorParams(new, dict(self.extra))
        out.check()
        return out

    def check(self) -> None:
        """Cross-parameter consistency checks."""
        v = self.values
        l_span = v['shaft.length']
        for j in (1, 2):
            a = v[f'shaft.disk_{j}.position']
            if not 0.0 < a < l_span:
                raise ConfigError(f'shaft.disk_{j}.position = {a} m must lie inside (0, {l_span})')
        if v['shaft.k11'] * v['shaft.k44'] <= max(v['shaft.disk_1.k14'],
                                                  v['shaft.disk_2.k14'],
                                                  key=abs) ** 2:
            raise ConfigError('shaft stiffness is not positive definite: need k11 k44 > k14^2')
        if v['shaft.model'] == 'beam':
            a1, a2, zj = (v['shaft.disk_1.position'], v['shaft.disk_2.position'],
                          v['shaft.joint_position'])
            if not min(a1, a2) < zj < max(a1, a2):
                raise ConfigError(f'shaft.joint_position = {zj} m must lie between the disks '
                                  f'({min(a1, a2)}, {max(a1, a2)}) with shaft.model = beam')
            if v['model.shaft_stiffness_k11'] > 0.0:
                raise ConfigError('model.shaft_stiffness_k11 scales the paper shaft springs; '
                                  'with shaft.model = beam change shaft.youngs_modulus instead')
        g, a = v['integration.gamma'], v['integration.alpha']
        if a < 0.25 * (0.5 + g) ** 2 - 1e-12:
            raise ConfigError(f'integration.alpha = {a} violates alpha >= 0.25 (0.5 + gamma)^2 '
                              f'= {0.25 * (0.5 + g) ** 2:g} (unconditional stability)')

    @classmethod
    def from_mapping(cls, flat: Mapping[str, Any], strict: bool = False) -> 'RotorParams':
        """Build from flat dotted names; names not in :data:`SCHEMA` go to ``extra``."""
        values = {k: s.default for k, s in SCHEMA.items()}
        extra = {}
        for name, value in flat.items():
            if name in SCHEMA:
                values[name] = SCHEMA[name].validate(value)
            elif strict:
                raise ConfigError(f'unknown parameter {name!r}')
            else:
                extra[name] = value
        out = cls(values, extra)
        out.check()
        return out
