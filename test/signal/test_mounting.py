# SPDX-License-Identifier: Apache-2.0
"""
Sensor mounting against scipy's rotations: scale, direction, gravity from the quaternion.

Truth: :class:`scipy.spatial.transform.Rotation` (an independent quaternion
implementation) turns a world specific force into the sensor frame; the mounting
must read the world vertical back.
"""

import math
import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vibtx_ros.bagio import StampedSeries
from vibtx_ros.errors import BagError, ConfigError
from vibtx_ros.signal.mounting import GRAVITY, Mount, Reading, world_z_in_sensor

RNG = np.random.default_rng(17)
ACCEL = [f'linear_acceleration.{a}' for a in 'xyz']
QUAT = ['orientation.x', 'orientation.y', 'orientation.z', 'orientation.w',
        'orientation_covariance[0]']


def _sensor(rot: Rotation, world: np.ndarray) -> np.ndarray:
    """Return what an IMU at ``rot`` records of the world acceleration: specific force."""
    return rot.inv().apply(world + [0.0, 0.0, GRAVITY])


def _raw(reading: Reading, columns: dict) -> np.ndarray:
    return np.column_stack([columns[f] for f in reading.fields])


def test_world_vertical_in_the_sensor_frame_is_scipys():
    q = RNG.normal(size=(200, 4)) * RNG.uniform(0.1, 5.0, size=(200, 1))  # any norm
    got = np.column_stack(world_z_in_sensor(*q.T))
    want = Rotation.from_quat(q).inv().apply([0.0, 0.0, 1.0])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)


@pytest.mark.parametrize('gravity', ['none', 'orientation'])
def test_direction_reads_the_world_vertical_of_a_rotated_imu(gravity):
    rots = Rotation.random(5, random_state=3)
    n = 400
    for rot in rots:
        world = RNG.normal(size=(n, 3))            # horizontal motion too: projected out
        up = rot.inv().apply([0.0, 0.0, 1.0])
        mount = Mount('linear_acceleration', direction=tuple(3.7 * up), gravity=gravity)
        np.testing.assert_allclose(np.linalg.norm(mount.direction), 1.0, rtol=1e-15)
        reading = Reading([mount])
        f = _sensor(rot, world)
        q = np.broadcast_to(rot.as_quat(), (n, 4))
        cols = dict(zip(ACCEL, f.T, strict=True))
        cols.update(zip(QUAT, [*q.T, np.zeros(n)], strict=True))
        v = reading.values(_raw(reading, cols))[:, 0]
        want = world[:, 2] + (GRAVITY if gravity == 'none' else 0.0)
        np.testing.assert_allclose(v, want, rtol=0, atol=1e-12)


def test_gravity_follows_a_changing_orientation():
    # A rocking IMU (+-20 deg about a slowly turning axis): the orientation's vertical takes
    # gravity out exactly at every sample; the fixed direction only reads its projection.
    n = 500
    t = np.linspace(0.0, 5.0, n)
    rot = Rotation.from_rotvec(np.column_stack([0.35 * np.sin(2 * t), 0.2 * np.cos(3 * t),
                                                t]))
    world = RNG.normal(size=(n, 3))
    f = rot.inv().apply(world + [0.0, 0.0, GRAVITY])
    reading = Reading([Mount(c, gravity='orientation') for c in ACCEL])
    cols = dict(zip(ACCEL, f.T, strict=True))
    cols.update(zip(QUAT, [*rot.as_quat().T, np.zeros(n)], strict=True))
    got = reading.values(_raw(reading, cols))
    np.testing.assert_allclose(got, rot.inv().apply(world), rtol=0, atol=1e-12)


@pytest.mark.parametrize('euler, field, scale', [
    ((180.0, 0.0, 0.0), 'linear_acceleration.z', -1.0),   # upside down
    ((90.0, 0.0, 0.0), 'linear_acceleration.y', 1.0),     # on its side: y up
    ((-90.0, 0.0, 0.0), 'linear_acceleration.y', -1.0),   # on the other side: y down
    ((0.0, 90.0, 0.0), 'linear_acceleration.x', -1.0),    # nose up: x down
])
def test_a_sign_and_a_field_read_an_imu_turned_by_right_angles(euler, field, scale):
    rot = Rotation.from_euler('xyz', euler, degrees=True)
    world = RNG.normal(size=(50, 3))
    f = _sensor(rot, world)
    q = np.broadcast_to(rot.as_quat(), (50, 4))
    for gravity in ('none', 'orientation'):
        reading = Reading([Mount(field, scale, gravity=gravity)])
        cols = dict(zip(ACCEL, f.T, strict=True))
        cols.update(zip(QUAT, [*q.T, np.zeros(50)], strict=True))
        v = reading.values(_raw(reading, cols))[:, 0]
        want = world[:, 2] + (GRAVITY if gravity == 'none' else 0.0)
        np.testing.assert_allclose(v, want, rtol=0, atol=1e-12)


def test_scale_calibrates_and_a_field_as_it_is_is_untouched():
    plain = Reading([Mount('wrench.force.x'), Mount('wrench.force.z')])
    assert plain.identity and plain.fields == ('wrench.force.x', 'wrench.force.z')
    raw = RNG.normal(size=(10, 2))
    np.testing.assert_array_equal(plain.values(raw), raw)
    pins = Reading([Mount('wrench.force.x', -1.0), Mount('wrench.force.z', 2.5)])
    assert not pins.identity
    np.testing.assert_array_equal(pins.values(raw), raw * [-1.0, 2.5])
    assert pins.labels == ('-1*wrench.force.x', '2.5*wrench.force.z')


def test_one_message_gives_the_bits_of_a_whole_column():
    rot = Rotation.random(random_state=8)
    reading = Reading([Mount('linear_acceleration', 0.5, (0.3, -0.2, 0.9), 'orientation'),
                       Mount('linear_acceleration.y', -1.0, gravity='orientation')])
    assert reading.fields == (*ACCEL, *QUAT)   # each field decoded once
    n = 64
    cols = dict(zip(ACCEL, _sensor(rot, RNG.normal(size=(n, 3))).T, strict=True))
    cols.update(zip(QUAT, [*np.broadcast_to(rot.as_quat(), (n, 4)).T, np.zeros(n)],
                    strict=True))
    raw = _raw(reading, cols)
    whole = reading.values(raw)
    rows = np.array([reading.one(r) for r in raw.tolist()])
    assert np.array_equal(whole, rows)


@pytest.mark.parametrize('quat, cov0, why', [
    ((0.0, 0.0, 0.0, 0.0), 0.0, 'zero norm'),
    ((math.nan, 0.0, 0.0, 1.0), 0.0, 'not finite'),
    ((0.0, math.inf, 0.0, 1.0), 0.0, 'not finite'),
    ((0.0, 0.0, 0.0, 1.0), -1.0, r'orientation_covariance\[0\] = -1'),
])
def test_orientations_that_give_no_vertical_are_refused(quat, cov0, why):
    reading = Reading([Mount('linear_acceleration.z', gravity='orientation')])
    good = [9.9, 0.0, 0.0, 0.0, 1.0, 0.0]
    bad = [9.9, *quat, cov0]
    raw = np.array([good, good, bad, good, bad])
    assert reading.problems(raw).tolist() == [False, False, True, False, True]
    assert reading.problem(good) == ''
    assert pytest.approx(reading.one(good)[0]) == 9.9 - GRAVITY
    assert re.search(why, reading.problem(bad))
    series = StampedSeries('/front_axle/imu', 'sensor_msgs/msg/Imu', reading.fields,
                           10.0 + np.arange(5) / 100, raw)
    with pytest.raises(BagError, match=rf"'front_axle/imu': .*{why}.* at stamp 10\.020000000 s "
                                       r'\(2 of 5 messages\)') as err:
        reading.series(series)
    assert '\n' not in str(err.value)
    # a normalised quaternion is not needed: only the direction of q matters
    scaled = [9.9, 0.0, 0.0, 0.0, 3.0, 0.0]
    assert reading.one(scaled) == reading.one(good)


@pytest.mark.parametrize('kwargs, message', [
    ({'field': 'linear_acceleration', 'direction': (0.0, 0.0, 0.0)}, 'non-zero 3-vector'),
    ({'field': 'linear_acceleration', 'direction': (0.0, math.nan, 1.0)}, 'finite non-zero'),
    ({'field': 'linear_acceleration', 'direction': (1e-300, 0.0, 0.0)}, 'non-zero'),
    ({'field': 'linear_acceleration.z', 'direction': (0.0, 0.0, 1.0)},
     'one component; give field: linear_acceleration'),
    ({'field': 'linear_acceleration.z', 'scale': 0.0}, 'non-zero finite'),
    ({'field': 'linear_acceleration.z', 'scale': math.inf}, 'non-zero finite'),
    ({'field': 'wrench.force.z', 'gravity': 'orientation'}, 'not an accelerometer field'),
    ({'field': 'linear_acceleration.z', 'gravity': 'quaternion'}, 'is not one of'),
])
def test_a_mounting_that_means_nothing_is_refused(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        Mount(**kwargs)


def test_description_says_the_direction_is_normalised():
    m = Mount('linear_acceleration', direction=(0.0, 1.0, 1.0))
    assert m.direction == pytest.approx((0.0, math.sqrt(0.5), math.sqrt(0.5)), rel=1e-15)
    assert '(0.0000, 0.7071, 0.7071)' in m.describe()
    assert m.sources == tuple(ACCEL) and m.vector_field == 'linear_acceleration'
    assert Mount('wrench.torque.y').axis == (0.0, 1.0, 0.0)
