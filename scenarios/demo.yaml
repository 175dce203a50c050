# The main job (`make run`): the paper's rotor through the oil-film stability threshold into
# half-frequency whip, then the joint's bending stiffness halved.
scenario:
  name: demo
  description: >
    The paper's rotor (config/paper_rotor.yaml, fast film) at wbar 1.0, a 300 rpm/s ramp through
    the film's stability threshold (linear threshold wbar 1.51, 3235 rpm) to wbar 1.6, where the
    half-frequency whip grows out of the 1X orbit and locks at 0.5X, then contact.kb halved.
    On this mirror-symmetric rotor with in-phase unbalance the joint is never loaded, so the
    last step changes nothing (see scenarios/joint_loosening.yaml for a rotor where it does).
  config: paper_rotor.yaml
  bearing: fast
  simulator:
    speed_rpm: 2141.8
  phases:
    - label: steady 1X unbalance response at wbar 1.0
      fault: none
      set: {speed_ramp_rpm_per_s: 300.0}
      hold_s: 10
    - label: run-up through the stability threshold into oil whip at wbar 1.6
      fault: oil_whip
      set: {speed_rpm: 3427.0}
      hold_s: 18
    - label: joint bending stiffness halved (inert on the symmetric rotor)
      fault: joint_loosening
      scale: {contact.kb: 0.5}
      hold_s: 14
