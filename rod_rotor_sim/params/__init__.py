"""Parameters and vocabulary: the bottom layer (docs/ARCHITECTURE.md).

* :mod:`.vocabulary` -- DOF names and indices, stations, bearing model names and ids;
* :mod:`.schema` -- :data:`SCHEMA` (every SI parameter once) and :class:`RotorParams`;
* :mod:`.files` -- ROS 2 params files: :func:`load_config`, :func:`find_config`;
* :mod:`.dimensionless` -- :func:`to_dimensionless`, the one SI -> dimensionless conversion.
"""
from .dimensionless import (DimensionlessModel, Scales, contact_to_dimensionless,
                            to_dimensionless)
from .files import (DEFAULT_CONFIG, NODE_KEY, PACKAGE, find_config, load_config,
                    load_params_file, parse_set_options)
from .schema import SCHEMA, ConfigError, ParamSpec, RotorParams
from .vocabulary import BEARING_FILMS, BEARING_MODELS, INTEGRATORS, PAPER_ZONES

__all__ = ['BEARING_FILMS', 'BEARING_MODELS', 'DEFAULT_CONFIG', 'INTEGRATORS', 'NODE_KEY',
           'PACKAGE', 'PAPER_ZONES', 'SCHEMA', 'ConfigError', 'DimensionlessModel', 'ParamSpec',
           'RotorParams',
           'Scales', 'contact_to_dimensionless', 'find_config', 'load_config', 'load_params_file',
           'parse_set_options', 'to_dimensionless']
