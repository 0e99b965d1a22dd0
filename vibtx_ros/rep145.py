# SPDX-License-Identifier: Apache-2.0
"""
What the published prediction says about itself: ``sensor_msgs/Imu`` read by the book.

The prediction is a ``sensor_msgs/msg/Imu`` whose every field is either true or marked
unknown in the way the type defines (its message comments and REP 145):

* ``orientation_covariance[0] = -1`` and ``angular_velocity_covariance[0] = -1``: no
  estimate of orientation and angular velocity ("disregard the associated estimate");
  the quaternion is the identity, the rates 0, both to be ignored.
* ``linear_acceleration``: each predicted axis carries the prediction (on
  ``seat/accel_predicted`` z, the seat's vertical ``tractor.z1``, and x, the seat's
  fore-aft from the frame's pitch, ``h th2''``: the model's outputs, issue 26), its
  variance on the diagonal of ``linear_acceleration_covariance`` is the output's
  ``std ** 2`` when its config entry sets one, else ``prediction_std ** 2`` (a stated
  1-sigma, m/s^2, not a measured error: set it from ``vibtx report``'s measured seat
  r.m.s. error for your machine; for x no shipped bag measures the fore-aft yet, so its
  variance is the same stated default); each axis the model cannot predict
  (y, lateral: a pitch-plane model has no roll) is 0 with the variance
  :data:`UNPREDICTED_VARIANCE`, (1000 m/s^2)^2, so a fusion filter gives it no weight.
  The off-diagonal terms are 0 (the axes' errors are taken as uncorrelated).
* gravity: ``include_gravity`` (default false) adds :data:`STANDARD_GRAVITY` to z, the
  reading of an upright accelerometer at rest, for consumers that expect it; false keeps
  the dynamic acceleration that ``vibtx predict`` writes and ``vibtx analyze`` reads
  (README "What the prediction message says").

ROS-free: the field names and constants; the nodes and ``vibtx predict`` use them
through :func:`vibtx_ros.predictor.prediction_template`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

__all__ = ['AXES', 'PREDICTION_STD', 'STANDARD_GRAVITY', 'UNPREDICTED_VARIANCE',
           'covariance', 'imu_constants']

STANDARD_GRAVITY = 9.80665
"""Standard gravity, m/s^2 (ISO 80000-3)."""

UNPREDICTED_VARIANCE = 1.0e6
"""Variance of an axis the model does not predict, (m/s^2)^2: (1000 m/s^2)^2, i.e. unknown."""

PREDICTION_STD = 0.1
"""Default 1-sigma of a predicted axis, m/s^2 (a stated default, not a measured error)."""

AXES = ('x', 'y', 'z')


def covariance(predicted: Iterable[str], std: float | Mapping[str, float]) -> list[float]:
    """
    Return the row-major 3x3 ``linear_acceleration_covariance`` of a prediction.

    Parameters
    ----------
    predicted : iterable of str
        The predicted axes (``'z'``; ``'x'`` too with a fore-aft output).
    std : float or mapping of str to float
        1-sigma of a predicted axis, m/s^2, or per axis (``{'z': 0.1, 'x': 0.2}``).

    Returns
    -------
    list of float
        Nine values: ``std**2`` on predicted diagonal entries, :data:`UNPREDICTED_VARIANCE`
        on the others, 0 off the diagonal.
    """
    axes = set(predicted)
    bad = axes - set(AXES)
    if bad:
        raise ValueError(f'axes {sorted(bad)}: not x, y or z')
    per = std if isinstance(std, Mapping) else dict.fromkeys(axes, std)
    cov = [0.0] * 9
    for i, a in enumerate(AXES):
        cov[4 * i] = per[a] * per[a] if a in axes else UNPREDICTED_VARIANCE
    return cov


def imu_constants(fields: Iterable[str], std: float | Mapping[str, float]
                  ) -> Mapping[str, float]:
    """
    Return the constant fields of an ``Imu`` prediction carrying ``fields``.

    Parameters
    ----------
    fields : iterable of str
        The predicted fields (``'linear_acceleration.z'``, ``'linear_acceleration.x'``).
    std : float or mapping of str to float
        1-sigma of each predicted axis, m/s^2 (one for all, or per axis).

    Returns
    -------
    dict
        ``'linear_acceleration_covariance[i]'`` -> value, for the nine entries
        (orientation and angular velocity are marked "no estimate" by the template).
    """
    fields = list(fields)
    axes = [f.rsplit('.', 1)[1] for f in fields if f.startswith('linear_acceleration.')]
    if len(axes) != len(fields):
        raise ValueError(f'fields {fields}: a prediction is linear_acceleration.x/y/z')
    return {f'linear_acceleration_covariance[{i}]': v
            for i, v in enumerate(covariance(axes, std))}
