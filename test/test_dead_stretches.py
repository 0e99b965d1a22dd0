# SPDX-License-Identifier: Apache-2.0
"""
A sensor that dies part-way through a drive: its dead stretch is left out, and said.

The common field failure: a loose connector, a seat IMU frozen at its last value, a wheel
accelerometer that drops to 0. The seat response is :func:`scipy.signal.lsim` of the
analytic SDOF (:func:`analysis_support.simulate`, the model's own response plus 5 %
noise: compared live it matches the model within 0.2 dB); the failures are made from it
here with numpy, and the expected times and shares counted from the rows made dead.
"""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from analysis_support import sdof_model, sdof_tf, simulate
from vibtx_ros.analysis import AnalysisParams
from vibtx_ros.bagio import StampedSeries

FS, DURATION, SETTLE = 100.0, 20.0, 2.0
IMU = 'sensor_msgs/msg/Imu'
SEAT, WHEEL, RECORDED = 'seat/accel', 'rear_wheel/accel', 'seat/accel_predicted'


@pytest.fixture(scope='module')
def drive():
    t, X, _, y = simulate([sdof_tf()], DURATION, FS, seed=3)
    return t, X[:, 0], y


def _series(topic, t, z):
    return StampedSeries(topic, IMU, ('linear_acceleration.z',), t, z)


def _streams(t, x, seat, recorded=None):
    s = {WHEEL: _series(WHEEL, t, x), SEAT: _series(SEAT, t, seat)}
    if recorded is not None:
        s[RECORDED] = _series(RECORDED, t, recorded)
    return s


def _analysis(streams, prediction='offline'):
    from vibtx_ros.analysis.inputs import from_memory
    from vibtx_ros.analysis.pipeline import analysis_of, default_predictor

    params = AnalysisParams(segment_s=2.0, settle_s=SETTLE, prediction=prediction)
    model = sdof_model()
    return analysis_of('drive', from_memory(streams, model, params, 'drive'), model, params,
                       default_predictor)


def _frozen(v, k):
    out = v.copy()
    out[k:] = v[k - 1]        # stuck at its last value
    return out


def _after(v, k, value=0.0):
    out = v.copy()
    out[k:] = value
    return out


def _matches_the_model(res):
    # the live part compared: the simulated seat is the model's response (+5 % noise)
    assert res.flagged == [] and res.seat.flagged_bands_hz == []
    assert res.time.correlation > 0.98, res.time          # before: 0.70 .. 0.79
    for k in ('a_w', 'vdv'):                               # before: +1.96, -2.24, -2.09 dB
        assert abs(getattr(res.exposure.error_db, k)) < 0.5, res.exposure.error_db


K60 = int(0.6 * DURATION * FS)          # the row the failure starts at: 12.0 s


@pytest.mark.parametrize('case', ['seat frozen', 'wheel zero', 'recorded frozen'])
def test_a_sensor_dead_after_60_percent_is_left_out_and_said(drive, case):
    # before: status ok, no word of it; the frozen/zero 8 s averaged in (exposure errors of
    # +1.96 / -2.24 / -2.09 dB, correlation 0.70 / 0.79 / 0.72; the frozen recorded
    # prediction: 9 bands flagged)
    t, x, y = drive
    streams, topic, state = {
        'seat frozen': (_streams(t, x, _frozen(y, K60)), SEAT, f'frozen at {y[K60 - 1]:.6g}'),
        'wheel zero': (_streams(t, _after(x, K60), y), WHEEL, 'dead (exactly 0)'),
        'recorded frozen': (_streams(t, x, y, _frozen(y, K60)), RECORDED,
                            f'frozen at {y[K60 - 1]:.6g}')}[case]
    res, err = _analysis(streams, 'recorded' if case.startswith('recorded') else 'offline')
    assert err is None, err
    start = (K60 - 1 if 'frozen' in case else K60) / FS     # a frozen run holds the last value
    said = (f'{topic} linear_acceleration.z {state} from {start:.1f} s to {DURATION:.1f} s '
            f'({100 * (1 - start / DURATION):.0f} % of the drive)')
    assert res.status == 'partial' and said in res.error, res.error
    assert f'compared {SETTLE:.1f}-{start:.1f} s' in res.error, res.error   # nothing after
    assert res.grid.compared_s == pytest.approx(start - SETTLE, abs=0.02)
    w = [x for x in res.warnings if said in x]
    assert len(w) == 1 and w[0].endswith('left out of the comparison and the exposure'), w
    assert ('sensor?' in w[0]) is (topic != RECORDED)      # a prediction is no sensor
    _matches_the_model(res)
    how = 'of exactly 0' if case == 'wheel zero' else 'frozen'
    line = f'dropped from {topic}: {DURATION - start:.3g} s {how} ({start:.1f}-{DURATION:.1f} s)'

    assert res.dropped.partial and any(x.startswith(line) for x in res.dropped.lines), \
        res.dropped.lines


def test_a_seat_powered_late_is_compared_from_when_it_is_live(drive):
    # dead (0) for the first 20 %, then live with gravity on it: before, the 4 s of 0 were
    # averaged in (a_w error +0.26 dB, correlation 0.96) and status ok
    t, x, y = drive
    k = int(0.2 * DURATION * FS)
    seat = np.where(np.arange(t.size) < k, 0.0, y + 9.81)
    res, err = _analysis(_streams(t, x, seat))
    assert err is None, err
    said = (f'{SEAT} linear_acceleration.z dead (exactly 0) from 0.0 s to {k / FS:.1f} s '
            f'(20 % of the drive)')
    assert res.status == 'partial' and said in res.error, res.error
    # the predictor was not restarted (the inputs are live): compared from the seat's start
    assert f'compared {k / FS:.1f}-{DURATION:.1f} s' in res.error, res.error
    assert res.grid.compared_s == pytest.approx(DURATION - k / FS, abs=0.02)
    _matches_the_model(res)


def test_a_short_stretch_is_said_but_not_partial(drive):
    t, x, y = drive
    k0, k1 = 1000, 1150                                  # 1.5 s of 0 at 10 s: 7.5 %
    x = x.copy()
    x[k0:k1] = 0.0
    res, err = _analysis(_streams(t, x, y))
    assert err is None and res.status == 'ok', res.error
    said = f'{WHEEL} linear_acceleration.z dead (exactly 0) from 10.0 s to 11.5 s (8 % of'
    assert any(said in w for w in res.warnings), res.warnings
    # the predictor restarts after it: the 1.5 s and its settling are not compared
    assert res.grid.compared_s == pytest.approx(DURATION - SETTLE - 1.5 - SETTLE, abs=0.02)


def test_stuck_runs_need_a_second_of_one_value():
    from vibtx_ros.analysis.liveness import STUCK_S, dead_stretches

    rng = np.random.default_rng(0)
    live = np.round(rng.standard_normal(20_000), 2)    # 0.01 quantized: repeats, never 1 s
    X = np.column_stack([live, 9.81 + 0.001 * rng.standard_normal(20_000)])
    assert dead_stretches(X, np.ones(X.shape, bool), 100.0, [('a', 'z'), ('b', 'z')]) == []
    n = int(STUCK_S * 100)
    for run, found in ((n - 1, False), (n, True)):
        x = live.copy()
        x[5000:5000 + run] = 0.25
        got = dead_stretches(x[:, None], np.ones((x.size, 1), bool), 100.0, [('a', 'z')])
        assert bool(got) is found, (run, got)
    assert got[0].start <= 5000 and got[0].stop == 5000 + n and got[0].state == 'frozen'
    # a whole record of one value is the whole-record check's (signal_state), not a stretch
    assert dead_stretches(np.zeros((500, 1)), np.ones((500, 1), bool), 100.0, [('a', 'z')]) == []


def test_whatif_and_the_update_leave_a_frozen_seat_out(drive):
    # before: the replay compared 18.0 s, the frozen 8 s in the measured a_w (0.207 against
    # 0.264 m/s^2 live), and the fit's seat PSD with 8 s of nothing in it
    from vibtx_ros.analysis import aligned_streams
    from vibtx_ros.updating.fit_spectra import fit_spectra
    from vibtx_ros.updating.whatif import Configuration, replay

    t, x, y = drive
    model = sdof_model()
    rec = aligned_streams(_streams(t, x, _frozen(y, K60)), model)
    assert not rec.valid[K60:].any() and rec.inputs_valid.all()   # the seat's stretch only
    # the update's records carry it to its warnings (identify: the records' warnings)
    assert any(f'{SEAT} linear_acceleration.z frozen at' in w for w in rec.warnings)
    res = replay(rec, model, [Configuration('tractor', model)], settle_s=SETTLE)
    assert res.compared_s == pytest.approx((K60 - 1) / FS - SETTLE, abs=0.02)
    assert any(f'{SEAT} linear_acceleration.z frozen at' in w for w in res.warnings)
    assert res.measured['a_w'] == pytest.approx(res.rows[0]['a_w'], rel=0.05)   # the model's
    # the fit: the same seat spectrum as a record that ends where the seat froze
    cut = aligned_streams(_streams(t[:K60 - 1], x[:K60 - 1], y[:K60 - 1]), model)
    spec = [fit_spectra(r.inputs, r.y, FS, ['rear_wheel'], valid=r.valid,
                        inputs_valid=r.inputs_valid, settle_s=SETTLE) for r in (rec, cut)]
    np.testing.assert_allclose(spec[0].Gyy, spec[1].Gyy, rtol=1e-9)


def test_a_recorded_prediction_settles_again_after_a_dead_input(drive):
    # the node predicted from the wheel's zeros: after they end its prediction carries
    # their transient for its settling time; it is not compared (before: it was, 16.5 s
    # compared, only the stretch left out)
    from analysis_support import lsim

    t, x, y = drive
    x0 = x.copy()
    x0[1000:1150] = 0.0                                  # 1.5 s of 0 at 10 s
    node = lsim(sdof_tf(), t, x0)                        # what the node published
    res, err = _analysis(_streams(t, x0, y, node), 'recorded')
    assert err is None and res.prediction.source == 'recorded', err
    assert res.grid.compared_s == pytest.approx(DURATION - SETTLE - 1.5 - SETTLE, abs=0.02)
    assert res.time.correlation > 0.98, res.time


def test_a_seat_axis_frozen_part_way_is_left_out_of_the_three_axes(drive):
    # the seat IMU's fore-aft frozen after 60 %: before, its 8 s of one value were in its
    # a_w (0.75 of the live one: sqrt(10 / 18)) and no word of it
    from analysis_support import band_noise
    from helpers.iso_weighting import weighted_rms

    t, x, y = drive
    fa = band_noise(t.size, FS, np.random.default_rng(5), f_lo=0.5, rms=0.3)
    lin = 'linear_acceleration.'
    streams = _streams(t, x, y)
    streams[SEAT] = StampedSeries(SEAT, IMU, tuple(lin + a for a in 'xyz'), t,
                                  np.column_stack([_frozen(fa, K60), 0.2 * fa[::-1], y]))
    res, err = _analysis(streams)
    assert err is None, err
    said = f'{SEAT} {lin}x frozen at {fa[K60 - 1]:.6g} from 12.0 s to 20.0 s (40 % of the drive)'
    assert any(said in w for w in res.warnings), res.warnings
    rows = slice(int(SETTLE * FS), K60 - 1)           # the three axes' rows: 2.0-12.0 s
    truth = weighted_rms(fa[rows] - fa[rows].mean(), FS, 'Wd', 'meter')
    assert res.axes.axis('x').measured.a_w == pytest.approx(truth, rel=0.05)


def test_the_report_says_partial_with_the_stretch_and_what_was_compared(tmp_path, drive):
    # before: 'The seat vibration matches the model', status ok, exit 0: nothing of the
    # frozen 8 s
    import json

    from vibtx_ros.analysis.drops import EXIT_PARTIAL, exit_code
    from vibtx_ros.report.folder import write_report

    t, x, y = drive
    res, _ = _analysis(_streams(t, x, _frozen(y + 9.81, K60)))      # gravity on the seat
    doc = json.loads((write_report(res, tmp_path / 'r', plots=False) / 'report.json')
                     .read_text())
    said = (f'{SEAT} linear_acceleration.z frozen at {y[K60 - 1] + 9.81:.6g} from 12.0 s to '
            '20.0 s (40 % of the drive): compared 2.0-12.0 s')
    assert doc['status'] == 'partial' and said in doc['error']
    assert f'The analysis is partial: {said}' in doc['verdict'], doc['verdict']
    assert [(i['topic'], i['reason']) for i in doc['dropped']['items']] == [(SEAT, 'frozen')]
    assert exit_code(res) == EXIT_PARTIAL
    assert said in (tmp_path / 'r' / 'index.html').read_text()


def test_too_little_live_data_names_the_dead_stretch(drive):
    # before: 'only 0.5 s of valid, settled data ...' and not why
    from vibtx_ros.errors import BagError

    t, x, y = drive
    _, err = _analysis(_streams(t, x, _frozen(y, 250)))
    assert isinstance(err, BagError), err
    text = str(err)
    assert 'only 0.5 s of valid, settled data' in text
    assert text.endswith(f'; left out: {SEAT} linear_acceleration.z frozen at {y[249]:.6g} from '
                         '2.5 s to 20.0 s (88 % of the drive)'), text


def test_the_update_too_short_after_a_dead_stretch_names_it(drive):
    # before: 'too short for the fit: ... of valid rows' and not why
    from vibtx_ros.analysis import aligned_streams
    from vibtx_ros.errors import SignalError
    from vibtx_ros.updating.identify import _record_spectra
    from vibtx_ros.updating.fit_spectra import FitSettings

    t, x, y = drive
    model = sdof_model()
    rec = aligned_streams(_streams(t, x, _frozen(y, 400)), model)
    with pytest.raises(SignalError, match=r'too short for the fit: .*; left out: seat/accel '
                       r'linear_acceleration.z frozen at .* from 4.0 s to 20.0 s \(80 % of the '
                       r'drive\) \(a stuck or disconnected sensor\?\)$'):
        _record_spectra([rec], SimpleNamespace(base=model), FitSettings())


def test_whatif_with_nothing_live_left_names_the_dead_stretch(drive):
    from vibtx_ros.analysis import aligned_streams
    from vibtx_ros.errors import SignalError
    from vibtx_ros.updating.whatif import Configuration, replay

    t, x, y = drive
    model = sdof_model()
    rec = aligned_streams(_streams(t, x, _frozen(y, 250)), model)
    with pytest.raises(SignalError, match=r'no valid stretch of 1 s .*; left out: seat/accel '
                       r'linear_acceleration.z frozen at .* from 2.5 s to 20.0 s'):
        replay(rec, model, [Configuration('tractor', model)], settle_s=SETTLE)


def test_whatif_says_partial_with_the_stretch_and_the_share_replayed(drive):
    # before: status 'ok' with the stretch in its warnings only, and `vibtx whatif` exit 0
    from vibtx_ros.analysis import aligned_streams
    from vibtx_ros.analysis.drops import EXIT_PARTIAL, exit_code
    from vibtx_ros.updating.whatif import Configuration, replay

    t, x, y = drive
    model = sdof_model()
    res = replay(aligned_streams(_streams(t, x, _frozen(y, K60)), model), model,
                 [Configuration('tractor', model)], settle_s=SETTLE)
    start = (K60 - 1) / FS                                # the frozen run holds the last value
    said = (f'{SEAT} linear_acceleration.z frozen at {y[K60 - 1]:.6g} from {start:.1f} s to '
            f'{DURATION:.1f} s ({100 * (1 - start / DURATION):.0f} % of the drive)')
    live = start - SETTLE                                 # replayed: after the settle time
    assert res.status == 'partial' and res.reason.startswith(said), res.reason
    assert (f'replayed {SETTLE:.1f}-{start:.1f} s ({live:.1f} s, '
            f'{100 * live / DURATION:.0f} % of the {DURATION:.1f} s record') in res.reason
    assert [(i.topic, i.reason) for i in res.dropped.items] == [(SEAT, 'frozen')]
    assert res.dropped.items[0].seconds == pytest.approx(DURATION - start, abs=0.02)
    assert exit_code(res) == EXIT_PARTIAL
    d = res.to_dict()
    assert (d['status'], d['reason'], d['dropped']['partial']) == ('partial', res.reason, True)


def test_whatif_with_a_short_stretch_is_ok_and_says_it(drive):
    from vibtx_ros.analysis import aligned_streams
    from vibtx_ros.analysis.drops import exit_code
    from vibtx_ros.updating.whatif import Configuration, replay

    t, x, y = drive
    x = x.copy()
    x[1000:1150] = 0.0                                    # 1.5 s of 0 at 10 s: 7.5 %
    model = sdof_model()
    res = replay(aligned_streams(_streams(t, x, y), model), model,
                 [Configuration('tractor', model)], settle_s=SETTLE)
    assert (res.status, res.reason, exit_code(res)) == ('ok', None, 0)
    said = f'{WHEEL} linear_acceleration.z dead (exactly 0) from 10.0 s to 11.5 s (8 % of'
    assert any(said in w for w in res.warnings), res.warnings
    assert res.to_dict()['status'] == 'ok' and not res.dropped.partial


@pytest.fixture(scope='module')
def frozen_fit():
    """Fit the tractor's 25 s drive with the seat frozen after 60 % (seat damping only)."""
    from updating_support import drive as tractor_drive
    from vibtx_ros.analysis import aligned_streams
    from vibtx_ros.dynamics.config import load_model
    from vibtx_ros.updating.fit_spectra import FitSettings
    from vibtx_ros.updating.identify import identify

    sc = tractor_drive('tractor', duration=25.0, fs=200.0)
    streams = {k.lstrip('/'): v for k, v in sc.topics.items()}
    seat = streams[SEAT]
    v = seat.values.copy()
    k = int(0.6 * len(v))
    v[k:, 0] = v[k - 1, 0]                          # the vertical: the model's seat
    streams[SEAT] = replace(seat, values=v)
    rec = aligned_streams(streams, load_model('tractor'), name='drive')
    res = identify([rec], 'tractor', ['tractor.c1'],
                   settings=FitSettings(band_lo_hz=2.0, band_hi_hz=20.0, segment_s=1.0))
    return res, (k - 1) / 200.0, v[k - 1, 0], len(v) / 200.0


def test_the_update_says_partial_with_the_stretch_and_what_it_fitted(frozen_fit):
    # before: the stretch only among the warnings, and `vibtx update` exit 0
    from vibtx_ros.analysis.drops import EXIT_PARTIAL, exit_code
    from vibtx_ros.commands.update import format_result
    from vibtx_ros.jobs.model_update import updated_config_notes

    res, start, value, T = frozen_fit
    said = (f'{SEAT} linear_acceleration.z frozen at {value:.6g} from {start:.1f} s to '
            f'{T:.1f} s ({100 * (1 - start / T):.0f} % of the drive)')
    (rs,) = res.record_status
    assert (rs.record, rs.status) == ('drive', 'partial') and rs.reason.startswith(said)
    assert (f'fitted to the rows where every signal is live, 0.0-{start:.1f} s ({start:.1f} s, '
            f'{100 * start / T:.0f} % of the {T:.1f} s record') in rs.reason, rs.reason
    assert [(i.topic, i.reason) for i in rs.dropped.items] == [(SEAT, 'frozen')]
    assert exit_code(res.record_status) == EXIT_PARTIAL
    assert res.to_dict()['record_status'] == [rs.to_dict()]
    assert rs.to_dict()['status'] == 'partial'
    assert format_result(res, 'tractor').splitlines()[2] == f'records partial: drive: {rs.reason}'
    assert f'partial record drive: {rs.reason}' in updated_config_notes(res)   # --out's header


def test_cli_update_exits_3_for_a_partial_record(frozen_fit, monkeypatch, capsys):
    # the command's exit code from the fit's record statuses (the fit itself: above)
    import vibtx_ros.commands.update as update
    from conftest import REPO, loads_strict
    from vibtx_ros.cli import main
    from vibtx_ros.jobs.model_update import UpdateRun

    res = frozen_fit[0]
    monkeypatch.setattr(update, 'update_model', lambda *a, **k: UpdateRun(res, 'c', 'tractor'))
    exe = ['update', str(REPO / 'bags' / 'tractor'), '--config', 'tractor']
    assert main(exe + ['--json']) == 3
    assert loads_strict(capsys.readouterr().out)['record_status'][0]['status'] == 'partial'
    ok = [replace(r, status='ok', reason=None) for r in res.record_status]
    monkeypatch.setattr(update, 'update_model', lambda *a, **k: UpdateRun(
        replace(res, record_status=ok), 'c', 'tractor'))
    assert main(exe) == 0
    assert capsys.readouterr().out.splitlines()[2] == 'records complete'
