# SPDX-License-Identifier: Apache-2.0
"""
One record from topics to :class:`AnalysisResult`: the steps of the analysis, composed.

``inputs (cleaned once) -> grid (DC blocker) -> prediction -> spectra -> comparison with the
predicted seat and the model -> time domain and exposure``; each step is a function of
its own module returning its own result object, and :func:`analysis_of` assembles them.
:func:`analyze_bag` and :func:`analyze_streams` are the entry points for a bag and for
samples in memory.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from vibtx_ros.analysis.compare import Comparison, compare
from vibtx_ros.analysis.drops import PARTIAL_SHARE, dropped_data
from vibtx_ros.analysis.exposure import (ExposureComparison, ExposureErrors, SeatExposure,
                                        TimeDomain, time_domain)
from vibtx_ros.analysis.grid import (
    Grid,
    Overlap,
    TopicCounts,
    check_overlap,
    dc_blocked,
    grid_columns,
    grid_rate,
    grid_summary,
    make_grid,
    topic_accounting,
    without_stretches,
)
from vibtx_ros.analysis.inputs import Inputs, from_memory, read_bag
from vibtx_ros.analysis.liveness import (DeadStretch, dead_stretches, signal_state,
                                        stretch_warnings)
from vibtx_ros.analysis.params import AnalysisParams
from vibtx_ros.analysis.provenance import bag_notes
from vibtx_ros.analysis.prediction import Prediction, Predictor, default_predictor, seat_prediction
from vibtx_ros.analysis.result import AnalysisResult, PartialAnalysisError
from vibtx_ros.analysis.rows import row_runs
from vibtx_ros.analysis.seat_axes import SeatAxes, axis_data, axis_sources, seat_axes
from vibtx_ros.analysis.spectra import Spectra, check_magnitudes, cross_spectra, segment_rows
from vibtx_ros.bagio.series import StampedSeries
from vibtx_ros.dynamics.model import Model
from vibtx_ros.errors import BagError, SignalError, VibtxError, printable
from vibtx_ros.signal.cleaning import Stream

__all__ = ['Selection', 'analysis_of', 'analyze_bag', 'analyze_streams', 'select']


@dataclass(frozen=True)
class Selection:
    """
    What is gridded, over which span and at which rate.

    Parameters
    ----------
    inputs : list of Stream
        The model's input topics, in ``model.inputs`` order.
    seat : Stream
        The measured seat.
    recorded : Stream or None
        The recorded prediction, when it is to be compared.
    overlap : Overlap
        The span the inputs and the seat share.
    fs : float
        Grid rate, Hz.
    warnings : list of str
        Why a recorded prediction is not used.
    """

    inputs: list[Stream]
    seat: Stream
    recorded: Stream | None
    overlap: Overlap
    fs: float
    warnings: list[str] = field(default_factory=list)

    @property
    def streams(self) -> list[Stream]:
        """The streams to grid: inputs, seat, then the recorded prediction."""
        return self.inputs + [self.seat] + ([self.recorded] if self.recorded else [])


def select(name: str, streams: Mapping[str, Stream], model: Model,
           params: AnalysisParams) -> Selection:
    """
    Choose the streams to grid and the grid rate.

    Raises
    ------
    BagError
        The topics do not overlap in time, or a recorded prediction that must be
        compared (``prediction='recorded'``) does not overlap them.
    SignalError
        The grid rate is too low for the offline prediction.
    """
    out = model.output
    inputs = [streams[inp.topic] for inp in model.inputs]
    seat = streams[out.measured_topic]
    rec = streams.get(out.topic) if params.prediction != 'offline' else None
    overlap = check_overlap(name, inputs, seat, rec)
    warnings = []
    if overlap.recorded_apart:
        if params.prediction == 'recorded':
            raise BagError(f'{name}: {overlap.recorded_apart}')
        warnings.append(overlap.recorded_apart + '; predicting offline instead')
        rec = None
    fs = grid_rate(name, params, seat, offline=rec is None)
    return Selection(inputs, seat, rec, overlap, fs, warnings)


def _names(model: Model, recorded: bool) -> list[str]:
    """Name the compared columns in the user's words (inputs, measured seat, prediction)."""
    out = model.output
    names = [f'input {inp.name} ({inp.topic}: {ch.field})' for inp in model.inputs
             for ch in inp.channels]
    return names + [f'the measured seat acceleration ({out.measured_topic})',
                    f'the recorded prediction ({out.topic})' if recorded
                    else 'the offline prediction']


def _assemble(name: str, model: Model, params: AnalysisParams, inputs: Inputs, *,
              selection: Selection | None = None, grid: Grid | None = None,
              prediction: Prediction | None = None,
              grid_info: tuple[dict, list[str]] | None = None,
              segment_warnings: list[str] | None = None, liveness: list[str] | None = None,
              stuck: Sequence[DeadStretch] = (), spectra: Spectra | None = None,
              comparison: Comparison | None = None, time: TimeDomain | None = None,
              axes: SeatAxes | None = None) -> AnalysisResult:
    """Assemble the result of the steps done (``None``: not reached)."""
    res = AnalysisResult(bag=printable(name), model=model.name, params=params,
                         topics=topic_accounting(inputs.streams, grid, inputs.axes),
                         warnings=list(inputs.warnings))
    res.dropped = dropped_data(res.topics, stuck)
    res.warnings += list(res.dropped.lines) + stretch_warnings(
        stuck, not_sensors=(model.output.topic,))
    if selection is not None:
        res.warnings += selection.warnings
    if prediction is not None:
        res.warnings += prediction.warnings
        res.prediction = prediction.summary(grid.fs)
    if grid_info is not None:
        res.grid = grid_info[0]
        res.warnings += grid_info[1]
    res.warnings += segment_warnings or []
    res.warnings += liveness or []
    if spectra is not None:
        res.f, res.spectral = spectra.f, spectra.summary
        res.warnings += spectra.warnings
    if comparison is not None:
        res.channels, res.mimo, res.seat = comparison.channels, comparison.mimo, comparison.seat
        res.warnings += comparison.warnings
    if time is not None:
        res.time, res.exposure, res.excerpt = time.time, time.exposure, time.excerpt
        res.warnings += time.warnings
    if axes is not None:
        res.axes = axes
        res.warnings += list(axes.warnings)
    return res


def _axes(model: Model, inputs: Inputs, g, X: np.ndarray, q: int, pred: Prediction,
          params: AnalysisParams, dead_seat: str) -> SeatAxes:
    """Return the seat's three axes and SEAT % (:mod:`vibtx_ros.analysis.seat_axes`)."""
    outputs = dict(pred.outputs) or {model.output.name: pred.y}
    data = axis_data(axis_sources(model), inputs.axes, g, (X[:, q], g.X[:, q], dead_seat),
                     outputs, params)
    try:
        return seat_axes(data, pred.compared, g.fs, params.exposure_s)
    except SignalError as exc:   # never the analysis' failure: the axes say why
        return SeatAxes((), no_measurement=f'no exposure per axis: {exc}')


def _liveness(model: Model, g, y_pred: np.ndarray, ok: np.ndarray) -> tuple[list[str], str]:
    """
    Check every measured signal for life (:func:`vibtx_ros.analysis.liveness.signal_state`).

    Returns
    -------
    warnings : list of str
        A clipped input or seat.
    dead_seat : str
        Why the measured seat is no measurement (dead, constant, not excited); ``''``.
    """
    q = len(model.channels)
    out = model.output
    warnings, dead = [], ''
    if not ok.any():
        return warnings, dead
    for j, ch in enumerate(model.channels):
        state = signal_state(g.X[ok, j])
        if state is not None and state[0] == 'clipped':
            warnings.append(f'input channel {ch.name} is clipped: {state[1]}; its estimates '
                            'are distorted')
    ref = float(np.sqrt(np.mean((y_pred[ok] - np.mean(y_pred[ok])) ** 2)))
    state = signal_state(g.X[ok, q], reference_rms=ref)
    seat = f'the measured seat acceleration ({out.measured_topic} {out.field})'
    if state is not None and state[0] == 'clipped':
        warnings.append(f'{seat} is clipped: {state[1]}; the comparison and its exposure '
                        'are distorted')
    elif state is not None:
        dead = f'{seat} is {state[0]}: {state[1]}'
    return warnings, dead


def _dead_prediction(model: Model, g, pred: Prediction, ok: np.ndarray) -> str:
    """
    Say why the predicted seat is no prediction: 0 or constant over the compared rows.

    A recorded topic of zeros, or an offline prediction of inputs that carry no signal,
    leaves only rounding to compare (1e-14 m/s^2): band errors of +inf or +300 dB,
    flagged, and a predicted exposure "OK" of nothing.

    Returns
    -------
    str
        The reason (the inputs without signal, offline); ``''`` when it carries signal.
    """
    state = signal_state(pred.y[ok], sensor=False) if ok.any() else None
    if state is None or state[0] not in ('dead', 'constant'):
        return ''
    out = model.output
    what = (f'the recorded prediction ({out.topic} {out.field})' if pred.source == 'recorded'
            else 'the offline prediction')
    why = f'{what} is {state[0]}: {state[1]}'
    if pred.source == 'recorded':
        return why
    quiet = [ch.name for j, ch in enumerate(model.channels)
             if (signal_state(g.X[ok, j]) or ('',))[0] in ('dead', 'constant')]
    return why + (f'; input channel(s) {quiet} carry no signal' if quiet else '')


def _no_comparison(g, ym: np.ndarray, pred: Prediction, params: AnalysisParams,
                   dead_seat: str, dead_pred: str) -> TimeDomain:
    """Return the exposure when the seat or the prediction is dead: that one no measurement."""
    td = time_domain(g.t, ym, pred.y, pred.compared, g.fs, params)
    ex = td.exposure or ExposureComparison(SeatExposure())
    if dead_seat:
        ex = replace(ex, measured=SeatExposure(level='no measurement', no_measurement=dead_seat))
    if dead_pred:
        ex = replace(ex, predicted=SeatExposure(level='no measurement',
                                                no_measurement=dead_pred))
    if ex.error_db is not None:   # nothing to compare: no error (a not excited seat's +120 dB)
        ex = replace(ex, error_db=ExposureErrors(*[math.nan] * 5))
    return TimeDomain(None, ex, {}, [])


def _live_grid(g0: Grid, model: Model, recorded: bool, params: AnalysisParams
               ) -> tuple[Grid, np.ndarray, list[DeadStretch]]:
    """
    Leave the stretches where a signal is dead or frozen out of the grid's valid rows.

    A dead input's rows are invalid for every column (the DC blockers and the prediction
    restart after it, and settle); a dead seat's or recorded prediction's only for the
    comparison: the inputs' blockers and the offline prediction run on through it, the
    seat's blocker restarts after it (a seat powered late: its gravity is no step).

    Returns
    -------
    grid : Grid
        ``g0`` with the stretches invalid (``g0`` itself when there are none).
    X : numpy.ndarray
        Its values through the DC blocker (:func:`dc_blocked`).
    stuck : list of DeadStretch
        The stretches (:func:`vibtx_ros.analysis.liveness.dead_stretches`).
    """
    q = len(model.channels)
    stuck = dead_stretches(g0.X, g0.column_valid, g0.fs, grid_columns(model, recorded=recorded))
    g_in = without_stretches(g0, [s for s in stuck if s.column < q])
    g = without_stretches(g_in, [s for s in stuck if s.column >= q])
    X = dc_blocked(g_in, q + 1, params.dc_window_s)
    if g is not g_in:
        X[:, q] = dc_blocked(g, q + 1, params.dc_window_s)[:, q]
    return g, X, stuck


def _restart(g: Grid, stuck: Sequence[DeadStretch], q: int) -> np.ndarray | None:
    """Rows of a dead input: a recorded prediction settles again after them (None: none)."""
    rows = [s for s in stuck if s.column < q]
    if not rows:
        return None
    out = np.zeros(g.n, dtype=bool)
    for s in rows:
        out[s.start:s.stop] = True
    return out


def _segments(name: str, ok: np.ndarray, fs: float, params: AnalysisParams,
              stuck: Sequence[DeadStretch]) -> tuple[int, list[str]]:
    """Return :func:`segment_rows`; too little left: the error names the dead stretches."""
    try:
        return segment_rows(name, ok, fs, params)
    except VibtxError as exc:   # a BagError: too little data
        if not stuck:
            raise
        raise type(exc)(f'{exc}; left out: {"; ".join(s.words() for s in stuck)}') from exc


def _partial_why(d, stuck: Sequence[DeadStretch], ok: np.ndarray, fs: float) -> str:
    """Say why the analysis is partial: the dead stretches and what was compared, the drops."""
    why = (f'{100 * d.share:.0f} % of the drive ({d.seconds:.1f} s) was dropped from a topic '
           f'(at least {100 * PARTIAL_SHARE:g} %: partial); see the warnings')
    if not stuck:
        return why
    spans = ', '.join(f'{a / fs:.1f}-{b / fs:.1f} s' for a, b in row_runs(ok)) or 'nothing'
    return (f'{"; ".join(s.words() for s in stuck)}: compared {spans} '
            f'({ok.sum() / fs:.1f} s; at least {100 * PARTIAL_SHARE:g} % of the drive left out '
            'or dropped: partial); see the warnings')


def analysis_of(name: str, inputs: Inputs, model: Model, params: AnalysisParams,
                predict: Predictor) -> tuple[AnalysisResult, VibtxError | None]:
    """
    Run every step on the cleaned topics and assemble the result.

    Parameters
    ----------
    name : str
        The record in messages and as :attr:`AnalysisResult.bag`.
    inputs : Inputs
        The cleaned topics (every one the model needs).
    model : Model
        The model.
    params : AnalysisParams
        Settings.
    predict : Predictor
        The offline predictor.

    Returns
    -------
    result : AnalysisResult
        What the steps found; when one failed, what those before it found.
    error : VibtxError or None
        The failure of a step.
    """
    done: dict = {}
    try:
        sel = done['selection'] = select(name, inputs.streams, model, params)
        q = len(model.channels)
        g0 = make_grid(name, sel.streams, sel.fs, params)
        # dead stretches left out; the predictor's DC blocker on the inputs and the seat alike
        g, X, done['stuck'] = _live_grid(g0, model, sel.recorded is not None, params)
        done['grid'] = g
        pred = done['prediction'] = seat_prediction(
            model, g, X, recorded=model.output.topic if sel.recorded else '', params=params,
            predict=predict, restart=_restart(g, done['stuck'], q))
        ok = pred.compared
        done['grid_info'] = grid_summary(g0, ok, sel.overlap, params)   # its gaps: g0's
        nperseg, done['segment_warnings'] = _segments(name, ok, g.fs, params, done['stuck'])
        done['liveness'], dead_seat = _liveness(model, g, pred.y, ok)
        dead_pred = _dead_prediction(model, g, pred, ok)
        done['axes'] = _axes(model, inputs, g, X, q, pred, params, dead_seat)
        if dead_seat or dead_pred:
            done['time'] = _no_comparison(g, X[:, q], pred, params, dead_seat, dead_pred)
            whose = 'exposure' if dead_seat else 'predicted exposure'
            raise SignalError(f'{name}: {"; ".join(w for w in (dead_seat, dead_pred) if w)}: '
                              f'no comparison with the model; {whose}: no measurement')
        S = np.column_stack([np.where(ok[:, None], X[:, :q], 0.0),
                             np.where(ok, X[:, q], 0.0), np.where(ok, pred.y, 0.0)])
        check_magnitudes(S[ok], _names(model, pred.source == 'recorded'), g.t[ok])
        spectra = done['spectra'] = cross_spectra(S, ok, g.fs, nperseg, params)
        done['comparison'] = compare(spectra, S, ok, model, params)
        done['time'] = time_domain(g.t, X[:, q], pred.y, ok, g.fs, params)
    except VibtxError as exc:
        return _assemble(name, model, params, inputs, **done), exc
    res = _assemble(name, model, params, inputs, **done)
    d = res.dropped
    if d.partial:
        res.status = 'partial'
        res.error = _partial_why(d, done['stuck'], ok, g.fs)
    return res, None


def analyze_bag(path: str | Path, model: Model, *, params: AnalysisParams | None = None,
                predict: Predictor | None = None,
                notes: Sequence[str] | None = None) -> AnalysisResult:
    """
    Compare the measured seat acceleration of one bag with the model's prediction.

    Parameters
    ----------
    path : str or pathlib.Path
        rosbag2 bag (directory, or one ``.mcap``/``.db3`` file), sqlite3 or mcap.
    model : Model
        Declares the input topics and fields, the measured and predicted seat topics,
        and gives the model FRFs.
    params : AnalysisParams, optional
        Settings; defaults as documented there.
    predict : callable, optional
        ``predict(model, t, X, fs) -> y``: seat acceleration (m/s^2, ``(n,)``) for the
        input channels ``X`` (``(n, n_channels)``, ``model.channels`` order) on the
        uniform grid ``t`` (s) at ``fs`` Hz, used when the bag has no recorded
        prediction; :func:`default_predictor` (the seat predictor engine) by default.
    notes : sequence of str, optional
        What the check of the bag against the model's config said of it
        (:func:`~vibtx_ros.analysis.provenance.check_bag_config`: a config that builds on
        the bag's, an accepted mismatch), when the caller ran that check: the result's
        warnings open with them. None: :func:`~vibtx_ros.analysis.provenance.bag_notes`
        runs the check here.

    Returns
    -------
    AnalysisResult
        Counts, spectra, band comparison, time-domain and exposure values.

    Raises
    ------
    PartialAnalysisError
        The bag is truncated or corrupt; the error names the file and how much was
        read, its ``result`` holds the counts and, when possible, the analysis of
        the part read (``status='partial'``).
    BagError
        The bag does not exist, lacks a topic the model needs (named), the topics
        do not overlap in time, or too little valid data remains.
    SignalError
        Bad parameters for the data (e.g. no complete Welch segment).
    """
    params = params or AnalysisParams()
    predict = predict or default_predictor
    path = Path(path)
    inputs = read_bag(path, model, params)
    # the report says with what model the bag was read (the caller's check, else run here)
    inputs.warnings[:0] = bag_notes(path, model.config) if notes is None else list(notes)
    if inputs.partial is None:
        res, err = analysis_of(str(path), inputs, model, params, predict)
        if err is not None:
            raise err
        return res
    read_counts = topic_accounting(inputs.streams, axes=inputs.axes)
    for topic in inputs.missing:
        read_counts[topic] = TopicCounts(missing=True)
    read = ', '.join(f'{t!r}: {c.read} messages'
                     + (f' over {c.duration_s:.2f} s' if c.duration_s else '')
                     for t, c in read_counts.items())
    if inputs.missing:
        res = _assemble(str(path), model, params, inputs)
        res.topics = read_counts
        err = BagError(f'topics {inputs.missing} were not reached before the failure')
    else:
        res, err = analysis_of(str(path), inputs, model, params, predict)
    if err is None:
        done = (f'the {res.grid.duration_s:.2f} s read '
                f'({res.grid.compared_s:.2f} s compared) were analysed')
    else:
        done = f'the part read could not be analysed ({err})'
    res.status = 'partial'
    res.dropped = replace(res.dropped, truncated=True)
    res.error = printable(f'{inputs.partial}. Read {read}; {done}')  # shown and written as UTF-8
    raise PartialAnalysisError(res.error, res)


def analyze_streams(streams: Mapping[str, StampedSeries], model: Model, *,
                    params: AnalysisParams | None = None, predict: Predictor | None = None,
                    name: str = 'streams') -> AnalysisResult:
    """
    Run the analysis of :func:`analyze_bag` on samples already in memory (live topics).

    Parameters
    ----------
    streams : mapping of str to StampedSeries
        ``topic -> series`` with the topics and fields the model declares
        (leading ``/`` optional; other fields are ignored).
    model : Model
        The model.
    params : AnalysisParams, optional
        Settings.
    predict : callable, optional
        Offline predictor, as for :func:`analyze_bag`.
    name : str
        Name used in messages and as :attr:`AnalysisResult.bag`.

    Returns
    -------
    AnalysisResult
        As :func:`analyze_bag`; ``read`` counts are the samples given.

    Raises
    ------
    BagError
        A required topic or field is missing or has fewer than 2 usable samples, or
        the topics do not overlap.
    """
    params = params or AnalysisParams()
    inputs = from_memory(streams, model, params, name)
    res, err = analysis_of(name, inputs, model, params, predict or default_predictor)
    if err is not None:
        raise err
    return res
