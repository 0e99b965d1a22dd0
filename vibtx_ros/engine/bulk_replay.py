# SPDX-License-Identifier: Apache-2.0
"""
Replay recorded inputs as the node sees them, convolved in bulk: offline, where nothing waits.

:func:`~vibtx_ros.engine.predictor.replay_outputs` feeds every message through a
:class:`~vibtx_ros.engine.predictor.SeatPredictor` and convolves row by row, which is what
the node does and gives its values bit for bit (``vibtx predict``). A job that reads the
prediction back (the main job, ``vibtx report``) does not need those bits: it needs the
node's rows. :func:`replay_outputs_bulk` feeds the same messages through the same aligner
(the same rows, stamps, resets and settling flags), DC-blocks the same blocks of rows
(bit for bit: :meth:`~vibtx_ros.signal.highpass.DCBlocker.process` of a block is what the
row path gives), meters the same blocks, and convolves each stream segment (start to reset,
reset to reset, to the end) in one call of the FFT convolver
(:class:`~vibtx_ros.signal.convolver.StreamingConvolver`): the values equal the node's to
rounding (~1e-15 relative), not to the bit, for a fraction of the CPU.
"""

from __future__ import annotations

import numpy as np

from vibtx_ros.dynamics.model import Model
from vibtx_ros.engine.predictor import (OutputsReplay, PredictorParams, SeatPredictor,
                                        feed_recorded)

__all__ = ['replay_outputs_bulk']


class _NoRowBank:
    """The row path's convolver bank where there is none: a reset has nothing to clear."""

    def reset(self) -> None:
        """Do nothing (each segment's bulk convolvers start from rest)."""


class _BulkPredictor(SeatPredictor):
    """
    A SeatPredictor that keeps each segment's rows and convolves them in bulk.

    The aligner, the poll schedule, the settling windows and the counters are the
    base class's; only :meth:`_convolve` (row by row there) is deferred: it returns
    placeholders, and :meth:`finish` gives every row's values in order.
    """

    def __init__(self, model: Model, params: PredictorParams | None = None):
        super().__init__(model, params)
        self._rows: list[np.ndarray] = []   # the open segment's aligned rows
        self._flags: list[bool] = []        # and whether each counts into the exposure
        self._done: list[np.ndarray] = []   # the finished segments' values

    def _build_row_path(self) -> None:
        # no per-row convolvers: the segments go through :attr:`convolvers` in bulk
        self._row_bank = _NoRowBank()

    def _convolve(self, X: list[list[float]], counted: list[bool]) -> list[list[float]]:
        self._rows.append(np.array(X))
        self._flags.extend(counted)
        return [[0.0] * len(self.outputs)] * len(X)  # placeholders, never written

    def _end_block(self) -> None:
        # Called at a reset (the row path also calls it per block, from _convolve): the
        # segment ends; its last block is closed as the row path closes it.
        self._close_segment(meter_last=True)

    def _close_segment(self, meter_last: bool) -> None:
        if not self._rows:
            return
        X = np.concatenate(self._rows)
        flags = np.asarray(self._flags)
        self._rows, self._flags = [], []
        b, n = self.params.block, len(X)
        # the DC blocker per block of the row path (its sums are taken afresh per block)
        F = np.concatenate([self.highpass.process(X[i:i + b]) for i in range(0, n, b)])
        flush = np.zeros(((-n) % b, F.shape[1]))
        Fz = np.concatenate([F, flush]) if len(flush) else F
        Y = np.empty((n, len(self.outputs)))
        for j, conv in enumerate(self.convolvers):
            conv.reset()  # every segment starts from rest, as the row bank after a reset
            Y[:, j] = conv.process(Fz)[:n]
        end = n if meter_last else n - n % b  # the row path meters a block when it closes
        for i in range(0, end, b):
            c = flags[i:i + b]
            counted = True if c.all() else c
            for j, meter in enumerate(self.meters):
                meter.update(np.ascontiguousarray(Y[i:i + b, j]), counted)
        self._done.append(Y)

    def finish(self) -> np.ndarray:
        """
        Convolve the open segment and return every row's values, in the order fed.

        Its last partial block is not metered, as the row path meters a block only when
        it closes.
        """
        self._close_segment(meter_last=False)
        out = (np.concatenate(self._done) if self._done
               else np.zeros((0, len(self.outputs))))
        self._done = [out]
        return out


def replay_outputs_bulk(model: Model, streams: dict, params: PredictorParams | None = None
                        ) -> OutputsReplay:
    """
    Replay recorded inputs as the node sees them, every output, convolved in bulk.

    Parameters and returns as :func:`~vibtx_ros.engine.predictor.replay_outputs`: the same
    stamps, the same settling, resets and counters, the same exposure blocks; the values
    equal its values to rounding (~1e-15 relative), not to the bit.
    """
    pred = _BulkPredictor(model, params)
    t, _ = feed_recorded(pred, model, streams)
    Y = pred.finish()
    if len(Y) != len(t):  # every row the aligner gave is in exactly one segment
        raise AssertionError(f'bulk replay: {len(Y)} values for {len(t)} stamps')
    return OutputsReplay(t, Y, pred)
