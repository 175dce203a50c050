"""Message definitions and QoS as rosbag2 stores them, from the installed ``share/<pkg>/msg``.

The ``ros2msg`` schema text is the type's ``.msg`` followed by every dependency (depth first, each
once) behind a line of 80 ``=`` and ``MSG: pkg/Type``; ``topic_type_hash`` is RIHS01 from the
installed ``.json`` type descriptions; QoS profiles are serialized as rosbag2's metadata
version 9 does (enum names, durations as sec/nsec).  No rclpy.
"""
from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path

import yaml


ROS_DISTRO = 'jazzy'
BAG_VERSION = 9
LIBRARY = 'rod_rotor_sim recorder'
DELIMITER = '=' * 80

# Field types that are not messages (ROS 2 .msg primitives).
PRIMITIVES = {
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string', 'wstring',
}


class SchemaNotFound(LookupError):
    """No installed definition for a message type (name it and where we looked)."""


# --------------------------------------------------------------------------------------------
# Message definitions from the installed share/<pkg>/msg files

def share_dirs() -> list[Path]:
    """Directories holding ``<pkg>/msg/*.msg``: ``$AMENT_PREFIX_PATH`` entries, then the venv."""
    roots = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    roots.append(sys.prefix)
    seen, out = set(), []
    for root in roots:
        d = Path(root) / 'share'
        if d.is_dir() and d not in seen:
            seen.add(d)
            out.append(d)
    return out


def split_type(type_name: str) -> tuple[str, str]:
    """``'pkg/msg/Type'`` or ``'pkg/Type'`` -> ``('pkg', 'Type')``."""
    parts = type_name.strip().split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise SchemaNotFound(f'not a message type name: {type_name!r} (expected pkg/msg/Type)')


def full_type(type_name: str) -> str:
    pkg, name = split_type(type_name)
    return f'{pkg}/msg/{name}'


def _find(pkg: str, name: str, suffix: str) -> Path:
    for share in share_dirs():
        path = share / pkg / 'msg' / f'{name}{suffix}'
        if path.is_file():
            return path
    where = ', '.join(str(s) for s in share_dirs()) or '(no share directories)'
    raise SchemaNotFound(f'no installed definition of {pkg}/msg/{name} ({name}{suffix} not '
                         f'found under {where})')


def _field_types(text: str, pkg: str) -> list[tuple[str, str]]:
    """Message-typed fields of a .msg text as (pkg, Type), in order of appearance."""
    out = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        if len(tokens) < 2:
            continue
        # constants and default values only exist for primitive types, so the type token
        # alone decides whether there is a nested message
        base = re.sub(r'\[.*\]$', '', tokens[0])          # drop [], [N], [<=N]
        base = re.sub(r'<=\d+$', '', base)                # bounded strings
        if base in PRIMITIVES:
            continue
        if base == 'Header':                              # ROS 1 habit, still accepted
            out.append(('std_msgs', 'Header'))
        elif '/' in base:
            p, t = split_type(base)
            out.append((p, t))
        else:
            out.append((pkg, base))
    return out


def ros2msg_schema(type_name: str) -> str:
    """The ``ros2msg`` schema text of a type with all its dependencies (depth first, once)."""
    pkg, name = split_type(type_name)
    root = _find(pkg, name, '.msg').read_text()
    parts = [root.rstrip('\n')]
    seen = {(pkg, name)}

    def visit(text: str, p: str):
        for dep in _field_types(text, p):
            if dep in seen:
                continue
            seen.add(dep)
            dep_text = _find(dep[0], dep[1], '.msg').read_text()
            parts.append(f'{DELIMITER}\nMSG: {dep[0]}/{dep[1]}\n{dep_text.rstrip(chr(10))}')
            visit(dep_text, dep[0])

    visit(root, pkg)
    return '\n'.join(parts) + '\n'


def type_hash(type_name: str) -> str:
    """The type's RIHS01 hash from its installed ``.json`` type description ('' if absent)."""
    pkg, name = split_type(type_name)
    try:
        data = json.loads(_find(pkg, name, '.json').read_text())
    except (SchemaNotFound, ValueError, OSError):
        return ''
    for entry in data.get('type_hashes', []):
        if entry.get('type_name') == f'{pkg}/msg/{name}':
            return entry.get('hash_string', '')
    return ''


# --------------------------------------------------------------------------------------------
# QoS as rosbag2 serializes it (metadata version 9: enum names, durations as sec/nsec)

INFINITE_NS = 0x7FFFFFFFFFFFFFFF


def qos_dict(history='keep_last', depth=10, reliability='reliable', durability='volatile',
             deadline_ns=INFINITE_NS, lifespan_ns=INFINITE_NS, liveliness='automatic',
             lease_ns=INFINITE_NS, avoid_ros_namespace_conventions=False) -> dict:
    """One offered QoS profile as a plain dict in rosbag2's key order."""
    def dur(ns):
        sec, nsec = divmod(int(ns), 1_000_000_000)
        return {'sec': sec, 'nsec': nsec}
    return {
        'history': history, 'depth': int(depth), 'reliability': reliability,
        'durability': durability, 'deadline': dur(deadline_ns), 'lifespan': dur(lifespan_ns),
        'liveliness': liveliness, 'liveliness_lease_duration': dur(lease_ns),
        'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions),
    }


def qos_yaml(profiles: list[dict]) -> str:
    """YAML text of a list of QoS dicts (the channel's ``offered_qos_profiles``)."""
    if not profiles:
        return ''
    return yaml.safe_dump(list(profiles), sort_keys=False, default_flow_style=False).strip()


def parse_qos_yaml(text: str) -> list[dict]:
    """Inverse of :func:`qos_yaml`; tolerant of rosbag2's older integer enums ([] if unusable)."""
    if not text:
        return []
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return [d for d in data if isinstance(d, dict)] if isinstance(data, list) else []
