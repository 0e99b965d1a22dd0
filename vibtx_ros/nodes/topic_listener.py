# SPDX-License-Identifier: Apache-2.0
"""
The ROS side of ``vibtx echo``: subscribe to a topic with its discovered type and print it.

The type is the one publishers on the graph announce (waiting for one, at most
``wait_s``); the subscription matches every publisher: best effort unless they all
offer reliable, transient local when they all do (a latched summary is then received
by a late subscriber). Messages are printed as indented ``key: value`` text (numbers
as ``repr``, so they read back exactly), or only one dotted field
(:mod:`vibtx_ros.bagio.fields` paths: ``linear_acceleration.z``, ``status[0].values``).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from vibtx_ros import interrupt
from vibtx_ros.bagio.fields import getter
from vibtx_ros.errors import VibtxError
from vibtx_ros.nodes.rclpy_helpers import message_class

__all__ = ['echo', 'format_value', 'subscription_qos']


def format_value(value, indent: int = 0) -> str:
    """
    Write a message, a sequence or a value as indented text.

    Parameters
    ----------
    value : object
        An rclpy message, a list/array of values or messages, or a plain value.
    indent : int
        Current indentation, spaces.

    Returns
    -------
    str
        ``field: value`` lines for messages; ``- item`` lines for sequences of messages;
        ``[a, b]`` for sequences of numbers; ``repr`` for floats.
    """
    pad = ' ' * indent
    fields = getattr(value, 'get_fields_and_field_types', None)
    if fields is not None:
        lines = []
        for name in fields():
            v = getattr(value, name)
            if _is_compound(v):
                lines.append(f'{pad}{name}:\n{format_value(v, indent + 2)}')
            else:
                lines.append(f'{pad}{name}: {format_value(v)}')
        return '\n'.join(lines)
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        items = list(value.tolist() if hasattr(value, 'tolist') else value)
        if any(hasattr(i, 'get_fields_and_field_types') for i in items):
            return '\n'.join(f'{pad}-\n{format_value(i, indent + 2)}' for i in items)
        return '[' + ', '.join(format_value(i) for i in items) + ']'
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return repr(value) if value == '' or value.strip() != value else value
    if isinstance(value, bytes):
        return repr(value)
    return str(value)


def _is_compound(v) -> bool:
    if hasattr(v, 'get_fields_and_field_types'):
        return True
    if isinstance(v, (list, tuple)):
        return any(hasattr(i, 'get_fields_and_field_types') for i in v)
    return False


def subscription_qos(offered: list) -> QoSProfile:
    """
    Return a subscription profile that matches every offered publisher profile.

    Parameters
    ----------
    offered : list of rclpy.qos.QoSProfile
        The publishers' profiles (from the graph).

    Returns
    -------
    rclpy.qos.QoSProfile
        Reliable when every publisher is, else best effort; transient local when every
        publisher is, else volatile; keep last 100.
    """
    reliable = bool(offered) and all(q.reliability == ReliabilityPolicy.RELIABLE
                                     for q in offered)
    latched = bool(offered) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                    for q in offered)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=(ReliabilityPolicy.RELIABLE if reliable
                                   else ReliabilityPolicy.BEST_EFFORT),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                  else DurabilityPolicy.VOLATILE))


def echo(topic: str, *, count: int, field: str, wait_s: float,
         out: Callable[[str], None], say: Callable[[str], None]) -> int:
    """
    Print the messages of ``topic``; return how many were printed.

    Parameters
    ----------
    topic : str
        Topic name (relative names resolve in the root namespace).
    count : int
        Stop after this many messages; 0: until interrupted.
    field : str
        Print only this field path (``''``: the whole message).
    wait_s : float
        Longest wait for a publisher to appear, s.
    out, say : callable
        ``out(text)`` for each message, ``say(line)`` for progress.

    Raises
    ------
    VibtxError
        No publisher in ``wait_s``, a type that is not installed, or a field the type
        does not have.
    KeyboardInterrupt
        SIGINT/SIGTERM.
    """
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)  # our handlers
    node = None
    try:
        node = rclpy.create_node(f'vibtx_echo_{os.getpid()}')
        return _listen(node, node.resolve_topic_name(topic), count=count, field=field,
                       wait_s=wait_s, out=out, say=say)
    finally:
        interrupt.set_raise(False)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def _publishers(node, name: str, wait_s: float) -> list:
    """Return the publishers of ``name`` once there is one, waiting at most ``wait_s``."""
    end = time.monotonic() + wait_s
    infos = []
    while time.monotonic() < end:
        infos = node.get_publishers_info_by_topic(name)
        if infos:
            break
        time.sleep(0.05)
        interrupt.check()
    if not infos:
        raise VibtxError(f'no publisher on {name} within --wait-s={wait_s:g} s '
                         '(is the node running, on this ROS_DOMAIN_ID?)')
    return infos


def _message_type(name: str, infos: list) -> tuple[str, type]:
    """Return the one type the publishers announce, and its installed message class."""
    types = sorted({i.topic_type for i in infos})
    if len(types) > 1:
        raise VibtxError(f'{name} has publishers of several types: {", ".join(types)}')
    try:
        return types[0], message_class(types[0])
    except ValueError as exc:
        raise VibtxError(f'{name}: {exc}') from None


def _field_getter(msgtype: str, cls: type, field: str) -> Callable | None:
    """Return the getter of ``field`` (None: the whole message), checked on a default message."""
    if not field:
        return None
    get = getter(field)
    try:
        get(cls())
    except (AttributeError, IndexError, TypeError):
        if not field.endswith(']'):   # an index into an empty default sequence
            raise VibtxError(f'{msgtype} has no field {field!r}') from None
    return get


def _printer(get: Callable | None, field: str, out: Callable[[str], None]):
    """Return ``show(msg)``: print the message, or its field (``n/a (...)`` when absent)."""
    def show(msg) -> None:
        if get is None:
            out(format_value(msg) + '\n---')
            return
        try:
            out(format_value(get(msg)))
        except (AttributeError, IndexError, TypeError) as exc:
            out(f'n/a ({field}: {exc})')
    return show


def _listen(node, name: str, *, count: int, field: str, wait_s: float,
            out: Callable[[str], None], say: Callable[[str], None]) -> int:
    """Find the topic's type, subscribe, print ``count`` messages; return how many."""
    infos = _publishers(node, name, wait_s)
    msgtype, cls = _message_type(name, infos)
    show = _printer(_field_getter(msgtype, cls, field), field, out)
    qos = subscription_qos([i.qos_profile for i in infos])
    say(f'{name} [{msgtype}] from {len(infos)} publisher(s), '
        f'{qos.reliability.name.lower()} {qos.durability.name.lower()}')
    printed = [0]

    def callback(msg):
        if count and printed[0] >= count:
            return
        show(msg)
        printed[0] += 1
    node.create_subscription(cls, name, callback, qos)
    interrupt.set_raise(False)
    while not count or printed[0] < count:
        rclpy.spin_once(node, timeout_sec=0.1)
        interrupt.check()
    return printed[0]
