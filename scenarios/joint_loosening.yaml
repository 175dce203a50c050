# A rod-fastened joint losing its preload in steps, on the rig (config/rig.yaml).
scenario:
  name: joint_loosening
  description: >
    The rig (config/rig.yaml: continuous beam shaft, the joint a local compliance between the
    disks, unbalance with a couple component) at 1500 rpm, between its first (symmetric,
    ~1090 rpm) and its antisymmetric (joint) critical speed (~3135 rpm). The joint's bending
    stiffness contact.kb and its cubic contact stiffness contact.kr fall in three steps to 30 %,
    as a rod fastening losing preload: the antisymmetric critical moves down towards the running
    speed, so the disks' 1X vectors change in amplitude and phase at every step while the
    journals' change much less. Nothing sub-synchronous appears.
  config: rig.yaml
  bearing: fast
  simulator:
    speed_rpm: 1500.0
  phases:
    - label: tight joint (baseline)
      fault: none
      hold_s: 8
    - label: joint loosening, kb and kR at 70 %
      fault: joint_loosening
      scale: {contact.kb: 0.7, contact.kr: 0.7}
      hold_s: 8
    - label: joint loosening, kb and kR at 50 %
      fault: joint_loosening
      scale: {contact.kb: 0.714285714, contact.kr: 0.714285714}
      hold_s: 8
    - label: joint loosening, kb and kR at 30 %
      fault: joint_loosening
      scale: {contact.kb: 0.6, contact.kr: 0.6}
      hold_s: 8
