# SPDX-License-Identifier: Apache-2.0
"""
Zero-latency convolution: an output with every row, a direct-form head and FFT partitions.

:class:`ZeroLatencyConvolver` removes the block wait of
:class:`~vibtx_ros.signal.streaming_convolver.StreamingConvolver`: the first ``B = block``
taps in direct form per row, the rest through a :class:`StreamingConvolver` of block ``B``
delayed by its block (an output with every row, at the CPU of block ``B``; non-uniformly
partitioned convolution, Gardner 1995). :class:`ZeroLatencyBank` feeds several of them the
same rows from one shared input history (the seat_predictor's outputs), bit for bit what
each gives alone. Arrays in, arrays out: no clock, no ROS.
"""

from __future__ import annotations

import numpy as np

from vibtx_ros.errors import SignalError
from vibtx_ros.signal.streaming_convolver import _VECDOT, StreamingConvolver

__all__ = ['ZeroLatencyBank', 'ZeroLatencyConvolver']


class ZeroLatencyConvolver:
    r"""
    Row-by-row convolution without latency: a direct-form head and delayed FFT partitions.

    Non-uniformly partitioned convolution (Gardner 1995; Wefers 2015 for the choice of
    partitions): the first ``B = block`` taps are applied in direct form to every row
    as it arrives,

    .. math::

        y[n] = \underbrace{\sum_{c}\sum_{k=0}^{B-1} h[k, c]\, x_c[n - k]}_{\text{head}}
             + \underbrace{(h[B:] * x)[n - B]}_{\text{tail}},

    and the rest of the FIR, ``h[B:]``, runs through a :class:`StreamingConvolver` of
    block ``B`` fed whole blocks. The tail's output for ``y[n]`` is that convolver's
    output ``n - B``, which the block holding input ``n - B`` completed no later than
    input ``n - 1``: every output is complete when its own input arrives, so the
    latency is 0 samples whatever ``B``. Per row the head costs ``B * n_channels``
    multiply-adds (one dot product), and every ``B`` rows the tail costs what a block of
    :class:`StreamingConvolver` does: the CPU of block ``B`` at the latency of block 1.

    The outputs equal :class:`StreamingConvolver`'s to rounding (a different summation
    order: ~1e-16 relative); they depend only on the rows, never on how a caller
    groups them, so two callers that feed the same rows get the same bits.

    Parameters
    ----------
    h : array_like
        ``(n_taps,)`` or ``(n_taps, n_channels)`` FIR.
    block : int, optional
        Head length and the tail's partition (samples, >= 1).
    """

    def __init__(self, h, block: int = 32):
        full = StreamingConvolver(h, block=block)  # the checks, and the tail's splitting rule
        h = np.asarray(h, dtype=float)
        h = h[:, None] if h.ndim == 1 else h
        b = full.block
        self._b, self._n_ch, self._n_taps = b, full.n_channels, full.n_taps
        head = np.zeros((b, self._n_ch))
        head[:min(b, h.shape[0])] = h[:b]
        self._hrev = np.ascontiguousarray(head[::-1]).ravel()  # oldest row first
        self._tail = StreamingConvolver(h[b:], block=b) if h.shape[0] > b else None
        self.reset()

    def reset(self) -> None:
        """Forget all past input (zero initial conditions)."""
        b, c = self._b, self._n_ch
        # [the previous block | this block], flat: row i of this block is at b + i, and the
        # head's window for it, rows i + 1 .. b + i, is one contiguous view (made once)
        self._hist = np.zeros(2 * b * c)
        self._windows = [self._hist[(i + 1) * c:(i + 1 + b) * c] for i in range(b)]
        self._ytail = [0.0] * b   # tail outputs n - B for this block's rows
        self._n = 0
        if self._tail is not None:
            self._tail.reset()

    @property
    def block(self) -> int:
        """Head length and tail partition, samples."""
        return self._b

    @property
    def latency(self) -> int:
        """Algorithmic delay of an output, samples: 0."""
        return 0

    @property
    def n_taps(self) -> int:
        """FIR length, samples."""
        return self._n_taps

    @property
    def n_channels(self) -> int:
        """Number of input channels."""
        return self._n_ch

    @property
    def n_in(self) -> int:
        """Rows accepted (and outputs returned) since construction or :meth:`reset`."""
        return self._n

    def push(self, x: np.ndarray) -> float:
        """
        Add one row and return its output.

        Parameters
        ----------
        x : numpy.ndarray
            ``(n_channels,)`` finite float values (not checked: the hot path).

        Returns
        -------
        float
            ``y[n]`` for this row.
        """
        b, c = self._b, self._n_ch
        hist = self._hist
        i = self._n % b
        a = (b + i) * c
        hist[a:a + c] = x
        y = float(self._hrev.dot(self._windows[i])) + self._ytail[i]
        self._n += 1
        if i == b - 1:  # the block is complete: the tail's turn, then it becomes the previous
            if self._tail is not None:
                self._ytail = self._tail._process(hist[b * c:].reshape(b, c)).tolist()
            hist[:b * c] = hist[b * c:]
        return y

    def process(self, x) -> np.ndarray:
        """
        Feed rows and return one output per row (checked input, any number of rows).

        Parameters
        ----------
        x : array_like
            ``(n, n_channels)``, or ``(n,)`` with one channel.

        Returns
        -------
        numpy.ndarray
            ``(n,)`` outputs.
        """
        x = np.asarray(x, dtype=float)
        if x.ndim == 1 and self._n_ch == 1:
            x = x[:, None]
        if x.ndim != 2 or x.shape[1] != self._n_ch:
            raise SignalError(f'x has shape {x.shape}; expected (n, {self._n_ch})')
        if not np.all(np.isfinite(x)):
            raise SignalError('x contains non-finite samples')
        push = self.push
        return np.array([push(row) for row in x], dtype=float)


class ZeroLatencyBank:
    """
    Several :class:`ZeroLatencyConvolver` fed the same rows: one input history for all.

    A model's outputs (the seat's vertical, its fore-aft, the floor) convolve the same
    rows with their own FIRs. The bank stores each row once in a history the convolvers
    share (the same array object: each one's state is what it would be alone) and takes
    each one's head dot product and tail block from it: :meth:`push` returns what the
    convolvers' own :meth:`~ZeroLatencyConvolver.push` would, bit for bit, at one row
    copy instead of one per FIR.

    Parameters
    ----------
    convolvers : sequence of ZeroLatencyConvolver
        At least one, all of the same block and number of channels.
    """

    def __init__(self, convolvers):
        self.convolvers = tuple(convolvers)
        if not self.convolvers:
            raise SignalError('ZeroLatencyBank: no convolvers')
        c0 = self.convolvers[0]
        if any(cv.block != c0.block or cv.n_channels != c0.n_channels
               for cv in self.convolvers):
            raise SignalError('ZeroLatencyBank: the convolvers differ in block or channels')
        self._share()

    def _share(self) -> None:
        c0 = self.convolvers[0]
        for cv in self.convolvers:
            if cv.n_in != c0.n_in:
                raise SignalError('ZeroLatencyBank: the convolvers have taken different rows')
            cv._hist, cv._windows = c0._hist, c0._windows
        # every head in one call: vecdot's float64 loop is the dot product ndarray.dot takes
        # (BLAS ddot per row: the same bits as each convolver's own dot)
        self._heads = np.stack([cv._hrev for cv in self.convolvers])
        self._ytails = np.array([cv._ytail for cv in self.convolvers]).T.copy()  # (b, n)

    def reset(self) -> None:
        """Reset every convolver (zero initial conditions), the history shared again."""
        for cv in self.convolvers:
            cv.reset()
        self._share()

    def push(self, x) -> list[float]:
        """
        Add one row and return every convolver's output for it.

        Parameters
        ----------
        x : array_like
            ``(n_channels,)`` finite float values (not checked: the hot path).

        Returns
        -------
        list of float
            ``y[n]`` of each convolver, in order.
        """
        convs = self.convolvers
        c0 = convs[0]
        b, c = c0._b, c0._n_ch
        hist = c0._hist
        i = c0._n % b
        a = (b + i) * c
        hist[a:a + c] = x
        w = c0._windows[i]
        if _VECDOT is None:
            ys = [float(cv._hrev.dot(w)) + cv._ytail[i] for cv in convs]
        else:
            ys = (_VECDOT(self._heads, w) + self._ytails[i]).tolist()
        for cv in convs:
            cv._n += 1
        if i == b - 1:  # the block is complete: the tails' turn, then it becomes the previous
            blk = hist[b * c:].reshape(b, c)
            for k, cv in enumerate(convs):
                if cv._tail is not None:
                    y = cv._tail._process(blk)
                    self._ytails[:, k] = y
                    cv._ytail = y.tolist()
            hist[:b * c] = hist[b * c:]
        return ys
