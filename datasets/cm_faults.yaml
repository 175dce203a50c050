# The condition-monitoring fault set: 1,200 cases of 10 s simulated over every fault class
# (arrays only: about 5 minutes on 2 idle cores):
#   rod-rotor-sim dataset datasets/cm_faults.yaml --out runs/cm_faults --workers 2
dataset:
  name: cm_faults
  description: >
    Every fault class of the rig on the paper's rotor (fast film) with a couple component in
    its unbalance (disk 2 at 180 deg), some shaft/joint damping, a flexible coupling at the
    drive end aligned with the bearings at rest, and both bearings on pedestals (100 kg housings
    on 20 MN/m, lightly damped) bolted down by a 200 MN/m hold-down, tight in every class but
    looseness, which opens a free play at both (MODEL.md 14.2): 100 cases per class of
    10 s simulated after a 1 s warm-up, at steady speeds, run-ups and coast-downs between 1400
    and 3100 rpm (below the oil-film stability threshold, 3235 rpm on rigid supports; oil whip
    and rub set their own speed), with a small instrument background on every probe. A quarter
    of the fault cases have the fault from the start, the others a healthy baseline first. Unseen conditions: speeds 2800-3100 rpm and the top quarter of each
    severity range are held out of training.
  seed: 2026
  config: paper_rotor.yaml
  bearing: fast
  simulator:
    unbalance.disk_2.phase_deg: 180.0
    shaft.damping_beta: 6.0e-5
    misalignment.coupling_stiffness: 2.0e+7
    misalignment.stiffness_ratio: 0.5
    # the driver aligned with the housings' rest sag on the pedestals, (bearing load + housing
    # weight)/k_y = 0.2735 mm (the misalignment class offsets it from here)
    misalignment.offset_y: 2.7354e-04
    support.model: pedestal
    support.mass: 100.0
    support.stiffness_x: 2.0e+07
    support.stiffness_y: 2.0e+07
    support.damping_x: 1.0e+3
    support.damping_y: 1.0e+3
    support.looseness_stiffness: 2.0e+8
    support.looseness_bearing: both
  duration_s: 10.0
  warmup_s: 1.0
  samples_per_rev: 64
  baseline_fraction: [0.2, 0.5]
  from_start_fraction: 0.25
  conditions:
    steady: {weight: 2, speed_rpm: [1400, 3100]}
    runup: {weight: 1, speed_rpm: [1400, 3100], ramp_rpm_per_s: [50, 200]}
    coastdown: {weight: 1, speed_rpm: [1400, 3100], ramp_rpm_per_s: [50, 200]}
  probes:
    noise_v: [0.0, 0.004]
    runout_um: [0.0, 2.0]
  classes:
    none: {cases: 100}
    unbalance: {cases: 100, severity: [0.3, 2.0]}
    joint_loosening: {cases: 100, severity: [0.3, 0.8]}
    rub: {cases: 100, severity: [0.02, 0.08]}
    oil_whip: {cases: 100, severity: [0.03, 0.12]}
    probe_noise: {cases: 100, severity: [0.02, 0.1]}
    probe_runout: {cases: 100, severity: [8.0, 30.0]}
    probe_glitch: {cases: 100, severity: [2.0, 10.0]}
    shaft_bow: {cases: 100, severity: [10.0, 40.0]}
    misalignment: {cases: 100, severity: [50.0, 300.0]}
    breathing_joint: {cases: 100, severity: [0.05, 0.2]}
    looseness: {cases: 100, severity: [30.0, 100.0]}
  split:
    test_fraction: 0.2
    unseen_fraction: 0.2
    unseen_speed_rpm: [2800, 3100]
    unseen_severity_top: 0.25
