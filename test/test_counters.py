# SPDX-License-Identifier: Apache-2.0
"""
One set of counters: the analysis and the predictor count the same bad input alike.

The offline analysis (:func:`vibtx_ros.analysis.aligned_streams`, one cleaning in
:func:`vibtx_ros.signal.cleaning.clean_samples`) and the streaming predictor
(:class:`vibtx_ros.engine.predictor.SeatPredictor`, its aligner) see one recording with known
defects; each defect is counted once, under the same name, by both, and the counts equal
the defects put in.
"""

import numpy as np
import pytest
from analysis_support import sdof_model

from vibtx_ros.analysis import aligned_streams
from vibtx_ros.bagio import StampedSeries
from vibtx_ros.engine.predictor import PredictorParams, SeatPredictor

FS = 200.0   # Hz
FIELD = 'linear_acceleration.z'


def _recording(kind: str):
    """Rear wheel stamps (half a grid period off the lattice) with known defects."""
    t = 10.0 + (np.arange(4000) + 0.5) / FS
    x = np.sin(2 * np.pi * 1.3 * t)
    if kind == 'holes':
        x[[700, 1500, 2300]] = np.nan                   # 3 nonfinite, each a 2-interval gap
        t, x = np.delete(t, np.arange(1000, 1005)), np.delete(x, np.arange(1000, 1005))
        dup = [400, 2900]                               # 2 stamps sent twice
        t, x = np.insert(t, [d + 1 for d in dup], t[dup]), np.insert(x, [d + 1 for d in dup],
                                                                     -9.0)
        t[3300:] += 0.3                                 # 1 long gap (0.305 s)
        expect = {'nonfinite': 3, 'duplicates': 2, 'gaps': 4, 'long_gaps': 1, 'reordered': 0}
    else:
        swaps = np.arange(200, 3800, 400)               # 9 neighbours arrive swapped
        order = np.arange(t.size)
        order[swaps], order[swaps + 1] = swaps + 1, swaps
        t, x = t[order], x[order]
        expect = {'reordered': swaps.size, 'nonfinite': 0, 'duplicates': 0}
    return t, x, expect


@pytest.mark.parametrize('kind', ['holes', 'reordered'])
def test_analysis_and_predictor_count_bad_input_under_the_same_names(kind):
    model = sdof_model(0.3)
    t, x, expect = _recording(kind)
    seat_t = 10.0 + np.arange(4200) / FS
    streams = {'rear_wheel/accel': StampedSeries('rear_wheel/accel', 'sensor_msgs/msg/Imu',
                                                 (FIELD,), t, x),
               'seat/accel': StampedSeries('seat/accel', 'sensor_msgs/msg/Imu', (FIELD,),
                                           seat_t, np.zeros(seat_t.size))}
    offline = aligned_streams(streams, model).topics['rear_wheel/accel']

    pred = SeatPredictor(model, PredictorParams(fs=FS))
    for ti, xi in zip(t, x, strict=True):
        pred.feed(0, ti, xi)
    health = pred.health(float(np.nanmax(t)))['rear_wheel']
    stream = pred.aligner.stats.channels[0]

    assert offline.dropped['nonfinite'] == health['nonfinite'] == expect['nonfinite']
    assert offline.dropped['duplicates'] == stream.duplicates == expect['duplicates']
    # The streaming engine emits a row as soon as every input covers it (zero latency, issue
    # 27): a sample that arrives after a newer one whose row is out is 'late' there (counted
    # and dropped), where the offline path sorts it in as 'reordered'. Each is counted once.
    assert offline.reordered == health['reordered'] + health['late'] == expect['reordered']
    if kind == 'holes':   # (a swapped pair is a bridged gap to the stream until sorted in)
        assert offline.gaps == health['gaps'] == expect['gaps']
        assert offline.long_gaps == health['long_gaps'] == expect['long_gaps']
    assert offline.read == health['received'] == t.size
