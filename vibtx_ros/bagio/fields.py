# SPDX-License-Identifier: Apache-2.0
"""
Field paths of ROS messages: ``'linear_acceleration.z'``, ``'orientation_covariance[0]'``.

A path names one numeric scalar of a message type, checked against the type's
definition in a :mod:`rosbags` typestore (``typestore.fielddefs``); a getter
reads it from a deserialized message. Topic names match with or without
their leading ``/`` (bags store absolute names).
"""

from __future__ import annotations

import re
from collections.abc import Callable

from rosbags.interfaces import Nodetype

from vibtx_ros.errors import BagError

__all__ = ['NUMERIC', 'field_defs', 'getter', 'other_form', 'parse', 'resolve', 'same_topic']

NUMERIC = frozenset({'bool', 'byte', 'char', 'int8', 'int16', 'int32', 'int64', 'uint8',
                     'uint16', 'uint32', 'uint64', 'float32', 'float64'})
_PART = re.compile(r'([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?')


def other_form(topic: str) -> str:
    """Return ``topic`` with its leading ``/`` removed, or added."""
    return topic[1:] if topic.startswith('/') else '/' + topic


def same_topic(a: str, b: str) -> bool:
    """Whether two topic names are equal up to the leading ``/``."""
    return a.lstrip('/') == b.lstrip('/')


def parse(name: str) -> list[tuple[str, int | None]]:
    """
    Split a field path into ``(member, index or None)`` parts.

    Parameters
    ----------
    name : str
        E.g. ``'wrench.force.z'`` or ``'position_covariance[4]'``.

    Returns
    -------
    list of tuple
        One ``(name, index)`` per dotted part.

    Raises
    ------
    BagError
        A part that is not an identifier with an optional ``[index]``.
    """
    parts = []
    for part in name.split('.'):
        m = _PART.fullmatch(part)
        if not m:
            raise BagError(f'field {name!r}: {part!r} is not a field name '
                           f'(expected e.g. "linear_acceleration.z" or "covariance[0]")')
        parts.append((m[1], None if m[2] is None else int(m[2])))
    return parts


def field_defs(typestore, msgtype: str) -> list[tuple[str, tuple]]:
    """
    Return the ``(name, descriptor)`` members of a message type.

    Raises
    ------
    BagError
        The type is not in the typestore.
    """
    try:
        return typestore.fielddefs[msgtype][1]
    except KeyError:
        raise BagError(f'message type {msgtype!r} is not in the typestore') from None


def resolve(typestore, msgtype: str, name: str) -> str:
    """
    Check that ``name`` is a numeric scalar of ``msgtype``; return its base type.

    Parameters
    ----------
    typestore : rosbags.typesys.store.Typestore
        Where the type is defined.
    msgtype : str
        Message type.
    name : str
        Field path.

    Returns
    -------
    str
        The ROS base type, e.g. ``'float64'``.

    Raises
    ------
    BagError
        Naming the type, the field and what the type has instead.
    """
    typ = msgtype
    desc = None
    for part, idx in parse(name):
        if desc is not None:
            if desc[0] != Nodetype.NAME:
                raise BagError(f'{msgtype}: field {name!r}: {part!r} follows a '
                               f'non-message field')
            typ = desc[1]
        fields = dict(field_defs(typestore, typ))
        if part not in fields:
            raise BagError(f'{msgtype} has no field {name!r} ({typ} has {list(fields)}); '
                           f'is the topic of the expected type?')
        desc = fields[part]
        if desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            sub, length = desc[1]
            if idx is None:
                raise BagError(f'{msgtype}: field {name!r} is an array; request one '
                               f'element, e.g. {part}[0]')
            if desc[0] == Nodetype.ARRAY and idx >= length:
                raise BagError(f'{msgtype}: field {name!r}: index {idx} out of range '
                               f'(length {length})')
            desc = sub
        elif idx is not None:
            raise BagError(f'{msgtype}: field {name!r}: {part!r} is not an array')
    if desc[0] != Nodetype.BASE or desc[1][0] not in NUMERIC:
        raise BagError(f'{msgtype}: field {name!r} is not a numeric scalar')
    return desc[1][0]


def getter(name: str) -> Callable[[object], object]:
    """
    Return ``get(msg)``, the value at the field path ``name`` of a message object.

    Parameters
    ----------
    name : str
        Field path.

    Returns
    -------
    callable
        Works on rosbags and rclpy message objects alike.
    """
    parts = parse(name)

    def get(msg):
        for attr, idx in parts:
            msg = getattr(msg, attr)
            if idx is not None:
                msg = msg[idx]
        return msg
    return get
