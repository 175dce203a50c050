"""Scenarios: a declarative timeline of faults and operating changes, played on the live rig and
recorded with its ground truth.

A scenario file (``scenarios/*.yaml``) is one mapping ``scenario:`` with

* ``name``, ``description`` -- what it shows;
* ``config`` -- the rotor params file (default ``paper_rotor.yaml``; e.g. ``rig.yaml``),
  ``bearing`` -- the film (default: the config's), ``simulator`` -- start-time settings of the
  simulator node (``-p NAME:=VALUE``: rates, real-time factor, the initial speed ...);
* ``phases`` -- the timeline, in order, each a mapping with
  ``label`` (the ground truth, required), ``fault`` (a short class name: ``none``,
  ``unbalance``, ``joint_loosening``, ``rub``, ``probe_noise`` ...; default ``none``),
  ``set`` (runtime parameters to set, absolute values in SI units as in docs/NODES.md),
  ``scale`` (runtime parameters multiplied by a factor of their current value),
  ``wait_speed`` (wait until the speed reached ``speed_rpm`` before the hold starts; default
  true when the phase sets ``speed_rpm``), and ``hold_s`` (simulation seconds to stay).

Every name and value is checked against the simulator's parameter schema before anything
starts (unknown name -> the closest known one; start-only parameter in ``set``; out of range).

While it plays, the runner publishes the ground truth on ``/rotor/scenario/label``
(``diagnostic_msgs/DiagnosticArray`` stamped with simulation time, one status named
``rotor/scenario`` whose message is the phase label and whose values give ``phase``,
``fault``, ``scenario``, the changes and the phase start) at every phase change and once per
second, so the MCAP holds the labels next to the ``/parameter_events`` of the changes.
"""
from __future__ import annotations

import difflib
import math
import re
import sys
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from rod_rotor_sim.params import ConfigError
from rod_rotor_sim.params.files import yaml_problem
from rod_rotor_sim.params.vocabulary import BEARING_MODELS, LABEL_STATUS, LABEL_TOPIC  # noqa: F401

PHASE_KEYS = {'label', 'fault', 'set', 'scale', 'wait_speed', 'hold_s'}
TOP_KEYS = {'name', 'description', 'config', 'bearing', 'simulator', 'phases'}
# What a scenario file cannot exceed (docs/SCENARIOS.md, "Limits"): a file is a plan a person
# writes, so these are far above any real one and far below what hangs the rig.
MAX_FILE_BYTES = 1 << 20           # 1 MiB
MAX_PHASES = 1000
MAX_TOTAL_S = 24 * 3600.0          # simulation time of all holds together [s]
MAX_DEPTH = 20                     # nesting of mappings/lists
MAX_TEXT = 4000                    # characters of a label, fault, name or description
NAME_RE = re.compile(r'^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$')    # a file name, not a path


class _NoAliasLoader(yaml.SafeLoader):
    """YAML without anchors and aliases: a scenario never needs them, and nested aliases
    ("billion laughs") expand to gigabytes in whoever walks the result.
    """

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.constructor.ConstructorError(
                None, None, 'aliases (*name) are not allowed in a scenario file',
                event.start_mark)
        return super().compose_node(parent, index)


def printable(text) -> str:
    """``text`` with control, format (bidi overrides) and other invisible characters
    escaped, for terminals and logs.
    """
    out = []
    for ch in str(text):
        if ch.isprintable() and unicodedata.category(ch) not in ('Cf', 'Zl', 'Zp'):
            out.append(ch)
        else:
            out.append(ch.encode('unicode_escape').decode('ascii') if ord(ch) < 0x10000
                       else f'\\U{ord(ch):08x}')
    return ''.join(out)


def _depth(obj, limit: int, level: int = 0) -> int:
    if level > limit:
        return level
    if isinstance(obj, dict):
        return max([_depth(v, limit, level + 1) for v in obj.values()] or [level])
    if isinstance(obj, list):
        return max([_depth(v, limit, level + 1) for v in obj] or [level])
    return level


def _text(value, what: str, where) -> str:
    if isinstance(value, (dict, list)) or value is None:
        raise ScenarioError(f'{where}: {what} must be text, got {type(value).__name__}')
    text = str(value)
    if len(text) > MAX_TEXT:
        raise ScenarioError(f'{where}: {what} is longer than {MAX_TEXT} characters')
    return text


class ScenarioError(ConfigError):
    """A scenario file that cannot be played: the message names the file, phase and key."""


@dataclass
class Phase:
    """One step of the timeline (see the module docstring)."""

    label: str
    fault: str = 'none'
    set: dict[str, Any] = field(default_factory=dict)
    scale: dict[str, float] = field(default_factory=dict)
    wait_speed: bool | None = None
    hold_s: float = 0.0

    @property
    def waits_for_speed(self) -> bool:
        return ('speed_rpm' in self.set) if self.wait_speed is None else bool(self.wait_speed)


@dataclass
class Scenario:
    name: str
    description: str
    phases: list[Phase]
    config: str | None = None
    bearing: str | None = None
    simulator: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None

    @property
    def duration_s(self) -> float:
        """Sum of the holds [s simulation time] (ramps come on top)."""
        return sum(p.hold_s for p in self.phases)


def _closest(name: str, known) -> str:
    best = difflib.get_close_matches(name, list(known), n=1, cutoff=0.5)
    return f" (did you mean '{best[0]}'?)" if best else ''


def _specs():
    from rod_rotor_sim.nodes.ros_params import simulator_specs   # pure Python, no rclpy
    return simulator_specs()


def scenario_dirs() -> list[Path]:
    """Where shipped scenarios live: the source tree, then the installed share dir."""
    return [Path(__file__).resolve().parents[2] / 'scenarios',
            Path(sys.prefix) / 'share' / 'rod_rotor_sim' / 'scenarios']


def find_scenario(name) -> Path:
    """A scenario file by path, or a shipped one by name (``joint_loosening`` or
    ``scenarios/joint_loosening.yaml``).
    """
    p = Path(name).expanduser()
    if p.is_file():
        return p
    stem = p.name if p.suffix in ('.yaml', '.yml') else p.name + '.yaml'
    for d in scenario_dirs():
        if (d / stem).is_file():
            return d / stem
    shipped = sorted({f.stem for d in scenario_dirs() if d.is_dir() for f in d.glob('*.yaml')})
    raise ScenarioError(f'scenario {str(name)!r} not found{_closest(p.stem, shipped)}; shipped: '
                        + ', '.join(shipped))


def load_scenario(path) -> Scenario:
    """Read and validate a scenario file; raises :class:`ScenarioError` with the reason.

    Everything ``run`` needs is checked here, so that what ``check`` accepts is what ``run``
    plays: names and ranges against the simulator's schema, the config file (it must load),
    the bearing model, the limits above.
    """
    path = find_scenario(path)
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError(f'{path}: {size} bytes; a scenario file is at most '
                                f'{MAX_FILE_BYTES} bytes')
        doc = yaml.load(path.read_text(), Loader=_NoAliasLoader)    # noqa: S506 safe loader
    except OSError as exc:
        raise ScenarioError(f'{path}: cannot read ({exc.strerror or exc})') from exc
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise ScenarioError(f'{path}: not a YAML scenario file: '
                            f'{printable(yaml_problem(exc))}') from exc
    except RecursionError as exc:
        raise ScenarioError(f'{path}: nested more than {MAX_DEPTH} levels deep') from exc
    return scenario_from_doc(doc, path)


def scenario_from_doc(doc, path) -> Scenario:
    """Validate a parsed scenario document (``{'scenario': {...}}``); ``path`` names it in
    messages and is the default name's source (a :class:`~pathlib.Path`).
    """
    path = Path(path)
    if _depth(doc, MAX_DEPTH) > MAX_DEPTH:
        raise ScenarioError(f'{path}: nested more than {MAX_DEPTH} levels deep')
    if not isinstance(doc, dict) or not isinstance(doc.get('scenario'), dict):
        raise ScenarioError(f'{path}: expected a mapping "scenario:" with name and phases')
    body = doc['scenario']
    unknown = set(map(str, body)) - TOP_KEYS
    if unknown:
        k = sorted(unknown)[0]
        raise ScenarioError(f'{path}: unknown key {printable(k)!r}{_closest(k, TOP_KEYS)}')
    name = body.get('name')
    # no name: the file's stem, made a file name; a name given must be one already
    name = (_text(name, 'name', path) if name is not None
            else re.sub(r'[^A-Za-z0-9._-]', '_', path.stem).lstrip('.-_') or 'scenario')
    if not NAME_RE.fullmatch(name):     # fullmatch: "$" would let a trailing newline in
        raise ScenarioError(f'{path}: name {printable(name)!r} must be a file name: letters, '
                            'digits, ".", "_", "-" (no path, no spaces), at most 100')
    specs = _specs()
    sim = body.get('simulator') or {}
    if not isinstance(sim, dict):
        raise ScenarioError(f'{path}: simulator: expected a mapping NAME: VALUE')
    for pname, value in sim.items():
        if pname not in specs:
            raise ScenarioError(f'{path}: simulator: unknown parameter {printable(pname)!r}'
                                f'{_closest(str(pname), specs)}')
        try:
            sim[pname] = specs[pname].validate(value)
        except ConfigError as exc:
            raise ScenarioError(f'{path}: simulator: {exc}') from exc
    bearing = body.get('bearing')
    if bearing is not None and str(bearing) not in BEARING_MODELS:
        raise ScenarioError(f'{path}: bearing {printable(bearing)!r} is not one of '
                            f'{", ".join(BEARING_MODELS)}{_closest(str(bearing), BEARING_MODELS)}')
    config = body.get('config')
    if config is not None:
        config = _text(config, 'config', path)
    try:
        from rod_rotor_sim.params import load_config
        load_config(config or 'paper_rotor.yaml')
    except ConfigError as exc:
        raise ScenarioError(f'{path}: config: {printable(exc)}') from exc
    raw_phases = body.get('phases')
    if not isinstance(raw_phases, list) or not raw_phases:
        raise ScenarioError(f'{path}: phases: expected a non-empty list')
    if len(raw_phases) > MAX_PHASES:
        raise ScenarioError(f'{path}: {len(raw_phases)} phases; a scenario has at most '
                            f'{MAX_PHASES}')
    phases = []
    total = 0.0
    for i, raw in enumerate(raw_phases, 1):
        where = f'{path}: phase {i}'
        if not isinstance(raw, dict) or 'label' not in raw:
            raise ScenarioError(f'{where}: expected a mapping with a label')
        unknown = set(map(str, raw)) - PHASE_KEYS
        if unknown:
            k = sorted(unknown)[0]
            raise ScenarioError(f'{where}: unknown key {printable(k)!r}'
                                f'{_closest(k, PHASE_KEYS)}')
        for kind in ('set', 'scale'):
            if not isinstance(raw.get(kind) or {}, dict):
                raise ScenarioError(f'{where}: {kind}: expected a mapping NAME: VALUE, got '
                                    f'{type(raw[kind]).__name__}')
        wait = raw.get('wait_speed')
        if wait is not None and not isinstance(wait, bool):
            raise ScenarioError(f'{where}: wait_speed must be true or false')
        ph = Phase(label=_text(raw['label'], 'label', where),
                   fault=_text(raw.get('fault', 'none'), 'fault', where),
                   set=dict(raw.get('set') or {}), scale=dict(raw.get('scale') or {}),
                   wait_speed=wait)
        try:
            ph.hold_s = float(raw.get('hold_s', 0.0))
        except (TypeError, ValueError) as exc:
            raise ScenarioError(f'{where}: hold_s must be a number of seconds') from exc
        if not math.isfinite(ph.hold_s) or ph.hold_s < 0.0:
            raise ScenarioError(f'{where}: hold_s must be >= 0 s, got {ph.hold_s}')
        total += ph.hold_s
        if total > MAX_TOTAL_S:
            raise ScenarioError(f'{where}: the holds add up to more than {MAX_TOTAL_S:g} s of '
                                'simulation time (the limit of a scenario)')
        for kind, mapping in (('set', ph.set), ('scale', ph.scale)):
            for pname, value in mapping.items():
                if pname not in specs:
                    raise ScenarioError(f'{where}: {kind}: unknown parameter '
                                        f'{printable(pname)!r}{_closest(str(pname), specs)}')
                if not specs[pname].runtime:
                    raise ScenarioError(f'{where}: {kind}: {pname} cannot change while the '
                                        'rig runs (set it under simulator: or in the config)')
                try:
                    if kind == 'set':
                        mapping[pname] = specs[pname].validate(value)
                    elif (isinstance(value, bool) or not isinstance(value, (int, float))
                          or not math.isfinite(value) or value < 0):
                        raise ConfigError(f'{pname}: scale factor must be a number >= 0, '
                                          f'got {printable(repr(value))}')
                except ConfigError as exc:
                    raise ScenarioError(f'{where}: {kind}: {exc}') from exc
        phases.append(ph)
    if total <= 0.0:
        raise ScenarioError(f'{path}: the phases hold for 0 s in total')
    return Scenario(name=name, description=_text(body.get('description') or '', 'description',
                                                 path).strip(),
                    phases=phases, config=config, bearing=None if bearing is None
                    else str(bearing), simulator=sim, path=path)
