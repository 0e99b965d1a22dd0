# SPDX-License-Identifier: Apache-2.0
r"""
Sensor mounting: how a channel's value is read from the fields of its message.

One home for the mapping every reader applies (the seat_predictor node, ``vibtx
predict``, the analysis of inputs and of the measured seat, the analyzer node): a
:class:`Mount` per channel, a :class:`Reading` per topic. A channel names

* one numeric field, optionally with a ``scale`` (sign and calibration):
  ``field: linear_acceleration.y, scale: -1.0`` reads an IMU whose y axis points
  down (mounted on its side);
* or a 3-vector field (``linear_acceleration``, ``wrench.force``) and a
  ``direction`` in the sensor frame: the value is the vector's projection onto the
  direction, normalised to unit length (``[0, 1, 1]`` is taken as
  ``[0, 0.7071, 0.7071]``; a zero or non-finite vector is refused).

With ``gravity: orientation`` (``sensor_msgs/msg/Imu`` only; off by default) the
accelerometer's specific force has standard gravity :data:`GRAVITY` removed first,
along the world vertical the message's orientation quaternion gives in the sensor
frame, then the projection and the scale apply:

.. math::

    v = s\,\hat d\cdot\left(\mathbf a_s - g\,R(q)^T\hat e_z\right),\qquad
    R(q)^T\hat e_z = \frac{1}{|q|^2}\begin{pmatrix} 2(q_x q_z - q_w q_y)\\
    2(q_y q_z + q_w q_x)\\ q_w^2 - q_x^2 - q_y^2 + q_z^2\end{pmatrix}

(:math:`R(q)` rotates sensor-frame vectors into the world frame, REP 145; a
quaternion is normalised, so only its direction matters). Gravity is subtracted in
the message's units (m/s^2, as ``sensor_msgs/msg/Imu`` defines them), before the
scale. A message whose quaternion has a non-finite component or zero norm, or
whose ``orientation_covariance[0]`` is -1 (REP 145: no orientation estimate),
gives no value: :meth:`Reading.problems` names it, :meth:`Reading.series` refuses
the topic naming its first such stamp, and the node drops the message with an
ERROR. The predictor's DC blocker (:mod:`vibtx_ros.signal.highpass`) still runs
after this.

The arithmetic is written once (:meth:`Mount.value`) on values that may be floats
or numpy arrays, so a message read alone (the node) and a column read whole
(``vibtx predict``) give the same bits.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from vibtx_ros.errors import BagError, ConfigError
from vibtx_ros.signal.mount_rules import GRAVITY_MODES, mount_label, unit_direction

__all__ = ['GRAVITY', 'GRAVITY_MODES', 'Mount', 'Reading', 'world_z_in_sensor']

#: Standard gravity, m/s^2 (CGPM 1901, ISO 80000-3): what ``gravity: orientation`` removes.
GRAVITY = 9.80665
#: The accelerometer field and the orientation fields of ``sensor_msgs/msg/Imu``.
ACCEL = 'linear_acceleration'
ORIENTATION = ('orientation.x', 'orientation.y', 'orientation.z', 'orientation.w',
               'orientation_covariance[0]')
_AXES = ('x', 'y', 'z')
_COMPONENT = re.compile(r'(.+)\.([xyz])$')


def world_z_in_sensor(qx, qy, qz, qw):
    r"""
    Return the world vertical in the sensor frame, :math:`R(q)^T \hat e_z`, of a quaternion.

    Parameters
    ----------
    qx, qy, qz, qw : float or numpy.ndarray
        Orientation of the sensor frame in the world frame (``geometry_msgs/Quaternion``
        order), any non-zero norm.

    Returns
    -------
    tuple
        ``(x, y, z)`` of the unit vertical, floats or arrays like the inputs.
    """
    n2 = qx * qx + qy * qy + qz * qz + qw * qw
    return (2.0 * (qx * qz - qw * qy) / n2, 2.0 * (qy * qz + qw * qx) / n2,
            (qw * qw - qx * qx - qy * qy + qz * qz) / n2)


def _orientation_problem(qx, qy, qz, qw, cov0) -> str:
    """Why one message's orientation cannot give the vertical ('' when it can)."""
    if cov0 == -1.0:
        return 'orientation_covariance[0] = -1 (REP 145: no orientation estimate)'
    n2 = qx * qx + qy * qy + qz * qz + qw * qw
    if not math.isfinite(n2):
        return 'orientation quaternion is not finite'
    if n2 < 1e-12:
        return 'orientation quaternion has zero norm'
    return ''


@dataclass(frozen=True)
class Mount:
    """
    How one channel's value is read from its message (module docstring).

    Parameters
    ----------
    field : str
        Dotted numeric field (``'linear_acceleration.z'``), or with ``direction`` a
        3-vector field (``'linear_acceleration'``).
    scale : float
        Factor on the value (sign and calibration); non-zero and finite.
    direction : tuple of float, optional
        Sensor-frame direction to project ``field`` onto; normalised here.
    gravity : {'none', 'orientation'}
        Remove :data:`GRAVITY` along the message orientation's vertical first
        (``linear_acceleration`` of ``sensor_msgs/msg/Imu`` only).

    Raises
    ------
    ConfigError
        A zero or non-finite scale or direction, a direction on a scalar field, or
        gravity on a field that is not ``linear_acceleration``.
    """

    field: str
    scale: float = 1.0
    direction: tuple[float, float, float] | None = None
    gravity: str = 'none'

    def __post_init__(self):
        if not (math.isfinite(self.scale) and self.scale != 0.0):
            raise ConfigError(f'scale {self.scale!r} of {self.field!r} must be a non-zero '
                              'finite number (-1 for an axis mounted the other way)')
        if self.gravity not in GRAVITY_MODES:
            raise ConfigError(f'gravity {self.gravity!r} is not one of {list(GRAVITY_MODES)}')
        if self.direction is not None:
            unit = unit_direction(self.direction)
            if len(self.direction) != 3 or unit is None:
                raise ConfigError(f'direction {list(self.direction)} of {self.field!r} must be '
                                  'a finite non-zero 3-vector in the sensor frame (it is '
                                  'normalised), e.g. [0, 0.7071, 0.7071]')
            if _COMPONENT.match(self.field):
                raise ConfigError(f'direction needs a 3-vector field: {self.field!r} is one '
                                  f'component; give field: '
                                  f'{_COMPONENT.match(self.field)[1]}')
            object.__setattr__(self, 'direction', unit)
        if self.gravity == 'orientation':
            vec = self.field if self.direction is not None else self.vector_field
            if vec != ACCEL:
                raise ConfigError(f'gravity: orientation removes gravity from '
                                  f'{ACCEL} (sensor_msgs/msg/Imu); {self.field!r} is not '
                                  'an accelerometer field')

    @property
    def identity(self) -> bool:
        """Whether the value is the field itself (no scale, direction or gravity)."""
        return self.scale == 1.0 and self.direction is None and self.gravity == 'none'

    @property
    def vector_field(self) -> str | None:
        """The 3-vector the value is read from (``'linear_acceleration'``), else None."""
        if self.direction is not None:
            return self.field
        m = _COMPONENT.match(self.field)
        return m[1] if m else None

    @property
    def axis(self) -> tuple[float, float, float] | None:
        """Unit direction of :attr:`vector_field` the value measures (before the scale)."""
        if self.direction is not None:
            return self.direction
        m = _COMPONENT.match(self.field)
        return tuple(float(a == m[2]) for a in _AXES) if m else None

    @property
    def sources(self) -> tuple[str, ...]:
        """The scalar fields the value is computed from, in :meth:`value`'s order."""
        own = ((f'{self.field}.{a}' for a in _AXES) if self.direction is not None
               else (self.field,))
        return tuple(own) + (ORIENTATION if self.gravity == 'orientation' else ())

    @property
    def label(self) -> str:
        """The channel's column name: the field, or the field with its mounting."""
        return mount_label(self.field, self.scale, self.direction, self.gravity)

    def describe(self) -> str:
        """One line for people: what is read, scaled, projected and removed."""
        parts = [self.field]
        if self.direction is not None:
            parts.append('projected onto the unit direction ('
                         + ', '.join(f'{v:.4f}' for v in self.direction) + ') of the sensor '
                         'frame')
        if self.gravity == 'orientation':
            parts.append(f"minus g = {GRAVITY} m/s^2 along the orientation's vertical")
        if self.scale != 1.0:
            parts.append(f'times {self.scale:g}')
        return ', '.join(parts)

    def value(self, raw: Sequence):
        """
        Return the channel value from the :attr:`sources` values.

        Parameters
        ----------
        raw : sequence
            One value per source, floats (one message) or equal-length arrays.

        Returns
        -------
        float or numpy.ndarray
            The value; meaningless where the orientation is refused
            (:meth:`Reading.problems`).
        """
        if self.direction is None:
            v = raw[0]
            if self.gravity == 'orientation':
                v = v - GRAVITY * world_z_in_sensor(*raw[-5:-1])[_AXES.index(self.field[-1])]
        else:
            vx, vy, vz = raw[0], raw[1], raw[2]
            if self.gravity == 'orientation':
                gx, gy, gz = world_z_in_sensor(*raw[-5:-1])
                vx, vy, vz = vx - GRAVITY * gx, vy - GRAVITY * gy, vz - GRAVITY * gz
            dx, dy, dz = self.direction
            v = vx * dx + vy * dy + vz * dz
        return v * self.scale if self.scale != 1.0 else v


class Reading:
    """
    How one topic's messages become channel values: the fields to read and the mapping.

    Parameters
    ----------
    mounts : sequence of Mount
        One per channel, in channel order.
    """

    def __init__(self, mounts: Sequence[Mount]):
        self.mounts = tuple(mounts)
        fields: list[str] = []
        for m in self.mounts:
            fields += [f for f in m.sources if f not in fields]
        #: The message fields to decode, each once.
        self.fields = tuple(fields)
        #: The channel columns' names (:attr:`Mount.label`).
        self.labels = tuple(m.label for m in self.mounts)
        self._cols = [[self.fields.index(f) for f in m.sources] for m in self.mounts]
        #: Whether the values are the fields themselves, in order.
        self.identity = (all(m.identity for m in self.mounts)
                         and self.fields == tuple(m.field for m in self.mounts))
        q = [self.fields.index(f) for f in ORIENTATION] if ORIENTATION[0] in fields else None
        self._orientation = q

    def values(self, raw: np.ndarray) -> np.ndarray:
        """
        Return the channel values of messages decoded as :attr:`fields`.

        Parameters
        ----------
        raw : numpy.ndarray
            ``(n, len(fields))``.

        Returns
        -------
        numpy.ndarray
            ``(n, n_channels)``; rows :meth:`problems` names are meaningless.
        """
        raw = np.asarray(raw, dtype=np.float64)
        if self.identity:
            return raw
        out = np.empty((raw.shape[0], len(self.mounts)))
        for k, (m, cols) in enumerate(zip(self.mounts, self._cols, strict=True)):
            out[:, k] = m.value([raw[:, c] for c in cols])
        return out

    def one(self, raw: Sequence[float]) -> list[float]:
        """Return the channel values of one message (:meth:`values` for one row, same bits)."""
        if self.identity:
            return list(raw)
        return [m.value([raw[c] for c in cols])
                for m, cols in zip(self.mounts, self._cols, strict=True)]

    def problem(self, raw: Sequence[float]) -> str:
        """Why one message gives no value ('' when it does): its orientation, if used."""
        if self._orientation is None:
            return ''
        return _orientation_problem(*(raw[c] for c in self._orientation))

    def problems(self, raw: np.ndarray) -> np.ndarray:
        """Return ``(n,)`` bool: messages whose orientation is refused."""
        raw = np.asarray(raw, dtype=np.float64)
        if self._orientation is None:
            return np.zeros(raw.shape[0], dtype=bool)
        qx, qy, qz, qw, cov0 = (raw[:, c] for c in self._orientation)
        with np.errstate(invalid='ignore', over='ignore'):
            n2 = qx * qx + qy * qy + qz * qz + qw * qw
        return (cov0 == -1.0) | ~np.isfinite(n2) | (n2 < 1e-12)

    def series(self, series):
        """
        Return a topic's series with channel columns instead of message fields.

        Parameters
        ----------
        series : vibtx_ros.bagio.StampedSeries
            Holding at least :attr:`fields`.

        Returns
        -------
        vibtx_ros.bagio.StampedSeries
            Same stamps; fields :attr:`labels`, values :meth:`values`.

        Raises
        ------
        BagError
            A message's orientation is refused: names the topic, the first such stamp
            and why, with the count.
        """
        sel = series.select(self.fields)
        bad = self.problems(sel.values)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            why = self.problem(sel.values[i].tolist())
            raise BagError(f'topic {series.topic.lstrip("/")!r}: {why} at stamp '
                           f'{sel.stamps[i]:.9f} s ({int(bad.sum())} of {len(sel)} messages); '
                           'gravity: orientation needs the orientation the driver estimates '
                           '(or drop gravity: orientation and let the DC blocker remove '
                           'gravity)')
        if self.identity:
            return sel
        return replace(sel, fields=self.labels, values=self.values(sel.values))
