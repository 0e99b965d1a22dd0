# SPDX-License-Identifier: Apache-2.0
"""Welch spectra, H1/H2/MIMO FRF estimates, coherences, bands and half-power damping."""

import numpy as np
import pytest
import scipy.signal as ss
from numpy.testing import assert_allclose

from vibtx_ros.errors import SignalError
from vibtx_ros.signal.estimation import (
    band_statistics,
    cross_spectral_matrix,
    equivalent_averages,
    frac,
    mimo_h1,
    peak_and_damping,
    random_error_magnitude,
    siso,
    third_octave_bands,
)

FS = 100.0  # Hz


def _resonator(fn, zeta, fs=FS):
    """Digital SDOF base-excitation-like low-pass (bilinear transform), (b, a)."""
    wn = 2 * np.pi * fn
    return ss.bilinear([wn ** 2], [1.0, 2 * zeta * wn, wn ** 2], fs)


def _freqz(ba, f):
    return ss.freqz(*ba, worN=f, fs=FS)[1]


# -- Welch against scipy -------------------------------------------------------------------
@pytest.mark.parametrize('overlap, detrend, nperseg', [(0.5, 'linear', 256),
                                                       (0.67, 'constant', 300),
                                                       (0.5, 'constant', 255)])
def test_matches_scipy_csd_and_welch(overlap, detrend, nperseg):
    rng = np.random.default_rng(0)
    X = rng.standard_normal((5000, 3)) + np.linspace(0, 3, 5000)[:, None]
    X[:, 1] += 0.5 * X[:, 0]
    f, G, n_avg = cross_spectral_matrix(X, FS, nperseg=nperseg, overlap=overlap,
                                        detrend=detrend)
    noverlap = int(round(overlap * nperseg))
    assert n_avg == (5000 - noverlap) // (nperseg - noverlap)
    for i in range(3):
        fw, p = ss.welch(X[:, i], FS, nperseg=nperseg, noverlap=noverlap, detrend=detrend)
        assert_allclose(f, fw)
        assert_allclose(G[:, i, i].real, p, rtol=1e-10)
        assert_allclose(G[:, i, i].imag, 0, atol=1e-14)
        for j in range(3):
            _, pij = ss.csd(X[:, i], X[:, j], FS, nperseg=nperseg, noverlap=noverlap,
                            detrend=detrend)
            assert_allclose(G[:, i, j], pij, rtol=1e-10, atol=1e-14 * np.abs(pij).max())


def test_invalid_samples_skip_whole_segments():
    """Skipped segments: the result is the segment-weighted mean of the clean runs."""
    rng = np.random.default_rng(1)
    nper, step = 128, 64
    X = rng.standard_normal((4000, 2))
    valid = np.ones(4000, bool)
    valid[1000:1100] = False
    X[1000:1100] = np.nan
    f, G, n_avg = cross_spectral_matrix(X, FS, nperseg=nper, valid=valid)
    # runs [0, 1000) and [1152, 4000): segment starts at multiples of the step
    run1, run2 = X[:1000], X[1152:]
    n1 = (1000 - nper) // step + 1
    n2 = (run2.shape[0] - nper) // step + 1
    assert n_avg == n1 + n2
    for i in range(2):
        for j in range(2):
            p1 = ss.csd(run1[:, i], run1[:, j], FS, nperseg=nper, detrend='linear')[1]
            p2 = ss.csd(run2[:, i], run2[:, j], FS, nperseg=nper, detrend='linear')[1]
            assert_allclose(G[:, i, j], (n1 * p1 + n2 * p2) / (n1 + n2), rtol=1e-10,
                            atol=1e-14)
    with pytest.raises(SignalError, match='NaN'):
        cross_spectral_matrix(X, FS, nperseg=nper)
    with pytest.raises(SignalError, match='no complete valid segment'):
        cross_spectral_matrix(X, FS, nperseg=nper, valid=np.zeros(4000, bool))


def test_equivalent_averages_welch_values():
    """Hann windows: rho(50 %) = 1/6 exactly (periodic window), so n_eq -> n / (1 + 1/18)."""
    n = 10_000
    assert equivalent_averages(n, 1024, 0.5) == pytest.approx(n / (1 + 2 / 36), rel=1e-3)
    assert equivalent_averages(n, 1024, 0.0) == n
    # more overlap, more segments from the same record, each worth less
    assert equivalent_averages(n, 1024, 0.67) < equivalent_averages(n, 1024, 0.5)


# -- SISO ----------------------------------------------------------------------------------
def test_h1_of_filtered_white_noise_within_random_error():
    """H1 of a known IIR filter with output noise: normalized errors are N(0, 1)."""
    rng = np.random.default_rng(2)
    n, nper, noise = 1024 * 60, 1024, 0.3
    ba = _resonator(8.0, 0.1)
    x = rng.standard_normal(n)
    y = ss.lfilter(*ba, x) + noise * rng.standard_normal(n)
    f, G, n_avg = cross_spectral_matrix(np.column_stack([x, y])[200:], FS, nperseg=nper)
    H1, H2, coh = siso(G[:, 0, 0], G[:, 1, 1], G[:, 0, 1])
    H = _freqz(ba, f)
    coh_true = np.abs(H) ** 2 / (np.abs(H) ** 2 + noise ** 2)
    use = (coh_true > 0.9) & (f > 0)
    assert use.sum() > 80
    eps = random_error_magnitude(coh, equivalent_averages(n_avg, nper))
    z_mag = (np.abs(H1) / np.abs(H) - 1) / eps
    z_phase = np.angle(H1 / H) / eps
    # ~110 bins, neighbours correlated by the window: the mean of z has a standard
    # error of ~0.13, its standard deviation ~0.1 (checked over 14 seeds)
    for z in (z_mag[use], z_phase[use]):
        assert 0.7 < z.std() < 1.3
        assert abs(z.mean()) < 0.45
        assert np.abs(z).max() < 5.0
    assert_allclose(coh[use], coh_true[use], atol=0.05)
    # algebraic identity H1 / H2 = coherence, and H2 >= H1 in magnitude
    assert_allclose(H1 / H2, coh, rtol=1e-10)
    assert (np.abs(H2) >= np.abs(H1) * (1 - 1e-12)).all()


def test_h2_unbiased_with_input_noise_h1_biased_by_coherence():
    rng = np.random.default_rng(3)
    n, nper = 1024 * 40, 1024
    ba = _resonator(6.0, 0.15)
    u = rng.standard_normal(n)
    x = u + 0.5 * rng.standard_normal(n)  # measured input with noise (PSD ratio 0.25)
    y = ss.lfilter(*ba, u)
    f, G, _ = cross_spectral_matrix(np.column_stack([x, y])[200:], FS, nperseg=nper)
    H1, H2, _ = siso(G[:, 0, 0], G[:, 1, 1], G[:, 0, 1])
    H = _freqz(ba, f)
    band = (f > 0.5) & (f < 15)
    assert np.median(np.abs(H2[band]) / np.abs(H[band])) == pytest.approx(1.0, abs=0.01)
    # H1 -> H * Guu / (Guu + Gnn) = H / 1.25
    assert np.median(np.abs(H1[band]) / np.abs(H[band])) == pytest.approx(0.8, abs=0.01)


def test_coherence_of_independent_noise_is_small():
    """E[coh] = 1 / n_eq for independent signals; no bin above 0.1."""
    rng = np.random.default_rng(4)
    X = rng.standard_normal((1024 * 50, 2))
    f, G, n_avg = cross_spectral_matrix(X, FS, nperseg=1024)
    _, _, coh = siso(G[:, 0, 0], G[:, 1, 1], G[:, 0, 1])
    n_eq = equivalent_averages(n_avg, 1024)
    assert coh[1:-1].mean() == pytest.approx(1 / n_eq, rel=0.15)
    assert coh.max() < 0.1


# -- MIMO ----------------------------------------------------------------------------------
def test_mimo_recovers_two_frfs_from_correlated_inputs():
    rng = np.random.default_rng(5)
    n, nper, noise, rho = 2048 * 40, 2048, 0.3, 0.6
    w1, w2 = rng.standard_normal((2, n))
    x1, x2 = w1, rho * w1 + np.sqrt(1 - rho ** 2) * w2  # unit variance, corr 0.6
    ba1, ba2 = _resonator(5.0, 0.15), _resonator(12.0, 0.1)
    y = ss.lfilter(*ba1, x1) + ss.lfilter(*ba2, x2) + noise * rng.standard_normal(n)
    f, G, n_avg = cross_spectral_matrix(np.column_stack([x1, x2, y])[200:], FS,
                                        nperseg=nper, overlap=0.67)
    n_eq = equivalent_averages(n_avg, nper, 0.67)
    r = mimo_h1(G, [0, 1], 2, n_d=n_eq)
    H = np.column_stack([_freqz(ba1, f), _freqz(ba2, f)])
    # analytic truths (white inputs: spectra proportional to their covariances)
    Cxx = np.array([[1.0, rho], [rho, 1.0]])
    cond_x = np.linalg.inv(Cxx).diagonal()  # 1 / conditioned input variances
    eps_true = np.sqrt(noise ** 2 * cond_x / (2 * (n_eq - 1))) / np.abs(H)
    Gyy = np.abs(H[:, 0] + rho * H[:, 1]) ** 2 + (1 - rho ** 2) * np.abs(H[:, 1]) ** 2 \
        + noise ** 2
    powers = np.abs(H) ** 2 / cond_x
    partial_true = powers / (powers + noise ** 2)
    mult_true = 1 - noise ** 2 / Gyy
    band = (f > 0.2) & (f < 25)
    for i in range(2):
        use = band & (eps_true[:, i] < 0.15)
        assert use.sum() > 150
        z_mag = (np.abs(r.H[use, i]) / np.abs(H[use, i]) - 1) / r.random_error[use, i]
        z_phase = np.angle(r.H[use, i] / H[use, i]) / r.random_error[use, i]
        for z in (z_mag, z_phase):
            # errors normalised by an *estimated* error: heavier tails than N(0, 1)
            assert abs(z.mean()) < 0.4 and 0.8 < z.std() < 1.3 and np.abs(z).max() < 6.5
    # the ordinary coherence of y with x2 alone is not the partial one:
    # |G_2y|^2 / (G_22 G_yy) with G_2y = rho H_1 + H_2
    _, _, coh_2y = siso(G[:, 1, 1], G[:, 2, 2], G[:, 1, 2])
    ord_true = np.abs(rho * H[:, 0] + H[:, 1]) ** 2 / Gyy
    low = (f > 0.5) & (f < 8)
    assert (np.abs(ord_true[low] - partial_true[low, 1]) > 0.05).all()
    # coherence estimates against their Bendat & Piersol random error sqrt(2) g (1 - g^2)/sqrt(n)
    for est, true in ((r.partial_coherence[:, 0], partial_true[:, 0]),
                      (r.partial_coherence[:, 1], partial_true[:, 1]),
                      (r.multiple_coherence, mult_true), (coh_2y, ord_true)):
        use = band & (true > 0.3)
        sig = np.sqrt(2 * true[use]) * (1 - true[use]) / np.sqrt(n_eq)
        z = (est[use] - true[use]) / sig
        assert abs(z.mean()) < 0.45 and 0.8 < z.std() < 1.35 and np.abs(z).max() < 6.5
    # input matrix: cond = (1 + rho) / (1 - rho) = 4, coherence rho^2
    assert np.median(r.cond[band]) == pytest.approx(4.0, rel=0.05)
    assert np.median(r.input_coherence[band, 0, 1]) == pytest.approx(rho ** 2, abs=0.02)
    assert_allclose(r.input_coherence[:, 0, 0], 1.0)


def test_mimo_single_input_equals_siso():
    rng = np.random.default_rng(6)
    X = rng.standard_normal((8192, 2))
    X[:, 1] += ss.lfilter(*_resonator(10.0, 0.2), X[:, 0])
    f, G, n_avg = cross_spectral_matrix(X, FS, nperseg=512)
    H1, _, coh = siso(G[:, 0, 0], G[:, 1, 1], G[:, 0, 1])
    r = mimo_h1(G, [0], 1, n_d=40.0)
    assert_allclose(r.H[:, 0], H1, rtol=1e-10)
    assert_allclose(r.multiple_coherence, coh, rtol=1e-9)
    assert_allclose(r.partial_coherence[:, 0], coh, rtol=1e-8)
    assert_allclose(r.random_error[:, 0], random_error_magnitude(coh, 40.0), rtol=1e-8)
    with pytest.raises(SignalError, match='distinct'):
        mimo_h1(G, [0, 1], 1)


# -- bands ---------------------------------------------------------------------------------
def test_third_octave_bands_match_iso266_nominal():
    c, lo, hi = third_octave_bands(0.5, 20.0)
    nominal = [0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10, 12.5, 16, 20]
    assert_allclose(c, nominal, rtol=0.02)
    assert_allclose(hi[:-1], lo[1:], rtol=1e-14)
    assert_allclose(hi / lo, 10 ** 0.1, rtol=1e-14)
    assert_allclose(np.sqrt(lo * hi), c, rtol=1e-14)
    assert_allclose(c[3], 1.0, rtol=1e-15)
    assert_allclose(c[13], 10.0, rtol=1e-15)


def test_band_statistics_known_gain_phase_and_frac():
    f = np.linspace(0, 25, 2001)
    Hp = 1.0 / (1.0 - (f / 5.0) ** 2 + 0.2j * f / 5.0)
    gain, phase = 10 ** (1.5 / 20), 0.3  # +1.5 dB, +0.3 rad everywhere
    c, lo, hi = third_octave_bands(0.5, 20.0)
    st = band_statistics(f, gain * np.exp(1j * phase) * Hp, Hp, lo, hi)
    assert (st.n_bins > 0).all()
    assert_allclose(st.magnitude_error_db, 1.5, rtol=1e-12)
    assert_allclose(st.phase_error_rad, phase, rtol=1e-12)
    assert_allclose(st.frac, 1.0, rtol=1e-12)
    assert frac(gain * np.exp(1j * phase) * Hp, Hp) == pytest.approx(1.0, rel=1e-12)
    # a measured FRF with the resonance moved: FRAC of the full FRF drops clearly
    Hm = 1.0 / (1.0 - (f / 6.0) ** 2 + 0.2j * f / 6.0)
    assert frac(Hm, Hp) < 0.7
    # masked bins are left out; an empty band gives nan
    mask = f < 10
    st2 = band_statistics(f, Hm, Hp, lo, hi, mask=mask)
    assert (st2.n_bins[c > 11] == 0).all() and np.isnan(st2.frac[c > 11]).all()
    sel = (f >= lo[5]) & (f < hi[5])
    assert st2.n_bins[5] == sel.sum()
    e = 10 * np.log10(np.sum(np.abs(Hm[sel]) ** 2) / np.sum(np.abs(Hp[sel]) ** 2))
    assert st2.magnitude_error_db[5] == pytest.approx(e, rel=1e-12)
    # trailing axes (several FRFs at once)
    both = band_statistics(f, np.column_stack([Hm, Hp]), np.column_stack([Hp, Hp]), lo, hi)
    assert both.frac.shape == (c.size, 2)
    assert_allclose(both.frac[:, 1], 1.0, rtol=1e-12)


# -- half-power damping ------------------------------------------------------------------
@pytest.mark.parametrize('zeta', [0.01, 0.05, 0.2])
def test_half_power_damping_of_sdof_mobility_is_exact(zeta):
    m, fn = 2.0, 3.0  # kg, Hz
    wn = 2 * np.pi * fn
    k, c = m * wn ** 2, 2 * zeta * m * wn
    f = np.linspace(0.1, 4 * fn, 20001)  # ~ 240 bins per half-power bandwidth at 0.01
    w = 2 * np.pi * f
    mobility = 1j * w / (k - m * w ** 2 + 1j * c * w)  # m/s per N
    fp, z, mag = peak_and_damping(f, mobility)[:3]
    assert fp == pytest.approx(fn, rel=1e-5)
    assert z == pytest.approx(zeta, rel=1e-3)
    assert mag == pytest.approx(1 / c, rel=1e-6)     # |mobility| at resonance: 1 / c
    # receptance: peak at fn sqrt(1 - 2 zeta^2), half-power estimate off by O(zeta^2)
    fp_r, z_r = peak_and_damping(f, mobility / (1j * w))[:2]
    assert fp_r == pytest.approx(fn * np.sqrt(1 - 2 * zeta ** 2), rel=1e-5)
    assert z_r == pytest.approx(zeta, rel=0.5 * zeta + 1e-3)


def _two_modes(f, modes=((2.0, 0.04), (9.0, 0.03))):
    w = 2 * np.pi * f
    return sum(1j * w / ((2 * np.pi * fn) ** 2 - w ** 2 + 2j * z * 2 * np.pi * fn * w)
               for fn, z in modes)


def test_peak_and_damping_band_and_errors():
    f = np.linspace(0.5, 20, 3901)
    H = _two_modes(f)
    p = peak_and_damping(f, H, band=(6, 12))
    assert p.f_hz == pytest.approx(9.0, rel=2e-3) and p.zeta == pytest.approx(0.03, rel=0.03)
    assert p.f1_hz < p.f_hz < p.f2_hz
    assert p.zeta == pytest.approx((p.f2_hz - p.f1_hz) / (2 * p.f_hz))
    assert p.magnitude == pytest.approx(np.abs(H[(f > 6) & (f < 12)]).max(), rel=1e-4)
    # only usable, finite bins may hold the peak: without the 2 Hz mode's bins (and with
    # NaN in them) the 9 Hz mode is found over the whole range
    usable = (f < 1.5) | (f > 2.5)
    bad = np.where(usable, H, np.nan)
    p = peak_and_damping(f, bad, usable=usable)
    assert p.f_hz == pytest.approx(9.0, rel=2e-3) and p.zeta == pytest.approx(0.03, rel=0.03)
    assert p.magnitude == pytest.approx(np.abs(H[(f > 6) & (f < 12)]).max(), rel=1e-3)
    with pytest.raises(SignalError, match=r'no maximum of \|H\| in 6..12 Hz .* at a usable bin'):
        peak_and_damping(f, H, band=(6, 12), usable=f < 6)
    with pytest.raises(SignalError, match='no maximum'):
        peak_and_damping(f, 1 / f)          # no peak: falls from the first bin
    with pytest.raises(SignalError, match='half-power'):
        peak_and_damping(f[250:315], H[250:315])  # 1.75 .. 2.07 Hz: f2 ~2.08 beyond the end


def test_peak_follows_the_mode_near_it_not_the_highest_or_a_ripple():
    # Two humps (a mode split by a notch, as a SISO estimate of one track's two wheels
    # shows it): the higher at 2.6 Hz, the model's mode nearer to 2.0 Hz at 1.8 Hz; a
    # ripple of +-5 % (period 0.1 Hz) puts maxima on the flanks, some nearer to 2.0 Hz
    # than the 1.8 Hz top, and moves the tops by up to two 1/64 Hz lines.
    f = np.arange(1, 321) / 64.0
    H = np.abs(_two_modes(f, ((1.8, 0.05),)) + 2 * _two_modes(f, ((2.6, 0.04),))) * (
        1 + 0.05 * np.sin(2 * np.pi * f / 0.1))
    tol = 2 / 64
    assert peak_and_damping(f, H).f_hz == pytest.approx(2.6, abs=tol)
    p = peak_and_damping(f, H, near=2.0)
    assert p.f_hz == pytest.approx(1.8, abs=tol)
    i = np.flatnonzero((H[1:-1] > H[:-2]) & (H[1:-1] > H[2:])) + 1
    assert (np.abs(f[i] - 2.0) < abs(p.f_hz - 2.0)).any()   # nearer maxima passed over
    # the peak followed must be at a usable bin: not replaced by a usable side bump
    with pytest.raises(SignalError, match='not at a usable bin'):
        peak_and_damping(f, H, near=2.0, usable=np.abs(f - 1.8) > 0.1)
    # without near: the highest peak at a usable bin
    assert peak_and_damping(f, H, usable=np.abs(f - 2.6) > 0.1).f_hz == pytest.approx(
        1.8, abs=tol)
