# SPDX-License-Identifier: Apache-2.0
r"""
The fast path: header + float64 CDR messages, their layout and vectorised decode.

Message types whose payload after a ``std_msgs/msg/Header`` is made only of
``float64`` values (``sensor_msgs/msg/Imu``, ``geometry_msgs/msg/WrenchStamped``,
``*Vector3Stamped``, ...) take a *fast path*: the fields are read straight out
of the CDR bytes. A CDR message is a 4-byte encapsulation header (byte 1: 1 =
little endian, 0 = big endian) followed by the data, aligned relative to the
end of that header:

.. code-block:: text

    data offset  0: int32  header.stamp.sec
                 4: uint32 header.stamp.nanosec
                 8: uint32 L   (frame_id length including its NUL)
                12: L bytes    frame_id
    base = (12 + L + 7) & ~7   first float64 (8-byte aligned)
    base + 8 k:  float64 k     k-th float64 leaf in declaration order

so each message's offsets follow from its own ``L``. Any other type or field
is decoded with ``typestore.deserialize_cdr``. Both paths give bit-identical
values; the fast path applies the same validity checks as rosbags'
deserializer (encapsulation, string length and terminator, message size), and
:class:`~vibtx_ros.bagio.codec.Decoder` checks its offsets against the
deserializer on the first message it decodes.

:func:`float64_layout` finds the float64 leaves of a type; :func:`decode_block` decodes
the messages that lie in one padded buffer (:mod:`vibtx_ros.bagio.buffers`),
:func:`decode_run` a :class:`Run` of messages at one stride straight into a reader's
arrays.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from rosbags.interfaces import Nodetype

from vibtx_ros.bagio.buffers import sliding
from vibtx_ros.bagio.fields import field_defs

__all__ = ['HEADER_TYPE', 'Run', 'decode_block', 'decode_run', 'float64_layout']

HEADER_TYPE = 'std_msgs/msg/Header'


def _float64_leaves(typestore, desc, prefix: str) -> list[str] | None:
    """Leaf names of a field made only of float64 values, else None."""
    kind = desc[0]
    if kind == Nodetype.BASE:
        return [prefix] if desc[1][0] == 'float64' else None
    if kind == Nodetype.ARRAY:
        sub, length = desc[1]
        out = []
        for k in range(length):
            leaves = _float64_leaves(typestore, sub, f'{prefix}[{k}]')
            if leaves is None:
                return None
            out += leaves
        return out
    if kind == Nodetype.NAME:
        out = []
        for name, sub in field_defs(typestore, desc[1]):
            leaves = _float64_leaves(typestore, sub, f'{prefix}.{name}' if prefix else name)
            if leaves is None:
                return None
            out += leaves
        return out
    return None  # sequences have a variable length


def float64_layout(typestore, msgtype: str) -> dict[str, int] | None:
    """
    Return the float64 layout of a header + float64 message type.

    Parameters
    ----------
    typestore : rosbags.typesys.store.Typestore
        Where the type is defined.
    msgtype : str
        Message type, e.g. ``'sensor_msgs/msg/Imu'``.

    Returns
    -------
    dict of str to int or None
        ``leaf field -> k``, the leaf's index among the float64 values that
        follow the header (byte offset ``base + 8 k``, see the module
        docstring); ``None`` if the type is not a standard header followed
        only by float64 values.
    """
    fields = field_defs(typestore, msgtype)
    if not fields or fields[0] != ('header', (Nodetype.NAME, HEADER_TYPE)):
        return None
    header = [(n, d[0], d[1]) for n, d in field_defs(typestore, HEADER_TYPE)]
    stamp = [(n, d[0], d[1][0]) for n, d in
             field_defs(typestore, 'builtin_interfaces/msg/Time')]
    if (header != [('stamp', Nodetype.NAME, 'builtin_interfaces/msg/Time'),
                   ('frame_id', Nodetype.BASE, ('string', 0))]
            or stamp != [('sec', Nodetype.BASE, 'int32'), ('nanosec', Nodetype.BASE, 'uint32')]):
        return None
    leaves: list[str] = []
    for name, desc in fields[1:]:
        sub = _float64_leaves(typestore, desc, name)
        if sub is None:
            return None
        leaves += sub
    return {leaf: k for k, leaf in enumerate(leaves)}


def decode_block(buf: np.ndarray, starts: np.ndarray, lens: np.ndarray, cols: np.ndarray,
                 n_doubles: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Decode header stamps and float64 columns of header + float64 messages in one buffer.

    Parameters
    ----------
    buf : numpy.ndarray
        uint8 bytes holding message ``i`` at ``buf[starts[i]:starts[i] + lens[i]]``,
        with at least :data:`~vibtx_ros.bagio.buffers.PAD` bytes after the last message.
    starts, lens : numpy.ndarray
        int64 start and length of each message's CDR bytes.
    cols : numpy.ndarray
        int64 float64-leaf index of each column (:func:`float64_layout`).
    n_doubles : int
        float64 leaves of the type.

    Returns
    -------
    ok : numpy.ndarray of bool
        ``(n,)`` the valid messages.
    stamps : numpy.ndarray
        Header stamps of the valid messages, s.
    values : numpy.ndarray
        ``(n_valid, len(cols))`` float64 values.
    """
    n = starts.size
    if n == 0:
        return np.zeros(0, dtype=bool), np.zeros(0), np.zeros((0, cols.size))
    uniform = _uniform(buf, starts, lens, cols, n_doubles)
    if uniform is not None:
        return uniform
    # Strided views when the messages lie at one stride (a channel's messages in a
    # recorder's chunk), else one fancy index per field; one byte order for the block
    # unless it mixes them (then both, chosen per message).
    s0 = int(starts[0])
    step = int(starts[1] - s0) if n > 1 else 1
    regular = step > 0 and (n == 1 or bool(np.all(np.diff(starts) == step)))

    def at(off, dtype):
        """Field of type ``dtype`` at byte ``starts + off`` of each message."""
        view = sliding(buf, dtype)
        if regular and isinstance(off, int):
            a = s0 + off
            return view[a:a + step * (n - 1) + 1:step]
        return view[starts + off]

    enc = at(1, 'u1')
    ok = (lens >= 16) & (at(0, 'u1') == 0) & (enc <= 1)
    n_le = int(np.count_nonzero(enc == 1))
    order = '<' if n_le == n else '>' if n_le == 0 else ''

    def num(off, kind):
        """Return a number in each message's own byte order."""
        if order:
            return at(off, order + kind)
        le = enc == 1
        return np.where(le, at(off, '<' + kind), at(off, '>' + kind))

    L = num(12, 'u4').astype(np.int64)
    str_end = 16 + L  # bytes from the message start, encapsulation included
    ok &= (L >= 1) & (str_end <= lens)
    one_l = bool(np.all(L == L[0])) and bool(ok.all())
    ok &= (at(int(str_end[0]) - 1, 'u1') if one_l
           else buf[np.where(ok, starts + str_end - 1, 0)]) == 0
    base = 4 + ((12 + L + 7) & ~7)
    end = base + 8 * n_doubles
    ok &= (end <= lens) & (lens <= end + 3)
    if one_l and bool(ok.all()):   # every message valid, one layout: views, no gathers
        b0 = int(base[0])
        sec, nsec = num(4, 'i4'), num(8, 'u4')
        values = np.empty((n, cols.size))
        for j, c in enumerate(cols.tolist()):
            values[:, j] = num(b0 + 8 * c, 'f8')
    else:
        s, base = starts[ok], base[ok]
        le = enc[ok] == 1
        views = {k: (sliding(buf, '<' + k), sliding(buf, '>' + k)) for k in ('i4', 'u4', 'f8')}

        def pick(offs, kind):
            lo, hi = views[kind]
            if order:
                return (lo if order == '<' else hi)[offs]
            return np.where(le, lo[offs], hi[offs])

        sec, nsec = pick(s + 4, 'i4'), pick(s + 8, 'u4')
        values = np.empty((s.size, cols.size))
        for j, c in enumerate(cols.tolist()):
            values[:, j] = pick(s + base + 8 * c, 'f8')
    stamps = sec.astype(np.float64) + nsec.astype(np.float64) * 1e-9
    return ok, stamps, values


class Run(NamedTuple):
    """Messages at one stride: message ``i`` is ``buf[start + step * i:...][:size]``."""

    start: int
    step: int
    n: int
    size: int


def decode_run(buf: np.ndarray, run: Run, cols: np.ndarray, n_doubles: int,
               stamps: np.ndarray, values: np.ndarray) -> bool:
    """
    Decode a :class:`Run` of header + float64 messages straight into a reader's arrays.

    Parameters
    ----------
    buf : numpy.ndarray
        uint8 bytes, :data:`~vibtx_ros.bagio.buffers.PAD` bytes after the last message.
    run : Run
        Where the messages lie.
    cols, n_doubles
        As for :func:`decode_block`.
    stamps, values : numpy.ndarray
        ``(run.n,)`` and ``(run.n, len(cols))`` float64 arrays (views into the
        reader's final arrays) that receive the header stamps and the columns.

    Returns
    -------
    bool
        Whether every message was valid and of the run's one layout (then written);
        otherwise nothing is promised of ``stamps`` and ``values`` and the caller decodes
        the messages with :func:`decode_block`.
    """
    return _uniform(buf, run, None, cols, n_doubles, (stamps, values)) is not None


def _uniform(buf: np.ndarray, starts, lens, cols: np.ndarray, n_doubles: int, out=None):
    """
    Decode messages of one layout at one stride with views only, or return None.

    The recorder's usual chunk: a channel's messages every ``step`` bytes, all of one
    length, with the same encapsulation, ``frame_id`` length and terminator. Then the
    checks of :func:`decode_block` on the first message hold for every one, and each
    column is a strided view; the header's four words are one strided copy of plain bytes
    (numpy copies those a word at a time, unaligned numbers one at a time), read through
    aligned views. ``starts`` may be a :class:`Run` (``lens`` then unused), and ``out``
    the ``(stamps, values)`` arrays to decode into (:func:`decode_run`).
    """
    if isinstance(starts, Run):
        s0, step, n, m = starts
        if n > 1 and step < m:
            return None
    else:
        n = starts.size
        s0, m = int(starts[0]), int(lens[0])
        step = int(starts[1] - s0) if n > 1 else m
        if step < m or (n > 1 and not (bool((starts[1:] - starts[:-1] == step).all())
                                       and bool((lens == m).all()))):
            return None
    if m < 16 or s0 + step * (n - 1) + m > buf.size:
        return None
    if buf[s0] != 0 or buf[s0 + 1] > 1:
        return None
    order = '<' if buf[s0 + 1] == 1 else '>'
    L = int.from_bytes(buf[s0 + 12:s0 + 16].tobytes(), 'little' if order == '<' else 'big')
    base = 4 + ((12 + L + 7) & ~7)
    end = base + 8 * n_doubles
    if not (L >= 1 and 16 + L <= m and end <= m <= end + 3):
        return None

    def col(off: int, dtype) -> np.ndarray:
        a = s0 + off
        return sliding(buf, dtype)[a:a + step * (n - 1) + 1:step]

    # the first 16 bytes of each message (encapsulation, sec, nanosec, frame_id length) in one
    # strided copy of plain bytes, then aligned views: one pass over the messages, not four
    head = np.ascontiguousarray(col(0, _V16)).view(order + 'u4').reshape(n, 4)
    if n > 1 and not (bool((head[:, 0] == head[0, 0]).all())
                      and bool((head[:, 3] == head[0, 3]).all())):
        return None  # encapsulation or frame_id length differs from the first message's
    if bool(buf[s0 + 15 + L:s0 + 15 + L + step * (n - 1) + 1:step].any()):
        return None  # a frame_id without its terminator

    stamps, values = out if out is not None else (np.empty(n), np.empty((n, cols.size)))
    for j, c in enumerate(cols.tolist()):
        dst = values[:, j]
        if dst.strides == (8,):  # a contiguous column: read straight into it
            dst[...] = col(base + 8 * c, order + 'f8')
        else:  # 8 plain bytes a value copied whole, then read (numpy's faster copies)
            dst[...] = np.ascontiguousarray(col(base + 8 * c, _V8)).view(order + 'f8')
    # sec + nanosec * 1e-9 as float64, summed in place (the same two roundings)
    np.multiply(head[:, 2], 1e-9, out=stamps, dtype=np.float64)
    np.add(stamps, head[:, 1].view(order + 'i4'), out=stamps, dtype=np.float64)
    return np.ones(n, dtype=bool), stamps, values


_V8, _V16 = np.dtype('V8'), np.dtype('V16')  # _uniform's copies (sliding() view keys)
