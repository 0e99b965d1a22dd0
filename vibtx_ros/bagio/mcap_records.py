# SPDX-License-Identifier: Apache-2.0
"""
MCAP records: their opcodes and layouts, the definitions parsed, the messages as batches.

An MCAP record is ``opcode (u8), length (u64), body`` (https://mcap.dev/spec). Schema and
Channel records are parsed into :class:`Schema` and :class:`Channel`; Message records stay
in one numpy buffer, a :class:`Batch` of them, whose heads (length, channel id, log time)
are read in one gather (:func:`_heads`) or come from strided runs; :class:`Message` is one
record as a Python object. The walk over a file is :class:`vibtx_ros.bagio.mcap.Walker`.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from typing import NamedTuple

import numpy as np

from vibtx_ros.bagio.buffers import sliding

__all__ = ['MAGIC', 'Batch', 'Channel', 'Message', 'Schema']

MAGIC = b'\x89MCAP0\r\n'
OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_METADATA, OP_DATA_END = 0x07, 0x0C, 0x0F
_U16, _U32, _U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')
_CHUNK_HEAD = struct.Struct('<QQQI')  # start, end, uncompressed size, uncompressed crc


class Schema(NamedTuple):
    """A Schema record: a message type's definition (``ros2msg`` or ``ros2idl`` text)."""

    id: int
    name: str
    encoding: str
    data: bytes


class Channel(NamedTuple):
    """A Channel record: a topic, its schema (0: none) and metadata (rosbag2: QoS)."""

    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


class Message(NamedTuple):
    """A Message record; times are int nanoseconds."""

    channel_id: int
    sequence: int
    log_time: int
    publish_time: int
    data: bytes


class Batch:
    """
    Message records that lie in one buffer, in file order.

    Parameters
    ----------
    buf : numpy.ndarray
        uint8 bytes with at least :data:`~vibtx_ros.bagio.codec.PAD` bytes after
        the last record.
    offsets : numpy.ndarray or None
        int64 start (opcode byte) of each Message record in ``buf``; None with ``runs``.
    heads : tuple of numpy.ndarray, optional
        Each record's payload length, channel id and log time (int64) when the caller
        has read them already (:func:`_heads`).
    runs : list of tuple, optional
        The records as strided runs, one or more per channel in file order:
        ``(channel id, offset of the first record, step, count, record length)``, the
        records of a run at ``offset + step * i`` (checked by
        :func:`~vibtx_ros.bagio.mcap_runs._periodic`). The per-message arrays are then
        built only when asked for.
    """

    def __init__(self, buf: np.ndarray, offsets: np.ndarray | None, heads=None,
                 runs: list | None = None):
        self.buf, self.runs = buf, runs
        self._offsets, self._heads, self._starts = offsets, heads, None

    def _arrays(self) -> tuple:
        if self._offsets is None:  # from the runs: every record's offset, in file order
            offs = np.concatenate([a + step * np.arange(n, dtype=np.int64)
                                   for _, a, step, n, _ in self.runs] or [np.zeros(0, int)])
            offs.sort()
            self._offsets = offs
        if self._heads is None:
            self._heads = _heads(self.buf, self._offsets)[1:]
        return self._heads

    @property
    def offsets(self) -> np.ndarray:
        """int64 start (opcode byte) of each Message record in :attr:`buf`."""
        self._arrays()
        return self._offsets

    @property
    def data_lens(self) -> np.ndarray:
        """Payload length of each message (int64)."""
        return self._arrays()[0]

    @property
    def channel_ids(self) -> np.ndarray:
        """Channel id of each message (int64)."""
        return self._arrays()[1]

    @property
    def log_times(self) -> np.ndarray:
        """Log time of each message, ns (int64)."""
        return self._arrays()[2]

    @property
    def data_starts(self) -> np.ndarray:
        """Start of each message's payload in :attr:`buf` (int64)."""
        if self._starts is None:
            self._starts = self.offsets + 31
        return self._starts

    starts, lens = data_starts, data_lens  # the names of storage.py's blocks

    def __len__(self) -> int:
        if self._offsets is None:
            return sum(run[3] for run in self.runs)
        return int(self._offsets.size)

    @property
    def sequences(self) -> np.ndarray:
        """Sequence number of each message (uint32 values, as int64)."""
        return sliding(self.buf, '<u4')[self.offsets + 11].astype(np.int64)

    @property
    def publish_times(self) -> np.ndarray:
        """Publish time of each message, ns."""
        return sliding(self.buf, '<u8')[self.offsets + 23].astype(np.int64)

    def data(self, i: int) -> bytes:
        """Return the payload of message ``i``."""
        a = int(self.data_starts[i])
        return self.buf[a:a + int(self.data_lens[i])].tobytes()

    def messages(self) -> Iterator[Message]:
        """Yield the records as :class:`Message` objects."""
        cols = (self.channel_ids.tolist(), self.sequences.tolist(), self.log_times.tolist(),
                self.publish_times.tolist())
        for i, (cid, seq, log, pub) in enumerate(zip(*cols, strict=True)):
            yield Message(cid, seq, log, pub, self.data(i))


_HEAD = np.dtype({'names': ['op', 'len', 'cid', 'log'], 'formats': ['u1', '<u8', '<u2', '<u8'],
                  'offsets': [0, 1, 9, 15], 'itemsize': 23})
"""A Message record's opcode, length, channel id and log time (sequence: bytes 11-14)."""
_HEAD_BYTES = np.dtype(('V', _HEAD.itemsize))


def _heads(buf: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, ...]:
    """
    Read the head of each Message record at ``offsets`` in one gather.

    Returns the opcodes and, as int64, the payload lengths (record length - 22: u16
    channel, u32 sequence, u64 log and publish times), channel ids and log times. One
    gather of the 23 head bytes as plain bytes (a memcpy each), then viewed as fields, is
    4x cheaper than a gather of the structured type or one per field (numpy copies those
    field by field, and unaligned integers one at a time).
    """
    head = sliding(buf, _HEAD_BYTES)[offsets].view(_HEAD)
    lens = np.subtract(head['len'], 22, dtype=np.int64, casting='unsafe')  # as astype, - 22
    return head['op'], lens, head['cid'].astype(np.int64), head['log'].astype(np.int64)


def _string(body: bytes, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(body, pos)
    if pos + 4 + n > len(body):
        raise ValueError('string runs past its record')
    return body[pos + 4:pos + 4 + n].decode(), pos + 4 + n


def _string_map(body: bytes, pos: int) -> tuple[dict[str, str], int]:
    (n,) = _U32.unpack_from(body, pos)
    end, pos, out = pos + 4 + n, pos + 4, {}
    while pos < end:
        key, pos = _string(body, pos)
        out[key], pos = _string(body, pos)
    return out, end


def _schema(body: bytes) -> Schema:
    (sid,) = _U16.unpack_from(body, 0)
    name, pos = _string(body, 2)
    encoding, pos = _string(body, pos)
    (n,) = _U32.unpack_from(body, pos)
    return Schema(sid, name, encoding, bytes(body[pos + 4:pos + 4 + n]))


def _channel(body: bytes) -> Channel:
    cid, sid = struct.unpack_from('<HH', body, 0)
    topic, pos = _string(body, 4)
    encoding, pos = _string(body, pos)
    metadata, _ = _string_map(body, pos)
    return Channel(cid, sid, topic, encoding, metadata)
