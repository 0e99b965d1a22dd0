# SPDX-License-Identifier: Apache-2.0
"""
What a bag holds, summarized: storage, compression, topics, types, counts, time span.

:func:`bag_summary` takes it from ``metadata.yaml`` when the bag has one, else counts the
messages in the storage (:class:`vibtx_ros.bagio.storage.Bag`); an MCAP file's chunk
compression comes from its summary section or its first chunk.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vibtx_ros.bagio import mcap
from vibtx_ros.bagio.metadata import topics_of
from vibtx_ros.bagio.stamps import ns_to_s
from vibtx_ros.bagio.storage import Bag, _BrokenError

__all__ = ['BagSummary', 'bag_summary']


@dataclass(frozen=True)
class BagSummary:
    """
    What a bag holds.

    Parameters
    ----------
    path : pathlib.Path
        The bag.
    storage : str
        ``'mcap'`` or ``'sqlite3'``.
    version : int or None
        rosbag2 metadata version (None without metadata.yaml).
    compression : str
        ``''`` or ``'<mode>:<format>'`` (e.g. ``'storage:zstd'`` for MCAP chunks).
    n_messages : int
        Messages in the bag.
    start : float
        First receive time, s.
    end : float
        Last receive time, s.
    topics : dict of str to tuple
        ``topic -> (msg_type, message count)``.
    custom : dict of str to str
        ``custom_data`` of ``metadata.yaml``.
    """

    path: Path
    storage: str
    version: int | None
    compression: str
    n_messages: int
    start: float
    end: float
    topics: dict[str, tuple[str, int]]
    custom: dict[str, str] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Time between the first and the last message, s."""
        return max(0.0, self.end - self.start) if self.n_messages else 0.0

    def format(self) -> str:
        """
        Render the summary as text, one topic a line.

        Returns
        -------
        str
            Human-readable summary.
        """
        lines = [f'bag:        {self.path}',
                 f'storage:    {self.storage} (rosbag2 v{self.version}) '
                 f'compression: {self.compression or "none"}',
                 f'messages:   {self.n_messages} over {self.duration:.3f} s']
        for topic, (typ, count) in sorted(self.topics.items()):
            rate = (count - 1) / self.duration if self.duration > 0 and count > 1 else 0.0
            lines.append(f'  {topic:<28} {typ:<36} {count:>8} msgs  {rate:8.2f} Hz')
        return '\n'.join(lines)


def _chunk_compression(file: Path) -> str:
    """Compression of the chunks of an MCAP file (``''`` if none or unchunked)."""
    from mcap.exceptions import McapError  # noqa: PLC0415 -- start-up: mcap
    from mcap.reader import make_reader  # noqa: PLC0415 -- start-up: mcap

    try:
        with file.open('rb') as fh:
            summary = make_reader(fh).get_summary()
    except (McapError, OSError, ValueError):
        summary = None
    if summary is not None:
        return next((c.compression for c in summary.chunk_indexes if c.compression), '')
    with file.open('rb') as fh:  # no summary: the first chunk's header says
        fh.seek(8)
        while len(head := fh.read(9)) == 9:
            size = int.from_bytes(head[1:], 'little')
            if head[0] == mcap.OP_CHUNK:
                body = fh.read(min(size, 128))
                return body[32:32 + int.from_bytes(body[28:32], 'little')].decode(
                    errors='replace')
            if head[0] in (mcap.OP_DATA_END, mcap.OP_FOOTER):
                break
            fh.seek(size, 1)
    return ''


def bag_summary(path: str | Path, *, typestore=None) -> BagSummary:
    """
    Summarize a bag: storage, compression, topics, types and counts.

    Parameters
    ----------
    path : str or pathlib.Path
        Bag directory (or file).
    typestore : rosbags.typesys.store.Typestore, optional
        Unused; kept for callers that pass one.

    Returns
    -------
    BagSummary
        From ``metadata.yaml`` when the bag has one, else counted from the storage.

    Raises
    ------
    BagError
        If the bag does not exist or cannot be opened.
    """
    bag = Bag(path)
    meta = bag.metadata
    if meta is not None:
        topics: dict[str, tuple[str, int]] = {}
        for t in topics_of(meta):
            typ, n = topics.get(t.name, (t.msgtype, 0))
            topics[t.name] = (typ, n + t.message_count)
        n = int(meta.get('message_count') or 0)
        start_ns = int((meta.get('starting_time') or {}).get('nanoseconds_since_epoch') or 0)
        dur_ns = int((meta.get('duration') or {}).get('nanoseconds') or 0)
        start, end = ns_to_s(start_ns), ns_to_s(start_ns + dur_ns)
        mode = str(meta.get('compression_mode') or '').lower()
        fmt = str(meta.get('compression_format') or '').lower()
        version = meta.get('version')
        custom = {str(k): str(v) for k, v in (meta.get('custom_data') or {}).items()}
    else:
        topics, start, end = _count(bag)
        n = sum(k for _, k in topics.values())
        mode = fmt = ''
        version, custom = None, {}
    if not mode and bag.storage == 'mcap':
        fmt = _chunk_compression(bag.files[0])
        mode = 'storage' if fmt else ''
    return BagSummary(bag.path, bag.storage, version, f'{mode}:{fmt}' if mode else '', n,
                      float(start) if n else 0.0, float(end) if n else 0.0, topics, custom)


def _count(bag: Bag) -> tuple[dict[str, tuple[str, int]], float, float]:
    """Count the messages per topic and find the log time span by reading the storage."""
    try:
        return _count_events(bag.events())
    except _BrokenError:
        return _count_events(bag.events(recover=True))


def _count_events(events) -> tuple[dict[str, tuple[str, int]], float, float]:
    conns, counts = {}, {}
    lo, hi = np.iinfo(np.int64).max, np.iinfo(np.int64).min
    for ev in events:
        if ev[0] == 'connection':
            conns[ev[1]] = ev[2]
            continue
        _, fi, b = ev
        if b.log_times.size:
            lo, hi = min(lo, int(b.log_times.min())), max(hi, int(b.log_times.max()))
        uniq, n = np.unique(b.channel_ids, return_counts=True)
        for cid, k in zip(uniq.tolist(), n.tolist(), strict=True):
            counts[fi, cid] = counts.get((fi, cid), 0) + k
    available: dict[str, tuple[str, int]] = {}
    for ckey, conn in conns.items():
        typ, k = available.get(conn.topic, (conn.msgtype, 0))
        available[conn.topic] = (typ, k + counts.get(ckey, 0))
    if not counts:
        return available, 0.0, 0.0
    return available, float(ns_to_s(lo)), float(ns_to_s(hi))
