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
* gravity: ``include_gravity`` (default true, as REP 145 says) adds
  :data:`STANDARD_GRAVITY` to z (never x), the reading of an upright accelerometer at
  rest (:func:`with_gravity`: the node and ``vibtx predict`` add it alike, so both write
  the same bits); false keeps the dynamic acceleration alone. ``vibtx predict`` records
  the setting in the bag's ``custom_data`` (``vibtx.predict``); reading a recorded
  prediction back as the seat's dynamic acceleration, the analysis removes g where that
  record, or for a bag without it the data (a mean near g on z), says it is there
  (:mod:`vibtx_ros.analysis.recorded_gravity`; README "What the prediction message says").

ROS-free: the field names and constants, which topic carries which output
(:func:`prediction_topics`) and the message template (:func:`prediction_template`) the
seat_predictor node and ``vibtx predict`` both publish or record through.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, NamedTuple

from vibtx_ros.errors import ConfigError

if TYPE_CHECKING:
    from vibtx_ros.dynamics.model import Model

__all__ = ['AXES', 'PREDICTION_STD', 'STANDARD_GRAVITY', 'UNPREDICTED_VARIANCE',
           'PredictedTopic', 'covariance', 'imu_constants', 'prediction_template',
           'prediction_topics', 'with_gravity']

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


class PredictedTopic(NamedTuple):
    """One published prediction topic and the outputs it carries."""

    topic: str
    """The topic (relative, remappable): ``seat/accel_predicted``."""
    msg_type: str
    """Its message type (``sensor_msgs/msg/Imu``)."""
    fields: tuple[str, ...]
    """The fields set per message, one per output on the topic."""
    columns: tuple[int, ...]
    """Each field's output: its column of
    :meth:`~vibtx_ros.engine.predictor.SeatPredictor.feed_all`'s ``Y``."""
    vertical: tuple[int, ...]
    """Positions in :attr:`fields` of the z axes (where ``include_gravity`` adds g)."""
    stds: tuple[float | None, ...]
    """Each field's configured 1-sigma (m/s^2), None: the predictor's ``prediction_std``."""


def prediction_topics(model: Model) -> tuple[PredictedTopic, ...]:
    """
    Group the model's outputs by prediction topic, the first output's topic first.

    Outputs on one topic share its messages (the seat's vertical on
    ``linear_acceleration.z``, its fore-aft on ``.x``); each output gives one field,
    :attr:`~vibtx_ros.sensors.layout.OutputSensor.prediction_field`.

    Raises
    ------
    ConfigError
        Two outputs on one field of a topic, or one topic with two message types.
    """
    # the node imports this module before the model code (its first log line comes first)
    from vibtx_ros.sensors.layout import sensor_layout  # noqa: PLC0415 -- start-up: sensors.layout

    layout = sensor_layout(model)
    groups: dict[str, list[int]] = {}
    for k, o in enumerate(model.outputs):
        groups.setdefault(o.topic, []).append(k)
    topics = []
    for topic, cols in groups.items():
        outs = [model.outputs[k] for k in cols]
        fields = tuple(layout.output(o).prediction_field for o in outs)
        if len(set(fields)) < len(fields) or len({o.msg_type for o in outs}) > 1:
            raise ConfigError(f'outputs {[o.name for o in outs]} share the topic {topic!r} '
                              f'with fields {list(fields)} and types '
                              f'{sorted({o.msg_type for o in outs})}: each needs its own field '
                              'of one message type')
        vertical = tuple(i for i, f in enumerate(fields) if f.endswith('.z'))
        topics.append(PredictedTopic(topic, outs[0].msg_type, fields, tuple(cols), vertical,
                                     tuple(o.std for o in outs)))
    return tuple(topics)


def with_gravity(pt: PredictedTopic, y, include_gravity: bool):
    """
    Return one topic's prediction rows as published: g added to its z fields when asked.

    Parameters
    ----------
    pt : PredictedTopic
        The topic (:attr:`PredictedTopic.vertical`: its z fields).
    y : numpy.ndarray
        ``(n, len(pt.fields))`` predicted dynamic accelerations, m/s^2.
    include_gravity : bool
        Add :data:`STANDARD_GRAVITY` to the z fields (REP 145's upright accelerometer).

    Returns
    -------
    numpy.ndarray
        ``y`` itself when nothing is added, else a copy with the z columns ``+ g``.
    """
    if not include_gravity or not pt.vertical:
        return y
    y = y.copy()
    y[:, list(pt.vertical)] += STANDARD_GRAVITY
    return y


def prediction_template(model: Model, typestore, frame_id: str, *,
                        prediction_std: float | None = None, topic: str | None = None):
    """
    Return a published prediction: the message of one prediction topic with its fields set.

    One definition for the seat_predictor node and ``vibtx predict``: a
    ``sensor_msgs/msg/Imu`` carrying, for each output on the topic
    (:func:`prediction_topics`), the predicted acceleration (no DC; gravity on z as
    :func:`with_gravity` adds it) of the upright point on its field
    (``seat/accel_predicted``: the seat's vertical on ``linear_acceleration.z``, its
    fore-aft on ``.x``; the measured seat's mounting does not apply); an axis no output
    predicts (y: the pitch-plane model has no lateral motion) is 0 with the variance
    :data:`UNPREDICTED_VARIANCE`; orientation and angular velocity have no estimate
    (``covariance[0] = -1``); a predicted axis' variance is its output's ``std ** 2``, else
    ``prediction_std ** 2`` (this module's conventions).

    Parameters
    ----------
    model : Model
        Declares the outputs.
    typestore : rosbags.typesys.store.Typestore
        Message definitions.
    frame_id : str
        ``header.frame_id``.
    prediction_std : float, optional
        1-sigma of a predicted axis without its own ``std``, m/s^2;
        :data:`PREDICTION_STD` by default.
    topic : str, optional
        The prediction topic; default the first output's (``model.output.topic``).

    Returns
    -------
    vibtx_ros.bagio.codec.Template
        ``messages(t, Y)`` gives the CDR bytes to publish or record (``Y`` rows: the
        topic's fields, in :attr:`PredictedTopic.fields` order).
    """
    from vibtx_ros.bagio.codec import Template  # noqa: PLC0415 -- start-up: rosbags

    want = model.output.topic if topic is None else topic
    pt = next((p for p in prediction_topics(model) if p.topic == want), None)
    if pt is None:
        raise ConfigError(f'no output of {model.name!r} is published on {want!r}')
    std = PREDICTION_STD if prediction_std is None else prediction_std
    stds = {f.rsplit('.', 1)[1]: std if s is None else s for f, s in zip(pt.fields, pt.stds,
                                                                         strict=True)}
    constants = (imu_constants(pt.fields, stds) if pt.msg_type == 'sensor_msgs/msg/Imu'
                 else None)
    return Template(typestore, pt.msg_type, list(pt.fields), frame_id, constants=constants)
