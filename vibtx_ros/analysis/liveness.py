# SPDX-License-Identifier: Apache-2.0
"""
Every measured signal checked for life: dead, constant, clipped, not excited.

:func:`signal_state` judges one gridded column over the compared rows, before the DC
blocker (a stuck sensor reads a constant, gravity included):

* **dead**: every value exactly zero (a disconnected sensor, a zero-filled topic);
* **constant**: a spread below ``1e-9`` of the level (a frozen driver, a stuck value);
* **clipped**: at least :data:`CLIP_SHARE` of the values sit exactly at the largest or
  the smallest value (a saturated range: the peaks are cut, the spectrum is distorted);
* **not excited** (the measured seat only, against the prediction): an r.m.s. (mean
  removed) below :data:`MIN_SEAT_RATIO` of the predicted seat's (wrong units, a sensor
  on the floor, not on the seat).

The inputs get the same checks as the measured seat: a dead or constant input is left
out of the estimates (:func:`vibtx_ros.analysis.compare.live_channels`), a clipped one
is a warning. A dead, constant or not excited measured seat is an error for the
comparison and "no measurement" for its exposure, never "OK"; so is a dead or constant
prediction (``sensor=False``: its reason asks after no sensor) for its exposure, the
measured exposure kept (:mod:`vibtx_ros.analysis.pipeline`).

:func:`dead_stretches` finds a signal that dies part-way through a drive (a loose
connector, an IMU frozen at its last value, a wheel accelerometer that drops to 0): a
run of at least :data:`STUCK_S` of one value (within the tolerance of **constant**) on
the raw grid. The analysis leaves the stretch out of the comparison and the exposure
(the rows ``ok`` it compares; after a dead input the prediction restarts and settles),
says it with its times and share, and is ``partial`` from
:data:`~vibtx_ros.analysis.drops.PARTIAL_SHARE` of the drive; ``vibtx update`` and
``whatif`` read the record with the stretch invalid (:func:`vibtx_ros.analysis.read_aligned`).
A signal of one value over the whole record is not a stretch: :func:`signal_state` says
it dead or constant.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vibtx_ros.analysis.rows import row_runs

__all__ = ['CLIP_SHARE', 'FLAT_TOL', 'LEFT_OUT', 'MIN_SEAT_RATIO', 'STUCK_S', 'DeadStretch',
           'dead_stretches', 'is_flat', 'signal_state', 'stretch_warnings']

FLAT_TOL = 1e-9
"""Spread, relative to ``1 + |level|``, at or below which values are one value (constant)."""

CLIP_SHARE = 0.005
"""Share of the values at exactly the extreme value from which a signal is clipped."""

MIN_SEAT_RATIO = 0.01
"""Measured/predicted seat r.m.s. ratio below which the seat is not excited (-40 dB)."""



def is_flat(x: np.ndarray) -> bool:
    """
    Tell whether finite values are one value: their spread is at most ``FLAT_TOL (1 + |mean|)``.

    The one rule for a constant signal: :func:`signal_state` (a whole record),
    :func:`dead_stretches` (sample to sample) and
    :func:`vibtx_ros.analysis.exposure.centred` (a run whose level is rounding) use it.

    Parameters
    ----------
    x : numpy.ndarray
        ``(n,)`` finite values, n >= 1.

    Returns
    -------
    bool
    """
    hi, lo = float(np.max(x)), float(np.min(x))
    return hi - lo <= FLAT_TOL * (1.0 + abs(float(np.mean(x))))


STUCK_S = 1.0
"""Shortest run of one repeated value that is a dead or frozen stretch, s.

One second is at least 100 identical values in a row on any analysis grid (it runs at
100 Hz or more, what the ISO 2631-1 weighting needs): a live accelerometer on a running
machine crosses its resolution step many times a second (the seat's own 1-2 Hz bounce
alone swings it through zero 2-4 times), so even a coarsely quantized live signal never
repeats one value for a second, while a frozen driver or a dropped connection does
(gaps, where no sample comes, are the grid's: it never bridges one longer than
``max_gap_s`` and interpolates between different values in shorter ones). Shorter than
the Welch segments and the settling, so a stuck stretch is found before it weighs in."""


def signal_state(x: np.ndarray, *, reference_rms: float | None = None, sensor: bool = True
                 ) -> tuple[str, str] | None:
    """
    Say whether a measured signal is alive.

    Parameters
    ----------
    x : numpy.ndarray
        ``(n,)`` values over the compared rows (raw: before the DC blocker).
    reference_rms : float, optional
        R.m.s. the signal should be near (the predicted seat's): below
        :data:`MIN_SEAT_RATIO` of it the signal is not excited.
    sensor : bool
        The signal is a sensor's: a dead or constant one's reason asks after the sensor;
        False for a prediction (no sensor to ask after).

    Returns
    -------
    tuple of str or None
        ``(state, reason)`` with state ``'dead'``, ``'constant'``, ``'clipped'`` or
        ``'not excited'``; None when the signal is alive.
    """
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return None
    hi, lo = float(x.max()), float(x.min())
    if hi == 0.0 and lo == 0.0:
        return 'dead', f'all {x.size} values are exactly 0' + (
            ' (a dead or disconnected sensor?)' if sensor else '')
    level = float(np.mean(x))
    if is_flat(x):
        return 'constant', f'constant at {level:.6g} over all {x.size} values' + (
            ' (a stuck sensor?)' if sensor else '')
    at = int(np.count_nonzero(x == hi)) + int(np.count_nonzero(x == lo))
    if at - 2 >= max(CLIP_SHARE * x.size, 8):  # beyond the one largest and smallest
        return 'clipped', (f'{100 * at / x.size:.1f} % of the values sit exactly at its '
                           f'extremes {lo:.6g} / {hi:.6g} (a saturated sensor range?)')
    if reference_rms is not None and reference_rms > 0:
        rms = float(np.sqrt(np.mean((x - level) ** 2)))
        if rms < MIN_SEAT_RATIO * reference_rms:
            return 'not excited', (f'r.m.s. {rms:.3g} m/s^2 (mean removed) is below '
                                   f'{100 * MIN_SEAT_RATIO:g} % of the predicted '
                                   f'{reference_rms:.3g} m/s^2 (a dead sensor, wrong units or '
                                   'not on the seat?)')
    return None


@dataclass(frozen=True)
class DeadStretch:
    """
    A stretch of the drive where one signal is dead (exactly 0) or frozen at one value.

    Attributes
    ----------
    column : int
        The grid column.
    topic, field : str
        The signal: its topic and message field.
    state : str
        ``'dead'`` (every value exactly 0) or ``'frozen'`` (one other value).
    value : float
        The value it holds.
    start, stop : int
        ``[start, stop)`` grid rows.
    t_start, t_end : float
        The stretch from the grid's first row, s (``t_end``: the end of its last row).
    share : float
        Its rows over the grid's, a fraction (0..1).
    """

    column: int
    topic: str
    field: str
    state: str
    value: float
    start: int
    stop: int
    t_start: float
    t_end: float
    share: float

    @property
    def name(self) -> str:
        """The signal in the user's words (``'seat/accel linear_acceleration.z'``)."""
        return f'{self.topic} {self.field}'

    @property
    def seconds(self) -> float:
        """The stretch's duration, s."""
        return self.t_end - self.t_start

    def words(self) -> str:
        """Say it: ``'<name> frozen at 9.81 from 12.0 s to 20.0 s (40 % of the drive)'``."""
        how = 'dead (exactly 0)' if self.state == 'dead' else f'frozen at {self.value:.6g}'
        return (f'{self.name} {how} from {self.t_start:.1f} s to {self.t_end:.1f} s '
                f'({100 * self.share:.0f} % of the drive)')


LEFT_OUT = 'left out of the comparison and the exposure'
"""How a dead stretch's warning ends (:func:`stretch_warnings`)."""


def stretch_warnings(stretches: Sequence[DeadStretch], *, not_sensors: Sequence[str] = (),
                     most: int = 3) -> list[str]:
    """
    Say the dead stretches, one warning per signal (its first ``most``, then how many more).

    Parameters
    ----------
    stretches : sequence of DeadStretch
        :func:`dead_stretches`.
    not_sensors : sequence of str
        Topics that are no sensor's (the recorded prediction): no sensor is asked after.
    most : int
        Stretches said per signal.

    Returns
    -------
    list of str
        ``'<name> frozen at 9.81 from 12.0 s to 20.0 s (40 % of the drive) (a stuck or
        disconnected sensor?): '`` and :data:`LEFT_OUT`.
    """
    out = []
    for col in dict.fromkeys(s.column for s in stretches):
        mine = [s for s in stretches if s.column == col]
        said = '; '.join(s.words() for s in mine[:most])
        if len(mine) > most:
            rest = mine[most:]
            said += (f'; and {len(rest)} more stretches of {sum(s.seconds for s in rest):.1f} s '
                     f'({100 * sum(s.share for s in rest):.0f} % of the drive)')
        hint = '' if mine[0].topic in not_sensors else ' (a stuck or disconnected sensor?)'
        out.append(f'{said}{hint}: {LEFT_OUT}')
    return out


def _stuck_runs(x: np.ndarray, n_min: int) -> list[tuple[int, int]]:
    """``[start, stop)`` runs of at least ``n_min`` finite values that repeat one value."""
    same = np.zeros(x.size, dtype=bool)   # same[i]: x[i] is x[i - 1] (to constant's tolerance)
    with np.errstate(invalid='ignore'):
        same[1:] = np.abs(np.diff(x)) <= FLAT_TOL * (1.0 + np.abs(x[1:]))
    return [(a - 1, b) for a, b in row_runs(same) if b - a + 1 >= n_min]


def dead_stretches(X: np.ndarray, valid: np.ndarray, fs: float,
                   columns: Sequence[tuple[str, str]], *,
                   min_s: float = STUCK_S) -> list[DeadStretch]:
    """
    Find the stretches where a signal is dead or frozen part-way through the drive.

    A stretch is a run of at least ``min_s`` (:data:`STUCK_S`) of one value on the raw
    grid (before the DC blocker: a frozen sensor holds its gravity too), each value
    within the tolerance of :func:`signal_state`'s **constant** of the one before. A
    column that holds one value over all its valid rows is left to :func:`signal_state`
    (dead or constant as a whole).

    Parameters
    ----------
    X : numpy.ndarray
        ``(n, k)`` grid values (NaN where invalid).
    valid : numpy.ndarray of bool
        ``(n, k)`` valid rows per column.
    fs : float
        Grid rate, Hz.
    columns : sequence of (str, str)
        The ``k`` columns' topic and field.
    min_s : float
        Shortest stretch, s.

    Returns
    -------
    list of DeadStretch
        Per column, in order; empty when every signal is live throughout.
    """
    X = np.asarray(X, dtype=float)
    n = X.shape[0]
    n_min = max(2, int(math.ceil(min_s * fs - 1e-9)))
    out = []
    for j, (topic, field_) in enumerate(columns):
        x = np.where(valid[:, j], X[:, j], np.nan)
        runs = _stuck_runs(x, n_min)
        if not runs or (signal_state(x) or ('',))[0] in ('dead', 'constant'):
            continue            # live throughout, or one value throughout: as a whole
        for a, b in runs:
            state = 'dead' if np.all(x[a:b] == 0.0) else 'frozen'
            out.append(DeadStretch(j, topic, field_, state, float(x[a]), a, b, a / fs, b / fs,
                                   (b - a) / n))
    return out
