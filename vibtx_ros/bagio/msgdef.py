# SPDX-License-Identifier: Apache-2.0
"""
``.msg`` definitions as a bag stores them, parsed quickly when they are plain.

rosbags parses a ``ros2msg`` definition (a message with its dependencies, concatenated
as rosbag2 and Foxglove store them) with a PEG parser: about 10 ms for
``sensor_msgs/msg/Imu``, the largest part of a short bag's read. Most stored definitions
use a small part of the grammar: fields ``type name`` or ``type[N] name`` / ``type[]
name``, comments, blank lines and the ``MSG:`` sections. :func:`get_types_from_msg` reads
those line by line with one regular expression and builds rosbags' own parse tree
(:mod:`rosbags.typesys.base`'s ``Message``, ``Field``, ``Type``), normalized by rosbags'
own functions, so the registered types are the same; any other line (constants, default
values, bounded strings or sequences, annotations, carriage returns) sends the whole
text to rosbags' parser, which also says what is wrong with a text that does not parse.
:func:`add_definition` registers a bag's stored definition (``ros2msg`` or ``ros2idl``)
into a typestore, each text parsed once per process.
"""

from __future__ import annotations

import functools
import re

from rosbags.typesys import get_types_from_idl
from rosbags.typesys import get_types_from_msg as rosbags_types_from_msg
from rosbags.typesys.base import (BASE_NAMES, BaseType, Cardinality, Field, Message,
                                  NamedType, Type, make_typesdict)
from rosbags.typesys.msg import MSGParser, normalize_msgtype, normalize_type_ref

__all__ = ['add_definition', 'get_types_from_msg', 'quick_types_from_msg']

_BASE = r'(?:bool|byte|char|float(?:32|64)|u?int(?:8|16|32|64)|string)\b'
_NAMED = (rf'(?:{MSGParser.PackageName}/)*'
          rf'(?:{MSGParser.MessageName}|time|duration)')
_FIELD = re.compile(rf'[ \t]*(?:(?P<base>{_BASE})|(?P<named>{_NAMED}))'
                    rf'(?:\[(?P<size>[+-]?[0-9]+)?(?P<array>\]))?'
                    rf'[ \t]+(?P<name>{MSGParser.FieldName})[ \t]*(?:#.*)?')
_BLANK = re.compile(r'[ \t]*(?:#.*)?')
_HEADER = re.compile(r'MSG: ([A-Za-z0-9/_]+)[ \t]*')
_ALIASES = {'time': 'builtin_interfaces/msg/Time',
            'duration': 'builtin_interfaces/msg/Duration',
            'Header': 'std_msgs/msg/Header'}


def quick_types_from_msg(text: str, name: str):
    """
    Parse a plain ``.msg`` definition as rosbags does; None when it is not plain.

    Parameters
    ----------
    text : str
        The definition (the message's own fields, then ``=== / MSG: type`` sections).
    name : str
        The message type.

    Returns
    -------
    dict or None
        rosbags' ``Typesdict`` (what ``rosbags.typesys.get_types_from_msg`` returns), or
        None for a text outside the plain subset.
    """
    if '\r' in text:
        return None
    lines = f'MSG: {name}\n{text}'.split('\n')
    msgs: list[tuple[str, list]] = []
    fields: list | None = None
    expect_header = True
    for line in lines:
        if expect_header:
            m = _HEADER.fullmatch(line)
            if m is None:
                return None
            fields = []
            msgs.append((m[1], fields))
            expect_header = False
            continue
        if line == MSGParser.Separator:
            expect_header = True
            continue
        m = _FIELD.fullmatch(line)
        if m is None:
            if _BLANK.fullmatch(line):
                continue
            return None  # constants, defaults, bounds, annotations: rosbags' parser
        if m['base'] is not None:
            typ = Type(BaseType(BASE_NAMES[m['base']]), Cardinality.SCALAR, 0, 0)
        else:
            typ = Type(NamedType(_ALIASES.get(m['named'], m['named'])), Cardinality.SCALAR,
                       0, 0)
        if m['array'] is not None:
            typ = (typ._replace(cardinality=Cardinality.SEQUENCE) if m['size'] is None
                   else typ._replace(cardinality=Cardinality.ARRAY, size=int(m['size'])))
        fields.append(Field(typ, m['name'], None))
    if expect_header or not msgs:
        return None  # a separator with no section after it
    out = []
    for header, flds in msgs:
        msgtype = normalize_msgtype(header)
        out.append(Message(msgtype, [], [f._replace(typ=normalize_type_ref(msgtype, f.typ))
                                         for f in flds]))
    return make_typesdict(out)


def get_types_from_msg(text: str, name: str):
    """
    Return the types a ``.msg`` definition defines, as ``rosbags.typesys.get_types_from_msg``.

    Parameters
    ----------
    text : str
        The definition.
    name : str
        The message type.

    Returns
    -------
    dict
        rosbags' ``Typesdict``.

    Raises
    ------
    rosbags.typesys.TypesysError
        The text does not parse (rosbags' message).
    """
    quick = quick_types_from_msg(text, name)
    return quick if quick is not None else rosbags_types_from_msg(text, name)


def add_definition(typestore, name: str, encoding: str, text: str) -> str:
    """
    Register a message definition stored in a bag (MCAP schema, rosbag2 table).

    Parameters
    ----------
    typestore : rosbags.typesys.store.Typestore
        Store to add the type (and the types it uses) to.
    name : str
        Message type, e.g. ``'sensor_msgs/msg/Imu'``.
    encoding : str
        ``'ros2msg'`` (``.msg`` text with its dependencies) or ``'ros2idl'``.
    text : str
        The definition; empty means none stored.

    Returns
    -------
    str
        ``''`` when registered (or nothing to register), else why the text could
        not be parsed (the caller's definition, if any, stays in force).

    Notes
    -----
    Each text is parsed once per process (the parse is rosbags' PEG parser, 5 ms a
    type): reading several bags of one recorder, or one bag again, registers the parsed
    types it already has.
    """
    if not text:
        return ''
    try:
        if encoding == 'ros2idl':
            sep = '=' * 80 + '\n'
            parts = [p.split('\n', 1)[1] for p in text.split(sep)[1:]] \
                if text.startswith(f'{sep}IDL: ') else [text]
            for part in parts:
                typestore.register(_idl_types(part))
        elif encoding in ('ros2msg', 'msg', ''):
            typestore.register(_msg_types(text, name))
        else:
            return f'schema encoding {encoding!r} is not ros2msg or ros2idl'
    except Exception as exc:  # noqa: BLE001 - the parser's errors are of many types
        return f'{type(exc).__name__}: {exc}'.splitlines()[0][:200]
    return ''


@functools.lru_cache(maxsize=256)
def _msg_types(text: str, name: str):
    """Parse a ``.msg`` definition once per process (bags of one recorder repeat theirs)."""
    return get_types_from_msg(text, name)


@functools.lru_cache(maxsize=256)
def _idl_types(text: str):
    """Parse an IDL definition once per process."""
    return get_types_from_idl(text)
