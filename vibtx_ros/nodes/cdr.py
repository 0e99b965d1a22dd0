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

import struct

from rclpy.serialization import deserialize_message
from rosbags.typesys import Stores, get_typestore

from vibtx_ros.bagio.codec import Decoder, split_stamp
from vibtx_ros.engine.rep145 import STANDARD_GRAVITY
from vibtx_ros.nodes.rclpy_helpers import field_getter, message_class

__all__ = ['raw_decoder', 'row_writer', 'typestore']

_STAMP = struct.Struct('<iI')   # header.stamp at CDR offset 4 (as bagio.codec writes it)
_F64 = struct.Struct('<d')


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


def row_writer(template, columns, vertical, include_gravity: bool):
    """
    Build ``write(stamps, rows) -> list of bytes``: one prediction topic's messages per row.

    The bytes of ``template.messages(stamps, with_gravity(pt, Y[:, columns], ...))``
    (:class:`vibtx_ros.bagio.codec.Template`, :func:`vibtx_ros.engine.rep145.with_gravity`)
    from rows of Python floats, with no numpy array or generator per row (the node publishes
    every row as it completes): the same stamp split and float64 values (``v + g``, IEEE, as
    numpy adds it) in one reused buffer. ``template``: the topic's message, its fields in
    ``columns`` order; ``columns``: the row's entries of those fields
    (:attr:`PredictedTopic.columns`); ``vertical``: positions in ``columns`` of the z fields,
    where ``include_gravity`` adds :data:`~vibtx_ros.engine.rep145.STANDARD_GRAVITY`.
    """
    offs = tuple(template.offsets)
    if len(offs) != len(columns):
        raise ValueError(f'{len(columns)} columns for a message of {len(offs)} fields')
    up = set(vertical) if include_gravity else set()
    pairs = list(enumerate(zip(offs, columns, strict=True)))
    plain = tuple(oc for j, oc in pairs if j not in up)
    lifted = tuple(oc for j, oc in pairs if j in up)
    buf = bytearray(template.bytes)
    pack_stamp, pack_f64, g = _STAMP.pack_into, _F64.pack_into, STANDARD_GRAVITY

    def write(stamps, rows) -> list[bytes]:
        out = []
        for t, row in zip(stamps, rows, strict=True):
            pack_stamp(buf, 4, *split_stamp(t))
            for o, c in plain:
                pack_f64(buf, o, row[c])
            for o, c in lifted:
                pack_f64(buf, o, row[c] + g)
            out.append(bytes(buf))
        return out
    return write
