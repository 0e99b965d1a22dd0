# SPDX-License-Identifier: Apache-2.0
"""
Streaming alignment of stamped samples on a uniform grid: the predictor's aligner.

:class:`StreamAligner` takes samples per channel as they arrive (:meth:`~StreamAligner.push`)
and emits the grid rows whose inputs are known (:meth:`~StreamAligner.pop_ready`), on the
lattice and by the interpolation rule of :mod:`~vibtx_ros.signal.alignment`, counting bad
input under the names the offline cleaning uses (:mod:`~vibtx_ros.signal.cleaning`). Its
settings, buffers and counters are :class:`~vibtx_ros.signal.aligner_state.AlignerState`'s.

Times are in s, rates in Hz. Nothing here reads a clock: the caller passes
``now_stamp_s``.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right, insort

import numpy as np

from vibtx_ros.errors import SignalError
from vibtx_ros.signal.aligner_state import MIN_INTERVALS, AlignerState
from vibtx_ros.signal.alignment import ceil_index, floor_index, on_grid_interp, value_at
from vibtx_ros.signal.cleaning import MAX_VALUE

__all__ = ['StreamAligner']

SCALAR_ROWS = 16     # rows up to which StreamAligner.pop_ready interpolates in Python floats


class StreamAligner(AlignerState):
    """
    Streaming alignment of stamped samples on a uniform grid.

    Samples are pushed per channel as they arrive; :meth:`pop_ready` returns the
    grid rows whose inputs are known. Row ``t_k`` is emitted once every channel
    has a sample at or after ``t_k`` (then it is interpolated), or once
    ``now_stamp_s - t_k >= max_latency_s`` while at least one channel has data past
    it: the others are then *silent* and ``on_silent`` decides:

    * ``'stop'`` (default): the row is not emitted and the stream is stopped
      (:attr:`broken`) until the silent channel sends again, which resets it.
      A row that silently ignores an input is never published.
    * ``'hold'``: the silent channel holds its last value (0 if it never had one).
    * ``'zero'``: the silent channel contributes 0.

    Parameters
    ----------
    n_channels : int
        Number of channels, indexed ``0 .. n_channels - 1``.
    fs : float
        Grid rate, Hz.
    max_latency_s : float
        Longest wait for a channel before it counts as silent, s. Also the
        tolerated backwards step of a channel's stamps (larger steps reset).
        Must exceed the slowest channel's sample interval plus transport delay.
    max_gap_s : float
        Longest gap bridged by interpolation, s; longer gaps reset the stream.
    on_silent : {'stop', 'hold', 'zero'}
        Policy for silent channels.
    gap_factor : float
        An interval longer than ``gap_factor`` times the running median interval
        of the channel (last 16) is a gap. While the median is not known (fewer
        than 4 intervals since a reset) only intervals longer than
        ``max(max_gap_s, max_latency_s)`` count, as long gaps.
    max_input_rate_hz : float
        Highest expected rate of any channel, Hz; sets the buffer cap. Default the
        predictor's setting
        (:data:`~vibtx_ros.signal.alignment.MAX_INPUT_RATE_HZ`).
    buffer_cap : int, optional
        Hard cap on samples buffered per channel. Default
        ``ceil(2 * max_latency_s * max_input_rate_hz) + 8``.
    names : sequence of str, optional
        Channel names used in event messages.
    max_events : int
        Events kept until :meth:`events` is called (older ones are dropped and
        counted in ``stats.events_dropped``).

    Notes
    -----
    Memory is bounded: each channel keeps only the samples from the one just
    before the next grid row onwards (before the stream starts: the last
    ``max_latency_s``), and never more than :attr:`buffer_cap`; samples beyond
    the cap are dropped and counted (``overflow``).

    A *clean reset* (on a long gap, a backwards jump larger than
    ``max_latency_s`` or the return of a channel that stopped the stream) clears
    every buffer and restarts the grid once all channels have data again; it is
    counted in ``stats.resets`` and reported as an event with its reason. The
    sample that caused it is kept as the first of the new stream.
    """

    # -- input ------------------------------------------------------------------------
    def _classify_interval(self, c: int, d: float) -> str:
        """Return ``'ok'``, ``'gap'`` or ``'long'`` for an in-order interval ``d`` (s)."""
        nom = self._nom[c]
        if nom is None:
            return 'long' if d > max(self._max_gap_s, self._max_latency_s) else 'ok'
        if d > self.gap_factor * nom:
            return 'long' if d > self._max_gap_s else 'gap'
        return 'ok'

    def push(self, channel: int, stamp_s: float, value: float) -> None:
        """
        Add one sample.

        Parameters
        ----------
        channel : int
            Channel index.
        stamp_s : float
            Sample stamp, s.
        value : float
            Sample value (channel units).
        """
        c = self._channel(channel)
        self._push(c, float(stamp_s), float(value))

    def push_unless_reset(self, channel: int, stamp_s: float, value: float) -> bool:
        """
        Add one sample unless it would reset the stream; then leave everything as it is.

        :meth:`would_reset` and :meth:`push` in one call (the per-sample hot path of
        the predictor): ``False`` means the caller pops the old stream's rows first
        and then calls :meth:`push` with the same sample.

        Parameters
        ----------
        channel : int
            Channel index.
        stamp_s : float
            Sample stamp, s.
        value : float
            Sample value (channel units).

        Returns
        -------
        bool
            Whether the sample was taken (counted as :meth:`push` counts it).
        """
        c = channel
        if type(c) is not int or not 0 <= c < self.n_channels:  # noqa: E721 - the hot path
            c = self._channel(channel)
        t, v = float(stamp_s), float(value)
        if not (-MAX_VALUE <= v <= MAX_VALUE and math.isfinite(t)):
            self._push(c, t, v)  # counted as non-finite: never resets
            return True
        # _cause inlined (the same rules, the same order)
        seen = self._seen[c]
        kind = None
        if seen is not None:
            if t < seen - self._max_latency_s:
                return False
            if t > seen:
                d = t - seen
                nom = self._nom[c]
                if nom is None:
                    if d > max(self._max_gap_s, self._max_latency_s):
                        return False
                    kind = 'ok'
                elif d > self.gap_factor * nom:
                    if d > self._max_gap_s:
                        return False
                    kind = 'gap'
                else:
                    kind = 'ok'
        if self._broken and c in self._broken_by:
            return False
        self._stats.channels[c].received += 1
        self._accept(c, t, v, seen, kind)
        return True

    def _cause(self, c: int, t: float) -> tuple[str | None, str | None]:
        """
        Why a finite sample ``t`` of channel ``c`` would reset the stream, and its interval.

        Returns ``(cause, kind)``: ``cause`` is ``'backwards'``, ``'long_gap'``,
        ``'returns'`` or None (it won't); ``kind`` the :meth:`_classify_interval` of the
        step from the channel's newest stamp when the sample is newer (else None).
        """
        seen = self._seen[c]
        kind = None
        if seen is not None:
            if t < seen - self._max_latency_s:
                return 'backwards', None
            if t > seen:
                kind = self._classify_interval(c, t - seen)
                if kind == 'long':
                    return 'long_gap', kind
        if self._broken and c in self._broken_by:
            return 'returns', kind
        return None, kind

    def _reset_cause(self, c: int, t: float) -> str | None:
        """Why a finite sample ``t`` of channel ``c`` would reset the stream (None: it won't)."""
        return self._cause(c, t)[0]

    def would_reset(self, channel: int, stamp_s: float, value: float = 0.0) -> bool:
        """
        Whether :meth:`push` of this sample would reset the stream (pop the rows first).

        The arguments are those of :meth:`push`; a sample :meth:`push` would drop
        (non-finite) never resets.
        """
        t = float(stamp_s)
        if not (math.isfinite(t) and -MAX_VALUE <= float(value) <= MAX_VALUE):
            return False
        return self._reset_cause(self._channel(channel), t) is not None

    def _push(self, c: int, t: float, v: float) -> None:
        st = self._stats.channels[c]
        st.received += 1
        if not (math.isfinite(t) and -MAX_VALUE <= v <= MAX_VALUE):
            st.nonfinite += 1
            return
        name = self.names[c]
        seen = self._seen[c]
        cause, kind = self._cause(c, t)
        if cause == 'backwards':
            st.backwards += 1
            self.reset(f'{name}: stamp went back {seen - t:.6g} s (from {seen:.6f} to '
                       f'{t:.6f} s), more than max_latency_s={self.max_latency_s:g}', t, c)
            seen = None
        elif cause == 'long_gap':
            st.long_gaps += 1
            self.reset(f'{name}: gap of {t - seen:.6g} s (from {seen:.6f} to {t:.6f} s) '
                       f'exceeds max_gap_s={self.max_gap_s:g}', t, c)
            seen = None
        elif cause == 'returns':
            self.reset(f'{name}: sends again after going silent; stream restarted', t, c)
            seen = None
        self._accept(c, t, v, seen, kind)

    def _accept(self, c: int, t: float, v: float, seen: float | None,
                kind: str | None) -> None:
        """
        Take a finite sample that does not reset the stream (any more): count and buffer it.

        ``seen`` is the channel's newest stamp (None after a reset), ``kind`` the class
        of the interval from it (:meth:`_cause`, taken with the same state).
        """
        st = self._stats.channels[c]
        if seen is None or t > seen:
            if seen is not None:
                if kind == 'gap':
                    st.gaps += 1
                iv, o = self._intervals[c], self._sorted_iv[c]
                d = t - seen
                full = len(iv) == iv.maxlen
                if full and iv[0] == d:  # the interval leaving is the one arriving (a steady
                    iv.append(d)         # clock): o and its median stay as they are
                else:
                    if full:  # the oldest leaves the window
                        del o[bisect_left(o, iv[0])]
                    iv.append(d)
                    insort(o, d)  # o stays sorted(iv): _median's, without a sort per sample
                    if len(o) >= MIN_INTERVALS:
                        m = len(o) // 2
                        self._nom[c] = float(o[m]) if len(o) % 2 else (o[m - 1] + o[m]) / 2
                    else:
                        self._nom[c] = None
            self._seen[c] = t
        if t <= self._late_s:
            st.late += 1
            return
        if self._broken:
            st.discarded += 1
            return
        s, vals = self._s[c], self._v[c]
        if s and t <= s[-1]:
            i = bisect_left(s, t)
            if s[i] == t:
                st.duplicates += 1
                return
        else:
            i = len(s)
        if len(s) >= self._cap:
            self._prune(c)
            i = bisect_left(s, t)
            if len(s) >= self._cap:
                st.overflow += 1
                return
        if i < len(s):
            st.reordered += 1
            s.insert(i, t)
            vals.insert(i, v)
        else:
            s.append(t)
            vals.append(v)
        st.accepted += 1
        if self._n_next is None and not all(self._s):
            self._prune(c)

    def _row_on_grid(self, n: int) -> list[float] | None:
        """
        Row ``n`` when every channel's newest sample is on it (and no channel is silent).

        Then that row, and no later one, is ready, and :func:`on_grid_interp` gives it
        exactly those samples' values: taken directly, without per-channel arrays.
        None otherwise (the general path decides).
        """
        if True in self._silent:
            return None
        t, tol = n / self.fs, self._tol_s
        lo = t - tol
        row = []
        for s, v in zip(self._s, self._v):  # noqa: B905 - one list of each per channel
            if not s or abs(t - s[-1]) > tol or (len(s) > 1 and s[-2] >= lo):
                return None
            row.append(v[-1])
        return row

    def _prune(self, c: int) -> None:
        """Drop samples no future grid row needs."""
        s = self._s[c]
        if not s:
            return
        if self._n_next is None:
            horizon = s[-1] - self.max_latency_s
        else:
            horizon = self._n_next / self.fs
        k = bisect_right(s, horizon) - 1
        if k > 0:
            del s[:k]
            del self._v[c][:k]

    # -- output -----------------------------------------------------------------------
    def _try_start(self, now: float) -> bool:
        present = [c for c in range(self.n_channels) if self._s[c]]
        if not present:
            return False
        t_start = max(self._s[c][0] for c in present)
        if len(present) < self.n_channels:
            if now - t_start < self.max_latency_s:
                return False
            missing = [c for c in range(self.n_channels) if not self._s[c]]
            if self.on_silent == 'stop':
                if not self._waiting_reported:
                    for c in missing:
                        self._event('waiting', t_start, c, f'{self.names[c]} has sent no data '
                                    f'within max_latency_s={self.max_latency_s:g}; waiting '
                                    "(on_silent='stop')")
                    self._waiting_reported = True
                return False
        self._n_next = ceil_index(t_start, self.fs)
        self._event('start', self._n_next / self.fs, None,
                    f'grid started at t0={self._n_next / self.fs:.6f} s, fs={self.fs:g} Hz')
        for c in range(self.n_channels):
            self._prune(c)
        return True

    def _fill(self, c: int) -> float:
        if self.on_silent == 'hold' and self._v[c]:
            return self._v[c][-1]
        return 0.0

    def pop_ready(self, now_stamp_s: float) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the grid rows that can be emitted now.

        Parameters
        ----------
        now_stamp_s : float
            Current time on the stamps' clock, s (decides when latency expires).

        Returns
        -------
        t_grid : numpy.ndarray
            Row stamps, s, ``(k,)``, increasing, continuing the previous call.
        X : numpy.ndarray
            Values, ``(k, n_channels)``, all finite.
        """
        ts, rows = self.pop_rows(now_stamp_s)
        if not ts:
            return self._empty()
        return np.array(ts), np.array(rows)

    def pop_rows(self, now_stamp_s: float) -> tuple[list[float], list[list[float]]]:
        """
        Return the grid rows that can be emitted now, as Python floats (the per-row hot path).

        :meth:`pop_ready`'s rows, the same values, as lists: a poll that brings one row
        costs no numpy array.

        Returns
        -------
        t_grid : list of float
            Row stamps, s.
        X : list of list of float
            One row of ``n_channels`` values per stamp.
        """
        now = float(now_stamp_s)
        if math.isnan(now):
            raise SignalError('pop_ready: now_stamp_s is NaN')
        if self._broken or (self._n_next is None and not self._try_start(now)):
            return [], []
        fs = self.fs
        n0 = self._n_next
        row = self._row_on_grid(n0)  # the real-time case: every channel's newest sample
        if row is not None:          # is on the next row, so it alone is ready (no fill)
            # _emitted(n0, 1): every channel keeps its newest sample alone (the one on
            # row n0, before the next row's stamp: what _prune's bisect keeps)
            self._n_last, self._n_next = n0, n0 + 1
            self._late_s = n0 / fs + self._tol_s
            self._stats.rows += 1
            for s, v in zip(self._s, self._v):  # noqa: B905 - one list of each per channel
                if len(s) > 1:
                    del s[:-1]
                    del v[:-1]
            return [n0 / fs], [row]
        n_cov = [floor_index(s[-1], fs) if s else None for s in self._s]
        known = [n for n in n_cov if n is not None]
        n_all = min(n_cov) if len(known) == self.n_channels else n0 - 1
        n_end = max(n0 - 1, n_all)
        if math.isfinite(now):
            n_lat = floor_index(now - self.max_latency_s, fs)
        else:
            n_lat = n0 - 1 if now < 0 else max(known, default=n0 - 1)
        n_force = min(n_lat, max(known)) if known else n0 - 1
        if n_force > n_end:
            silent = [c for c in range(self.n_channels)
                      if n_cov[c] is None or n_cov[c] <= n_end]
            if self.on_silent == 'stop':
                t_row = (n_end + 1) / fs
                self._broken = True
                self._broken_by = set(silent)
                self._stats.breaks += 1
                for c in silent:
                    self._event('silent', t_row, c, f'{self.names[c]} has no data for grid '
                                f'row t={t_row:.6f} s after max_latency_s='
                                f'{self.max_latency_s:g}; stream stopped '
                                "(on_silent='stop')")
            else:
                n_end = n_force
        if n_end < n0:
            return [], []
        ts = [n / fs for n in range(n0, n_end + 1)]
        tol = self._tol_s
        if len(ts) <= SCALAR_ROWS and not any(self._silent) and all(
                n is not None and n_end <= n and ts[0] >= s[0] - tol
                for s, n in zip(self._s, n_cov, strict=True)):
            # The streaming case: a few rows, no channel filled (each has data from the first
            # row to the last). Their values in plain floats (value_at: the operations of
            # on_grid_interp, the same bits) without numpy's fixed cost per tiny array.
            chans = list(zip(self._s, self._v, strict=True))
            X = [[value_at(s, v, x, tol) for s, v in chans] for x in ts]
        else:
            cols = np.empty((len(ts), self.n_channels))
            for c in range(self.n_channels):
                cols[:, c] = self._column(c, n0, n_end, n_cov[c])
            X = cols.tolist()
        self._emitted(n0, len(ts))
        return ts, X

    def _empty(self) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(0), np.zeros((0, self.n_channels))

    def _emitted(self, n0: int, k: int) -> None:
        """Rows ``n0 .. n0 + k - 1`` have left: move the grid on, drop what they needed."""
        n_end = n0 + k - 1
        self._n_last, self._n_next = n_end, n_end + 1
        self._late_s = n_end / self.fs + self._tol_s  # a sample at or before it is late
        self._stats.rows += k
        horizon = self._n_next / self.fs  # _prune's, inlined
        for s, v in zip(self._s, self._v):  # noqa: B905 - one list of each per channel
            if s:
                j = bisect_right(s, horizon) - 1
                if j > 0:
                    del s[:j]
                    del v[:j]

    def _column(self, c: int, n0: int, n_end: int, n_cov: int | None) -> np.ndarray:
        """Channel ``c`` on rows ``n0 .. n_end``: interpolated, filled where it has no data."""
        idx = np.arange(n0, n_end + 1)
        t = idx / self.fs
        s = np.asarray(self._s[c])
        col = on_grid_interp(t, s, self._v[c], self._tol_s) if s.size else np.zeros(t.size)
        fill = idx > n_cov if n_cov is not None else np.ones(t.size, bool)
        if s.size:
            fill |= t < s[0] - self._tol_s   # channel joined after the start
        if fill.any():
            col[fill] = self._fill(c)
            self._stats.channels[c].silent_rows += int(fill.sum())
            if not self._silent[c]:
                self._silent[c] = True
                t_row = float(t[np.argmax(fill)])
                self._event('silent', t_row, c, f'{self.names[c]} has no data for grid '
                            f'row t={t_row:.6f} s after max_latency_s='
                            f'{self.max_latency_s:g}; filled '
                            f'(on_silent={self.on_silent!r})')
        if self._silent[c] and not fill[-1]:
            self._silent[c] = False
            self._event('recovered', float(t[-1]), c, f'{self.names[c]} covers the grid '
                        'again')
        return col
