# The paper's rotor as a test rig would really be (docs/MODEL.md section 12).
# Everything not listed takes the SCHEMA defaults = config/paper_rotor.yaml (the paper).
# Deviations from the paper, each with its reason:
#  1. shaft.model: beam -- a continuous 3 m x 0.15 m steel shaft (E = 2.06e11 Pa, the value the
#     paper's own k11, k14, k44 imply) condensed onto the 12 DOFs, the two disk stations coupled
#     through the shaft, the joint a local shear compliance contact.kb at 1.5 m.  The paper ties
#     each disk to the journal chord by its own spring, about twice as stiff as the continuous
#     shaft: first critical on rigid supports 1851 rpm (paper) vs 1088 rpm here, 1105 rpm for the
#     same shaft with distributed mass (independent FE, test/test_shaft_beam.py; ROSS: ~1100).
#  2. Shaft mass: the paper lumps all 413.5 kg of shaft at the journals (206.75 kg each), where it
#     never moves on stiff bearings.  Here it is lumped by tributary length (137.8 kg/m): 0.65 m
#     at each journal (89.59 kg), 0.85 m at each disk (+117.16 kg, with the segment's diametral
#     m (3 r^2 + l^2)/12 = 7.22 kg m^2 and polar m r^2/2 = 0.33 kg m^2 inertia).  Total mass, and
#     so the dimensionless scaling (m g per bearing, sigma), are the paper's.
#  3. Unbalance with a couple component: disk 1 carries the paper's unbalance
#     (250.93 kg x 0.3 c = 0.01468 kg m; e = 3.988e-5 m on the heavier lumped disk), disk 2 half
#     of it at 180 deg: a static part 0.25 U (excites the first, symmetric critical) and a couple
#     part 0.75 U (excites the antisymmetric mode, which bends the joint).  A real rotor's
#     unbalance has both; the paper's equal in-phase unbalance on a mirror-symmetric rotor is
#     purely static and never loads the joint, so contact.kb/kr did nothing.
#  4. bearing.model: fast (tabulated converged FDM film, periodic film) named explicitly.
#  5. speed_rpm: 1500 -- the paper's 2141.8 rpm (wbar = 1) is above this softer rotor's oil-whip
#     onset (between 2000 and 2050 rpm: 1500 revolutions from the static state stay period-1 at
#     2000 rpm and whip to the bearing wall at 2050); 1500 rpm lies between its first critical
#     (~1100 rpm on the film) and the whip.
#  6. Shaft and joint damping: shaft.damping_beta = 6e-5 s (stiffness-proportional, C = beta K,
#     non-rotating), a modal damping ratio beta omega/2 of 1.0 % at the antisymmetric (joint)
#     mode (3135 rpm) and 0.35 % at the first critical (1088 rpm).  Steel alone dissipates about
#     a tenth of that; a rod-fastened joint's contact interfaces dissipate more.  This is an
#     assumed order of magnitude, not a measurement of this rotor: set it to your rig's.
#     Without it the joint mode, excited by every change of kb or of the unbalance, rings for
#     thousands of revolutions (damping ratio ~4e-5, through the film alone).
/**/rotor_simulator:
  ros__parameters:
    speed_rpm: 1500.0
    shaft:
      model: beam
      youngs_modulus: 206000000000.0
      diameter: 0.15
      joint_position: 1.5
      damping_beta: 6.0e-05
    journal_a:
      mass: 89.59429548956392
    journal_b:
      mass: 89.59429548956392
    disk_1:
      mass: 368.09177102481436
      polar_inertia: 3.5413174810072907
      diametral_inertia: 8.824773704289342
    disk_2:
      mass: 368.09177102481436
      polar_inertia: 3.5413174810072907
      diametral_inertia: 8.824773704289342
    unbalance:
      disk_1:
        eccentricity: 3.987974237818647e-05
        phase_deg: 0.0
      disk_2:
        eccentricity: 1.9939871189093236e-05
        phase_deg: 180.0
    bearing:
      model: fast
      film: periodic
