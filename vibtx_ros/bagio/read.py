# SPDX-License-Identifier: Apache-2.0
"""
Reading rosbag2 bags: message fields into arrays, or raw messages in file order.

A bag is what :mod:`vibtx_ros.bagio.storage` reads (a folder with or without
``metadata.yaml``, or one bare ``.mcap`` / ``.db3`` file; MCAP and SQLite read directly,
not through a ROS install). Connections are matched to the requests by topic
name (with or without the leading ``/``) and message type, never by QoS
text; message definitions come from the caller's typestore and from the bag for
types that store lacks (by default from the bag, and from
``get_typestore(Stores.ROS2_JAZZY)`` for a type it does not define). Topics whose type
cannot be decoded (a schema rosbags cannot parse, such as service events, or none at all)
are listed in
:attr:`BagData.skipped` and only matter when requested.

Reading streams over the bag (:class:`vibtx_ros.bagio.storage.Bag`) and keeps only numpy
arrays, so memory grows with the values requested, not with the bag; the fields are
decoded with :class:`vibtx_ros.bagio.codec.Decoder` straight into each topic's final
arrays (:mod:`vibtx_ros.bagio.topic_arrays`), the types taken as
:mod:`vibtx_ros.bagio.type_sources` says. :func:`bag_summary` is
:mod:`vibtx_ros.bagio.summary`'s; it and the storage's :class:`Bag` and
:class:`Connection` are importable from here too.

A bag is *complete* when every storage file was read to its end: an MCAP
file to its DataEnd/Footer with no chunk skipped, an SQLite file through SQL
with its ``metadata`` row (written when rosbag2 closes a bag) or a
``metadata.yaml`` beside it, and no topic holds fewer messages than
``metadata.yaml`` lists. Otherwise :func:`read_fields` raises
:class:`PartialBagError` naming the file and what broke, carrying everything
that could be read (truncated SQLite files are scanned page by page,
:mod:`vibtx_ros.bagio.recover`).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from vibtx_ros.bagio.fields import other_form
from vibtx_ros.bagio.series import StampedSeries
from vibtx_ros.bagio.storage import Bag, Connection, _BrokenError
from vibtx_ros.bagio.summary import BagSummary, bag_summary
from vibtx_ros.bagio.topic_arrays import _channel_groups, _Topic
from vibtx_ros.bagio.type_sources import _Types
from vibtx_ros.errors import BagError

__all__ = ['Bag', 'BagData', 'BagSummary', 'Connection', 'PartialBagError', 'bag_summary',
           'connections', 'messages', 'read_fields', 'records']


class PartialBagError(BagError):
    """
    A bag could only be read in part (truncated, not closed or corrupt).

    Parameters
    ----------
    message : str
        What failed, naming the file.
    path : pathlib.Path
        The file (or bag directory) that failed.
    partial : BagData
        Everything decoded before the failure.
    n_messages : int
        Messages read (on the requested topics) before the failure.
    """

    def __init__(self, message: str, *, path: Path, partial: BagData, n_messages: int):
        super().__init__(message)
        self.path = path
        self.partial = partial
        self.n_messages = n_messages


@dataclass
class BagData:
    """
    Arrays read from one bag, per requested topic.

    Parameters
    ----------
    path : pathlib.Path
        The bag read.
    topics : dict of str to StampedSeries
        Keyed by the topic name as requested.
    missing : tuple of str
        Requested topics the bag does not have.
    available : dict of str to tuple
        Every topic found: ``topic -> (msg_type, messages read)``.
    skipped : dict of str to str
        Topics whose messages cannot be decoded, and why.
    """

    path: Path
    topics: dict[str, StampedSeries] = field(default_factory=dict)
    missing: tuple[str, ...] = ()
    available: dict[str, tuple[str, int]] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)

    def __getitem__(self, topic: str) -> StampedSeries:
        for key in (topic, other_form(topic)):
            if key in self.topics:
                return self.topics[key]
            for data in self.topics.values():
                if data.topic == key:
                    return data
        why = 'is not in the bag' if topic in self.missing else 'was not requested'
        raise BagError(f'{self.path}: topic {topic!r} {why}; the bag has {self.describe()}')

    def __contains__(self, topic: str) -> bool:
        return any(k in self.topics or any(d.topic == k for d in self.topics.values())
                   for k in (topic, other_form(topic)))

    @property
    def n_messages(self) -> int:
        """Messages read on all requested topics."""
        return sum(d.n_read for d in self.topics.values())

    def describe(self) -> str:
        """Return what the bag has, one ``'topic' (type, n msgs)`` per topic."""
        if not self.available:
            return 'no topics'
        return ', '.join(f'{t!r} ({typ or "no type"}, {n} msgs'
                         + (f', skipped: {self.skipped[t]}' if t in self.skipped else '') + ')'
                         for t, (typ, n) in sorted(self.available.items()))


def _match(requests: Mapping[str, Sequence[str]]) -> dict[str, str]:
    """Map both forms of each requested topic to its request key."""
    out: dict[str, str] = {}
    for key in requests:
        for name in (key, other_form(key)):
            if name in out:
                raise BagError(f'topic {name!r} is requested twice (as {key!r} and '
                               f'{out[name]!r})')
        out[key] = out[other_form(key)] = key
    return out


def read_fields(path: str | Path, requests: Mapping[str, Sequence[str]], *,
                typestore=None, types: Mapping[str, str] | None = None,
                strict: bool = False, verify_crc: bool = True) -> BagData:
    """
    Read message fields of some topics of a rosbag2 bag into arrays.

    Parameters
    ----------
    path : str or pathlib.Path
        Bag directory (or a single ``.mcap``/``.db3`` file).
    requests : mapping of str to sequence of str
        ``topic -> [field, ...]``; fields are dotted numeric scalars
        (``'linear_acceleration.z'``, ``'wrench.torque.y'``,
        ``'orientation_covariance[0]'``).
    typestore : rosbags.typesys.store.Typestore, optional
        Message types, used first; by default the bag's own definitions, Jazzy's
        (``get_typestore(Stores.ROS2_JAZZY)``) for a type the bag does not define.
        Definitions stored in the bag are used for the types a given store lacks.
    types : mapping of str to str, optional
        Expected message type per topic; a topic found only with other types raises.
    strict : bool
        Raise if a requested topic is missing (otherwise it is listed in
        :attr:`BagData.missing`).
    verify_crc : bool
        Check each MCAP chunk's CRC (on by default: a copied or downloaded bag may hold
        a flipped bit nothing else sees; it costs about a third of the zstd
        decompression with the ``isal`` package, as much without). ``False`` for a bag
        this machine recorded to its own disk.

    Returns
    -------
    BagData
        Per requested topic a :class:`~vibtx_ros.bagio.series.StampedSeries`
        (header stamps, receive times, values, counts; a topic without
        messages has zero rows), and what the bag has.

    Raises
    ------
    PartialBagError
        The bag is truncated, corrupt or was not closed; ``partial`` holds what
        was read.
    BagError
        The bag does not exist, a topic is missing (``strict``), has only other
        types than ``types`` says, cannot be decoded, or lacks a requested field.
    """
    bag = Bag(path, verify_crc=verify_crc)
    names = _match(requests)
    try:
        data, accs = _collect(bag, requests, names, dict(types or {}), typestore, False)
    except _BrokenError as exc:
        bag.problems.append(f'{exc} (SQL failed)')
        data, accs = _collect(bag, requests, names, dict(types or {}), typestore, True)
    for key, acc in accs.items():
        listed = sum(t.message_count for (name, typ), t in bag.listed.items()
                     if name == acc.topic and typ == acc.msgtype)
        got = data.topics[key].n_read
        if got < listed:
            bag.problems.append(f'metadata.yaml lists {listed} messages on {acc.topic!r}, '
                                f'the storage holds {got}')
    if bag.problems:
        files = ', '.join(f.name for f in bag.files)
        raise PartialBagError(
            f'{bag.path} ({files}): bag is truncated, corrupt or not closed '
            f'({"; ".join(bag.problems)}); {data.n_messages} messages of the requested topics '
            'were read',
            path=bag.files[0] if len(bag.files) == 1 else bag.path, partial=data,
            n_messages=data.n_messages)
    if strict and data.missing:
        raise BagError(f'{bag.path}: topics {list(data.missing)} are not in the bag; it has '
                       f'{data.describe()}')
    return data


def _collect(bag: Bag, requests, names, types, typestore, recover: bool):
    """Read the requested topics; return the data and the accumulator of each found key."""
    store = _Types(typestore)
    accs: dict[tuple[str, str], _Topic] = {}
    chans: dict[tuple[int, int], _Topic | None] = {}
    conns: dict[tuple[int, int], Connection] = {}
    counts: dict[tuple[int, int], int] = {}
    wrong: dict[str, set[str]] = {}
    unusable: dict[str, str] = {}
    skipped: dict[str, str] = {}
    hint = sum(f.stat().st_size for f in bag.files) // 4  # rows to size for at most
    for ev in bag.events(recover=recover):
        if ev[0] == 'connection':
            _, ckey, conn = ev
            conns[ckey] = conn
            key = names.get(conn.topic)
            why = store.usable(conn) if key is not None or conn.definition else ''
            if why:
                skipped[conn.topic] = why
            expected = types.get(key, types.get(conn.topic)) if key is not None else None
            if key is None:
                chans[ckey] = None
            elif expected is not None and conn.msgtype != expected:
                wrong.setdefault(key, set()).add(conn.msgtype or '?')
                chans[ckey] = None
            elif why:
                unusable[key] = f'{conn.topic!r} ({conn.msgtype or "no type"}): {why}'
                chans[ckey] = None
            else:
                if (key, conn.msgtype) not in accs:
                    listed = bag.listed.get((conn.topic, conn.msgtype))
                    accs[key, conn.msgtype] = _Topic(key, conn.topic, conn.msgtype,
                                                     requests[key], store.store,
                                                     min(listed.message_count, hint)
                                                     if listed else 0)
                chans[ckey] = accs[key, conn.msgtype]
            continue
        _, fi, block = ev
        if block.runs is not None:  # strided runs (a recorder's chunks): no arrays at all
            for cid, start, step, n, size in block.runs:
                ckey = (fi, cid)
                counts[ckey] = counts.get(ckey, 0) + n
                acc = chans.get(ckey)
                if acc is not None:
                    acc.add_run(block.buf, start, step, n, size)
            continue
        for cid, sel in _channel_groups(block.channel_ids):
            starts = block.starts[sel]
            ckey = (fi, cid)
            counts[ckey] = counts.get(ckey, 0) + starts.size
            acc = chans.get(ckey)
            if acc is not None:
                acc.add(block.buf, starts, block.lens[sel], block.log_times[sel])
    available: dict[str, tuple[str, int]] = {}
    for ckey, conn in conns.items():
        typ, k = available.get(conn.topic, (conn.msgtype, 0))
        if conn.msgtype and conn.msgtype != typ:
            typ = ', '.join(sorted({*typ.split(', '), conn.msgtype}))
        available[conn.topic] = (typ, k + counts.get(ckey, 0))
    data = BagData(bag.path, available=available, skipped=skipped)
    found: dict[str, _Topic] = {}
    missing = []
    for key in requests:
        mine = [a for (k, _), a in accs.items() if k == key]
        if len(mine) > 1:
            raise BagError(f'{bag.path}: topic {mine[0].topic!r} carries several message types '
                           f'{sorted(a.msgtype for a in mine)}; pass types={{{key!r}: ...}} '
                           'to choose one')
        if mine:
            found[key] = mine[0]
        elif key in wrong:
            raise BagError(f'{bag.path}: topic {key!r} has message type {sorted(wrong[key])}, '
                           f'expected {types.get(key, types.get(other_form(key)))!r}')
        elif key in unusable:
            raise BagError(f'{bag.path}: requested topic {unusable[key]}')
        else:
            missing.append(key)
    data.topics = {key: acc.result() for key, acc in found.items()}
    data.missing = tuple(missing)
    return data, found


def records(path: str | Path) -> Iterator[Connection | tuple[Connection, int, bytes]]:
    """
    Yield what a bag holds, in file order: its connections and its messages.

    Parameters
    ----------
    path : str or pathlib.Path
        A complete bag.

    Yields
    ------
    Connection or tuple
        A :class:`Connection` where a storage file declares it (before its
        messages; a split bag declares each again, equal), and ``(connection,
        log time ns, raw CDR bytes)`` per message (decompressed when the bag
        compresses each message).

    Raises
    ------
    PartialBagError
        After the last message, if the bag was not complete.
    """
    bag = Bag(path)
    conns: dict[tuple[int, int], Connection] = {}
    for ev in bag.events():
        if ev[0] == 'connection':
            conns[ev[1]] = ev[2]
            yield ev[2]
            continue
        _, fi, b = ev
        for cid, t, a, n in zip(b.channel_ids.tolist(), b.log_times.tolist(),
                                b.starts.tolist(), b.lens.tolist(), strict=True):
            conn = conns.get((fi, cid))
            if conn is not None:
                yield conn, t, b.buf[a:a + n].tobytes()
    if bag.problems:
        raise PartialBagError(f'{bag.path}: {"; ".join(bag.problems)}', path=bag.path,
                              partial=BagData(bag.path), n_messages=0)


def messages(path: str | Path) -> Iterator[tuple[Connection, int, bytes]]:
    """Yield every message of a bag as ``(connection, log time ns, raw bytes)``: see records."""
    return (r for r in records(path) if not isinstance(r, Connection))


def connections(path: str | Path) -> list[Connection]:
    """
    Return the connections of a bag, one per topic and type, in declaration order.

    Parameters
    ----------
    path : str or pathlib.Path
        A bag (read through, since MCAP declares channels anywhere in its data; the
        messages are not copied out).

    Returns
    -------
    list of Connection
        The connections.

    Raises
    ------
    PartialBagError
        The bag is truncated, corrupt or was not closed (``partial`` holds nothing).
    """
    bag = Bag(path)
    out: dict[tuple[str, str], Connection] = {}
    try:
        for ev in bag.events():
            if ev[0] == 'connection':
                out.setdefault((ev[2].topic, ev[2].msgtype), ev[2])
    except _BrokenError as exc:
        bag.problems.append(f'{exc} (SQL failed)')
    if bag.problems:
        raise PartialBagError(f'{bag.path}: bag is truncated, corrupt or not closed '
                              f'({"; ".join(bag.problems)})', path=bag.path,
                              partial=BagData(bag.path), n_messages=0)
    return list(out.values())
