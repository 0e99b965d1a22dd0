# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: the streaming convolver against direct FIR filtering and offline FFT convolution.

For FIRs of 1k, 4k, 16k and 32k taps and two input channels (the tractor's
two wheels), :class:`vibtx_ros.signal.convolver.StreamingConvolver` is fed
the signal in chunks of one block (real-time use: every call completes one
block) for blocks of 16 .. 1024 samples, once as a single call (bulk
use), and :class:`~vibtx_ros.signal.convolver.ZeroLatencyConvolver` row by row (the
seat_predictor's path: an output with every input row; ``params['head_s']`` is the
part of its time that is the per-row head, the rest is the FFT tail). It is timed against

* the peer, :func:`scipy.signal.lfilter` as a direct FIR per channel (what a
  streaming implementation without FFTs costs; for ``a = 1`` scipy computes
  it with :func:`numpy.convolve`). Its cost is ``n L`` per channel, so it is
  timed on the first ``params['peer_n'] >= min(n, 2 L)`` samples and scaled
  linearly to ``n``;
* the limit, :func:`scipy.signal.oaconvolve` over the whole signal (offline:
  it sees all samples at once and picks its own block).

A last record times the whole per-row engine, :meth:`vibtx_ros.engine.predictor.SeatPredictor.feed`
(aligner, DC blocker, zero-latency convolver, exposure meter: what the seat_predictor node and
``vibtx predict`` run per input sample) on ``rear_mounted`` with its inputs at 250 Hz on the
500 Hz grid: ``ratio`` is how many times faster than real time it runs (peer: the
signal's duration), the limit is the bulk path (:func:`~vibtx_ros.engine.predictor.predict_series`
of the offline :func:`~vibtx_ros.signal.gridding.align` rows, DC-blocked), which its
predictions must equal.

A ``row`` record also gives two floors of a per-row path, each over the same rows:
``params['python_floor_s']``, a Python loop over the rows as floats with one call per row that
does nothing (what a compiled per-row kernel would still pay, called from Python), and
``params['numpy_head_floor_s']``, that loop with the least numpy work a per-row head needs
(store the row, one dot product of the head's ``block x channels`` taps); ``floor_vs_limit``
and ``numpy_head_vs_limit`` put them against the limit. Where the numpy floor's is below 0.5,
no per-row path built of numpy calls can come within 2x of ``oaconvolve``; where the loop's is
above 0.5, not even a compiled kernel can.

Every answer is checked equal to the limit's, to 1e-9 of the output's maximum.
Records: ``ratio = peer_s / ours_s``; ``params['vs_limit'] = limit_s /
ours_s`` (1 means as fast as offline); samples per second are ``n / ours_s``.
Times are the best of a few runs in CPU seconds of this process
(:func:`time.process_time`, via :func:`vibtx_ros.bench.best_of`): on a
shared machine wall time measures the neighbours; everything timed here is
single-threaded, so on an idle machine both clocks agree.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.signal

from vibtx_ros.bench import best_of
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.engine.predictor import PredictorParams, SeatPredictor, predict_series
from vibtx_ros.signal.gridding import align
from vibtx_ros.signal.convolver import StreamingConvolver, ZeroLatencyConvolver
from vibtx_ros.signal.highpass import highpass

__all__ = ['run']

RTOL = 1e-9
N_CHANNELS = 2


def _check(y: np.ndarray, ref: np.ndarray) -> str:
    err = float(np.max(np.abs(y - ref)) / np.max(np.abs(ref)))
    return f'ok (max err {err:.1e} of max)' if err <= RTOL else f'FAIL: max err {err:.1e}'


def _stream(h: np.ndarray, x: np.ndarray, block: int, chunk: int) -> np.ndarray:
    conv = StreamingConvolver(h, block)
    out = [conv.process(x[i:i + chunk]) for i in range(0, x.shape[0], chunk)]
    return np.concatenate(out)


def _rows(h: np.ndarray, x: np.ndarray, block: int) -> np.ndarray:
    conv = ZeroLatencyConvolver(h, block)
    push = conv.push
    return np.array([push(row) for row in x])


def _nothing(a: float, b: float) -> float:
    return a


def _floor(rows: list) -> np.ndarray:
    # _rows with the convolver taken out: the loop over float rows, one call per row, the array
    push = _nothing
    return np.array([push(a, b) for a, b in rows])


def _numpy_floor(rows: list, block: int) -> np.ndarray:
    # the least numpy work of a per-row head: store the row in a doubled ring, one dot product
    m = block * N_CHANNELS
    ring = np.zeros(2 * m)
    taps = np.random.default_rng(0).standard_normal(m)
    dot = np.dot
    out = []
    pos = 0
    for a, b in rows:
        ring[pos] = ring[pos + m] = a
        ring[pos + 1] = ring[pos + 1 + m] = b
        pos = (pos + 2) % m
        out.append(dot(taps, ring[pos:pos + m]))
    return np.array(out)


def run(quick: bool = False) -> list[dict]:
    """
    Time the streaming convolver against lfilter (peer) and oaconvolve (limit).

    Parameters
    ----------
    quick : bool, optional
        Small sizes (two FIR lengths, two blocks, 2^15 samples; a few seconds).

    Returns
    -------
    list of dict
        One record per (FIR length, block, mode).
    """
    taps = (1024, 16384) if quick else (1024, 4096, 16384, 32768)
    blocks = (64, 256) if quick else (16, 32, 64, 128, 256, 512, 1024)
    n = 1 << 15 if quick else 1 << 17
    repeat = 1 if quick else 3
    rng = np.random.default_rng(2631)
    x = rng.standard_normal((n, N_CHANNELS))
    # the floors of a per-row path: the bare loop, and the least numpy work of a head (block 32)
    rows = x.tolist()                  # the rows as a node's messages bring them: floats
    _, floor_s, _ = best_of(lambda: _floor(rows), repeat)
    _, numpy_floor_s, _ = best_of(lambda: _numpy_floor(rows, 32), repeat)
    records = []
    for n_taps in taps:
        decay = np.exp(-np.arange(n_taps) * (6.9 / n_taps))[:, None]      # 1e-3 at the end
        h = rng.standard_normal((n_taps, N_CHANNELS)) * decay
        _, limit_s, ref = best_of(
            lambda h=h: scipy.signal.oaconvolve(x, h, axes=0)[:n].sum(axis=1), repeat)
        # The peer costs n * L per channel: time it on a prefix of >= 2 L samples (same
        # cache regime as the whole signal) and scale linearly to n.
        n_peer = min(n, max(2 * n_taps, 1 << 15))
        _, peer_s, y_peer = best_of(lambda h=h, m=n_peer: sum(
            scipy.signal.lfilter(h[:, c], 1.0, x[:m, c]) for c in range(N_CHANNELS)), 1)
        peer_s *= n / n_peer
        peer_check = _check(y_peer, ref[:n_peer])
        runs = ([('stream', b, b) for b in blocks] + [('bulk', 256, n)]
                + [('row', b, 1) for b in (32, 128)])
        for mode, block, chunk in runs:
            # Slow combinations (long FIR, short block) are timed once.
            rep = 1 if n_taps // block >= 256 else repeat
            fn = _rows if mode == 'row' else _stream
            _, ours_s, y = best_of(lambda h=h, b=block, c=chunk, fn=fn: fn(h, x, b, c)
                                   if fn is _stream else fn(h, x, b), rep)
            check = _check(y, ref[:y.size])
            if not peer_check.startswith('ok'):
                check += f'; peer {peer_check}'
            records.append({
                'name': f'convolver {mode} L={n_taps} B={block}',
                'ours_s': ours_s,
                'peer': 'scipy.signal.lfilter (direct FIR)',
                'peer_s': peer_s,
                'ratio': peer_s / ours_s,
                'limit': 'scipy.signal.oaconvolve (offline)',
                'limit_s': limit_s,
                'n': n,
                'params': {
                    'taps': n_taps, 'block': block, 'chunk': chunk, 'mode': mode,
                    'channels': N_CHANNELS, 'repeat': rep, 'clock': 'process_time',
                    'peer_n': n_peer,
                    'ours_samples_per_s': n / ours_s, 'vs_limit': limit_s / ours_s,
                    'check': check,
                    **({'python_floor_s': floor_s, 'floor_vs_limit': limit_s / floor_s,
                        'numpy_head_floor_s': numpy_floor_s,
                        'numpy_head_vs_limit': limit_s / numpy_floor_s}
                       if mode == 'row' else {}),
                },
            })
    records.append(_predictor_record(10.0 if quick else 60.0, repeat))
    return records


def _predictor_record(duration_s: float, repeat: int) -> dict:
    """Time SeatPredictor.feed per sample (the node's path) against real time and bulk."""
    rate, params = 250.0, PredictorParams(fs=500.0)
    model = load_model('rear_mounted')
    n_ch = len(model.channels)
    n = int(duration_s * rate)
    rng = np.random.default_rng(8608)
    kernel = np.hanning(9) / np.hanning(9).sum()
    x = np.column_stack([np.convolve(rng.standard_normal(n + 8), kernel, 'valid')
                         for _ in range(n_ch)]) + 9.81 * (np.arange(n_ch) == 0)
    stamps = (np.arange(n) / rate).tolist()
    values = x.tolist()
    preds = [SeatPredictor(model, params) for _ in range(repeat)]  # FIRs outside the timing
    ours_s, y = float('inf'), None
    for pred in preds:
        feed, ys = pred.feed, []
        c = time.process_time()
        for st, row in zip(stamps, values, strict=True):
            for k, v in enumerate(row):
                ys.append(feed(k, st, v)[1])
        ours_s = min(ours_s, time.process_time() - c)
        y = np.concatenate(ys)
    al = align([stamps] * n_ch, [x[:, k] for k in range(n_ch)], params.fs,
               max_gap_s=params.max_gap_s)
    c = time.process_time()
    ref = predict_series(preds[0], al.t, highpass(al.X, params.fs, params.dc_window_s), params)
    limit_s = time.process_time() - c
    m = min(len(y), len(ref))
    return {
        'name': 'predictor feed per sample (rear_mounted, 250 Hz in, 500 Hz grid)',
        'ours_s': ours_s,
        'peer': 'real time (signal duration)',
        'peer_s': duration_s,
        'ratio': duration_s / ours_s,
        'limit': 'predict_series (bulk, offline)',
        'limit_s': limit_s,
        'n': len(y),
        'params': {'inputs': n_ch, 'samples': n * n_ch, 'rows': len(y), 'repeat': repeat,
                   'clock': 'process_time', 'us_per_sample': 1e6 * ours_s / (n * n_ch),
                   'check': _check(y[:m], ref[:m])},
    }
