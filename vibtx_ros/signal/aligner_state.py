# SPDX-License-Identifier: Apache-2.0
"""
The streaming aligner's settings, buffers and counters, and what a caller may read of them.

:class:`AlignerState` is the base of :class:`~vibtx_ros.signal.stream_aligner.StreamAligner`
(whose docstring has the parameters): the settings that may change while streaming, the
per-channel sample buffers and running interval medians, the counters
(:class:`~vibtx_ros.signal.cleaning.AlignStats`), the events (:class:`AlignEvent`) and the
clean reset. The rules that push samples into the buffers and pop grid rows out of them
are :mod:`~vibtx_ros.signal.stream_aligner`'s.

Times are in s, rates in Hz.
"""

from __future__ import annotations

import copy
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

from vibtx_ros.errors import SignalError
from vibtx_ros.signal.alignment import (
    GRID_TOL,
    MAX_INPUT_RATE_HZ,
    ON_SILENT,
    check_positive,
    check_rate,
    floor_index,
)
from vibtx_ros.signal.cleaning import AlignStats, ChannelStats

__all__ = ['MIN_INTERVALS', 'N_INTERVALS', 'AlignEvent', 'AlignerState']

N_INTERVALS = 16     # intervals in the running median of the nominal sample interval
MIN_INTERVALS = 4    # intervals needed before gaps are classified against the median


def _median(x) -> float:
    """Median of a short sequence (mean of the middle two for an even count)."""
    v = sorted(x)
    m = len(v) // 2
    return float(v[m]) if len(v) % 2 else (v[m - 1] + v[m]) / 2


@dataclass(frozen=True)
class AlignEvent:
    """
    Something the caller should know about the stream.

    Attributes
    ----------
    kind : str
        ``'start'`` (grid (re)started at ``stamp_s`` = t0), ``'reset'``,
        ``'silent'`` (a channel lacked data when its latency expired),
        ``'recovered'`` (a silent channel covers the grid again) or ``'waiting'``
        (a channel never sent data; the stream cannot start).
    stamp_s : float
        Stamp the event refers to, s.
    channel : int or None
        Channel concerned, if one.
    reason : str
        Human-readable explanation.
    """

    kind: str
    stamp_s: float
    channel: int | None
    reason: str

    def __str__(self) -> str:
        return f'{self.kind} at t={self.stamp_s:.6f} s: {self.reason}'


class AlignerState:
    """
    The state of a :class:`~vibtx_ros.signal.stream_aligner.StreamAligner` (its base).

    The parameters are the aligner's. Not used alone: it holds no rule to push a sample
    or pop a row.
    """

    def __init__(self, n_channels: int, fs: float, *, max_latency_s: float,
                 max_gap_s: float, on_silent: str = 'stop', gap_factor: float = 1.5,
                 max_input_rate_hz: float = MAX_INPUT_RATE_HZ.default,
                 buffer_cap: int | None = None,
                 names: Sequence[str] | None = None, max_events: int = 256):
        n = int(n_channels)
        if n < 1:
            raise SignalError(f'n_channels={n_channels!r} must be >= 1')
        self.n_channels = n
        self.fs = check_rate(fs)
        rate = float(max_input_rate_hz)
        if not (math.isfinite(rate) and rate > 0):
            raise SignalError(f'max_input_rate_hz={max_input_rate_hz!r} must be positive')
        self._cap_given = None if buffer_cap is None else int(buffer_cap)
        if self._cap_given is not None and self._cap_given < 2:
            raise SignalError(f'buffer_cap={buffer_cap!r} must be >= 2')
        self._max_latency_s = math.nan
        self.max_input_rate_hz = rate
        self.max_latency_s = max_latency_s
        self.max_gap_s = max_gap_s
        self.on_silent = on_silent
        self.gap_factor = float(gap_factor)
        if not self.gap_factor > 1.0:
            raise SignalError(f'gap_factor={gap_factor!r} must be > 1')
        if names is None:
            names = [f'channel {c}' for c in range(n)]
        self.names = tuple(str(x) for x in names)
        if len(self.names) != n:
            raise SignalError(f'{len(self.names)} names given for {n} channels')
        self._tol_s = GRID_TOL / self.fs
        self._stats = AlignStats(channels=[ChannelStats() for _ in range(n)])
        self._events: deque[AlignEvent] = deque(maxlen=int(max_events))
        self._clear()

    # -- settings (may be changed while streaming) -------------------------------------
    @property
    def max_latency_s(self) -> float:
        """Longest wait for a channel before it counts as silent, s."""
        return self._max_latency_s

    @max_latency_s.setter
    def max_latency_s(self, value: float):
        self._max_latency_s = check_positive('max_latency_s', value)
        self._update_cap()

    @property
    def max_input_rate_hz(self) -> float:
        """Highest expected rate of any channel, Hz (sets :attr:`buffer_cap`)."""
        return self._max_input_rate_hz

    @max_input_rate_hz.setter
    def max_input_rate_hz(self, value: float):
        self._max_input_rate_hz = float(value)
        self._update_cap()

    @property
    def max_gap_s(self) -> float:
        """Longest gap bridged by interpolation, s."""
        return self._max_gap_s

    @max_gap_s.setter
    def max_gap_s(self, value: float):
        self._max_gap_s = check_positive('max_gap_s', value, allow_zero=True)

    @property
    def on_silent(self) -> str:
        """Policy for silent channels: ``'stop'``, ``'hold'`` or ``'zero'``."""
        return self._on_silent

    @on_silent.setter
    def on_silent(self, value: str):
        if value not in ON_SILENT:
            raise SignalError(f'on_silent={value!r} must be one of {ON_SILENT}')
        self._on_silent = value

    @property
    def buffer_cap(self) -> int:
        """Hard cap on samples buffered per channel (follows ``max_latency_s``)."""
        return self._cap

    def _update_cap(self) -> None:
        # Kept up to date by the setters of what it depends on: read on every push.
        if self._cap_given is not None:
            self._cap = self._cap_given
        elif math.isfinite(self._max_latency_s):
            self._cap = math.ceil(2.0 * self._max_latency_s * self._max_input_rate_hz) + 8

    # -- state ------------------------------------------------------------------------
    def _clear(self):
        n = self.n_channels
        self._s: list[list[float]] = [[] for _ in range(n)]
        self._v: list[list[float]] = [[] for _ in range(n)]
        self._seen: list[float | None] = [None] * n
        self._intervals = [deque(maxlen=N_INTERVALS) for _ in range(n)]
        self._sorted_iv: list[list[float]] = [[] for _ in range(n)]  # the same, sorted
        self._nom: list[float | None] = [None] * n
        self._n_next: int | None = None
        self._n_last: int | None = None
        self._late_s = -math.inf  # stamp up to which a sample is late (the last row's)
        self._broken = False
        self._broken_by: set[int] = set()
        self._silent = [False] * n
        self._waiting_reported = False

    def _event(self, kind: str, stamp: float, channel: int | None, reason: str):
        if len(self._events) == self._events.maxlen:
            self._stats.events_dropped += 1
        self._events.append(AlignEvent(kind, float(stamp), channel, reason))

    def reset(self, reason: str = 'reset requested', stamp_s: float = math.nan,
              channel: int | None = None):
        """
        Clear every buffer and restart the grid (counted, reported as an event).

        Parameters
        ----------
        reason : str
            Why; stored in the ``'reset'`` event.
        stamp_s : float
            Stamp the reset refers to, s.
        channel : int, optional
            Channel that caused it.
        """
        lost = self._complete_rows()
        if lost:
            self._stats.rows_discarded += lost
            reason = f'{reason} ({lost} complete rows not popped, discarded)'
        self._clear()
        self._stats.resets += 1
        self._event('reset', stamp_s, channel, reason)

    def _complete_rows(self) -> int:
        """Rows every channel covers that have not been popped yet."""
        if self._n_next is None or self._broken or not all(self._s):
            return 0
        n_all = min(floor_index(s[-1], self.fs) for s in self._s)
        return max(0, n_all - self._n_next + 1)

    @property
    def started(self) -> bool:
        """Whether the grid has started (t0 chosen) since the last reset."""
        return self._n_next is not None

    @property
    def broken(self) -> bool:
        """Whether a silent channel has stopped the stream (``on_silent='stop'``)."""
        return self._broken

    @property
    def stopped_by(self) -> list[int]:
        """Channels whose silence stopped the stream (empty unless :attr:`broken`)."""
        return sorted(self._broken_by) if self._broken else []

    def newest_stamps(self) -> list[float | None]:
        """Newest in-order finite stamp of each channel since the last reset, s (None: none)."""
        return list(self._seen)

    def empty_channels(self) -> list[int]:
        """Channels with no buffered sample (before the start: the grid waits for them)."""
        return [c for c, s in enumerate(self._s) if not s]

    @property
    def next_stamp_s(self) -> float | None:
        """Stamp of the next grid row to be emitted, s (None before the start)."""
        return None if self._n_next is None else self._n_next / self.fs

    @property
    def stats(self) -> AlignStats:
        """A snapshot of the counters."""
        out = copy.deepcopy(self._stats)
        for c, st in enumerate(out.channels):
            nom = self._nominal(c)
            st.nominal_interval_s = math.nan if nom is None else nom
        return out

    def events(self, clear: bool = True) -> list[AlignEvent]:
        """
        Return the events since the last call (oldest first).

        Parameters
        ----------
        clear : bool
            Empty the list after reading it.
        """
        out = list(self._events)
        if clear:
            self._events.clear()
        return out

    def buffer_lengths(self) -> list[int]:
        """Return the number of samples buffered per channel."""
        return [len(s) for s in self._s]

    def silent_channels(self, now_stamp_s: float) -> list[int]:
        """
        Channels with no sample newer than ``now_stamp_s - max_latency_s``.

        Parameters
        ----------
        now_stamp_s : float
            Current time on the stamps' clock, s.
        """
        limit = float(now_stamp_s) - self.max_latency_s
        return [c for c, s in enumerate(self._seen) if s is None or s < limit]

    def _nominal(self, c: int) -> float | None:
        return self._nom[c]

    def _add_intervals(self, c: int, d) -> None:
        iv = self._intervals[c]
        iv.extend(d)
        self._sorted_iv[c] = sorted(iv)
        self._nom[c] = _median(iv) if len(iv) >= MIN_INTERVALS else None

    def _channel(self, channel) -> int:
        c = int(channel)
        if not 0 <= c < self.n_channels:
            raise SignalError(f'channel {channel!r} out of range 0..{self.n_channels - 1}')
        return c
