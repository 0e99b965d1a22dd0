# SPDX-License-Identifier: Apache-2.0
"""
Where the seat's three axes and the floor under it are read, and which output predicts each.

One rule on the model's outputs list, no config key of its own (:func:`axis_sources`): the
seat's vertical is the model's first output; an axis x or y of the seat is the model output
along that axis whose ``measured_topic`` is the seat's (``seat_fore_aft``: x, predicted), and
without one the same vector of the seat's message beside its vertical
(``linear_acceleration.z`` -> ``linear_acceleration.y``, the seat's scale and gravity
handling kept), measured only: a pitch-plane model has no lateral motion, so y is measured
and never predicted. The floor under the seat (the seat base of SEAT %) is the output named
:data:`SEAT_BASE`. The analysis reads each through the mounting the sensor layout gives
(:mod:`vibtx_ros.sensors.layout`); the physics (``dynamics/``) knows nothing of it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

from vibtx_ros.sensors.layout import SensorLayout, sensor_layout
from vibtx_ros.signal.mounting import Mount

if TYPE_CHECKING:
    from vibtx_ros.dynamics.model import Model, OutputSpec

__all__ = ['SEAT_BASE', 'AxisSource', 'axis_sources']

#: The model output that is the floor under the seat (the seat base of SEAT %).
SEAT_BASE = 'floor'


@dataclass(frozen=True)
class AxisSource:
    """
    Where one measured axis is read and which model output predicts it.

    Attributes
    ----------
    key : str
        ``'seat.x'``, ``'seat.y'``, ``'seat.z'`` or ``'floor.z'``.
    axis : str
        ``'x'``, ``'y'`` or ``'z'``.
    topic, msg_type : str
        The measured topic and its type (``''``: none declared).
    mount : Mount or None
        How the value is read from the message (``None``: no field known).
    output : OutputSpec or None
        The model output predicting it (``None``: measured only).
    no_source : str
        Why there is nothing to read (``''``: there is).
    not_predicted : str
        Why the model does not predict it (``''``: it does).
    """

    key: str
    axis: str
    topic: str
    msg_type: str
    mount: Mount | None
    output: OutputSpec | None
    no_source: str = ''
    not_predicted: str = ''

    @property
    def label(self) -> str:
        """``'seat/accel linear_acceleration.x'``: the topic and the value read."""
        return f'{self.topic} {self.mount.label}' if self.mount is not None else self.topic


def _sibling(mount: Mount, axis: str) -> tuple[Mount | None, str]:
    """Return the seat vector's ``axis``, read as its vertical is, or why not."""
    m = re.fullmatch(r'(.+)\.z', mount.field)
    if mount.direction is not None or m is None:
        return None, (f"the seat's vertical is read as {mount.label}: which field of its "
                      f'message is its {axis} is not known (declare an output along {axis} '
                      "on the seat's measured_topic)")
    return Mount(f'{m.group(1)}.{axis}', mount.scale, None, mount.gravity), ''


def axis_sources(model: Model, layout: SensorLayout | None = None
                 ) -> tuple[AxisSource, ...]:
    """
    Return where the seat's x, y, z and the floor are read, and what predicts each.

    Parameters
    ----------
    model : Model
        Its outputs (module docstring: the rule).
    layout : SensorLayout, optional
        How they are read; default the model's
        (:func:`~vibtx_ros.sensors.layout.sensor_layout`).

    Returns
    -------
    tuple of AxisSource
        ``seat.x``, ``seat.y``, ``seat.z``, ``floor.z``.
    """
    layout = sensor_layout(model) if layout is None else layout
    seat = model.output
    seat_mount = layout.output(seat).mount
    out = []
    for ax in ('x', 'y'):
        o = next((o for o in model.outputs[1:] if o.axis == ax
                  and o.measured_topic == seat.measured_topic), None)
        mount, why = ((layout.output(o).mount, '') if o is not None
                      else _sibling(seat_mount, ax))
        lateral = ('; a pitch-plane model has no lateral motion (no roll, no lateral DoF): '
                   'measured only') if ax == 'y' else '; measured only'
        out.append(AxisSource(f'seat.{ax}', ax, seat.measured_topic, seat.msg_type, mount, o,
                              why, '' if o is not None else
                              f'the model declares no seat output along {ax}{lateral}'))
    out.append(AxisSource('seat.z', 'z', seat.measured_topic, seat.msg_type, seat_mount, seat))
    floor = next((o for o in model.outputs[1:] if o.name == SEAT_BASE), None)
    if floor is None:
        why = (f'the model declares no output {SEAT_BASE!r} (the floor under the seat): no '
               'SEAT %')
        out.append(AxisSource('floor.z', 'z', '', '', None, None, why, why))
    else:
        out.append(AxisSource('floor.z', floor.axis, floor.measured_topic, floor.msg_type,
                              layout.output(floor).mount, floor))
    return tuple(out)
