r"""
A cheaper message path for the seat_predictor: raw CDR in, pre-serialized CDR out.

Proposed for :class:`vibtx_ros.nodes.seat_predictor.SeatPredictorNode` (not
wired there; the node benchmark runs it through
``VIBTX_CALLBACK=fast python -m vibtx_ros.nodes.bench_predictor``). Per input
message the stock node lets rclpy build a Python message (an ``Imu`` is a
header, a quaternion, three vectors and three 9-element covariance arrays)
only to read one to three ``float64`` fields, and per prediction it converts a
Python ``Imu`` back to C before serializing it. Here:

* inputs are taken as raw CDR bytes (``create_subscription(..., raw=True)``)
  and the stamp and fields are unpacked with :mod:`struct` at their offsets.
  For a header + ``float64``-only type (``sensor_msgs/msg/Imu``,
  ``geometry_msgs/msg/WrenchStamped``) the layout after the 4-byte
  encapsulation header is

  .. code-block:: text

      0: int32 sec   4: uint32 nanosec   8: uint32 L   12: frame_id (L bytes, NUL)
      base = (12 + L + 7) & ~7 (relative), float64 k at base + 8 k

  so each message's offsets follow from its own ``L``; big-endian data or
  another type falls back to rclpy's deserializer;
* predictions are published as the bytes of the node's own ``Imu`` (same
  frame_id, covariances and stamp rounding) with the stamp and
  ``linear_acceleration.z`` patched in.

The stamp is formed as ``sec + 1e-9 * nanosec`` exactly as the node does and
the values are the same ``float64`` bytes, so the predictions are bit for bit
the stock node's (checked by the node benchmark against the analytic step
response, and by ``test/nodes/test_bench_smoke.py``).
"""

from __future__ import annotations

import struct
import time

from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu

from vibtx_ros.nodes.common import RELIABLE_INPUT_QOS, SENSOR_QOS, field_getter, message_class
from vibtx_ros.nodes.seat_predictor import SeatPredictorNode

__all__ = ['FastSeatPredictorNode', 'cdr_base', 'float64_leaves', 'raw_decoder']

_STAMP = struct.Struct('<iI')
_U32 = struct.Struct('<I')
_F64 = struct.Struct('<d')


def cdr_base(raw: bytes) -> int:
    """
    Return the byte offset of the first ``float64`` after the header of a CDR message.

    Parameters
    ----------
    raw : bytes
        Serialized little-endian message whose first member is a ``std_msgs/Header``.

    Returns
    -------
    int
        ``4 + ((12 + L + 7) & ~7)``, ``L`` the frame_id length (with its NUL).
    """
    (n,) = _U32.unpack_from(raw, 12)
    return 4 + ((12 + n + 7) & ~7)


def _set(msg, field: str, value: float) -> None:
    parts = field.split('.')
    for p in parts[:-1]:
        msg = getattr(msg, p)
    setattr(msg, parts[-1], value)


def float64_leaves(msg_type: str, fields) -> list[int] | None:
    """
    Return the ``float64`` index after the header of each field, or None if not applicable.

    Parameters
    ----------
    msg_type : str
        Message type, e.g. ``'sensor_msgs/msg/Imu'``.
    fields : sequence of str
        Dotted ``float64`` fields.

    Returns
    -------
    list of int or None
        Indices ``k`` (offset ``base + 8 k``), or None when the type is not a
        header followed only by ``float64`` values, a field is not such a value,
        or the decoded probe values disagree with rclpy's (then use rclpy).
    """
    cls = message_class(msg_type)
    msg = cls()
    if not hasattr(msg, 'header'):
        return None
    msg.header.frame_id = 'probe'
    markers = [-1.2345678901234567e-123 * (i + 1) for i in range(len(fields))]
    try:
        for f, m in zip(fields, markers, strict=True):
            _set(msg, f, m)
    except (AttributeError, TypeError):
        return None
    raw = serialize_message(msg)
    base = cdr_base(raw)
    if (len(raw) - base) % 8:
        return None
    leaves = []
    for m in markers:
        pos = raw.find(_F64.pack(m), base)
        if pos < 0 or (pos - base) % 8:
            return None
        leaves.append((pos - base) // 8)
    # Self-check on a second frame_id length: offsets follow L, values match rclpy's.
    msg.header.frame_id = 'another_frame'
    raw = serialize_message(msg)
    back = deserialize_message(raw, cls)
    base = cdr_base(raw)
    for f, k in zip(fields, leaves, strict=True):
        if _F64.unpack_from(raw, base + 8 * k)[0] != field_getter(msg_type, f)(back):
            return None
    return leaves


def raw_decoder(msg_type: str, fields):
    """
    Build ``decode(raw) -> (stamp_s, values)`` for one input type and its fields.

    Parameters
    ----------
    msg_type : str
        Message type.
    fields : sequence of str
        Dotted fields, in the order ``values`` returns them.

    Returns
    -------
    callable
        ``decode(raw: bytes) -> (float, list of float)``; the stamp is
        ``sec + 1e-9 * nanosec`` (s), as the stock node computes it.
    """
    leaves = float64_leaves(msg_type, fields)
    cls = message_class(msg_type)
    getters = [field_getter(msg_type, f) for f in fields]
    unpack_stamp, unpack_f64, unpack_u32 = _STAMP.unpack_from, _F64.unpack_from, _U32.unpack_from

    def slow(raw):
        msg = deserialize_message(raw, cls)
        st = msg.header.stamp
        return st.sec + 1e-9 * st.nanosec, [g(msg) for g in getters]

    if leaves is None:
        return slow

    def decode(raw):
        if raw[1] != 1:  # CDR encapsulation: 1 = little endian
            return slow(raw)
        sec, nsec = unpack_stamp(raw, 4)
        base = 4 + ((12 + unpack_u32(raw, 12)[0] + 7) & ~7)
        return sec + 1e-9 * nsec, [unpack_f64(raw, base + 8 * k)[0] for k in leaves]
    return decode


class FastSeatPredictorNode(SeatPredictorNode):
    """The seat_predictor with raw-CDR input callbacks and pre-serialized output."""

    def __init__(self):
        super().__init__()
        qos = (SENSOR_QOS if self.get_parameter('input_qos').value == 'sensor_data'
               else RELIABLE_INPUT_QOS)
        for sub in self.subs:
            self.destroy_subscription(sub)
        self.subs = []
        for inp in self.predictor.inputs:
            ks = [self.predictor.channel_index(ch.name) for ch in inp.channels]
            decode = raw_decoder(inp.msg_type, [ch.field for ch in inp.channels])
            self.subs.append(self.create_subscription(
                message_class(inp.msg_type), inp.topic, self._raw_callback(ks, decode), qos,
                raw=True))
        self._out_frame = None
        self._out = bytearray()
        self._out_z = 0

    def _raw_callback(self, ks, decode):
        feed = self.predictor.feed
        publish = self._publish
        monotonic = time.monotonic

        def callback(raw):
            t, values = decode(raw)
            for k, v in zip(ks, values, strict=True):
                publish(feed(k, t, v))
            self._last_wall = monotonic()
        return callback

    def _template(self) -> None:
        msg = Imu()
        msg.header.frame_id = self.frame_id
        msg.orientation_covariance[0] = -1.0  # as SeatPredictorNode._publish
        msg.angular_velocity_covariance[0] = -1.0
        msg.linear_acceleration_covariance[0] = -1.0
        self._out = bytearray(serialize_message(msg))
        self._out_z = cdr_base(self._out) + 8 * float64_leaves(
            'sensor_msgs/msg/Imu', ['linear_acceleration.z'])[0]
        self._out_frame = self.frame_id

    def _publish(self, ready):
        t, y = ready
        if len(t) == 0:
            return
        if self._out_frame != self.frame_id:
            self._template()
        buf, z, pub = self._out, self._out_z, self.pub.publish
        pack_stamp, pack_f64 = _STAMP.pack_into, _F64.pack_into
        for ti, yi in zip(t.tolist(), y.tolist(), strict=True):
            sec, nsec = divmod(int(round(ti * 1e9)), 1_000_000_000)  # as common.s_to_stamp
            pack_stamp(buf, 4, sec, nsec)
            pack_f64(buf, z, yi)
            pub(bytes(buf))
