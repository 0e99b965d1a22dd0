# SPDX-License-Identifier: Apache-2.0
"""
Inputs at 100 Hz, a common IMU rate on tractors: they analyse and predict.

Below 200 Hz the ISO 2631-1 weighting's band ends at fs / 2 (issue 13); both commands say so.
Truth: the same drive of the unreduced model sampled at 250 Hz (the same track: same seed).
"""

import numpy as np
import pytest

from vibtx_ros import bagio
from vibtx_ros.analysis import analyze_bag
from vibtx_ros.cli import main
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.sim.simulator import simulate_scenario


@pytest.fixture(scope='module')
def drives(tmp_path_factory):
    root = tmp_path_factory.mktemp('rates')
    full = load_model('tractor', reduce=False)
    out = {}
    for rate in (100.0, 250.0):
        sim = simulate_scenario(full, duration=120.0, fs=rate, seed=8, noise_rms=0.02)
        out[rate] = bagio.write_topics(root / f'r{rate:g}', sim.topics)
    return out


def test_a_100_hz_bag_analyses_with_the_band_limit_stated(drives):
    model = load_model('tractor')
    low, ref = analyze_bag(drives[100.0], model), analyze_bag(drives[250.0], model)
    assert low.status == 'ok' and low.grid.fs == 100.0
    [w] = [w for w in low.warnings if 'ISO 2631-1' in w]
    assert 'fs / 2 = 50 Hz' in w and '% to a_w' in w
    bl = low.spectral.weighting_band_limit
    assert bl.f_limit_hz == 50.0 and 0 <= bl.estimate < bl.white
    assert ref.spectral.weighting_band_limit is None
    assert not any('ISO 2631-1' in w for w in ref.warnings)
    # the same drive at 250 Hz: a_w within the estimate of what lies above 50 Hz plus the
    # weighting's design error (< 2.5 % in magnitude below 40 Hz, far less on a_w)
    for who in ('measured', 'predicted'):
        a, b = low.exposure.of(who).a_w, ref.exposure.of(who).a_w
        assert b / a - 1 == pytest.approx(bl.estimate, abs=0.01), who
    assert low.time.rel_rms_error < 0.05
    for ch in low.channels:
        assert abs(ch.peak.measured.f_hz - ch.peak.model.f_hz) <= low.spectral.df


def test_vibtx_predict_at_100_hz_warns_and_predicts(drives, tmp_path, capsys):
    out = tmp_path / 'pred'
    assert main(['predict', str(drives[100.0]), '--config', 'tractor', '--out', str(out),
                 '--fs', '100']) == 0
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'fs / 2 = 50 Hz' in err and err.startswith('warning: ')
    data = bagio.read_fields(out, {'seat/accel': ['linear_acceleration.z'],
                                   'seat/accel_predicted': ['linear_acceleration.z']})
    m, p = data['seat/accel'], data['seat/accel_predicted']
    i = np.searchsorted(m.stamps, p.stamps)
    assert np.allclose(m.stamps[i], p.stamps, atol=1e-9)
    settled = p.stamps > 30.0    # model and DC blocker settled
    err_rms = np.std(p.values[settled, 0] - m.values[i[settled], 0])
    assert err_rms < 0.05 * np.std(m.values[i[settled], 0])
    assert main(['predict', str(drives[100.0]), '--config', 'tractor', '--out',
                 str(tmp_path / 'p2'), '--fs', '99']) == 2
    assert '--fs=99.0: is outside 100..10000 Hz' in capsys.readouterr().err
