# SPDX-License-Identifier: Apache-2.0
"""StreamingConvolver (UPOLS) against numpy.convolve of the whole signal, in any chunking."""

import numpy as np
import pytest
import scipy.fft
from hypothesis import given, settings
from hypothesis import strategies as st

from vibtx_ros.errors import SignalError
from vibtx_ros.signal import streaming_convolver as convolver_mod  # its settings live there
from vibtx_ros.signal.convolver import StreamingConvolver

RTOL = 1e-9


def reference(x, h):
    """Sum over channels of numpy.convolve, first len(x) samples."""
    x = np.asarray(x, dtype=float).reshape(len(x), -1)
    h = np.asarray(h, dtype=float).reshape(len(h), -1)
    return sum(np.convolve(x[:, c], h[:, c])[:len(x)] for c in range(x.shape[1]))


def long_reference(x, h, n_check=400, seed=0):
    """
    :func:`reference` by FFT (scipy.signal.fftconvolve), checked against direct sums.

    numpy.convolve of 120 000 samples with 40 000 taps takes about 30 s; scipy's FFT of the
    whole signal (one transform, not the convolver's partitions) takes 0.1 s. Its output is
    checked here, at ``n_check`` random samples and at the last one, against the direct
    sum ``sum_k h[k] x[n - k]`` of the definition, to the same tolerance as the tests.
    """
    from scipy.signal import fftconvolve  # noqa: PLC0415

    x = np.asarray(x, dtype=float).reshape(len(x), -1)
    h = np.asarray(h, dtype=float).reshape(len(h), -1)
    ref = sum(fftconvolve(x[:, c], h[:, c])[:len(x)] for c in range(x.shape[1]))
    idx = np.append(np.random.default_rng(seed).integers(0, len(x), n_check), len(x) - 1)
    direct = [sum(float(np.dot(h[:min(len(h), n + 1), c], x[n::-1, c][:len(h)]))
                  for c in range(x.shape[1])) for n in idx]
    np.testing.assert_allclose(ref[idx], direct, rtol=0, atol=RTOL * np.abs(ref).max() / 10)
    return ref


def run_chunks(conv, x, sizes):
    out, i = [], 0
    for s in sizes:
        out.append(conv.process(x[i:i + s]))
        i += s
    if i < len(x):
        out.append(conv.process(x[i:]))
    return np.concatenate(out)


def assert_matches(y, ref):
    assert y.ndim == 1
    scale = np.abs(ref).max()
    np.testing.assert_allclose(y, ref[:y.size], rtol=0, atol=RTOL * scale)


@pytest.mark.parametrize('n_taps, block, n_ch', [
    (1, 1, 1), (7, 1, 2), (100, 16, 1), (256, 256, 1), (257, 256, 2), (1000, 64, 3),
    (3000, 256, 2), (4096, 16, 2), (9000, 128, 1),   # 4096/16 single call: FFT-over-blocks
])
@pytest.mark.parametrize('chunking', ['block', 'single_call', 'random', 'samples'])
def test_equals_numpy_convolve(n_taps, block, n_ch, chunking):
    rng = np.random.default_rng(n_taps * 31 + block)
    # Long enough to fill the FDL; shorter where numpy.convolve or per-sample calls are slow.
    n = 1500 if chunking == 'samples' or block < 8 else min(12_000, 6_000_000 // n_taps + 2000)
    x = rng.standard_normal((n, n_ch))
    h = rng.standard_normal((n_taps, n_ch)) * np.exp(-np.arange(n_taps) / (n_taps / 4))[:, None]
    conv = StreamingConvolver(h, block)
    if chunking == 'block':
        sizes = [block] * (n // block)
    elif chunking == 'single_call':
        sizes = [n]
    elif chunking == 'random':
        sizes = rng.integers(0, 3 * block + 40, size=n).tolist()
    else:
        sizes = [1] * n
    y = run_chunks(conv, x, sizes)
    assert y.size == (n // block) * block == conv.n_out
    assert conv.n_in == n and conv.pending == n % block
    assert_matches(y, reference(x, h))


@settings(max_examples=60, deadline=None)
@given(n_taps=st.integers(1, 700), block=st.sampled_from([1, 3, 16, 64, 100]),
       n_ch=st.integers(1, 3),
       sizes=st.lists(st.integers(0, 400), min_size=1, max_size=25), seed=st.integers(0, 99))
def test_any_chunking_equals_numpy_convolve(n_taps, block, n_ch, sizes, seed):
    rng = np.random.default_rng(seed)
    n = sum(sizes)
    x = rng.standard_normal((n, n_ch))
    h = rng.standard_normal((n_taps, n_ch))
    conv = StreamingConvolver(h, block)
    y = np.concatenate([np.zeros(0)] + [conv.process(x[i - s:i])
                                        for i, s in zip(np.cumsum(sizes), sizes, strict=True)])
    assert y.size == (n // block) * block
    if n:
        assert_matches(y, reference(x, h))


def test_batched_steps_capped_in_memory(monkeypatch):
    monkeypatch.setattr(convolver_mod, '_MAX_BATCH_VALUES', 200)   # a few blocks per step
    rng = np.random.default_rng(5)
    x = rng.standard_normal((5000, 2))
    h = rng.standard_normal((900, 2))
    y = StreamingConvolver(h, 16).process(x)
    assert_matches(y, reference(x, h))


def test_one_dimensional_h_and_x():
    rng = np.random.default_rng(1)
    h = rng.standard_normal(50)
    x = rng.standard_normal(1000)
    conv = StreamingConvolver(h, 8)
    assert conv.n_channels == 1 and conv.n_taps == 50 and conv.n_partitions == 7
    y = run_chunks(conv, x, [5] * 200)
    assert_matches(y, np.convolve(x, h)[:1000])
    y2 = StreamingConvolver(h[:, None], 8).process(x[:, None])
    np.testing.assert_array_equal(y2, y)


def test_latency_and_output_count():
    conv = StreamingConvolver(np.ones(10), block=32)
    assert conv.latency == 31 and conv.block == 32
    assert conv.process(np.ones(31)).size == 0          # y[0..31] waits for x[31]
    assert conv.pending == 31
    y = conv.process(np.ones(1))
    assert y.size == 32
    np.testing.assert_allclose(y, np.minimum(np.arange(1, 33), 10))


def test_reset_restarts_from_rest():
    rng = np.random.default_rng(2)
    h = rng.standard_normal((300, 2))
    x = rng.standard_normal((2000, 2))
    conv = StreamingConvolver(h, 64)
    first = conv.process(x)
    conv.process(rng.standard_normal((77, 2)))
    conv.reset()
    assert conv.n_in == conv.n_out == conv.pending == 0
    np.testing.assert_array_equal(conv.process(x), first)


def test_bad_input_leaves_state_unchanged():
    rng = np.random.default_rng(3)
    h = rng.standard_normal((100, 2))
    x = rng.standard_normal((1000, 2))
    conv = StreamingConvolver(h, 16)
    part = [conv.process(x[:500])]
    bad = x[500:520].copy()
    bad[3, 1] = np.nan
    with pytest.raises(SignalError, match='non-finite'):
        conv.process(bad)
    with pytest.raises(SignalError, match=r'expected \(n, 2\)'):
        conv.process(x[500:520, :1])
    part.append(conv.process(x[500:]))
    assert_matches(np.concatenate(part), reference(x, h))


@pytest.mark.parametrize('h, block, match', [
    (np.ones((0, 2)), 16, 'n_taps'),
    (np.ones((4, 2, 2)), 16, 'shape'),
    (np.array([1.0, np.inf]), 16, 'non-finite'),
    (np.ones(4), 0, 'block=0'),
    (np.ones(4), 2.5, 'block=2.5'),
])
def test_bad_construction(h, block, match):
    with pytest.raises(SignalError, match=match):
        StreamingConvolver(h, block)


def test_block_transforms_give_scipy_fft_bits(monkeypatch):
    """The block path's transforms are scipy.fft.rfft / irfft to the bit, kernel or not."""
    rng = np.random.default_rng(12)
    for rfft_rows, irfft in (convolver_mod._block_transforms(), (None, None)):
        if rfft_rows is None:  # the private kernel missing: the public functions
            monkeypatch.setattr(convolver_mod, '_pocketfft', None)
            rfft_rows, irfft = convolver_mod._block_transforms()
            assert rfft_rows(np.ones((1, 4))).shape == (1, 3)
        for c, b in ((1, 1), (2, 32), (5, 32), (3, 7), (2, 256)):
            x = rng.standard_normal((c, 2 * b))
            spec = rfft_rows(x)
            np.testing.assert_array_equal(spec, scipy.fft.rfft(x, axis=1))
            z = spec.sum(axis=0)
            np.testing.assert_array_equal(irfft(z, 2 * b), scipy.fft.irfft(z, n=2 * b))


@pytest.mark.parametrize('vecdot', [True, False])
def test_both_fdl_layouts(monkeypatch, vecdot):
    """Frequency-major FDL with numpy.vecdot (numpy >= 2) and the fallback for numpy 1.x."""
    if not vecdot:
        monkeypatch.setattr(convolver_mod, '_VECDOT', None)
    elif convolver_mod._VECDOT is None:
        pytest.skip('numpy.vecdot needs numpy >= 2.0')
    rng = np.random.default_rng(11)
    h = rng.standard_normal((2000, 2))
    x = rng.standard_normal((6000, 2))
    conv = StreamingConvolver(h, 32)
    assert conv._kmajor is vecdot
    y = run_chunks(conv, x, rng.integers(0, 200, size=100).tolist())
    ref = reference(x, h)
    assert_matches(y, ref)
    conv.reset()
    assert_matches(conv.process(x), ref)        # one call: the FFT over blocks


@pytest.mark.parametrize('n_taps, block, n_ch, stages', [
    (16384, 256, 2, ((256, 2048), (2048, 14336))),
    (40000, 16, 3, ((16, 128), (128, 1024), (1024, 8192), (8192, 30656))),
    (8192 + 1, 256, 2, ((256, 2048), (2048, 6145))),
])
def test_two_stage_split_equals_numpy_convolve(n_taps, block, n_ch, stages):
    """
    Long FIRs run as stages of growing blocks; outputs, latency and counts as one stage.

    The truth: the whole-signal convolution by FFT, itself checked against the direct sum
    (:func:`long_reference`; numpy.convolve took 28 of the 35 s of the 40000-tap case).
    """
    rng = np.random.default_rng(n_taps)
    h = rng.standard_normal((n_taps, n_ch)) * np.exp(-np.arange(n_taps) / n_taps)[:, None]
    n = 3 * n_taps + 5 * block + 3
    x = rng.standard_normal((n, n_ch))
    conv = StreamingConvolver(h, block)
    assert conv.stages == stages and conv.n_taps == n_taps and conv.latency == block - 1
    ref = long_reference(x, h)
    # One block per call (the node), random chunks, one call (bulk), after a reset.
    y = run_chunks(conv, x, [block] * (n // block))
    assert y.size == conv.n_out == n - n % block
    assert_matches(y, ref)
    conv.reset()
    assert_matches(run_chunks(conv, x, rng.integers(0, 3 * block, size=n // block).tolist()),
                   ref)
    conv.reset()
    assert_matches(conv.process(x), ref)


def test_short_firs_stay_one_stage():
    assert StreamingConvolver(np.ones((2000, 2)), 32).stages == ((32, 2000),)
    assert StreamingConvolver(np.ones((1024, 2)), 16).stages == ((16, 1024),)
