# SPDX-License-Identifier: Apache-2.0
"""
``vibtx echo TOPIC [--count N] [--field F]``: print what a node publishes, without ros2cli.

Subscribes to TOPIC with the type its publishers announce (waiting at most --wait-s for
one) and a QoS every one of them matches (transient local for latched summaries), and
prints each message as indented text, or only the dotted field F
(linear_acceleration.z, status[0].values). Stops after N messages (default: until
Ctrl-C, exit 130). Needs ROS 2 (rclpy). Beside vibtx play: play a bag into the nodes,
echo what they publish (seat/accel_predicted, /diagnostics, seat/exposure,
transmissibility/summary).

The subscription lives in :mod:`vibtx_ros.nodes.topic_listener`.
"""

from __future__ import annotations

import sys

from vibtx_ros.errors import VibtxError

__all__ = ['register', 'run']


def register(sub) -> None:
    """Add the ``echo`` parser."""
    p = sub.add_parser('echo', help='print the messages a node publishes on a topic',
                       description=__doc__.split('\n\n')[1])
    p.add_argument('topic', metavar='TOPIC', help='topic name (seat/accel_predicted, '
                                                  '/diagnostics ...)')
    p.add_argument('--count', type=int, default=0, metavar='N',
                   help='stop after N messages (default 0: until Ctrl-C)')
    p.add_argument('--field', default='', metavar='F',
                   help='print only this dotted field (linear_acceleration.z)')
    p.add_argument('--wait-s', type=float, default=10.0, metavar='S',
                   help='longest wait for a publisher, s (default 10)')
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``vibtx echo``."""
    if args.count < 0:
        raise VibtxError(f'--count={args.count}: must be 0 (no limit) or more')
    if not 0 < args.wait_s <= 3600:
        raise VibtxError(f'--wait-s={args.wait_s:g}: must be in 0..3600 s')
    try:    # the ROS side lives in nodes/; without ROS 2 it cannot be imported
        from vibtx_ros.nodes.topic_listener import echo  # noqa: PLC0415 -- optional: rclpy
    except ImportError as exc:
        if (exc.name or '').startswith('vibtx_ros'):
            raise
        raise VibtxError(f'needs ROS 2 (rclpy), which is not installed here ({exc}): '
                         "pip install 'vibtx_ros[ros]', or source a ROS 2 Jazzy install"
                         ) from None

    def out(text: str) -> None:
        print(text, flush=True)

    def say(line: str) -> None:
        print(f'vibtx echo: {line}', file=sys.stderr, flush=True)

    echo(args.topic, count=args.count, field=args.field, wait_s=args.wait_s, out=out,
         say=say)
    return 0
