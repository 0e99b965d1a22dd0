# SPDX-License-Identifier: Apache-2.0
"""
Every measured signal checked for life (issue 22 "A dead seat reads as healthy").

Bags are written with rosbags (:func:`analysis_support.write_bag`), the seat response by
:func:`scipy.signal.lsim` of the analytic SDOF; the dead, stuck, clipped and tiny seats
are made from it here with numpy, and the expected shares counted with numpy.
"""

import numpy as np
import pytest

from analysis_support import sdof_model, sdof_tf, simulate, write_bag
from vibtx_ros.analysis import AnalysisParams, analyze_bag
from vibtx_ros.analysis.liveness import signal_state
from vibtx_ros.errors import SignalError

PARAMS = AnalysisParams(segment_s=2.0)


@pytest.fixture(scope='module')
def drive():
    t, X, _, y = simulate([sdof_tf()], 20.0, 100.0, seed=3)
    return t, X[:, 0], y


def _bag(tmp_path, t, x, seat):
    path = tmp_path / 'bag'
    write_bag(path, {'rear_wheel/accel': ('sensor_msgs/msg/Imu', t, {'linear_acceleration.z': x}),
                     'seat/accel': ('sensor_msgs/msg/Imu', t, {'linear_acceleration.z': seat})})
    return path


@pytest.mark.parametrize('how, state', [('zero', 'dead'), ('stuck', 'constant'),
                                        ('tiny', 'not excited')])
def test_a_dead_seat_is_an_error_and_no_measurement(tmp_path, drive, how, state):
    t, x, y = drive
    seat = {'zero': np.zeros_like(y), 'stuck': np.full_like(y, 9.81), 'tiny': 1e-6 * y}[how]
    with pytest.raises(SignalError) as e:
        analyze_bag(_bag(tmp_path, t, x, seat), sdof_model(), params=PARAMS)
    text = str(e.value)
    assert f'measured seat acceleration (seat/accel linear_acceleration.z) is {state}' in text
    assert 'exposure: no measurement' in text and 'OK' not in text


def test_a_clipped_seat_is_said_with_its_share(tmp_path, drive):
    t, x, y = drive
    cut = 0.4 * np.abs(y).max()
    seat = np.clip(y, -cut, cut)
    res = analyze_bag(_bag(tmp_path, t, x, seat), sdof_model(), params=PARAMS)
    share = 100 * np.mean(np.abs(seat) >= cut)  # of the whole drive; compared rows: close
    w = [x for x in res.warnings if 'is clipped' in x]
    assert len(w) == 1 and 'measured seat' in w[0], res.warnings
    said = float(w[0].split('is clipped: ')[1].split(' %')[0])
    assert said == pytest.approx(share, abs=2.0)


def test_a_clipped_input_is_a_warning(tmp_path, drive):
    t, x, y = drive
    cut = 0.5 * np.abs(x).max()
    res = analyze_bag(_bag(tmp_path, t, np.clip(x, -cut, cut), y), sdof_model(), params=PARAMS)
    assert any('input channel rear_wheel is clipped' in w for w in res.warnings), res.warnings


def test_live_signals_are_not_flagged():
    rng = np.random.default_rng(0)
    for x in (rng.standard_normal(50_000), 9.81 + 0.05 * rng.standard_normal(50_000),
              np.round(rng.standard_normal(50_000), 2)):  # 0.01 quantized: tails still rare
        assert signal_state(x, reference_rms=1.0) is None
    assert signal_state(0.009 * rng.standard_normal(1000), reference_rms=1.0)[0] == 'not excited'
    assert signal_state(np.zeros(10))[0] == 'dead'
    assert signal_state(np.full(10, -3.0))[0] == 'constant'
    assert signal_state(np.r_[np.ones(100), -np.ones(100), np.zeros(800)])[0] == 'clipped'


def _streams(t, x, seat, recorded=None):
    from analysis_support import imu

    s = {'rear_wheel/accel': imu(t, x), 'seat/accel': imu(t, seat)}
    if recorded is not None:
        s['seat/accel_predicted'] = imu(t, recorded)
    return s


def _analysis(streams, prediction='offline'):
    # the steps' result beside the error (analyze_bag raises it, the result with it)
    from vibtx_ros.analysis.inputs import from_memory
    from vibtx_ros.analysis.pipeline import analysis_of, default_predictor

    params = AnalysisParams(segment_s=2.0, settle_s=2.0, prediction=prediction)
    model = sdof_model()
    return analysis_of('drive', from_memory(streams, model, params, 'drive'), model, params,
                       default_predictor)


def test_a_not_excited_seat_has_no_exposure_error(drive):
    # 1e-6 of the seat is no measurement (liveness): its exposure errors are NaN, not +120 dB
    t, x, y = drive
    res, err = _analysis(_streams(t, x, 1e-6 * y))
    assert isinstance(err, SignalError) and 'is not excited' in str(err)
    ex = res.exposure
    assert ex.measured.level == 'no measurement' and ex.predicted.a_w > 0.0
    assert all(np.isnan(v) for v in vars(ex.error_db).values()), ex.error_db


@pytest.mark.parametrize('how, state', [
    ('input zero', 'dead'), ('input stuck', 'constant'),    # the offline prediction of nothing
    ('recorded zero', 'dead'), ('recorded stuck', 'constant')])
def test_a_dead_prediction_is_no_comparison_and_its_exposure_no_measurement(drive, how, state):
    # A prediction that is 0, or constant (rounding left of it: 1e-14 m/s^2 through the DC
    # blocker, 1e-16 through Welch's detrend), compares with nothing: no band error of
    # +inf or +300 dB flagged, no r.m.s. ratio of 265 dB, no predicted exposure "OK".
    t, x, y = drive
    which, kind = how.split()
    value = np.zeros_like(y) if kind == 'zero' else np.full_like(y, 9.81)
    streams = (_streams(t, value, y) if which == 'input'
               else _streams(t, x, y, recorded=value))
    res, err = _analysis(streams, 'offline' if which == 'input' else 'recorded')
    assert isinstance(err, SignalError)
    text = str(err)
    what = ('the offline prediction' if which == 'input'
            else 'the recorded prediction (seat/accel_predicted linear_acceleration.z)')
    assert f'{what} is {state}' in text, text
    assert 'no comparison with the model' in text and 'exposure: no measurement' in text
    if which == 'input':
        assert "input channel(s) ['rear_wheel'] carry no signal" in text
    assert 'sensor?' not in text                              # a prediction is no sensor
    assert res.channels == [] and res.seat is None and res.time is None   # nothing compared
    ex = res.exposure
    assert ex.predicted.level == 'no measurement' and f'is {state}' in ex.predicted.no_measurement
    assert all(np.isnan(v) for v in vars(ex.error_db).values()), ex.error_db
    # the measured seat is alive: its exposure stands (numpy's r.m.s. of the compared rows)
    assert ex.measured.level in ('OK', 'WARN', 'ERROR') and ex.measured.a_w > 0.0


@pytest.mark.parametrize('dead', ['seat', 'prediction'])
def test_the_report_says_no_measurement_and_why_not_no_valid_stretch(tmp_path, drive, dead):
    # the result of a partial bag is written: its exposure words name the dead signal
    import json
    from html import escape

    from vibtx_ros.report.folder import write_report

    t, x, y = drive
    streams = (_streams(t, x, np.full_like(y, 9.81)) if dead == 'seat'
               else _streams(t, x, y, recorded=np.zeros_like(y)))
    res, err = _analysis(streams, 'offline' if dead == 'seat' else 'recorded')
    assert err is not None
    res.status, res.error = 'partial', str(err)
    doc = json.loads((write_report(res, tmp_path / 'r', plots=False) / 'report.json')
                     .read_text())
    who = 'measured' if dead == 'seat' else 'predicted'
    why = res.exposure.of(who).no_measurement
    assert f'is {"constant" if dead == "seat" else "dead"}' in why
    for key in ('exposure_verdict_wk', 'exposure_verdict'):
        assert doc[key][who] == f'no measurement: {why}', doc[key]
    # nothing was compared: no "matches the model (no flagged band)"
    assert doc['verdict'].startswith('The seat vibration was not compared with the model. '), \
        doc['verdict']
    if dead == 'seat':
        assert f'Exposure no measurement: {why}.' in doc['verdict'], doc['verdict']
    assert 'no valid stretch' not in json.dumps(doc['exposure_verdict'])
    nulls = doc['null_reasons']                     # before: 'no value'
    assert [nulls[f'exposure.error_db.{k}'] for k in ('a_w', 'vdv8')] == [
        f'no measurement: {why}'] * 2, nulls
    page = (tmp_path / 'r' / 'index.html').read_text()
    assert f'No time-domain comparison ({escape(why)}).' in page
