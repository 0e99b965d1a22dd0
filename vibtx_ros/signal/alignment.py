# SPDX-License-Identifier: Apache-2.0
r"""
Stamped samples of several channels placed on one uniform time grid: the grid and its settings.

Inputs arrive as ``(stamp_s, value)`` samples, one stream per channel, at their
own (jittered) rates. Both the streaming
:class:`~vibtx_ros.signal.stream_aligner.StreamAligner` (predictor node) and the offline
:func:`~vibtx_ros.signal.gridding.align` (bag analyzer) resample them on the grid

.. math:: t_k = t_0 + k / f_s, \qquad t_0 = \lceil t_{start} f_s \rceil / f_s,

i.e. on the lattice of multiples of ``1/fs`` (s), starting at the first lattice
point where every channel has data. A channel's value at ``t_k`` is the linear
interpolation between its samples ``s_i <= t_k <= s_{i+1}``:

.. math:: x(t_k) = v_i + (v_{i+1} - v_i) \frac{t_k - s_i}{s_{i+1} - s_i}.

Bad input is counted per channel (:class:`~vibtx_ros.signal.cleaning.ChannelStats`) and
never enters the output: non-finite samples are dropped, duplicated stamps collapsed
(first kept), out-of-order stamps sorted in. An inter-sample interval longer than
``gap_factor`` times the channel's nominal (median) interval is a *gap*; gaps up
to ``max_gap_s`` are bridged by the interpolation and counted, longer ones are
never bridged (streaming: clean reset; offline: rows marked invalid).

Offline, :func:`~vibtx_ros.signal.cleaning.clean_samples` is the one place these rules
are applied to a recording (the analysis of bags and of live buffers, and ``align``): it
returns the kept samples with the same counters the streaming aligner keeps, so an
analysis report and the predictor's diagnostics count bad input under the same names.

This module holds what both aligners share: the lattice (:func:`ceil_index`,
:func:`floor_index`), the interpolation rule (:func:`on_grid_interp`, :func:`value_at`)
and the alignment settings. The rest lives beside it:

* :mod:`~vibtx_ros.signal.cleaning` - the offline rules for bad samples, the counters
  and :class:`~vibtx_ros.signal.cleaning.Stream`, the one shape of a cleaned stream;
* :mod:`~vibtx_ros.signal.gridding` - cleaned streams on one grid offline:
  :class:`~vibtx_ros.signal.gridding.Aligned`, the one grid series;
* :mod:`~vibtx_ros.signal.stream_aligner` - the streaming aligner's push and pop rules,
  on :mod:`~vibtx_ros.signal.aligner_state` (its settings, buffers and counters).

Times are in s, rates in Hz. Nothing here reads a clock: the caller passes
``now_stamp_s``.
"""

from __future__ import annotations

import math
from bisect import bisect_left

import numpy as np

from vibtx_ros.errors import SignalError
from vibtx_ros.signal.shared_settings import (MAX_GAP_S, MAX_INPUT_RATE_HZ, MAX_LATENCY_S,
                                              ON_SILENT, SILENT_POLICY)

__all__ = ['GRID_TOL', 'MAX_GAP_S', 'MAX_INPUT_RATE_HZ', 'MAX_LATENCY_S', 'ON_SILENT',
           'SILENT_POLICY', 'ceil_index', 'check_positive', 'check_rate', 'floor_index',
           'on_grid_interp', 'value_at']

# ON_SILENT and the alignment settings the predictor and the analysis expose are defined in
# vibtx_ros.signal.shared_settings (without numpy, for the node's start).
GRID_TOL = 1e-6      # fraction of a grid period within which a stamp is "on" a grid point


def ceil_index(t: float, fs: float) -> int:
    """First grid index ``n`` with ``n / fs >= t`` (up to :data:`GRID_TOL`)."""
    return int(math.ceil(t * fs - GRID_TOL))


def floor_index(t: float, fs: float) -> int:
    """Last grid index ``n`` with ``n / fs <= t`` (up to :data:`GRID_TOL`)."""
    return int(math.floor(t * fs + GRID_TOL))


def check_rate(fs: float) -> float:
    """
    Return the grid rate ``fs`` as a float, Hz.

    Raises
    ------
    SignalError
        ``fs`` is not positive and finite.
    """
    fs = float(fs)
    if not (math.isfinite(fs) and fs > 0):
        raise SignalError(f'grid rate fs={fs!r} Hz must be positive and finite')
    return fs


def check_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """
    Return the duration ``value`` (s) as a float, named ``name`` in the error.

    Raises
    ------
    SignalError
        ``value`` is not finite and > 0 (``>= 0`` with ``allow_zero``).
    """
    value = float(value)
    ok = value >= 0 if allow_zero else value > 0
    if not (math.isfinite(value) and ok):
        bound = '>= 0' if allow_zero else '> 0'
        raise SignalError(f'{name}={value!r} s must be finite and {bound}')
    return value


def on_grid_interp(t: np.ndarray, s: np.ndarray, v, tol_s: float) -> np.ndarray:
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


def value_at(s: list[float], v: list[float], t: float, tol_s: float) -> float:
    """
    :func:`on_grid_interp` at one stamp ``t``, in Python floats (the streaming hot path).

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
    if n > 1:  # the samples on the row, as on_grid_interp's clipped searchsorted finds them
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
