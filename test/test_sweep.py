"""Bifurcation sweeps on the real rotor: determinism across workers, parameter mapping, CLI."""
import csv

import numpy as np
import pytest

from rod_rotor_sim.analysis import sweep
from rod_rotor_sim.params import contact_to_dimensionless, load_config, to_dimensionless

BEARING = 'short'        # compiled closed-form kernel: the cheapest film model for tests


def test_chunk_layout_covers_every_point_once():
    for n, chunks, lead in [(200, 8, 2), (7, 3, 1), (5, 8, 2), (1, 1, 0)]:
        lay = sweep.chunk_layout(n, chunks, lead)
        reported = [i for _, r, b in lay for i in range(r, b)]
        assert reported == list(range(n))
        assert lay[0][0] == 0
        for a, r, _ in lay[1:]:
            assert r - a == min(lead, r)
    # the default layout depends on the sweep only, not on the machine
    assert sweep.default_chunks(200, 'continuation') == 8
    assert sweep.default_chunks(200, 'restart') == 50


def test_paper_parameters_map_to_si():
    p = load_config('paper_rotor.yaml')
    sc = to_dimensionless(p).scales
    upd = sweep.si_updates('contact-stiffness', 0.7, p)
    kb, kr = contact_to_dimensionless(sc, upd['contact.kb'], upd['contact.kr'])
    assert kb == pytest.approx(0.7) and kr == pytest.approx(0.7)
    upd = sweep.si_updates('speed', 1.18, p)
    assert sc.wbar_from_rpm(upd['speed_rpm']) == pytest.approx(1.18)
    upd = sweep.si_updates('eccentricity', 0.15, p)
    assert to_dimensionless(p.with_updates(upd)).ecc == pytest.approx((0.15, 0.15))
    assert sweep.si_updates('shaft-stiffness', 4.3, p) == {'model.shaft_stiffness_k11': 4.3}
    with pytest.raises(ValueError):
        sweep.si_updates('no-such-thing', 1.0, p)


def _small_spec(**kw):
    base = dict(param='speed', values=np.linspace(0.7, 0.9, 4).tolist(), bearing=BEARING,
                transient_revs=60, sample_revs=24, steps_per_rev=64, chunks=2, lead_in=1,
                overrides={'unbalance.disk_1.eccentricity': 0.05 * 0.000195,
                           'unbalance.disk_2.eccentricity': 0.05 * 0.000195})
    base.update(kw)
    return sweep.SweepSpec(**base)


@pytest.fixture(scope='module')
def serial_records():
    return sweep.run_sweep(_small_spec(), workers=1)


def test_lightly_forced_sweep_is_period_1(serial_records):
    assert len(serial_records) == 4
    for r in serial_records:
        assert r['status'] == 'ok'
        for st in ('bearing_a', 'disk_1'):
            s = r['stations'][st]
            assert s['motion'] == 'period-1', (r['value'], s)
            assert s['confidence'] > 0.75
            assert s['dominant_order'] == pytest.approx(1.0, abs=0.05)
            # the 24 sampled sections collapse onto one point
            assert np.ptp(s['py']) <= 0.01 * 2 * max(s['amp_x'], s['amp_y']) + 1e-12


def test_sweep_identical_for_one_and_two_workers(serial_records):
    parallel = sweep.run_sweep(_small_spec(), workers=2)
    assert parallel == serial_records
    # the local pool is kept warm: a second sweep reuses the same worker processes
    ex = sweep._POOL['ex']
    pids = set(ex._processes)
    assert sweep.run_sweep(_small_spec(), workers=2) == serial_records
    assert sweep._POOL['ex'] is ex and set(ex._processes) == pids


def test_a_kept_pool_whose_worker_died_is_replaced(serial_records):
    import os
    import signal
    from concurrent.futures.process import BrokenProcessPool
    sweep.run_sweep(_small_spec(), workers=2)           # a warm pool of two
    ex = sweep._POOL['ex']
    os.kill(next(iter(ex._processes)), signal.SIGKILL)   # e.g. the OOM killer, while idle
    with pytest.raises(BrokenProcessPool):               # the pool knows it is broken
        for _ in range(200):
            ex.submit(int).result(timeout=60)
    assert sweep.run_sweep(_small_spec(), workers=2) == serial_records
    assert sweep._POOL['ex'] is not ex


def test_sweep_on_a_dask_scheduler_is_identical(serial_records):
    # the --scheduler path (a real cluster in use; here a local one at its address)
    import logging

    from dask.distributed import LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, worker_dashboard_address=None,
                      silence_logs=logging.ERROR) as cl:
        try:
            got = sweep.run_sweep(_small_spec(), scheduler=cl.scheduler_address)
            again = sweep.run_sweep(_small_spec(), scheduler=cl.scheduler_address)
        finally:
            client = sweep._CLIENTS.pop(cl.scheduler_address, None)
            if client is not None:
                client.close()
    assert got == serial_records and again == serial_records


def test_restart_mode_is_independent_of_chunking():
    a = sweep.run_sweep(_small_spec(mode='restart', chunks=1, values=[0.8, 0.85],
                                    transient_revs=10, sample_revs=8), workers=1)
    b = sweep.run_sweep(_small_spec(mode='restart', chunks=2, values=[0.8, 0.85],
                                    transient_revs=10, sample_revs=8), workers=1)
    assert a == b


def test_bifurcation_cli_writes_csv_and_plot(tmp_path):
    from rod_rotor_sim.cli import main
    out, png = tmp_path / 'bif.csv', tmp_path / 'bif.png'
    rc = main(['bifurcation', '--param', 'eccentricity', '--start', '0.02', '--stop', '0.05',
               '--num', '2', '--station', 'disk_1', '--set', f'bearing.model={BEARING}',
               '--set', 'speed_rpm=1700', '--transient', '10', '--samples', '8',
               '--steps-per-rev', '64', '--workers', '1', '--out', str(out), '--plot', str(png),
               '--no-progress'])
    assert rc == 0
    rows = list(csv.DictReader(open(out)))
    assert {r['station'] for r in rows} == {'disk_1'}
    assert len(rows) == 2 * 8
    assert {float(r['eccentricity']) for r in rows} == {0.02, 0.05}
    assert png.stat().st_size > 1000
    summary = list(csv.DictReader(open(out.with_suffix('.summary.csv'))))
    assert len(summary) == 2
