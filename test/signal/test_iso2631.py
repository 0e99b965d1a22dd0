# SPDX-License-Identifier: Apache-2.0
"""
ISO 2631-1 weightings and exposure metrics against the standard and analytic signals.

Truths: the Annex A formula written out here a second time, the weighting
values quoted from the standard (to 4 figures), and closed forms for sines:
r.m.s. |W(f)| A / sqrt2, VDV (T 3 (|W| A)^4 / 8)^(1/4), crest factor sqrt2.
"""

import math
import pickle

import numpy as np
import pytest
import scipy.signal as ss
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from vibtx_ros.errors import SignalError
from vibtx_ros.signal.iso2631 import (
    Exposure,
    ExposureMeter,
    analog_sections,
    analog_weighting,
    band_limit,
    exposure_level,
    exposure_metrics,
    weight_signal,
    weighting_sos,
)

# ISO 2631-1:1997 weighting magnitudes (the brief's check values, to the decimals given).
TABLE = {
    'Wk': {0.5: 0.4182, 1.0: 0.4825, 2.0: 0.5314, 4.0: 0.9672, 8.0: 1.0364, 16.0: 0.7687},
    'Wd': {1.0: 1.011, 2.0: 0.8902, 4.0: 0.5119, 8.0: 0.2531},
}


def annex_a(f, kind):
    """Annex A, written out independently of the module: product of H_h H_l H_t H_s."""
    p = 2j * np.pi * np.asarray(f, dtype=float)
    w = lambda f_hz: 2 * np.pi * f_hz  # noqa: E731
    w1, w2 = w(0.4), w(100.0)
    hh = 1 / (1 + math.sqrt(2) * w1 / p + (w1 / p) ** 2)
    hl = 1 / (1 + math.sqrt(2) * p / w2 + (p / w2) ** 2)
    if kind == 'Wk':
        w3, w4, q4 = w(12.5), w(12.5), 0.63
        w5, q5, w6, q6 = w(2.37), 0.91, w(3.35), 0.91
        hs = ((1 + p / (q5 * w5) + (p / w5) ** 2) / (1 + p / (q6 * w6) + (p / w6) ** 2)
              * (w5 / w6) ** 2)
    else:
        w3, w4, q4 = w(2.0), w(2.0), 0.63
        hs = 1.0
    ht = (1 + p / w3) / (1 + p / (q4 * w4) + (p / w4) ** 2)
    return hh * hl * ht * hs


@pytest.mark.parametrize('kind', ['Wk', 'Wd'])
def test_analog_weighting_rounds_to_the_standard_values(kind):
    f = np.array(list(TABLE[kind]))
    mag = np.abs(analog_weighting(f, kind))
    decimals = [len(repr(v).split('.')[1]) for v in TABLE[kind].values()]
    assert [round(float(m), d) for m, d in zip(mag, decimals, strict=True)] == list(
        TABLE[kind].values())
    # ... and the independent formula gives the same table.
    assert_allclose(np.abs(annex_a(f, kind)), list(TABLE[kind].values()), rtol=6e-4)


@pytest.mark.parametrize('kind', ['Wk', 'Wd'])
def test_analog_weighting_equals_annex_a(kind):
    f = np.geomspace(0.05, 400, 500)
    assert_allclose(analog_weighting(f, kind), annex_a(f, kind), rtol=1e-12)
    assert len(analog_sections(kind)) == (4 if kind == 'Wk' else 3)


FS_LIST = [200.0, 250.0, 500.0, 1000.0, 2000.0]


def digital_error(kind, fs, f):
    _, h = ss.sosfreqz(weighting_sos(kind, fs), worN=f, fs=fs)
    return np.abs(np.abs(h) / np.abs(analog_weighting(f, kind)) - 1)


@pytest.mark.parametrize('kind', ['Wk', 'Wd'])
@pytest.mark.parametrize('fs', FS_LIST + [317.0, 48000.0])
def test_digital_magnitude_within_one_percent(kind, fs):
    f = np.geomspace(0.5, 40.0, 4000)
    err = digital_error(kind, fs, f)
    assert err.max() < 0.01
    assert err.max() < 0.0035                   # what the design actually achieves
    sos = weighting_sos(kind, fs)
    assert np.all(np.abs(np.roots(np.r_[1.0, sos[0, 4:]])) < 1)   # stable
    for row in sos:
        assert np.all(np.abs(np.roots(row[3:])) < 1)


@pytest.mark.parametrize('kind', ['Wk', 'Wd'])
def test_digital_magnitude_up_to_80_hz(kind):
    f = np.geomspace(40.0, 80.0, 500)
    for fs in (500.0, 1000.0, 2000.0):
        assert digital_error(kind, fs, f).max() < 0.0035


def test_plain_bilinear_misses_one_percent_at_200_hz():
    """Why the design is not a plain bilinear transform of the analog product."""
    fs = 200.0
    b = np.array([1.0])
    a = np.array([1.0])
    for _, bs, as_ in analog_sections('Wk'):
        b, a = np.polymul(b, bs), np.polymul(a, as_)
    bz, az = ss.bilinear(b, a, fs)
    f = np.geomspace(0.5, 40.0, 2000)
    _, h = ss.freqz(bz, az, worN=f, fs=fs)
    assert np.abs(np.abs(h) / np.abs(analog_weighting(f, 'Wk')) - 1).max() > 0.01


def test_phase_is_the_analog_phase_up_to_a_constant_delay():
    fs = 500.0
    f = np.geomspace(0.5, 40.0, 2000)
    _, h = ss.sosfreqz(weighting_sos('Wk', fs), worN=f, fs=fs)
    dphi = np.unwrap(np.angle(h / analog_weighting(f, 'Wk')))
    w = 2 * np.pi * f
    fit = np.polyfit(w, dphi, 1)
    assert abs(fit[0] * fs) < 1.5                           # at most ~1 sample
    assert np.abs(dphi - np.polyval(fit, w)).max() < 0.02   # rad


def sine(f_hz, rms, seconds, fs, phase=0.0):
    t = np.arange(round(seconds * fs)) / fs
    return math.sqrt(2) * rms * np.sin(2 * np.pi * f_hz * t + phase)


def test_4hz_sine_metrics():
    fs, seconds = 500.0, 60.0
    a = sine(4.0, 1.0, seconds, fs)
    w4 = abs(annex_a(4.0, 'Wk'))
    amp = math.sqrt(2) * w4
    vdv_truth = (seconds * 3 * amp ** 4 / 8) ** 0.25
    assert_allclose([w4, vdv_truth], [0.9672, 2.979], rtol=2e-4)
    m = exposure_metrics(a, fs)
    # Whole record, start transient of the 0.4 Hz high-pass included: small.
    assert_allclose(m.a_w, 0.9672, rtol=1e-3)
    assert_allclose(m.vdv, 2.979, rtol=1e-3)
    # Transient excluded: 10 s lead-in, then a new measurement on the running filter.
    meter = ExposureMeter(fs)
    lead = sine(4.0, 1.0, 10.0, fs)
    meter.update(lead)
    meter.reset(keep_filter=True)
    meter.update(sine(4.0, 1.0, seconds, fs, phase=2 * np.pi * 4.0 * 10.0))
    assert_allclose(meter.a_w, w4, rtol=2e-4)
    assert_allclose(meter.vdv, vdv_truth, rtol=2e-4)
    assert_allclose(meter.crest_factor, math.sqrt(2), rtol=1e-3)
    assert_allclose(meter.mtvv, w4, rtol=1e-3)
    assert_allclose(meter.running_rms, w4, rtol=1e-3)
    assert meter.duration_s == seconds and meter.n_samples == 30000


def test_wd_sine():
    fs = 250.0
    meter = ExposureMeter(fs, kind='Wd', k=1.4)
    meter.update(sine(2.0, 0.5, 20.0, fs))
    meter.reset(keep_filter=True)
    meter.update(sine(2.0, 0.5, 40.0, fs))
    w2 = abs(annex_a(2.0, 'Wd'))
    assert_allclose(meter.a_w, 0.5 * w2, rtol=5e-4)
    assert_allclose(meter.a8, 1.4 * 0.5 * w2, rtol=5e-4)      # T_exp = 8 h


def test_burst_mtvv_vdv_and_projections():
    fs = 500.0
    amp_rms = 2.0
    a = np.concatenate([np.zeros(5000), sine(8.0, amp_rms, 3.0, fs), np.zeros(10000)])
    meter = ExposureMeter(fs, k=1.0, exposure_s=4 * 3600.0)
    meter.update(a)
    w8 = abs(annex_a(8.0, 'Wk'))
    t_meas = a.size / fs
    # A full 1 s window inside the burst; the filter's switch-on transient adds < 1 %.
    assert_allclose(meter.mtvv, w8 * amp_rms, rtol=1e-2)
    vdv = (3.0 * 3 * (math.sqrt(2) * w8 * amp_rms) ** 4 / 8) ** 0.25
    assert_allclose(meter.vdv, vdv, rtol=5e-3)
    a_w = w8 * amp_rms * math.sqrt(3.0 / t_meas)
    assert_allclose(meter.a_w, a_w, rtol=5e-3)
    assert_allclose(meter.a8, a_w * math.sqrt(0.5), rtol=5e-3)
    assert_allclose(meter.vdv8, vdv * (4 * 3600.0 / t_meas) ** 0.25, rtol=5e-3)
    m = meter.metrics()
    assert m.level == exposure_level(m.a8, m.vdv8) == meter.level()
    assert m.mtvv_ratio > 1.5                                # ISO §6.3.3: transient


def test_running_rms_and_peak_against_brute_force():
    fs = 400.0
    rng = np.random.default_rng(7)
    a = rng.standard_normal(6000) * np.r_[np.ones(3000), 3 * np.ones(3000)]
    meter = ExposureMeter(fs, tau_s=0.5)
    aw = meter.update(a)
    sos = weighting_sos('Wk', fs)
    ref = ss.sosfilt(sos, a, zi=ss.sosfilt_zi(sos) * a[0])[0]
    assert_allclose(aw, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    n_tau = 200
    window = np.convolve(ref ** 2, np.ones(n_tau))[:ref.size] / n_tau
    assert_allclose(meter.mtvv, np.sqrt(window.max()), rtol=1e-10)
    assert_allclose(meter.running_rms, np.sqrt(window[-1]), rtol=1e-10)
    assert_allclose(meter.peak, np.abs(ref).max(), rtol=1e-14)
    assert_allclose(meter.a_w, np.sqrt(np.mean(ref ** 2)), rtol=1e-12)
    assert_allclose(meter.vdv, (np.sum(ref ** 4) / fs) ** 0.25, rtol=1e-12)


@settings(max_examples=25, deadline=None)
@given(sizes=st.lists(st.integers(0, 900), min_size=1, max_size=20), seed=st.integers(0, 9))
def test_chunked_streaming_equals_offline(sizes, seed):
    fs = 200.0
    rng = np.random.default_rng(seed)
    a = 9.81 + rng.standard_normal(sum(sizes) + 1)
    meter = ExposureMeter(fs, kind='Wd', k=1.4, exposure_s=3600.0)
    pieces, i = [], 0
    for s in sizes + [a.size - sum(sizes)]:
        pieces.append(meter.update(a[i:i + s]))
        i += s
    offline = exposure_metrics(a, fs, kind='Wd', k=1.4, exposure_s=3600.0)
    stream = meter.metrics().to_dict()
    offline = offline.to_dict()
    assert stream.keys() == offline.keys()
    assert stream.pop('level') == offline.pop('level')
    assert_allclose(list(stream.values()), list(offline.values()), rtol=1e-11)
    assert_allclose(np.concatenate(pieces), weight_signal(a, fs, 'Wd'), rtol=0, atol=1e-13)


@pytest.mark.parametrize('kind, fs, tau_s', [('Wk', 500.0, 1.0), ('Wd', 200.0, 0.3)])
def test_counted_blocks_equal_the_masked_path_to_the_bit(kind, fs, tau_s):
    # A counted block of up to 4096 samples takes update()'s fast path (the window in a
    # ring, the MTVV from the largest window sum); an all-True mask takes the general one
    # (the window and the block concatenated, every running r.m.s. taken): the same bits,
    # through the first second, the ring's wrap, blocks past the fast path's size, a
    # rejected non-finite block, a pickled copy and a reset keeping the filter.
    rng = np.random.default_rng(3)
    a = 9.81 + np.cumsum(rng.standard_normal(30000)) * 0.05
    sizes = [32] * 300 + [1, 4096, 4097, 7, 5000] + [32] * 400
    fast = ExposureMeter(fs, kind=kind, k=1.4, tau_s=tau_s)
    ref = ExposureMeter(fs, kind=kind, k=1.4, tau_s=tau_s)
    i = 0
    for j, n in enumerate(sizes):
        x = a[i:i + n]
        i += n
        if j == 350:
            fast.reset(keep_filter=True)
            ref.reset(keep_filter=True)
        if j == 250:  # a copy continues as the meter would have (its ring is its own)
            fast = pickle.loads(pickle.dumps(fast))
        if j == 200:
            bad = x.copy()
            bad[5] = np.inf
            with pytest.raises(SignalError, match='non-finite'):
                fast.update(bad)
        y_fast, y_ref = fast.update(x), ref.update(x, np.ones(n, bool))
        assert y_fast.tobytes() == y_ref.tobytes(), (j, n)
        assert fast.metrics() == ref.metrics(), (j, n)
    assert fast.n_samples == ref.n_samples > 10 * fast._n_tau


def test_gravity_offset_needs_no_transient():
    fs = 500.0
    a = sine(6.0, 0.7, 20.0, fs)
    plain = exposure_metrics(a, fs)
    offset = exposure_metrics(a + 9.81, fs)
    for key in ('a_w', 'mtvv', 'peak', 'vdv', 'crest_factor'):
        assert_allclose(getattr(offset, key), getattr(plain, key), rtol=1e-9)
    cold = exposure_metrics(a + 9.81, fs, initial='zero')
    assert cold.peak > 2 * plain.peak                     # the step response of 9.81


#: The keys of ExposureMeter.metrics() as the predictor's /diagnostics have published them.
METRIC_KEYS = ['a_w_running', 'a_w', 'mtvv', 'peak', 'crest_factor', 'mtvv_ratio', 'vdv',
               'vdv_ratio', 'a8', 'vdv8', 'duration_s', 'excluded_s', 'n_samples', 'level']


def test_exposure_to_dict_keeps_the_published_keys_and_round_trips():
    fs = 500.0
    m = exposure_metrics(sine(4.0, 1.0, 5.0, fs), fs, kind='Wd', k=1.4)
    d = m.to_dict()
    assert list(d) == METRIC_KEYS
    assert Exposure(**d) == m
    assert d['a_w'] == m.a_w and d['n_samples'] == 2500 and d['level'] == m.level
    # the fields are the meter's own values, not a copy that can drift
    meter = ExposureMeter(fs, kind='Wd', k=1.4)
    meter.update(sine(4.0, 1.0, 5.0, fs))
    assert (m.a_w, m.vdv, m.a8, m.peak) == (meter.a_w, meter.vdv, meter.a8, meter.peak)


def test_empty_meter():
    meter = ExposureMeter(500.0)
    assert meter.update(np.zeros(0)).size == 0
    m = meter.metrics()
    assert m.a_w == m.vdv == m.a8 == m.vdv8 == 0.0 and m.level == 'OK'
    assert math.isnan(m.crest_factor)


@pytest.mark.parametrize('a8, vdv8, level', [
    (0.0, 0.0, 'OK'), (0.4999, 9.09, 'OK'), (0.5, 0.0, 'WARN'), (0.0, 9.1, 'WARN'),
    (1.1499, 20.99, 'WARN'), (1.15, 0.0, 'ERROR'), (0.0, 21.0, 'ERROR'),
])
def test_exposure_level_thresholds(a8, vdv8, level):
    assert exposure_level(a8, vdv8) == level


def test_level_from_a_sine_exposure():
    fs = 500.0
    for rms, level in ((0.3, 'OK'), (0.6, 'WARN'), (1.3, 'ERROR')):
        meter = ExposureMeter(fs)                                 # 8 h at this a_w
        meter.update(sine(4.0, rms / abs(annex_a(4.0, 'Wk')), 30.0, fs))
        assert meter.level() == level, (rms, meter.a8, meter.vdv8)


def test_bad_inputs():
    with pytest.raises(SignalError, match='fs=99.0'):
        weighting_sos('Wk', 99.0)
    with pytest.raises(SignalError, match="kind='Wz'"):
        analog_weighting(1.0, 'Wz')
    with pytest.raises(SignalError, match='k=0.0'):
        ExposureMeter(500.0, k=0.0)
    meter = ExposureMeter(500.0)
    with pytest.raises(SignalError, match='exposure_s=-1.0'):
        meter.exposure_s = -1.0
    meter.update(np.ones(10))
    with pytest.raises(SignalError, match='non-finite'):
        meter.update(np.array([1.0, np.nan]))
    with pytest.raises(SignalError, match='shape'):
        meter.update(np.ones((3, 2)))
    assert meter.n_samples == 10


LOW_FS = [100.0, 128.0, 150.0, 199.0]


@pytest.mark.parametrize('kind', ['Wk', 'Wd'])
@pytest.mark.parametrize('fs', LOW_FS)
def test_below_200_hz_the_weighting_runs_to_fs_over_2(kind, fs):
    """The 100 Hz low-pass has no digital twin: folded into the transition's fit."""
    sos = weighting_sos(kind, fs)
    assert sos.shape[0] == len(analog_sections(kind)) - 1
    for row in sos:
        assert np.all(np.abs(np.roots(row[3:])) < 1)
    f = np.geomspace(0.5, min(40.0, 0.4 * fs), 2000)
    assert digital_error(kind, fs, f).max() < (0.025 if kind == 'Wk' else 0.035)
    b = band_limit(fs, kind)
    assert b.f_limit_hz == fs / 2 and b.weight == pytest.approx(
        abs(analog_weighting(fs / 2, kind)))
    assert str(fs / 2)[:4].rstrip('.0') in b.message() and 'fs / 2' in b.message()
    with pytest.raises(SignalError, match='needs fs >= 100'):
        weighting_sos(kind, 99.0)
    assert band_limit(200.0, kind) is None


def _band_noise_500(rng, seconds, slope):
    """Gaussian acceleration at 500 Hz, PSD ~ f^slope over 0.5-200 Hz (exact, by FFT)."""
    n = int(500 * seconds)
    f = np.fft.rfftfreq(n, 1 / 500)
    amp = np.where((f > 0.5) & (f < 200), np.maximum(f, 0.5) ** (slope / 2), 0.0)
    x = np.fft.irfft(amp * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)), n)
    return x / x.std()


@pytest.mark.parametrize('slope', [0.0, -1.0, -4.0])
def test_band_limit_estimate_matches_the_same_signal_at_500_hz(slope):
    """a_w at 100 Hz vs the same record at 500 Hz: the loss the trend estimate states."""
    rng = np.random.default_rng(7)
    x500 = _band_noise_500(rng, 300.0, slope)
    x100 = ss.decimate(x500, 5, ftype='fir', zero_phase=True)
    full = exposure_metrics(x500, 500.0).a_w
    low = exposure_metrics(x100, 100.0).a_w
    f, g = ss.welch(x100, 100.0, nperseg=1600)
    b = band_limit(100.0, 'Wk', f, g)
    assert b.slope == pytest.approx(slope, abs=0.3)
    # the loss, against the estimate (the decimation filter also takes ~0.5 % off at 45-50 Hz)
    assert full / low - 1 == pytest.approx(b.estimate, abs=0.004 + 0.15 * b.estimate)
    if slope == 0.0:
        assert b.estimate == pytest.approx(b.white, rel=0.15)
