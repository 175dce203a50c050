# A balance weight comes off disk 1: a step in its unbalance (magnitude and phase).
scenario:
  name: lost_balance_weight
  description: >
    The paper's rotor at 1500 rpm (below the first critical, ~1800 rpm): a balance weight on
    disk 1 is lost, so its residual unbalance steps from 0.3 c to 0.6 c and turns by 40 deg.
    A CM engineer sees a step in the 1X vector (amplitude and phase) at both disks and journals,
    nothing sub-synchronous. The step excites the rotor's antisymmetric (joint) mode; the
    shaft/joint damping set here (shaft.damping_beta 6e-5 s; the paper has none) lets that
    transient decay within the phase, as on a real rotor.
  config: paper_rotor.yaml
  bearing: fast
  simulator:
    speed_rpm: 1500.0
    shaft.damping_beta: 6.0e-5
  phases:
    - label: balanced baseline at 1500 rpm
      fault: none
      hold_s: 8
    - label: balance weight lost on disk 1 (unbalance 0.3 c -> 0.6 c, +40 deg)
      fault: unbalance
      set: {unbalance.disk_1.eccentricity: 1.17e-4, unbalance.disk_1.phase_deg: 40.0}
      hold_s: 10
