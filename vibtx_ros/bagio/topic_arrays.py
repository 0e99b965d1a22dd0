# SPDX-License-Identifier: Apache-2.0
"""
One requested topic's messages decoded straight into its final arrays.

:class:`_Topic` holds one (requested topic, message type)'s header stamps, receive times
and values, sized from the messages ``metadata.yaml`` lists; a block of messages is split
by channel (:func:`_channel_groups`), a recorder's chunk comes as strided runs
(:meth:`_Topic.add_run`). Decoded with :class:`vibtx_ros.bagio.codec.Decoder`; the
result is a :class:`~vibtx_ros.bagio.series.StampedSeries`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from vibtx_ros.bagio.buffers import sliding
from vibtx_ros.bagio.codec import Decoder
from vibtx_ros.bagio.fast_cdr import Run
from vibtx_ros.bagio.series import StampedSeries
from vibtx_ros.bagio.stamps import ns_to_s

__all__: list[str] = []  # _Topic and _channel_groups are read_fields' (bagio.read)


class _Topic:
    """
    Decodes one (requested topic, message type)'s rows into its final arrays.

    The arrays are sized by ``expect`` (the messages ``metadata.yaml`` lists) and grow
    (doubling) past it; strided runs are decoded straight into them, other blocks copied in.
    """

    def __init__(self, key: str, topic: str, msgtype: str, fields: Sequence[str], typestore,
                 expect: int = 0):
        self.key, self.topic, self.msgtype = key, topic, msgtype
        self.decoder = Decoder(typestore, msgtype, fields)
        self.n = 0  # rows filled
        k = len(self.decoder.fields)
        self._stamps, self._recv, self._values = np.empty(0), np.empty(0), np.empty((0, k))
        self._grow(max(int(expect), 0))
        self.n_bad = 0
        self.frame_id: str | None = None

    def _grow(self, cap: int) -> None:
        n = self.n
        for name in ('_stamps', '_recv', '_values'):
            old = getattr(self, name)
            new = np.empty((cap,) + old.shape[1:])
            new[:n] = old[:n]
            setattr(self, name, new)

    def _room(self, n: int) -> int:
        """Make room for ``n`` more rows; return where they start."""
        if self.n + n > self._stamps.size:
            self._grow(max(self.n + n, 2 * self._stamps.size, 1024))
        return self.n

    def add_run(self, buf: np.ndarray, start: int, step: int, n: int, size: int) -> None:
        """Decode ``n`` Message records of ``size`` bytes every ``step`` from ``start``."""
        run = Run(start + 31, step, n, size - 31)  # the CDR bytes after the record's head
        logs = sliding(buf, '<u8')[start + 15:start + 15 + step * (n - 1) + 1:step]
        k0 = self._room(n)
        if not self.decoder.run(buf, run, self._stamps[k0:k0 + n], self._values[k0:k0 + n]):
            self.add(buf, run.start + step * np.arange(n, dtype=np.int64),
                     np.full(n, run.size, dtype=np.int64), logs.astype(np.int64))
            return
        ns_to_s(logs, self._recv[k0:k0 + n])
        self.n += n
        if self.frame_id is None:
            self.frame_id = self.decoder.frame_id(buf[run.start:run.start + run.size].tobytes())

    def add(self, buf: np.ndarray, starts: np.ndarray, lens: np.ndarray,
            times: np.ndarray) -> None:
        ok, stamps, values = self.decoder.block(buf, starts, lens)
        if self.frame_id is None and ok.any():
            i = int(np.flatnonzero(ok)[0])
            self.frame_id = self.decoder.frame_id(buf[starts[i]:starts[i] + lens[i]].tobytes())
        n_ok = int(np.count_nonzero(ok))
        self.n_bad += len(starts) - n_ok
        k0 = self._room(n_ok)
        self._stamps[k0:k0 + n_ok] = stamps
        self._values[k0:k0 + n_ok] = values
        ns_to_s(times if n_ok == len(starts) else times[ok], self._recv[k0:k0 + n_ok])
        self.n += n_ok

    def result(self) -> StampedSeries:
        n = self.n
        stamps, recv, values = self._stamps[:n], self._recv[:n], self._values[:n]
        if self._stamps.size > n + n // 8:  # grown past the need: not kept alive by views
            stamps, recv, values = stamps.copy(), recv.copy(), values.copy()
        if recv.size > 1 and bool((recv[1:] < recv[:-1]).any()):
            order = np.argsort(recv, kind='stable')  # split files or chunks out of time order
            stamps, recv, values = stamps[order], recv[order], values[order]
        return StampedSeries(self.topic, self.msgtype, self.decoder.fields, stamps, values,
                             recv, self.frame_id or '', self.n_bad, self.decoder.fast)


def _channel_groups(cids: np.ndarray) -> list[tuple[int, slice | np.ndarray]]:
    """
    Split a block's messages by channel: ``[(channel id, selection), ...]``.

    A block whose channels follow one another in a fixed cycle (a recorder's chunks of
    topics at one rate, or a block of one channel) is split into strided slices (views,
    checked with one comparison of the block against itself shifted by the cycle);
    any other into index arrays, one per channel. Either way in file order.
    """
    if not cids.size:
        return []
    head = cids[:64].tolist()
    cycle = head.index(head[0], 1) if head[0] in head[1:] else len(head)
    if (len(set(head[:cycle])) == cycle and cycle < 64
            and (cids.size <= cycle or bool((cids[cycle:] == cids[:-cycle]).all()))):
        return [(head[k], slice(k, None, cycle)) for k in range(min(cycle, cids.size))]
    return [(cid, np.flatnonzero(cids == cid))
            for cid in np.flatnonzero(np.bincount(cids)).tolist()]
