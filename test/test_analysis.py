# SPDX-License-Identifier: Apache-2.0
"""
Measured vs predicted analysis on bags with a known truth.

The seat signals come from :func:`scipy.signal.lsim` of analytic transfer functions
(``analysis_support``), never from the model code under test; the truths are the
analytic transmissibility ``(cs + k)/(ms^2 + cs + k)``, the analytic SDOF peak height,
the injected noise and the counts written.
"""

import math

import numpy as np
import pytest
from analysis_support import (SEAT_K, SEAT_M, imu, lsim, sdof_model, sdof_peak, sdof_tf,
                              simulate, two_input_model, two_input_tf)
from scipy import signal
from scipy.stats import norm

from vibtx_ros import bagio
from vibtx_ros.analysis import (AnalysisParams, ExposureComparison, SeatExposure,
                                TimeComparison, analyze_bag, analyze_streams)
from vibtx_ros.analysis.exposure import ExposureErrors, time_domain
from vibtx_ros.analysis.seat_levels import SeatBand
from vibtx_ros.analysis.grid import GridSummary, TopicCounts
from vibtx_ros.analysis.prediction import PredictionSummary
from vibtx_ros.analysis.spectra import SpectralSummary
from vibtx_ros.analysis.result import (AnalysisResult, BandErrors, BandRow, ChannelPeaks,
                                      FlaggedBand, Peak, PeakErrors)
from vibtx_ros.signal.highpass import highpass

FS = 200.0
NOISE = 0.05          # m/s^2 r.m.s. white noise on the measured seat
Z95 = float(norm.ppf(0.975))


def _tf(tf, f):
    return signal.freqresp(tf, 2 * np.pi * np.asarray(f))[1]


@pytest.fixture(scope='module')
def nominal(tmp_path_factory):
    """120 s, 200 Hz: rear-wheel input, seat with zeta = 0.3; mcap and sqlite3 copies."""
    root = tmp_path_factory.mktemp('nominal')
    t, X, y0, y = simulate([sdof_tf(0.3)], 120.0, FS, seed=1, noise=NOISE)
    series = {'rear_wheel/accel': imu(t, X[:, 0]), 'seat/accel': imu(t, y)}
    paths = {s: bagio.write_topics(root / s, series, storage=s) for s in ('mcap', 'sqlite3')}
    res = analyze_bag(paths['mcap'], sdof_model(0.3))
    return {'t': t, 'X': X, 'y0': y0, 'y': y, 'paths': paths, 'result': res}


def test_h1_equals_transmissibility_within_random_error(nominal):
    res = nominal['result']
    ch = res.channel('rear_wheel')
    assert ch.estimator == 'siso_h1' and res.mimo is None
    T = _tf(sdof_tf(0.3), res.f)
    # The model FRF is the analytic transmissibility (the model is exact here).
    np.testing.assert_allclose(ch.H_model, T, rtol=1e-9)
    sel = ch.coherence > 0.9
    assert sel.sum() > 200 and res.f[sel].max() > 15.0
    dev_mag = np.abs(np.abs(ch.H[sel]) / np.abs(T[sel]) - 1) / ch.rel_error[sel]
    dev_phase = np.abs(np.angle(ch.H[sel] / T[sel])) / ch.rel_error[sel]
    # 95 % bounds: over 20 seeds 87-95 % of the (correlated) bins fall inside, none
    # beyond 5.4 eps (the Bendat & Piersol eps is approximate at n_d ~ 12).
    assert np.mean(dev_mag <= Z95) > 0.8
    assert np.mean(dev_phase <= Z95) > 0.8
    assert dev_mag.max() < 6.5 and dev_phase.max() < 6.5
    # H1 <= H2 for noise on the output; coherence = H1/H2.
    np.testing.assert_allclose(ch.coherence, np.abs(ch.H1 / ch.H2), rtol=1e-9)
    for b in ch.bands:
        assert not b.flagged
        if b.coherence > 0.9:
            assert abs(b.mag_error_db) < 0.5, b
            assert abs(b.phase_error_deg) < 5.0, b
            assert b.frac > 0.99
    assert ch.frac > 0.995
    # Peak of the estimate at the analytic peak, r = 0.95 for zeta = 0.3.
    r, _ = sdof_peak(0.3)
    fn = math.sqrt(SEAT_K / SEAT_M) / (2 * math.pi)
    assert ch.peak.measured.f_hz == pytest.approx(r * fn, abs=0.1)
    assert ch.peak.model.f_hz == pytest.approx(r * fn, abs=0.02)


def test_time_comparison_writes_the_keys_report_json_had(nominal):
    res = nominal['result']
    d = res.to_dict()['time']
    assert list(d) == ['rms_measured', 'rms_predicted', 'rms_error', 'rel_rms_error',
                       'rms_ratio_db', 'correlation', 'n', 's', 'runs', 'note']
    assert TimeComparison(**d) == res.time
    assert d['rel_rms_error'] == pytest.approx(d['rms_error'] / d['rms_measured'], rel=1e-12)
    assert d['s'] == pytest.approx(d['n'] / res.grid.fs, rel=1e-12)
    # no stretch of 1 s to compare: report.json has only the count and the time, not NaNs
    assert TimeComparison().to_dict() == {'n': 0, 's': 0.0}


def test_grid_summary_writes_the_keys_report_json_had(nominal):
    res = nominal['result']
    d = res.to_dict()['grid']
    assert list(d) == ['fs', 't_start', 't_end', 'duration_s', 'n_rows', 'n_valid', 'valid_s',
                       'n_compared', 'compared_s', 'overlap']
    assert GridSummary(**{**d, 'overlap': tuple(d['overlap'])}) == res.grid
    assert d['duration_s'] == pytest.approx(d['t_end'] - d['t_start'], rel=1e-12)
    assert d['duration_s'] == pytest.approx((d['n_rows'] - 1) / d['fs'], rel=1e-9)
    assert d['valid_s'] == d['n_valid'] / d['fs'] and d['compared_s'] == d['n_compared'] / d['fs']
    assert d['n_compared'] <= d['n_valid'] <= d['n_rows']
    # a bag not analysed (the grid not reached) keeps report.json's empty grid
    assert AnalysisResult(bag='b', model='m', status='error', error='e',
                          params=res.params).to_dict()['grid'] == {}


def test_topic_counts_write_the_keys_report_json_had(nominal):
    res = nominal['result']
    doc = res.to_dict()['topics']
    assert list(doc) == list(res.topics) and len(doc) >= 2
    for topic, d in doc.items():   # every topic of this bag is gridded
        assert list(d) == ['msg_type', 'role', 'read', 'dropped', 'backwards_jumps', 'fields',
                           't_start', 't_end', 'duration_s', 'rate_hz', 'gap_s',
                           'longest_gap_s', 'reordered', 'gaps', 'long_gaps', 'used',
                           'dropped_total'], topic
        assert list(d['dropped']) == ['undecodable', 'nonfinite', 'backwards', 'duplicates',
                                      'outside_overlap']
        assert TopicCounts(**{**d, 'fields': tuple(d['fields'])}) == res.topics[topic]
        assert d['read'] == d['used'] + d['dropped_total'] == d['used'] + sum(
            d['dropped'].values())
        assert d['duration_s'] == d['t_end'] - d['t_start']
        assert d['rate_hz'] == pytest.approx(res.grid.fs, rel=1e-9)
    # a topic not reached before a failure: the counters only, as report.json had them
    assert TopicCounts(missing=True).to_dict() == {'read': 0, 'used': 0, 'missing': True,
                                                   'dropped': {}, 'dropped_total': 0}


def test_seat_comparison_writes_the_keys_report_json_had(nominal):
    res = nominal['result']
    d = res.to_dict()['seat']
    assert list(d) == ['bands', 'flagged_bands_hz', 'topic', 'message_field']
    assert (d['topic'], d['message_field']) == ('seat/accel', 'linear_acceleration.z')
    assert len(d['bands']) == len(res.seat.bands) > 5
    for row, band in zip(d['bands'], res.seat.bands, strict=True):
        assert list(row) == ['fc', 'lo', 'hi', 'n_bins', 'rms_measured', 'rms_predicted',
                             'level_error_db', 'coherence', 'phase_error_deg',
                             'resolution_limited', 'flagged']
        assert SeatBand(**row) == band
        assert row['level_error_db'] == pytest.approx(
            20 * math.log10(row['rms_measured'] / row['rms_predicted']), abs=1e-9)
    assert d['flagged_bands_hz'] == [b['fc'] for b in d['bands'] if b['flagged']]
    assert res.seat.psd_measured.shape == res.seat.H_pm.shape == res.f.shape
    assert AnalysisResult(bag='b', model='m', status='error', error='e',
                          params=res.params).to_dict()['seat'] == {}


def test_spectral_summary_writes_the_keys_report_json_had(nominal):
    res = nominal['result']
    d = res.to_dict()['spectral']
    assert list(d) == ['nperseg', 'noverlap', 'n_avg', 'n_d', 'df', 'window', 'detrend',
                       'f_max_hz', 'weighting_band_limit']
    assert SpectralSummary(**d) == res.spectral   # a rate >= 200 Hz: no band limit (None)
    assert d['df'] == res.grid.fs / d['nperseg']
    assert d['noverlap'] == round(res.params.overlap * d['nperseg']) and d['n_d'] <= d['n_avg']
    assert d['f_max_hz'] == res.f[-1]
    assert AnalysisResult(bag='b', model='m', status='error', error='e',
                          params=res.params).to_dict()['spectral'] == {}


def test_prediction_summary_writes_the_keys_report_json_had(nominal):
    res = nominal['result']
    d = res.to_dict()['prediction']
    assert list(d) == ['source', 'engine', 'topic', 'settle_s', 'n_compared']
    assert PredictionSummary(**d) == res.prediction
    assert d['source'] == 'offline' and d['topic'] == ''
    assert d['n_compared'] == res.grid.n_compared   # every compared row has a prediction
    assert AnalysisResult(bag='b', model='m', status='error', error='e',
                          params=res.params).to_dict()['prediction'] == {}


def test_exposure_comparison_writes_the_keys_report_json_had(nominal):
    res = nominal['result']
    d = res.to_dict()['exposure']
    assert list(d) == ['measured', 'predicted', 'error_db', 'weighting', 'k', 'exposure_s']
    seat = ['a_w', 'mtvv', 'vdv', 'crest_factor', 'a8', 'vdv8', 'duration_s', 'runs', 'level']
    assert list(d['measured']) == list(d['predicted']) == seat
    assert list(d['error_db']) == ['a_w', 'mtvv', 'vdv', 'a8', 'vdv8']
    back = ExposureComparison(**dict(d, measured=SeatExposure(**d['measured']),
                                     predicted=SeatExposure(**d['predicted']),
                                     error_db=ExposureErrors(**d['error_db'])))
    assert back == res.exposure
    m, p = res.exposure.measured, res.exposure.predicted
    assert d['error_db']['a_w'] == pytest.approx(20 * math.log10(p.a_w / m.a_w), rel=1e-12)
    # a dead seat sensor: the level and the reason only, as report.json has them
    dead = SeatExposure(level='no measurement', no_measurement='seat/accel is constant')
    assert ExposureComparison(dead).to_dict() == {
        'measured': {'level': 'no measurement', 'no_measurement': 'seat/accel is constant'}}


def test_channel_peaks_write_the_keys_report_json_had(nominal):
    ch = nominal['result'].channels[0]
    d = ch.summary()['peak']
    assert list(d) == ['measured', 'predicted', 'model', 'comparison', 'vs_model']
    assert list(d['measured']) == list(d['predicted']) == ['f_hz', 'zeta', 'magnitude']
    assert list(d['model']) == ['f_hz', 'zeta', 'magnitude', 'basis', 'mode_hz']
    assert list(d['comparison']) == ['height_error_db', 'f_error_hz', 'zeta_ratio', 'basis']
    assert d['vs_model']['basis'] == 'frf' and d['comparison']['basis'] == 'predicted'
    back = ChannelPeaks(*(Peak(**d[k]) for k in ('measured', 'predicted', 'model')),
                        PeakErrors(**d['comparison']), PeakErrors(**d['vs_model']))
    assert back == ch.peak
    m, p = ch.peak.measured, ch.peak.predicted
    assert d['comparison']['height_error_db'] == pytest.approx(
        20 * math.log10(m.magnitude / p.magnitude), rel=1e-12)
    # a channel without signal: its basis first, no predicted peak, as report.json had it
    nan = Peak(math.nan, math.nan, math.nan)
    dead = ChannelPeaks(nan, None, nan, PeakErrors(math.nan, math.nan, math.nan, 'none'))
    assert list(dead.to_dict()) == ['measured', 'model', 'comparison']
    assert list(dead.to_dict()['comparison']) == ['basis', 'height_error_db', 'f_error_hz',
                                                  'zeta_ratio']


def test_band_rows_write_the_keys_report_json_had(nominal):
    ch = nominal['result'].channels[0]
    rows = ch.summary()['bands']
    assert list(rows[0]) == ['fc', 'lo', 'hi', 'n_bins', 'coherence', 'mag_error_db',
                             'phase_error_deg', 'frac', 'bound_db', 'basis', 'trusted',
                             'resolution_limited', 'vs_model', 'flagged']
    assert list(rows[0]['vs_model']) == ['mag_error_db', 'phase_error_deg', 'frac']
    back = [BandRow(**dict(r, vs_model=BandErrors(**r['vs_model']))) for r in rows]
    assert back == ch.bands
    assert all(r['fc'] == pytest.approx(math.sqrt(r['lo'] * r['hi']), rel=1e-12) for r in rows)
    # a channel without signal: no resolution flag, no comparison with the model
    dead = BandRow(1.0, 0.9, 1.1, 0, math.nan, math.nan, math.nan, math.nan, math.nan,
                   basis='none', trusted=False, flagged=False)
    assert list(dead.to_dict()) == ['fc', 'lo', 'hi', 'n_bins', 'coherence', 'mag_error_db',
                                    'phase_error_deg', 'frac', 'bound_db', 'basis', 'trusted',
                                    'flagged']


def test_time_domain_and_exposure_against_the_injected_noise(nominal):
    res = nominal['result']
    y0 = nominal['y0']
    assert res.prediction.source == 'offline'
    # Predicted = noise-free seat: the r.m.s. error is the injected noise.
    assert res.time.rms_error == pytest.approx(NOISE, rel=0.05)
    s0 = float(np.std(y0))
    assert res.time.correlation == pytest.approx(s0 / math.hypot(s0, NOISE), abs=2e-3)
    assert res.time.rms_predicted == pytest.approx(s0, rel=0.02)
    assert res.time.s > 100.0
    ex = res.exposure
    for key in ('a_w', 'mtvv', 'vdv', 'a8', 'vdv8'):
        assert getattr(ex.measured, key) > 0 and getattr(ex.predicted, key) > 0
        # White noise of 0.05 m/s^2 adds little weighted energy to a 0.3 m/s^2 a_w.
        assert abs(getattr(ex.error_db, key)) < 0.3, (key, ex.error_db)
    # A(8) = a_w sqrt(T/8 h) with T = 8 h.
    assert ex.measured.a8 == pytest.approx(ex.measured.a_w, rel=1e-12)
    assert res.flagged == []
    assert not res.seat.flagged_bands_hz


def test_seat_damping_plus_50_percent_is_flagged_with_the_sdof_peak_ratio(tmp_path):
    t, X, _, y = simulate([sdof_tf(0.45)], 90.0, FS, seed=2, noise=NOISE)
    bag = bagio.write_topics(tmp_path / 'damped',
                             {'rear_wheel/accel': imu(t, X[:, 0]), 'seat/accel': imu(t, y)})
    res = analyze_bag(bag, sdof_model(0.3))
    ch = res.channel('rear_wheel')
    fn = math.sqrt(SEAT_K / SEAT_M) / (2 * math.pi)
    seat_band = next(b for b in ch.bands if b.lo <= fn < b.hi)
    assert seat_band.flagged and seat_band.mag_error_db < -1.5
    assert seat_band.coherence > 0.99
    assert seat_band.fc in [b.band.fc for b in res.flagged]
    rows = res.to_dict()['flagged']   # report.json's rows: the band's keys, then the channel
    assert len(rows) == len(res.flagged) == len(ch.flagged)
    for r, b in zip(rows, res.flagged, strict=True):
        assert list(r) == [*b.band.to_dict(), 'channel'] and r['channel'] == 'rear_wheel'
        assert FlaggedBand(r.pop('channel'), BandRow(**dict(
            r, vs_model=BandErrors(**r['vs_model'])))) == b
    # Lower measured peak, by the analytic SDOF ratio |T|max(0.45) / |T|max(0.3).
    expected = 20 * math.log10(sdof_peak(0.45)[1] / sdof_peak(0.3)[1])   # -2.20 dB
    for c in (ch.peak.comparison, ch.peak.vs_model):
        assert c.height_error_db < 0
        assert c.height_error_db == pytest.approx(expected, abs=0.3)
    assert ch.peak.measured.zeta > ch.peak.model.zeta
    # With 16 s segments the estimator bias is negligible: both comparisons agree.
    assert seat_band.vs_model.mag_error_db == pytest.approx(seat_band.mag_error_db,
                                                                  abs=0.2)
    # More damping transmits more above sqrt(2) fn: those bands are flagged positive.
    hi = [b for b in ch.bands if b.fc > 5.0 and b.flagged]
    assert hi and all(b.mag_error_db > 1.5 for b in hi)
    assert res.seat.flagged_bands_hz


def test_both_storages_give_the_same_report(nominal):
    a = nominal['result'].to_dict()
    b = analyze_bag(nominal['paths']['sqlite3'], sdof_model(0.3)).to_dict()
    a.pop('bag')
    b.pop('bag')
    assert a == b


def test_analyze_streams_equals_analyze_bag(nominal):
    t, X, y = nominal['t'], nominal['X'], nominal['y']
    streams = {'/rear_wheel/accel': imu(t + 1.7e9, X[:, 0]), 'seat/accel': imu(t + 1.7e9, y)}
    res = analyze_streams(streams, sdof_model(0.3), name='live')
    ref = nominal['result']
    ch, ref_ch = res.channel('rear_wheel'), ref.channel('rear_wheel')
    np.testing.assert_allclose(ch.H, ref_ch.H, rtol=1e-6)
    assert res.topics['rear_wheel/accel'].read == t.size


def test_recorded_prediction_is_used_when_present(tmp_path, nominal):
    t, X, y0, y = (nominal[k] for k in ('t', 'X', 'y0', 'y'))
    # what a node records: the seat without its DC (the analyzer blocks the measured seat's
    # DC the same way)
    y0 = highpass(y0[100:], FS, start='mean')
    series = {'rear_wheel/accel': imu(t, X[:, 0]), 'seat/accel': imu(t, y),
              'seat/accel_predicted': imu(t[100:], y0)}
    bag = bagio.write_topics(tmp_path / 'recorded', series)
    res = analyze_bag(bag, sdof_model(0.3), params=AnalysisParams(settle_s=0.0))
    assert res.prediction.source == 'recorded'
    assert res.topics['seat/accel_predicted'].role == 'recorded_prediction'
    assert res.grid.t_start == pytest.approx(float(bagio.read_fields(
        bag, {'seat/accel_predicted': ['linear_acceleration.z']})['seat/accel_predicted']
        .stamps[0]), abs=1e-6)
    # The recorded prediction is the exact noise-free seat: the error is the noise alone.
    assert res.time.rms_error == pytest.approx(NOISE, rel=0.05)


def test_mimo_h1_with_independent_inputs(tmp_path):
    tf_f, tf_r = two_input_tf()
    t, X, _, y = simulate([tf_f, tf_r], 90.0, FS, seed=8, noise=NOISE, over=4)
    bag = bagio.write_topics(tmp_path / 'two', {'front_wheel/accel': imu(t, X[:, 0]),
                                                'rear_wheel/accel': imu(t, X[:, 1]),
                                                'seat/accel': imu(t, y)})
    res = analyze_bag(bag, two_input_model())
    assert res.mimo is not None and res.mimo.trusted
    assert not any('MIMO' in w for w in res.warnings)
    assert max(b['cond_normalized'] for b in res.mimo.bands) < 3
    assert max(b['input_coherence']['front_wheel~rear_wheel'] for b in res.mimo.bands) < 0.3
    for ch, tf in zip(res.channels, (tf_f, tf_r), strict=True):
        assert ch.estimator == 'mimo_h1'
        T = _tf(tf, res.f)
        np.testing.assert_allclose(ch.H_model, T, rtol=1e-9)
        sel = ch.coherence_used > 0.9
        assert sel.sum() > 100
        dev = np.abs(np.abs(ch.H[sel] / T[sel]) - 1) / ch.rel_error[sel]
        assert np.mean(dev <= Z95) > 0.8 and dev.max() < 6.5
        assert not ch.flagged
        # The SISO H1 of one input is biased by the other only through noise here.
        assert ch.frac > 0.99


def test_mimo_warns_when_front_and_rear_see_the_same_delayed_profile(tmp_path):
    tf_f, tf_r = two_input_tf()
    over, dur = 4, 90.0
    delay = 2.84 / 2.0            # wheelbase / speed, s
    n_d = int(round(delay * FS * over))
    rng = np.random.default_rng(9)
    n = int(dur * FS) * over
    sos = signal.butter(4, 40.0, fs=FS * over, output='sos')
    base = signal.sosfilt(sos, rng.standard_normal(n + n_d + 2000))[2000:]
    xf, xr = base[n_d:], base[:n]           # the rear wheel meets the profile later
    t_hi = np.arange(n) / (FS * over)
    y_hi = lsim(tf_f, t_hi, xf) + lsim(tf_r, t_hi, xr)
    t, xf, xr, y0 = t_hi[::over], xf[::over], xr[::over], y_hi[::over]
    y = y0 + NOISE * rng.standard_normal(t.size)
    bag = bagio.write_topics(tmp_path / 'delayed', {'front_wheel/accel': imu(t, xf),
                                                    'rear_wheel/accel': imu(t, xr),
                                                    'seat/accel': imu(t, y)})
    res = analyze_bag(bag, two_input_model())
    assert not res.mimo.trusted
    assert any('MIMO H1 not trusted' in w and 'front_wheel in ' in w for w in res.warnings)
    assert any('MIMO H1 not trusted' in w and 'rear_wheel in ' in w for w in res.warnings)
    bands = res.mimo.bands
    assert sum(not b['trusted'] for b in bands) >= len(bands) - 1
    for b in bands:
        if not b['trusted']:
            assert min(c['input_coherence'] for c in b['channels'].values()) > 0.8
            assert b['input_coherence']['front_wheel~rear_wheel'] > 0.8
    # The model is right: the fallback comparison (SISO H1 of measured vs predicted
    # seat) flags nothing, and the seat spectra agree.
    for ch in res.channels:
        assert all(b.basis == 'predicted_siso' for b in ch.bands if not b.trusted)
        assert not ch.flagged
    assert not res.seat.flagged_bands_hz
    assert res.time.rms_error == pytest.approx(NOISE, rel=0.1)


def test_mimo_summary_writes_report_json_rows_as_they_were():
    # the typed summary's JSON form is the band rows and the verdict, nothing else
    from vibtx_ros.analysis.mimo import MimoSummary
    rows = [{'fc': 2.0, 'trusted': True, 'ill_conditioned': False, 'channels': {}}]
    s = MimoSummary(np.ones(3), np.ones(3), np.ones(3), {}, np.ones((3, 2)), ('a', 'b'),
                    rows, True)
    assert s.report_dict() == {'bands': rows, 'trusted': True}
    assert list(s.report_dict()) == ['bands', 'trusted']


@pytest.mark.parametrize('runs', [1, 2])
@pytest.mark.parametrize('dead', ['measured', 'predicted'])
def test_a_flat_signal_has_no_level_ratio_rather_than_an_infinite_one(dead, runs):
    # A dead seat (or a zero prediction) has no r.m.s. to compare: every ratio in dB is
    # NaN (no measurement), never -inf or +inf, and the live side keeps its own level.
    fs = 100.0
    t = np.arange(int(20 * fs)) / fs
    live = np.sin(2 * np.pi * 3.0 * t)
    flat = np.full_like(t, -3.3)      # one value: its mean's removal leaves 9e-16 of rounding
    ym, yp = (flat, live) if dead == 'measured' else (live, flat)
    ok = np.ones(t.size, bool)
    ok[900:1000] = runs == 1                          # two runs: a gap of 1 s
    td = time_domain(t, ym, yp, ok, fs, AnalysisParams())
    assert td.time.runs == runs
    assert math.isnan(td.time.rms_ratio_db) and math.isnan(td.time.correlation)
    assert (td.time.rms_measured, td.time.rms_predicted)[dead == 'measured'] == pytest.approx(
        math.sqrt(0.5), rel=1e-3)
    assert (td.time.rms_measured, td.time.rms_predicted)[dead == 'predicted'] == 0.0
    errors = vars(td.exposure.error_db)
    assert errors and all(math.isnan(v) for v in errors.values()), errors
