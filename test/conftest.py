"""Shared fixtures.

DDS isolation: every test session (and every xdist worker) takes its own ROS_DOMAIN_ID by holding
an exclusive lock file for it, so parallel runs on one host never see each other; discovery is
limited to localhost and ROS_HOME/ROS_LOG_DIR point into a temporary folder.  Tests that touch
DDS use the ``ros_env`` fixture (subprocesses inherit it through ``os.environ``) and wait on the
graph with :func:`wait_for` instead of sleeping.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def pytest_addoption(parser):
    parser.addoption('--run-slow', action='store_true', default=False,
                     help='also run tests marked slow (long reproduction runs)')


def pytest_collection_modifyitems(config, items):
    # Tests across processes over DDS depend on discovery and scheduling, which on a loaded
    # 2-core machine occasionally take longer than a test allows: one rerun, never more, and
    # the rerun is reported (a real fault fails twice).  Pure computations are never rerun.
    # RRS_RERUNS=0 shows the first failure itself (a rerun hides its traceback)
    dds = {'ros_env', 'spawn', 'rclpy_context'}
    reruns = int(os.environ.get('RRS_RERUNS', '1'))
    for item in items:
        if reruns and ('ros' in item.keywords or dds & set(getattr(item, 'fixturenames', ()))):
            item.add_marker(pytest.mark.flaky(reruns=reruns, reruns_delay=1))
    if config.getoption('--run-slow'):
        return
    skip = pytest.mark.skip(reason='slow reproduction run: opt in with --run-slow')
    for item in items:
        if 'slow' in item.keywords:
            item.add_marker(skip)


def _claim_domain_id():
    """Lock a free ROS_DOMAIN_ID in 1..100 for this process; returns (id, open lock file)."""
    from rod_rotor_sim.nodes.isolation import claim_domain_id
    return claim_domain_id(1, 100)


@pytest.fixture(scope='session')
def ros_env(tmp_path_factory):
    """Isolated ROS 2 environment for this session / xdist worker (sets ``os.environ``)."""
    domain, lock = _claim_domain_id()
    home = tmp_path_factory.mktemp('ros_home')
    env = {
        'ROS_DOMAIN_ID': str(domain),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'ROS_HOME': str(home),
        'ROS_LOG_DIR': str(home / 'log'),
        'RCUTILS_LOGGING_BUFFERED_STREAM': '0',
        'PYTHONUNBUFFERED': '1',
    }
    if 'VIRTUAL_ENV' in os.environ or sys.prefix != sys.base_prefix:
        env.setdefault('AMENT_PREFIX_PATH', os.environ.get('AMENT_PREFIX_PATH', sys.prefix))
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    yield env
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v
    lock.close()


@pytest.fixture
def rclpy_context(ros_env):
    """A fresh rclpy context for one test, shut down afterwards."""
    import rclpy
    from rclpy.context import Context
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def wait_for(predicate, timeout=20.0, spin=None, interval=0.02, what='condition'):
    """Poll ``predicate`` (spinning ``spin()`` in between) until true or raise after timeout."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if spin is not None:
            spin()
        if predicate():
            return True
        if spin is None:
            time.sleep(interval)
    raise AssertionError(f'timed out after {timeout:.0f} s waiting for {what}')


class NodeProcess:
    """A node started in its own process, stopped with a signal and reaped."""

    def __init__(self, args, env=None, cwd=None):
        self.args = [str(a) for a in args]
        self.proc = subprocess.Popen(self.args, env=env, cwd=cwd, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)

    def stop(self, sig=signal.SIGINT, timeout=15.0):
        """Send ``sig``; return (returncode, output).  Kills after ``timeout``."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            out, _ = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, _ = self.proc.communicate()
            raise AssertionError(f'{self.args[0]} did not stop on {sig!r}:\n{out}')
        return self.proc.returncode, out

    def exit_status(self, timeout=60.0):
        """Wait for the process to end by itself (reading its output meanwhile: a process
        writing into a full, unread pipe never exits); return (returncode, output).
        """
        try:
            out, _ = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, _ = self.proc.communicate()
            raise AssertionError(f'{self.args[0]} did not exit within {timeout} s:\n{out}')
        return self.proc.returncode, out


@pytest.fixture
def spawn(ros_env):
    """Start node processes with the isolated environment; all are stopped at teardown."""
    procs = []

    def _spawn(*args, cwd=None):
        p = NodeProcess(args, env=dict(os.environ), cwd=cwd)
        procs.append(p)
        return p

    yield _spawn
    for p in procs:
        if p.proc.poll() is None:
            try:
                p.stop(signal.SIGINT, timeout=10)
            except AssertionError:
                pass


def console_script(name: str) -> str:
    """Path of a console script installed next to the running interpreter."""
    path = Path(sys.executable).parent / name
    if not path.exists():
        pytest.fail(f'console script {name!r} is not installed: run `make test` (pip install)')
    return str(path)
