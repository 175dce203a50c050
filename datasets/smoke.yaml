# A small labelled data set of every fault class (used by the tests; about a minute here):
#   rod-rotor-sim dataset datasets/smoke.yaml --out runs/smoke && rod-rotor-sim dataset evaluate runs/smoke
dataset:
  name: smoke
  description: >
    Every fault class on the paper's rotor (fast film) with a couple component in its unbalance
    (disk 2 at 180 deg), some shaft/joint damping and a flexible coupling at the drive end (so
    that misalignment has something to act through), 5 cases per class of 2.5 s simulated each
    after a 0.5 s warm-up, at steady speeds, run-ups and coast-downs between 1500 and 3000 rpm.
  seed: 20
  config: paper_rotor.yaml
  bearing: fast
  simulator:
    unbalance.disk_2.phase_deg: 180.0
    shaft.damping_beta: 6.0e-5
    misalignment.coupling_stiffness: 2.0e+7
    misalignment.stiffness_ratio: 0.5
  duration_s: 2.5
  warmup_s: 0.5
  samples_per_rev: 64
  baseline_fraction: [0.3, 0.5]
  from_start_fraction: 0.25
  conditions:
    steady: {weight: 2, speed_rpm: [1500, 3000]}
    runup: {weight: 1, speed_rpm: [1500, 3000], ramp_rpm_per_s: [200, 500]}
    coastdown: {weight: 1, speed_rpm: [1500, 3000], ramp_rpm_per_s: [200, 500]}
  probes:
    noise_v: [0.0, 0.004]
    runout_um: [0.0, 2.0]
  classes:
    none: {cases: 5}
    unbalance: {cases: 5, severity: [0.5, 2.0]}
    joint_loosening: {cases: 5, severity: [0.3, 0.8]}
    rub: {cases: 5, severity: [0.02, 0.08]}
    oil_whip: {cases: 5, severity: [0.03, 0.12]}
    probe_noise: {cases: 5, severity: [0.02, 0.1]}
    probe_runout: {cases: 5, severity: [8.0, 30.0]}
    probe_glitch: {cases: 5, severity: [2.0, 10.0]}
    shaft_bow: {cases: 5, severity: [10.0, 40.0]}
    misalignment: {cases: 5, severity: [50.0, 300.0]}
    breathing_joint: {cases: 5, severity: [0.05, 0.2]}
  split:
    test_fraction: 0.25
    unseen_fraction: 0.2
    unseen_speed_rpm: [2700, 3000]
    unseen_severity_top: 0.25
