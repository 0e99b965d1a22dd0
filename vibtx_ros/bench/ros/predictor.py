# SPDX-License-Identifier: Apache-2.0
"""
predictor: the seat_predictor node under a chosen executor and message path.

The node benchmark's entry point (``python -m vibtx_ros.bench.ros.predictor
--ros-args -p model_config:=tractor.yaml ...``): the seat_predictor node,
spun by the executor ``VIBTX_EXECUTOR`` names (``events``, the default, as
``ros2 run vibtx_ros seat_predictor`` runs it, or ``single``; see
:mod:`vibtx_ros.bench.ros.spin`), with the message path
``VIBTX_CALLBACK`` names:

* ``node`` (default): the node exactly as shipped (raw CDR in,
  pre-serialized out, :mod:`vibtx_ros.nodes.cdr`);
* ``messages``: :class:`MessagePathSeatPredictorNode`, the same node with
  rclpy message objects in and out, as a straightforward rclpy node would be
  written (the peer: same predictions, more CPU per message).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from rclpy.serialization import deserialize_message

from vibtx_ros.bench.ros.spin import env_choice, spin_from_env
from vibtx_ros.nodes.rclpy_helpers import field_getter, message_class, s_to_stamp
from vibtx_ros.nodes.seat_predictor import SeatPredictorNode
from vibtx_ros.engine.rep145 import prediction_template, with_gravity

__all__ = ['CALLBACKS', 'MessagePathSeatPredictorNode', 'main', 'node_factory',
           'prediction_message']

CALLBACKS = ('node', 'messages')


def prediction_message(model, frame_id: str, store, topic: str | None = None):
    """Return a published prediction as an rclpy message (the message-object peer)."""
    template = prediction_template(model, store, frame_id, topic=topic)
    return deserialize_message(template.bytes, message_class(template.msgtype))


class MessagePathSeatPredictorNode(SeatPredictorNode):
    """The seat_predictor with deserialized rclpy messages in and Python ``Imu`` out."""

    def _subscribe(self, inp, qos):
        ks = [self.predictor.channel_index(ch.name) for ch in inp.channels]
        getters = [field_getter(inp.msg_type, ch.field) for ch in inp.channels]
        feed, publish = self.predictor.feed_rows, self._publish

        def callback(msg):
            st = msg.header.stamp
            t = st.sec + 1e-9 * st.nanosec
            for k, get in zip(ks, getters, strict=True):
                publish(*feed(k, t, get(msg)))
            self._last_wall = time.monotonic()
        return self.create_subscription(message_class(inp.msg_type), inp.topic, callback, qos)

    def _publish(self, stamps, rows):
        if not stamps:
            return
        t, Y = np.array(stamps), np.array(rows)
        if getattr(self, '_msg_frame', None) != self.frame_id:
            self._msgs = [prediction_message(self.predictor.model, self.frame_id, self._store,
                                             pt.topic) for pt in self._topics]
            self._msg_frame = self.frame_id
        for pt, msg, pub in zip(self._topics, self._msgs, self._pubs, strict=True):
            axes = [f.rsplit('.', 1)[1] for f in pt.fields]   # linear_acceleration.<axis>
            y = with_gravity(pt, Y[:, list(pt.columns)], self.include_gravity)  # as the node
            for ti, row in zip(t.tolist(), y.tolist(), strict=True):
                s_to_stamp(ti, msg.header.stamp)
                for axis, v in zip(axes, row, strict=True):
                    setattr(msg.linear_acceleration, axis, v)
                pub.publish(msg)


def node_factory():
    """
    Return the node class ``VIBTX_CALLBACK`` selects.

    Raises
    ------
    ValueError
        If the variable holds anything but one of :data:`CALLBACKS`.
    """
    name = env_choice('VIBTX_CALLBACK', CALLBACKS)
    return SeatPredictorNode if name == 'node' else MessagePathSeatPredictorNode


def main(args=None) -> None:
    """Run the seat_predictor node with the executor and message path from the environment."""
    try:
        factory = node_factory()
    except ValueError as exc:
        print(f'error: {exc}', file=sys.stderr, flush=True)
        raise SystemExit(2) from None
    raise SystemExit(spin_from_env(factory, args))


if __name__ == '__main__':
    main()
