# SPDX-License-Identifier: Apache-2.0
"""
The one MCAP record walker: every Message record of an MCAP file, in file order.

An MCAP file (https://mcap.dev/spec) is a magic, then records ``opcode (u8),
length (u64), body``: Header, then Schema, Channel and Message records, either
at the top level or inside Chunk records (compressed with ``''``, ``'lz4'`` or
``'zstd'``; the uncompressed bytes are again records), interleaved with
MessageIndex, Attachment, Metadata and other records; DataEnd closes the data
section; the summary section (repeated Schema/Channel records, Statistics,
indexes, SummaryOffsets) and the Footer follow, then the magic again. Every
record is skipped by its length, so unknown opcodes and bytes a record holds
beyond the fields it defines (padding, later spec versions) are harmless.

:class:`Walker` yields :class:`Schema` and :class:`Channel` records and the
messages as :class:`Batch` es (one per chunk, or per run of top-level
messages): the records stay in one numpy buffer, so a decoder can read their
fields without a Python object per message (:mod:`vibtx_ros.bagio.read`).
:func:`iter_messages` gives the same messages one :class:`Message` each. The walk is
built on :mod:`~vibtx_ros.bagio.mcap_records` (the records' layouts, :class:`Batch`),
:mod:`~vibtx_ros.bagio.mcap_chunks` (decompression, CRC) and
:mod:`~vibtx_ros.bagio.mcap_runs` (where a chunk's messages lie); their public names are
importable from here too.

A file that breaks (truncated, a corrupt chunk) is read as far as it goes:
the walker stops at the break or skips the bad chunk, and says so in
:attr:`Walker.error` / :attr:`Walker.skipped`; :attr:`Walker.complete` is true
only when the data section ended (DataEnd or Footer) with nothing skipped.
Reading uses plain file reads, not mmap: a mapped file's touched pages would
count as the process's memory.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from vibtx_ros.bagio.buffers import PAD, join
from vibtx_ros.bagio.mcap_chunks import DECOMPRESSORS, _padded, _Zstd, chunk_crc32
from vibtx_ros.bagio.mcap_records import (_CHUNK_HEAD, _U32, _U64, MAGIC, OP_CHANNEL, OP_CHUNK,
                                          OP_DATA_END, OP_FOOTER, OP_MESSAGE,
                                          OP_MESSAGE_INDEX, OP_METADATA, OP_SCHEMA, Batch,
                                          Channel, Message, Schema, _channel, _schema,
                                          _string, _string_map)
from vibtx_ros.bagio.mcap_runs import _indexed, _periodic

__all__ = ['MAGIC', 'Batch', 'Channel', 'Message', 'Schema', 'Walker', 'chunk_crc32',
           'iter_messages']

BATCH = 16384  # top-level message records gathered into one Batch
GROUP_BYTES = 1 << 23  # whole indexed chunks decompressed into one buffer, one Batch (8 MiB)


class Walker:
    """
    Walk one MCAP file's records in file order.

    Parameters
    ----------
    path : str or pathlib.Path
        The MCAP file.
    verify_crc : bool
        Check each chunk's CRC-32 of its uncompressed records (a chunk that fails is
        skipped and named in :attr:`skipped`). On by default: a bag copied from a
        tractor's SD card or downloaded may hold a flipped bit that nothing else sees
        (uncompressed chunks have no other check; zstd and lz4 frames as rosbag2 writes
        them carry no checksum), and a flipped float is a silently wrong value. It costs
        about a third of the zstd decompression with ISA-L's CRC (:func:`chunk_crc32`),
        as much without; ``False`` is for a bag the caller trusts, e.g. one this machine
        just recorded to its own disk. The record structure (lengths, the records tiling
        the chunk, each message's CDR layout) is checked either way.

    Notes
    -----
    Iterate once; the items are :class:`Schema`, :class:`Channel` and
    :class:`Batch`. After the walk, :attr:`complete`, :attr:`error`,
    :attr:`skipped` and :attr:`metadata` (Metadata records by name) describe
    what was found.
    """

    def __init__(self, path: str | Path, *, verify_crc: bool = True):
        self.path = Path(path)
        self.verify_crc = bool(verify_crc)
        self._crc32 = chunk_crc32() if self.verify_crc else zlib.crc32
        self._decompress = {**DECOMPRESSORS, 'zstd': _Zstd()}  # one context per walk
        self._ahead = 1 << 16  # bytes of MessageIndex records read at once after a chunk
        self._gbuf: np.ndarray | None = None  # the group of chunks being filled
        self._gfill = 0
        self._goffs: list[np.ndarray] = []
        self._gheads: list[tuple] = []  # per chunk: payload lengths, channel ids, log times
        self._gruns: list[list] = []  # the group's periodic chunks as runs (see Batch)
        self._glast: dict[int, list] = {}  # each channel's last run
        self.complete = False
        self.error = ''
        self.skipped: list[str] = []
        self.metadata: dict[str, dict[str, str]] = {}

    def __iter__(self) -> Iterator[Schema | Channel | Batch]:
        end = self.path.stat().st_size
        with self.path.open('rb') as fh:
            if fh.read(8) != MAGIC:
                self.error = ('not an MCAP file (bad magic)' if end >= 8 else
                              f'file of {end} bytes is shorter than the MCAP magic')
                return
            pos = 8
            pending: list[bytes] = []  # top-level message records
            while True:
                if pos + 9 > end:
                    self.error = (f'file ends at byte {end} without an MCAP footer'
                                  if pos == end else f'file ends inside a record at byte {pos}')
                    break
                head = fh.read(9)
                op = head[0]
                (size,) = _U64.unpack_from(head, 1)
                if op == OP_MESSAGE and pos + 9 + size <= end:
                    yield from self._flush_group()
                    pending.append(head + fh.read(size))
                    pos += 9 + size
                    if len(pending) >= BATCH:
                        yield from self._flush(pending)
                    continue
                yield from self._flush(pending)
                if op != OP_CHUNK:
                    yield from self._flush_group()
                if op in (OP_DATA_END, OP_FOOTER):
                    self.complete = not self.skipped
                    return
                if pos + 9 + size > end:
                    yield from self._flush_group()
                    if op == OP_CHUNK:  # what the cut chunk still holds
                        yield from self._chunk(fh.read(end - pos - 9), pos, partial=True)
                    self.error = f'file ends inside a record at byte {pos} of {end}'
                    break
                if op == OP_CHUNK:
                    body, at = fh.read(size), pos
                    index, pos = self._message_indexes(fh, pos + 9 + size, end)
                    if not (yield from self._grouped(body, at, index)):
                        yield from self._flush_group()
                        yield from self._chunk(body, at, partial=False, index=index)
                    continue
                if op in (OP_SCHEMA, OP_CHANNEL, OP_METADATA):
                    yield from self._definition(op, fh.read(size), pos)
                else:
                    fh.seek(size, 1)
                pos += 9 + size
            yield from self._flush_group()
            yield from self._flush(pending)

    def _message_indexes(self, fh, pos: int, end: int) -> tuple[list, int]:
        """
        Read the MessageIndex records that follow a chunk; return their offsets and pos.

        The records are read in one piece of the size the previous chunk's took (plus a
        margin; more is read when they run longer), not two reads per record, and the
        file is put back where they end.
        """
        offsets: list = []
        data = fh.read(min(self._ahead, end - pos))
        q, start = 0, pos
        while pos + 9 <= end:
            if q + 9 > len(data):
                data = data[q:] + fh.read(1 << 16)
                q = 0
            (size,) = _U64.unpack_from(data, q + 1)
            if data[q] != OP_MESSAGE_INDEX or pos + 9 + size > end:
                break
            if q + 9 + size > len(data):
                data = data[q:] + fh.read(q + 9 + size - len(data) + (1 << 16))
                q = 0
            body = q + 9
            q, pos = body + size, pos + 9 + size
            try:
                if size < 6:
                    raise ValueError('record shorter than its head')
                (n,) = _U32.unpack_from(data, body + 2)
                if 6 + n // 8 * 8 > size:
                    raise ValueError('entries run past the record')
                pairs = np.frombuffer(data, dtype='<u8', count=n // 8, offset=body + 6)
                offsets.append(pairs[1::2])  # (log_time, offset) pairs: the offsets
            except (struct.error, ValueError):
                offsets.append(None)  # unusable: walk the chunk instead
        if len(data) > q:
            fh.seek(q - len(data), 1)  # back to the record after the indexes
        self._ahead = pos - start + 4096
        return offsets, pos

    def _grouped(self, body: bytes, at: int, index: list):
        """
        Decompress a whole indexed chunk into the current group buffer (a generator).

        Consecutive chunks whose message indexes tile them (the recorder's chunks) are
        decoded as one :class:`Batch`: a channel's messages then lie at one stride
        across the chunks, and decoding costs a few numpy calls per group, not per
        chunk. A chunk whose records repeat one cycle of channels (:func:`_periodic`)
        adds strided runs (continued across chunks), no per-record arrays; any other
        indexed chunk its records' offsets and heads (:func:`_indexed`). Returns False,
        with nothing added, for a chunk that needs the careful walk of :meth:`_chunk` (no
        or bad index, definitions, a bad size, CRC or record), which then also says what
        is wrong.
        """
        if not index or any(o is None for o in index):
            return False
        try:
            _, _, usize, crc = _CHUNK_HEAD.unpack_from(body, 0)
            comp, pos = _string(body, 28)
            (rlen,) = _U64.unpack_from(body, pos)
        except (struct.error, ValueError, UnicodeDecodeError):
            return False
        payload = memoryview(body)[pos + 8:pos + 8 + rlen]
        if comp not in self._decompress or len(payload) < rlen:
            return False
        if self._gbuf is None or self._gfill + usize + PAD > self._gbuf.size:
            yield from self._flush_group()
            self._gbuf, self._gfill = np.empty(max(GROUP_BYTES, usize + PAD), np.uint8), 0
        a = self._gfill
        dst = self._gbuf[a:a + usize]
        try:
            if comp == 'zstd':
                if not self._decompress['zstd'].fill(payload, dst):
                    return False
            else:
                inner = self._decompress[comp](payload, usize, False)
                if len(inner) != usize:
                    return False
                dst[:] = np.frombuffer(inner, dtype=np.uint8)
        except Exception:  # noqa: BLE001 - lz4/zstd raise their own types: _chunk says it
            return False
        if crc and self.verify_crc and self._crc32(dst) != crc:
            return False
        runs = _periodic(self._gbuf, a, usize)
        if runs is not None:  # the recorder's chunk: no per-message offsets or heads
            self._add_runs(runs)
            self._gfill = a + usize
            return True
        checked = _indexed(self._gbuf[a:], usize, index)
        if checked is None or checked[0][0] != 0 or np.any(checked[1] < 0):
            return False
        self._goffs.append(checked[0] + a)
        self._gheads.append(checked[1:])
        self._gfill = a + usize
        return True

    def _add_runs(self, runs: list) -> None:
        """Add a chunk's runs to the group's, continuing a channel's run where it goes on."""
        for run in runs:
            cid, start, step, n, size = run
            last = self._glast.get(cid)
            if (last is not None and last[2] == step and last[4] == size
                    and last[1] + step * last[3] == start):
                last[3] += n
            else:
                self._glast[cid] = run
                self._gruns.append(run)

    def _flush_group(self) -> Iterator[Batch]:
        if not (self._goffs or self._gruns):
            return
        buf, fill = self._gbuf, self._gfill
        buf[fill:fill + PAD] = 0
        runs = [tuple(r) for r in self._gruns]
        if self._goffs and runs:  # periodic and other chunks in one group: offsets for all
            offsets = np.concatenate(self._goffs + [Batch(buf, None, (), runs).offsets])
            offsets.sort()
            batch = Batch(buf, offsets)
        elif runs:
            batch = Batch(buf, None, None, runs)
        else:
            batch = Batch(buf, np.concatenate(self._goffs),
                          tuple(np.concatenate(h) for h in zip(*self._gheads, strict=True)))
        self._gbuf, self._gfill, self._goffs, self._gheads = None, 0, [], []  # the Batch's now
        self._gruns, self._glast = [], {}
        yield batch

    def _flush(self, pending: list[bytes]) -> Iterator[Batch]:
        if not pending:
            return
        buf, offsets, _ = join(pending)
        pending.clear()
        batch = self._valid(Batch(buf, offsets), 'top-level message')
        if len(batch):
            yield batch

    def _valid(self, batch: Batch, where: str, size: int | None = None) -> Batch:
        bad = batch.data_lens < 0
        if size is not None:
            bad |= batch.data_starts + batch.data_lens > size
        if bad.any():
            self.skipped.append(f'{int(bad.sum())} {where} records shorter than a message '
                                'or past its end')
            batch = Batch(batch.buf, batch.offsets[~bad])
        return batch

    def _definition(self, op: int, body: bytes, at: int) -> Iterator[Schema | Channel]:
        try:
            if op == OP_SCHEMA:
                yield _schema(body)
            elif op == OP_CHANNEL:
                yield _channel(body)
            else:
                name, pos = _string(body, 0)
                self.metadata[name] = _string_map(body, pos)[0]
        except (struct.error, ValueError, UnicodeDecodeError) as exc:
            self.skipped.append(f'corrupt record (opcode {op:#04x}) at byte {at} ({exc})')

    def _chunk(self, body: bytes, at: int, *, partial: bool, index=()) -> Iterator:
        try:
            _, _, usize, crc = _CHUNK_HEAD.unpack_from(body, 0)
            comp, pos = _string(body, 28)
            (rlen,) = _U64.unpack_from(body, pos)
            payload = memoryview(body)[pos + 8:pos + 8 + rlen]
        except (struct.error, ValueError, UnicodeDecodeError) as exc:
            self.skipped.append(f'chunk at byte {at}: truncated header ({exc})')
            return
        decompress = self._decompress.get(comp)
        if decompress is None:
            self.skipped.append(f'chunk at byte {at}: unsupported compression {comp!r}')
            return
        partial = partial or len(payload) < rlen
        try:
            if comp == 'zstd' and not partial:  # straight into a padded buffer: no copy
                buf = self._decompress['zstd'].into(payload, usize)
            else:
                buf = _padded(decompress(payload, usize, partial))
        except Exception as exc:  # noqa: BLE001 - lz4/zstd raise their own types
            self.skipped.append(f'chunk at byte {at}: cannot decompress {comp} ({exc})')
            return
        m = buf.size - PAD  # the chunk's records are buf[:m]
        if not partial:
            if m != usize:
                self.skipped.append(f'chunk at byte {at}: {m} bytes, expected {usize}')
                return
            if crc and self.verify_crc and self._crc32(buf[:m]) != crc:
                self.skipped.append(f'chunk at byte {at}: CRC mismatch (corrupt)')
                return
        checked = _indexed(buf, m, index) if index else None
        if checked is None:
            yield from self._records(buf[:m].tobytes(), at, partial)
            return
        offs = checked[0]
        if offs[0]:  # definitions (or unindexed records) before the first indexed message
            yield from self._records(buf[:int(offs[0])].tobytes(), at, partial)
        batch = self._valid(Batch(buf, offs, checked[1:]), f'chunk {at}', m)
        if len(batch):
            yield batch

    def _records(self, inner: bytes, at: int, partial: bool) -> Iterator:
        """Walk a chunk's records one by one (no usable index, or the part before it)."""
        offs: list[int] = []
        add, unpack = offs.append, _U64.unpack_from
        q, m = 0, len(inner)
        message, schema, channel = OP_MESSAGE, OP_SCHEMA, OP_CHANNEL
        while q + 9 <= m:  # the one Python loop per message
            op = inner[q]
            n = 9 + unpack(inner, q + 1)[0]
            if op == message:
                add(q)
            elif op == schema or op == channel:
                if offs:  # keep file order: messages before a definition go first
                    yield from self._chunk_batch(inner, offs, at)
                    offs = []
                    add = offs.append
                yield from self._definition(op, inner[q + 9:q + n], at)
            q += n
        if q != m and not partial:
            self.skipped.append(f'chunk at byte {at}: records overrun its end')
        if offs:  # a message record cut by the end of the chunk is dropped here
            yield from self._chunk_batch(inner, offs, at)

    def _chunk_batch(self, inner: bytes, offs: list[int], at: int) -> Iterator[Batch]:
        buf = np.frombuffer(inner + bytes(PAD), dtype=np.uint8)
        batch = self._valid(Batch(buf, np.array(offs, dtype=np.int64)), f'chunk {at}',
                            len(inner))
        if len(batch):
            yield batch


def iter_messages(path: str | Path) -> Iterator[Message]:
    """
    Yield every Message record of an MCAP file, in file order.

    Parameters
    ----------
    path : str or pathlib.Path
        Any valid MCAP file: chunked or not, chunks uncompressed, lz4 or zstd,
        with or without indexes, summary, statistics or summary offsets.

    Yields
    ------
    Message
        ``channel_id``, ``sequence``, ``log_time``, ``publish_time`` (int, ns)
        and ``data`` (bytes).

    Notes
    -----
    A truncated or corrupt file yields the messages before the break (and
    those of the intact chunks after a corrupt one); use :class:`Walker` to
    learn whether the file was complete.
    """
    for item in Walker(path):
        if isinstance(item, Batch):
            yield from item.messages()
