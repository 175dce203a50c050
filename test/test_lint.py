"""The ament lint tests a ROS 2 Python package is expected to have (ament_flake8, ament_pep257),
run on the package, the tests and the benchmarks.
"""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PATHS = [str(ROOT / d) for d in ('rod_rotor_sim', 'test', 'benchmarks')] + [str(ROOT / 'setup.py')]

# pydocstyle codes ament_pep257 checks that this project's docstring layout does not follow, and
# why: the summary starts on the first line (PEP 257's own example; ament's default asks for the
# second, D213) and may wrap onto a second line (D205, D400, D415); summaries describe rather than
# command (D401); numpy-style sections need not list every argument nor end with a blank line
# (D413, D417).  Everything else of ament's convention is enforced.
PEP257_IGNORE = ['D100', 'D101', 'D102', 'D103', 'D104', 'D105', 'D106', 'D107', 'D203', 'D404',
                 'D213', 'D205', 'D400', 'D415', 'D401', 'D413', 'D417']


@pytest.mark.linter
def test_flake8():
    # in a process of its own: flake8 forks a worker pool, and a fork of a pytest worker that
    # has run rclpy (DDS threads) can deadlock (seen: the pool hung until the 600 s timeout)
    res = subprocess.run([sys.executable, '-m', 'ament_flake8.main', *PATHS],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, f'flake8 errors:\n{res.stdout}\n{res.stderr}'


@pytest.mark.linter
def test_pep257():
    from ament_pep257.main import main
    rc = main(argv=['--ignore', *PEP257_IGNORE, '--', *PATHS])
    assert rc == 0, 'pep257 errors: see the output above'
