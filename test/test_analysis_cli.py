# SPDX-License-Identifier: Apache-2.0
"""
``vibtx analyze`` on simulated tractor bags: one bag, a folder in parallel, dask.

Bags come from the time-domain simulator (``vibtx_ros.sim.simulator``) of the unreduced
tractor; the truths are the counts written and the serial (in-process) results.
"""

import csv
import json

import pytest

from vibtx_ros import bagio
from vibtx_ros.analysis import AnalysisParams, analyze_bags, find_bags
from vibtx_ros.cli import main
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.report import write_report
from vibtx_ros.sim.simulator import simulate_scenario
from conftest import loads_strict

DURATION, RATE = 40.0, 200.0
PARAMS = AnalysisParams(segment_s=4.0)


@pytest.fixture(scope='module')
def fleet(tmp_path_factory):
    """
    Write a folder of three tractor bags: nominal, seat damping x1.5, truncated.

    The truncated bag is the nominal drive written again (as MCAP) and cut: only its
    being cut matters (its status, its error), not which road it holds.
    """
    root = tmp_path_factory.mktemp('fleet')
    full = load_model('tractor', reduce=False)
    bags = root / 'bags'
    for i, (names, perturb) in enumerate([(('a_nominal', 'c_cut'), None),
                                          (('b_damped',), {'seat_damping': 1.5})]):
        sim = simulate_scenario(full, duration=DURATION, fs=RATE, seed=20 + i,
                                noise_rms=0.02, perturb=perturb)
        for name in names:
            bagio.write_topics(bags / name, sim.topics,
                               storage='sqlite3' if name == 'a_nominal' else 'mcap')
    [f] = list((bags / 'c_cut').glob('*.mcap'))
    f.write_bytes(f.read_bytes()[:int(f.stat().st_size * 0.5)])
    return bags


@pytest.mark.slow(reason='vibtx analyze on a 120 s sample bag, report and JSON')
def test_one_bag_report_and_json(fleet, tmp_path, capsys):
    out = tmp_path / 'one'
    rc = main(['analyze', str(fleet / 'a_nominal'), '--config', 'tractor', '--report',
               str(out), '--segment', '4', '--json', '--no-plots'])
    assert rc == 0
    doc = loads_strict(capsys.readouterr().out)
    assert doc['status'] == 'ok' and doc['bag'].endswith('a_nominal')
    n = int(DURATION * RATE)
    assert {t: c['read'] for t, c in doc['topics'].items()} == {
        'front_wheel/accel': n, 'rear_wheel/accel': n, 'seat/accel': n,
        'floor/accel': n}   # the floor read for SEAT %: counted too (role 'axis')
    assert (out / 'report.json').is_file() and (out / 'frf_rear_wheel.csv').is_file()
    assert not list(out.glob('*.png'))
    rc = main(['analyze', str(fleet / 'a_nominal'), '--config', 'tractor', '--report',
               str(out), '--segment', '4'])
    text = capsys.readouterr().out
    assert rc == 0 and 'rear_wheel' in text and 'report:' in text
    assert (out / 'seat_psd.png').is_file()


def test_truncated_bag_exits_2_with_partial_report(fleet, tmp_path, capsys):
    out = tmp_path / 'cut'
    rc = main(['analyze', str(fleet / 'c_cut'), '--config', 'tractor', '--report', str(out),
               '--no-plots'])
    err = capsys.readouterr().err
    assert rc == 2 and 'c_cut' in err and 'messages' in err
    assert loads_strict((out / 'report.json').read_text())['status'] == 'partial'


def test_missing_bag_exits_2(tmp_path, capsys):
    rc = main(['analyze', str(tmp_path / 'none'), '--config', 'tractor', '--report',
               str(tmp_path / 'r')])
    assert rc == 2 and 'none' in capsys.readouterr().err


def test_folder_in_parallel_processes_gives_fleet_summary(fleet, tmp_path, capsys):
    out = tmp_path / 'fleet'
    rc = main(['analyze', str(fleet), '--config', 'tractor', '--report', str(out),
               '--segment', '4', '--workers', '2', '--no-plots'])
    text = capsys.readouterr().out
    assert rc == 2                                  # one bag is truncated
    for name in ('a_nominal', 'b_damped', 'c_cut'):
        assert name in text
        assert (out / name / 'report.json').is_file()
    with (out / 'fleet.csv').open() as fh:
        rows = {r['bag'].rsplit('/', 1)[-1]: r for r in csv.DictReader(fh)}
    assert [rows[k]['status'] for k in sorted(rows)] == ['ok', 'ok', 'partial']
    assert int(rows['a_nominal']['messages_read']) == 4 * int(DURATION * RATE)  # + the floor
    # More seat damping: the measured seat is calmer than the nominal model predicts.
    assert float(rows['b_damped']['a_w_error_db']) > 0.5
    assert abs(float(rows['a_nominal']['a_w_error_db'])) < 0.2
    doc = loads_strict((out / 'fleet.json').read_text())
    assert doc['status'] == {'ok': 2, 'partial': 1, 'error': 0}


@pytest.mark.slow(reason='starts a dask LocalCluster of 2 processes')
def test_dask_local_cluster_gives_the_serial_results(fleet, tmp_path):
    distributed = pytest.importorskip('dask.distributed')
    bags = find_bags([fleet])
    serial = analyze_bags(bags, load_model('tractor'), params=PARAMS, workers=1)
    out = tmp_path / 'dask'
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        rc = main(['analyze', str(fleet), '--config', 'tractor', '--report', str(out),
                   '--segment', '4', '--no-plots', '--scheduler', cluster.scheduler_address])
    assert rc == 2 and (out / 'fleet.csv').is_file()
    assert [r.status for r in serial] == ['ok', 'ok', 'partial']
    for r in serial:
        name = r.bag.rsplit('/', 1)[-1]
        doc = loads_strict((out / name / 'report.json').read_text())
        write_report(r, tmp_path / 'serial' / name, plots=False)
        alone = loads_strict((tmp_path / 'serial' / name / 'report.json').read_text())
        assert doc == alone
        assert {k: v for k, v in doc.items() if k in r.to_dict()} == \
            json.loads(json.dumps(r.to_dict()))
