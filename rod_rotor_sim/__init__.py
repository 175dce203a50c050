"""rod_rotor_sim: a virtual test rig for the Hei & Zheng rod fastening rotor.

Layout (bottom to top; a module imports only from its own layer and the ones below it,
docs/ARCHITECTURE.md, enforced by test/test_layering.py; the layers below ``recording`` import
no ROS):

- ``params``     vocabulary (DOFs, stations, model names), SCHEMA, config files, the one
                 SI -> dimensionless conversion (plus ``_jit``/``_threads`` utilities)
- ``bearing``    oil-film force models (paper, fdm, short, long, fast) and their registry
- ``rotor``      the 12-DOF rotor, rub model and integrators (improved Newmark, Newmark, RK)
- ``analysis``   Poincare points, spectra, motion classification, sweeps, reproduction
- ``recording``  the MCAP library: writer, tolerant reader, recover, info/plot logic
- ``nodes``      thin ROS 2 adapters: simulator, analyzer, alarm monitor, recorder, replay,
                 dashboard
- ``scenario``   the scenario engine: scenario files, one player, its live back-end (the rig of
                 node processes over DDS) and offline back-end (one process, no DDS), data sets
- ``cli``        thin command shells behind the ``rod-rotor-sim`` front end
"""
__version__ = '0.1.0'
