"""The package skeleton: config loading, the front end, colcon build + ament index lookup."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from rod_rotor_sim import params as P

REPO = Path(__file__).resolve().parent.parent


def test_paper_config_matches_model_md_dimensionless_values():
    """docs/MODEL.md 2.3 derived values are reproduced from the SI file (independent table)."""
    d = P.to_dimensionless(P.load_config('paper_rotor.yaml'))
    assert d.k11 == pytest.approx(0.43936, rel=1e-3)
    assert d.k14[0] == pytest.approx(-840.43, rel=1e-3)
    assert d.k14[1] == pytest.approx(+840.43, rel=1e-3)
    assert d.k44 == pytest.approx(2.3812e7, rel=1e-3)   # k44 = 2.0847e7 N m (beam theory)
    assert d.kb == pytest.approx(0.73227, rel=1e-3)
    assert d.kr == pytest.approx(0.73227, rel=1e-3)
    assert d.sigma1 == pytest.approx(1.6628, rel=1e-3)
    assert d.m_a + d.m_disk[0] == pytest.approx(1.0)          # masses sum to 2 (MODEL 2.4.1)
    assert d.j_polar[0] == pytest.approx(1.84556e5, rel=1e-3)
    assert d.ecc == (pytest.approx(0.3), pytest.approx(0.3))
    assert d.ld == 1.0
    assert d.scales.omega_ref == pytest.approx(224.29, rel=1e-4)
    assert d.scales.rpm_from_wbar(1.18) == pytest.approx(2528, abs=1.0)


def test_yaml_is_a_ros2_params_file_with_every_schema_key():
    flat = P.load_params_file(P.find_config())
    assert set(flat) == set(P.SCHEMA)


@pytest.mark.parametrize('text, message', [
    ('rotor: [1, 2', 'malformed YAML'),
    ('rotor: [1, 2', r"but got '<stream end>' \(line 1, column 13\)$"),    # one line: where
    ('- 1\n- 2\n', 'expected a ROS 2 params file'),
    ('node:\n  foo: 1\n', 'ros__parameters'),
    ('n:\n  ros__parameters:\n    bearing:\n      clearance: -1.0\n', 'below the minimum'),
    ('n:\n  ros__parameters:\n    speed_rpm: .nan\n', 'not finite'),
    ('n:\n  ros__parameters:\n    bearing:\n      model: magic\n', 'not one of'),
    ('n:\n  ros__parameters:\n    shaft:\n      disk_1:\n        position: 7.0\n', 'inside'),
    ('n:\n  ros__parameters:\n    integration:\n      alpha: 0.1\n', 'alpha'),
])
def test_bad_config_gives_a_clear_error(tmp_path, text, message):
    f = tmp_path / 'bad.yaml'
    f.write_text(text)
    with pytest.raises(P.ConfigError, match=message):
        P.load_config(f)


def test_missing_config_names_where_it_looked():
    with pytest.raises(P.ConfigError, match='not found'):
        P.load_config('no_such_rotor.yaml')


def test_set_options_parse_yaml_scalars_and_validate():
    opts = P.parse_set_options(['shaft.k44=2.0847e6', 'bearing.model=fdm'])
    assert opts == {'shaft.k44': 2.0847e6, 'bearing.model': 'fdm'}
    p = P.load_config(overrides=opts)
    assert P.to_dimensionless(p).k44 == pytest.approx(2.3812e6, rel=1e-3)
    with pytest.raises(P.ConfigError, match='unknown parameter'):
        P.load_config(overrides={'no.such': 1.0})


def test_shaft_stiffness_override_k11_only_is_the_paper_reading():
    base = P.to_dimensionless(P.load_config())
    d = P.to_dimensionless(P.load_config(overrides={'model.shaft_stiffness_k11': 3.0}))
    assert d.k11 == pytest.approx(3.0)
    assert d.k14 == base.k14 and d.k44 == base.k44


def test_shaft_stiffness_override_can_scale_the_whole_shaft_matrix():
    base = P.to_dimensionless(P.load_config())
    d = P.to_dimensionless(P.load_config(overrides={'model.shaft_stiffness_k11': 3.0,
                                                    'model.shaft_stiffness_mode': 'scale_all'}))
    ratio = 3.0 / base.k11
    assert d.k11 == pytest.approx(3.0)
    assert d.k14[0] == pytest.approx(base.k14[0] * ratio)
    assert d.k44 == pytest.approx(base.k44 * ratio)


def test_front_end_lists_every_command():
    out = subprocess.run([sys.executable, '-m', 'rod_rotor_sim.cli', '--help'],
                         capture_output=True, text=True, check=True).stdout
    for name in ('simulator', 'analyzer', 'recorder', 'replay', 'bearing', 'simulate',
                 'bifurcation', 'reproduce', 'mcap', 'demo'):
        assert name in out


NODE_EXECUTABLES = ('simulator', 'analyzer', 'recorder', 'replay')


@pytest.mark.timeout(300)
def test_colcon_build_installs_executables_where_ros2_run_looks(tmp_path):
    """A colcon build into a temp workspace; then the ament index lookup `ros2 run` performs."""
    colcon = shutil.which('colcon', path=str(Path(sys.executable).parent))
    if colcon is None:
        pytest.fail('colcon is not installed (requirements-test.txt)')
    src = tmp_path / 'src' / 'rod_rotor_sim'
    src.mkdir(parents=True)
    for name in ('package.xml', 'setup.py', 'setup.cfg', 'resource', 'config', 'rod_rotor_sim'):
        s = REPO / name
        (shutil.copytree if s.is_dir() else shutil.copy2)(
            s, src / name, **({'ignore': shutil.ignore_patterns('__pycache__')}
                              if s.is_dir() else {}))
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    r = subprocess.run([colcon, 'build', '--base-paths', str(tmp_path / 'src')],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=280)
    assert r.returncode == 0, r.stdout + r.stderr
    install = tmp_path / 'install' / 'rod_rotor_sim'
    lib = install / 'lib' / 'rod_rotor_sim'
    for exe in NODE_EXECUTABLES:
        assert (lib / exe).is_file() and os.access(lib / exe, os.X_OK), exe
    # The lookup `ros2 run rod_rotor_sim <exe>` does: ament index prefix -> lib/<pkg>/<exe>.
    probe = (
        'import os, sys\n'
        'from ament_index_python.packages import get_package_prefix, '
        'get_package_share_directory\n'
        'prefix = get_package_prefix("rod_rotor_sim")\n'
        'share = get_package_share_directory("rod_rotor_sim")\n'
        'print(prefix); print(share)\n'
        'assert os.path.isfile(os.path.join(share, "config", "paper_rotor.yaml"))\n'
        'assert os.path.isfile(os.path.join(share, "package.xml"))\n'
    )
    env2 = dict(os.environ, AMENT_PREFIX_PATH=f'{install}{os.pathsep}{sys.prefix}')
    r = subprocess.run([sys.executable, '-c', probe], env=env2, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    prefix, share = r.stdout.split()
    assert Path(prefix) == install
    assert Path(share) == install / 'share' / 'rod_rotor_sim'


def test_a_choice_written_off_or_no_is_refused_by_its_name_not_as_false():
    """YAML 1.1 reads ``off``/``no`` as booleans; for a parameter that takes names the user's
    text is kept (``--set``) or the message says what YAML did (a params file).
    """
    from rod_rotor_sim.params import ConfigError, load_config, parse_set_options
    assert parse_set_options(['integration.step_control=off']) == {
        'integration.step_control': 'off'}
    assert parse_set_options(['integration.step_control= fixed'])['integration.step_control'] \
        == 'fixed'
    with pytest.raises(ConfigError, match="'off' is not one of"):
        load_config('paper_rotor.yaml', parse_set_options(['integration.step_control=off']))
    with pytest.raises(ConfigError, match='YAML read a boolean'):
        load_config('paper_rotor.yaml', {'integration.step_control': False})
