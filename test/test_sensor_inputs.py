# SPDX-License-Identifier: Apache-2.0
"""
Inputs that real sensors give: gravity and bias on accelerometers, IMUs on the axle and frame.

Truth: the full, unreduced model simulated from the road (exact FOH integration);
the sensor layouts' inputs are its own front-axle and rear-frame accelerations.
"""

from __future__ import annotations

import numpy as np
import pytest

from vibtx_ros import bagio
from vibtx_ros.cli import main
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.engine.predictor import PredictorParams, SeatPredictor
from vibtx_ros.signal.highpass import WINDOW_S, highpass, response
from vibtx_ros.sim.simulator import simulate_scenario

G = 9.80665


def _feed(pred: SeatPredictor, t: np.ndarray, X: np.ndarray):
    """Feed samples as the node's callbacks do (one message per channel, in stamp order)."""
    ts, ys = [], []
    for i, ti in enumerate(t.tolist()):
        for k in range(X.shape[1]):
            a, b = pred.feed(k, ti, float(X[i, k]))
            if len(a):
                ts.append(a)
                ys.append(b)
    return np.concatenate(ts), np.concatenate(ys)


def test_dc_blocker_response_is_what_its_docstring_says():
    # Analytic: H = 1 - D^2 with D the N-sample moving average; zero at DC, whole periods
    # in T (0.5, 1, 2 Hz with T = 10 s) pass exactly, elsewhere |H - 1| <= 1 / (N sin(pi f /
    # fs))^2, about 1 / (pi f T)^2.
    f = np.linspace(0.5, 20.0, 4000)
    for fs in (200.0, 500.0):
        h = response(f, fs)
        n = WINDOW_S * fs
        assert np.all(np.abs(h - 1) <= 1.0 / (n * np.sin(np.pi * f / fs)) ** 2 * (1 + 1e-9))
        assert np.abs(h - 1)[f <= 0.6].max() < 0.0041
        np.testing.assert_allclose(response([0.5, 1.0, 2.0], fs), 1.0, atol=1e-12)
        assert abs(response([0.0], fs)[0]) < 1e-12
    t = np.arange(int(60 * 500)) / 500
    x = np.sin(2 * np.pi * 0.73 * t)  # through the filter at one line = its response
    y = highpass(x + G, 500.0)
    k = t >= 2 * WINDOW_S
    w = 2 * np.pi * 0.73 * t[k]
    (a, b), *_ = np.linalg.lstsq(np.column_stack([np.sin(w), np.cos(w)]), y[k], rcond=None)
    np.testing.assert_allclose(a + 1j * b, response([0.73], 500.0)[0], atol=1e-6)
    assert np.abs(highpass(np.full(5000, G), 500.0)).max() < 1e-12  # gravity: no transient


# The sine drives' length, s: the exposure skips the predictor's start (24.9 s for the
# tractor at 500 Hz, settling_times()['start_s']); 15 s more are counted, 45 periods of the
# 3 Hz sine, 15 of MTVV's 1 s windows and the last 10 s the step check compares with. A
# steady sine's a_w, MTVV and the gravity-free reference do not depend on how long it is
# counted (the 60 s counted 35 s; the assertions compare runs of equal length).
SINE_S = 40.0


@pytest.fixture(scope='module')
def sine_exposure():
    """
    Feed the issue's case without gravity: tractor, 3 Hz 0.5 m/s^2 on both wheels.

    The exposure of the uninterrupted stream (``SINE_S``) through feed(): the reference of
    both the gravity and the reset test (one run of 40000 messages, not two).
    """
    fs = 500.0
    t = np.arange(int(SINE_S * fs)) / fs
    x = 0.5 * np.sin(2 * np.pi * 3.0 * t)
    pred = SeatPredictor(load_model('tractor'), PredictorParams(fs=fs))
    _feed(pred, t, np.column_stack([x, x]))
    return pred.exposure()


def test_gravity_and_bias_change_nothing_and_the_start_step_does_not_count(sine_exposure):
    # The case: tractor, 3 Hz 0.5 m/s^2 on both wheels (SINE_S), through feed(),
    # with gravity and bias against without (sine_exposure).
    model = load_model('tractor')
    fs = 500.0
    t = np.arange(int(SINE_S * fs)) / fs
    x = 0.5 * np.sin(2 * np.pi * 3.0 * t)
    pred1 = SeatPredictor(model, PredictorParams(fs=fs))
    _, y1 = _feed(pred1, t, np.column_stack([x + G + 0.05, x + G + 0.05]))
    ex0, ex1 = sine_exposure, pred1.exposure()
    for key in ('a_w', 'vdv', 'vdv8', 'a8', 'mtvv'):
        assert getattr(ex1, key) == pytest.approx(getattr(ex0, key), rel=0.01), key
    assert ex1.level == ex0.level == 'OK'
    start = pred1.settling_times()['start_s']
    assert ex1.excluded_s == pytest.approx(start, abs=2 / fs)
    # steady a 3 Hz sine through the model: MTVV = a_w, no start-up transient in it
    assert ex1.mtvv == pytest.approx(ex1.a_w, rel=0.01)
    assert np.abs(y1).max() < 3 * np.abs(y1[-5000:]).max()  # no 9.81 m/s^2 step published


def test_exposure_continues_across_a_reset(sine_exposure):
    model = load_model('tractor')
    fs = 500.0
    # 24.9 s start, 5.1 s counted, a 1 s gap at 30 s, 4.9 s to settle again, 9.1 s counted
    t = np.arange(int((SINE_S + 5.0) * fs)) / fs
    t = np.concatenate([t[t < 30.0], t[t >= 31.0]])  # a 1 s gap: the stream resets
    x = 0.5 * np.sin(2 * np.pi * 3.0 * t) + G
    pred = SeatPredictor(model, PredictorParams(fs=fs))
    _feed(pred, t, np.column_stack([x, x]))
    ex, st = pred.exposure(), pred.stream_stats()
    times = pred.settling_times()
    assert st['resets'] == 1 and not st['settling']
    assert ex.excluded_s == pytest.approx(times['start_s'] + times['reset_s'], abs=0.05)
    assert ex.duration_s + ex.excluded_s == pytest.approx(SINE_S + 4.0, abs=0.1)
    # the same sine without the gap (and without gravity: sine_exposure)
    assert ex.a_w == pytest.approx(sine_exposure.a_w, rel=0.01)


@pytest.fixture(scope='module')
def road_run():
    """
    Simulate the axle + frame layout of the rear-mounted machine on a class C road.

    Raw IMUs (gravity, bias) at 200 and 500 Hz; the same drive without gravity is the
    scenario's own ground truth (``Scenario.ground``: the axle's and frame's accelerations
    before any sensor), not a second simulation.
    """
    full = load_model('rear_mounted_axle_frame', reduce=False)
    kw = dict(profile_class='C', speed=2.0, duration=40.0, hitch_force_rms=500.0, seed=11,
              start_time=100.0)
    return {rate: simulate_scenario(full, fs=rate, gravity=G, accel_bias=0.05, **kw)
            for rate in (200.0, 500.0)}


@pytest.mark.slow(reason='a simulated drive with raw IMUs, then vibtx predict on it')
@pytest.mark.parametrize('rate', [200.0, 500.0])
def test_vibtx_predict_from_axle_and_frame_imus_equals_the_machine(tmp_path, road_run, rate):
    # Prescribed-motion identity through the CLI: raw IMU values (gravity, bias) in, the full
    # model's seat out, within 1 % r.m.s. once settled; and the same exposure as without gravity.
    raw = road_run[rate]
    bag = bagio.write_topics(tmp_path / 'raw', raw.topics)
    out = tmp_path / 'pred'
    assert main(['predict', str(bag), '--config', 'rear_mounted_axle_frame.yaml', '--out',
                 str(out), '--sample-rate', str(rate)]) == 0
    got = bagio.read_fields(out, {'seat/accel_predicted': ['linear_acceleration.z']})
    pt = got['seat/accel_predicted'].stamps
    py = got['seat/accel_predicted'].values[:, 0] - G   # REP 145 (include_gravity): g on z
    pred = SeatPredictor(load_model('rear_mounted_axle_frame'),
                         PredictorParams(fs=rate))
    settled = pt >= raw.t[0] + pred.settling_times()['start_s']
    idx = np.round((pt[settled] - raw.t[0]) * rate).astype(int)
    truth = raw.seat_true[idx]
    rel = np.sqrt(np.mean((py[settled] - truth) ** 2) / np.mean(truth ** 2))
    print(f'vibtx predict, axle + frame IMUs with gravity at {rate:g} Hz: r.m.s. error '
          f'{100 * rel:.3f} % of the seat over {settled.sum() / rate:.1f} s')
    assert settled.sum() > 8 * rate and rel < 0.01, rel


def test_sensor_exposure_with_and_without_gravity(road_run):
    raw = road_run[200.0]
    model = load_model('rear_mounted_axle_frame')
    # without gravity: the simulated accelerations themselves (what a drive with gravity=0
    # and accel_bias=0 records, bit for bit), the hitch forces as recorded; the raw IMUs
    # are those plus g and the bias
    clean = {}
    for c in model.channels:
        clean[c.name] = raw.ground[c.name]['d2z'] if c.motion else raw.inputs[c.name]
        if c.motion:
            np.testing.assert_allclose(raw.inputs[c.name] - clean[c.name], G + 0.05,
                                       rtol=0, atol=1e-9)
    ex = []
    for inputs in (clean, raw.inputs):
        pred = SeatPredictor(model, PredictorParams(fs=200.0))
        X = np.column_stack([inputs[c.name] for c in model.channels])
        _feed(pred, raw.t, X)
        ex.append(pred.exposure())
    for key in ('a_w', 'vdv', 'a8', 'vdv8'):
        assert getattr(ex[1], key) == pytest.approx(getattr(ex[0], key), rel=0.01), key
    assert ex[1].level == ex[0].level


@pytest.mark.slow(reason='the whole 120 s sample bag, as the main job reads it')
def test_realistic_sample_bag_reports_nothing_for_the_model_machine(tmp_path, capsys):
    # The main job's alternative: bash .ci/main --bag bags/rear_mounted_sensors --config
    # rear_mounted_sensors.yaml. Raw sensors (gravity, bias, noise, the pins' static load) of
    # a machine equal to the model: nothing flagged, the noise floor as the error.
    import json

    from vibtx_ros.resources import bag_path

    bag = bag_path('rear_mounted_sensors')
    summary = bagio.bag_summary(bag)
    params = json.loads(summary.custom['vibtx.simulate'])
    # bags recorded before issue 12 name the sample rate 'rate'
    assert params.get('fs', params.get('rate')) == 200.0 and params['duration'] == 120.0
    assert params['gravity'] == G and params['accel_bias'] == 0.05
    out = tmp_path / 'report'
    # the numbers, not the pictures (those: test_report_main_job.py): --no-plots
    assert main(['report', '--bag', str(bag), '--config', 'rear_mounted_sensors.yaml',
                 '--out', str(out), '--no-plots']) == 0
    rep = json.loads((out / 'report.json').read_text())
    assert not list(out.rglob('*.png')) and not [f for f in rep['files'] if '.png' in f]
    assert (out / 'index.html').is_file() and 'summary.json' in (out / 'index.html').read_text()
    assert rep['prediction']['source'] == 'recorded'
    assert not rep['flagged'] and not any(ch['flagged_bands_hz'] for ch in rep['channels'])
    assert rep['time']['rel_rms_error'] < 0.04
    ex = rep['exposure']
    assert ex['predicted']['a_w'] == pytest.approx(ex['measured']['a_w'], rel=0.01)
