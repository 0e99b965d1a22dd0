# SPDX-License-Identifier: Apache-2.0
"""
The predicted seat acceleration an analysis compares with the measured one.

Either the prediction the seat_predictor node recorded in the bag (``seat/accel_predicted``,
read as the dynamic acceleration: gravity removed where the recording carries it,
:mod:`vibtx_ros.analysis.recorded_gravity`), compared once it has settled, or one
computed offline from the gridded inputs by a :data:`Predictor` (by default
:func:`default_predictor`, the predictor engine itself).

Accelerations are in m/s^2, times in s, rates in Hz.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from vibtx_ros.analysis.grid import Grid
from vibtx_ros.analysis.params import AnalysisParams
from vibtx_ros.analysis.rows import settled_rows
from vibtx_ros.dynamics.model import Model
from vibtx_ros.errors import SignalError

__all__ = ['Prediction', 'PredictionSummary', 'Predictor', 'default_predictor', 'every_output',
           'seat_prediction', 'settle_rows']

Predictor = Callable[[Model, np.ndarray, np.ndarray, float], np.ndarray]
"""``predict(model, t, X, fs) -> y``: seat acceleration (m/s^2, ``(n,)``) for the input
channels ``X`` (``(n, n_channels)``, ``model.channels`` order) on the uniform grid ``t``
(s) at ``fs`` Hz."""


def default_predictor(model: Model, t: np.ndarray, X: np.ndarray,
                      fs: float) -> np.ndarray:
    """
    Predict the seat acceleration offline with the seat predictor engine.

    Parameters
    ----------
    model : Model
        The model.
    t : numpy.ndarray
        Uniform grid stamps, s, ``(n,)``.
    X : numpy.ndarray
        Input channels on the grid, ``(n, n_channels)`` in ``model.channels`` order,
        finite.
    fs : float
        Grid rate, Hz.

    Returns
    -------
    numpy.ndarray
        ``(n,)`` predicted seat acceleration, m/s^2: what the seat_predictor node
        publishes for these rows, to rounding (:func:`vibtx_ros.engine.predictor.predict_series`:
        the bulk convolution, nothing waits offline).
    """
    from vibtx_ros.engine.predictor import (  # noqa: PLC0415 -- start-up: engine.predictor
        PredictorParams, predict_series)

    return predict_series(model, t, X, PredictorParams(fs=float(fs)))


def settle_rows(model: Model, params: AnalysisParams, fs: float) -> int:
    """Rows after a (re)start of the convolution that are not compared."""
    if params.settle_s is not None:
        return int(round(params.settle_s * fs))
    from vibtx_ros.engine.predictor import (  # noqa: PLC0415 -- start-up: engine.predictor
        model_settling_s)

    return int(round(model_settling_s(model, fs) * fs))



@dataclass(frozen=True)
class PredictionSummary:
    """
    Where the compared prediction came from, report.json's ``prediction``.

    :attr:`AnalysisResult.prediction <vibtx_ros.analysis.AnalysisResult>`.
    """

    source: str
    """``'offline'`` (computed from the bag's inputs) or ``'recorded'`` (a topic of the bag)."""
    engine: str
    """``'recorded'``, or the offline predictor's name."""
    topic: str
    """The recorded prediction's topic (``''``: offline)."""
    settle_s: float
    """Rows after a (re)start not compared, as a time, s."""
    n_compared: int
    """Rows compared."""

    def to_dict(self) -> dict:
        """Return report.json's ``prediction`` (these fields, in this order)."""
        return {'source': self.source, 'engine': self.engine, 'topic': self.topic,
                'settle_s': self.settle_s, 'n_compared': self.n_compared}

@dataclass(frozen=True)
class Prediction:
    """
    The predicted seat acceleration on the grid and the rows compared.

    Parameters
    ----------
    y : numpy.ndarray
        ``(n,)`` predicted seat acceleration, m/s^2.
    compared : numpy.ndarray of bool
        ``(n,)`` valid rows past the prediction's settling.
    source : str
        ``'recorded'`` or ``'offline'``.
    engine : str
        ``'recorded'`` or the offline predictor's name.
    topic : str
        The recorded prediction's topic (``''`` offline).
    settle_rows : int
        Rows after a (re)start that are not compared.
    warnings : list of str
        Why a recorded prediction was not used.
    """

    y: np.ndarray
    compared: np.ndarray
    source: str
    engine: str
    topic: str
    settle_rows: int
    warnings: list[str] = field(default_factory=list)
    outputs: dict[str, np.ndarray] = field(default_factory=dict)
    """Every output's prediction on the grid by output name (the engine's, offline; the
    seat's is :attr:`y`); empty when a custom predictor gave the seat only."""

    def summary(self, fs: float) -> PredictionSummary:
        """Return what report.json says of the prediction (:class:`PredictionSummary`)."""
        return PredictionSummary(self.source, self.engine, self.topic, self.settle_rows / fs,
                                 int(self.compared.sum()))


def seat_prediction(model: Model, grid: Grid, X: np.ndarray, *, recorded: str,
                    params: AnalysisParams, predict: Predictor,
                    restart: np.ndarray | None = None) -> Prediction:
    """
    Return the prediction to compare: the recorded one when usable, else offline.

    Parameters
    ----------
    model : Model
        The model (its channels are the first columns of ``X``, then the measured
        seat, then the recorded prediction if gridded).
    grid : Grid
        The grid (validity of every column).
    X : numpy.ndarray
        ``(n, n_columns)`` grid values after the DC blocker.
    recorded : str
        Topic of the gridded recorded prediction (``''``: none gridded).
    params : AnalysisParams
        ``prediction``, ``settle_s``, ``dc_window_s``, ``min_segment_s`` matter.
    predict : Predictor
        The offline predictor.
    restart : numpy.ndarray of bool, optional
        ``(n,)`` rows after which a recorded prediction settles again as after its own
        gap: a dead input's stretch (the node predicted from its zeros or frozen value;
        offline, the stretch is an input gap already).

    Returns
    -------
    Prediction
        ``y`` and the compared rows.

    Raises
    ------
    SignalError
        The predictor returned the wrong shape.
    """
    q = len(model.channels)
    fs, valid = grid.fs, grid.valid
    settle = settle_rows(model, params, fs)
    warnings = []
    if recorded:
        # a node's prediction also carries its DC blocker's start (from its first samples,
        # 2 T of history): compare after that too
        rec_settle = settle + (int(round(2 * params.dc_window_s * fs))
                               if params.settle_s is None else 0)
        rec_bad = ~grid.column_valid[:, q + 1]
        ok = valid & settled_rows(rec_bad if restart is None else rec_bad | restart, rec_settle)
        n_min = 2 * max(8, int(round(params.min_segment_s * fs)))
        if ok.sum() >= n_min or params.prediction != 'auto':
            in_ok = grid.column_valid[:, :q].all(axis=1)
            outputs = _every_output(model, grid, np.where(in_ok[:, None], X[:, :q], 0.0),
                                    predict)
            if outputs:   # the seat's as recorded, the other outputs offline
                outputs[model.output.name] = X[:, q + 1]
            return Prediction(X[:, q + 1], ok, 'recorded', 'recorded', recorded, rec_settle,
                              outputs=outputs)
        warnings.append(f'the recorded prediction has {ok.sum() / fs:.1f} s after its '
                        f'settling ({rec_settle / fs:.1f} s: the model and the DC '
                        f'blocker) where {n_min / fs:.1f} s are needed; predicting '
                        f'offline instead')
    in_ok = grid.column_valid[:, :q].all(axis=1)
    Xin = np.where(in_ok[:, None], X[:, :q], 0.0)
    outputs = _every_output(model, grid, Xin, predict)
    if outputs:
        y = outputs[model.output.name]
    else:
        y = np.asarray(predict(model, grid.t, Xin, fs), dtype=float).reshape(-1)
    if y.shape != (grid.n,):
        raise SignalError(f'predictor returned shape {y.shape}, expected ({grid.n},)')
    ok = valid & settled_rows(~in_ok, settle)
    engine = getattr(predict, '__qualname__', type(predict).__name__)
    return Prediction(y, ok, 'offline', engine, '', settle, warnings, outputs)


def _every_output(model: Model, grid: Grid, Xin: np.ndarray,
                  predict: Predictor) -> dict[str, np.ndarray]:
    """
    Every output's offline prediction by name, when ``predict`` is the engine (else empty).

    The seat's column is :func:`default_predictor`'s values to the bit (the same
    convolver: :func:`vibtx_ros.engine.predictor.predict_outputs`).
    """
    if predict is not default_predictor:
        return {}
    return every_output(model, grid.t, Xin, grid.fs)


def every_output(model: Model, t: np.ndarray, X: np.ndarray, fs: float) -> dict[str, np.ndarray]:
    """
    Predict every output offline with the engine (as :func:`default_predictor` the seat's).

    Parameters
    ----------
    model : Model
        The model.
    t, X, fs
        As :func:`default_predictor`.

    Returns
    -------
    dict of str to numpy.ndarray
        ``(n,)`` per output name, the seat's :func:`default_predictor`'s values to the bit
        (the same convolver, :func:`vibtx_ros.engine.predictor.predict_outputs`); empty
        for a model with one output (:func:`default_predictor` is all there is).
    """
    if len(model.outputs) < 2:
        return {}
    from vibtx_ros.engine.predictor import (  # noqa: PLC0415 -- start-up: engine.predictor
        PredictorParams, predict_outputs)

    Y = predict_outputs(model, t, X, PredictorParams(fs=float(fs)))
    return {o.name: np.ascontiguousarray(Y[:, i]) for i, o in enumerate(model.outputs)}
