# SPDX-License-Identifier: Apache-2.0
"""
CDR messages <-> numbers: decode some fields of a type, encode from a template.

ROS-free: message layouts come from a :mod:`rosbags` typestore
(``get_typestore(Stores.ROS2_JAZZY)``, passed in), never from rclpy. Used by
bag reading and writing, the seat_predictor's raw-CDR path
(:mod:`vibtx_ros.nodes.cdr`), ``vibtx predict`` and the benchmark probe.

:class:`Decoder` decodes the header stamp and numeric fields of one type, header +
float64 types on the fast path (:mod:`vibtx_ros.bagio.fast_cdr`, the CDR layout and its
vectorised decode), any other through ``typestore.deserialize_cdr``; :class:`Template`
builds messages of a header + float64 type. The names of the modules it is built on are
importable from here too: the padded buffers (:mod:`~vibtx_ros.bagio.buffers`), the
stamps (:mod:`~vibtx_ros.bagio.stamps`) and a bag's stored definitions
(:func:`~vibtx_ros.bagio.msgdef.add_definition`).
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator, Mapping, Sequence

import numpy as np
from rosbags.interfaces import Nodetype

from vibtx_ros.bagio.buffers import PAD, gather, join, sliding
from vibtx_ros.bagio.fast_cdr import Run, decode_block, decode_run, float64_layout
from vibtx_ros.bagio.fields import field_defs, getter, resolve
from vibtx_ros.bagio.msgdef import add_definition
from vibtx_ros.bagio.stamps import ns_to_s, split_stamp, split_stamps
from vibtx_ros.errors import BagError

__all__ = ['PAD', 'Decoder', 'Run', 'Template', 'add_definition', 'decode_block',
           'decode_run', 'float64_layout', 'gather', 'join', 'ns_to_s', 'sliding', 'split_stamp',
           'split_stamps']
_STAMP = struct.Struct('<iI')
_U32 = struct.Struct('<I')
_F64 = struct.Struct('<d')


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
