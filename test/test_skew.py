# SPDX-License-Identifier: Apache-2.0
"""
A fixed stamp skew between sensors (issue 22 "A stall from a fixed skew"), offline.

Bags are written with rosbags (:func:`analysis_support.write_bag`): one input's header
stamps are moved by a known offset while the recorder's receive times are not; that
offset is the truth.
"""

import math

import numpy as np
import pytest

from analysis_support import sdof_model, sdof_tf, simulate, two_input_tf, write_bag
from vibtx_ros import bagio
from vibtx_ros.analysis import AnalysisParams, analyze_bag
from vibtx_ros.bagio import StampedSeries
from vibtx_ros.cli import main
from vibtx_ros.signal.skew import stamp_offsets

IMU = 'sensor_msgs/msg/Imu'
Z = 'linear_acceleration.z'
SKEW = 0.27


def _series(stamps, receive):
    return StampedSeries('x', IMU, (Z,), stamps, np.zeros(stamps.size), receive_times=receive)


def test_the_offset_is_the_median_lag_against_the_majority_clock():
    t = np.arange(1000) / 100.0
    rng = np.random.default_rng(1)
    jitter = 0.002 * rng.random(t.size)  # transport latency, same on every clock
    recv = t + 0.010 + jitter
    s = {'a': _series(t, recv), 'b': _series(t + 0.001, recv), 'c': _series(t - SKEW, recv)}
    off = stamp_offsets(s, ['a', 'b', 'c'])
    assert off['c'] == pytest.approx(SKEW, abs=2e-3)
    assert abs(off['a']) < 2e-3 and abs(off['b']) < 2e-3


@pytest.fixture(scope='module')
def two_inputs():
    return simulate(two_input_tf(), 30.0, 100.0, seed=2)


def _bag(path, t, X, y, *, rear_stamps=None, rear_log=None):
    rs = t if rear_stamps is None else rear_stamps
    write_bag(path, {'front_wheel/accel': (IMU, t, {Z: X[:, 0]}),
                     'rear_wheel/accel': (IMU, rs, {Z: X[:, 1]}, t if rear_log is None
                                          else rear_log),
                     'seat/accel': (IMU, t, {Z: y})}, storage='mcap')
    return path


def test_predict_corrects_a_fixed_skew_and_names_it(tmp_path, capsys, two_inputs):
    """Was: 0 predictions, 'the inputs never overlap for 4999 samples', exit 2."""
    t, X, _, y = two_inputs
    bag = _bag(tmp_path / 'b', t, X, y, rear_stamps=t - SKEW)
    assert main(['predict', str(bag), '--config', 'tractor', '--out', str(tmp_path / 'p')]) == 0
    err = capsys.readouterr().err
    assert f'rear_wheel/accel: its stamps run {SKEW:.3f} s behind' in err
    assert f'corrected by +{SKEW:.3f} s' in err and '--max-latency-s' in err
    pred = bagio.read_fields(tmp_path / 'p', {'/seat/accel_predicted': [Z]})
    n = len(pred['/seat/accel_predicted'])
    assert n >= 0.95 * (t[-1] - t[0]) * 500  # the whole overlap at fs = 500 Hz, settled


def test_never_overlap_only_when_they_do_not(tmp_path, capsys, two_inputs):
    t, X, _, y = two_inputs
    later = t + 100.0  # stamps and receive times alike: no skew, no overlap
    bag = _bag(tmp_path / 'b', t, X, y, rear_stamps=later, rear_log=later)
    assert main(['predict', str(bag), '--config', 'tractor', '--out', str(tmp_path / 'p')]) == 2
    err = capsys.readouterr().err
    assert 'the input stamps never overlap' in err and 'rear_wheel/accel 1700000100.000..' in err


def test_a_block_that_cannot_fill_is_refused_with_its_own_reason(tmp_path, capsys):
    # 3 s: the refusal is decided from the inputs' rate before any prediction (12 s before)
    t, X, _, y = simulate(two_input_tf(), 3.0, 250.0, seed=2, over=2)
    bag = _bag(tmp_path / 'b', t, X, y)
    assert main(['predict', str(bag), '--config', 'tractor', '--out', str(tmp_path / 'p'),
                 '--block', '8000']) == 2
    err = capsys.readouterr().err
    cap = math.ceil(2 * 0.25 * 5000.0) + 8            # the defaults of the predictor table
    fit = int((cap - 8) / 250.0 * 500.0)
    assert '--block 8000 (16 s at 500 Hz) cannot fill' in err
    assert f'use --block {fit} or less' in err and 'never overlap' not in err
    assert not (tmp_path / 'p').exists()


def test_the_analysis_corrects_the_same_skew(tmp_path):
    t, X, _, y = simulate([sdof_tf()], 30.0, 100.0, seed=4)
    write_bag(tmp_path / 'b', {'rear_wheel/accel': (IMU, t - SKEW, {Z: X[:, 0]}, t),
                               'seat/accel': (IMU, t, {Z: y})}, storage='mcap')
    res = analyze_bag(tmp_path / 'b', sdof_model(), params=AnalysisParams(segment_s=2.0))
    assert any(f'corrected by +{SKEW:.3f} s' in w for w in res.warnings), res.warnings
    assert res.time.correlation > 0.99  # aligned again: the offline prediction fits


def test_the_streaming_engine_names_a_fixed_skew_while_it_waits():
    """Was: ERROR 'waiting for every input' for the whole drive, the skew never named."""
    from vibtx_ros.dynamics.config import load_model
    from vibtx_ros.engine.predictor import SeatPredictor

    pred = SeatPredictor(load_model('tractor'))
    rng = np.random.default_rng(0)
    n = 0
    for i in range(1500):  # 6 s at 250 Hz, the rear wheel's stamps SKEW behind
        for k, ch in enumerate(pred.channels):
            st = i / 250 - (SKEW if ch.name == 'rear_wheel' else 0.0)
            n += len(pred.feed(k, st, float(rng.standard_normal()))[1])
    why = pred.waiting_for()
    assert n == 0  # the stall itself is the streaming aligner's rule (max_latency_s)
    assert f'rear_wheel {SKEW:.3f} s' in why and 'max_latency_s=0.25' in why
