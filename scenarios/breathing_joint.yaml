# The rod-fastened joint starts to open under bending (a breathing crack), in two steps.
scenario:
  name: breathing_joint
  description: >
    The paper's rotor at 1500 rpm (below the first critical, ~1800 rpm). The contact interface
    between the disks starts to open under the shaft's bending (Gasch switching breathing: the
    shaft loses 10 %, then 20 % of its stiffness in the open side's direction while bending opens
    it). A CM engineer sees 2X appear at the disks and journals (from ~0.2 um to 7 and 17 um
    0-peak at the disks) and the 1X vector change (132 -> 196 -> 321 um). At 20 % the
    unbalance whirl keeps the joint open all round: it stops breathing (the open-crack
    response). The 2X resonance sits at half the first critical (~900 rpm; MODEL.md 13.3).
    The shaft/joint damping (shaft.damping_beta 6e-5 s; the paper has none) lets each step's
    transient decay within the phase.
  config: paper_rotor.yaml
  bearing: fast
  simulator:
    speed_rpm: 1500.0
    shaft.damping_beta: 6.0e-5
    breathing.model: switching
  phases:
    - label: intact joint at 1500 rpm
      fault: none
      hold_s: 7
    - label: joint breathing, 10 % stiffness loss
      fault: breathing_joint
      set: {breathing.stiffness_loss: 0.1}
      hold_s: 7
    - label: joint breathing, 20 % stiffness loss
      fault: breathing_joint
      set: {breathing.stiffness_loss: 0.2}
      hold_s: 7
