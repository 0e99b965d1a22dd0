# SPDX-License-Identifier: Apache-2.0
"""
The analysis steps on their own: composition after a failure, peaks near a given mode.

Truths: the steps a record passes before it is too short for the spectra; the analytic
resonance frequency and damping of a two-mode mobility.
"""

import math

import numpy as np
import pytest
from analysis_support import imu, sdof_model, sdof_tf, simulate

from vibtx_ros.analysis import AnalysisParams, default_predictor
from vibtx_ros.analysis.compare import channel_peaks, mode_band, peak_summary
from vibtx_ros.analysis.inputs import from_memory
from vibtx_ros.analysis.pipeline import analysis_of
from vibtx_ros.errors import BagError

FS = 200.0


def test_a_failing_step_keeps_what_the_steps_before_it_found():
    """6 s of data: gridded and predicted, but too short for two 2 s Welch segments."""
    t, X, _, y = simulate([sdof_tf(0.3)], 6.0, FS, seed=11)
    streams = {'rear_wheel/accel': imu(t, X[:, 0]), 'seat/accel': imu(t, y)}
    model = sdof_model(0.3)
    params = AnalysisParams(settle_s=4.5)
    res, err = analysis_of('short', from_memory(streams, model, params, 'short'), model,
                           params, default_predictor)
    assert isinstance(err, BagError) and 'fewer than 2 Welch segments' in str(err)
    assert res.grid.n_rows == t.size and res.grid.compared_s == pytest.approx(1.5,
                                                                                   abs=0.01)
    assert res.prediction.source == 'offline'
    assert res.topics['seat/accel'].used == t.size       # gridded accounting
    assert res.f.size == 0 and res.channels == [] and res.time is None


def _two_modes(f):
    """Mobility of two SDOF modes, 2 Hz (zeta 0.04) and 9 Hz (zeta 0.03), the first higher."""
    w = 2 * np.pi * f
    return sum(1j * w / (wn ** 2 - w ** 2 + 2j * z * wn * w)
               for wn, z in ((2 * np.pi * 2, 0.04), (2 * np.pi * 9, 0.03)))


def test_peaks_are_sought_in_the_band_the_caller_gives():
    """The seam for a model-guided search: the caller names the mode; the estimates follow."""
    f = np.linspace(0.5, 20, 3901)
    H = _two_modes(f)
    usable = np.ones(f.size, bool)
    assert mode_band(9.0, (0.5, 20.0)) == pytest.approx((9 / math.sqrt(2), 9 * math.sqrt(2)))
    assert mode_band(math.nan, (0.5, 20.0)) == (0.5, 20.0)
    model = peak_summary(f, H, (0.5, 20.0))
    assert model.f_hz == pytest.approx(2.0, rel=2e-3)          # the higher mode
    near = mode_band(9.0, (0.5, 20.0))
    noisy = H * (1 + 0.02 * np.random.default_rng(0).standard_normal(f.size))
    p = channel_peaks(f, H, noisy, usable, usable, model, near, matched=True)
    assert p.measured.f_hz == pytest.approx(9.0, rel=2e-3)
    assert p.measured.zeta == pytest.approx(0.03, rel=0.05)
    assert p.predicted.f_hz == pytest.approx(9.0, rel=5e-3)
    assert p.vs_model.f_error_hz == pytest.approx(7.0, rel=5e-3)
    # the SISO fallback is compared with the model as H1 sees it: vs_model as well
    siso = channel_peaks(f, H, noisy, usable, usable, model, near, matched=False)
    assert siso.vs_model == p.vs_model and siso.comparison.basis == 'predicted_siso'
    # only usable bins hold a peak: the one followed is not, and the reason is said
    none = channel_peaks(f, H, H, f > 15, f > 15, model, near, matched=False)
    assert math.isnan(none.measured.f_hz)
    assert none.measured.note.startswith(f'the peak nearest to {model.f_hz:g} Hz, at 9.0')
    assert none.measured.note.endswith('Hz, is not at a usable bin')
    assert math.isnan(none.vs_model.f_error_hz)


def test_the_grid_is_the_one_aligned_series_with_topics_and_cleaning_counters():
    """make_grid returns the alignment's own series: rows as np.interp, topics, counters."""
    from vibtx_ros.analysis.grid import Grid, make_grid
    from vibtx_ros.bagio.series import StampedSeries
    from vibtx_ros.signal.gridding import Aligned

    def series(topic, t, z):
        return StampedSeries(topic, 'sensor_msgs/msg/Imu', ('linear_acceleration.z',), t, z)

    t = np.arange(0.0, 4.0, 1 / 400.0) + 0.0011            # 400 Hz, off the 200 Hz lattice
    a, b = np.sin(2 * np.pi * 3 * t), np.cos(2 * np.pi * 5 * t)
    t_dup = np.insert(t, 50, t[50])                         # one duplicated stamp: cleaned
    b_dup = np.insert(b, 50, b[50])
    streams = {'rear_wheel/accel': series('rear_wheel/accel', t, a),
               'seat/accel': series('seat/accel', t_dup, b_dup)}
    model, params = sdof_model(0.3), AnalysisParams()
    inputs = from_memory(streams, model, params, 'grid')
    order = list(inputs.streams.values())
    grid = make_grid('grid', order, FS, params)
    assert Grid is Aligned and isinstance(grid, Aligned)
    assert grid.columns == {st.topic: [k] for k, st in enumerate(order)}
    assert grid.valid is grid.valid_mask and grid.column_valid is grid.channel_valid
    assert grid.valid.all() and grid.n == grid.t.size and grid.fs == FS
    truth = {'rear_wheel/accel': a, 'seat/accel': b}       # independent interpolation
    for topic, (k,) in grid.columns.items():
        np.testing.assert_allclose(grid.X[:, k], np.interp(grid.t, t, truth[topic]),
                                   rtol=0, atol=1e-12)
    assert [c.duplicates for c in grid.stats.channels] == [st.stats.duplicates
                                                           for st in order]
    assert grid.stats.channels[grid.columns['seat/accel'][0]].duplicates == 1


def test_the_excerpt_is_the_valid_stretch_with_the_most_vibration():
    """A burst in the measured seat: the excerpt holds it; a gap in it moves the excerpt."""
    from vibtx_ros.analysis.exposure import Excerpt, excerpt

    fs, n = 100.0, 3000
    t = 5.0 + np.arange(n) / fs
    rng = np.random.default_rng(3)
    ym = 0.01 * rng.standard_normal(n)
    ym[1800:1900] += np.sin(np.arange(100))          # the burst: 18-19 s after the start
    yp = 0.5 * ym
    ok = np.ones(n, bool)
    ex = excerpt(t, ym, yp, ok, fs, 4.0)
    assert isinstance(ex, Excerpt) and ex.t0_abs == t[0] and len(ex.t) == 400
    i0 = int(round(ex.t[0] * fs))
    assert i0 <= 1800 and i0 + 400 >= 1900            # the whole burst inside
    np.testing.assert_array_equal(ex.measured, ym[i0:i0 + 400])
    np.testing.assert_array_equal(ex.predicted, yp[i0:i0 + 400])
    ok[1850] = False                                   # a gap in the burst: not fully valid
    ex = excerpt(t, ym, yp, ok, fs, 4.0)
    i0 = int(round(ex.t[0] * fs))
    assert not (i0 <= 1850 < i0 + 400) and ok[i0:i0 + 400].all()
    none = excerpt(t, ym, yp, np.zeros(n, bool), fs, 4.0)   # nothing valid: no excerpt
    assert len(none.t) == 0 and np.isnan(none.t0_abs)
