# Instrument faults, not machine faults: the shaft motion never changes, only what the probes
# report (the displacement topics stay the true motion: the ground truth of each fault).
scenario:
  name: probe_faults
  description: >
    The paper's rotor at 2141.8 rpm (wbar 1.0), steady. Then, one after the other, each of the
    faults a proximity-probe channel suffers in the field: broadband noise (a bad cable or
    ground), runout (a scratched or magnetically non-uniform target: a fixed 1X + 2X pattern
    that adds to the vibration), and glitches (single-sample spikes of a loose connector).
    Machine-fault detectors must not alarm here; sensor-validation algorithms must.
  config: paper_rotor.yaml
  bearing: fast
  simulator:
    speed_rpm: 2141.8
  phases:
    - label: healthy probes
      fault: none
      hold_s: 6
    - label: probe noise 50 mV rms on every probe
      fault: probe_noise
      set: {probes.noise_v: 0.05}
      hold_s: 6
    - label: target runout 25 um pk-pk (noise gone)
      fault: probe_runout
      set: {probes.noise_v: 0.0, probes.runout_um: 25.0}
      hold_s: 6
    - label: loose connector, 5 glitches/s of 2 V (runout gone)
      fault: probe_glitch
      set: {probes.runout_um: 0.0, probes.glitch_rate_hz: 5.0, probes.glitch_v: 2.0}
      hold_s: 6
    - label: probes healthy again
      fault: none
      set: {probes.glitch_rate_hz: 0.0}
      hold_s: 4
