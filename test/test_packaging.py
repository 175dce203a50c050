"""Packaging: ``pip install .`` brings the pinned runtime dependencies (the same pins as
requirements.txt), the ROS wheels are an extra, and the wheel carries the data files.
"""
import ast
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from test_wheel import build_wheel, copy_sources

ROOT = Path(__file__).resolve().parents[1]


def _setup_lists():
    tree = ast.parse((ROOT / 'setup.py').read_text())
    out = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.List):
            out[node.targets[0].id] = [ast.literal_eval(e) for e in node.value.elts]
    return out


def _requirements(name):
    lines = (ROOT / name).read_text().splitlines()
    return [ln.split('#')[0].strip() for ln in lines
            if ln.split('#')[0].strip() and not ln.startswith('-r')]


def test_setup_pins_are_the_requirements_pins():
    lists = _setup_lists()
    pinned = sorted(_requirements('requirements.txt'))
    assert sorted(lists['RUNTIME'] + lists['ROS_WHEELS']) == pinned
    # the ROS-native path installs exactly the runtime pins that have no rosdep key
    native = set(_requirements('requirements-native.txt'))
    assert native <= set(lists['RUNTIME'])
    assert not any(r.startswith('ros-') for r in lists['RUNTIME'])


def test_wheel_declares_the_dependencies_and_carries_the_data(tmp_path):
    # built from a copy: a build in the working tree writes build/ and the egg-info there
    wheel = build_wheel(copy_sources(tmp_path / 'src'), tmp_path)
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        meta = z.read(next(n for n in names if n.endswith('METADATA'))).decode()
    requires = [ln.split(':', 1)[1].strip() for ln in meta.splitlines()
                if ln.startswith('Requires-Dist:')]
    assert any(r.startswith('numpy==') for r in requires)
    assert any(r.startswith('ros-jazzy-rclpy') and 'extra == "ros"' in r for r in requires)
    assert 'rod_rotor_sim/bearing/data/fast_table.npz' in names
    assert any(n.endswith('share/rod_rotor_sim/config/paper_rotor.yaml') for n in names)
    assert any(n.endswith('share/ament_index/resource_index/packages/rod_rotor_sim')
               for n in names)


@pytest.mark.slow
def test_pip_install_in_a_fresh_venv_runs_simulate(tmp_path):
    """The issue's acceptance check: ``pip install .`` alone, then ``rod-rotor-sim simulate``."""
    venv = tmp_path / 'venv'
    subprocess.run([sys.executable, '-m', 'venv', str(venv)], check=True)
    py = venv / 'bin' / 'python'
    subprocess.run([str(py), '-m', 'pip', 'install', '-q', f'{copy_sources(tmp_path / "src")}/'],
                   check=True, timeout=900, cwd=tmp_path)
    env = {k: v for k, v in os.environ.items() if k not in ('PYTHONPATH', 'VIRTUAL_ENV')}
    res = subprocess.run([str(venv / 'bin' / 'rod-rotor-sim'), 'simulate', '--revs', '5',
                          '--out', str(tmp_path / 'run.npz')], capture_output=True, text=True,
                         env=env, cwd=tmp_path, timeout=600)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / 'run.npz').stat().st_size > 0
