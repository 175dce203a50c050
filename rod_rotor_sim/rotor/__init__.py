"""The 12-DOF rod fastening rotor (Hei & Zheng; docs/MODEL.md sections 1, 2, 4): dimensionless
model, compiled (improved) Newmark stepper, SciPy reference and bearing-wall rub.  No ROS.

Public API (docs/INTERFACES.md, docs/ROTOR.md): :class:`Simulation`, :class:`Block`,
:class:`ContactEvent`, :class:`SimulationDiverged`, :data:`DOF_NAMES`.
"""
from .model import DOF_NAMES, build_linear, mechanical_energy  # noqa: F401
from .simulation import Block, ContactEvent, Simulation, SimulationDiverged  # noqa: F401
