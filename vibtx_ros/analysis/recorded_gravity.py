# SPDX-License-Identifier: Apache-2.0
"""
Whether a recorded prediction carries gravity, and its removal where it does.

The seat_predictor node and ``vibtx predict`` publish the prediction as REP 145 says an
upright accelerometer reads (``include_gravity``, default true: standard gravity on z,
never on x; :func:`vibtx_ros.engine.rep145.with_gravity`). The analysis compares the
seat's *dynamic* acceleration, so wherever it reads a recorded prediction back
(:func:`vibtx_ros.analysis.inputs.read_bag`, :func:`~vibtx_ros.analysis.inputs.from_memory`,
the transmissibility analyzer's live window) it removes g where the recording has it:

* a bag written by ``vibtx predict`` says so in its ``custom_data`` (``vibtx.predict``:
  ``include_gravity``; a record without the key predates the setting: no gravity);
* a recording without that record (``ros2 bag record`` of the node, the live topics) is
  judged from its data: a prediction computed from DC-blocked inputs has a mean near
  zero once settled, so a z mean within :data:`GRAVITY_BAND` of :data:`STANDARD_GRAVITY`
  over the samples the analysis compares (after the model's and the node's DC blocker's
  settling from the first sample: the blocker's start moves the mean by metres per
  second squared in its first seconds) means gravity is included (removed, with a
  warning naming the mean); a mean near neither is read as recorded, with a warning.
  Nothing is removed unless the record or the data says so.

Subtracting the constant ``STANDARD_GRAVITY`` from ``z + STANDARD_GRAVITY`` gives back
``z`` to within the rounding of the addition (a few 1e-15 m/s^2).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from vibtx_ros.engine.rep145 import STANDARD_GRAVITY

__all__ = ['GRAVITY_BAND', 'recorded_gravity', 'without_gravity']

GRAVITY_BAND = 1.0
"""Largest distance of a recorded z mean from standard gravity read as "gravity included",
m/s^2 (a DC-blocked prediction's mean is within a few 0.01 m/s^2 of zero)."""


def recorded_gravity(custom: Mapping[str, str] | None) -> bool | None:
    """
    Return what a bag's ``custom_data`` says of its prediction's gravity (None: nothing).

    Parameters
    ----------
    custom : mapping of str to str, optional
        ``custom_data`` of the bag's ``metadata.yaml``.

    Returns
    -------
    bool or None
        ``vibtx.predict``'s ``include_gravity`` (False when that record predates the
        setting); None without a readable ``vibtx.predict`` record.
    """
    raw = (custom or {}).get('vibtx.predict')
    if not raw:
        return None
    try:
        record = json.loads(raw)
    except ValueError:
        return None
    if not isinstance(record, dict):
        return None
    return bool(record.get('include_gravity', False))


def without_gravity(stream, field: str, recorded: bool | None, settle_s: float = 0.0):
    """
    Return a recorded prediction's stream as the dynamic acceleration, and what was found.

    Parameters
    ----------
    stream : vibtx_ros.signal.cleaning.Stream
        The recorded prediction, cleaned (one column: ``field``).
    field : str
        The message field read (``'linear_acceleration.z'``: only a z field carries g).
    recorded : bool or None
        What the bag's record says (:func:`recorded_gravity`); None: judge from the data.
    settle_s : float
        Judging from the data, the mean is taken from the first stamp plus this on (the
        rows the analysis compares), or over the last half when that leaves fewer.

    Returns
    -------
    stream : Stream
        ``stream``, or a copy with :data:`STANDARD_GRAVITY` subtracted.
    warnings : list of str
        What was found when the data decided (empty when the record did).
    """
    if not field.endswith('.z') or len(stream) == 0 or recorded is False:
        return stream, []
    warnings = []
    if recorded is None:
        mean, n, span = _settled_mean(stream, settle_s)
        where = (f'recorded prediction {stream.topic!r} ({field}) has no vibtx.predict record '
                 f'of its gravity and a mean of {mean:.3f} m/s^2 over {n} samples '
                 f'({span})')
        if abs(mean - STANDARD_GRAVITY) > GRAVITY_BAND:
            if abs(mean) > GRAVITY_BAND:
                warnings.append(f'{where}: neither near 0 (dynamic) nor near '
                                f'{STANDARD_GRAVITY} (include_gravity); read as recorded')
            return stream, warnings
        warnings.append(f'{where}, within {GRAVITY_BAND:g} m/s^2 of standard gravity: read '
                        f'as including it (include_gravity, REP 145); {STANDARD_GRAVITY} '
                        'm/s^2 removed')
    return replace(stream, values=stream.values - STANDARD_GRAVITY), warnings


def _settled_mean(stream, settle_s: float) -> tuple[float, int, str]:
    """Return the mean of the settled samples, their number and what they span."""
    t, v = stream.stamps, stream.values[:, 0]
    keep = t >= t[0] + settle_s
    what = f'from {settle_s:.1f} s after its first on'
    if keep.sum() < max(2, len(t) // 2):
        keep, what = t >= t[len(t) // 2], 'its second half'
    keep &= np.isfinite(v)
    return (float(np.mean(v[keep])) if keep.any() else 0.0), int(keep.sum()), what
