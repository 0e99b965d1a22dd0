# SPDX-License-Identifier: Apache-2.0
"""
The pure rules of a sensor mounting that the physics' config loader reads too.

The mounting layer (:mod:`vibtx_ros.signal.mounting`) reads channel values from message
fields; the config loader (:mod:`vibtx_ros.dynamics.config`) names a model's channels,
``'<input>:<field>'``, or, where two channels of an input read the same field, by how each
is read (``'front_axle:-1*linear_acceleration.z'``). Both take that name and the ``gravity:``
values from here, so the physics never imports the mounting layer and a name is written once.
Nothing here imports anything of the package.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ['GRAVITY_MODES', 'mount_label', 'unit_direction']

#: ``gravity:`` values: ``'none'`` (the DC blocker removes gravity) or ``'orientation'``.
GRAVITY_MODES = ('none', 'orientation')


def unit_direction(direction: Sequence[float]) -> tuple[float, ...] | None:
    """
    Return a direction normalised to unit length, or None when it has no direction.

    Parameters
    ----------
    direction : sequence of float
        A sensor-frame vector.

    Returns
    -------
    tuple of float or None
        ``v / |v|``; None for a non-finite or (nearly) zero vector.
    """
    d = [float(v) for v in direction]
    norm = math.sqrt(sum(v * v for v in d)) if all(map(math.isfinite, d)) else math.nan
    if not math.isfinite(norm) or norm < 1e-12:
        return None
    return tuple(v / norm for v in d)


def mount_label(field: str, scale: float = 1.0, direction: Sequence[float] | None = None,
                gravity: str = 'none') -> str:
    """
    Return a channel's column name: the field, or the field with its mounting.

    Parameters
    ----------
    field : str
        The dotted field (a 3-vector field with ``direction``).
    scale : float
        Factor on the value.
    direction : sequence of float, optional
        The unit direction the vector is projected onto (:func:`unit_direction`).
    gravity : {'none', 'orientation'}
        Whether gravity is removed along the orientation's vertical first.

    Returns
    -------
    str
        ``'linear_acceleration.z'``, ``'-1*linear_acceleration.z'``,
        ``'dot(linear_acceleration - g, [0, 0.7071, 0.7071])'`` ...
    """
    text = field
    if direction is not None:
        text = f'{text} - g' if gravity == 'orientation' else text
        text = f'dot({text}, [' + ', '.join(f'{v:.4g}' for v in direction) + '])'
    elif gravity == 'orientation':
        text = f'({text} - g)'
    if scale != 1.0:
        text = f'{scale:g}*{text}'
    return text
