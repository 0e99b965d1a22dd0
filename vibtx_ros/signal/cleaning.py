# SPDX-License-Identifier: Apache-2.0
"""
The offline rules for bad samples, and what they count: one stream's samples, cleaned once.

:func:`clean_samples` applies them to a recording (the analysis of bags and of live
buffers, and :func:`~vibtx_ros.signal.gridding.align`) and returns a :class:`Stream`: the
one shape of a cleaned stream, its kept samples with the :class:`ChannelStats` counters
the streaming aligner (:mod:`~vibtx_ros.signal.stream_aligner`) keeps too, so an analysis
report and the predictor's diagnostics count bad input under the same names.
:class:`AlignStats` gathers those counters per channel and for an alignment.

Times are in s.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from vibtx_ros.errors import SignalError

__all__ = ['MAX_BACK_STEPS', 'MAX_VALUE', 'AlignStats', 'ChannelStats', 'Stream',
           'backwards_runs', 'clean_samples']

MAX_VALUE = 1e100
"""Largest magnitude of a sample value kept (SI units): beyond it, as for NaN and inf, the
sample is dropped and counted as ``nonfinite`` (a convolution of it would overflow)."""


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


MAX_BACK_STEPS = 0.1
"""Largest fraction of a stream's stamps that may step backwards in recording order (jitter
and reordering); beyond it the stamps run in reverse and the stream is refused."""


@dataclass(frozen=True)
class Stream:
    """
    One stream's samples after the offline rules for bad samples (:func:`clean_samples`).

    The one shape of a cleaned stream: :func:`clean_samples` gives the samples and their
    counters; the analysis (:func:`vibtx_ros.analysis.inputs.clean_stream`) adds the topic
    they came from. :func:`~vibtx_ros.signal.gridding.grid` places such streams on one
    grid.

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
