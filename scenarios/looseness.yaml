# A bearing pedestal's hold-down works loose (mechanical looseness), in two steps.
scenario:
  name: looseness
  description: >
    The paper's rotor on flexible bearing pedestals (support.model pedestal: each housing
    100 kg on 5 MN/m, lightly damped) at 1800 rpm, about twice the rotor's bounce on the soft
    pedestals. Pedestal B is bolted down: its hold-down adds a 200 MN/m contact, at first
    tight (free play 0, a linear 205 MN/m support). Then the bolts work loose: the housing
    moves on the soft pedestal alone within +-60 um, then +-100 um of its rest position and
    meets the hold-down beyond (a bilinear support; MODEL.md 14.2). A CM engineer sees the
    looseness signature (Muszynska & Goldman 1995; Ehrich 1988): a 1/2X sub-harmonic at
    journal B and on B's housing velocity, many harmonics of the housing velocity (2X near
    or above 1X), and truncated, doubled orbits at bearing B. The probes measure the journal
    relative to its housing; the housing velocity (bearing_b/housing_velocity, m/s) is what
    ISO 20816 evaluates.
  config: paper_rotor.yaml
  bearing: fast
  simulator:
    speed_rpm: 1800.0
    support.model: pedestal
    support.mass: 100.0
    support.stiffness_x: 5.0e+6
    support.stiffness_y: 5.0e+6
    support.damping_x: 1.0e+3
    support.damping_y: 1.0e+3
    support.looseness_stiffness: 2.0e+8
    support.looseness_bearing: b
  phases:
    - label: pedestal B bolted down (tight) at 1800 rpm
      fault: none
      hold_s: 6
    - label: pedestal B loose, 60 um free play
      fault: looseness
      set: {support.looseness_gap: 6.0e-5}
      hold_s: 6
    - label: pedestal B loose, 100 um free play
      fault: looseness
      set: {support.looseness_gap: 1.0e-4}
      hold_s: 6
