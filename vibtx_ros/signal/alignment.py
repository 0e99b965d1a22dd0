# SPDX-License-Identifier: Apache-2.0
r"""
Stamped samples of several channels placed on one uniform time grid.

Inputs arrive as ``(stamp_s, value)`` samples, one stream per channel, at their
own (jittered) rates. Both the streaming :class:`StreamAligner` (predictor node)
and the offline :func:`align` (bag analyzer) resample them on the grid

.. math:: t_k = t_0 + k / f_s, \qquad t_0 = \lceil t_{start} f_s \rceil / f_s,

i.e. on the lattice of multiples of ``1/fs`` (s), starting at the first lattice
point where every channel has data. A channel's value at ``t_k`` is the linear
interpolation between its samples ``s_i <= t_k <= s_{i+1}``:

.. math:: x(t_k) = v_i + (v_{i+1} - v_i) \frac{t_k - s_i}{s_{i+1} - s_i}.

Bad input is counted per channel (:class:`ChannelStats`) and never enters the
output: non-finite samples are dropped, duplicated stamps collapsed (first kept),
out-of-order stamps sorted in. An inter-sample interval longer than
``gap_factor`` times the channel's nominal (median) interval is a *gap*; gaps up
to ``max_gap_s`` are bridged by the interpolation and counted, longer ones are
never bridged (streaming: clean reset; offline: rows marked invalid).

Offline, :func:`clean_samples` is the one place these rules are applied to a
recording (the analysis of bags and of live buffers, and :func:`align`): it
returns the kept samples with the same :class:`ChannelStats` counters the
streaming aligner keeps, so an analysis report and the predictor's diagnostics
count bad input under the same names.

Times are in s, rates in Hz. Nothing here reads a clock: the caller passes
``now_stamp_s``.
"""

from __future__ import annotations

import copy
import math
from bisect import bisect_left, bisect_right, insort
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from functools import cached_property

import numpy as np

from vibtx_ros.errors import SignalError
from vibtx_ros.settings import Setting

__all__ = ['MAX_BACK_STEPS', 'MAX_GAP_S', 'MAX_INPUT_RATE_HZ', 'MAX_LATENCY_S', 'MAX_VALUE',
           'ON_SILENT', 'SILENT_POLICY', 'AlignEvent', 'AlignStats', 'Aligned', 'ChannelStats',
           'Stream', 'StreamAligner', 'align', 'backwards_runs', 'clean_samples', 'grid']

ON_SILENT = ('stop', 'hold', 'zero')
"""What a silent channel does (:class:`StreamAligner`'s ``on_silent``)."""

# The alignment settings the predictor and the analysis expose (vibtx_ros.settings).
MAX_GAP_S = Setting('max_gap_s', 0.05,
                    'Longest stamp gap bridged by linear interpolation; longer gaps are never '
                    'bridged (streaming: the stream restarts; offline: the rows inside are '
                    'invalid)', 's', 0.0, 10.0, runtime=True, aliases=('max_gap',))
MAX_LATENCY_S = Setting('max_latency_s', 0.25,
                        'Longest wait for all inputs before an input counts as silent (also '
                        'the tolerated backwards step of its stamps)', 's', 0.001, 60.0,
                        runtime=True, aliases=('max_latency',))
SILENT_POLICY = Setting('on_silent', 'stop',
                        "What a silent input does: 'stop' (no prediction, ERROR diagnostic "
                        "naming it), 'hold' (its last value) or 'zero' (treated as zero)",
                        choices=ON_SILENT, runtime=True)
MAX_INPUT_RATE_HZ = Setting('max_input_rate_hz', 5000.0,
                            'Highest expected input rate: sizes the bounded aligner buffers '
                            '(2 x max_latency_s x max_input_rate_hz + 8 samples per input)',
                            'Hz', 1.0, 1e6)
MAX_VALUE = 1e100
"""Largest magnitude of a sample value kept (SI units): beyond it, as for NaN and inf, the
sample is dropped and counted as ``nonfinite`` (a convolution of it would overflow)."""
GRID_TOL = 1e-6      # fraction of a grid period within which a stamp is "on" a grid point
N_INTERVALS = 16     # intervals in the running median of the nominal sample interval
MIN_INTERVALS = 4    # intervals needed before gaps are classified against the median
SCALAR_ROWS = 16     # rows up to which StreamAligner.pop_ready interpolates in Python floats


def _median(x) -> float:
    """Median of a short sequence (mean of the middle two for an even count)."""
    v = sorted(x)
    m = len(v) // 2
    return float(v[m]) if len(v) % 2 else (v[m - 1] + v[m]) / 2


def _ceil_index(t: float, fs: float) -> int:
    """First grid index ``n`` with ``n / fs >= t`` (up to :data:`GRID_TOL`)."""
    return int(math.ceil(t * fs - GRID_TOL))


def _floor_index(t: float, fs: float) -> int:
    """Last grid index ``n`` with ``n / fs <= t`` (up to :data:`GRID_TOL`)."""
    return int(math.floor(t * fs + GRID_TOL))


@dataclass
class ChannelStats:
    """
    Counters of one input channel.

    Attributes
    ----------
    received : int
        Samples offered.
    accepted : int
        Samples kept for interpolation.
    nonfinite : int
        Dropped: NaN or infinite stamp, or a value that is NaN, infinite or beyond
        +-:data:`MAX_VALUE`.
    late : int
        Streaming: dropped, stamp at or before the last emitted grid row.
    reordered : int
        Stamps older than the previous one, sorted into place.
    duplicates : int
        Dropped: a sample with the same stamp was already kept.
    overflow : int
        Streaming: dropped because the buffer was at its hard cap.
    discarded : int
        Streaming: dropped while the stream was stopped by a silent channel.
    gaps : int
        Intervals longer than ``gap_factor`` nominal intervals but at most
        ``max_gap_s``: bridged by interpolation.
    long_gaps : int
        Intervals longer than ``max_gap_s`` (streaming: reset; offline: rows invalid).
    backwards : int
        Stamps going back by more than ``max_latency_s`` (streaming: reset) or
        backwards jumps of more than ``max_gap_s`` (offline, :func:`clean_samples`).
    backwards_dropped : int
        Offline: dropped, the samples of a backwards jump (until the stamps pass the
        newest one seen before it).
    silent_rows : int
        Grid rows emitted with this channel filled by the ``on_silent`` policy.
    nominal_interval_s : float
        Median sample interval, s (``nan`` until known).
    """

    received: int = 0
    accepted: int = 0
    nonfinite: int = 0
    late: int = 0
    reordered: int = 0
    duplicates: int = 0
    overflow: int = 0
    discarded: int = 0
    gaps: int = 0
    long_gaps: int = 0
    backwards: int = 0
    backwards_dropped: int = 0
    silent_rows: int = 0
    nominal_interval_s: float = math.nan

    @property
    def dropped(self) -> int:
        """Samples that did not enter the output, for any reason."""
        return (self.nonfinite + self.late + self.duplicates + self.overflow
                + self.discarded + self.backwards_dropped)


@dataclass
class AlignStats:
    """
    Counters of an alignment: per channel and for the stream.

    Attributes
    ----------
    channels : list of ChannelStats
        One entry per channel, in channel order.
    rows : int
        Grid rows emitted (offline: valid rows).
    resets : int
        Clean resets (buffers cleared, grid restarted).
    rows_discarded : int
        Complete grid rows not yet popped when a reset cleared them (pop before
        pushing a sample that resets the stream to get them).
    breaks : int
        Times a silent channel stopped the stream (``on_silent='stop'``).
    events_dropped : int
        Events discarded because the event list was full.
    """

    channels: list[ChannelStats] = field(default_factory=list)
    rows: int = 0
    resets: int = 0
    rows_discarded: int = 0
    breaks: int = 0
    events_dropped: int = 0

    def as_dict(self) -> dict:
        """Return the counters as plain nested dicts and lists."""
        return asdict(self)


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


@dataclass(frozen=True)
class Aligned:
    """
    One grid series: the result of :func:`grid` / :func:`align` (and of the analysis grid).

    The one shape of gridded streams, from the streams' cleaning statistics to the record
    of one bag the model updating reads (:func:`vibtx_ros.analysis.read_aligned`): a grid
    whose ``output`` names one of its streams is a record of a system's inputs (every
    other column, :attr:`inputs`) and its output (:attr:`y`).

    Attributes
    ----------
    t : numpy.ndarray
        Grid stamps, s, ``(k,)``.
    X : numpy.ndarray
        Channel values, ``(k, n_channels)``; ``nan`` where not valid.
    valid : numpy.ndarray of bool
        ``(k,)``: every channel was interpolated without crossing a long gap.
    column_valid : numpy.ndarray of bool
        ``(k, n_channels)``: the same per channel.
    stats : AlignStats
        Counters per channel (the cleaning statistics of its stream).
    fs : float
        Grid rate, Hz.
    columns : dict of str to list of int
        Column numbers of each named stream (topic); empty when the channels are not
        named (:func:`align`).
    output : str
        The stream of :attr:`columns` that is the output (the measured seat; one column);
        ``''``: none, every column is an input.
    source : str
        What the streams were read from (a bag's path, ``'live'``), for messages.
    topics : mapping of str to object
        Per topic, the message accounting of the reader that made the grid
        (:class:`vibtx_ros.analysis.grid.TopicCounts`); empty when not given.
    warnings : tuple of str
        Conditions the reader of the grid must know about.
    """

    t: np.ndarray
    X: np.ndarray
    valid: np.ndarray
    column_valid: np.ndarray
    stats: AlignStats
    fs: float
    columns: dict[str, list[int]] = field(default_factory=dict)
    output: str = ''
    source: str = ''
    topics: Mapping[str, object] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()

    @property
    def n(self) -> int:
        """Number of rows."""
        return int(self.t.size)

    @property
    def valid_mask(self) -> np.ndarray:
        """The earlier name of :attr:`valid`."""
        return self.valid

    @property
    def channel_valid(self) -> np.ndarray:
        """The earlier name of :attr:`column_valid`."""
        return self.column_valid

    def _output_columns(self) -> list[int]:
        if self.output and self.output not in self.columns:
            raise SignalError(f'{self.source or "grid"}: output {self.output!r} is not a '
                              f'stream of the grid ({sorted(self.columns)})')
        return list(self.columns[self.output]) if self.output else []

    @cached_property
    def input_columns(self) -> list[int]:
        """The columns of :attr:`X` that are inputs: all but the :attr:`output`'s, in order."""
        out = set(self._output_columns())
        return [c for c in range(self.X.shape[1]) if c not in out]

    @cached_property
    def inputs_valid(self) -> np.ndarray:
        """``(k,)`` bool: rows where every input column is valid."""
        return self.column_valid[:, self.input_columns].all(axis=1)

    @cached_property
    def inputs(self) -> np.ndarray:
        """``(k, n_inputs)`` the input columns; ``0`` on rows where an input is invalid."""
        ok = self.inputs_valid
        return np.where(ok[:, None], self.X[:, self.input_columns], 0.0)

    @property
    def y(self) -> np.ndarray:
        """``(k,)`` the :attr:`output` column (the measured seat); ``nan`` where not valid."""
        cols = self._output_columns()
        if len(cols) != 1:
            raise SignalError(f'{self.source or "grid"}: the output needs one column, not '
                              f'{len(cols)} (output={self.output!r})')
        return self.X[:, cols[0]]


def _check_rate(fs: float) -> float:
    fs = float(fs)
    if not (math.isfinite(fs) and fs > 0):
        raise SignalError(f'grid rate fs={fs!r} Hz must be positive and finite')
    return fs


def _check_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    value = float(value)
    ok = value >= 0 if allow_zero else value > 0
    if not (math.isfinite(value) and ok):
        bound = '>= 0' if allow_zero else '> 0'
        raise SignalError(f'{name}={value!r} s must be finite and {bound}')
    return value


class StreamAligner:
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
        predictor's setting (:data:`MAX_INPUT_RATE_HZ`).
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

    def __init__(self, n_channels: int, fs: float, *, max_latency_s: float,
                 max_gap_s: float, on_silent: str = 'stop', gap_factor: float = 1.5,
                 max_input_rate_hz: float = MAX_INPUT_RATE_HZ.default,
                 buffer_cap: int | None = None,
                 names: Sequence[str] | None = None, max_events: int = 256):
        n = int(n_channels)
        if n < 1:
            raise SignalError(f'n_channels={n_channels!r} must be >= 1')
        self.n_channels = n
        self.fs = _check_rate(fs)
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
        self._max_latency_s = _check_positive('max_latency_s', value)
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
        self._max_gap_s = _check_positive('max_gap_s', value, allow_zero=True)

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
        n_all = min(_floor_index(s[-1], self.fs) for s in self._s)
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
                if len(iv) == iv.maxlen:  # the oldest leaves the window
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

    def _row_on_grid(self, n: int) -> np.ndarray | None:
        """
        Row ``n`` when every channel's newest sample is on it (and no channel is silent).

        Then that row, and no later one, is ready, and :func:`_on_grid_interp` gives it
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
        return np.array([row])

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
        self._n_next = _ceil_index(t_start, self.fs)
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
        now = float(now_stamp_s)
        if math.isnan(now):
            raise SignalError('pop_ready: now_stamp_s is NaN')
        if self._broken or (self._n_next is None and not self._try_start(now)):
            return self._empty()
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
            return np.array([n0 / fs]), row
        n_cov = [_floor_index(s[-1], fs) if s else None for s in self._s]
        known = [n for n in n_cov if n is not None]
        n_all = min(n_cov) if len(known) == self.n_channels else n0 - 1
        n_end = max(n0 - 1, n_all)
        if math.isfinite(now):
            n_lat = _floor_index(now - self.max_latency_s, fs)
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
            return self._empty()
        ts = [n / fs for n in range(n0, n_end + 1)]
        tol = self._tol_s
        if len(ts) <= SCALAR_ROWS and not any(self._silent) and all(
                n is not None and n_end <= n and ts[0] >= s[0] - tol
                for s, n in zip(self._s, n_cov, strict=True)):
            # The streaming case: a few rows, no channel filled (each has data from the first
            # row to the last). Their values in plain floats (_value_at: the operations of
            # _on_grid_interp, the same bits) without numpy's fixed cost per tiny array.
            chans = list(zip(self._s, self._v, strict=True))
            X = np.array([[_value_at(s, v, x, tol) for s, v in chans] for x in ts])
        else:
            X = np.empty((len(ts), self.n_channels))
            for c in range(self.n_channels):
                X[:, c] = self._column(c, n0, n_end, n_cov[c])
        self._emitted(n0, len(ts))
        return np.array(ts), X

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
        col = _on_grid_interp(t, s, self._v[c], self._tol_s) if s.size else np.zeros(t.size)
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


# -- offline ----------------------------------------------------------------------------
MAX_BACK_STEPS = 0.1
"""Largest fraction of a stream's stamps that may step backwards in recording order (jitter
and reordering); beyond it the stamps run in reverse and the stream is refused."""


@dataclass(frozen=True)
class Stream:
    """
    One stream's samples after the offline rules for bad samples (:func:`clean_samples`).

    The one shape of a cleaned stream: :func:`clean_samples` gives the samples and their
    counters; the analysis (:func:`vibtx_ros.analysis.inputs.clean_stream`) adds the topic
    they came from. :func:`grid` places such streams on one grid.

    Attributes
    ----------
    stamps : numpy.ndarray
        ``(n,)`` finite, strictly increasing stamps, s.
    values : numpy.ndarray
        ``(n, k)`` values of the kept samples (the ``k`` fields of one message).
    stats : ChannelStats
        What was dropped and why, reordering and gaps.
    gap_s : float
        Time by which the gaps exceed the nominal interval, in total, s.
    longest_gap_s : float
        Longest gap, s (0 when there is none).
    topic : str
        Topic name without its leading ``/`` (``''``: not a topic).
    role : str
        ``'input'``, ``'measured'``, ``'recorded_prediction'`` or ``'axis'`` (``''``: none).
    msg_type : str
        Message type read (``''``: none).
    fields : tuple of str
        The message fields, the columns of :attr:`values` (``()``: not named).
    read : int
        Messages read on the topic, undecodable ones included.
    undecodable : int
        Messages that could not be decoded.
    """

    stamps: np.ndarray
    values: np.ndarray
    stats: ChannelStats
    gap_s: float = 0.0
    longest_gap_s: float = 0.0
    topic: str = ''
    role: str = ''
    msg_type: str = ''
    fields: tuple[str, ...] = ()
    read: int = 0
    undecodable: int = 0

    def __len__(self) -> int:
        return int(self.stamps.size)

    def span(self) -> tuple[float, float]:
        """First and last stamp, s."""
        return float(self.stamps[0]), float(self.stamps[-1])


def backwards_runs(s: np.ndarray, max_gap_s: float) -> tuple[np.ndarray, int]:
    """
    Mark the samples belonging to a backwards stamp jump.

    A jump starts where a stamp falls more than ``max_gap_s`` below the newest stamp
    seen; it lasts while the stamps are not newer than that newest stamp. Smaller
    steps back are reordering (sorted in).

    Parameters
    ----------
    s : numpy.ndarray
        ``(n,)`` finite stamps in recording order, s.
    max_gap_s : float
        Largest step back that is reordering, s.

    Returns
    -------
    excluded : numpy.ndarray of bool
        ``(n,)`` samples to drop.
    n_jumps : int
        Backwards jumps.
    """
    n = s.size
    excluded = np.zeros(n, bool)
    if n < 2:
        return excluded, 0
    prev_max = np.concatenate([[-np.inf], np.maximum.accumulate(s)[:-1]])
    not_newer = s <= prev_max
    if not not_newer.any():
        return excluded, 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], not_newer.astype(np.int8), [0]])))
    jumps = 0
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        if prev_max[a] - s[a] > max_gap_s:
            excluded[a:b] = True
            jumps += 1
    return excluded, jumps


def clean_samples(stamps, values, *, max_gap_s: float, gap_factor: float = 1.5,
                  name: str = 'channel 0') -> Stream:
    """
    Apply the offline rules for bad samples to one stream, once, and count them.

    In this order: a sample (one stamp and its ``k`` values) with a non-finite stamp
    or a value that is not finite or beyond +-:data:`MAX_VALUE` is dropped
    (``nonfinite``); a stream whose stamps step backwards in recording order more
    often than :data:`MAX_BACK_STEPS` is refused (sorting would reverse it in time);
    a backwards jump (a stamp more than ``max_gap_s`` below the newest one seen, and
    the samples after it until the stamps pass that newest one) is dropped
    (``backwards`` jumps, ``backwards_dropped`` samples); smaller steps back are
    sorted in (``reordered``); a repeated stamp keeps its first sample
    (``duplicates``). Intervals longer than ``gap_factor`` times the median interval
    are ``gaps`` up to ``max_gap_s`` and ``long_gaps`` beyond it.

    Parameters
    ----------
    stamps : array_like
        ``(n,)`` stamps in recording order, s.
    values : array_like
        ``(n,)`` or ``(n, k)`` values.
    max_gap_s : float
        Longest gap bridged by interpolation, s; also the largest step back that is
        reordering.
    gap_factor : float
        Gap threshold in median sample intervals.
    name : str
        The stream in messages (``"topic 'seat/accel'"``).

    Returns
    -------
    Stream
        The kept samples, sorted, and their counters.

    Raises
    ------
    SignalError
        On mismatched lengths, or stamps that run in reverse.
    """
    t = np.asarray(stamps, dtype=float).ravel()
    V = np.asarray(values, dtype=float)
    V = V.reshape(t.size, -1) if V.ndim < 2 and V.size == t.size else V
    if V.ndim != 2 or V.shape[0] != t.size:
        raise SignalError(f'{name}: {t.size} stamps but values of shape {V.shape}')
    st = ChannelStats(received=t.size)
    finite = np.isfinite(t) & (np.abs(V) <= MAX_VALUE).all(axis=1)  # NaN, inf, absurd
    st.nonfinite = int((~finite).sum())
    idx = np.flatnonzero(finite)
    steps = np.diff(t[idx])
    n_back = int((steps < 0).sum())
    if steps.size >= 10 and n_back > MAX_BACK_STEPS * steps.size:
        # Sorting such stamps would reverse the signal in time: any comparison of it
        # with a model (or with the other streams) would be meaningless.
        raise SignalError(f'{name}: {n_back} of {steps.size} header stamps step backwards '
                          f'in recording order ({100 * n_back / steps.size:.0f} %): the '
                          'stamps run in reverse or its clock is broken; it cannot be '
                          'aligned')
    back, st.backwards = backwards_runs(t[idx], max_gap_s)
    st.backwards_dropped = int(back.sum())
    keep = idx[~back]
    t, V = t[keep], V[keep]
    step = np.diff(t)
    st.reordered = int(((step < 0) & (step >= -max_gap_s)).sum())
    order = np.argsort(t, kind='stable')
    t, V = t[order], V[order]
    first = np.ones(t.size, bool)
    first[1:] = np.diff(t) > 0
    st.duplicates = int((~first).sum())
    t, V = t[first], V[first]
    st.accepted = t.size
    gap_s = longest_gap_s = 0.0
    d = np.diff(t)
    if d.size:
        nom = float(np.median(d))
        st.nominal_interval_s = nom
        over = d > gap_factor * nom
        st.gaps = int((over & (d <= max_gap_s)).sum())
        st.long_gaps = int((over & (d > max_gap_s)).sum())
        gap_s = float(np.sum(d[over] - nom))
        longest_gap_s = float(d[over].max()) if over.any() else 0.0
    return Stream(t, V, st, gap_s, longest_gap_s)


def _on_grid_interp(t: np.ndarray, s: np.ndarray, v, tol_s: float) -> np.ndarray:
    """
    Linear interpolation that takes a sample's value exactly where its stamp is on a row.

    A stamp within ``tol_s`` of a grid row (``k / fs`` and a stamp in ns differ by an ulp
    or so) gives that row its value, not ``v_i + slope * ulp``: the row then does not
    depend on whether the next sample has arrived yet, so the streaming result is the
    same for every interleaving of the channels' messages (the node over DDS, the
    offline replay in receive order).
    """
    col = np.interp(t, s, v)
    if s.size > 1:
        v = np.asarray(v, dtype=float)
        j = np.clip(np.searchsorted(s, t), 1, s.size - 1)
        col = np.where(np.abs(t - s[j]) <= tol_s, v[j],
                       np.where(np.abs(t - s[j - 1]) <= tol_s, v[j - 1], col))
    return col


def _value_at(s: list[float], v: list[float], t: float, tol_s: float) -> float:
    """
    :func:`_on_grid_interp` at one stamp ``t``, in Python floats (the streaming hot path).

    The same rule and the same float operations as that function (and as
    :func:`numpy.interp`: end values outside the samples, else ``slope * (t - s_i) + v_i``
    with ``slope = (v_{i+1} - v_i) / (s_{i+1} - s_i)``), so the same bits: a row's value
    depends only on the samples around it, whichever of the two gives it.

    Parameters
    ----------
    s : list of float
        Increasing sample stamps, s (at least one).
    v : list of float
        Their values.
    t : float
        Stamp of the row, s.
    tol_s : float
        A stamp this close to ``t`` gives its value exactly.
    """
    n = len(s)
    j = bisect_left(s, t)
    if n > 1:  # the samples on the row, as _on_grid_interp's clipped searchsorted finds them
        i = 1 if j < 1 else (n - 1 if j > n - 1 else j)
        if abs(t - s[i]) <= tol_s:
            return v[i]
        if abs(t - s[i - 1]) <= tol_s:
            return v[i - 1]
    if j == n:
        return v[-1]
    if s[j] == t:
        return v[j]
    if j == 0:
        return v[0]
    a, b, fa, fb = s[j - 1], s[j], v[j - 1], v[j]
    slope = (fb - fa) / (b - a)
    y = slope * (t - a) + fa
    if y != y:  # numpy.interp's fallback when one side gives NaN
        y = slope * (t - b) + fb
        if y != y and fa == fb:
            y = fa
    return y


def _interp_valid(t: np.ndarray, s: np.ndarray, V: np.ndarray, max_gap_s: float,
                  gap_factor: float, nominal: float, tol_s: float):
    """Interpolate the columns of ``V`` at ``t``; valid where no long gap is crossed."""
    X = np.column_stack([np.interp(t, s, V[:, j]) for j in range(V.shape[1])])
    if s.size == 1:
        return X, np.abs(t - s[0]) <= tol_s
    i = np.clip(np.searchsorted(s, t, side='right') - 1, 0, s.size - 2)
    d = s[i + 1] - s[i]
    on = (np.abs(t - s[i]) <= tol_s) | (np.abs(t - s[i + 1]) <= tol_s)
    long_gap = (d > max_gap_s) & (d > gap_factor * nominal)
    inside = (t >= s[0] - tol_s) & (t <= s[-1] + tol_s)
    return X, inside & (on | ~long_gap)


def grid(series: Sequence[Stream], fs: float, *, max_gap_s: float,
         gap_factor: float = 1.5) -> Aligned:
    """
    Place cleaned streams (:func:`clean_samples`) on one uniform grid (offline).

    Linear interpolation on ``t_k = n_k / fs`` from the first lattice point where all
    streams have data to the last one where all still have; gaps longer than
    ``gap_factor`` times the stream's median interval and longer than ``max_gap_s``
    are not bridged: rows inside them are invalid (``nan``).

    Parameters
    ----------
    series : sequence of Stream
        The streams; their value columns become the grid's columns, in order.
    fs : float
        Grid rate, Hz.
    max_gap_s : float
        Longest gap bridged by interpolation, s.
    gap_factor : float
        Gap threshold in median sample intervals.

    Returns
    -------
    Aligned
        Grid, values, validity and, per column, its stream's counters.

    Raises
    ------
    SignalError
        On an empty stream or streams that never overlap.
    """
    fs = _check_rate(fs)
    max_gap_s = _check_positive('max_gap_s', max_gap_s, allow_zero=True)
    for c, cs in enumerate(series):
        if len(cs) == 0:
            raise SignalError(f'align: channel {c} has no finite samples')
    if not series:
        raise SignalError('align: no channels')
    n0 = max(_ceil_index(cs.stamps[0], fs) for cs in series)
    n1 = min(_floor_index(cs.stamps[-1], fs) for cs in series)
    stats = AlignStats(channels=[copy.copy(cs.stats) for cs in series
                                 for _ in range(cs.values.shape[1])])
    if n1 < n0:
        spans = ', '.join(f'{c}: {cs.stamps[0]:.6f}..{cs.stamps[-1]:.6f} s'
                          for c, cs in enumerate(series))
        raise SignalError(f'align: channels do not overlap in time ({spans})')
    t = np.arange(n0, n1 + 1) / fs
    cols = [cs.values.shape[1] for cs in series]
    X = np.empty((t.size, sum(cols)))
    ok = np.empty((t.size, sum(cols)), bool)
    j = 0
    for cs, k in zip(series, cols, strict=True):
        s = cs.stamps
        nominal = cs.stats.nominal_interval_s if s.size > 1 else math.inf
        X[:, j:j + k], valid = _interp_valid(t, s, cs.values, max_gap_s, gap_factor,
                                             nominal, GRID_TOL / fs)
        ok[:, j:j + k] = valid[:, None]
        j += k
    X[~ok] = np.nan
    valid = ok.all(axis=1)
    stats.rows = int(valid.sum())
    return Aligned(t=t, X=X, valid=valid, column_valid=ok, stats=stats, fs=fs)


def align(stamps_list: Sequence, values_list: Sequence, fs: float, *, max_gap_s: float,
          gap_factor: float = 1.5) -> Aligned:
    """
    Align recorded channels on one uniform grid (offline).

    Each channel is cleaned by :func:`clean_samples` (non-finite samples dropped,
    reversed stamps refused, backwards jumps dropped, small steps back sorted in,
    duplicated stamps collapsed, first kept), then :func:`grid` interpolates them
    linearly on ``t_k = n_k / fs`` from the first lattice point where all channels
    have data to the last one where all still have. Gaps longer than ``gap_factor``
    times the channel's median interval and longer than ``max_gap_s`` are not
    bridged: rows inside them are invalid (``nan``). For clean input the rows equal
    those the streaming aligner emits.

    Parameters
    ----------
    stamps_list : sequence of array_like
        Per channel, sample stamps, s.
    values_list : sequence of array_like
        Per channel, sample values.
    fs : float
        Grid rate, Hz.
    max_gap_s : float
        Longest gap bridged by interpolation, s.
    gap_factor : float
        Gap threshold in median sample intervals.

    Returns
    -------
    Aligned
        Grid, values, validity and counters.

    Raises
    ------
    SignalError
        On mismatched lengths, an empty channel or channels that never overlap.
    """
    fs = _check_rate(fs)
    max_gap_s = _check_positive('max_gap_s', max_gap_s, allow_zero=True)
    if len(stamps_list) != len(values_list) or len(stamps_list) == 0:
        raise SignalError(f'align: {len(stamps_list)} stamp arrays and {len(values_list)} '
                          'value arrays; need the same, non-zero number')
    series = [clean_samples(s, v, max_gap_s=max_gap_s, gap_factor=gap_factor,
                            name=f'align: channel {c}')
              for c, (s, v) in enumerate(zip(stamps_list, values_list, strict=True))]
    return grid(series, fs, max_gap_s=max_gap_s, gap_factor=gap_factor)
