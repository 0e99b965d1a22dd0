# SPDX-License-Identifier: Apache-2.0
"""
The diagnosis knows what it does not know: drives from an independent time integration.

The truth is :mod:`independent_truth` (its own element list and integrator, none of
vibtx's model code): the paper's tractor, or the tractor plus physics vibtx lacks (a cab
mount mode, a seated-body mode, seat friction). For a departure outside the candidate
family the status is never ``explained`` unless every judged band after the update lies
within its noise, and a ``not explained`` names no cause; inside the family the departed
parameters are the explanation. The fast tests name few candidates; the full candidate
set runs under ``-m long``.
"""

import math

import numpy as np
import pytest
from independent_truth import PAPER, bag_streams, independent_drive, independent_record
from vibtx_ros.updating.identify import identify
from vibtx_ros.updating.fit_spectra import lpm_noise

STATUSES = {'explained', 'partly explained', 'not explained by the candidates',
            'no departure'}


def _consistent(r) -> None:
    """Check the status agrees with the bands and names a cause only when it explains."""
    assert r.status in STATUSES
    judged = [b for b in r.bands if b['judged']]
    assert judged
    assert r.to_dict()['status'] == r.status and r.verdict.startswith(r.status.split()[0])
    if r.status == 'explained':
        assert r.explanation
        for b in judged:
            assert not b['remaining_after'], b
            assert b['misfit_db_after'] <= 1.5 or b['p_after'] >= 0.05 / len(judged), b
    if r.status == 'not explained by the candidates':
        assert r.explanation == [] and r.changed == [] and r.explanation_values == {}
    if r.status == 'partly explained':
        assert r.explanation and any(b['remaining_after'] for b in judged)
        assert r.adequacy['remaining']
    for b in judged:  # an explanation never makes a judged band worse
        if b['remaining_after']:
            assert b['remaining_before'] and b['misfit_db_after'] <= b['misfit_db'] + 1e-9
    for b in r.bands:
        if not b['judged']:
            assert not b['remaining_before'] and not b['remaining_after']


def test_independent_simulator_is_the_paper_tractor():
    """Without extra physics the independent tractor is the vibtx model (FRF, 1e-4)."""
    from vibtx_ros.dynamics.config import load_model

    res = independent_drive('', seed=3, duration=30.0, noise=0.0)
    X = np.column_stack([res['front'], res['rear']])
    n = X.shape[0]
    f = np.fft.rfftfreq(2 * n, 1 / res['fs'])
    H = np.vstack([np.zeros((1, 2)), load_model('tractor').frf_to_output(f[1:])])
    y = np.fft.irfft((np.fft.rfft(X, 2 * n, axis=0) * H).sum(axis=1), 2 * n)[:n]
    tail = slice(12 * 500, None)  # the FFT prediction starts from rest at 0
    err = np.std(y[tail] - res['seat_true'][tail]) / np.std(res['seat_true'][tail])
    assert err < 1e-4


def test_lpm_noise_finds_a_known_white_noise():
    """The data-alone noise PSD of a two-input LTI record with white output noise."""
    rng = np.random.default_rng(4)
    fs, n = 100.0, 8000
    X = rng.standard_normal((n, 2))
    y = np.convolve(X[:, 0], [0.5, 0.3, -0.2], 'same') + np.convolve(X[:, 1], [0.1, 0.7],
                                                                     'same')
    sigma = 0.05
    y = y + sigma * rng.standard_normal(n)
    f = np.linspace(2.0, 40.0, 100)
    G = lpm_noise(X, y, fs, f)
    np.testing.assert_allclose(np.mean(G), 2 * sigma ** 2 / fs, rtol=0.1)


FAST = ['tractor.c1', 'tractor.k3']
# the fast cases' drives: 200 Hz with the seat-noise density of 0.02 m/s^2 at 500 Hz (the
# independent truth's default); the bands fitted end at 20 Hz, far below the 100 Hz Nyquist
# frequency, and a drive has 2.5 times fewer samples to integrate and fit
FAST_FS = 200.0
FAST_NOISE = 0.02 * math.sqrt(FAST_FS / 500.0)


@pytest.fixture(scope='module')
def cab_drive():
    """Return the cab tractor's drive of :func:`fast_cases` (one simulation, cached)."""
    return independent_drive('cab', (), seed=21, duration=40.0, fs=FAST_FS, noise=FAST_NOISE)


@pytest.fixture(scope='module')
def fast_cases():
    out = {}
    for name, extra, perturb in (('null', '', ()), ('c1 x0.6', '', (('c1', 0.6),)),
                                 ('cab mount', 'cab', ()), ('occupant', 'occupant', ()),
                                 ('friction', 'friction', ())):
        res = independent_drive(extra, perturb, seed=21, duration=40.0, fs=FAST_FS,
                                noise=FAST_NOISE)
        out[name] = identify([independent_record(res, name)], 'tractor', FAST)
    return out


@pytest.mark.slow(reason='an independent 120 s simulation and its identification (module fixture)')
def test_in_family_seat_damper_is_explained_with_the_truth(fast_cases):
    r = fast_cases['c1 x0.6']
    _consistent(r)
    assert r.status == 'explained' and r.explanation == ['tractor.c1']
    e = r.parameter('tractor.c1')
    assert e.ci95[0] <= 0.6 * PAPER['c1'] <= e.ci95[1]


def test_null_drive_has_no_departure(fast_cases):
    r = fast_cases['null']
    _consistent(r)
    assert r.status == 'no departure' and r.explanation == []


@pytest.mark.parametrize('name', ['cab mount', 'occupant', 'friction'])
def test_out_of_family_never_explained_beyond_the_noise(fast_cases, name):
    r = fast_cases[name]
    _consistent(r)
    assert any(b['remaining_before'] or b['flagged_before'] for b in r.bands), \
        'the extra physics must show'


def test_cab_mount_is_not_explained_and_hinted(fast_cases):
    r = fast_cases['cab mount']
    assert r.status != 'explained'
    hint = r.adequacy.get('hint')
    assert hint is not None and 'hint' in hint['text']
    assert 3.0 <= hint['f_hz'] <= 6.5  # the cab mount is 4.5 Hz


def test_cli_update_on_a_rosbags_bag_of_the_cab_tractor(tmp_path, capsys, cab_drive):
    """``vibtx update`` on a bag written by rosbags: status first, no --out unless explained."""
    import json

    from analysis_support import write_bag
    from vibtx_ros.cli import main

    res = cab_drive
    write_bag(tmp_path / 'cab', bag_streams(res))
    out = tmp_path / 'u.yaml'
    code = main(['update', str(tmp_path / 'cab'), '--config', 'tractor', '--params',
                 ','.join(FAST), '--json', '--out', str(out)])
    cap = capsys.readouterr()
    d = json.loads(cap.out)
    assert list(d)[0] == 'status' and d['status'] != 'explained'
    assert code == 2 and not out.exists() and 'not written' in cap.err
    assert cap.err.count('\n') == 1


@pytest.mark.long
@pytest.mark.parametrize('extra', ['cab', 'occupant', 'friction'])
def test_full_candidates_out_of_family(extra):
    for seed in (31, 32):
        res = independent_drive(extra, seed=seed, duration=60.0)
        r = identify([independent_record(res)], 'tractor')
        _consistent(r)


@pytest.mark.long
def test_front_suspension_k3_c3_against_the_front_tyre():
    res = independent_drive('', (('k3', 0.7), ('c3', 0.7)), seed=33, duration=60.0)
    r = identify([independent_record(res)], 'tractor')
    _consistent(r)
    assert r.status == 'explained'
    pref = [a for a in r.alternatives if a['preferred']]
    chosen = set(r.explanation)
    assert chosen == {'tractor.k3', 'tractor.c3'} or (
        pref and set(pref[0]['parameters']) == {'tractor.k3', 'tractor.c3'})
    for n in ('tractor.k3', 'tractor.c3'):
        if n in r.explanation_values:
            assert math.isclose(r.explanation_values[n] / PAPER[n.split('.')[1]], 0.7,
                                rel_tol=0.05)


def test_occupant_in_the_config_is_explained_with_its_parameters():
    """
    A drive with a stiffer, less damped seated body than the config's is explained.

    The truth: the independent tractor with the Fairley & Griffin body, its stiffness
    x1.3 and damping x0.8; the config ``tractor_occupant`` has the published values.
    """
    from independent_truth import OCCUPANT

    res = independent_drive('occupant', (('occupant_k', 1.3), ('occupant_c', 0.8)), seed=22,
                            duration=40.0)
    names = ['tractor.c1', 'tractor.occupant_k', 'tractor.occupant_c']
    r = identify([independent_record(res)], 'tractor_occupant', names)
    _consistent(r)
    assert r.status == 'explained', r.verdict
    assert set(r.explanation) == {'tractor.occupant_k', 'tractor.occupant_c'}, r.verdict
    for name, truth in (('tractor.occupant_k', 1.3 * OCCUPANT['k']),
                        ('tractor.occupant_c', 0.8 * OCCUPANT['c'])):
        e = r.parameter(name)
        assert e.ci95[0] <= truth <= e.ci95[1], (name, e.ci95, truth)
    c1 = r.parameter('tractor.c1')
    assert c1.ci95[0] <= PAPER['c1'] <= c1.ci95[1]


@pytest.mark.long
def test_null_drives_raise_no_false_alarm_over_20_seeds():
    """The independent paper tractor, 20 roads: 'no departure' in at least 19."""
    statuses = []
    for seed in range(400, 420):
        res = independent_drive('', seed=seed, duration=60.0)
        r = identify([independent_record(res)], 'tractor')
        _consistent(r)
        statuses.append(r.status)
    print({s: statuses.count(s) for s in set(statuses)})
    assert statuses.count('no departure') >= 19, statuses


def test_the_diagnosis_is_said_first_everywhere(fast_cases, tmp_path):
    """Console, analyze's lines, index.html and the analyzer's live diagnostic."""
    from pathlib import Path

    from vibtx_ros.analysis.live import parameter_diagnostics
    from vibtx_ros.report.console import format_causes
    from vibtx_ros.commands.update import format_result
    from vibtx_ros.report import html

    r = fast_cases['cab mount']
    text = format_result(r, 'tractor').splitlines()
    assert text[0] == f'status: {r.status}' and text[1] == f'diagnosis: {r.verdict}'
    before = next(t for t in text if t.startswith('  before'))
    assert before.count('*') == sum(b['remaining_before'] for b in r.bands if b['n_lines'])
    assert before.count('(') == sum(not b['judged'] for b in r.bands if b['n_lines'])
    assert format_causes(r).splitlines()[0] == f'diagnosis: {r.verdict}'
    d = r.to_dict()
    assert list(d)[:2] == ['status', 'verdict']
    page = html._causes({'likely_causes': d}, d, Path(tmp_path))
    assert f'Status: <b>{r.status}</b>' in page and 'not judged' in page
    top = parameter_diagnostics(r, 0.1)[0]
    assert top.level == 'WARN' and top.message.startswith(r.status)
    assert top.values['status'] == r.status
    ok = parameter_diagnostics(fast_cases['null'], 0.1)[0]
    assert ok.level == 'OK' and ok.message.startswith('no departure')
