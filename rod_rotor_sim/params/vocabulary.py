"""The project's vocabulary, each name defined once: degrees of freedom, measurement stations,
bearing models and their compiled ids, integrators.

Bottom of the layers (docs/ARCHITECTURE.md): plain Python, imports nothing, used everywhere from
the numba kernels up to the ROS nodes and the command line.
"""

# --- degrees of freedom (docs/MODEL.md section 1.1) ---------------------------------------------
#: The 12 DOFs in state-vector order: journal A, disk 1 (translation + swing), disk 2, journal B.
DOF_NAMES = ('xA', 'yA', 'xO1', 'yO1', 'thx1', 'thy1', 'xO2', 'yO2', 'thx2', 'thy2', 'xB', 'yB')
N_DOF = len(DOF_NAMES)
XA, YA, XO1, YO1, TX1, TY1, XO2, YO2, TX2, TY2, XB, YB = range(N_DOF)
#: True for DOFs that are lengths (scaled by the clearance c); the others are tilts in rad.
IS_TRANSLATION = tuple(not name.startswith('th') for name in DOF_NAMES)

# --- measurement stations: name -> (DOF of x, DOF of y) -----------------------------------------
#: Displacement probes (journals and disks), in the order the topics and tables list them.
DISPLACEMENT_STATIONS = {'bearing_a': (XA, YA), 'disk_1': (XO1, YO1), 'disk_2': (XO2, YO2),
                         'bearing_b': (XB, YB)}
#: Swing (tilt) angles of the disks.
SWING_STATIONS = {'disk_1': (TX1, TY1), 'disk_2': (TX2, TY2)}
#: The two journal bearings; the rotor names them 'A' and 'B' in its contact events.
BEARING_STATIONS = {'bearing_a': (XA, YA), 'bearing_b': (XB, YB)}
BEARING_LETTERS = ('A', 'B')
STATION_OF_BEARING = {'A': 'bearing_a', 'B': 'bearing_b'}
STATIONS = tuple(DISPLACEMENT_STATIONS)

# --- ROS topics, relative to a rig's namespace (docs/NODES.md) ---------------------------------
#: The simulator's data topics (each one a recorder must be matched with for a complete file).
SIMULATOR_DATA_TOPICS = (tuple(f'{s}/displacement' for s in DISPLACEMENT_STATIONS)
                         + tuple(f'{s}/swing' for s in SWING_STATIONS)
                         + tuple(f'{s}/probes' for s in BEARING_STATIONS)
                         + ('speed', 'keyphasor', 'waveform'))
#: support.model = pedestal only: each bearing housing's absolute velocity [m/s] (x, y), beside
#: the probes that measure the journal relative to it (docs/MODEL.md section 14).
HOUSING_TOPICS = tuple(f'{s}/housing_velocity' for s in BEARING_STATIONS)
#: The analyzer's result topics.
ANALYZER_OUTPUT_TOPICS = ('analysis/poincare',) + tuple(
    f'analysis/{s}/{kind}' for s in STATIONS for kind in ('spectrum', 'orders', 'trend'))
#: The alarm monitor's output topic (its states are mirrored on /diagnostics).
MONITOR_OUTPUT_TOPICS = ('analysis/alarms',)

# --- the rig's ROS names (docs/NODES.md, docs/SCENARIOS.md) -------------------------------
#: The default namespace of a rig; every data topic above is relative to it.
RIG_NAMESPACE = '/rotor'
SIMULATOR_NODE = f'{RIG_NAMESPACE}/rotor_simulator'
ANALYZER_NODE = f'{RIG_NAMESPACE}/rotor_analyzer'
RECORDER_NODE = f'{RIG_NAMESPACE}/rotor_recorder'
#: The scenario engine's ground-truth topic and the name of its one status.
LABEL_TOPIC = f'{RIG_NAMESPACE}/scenario/label'
LABEL_STATUS = 'rotor/scenario'
#: The scenario engine's own status on /diagnostics (what ran, with which settings).
SESSION_STATUS = f'{RIG_NAMESPACE}/scenario_engine: session'

# --- bearing models (docs/BEARING.md) ---------------------------------------------------------
#: Every oil-film model a config may name (``bearing.model``).
BEARING_MODELS = ('paper', 'fdm', 'fdm-gumbel', 'short', 'long', 'fast')
#: Integer ids of the models with a compiled kernel (the rotor's numba loop dispatches on them).
#: ``fdm``/``fdm-gumbel`` have none: they are sparse solves, tabulated as ``fast``.
MODEL_NONE, MODEL_SHORT, MODEL_LONG, MODEL_PAPER, MODEL_FAST = 0, 1, 2, 3, 4
BEARING_MODEL_IDS = {'none': MODEL_NONE, 'short': MODEL_SHORT, 'long': MODEL_LONG,
                     'paper': MODEL_PAPER, 'fast': MODEL_FAST}
#: Pressure zones of the paper's analytic film (``bearing.paper_zone``) and the long bearing.
PAPER_ZONES = ('paper', 'dynamic', 'gumbel')
#: Film boundary conditions of the FDM / ``fast`` film (``bearing.film``).
BEARING_FILMS = ('inlet', 'periodic')

# --- integration --------------------------------------------------------------------------------
INTEGRATORS = ('improved-newmark', 'newmark', 'rk')
FORCE_TREATMENTS = ('tangent', 'explicit')
#: integration.step_control: adaptive sub-steps (default) or the paper's literal fixed step
STEP_CONTROLS = ('adaptive', 'fixed')
