# SPDX-License-Identifier: Apache-2.0
"""
Cleaned streams on one uniform grid, offline: the one grid series, :class:`Aligned`.

:func:`grid` places cleaned streams (:class:`~vibtx_ros.signal.cleaning.Stream`) on the
lattice of :mod:`~vibtx_ros.signal.alignment` by its interpolation rule; :func:`align`
cleans recorded channels first. Gaps longer than ``max_gap_s`` are never bridged: the
rows inside them are invalid. For clean input the rows equal those the streaming aligner
(:mod:`~vibtx_ros.signal.stream_aligner`) emits.

Times are in s, rates in Hz.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from vibtx_ros.errors import SignalError
from vibtx_ros.signal.alignment import (
    GRID_TOL,
    ceil_index,
    check_positive,
    check_rate,
    floor_index,
)
from vibtx_ros.signal.cleaning import AlignStats, Stream, clean_samples

__all__ = ['Aligned', 'align', 'grid']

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
    stretches : tuple of DeadStretch
        The stretches where a signal was dead or frozen part-way, made invalid in their
        columns (:func:`vibtx_ros.analysis.liveness.dead_stretches`); empty when not looked
        for or none.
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
    stretches: tuple = ()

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
    fs = check_rate(fs)
    max_gap_s = check_positive('max_gap_s', max_gap_s, allow_zero=True)
    for c, cs in enumerate(series):
        if len(cs) == 0:
            raise SignalError(f'align: channel {c} has no finite samples')
    if not series:
        raise SignalError('align: no channels')
    n0 = max(ceil_index(cs.stamps[0], fs) for cs in series)
    n1 = min(floor_index(cs.stamps[-1], fs) for cs in series)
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
    fs = check_rate(fs)
    max_gap_s = check_positive('max_gap_s', max_gap_s, allow_zero=True)
    if len(stamps_list) != len(values_list) or len(stamps_list) == 0:
        raise SignalError(f'align: {len(stamps_list)} stamp arrays and {len(values_list)} '
                          'value arrays; need the same, non-zero number')
    series = [clean_samples(s, v, max_gap_s=max_gap_s, gap_factor=gap_factor,
                            name=f'align: channel {c}')
              for c, (s, v) in enumerate(zip(stamps_list, values_list, strict=True))]
    return grid(series, fs, max_gap_s=max_gap_s, gap_factor=gap_factor)
