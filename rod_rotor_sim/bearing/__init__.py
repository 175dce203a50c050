"""Oil-film force of the finite journal bearing (Hei & Zheng, docs/MODEL.md section 3).

No ROS here.  Public API (docs/INTERFACES.md): :func:`film_force`, :func:`make_kernel`,
:func:`film_force_si`, :func:`make_packed` (for ``_dispatch.packed_force``); see docs/BEARING.md
for the models and their accuracy.
"""
from .models import (MODELS, REGISTRY, BearingModel, film_force, film_force_si,  # noqa: F401
                     make_kernel,
                     make_packed, sommerfeld_attitude)
