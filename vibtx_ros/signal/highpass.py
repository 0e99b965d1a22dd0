# SPDX-License-Identifier: Apache-2.0
r"""
The one DC blocker: gravity, bias and tilt out of every measured channel.

Accelerometers report gravity (REP 145: +9.81 m/s^2 on z when level), a
bias and, when the machine tilts, a slowly changing share of gravity; load
pins report the implement's static weight. None of that is vibration, and
fed to the model as it is it makes a start-up step (a 9.81 m/s^2 step
through the seat's resonance) and a DC offset in the prediction. The
predictor (node and ``vibtx predict``) and the analyzer (inputs and the
measured seat) put every channel through this filter, so the prediction and
what it is compared with see the same thing.

The filter subtracts a running estimate of the DC: the signal's mean over
the last :math:`T` (``window_s``, :data:`WINDOW_S` = 10 s), averaged once
more over :math:`T` (two moving averages of :math:`N = T f_s` samples, a
triangular window of :math:`2T`):

.. math:: y = x - A_N(A_N(x)),\qquad
          H(f) = 1 - D(f)^2,\quad
          D(f) = e^{-j\pi f (N - 1)/f_s}\,
                 \frac{\sin(\pi f N / f_s)}{N \sin(\pi f / f_s)}.

:math:`H(0) = 0` exactly, :math:`|H| = 1/\sqrt2` at :math:`f \approx 0.115/T`
(0.0115 Hz, the corner), and in the band the error is
:math:`|H(f) - 1| = |D(f)|^2 \le 1/(N \sin(\pi f/f_s))^2 \approx 1/(\pi f T)^2`:
at most 0.41 % near 0.5 Hz, 0.10 % near 1 Hz and 0.025 % near 2 Hz, in
magnitude and in phase (at most 0.23, 0.06 and 0.015 degrees;
:func:`response`), and exactly 0 at 0.5, 1 and 2 Hz themselves (whole
periods in T). a_w of a sine moves by as much: 0 at 0.5, 1 and 2 Hz, at most
0.41 % in between, far inside the decibel-sized tolerances ISO 8041 gives
the weighting. A Butterworth high-pass with the same 0.5 Hz magnitude error has
a corner near 0.1 Hz and a phase lead of 16 degrees at 0.5 Hz and 4 degrees
at 2 Hz: a 7 % r.m.s. difference between its prediction and the seat's own
acceleration on an ISO 8608 road, against 0.05 % here. The price is the
settling: the DC estimate needs :math:`2T` of history.

Both averages start from the channel's first sample, as if it had been
applied forever (the steady state for a constant, what
:func:`scipy.signal.lfilter_zi` scaled by that value gives an IIR filter),
so a constant -- gravity -- passes without any transient. What remains is
the first sample's dynamic part, which the DC estimate carries for exactly
:math:`2T` (:attr:`DCBlocker.settling_s`, 20 s) and no longer: the
predictor's settling window covers it. A window of 0 turns the filter off
(the identity), for inputs known to carry no DC.
"""

from __future__ import annotations

import math

import numpy as np

from vibtx_ros.errors import SignalError
from vibtx_ros.signal.shared_settings import DC_WINDOW_S, WINDOW_S

__all__ = ['DC_WINDOW_S', 'WINDOW_S', 'DCBlocker', 'highpass', 'response']

# WINDOW_S (the default averaging length T, s) and the DC blocker setting DC_WINDOW_S are
# defined in vibtx_ros.signal.shared_settings (without numpy, for the node's start).


def _length(fs: float, window_s: float) -> int:
    if not (math.isfinite(fs) and fs > 0):
        raise SignalError(f'DC blocker: sample rate {fs!r} Hz must be finite and > 0')
    why = DC_WINDOW_S.problem(window_s)
    if why:
        raise SignalError(f'DC blocker window {window_s!r} s {why} (0: off)')
    return int(round(window_s * fs))


def response(f_hz, fs: float, window_s: float = WINDOW_S) -> np.ndarray:
    """
    Frequency response of the DC blocker at ``f_hz`` (complex; 1 when off).

    Parameters
    ----------
    f_hz : array_like
        Frequencies, Hz (below ``fs / 2``).
    fs : float
        Sample rate, Hz.
    window_s : float
        Averaging length T, s (0: off).
    """
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    n = _length(float(fs), float(window_s))
    if n <= 1:
        return np.ones(f.shape, dtype=complex) if n == 0 else np.zeros(f.shape, dtype=complex)
    x = np.pi * f / fs
    with np.errstate(invalid='ignore', divide='ignore'):
        ratio = np.where(x == 0, 1.0, np.sin(n * x) / (n * np.sin(np.where(x == 0, 1.0, x))))
    d = np.exp(-1j * x * (n - 1)) * ratio
    return 1.0 - d * d


class DCBlocker:
    """
    Streaming DC blocker over the columns of a signal on a uniform grid.

    Parameters
    ----------
    fs : float
        Sample rate, Hz.
    n_channels : int
        Columns.
    window_s : float
        Averaging length T, s; 0 passes the signal unchanged.

    Notes
    -----
    Memory is two buffers of :math:`N` rows. :meth:`process` in any chunking
    gives the values of one call over the whole signal (to rounding: each
    call sums its buffer afresh, so no error accumulates).
    """

    def __init__(self, fs: float, n_channels: int, window_s: float = WINDOW_S):
        self.fs = float(fs)
        self.window_s = float(window_s)
        self.n = _length(self.fs, self.window_s)
        self.n_channels = int(n_channels)
        self._bufs: list[np.ndarray] | None = None
        self._blk: tuple | None = None  # the block being filtered row by row (row())

    @property
    def active(self) -> bool:
        """Whether the filter does anything (window > 0)."""
        return self.n > 0

    @property
    def started(self) -> bool:
        """Whether the state was set from a first sample."""
        return self._bufs is not None

    @property
    def settling_s(self) -> float:
        """History the DC estimate needs, ``2 N / fs``, s: then no trace of the start remains."""
        return 2 * self.n / self.fs

    def reset(self) -> None:
        """Forget the state: the next sample starts it again."""
        self._bufs = None
        self._blk = None

    def _average(self, k: int, X: np.ndarray) -> np.ndarray:
        buf = self._bufs[k]
        m, n = X.shape[0], self.n
        out_going = np.concatenate([buf, X[:max(0, m - n)]])[:m]  # the rows leaving the window
        mean = (buf.sum(axis=0) + np.cumsum(X - out_going, axis=0)) / n
        self._bufs[k] = np.concatenate([buf, X])[-n:]
        return mean

    def process(self, X) -> np.ndarray:
        """
        Filter rows of ``X``, ``(n, n_channels)``; returns the same shape (float).

        Raises
        ------
        SignalError
            For the wrong number of columns.
        """
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.n_channels:
            raise SignalError(f'DC blocker: rows of shape {X.shape}, expected (n, '
                              f'{self.n_channels})')
        if not self.active or X.shape[0] == 0:
            return X.copy()
        if self._bufs is None:
            self._bufs = [np.repeat(X[:1], self.n, axis=0) for _ in range(2)]
        return X - self._average(1, self._average(0, X))

    def row(self, x) -> list[float]:
        """
        Filter one row (``n_channels`` finite values, unchecked: the per-row hot path).

        A list of Python floats is taken as it is. The rows since the last
        :meth:`close_block` form a block, filtered row by row with running sums that
        give exactly what :meth:`process` of that block gives (the same float operations
        in the same order, per channel in Python floats: the same bits): O(n_channels)
        per row, and the window's sums are taken afresh at each block, so no error
        accumulates.

        Returns
        -------
        list of float
            The filtered row.
        """
        xs = x if type(x) is list else [float(v) for v in x]  # noqa: E721 - the hot path
        if not self.active:
            return list(xs)
        if self._bufs is None:
            self._bufs = [np.repeat(np.array(xs)[None], self.n, axis=0) for _ in range(2)]
        blk = self._blk
        if blk is None:  # a new block: the window sums as process() takes them
            blk = self._blk = ([], [], [_window_sum(b) for b in self._bufs],
                               [[0.0] * self.n_channels, [0.0] * self.n_channels], {})
        rows, means, sums, run, leaving = blk
        i, n = len(rows), self.n
        rows.append(xs)
        if i < n:  # the window's rows leaving (_leaving, its cache looked up once)
            w0, w1 = leaving.get(0), leaving.get(1)
            out0 = w0[i] if w0 is not None and i < len(w0) else self._leaving(leaving, 0, i)
            out1 = w1[i] if w1 is not None and i < len(w1) else self._leaving(leaving, 1, i)
        else:
            out0, out1 = rows[i - n], means[i - n]
        # Per channel, in process()'s order: the first average's running sum and mean,
        # the second's running sum, the row minus the second mean (one loop of floats).
        s0, s1, r0, r1 = sums[0], sums[1], run[0], run[1]
        m0 = []
        y = []
        for c, a in enumerate(xs):
            r = r0[c] = r0[c] + (a - out0[c])
            m = (s0[c] + r) / n
            m0.append(m)
            q = r1[c] = r1[c] + (m - out1[c])
            y.append(a - (s1[c] + q) / n)
        means.append(m0)
        return y

    def _leaving(self, cache: dict, k: int, i: int) -> list[float]:
        """Row ``i`` of window ``k`` (the one leaving at row ``i`` of the block)."""
        rows = cache.get(k)
        if rows is None or i >= len(rows):  # 64 rows at a time as Python floats
            rows = cache[k] = self._bufs[k][:min(self.n, i + 64)].tolist()
        return rows[i]

    def close_block(self) -> None:
        """End the block of :meth:`row`: the rows enter the window as :meth:`process` does."""
        blk = self._blk
        self._blk = None
        if blk is None or not blk[0]:
            return
        n = self.n
        for k, new in enumerate(blk[:2]):
            self._bufs[k] = np.concatenate([self._bufs[k], np.array(new)])[-n:]


def _window_sum(buf: np.ndarray) -> list[float]:
    """
    Return ``buf.sum(axis=0)`` as Python floats, the same bits, in about half its time.

    numpy sums the rows of a C-ordered ``(N, c)`` array one after the other when ``c >= 2``
    (its inner loop runs over the ``c`` columns), as ``add.accumulate`` along axis 0 does,
    and the accumulation's loop costs less per row (the DC blocker's two windows of 5000
    rows at 500 Hz, 3 channels: about 160 -> 90 us each per block). One column (``c = 1``)
    is summed pairwise: its sum is taken as it is.
    """
    if buf.shape[1] < 2 or buf.shape[0] == 0:
        return buf.sum(axis=0).tolist()
    return np.add.accumulate(buf, axis=0)[-1].tolist()


def highpass(x, fs: float, window_s: float = WINDOW_S, *, start: str = 'first') -> np.ndarray:
    """
    DC-block a whole signal (1-D, or 2-D by columns).

    Parameters
    ----------
    x : array_like
        ``(n,)`` or ``(n, n_channels)``.
    fs : float
        Sample rate, Hz.
    window_s : float
        Averaging length T, s (0: off).
    start : {'first', 'mean'}
        The history the averages start from: the first sample (what the
        streaming :class:`DCBlocker` does, causal) or, offline, the record's
        mean, which leaves almost no start transient (the analyzer).

    Returns
    -------
    numpy.ndarray
        Same shape as ``x``.
    """
    if start not in ('first', 'mean'):
        raise SignalError(f"DC blocker start={start!r}: 'first' or 'mean'")
    a = np.asarray(x, dtype=float)
    X = a.reshape(a.shape[0], -1) if a.ndim else a.reshape(1, 1)
    blocker = DCBlocker(fs, X.shape[1], window_s)
    if start == 'mean' and blocker.active and X.shape[0]:
        blocker.process(np.mean(X, axis=0, keepdims=True))  # start the state at the mean
    return blocker.process(X).reshape(a.shape)
