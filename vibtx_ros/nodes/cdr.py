# SPDX-License-Identifier: Apache-2.0
"""
The seat_predictor's message path: raw CDR in, pre-serialized CDR out.

Used by :class:`vibtx_ros.nodes.seat_predictor.SeatPredictorNode`. Letting
rclpy build a Python message per input (an ``Imu`` is a header, a quaternion,
three vectors and three 9-element covariance arrays) only to read one to three
``float64`` fields, and converting a Python ``Imu`` back to C per prediction,
is the costly part of a Python node (the node benchmark's ``messages`` variant
keeps that path as the peer; the README's benchmark table has the numbers). So
inputs are subscribed as raw bytes (``create_subscription(..., raw=True)``) and
decoded, and predictions are
published as bytes, by the ROS-free codec :mod:`vibtx_ros.bagio.codec` (the
one ``vibtx predict`` and the bag reader use): same stamps, same float64
values. This module only wires it to rclpy: the typestore, and rclpy's
deserializer for input types the typestore lacks.
"""

from __future__ import annotations

from rclpy.serialization import deserialize_message
from rosbags.typesys import Stores, get_typestore

from vibtx_ros.bagio.codec import Decoder
from vibtx_ros.nodes.rclpy_helpers import field_getter, message_class

__all__ = ['raw_decoder', 'typestore']


def typestore():
    """Return the message definitions of the node's ROS distribution (Jazzy)."""
    return get_typestore(Stores.ROS2_JAZZY)


def raw_decoder(msg_type: str, fields, store):
    """
    Build ``decode(raw) -> (stamp_s, values)`` for one input type and its fields.

    Parameters
    ----------
    msg_type : str
        Message type.
    fields : sequence of str
        Dotted fields, in the order ``values`` returns them.
    store : rosbags.typesys.store.Typestore
        Message definitions (:func:`typestore`).

    Returns
    -------
    callable
        ``decode(raw: bytes) -> (float, list of float)``; the stamp is
        ``sec + 1e-9 * nanosec`` (s). Raises on bytes that are not a message
        of the type.
    """
    if msg_type in store.fielddefs:
        return Decoder(store, msg_type, fields).one
    cls = message_class(msg_type)  # a type outside the typestore: rclpy decodes it
    getters = [field_getter(msg_type, f) for f in fields]

    def decode(raw):
        msg = deserialize_message(raw, cls)
        st = msg.header.stamp
        return st.sec + 1e-9 * st.nanosec, [g(msg) for g in getters]
    return decode
