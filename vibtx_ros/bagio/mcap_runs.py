# SPDX-License-Identifier: Apache-2.0
"""
Where a decompressed MCAP chunk's Message records lie: strided runs, or its index checked.

A recorder's chunk repeats one cycle of channels: :func:`_periodic` reads it as strided
runs, one per channel, every record checked by two strided compares. Any other chunk's
message indexes give the records' offsets, which :func:`_indexed` checks against the
records themselves (they must tile the chunk). Either returns None for a chunk that needs
the record-by-record walk of :class:`vibtx_ros.bagio.mcap.Walker`.
"""

from __future__ import annotations

import numpy as np

from vibtx_ros.bagio.buffers import sliding
from vibtx_ros.bagio.mcap_records import _U16, _U64, OP_MESSAGE, _heads

__all__: list[str] = []  # _periodic and _indexed are the Walker's (bagio.mcap)


def _indexed(buf: np.ndarray, m: int, index: list) -> tuple | None:
    """
    Check a chunk's message indexes against its records; return the offsets and heads.

    The indexed Message records must tile the chunk from the first offset to its
    end (each record ends where the next begins), so no message is left out and
    none is invented; the bytes before the first one are walked record by record.
    Otherwise (no or partial indexes, definitions between messages) None. Returns the
    int64 offsets and the records' heads (payload lengths, channel ids, log times:
    :func:`_heads`), read from the records, not taken from the index, right after the
    chunk was decompressed (its bytes still in cache).
    """
    if any(o is None for o in index):
        return None
    # each channel's index is in file order: a stable sort merges those runs (timsort)
    offs = np.concatenate(index, dtype=np.int64, casting='unsafe')  # as astype: u8 -> i8
    offs.sort(kind='stable')
    if offs.size == 0 or offs[0] < 0 or offs[-1] + 9 > m:
        return None
    ops, lens, cids, logs = _heads(buf, offs)
    ends = offs + lens
    ends += 31
    if (bool((ops != OP_MESSAGE).any()) or ends[-1] != m
            or not bool((ends[:-1] == offs[1:]).all())):
        return None
    return offs, lens, cids, logs


def _periodic(buf: np.ndarray, a: int, m: int) -> list[list] | None:
    """
    Read a chunk whose records repeat one cycle of channels as strided runs, or return None.

    ``buf[a:a + m]`` holds the chunk's records. The first records, walked one by one up to
    the first channel that comes again, give the cycle: Message records of distinct
    channels, each with its own length (the recorder's chunk: topics at one rate, messages
    of fixed size), ``step`` bytes in all. The chunk must be whole cycles and a first part
    of one; then every record is checked by strided views against the first of its
    channel (opcode, length and channel id: the 8 bytes at its start and the 8 at byte 3,
    equal to the first record's), so the records tile the chunk exactly as the cycle says,
    as the record-by-record walk would find them. Returns one ``[channel id, offset of the
    first record in buf, step, count, record length]`` per channel of the cycle, in file
    order (:class:`Batch`'s ``runs``); None for any other chunk (definitions inside it,
    a channel more often than another, lengths that vary), which the message index path
    then reads.
    """
    mv = memoryview(buf)[a:a + m]
    cycle: list[tuple[int, int, int]] = []  # (offset, channel id, record length)
    seen: set[int] = set()
    q = 0
    while q < m and len(cycle) < 64:
        if q + 31 > m or mv[q] != OP_MESSAGE:
            return None
        n = 9 + _U64.unpack_from(mv, q + 1)[0]
        (cid,) = _U16.unpack_from(mv, q + 9)
        if cid in seen:
            break
        if n < 31 or q + n > m:
            return None
        seen.add(cid)
        cycle.append((q, cid, n))
        q += n
    else:
        if q != m:  # 64 channels without a repeat
            return None
    step = q
    full, rem = divmod(m, step)
    k = 0
    while k < len(cycle) and cycle[k][0] < rem:
        k += 1
    if (cycle[k][0] if k < len(cycle) else step) != rem:
        return None  # the last cycle ends inside a record
    v8 = sliding(buf, '<u8')
    runs = []
    for j, (off, cid, size) in enumerate(cycle):
        n = full + (j < k)
        first = a + off
        last = first + step * (n - 1) + 1
        if n > 1:
            for at in (first, first + 3):   # opcode, length, channel id of every record
                col = v8[at:at + last - first:step]
                if not bool((col == col[0]).all()):
                    return None
        runs.append([cid, first, step, n, size])
    return runs
