# Rub at the bearing wall: a violent whip drives the journals into the wall.
scenario:
  name: rub
  description: >
    The paper's rotor run past its stability threshold: at wbar 1.6 the half-frequency whip
    locks inside the clearance; raising the speed to wbar 1.70 (3640 rpm) grows the whip orbit
    until both journals touch the bearing wall (the rub model: wall penalty, contact damping,
    Coulomb friction), reported as contact events on /diagnostics and visible as a truncated
    orbit and a flat-topped gap voltage. Slowing back to wbar 1.0 ends the contact.
  config: paper_rotor.yaml
  bearing: fast
  simulator:
    speed_rpm: 2141.8
  phases:
    - label: steady 1X at wbar 1.0
      fault: none
      set: {speed_ramp_rpm_per_s: 400.0}
      hold_s: 6
    - label: oil whip inside the clearance at wbar 1.6
      fault: oil_whip
      set: {speed_rpm: 3427.0}
      hold_s: 10
    - label: whip into the bearing wall (rub) at wbar 1.70
      fault: rub
      set: {speed_rpm: 3640.0}
      hold_s: 8
    - label: back to wbar 1.0, contact over
      fault: none
      set: {speed_rpm: 2141.8}
      hold_s: 8
