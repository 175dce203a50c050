"""Streamed `simulate` output (cli.run_output): same files as the in-memory writer, flags."""
import zipfile

import numpy as np
import pytest

from rod_rotor_sim import cli
from rod_rotor_sim.cli.run_output import CHUNK, RunSummary, RunWriter, columns
from rod_rotor_sim.params.vocabulary import DOF_NAMES
from rod_rotor_sim.rotor import ContactEvent


def _blocks(rng, sizes):
    for n in sizes:
        yield (rng.random(n), rng.random(n), rng.random(n), rng.normal(size=(n, 12)),
               rng.normal(size=(n, 12)))


def _reference(blocks):
    cols = [np.concatenate(c) for c in zip(*blocks)]
    t, ang, rpm, q, qd = cols
    data = {'t': t, 'angle': ang, 'speed_rpm': rpm}
    data.update({n: q[:, i] for i, n in enumerate(DOF_NAMES)})
    data.update({n + '_dimless': qd[:, i] for i, n in enumerate(DOF_NAMES)})
    return data


EVENTS = [ContactEvent(0.5, 'A', 1.01, 2e-6, 30.0, 'start'),
          ContactEvent(0.6, 'A', 1.02, 4e-6, 60.0, 'end')]


@pytest.mark.parametrize('compress', [False, True])
def test_streamed_npz_equals_in_memory_savez(tmp_path, compress):
    rng = np.random.default_rng(3)
    blocks = list(_blocks(rng, [700, 1, 0, 4096, 333]))
    w = RunWriter(tmp_path / 'run.npz', DOF_NAMES, compress=compress)
    for b in blocks:
        w.append(*b)
    w.close(EVENTS)
    ref = _reference(blocks)
    with np.load(tmp_path / 'run.npz') as z:
        assert list(z.files) == ['events'] + columns(DOF_NAMES)
        for k, v in ref.items():
            assert z[k].dtype == np.float64 and np.array_equal(z[k], v), k
        ev = z['events']
        assert ev['station'].tolist() == ['A', 'A'] and ev['kind'].tolist() == ['start', 'end']
        assert ev['normal_force_n'].tolist() == [30.0, 60.0]
    with zipfile.ZipFile(tmp_path / 'run.npz') as zf:
        kinds = {i.compress_type for i in zf.infolist()}
    assert kinds == ({zipfile.ZIP_DEFLATED} if compress else {zipfile.ZIP_STORED})
    assert [p.name for p in tmp_path.iterdir()] == ['run.npz']      # spools removed


def test_streamed_npz_float32_keeps_time_and_angle_double(tmp_path):
    rng = np.random.default_rng(4)
    blocks = list(_blocks(rng, [100, 50]))
    w = RunWriter(tmp_path / 'run.npz', DOF_NAMES, float32=True)
    for b in blocks:
        w.append(*b)
    w.close([])
    ref = _reference(blocks)
    with np.load(tmp_path / 'run.npz') as z:
        assert z['t'].dtype == z['angle'].dtype == np.float64
        assert np.array_equal(z['t'], ref['t'])
        assert z['xA'].dtype == z['yB_dimless'].dtype == z['speed_rpm'].dtype == np.float32
        assert np.array_equal(z['xA'], ref['xA'].astype(np.float32))
        assert z['events'].shape == (0,)


def test_streamed_csv_equals_in_memory_savetxt(tmp_path):
    rng = np.random.default_rng(5)
    blocks = list(_blocks(rng, [10, 7]))
    w = RunWriter(tmp_path / 'run.csv', DOF_NAMES)
    for b in blocks:
        w.append(*b)
    w.close(EVENTS)
    ref = _reference(blocks)
    ref_path = tmp_path / 'ref.csv'
    with open(ref_path, 'w') as fh:         # the former in-memory writer
        for e in EVENTS:
            fh.write(f'# event time={e.time:.9g} station={e.station} kind={e.kind} '
                     f'eps={e.eps:.6g} penetration_m={e.penetration_m:.6g} '
                     f'normal_force_n={e.normal_force_n:.6g}\n')
        np.savetxt(fh, np.column_stack(list(ref.values())), delimiter=',',
                   header=','.join(ref), comments='', fmt='%.10g')
    assert (tmp_path / 'run.csv').read_text() == ref_path.read_text()


def test_summary_matches_ptp_of_the_last_half_and_early_stop():
    rng = np.random.default_rng(6)
    n = 5 * CHUNK + 123
    q = rng.normal(size=(n, 12))
    qd = rng.normal(size=(n, 12))
    st = {'A': (0, 1), 'O1': (2, 3), 'B': (10, 11)}
    s = RunSummary(n, st, ((0, 1), (10, 11)))
    for a, b in ((0, 17), (17, 2000), (2000, 2001), (2001, n)):
        s.add(q[a:b], qd[a:b])
    pp = s.peak_to_peak()
    for k, (ix, iy) in st.items():
        assert pp[k] == (np.ptp(q[n // 2:, ix]), np.ptp(q[n // 2:, iy]))
    assert np.array_equal(s.eps_max, np.hypot(qd[:, [0, 10]], qd[:, [1, 11]]).max(axis=0))
    # stopped early (divergence): last half from the chunk holding done // 2
    done = 3 * CHUNK + 5
    s = RunSummary(n, st, ((0, 1), (10, 11)))
    s.add(q[:1000], qd[:1000])
    s.add(q[1000:done], qd[1000:done])
    c0 = (done // 2) // CHUNK * CHUNK
    assert s.peak_to_peak()['O1'] == (np.ptp(q[c0:done, 2]), np.ptp(q[c0:done, 3]))


def test_simulate_default_npz_is_stored_and_matches_the_simulation(tmp_path, capsys):
    from rod_rotor_sim.params import load_config, to_dimensionless
    from rod_rotor_sim.rotor import Simulation
    out = tmp_path / 'run.npz'
    args = ['simulate', '--speed', '1.1', '--revs', '4', '--steps-per-rev', '64',
            '--bearing', 'short', '--out', str(out)]
    assert cli.main(args) == 0
    p = load_config('config/paper_rotor.yaml')
    p = p.with_updates({'speed_rpm': to_dimensionless(p).scales.rpm_from_wbar(1.1)})
    b = Simulation(p, bearing='short', steps_per_rev=64).advance(256)
    with np.load(out) as z:
        assert np.array_equal(z['xA'], b.q[:, 0]) and np.array_equal(z['t'], b.t)
    with zipfile.ZipFile(out) as zf:
        assert {i.compress_type for i in zf.infolist()} == {zipfile.ZIP_STORED}
    out32 = tmp_path / 'run32.npz'
    assert cli.main(args[:-1] + [str(out32), '--float32', '--compress']) == 0
    with np.load(out32) as z:
        assert z['xA'].dtype == np.float32
        np.testing.assert_array_equal(z['xA'], b.q[:, 0].astype(np.float32))
    assert out32.stat().st_size < 0.6 * out.stat().st_size
