# SPDX-License-Identifier: Apache-2.0
"""
The bulk replay (the main job's) against the node's row-by-row replay (``vibtx predict``'s).

Two methods: the zero-latency convolver row by row (a direct head plus delayed FFT
partitions) and one FFT convolution per stream segment. On a record with a long gap and a
stamp jump (two resets) and an end inside a block, they must give the same rows, the same
counters and settling, and every output's values and exposure to rounding.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from vibtx_ros.engine.bulk_replay import replay_outputs_bulk
from vibtx_ros.engine.predictor import PredictorParams, load_predictor_model, replay_outputs
from vibtx_ros.jobs.bag_prediction import _read_inputs
from vibtx_ros.resources import bag_path

PARAMS = PredictorParams(fs=250.0, dc_window_s=1.0)


def _cut(s, keep: np.ndarray, shift: np.ndarray):
    return replace(s, stamps=s.stamps[keep] + shift[keep], values=s.values[keep],
                   receive_times=s.receive_times[keep] + shift[keep])


@pytest.fixture(scope='module')
def broken_record():
    """Give the worn sample bag's inputs at 250 Hz, 0-40 s, 3 s cut at 12 s, a jump at 24 s."""
    model = load_predictor_model('rear_mounted')
    streams, requests, _ = _read_inputs(Path(bag_path('rear_mounted_worn')), model,
                                        'rear_mounted', PARAMS)
    out = {}
    for topic in requests:
        s = streams[topic]
        t = s.stamps - s.stamps[0]
        every_other = np.arange(len(t)) % 2 == 0  # 500 Hz recorded: the grid's rate is enough
        keep = every_other & (t < 40.0) & ~((t > 12.0) & (t < 15.0))
        shift = np.where(t > 24.0, 50.0, 0.0)  # the stamps jump 50 s ahead
        out[topic] = _cut(s, keep, shift)
    return model, out


def test_bulk_replay_is_the_node_replay_to_rounding(broken_record):
    model, streams = broken_record
    row = replay_outputs(model, streams, PARAMS)
    bulk = replay_outputs_bulk(model, streams, PARAMS)
    assert row.predictor.resets >= 2, row.predictor.stream_stats()  # both breaks were tested
    assert len(row.predictor.outputs) == 3  # seat z, seat x, floor: every output's path
    assert len(row.t) % PARAMS.block != 0   # the record ends inside a block
    np.testing.assert_array_equal(bulk.t, row.t)
    assert bulk.predictor.stream_stats() == row.predictor.stream_stats()
    scale = np.max(np.abs(row.Y), axis=0)
    assert np.all(scale > 0)
    assert np.max(np.abs(bulk.Y - row.Y), axis=0).max() <= 1e-12 * scale.min()
    # the exposure meters saw the same blocks (a different blocking would differ at 1e-3)
    for name, e in row.predictor.output_exposures().items():
        b = bulk.predictor.output_exposures()[name]
        assert b.duration_s == e.duration_s and b.excluded_s == e.excluded_s
        for field in ('a_w', 'vdv', 'mtvv', 'a_w_running'):
            assert getattr(b, field) == pytest.approx(getattr(e, field), rel=1e-12), field
