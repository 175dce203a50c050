"""The package's layers import downwards only (docs/ARCHITECTURE.md), the physics core imports
no ROS, package.xml declares every ROS package the code imports, and no file of the project
names a path of a development machine.
"""
import ast
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / 'rod_rotor_sim'

#: bottom to top; a module may import its own layer and any layer below it
LAYERS = ('params', 'bearing', 'rotor', 'analysis', 'recording', 'nodes', 'scenario', 'cli')
#: private utilities of the bottom layer (no project imports of their own)
BASE_MODULES = {'rod_rotor_sim', 'rod_rotor_sim._jit', 'rod_rotor_sim._lazy',
                'rod_rotor_sim._threads', 'rod_rotor_sim._stamps', 'rod_rotor_sim._gc'}
ROS_FREE = ('params', 'bearing', 'rotor', 'analysis', 'recording')
ROS_MODULES = re.compile(r'^(rclpy|ament_index_python|\w+_msgs|\w+_srvs|\w+_interfaces)$')
#: what 'no ROS' means for the core: no rclpy/DDS, no message types (the ament index is a file
#: lookup)
ROS_RUNTIME = re.compile(r'^(rclpy|\w+_msgs|\w+_srvs|\w+_interfaces)$')


def _modules():
    for path in sorted(PKG.rglob('*.py')):
        rel = path.relative_to(ROOT).with_suffix('')
        parts = list(rel.parts)
        if parts[-1] == '__init__':
            parts = parts[:-1]
        yield path, '.'.join(parts)


def _imports(path: Path, module: str):
    """Absolute names of every module ``path`` imports (top level and inside functions)."""
    tree = ast.parse(path.read_text(), str(path))
    package = module if path.name == '__init__.py' else module.rsplit('.', 1)[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')
                base = base[:len(base) - node.level + 1]
                name = '.'.join(base + ([node.module] if node.module else []))
            else:
                name = node.module
            yield name, node.lineno
            for a in node.names:            # 'from pkg import module'
                yield f'{name}.{a.name}', node.lineno
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr == 'import_module' and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            yield node.args[0].value, node.lineno


def layer_of(module: str) -> int | None:
    """Layer index of a project module; -1 for the base utilities; None outside the project."""
    if not module.startswith('rod_rotor_sim'):
        return None
    if module in BASE_MODULES:
        return -1
    top = module.split('.')[1]
    if top in LAYERS:
        return LAYERS.index(top)
    if top.startswith('_') and f'rod_rotor_sim.{top}' in BASE_MODULES:
        return -1
    raise AssertionError(f'{module}: not in any layer of {LAYERS}')


def upward_imports():
    bad = []
    for path, module in _modules():
        own = layer_of(module)
        for name, line in _imports(path, module):
            target = layer_of(name)
            if target is not None and target > own:
                here = LAYERS[own] if own >= 0 else 'base'
                bad.append(f'{path.relative_to(ROOT)}:{line}: {module} ({here}) '
                           f'imports {name} ({LAYERS[target]})')
    return bad


def test_every_module_belongs_to_a_layer():
    for _path, module in _modules():
        layer_of(module)


def test_no_module_imports_a_layer_above_its_own():
    assert upward_imports() == []


def test_the_checker_sees_an_upward_import(tmp_path, monkeypatch):
    # the check itself can fail: a fake module in 'rotor' importing the CLI is caught
    fake = tmp_path / 'rod_rotor_sim' / 'rotor' / 'bad.py'
    fake.parent.mkdir(parents=True)
    fake.write_text('from ..cli import main\nimport importlib\n'
                    "importlib.import_module('rod_rotor_sim.nodes.simulator')\n")
    names = [n for n, _ in _imports(fake, 'rod_rotor_sim.rotor.bad')]
    assert 'rod_rotor_sim.cli' in names and 'rod_rotor_sim.nodes.simulator' in names
    assert max(layer_of(n) for n in names if layer_of(n) is not None) > layer_of(
        'rod_rotor_sim.rotor.bad')


def test_nodes_do_not_import_each_other():
    nodes = {m for _p, m in _modules() if m.startswith('rod_rotor_sim.nodes.')}
    executables = {'rod_rotor_sim.nodes.' + n
                   for n in ('simulator', 'analyzer', 'recorder', 'replay')}
    for path, module in _modules():
        if module in executables:
            for name, line in _imports(path, module):
                assert name not in executables or name == module, \
                    f'{path.name}:{line} imports the node {name}; share code via nodes.common'
    assert executables <= nodes


@pytest.mark.parametrize('layer', ROS_FREE)
def test_the_core_imports_no_ros(layer):
    for path, module in _modules():
        if module.split('.')[1:2] == [layer]:
            for name, line in _imports(path, module):
                assert not ROS_RUNTIME.match(name.split('.')[0]), \
                    f'{path.relative_to(ROOT)}:{line} imports {name}'


def test_package_xml_declares_every_ros_package_imported():
    xml = ET.parse(ROOT / 'package.xml').getroot()
    declared = {e.text.strip() for e in xml if e.tag.endswith('depend') and e.text}
    used = set()
    for path, module in _modules():
        for name, _line in _imports(path, module):
            top = name.split('.')[0]
            if ROS_MODULES.match(top):
                used.add(top)
    assert used, 'the scan found no ROS imports at all'
    assert sorted(used - declared) == []


ABSOLUTE = re.compile(r'(?<![\w.])/(?:work|home|Users|root|mnt)/[\w.-]+')
SCANNED = ('.py', '.md', '.yaml', '.cfg', '.txt', '.xml', '.toml', '.ini', '')


def test_no_development_machine_path_in_the_tree():
    hits = []
    for path in ROOT.rglob('*'):
        rel = path.relative_to(ROOT)
        skipped = ('.git', '.venv', 'build', 'install', 'log', 'runs')
        if (not path.is_file() or rel.parts[0] in skipped
                or rel.parts[0].startswith('.') and rel.parts[0] != '.ci'
                or path.suffix not in SCANNED or path.stat().st_size > 2_000_000):
            continue
        for k, line in enumerate(path.read_text(errors='replace').splitlines(), 1):
            if ABSOLUTE.search(line) and 'noqa: abs-path' not in line:
                hits.append(f'{rel}:{k}: {line.strip()[:100]}')
    assert hits == []


def test_docs_links_stay_in_the_repository():
    bad = []
    for md in list(ROOT.glob('*.md')) + list((ROOT / 'docs').rglob('*.md')):
        for target in re.findall(r'\]\(([^)#\s]+)', md.read_text()):
            if re.match(r'[a-z]+://', target):
                continue
            dest = (md.parent / target).resolve()
            if not str(dest).startswith(str(ROOT)) or not dest.exists():
                bad.append(f'{md.relative_to(ROOT)} -> {target}')
        if '../shared' in md.read_text():
            bad.append(f'{md.relative_to(ROOT)} points at ../shared (not in a clone)')
    assert bad == []
