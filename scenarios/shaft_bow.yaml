# A bowed shaft: the 1X vector at slow roll (what slow-roll compensation removes), then at speed.
scenario:
  name: shaft_bow
  description: >
    The paper's rotor turning slowly at 150 rpm (8 % of its first critical, ~1850 rpm), then at
    1500 rpm. The shaft takes a bow at the disks (a thermal bow, a sag after standing): the
    disks' 1X at slow roll steps from the unbalance's (nearly nothing there) to the bow itself
    (+2 % of dynamic response at 150 rpm), 25 then 50 um 0-peak at 60 deg from the notch; the
    journals hardly move. At 1500 rpm the bow response adds to the unbalance response (Jeffcott: r w_n^2/(w_n^2 - w^2));
    `rod-rotor-sim plot ... --kind bode --slow-roll 140:160` subtracts the slow-roll vector.
    The shaft/joint damping (shaft.damping_beta 6e-5 s; the paper has none) lets the
    transients decay within each phase. The slow-roll plateaus are shorter than the 160
    revolutions the summary's motion classifier waits for, so the run reports them unclassified
    (exit 1); the 1X vectors in the recording are what the scenario shows.
  config: paper_rotor.yaml
  bearing: fast
  simulator:
    speed_rpm: 150.0
    shaft.damping_beta: 6.0e-5
  phases:
    - label: straight shaft at slow roll (150 rpm)
      fault: none
      hold_s: 5
    - label: shaft bow 25 um at 60 deg at both disks (slow roll)
      fault: shaft_bow
      set: {bow.disk_1.magnitude: 2.5e-5, bow.disk_2.magnitude: 2.5e-5,
            bow.disk_1.angle_deg: 60.0, bow.disk_2.angle_deg: 60.0}
      hold_s: 5
    - label: shaft bow 50 um (slow roll)
      fault: shaft_bow
      set: {bow.disk_1.magnitude: 5.0e-5, bow.disk_2.magnitude: 5.0e-5}
      hold_s: 5
    - label: bowed shaft (50 um) at 1500 rpm
      fault: shaft_bow
      set: {speed_rpm: 1500.0}
      hold_s: 7
