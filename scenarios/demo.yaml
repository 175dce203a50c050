# The main job (`make run`): the paper's rotor with a couple component in its unbalance, the
# joint loosened (and it shows), then run through the oil-film stability threshold into whip.
scenario:
  name: demo
  description: >
    The paper's rotor (config/paper_rotor.yaml, fast film) with two deviations a real rotor has:
    disk 2's unbalance at 180 deg instead of in phase, so the unbalance has a couple component
    that bends the rod-fastened joint, and some shaft/joint damping (shaft.damping_beta 6e-5 s,
    1.2 % of critical at the joint mode; the paper has none, so that mode, excited by every
    change, would ring for thousands of revolutions). At wbar 1.0 (2141.8 rpm) the steady 1X response; then
    the joint's bending stiffness contact.kb halved (a loosening joint): the disks' 1X grows by
    ~75 %; then a 300 rpm/s ramp through the film's stability threshold (linear
    threshold wbar 1.51, 3235 rpm) to wbar 1.6, where the half-frequency whip grows out of the
    1X orbit and locks at 0.5X.
  config: paper_rotor.yaml
  bearing: fast
  simulator:
    speed_rpm: 2141.8
    unbalance.disk_2.phase_deg: 180.0
    shaft.damping_beta: 6.0e-5
  phases:
    - label: steady 1X unbalance response at wbar 1.0 (static + couple unbalance)
      fault: none
      set: {speed_ramp_rpm_per_s: 300.0}
      hold_s: 10
    - label: joint loosening, contact.kb halved
      fault: joint_loosening
      scale: {contact.kb: 0.5}
      hold_s: 12
    - label: run-up through the stability threshold into oil whip at wbar 1.6
      fault: oil_whip
      set: {speed_rpm: 3427.0}
      hold_s: 18
