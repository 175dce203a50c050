"""`rod-rotor-sim simulate` end to end (in-process)."""
import numpy as np

from rod_rotor_sim import cli


def test_simulate_writes_npz_and_summary(tmp_path, capsys):
    out = tmp_path / 'run.npz'
    rc = cli.main(['simulate', '--config', 'config/paper_rotor.yaml', '--speed', '1.0',
                   '--revs', '3', '--steps-per-rev', '64', '--integrator', 'improved-newmark',
                   '--bearing', 'short', '--set', 'unbalance.disk_2.phase_deg=90', '--out',
                   str(out)])
    assert rc == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert 'p-p' in line and 'max eps' in line and 'contacts 0' in line
    d = np.load(out)
    assert len(d['t']) == 192 and abs(d['angle'][-1] - 6 * np.pi) < 1e-9
    np.testing.assert_allclose(d['yA'], d['yA_dimless'] * 0.000195)
    assert d['events'].shape == (0,)
    assert not np.allclose(d['xO1'], d['xO2'])        # the 90 deg phase from --set acted


def test_simulate_csv_with_contacts(tmp_path, capsys):
    out = tmp_path / 'run.csv'
    rc = cli.main(['simulate', '--speed-rpm', '0', '--revs', '20', '--steps-per-rev', '256',
                   '--bearing', 'none', '--out', str(out)])
    assert rc == 0
    text = out.read_text()
    assert '# event time=' in text and 'station=A' in text
    header = [ln for ln in text.splitlines() if not ln.startswith('#')][0].split(',')
    assert header[:4] == ['t', 'angle', 'speed_rpm', 'xA'] and len(header) == 27


def test_simulate_config_errors_exit_2(capsys):
    assert cli.main(['simulate', '--set', 'shaft.k44=-1', '--revs', '1']) == 2
    assert 'shaft.k44' in capsys.readouterr().err
    assert cli.main(['simulate', '--config', 'nonexistent.yaml']) == 2


def test_front_end_defaults_to_one_blas_thread_unless_set():
    import os
    import subprocess
    import sys
    code = ('import sys, os, rod_rotor_sim.cli; '
            'print(os.environ["OPENBLAS_NUM_THREADS"], os.environ["OMP_NUM_THREADS"], '
            '"numpy" in sys.modules)')
    env = {k: v for k, v in os.environ.items()
           if k not in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS')}
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ['1', '1', 'False']          # set before numpy is imported
    env['OPENBLAS_NUM_THREADS'] = '2'
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[0] == '2'                       # the user's choice wins
