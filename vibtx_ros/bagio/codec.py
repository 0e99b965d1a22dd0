# SPDX-License-Identifier: Apache-2.0
r"""
CDR messages <-> numbers: layout, scalar and vectorised decode, template encode.

ROS-free: message layouts come from a :mod:`rosbags` typestore
(``get_typestore(Stores.ROS2_JAZZY)``, passed in), never from rclpy. Used by
bag reading and writing, the seat_predictor's raw-CDR path
(:mod:`vibtx_ros.nodes.cdr`), ``vibtx predict`` and the benchmark probe.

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
:class:`Decoder` checks its offsets against the deserializer on the first
message it decodes.

Stamps are float64 seconds ``sec + nanosec * 1e-9``; seconds are split back
into ``(sec, nanosec)`` by :func:`split_stamps` (nearest nanosecond of the
exact float value).
"""

from __future__ import annotations

import functools
import math
import struct
from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import NamedTuple

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.typesys import get_types_from_idl

from vibtx_ros.bagio.fields import field_defs, getter, resolve
from vibtx_ros.bagio.msgdef import get_types_from_msg
from vibtx_ros.errors import BagError

__all__ = ['PAD', 'Decoder', 'Run', 'Template', 'add_definition', 'decode_block',
           'decode_run', 'float64_layout', 'gather', 'join', 'ns_to_s', 'sliding', 'split_stamp',
           'split_stamps']

HEADER_TYPE = 'std_msgs/msg/Header'
PAD = 32  # zero bytes a decode buffer needs after its last message
_STAMP = struct.Struct('<iI')
_U32 = struct.Struct('<I')
_F64 = struct.Struct('<d')


# --------------------------------------------------------------------------- layout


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


# --------------------------------------------------------------------------- stamps


def ns_to_s(ns, out: np.ndarray | None = None) -> np.ndarray:
    """
    Nanoseconds to seconds as ``sec + nanosec * 1e-9``, the formula of the header stamps.

    ``out``, a float64 array of ``ns``'s shape, receives the seconds (a reader's final
    array: no temporary of the result).
    """
    ns = np.asarray(ns, dtype=np.int64)
    sec = ns // 1_000_000_000  # floor, as divmod; a division by a constant is 2x cheaper
    if not ns.ndim:
        return sec.astype(np.float64) + (ns - sec * 1_000_000_000).astype(np.float64) * 1e-9
    nsec = np.multiply(sec, 1_000_000_000)
    np.subtract(ns, nsec, out=nsec)  # exact: in [0, 1e9) (int64 wraps, the result fits)
    if out is None:
        out = sec.astype(np.float64)  # in place from here: the same operations, fewer arrays
    else:
        out[...] = sec
    frac = nsec.astype(np.float64)
    frac *= 1e-9
    out += frac
    return out


def split_stamp(t: float) -> tuple[int, int]:
    """
    Split one time in seconds into ``(sec, nanosec)``, exactly as :func:`split_stamps`.

    Parameters
    ----------
    t : float
        Time, s (finite).

    Returns
    -------
    tuple of int
        ``sec`` and ``nanosec`` in ``[0, 1e9)``.
    """
    sec = math.floor(t)
    nsec = round((t - sec) * 1e9)  # round half to even, as numpy's rint
    if nsec >= 1_000_000_000:
        return sec + 1, 0
    return sec, nsec


def split_stamps(stamps, what: str = 'stamps') -> tuple[np.ndarray, np.ndarray]:
    """
    Split times in seconds into ``(sec, nanosec)`` header stamps.

    Parameters
    ----------
    stamps : array_like
        Times, s; finite and in ``[0, 2**31)``.
    what : str
        Named in the error message.

    Returns
    -------
    sec, nanosec : numpy.ndarray
        int64 arrays; ``nanosec`` in ``[0, 1e9)``, the nearest nanosecond of
        the exact float value (``sec + nanosec * 1e-9`` gives the value back
        to within its float64 spacing).

    Raises
    ------
    BagError
        Non-finite or out-of-range times.
    """
    t = np.asarray(stamps, dtype=np.float64)
    if not np.all(np.isfinite(t)):
        raise BagError(f'{what}: header stamps must be finite')
    sec = np.floor(t)
    nsec = np.rint((t - sec) * 1e9)  # t - floor(t) is exact
    carry = nsec >= 1e9
    sec, nsec = sec + carry, np.where(carry, 0.0, nsec)
    if sec.size and (sec.min() < 0 or sec.max() > 2**31 - 1):
        raise BagError(f'{what}: header stamps must lie in [0, 2**31) s')
    return sec.astype(np.int64), nsec.astype(np.int64)


# --------------------------------------------------------------------------- decoding


def gather(buf: np.ndarray, offsets: np.ndarray, width: int) -> np.ndarray:
    """Bytes ``buf[o:o + width]`` for each offset, as an ``(n, width)`` array."""
    return buf[offsets[:, None] + np.arange(width)]


def sliding(buf: np.ndarray, dtype) -> np.ndarray:
    """
    View ``buf`` as one ``dtype`` value starting at every byte (zero-copy, overlapping).

    Element ``i`` is the value in ``buf[i:i + itemsize]``, so ``sliding(buf, '<u8')[offsets]``
    reads one unaligned integer per offset (no ``(n, 8)`` byte gather), and a slice
    ``[a::step]`` is a strided view of the same field in records ``step`` bytes apart.

    Parameters
    ----------
    buf : numpy.ndarray
        Contiguous uint8 bytes.
    dtype : numpy.dtype or str
        The value type, with its byte order (``'<f8'``, ``'>u4'``).

    Returns
    -------
    numpy.ndarray
        ``(len(buf) - itemsize + 1,)`` read-only view.
    """
    if _VIEWS[0] is not buf:  # the views of the newest buffer are kept (chunks are decoded
        _VIEWS[:] = [buf, {}]  # a channel at a time: the same buffer several times)
    views = _VIEWS[1]
    view = views.get(dtype)
    if view is None:
        dt = np.dtype(dtype)
        base = buf if buf.flags.c_contiguous else np.ascontiguousarray(buf)
        view = views[dtype] = np.ndarray((max(base.size - dt.itemsize + 1, 0),), dtype=dt,
                                      buffer=base, offset=0, strides=(1,))
    return view


_VIEWS: list = [None, {}]  # sliding(): the newest buffer and its views by dtype


def decode_block(buf: np.ndarray, starts: np.ndarray, lens: np.ndarray, cols: np.ndarray,
                 n_doubles: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Decode header stamps and float64 columns of header + float64 messages in one buffer.

    Parameters
    ----------
    buf : numpy.ndarray
        uint8 bytes holding message ``i`` at ``buf[starts[i]:starts[i] + lens[i]]``,
        with at least :data:`PAD` bytes after the last message.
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
        uint8 bytes, :data:`PAD` bytes after the last message.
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


def join(raws: Sequence[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Concatenate messages into one padded buffer; return ``(buf, starts, lens)``."""
    lens = np.fromiter(map(len, raws), dtype=np.int64, count=len(raws))
    starts = np.zeros(len(raws), dtype=np.int64)
    np.cumsum(lens[:-1], out=starts[1:])
    buf = np.frombuffer(b''.join([*raws, bytes(PAD)]), dtype=np.uint8)
    return buf, starts, lens


class Decoder:
    """
    Decode some numeric fields and the header stamp of one message type.

    Parameters
    ----------
    typestore : rosbags.typesys.store.Typestore
        Where the type is defined.
    msgtype : str
        Message type.
    fields : sequence of str
        Field paths (numeric scalars), the columns decoded.

    Raises
    ------
    BagError
        A field the type does not have or that is not a numeric scalar.

    Notes
    -----
    :attr:`fast` says whether the CDR-offset path is used (header + float64
    types, every field a float64 leaf). It is checked once against
    ``deserialize_cdr`` on the first valid message and dropped if they differ.
    """

    def __init__(self, typestore, msgtype: str, fields: Sequence[str]):
        self.typestore, self.msgtype, self.fields = typestore, msgtype, tuple(fields)
        for name in self.fields:
            resolve(typestore, msgtype, name)
        layout = float64_layout(typestore, msgtype)
        self.fast = layout is not None and all(f in layout for f in self.fields)
        self.cols = np.array([layout[f] for f in self.fields] if self.fast else [],
                             dtype=np.int64)
        self.n_doubles = len(layout) if self.fast else 0
        self.has_header = any(n == 'header' for n, _ in field_defs(typestore, msgtype))
        self._getters = [getter(f) for f in self.fields]
        self._checked = False

    def block(self, buf: np.ndarray, starts: np.ndarray, lens: np.ndarray):
        """
        Decode the messages that lie in one buffer.

        Parameters
        ----------
        buf, starts, lens
            As for :func:`decode_block`.

        Returns
        -------
        ok, stamps, values
            As :func:`decode_block` (NaN stamps for types without a header).
        """
        if self.fast:
            ok, stamps, values = decode_block(buf, starts, lens, self.cols, self.n_doubles)
            if not self._checked and ok.any():
                self._checked = True
                i = int(np.flatnonzero(ok)[0])
                raw = buf[starts[i]:starts[i] + lens[i]].tobytes()
                ref_ok, ref_stamps, ref_values = self._slow([raw])
                if not (ref_ok[0] and np.array_equal(ref_stamps, stamps[:1])
                        and np.array_equal(ref_values, values[:1], equal_nan=True)):
                    self.fast = False
            if self.fast:
                return ok, stamps, values
        return self._slow([buf[a:a + max(n, 0)].tobytes()
                           for a, n in zip(starts.tolist(), lens.tolist(), strict=True)])

    def run(self, buf: np.ndarray, run: Run, stamps: np.ndarray, values: np.ndarray) -> bool:
        """
        Decode a :class:`Run` into ``stamps`` and ``values`` (:func:`decode_run`).

        Returns
        -------
        bool
            False when the fast path does not apply or the run is not of one valid
            layout: then :meth:`block` decodes the messages.
        """
        if not (self.fast and decode_run(buf, run, self.cols, self.n_doubles, stamps, values)):
            return False
        if not self._checked:
            self._checked = True
            ref_ok, ref_stamps, ref_values = self._slow([buf[run.start:run.start
                                                             + run.size].tobytes()])
            if not (ref_ok[0] and np.array_equal(ref_stamps, stamps[:1])
                    and np.array_equal(ref_values, values[:1], equal_nan=True)):
                self.fast = False
        return self.fast

    def many(self, raws: Sequence[bytes]):
        """Decode a list of raw messages; return ``(ok, stamps, values)`` as :meth:`block`."""
        return self.block(*join(raws))

    def one(self, raw: bytes) -> tuple[float, list[float]]:
        """
        Decode one message.

        Parameters
        ----------
        raw : bytes
            CDR bytes.

        Returns
        -------
        stamp : float
            ``sec + nanosec * 1e-9``, s (NaN without a header).
        values : list of float
            The fields.

        Raises
        ------
        BagError
            Bytes that are not a valid message of the type.
        """
        if self.fast and len(raw) >= 16 and raw[1] == 1 and raw[0] == 0:
            (L,) = _U32.unpack_from(raw, 12)
            base = 4 + ((12 + L + 7) & ~7)
            end = base + 8 * self.n_doubles
            if L >= 1 and 16 + L <= len(raw) and raw[15 + L] == 0 and end <= len(raw) <= end + 3:
                sec, nsec = _STAMP.unpack_from(raw, 4)
                unpack = _F64.unpack_from
                return sec + nsec * 1e-9, [unpack(raw, base + 8 * k)[0] for k in self.cols]
        ok, stamps, values = self._slow([raw])
        if not ok[0]:
            raise BagError(f'{self.msgtype}: a message of {len(raw)} bytes does not '
                           'deserialize')
        return float(stamps[0]), values[0].tolist()

    def frame_id(self, raw: bytes) -> str:
        """Return ``header.frame_id`` of one message (``''`` if none or undecodable)."""
        try:
            return str(self.typestore.deserialize_cdr(raw, self.msgtype).header.frame_id)
        except Exception:  # noqa: BLE001 - no header, or a bad message
            return ''

    def _slow(self, raws: Iterable[bytes]):
        raws = list(raws)
        ok = np.zeros(len(raws), dtype=bool)
        stamps, rows = [], []
        for i, raw in enumerate(raws):
            try:
                msg = self.typestore.deserialize_cdr(raw, self.msgtype)
                row = [float(get(msg)) for get in self._getters]
                if self.has_header:
                    st = msg.header.stamp
                    stamp = st.sec + st.nanosec * 1e-9
                else:
                    stamp = np.nan
            except Exception:  # noqa: BLE001 - any undecodable message counts as bad
                continue
            ok[i] = True
            stamps.append(stamp)
            rows.append(row)
        values = np.array(rows, dtype=np.float64).reshape(len(rows), len(self.fields))
        return ok, np.array(stamps, dtype=np.float64), values


# --------------------------------------------------------------------------- encoding


class Template:
    """
    Messages of a header + float64 type built from one serialized default message.

    Parameters
    ----------
    typestore : rosbags.typesys.store.Typestore
        Where the type is defined.
    msgtype : str
        A ``std_msgs/msg/Header`` + float64 type (``sensor_msgs/msg/Imu``,
        ``geometry_msgs/msg/WrenchStamped``, ...).
    fields : sequence of str
        float64 fields given per message, in column order.
    frame_id : str
        ``header.frame_id`` of every message.

    Raises
    ------
    BagError
        Another kind of type, or a field that is not one of its float64 leaves.

    Notes
    -----
    Fields not given are zero, except a quaternion's ``w`` (1: the identity
    rotation) and, for a top-level ``<group>_covariance`` array whose group has
    no given field, element 0 = -1 ("no estimate", REP 145); the covariance of
    a group that is given is all zero ("unknown"). So a seat prediction
    (``linear_acceleration.z`` of an ``Imu``) says: no orientation, no angular
    velocity, an acceleration of unknown covariance. ``constants`` (field -> value) sets
    other float64 fields the same in every message (the prediction's covariance,
    :mod:`vibtx_ros.engine.rep145`).
    """

    def __init__(self, typestore, msgtype: str, fields: Sequence[str], frame_id: str = '',
                 constants: Mapping[str, float] | None = None):
        layout = float64_layout(typestore, msgtype)
        if layout is None:
            raise BagError(f'cannot write {msgtype!r}: only a std_msgs/msg/Header followed by '
                           f'float64 fields is supported (e.g. sensor_msgs/msg/Imu, '
                           f'geometry_msgs/msg/WrenchStamped)')
        for name in fields:
            if name not in layout:
                raise BagError(f'cannot write {msgtype!r}: no float64 field {name!r}; it has '
                               f'{list(layout)}')
        self.msgtype, self.fields, self.frame_id = msgtype, tuple(fields), frame_id
        given = {f.split('.')[0].split('[')[0] for f in fields}

        def build(typ: str, top: bool):
            args = {}
            for name, desc in field_defs(typestore, typ):
                if desc[0] == Nodetype.NAME:
                    args[name] = build(desc[1], False)
                elif desc[0] == Nodetype.ARRAY:
                    arr = np.zeros(desc[1][1])
                    if (top and name.endswith('_covariance')
                            and name.removesuffix('_covariance') not in given
                            and name not in given):
                        arr[0] = -1.0
                    args[name] = arr
                elif typ == 'geometry_msgs/msg/Quaternion' and name == 'w':
                    args[name] = 1.0
                elif typ == 'builtin_interfaces/msg/Time':
                    args[name] = 0
                elif desc[1][0] == 'string':
                    args[name] = frame_id
                else:
                    args[name] = 0.0
            return typestore.types[typ](**args)

        msg = build(msgtype, True)
        raw = bytearray(typestore.serialize_cdr(msg, msgtype, little_endian=True))
        base = 4 + ((12 + len(frame_id.encode()) + 1 + 7) & ~7)
        for name, value in (constants or {}).items():   # the same in every message
            if name not in layout or name in self.fields:
                raise BagError(f'cannot write {msgtype!r}: {name!r} is not a float64 field '
                               'left to a constant')
            _F64.pack_into(raw, base + 8 * layout[name], float(value))
        self.bytes = bytes(raw)
        self.offsets = [base + 8 * layout[f] for f in self.fields]
        self._decoder = Decoder(typestore, msgtype, self.fields)

    def rows(self, stamps, values) -> np.ndarray:
        """
        Serialize many messages at once.

        Parameters
        ----------
        stamps : array_like
            ``(n,)`` header stamps, s.
        values : array_like
            ``(n, len(fields))`` values.

        Returns
        -------
        numpy.ndarray
            ``(n, size)`` uint8, row ``i`` the CDR bytes of message ``i``
            (checked: the first and last decode to what was given).
        """
        sec, nsec = split_stamps(stamps, self.msgtype)
        values = np.asarray(values, dtype=np.float64).reshape(sec.size, len(self.fields))
        rows = np.empty((sec.size, len(self.bytes)), dtype=np.uint8)
        rows[:] = np.frombuffer(self.bytes, dtype=np.uint8)
        rows[:, 4:8] = sec.astype('<i4').view(np.uint8).reshape(-1, 4)
        rows[:, 8:12] = nsec.astype('<u4').view(np.uint8).reshape(-1, 4)
        for k, off in enumerate(self.offsets):
            rows[:, off:off + 8] = values[:, k].astype('<f8').view(np.uint8).reshape(-1, 8)
        for i in sorted({0, sec.size - 1} if sec.size else ()):
            st, got = self._decoder.one(rows[i].tobytes())
            if (not np.array_equal(got, values[i], equal_nan=True)
                    or st != sec[i] + nsec[i] * 1e-9):
                raise BagError(f'{self.msgtype}: internal error, message {i} does not '
                               'deserialize to the values written')
        return rows

    def messages(self, stamps: Iterable[float], values: Iterable) -> Iterator[bytes]:
        """
        Yield one serialized message per sample (the node's publishing path).

        Parameters
        ----------
        stamps : iterable of float
            Header stamps, s (split as :func:`split_stamps`).
        values : iterable
            Per message, a float (one field) or a sequence of ``len(fields)`` floats.

        Yields
        ------
        bytes
            The CDR bytes.
        """
        buf = bytearray(self.bytes)
        offs = self.offsets
        pack_stamp, pack_f64 = _STAMP.pack_into, _F64.pack_into
        for t, v in zip(stamps, values, strict=True):
            pack_stamp(buf, 4, *split_stamp(t))
            if len(offs) == 1 and not isinstance(v, Sequence | np.ndarray):
                pack_f64(buf, offs[0], v)
            else:
                for off, x in zip(offs, v, strict=True):
                    pack_f64(buf, off, x)
            yield bytes(buf)
