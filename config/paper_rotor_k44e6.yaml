# Variant of paper_rotor.yaml: k33 = k44 = 2.0847e6 N m (MODEL.md's reading of the paper's
# illegible exponent; it puts the first bending critical at wbar = 0.505 instead of 0.864).
# Everything not listed here takes the defaults of paper_rotor.yaml (rod_rotor_sim/params.py).
/**/rotor_simulator:
  ros__parameters:
    shaft:
      k44: 2084700.0
