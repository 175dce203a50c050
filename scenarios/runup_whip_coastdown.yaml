# Run-up from rest through the first critical into oil whip, and coast-down (hysteresis).
scenario:
  name: runup_whip_coastdown
  description: >
    The paper's rotor starts at rest on its bearings (the journals sit on the bearing wall and
    lift off as the film builds), runs up at 100 rpm/s through the first critical speed region
    (~1800 rpm, where the 1X amplitude peaks and its phase lag turns) past the film's linear
    stability threshold (wbar 1.51, 3235 rpm) to 3800 rpm, where the half-frequency whip has
    grown, then coasts down at 100 rpm/s to 500 rpm: the whip persists below the speed where it
    started (hysteresis, down to wbar ~1.485) before the orbit falls back to 1X. Read it with
    `rod-rotor-sim plot FILE --kind bode` and `--kind cascade`.
  config: paper_rotor.yaml
  bearing: fast
  simulator:
    speed_rpm: 0.0
    speed_ramp_rpm_per_s: 100.0
    real_time_factor: 2.0
  phases:
    - label: at rest on the bearings
      fault: none
      hold_s: 3
    - label: run-up at 100 rpm/s through the first critical into oil whip
      fault: oil_whip
      set: {speed_rpm: 3800.0}
      hold_s: 6
    - label: coast-down at 100 rpm/s (whip hysteresis)
      fault: none
      set: {speed_rpm: 500.0}
      hold_s: 4
