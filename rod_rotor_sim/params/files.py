"""Config files: ROS 2 params files (``<node>: ros__parameters: {...}``) in SI units.

The simulator node loads the very same files with ``--ros-args --params-file``; nested keys
flatten to dotted ROS parameter names (``contact.kb``).  :func:`load_config` returns a validated
:class:`~.schema.RotorParams`.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any, Mapping

import yaml

from .schema import SCHEMA, ConfigError, RotorParams

PACKAGE = 'rod_rotor_sim'
DEFAULT_CONFIG = 'paper_rotor.yaml'
NODE_KEY = '/**/rotor_simulator'


def yaml_problem(exc) -> str:
    """A YAML parse error on one line: what is wrong and where ('expected ',' or ']', but got
    '<stream end>' (line 2, column 1)'), not PyYAML's several lines with the source quoted.
    """
    if isinstance(exc, UnicodeDecodeError):
        return f'not text (UTF-8) at byte {exc.start}'
    problem = getattr(exc, 'problem', None) if isinstance(exc, yaml.MarkedYAMLError) else None
    if not problem:
        return ' '.join(str(exc).split())
    mark = exc.problem_mark
    where = f' (line {mark.line + 1}, column {mark.column + 1})' if mark is not None else ''
    context = f'{exc.context}: ' if getattr(exc, 'context', None) else ''
    return f'{context}{problem}{where}'


def find_config(name: str = DEFAULT_CONFIG) -> Path:
    """Locate a config file: a path as given, else the installed share dir, else the source tree.

    The share dir is the ament index location (``share/rod_rotor_sim/config``), which a colcon
    install provides, or ``<prefix>/share/rod_rotor_sim/config`` of this interpreter, which
    ``pip install .`` provides; the source tree covers an editable install.  A name such as
    ``config/paper_rotor.yaml`` that does not exist relative to the working directory is looked
    up by its file name.
    """
    p = Path(name).expanduser()
    if p.is_file():
        return p
    base = p.name
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory(PACKAGE)) / 'config' / base)
    except Exception:  # package not in the ament index (editable install, no AMENT_PREFIX_PATH)
        pass
    candidates.append(Path(sys.prefix) / 'share' / PACKAGE / 'config' / base)
    candidates.append(Path(__file__).resolve().parents[2] / 'config' / base)
    for c in candidates:
        if c.is_file():
            return c
    raise ConfigError(f'config file {name!r} not found (looked in: '
                      + ', '.join(str(c) for c in [p] + candidates) + ')')


def _flatten(tree: Mapping, prefix: str = '') -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            out.update(_flatten(value, name + '.'))
        else:
            out[name] = value
    return out


def load_params_file(path: str | os.PathLike, node: str | None = None) -> dict[str, Any]:
    """Read a ROS 2 params file and return the flat ``{dotted.name: value}`` of one node.

    ``node`` selects the top-level key; by default the first key holding ``ros__parameters``.
    Raises :class:`ConfigError` with the file name for unreadable or malformed YAML.
    """
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read ({exc.strerror})') from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f'{path}: malformed YAML: {yaml_problem(exc)}') from exc
    except UnicodeDecodeError as exc:       # a binary file named as the config
        raise ConfigError(f'{path}: not a text (UTF-8) YAML file (byte {exc.start})') from None
    if not isinstance(doc, Mapping):
        raise ConfigError(f'{path}: expected a ROS 2 params file (a mapping of node names)')
    sections = {k: v for k, v in doc.items()
                if isinstance(v, Mapping) and 'ros__parameters' in v}
    if not sections:
        raise ConfigError(f'{path}: no "<node>: ros__parameters:" section found')
    if node is None:
        body = next(iter(sections.values()))
    elif node in sections:
        body = sections[node]
    else:
        raise ConfigError(f'{path}: no section for node {node!r} (have {list(sections)})')
    params = body['ros__parameters']
    if not isinstance(params, Mapping):
        raise ConfigError(f'{path}: ros__parameters must be a mapping')
    return _flatten(params)


def load_config(name: str | os.PathLike = DEFAULT_CONFIG,
                overrides: Mapping[str, Any] | None = None) -> RotorParams:
    """Load a rotor config by file name or path, apply ``overrides`` and validate everything."""
    path = find_config(str(name))
    values = load_params_file(path)         # (its errors name the file already)
    try:
        params = RotorParams.from_mapping(values)
    except ConfigError as exc:
        raise ConfigError(f'{path}: {exc}') from exc
    return params.with_updates(overrides) if overrides else params


def _looks_float(raw: str) -> bool:
    # YAML 1.1 reads '2.0847e7' as a string; numbers in --set should be numbers.
    try:
        float(raw)
    except ValueError:
        return False
    return not raw.strip().lstrip('+-').isdigit()


def parse_set_options(items: list[str] | None) -> dict[str, Any]:
    """Parse ``--set key=value`` options (YAML scalars) into a dict."""
    out: dict[str, Any] = {}
    for item in items or []:
        if '=' not in item:
            raise ConfigError(f'--set expects key=value, got {item!r}')
        key, raw = item.split('=', 1)
        spec = SCHEMA.get(key.strip())
        if spec is not None and spec.choices is not None:
            out[key.strip()] = raw.strip()        # a name: never YAML's off -> False
            continue
        try:
            out[key.strip()] = float(raw) if _looks_float(raw) else yaml.safe_load(raw)
        except yaml.YAMLError as exc:
            raise ConfigError(f'--set {item!r}: {yaml_problem(exc)}') from exc
    return out
