# SPDX-License-Identifier: Apache-2.0
r"""
What the output sensors of a simulated field test record: three-axis seat IMU, floor IMU.

A model declares its outputs as a list (:attr:`~vibtx_ros.dynamics.model.Model.outputs`),
each along one axis of the vehicle frame (REP 103: x forward, y left, z up) and measured on
a topic (``measured_topic``, ``field``). :func:`output_topics` groups them by topic: outputs
that share a topic are one sensor, one message (the tractor configs: the seat's vertical
``z1`` on ``seat/accel`` ``linear_acceleration.z`` and its fore-aft ``0.9 th2''`` on the same
message's ``linear_acceleration.x``; the cab floor under the seat ``z2'' + 0.28 th2''`` on
its own seat-base IMU, ``floor/accel``).

Each output is recorded as an accelerometer reports it (:func:`measured_output`): its
dynamic acceleration, plus ``gravity`` on the vertical (z) axis only (a level sensor: the
fore-aft and lateral axes carry no gravity), plus ``accel_bias`` on every axis, plus white
noise of ``noise_rms`` drawn from that output's own random stream, so adding an output
changes no other recorded value.

**Lateral (y) is measured only.** The models are pitch-plane models (heave and pitch, no
roll, no lateral DoF), so no output predicts the seat's lateral acceleration, yet a real
seat IMU records it, and on tractors it can equal or exceed the vertical (lateral sway of a
high seat on the tractor's roll: "The influence of tractor-seat height above the ground on
lateral vibrations", Sensors 14(10):19713, 2014). The simulator writes a stated stand-in on
the seat IMU's ``linear_acceleration.y`` (:func:`lateral_field`): zero-phase band-limited
Gaussian noise (:func:`~vibtx_ros.sim.excitation.band_limited_noise`, a 4th-order Butterworth
band-pass run forwards and backwards: flat between the band edges, falling at 48 dB per
octave outside them) of the r.m.s. ``lateral_rms`` over the record, in the band
``lateral_low_hz`` to ``lateral_high_hz`` (default 1-3 Hz: around the roll natural
frequency of farm tractors on their tyres, 1.5-1.9 Hz, Sjoflot & Suggs, J. agric. Engng
Res. 17:22-32, 1972), plus the bias and the sensor's noise. It does not depend on the track
or the speed (a roll model would): it is there so that the three-axis exposure has a y to
weigh, and a prediction has an axis it cannot predict, never as a prediction.

An IMU recorded turned (``orientations``) or through a mounting that is not its field as it
is takes the world specific force vector (``x``: the topic's fore-aft outputs, ``y``: the
lateral, ``z``: its vertical output with gravity, plus isotropic noise), rotated into its
frame (:func:`vibtx_ros.sim.sensor_recording._imu_fields`): the simplest honest design for a
multi-output IMU; its first output must then be the vertical one, whose mounting orients it.
"""

from __future__ import annotations

import numpy as np

from vibtx_ros.dynamics.model import Model, OutputSpec

__all__ = ['LATERAL_FIELD', 'lateral_field', 'measured_output', 'output_topics']

#: The field of a seat IMU that carries the measured-only lateral acceleration.
LATERAL_FIELD = 'linear_acceleration.y'


def output_topics(model: Model) -> dict[str, list[OutputSpec]]:
    """
    Return the model's outputs grouped by measured topic, in the model's order.

    Parameters
    ----------
    model : Model
        The model.

    Returns
    -------
    dict of str to list of OutputSpec
        ``measured_topic -> outputs`` recorded on it; the first topic is the seat's
        (:attr:`~vibtx_ros.dynamics.model.Model.output`).
    """
    out: dict[str, list[OutputSpec]] = {}
    for o in model.outputs:
        out.setdefault(o.measured_topic, []).append(o)
    return out


def lateral_field(group: list[OutputSpec]) -> str | None:
    """
    Return the field the measured-only lateral goes on, or None.

    The seat IMU's ``linear_acceleration.y`` when its topic is a ``sensor_msgs/msg/Imu``
    read from ``linear_acceleration`` and no output of the topic already takes that field.

    Parameters
    ----------
    group : list of OutputSpec
        The outputs of the seat's topic (:func:`output_topics`' first entry).

    Returns
    -------
    str or None
        :data:`LATERAL_FIELD`, or None when the topic cannot carry it.
    """
    head = group[0]
    if head.msg_type != 'sensor_msgs/msg/Imu':
        return None
    if any(not o.field.startswith('linear_acceleration.') for o in group):
        return None
    if any(o.field == LATERAL_FIELD or o.axis == 'y' for o in group):
        return None
    return LATERAL_FIELD


def measured_output(output: OutputSpec, true: np.ndarray, *, gravity: float, bias: float,
                    noise_rms: float, rng: np.random.Generator) -> np.ndarray:
    """
    Return what an accelerometer along the output's axis records, m/s^2.

    Parameters
    ----------
    output : OutputSpec
        The output (its ``axis``).
    true : numpy.ndarray
        Its dynamic acceleration, m/s^2.
    gravity : float
        Added on a vertical (z) output only, m/s^2 (REP 145: +9.80665 level).
    bias : float
        Added on every axis, m/s^2.
    noise_rms : float
        R.m.s. of the white sensor noise, m/s^2 (0: none, ``rng`` untouched).
    rng : numpy.random.Generator
        This output's own noise stream.

    Returns
    -------
    numpy.ndarray
        The recorded values.
    """
    v = true + gravity + bias if output.axis == 'z' else true + bias
    if noise_rms:
        v = v + noise_rms * rng.standard_normal(v.size)
    return v
