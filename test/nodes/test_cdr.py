# SPDX-License-Identifier: Apache-2.0
"""
The seat_predictor's raw message path (bagio.codec via nodes.cdr) against rclpy's own.

Truth: ``rclpy.serialization`` (the rmw's CDR implementation) and the
message-object path of :mod:`vibtx_ros.nodes.rclpy_helpers` (``stamp_to_s``,
``s_to_stamp``, ``field_getter``): the raw path must give the same float64
values bit for bit, and its published bytes must deserialize to the message
the message path builds.
"""

import math
import struct

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu, NavSatFix

from vibtx_ros.bagio.codec import float64_layout
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.bench.ros.predictor import prediction_message
from vibtx_ros.nodes.cdr import raw_decoder, row_writer, typestore
from vibtx_ros.nodes.rclpy_helpers import field_getter, s_to_stamp, stamp_to_s
from vibtx_ros.engine.rep145 import prediction_template, prediction_topics, with_gravity

pytestmark = pytest.mark.ros

STORE = typestore()
SPECIAL = [0.0, -0.0, 5e-324, -1.7976931348623157e308, math.inf, -math.inf, 1.0 / 3.0]


def _bits(x: float) -> bytes:
    return struct.pack('<d', x)


@pytest.mark.parametrize(('msg_type', 'cls', 'fields'), [
    ('sensor_msgs/msg/Imu', Imu, ['linear_acceleration.z']),
    ('sensor_msgs/msg/Imu', Imu, ['orientation.w', 'linear_acceleration.x',
                                  'angular_velocity.y']),
    ('geometry_msgs/msg/WrenchStamped', WrenchStamped,
     ['wrench.force.z', 'wrench.force.x', 'wrench.torque.y']),
])
def test_raw_decoder_equals_rclpy_for_every_frame_id_length(msg_type, cls, fields):
    """Frame ids of 0..17 characters (every alignment), random and special values."""
    rng = np.random.default_rng(7)
    decode = raw_decoder(msg_type, fields, STORE)
    getters = [field_getter(msg_type, f) for f in fields]
    assert all(f in float64_layout(STORE, msg_type) for f in fields)  # the fast path
    n = 0
    for length in range(18):
        for value in [*SPECIAL, *rng.standard_normal(3) * 10.0 ** rng.integers(-300, 300, 3)]:
            msg = cls()
            msg.header.frame_id = 'x' * length
            msg.header.stamp.sec = int(rng.integers(0, 2**31 - 1))
            msg.header.stamp.nanosec = int(rng.integers(0, 10**9))
            for i, f in enumerate(fields):
                obj = msg
                parts = f.split('.')
                for p in parts[:-1]:
                    obj = getattr(obj, p)
                setattr(obj, parts[-1], float(value) * (i + 1))
            raw = serialize_message(msg)
            t, values = decode(raw)
            back = deserialize_message(raw, cls)
            assert _bits(t) == _bits(stamp_to_s(back.header.stamp))
            assert [_bits(v) for v in values] == [_bits(g(back)) for g in getters]
            n += 1
    assert n == 18 * 10


def test_raw_decoder_nan_passes_through():
    msg = Imu()
    msg.linear_acceleration.z = math.nan
    _, (z,) = raw_decoder('sensor_msgs/msg/Imu', ['linear_acceleration.z'], STORE)(
        serialize_message(msg))
    assert math.isnan(z)


def test_types_without_a_float64_payload_are_deserialized():
    """NavSatFix has a status and an int8 field: no raw layout, fully deserialized instead."""
    fields = ['latitude', 'altitude']
    assert float64_layout(STORE, 'sensor_msgs/msg/NavSatFix') is None
    msg = NavSatFix()
    msg.header.frame_id = 'gps'
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345
    msg.latitude, msg.altitude = 48.1, 512.25
    t, values = raw_decoder('sensor_msgs/msg/NavSatFix', fields, STORE)(serialize_message(msg))
    assert t == 12 + 1e-9 * 345 and values == [48.1, 512.25]


def test_published_prediction_equals_the_message_path():
    """Each serialized prediction deserializes to the Imu the message path publishes."""
    model = load_model('tractor')
    template = prediction_template(model, STORE, 'seat')
    # tractor.yaml: the seat's vertical (z) and fore-aft (x) share seat/accel_predicted
    assert template.fields == ('linear_acceleration.z', 'linear_acceleration.x')
    rng = np.random.default_rng(3)
    t = 1.7e9 + np.cumsum(rng.uniform(0.001, 0.01, 50))
    z, x = rng.standard_normal(50), rng.standard_normal(50)
    msgs = list(template.messages(t.tolist(), np.stack([z, x], axis=1).tolist()))
    assert len(msgs) == 50
    # vibtx predict serializes its copy with rows(): the node's bytes, every message
    assert [bytes(r) for r in template.rows(t, np.stack([z, x], axis=1))] == msgs
    ref = Imu()  # built by hand: REP 145 no orientation / angular velocity estimate,
    ref.header.frame_id = 'seat'  # the acceleration estimated with an unknown covariance
    ref.orientation_covariance[0] = -1.0
    ref.angular_velocity_covariance[0] = -1.0
    # z and x predicted with the default 1-sigma 0.1 m/s^2; y unpredicted: (1000 m/s^2)^2
    ref.linear_acceleration_covariance[4] = 1.0e6
    ref.linear_acceleration_covariance[0] = ref.linear_acceleration_covariance[8] = 0.1 ** 2
    assert prediction_message(model, 'seat', STORE) == ref  # the message-object peer's
    for ti, zi, xi, raw in zip(t, z, x, msgs, strict=True):
        s_to_stamp(float(ti), ref.header.stamp)
        ref.linear_acceleration.z = float(zi)
        ref.linear_acceleration.x = float(xi)
        assert deserialize_message(raw, Imu) == ref
        assert abs(stamp_to_s(ref.header.stamp) - ti) <= 2.4e-7  # float64 spacing at 1.7e9 s


@pytest.mark.parametrize('include_gravity', [True, False])
def test_row_writer_gives_the_template_bytes_of_every_topic(include_gravity):
    """The node's per-row writer: the bytes of Template.messages after with_gravity (numpy)."""
    model = load_model('tractor')
    topics = prediction_topics(model)
    assert [len(pt.columns) for pt in topics] == [2, 1]  # seat z and x; the floor's z
    rng = np.random.default_rng(4)
    n = 40
    t = 1.7e9 + np.cumsum(rng.uniform(0.001, 0.01, n))
    Y = rng.standard_normal((n, len(model.outputs)))
    Y[:6] = np.array(SPECIAL[:6])[:, None]  # -0.0 stays -0.0 where no g is added
    rows = Y.tolist()
    for pt in topics:
        template = prediction_template(model, STORE, 'seat', topic=pt.topic)
        ref = list(template.messages(
            t.tolist(), with_gravity(pt, Y[:, list(pt.columns)], include_gravity).tolist()))
        write = row_writer(template, pt.columns, pt.vertical, include_gravity)
        got = [m for i in range(n) for m in write(t[i:i + 1].tolist(), rows[i:i + 1])]
        assert got == ref
        assert write(t.tolist(), rows) == ref  # several rows in one call


def test_truncated_message_raises_not_misreads():
    """A message cut short raises (the node counts and drops it) instead of reading garbage."""
    msg = Imu()
    msg.header.frame_id = 'front_axle'
    raw = serialize_message(msg)
    decode = raw_decoder('sensor_msgs/msg/Imu', ['linear_acceleration.z'], STORE)
    for cut in (0, 3, 10, 20, len(raw) // 2):
        with pytest.raises(Exception):  # noqa: B017, PT011 - struct or rclpy error
            decode(raw[:cut])
