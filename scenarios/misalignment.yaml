# Coupling misalignment at the drive end: the driver shaft rises in two steps.
scenario:
  name: misalignment
  description: >
    The paper's rotor at its operating speed (2141.8 rpm, wbar 1) driven through a flexible
    coupling at journal A (mean lateral stiffness 2e7 N/m, rotor-fixed anisotropy 0.5). The
    driver shaft rises by 0.2 mm, then by 0.4 mm (parallel misalignment). A CM engineer sees the
    journal-A centerline move (eccentricity and attitude change on the gap voltages), 2X rise at
    the journals and the disks, the orbit at A turn elliptical / banana-shaped, bearing B hardly
    change. The shaft/joint damping (shaft.damping_beta 6e-5 s; the paper has none) lets each
    step's transient decay within the phase.
  config: paper_rotor.yaml
  bearing: fast
  simulator:
    speed_rpm: 2141.8
    shaft.damping_beta: 6.0e-5
    misalignment.coupling_stiffness: 2.0e+7
    misalignment.stiffness_ratio: 0.5
  phases:
    - label: aligned coupling at 2141.8 rpm
      fault: none
      hold_s: 5.5
    - label: driver 0.2 mm high (parallel misalignment)
      fault: misalignment
      set: {misalignment.offset_y: -2.0e-4}
      hold_s: 5.5
    - label: driver 0.4 mm high (parallel misalignment)
      fault: misalignment
      set: {misalignment.offset_y: -4.0e-4}
      hold_s: 5.5
