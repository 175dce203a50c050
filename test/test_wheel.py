"""The package as users install it (issue 18): the wheel, installed into a fresh virtual
environment with the source tree NOT importable, carries every module and data file of
``rod_rotor_sim/`` (and no ``benchmarks``); every console script answers ``--help``;
``scenario list/check`` find the shipped scenarios in ``<venv>/share``; an offline scenario
runs and writes its recording.

The fresh environment does not download the dependencies again: a ``.pth`` file makes the
project's own site-packages directories visible *after* its own (plain path lines, so their
``.pth`` files -- the editable install's finder among them -- are not run).  The source tree is
copied first, so the build writes nothing into the shared working tree.
"""
from __future__ import annotations

import configparser
import json
import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = 'rod_rotor_sim'
#: what setup.py reads (the build is made from a copy of these)
SOURCES = ('package.xml', 'setup.py', 'setup.cfg', 'resource', 'config', 'scenarios', PACKAGE)
_IGNORE = shutil.ignore_patterns('__pycache__', '*.pyc', '*.nbi', '*.nbc', '*.egg-info')


def copy_sources(dest: Path) -> Path:
    """Copy what the build reads (modification times kept) to ``dest``; returns ``dest``."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in SOURCES:
        s = ROOT / name
        if s.is_dir():
            shutil.copytree(s, dest / name, ignore=_IGNORE)
        else:
            shutil.copy2(s, dest / name)
    return dest


def _can_build_without_isolation() -> bool:
    # setuptools >= 70.1 has bdist_wheel itself; older ones need the `wheel` package
    import importlib.util
    try:
        import setuptools
    except ImportError:
        return False
    major, minor = (int(x) for x in setuptools.__version__.split('.')[:2])
    return (major, minor) >= (70, 1) or importlib.util.find_spec('wheel') is not None


def build_wheel(src: Path, out: Path) -> Path:
    """``pip wheel --no-deps`` of the source copy ``src`` into ``out``; returns the wheel."""
    cmd = [sys.executable, '-m', 'pip', 'wheel', '--no-deps', '-q', '-w', str(out), f'{src}/']
    if _can_build_without_isolation():
        cmd.insert(4, '--no-build-isolation')
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=src, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    return next(out.glob(f'{PACKAGE}-*.whl'))


def _dependency_paths() -> list[str]:
    """This interpreter's package directories, without any from which the source tree's
    ``rod_rotor_sim`` is importable (the source root, a legacy editable path).
    """
    out = []
    for p in sys.path:
        path = Path(p or '.').resolve()
        if (path.is_dir() and path.name in ('site-packages', 'dist-packages')
                and not (path / PACKAGE).exists() and str(path) not in out):
            out.append(str(path))
    return out


@dataclass
class Installed:
    venv: Path
    site: Path          # the venv's site-packages
    src: Path           # the copy the wheel was built from
    wheel: Path
    env: dict
    work: Path          # a temporary cwd outside the source tree

    def run(self, *args, timeout=120, cwd=None):
        """Run ``<venv>/bin/<args[0]> args[1:]`` in the user's environment of the venv."""
        exe = self.venv / 'bin' / args[0]
        return subprocess.run([str(exe), *map(str, args[1:])], capture_output=True, text=True,
                              env=self.env, cwd=cwd or self.work, timeout=timeout)


def _share_numba_cache(src: Path, site: Path) -> int:
    """Give the installed modules the source tree's numba cache (returns the files copied).

    A fresh install compiles the rotor and film kernels for ~50 CPU-s; the source tree has
    them compiled already.  numba keys a cache index on its source file's (mtime, size) and
    ``_jit`` adds the dependency files' SHA-256, so the installed copies get the sources'
    mtimes; an entry for another version of a file is simply not used (it then compiles).
    """
    n = 0
    for cache in (ROOT / PACKAGE).rglob('__pycache__'):
        rel = cache.parent.relative_to(ROOT)
        files = [f for f in cache.iterdir() if f.suffix in ('.nbi', '.nbc')]
        if not files or not (site / rel).is_dir():
            continue
        (site / rel / '__pycache__').mkdir(exist_ok=True)
        for f in files:
            shutil.copy2(f, site / rel / '__pycache__' / f.name)
            n += 1
    for py in (src / PACKAGE).rglob('*.py'):
        target = site / py.relative_to(src)
        if target.is_file():
            st = py.stat()
            os.utime(target, ns=(st.st_atime_ns, st.st_mtime_ns))
    return n


def _warm_source_cache() -> None:
    # load (or compile once, for every test) the kernels the offline rig uses, in this tree
    from rod_rotor_sim.params import load_config
    from rod_rotor_sim.rotor import Simulation
    Simulation(load_config('paper_rotor.yaml'), bearing='fast').advance(2)


def _install(base: Path) -> tuple[Path, Path, Path, Path]:
    """Build the wheel and install it into ``base/venv``: (venv, site, src, wheel)."""
    src = copy_sources(base / 'src')
    wheel = build_wheel(src, base / 'dist')
    venv = base / 'venv'
    subprocess.run([sys.executable, '-m', 'venv', '--without-pip', str(venv)], check=True,
                   timeout=120)
    py = venv / 'bin' / 'python'
    res = subprocess.run([sys.executable, '-m', 'pip', '--python', str(py), 'install', '-q',
                          '--no-deps', '--no-index', str(wheel)], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    site = Path(subprocess.run([str(py), '-c', 'import sysconfig; '
                                'print(sysconfig.get_path("purelib"))'], capture_output=True,
                               text=True, check=True).stdout.strip())
    (site / 'zz_project_dependencies.pth').write_text('\n'.join(_dependency_paths()) + '\n')
    _warm_source_cache()
    _share_numba_cache(src, site)
    return venv, site, src, wheel


@pytest.fixture(scope='module')
def installed(tmp_path_factory) -> Installed:
    base = tmp_path_factory.mktemp('wheel')
    run_id = os.environ.get('PYTEST_XDIST_TESTRUNUID')
    if run_id is None:
        venv, site, src, wheel = _install(base)
    else:
        # xdist may give this module's tests to both workers: one install for the run, made
        # by the first worker under a lock (the workers' temp dirs share a parent)
        import fcntl
        shared = tmp_path_factory.getbasetemp().parent / f'wheel-{run_id}'
        shared.mkdir(exist_ok=True)
        with open(shared / 'lock', 'w') as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if not (shared / 'ready').exists():
                for part in ('src', 'dist', 'venv'):     # of a worker's failed attempt
                    shutil.rmtree(shared / part, ignore_errors=True)
                _install(shared)
                (shared / 'ready').write_text('')
        venv, src = shared / 'venv', shared / 'src'
        site = next((venv / 'lib').glob('python*/site-packages'))
        wheel = next((shared / 'dist').glob(f'{PACKAGE}-*.whl'))
    work = base / 'work'
    work.mkdir()
    env = {k: v for k, v in os.environ.items()
           if k not in ('PYTHONPATH', 'PYTHONHOME', 'PYTHONSTARTUP', 'NUMBA_CACHE_DIR')}
    # LD_LIBRARY_PATH is kept: the ROS wheels' bootstrapper set it for this interpreter's
    # libraries (a ROS install's setup script, likewise), which the venv borrows
    env.update(VIRTUAL_ENV=str(venv), PATH=f'{venv / "bin"}{os.pathsep}{env.get("PATH", "")}',
               ROS_HOME=str(base / 'ros_home'), ROS_LOG_DIR=str(base / 'ros_home' / 'log'),
               MPLBACKEND='Agg',
               # the ROS packages of this install (ament index), after the venv's own share
               AMENT_PREFIX_PATH=os.pathsep.join(
                   [str(venv), os.environ.get('AMENT_PREFIX_PATH', sys.prefix)]))
    return Installed(venv, site, src, wheel, env, work)


def _source_files(src: Path) -> set[str]:
    """Every module and package data file of the source package (relative paths)."""
    pkg = src / PACKAGE
    files = {p.relative_to(src).as_posix() for p in pkg.rglob('*.py')}
    files |= {p.relative_to(src).as_posix() for p in (pkg / 'bearing' / 'data').glob('*.npz')}
    return files


def _modules(src: Path) -> list[str]:
    mods = []
    for p in sorted((src / PACKAGE).rglob('*.py')):
        parts = list(p.relative_to(src).with_suffix('').parts)
        if parts[-1] == '__main__':
            continue                    # running it is the CLI, not an import
        if parts[-1] == '__init__':
            parts.pop()
        mods.append('.'.join(parts))
    return mods


def test_every_module_and_data_file_is_installed_and_benchmarks_is_not(installed):
    wanted = _source_files(installed.src)
    assert 'rod_rotor_sim/scenario/__init__.py' in wanted             # a regular package
    assert 'rod_rotor_sim/bearing/data/fast_table.npz' in wanted
    have = {p.relative_to(installed.site).as_posix()
            for p in (installed.site / PACKAGE).rglob('*') if p.is_file()
            and '__pycache__' not in p.parts}
    assert sorted(wanted - have) == []
    assert not (installed.site / 'benchmarks').exists()
    with zipfile.ZipFile(installed.wheel) as z:
        assert not [n for n in z.namelist() if n.startswith('benchmarks/')]
        top = z.read(next(n for n in z.namelist() if n.endswith('top_level.txt'))).decode()
    assert top.split() == [PACKAGE]
    share = installed.venv / 'share' / PACKAGE
    assert (share / 'package.xml').is_file()
    for sub in ('config', 'scenarios'):
        assert sorted(p.name for p in (share / sub).glob('*.yaml')) == sorted(
            p.name for p in (installed.src / sub).glob('*.yaml')), sub
    assert (installed.venv / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / PACKAGE).is_file()
    # every module imports from the venv alone: the source tree is not on the path
    probe = textwrap.dedent('''
        import importlib, importlib.util, json, sys
        out = {'benchmarks': importlib.util.find_spec('benchmarks') is not None, 'files': {}}
        for name in sys.argv[1:]:
            out['files'][name] = importlib.import_module(name).__file__
        print(json.dumps(out))
    ''')
    mods = _modules(installed.src)
    res = installed.run('python', '-c', probe, *mods, timeout=180)
    assert res.returncode == 0, res.stderr
    got = json.loads(res.stdout.strip().splitlines()[-1])
    assert not got['benchmarks']
    site = str(installed.site.resolve())
    outside = {m: f for m, f in got['files'].items() if not str(Path(f).resolve()).startswith(
        site + os.sep)}
    assert outside == {}
    assert set(got['files']) == set(mods)


def _console_scripts(wheel: Path) -> dict[str, str]:
    with zipfile.ZipFile(wheel) as z:
        text = z.read(next(n for n in z.namelist()
                           if n.endswith('.dist-info/entry_points.txt'))).decode()
    cp = configparser.ConfigParser()
    cp.read_string(text)
    return dict(cp['console_scripts'])


def test_every_console_script_answers_help(installed):
    scripts = _console_scripts(installed.wheel)
    assert {'rod-rotor-sim', 'simulator', 'analyzer', 'recorder', 'replay'} <= set(scripts)
    procs = {}
    for name in sorted(scripts):            # all at once: each is mostly its imports
        assert (installed.venv / 'bin' / name).is_file(), name
        procs[name] = subprocess.Popen([str(installed.venv / 'bin' / name), '--help'],
                                       stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                       text=True, env=installed.env, cwd=installed.work)
    failed = {}
    for name, p in procs.items():
        try:
            out, err = p.communicate(timeout=120)
        except subprocess.TimeoutExpired:      # a node that started instead of helping
            p.kill()
            out, err = p.communicate()
            failed[name] = 'did not return (started instead of printing its usage)'
            continue
        if p.returncode != 0 or 'usage:' not in out:
            failed[name] = f'rc {p.returncode}: {(err or out).strip()[-400:]}'
    assert failed == {}


def test_scenario_list_and_check_use_the_installed_share_dir(installed):
    shipped = sorted(p.stem for p in (installed.src / 'scenarios').glob('*.yaml'))
    res = installed.run('rod-rotor-sim', 'scenario', 'list')
    assert res.returncode == 0, res.stderr
    listed = sorted(ln.split()[0] for ln in res.stdout.splitlines() if ln.strip())
    assert listed == shipped
    res = installed.run('rod-rotor-sim', 'scenario', 'check', 'demo')
    assert res.returncode == 0, res.stderr
    where = installed.venv / 'share' / PACKAGE / 'scenarios' / 'demo.yaml'
    assert res.stdout.startswith(f'{where}: ok: demo, '), res.stdout
    res = installed.run('rod-rotor-sim', 'scenario', 'check', 'no_such_scenario')
    assert res.returncode == 2 and 'not found' in res.stderr and 'demo' in res.stderr


# One plateau that settles (the summary wants >= 160 revolutions of it) with a probe fault set
# at its start: a parameter change and a ground-truth label in the file.
SHORT = '''
scenario:
  name: wheel_check
  description: >
    The installed package's offline check: the paper's rotor at wbar 1.0 with probe noise.
  config: paper_rotor.yaml
  bearing: fast
  simulator:
    speed_rpm: 2141.8
  phases:
    - label: steady 1X response with probe noise
      fault: probe_noise
      set: {probes.noise_v: 0.01}
      hold_s: 5.5
'''


def test_an_offline_scenario_runs_from_the_installed_package(installed):
    (installed.work / 'wheel_check.yaml').write_text(SHORT)
    out = installed.work / 'offline'
    res = installed.run('rod-rotor-sim', 'scenario', 'run', 'wheel_check.yaml', '--offline',
                        '--out', out, '--no-plots', timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert 'offline back-end' in res.stdout
    mcap = out / 'wheel_check.mcap'
    phases = json.loads((out / 'phases.json').read_text())
    assert phases['backend'] == 'offline' and phases['exit_code_of_the_run'] == 0
    assert phases['sim_s'] == pytest.approx(5.5, abs=0.05)
    # the file read back with the installed package (the reader of `mcap info`)
    res = installed.run('rod-rotor-sim', 'mcap', 'info', mcap)
    assert res.returncode == 0, res.stderr
    for topic in ('/rotor/bearing_a/probes', '/rotor/waveform', '/rotor/scenario/label',
                  '/parameter_events', '/diagnostics', '/clock'):
        assert topic in res.stdout, topic
