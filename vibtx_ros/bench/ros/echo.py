# SPDX-License-Identifier: Apache-2.0
"""
echo: the reference Python node for the node benchmark (receive, republish, nothing else).

Each input topic (sensor-data QoS, like the seat_predictor's inputs) is
republished message by message on ``echo/<topic>`` with reliable QoS (like
the seat_predictor's output), through the same spin helper
(:func:`vibtx_ros.nodes.rclpy_helpers.spin_node`, ``EventsExecutor``; see
:mod:`vibtx_ros.bench.ros.spin` for ``VIBTX_EXECUTOR``). The messages
are deserialized into Python objects and serialized again, as any Python
node that reads a field must, so this is the throughput limit of an rclpy
node on this machine: whatever the seat_predictor does on top costs rate.

Run as ``python -m vibtx_ros.bench.ros.echo --ros-args -p
"input_topics:=[front_wheel/accel, hitch/wrench]" -p
"input_types:=[sensor_msgs/msg/Imu, geometry_msgs/msg/WrenchStamped]"``;
``input_types`` may be empty (every input is ``sensor_msgs/msg/Imu``).
"""

from __future__ import annotations

import os

from rclpy.node import Node

from vibtx_ros.errors import ConfigError
from vibtx_ros.bench.ros.spin import spin_from_env
from vibtx_ros.nodes.rclpy_helpers import RELIABLE_QOS, SENSOR_QOS, describe, message_class

__all__ = ['EchoNode', 'echo_topic', 'main']

IMU = 'sensor_msgs/msg/Imu'


def echo_topic(topic: str) -> str:
    """Return the output topic on which the echo node republishes ``topic``."""
    return 'echo/' + topic.lstrip('/')


class EchoNode(Node):
    """Republish every message of each input topic on ``echo/<topic>``."""

    def __init__(self):
        super().__init__('echo')
        self.declare_parameter('input_topics', ['front_wheel/accel'], describe(
            'Topics to republish (sensor-data QoS in, reliable out on echo/<topic>).'))
        self.declare_parameter('input_types', [''], describe(
            f'Message type per input topic; empty means {IMU}.'))
        topics = list(self.get_parameter('input_topics').value)
        types = [t for t in self.get_parameter('input_types').value if t]
        if not types:
            types = [IMU] * len(topics)
        if len(types) != len(topics):
            raise ConfigError(f'parameter input_types has {len(types)} entries for '
                              f'{len(topics)} input_topics {topics}: give one per topic')
        self.subs = []
        self.pubs = []
        for topic, msg_type in zip(topics, types, strict=True):
            cls = message_class(msg_type)
            pub = self.create_publisher(cls, echo_topic(topic), RELIABLE_QOS)
            # The bound publish itself is the callback: nothing else runs per message.
            self.subs.append(self.create_subscription(cls, topic, pub.publish, SENSOR_QOS))
            self.pubs.append(pub)
        self.get_logger().info(f'echo: {len(topics)} topics, pid {os.getpid()}')


def main(args=None) -> None:
    """Run the echo node; ``VIBTX_EXECUTOR`` picks the executor (events by default)."""
    raise SystemExit(spin_from_env(EchoNode, args))


if __name__ == '__main__':
    main()
