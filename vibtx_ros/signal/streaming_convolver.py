# SPDX-License-Identifier: Apache-2.0
r"""
Streaming multi-input convolution: uniformly partitioned overlap-save (UPOLS).

:class:`StreamingConvolver` computes, sample by sample, the MISO convolution

.. math::

    y[n] = \sum_{c} \sum_{k=0}^{L-1} h[k, c]\, x_c[n - k]

of ``n_channels`` input signals with an ``(L, n_channels)`` FIR (e.g.
:attr:`vibtx_ros.signal.impulse.ImpulseResponse.h`). Arrays in, arrays out:
no clock, no ROS; timestamps are the caller's business (``n_in``/``n_out``
count samples).

Algorithm
---------
The FIR is cut into ``P = ceil(L / B)`` partitions of ``B = block`` taps, each
zero-padded to ``2B`` and transformed once: ``H_p = rfft(h_p, 2B)``. Every
``B`` new input samples, the last ``2B`` inputs of each channel are
transformed (``X_j = rfft``) and pushed onto a frequency-domain delay line
(FDL) of the last ``P`` spectra. The output block is

.. math::

    y_j = \mathrm{last}\,B\;\mathrm{of}\;
          \mathrm{irfft}\Big(\sum_{c}\sum_{p=0}^{P-1} H_{p,c}\, X_{j-p,c}\Big),

one irfft per block whatever the number of channels (all channels and
partitions are summed in the frequency domain). The overlap-save discard of
the first ``B`` samples makes this the exact linear convolution.

Cost per output sample: ``n_channels`` rffts and one irfft of ``2B`` points
per ``B`` samples, i.e. ``O(n_channels log B)``, independent of ``L``, plus
the FDL multiply-accumulate of ``n_channels * P * (B + 1)`` complex products
per block, i.e. about ``n_channels * L / B`` per sample: that part grows with
the FIR length and shrinks with the block size (it dominates from about
``L / B = 32``; see :mod:`vibtx_ros.bench.convolver` for measured rates). The
accumulation runs as one :func:`numpy.vecdot` over a frequency-major FDL
(numpy >= 2, long FDLs) or as a multiply-and-sum. When one :meth:`process`
call brings many blocks, their transforms are batched and, for long FDLs,
the accumulation is done as a fast convolution along the block axis (an
FFT over blocks), which makes bulk processing ``O(log L)`` per sample.

Long FIRs: two stages
---------------------
When the FDL multiply-accumulate would dominate (at least 32 partitions and
``2^14`` complex products per block), the first stage keeps only the first
``D = 8 B`` taps and the rest ``h[D:]`` goes to a second convolver with
blocks of ``D`` (which may split again: non-uniform partitioning in stages
of 8 partitions). The second stage's output for ``y[n]`` is
``(h[D:] * x)[n - D]``; it is computed when input ``n - D`` completes one of
its blocks, i.e. no later than input ``n`` arrives, so the sum is exact with
the first stage's latency. The product needs it: the seat_predictor's impulse
responses run to thousands of taps at its default block of 32 (``rear_mounted``
takes this path)
(:mod:`vibtx_ros.bench.convolver` times it; the numbers are in the README's
benchmark table).

Latency
-------
:meth:`StreamingConvolver.process` returns exactly the outputs that are
complete: output ``y[n]`` needs inputs up to ``n``, and is returned by the
call that completes its block, i.e. once input sample
``n + (B - 1 - n mod B)`` has arrived. The algorithmic latency is therefore
at most ``B - 1`` samples (:attr:`StreamingConvolver.latency`), and a call
returns a multiple of ``B`` outputs (possibly none).
:class:`~vibtx_ros.signal.zero_latency.ZeroLatencyConvolver` removes that wait
(its own module: a direct-form head per row and this convolver for the rest).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft
from numpy.lib.stride_tricks import sliding_window_view

from vibtx_ros.errors import SignalError

try:  # scipy.fft's own kernel (private): _block_transforms checks it, else the public API
    from scipy.fft._pocketfft import pypocketfft as _pocketfft
except ImportError:
    _pocketfft = None

__all__ = ['StreamingConvolver']

# Upper bound on complex values held per batched step (memory cap for huge calls).
_MAX_BATCH_VALUES = 1 << 22
# Two-stage split (non-uniform partitioning): when the first stage would hold at least
# _SPLIT_MIN_PARTITIONS partitions and _SPLIT_MIN_VALUES complex products per block (the
# multiply-accumulate then costs more than the transforms), it keeps _SPLIT_HEAD of them.
_SPLIT_MIN_PARTITIONS = 32
_SPLIT_MIN_VALUES = 1 << 14
_SPLIT_HEAD = 8
# numpy >= 2.0 (a conjugating dot product along the last axis); None on older numpy.
_VECDOT = getattr(np, 'vecdot', None)


def _block_transforms():
    """
    Return ``(rfft_rows, irfft)`` for one block's transforms: scipy.fft's, less its dispatch.

    ``scipy.fft.rfft(x, axis=1)`` and ``scipy.fft.irfft(z, n=n)`` end in one call of scipy's
    pocketfft kernel (``scipy.fft._pocketfft.pypocketfft``) after a Python layer (the
    backend dispatch, argument checks, the norm and worker defaults) that costs several
    times the kernel's 1-2 us on a 64-point block, once per block and output. The block
    path calls the kernel as that layer does (default norm, one worker): the same bits.
    The kernel is private: where it is missing, or a probe at import does not give the
    public functions' bits, the public functions are used.
    """
    def rfft_rows(x):
        return scipy.fft.rfft(x, axis=1)

    def irfft(z, n):
        return scipy.fft.irfft(z, n=n)

    pf = _pocketfft
    if pf is None:
        return rfft_rows, irfft
    try:
        def fast_rfft_rows(x):
            return pf.r2c(x, (1,), True, 0, None, 1)

        def fast_irfft(z, n):
            return pf.c2r(z, (0,), n, False, 2, None, 1)

        x = np.random.default_rng(0).standard_normal((3, 64))
        z = rfft_rows(x)[1]
        if (np.array_equal(fast_rfft_rows(x), rfft_rows(x))
                and np.array_equal(fast_irfft(z, 64), irfft(z, 64))):
            return fast_rfft_rows, fast_irfft
    except Exception:  # noqa: BLE001, S110 - any failure of the private kernel: the public API
        pass
    return rfft_rows, irfft


_RFFT_ROWS, _IRFFT = _block_transforms()


class StreamingConvolver:
    """
    Uniformly partitioned overlap-save convolution of many inputs into one output.

    Parameters
    ----------
    h : array_like
        ``(n_taps,)`` or ``(n_taps, n_channels)`` FIR, output unit per input
        unit per sample.
    block : int, optional
        Partition and block length ``B`` (samples, >= 1). Latency is
        ``B - 1`` samples; larger blocks cost less per sample.

    Examples
    --------
    >>> conv = StreamingConvolver(np.ones((4, 2)), block=2)
    >>> conv.process(np.ones((3, 2)))          # one block complete
    array([2., 4.])
    >>> conv.process(np.ones((1, 2)))
    array([6., 8.])
    """

    def __init__(self, h, block: int = 256):
        h = np.asarray(h, dtype=float)
        if h.ndim == 1:
            h = h[:, None]
        if h.ndim != 2 or h.shape[0] < 1 or h.shape[1] < 1:
            raise SignalError(f'h has shape {h.shape}; expected (n_taps,) or '
                              '(n_taps, n_channels) with n_taps, n_channels >= 1')
        if not np.all(np.isfinite(h)):
            raise SignalError('h contains non-finite values')
        if int(block) != block or block < 1:
            raise SignalError(f'block={block!r} must be a positive integer')
        n_taps, n_ch = h.shape
        b = int(block)
        p = -(-n_taps // b)
        self._total_taps = n_taps
        self._tail: StreamingConvolver | None = None
        if p >= _SPLIT_MIN_PARTITIONS and p * n_ch * (b + 1) >= _SPLIT_MIN_VALUES:
            # Two stages: the first D = G B taps here, the rest by a convolver with
            # blocks of D whose output, delayed by D samples, is always complete in
            # time (see the module notes); it may split again.
            d = _SPLIT_HEAD * b
            self._tail = StreamingConvolver(h[d:], block=d)
            h, n_taps, p = h[:d], d, _SPLIT_HEAD
        hp = np.zeros((p * b, n_ch))
        hp[:n_taps] = h
        # (P, C, K): partition p of channel c, spectrum of its 2B zero-padded taps.
        spec = scipy.fft.rfft(hp.reshape(p, b, n_ch), n=2 * b, axis=1).transpose(0, 2, 1)
        self._h3 = np.ascontiguousarray(spec)
        # FDL layout: frequency-major (K, 2P, C) with a conjugated (K, P*C) H for
        # numpy.vecdot when the accumulation is long enough to profit (P*C >= 24),
        # else partition-major (2P, C, K) with a multiply-and-sum.
        self._kmajor = _VECDOT is not None and p * n_ch >= 24
        if self._kmajor:
            self._h2 = np.ascontiguousarray(np.conj(spec).transpose(2, 0, 1)).reshape(
                b + 1, p * n_ch)
        else:
            self._h2 = self._h3.reshape(p * n_ch, b + 1)
        self._n_taps, self._n_ch, self._b, self._p = n_taps, n_ch, b, p
        self._hf_cache: dict[int, np.ndarray] = {}
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget all past input (zero initial conditions) and buffered samples."""
        b, p, c = self._b, self._p, self._n_ch
        shape = (b + 1, 2 * p, c) if self._kmajor else (2 * p, c, b + 1)
        self._fdl = np.zeros(shape, dtype=complex)
        self._pos = 0
        self._xbuf = np.zeros((c, 2 * b))      # [previous block | block being filled]
        self._fill = 0
        self._n_in = 0
        self._n_out = 0
        if self._tail is not None:
            self._tail.reset()
            self._tq = np.zeros(self._tail.block)   # tail outputs, the first D are zero
            self._tq_read = 0

    @property
    def latency(self) -> int:
        """Worst-case algorithmic delay of an output sample, ``block - 1`` samples."""
        return self._b - 1

    @property
    def block(self) -> int:
        """Block (partition) length, samples."""
        return self._b

    @property
    def n_taps(self) -> int:
        """FIR length, samples."""
        return self._total_taps

    @property
    def n_channels(self) -> int:
        """Number of input channels."""
        return self._n_ch

    @property
    def n_partitions(self) -> int:
        """Number of FIR partitions, all stages (``ceil(n_taps / block)`` with one stage)."""
        return self._p + (self._tail.n_partitions if self._tail is not None else 0)

    @property
    def stages(self) -> tuple[tuple[int, int], ...]:
        """``(block, taps)`` of each stage, first stage first."""
        head = ((self._b, self._n_taps),)
        return head + (self._tail.stages if self._tail is not None else ())

    @property
    def pending(self) -> int:
        """Input samples buffered towards the next block, ``0 <= pending < block``."""
        return self._fill

    @property
    def n_in(self) -> int:
        """Input samples accepted since construction or :meth:`reset`."""
        return self._n_in

    @property
    def n_out(self) -> int:
        """Output samples returned since construction or :meth:`reset`."""
        return self._n_out

    # -------------------------------------------------------------- process
    def process(self, x) -> np.ndarray:
        """
        Feed new input samples; return the outputs they complete.

        Parameters
        ----------
        x : array_like
            ``(n, n_channels)`` new samples (any ``n >= 0``), or ``(n,)`` when
            there is one channel.

        Returns
        -------
        numpy.ndarray
            ``(m * block,)`` outputs ``y[n_out : n_out + m * block]``, where
            ``m`` is the number of blocks this call completed (maybe 0).

        Raises
        ------
        SignalError
            On a wrong shape or non-finite samples (the state is unchanged).
        """
        x = np.asarray(x, dtype=float)
        if x.ndim == 1 and self._n_ch == 1:
            x = x[:, None]
        if x.ndim != 2 or x.shape[1] != self._n_ch:
            raise SignalError(f'x has shape {x.shape}; expected (n, {self._n_ch})')
        if not np.all(np.isfinite(x)):
            raise SignalError(f'x contains non-finite samples (first at row '
                              f'{int(np.argmin(np.all(np.isfinite(x), axis=1)))})')
        return self._process(x)

    def _process(self, x: np.ndarray) -> np.ndarray:
        """Convolve checked ``(n, C)`` input through this stage and the later ones."""
        if self._tail is None:
            return self._run(x)
        y = self._run(x)
        new = self._tail._process(x)
        if new.size:
            self._tq = np.concatenate([self._tq[self._tq_read:], new])
            self._tq_read = 0
        r = self._tq_read
        assert self._tq.size - r >= y.size, 'tail stage fell behind'  # noqa: S101
        y += self._tq[r:r + y.size]
        self._tq_read = r + y.size
        return y

    def _run(self, x: np.ndarray) -> np.ndarray:
        """Convolve checked ``(n, C)`` input through this stage (uniform partitions)."""
        n = x.shape[0]
        b = self._b
        if n == b and not self._fill:                   # the real-time case: one block
            self._xbuf[:, b:] = x.T
            y = self._one_block()
            self._n_in += n
            self._n_out += b
            return y
        out = []
        i = 0
        if self._fill:
            r = min(b - self._fill, n)
            self._xbuf[:, b + self._fill:b + self._fill + r] = x[:r].T
            self._fill += r
            i = r
            if self._fill == b:
                out.append(self._one_block())
                self._fill = 0
        m = (n - i) // b
        if m == 1:
            self._xbuf[:, b:] = x[i:i + b].T
            out.append(self._one_block())
        elif m > 1:
            per = max(1, _MAX_BATCH_VALUES // (self._n_ch * (b + 1)))
            for j0 in range(0, m, per):
                mm = min(per, m - j0)
                out.append(self._many_blocks(x[i + j0 * b:i + (j0 + mm) * b]))
        i += m * b
        if i < n:
            self._xbuf[:, b:b + n - i] = x[i:].T
            self._fill = n - i
        self._n_in += n
        y = np.concatenate(out) if out else np.zeros(0)
        self._n_out += y.size
        return y

    def _push(self, spec: np.ndarray) -> np.ndarray:
        """Push one (C, K) spectrum on the FDL; return the newest-first window view."""
        p = self._p
        q = self._pos = (self._pos - 1) % p
        if self._kmajor:
            self._fdl[:, q, :] = spec.T
            self._fdl[:, q + p, :] = spec.T
            return self._fdl[:, q:q + p, :].reshape(self._b + 1, p * self._n_ch)
        self._fdl[q] = spec
        self._fdl[q + p] = spec
        return self._fdl[q:q + p].reshape(p * self._n_ch, -1)

    def _accumulate(self, window: np.ndarray) -> np.ndarray:
        """Sum over partitions and channels of H times the FDL window: (K,) spectrum."""
        if self._kmajor:
            return _VECDOT(self._h2, window)
        return (self._h2 * window).sum(axis=0)

    def _history(self, n: int) -> np.ndarray:
        """Return the newest ``n`` FDL spectra, newest first, as (n, C, K)."""
        q = self._pos
        if self._kmajor:
            return self._fdl[:, q:q + n, :].transpose(1, 2, 0)
        return self._fdl[q:q + n]

    def _one_block(self) -> np.ndarray:
        b = self._b
        v = self._push(_RFFT_ROWS(self._xbuf))  # scipy.fft.rfft(axis=1), irfft: their bits
        y = _IRFFT(self._accumulate(v), 2 * b)[b:]
        self._xbuf[:, :b] = self._xbuf[:, b:]
        return y

    def _many_blocks(self, xs: np.ndarray) -> np.ndarray:
        """Process ``m >= 2`` whole blocks ``xs`` (m*B, C) with batched transforms."""
        b, p, c = self._b, self._p, self._n_ch
        m = xs.shape[0] // b
        seg = np.empty((c, (m + 1) * b))
        seg[:, :b] = self._xbuf[:, :b]
        seg[:, b:] = xs.T
        frames = sliding_window_view(seg, 2 * b, axis=1)[:, ::b]     # (C, m, 2B)
        spec = scipy.fft.rfft(frames, axis=-1).transpose(1, 0, 2)     # (m, C, K)
        n_fft = scipy.fft.next_fast_len(m + 2 * p - 2)
        # Measured break-even: the FFT over blocks wins once m P > ~2 n_fft log2(n_fft).
        if p >= 4 and m >= 4 and 2 * n_fft * math.log2(n_fft) < m * p:
            ys = self._fdl_fast(spec, n_fft)
        else:
            ys = np.empty((m, b + 1), dtype=complex)
            for j in range(m):
                ys[j] = self._accumulate(self._push(spec[j]))
        self._xbuf[:, :b] = seg[:, -b:]
        return scipy.fft.irfft(ys, n=2 * b, axis=-1)[:, b:].ravel()

    def _fdl_fast(self, spec: np.ndarray, n_fft: int) -> np.ndarray:
        """FDL accumulation for m blocks as a convolution over the block index."""
        p = self._p
        m = spec.shape[0]
        hist = self._history(p - 1)[::-1]                              # oldest .. newest
        seq = np.concatenate([hist, spec], axis=0)                     # (P - 1 + m, C, K)
        hf = self._hf_cache.get(n_fft)
        if hf is None:
            if len(self._hf_cache) > 4:
                self._hf_cache.clear()
            hf = self._hf_cache[n_fft] = scipy.fft.fft(self._h3, n=n_fft, axis=0)
        z = (scipy.fft.fft(seq, n=n_fft, axis=0) * hf).sum(axis=1)    # (n_fft, K)
        ys = scipy.fft.ifft(z, axis=0)[p - 1:p - 1 + m]
        newest = seq[-p:][::-1]
        if self._kmajor:
            newest = newest.transpose(2, 0, 1)
            self._fdl[:, :p, :] = newest
            self._fdl[:, p:, :] = newest
        else:
            self._fdl[:p] = newest
            self._fdl[p:] = newest
        self._pos = 0
        return ys
