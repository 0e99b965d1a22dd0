# SPDX-License-Identifier: Apache-2.0
"""
``vibtx play BAG [--rate X] [--loop] [--topics T ...] [--clock [HZ]]``: publish a bag over DDS.

Publishes the messages of BAG on their topics with their recorded timing, as ros2 bag
play does, for machines without ros2cli: raw serialized messages (any type whose
Python message package is installed), each topic with the QoS its publishers offered
when recorded (reliable, volatile, depth 1000 when the bag has none), timing scaled
by --rate on a monotonic clock that does not drift, --loop to repeat until stopped,
--topics to play only some, --clock to publish the bag time on /clock (40 Hz, or the
rate given). Publishing starts when every topic has a subscriber (at most --wait-s
after the publishers are created): running nodes then hear the first message. Ctrl-C
or SIGTERM stops it (exit 130). Needs ROS 2 (rclpy).

Schedule, QoS choice and clock are :mod:`vibtx_ros.bagio.playback` (ROS-free); the
publishers are :mod:`vibtx_ros.nodes.bag_player`.
"""

from __future__ import annotations

import sys

from vibtx_ros import bagio
from vibtx_ros.errors import BagError, VibtxError
from vibtx_ros.bagio.playback import CLOCK_HZ, SETTINGS, Playback, Timing, play_topics

__all__ = ['register', 'run']


def register(sub) -> None:
    """Add the ``play`` parser."""
    p = sub.add_parser('play', help='publish a bag over DDS with its recorded timing',
                       description=__doc__.split('\n\n')[1])
    p.add_argument('bag', metavar='BAG', help='bag folder or .mcap/.db3 file')
    p.add_argument('--topics', nargs='+', default=None, metavar='TOPIC',
                   help='play only these topics (with or without the leading /)')
    SETTINGS.without('clock').add_options(p)
    clock = SETTINGS['clock']
    p.add_argument('--clock', type=float, nargs='?', const=CLOCK_HZ, default=None,
                   metavar='HZ', help=f'{clock.help} Without a value: {CLOCK_HZ:g} Hz, as '
                                      'ros2 bag play --clock.')
    p.set_defaults(func=run)


def _say(line: str) -> None:
    print(f'vibtx play: {line}', file=sys.stderr, flush=True)


def _summary(playback, timing, rate: float) -> str:
    laps = f', {timing.laps} laps' if playback.loop else ''
    odd = f', {playback.out_of_order} out of order in the bag' if playback.out_of_order else ''
    ticks = f', {timing.ticks} /clock ticks' if timing.ticks else ''
    return (f'played {sum(timing.sent.values())} messages on {len(timing.sent)} topics'
            f'{ticks} in {timing.wall_s:.2f} s at rate {rate:g}{laps}{odd}; lateness max '
            f'{1e3 * timing.max_late_s:.2f} ms, mean {1e3 * timing.mean_late_s:.3f} ms, '
            f'{timing.over_1ms} of {timing.n} sends over 1 ms')


def _ros_side():
    """Import the bag player node; without ROS 2 (rclpy) say what to install, in one line."""
    try:    # the ROS side lives in nodes/; imported only when a bag is played
        from vibtx_ros.nodes import bag_player  # noqa: PLC0415 -- optional: rclpy
    except ImportError as exc:
        if (exc.name or '').startswith('vibtx_ros'):
            raise
        raise VibtxError(f'needs ROS 2 (rclpy), which is not installed here ({exc}): '
                         "pip install 'vibtx_ros[ros]', or source a ROS 2 Jazzy install"
                         ) from None
    return bag_player


def _topics(args, installed) -> list:
    """Return the topics to play, their types installed; warn about those skipped."""
    # the bag is read through first: a truncated one is refused before anything is sent
    topics, skipped = installed(play_topics(bagio.connections(args.bag), args.topics))
    wanted = [t for t in skipped if args.topics is not None]
    if wanted or not topics:
        raise BagError(f'cannot play {", ".join(wanted or skipped) or "an empty bag"}'
                       + (f': {"; ".join(skipped.values())}' if skipped else ''))
    for topic, why in skipped.items():
        _say(f'warning: skipping {topic}: {why}')
    for t in topics:
        if t.note:
            _say(f'warning: {t.topic}: {t.note}')
    return topics


def run(args) -> int:
    """Run ``vibtx play``."""
    values = SETTINGS.from_args(args)
    ros = _ros_side()
    topics = _topics(args, ros.installed)
    playback = Playback(lambda: ((c.topic, ns, raw) for c, ns, raw in bagio.messages(args.bag)),
                        rate=values['rate'], loop=values['loop'],
                        topics=[t.topic for t in topics], clock=values['clock'])
    _say(f'playing {args.bag}: {len(topics)} topics at rate {values["rate"]:g}'
         + (', looping' if values['loop'] else '')
         + (f', /clock at {values["clock"]:g} Hz' if values['clock'] else ''))
    timing = Timing()
    try:
        ros.play(topics, playback, wait_s=values['wait_s'], timing=timing, say=_say)
    except KeyboardInterrupt:  # say what was sent; the CLI says it was interrupted
        print(_summary(playback, timing, values['rate']), flush=True)
        raise
    if not timing.sent:
        raise BagError(f'bag {str(args.bag)!r} has no messages on '
                       f'{", ".join(t.topic for t in topics)}')
    print(_summary(playback, timing, values['rate']))
    return 0
