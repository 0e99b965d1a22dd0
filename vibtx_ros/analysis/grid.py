# SPDX-License-Identifier: Apache-2.0
"""
Cleaned topics on one uniform grid, and the per-topic message accounting.

The grid runs at ``fs`` (by default the nominal rate of the measured seat topic) over the
time all the gridded topics overlap (:func:`vibtx_ros.signal.gridding.grid`); gaps longer
than ``max_gap_s`` are never bridged: the rows inside them are invalid.
:func:`read_aligned` and :func:`aligned_streams` give the gridded inputs and measured seat
of one record (a :data:`Grid` whose ``output`` is the seat) to the model updating and
what-if replay.

Stamps and durations are in s, rates in Hz.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from vibtx_ros.analysis.inputs import from_memory, read_bag
from vibtx_ros.analysis.liveness import dead_stretches, stretch_warnings
from vibtx_ros.analysis.params import AnalysisParams
from vibtx_ros.analysis.rows import row_runs
from vibtx_ros.bagio.series import StampedSeries
from vibtx_ros.budget import check_memory
from vibtx_ros.dynamics.model import Model
from vibtx_ros.errors import BagError, SignalError
from vibtx_ros.signal import gridding
from vibtx_ros.signal.cleaning import Stream
from vibtx_ros.signal.highpass import highpass
from vibtx_ros.signal.iso2631 import MIN_FS_HZ

__all__ = ['Grid', 'GridSummary', 'Overlap', 'TopicCounts', 'aligned_streams',
           'check_overlap', 'dc_blocked', 'grid_rate', 'grid_summary', 'make_grid',
           'grid_columns', 'nominal_rate', 'read_aligned', 'topic_accounting',
           'without_stretches']


@dataclass(frozen=True)
class Overlap:
    """
    The time span the inputs and the measured seat share.

    Parameters
    ----------
    t_start, t_end : float
        The span, s.
    recorded_apart : str
        Why the recorded prediction cannot be compared (it does not overlap them);
        ``''`` when it can or there is none.
    """

    t_start: float
    t_end: float
    recorded_apart: str = ''


Grid = gridding.Aligned
"""Gridded topics: the one grid series of :mod:`vibtx_ros.signal.gridding` (times ``t``,
values ``X``, ``valid`` rows, ``column_valid``, rate ``fs``, the ``columns`` of each topic
and the cleaning ``stats`` of its stream), as :func:`make_grid` returns it."""


def _fmt_span(a: float, b: float) -> str:
    return f'{a:.3f}..{b:.3f} s'


def check_overlap(name: str, inputs: Sequence[Stream], seat: Stream,
                  recorded: Stream | None) -> Overlap:
    """
    Return the span the inputs and the seat share.

    Raises
    ------
    BagError
        The inputs, or the inputs and the seat, never overlap in time.
    """
    spans = [(st.topic, *st.span()) for st in inputs]
    a, b = max(s[1] for s in spans), min(s[2] for s in spans)
    if a >= b:
        raise BagError(f'{name}: the input topics do not overlap in time (' + ', '.join(
            f'{t!r} {_fmt_span(x, y)}' for t, x, y in spans) + ')')
    sa, sb = seat.span()
    if max(a, sa) >= min(b, sb):
        raise BagError(f'{name}: no time overlap between the inputs ({_fmt_span(a, b)}, '
                       f'{[s[0] for s in spans]}) and the measured seat {seat.topic!r} '
                       f'({_fmt_span(sa, sb)}): nothing to compare')
    if recorded is not None:
        ra, rb = recorded.span()
        if max(a, sa, ra) >= min(b, sb, rb):
            return Overlap(max(a, sa), min(b, sb), f'recorded prediction {recorded.topic!r} '
                           f'({_fmt_span(ra, rb)}) does not overlap the inputs and the seat')
    return Overlap(max(a, sa), min(b, sb))


def nominal_rate(st: Stream) -> float:
    """Nominal sample rate of a topic, Hz, rounded to 1 Hz when within 0.1 %."""
    fs = 1.0 / st.stats.nominal_interval_s
    return float(round(fs)) if abs(fs - round(fs)) <= 1e-3 * fs else fs


def grid_rate(name: str, params: AnalysisParams, seat: Stream, *, offline: bool) -> float:
    """
    Return the grid rate: ``params.fs``, else the rate of the measured seat topic, Hz.

    Raises
    ------
    SignalError
        The rate is below what the ISO 2631-1 weighting needs (below 200 Hz its band
        ends at ``fs / 2``: :func:`~vibtx_ros.analysis.spectra.cross_spectra` says what
        that leaves out), or ``offline`` and outside the offline prediction's range.
    """
    fs = float(params.fs) if params.fs else nominal_rate(seat)
    from vibtx_ros.engine.predictor import (  # noqa: PLC0415 -- start-up: engine.predictor
        SETTINGS as PREDICTOR)

    why = PREDICTOR['fs'].problem(fs)
    src = (f'fs={fs:g} Hz' if params.fs else
           f'{fs:g} Hz, the rate of the measured seat topic {seat.topic!r}')
    if offline and why:
        raise SignalError(f'{name}: the analysis grid ({src}) {why}, the range of the offline '
                          f'prediction (the ISO 2631-1 weighting needs {MIN_FS_HZ:g} Hz); give '
                          f'--fs {PREDICTOR["fs"].lo:g} (the node: fs) or more')
    if fs < MIN_FS_HZ:
        raise SignalError(f'{name}: the analysis grid ({src}) is below the {MIN_FS_HZ:g} Hz '
                          'the ISO 2631-1 weighting needs (its band would end at fs / 2); '
                          f'give --fs {MIN_FS_HZ:g} or more')
    return fs


def _check_grid_memory(name: str, fs: float, duration_s: float, n_cols: int,
                       params: AnalysisParams) -> None:
    """
    Refuse an analysis grid that would not fit in the memory budget, before aligning.

    About 16 doubles per grid row and column (alignment, validity, spectra inputs) plus
    the Welch segments of every column pair (measured: 0.4 GB at 50 kHz over 20 s with
    4 columns; this estimate gives 0.7 GB).
    """
    rows = max(duration_s, 0.0) * fs
    nfft = min(rows, params.segment_s * fs)
    check_memory(8.0 * (16 * rows * n_cols + 8 * nfft * n_cols ** 2),
                 f'{name}: the analysis grid at fs={fs:g} Hz over {duration_s:.1f} s '
                 f'({n_cols} columns, Welch segments of {params.segment_s:g} s)',
                 'lower --fs or --segment-s', SignalError)


def make_grid(name: str, streams: Sequence[Stream], fs: float,
              params: AnalysisParams) -> Grid:
    """
    Place the streams' fields on one uniform grid at ``fs`` Hz.

    Raises
    ------
    SignalError
        The grid would exceed the memory budget.
    BagError
        The streams cannot be aligned.
    """
    columns, k = {}, 0
    for st in streams:
        columns[st.topic] = list(range(k, k + len(st.fields)))
        k += len(st.fields)
    span = (min(float(st.stamps[-1]) for st in streams)
            - max(float(st.stamps[0]) for st in streams)) if streams else 0.0
    _check_grid_memory(name, fs, span, k + 1, params)   # + an offline prediction
    try:
        al = gridding.grid(list(streams), fs, max_gap_s=params.max_gap_s)
    except SignalError as exc:
        raise BagError(f'{name}: {exc}') from exc
    return replace(al, columns=columns)


def without_stretches(grid: Grid, stretches: Sequence) -> Grid:
    """
    Return the grid with the rows of dead stretches invalid in their columns.

    Parameters
    ----------
    grid : Grid
        The grid.
    stretches : sequence of DeadStretch
        :func:`vibtx_ros.analysis.liveness.dead_stretches` of its columns.

    Returns
    -------
    Grid
        ``grid`` itself when there are none; else a copy whose stretches are ``nan`` and
        invalid, as the rows inside a long gap.
    """
    if not stretches:
        return grid
    X, cv = grid.X.copy(), grid.column_valid.copy()
    for s in stretches:
        X[s.start:s.stop, s.column] = np.nan
        cv[s.start:s.stop, s.column] = False
    return replace(grid, X=X, column_valid=cv, valid=cv.all(axis=1))


@dataclass(frozen=True, kw_only=True)
class TopicCounts:
    """
    The message accounting of one topic, ``read = used + dropped_total``.

    :attr:`AnalysisResult.topics <vibtx_ros.analysis.AnalysisResult>` per topic;
    report.json's ``topics`` entries are :meth:`to_dict`. The counter names are those of
    :class:`~vibtx_ros.signal.cleaning.ChannelStats` (the predictor's too).

    Attributes
    ----------
    msg_type, role : str or None
        Message type and role (``'input'``, ``'measured'``, ``'recorded_prediction'``, or
        ``'axis'``: a topic read only for an axis of the seat or the floor,
        :func:`vibtx_ros.sensors.axes.axis_sources`, e.g. ``floor/accel`` for SEAT %;
        ``None``: a topic not reached). A topic of another role that an axis also reads
        (the seat's x and y beside its vertical) is counted once, by that role.
    read : int
        Messages read, undecodable ones included.
    dropped : dict of str to int
        Messages dropped, per reason: ``undecodable, nonfinite, backwards``, then for a
        gridded topic ``duplicates, outside_overlap``, else ``not_analysed, duplicates``.
    backwards_jumps : int or None
        Backwards jumps of the stamps.
    fields : tuple of str or None
        The message fields read: the role's, then those the axes on the topic read.
    t_start, t_end, duration_s : float or None
        First and last stamp and their difference, s (NaN, NaN, 0: no samples).
    rate_hz : float or None
        Nominal rate, Hz (NaN: none).
    gap_s, longest_gap_s : float or None
        Time by which the gaps exceed the nominal interval in total, and the longest
        gap, s.
    reordered, gaps, long_gaps : int or None
        Of a gridded topic: stamps out of order, gaps bridged and gaps longer than
        ``max_gap_s`` (``None``: not gridded).
    used : int
        Messages the grid rows rest on (0: not gridded). Of an ``'axis'`` topic: the
        messages its axis rests on over the analysis grid's rows (the axis is placed on
        that grid, :func:`vibtx_ros.analysis.seat_axes.on_grid`); counted as a gridded
        topic's, ``outside_overlap`` the rest.
    dropped_total : int
        ``sum(dropped.values())``.
    missing : bool
        A topic not reached before a failure (only the counters are set).
    """

    msg_type: str | None = None
    role: str | None = None
    read: int = 0
    dropped: dict[str, int] = field(default_factory=dict)
    backwards_jumps: int | None = None
    fields: tuple[str, ...] | None = None
    t_start: float | None = None
    t_end: float | None = None
    duration_s: float | None = None
    rate_hz: float | None = None
    gap_s: float | None = None
    longest_gap_s: float | None = None
    reordered: int | None = None
    gaps: int | None = None
    long_gaps: int | None = None
    used: int = 0
    dropped_total: int = 0
    missing: bool = False

    def to_dict(self) -> dict:
        """Return report.json's entry of the topic (the fields set, in its order)."""
        if self.missing:
            return {'read': self.read, 'used': self.used, 'missing': True,
                    'dropped': dict(self.dropped), 'dropped_total': self.dropped_total}
        d = {f.name: v for f in fields(self) if (v := getattr(self, f.name)) is not None}
        del d['missing']
        d['dropped'] = dict(self.dropped)
        if self.fields is not None:
            d['fields'] = list(self.fields)
        return d


def topic_accounting(streams: Mapping[str, Stream], grid: Grid | None = None,
                     axes: Mapping[str, Stream | str] | None = None
                     ) -> dict[str, TopicCounts]:
    """
    Return the per-topic message accounting, ``read = used + sum(dropped)``.

    Parameters
    ----------
    streams : mapping of str to Stream
        The cleaned topics.
    grid : Grid, optional
        The grid they were placed on (``None``: not gridded, nothing used).
    axes : mapping of str to Stream or str, optional
        The axes read (:attr:`Inputs.axes <vibtx_ros.analysis.inputs.Inputs>`): a topic
        not in ``streams`` gets an entry of role ``'axis'``, rows as on ``grid`` (its
        fields those of every axis on it; the counts of its first axis, all cleaned
        alike); one in ``streams`` lists the axes' fields beside its own.

    Returns
    -------
    dict of str to TopicCounts
        Per topic (the axis topics last); ``reordered, gaps, long_gaps`` set for a
        gridded topic only.
    """
    out = {topic: _counts(st, grid, st.topic in grid.columns if grid is not None else False)
           for topic, st in streams.items()}
    extra: dict[str, tuple[str, ...]] = {}
    for st in (a for a in (axes or {}).values() if not isinstance(a, str)):
        if st.topic in out:
            extra[st.topic] = extra.get(st.topic, ()) + tuple(st.fields)
        else:
            out[st.topic] = _counts(st, grid, grid is not None)
    for topic, more in extra.items():
        have = out[topic].fields or ()
        out[topic] = replace(out[topic],
                             fields=have + tuple(dict.fromkeys(f for f in more if f not in have)))
    return out


def _counts(st: Stream, grid: Grid | None, gridded_here: bool) -> TopicCounts:
    """Return one stream's accounting; ``gridded_here``: its samples rest on ``grid``."""
    s, cs = st.stamps, st.stats
    dropped = {'undecodable': st.undecodable, 'nonfinite': cs.nonfinite,
               'backwards': cs.backwards_dropped}
    t_start = float(s[0]) if s.size else math.nan
    t_end = float(s[-1]) if s.size else math.nan
    nom = cs.nominal_interval_s
    gridded = {}
    if gridded_here:
        dropped['duplicates'] = cs.duplicates
        gridded = {'reordered': cs.reordered, 'gaps': cs.gaps, 'long_gaps': cs.long_gaps}
        # Used: the samples the interpolation of the grid rows t0..t1 rests on,
        # from the last one at or before t0 to the first one at or after t1.
        t0, t1 = float(grid.t[0]), float(grid.t[-1])
        tol = 1e-3 / grid.fs
        i0 = max(0, int(np.searchsorted(s, t0 + tol, side='right')) - 1)
        i1 = min(s.size - 1, int(np.searchsorted(s, t1 - tol, side='left')))
        used = max(0, i1 - i0 + 1)
        dropped['outside_overlap'] = int(s.size - used)
    else:
        used = 0
        dropped['not_analysed'] = int(s.size)
        dropped['duplicates'] = cs.duplicates
    return TopicCounts(
        msg_type=st.msg_type, role=st.role, read=st.read, dropped=dropped,
        backwards_jumps=cs.backwards, fields=tuple(st.fields), t_start=t_start,
        t_end=t_end, duration_s=t_end - t_start if s.size else 0.0,
        rate_hz=1.0 / nom if nom and math.isfinite(nom) else math.nan,
        gap_s=st.gap_s, longest_gap_s=st.longest_gap_s, **gridded,
        used=used, dropped_total=int(sum(dropped.values())))


def dc_blocked(grid: Grid, n_cols: int, window_s: float) -> np.ndarray:
    """
    Return the grid values with the predictor's DC blocker on the first ``n_cols`` columns.

    The blocker (:func:`vibtx_ros.signal.highpass.highpass`: gravity, bias, static
    loads) runs over each valid run of rows, started from the run's mean (offline:
    no start step); ``window_s = 0`` leaves the values as they are.
    """
    X = grid.X.copy()
    for a, b in row_runs(grid.valid):
        X[a:b, :n_cols] = highpass(X[a:b, :n_cols], grid.fs, window_s, start='mean')
    return X


@dataclass(frozen=True)
class GridSummary:
    """
    The analysis grid of one bag: its rate, its span and the rows used.

    :attr:`AnalysisResult.grid <vibtx_ros.analysis.AnalysisResult>`; report.json's
    ``grid`` is :meth:`to_dict`.
    """

    fs: float
    """Grid rate, Hz."""
    t_start: float
    """First row's stamp, s."""
    t_end: float
    """Last row's stamp, s."""
    duration_s: float
    """``t_end - t_start``, s."""
    n_rows: int
    """Rows of the grid."""
    n_valid: int
    """Rows with every column valid (no gap longer than ``max_gap_s``)."""
    valid_s: float
    """``n_valid / fs``, s."""
    n_compared: int
    """Rows compared with the model (valid, outside the settling windows)."""
    compared_s: float
    """``n_compared / fs``, s."""
    overlap: tuple[float, float]
    """The span the inputs and the seat share, ``(t_start, t_end)``, s."""

    def to_dict(self) -> dict:
        """Return report.json's ``grid`` (these fields, in this order)."""
        return {'fs': self.fs, 't_start': self.t_start, 't_end': self.t_end,
                'duration_s': self.duration_s, 'n_rows': self.n_rows,
                'n_valid': self.n_valid, 'valid_s': self.valid_s,
                'n_compared': self.n_compared, 'compared_s': self.compared_s,
                'overlap': list(self.overlap)}


def grid_summary(grid: Grid, compared: np.ndarray, overlap: Overlap,
                 params: AnalysisParams) -> tuple[GridSummary, list[str]]:
    """
    Return the grid's summary and a warning when rows are invalid.

    The summary is :attr:`AnalysisResult.grid <vibtx_ros.analysis.AnalysisResult>`.
    """
    t, valid, fs, n = grid.t, grid.valid, grid.fs, grid.n
    summary = GridSummary(fs, float(t[0]), float(t[-1]), float(t[-1] - t[0]), int(n),
                          int(valid.sum()), float(valid.sum() / fs), int(compared.sum()),
                          float(compared.sum() / fs), (overlap.t_start, overlap.t_end))
    if valid.sum() == n:
        return summary, []
    return summary, [f'{n - int(valid.sum())} grid rows ({(n - valid.sum()) / fs:.2f} s) are '
                     f'invalid (gaps longer than max_gap_s={params.max_gap_s:g} s)']


def read_aligned(path: str | Path, model: Model, *,
                 params: AnalysisParams | None = None) -> Grid:
    """
    Read, clean and grid the input topics and the measured seat of one bag.

    The same reading, cleaning and alignment as :func:`~vibtx_ros.analysis.analyze_bag`
    (bad samples dropped and counted, stamps on one uniform grid, long gaps never
    bridged); a recorded prediction is not read.

    Parameters
    ----------
    path : str or pathlib.Path
        rosbag2 bag (directory or file).
    model : Model
        Declares the input topics and fields and the measured seat topic.
    params : AnalysisParams, optional
        ``fs``, ``max_gap_s`` matter.

    Returns
    -------
    Grid
        The gridded topics, the inputs in ``model.inputs`` order then the measured seat
        (its :attr:`~vibtx_ros.signal.gridding.Aligned.output`): ``inputs`` (``(n,
        n_channels)`` in ``model.channels`` order, SI: m/s^2, N, N m; ``0`` on rows where
        an input is invalid), ``y`` (the seat, m/s^2), ``valid`` (every input and the seat
        valid: gaps longer than ``max_gap_s`` are not), ``inputs_valid``, ``fs``, the
        per-topic accounting ``topics`` (as :attr:`AnalysisResult.topics`), ``warnings``,
        ``stretches`` (the dead or frozen stretches made invalid) and ``source``: the bag's
        path.

    Raises
    ------
    BagError
        The bag cannot be read whole, lacks a topic the model needs (named), or
        its topics do not overlap in time.
    """
    params = replace(params or AnalysisParams(), prediction='offline')
    path = Path(path)
    inputs = read_bag(path, model, params)
    if inputs.partial is not None:
        raise BagError(str(inputs.partial))
    return _aligned(str(path), inputs.streams, model, params, inputs.warnings)


def aligned_streams(streams: Mapping[str, StampedSeries], model: Model, *,
                    params: AnalysisParams | None = None, name: str = 'streams'
                    ) -> Grid:
    """
    Clean and grid samples already in memory (live topics), as :func:`read_aligned`.

    Parameters
    ----------
    streams : mapping of str to StampedSeries
        ``topic -> series``, as :func:`~vibtx_ros.analysis.analyze_streams` takes.
    model : Model
        Declares the topics and fields.
    params : AnalysisParams, optional
        ``fs``, ``max_gap_s`` matter.
    name : str
        Name used in messages and as the grid's ``source``.

    Returns
    -------
    Grid
        The gridded topics, as :func:`read_aligned` gives them.
    """
    params = replace(params or AnalysisParams(), prediction='offline')
    return _aligned(name, from_memory(streams, model, params, name).streams, model, params,
                    [])


def _aligned(name: str, streams: Mapping[str, Stream], model: Model, params: AnalysisParams,
             warnings: list[str]) -> Grid:
    inputs = [streams[inp.topic] for inp in model.inputs]
    seat = streams[model.output.measured_topic]
    check_overlap(name, inputs, seat, None)
    fs = grid_rate(name, params, seat, offline=False)
    g = make_grid(name, inputs + [seat], fs, params)
    # a signal dead or frozen part-way: its stretch is invalid (the fit and replay skip it)
    stuck = dead_stretches(g.X, g.column_valid, fs, grid_columns(model, recorded=False))
    return replace(without_stretches(g, stuck), output=seat.topic, source=name,
                   topics=topic_accounting(streams, g),
                   warnings=tuple(warnings) + tuple(stretch_warnings(stuck)),
                   stretches=tuple(stuck))


def grid_columns(model: Model, *, recorded: bool) -> list[tuple[str, str]]:
    """Return each grid column's topic and field: the inputs, the seat, the recorded prediction."""
    out = model.output
    return ([(inp.topic, ch.field) for inp in model.inputs for ch in inp.channels]
            + [(out.measured_topic, out.field)] + ([(out.topic, out.field)] if recorded else []))
