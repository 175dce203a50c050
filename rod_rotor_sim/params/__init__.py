"""Parameters and vocabulary: the bottom layer (docs/ARCHITECTURE.md).

* :mod:`.vocabulary` -- DOF names and indices, stations, bearing model names and ids;
* :mod:`.schema` -- :data:`SCHEMA` (every SI parameter once) and :class:`RotorParams`;
* :mod:`.files` -- ROS 2 params files: :func:`load_config`, :func:`find_config`;
* :mod:`.dimensionless` -- :func:`to_dimensionless`, the one SI -> dimensionless conversion.
"""
from rod_rotor_sim._lazy import lazy_getattr as _lazy_getattr

#: where each name of the package comes from: imported on first use (PEP 562), so that
#: ``params.vocabulary`` or ``params.schema`` alone does not import the config files' YAML
#: and the conversion
_WHERE = {
    **dict.fromkeys(['DimensionlessModel', 'Scales', 'contact_to_dimensionless',
                     'to_dimensionless'], '.dimensionless'),
    **dict.fromkeys(['DEFAULT_CONFIG', 'NODE_KEY', 'PACKAGE', 'find_config', 'load_config',
                     'load_params_file', 'parse_set_options'], '.files'),
    **dict.fromkeys(['SCHEMA', 'ConfigError', 'ParamSpec', 'RotorParams'], '.schema'),
    **dict.fromkeys(['BEARING_FILMS', 'BEARING_MODELS', 'INTEGRATORS', 'PAPER_ZONES'],
                    '.vocabulary'),
}


__getattr__ = _lazy_getattr(__name__, _WHERE, globals())

__all__ = sorted(_WHERE)
