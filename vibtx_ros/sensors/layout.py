# SPDX-License-Identifier: Apache-2.0
"""
The sensor layout: how each channel and each measured output is read from its messages.

The physics (:mod:`vibtx_ros.dynamics`) names a model's channels by input, DoF, quantity and
field; the layout says how each value is read from its message: a
:class:`~vibtx_ros.signal.mounting.Mount` per channel (scale, direction, ``gravity:
orientation``), a :class:`~vibtx_ros.signal.mounting.Reading` per input topic, and per
output its measured topic, field and mounting. It is built from the config's ``inputs:``
and ``outputs:`` blocks (:meth:`SensorLayout.of`), which is where a mounting is validated
against its message type, with the file and line of the block; :func:`sensor_layout` gives a
model's layout, built once per model. A channel or output the config does not declare (a
model built in code, the simulator's road inputs) is read as its field is.

Every command and node that reads sensors builds the layout when it loads its model
(:func:`sensor_layout`), so a bad mounting fails there with its line; the physics alone
(``vibtx modes``, ``vibtx frf``) does not look at the mountings.
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import TYPE_CHECKING, Any

from vibtx_ros.dynamics.models.schema import location
from vibtx_ros.errors import ConfigError, VibtxError
from vibtx_ros.signal.mounting import Mount, Reading

if TYPE_CHECKING:
    from vibtx_ros.dynamics.model import InputSpec, Model, OutputSpec

__all__ = ['InputSensors', 'OutputSensor', 'SensorLayout', 'sensor_layout']


@dataclass(frozen=True)
class InputSensors:
    """
    How one input topic's messages give its channels.

    Parameters
    ----------
    name : str
        The input (:attr:`~vibtx_ros.dynamics.model.InputSpec.name`).
    topic, msg_type : str
        Its topic and message type.
    fields : tuple of str
        The channels' fields, in channel order.
    mounts : tuple of Mount
        How each channel is read, in channel order.
    """

    name: str
    topic: str
    msg_type: str
    fields: tuple[str, ...]
    mounts: tuple[Mount, ...]

    @cached_property
    def reading(self) -> Reading:
        """The message fields to decode and how they give the channel values."""
        return Reading(self.mounts)


@dataclass(frozen=True)
class OutputSensor:
    """
    Where one model output is measured and how its value is read.

    Parameters
    ----------
    name : str
        The output (:attr:`~vibtx_ros.dynamics.model.OutputSpec.name`).
    measured_topic, msg_type : str
        The measured topic and its message type.
    field : str
        The field, e.g. ``'linear_acceleration.z'``.
    axis : {'x', 'y', 'z'}
        The vehicle axis the output is along.
    mount : Mount
        How the measured value is read (:mod:`vibtx_ros.signal.mounting`). The prediction
        is always the upright sensor's acceleration, on :attr:`prediction_field`.
    """

    name: str
    measured_topic: str
    msg_type: str
    field: str
    axis: str
    mount: Mount

    @cached_property
    def reading(self) -> Reading:
        """How the measured value is read from its message."""
        return Reading([self.mount])

    @property
    def prediction_field(self) -> str:
        """
        The field the prediction is published on: :attr:`field`, or the axis of its vector.

        The prediction is the upright sensor's acceleration, unscaled: with a mounting the
        measured seat's ``linear_acceleration.y, scale: -1`` or its ``linear_acceleration``
        projected onto a direction, it goes to ``linear_acceleration.<axis>``.
        """
        vec = self.mount.vector_field
        return self.field if self.mount.identity or vec is None else f'{vec}.{self.axis}'


def _output_default(out: OutputSpec) -> OutputSensor:
    return OutputSensor(out.name, out.measured_topic, out.msg_type, out.field, out.axis,
                        Mount(out.field))


@dataclass(frozen=True)
class SensorLayout:
    """
    How a model's channels and outputs are read from their messages (module docstring).

    Parameters
    ----------
    inputs : mapping of str to InputSensors
        Input name -> how its channels are read.
    outputs : mapping of str to OutputSensor
        Output name -> where it is measured and how.
    """

    inputs: Mapping[str, InputSensors] = field(default_factory=dict)
    outputs: Mapping[str, OutputSensor] = field(default_factory=dict)
    _defaults: dict = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def of(cls, cfg: Mapping | None) -> SensorLayout:
        """
        Build and validate the layout of a loaded config.

        Parameters
        ----------
        cfg : mapping or None
            A validated config (:func:`~vibtx_ros.dynamics.config.load_config`) with its
            ``'_raw'`` blocks; None: every value read as its field is.

        Returns
        -------
        SensorLayout
            Its inputs and outputs.

        Raises
        ------
        ConfigError
            A mounting that means nothing or reads a field its message type does not have,
            or ``gravity: orientation`` on a message that is not ``sensor_msgs/msg/Imu``;
            named with the file and line of the block.
        """
        if cfg is None:
            return cls()
        raw = cfg['_raw']
        inputs = {}
        for i, inp in enumerate(cfg['inputs']):
            block = raw['inputs'][i]
            mounts = tuple(_mount(ch, inp['gravity'], inp['msg_type'], block['channels'][j],
                                  block, f'inputs[{i}].channels[{j}]')
                           for j, ch in enumerate(inp['channels']))
            inputs[inp['name']] = InputSensors(inp['name'], inp['topic'], inp['msg_type'],
                                               tuple(ch['field'] for ch in inp['channels']),
                                               mounts)
        outputs = {}
        for o in cfg['outputs']:
            mount = _mount(o, o['gravity'], o['msg_type'], o['raw'], o['raw'], o['key'])
            outputs[o['name']] = OutputSensor(o['name'], o['measured_topic'], o['msg_type'],
                                              o['field'], o['axis'], mount)
        return cls(inputs, outputs)

    def input(self, inp: InputSpec) -> InputSensors:
        """
        Return how an input's channels are read (as their fields are, if not declared).

        Parameters
        ----------
        inp : InputSpec
            An input of the model.
        """
        fields = tuple(ch.field for ch in inp.channels)
        own = self.inputs.get(inp.name)
        if own is not None and own.fields == fields:
            return own
        key = ('input', inp.name, fields, inp.topic, inp.msg_type)
        if key not in self._defaults:
            self._defaults[key] = InputSensors(inp.name, inp.topic, inp.msg_type, fields,
                                               tuple(Mount(f) for f in fields))
        return self._defaults[key]

    def mounts(self, inp: InputSpec) -> tuple[Mount, ...]:
        """Return how each channel of ``inp`` is read, in channel order."""
        return self.input(inp).mounts

    def reading(self, inp: InputSpec) -> Reading:
        """Return the fields to decode for ``inp`` and how they give its channels."""
        return self.input(inp).reading

    def output(self, out: OutputSpec) -> OutputSensor:
        """
        Return where an output is measured and how (as its field is, if not declared).

        Parameters
        ----------
        out : OutputSpec
            An output of the model.
        """
        own = self.outputs.get(out.name)
        if own is not None and own.field == out.field:
            return own
        key = ('output', out.name, out.field, out.measured_topic, out.msg_type, out.axis)
        if key not in self._defaults:
            self._defaults[key] = _output_default(out)
        return self._defaults[key]


_LAYOUTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def sensor_layout(model: Model) -> SensorLayout:
    """
    Return a model's sensor layout, built from its config once per model.

    Parameters
    ----------
    model : Model
        A loaded model (its ``config``; None: every value read as its field is).

    Returns
    -------
    SensorLayout
        The same object on every call for the same model.

    Raises
    ------
    ConfigError
        As :meth:`SensorLayout.of`.
    """
    layout = _LAYOUTS.get(model)
    if layout is None:
        layout = SensorLayout.of(getattr(model, 'config', None))
        _LAYOUTS[model] = layout
    return layout


def _mount(block: dict, gravity: str, msg_type: str, raw: Any, raw_gravity: Any,
           key: str) -> Mount:
    """
    Build a channel's :class:`~vibtx_ros.signal.mounting.Mount` from its config block.

    A mounting other than the field as it is is checked against the message type when
    the Jazzy typestore defines it (every field it reads must be a numeric scalar).
    Errors name the channel's line, or the line of the ``gravity:`` they come from.
    """
    try:
        mount = Mount(block['field'], block['scale'], block['direction'])
        if not mount.identity:
            _check_fields(msg_type, mount.sources)
    except ConfigError as exc:
        raise ConfigError(f'{location(raw, "field")}: {key}: {exc}') from None
    if gravity == 'none':
        return mount
    try:
        if msg_type != 'sensor_msgs/msg/Imu':
            raise ConfigError(f'gravity: orientation needs sensor_msgs/msg/Imu (its '
                              f'orientation quaternion), not {msg_type}')
        return replace(mount, gravity=gravity)
    except ConfigError as exc:
        raise ConfigError(f'{location(raw_gravity, "gravity")}: {key}: {exc}') from None


def _check_fields(msg_type: str, fields: Sequence[str]) -> None:
    """Raise ConfigError unless each field is a numeric scalar of ``msg_type`` (if known)."""
    from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415 -- start-up: rosbags

    from vibtx_ros.bagio.fields import resolve  # noqa: PLC0415 -- start-up: rosbags

    store = get_typestore(Stores.ROS2_JAZZY)
    if msg_type not in store.fielddefs:
        return
    for f in fields:
        try:
            resolve(store, msg_type, f)
        except VibtxError as exc:
            raise ConfigError(str(exc)) from None
