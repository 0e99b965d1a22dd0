# SPDX-License-Identifier: Apache-2.0
"""
What the sensors of a simulated field test record, as the message fields of their topics.

The input channels as measured (:func:`measured_inputs`: accelerometers with gravity,
bias and noise; the hitch load pins' forces from :func:`pin_sensors`), one message per
sensor (:class:`Recorder`: as its field is, through its mounting, or turned by an
orientation, :func:`unit_quaternion`), and one message per output topic
(:func:`record_outputs`, the output IMUs of :mod:`vibtx_ros.sim.output_sensors`).

Imported by :mod:`vibtx_ros.sim.simulator` (the field tests); it imports
:mod:`~vibtx_ros.sim.output_sensors`.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from vibtx_ros.bagio.series import StampedSeries
from vibtx_ros.dynamics.hitch_pins import hitch_geometry, pin_forces, wrench_on_pins
from vibtx_ros.dynamics.model import OutputSpec
from vibtx_ros.errors import ModelError
from vibtx_ros.sim.output_sensors import lateral_field, measured_output

__all__ = ['Recorder', 'measured_inputs', 'pin_sensors', 'record_outputs', 'unit_quaternion']


def measured_inputs(model, res: dict, forces: dict, pins: dict, substeps: int, keep: slice,
                     gravity: float, accel_bias: float, input_noise_rms: float,
                     force_noise_rms: float, in_noise_rng, pin_noise_rng) -> tuple[dict, dict]:
    """
    Return what each input channel measures and the ground motion of the moving ones.

    The motion channels' accelerometers add ``gravity`` and ``accel_bias``, m/s^2.
    """
    measured, ground = {}, {}
    for ch in model.channels:
        if not ch.motion:
            if ch.name in forces:
                measured[ch.name] = forces[ch.name][::substeps][keep].copy()
                continue
            v = pins[ch.dof]
            if force_noise_rms:
                v = v + force_noise_rms * pin_noise_rng.standard_normal(v.size)
            measured[ch.name] = v
        else:
            ground[ch.name] = {'z': res['disp'][ch.dof][keep], 'dz': res['vel'][ch.dof][keep],
                               'd2z': res['accel'][ch.dof][keep]}
            a = ground[ch.name]['d2z'] + gravity + accel_bias
            if input_noise_rms:
                a = a + input_noise_rms * in_noise_rng.standard_normal(a.size)
            measured[ch.name] = a
    return measured, ground


def pin_sensors(model, machine, res: dict, forces: dict, substeps: int, keep: slice,
                 gravity: float) -> dict[str, np.ndarray]:
    """
    Return what each hitch load pin records: the implement's forces on the linkage, N.

    From the implement's own motion in the simulation (its CoG accelerations),
    the wrench on it (the scenario's forces at the CoG, and its weight when
    ``gravity`` is reported) and :func:`~vibtx_ros.dynamics.hitch_pins.pin_forces`.
    """
    out: dict[str, np.ndarray] = {}
    for comp, info in getattr(model, 'pinned', {}).items():
        dofs = list(info['dofs'])
        accel = np.array([res['accel'][d][keep] for d in dofs])
        wrench = np.zeros_like(accel)
        for ch in machine.channels:
            if ch.name in forces and ch.dof in dofs:
                wrench[dofs.index(ch.dof)] += forces[ch.name][::substeps][keep]
        mass = np.asarray(info['mass'])
        wrench[2] -= mass[0] * gravity  # the weight, in what a pin records
        W = wrench_on_pins(mass[0], mass[3:], accel, wrench)
        geo = hitch_geometry(model.substructures[comp].meta['points'])
        for key, v in pin_forces(geo, W).items():
            out[f'{comp}.{key}'] = v
    return out


class Recorder:
    """Write one sensor's values as the message fields its reading (and orientation) give."""

    def __init__(self, t: np.ndarray, frames: dict, turns: dict, accel_bias: float, flat):
        self.t, self.frames, self.turns, self.accel_bias, self.flat = (t, frames, turns,
                                                                       accel_bias, flat)

    def frame(self, name: str) -> str:
        """Return the ``header.frame_id`` of sensor ``name``."""
        return self.frames.get(name, f'{name}_link')

    def __call__(self, name, topic, msg_type, reading, values, noise, motion,
                 horizontal=None) -> StampedSeries:
        """Return sensor ``name``'s series on ``topic``: ``values`` as its message records them."""
        bias = self.accel_bias
        if name in self.turns or (motion and not reading.identity):
            fields, raw = _imu_fields(name, reading, values - bias, bias, noise,
                                      self.turns.get(name), self.flat, horizontal)
        elif reading.identity:
            fields, raw = reading.fields, values
        else:
            fields, raw = _mounted_fields(name, reading, values)
        return StampedSeries(topic, msg_type, fields, self.t, raw, frame_id=self.frame(name))


def record_outputs(topics: dict, rec: Recorder, model, layout, groups: dict, outputs: dict,
                   outputs_true: dict, lateral: np.ndarray, gravity: float, bias: float,
                   noise_rms: float, lateral_rng) -> dict[str, str]:
    """
    Put one message per output topic in ``topics``; return the lateral field of each.

    Outputs sharing a topic are one IMU; the first topic's IMU also records the lateral.
    """
    lateral_on = {}
    for i, (topic, group) in enumerate(groups.items()):
        head = group[0]
        cols = {o.field: outputs[o.name] for o in group}
        if len(cols) < len(group):
            raise ModelError(f'outputs {[o.name for o in group]} of {model.name}: two record '
                             f'the same field of {topic!r}')
        lat = lateral_field(group) if i == 0 else None
        if lat:
            cols[lat] = measured_output(OutputSpec('lateral', '', '', topic, axis='y'),
                                        lateral, gravity=gravity, bias=bias,
                                        noise_rms=noise_rms, rng=lateral_rng)
            lateral_on[topic] = lat
        if head.name in rec.turns or not all(layout.output(o).reading.identity
                                             for o in group):
            if head.axis != 'z':
                raise ModelError(f'{head.name}: an oriented IMU records its first output '
                                 f'vertical; {head.name!r} is along {head.axis}')
            fore_aft = [outputs_true[o.name] for o in group[1:] if o.axis == 'x']
            horizontal = (sum(fore_aft) if fore_aft else None, lateral if lat else None)
            topics[topic] = rec(head.name, topic, head.msg_type, layout.output(head).reading,
                                outputs[head.name][:, None], noise_rms, True, horizontal)
        else:
            topics[topic] = StampedSeries(topic, head.msg_type, list(cols), rec.t,
                                          np.column_stack(list(cols.values())),
                                          frame_id=rec.frame(head.name))
    return lateral_on


def unit_quaternion(q, name: str) -> np.ndarray:
    """Return ``q`` (x, y, z, w) normalised, or raise ModelError naming ``name``."""
    q = np.asarray(q, dtype=float).reshape(-1)
    n = float(np.linalg.norm(q)) if q.size == 4 and np.isfinite(q).all() else 0.0
    if n < 1e-9:
        raise ModelError(f'orientations[{name!r}]: {q.tolist()} is not a quaternion '
                         '(x, y, z, w) of non-zero finite norm')
    return q / n


def _upright(axis: np.ndarray) -> np.ndarray:
    """Return the quaternion (x, y, z, w) of the smallest rotation taking ``axis`` to z."""
    v = np.cross(axis, [0.0, 0.0, 1.0])
    w = 1.0 + float(axis[2])
    q = np.array([1.0, 0.0, 0.0, 0.0]) if w < 1e-12 else np.append(v, w)
    return q / np.linalg.norm(q)


def _imu_fields(name: str, reading, specific: np.ndarray, bias: float, noise_rms: float,
                q: np.ndarray | None, rng, horizontal=None) -> tuple[list[str], np.ndarray]:
    """
    Record an IMU at orientation ``q``: its three axes and its orientation quaternion.

    ``specific`` is the world-vertical specific force (acceleration, gravity, vertical
    noise), m/s^2; the horizontal axes get noise of the same r.m.s. (isotropic noise,
    drawn in the world frame so the vertical share equals an upright sensor's) plus the
    world fore-aft and lateral accelerations ``horizontal = (x, y)`` (either None: none);
    the bias adds to every sensor axis. Without ``q`` the IMU is turned so that its
    mounting's axis (sign of the scale included) is vertical; a scale's magnitude
    divides what it records.
    """
    mounts = reading.mounts
    if len(mounts) != 1 or mounts[0].vector_field != 'linear_acceleration':
        raise ModelError(f'{name}: only an accelerometer read from linear_acceleration (one '
                         f'channel) can be oriented; it reads {list(reading.labels)}')
    m = mounts[0]
    if q is None:
        q = _upright(np.sign(m.scale) * np.asarray(m.axis))
    n = specific.shape[0]
    world = np.column_stack([noise_rms * rng.standard_normal(n),
                             noise_rms * rng.standard_normal(n), specific[:, 0]])
    for k, h in enumerate(horizontal or ()):
        if h is not None:
            world[:, k] += h
    sensor = Rotation.from_quat(q).inv().apply(world) / abs(m.scale) + bias
    fields = ['linear_acceleration.x', 'linear_acceleration.y', 'linear_acceleration.z',
              'orientation.x', 'orientation.y', 'orientation.z', 'orientation.w',
              'orientation_covariance[0]']  # 0: an estimate of unknown covariance
    return fields, np.column_stack([sensor, np.broadcast_to(q, (n, 4)), np.zeros(n)])


def _mounted_fields(name: str, reading, values: np.ndarray) -> tuple[list[str], np.ndarray]:
    """
    Return message fields whose mounting (the layout's ``reading``) reads ``values`` back.

    A scalar field gets value / scale; the channels on one 3-vector field get the
    smallest vector whose projections they read (the pseudo-inverse of their scaled
    axes: exact for up to three independent axes).
    """
    fields: list[str] = []
    cols: list[np.ndarray] = []
    groups: dict[str, list[int]] = {}
    for k, m in enumerate(reading.mounts):
        if m.gravity != 'none':
            raise ModelError(f'{name}: gravity: orientation on {m.field!r} needs an oriented '
                             'accelerometer of one channel to simulate')
        if m.vector_field is None:
            fields.append(m.field)
            cols.append(values[:, k] / m.scale)
        else:
            groups.setdefault(m.vector_field, []).append(k)
    for vec, ks in groups.items():
        A = np.array([reading.mounts[k].scale * np.asarray(reading.mounts[k].axis) for k in ks])
        raw = values[:, ks] @ np.linalg.pinv(A).T
        fields += [f'{vec}.{a}' for a in 'xyz']
        cols += list(raw.T)
    return fields, np.column_stack(cols)
