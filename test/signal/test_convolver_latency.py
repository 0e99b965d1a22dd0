# SPDX-License-Identifier: Apache-2.0
"""
The zero-latency convolver and the predictor's per-row path: exact, and no block wait.

:class:`ZeroLatencyConvolver` (a direct-form head of ``block`` taps, the rest in FFT
partitions delayed by a block) against ``numpy.convolve``; the predictor, which now
predicts every row as it completes, against the block path it replaced, kept here as
the reference (the DC blocker and a :class:`StreamingConvolver` fed whole blocks of 32
rows): the same prediction to 1e-12 relative, each one returned by the sample that
completes its row, and the bulk offline path (:func:`predict_series`) equal to the
convolution too.
"""

import numpy as np
import pytest

from vibtx_ros.dynamics.config import load_model
from vibtx_ros.engine.predictor import PredictorParams, SeatPredictor, predict_series
from vibtx_ros.errors import SignalError
from vibtx_ros.signal import convolver as convolver_mod
from vibtx_ros.signal import streaming_convolver as streaming_mod
from vibtx_ros.signal import zero_latency as zero_latency_mod
from vibtx_ros.signal.convolver import StreamingConvolver, ZeroLatencyBank, ZeroLatencyConvolver
from vibtx_ros.signal.highpass import DCBlocker

FS = 250.0


def _reference(h: np.ndarray, x: np.ndarray) -> np.ndarray:
    return sum(np.convolve(x[:, c], h[:, c])[:len(x)] for c in range(h.shape[1]))


@pytest.mark.parametrize(('n_taps', 'n_ch', 'block'), [
    (1, 1, 1), (5, 2, 4), (31, 1, 32), (32, 2, 32), (33, 3, 32), (1000, 2, 1),
    (3000, 3, 16), (8210, 5, 32)])  # the last: rear_mounted's size, a multi-stage tail
def test_zero_latency_convolver_equals_numpy_convolve(n_taps, n_ch, block):
    rng = np.random.default_rng(n_taps)
    h = rng.standard_normal((n_taps, n_ch)) * np.exp(-np.arange(n_taps) / n_taps)[:, None]
    x = rng.standard_normal((4 * block + 700, n_ch))
    conv = ZeroLatencyConvolver(h, block)
    assert conv.latency == 0
    y = np.array([conv.push(row) for row in x])      # one output per row, at once
    ref = _reference(h, x)
    assert np.max(np.abs(y - ref)) <= 1e-12 * np.max(np.abs(ref))
    conv.reset()
    np.testing.assert_array_equal(conv.process(x), y)  # the same bits after a reset


@pytest.mark.parametrize('vecdot', [True, False])
@pytest.mark.parametrize('block', [1, 7, 32])
def test_bank_gives_each_convolvers_own_bits_and_the_convolution(block, vecdot, monkeypatch):
    # FIRs of different lengths (one without a tail), one input history: every output is
    # what a convolver of its own gives (bit for bit) and the convolution, across a reset;
    # the bank's heads in one numpy.vecdot (numpy >= 2) and one dot each (the fallback)
    if not vecdot:  # both modules read it: the tails' FDL layout and the bank's heads
        monkeypatch.setattr(streaming_mod, '_VECDOT', None)
        monkeypatch.setattr(zero_latency_mod, '_VECDOT', None)
    elif streaming_mod._VECDOT is None:
        pytest.skip('numpy.vecdot needs numpy >= 2.0')
    rng = np.random.default_rng(block)
    hs = [rng.standard_normal((n, 3)) for n in (block, 3 * block + 5, 400)]
    x = rng.standard_normal((5 * block + 60, 3))
    bank = ZeroLatencyBank([ZeroLatencyConvolver(h, block) for h in hs])
    alone = [ZeroLatencyConvolver(h, block) for h in hs]
    for rnd in range(2):
        y = np.array([bank.push(row) for row in x])
        for k, (h, conv) in enumerate(zip(hs, alone, strict=True)):
            np.testing.assert_array_equal(y[:, k], [conv.push(row) for row in x])
            ref = _reference(h, x)
            assert np.max(np.abs(y[:, k] - ref)) <= 1e-12 * np.max(np.abs(ref)), (rnd, k)
            conv.reset()
        bank.reset()
    with pytest.raises(SignalError, match='block'):
        ZeroLatencyBank([ZeroLatencyConvolver(hs[2], 8), ZeroLatencyConvolver(hs[2], 16)])


def test_convolver_module_re_exports_both_kinds():
    # signal/convolver.py, the first home of all three: the same classes, not copies
    assert convolver_mod.StreamingConvolver is streaming_mod.StreamingConvolver
    assert convolver_mod.ZeroLatencyConvolver is zero_latency_mod.ZeroLatencyConvolver
    assert convolver_mod.ZeroLatencyBank is zero_latency_mod.ZeroLatencyBank
    assert sorted(convolver_mod.__all__) == sorted(streaming_mod.__all__
                                                   + zero_latency_mod.__all__)


@pytest.fixture(scope='module')
def tractor():
    return load_model('tractor')


def _inputs(n_rows: int, n_ch: int, seed: int = 5) -> np.ndarray:
    rng = np.random.default_rng(seed)
    kernel = np.hanning(15) / np.hanning(15).sum()
    noise = rng.standard_normal((n_rows + 14, n_ch))
    smooth = np.column_stack([np.convolve(noise[:, c], kernel, 'valid') for c in range(n_ch)])
    return smooth + 9.81 * (np.arange(n_ch) == 0)  # gravity on the first: the DC blocker


def test_predictor_predicts_each_row_when_it_completes_as_the_block_path_did(tractor):
    params = PredictorParams(fs=FS, block=32)
    pred = SeatPredictor(tractor, params)
    n_ch = len(pred.channels)
    n_rows = 20 * 32 + 13
    X = _inputs(n_rows, n_ch)
    t = 100.0 + np.arange(n_rows) / FS
    rows, stamps, ys = [], [], []
    pop = pred.aligner.pop_rows

    def spy(now):  # the rows the aligner hands the predictor (Python floats: pop_rows)
        out = pop(now)
        rows.append(np.array(out[1]).reshape(-1, n_ch))
        return out

    pred.aligner.pop_rows = spy
    late = []
    for i in range(n_rows):
        for k in range(n_ch):
            ts, y = pred.feed(k, float(t[i]), float(X[i, k]))
            if len(ts):
                stamps.append(ts)
                ys.append(y)
                late.append(float(t[i]) - float(ts[-1]))
    stamps, ys = np.concatenate(stamps), np.concatenate(ys)
    aligned = np.concatenate(rows)
    assert len(ys) == len(aligned) and len(ys) > 600
    # zero latency: once streaming, the sample that completes a row returns that row
    assert late[-1] == 0.0 and np.median(late) == 0.0
    # today's block path (the reference it replaced): DC blocker and convolver per block
    hp = DCBlocker(FS, n_ch, params.dc_window_s)
    conv = StreamingConvolver(pred.ir.h, params.block)
    full = (len(aligned) // 32) * 32
    ref = np.concatenate([conv.process(hp.process(aligned[i:i + 32]))
                          for i in range(0, full, 32)])
    err = np.max(np.abs(ys[:full] - ref)) / np.max(np.abs(ref))
    assert err <= 1e-12, err
    # the exposure is metered per block, as before
    assert pred.meter.n_samples + pred.meter.excluded_s * FS == pytest.approx(full)


@pytest.mark.parametrize('n_ch', [1, 2, 3, 5])
def test_dc_blocker_rows_give_the_block_filter_bit_for_bit(n_ch):
    # row() takes the window sums afresh per block (highpass._window_sum, not numpy's sum
    # call): the same bits as process() of each block, whose sums are numpy's own
    rng = np.random.default_rng(n_ch)
    X = rng.normal(size=(9 * 32 + 5, n_ch)) * 10.0 ** rng.uniform(-3, 3, size=n_ch) + 9.8
    by_row, by_block = DCBlocker(FS, n_ch, 0.5), DCBlocker(FS, n_ch, 0.5)  # 250-row window
    got = []
    for i in range(0, len(X), 32):
        got += [by_row.row(x) for x in X[i:i + 32].tolist()]
        by_row.close_block()
    ref = np.concatenate([by_block.process(X[i:i + 32]) for i in range(0, len(X), 32)])
    np.testing.assert_array_equal(np.array(got), ref)


def test_bulk_offline_prediction_equals_the_convolution(tractor):
    pred = SeatPredictor(tractor, PredictorParams(fs=FS))
    X = _inputs(5000, len(pred.channels), seed=9)
    y = predict_series(pred, 1.0 + np.arange(5000) / FS, X)
    ref = _reference(pred.ir.h, X)
    assert y.shape == (5000,)
    assert np.max(np.abs(y - ref)) <= 1e-12 * np.max(np.abs(ref))
