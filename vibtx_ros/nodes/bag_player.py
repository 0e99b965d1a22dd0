# SPDX-License-Identifier: Apache-2.0
"""
The bag player of ``vibtx play``: one publisher per topic, raw CDR out, ``/clock``.

Thin rclpy wiring around :mod:`vibtx_ros.bagio.playback`, which decides what goes out when
and with which QoS. Messages are published as the bag's serialized bytes
(``Publisher.publish(bytes)``, rmw's serialized publish), so every type whose Python
message package is installed plays unchanged; a topic whose type is not installed is
skipped with a warning (an error when ``--topics`` names it). The node is not spun: it
has nothing to receive, and publishing needs no executor.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from vibtx_ros import interrupt
from vibtx_ros.nodes.rclpy_helpers import message_class
from vibtx_ros.bagio.playback import Due, Playback, PlayTopic, Timing, pace

__all__ = ['ACK_WAIT_S', 'CLOCK_QOS', 'SETTLE_S', 'BagPlayer', 'installed', 'play', 'qos_profile']

CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.BEST_EFFORT)
"""``/clock``: the newest value only, best effort (rclcpp's ``ClockQoS``; rclpy's time
source subscribes so)."""

SETTLE_S = 0.25
"""Wait after every topic has matched a subscriber, before the first message, s."""

ACK_WAIT_S = 5.0
"""Longest wait, after the last message, for reliable subscribers to acknowledge it."""


def qos_profile(qos: dict) -> QoSProfile:
    """Return the rclpy profile of an offer from :func:`vibtx_ros.bagio.playback.offered_qos`."""
    keep_all = qos['history'] == 'keep_all'
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if keep_all else HistoryPolicy.KEEP_LAST,
        depth=int(qos['depth']),
        reliability=(ReliabilityPolicy.BEST_EFFORT if qos['reliability'] == 'best_effort'
                     else ReliabilityPolicy.RELIABLE),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if qos['durability'] == 'transient_local'
                    else DurabilityPolicy.VOLATILE))


def installed(topics: Sequence[PlayTopic]) -> tuple[list[PlayTopic], dict[str, str]]:
    """
    Split topics into those whose message type is installed here and the others.

    Returns
    -------
    usable : list of PlayTopic
        Topics a publisher can be created for.
    skipped : dict of str to str
        Topic -> why not (``message type 'acme_msgs/msg/Thing' not found: ...``).
    """
    usable, skipped = [], {}
    for t in topics:
        try:
            message_class(t.msgtype)
        except ValueError as exc:
            skipped[t.topic] = str(exc)
        else:
            usable.append(t)
    return usable, skipped


class BagPlayer(Node):
    """
    Publishers for the topics of a bag (and ``/clock``); :meth:`send` publishes one item.

    Parameters
    ----------
    topics : sequence of PlayTopic
        What to play, every type installed (:func:`installed`).
    clock : bool
        Create the ``/clock`` publisher.
    """

    def __init__(self, topics: Sequence[PlayTopic], clock: bool):
        super().__init__('vibtx_play')
        self.pubs = {t.topic: self.create_publisher(message_class(t.msgtype), t.topic,
                                                    qos_profile(t.qos)) for t in topics}
        self.reliable = [t.topic for t in topics if t.qos['reliability'] == 'reliable']
        self.clock_pub = self.create_publisher(Clock, '/clock', CLOCK_QOS) if clock else None
        self._tick = Clock()

    def send(self, item: Due) -> None:
        """Publish a message's bytes on its topic, or a tick on ``/clock``."""
        if item.topic is None:
            self._tick.clock.sec, self._tick.clock.nanosec = divmod(item.bag_ns, 1_000_000_000)
            self.clock_pub.publish(self._tick)
        else:
            self.pubs[item.topic].publish(item.data)

    def wait_for_subscribers(self, timeout_s: float) -> float:
        """
        Wait until every topic has a matched subscriber, at most ``timeout_s``.

        Returns
        -------
        float
            The time waited, s. When all matched, :data:`SETTLE_S` more: the count is the
            publishers' side of each match; a best-effort subscriber drops what arrives
            before its own side has matched.
        """
        start = time.monotonic()
        while time.monotonic() - start < timeout_s:
            if all(self.subscribers().values()):
                time.sleep(SETTLE_S)
                break
            time.sleep(0.02)
            interrupt.check()
        return time.monotonic() - start

    def subscribers(self) -> dict[str, int]:
        """Return the matched subscriptions per topic now."""
        return {topic: pub.get_subscription_count() for topic, pub in self.pubs.items()}

    def unacknowledged(self, timeout_s: float) -> list[str]:
        """Wait up to ``timeout_s`` for reliable subscribers; return the topics still waiting."""
        end = time.monotonic() + timeout_s
        left = []
        for topic in self.reliable:
            # in slices: a signal is acted on only when the C call returns
            while not self.pubs[topic].wait_for_all_acked(Duration(nanoseconds=100_000_000)):
                interrupt.check()
                if time.monotonic() > end:
                    left.append(topic)
                    break
        return left


def play(topics: Sequence[PlayTopic], playback: Playback, *, wait_s: float,
         timing: Timing, say) -> None:
    """
    Create the publishers, wait for subscribers, play the schedule, wait for acknowledgements.

    Parameters
    ----------
    topics : sequence of PlayTopic
        The topics to play, every type installed (:func:`installed`).
    playback : Playback
        The schedule of those topics (its ``clock`` decides ``/clock``).
    wait_s : float
        Longest wait for a subscriber on every topic before the first message, s.
    timing : Timing
        Filled in place with what was sent and when (also when interrupted).
    say : callable
        ``say(line)`` for progress and warnings.

    Raises
    ------
    KeyboardInterrupt
        SIGINT/SIGTERM (between two sends), after the publishers are destroyed.
    """
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)  # our handlers
    node = None
    try:
        node = BagPlayer(topics, playback.clock is not None)
        # from here a signal is only recorded and acted on between two sends, so a message
        # is sent and counted whole or not at all (interrupt.check in the loops)
        interrupt.set_raise(False)
        _play_on(node, playback, wait_s=wait_s, timing=timing, say=say)
    finally:
        interrupt.set_raise(False)  # a signal during start-up: none must cut the clean-up
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def _play_on(node: BagPlayer, playback: Playback, *, wait_s: float, timing: Timing,
             say) -> None:
    """Wait for subscribers, play the schedule, wait for the reliable ones to acknowledge."""
    waited = node.wait_for_subscribers(wait_s)
    say('subscribers: ' + ', '.join(f'{t} {n}' for t, n in node.subscribers().items())
        + f' (after {waited:.2f} s)')
    pace(playback, node.send, timing=timing)
    left = node.unacknowledged(ACK_WAIT_S)
    if left:
        say(f'warning: reliable subscribers of {", ".join(left)} had not acknowledged '
            f'every message {ACK_WAIT_S:g} s after the last')
