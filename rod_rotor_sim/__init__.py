"""rod_rotor_sim: a virtual test rig for the Hei & Zheng rod fastening rotor.

Layout (the physics and analysis cores import no ROS):

- ``params``    SI parameter set from config/*.yaml -> the dimensionless model (one place)
- ``bearing``   oil-film force models (paper, fdm, short, long, fast)
- ``rotor``     the 12-DOF rotor, rub model and integrators (improved Newmark, Newmark, RK)
- ``analysis``  Poincare points, spectra, motion classification, sweeps, reproduction
- ``nodes``     thin ROS 2 adapters: simulator, analyzer, recorder, replay
- ``tools``     command-line tools behind the ``rod-rotor-sim`` front end
"""
__version__ = '0.1.0'
