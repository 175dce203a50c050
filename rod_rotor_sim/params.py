"""The rotor's parameter set: SI values from ``config/*.yaml``, turned into the paper's
dimensionless model in exactly one place (:func:`to_dimensionless`).

The YAML files are ROS 2 params files (``<node>: ros__parameters: {...}``), so the simulator node
loads the very same file with ``--ros-args --params-file``.  Nested keys flatten to dotted ROS
parameter names (``contact.kb``).  :data:`SCHEMA` lists every physical parameter once, with unit,
range and whether it may change while the simulator runs; the node's parameter descriptors and
the README table are generated from it.

Scalings follow Hei & Zheng, p. 7 (see docs/MODEL_DECISIONS.md)::

    X = x/c,  tau = omega t,  wbar = omega sqrt(c/g),  mbar = m_i/m,  ebar = e/c,
    K11 = k11 c/(m g),  K14 = k14/(m g),  K44 = k44/(m g c),  Jbar = J/(m c^2),
    sigma = mu omega B R^3/(m g c^2),  F = f/(sigma m g),  KR = kr c^3/(m g)

with ``m`` the mass carried per bearing (half the rotor mass, MODEL.md section 2.4.1).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

PACKAGE = 'rod_rotor_sim'
DEFAULT_CONFIG = 'paper_rotor.yaml'
NODE_KEY = '/**/rotor_simulator'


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
                raise ConfigError(f'{self.name}: {value!r} is not one of {list(self.choices)}')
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
            raise ConfigError(f'{self.name} = {value} {self.unit} is above the maximum {self.high}')
        return value


def _p(name, default, unit, description, low=None, high=None, runtime=False, choices=None):
    return ParamSpec(name, default, unit, description, low, high, runtime,
                     tuple(choices) if choices else None)


# Paper's rotor, Hei & Zheng section "Numerical results" (MODEL.md 2.2), in SI.
_C = 0.000195          # radial clearance, m
_K11 = 1.0116e7        # shaft bending stiffness at the disk, N/m
BEARING_MODELS = ('paper', 'fdm', 'fdm-gumbel', 'short', 'long', 'fast')
INTEGRATORS = ('improved-newmark', 'newmark', 'rk')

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
       '(paper: Kb = 5 K11/3 dimensionless)', 0.0, 1e12, runtime=True),
    _p('contact.kr', 5.0 / 3.0 * _K11 / _C**2, 'N/m^3', 'cubic contact stiffness kR of the '
       'joint (paper: KR = 5 K11/3 dimensionless)', 0.0, 1e20, runtime=True),
    # --- journal bearings ---
    _p('bearing.radius', 0.075, 'm', 'journal radius R', 1e-4, 10.0),
    _p('bearing.length', 0.15, 'm', 'bearing length B (paper: B/D = 1)', 1e-4, 10.0),
    _p('bearing.clearance', _C, 'm', 'radial clearance c', 1e-7, 1e-2),
    _p('bearing.viscosity', 0.02, 'Pa s', 'oil dynamic viscosity mu', 1e-5, 10.0),
    _p('bearing.model', 'paper', '', 'oil-film force model', choices=BEARING_MODELS),
    _p('bearing.paper_zone', 'paper', '', "pressure zone of the 'paper' model "
       '(paper: phi_a = 0; dynamic: phi_a = phi_0; gumbel: pi film)',
       choices=('paper', 'dynamic', 'gumbel')),
    _p('bearing.n_terms', 30, '', "Sturm-Liouville terms i of the 'paper' model", 1, 200),
    _p('bearing.film', 'periodic', '', "film condition of 'fdm'/'fast' "
       '(inlet: P = 0 at h_max; periodic: no inlet)', choices=('inlet', 'periodic')),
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
    _p('bearing.eps_film_max', 0.98, '', 'eccentricity beyond which the film force is frozen at '
       'its value on this circle (film models are singular at eps = 1)', 0.5, 0.999),
    # --- integration (fixed at start) ---
    _p('integration.integrator', 'improved-newmark', '', 'time integrator', choices=INTEGRATORS),
    _p('integration.steps_per_rev', 256, '', 'time steps per shaft revolution', 8, 100000),
    _p('integration.corrections', 1, '', 'improved-Newmark correction passes (0 = plain)', 0, 20),
    _p('integration.gamma', 0.5, '', 'Newmark gamma (>= 0.5)', 0.5, 1.0),
    _p('integration.alpha', 0.25, '', 'Newmark alpha (>= 0.25 (0.5 + gamma)^2)', 0.0, 1.0),
    _p('integration.force_treatment', 'tangent', '', 'Newmark bearing forces: tangent = film '
       'and rub linearised into K~ every step (robust); explicit = the paper: forces at t, '
       'constant K~', choices=('tangent', 'explicit')),
]}


def find_config(name: str = DEFAULT_CONFIG) -> Path:
    """Locate a config file: a path as given, else the installed share dir, else the source tree.

    The share dir is the ament index location (``share/rod_rotor_sim/config``), which is what a
    colcon install or ``pip install .`` provides; the source tree covers an editable install.
    """
    p = Path(name).expanduser()
    if p.is_file():
        return p
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory(PACKAGE)) / 'config' / name)
    except Exception:  # package not in the ament index (editable install, no AMENT_PREFIX_PATH)
        pass
    candidates.append(Path(__file__).resolve().parent.parent / 'config' / name)
    for c in candidates:
        if c.is_file():
            return c
    raise ConfigError(f'config file {name!r} not found (looked in: '
                      + ', '.join(str(c) for c in [p] + candidates) + ')')


def _flatten(tree: Mapping, prefix: str = '') -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            out.update(_flatten(value, name + '.'))
        else:
            out[name] = value
    return out


def load_params_file(path: str | os.PathLike, node: str | None = None) -> dict[str, Any]:
    """Read a ROS 2 params file and return the flat ``{dotted.name: value}`` of one node.

    ``node`` selects the top-level key; by default the first key holding ``ros__parameters``.
    Raises :class:`ConfigError` with the file name for unreadable or malformed YAML.
    """
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read ({exc.strerror})') from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f'{path}: malformed YAML: {exc}') from exc
    if not isinstance(doc, Mapping):
        raise ConfigError(f'{path}: expected a ROS 2 params file (a mapping of node names)')
    sections = {k: v for k, v in doc.items()
                if isinstance(v, Mapping) and 'ros__parameters' in v}
    if not sections:
        raise ConfigError(f'{path}: no "<node>: ros__parameters:" section found')
    if node is None:
        body = next(iter(sections.values()))
    elif node in sections:
        body = sections[node]
    else:
        raise ConfigError(f'{path}: no section for node {node!r} (have {list(sections)})')
    params = body['ros__parameters']
    if not isinstance(params, Mapping):
        raise ConfigError(f'{path}: ros__parameters must be a mapping')
    return _flatten(params)


@dataclass
class RotorParams:
    """The rotor's physical parameter set in SI units (flat dotted names, see :data:`SCHEMA`)."""

    values: dict[str, Any] = field(default_factory=lambda: {k: s.default
                                                             for k, s in SCHEMA.items()})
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


def load_config(name: str | os.PathLike = DEFAULT_CONFIG,
                overrides: Mapping[str, Any] | None = None) -> RotorParams:
    """Load a rotor config by file name or path, apply ``overrides`` and validate everything."""
    path = find_config(str(name))
    try:
        params = RotorParams.from_mapping(load_params_file(path))
    except ConfigError as exc:
        raise ConfigError(f'{path}: {exc}') from exc
    return params.with_updates(overrides) if overrides else params


def _looks_float(raw: str) -> bool:
    # YAML 1.1 reads '2.0847e7' as a string; numbers in --set should be numbers.
    try:
        float(raw)
    except ValueError:
        return False
    return not raw.strip().lstrip('+-').isdigit()


def parse_set_options(items: list[str] | None) -> dict[str, Any]:
    """Parse ``--set key=value`` options (YAML scalars) into a dict."""
    out: dict[str, Any] = {}
    for item in items or []:
        if '=' not in item:
            raise ConfigError(f'--set expects key=value, got {item!r}')
        key, raw = item.split('=', 1)
        try:
            out[key.strip()] = float(raw) if _looks_float(raw) else yaml.safe_load(raw)
        except yaml.YAMLError as exc:
            raise ConfigError(f'--set {item!r}: {exc}') from exc
    return out


# ----------------------------------------------------------------------------------------------
# The one SI -> dimensionless conversion.
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Scales:
    """Reference scales of the dimensionless model (all SI)."""

    clearance: float          # c, m: length scale
    mass: float               # m, kg: mass per bearing
    gravity: float            # g, m/s^2
    omega_ref: float          # sqrt(g/c), rad/s: wbar = omega / omega_ref

    @property
    def force(self) -> float:
        """Force scale m g, N."""
        return self.mass * self.gravity

    def wbar_from_rpm(self, rpm: float) -> float:
        return rpm * 2.0 * math.pi / 60.0 / self.omega_ref

    def rpm_from_wbar(self, wbar: float) -> float:
        return wbar * self.omega_ref * 60.0 / (2.0 * math.pi)


@dataclass(frozen=True)
class DimensionlessModel:
    """The paper's dimensionless rotor (MODEL.md section 2). Stations j = 1, 2 are the disks."""

    scales: Scales
    wbar: float                         # initial dimensionless speed
    m_a: float
    m_b: float
    m_disk: tuple[float, float]
    j_polar: tuple[float, float]        # Jz/(m c^2)
    j_diam: tuple[float, float]         # Jd/(m c^2)
    span: float                         # l, m (only ratios a/l enter)
    disk_pos: tuple[float, float]       # a_j, m
    k11: float                          # K11 = k11 c/(m g)
    k14: tuple[float, float]            # K14_j = k14_j/(m g)
    k44: float                          # K44 = k44/(m g c)
    k_sign: int
    kb: float                           # Kb = kb c/(m g)
    kr: float                           # KR = kr c^3/(m g)
    ecc: tuple[float, float]            # ebar_j = e_j/c
    phase: tuple[float, float]          # unbalance phases, rad
    sigma1: float                       # sigma at wbar = 1
    sigma_mode: str
    sigma_fixed: float
    ld: float                           # L/D of the bearings
    bearing_model: str
    paper_zone: str
    n_terms: int
    film: str
    eps_film_max: float
    rub_eps: float                      # eccentricity of the wall
    rub_stiffness: float                # k_rub c/(m g)
    rub_friction: float
    integrator: str
    steps_per_rev: int
    corrections: int
    gamma: float
    alpha: float

    def sigma(self, wbar: float) -> float:
        """Bearing number sigma = mu omega B R^3/(m g c^2) at dimensionless speed ``wbar``."""
        if self.sigma_mode == 'fixed':
            return self.sigma_fixed if self.sigma_fixed > 0 else self.sigma1 * self.wbar
        return self.sigma1 * wbar


def contact_to_dimensionless(scales: Scales, kb_si: float, kr_si: float) -> tuple[float, float]:
    """(kb [N/m], kr [N/m^3]) -> (Kb, KR) dimensionless; used for runtime parameter changes."""
    c, mg = scales.clearance, scales.force
    return kb_si * c / mg, kr_si * c ** 3 / mg


def to_dimensionless(params: RotorParams) -> DimensionlessModel:
    """Turn the SI parameter set into the paper's dimensionless model (the only place this is
    done).  See the module docstring for the scalings."""
    v = params.values
    c = v['bearing.clearance']
    g = v['gravity']
    if g <= 0.0:
        raise ConfigError('gravity must be > 0: it sets the dimensionless time scale sqrt(c/g)')
    m = 0.5 * (v['journal_a.mass'] + v['journal_b.mass'] + v['disk_1.mass'] + v['disk_2.mass'])
    scales = Scales(clearance=c, mass=m, gravity=g, omega_ref=math.sqrt(g / c))
    mg = m * g
    k11, k44 = v['shaft.k11'], v['shaft.k44']
    k14 = (v['shaft.disk_1.k14'], v['shaft.disk_2.k14'])
    scale = 1.0          # applied to k14, k44 (and k11)
    k11_scale = 1.0      # applied to k11 only
    if v['model.shaft_stiffness_k11'] > 0.0:
        ratio = v['model.shaft_stiffness_k11'] / (k11 * c / mg)
        if v['model.shaft_stiffness_mode'] == 'scale_all':
            scale = ratio
        else:  # the paper's sweep sets K11 = K22 = K'11 = K'22 = K and names nothing else
            k11_scale = ratio
    kb, kr = contact_to_dimensionless(scales, v['contact.kb'], v['contact.kr'])
    if v['model.rotor_type'] == 'integral':
        if v['model.integral_reading'] == 'kr_zero':
            kr = 0.0
        else:  # rigid joint: no contact nonlinearity, joint as stiff as 1000 x the shaft
            kr, kb = 0.0, 1000.0 * k11 * k11_scale * scale * c / mg
    R, B, mu = v['bearing.radius'], v['bearing.length'], v['bearing.viscosity']
    wbar = scales.wbar_from_rpm(v['speed_rpm'])
    return DimensionlessModel(
        scales=scales,
        wbar=wbar,
        m_a=v['journal_a.mass'] / m,
        m_b=v['journal_b.mass'] / m,
        m_disk=(v['disk_1.mass'] / m, v['disk_2.mass'] / m),
        j_polar=(v['disk_1.polar_inertia'] / (m * c * c), v['disk_2.polar_inertia'] / (m * c * c)),
        j_diam=(v['disk_1.diametral_inertia'] / (m * c * c),
                v['disk_2.diametral_inertia'] / (m * c * c)),
        span=v['shaft.length'],
        disk_pos=(v['shaft.disk_1.position'], v['shaft.disk_2.position']),
        k11=k11_scale * scale * k11 * c / mg,
        k14=(scale * k14[0] / mg, scale * k14[1] / mg),
        k44=scale * k44 / (mg * c),
        k_sign=int(v['model.k_sign']) if v['model.k_sign'] != 0 else -1,
        kb=kb,
        kr=kr,
        ecc=(v['unbalance.disk_1.eccentricity'] / c, v['unbalance.disk_2.eccentricity'] / c),
        phase=(math.radians(v['unbalance.disk_1.phase_deg']),
               math.radians(v['unbalance.disk_2.phase_deg'])),
        sigma1=mu * scales.omega_ref * B * R ** 3 / (mg * c * c),
        sigma_mode=v['model.sigma_mode'],
        sigma_fixed=v['model.sigma_fixed'],
        ld=B / (2.0 * R),
        bearing_model=v['bearing.model'],
        paper_zone=v['bearing.paper_zone'],
        n_terms=v['bearing.n_terms'],
        film=v['bearing.film'],
        eps_film_max=v['bearing.eps_film_max'],
        rub_eps=v['rub.clearance_ratio'],
        rub_stiffness=v['rub.stiffness'] * c / mg,
        rub_friction=v['rub.friction'],
        integrator=v['integration.integrator'],
        steps_per_rev=v['integration.steps_per_rev'],
        corrections=v['integration.corrections'],
        gamma=v['integration.gamma'],
        alpha=v['integration.alpha'],
    )
