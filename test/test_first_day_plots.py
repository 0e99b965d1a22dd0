# SPDX-License-Identifier: Apache-2.0
"""
Peaks and curves that say what they are (issue 24): the data behind ``frf_*.png``.

Truths independent of the analysis: the model FRF evaluated here on a dense grid (its
peak), the curves' own values at each marker (log-linear interpolation between lines),
and the band of interest from the analysis settings.
"""

import math

import numpy as np
import pytest
from first_day_support import worn_analysis
from scipy.stats import norm

from vibtx_ros.report.plots import frf_plot_data


@pytest.fixture(scope='module')
def worn():
    return worn_analysis()


def _live(res):
    return [ch for ch in res.channels if ch.estimator != 'none']


def test_the_model_peak_is_the_model_frfs_peak(worn):
    """`vibtx frf rear_mounted --input rear_wheel --output seat`: max 7.856 at 1.796 Hz."""
    model, res = worn
    names = [c.name for c in model.channels]
    f = np.linspace(0.5, 20.0, 40001)
    H = np.abs(model.frf_to_output(f))
    for ch in _live(res):
        j = names.index(ch.name)
        k = int(np.argmax(H[:, j]))
        pk = ch.peak.model
        assert pk.basis == 'frf'
        assert abs(pk.f_hz - f[k]) < res.spectral.df / 2, (ch.name, pk, f[k])
        assert pk.magnitude == pytest.approx(H[k, j], rel=0.01), (ch.name, pk)
    rear = next(ch for ch in res.channels if ch.name == 'rear_wheel')
    assert rear.peak.model.f_hz == pytest.approx(1.796, abs=0.02)
    assert rear.peak.model.magnitude == pytest.approx(7.856, rel=0.01)
    # the SISO-estimate counterpart is kept, under its own name
    assert rear.peak.model_siso.basis == 'siso'
    assert rear.peak.model_siso.f_hz != pytest.approx(rear.peak.model.f_hz,
                                                            abs=0.05)


def _at(f, y, x):
    """|H| of a drawn curve at ``x``: linear between lines on log-log axes."""
    ok = np.isfinite(y) & (y > 0)
    return float(np.exp(np.interp(math.log(x), np.log(f[ok]), np.log(y[ok]))))


def test_every_marker_sits_on_its_curve(worn):
    _, res = worn
    z = float(norm.ppf(0.5 + res.params.confidence / 2))
    n = 0
    for ch in _live(res):
        data = frf_plot_data(res, ch, z)
        curves = {c['key']: c['y'] for c in data['curves']}
        for m in data['markers']:
            y = curves[m['curve']]
            assert np.isfinite(y).any(), m
            on = _at(res.f, y, m['f_hz'])
            assert m['y'] == pytest.approx(on, rel=1e-9), (ch.name, m, on)
            # and it is the peak: the reported height (parabola vertex) is within 10 %
            assert abs(math.log(m['magnitude'] / on)) < 0.1, (ch.name, m, on)
            n += 1
    assert n >= 6


def test_the_judged_curve_is_bold_and_untrusted_is_thin(worn):
    _, res = worn
    z = float(norm.ppf(0.5 + res.params.confidence / 2))
    for ch in _live(res):
        data = frf_plot_data(res, ch, z)
        curves = {c['key']: c for c in data['curves']}
        judged = [c for c in data['curves'] if c['judged']]
        assert [c['key'] for c in judged] == ['measured'], ch.name
        bold = judged[0]['style']['lw']
        assert all(c['style']['lw'] < bold for c in data['curves'] if not c['judged'])
        siso = ch.peak.comparison.basis == 'predicted_siso'
        good = np.isfinite(judged[0]['y'])
        expect = np.abs(ch.H1 if siso else ch.H)
        np.testing.assert_allclose(judged[0]['y'][good], expect[good], rtol=1e-12)
        assert 'SISO H1' in judged[0]['label'] if siso else True
        if siso:
            u = curves['untrusted']
            assert u['style'].get('ls') == '--' and 'untrusted' in u['label'], u['label']
            assert 'model_siso' in curves


def test_the_band_of_interest_bounds_the_axes(worn):
    _, res = worn
    p = res.params
    z = float(norm.ppf(0.5 + p.confidence / 2))
    lo_b, hi_b = p.band_lo_hz, p.band_hi_hz
    for ch in _live(res):
        data = frf_plot_data(res, ch, z)
        lo, hi = data['xlim']
        assert lo == pytest.approx(lo_b) and hi == pytest.approx(hi_b), data['xlim']
        inb = (res.f >= lo) & (res.f <= hi)
        judged = next(c for c in data['curves'] if c['judged'])['y'][inb]
        vals = np.concatenate([np.abs(ch.H_model[inb]), judged])
        top = np.nanmax(vals)
        assert data['ylim'][1] <= 3.01 * top and data['ylim'][1] >= top, (ch.name, data)
