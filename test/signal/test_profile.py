# SPDX-License-Identifier: Apache-2.0
"""ISO 8608 profiles: class PSDs, generated realisations, derivatives and wheel inputs."""

import numpy as np
import pytest
import scipy.signal as ss
from numpy.testing import assert_allclose

from vibtx_ros.errors import SignalError
from vibtx_ros.signal.profile import (
    SampledProfile,
    SineProfile,
    iso8608_gd0,
    point_inputs,
    psd_iso8608,
    wheel_inputs,
    white_noise_profile,
)

# ISO 8608:2016 Table (geometric means of Gd(n0), 1e-6 m^3): classes A .. H
ISO_TABLE = {'A': 16, 'B': 64, 'C': 256, 'D': 1024, 'E': 4096, 'F': 16384, 'G': 65536,
             'H': 262144}


def test_class_values_and_slope():
    for cls, gd in ISO_TABLE.items():
        assert psd_iso8608(0.1, cls) == pytest.approx(gd * 1e-6, rel=1e-14)
        assert iso8608_gd0(cls, 'lower') == pytest.approx(gd * 0.5e-6, rel=1e-14)
        assert iso8608_gd0(cls, 'upper') == pytest.approx(gd * 2e-6, rel=1e-14)
    n = np.geomspace(0.01, 10, 50)
    slope = np.polyfit(np.log(n), np.log(psd_iso8608(n, 'C')), 1)[0]
    assert slope == pytest.approx(-2.0, rel=1e-12)
    assert_allclose(psd_iso8608(n, 'c', w=3.0) * (n / 0.1) ** 3, 256e-6, rtol=1e-12)
    with pytest.raises(SignalError, match='road class'):
        psd_iso8608(0.1, 'Z')
    with pytest.raises(SignalError, match='> 0'):
        psd_iso8608([0.0, 1.0], 'A')


def test_sine_profile_variance_is_the_band_integral():
    """Each cosine carries the exact PSD integral of its cell (w = 2 and w = 2.5)."""
    gd = 256e-6
    for spacing in ('linear', 'log'):
        p = SineProfile.iso8608('C', band_cpm=(0.05, 5.0), n_components=300, spacing=spacing)
        assert p.variance_m2 == pytest.approx(gd * 0.1 ** 2 * (1 / 0.05 - 1 / 5.0), rel=1e-12)
        q = SineProfile.iso8608('C', band_cpm=(0.05, 5.0), n_components=300, spacing=spacing,
                                w=2.5)
        exact = gd * 0.1 ** 2.5 * (0.05 ** -1.5 - 5.0 ** -1.5) / 1.5
        assert q.variance_m2 == pytest.approx(exact, rel=1e-12)
        assert ((p.n_cpm > 0.05) & (p.n_cpm < 5.0)).all()
    # sample variance over a long track agrees (random phases: few % scatter)
    p = SineProfile.iso8608('C', band_cpm=(0.2, 5.0), n_components=400, seed=3)
    x = np.arange(0, 500, 0.05)
    assert p.z(x).var() == pytest.approx(p.variance_m2, rel=0.05)


def test_sine_profile_psd_matches_class_by_welch_over_distance():
    """
    Welch over 300 m (20 m segments, 0.05 cycles/m bins): the PSD follows ISO 8608.

    Tolerances: a random-phase multisine scatters like a Welch estimate with
    ~27 segments (per-bin std ~ 10-16 %): bins within [0.6, 1.5] of G_d, their mean
    within 5 %.
    """
    p = SineProfile.iso8608('C', n_components=600, seed=0)
    dx = 0.05
    z = p.z(np.arange(0, 300, dx))
    n, G = ss.welch(z, 1 / dx, nperseg=int(20 / dx), detrend='linear')
    sel = (n > 0.3) & (n < 5.0)
    r = G[sel] / psd_iso8608(n[sel], 'C')
    assert sel.sum() > 80
    assert r.mean() == pytest.approx(1.0, abs=0.05)
    assert 0.6 < r.min() and r.max() < 1.5
    # class D is 4x class C, same phases
    pd_ = SineProfile.iso8608('D', n_components=600, seed=0)
    assert_allclose(pd_.amplitude_m, 2 * p.amplitude_m, rtol=1e-12)


def test_white_noise_profile_psd():
    """AR(1) profile: Welch PSD against the exact AR(1) PSD and against ISO 8608."""
    dx, nc = 0.05, 0.01
    p = white_noise_profile('D', length_m=2000, dx_m=dx, n_cut_cpm=nc, seed=1)
    n, G = ss.welch(p.z_m, 1 / dx, nperseg=400, detrend='linear')
    sel = (n >= 0.1) & (n <= 1 / (8 * dx))
    # exact one-sided PSD of z_k = phi z_{k-1} + e_k, var(e) = s2 (1 - phi^2)
    phi = np.exp(-2 * np.pi * nc * dx)
    s2 = np.pi * 1024e-6 * 0.01 / (2 * nc)
    ar1 = 2 * dx * s2 * (1 - phi ** 2) / np.abs(1 - phi * np.exp(-2j * np.pi * n * dx)) ** 2
    r = G[sel] / ar1[sel]
    assert r.mean() == pytest.approx(1.0, abs=0.04)  # ~190 averages: per-bin std ~7 %
    assert 0.7 < r.min() and r.max() < 1.4
    # ISO 8608 (w = 2) up to the n_c roll-on and the aliasing (< 5 % here)
    iso = G[sel] / psd_iso8608(n[sel], 'D')
    assert iso.mean() == pytest.approx(1.0, abs=0.06)
    assert p.x_m[-1] >= 2000 and p.x_m[1] - p.x_m[0] == pytest.approx(dx)


# -- derivatives ---------------------------------------------------------------------------
def test_analytic_derivatives_match_finite_differences_at_second_order():
    p = SineProfile.iso8608('C', seed=1)
    x = np.linspace(3.0, 50.0, 200)
    z, dz, d2z = p.evaluate(x)
    assert_allclose(p.z(x), z, rtol=1e-14)
    hs = np.array([1e-2, 5e-3, 2.5e-3, 1.25e-3])
    e1, e2 = [], []
    for h in hs:
        zp, zm = p.z(x + h), p.z(x - h)
        e1.append(np.abs((zp - zm) / (2 * h) - dz).max() / np.abs(dz).max())
        e2.append(np.abs((zp - 2 * z + zm) / h ** 2 - d2z).max() / np.abs(d2z).max())
    for e in (e1, e2):
        rate = np.polyfit(np.log(hs), np.log(e), 1)[0]
        assert rate == pytest.approx(2.0, abs=0.05)
        assert e[-1] < 1e-3
    # shape is kept
    assert p.evaluate(x.reshape(20, 10))[2].shape == (20, 10)


def test_uniform_grid_evaluation_equals_direct_sum():
    """Block (matrix product) evaluation on a uniform grid = the direct cosine sums."""
    p = SineProfile.iso8608('C', seed=5)
    x = 12.0 + 3.5 * np.arange(1500) / 400.0  # x0 + v t at 400 Hz
    perm = np.random.default_rng(0).permutation(x.size)
    fast = p.evaluate(x)
    direct = p.evaluate(x[perm])  # not uniform: direct evaluation
    for a, b in zip(fast, direct, strict=True):
        assert_allclose(a[perm], b, rtol=0, atol=1e-11 * np.abs(b).max())


def test_sampled_profile_spline_derivatives():
    p = white_noise_profile('B', length_m=50, dx_m=0.1, seed=2)
    z, dz, d2z = p.evaluate(p.x_m)
    assert_allclose(z, p.z_m, rtol=1e-12, atol=1e-15)  # interpolates the samples
    x = np.linspace(5, 45, 101)
    h = 1e-4
    assert_allclose((p.z(x + h) - p.z(x - h)) / (2 * h), p.evaluate(x)[1], rtol=1e-4,
                    atol=1e-9)
    with pytest.raises(SignalError, match='outside'):
        p.evaluate([60.0])
    with pytest.raises(SignalError, match='>= 4 samples'):
        SampledProfile(0.0, 0.1, np.zeros(3))


# -- wheel inputs --------------------------------------------------------------------------
def test_rear_wheel_is_front_delayed_by_wheelbase_over_speed():
    p = SineProfile.iso8608('D', band_cpm=(0.05, 5.0), n_components=300, seed=4)
    v, L = 4.0, 2.5  # m/s, m
    fs = 500.0
    t = np.arange(0, 5, 1 / fs)
    w = wheel_inputs(p, v, L, t, x0_m=7.0)
    front_delayed = wheel_inputs(p, v, L, t - L / v, x0_m=7.0)['front']
    for q in ('z', 'zdot', 'zddot'):
        assert_allclose(w['rear'][q], front_delayed[q], rtol=1e-10,
                        atol=1e-12 * np.abs(w['front'][q]).max())
    # L / v = 0.625 s = 625 samples at 1 kHz: the rear series is the front one shifted
    k = int(round(L / v * fs * 2))
    w2 = wheel_inputs(p, v, L, np.arange(0, 5, 1 / (2 * fs)), x0_m=7.0)
    assert_allclose(w2['rear']['z'][k:], w2['front']['z'][:-k], rtol=1e-10, atol=1e-14)
    # time derivatives: zdot = d z / dt, zddot = d zdot / dt, to within the central
    # difference truncation bound dt^2 / 6 max|f'''| <= dt^2 / 6 sum A (2 pi n v)^(k + 2)
    dt = 1 / fs
    om = 2 * np.pi * p.n_cpm * v
    for k, (a, b) in enumerate((('z', 'zdot'), ('zdot', 'zddot')), start=1):
        fd = (w['front'][a][2:] - w['front'][a][:-2]) / (2 * dt)
        bound = dt ** 2 / 6 * np.sum(p.amplitude_m * om ** (k + 2))
        err = np.abs(fd - w['front'][b][1:-1]).max()
        assert err <= bound and err > 0.01 * bound  # the bound is tight, not vacuous
    # a trailer wheel 6 m behind the front axle
    tr = point_inputs(p, v, t, {'trailer': 6.0}, x0_m=7.0)['trailer']
    assert_allclose(tr['z'], p.z(7.0 + v * t - 6.0), rtol=1e-12)
    assert_allclose(tr['zddot'], v ** 2 * p.d2z(7.0 + v * t - 6.0), rtol=1e-12)
