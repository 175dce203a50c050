# The paper's rotor (Hei & Zheng, J. Low Freq. Noise Vib. Active Control 40(2), 2021), SI units.
# ROS 2 params-file format: the simulator node loads it with --ros-args --params-file, the offline
# tools with rod_rotor_sim.params.load_config().  Every key, its unit and range: README table /
# rod_rotor_sim/params.py SCHEMA.  Values marked [D] in docs/MODEL_DECISIONS.md are our reading.
/**/rotor_simulator:
  ros__parameters:
    speed_rpm: 2141.8
    speed_ramp_rpm_per_s: 0.0
    gravity: 9.81
    shaft:
      length: 3.0
      disk_1:
        position: 1.3
        k14: -3773300.0
      disk_2:
        position: 1.7
        k14: 3773300.0
      k11: 10116000.0
      k44: 20847000.0   # beam theory; the paper's exponent is illegible (docs/MODEL_DECISIONS.md)
      model: paper      # the paper's springs; beam = continuous shaft (config/rig.yaml)
      youngs_modulus: 206000000000.0
      diameter: 0.15
      joint_position: 1.5
      damping_beta: 0.0
    journal_a:
      mass: 206.75
    journal_b:
      mass: 206.75
    disk_1:
      mass: 250.93
      polar_inertia: 3.2118
      diametral_inertia: 1.6059
    disk_2:
      mass: 250.93
      polar_inertia: 3.2118
      diametral_inertia: 1.6059
    unbalance:
      disk_1:
        eccentricity: 5.85e-05
        phase_deg: 0.0
      disk_2:
        eccentricity: 5.85e-05
        phase_deg: 0.0
    contact:
      kb: 16860000.0
      kr: 443392504930966.5
    # rotor faults (docs/MODEL.md section 13), all off: the paper's rotor has none
    bow:
      disk_1:
        magnitude: 0.0
        angle_deg: 0.0
      disk_2:
        magnitude: 0.0
        angle_deg: 0.0
    misalignment:
      coupling_stiffness: 0.0   # 0 = no coupling at the drive end
      coupling_bending_stiffness: 0.0
      stiffness_ratio: 0.3
      coupling_angle_deg: 0.0
      offset_x: 0.0
      offset_y: 0.0
      angle_x: 0.0
      angle_y: 0.0
    breathing:
      model: none
      stiffness_loss: 0.0
      angle_deg: 0.0
    # bearing supports (docs/MODEL.md section 14): rigid = the paper; the pedestal values act
    # only with model: pedestal
    support:
      model: rigid
      mass: 100.0
      stiffness_x: 100000000.0
      stiffness_y: 100000000.0
      damping_x: 20000.0
      damping_y: 20000.0
      looseness_stiffness: 0.0   # 0 = no hold-down contact (no looseness)
      looseness_gap: 0.0
      looseness_bearing: b
      bearing_b:                 # pedestal B: same = the values above, own = these
        pedestal: same
        mass: 100.0
        stiffness_x: 100000000.0
        stiffness_y: 100000000.0
        damping_x: 20000.0
        damping_y: 20000.0
    bearing:
      radius: 0.075
      length: 0.15
      clearance: 0.000195
      viscosity: 0.02
      model: fast
      paper_zone: paper
      n_terms: 30
      film: periodic
      eps_film_max: 0.98
    model:
      k_sign: -1
      sigma_mode: speed
      sigma_fixed: 0.0
      shaft_stiffness_k11: 0.0
      shaft_stiffness_mode: k11_only
      rotor_type: rod
      integral_reading: kr_zero
    rub:
      clearance_ratio: 1.0
      stiffness: 505800000.0
      friction: 0.1
      seal_clearance: 0.0
    integration:
      integrator: improved-newmark
      steps_per_rev: 120
      corrections: 1
      gamma: 0.5
      alpha: 0.25
      force_treatment: tangent
      # adaptive: sub-steps where the error estimate asks (default); fixed: the paper's literal step
      step_control: adaptive
