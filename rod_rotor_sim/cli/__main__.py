"""``python -m rod_rotor_sim.cli``: the same front end as ``rod-rotor-sim``."""
import sys

from rod_rotor_sim.cli import main

sys.exit(main())
