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
"""

from __future__ import annotations

import numpy as np

__all__ = ['CLIP_SHARE', 'MIN_SEAT_RATIO', 'signal_state']

CLIP_SHARE = 0.005
"""Share of the values at exactly the extreme value from which a signal is clipped."""

MIN_SEAT_RATIO = 0.01
"""Measured/predicted seat r.m.s. ratio below which the seat is not excited (-40 dB)."""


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
    if hi - lo <= 1e-9 * (1.0 + abs(level)):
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
