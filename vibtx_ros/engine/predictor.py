# SPDX-License-Identifier: Apache-2.0
"""
The seat predictor engine: stamped inputs in, predicted seat acceleration out (every output).

``config -> Model -> FRFs -> impulse responses -> streaming convolution
-> seat acceleration -> ISO 2631-1 exposure``, with no clock and no ROS: the
seat_predictor node and ``vibtx predict`` both drive this class, so a bag
replayed offline gives bit for bit what the node publishes.

Each grid row ``t_k`` (uniform at ``fs``) gets one prediction,
stamped ``t_k``: the seat acceleration that the inputs up to ``t_k`` cause.
A prediction leaves with the input that completes its row (no block wait: the
zero-latency convolver, :class:`~vibtx_ros.signal.convolver.ZeroLatencyConvolver`,
applies the first ``block`` taps per row and the rest in FFT partitions of
``block`` delayed by one block; the DC blocker runs per row with the running sums
of its block, the exposure is metered per block). ``block`` trades the head's
per-row dot product against the partitions' FFTs: CPU, not latency.
:func:`predict_series` (offline, nothing waits) convolves in bulk.

Every output of the model (:attr:`~vibtx_ros.dynamics.model.Model.outputs`: the seat's
vertical first, then e.g. its fore-aft and the floor under it) has its own impulse responses
(:attr:`SeatPredictor.irs`) and convolvers, fed the same DC-blocked rows:
:meth:`SeatPredictor.feed_all` / :meth:`~SeatPredictor.poll_all` give ``(t, Y)`` with one
column per output, :meth:`~SeatPredictor.feed` / :meth:`~SeatPredictor.poll` the first
column, :meth:`~SeatPredictor.feed_rows` / :meth:`~SeatPredictor.poll_rows` the rows as
lists of Python floats (the node's path: no numpy array per row; all of them the same
floats), :func:`predict_outputs` and :func:`replay_outputs` the bulk and replay forms. Every
output's exposure is metered with its axis' weighting and k (Wk for z, Wd and 1.4 for x and
y: :meth:`SeatPredictor.output_exposures`); :meth:`SeatPredictor.exposure` is the first's,
and :meth:`SeatPredictor.seat_axes` the Directive's exposure over the seat's predicted axes
with the deciding axis and the predicted SEAT % (:mod:`vibtx_ros.engine.predicted_axes`).
:func:`prediction_topics` groups the outputs by their prediction topic, one message field
each.

Every input channel first goes through the DC blocker
(:mod:`vibtx_ros.signal.highpass`, 10 s averages): gravity, bias, tilt and a
load pin's static load never reach the model, and the prediction is the
dynamic seat acceleration (no gravity; published and recorded with g on z by default,
``include_gravity``: :func:`vibtx_ros.engine.rep145.with_gravity`). After the start the
prediction settles for the model's own 1 % settling (:func:`model_settling_s`, from its slowest
decay rate) plus the DC estimate's 20 s of history; after a reset (gap, stamp
jump) for the model's settling (the DC blocker keeps its state). Predictions in those
windows are returned and published, flagged (:attr:`SeatPredictor.settling`),
and kept out of the exposure (a_w, VDV, A(8)), which continues across resets;
the excluded time is in :meth:`SeatPredictor.exposure` (``excluded_s``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from vibtx_ros.dynamics.frf_model import measured_model
from vibtx_ros.dynamics.model import Model
from vibtx_ros.errors import BagError, ConfigError
from vibtx_ros.engine.predicted_axes import PredictedAxes, predicted_axes
from vibtx_ros.engine.predictor_settings import (FRAME_ID, INPUT_QOS, MODEL_CONFIG, NODE_SETTINGS,
                                          SETTINGS, PredictorParams)
from vibtx_ros.signal.alignment import GRID_TOL
from vibtx_ros.signal.convolver import StreamingConvolver, ZeroLatencyBank, ZeroLatencyConvolver
from vibtx_ros.signal.highpass import DCBlocker
from vibtx_ros.signal.impulse import impulse_response
from vibtx_ros.signal.stream_aligner import StreamAligner
from vibtx_ros.sensors.axes import axis_sources
from vibtx_ros.sensors.layout import sensor_layout
from vibtx_ros.signal.iso2631 import Exposure, ExposureMeter, band_limit
from vibtx_ros.signal.whole_body import AXES

__all__ = ['FRAME_ID', 'INPUT_QOS', 'MODEL_CONFIG', 'NODE_SETTINGS', 'SETTINGS', 'OutputsReplay',
           'PredictorParams', 'SeatPredictor', 'load_predictor_model', 'model_settling_s',
           'predict_outputs', 'predict_series', 'Replay', 'replay', 'replay_outputs']

_EMPTY = (np.zeros(0), np.zeros(0))
_NO_ROWS: tuple[tuple, tuple] = ((), ())  # feed_rows' and poll_rows' "no prediction"


def load_predictor_model(model_config: str, frf_file: str = '') -> Model:
    """
    Load the model the predictor runs: a config's model, or measured FRFs to the seat.

    Parameters
    ----------
    model_config : str
        Config name (``'rear_mounted.yaml'``) or path.
    frf_file : str
        UFF 58 file with measured FRFs from every input DoF to the seat; when
        given, the model is the FRF model of those FRFs
        (:func:`~vibtx_ros.dynamics.frf_model.measured_model`; ``model_config``
        still declares the inputs and their topics).

    Returns
    -------
    Model
        The model.
    """
    from vibtx_ros.dynamics.config import load_model  # noqa: PLC0415 -- start-up: dynamics.config
    model = load_model(model_config)
    sensor_layout(model)  # the mountings, checked against their message types at load
    if frf_file:
        from vibtx_ros.dynamics.uff import read_uff58  # noqa: PLC0415 -- start-up: dynamics.uff
        model = measured_model(model, read_uff58(frf_file))
    return model


def model_settling_s(model: Model, fs: float) -> float:
    r"""
    Time for a start transient of the model to fall to 1 %, s (between 1 and 30 s).

    :math:`\ln 100 / \sigma_{min}` with :math:`\sigma_{min}` the slowest decay
    rate of the state space; for an FRF model (no poles) the length of its
    impulse responses to a 1 % tail.

    Parameters
    ----------
    model : Model
        The model.
    fs : float
        Sample rate, Hz (FRF models).
    """
    rates = model.decay_rates()
    if rates is None:
        t = impulse_response(model, fs, tol=1e-2, max_taps=int(30 * fs)).duration_s
    else:
        rates = rates[rates > 0]
        t = math.log(100.0) / float(rates.min()) if rates.size else 1.0
    return min(max(t, 1.0), 30.0)


class SeatPredictor:
    """
    Streaming seat-acceleration predictor.

    Parameters
    ----------
    model : Model
        The coupled model (inputs, output and FRFs).
    params : PredictorParams
        Settings.
    """

    def __init__(self, model: Model, params: PredictorParams | None = None):
        self.params = params or PredictorParams()
        self.model = model
        p = self.params
        if not model.channels:
            raise ConfigError(f'model {model.name!r} declares no inputs (inputs: []): there is '
                              'nothing to predict the seat from; declare its input topics')
        self.ir = impulse_response(model, p.fs, tol=p.ir_tolerance,
                                   max_taps=int(p.max_ir_s * p.fs))
        #: every output's impulse responses, the first (the seat's vertical) :attr:`ir`
        self.irs = (self.ir,) + tuple(
            impulse_response(model, p.fs, tol=p.ir_tolerance, max_taps=int(p.max_ir_s * p.fs),
                             output=o) for o in model.outputs[1:])
        self.outputs = model.outputs
        self._axis_sources = axis_sources(model)  # which output is which seat axis, the floor
        self.channels = model.channels
        self._index = {ch.name: k for k, ch in enumerate(self.channels)}
        self.aligner = StreamAligner(
            len(self.channels), p.fs, max_latency_s=p.max_latency_s,
            max_gap_s=p.max_gap_s, on_silent=p.on_silent,
            max_input_rate_hz=p.max_input_rate_hz, names=[c.name for c in self.channels])
        self.convolver = StreamingConvolver(self.ir.h, p.block)   # bulk (predict_series)
        # the other outputs' convolvers, fed the same filtered rows
        self.convolvers = (self.convolver,) + tuple(StreamingConvolver(ir.h, p.block)
                                                    for ir in self.irs[1:])
        self._build_row_path()  # streaming, per row (the bulk replay's has none)
        self._empty = (np.zeros(0), np.zeros((0, len(self.outputs))))
        self.highpass = DCBlocker(p.fs, len(self.channels), p.dc_window_s)
        self._model_settle: float | None = None
        self.meter = ExposureMeter(p.fs, kind='Wk', k=1.0, exposure_s=p.exposure_s)
        #: every output's meter, its axis' weighting and k (the first: :attr:`meter`)
        self.meters = (self.meter,) + tuple(
            ExposureMeter(p.fs, kind=AXES[o.axis][0], k=AXES[o.axis][1], exposure_s=p.exposure_s)
            for o in model.outputs[1:])
        self._settle_for = self.settling_times()['start_s']  # next stream's settling, s
        self._settle_until = math.nan  # stamp from which predictions count, s
        self._settling = False         # the last prediction was in a settling window
        # rows of the current block (since the start or the last reset): the DC blocker's
        # sums and the exposure meter work per block, whatever the chunks the aligner gives
        self._n_rows = 0
        self._block_len = self.convolver.block  # the row convolvers' (the same rule)
        self._block_rows: list[list[float]] = []  # every output's value, per row of the block
        self._block_counted: list[bool] = []
        self._reach = [-math.inf] * len(self.channels)  # newest stamp of each channel
        self._due_late = -np.inf  # stamp at which the next row's latency runs out, s
        self._latest = -math.inf  # newest input stamp, s
        self._due = -np.inf      # stamp at which the next poll is worth making, s
        self.resets = 0
        self._last_in = [-math.inf] * len(self.channels)  # stamp of each channel's last sample
        self._events: deque = deque(maxlen=256)  # AlignEvents; bounded: read by events()
        self.published = 0
        #: blocks ended since the start (a block's last row, or a reset): the node's
        #: ``publish: block`` sends the rows it holds when this changes
        self.blocks_ended = 0
        self.last_reset = ''

    def _build_row_path(self) -> None:
        """Build the per-row zero-latency convolvers :meth:`_convolve` pushes rows through."""
        block = self.params.block
        self.row_convolver = ZeroLatencyConvolver(self.ir.h, block)
        self.row_convolvers = (self.row_convolver,) + tuple(
            ZeroLatencyConvolver(ir.h, block) for ir in self.irs[1:])
        self._row_bank = ZeroLatencyBank(self.row_convolvers)  # one input history for all

    # -- description -------------------------------------------------------------------
    @property
    def model_name(self) -> str:
        """Name of the model."""
        return self.model.name

    @property
    def inputs(self):
        """The model's input declarations."""
        return self.model.inputs

    @property
    def output_topic(self) -> str:
        """Topic of the prediction."""
        return self.model.output.topic

    @property
    def weighting_note(self) -> str:
        """
        The warning of a grid below 200 Hz: the exposure's band ends at ``fs / 2``.

        ``''`` from 200 Hz up (:func:`vibtx_ros.signal.iso2631.band_limit`).
        """
        bl = band_limit(self.params.fs)
        return '' if bl is None else bl.message()

    @property
    def ir_info(self) -> dict:
        """Impulse-response length (taps, s) and its truncation error bound."""
        return {'n_taps': int(self.ir.n_taps), 'length_s': float(self.ir.duration_s),
                'error_bound': float(np.max(self.ir.error_bound))}

    def ir_summary(self) -> str:
        """
        Say in one sentence how long the impulse responses are and what limits them.

        The length makes the causal tail of every channel's response smaller than
        ``ir_tolerance`` (relative L2). A channel whose FRF does not roll off (a force
        input whose inertance stays flat: hitch ``force.x``, ``torque.y``) also has a
        response before t = 0 that a causal FIR cannot hold; that residual is named
        with its channel: more taps do not reduce it, a higher ``fs`` does.

        Returns
        -------
        str
            The sentence the node logs at start.
        """
        ir, p = self.ir, self.params
        tol = p.ir_tolerance
        tail = ir.tail_error
        acausal = (np.zeros(len(ir.channels)) if ir.acausal_error is None
                   else np.asarray(ir.acausal_error))
        head = (f'impulse responses {ir.n_taps} taps ({ir.duration_s:.2f} s) at '
                f'{p.fs:g} Hz, block {p.block} samples')
        over = [f'{c} {e:.1e}' for c, e in zip(ir.channels, tail, strict=True) if e > tol]
        tail_words = (f'causal tail below ir_tolerance={tol:.1e} on every channel'
                      if not over else f'causal tail above ir_tolerance={tol:.1e} on '
                      f'{", ".join(over)} (the FIR length limit)')
        flat = [f'{c} {e:.1e}' for c, e in zip(ir.channels, acausal, strict=True) if e > tol]
        if not flat:
            return f'{head}: {tail_words}'
        return (f'{head}: {tail_words}; the channels whose response does not roll off keep '
                f'a non-causal residual ({", ".join(flat)}, relative L2) that more taps do '
                'not reduce (a higher fs does)')

    def settling_times(self) -> dict:
        """
        How long predictions settle, s: after the start and after a reset.

        ``reset_s``: :func:`model_settling_s` (the convolution restarts from
        rest; the DC blocker keeps its state); ``start_s``: that plus the DC
        blocker's history (:attr:`~vibtx_ros.signal.highpass.DCBlocker.settling_s`).
        """
        if self._model_settle is None:
            self._model_settle = model_settling_s(self.model, self.params.fs)
        return {'start_s': self.highpass.settling_s + self._model_settle,
                'reset_s': self._model_settle}

    @property
    def settling(self) -> bool:
        """Whether the newest prediction lies in a settling window (not counted)."""
        return self._settling

    @property
    def latest_stamp(self) -> float:
        """Newest input stamp seen, s (``-inf`` before the first)."""
        return self._latest

    def channel_index(self, name: str) -> int:
        """Column of channel ``name``."""
        return self._index[name]

    def configure(self, **changes) -> None:
        """
        Change the settings that may change at run time, without rebuilding the FIRs.

        Parameters
        ----------
        **changes
            Settings whose :data:`SETTINGS` entry is ``runtime`` (``max_latency_s``,
            ``max_gap_s``, ``on_silent``, ``exposure_s``).

        Raises
        ------
        ConfigError
            A setting that shapes the impulse responses or buffers (restart to change it),
            or a value outside its range (:class:`~vibtx_ros.settings.SettingError`).
        """
        fixed = [n for n in changes if n not in SETTINGS or not SETTINGS[n].runtime]
        if fixed:
            raise ConfigError(f'{", ".join(fixed)}: not a setting that can change while the '
                              f'predictor runs (those are '
                              f'{", ".join(s.name for s in SETTINGS if s.runtime)})')
        self.params = replace(self.params, **changes)
        a = self.aligner
        a.max_latency_s = self.params.max_latency_s
        a.max_gap_s = self.params.max_gap_s
        a.on_silent = self.params.on_silent
        for meter in self.meters:
            meter.exposure_s = self.params.exposure_s

    # -- data path ---------------------------------------------------------------------
    def feed(self, k: int, stamp_s: float, value: float) -> tuple[np.ndarray, np.ndarray]:
        """
        Add one sample and return the first output's predictions it completes.

        :meth:`feed_all` with the seat's vertical only: ``t`` and ``Y[:, 0]``.
        """
        t, Y = self.feed_all(k, stamp_s, value)
        return t, Y[:, 0]

    def feed_all(self, k: int, stamp_s: float, value: float) -> tuple[np.ndarray, np.ndarray]:
        """
        Add one sample and return the predictions it completes, every output.

        Polls the aligner only when every channel's newest stamp reaches the next
        grid row (the row can be complete) or that row's latency runs out, so the
        work per sample stays small and the schedule depends on the data alone: the
        node (per message) and :func:`replay` (per recorded message) make the same
        calls and publish the same values bit for bit.

        Parameters
        ----------
        k : int
            Channel index.
        stamp_s : float
            Sample stamp, s.
        value : float
            Sample value (channel unit).

        Returns
        -------
        t : numpy.ndarray
            Prediction stamps (s), often empty.
        Y : numpy.ndarray
            ``(len(t), len(outputs))`` values (m/s^2), in :attr:`outputs` order.
        """
        t, rows = self.feed_rows(k, stamp_s, value)
        return (np.array(t), np.array(rows)) if t else self._empty

    def feed_rows(self, k: int, stamp_s: float, value: float
                  ) -> tuple[list[float], list[list[float]]]:
        """
        Add one sample; return the predictions it completes as Python floats (the node's path).

        :meth:`feed_all`'s predictions, the same floats, as lists (no numpy array per
        row): ``t`` the stamps (s, often empty), ``Y`` one list per stamp of every
        output's value (m/s^2, :attr:`outputs` order).
        """
        latest = self._latest
        aligner = self.aligner
        self._last_in[k] = stamp_s
        if not aligner.push_unless_reset(k, stamp_s, value):
            # This sample resets the stream (the aligner's own rule: jump back, long
            # gap, return of a silent input). Predict what the old stream holds first,
            # so none of it is lost; then restart the clock and the poll schedule from
            # the new stream, whose only sample this is (a schedule kept from the old
            # stream, e.g. 100 s ahead after a stamp jump, would never poll again).
            t0, y0 = self.poll_rows(latest) if latest != -math.inf else _NO_ROWS
            aligner.push(k, stamp_s, value)
            self._latest = stamp_s
            t1, y1 = self.poll_rows(stamp_s)
            return [*t0, *t1], [*y0, *y1]
        if stamp_s > latest and stamp_s != math.inf:
            self._latest = latest = stamp_s
        if latest >= self._due and (latest >= self._due_late
                                    or min(self._last_in) >= self._due):
            return self.poll_rows(latest)
        return _NO_ROWS

    def poll(self, now_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Return the first output's predictions that are ready (:meth:`poll_all`, column 0)."""
        t, Y = self.poll_all(now_s)
        return t, Y[:, 0]

    def poll_all(self, now_s: float) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the predictions that are ready, every output.

        Parameters
        ----------
        now_s : float
            Current time on the stamps' clock, s.

        Returns
        -------
        t : numpy.ndarray
            Stamps of the predictions, s (grid rows).
        Y : numpy.ndarray
            ``(len(t), len(outputs))`` predicted accelerations, m/s^2 (column 0: the
            seat's vertical).
        """
        t, rows = self.poll_rows(now_s)
        return (np.array(t), np.array(rows)) if t else self._empty

    def poll_rows(self, now_s: float) -> tuple[list[float], list[list[float]]]:
        """Return the predictions that are ready as Python floats (:meth:`poll_all`'s, lists)."""
        aligner = self.aligner
        ts, X = aligner.pop_rows(now_s)
        for ev in aligner.events() if aligner._events else ():  # no list built per row
            self._events.append(ev)
            if ev.kind == 'reset':
                # The history before a reset belongs to another stream: start from rest.
                self.last_reset = ev.reason
                self.resets += 1
                self._end_block()  # the old stream's last rows: into the meter and DC window
                self._row_bank.reset()  # every row convolver
                self._settle_for = self.settling_times()['reset_s']
                self._settle_until = math.nan
        if not ts:
            self._schedule()
            return _NO_ROWS
        if not math.isfinite(self._settle_until):  # first rows of a stream
            self._settle_until = ts[0] + self._settle_for
        since = self._settle_until - 1e-9 / self.params.fs
        counted = [s >= since for s in ts]
        y = self._convolve(X, counted)
        self._schedule()
        self._settling = not counted[-1]
        self.published += len(y)
        return ts, y

    def _schedule(self) -> None:
        # Next poll when every input reaches the next grid row, or its latency runs out.
        a = self.aligner
        n = a._n_next  # next_stamp_s, without the property: once per row
        if n is None:
            self._due = self._due_late = -np.inf  # not started: poll on every sample
        else:
            nxt = n / a.fs
            tol = GRID_TOL / self.params.fs
            self._due = nxt - tol
            self._due_late = nxt + self.params.max_latency_s - tol

    def _convolve(self, X: list[list[float]], counted: list[bool]) -> list[list[float]]:
        # Row by row: each row's prediction leaves with it. Every row takes the same path
        # whatever chunks the rows came in (the node hears its inputs in any interleaving,
        # the offline replay in receive order), and the blocks of the DC blocker's sums,
        # the convolver's partitions and the meter start at the same rows, so both give
        # the same values bit for bit. In Python floats: a poll brings a row or two.
        # Every output's convolver takes the same filtered row; the exposure meters the first.
        b = self._block_len
        hp, push = self.highpass.row, self._row_bank.push
        rows = []
        n = self._n_rows
        block_rows, block_counted = self._block_rows, self._block_counted
        for x, c in zip(X, counted, strict=True):
            ys = push(hp(x))  # every output's
            rows.append(ys)
            block_rows.append(ys)
            block_counted.append(c)
            n += 1
            if n == b:
                self._n_rows = n
                self._end_block()  # new lists for the next block
                n = 0
                block_rows, block_counted = self._block_rows, self._block_counted
        self._n_rows = n
        return rows

    def _end_block(self) -> None:
        # The block's rows enter the DC blocker's window and the exposure meters.
        self.blocks_ended += 1
        self.highpass.close_block()
        if self._block_rows:
            counted = True if all(self._block_counted) else np.array(self._block_counted)
            Y = np.array(self._block_rows)  # (rows, outputs): each meter its column
            for k, meter in enumerate(self.meters):
                meter.update(np.ascontiguousarray(Y[:, k]), counted)
        self._block_rows, self._block_counted, self._n_rows = [], [], 0

    def events(self) -> list:
        """
        Return and clear the stream events (starts, resets, silent inputs ...).

        Returns
        -------
        list of AlignEvent
            ``kind``, ``stamp_s``, ``channel``, ``reason``; ``str(event)`` is the line
            to log (:func:`vibtx_ros.engine.health.event_severity` says at which level).
        """
        out = list(self._events)
        self._events.clear()
        return out

    # -- health ------------------------------------------------------------------------
    def exposure(self) -> Exposure:
        """ISO 2631-1 values of the predicted seat acceleration so far (with ``level``)."""
        return self.meter.metrics()

    def output_exposures(self) -> dict[str, Exposure]:
        """Return every output's ISO 2631-1 values so far (its axis' weighting: Wk z; Wd x, y)."""
        return {o.name: m.metrics() for o, m in zip(self.outputs, self.meters, strict=True)}

    def seat_axes(self) -> PredictedAxes:
        """
        Return the Directive's exposure over the seat's predicted axes and the predicted SEAT %.

        Returns
        -------
        PredictedAxes
            The deciding axis, A(8) and VDV(8) of the axes the model predicts, the axes it
            cannot (with why), SEAT % when the model predicts the floor under the seat.
        """
        return predicted_axes(self._axis_sources, self.output_exposures(),
                              self.params.exposure_s)

    def health(self, now_s: float) -> dict:
        """
        Per-input cumulative counters and where each input's stamps are.

        ``received`` counts messages; ``dropped``, ``nonfinite``, ``late`` samples
        (summed over the input's channels); ``newest_stamp`` is the stamp of the
        input's last finite sample (``-inf``: none) and ``stamp_lag_s`` how far it is
        behind the input that is furthest ahead, s.
        """
        stats = self.aligner.stats
        silent = set(self.aligner.silent_channels(now_s)) if np.isfinite(now_s) else set()
        last = [s if math.isfinite(s) else -math.inf for s in self._last_in]
        front = max(last)
        out = {}
        for inp in self.inputs:
            ks = [self._index[ch.name] for ch in inp.channels]
            cs = [stats.channels[k] for k in ks]
            rate = cs[0].nominal_interval_s
            newest = max(last[k] for k in ks)
            lag = front - newest if newest > -math.inf else 0.0
            out[inp.name] = {
                'received': cs[0].received,
                'rate_hz': round(1.0 / rate, 3) if rate and np.isfinite(rate) else 0.0,
                'dropped': sum(c.dropped for c in cs),
                'nonfinite': sum(c.nonfinite for c in cs),
                'late': sum(c.late for c in cs),
                'reordered': cs[0].reordered,
                'gaps': cs[0].gaps,
                'long_gaps': cs[0].long_gaps,
                'silent': any(k in silent for k in ks) or cs[0].received == 0,
                'newest_stamp': newest,
                'stamp_lag_s': max(0.0, lag),
            }
        return out

    def waiting_for(self) -> str:
        """Why no prediction can be made now, in the user's words ('' when it can)."""
        a = self.aligner
        names = [ch.name for ch in self.channels]
        if a.broken:
            who = ', '.join(names[k] for k in a.stopped_by)
            return (f'stopped: {who} went silent (on_silent={a.on_silent}); the stream '
                    'restarts when it sends again' + self._skew_hint())
        empty = a.empty_channels()
        if not a.started:
            if empty:
                return ('waiting for ' + ', '.join(names[k] for k in empty) + ': no usable '
                        '(finite, in-order) samples since the last reset'
                        + (f' ({self.last_reset})' if self.last_reset else ''))
            return 'starting: every input has data, the grid starts within max_latency'
        seen = a.newest_stamps()
        stamps = ', '.join(f'{names[k]} {"-" if s is None else format(s, ".3f")} s'
                           for k, s in enumerate(seen))
        return (f'waiting for every input to reach grid row t={a.next_stamp_s:.3f} s '
                f'(newest stamps: {stamps})' + self._skew_hint())

    def _skew_hint(self) -> str:
        """Name an input whose newest stamp trails the others by more than max_latency_s."""
        seen = [(k, s) for k, s in enumerate(self.aligner.newest_stamps()) if s is not None]
        if len(seen) < 2:
            return ''
        front = max(s for _, s in seen)
        lim = self.params.max_latency_s
        behind = [(self.channels[k].name, front - s) for k, s in seen if front - s > lim]
        if not behind:
            return ''
        who = ', '.join(f'{n} {d:.3f} s' for n, d in behind)
        return (f'; stamps behind the newest input by more than max_latency_s={lim:g} s: '
                f'{who} (a fixed clock offset? fix that sensor clock or set max_latency_s '
                'above it; vibtx predict corrects it offline)')

    def stream_stats(self) -> dict:
        """Stream counters: predictions published, resets, breaks."""
        s = self.aligner.stats
        return {'published': self.published, 'resets': s.resets, 'breaks': s.breaks,
                'publishing': not self.aligner.broken and self.published > 0,
                'last_reset': self.last_reset, 'settling': self._settling,
                'settle_until': self._settle_until, 'excluded_s': self.meter.excluded_s}


def predict_series(model: Model | SeatPredictor, t: np.ndarray, X: np.ndarray,
                   params: PredictorParams | None = None) -> np.ndarray:
    """
    Predict the seat acceleration for inputs already on the uniform grid.

    Parameters
    ----------
    model : Model or SeatPredictor
        The model, or a fresh predictor of it (its FIRs already designed).
    t : numpy.ndarray
        Grid stamps, s, ``(n,)`` (uniform at ``params.fs``).
    X : numpy.ndarray
        Channel values, ``(n, n_channels)`` in ``model.channels`` order.
    params : PredictorParams, optional
        Settings (only ``fs``, ``ir_tolerance``, ``block`` matter).

    Returns
    -------
    numpy.ndarray
        ``(n,)`` predicted seat acceleration, m/s^2, aligned with ``t``: the
        convolution is flushed with zeros so every row gets its value.

    Notes
    -----
    The inputs go to the impulse responses as they are: the streaming path's
    DC blocker (:attr:`SeatPredictor.highpass`) is the caller's to apply
    (:func:`vibtx_ros.signal.highpass.highpass`), as the analyzer does. Nothing
    waits here, so the rows go through the convolver in bulk (one call: batched
    transforms, an FFT over the blocks for long FIRs), 5-7x faster than the node's
    row-by-row path; the values equal the node's convolution to rounding (~1e-15
    relative), not to the bit: :func:`replay` is the node's path.
    """
    pred = model if isinstance(model, SeatPredictor) else SeatPredictor(model, params)
    X = np.asarray(X, dtype=float)
    n = X.shape[0]
    conv = pred.convolver
    flush = np.zeros(((-n) % conv.block, X.shape[1]))  # the last block completes
    return conv.process(np.concatenate([X, flush]) if len(flush) else X)[:n]


def predict_outputs(model: Model | SeatPredictor, t: np.ndarray, X: np.ndarray,
                    params: PredictorParams | None = None) -> np.ndarray:
    """
    Predict every output for inputs already on the uniform grid (bulk, as :func:`predict_series`).

    Returns
    -------
    numpy.ndarray
        ``(n, len(model.outputs))`` m/s^2, column 0 :func:`predict_series`' values.
    """
    pred = model if isinstance(model, SeatPredictor) else SeatPredictor(model, params)
    X = np.asarray(X, dtype=float)
    n = X.shape[0]
    cols = []
    for conv in pred.convolvers:
        flush = np.zeros(((-n) % conv.block, X.shape[1]))
        cols.append(conv.process(np.concatenate([X, flush]) if len(flush) else X)[:n])
    return np.stack(cols, axis=1)


class Replay(NamedTuple):
    """What :func:`replay` returns: the predictions and the predictor that made them."""

    t: np.ndarray
    """Stamps of the predictions, s."""
    y: np.ndarray
    """Predicted seat acceleration, m/s^2."""
    predictor: SeatPredictor
    """The predictor, for its counters (:meth:`SeatPredictor.stream_stats`, exposure)."""


class OutputsReplay(NamedTuple):
    """What :func:`replay_outputs` returns: every output's predictions and the predictor."""

    t: np.ndarray
    """Stamps of the predictions, s."""
    Y: np.ndarray
    """``(len(t), len(outputs))`` predicted accelerations, m/s^2, in ``model.outputs`` order."""
    predictor: SeatPredictor
    """The predictor, for its counters."""


def replay(model: Model, streams: dict, params: PredictorParams | None = None) -> Replay:
    """
    Replay recorded inputs as the node sees them: the first output (:func:`replay_outputs`).

    Returns
    -------
    Replay
        ``(t, y, predictor)``, ``y`` the seat's vertical, column 0 of
        :func:`replay_outputs`' ``Y``.
    """
    t, Y, pred = replay_outputs(model, streams, params)
    return Replay(t, np.ascontiguousarray(Y[:, 0]), pred)


def replay_outputs(model: Model, streams: dict, params: PredictorParams | None = None
                   ) -> OutputsReplay:
    """
    Replay recorded inputs through a :class:`SeatPredictor` exactly as the node sees them.

    Every message is fed in receive order (ties: topic order, then message
    order), each of its channels with :meth:`SeatPredictor.feed`, which is what
    the node's subscription callbacks do, so the result is bit for bit what the
    node publishes for the same message sequence.

    Parameters
    ----------
    model : Model
        The model.
    streams : mapping of str to StampedSeries
        ``topic -> series`` (:class:`vibtx_ros.bagio.StampedSeries`: stamps,
        values, fields, receive times) for every input topic of the model, e.g.
        :func:`vibtx_ros.bagio.read_fields`' topics, holding the fields of each
        input's reading in the model's sensor layout
        (:meth:`~vibtx_ros.sensors.layout.SensorLayout.reading`; its mounting is applied
        here).
    params : PredictorParams, optional
        Settings.

    Returns
    -------
    OutputsReplay
        ``(t, Y, predictor)``: the stamps (s) and values (m/s^2, every output) of the
        predictions and the predictor, for its counters.

    Raises
    ------
    BagError
        An input topic is missing, or a message's orientation is refused
        (``gravity: orientation``; named with its first stamp).
    """
    pred = SeatPredictor(model, params)
    t, Y = feed_recorded(pred, model, streams)
    return OutputsReplay(t, Y, pred)


def feed_recorded(pred: SeatPredictor, model: Model, streams: dict
                  ) -> tuple[np.ndarray, np.ndarray]:
    """
    Feed recorded messages to a predictor in the node's order and collect what it returns.

    Every message in receive order (ties: topic order, then message order), each of its
    channels with :meth:`SeatPredictor.feed_rows`: what the node's subscription callbacks do.
    :func:`replay_outputs` and :func:`vibtx_ros.engine.bulk_replay.replay_outputs_bulk`
    share it.

    Returns
    -------
    t, Y : numpy.ndarray
        The stamps (s) and values (``(len(t), len(outputs))``, m/s^2) the predictor gave.

    Raises
    ------
    BagError
        An input topic is missing, or a message's orientation is refused.
    """
    layout = sensor_layout(model)
    per_topic = []
    for j, inp in enumerate(model.inputs):
        if inp.topic not in streams:
            raise BagError(f'input {inp.name!r}: topic {inp.topic!r} is not in the bag '
                           f'(topics: {sorted(streams)})')
        series = layout.reading(inp).series(streams[inp.topic])  # the channels, mounting applied
        ks = [pred.channel_index(ch.name) for ch in inp.channels]
        per_topic.append((series.receive_times, series.stamps, series.values, ks, j))
    # each message's stamp and values as Python floats, converted once (float() of each
    # element is the same value): the loop below then indexes lists
    rows = [(np.asarray(p[1]).tolist(), np.asarray(p[2]).tolist(), p[3]) for p in per_topic]
    recv = np.concatenate([p[0] for p in per_topic])
    topic = np.concatenate([np.full(len(p[0]), p[4]) for p in per_topic])
    row = np.concatenate([np.arange(len(p[0])) for p in per_topic])
    order = np.lexsort((row, topic, recv))
    ts, ys = [], []
    feed = pred.feed_rows  # feed_all's floats as lists: one array at the end
    for j, i in zip(topic[order].tolist(), row[order].tolist(), strict=True):
        stamps, vals, ks = rows[j]
        st, vi = float(stamps[i]), vals[i]
        for c, k in enumerate(ks):
            t, y = feed(k, st, float(vi[c]))
            if t:
                ts += t
                ys += y
    t = np.array(ts) if ts else np.zeros(0)
    Y = np.array(ys) if ys else np.zeros((0, len(pred.outputs)))
    return t, Y
