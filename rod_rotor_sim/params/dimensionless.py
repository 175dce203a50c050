"""The one SI -> dimensionless conversion (:func:`to_dimensionless`).

Scalings follow Hei & Zheng, p. 7 (docs/MODEL.md section 2, docs/MODEL_DECISIONS.md)::

    X = x/c,  tau = omega t,  wbar = omega sqrt(c/g),  mbar = m_i/m,  ebar = e/c,
    K11 = k11 c/(m g),  K14 = k14/(m g),  K44 = k44/(m g c),  Jbar = J/(m c^2),
    sigma = mu omega B R^3/(m g c^2),  F = f/(sigma m g),  KR = kr c^3/(m g)

with ``m`` the mass carried per bearing (half the rotor mass, docs/MODEL.md section 2.4.1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .schema import ConfigError, RotorParams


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
    """The paper's dimensionless rotor (docs/MODEL.md section 2); stations j = 1, 2: the disks."""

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
    # shaft.model = beam (docs/MODEL.md section 12.2), in SI
    shaft_model: str = 'paper'
    shaft_beta: float = 0.0             # C = shaft_beta K in T units: beta [s] x omega_ref
    beam_ei: float = 0.0                # E I of the shaft, N m^2
    joint_pos: float = 0.0              # axial position of the joint from bearing A, m
    # rotor faults (docs/MODEL.md section 13); zeros = off
    bow: tuple[float, float] = (0.0, 0.0)           # bow at the disks / c
    bow_angle: tuple[float, float] = (0.0, 0.0)     # rad from the notch
    mis_k: float = 0.0                  # coupling radial stiffness k c/(m g)
    mis_kt: float = 0.0                 # coupling angular stiffness k_theta c/(l^2 m g)
    mis_kappa: float = 0.0              # coupling anisotropy
    mis_angle: float = 0.0              # rad
    mis_offset: tuple[float, float] = (0.0, 0.0)    # driver offset (x, y) / c
    mis_slope: tuple[float, float] = (0.0, 0.0)     # driver slope (x, y) times l/c
    crack_model: str = 'none'
    crack_loss: float = 0.0
    crack_angle: float = 0.0            # rad
    # bearing supports (docs/MODEL.md section 14); 'rigid' = the paper
    support_model: str = 'rigid'
    ped_mass: float = 0.0               # housing mass / m (pedestal A; B's: ped_mass_b)
    ped_k: tuple[float, float] = (0.0, 0.0)         # pedestal stiffness (x, y) k c/(m g)
    ped_c: tuple[float, float] = (0.0, 0.0)         # pedestal damping (x, y) c_p c omega_ref/(m g)
    ped_mass_b: float = 0.0             # pedestal B's (= A's unless support.bearing_b.pedestal
    ped_k_b: tuple[float, float] = (0.0, 0.0)       # is 'own')
    ped_c_b: tuple[float, float] = (0.0, 0.0)
    loose_k: float = 0.0                # hold-down contact stiffness k_c c/(m g)
    loose_gap: float = 0.0              # hold-down free play / c
    loose_bearing: str = 'b'            # 'a', 'b' or 'both'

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
    done).  See the module docstring for the scalings.
    """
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
        shaft_model=v['shaft.model'],
        shaft_beta=v['shaft.damping_beta'] * scales.omega_ref,
        beam_ei=v['shaft.youngs_modulus'] * math.pi * v['shaft.diameter'] ** 4 / 64.0,
        joint_pos=v['shaft.joint_position'],
        **fault_fields(v, c, mg),
        **support_fields(v, c, mg, scales.omega_ref),
    )


def support_fields(v, c: float, mg: float, omega_ref: float) -> dict:
    """The support fields of :class:`DimensionlessModel` from the SI values ``v``
    (docs/MODEL.md section 14): mass / m, stiffness k c/(m g), damping c_p c omega_ref/(m g)
    (a force per velocity in clearances per T = omega_ref t), gap / c.
    """
    m = mg / v['gravity']

    def pedestal(pre):
        return dict(mass=v[pre + 'mass'] / m,
                    k=(v[pre + 'stiffness_x'] * c / mg, v[pre + 'stiffness_y'] * c / mg),
                    c=(v[pre + 'damping_x'] * c * omega_ref / mg,
                       v[pre + 'damping_y'] * c * omega_ref / mg))
    a = pedestal('support.')
    b = pedestal('support.bearing_b.') if v['support.bearing_b.pedestal'] == 'own' else a
    return dict(
        support_model=v['support.model'],
        ped_mass=a['mass'], ped_k=a['k'], ped_c=a['c'],
        ped_mass_b=b['mass'], ped_k_b=b['k'], ped_c_b=b['c'],
        loose_k=v['support.looseness_stiffness'] * c / mg,
        loose_gap=v['support.looseness_gap'] / c,
        loose_bearing=v['support.looseness_bearing'],
    )


def fault_fields(v, c: float, mg: float) -> dict:
    """The fault fields of :class:`DimensionlessModel` from the SI values ``v`` (docs/MODEL.md
    section 13): lengths / c, coupling stiffness k c/(m g), angular k_theta c/(l^2 m g), driver
    slope a l/c (its offset across the span in clearances), angles in rad.
    """
    span = v['shaft.length']
    return dict(
        bow=(v['bow.disk_1.magnitude'] / c, v['bow.disk_2.magnitude'] / c),
        bow_angle=(math.radians(v['bow.disk_1.angle_deg']),
                   math.radians(v['bow.disk_2.angle_deg'])),
        mis_k=v['misalignment.coupling_stiffness'] * c / mg,
        mis_kt=v['misalignment.coupling_bending_stiffness'] * c / (span * span * mg),
        mis_kappa=v['misalignment.stiffness_ratio'],
        mis_angle=math.radians(v['misalignment.coupling_angle_deg']),
        mis_offset=(v['misalignment.offset_x'] / c, v['misalignment.offset_y'] / c),
        mis_slope=(v['misalignment.angle_x'] * span / c, v['misalignment.angle_y'] * span / c),
        crack_model=v['breathing.model'],
        crack_loss=v['breathing.stiffness_loss'],
        crack_angle=math.radians(v['breathing.angle_deg']),
    )
