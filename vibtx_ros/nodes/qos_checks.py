# SPDX-License-Identifier: Apache-2.0
"""
QoS compatibility of the nodes' endpoints: why two profiles cannot match, and who.

Used by the nodes' diagnostics (an input that hears nothing says which publisher offers
what) and their ``incompatible_qos`` event callbacks.
"""

from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

__all__ = ['endpoint_problems', 'incompatible', 'other_publishers', 'qos_events']


def _policy(value) -> str:
    return getattr(value, 'name', str(value))


def incompatible(ours, theirs, *, we_publish: bool) -> str:
    """
    Say why two QoS profiles cannot match (``''`` when they can).

    Parameters
    ----------
    ours, theirs : rclpy.qos.QoSProfile
        Our endpoint's profile and the other endpoint's (from the graph).
    we_publish : bool
        Whether we are the writer (then ``theirs`` is a reader's request).

    Returns
    -------
    str
        ``'offers BEST_EFFORT; we request RELIABLE'`` style words, or ``''``.
    """
    writer, reader = (ours, theirs) if we_publish else (theirs, ours)
    why = []
    if (reader.reliability == ReliabilityPolicy.RELIABLE
            and writer.reliability == ReliabilityPolicy.BEST_EFFORT):
        why.append('reliability: the publisher offers BEST_EFFORT, the subscription '
                   'requests RELIABLE')
    if (reader.durability == DurabilityPolicy.TRANSIENT_LOCAL
            and writer.durability == DurabilityPolicy.VOLATILE):
        why.append('durability: the publisher offers VOLATILE, the subscription requests '
                   'TRANSIENT_LOCAL')
    return '; '.join(why)


def _who(info) -> str:
    ns = info.node_namespace.rstrip('/')
    return f'{ns}/{info.node_name}' if info.node_name else '(unnamed node)'


def endpoint_problems(node: Node, topic: str, ours, *, we_publish: bool) -> list[str]:
    """
    Name every endpoint on ``topic`` whose QoS cannot match ours, with why.

    Parameters
    ----------
    node : rclpy.node.Node
        The node (its graph).
    topic : str
        Resolved topic name.
    ours : rclpy.qos.QoSProfile
        Our endpoint's profile.
    we_publish : bool
        Whether our endpoint is a publisher (we then look at the subscriptions).

    Returns
    -------
    list of str
        ``"publisher /driver offers BEST_EFFORT ..."`` phrases.
    """
    infos = (node.get_subscriptions_info_by_topic(topic) if we_publish
             else node.get_publishers_info_by_topic(topic))
    me = node.get_fully_qualified_name()
    out = []
    for info in infos:
        if _who(info) == me:
            continue
        why = incompatible(ours, info.qos_profile, we_publish=we_publish)
        if why:
            kind = 'subscription' if we_publish else 'publisher'
            out.append(f'{kind} {_who(info)} on {topic}: {why}')
    return out


def other_publishers(node: Node, topic: str) -> list[str]:
    """Names of the other nodes publishing on ``topic`` (resolved), sorted."""
    me = node.get_fully_qualified_name()
    return sorted({_who(i) for i in node.get_publishers_info_by_topic(topic)} - {me})


def qos_events(node: Node, what: str, *, publisher: bool):
    """
    Event callbacks that log an incompatible QoS offered/requested, with its policy.

    Parameters
    ----------
    node : rclpy.node.Node
        The node (its logger); ``node.qos_incompatible`` (a dict, created here) counts
        the events per ``what``.
    what : str
        The endpoint (``'input front_wheel on /front_wheel/accel'``).
    publisher : bool
        Build publisher (True) or subscription event callbacks.

    Returns
    -------
    rclpy.event_handler.PublisherEventCallbacks or SubscriptionEventCallbacks
        Pass as ``event_callbacks=``.
    """
    counts = node.__dict__.setdefault('qos_incompatible', {})

    def callback(event):
        counts[what] = int(event.total_count)
        kind = _policy(event.last_policy_kind).lower()
        kind = kind.removeprefix('rmw_qos_policy_').removesuffix('_qos_policy')
        side = 'a subscription requests' if publisher else 'a publisher offers'
        node.get_logger().warning(
            f'{what}: {side} an incompatible QoS ({kind}); they cannot connect '
            f'({event.total_count} so far): see /diagnostics')
    if publisher:
        return PublisherEventCallbacks(incompatible_qos=callback)
    return SubscriptionEventCallbacks(incompatible_qos=callback)
