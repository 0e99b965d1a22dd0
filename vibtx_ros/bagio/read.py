# SPDX-License-Identifier: Apache-2.0
"""
Reading rosbag2 bags: message fields into arrays, or raw messages in file order.

A bag is a folder with ``metadata.yaml`` and its storage files (``.mcap`` or
``.db3``, several for a split bag, ``.zstd``-compressed files for rosbag2's
old file compression), a folder with storage files but no ``metadata.yaml``
(how Foxglove's writer and many loggers deliver), or one bare ``.mcap`` /
``.db3`` file. The storage is read directly: MCAP with
:class:`vibtx_ros.bagio.mcap.Walker` (chunked or not, any chunk compression),
SQLite with :mod:`sqlite3`. Connections are matched to the requests by topic
name (with or without the leading ``/``) and message type, never by QoS
text; message definitions come from the caller's typestore and from the bag for
types that store lacks (by default from the bag, and from
``get_typestore(Stores.ROS2_JAZZY)`` for a type it does not define). Topics whose type
cannot be decoded (a schema rosbags cannot parse, such as service events, or none at all)
are listed in
:attr:`BagData.skipped` and only matter when requested.

Reading streams over the bag and keeps only numpy chunks, so memory grows
with the values requested, not with the bag; the fields are decoded per chunk
with :class:`vibtx_ros.bagio.codec.Decoder`.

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

import functools

import sqlite3
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
import zstandard
from rosbags.typesys import Stores, get_typestore

from vibtx_ros.bagio import mcap
from vibtx_ros.bagio.codec import Decoder, Run, add_definition, join, ns_to_s, sliding
from vibtx_ros.bagio.fields import other_form
from vibtx_ros.bagio.lean_store import empty_store
from vibtx_ros.bagio.metadata import qos_profiles, read_metadata, topics_of
from vibtx_ros.bagio.recover import scan_sqlite
from vibtx_ros.bagio.series import StampedSeries
from vibtx_ros.errors import BagError

__all__ = ['Bag', 'BagData', 'BagSummary', 'Connection', 'PartialBagError', 'bag_summary',
           'connections', 'messages', 'read_fields', 'records']

BATCH = 16384  # SQLite rows fetched and decoded at once
STORAGE_SUFFIXES = ('.mcap', '.db3', '.mcap.zstd', '.db3.zstd')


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


@dataclass(frozen=True)
class Connection:
    """
    One topic of one storage file: a channel (MCAP) or a topics row (SQLite).

    Parameters
    ----------
    topic : str
        Topic name.
    msgtype : str
        Message type (``''`` if the file names none).
    qos : list of dict
        Offered QoS profiles (rosbag2 v9 form).
    encoding : str
        Encoding of ``definition`` (``'ros2msg'``, ``'ros2idl'``).
    definition : str
        Message definition stored in the bag (``''`` if none).
    type_hash : str
        ``type_description_hash`` (RIHS01) if stored.
    """

    topic: str
    msgtype: str
    qos: list = field(default_factory=list, compare=False)
    encoding: str = ''
    definition: str = ''
    type_hash: str = ''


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


class _Block(NamedTuple):
    """
    Messages of one file that lie in one buffer (see codec.decode_block).

    An MCAP file's blocks are :class:`vibtx_ros.bagio.mcap.Batch` es, which have these
    attributes too, and their ``runs`` when the messages lie in strided runs.
    """

    channel_ids: np.ndarray
    log_times: np.ndarray
    buf: np.ndarray
    starts: np.ndarray
    lens: np.ndarray
    runs: None = None


class _BrokenError(Exception):
    """An SQLite file broke under SQL: read the bag again, scanning its pages."""


def _unzstd(raw: bytes) -> bytes:
    try:
        return zstandard.ZstdDecompressor().decompress(raw)
    except zstandard.ZstdError:  # a frame without its content size
        return zstandard.ZstdDecompressor().decompressobj().decompress(raw)


class Bag:
    """
    A bag opened for reading: its storage files, metadata and what reading found.

    Parameters
    ----------
    path : str or pathlib.Path
        Bag folder, or one ``.mcap`` / ``.db3`` file.
    verify_crc : bool
        Check MCAP chunk CRCs (:class:`vibtx_ros.bagio.mcap.Walker`: on by default).

    Raises
    ------
    BagError
        The path does not exist or holds no storage file.

    Notes
    -----
    After iterating :meth:`events`, :attr:`problems` lists why the bag is not
    complete (empty when it is).
    """

    def __init__(self, path: str | Path, *, verify_crc: bool = True):
        self.path = path = Path(path)
        self.verify_crc = verify_crc
        if not path.exists():
            raise BagError(f'bag {str(path)!r} does not exist')
        self.problems: list[str] = []
        try:
            self.metadata = read_metadata(path)
        except BagError as exc:  # read the storage anyway; the bag is not whole
            self.metadata = None
            self.problems.append(str(exc))
        if path.is_file():
            self.files = [path]
        elif self.metadata is not None and self.metadata.get('relative_file_paths'):
            self.files = []
            for name in self.metadata['relative_file_paths']:
                file = path / str(name)
                if file.exists():
                    self.files.append(file)
                else:
                    self.problems.append(f'{file.name}, listed in metadata.yaml, is missing')
        else:
            self.files = sorted(p for p in path.iterdir()
                                if p.name.endswith(STORAGE_SUFFIXES) and p.is_file())
        if not self.files:
            raise BagError(f'{path}: no .mcap or .db3 storage file to read'
                           + (f' ({"; ".join(self.problems)})' if self.problems else ''))
        meta = self.metadata or {}
        mode = str(meta.get('compression_mode') or '').lower()
        self.message_compression = mode == 'message'
        self.listed = {(t.name, t.msgtype): t for t in topics_of(meta)}
        self.storage = 'sqlite3' if self.files[0].name.endswith(('.db3', '.db3.zstd')) \
            else 'mcap'

    def events(self, *, recover: bool = False) -> Iterator[tuple]:
        """
        Yield what the storage files hold, in file order.

        Parameters
        ----------
        recover : bool
            Read SQLite files page by page (after SQL failed on one).

        Yields
        ------
        tuple
            ``('connection', key, Connection)`` before the messages of that
            connection, and ``('block', file_index, _Block)``; ``key`` is
            ``(file_index, channel or topic id)``.

        Raises
        ------
        _BrokenError
            An SQLite file failed under SQL (only when not ``recover``).
        """
        for fi, file in enumerate(self.files):
            with _plain(file) as real:
                if real.suffix == '.mcap':
                    gen = self._mcap(fi, real)
                elif recover:
                    gen = self._scan(fi, real)
                else:
                    gen = self._sqlite(fi, real)
                for ev in gen:
                    if self.message_compression and ev[0] == 'block':
                        ev = ('block', fi, self._decompressed(ev[2]))
                    yield ev

    def _decompressed(self, b: _Block) -> _Block:
        raws = []
        for a, n in zip(b.starts.tolist(), b.lens.tolist(), strict=True):
            try:
                raws.append(_unzstd(b.buf[a:a + n].tobytes()))
            except zstandard.ZstdError:
                raws.append(b'')  # counted as undecodable
        buf, starts, lens = join(raws)
        return _Block(b.channel_ids, b.log_times, buf, starts, lens)

    def _connection(self, topic: str, msgtype: str, qos, encoding: str, definition: str,
                    type_hash: str) -> Connection:
        if not msgtype:  # a schemaless channel: metadata.yaml may name its type
            listed = [t for (name, _), t in self.listed.items() if name == topic]
            msgtype = listed[0].msgtype if len(listed) == 1 else ''
        info = self.listed.get((topic, msgtype))
        profiles = qos_profiles(qos) or (info.qos if info else [])
        return Connection(topic, msgtype, profiles, encoding, definition,
                          type_hash or (info.type_hash if info else ''))

    def _mcap(self, fi: int, file: Path) -> Iterator[tuple]:
        walker = mcap.Walker(file, verify_crc=self.verify_crc)
        schemas: dict[int, mcap.Schema] = {}
        seen: set[int] = set()
        for item in walker:
            if isinstance(item, mcap.Batch):
                yield 'block', fi, item  # its arrays are built when asked for (not runs)
            elif isinstance(item, mcap.Schema):
                schemas.setdefault(item.id, item)
            elif item.id not in seen:
                seen.add(item.id)
                sc = schemas.get(item.schema_id)
                yield 'connection', (fi, item.id), self._connection(
                    item.topic, sc.name if sc else '',
                    item.metadata.get('offered_qos_profiles', ''),
                    sc.encoding if sc else '',
                    sc.data.decode(errors='replace') if sc else '',
                    item.metadata.get('topic_type_hash', ''))
        if not walker.complete:
            why = walker.error or '; '.join(walker.skipped)
            self.problems.append(f'{file.name}: {why}')

    def _sqlite(self, fi: int, file: Path) -> Iterator[tuple]:
        try:
            con = sqlite3.connect(f'file:{file}?mode=ro', uri=True)
        except sqlite3.DatabaseError as exc:
            raise _BrokenError(f'{file.name}: {exc}') from exc
        try:
            tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE "
                                                "type = 'table'")}
            cols = {r[1] for r in con.execute('PRAGMA table_info(topics)')}
            qos = 'offered_qos_profiles' if 'offered_qos_profiles' in cols else "''"
            hsh = 'type_description_hash' if 'type_description_hash' in cols else "''"
            topics = con.execute(f'SELECT id, name, type, {qos}, {hsh} FROM topics').fetchall()
            defs = {}
            if 'message_definitions' in tables:
                defs = {t: (enc, text) for t, enc, text in con.execute(
                    'SELECT topic_type, encoding, encoded_message_definition '
                    'FROM message_definitions')}
            closed = self.metadata is not None or (
                'metadata' in tables
                and con.execute('SELECT COUNT(*) FROM metadata').fetchone()[0] > 0)
            for tid, name, typ, q, h in topics:
                enc, text = defs.get(typ, ('', ''))
                yield 'connection', (fi, tid), self._connection(name, typ, q, enc, text, h)
            cur = con.execute('SELECT topic_id, timestamp, data FROM messages ORDER BY id')
            while rows := cur.fetchmany(BATCH):
                yield 'block', fi, _rows_block(rows)
        except sqlite3.DatabaseError as exc:
            raise _BrokenError(f'{file.name}: {exc}') from exc
        finally:
            con.close()
        if not closed:
            self.problems.append(f'{file.name}: the recording was not closed (no metadata.yaml '
                                 'and no metadata row; `ros2 bag reindex` rebuilds it)')

    def _scan(self, fi: int, file: Path) -> Iterator[tuple]:
        scan = scan_sqlite(file)
        rows = scan.rows()
        first = next(rows, None)  # the scan fills scan.topics when the table is damaged
        for tid, name, typ, q in scan.topics:
            enc, text = scan.definitions.get(typ, ('', ''))
            yield 'connection', (fi, tid), self._connection(name, typ, q, enc, text, '')
        batch = [first] if first is not None else []
        for row in rows:
            batch.append(row)
            if len(batch) >= BATCH:
                yield 'block', fi, _rows_block(batch)
                batch = []
        if batch:
            yield 'block', fi, _rows_block(batch)
        self.problems.append(f'{file.name}: {scan.error or "damaged database"} '
                             '(rows recovered page by page)')


def _rows_block(rows: Sequence[tuple]) -> _Block:
    buf, starts, lens = join([r[2] for r in rows])
    return _Block(np.fromiter((r[0] for r in rows), dtype=np.int64, count=len(rows)),
                  np.fromiter((r[1] for r in rows), dtype=np.int64, count=len(rows)),
                  buf, starts, lens)


@contextmanager
def _plain(file: Path):
    """Yield the storage file itself, or a temporary uncompressed copy of a ``.zstd`` one."""
    if file.suffix != '.zstd':
        yield file
        return
    with tempfile.TemporaryDirectory(prefix='vibtx_bag_') as tmp:
        out = Path(tmp) / file.stem
        with file.open('rb') as src, out.open('wb') as dst:
            zstandard.ZstdDecompressor().copy_stream(src, dst)
        yield out


# --------------------------------------------------------------------------- fields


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


class _Types:
    """
    The message definitions to decode with, registered per connection as they come.

    Without a caller's typestore, each type is taken from the bag's own definition (the one
    its bytes were written with; a rosbag2 >= Iron or Foxglove MCAP carries it) and from
    Jazzy's only for a type the bag does not define or whose schema does not parse, so that
    a read does not import every ROS 2 distribution's message classes (about 0.35 s per
    process, most of a one-minute bag's read). A caller's typestore wins; it is copied (once)
    when the bag brings types it lacks.
    """

    def __init__(self, typestore):
        self.given = typestore
        self.store = typestore if typestore is not None else empty_store()
        self.copied = typestore is None   # our own store: register into it

    def usable(self, conn: Connection) -> str:
        """Return ``''`` if ``conn``'s type can be decoded (registering it), else why not."""
        if not conn.msgtype:
            return 'the channel has no schema and metadata.yaml names no type'
        if conn.msgtype in self.store.fielddefs:
            return ''
        why = f'{conn.msgtype} is not in the typestore and the bag holds no definition'
        if conn.definition:
            if not self.copied:
                store = empty_store()
                store.register(self.store.fielddefs)
                self.store, self.copied = store, True
            why = add_definition(self.store, conn.msgtype, conn.encoding, conn.definition)
            if not why and conn.msgtype not in self.store.fielddefs:
                why = f'its definition does not define {conn.msgtype}'
            if not why:
                return ''
            why = f'cannot parse its schema ({why})'
        if self.given is None and conn.msgtype in _jazzy().fielddefs:
            jazzy = _jazzy().fielddefs
            self.store.register({k: v for k, v in jazzy.items() if k not in self.store.fielddefs})
            return ''
        return why


@functools.cache
def _jazzy():
    """Jazzy's typestore, built once per process and only when a bag lacks a definition."""
    return get_typestore(Stores.ROS2_JAZZY)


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


# --------------------------------------------------------------------------- summary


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
