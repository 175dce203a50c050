# Variant of paper_rotor.yaml: k33 = k44 = 2.0847e6 N m (MODEL.md's reading of the paper's
# illegible exponent; it puts the first bending critical at wbar = 0.505 instead of 0.864).
# Everything not listed here takes the defaults of paper_rotor.yaml (rod_rotor_sim/params/schema.py):
# the `fast` film (bearing.model: paper for the paper's analytical one), no seal at the disks.
# Note: at 2400-3000 rpm the disks of this softer shaft whirl at several mm, beyond the linear
# shaft model (the run warns: docs/ROTOR.md "Model validity"); rub.seal_clearance (e.g. 1e-3 m)
# adds a seal/casing rub at the disks.
/**/rotor_simulator:
  ros__parameters:
    shaft:
      k44: 2084700.0
    bearing:
      model: fast
